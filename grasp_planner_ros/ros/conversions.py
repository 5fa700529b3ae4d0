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
the same message.  Inputs come as serialized CDR bytes (:func:`plan_from_bytes`, parsed by
:mod:`~grasp_planner_ros.ros.cdr` at numpy speed) or as rclpy messages
(:func:`plan_from_message`); both end in the same array functions.  Nothing here touches
rclpy nodes.  The settings come from :mod:`~grasp_planner_ros.ros.params`, the poses from
:mod:`~grasp_planner_ros.ros.poses`, the RViz markers from
:mod:`~grasp_planner_ros.ros.markers`.

Pose convention (``grasp_contacts``): one pose per finger, position = contact point, +x
along the finger's push direction (the inward normal), +z along the grip-plane normal (the
polygon's plane normal for a polygon, the prism axis for a solid), +y = z cross x.  The
hand pose (``grasp_pose``) is :func:`grasp_planner_ros.core.pose.hand_frame`.

The plane of a polygon, and of a flat mesh or cloud, is its least-squares plane, its normal
oriented towards +z of the header frame (towards +y for a vertical plane, towards +x for a
plane normal to +x), so a polygon in the xy-plane is planned with the frame's own x and y
axes (:func:`grasp_planner_ros.core.pose.plane_axes`).
"""

from dataclasses import dataclass, field, replace
from functools import cached_property, partial
import hashlib
import time
from typing import Optional

from geometry_msgs.msg import Point, Point32, PolygonStamped, PoseArray, PoseStamped
import numpy as np
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import PointCloud2, PointField
from shape_msgs.msg import Mesh, MeshTriangle, SolidPrimitive
from std_msgs.msg import Header
from visualization_msgs.msg import Marker

from . import cdr
from .markers import clear_markers, copy_header, grasp_markers
from .objects import marker_points, primitive_from_msg
from .params import hand_options, PlannerConfig
from .poses import candidate_poses, finger_frame, hand_pose, pose_from_frame
from ..core.assemble import infeasible
from ..core.errors import (DegenerateShapeError, first_line, InvalidParameterError,
                           InvalidShapeError, MalformedMessageError)
from ..core.outliers import remove_outliers
from ..core.planner import plan_grasp
from ..core.pose import plane_axes, plane_normal, principal_axes
from ..core.primitives import Primitive
from ..core.result import frozen_array, GraspResult
from ..core.tolerances import ANGLE_TOL, REL_FLOAT32, REL_LIMIT_ROUNDING
from ..core.validation import as_point_array

__all__ = [
    'PlanOutput',
    'plan_from_bytes',
    'plan_from_message',
    'plan_from_shape',
    'plan_polygon_points',
    'plan_mesh_arrays',
    'plan_cloud_points',
    'output_from_result',
    'copy_header',
    'points_from_polygon',
    'polygon_from_points',
    'arrays_from_mesh',
    'mesh_from_arrays',
    'points_from_cloud',
    'cloud_from_points',
]


@dataclass(frozen=True)
class PlanOutput:
    """
    What the node publishes for one input.

    Attributes
    ----------
    result : GraspResult
        The grasp in the output header's frame: contacts, normals and grip center are 3-D
        even for a polygon (whose ``dimension`` stays 2: it is planned in its plane), and
        ``prism_axis`` is the grip-plane normal.
    poses : geometry_msgs.msg.PoseArray
        One pose per finger (see the module docstring for the convention); empty when no
        grasp meets the hand limits (``result.feasible`` false).
    pose : geometry_msgs.msg.PoseStamped or None
        The hand pose (``grasp_pose``); None without a feasible grasp.
    grip_normal : (3,) float array, unit, header frame
        The grip-plane normal, the +z axis of every pose.
    planar_result : GraspResult or None
        For a polygon, the planar solver's result in plane coordinates (origin at the
        frame origin's projection, axes ``plane_axes[0]`` and ``plane_axes[1]``).
    plane_axes : (3, 3) float array or None
        Rows u, v, n of the polygon's plane frame (n = grip_normal).
    markers : visualization_msgs.msg.MarkerArray
        DELETEALL, an arrow per finger, the chord or triangle, the grip center and a text,
        then the ranked alternatives, fading with rank (just DELETEALL without a feasible
        grasp).  Built on first access (after the node has published the poses, so they are
        not delayed by it); the node publishes them only when ``publish_markers`` is true.
    candidates : geometry_msgs.msg.PoseArray
        The hand poses of ``result.candidates``, best first (the best alone when one was
        asked for; empty without a feasible grasp): ``grasp_candidates``.
    shape_key : str
        A digest of the planned shape and its frame (not the stamp): the node warns once
        per shape and settings about an infeasible one.

    """

    result: GraspResult
    poses: PoseArray
    pose: Optional[PoseStamped]
    grip_normal: Optional[np.ndarray]
    planar_result: Optional[GraspResult] = None
    plane_axes: Optional[np.ndarray] = field(default=None)
    marker_builder: Optional[object] = field(default=None, repr=False, compare=False)
    candidates: Optional[PoseArray] = None
    shape_key: str = ''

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


def points_from_cloud(msg):
    """Return the finite x, y, z points of a ``sensor_msgs/PointCloud2``, (k, 3) float64."""
    fields = tuple((f.name, f.offset, f.datatype, f.count) for f in msg.fields)
    data = np.frombuffer(memoryview(msg.data).cast('B'), dtype=np.uint8)
    cloud = cdr.Cloud(header=msg.header, height=msg.height, width=msg.width, fields=fields,
                      is_bigendian=msg.is_bigendian, point_step=msg.point_step,
                      row_step=msg.row_step, data=data, is_dense=msg.is_dense)
    return cdr.cloud_points(cloud)


def cloud_from_points(points, header=None, dtype=np.float32):
    """
    Return an unorganized ``PointCloud2`` of (n, 3) *points*: fields x, y, z of *dtype*.

    *dtype* is float32 (point_step 12, the common sensor layout) or float64 (24).
    """
    arr = np.ascontiguousarray(points, dtype=dtype).reshape(-1, 3)
    size = arr.dtype.itemsize
    kind = PointField.FLOAT32 if size == 4 else PointField.FLOAT64
    msg = PointCloud2(height=1, width=arr.shape[0], is_bigendian=False,
                      point_step=3 * size, row_step=3 * size * arr.shape[0], is_dense=True)
    if header is not None:
        msg.header = copy_header(header)
    msg.fields = [PointField(name=n, offset=k * size, datatype=kind, count=1)
                  for k, n in enumerate('xyz')]
    msg.data = arr.tobytes()
    return msg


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
    fitted = principal_axes(centred)
    normal = plane_normal(points, fitted[2])
    off_plane = float(np.max(np.abs(centred @ normal)))
    if off_plane > tol:
        raise InvalidShapeError(
            f'polygon is not planar: a point lies {off_plane:.3g} from the fitted plane '
            f'(tolerance {tol:.3g})')
    width = float(np.ptp(centred @ fitted[1]))
    if width <= tol:
        raise DegenerateShapeError(
            f'polygon is degenerate: its {n} points are collinear (width {width:.3g})')
    origin = (centroid @ normal) * normal   # projection of the frame origin onto the plane
    axes = plane_axes(normal)
    local = points - origin
    return origin, axes, np.column_stack([local @ axes[0], local @ axes[1]])


def _check_size(count, what, config):
    if count > config.max_vertices:
        raise InvalidShapeError(
            f'{what} has {count} vertices, more than max_vertices={config.max_vertices}')


def _check_config(config):
    if not isinstance(config, PlannerConfig):
        raise InvalidParameterError(f'config must be a PlannerConfig, got {type(config)!r}')


def _mesh_header(header, config):
    return Header(frame_id=config.mesh_frame_id) if header is None else header


def plan_from_bytes(msgtype, data, config, header=None, solver=plan_grasp):
    """
    Plan the shape in one serialized message (a ``raw=True`` subscription's or a bag's).

    Parameters
    ----------
    msgtype : str
        ``'shape_msgs/msg/Mesh'``, ``'geometry_msgs/msg/PolygonStamped'``,
        ``'sensor_msgs/msg/PointCloud2'`` (parsed by :mod:`.cdr`),
        ``'shape_msgs/msg/SolidPrimitive'`` or ``'visualization_msgs/msg/Marker'``
        (deserialized by rclpy).
    data : bytes
        The message's CDR bytes, encapsulation header included.
    config : PlannerConfig
        Planner settings.
    header : std_msgs.msg.Header, optional
        Frame and stamp of the outputs: required in spirit for a Mesh or a SolidPrimitive,
        which have none (a frame of ``config.mesh_frame_id`` and a zero stamp when
        omitted); the message's own header for the others when omitted.
    solver : callable
        :func:`~grasp_planner_ros.plan_grasp` or a stand-in with its signature.

    Returns
    -------
    PlanOutput

    Raises
    ------
    MalformedMessageError
        The bytes are not a valid message of *msgtype*.
    GraspPlanningError
        As :func:`plan_from_message` for the shape they hold.

    """
    _check_config(config)
    if msgtype == cdr.MESH_TYPE:
        vertices, triangles = cdr.parse_mesh(data)
        return plan_mesh_arrays(vertices, triangles, _mesh_header(header, config), config,
                                solver)
    if msgtype == cdr.POLYGON_TYPE:
        own, points = cdr.parse_polygon(data)
        return plan_polygon_points(points, own if header is None else header, config, solver)
    if msgtype == cdr.CLOUD_TYPE:
        cloud = cdr.parse_cloud(data)
        return plan_cloud_points(cdr.cloud_points(cloud),
                                 cloud.header if header is None else header, config, solver)
    if msgtype in _DESERIALIZED:
        return plan_from_message(_deserialize(msgtype, data), config, header, solver)
    raise InvalidParameterError(f'cannot plan messages of type {msgtype!r}')


#: Input types rclpy deserializes: type name -> message class.
_DESERIALIZED = {cdr.PRIMITIVE_TYPE: SolidPrimitive, cdr.MARKER_TYPE: Marker}


def _deserialize(msgtype, data):
    """Return the rclpy message of serialized *data*, or raise MalformedMessageError."""
    try:
        return deserialize_message(bytes(data), _DESERIALIZED[msgtype])
    except Exception as exc:  # noqa: B902 - rclpy raises plain exceptions of several kinds
        raise MalformedMessageError(
            f'{msgtype}: cannot deserialize: {first_line(exc)}') from None


def plan_from_message(msg, config, header=None, solver=plan_grasp):
    """
    Plan the optimum grasp of a shape message.

    Parameters
    ----------
    msg : Mesh, PolygonStamped, PointCloud2, SolidPrimitive or Marker
        The shape, in the frame of *header*.  Polygon points may lie in any plane.  A
        SolidPrimitive is centred at its frame's origin (shape_msgs' convention); a Marker
        must be a TRIANGLE_LIST, its points taken through its scale and pose
        (:func:`~grasp_planner_ros.ros.objects.marker_points`), in its header's frame.
    config : PlannerConfig
        Planner settings.
    header : std_msgs.msg.Header, optional
        As for :func:`plan_from_bytes`.
    solver : callable
        :func:`~grasp_planner_ros.plan_grasp` or a stand-in with its signature.

    Returns
    -------
    PlanOutput

    Raises
    ------
    InvalidShapeError
        Empty mesh or cloud, NaN or infinite coordinates, triangle index out of range,
        non-planar polygon, more vertices than ``config.max_vertices``, a cloud without
        float x, y, z fields, a primitive with bad dimensions or of an unknown type, a
        marker of another type than TRIANGLE_LIST.
    DegenerateShapeError
        Fewer than three points, coincident or collinear polygon, a tiny solid.
    InvalidParameterError
        The message is none of the five types, the config is not a PlannerConfig, or two
        fingers asked of a solid.

    """
    _check_config(config)
    if isinstance(msg, PolygonStamped):
        _check_size(len(msg.polygon.points), 'polygon', config)
        return plan_polygon_points(points_from_polygon(msg),
                                   msg.header if header is None else header, config, solver)
    if isinstance(msg, Mesh):
        _check_size(len(msg.vertices), 'mesh', config)
        vertices, triangles = arrays_from_mesh(msg)
        return plan_mesh_arrays(vertices, triangles, _mesh_header(header, config), config,
                                solver)
    if isinstance(msg, PointCloud2):
        return plan_cloud_points(points_from_cloud(msg),
                                 msg.header if header is None else header, config, solver)
    if isinstance(msg, SolidPrimitive):
        return plan_from_shape(primitive_from_msg(msg), config, _mesh_header(header, config),
                               solver)
    if isinstance(msg, Marker):
        points = marker_points(msg)
        _check_size(points.shape[0], 'marker', config)
        return plan_from_shape(points, config, msg.header if header is None else header,
                               solver)
    raise InvalidParameterError(
        'expected a shape_msgs/Mesh, geometry_msgs/PolygonStamped, sensor_msgs/PointCloud2,'
        f' shape_msgs/SolidPrimitive or visualization_msgs/Marker, got {type(msg).__name__}')


def plan_polygon_points(points, header, config, solver=plan_grasp):
    """
    Plan a polygon given as (n, 3) *points* in any plane of *header*'s frame.

    The grasp is planned in the polygon's own plane (see the module docstring) and the
    output is in the frame of *header*.
    """
    _check_size(points.shape[0], 'polygon', config)
    points = as_point_array(points, dims=(3,), name='polygon')
    origin, axes, pts2 = _polygon_plane(points, config.planarity_tolerance)
    planar = _solve(solver, pts2, config, (origin, axes))
    if not planar.feasible:
        return _output_infeasible(planar, copy_header(header), pts2)
    return _output_planar(planar, origin, axes, copy_header(header), config)


def _solve(solver, shape, config, plane_frame=None):
    """
    Call *solver* with the config's settings; hand options only when set (else as before).

    A planar *shape* (plane coordinates of *plane_frame* = (origin (3,), axes (3, 3) rows
    u, v, n), header frame) gets the support plane in its own coordinates.
    """
    hand = {k: v for k, v in hand_options(config).items()
            if v is not None and v != _NO_HAND[k]}
    if plane_frame is not None and 'support_plane' in hand:
        plane = _plane_in(hand.pop('support_plane'), hand.pop('clearance', 0.0), *plane_frame,
                          shape)
        if isinstance(plane, str):
            hull = planar_hull_size(shape)
            return infeasible(2, config.fingers, config.friction, config.norm,
                              config.criterion, plane, hull, time.perf_counter())
        hand.update(plane)
    return solver(shape, fingers=config.fingers, friction=config.friction, norm=config.norm,
                  criterion=config.criterion, **hand)


#: plan_grasp's values of the hand options that mean "not set".
_NO_HAND = {'min_opening': None, 'max_opening': None, 'max_span': None, 'support_plane': None,
            'clearance': 0.0, 'torsional_friction': 0.0, 'approach': (0.0, 0.0, -1.0),
            'candidates': 1}


def planar_hull_size(points2):
    """Return the number of hull vertices of (n, 2) *points2* (for an infeasible report)."""
    from ..core.planar import convex_hull_2d
    centred = np.asarray(points2, dtype=np.float64)
    return int(convex_hull_2d(centred - centred.mean(axis=0)).shape[0])


def _plane_in(plane, clearance, origin, axes, points2):
    """
    Return the support plane (a b c d, header frame) as plan_grasp's keywords for a planar shape.

    In plane coordinates x (header point origin + x0 u + x1 v) it is (n.u) x0 + (n.v) x1 +
    (n.origin + d) >= 0.  A support plane parallel to the shape's holds every point at the
    same height: then no plane at all ({}) when that height meets the clearance, else the
    one-line reason no grasp exists (a str).
    """
    coef = np.asarray(plane, dtype=np.float64)
    normal = coef[:3] / np.linalg.norm(coef[:3])
    offset = float(coef[3] / np.linalg.norm(coef[:3]))
    inplane = np.array([normal @ axes[0], normal @ axes[1]])
    height = float(normal @ origin + offset)
    if np.linalg.norm(inplane) > ANGLE_TOL:
        return {'support_plane': (float(inplane[0]), float(inplane[1]), height),
                'clearance': clearance}
    radius = float(np.max(np.linalg.norm(points2 - points2.mean(axis=0), axis=1)))
    if height - clearance >= -REL_LIMIT_ROUNDING * radius:
        return {}
    return (f'support_plane and clearance exclude every contact: the shape lies in a plane '
            f'parallel to the support plane, {height:.6g} above it (clearance '
            f'{clearance:.6g})')


def plan_mesh_arrays(vertices, triangles, header, config, solver=plan_grasp):
    """
    Plan the vertices a mesh's triangles use, (n, 3) float and (m, 3) int, header frame.

    Vertices no triangle uses are ignored, even if not finite.

    Raises
    ------
    InvalidShapeError
        No vertices or no triangles, more than ``max_vertices``, a used vertex not finite,
        or a triangle index out of range.
    GraspPlanningError
        Whatever the solver raises for the used vertices (two fingers on a solid, ...).

    """
    _check_size(vertices.shape[0], 'mesh', config)
    if not vertices.shape[0] or not triangles.shape[0]:
        raise InvalidShapeError(
            f'mesh is empty: {vertices.shape[0]} vertices, {triangles.shape[0]} triangles')
    if triangles.min() < 0 or triangles.max() >= vertices.shape[0]:
        bad = int(np.argmax((triangles.max(axis=1) >= vertices.shape[0])
                            | (triangles.min(axis=1) < 0)))
        raise InvalidShapeError(
            f'mesh triangle {bad} has vertex index {int(triangles[bad].max())}, '
            f'out of range for {vertices.shape[0]} vertices')
    # Only the vertices used by a triangle belong to the surface (a mask: no sort).
    used = np.zeros(vertices.shape[0], dtype=bool)
    used[triangles.ravel()] = True
    surface = as_point_array(vertices[used], dims=(3,), name='mesh vertices')
    return plan_from_shape(surface, config, header, solver)


def plan_cloud_points(points, header, config, solver=plan_grasp):
    """
    Plan a point cloud's finite (k, 3) *points*, header frame, outliers removed first.

    With ``config.cloud_outlier_filter`` the statistical outlier filter
    (:func:`~grasp_planner_ros.core.outliers.remove_outliers`) runs before the hull.

    Raises
    ------
    InvalidShapeError
        No points, or more than ``max_vertices``.
    GraspPlanningError
        Whatever the solver raises for the points kept (two fingers on a solid, ...).

    """
    _check_size(points.shape[0], 'point cloud', config)
    if not points.shape[0]:
        raise InvalidShapeError('point cloud has no finite points')
    if config.cloud_outlier_filter:
        points = remove_outliers(points, neighbours=config.cloud_outlier_neighbours,
                                 std_ratio=config.cloud_outlier_std_ratio)
    return plan_from_shape(points, config, header, solver)


def plan_from_shape(shape, config, header, solver=plan_grasp):
    """
    Plan a shape from :func:`~grasp_planner_ros.core.shapes.load_shape`, build the messages.

    Parameters
    ----------
    shape : (n, 2) array, (n, 3) array, trimesh.Trimesh or Primitive
        A polygon in the xy-plane of *header*, a point set, a mesh or a solid primitive,
        header frame.
    config : PlannerConfig
        Planner settings.
    header : std_msgs.msg.Header
        Frame and stamp of the outputs.
    solver : callable
        :func:`~grasp_planner_ros.plan_grasp` or a stand-in with its signature.

    Raises
    ------
    GraspPlanningError
        Whatever :func:`~grasp_planner_ros.plan_grasp` raises for the shape.

    """
    if hasattr(shape, 'vertices') and hasattr(shape, 'faces'):
        _check_size(len(shape.vertices), 'mesh', config)
    elif not isinstance(shape, Primitive):
        _check_size(len(shape), 'shape', config)
    flat = not isinstance(shape, Primitive) and not hasattr(shape, 'faces') \
        and np.shape(shape)[-1:] == (2,)
    result = _solve(solver, shape, config, (np.zeros(3), np.eye(3)) if flat else None)
    if not result.feasible:
        return _output_infeasible(result, copy_header(header), shape)
    if result.dimension == 2:
        return _output_planar(result, np.zeros(3), np.eye(3), copy_header(header), config)
    return output_from_result(result, copy_header(header), config)


def _output_infeasible(result, header, shape):
    """Return the output of a plan no grasp of the hand meets: empty PoseArrays, no pose."""
    if isinstance(shape, Primitive) or hasattr(shape, 'faces'):
        content = repr(shape).encode() if isinstance(shape, Primitive) \
            else np.ascontiguousarray(shape.vertices, dtype=np.float64).tobytes()
    else:
        content = np.ascontiguousarray(shape, dtype=np.float64).tobytes()
    digest = hashlib.sha1(header.frame_id.encode() + b'\0' + content).hexdigest()
    return PlanOutput(result=result, poses=PoseArray(header=copy_header(header)), pose=None,
                      grip_normal=None, marker_builder=partial(clear_markers, header),
                      candidates=PoseArray(header=copy_header(header)), shape_key=digest)


def _output_planar(planar, origin, axes, header, config):
    """Map a planar result (plane coordinates) to the header frame and build the output."""
    u, v, normal = axes

    def lift(p2):
        return origin + p2[..., 0:1] * u + p2[..., 1:2] * v

    def turn(d2):
        return d2[..., 0:1] * u + d2[..., 1:2] * v

    def lifted(one):
        return replace(one,
                       contacts=frozen_array(lift(one.contacts)),
                       normals=frozen_array(turn(one.normals)),
                       grip_center=frozen_array(lift(one.grip_center[None, :])[0]),
                       prism_axis=frozen_array(normal))

    result = replace(lifted(planar),
                     candidates=tuple(lifted(c) for c in planar.candidates))
    out = output_from_result(result, header, config)
    return replace(out, planar_result=planar, plane_axes=frozen_array(axes))


def output_from_result(result, header, config):
    """
    Build the PoseArray, the hand pose and (lazily) the MarkerArray of a 3-D *result*.

    Parameters
    ----------
    result : GraspResult
        Contacts, normals and grip center as (k, 3), (k, 3), (3,), header frame, and
        ``prism_axis`` the grip-plane normal, +z of every pose.
    header : std_msgs.msg.Header
        Frame and stamp of the outputs.
    config : PlannerConfig
        Planner settings (marker size).

    Raises
    ------
    DegenerateShapeError
        A non-finite or degenerate result (never published).

    """
    contacts = np.asarray(result.contacts, dtype=np.float64)
    pushes = np.asarray(result.normals, dtype=np.float64)
    center = np.asarray(result.grip_center, dtype=np.float64)
    if result.prism_axis is None:
        raise DegenerateShapeError('planner returned a grasp without a grip normal')
    grip_normal = np.asarray(result.prism_axis, dtype=np.float64)
    grip_normal = grip_normal / np.linalg.norm(grip_normal)
    if not (np.isfinite(contacts).all() and np.isfinite(pushes).all()
            and np.isfinite(center).all() and np.isfinite(grip_normal).all()):
        raise DegenerateShapeError('planner returned a non-finite grasp; nothing published')
    rotations = [finger_frame(n, grip_normal) for n in pushes]
    poses = PoseArray(header=copy_header(header),
                      poses=[pose_from_frame(c, r) for c, r in zip(contacts, rotations)])
    builder = partial(grasp_markers, result, contacts, rotations, center, grip_normal,
                      copy_header(header), config.marker_scale,
                      alternatives=partial(_alternatives, result))
    return PlanOutput(result=result, poses=poses, pose=hand_pose(result, copy_header(header)),
                      grip_normal=frozen_array(grip_normal), marker_builder=builder,
                      candidates=candidate_poses(result, copy_header(header)))


def _alternatives(result):
    """Return (result, contacts, finger frames, grip center, grip normal) of each alternative."""
    out = []
    for cand in result.candidates[1:]:
        normal = np.asarray(cand.prism_axis, dtype=np.float64)
        normal = normal / np.linalg.norm(normal)
        out.append((cand, np.asarray(cand.contacts), [finger_frame(n, normal)
                                                      for n in cand.normals],
                    np.asarray(cand.grip_center), normal))
    return out
