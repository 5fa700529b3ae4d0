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
Compiled loops of the exact prism solver (numba); the method is documented in ``spatial``.

Every array is allocated by the caller (so that memory stays visible and bounded) and passed
in; these functions only loop.  Conventions: ``cols`` (3, h) float64 holds the unit-radius
vertices as columns (vertex v is cols[:, v]), ``sqn`` (h,) their squared norms, frames
(3, 3) rotations whose first two columns span the grip plane, face k's outward normal
u_k = R e_k with e_k = (cos 2 pi k/3, sin 2 pi k/3, 0).
"""

import math

from numba import njit
import numpy as np

_SQRT3 = math.sqrt(3.0)
_EX = (1.0, -0.5, -0.5)
_EY = (0.0, 0.5 * _SQRT3, -0.5 * _SQRT3)

#: Status codes of :func:`branch_and_bound`.
DONE, BUDGET, POOL_FULL = 0, 1, 2
#: Floating-point flags of the vectorised loops: no NaN or infinity occurs there, and
#: reassociation or contraction changes a result by a few ulp, far below the bounds' rounding
#: slack (``REL_BOUND_ROUNDING``).  Approximate functions and reciprocals stay off.
_FAST = {'nnan', 'ninf', 'nsz', 'contract', 'reassoc'}


@njit(cache=True, nogil=True)
def aa_frame(cx, cy, cz, out):
    """Write exp([c]x), the rotation of axis-angle vector c, into out (3, 3) (Rodrigues)."""
    th = math.sqrt(cx * cx + cy * cy + cz * cz)
    if th > 0.0:
        x, y, z = cx / th, cy / th, cz / th
    else:
        x, y, z = 1.0, 0.0, 0.0
    c = math.cos(th)
    a = math.sin(th)
    b = 1.0 - c
    out[0, 0] = c + b * x * x
    out[0, 1] = b * x * y - a * z
    out[0, 2] = b * x * z + a * y
    out[1, 0] = b * x * y + a * z
    out[1, 1] = c + b * y * y
    out[1, 2] = b * y * z - a * x
    out[2, 0] = b * x * z - a * y
    out[2, 1] = b * y * z + a * x
    out[2, 2] = c + b * z * z


@njit(cache=True, nogil=True)
def face_normals(frame, u):
    """Write u_k = R e_k into the rows of u (3, 3)."""
    for k in range(3):
        for i in range(3):
            u[k, i] = frame[i, 0] * _EX[k] + frame[i, 1] * _EY[k]


@njit(cache=True, nogil=True)
def triple_value(cols, a, b, c):
    """Return P(a, b, c) = sigma_1(M) + sigma_2(M), M = sum_k v_k e_k^T (vertex indices)."""
    x1 = cols[0, a] - 0.5 * (cols[0, b] + cols[0, c])
    y1 = cols[1, a] - 0.5 * (cols[1, b] + cols[1, c])
    z1 = cols[2, a] - 0.5 * (cols[2, b] + cols[2, c])
    x2 = 0.5 * _SQRT3 * (cols[0, b] - cols[0, c])
    y2 = 0.5 * _SQRT3 * (cols[1, b] - cols[1, c])
    z2 = 0.5 * _SQRT3 * (cols[2, b] - cols[2, c])
    cx = y1 * z2 - z1 * y2
    cy = z1 * x2 - x1 * z2
    cz = x1 * y2 - y1 * x2
    tr = x1 * x1 + y1 * y1 + z1 * z1 + x2 * x2 + y2 * y2 + z2 * z2
    return math.sqrt(tr + 2.0 * math.sqrt(cx * cx + cy * cy + cz * cz))


@njit(cache=True, nogil=True, inline='always')
def _score(cols, a, b, c, best, best_t):
    """Return max(best, P(a, b, c)); write the triple to best_t (3,) when it is larger."""
    p = triple_value(cols, a, b, c)
    if p > best:
        best_t[0], best_t[1], best_t[2] = a, b, c
        return p
    return best


@njit(cache=True, nogil=True)
def triple_frame(cols, a, b, c, out):
    """
    Write the Procrustes frame of the triple (a, b, c) into out (3, 3); return P(a, b, c).

    The first two columns are the polar factor U V^T of M (thin SVD in closed form through
    the 2 x 2 Gram matrix); when M has rank < 2 any completion attains the same value.
    """
    m = np.empty((3, 2))
    for i in range(3):
        m[i, 0] = cols[i, a] - 0.5 * (cols[i, b] + cols[i, c])
        m[i, 1] = 0.5 * _SQRT3 * (cols[i, b] - cols[i, c])
    g11 = m[0, 0] ** 2 + m[1, 0] ** 2 + m[2, 0] ** 2
    g22 = m[0, 1] ** 2 + m[1, 1] ** 2 + m[2, 1] ** 2
    g12 = m[0, 0] * m[0, 1] + m[1, 0] * m[1, 1] + m[2, 0] * m[2, 1]
    # Leading eigenvector of G by the half-angle of the 2 x 2 rotation that diagonalises it.
    phi = 0.5 * math.atan2(2.0 * g12, g11 - g22)
    v1x, v1y = math.cos(phi), math.sin(phi)
    v2x, v2y = -v1y, v1x
    u1 = np.empty(3)
    u2 = np.empty(3)
    for i in range(3):
        u1[i] = m[i, 0] * v1x + m[i, 1] * v1y
        u2[i] = m[i, 0] * v2x + m[i, 1] * v2y
    n1 = math.sqrt(u1[0] ** 2 + u1[1] ** 2 + u1[2] ** 2)
    if n1 == 0.0:
        u1[0], u1[1], u1[2] = 1.0, 0.0, 0.0
    else:
        for i in range(3):
            u1[i] /= n1
    d = u1[0] * u2[0] + u1[1] * u2[1] + u1[2] * u2[2]
    for i in range(3):
        u2[i] -= d * u1[i]
    n2 = math.sqrt(u2[0] ** 2 + u2[1] ** 2 + u2[2] ** 2)
    if n2 <= 1e-300 or n2 <= 1e-14 * n1:
        # Rank < 2: any unit vector normal to u1 completes an optimal frame.
        j = 0 if abs(u1[0]) <= abs(u1[1]) and abs(u1[0]) <= abs(u1[2]) else (
            1 if abs(u1[1]) <= abs(u1[2]) else 2)
        u2[0], u2[1], u2[2] = 0.0, 0.0, 0.0
        u2[j] = 1.0
        d = u1[j]
        for i in range(3):
            u2[i] -= d * u1[i]
        n2 = math.sqrt(u2[0] ** 2 + u2[1] ** 2 + u2[2] ** 2)
    for i in range(3):
        u2[i] /= n2
    for i in range(3):
        out[i, 0] = u1[i] * v1x + u2[i] * v2x
        out[i, 1] = u1[i] * v1y + u2[i] * v2y
    out[0, 2] = out[1, 0] * out[2, 1] - out[2, 0] * out[1, 1]
    out[1, 2] = out[2, 0] * out[0, 1] - out[0, 0] * out[2, 1]
    out[2, 2] = out[0, 0] * out[1, 1] - out[1, 0] * out[0, 1]
    return triple_value(cols, a, b, c)


@njit(cache=True, nogil=True)
def ascent(cols, clusters, frames, iters, values, triples):
    """
    Climb F from each frame (s, 3, 3), in place: support vertices, then Procrustes frame.

    Neither step decreases F; each start stops once its supports repeat.  Writes the local
    maxima's values (s,) and triples (s, 3).  ``clusters`` as in :func:`evaluate_root`.
    """
    u = np.empty((3, 3))
    idx = np.empty(3, dtype=np.int64)
    for s in range(frames.shape[0]):
        frame = frames[s]
        triples[s, 0] = triples[s, 1] = triples[s, 2] = -1
        values[s] = -np.inf
        for _ in range(iters):
            face_normals(frame, u)
            for k in range(3):
                idx[k] = cluster_support(cols, clusters, u[k])
            if idx[0] == triples[s, 0] and idx[1] == triples[s, 1] and idx[2] == triples[s, 2]:
                break
            triples[s, 0], triples[s, 1], triples[s, 2] = idx[0], idx[1], idx[2]
            values[s] = triple_frame(cols, idx[0], idx[1], idx[2], frame)


@njit(cache=True, nogil=True, fastmath=_FAST)
def _pair_row(x, y, z, ax, ay, az, bx, by, bz, j, out):
    """Write P^2 of the triples (i, j, k), k = j..h-1, to out[:h - j] (vectorised)."""
    r = 0.5 * _SQRT3
    for k in range(j, x.shape[0]):
        x1, y1, z1 = ax - 0.5 * x[k], ay - 0.5 * y[k], az - 0.5 * z[k]
        x2, y2, z2 = bx - r * x[k], by - r * y[k], bz - r * z[k]
        cx = y1 * z2 - z1 * y2
        cy = z1 * x2 - x1 * z2
        cz = x1 * y2 - y1 * x2
        out[k - j] = (x1 * x1 + y1 * y1 + z1 * z1 + x2 * x2 + y2 * y2 + z2 * z2
                      + 2.0 * math.sqrt(cx * cx + cy * cy + cz * cz))


@njit(cache=True, nogil=True)
def enumerate_triples(cols, best_t, row):
    """
    Return max P over all multisets i <= j <= k of vertices; write the argmax to best_t.

    P^2 = tr G + 2 sqrt(det G) is compared instead of P (same order); ``row`` (h,) float is
    scratch.  The winner's P is recomputed by :func:`triple_value`.
    """
    h = cols.shape[1]
    x, y, z = cols[0], cols[1], cols[2]
    r = 0.5 * _SQRT3
    best2 = -1.0
    for i in range(h):
        for j in range(i, h):
            # M's columns: m1 = v_i - (v_j + v_k) / 2, m2 = (sqrt 3 / 2) (v_j - v_k).
            _pair_row(x, y, z, x[i] - 0.5 * x[j], y[i] - 0.5 * y[j], z[i] - 0.5 * z[j],
                      r * x[j], r * y[j], r * z[j], j, row)
            for k in range(h - j):
                if row[k] > best2:
                    best2 = row[k]
                    best_t[0], best_t[1], best_t[2] = i, j, j + k
    return triple_value(cols, best_t[0], best_t[1], best_t[2])


@njit(cache=True, nogil=True, fastmath=_FAST)
def _third_count(x, y, z, r2, lo, hi, cx, cy, cz, thr):
    """
    Return how many k in lo:hi have c.w_k + |w_k|^2 >= thr (see :func:`enumerate_pruned`).

    Contiguous, with an integer count as the only reduction: the loop vectorises.
    """
    n = 0
    for k in range(lo, hi):
        n += cx * x[k] + cy * y[k] + cz * z[k] + r2[k] >= thr
    return n


@njit(cache=True, nogil=True, inline='always')
def _pair_terms(xi, yi, zi, xj, yj, zj):
    """
    Return (P2, s2, u*_x, u*_y, u*_z) of the pair of vertices i, j (see :func:`_pair_rows`).

    Branch-free, so loops over it vectorise.
    """
    r = 0.5 * _SQRT3
    ex, ey = -0.5, -0.5 * _SQRT3
    m1x, m1y, m1z = xi - 0.5 * xj, yi - 0.5 * yj, zi - 0.5 * zj
    m2x, m2y, m2z = r * xj, r * yj, r * zj
    g11 = m1x * m1x + m1y * m1y + m1z * m1z
    g22 = m2x * m2x + m2y * m2y + m2z * m2z
    g12 = m1x * m2x + m1y * m2y + m1z * m2z
    tr = g11 + g22
    # sqrt(det G) = |m1 x m2| from the cross product (no cancellation), and
    # s2 = sqrt(det G) / s1 with s1 = (P2 + sqrt(tr - 2 sqrt(det G))) / 2: both to rounding
    # even for (nearly) rank-1 pairs.
    cx = m1y * m2z - m1z * m2y
    cy = m1z * m2x - m1x * m2z
    cz = m1x * m2y - m1y * m2x
    rd = math.sqrt(cx * cx + cy * cy + cz * cz)
    big = math.sqrt(tr + 2.0 * rd)
    s1 = 0.5 * (big + math.sqrt(max(tr - 2.0 * rd, 0.0)))
    ok = rd * big > 1e-300
    s2 = rd / s1 if ok else 0.0
    f = 1.0 / (rd * big) if ok else 0.0
    y0 = f * ((g22 + rd) * ex - g12 * ey)
    y1 = f * (-g12 * ex + (g11 + rd) * ey)
    return big, s2, m1x * y0 + m2x * y1, m1y * y0 + m2y * y1, m1z * y0 + m2z * y1


@njit(cache=True, nogil=True, fastmath=_FAST)
def _pair_rows(x, y, z, i, lo, hi, out):
    """
    For the pairs (i, j), j in lo:hi, write P2, s2 and the pair's third face normal u*.

    A = [m1 m2] (3 x 2) is the pair's part of M, P2 = ||A||_* its nuclear norm, s2 its
    smaller singular value and Q = A (A^T A)^(-1/2) its polar factor (the pair's best
    frame), from the 2 x 2 Gram matrix G in closed form: G^(1/2) = (G + sqrt(det G) I) / P2;
    u* = Q e_2.  out (5, >= hi - lo) receives rows P2, s2, u*_x, u*_y, u*_z; s2 is 0 where
    A is (numerically) rank-deficient.  Branch-free, so the loop vectorises.
    """
    for j in range(lo, hi):
        c = j - lo
        out[0, c], out[1, c], out[2, c], out[3, c], out[4, c] = _pair_terms(
            x[i], y[i], z[i], x[j], y[j], z[j])


@njit(cache=True, nogil=True, inline='always')
def _last_reaching(radii, lo, hi, base, mult, floor):
    """
    Return the last k in lo:hi with base + mult radii[k] >= floor (radii decreasing).

    The test must hold at lo.  Branch-free bisection (the trip count depends on hi - lo
    only), so that the data-dependent comparisons cost no mispredictions.
    """
    n = hi - lo
    while n > 1:
        half = n // 2
        mid = lo + half
        lo = mid if base + mult * radii[mid] >= floor else lo
        n -= half
    return lo


@njit(cache=True, nogil=True)
def pair_count(radii, best):
    """
    Return how many pairs i <= j pass r_i + 2 r_j >= best (radii sorted descending).

    The pruned enumeration's work is roughly proportional to it.  Two pointers: the end of
    the j range only moves back as i grows.
    """
    h = radii.shape[0]
    end = h
    count = 0
    for i in range(h):
        while end > i and radii[i] + 2.0 * radii[end - 1] < best:
            end -= 1
        if end <= i:
            break
        count += end - i
    return count


@njit(cache=True, nogil=True)
def pruning_origin(cols, frames, values, triples, count, radii, ranked):
    """
    Pick the pruned enumeration's origin; return (origin (3,), pairs left by it).

    Candidates: the centroid, then the least-squares meeting points of the face normal lines of
    the ascent's best ``count`` distinct triples (frames (s, 3, 3), values (s,), triples
    (s, 3)).  The one with the fewest pairs left to the radius test (:func:`pair_count`
    against the best value) wins; its radii |v - o| go to ``radii`` (h,).  ``ranked`` (h,)
    float is scratch.
    """
    h = cols.shape[1]
    best = values.max()
    cand = np.empty((count + 1, 3))
    for i in range(3):
        cand[0, i] = cols[i].sum() / h
    m = 1
    u = np.empty((3, 3))
    for r in np.argsort(-values):
        if m > count:
            break
        a, b, c = triples[r, 0], triples[r, 1], triples[r, 2]
        seen = False
        for q in np.argsort(-values):
            if q == r:
                break
            qa, qb, qc = triples[q, 0], triples[q, 1], triples[q, 2]
            if (min(a, b, c) == min(qa, qb, qc) and max(a, b, c) == max(qa, qb, qc)
                    and a + b + c == qa + qb + qc):
                seen = True
                break
        if seen:
            continue
        face_normals(frames[r], u)
        rx = ry = rz = 0.0
        for k in range(3):
            v = triples[r, k]
            d = cols[0, v] * u[k, 0] + cols[1, v] * u[k, 1] + cols[2, v] * u[k, 2]
            rx += cols[0, v] - d * u[k, 0]
            ry += cols[1, v] - d * u[k, 1]
            rz += cols[2, v] - d * u[k, 2]
        ax, ay, az = frames[r, 0, 2], frames[r, 1, 2], frames[r, 2, 2]
        ar = 0.5 * (ax * rx + ay * ry + az * rz)
        cand[m, 0], cand[m, 1], cand[m, 2] = (rx - ar * ax) / 1.5, (ry - ar * ay) / 1.5, \
            (rz - ar * az) / 1.5
        m += 1
    kept, kept_pairs = 0, -1
    for q in range(m):
        for j in range(h):
            dx, dy, dz = cols[0, j] - cand[q, 0], cols[1, j] - cand[q, 1], cols[2, j] - cand[q, 2]
            ranked[j] = -math.sqrt(dx * dx + dy * dy + dz * dz)
        ranked.sort()
        for j in range(h):
            ranked[j] = -ranked[j]
        pairs = pair_count(ranked, best)
        if kept_pairs < 0 or pairs < kept_pairs:
            kept, kept_pairs = q, pairs
    ox, oy, oz = cand[kept, 0], cand[kept, 1], cand[kept, 2]
    for j in range(h):
        dx, dy, dz = cols[0, j] - ox, cols[1, j] - oy, cols[2, j] - oz
        radii[j] = math.sqrt(dx * dx + dy * dy + dz * dz)
    return cand[kept].copy(), kept_pairs


@njit(cache=True, nogil=True)
def pruned_work(cols, radii, best, slack, samples, row, pairs):
    """
    Return the predicted work of :func:`enumerate_pruned` (its units) for a lower bound best.

    The pairs i <= j of the radius test r_i + 2 r_j >= best are ranked row by row, and
    ``samples`` of them, evenly spread over the ranks, get exactly the work
    :func:`enumerate_pruned` spends on them: a sixth for the pair, 10 plus a tenth per third
    vertex tested when it passes P2 + r_j >= best, and one per third vertex the sharper test
    lets through.  Their mean times the number of pairs is returned (0 when none pass).
    The enumeration's own best only grows, so it does at most this much (up to sampling).
    Arguments are as for :func:`enumerate_pruned`; ``row`` (h,) and ``pairs`` (5, 1) float
    are scratch.
    """
    h = cols.shape[1]
    x, y, z = cols[0], cols[1], cols[2]
    r2 = row
    for k in range(h):
        r2[k] = radii[k] * radii[k]
    grow = 1.0 + slack
    loose = 1.0 + 1e3 * slack
    floor = best / grow
    # Row i holds the pairs (i, j), i <= j < ends[i].
    ends = np.empty(h, dtype=np.int64)
    total = 0
    rows = 0
    for i in range(h):
        if 3.0 * radii[i] * grow < best:
            break
        ends[i] = _last_reaching(radii, i, h, radii[i], 2.0, floor) + 1
        total += ends[i] - i
        rows = i + 1
    if total == 0:
        return 0.0
    count = min(samples, total)
    acc = 0.0
    i, before = 0, 0
    for s in range(count):
        rank = int((s + 0.5) * total / count)
        while before + ends[i] - i <= rank and i < rows - 1:
            before += ends[i] - i
            i += 1
        j = min(i + rank - before, ends[i] - 1)
        _pair_rows(x, y, z, i, j, j + 1, pairs)
        p2, s2 = pairs[0, 0], pairs[1, 0]
        acc += 1.0 / 6.0
        if (p2 + radii[j]) * grow < best:
            continue
        end = _last_reaching(radii, j, h, p2, 1.0, floor) + 1
        acc += 10.0 + 0.1 * (end - j)
        tau = best / loose - p2 + s2
        if s2 > 1e-3 * p2 and tau > 0.0:
            c = 2.0 * s2
            acc += _third_count(x, y, z, r2, j, end, c * pairs[2, 0], c * pairs[3, 0],
                                c * pairs[4, 0], tau * tau - s2 * s2)
        else:
            acc += end - j
    return acc * total / count


@njit(cache=True, nogil=True)
def enumerate_pruned(cols, radii, best, best_t, slack, budget, row, pairs, first, step):
    """
    Return (max(best, max P over the multisets i <= j <= k), stop, work) with bound pruning.

    Only the rows i = first, first + step, ... are searched (threads share the rows out).

    best_t is updated to the best triple.  ``stop`` is -1 when the search is complete, else
    the first row i not searched because the work (in units of about 10 ns: one per scored
    triple, a sixth per pair computed, 10 per pair kept plus a tenth per third vertex
    tested) passed ``budget``: the value is then only a lower bound over the rows before.
    ``work`` is the work done.

    ``cols`` (3, h) holds the vertices minus an origin o, ordered by ``radii`` = |v - o|
    descending; ``best`` is a lower bound (attained).  P does not depend on o, and by the
    triangle inequality of the nuclear norm P(i, j, k) <= P2(i, j) + r_k <= r_i + r_j + r_k,
    with P2(i, j) = ||v_i e_0^T + v_j e_1^T||_*.  With the radii sorted, the loops over i and
    j stop once r_i + 2 r_j cannot reach ``best``, and each row (i, j) holds only the k
    (found by bisection) with P2(i, j) + r_k >= best.  Within a row a sharper bound skips
    most k before P is computed: a frame at angle theta from the pair's best frame loses at
    least s2 (1 - cos theta) of P2 (s2 the pair matrix's smaller singular value) and turns
    the third face normal by at most theta from the pair's u*, so
    P(i, j, k) <= P2 - s2 + |s2 + r_k exp(i alpha_k)|, alpha_k the angle of w_k = v_k - o
    from u*.  That reaches ``best`` only when 2 s2 u*.w_k + r_k^2 >= tau^2 - s2^2,
    tau = best - P2 + s2: a linear test, vectorised, and a row none passes is done.
    Pruning is strict, with a relative ``slack`` (the sharper test with a thousand times
    more, and only when s2 is not tiny, as u* then carries rounding), so it never drops a
    triple that could beat ``best``.  ``row`` (h,) float and ``pairs`` (5, h) float are
    scratch (a row of pairs at a time is computed vectorised).
    """
    h = cols.shape[1]
    x, y, z = cols[0], cols[1], cols[2]
    grow = 1.0 + slack
    loose = 1.0 + 1e3 * slack
    r2 = row
    for k in range(h):
        r2[k] = radii[k] * radii[k]
    work = 0.0
    for i in range(first, h, step):
        if work > budget:
            return best, i, work
        if 3.0 * radii[i] * grow < best:
            break
        # The j loop stops once r_i + 2 r_j cannot reach best (radii decrease).
        jend = _last_reaching(radii, i, h, radii[i], 2.0, best / grow) + 1
        _pair_rows(x, y, z, i, i, jend, pairs)
        work += (jend - i) / 6.0
        for j in range(i, jend):
            p2, s2 = pairs[0, j - i], pairs[1, j - i]
            if (p2 + radii[j]) * grow < best:
                continue
            end = _last_reaching(radii, j, h, p2, 1.0, best / grow) + 1
            work += 10.0 + 0.1 * (end - j)
            tau = best / loose - p2 + s2
            sharp = s2 > 1e-3 * p2 and tau > 0.0
            c = 2.0 * s2
            cx, cy, cz = c * pairs[2, j - i], c * pairs[3, j - i], c * pairs[4, j - i]
            thr = tau * tau - s2 * s2
            # Most rows have no third vertex left: count first, vectorised, then visit.
            if sharp and _third_count(x, y, z, r2, j, end, cx, cy, cz, thr) == 0:
                continue
            for k in range(j, end):
                if sharp and cx * x[k] + cy * y[k] + cz * z[k] + r2[k] < thr:
                    continue
                best = _score(cols, i, j, k, best, best_t)
                work += 1.0
    return best, -1, work


@njit(cache=True, nogil=True)
def in_domain(cx, cy, cz, frame, radius, d3):
    """
    Return whether a box may meet the fundamental domain of SO(3) / D3.

    The box holds the rotations within ``radius`` of exp([c]x) = ``frame``; the domain is the
    set of frames no farther from I than their D3 images.  ``d3`` (5, 3, 3) holds the
    non-identity elements of D3.
    """
    if math.sqrt(cx * cx + cy * cy + cz * cz) - radius > math.pi:
        return False
    tr = frame[0, 0] + frame[1, 1] + frame[2, 2]
    own = math.acos(min(1.0, max(-1.0, 0.5 * (tr - 1.0))))
    best = -np.inf
    for s in range(d3.shape[0]):
        t = 0.0
        for i in range(3):
            for j in range(3):
                t += frame[i, j] * d3[s, j, i]
        best = max(best, t)
    other = math.acos(min(1.0, max(-1.0, 0.5 * (best - 1.0))))
    return own - other <= 2.0 * radius


@njit(cache=True, nogil=True, fastmath=_FAST)
def _dots(cols, idx, u, out):
    """Write out[j] = v.u for the vertices v = idx[j] (cols (3, h) holds them as rows)."""
    x, y, z = cols[0], cols[1], cols[2]
    ux, uy, uz = u[0], u[1], u[2]
    for j in range(idx.shape[0]):
        v = idx[j]
        out[j] = x[v] * ux + y[v] * uy + z[v] * uz


@njit(cache=True, nogil=True, fastmath=_FAST)
def _flag(cols, sqn, idx, s, lim, c2, w, flags):
    """
    Flag the candidates among the vertices idx: flags[j] iff gap <= 0 or gap^2 <= c2 |v - w|^2.

    gap = lim - s[j] with lim = h(u0) - slack and s[j] = v.u0; c2 is the squared chord of the
    cap radius; w (4,) the centre support and its squared norm.
    """
    x, y, z = cols[0], cols[1], cols[2]
    w0, w1, w2, w3 = w[0], w[1], w[2], w[3]
    for j in range(idx.shape[0]):
        v = idx[j]
        gap = lim - s[j]
        d2 = c2 * (sqn[v] - 2.0 * (x[v] * w0 + y[v] * w1 + z[v] * w2) + w3)
        flags[j] = (gap <= 0.0) | (d2 >= gap * gap)


@njit(cache=True, nogil=True, inline='always')
def _cap_max(su, w2, cd, sd):
    """
    Return the maximum of w.u over the cap of radius d about u0 (cosine cd, sine sd).

    su = w.u0 and w2 = |w|^2: |w| when w is within d of u0, else
    w.u0 cos d + |w x u0| sin d.
    """
    if su >= 0.0 and su * su >= w2 * cd * cd:
        return math.sqrt(w2)
    return su * cd + math.sqrt(max(w2 - su * su, 0.0)) * sd


@njit(cache=True, nogil=True)
def _collect(cols, sqn, idx, s, flags, t, tu, cd, sd, cap, dst, write):
    """
    Append the flagged vertices to dst from ``write`` and raise ``cap`` to their cap maxima.

    The cap maximum of v - t is :func:`_cap_max`; t (4,) is the origin and |t|^2,
    tu = t.u0, s[j] = v.u0.  Returns (cap, new end); end -1 when dst is full.
    """
    x, y, z = cols[0], cols[1], cols[2]
    for j in range(idx.shape[0]):
        if not flags[j]:
            continue
        v = idx[j]
        vt2 = max(sqn[v] - 2.0 * (x[v] * t[0] + y[v] * t[1] + z[v] * t[2]) + t[3], 0.0)
        val = _cap_max(s[j] - tu, vt2, cd, sd)
        if val > cap:
            cap = val
        if write >= dst.shape[0]:
            return cap, -1
        dst[write] = v
        write += 1
    return cap, write


@njit(cache=True, nogil=True)
def _face_candidates(cols, sqn, idx, s, flags, h0, slack, chord, w, t, u, cd, sd, dst, write):
    """
    Flag one face's candidates among idx, append them to dst; return (cap maximum, new end).

    h0 = h(u) at the centre, w (4,) the centre support (xyz and squared norm), t (4,) the
    origin; s[j] = v.u for v = idx[j] and flags are scratch of idx's length.  End -1 when dst
    is full.
    """
    _flag(cols, sqn, idx, s, h0 - slack, chord * chord, w, flags)
    tu = t[0] * u[0] + t[1] * u[1] + t[2] * u[2]
    return _collect(cols, sqn, idx, s, flags, t, tu, cd, sd, -np.inf, dst, write)


@njit(cache=True, nogil=True)
def _origin(cols, frame, u, h0, sup, t):
    """
    Write into t (4,) the least-squares point of the centre supports' normal lines, and |t|^2.

    Solves (sum_k (I - u_k u_k^T)) t = sum_k (v*_k - h0_k u_k), where
    sum_k u_k u_k^T = 1.5 (I - a a^T) for the axis a.  F does not depend on the origin
    (sum_k u_k = 0); this one makes the cap bound second order near a Lemma 3 configuration.
    """
    rx = ry = rz = 0.0
    for k in range(3):
        v = sup[k]
        rx += cols[0, v] - h0[k] * u[k, 0]
        ry += cols[1, v] - h0[k] * u[k, 1]
        rz += cols[2, v] - h0[k] * u[k, 2]
    ax, ay, az = frame[0, 2], frame[1, 2], frame[2, 2]
    ar = 0.5 * (ax * rx + ay * ry + az * rz)
    t[0], t[1], t[2] = (rx - ar * ax) / 1.5, (ry - ar * ay) / 1.5, (rz - ar * az) / 1.5
    t[3] = t[0] * t[0] + t[1] * t[1] + t[2] * t[2]


@njit(cache=True, nogil=True, fastmath=_FAST)
def _cap_list(cols, sqn, idx, s, t, tu, cd, sd):
    """Return the largest cap maximum of v - t over the vertices idx (s[j] = v.u0)."""
    x, y, z = cols[0], cols[1], cols[2]
    tx, ty, tz, tt = t[0], t[1], t[2], t[3]
    cd2 = cd * cd
    cap = -np.inf
    for j in range(idx.shape[0]):
        v = idx[j]
        su = s[j] - tu
        vt2 = max(sqn[v] - 2.0 * (x[v] * tx + y[v] * ty + z[v] * tz) + tt, 0.0)
        # Branch-free _cap_max (both forms computed, one selected): the loop vectorises.
        inner = math.sqrt(vt2)
        outer = su * cd + math.sqrt(max(vt2 - su * su, 0.0)) * sd
        cap = max(cap, inner if (su >= 0.0) & (su * su >= vt2 * cd2) else outer)
    return cap


@njit(cache=True, nogil=True)
def _compact(idx, flags, dst, write):
    """Append the flagged vertices of idx to dst from ``write``; return the end (-1: full)."""
    for j in range(idx.shape[0]):
        if flags[j]:
            if write >= dst.shape[0]:
                return -1
            dst[write] = idx[j]
            write += 1
    return write


@njit(cache=True, nogil=True)
def evaluate_box(cols, sqn, frame, radius, slack, floor, src, offs, cnts, dst, write, work,
                 flags, out_cnt, out_sup, tmp):
    """
    Bound F over one box and write, per face, the vertices that may be its support there.

    The box holds the rotations within ``radius`` (<= pi / 2) of ``frame``.  Face k's vertices
    to test are ``src[offs[k]:offs[k] + cnts[k]]``, a superset of the supports anywhere in the
    box.  The bound is the sum over faces of the exact maximum of h over the cap, measured
    from the per-box origin t of :func:`_origin`: the largest cap maximum of (v - t).u over
    those vertices (a vertex that is never a support in the cap cannot exceed it).  When it
    is below ``floor`` it is returned at once, with no lists.  Otherwise a vertex is kept as
    a candidate when h(u_k) - v.u_k <= |v - v*| chord(radius) + slack (v* the centre
    support), which every support of a direction in the cap satisfies; candidates go to
    ``dst`` from ``write`` on (face after face), their counts to out_cnt (3,), the centre
    supports to out_sup (3,).  ``work`` (3, >= max(cnts)) float, ``flags`` (>= max(cnts))
    bool and ``tmp`` (6, 4) float are scratch; on return tmp holds the face normals (rows
    0:3) and the origin (row 4).  Returns the bound, or -1 when ``dst`` is too small.
    """
    u, h0, t, w = tmp[0:3, 0:3], tmp[3, 0:3], tmp[4], tmp[5]
    face_normals(frame, u)
    for k in range(3):
        idx = src[offs[k]:offs[k] + cnts[k]]
        s = work[k, :cnts[k]]
        _dots(cols, idx, u[k], s)
        j = np.argmax(s)
        h0[k] = s[j]
        out_sup[k] = idx[j]
    _origin(cols, frame, u, h0, out_sup, t)
    cd, sd = math.cos(radius), math.sin(radius)
    bound = 0.0
    for k in range(3):
        uk = u[k]
        tu = t[0] * uk[0] + t[1] * uk[1] + t[2] * uk[2]
        bound += _cap_list(cols, sqn, src[offs[k]:offs[k] + cnts[k]], work[k, :cnts[k]], t, tu,
                           cd, sd)
    out_cnt[0] = out_cnt[1] = out_cnt[2] = 0
    if bound < floor:
        return bound
    chord = 2.0 * math.sin(0.5 * radius)
    for k in range(3):
        idx = src[offs[k]:offs[k] + cnts[k]]
        v = out_sup[k]
        w[0], w[1], w[2], w[3] = cols[0, v], cols[1, v], cols[2, v], sqn[v]
        _flag(cols, sqn, idx, work[k, :cnts[k]], h0[k] - slack, chord * chord, w,
              flags[:cnts[k]])
        begin = write
        write = _compact(idx, flags[:cnts[k]], dst, write)
        if write < 0:
            return -1.0
        out_cnt[k] = write - begin
    return bound


@njit(cache=True, nogil=True)
def _gather(cols, sqn, pool, start, n, g):
    """Copy the vertices pool[start:start + n] into g (4, >= n): x, y, z, squared norm."""
    for j in range(n):
        v = pool[start + j]
        g[0, j] = cols[0, v]
        g[1, j] = cols[1, v]
        g[2, j] = cols[2, v]
        g[3, j] = sqn[v]


@njit(cache=True, nogil=True, fastmath=_FAST)
def _dots_g(g, lo, hi, u, out):
    """Write out[j - lo] = g[0:3, j].u for j in lo:hi (contiguous: vectorised)."""
    x, y, z = g[0], g[1], g[2]
    ux, uy, uz = u[0], u[1], u[2]
    for j in range(lo, hi):
        out[j - lo] = x[j] * ux + y[j] * uy + z[j] * uz


@njit(cache=True, nogil=True, fastmath=_FAST)
def _caps_g(g, lo, hi, s, t, tu, cd, sd, out):
    """
    Write the cap maxima of v - t for the gathered vertices lo:hi to out[:hi - lo].

    As :func:`_cap_max`, with one square root per vertex and no branch (vectorised);
    s[j - lo] = v.u0.
    """
    x, y, z, q = g[0], g[1], g[2], g[3]
    tx, ty, tz, tt = t[0], t[1], t[2], t[3]
    cd2 = cd * cd
    for j in range(lo, hi):
        su = s[j - lo] - tu
        w2 = max(q[j] - 2.0 * (x[j] * tx + y[j] * ty + z[j] * tz) + tt, 0.0)
        inside = (su >= 0.0) & (su * su >= w2 * cd2)
        r = math.sqrt(w2 if inside else max(w2 - su * su, 0.0))
        out[j - lo] = r if inside else su * cd + r * sd


@njit(cache=True, nogil=True, fastmath=_FAST)
def _flag_g(g, lo, hi, s, lim, c2, w, flags):
    """:func:`_flag` for the gathered vertices lo:hi (flags[j - lo])."""
    x, y, z, q = g[0], g[1], g[2], g[3]
    w0, w1, w2, w3 = w[0], w[1], w[2], w[3]
    for j in range(lo, hi):
        gap = lim - s[j - lo]
        d2 = c2 * (q[j] - 2.0 * (x[j] * w0 + y[j] * w1 + z[j] * w2) + w3)
        flags[j - lo] = (gap <= 0.0) | (d2 >= gap * gap)


@njit(cache=True, nogil=True)
def evaluate_box_g(cols, sqn, g, frame, radius, slack, floor, src, offs, cnts, dst, write,
                   work, flags, caps, out_cnt, out_sup, tmp):
    """
    :func:`evaluate_box` with the parent's lists gathered into g (contiguous loops).

    Face k's vertices are src[offs[k]:offs[k] + cnts[k]] and their coordinates
    g[:, offs[k] - offs[0]:...] (as written by :func:`_gather` from offs[0]).  ``caps``
    (>= max(cnts),) float is scratch; the rest as in :func:`evaluate_box`.
    """
    u, h0, t, w = tmp[0:3, 0:3], tmp[3, 0:3], tmp[4], tmp[5]
    face_normals(frame, u)
    base = offs[0]
    for k in range(3):
        lo = offs[k] - base
        s = work[k, :cnts[k]]
        _dots_g(g, lo, lo + cnts[k], u[k], s)
        j = np.argmax(s)
        h0[k] = s[j]
        out_sup[k] = src[offs[k] + j]
    _origin(cols, frame, u, h0, out_sup, t)
    cd, sd = math.cos(radius), math.sin(radius)
    bound = 0.0
    for k in range(3):
        lo = offs[k] - base
        uk = u[k]
        tu = t[0] * uk[0] + t[1] * uk[1] + t[2] * uk[2]
        _caps_g(g, lo, lo + cnts[k], work[k, :cnts[k]], t, tu, cd, sd, caps)
        top = h0[k] - tu
        for j in range(cnts[k]):
            top = max(top, caps[j])
        bound += top
    out_cnt[0] = out_cnt[1] = out_cnt[2] = 0
    if bound < floor:
        return bound
    chord = 2.0 * math.sin(0.5 * radius)
    for k in range(3):
        lo = offs[k] - base
        v = out_sup[k]
        w[0], w[1], w[2], w[3] = cols[0, v], cols[1, v], cols[2, v], sqn[v]
        _flag_g(g, lo, lo + cnts[k], work[k, :cnts[k]], h0[k] - slack, chord * chord, w,
                flags[:cnts[k]])
        begin = write
        write = _compact(src[offs[k]:offs[k] + cnts[k]], flags[:cnts[k]], dst, write)
        if write < 0:
            return -1.0
        out_cnt[k] = write - begin
    return bound


@njit(cache=True, nogil=True)
def evaluate_root(cols, sqn, ibuf, clusters, frame, radius, slack, floor, lists, dst, work,
                  flags, out_cnt, out_sup, tmp):
    """
    :func:`evaluate_box` over all vertices, skipping whole clusters without candidates.

    The vertices are ordered so that cluster i is the index range
    clusters[i, 4]:clusters[i, 5]; clusters[i] also holds a centre c (0:3) and a radius rho
    (3) with |v - c| <= rho for its vertices.  Then v.u <= c.u + rho and
    |v - v*| <= |c - v*| + rho, so no vertex of the cluster is a candidate when
    h(u) - slack - c.u - rho > (|c - v*| + rho) chord; and the cap maximum of any of its
    vertices is at most that of c plus rho.  The sum over faces of the largest such cluster
    maximum is a first, cheap bound; the exact bound, opening only the clusters that may beat
    the running maximum, a second.  When one is below ``floor`` it is returned at once (no
    candidates written; ``floor`` = inf returns the first), and so is the second without
    ``lists``; otherwise the kept clusters are opened, the candidates written to ``dst`` from
    0 (face after face) and the exact bound returned (-1 when ``dst`` is too small).  The
    number of vertex tests made goes to tmp[3, 3].  ``ibuf`` (h,) int32, ``flags``
    (h + 3 m,) bool for m clusters and ``tmp`` (6, 4) float are scratch.
    """
    nc = clusters.shape[0]
    u, h0, t, w = tmp[0:3, 0:3], tmp[3, 0:3], tmp[4], tmp[5]
    face_normals(frame, u)
    for k in range(3):
        v = cluster_support(cols, clusters, u[k])
        out_sup[k] = v
        h0[k] = cols[0, v] * u[k, 0] + cols[1, v] * u[k, 1] + cols[2, v] * u[k, 2]
    _origin(cols, frame, u, h0, out_sup, t)
    cd, sd = math.cos(radius), math.sin(radius)
    chord = 2.0 * math.sin(0.5 * radius)
    keep = flags[:3 * nc]
    ups = work[1, :3 * nc]
    inv_chord = 1.0 / chord
    rough = 0.0
    for k in range(3):
        uk = u[k]
        v = out_sup[k]
        wx, wy, wz = cols[0, v], cols[1, v], cols[2, v]
        tu = t[0] * uk[0] + t[1] * uk[1] + t[2] * uk[2]
        lim = h0[k] - slack
        top = h0[k] - tu
        for i in range(nc):
            cx, cy, cz, rho = clusters[i, 0], clusters[i, 1], clusters[i, 2], clusters[i, 3]
            cu = cx * uk[0] + cy * uk[1] + cz * uk[2]
            gap = lim - cu - rho
            ex, ey, ez = cx - wx, cy - wy, cz - wz
            # gap <= (|c - v*| + rho) chord, without the square root.
            need = gap * inv_chord - rho
            ok = need <= 0.0 or need * need <= ex * ex + ey * ey + ez * ez
            keep[k * nc + i] = ok
            up = -np.inf
            if ok:
                dx, dy, dz = cx - t[0], cy - t[1], cz - t[2]
                up = _cap_max(cu - tu, dx * dx + dy * dy + dz * dz, cd, sd) + rho
                top = max(top, up)
            ups[k * nc + i] = up
        rough += top
        tmp[5, k] = top
    tests = 3.0 * nc
    tmp[3, 3] = tests
    if rough < floor:
        out_cnt[0] = out_cnt[1] = out_cnt[2] = 0
        return rough
    if floor > -np.inf or not lists:
        # Exact bound first, opening only the clusters whose upper value beats the running
        # maximum (the best cluster first): most roots are discarded here, before their
        # candidate lists are built.
        exact = 0.0
        for k in range(3):
            # Exact maxima of the faces done plus the first bounds of the others: stop as soon
            # as that falls below the floor.
            partial = exact
            for j in range(k, 3):
                partial += tmp[5, j]
            if k > 0 and lists and partial < floor:
                tmp[3, 3] = tests
                out_cnt[0] = out_cnt[1] = out_cnt[2] = 0
                return partial
            uk = u[k]
            tu = t[0] * uk[0] + t[1] * uk[1] + t[2] * uk[2]
            cap = h0[k] - tu
            first = np.argmax(ups[k * nc:(k + 1) * nc])
            for step in range(nc + 1):
                i = first if step == 0 else step - 1
                if (step > 0 and i == first) or ups[k * nc + i] <= cap:
                    continue
                cap = _cap_range(cols, sqn, int(clusters[i, 4]), int(clusters[i, 5]), uk, t,
                                 tu, cd, sd, cap)
                tests += clusters[i, 5] - clusters[i, 4]
            exact += cap
        tmp[3, 3] = tests
        if exact < floor or not lists:
            out_cnt[0] = out_cnt[1] = out_cnt[2] = 0
            return exact
    bound = 0.0
    write = 0
    for k in range(3):
        uk = u[k]
        n = 0
        for i in range(nc):
            if keep[k * nc + i]:
                for j in range(int(clusters[i, 4]), int(clusters[i, 5])):
                    ibuf[n] = j
                    n += 1
        v = out_sup[k]
        w[0], w[1], w[2], w[3] = cols[0, v], cols[1, v], cols[2, v], sqn[v]
        idx = ibuf[:n]
        s = work[0, :n]
        _dots(cols, idx, uk, s)
        start = write
        cap, write = _face_candidates(cols, sqn, idx, s, flags[3 * nc:3 * nc + n], h0[k], slack,
                                      chord, w, t, uk, cd, sd, dst, write)
        if write < 0:
            return -1.0
        out_cnt[k] = write - start
        bound += cap
        tests += n
    tmp[3, 3] = tests
    return bound


@njit(cache=True, nogil=True, fastmath=_FAST)
def _cap_range(cols, sqn, lo, hi, u, t, tu, cd, sd, cap):
    """Return max(cap, cap maxima of v - t for the vertices lo:hi), as in :func:`_collect`."""
    x, y, z = cols[0], cols[1], cols[2]
    ux, uy, uz = u[0], u[1], u[2]
    tx, ty, tz, tt = t[0], t[1], t[2], t[3]
    cd2 = cd * cd
    for v in range(lo, hi):
        su = x[v] * ux + y[v] * uy + z[v] * uz - tu
        vt2 = max(sqn[v] - 2.0 * (x[v] * tx + y[v] * ty + z[v] * tz) + tt, 0.0)
        # Branch-free _cap_max: both forms computed, one selected (a max reduction does not
        # vectorise, but the select avoids a mispredicted branch per vertex).
        inner = math.sqrt(vt2)
        outer = su * cd + math.sqrt(max(vt2 - su * su, 0.0)) * sd
        val = inner if (su >= 0.0) & (su * su >= vt2 * cd2) else outer
        cap = max(cap, val)
    return cap


@njit(cache=True, nogil=True)
def cluster_support(cols, clusters, u):
    """Return the index of the support vertex of direction u (3,), skipping far clusters."""
    nc = clusters.shape[0]
    ux, uy, uz = u[0], u[1], u[2]
    x, y, z = cols[0], cols[1], cols[2]
    # Open the cluster with the largest upper value first, then every cluster that may beat it.
    top, top_up = 0, -np.inf
    for i in range(nc):
        up = clusters[i, 0] * ux + clusters[i, 1] * uy + clusters[i, 2] * uz + clusters[i, 3]
        if up > top_up:
            top, top_up = i, up
    best, arg = -np.inf, -1
    for j in range(int(clusters[top, 4]), int(clusters[top, 5])):
        s = x[j] * ux + y[j] * uy + z[j] * uz
        if s > best:
            best, arg = s, j
    for i in range(nc):
        if i == top:
            continue
        up = clusters[i, 0] * ux + clusters[i, 1] * uy + clusters[i, 2] * uz + clusters[i, 3]
        if up <= best:
            continue
        for j in range(int(clusters[i, 4]), int(clusters[i, 5])):
            s = x[j] * ux + y[j] * uy + z[j] * uz
            if s > best:
                best, arg = s, j
    return arg


@njit(cache=True, nogil=True)
def resolve_pruned(cols, sqn, pool, offs, cnts, best, best_t, tmp, radius, slack, caps):
    """
    Return max(best, max P over one box's candidate triples) and how many were scored.

    Triples whose bound over the box is below best are skipped unscored.

    ``tmp`` holds the box's face normals (rows 0:3) and origin t (row 4) as left by
    :func:`evaluate_box`.  With w = v - t, the maximum of w_a.R e_0 + w_b.R e_1 + w_c.R e_2
    over the box is at most min(P2(a, b), cap_a + cap_b) + cap_c, where cap_v is the
    maximum of w_v.u over face k's cap (:func:`_cap_max`) and
    P2(a, b) = ||w_a e_0^T + w_b e_1^T||_* its maximum over all frames; P(a, b, c) does not
    depend on t and is attained, so the triples left are scored and nothing that could beat
    best is skipped.  ``caps`` (3, >= max(cnts)) float is scratch.  Returns (best, triples
    scored).
    """
    cd, sd = math.cos(radius), math.sin(radius)
    t = tmp[4]
    top = np.empty(3)
    for k in range(3):
        tu = t[0] * tmp[k, 0] + t[1] * tmp[k, 1] + t[2] * tmp[k, 2]
        hi = -np.inf
        for i in range(cnts[k]):
            v = pool[offs[k] + i]
            su = cols[0, v] * tmp[k, 0] + cols[1, v] * tmp[k, 1] + cols[2, v] * tmp[k, 2] - tu
            vt2 = max(sqn[v] - 2.0 * (cols[0, v] * t[0] + cols[1, v] * t[1]
                                      + cols[2, v] * t[2]) + t[3], 0.0)
            caps[k, i] = _cap_max(su, vt2, cd, sd)
            hi = max(hi, caps[k, i])
        top[k] = hi
    grow = 1.0 + slack
    r = 0.5 * _SQRT3
    scored = 0
    for i in range(cnts[0]):
        ca = caps[0, i]
        if (ca + top[1] + top[2]) * grow < best:
            continue
        a = pool[offs[0] + i]
        ax, ay, az = cols[0, a] - t[0], cols[1, a] - t[1], cols[2, a] - t[2]
        for j in range(cnts[1]):
            cab = ca + caps[1, j]
            if (cab + top[2]) * grow < best:
                continue
            b = pool[offs[1] + j]
            bx, by, bz = cols[0, b] - t[0], cols[1, b] - t[1], cols[2, b] - t[2]
            m1x, m1y, m1z = ax - 0.5 * bx, ay - 0.5 * by, az - 0.5 * bz
            m2x, m2y, m2z = r * bx, r * by, r * bz
            cx = m1y * m2z - m1z * m2y
            cy = m1z * m2x - m1x * m2z
            cz = m1x * m2y - m1y * m2x
            p2 = math.sqrt(m1x * m1x + m1y * m1y + m1z * m1z + m2x * m2x + m2y * m2y
                           + m2z * m2z + 2.0 * math.sqrt(cx * cx + cy * cy + cz * cz))
            pair = min(p2, cab)
            if (pair + top[2]) * grow < best:
                continue
            for k in range(cnts[2]):
                if (pair + caps[2, k]) * grow < best:
                    continue
                best = _score(cols, a, b, pool[offs[2] + k], best, best_t)
                scored += 1
    return best, scored


@njit(cache=True, nogil=True)
def branch_and_bound(cols, sqn, ibuf, clusters, roots, root_frames, root_half, d3,
                     domain_min, slack, resolve_max, budget, best, best_t, pool, fstack, istack,
                     scratch, flags, gbuf, caps, root_bounds, result):
    """
    Depth-first branch and bound over axis-angle boxes; return (status, best).

    ``roots`` (m, 3) are the centres of the initial boxes (half-width ``root_half``), in the
    axis-angle cube, all meeting the fundamental domain, and ``root_frames`` (m, 3, 3) their
    rotations; each box splits into 8 children of half the width.  ``best`` and
    ``best_t`` (3,) hold a lower bound and its triple on entry and the optimum on exit.
    Boxes of rotation radius >= ``domain_min`` are skipped when they miss the fundamental
    domain.  ``pool`` (int32) holds the candidate lists of the open boxes, ``fstack`` (s, 5)
    and ``istack`` (s, 6) their records.  ``cols`` and ``clusters`` are as in
    :func:`evaluate_root`; ``ibuf`` (h,) int32, ``scratch`` (3, h) float, ``flags``
    (h + 3 clusters,) bool, ``gbuf`` (4, g) float (a parent's lists up to g entries are
    gathered there, so that its children loop over contiguous coordinates), ``caps`` (g,)
    float and ``root_bounds`` (m,) are work space.  ``result`` (4,) receives
    the work done (vertex-face tests) and, when the budget stops the search (status BUDGET)
    or the pool or stack is full (status POOL_FULL), the largest bound of the boxes left open;
    then the number of child boxes evaluated and of candidate triples resolved.
    """
    frame = np.empty((3, 3))
    offs = np.empty(3, dtype=np.int64)
    cnts = np.empty(3, dtype=np.int64)
    out_cnt = np.empty(3, dtype=np.int64)
    out_sup = np.empty(3, dtype=np.int64)
    coffs = np.empty(3, dtype=np.int64)
    tmp = np.empty((6, 4))
    m = roots.shape[0]
    radius0 = _SQRT3 * root_half
    work = 0.0
    # The roots are searched in turn; only a budget stop needs the bounds of those left.
    root_bounds[:] = np.inf
    offsets = ((-1, -1, -1), (-1, -1, 1), (-1, 1, -1), (-1, 1, 1),
               (1, -1, -1), (1, -1, 1), (1, 1, -1), (1, 1, 1))
    cap_stack = fstack.shape[0]
    for r in range(m):
        if root_bounds[r] < 0.0:
            continue
        # The root itself, with lists: it is the only entry on the stack.
        bnd = evaluate_root(cols, sqn, ibuf, clusters, root_frames[r], radius0, slack,
                            best / (1.0 + slack), True, pool, scratch, flags, out_cnt, out_sup,
                            tmp)
        work += tmp[3, 3]
        root_bounds[r] = -np.inf
        if bnd < 0.0:
            result[0], result[1] = work, 3.0
            return POOL_FULL, best
        if bnd * (1.0 + slack) < best:
            continue
        top = 1
        fstack[0, 0], fstack[0, 1], fstack[0, 2] = roots[r, 0], roots[r, 1], roots[r, 2]
        fstack[0, 3], fstack[0, 4] = root_half, bnd
        istack[0, 0], istack[0, 1], istack[0, 2] = 0, out_cnt[0], out_cnt[0] + out_cnt[1]
        istack[0, 3], istack[0, 4], istack[0, 5] = out_cnt[0], out_cnt[1], out_cnt[2]
        while top > 0:
            top -= 1
            if fstack[top, 4] * (1.0 + slack) < best:
                continue
            if work > budget:
                open_b = fstack[top, 4]
                for e in range(top):
                    open_b = max(open_b, fstack[e, 4])
                for rj in range(r + 1, m):
                    if root_bounds[rj] > 0.0:
                        open_b = max(open_b, evaluate_root(
                            cols, sqn, ibuf, clusters, root_frames[rj], radius0, slack, -np.inf,
                            False, pool, scratch, flags, out_cnt, out_sup, tmp))
                result[0], result[1] = work, open_b
                return BUDGET, best
            for k in range(3):
                offs[k] = istack[top, k]
                cnts[k] = istack[top, 3 + k]
            start = offs[0]
            total = cnts[0] + cnts[1] + cnts[2]
            write = start + total
            # Children read the parent's lists: gathered once, their loops run contiguous.
            gathered = total <= gbuf.shape[1]
            if gathered:
                _gather(cols, sqn, pool, start, total, gbuf)
            # Children overwrite the parent's record: read it first.
            px, py, pz = fstack[top, 0], fstack[top, 1], fstack[top, 2]
            half = 0.5 * fstack[top, 3]
            radius = _SQRT3 * half
            pushed = 0
            for c in range(8):
                cx = px + half * offsets[c][0]
                cy = py + half * offsets[c][1]
                cz = pz + half * offsets[c][2]
                aa_frame(cx, cy, cz, frame)
                if radius >= domain_min and not in_domain(cx, cy, cz, frame, radius, d3):
                    continue
                if gathered:
                    bnd = evaluate_box_g(cols, sqn, gbuf, frame, radius, slack,
                                         best / (1.0 + slack), pool, offs, cnts, pool, write,
                                         scratch, flags, caps, out_cnt, out_sup, tmp)
                else:
                    bnd = evaluate_box(cols, sqn, frame, radius, slack, best / (1.0 + slack),
                                       pool, offs, cnts, pool, write, scratch, flags, out_cnt,
                                       out_sup, tmp)
                work += float(cnts[0] + cnts[1] + cnts[2])
                result[2] += 1.0
                if bnd < 0.0:
                    result[0], result[1] = work, 3.0
                    return POOL_FULL, best
                if bnd * (1.0 + slack) < best:
                    continue
                prod = out_cnt[0] * out_cnt[1] * out_cnt[2]
                coffs[0], coffs[1] = write, write + out_cnt[0]
                coffs[2] = coffs[1] + out_cnt[1]
                if prod <= resolve_max or half < 1e-9:
                    best, scored = resolve_pruned(cols, sqn, pool, coffs, out_cnt, best, best_t,
                                                  tmp, radius, slack, scratch)
                    work += float(out_cnt[0] + out_cnt[0] * out_cnt[1] + scored)
                    result[3] += float(scored)
                    continue
                if top + pushed >= cap_stack:
                    result[0], result[1] = work, 3.0
                    return POOL_FULL, best
                e = top + pushed
                fstack[e, 0], fstack[e, 1], fstack[e, 2] = cx, cy, cz
                fstack[e, 3], fstack[e, 4] = half, bnd
                for k in range(3):
                    istack[e, k] = coffs[k]
                    istack[e, 3 + k] = out_cnt[k]
                pushed += 1
                write = coffs[2] + out_cnt[2]
            # Move the children's lists down over the parent's (LIFO pool): the parent's lists
            # sit at the top of the pool, the children's right after them.
            if pushed:
                src = istack[top, 0]
                end = istack[top + pushed - 1, 2] + istack[top + pushed - 1, 5]
                delta = src - start
                for p in range(src, end):
                    pool[p - delta] = pool[p]
                for e in range(top, top + pushed):
                    for k in range(3):
                        istack[e, k] -= delta
            top += pushed
    result[0], result[1] = work, best
    return DONE, best


# --- Band search: a direction index for round hulls ------------------------------------------
#
# About an origin o, with a = |v_i - o|, b = |v_j - o| and phi the angle between them, the
# pair value is P2(i, j)^2 = a^2 + b^2 + 2 a b cos(phi - 120 deg), and
# P(i, j, k) <= P2(i, j) + r_k <= P2(i, j) + R (R the largest radius).  So a pair can reach a
# lower bound L only if its directions are about 120 degrees apart: with b <= R and
# T = L - R, either a >= T or cos(phi - 120 deg) >= (T^2 - a^2 - R^2) / (2 a R) (P2^2 is
# convex in b, so its largest value on [0, R] is at an end).  When the radii are all close to
# R (points on a sphere, about its centre) that band is narrow, and the second-order bound of
# :func:`enumerate_pruned` confines the third vertex to a small cap around the pair's u*.
# The index sorts the unit directions into rows of equal z height (equal areas) and each row
# by longitude, so that a band or a cap is a few contiguous runs per row, found in O(1) from a
# per-row longitude table.  Each multiset i <= j <= k (in index order) is met once, from its
# pair (i, j): queries only look at rows from their own row down.


#: Coefficients of acos(x) ~ sqrt(1 - x) p(x) on [0, 1] (Abramowitz and Stegun 4.4.46), and
#: an error bound (the polynomial's is 2.2e-8, measured on 2e6 points) for the band runs.
_ACOS_POLY = (1.5707963050, -0.2145988016, 0.0889789874, -0.0501743046, 0.0308918810,
              -0.0170881256, 0.0066700901, -0.0012624911)
_ACOS_ERROR = 1e-7


@njit(cache=True, nogil=True, inline='always')
def _acos(x):
    """Return acos(x) for x in [-1, 1] to within ``_ACOS_ERROR`` (a quarter of libm's cost)."""
    t = abs(x)
    p = _ACOS_POLY[7]
    for c in range(6, -1, -1):
        p = p * t + _ACOS_POLY[c]
    a = math.sqrt(max(0.0, 1.0 - t)) * p
    return a if x >= 0.0 else math.pi - a


@njit(cache=True, nogil=True, inline='always')
def _phi_index(bins, q, a, after):
    """
    Return a run end of row q from its longitude table alone, one bin of slack each way.

    With ``after`` False an index at or before the row's first with longitude >= a; with
    ``after`` True one past every index with longitude <= a.  (Refining it on the
    longitudes themselves would cost two cache misses a run on large hulls.)
    """
    nb = bins.shape[1] - 1
    b = int(math.floor((a + math.pi) * (nb / (2.0 * math.pi))))
    if after:
        return bins[q, min(max(b + 2, 0), nb)]
    return bins[q, min(max(b - 1, 0), nb)]


@njit(cache=True, nogil=True)
def _arc(bins, q, lo, hi, a, b, out, m):
    """Append the index runs of row q with longitude in [a, b] (b - a < 2 pi wraps) to out."""
    two_pi = 2.0 * math.pi
    if b - a >= two_pi:
        out[m, 0], out[m, 1] = lo, hi
        return m + 1
    while a >= math.pi:
        a -= two_pi
        b -= two_pi
    while a < -math.pi:
        a += two_pi
        b += two_pi
    out[m, 0] = _phi_index(bins, q, a, False)
    if b <= math.pi:
        out[m, 1] = _phi_index(bins, q, b, True)
        return m + 1
    out[m, 1] = hi
    out[m + 1, 0] = lo
    out[m + 1, 1] = _phi_index(bins, q, b - two_pi, True)
    return m + 2


@njit(cache=True, nogil=True, error_model='numpy')
def _band_runs(bins, zlim, q, lo, hi, phi_u, zu, inv_rho, c_lo, c_hi, zs_lo, zs_hi, margin,
               out):
    """
    Write the index runs of row q that may hold directions d with c_lo <= u.d <= c_hi.

    The runs [out[e, 0], out[e, 1]) lie in the row's indices lo:hi; returns their number
    (at most 4).  u = (rho_u cos phi_u, rho_u sin phi_u, zu), ``inv_rho`` = 1 / rho_u (inf
    on the axis); ``zs_lo``, ``zs_hi`` = zu / c_lo, zu / c_hi (anything outside [-1, 1] when
    c is 0); ``zlim`` (4, rows): the row's least and largest direction z and the
    reciprocals of sqrt(1 - z^2) there (inf at a pole).

    For d at height z and longitude offset t, u.d = rho_u sqrt(1 - z^2) cos t + zu z,
    increasing in cos t, so the row's offsets with some z in [z0, z1] in the band have
    cos t in [X_a, X_b]: X_a the least over z of (c_lo - zu z) / (rho_u sqrt(1 - z^2)), X_b
    the largest of (c_hi - ...), each at an end or at z = zu / c (the only stationary
    point).  A query on the axis, or a row with a direction on it, takes the whole row.
    Widened by ``margin`` (cosines and radians) against rounding.
    """
    inv0, inv1 = zlim[2, q], zlim[3, q]
    if inv_rho == np.inf or inv0 == np.inf or inv1 == np.inf:
        out[0, 0], out[0, 1] = lo, hi
        return 1
    z0, z1 = zlim[0, q], zlim[1, q]
    xa = min((c_lo - zu * z0) * inv0, (c_lo - zu * z1) * inv1)
    if z0 < zs_lo < z1:
        xa = min(xa, (c_lo - zu * zs_lo) / math.sqrt(1.0 - zs_lo * zs_lo))
    xb = max((c_hi - zu * z0) * inv0, (c_hi - zu * z1) * inv1)
    if z0 < zs_hi < z1:
        xb = max(xb, (c_hi - zu * zs_hi) / math.sqrt(1.0 - zs_hi * zs_hi))
    xa = xa * inv_rho - margin
    xb = xb * inv_rho + margin
    if xa > 1.0 or xb < -1.0 or xa > xb:
        return 0
    t0 = max(0.0, (_acos(xb) if xb < 1.0 else 0.0) - margin - _ACOS_ERROR)
    t1 = min(math.pi, (_acos(xa) if xa > -1.0 else math.pi) + margin + _ACOS_ERROR)
    if t0 <= 2.0 * margin:
        if t1 >= math.pi - 2.0 * margin:
            out[0, 0], out[0, 1] = lo, hi
            return 1
        return _arc(bins, q, lo, hi, phi_u - t1, phi_u + t1, out, 0)
    if t1 >= math.pi - 2.0 * margin:
        return _arc(bins, q, lo, hi, phi_u + t0, phi_u + 2.0 * math.pi - t0, out, 0)
    m = _arc(bins, q, lo, hi, phi_u + t0, phi_u + t1, out, 0)
    return _arc(bins, q, lo, hi, phi_u - t1, phi_u - t0, out, m)


@njit(cache=True, nogil=True, inline='always', error_model='numpy')
def _query(uz, c):
    """Return (1 / rho_u, zu / c) for :func:`_band_runs` (inf, or 2 when c is 0)."""
    rho = math.sqrt(max(0.0, 1.0 - uz * uz))
    return (1.0 / rho if rho > 0.0 else np.inf), (uz / c if c != 0.0 else 2.0)


@njit(cache=True, nogil=True)
def band_runs(bins, zlim, q, lo, hi, u, c_lo, c_hi, margin, out):
    """Return :func:`_band_runs` for the unit direction u (3,) (for tests)."""
    inv_rho, zs_lo = _query(u[2], c_lo)
    _, zs_hi = _query(u[2], c_hi)
    return _band_runs(bins, zlim, q, lo, hi, math.atan2(u[1], u[0]), u[2], inv_rho, c_lo,
                      c_hi, zs_lo, zs_hi, margin, out)


@njit(cache=True, nogil=True, fastmath=_FAST)
def _band_count(x, y, z, radii, lo, hi, ux, uy, uz, c_lo, c_hi):
    """
    Return how many k in lo:hi have c_lo r_k <= u.w_k <= c_hi r_k (:func:`_band_vertex`).

    Contiguous, with an integer count as the only reduction: the loop vectorises.  The
    visit that follows a non-zero count repeats the test exactly (reassociation may move a
    borderline vertex across; the bands carry a margin far above that).
    """
    n = 0
    for k in range(lo, hi):
        c = ux * x[k] + uy * y[k] + uz * z[k]
        n += (c >= c_lo * radii[k]) & (c <= c_hi * radii[k])
    return n


@njit(cache=True, nogil=True, inline='always')
def _row_of(z, rows_count):
    """Return the row of direction height z (rows of equal height, from z = 1 down)."""
    return min(max(int((1.0 - z) * (0.5 * rows_count)), 0), rows_count - 1)


@njit(cache=True, nogil=True, error_model='numpy')
def _band_vertex(cols, radii, rows, start, zlim, bins, i, big_r, small_r, best, best_t,
                 slack, margin, score, runs, runs3):
    """
    Search the multisets i <= j <= k from vertex i; return (best, work).

    ``big_r`` and ``small_r`` are the largest and least radius.  Every multiset that can
    reach ``best`` has its centroid m within mu of the origin: with w = v - o,
    P^2 <= 2 tr G = sum over pairs |w_a - w_b|^2 = 3 sum |w_a|^2 - 9 |m|^2, so
    |m|^2 <= R^2 - P^2 / 9.  So its highest vertex has w_z >= -mu (i, first in index
    order, cannot lie lower than that), and the other two, below i, have w_z summing to at
    least -3 mu - w_i,z (which ends the rows j is looked for in).

    Work units (about 10 ns): 15 per row whose runs are found, one per vertex tested in
    them, 10 per pair kept.  With ``score`` False only count the work (the best is not
    raised; the count is then the same as when scoring does not raise it): see
    :func:`band_work`.  ``runs``, ``runs3`` (4, 2) int64 are scratch.
    """
    h = cols.shape[1]
    nrows = start.shape[0] - 1
    x, y, z = cols[0], cols[1], cols[2]
    grow = 1.0 + slack
    loose = 1.0 + 1e3 * slack
    third = 2.0 * math.pi / 3.0
    work = 0.0
    a = radii[i]
    if (a + 2.0 * big_r) * grow < best:
        return best, work
    dxi, dyi, dzi = x[i] / a, y[i] / a, z[i] / a
    ri = rows[i]
    floor = best / grow
    mu = math.sqrt(max(0.0, big_r * big_r - floor * floor / 9.0)) + margin * big_r
    if ri > _row_of(-mu / small_r - margin, nrows):
        return best, work
    # The rows of j end where two vertices no higher than the row's highest cannot reach it.
    low_z = -3.0 * mu - z[i] - margin * big_r
    q_first, q_last = ri, nrows - 1
    c_lo, c_hi = -2.0, 2.0
    t = best / grow - big_r
    if t > 0.0 and a < t:
        g = (t * t - a * a - big_r * big_r) / (2.0 * a * big_r)
        if g > 1.0 + margin:
            return best, work
        if g > -1.0:
            beta = math.acos(min(g, 1.0))
            a0, a1 = max(0.0, third - beta), min(math.pi, third + beta)
            c_hi = math.cos(a0) + margin
            c_lo = math.cos(a1) - margin
            # Rows the band's polar angles can reach.
            th = math.acos(min(1.0, max(-1.0, dzi)))
            pmin = 0.0 if a0 <= th <= a1 else min(abs(th - a0), abs(th - a1))
            if th + a0 <= math.pi <= th + a1:
                pmax = math.pi
            else:
                pmax = max(min(th + a0, 2.0 * math.pi - th - a0),
                           min(th + a1, 2.0 * math.pi - th - a1))
            q_first = max(ri, _row_of(math.cos(max(0.0, pmin - margin)) + margin, nrows))
            q_last = _row_of(math.cos(min(math.pi, pmax + margin)) - margin, nrows)
    inv_rho, zs_lo = _query(dzi, c_lo)
    _, zs_hi = _query(dzi, c_hi)
    phi_i = math.atan2(y[i], x[i])
    for q in range(q_first, q_last + 1):
        lo, hi = start[q], start[q + 1]
        first = i if q == ri else lo
        if first >= hi:
            continue
        top = zlim[1, q]
        if 2.0 * (big_r * top if top >= 0.0 else small_r * top) < low_z:
            break
        work += 15.0
        if c_lo < -1.0:
            n_runs = 1
            runs[0, 0], runs[0, 1] = lo, hi
        else:
            n_runs = _band_runs(bins, zlim, q, lo, hi, phi_i, dzi, inv_rho, c_lo, c_hi, zs_lo,
                                zs_hi, margin, runs)
        for e in range(n_runs):
            j_lo, j_hi = max(first, runs[e, 0]), runs[e, 1]
            if j_lo >= j_hi:
                continue
            work += j_hi - j_lo
            # Most runs hold no pair of the band: count first, vectorised, then visit.
            if j_lo != i and _band_count(x, y, z, radii, j_lo, j_hi, dxi, dyi, dzi, c_lo,
                                         c_hi) == 0:
                continue
            for j in range(j_lo, j_hi):
                # The cosine of the pair's angle, times r_j, against the band.
                cj = dxi * x[j] + dyi * y[j] + dzi * z[j]
                if j != i and (cj < c_lo * radii[j] or cj > c_hi * radii[j]):
                    continue
                p2, s2, ux, uy, uz = _pair_terms(x[i], y[i], z[i], x[j], y[j], z[j])
                if (p2 + big_r) * grow < best:
                    continue
                work += 10.0
                tau = best / loose - p2 + s2
                need = tau * tau - s2 * s2
                rj = rows[j]
                if s2 > 1e-3 * p2 and tau > 0.0 and need > 0.0:
                    # 2 s2 u*.w_k + r_k^2 >= need (enumerate_pruned's sharper test) implies
                    # cos(w_k, u*) >= (need - r_k^2) / (2 s2 r_k) >= g3 (decreasing in r_k).
                    g3 = (need - big_r * big_r) / (2.0 * s2 * big_r) - margin
                    if g3 > 1.0:
                        continue
                    un = math.sqrt(ux * ux + uy * uy + uz * uz)
                    uzn = min(1.0, max(-1.0, uz / un))
                    th = math.acos(uzn)
                    psi = math.acos(max(-1.0, g3)) + margin
                    k_first = max(rj, _row_of(math.cos(max(0.0, th - psi)) + margin, nrows))
                    k_last = _row_of(math.cos(min(math.pi, th + psi)) - margin, nrows)
                    inv_rho_u, zs3 = _query(uzn, g3)
                    phi_u = math.atan2(uy, ux)
                    cc = 2.0 * s2
                    cx, cy, cz = cc * ux, cc * uy, cc * uz
                    for qq in range(k_first, k_last + 1):
                        lo3, hi3 = start[qq], start[qq + 1]
                        first3 = j if qq == rj else lo3
                        if first3 >= hi3:
                            continue
                        work += 15.0
                        n3 = _band_runs(bins, zlim, qq, lo3, hi3, phi_u, uzn, inv_rho_u, g3,
                                        2.0, zs3, 1.0, margin, runs3)
                        for e3 in range(n3):
                            for k in range(max(first3, runs3[e3, 0]), runs3[e3, 1]):
                                work += 1.0
                                if cx * x[k] + cy * y[k] + cz * z[k] + radii[k] ** 2 < need:
                                    continue
                                if score:
                                    best = _score(cols, i, j, k, best, best_t)
                else:
                    for k in range(j, h):
                        if (p2 + radii[k]) * grow < best:
                            continue
                        work += 1.0
                        if score:
                            best = _score(cols, i, j, k, best, best_t)
    return best, work


@njit(cache=True, nogil=True)
def band_search(cols, radii, rows, start, zlim, bins, best, best_t, slack, margin, budget, first,
                step):
    """
    Return (max(best, max P over the multisets i <= j <= k), stop, work) by the band search.

    The index: ``cols`` (3, h) the vertices minus the origin, ``radii`` (h,) their norms,
    ``rows`` (h,) their rows; vertices sorted by row, then longitude; row q holds
    start[q]:start[q + 1], its directions' z in [zlim[0, q], zlim[1, q]] and
    zlim[2:, q] = 1 / sqrt(1 - z^2) there; ``bins`` (rows, nb + 1): bins[q, b] the first
    index of row q with longitude >= -pi + 2 pi b / nb (the row's end for b = nb).  Only
    the vertices i = first, first + step, ... start multisets (threads share them out);
    ``stop`` and ``work`` as for :func:`enumerate_pruned` (work in units of about 10 ns,
    see :func:`_band_vertex`).  Pruning is strict with the
    relative ``slack``, and every direction test is widened by ``margin``.
    """
    big_r, small_r = radii.max(), radii.min()
    runs = np.empty((4, 2), dtype=np.int64)
    runs3 = np.empty((4, 2), dtype=np.int64)
    work = 0.0
    for i in range(first, cols.shape[1], step):
        if work > budget:
            return best, i, work
        best, w = _band_vertex(cols, radii, rows, start, zlim, bins, i, big_r, small_r, best,
                               best_t, slack, margin, True, runs, runs3)
        work += w
    return best, -1, work


@njit(cache=True, nogil=True)
def band_work(cols, radii, rows, start, zlim, bins, best, best_t, slack, margin, samples,
              limit):
    """
    Return (predicted work of :func:`band_search`, raised lower bound).

    ``samples`` vertices evenly spread over the index are searched twice: first scoring,
    which raises ``best`` (best_t receives the triple when it does), then from that bound
    without scoring, whose mean work times h is the prediction (the search's own best only
    grows, so it does about this much or less).  The first pass stops once its work passes
    four times ``limit``'s share; the second with a prediction above ``limit`` as soon as
    the sampled work alone implies one.
    """
    h = cols.shape[1]
    big_r, small_r = radii.max(), radii.min()
    runs = np.empty((4, 2), dtype=np.int64)
    runs3 = np.empty((4, 2), dtype=np.int64)
    count = min(samples, h)
    acc, done = 0.0, 1
    for scoring in (True, False):
        acc = 0.0
        for s in range(count):
            i = int((s + 0.5) * h / count)
            best, w = _band_vertex(cols, radii, rows, start, zlim, bins, i, big_r, small_r,
                                   best, best_t, slack, margin, scoring, runs, runs3)
            acc += w
            done = s + 1
            if acc * h > (4.0 if scoring else 1.0) * limit * count:
                break
    return acc * h / done, best
