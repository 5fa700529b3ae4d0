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

1. climbs from a few frames (support vertices for a frame, then the Procrustes frame of those
   vertices; neither step decreases F) to get a good lower bound L;
2. runs a depth-first branch and bound over axis-angle boxes: cubes of half-width w in the
   rotation-vector cube [-pi, pi]^3, split into 8 children, and kept only while they may meet
   the Dirichlet fundamental domain of SO(3) modulo the prism's symmetry group D3 (frames no
   farther from the identity than any of their D3 images).  The exponential map is
   1-Lipschitz for the bi-invariant metric, so every rotation of a box is within d = sqrt(3) w
   of its centre R0 and moves every face normal by at most d;
3. keeps, per box and face, the *candidate* vertices that can be the support somewhere in its
   cap of radius d around the centre normal u0: v qualifies only if
   h(u0) - v.u0 <= |v - v*| chord(d), v* the support at u0 (every support of a direction in
   the cap passes).  A child box lies inside its parent, so its candidates are a subset of
   the parent's: children inherit the lists and deep boxes cost O(candidates), not O(h);
4. bounds F over a box by the sum over faces of the exact maximum of h over the cap, which is
   the largest cap maximum of a candidate, measured from a per-box origin (the least-squares
   meeting point of the centre supports' normal lines: F does not depend on the origin
   because sum_k e_k = 0, and this one makes the bound second order near a Lemma 3
   configuration); boxes whose bound falls below L are discarded;
5. *resolves* a box exactly once its candidate sets are small: the maximum of F over the box
   is then at most the largest P over the candidate triples, and that P is attained, so it
   updates L and closes the box.

Root boxes test all h vertices; to make that cheap the vertices are sorted along a Morton
curve and cut into runs of 16 (clusters with a centre and a radius), so that a root skips the
clusters that can hold no candidate and, when its bound already falls below L, never builds
its lists.  The loops are compiled with numba (``_prism_kernels``); every array they use is
allocated here, so memory stays a small multiple of the hull size.  When every box is
discarded or resolved, max F = L exactly (the reported ``upper_bound`` carries only a
floating-point rounding slack).  A work budget stops pathological inputs (points spread
uniformly on a sphere have ~h^1.5 near-tied local maxima); then the upper bound is the
largest bound of the boxes left open (at most the trivial 3 max |v|) and
``upper_bound > outer_side`` says so; the band search below finishes such spheres exactly.

Smaller hulls may skip the boxes.  Up to ``_ENUM_MAX`` vertices every multiset of three
vertices is scored (exact by the same exchange of maxima).  Up to ``_PRUNED_MAX`` the
enumeration may run after the ascent with bound pruning: with radii r_v = |v - o| about an
origin o, the triangle inequality of the nuclear norm gives
P(i, j, k) <= P2(i, j) + r_k <= r_i + r_j + r_k (P does not depend on o), so with the radii
sorted whole loops and rows stop early.  Within a row a second-order bound (a frame that
turns the third face normal by theta away from the pair's best frame loses at least
s2 (1 - cos theta) of P2) leaves only the third vertices outside a ball, found by one linear
vectorised test; nothing that could beat L is skipped.  The origin is the centroid or the
meeting point of one of the ascent's best triples, whichever leaves the fewest pairs to the
radius test.  The enumeration's work is predicted from an even sample of those pairs, each
given exactly the work the enumeration would spend on it, and it runs only when that is
small (``_PRUNED_PREDICTED``), handing its best triple to the boxes if it runs out of work.

Round hulls (radii about their least-squares sphere centre o at least 0.9 of the largest,
R: points on a sphere, icospheres, UV spheres) may take the *band search* first.  About o,
with a = |v_i - o|, b = |v_j - o| and phi the angle between them,
P2(i, j)^2 = a^2 + b^2 + 2 a b cos(phi - 120 deg), and P(i, j, k) <= P2(i, j) + R.  Since
P2^2 is convex in b, its largest value over b <= R is at b = 0 or b = R, so a pair can
reach the lower bound L only if a >= L - R or cos(phi - 120 deg) >= gamma_i (closed form in
a, R and L): its directions lie in a band about 120 degrees apart, narrow when the radii
are all near R.  The second-order bound above then confines the third vertex to a cap
about the pair's u*.  The unit directions are indexed in rows of equal height (equal
areas), each sorted by longitude with a lookup table, so that a band or a cap is a few
contiguous runs per row, found in closed form (widened by ``REL_DIRECTION_ROUNDING``).
Every multiset i <= j <= k in index order is met once, from its pair (i, j): a vertex's
queries look only at rows from its own down, and, since a multiset that can reach L has its
centroid within sqrt(R^2 - L^2 / 9) of o (P^2 <= 2 tr G = 3 sum |w|^2 - 9 |m|^2), only
vertices not far below o start one, and only rows high enough to complete it are
searched.  Only what a bound proves cannot beat L is skipped, so the search is exact on
any hull; on round ones its work per vertex grows about like sqrt(h) (points spread over
a sphere: about 60 units of 10 ns per vertex at n = 1e3, 380 at n = 1e5).  It runs when
its work, predicted from a sample of vertices (and first from the band areas alone), is
small, and less than the pruned enumeration's for small hulls; past twice its limit it
hands its best triple to the other searches.

The searches can be shared out to threads (the compiled loops release the GIL): the root
boxes, the enumeration's rows past its first few or the band search's vertices are dealt
out in turn, each thread with its own work space and its share of the work budget, all
starting from the ascent's lower bound.  The answer is the largest of theirs, and the
search is complete only when every share is, so exactness does not depend on the thread
count.
"""

from collections import namedtuple
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
import math
import numbers
import os
import threading

import numpy as np

from ..errors import DegenerateShapeError, InvalidParameterError
from ..tolerances import REL_BOUND_ROUNDING, REL_DEGENERATE, REL_DIRECTION_ROUNDING
from ..validation import as_point_array

__all__ = ['MAX_THREADS', 'PrismSolution', 'THREADS_ENV', 'default_threads',
           'max_circumscribing_prism', 'prism_enumeration', 'procrustes_value', 'search_threads',
           'thread_bytes', 'warm_up']

_SQRT3 = math.sqrt(3.0)
_SIDE_PER_SUPPORT = 2.0 / _SQRT3
#: In-plane face normals e_k, (3, 2): only their x and y components are non-zero.
_E2 = np.array([[1.0, 0.0], [-0.5, 0.5 * _SQRT3], [-0.5, -0.5 * _SQRT3]])
_E2.setflags(write=False)

#: Hulls with at most this many vertices are enumerated outright (all unordered triples).
_ENUM_MAX = 120
#: Hulls with at most this many vertices may be enumerated with bound pruning after the
#: ascent, when its work predicted from ``_PRUNED_SAMPLES`` of its pairs is at most
#: ``_PRUNED_PREDICTED`` (work units of about 10 ns, see the kernels: some 13 ms).  Above
#: that the branch and bound was faster on the elongated shapes measured (homer, capsules,
#: needles); below it the enumeration was, often by far (round ones: spheres, icospheres,
#: cylinders, whose near-tied maxima the boxes must all refine).  Past twice its limit it
#: hands its best triple to the branch and bound instead.
_PRUNED_MAX, _PRUNED_PREDICTED, _PRUNED_SAMPLES = 1000, 1.3e6, 256
#: Round hulls (every radius about the origin at least ``_ROUND_RADII`` of the largest: the
#: support function nearly constant, so near-tied maxima everywhere for the boxes to refine)
#: are enumerated up to a larger prediction: points on a sphere, 1.8e6 units (23 ms) in the
#: enumeration, took the boxes 98 ms; elongated shapes of the same prediction (needles,
#: radii 0.2 of the largest) took the boxes half the enumeration's time.
_PRUNED_ROUND_PREDICTED, _ROUND_RADII = 3.0e6, 0.8
#: Work of the pruned enumeration's first rows, searched in the calling thread before the
#: rest is shared out to the threads (about 0.5 ms: waking a thread costs about 0.1 ms).
_PRUNED_SERIAL_WORK = 6.0e4
#: Hulls whose radii about their least-squares sphere centre are all at least this fraction of
#: the largest may take the band search (see ``_prism_kernels``): it runs when its work
#: predicted from ``_BAND_SAMPLES`` vertices is at most ``_BAND_WORK_PER_VERTEX`` units (of
#: about 10 ns) per vertex, times max(1, sqrt(h / 1e4)) (:func:`_band_plan`).  Points on a
#: sphere take about 60 (n = 1e3) to 380 (n = 1e5) units per vertex; as the radii spread,
#: the bands widen and the work tends to the h^2 of plain pair enumeration, where the other
#: searches do better.
_BAND_ROUND, _BAND_SAMPLES, _BAND_WORK_PER_VERTEX = 0.9, 32, 2000.0
#: Farthest least-squares sphere centre, from the unit-radius points' own centre, for which
#: the band search is tried.
_BAND_MAX_CENTRE = 2.0
#: Rows of the band search's direction index per square root of the hull size (rows cost
#: about 15 units each per query, smaller rows save candidates: measured best near this).
_BAND_ROWS_PER_ROOT = 0.26
#: Distinct ascent triples whose meeting points are tried as the pruned enumeration's origin.
_ORIGIN_TRIPLES = 6
#: Triples scored per batch by the numpy enumeration (bounds its memory).
_ENUM_CHUNK = 2048
#: Largest candidate-triple product for which a box is resolved exactly.
_RESOLVE_MAX_TRIPLES = 4096
#: Boxes are tested against the fundamental domain only down to this rotation radius.
_DOMAIN_MIN_RADIUS = 0.1
#: Integer type of the stored candidate lists.
_INDEX = np.int32
#: Work budget of the branch and bound, in vertex-face tests and candidate triples (0.2 to
#: 0.5 s in one thread): only inputs with vast numbers of near-tied maxima reach it.  Round
#: meshes need up to about this much to finish exactly (a 1024-section cylinder 2.8e7, a
#: 32 x 32 UV sphere and a 5-times subdivided icosphere less), so they are certified; points
#: spread over a sphere from about n = 1e4 are not, and their certified gap hardly narrows
#: with more budget (1.8e-4 at n = 1e4 with 1.2e7 or 3e7): the band search takes those.
_WORK_BUDGET = 3.0e7
#: Ascent: vertex-face tests that set the number of starts, and its floor.
_ASCENT_WORK, _ASCENT_MIN_STARTS = 1.0e4, 8
#: Ascent iterations (the alternation stops earlier once no support changes).
_ASCENT_ITERS = 30
#: Candidate-list pool: initial entries per hull vertex and floor; it doubles when full, up
#: to the ceiling per vertex.
_POOL_PER_VERTEX, _POOL_MIN, _POOL_MAX_PER_VERTEX = 4, 1 << 10, 256
#: Largest parent list total (entries over its three faces, and at most h) gathered into
#: contiguous coordinates for its children's loops; larger parents are read through their
#: indices.  Small, to keep the solver's memory a small multiple of the hull's.
_GATHER_MAX = 512
#: Capacity of the depth-first stack (open boxes).
_STACK_MAX = 256
#: Points per cluster (a run of the Morton order) that root boxes and the ascent may skip.
_CLUSTER = 16
#: Boxes per axis of the axis-angle grid of root boxes (and ascent starts).
_ROOT_GRID = 14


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
    search : str
        The search that finished (see the module docstring): 'enumeration', 'band' (round
        hulls), 'pruned' (the pruned enumeration) or 'boxes' (the branch and bound).

    """

    outer_side: float
    upper_bound: float
    frame: np.ndarray
    axis: np.ndarray
    directions: np.ndarray
    contact_indices: np.ndarray
    search: str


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


def _enumerate_triples(pts, chunk):
    """
    Return (best value, (3,) best triple) over all multisets i <= j <= k (numpy, the oracle).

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
    two faces), vectorised in chunks with numpy (independent of the solver's compiled loops).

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
    value, triple = _enumerate_triples(local, _ENUM_CHUNK * 16)
    frame = _procrustes_frames(*(local[triple][:, None, :]))[0]
    return _SIDE_PER_SUPPORT * value, triple, frame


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
    frames = _aa_frames(cen)
    return np.ascontiguousarray(cen[_in_domain(cen, frames, _SQRT3 * half)])


#: Centres of the root boxes (the ascent starts there too) and their frames: fixed, so
#: computed once.
_ROOT_CEN = _grid(_ROOT_GRID)
_ROOT_FRAMES = _aa_frames(_ROOT_CEN)
for _arr in (_ROOT_CEN, _ROOT_FRAMES):
    _arr.setflags(write=False)
del _arr


def _kernels():
    """Import the compiled loops on first use (numba compiles or loads them from its cache)."""
    from . import _prism_kernels
    return _prism_kernels


def _spread_bits(q):
    """Spread the low 10 bits of q (uint64) to every third bit (a Morton-code helper)."""
    q = q & 0x3ff
    q = (q | (q << 16)) & 0x30000ff
    q = (q | (q << 8)) & 0x300f00f
    q = (q | (q << 4)) & 0x30c30c3
    return (q | (q << 2)) & 0x9249249


def _clustered(pts):
    """
    Return (cols, order, clusters): the points in Morton order and its runs of _CLUSTER points.

    cols (3, h) holds pts[order] as columns; clusters (m, 6) rows are (centre x, y, z,
    radius, first, end) in that order: every point of a run lies within the radius (inflated
    by a rounding slack) of the centre.  Temporaries are (h,) arrays only.
    """
    h = len(pts)
    lo = pts.min(axis=0)
    span = max(float((pts.max(axis=0) - lo).max()), 1e-300)
    code = np.zeros(h, dtype=np.uint64)
    for axis in range(3):
        q = ((pts[:, axis] - lo[axis]) * (1023.0 / span)).astype(np.uint64)
        code |= _spread_bits(q) << np.uint64(axis)
    order = np.argsort(code, kind='stable')
    del code, q
    cols = np.ascontiguousarray(pts.T[:, order])
    first = np.arange(0, h, _CLUSTER)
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


def _pruning_origin(cols, frames, values, triples):
    """
    Return (origin (3,), radii (h,) about it, pairs) for the pruned enumeration.

    The candidates are the centroid and the meeting points of the ascent's best few distinct
    triples (two when the hull is large enough for the ascent's fewest starts); the one that
    leaves the fewest pairs to the radius test r_i + 2 r_j >= best is kept (compiled).
    """
    count = _ORIGIN_TRIPLES if len(values) > _ASCENT_MIN_STARTS else 2
    radii = np.empty(cols.shape[1])
    origin, pairs = _kernels().pruning_origin(cols, frames, values, triples, count, radii,
                                              np.empty(cols.shape[1]))
    return origin, radii, pairs


def _sphere_centre(cols, sqn):
    """
    Return the least-squares sphere centre (3,) of the points cols (3, h), or None.

    Fits |v|^2 = 2 v.c + d by its 4 x 4 normal equations (exact for points on a sphere);
    None when they are singular.
    """
    h = cols.shape[1]
    lhs = np.empty((4, 4))
    lhs[:3, :3] = 4.0 * (cols @ cols.T)
    lhs[:3, 3] = lhs[3, :3] = 2.0 * cols.sum(axis=1)
    lhs[3, 3] = h
    rhs = np.append(2.0 * (cols @ sqn), sqn.sum())
    try:
        sol = np.linalg.solve(lhs, rhs)
    except np.linalg.LinAlgError:
        return None
    return sol[:3] if np.all(np.isfinite(sol)) else None


def _band_index(cols, origin, rows_per_root=_BAND_ROWS_PER_ROOT):
    """
    Return (index, order): the band search's direction index of cols (3, h) about origin.

    ``index`` is the tuple of arrays :func:`_prism_kernels.band_search` takes first (the
    vertices in ``order``: by row of equal direction height, then by longitude).  About
    20 bytes per vertex besides the shifted coordinates.
    """
    h = cols.shape[1]
    nrows = max(1, int(round(rows_per_root * math.sqrt(h))))
    x, y, z = (cols[k] - origin[k] for k in range(3))
    radii = np.sqrt(x * x + y * y + z * z)
    z /= radii
    row = np.minimum(((1.0 - z) * (0.5 * nrows)).astype(np.int32), nrows - 1)
    phi = np.arctan2(y, x)
    del x, y
    order = np.lexsort((phi, row)).astype(np.int32)
    radii, phi, row, z = radii[order], phi[order], row[order], z[order]
    shifted = cols[:, order]
    shifted -= origin[:, None]
    start = np.searchsorted(row, np.arange(nrows + 1))
    zlim = np.zeros((4, nrows))
    full = np.flatnonzero(start[1:] > start[:-1])
    zlim[0, full] = np.minimum.reduceat(z, start[full])
    zlim[1, full] = np.maximum.reduceat(z, start[full])
    del z
    across = np.sqrt(np.maximum(0.0, 1.0 - zlim[:2] * zlim[:2]))
    zlim[2:] = np.inf
    np.divide(1.0, across, out=zlim[2:], where=across > 0.0)
    nb = 1 << max(0, math.ceil(math.log2(max(1.0, 0.5 * h / nrows))))
    edges = -math.pi + np.arange(nb + 1) * (2.0 * math.pi / nb)
    edges[-1] = np.inf                  # arctan2 may return pi itself
    bins = np.empty((nrows, nb + 1), dtype=np.int32)
    for q in range(nrows):
        bins[q] = start[q] + np.searchsorted(phi[start[q]:start[q + 1]], edges)
    return (shifted, radii, row, start, zlim, bins), order


def _band_centre(cols, sqn, round_radii, best, max_centre=_BAND_MAX_CENTRE):
    """
    Return (centre, least work) of the band search on a round hull, else None.

    Round: its radii about its least-squares sphere centre are all at least ``round_radii``
    of the largest, and that centre lies within ``max_centre`` of the origin (the points
    have radius at most 1 about it; about a far centre every point set would look round,
    and the shifted coordinates would lose precision).  The least work is the pairs the
    search must test from the lower bound ``best``: the band of vertex i covers a fraction
    sin(120 deg) sin(beta_i) of the directions, and about half of its pairs are searched
    from i.
    """
    centre = _sphere_centre(cols, sqn)
    if centre is None or not np.linalg.norm(centre) <= max_centre:
        return None
    d = cols - centre[:, None]
    radii = np.sqrt(np.einsum('ij,ij->j', d, d))
    del d
    big = radii.max()
    if not radii.min() >= max(round_radii, REL_DEGENERATE) * big:
        return None
    t = best / (1.0 + REL_BOUND_ROUNDING) - big
    g = np.clip((t * t - radii * radii - big * big) / (2.0 * radii * big), -1.0, 1.0)
    beta = np.where(radii < t, np.arccos(g), math.pi)
    area = 0.5 * (np.cos(np.maximum(0.0, 2.0 * math.pi / 3.0 - beta))
                  - np.cos(np.minimum(math.pi, 2.0 * math.pi / 3.0 + beta)))
    return centre, 0.5 * cols.shape[1] * float(area.sum())


#: What :func:`_band_plan` learnt: the predicted work, the index and its order (None when
#: the band search should not run), and the lower bound its sample raised, with the triple
#: (columns of cols) that attains it, or None if it did not raise it.
_BandPlan = namedtuple('_BandPlan', 'predicted index order best triple')


def _band_plan(cols, round_hull, best, per_vertex, rival):
    """
    Return the band search's :data:`_BandPlan`, or None when its least work rules it out.

    It should run on a round hull (``round_hull`` from :func:`_band_centre`) only when its
    work is predicted to be at most ``per_vertex`` times h times max(1, sqrt(h / 1e4)) (its
    work per vertex grows like sqrt(h) on a sphere) and less than ``rival`` (another
    search's): first from its least work, before the index is built, then from a sample of
    its vertices, whose search may raise the lower bound ``best``.
    """
    h = cols.shape[1]
    centre, least = round_hull
    limit = min(per_vertex * h * max(1.0, math.sqrt(h / 1e4)), rival)
    if not least <= limit:
        return None
    index, order = _band_index(cols, centre)
    found = np.full(3, -1, dtype=np.int64)
    predicted, raised = _kernels().band_work(*index, best, found, REL_BOUND_ROUNDING,
                                             REL_DIRECTION_ROUNDING, _BAND_SAMPLES, limit)
    triple = order[found] if found[0] >= 0 and raised > best else None
    if not predicted <= limit:
        return _BandPlan(predicted, None, None, max(best, raised), triple)
    return _BandPlan(predicted, index, order, max(best, raised), triple)


def _pruned_plan(cols, frames, values, triples, best):
    """
    Return (predicted work, shifted, sorted radii, order) of the pruned enumeration.

    Radii about an origin where the lines of action of a near-optimal triple meet (P is then
    the sum of its contacts' radii) or about the centroid; the one leaving fewest pairs to
    the radius test prunes best (for symmetric shapes, with several optima, it is not always
    the best triple's).  The work is predicted from a sample of its pairs (about 50 us).
    """
    h = cols.shape[1]
    origin, radii, _ = _pruning_origin(cols, frames, values, triples)
    by_radius = np.argsort(-radii, kind='stable')
    shifted = cols[:, by_radius] - origin[:, None]
    sorted_radii = np.ascontiguousarray(radii[by_radius])
    del radii
    predicted = _kernels().pruned_work(shifted, sorted_radii, best, REL_BOUND_ROUNDING,
                                       _PRUNED_SAMPLES, np.empty(h), np.empty((5, 1)))
    return predicted, shifted, sorted_radii, by_radius


def _band_run(plan, best, threads, budget):
    """
    Run the band search of a :func:`_band_plan`, its vertices shared out to threads.

    Returns (value, triple in the plan's columns or None, complete).
    """
    kern = _kernels()
    index, order = plan.index, plan.order

    def share(args):
        first, share_budget = args
        found = np.full(3, -1, dtype=np.int64)
        value, stop, _ = kern.band_search(*index, best, found, REL_BOUND_ROUNDING,
                                          REL_DIRECTION_ROUNDING, share_budget, first, threads)
        return value, found, stop

    value, triple, complete = best, None, True
    for v, found, stop in _in_threads(share, [(t, budget / threads) for t in range(threads)]):
        if found[0] >= 0 and v > value:
            value, triple = v, order[found]
        complete = complete and stop < 0
    return value, triple, complete


def _solve(pts, enum_max=_ENUM_MAX, pruned_max=_PRUNED_MAX,
           pruned_predicted=_PRUNED_PREDICTED, pruned_work=None, threads=None,
           pruned_serial=_PRUNED_SERIAL_WORK, band_round=_BAND_ROUND,
           band_per_vertex=_BAND_WORK_PER_VERTEX, band_work=None, band_centre=_BAND_MAX_CENTRE,
           spare_bytes=math.inf):
    """
    Return (value, upper, triple, search) of max F for unit-radius points (h, 3).

    ``search`` names the search that finished: 'enumeration', 'band', 'pruned' or 'boxes'.

    Up to ``enum_max`` vertices: the enumeration.  Else, after the ascent and up to
    ``pruned_max`` vertices, the pruned enumeration when its predicted work is at most
    ``pruned_predicted`` (``_PRUNED_ROUND_PREDICTED`` if larger, for round hulls), stopped
    after ``pruned_work`` (None: twice that limit; its best triple then seeds the branch
    and bound); else the branch and bound.  Both share their rows or root boxes out
    to ``threads`` threads (None: :func:`default_threads`), each with its share of the work;
    the pruned enumeration only past its first ``pruned_serial`` work.  Before those, round
    hulls (radii about their sphere centre, within ``band_centre`` of the origin, at least
    ``band_round`` of the largest) take the band search when its predicted work is at most
    ``band_per_vertex`` per vertex (more past 1e4 vertices, see :func:`_band_plan`), stopped
    after ``band_work`` (None: twice the larger of the prediction and ``band_per_vertex``
    h; its best triple then seeds the rest).  Threads past the first are spent only while
    their work space fits in ``spare_bytes`` (:func:`search_threads`).
    """
    kern = _kernels()
    h = len(pts)
    best_t = np.zeros(3, dtype=np.int64)
    if h <= enum_max:
        value = kern.enumerate_triples(np.ascontiguousarray(pts.T, dtype=float), best_t,
                                       np.empty(h))
        return value, value, best_t, 'enumeration'
    threads = search_threads(default_threads() if threads is None else threads, h, spare_bytes)
    cols, order, clusters = _clustered(np.asarray(pts, dtype=float))
    sqn = np.einsum('ij,ij->j', cols, cols)
    # The ascent climbs from an evenly spread subset of the root centres.
    starts = max(_ASCENT_MIN_STARTS, min(len(_ROOT_FRAMES), int(_ASCENT_WORK // (3 * h))))
    pick = np.linspace(0, len(_ROOT_FRAMES) - 1, starts).round().astype(np.intp)
    frames = _ROOT_FRAMES[pick].copy()
    values = np.empty(starts)
    triples = np.empty((starts, 3), dtype=np.int64)
    kern.ascent(cols, clusters, frames, _ASCENT_ITERS, values, triples)
    r = int(np.argmax(values))
    best = float(values[r])
    best_t[:] = triples[r]
    pruned = _pruned_plan(cols, frames, values, triples, best) if h <= pruned_max else None
    round_hull = _band_centre(cols, sqn, band_round, best, band_centre)
    plan = None
    if round_hull is not None:
        # Small hulls may do better in the pruned enumeration: the predictions decide (its
        # arrays are dropped meanwhile, and rebuilt if it wins, to keep the peak memory low).
        rival = math.inf if pruned is None else pruned[0]
        pruned = None
        plan = _band_plan(cols, round_hull, best, band_per_vertex, rival)
        del round_hull
        if plan is not None and plan.triple is not None:
            best, best_t = plan.best, plan.triple
        if plan is not None and plan.index is None:
            plan = None
        if plan is None and rival < math.inf:
            pruned = _pruned_plan(cols, frames, values, triples, best)
    if plan is not None:
        budget = (2.0 * max(plan.predicted, band_per_vertex * h) if band_work is None
                  else band_work)
        value, found, complete = _band_run(plan, best, threads['band'], budget)
        if found is not None and value > best:
            best, best_t = value, found
        if complete:
            return best, best, order[best_t], 'band'
        del plan
    if pruned is not None:
        predicted, shifted, sorted_radii, by_radius = pruned
        del pruned
        limit = pruned_predicted
        if sorted_radii[-1] >= _ROUND_RADII * sorted_radii[0]:
            limit = max(limit, _PRUNED_ROUND_PREDICTED)
        if pruned_work is None:
            pruned_work = 2.0 * limit
        if predicted <= limit:

            def rows(share):
                first, step, budget, floor = share
                found = np.full(3, -1, dtype=np.int64)
                value, stop, _ = kern.enumerate_pruned(
                    shifted, sorted_radii, floor, found, REL_BOUND_ROUNDING, budget,
                    np.empty(h), np.empty((5, h)), first, step)
                return value, found, stop

            # The first rows in this thread (most inputs finish there: a second thread's
            # wake-up would cost more than it saves), the rest shared out.
            serial = min(pruned_work, pruned_serial)
            outcomes = [rows((0, 1, serial, best))]
            stop = outcomes[0][2]
            if 0 <= stop and serial < pruned_work:
                share = threads['pruned']
                rest = (pruned_work - serial) / share
                floor = max(best, outcomes[0][0])
                outcomes += _in_threads(rows, [(stop + t, share, rest, floor)
                                               for t in range(share)])
            for value, found, stop in outcomes:
                if found[0] >= 0 and value > best:
                    best, best_t = value, by_radius[found]
            # Complete when the last phase (the first alone, or every share of the second)
            # searched all its rows.
            last = outcomes[1:] if len(outcomes) > 1 else outcomes
            if all(o[2] < 0 for o in last):
                return best, best, order[best_t], 'pruned'
        del by_radius, shifted, sorted_radii   # the branch and bound's memory comes next

    def boxes(first):
        return _branch_and_bound(cols, sqn, clusters, first, threads['boxes'], best,
                                 best_t.copy(), _WORK_BUDGET / threads['boxes'])

    upper = best
    for status, value, found, open_bound in _in_threads(boxes, range(threads['boxes'])):
        if value > best:
            best, best_t = value, found
        if status != kern.DONE:
            # Supports of unit-radius points are at most 1, so 3 bounds F whatever the boxes
            # say.
            upper = max(upper, min(open_bound, 3.0))
    return best, max(best, upper), order[best_t], 'boxes'


def _branch_and_bound(cols, sqn, clusters, first, step, best, best_t, budget):
    """
    Run the branch and bound over the root boxes first, first + step, ...; own work space.

    Returns (status, best, best_t, largest open bound when not done).  The candidate pool
    doubles when it fills, up to its ceiling.
    """
    kern = _kernels()
    h = cols.shape[1]
    roots, root_frames = _root_share(first, step)
    pool_size = _POOL_PER_VERTEX * h + _POOL_MIN
    flags = np.empty(h + 3 * len(clusters), dtype=bool)
    work = np.empty((3, h))
    ibuf = np.empty(h, dtype=_INDEX)
    fstack = np.empty((_STACK_MAX, 5))
    istack = np.empty((_STACK_MAX, 6), dtype=np.int64)
    gbuf = np.empty((4, min(h, _GATHER_MAX)))
    caps = np.empty(gbuf.shape[1])
    root_bounds = np.empty(len(roots))
    result = np.zeros(4)
    while True:
        pool = np.empty(pool_size, dtype=_INDEX)
        status, best = kern.branch_and_bound(
            cols, sqn, ibuf, clusters, roots, root_frames, math.pi / _ROOT_GRID, _D3,
            _DOMAIN_MIN_RADIUS, REL_BOUND_ROUNDING, _RESOLVE_MAX_TRIPLES, budget, best, best_t,
            pool, fstack, istack, work, flags, gbuf, caps, root_bounds, result)
        if status != kern.POOL_FULL or pool_size >= _POOL_MAX_PER_VERTEX * h + _POOL_MIN:
            break
        del pool
        pool_size *= 2
    return status, best, best_t, float(result[1])


def thread_bytes(h):
    """
    Return the bytes of work space one thread of the search over h hull vertices allocates.

    The branch and bound's (the larger; the pruned enumeration needs 48 h): the initial
    candidate pool, scratch rows, flags, stacks, gather buffer and root bounds, as
    :func:`_branch_and_bound` allocates them.  Each thread past the first adds this much.
    """
    index = np.dtype(_INDEX).itemsize
    gather = min(h, _GATHER_MAX)
    clusters = -(-h // _CLUSTER)
    return (index * (_POOL_PER_VERTEX * h + _POOL_MIN) + 8 * 3 * h + (h + 3 * clusters)
            + index * h + 8 * 5 * _STACK_MAX + 8 * 6 * _STACK_MAX + 8 * 5 * gather
            + 8 * len(_ROOT_CEN))


def search_threads(threads, h, spare_bytes=math.inf):
    """
    Return the threads each search of an h-vertex hull uses, out of ``threads``.

    Every thread past the first brings its own work space: the branch and bound's
    :func:`thread_bytes`, the pruned enumeration's 48 h bytes, the band search's a few
    dozen.  They are spent only while that fits in ``spare_bytes``, so that a plan's peak
    memory stays a small multiple of its input.  Returns {'band', 'pruned', 'boxes'}: counts.
    """
    def within(per_thread):
        if spare_bytes == math.inf:
            return threads
        return max(1, min(threads, 1 + int(spare_bytes // per_thread)))

    return {'band': threads, 'pruned': within(48 * h), 'boxes': within(thread_bytes(h))}


def _root_share(first, step):
    """
    Return the root boxes first, first + step, ... (centres, frames): contiguous, cached.

    Always copies: the kernels then see writable arrays whatever the share (a read-only
    array would be a new type to numba, compiled again).
    """
    key = (first, step)
    if key not in _ROOT_SHARES:
        _ROOT_SHARES[key] = (np.array(_ROOT_CEN[first::step]),
                             np.array(_ROOT_FRAMES[first::step]))
    return _ROOT_SHARES[key]


#: Root-box shares by (first, step), built on first use.
_ROOT_SHARES = {}


def default_threads():
    """
    Return the threads a 3-D solve uses by default: the usable cores, at most ``MAX_THREADS``.

    The compiled loops release the GIL, so the root boxes (or the pruned enumeration's rows)
    are searched in parallel.  ``GRASP_PLANNER_THREADS`` in the environment overrides it.
    """
    env = os.environ.get(THREADS_ENV, '').strip()
    if env:
        try:
            return max(1, min(MAX_THREADS, int(env)))
        except ValueError:
            pass
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:                    # not on Linux
        cores = os.cpu_count() or 1
    return max(1, min(MAX_THREADS, cores))


#: Most threads a 3-D solve shares its search out to.
MAX_THREADS = 2
#: Environment variable that overrides :func:`default_threads`.
THREADS_ENV = 'GRASP_PLANNER_THREADS'


def _in_threads(fn, args):
    """
    Return [fn(a) for a in args], the first in this thread and the others in the pool.

    The first time a kind of fn runs in a process they run in turn: numba loads a kernel from
    its cache on its first call, and threads starting together would only wait on that.
    """
    args = list(args)
    if len(args) == 1 or fn.__qualname__ not in _STARTED:
        _STARTED.add(fn.__qualname__)
        return [fn(a) for a in args]
    pool = _thread_pool(len(args) - 1)
    futures = [pool.submit(fn, a) for a in args[1:]]
    try:
        first = fn(args[0])
    finally:
        rest = [f.result() for f in futures]
    return [first] + rest


def _thread_pool(workers):
    """Return the shared worker pool (created on first use, grown when more are needed)."""
    global _POOL
    with _POOL_LOCK:
        if _POOL is None or _POOL[0] < workers:
            if _POOL is not None:
                _POOL[1].shutdown(wait=False)
            _POOL = (workers, ThreadPoolExecutor(max_workers=workers,
                                                 thread_name_prefix='grasp_prism'))
        return _POOL[1]


def _forget_pool():
    """Drop the pool in a forked child: its worker threads were not forked with it."""
    global _POOL, _POOL_LOCK
    _POOL = None
    _POOL_LOCK = threading.Lock()


_POOL = None
_POOL_LOCK = threading.Lock()
#: Kinds of work (qualified names) that have run once in this process (see _in_threads).
_STARTED = set()
if hasattr(os, 'register_at_fork'):
    os.register_at_fork(after_in_child=_forget_pool)


def max_circumscribing_prism(points, distinct=False, threads=None, spare_bytes=None):
    """
    Return the exact maximum circumscribing equilateral prism of a 3-D point set.

    See the module docstring for the method and why it attains the global maximum.

    Parameters
    ----------
    points : (h, 3) float array, input units, input frame
        Hull vertices (any points work; only their hull matters), finite, not coplanar.
    distinct : bool
        The points are known to be pairwise distinct (hull vertices from qhull): skip the
        de-duplication (a sort of the rows).  Duplicates would stay correct, only slower.
    threads : int or None
        Threads the search is shared out to (at least 1; None: :func:`default_threads`).
        The answer is the same; only the wall time changes.
    spare_bytes : float or None
        Memory, bytes, that threads past the first may spend on their own work space
        (None: no limit; see :func:`search_threads`).  The planner passes its input's size.

    Returns
    -------
    PrismSolution

    Raises
    ------
    InvalidShapeError
        If ``points`` is not a finite (h, 3) array.
    DegenerateShapeError
        If there are fewer than 4 points or they are (numerically) coplanar.
    InvalidParameterError
        If ``threads`` is not None or a positive integer, or ``spare_bytes`` not None or
        a non-negative number.

    """
    bad_spare = spare_bytes is not None and (
        isinstance(spare_bytes, bool) or not isinstance(spare_bytes, numbers.Real)
        or not spare_bytes >= 0)
    if bad_spare:
        raise InvalidParameterError(
            f'spare_bytes must be a non-negative number or None, got {spare_bytes!r}')
    if threads is not None:
        if (isinstance(threads, bool) or not isinstance(threads, numbers.Integral)
                or threads < 1):
            raise InvalidParameterError(f'threads must be a positive integer, got {threads!r}')
        threads = int(threads)
    pts = as_point_array(points, dims=(3,))
    if len(pts) < 4:
        raise DegenerateShapeError(f'need at least 4 non-coplanar points, got {len(pts)}')
    centre = 0.5 * (pts.min(axis=0) + pts.max(axis=0))
    unit = pts - centre
    radius = float(np.sqrt(np.einsum('ij,ij->i', unit, unit).max()))
    if radius == 0.0:
        raise DegenerateShapeError('points are all identical')
    unit /= radius
    if distinct:
        uniq, inverse_first = unit, np.arange(len(unit))
    else:
        uniq, inverse_first = np.unique(unit, axis=0, return_index=True)
    _check_volume(uniq)
    spare = math.inf if spare_bytes is None else spare_bytes
    value, upper, triple, search = _solve(uniq, threads=threads, spare_bytes=spare)
    # The Procrustes frame of the winning triple (closed-form polar factor, compiled).
    frame = np.empty((3, 3))
    _kernels().triple_frame(np.ascontiguousarray(uniq[triple].T), 0, 1, 2, frame)
    contact = inverse_first[triple].astype(np.intp)
    dirs = _E2 @ frame[:, :2].T
    outer = _SIDE_PER_SUPPORT * value * radius
    bound = _SIDE_PER_SUPPORT * upper * radius * (1.0 + REL_BOUND_ROUNDING)
    arrays = [frame, frame[:, 2].copy(), dirs, contact]
    for arr in arrays:
        arr.setflags(write=False)
    return PrismSolution(outer_side=float(outer), upper_bound=float(bound), frame=arrays[0],
                         axis=arrays[1], directions=arrays[2], contact_indices=arrays[3],
                         search=search)


def warm_up():
    """
    Load the solver's compiled loops now (from numba's on-disk cache, else compile them).

    The first 3-D solve of a process otherwise pays it: about 0.8 s from the cache, about
    24 s when compiling (once per install).  Runs each solver path once on a fixed point
    set; later calls return at once.
    """
    global _WARM
    if _WARM:
        return
    pts = np.random.default_rng(0).normal(size=(400, 3))
    pts /= np.linalg.norm(pts, axis=1, keepdims=True)
    max_circumscribing_prism(pts[:8], distinct=True)             # enumeration
    _solve(pts, pruned_max=0, band_round=math.inf)               # branch and bound
    _solve(pts, pruned_predicted=math.inf, pruned_serial=0.0,    # pruned enumeration
           band_round=math.inf)
    _solve(pts, pruned_max=0)                                    # band search
    _WARM = True


#: Whether :func:`warm_up` has run in this process.
_WARM = False


def _check_volume(unit):
    """Raise DegenerateShapeError unless the unit-radius points span 3-D."""
    if len(unit) < 4:
        raise DegenerateShapeError(f'need at least 4 distinct points, got {len(unit)}')
    sv = np.linalg.svd(unit - unit.mean(axis=0), compute_uv=False)
    if sv[2] / math.sqrt(len(unit)) < REL_DEGENERATE:
        raise DegenerateShapeError('points are coplanar: no 3-D prism')
