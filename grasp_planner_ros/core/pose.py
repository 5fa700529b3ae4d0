# Copyright 2026 grasp_planner_ros maintainers
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
Frames of a grasp: the grip plane's axes, the hand pose, and rotations as quaternions.

The hand pose (``grasp_pose``) is the frame a hand controller aims for:

- origin: the center of grip; for two fingers, the chord's midpoint;
- +z: the grip-plane normal (the prism axis of a three-finger grasp of a solid; +z of the
  input frame for a polygon in the xy-plane);
- +x: from the origin toward finger 1's contact, in the grip plane (so two fingers close
  along x: finger 1 sits on +x, finger 2 on -x);
- +y = z cross x.

Quaternions are (x, y, z, w) with w >= 0, as ``geometry_msgs/Quaternion`` orders them.
"""

import math

import numpy as np

from .errors import DegenerateShapeError
from .tolerances import ANGLE_TOL

__all__ = ['principal_axes', 'oriented_normal', 'plane_normal', 'plane_axes', 'frame_from_axes',
           'hand_frame', 'quaternion_from_matrix', 'matrix_from_quaternion']


def principal_axes(centred):
    """
    Return the (3, 3) principal axes of (n, 3) *centred* points, rows by decreasing spread.

    From the eigenvectors of the 3 x 3 scatter matrix (one BLAS pass over the points), so
    the last row is the normal of the least-squares plane, the first the direction of the
    least-squares line.
    """
    _, vectors = np.linalg.eigh(centred.T @ centred)
    return vectors[:, ::-1].T


def oriented_normal(normal):
    """
    Return the unit *normal* flipped into the +z hemisphere (then +y, then +x on its rim).

    So a plane's normal does not depend on how its points were ordered or fitted.
    """
    normal = np.asarray(normal, dtype=np.float64)
    normal = normal / np.linalg.norm(normal)
    for k in (2, 1, 0):
        if abs(normal[k]) > ANGLE_TOL:
            return normal if normal[k] > 0.0 else -normal
    return normal  # unreachable for a unit vector


def plane_normal(points, fitted):
    """
    Return the unit normal of the plane of (n, 3) *points*, least-squares normal *fitted*.

    Points exactly in a plane normal to a frame axis (all one coordinate equal) get that
    axis itself, without fitting noise; others the *fitted* normal, oriented
    (:func:`oriented_normal`).  A polygon message, a flat mesh and a flat cloud of the same
    shape so get the same normal, bit for bit, and :func:`plane_axes` the same axes.
    """
    flat_axes = np.flatnonzero(np.ptp(points, axis=0) == 0.0)
    if flat_axes.size:
        return np.eye(3)[flat_axes[-1]]
    return oriented_normal(fitted)


def plane_axes(normal):
    """
    Return the (3, 3) rows u, v, n of a right-handed frame of the plane with unit *normal*.

    u is the frame axis least aligned with n, made normal to it; v = n cross u.  Every
    input type (polygon, flat mesh, flat cloud) is planned in these axes, so they agree.
    """
    normal = np.asarray(normal, dtype=np.float64)
    u = np.eye(3)[int(np.argmin(np.abs(normal)))]
    u = u - (u @ normal) * normal
    u /= np.linalg.norm(u)
    return np.stack([u, np.cross(normal, u), normal])


def hand_frame(contacts, grip_center, grip_normal):
    """
    Return ``(origin (3,), rotation (3, 3))`` of the hand pose (see the module docstring).

    Parameters
    ----------
    contacts : (k, 3) float array, input frame and units
        Finger contacts, finger 1 first; k = 2 or 3.
    grip_center : (3,) float array
        The center of grip (used for three fingers).
    grip_normal : (3,) float array
        The grip-plane normal, +z of the pose (need not be unit).

    Raises
    ------
    DegenerateShapeError
        If the normal is zero or not finite, or finger 1's contact is at the origin or on
        the grip axis through it.

    """
    contacts = np.asarray(contacts, dtype=np.float64)
    if contacts.shape[0] == 2:
        origin = 0.5 * (contacts[0] + contacts[1])
    else:
        origin = np.asarray(grip_center, dtype=np.float64)
    reach = contacts[0] - origin
    if not float(np.max(np.abs(reach))) > 0.0:
        raise DegenerateShapeError('grasp pose: finger 1 lies at the origin of the hand pose')
    return origin, frame_from_axes(reach / float(np.max(np.abs(reach))), grip_normal,
                                   'grasp pose: the direction to finger 1')


def frame_from_axes(x, z, name='x'):
    """
    Return the (3, 3) rotation with columns x' = *x* made normal to *z*, y' = z' x x', z'.

    *x* and *z* are 3-vectors, not necessarily unit; *name* names *x* in the error.  Worked
    in plain floats: numpy's
    per-call overhead would dominate for one frame (the node builds one per finger).

    Raises
    ------
    DegenerateShapeError
        If *z* is zero or not finite, or *x* is parallel to it (to :data:`ANGLE_TOL`).

    """
    zx, zy, zz = (float(c) for c in z)
    scale = math.sqrt(zx * zx + zy * zy + zz * zz)
    if not 0.0 < scale < math.inf:
        raise DegenerateShapeError(f'grip normal must be a finite non-zero vector, got '
                                   f'({zx:g}, {zy:g}, {zz:g})')
    zx, zy, zz = zx / scale, zy / scale, zz / scale
    px, py, pz = (float(c) for c in x)
    along = px * zx + py * zy + pz * zz
    xx, xy, xz = px - along * zx, py - along * zy, pz - along * zz
    length = math.sqrt(xx * xx + xy * xy + xz * xz)
    if not length > ANGLE_TOL * math.sqrt(px * px + py * py + pz * pz):
        raise DegenerateShapeError(f'{name} is parallel to the grip normal')
    xx, xy, xz = xx / length, xy / length, xz / length
    yx, yy, yz = zy * xz - zz * xy, zz * xx - zx * xz, zx * xy - zy * xx
    return np.array([[xx, yx, zx], [xy, yy, zy], [xz, yz, zz]])


def quaternion_from_matrix(rotation):
    """Return the unit quaternion (x, y, z, w), w >= 0, of a (3, 3) rotation matrix."""
    m = np.asarray(rotation, dtype=np.float64)
    trace = m[0, 0] + m[1, 1] + m[2, 2]
    # Shepperd's method: divide by the largest of the four candidate magnitudes.
    if trace > 0.0:
        s = 2.0 * math.sqrt(trace + 1.0)
        q = (m[2, 1] - m[1, 2], m[0, 2] - m[2, 0], m[1, 0] - m[0, 1], 0.25 * s * s)
    elif m[0, 0] >= m[1, 1] and m[0, 0] >= m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = (0.25 * s * s, m[0, 1] + m[1, 0], m[0, 2] + m[2, 0], m[2, 1] - m[1, 2])
    elif m[1, 1] >= m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        q = (m[0, 1] + m[1, 0], 0.25 * s * s, m[1, 2] + m[2, 1], m[0, 2] - m[2, 0])
    else:
        s = 2.0 * math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        q = (m[0, 2] + m[2, 0], m[1, 2] + m[2, 1], 0.25 * s * s, m[1, 0] - m[0, 1])
    q = np.array(q) / s
    q /= np.linalg.norm(q)
    return -q if q[3] < 0.0 else q


def matrix_from_quaternion(quaternion):
    """Return the (3, 3) rotation matrix of a quaternion (x, y, z, w), normalised first."""
    x, y, z, w = np.asarray(quaternion, dtype=np.float64) / np.linalg.norm(quaternion)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])
