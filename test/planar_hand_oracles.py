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
Brute-force oracles for the planar searches under hand limits.

They share no code with :mod:`grasp_planner_ros.core.planar_hands` or the planar solvers:

* double normals from the definitions, over all vertex pairs (normal-cone test), all
  vertex-edge pairs (foot in the edge) and all antiparallel edge pairs (overlap, middle);
* the best equilateral grasp over a dense set of angles plus every break angle, with the
  support triple found by argmax of the projections;
* the same over all vertex triples, each maximised in closed form over the angle interval
  (intersection of three normal cones) on which it is the support triple;
* the local maxima of the triameter restricted to the feasible angles, checked numerically
  on either side of each piece's maximum.

A limit is given as a plain dict ``lim`` with keys ``min_opening``, ``max_opening``,
``max_span``, ``normal`` ((2,) or None), ``offset`` and ``slack``.
"""

import numpy as np

__all__ = ['double_normals_oracle', 'chord_list_oracle', 'greedy_distinct', 'hausdorff',
           'triangle_by_angles', 'triangle_by_triples', 'triangle_local_maxima',
           'support_triples', 'heights', 'triangle_ok', 'chord_ok', 'edge_angles']

_TWO_PI = 2.0 * np.pi
_THIRD = _TWO_PI / 3.0
_SIDE = 2.0 / np.sqrt(3.0)
_OFF = np.array([0.0, _THIRD, 2.0 * _THIRD])

#: Support intervals up to this long (radians) are single angles up to rounding.
_SLIVER = 1e-9


def _edges(hull):
    nxt = np.roll(hull, -1, axis=0)
    e = nxt - hull
    n = np.column_stack([e[:, 1], -e[:, 0]]) / np.linalg.norm(e, axis=1)[:, None]
    return e, n


def edge_angles(hull):
    """Outward normal angle of every edge i -> i + 1, in [0, 2 pi)."""
    _, n = _edges(hull)
    return np.mod(np.arctan2(n[:, 1], n[:, 0]), _TWO_PI)


def double_normals_oracle(hull, tol=1e-9):
    """
    Every double normal by its definition: (lengths (m,), contacts (m, 2, 2)).

    Vertex pairs: the chord strictly inside both normal cones.  Vertex-edge: the vertex is
    the farthest from the edge's line and its foot is in the closed edge (skipped when an
    edge at the vertex is antiparallel to it).  Antiparallel edges (``tol`` on the sine of
    their angle): their projections overlap, contacts at the middle of the overlap.
    """
    v = np.asarray(hull, dtype=np.float64)
    h = len(v)
    e, n = _edges(v)
    unit = e / np.linalg.norm(e, axis=1)[:, None]
    anti = (np.abs(unit[:, None, 0] * unit[None, :, 1] - unit[:, None, 1] * unit[None, :, 0])
            <= tol) & (unit @ unit.T < 0.0)
    out = []
    for i in range(h):
        for j in range(i + 1, h):
            if anti[i, j]:
                t = unit[i]
                lo = max(v[i] @ t, v[(j + 1) % h] @ t)
                hi = min(v[(i + 1) % h] @ t, v[j] @ t)
                if lo <= hi:
                    m = 0.5 * (lo + hi)
                    ca = v[i] + t * (m - v[i] @ t)
                    cb = v[j] + t * (m - v[j] @ t)
                    out.append((ca, cb))
    for i in range(h):           # edge i, vertex j
        for j in range(h):
            if j in (i, (i + 1) % h) or anti[i, j] or anti[i, (j - 1) % h]:
                continue
            far = -n[i]
            if (v[j] - v[(j - 1) % h]) @ far < 0.0 or (v[j] - v[(j + 1) % h]) @ far < 0.0:
                continue
            s = (v[j] - v[i]) @ e[i] / (e[i] @ e[i])
            if -tol <= s <= 1.0 + tol:
                out.append((v[i] + np.clip(s, 0.0, 1.0) * e[i], v[j].copy()))
    for i in range(h):
        for j in range(i + 1, h):
            c = v[i] - v[j]
            lc = np.linalg.norm(c)
            tests = [c @ (v[i] - v[(i - 1) % h]) / np.linalg.norm(v[i] - v[(i - 1) % h]),
                     c @ (v[i] - v[(i + 1) % h]) / np.linalg.norm(v[i] - v[(i + 1) % h]),
                     -c @ (v[j] - v[(j - 1) % h]) / np.linalg.norm(v[j] - v[(j - 1) % h]),
                     -c @ (v[j] - v[(j + 1) % h]) / np.linalg.norm(v[j] - v[(j + 1) % h])]
            if min(tests) > tol * lc:
                out.append((v[i].copy(), v[j].copy()))
    contacts = np.array(out).reshape(-1, 2, 2)
    return np.linalg.norm(contacts[:, 0] - contacts[:, 1], axis=1), contacts


def heights(points, lim):
    """Signed height n . p + offset of (..., 2) points (inf without a plane)."""
    p = np.asarray(points, dtype=np.float64)
    if lim['normal'] is None:
        return np.full(p.shape[:-1], np.inf)
    return p @ np.asarray(lim['normal']) + lim['offset']


def _above(points, lim):
    if lim['normal'] is None:
        return np.ones(np.asarray(points).shape[:-1], dtype=bool)
    scale = np.linalg.norm(lim['normal'])
    return heights(points, lim) >= -lim['slack'] * scale


def chord_ok(lengths, lim):
    """Opening-range mask of chord lengths."""
    return ((lengths >= lim['min_opening'] - lim['slack'])
            & (lengths <= lim['max_opening'] + lim['slack']))


def chord_list_oracle(hull, lim):
    """Feasible double normals, longest first: (lengths (m,), contacts (m, 2, 2))."""
    lengths, contacts = double_normals_oracle(hull)
    keep = chord_ok(lengths, lim) & np.all(_above(contacts, lim), axis=1)
    order = np.argsort(-lengths[keep], kind='stable')
    return lengths[keep][order], contacts[keep][order]


def hausdorff(a, b):
    """Hausdorff distance between two finite point sets (k, 2)."""
    best = 0.0
    for p, q in ((a, b), (b, a)):
        for x in p:
            best = max(best, min(float(np.hypot(*(x - y))) for y in q))
    return best


def greedy_distinct(contact_sets, k, sep):
    """Return the indices of the first k sets (in order) pairwise >= sep apart, greedily."""
    kept = []
    for i, c in enumerate(contact_sets):
        if all(hausdorff(c, contact_sets[j]) >= sep for j in kept):
            kept.append(i)
            if len(kept) == k:
                break
    return kept


def triangle_ok(points, lim):
    """Feasibility of contact triples (..., 3, 2): span and plane."""
    p = np.asarray(points, dtype=np.float64)
    span = np.zeros(p.shape[:-2])
    for a in range(3):
        for b in range(a + 1, 3):
            span = np.maximum(span, np.linalg.norm(p[..., a, :] - p[..., b, :], axis=-1))
    return (span <= lim['max_span'] + lim['slack']) & np.all(_above(p, lim), axis=-1)


def _side(hull_triple, theta):
    """Outer side of the equilateral frame theta on the contacts (..., 3, 2)."""
    ang = np.asarray(theta)[..., None] + _OFF
    u = np.stack([np.cos(ang), np.sin(ang)], axis=-1)
    return _SIDE * np.sum(hull_triple * u, axis=(-1, -2))


def _argmax_triple(v, theta):
    ang = np.asarray(theta, dtype=np.float64)[:, None] + _OFF
    idx = np.empty(ang.shape, dtype=int)
    for k in range(3):
        idx[:, k] = np.argmax(np.cos(ang[:, k])[:, None] * v[None, :, 0]
                              + np.sin(ang[:, k])[:, None] * v[None, :, 1], axis=1)
    return idx


def triangle_by_angles(hull, lim, samples=200000, chunk=20000):
    """
    Best feasible outer side over a dense grid of angles plus every break angle.

    At a break both neighbouring support triples (found at break -+ 1e-9) are scored at the
    break itself.  Returns (best side, -inf when none is feasible).
    """
    v = np.asarray(hull, dtype=np.float64)
    breaks = np.mod(edge_angles(v), _THIRD)
    grid = np.linspace(0.0, _THIRD, samples, endpoint=False)
    best = -np.inf
    for thetas in [grid[i:i + chunk] for i in range(0, samples, chunk)] + [breaks]:
        for shift in ((0.0,) if thetas is not breaks else (-1e-9, 1e-9)):
            idx = _argmax_triple(v, thetas + shift)
            pts = v[idx]
            side = _side(pts, thetas)
            ok = triangle_ok(pts, lim)
            if ok.any():
                best = max(best, float(side[ok].max()))
    return best


def _arc_meet(s1, l1, s2, l2):
    """Intersection of arcs [s, s + l] (each shorter than pi): (start, length, nonempty)."""
    d = np.mod(s2 - s1, _TWO_PI)
    d2 = np.mod(s1 - s2, _TWO_PI)
    first = d <= l1
    second = ~first & (d2 <= l2)
    start = np.where(first, s2, s1)
    length = np.where(first, np.minimum(l2, l1 - d), np.minimum(l1, l2 - d2))
    return start, length, first | second


def support_triples(hull):
    """
    Every ordered vertex triple with the angle interval on which it is the support triple.

    Vertex i supports direction u at angle alpha iff alpha is in its normal cone, the arc
    from the normal of edge i - 1 to that of edge i.  Returns (triples (m, 3), start (m,),
    length (m,)) of the intervals longer than 1e-9 rad (a triple supporting at one angle
    only, where breaks of two sides coincide, is not a piece), theta in
    [start, start + length].
    """
    v = np.asarray(hull, dtype=np.float64)
    h = len(v)
    phi = edge_angles(v)
    cone_s = np.roll(phi, 1)
    cone_l = np.mod(phi - cone_s, _TWO_PI)
    grid = np.meshgrid(np.arange(h), np.arange(h), np.arange(h), indexing='ij')
    i, j, k = (g.reshape(-1) for g in grid)
    s, ln, ok = _arc_meet(cone_s[i], cone_l[i], cone_s[j] - _THIRD, cone_l[j])
    s, ln, ok2 = _arc_meet(s, ln, cone_s[k] - 2.0 * _THIRD, cone_l[k])
    keep = ok & ok2 & (ln > _SLIVER)
    return np.column_stack([i, j, k])[keep], s[keep], ln[keep]


def _closed_form(pts, start, length):
    """Max over theta in [start, start + length] of the outer side: (value, theta)."""
    c, sn = np.cos(_OFF), np.sin(_OFF)
    a = np.sum(pts[..., 0] * c + pts[..., 1] * sn, axis=-1)
    b = np.sum(-pts[..., 0] * sn + pts[..., 1] * c, axis=-1)
    peak = np.arctan2(b, a)
    inside = np.mod(peak - start, _TWO_PI) <= length
    end = start + length
    v0, v1 = _side(pts, start), _side(pts, end)
    theta = np.where(inside, peak, np.where(v0 >= v1, start, end))
    return _side(pts, theta), theta


def triangle_by_triples(hull, lim):
    """Best feasible outer side over all support triples, closed form (-inf if none)."""
    v = np.asarray(hull, dtype=np.float64)
    triples, start, length = support_triples(v)
    pts = v[triples]
    ok = triangle_ok(pts, lim)
    if not ok.any():
        return -np.inf
    value, _ = _closed_form(pts[ok], start[ok], length[ok])
    return float(value.max())


def _lex_le(a, b):
    """Row-wise a <= b in lexicographic order for (m, 3) int arrays."""
    out = np.ones(len(a), dtype=bool)
    decided = np.zeros(len(a), dtype=bool)
    for c in range(a.shape[1]):
        less, more = a[:, c] < b[:, c], a[:, c] > b[:, c]
        out[~decided & more] = False
        decided |= less | more
    return out


def _triameter(v, theta):
    ang = np.asarray(theta)[..., None] + _OFF
    sup = [np.max(np.cos(ang[..., k])[..., None] * v[:, 0] + np.sin(ang[..., k])[..., None]
                  * v[:, 1], axis=-1) for k in range(3)]
    return _SIDE * (sup[0] + sup[1] + sup[2])


def triangle_local_maxima(hull, lim, eps=1e-6, rel=1e-14):
    """
    Local maxima of the triameter restricted to the feasible angles, best first.

    Each support interval of positive length whose triple is feasible contributes its
    closed-form maximum, kept when no feasible angle eps to either side is higher (the
    triple there found by argmax).  Returns a list of (side, theta mod 2 pi / 3, contacts).
    """
    v = np.asarray(hull, dtype=np.float64)
    triples, start, length = support_triples(v)
    # A piece appears as (i, j, k), (j, k, i) and (k, i, j) a third of a turn apart: keep
    # the lexicographically smallest rotation.
    rot1, rot2 = np.roll(triples, -1, axis=1), np.roll(triples, -2, axis=1)
    first = [_lex_le(triples, r) for r in (rot1, rot2)]
    keep = first[0] & first[1] & triangle_ok(v[triples], lim)
    out = []
    for tri, s, ln in zip(triples[keep], start[keep], length[keep]):
        value, theta = _closed_form(v[tri], s, ln)
        local = True
        for side in (-eps, eps):
            nb = _argmax_triple(v, np.array([theta + side]))[0]
            if triangle_ok(v[nb], lim) and _triameter(v, theta + side) > value * (1 + rel):
                local = False
        if local:
            out.append((float(value), float(np.mod(theta, _THIRD)), v[tri]))
    out.sort(key=lambda r: -r[0])
    return out
