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
The bag tools: offline planning of rosbag2 files and replay into live topics.

Bags of both storage formats are generated with rosbags.  Offline outputs are checked message
by message against the core; a real node is started, a bag is replayed into it, and its live
PoseArrays must equal the offline ones bit for bit.  DDS tests run on their own domain
(``pid % 90 + 110``, apart from the node tests' ``pid % 90 + 10``) on localhost only.
"""

import os
from pathlib import Path
import signal
import subprocess
import sys
import time

from bag_helpers import (LATCHED_QOS, MESH_TOPIC, mixed_records, polygon_msg, POLYGON_TOPIC,
                         random_polygon, read_bag, Record, write_bag)
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, Point32, PolygonStamped, PoseArray, PoseStamped
from grasp_planner_ros import plan_grasp
from grasp_planner_ros.cli import main as cli_main
from grasp_planner_ros.ros.bag import plan_bag
from grasp_planner_ros.ros.bagio import (CLOUD_TYPE, MARKER_TYPE, MARKERS_TYPE, MESH_TYPE,
                                         POLYGON_TYPE, POSES_TYPE, PRIMITIVE_TYPE)
from grasp_planner_ros.ros.conversions import (arrays_from_mesh, cloud_from_points,
                                               plan_from_message, points_from_polygon)
from grasp_planner_ros.ros.params import config_from_parameters, default_config, PlannerConfig
from grasp_planner_ros.ros.replay import _replay_qos
import numpy as np
from proc_helpers import interrupt
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import PointCloud2
from shape_msgs.msg import Mesh, SolidPrimitive
from std_msgs.msg import Header, String
from visualization_msgs.msg import Marker, MarkerArray

REPO = Path(__file__).resolve().parents[1]
DOMAIN_ID = os.getpid() % 90 + 110
#: Waits on DDS conditions between live processes (discovery, delivery).
DDS_TIMEOUT_S = 30.0
#: Longest run of one CLI subprocess, and longest wait for one to exit or reach a state.
#: Generous on purpose: a subprocess pays Python, numpy, scipy, trimesh, rclpy and rosbags
#: imports (several seconds on a loaded two-core machine, more on a slow robot computer),
#: and a failing wait costs only time, never a false pass.
PROCESS_TIMEOUT_S = 120.0
#: Longest wait for a node subprocess to come up and to publish its first 3-D plans: the
#: imports, DDS discovery (seconds at random here) and the plans themselves, on a machine
#: that may be 2-3x slower and shared.
NODE_TIMEOUT_S = 240.0
STORAGES = ('mcap', 'sqlite3')
NOTES = '/notes'

#: The bad messages of mixed_records, by the reason the planner gives.
BAD_REASONS = {'DegenerateShapeError': 1, 'InvalidShapeError': 3, 'MalformedMessageError': 1}


# -- helpers ---------------------------------------------------------------------------------

@pytest.fixture
def ros_env(monkeypatch):
    """Isolate DDS traffic: own domain id, localhost discovery (also for subprocesses)."""
    monkeypatch.setenv('ROS_DOMAIN_ID', str(DOMAIN_ID))
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')


def run_cli(*args):
    """Run ``grasp-planner`` as a subprocess, environment passed through unchanged."""
    return subprocess.run([sys.executable, '-m', 'grasp_planner_ros.cli', *map(str, args)],
                          capture_output=True, text=True, timeout=PROCESS_TIMEOUT_S, cwd=REPO)


def cli(capsys, *args):
    """Run ``grasp-planner`` in process; return (status, stdout, stderr)."""
    status = cli_main([str(a) for a in args])
    out = capsys.readouterr()
    return status, out.out, out.err


def partials(directory):
    return [p for p in Path(directory).iterdir() if '.partial-' in p.name]


def config():
    return default_config()


def deserialize(rec):
    cls = {MESH_TYPE: Mesh, POLYGON_TYPE: PolygonStamped, CLOUD_TYPE: PointCloud2,
           PRIMITIVE_TYPE: SolidPrimitive, MARKER_TYPE: Marker}[rec.msgtype]
    return deserialize_message(rec.data, cls)


def node_outputs(rec, cfg):
    """Return what the node's code gives for a recorded message, stamped at its log time."""
    msg = deserialize(rec)
    header = None
    if rec.msgtype in (MESH_TYPE, PRIMITIVE_TYPE):
        header = Header(frame_id=cfg.mesh_frame_id,
                        stamp=Time(sec=rec.stamp // 10**9, nanosec=rec.stamp % 10**9))
    return plan_from_message(msg, cfg, header)


def pose_bits(msg):
    """
    Return the bits of every number of a PoseArray (so -0.0 and 0.0 differ).

    Whole-message bytes cannot be compared: Fast CDR leaves alignment padding unset.
    """
    values = [(p.position.x, p.position.y, p.position.z, p.orientation.x, p.orientation.y,
               p.orientation.z, p.orientation.w) for p in msg.poses]
    return np.array(values, dtype=np.float64).view(np.uint64)


def assert_same_poses(got, want, stamps=True):
    """Assert two PoseArrays agree to the last bit (header stamp only if *stamps*)."""
    assert got.header.frame_id == want.header.frame_id
    if stamps:
        assert got.header.stamp == want.header.stamp
    assert np.array_equal(pose_bits(got), pose_bits(want))


def quaternion_x_axis(q):
    """First column of the rotation of quaternion *q* (independent of conversions.py)."""
    x, y, z, w = np.array([q.x, q.y, q.z, q.w]) / np.linalg.norm([q.x, q.y, q.z, q.w])
    return np.array([1 - 2 * (y * y + z * z), 2 * (x * y + z * w), 2 * (x * z - y * w)])


def good(records, cfg=None):
    """Return the records the planner accepts with *cfg* (default: the node's config)."""
    out = []
    for rec in records:
        if rec.msgtype not in (MESH_TYPE, POLYGON_TYPE, CLOUD_TYPE):
            continue
        try:
            node_outputs(rec, cfg or config())
        except Exception:  # noqa: B902 - bad messages of every kind are filtered out here
            continue
        out.append(rec)
    return out


class Listener:
    """An in-process rclpy node with its own context, collecting messages."""

    def __init__(self):
        self.context = rclpy.context.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node('bag_test_listener', context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def subscribe(self, cls, topic, qos):
        got = []
        self.node.create_subscription(cls, topic, lambda m: got.append((time.monotonic(), m)),
                                      qos)
        return got

    def spin_until(self, condition, what, timeout=DDS_TIMEOUT_S):
        deadline = time.monotonic() + timeout
        while not condition():
            if time.monotonic() > deadline:
                raise AssertionError(f'timed out after {timeout} s waiting for {what}')
            self.executor.spin_once(timeout_sec=0.02)

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


@pytest.fixture
def listener(ros_env):
    lst = Listener()
    yield lst
    lst.close()


LATCHED = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)


def stop(proc):
    """SIGINT a subprocess and return (status, stderr)."""
    status, _, err = interrupt(proc, PROCESS_TIMEOUT_S)
    return status, err


# -- offline ---------------------------------------------------------------------------------

@pytest.mark.parametrize('storage', STORAGES)
def test_offline_output_matches_node_code_and_core(tmp_path, storage):
    rng = np.random.default_rng(5)
    records = mixed_records(rng, count=10)
    write_bag(tmp_path / 'in', storage, records)
    warnings = []
    summary = plan_bag(tmp_path / 'in', tmp_path / 'out', warn=warnings.append)

    plannable = [r for r in records if r.topic != NOTES]
    accepted = good(records)
    assert summary.read == len(records)
    assert summary.plannable == len(plannable)
    assert summary.planned == len(accepted) == 10
    assert summary.reasons == BAD_REASONS and summary.rejected == 5
    assert len(warnings) == 5 and all(w.startswith('warning: skipped /') for w in warnings)
    assert summary.input_storage == summary.output_storage == storage
    assert summary.written == len(records) + 3 * summary.planned

    out = read_bag(tmp_path / 'out')
    # The input comes through unchanged: same topics, types, log times and bytes, in order.
    assert [r for r in out
            if not r.topic.endswith(('/grasp_contacts', '/grasp_pose', '/grasp_markers'))] \
        == records
    poses = {(r.topic, r.stamp): r for r in out if r.topic.endswith('/grasp_contacts')}
    markers = {(r.topic, r.stamp): r for r in out if r.topic.endswith('/grasp_markers')}
    hand_poses = {(r.topic, r.stamp): r for r in out if r.topic.endswith('/grasp_pose')}
    assert len(poses) == len(markers) == len(hand_poses) == len(accepted)
    cfg = config()
    for rec in accepted:
        pose_rec = poses[(rec.topic + '/grasp_contacts', rec.stamp)]
        marker_rec = markers[(rec.topic + '/grasp_markers', rec.stamp)]
        assert pose_rec.msgtype == POSES_TYPE
        assert marker_rec.msgtype == MARKERS_TYPE
        # Bit for bit what the node's code publishes, stamped with the log time.
        expected = node_outputs(rec, cfg)
        pa = deserialize_message(pose_rec.data, PoseArray)
        assert_same_poses(pa, expected.poses)
        # Compared as they travel (float32 fields such as colours rounded by CDR).
        assert deserialize_message(marker_rec.data, MarkerArray) == deserialize_message(
            serialize_message(expected.markers), MarkerArray)
        stamp = pa.header.stamp.sec * 10**9 + pa.header.stamp.nanosec
        assert stamp == rec.stamp
        assert len(deserialize_message(marker_rec.data, MarkerArray).markers) > 0
        hand = hand_poses[(rec.topic + '/grasp_pose', rec.stamp)]
        assert hand.msgtype == 'geometry_msgs/msg/PoseStamped'
        assert deserialize_message(hand.data, PoseStamped) == expected.pose
        # And the same contacts and push directions as the core, planned from the arrays.
        msg = deserialize(rec)
        if rec.msgtype == POLYGON_TYPE:
            assert pa.header == msg.header
            pts = points_from_polygon(msg)
            assert np.all(pts[:, 2] == 0.0)
            core = plan_grasp(pts[:, :2], fingers=cfg.fingers, friction=cfg.friction,
                              norm=cfg.norm)
            contacts = np.column_stack([core.contacts, np.zeros(len(core.contacts))])
            pushes = np.column_stack([core.normals, np.zeros(len(core.normals))])
        else:
            assert pa.header.frame_id == cfg.mesh_frame_id
            vertices, triangles = arrays_from_mesh(msg)
            core = plan_grasp(vertices[np.unique(triangles)], fingers=cfg.fingers,
                              friction=cfg.friction, norm=cfg.norm)
            contacts, pushes = core.contacts, core.normals
        got = np.array([[p.position.x, p.position.y, p.position.z] for p in pa.poses])
        scale = np.max(np.abs(contacts))
        np.testing.assert_allclose(got, contacts, rtol=0, atol=1e-12 * scale)
        axes = np.array([quaternion_x_axis(p.orientation) for p in pa.poses])
        np.testing.assert_allclose(axes, pushes, rtol=0, atol=1e-9)


def _cloud_records(rng, start_ns=1_700_000_000_000_000_000):
    """Three clouds (one with NaN points), a truncated cloud, and a polygon, as records."""
    recs = []
    for k in range(3):
        pts = rng.normal(size=(300, 3)) * [0.05, 0.03, 0.02]
        if k == 1:
            pts[::7] = np.nan
        msg = cloud_from_points(pts, Header(frame_id='camera', stamp=Time(sec=k + 1)))
        recs.append(Record('/camera/object', CLOUD_TYPE, start_ns + k, serialize_message(msg)))
    recs.append(Record('/camera/object', CLOUD_TYPE, start_ns + 3, recs[0].data[:100]))
    polygon = polygon_msg(random_polygon(rng, 9), stamp_ns=start_ns)
    recs.append(Record(POLYGON_TOPIC, POLYGON_TYPE, start_ns + 4, serialize_message(polygon)))
    return recs


@pytest.mark.parametrize('selected', [False, True])
def test_cloud_topics_are_planned_like_the_node(tmp_path, capsys, selected):
    records = _cloud_records(np.random.default_rng(21))
    write_bag(tmp_path / 'in', 'mcap', records)
    args = ['--cloud-topic', '/camera/object'] if selected else []
    status, out, err = cli(capsys, 'bag', tmp_path / 'in', tmp_path / 'out', *args)
    assert status == 0, err
    assert f'planned {4 - selected}, rejected 1' in out and 'MalformedMessageError: 1' in out
    written = read_bag(tmp_path / 'out')
    cfg = config()
    for rec in records[:3]:
        poses = next(r for r in written if r.topic == '/camera/object/grasp_contacts'
                     and r.stamp == rec.stamp)
        # The bag tool parses the bytes; the oracle plans rclpy's message of them.
        expected = node_outputs(rec, cfg)
        assert_same_poses(deserialize_message(poses.data, PoseArray), expected.poses)
        assert expected.poses.header.frame_id == 'camera'
    assert any(r.topic == POLYGON_TOPIC + '/grasp_pose' for r in written) != selected


def _object_records(start_ns=1_700_000_000_000_000_000):
    """Return records: two primitives, a TRIANGLE_LIST and a CUBE marker, a polygon."""
    cylinder = SolidPrimitive(type=SolidPrimitive.CYLINDER, dimensions=[0.2, 0.05])
    prism = SolidPrimitive(type=SolidPrimitive.PRISM, dimensions=[0.1])
    prism.polygon.points = [Point32(x=x, y=y) for x, y in ((0.0, 0.0), (0.1, 0.0), (0.0, 0.1))]
    tetra = [(0.0, 0.0, 0.0), (0.1, 0.0, 0.0), (0.0, 0.1, 0.0), (0.0, 0.0, 0.1)]
    corners = [Point(x=x, y=y, z=z) for face in ((0, 1, 2), (0, 1, 3), (0, 2, 3), (1, 2, 3))
               for x, y, z in (tetra[i] for i in face)]
    marker = Marker(header=Header(frame_id='camera', stamp=Time(sec=5)),
                    type=Marker.TRIANGLE_LIST, points=corners)
    marker.scale.x = marker.scale.y = marker.scale.z = 1.0
    marker.pose.orientation.w = 1.0
    cube = Marker(header=marker.header, type=Marker.CUBE)
    polygon = polygon_msg(np.array([[0.0, 0.0], [1.0, 0.0], [0.2, 0.8]]), stamp_ns=start_ns)
    return [Record('/objects/primitive', PRIMITIVE_TYPE, start_ns, serialize_message(cylinder)),
            Record('/objects/primitive', PRIMITIVE_TYPE, start_ns + 1, serialize_message(prism)),
            Record('/objects/marker', MARKER_TYPE, start_ns + 2, serialize_message(marker)),
            Record('/objects/marker', MARKER_TYPE, start_ns + 3, serialize_message(cube)),
            Record(POLYGON_TOPIC, POLYGON_TYPE, start_ns + 4, serialize_message(polygon))]


@pytest.mark.parametrize('criterion', ['circumscribed', 'inscribed'])
def test_primitive_and_marker_topics_are_planned_like_the_node(tmp_path, capsys, criterion):
    records = _object_records()
    write_bag(tmp_path / 'in', 'mcap', records)
    status, out, err = cli(capsys, 'bag', tmp_path / 'in', tmp_path / 'out', '--criterion',
                           criterion, '--primitive-topic', '/objects/primitive',
                           '--marker-topic', '/objects/marker')
    assert status == 0, err
    assert 'planned 3, rejected 1' in out and 'InvalidShapeError: 1' in out
    assert 'CUBE' in err and 'TRIANGLE_LIST' in err
    written = read_bag(tmp_path / 'out')
    cfg = config_from_parameters({'criterion': criterion}, base=config())
    for rec in records[:3]:
        poses = next(r for r in written if r.topic == rec.topic + '/grasp_contacts'
                     and r.stamp == rec.stamp)
        expected = node_outputs(rec, cfg)
        assert expected.result.criterion == criterion
        assert_same_poses(deserialize_message(poses.data, PoseArray), expected.poses)
    assert not any(r.topic.startswith(POLYGON_TOPIC + '/') for r in written)


@pytest.mark.parametrize('source,target', [('mcap', 'sqlite3'), ('sqlite3', 'mcap')])
def test_cli_converts_storage_and_prints_summary(tmp_path, capsys, source, target):
    records = mixed_records(np.random.default_rng(7), count=4)
    write_bag(tmp_path / 'in', source, records)
    status, out, err = cli(capsys, 'bag', tmp_path / 'in', tmp_path / 'out',
                           '--storage', target, '--fingers', '2', '--friction', '0.3')
    assert status == 0, err
    cfg = PlannerConfig(fingers=2, friction=0.3, norm=config().norm,
                        mesh_frame_id=config().mesh_frame_id)
    accepted = good(records, cfg)
    # Two fingers on a mesh are a parallel jaw (issue 15): polygons and meshes are planned.
    assert len(accepted) == 4
    assert 'planned 4, rejected 5' in out
    assert 'MalformedMessageError: 1' in out and 'msg/s' in out
    assert err.count('warning:') == 5 and '\r' not in err   # no progress bar off a terminal
    assert (tmp_path / 'out' / 'metadata.yaml').read_text().count(
        f'storage_identifier: {target}') == 1
    out_recs = read_bag(tmp_path / 'out')
    assert [r for r in out_recs if r.topic in {MESH_TOPIC, POLYGON_TOPIC, NOTES}] == records
    # The command-line options reach the planner: two fingers, mu = 0.3.
    for rec in accepted:
        pose_rec = next(r for r in out_recs
                        if r.topic == rec.topic + '/grasp_contacts' and r.stamp == rec.stamp)
        marker_rec = next(r for r in out_recs
                          if r.topic == rec.topic + '/grasp_markers' and r.stamp == rec.stamp)
        pa = deserialize_message(pose_rec.data, PoseArray)
        expected = node_outputs(rec, cfg)
        assert_same_poses(pa, expected.poses)
        assert len(pa.poses) == 2
        # The marker text carries Q1, which depends on mu.
        assert deserialize_message(marker_rec.data, MarkerArray) == deserialize_message(
            serialize_message(expected.markers), MarkerArray)
    assert partials(tmp_path) == []


def test_progress_bar_and_quiet(tmp_path, capsys):
    records = mixed_records(np.random.default_rng(8), count=4, bad=False)
    write_bag(tmp_path / 'in', 'mcap', records)
    plan_bag(tmp_path / 'in', tmp_path / 'out', progress=True)
    err = capsys.readouterr().err
    assert '\r[' in err and '] 4/4 ' in err
    status, _, err = cli(capsys, 'bag', '--quiet', tmp_path / 'in', tmp_path / 'out2')
    assert status == 0 and err == ''


def test_topic_selection(tmp_path, capsys):
    records = mixed_records(np.random.default_rng(9), count=6, bad=False)
    write_bag(tmp_path / 'in', 'sqlite3', records)
    status, out, err = cli(capsys, 'bag', tmp_path / 'in', tmp_path / 'out',
                           '--polygon-topic', POLYGON_TOPIC)
    assert status == 0, err
    topics = {r.topic for r in read_bag(tmp_path / 'out')}
    assert POLYGON_TOPIC + '/grasp_contacts' in topics
    assert not any(t.startswith(MESH_TOPIC + '/') for t in topics)
    assert 'planned 3, rejected 0' in out
    for args, text in [(('--mesh-topic', '/nowhere'), 'not in the bag'),
                       (('--mesh-topic', POLYGON_TOPIC), 'not shape_msgs/msg/Mesh')]:
        status, _, err = cli(capsys, 'bag', tmp_path / 'in', tmp_path / 'bad', *args)
        assert status == 2 and text in err and len(err.splitlines()) == 1
        assert not (tmp_path / 'bad').exists()


def test_publish_markers_false_writes_no_markers(tmp_path, capsys):
    records = mixed_records(np.random.default_rng(10), count=2, bad=False)
    write_bag(tmp_path / 'in', 'mcap', records)
    params = tmp_path / 'params.yaml'
    params.write_text('grasp_planner:\n  ros__parameters:\n    publish_markers: false\n'
                      '    mesh_frame_id: camera\n')
    status, _, err = cli(capsys, 'bag', tmp_path / 'in', tmp_path / 'out',
                         '--params-file', params)
    assert status == 0, err
    out = read_bag(tmp_path / 'out')
    assert not any(r.topic.endswith('/grasp_markers') for r in out)
    mesh_poses = [deserialize_message(r.data, PoseArray) for r in out
                  if r.topic == MESH_TOPIC + '/grasp_contacts']
    assert mesh_poses and all(p.header.frame_id == 'camera' for p in mesh_poses)


def _truncate(bag, fraction):
    storage_file = next(p for p in bag.iterdir() if p.suffix in ('.mcap', '.db3'))
    size = storage_file.stat().st_size
    with open(storage_file, 'r+b') as stream:
        stream.truncate(int(size * fraction))


def _metadata(bag, text):
    (bag / 'metadata.yaml').write_text(text)


BAD_BAGS = {
    'missing': lambda bag: None,
    'garbage_metadata': lambda bag: _metadata(bag, '{{{ not: yaml ::: ['),
    'metadata_not_a_bag': lambda bag: _metadata(bag, 'rosbag2_bagfile_information: {}\n'),
    'no_metadata': lambda bag: (bag / 'metadata.yaml').unlink(),
    'unknown_storage': lambda bag: _metadata(bag, (bag / 'metadata.yaml').read_text().replace(
        'storage_identifier: mcap', 'storage_identifier: rosbag_v1')),
    'truncated_half': lambda bag: _truncate(bag, 0.5),
    'truncated_tail': lambda bag: _truncate(bag, 0.97),
}


# A metadata edit or a missing bag needs one storage; damage to the data, both.
@pytest.mark.parametrize('damage,storage', [
    (damage, storage) for damage in sorted(BAD_BAGS) for storage in STORAGES
    if storage == 'mcap' or damage not in ('unknown_storage', 'missing')])
def test_bad_bag_is_one_line_error(tmp_path, capsys, storage, damage):
    bag = tmp_path / 'in'
    if damage != 'missing':
        write_bag(bag, 'mcap' if damage == 'unknown_storage' else storage,
                  mixed_records(np.random.default_rng(11), count=60, bad=False))
        BAD_BAGS[damage](bag)
    status, out, err = cli(capsys, 'bag', bag, tmp_path / 'out')
    assert status == 2
    assert len(err.splitlines()) == 1 and err.startswith('grasp-planner: error: ')
    assert 'Traceback' not in err and out == ''
    assert not (tmp_path / 'out').exists() and partials(tmp_path) == []


def test_bad_output_paths(tmp_path, capsys):
    write_bag(tmp_path / 'in', 'mcap', mixed_records(np.random.default_rng(12), count=2))
    (tmp_path / 'exists').mkdir()
    for target, text in [(tmp_path / 'exists', 'output exists'),
                         (tmp_path / 'no' / 'parent', 'does not exist')]:
        status, _, err = cli(capsys, 'bag', tmp_path / 'in', target)
        assert status == 2 and text in err and len(err.splitlines()) == 1
    assert list((tmp_path / 'exists').iterdir()) == [] and not (tmp_path / 'no').exists()


def test_bad_bag_subprocess_has_no_traceback(tmp_path):
    bag = tmp_path / 'in'
    write_bag(bag, 'mcap', mixed_records(np.random.default_rng(13), count=20))
    _truncate(bag, 0.6)
    done = run_cli('bag', bag, tmp_path / 'out')
    assert done.returncode == 2
    assert len(done.stderr.splitlines()) == 1 and 'Traceback' not in done.stderr
    status = run_cli('bag', bag, tmp_path / 'out', '--storage', 'zip')
    assert status.returncode == 2 and 'invalid choice' in status.stderr


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGKILL])
def test_interrupted_run_leaves_no_output(tmp_path, sig):
    bag = tmp_path / 'in'
    write_bag(bag, 'mcap', mixed_records(np.random.default_rng(14), count=150, bad=False))
    proc = subprocess.Popen(
        [sys.executable, '-m', 'grasp_planner_ros.cli', 'bag', '--quiet', str(bag),
         str(tmp_path / 'out')], cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        text=True)
    deadline = time.monotonic() + PROCESS_TIMEOUT_S
    # Wait until the run is writing: its partial bag holds a storage file.
    while not any(p.is_dir() and any(p.rglob('*.mcap')) for p in partials(tmp_path)):
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, 'the run never started writing'
        time.sleep(0.005)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=PROCESS_TIMEOUT_S)
    assert not (tmp_path / 'out').exists()
    if sig == signal.SIGINT:
        assert proc.returncode == 130 and 'interrupted' in err and 'Traceback' not in err, (
            proc.returncode, err[-2000:])
        assert partials(tmp_path) == []
    else:
        # Killed outright, a run leaves only its hidden partial directory, never
        # OUTPUT_BAG, and planning again works.
        assert len(partials(tmp_path)) == 1
        done = run_cli('bag', '--quiet', bag, tmp_path / 'out')
        assert done.returncode == 0, done.stderr
        assert 'planned 150' in done.stdout


# -- replay ----------------------------------------------------------------------------------

def _notes_bag(path, count=6, step_ns=150_000_000, start_ns=1_700_000_100_000_000_000):
    records = [Record(NOTES, 'std_msgs/msg/String', start_ns + i * step_ns,
                      serialize_message(String(data=f'note {i}'))) for i in range(count)]
    write_bag(path, 'sqlite3', records, qos=())
    return records


def test_replay_into_live_node_matches_offline(tmp_path, listener):
    """Start the node, replay a bag into it: its PoseArrays equal the offline ones."""
    bag = tmp_path / 'in'
    records = mixed_records(np.random.default_rng(15), count=8, step_ns=200_000_000)
    write_bag(bag, 'mcap', records)
    plan_bag(bag, tmp_path / 'out')
    offline = [r for r in read_bag(tmp_path / 'out') if r.topic.endswith('/grasp_contacts')]
    offline_polygons = {r.stamp: deserialize_message(r.data, PoseArray) for r in offline
                        if r.topic == POLYGON_TOPIC + '/grasp_contacts'}
    offline_meshes = [deserialize_message(r.data, PoseArray) for r in offline
                      if r.topic == MESH_TOPIC + '/grasp_contacts']

    live = listener.subscribe(PoseArray, '/grasp_contacts', LATCHED)
    node = subprocess.Popen([sys.executable, '-m', 'grasp_planner_ros.ros.node'], cwd=REPO,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    replay = None
    try:
        listener.spin_until(lambda: listener.node.count_publishers('/grasp_contacts') > 0,
                            'the node to start', timeout=NODE_TIMEOUT_S)
        replay = subprocess.Popen(
            [sys.executable, '-m', 'grasp_planner_ros.cli', 'replay', str(bag), '--rate', '2',
             '--wait-for-subscribers', '--topics', MESH_TOPIC, POLYGON_TOPIC],
            cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        listener.spin_until(lambda: len(live) >= len(offline), 'the live PoseArrays',
                            timeout=NODE_TIMEOUT_S)
        _, replay_err = replay.communicate(timeout=PROCESS_TIMEOUT_S)
        assert replay.returncode == 0, replay_err
    finally:
        if replay is not None and replay.poll() is None:
            replay.kill()
        status, node_err = stop(node)
    assert status == 0, node_err
    assert len(live) == len(offline) == 8
    live_msgs = [m for _, m in live]
    # Polygons carry their own header: header and every number are identical.
    live_polygons = {m.header.stamp.sec * 10**9 + m.header.stamp.nanosec: m
                     for m in live_msgs if m.header.frame_id == 'object'}
    assert sorted(live_polygons) == sorted(offline_polygons)
    for stamp, want in offline_polygons.items():
        assert_same_poses(live_polygons[stamp], want)
    # Meshes: the node stamps them with its receive time; the poses are bit identical.
    live_meshes = [m for m in live_msgs if m.header.frame_id != 'object']
    assert len(live_meshes) == len(offline_meshes)
    for got, want in zip(live_meshes, offline_meshes):
        assert_same_poses(got, want, stamps=False)


def test_replay_timing_rate_and_clock(tmp_path, listener):
    records = _notes_bag(tmp_path / 'notes')
    notes = listener.subscribe(String, NOTES, QoSProfile(depth=100))
    clock = listener.subscribe(Clock, '/clock', QoSProfile(depth=1000))
    rate = 2.0
    replay = subprocess.Popen(
        [sys.executable, '-m', 'grasp_planner_ros.cli', 'replay', str(tmp_path / 'notes'),
         '--rate', str(rate), '--clock', '--wait-for-subscribers'],
        cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        listener.spin_until(lambda: len(notes) == len(records), 'the replayed notes',
                            timeout=PROCESS_TIMEOUT_S)
        listener.spin_until(lambda: replay.poll() is not None, 'the replay to end',
                            timeout=PROCESS_TIMEOUT_S)
    finally:
        status, err = stop(replay)
    assert status == 0 and 'Traceback' not in err
    assert [m.data for _, m in notes] == [f'note {i}' for i in range(len(records))]
    span = (records[-1].stamp - records[0].stamp) * 1e-9
    elapsed = notes[-1][0] - notes[0][0]
    assert elapsed < span   # twice as fast as recorded, with a generous margin
    # Pacing: the median gap between received notes is the recorded gap over the rate.  (Not
    # the whole span: the first note can arrive late, with the second, while the reliable
    # connection settles on a loaded machine.)
    gaps = np.diff([t for t, _ in notes])
    expected = np.diff([r.stamp for r in records]) * 1e-9 / rate
    ratio = float(np.median(gaps / expected))
    assert 0.7 <= ratio <= 1.5, (ratio, gaps)
    ticks = [m.clock.sec * 10**9 + m.clock.nanosec for _, m in clock]
    assert len(ticks) >= 5
    assert ticks == sorted(ticks)
    assert records[0].stamp <= ticks[0] and ticks[-1] <= records[-1].stamp
    assert ticks[-1] == records[-1].stamp   # /clock reaches each message's time before it


def test_replay_loop_stops_cleanly_on_sigint(tmp_path, listener):
    records = _notes_bag(tmp_path / 'notes', count=3, step_ns=50_000_000)
    notes = listener.subscribe(String, NOTES, QoSProfile(depth=100))
    replay = subprocess.Popen(
        [sys.executable, '-m', 'grasp_planner_ros.cli', 'replay', str(tmp_path / 'notes'),
         '--loop', '--rate', '4', '--wait-for-subscribers'],
        cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        listener.spin_until(lambda: len(notes) >= 3 * len(records), 'three loops',
                            timeout=PROCESS_TIMEOUT_S)
    finally:
        status, err = stop(replay)
    assert status == 0 and 'Traceback' not in err
    assert [m.data for _, m in notes[:6]] == ['note 0', 'note 1', 'note 2'] * 2


def test_replay_bad_input(tmp_path, capsys):
    _notes_bag(tmp_path / 'notes', count=2)
    for args, text in [((tmp_path / 'none',), 'no such bag'),
                       ((tmp_path / 'notes', '--topics', '/elsewhere'), 'not in the bag')]:
        status, _, err = cli(capsys, 'replay', *args)
        assert status == 2 and text in err and len(err.splitlines()) == 1
    with pytest.raises(SystemExit) as exc:
        cli_main(['replay', str(tmp_path / 'notes'), '--rate', '0'])
    assert exc.value.code == 2
    assert 'positive' in capsys.readouterr().err


def test_replay_qos_is_reliable_transient_local():
    conn = type('C', (), {'ext': type('E', (), {'offered_qos_profiles': [LATCHED_QOS]})()})()
    qos = _replay_qos(conn)
    assert qos.reliability == ReliabilityPolicy.RELIABLE
    assert qos.durability == DurabilityPolicy.TRANSIENT_LOCAL and qos.depth == 1
