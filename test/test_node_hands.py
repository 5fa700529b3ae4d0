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

"""The node's hand options (issue 15) on real rclpy and Fast DDS: candidates, limits, plane."""

import json
import os
import subprocess

from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PoseArray
from grasp_planner_ros import plan_grasp
from grasp_planner_ros.core.errors import GraspPlanningError
from grasp_planner_ros.ros.conversions import mesh_from_arrays, polygon_from_points
from grasp_planner_ros.ros.markers import RANK_IDS
from grasp_planner_ros.ros.node import GraspPlannerNode, OUTPUT_QOS
import numpy as np
from oracles import min_width_oracle
from proc_helpers import interrupt
from rcl_interfaces.msg import Log
from rclpy.exceptions import ParameterException
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile
# ros_helpers sets ROS_DOMAIN_ID and localhost-only discovery on import.
from ros_helpers import (EXIT_TIMEOUT, header, planner_executable, Probe, STARTUP_TIMEOUT,
                         unique_namespace)
from scipy.spatial import ConvexHull
from visualization_msgs.msg import Marker

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _polygon(rng, count=14):
    """Return a random star-shaped xy polygon, float32-exact (Point32 stores float32)."""
    angles = np.sort(rng.uniform(0.0, 2.0 * np.pi, count))
    radii = rng.uniform(0.8, 1.2, count)
    pts = np.column_stack([radii * np.cos(angles), 0.6 * radii * np.sin(angles)])
    return pts.astype(np.float32).astype(np.float64)


def _pose_tuple(pose):
    p, q = pose.position, pose.orientation
    return np.array([p.x, p.y, p.z]), np.array([q.x, q.y, q.z, q.w])


def test_candidates_publish_ranked_hand_poses_and_fading_markers(start):
    node, probe = start(candidates=3)
    candidates = probe.collect(PoseArray, 'grasp_candidates', OUTPUT_QOS)
    pts = _polygon(np.random.default_rng(21))
    probe.polygon_pub.publish(polygon_from_points(pts, header('table', 5, 7)))
    assert probe.wait_for(lambda: any(m.header.stamp.sec == 5 for m in candidates))
    assert probe.wait_for(lambda: any(m.header.stamp.sec == 5 for m in probe.hand_poses))
    msg = [m for m in candidates if m.header.stamp.sec == 5][-1]
    assert msg.header.frame_id == 'table' and msg.header.stamp.nanosec == 7
    expect = plan_grasp(pts, candidates=3)
    assert len(expect.candidates) == 3 and len(msg.poses) == 3
    for got, want in zip(msg.poses, expect.candidates):
        position, quaternion = _pose_tuple(got)
        np.testing.assert_allclose(position, want.grasp_pose[0], atol=1e-12)
        np.testing.assert_allclose(quaternion, want.grasp_pose[1], atol=1e-12)
    best = [m for m in probe.hand_poses if m.header.stamp.sec == 5][-1]
    assert msg.poses[0] == best.pose
    # The best grasp's markers are as before (opaque, ids < RANK_IDS); the others fade.
    assert probe.wait_for(lambda: any(m.markers[0].header.stamp.sec == 5
                                      for m in probe.markers))
    markers = [m for m in probe.markers if m.markers[0].header.stamp.sec == 5][-1].markers
    assert markers[0].action == Marker.DELETEALL
    alpha = {}
    for m in markers[1:]:
        alpha.setdefault(m.id // RANK_IDS, set()).add(m.color.a)
    assert sorted(alpha) == [0, 1, 2]
    assert all(len(a) == 1 for a in alpha.values())
    assert alpha[0] == {1.0} and max(alpha[1]) < 1.0 and max(alpha[2]) < min(alpha[1])


def test_one_candidate_is_the_best_alone(start):
    node, probe = start()
    candidates = probe.collect(PoseArray, 'grasp_candidates', OUTPUT_QOS)
    pts = _polygon(np.random.default_rng(22))
    probe.polygon_pub.publish(polygon_from_points(pts, header('f', 6)))
    assert probe.wait_for(lambda: any(m.header.stamp.sec == 6 for m in candidates))
    assert probe.wait_for(lambda: any(m.header.stamp.sec == 6 for m in probe.hand_poses))
    msg = [m for m in candidates if m.header.stamp.sec == 6][-1]
    best = [m for m in probe.hand_poses if m.header.stamp.sec == 6][-1]
    assert len(msg.poses) == 1 and msg.poses[0] == best.pose


def _warnings(logs, node_name, text):
    return [m for m in logs if m.name.endswith(node_name) and text in m.msg
            and m.level == Log.WARN]


def test_no_feasible_grasp_is_an_answer(start):
    pts = _polygon(np.random.default_rng(23))
    limit = 0.5 * min_width_oracle(pts)      # below every double normal
    node, probe = start(fingers=2, max_opening=limit)
    logs = probe.collect(Log, '/rosout', QoSProfile(depth=100))
    candidates = probe.collect(PoseArray, 'grasp_candidates', OUTPUT_QOS)
    name = node.get_name()
    for sec in (1, 2, 3):                # the same shape three times: one warning
        probe.polygon_pub.publish(polygon_from_points(pts, header('f', sec)))
        assert probe.wait_poses(sec) is not None
        assert probe.poses_with_stamp(sec)[-1].poses == []
    assert probe.wait_for(lambda: any(m.header.stamp.sec == 3 for m in candidates))
    assert all(m.poses == [] for m in candidates)
    assert probe.hand_poses == []           # no hand pose without a grasp
    other = pts * 1.5                        # another infeasible shape: its own warning
    probe.polygon_pub.publish(polygon_from_points(other, header('f', 4)))
    assert probe.wait_poses(4) is not None
    assert probe.wait_for(lambda: len(_warnings(logs, name, 'no feasible grasp')) >= 2)
    warned = _warnings(logs, name, 'no feasible grasp')
    assert len(warned) == 2 and all('max_opening' in m.msg for m in warned), warned
    assert probe.wait_for(lambda: any(m.markers[0].header.stamp.sec == 4
                                      for m in probe.markers))
    last = [m for m in probe.markers if m.markers[0].header.stamp.sec == 4][-1].markers
    assert [m.action for m in last] == [Marker.DELETEALL]
    response = probe.plan()
    assert response is not None and response.success, response
    reply = json.loads(response.message)
    assert reply['feasible'] is False and 'max_opening' in reply['reason']
    assert f'{limit:.6g}' in reply['reason']
    expect = plan_grasp(other, fingers=2, max_opening=limit)
    assert not expect.feasible and reply['reason'] == expect.reason

    def warned_status():
        for array in probe.diagnostics:
            for status in array.status:
                if (status.name == f'{probe.planner}: planning'
                        and status.level == DiagnosticStatus.WARN
                        and expect.reason in status.message):
                    return True
        return False
    assert probe.wait_for(warned_status)
    values = probe.diagnostic_values()
    assert values['last infeasible'] == expect.reason and int(values['infeasible']) >= 4
    assert len(_warnings(logs, name, 'no feasible grasp')) == 2   # ~/plan: same shape


def test_bad_hand_parameters_are_refused_with_one_line(start, ros):
    node, probe = start(fingers=2)
    cases = [('min_opening', -0.1, 'min_opening'), ('max_opening', -1.0, 'max_opening'),
             ('support_plane', [0.0, 0.0, 0.0, 1.0], 'zero-length normal'),
             ('support_plane', [0.0, 0.0, 1.0], 'support_plane'),
             ('candidates', 0, 'candidates'), ('max_span', 0.1, 'max_span'),
             ('clearance', 0.01, 'clearance'), ('approach', [0.0, 0.0, 0.0], 'approach')]
    for name, value, text in cases:
        result = node.set_parameters([Parameter(name, value=value)])[0]
        assert not result.successful, (name, value)
        assert text in result.reason and '\n' not in result.reason, result.reason
    assert node.set_parameters([Parameter('max_opening', value=0.2)])[0].successful
    result = node.set_parameters([Parameter('min_opening', value=0.3)])[0]
    assert not result.successful and 'greater than max_opening' in result.reason
    result = node.set_parameters([Parameter('fingers', value=3)])[0]
    assert not result.successful and 'max_opening' in result.reason   # opening with 3
    assert node.config.fingers == 2 and node.config.max_opening == 0.2
    for overrides in ({'fingers': 3, 'max_opening': 0.1}, {'candidates': 0},
                      {'support_plane': [0.0, 0.0, 1.0]},
                      {'fingers': 2, 'min_opening': 0.3, 'max_opening': 0.2}):
        try:
            GraspPlannerNode(default_config=False, context=ros.context,
                             namespace=unique_namespace('bad'),
                             parameter_overrides=[Parameter(k, value=v)
                                                  for k, v in overrides.items()])
        except (GraspPlanningError, ParameterException) as exc:   # main: one line, exit 2
            assert '\n' not in str(exc) and str(exc), exc
        else:
            raise AssertionError(f'{overrides} accepted at start-up')


def test_executable_refuses_bad_hand_parameter():
    proc = subprocess.run([planner_executable(), '--ros-args', '-p', 'candidates:=0'],
                          capture_output=True, text=True, env=os.environ.copy(),
                          timeout=STARTUP_TIMEOUT)
    assert proc.returncode == 2
    assert 'Traceback' not in proc.stderr and 'candidates' in proc.stderr
    assert len([line for line in proc.stderr.splitlines() if 'candidates' in line]) == 1


def test_executable_with_shipped_yaml_and_candidates(ros):
    """The shipped YAML (``[]`` and ``.inf``) as rcl parses it, candidates set on top."""
    ns = unique_namespace('hands')
    yaml_path = os.path.join(REPO, 'config', 'grasp_planner.yaml')
    proc = subprocess.Popen(
        [planner_executable(), '--ros-args', '-r', f'__ns:={ns}', '--params-file', yaml_path,
         '-p', 'candidates:=2', '-p', 'fingers:=2'],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=os.environ.copy())
    try:
        probe = ros.add(Probe(ros.context, ns))
        candidates = probe.collect(PoseArray, 'grasp_candidates', OUTPUT_QOS)
        assert probe.wait_connected(STARTUP_TIMEOUT), 'subprocess node not discovered'
        assert probe.get_parameters('candidates', 'max_opening') == {
            'candidates': 2, 'max_opening': float('inf')}
        pts = _polygon(np.random.default_rng(24))
        probe.polygon_pub.publish(polygon_from_points(pts, header('sub', 8)))
        assert probe.wait_for(lambda: any(m.header.stamp.sec == 8 for m in candidates))
        msg = [m for m in candidates if m.header.stamp.sec == 8][-1]
        expect = plan_grasp(pts, fingers=2, candidates=2)
        assert len(msg.poses) == len(expect.candidates) == 2
        for got, want in zip(msg.poses, expect.candidates):
            np.testing.assert_allclose(_pose_tuple(got)[0], want.grasp_pose[0], atol=1e-12)
    finally:
        code, out, err = interrupt(proc, EXIT_TIMEOUT)
    assert code == 0, err
    assert 'Traceback' not in err + out


def test_support_plane_on_a_mesh(start):
    """An ellipsoid on a table: every contact clearance above it, as plan_grasp says."""
    rng = np.random.default_rng(3)
    pts = rng.standard_normal((40, 3))
    pts = pts / np.linalg.norm(pts, axis=1, keepdims=True) * [0.1, 0.07, 0.05]
    faces = ConvexHull(pts).simplices                   # the lowest point: z >= -0.05
    plane, clearance = [0.0, 0.0, 1.0, 0.05], 0.01
    node, probe = start(support_plane=plane, clearance=clearance, mesh_frame_id='obj')
    probe.mesh_pub.publish(mesh_from_arrays(pts, faces))
    # A long guard only against a deadlock: the 3-D search under limits may be slow.
    assert probe.wait_for(lambda: any(m.header.frame_id == 'obj' for m in probe.poses),
                          timeout=STARTUP_TIMEOUT)
    poses = [m for m in probe.poses if m.header.frame_id == 'obj'][-1]
    expect = plan_grasp(pts, support_plane=plane, clearance=clearance)
    assert expect.feasible and len(poses.poses) == 3
    got = np.array([[p.position.x, p.position.y, p.position.z] for p in poses.poses])
    assert np.all(got[:, 2] >= -0.05 + clearance - 1e-12)
    order = [int(np.argmin(np.linalg.norm(expect.contacts - g, axis=1))) for g in got]
    np.testing.assert_allclose(got, expect.contacts[order], atol=1e-9)
