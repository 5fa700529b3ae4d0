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
The pruned enumeration: every vertex triple, less those a bound proves cannot beat L.

With radii r_v = |v - o| about an origin o, the nuclear norm's triangle inequality gives
P(i, j, k) <= P2(i, j) + r_k <= r_i + r_j + r_k, and P does not depend on o; with the radii
sorted, whole loops and rows stop early.  Within a row a second-order bound does the rest:
a frame at angle theta from the pair's best frame loses at least s2 (1 - cos theta) of P2
(s2 the pair matrix's smaller singular value) and turns the third face normal by at most
theta from the pair's u*, so only third vertices outside a ball pass, found by one linear,
vectorised test per row.  The origin is the centroid or the meeting point of one of the
ascent's best triples, whichever leaves the fewest pairs to the radius test.  Its work is
predicted from an even sample of those pairs, each given exactly the work the enumeration
would spend on it.  The loops are in ``_pruned.pyx``.
"""

from typing import NamedTuple

import numpy as np

from . import _pruned
from .threads import in_threads
from ..tolerances import REL_BOUND_ROUNDING, REL_SHARP_S2, SHARP_SLACK_FACTOR

__all__ = ['PrunedPlan', 'plan', 'run']


class PrunedPlan(NamedTuple):
    """The pruned enumeration's predicted work and its arrays (the vertices by radius)."""

    predicted: float
    shifted: np.ndarray         # (3, h) vertices minus the origin, by radius descending
    radii: np.ndarray           # (h,) their radii, descending
    order: np.ndarray           # (h,) columns of the solver's cols, by radius descending
    is_round: bool              # every radius at least round_radii of the largest


def _origin(cols, frames, values, triples, tuning):
    """Return (origin (3,), radii (h,) about it): the candidate leaving fewest pairs."""
    h = cols.shape[1]
    count = tuning.origin_triples if len(values) > tuning.ascent_min_starts else 2
    radii = np.empty(h)
    origin, _ = _pruned.pruning_origin(cols, frames, values, triples, count, radii)
    return origin, radii


def plan(cols, frames, values, triples, best, tuning):
    """
    Return the :class:`PrunedPlan` of the hull cols (3, h) from the ascent's results.

    ``best`` is the lower bound; the prediction costs 10 to 60 us.
    """
    h = cols.shape[1]
    origin, radii = _origin(cols, frames, values, triples, tuning)
    by_radius = np.argsort(-radii, kind='stable')
    shifted = np.take(cols, by_radius, axis=1)      # C-contiguous rows, as the kernels need
    shifted -= origin[:, None]
    sorted_radii = np.ascontiguousarray(radii[by_radius])
    predicted = _pruned.pruned_work(shifted, sorted_radii, best, REL_BOUND_ROUNDING,
                                    tuning.pruned_samples, np.empty(h), np.empty((5, 1)),
                                    SHARP_SLACK_FACTOR, REL_SHARP_S2)
    is_round = bool(sorted_radii[-1] >= tuning.round_radii * sorted_radii[0])
    return PrunedPlan(predicted, shifted, sorted_radii, by_radius, is_round)


def _rows(the_plan, first, step, budget, floor):
    """Search rows first, first + step, ...; return (value, triple or None, stop row)."""
    h = the_plan.shifted.shape[1]
    found = np.full(3, -1, dtype=np.int64)
    value, stop, _ = _pruned.enumerate_pruned(
        the_plan.shifted, the_plan.radii, floor, found, REL_BOUND_ROUNDING, budget,
        np.empty(h), np.empty((5, h)), first, step, SHARP_SLACK_FACTOR, REL_SHARP_S2)
    return value, (found if found[0] >= 0 else None), stop


def run(the_plan, best, threads, budget, serial_work):
    """
    Run the pruned enumeration from the lower bound ``best``; return (value, triple, complete).

    The first rows, up to ``serial_work``, run in this thread (most inputs finish there: a
    second thread's wake-up would cost more than it saves), the rest are dealt out in turn
    to ``threads`` threads with equal shares of what is left of ``budget``.  The triple
    (columns of the solver's cols) is None when nothing beat ``best``; complete means every
    row was searched.
    """
    serial = min(budget, serial_work)
    outcomes = [_rows(the_plan, 0, 1, serial, best)]
    stop = outcomes[0][2]
    if 0 <= stop and serial < budget:
        rest = (budget - serial) / threads
        floor = max(best, outcomes[0][0])
        outcomes += in_threads(lambda t: _rows(the_plan, stop + t, threads, rest, floor),
                               range(threads))
    value, triple = best, None
    for v, found, _ in outcomes:
        if found is not None and v > value:
            value, triple = v, the_plan.order[found]
    # Complete when the last phase (the first alone, or every share of the second) searched
    # all its rows.
    last = outcomes[1:] if len(outcomes) > 1 else outcomes
    return value, triple, all(o[2] < 0 for o in last)
