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
The ``grasp_planner`` rclpy node: shapes in, contact poses and RViz markers out.

Topics (relative names, so remapping and namespaces work):

- subscribes ``object_mesh`` (shape_msgs/Mesh, frame from ``mesh_frame_id``) and
  ``object_polygon`` (geometry_msgs/PolygonStamped, points in any plane of its frame);
- publishes ``grasp_contacts`` (geometry_msgs/PoseArray) and ``grasp_markers``
  (visualization_msgs/MarkerArray), latched;
- serves ``~/plan`` (std_srvs/Trigger): plan the latest shape (or ``mesh_file``).

All geometry lives in :mod:`grasp_planner_ros.conversions` and the core; this module only
wires parameters, QoS and callbacks.
"""

from collections import deque
import json
import sys
import threading

from geometry_msgs.msg import PolygonStamped, PoseArray
from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                SetParametersResult)
import rclpy
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from shape_msgs.msg import Mesh
from std_msgs.msg import Header
from std_srvs.srv import Trigger
from visualization_msgs.msg import Marker, MarkerArray

from .conversions import (config_from_parameters, find_default_config, parameters_from_config,
                          plan_from_message, plan_from_shape, PlannerConfig,
                          read_parameter_file)
from ..core.errors import GraspPlanningError
from ..core.prism import warm_up

__all__ = ['GraspPlannerNode', 'OUTPUT_QOS', 'input_qos', 'output_qos', 'main', 'NODE_NAME']

NODE_NAME = 'grasp_planner'

#: Results are state, not a stream: RELIABLE + TRANSIENT_LOCAL with depth 1 latches the
#: latest grasp, so a late subscriber (RViz, the next pipeline step) gets it on connect.
OUTPUT_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)

#: Marker in the worker's queue for "re-plan the latest shape with the current parameters".
_REPLAN = object()

#: Longest wait for the worker to finish its current plan when the node is destroyed (s).
_WORKER_JOIN_S = 5.0

_NO_SHAPE = ('nothing to plan: no shape received on object_mesh or object_polygon '
             'and mesh_file is empty')


def output_qos(depth):
    """
    Return the output QoS: :data:`OUTPUT_QOS` with keep-last *depth* (1 by default).

    A reliable writer with depth 1 overwrites a grasp not yet acknowledged by a slow reader;
    pipelines that must see every grasp of a fast stream raise ``output_queue_depth``.
    """
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


def input_qos(depth):
    """
    Return the input QoS: RELIABLE, VOLATILE, KEEP_LAST(*depth*).

    Reliable so a shape published once is not lost; keep-last with a small depth so that a
    planner falling behind (large meshes) drops stale shapes instead of queueing them, while
    a burst of a fast stream (100 Hz polygons) is absorbed.  VOLATILE matches both volatile
    and transient-local publishers.
    """
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)


def _descriptors():
    inf = float('inf')
    return {
        'fingers': ParameterDescriptor(
            description='Number of fingers: 2 (maximum chord, planar shapes only) or 3 '
                        '(circumscribing equilateral triangle or prism).',
            additional_constraints='2 or 3',
            integer_range=[IntegerRange(from_value=2, to_value=3, step=1)]),
        'friction_coefficient': ParameterDescriptor(
            description='Coulomb friction coefficient mu at the contacts (dimensionless).',
            additional_constraints='finite, >= 0',
            floating_point_range=[FloatingPointRange(from_value=0.0, to_value=inf)]),
        'force_norm': ParameterDescriptor(
            description="Finger-force norm of Q1/Q2: 'l1' (sum of normal forces) or "
                        "'linf' (largest normal force).",
            additional_constraints="one of 'l1', 'linf'"),
        'mesh_frame_id': ParameterDescriptor(
            description='Frame id stamped on results for shape_msgs/Mesh inputs, which '
                        'have no header.',
            additional_constraints='non-empty, no surrounding spaces'),
        'mesh_file': ParameterDescriptor(
            description="Mesh or shape file (or 'builtin:NAME') planned by ~/plan and on "
                        "parameter changes instead of the latest message; '' = none. "
                        "Units are the file's (metres expected)."),
        'max_vertices': ParameterDescriptor(
            description='Inputs with more vertices (polygon points, mesh vertices) are '
                        'rejected with a warning.',
            integer_range=[IntegerRange(from_value=3, to_value=100000000, step=1)]),
        'planarity_tolerance': ParameterDescriptor(
            description='Out-of-plane distance allowed for polygon points, relative to the '
                        'polygon radius (dimensionless; float32 rounding is always allowed).',
            floating_point_range=[FloatingPointRange(from_value=0.0, to_value=0.5)]),
        'publish_markers': ParameterDescriptor(
            description='Publish RViz markers on grasp_markers.'),
        'marker_scale': ParameterDescriptor(
            description='Marker size in metres (input units); 0 sizes them from the grasp.',
            floating_point_range=[FloatingPointRange(from_value=0.0, to_value=1000.0)]),
        'input_queue_depth': ParameterDescriptor(
            description='Depth of the keep-last input subscriptions (messages).',
            read_only=True,
            integer_range=[IntegerRange(from_value=1, to_value=1000, step=1)]),
        'output_queue_depth': ParameterDescriptor(
            description='Depth of the latched outputs (messages): 1 latches the latest grasp; '
                        'raise it so subscribers of a fast stream miss none.',
            read_only=True,
            integer_range=[IntegerRange(from_value=1, to_value=1000, step=1)]),
        'default_config_file': ParameterDescriptor(
            description="Parameter file whose values are this node's defaults (found in the "
                        "package share directory or source checkout; '' = built-in "
                        'defaults). Override with -p to read another file.',
            read_only=True),
    }


class GraspPlannerNode(Node):
    """
    Plan optimum grasps of the shapes it receives and publish them as poses and markers.

    Parameters
    ----------
    node_name : str
        Node name, ``grasp_planner`` by default.
    default_config : str or None or False
        Parameter file supplying the declared defaults; None searches the usual places
        (:func:`~grasp_planner_ros.conversions.find_default_config`), False uses the
        built-in defaults only.
    **kwargs
        Passed to :class:`rclpy.node.Node` (``context``, ``namespace``, ...).

    Raises
    ------
    GraspPlanningError
        If the parameters given at start-up are invalid.

    """

    def __init__(self, node_name=NODE_NAME, default_config=None, **kwargs):
        """Declare parameters, create the interfaces, and plan ``mesh_file`` if set."""
        super().__init__(node_name, **kwargs)
        self._declare_parameters(default_config)
        self._config = self._read_config()
        self._lock = threading.Lock()          # guards _latest and _mesh_cache
        self._publish_lock = threading.Lock()  # keeps poses and markers of one plan together
        self._latest = None                    # (topic, msg, header or None)
        self._mesh_cache = (None, None)        # (mesh_file, loaded shape)
        out_qos = output_qos(self._config.output_queue_depth)
        # Load the 3-D solver's compiled loops before the topics exist: once the node is
        # visible its first solid plans at full speed, and a burst of queued messages cannot
        # build up behind a compile (about 0.8 s from numba's cache, 24 s without).
        try:
            warm_up()
        except Exception as exc:  # noqa: B902 - planar planning still works without them
            self.get_logger().warning(f'3-D solver warm-up failed: {exc}')

        # Concurrency: subscription callbacks only queue the message; one worker thread plans
        # queued messages and re-plans in order and publishes (rclpy publishers are thread
        # safe).  So planning a large mesh never blocks the executor: ~/plan and the
        # parameter services stay responsive under any executor, and main() can use the
        # single-threaded one, which keeps up with a 100 Hz stream where rclpy's
        # MultiThreadedExecutor dropped a fifth of it on two cores, with trivial callbacks.
        # ~/plan plans its own shape in its callback, so it never waits behind the queue.
        self._service_group = MutuallyExclusiveCallbackGroup()
        self._contacts_pub = self.create_publisher(PoseArray, 'grasp_contacts', out_qos)
        self._markers_pub = self.create_publisher(MarkerArray, 'grasp_markers', out_qos)
        depth = self._config.input_queue_depth
        self._mesh_sub = self.create_subscription(
            Mesh, 'object_mesh', self._on_mesh, input_qos(depth))
        self._polygon_sub = self.create_subscription(
            PolygonStamped, 'object_polygon', self._on_polygon, input_qos(depth))
        self._plan_srv = self.create_service(Trigger, '~/plan', self._on_plan,
                                             callback_group=self._service_group)
        self._jobs = deque()                   # (topic, msg, stamp) or _REPLAN, oldest first
        self._jobs_ready = threading.Condition()
        self._stopping = False
        self._worker = threading.Thread(target=self._work, name='grasp_planner_worker',
                                        daemon=True)
        self._worker.start()
        self.add_on_set_parameters_callback(self._validate_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)
        if self._config.mesh_file:
            self._submit(_REPLAN)

    @property
    def config(self):
        """Return the current :class:`PlannerConfig` (immutable, replaced on changes)."""
        return self._config

    # -- parameters ------------------------------------------------------------------------

    def _declare_parameters(self, default_config):
        path = find_default_config() if default_config is None else default_config or ''
        self.declare_parameter('default_config_file', path,
                               _descriptors()['default_config_file'])
        chosen = self.get_parameter('default_config_file').value
        defaults = parameters_from_config(PlannerConfig())
        if chosen:
            # A bad default file is a start-up error: main() reports it on one line.
            values = read_parameter_file(chosen, self.get_name())
            defaults = parameters_from_config(config_from_parameters(values))
            self.get_logger().info(f'default parameters from {chosen}')
        descriptors = _descriptors()
        for name, value in defaults.items():
            self.declare_parameter(name, value, descriptors[name])

    def _read_config(self):
        values = {name: self.get_parameter(name).value
                  for name in parameters_from_config(PlannerConfig())}
        return config_from_parameters(values)

    def _validate_parameters(self, params):
        """
        Accept unless one of our parameters breaks its rule.

        Others (use_sim_time, ...) are not ours to judge, so they always pass here.
        """
        updates = {p.name: p.value for p in params
                   if p.name in parameters_from_config(self._config)}
        try:
            config_from_parameters(updates, base=self._config)
        except GraspPlanningError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _apply_parameters(self, params):
        names = parameters_from_config(self._config)
        if not any(p.name in names for p in params):
            return
        old = self._config
        self._config = self._read_config()
        if old.publish_markers and not self._config.publish_markers:
            with self._publish_lock:
                self._markers_pub.publish(MarkerArray(markers=[Marker(
                    header=Header(frame_id=old.mesh_frame_id), ns='grasp',
                    action=Marker.DELETEALL)]))
        self._submit(_REPLAN)

    # -- planning --------------------------------------------------------------------------

    def _on_polygon(self, msg):
        self._receive(self._polygon_sub.topic_name, msg, None)

    def _on_mesh(self, msg):
        # A Mesh has no header: stamp it with the receive time, in mesh_frame_id.
        stamp = self.get_clock().now().to_msg()
        self._receive(self._mesh_sub.topic_name, msg, stamp)

    def _receive(self, topic, msg, stamp):
        with self._lock:
            self._latest = (topic, msg, stamp)
        self._submit((topic, msg, stamp))

    def _submit(self, job):
        """Queue *job* for the worker; drop the oldest message beyond the input depth."""
        dropped = None
        with self._jobs_ready:
            self._jobs.append(job)
            messages = sum(1 for j in self._jobs if j is not _REPLAN)
            if messages > self._config.input_queue_depth:
                for j in self._jobs:
                    if j is not _REPLAN:
                        self._jobs.remove(j)
                        dropped = j[0]
                        break
            self._jobs_ready.notify()
        if dropped is not None:
            self.get_logger().warning(
                f'{dropped}: planner behind by more than input_queue_depth='
                f'{self._config.input_queue_depth} messages, dropped the oldest',
                throttle_duration_sec=1.0)

    def _work(self):
        """Worker thread: plan queued messages and re-plans, in order, until destroyed."""
        while True:
            with self._jobs_ready:
                while not self._jobs and not self._stopping:
                    self._jobs_ready.wait()
                if self._stopping:
                    return
                job = self._jobs.popleft()
            if job is _REPLAN:
                self._on_replan()
                continue
            topic, msg, stamp = job
            try:
                self._plan_and_publish(self._config, topic, msg, stamp)
            except GraspPlanningError as exc:
                self.get_logger().warning(f'{topic}: bad shape, nothing published: {exc}')

    def destroy_node(self):
        """Stop the worker thread, then destroy the node."""
        with self._jobs_ready:
            self._stopping = True
            self._jobs_ready.notify()
        if self._worker.is_alive() and self._worker is not threading.current_thread():
            self._worker.join(timeout=_WORKER_JOIN_S)
        return super().destroy_node()

    def _plan_and_publish(self, config, topic, msg, stamp):
        if stamp is None:
            out = plan_from_message(msg, config)
        else:
            out = plan_from_message(msg, config, Header(frame_id=config.mesh_frame_id,
                                                        stamp=stamp))
        self._publish(out, config)
        return out

    def _plan_file(self, config):
        with self._lock:
            name, shape = self._mesh_cache
        if name != config.mesh_file:
            from .shapes import load_shape
            shape = load_shape(config.mesh_file)
            with self._lock:
                self._mesh_cache = (config.mesh_file, shape)
        header = Header(frame_id=config.mesh_frame_id, stamp=self.get_clock().now().to_msg())
        out = plan_from_shape(shape, config, header)
        self._publish(out, config)
        return out

    def _plan_latest(self, config):
        """Plan mesh_file if set, else the latest message; None when there is nothing."""
        if config.mesh_file:
            return self._plan_file(config)
        with self._lock:
            latest = self._latest
        if latest is None:
            return None
        return self._plan_and_publish(config, *latest)

    def _publish(self, out, config):
        with self._publish_lock:
            self._contacts_pub.publish(out.poses)
            if config.publish_markers:
                self._markers_pub.publish(out.markers)

    def _on_replan(self):
        config = self._config
        source = config.mesh_file or 'the latest shape'
        try:
            self._plan_latest(config)
        except GraspPlanningError as exc:
            self.get_logger().warning(f're-plan of {source} failed, nothing published: {exc}')

    def _on_plan(self, request, response):
        config = self._config
        try:
            out = self._plan_latest(config)
        except GraspPlanningError as exc:
            response.success, response.message = False, str(exc)
            return response
        if out is None:
            response.success, response.message = False, _NO_SHAPE
        else:
            response.success = True
            response.message = json.dumps(out.result.to_dict())
        return response


def main(args=None):
    """Run the node until SIGINT or SIGTERM; return 0, or 2 for invalid start-up parameters."""
    rclpy.init(args=args)
    node = None
    status = 0
    try:
        node = GraspPlannerNode()
        # Planning runs on the node's worker thread, so one executor thread suffices for the
        # subscriptions, ~/plan and the parameter services (see GraspPlannerNode.__init__).
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (GraspPlanningError, ParameterException) as exc:
        print(f'grasp_planner: {exc}', file=sys.stderr)
        status = 2
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return status


if __name__ == '__main__':
    sys.exit(main())
