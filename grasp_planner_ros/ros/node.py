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
The ``grasp_planner`` rclpy node: shapes in, contact poses, a hand pose and markers out.

Topics (relative names, so remapping and namespaces work):

- subscribes ``object_mesh`` (shape_msgs/Mesh, frame from ``mesh_frame_id``),
  ``object_polygon`` (geometry_msgs/PolygonStamped, points in any plane of its frame),
  ``object_cloud`` (sensor_msgs/PointCloud2, float x, y, z fields), ``object_primitive``
  (shape_msgs/SolidPrimitive, centred at the origin of ``mesh_frame_id``) and
  ``object_marker`` (visualization_msgs/Marker of type TRIANGLE_LIST, in its header's
  frame), all ``raw=True``: the worker parses or deserializes the bytes itself
  (:mod:`~grasp_planner_ros.ros.cdr`, :func:`~grasp_planner_ros.ros.conversions.plan_from_bytes`);
- publishes ``grasp_contacts`` (geometry_msgs/PoseArray), ``grasp_pose``
  (geometry_msgs/PoseStamped), ``grasp_candidates`` (geometry_msgs/PoseArray: the hand poses
  of the ``candidates`` ranked grasps, best first) and ``grasp_markers``
  (visualization_msgs/MarkerArray), latched, and ``/diagnostics``
  (diagnostic_msgs/DiagnosticArray) at 1 Hz;
- serves ``~/plan`` (std_srvs/Trigger): plan the latest shape (or ``mesh_file``).

All geometry lives in :mod:`grasp_planner_ros.ros.conversions` and the core, and the
parameters are declared in :mod:`grasp_planner_ros.ros.params`; this module only wires
parameters, QoS, threads and callbacks.

No grasp meeting the hand limits is an answer: empty PoseArrays on ``grasp_contacts`` and
``grasp_candidates`` (``grasp_pose`` is not published), the markers cleared, the reason
warned once per shape and settings, ``feasible: false`` in ``~/plan`` and a WARN status.
"""

from collections import deque, OrderedDict
from functools import partial
import itertools
import json
import os
import queue
import sys
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PolygonStamped, PoseArray, PoseStamped
from rcl_interfaces.msg import SetParametersResult
import rclpy
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.exceptions import ParameterException, ParameterUninitializedException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, qos_policy_name_from_kind, QoSProfile,
                       ReliabilityPolicy)
from rclpy.task import Future
from sensor_msgs.msg import PointCloud2
from shape_msgs.msg import Mesh, SolidPrimitive
from std_msgs.msg import Header
from std_srvs.srv import Trigger
from visualization_msgs.msg import Marker, MarkerArray

from . import cdr
from .conversions import plan_from_bytes, plan_from_shape
from .diagnostics import diagnostic_array, PlannerStats
from .markers import clear_markers
from .params import (config_from_parameters, find_default_config, PARAMETER_FIELDS,
                     PARAMETERS, parameters_from_config, PlannerConfig, read_parameter_file,
                     SCHEMA)
from ..core.errors import GraspPlanningError
from ..core.planner import plan_grasp
from ..core.shapes import load_shape

__all__ = ['GraspPlannerNode', 'OUTPUT_QOS', 'INPUTS', 'input_qos', 'output_qos',
           'create_executor', 'main', 'NODE_NAME']

NODE_NAME = 'grasp_planner'

#: The input topics: (relative name, message class, type name).
INPUTS = (('object_mesh', Mesh, cdr.MESH_TYPE),
          ('object_polygon', PolygonStamped, cdr.POLYGON_TYPE),
          ('object_cloud', PointCloud2, cdr.CLOUD_TYPE),
          ('object_primitive', SolidPrimitive, cdr.PRIMITIVE_TYPE),
          ('object_marker', Marker, cdr.MARKER_TYPE))

#: Results are state, not a stream: RELIABLE + TRANSIENT_LOCAL with depth 1 latches the
#: latest grasp, so a late subscriber (RViz, the next pipeline step) gets it on connect.
OUTPUT_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)

#: ``/diagnostics`` as diagnostic_updater publishes it: reliable, volatile, depth 10.
DIAGNOSTICS_QOS = QoSProfile(depth=10)

#: Diagnostics period (s): 1 Hz, what robot monitors expect.
DIAGNOSTICS_PERIOD_S = 1.0

#: Marker in the worker's queue for "re-plan the latest shape with the current parameters".
_REPLAN = object()

#: Infeasible shapes remembered so that each is warned about once.
_WARNED_SHAPES = 256

#: Longest wait for the worker to finish its current plan when the node is destroyed (s).
_WORKER_JOIN_S = 5.0

_NO_SHAPE = ('nothing to plan: no shape received on object_mesh, object_polygon or '
             'object_cloud and mesh_file is empty')

_RELIABILITY = {'reliable': ReliabilityPolicy.RELIABLE,
                'best_effort': ReliabilityPolicy.BEST_EFFORT}


def output_qos(depth):
    """
    Return the output QoS: :data:`OUTPUT_QOS` with keep-last *depth* (1 by default).

    A reliable writer with depth 1 overwrites a grasp not yet acknowledged by a slow reader;
    pipelines that must see every grasp of a fast stream raise ``output_queue_depth``.
    """
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


def input_qos(depth, reliability='reliable'):
    """
    Return the input QoS: *reliability* (``input_reliability``), VOLATILE, KEEP_LAST(*depth*).

    RELIABLE so a shape published once is not lost; it matches reliable publishers only.
    BEST_EFFORT matches both kinds, as sensor drivers (sensor-data QoS) need.  Keep-last with
    a small depth so that a planner falling behind (large meshes) drops stale shapes instead
    of queueing them, while a burst of a fast stream (100 Hz polygons) is absorbed.
    VOLATILE matches both volatile and transient-local publishers.
    """
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=_RELIABILITY[reliability],
                      durability=DurabilityPolicy.VOLATILE)


def create_executor(context=None):
    """
    Return the executor :func:`main` spins the node with (tests spin the same one).

    Planning runs on the node's worker threads, so one executor thread suffices for the
    subscriptions, ``~/plan`` and the parameter services (see :class:`GraspPlannerNode`);
    it keeps up with a 100 Hz stream, where rclpy's MultiThreadedExecutor dropped a fifth
    of it on two cores.
    """
    return SingleThreadedExecutor(context=context)


class GraspPlannerNode(Node):
    """
    Plan optimum grasps of the shapes it receives and publish them as poses and markers.

    Concurrency: the executor's callbacks never plan.  A subscription callback queues the
    message's bytes; one worker thread parses, plans and publishes queued messages and
    re-plans, in order.  ``~/plan`` is a coroutine: it hands its plan to a second thread
    and awaits it, so the executor goes on serving subscriptions and parameter services.
    Plans publish in the order they took their input: one that finishes after a later one
    has published publishes nothing (``~/plan`` still answers with it).  Every exception
    in planning is caught, logged in one line and counted (diagnostics); neither thread
    can end before the node is destroyed.

    Parameters
    ----------
    node_name : str
        Node name, ``grasp_planner`` by default.
    default_config : str or None or False
        Parameter file supplying the declared defaults; None searches the usual places
        (:func:`~grasp_planner_ros.ros.params.find_default_config`), False uses the
        built-in defaults only.
    solver : callable
        :func:`~grasp_planner_ros.plan_grasp` (the default) or a stand-in with its
        signature (tests inject failing and slow ones).
    **kwargs
        Passed to :class:`rclpy.node.Node` (``context``, ``namespace``, ...).

    Raises
    ------
    GraspPlanningError
        If the parameters given at start-up are invalid.

    """

    def __init__(self, node_name=NODE_NAME, default_config=None, solver=plan_grasp,
                 **kwargs):
        """Declare parameters, create the interfaces, and plan ``mesh_file`` if set."""
        super().__init__(node_name, **kwargs)
        self._declare_parameters(default_config)
        self._config = self._read_config()
        self._solver = solver
        self.stats = PlannerStats()
        self._lock = threading.Lock()          # guards _latest and _mesh_cache
        self._publish_lock = threading.Lock()  # keeps one plan's outputs together, in order
        self._latest = None                    # (topic, type name, bytes, stamp or None)
        self._mesh_cache = (None, None)        # ((mesh_file, mtime, size), loaded shape)
        self._warned = OrderedDict()           # (shape key, config) of infeasible shapes
        self._tickets = itertools.count(1)     # plans in the order they take their input
        self._published = 0                    # the ticket of the last plan published
        self._jobs = deque()                   # input tuples or _REPLAN, oldest first
        self._jobs_ready = threading.Condition()
        self._stopping = False
        self._worker = threading.Thread(target=self._work, name='grasp_planner_worker',
                                        daemon=True)
        self._service_jobs = queue.SimpleQueue()   # awaited Futures of ~/plan, or None: stop
        self._service = threading.Thread(target=self._serve, name='grasp_planner_service',
                                         daemon=True)
        self._create_interfaces()
        self._worker.start()
        self._service.start()
        self.add_on_set_parameters_callback(self._validate_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)
        if self._config.mesh_file:
            self._submit(_REPLAN)

    def _create_interfaces(self):
        """Create the publishers, the raw input subscriptions, ``~/plan`` and the timer."""
        out_qos = output_qos(self._config.output_queue_depth)
        self._contacts_pub = self.create_publisher(PoseArray, 'grasp_contacts', out_qos)
        self._pose_pub = self.create_publisher(PoseStamped, 'grasp_pose', out_qos)
        self._candidates_pub = self.create_publisher(PoseArray, 'grasp_candidates', out_qos)
        self._markers_pub = self.create_publisher(MarkerArray, 'grasp_markers', out_qos)
        self._diagnostics_pub = self.create_publisher(DiagnosticArray, '/diagnostics',
                                                      DIAGNOSTICS_QOS)
        in_qos = input_qos(self._config.input_queue_depth, self._config.input_reliability)
        self._subs = [self._subscribe(topic, cls, msgtype, in_qos)
                      for topic, cls, msgtype in INPUTS]
        # A guard condition the service thread triggers when a plan is done, so that the
        # executor wakes and resumes the awaiting ~/plan coroutine.  Reentrant: several
        # calls may wait at once.
        self._plan_done = self.create_guard_condition(lambda: None)
        self._plan_srv = self.create_service(Trigger, '~/plan', self._on_plan,
                                             callback_group=ReentrantCallbackGroup())
        self._timer = self.create_timer(DIAGNOSTICS_PERIOD_S, self._publish_diagnostics)

    def _subscribe(self, topic, cls, msgtype, qos):
        events = SubscriptionEventCallbacks(
            incompatible_qos=partial(self._on_incompatible_qos, topic))
        return self.create_subscription(cls, topic, partial(self._on_input, topic, msgtype),
                                        qos, event_callbacks=events, raw=True)

    def _on_incompatible_qos(self, topic, info):
        policy = qos_policy_name_from_kind(info.last_policy_kind)
        hint = ''
        if policy == 'RELIABILITY':
            hint = ': a best-effort (sensor-data) publisher needs input_reliability:=best_effort'
        self.get_logger().warning(
            f'{topic}: a publisher offers QoS incompatible with this subscription (policy '
            f'{policy}), so its messages never arrive{hint}', throttle_duration_sec=5.0)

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
            if spec.field and spec.kind is tuple:
                self._declare_array(spec.name, defaults[spec.name], spec.descriptor())
            elif spec.field:
                self.declare_parameter(spec.name, defaults[spec.name], spec.descriptor())

    def _declare_array(self, name, default, descriptor):
        """
        Declare a double-array parameter: an empty list is typed, not a byte array.

        rclpy infers BYTE_ARRAY from an empty list, and a parameter file's ``[]`` arrives
        unset: both are taken as the empty double array.
        """
        array = Parameter.Type.DOUBLE_ARRAY
        override = self._parameter_overrides.get(name)    # rclpy has no public getter
        empty = override is not None and (
            override.type_ == Parameter.Type.NOT_SET
            or (override.type_.name.endswith('_ARRAY') and len(override.value) == 0))
        self.declare_parameter(name, array, descriptor, ignore_override=empty)
        if not empty:
            try:
                self.get_parameter(name).value
                return
            except ParameterUninitializedException:
                pass            # no override: the default
        self.set_parameters([Parameter(name, array, [] if empty else list(default))])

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

    # -- inputs ----------------------------------------------------------------------------

    def _on_input(self, topic, msgtype, data):
        # A Mesh or a SolidPrimitive has no header: stamp it with the receive time, in
        # mesh_frame_id.
        stamp = self.get_clock().now().to_msg() if msgtype in cdr.HEADERLESS_TYPES else None
        job = (topic, msgtype, data, stamp)
        with self._lock:
            self._latest = job
        self._submit(job)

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
            self.stats.record_drop()
            self.get_logger().warning(
                f'{dropped}: planner behind by more than input_queue_depth='
                f'{self._config.input_queue_depth} messages, dropped the oldest',
                throttle_duration_sec=1.0)

    def queue_depth(self):
        """Return how many inputs wait for the worker now."""
        with self._jobs_ready:
            return sum(1 for j in self._jobs if j is not _REPLAN)

    # -- the worker ------------------------------------------------------------------------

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
                config = self._config
                self._attempt(f're-plan of {config.mesh_file or "the latest shape"}',
                              self._plan_latest, config)
            else:
                self._attempt(job[0], self._plan_input, self._config, job)

    def _attempt(self, what, plan, *args):
        """
        Run ``plan(*args)``, timed and counted; return ``(output or None, error or None)``.

        A bad input is a warning, anything else an error: logged in one line and counted,
        never raised, so neither planning thread can die of it.
        """
        start = time.perf_counter()
        try:
            out = plan(*args)
        except GraspPlanningError as exc:
            self.stats.record_rejection(exc)
            self._log(what, exc, self.get_logger().warning)
            return None, str(exc)
        except Exception as exc:  # noqa: B902 - the node must outlive any failure
            self.stats.record_failure(exc)
            self._log(what, exc, self.get_logger().error)
            return None, f'planning failed: {type(exc).__name__}: {exc}'
        if out is not None:
            self.stats.record_plan((time.perf_counter() - start) * 1e3, out.result)
            if not out.result.feasible:
                self._warn_infeasible(what, out, args[0])
        return out, None

    def _warn_infeasible(self, what, out, config):
        """Warn about a shape no grasp of the hand fits, once per shape and settings."""
        key = (out.shape_key, config)
        with self._lock:
            seen = key in self._warned
            self._warned[key] = True
            self._warned.move_to_end(key)
            while len(self._warned) > _WARNED_SHAPES:
                self._warned.popitem(last=False)
        if not seen and not self._stopping and self.context.ok():
            self.get_logger().warning(
                f'{what}: no feasible grasp, empty PoseArray published: {out.result.reason}')

    def _log(self, what, exc, log):
        """Log a failure in one line; silent once the node or its context is shutting down."""
        if self._stopping or not self.context.ok():
            return
        kind = 'bad input' if isinstance(exc, GraspPlanningError) else 'planning failed'
        log(f'{what}: {kind}, nothing published: {type(exc).__name__}: {exc}')

    def _plan_input(self, config, job):
        topic, msgtype, data, stamp = job
        ticket = next(self._tickets)
        header = None
        if stamp is not None:
            header = Header(frame_id=config.mesh_frame_id, stamp=stamp)
        out = plan_from_bytes(msgtype, data, config, header, solver=self._solver)
        if not out.poses.header.frame_id:
            self.get_logger().warning(f'{topic}: the input has an empty frame_id, so the '
                                      'grasp has none either', throttle_duration_sec=5.0)
        self._publish(out, ticket)
        return out

    def _plan_file(self, config):
        ticket = next(self._tickets)
        path = config.mesh_file
        try:
            info = os.stat(path)
            key = (path, info.st_mtime_ns, info.st_size)   # a rewritten file is reloaded
        except OSError:
            key = (path, None, None)                       # builtin:NAME, or load_shape says
        with self._lock:
            cached, shape = self._mesh_cache
        if cached != key:
            shape = load_shape(path)
            with self._lock:
                self._mesh_cache = (key, shape)
        header = Header(frame_id=config.mesh_frame_id, stamp=self.get_clock().now().to_msg())
        out = plan_from_shape(shape, config, header, solver=self._solver)
        self._publish(out, ticket)
        return out

    def _plan_latest(self, config):
        """Plan mesh_file if set, else the latest message; None when there is nothing."""
        if config.mesh_file:
            return self._plan_file(config)
        with self._lock:
            latest = self._latest
        if latest is None:
            return None
        return self._plan_input(config, latest)

    def _publish(self, out, ticket):
        """
        Publish a plan's outputs unless a plan that took its input later has published.

        The worker and ~/plan plan at the same time, so a slow ~/plan could otherwise
        latch an older shape's grasp over a newer one.
        """
        with self._publish_lock:
            if ticket < self._published:
                return
            self._published = ticket
            self._contacts_pub.publish(out.poses)
            if out.pose is not None:              # no hand pose without a feasible grasp
                self._pose_pub.publish(out.pose)
            self._candidates_pub.publish(out.candidates)
            if self._config.publish_markers:      # the current value: it may have changed
                self._markers_pub.publish(out.markers)

    # -- ~/plan and diagnostics ------------------------------------------------------------

    async def _on_plan(self, request, response):
        """Plan on the service thread and await it: the executor is never blocked."""
        done = Future()
        self._service_jobs.put(done)
        out, error = await done
        if error is not None:
            response.success, response.message = False, error
        elif out is None:
            response.success, response.message = False, _NO_SHAPE
        else:
            response.success = True
            response.message = json.dumps(out.result.to_dict())
        return response

    def _serve(self):
        """Service thread: plan each ~/plan request in turn, until destroyed."""
        while True:
            done = self._service_jobs.get()
            if done is None:
                return
            done.set_result(self._attempt('~/plan', self._plan_latest, self._config))
            try:
                self._plan_done.trigger()      # wake the executor to resume the coroutine
            except Exception:  # noqa: B902 - InvalidHandle: the node is being destroyed
                return

    def _publish_diagnostics(self):
        self._diagnostics_pub.publish(diagnostic_array(
            self.stats, self.get_fully_qualified_name(), self.get_clock().now().to_msg(),
            self.queue_depth()))

    def destroy_node(self):
        """Stop the worker threads, then destroy the node."""
        with self._jobs_ready:
            self._stopping = True
            self._jobs_ready.notify()
        self._service_jobs.put(None)
        # Both threads are daemons: a plan still running after the wait ends with the
        # process and publishes nothing (its publishers are gone with the node).
        for thread in (self._worker, self._service):
            if thread.is_alive() and thread is not threading.current_thread():
                thread.join(timeout=_WORKER_JOIN_S)
        return super().destroy_node()


#: The process's GIL switch interval under main() (s).  A subscription callback wakes the
#: worker, which then waits for the executor thread to block in its wait set or for this
#: interval (5 ms by default) to pass; 0.1 ms cuts that hand-off from about 0.7 ms to
#: 0.2 ms.  The planning kernels release the GIL, so they do not pay for the switches.
SWITCH_INTERVAL_S = 1e-4


def main(args=None):
    """Run the node until SIGINT or SIGTERM; return 0, or 2 for invalid start-up parameters."""
    sys.setswitchinterval(SWITCH_INTERVAL_S)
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
