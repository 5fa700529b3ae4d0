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
The ascent: a fast lower bound for the exact searches, and the vertex order they share.

Two moves each never decrease F(R) = sum_k h(R e_k): for a fixed frame, take the support
vertices; for fixed vertices, take their Procrustes frame.  Alternating them from a few
starting frames (an even subset of the root boxes' centres) climbs to local maxima, whose
best value is attained and so a valid lower bound L for the searches that follow.
"""

import numpy as np

from . import _ascent
from .boxes import CLUSTER, root_boxes
from .choice import DEFAULT_TUNING
from ..tolerances import REL_BOUND_ROUNDING

__all__ = ['ascend', 'clustered']


def _spread_bits(q):
    """Spread the low 10 bits of q (uint64) to every third bit (a Morton-code helper)."""
    q = q & 0x3ff
    q = (q | (q << 16)) & 0x30000ff
    q = (q | (q << 8)) & 0x300f00f
    q = (q | (q << 4)) & 0x30c30c3
    return (q | (q << 2)) & 0x9249249


def clustered(pts):
    """
    Return (cols, order, clusters): the points in Morton order and its runs of CLUSTER points.

    ``pts`` (h, 3) float.  cols (3, h) holds pts[order] as columns; clusters (m, 6) rows are
    (centre x, y, z, radius, first, end) in that order: every point of a run lies within the
    radius (inflated by a rounding slack) of the centre.  Temporaries are (h,) arrays only.
    """
    h = len(pts)
    lo = pts.min(axis=0)
    span = float((pts.max(axis=0) - lo).max()) or 1.0      # 0: one point, one cell
    code = np.zeros(h, dtype=np.uint64)
    for axis in range(3):
        q = ((pts[:, axis] - lo[axis]) * (1023.0 / span)).astype(np.uint64)
        code |= _spread_bits(q) << np.uint64(axis)
    order = np.argsort(code, kind='stable')
    del code, q
    cols = np.ascontiguousarray(pts.T[:, order])
    first = np.arange(0, h, CLUSTER)
    count = np.diff(np.append(first, h))
    centre = 0.5 * (np.minimum.reduceat(cols, first, axis=1)
                    + np.maximum.reduceat(cols, first, axis=1))
    dist2 = np.zeros(h)
    for axis in range(3):
        d = cols[axis] - np.repeat(centre[axis], count)
        dist2 += d * d
    clusters = np.empty((len(first), 6))
    clusters[:, :3] = centre.T
    clusters[:, 3] = np.sqrt(np.maximum.reduceat(dist2, first)) * (1.0 + REL_BOUND_ROUNDING)
    clusters[:, 3] += REL_BOUND_ROUNDING
    clusters[:, 4] = first
    clusters[:, 5] = first + count
    return cols, order, clusters


def ascend(cols, clusters, tuning=DEFAULT_TUNING):
    """
    Climb from an even subset of the root boxes' centres; return (frames, values, triples).

    ``cols`` and ``clusters`` as :func:`clustered` returns them; the starts and steps as
    ``tuning`` says (:class:`.choice.Tuning`).  frames (s, 3, 3) are the
    local maxima's frames, values (s,) their values F and triples (s, 3) int64 their support
    vertices (columns of cols).
    """
    h = cols.shape[1]
    root_frames = root_boxes()[1]
    starts = max(tuning.ascent_min_starts,
                 min(len(root_frames), int(tuning.ascent_work // (3 * h))))
    pick = np.linspace(0, len(root_frames) - 1, starts).round().astype(np.intp)
    frames = root_frames[pick].copy()
    values = np.empty(starts)
    triples = np.empty((starts, 3), dtype=np.int64)
    _ascent.ascent(cols, clusters, frames, tuning.ascent_iters, values, triples)
    return frames, values, triples
