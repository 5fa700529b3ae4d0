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
The band search: an exact search for round hulls, through a direction index.

About an origin o, with a = |v_i - o|, b = |v_j - o| and phi the angle between them, the
pair value is P2(i, j)^2 = a^2 + b^2 + 2 a b cos(phi - 120 deg), and
P(i, j, k) <= P2(i, j) + R (R the largest radius).  P2^2 is convex in b, so a pair can reach
the lower bound L only if a >= L - R or cos(phi - 120 deg) is at least a closed form in a, R
and L: its directions lie in a band about 120 degrees apart, narrow when every radius is
near R.  The pruned enumeration's second-order bound then confines the third vertex to a
small cap about the pair's u*.  The unit directions are indexed in rows of equal height
(equal areas), each sorted by longitude with a lookup table, so that a band or a cap is a
few contiguous runs per row.  Every multiset i <= j <= k in index order is met once, from
its pair (i, j), and a multiset that can reach L has its centroid within
sqrt(R^2 - L^2 / 9) of o, which ends the rows searched early.  Only what a bound proves
cannot beat L is skipped, so it is exact on any hull; it is fast on round ones (work per
vertex about sqrt(h) on a sphere).  The loops are in ``_band.pyx``.
"""

import math
from typing import NamedTuple, Optional

import numpy as np

from . import _band
from .threads import in_threads
from ..tolerances import (REL_BOUND_ROUNDING, REL_DEGENERATE, REL_DIRECTION_ROUNDING,
                          REL_SHARP_S2, SHARP_SLACK_FACTOR)

__all__ = ['BandPlan', 'least_work', 'plan', 'run', 'sphere_centre']


class BandPlan(NamedTuple):
    """
    What :func:`plan` learnt about the band search of a hull.

    The predicted work, the index and its order, and the lower bound its sample raised,
    with the triple (columns of cols) that attains it, or None.
    """

    predicted: float
    index: tuple
    order: np.ndarray
    best: float
    triple: Optional[np.ndarray]


def sphere_centre(cols, sqn):
    """
    Return the least-squares sphere centre (3,) of the points cols (3, h), or None.

    Fits |v|^2 = 2 v.c + d by its 4 x 4 normal equations (exact for points on a sphere);
    None when they are singular.  ``sqn`` (h,) holds the squared norms.
    """
    h = cols.shape[1]
    lhs = np.empty((4, 4))
    lhs[:3, :3] = 4.0 * (cols @ cols.T)
    lhs[:3, 3] = lhs[3, :3] = 2.0 * cols.sum(axis=1)
    lhs[3, 3] = h
    rhs = np.append(2.0 * (cols @ sqn), sqn.sum())
    try:
        sol = np.linalg.solve(lhs, rhs)
    except np.linalg.LinAlgError:
        return None
    return sol[:3] if np.all(np.isfinite(sol)) else None


def least_work(cols, sqn, best, tuning):
    """
    Return (centre, least work) of the band search on a round hull, else None.

    Round: its radii about its least-squares sphere centre are all at least ``band_round``
    of the largest, and that centre lies within ``band_max_centre`` of the origin.  The
    least work is the pairs the search must test from the lower bound ``best``: the band of
    vertex i covers a fraction sin(120 deg) sin(beta_i) of the directions, and about half
    of its pairs are searched from i.
    """
    centre = sphere_centre(cols, sqn)
    if centre is None or not np.linalg.norm(centre) <= tuning.band_max_centre:
        return None
    d = cols - centre[:, None]
    radii = np.sqrt(np.einsum('ij,ij->j', d, d))
    del d
    big = radii.max()
    if not radii.min() >= max(tuning.band_round, REL_DEGENERATE) * big:
        return None
    t = best / (1.0 + REL_BOUND_ROUNDING) - big
    g = np.clip((t * t - radii * radii - big * big) / (2.0 * radii * big), -1.0, 1.0)
    beta = np.where(radii < t, np.arccos(g), math.pi)
    area = 0.5 * (np.cos(np.maximum(0.0, 2.0 * math.pi / 3.0 - beta))
                  - np.cos(np.minimum(math.pi, 2.0 * math.pi / 3.0 + beta)))
    return centre, 0.5 * cols.shape[1] * float(area.sum())


def direction_index(cols, origin, rows_per_root):
    """
    Return (index, order): the band search's direction index of cols (3, h) about origin.

    The index has ``rows_per_root`` sqrt(h) rows.  ``index`` is the tuple of arrays
    ``_band.band_search`` takes first (the vertices in
    ``order``: by row of equal direction height, then by longitude).  About 20 bytes per
    vertex besides the shifted coordinates.
    """
    h = cols.shape[1]
    nrows = max(1, int(round(rows_per_root * math.sqrt(h))))
    x, y, z = (cols[k] - origin[k] for k in range(3))
    radii = np.sqrt(x * x + y * y + z * z)
    z /= radii
    row = np.minimum(((1.0 - z) * (0.5 * nrows)).astype(np.int32), nrows - 1)
    phi = np.arctan2(y, x)
    del x, y
    order = np.lexsort((phi, row)).astype(np.int32)
    radii, phi, row, z = radii[order], phi[order], row[order], z[order]
    shifted = np.take(cols, order, axis=1)      # C-contiguous rows, as the kernels need
    shifted -= origin[:, None]
    start = np.searchsorted(row, np.arange(nrows + 1))
    zlim = _row_heights(z, start, nrows)
    del z
    nb = 1 << max(0, math.ceil(math.log2(max(1.0, 0.5 * h / nrows))))
    edges = -math.pi + np.arange(nb + 1) * (2.0 * math.pi / nb)
    edges[-1] = np.inf                  # arctan2 may return pi itself
    bins = np.empty((nrows, nb + 1), dtype=np.int32)
    for q in range(nrows):
        bins[q] = start[q] + np.searchsorted(phi[start[q]:start[q + 1]], edges)
    return (shifted, radii, row, np.ascontiguousarray(start), zlim, bins), order


def _row_heights(z, start, nrows):
    """Return zlim (4, rows): each row's least and largest z, and 1 / sqrt(1 - z^2) there."""
    zlim = np.zeros((4, nrows))
    full = np.flatnonzero(start[1:] > start[:-1])
    zlim[0, full] = np.minimum.reduceat(z, start[full])
    zlim[1, full] = np.maximum.reduceat(z, start[full])
    across = np.sqrt(np.maximum(0.0, 1.0 - zlim[:2] * zlim[:2]))
    zlim[2:] = np.inf
    np.divide(1.0, across, out=zlim[2:], where=across > 0.0)
    return zlim


def plan(cols, centre, best, limit, tuning):
    """
    Return the :class:`BandPlan` of cols (3, h) about ``centre``: index and predicted work.

    A sample of ``band_samples`` vertices (of ``tuning``) is searched (raising the lower
    bound ``best``) and then counted; the prediction stops early once it implies more than
    ``limit``.
    """
    index, order = direction_index(cols, centre, tuning.band_rows_per_root)
    found = np.full(3, -1, dtype=np.int64)
    predicted, raised = _band.band_work(*index, best, found, REL_BOUND_ROUNDING,
                                        REL_DIRECTION_ROUNDING, tuning.band_samples, limit,
                                        SHARP_SLACK_FACTOR, REL_SHARP_S2)
    triple = order[found] if found[0] >= 0 and raised > best else None
    return BandPlan(predicted, index, order, max(best, raised), triple)


def run(the_plan, best, threads, budget):
    """
    Run the band search of a :class:`BandPlan`, its vertices shared out to threads.

    Returns (value, triple in the solver's columns or None, complete).
    """
    def share(first):
        found = np.full(3, -1, dtype=np.int64)
        value, stop, _ = _band.band_search(*the_plan.index, best, found, REL_BOUND_ROUNDING,
                                           REL_DIRECTION_ROUNDING, budget / threads, first,
                                           threads, SHARP_SLACK_FACTOR, REL_SHARP_S2)
        return value, found, stop

    value, triple, complete = best, None, True
    for v, found, stop in in_threads(share, range(threads)):
        if found[0] >= 0 and v > value:
            value, triple = v, the_plan.order[found]
        complete = complete and stop < 0
    return value, triple, complete
