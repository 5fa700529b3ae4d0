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
Offline grasp planning over rosbag2 files, and replay of bags into live topics.

``grasp-planner bag IN OUT`` reads every ``shape_msgs/msg/Mesh`` and
``geometry_msgs/msg/PolygonStamped`` message of a bag (MCAP or sqlite3), plans it with
:func:`grasp_planner_ros.conversions.plan_from_message` (the code the live node runs) and
writes a bag holding the input unchanged plus a ``PoseArray`` on ``<topic>/grasp_contacts``
and a ``MarkerArray`` on ``<topic>/grasp_markers`` per planned message, at the input's log
time.  Messages travel as raw CDR: rosbags reads and writes the bytes, rclpy deserialises
them into its own message classes and serialises the outputs, so the numbers are bit for bit
those the node publishes.

``grasp-planner replay BAG`` publishes a bag's messages with rclpy publishers, with the
recorded timing scaled by ``--rate`` and optionally ``/clock``: ``ros2 bag play`` for machines
without it.

rosbags and rclpy are imported when a command runs, not at import, so the CLI's other
commands work on machines without them.
"""

import argparse
from collections import Counter
import contextlib
from dataclasses import dataclass, field, replace
import importlib
import math
import os
from pathlib import Path
import shutil
import signal
import sys
import tempfile
import threading
import time
from typing import Dict, Optional, Sequence

from ..core.errors import GraspPlanningError, ShapeLoadError

__all__ = [
    'BagError',
    'BagSummary',
    'MESH_TYPE',
    'POLYGON_TYPE',
    'POSES_TYPE',
    'MARKERS_TYPE',
    'CONTACTS_SUFFIX',
    'MARKERS_SUFFIX',
    'STORAGES',
    'plan_bag',
    'replay_bag',
    'register_subcommands',
]

MESH_TYPE = 'shape_msgs/msg/Mesh'
POLYGON_TYPE = 'geometry_msgs/msg/PolygonStamped'
POSES_TYPE = 'geometry_msgs/msg/PoseArray'
MARKERS_TYPE = 'visualization_msgs/msg/MarkerArray'
CLOCK_TYPE = 'rosgraph_msgs/msg/Clock'

#: Output topics are the input topic plus these suffixes.
CONTACTS_SUFFIX = '/grasp_contacts'
MARKERS_SUFFIX = '/grasp_markers'

#: Storage plugins rosbags reads and writes.
STORAGES = ('mcap', 'sqlite3')

#: rosbag2 metadata version written: 8 is what ROS 2 Jazzy's rosbag2 writes and reads.
BAG_VERSION = 8

#: Rate (Hz) at which ``replay --clock`` publishes /clock between messages.
CLOCK_HZ = 100.0

#: History depth of replay publishers when the bag recorded no QoS for a topic.
REPLAY_DEPTH = 10

#: Seconds ``replay`` waits at the end for subscribers to acknowledge the last messages.
ACK_TIMEOUT_S = 5.0

#: Seconds between progress bar redraws.
PROGRESS_PERIOD_S = 0.1

#: Exit status for bad input (CLI convention of the package) and for an interrupted run.
EXIT_OK = 0
EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130

_PLANNABLE = (MESH_TYPE, POLYGON_TYPE)
_STORAGE_SUFFIX = {'.mcap': 'mcap', '.db3': 'sqlite3'}


class BagError(ShapeLoadError):
    """A bag cannot be read or written: missing, corrupt, truncated, unknown storage, exists."""


@dataclass(frozen=True)
class BagSummary:
    """
    What :func:`plan_bag` did.

    Attributes
    ----------
    read : int
        Messages read from the input bag, all topics.
    plannable : int
        Of these, Mesh and PolygonStamped messages on the selected topics.
    planned : int
        Plannable messages that gave a grasp (one PoseArray and one MarkerArray each).
    rejected : int
        Plannable messages skipped with a warning; ``plannable == planned + rejected``.
    reasons : dict of str to int
        Rejections counted by reason: the exception class name, or
        ``'DeserializationError'`` for bytes that are not a valid message of the type.
    written : int
        Messages written to the output bag.
    attempted : int
        Messages handed to ``plan_from_message`` (those that deserialised).
    wall_s : float
        Seconds for the whole run, reading and writing included.
    planning_s : float
        Seconds spent in ``plan_from_message`` alone.
    input_storage, output_storage : str
        'mcap' or 'sqlite3'.

    """

    read: int
    plannable: int
    planned: int
    rejected: int
    reasons: Dict[str, int] = field(default_factory=dict)
    attempted: int = 0
    written: int = 0
    wall_s: float = 0.0
    planning_s: float = 0.0
    input_storage: str = ''
    output_storage: str = ''

    @property
    def planning_rate(self):
        """Messages per second of ``plan_from_message`` time (0.0 when nothing was planned)."""
        return self.attempted / self.planning_s if self.planning_s > 0.0 else 0.0

    @property
    def throughput(self):
        """Plannable messages per second of wall time, bag reading and writing included."""
        return self.plannable / self.wall_s if self.wall_s > 0.0 else 0.0

    def lines(self):
        """Return the closing summary as a list of human-readable lines."""
        reasons = ', '.join(f'{k}: {v}' for k, v in sorted(self.reasons.items()))
        return [
            f'read {self.read} messages ({self.plannable} meshes and polygons, '
            f'{self.input_storage})',
            f'planned {self.planned}, rejected {self.rejected}'
            + (f' ({reasons})' if reasons else ''),
            f'planning rate {self.planning_rate:.1f} msg/s, overall {self.throughput:.1f} msg/s'
            f' ({self.planning_s:.2f} s planning of {self.wall_s:.2f} s)',
            f'wrote {self.written} messages ({self.output_storage})',
        ]


# --------------------------------------------------------------------------------------
# Shared helpers
# --------------------------------------------------------------------------------------

def _one_line(exc):
    """Return an exception's message on one line."""
    text = ' '.join(str(exc).split())
    return text or type(exc).__name__


def _require(module):
    """Import *module*, or raise :class:`BagError` naming the missing dependency."""
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        raise BagError(f'{module} is not available ({_one_line(exc)}); '
                       f"install the package's [bag] and [ros] extras") from None


def _bag_storage(path):
    """Return the storage id ('mcap', 'sqlite3', ...) of a bag directory or storage file."""
    if path.is_file():
        storage = _STORAGE_SUFFIX.get(path.suffix)
        if storage is None:
            raise BagError(f'{path}: not a bag (expected a directory with metadata.yaml, '
                           f'or a .mcap or .db3 file)')
        return storage
    yaml_mod = _require('ruamel.yaml')
    meta = path / 'metadata.yaml'
    if not meta.is_file():
        raise BagError(f'{path}: not a bag, no metadata.yaml')
    try:
        info = yaml_mod.YAML(typ='safe').load(meta.read_text())
        storage = info['rosbag2_bagfile_information']['storage_identifier']
    except Exception as exc:  # noqa: B902 - any parse failure means corrupt metadata
        raise BagError(f'{meta}: corrupt bag metadata ({_one_line(exc)})') from None
    if storage not in STORAGES:
        raise BagError(f'{path}: unknown storage format {storage!r} '
                       f"(supported: {', '.join(STORAGES)})")
    return storage


def _open_reader(path):
    """Open a rosbags Reader on *path*, or raise :class:`BagError`."""
    rosbag2 = _require('rosbags.rosbag2')
    path = Path(path)
    if not path.exists():
        raise BagError(f'{path}: no such bag')
    storage = _bag_storage(path)
    try:
        reader = rosbag2.Reader(path)
        reader.open()
    except Exception as exc:  # noqa: B902 - rosbags, sqlite and OS errors all mean unreadable
        raise BagError(f'{path}: cannot read bag ({_one_line(exc)})') from None
    return reader, storage


def _messages(reader, path, connections=()):
    """Yield (connection, log time ns, bytes) from *reader*; corruption raises BagError."""
    iterator = reader.messages(connections=connections)
    while True:
        try:
            item = next(iterator)
        except StopIteration:
            return
        except Exception as exc:  # noqa: B902 - a truncated storage fails in many ways
            raise BagError(f'{path}: corrupt or truncated bag ({_one_line(exc)})') from None
        conn, stamp, data = item
        yield conn, stamp, data if isinstance(data, bytes) else bytes(data)


def _message_class(msgtype):
    """Return the rclpy message class of 'pkg/msg/Name', or raise :class:`BagError`."""
    parts = msgtype.split('/')
    if len(parts) == 2:
        parts = [parts[0], 'msg', parts[1]]
    if len(parts) != 3 or not all(parts):
        raise BagError(f'bad message type name {msgtype!r}')
    try:
        return getattr(importlib.import_module(f'{parts[0]}.{parts[1]}'), parts[2])
    except (ImportError, AttributeError):
        raise BagError(f'message type {msgtype} is not installed') from None


# --------------------------------------------------------------------------------------
# Offline planning
# --------------------------------------------------------------------------------------

class _Progress:
    """A one-line progress bar on a terminal stream; does nothing when disabled."""

    WIDTH = 30

    def __init__(self, total, stream, enabled):
        self.total = max(int(total), 0)
        self.stream = stream
        self.enabled = enabled
        self.start = time.monotonic()
        self.last = -math.inf
        self.shown = False

    def update(self, done, force=False):
        now = time.monotonic()
        if not self.enabled or (not force and now - self.last < PROGRESS_PERIOD_S):
            return
        self.last = now
        frac = min(done / self.total, 1.0) if self.total else 1.0
        bar = '#' * int(frac * self.WIDTH)
        rate = done / (now - self.start) if now > self.start else 0.0
        self.stream.write(f'\r[{bar:<{self.WIDTH}}] {done}/{self.total} {rate:.1f} msg/s')
        self.stream.flush()
        self.shown = True

    def clear(self):
        if self.shown:
            self.stream.write('\r' + ' ' * (self.WIDTH + 40) + '\r')
            self.stream.flush()
            self.shown = False


def _select_topics(reader, mesh_topics, polygon_topics):
    """Return {topic: msgtype} of the topics to plan; explicit names are checked."""
    types = {}
    for conn in reader.connections:
        types.setdefault(conn.topic, conn.msgtype)
    if not mesh_topics and not polygon_topics:
        return {t: m for t, m in types.items() if m in _PLANNABLE}
    chosen = {}
    for topics, want in ((mesh_topics or (), MESH_TYPE), (polygon_topics or (), POLYGON_TYPE)):
        for topic in topics:
            if topic not in types:
                raise BagError(f'topic {topic} is not in the bag')
            if types[topic] != want:
                raise BagError(f'topic {topic} has type {types[topic]}, not {want}')
            chosen[topic] = want
    return chosen


def _add_copy_connection(writer, conn, typestore):
    """Register an input connection on *writer* unchanged: type, definition, hash, QoS."""
    msgdef = conn.msgdef.data if conn.msgdef and conn.msgdef.data else None
    digest = conn.digest or None
    if (msgdef is None or digest is None) and conn.msgtype in typestore.fielddefs:
        msgdef = msgdef or typestore.generate_msgdef(conn.msgtype, ros_version=2)[0]
        digest = digest or typestore.hash_rihs01(conn.msgtype)
    # A type neither the bag nor the Jazzy store defines is copied with an empty definition
    # and a null hash (rosbags insists on one), as old rosbag2 versions did.
    return writer.add_connection(
        conn.topic, conn.msgtype,
        msgdef=msgdef or '', rihs01=digest or 'RIHS01_' + '0' * 64,
        serialization_format=conn.ext.serialization_format,
        offered_qos_profiles=list(conn.ext.offered_qos_profiles))


def _output_qos():
    """Return the rosbags QoS of the node's outputs: reliable, transient local, depth 1."""
    ifc = _require('rosbags.interfaces')
    zero = ifc.QosTime(sec=0, nsec=0)
    return [ifc.Qos(
        history=ifc.QosHistory.KEEP_LAST, depth=1,
        reliability=ifc.QosReliability.RELIABLE,
        durability=ifc.QosDurability.TRANSIENT_LOCAL,
        deadline=zero, lifespan=zero, liveliness=ifc.QosLiveliness.AUTOMATIC,
        liveliness_lease_duration=zero, avoid_ros_namespace_conventions=False)]


def default_config():
    """
    Return the config the node starts with when given no parameters.

    That is :class:`~grasp_planner_ros.conversions.PlannerConfig` defaults overridden by the
    package's ``config/grasp_planner.yaml`` when it is found, as the node does.
    """
    conversions = importlib.import_module('.conversions', __package__)
    path = conversions.find_default_config()
    if path is None:
        return conversions.PlannerConfig()
    return conversions.config_from_parameters(conversions.read_parameter_file(path))


def make_config(params_file=None, fingers=None, friction=None, norm=None, mesh_frame_id=None,
                **extra):
    """
    Return the node's default config, then *params_file*, then the given fields applied.

    Parameters
    ----------
    params_file : str, optional
        A ROS 2 parameter file of the node (its ``grasp_planner`` or ``/**`` entries).
    fingers, friction, norm, mesh_frame_id, **extra
        :class:`PlannerConfig` fields; None keeps the value.

    Raises
    ------
    InvalidParameterError
        Unreadable parameter file, or a value the config rejects.

    """
    conversions = importlib.import_module('.conversions', __package__)
    config = default_config()
    if params_file is not None:
        config = conversions.config_from_parameters(
            conversions.read_parameter_file(params_file), base=config)
    changes = dict(fingers=fingers, friction=friction, norm=norm,
                   mesh_frame_id=mesh_frame_id, **extra)
    changes = {k: v for k, v in changes.items() if v is not None}
    return replace(config, **changes)


class _PlanModules:
    """The ROS modules planning needs, imported once per run."""

    def __init__(self):
        self.serialization = _require('rclpy.serialization')
        self.builtin = _require('builtin_interfaces.msg')
        self.std = _require('std_msgs.msg')
        self.conversions = importlib.import_module('.conversions', __package__)


def _plan_one(conn, stamp, data, cls, config, modules):
    """
    Deserialise and plan one recorded message as the node would.

    Returns ``(output or None, reason, detail, seconds in plan_from_message or None)``;
    seconds is None when the bytes did not deserialise.
    """
    try:
        msg = modules.serialization.deserialize_message(data, cls)
    except Exception:  # noqa: B902 - rclpy raises RMWError and others
        return (None, 'DeserializationError',
                f'not a valid {conn.msgtype} (CDR deserialisation failed)', None)
    header = None
    if conn.msgtype == MESH_TYPE:
        # A Mesh has no header: the configured frame, stamped with the log time.
        header = modules.std.Header(
            frame_id=config.mesh_frame_id,
            stamp=modules.builtin.Time(sec=stamp // 10**9, nanosec=stamp % 10**9))
    tick = time.perf_counter()
    try:
        out = modules.conversions.plan_from_message(msg, config, header=header)
    except GraspPlanningError as exc:
        return None, type(exc).__name__, _one_line(exc), time.perf_counter() - tick
    except Exception as exc:  # noqa: B902 - one bad message must not abort a batch run
        return (None, type(exc).__name__, f'internal error: {_one_line(exc)}',
                time.perf_counter() - tick)
    return out, None, '', time.perf_counter() - tick


def plan_bag(input_bag, output_bag, config=None, mesh_topics=None, polygon_topics=None,
             storage=None, progress=False, warn=None):
    """
    Plan every Mesh and PolygonStamped message of a bag and write the augmented bag.

    Parameters
    ----------
    input_bag, output_bag : str or path-like
        Input bag (a rosbag2 directory, or a bare .mcap or .db3 file) and the output bag
        directory, which must not exist; its parent must.
    config : PlannerConfig, optional
        Planner settings; the node's defaults when omitted.
    mesh_topics, polygon_topics : sequence of str, optional
        Topics to plan.  When both are empty every topic of the two types is planned;
        otherwise only the named ones (each checked to exist with the right type).
    storage : {'mcap', 'sqlite3'}, optional
        Output storage; the input's when omitted.
    progress : bool
        Draw a progress bar on stderr.
    warn : callable(str), optional
        Receives one line per rejected message; stderr when omitted.

    Returns
    -------
    BagSummary

    Raises
    ------
    BagError
        Unreadable, corrupt or truncated input, unknown storage, existing output or missing
        output parent, unknown topic or storage name.  No output is left at *output_bag*:
        the bag is built in a temporary directory beside it and moved into place only when
        complete.

    """
    started = time.monotonic()
    rosbag2 = _require('rosbags.rosbag2')
    typesys = _require('rosbags.typesys')
    modules = _PlanModules()
    serialization = modules.serialization
    if config is None:
        config = default_config()
    input_bag, output_bag = Path(input_bag), Path(output_bag)
    if warn is None:
        def warn(text):
            sys.stderr.write(text + '\n')
    if output_bag.exists() or output_bag.is_symlink():
        raise BagError(f'{output_bag}: output exists, not overwriting')
    parent = output_bag.absolute().parent
    if not parent.is_dir():
        raise BagError(f'{output_bag}: output directory {parent} does not exist')
    if storage is not None and storage not in STORAGES:
        raise BagError(f"unknown storage {storage!r} (supported: {', '.join(STORAGES)})")

    reader, in_storage = _open_reader(input_bag)
    try:
        out_storage = storage or in_storage
        plan_topics = _select_topics(reader, mesh_topics, polygon_topics)
        existing = {c.topic for c in reader.connections}
        for topic in plan_topics:
            for out in (topic + CONTACTS_SUFFIX, topic + MARKERS_SUFFIX):
                if out in existing:
                    raise BagError(f'input already has {out}; plan the original recording')
        classes = {t: _message_class(m) for t, m in plan_topics.items()}
        total = sum(c.msgcount for c in reader.connections if c.topic in plan_topics)
        bar = _Progress(total, sys.stderr, progress)
        try:
            tmp = Path(tempfile.mkdtemp(prefix=f'.{output_bag.name}.partial-', dir=parent))
        except OSError as exc:
            raise BagError(f'{output_bag}: cannot write ({_one_line(exc)})') from None
        try:
            work = tmp / output_bag.name
            plugin = rosbag2.StoragePlugin[out_storage.upper()]
            writer = rosbag2.Writer(work, version=BAG_VERSION, storage_plugin=plugin)
            typestore = typesys.get_typestore(typesys.Stores.ROS2_JAZZY)
            counts = Counter()
            read = plannable = planned = written = attempted = 0
            planning_s = 0.0
            try:
                writer.open()
                copies = {c.id: _add_copy_connection(writer, c, typestore)
                          for c in reader.connections}
                # Like the node, no markers when publish_markers is false.
                kinds = [(CONTACTS_SUFFIX, POSES_TYPE), (MARKERS_SUFFIX, MARKERS_TYPE)]
                outputs = {}
                for topic in plan_topics:
                    outputs[topic] = tuple(
                        writer.add_connection(topic + suffix, msgtype, typestore=typestore,
                                              serialization_format='cdr',
                                              offered_qos_profiles=_output_qos())
                        for suffix, msgtype in kinds[:2 if config.publish_markers else 1])
                    outputs[topic] += (None,) * (2 - len(outputs[topic]))
                for conn, stamp, data in _messages(reader, input_bag):
                    read += 1
                    writer.write(copies[conn.id], stamp, data)
                    written += 1
                    if conn.topic not in plan_topics or conn.msgtype != plan_topics[conn.topic]:
                        continue
                    plannable += 1
                    bar.update(plannable)
                    out, reason, detail, seconds = _plan_one(
                        conn, stamp, data, classes[conn.topic], config, modules)
                    attempted += seconds is not None
                    planning_s += seconds or 0.0
                    if out is None:
                        counts[reason] += 1
                        bar.clear()
                        warn(f'warning: skipped {conn.topic} message at {stamp} ns: {detail}')
                        continue
                    poses_conn, markers_conn = outputs[conn.topic]
                    writer.write(poses_conn, stamp, serialization.serialize_message(out.poses))
                    written += 1
                    if markers_conn is not None:
                        writer.write(markers_conn, stamp,
                                     serialization.serialize_message(out.markers))
                        written += 1
                    planned += 1
                bar.update(plannable, force=True)
                writer.close()
            except BaseException as exc:  # noqa: B902 - abort the writer, then re-raise
                writer.abort()
                if isinstance(exc, rosbag2.WriterError):
                    raise BagError(f'{output_bag}: cannot write bag ({_one_line(exc)})') from None
                raise
            finally:
                bar.clear()
            if output_bag.exists() or output_bag.is_symlink():
                raise BagError(f'{output_bag}: output appeared while writing, not overwriting')
            try:
                os.rename(work, output_bag)
            except OSError as exc:
                raise BagError(f'{output_bag}: cannot move output into place '
                               f'({_one_line(exc)})') from None
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
    finally:
        reader.close()
    return BagSummary(
        read=read, plannable=plannable, planned=planned, rejected=sum(counts.values()),
        reasons=dict(counts), attempted=attempted, written=written,
        wall_s=time.monotonic() - started, planning_s=planning_s, input_storage=in_storage,
        output_storage=out_storage)


# --------------------------------------------------------------------------------------
# Replay
# --------------------------------------------------------------------------------------

def _replay_qos(conn, qos_mod):
    """
    Return the rclpy QoS of a replay publisher for a recorded connection.

    Publishers offer RELIABLE and TRANSIENT_LOCAL whatever was recorded: that offer matches
    every subscription (best effort or reliable, volatile or transient local), whereas a
    recorded volatile offer would not match the planner node's transient-local
    subscriptions.  The recorded history depth is kept.
    """
    depth = REPLAY_DEPTH
    for qos in conn.ext.offered_qos_profiles:
        if qos.depth > 0:
            depth = qos.depth
            break
    return qos_mod.QoSProfile(
        depth=depth, history=qos_mod.HistoryPolicy.KEEP_LAST,
        reliability=qos_mod.ReliabilityPolicy.RELIABLE,
        durability=qos_mod.DurabilityPolicy.TRANSIENT_LOCAL)


def replay_bag(bag, rate=1.0, clock=False, topics=None, loop=False,
               wait_for_subscribers=False, warn=None):
    """
    Publish a bag's messages on their topics with rclpy, keeping the recorded timing.

    Parameters
    ----------
    bag : str or path-like
        A rosbag2 directory, or a bare .mcap or .db3 file.
    rate : float
        Playback speed factor (> 0): the gap between two messages is the recorded gap / rate.
    clock : bool
        Publish ``/clock`` (rosgraph_msgs/Clock) with the bag time, at :data:`CLOCK_HZ` and
        just before every message, for nodes with ``use_sim_time``.
    topics : sequence of str, optional
        Only these topics (each must be in the bag); all when omitted.  Topics of types not
        installed are skipped with a warning unless named here, which is an error.
    loop : bool
        Start again at the end, until interrupted.
    wait_for_subscribers : bool
        Before the first message, wait until every publisher has a matched subscription.
    warn : callable(str), optional
        Receives warning lines; stderr when omitted.

    Returns
    -------
    int
        Number of messages published.  KeyboardInterrupt (SIGINT; the CLI maps SIGTERM to
        it too) stops the replay cleanly and returns the count so far.

    Raises
    ------
    BagError
        Unreadable, corrupt or truncated bag, unknown topic or uninstalled named type.
    InvalidParameterError
        Rate not a positive finite number.

    """
    from ..core.errors import InvalidParameterError
    if isinstance(rate, bool) or not isinstance(rate, (int, float)) or not (
            math.isfinite(rate) and rate > 0):
        raise InvalidParameterError(f'rate must be a positive number, got {rate!r}')
    if warn is None:
        def warn(text):
            sys.stderr.write(text + '\n')
    bag = Path(bag)
    rclpy = _require('rclpy')
    qos_mod = _require('rclpy.qos')
    signals = _require('rclpy.signals')
    executors = _require('rclpy.executors')
    clock_msgs = _require('rosgraph_msgs.msg')
    builtin = _require('builtin_interfaces.msg')

    reader, _ = _open_reader(bag)
    try:
        conns = list(reader.connections)
        names = {c.topic for c in conns}
        for topic in topics or ():
            if topic not in names:
                raise BagError(f'topic {topic} is not in the bag')
        if topics:
            conns = [c for c in conns if c.topic in set(topics)]
        classes = {}
        for conn in conns:
            if conn.topic in classes:
                continue
            try:
                classes[conn.topic] = _message_class(conn.msgtype)
            except BagError as exc:
                if topics:
                    raise BagError(f'cannot replay {conn.topic}: {exc}') from None
                warn(f'warning: skipping {conn.topic}: {exc}')
        conns = [c for c in conns if c.topic in classes]
    except BaseException:  # noqa: B902 - close the reader, then re-raise
        reader.close()
        raise

    context = rclpy.context.Context()
    node = None
    published = 0
    try:
        # rclpy's own signal handlers would swallow SIGINT; Python's default handler raises
        # KeyboardInterrupt in the sleep below, which ends the replay cleanly.
        rclpy.init(context=context, signal_handler_options=signals.SignalHandlerOptions.NO)
        node = rclpy.create_node('grasp_planner_replay', context=context,
                                 start_parameter_services=False)
        pubs = {}
        for conn in conns:
            if conn.topic not in pubs:
                pubs[conn.topic] = node.create_publisher(
                    classes[conn.topic], conn.topic, _replay_qos(conn, qos_mod))
        clock_pub = None
        if clock:
            clock_pub = node.create_publisher(
                clock_msgs.Clock, '/clock',
                qos_mod.QoSProfile(depth=1, reliability=qos_mod.ReliabilityPolicy.RELIABLE))
        if wait_for_subscribers:
            _wait_for_subscribers(list(pubs.values()))

        def publish_clock(ns):
            clock_pub.publish(clock_msgs.Clock(
                clock=builtin.Time(sec=ns // 10**9, nanosec=ns % 10**9)))

        period = 1.0 / CLOCK_HZ
        while True:
            first_log = None
            last_clock = None
            for conn, stamp, data in _messages(reader, bag, conns):
                now = time.monotonic()
                if first_log is None:
                    first_log, start_wall = stamp, now
                due = start_wall + (stamp - first_log) * 1e-9 / rate
                while now < due:
                    if clock_pub is not None:
                        bag_ns = first_log + int((now - start_wall) * rate * 1e9)
                        bag_ns = min(bag_ns, stamp)
                        if last_clock is None or bag_ns > last_clock:
                            publish_clock(bag_ns)
                            last_clock = bag_ns
                        time.sleep(min(due - now, period))
                    else:
                        time.sleep(due - now)
                    now = time.monotonic()
                if clock_pub is not None and (last_clock is None or stamp >= last_clock):
                    publish_clock(stamp)
                    last_clock = stamp
                pubs[conn.topic].publish(data)
                published += 1
            if not loop or first_log is None:
                break
        for pub in list(pubs.values()) + ([clock_pub] if clock_pub is not None else []):
            pub.wait_for_all_acked(rclpy.duration.Duration(seconds=ACK_TIMEOUT_S))
    except (KeyboardInterrupt, executors.ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown(context=context)
        reader.close()
    return published


def _raise_interrupt(signum, frame):
    raise KeyboardInterrupt()


@contextlib.contextmanager
def _terminate_as_interrupt():
    """Turn SIGTERM into KeyboardInterrupt inside the block (main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGTERM, _raise_interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def _wait_for_subscribers(pubs):
    """Block until every publisher in *pubs* has a matched subscription (SIGINT aborts)."""
    while not all(p.get_subscription_count() > 0 for p in pubs):
        time.sleep(0.01)


# --------------------------------------------------------------------------------------
# Command line
# --------------------------------------------------------------------------------------

def _positive_float(text):
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'not a number: {text!r}') from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f'must be a positive number, got {text}')
    return value


def _fail(exc):
    sys.stderr.write(f'grasp-planner: error: {_one_line(exc)}\n')
    return EXIT_BAD_INPUT


def _run_bag(args):
    """Run ``grasp-planner bag``; return the exit status."""
    try:
        config = make_config(params_file=args.params_file, fingers=args.fingers,
                             friction=args.friction, norm=args.norm,
                             mesh_frame_id=args.mesh_frame_id)
        progress = not args.quiet and sys.stderr.isatty()
        with _terminate_as_interrupt():
            summary = plan_bag(args.input_bag, args.output_bag, config=config,
                               mesh_topics=args.mesh_topic, polygon_topics=args.polygon_topic,
                               storage=args.storage, progress=progress)
    except GraspPlanningError as exc:
        return _fail(exc)
    except KeyboardInterrupt:
        sys.stderr.write(f'grasp-planner: interrupted, {args.output_bag} not written\n')
        return EXIT_INTERRUPTED
    for line in summary.lines():
        print(line)
    return EXIT_OK


def _run_replay(args):
    """Run ``grasp-planner replay``; return the exit status."""
    try:
        with _terminate_as_interrupt():
            replay_bag(args.bag, rate=args.rate, clock=args.clock, topics=args.topics,
                       loop=args.loop, wait_for_subscribers=args.wait_for_subscribers)
    except GraspPlanningError as exc:
        return _fail(exc)
    except KeyboardInterrupt:
        pass
    return EXIT_OK


def register_subcommands(subparsers):
    """
    Add the ``bag`` and ``replay`` subcommands to an argparse *subparsers* object.

    Each sets ``func``: ``args.func(args)`` returns the exit status (0 ok, 2 bad input with
    a one-line message on stderr, 130 when ``bag`` is interrupted).
    """
    # Defaults are the node's (PlannerConfig and config/grasp_planner.yaml), resolved when
    # the command runs: building the parser must not import rclpy or message packages.
    def dflt(name):
        return f" (default: the node's {name})"

    bag = subparsers.add_parser(
        'bag', help='plan every mesh and polygon of a rosbag2 bag offline',
        description='Plan every shape_msgs/msg/Mesh and geometry_msgs/msg/PolygonStamped '
                    'message of a rosbag2 bag (MCAP or sqlite3) and write a bag holding the '
                    'input plus PoseArray <topic>/grasp_contacts and MarkerArray '
                    '<topic>/grasp_markers at the same log times.')
    bag.add_argument('input_bag', metavar='INPUT_BAG', help='input bag directory or file')
    bag.add_argument('output_bag', metavar='OUTPUT_BAG', help='output bag directory (new)')
    bag.add_argument('--mesh-topic', action='append', metavar='T',
                     help='plan this Mesh topic (repeatable); naming any topic plans only '
                          'the named ones (default: every Mesh and PolygonStamped topic)')
    bag.add_argument('--polygon-topic', action='append', metavar='T',
                     help='plan this PolygonStamped topic (repeatable)')
    bag.add_argument('--fingers', type=int, choices=(2, 3),
                     help='number of fingers' + dflt('fingers'))
    bag.add_argument('--friction', type=float, metavar='MU',
                     help='Coulomb friction coefficient' + dflt('friction_coefficient'))
    bag.add_argument('--norm', choices=('l1', 'linf'),
                     help='finger-force norm' + dflt('force_norm'))
    bag.add_argument('--mesh-frame-id', metavar='FRAME',
                     help='frame_id of the outputs for meshes' + dflt('mesh_frame_id'))
    bag.add_argument('--params-file', metavar='FILE',
                     help='a parameter file of the grasp_planner node; its values apply '
                          'before the options above')
    bag.add_argument('--storage', choices=STORAGES,
                     help="output storage (default: the input's)")
    bag.add_argument('--quiet', action='store_true', help='no progress bar')
    bag.set_defaults(func=_run_bag)

    replay = subparsers.add_parser(
        'replay', help="publish a bag's messages on their topics (like ros2 bag play)",
        description='Publish the messages of a rosbag2 bag with rclpy on their original '
                    'topics and types, keeping the recorded timing scaled by --rate.')
    replay.add_argument('bag', metavar='BAG', help='bag directory or file')
    replay.add_argument('--rate', type=_positive_float, default=1.0,
                        help='playback speed factor (default: 1.0)')
    replay.add_argument('--clock', action='store_true',
                        help=f'publish /clock at {CLOCK_HZ:g} Hz for use_sim_time nodes')
    replay.add_argument('--topics', nargs='+', metavar='T',
                        help='replay only these topics (default: all)')
    replay.add_argument('--loop', action='store_true', help='play again at the end')
    replay.add_argument('--wait-for-subscribers', action='store_true',
                        help='start only when every topic has a subscriber')
    replay.set_defaults(func=_run_replay)
    return bag, replay


def _main(argv: Optional[Sequence[str]] = None):
    """Run the two subcommands standalone (the package CLI normally wires them)."""
    parser = argparse.ArgumentParser(prog='grasp-planner')
    register_subcommands(parser.add_subparsers(dest='command', required=True))
    args = parser.parse_args(argv)
    return args.func(args)


if __name__ == '__main__':
    sys.exit(_main())
