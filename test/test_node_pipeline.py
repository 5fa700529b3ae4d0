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
The node in robot pipelines, on real rclpy and Fast DDS.

Point clouds, raw bytes, sensor QoS, the hand pose, diagnostics, a solver that fails or
hangs, and ``~/plan`` off the executor.  Every node spins on the executor ``main()`` uses.
"""

import itertools
import json
import threading

from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PolygonStamped, PoseArray
from grasp_planner_ros import plan_grasp
from grasp_planner_ros.core.outliers import remove_outliers
from grasp_planner_ros.ros.conversions import (cloud_from_points, mesh_from_arrays,
                                               polygon_from_points)
from grasp_planner_ros.ros.node import output_qos
from grasp_planner_ros.ros.poses import frame_from_pose, grasp_from_poses
import numpy as np
import pytest
from rcl_interfaces.msg import Log
from rclpy.event_handler import PublisherEventCallbacks
from rclpy.qos import qos_profile_sensor_data, QoSPolicyKind, QoSProfile
from rclpy.serialization import serialize_message
# ros_helpers sets ROS_DOMAIN_ID and localhost-only discovery on import.
from ros_helpers import header, TIMEOUT
from scipy.spatial.transform import Rotation
from sensor_msgs.msg import PointCloud2, PointField
from shape_msgs.msg import Mesh
from std_srvs.srv import Trigger

#: A flat rhombus in the xy-plane: its maximum chord is the long diagonal.
RHOMBUS = np.array([[2.0, 0.0, 0.0], [0.0, 1.0, 0.0], [-2.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
RHOMBUS_TRIANGLES = np.array([[0, 1, 2], [0, 2, 3]])

#: Every key the diagnostics document (grasp_planner_ros.ros.diagnostics).
DIAGNOSTIC_KEYS = {'planned', 'rejected', 'failed', 'last plan ms', 'max plan ms',
                   'queue depth', 'queue drops', 'last 3-D certified', 'last error'}


def _sphere_points(rng, count, radius=0.05):
    """Return *count* float32-exact points on a sphere of *radius* metres."""
    pts = rng.normal(size=(count, 3))
    pts *= radius / np.linalg.norm(pts, axis=1, keepdims=True)
    return pts.astype(np.float32).astype(np.float64)


def _assert_same_contacts(poses_msg, contacts, atol):
    got = grasp_from_poses(poses_msg)[0]
    order = min(itertools.permutations(range(len(got))),
                key=lambda p: np.abs(got[list(p)] - contacts).max())
    np.testing.assert_allclose(got[list(order)], contacts, atol=atol)


def _padded_cloud(points, hdr, height, pad):
    """
    Return an organized PointCloud2 of *points* written field by field with numpy.

    Layout: y float32 at 0, intensity float32 at 4, x float32 at 8, z float64 at 16,
    point_step 32, and *pad* bytes after every row; rows are NaN where points run out.
    """
    width = -(-len(points) // height)
    layout = np.dtype({'names': ['y', 'intensity', 'x', 'z'],
                       'formats': ['<f4', '<f4', '<f4', '<f8'],
                       'offsets': [0, 4, 8, 16], 'itemsize': 32})
    grid = np.zeros(height * width, dtype=layout)
    grid['x'] = grid['y'] = grid['z'] = np.nan
    grid['x'][:len(points)], grid['y'][:len(points)] = points[:, 0], points[:, 1]
    grid['z'][:len(points)] = points[:, 2]
    grid['intensity'] = 7.0
    rows = grid.reshape(height, width)
    data = b''.join(row.tobytes() + b'\xab' * pad for row in rows)
    fields = [PointField(name=n, offset=o, datatype=d, count=1)
              for n, o, d in (('y', 0, 7), ('intensity', 4, 7), ('x', 8, 7), ('z', 16, 8))]
    return PointCloud2(header=hdr, height=height, width=width, fields=fields,
                       is_bigendian=False, point_step=32, row_step=32 * width + pad,
                       data=data, is_dense=False)


def test_organized_padded_cloud_is_planned_as_its_finite_points(start):
    node, probe = start(cloud_outlier_filter=False)
    pts = _sphere_points(np.random.default_rng(1), 190)
    pts[:, 2] = pts[:, 2].astype(np.float32)            # the message stores z as float64
    probe.cloud_pub.publish(_padded_cloud(pts, header('camera', 101), height=4, pad=8))
    poses = probe.wait_poses(101)
    assert poses is not None and poses.header.frame_id == 'camera'
    _assert_same_contacts(poses, plan_grasp(pts).contacts, atol=1e-12)


def test_cloud_outlier_filter_runs_before_the_hull(start):
    node, probe = start()          # the filter is on by default
    rng = np.random.default_rng(2)
    pts = np.vstack([_sphere_points(rng, 2000), [[0.0, 0.0, 0.5]]])   # a flying pixel
    probe.cloud_pub.publish(cloud_from_points(pts, header('camera', 102)))
    poses = probe.wait_poses(102)
    assert poses is not None
    kept = remove_outliers(pts, neighbours=node.config.cloud_outlier_neighbours,
                           std_ratio=node.config.cloud_outlier_std_ratio)
    assert len(kept) < len(pts) and not (kept == pts[-1]).all(axis=1).any()
    _assert_same_contacts(poses, plan_grasp(kept).contacts, atol=1e-12)


def _publish_until_planned(probe, publisher, msg, sec):
    """Publish *msg* (stamp *sec*) until the planner answers it: best effort may drop it."""
    for _ in range(int(TIMEOUT / 0.5)):
        publisher.publish(msg)
        if probe.wait_poses(sec, timeout=0.5) is not None:
            return True
    return False


def test_best_effort_input_matches_both_kinds_of_publisher(start):
    node, probe = start(input_reliability='best_effort')
    sensor = probe.create_publisher(PolygonStamped, 'object_polygon', qos_profile_sensor_data)
    assert probe.wait_for(lambda: sensor.get_subscription_count() > 0)
    square = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=np.float64)
    assert _publish_until_planned(probe, sensor, polygon_from_points(square, header('f', 111)),
                                  111)
    assert _publish_until_planned(probe, probe.polygon_pub,
                                  polygon_from_points(square, header('f', 112)), 112)


def test_reliable_input_tells_a_best_effort_publisher_why_it_never_connects(start):
    node, probe = start()
    logs = probe.collect(Log, '/rosout', QoSProfile(depth=100))
    events = []
    callbacks = PublisherEventCallbacks(incompatible_qos=events.append)
    sensor = probe.create_publisher(PointCloud2, 'object_cloud', qos_profile_sensor_data,
                                    event_callbacks=callbacks)
    assert probe.wait_for(lambda: bool(events)), 'no incompatible-QoS event'
    assert events[-1].last_policy_kind == QoSPolicyKind.RELIABILITY
    assert sensor.get_subscription_count() == 0
    assert probe.cloud_pub.get_subscription_count() == 1
    # The node says why, naming the parameter to change.
    assert probe.wait_for(lambda: any(
        'object_cloud' in m.msg and 'input_reliability:=best_effort' in m.msg
        for m in logs)), 'no warning from the node'


def _hand_frame(probe, stamped):
    """Wait for a grasp_pose whose stamp's seconds satisfy *stamped*; return its frame."""
    def found():
        return [m for m in probe.hand_poses if stamped(m.header.stamp.sec)]
    assert probe.wait_for(lambda: bool(found())), 'no grasp_pose'
    assert found()[-1].header.frame_id == 'table'
    return frame_from_pose(found()[-1].pose)


#: The rhombus in a tilted plane, rounded to float32 so all three messages hold it exactly.
TILT = Rotation.from_euler('xyz', [0.5, -0.3, 0.2]).as_matrix()
TILTED_RHOMBUS = (RHOMBUS @ TILT.T + [0.1, 0.2, 0.3]).astype(np.float32).astype(np.float64)


@pytest.mark.parametrize('fingers', [2, 3])
@pytest.mark.parametrize('tilted', [False, True])
def test_flat_shape_gets_one_hand_pose_from_every_input_type(start, fingers, tilted):
    # Each pose is waited for by its stamp: grasp_pose is latched with depth 1, so a
    # subscriber matched late sees only the latest.
    shape = TILTED_RHOMBUS if tilted else RHOMBUS
    atol = 1e-6 if tilted else 1e-9         # fitted planes agree to rounding, not exactly
    node, probe = start(fingers=fingers, mesh_frame_id='table', cloud_outlier_filter=False)
    probe.polygon_pub.publish(polygon_from_points(shape, header('table', 121)))
    frames = [_hand_frame(probe, lambda sec: sec == 121)]
    probe.cloud_pub.publish(cloud_from_points(shape, header('table', 122)))
    frames.append(_hand_frame(probe, lambda sec: sec == 122))
    probe.mesh_pub.publish(mesh_from_arrays(shape, RHOMBUS_TRIANGLES))
    frames.append(_hand_frame(probe, lambda sec: sec not in (121, 122)))
    for position, rotation in frames[1:]:
        np.testing.assert_allclose(position, frames[0][0], atol=atol)
        np.testing.assert_allclose(rotation, frames[0][1], atol=atol)
    assert probe.wait_for(lambda: any(m.header.stamp.sec not in (121, 122)
                                      for m in probe.poses))
    for msg in probe.poses:
        _assert_same_contacts(msg, grasp_from_poses(probe.poses[0])[0], atol=atol)
    # The convention, from the contacts alone: +z the plane normal (toward +z), +x toward
    # finger 1, and for two fingers the origin at the midpoint of the long diagonal.
    origin, rotation = frames[0]
    contacts = grasp_from_poses(probe.poses[0])[0]
    normal = TILT[:, 2] * np.sign(TILT[2, 2]) if tilted else [0.0, 0.0, 1.0]
    np.testing.assert_allclose(rotation[:, 2], normal, atol=1e-6)
    toward = (contacts[0] - origin) / np.linalg.norm(contacts[0] - origin)
    np.testing.assert_allclose(rotation[:, 0], toward, atol=1e-9)
    if fingers == 2:
        np.testing.assert_allclose(origin, contacts.mean(axis=0), atol=1e-12)
        diagonal = (shape[0] - shape[2]) / np.linalg.norm(shape[0] - shape[2])
        assert abs(rotation[:, 0] @ diagonal) == pytest.approx(1.0)


def _flaky(failures):
    """Return a solver that raises the next of *failures* (a list) for any 7-point polygon."""
    def solver(shape, **kwargs):
        if len(shape) == 7 and failures:
            raise failures.pop(0)
        return plan_grasp(shape, **kwargs)
    return solver


def _heptagon(scale=1.0):
    angles = np.linspace(0.0, 2.0 * np.pi, 7, endpoint=False)
    return scale * np.column_stack([np.cos(angles), np.sin(angles)])


def test_any_solver_failure_is_logged_counted_and_survived(start):
    failures = [RuntimeError('injected'), MemoryError('injected'), AssertionError('lp'),
                ValueError('not ours')]
    node, probe = start(solver=_flaky(failures))
    for sec in range(131, 135):
        probe.polygon_pub.publish(polygon_from_points(_heptagon(), header('f', sec)))
    probe.polygon_pub.publish(polygon_from_points(_heptagon()[:6], header('f', 135)))
    assert probe.wait_poses(135) is not None, 'the worker stopped planning'
    assert not probe.poses_with_stamp(131) and not probe.poses_with_stamp(134)
    probe.polygon_pub.publish(polygon_from_points(_heptagon(2.0), header('f', 136)))
    assert probe.wait_poses(136) is not None        # the failures are used up: planned
    assert probe.plan().success
    failures.append(RuntimeError('in the service'))
    response = probe.plan()
    assert not response.success
    assert response.message == 'planning failed: RuntimeError: in the service'
    assert probe.wait_for(lambda: (probe.diagnostic_values() or {}).get('failed') == '5')
    assert probe.diagnostic_values()['last error'] == 'RuntimeError: in the service'
    assert probe.wait_for(lambda: any(s.level == DiagnosticStatus.ERROR for a in probe.diagnostics
                                      for s in a.status))
    assert node._worker.is_alive()


def _held(thread_prefix):
    """Return (solver, entered, release): the solver waits for *release* in those threads."""
    entered, release = threading.Event(), threading.Event()

    def solver(shape, **kwargs):
        if threading.current_thread().name.startswith(thread_prefix):
            entered.set()
            release.wait(10 * TIMEOUT)
        return plan_grasp(shape, **kwargs)
    return solver, entered, release


def test_plan_service_never_blocks_the_executor(start):
    slow_in_service, entered, release = _held('grasp_planner_service')
    node, probe = start(solver=slow_in_service, input_queue_depth=1000,
                        output_queue_depth=1000)
    every = probe.collect(PoseArray, 'grasp_contacts', output_qos(1000))
    stream = probe.create_publisher(PolygonStamped, 'object_polygon', QoSProfile(depth=1000))
    assert probe.wait_for(lambda: stream.get_subscription_count() > 0)
    stream.publish(polygon_from_points(_heptagon(), header('f', 140)))
    assert probe.wait_poses(140) is not None
    pending = probe.plan_client.call_async(Trigger.Request())
    try:
        assert entered.wait(TIMEOUT), 'the service never started planning'
        assert probe.get_parameters('fingers') == {'fingers': 3}
        assert probe.set_parameters(marker_scale=0.5)[0].successful
        rng = np.random.default_rng(3)
        for k in range(200):
            stream.publish(polygon_from_points(rng.normal(size=(12, 2)),
                                               header('stream', 1000, k)))
            release.wait(0.01)                    # about 100 Hz
        assert probe.wait_for(lambda: {m.header.stamp.nanosec for m in every
                                       if m.header.frame_id == 'stream'} == set(range(200)))
        assert not pending.done()
    finally:
        release.set()
    assert probe.wait_for(pending.done)
    assert pending.result().success
    assert json.loads(pending.result().message)['fingers'] == 3
    # The held plan took its shape before the stream: it answers, but does not latch the
    # older grasp over the stream's.
    assert every[-1].header.frame_id == 'stream'


def test_destroying_the_node_during_a_plan_is_quiet_and_does_not_wait_for_it(start, capfd):
    held, entered, release = _held('grasp_planner_service')
    node, probe = start(solver=held)
    probe.polygon_pub.publish(polygon_from_points(_heptagon(), header('f', 145)))
    assert probe.wait_poses(145) is not None
    probe.plan_client.call_async(Trigger.Request())
    assert entered.wait(TIMEOUT), 'the service never started planning'
    node.destroy_node()                 # as main() does on SIGINT, the plan still held
    assert not release.is_set()
    release.set()
    assert probe.wait_for(lambda: not node._service.is_alive())
    err = capfd.readouterr().err
    assert 'Traceback' not in err and 'exception' not in err.lower(), err


def test_a_full_queue_drops_the_oldest_and_says_so(start):
    held, entered, release = _held('grasp_planner_worker')
    node, probe = start(solver=held, input_queue_depth=1)
    try:
        # One at a time, each waited for in the node's queue: the subscription's own
        # keep-last depth of 1 would otherwise drop them before the node sees them.
        probe.polygon_pub.publish(polygon_from_points(_heptagon(), header('f', 171)))
        assert entered.wait(TIMEOUT), 'the worker never started planning'
        probe.polygon_pub.publish(polygon_from_points(_heptagon(), header('f', 172)))
        assert probe.wait_for(lambda: node.queue_depth() == 1)
        probe.polygon_pub.publish(polygon_from_points(_heptagon(), header('f', 173)))
        assert probe.wait_for(lambda: node.stats.drops == 1)
        assert node.queue_depth() == 1
        assert probe.wait_for(lambda: (probe.diagnostic_values() or {}).get('queue drops')
                              not in (None, '0'))
        assert probe.wait_for(lambda: any(s.level == DiagnosticStatus.WARN
                                          and 'dropped' in s.message
                                          for a in probe.diagnostics for s in a.status))
    finally:
        release.set()
    assert probe.wait_poses(173) is not None        # the newest is kept and planned
    assert not probe.poses_with_stamp(172)


def _count_values(values):
    return {k: v for k, v in values.items() if k.startswith('rejected') or k == 'planned'}


def test_diagnostics_count_plans_and_rejections_by_reason(start):
    node, probe = start()
    probe.polygon_pub.publish(polygon_from_points(_heptagon(), header('f', 151)))
    assert probe.wait_poses(151) is not None
    tilted = np.column_stack([_heptagon(), [0, 0, 0.3, 0, 0, 0, 0]])
    probe.polygon_pub.publish(polygon_from_points(tilted, header('f', 152)))
    probe.polygon_pub.publish(b'\x00\x01\x00\x00\xff\xff\xff\xff')   # raw bytes, no message
    cube = np.array(list(itertools.product((-0.1, 0.1), repeat=3)))
    probe.mesh_pub.publish(mesh_from_arrays(cube, [[0, 1, 2], [4, 5, 6], [3, 7, 1]]))
    expected = {'planned': '2', 'rejected': '2', 'rejected: InvalidShapeError': '1',
                'rejected: MalformedMessageError': '1'}
    assert probe.wait_for(lambda: _count_values(probe.diagnostic_values() or {}) == expected)
    values = probe.diagnostic_values()
    assert DIAGNOSTIC_KEYS <= set(values)
    assert values['last 3-D certified'] == 'true' and values['failed'] == '0'
    assert float(values['max plan ms']) >= float(values['last plan ms']) > 0.0
    assert probe.wait_for(lambda: any(s.level == DiagnosticStatus.WARN for a in probe.diagnostics
                                      for s in a.status))


def _variants(data):
    """Random bytes, truncations and every aligned word set to 2^32 - 1, of *data*."""
    rng = np.random.default_rng(len(data))
    out = [rng.bytes(n) for n in (0, 3, 4, 17, len(data))]
    out += [data[:k] for k in range(0, len(data), max(1, len(data) // 12))]
    out += [data[:k] + b'\xff\xff\xff\xff' + data[k + 4:] for k in range(4, len(data) - 3, 4)]
    return out


def test_fuzzed_bytes_are_rejected_and_the_node_keeps_serving(start):
    node, probe = start(input_queue_depth=1000, cloud_outlier_filter=False)
    pts = _sphere_points(np.random.default_rng(4), 6)
    valid = {'object_mesh': (Mesh, mesh_from_arrays(RHOMBUS + [0, 0, 1], RHOMBUS_TRIANGLES)),
             'object_polygon': (PolygonStamped, polygon_from_points(RHOMBUS, header('f', 1))),
             'object_cloud': (PointCloud2, cloud_from_points(pts, header('f', 1)))}
    sent = 0
    for topic, (cls, msg) in valid.items():
        raw = probe.create_publisher(cls, topic, QoSProfile(depth=1000))
        assert probe.wait_for(lambda: raw.get_subscription_count() > 0)
        for data in _variants(serialize_message(msg)):
            raw.publish(data)
            sent += 1

    def handled():
        stats = node.stats
        return stats.planned + sum(stats.rejected.values()) + stats.failed == sent
    assert probe.wait_for(handled, timeout=3 * TIMEOUT), 'some bytes were never answered'
    assert node.stats.failed == 0, node.stats.last_error
    assert node.stats.rejected['MalformedMessageError'] > sent // 2
    probe.polygon_pub.publish(polygon_from_points(_heptagon(), header('f', 161)))
    assert probe.wait_poses(161) is not None


def test_plan_reply_says_whether_the_answer_is_certified(start):
    node, probe = start()
    cube = np.array(list(itertools.product((-0.1, 0.1), repeat=3)))
    probe.mesh_pub.publish(mesh_from_arrays(cube, [[0, 1, 2], [4, 5, 6], [3, 7, 1]]))
    assert probe.wait_for(lambda: len(probe.poses) >= 1)
    reply = json.loads(probe.plan().message)
    assert probe.wait_for(lambda: bool(probe.hand_poses))
    assert reply['certified'] is True and reply['q1_category_guaranteed'] is True
    assert reply['upper_bound'] >= reply['outer_side'] == reply['opening']
    frame = frame_from_pose(probe.hand_poses[-1].pose)
    np.testing.assert_allclose(reply['grasp_pose']['position'], frame[0], atol=1e-12)
    assert reply['prism_axis'] == pytest.approx(list(frame[1][:, 2]), abs=1e-12)
