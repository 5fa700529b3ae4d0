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
Offline grasp planning over rosbag2 files: ``grasp-planner bag IN OUT``.

Reads every ``shape_msgs/msg/Mesh``, ``geometry_msgs/msg/PolygonStamped``,
``sensor_msgs/msg/PointCloud2``, ``shape_msgs/msg/SolidPrimitive`` and
``visualization_msgs/msg/Marker`` message of a bag (MCAP or sqlite3), plans its bytes with
:func:`~grasp_planner_ros.ros.conversions.plan_from_bytes` (the parser and planner the live
node runs) and writes a bag holding the input unchanged plus a ``PoseArray`` on
``<topic>/grasp_contacts``, a ``PoseStamped`` on ``<topic>/grasp_pose`` and a
``MarkerArray`` on ``<topic>/grasp_markers`` per planned message, at the input's log time
(with ``--candidates K`` > 1 also the ``PoseArray`` of the ranked hand poses on
``<topic>/grasp_candidates``).  A shape no grasp of the hand fits (``--max-opening`` ...)
gets what the node publishes: an empty PoseArray on ``grasp_contacts`` (and
``grasp_candidates``), no ``grasp_pose``, a DELETEALL marker; it is counted in the summary
and warned about once per shape.
Messages travel as raw CDR: rosbags reads and writes the bytes, the node's parser reads
them, and rclpy serialises the outputs, so the numbers are bit for bit those the node
publishes.

The output is built in a hidden directory beside it and moved into place only when
complete, so an interrupted run never leaves a partial ``OUT``.
"""

import argparse
from collections import Counter
import contextlib
from dataclasses import dataclass, field
import math
import os
from pathlib import Path
import shutil
import sys
import tempfile
import time
from typing import Dict

from builtin_interfaces.msg import Time
from rclpy.serialization import serialize_message
from rosbags import interfaces, rosbag2
from rosbags.typesys import get_typestore, Stores
from std_msgs.msg import Header

from .bagio import (BagError, CLOUD_TYPE, EXIT_INTERRUPTED, EXIT_OK, fail, MARKER_TYPE,
                    MARKERS_TYPE, MESH_TYPE, messages, one_line, open_reader, POLYGON_TYPE,
                    POSE_TYPE, POSES_TYPE, PRIMITIVE_TYPE, STORAGES, terminate_as_interrupt,
                    warn_to_stderr)
from .cdr import HEADERLESS_TYPES
from .conversions import plan_from_bytes
from .params import (add_parameter_options, config_from_options, config_from_parameters,
                     default_config, read_parameter_file)
from ..core.errors import GraspPlanningError

__all__ = [
    'BagSummary',
    'BAG_VERSION',
    'CONTACTS_SUFFIX',
    'POSE_SUFFIX',
    'MARKERS_SUFFIX',
    'CANDIDATES_SUFFIX',
    'plan_bag',
    'make_config',
    'build_parser',
    'main',
]

#: Output topics are the input topic plus these suffixes.
CONTACTS_SUFFIX = '/grasp_contacts'
POSE_SUFFIX = '/grasp_pose'
MARKERS_SUFFIX = '/grasp_markers'
CANDIDATES_SUFFIX = '/grasp_candidates'

#: rosbag2 metadata version written: 8 is what ROS 2 Jazzy's rosbag2 writes and reads.
BAG_VERSION = 8

#: Seconds between progress bar redraws.
PROGRESS_PERIOD_S = 0.1

_PLANNABLE = (MESH_TYPE, POLYGON_TYPE, CLOUD_TYPE, PRIMITIVE_TYPE, MARKER_TYPE)


@dataclass(frozen=True)
class BagSummary:
    """
    What :func:`plan_bag` did.

    Attributes
    ----------
    read : int
        Messages read from the input bag, all topics.
    plannable : int
        Of these, Mesh, PolygonStamped, PointCloud2, SolidPrimitive and Marker messages on
        the selected topics.
    planned : int
        Plannable messages that gave an answer (a PoseArray, a PoseStamped and, with
        ``publish_markers``, a MarkerArray each; with ``candidates`` > 1 a second
        PoseArray), infeasible ones included.
    infeasible : int
        Of these, shapes no grasp of the hand fits (an empty PoseArray, no PoseStamped).
    infeasible_reasons : dict of str to int
        Infeasible plans counted by their reason.
    rejected : int
        Plannable messages skipped with a warning; ``plannable == planned + rejected``.
    reasons : dict of str to int
        Rejections counted by reason: the exception class name
        (``'MalformedMessageError'`` for bytes that are not a valid message of the type).
    written : int
        Messages written to the output bag.
    attempted : int
        Messages handed to ``plan_from_bytes`` (every plannable one).
    wall_s : float
        Seconds for the whole run, reading and writing included.
    planning_s : float
        Seconds spent in ``plan_from_bytes`` alone (parsing and planning).
    input_storage, output_storage : str
        'mcap' or 'sqlite3'.

    """

    read: int
    plannable: int
    planned: int
    rejected: int
    reasons: Dict[str, int] = field(default_factory=dict)
    infeasible: int = 0
    infeasible_reasons: Dict[str, int] = field(default_factory=dict)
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
        lines = [
            f'read {self.read} messages ({self.plannable} meshes and polygons, '
            f'{self.input_storage})',
            f'planned {self.planned}, rejected {self.rejected}'
            + (f' ({reasons})' if reasons else '')
            + (f', no feasible grasp {self.infeasible}' if self.infeasible else ''),
            f'planning rate {self.planning_rate:.1f} msg/s, overall {self.throughput:.1f} msg/s'
            f' ({self.planning_s:.2f} s planning of {self.wall_s:.2f} s)',
            f'wrote {self.written} messages ({self.output_storage})',
        ]
        lines[2:2] = [f'no feasible grasp ({count}): {reason}'
                      for reason, count in sorted(self.infeasible_reasons.items())]
        return lines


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


# -- planning one message --------------------------------------------------------------------

def _plan_one(conn, stamp, data, config):
    """
    Plan one recorded message's bytes as the node would.

    Returns ``(output or None, reason, detail, seconds in plan_from_bytes)``.
    """
    header = None
    if conn.msgtype in HEADERLESS_TYPES:
        # A Mesh or SolidPrimitive has no header: the configured frame, the log time.
        header = Header(frame_id=config.mesh_frame_id,
                        stamp=Time(sec=stamp // 10**9, nanosec=stamp % 10**9))
    tick = time.perf_counter()
    try:
        out = plan_from_bytes(conn.msgtype, bytes(data), config, header=header)
    except GraspPlanningError as exc:
        return None, type(exc).__name__, one_line(exc), time.perf_counter() - tick
    except Exception as exc:  # noqa: B902 - one bad message must not abort a batch run
        return (None, type(exc).__name__, f'internal error: {one_line(exc)}',
                time.perf_counter() - tick)
    return out, None, '', time.perf_counter() - tick


# -- the output bag --------------------------------------------------------------------------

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
    zero = interfaces.QosTime(sec=0, nsec=0)
    return [interfaces.Qos(
        history=interfaces.QosHistory.KEEP_LAST, depth=1,
        reliability=interfaces.QosReliability.RELIABLE,
        durability=interfaces.QosDurability.TRANSIENT_LOCAL,
        deadline=zero, lifespan=zero, liveliness=interfaces.QosLiveliness.AUTOMATIC,
        liveliness_lease_duration=zero, avoid_ros_namespace_conventions=False)]


def _output_connections(writer, topic, typestore, markers, candidates):
    """Return the (poses, pose, markers or None, candidates or None) connections of a topic."""
    def add(suffix, msgtype):
        return writer.add_connection(topic + suffix, msgtype, typestore=typestore,
                                     serialization_format='cdr',
                                     offered_qos_profiles=_output_qos())
    # Like the node, no markers when publish_markers is false.
    return (add(CONTACTS_SUFFIX, POSES_TYPE), add(POSE_SUFFIX, POSE_TYPE),
            add(MARKERS_SUFFIX, MARKERS_TYPE) if markers else None,
            add(CANDIDATES_SUFFIX, POSES_TYPE) if candidates else None)


def _check_output(output_bag, storage):
    """Return the output's parent directory, or raise BagError if it cannot be created."""
    if output_bag.exists() or output_bag.is_symlink():
        raise BagError(f'{output_bag}: output exists, not overwriting')
    parent = output_bag.absolute().parent
    if not parent.is_dir():
        raise BagError(f'{output_bag}: output directory {parent} does not exist')
    if storage is not None and storage not in STORAGES:
        raise BagError(f"unknown storage {storage!r} (supported: {', '.join(STORAGES)})")
    return parent


@contextlib.contextmanager
def _built_beside(output_bag, parent):
    """Yield a path in a hidden directory beside *output_bag*; move it into place after."""
    try:
        tmp = Path(tempfile.mkdtemp(prefix=f'.{output_bag.name}.partial-', dir=parent))
    except OSError as exc:
        raise BagError(f'{output_bag}: cannot write ({one_line(exc)})') from None
    try:
        work = tmp / output_bag.name
        yield work
        if output_bag.exists() or output_bag.is_symlink():
            raise BagError(f'{output_bag}: output appeared while writing, not overwriting')
        try:
            os.rename(work, output_bag)
        except OSError as exc:
            raise BagError(f'{output_bag}: cannot move output into place '
                           f'({one_line(exc)})') from None
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _plan_topics(reader, requested):
    """
    Return {topic: msgtype} of the topics to plan; explicit names are checked.

    *requested* maps each plannable type to the topics named for it (None or empty: none).
    """
    types = {}
    for conn in reader.connections:
        types.setdefault(conn.topic, conn.msgtype)
    if not any(requested.values()):
        chosen = {t: m for t, m in types.items() if m in _PLANNABLE}
    else:
        chosen = {}
        for want, topics in requested.items():
            for topic in topics or ():
                if topic not in types:
                    raise BagError(f'topic {topic} is not in the bag')
                if types[topic] != want:
                    raise BagError(f'topic {topic} has type {types[topic]}, not {want}')
                chosen[topic] = want
    for topic in chosen:
        for out in (topic + CONTACTS_SUFFIX, topic + POSE_SUFFIX, topic + MARKERS_SUFFIX,
                    topic + CANDIDATES_SUFFIX):
            if out in types:
                raise BagError(f'input already has {out}; plan the original recording')
    return chosen


# -- one run ---------------------------------------------------------------------------------

class _BagRun:
    """One pass over an open input bag: copy every message, plan the selected ones."""

    def __init__(self, reader, path, topics, config, warn):
        self.reader, self.path, self.topics = reader, path, topics
        self.config, self.warn = config, warn
        self.total = sum(c.msgcount for c in reader.connections if c.topic in topics)
        self.reasons = Counter()
        self.infeasible = Counter()
        self.warned = set()          # shape keys of infeasible shapes warned about
        self.read = self.plannable = self.planned = self.written = self.attempted = 0
        self.planning_s = 0.0

    def write(self, work, storage, bar, label):
        """Write the output bag at *work*; abort it (and re-raise) on any failure."""
        writer = rosbag2.Writer(work, version=BAG_VERSION,
                                storage_plugin=rosbag2.StoragePlugin[storage.upper()])
        try:
            writer.open()
            self._copy_and_plan(writer, bar)
            bar.update(self.plannable, force=True)
            writer.close()
        except BaseException as exc:  # noqa: B902 - abort the writer, then re-raise
            writer.abort()
            if isinstance(exc, rosbag2.WriterError):
                raise BagError(f'{label}: cannot write bag ({one_line(exc)})') from None
            raise
        finally:
            bar.clear()

    def _copy_and_plan(self, writer, bar):
        typestore = get_typestore(Stores.ROS2_JAZZY)
        copies = {c.id: _add_copy_connection(writer, c, typestore)
                  for c in self.reader.connections}
        outputs = {t: _output_connections(writer, t, typestore, self.config.publish_markers,
                                          self.config.candidates > 1)
                   for t in self.topics}
        for conn, stamp, data in messages(self.reader, self.path):
            self.read += 1
            writer.write(copies[conn.id], stamp, data)
            self.written += 1
            if self.topics.get(conn.topic) == conn.msgtype:
                self.plannable += 1
                bar.update(self.plannable)
                self._plan_into(writer, outputs[conn.topic], conn, stamp, data, bar)

    def _plan_into(self, writer, connections, conn, stamp, data, bar):
        out, reason, detail, seconds = _plan_one(conn, stamp, data, self.config)
        self.attempted += 1
        self.planning_s += seconds
        if out is None:
            self.reasons[reason] += 1
            bar.clear()
            self.warn(f'warning: skipped {conn.topic} message at {stamp} ns: {detail}')
            return
        poses_conn, pose_conn, markers_conn, candidates_conn = connections
        writer.write(poses_conn, stamp, serialize_message(out.poses))
        self.written += 1
        if out.pose is not None:
            writer.write(pose_conn, stamp, serialize_message(out.pose))
            self.written += 1
        if candidates_conn is not None:
            writer.write(candidates_conn, stamp, serialize_message(out.candidates))
            self.written += 1
        if markers_conn is not None:
            writer.write(markers_conn, stamp, serialize_message(out.markers))
            self.written += 1
        self.planned += 1
        if not out.result.feasible:
            self.infeasible[out.result.reason] += 1
            if out.shape_key not in self.warned:
                self.warned.add(out.shape_key)
                bar.clear()
                self.warn(f'warning: no feasible grasp for the {conn.topic} message at '
                          f'{stamp} ns (an empty PoseArray written): {out.result.reason}')

    def summary(self, wall_s, input_storage, output_storage):
        return BagSummary(
            read=self.read, plannable=self.plannable, planned=self.planned,
            rejected=sum(self.reasons.values()), reasons=dict(self.reasons),
            infeasible=sum(self.infeasible.values()),
            infeasible_reasons=dict(self.infeasible),
            attempted=self.attempted, written=self.written, wall_s=wall_s,
            planning_s=self.planning_s, input_storage=input_storage,
            output_storage=output_storage)


def plan_bag(input_bag, output_bag, config=None, mesh_topics=None, polygon_topics=None,
             storage=None, progress=False, warn=None, cloud_topics=None,
             primitive_topics=None, marker_topics=None):
    """
    Plan every shape message of a bag (the node's five input types); write the augmented bag.

    Parameters
    ----------
    input_bag, output_bag : str or path-like
        Input bag (a rosbag2 directory, or a bare .mcap or .db3 file) and the output bag
        directory, which must not exist; its parent must.
    config : PlannerConfig, optional
        Planner settings; the node's defaults when omitted.
    mesh_topics, polygon_topics, cloud_topics, primitive_topics, marker_topics : \
            sequence of str, optional
        Topics to plan (Mesh, PolygonStamped, PointCloud2, SolidPrimitive, Marker).  When
        all are empty every topic of the five types is planned; otherwise only the named
        ones (each checked to exist with the right type).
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
    config = default_config() if config is None else config
    input_bag, output_bag = Path(input_bag), Path(output_bag)
    parent = _check_output(output_bag, storage)
    reader, in_storage = open_reader(input_bag)
    try:
        topics = _plan_topics(reader, {MESH_TYPE: mesh_topics, POLYGON_TYPE: polygon_topics,
                                       CLOUD_TYPE: cloud_topics,
                                       PRIMITIVE_TYPE: primitive_topics,
                                       MARKER_TYPE: marker_topics})
        run = _BagRun(reader, input_bag, topics, config, warn or warn_to_stderr)
        bar = _Progress(run.total, sys.stderr, progress)
        out_storage = storage or in_storage
        with _built_beside(output_bag, parent) as work:
            run.write(work, out_storage, bar, label=output_bag)
    finally:
        reader.close()
    return run.summary(time.monotonic() - started, in_storage, out_storage)


# -- command line ----------------------------------------------------------------------------

def make_config(params_file=None, parameters=None):
    """
    Return the node's default config, then *params_file*'s values, then *parameters*.

    Parameters
    ----------
    params_file : str, optional
        A ROS 2 parameter file of the node (its ``grasp_planner`` or ``/**`` entries).
    parameters : mapping of str to value, optional
        ROS parameter values (names of :data:`~grasp_planner_ros.ros.params.SCHEMA`).

    Raises
    ------
    InvalidParameterError
        Unreadable parameter file, or a value the schema rejects.

    """
    config = default_config()
    if params_file is not None:
        config = config_from_parameters(read_parameter_file(params_file), base=config)
    return config_from_parameters(parameters or {}, base=config)


def build_parser(prog='grasp-planner bag'):
    """Return the parser of ``grasp-planner bag``; planner options come from the schema."""
    parser = argparse.ArgumentParser(
        prog=prog,
        description='Plan every shape_msgs/msg/Mesh, geometry_msgs/msg/PolygonStamped, '
                    'sensor_msgs/msg/PointCloud2, shape_msgs/msg/SolidPrimitive and '
                    'visualization_msgs/msg/Marker (TRIANGLE_LIST) message of a rosbag2 bag '
                    '(MCAP or sqlite3) and write a bag holding the input plus PoseArray '
                    '<topic>/grasp_contacts, PoseStamped <topic>/grasp_pose and MarkerArray '
                    '<topic>/grasp_markers at the same log times (with --candidates K > 1 '
                    'also PoseArray <topic>/grasp_candidates; a shape no grasp of the hand '
                    'fits gets an empty PoseArray and no PoseStamped).')
    parser.add_argument('input_bag', metavar='INPUT_BAG', help='input bag directory or file')
    parser.add_argument('output_bag', metavar='OUTPUT_BAG', help='output bag directory (new)')
    parser.add_argument('--mesh-topic', action='append', metavar='T',
                        help='plan this Mesh topic (repeatable); naming any topic plans only '
                             'the named ones (default: every topic of the five input '
                             'types)')
    parser.add_argument('--polygon-topic', action='append', metavar='T',
                        help='plan this PolygonStamped topic (repeatable)')
    parser.add_argument('--cloud-topic', action='append', metavar='T',
                        help='plan this PointCloud2 topic (repeatable)')
    parser.add_argument('--primitive-topic', action='append', metavar='T',
                        help='plan this SolidPrimitive topic (repeatable)')
    parser.add_argument('--marker-topic', action='append', metavar='T',
                        help='plan this Marker (TRIANGLE_LIST) topic (repeatable)')
    parser.add_argument('--params-file', metavar='FILE',
                        help='a parameter file of the grasp_planner node; its values apply '
                             'before the planner options')
    parser.add_argument('--storage', choices=STORAGES,
                        help="output storage (default: the input's)")
    parser.add_argument('--quiet', action='store_true', help='no progress bar')
    add_parameter_options(parser)
    return parser


def main(argv=None, prog='grasp-planner bag'):
    """Run ``grasp-planner bag``; return the exit status (0, 2 bad input, 130 interrupted)."""
    args = build_parser(prog).parse_args(argv)
    try:
        config = config_from_options(args, base=make_config(args.params_file))
        progress = not args.quiet and sys.stderr.isatty()
        with terminate_as_interrupt():
            summary = plan_bag(args.input_bag, args.output_bag, config=config,
                               mesh_topics=args.mesh_topic, polygon_topics=args.polygon_topic,
                               cloud_topics=args.cloud_topic,
                               primitive_topics=args.primitive_topic,
                               marker_topics=args.marker_topic, storage=args.storage,
                               progress=progress)
    except GraspPlanningError as exc:
        return fail(exc)
    except KeyboardInterrupt:
        sys.stderr.write(f'grasp-planner: interrupted, {args.output_bag} not written\n')
        return EXIT_INTERRUPTED
    for line in summary.lines():
        print(line)
    return EXIT_OK


if __name__ == '__main__':
    sys.exit(main())
