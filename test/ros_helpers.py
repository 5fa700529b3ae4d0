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
Helpers for tests that talk over real DDS: isolation, a probe node, condition waits.

Importing this module isolates the test run *before* rclpy is initialised: its own
``ROS_DOMAIN_ID`` (from the process id) and localhost-only discovery, so parallel runs
never see each other.  Subprocesses inherit the same environment.
"""

import itertools
import os
import shutil
import sys
import threading
import time

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PolygonStamped, PoseArray, PoseStamped
from grasp_planner_ros.ros.node import create_executor, GraspPlannerNode, input_qos, OUTPUT_QOS
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import GetParameters, SetParameters
import rclpy
from rclpy.executors import MultiThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter as NodeParameter
from rclpy.qos import QoSProfile
from sensor_msgs.msg import PointCloud2
from shape_msgs.msg import Mesh, SolidPrimitive
from std_msgs.msg import Header
from std_srvs.srv import Trigger
from visualization_msgs.msg import Marker, MarkerArray


# Isolation: rclpy reads these at rclpy.init, which no test calls before importing us.
os.environ['ROS_DOMAIN_ID'] = str(os.getpid() % 90 + 10)
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'

#: Longest wait for any in-process condition: discovery sometimes takes seconds on a busy
#: machine.
TIMEOUT = 20.0
#: Longest wait for a node subprocess to start answering.  Generous on purpose, because the
#: tests must not depend on a fast machine: a fresh process pays the Python, numpy, scipy,
#: trimesh and rclpy imports (seconds on a loaded two-core machine, more on a slow robot
#: computer), and until the 3-D kernels are compiled at build time a fresh install location
#: also compiles them (a minute here).  The wait ends as soon as the node answers, and a
#: failing one costs only time.
STARTUP_TIMEOUT = 180.0
#: Longest wait for a subprocess to exit after SIGINT: the node lets its worker finish the
#: plan under way (at most 5 s), then shuts rclpy down, on a possibly loaded machine.
EXIT_TIMEOUT = 60.0

_names = itertools.count()


def unique_namespace(prefix='t'):
    """Return a namespace no other node of this run uses."""
    return f'/{prefix}{os.getpid()}_{next(_names)}'


def stamp(seconds, nanoseconds=0):
    """Return a ``builtin_interfaces/Time``."""
    return Time(sec=int(seconds), nanosec=int(nanoseconds))


def header(frame_id, sec, nanosec=0):
    """Return a ``std_msgs/Header``."""
    return Header(frame_id=frame_id, stamp=stamp(sec, nanosec))


def planner_executable():
    """Path of the installed ``grasp_planner`` console script beside this Python."""
    found = shutil.which('grasp_planner', path=os.path.dirname(sys.executable))
    if found is None:
        raise AssertionError('grasp_planner executable not found beside '
                             f'{sys.executable}: run `pip install -e .` first')
    return found


class Ros:
    """An rclpy context with a MultiThreadedExecutor spinning in a background thread."""

    def __init__(self, args=None):
        """Initialise a private context and start spinning."""
        self.context = rclpy.Context()
        rclpy.init(args=args, context=self.context)
        self.executor = MultiThreadedExecutor(num_threads=4, context=self.context)
        self._nodes = []
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self):
        try:
            self.executor.spin()
        except Exception:  # noqa: B902 - shutdown races end the spin thread quietly
            pass

    def add(self, node):
        """Add *node* to the executor and return it."""
        self._nodes.append(node)
        self.executor.add_node(node)
        return node

    def close(self):
        """Stop spinning, destroy the nodes, shut the context down."""
        self.executor.shutdown(timeout_sec=TIMEOUT)
        for node in self._nodes:
            node.destroy_node()
        rclpy.try_shutdown(context=self.context)
        self._thread.join(TIMEOUT)


def start_planners(ros):
    """
    Yield a function that starts planners ``(solver, **parameters) -> (node, probe)``.

    The ``start`` fixture of conftest.py: every planner started is closed at the end.
    """
    from grasp_planner_ros import plan_grasp
    started = []

    def start_planner(solver=plan_grasp, **values):
        spun = SpunPlanner(
            ros, default_config=False, solver=solver,
            parameter_overrides=[NodeParameter(k, value=v) for k, v in values.items()])
        started.append(spun)
        return spun.node, spun.probe

    yield start_planner
    for spun in started:
        spun.close()


class SpunPlanner:
    """
    A planner node in a fresh namespace, spun as main() spins it, and a connected probe.

    The node spins on the executor main() ships (create_executor(), in its own thread), the
    probe on the test's own executor (*ros*), as another process would.  *kwargs* go to
    :class:`GraspPlannerNode`.
    """

    def __init__(self, ros, **kwargs):
        """Start the node and its executor thread, then wait for the probe to connect."""
        self.namespace = unique_namespace()
        self.node = GraspPlannerNode(context=ros.context, namespace=self.namespace, **kwargs)
        self._executor = create_executor(context=ros.context)
        self._executor.add_node(self.node)
        self._thread = threading.Thread(target=self._executor.spin, daemon=True)
        self._thread.start()
        self.probe = ros.add(Probe(ros.context, self.namespace))
        if not self.probe.wait_connected():
            self.close()
            raise AssertionError('planner not discovered')

    def close(self):
        """Stop the executor, join its thread, then destroy the node it no longer spins."""
        self._executor.shutdown(timeout_sec=TIMEOUT)
        self._thread.join(TIMEOUT)
        self.node.destroy_node()


class Probe(Node):
    """Talks to one planner: publishes shapes, collects outputs, calls its services."""

    def __init__(self, context, namespace, planner_name='grasp_planner'):
        """Create publishers, latched subscriptions and clients in *namespace*."""
        super().__init__(f'probe_{next(_names)}', namespace=namespace, context=context)
        self.planner = f'{namespace.rstrip("/")}/{planner_name}'
        self.cond = threading.Condition()
        self.poses = []
        self.markers = []
        self.hand_poses = []
        self.diagnostics = []
        self.polygon_pub = self.create_publisher(PolygonStamped, 'object_polygon',
                                                 input_qos(10))
        self.mesh_pub = self.create_publisher(Mesh, 'object_mesh', input_qos(10))
        self.cloud_pub = self.create_publisher(PointCloud2, 'object_cloud', input_qos(10))
        self.primitive_pub = self.create_publisher(SolidPrimitive, 'object_primitive',
                                                   input_qos(10))
        self.marker_pub = self.create_publisher(Marker, 'object_marker', input_qos(10))
        self.create_subscription(PoseArray, 'grasp_contacts', self._on_poses, OUTPUT_QOS)
        self.create_subscription(PoseStamped, 'grasp_pose',
                                 self._appender(self.hand_poses), OUTPUT_QOS)
        self.create_subscription(DiagnosticArray, '/diagnostics',
                                 self._appender(self.diagnostics), QoSProfile(depth=10))
        self.create_subscription(MarkerArray, 'grasp_markers', self._on_markers, OUTPUT_QOS)
        self.plan_client = self.create_client(Trigger, f'{self.planner}/plan')
        self.set_client = self.create_client(SetParameters,
                                             f'{self.planner}/set_parameters')
        self.get_client = self.create_client(GetParameters,
                                             f'{self.planner}/get_parameters')

    def collect(self, msg_type, topic, qos):
        """Subscribe *topic* and return the list its messages are appended to (under cond)."""
        received = []
        self.create_subscription(msg_type, topic, self._appender(received), qos)
        return received

    def _appender(self, received):
        def on_message(msg):
            with self.cond:
                received.append(msg)
                self.cond.notify_all()
        return on_message

    def diagnostic_values(self):
        """Return the key-value dict of the planner's latest diagnostics, or None."""
        name = f'{self.planner}: planning'
        with self.cond:
            for array in reversed(self.diagnostics):
                for status in array.status:
                    if status.name == name:
                        return {kv.key: kv.value for kv in status.values}
        return None

    def _on_poses(self, msg):
        with self.cond:
            self.poses.append(msg)
            self.cond.notify_all()

    def _on_markers(self, msg):
        with self.cond:
            self.markers.append(msg)
            self.cond.notify_all()

    def wait_for(self, predicate, timeout=TIMEOUT):
        """
        Wait until ``predicate()`` (called under the lock) is true; return it.

        The predicate must not block (no service calls): the subscription callbacks need
        the lock, and an executor whose threads all wait for it cannot deliver a response.
        """
        deadline = time.monotonic() + timeout
        with self.cond:
            while not predicate():
                left = deadline - time.monotonic()
                if left <= 0.0:
                    return predicate()
                self.cond.wait(min(left, 0.1))
            return True

    def wait_connected(self, timeout=TIMEOUT):
        """Wait until the planner subscribes our inputs and serves its services."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            inputs = (self.polygon_pub, self.mesh_pub, self.cloud_pub, self.primitive_pub,
                      self.marker_pub)
            if (all(pub.get_subscription_count() > 0 for pub in inputs)
                    and self.plan_client.service_is_ready()
                    and self.set_client.service_is_ready()
                    and self.get_client.service_is_ready()):
                return True
            self.plan_client.wait_for_service(timeout_sec=0.05)
        return False

    def poses_with_stamp(self, sec, nanosec=0):
        """Received PoseArrays whose stamp is (sec, nanosec)."""
        with self.cond:
            return [m for m in self.poses
                    if (m.header.stamp.sec, m.header.stamp.nanosec) == (sec, nanosec)]

    def wait_poses(self, sec, nanosec=0, count=1, timeout=TIMEOUT):
        """Wait for *count* PoseArrays stamped (sec, nanosec); return the last or None."""
        def ready():
            return len([m for m in self.poses
                        if (m.header.stamp.sec, m.header.stamp.nanosec) == (sec, nanosec)
                        ]) >= count
        if not self.wait_for(ready, timeout):
            return None
        return self.poses_with_stamp(sec, nanosec)[-1]

    def call(self, client, request, timeout=TIMEOUT):
        """Call a service and wait for the response (None on timeout)."""
        if not client.wait_for_service(timeout_sec=timeout):
            return None
        done = threading.Event()
        future = client.call_async(request)
        future.add_done_callback(lambda _: done.set())
        if not done.wait(timeout):
            client.remove_pending_request(future)
            return None
        return future.result()

    def plan(self, timeout=TIMEOUT):
        """Call ``~/plan``; return the Trigger response."""
        return self.call(self.plan_client, Trigger.Request(), timeout)

    def set_parameters(self, timeout=TIMEOUT, **values):
        """Set planner parameters through its parameter service; return the results."""
        request = SetParameters.Request(
            parameters=[Parameter(name=k, value=parameter_value(v)) for k, v in values.items()])
        response = self.call(self.set_client, request, timeout)
        return None if response is None else list(response.results)

    def get_parameters(self, *names, timeout=TIMEOUT):
        """Return the planner's parameter values by name (Python values)."""
        response = self.call(self.get_client, GetParameters.Request(names=list(names)),
                             timeout)
        if response is None:
            return None
        return {n: python_value(v) for n, v in zip(names, response.values)}


def parameter_value(value):
    """Wrap a Python value in ``rcl_interfaces/ParameterValue``."""
    if isinstance(value, bool):
        return ParameterValue(type=ParameterType.PARAMETER_BOOL, bool_value=value)
    if isinstance(value, int):
        return ParameterValue(type=ParameterType.PARAMETER_INTEGER, integer_value=value)
    if isinstance(value, float):
        return ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value)
    return ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=str(value))


def python_value(value):
    """Unwrap ``rcl_interfaces/ParameterValue`` into a Python value."""
    return {
        ParameterType.PARAMETER_BOOL: value.bool_value,
        ParameterType.PARAMETER_INTEGER: value.integer_value,
        ParameterType.PARAMETER_DOUBLE: value.double_value,
        ParameterType.PARAMETER_STRING: value.string_value,
    }.get(value.type)
