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
End-to-end latency and sustained rate of the grasp_planner node over real DDS.

Usage: ``.venv/bin/python benchmarks/bench_node.py [--quick] [--count N] [--seconds S]
[--no-profile] [--out PATH]``.  The full run writes ``docs/bench_node.md``; ``--quick``
(10 messages, 5 s streams) only prints, unless ``--out`` is given.

Starts the installed ``grasp_planner`` (one fresh process per phase, so that its
``/diagnostics`` counters belong to that phase alone) and a raw echo process (this script
with ``--echo``: ``raw=True`` subscriptions that republish the bytes unchanged, the
transport floor), and publishes from this process.  Every shape is serialized once with
``rclpy.serialization.serialize_message`` before anything is timed and published as
``bytes``, so rclpy's message conversion on the publishing side is not counted; the
sustained streams patch the header stamp into a copy of those bytes (no serialization).

Latency: one message at a time, shape bytes published -> ``grasp_contacts`` (PoseArray)
received here; before the next message the node's ``grasp_markers`` must have arrived too,
so the node is idle when each message is sent.  In the same loop, interleaved, this process
times the core plan (``plan_grasp`` on the float64 arrays the node plans), the node's own
parse + plan (``plan_from_bytes``) and its stages, and the echo round trip of the same bytes.

Shapes: the Stanford bunny (``../shared/meshes/stanford-bunny.obj`` beside the repository,
skipped with a message when missing) as a Mesh, a 200-vertex polygon, and a 20,000-point
float32 cloud (point_step 12) sampled on the bunny's surface (on an ellipsoid when the
bunny is missing), with the node's outlier filter on (default) and off.

Sustained: 200-vertex polygons at 100 Hz and 20,000-point clouds at 30 Hz (filter on and
off), sleep-corrected against an absolute schedule; PoseArrays received are counted by
stamp against those sent, and the node's ``/diagnostics`` is read after the stream.

The node's parameters are its defaults (``PlannerConfig()``: the outlier filter's
neighbours and std_ratio, the input queue depth), except ``output_queue_depth`` and
``cloud_outlier_filter``, which the rows name.

Large-message profile: afterwards the bunny mesh and the clouds (latency and 30 Hz streams)
are measured again in a child process of this script (``--profile-run``, hidden), with
``FASTRTPS_DEFAULT_PROFILES_FILE`` pointing at ``config/fastdds_large_messages.xml`` in
its environment, so that it, its echo process and its nodes all load the profile before
rclpy starts; their core plan is timed in that child.  Every process's mapped Fast DDS
shared-memory segments are read from ``/proc/<pid>/maps`` and reported, which shows the
profile took effect.  ``--no-profile`` skips this part.
"""

import argparse
from collections import namedtuple
import datetime
from importlib import metadata
import json
import os
from pathlib import Path
import platform
import re
import shlex
import signal
import statistics
import struct
import subprocess
import sys
import tempfile
import threading
import time
from xml.etree import ElementTree

# The echo subprocess and the profile child are given their domain by their parent.
if not any(arg.split('=')[0] in ('--echo', '--profile-run') for arg in sys.argv[1:]):
    os.environ['ROS_DOMAIN_ID'] = str(os.getpid() % 90 + 10)
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'

from _bench_rows import git_describe  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from geometry_msgs.msg import PolygonStamped, PoseArray  # noqa: E402
from grasp_planner_ros import plan_grasp  # noqa: E402
from grasp_planner_ros.core.outliers import remove_outliers  # noqa: E402
from grasp_planner_ros.ros import cdr  # noqa: E402
from grasp_planner_ros.ros.conversions import (cloud_from_points, mesh_from_arrays,  # noqa: E402
                                               plan_from_bytes, polygon_from_points)
from grasp_planner_ros.ros.node import (DIAGNOSTICS_QOS, input_qos, output_qos,  # noqa: E402
                                        SWITCH_INTERVAL_S)
from grasp_planner_ros.ros.params import PlannerConfig  # noqa: E402
import numpy as np  # noqa: E402
import rclpy  # noqa: E402
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402
from sensor_msgs.msg import PointCloud2  # noqa: E402
from shape_msgs.msg import Mesh  # noqa: E402
from std_msgs.msg import Header  # noqa: E402
from visualization_msgs.msg import MarkerArray  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
BUNNY = ROOT.parent / 'shared' / 'meshes' / 'stanford-bunny.obj'
DOC = ROOT / 'docs' / 'bench_node.md'
#: The shipped Fast DDS profile with a large shared-memory segment, the variable that loads
#: it, and the label suffix of the rows measured with it.
PROFILE = ROOT / 'config' / 'fastdds_large_messages.xml'
PROFILE_ENV = 'FASTRTPS_DEFAULT_PROFILES_FILE'
PROFILE_LABEL = ', large-message profile'
#: The profile child's ROS_DOMAIN_ID is this process's plus this (10..99 -> 110..199).
PROFILE_DOMAIN_OFFSET = 100

#: Longest wait for one reply, and for a subprocess to come up (generous: a fresh process
#: pays the numpy, scipy and rclpy imports, more on a loaded or slow machine) or to exit.
TIMEOUT = 30.0
STARTUP_TIMEOUT = 180.0
EXIT_TIMEOUT = 60.0
#: After a stream, the wait for the last PoseArrays ends this long after the last arrival.
QUIET_S = 5.0
#: Untimed round trips before each latency series and each stream.
WARMUP = 3
#: The node's output_queue_depth and our subscriptions' depth (messages), in every phase.
STREAM_DEPTH = 1000
#: Points of the object cloud; polygon vertices.
CLOUD_POINTS = 20000
POLYGON_VERTICES = 200
#: Targets: end-to-end <= RATIO x core for the mesh (and, by the same rule, the cloud);
#: end-to-end <= core + POLYGON_SLACK_MS for the polygon.
RATIO_TARGET = 1.3
POLYGON_SLACK_MS = 0.5

#: kind -> (input topic, message class, echo topic, CDR type name).
KINDS = {
    'mesh': ('object_mesh', Mesh, 'echo_mesh', cdr.MESH_TYPE),
    'polygon': ('object_polygon', PolygonStamped, 'echo_polygon', cdr.POLYGON_TYPE),
    'cloud': ('object_cloud', PointCloud2, 'echo_cloud', cdr.CLOUD_TYPE),
}
ECHO_NS = '/bench_echo'
#: Stamp seconds of the sustained streams start here (the latency series use the shapes'
#: own stamps), so a stream's PoseArrays are told apart from any other.
STREAM_SEC = 100000


class Echo(Node):
    """Republish every shape's bytes unchanged, or acknowledge them with a tiny message."""

    def __init__(self):
        """
        Echo ``object_<kind>`` -> ``echo_<kind>``, and ack ``oneway_<kind>``, raw bytes.

        Each ``oneway_<kind>`` message is answered with an empty PoseArray on ``ack``: the
        transport of the shape one way and of a small reply back, the floor of what the
        planner's round trip can be.
        """
        super().__init__('echo')
        ack = self.create_publisher(PoseArray, 'ack', input_qos(10))
        ack_bytes = serialize_message(PoseArray())
        for kind, (topic, cls, echo_topic, _) in KINDS.items():
            pub = self.create_publisher(cls, echo_topic, input_qos(10))
            self.create_subscription(cls, topic, pub.publish, input_qos(10), raw=True)
            self.create_subscription(cls, f'oneway_{kind}',
                                     lambda _data: ack.publish(ack_bytes), input_qos(10),
                                     raw=True)


def run_echo():
    """Spin the echo node until SIGINT (``--ros-args`` from the command line apply)."""
    rclpy.init(args=sys.argv)
    node = Echo()
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


class Probe(Node):
    """Publish serialized shapes into one namespace and record the replies' arrival times."""

    def __init__(self, name, namespace, planner):
        """
        Create the input publishers and the reply subscriptions.

        A planner probe subscribes ``grasp_contacts`` (PoseArray, deserialized for its
        stamp), ``grasp_markers`` (raw: only its arrival counts) and ``/diagnostics``; an
        echo probe the three echo topics (raw).
        """
        super().__init__(name)
        self.namespace = namespace
        self.cond = threading.Condition()
        self.times = {}         # reply topic -> arrival times (perf_counter), in order
        self.stamps = {}        # (sec, nanosec) of a PoseArray -> its first arrival time
        self.diagnostics = []   # (arrival time, {key: value}) of this planner's status
        self.pubs = {kind: self.create_publisher(cls, f'{namespace}/{topic}', input_qos(10))
                     for kind, (topic, cls, _, _) in KINDS.items()}
        if not planner:
            for kind, (_, cls, _, _) in KINDS.items():
                self.pubs['oneway', kind] = self.create_publisher(
                    cls, f'{namespace}/oneway_{kind}', input_qos(10))
        self.subs = []
        if planner:
            # The node runs with output_queue_depth STREAM_DEPTH and so do we: a reliable
            # keep-last writer overwrites a grasp this process has not acknowledged yet,
            # which would count our own slowness as the node's loss.
            self._listen('grasp_contacts', PoseArray, output_qos(STREAM_DEPTH), False)
            self._listen('grasp_markers', MarkerArray, output_qos(STREAM_DEPTH), True)
            self.status_name = f'{namespace}/grasp_planner: planning'
            self.create_subscription(DiagnosticArray, '/diagnostics', self._on_diagnostics,
                                     DIAGNOSTICS_QOS)
        else:
            for _, cls, echo_topic, _ in KINDS.values():
                self._listen(echo_topic, cls, input_qos(10), True)
            self._listen('ack', PoseArray, input_qos(10), True)

    def _listen(self, topic, cls, qos, raw):
        self.times[topic] = []
        self.subs.append(self.create_subscription(
            cls, f'{self.namespace}/{topic}', lambda msg: self._got(topic, msg, raw), qos,
            raw=raw))

    def _got(self, topic, msg, raw):
        now = time.perf_counter()
        with self.cond:
            self.times[topic].append(now)
            if not raw:
                self.stamps.setdefault((msg.header.stamp.sec, msg.header.stamp.nanosec), now)
            self.cond.notify_all()

    def _on_diagnostics(self, msg):
        now = time.perf_counter()
        for status in msg.status:
            if status.name == self.status_name:
                with self.cond:
                    self.diagnostics.append((now, {kv.key: kv.value for kv in status.values}))
                    self.cond.notify_all()

    def count(self, topic):
        """Return how many messages arrived on reply *topic* so far."""
        with self.cond:
            return len(self.times[topic])

    def wait_for(self, predicate, timeout=TIMEOUT):
        """Wait until ``predicate()`` (called under the lock) is true; return whether it is."""
        deadline = time.perf_counter() + timeout
        with self.cond:
            while not predicate():
                left = deadline - time.perf_counter()
                if left <= 0:
                    return False
                self.cond.wait(left)
            return True

    def connected(self, kinds):
        """Whether the far end subscribes our *kinds*' inputs and publishes every reply."""
        return (all(p.get_subscription_count() > 0 for k, p in self.pubs.items()
                    if k in kinds or isinstance(k, tuple))
                and all(s.get_publisher_count() > 0 for s in self.subs))


class Planner:
    """One ``grasp_planner`` subprocess in its own namespace, logging to a file."""

    def __init__(self, exe, namespace, params, logdir):
        """Start the node with ``-p`` *params* (name -> value text)."""
        self.namespace = namespace
        self.params = dict(params)
        self.log_path = Path(logdir) / f'{namespace.strip("/")}.log'
        args = [exe, '--ros-args', '-r', f'__ns:={namespace}']
        for name, value in self.params.items():
            args += ['-p', f'{name}:={value}']
        self.log = open(self.log_path, 'w', encoding='utf-8')
        self.proc = subprocess.Popen(args, stdout=self.log, stderr=subprocess.STDOUT,
                                     env=os.environ.copy())

    def stop(self):
        """SIGINT the node and wait; kill it if it does not exit.  Return its exit status."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(EXIT_TIMEOUT)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self.log.close()
        return self.proc.returncode

    def log_lines(self):
        """Return the node's logged WARN, ERROR and FATAL lines and any traceback lines."""
        text = self.log_path.read_text(encoding='utf-8', errors='replace')
        return [line for line in text.splitlines()
                if any(w in line for w in ('[WARN]', '[ERROR]', '[FATAL]', 'Traceback',
                                           'Error:'))]


def _stats(values):
    vals = sorted(values)
    return {'median': statistics.median(vals), 'p90': vals[int(0.9 * (len(vals) - 1))],
            'max': vals[-1], 'n': len(vals)}


def _timed(fn):
    t = time.perf_counter()
    out = fn()
    return (time.perf_counter() - t) * 1e3, out


def _polygon(count):
    rng = np.random.default_rng(0)
    angles = np.sort(rng.uniform(0.0, 2.0 * np.pi, count))
    radii = rng.uniform(0.9, 1.1, count) * 0.1
    return np.column_stack([radii * np.cos(angles), radii * np.sin(angles)])


def _surface_samples(vertices, faces, count, seed=0):
    """Return *count* points uniformly sampled on a triangle mesh (area-weighted)."""
    rng = np.random.default_rng(seed)
    tri = vertices[faces]
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]),
                                axis=1)
    pick = rng.choice(len(faces), size=count, p=area / area.sum())
    u, v = rng.random((2, count))
    flip = u + v > 1.0
    u[flip], v[flip] = 1.0 - u[flip], 1.0 - v[flip]
    a, b, c = tri[pick, 0], tri[pick, 1], tri[pick, 2]
    return a + u[:, None] * (b - a) + v[:, None] * (c - a)


def _ellipsoid_samples(count, seed=0):
    rng = np.random.default_rng(seed)
    d = rng.normal(size=(count, 3))
    return d / np.linalg.norm(d, axis=1, keepdims=True) * np.array([0.08, 0.05, 0.03])


def _stamped(template, sec):
    """Return CDR bytes of a stamped message with header.stamp = (sec, 0), no serializing."""
    buf = bytearray(template)
    struct.pack_into('<iI', buf, 4, sec, 0)
    return bytes(buf)


class Shape:
    """One benchmarked input: its bytes, the arrays the core plans, and the node config."""

    def __init__(self, label, kind, data, core_input, config):
        """Keep *data* (CDR bytes) and the core's float64 *core_input*."""
        self.label, self.kind, self.data = label, kind, data
        self.core_input, self.config = core_input, config

    @property
    def filtered(self):
        """Whether the node filters this input (a cloud, with the filter on)."""
        return self.kind == 'cloud' and self.config.cloud_outlier_filter

    def filtered_points(self):
        """Run the node's outlier filter alone, with its parameters (filtered clouds only)."""
        return remove_outliers(self.core_input,
                               neighbours=self.config.cloud_outlier_neighbours,
                               std_ratio=self.config.cloud_outlier_std_ratio)

    def core(self):
        """Run what the core alone does for this input (filter included when it is on)."""
        return plan_grasp(self.filtered_points() if self.filtered else self.core_input)

    def parse(self):
        """Run the node's parse alone (bytes -> float64 arrays)."""
        parsed = cdr.parse_shape(KINDS[self.kind][3], self.data)
        return cdr.cloud_points(parsed) if self.kind == 'cloud' else parsed

    def plan_from_bytes(self):
        """Run the node's parse + plan (what its worker does before publishing)."""
        return plan_from_bytes(KINDS[self.kind][3], self.data, self.config)


def _shapes(notes):
    """Return the benchmarked shapes (bunny mesh, polygon, clouds with filter on / off)."""
    config = PlannerConfig()
    no_filter = PlannerConfig(cloud_outlier_filter=False)
    shapes = []
    if BUNNY.is_file():
        from grasp_planner_ros.core.shapes import load_shape
        bunny = load_shape(str(BUNNY))
        vertices = np.asarray(bunny.vertices, dtype=np.float64)
        faces = np.asarray(bunny.faces)
        data = serialize_message(mesh_from_arrays(vertices, faces))
        shapes.append(Shape(f'bunny mesh ({len(vertices)} vertices)', 'mesh', data,
                            vertices, config))
        surface, where = _surface_samples(vertices, faces, CLOUD_POINTS), 'bunny surface'
    else:
        notes.append(f'bunny mesh skipped: {BUNNY} not found; the cloud is sampled on an '
                     'ellipsoid instead')
        surface, where = _ellipsoid_samples(CLOUD_POINTS), 'ellipsoid'
    pts = _polygon(POLYGON_VERTICES)
    data = serialize_message(polygon_from_points(pts, Header(frame_id='bench')))
    # The node plans the float32 values of the message: so does the core.
    shapes.append(Shape(f'{POLYGON_VERTICES}-vertex polygon', 'polygon', data,
                        pts.astype(np.float32).astype(np.float64), config))
    cloud32 = surface.astype(np.float32)
    data = serialize_message(cloud_from_points(cloud32, Header(frame_id='bench')))
    for label, cfg in (('filter on', config), ('filter off', no_filter)):
        shapes.append(Shape(f'{CLOUD_POINTS}-point cloud, {where}, {label}', 'cloud', data,
                            cloud32.astype(np.float64), cfg))
    return shapes


def _round_trip(probe, kind, data, replies):
    """Publish *data* on ``pubs[kind]``; return the ms until each reply topic's next one."""
    counts = [probe.count(topic) + 1 for topic in replies]
    t0 = time.perf_counter()
    probe.pubs[kind].publish(data)
    out = []
    for topic, n in zip(replies, counts):
        if not probe.wait_for(lambda topic=topic, n=n: len(probe.times[topic]) >= n):
            raise RuntimeError(f'no reply on {probe.namespace}/{topic} for {kind}')
        out.append((probe.times[topic][n - 1] - t0) * 1e3)
    return out


def _latency(planner, echo, shape, count):
    """Time *count* messages of *shape* end to end, through the echo and in-process."""
    cols = {k: [] for k in ('e2e', 'markers', 'echo', 'oneway', 'core', 'bytes', 'parse',
                            'outputs', 'marker_build', 'filter')}
    for i in range(WARMUP + count):
        core_ms, _ = _timed(shape.core)
        filter_ms = _timed(shape.filtered_points)[0] if shape.filtered else None
        parse_ms, _ = _timed(shape.parse)
        bytes_ms, out = _timed(shape.plan_from_bytes)
        # What the node's publish converts before grasp_contacts leaves, and the markers
        # it builds and publishes after (they delay the next message, not this one).
        outputs_ms, _ = _timed(lambda: (serialize_message(out.poses),
                                        serialize_message(out.pose)))
        marker_ms, _ = _timed(lambda: serialize_message(out.markers))
        e2e, markers = _round_trip(planner, shape.kind, shape.data,
                                   ('grasp_contacts', 'grasp_markers'))
        (echo_ms,) = _round_trip(echo, shape.kind, shape.data, (KINDS[shape.kind][2],))
        (oneway_ms,) = _round_trip(echo, ('oneway', shape.kind), shape.data, ('ack',))
        if i >= WARMUP:
            for key, value in (('e2e', e2e), ('markers', markers), ('echo', echo_ms),
                               ('oneway', oneway_ms),
                               ('core', core_ms), ('bytes', bytes_ms), ('parse', parse_ms),
                               ('outputs', outputs_ms), ('marker_build', marker_ms),
                               ('filter', filter_ms)):
                if value is not None:
                    cols[key].append(value)
    return {k: _stats(v) for k, v in cols.items() if v}


def _sustained(probe, shape, rate, seconds):
    """Stream *shape* at *rate* Hz for *seconds*; count the PoseArrays that come back."""
    total = int(round(rate * seconds))
    template = shape.data
    sent = {}
    late = []
    for i in range(WARMUP):   # connection up, code paths warm; untimed, not counted
        _round_trip(probe, shape.kind, _stamped(template, STREAM_SEC - 1 - i),
                    ('grasp_contacts', 'grasp_markers'))
    start = time.perf_counter() + 0.05
    for i in range(total):
        target = start + i / rate
        delay = target - time.perf_counter()
        if delay > 0:
            time.sleep(delay)   # pacing the stream against an absolute schedule
        data = _stamped(template, STREAM_SEC + i)
        now = time.perf_counter()
        late.append(max(0.0, now - target) * 1e3)
        probe.pubs[shape.kind].publish(data)
        sent[STREAM_SEC + i, 0] = now
    sent_s = time.perf_counter() - start

    def received():
        return sum(1 for k in probe.stamps if k in sent)

    # Wait for every reply, or until none has come for QUIET_S.
    while True:
        before = probe.count('grasp_contacts')
        if probe.wait_for(lambda: received() >= total, QUIET_S):
            break
        if probe.count('grasp_contacts') == before:
            break
    done = time.perf_counter()
    with probe.cond:
        arrivals = {k: probe.stamps[k] for k in sent if k in probe.stamps}
    # The node's status published after the stream ended and its queue emptied.
    if not probe.wait_for(lambda: any(t > done and d.get('queue depth') == '0'
                                      for t, d in probe.diagnostics), 10.0):
        diag = probe.diagnostics[-1][1] if probe.diagnostics else {}
    else:
        diag = next(d for t, d in probe.diagnostics if t > done and d.get('queue depth') == '0')
    latencies = [(arrivals[k] - sent[k]) * 1e3 for k in arrivals]
    return {'rate': rate, 'seconds': seconds, 'total': total, 'received': len(arrivals),
            'sent_s': sent_s, 'late': _stats(late),
            'latency': _stats(latencies) if latencies else None, 'diag': diag,
            'warmup': WARMUP}


class Bench:
    """The benchmark's processes and ROS context, cleaned up by :meth:`close`."""

    def __init__(self, logdir):
        """Start rclpy here, the echo process, and the executor thread."""
        exe = os.path.join(os.path.dirname(sys.executable), 'grasp_planner')
        if not os.access(exe, os.X_OK):
            sys.exit('grasp_planner not installed beside this Python: pip install -e .')
        self.exe, self.logdir = exe, logdir
        self.planners = []
        self.echo_log = open(Path(logdir) / 'echo.log', 'w', encoding='utf-8')
        self.echo = subprocess.Popen(
            [sys.executable, os.path.abspath(__file__), '--echo', '--ros-args', '-r',
             f'__ns:={ECHO_NS}'], stdout=self.echo_log, stderr=subprocess.STDOUT,
            env=os.environ.copy())
        rclpy.init()
        # One thread spinning the probes: a multi-threaded executor here fights this
        # process's publishing loop for the GIL and turns its own delays into latencies.
        self.executor = SingleThreadedExecutor()
        self.thread = threading.Thread(target=self.executor.spin, daemon=True)
        self.thread.start()
        self.echo_probe = self._probe('bench_echo_probe', ECHO_NS, False)

    def _probe(self, name, namespace, planner):
        probe = Probe(name, namespace, planner)
        self.executor.add_node(probe)
        return probe

    def wait_connected(self, probe, kinds, proc, what):
        """Wait for discovery between *probe* and its far end; fail if *proc* died."""
        deadline = time.monotonic() + STARTUP_TIMEOUT
        while not probe.connected(kinds):
            if proc.poll() is not None:
                raise RuntimeError(f'{what} exited with status {proc.returncode}')
            if time.monotonic() > deadline:
                raise RuntimeError(f'{what} not discovered in {STARTUP_TIMEOUT:.0f} s')
            time.sleep(0.05)

    def planner(self, tag, params, kinds):
        """Start a planner in namespace ``/bench_<tag>``; return it and its probe."""
        namespace = f'/bench_{tag}'
        node = Planner(self.exe, namespace, params, self.logdir)
        self.planners.append(node)
        probe = self._probe(f'bench_probe_{tag}', namespace, True)
        self.wait_connected(probe, kinds, node.proc, f'grasp_planner in {namespace}')
        return node, probe

    def retire(self, node, probe):
        """Stop a planner and destroy its probe; return the planner's exit status."""
        self.executor.remove_node(probe)
        probe.destroy_node()
        return node.stop()

    def close(self):
        """Stop every process this benchmark started and shut rclpy down."""
        self.executor.shutdown()
        self.echo_probe.destroy_node()
        rclpy.try_shutdown()
        for node in self.planners:
            node.stop()
        if self.echo.poll() is None:
            self.echo.send_signal(signal.SIGINT)
            try:
                self.echo.wait(EXIT_TIMEOUT)
            except subprocess.TimeoutExpired:
                self.echo.kill()
                self.echo.wait()
        self.echo_log.close()


def _segments(pid):
    """
    Return the sizes (MB) of the Fast DDS shared-memory segments process *pid* maps.

    A participant maps its own segment and those of the participants it has talked to, so
    one process without the profile shows up in every other process's list too.  None when
    the process is gone.
    """
    sizes = {}
    try:
        with open(f'/proc/{pid}/maps', encoding='utf-8') as maps:
            for line in maps:
                fields = line.split()
                if len(fields) >= 6 and re.fullmatch(r'/dev/shm/fastrtps_[0-9a-f]+',
                                                     fields[5]):
                    low, high = (int(x, 16) for x in fields[0].split('-'))
                    sizes[fields[5]] = sizes.get(fields[5], 0) + high - low
    except OSError:
        return None
    return tuple(sorted({round(size / 2 ** 20, 2) for size in sizes.values()}))


def _segment_note(segments, what):
    """Say which Fast DDS segment sizes each process mapped (*segments*: name -> sizes)."""
    groups = {}
    for name, sizes in segments.items():
        groups.setdefault(sizes, []).append(name)
    parts = [(f"{' and '.join(f'{s:g}' for s in sizes)} MB" if sizes else 'none found')
             + ' in ' + ', '.join(names) for sizes, names in groups.items()]
    return (f'{what}: Fast DDS shared-memory segments mapped (from `/proc/<pid>/maps`): '
            + '; '.join(parts))


def _run(args, notes, profile=False):
    """
    Run every phase; return (latency rows, sustained rows), adding per-planner log notes.

    With *profile* (the child that runs with the large-message profile), only the bunny
    mesh and the clouds, labelled as such, in namespaces of their own.
    """
    count, seconds = (10, 5.0) if args.quick else (args.count, args.seconds)
    shapes = _shapes(notes)
    prefix = 'profile_' if profile else ''
    if profile:
        shapes = [s for s in shapes if s.kind != 'polygon']
        for shape in shapes:
            shape.label += PROFILE_LABEL
    streams = ([('stream_polygon', s, 100.0) for s in shapes if s.kind == 'polygon']
               + [('stream_cloud' if s.filtered else 'stream_cloud_nofilter', s, 30.0)
                  for s in shapes if s.kind == 'cloud'])
    with tempfile.TemporaryDirectory(prefix='bench_node_') as logdir:
        bench = Bench(logdir)
        latency, sustained, logs, segments = [], [], [], {}
        depth = {'output_queue_depth': STREAM_DEPTH}
        try:
            bench.wait_connected(bench.echo_probe, tuple(KINDS), bench.echo, 'echo process')
            groups = ((True, [s for s in shapes if s.config.cloud_outlier_filter]),
                      (False, [s for s in shapes if not s.config.cloud_outlier_filter]))
            for filter_on, group in groups:
                params = dict(depth, cloud_outlier_filter=str(filter_on).lower())
                tag = prefix + ('latency' if filter_on else 'latency_nofilter')
                node, probe = bench.planner(tag, params, tuple(s.kind for s in group))
                for shape in group:
                    print(f'latency: {shape.label} ...', flush=True)
                    latency.append((shape, _latency(probe, bench.echo_probe, shape, count)))
                segments[f'node {tag}'] = _segments(node.proc.pid)
                logs.append((tag, node, bench.retire(node, probe)))
            for _, shape, _ in streams:
                cls = KINDS[shape.kind][1]
                check = deserialize_message(_stamped(shape.data, STREAM_SEC), cls)
                if (check.header.stamp.sec, check.header.frame_id) != (STREAM_SEC, 'bench'):
                    raise RuntimeError(f'stamp patch broke the {shape.kind} bytes')
            for tag, shape, rate in streams:
                tag = prefix + tag
                params = dict(depth, cloud_outlier_filter=str(
                    shape.config.cloud_outlier_filter).lower())
                print(f'sustained: {shape.label} at {rate:g} Hz for {seconds:g} s ...',
                      flush=True)
                node, probe = bench.planner(tag, params, (shape.kind,))
                row = _sustained(probe, shape, rate, seconds)
                row.update(shape=shape, params=params)
                sustained.append(row)
                segments[f'node {tag}'] = _segments(node.proc.pid)
                logs.append((tag, node, bench.retire(node, probe)))
            segments['the echo process'] = _segments(bench.echo.pid)
            segments['this process'] = _segments(os.getpid())
        finally:
            bench.close()
        for tag, node, status in logs:
            lines = node.log_lines()
            if status != 0:
                notes.append(f'node {tag} exited with status {status}')
            if lines:
                shown = '; '.join(f'`{line.strip()[:160]}`' for line in lines[:3])
                notes.append(f'node {tag}: {len(lines)} warning/error line(s) in its log, '
                             f'first: {shown}')
            else:
                notes.append(f'node {tag}: no warnings or errors in its log, exit {status}')
    notes.append(_segment_note(segments, 'large-message profile run' if profile
                               else 'main run'))
    return latency, sustained


#: A row's shape as the profile child reports it (label and kind are all the tables use).
Label = namedtuple('Label', 'label kind')


def _shown(path):
    """Return *path* relative to the repository when it is inside it."""
    try:
        return str(Path(path).relative_to(ROOT))
    except ValueError:
        return str(path)


def _profile_segment_mb():
    """Return the profile's shared-memory segment size in MB (None if it names none)."""
    for element in ElementTree.parse(PROFILE).iter():
        if element.tag.rsplit('}', 1)[-1] == 'segment_size':
            return int(element.text) / 2 ** 20
    return None


def _run_profile(args, notes):
    """
    Measure the large-message rows in a child process that loads the profile.

    The variable must be set before rclpy starts in a process, so the child (this script
    with ``--profile-run``) gets it in its environment and passes it on to its echo
    process and its nodes.  Return its (latency rows, sustained rows).
    """
    if not PROFILE.is_file():
        notes.append(f'large-message profile rows skipped: {_shown(PROFILE)} not found')
        return [], []
    env = os.environ.copy()
    env[PROFILE_ENV] = str(PROFILE)
    # A domain of its own, so that nothing left of this process's participants (without
    # the profile) can be discovered by the child's and show up in their segment lists.
    env['ROS_DOMAIN_ID'] = str(int(os.environ['ROS_DOMAIN_ID']) + PROFILE_DOMAIN_OFFSET)
    with tempfile.TemporaryDirectory(prefix='bench_node_profile_') as tmp:
        out = Path(tmp) / 'rows.json'
        command = [sys.executable, os.path.abspath(__file__), f'--profile-run={out}',
                   '--count', str(args.count), '--seconds', str(args.seconds)]
        if args.quick:
            command.append('--quick')
        print(f'large-message profile: a child process with {PROFILE_ENV}='
              f'{_shown(PROFILE)} ...', flush=True)
        status = subprocess.run(command, env=env).returncode
        if status != 0 or not out.is_file():
            notes.append(f'the large-message profile run exited with status {status}: '
                         'its rows are missing')
            return [], []
        data = json.loads(out.read_text(encoding='utf-8'))
    notes.extend(n for n in data['notes'] if n not in notes)
    latency = [(Label(r['label'], r['kind']), r['cols']) for r in data['latency']]
    sustained = [dict(r, shape=Label(**r['shape'])) for r in data['sustained']]
    return latency, sustained


def _write_profile_rows(path, latency, sustained, notes):
    """Write the profile child's rows and notes to *path* as JSON, for its parent."""
    rows = {'latency': [{'label': s.label, 'kind': s.kind, 'cols': cols}
                        for s, cols in latency],
            'sustained': [dict(r, shape={'label': r['shape'].label, 'kind': r['shape'].kind})
                          for r in sustained],
            'notes': notes}
    Path(path).write_text(json.dumps(rows), encoding='utf-8')


def _merged(rows, extra, label):
    """Return *rows* with each of *extra* placed after the row it repeats with the profile."""
    out = list(rows)
    for item in extra:
        base = label(item).removesuffix(PROFILE_LABEL)
        at = [i for i, row in enumerate(out) if label(row).removesuffix(PROFILE_LABEL) == base]
        out.insert(at[-1] + 1 if at else len(out), item)
    return out


def _fmt(stat):
    return f"{stat['median']:.2f} ({stat['p90']:.2f})"


def _verdict(ok):
    return 'PASS' if ok else 'MISS'


def _latency_lines(latency):
    lines = [
        '| shape | msgs | end-to-end | core plan | parse+plan (`plan_from_bytes`) | '
        'echo RTT (same bytes back) | one-way + ack (transport floor) | '
        'node overhead (e2e - floor - parse+plan) | target | measured | result |',
        '|---|---|---|---|---|---|---|---|---|---|---|',
    ]
    for shape, cols in latency:
        e2e, core, pfb, echo = cols['e2e'], cols['core'], cols['bytes'], cols['echo']
        floor = cols['oneway']
        rest = e2e['median'] - floor['median'] - pfb['median']
        if shape.kind == 'polygon':
            target = f'<= core + {POLYGON_SLACK_MS} ms'
            measured = f"core + {e2e['median'] - core['median']:.2f} ms"
            ok = e2e['median'] <= core['median'] + POLYGON_SLACK_MS
        else:
            target = f'<= {RATIO_TARGET} x core'
            measured = f"{e2e['median'] / core['median']:.2f} x core"
            ok = e2e['median'] <= RATIO_TARGET * core['median']
            if shape.kind == 'cloud':
                target += ' (assumed)'
        lines.append(f'| {shape.label} | {e2e["n"]} | {_fmt(e2e)} | {_fmt(core)} | '
                     f'{_fmt(pfb)} | {_fmt(echo)} | {_fmt(floor)} | {rest:.2f} | {target} | '
                     f'{measured} | '
                     f'{_verdict(ok)} |')
    lines += [
        '',
        "Where the node's time goes, in-process (medians, ms): parse = CDR bytes -> float64 "
        'arrays; convert = `plan_from_bytes` - parse - core (validation, polygon plane fit, '
        'used-vertex mask, result -> PoseArray/PoseStamped); outputs to CDR = '
        'serializing that PoseArray and PoseStamped (what `publish` converts before '
        '`grasp_contacts` leaves); markers = building and serializing the MarkerArray, '
        'which the node publishes after the poses; markers arrive = shape published -> '
        '`grasp_markers` received; of which filter = `remove_outliers` alone, timed '
        'separately in the same loop (the rest of core plan is `plan_grasp` of the '
        'filtered cloud).',
        '',
        '| shape | parse | core plan | of which filter | convert | outputs to CDR | '
        'markers | markers arrive (e2e) |',
        '|---|---|---|---|---|---|---|---|',
    ]
    for shape, cols in latency:
        convert = cols['bytes']['median'] - cols['parse']['median'] - cols['core']['median']
        filter_ms = f"{cols['filter']['median']:.2f}" if 'filter' in cols else '-'
        lines.append(f"| {shape.label} | {cols['parse']['median']:.2f} | "
                     f"{cols['core']['median']:.2f} | {filter_ms} | {convert:.2f} | "
                     f"{cols['outputs']['median']:.2f} | {cols['marker_build']['median']:.2f} "
                     f"| {_fmt(cols['markers'])} |")
    return lines


def _sustained_lines(sustained):
    lines = [
        '| stream | node parameters | sent | received | lost | sent in | publish lateness '
        'p90 / max | latency median (p90) / max | diag planned | diag queue drops | '
        'diag max plan ms | result |',
        '|---|---|---|---|---|---|---|---|---|---|---|---|',
    ]
    for row in sustained:
        diag = row['diag']
        lat = row['latency']
        lat_text = (f"{lat['median']:.1f} ({lat['p90']:.1f}) / {lat['max']:.1f}"
                    if lat else 'none')
        params = ', '.join(f'`{k}:={v}`' for k, v in row['params'].items())
        lost = row['total'] - row['received']
        lines.append(
            f"| {row['shape'].label} at {row['rate']:g} Hz, {row['seconds']:g} s | {params} | "
            f"{row['total']} | {row['received']} | {lost} | {row['sent_s']:.2f} s | "
            f"{row['late']['p90']:.2f} / {row['late']['max']:.2f} ms | {lat_text} ms | "
            f"{diag.get('planned', '?')} | {diag.get('queue drops', '?')} | "
            f"{diag.get('max plan ms', '?')} | {_verdict(lost == 0)} |")
    return lines


def _profile_text():
    segment = _profile_segment_mb()
    size = f'a {segment:g} MB shared-memory segment' if segment else 'its transports'
    return [
        f'Rows marked *large-message profile* ran in a child process of this script with '
        f"`{PROFILE_ENV}={_shown(PROFILE)}` ({size}, instead of Fast DDS's default 0.5 MB) "
        'in its environment, and so in its echo process and its nodes: every participant '
        'of those rows loaded the profile.  Their core plan and in-process columns were '
        'timed in that child, interleaved as above; their target is the same.  The notes '
        'list the segment sizes each process mapped: with '
        '`ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`, rmw_fastrtps_cpp adds a shared-memory '
        "transport of its own, with the default segment, to the profile's transports, so "
        "those processes map a 0.5 MB segment beside the profile's; the large one in every "
        'process shows that each loaded the profile.',
        '',
    ]


def _write(args, latency, sustained, notes, load, profiled):
    defaults = PlannerConfig()
    versions = []
    for dist in ('ros-jazzy-rclpy', 'numpy', 'scipy'):
        try:
            versions.append(f'{dist} {metadata.version(dist)}')
        except metadata.PackageNotFoundError:
            pass
    python = Path(sys.executable)
    try:
        python = python.relative_to(ROOT)
    except ValueError:
        python = Path(python.name)
    tuning = sorted(f'{k}={v}' for k, v in os.environ.items()
                    if k.startswith(('FASTRTPS_', 'FASTDDS_', 'RMW_')))
    transport = ('configured by ' + ', '.join(tuning) if tuning
                 else 'its defaults: no FASTRTPS_, FASTDDS_ or RMW_ variable set')
    if profiled:
        transport += ', except in the rows marked *large-message profile*'
    command = shlex.join([str(python), 'benchmarks/bench_node.py'] + (args.argv or []))
    lines = [
        '# grasp_planner node benchmark',
        '',
        f'Written by `benchmarks/bench_node.py`.  Run {datetime.date.today().isoformat()}, '
        f'git `{git_describe(ROOT)}`, command `{command}`.',
        f'Machine: {os.cpu_count()} cores (load average '
        f'{load[0]:.2f} at the start, {load[1]:.2f} at the end), {platform.system()} '
        f'{platform.machine()}, Python {platform.python_version()}, {", ".join(versions)}, '
        f'Fast DDS ({transport}), localhost discovery, a private ROS_DOMAIN_ID.  Times in '
        'milliseconds: medians over the messages, p90 in brackets.',
        '',
        'Every message is serialized once before timing and published as `bytes`, so '
        "the publisher's own conversion is not counted.  End-to-end = shape bytes "
        'published in this process -> `grasp_contacts` (PoseArray, 3 poses) received in '
        'this process from the node process; one message at a time, the next sent once the '
        "node's `grasp_markers` for the previous one has arrived too.  Core plan = "
        '`plan_grasp` on the float64 array the node plans (for the cloud with the filter '
        "on, `remove_outliers` + `plan_grasp`, with the node's defaults from "
        f'`PlannerConfig()`: {defaults.cloud_outlier_neighbours} neighbours, std_ratio '
        f'{defaults.cloud_outlier_std_ratio:g}); '
        "parse+plan = the node's `plan_from_bytes` run in this process; echo RTT = the "
        'same bytes through a `raw=True` echo process (rclpy, one executor thread) and back; '
        'one-way + ack = the same bytes to that process, which answers each with an empty '
        'PoseArray: the transport a planner round trip cannot beat (shape one way, a small '
        'message back, a Python executor callback at the far end).  All are timed '
        'interleaved, message by message, so machine load hits them alike.  The node is '
        f'the installed `grasp_planner`, whose `main()` sets a {SWITCH_INTERVAL_S * 1e3:g} ms '
        "GIL switch interval; this process and the echo process keep Python's "
        f'{sys.getswitchinterval() * 1e3:g} ms.',
        '',
    ] + (_profile_text() if profiled else []) + [
        '## Latency',
        '',
    ] + _latency_lines(latency) + [
        '',
        '## Sustained streams',
        '',
        'Published against an absolute schedule (sleep-corrected, so lateness does not '
        'accumulate); each message carries its own stamp (patched into a copy of the '
        'serialized bytes) and PoseArrays are counted by stamp.  Lost = sent - received.  '
        f'{WARMUP} untimed round trips precede each stream, so diag planned = received + '
        f"{WARMUP} when nothing is lost.  The diag columns are the node's `/diagnostics` "
        '(keys `planned`, `queue drops`, `max plan ms`) published after the stream ended '
        'and its queue emptied, from a node process started for that stream alone.  '
        'Latency = sent -> PoseArray received, per message.',
        '',
    ] + _sustained_lines(sustained) + [
        '',
        f'Node parameters: every node ran with `output_queue_depth:={STREAM_DEPTH}` (and '
        f'this process subscribes with keep-last {STREAM_DEPTH}, reliable, transient local): '
        f'with the default depth {defaults.output_queue_depth} a reliable writer overwrites '
        'a PoseArray this process has '
        "not acknowledged yet, so a moment of slowness here would count as the node's "
        f'loss.  `input_queue_depth` was left at its default {defaults.input_queue_depth} '
        f'({defaults.input_queue_depth * 10:g} ms of a 100 Hz stream, '
        f'{defaults.input_queue_depth * 1e3 / 30:.0f} ms of a 30 Hz one): raising it would '
        'only hide a planner that cannot keep up behind a growing backlog, which the drops '
        'count shows instead.  The outlier filter, when on, ran with its defaults '
        f'(`cloud_outlier_neighbours` {defaults.cloud_outlier_neighbours}, '
        f'`cloud_outlier_std_ratio` {defaults.cloud_outlier_std_ratio:g}).',
    ]
    if notes:
        lines += [''] + [f'Note: {n}' for n in notes]
    text = '\n'.join(lines) + '\n'
    print(text)
    out = args.out if args.out is not None else (None if args.quick else DOC)
    if out is not None:
        Path(out).write_text(text, encoding='utf-8')
        print(f'written to {out}')


def main(argv=None):
    """Run the benchmark and write docs/bench_node.md (not with --quick unless --out)."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--echo', action='store_true', help=argparse.SUPPRESS)
    parser.add_argument('--quick', action='store_true',
                        help='smoke test: 10 messages, 5 s streams, print only')
    parser.add_argument('--count', type=int, default=30,
                        help='timed messages per latency series (default 30)')
    parser.add_argument('--seconds', type=float, default=30.0,
                        help='length of each sustained stream (default 30 s)')
    parser.add_argument('--no-profile', action='store_true',
                        help='skip the rows measured with the large-message Fast DDS profile')
    parser.add_argument('--out', default=None, help=f'Markdown output (default {DOC})')
    parser.add_argument('--profile-run', default=None, help=argparse.SUPPRESS)
    raw_argv = sys.argv[1:] if argv is None else list(argv)
    args, _ = parser.parse_known_args(raw_argv)
    if args.echo:
        return run_echo()
    args.argv = raw_argv
    if args.count < 10:
        parser.error('--count must be at least 10')
    notes = []
    if args.profile_run is not None:
        if PROFILE_ENV not in os.environ:
            parser.error(f'--profile-run needs {PROFILE_ENV} set')
        latency, sustained = _run(args, notes, profile=True)
        _write_profile_rows(args.profile_run, latency, sustained, notes)
        return 0
    load_start = os.getloadavg()[0]
    latency, sustained = _run(args, notes)
    profiled = not args.no_profile
    if profiled:
        more_latency, more_sustained = _run_profile(args, notes)
        latency = _merged(latency, more_latency, lambda row: row[0].label)
        sustained = _merged(sustained, more_sustained, lambda row: row['shape'].label)
        profiled = bool(more_latency or more_sustained)
    _write(args, latency, sustained, notes, (load_start, os.getloadavg()[0]), profiled)
    return 0


if __name__ == '__main__':
    sys.exit(main())
