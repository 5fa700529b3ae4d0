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
from ..tolerances import REL_BOUND_ROUNDING

__all__ = ['E3', 'SMALL', 'evaluate', 'kernel', 'meeting_point', 'refine', 'support_gaps']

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


def evaluate(ctx, centre, half, parents):
    """
    Return the evaluated box (dict) of rotation vectors centre +- half, or None.

    None when the box misses the fundamental domain of SO(3) / D3; a box holding no
    feasible frame has ``bound`` -inf, ``span_lo`` (the least span of its plane-allowed
    candidate triples; 0 when the span is relaxed) and ``height_hi`` (the most the lowest
    contact of a candidate triple rises above the plane).  ``parents`` are the parent's
    three candidate lists.  Otherwise the dict holds ``bound`` (certified), ``lists``,
    ``triple`` (the best feasible candidate triple or None), ``frame``, ``small`` and the
    centre's support triple ``support`` and value ``value``.  The work is compiled
    (:class:`._limited.Kernel`): the candidate lists, their bounds for the shift at the
    centre's meeting point and at the incumbent's tie point, the drop of the candidates no
    triple lifts to ``ctx.floor``, and the best feasible candidate triple (all of them
    scored when at most ``TRIPLE_MAX``, the Procrustes cap when at most
    ``PROCRUSTES_MAX``; else the span relaxed to the pairs of at most ``PAIR_MAX``).
    """
    box = ctx.kernel.evaluate(centre, half, parents, ctx.t_star, ctx.floor is not None,
                              0.0 if ctx.floor is None else ctx.floor)
    if box is not None and box['bound'] > -np.inf:
        bound = box['bound']
        box['bound'] = bound + REL_BOUND_ROUNDING * (abs(bound) + 3.0 * ctx.radius) \
            + 3.0 * ctx.abs_tol
    return box


def kernel(ctx):
    """Return the compiled box evaluator (:class:`._limited.Kernel`) of a search context."""
    return _limited.Kernel(
        ctx.pts, np.ascontiguousarray(ctx.pts.T),
        ctx.dist if ctx.dist is not None else np.empty((0, 0)),
        np.ascontiguousarray(ctx.allowed, dtype=np.uint8),
        np.ascontiguousarray(ctx.heights, dtype=np.float64), ctx.d3, in_domain, ctx.abs_tol,
        SMALL, _CONE_TOL, ctx.span_active, ctx.limits.max_span + ctx.limits.slack,
        TRIPLE_MAX, PROCRUSTES_MAX, PAIR_MAX)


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
