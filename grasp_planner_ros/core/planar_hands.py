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
Planar grasps under hand limits, with ranked distinct alternatives (issue 15).

Both searches reuse the piecewise structure of :mod:`.planar` and apply the limits inside it:
on one piece the contacts are fixed, so a limit is a constant predicate per piece.

**Two fingers** (:func:`best_chords`).  With rounded fingertips both fingers push along one
line exactly when the chord is a *double normal* of the hull: its direction lies in the
normal cones of both contacts.  The width w(theta) = h(u) + h(-u) has pieces (a fixed
antipodal pair of vertices) between the edge normal angles mod pi, and its derivative jumps
up at every break by the lengths of the edges there.  So the double normals are exactly

* the interior maxima of the pieces: two vertices whose normal cones contain the chord
  (strictly: a chord normal to an edge at one end is counted as the next kind);
* the breaks where the derivative changes sign (a local minimum): a vertex and an edge it
  projects onto (the foot in the closed edge), or two antiparallel edges that overlap.  For
  overlapping edges the contacts are the MIDDLE of the overlap: every chord across it is a
  double normal of the same length, and the middle keeps the most margin to the overlap's
  ends (position error of the hand along the edges).

Cuts of the pieces closer than ``ANGLE_TOL`` are one break (antiparallel edges up to
rounding; the overlap is then taken across the summed normal).  The candidates are the double
normals whose length is in ``[min_opening, max_opening]`` and whose contacts are both above
the support plane, ranked by length (longest first: equal Q1, larger Q2 = mu d / 2).

**Three fingers** (:func:`best_triangles`).  The triameter t(theta) has pieces with a fixed
support triple between the edge normal angles mod 2 pi / 3 (cuts closer than ``ANGLE_TOL``
again one break, so a triple that supports at one angle only is not a piece); a piece is
feasible when its triple meets ``max_span`` and the plane.  The candidates are exactly the
local maxima of t restricted to the union F of the feasible (closed) pieces: a piece's
interior maximum, and an end of a component of F where t decreases into F.  The kinks of t
are convex (its derivative jumps up by the edge lengths), so an end shared by two feasible
pieces is never a local maximum, except by rounding; it is then listed once, from the piece
before it.  They are ranked by outer side s_o, recomputed from the contacts; theta is
reported in [0, 2 pi / 3).

Ties in size keep the order of the pieces.  Both lists are made distinct with
:func:`.hand.select_distinct`; a vectorised pre-filter only withholds candidates it would
reject (nearer than the separation to one it kept).  Everything is vectorised over the O(h)
pieces; the super-linear steps are sorts (of the edge angles, and of the candidates by size,
partial when few are asked for).
"""

import numpy as np

from .hand import Candidate, contact_distance, select_distinct, Solutions, triangle_span
from .planar import (_best_pieces, _PIECE_CHUNK, _Support, SIDE_PER_SUPPORT,
                     TWO_PI_3)
from .tolerances import ANGLE_TOL, REL_BOUND_ROUNDING

__all__ = ['double_normals_2d', 'best_chords', 'best_triangles']

#: Directions of the three sides of an equilateral triangle, relative to the first (radians).
_OFFSETS = np.array([0.0, TWO_PI_3, 2.0 * TWO_PI_3])
_OFFSETS.setflags(write=False)

#: omega^k = exp(2 pi i k / 3): the triameter on a piece is Re(exp(i theta) sum conj(z_k) w^k).
_OMEGA = np.exp(1j * _OFFSETS)
_OMEGA.setflags(write=False)


def double_normals_2d(hull):
    """
    Return every double normal of a convex polygon, each once.

    Parameters
    ----------
    hull : (h, 2) float array
        Counter-clockwise hull vertices, as from :func:`.planar.convex_hull_2d`, any units.

    Returns
    -------
    lengths : (m,) float array
        Chord lengths, input units; the largest is the diameter.
    contacts : (m, 2, 2) float array
        End points of each chord (input frame): ``contacts[:, 0]`` on the side the width's
        direction u points to, ``contacts[:, 1]`` on the opposite side; first those at breaks
        of the width (vertex-edge, edge-edge), then the vertex pairs, each in the order of
        u's angle over half a turn.

    """
    hull = np.asarray(hull, dtype=np.float64)
    support = _Support(hull)
    lo, hi = _merged_pieces(support.phi, np.pi)
    mids = 0.5 * (lo + hi)
    # (np.take: numpy's fancy indexing of rows is several times slower.)
    qa = np.take(hull, support.index(mids), axis=0)           # (P, 2) support of u
    qb = np.take(hull, support.index(mids + np.pi), axis=0)   # ... and of -u
    # Break g comes before piece g: the u side moves pa -> qa, the -u side pb -> qb.
    # Piece P - 1 seen half a turn later (before piece 0) has its pair swapped.
    pa = np.concatenate([qb[-1:], qa[:-1]])
    pb = np.concatenate([qa[-1:], qb[:-1]])
    # The break's tangent t (u turned a quarter turn counter-clockwise): the u side's edge
    # runs along +t and the -u side's along -t, so t is the direction of their difference.
    t = (qa - pa) - (qb - pb)
    t /= np.sqrt(t[:, 0] ** 2 + t[:, 1] ** 2)[:, None]
    # w'(break-) = (pa - pb).t and w'(break+) = (qa - qb).t: the same numbers decide both
    # kinds, so no double normal is counted twice or lost to rounding.
    left = _dot(pa - pb, t)
    right = _dot(qa - qb, t)
    brk = np.flatnonzero((left <= 0.0) & (right >= 0.0))
    vv = np.flatnonzero((right > 0.0) & (np.roll(left, -1) < 0.0))
    ends = np.take(qa, vv, axis=0), np.take(qb, vv, axis=0)
    pa, qa, pb, qb, t = (np.take(x, brk, axis=0) for x in (pa, qa, pb, qb, t))
    spa, sqa, spb, sqb = _dot(pa, t), _dot(qa, t), _dot(pb, t), _dot(qb, t)
    middle = 0.5 * (np.maximum(spa, sqb) + np.minimum(sqa, spb))
    contacts = np.empty((len(brk) + len(vv), 2, 2))
    contacts[:len(brk), 0] = pa + (qa - pa) * _fraction(middle - spa, sqa - spa)[:, None]
    contacts[:len(brk), 1] = pb + (qb - pb) * _fraction(spb - middle, spb - sqb)[:, None]
    contacts[len(brk):, 0], contacts[len(brk):, 1] = ends
    d = contacts[:, 0] - contacts[:, 1]
    return np.sqrt(d[:, 0] ** 2 + d[:, 1] ** 2), contacts


def _dot(a, b):
    """Row-wise dot products of (n, 2) arrays."""
    return a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1]


def _merged_pieces(phi, period):
    """
    Start and end angles (P,) of the pieces of a period cut at phi mod period.

    Cuts closer than ``ANGLE_TOL`` are one break (antiparallel edges, edges a third of a turn
    apart, up to rounding): a piece runs from the last cut of a cluster to the first of the
    next, so no piece is a sliver of rounding whose triple mixes two breaks.
    """
    cuts = np.sort(np.mod(phi, period))
    gaps = np.diff(np.append(cuts, cuts[0] + period))     # gap after each cut
    first = (int(np.argmax(gaps)) + 1) % len(cuts)         # start after the widest gap
    cuts, gaps = np.roll(cuts, -first), np.roll(gaps, -first)
    cuts[len(cuts) - first:] += period
    wide = gaps > ANGLE_TOL
    return cuts[wide], cuts[wide] + gaps[wide]


def _fraction(num, den):
    """Return num / den clipped to [0, 1], and 0 where den is 0 (a side that stays)."""
    out = np.zeros_like(num)
    np.divide(num, den, out=out, where=den > 0.0)
    return np.clip(out, 0.0, 1.0)


def best_chords(hull, limits, k, separation):
    """
    Return the k best distinct feasible two-finger (double-normal) grasps.

    Parameters
    ----------
    hull : (h, 2) float array
        Counter-clockwise centred hull vertices, input units.
    limits : ContactLimits
        Limits in the hull's frame (opening range, support plane).
    k : int
        Number of grasps asked for, >= 1.
    separation : float
        Smallest contact-set distance between two returned grasps, input units.

    Returns
    -------
    Solutions
        Candidates ranked by chord length (``size``), finger 0 pushing along
        (c1 - c0) / |c1 - c0|; or no grasp and the reason.

    """
    lengths, contacts = double_normals_2d(hull)
    in_range = limits.chord_ok(lengths)
    above = np.all(limits.above(contacts), axis=1)
    ok = np.flatnonzero(in_range & above)
    if ok.size == 0:
        return Solutions((), reason=_chord_reason(lengths, contacts, limits, in_range, above))
    grasps = _select(lengths[ok], np.take(contacts, ok, axis=0), lambda i: _chord_candidate(
        contacts[ok[i]], lengths[ok[i]]), k, separation)
    return Solutions(grasps, upper_bound=grasps[0].size)


def _chord_candidate(contacts, length):
    push = (contacts[1] - contacts[0]) / length
    return Candidate(contacts=contacts.copy(), normals=np.array([push, -push]),
                     size=float(length), extra={})


def _chord_reason(lengths, contacts, limits, in_range, above):
    """One line naming the binding limit of an empty chord list and the nearest value."""
    if in_range.any():
        return _plane_reason('double normal in the opening range', contacts[in_range], limits)
    if not above.any():
        return _plane_reason('double normal', contacts, limits,
                             'none is in the opening range either')
    where = '' if limits.plane_normal is None else ' above the support plane'
    usable = lengths[above]
    low, high = limits.min_opening, limits.max_opening
    if high < usable.min():
        return (f'max_opening {high:.6g} is below the shortest double normal{where}, '
                f'{usable.min():.6g}')
    if low > usable.max():
        return (f'min_opening {low:.6g} is above the longest double normal{where}, '
                f'{usable.max():.6g}')
    below, over = usable[usable < low].max(), usable[usable > high].min()
    return (f'no double normal{where} lies in the opening range (min_opening {low:.6g}, '
            f'max_opening {high:.6g}): the nearest are {below:.6g} and {over:.6g}')


def _plane_reason(what, contacts, limits, also=None):
    """
    Reason when the plane excludes every *contacts* (m, k, d) set.

    Without *also* (a second limit that fails too), lowering the clearance by the shortfall
    makes the best set feasible.
    """
    lowest = np.min(limits.height(contacts), axis=1)
    short = -float(np.max(lowest))
    head = (f'support_plane and clearance exclude every {what}: the best has a contact '
            f'{short:.6g} short of the clearance')
    if also is None:
        return f'{head} (clearance {short:.6g} smaller would do)'
    return f'{head}; {also}'


def best_triangles(hull, limits, k, separation):
    """
    Return the k best distinct feasible three-finger (equilateral) grasps.

    Parameters
    ----------
    hull : (h, 2) float array
        Counter-clockwise centred hull vertices, input units.
    limits : ContactLimits
        Limits in the hull's frame (``max_span``, support plane).
    k : int
        Number of grasps asked for, >= 1.
    separation : float
        Smallest contact-set distance between two returned grasps, input units.

    Returns
    -------
    Solutions
        Candidates (local maxima of the triameter on the feasible pieces) ranked by outer
        side s_o (``size``); contacts hull[triple], normals the push directions -u_k,
        ``extra`` with ``outer_side`` and ``theta`` (angle of u_0, radians, in
        [0, 2 pi / 3)).  Or no grasp and the reason.

    """
    hull = np.asarray(hull, dtype=np.float64)
    value, theta, idx, ok, lo, hi = _triangle_pieces(hull, limits)
    if not ok.any():
        return Solutions((), reason=_triangle_reason(np.take(hull, idx, axis=0), limits))
    # A piece's maximum (closed form) is inside it, then a local maximum of t on F, or at
    # the end t rises to: a local maximum on F when the neighbour there is infeasible (an
    # end of F), or when that feasible neighbour falls from the same end (rounding only:
    # the kinks are convex), then listed once, from the piece before.
    at_lo, at_hi = theta == lo, theta == hi
    piece = np.flatnonzero(ok & (
        ~at_lo & ~at_hi
        | at_hi & (~np.roll(ok, -1) | np.roll(at_lo, -1))
        | at_lo & ~np.roll(ok, 1)))
    if piece.size == 0:     # only rounding can hide the best feasible piece's maximum
        piece = np.array([np.argmax(np.where(ok, value, -np.inf))])
    angle = theta[piece]
    # Report theta in [0, 2 pi / 3): a third of a turn less moves contact k to side k + 1.
    turns = np.floor(angle / TWO_PI_3)
    angle = angle - turns * TWO_PI_3
    cols = (np.arange(3)[None, :] - turns.astype(int)[:, None]) % 3
    pts = np.take(hull, np.take_along_axis(idx[piece], cols, axis=1), axis=0)
    angles = angle[:, None] + _OFFSETS[None, :]
    u = np.stack([np.cos(angles), np.sin(angles)], axis=-1)        # (c, 3, 2)
    # The side from the chosen contacts in the chosen frame (as planar, no cancellation).
    side = SIDE_PER_SUPPORT * np.einsum('ijk,ijk->i', pts, u)
    grasps = _select(side, pts, lambda i: Candidate(
        contacts=pts[i], normals=-u[i], size=float(side[i]),
        extra={'outer_side': float(side[i]), 'theta': float(angle[i])}), k, separation)
    return Solutions(grasps, upper_bound=grasps[0].size)


def _select(sizes, contacts, build, k, separation):
    """
    Return :func:`.hand.select_distinct` of the candidates ranked by *sizes*, built lazily.

    *sizes* (m,) rank the candidates (largest first, ties in index order), *contacts*
    (m, f, d) are their contact sets and ``build(i)`` makes candidate i.  A candidate is
    neither built nor offered when its contact set is nearer than *separation* (with a
    rounding margin) to that of one select_distinct has kept, which it would reject.
    """
    return select_distinct(_offered(sizes, contacts, build, k, separation), k, separation)


def _offered(sizes, contacts, build, k, separation):
    """Candidates in rank order, less those within separation of one already kept."""
    kept = []        # contact sets select_distinct keeps: the same test on the same sequence
    for chunk in _ranked_chunks(sizes, 8 * k):
        sets = np.take(contacts, chunk, axis=0)
        alive = np.ones(len(chunk), dtype=bool)      # not certainly near a kept one
        clear = np.ones(len(chunk), dtype=bool)      # certainly far from every kept one
        for other in kept:
            _mark(sets, other, separation, alive, clear)
        for pos in np.flatnonzero(alive):
            if not alive[pos]:
                continue
            cand = build(chunk[pos])
            yield cand
            if clear[pos] or all(contact_distance(cand.contacts, other) >= separation
                                 for other in kept):
                kept.append(cand.contacts)
                if len(kept) == k:
                    return
                _mark(sets, cand.contacts, separation, alive, clear)


def _ranked_chunks(sizes, first):
    """Yield the indices of *sizes* largest first (stable) in blocks, the first the top *first*."""
    n = len(sizes)
    if n > 2 * first:
        kth = np.partition(sizes, n - first)[n - first]
        top = np.flatnonzero(sizes >= kth)        # all ties of the first-th largest too
        top = top[np.argsort(-sizes[top], kind='stable')]
        yield top
        order = np.argsort(-sizes, kind='stable')[len(top):]   # only if more are wanted
    else:
        order = np.argsort(-sizes, kind='stable')
    for start in range(0, len(order), _PIECE_CHUNK):
        yield order[start:start + _PIECE_CHUNK]


def _mark(sets, other, separation, alive, clear):
    """
    Update the masks of contact sets (n, f, d) with their distance to *other* (f, d).

    The Hausdorff distance as :func:`.hand.contact_distance`, vectorised: *alive* drops the
    sets certainly nearer than separation, *clear* those not certainly at least that far.
    """
    if separation <= 0.0:
        return
    d = np.linalg.norm(sets[:, :, None, :] - other[None, None, :, :], axis=-1)   # (n, f, f)
    dist = np.maximum(d.min(axis=2).max(axis=1), d.min(axis=1).max(axis=1))
    alive &= dist >= separation * (1.0 - REL_BOUND_ROUNDING)
    clear &= dist >= separation * (1.0 + REL_BOUND_ROUNDING)


def _triangle_pieces(hull, limits):
    """
    Per triameter piece: its maximum and angle, its triple, feasibility, start and end.

    The maximum is :func:`.planar._best_pieces`'s closed form; chunks bound the
    temporaries' memory.
    """
    support = _Support(hull)
    lo, hi = _merged_pieces(support.phi, TWO_PI_3)
    parts = []
    for start in range(0, len(lo), _PIECE_CHUNK):
        plo, phi_ = lo[start:start + _PIECE_CHUNK], hi[start:start + _PIECE_CHUNK]
        value, theta, idx = _best_pieces(hull, support, plo, phi_, _OFFSETS, _OMEGA)
        ok = (limits.feasible(np.take(hull, idx, axis=0)) if limits.active
              else np.ones(len(plo), dtype=bool))
        parts.append((value, theta, idx, ok))
    return [np.concatenate(col) for col in zip(*parts)] + [lo, hi]


def _triangle_reason(triples, limits):
    """One line naming the binding limit when no support triple (p, 3, 2) is feasible."""
    above = np.all(limits.above(triples), axis=1)
    spans = triangle_span(triples)
    fits = limits.span_ok(spans)
    if fits.any():
        return _plane_reason('support triple within max_span', triples[fits], limits)
    if not above.any():
        return _plane_reason('support triple', triples, limits,
                             'none is within max_span either')
    where = '' if limits.plane_normal is None else ' above the support plane'
    return (f'max_span {limits.max_span:.6g} is below the shortest span of a support '
            f'triple{where}, {float(np.min(spans[above])):.6g}')
