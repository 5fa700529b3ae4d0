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
Which exact search runs, as a pure function of measured features and a frozen tuning.

Every search the solver has is exact (see :mod:`.solver`); they differ only in speed, so
the choice never changes an answer, only the time it takes.  :class:`Tuning` names every
threshold, budget and predictor constant of that choice, and :func:`choose` maps the
features the solver measured (:class:`Features`) to the searches to run, in order, each
with its work budget.  A search that runs out of its budget hands its best triple to the
next; the last, the branch and bound, ends with a certified bound whatever happens.

Work is counted in units of about 10 ns (the kernels' docstrings say what a unit is for
each search), so budgets and predictions of different searches compare directly.
"""

from dataclasses import dataclass
import math
from typing import NamedTuple, Optional, Tuple

__all__ = ['DEFAULT_TUNING', 'Features', 'Step', 'Tuning', 'band_limit', 'choose',
           'search_threads']


@dataclass(frozen=True)
class Tuning:
    """
    The constants that choose and bound the exact searches.

    All were measured on this package's benchmarks (docs/algorithms.md).

    Attributes
    ----------
    enum_max : int
        Hulls of at most this many vertices are enumerated outright (every multiset of
        three vertices): below it that is faster than the ascent and the pruned
        enumeration (0.6 ms at 100 vertices, where the two meet).
    pruned_predicted : float
        The pruned enumeration runs when its predicted work is at most this (some 13 ms).
        Above it the branch and bound was faster on the elongated shapes measured (homer,
        capsules, needles); below it the enumeration was, often by far.
    pruned_round_predicted, round_radii : float
        The larger limit for hulls whose radii about the enumeration's origin are all at
        least ``round_radii`` of the largest (near-tied maxima everywhere, which the boxes
        must all refine): points on a sphere at 1.8e6 units (23 ms) took the boxes 98 ms.
    pruned_samples : int
        Pairs sampled to predict the pruned enumeration's work.
    pruned_serial_work : float
        Work of the pruned enumeration's first rows, searched in the calling thread before
        the rest is shared out (about 0.5 ms: waking a thread costs about 0.1 ms).
    band_round : float
        Hulls whose radii about their least-squares sphere centre are all at least this
        fraction of the largest may take the band search.
    band_max_centre : float
        ... and whose centre lies within this many unit radii of the points' own centre
        (about a far centre every point set would look round, and shifted coordinates
        would lose precision).
    band_samples : int
        Vertices sampled to predict the band search's work.
    band_work_per_vertex : float
        The band search runs when its predicted work is at most this per vertex, times
        max(1, sqrt(h / 1e4)) (:func:`band_limit`): its work per vertex grows like sqrt(h)
        on a sphere (60 units at n = 1e3, 380 at n = 1e5).
    origin_triples : int
        Distinct ascent triples whose meeting points are tried as the pruned enumeration's
        origin (besides the centroid).
    boxes_budget, boxes_budget_per_vertex : float
        Work budget of the branch and bound, in vertex-face tests and candidate triples:
        the larger of ``boxes_budget`` (about 1 s in one thread) and
        ``boxes_budget_per_vertex`` times the hull vertices (a few times what qhull spends
        per hull vertex).  Every shape class measured is certified within it: a
        2048-section cylinder needs 4.7e7, a capsule of 1e5 surface points 1.9e8.  Only a
        pathological input reaches it; then ``upper_bound`` reports the gap.
    overrun : float
        A search chosen by its prediction stops after this many times its limit and hands
        its best triple on.
    ascent_work, ascent_min_starts, ascent_iters : float, int, int
        The ascent climbs from max(``ascent_min_starts``, ``ascent_work`` / (3 h)) of the
        root boxes' centres (vertex-face tests of its first step), each for at most
        ``ascent_iters`` steps (it stops earlier once no support changes).
    resolve_max_triples : int
        A box of the branch and bound is closed by scoring its candidate triples once their
        product is at most this (about 40 us of work).
    domain_min_radius : float
        Boxes are tested against the fundamental domain of SO(3) / D3 only down to this
        rotation radius, radians (below it the test costs more than the boxes it saves).
    band_rows_per_root : float
        Rows of the band search's direction index per square root of the hull size (a row
        costs about 15 units a query, smaller rows save candidates: measured best near
        this).

    """

    enum_max: int = 100
    pruned_predicted: float = 1.3e6
    pruned_round_predicted: float = 3.0e6
    round_radii: float = 0.8
    pruned_samples: int = 256
    pruned_serial_work: float = 6.0e4
    band_round: float = 0.9
    band_max_centre: float = 2.0
    band_samples: int = 32
    band_work_per_vertex: float = 2000.0
    origin_triples: int = 6
    boxes_budget: float = 1.0e8
    boxes_budget_per_vertex: float = 5000.0
    overrun: float = 2.0
    ascent_work: float = 1.0e4
    ascent_min_starts: int = 8
    ascent_iters: int = 30
    resolve_max_triples: int = 4096
    domain_min_radius: float = 0.1
    band_rows_per_root: float = 0.26


#: The tuning the planner uses.
DEFAULT_TUNING = Tuning()


class Features(NamedTuple):
    """
    What the solver measured of a hull before choosing (None: not measured).

    Attributes
    ----------
    h : int
        Hull vertices.
    pruned_predicted : float or None
        The pruned enumeration's predicted work (about 1 % of qhull's time to measure).
    pruned_round : bool
        Its radii are all at least ``round_radii`` of the largest.
    band_predicted : float or None
        The band search's predicted work (measured on round hulls whose least work is within
        :func:`band_limit`; inf when its sample already exceeded the limit).

    """

    h: int
    pruned_predicted: Optional[float] = None
    pruned_round: bool = False
    band_predicted: Optional[float] = None


class Step(NamedTuple):
    """One search to run: its name ('enumeration', 'band', 'pruned', 'boxes'), its budget."""

    search: str
    budget: float


def band_limit(features, tuning=DEFAULT_TUNING):
    """
    Return the most work the band search may be predicted to take on a hull.

    It is ``band_work_per_vertex`` h max(1, sqrt(h / 1e4)), and less than the pruned
    enumeration's prediction when that is within its own limit (the search that would run
    otherwise).
    """
    h = features.h
    limit = tuning.band_work_per_vertex * h * max(1.0, math.sqrt(h / 1e4))
    if features.pruned_predicted is not None \
            and features.pruned_predicted <= _pruned_limit(features, tuning):
        limit = min(limit, features.pruned_predicted)
    return limit


def _pruned_limit(features, tuning):
    if features.pruned_round:
        return max(tuning.pruned_predicted, tuning.pruned_round_predicted)
    return tuning.pruned_predicted


def choose(features, tuning=DEFAULT_TUNING) -> Tuple[Step, ...]:
    """
    Return the searches to run on a hull, in order, each with its work budget.

    Small hulls are enumerated.  Otherwise the band search comes first when it was
    predicted within its limit (:func:`band_limit`), stopped after ``overrun`` times the
    larger of its prediction and ``band_work_per_vertex`` h; then the pruned enumeration
    when its prediction is within its limit, stopped after ``overrun`` times that limit;
    the branch and bound always comes last, with its budget.
    """
    h = features.h
    if h <= tuning.enum_max:
        return (Step('enumeration', math.inf),)
    steps = []
    if features.band_predicted is not None:
        if features.band_predicted <= band_limit(features, tuning):
            per_vertex = tuning.band_work_per_vertex * h
            steps.append(Step('band', tuning.overrun * max(features.band_predicted,
                                                           per_vertex)))
    if features.pruned_predicted is not None:
        limit = _pruned_limit(features, tuning)
        if features.pruned_predicted <= limit:
            steps.append(Step('pruned', tuning.overrun * limit))
    steps.append(Step('boxes', max(tuning.boxes_budget, tuning.boxes_budget_per_vertex * h)))
    return tuple(steps)


def search_threads(threads, h, thread_bytes, spare_bytes=math.inf):
    """
    Return the threads each search of an h-vertex hull uses, out of ``threads``.

    Every thread past the first brings its own work space: the branch and bound's
    ``thread_bytes``, the pruned enumeration's 48 h bytes, the band search's a few dozen.
    They are spent only while that fits in ``spare_bytes``, so that a plan's peak memory
    stays a small multiple of its input.  Returns {'band', 'pruned', 'boxes'}: counts.
    """
    def within(per_thread):
        if spare_bytes == math.inf:
            return threads
        return max(1, min(threads, 1 + int(spare_bytes // per_thread)))

    return {'band': threads, 'pruned': within(48 * h), 'boxes': within(thread_bytes)}
