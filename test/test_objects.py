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

"""SolidPrimitive and TRIANGLE_LIST Marker messages to core descriptions (no DDS)."""

import math

from geometry_msgs.msg import Point, Point32, Pose, Quaternion, Vector3
from grasp_planner_ros import InvalidShapeError
from grasp_planner_ros.core.primitives import make_primitive
from grasp_planner_ros.ros.objects import marker_points, MARKER_TYPE_NAMES, primitive_from_msg
import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from shape_msgs.msg import SolidPrimitive
from visualization_msgs.msg import Marker

NAN, INF = float('nan'), float('inf')


def _one_line(exc_info, *words):
    text = str(exc_info.value)
    assert '\n' not in text, text
    for word in words:
        assert word in text, text


def _solid(kind, dims, polygon=()):
    msg = SolidPrimitive(type=kind, dimensions=[float(d) for d in dims])
    msg.polygon.points = [Point32(x=float(x), y=float(y), z=0.25) for x, y in polygon]
    return msg


TRIANGLE = [(0.0, 0.0), (1.0, 0.0), (0.25, 0.5)]


@pytest.mark.parametrize('msg_type, dims, kind, polygon', [
    (SolidPrimitive.BOX, (1.0, 0.6, 0.3), 'box', None),
    (SolidPrimitive.SPHERE, (0.7,), 'sphere', None),
    (SolidPrimitive.CYLINDER, (2.0, 0.5), 'cylinder', None),
    (SolidPrimitive.CONE, (1.5, 0.25), 'cone', None),
    (SolidPrimitive.PRISM, (0.4,), 'prism', TRIANGLE),
])
def test_every_primitive_type(msg_type, dims, kind, polygon):
    p = primitive_from_msg(_solid(msg_type, dims, polygon or ()))
    assert p == make_primitive(kind, dims, polygon)
    assert p.dimensions == dims


def test_polygon_is_ignored_off_a_prism():
    assert primitive_from_msg(_solid(SolidPrimitive.BOX, (1, 2, 3), TRIANGLE)) == \
        make_primitive('box', (1, 2, 3))


def test_prism_polygon_takes_x_and_y():
    p = primitive_from_msg(_solid(SolidPrimitive.PRISM, (1.0,), TRIANGLE))
    assert p.polygon.shape == (3, 2)
    # Point32 is float32: 0.25 and 0.5 are exact.
    assert np.array_equal(p.polygon, TRIANGLE)


BAD_SOLIDS = {
    'type 0': ((0, (1.0,)), 'SolidPrimitive type 0 is not one of BOX (1)'),
    'type 6': ((6, (1.0,)), 'SolidPrimitive type 6'),
    'box 2 dims': ((SolidPrimitive.BOX, (1.0, 2.0)), 'takes 3 dimension'),
    'sphere none': ((SolidPrimitive.SPHERE, ()), 'takes 1 dimension'),
    'cylinder 3 dims': ((SolidPrimitive.CYLINDER, (1.0, 2.0, 3.0)), 'takes 2 dimension'),
    'negative': ((SolidPrimitive.CONE, (1.0, -1.0)), 'cone radius must be finite and > 0'),
    'zero': ((SolidPrimitive.BOX, (1.0, 0.0, 1.0)), 'box y must be finite and > 0'),
    'nan': ((SolidPrimitive.SPHERE, (NAN,)), 'sphere radius must be finite'),
    'inf': ((SolidPrimitive.CYLINDER, (INF, 1.0)), 'cylinder height must be finite'),
    'prism no points': ((SolidPrimitive.PRISM, (1.0,)), 'at least 3 points'),
    'prism collinear': ((SolidPrimitive.PRISM, (1.0,), [(0, 0), (1, 1), (2, 2)]), 'collinear'),
    'prism nan': ((SolidPrimitive.PRISM, (1.0,), [(0, 0), (1, 0), (NAN, 1)]), 'point 2'),
}


@pytest.mark.parametrize('args, words', BAD_SOLIDS.values(), ids=BAD_SOLIDS.keys())
def test_bad_primitives(args, words):
    with pytest.raises(InvalidShapeError) as info:
        primitive_from_msg(_solid(*args))
    _one_line(info, words)


def _marker(points, scale=(1.0, 1.0, 1.0), position=(0.0, 0.0, 0.0),
            orientation=(0.0, 0.0, 0.0, 1.0), marker_type=Marker.TRIANGLE_LIST,
            action=Marker.ADD):
    msg = Marker(type=marker_type, action=action)
    msg.points = [Point(x=float(x), y=float(y), z=float(z)) for x, y, z in points]
    msg.scale = Vector3(x=float(scale[0]), y=float(scale[1]), z=float(scale[2]))
    x, y, z, w = (float(v) for v in orientation)
    msg.pose = Pose(position=Point(x=float(position[0]), y=float(position[1]),
                                   z=float(position[2])),
                    orientation=Quaternion(x=x, y=y, z=z, w=w))
    return msg


@pytest.mark.parametrize('seed', range(4))
def test_marker_pose_and_scale_against_scipy(seed):
    rng = np.random.default_rng(seed)
    points = rng.normal(size=(3 * int(rng.integers(1, 20)), 3))
    scale = rng.uniform(0.1, 5.0, 3) * rng.choice([-1.0, 1.0], 3)   # anisotropic, mirrored
    position = rng.normal(scale=10.0, size=3)
    quaternion = rng.normal(size=4) * rng.uniform(0.01, 100.0)     # not normalised
    got = marker_points(_marker(points, scale, position, quaternion))
    expected = Rotation.from_quat(quaternion).apply(points * scale) + position
    assert got.shape == points.shape
    assert np.allclose(got, expected, rtol=1e-12, atol=1e-12)


def test_marker_identity_and_modify():
    tri = [(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0)]
    out = marker_points(_marker(tri, action=Marker.MODIFY))
    assert np.array_equal(out, tri)
    assert out.dtype == np.float64


def test_marker_type_names_match_the_message():
    for number, name in enumerate(MARKER_TYPE_NAMES):
        assert getattr(Marker, name) == number


TRI = [(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0)]


@pytest.mark.parametrize('number', [n for n in range(len(MARKER_TYPE_NAMES))
                                    if n != Marker.TRIANGLE_LIST] + [42])
def test_marker_other_types_refused(number):
    with pytest.raises(InvalidShapeError) as info:
        marker_points(_marker(TRI, marker_type=number))
    name = MARKER_TYPE_NAMES[number] if number < len(MARKER_TYPE_NAMES) else 'unknown'
    _one_line(info, f'marker type {number} ({name}) is not TRIANGLE_LIST (11)')


BAD_MARKERS = {
    'delete': ({'action': Marker.DELETE}, 'marker action 2 (DELETE)'),
    'deleteall': ({'action': Marker.DELETEALL}, 'marker action 3 (DELETEALL)'),
    'action 1': ({'action': 1}, 'marker action 1 (unknown)'),
    'no points': ({'points': []}, 'got 0'),
    'four points': ({'points': TRI + [(1.0, 1.0, 1.0)]}, 'multiple of 3 points, got 4'),
    'scale x zero': ({'scale': (0.0, 1.0, 1.0)}, 'scale.x must be finite and non-zero'),
    'scale y nan': ({'scale': (1.0, NAN, 1.0)}, 'scale.y'),
    'scale z inf': ({'scale': (1.0, 1.0, -INF)}, 'scale.z'),
    'point nan': ({'points': TRI[:2] + [(0.0, NAN, 0.0)]}, 'marker point 2 is not finite'),
    'point inf': ({'points': [(INF, 0.0, 0.0)] + TRI[1:]}, 'marker point 0 is not finite'),
    'position nan': ({'position': (0.0, NAN, 0.0)}, 'position is not finite'),
    'orientation inf': ({'orientation': (0.0, 0.0, INF, 1.0)}, 'orientation is not finite'),
    'zero quaternion': ({'orientation': (0.0, 0.0, 0.0, 0.0)}, 'zero quaternion'),
}


@pytest.mark.parametrize('kwargs, words', BAD_MARKERS.values(), ids=BAD_MARKERS.keys())
def test_marker_refusals(kwargs, words):
    kwargs = {'points': TRI, **kwargs}
    with pytest.raises(InvalidShapeError) as info:
        marker_points(_marker(**kwargs))
    _one_line(info, words)


def test_tiny_quaternion_is_normalised():
    q = np.array([0.0, 0.0, math.sin(0.3), math.cos(0.3)]) * 1e-200
    got = marker_points(_marker(TRI, orientation=q))
    assert np.allclose(got, Rotation.from_rotvec([0.0, 0.0, 0.6]).apply(TRI), atol=1e-15)
