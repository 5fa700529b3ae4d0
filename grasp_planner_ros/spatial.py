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

"""Exact maximum circumscribing equilateral prism of a 3-D point set (paper section 5.2).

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
2. runs a branch and bound over a fundamental domain of SO(3) modulo the prism's symmetry
   group D3 (ZYZ Euler angles phi in [-pi, pi], psi in [0, pi/2], theta in [0, 2 pi/3]).  A
   box of half-widths w moves every face normal by at most d = w_phi + w_psi + w_theta
   (bi-invariant metric, triangle inequality).  Over a box, each face's support is at most the
   exact maximum of h over the spherical cap of radius d around the centre normal, measured
   from a per-box origin (F does not depend on the origin because sum_k e_k = 0), and boxes
   whose summed cap maxima fall below L are discarded;
3. *resolves* a box exactly once, for every face, the vertices that can be the support
   somewhere in its cap are few: v qualifies only if h(u0) - v.u0 <= |v - v*| chord(d), v* the
   support at the centre u0.  The maximum of F over the box is then at most the largest P over
   the candidate triples, and that P is attained, so it updates L and closes the box.

When every box is discarded or resolved, max F = L exactly (the reported ``upper_bound``
carries only a floating-point rounding slack).  A work budget stops pathological inputs
(points spread uniformly on a sphere have ~h^1.5 near-tied local maxima); then the upper bound
is the largest bound of the boxes left open and ``upper_bound > outer_side`` says so.  Small
hulls are enumerated outright, which is exact by the same exchange of maxima.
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
_ENUM_MAX = 36
#: Largest candidate-triple product for which a box is resolved exactly.
_RESOLVE_MAX_TRIPLES = 512
#: Boxes are only tested for resolution once their radius d is below this (radians).
_RESOLVE_MAX_RADIUS = 0.25
#: Work budget of the branch and bound, in vertex-face evaluations per hull vertex.
_WORK_PER_VERTEX = 1.0e4
#: Work budget floor, in vertex-face evaluations.
_WORK_MIN = 2.0e7
#: Work budget ceiling, in vertex-face evaluations.
_WORK_MAX = 5.0e7
#: Ascent: vertex-face evaluations per iteration that set the number of starts, and its floor.
_ASCENT_WORK, _ASCENT_MIN_STARTS = 2.0e7, 8
#: Ascent iterations (the alternation stops earlier once no support changes).
_ASCENT_ITERS = 30
#: Elements (floats) of one batched work array; bounds peak memory.
_CHUNK_MIN, _CHUNK_PER_VERTEX, _CHUNK_MAX = 4096, 6, 1 << 18
#: Initial grid of Euler boxes: phi, psi, theta counts.
_GRID0 = 8


@dataclass(frozen=True)
class PrismSolution:
    """The maximum circumscribing equilateral prism, in the input's frame and units.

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
    """Return max_R sum_k v_k.(R e_k) for vertex triples, the paper's constant-time check.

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
    cross = np.cross(m1, m2)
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
    """Return (best value, (3,) best triple) over all multisets i <= j <= k.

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
    """Return the paper's O(h^3) optimum by enumerating vertex triples (reference oracle).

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


def _box_bounds(pts, sqn, frames, radius):
    """Bound F over boxes of rotation radius ``radius`` about the frames (m, 3, 3).

    Returns (bounds (m,), support indices at the centres (m, 3), centre normals (m, 3, 3)).
    """
    h = len(pts)
    m = len(frames)
    normals = _face_normals(frames)
    cd, sd = math.cos(radius), math.sin(radius)
    bounds = np.empty(m)
    sup = np.empty((m, 3), dtype=np.intp)
    step = max(1, _chunk_elems(h) // (3 * h))
    for lo in range(0, m, step):
        u = normals[lo:lo + step]                        # (c, 3, 3)
        c = len(u)
        s = (pts @ u.reshape(-1, 3).T).reshape(h, c, 3)  # v.u_k
        i = np.argmax(s, axis=0)                         # (c, 3)
        sup[lo:lo + c] = i
        # Per-box origin t: least-squares point of the three support normal lines, which makes
        # the cap bound second order near a Lemma 3 configuration.
        vs = pts[i]                                      # (c, 3, 3)
        proj = vs - np.einsum('cki,cki->ck', vs, u)[:, :, None] * u
        rhs = proj.sum(axis=1)
        a = frames[lo:lo + c, :, 2]
        # (sum_k (I - u_k u_k^T)) t = rhs, with sum_k u_k u_k^T = 1.5 (I - a a^T).
        t = (rhs - 0.5 * np.einsum('ci,ci->c', a, rhs)[:, None] * a) / 1.5
        tu = np.einsum('ci,cki->ck', t, u)
        ww = sqn[:, None] - 2.0 * (pts @ t.T) + np.einsum('ci,ci->c', t, t)[None, :]
        np.maximum(ww, 0.0, out=ww)
        wn = np.sqrt(ww)                                 # |v - t|, (h, c)
        s -= tu[None]                                    # (v - t).u_k
        perp = ww[:, :, None] - s * s
        np.maximum(perp, 0.0, out=perp)
        np.sqrt(perp, out=perp)
        val = s * cd + perp * sd
        inside = s >= wn[:, :, None] * cd
        np.copyto(val, np.broadcast_to(wn[:, :, None], val.shape), where=inside)
        bounds[lo:lo + c] = val.max(axis=0).sum(axis=1)
    return bounds, sup, normals


def _resolve_boxes(pts, sqn, sup, normals, radius, slack):
    """Resolve the boxes whose candidate-triple products are small.

    Returns (best P, its triple or None, boolean (m,) mask of the boxes left unresolved, work).
    """
    h = len(pts)
    m = len(sup)
    chord = 2.0 * math.sin(0.5 * min(radius, math.pi))
    hard = np.ones(m, dtype=bool)
    best, best_t, work = -1.0, None, 0.0
    step = max(1, _chunk_elems(h) // (3 * h))
    for lo in range(0, m, step):
        u = normals[lo:lo + step]
        c = len(u)
        vs = pts[sup[lo:lo + step]]                      # (c, 3, 3)
        s = (pts @ u.reshape(-1, 3).T).reshape(h, c, 3)
        h0 = np.einsum('cki,cki->ck', vs, u)
        d2 = (sqn[:, None, None] - 2.0 * (pts @ vs.reshape(-1, 3).T).reshape(h, c, 3)
              + np.einsum('cki,cki->ck', vs, vs)[None])
        np.maximum(d2, 0.0, out=d2)
        np.sqrt(d2, out=d2)
        d2 *= chord
        d2 += slack
        s -= h0[None]
        s += d2
        mask = s >= 0.0                                  # h(u0) - v.u0 <= |v - v*| chord + slack
        cnt = mask.sum(axis=0)                           # (c, 3)
        prod = cnt.prod(axis=1)
        easy = prod <= _RESOLVE_MAX_TRIPLES
        hard[lo:lo + c] = ~easy
        if not easy.any():
            continue
        val, tri = _best_candidate_triple(pts, mask[:, easy], cnt[easy], prod[easy])
        work += float(prod[easy].sum())
        if val > best:
            best, best_t = val, tri
    return best, best_t, hard, work


def _best_candidate_triple(pts, mask, cnt, prod):
    """Return (max P, triple) over the per-box Cartesian products of candidate sets.

    mask : (h, e, 3) bool candidates; cnt : (e, 3) their counts; prod : (e,) products.
    """
    vert = np.nonzero(np.transpose(mask, (1, 2, 0)))[2]   # sorted by box, then face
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
    return float(val[r]), np.array([ia[r], ib[r], ic[r]])


def _aa_frames(r):
    """Return the rotations exp([r]x), (m, 3, 3), of axis-angle vectors r (m, 3) (Rodrigues)."""
    th = np.sqrt(np.einsum('ij,ij->i', r, r))
    safe = np.where(th > 0.0, th, 1.0)
    k = r / safe[:, None]
    a = np.sin(th)[:, None, None]
    b = (1.0 - np.cos(th))[:, None, None]
    kx = np.zeros((len(r), 3, 3))
    kx[:, 0, 1], kx[:, 0, 2], kx[:, 1, 2] = -k[:, 2], k[:, 1], -k[:, 0]
    kx[:, 1, 0], kx[:, 2, 0], kx[:, 2, 1] = k[:, 2], -k[:, 1], k[:, 0]
    return np.eye(3)[None] + a * kx + b * (kx @ kx)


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
    """Return a mask of the boxes that may meet the fundamental domain of SO(3) / D3.

    The domain is the set of frames no farther from the identity than any of their D3 images
    (a Dirichlet domain, one representative per class).  A box of rotation radius ``radius``
    about R0 lies outside it when some image R0 S is closer to I by more than 2 radius, or when
    every axis-angle vector of the box has norm above pi.
    """
    ang0 = np.sqrt(np.einsum('ij,ij->i', centres, centres))
    own = _angle_from_trace(np.trace(frames, axis1=1, axis2=2))
    tr = np.einsum('mij,sji->ms', frames, _D3)
    other = _angle_from_trace(tr).min(axis=1)
    return (own - other <= 2.0 * radius) & (ang0 - radius <= math.pi)


def _solve(pts, enum_max=_ENUM_MAX):
    """Return (value, upper, triple) of max F for unit-radius points (h, 3)."""
    h = len(pts)
    slack = REL_BOUND_ROUNDING
    if h <= enum_max:
        value, triple = _enumerate_triples(pts, _chunk_elems(h) * 4)
        return value, value, triple
    sqn = np.einsum('ij,ij->i', pts, pts)
    count = _GRID0
    half = math.pi / count
    axis = -math.pi + half * (2.0 * np.arange(count) + 1.0)
    cen = np.stack(np.meshgrid(axis, axis, axis, indexing='ij'), axis=-1).reshape(-1, 3)
    frames = _aa_frames(cen)
    keep = _in_domain(cen, frames, math.sqrt(3.0) * half)
    cen, frames = cen[keep], frames[keep]
    # Large hulls climb from an evenly spread subset of the starts only (cost ~ starts * h).
    starts = max(_ASCENT_MIN_STARTS, min(len(frames), int(_ASCENT_WORK // (3 * h))))
    pick = np.linspace(0, len(frames) - 1, starts).round().astype(np.intp)
    values, triples, _ = _ascent(pts, frames[pick].copy())
    r = int(np.argmax(values))
    best, best_t = float(values[r]), triples[r].copy()
    budget = min(max(_WORK_MIN, _WORK_PER_VERTEX * h), _WORK_MAX)
    work = 0.0
    open_bound = -np.inf
    offs = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)], float)
    parent_bound = 3.0       # every support of the unit-radius points is at most 1
    while len(cen):
        radius = math.sqrt(3.0) * half
        if work + 3.0 * h * len(cen) > budget:
            # Children are bounded by their parents' bounds, already computed.
            open_bound = min(parent_bound, 3.0)
            break
        work += 3.0 * h * len(cen)
        bnd, sup, normals = _box_bounds(pts, sqn, frames, radius)
        keep = bnd * (1.0 + slack) >= best
        cen, bnd, sup, normals = cen[keep], bnd[keep], sup[keep], normals[keep]
        if len(cen) and radius <= _RESOLVE_MAX_RADIUS:
            work += 3.0 * h * len(cen)
            val, tri, hard, extra = _resolve_boxes(pts, sqn, sup, normals, radius, slack)
            work += extra
            if val > best:
                best, best_t = val, tri
            cen, bnd = cen[hard], bnd[hard]
        if len(cen):
            parent_bound = float(bnd.max())
            half *= 0.5
            cen = (cen[:, None, :] + half * offs[None]).reshape(-1, 3)
            frames = _aa_frames(cen)
            keep = _in_domain(cen, frames, math.sqrt(3.0) * half)
            cen, frames = cen[keep], frames[keep]
    return best, max(best, open_bound), best_t


def max_circumscribing_prism(points):
    """Return the exact maximum circumscribing equilateral prism of a 3-D point set.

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
