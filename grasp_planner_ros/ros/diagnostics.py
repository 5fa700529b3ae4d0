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
The node's counters and their ``diagnostic_msgs/DiagnosticArray`` on ``/diagnostics``.

One :class:`DiagnosticStatus` named ``<node name>: planning``, with these keys:

=========================  ===========================================================
``planned``                inputs and re-plans planned and published, since start
``rejected``               inputs refused with a warning (bad shape, bad bytes, ...)
``rejected: <reason>``     the same, by reason (the error's type, e.g. InvalidShapeError)
``failed``                 unexpected exceptions in planning, logged as errors
``last plan ms``           wall time of the last plan, parse to publish (ms)
``max plan ms``            the largest such time since start (ms)
``queue depth``            inputs waiting for the planner now
``queue drops``            inputs dropped because the planner fell behind, since start
``last 3-D certified``     whether the last 3-D answer is proved optimal (or ``none``)
``infeasible``             plans with no grasp meeting the hand limits, since start
``last infeasible``        the reason of the last plan when it had no feasible grasp
``last error``             the last rejection or failure, in one line
=========================  ===========================================================

The level is ERROR when a plan failed unexpectedly since the previous report, WARN when an
input was rejected or dropped since then, the last 3-D answer is not certified or the last
plan found no feasible grasp (the message names the reason), else OK.
"""

from collections import Counter
import threading

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

__all__ = ['PlannerStats', 'diagnostic_array']


class PlannerStats:
    """Thread-safe counters of the node's planning (see the module docstring)."""

    def __init__(self):
        """Start every counter at zero."""
        self._lock = threading.Lock()
        self.planned = 0
        self.rejected = Counter()
        self.failed = 0
        self.drops = 0
        self.last_ms = None
        self.max_ms = 0.0
        self.certified = None
        self.infeasible = 0
        self.infeasible_reason = None   # the last plan's, when it had no feasible grasp
        self.last_error = ''
        self._reported = (0, 0, 0)   # (rejected, failed, drops) at the previous report

    def record_plan(self, elapsed_ms, result):
        """Count a published plan of *elapsed_ms* and its result."""
        with self._lock:
            self.planned += 1
            self.last_ms = elapsed_ms
            self.max_ms = max(self.max_ms, elapsed_ms)
            self.infeasible_reason = None if result.feasible else result.reason
            if not result.feasible:
                self.infeasible += 1
            elif result.dimension == 3 and result.fingers == 3:
                self.certified = result.certified

    def record_rejection(self, exc):
        """Count an input refused for *exc* (a GraspPlanningError)."""
        with self._lock:
            self.rejected[type(exc).__name__] += 1
            self.last_error = f'{type(exc).__name__}: {exc}'

    def record_failure(self, exc):
        """Count an unexpected exception *exc* in planning."""
        with self._lock:
            self.failed += 1
            self.last_error = f'{type(exc).__name__}: {exc}'

    def record_drop(self):
        """Count an input dropped from a full queue."""
        with self._lock:
            self.drops += 1

    def report(self, queue_depth):
        """Return ``((level, message), key-value pairs)`` and start the next period."""
        with self._lock:
            rejected = sum(self.rejected.values())
            new_rejected, new_failed, new_drops = (
                now - then for now, then in zip((rejected, self.failed, self.drops),
                                                self._reported))
            self._reported = (rejected, self.failed, self.drops)
            values = [('planned', self.planned), ('rejected', rejected)]
            values += [(f'rejected: {k}', v) for k, v in sorted(self.rejected.items())]
            values += [('failed', self.failed),
                       ('last plan ms', 'none' if self.last_ms is None
                        else f'{self.last_ms:.3f}'),
                       ('max plan ms', f'{self.max_ms:.3f}'), ('queue depth', queue_depth),
                       ('queue drops', self.drops),
                       ('last 3-D certified', 'none' if self.certified is None
                        else str(self.certified).lower()),
                       ('infeasible', self.infeasible),
                       ('last infeasible', self.infeasible_reason or ''),
                       ('last error', self.last_error)]
            certified, reason = self.certified, self.infeasible_reason
        return _level(new_failed, new_rejected, new_drops, certified, reason), values


def _level(failed, rejected, drops, certified, infeasible=None):
    """Return ``(level, message)`` for what happened in the last period."""
    if failed:
        return DiagnosticStatus.ERROR, f'{failed} plan(s) failed unexpectedly'
    problems = []
    if rejected:
        problems.append(f'{rejected} input(s) rejected')
    if drops:
        problems.append(f'{drops} input(s) dropped: planner behind')
    if certified is False:
        problems.append('last 3-D answer not certified')
    if infeasible:
        problems.append(f'no feasible grasp: {infeasible}')
    if problems:
        return DiagnosticStatus.WARN, '; '.join(problems)
    return DiagnosticStatus.OK, 'planning'


def diagnostic_array(stats, name, stamp, queue_depth):
    """Return the ``DiagnosticArray`` of *stats* now, with the current *queue_depth*."""
    (level, message), values = stats.report(queue_depth)
    status = DiagnosticStatus(
        level=level, name=f'{name}: planning', message=message, hardware_id='',
        values=[KeyValue(key=k, value=str(v)) for k, v in values])
    array = DiagnosticArray(status=[status])
    array.header.stamp = stamp
    return array
