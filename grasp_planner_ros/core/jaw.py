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
Exact double normals of a convex polytope, and the parallel-jaw grasps they give.

A double normal is a chord p q with u = (p - q) / |p - q| in the normal cone N(p) and -u in
N(q): both jaws push along one line, and its length is the width in direction u.  Each one
lies in a pair of features (F, G) with u in N(F) and -u in N(G), and is one of

- ``vertex-vertex``: u along v - w;
- ``vertex-edge``: the foot of the vertex on the edge (u perpendicular to the edge);
- ``vertex-face``: the foot of the vertex inside the face (u the face normal);
- ``edge-edge``: the common perpendicular, its feet inside both edges (crossing arcs);

or a family of parallel chords, of which this module reports one, *the middle*:

- ``edge-face`` (an edge parallel to a face): the middle of the overlap of the edge's
  projection onto the face with the face;
- ``parallel edge-edge``: the middle of the overlap of the two edges along their direction;
- ``face-face`` (anti-parallel faces): the area centroid of the overlap of one face with the
  other's projection, when that overlap has positive area (else an edge-face middle covers
  it).

Cones are closed (to ``REL_JAW_TIE``), so a family's end chords (its vertices and crossings)
are double normals too and are reported with their own kinds.  A chord found from several
feature pairs is reported once, with the kind of lowest index in :data:`KIND_NAMES`.

Algorithm (:mod:`._jaw`): the antipodal pairs are the cells of the overlay of the normal
fan with its reflection.  The kernel finds each face's antipodal support set by a descent on
the hull graph started from the last face's answer, and follows each edge's arc across the
reflected fan (a lower envelope walk), proposing O(h + k) feature pairs (k the crossings);
this module builds each pair's chord in closed form and keeps those whose end points pass
the closed normal-cone tests (a vertex is maximal along u against its neighbours).

Parallel-jaw candidates (:func:`best_jaws`): the ranked list is *every* double normal whose
length lies in the opening range and both of whose contacts are on the allowed side of the
support plane, longest first; the k returned are the first distinct ones of it
(:func:`.hand.select_distinct`).  The limits are a predicate on each double normal of the
exact enumeration; nothing is pruned by a bound.
"""

from dataclasses import dataclass
import math

import numpy as np
from scipy.spatial import cKDTree, ConvexHull, QhullError

from . import _jaw
from .errors import DegenerateShapeError, InvalidParameterError
from .hand import Candidate, select_distinct, Solutions
from .tolerances import ANGLE_TOL, REL_DEGENERATE, REL_JAW_SAME, REL_JAW_TIE
from .validation import as_point_array

__all__ = ['DoubleNormals', 'KIND_NAMES', 'double_normals_3d', 'best_jaws',
           'VERTEX_VERTEX', 'VERTEX_EDGE', 'VERTEX_FACE', 'EDGE_EDGE', 'EDGE_FACE',
           'PARALLEL_EDGE_EDGE', 'FACE_FACE']

#: Names of the kinds, indexed by the small ints of :attr:`DoubleNormals.kinds`.
KIND_NAMES = ('vertex-vertex', 'vertex-edge', 'vertex-face', 'edge-edge', 'edge-face',
              'parallel edge-edge', 'face-face')
(VERTEX_VERTEX, VERTEX_EDGE, VERTEX_FACE, EDGE_EDGE, EDGE_FACE, PARALLEL_EDGE_EDGE,
 FACE_FACE) = range(7)


@dataclass(frozen=True)
class DoubleNormals:
    """
    Every double normal of a convex polytope, longest first.

    Attributes
    ----------
    lengths : (m,) float array
        Chord lengths, input units (each the width of the polytope along its chord).
    contacts : (m, 2, 3) float array
        End points p, q, input frame: p is maximal along u = (p - q) / |p - q|.
    kinds : (m,) int array
        Indices into :data:`KIND_NAMES`.

    """

    lengths: np.ndarray
    contacts: np.ndarray
    kinds: np.ndarray


@dataclass(frozen=True)
class _Polytope:
    """Hull structure: vertices, graph (CSR), faces (normals, offsets, ccw boundary CSR)."""

    v: np.ndarray          # (h, 3)
    tol: float             # REL_JAW_TIE times the radius
    radius: float
    nstart: np.ndarray     # (h + 1,)
    nbr: np.ndarray        # (2 E,)
    nedge: np.ndarray      # (2 E,)
    edges: np.ndarray      # (E, 2)
    efaces: np.ndarray     # (E, 2)
    fn: np.ndarray         # (F, 3) unit outward normals
    fc: np.ndarray         # (F,) offsets: fn . x = fc on the face
    fstart: np.ndarray     # (F + 1,) runs of directed boundary edges, ccw about fn
    fa: np.ndarray
    fb: np.ndarray


def double_normals_3d(hull):
    """
    Enumerate the double normals of the convex hull of *hull* (see the module docstring).

    Parameters
    ----------
    hull : (h, 3) float array
        Hull vertices (every extreme point), centred, input units.

    Returns
    -------
    DoubleNormals

    Raises
    ------
    InvalidShapeError
        Not an (h, 3) finite array.
    DegenerateShapeError
        Fewer than 4 points, or all of them coplanar.

    """
    return _double_normals(_polytope(hull))


def _polytope(hull):
    """Validate *hull* and build its face structure (coplanar triangles merged)."""
    pts = as_point_array(hull, dims=(3,), name='hull')
    if len(pts) < 4:
        raise DegenerateShapeError(f'a solid needs at least 4 hull vertices, got {len(pts)}')
    radius = float(np.max(np.linalg.norm(pts, axis=1)))
    try:
        qh = ConvexHull(pts)
    except QhullError:
        raise DegenerateShapeError('the hull vertices are coplanar: no solid to grasp') from None
    if qh.volume <= REL_DEGENERATE * radius ** 3:
        raise DegenerateShapeError('the hull vertices are coplanar: no solid to grasp')
    tol = REL_JAW_TIE * radius
    simp, nb = qh.simplices.copy(), qh.neighbors.copy()
    nrm, off = qh.equations[:, :3], qh.equations[:, 3]
    tri = pts[simp]
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    flip = np.einsum('ij,ij->i', cross, nrm) < 0.0
    simp[flip] = simp[flip][:, [0, 2, 1]]
    nb[flip] = nb[flip][:, [0, 2, 1]]
    face = _merge_coplanar(pts, simp, nb, nrm, off, tol)
    nfaces = int(face.max()) + 1
    area = np.linalg.norm(cross, axis=1)
    fn = np.zeros((nfaces, 3))
    np.add.at(fn, face, nrm * area[:, None])
    fn /= np.linalg.norm(fn, axis=1)[:, None]
    fc = np.bincount(face, weights=np.einsum('ij,ikj->i', fn[face], tri),
                     minlength=nfaces) / (3.0 * np.bincount(face, minlength=nfaces))
    # Directed triangle edges (ccw about the outward normal) and the triangle across each.
    ea = np.concatenate([simp[:, 1], simp[:, 2], simp[:, 0]])
    eb = np.concatenate([simp[:, 2], simp[:, 0], simp[:, 1]])
    left = np.tile(face, 3)
    right = face[np.concatenate([nb[:, 0], nb[:, 1], nb[:, 2]])]
    bd = left != right
    ea, eb, left, right = ea[bd], eb[bd], left[bd], right[bd]
    order = np.argsort(left, kind='stable')
    fstart = np.concatenate([[0], np.cumsum(np.bincount(left, minlength=nfaces))])
    once = ea < eb
    edges = np.stack([ea[once], eb[once]], axis=1)
    efaces = np.stack([left[once], right[once]], axis=1)
    nstart, nbr, nedge = _adjacency(edges, len(pts))
    return _Polytope(pts, tol, radius, nstart, nbr, nedge, _i64(edges), _i64(efaces),
                     np.ascontiguousarray(fn), np.ascontiguousarray(fc), _i64(fstart),
                     _i64(ea[order]), _i64(eb[order]))


def _i64(a):
    """Return *a* as a C-contiguous int64 array."""
    return np.ascontiguousarray(a, dtype=np.int64)


def _merge_coplanar(pts, simp, nb, nrm, off, tol):
    """Return the face index of each triangle: neighbours within *tol* of coplanar merge."""
    rows, cols = [], []
    for k in range(3):
        other = nb[:, k]
        far = np.abs(np.einsum('ij,ij->i', nrm[other], pts[simp[:, k]]) + off[other])
        ok = far <= tol
        rows.append(np.nonzero(ok)[0])
        cols.append(other[ok])
    rows, cols = np.concatenate(rows), np.concatenate(cols)
    n = len(simp)
    # Both far vertices near the other's plane.
    mutual = np.isin(rows * n + cols, cols * n + rows)
    return _components(n, rows[mutual], cols[mutual])


def _components(n, rows, cols):
    """Return labels 0..c-1 of the connected components of n nodes joined by rows-cols."""
    label = np.arange(n)
    if len(rows) == 0:
        return label
    while True:                          # hook each edge to the smaller root, then jump
        a, b = label[rows], label[cols]
        low = np.minimum(a, b)
        new = label.copy()
        np.minimum.at(new, a, low)
        np.minimum.at(new, b, low)
        new = new[new]
        if np.array_equal(new, label):
            return np.unique(label, return_inverse=True)[1]
        label = new


def _adjacency(edges, h):
    """Return the CSR vertex adjacency (nstart, nbr, nedge) of the undirected *edges*."""
    src = np.concatenate([edges[:, 0], edges[:, 1]])
    dst = np.concatenate([edges[:, 1], edges[:, 0]])
    eid = np.tile(np.arange(len(edges)), 2)
    order = np.argsort(src, kind='stable')
    nstart = np.concatenate([[0], np.cumsum(np.bincount(src, minlength=h))])
    return (nstart.astype(np.int64), np.ascontiguousarray(dst[order], dtype=np.int64),
            np.ascontiguousarray(eid[order], dtype=np.int64))


def _antipodal_pairs(poly):
    """Run the kernel; return the unique proposed (type, i, j) rows."""
    nfaces = len(poly.fn)
    forder = _snake_order(poly.fn)
    h = len(poly.v)
    first = int(poly.edges[0, 0])
    i64 = np.int64
    args = (poly.v, poly.nstart, poly.nbr, poly.nedge, poly.edges, poly.efaces, poly.fn,
            forder.astype(i64), first, poly.tol, 0.5 * ANGLE_TOL ** 2)
    fsup_cap, pair_cap = 2 * nfaces + 4 * h, 16 * (len(poly.edges) + nfaces)
    while True:
        fsup = np.empty(fsup_cap, i64)
        pairs = np.empty((pair_cap, 3), i64)
        code, count = _jaw.antipodal_pairs(*args, np.empty(nfaces, i64), np.empty(nfaces, i64),
                                           fsup, pairs, np.empty(h, i64), np.empty(2 * h, i64))
        if code == _jaw.SUPPORT_FULL:
            fsup_cap *= 4
        elif code != _jaw.OK:
            raise DegenerateShapeError('the antipodal walk did not progress: malformed hull')
        elif count > pair_cap:
            pair_cap = count
        else:
            break
    pairs = pairs[:count]
    # A vertex pair or edge pair is found from both sides: one order of each (the chord's
    # tests are symmetric in its two ends).
    sym = (pairs[:, 0] == _jaw.PAIR_VV) | (pairs[:, 0] == _jaw.PAIR_EE)
    pairs[sym, 1:] = np.sort(pairs[sym, 1:], axis=1)
    scale = max(h, len(poly.edges), nfaces) + 1
    key = np.sort((pairs[:, 0] * scale + pairs[:, 1]) * scale + pairs[:, 2])
    key = key[np.concatenate([[True], key[1:] != key[:-1]])]
    return np.stack([key // (scale * scale), (key // scale) % scale, key % scale], axis=1)


def _snake_order(normals):
    """
    Order unit *normals* along a snake over the sphere.

    Bands of latitude, alternately east and west: consecutive faces have near normals, so
    near antipodes too, and each descent starts from the last one's answer.
    """
    bands = max(1, int(math.sqrt(len(normals) / 2.0)))
    z = np.clip(normals[:, 2], -1.0, 1.0)
    band = np.minimum((np.arccos(z) / math.pi * bands).astype(np.int64), bands - 1)
    lon = np.arctan2(normals[:, 1], normals[:, 0])
    return np.lexsort((np.where(band % 2 == 1, -lon, lon), band))


class _Chords:
    """Accumulates chords: p, q, the vertices to test maximal (at p) and minimal (at q)."""

    def __init__(self):
        self.parts = []

    def add(self, p, q, wp, wq, kind):
        """Add chords p, q (m, 3) with witnesses wp, wq (m, 2; -1 none) and kinds (m,)."""
        if len(p):
            self.parts.append((p, q, wp, wq, np.broadcast_to(kind, (len(p),))))

    def arrays(self):
        """Return the concatenated (p, q, wp, wq, kind)."""
        if not self.parts:
            z = np.zeros((0, 3))
            return z, z, np.zeros((0, 2), int), np.zeros((0, 2), int), np.zeros(0, int)
        return tuple(np.concatenate(c) for c in zip(*self.parts))


def _double_normals(poly):
    """Build, test and deduplicate the chords of every proposed pair."""
    pairs = _antipodal_pairs(poly)
    rows = np.empty((len(pairs), 7))
    count = _jaw.pair_chords(poly.v, poly.nstart, poly.nbr, poly.edges, poly.fn, poly.fc,
                             poly.fstart, poly.fa, poly.fb, pairs, poly.tol, ANGLE_TOL ** 2,
                             rows)
    rows = rows[:count]
    out = _Chords()
    out.add(rows[:, :3], rows[:, 3:6], _none(count), _none(count), rows[:, 6].astype(np.int64))
    for kind, build in ((_jaw.PAIR_EF, _ef), (_jaw.PAIR_FF, _ff)):
        sel = pairs[pairs[:, 0] == kind]
        if len(sel):
            build(poly, sel[:, 1], sel[:, 2], out)
    p, q, wp, wq, kind = out.arrays()
    family = np.arange(len(p)) >= count          # the chords built here: family chords
    family[:count] = kind[:count] == PARALLEL_EDGE_EDGE
    length = np.linalg.norm(p - q, axis=1)
    u = (p - q) / np.maximum(length, poly.tol)[:, None]
    ok = (length > poly.tol) & _cone_test(poly, u, wp, 1.0) & _cone_test(poly, u, wq, -1.0)
    return _dedupe(poly, p[ok], q[ok], kind[ok], length[ok], family[ok])


def _cone_test(poly, u, witness, sign):
    """Mask: every witness vertex is maximal along sign u against all its neighbours."""
    ok = np.ones(len(u), bool)
    for col in range(witness.shape[1]):
        rows = np.nonzero(witness[:, col] >= 0)[0]
        if len(rows) == 0:
            continue
        vert = witness[rows, col]
        deg = poly.nstart[vert + 1] - poly.nstart[vert]
        offs = np.concatenate([[0], np.cumsum(deg)[:-1]])
        rep = np.repeat(np.arange(len(rows)), deg)
        nb = poly.nbr[poly.nstart[vert][rep] + np.arange(len(rep)) - offs[rep]]
        rise = sign * np.einsum('ij,ij->i', u[rows][rep], poly.v[nb] - poly.v[vert][rep])
        ok[rows[np.maximum.reduceat(rise, offs) > poly.tol]] = False
    return ok


def _dedupe(poly, p, q, kind, length, family):
    """
    Merge chords whose contacts agree (either order); keep the lowest kind; sort.

    Only the middles and ends of families (parallel edges, edge-face, face-face) can repeat
    another pair's chord: the kernel keeps a vertex, edge or face pair's chord only with
    its contacts inside the features' relative interiors, and proposes each pair once.  So
    every chord is compared with the family chords only (a k-d tree over both orders of
    their end points).
    """
    n = len(p)
    label = np.arange(n)
    fam = np.nonzero(family)[0]
    if len(fam) and n > 1:
        m = len(fam)
        tree = cKDTree(np.concatenate([np.hstack([p[fam], q[fam]]),
                                       np.hstack([q[fam], p[fam]])]))
        hits = tree.query_ball_point(np.hstack([p, q]), REL_JAW_SAME * poly.radius)
        cnt = np.fromiter((len(h) for h in hits), np.int64, n)
        a = np.repeat(np.arange(n), cnt)
        b = fam[np.fromiter((j for h in hits for j in h), np.int64, int(cnt.sum())) % m]
        label = _components(n, a, b)
    order = np.lexsort((kind, label))
    first = order[np.concatenate([[True], label[order][1:] != label[order][:-1]])]
    first = first[np.argsort(-length[first], kind='stable')]
    return DoubleNormals(length[first], np.stack([p[first], q[first]], axis=1),
                         kind[first].astype(np.int64))


def _none(m):
    return np.full((m, 2), -1, dtype=np.int64)


def _face_runs(poly, f):
    """Expand faces f (m,) over their boundary edges: (row, x, y) of each directed edge."""
    deg = poly.fstart[f + 1] - poly.fstart[f]
    offs = np.concatenate([[0], np.cumsum(deg)[:-1]])
    rep = np.repeat(np.arange(len(f)), deg)
    k = poly.fstart[f][rep] + np.arange(len(rep)) - offs[rep]
    return rep, offs, poly.v[poly.fa[k]], poly.v[poly.fb[k]], poly.fa[k]


def _vf(poly, w, f, out):
    """Vertex w minimal along n_f, its foot inside face f."""
    n = poly.fn[f]
    p = poly.v[w] + (poly.fc[f] - np.einsum('ij,ij->i', n, poly.v[w]))[:, None] * n
    rep, offs, x, y, _ = _face_runs(poly, f)
    side = np.einsum('ij,ij->i', n[rep], np.cross(y - x, p[rep] - x))
    slack = side + poly.tol * np.linalg.norm(y - x, axis=1)
    inside = np.minimum.reduceat(slack, offs) >= 0.0
    out.add(p[inside], poly.v[w[inside]], _none(int(inside.sum())),
            np.stack([w[inside], _none(int(inside.sum()))[:, 0]], 1), VERTEX_FACE)


def _ee(poly, e1, e2, out):
    """Edge e1 maximal, edge e2 minimal: common perpendicular, or middle of the overlap."""
    a1, b1 = poly.v[poly.edges[e1, 0]], poly.v[poly.edges[e1, 1]]
    a2, b2 = poly.v[poly.edges[e2, 0]], poly.v[poly.edges[e2, 1]]
    d1, d2, r = b1 - a1, b2 - a2, a1 - a2
    aa, bb, cc = (np.einsum('ij,ij->i', d1, d1), np.einsum('ij,ij->i', d1, d2),
                  np.einsum('ij,ij->i', d2, d2))
    dd, ee = np.einsum('ij,ij->i', d1, r), np.einsum('ij,ij->i', d2, r)
    den = aa * cc - bb * bb
    par = den <= ANGLE_TOL ** 2 * aa * cc
    safe = np.where(par, 1.0, den)
    s = (bb * ee - cc * dd) / safe
    t = (aa * ee - bb * dd) / safe
    # Parallel: the middle of the overlap of e2's span on e1's line with e1.
    sa = -dd / aa
    sb = np.einsum('ij,ij->i', b2 - a1, d1) / aa
    lo, hi = np.maximum(0.0, np.minimum(sa, sb)), np.minimum(1.0, np.maximum(sa, sb))
    eps1, eps2 = poly.tol / np.sqrt(aa), poly.tol / np.sqrt(cc)
    s = np.where(par, 0.5 * (lo + hi), s)
    p = a1 + s[:, None] * d1
    t = np.where(par, np.einsum('ij,ij->i', p - a2, d2) / cc, t)
    inside = np.where(par, lo <= hi + eps1,
                      (s >= -eps1) & (s <= 1 + eps1) & (t >= -eps2) & (t <= 1 + eps2))
    s, t = _snap(np.clip(s, 0, 1), eps1), _snap(np.clip(t, 0, 1), eps2)
    p = a1 + s[:, None] * d1
    q = a2 + t[:, None] * d2
    ends = (s == 0) | (s == 1), (t == 0) | (t == 1)
    kind = np.where(ends[0] & ends[1], VERTEX_VERTEX,
                    np.where(ends[0] | ends[1], VERTEX_EDGE,
                             np.where(par, PARALLEL_EDGE_EDGE, EDGE_EDGE)))
    out.add(p[inside], q[inside], poly.edges[e1][inside], poly.edges[e2][inside], kind[inside])


def _snap(t, eps):
    return np.where(t <= eps, 0.0, np.where(t >= 1.0 - eps, 1.0, t))


def _ef(poly, e, g, out):
    """
    Edge e maximal along -n_g, face g minimal: the overlap of e's projection with g.

    Adds its middle, its two ends and every vertex of g on it (the family's end chords).
    """
    a, b = poly.edges[e, 0], poly.edges[e, 1]
    va, d = poly.v[a], poly.v[b] - poly.v[a]
    n = poly.fn[g]
    rep, offs, x, y, xi = _face_runs(poly, g)
    ex = y - x
    slack = poly.tol * np.linalg.norm(ex, axis=1)
    h0 = np.einsum('ij,ij->i', n[rep], np.cross(ex, va[rep] - x)) + slack
    slope = np.einsum('ij,ij->i', n[rep], np.cross(ex, d[rep]))
    with np.errstate(divide='ignore', invalid='ignore'):
        bound = -h0 / slope
    lower = np.where(slope > 0.0, bound, -np.inf)
    upper = np.where(slope < 0.0, bound, np.where((slope == 0.0) & (h0 < 0.0), -np.inf, np.inf))
    lo = np.maximum(0.0, np.maximum.reduceat(lower, offs))
    hi = np.minimum(1.0, np.minimum.reduceat(upper, offs))
    dd = np.einsum('ij,ij->i', d, d)
    eps = poly.tol / np.sqrt(dd)
    ok = lo <= hi + eps
    wit = np.stack([a, b], 1)
    for t, kind in ((0.5 * (lo + hi), EDGE_FACE), (lo, EDGE_EDGE), (hi, EDGE_EDGE)):
        t = _snap(np.clip(t, 0.0, 1.0), eps)
        p = va + t[:, None] * d
        q = p + (poly.fc[g] - np.einsum('ij,ij->i', n, p))[:, None] * n
        kind = np.where((t == 0.0) | (t == 1.0), VERTEX_FACE, kind)
        out.add(p[ok], q[ok], wit[ok], _none(int(ok.sum())), kind[ok])
    # Vertices x of g on the overlap (it runs along g's boundary): chords x -> e.
    tx = np.einsum('ij,ij->i', x - va[rep], d[rep]) / dd[rep]
    off = x - va[rep] - tx[:, None] * d[rep]
    off -= np.einsum('ij,ij->i', off, n[rep])[:, None] * n[rep]
    on = (ok[rep] & (np.linalg.norm(off, axis=1) <= poly.tol)
          & (tx >= lo[rep] - eps[rep]) & (tx <= hi[rep] + eps[rep]))
    tx = _snap(np.clip(tx[on], 0.0, 1.0), eps[rep][on])
    p = va[rep][on] + tx[:, None] * d[rep][on]
    kind = np.where((tx == 0.0) | (tx == 1.0), VERTEX_VERTEX, VERTEX_EDGE)
    out.add(p, x[on], wit[rep][on], np.stack([xi[on], _none(len(tx))[:, 0]], 1), kind)


def _ff(poly, f, g, out):
    """Face f maximal along n_f, face g minimal: the centroid of their overlap (if 2-D)."""
    ps, qs = [], []
    for fi, gi in zip(f.tolist(), g.tolist()):
        poly_f = _face_polygon(poly, fi)
        for x, y in zip(poly.fa[poly.fstart[gi]:poly.fstart[gi + 1]],
                        poly.fb[poly.fstart[gi]:poly.fstart[gi + 1]]):
            poly_f = _clip(poly_f, poly.v[x], poly.v[y], poly.fn[gi], poly.tol)
            if len(poly_f) < 3:
                break
        if len(poly_f) < 3:
            continue
        rel = poly_f - poly_f[0]
        tri = np.cross(rel[1:-1], rel[2:]) @ poly.fn[fi] * 0.5
        area = float(tri.sum())
        if area <= poly.tol * poly.radius:
            continue
        c = (tri[:, None] * (poly_f[0] + poly_f[1:-1] + poly_f[2:]) / 3.0).sum(0) / area
        ps.append(c)
        qs.append(c + (poly.fc[gi] - poly.fn[gi] @ c) * poly.fn[gi])
    if ps:
        out.add(np.array(ps), np.array(qs), _none(len(ps)), _none(len(ps)), FACE_FACE)


def _face_polygon(poly, f):
    """Return the vertices (k, 3) of face f in ccw order about its normal."""
    succ = dict(zip(poly.fa[poly.fstart[f]:poly.fstart[f + 1]].tolist(),
                    poly.fb[poly.fstart[f]:poly.fstart[f + 1]].tolist()))
    start = next(iter(succ))
    ring, cur = [start], succ[start]
    while cur != start and len(ring) <= len(succ):
        ring.append(cur)
        cur = succ[cur]
    return poly.v[ring]


def _clip(ring, x, y, n, tol):
    """Clip the polygon *ring* to the side n . ((y - x) x (p - x)) >= -tol |y - x|."""
    side = np.cross(y - x, ring - x) @ n + tol * np.linalg.norm(y - x)
    out = []
    for k in range(len(ring)):
        j = (k + 1) % len(ring)
        if side[k] >= 0.0:
            out.append(ring[k])
        if (side[k] >= 0.0) != (side[j] >= 0.0):
            w = side[k] / (side[k] - side[j])
            out.append(ring[k] + w * (ring[j] - ring[k]))
    return np.array(out).reshape(-1, 3)


def best_jaws(hull, limits, k=1, separation=0.0):
    """
    Return the k longest distinct double normals that a parallel jaw with *limits* can make.

    Parameters
    ----------
    hull : (h, 3) float array
        Centred hull vertices, input units.
    limits : ContactLimits
        Opening range and support plane, in the same (centred) coordinates.
    k : int
        Number of distinct grasps asked for.
    separation : float
        Least Hausdorff distance between the contact sets of two returned grasps.

    Returns
    -------
    Solutions
        Candidates longest first: ``contacts`` (2, 3) the chord's ends, ``normals`` (2, 3)
        the push directions (finger 0 along (c1 - c0) / |c1 - c0|, finger 1 opposite),
        ``size`` the length, ``extra={'kind': name}``; or no grasp and the binding limit.

    """
    if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or k < 1:
        raise InvalidParameterError(f'k must be an integer >= 1, got {k!r}')
    if not math.isfinite(separation) or separation < 0.0:
        raise InvalidParameterError(f'separation must be finite and >= 0, got {separation}')
    dn = double_normals_3d(hull)
    ok_len = limits.chord_ok(dn.lengths)
    ok_plane = np.all(limits.above(dn.contacts), axis=1)
    feasible = np.nonzero(ok_len & ok_plane)[0]
    if len(feasible) == 0:
        return Solutions((), reason=_reason(limits, dn, ok_len, ok_plane))
    ranked = [_candidate(dn, int(i)) for i in feasible]
    grasps = tuple(select_distinct(ranked, int(k), float(separation)))
    return Solutions(grasps, upper_bound=float(dn.lengths[feasible[0]]))


def _candidate(dn, i):
    c = dn.contacts[i]
    push = (c[1] - c[0]) / dn.lengths[i]
    return Candidate(c.copy(), np.stack([push, -push]), float(dn.lengths[i]),
                     {'kind': KIND_NAMES[int(dn.kinds[i])]})


def _reason(limits, dn, ok_len, ok_plane):
    """One line naming the binding limit and the nearest value that would be feasible."""
    lengths = dn.lengths
    if not ok_len.any():
        if lengths.min() > limits.max_opening:
            return (f'max_opening {limits.max_opening:.6g} is below the shortest double '
                    f'normal, {lengths.min():.6g}')
        if lengths.max() < limits.min_opening:
            return (f'min_opening {limits.min_opening:.6g} is above the longest double '
                    f'normal, {lengths.max():.6g}')
        below = lengths[lengths < limits.min_opening].max()
        above = lengths[lengths > limits.max_opening].min()
        return (f'no double normal has a length in [{limits.min_opening:.6g}, '
                f'{limits.max_opening:.6g}]: the nearest are {below:.6g} and {above:.6g}')
    scale = float(np.linalg.norm(limits.plane_normal))
    low = np.min(limits.height(dn.contacts), axis=1) / scale
    if not ok_plane.any():
        return (f'support_plane: no double normal has both contacts at the clearance above '
                f'the plane; the best misses it by {-low.max():.6g}')
    return (f'support_plane: no double normal with a length in [{limits.min_opening:.6g}, '
            f'{limits.max_opening:.6g}] has both contacts at the clearance above the plane; '
            f'the best misses it by {-low[ok_len].max():.6g}')
