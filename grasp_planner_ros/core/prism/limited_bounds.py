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
Certified box bounds and real-frame lower bounds of the hand-limited prism search.

A box is a cube of half-width w of rotation vectors (the geometry of :mod:`.boxes`): every
frame in it moves each face normal u_k = R e_k by at most d = sqrt(3) w from the centre's
c_k, so u_k lies in the cap of angle d about c_k.  Because sum_k e_k = 0, F(R) =
sum_k (v_k - t).u_k for every translation t: the bounds use the points shifted by a t near
the normal lines' meeting point (Lemma 3), which makes them second order there.

Per face, a vertex v is a *candidate* when it can be a support in the cap (its cap maximum
reaches the largest cap minimum); when the lists are short, v's bound is the exact maximum
of (v - t).u over the part of the cap where v beats every other candidate (a spherical
polygon; its maximum is at one of the critical points ``_limited.pyx`` scores), and v is
dropped when that part is empty.  Every frame of the box with a support triple T has T in
the lists and F <= the sum of T's bounds, and F <= P(T), so the box bound, the best over
the *feasible* candidate triples of the smaller, is certified, and a box without one holds
no feasible frame.

Lower bounds come only from real frames whose support triple is feasible (:func:`refine`).
"""

import math

import numpy as np
from scipy.optimize import minimize

from . import _limited
from ._boxes import in_domain
from ._closed_forms import rotation_of
from .enumeration import procrustes_value
from ..tolerances import REL_BOUND_ROUNDING

__all__ = ['E3', 'SMALL', 'evaluate', 'meeting_point', 'refine',
           'support_gaps']

_SQRT3 = math.sqrt(3.0)
#: Unit face normals e_k (3, 3) of the identity frame.
E3 = np.array([[1.0, 0.0, 0.0], [-0.5, 0.5 * _SQRT3, 0.0], [-0.5, -0.5 * _SQRT3, 0.0]])
#: Lists at most this long get the exact cone-restricted bound.
SMALL = 8
#: Largest number of candidate triples scored one by one (else the span is relaxed).
TRIPLE_MAX = 1 << 13
#: Largest number of candidate triples whose Procrustes values cap the box bound.
PROCRUSTES_MAX = 1 << 10
#: Largest number of candidate pairs scored by the pair relaxation.
PAIR_MAX = 1 << 16
#: Angular slack of the cap and cone membership tests (it may only enlarge the regions).
_CONE_TOL = 1e-9
#: Relative tolerance of a vertex tying the support of a face (closure semantics).
REL_TIE = 1e-10


def meeting_point(points, dirs, rows=None):
    """
    Return the least-squares meeting point (3,) of the lines points[k] + s dirs[k].

    ``rows[k]`` (r, 3), when given and not None, replaces line k's projector by those rows
    (a face tied along an edge constrains t to a plane only).
    """
    if rows is None:
        a = 3.0 * np.eye(3) - dirs.T @ dirs
        b = points.sum(axis=0) - np.einsum('kj,kj->k', points, dirs) @ dirs
        return np.linalg.solve(a, b)
    a, b = np.zeros((3, 3)), np.zeros(3)
    for k in range(3):
        proj = np.eye(3) - np.outer(dirs[k], dirs[k]) if rows[k] is None else rows[k]
        a += proj.T @ proj
        b += proj.T @ (proj @ points[k])
    return np.linalg.lstsq(a, b, rcond=None)[0]


def _rotation(r):
    """Return exp([r]x) (3, 3) by Rodrigues' formula."""
    angle = math.sqrt(float(r @ r))
    if angle < 1e-300:
        return np.eye(3)
    k = r / angle
    cross = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + math.sin(angle) * cross + (1.0 - math.cos(angle)) * (cross @ cross)


def _distances(ctx, a, b):
    """Return the distances (len(a), len(b)) between hull vertices a and b."""
    if ctx.dist is not None:
        return ctx.dist[np.ix_(a, b)]
    return np.linalg.norm(ctx.pts[a][:, None] - ctx.pts[b][None], axis=-1)


def _pair_bound(ctx, lists, ubs):
    """
    Return (bound, span_lo) of too many candidate triples, from their pairs.

    A feasible triple has each pair within the span, so the bound is the least over the
    pairs (of at most ``PAIR_MAX`` candidate pairs) of the best span-feasible pair's sum
    plus the third face's best; a triple's span is at least every pair's least distance.
    """
    best = sum(float(u.max()) for u in ubs)
    span_lo = 0.0
    if not ctx.span_active:
        return best, span_lo
    for i, j in ((0, 1), (1, 2), (0, 2)):
        if len(lists[i]) * len(lists[j]) > PAIR_MAX:
            continue
        dist = _distances(ctx, lists[i], lists[j])
        span_lo = max(span_lo, float(dist.min()))
        pair = np.where(ctx.limits.span_ok(dist), ubs[i][:, None] + ubs[j][None], -np.inf)
        rest = float(ubs[3 - i - j].max())
        best = min(best, float(pair.max()) + rest)
    return best, span_lo


def _best_triple(ctx, lists, ubs):
    """
    Return (bound, triple or None, span_lo, height_hi) of the feasible candidate triples.

    ``bound`` is the best sum of bounds over the feasible candidate triples (-inf: none;
    the span relaxed when there are too many to score), ``triple`` attains it (None when
    relaxed), ``span_lo`` the least span of the plane-allowed triples (0 when relaxed) and
    ``height_hi`` the most the lowest contact of any candidate triple rises above the plane.
    """
    if not all(len(lst) for lst in lists):
        return -np.inf, None, np.inf, -np.inf
    height_hi = min(float(ctx.heights[lst].max()) for lst in lists)
    keep = [ctx.allowed[lst] for lst in lists]
    if not all(np.any(m) for m in keep):
        return -np.inf, None, np.inf, height_hi
    lists = [lst[m] for lst, m in zip(lists, keep)]
    ubs = [u[m] for u, m in zip(ubs, keep)]
    if len(lists[0]) * len(lists[1]) * len(lists[2]) > TRIPLE_MAX:
        bound, span_lo = _pair_bound(ctx, lists, ubs)
        return bound, None, span_lo, height_hi
    total = ubs[0][:, None, None] + ubs[1][None, :, None] + ubs[2][None, None, :]
    if total.size <= PROCRUSTES_MAX:
        # No frame beats a triple's Procrustes value (its maximum over all of SO(3)).
        total = np.minimum(total, procrustes_value(ctx.pts[lists[0]][:, None, None],
                                                   ctx.pts[lists[1]][None, :, None],
                                                   ctx.pts[lists[2]][None, None, :]))
    span_lo = 0.0
    if ctx.span_active:
        side = [_distances(ctx, lists[i], lists[j]) for i, j in ((0, 1), (1, 2), (0, 2))]
        spans = np.maximum(np.maximum(side[0][:, :, None], side[1][None]),
                           side[2][:, None, :])
        span_lo = float(spans.min())
        total = np.where(ctx.limits.span_ok(spans), total, -np.inf)
    flat = int(np.argmax(total))
    best = float(total.flat[flat])
    if best == -np.inf:
        return best, None, span_lo, height_hi
    i, j, k = np.unravel_index(flat, total.shape)
    return best, np.array([lists[0][i], lists[1][j], lists[2][k]]), span_lo, height_hi


def _drop(ctx, lists, ubs, small):
    """
    Drop the candidates that cannot matter from the lists and their bounds.

    Those with an empty region (short lists), and, with ``ctx.floor`` set, those whose
    bound no triple through them lifts to the floor.
    """
    keep = [np.isfinite(u) for u in ubs] if small else [np.ones(len(u), bool) for u in ubs]
    if ctx.floor is not None:
        tops = [float(u[ctx.allowed[lst]].max(initial=-np.inf)) for u, lst in zip(ubs, lists)]
        for k in range(3):
            rest = sum(tops) - tops[k]
            keep[k] &= ubs[k] + rest >= ctx.floor - 3.0 * ctx.abs_tol
    return [lst[m] for lst, m in zip(lists, keep)], [u[m] for u, m in zip(ubs, keep)]


def evaluate(ctx, centre, half, parents):
    """
    Return the evaluated box (dict) of rotation vectors centre +- half, or None.

    None when the box misses the fundamental domain of SO(3) / D3; a box holding no
    feasible frame has ``bound`` -inf, ``span_lo`` and ``height_hi`` (see
    :func:`_best_triple`).  ``parents`` are the parent's three candidate lists.  Otherwise
    the dict holds ``bound`` (certified), ``lists``, ``triple`` (the best feasible
    candidate triple or None),
    ``frame``, ``small`` and the centre's support triple ``support`` and value ``value``.
    """
    frame = np.empty((3, 3))
    rotation_of(centre[0], centre[1], centre[2], frame)
    d = min(math.pi, _SQRT3 * half)
    if not in_domain(centre[0], centre[1], centre[2], frame, d, ctx.d3):
        return None
    dirs = E3 @ frame.T
    sup = np.argmax(ctx.pts @ dirs.T, axis=0)
    shifts = [meeting_point(ctx.pts[sup], dirs)]
    if ctx.t_star is not None:
        shifts.append(ctx.t_star)
    buf = np.empty(max(len(lst) for lst in parents), dtype=np.int64)
    lists = []
    for k, lst in enumerate(parents):
        count = _limited.face_lists(ctx.pts, lst, shifts[0], dirs[k], d, ctx.abs_tol, buf)
        lists.append(buf[:count].copy())
    small = max(len(lst) for lst in lists) <= SMALL
    bound, triple = np.inf, None
    for s, t in enumerate(shifts):
        ubs = []
        for k, lst in enumerate(lists):
            ubs.append(np.empty(len(lst)))
            _limited.face_bounds(ctx.pts, lst, t, dirs[k], d, small, _CONE_TOL, ubs[-1])
        if s == 0:
            lists, ubs = _drop(ctx, lists, ubs, small)
        value, best_t, span_lo, height_hi = _best_triple(ctx, lists, ubs)
        if s == 0:
            triple = best_t
        bound = min(bound, value)
        if bound == -np.inf:
            return {'bound': bound, 'span_lo': span_lo, 'height_hi': height_hi,
                    'support': sup}
    bound += REL_BOUND_ROUNDING * (abs(bound) + 3.0 * ctx.radius) + 3.0 * ctx.abs_tol
    value = float(sum(ctx.pts[sup[k]] @ dirs[k] for k in range(3)))
    return {'bound': bound, 'lists': lists, 'triple': triple, 'frame': frame, 'small': small,
            'support': sup, 'value': value, 'centre': centre, 'half': half}


def support_gaps(pts, triple, frame):
    """Return (3,) h(u_k) - v_{T_k}.u_k at ``frame`` (0 where T is the support)."""
    dirs = E3 @ frame.T
    return (pts @ dirs.T).max(axis=0) - np.einsum('kj,kj->k', pts[triple], dirs)


def refine(ctx, triple, frame0, comps):
    """
    Return (value, frame) maximising F over the frames where ``triple`` is the support, or None.

    A local SLSQP solve from ``frame0`` against the competitors ``comps`` (three index
    arrays), re-run with any vertex that still beats the triple; the result is accepted only
    when the triple is a support triple of the returned frame (to ``REL_TIE``).
    """
    verts = ctx.pts[triple]
    comps = [np.unique(c) for c in comps]
    scale = 1.0 / ctx.radius
    for _ in range(4):
        diffs = np.concatenate([(verts[k] - ctx.pts[comps[k]]) * scale for k in range(3)])
        face = np.concatenate([np.full(len(c), k) for k, c in enumerate(comps)])

        def dirs_of(r):
            return E3 @ (frame0 @ _rotation(r)).T

        res = minimize(lambda r: -float(np.einsum('kj,kj->', verts, dirs_of(r))) * scale,
                       np.zeros(3), method='SLSQP', options={'ftol': 1e-15, 'maxiter': 200},
                       constraints=[{'type': 'ineq',
                                     'fun': lambda r: np.einsum('ij,ij->i', diffs,
                                                                dirs_of(r)[face])}])
        frame = frame0 @ _rotation(res.x)
        gaps = support_gaps(ctx.pts, triple, frame)
        bad = gaps > REL_TIE * ctx.radius
        if not np.any(bad):
            dirs = E3 @ frame.T
            return float((ctx.pts @ dirs.T).max(axis=0).sum()), frame
        dirs = E3 @ frame.T
        for k in np.nonzero(bad)[0]:
            comps[k] = np.union1d(comps[k], [int(np.argmax(ctx.pts @ dirs[k]))])
    return None
