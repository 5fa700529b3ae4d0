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

"""The grasp_planner node on real rclpy and Fast DDS: in-process and as a subprocess."""

import itertools
import json
import os
import subprocess
import threading
import time

from grasp_planner_ros import plan_grasp
from grasp_planner_ros.ros import node as node_module, params
from grasp_planner_ros.ros.conversions import mesh_from_arrays, polygon_from_points
from grasp_planner_ros.ros.node import create_executor, GraspPlannerNode
from grasp_planner_ros.ros.params import PlannerConfig
from grasp_planner_ros.ros.poses import grasp_from_poses
import numpy as np
from proc_helpers import interrupt
import pytest
from rcl_interfaces.msg import Log
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile
# ros_helpers sets ROS_DOMAIN_ID and localhost-only discovery on import, before any
# rclpy.init of this module's fixtures.
import ros_helpers
from ros_helpers import (EXIT_TIMEOUT, header, planner_executable, Probe, SpunPlanner,
                         STARTUP_TIMEOUT, TIMEOUT, unique_namespace)
from scipy.spatial.transform import Rotation
import trimesh
from visualization_msgs.msg import Marker

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
assert ros_helpers.os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'


def _polygon(rng, count=12):
    """Return a random star-shaped xy polygon, float32-exact (Point32 stores float32)."""
    angles = np.sort(rng.uniform(0.0, 2.0 * np.pi, count))
    radii = rng.uniform(0.8, 1.2, count)
    pts = np.column_stack([radii * np.cos(angles), 0.6 * radii * np.sin(angles)])
    return pts.astype(np.float32).astype(np.float64)


@pytest.fixture
def planner(ros):
    """(node, probe) in a fresh namespace, connected (see ros_helpers.SpunPlanner)."""
    spun = SpunPlanner(ros)
    yield spun.node, spun.probe
    spun.close()


def _assert_convention(poses_msg, contacts, pushes, grip_normal, atol):
    """
    Check contacts, x and z axes of the poses against the expectation.

    Finger order is arbitrary (it depends on the solver's starting angle), so rows are
    matched first.
    """
    got_c, got_x, got_z = grasp_from_poses(poses_msg)
    assert got_c.shape == np.shape(contacts)
    order = min(itertools.permutations(range(len(got_c))),
                key=lambda p: np.abs(got_c[list(p)] - contacts).max())
    got_c, got_x, got_z = got_c[list(order)], got_x[list(order)], got_z[list(order)]
    np.testing.assert_allclose(got_c, contacts, atol=atol)
    np.testing.assert_allclose(got_x, pushes, atol=1e-6)
    np.testing.assert_allclose(got_z, np.broadcast_to(grip_normal, got_z.shape), atol=1e-6)
    for p in poses_msg.poses:
        q = p.orientation
        assert abs(q.x ** 2 + q.y ** 2 + q.z ** 2 + q.w ** 2 - 1.0) < 1e-12


def test_polygon_in_xy_plane_matches_core(planner):
    node, probe = planner
    pts = _polygon(np.random.default_rng(1))
    probe.polygon_pub.publish(polygon_from_points(pts, header('table', 11, 5)))
    poses = probe.wait_poses(11, 5)
    assert poses is not None, 'no PoseArray received'
    assert poses.header.frame_id == 'table'
    expect = plan_grasp(pts, fingers=3, friction=0.5, norm='l1')
    assert len(poses.poses) == 3
    contacts = np.column_stack([expect.contacts, np.zeros(3)])
    pushes = np.column_stack([expect.normals, np.zeros(3)])
    _assert_convention(poses, contacts, pushes, [0.0, 0.0, 1.0], atol=1e-12)
    assert probe.wait_for(lambda: any(m.markers[0].header.stamp.sec == 11
                                      for m in probe.markers))
    markers = [m for m in probe.markers if m.markers[0].header.stamp.sec == 11][-1].markers
    assert markers[0].action == Marker.DELETEALL
    assert all(m.header.frame_id == 'table' for m in markers)
    kinds = [m.type for m in markers[1:]]
    assert kinds == [Marker.ARROW] * 3 + [Marker.LINE_STRIP, Marker.SPHERE,
                                          Marker.TEXT_VIEW_FACING]
    assert f'Q1={expect.q1:.4g}' in markers[-1].text


def test_tilted_polygon_any_plane(planner):
    node, probe = planner
    rng = np.random.default_rng(2)
    pts2 = _polygon(rng, 9)
    rot = Rotation.random(random_state=3).as_matrix()
    if rot[2, 2] < 0.0:               # the node orients the plane normal towards +z
        rot[:, 1:] *= -1.0
    offset = np.array([0.3, -0.2, 0.5])
    pts3 = pts2 @ rot[:, :2].T + offset
    probe.polygon_pub.publish(polygon_from_points(pts3, header('cam', 12)))
    poses = probe.wait_poses(12)
    assert poses is not None
    expect = plan_grasp(pts2)          # oracle: the core on the untilted polygon
    contacts = expect.contacts @ rot[:, :2].T + offset
    pushes = expect.normals @ rot[:, :2].T
    _assert_convention(poses, contacts, pushes, rot[:, 2], atol=1e-5)


def test_mesh_uses_mesh_frame_and_prism_axis(planner):
    node, probe = planner
    box = trimesh.creation.box(extents=(0.4, 0.3, 0.2))
    assert node.set_parameters([Parameter('mesh_frame_id', value='object')])[0].successful
    probe.mesh_pub.publish(mesh_from_arrays(box.vertices, box.faces))
    assert probe.wait_for(lambda: any(m.header.frame_id == 'object' for m in probe.poses))
    poses = [m for m in probe.poses if m.header.frame_id == 'object'][-1]
    expect = plan_grasp(np.asarray(box.vertices))
    _assert_convention(poses, expect.contacts, expect.normals, expect.prism_axis, 1e-9)


def test_service_without_shape_fails_cleanly(planner):
    _, probe = planner
    response = probe.plan()
    assert response is not None and not response.success
    assert 'nothing to plan' in response.message


@pytest.mark.parametrize('kind', ['polygon', 'mesh'])
def test_service_plans_latest_shape(planner, kind):
    node, probe = planner
    if kind == 'polygon':
        pts = _polygon(np.random.default_rng(4))
        probe.polygon_pub.publish(polygon_from_points(pts, header('f', 21)))
        expect = plan_grasp(pts)
        assert probe.wait_poses(21) is not None
    else:
        shape = trimesh.creation.icosphere(subdivisions=0, radius=0.1)
        probe.mesh_pub.publish(mesh_from_arrays(shape.vertices, shape.faces))
        expect = plan_grasp(np.asarray(shape.vertices))
        assert probe.wait_for(lambda: len(probe.poses) >= 1)
    before = len(probe.poses)
    response = probe.plan()
    assert response is not None and response.success, response
    summary = json.loads(response.message)
    # The node's result is in the header frame, so it also holds the grip-plane normal.
    assert set(summary) - {'prism_axis'} == set(expect.to_dict()) - {'prism_axis'}
    got = np.array(summary['contacts'])[:, :expect.contacts.shape[1]]
    np.testing.assert_allclose(got, expect.contacts, atol=1e-9)
    assert probe.wait_for(lambda: len(probe.poses) > before), 'service did not republish'


def test_parameter_change_is_validated_and_replans(planner):
    node, probe = planner
    pts = _polygon(np.random.default_rng(5))
    probe.polygon_pub.publish(polygon_from_points(pts, header('f', 31)))
    assert probe.wait_poses(31) is not None
    for name, value in [('fingers', 5), ('friction_coefficient', -0.1),
                        ('force_norm', 'l2'), ('mesh_frame_id', ''), ('fingers', 2.0),
                        ('max_vertices', 1)]:
        results = probe.set_parameters(**{name: value})
        assert results is not None and not results[0].successful, (name, value)
        assert name in results[0].reason or 'type' in results[0].reason, results[0].reason
    assert probe.get_parameters('fingers', 'force_norm') == {'fingers': 3, 'force_norm': 'l1'}
    results = probe.set_parameters(fingers=2, force_norm='linf')
    assert all(r.successful for r in results)
    assert probe.wait_for(lambda: any(len(m.poses) == 2 for m in probe.poses_with_stamp(31)))
    expect = plan_grasp(pts, fingers=2, norm='linf')
    poses = [m for m in probe.poses_with_stamp(31) if len(m.poses) == 2][-1]
    contacts = np.column_stack([expect.contacts, np.zeros(2)])
    pushes = np.column_stack([expect.normals, np.zeros(2)])
    _assert_convention(poses, contacts, pushes, [0.0, 0.0, 1.0], 1e-12)
    assert node.config.fingers == 2 and node.config.norm == 'linf'
    # Parameters the node does not own are left to rclpy.
    assert probe.set_parameters(use_sim_time=True)[0].successful


def test_publish_markers_off_clears_and_stops(planner):
    node, probe = planner
    pts = _polygon(np.random.default_rng(6))
    probe.polygon_pub.publish(polygon_from_points(pts, header('f', 41)))
    assert probe.wait_poses(41) is not None
    assert probe.wait_for(lambda: len(probe.markers) >= 1)
    assert probe.set_parameters(publish_markers=False)[0].successful
    assert probe.wait_for(lambda: len(probe.markers[-1].markers) == 1)
    assert probe.markers[-1].markers[0].action == Marker.DELETEALL
    count = len(probe.markers)
    probe.polygon_pub.publish(polygon_from_points(pts, header('f', 42)))
    assert probe.wait_poses(42) is not None
    assert len(probe.markers) == count


def _bad_messages():
    good = _polygon(np.random.default_rng(7))
    nan = good.copy()
    nan[3, 0] = np.nan
    tilted = np.column_stack([good, np.zeros(len(good))])
    tilted[2, 2] = 0.05
    box = trimesh.creation.box()
    inf_vertices = np.array(box.vertices)
    inf_vertices[0, 1] = np.inf
    bad_faces = np.array(box.faces)
    bad_faces[4, 2] = len(box.vertices)
    big = np.random.default_rng(8).normal(size=(300, 2))
    return {
        'empty mesh': mesh_from_arrays(np.zeros((0, 3)), np.zeros((0, 3))),
        'mesh without triangles': mesh_from_arrays(box.vertices, np.zeros((0, 3))),
        'nan polygon': polygon_from_points(nan, header('f', 90)),
        'inf mesh vertex': mesh_from_arrays(inf_vertices, box.faces),
        'triangle index out of range': mesh_from_arrays(box.vertices, bad_faces),
        'collinear polygon': polygon_from_points([[0, 0], [1, 1], [2, 2], [3, 3]],
                                                 header('f', 90)),
        'coincident polygon': polygon_from_points([[1, 1]] * 4, header('f', 90)),
        'two points': polygon_from_points([[0, 0], [1, 0]], header('f', 90)),
        'non-planar polygon': polygon_from_points(tilted, header('f', 90)),
        'too many vertices': polygon_from_points(big, header('f', 90)),
    }


def test_bad_messages_leave_node_serving(planner):
    node, probe = planner
    assert node.set_parameters([Parameter('max_vertices', value=200)])[0].successful
    good = _polygon(np.random.default_rng(9))
    for sec, (name, msg) in enumerate(_bad_messages().items(), start=100):
        if hasattr(msg, 'header'):
            msg.header.stamp.sec = sec
        (probe.polygon_pub if hasattr(msg, 'header') else probe.mesh_pub).publish(msg)
        response = probe.plan()       # the latest shape is the bad one: a clean failure
        assert response is not None and not response.success, name
        assert response.message and '\n' not in response.message, name
        probe.polygon_pub.publish(polygon_from_points(good, header('ok', sec)))
        assert probe.wait_for(lambda: any(m.header.frame_id == 'ok'
                                          and m.header.stamp.sec == sec
                                          for m in probe.poses)), name
        assert all(m.header.frame_id == 'ok' for m in probe.poses), name
        assert probe.plan().success, name


def _interrupt():
    raise KeyboardInterrupt


def test_main_spins_the_executor_the_tests_use(monkeypatch):
    """main() builds its executor with create_executor(), the one the planner fixture spins."""
    made = []

    def recording_executor(context=None):
        executor = create_executor(context)
        monkeypatch.setattr(executor, 'spin', _interrupt)   # as SIGINT would, at once
        made.append(executor)
        return executor

    monkeypatch.setattr(node_module, 'create_executor', recording_executor)
    args = ['grasp_planner', '--ros-args', '-r', f'__ns:={unique_namespace()}']
    assert node_module.main(args) == 0
    assert len(made) == 1


def test_mesh_file_parameter(planner, tmp_path):
    node, probe = planner
    path = tmp_path / 'box.obj'
    trimesh.creation.box(extents=(0.2, 0.1, 0.05)).export(path)
    assert probe.set_parameters(mesh_file=str(path), mesh_frame_id='part')[0].successful
    assert probe.wait_for(lambda: any(m.header.frame_id == 'part' for m in probe.poses))
    response = probe.plan()
    assert response.success, response.message
    assert json.loads(response.message)['dimension'] == 3
    assert probe.set_parameters(mesh_file=str(tmp_path / 'missing.obj'))[0].successful
    response = probe.plan()
    assert not response.success and 'missing.obj' in response.message


def test_late_subscriber_gets_latched_result(ros, planner):
    node, probe = planner
    pts = _polygon(np.random.default_rng(11))
    probe.polygon_pub.publish(polygon_from_points(pts, header('f', 61)))
    assert probe.wait_poses(61) is not None
    late = ros.add(Probe(ros.context, node.get_namespace()))
    assert late.wait_poses(61) is not None
    assert late.wait_for(lambda: len(late.markers) >= 1)


def test_default_config_found_and_builtin(ros):
    ns = unique_namespace()
    found = ros.add(GraspPlannerNode(context=ros.context, namespace=ns))
    path = found.get_parameter('default_config_file').value
    assert path == os.path.join(REPO, 'config', 'grasp_planner.yaml')
    builtin = ros.add(GraspPlannerNode('other', default_config=False, context=ros.context,
                                       namespace=ns))
    assert builtin.get_parameter('default_config_file').value == ''
    assert builtin.config == found.config == PlannerConfig()


def test_default_config_values_are_used(ros, tmp_path):
    path = tmp_path / 'defaults.yaml'
    path.write_text('/**:\n  ros__parameters:\n    fingers: 2\n    force_norm: linf\n')
    node = ros.add(GraspPlannerNode(default_config=str(path), context=ros.context,
                                    namespace=unique_namespace()))
    assert node.config.fingers == 2 and node.config.norm == 'linf'
    assert node.config.friction == PlannerConfig().friction


def test_yaml_matches_builtin_defaults():
    values = params.read_parameter_file(os.path.join(REPO, 'config', 'grasp_planner.yaml'))
    assert values == params.parameters_from_config(PlannerConfig())


def _plan_until(probe, text, timeout=TIMEOUT):
    """Call ~/plan until its message holds *text* (the shape may still be on its way)."""
    deadline = time.monotonic() + timeout
    while True:
        response = probe.plan()
        message = '' if response is None else response.message
        if text in message or time.monotonic() > deadline:
            return message


def _start(args, **env):
    return subprocess.Popen([planner_executable(), *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env={**os.environ, **env})


def test_executable_with_ros_args(ros, tmp_path):
    ns = unique_namespace('sub')
    params = tmp_path / 'params.yaml'
    params.write_text('/**:\n  ros__parameters:\n    fingers: 2\n')
    proc = _start(['--ros-args', '-r', f'__ns:={ns}', '-r', '__node:=gp',
                   '--params-file', str(params), '-p', 'friction_coefficient:=0.2'])
    try:
        probe = ros.add(Probe(ros.context, ns, planner_name='gp'))
        logs = probe.collect(Log, '/rosout', QoSProfile(depth=100))
        assert probe.wait_connected(STARTUP_TIMEOUT), 'subprocess node not discovered'
        assert probe.get_parameters('fingers', 'friction_coefficient') == {
            'fingers': 2, 'friction_coefficient': 0.2}
        assert not probe.plan().success
        pts = _polygon(np.random.default_rng(12))
        probe.polygon_pub.publish(polygon_from_points(pts, header('sub', 71, 9)))
        poses = probe.wait_poses(71, 9)
        assert poses is not None and poses.header.frame_id == 'sub'
        expect = plan_grasp(pts, fingers=2, friction=0.2)
        contacts = np.column_stack([expect.contacts, np.zeros(2)])
        pushes = np.column_stack([expect.normals, np.zeros(2)])
        _assert_convention(poses, contacts, pushes, [0.0, 0.0, 1.0], 1e-12)
        assert not probe.set_parameters(fingers=4)[0].successful
        assert probe.set_parameters(fingers=3)[0].successful
        assert probe.wait_for(lambda: any(len(m.poses) == 3
                                          for m in probe.poses_with_stamp(71, 9)))
        response = probe.plan()
        assert response.success and json.loads(response.message)['fingers'] == 3
        probe.mesh_pub.publish(mesh_from_arrays(np.zeros((0, 3)), np.zeros((0, 3))))
        assert 'empty' in _plan_until(probe, 'empty')
        # ~/plan answers from the latest shape at once; the worker's warning about the queued
        # mesh may come later, so wait for it before interrupting the node.
        assert probe.wait_for(lambda: any(m.name.endswith('gp') and 'object_mesh' in m.msg
                                          for m in logs)), logs
    finally:
        code, out, err = interrupt(proc, EXIT_TIMEOUT)
    assert code == 0, err
    assert 'Traceback' not in err + out
    assert 'object_mesh' in err + out      # the empty mesh was warned about, naming the topic


def test_executable_rejects_bad_start_parameter():
    proc = subprocess.run([planner_executable(), '--ros-args', '-p', 'fingers:=7'],
                          capture_output=True, text=True, env=os.environ.copy(),
                          timeout=STARTUP_TIMEOUT)
    assert proc.returncode == 2
    assert 'Traceback' not in proc.stderr
    assert 'fingers' in proc.stderr


def _stream_polygons(probe, stop):
    """Publish random polygons at about 100 Hz until *stop* is set."""
    rng = np.random.default_rng(13)
    for k in itertools.count():
        if stop.wait(0.01):
            return
        probe.polygon_pub.publish(polygon_from_points(rng.normal(size=(12, 2)),
                                                      header('sig', 5000, k)))


@pytest.mark.slow
@pytest.mark.parametrize('during', ['stream', 'replan'])
def test_sigint_while_planning_and_publishing_exits_cleanly(ros, during):
    ns = unique_namespace('sig')
    proc = _start(['--ros-args', '-r', f'__ns:={ns}'])
    stop = threading.Event()
    try:
        probe = ros.add(Probe(ros.context, ns))
        assert probe.wait_connected(STARTUP_TIMEOUT), 'subprocess node not discovered'
        if during == 'stream':
            threading.Thread(target=_stream_polygons, args=(probe, stop), daemon=True).start()
            assert probe.wait_for(lambda: len(probe.poses) >= 20)
        else:
            sphere = trimesh.creation.icosphere(subdivisions=4)
            probe.mesh_pub.publish(mesh_from_arrays(sphere.vertices, sphere.faces))
            assert probe.wait_for(lambda: len(probe.poses) >= 1)
            # As in the report: two fingers asked of a solid, then a re-plan under way.
            assert probe.set_parameters(fingers=2)[0].successful
            assert probe.set_parameters(fingers=3)[0].successful
    finally:
        code, out, err = interrupt(proc, EXIT_TIMEOUT)
        stop.set()
    assert code == 0, err
    for text in ('Traceback', 'Exception in thread', 'RCLError'):
        assert text not in err + out, err


@pytest.mark.slow
def test_large_message_profile_loads_and_carries_a_large_mesh(ros):
    # The shipped Fast DDS profile: a node using it talks to default participants, and a
    # 1.7 MB mesh (the bunny's size) gets through.  A profile Fast DDS cannot parse would
    # print an XMLPARSER error.
    profile = os.path.join(REPO, 'config', 'fastdds_large_messages.xml')
    ns = unique_namespace('shm')
    proc = _start(['--ros-args', '-r', f'__ns:={ns}'], FASTRTPS_DEFAULT_PROFILES_FILE=profile)
    try:
        probe = ros.add(Probe(ros.context, ns))
        assert probe.wait_connected(STARTUP_TIMEOUT), 'subprocess node not discovered'
        sphere = trimesh.creation.icosphere(subdivisions=6)      # 40962 vertices
        msg = mesh_from_arrays(sphere.vertices, sphere.faces)
        probe.mesh_pub.publish(msg)
        assert probe.wait_for(lambda: len(probe.poses) >= 1, timeout=STARTUP_TIMEOUT)
    finally:
        code, out, err = interrupt(proc, EXIT_TIMEOUT)
    assert code == 0, err
    assert 'XMLPARSER' not in out + err and 'Error' not in out + err, out + err
