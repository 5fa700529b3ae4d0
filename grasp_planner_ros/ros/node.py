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

All geometry lives in :mod:`grasp_planner_ros.ros.conversions` and the core, and the
parameters are declared in :mod:`grasp_planner_ros.ros.params`; this module only wires
parameters, QoS and callbacks.
"""

from collections import deque
import json
import sys
import threading

from geometry_msgs.msg import PolygonStamped, PoseArray
from rcl_interfaces.msg import SetParametersResult
import rclpy
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from shape_msgs.msg import Mesh
from std_msgs.msg import Header
from std_srvs.srv import Trigger
from visualization_msgs.msg import MarkerArray

from .conversions import plan_from_message, plan_from_shape
from .markers import clear_markers
from .params import (config_from_parameters, find_default_config, PARAMETER_FIELDS,
                     PARAMETERS, parameters_from_config, PlannerConfig, read_parameter_file,
                     SCHEMA)
from ..core.errors import GraspPlanningError
from ..core.shapes import load_shape

__all__ = ['GraspPlannerNode', 'OUTPUT_QOS', 'input_qos', 'output_qos', 'create_executor',
           'main', 'NODE_NAME']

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


def create_executor(context=None):
    """
    Return the executor :func:`main` spins the node with (tests spin the same one).

    Planning runs on the node's worker thread, so one executor thread suffices for the
    subscriptions, ``~/plan`` and the parameter services (see :class:`GraspPlannerNode`);
    it keeps up with a 100 Hz stream, where rclpy's MultiThreadedExecutor dropped a fifth
    of it on two cores.
    """
    return SingleThreadedExecutor(context=context)


class GraspPlannerNode(Node):
    """
    Plan optimum grasps of the shapes it receives and publish them as poses and markers.

    Parameters
    ----------
    node_name : str
        Node name, ``grasp_planner`` by default.
    default_config : str or None or False
        Parameter file supplying the declared defaults; None searches the usual places
        (:func:`~grasp_planner_ros.ros.params.find_default_config`), False uses the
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
        self._jobs = deque()                   # (topic, msg, stamp) or _REPLAN, oldest first
        self._jobs_ready = threading.Condition()
        self._stopping = False
        # Concurrency: subscription callbacks only queue the message; one worker thread plans
        # queued messages and re-plans in order and publishes (rclpy publishers are thread
        # safe).  So planning a large mesh never blocks the executor: ~/plan and the
        # parameter services stay responsive under any executor, including the
        # single-threaded one of create_executor() that main() uses.
        self._worker = threading.Thread(target=self._work, name='grasp_planner_worker',
                                        daemon=True)
        self._create_interfaces()
        self._worker.start()
        self.add_on_set_parameters_callback(self._validate_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)
        if self._config.mesh_file:
            self._submit(_REPLAN)

    def _create_interfaces(self):
        """Create the latched publishers, the input subscriptions and ``~/plan``."""
        out_qos = output_qos(self._config.output_queue_depth)
        self._contacts_pub = self.create_publisher(PoseArray, 'grasp_contacts', out_qos)
        self._markers_pub = self.create_publisher(MarkerArray, 'grasp_markers', out_qos)
        in_qos = input_qos(self._config.input_queue_depth)
        self._mesh_sub = self.create_subscription(Mesh, 'object_mesh', self._on_mesh, in_qos)
        self._polygon_sub = self.create_subscription(
            PolygonStamped, 'object_polygon', self._on_polygon, in_qos)
        # ~/plan plans its own shape in its callback, so it never waits behind the queue;
        # its own group keeps it apart from the subscriptions under a multi-threaded
        # executor (the default group is mutually exclusive).
        self._service_group = MutuallyExclusiveCallbackGroup()
        self._plan_srv = self.create_service(Trigger, '~/plan', self._on_plan,
                                             callback_group=self._service_group)

    @property
    def config(self):
        """Return the current :class:`PlannerConfig` (immutable, replaced on changes)."""
        return self._config

    # -- parameters ------------------------------------------------------------------------

    def _declare_parameters(self, default_config):
        """Declare every parameter of the schema, defaults from the default config file."""
        path = find_default_config() if default_config is None else default_config or ''
        file_spec = SCHEMA['default_config_file']
        self.declare_parameter(file_spec.name, path, file_spec.descriptor())
        chosen = self.get_parameter(file_spec.name).value
        defaults = parameters_from_config(PlannerConfig())
        if chosen:
            # A bad default file is a start-up error: main() reports it on one line.
            values = read_parameter_file(chosen, self.get_name())
            defaults = parameters_from_config(config_from_parameters(values))
            self.get_logger().info(f'default parameters from {chosen}')
        for spec in PARAMETERS:
            if spec.field:
                self.declare_parameter(spec.name, defaults[spec.name], spec.descriptor())

    def _read_config(self):
        values = {name: self.get_parameter(name).value for name in PARAMETER_FIELDS}
        return config_from_parameters(values)

    def _validate_parameters(self, params):
        """
        Accept unless one of our parameters breaks its schema rule.

        Others (use_sim_time, ...) are not ours to judge, so they always pass here.
        """
        try:
            config_from_parameters({p.name: p.value for p in params}, base=self._config)
        except GraspPlanningError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _apply_parameters(self, params):
        if not any(p.name in PARAMETER_FIELDS for p in params):
            return
        old = self._config
        self._config = self._read_config()
        if old.publish_markers and not self._config.publish_markers:
            with self._publish_lock:
                self._markers_pub.publish(clear_markers(Header(frame_id=old.mesh_frame_id)))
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
            except Exception as exc:  # noqa: B902 - the worker must outlive any failure
                self._unexpected(f'{topic}: planning failed, nothing published', exc)

    def _unexpected(self, what, exc):
        """Log an unexpected exception in one line (type and message); the node goes on."""
        if not self._stopping:
            self.get_logger().error(f'{what}: {type(exc).__name__}: {exc}')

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
        except Exception as exc:  # noqa: B902 - the worker must outlive any failure
            self._unexpected(f're-plan of {source} failed, nothing published', exc)

    def _on_plan(self, request, response):
        config = self._config
        try:
            out = self._plan_latest(config)
        except GraspPlanningError as exc:
            response.success, response.message = False, str(exc)
            return response
        except Exception as exc:  # noqa: B902 - a failed reply, never a crashed process
            self._unexpected('~/plan failed', exc)
            response.success = False
            response.message = f'planning failed: {type(exc).__name__}: {exc}'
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
        executor = create_executor()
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
