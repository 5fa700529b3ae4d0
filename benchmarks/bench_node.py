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

Starts the installed ``grasp_planner`` and a plain rclpy echo node (this script with
``--echo``) as subprocesses, publishes shapes from this process and times the round trip:
shape published -> PoseArray (or echoed shape) received.  Writes
``docs/bench_node.md``.  Usage: ``python benchmarks/bench_node.py [--quick]``.
"""

import argparse
import os
import shutil
import signal
import statistics
import subprocess
import sys
import threading
import time

if '--echo' not in sys.argv:    # the echo subprocess inherits the parent's domain
    os.environ['ROS_DOMAIN_ID'] = str(os.getpid() % 90 + 10)
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'

from builtin_interfaces.msg import Time  # noqa: E402
from geometry_msgs.msg import PolygonStamped, PoseArray  # noqa: E402
from grasp_planner_ros import plan_grasp  # noqa: E402
from grasp_planner_ros.ros.conversions import (mesh_from_arrays, plan_from_message,  # noqa: E402
                                               polygon_from_points)
from grasp_planner_ros.ros.node import input_qos, output_qos  # noqa: E402
from grasp_planner_ros.ros.params import PlannerConfig  # noqa: E402
import numpy as np  # noqa: E402
import rclpy  # noqa: E402
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor  # noqa: E402
from rclpy.node import Node  # noqa: E402
from shape_msgs.msg import Mesh  # noqa: E402
from std_msgs.msg import Header  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
BUNNY = os.path.join(HERE, '..', '..', 'shared', 'meshes', 'stanford-bunny.obj')
#: Longest wait for one reply, and for the subprocesses to come up (generous: a fresh
#: process pays the numpy, scipy and rclpy imports, more on a loaded or slow machine).
TIMEOUT = 30.0
STARTUP_TIMEOUT = 180.0
#: Output history of the node and of our subscription in this benchmark (messages).
STREAM_DEPTH = 1000


class Echo(Node):
    """Republish every shape unchanged: the transport cost of a same-size message."""

    def __init__(self):
        """Echo object_polygon -> echo_polygon and object_mesh -> echo_mesh."""
        super().__init__('echo')
        pub_p = self.create_publisher(PolygonStamped, 'echo_polygon', input_qos(10))
        pub_m = self.create_publisher(Mesh, 'echo_mesh', input_qos(10))
        self.create_subscription(PolygonStamped, 'object_polygon', pub_p.publish,
                                 input_qos(10))
        self.create_subscription(Mesh, 'object_mesh', pub_m.publish, input_qos(10))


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


class Client(Node):
    """Publish shapes to the planner and the echo; record arrival times by stamp."""

    def __init__(self):
        """Create the publishers and the latched / echo subscriptions."""
        super().__init__('bench_client')
        self.cond = threading.Condition()
        self.arrived = {}            # (topic, sec, nanosec) -> monotonic time
        self.pubs = {}
        for ns in ('/bench_plan', '/bench_echo'):
            self.pubs[ns, 'polygon'] = self.create_publisher(
                PolygonStamped, f'{ns}/object_polygon', input_qos(10))
            self.pubs[ns, 'mesh'] = self.create_publisher(Mesh, f'{ns}/object_mesh',
                                                          input_qos(10))
        # The node runs with output_queue_depth STREAM_DEPTH and so do we: with the default
        # depth 1 a reliable writer overwrites a grasp this process has not taken yet, which
        # would count our own slowness as the node's loss.
        self.create_subscription(PoseArray, '/bench_plan/grasp_contacts',
                                 lambda m: self._got('plan', m.header),
                                 output_qos(STREAM_DEPTH))
        self.create_subscription(PolygonStamped, '/bench_echo/echo_polygon',
                                 lambda m: self._got('echo', m.header), input_qos(10))
        self.create_subscription(Mesh, '/bench_echo/echo_mesh',
                                 lambda m: self._got('echo', None), input_qos(10))
        self.mesh_echo_count = 0
        self.plan_count = 0

    def _got(self, topic, header):
        now = time.monotonic()
        with self.cond:
            if header is None:
                self.mesh_echo_count += 1
                self.arrived['echo', 'mesh', self.mesh_echo_count] = now
            else:
                self.arrived[topic, header.stamp.sec, header.stamp.nanosec] = now
                if topic == 'plan':
                    self.plan_count += 1
                    self.arrived['plan', 'n', self.plan_count] = now
            self.cond.notify_all()

    def wait_key(self, key, timeout=TIMEOUT):
        """Wait for *key* to arrive; return its time or None."""
        deadline = time.monotonic() + timeout
        with self.cond:
            while key not in self.arrived:
                left = deadline - time.monotonic()
                if left <= 0:
                    return None
                self.cond.wait(left)
            return self.arrived[key]

    def connected(self):
        """Whether both subprocess nodes subscribe to our inputs."""
        return all(p.get_subscription_count() > 0 for p in self.pubs.values())


def _stats(values_ms):
    vals = sorted(values_ms)
    return {'median': statistics.median(vals), 'p90': vals[int(0.9 * (len(vals) - 1))],
            'mean': statistics.fmean(vals)}


def _polygon(count):
    rng = np.random.default_rng(0)
    angles = np.sort(rng.uniform(0.0, 2.0 * np.pi, count))
    radii = rng.uniform(0.9, 1.1, count) * 0.1
    return np.column_stack([radii * np.cos(angles), radii * np.sin(angles)])


def _core_ms(shape_array, msg, repeats):
    core, conv = [], []
    for _ in range(repeats):
        t = time.perf_counter()
        plan_grasp(shape_array)
        core.append((time.perf_counter() - t) * 1e3)
        t = time.perf_counter()
        plan_from_message(msg, PlannerConfig())
        conv.append((time.perf_counter() - t) * 1e3)
    return _stats(core), _stats(conv)


def _latency(client, kind, make_msg, count, is_mesh):
    plan, echo = [], []
    for i in range(count):
        sec = 1000 + i
        msg = make_msg(sec)
        # A Mesh has no header (the node stamps it on receipt): match it by arrival count.
        key = ('plan', 'n', client.plan_count + 1) if is_mesh else ('plan', sec, 0)
        plan.append(_round_trip_ms(client, '/bench_plan', kind, msg, key))
        key = ('echo', 'mesh', client.mesh_echo_count + 1) if is_mesh else ('echo', sec, 0)
        echo.append(_round_trip_ms(client, '/bench_echo', kind, msg, key))
    return _stats(plan), _stats(echo)


def _round_trip_ms(client, namespace, kind, msg, key):
    """Publish *msg* to *namespace* and return the ms until *key* arrives."""
    t0 = time.monotonic()
    client.pubs[namespace, kind].publish(msg)
    got = client.wait_key(key)
    if got is None:
        raise RuntimeError(f'no reply on {namespace} for {kind} {key}')
    return (got - t0) * 1e3


def _sustained(client, seconds, rate, points):
    base = polygon_from_points(points, Header(frame_id='bench'))
    total = int(seconds * rate)
    start = time.monotonic()
    for i in range(total):
        target = start + i / rate
        delay = target - time.monotonic()
        if delay > 0:
            time.sleep(delay)   # pacing the stream, not waiting for a result
        base.header.stamp = Time(sec=5000 + i // 1000, nanosec=(i % 1000) * 1000)
        client.pubs['/bench_plan', 'polygon'].publish(base)
    sent_s = time.monotonic() - start
    last = (5000 + (total - 1) // 1000, ((total - 1) % 1000) * 1000)
    client.wait_key(('plan', *last))

    with client.cond:
        got = {k for k in client.arrived
               if k[0] == 'plan' and isinstance(k[1], int) and 5000 <= k[1] < 6000}
    return total, len(got), sent_s


def main(argv=None):
    """Run the benchmark and write docs/bench_node.md."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--echo', action='store_true', help=argparse.SUPPRESS)
    parser.add_argument('--quick', action='store_true', help='10 messages, 5 s stream')
    parser.add_argument('--count', type=int, default=50)
    parser.add_argument('--seconds', type=float, default=30.0)
    args, _ = parser.parse_known_args(argv)
    if args.echo:
        return run_echo()
    count, seconds = (10, 5.0) if args.quick else (args.count, args.seconds)
    exe = shutil.which('grasp_planner', path=os.path.dirname(sys.executable))
    if exe is None:
        sys.exit('grasp_planner not installed beside this Python: pip install -e .')
    env = os.environ.copy()
    procs = [
        subprocess.Popen([exe, '--ros-args', '-r', '__ns:=/bench_plan', '-p',
                          f'output_queue_depth:={STREAM_DEPTH}'], env=env),
        subprocess.Popen([sys.executable, os.path.abspath(__file__), '--echo', '--ros-args',
                          '-r', '__ns:=/bench_echo'], env=env),
    ]
    rclpy.init()
    client = Client()
    # One thread spinning the client: a multi-threaded executor here fights this process's
    # publishing loop for the GIL and turns its own delays into the latencies measured.
    executor = SingleThreadedExecutor()
    executor.add_node(client)
    thread = threading.Thread(target=executor.spin, daemon=True)
    thread.start()
    rows, notes = [], []
    try:
        deadline = time.monotonic() + STARTUP_TIMEOUT
        while not client.connected():
            if time.monotonic() > deadline:
                raise RuntimeError('planner or echo node not discovered')
            time.sleep(0.05)
        shapes = []
        pts = _polygon(200)
        shapes.append(('200-vertex polygon', 'polygon', pts, False,
                       lambda sec: polygon_from_points(pts, Header(frame_id='bench',
                                                                   stamp=Time(sec=sec)))))
        if os.path.isfile(BUNNY):
            from grasp_planner_ros.core.shapes import load_shape
            bunny = load_shape(BUNNY)
            mesh_msg = mesh_from_arrays(bunny.vertices, bunny.faces)
            shapes.append((f'bunny mesh ({len(bunny.vertices)} vertices)', 'mesh',
                           np.asarray(bunny.vertices), True, None))
        else:
            notes.append(f'bunny mesh skipped: {BUNNY} not found')
        for label, kind, array, is_mesh, make in shapes:
            if is_mesh:
                def make(sec, msg=mesh_msg):
                    return msg
            msg = make(0)
            core, conv = _core_ms(array, msg, min(count, 20))
            _latency(client, kind, make, 3, is_mesh)            # warm-up
            plan, echo = _latency(client, kind, make, count, is_mesh)
            ratio = plan['median'] / (core['median'] + echo['median'])
            rows.append((label, count, plan, core, conv, echo, ratio))
        total, received, sent_s = _sustained(client, seconds, 100.0, pts)
    finally:
        executor.shutdown()
        client.destroy_node()
        rclpy.try_shutdown()
        for proc in procs:
            proc.send_signal(signal.SIGINT)
        for proc in procs:
            try:
                proc.wait(TIMEOUT)
            except subprocess.TimeoutExpired:
                proc.kill()
    _write(rows, (total, received, sent_s, seconds), notes)
    return 0


def _write(rows, sustained, notes):
    total, received, sent_s, seconds = sustained
    lines = [
        '# grasp_planner node benchmark',
        '',
        f'Machine: {os.cpu_count()} cores (shared), Fast DDS, localhost discovery; '
        'medians over the message count (p90 in brackets), milliseconds.',
        'End-to-end = shape published in this process -> PoseArray received from the node '
        'process.  Core = `plan_grasp` on the array; conversion = `plan_from_message` '
        '(message -> arrays -> plan -> PoseArray; the MarkerArray is built lazily, after '
        'the node has published the poses).  Echo = same message '
        'through a plain rclpy echo process.  Target: end-to-end <= 1.2 x (core + echo).',
        '',
        '| shape | messages | end-to-end | core | plan_from_message | echo | '
        'e2e / (core + echo) |',
        '|---|---|---|---|---|---|---|',
    ]
    for label, count, plan, core, conv, echo, ratio in rows:
        lines.append(
            f"| {label} | {count} | {plan['median']:.2f} ({plan['p90']:.2f}) | "
            f"{core['median']:.2f} ({core['p90']:.2f}) | {conv['median']:.2f} "
            f"({conv['p90']:.2f}) | {echo['median']:.2f} ({echo['p90']:.2f}) | "
            f'{ratio:.2f} |')
    lines += [
        '',
        f'Sustained: {total} 200-vertex polygons at 100 Hz over {seconds:.0f} s '
        f'(sent in {sent_s:.1f} s): {received} PoseArrays received, '
        f'{total - received} lost.',
    ]
    lines += [''] + [f'Note: {n}' for n in notes] if notes else []
    path = os.path.join(HERE, '..', 'docs', 'bench_node.md')
    with open(path, 'w', encoding='utf-8') as stream:
        stream.write('\n'.join(lines) + '\n')
    print('\n'.join(lines))


if __name__ == '__main__':
    sys.exit(main())
