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
Enumeration of vertex triples: the paper's constant-time check per triple (section 5.2).

Exchanging the maxima, max over frames R of F(R) = max over vertex triples (a, b, c) of the
Procrustes value P(a, b, c) = max_R (v_a.R e_0 + v_b.R e_1 + v_c.R e_2), which is
sigma_1(M) + sigma_2(M) for M = sum_k v_k e_k^T, and every P is attained by a frame.  So
scoring every multiset i <= j <= k (a vertex may touch two faces: a needle's tip) is exact.
The solver does that outright for small hulls (``_enumeration.pyx``);
:func:`prism_enumeration` is the same O(h^3) optimum as a reference for any hull.
"""

import math

import numpy as np

from . import _closed_forms, _enumeration
from ..errors import DegenerateShapeError
from ..tolerances import REL_RANK
from ..validation import as_point_array

__all__ = ['enumerate_triples', 'prism_enumeration', 'procrustes_value']

#: Triples scored per batch by :func:`prism_enumeration` (bounds its memory).
_CHUNK = 1 << 15


def procrustes_value(va, vb, vc):
    """
    Return max_R sum_k v_k.(R e_k) for vertex triples, the paper's constant-time check.

    Parameters
    ----------
    va, vb, vc : (..., 3) float arrays, any units and frame (broadcast together)
        The vertices touching faces 0, 1 and 2.

    Returns
    -------
    (...,) float array
        sigma_1(M) + sigma_2(M) = sqrt(tr G + 2 sqrt(det G)), G = M^T M,
        M = sum_k v_k e_k^T; same units as the vertices.

    """
    va, vb, vc = np.broadcast_arrays(*(np.asarray(v, dtype=np.float64) for v in (va, vb, vc)))
    shape = va.shape[:-1]
    flat = [np.ascontiguousarray(v.reshape(-1, 3)) for v in (va, vb, vc)]
    out = np.empty(len(flat[0]))
    _closed_forms.procrustes_values(*flat, out)
    return out.reshape(shape)


def triple_frame(cols, triple):
    """Return the Procrustes frame (3, 3) attaining P of ``triple`` (3,) of cols (3, h)."""
    frame = np.empty((3, 3))
    _closed_forms.frame_of_triple(np.ascontiguousarray(cols, dtype=np.float64),
                                  int(triple[0]), int(triple[1]), int(triple[2]), REL_RANK,
                                  frame)
    return frame


def enumerate_triples(pts):
    """Return (best P, (3,) int64 triple) over every multiset of the (h, 3) points."""
    best_t = np.zeros(3, dtype=np.int64)
    value = _enumeration.enumerate_triples(np.ascontiguousarray(pts.T, dtype=np.float64),
                                           best_t, np.empty(len(pts)))
    return value, best_t


def _best_multiset(pts):
    """Return (best value, (3,) best triple) over all multisets i <= j <= k, in chunks."""
    h = len(pts)
    best, best_t = -1.0, None
    ii, jj = np.triu_indices(h, 0)
    pairs_per = max(1, _CHUNK // h)
    for lo in range(0, len(ii), pairs_per):
        a = ii[lo:lo + pairs_per]
        b = jj[lo:lo + pairs_per]
        val = procrustes_value(pts[a][:, None, :], pts[b][:, None, :], pts[None, :, :])
        # Only k >= j is a new multiset; the others repeat (P is symmetric).
        val[np.arange(h)[None, :] < b[:, None]] = -1.0
        flat = int(np.argmax(val))
        r, c = divmod(flat, h)
        if val[r, c] > best:
            best, best_t = float(val[r, c]), np.array([a[r], b[r], c])
    return best, best_t


def prism_enumeration(points):
    """
    Return the paper's O(h^3) optimum by enumerating vertex triples (a reference).

    Every multiset i <= j <= k is scored by the closed form sigma_1(M) + sigma_2(M), in
    numpy chunks: the value is symmetric in the order (a mirror frame in SO(3) swaps two
    faces), so each is scored once.

    Parameters
    ----------
    points : (h, 3) float array, input units, input frame
        Vertices (typically the hull vertices); not coplanar.

    Returns
    -------
    outer_side : float
        Maximum s_o, input units.
    contact_indices : (3,) int array
        Vertex of each face at the optimum, indices into ``points``.
    frame : (3, 3) float array
        Rotation attaining it (face normals R e_k).

    """
    pts = as_point_array(points, dims=(3,))
    if len(pts) < 3:
        raise DegenerateShapeError(f'need at least 3 points, got {len(pts)}')
    centre = 0.5 * (pts.min(axis=0) + pts.max(axis=0))
    local = pts - centre
    value, triple = _best_multiset(local)
    frame = triple_frame(local.T, triple)
    return 2.0 / math.sqrt(3.0) * value, triple, frame
