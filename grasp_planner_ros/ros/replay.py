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
Replay of bags into live topics: ``grasp-planner replay BAG``.

Publishes a bag's messages with rclpy publishers, as raw CDR, on their recorded topics and
types, with the recorded timing scaled by ``--rate`` and optionally ``/clock``: ``ros2 bag
play`` for machines without it.
"""

import argparse
import math
from pathlib import Path
import sys
import time

from builtin_interfaces.msg import Time
import rclpy
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock

from .bagio import (BagError, EXIT_OK, fail, message_class, messages, open_reader,
                    terminate_as_interrupt, warn_to_stderr)
from ..core.errors import GraspPlanningError, InvalidParameterError

__all__ = ['CLOCK_HZ', 'replay_bag', 'build_parser', 'main']

#: Rate (Hz) at which ``replay --clock`` publishes /clock between messages.
CLOCK_HZ = 100.0

#: History depth of replay publishers when the bag recorded no QoS for a topic.
REPLAY_DEPTH = 10

#: Seconds ``replay`` waits at the end for subscribers to acknowledge the last messages.
ACK_TIMEOUT_S = 5.0

#: Poll period (s) while waiting for subscribers to match.
_MATCH_POLL_S = 0.01


def _replay_qos(conn):
    """
    Return the rclpy QoS of a replay publisher for a recorded connection.

    Publishers offer RELIABLE and TRANSIENT_LOCAL whatever was recorded: that offer matches
    every subscription (best effort or reliable, volatile or transient local), whereas a
    recorded volatile offer would not match the planner node's transient-local
    subscriptions.  The recorded history depth is kept.
    """
    depth = next((q.depth for q in conn.ext.offered_qos_profiles if q.depth > 0),
                 REPLAY_DEPTH)
    return QoSProfile(depth=depth, history=HistoryPolicy.KEEP_LAST,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


def _check_rate(rate):
    if isinstance(rate, bool) or not isinstance(rate, (int, float)) or not (
            math.isfinite(rate) and rate > 0):
        raise InvalidParameterError(f'rate must be a positive number, got {rate!r}')
    return float(rate)


def _replay_connections(reader, topics, warn):
    """
    Return ``(connections, {topic: message class})`` to replay.

    Named *topics* must be in the bag and of installed types; otherwise topics of types not
    installed are skipped with a warning.
    """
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
            classes[conn.topic] = message_class(conn.msgtype)
        except BagError as exc:
            if topics:
                raise BagError(f'cannot replay {conn.topic}: {exc}') from None
            warn(f'warning: skipping {conn.topic}: {exc}')
    return [c for c in conns if c.topic in classes], classes


class _Player:
    """Publishers of one replay, and the pacing of the recorded timeline."""

    def __init__(self, node, conns, classes, rate, clock):
        self.rate = rate
        self.published = 0
        self.pubs = {}
        for conn in conns:
            if conn.topic not in self.pubs:
                self.pubs[conn.topic] = node.create_publisher(
                    classes[conn.topic], conn.topic, _replay_qos(conn))
        self.clock_pub = None
        if clock:
            self.clock_pub = node.create_publisher(
                Clock, '/clock', QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE))
        self.last_clock = None

    def wait_for_subscribers(self):
        """Block until every topic's publisher has a matched subscription (SIGINT aborts)."""
        while not all(p.get_subscription_count() > 0 for p in self.pubs.values()):
            time.sleep(_MATCH_POLL_S)

    def play(self, reader, bag, conns):
        """Publish one pass over the bag; return False if it held no message."""
        first_log = start_wall = None
        self.last_clock = None
        for conn, stamp, data in messages(reader, bag, conns):
            if first_log is None:
                first_log, start_wall = stamp, time.monotonic()
            self._wait_for(stamp, first_log, start_wall)
            if self.clock_pub is not None and (self.last_clock is None
                                               or stamp >= self.last_clock):
                self._publish_clock(stamp)
            self.pubs[conn.topic].publish(data)
            self.published += 1
        return first_log is not None

    def _wait_for(self, stamp, first_log, start_wall):
        """Sleep until the message at *stamp* is due, ticking /clock meanwhile if enabled."""
        due = start_wall + (stamp - first_log) * 1e-9 / self.rate
        now = time.monotonic()
        while now < due:
            if self.clock_pub is None:
                time.sleep(due - now)
            else:
                bag_ns = min(first_log + int((now - start_wall) * self.rate * 1e9), stamp)
                if self.last_clock is None or bag_ns > self.last_clock:
                    self._publish_clock(bag_ns)
                time.sleep(min(due - now, 1.0 / CLOCK_HZ))
            now = time.monotonic()

    def _publish_clock(self, ns):
        self.clock_pub.publish(Clock(clock=Time(sec=ns // 10**9, nanosec=ns % 10**9)))
        self.last_clock = ns

    def wait_for_acks(self):
        """Give subscribers up to :data:`ACK_TIMEOUT_S` to acknowledge the last messages."""
        pubs = list(self.pubs.values()) + ([self.clock_pub] if self.clock_pub else [])
        for pub in pubs:
            pub.wait_for_all_acked(Duration(seconds=ACK_TIMEOUT_S))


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
    rate = _check_rate(rate)
    bag = Path(bag)
    reader, _ = open_reader(bag)
    context = rclpy.context.Context()
    node = player = None
    try:
        conns, classes = _replay_connections(reader, topics, warn or warn_to_stderr)
        # rclpy's own signal handlers would swallow SIGINT; Python's default handler raises
        # KeyboardInterrupt in the player's sleeps, which ends the replay cleanly.
        rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
        node = rclpy.create_node('grasp_planner_replay', context=context,
                                 start_parameter_services=False)
        player = _Player(node, conns, classes, rate, clock)
        if wait_for_subscribers:
            player.wait_for_subscribers()
        while player.play(reader, bag, conns) and loop:
            pass
        player.wait_for_acks()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown(context=context)
        reader.close()
    return 0 if player is None else player.published


def _positive_float(text):
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'not a number: {text!r}') from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f'must be a positive number, got {text}')
    return value


def build_parser(prog='grasp-planner replay'):
    """Return the parser of ``grasp-planner replay``."""
    parser = argparse.ArgumentParser(
        prog=prog,
        description='Publish the messages of a rosbag2 bag with rclpy on their original '
                    'topics and types, keeping the recorded timing scaled by --rate.')
    parser.add_argument('bag', metavar='BAG', help='bag directory or file')
    parser.add_argument('--rate', type=_positive_float, default=1.0,
                        help='playback speed factor (default: 1.0)')
    parser.add_argument('--clock', action='store_true',
                        help=f'publish /clock at {CLOCK_HZ:g} Hz for use_sim_time nodes')
    parser.add_argument('--topics', nargs='+', metavar='T',
                        help='replay only these topics (default: all)')
    parser.add_argument('--loop', action='store_true', help='play again at the end')
    parser.add_argument('--wait-for-subscribers', action='store_true',
                        help='start only when every topic has a subscriber')
    return parser


def main(argv=None, prog='grasp-planner replay'):
    """Run ``grasp-planner replay``; return the exit status (0, or 2 for bad input)."""
    args = build_parser(prog).parse_args(argv)
    try:
        with terminate_as_interrupt():
            replay_bag(args.bag, rate=args.rate, clock=args.clock, topics=args.topics,
                       loop=args.loop, wait_for_subscribers=args.wait_for_subscribers)
    except GraspPlanningError as exc:
        return fail(exc)
    except KeyboardInterrupt:
        pass
    return EXIT_OK


if __name__ == '__main__':
    sys.exit(main())
