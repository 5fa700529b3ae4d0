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
The maximum circumscribing equilateral prism under hand limits, and its ranked alternatives.

A prism of frame R has contacts the support vertices of its faces u_k = R e_k (closure
semantics: where a face touches an edge or a face, any supporting vertex may be the
contact).  The constrained optimum is max F(R) over the frames R with a support triple that
``limits.feasible`` allows.  The best Procrustes value P(T) over the feasible vertex triples
is only an upper bound: T's best frame may have another vertex beyond a face.  So:

- fast path: the unconstrained optimum (:func:`.solver.max_circumscribing_prism`) when its
  contacts are feasible (with no limit active that is exactly today's answer);
- otherwise a best-first branch and bound over SO(3) boxes (:mod:`.limited_bounds`) that
  prunes a box only when no feasible candidate triple is left in it or its certified bound
  is below the best real feasible frame found; it stops at a relative gap of
  ``REL_LIMITED_GAP`` (``upper_bound`` certifies it).  Lower bounds are real frames: box
  centres with a feasible support triple, self-supporting candidate triples, and a local
  solve over the frames where a triple is the support (:func:`.limited_bounds.refine`),
  which finds the optimum on the boundary where a limit binds.

Ranked alternatives (``k > 1``).  The list is the constrained optimum, then the feasible
*self-supporting* triples T (T is a support triple of its Procrustes frame R_T) ranked by
P(T), made distinct with :func:`.hand.select_distinct`.  These are the local maxima of F:
F = max_T L_T with L_T(R) = sum_k v_{T_k}.R e_k linear in R, and F = L_T at R exactly where
T is a support triple.  If R is a local maximum of F and T its support triple there, then
L_T <= F near R with equality at R, so R is a local maximum of L_T on SO(3); a linear
function on SO(3) has no local maximum but its global one (the Procrustes critical points
U diag(+-1) V^T other than the maximiser are saddles or minima), so R = R_T and T is
self-supporting.  Conversely a self-supporting T whose support is unique at R_T has F = L_T
near R_T, so R_T is a (strict) local maximum; with ties at R_T it is kept as well (closure
semantics).  A triple with a repeated vertex (one vertex on two faces, a needle's tip) has
M of rank 1 and a whole circle of best frames, so it is never a strict local maximum: it is
left out of the alternatives (the constrained optimum itself may be one).  The same branch
and bound finds them, best first, without a lower-bound prune:
a box is closed by scoring all its candidate triples (any T with R_T in the box is among
them), and the search stops once the candidates found above the largest open bound already
give k distinct ones (the greedy choice over a complete prefix of the ranking is final).
"""

import heapq
import itertools
import math

import numpy as np

from . import limited_bounds as lb
from .boxes import root_boxes, ROOT_GRID, symmetry_group
from .enumeration import procrustes_value, triple_frame
from .solver import max_circumscribing_prism
from ..errors import InvalidParameterError
from ..hand import Candidate, ContactLimits, select_distinct, Solutions
from ..tolerances import REL_BOUND_ROUNDING, REL_LIMITED_GAP
from ..validation import as_point_array

__all__ = ['limited_prisms', 'MAX_BOXES']

_SIDE = 2.0 / math.sqrt(3.0)
#: Boxes evaluated at most by one search; past it the largest open bound is reported
#: (``upper_bound`` then shows a gap above ``REL_LIMITED_GAP``: seen only where the optimum
#: is degenerate, one vertex on two faces with both faces tied along an edge).
MAX_BOXES = 60000
#: A box whose candidate triples number at most this is closed by scoring them all.
_CLOSE_TRIPLES = 64
_BATCH = 16
#: Local solves one search runs at most.
_MAX_REFINE = 200
#: Largest hull whose pairwise distance table is kept (8 h^2 bytes).
_DIST_MAX = 3000


class _Context:
    """The hull, limits and incumbent of one search (all in the hull's units)."""

    def __init__(self, hull, limits):
        self.pts = hull
        self.radius = float(np.linalg.norm(hull, axis=1).max())
        self.limits = limits
        self.allowed = limits.above(hull)
        self.heights = limits.height(hull)
        self.span_active = limits.max_span < math.inf
        self.d3 = symmetry_group()
        self.abs_tol = 1e-12 * self.radius
        self.t_star = None
        self.best = None            # (value F, frame, triple)
        self.span_hit = math.inf    # least span of a real plane-feasible support triple
        self.fresh = False          # the incumbent is not the local solve's yet
        self.floor = None           # candidates below it may be dropped (optimum search)
        self.dist = None            # the hull's pairwise distances, when a span is set
        if self.span_active and len(hull) <= _DIST_MAX:
            self.dist = np.linalg.norm(hull[:, None] - hull[None], axis=-1)
        self.kernel = lb.kernel(self)

    def offer(self, value, frame, triple, polished=False):
        """Keep a real frame with a feasible support triple when it beats the incumbent."""
        if self.best is None or value > self.best[0]:
            self.best = (value, frame, np.asarray(triple))
            self.t_star = _tie_point(self, frame, triple)
            self.fresh = not polished


def _tie_point(ctx, frame, triple):
    """Return the meeting point of the faces at ``frame`` that knows the face ties."""
    dirs = lb.E3 @ frame.T
    verts = ctx.pts[triple]
    rows = []
    for k in range(3):
        proj = ctx.pts @ dirs[k]
        tied = np.nonzero((proj >= proj[triple[k]] - lb.REL_TIE * ctx.radius)
                          & (np.linalg.norm(ctx.pts - verts[k], axis=1) > ctx.abs_tol))[0]
        if len(tied) == 0:
            rows.append(None)
            continue
        normal = np.cross(dirs[k], ctx.pts[tied[0]] - verts[k])
        rows.append(normal[None] / np.linalg.norm(normal) if len(tied) == 1
                    else np.zeros((1, 3)))
    return lb.meeting_point(verts, dirs, rows)


def _children(box):
    half = 0.5 * box['half']
    for signs in itertools.product((-1.0, 1.0), repeat=3):
        yield box['centre'] + half * np.array(signs), half


def _roots(ctx):
    every = np.arange(len(ctx.pts))
    for centre in root_boxes()[0]:
        yield centre, math.pi / ROOT_GRID, (every, every, every)


def _look(ctx, box, closed):
    """Take the box's real lower bounds: its centre and its self-supporting triples."""
    sup = box['support']
    if (ctx.best is None or box['value'] > ctx.best[0]) and ctx.allowed[sup].all() \
            and ctx.limits.feasible(ctx.pts[sup][None])[0]:
        ctx.offer(box['value'], box['frame'], sup)
    if box['small'] and box['triple'] is not None:
        _self_supporting(ctx, box['triple'], closed)


def _self_supporting(ctx, triple, seen):
    """Return (P, frame) of the triple when it is self-supporting and feasible, else None."""
    key = tuple(sorted(triple.tolist() if isinstance(triple, np.ndarray) else triple))
    if key in seen:
        return seen[key]
    seen[key] = None
    if ctx.limits.feasible(ctx.pts[list(key)][None])[0]:
        frame = triple_frame(ctx.pts.T, np.array(key))
        if np.all(lb.support_gaps(ctx.pts, np.array(key), frame) <= lb.REL_TIE * ctx.radius):
            value = float(procrustes_value(*ctx.pts[list(key)]))
            seen[key] = (value, frame)
            ctx.offer(value, frame, np.array(key))
    return seen[key]


def _optimum(ctx):
    """Run the branch and bound for the constrained optimum; return (upper F, boxes)."""
    heap, count, seen, refined = [], itertools.count(), {}, set()
    lows = {'span_lo': math.inf, 'height_hi': -math.inf}
    pending = list(_roots(ctx))
    evaluated = 0
    while True:
        for centre, half, lists in pending:
            box = lb.evaluate(ctx, centre, half, lists)
            evaluated += 1
            if box is None:
                continue
            if ctx.span_active and box['sup_span'] < ctx.span_hit \
                    and ctx.allowed[box['support']].all():
                ctx.span_hit = box['sup_span']
            if box['bound'] == -np.inf:
                lows['span_lo'] = min(lows['span_lo'], box['span_lo'])
                lows['height_hi'] = max(lows['height_hi'], box['height_hi'])
                continue
            _look(ctx, box, seen)
            heapq.heappush(heap, (-box['bound'], next(count), box))
        _refine_top(ctx, heap, refined)
        floor = -math.inf if ctx.best is None else ctx.best[0] + REL_LIMITED_GAP * abs(
            ctx.best[0])
        ctx.floor = None if ctx.best is None else ctx.best[0]
        if heap and -heap[0][0] <= floor:
            heap = []
        if not heap or evaluated >= MAX_BOXES:
            break
        pending = []
        for _ in range(min(_BATCH, len(heap))):
            box = heapq.heappop(heap)[2]
            if box['bound'] > floor:
                pending += [(c, h, box['lists']) for c, h in _children(box)]
    upper = -heap[0][0] if heap else -math.inf
    if ctx.best is not None:
        upper = max(upper, ctx.best[0] * (1.0 + REL_LIMITED_GAP))
    return upper, evaluated, lows


def _refine_top(ctx, heap, refined):
    """
    Polish the incumbent's triple and the most promising boxes' triples by the local solve.

    The incumbent's from its frame, the best feasible candidate triples of the three boxes
    of largest bound (with short lists) from their centres.
    """
    starts = []
    if ctx.fresh:
        ctx.fresh = False
        starts.append((ctx.best[2], ctx.best[1], None, ('incumbent',)))
    for _, _, box in heapq.nsmallest(3, heap):
        if box['small'] and box['triple'] is not None:
            starts.append((box['triple'], box['frame'], box['lists'], ()))
    for triple, frame, lists, tag in starts:
        key = tuple(int(i) for i in triple) + tag
        if key in refined or len(refined) > _MAX_REFINE:
            continue
        refined.add(key)
        found = lb.refine(ctx, triple, frame, _competitors(ctx, frame, lists))
        if found is not None and ctx.limits.feasible(ctx.pts[triple][None])[0]:
            ctx.offer(found[0], found[1], triple, polished=True)


def _competitors(ctx, frame, lists):
    """Return the vertices (three index arrays) the local solve keeps the triple above."""
    if len(ctx.pts) <= 300:
        every = np.arange(len(ctx.pts))
        return [every] * 3
    proj = ctx.pts @ (lb.E3 @ frame.T).T
    near = [np.nonzero(proj[:, k] >= proj[:, k].max() - 0.2 * ctx.radius)[0] for k in range(3)]
    return near if lists is None else [np.union1d(a, b) for a, b in zip(near, lists)]


def _candidate(ctx, value, frame, triple, side=None):
    """Return the Candidate of a frame and its support triple (F ``value`` or ``side``)."""
    side = _SIDE * value if side is None else float(side)
    dirs = lb.E3 @ frame.T
    return Candidate(contacts=ctx.pts[np.asarray(triple)].copy(), normals=-dirs, size=side,
                     extra={'outer_side': side, 'prism_axis': frame[:, 2].copy(),
                            'frame': frame.copy()})


def _local_maxima(ctx, first, k, separation):
    """Return the k distinct candidates: ``first`` then the self-supporting triples."""
    heap, count, seen, found = [], itertools.count(), {}, []
    pending, evaluated = list(_roots(ctx)), 0
    ctx.floor = None                # no lower-bound prune: every local maximum counts
    while True:
        for centre, half, lists in pending:
            box = lb.evaluate(ctx, centre, half, lists)
            evaluated += 1
            if box is None or box['bound'] == -np.inf:
                continue
            lists = box['lists']
            if len(lists[0]) * len(lists[1]) * len(lists[2]) <= _CLOSE_TRIPLES \
                    or box['half'] < 1e-9:
                for triple in itertools.product(*(lst.tolist() for lst in lists)):
                    known = len(seen)
                    res = _self_supporting(ctx, triple, seen)
                    if res is not None and len(seen) > known and len(set(triple)) == 3:
                        found.append((tuple(sorted(triple)), res))
                continue
            heapq.heappush(heap, (-box['bound'], next(count), box))
        top = -heap[0][0] if heap else -math.inf
        ranked = sorted((v for v in found if v[1][0] >= top), key=lambda item: -item[1][0])
        cands = [first] + [_candidate(ctx, val, frame, key) for key, (val, frame) in ranked]
        chosen = select_distinct(cands, k, separation)
        if len(chosen) == k or not heap or evaluated >= MAX_BOXES:
            return chosen
        pending = []
        for _ in range(min(_BATCH, len(heap))):
            box = heapq.heappop(heap)[2]
            pending += [(c, h, box['lists']) for c, h in _children(box)]


def _reason(ctx, lows):
    """Return the one-line reason no prism meets the limits."""
    lim = ctx.limits
    if not np.any(ctx.allowed):
        return ('support_plane: no contact can be clear of the support plane: the highest '
                f'point is {-float(ctx.heights.max()):.6g} short of the clearance')
    if ctx.span_active and lows['span_lo'] < math.inf:
        plane = ' with contacts clear of the support plane' if lim.plane_normal is not None \
            else ''
        hit = f' (one spans {ctx.span_hit:.6g})' if ctx.span_hit < math.inf else ''
        return (f'max_span {lim.max_span:.6g} is below the smallest contact span of a '
                f'circumscribing prism{plane}, at least {lows["span_lo"]:.6g}{hit}')
    return ('support_plane: no circumscribing prism has all three contacts clear of the '
            f'support plane: its lowest contact is at least {-lows["height_hi"]:.6g} short')


def _check(hull, limits, k, separation):
    hull = as_point_array(hull, dims=(3,))
    if len(hull) < 4:
        raise InvalidParameterError(f'need at least 4 hull vertices, got {len(hull)}')
    if not isinstance(limits, ContactLimits):
        raise InvalidParameterError(f'limits must be a ContactLimits, got {limits!r}')
    if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or k < 1:
        raise InvalidParameterError(f'k must be an integer >= 1, got {k!r}')
    if not separation >= 0.0:
        raise InvalidParameterError(f'separation must be >= 0, got {separation!r}')
    return np.ascontiguousarray(hull, dtype=np.float64)


def limited_prisms(hull, limits, k=1, separation=0.0):
    """
    Return the k best distinct feasible circumscribing prisms of a solid (see the module).

    Parameters
    ----------
    hull : (h, 3) float array, input units, centred search frame
        Hull vertices (pairwise distinct, not coplanar).
    limits : ContactLimits
        The hand limits, in the same frame (``max_span``, the support plane).
    k : int
        Candidates asked for (>= 1).
    separation : float
        Distance, input units, that distinct candidates' contact sets differ by.

    Returns
    -------
    Solutions
        ``grasps`` best first (``size`` = outer side s_o, input units; ``normals`` the
        push directions -u_k; ``extra`` outer_side, prism_axis, frame), ``upper_bound`` a
        certified bound on the best feasible s_o, or no grasp and a one-line ``reason``.

    """
    hull = _check(hull, limits, k, separation)
    ctx = _Context(hull, limits)
    sol = max_circumscribing_prism(hull, distinct=True)
    if limits.feasible(hull[sol.contact_indices][None])[0]:
        first = _candidate(ctx, None, np.array(sol.frame), sol.contact_indices,
                           side=sol.outer_side)
        upper = sol.upper_bound
    else:
        upper_f, _, lows = _optimum(ctx)
        if ctx.best is None:
            return Solutions((), reason=_reason(ctx, lows), upper_bound=None)
        first = _candidate(ctx, *ctx.best)
        upper = _SIDE * upper_f * (1.0 + REL_BOUND_ROUNDING)
    if k == 1:
        return Solutions((first,), upper_bound=float(max(upper, first.size)))
    chosen = _local_maxima(ctx, first, k, separation)
    return Solutions(tuple(chosen), upper_bound=float(max(upper, first.size)))
