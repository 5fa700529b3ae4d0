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

"""Message conversions and markers: round trips, pose convention, plane fitting, bad input."""

from geometry_msgs.msg import PolygonStamped, PoseArray
from grasp_planner_ros import plan_grasp
from grasp_planner_ros.core.errors import (DegenerateShapeError, GraspPlanningError,
                                           InvalidParameterError, InvalidShapeError)
from grasp_planner_ros.core.pose import matrix_from_quaternion, quaternion_from_matrix
from grasp_planner_ros.ros.conversions import (arrays_from_mesh, mesh_from_arrays,
                                               plan_from_message, plan_from_shape,
                                               points_from_polygon, polygon_from_points)
from grasp_planner_ros.ros.params import PlannerConfig
from grasp_planner_ros.ros.poses import (finger_frame, frame_from_pose, grasp_from_poses,
                                         pose_from_frame)
import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from std_msgs.msg import Header
import trimesh
from visualization_msgs.msg import Marker


def _header(frame='f', sec=3, nanosec=4):
    h = Header(frame_id=frame)
    h.stamp.sec, h.stamp.nanosec = sec, nanosec
    return h


def _f32(arr):
    return np.asarray(arr, dtype=np.float32).astype(np.float64)


def _rotations():
    rots = list(Rotation.random(50, random_state=0).as_matrix())
    # 180-degree turns and the identity exercise every branch of Shepperd's method.
    rots += [np.eye(3), np.diag([1.0, -1.0, -1.0]), np.diag([-1.0, 1.0, -1.0]),
             np.diag([-1.0, -1.0, 1.0])]
    return rots


@pytest.mark.parametrize('rot', _rotations())
def test_quaternion_round_trip_against_scipy(rot):
    q = quaternion_from_matrix(rot)
    oracle = Rotation.from_matrix(rot).as_quat()      # (x, y, z, w), independent code
    assert min(np.abs(q - oracle).max(), np.abs(q + oracle).max()) < 1e-12
    assert abs(np.linalg.norm(q) - 1.0) < 1e-15 and q[3] >= 0.0
    np.testing.assert_allclose(matrix_from_quaternion(q), rot, atol=1e-12)


def test_pose_round_trip():
    rng = np.random.default_rng(1)
    for rot in Rotation.random(20, random_state=1).as_matrix():
        pos = rng.normal(size=3)
        got_pos, got_rot = frame_from_pose(pose_from_frame(pos, rot))
        assert np.array_equal(got_pos, pos)
        np.testing.assert_allclose(got_rot, rot, atol=1e-12)


def test_polygon_round_trip_is_exact():
    pts = _f32(np.random.default_rng(2).normal(size=(17, 3)))
    msg = polygon_from_points(pts, _header())
    assert np.array_equal(points_from_polygon(msg), pts)
    assert msg.header.frame_id == 'f' and msg.header.stamp.nanosec == 4
    flat = _f32(np.random.default_rng(3).normal(size=(5, 2)))
    assert np.array_equal(points_from_polygon(polygon_from_points(flat))[:, :2], flat)


def test_mesh_round_trip_is_exact():
    mesh = trimesh.creation.icosphere(subdivisions=1)
    vertices, triangles = arrays_from_mesh(mesh_from_arrays(mesh.vertices, mesh.faces))
    assert np.array_equal(vertices, mesh.vertices)
    assert np.array_equal(triangles, mesh.faces)


def _random_polygon(seed, count=30):
    rng = np.random.default_rng(seed)
    angles = np.sort(rng.uniform(0.0, 2.0 * np.pi, count))
    r = rng.uniform(0.5, 1.0, count)
    return _f32(np.column_stack([r * np.cos(angles), r * np.sin(angles)]))


def _matched(got, expect):
    """Index order of *got*'s rows that best matches *expect* (finger order is arbitrary)."""
    import itertools
    return list(min(itertools.permutations(range(len(got))),
                    key=lambda p: np.abs(got[list(p)] - expect).max()))


@pytest.mark.parametrize('fingers', [2, 3])
def test_xy_polygon_is_bit_identical_to_core(fingers):
    pts = _random_polygon(4)
    config = PlannerConfig(fingers=fingers)
    out = plan_from_message(polygon_from_points(pts, _header()), config)
    expect = plan_grasp(pts, fingers=fingers)
    assert np.array_equal(out.result.contacts[:, :2], expect.contacts)
    assert np.array_equal(out.result.normals[:, :2], expect.normals)
    assert not out.result.contacts[:, 2].any()
    assert out.result.q1 == expect.q1 and out.result.category == expect.category
    assert np.array_equal(out.grip_normal, [0.0, 0.0, 1.0])
    assert out.poses.header.frame_id == 'f' and out.poses.header.stamp.sec == 3
    contacts, pushes, normals = grasp_from_poses(out.poses)
    assert np.array_equal(contacts, out.result.contacts)
    np.testing.assert_allclose(pushes, out.result.normals, atol=1e-15)
    np.testing.assert_allclose(normals, np.tile([0.0, 0.0, 1.0], (fingers, 1)), atol=1e-15)


@pytest.mark.parametrize('seed', range(5))
def test_polygon_in_any_plane(seed):
    pts2 = _random_polygon(10 + seed)
    rot = Rotation.random(random_state=seed).as_matrix()
    offset = np.random.default_rng(seed).normal(size=3) * 10.0
    pts3 = pts2 @ rot[:, :2].T + offset
    out = plan_from_message(polygon_from_points(pts3, _header()), PlannerConfig())
    expect = plan_grasp(pts2)
    normal = rot[:, 2] if rot[2, 2] > 0.0 else -rot[:, 2]   # oriented towards +z
    np.testing.assert_allclose(out.grip_normal, normal, atol=1e-5)
    order = _matched(out.result.contacts, expect.contacts @ rot[:, :2].T + offset)
    np.testing.assert_allclose(out.result.contacts[order],
                               expect.contacts @ rot[:, :2].T + offset, atol=1e-4)
    np.testing.assert_allclose(out.result.normals[order], expect.normals @ rot[:, :2].T,
                               atol=1e-4)
    assert out.result.q1 == pytest.approx(expect.q1, rel=1e-4)
    assert out.result.outer_side == pytest.approx(expect.outer_side, rel=1e-5)


def test_pose_convention_frames():
    out = plan_from_message(polygon_from_points(_random_polygon(20), _header()),
                            PlannerConfig())
    for pose, push in zip(out.poses.poses, out.result.normals):
        _, rot = frame_from_pose(pose)
        np.testing.assert_allclose(rot.T @ rot, np.eye(3), atol=1e-12)
        assert np.linalg.det(rot) == pytest.approx(1.0)
        np.testing.assert_allclose(rot[:, 0], push, atol=1e-12)      # +x: push direction
        np.testing.assert_allclose(rot[:, 2], out.grip_normal, atol=1e-12)
    with pytest.raises(DegenerateShapeError):
        finger_frame([0.0, 0.0, 1.0], [0.0, 0.0, 1.0])
    for normal in ([0.0, 0.0, 0.0], [np.nan, 0.0, 1.0], [np.inf, 0.0, 0.0]):
        with pytest.raises(DegenerateShapeError, match='grip normal'):
            finger_frame([1.0, 0.0, 0.0], normal)


def test_markers_describe_the_grasp():
    out = plan_from_message(polygon_from_points(_random_polygon(21), _header('m', 9)),
                            PlannerConfig())
    markers = out.markers.markers
    assert markers[0].action == Marker.DELETEALL
    assert all(m.header.frame_id == 'm' and m.header.stamp.sec == 9 for m in markers)
    arrows = [m for m in markers[1:] if m.type == Marker.ARROW]
    assert len(arrows) == 3
    for arrow, c, n in zip(arrows, out.result.contacts, out.result.normals):
        tail, tip = (np.array([p.x, p.y, p.z]) for p in arrow.points)
        np.testing.assert_allclose(tip, c, atol=1e-12)              # ends at the contact
        direction = (tip - tail) / np.linalg.norm(tip - tail)
        np.testing.assert_allclose(direction, n, atol=1e-12)        # pushes inward
    (strip,) = [m for m in markers if m.type == Marker.LINE_STRIP]
    corners = np.array([[p.x, p.y, p.z] for p in strip.points])
    assert np.array_equal(corners[0], corners[-1])
    sides = np.linalg.norm(np.diff(corners, axis=0), axis=1)
    np.testing.assert_allclose(sides, out.result.outer_side, rtol=1e-9)  # equilateral, s_o
    for c in out.result.contacts:                 # every contact lies on a side
        dist = []
        for a, b in zip(corners[:-1], corners[1:]):
            t = np.clip((c - a) @ (b - a) / ((b - a) @ (b - a)), 0.0, 1.0)
            dist.append(np.linalg.norm(a + t * (b - a) - c))
        assert min(dist) < 1e-9
    (dot,) = [m for m in markers if m.type == Marker.SPHERE]
    p = dot.pose.position
    np.testing.assert_allclose([p.x, p.y, p.z], out.result.grip_center, atol=1e-12)
    (text,) = [m for m in markers if m.type == Marker.TEXT_VIEW_FACING]
    assert 'Q1=' in text.text and 'Q2=' in text.text


def test_two_finger_markers_draw_the_chord():
    out = plan_from_message(polygon_from_points(_random_polygon(22), _header()),
                            PlannerConfig(fingers=2, marker_scale=0.5))
    (strip,) = [m for m in out.markers.markers if m.type == Marker.LINE_STRIP]
    ends = np.array([[p.x, p.y, p.z] for p in strip.points])
    np.testing.assert_allclose(ends, out.result.contacts, atol=1e-12)


def test_explicit_header_wins():
    msg = polygon_from_points(_random_polygon(23), _header('own', 1))
    out = plan_from_message(msg, PlannerConfig(), header=_header('other', 2, 0))
    assert out.poses.header.frame_id == 'other' and out.poses.header.stamp.sec == 2
    assert msg.header.frame_id == 'own'


def test_mesh_matches_core_and_defaults_frame():
    mesh = trimesh.creation.box(extents=(0.5, 0.3, 0.2))
    config = PlannerConfig(mesh_frame_id='obj')
    out = plan_from_message(mesh_from_arrays(mesh.vertices, mesh.faces), config)
    expect = plan_grasp(np.asarray(mesh.vertices))
    assert out.poses.header.frame_id == 'obj'
    assert np.array_equal(out.result.contacts, expect.contacts)
    assert np.array_equal(out.grip_normal, expect.prism_axis / np.linalg.norm(
        expect.prism_axis))
    _, pushes, normals = grasp_from_poses(out.poses)
    np.testing.assert_allclose(normals, np.tile(expect.prism_axis, (3, 1)), atol=1e-9)
    np.testing.assert_allclose(pushes, expect.normals, atol=1e-9)


def test_messages_are_deterministic():
    msg = polygon_from_points(_random_polygon(24), _header())
    a = plan_from_message(msg, PlannerConfig())
    b = plan_from_message(msg, PlannerConfig())
    assert a.poses == b.poses and a.markers == b.markers


def test_plan_from_shape_planar_array_is_xy_plane():
    pts = _random_polygon(25)
    out = plan_from_shape(pts, PlannerConfig(), _header())
    assert np.array_equal(out.result.contacts[:, :2], plan_grasp(pts).contacts)
    assert isinstance(out.poses, PoseArray)


def _bad_cases():
    box = trimesh.creation.box()
    pts = _random_polygon(30)
    tilted = np.column_stack([pts, np.zeros(len(pts))])
    tilted[5, 2] = 1e-3
    nan = tilted.copy()
    nan[2, 1] = np.nan
    inf = np.array(box.vertices)
    inf[3, 0] = -np.inf
    faces = np.array(box.faces)
    faces[7, 1] = 8
    line = np.outer(np.linspace(0.0, 1.0, 6), [0.3, 0.5, 0.7]) + 4.0
    return [
        ('empty mesh', mesh_from_arrays(np.zeros((0, 3)), np.zeros((0, 3))),
         InvalidShapeError, 'empty'),
        ('no triangles', mesh_from_arrays(box.vertices, np.zeros((0, 3))),
         InvalidShapeError, 'empty'),
        ('inf vertex', mesh_from_arrays(inf, box.faces), InvalidShapeError, 'infinite'),
        ('index out of range', mesh_from_arrays(box.vertices, faces), InvalidShapeError,
         'out of range'),
        ('empty polygon', PolygonStamped(), InvalidShapeError, 'empty'),
        ('nan polygon', polygon_from_points(nan), InvalidShapeError, 'NaN'),
        ('non-planar', polygon_from_points(tilted), InvalidShapeError, 'not planar'),
        ('collinear tilted line', polygon_from_points(line), DegenerateShapeError,
         'collinear'),
        ('coincident', polygon_from_points([[2.0, 1.0]] * 5), DegenerateShapeError,
         'coincide'),
        ('two points', polygon_from_points([[0.0, 0.0], [1.0, 0.0]]), DegenerateShapeError,
         'at least 3'),
        ('too many', polygon_from_points(_random_polygon(31, 40)), InvalidShapeError,
         'max_vertices'),
        ('too many mesh', mesh_from_arrays(np.asarray(box.vertices), box.faces),
         InvalidShapeError, 'max_vertices'),
    ]


@pytest.mark.parametrize('name, msg, error, words', _bad_cases(),
                         ids=[c[0] for c in _bad_cases()])
def test_bad_messages_raise_one_line_errors(name, msg, error, words):
    limit = 30 if name == 'too many' else (7 if name == 'too many mesh' else 1000)
    with pytest.raises(error, match=words) as info:
        plan_from_message(msg, PlannerConfig(max_vertices=limit))
    assert '\n' not in str(info.value)
    assert isinstance(info.value, GraspPlanningError)


def test_float32_rounding_of_tilted_plane_is_accepted():
    # Far from the origin, float32 rounding alone exceeds REL_PLANARITY * radius.
    pts2 = _random_polygon(40) * 0.05
    rot = Rotation.from_euler('xyz', [0.4, 0.7, 0.1]).as_matrix()
    pts3 = pts2 @ rot[:, :2].T + [100.0, -50.0, 20.0]
    out = plan_from_message(polygon_from_points(pts3), PlannerConfig())
    assert out.result.force_closure


def test_rejects_other_messages_and_configs():
    with pytest.raises(InvalidParameterError, match='expected'):
        plan_from_message(Header(), PlannerConfig())
    with pytest.raises(InvalidParameterError, match='PlannerConfig'):
        plan_from_message(PolygonStamped(), {'fingers': 3})
