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
Messages in, messages out: the ROS skin around :func:`~grasp_planner_ros.plan_grasp`.

Shared by the live node and the rosbag tools, so that both give bit-identical answers for
the same message.  Nothing here touches rclpy nodes; only message classes are used.  The
settings come from :mod:`~grasp_planner_ros.ros.params`, the RViz markers from
:mod:`~grasp_planner_ros.ros.markers`.

Pose convention (``grasp_contacts``): one pose per finger, position = contact point, +x
along the finger's push direction (the inward normal), +z along the grip-plane normal (the
polygon's plane normal for a polygon, the prism axis for a solid), +y = z cross x.

The plane normal of a polygon is the normal of its least-squares plane, oriented towards
+z of the header frame (towards +y for a vertical plane, towards +x for a plane normal to
+x), so a polygon in the xy-plane is planned with the frame's own x and y axes.
"""

from dataclasses import dataclass, field, replace
from functools import cached_property, partial
import math
from typing import Optional

from geometry_msgs.msg import Point, Point32, PolygonStamped, Pose, PoseArray, Quaternion
import numpy as np
from shape_msgs.msg import Mesh, MeshTriangle
from std_msgs.msg import Header

from .markers import copy_header, grasp_markers
from .params import PlannerConfig
from ..core.errors import DegenerateShapeError, InvalidParameterError, InvalidShapeError
from ..core.planner import plan_grasp
from ..core.result import frozen_array, GraspResult
from ..core.tolerances import ANGLE_TOL, REL_FLOAT32
from ..core.validation import as_point_array

__all__ = [
    'PlanOutput',
    'plan_from_message',
    'plan_from_shape',
    'output_from_result',
    'copy_header',
    'points_from_polygon',
    'polygon_from_points',
    'arrays_from_mesh',
    'mesh_from_arrays',
    'quaternion_from_matrix',
    'matrix_from_quaternion',
    'pose_from_frame',
    'frame_from_pose',
    'grasp_from_poses',
    'finger_frame',
]


@dataclass(frozen=True)
class PlanOutput:
    """
    What the node publishes for one input.

    Attributes
    ----------
    result : GraspResult
        The grasp in the output header's frame: contacts, normals and grip center are 3-D
        even for a polygon (whose ``dimension`` stays 2: it is planned in its plane).
    poses : geometry_msgs.msg.PoseArray
        One pose per finger (see the module docstring for the convention).
    markers : visualization_msgs.msg.MarkerArray
        DELETEALL, an arrow per finger, the chord or triangle, the grip center and a text.
        Built on first access (after the node has published the poses, so they are not
        delayed by it); the node publishes them only when ``publish_markers`` is true.
    grip_normal : (3,) float array, unit, header frame
        The grip-plane normal, the +z axis of every pose.
    planar_result : GraspResult or None
        For a polygon, the planar solver's result in plane coordinates (origin at the
        frame origin's projection, axes ``plane_axes[0]`` and ``plane_axes[1]``).
    plane_axes : (3, 3) float array or None
        Rows u, v, n of the polygon's plane frame (n = grip_normal).

    """

    result: GraspResult
    poses: PoseArray
    grip_normal: np.ndarray
    planar_result: Optional[GraspResult] = None
    plane_axes: Optional[np.ndarray] = field(default=None)
    marker_builder: Optional[object] = field(default=None, repr=False, compare=False)

    @cached_property
    def markers(self):
        """Return the MarkerArray (built once, on first access)."""
        return self.marker_builder()


def points_from_polygon(msg):
    """
    Return the points of a ``PolygonStamped`` (or ``Polygon``) as an (n, 3) float64 array.

    Coordinates are the message's float32 values, exactly, in the header frame.
    """
    polygon = msg.polygon if hasattr(msg, 'polygon') else msg
    return np.array([(p.x, p.y, p.z) for p in polygon.points],
                    dtype=np.float64).reshape(-1, 3)


def polygon_from_points(points, header=None):
    """
    Return a ``PolygonStamped`` holding *points* ((n, 2) or (n, 3); z = 0 for (n, 2)).

    Coordinates are rounded to float32, as ``geometry_msgs/Point32`` stores them.
    """
    arr = np.asarray(points, dtype=np.float64)
    if arr.ndim == 2 and arr.shape[1] == 2:
        arr = np.column_stack([arr, np.zeros(arr.shape[0])])
    msg = PolygonStamped()
    if header is not None:
        msg.header = copy_header(header)
    msg.polygon.points = [Point32(x=float(x), y=float(y), z=float(z)) for x, y, z in arr]
    return msg


def arrays_from_mesh(msg):
    """Return ``(vertices (n, 3) float64, triangles (m, 3) int64)`` of a ``shape_msgs/Mesh``."""
    verts = msg.vertices
    vertices = np.empty((len(verts), 3), dtype=np.float64)
    for i, p in enumerate(verts):
        vertices[i] = (p.x, p.y, p.z)
    tris = msg.triangles
    triangles = np.empty((len(tris), 3), dtype=np.int64)
    for i, t in enumerate(tris):
        triangles[i] = t.vertex_indices
    return vertices, triangles


def mesh_from_arrays(vertices, triangles):
    """Return a ``shape_msgs/Mesh`` from (n, 3) vertices and (m, 3) non-negative indices."""
    msg = Mesh()
    msg.vertices = [Point(x=float(x), y=float(y), z=float(z))
                    for x, y, z in np.asarray(vertices, dtype=np.float64)]
    msg.triangles = [MeshTriangle(vertex_indices=np.asarray(t, dtype=np.uint32))
                     for t in np.asarray(triangles, dtype=np.int64).reshape(-1, 3)]
    return msg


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


def pose_from_frame(position, rotation):
    """Return a ``geometry_msgs/Pose`` from a (3,) position and a (3, 3) rotation matrix."""
    q = quaternion_from_matrix(rotation)
    p = np.asarray(position, dtype=np.float64)
    return Pose(position=Point(x=float(p[0]), y=float(p[1]), z=float(p[2])),
                orientation=Quaternion(x=float(q[0]), y=float(q[1]), z=float(q[2]),
                                       w=float(q[3])))


def frame_from_pose(pose):
    """Return ``(position (3,), rotation (3, 3))`` of a ``geometry_msgs/Pose``."""
    o = pose.orientation
    position = np.array([pose.position.x, pose.position.y, pose.position.z])
    return position, matrix_from_quaternion((o.x, o.y, o.z, o.w))


def grasp_from_poses(msg):
    """Return ``(contacts, push_directions, grip_normals)``, each (k, 3), of a PoseArray."""
    frames = [frame_from_pose(p) for p in msg.poses]
    contacts = np.array([f[0] for f in frames]).reshape(-1, 3)
    rotations = np.array([f[1] for f in frames]).reshape(-1, 3, 3)
    return contacts, rotations[:, :, 0], rotations[:, :, 2]


def finger_frame(push, grip_normal):
    """
    Return the (3, 3) rotation with columns x = push (made normal to z), y, z = grip_normal.

    Raises
    ------
    DegenerateShapeError
        If the push direction is parallel to the grip normal, or the grip normal is zero or
        not finite.

    """
    # Three-vectors in plain floats: numpy's per-call overhead would dominate here.
    zx, zy, zz = (float(c) for c in grip_normal)
    scale = math.sqrt(zx * zx + zy * zy + zz * zz)
    if not 0.0 < scale < math.inf:
        raise DegenerateShapeError(f'grip normal must be a finite non-zero vector, got '
                                   f'({zx:g}, {zy:g}, {zz:g})')
    zx, zy, zz = zx / scale, zy / scale, zz / scale
    px, py, pz = (float(c) for c in push)
    along = px * zx + py * zy + pz * zz
    xx, xy, xz = px - along * zx, py - along * zy, pz - along * zz
    length = math.sqrt(xx * xx + xy * xy + xz * xz)
    if not length > ANGLE_TOL:
        raise DegenerateShapeError('finger push direction is parallel to the grip normal')
    xx, xy, xz = xx / length, xy / length, xz / length
    yx, yy, yz = _cross((zx, zy, zz), (xx, xy, xz))
    return np.array([[xx, yx, zx], [xy, yy, zy], [xz, yz, zz]])


def _cross(a, b):
    """Return the cross product of two 3-vectors (sequences of floats) as a float tuple."""
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _axis_least_aligned(vector):
    return np.eye(3)[int(np.argmin(np.abs(vector)))]


def _oriented_normal(normal):
    """Flip *normal* into the +z hemisphere (then +y, then +x on the boundary)."""
    for k in (2, 1, 0):
        if abs(normal[k]) > ANGLE_TOL:
            return normal if normal[k] > 0.0 else -normal
    return normal  # unreachable for a unit vector


def _polygon_plane(points, rel_tol):
    """
    Fit the polygon's plane; return ``(origin, axes (3, 3) rows u, v, n, points2d)``.

    *points* : (n, 3) float64, finite, header frame.
    """
    n = points.shape[0]
    if n < 3:
        raise DegenerateShapeError(f'polygon needs at least 3 points, got {n}')
    centroid = points.mean(axis=0)
    centred = points - centroid
    radius = float(np.sqrt(np.max(np.einsum('ij,ij->i', centred, centred))))
    if radius == 0.0:
        raise DegenerateShapeError(f'polygon is degenerate: all {n} points coincide')
    # Allowed out-of-plane / off-line distance: relative to the polygon's size, but never
    # below the float32 rounding of Point32 coordinates of this magnitude.
    tol = max(rel_tol * radius, REL_FLOAT32 * float(np.max(np.abs(points))))
    _, _, vt = np.linalg.svd(centred, full_matrices=False)
    normal = _plane_normal(points, vt)
    off_plane = float(np.max(np.abs(centred @ normal)))
    if off_plane > tol:
        raise InvalidShapeError(
            f'polygon is not planar: a point lies {off_plane:.3g} from the fitted plane '
            f'(tolerance {tol:.3g})')
    width = float(np.ptp(centred @ vt[1]))
    if width <= tol:
        raise DegenerateShapeError(
            f'polygon is degenerate: its {n} points are collinear (width {width:.3g})')
    origin = (centroid @ normal) * normal   # projection of the frame origin onto the plane
    axes = _plane_axes(normal)
    local = points - origin
    return origin, axes, np.column_stack([local @ axes[0], local @ axes[1]])


def _plane_normal(points, vt):
    """Return the unit normal of the least-squares plane (rows *vt* of the SVD), oriented."""
    flat_axes = np.flatnonzero(np.ptp(points, axis=0) == 0.0)
    if flat_axes.size:
        return np.eye(3)[flat_axes[-1]]     # exactly axis-aligned plane: keep the axis exact
    return _oriented_normal(vt[2] if vt.shape[0] == 3 else np.array(_cross(vt[0], vt[1])))


def _plane_axes(normal):
    """Return rows u, v, n: u is the frame axis least aligned with n, made normal to it."""
    u = _axis_least_aligned(normal)
    u = u - (u @ normal) * normal
    u /= np.linalg.norm(u)
    return np.stack([u, np.array(_cross(normal, u)), normal])


def _check_size(count, what, config):
    if count > config.max_vertices:
        raise InvalidShapeError(
            f'{what} has {count} vertices, more than max_vertices={config.max_vertices}')


def plan_from_message(msg, config, header=None):
    """
    Plan the optimum grasp of a ``shape_msgs/Mesh`` or ``geometry_msgs/PolygonStamped``.

    Parameters
    ----------
    msg : shape_msgs.msg.Mesh or geometry_msgs.msg.PolygonStamped
        The shape, in the frame of *header*.  Polygon points may lie in any plane.
    config : PlannerConfig
        Planner settings.
    header : std_msgs.msg.Header, optional
        Frame and stamp of the outputs.  Required in spirit for a Mesh (the node passes
        ``mesh_frame_id`` and the receive time; a frame of ``config.mesh_frame_id`` and a
        zero stamp when omitted); a polygon's own header when omitted.

    Returns
    -------
    PlanOutput

    Raises
    ------
    InvalidShapeError
        Empty mesh, NaN or infinite coordinates, triangle index out of range, non-planar
        polygon, more vertices than ``config.max_vertices``.
    DegenerateShapeError
        Fewer than three points, coincident or collinear polygon, flat or tiny mesh.
    InvalidParameterError
        The message is neither a Mesh nor a PolygonStamped, or the config is not a
        PlannerConfig.

    """
    if not isinstance(config, PlannerConfig):
        raise InvalidParameterError(f'config must be a PlannerConfig, got {type(config)!r}')
    if isinstance(msg, PolygonStamped):
        return _plan_polygon(msg, config, msg.header if header is None else header)
    if isinstance(msg, Mesh):
        return _plan_mesh(msg, config, header)
    raise InvalidParameterError(
        f'expected a shape_msgs/Mesh or geometry_msgs/PolygonStamped, got {type(msg).__name__}')


def _plan_polygon(msg, config, header):
    """Plan a polygon in its own plane; the output is in the frame of *header*."""
    _check_size(len(msg.polygon.points), 'polygon', config)
    points = as_point_array(points_from_polygon(msg), dims=(3,), name='polygon')
    origin, axes, pts2 = _polygon_plane(points, config.planarity_tolerance)
    planar = plan_grasp(pts2, fingers=config.fingers, friction=config.friction,
                        norm=config.norm)
    return _output_planar(planar, origin, axes, copy_header(header), config)


def _plan_mesh(msg, config, header):
    """Plan the vertices a mesh's triangles use; *header* None is ``mesh_frame_id``."""
    _check_size(len(msg.vertices), 'mesh', config)
    if not msg.vertices or not msg.triangles:
        raise InvalidShapeError(
            f'mesh is empty: {len(msg.vertices)} vertices, {len(msg.triangles)} triangles')
    vertices, triangles = arrays_from_mesh(msg)
    vertices = as_point_array(vertices, dims=(3,), name='mesh vertices')
    if triangles.max() >= vertices.shape[0]:
        bad = int(np.argmax(triangles.max(axis=1) >= vertices.shape[0]))
        raise InvalidShapeError(
            f'mesh triangle {bad} has vertex index {int(triangles[bad].max())}, '
            f'out of range for {vertices.shape[0]} vertices')
    if header is None:
        header = Header(frame_id=config.mesh_frame_id)
    # Only the vertices used by a triangle belong to the surface.
    return plan_from_shape(vertices[np.unique(triangles)], config, header)


def plan_from_shape(shape, config, header):
    """
    Plan a shape from :func:`~grasp_planner_ros.core.shapes.load_shape`, build the messages.

    Parameters
    ----------
    shape : (n, 2) array, (n, 3) array or trimesh.Trimesh
        A polygon in the xy-plane of *header*, a point set or a mesh, header frame.
    config : PlannerConfig
        Planner settings.
    header : std_msgs.msg.Header
        Frame and stamp of the outputs.

    Raises
    ------
    GraspPlanningError
        Whatever :func:`~grasp_planner_ros.plan_grasp` raises for the shape.

    """
    if hasattr(shape, 'vertices') and hasattr(shape, 'faces'):
        _check_size(len(shape.vertices), 'mesh', config)
    else:
        _check_size(len(shape), 'shape', config)
    result = plan_grasp(shape, fingers=config.fingers, friction=config.friction,
                        norm=config.norm)
    if result.dimension == 2:
        return _output_planar(result, np.zeros(3), np.eye(3), copy_header(header), config)
    return output_from_result(result, copy_header(header), config)


def _output_planar(planar, origin, axes, header, config):
    """Map a planar result (plane coordinates) to the header frame and build the output."""
    u, v, normal = axes

    def lift(p2):
        return origin + p2[..., 0:1] * u + p2[..., 1:2] * v

    def turn(d2):
        return d2[..., 0:1] * u + d2[..., 1:2] * v

    result = replace(planar,
                     contacts=frozen_array(lift(planar.contacts)),
                     normals=frozen_array(turn(planar.normals)),
                     grip_center=frozen_array(lift(planar.grip_center[None, :])[0]))
    out = output_from_result(result, header, config, grip_normal=normal)
    return replace(out, planar_result=planar, plane_axes=frozen_array(axes))


def output_from_result(result, header, config, grip_normal=None):
    """
    Build the PoseArray (and the MarkerArray, lazily) of a 3-D-coordinate *result*.

    Parameters
    ----------
    result : GraspResult
        Contacts, normals and grip center as (k, 3), (k, 3), (3,), header frame.
    header : std_msgs.msg.Header
        Frame and stamp of the outputs.
    config : PlannerConfig
        Planner settings (marker size).
    grip_normal : (3,) float array, optional
        +z of every pose; the result's prism axis when omitted, or (two fingers on a solid,
        which has no prism) the frame axis least aligned with the chord, made normal to it.

    Raises
    ------
    DegenerateShapeError
        A non-finite or degenerate result (never published).

    """
    contacts = np.asarray(result.contacts, dtype=np.float64)
    pushes = np.asarray(result.normals, dtype=np.float64)
    if grip_normal is None:
        grip_normal = _default_grip_normal(result, pushes)
    grip_normal = np.asarray(grip_normal, dtype=np.float64)
    grip_normal = grip_normal / np.linalg.norm(grip_normal)
    center = np.asarray(result.grip_center, dtype=np.float64)
    if not (np.isfinite(contacts).all() and np.isfinite(pushes).all()
            and np.isfinite(center).all() and np.isfinite(grip_normal).all()):
        raise DegenerateShapeError('planner returned a non-finite grasp; nothing published')
    rotations = [finger_frame(n, grip_normal) for n in pushes]
    poses = PoseArray(header=copy_header(header),
                      poses=[pose_from_frame(c, r) for c, r in zip(contacts, rotations)])
    builder = partial(grasp_markers, result, contacts, rotations, center, grip_normal,
                      copy_header(header), config.marker_scale)
    return PlanOutput(result=result, poses=poses, grip_normal=frozen_array(grip_normal),
                      marker_builder=builder)


def _default_grip_normal(result, pushes):
    """Return the prism axis, or for a two-finger solid grasp an axis normal to the chord."""
    if result.prism_axis is not None:
        return np.asarray(result.prism_axis, dtype=np.float64)
    axis = _axis_least_aligned(pushes[0])
    return axis - (axis @ pushes[0]) * pushes[0]
