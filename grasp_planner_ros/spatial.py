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

Why the answer is the global maximum
------------------------------------
Exchanging the maxima, max_R F(R) = max over vertex triples (a, b, c) of the Procrustes value
P(a, b, c) = max_R (v_a.R e_0 + v_b.R e_1 + v_c.R e_2) = sigma_1(M) + sigma_2(M), with
M = sum_k v_k e_k^T (3 x 2).  Every P is attained by a frame, so any triple's P is a valid
*lower* bound.  The solver

1. climbs from many frames at once (support vertices for a frame, then the Procrustes frame of
   those vertices; neither step decreases F) to get a good lower bound L;
2. runs a branch and bound over axis-angle boxes: cubes of half-width w in the rotation-vector
   cube [-pi, pi]^3, split into 8 children, and kept only while they may meet the Dirichlet
   fundamental domain of SO(3) modulo the prism's symmetry group D3 (frames no farther from
   the identity than any of their D3 images).  The exponential map is 1-Lipschitz for the
   bi-invariant metric, so every rotation of a box is within d = sqrt(3) w of its centre R0
   and moves every face normal by at most d.  Over a box, each face's support is at most the
   exact maximum of h over the spherical cap of radius d around the centre normal, measured
   from a per-box origin (F does not depend on the origin because sum_k e_k = 0), and boxes
   whose summed cap maxima fall below L are discarded;
3. keeps, per box and face, the *candidate* vertices that can be the support somewhere in its
   cap: v qualifies only if h(u0) - v.u0 <= |v - v*| chord(d), v* the support at the centre
   u0.  A child box lies inside its parent, so its candidates are a subset of the parent's:
   children inherit the lists and deep boxes cost O(candidates), not O(h);
4. *resolves* a box exactly once its candidate sets are small: the maximum of F over the box
   is then at most the largest P over the candidate triples, and that P is attained, so it
   updates L and closes the box.

The boxes live on a depth-first stack of groups (each group the children of a few chunks of
boxes, sharing their parents' candidate lists) and every temporary is chunked, so memory stays
a small multiple of the hull size.  When every box is discarded or resolved, max F = L exactly
(the reported ``upper_bound`` carries only a floating-point rounding slack).  A work budget
stops pathological inputs (points spread uniformly on a sphere have ~h^1.5 near-tied local
maxima); then the upper bound is the largest parent bound of the boxes left open (at most
the trivial 3 max |v|) and ``upper_bound > outer_side`` says so.  Small hulls are enumerated
outright, which is exact by the same exchange of maxima.
"""

from dataclasses import dataclass
import math

import numpy as np

from .errors import DegenerateShapeError
from .tolerances import REL_BOUND_ROUNDING, REL_DEGENERATE
from .validation import as_point_array

__all__ = ['PrismSolution', 'max_circumscribing_prism', 'prism_enumeration', 'procrustes_value']

_SQRT3 = math.sqrt(3.0)
_SIDE_PER_SUPPORT = 2.0 / _SQRT3
#: In-plane face normals e_k, (3, 2): only their x and y components are non-zero.
_E2 = np.array([[1.0, 0.0], [-0.5, 0.5 * _SQRT3], [-0.5, -0.5 * _SQRT3]])
_E2.setflags(write=False)

#: Hulls with at most this many vertices are enumerated (all unordered triples).
_ENUM_MAX = 80
#: Triples scored per batch by the solver's enumeration (bounds its memory).
_ENUM_CHUNK = 2048
#: Largest candidate-triple product for which a box is resolved exactly.
_RESOLVE_MAX_TRIPLES = 512
#: Children inherit candidate lists only when these are at most this fraction of the hull.
_LIST_MAX_FRACTION = 0.5
#: A stack group collects the children of this many chunks' worth of boxes before descending.
_GROUP_CHUNKS = 2
#: Boxes are tested against the fundamental domain only down to this rotation radius.
_DOMAIN_MIN_RADIUS = 0.1
#: Integer type of the stored candidate lists.
_INDEX = np.int32
#: Work budget of the branch and bound, in vertex-face evaluations per hull vertex.
_WORK_PER_VERTEX = 1.0e4
#: Work of one vertex-face evaluation over a candidate list, and the overhead of one box, in
#: full vertex-face evaluations.
_LIST_WORK, _BOX_WORK = 2.5, 200.0
#: Work budget floor, in vertex-face evaluations.
_WORK_MIN = 2.0e7
#: Work budget ceiling, in vertex-face evaluations.
_WORK_MAX = 5.0e7
#: Ascent: vertex-face evaluations per iteration that set the number of starts, and its floor.
_ASCENT_WORK, _ASCENT_MIN_STARTS = 2.0e7, 8
#: Ascent iterations (the alternation stops earlier once no support changes).
_ASCENT_ITERS = 30
#: Elements (floats) of one batched work array; bounds peak memory.
_CHUNK_MIN, _CHUNK_PER_VERTEX, _CHUNK_MAX = 16384, 16, 1 << 15
#: Boxes per axis of the axis-angle grid whose centres start the ascent.
_GRID0 = 8
#: Boxes per axis of the branch and bound's initial axis-angle grid.
_GRID_BB = 16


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

    """

    outer_side: float
    upper_bound: float
    frame: np.ndarray
    axis: np.ndarray
    directions: np.ndarray
    contact_indices: np.ndarray


def procrustes_value(va, vb, vc):
    """
    Return max_R sum_k v_k.(R e_k) for vertex triples, the paper's constant-time check.

    Parameters
    ----------
    va, vb, vc : (..., 3) float arrays, any units and frame
        The vertices touching faces 0, 1 and 2.

    Returns
    -------
    (...,) float array
        sigma_1(M) + sigma_2(M) = sqrt(tr G + 2 sqrt(det G)), G = M^T M,
        M = sum_k v_k e_k^T; same units as the vertices.

    """
    m1 = va - 0.5 * (vb + vc)
    m2 = (0.5 * _SQRT3) * (vb - vc)
    x1, y1, z1 = m1[..., 0], m1[..., 1], m1[..., 2]
    x2, y2, z2 = m2[..., 0], m2[..., 1], m2[..., 2]
    cross = np.stack((y1 * z2 - z1 * y2, z1 * x2 - x1 * z2, x1 * y2 - y1 * x2), axis=-1)
    tr = np.einsum('...i,...i->...', m1, m1) + np.einsum('...i,...i->...', m2, m2)
    det_root = np.sqrt(np.einsum('...i,...i->...', cross, cross))
    return np.sqrt(tr + 2.0 * det_root)


def _procrustes_frames(va, vb, vc):
    """Return the frames (n, 3, 3) attaining :func:`procrustes_value` for (n, 3) triples."""
    m = np.empty(va.shape[:-1] + (3, 2))
    m[..., 0] = va - 0.5 * (vb + vc)
    m[..., 1] = (0.5 * _SQRT3) * (vb - vc)
    u, _, vt = np.linalg.svd(m, full_matrices=False)
    q = u @ vt
    frames = np.empty(va.shape[:-1] + (3, 3))
    frames[..., :2] = q
    frames[..., 2] = np.cross(q[..., 0], q[..., 1])
    return frames


def _chunk_elems(h):
    return int(min(max(_CHUNK_PER_VERTEX * h, _CHUNK_MIN), _CHUNK_MAX))


def _face_normals(frames):
    """Return u_k = R e_k, (n, 3, 3) with face index on axis 1, for frames (n, 3, 3)."""
    return np.einsum('nij,kj->nki', frames[:, :, :2], _E2)


def _supports(pts, dirs):
    """Return (indices, values) of the support vertex for each row of dirs (m, 3)."""
    h = len(pts)
    step = max(1, _chunk_elems(h) // h)
    idx = np.empty(len(dirs), dtype=np.intp)
    val = np.empty(len(dirs))
    for lo in range(0, len(dirs), step):
        s = pts @ dirs[lo:lo + step].T
        i = np.argmax(s, axis=0)
        idx[lo:lo + step] = i
        val[lo:lo + step] = s[i, np.arange(s.shape[1])]
    return idx, val


def _enumerate_triples(pts, chunk):
    """
    Return (best value, (3,) best triple) over all multisets i <= j <= k.

    Repeated vertices count: one vertex may support two faces (a needle's tip).
    """
    h = len(pts)
    best, best_t = -1.0, None
    ii, jj = np.triu_indices(h, 0)
    pairs_per = max(1, chunk // h)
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
    Return the paper's O(h^3) optimum by enumerating vertex triples (reference oracle).

    Every ordered triple (a, b, c) is scored by the closed form sigma_1(M) + sigma_2(M),
    M = v_a e_0^T + v_b e_1^T + v_c e_2^T; the value is symmetric in the order (a mirror frame
    in SO(3) swaps two faces), so each multiset i <= j <= k is scored once (a vertex may touch
    two faces), vectorised in chunks.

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
    value, triple = _enumerate_triples(local, _chunk_elems(len(pts)) * 4)
    frame = _procrustes_frames(*(local[triple][:, None, :]))[0]
    return _SIDE_PER_SUPPORT * value, triple, frame


def _ascent(pts, frames):
    """Climb F from each frame; return (values, triples (n, 3), frames) of the local maxima."""
    n = len(frames)
    triples = None
    values = np.full(n, -np.inf)
    active = np.arange(n)
    for _ in range(_ASCENT_ITERS):
        dirs = _face_normals(frames[active]).reshape(-1, 3)
        idx, _ = _supports(pts, dirs)
        idx = idx.reshape(-1, 3)
        if triples is None:
            triples = np.zeros((n, 3), dtype=np.intp)
            changed = np.ones(len(active), dtype=bool)
        else:
            changed = np.any(idx != triples[active], axis=1)
        triples[active] = idx
        act = active[changed]
        if len(act) == 0:
            break
        v = pts[triples[act]]
        frames[act] = _procrustes_frames(v[:, 0], v[:, 1], v[:, 2])
        values[act] = procrustes_value(v[:, 0], v[:, 1], v[:, 2])
        active = act
    return values, triples, frames


def _compact(gidx, mask, cnt, sup):
    """Return (e, 3, K) candidate lists: the masked entries of gidx first, padded with sup."""
    width = max(1, int(cnt.max()))
    lists = np.repeat(sup.astype(_INDEX)[:, :, None], width, axis=2)
    box, face, _ = np.nonzero(mask)
    rank = np.cumsum(mask, axis=2, dtype=np.int32)[mask] - 1
    lists[box, face, rank] = gidx[mask]
    return lists


def _best_candidate_triple(pts, lists, cnt, prod):
    """
    Return (max P, triple) over the per-box Cartesian products of candidate lists.

    lists : (e, 3, K) candidate indices (the first cnt[i, k] of row (i, k) are valid);
    cnt : (e, 3) their counts; prod : (e,) int, the products of the counts.
    """
    vert = lists[np.arange(lists.shape[2])[None, None, :] < cnt[:, :, None]]
    flat = np.concatenate(([0], np.cumsum(cnt.ravel())))[:-1].reshape(-1, 3)
    total = int(prod.sum())
    owner = np.repeat(np.arange(len(prod)), prod)
    q = np.arange(total) - np.repeat(np.cumsum(prod) - prod, prod)
    n1 = cnt[owner, 1]
    n2 = cnt[owner, 2]
    ia = vert[flat[owner, 0] + q // (n1 * n2)]
    ib = vert[flat[owner, 1] + (q // n2) % n1]
    ic = vert[flat[owner, 2] + q % n2]
    val = procrustes_value(pts[ia], pts[ib], pts[ic])
    r = int(np.argmax(val))
    return float(val[r]), np.array([ia[r], ib[r], ic[r]], dtype=np.intp)


def _resolve(pts, lists, cnt, prod, batch):
    """Return (max P, triple) over the candidate products of boxes, ``batch`` triples a time."""
    best, best_t = -1.0, None
    ends = np.cumsum(prod)
    lo = 0
    while lo < len(prod):
        base = ends[lo] - prod[lo]
        hi = max(lo + 1, int(np.searchsorted(ends, base + batch, side='right')))
        val, tri = _best_candidate_triple(pts, lists[lo:hi], cnt[lo:hi], prod[lo:hi])
        if val > best:
            best, best_t = val, tri
        lo = hi
    return best, best_t


def _evaluate(cols, sqn, frames, data, radius, slack):
    """
    Bound F over boxes and find, per face, the vertices that can be a support in the box.

    The boxes come as (g, q) blocks: ``frames`` (g, q, 3, 3) are their centres and ``data``
    is None (test all h vertices; q = 1) or (lists (g, 3, K), gathered lists (g, 1, 3, K, 3),
    squared norms (g, 1, 3, K)): the q = 8 children of parent g share its per-face candidate
    lists, a superset of the supports anywhere in the parent box.  ``cols`` (3, h) holds the
    vertex coordinates as rows, ``radius`` the rotation radius d of the boxes.  Returns
    (bounds (g, q), centre supports (g, q, 3), candidate mask (g, q, 3, K)); at most three
    float temporaries of the mask's size are live at once.
    """
    g, q = frames.shape[:2]
    u = np.einsum('gqij,kj->gqki', frames[:, :, :, :2], _E2)  # (g, q, 3, 3): u_k
    if data is None:
        width = cols.shape[1]

        def dots(w):                                           # v.w for w (g, q, 3 or 1, 3)
            return (w.reshape(-1, 3) @ cols).reshape(g, q, -1, width)
        sq = sqn
    else:
        lists, gathered, sq = data

        def dots(w):
            return (gathered @ w[..., None])[..., 0]
    s = dots(u)                                                # (g, q, 3, K): v.u_k
    flat = s.reshape(-1, s.shape[3])
    loc = np.argmax(flat, axis=1)
    h0 = flat[np.arange(len(flat)), loc].reshape(g, q, 3, 1)   # h(u0)
    loc = loc.reshape(g, q, 3, 1)
    if data is None:
        sup = loc[..., 0]
        vs = cols.T[sup]
    else:
        sup = lists[np.arange(g)[:, None, None], np.arange(3)[None, None, :], loc[..., 0]]
        vs = gathered[np.arange(g)[:, None, None], 0, np.arange(3)[None, None, :],
                      loc[..., 0]]
    # Per-box origin t: least-squares point of the three support normal lines, which makes
    # the cap bound second order near a Lemma 3 configuration.
    rhs = (vs - h0 * u).sum(axis=2)                            # (g, q, 3)
    a = frames[:, :, :, 2]
    # (sum_k (I - u_k u_k^T)) t = rhs, with sum_k u_k u_k^T = 1.5 (I - a a^T).
    t = (rhs - 0.5 * np.einsum('gqi,gqi->gq', a, rhs)[..., None] * a) / 1.5
    tu = np.einsum('gqi,gqki->gqk', t, u)[..., None]
    tt = np.einsum('gqi,gqi->gq', t, t)[..., None, None]
    s -= tu                                                    # (v - t).u_k from here on
    t2 = -2.0 * t[:, :, None, :]
    ww = dots(t2 if data is None else np.broadcast_to(t2, u.shape))  # -2 v.t
    ww += sq
    ww += tt                                                   # |v - t|^2
    np.maximum(ww, 0.0, out=ww)
    # Exact maximum of (v - t).u over the cap of radius d about u_k: |v - t| when v - t is
    # within d of u_k, else (v - t).u_k cos d + |(v - t) x u_k| sin d.
    # Two float temporaries: val goes s^2 -> |(v - t) x u_k|^2 -> the cap maximum.
    cd, sd = math.cos(radius), math.sin(radius)
    val = np.square(s)
    inside = val >= ww * (cd * cd)                             # angle to u_k at most d
    inside &= s >= 0.0
    np.subtract(ww, val, out=val)
    np.maximum(val, 0.0, out=val)
    np.sqrt(val, out=val)
    if cd > 0.0:
        val *= sd / cd
        val += s
        val *= cd
    else:
        val *= sd
        val += s * cd
    np.sqrt(ww, out=ww)
    np.copyto(val, np.broadcast_to(ww, val.shape), where=inside)
    del inside, ww
    bounds = val.max(axis=3).sum(axis=2)
    del val
    # Candidates: a vertex v that is the support at some u in the cap (|u - u0| <= chord(d))
    # has (v - v*).u >= 0, so (v - v*).u0 >= -|v - v*| |u - u0|, i.e.
    #     h(u0) - v.u0 <= |v - v*| chord(d)   (+ rounding slack).
    # A child box lies inside its parent box, hence its normals inside the parent's caps, so
    # its supports are among the parent's candidates: children test only those (inheritance).
    # gap = h(u0) - v.u0 - slack; candidate iff gap <= 0 or |v - v*|^2 chord^2 >= gap^2, the
    # chord^2 folded into the terms of |v - v*|^2 = |v|^2 - 2 v.v* + |v*|^2.
    c2 = 4.0 * math.sin(0.5 * min(radius, math.pi)) ** 2
    d2 = dots(vs * (-2.0 * c2))                                # -2 c2 v.v*_k
    d2 += c2 * sq
    d2 += (c2 * np.einsum('gqki,gqki->gqk', vs, vs))[..., None]  # c2 |v - v*|^2
    np.subtract(h0 - tu - slack, s, out=s)
    mask = s <= 0.0
    np.square(s, out=s)
    mask |= d2 >= s
    return bounds, sup, mask


def _aa_frames(r):
    """Return the rotations exp([r]x), (m, 3, 3), of axis-angle vectors r (m, 3) (Rodrigues)."""
    th = np.sqrt(np.einsum('ij,ij->i', r, r))
    safe = np.where(th > 0.0, th, 1.0)
    x, y, z = (r / safe[:, None]).T
    c = np.cos(th)
    a = np.sin(th)
    b = 1.0 - c
    bx, by = b * x, b * y
    bxy, bxz, byz = bx * y, bx * z, by * z
    ax, ay, az = a * x, a * y, a * z
    out = np.empty((len(r), 3, 3))
    out[:, 0, 0] = c + bx * x
    out[:, 0, 1] = bxy - az
    out[:, 0, 2] = bxz + ay
    out[:, 1, 0] = bxy + az
    out[:, 1, 1] = c + by * y
    out[:, 1, 2] = byz - ax
    out[:, 2, 0] = bxz - ay
    out[:, 2, 1] = byz + ax
    out[:, 2, 2] = c + b * z * z
    return out


def _symmetry_group():
    """Return the five non-identity elements (5, 3, 3) of D3, the prism's symmetry group."""
    out = []
    for j in range(3):
        c, s = math.cos(2.0 * math.pi * j / 3.0), math.sin(2.0 * math.pi * j / 3.0)
        rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        if j:
            out.append(rz)
        out.append(np.diag([1.0, -1.0, -1.0]) @ rz)
    return np.array(out)


_D3 = _symmetry_group()
_D3.setflags(write=False)


def _angle_from_trace(tr):
    return np.arccos(np.clip(0.5 * (tr - 1.0), -1.0, 1.0))


def _in_domain(centres, frames, radius):
    """
    Return a mask of the boxes that may meet the fundamental domain of SO(3) / D3.

    The domain is the set of frames no farther from the identity than any of their D3 images
    (a Dirichlet domain, one representative per class).  A box of rotation radius ``radius``
    about R0 lies outside it when some image R0 S is closer to I by more than 2 radius, or when
    every axis-angle vector of the box has norm above pi.
    """
    ang0 = np.sqrt(np.einsum('ij,ij->i', centres, centres))
    own = _angle_from_trace(np.trace(frames, axis1=1, axis2=2))
    # The angle decreases with the trace: the closest image has the largest trace.
    other = _angle_from_trace(np.einsum('mij,sji->ms', frames, _D3).max(axis=1))
    return (own - other <= 2.0 * radius) & (ang0 - radius <= math.pi)


def _grid(count):
    """Return the centres (m, 3) of the axis-angle grid boxes that meet the domain."""
    half = math.pi / count
    axis = -math.pi + half * (2.0 * np.arange(count) + 1.0)
    cen = np.stack(np.meshgrid(axis, axis, axis, indexing='ij'), axis=-1).reshape(-1, 3)
    keep = np.zeros(len(cen), dtype=bool)
    for lo in range(0, len(cen), 512):
        frames = _aa_frames(cen[lo:lo + 512])
        keep[lo:lo + 512] = _in_domain(cen[lo:lo + 512], frames, _SQRT3 * half)
    return cen[keep]


#: Grid centres of the ascent starts and of the first branch-and-bound level, and the start
#: frames: fixed, so computed once.
_GRID0_CEN = _grid(_GRID0)
_GRID0_FRAMES = _aa_frames(_GRID0_CEN)
_GRID_BB_CEN = _grid(_GRID_BB)
for _arr in (_GRID0_CEN, _GRID0_FRAMES, _GRID_BB_CEN):
    _arr.setflags(write=False)
del _arr


def _merge(pieces):
    """Join child pieces into stack groups: one without lists, one with (padded) lists."""
    groups = []
    full = [p for p in pieces if p[0] is None]
    if full:
        groups.append((None, None, np.concatenate([p[2] for p in full]),
                       np.concatenate([p[3] for p in full])))
    part = [p for p in pieces if p[0] is not None]
    if part:
        width = max(p[0].shape[2] for p in part)
        lists = np.zeros((sum(len(p[0]) for p in part), 3, width), dtype=_INDEX)
        lo = 0
        for p in part:
            lists[lo:lo + len(p[0]), :, :p[0].shape[2]] = p[0]
            lo += len(p[0])
        groups.append((lists, np.concatenate([p[1] for p in part]),
                       np.concatenate([p[2] for p in part]),
                       np.concatenate([p[3] for p in part])))
    return groups


def _solve(pts, enum_max=_ENUM_MAX):
    """Return (value, upper, triple) of max F for unit-radius points (h, 3)."""
    h = len(pts)
    slack = REL_BOUND_ROUNDING
    if h <= enum_max:
        value, triple = _enumerate_triples(pts, _ENUM_CHUNK)
        return value, value, triple
    sqn = np.einsum('ij,ij->i', pts, pts)
    cols = np.ascontiguousarray(pts.T)
    elems = _chunk_elems(h)
    # The ascent starts from the centres of a coarse grid of boxes meeting the domain.
    frames = _GRID0_FRAMES
    # Large hulls climb from an evenly spread subset of the starts only (cost ~ starts * h).
    starts = max(_ASCENT_MIN_STARTS, min(len(frames), int(_ASCENT_WORK // (3 * h))))
    pick = np.linspace(0, len(frames) - 1, starts).round().astype(np.intp)
    values, triples, _ = _ascent(pts, frames[pick])
    r = int(np.argmax(values))
    best, best_t = float(values[r]), triples[r].copy()
    # The branch and bound starts one level finer: coarser cap bounds prune nothing.
    half = math.pi / _GRID_BB
    cen = _GRID_BB_CEN
    budget = min(max(_WORK_MIN, _WORK_PER_VERTEX * h), _WORK_MAX)
    if 3.0 * h * len(cen) > budget:
        # The budget cannot bound even the first level: its boxes would stay open with their
        # parents' trivial bound, so skip the search and report that bound directly.
        return best, max(best, 3.0), best_t
    work = 0.0
    open_bound = -np.inf
    offs = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)], float)
    # Depth-first stack of box groups (half-width of the boxes, q, parent candidate lists
    # (g, 3, K) or None for all vertices, their counts (g, 3), centres (g, 3) and bounds (g,)
    # of the parents): the q = 8 children of a parent share its lists (q = 1: the initial
    # grid, whose boxes are the "parents" themselves).  A group holds the children of a few
    # chunks only, so the live memory is the depth times a few chunks.
    stack = [(half, 1, None, None, cen, np.full(len(cen), 3.0))]
    while stack:
        half, q, plists, pcnt, cen, pb = stack.pop()
        width = h if plists is None else plists.shape[2]
        step = max(1, elems // (3 * q * width))
        radius = _SQRT3 * half
        pieces, kids, lo = [], 0, 0
        while lo < len(cen) and kids < _GROUP_CHUNKS * step * q:
            sl = slice(lo, lo + step)
            lo += step
            par = np.flatnonzero(pb[sl] * (1.0 + slack) >= best)
            if not len(par):
                continue
            c_cen, c_pb = cen[sl][par][:, None, :], pb[sl][par]
            if q == 8:
                c_cen = c_cen + half * offs[None]
            frames = _aa_frames(c_cen.reshape(-1, 3))
            if radius >= _DOMAIN_MIN_RADIUS:
                valid = _in_domain(c_cen.reshape(-1, 3), frames, radius).reshape(-1, q)
                keep = np.flatnonzero(valid.any(axis=1))
                if not len(keep):
                    continue
                par, valid, c_cen, c_pb = par[keep], valid[keep], c_cen[keep], c_pb[keep]
                frames = frames.reshape(-1, q, 3, 3)[keep]
            else:
                # Boxes outside the domain are only redundant (their D3 images are searched
                # too): below this radius the test costs more than it saves.
                valid = np.ones((len(par), q), dtype=bool)
                frames = frames.reshape(-1, q, 3, 3)
            # Gathered candidate lists cost more per element than the full matrix product.
            per_box = 3.0 * width * (1.0 if plists is None else _LIST_WORK) + _BOX_WORK
            cost = per_box * valid.sum()
            if work + cost > budget:
                # Every box left open is bounded by its parent's bound, already computed.
                open_bound = max([float(c_pb.max()), float(pb[lo:].max(initial=-1.0))]
                                 + [float(p[3].max()) for p in pieces]
                                 + [float(gr[5].max(initial=-1.0)) for gr in stack])
                stack = []
                break
            work += cost
            if plists is None:
                data = lists = None
            else:
                lists = plists[sl][par]
                data = (lists, pts[lists][:, None], sqn[lists][:, None])
            bnd, sup, mask = _evaluate(cols, sqn, frames, data, radius, slack)
            keep = valid & (bnd * (1.0 + slack) >= best)
            if lists is not None:
                # Entries past a parent list's count are padding (copies of its centre support).
                mask &= (np.arange(width)[None, None, None, :]
                         < pcnt[sl][par][:, None, :, None])
            if not keep.any():
                continue
            owner = np.nonzero(keep)
            bnd, sup, mask = bnd[owner], sup[owner], mask[owner]
            c_cen = c_cen[owner]
            cnt = mask.sum(axis=2, dtype=_INDEX)
            gidx = (np.broadcast_to(np.arange(h, dtype=_INDEX), mask.shape) if lists is None
                    else lists[owner[0]])
            prod = cnt.prod(axis=1, dtype=np.int64)
            easy = prod <= _RESOLVE_MAX_TRIPLES
            if easy.any():
                e_lists = _compact(gidx[easy], mask[easy], cnt[easy], sup[easy])
                val, tri = _resolve(pts, e_lists, cnt[easy], prod[easy],
                                    max(_RESOLVE_MAX_TRIPLES, elems // 16))
                work += float(prod[easy].sum())
                if val > best:
                    best, best_t = val, tri
            hard = ~easy
            if not hard.any():
                continue
            c_lists = c_cnt = None
            if cnt[hard].max() <= _LIST_MAX_FRACTION * h:
                c_cnt = cnt[hard]
                c_lists = _compact(gidx[hard], mask[hard], c_cnt, sup[hard])
            pieces.append((c_lists, c_cnt, c_cen[hard], bnd[hard]))
            kids += 8 * int(hard.sum())
        if not stack and open_bound > -np.inf:
            break
        if lo < len(cen):
            stack.append((half, q, None if plists is None else plists[lo:],
                          None if pcnt is None else pcnt[lo:], cen[lo:], pb[lo:]))
        for gr in _merge(pieces):
            stack.append((0.5 * half, 8) + gr)
    # Supports of unit-radius points are at most 1, so 3 bounds F whatever the boxes say.
    return best, max(best, min(open_bound, 3.0)), best_t


def max_circumscribing_prism(points):
    """
    Return the exact maximum circumscribing equilateral prism of a 3-D point set.

    See the module docstring for the method and why it attains the global maximum.

    Parameters
    ----------
    points : (h, 3) float array, input units, input frame
        Hull vertices (any points work; only their hull matters), finite, not coplanar.

    Returns
    -------
    PrismSolution

    Raises
    ------
    InvalidShapeError
        If ``points`` is not a finite (h, 3) array.
    DegenerateShapeError
        If there are fewer than 4 points or they are (numerically) coplanar.

    """
    pts = as_point_array(points, dims=(3,))
    if len(pts) < 4:
        raise DegenerateShapeError(f'need at least 4 non-coplanar points, got {len(pts)}')
    centre = 0.5 * (pts.min(axis=0) + pts.max(axis=0))
    local = pts - centre
    radius = float(np.sqrt(np.einsum('ij,ij->i', local, local).max()))
    if radius == 0.0:
        raise DegenerateShapeError('points are all identical')
    unit = local / radius
    uniq, inverse_first = np.unique(unit, axis=0, return_index=True)
    _check_volume(uniq)
    value, upper, triple = _solve(uniq)
    tri_unit = uniq[triple]
    frame = _procrustes_frames(tri_unit[0][None], tri_unit[1][None], tri_unit[2][None])[0]
    # Re-orthonormalise (polar factor from an SVD is orthonormal to rounding already).
    contact = inverse_first[triple].astype(np.intp)
    dirs = _face_normals(frame[None])[0]
    outer = _SIDE_PER_SUPPORT * value * radius
    bound = _SIDE_PER_SUPPORT * upper * radius * (1.0 + REL_BOUND_ROUNDING)
    arrays = [frame, frame[:, 2].copy(), dirs, contact]
    for arr in arrays:
        arr.setflags(write=False)
    return PrismSolution(outer_side=float(outer), upper_bound=float(bound), frame=arrays[0],
                         axis=arrays[1], directions=arrays[2], contact_indices=arrays[3])


def _check_volume(unit):
    """Raise DegenerateShapeError unless the unit-radius points span 3-D."""
    if len(unit) < 4:
        raise DegenerateShapeError(f'need at least 4 distinct points, got {len(unit)}')
    sv = np.linalg.svd(unit - unit.mean(axis=0), compute_uv=False)
    if sv[2] / math.sqrt(len(unit)) < REL_DEGENERATE:
        raise DegenerateShapeError('points are coplanar: no 3-D prism')
