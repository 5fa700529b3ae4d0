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

"""The hand pose, the grip-plane frame of flat inputs, and the certificate in results."""

from dataclasses import replace
import json

from grasp_planner_ros import DegenerateShapeError, plan_grasp
from grasp_planner_ros.core.pose import (hand_frame, matrix_from_quaternion, plane_axes,
                                         plane_normal, quaternion_from_matrix)
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

RHOMBUS = np.array([[2.0, 0.0, 0.0], [0.0, 1.0, 0.0], [-2.0, 0.0, 0.0], [0.0, -1.0, 0.0]])


def test_quaternions_agree_with_scipy():
    for seed in range(50):
        rotation = Rotation.random(random_state=seed)
        q = quaternion_from_matrix(rotation.as_matrix())
        expect = rotation.as_quat()                  # scipy orders (x, y, z, w) too
        expect = -expect if expect[3] < 0 else expect
        np.testing.assert_allclose(q, expect, atol=1e-12)
        np.testing.assert_allclose(matrix_from_quaternion(q), rotation.as_matrix(), atol=1e-12)


@pytest.mark.parametrize('fingers', [2, 3])
def test_hand_pose_follows_the_convention(fingers):
    rng = np.random.default_rng(fingers)
    pts = rng.normal(size=(40, 2))
    result = plan_grasp(pts, fingers=fingers)
    position, quaternion = result.grasp_pose
    rotation = Rotation.from_quat(quaternion).as_matrix()
    origin = result.contacts.mean(axis=0) if fingers == 2 else result.grip_center
    np.testing.assert_allclose(position, np.append(origin, 0.0), atol=1e-12)
    np.testing.assert_allclose(rotation[:, 2], [0.0, 0.0, 1.0], atol=1e-12)
    toward = result.contacts[0] - origin
    np.testing.assert_allclose(rotation[:2, 0], toward / np.linalg.norm(toward), atol=1e-12)
    assert np.linalg.det(rotation) == pytest.approx(1.0)


def test_hand_pose_of_a_solid_uses_the_prism_axis():
    rng = np.random.default_rng(5)
    result = plan_grasp(rng.normal(size=(200, 3)) * [3.0, 2.0, 1.0])
    position, quaternion = result.grasp_pose
    rotation = Rotation.from_quat(quaternion).as_matrix()
    np.testing.assert_allclose(position, result.grip_center, atol=1e-12)
    np.testing.assert_allclose(rotation[:, 2], result.prism_axis, atol=1e-12)
    reach = result.contacts[0] - result.grip_center
    assert reach @ rotation[:, 0] > 0.0 and abs(reach @ rotation[:, 1]) < 1e-9


def test_hand_frame_refuses_a_finger_on_the_axis():
    with pytest.raises(DegenerateShapeError, match='direction to finger 1 is parallel'):
        hand_frame(np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]),
                   np.zeros(3), [0.0, 0.0, 1.0])


@pytest.mark.parametrize('fingers', [2, 3])
def test_flat_points_get_the_plane_normal_toward_plus_z(fingers):
    # The rhombus in 3-D: the normal is +z exactly, also with two fingers (it was an
    # in-plane axis when the chord lay along a frame axis).
    for points in (RHOMBUS, RHOMBUS[::-1], RHOMBUS + [0.0, 0.0, -3.0]):
        result = plan_grasp(points, fingers=fingers)
        assert result.prism_axis.tolist() == [0.0, 0.0, 1.0]
    assert plan_grasp(RHOMBUS, fingers=2).chord_length == pytest.approx(4.0)


def test_tilted_flat_points_get_an_oriented_fitted_normal():
    rotation = Rotation.from_euler('xyz', [0.4, -0.3, 0.2]).as_matrix()
    for sign in (1.0, -1.0):
        points = (RHOMBUS * [1.0, sign, 1.0]) @ rotation.T
        result = plan_grasp(points, fingers=2)
        expect = rotation[:, 2] if rotation[2, 2] > 0 else -rotation[:, 2]
        np.testing.assert_allclose(result.prism_axis, expect, atol=1e-12)


def test_plane_frame_is_right_handed_and_exact_on_axis_planes():
    pts = np.array([[0.0, 1.0, 5.0], [2.0, 0.0, 5.0], [1.0, 3.0, 5.0]])
    normal = plane_normal(pts, [1e-17, 1e-17, -1.0])
    assert normal.tolist() == [0.0, 0.0, 1.0]
    axes = plane_axes(normal)
    assert axes.tolist() == np.eye(3).tolist()
    tilted = plane_axes(np.array([0.0, 0.6, 0.8]))
    np.testing.assert_allclose(tilted @ tilted.T, np.eye(3), atol=1e-15)
    assert np.linalg.det(tilted) == pytest.approx(1.0)


def test_results_say_whether_they_are_certified():
    planar = plan_grasp(RHOMBUS[:, :2], fingers=3)
    assert planar.upper_bound == planar.outer_side == planar.opening and planar.certified
    solid = plan_grasp(np.random.default_rng(6).normal(size=(300, 3)))
    assert solid.upper_bound >= solid.outer_side and solid.certified
    data = json.loads(json.dumps(solid.to_dict()))
    assert data['certified'] is True and data['upper_bound'] == solid.upper_bound
    assert data['opening'] == solid.outer_side
    assert data['grasp_pose']['position'] == list(solid.grasp_pose[0])
    # A bound above the answer by more than REL_EXACT does not certify it.
    loose = replace(solid, upper_bound=solid.outer_side * (1.0 + 1e-8))
    assert not loose.certified and loose.to_dict()['certified'] is False
    assert replace(solid, upper_bound=None).to_dict()['upper_bound'] is None
