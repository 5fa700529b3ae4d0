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
Object messages to core descriptions: ``shape_msgs/SolidPrimitive`` and triangle markers.

Only rclpy message classes are used (no node, no DDS).  A primitive keeps shape_msgs' own
frame (:mod:`grasp_planner_ros.core.primitives`); a marker's points come out in its header
frame, its scale and pose applied.
"""

import math

import numpy as np

from ..core.errors import InvalidShapeError
from ..core.pose import matrix_from_quaternion
from ..core.primitives import KINDS, make_primitive

__all__ = ['MARKER_TYPE_NAMES', 'marker_points', 'primitive_from_msg']

#: ``visualization_msgs/Marker`` type names, indexed by the type number.
MARKER_TYPE_NAMES = ('ARROW', 'CUBE', 'SPHERE', 'CYLINDER', 'LINE_STRIP', 'LINE_LIST',
                     'CUBE_LIST', 'SPHERE_LIST', 'POINTS', 'TEXT_VIEW_FACING', 'MESH_RESOURCE',
                     'TRIANGLE_LIST', 'ARROW_STRIP')
_TRIANGLE_LIST = MARKER_TYPE_NAMES.index('TRIANGLE_LIST')
#: Marker actions that carry a shape (ADD and MODIFY share 0), and those that do not.
_ADD = 0
_ACTION_NAMES = {2: 'DELETE', 3: 'DELETEALL'}


def primitive_from_msg(msg):
    """
    Return the :class:`~grasp_planner_ros.core.primitives.Primitive` of a SolidPrimitive.

    Parameters
    ----------
    msg : shape_msgs.msg.SolidPrimitive
        Types BOX (1), SPHERE (2), CYLINDER (3), CONE (4), PRISM (5); a prism's section is
        the x and y of ``msg.polygon.points`` (z is ignored, as shape_msgs says), other types
        ignore the polygon.

    Raises
    ------
    InvalidShapeError
        An unknown type, and whatever :func:`~grasp_planner_ros.core.primitives.make_primitive`
        refuses (wrong dimension count, a dimension not finite and > 0, a bad polygon).

    """
    kind = int(msg.type)
    if not 1 <= kind <= len(KINDS):
        names = ', '.join(f'{k.upper()} ({i + 1})' for i, k in enumerate(KINDS))
        raise InvalidShapeError(f'SolidPrimitive type {kind} is not one of {names}')
    polygon = None
    if KINDS[kind - 1] == 'prism':
        points = msg.polygon.points
        polygon = np.array([(p.x, p.y) for p in points], dtype=np.float64).reshape(-1, 2)
    return make_primitive(kind, list(msg.dimensions), polygon)


def marker_points(msg):
    """
    Return the vertices of a TRIANGLE_LIST marker in its header frame.

    Each point p becomes R (s * p) + t: scaled per axis by ``msg.scale`` (s), then rotated
    by the normalised ``msg.pose.orientation`` (R) and moved by ``msg.pose.position`` (t).

    Parameters
    ----------
    msg : visualization_msgs.msg.Marker
        Type TRIANGLE_LIST (11), action ADD or MODIFY (0), a multiple of 3 points.

    Returns
    -------
    (n, 3) float array, the marker's units, its header frame

    Raises
    ------
    InvalidShapeError
        Another type (named with its number), action DELETE or DELETEALL (or unknown), no
        points or a count not a multiple of 3, a scale component zero or not finite, a point
        or the pose not finite, a zero quaternion.

    """
    _check_marker_kind(msg)
    scale = np.array([msg.scale.x, msg.scale.y, msg.scale.z], dtype=np.float64)
    for axis, value in zip('xyz', scale):
        if not math.isfinite(value) or value == 0.0:
            raise InvalidShapeError(f'marker scale.{axis} must be finite and non-zero, '
                                    f'got {value}')
    origin, rotation = _marker_pose(msg.pose)
    points = np.array([(p.x, p.y, p.z) for p in msg.points], dtype=np.float64).reshape(-1, 3)
    count = len(points)
    if count == 0 or count % 3:
        raise InvalidShapeError(f'TRIANGLE_LIST marker needs a positive multiple of 3 points, '
                                f'got {count}')
    finite = np.isfinite(points).all(axis=1)
    if not finite.all():
        raise InvalidShapeError(f'marker point {int(np.argmin(finite))} is not finite')
    return (points * scale) @ rotation.T + origin


def _check_marker_kind(msg):
    kind, action = int(msg.type), int(msg.action)
    if kind != _TRIANGLE_LIST:
        name = MARKER_TYPE_NAMES[kind] if 0 <= kind < len(MARKER_TYPE_NAMES) else 'unknown'
        raise InvalidShapeError(
            f'marker type {kind} ({name}) is not TRIANGLE_LIST ({_TRIANGLE_LIST})')
    if action != _ADD:
        name = _ACTION_NAMES.get(action, 'unknown')
        raise InvalidShapeError(
            f'marker action {action} ({name}) carries no shape: need ADD or MODIFY (0)')


def _marker_pose(pose):
    """Return (position (3,), rotation (3, 3)) of a Pose, or raise InvalidShapeError."""
    p, o = pose.position, pose.orientation
    origin = np.array([p.x, p.y, p.z], dtype=np.float64)
    if not np.isfinite(origin).all():
        raise InvalidShapeError(f'marker pose position is not finite: {origin.tolist()}')
    quaternion = np.array([o.x, o.y, o.z, o.w], dtype=np.float64)
    if not np.isfinite(quaternion).all():
        raise InvalidShapeError(
            f'marker pose orientation is not finite: {quaternion.tolist()}')
    length = math.hypot(*quaternion)
    if length == 0.0:
        raise InvalidShapeError('marker pose orientation is a zero quaternion')
    return origin, matrix_from_quaternion(quaternion / length)
