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
Exact maximum circumscribing equilateral prism of a 3-D point set (paper section 5.2).

The objective is F(R) = sum_k h(R e_k) over R in SO(3), with h(u) = max_v v.u the support
function of the hull vertices and e_k = (cos 2 pi k/3, sin 2 pi k/3, 0); the outer side of
the prism's cross section is s_o = (2 / sqrt 3) max F (Lemma 2 of the paper).

Why the answer is the global maximum: exchanging the maxima, max_R F(R) = max over vertex
triples (a, b, c) of the Procrustes value P(a, b, c) = sigma_1(M) + sigma_2(M),
M = sum_k v_k e_k^T (:mod:`.enumeration`).  Every P is attained by a frame, so any
triple's P is a valid lower bound, and a search that skips only what a bound proves cannot
beat the best P found is exact.  The searches, one module each:

- :mod:`.enumeration`: every multiset of three vertices (small hulls);
- :mod:`.ascent`: a climb to a lower bound L, from which the others start;
- :mod:`.band`: the band search, fast on round hulls;
- :mod:`.pruned`: the enumeration with bound pruning, fast on small hulls;
- :mod:`.boxes`: the branch and bound over SO(3), which always finishes with a
  certificate (a work budget bounds it; then ``upper_bound`` reports the gap).

:mod:`.choice` picks which run, from measured features; the closed forms they share are
compiled once (``_closed_forms.pxd``).  The searches can share their work out to threads
(:mod:`.threads`); the answer does not depend on how many.
"""

from dataclasses import dataclass
import math
import numbers

import numpy as np

from . import ascent, band, boxes, pruned
from .choice import band_limit, choose, DEFAULT_TUNING, Features, search_threads
from .enumeration import enumerate_triples, prism_enumeration, procrustes_value, triple_frame
from .threads import default_threads, in_threads, MAX_THREADS, THREADS_ENV
from ..errors import DegenerateShapeError, InvalidParameterError
from ..tolerances import REL_BOUND_ROUNDING, REL_DEGENERATE
from ..validation import as_point_array

__all__ = ['MAX_THREADS', 'PrismSolution', 'THREADS_ENV', 'default_threads',
           'max_circumscribing_prism', 'prism_enumeration', 'procrustes_value']

_SQRT3 = math.sqrt(3.0)
_SIDE_PER_SUPPORT = 2.0 / _SQRT3
#: In-plane face normals e_k, (3, 2): only their x and y components are non-zero.
_E2 = np.array([[1.0, 0.0], [-0.5, 0.5 * _SQRT3], [-0.5, -0.5 * _SQRT3]])
_E2.setflags(write=False)


@dataclass(frozen=True)
class PrismSolution:
    """
    The maximum circumscribing equilateral prism, in the input's frame and units.

    Attributes
    ----------
    outer_side : float
        Side s_o of the prism's equilateral cross section, input units.
    upper_bound : float
        Certified upper bound on the true maximum s_o, input units (>= outer_side).
    frame : (3, 3) float array, read-only
        Rotation R (det +1); face outward normals u_k = R e_k, prism axis R[:, 2].
    axis : (3,) float array, read-only
        Unit prism axis, the normal of the grip plane.
    directions : (3, 3) float array, read-only
        Rows u_k: outward unit normals of the three faces, coplanar and 120 degrees apart.
        Finger k pushes along -u_k.
    contact_indices : (3,) int array, read-only
        Index into ``points`` of the support vertex (contact) of each face.
    search : str
        The search that finished: 'enumeration', 'band', 'pruned' or 'boxes'.

    """

    outer_side: float
    upper_bound: float
    frame: np.ndarray
    axis: np.ndarray
    directions: np.ndarray
    contact_indices: np.ndarray
    search: str


class _Best:
    """The best triple found so far (columns of the solver's cols) and its value."""

    def __init__(self, value, triple):
        self.value, self.triple = float(value), np.asarray(triple, dtype=np.int64)

    def offer(self, value, triple):
        if triple is not None and value > self.value:
            self.value, self.triple = float(value), np.asarray(triple, dtype=np.int64)


def _measure(cols, sqn, climb, best, tuning):
    """
    Return (Features, pruned plan or None, band plan or None) of the hull cols (3, h).

    The pruned enumeration's prediction is always measured; the band search's on round
    hulls whose least work is within :func:`.choice.band_limit` (its sample may raise
    ``best``).  On round hulls the pruned plan's arrays are dropped while
    the band's index exists, to keep the peak memory low; they are rebuilt if it runs.
    """
    h = cols.shape[1]
    pruned_plan = pruned.plan(cols, *climb, best.value, tuning)
    features = Features(h, pruned_plan.predicted, pruned_plan.is_round)
    round_hull = band.least_work(cols, sqn, best.value, tuning)
    if round_hull is None:
        return features, pruned_plan, None
    centre, least = round_hull
    limit = band_limit(features, tuning)
    if not least <= limit:
        return features, pruned_plan, None
    pruned_plan = None
    band_plan = band.plan(cols, centre, best.value, limit, tuning)
    best.offer(band_plan.best, band_plan.triple)
    return features._replace(band_predicted=band_plan.predicted), None, band_plan


def _solve(pts, tuning=DEFAULT_TUNING, threads=None, spare_bytes=math.inf):
    """
    Return (value, upper, triple, search) of max F for unit-radius points pts (h, 3).

    ``search`` names the search that finished.  The searches run in the order
    :func:`.choice.choose` gives, each from the best triple found so far; the first that
    completes ends the solve.  Threads past the first are spent only while their work space
    fits in ``spare_bytes`` (:func:`.choice.search_threads`).
    """
    h = len(pts)
    if choose(Features(h), tuning)[0].search == 'enumeration':
        value, triple = enumerate_triples(pts)
        return value, value, triple, 'enumeration'
    threads = search_threads(default_threads() if threads is None else threads, h,
                             boxes.thread_bytes(h), spare_bytes)
    cols, order, clusters = ascent.clustered(np.asarray(pts, dtype=np.float64))
    sqn = np.einsum('ij,ij->j', cols, cols)
    climb = ascent.ascend(cols, clusters, tuning)
    r = int(np.argmax(climb[1]))
    best = _Best(climb[1][r], climb[2][r])
    features, pruned_plan, band_plan = _measure(cols, sqn, climb, best, tuning)
    for step in choose(features, tuning):
        if step.search == 'band':
            value, triple, complete = band.run(band_plan, best.value, threads['band'],
                                               step.budget)
            band_plan = None
        elif step.search == 'pruned':
            if pruned_plan is None:
                pruned_plan = pruned.plan(cols, *climb, best.value, tuning)
            value, triple, complete = pruned.run(pruned_plan, best.value, threads['pruned'],
                                                 step.budget, tuning.pruned_serial_work)
            pruned_plan = None
        elif step.search == 'boxes':
            return _boxes(cols, sqn, clusters, best, threads['boxes'], step.budget, order,
                          tuning)
        else:
            raise AssertionError(f'choose() gave an unknown search {step.search!r}')
        best.offer(value, triple)
        if complete:
            return best.value, best.value, order[best.triple], step.search
    raise AssertionError('choose() always ends with the branch and bound')


def _boxes(cols, sqn, clusters, best, threads, budget, order, tuning):
    """Run the branch and bound, its root boxes shared out; return _solve's tuple."""
    def share(first):
        return boxes.branch_and_bound(cols, sqn, clusters, first, threads, best.value,
                                      best.triple.copy(), budget / threads, tuning)

    upper = best.value
    for _, value, found, bound in in_threads(share, range(threads)):
        best.offer(value, found)
        upper = max(upper, bound)
    return best.value, max(best.value, upper), order[best.triple], 'boxes'


def _normalised(points, distinct):
    """Return (unique unit-radius points, index of each in points, radius)."""
    pts = as_point_array(points, dims=(3,))
    if len(pts) < 4:
        raise DegenerateShapeError(f'need at least 4 non-coplanar points, got {len(pts)}')
    centre = 0.5 * (pts.min(axis=0) + pts.max(axis=0))
    unit = pts - centre
    radius = float(np.sqrt(np.einsum('ij,ij->i', unit, unit).max()))
    if radius == 0.0:
        raise DegenerateShapeError('points are all identical')
    unit /= radius
    if distinct:
        return unit, np.arange(len(unit)), radius
    uniq, first = np.unique(unit, axis=0, return_index=True)
    return uniq, first, radius


def _check_volume(unit):
    """Raise DegenerateShapeError unless the unit-radius points span 3-D."""
    if len(unit) < 4:
        raise DegenerateShapeError(f'need at least 4 distinct points, got {len(unit)}')
    sv = np.linalg.svd(unit - unit.mean(axis=0), compute_uv=False)
    if sv[2] / math.sqrt(len(unit)) < REL_DEGENERATE:
        raise DegenerateShapeError('points are coplanar: no 3-D prism')


def _check_threads(threads, spare_bytes):
    """Raise InvalidParameterError unless threads and spare_bytes are valid (or None)."""
    bad_spare = spare_bytes is not None and (
        isinstance(spare_bytes, bool) or not isinstance(spare_bytes, numbers.Real)
        or not spare_bytes >= 0)
    if bad_spare:
        raise InvalidParameterError(
            f'spare_bytes must be a non-negative number or None, got {spare_bytes!r}')
    if threads is not None and (isinstance(threads, bool)
                                or not isinstance(threads, numbers.Integral) or threads < 1):
        raise InvalidParameterError(f'threads must be a positive integer, got {threads!r}')


def max_circumscribing_prism(points, distinct=False, threads=None, spare_bytes=None):
    """
    Return the exact maximum circumscribing equilateral prism of a 3-D point set.

    See the module docstring for the method and why it attains the global maximum.

    Parameters
    ----------
    points : (h, 3) float array, input units, input frame
        Hull vertices (any points work; only their hull matters), finite, not coplanar.
    distinct : bool
        The points are known to be pairwise distinct (hull vertices from qhull): skip the
        de-duplication (a sort of the rows).  Duplicates would stay correct, only slower.
    threads : int or None
        Threads the search is shared out to (at least 1; None: :func:`default_threads`).
        The answer is the same; only the wall time changes.
    spare_bytes : float or None
        Memory, bytes, that threads past the first may spend on their own work space
        (None: no limit; see :func:`.choice.search_threads`).  The planner passes its
        input's size.

    Returns
    -------
    PrismSolution

    Raises
    ------
    InvalidShapeError
        If ``points`` is not a finite (h, 3) array.
    DegenerateShapeError
        If there are fewer than 4 points or they are (numerically) coplanar.
    InvalidParameterError
        If ``threads`` is not None or a positive integer, or ``spare_bytes`` not None or
        a non-negative number.

    """
    _check_threads(threads, spare_bytes)
    uniq, first, radius = _normalised(points, distinct)
    _check_volume(uniq)
    spare = math.inf if spare_bytes is None else spare_bytes
    value, upper, triple, search = _solve(uniq, threads=None if threads is None
                                          else int(threads), spare_bytes=spare)
    frame = triple_frame(uniq.T, triple)
    arrays = [frame, frame[:, 2].copy(), _E2 @ frame[:, :2].T,
              first[triple].astype(np.intp)]
    for arr in arrays:
        arr.setflags(write=False)
    bound = _SIDE_PER_SUPPORT * upper * radius * (1.0 + REL_BOUND_ROUNDING)
    return PrismSolution(outer_side=float(_SIDE_PER_SUPPORT * value * radius),
                         upper_bound=float(bound), frame=arrays[0], axis=arrays[1],
                         directions=arrays[2], contact_indices=arrays[3], search=search)
