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

# cython: boundscheck=False, wraparound=False, cdivision=True
# Indices are safe: vertex indices run over 0..h-1 (h = cols.shape[1]); the bisections stay
# in [lo, hi) with hi <= h; a row of pairs (i, j), j in i..jend-1, is written to columns
# 0..jend-i-1 < h of ``pairs``; the sampled ranks are below the pair total, so the row walk
# stays in the rows counted; the ascent's triples index vertices and the candidates' slot
# m <= count.  Every entry point checks its arrays' shapes before entering the loops.
"""
The pruned enumeration of the 3-D solver, its origin and its work prediction.

With radii r_v = |v - o| about an origin o (P does not depend on o), the triangle
inequality of the nuclear norm gives P(i, j, k) <= P2(i, j) + r_k <= r_i + r_j + r_k, so
with the radii sorted whole loops and rows stop early; within a row a second-order bound
about the pair's best frame leaves only the third vertices that pass one linear test
(counted first, vectorised, then visited).  Conventions as in :mod:`._closed_forms`:
``cols`` (3, h) float64 holds the vertices (minus the origin) as rows x, y, z.
"""

from libc.math cimport sqrt
from libc.stdint cimport uint64_t
from libc.string cimport memcpy

import numpy as np

from ._closed_forms cimport PairTerms, face_normals, meeting_point, pair_terms, score

cdef extern from *:
    # An output row no other pointer of the loop reaches (C99 restrict, Cython's portable
    # spelling): without it the five rows of ``_pair_rows`` need more run-time alias checks
    # than GCC versions a loop for, and the loop stays scalar.
    ctypedef double* out_row "double * CYTHON_RESTRICT"


ctypedef struct Pruning:
    const double* x       # the vertices minus the origin, as coordinate rows (h,)
    const double* y
    const double* z
    const double* radii   # |v - o|, descending
    const double* r2      # radii squared
    Py_ssize_t h
    double grow           # 1 + slack: the radius tests' rounding slack
    double loose          # 1 + loose_factor slack: the sharper test's
    double rel_s2_min     # the sharper test only for s2 > rel_s2_min P2


ctypedef struct Third:
    Py_ssize_t end        # the row's third vertices are j..end-1 (radius test)
    bint sharp            # whether the linear test applies
    double cx, cy, cz     # 2 s2 u*
    double thr            # tau^2 - s2^2: k passes when 2 s2 u*.w_k + r_k^2 >= thr


cdef inline uint64_t _sign_bit(double v) noexcept nogil:
    """Return the sign bit of v (1 when v < 0, or v is -0.0)."""
    cdef uint64_t bits
    memcpy(&bits, &v, sizeof(double))
    return bits >> 63


cdef inline Py_ssize_t _third_count(const double* x, const double* y, const double* z,
                                    const double* r2, Py_ssize_t lo, Py_ssize_t hi,
                                    double cx, double cy, double cz,
                                    double thr) noexcept nogil:
    """
    Return how many k in lo:hi have c.w_k + |w_k|^2 >= thr (see ``enumerate_pruned``).

    Contiguous, with an integer count as the only reduction: the loop vectorises.  It
    counts the failures by the sign bit of a - thr, a = c.w_k + |w_k|^2 (a comparison's
    0/1 widened to 64 bits does not vectorise on baseline x86-64, SSE2).  For finite
    values that bit is set exactly when a < thr: a - thr is +0 when a == thr, and a is
    never -0 (its last term |w_k|^2 is at least +0).
    """
    cdef uint64_t fails = 0
    cdef Py_ssize_t k
    for k in range(lo, hi):
        fails += _sign_bit(cx * x[k] + cy * y[k] + cz * z[k] + r2[k] - thr)
    return (hi - lo) - <Py_ssize_t>fails


cdef inline void _pair_columns(const double* x, const double* y, const double* z,
                               Py_ssize_t i, Py_ssize_t lo, Py_ssize_t hi, out_row p2,
                               out_row s2, out_row ux, out_row uy,
                               out_row uz) noexcept nogil:
    """The loop of ``_pair_rows`` on disjoint output rows (vectorised: branch-free)."""
    cdef double xi = x[i], yi = y[i], zi = z[i]
    cdef PairTerms t
    cdef Py_ssize_t j, c
    for j in range(lo, hi):
        t = pair_terms(xi, yi, zi, x[j], y[j], z[j])
        c = j - lo
        p2[c] = t.p2
        s2[c] = t.s2
        ux[c] = t.ux
        uy[c] = t.uy
        uz[c] = t.uz


cdef inline void _pair_rows(const double* x, const double* y, const double* z, Py_ssize_t i,
                            Py_ssize_t lo, Py_ssize_t hi, double* out,
                            Py_ssize_t stride) noexcept nogil:
    """
    Write ``pair_terms`` (P2, s2, u*) of the pairs (i, j), j in lo:hi, to out's rows.

    out holds five rows of ``stride`` >= hi - lo doubles (C order), not overlapping x, y,
    z: column j - lo of rows 0..4 receives P2, s2, u*_x, u*_y, u*_z.
    """
    _pair_columns(x, y, z, i, lo, hi, out, out + stride, out + 2 * stride,
                  out + 3 * stride, out + 4 * stride)


cdef inline Py_ssize_t _last_reaching(const double* radii, Py_ssize_t lo, Py_ssize_t hi,
                                      double base, double mult,
                                      double floor) noexcept nogil:
    """
    Return the last k in lo:hi with base + mult radii[k] >= floor (radii decreasing).

    The test must hold at lo.  Branch-free bisection (the trip count depends on hi - lo
    only), so that the data-dependent comparisons cost no mispredictions.
    """
    cdef Py_ssize_t n = hi - lo, half, mid
    while n > 1:
        half = n // 2
        mid = lo + half
        lo = mid if base + mult * radii[mid] >= floor else lo
        n -= half
    return lo


cdef Py_ssize_t _pair_count(const double* radii, Py_ssize_t h, double best) noexcept nogil:
    """Return how many pairs i <= j pass r_i + 2 r_j >= best (two pointers)."""
    cdef Py_ssize_t end = h, count = 0, i
    for i in range(h):
        while end > i and radii[i] + 2.0 * radii[end - 1] < best:
            end -= 1
        if end <= i:
            break
        count += end - i
    return count


cdef inline bint _third_test(const Pruning* c, Py_ssize_t j, const double* pairs,
                             Py_ssize_t stride, Py_ssize_t col, double best,
                             Third* t) noexcept nogil:
    """
    Return whether a pair passes P2 + r_j >= best; if so write its third vertices to t.

    The pair (second vertex j) is column ``col`` of ``pairs`` (rows P2, s2, u*, ``stride``
    apart).  t receives the end of the k range (P2 + r_k >= best) and the linear test,
    with tau = best - P2 + s2 (with the loose slack), used only when s2 > rel_s2_min P2
    (u* carries rounding otherwise) and tau > 0.
    """
    cdef double p2 = pairs[col], s2 = pairs[stride + col]
    if (p2 + c.radii[j]) * c.grow < best:
        return False
    t.end = _last_reaching(c.radii, j, c.h, p2, 1.0, best / c.grow) + 1
    cdef double tau = best / c.loose - p2 + s2
    t.sharp = s2 > c.rel_s2_min * p2 and tau > 0.0
    cdef double s = 2.0 * s2
    t.cx = s * pairs[2 * stride + col]
    t.cy = s * pairs[3 * stride + col]
    t.cz = s * pairs[4 * stride + col]
    t.thr = tau * tau - s2 * s2
    return True


cdef inline double _visit(const Pruning* c, Py_ssize_t i, Py_ssize_t j, const Third* t,
                          double best, long long* best_t, double* work) noexcept nogil:
    """Score the third vertices of the pair (i, j) that pass its test; return the best."""
    cdef Py_ssize_t k
    for k in range(j, t.end):
        if t.sharp and t.cx * c.x[k] + t.cy * c.y[k] + t.cz * c.z[k] + c.r2[k] < t.thr:
            continue
        best = score(c.x, c.y, c.z, i, j, k, best, best_t)
        work[0] += 1.0
    return best


cdef double _pruned_row(const Pruning* c, Py_ssize_t i, double best, long long* best_t,
                        double* pairs, Py_ssize_t stride, double* work) noexcept nogil:
    """Search the multisets i <= j <= k of row i; return the best, add to work."""
    # The j loop stops once r_i + 2 r_j cannot reach best (radii decrease).
    cdef Py_ssize_t jend = _last_reaching(c.radii, i, c.h, c.radii[i], 2.0,
                                          best / c.grow) + 1
    cdef Py_ssize_t j
    cdef Third t
    _pair_rows(c.x, c.y, c.z, i, i, jend, pairs, stride)
    work[0] += (jend - i) / 6.0
    for j in range(i, jend):
        if not _third_test(c, j, pairs, stride, j - i, best, &t):
            continue
        work[0] += 10.0 + 0.1 * (t.end - j)
        # Most rows have no third vertex left: count first, vectorised, then visit.
        if t.sharp and _third_count(c.x, c.y, c.z, c.r2, j, t.end, t.cx, t.cy, t.cz,
                                    t.thr) == 0:
            continue
        best = _visit(c, i, j, &t, best, best_t, work)
    return best


cdef Py_ssize_t _pruned_rows(const Pruning* c, Py_ssize_t first, Py_ssize_t step,
                             double budget, double* best, long long* best_t, double* pairs,
                             Py_ssize_t stride, double* work) noexcept nogil:
    """Search the rows first, first + step, ...; return the first not searched, or -1."""
    cdef Py_ssize_t i = first
    while i < c.h:
        if work[0] > budget:
            return i
        if 3.0 * c.radii[i] * c.grow < best[0]:
            break
        best[0] = _pruned_row(c, i, best[0], best_t, pairs, stride, work)
        i += step
    return -1


cdef void _setup(Pruning* c, const double[:, ::1] cols, const double[::1] radii,
                 double[::1] row, double slack, double loose_factor,
                 double rel_s2_min) noexcept nogil:
    """Fill the search context; row receives the squared radii."""
    cdef Py_ssize_t k, h = cols.shape[1]
    c.x = &cols[0, 0]
    c.y = &cols[1, 0]
    c.z = &cols[2, 0]
    c.radii = &radii[0]
    for k in range(h):
        row[k] = radii[k] * radii[k]
    c.r2 = &row[0]
    c.h = h
    c.grow = 1.0 + slack
    c.loose = 1.0 + loose_factor * slack
    c.rel_s2_min = rel_s2_min


cdef _check(const double[:, ::1] cols, const double[::1] radii, double[::1] row,
            double[:, ::1] pairs, Py_ssize_t width, str name):
    """Raise ValueError unless cols (3, h >= 1), radii (h,), row (>= h), pairs (5, >= width)."""
    cdef Py_ssize_t h = cols.shape[1]
    if (cols.shape[0] != 3 or h < 1 or radii.shape[0] != h or row.shape[0] < h
            or pairs.shape[0] < 5 or pairs.shape[1] < width):
        raise ValueError(f'{name}: need cols (3, h >= 1), radii (h,), row (>= h), '
                         f'pairs (5, >= {width})')


def enumerate_pruned(cols, const double[::1] radii, double best, long long[::1] best_t,
                     double slack, double budget, double[::1] row, double[:, ::1] pairs,
                     Py_ssize_t first, Py_ssize_t step, double loose_factor,
                     double rel_s2_min):
    """
    Return (max(best, max P over the multisets i <= j <= k), stop, work) with bound pruning.

    Only the rows i = first, first + step, ... are searched (threads share the rows out;
    step >= 1).  Releases the GIL.

    best_t (3,) int64 is updated to the best triple (indices into cols).  ``stop`` is -1
    when the search is complete, else the first row i not searched because the work (in
    units of about 10 ns: one per scored triple, a sixth per pair computed, 10 per pair
    kept plus a tenth per third vertex tested) passed ``budget``: the value is then only a
    lower bound over the rows before.  ``work`` is the work done.

    ``cols`` (3, h) float64 (any layout: copied once unless C-contiguous) holds the
    vertices minus an origin o, ordered by ``radii`` (h,) = |v - o| descending; ``best``
    is a lower bound (attained).  P does not depend on o, and by the triangle inequality
    of the nuclear norm P(i, j, k) <= P2(i, j) + r_k <= r_i + r_j + r_k, with
    P2(i, j) = ||v_i e_0^T + v_j e_1^T||_*.  With the radii sorted, the loops over i and j
    stop once r_i + 2 r_j cannot reach ``best``, and each row (i, j) holds only the k
    (found by bisection) with P2(i, j) + r_k >= best.  Within a row a sharper bound skips
    most k before P is computed: a frame at angle theta from the pair's best frame loses
    at least s2 (1 - cos theta) of P2 (s2 the pair matrix's smaller singular value) and
    turns the third face normal by at most theta from the pair's u*, so
    P(i, j, k) <= P2 - s2 + |s2 + r_k exp(i alpha_k)|, alpha_k the angle of w_k = v_k - o
    from u*.  That reaches ``best`` only when 2 s2 u*.w_k + r_k^2 >= tau^2 - s2^2,
    tau = best - P2 + s2: a linear test, vectorised, and a row none passes is done.
    Pruning is strict, with a relative ``slack``; the sharper test has ``loose_factor``
    times more (SHARP_SLACK_FACTOR) and applies only when s2 > ``rel_s2_min`` P2
    (REL_SHARP_S2), as u* otherwise carries rounding; so it never drops a triple that
    could beat ``best``.  ``row`` (h,) float64 and ``pairs`` (5, h) float64 (not
    overlapping cols) are scratch (a row of pairs at a time is computed vectorised).
    """
    cdef const double[:, ::1] cm = np.ascontiguousarray(cols, dtype=np.float64)
    _check(cm, radii, row, pairs, cm.shape[1], 'enumerate_pruned')
    if best_t.shape[0] < 3 or first < 0 or step < 1:
        raise ValueError('enumerate_pruned: need best_t (3,), first >= 0, step >= 1')
    cdef Pruning c
    cdef double work = 0.0
    cdef Py_ssize_t stop
    with nogil:
        _setup(&c, cm, radii, row, slack, loose_factor, rel_s2_min)
        stop = _pruned_rows(&c, first, step, budget, &best, &best_t[0], &pairs[0, 0],
                            pairs.shape[1], &work)
    return best, stop, work


cdef Py_ssize_t _row_ends(const Pruning* c, double best, long long* ends,
                          Py_ssize_t* rows) noexcept nogil:
    """Write the rows' ends (pairs (i, j), i <= j < ends[i]); return the pairs' total."""
    cdef Py_ssize_t i, total = 0
    cdef double floor = best / c.grow
    rows[0] = 0
    for i in range(c.h):
        if 3.0 * c.radii[i] * c.grow < best:
            break
        ends[i] = _last_reaching(c.radii, i, c.h, c.radii[i], 2.0, floor) + 1
        total += ends[i] - i
        rows[0] = i + 1
    return total


cdef void _sample(const Pruning* c, Py_ssize_t i, Py_ssize_t j, double best, double* pairs,
                  double* acc) noexcept nogil:
    """Add to acc the work ``enumerate_pruned`` spends on the pair (i, j) from best."""
    cdef Third t
    _pair_rows(c.x, c.y, c.z, i, j, j + 1, pairs, 1)
    acc[0] += 1.0 / 6.0
    if not _third_test(c, j, pairs, 1, 0, best, &t):
        return
    acc[0] += 10.0 + 0.1 * (t.end - j)
    if t.sharp:
        acc[0] += _third_count(c.x, c.y, c.z, c.r2, j, t.end, t.cx, t.cy, t.cz, t.thr)
    else:
        acc[0] += t.end - j


cdef double _predicted(const Pruning* c, double best, Py_ssize_t samples, long long* ends,
                       double* pairs) noexcept nogil:
    """Return the mean sampled work times the pairs (see ``pruned_work``)."""
    cdef Py_ssize_t rows, s, rank, j, i = 0, before = 0
    cdef Py_ssize_t total = _row_ends(c, best, ends, &rows)
    if total == 0:
        return 0.0
    cdef Py_ssize_t count = samples if samples < total else total
    cdef double acc = 0.0
    for s in range(count):
        rank = <Py_ssize_t>((s + 0.5) * total / count)
        while before + ends[i] - i <= rank and i < rows - 1:
            before += ends[i] - i
            i += 1
        j = i + rank - before
        if j > ends[i] - 1:
            j = ends[i] - 1
        _sample(c, i, j, best, pairs, &acc)
    return acc * total / count


def pruned_work(cols, const double[::1] radii, double best, double slack,
                Py_ssize_t samples, double[::1] row, double[:, ::1] pairs,
                double loose_factor, double rel_s2_min):
    """
    Return the predicted work of ``enumerate_pruned`` (its units) for a lower bound best.

    The pairs i <= j of the radius test r_i + 2 r_j >= best are ranked row by row, and
    ``samples`` (>= 1) of them, evenly spread over the ranks, get exactly the work
    ``enumerate_pruned`` spends on them: a sixth for the pair, 10 plus a tenth per third
    vertex tested when it passes P2 + r_j >= best, and one per third vertex the sharper test
    lets through.  Their mean times the number of pairs is returned (0 when none pass).
    The enumeration's own best only grows, so it does at most this much (up to sampling).
    Arguments are as for ``enumerate_pruned`` (cols (3, h), radii (h,) descending, best,
    slack, loose_factor, rel_s2_min); ``row`` (h,) and ``pairs`` (5, 1) float64 are
    scratch, and the rows' ends ((h,) int64) are allocated here.  Releases the GIL.
    """
    cdef const double[:, ::1] cm = np.ascontiguousarray(cols, dtype=np.float64)
    _check(cm, radii, row, pairs, 1, 'pruned_work')
    if samples < 1:
        raise ValueError('pruned_work: need samples >= 1')
    cdef long long[::1] ends = np.empty(cm.shape[1], dtype=np.int64)
    cdef Pruning c
    cdef double out
    with nogil:
        _setup(&c, cm, radii, row, slack, loose_factor, rel_s2_min)
        out = _predicted(&c, best, samples, &ends[0], &pairs[0, 0])
    return out


def pair_count(const double[::1] radii, double best):
    """
    Return how many pairs i <= j pass r_i + 2 r_j >= best (radii (h,) sorted descending).

    The pruned enumeration's work is roughly proportional to it.  Two pointers: the end of
    the j range only moves back as i grows.
    """
    cdef Py_ssize_t h = radii.shape[0]
    if h == 0:
        return 0
    return _pair_count(&radii[0], h, best)


def pair_rows(const double[::1] x, const double[::1] y, const double[::1] z, Py_ssize_t i,
              Py_ssize_t lo, Py_ssize_t hi, double[:, ::1] out):
    """
    For the pairs (i, j), j in lo:hi, write P2, s2 and the pair's third face normal u*.

    x, y, z (h,) float64 are the vertices' coordinates.  A = [m1 m2] (3 x 2) is the pair's
    part of M, P2 = ||A||_* its nuclear norm, s2 its smaller singular value and
    Q = A (A^T A)^(-1/2) its polar factor (the pair's best frame); u* = Q e_2.  out
    (5, >= hi - lo) float64 receives rows P2, s2, u*_x, u*_y, u*_z; s2 is 0 where A is
    (numerically) rank-deficient (``pair_terms``).
    """
    cdef Py_ssize_t h = x.shape[0]
    if (y.shape[0] != h or z.shape[0] != h or not 0 <= i < h or not 0 <= lo <= hi <= h
            or out.shape[0] < 5 or out.shape[1] < hi - lo):
        raise ValueError('pair_rows: need x, y, z (h,), 0 <= i < h, 0 <= lo <= hi <= h, '
                         'out (5, >= hi - lo)')
    if hi > lo:
        with nogil:
            _pair_rows(&x[0], &y[0], &z[0], i, lo, hi, &out[0, 0], out.shape[1])


cdef bint _seen(const long long* triples, const Py_ssize_t* order, Py_ssize_t p) noexcept nogil:
    """Return whether a triple before position p of ``order`` is the multiset of order[p]'s."""
    cdef const long long* t = &triples[3 * order[p]]
    cdef const long long* o
    cdef Py_ssize_t q
    for q in range(p):
        o = &triples[3 * order[q]]
        if (min(t[0], t[1], t[2]) == min(o[0], o[1], o[2])
                and max(t[0], t[1], t[2]) == max(o[0], o[1], o[2])
                and t[0] + t[1] + t[2] == o[0] + o[1] + o[2]):
            return True
    return False


cdef Py_ssize_t _candidates(const double* x, const double* y, const double* z, Py_ssize_t h,
                            const double* frames, const long long* triples,
                            const Py_ssize_t* order, Py_ssize_t s, Py_ssize_t count,
                            double* cand) noexcept nogil:
    """Write the centroid and the meeting points of the best distinct triples to cand."""
    cdef double sx = 0.0, sy = 0.0, sz = 0.0
    cdef double u[9]
    cdef double axis[3]
    cdef double t[4]
    cdef Py_ssize_t j, p, r, m = 1
    for j in range(h):
        sx += x[j]
        sy += y[j]
        sz += z[j]
    cand[0] = sx / h
    cand[1] = sy / h
    cand[2] = sz / h
    for p in range(s):
        if m > count:
            break
        if _seen(triples, order, p):
            continue
        r = order[p]
        face_normals(&frames[9 * r], u)
        axis[0] = frames[9 * r + 2]
        axis[1] = frames[9 * r + 5]
        axis[2] = frames[9 * r + 8]
        meeting_point(x, y, z, &triples[3 * r], u, axis, t)
        cand[3 * m] = t[0]
        cand[3 * m + 1] = t[1]
        cand[3 * m + 2] = t[2]
        m += 1
    return m


cdef void _distances(const double* x, const double* y, const double* z, Py_ssize_t h,
                     const double* o, double sign, double* out) noexcept nogil:
    """Write sign |v_j - o| to out[j]."""
    cdef Py_ssize_t j
    cdef double dx, dy, dz
    for j in range(h):
        dx = x[j] - o[0]
        dy = y[j] - o[1]
        dz = z[j] - o[2]
        out[j] = sign * sqrt(dx * dx + dy * dy + dz * dz)


cdef Py_ssize_t _fewest(double* ranked, Py_ssize_t m, Py_ssize_t h, double best,
                        Py_ssize_t* kept_pairs) noexcept nogil:
    """
    Return the row of ranked (m, h), each -radii ascending, leaving fewest pairs (the
    first on a tie); write its ``pair_count`` to kept_pairs.  The rows are negated.
    """
    cdef Py_ssize_t q, j, pairs, kept = 0
    cdef double* row
    kept_pairs[0] = -1
    for q in range(m):
        row = ranked + q * h
        for j in range(h):
            row[j] = -row[j]
        pairs = _pair_count(row, h, best)
        if kept_pairs[0] < 0 or pairs < kept_pairs[0]:
            kept = q
            kept_pairs[0] = pairs
    return kept


cdef double _largest(const double* values, Py_ssize_t s) noexcept nogil:
    """Return the largest of values[0:s] (s >= 1)."""
    cdef double best = values[0]
    cdef Py_ssize_t r
    for r in range(1, s):
        if values[r] > best:
            best = values[r]
    return best


def pruning_origin(cols, const double[:, :, ::1] frames, const double[::1] values,
                   const long long[:, ::1] triples, Py_ssize_t count, double[::1] radii):
    """
    Pick the pruned enumeration's origin; return (origin (3,), pairs left by it).

    Candidates: the centroid, then the least-squares meeting points (``meeting_point``) of
    the face normal lines of the ascent's best ``count`` distinct triples (frames (s, 3, 3)
    float64, values (s,) float64, triples (s, 3) int64; ranked by value, ties in index
    order).  The one with the fewest pairs left to the radius test (``pair_count`` against
    the best value) wins (the first on a tie); its radii |v - o| go to ``radii`` (h,)
    float64.  ``cols`` (3, h) float64 as for the ascent (unit radius; any layout).
    The candidates' radii are sorted together in one (count + 1, h) float64 array
    allocated here (one numpy sort call instead of one per candidate).
    """
    cdef const double[:, ::1] cm = np.ascontiguousarray(cols, dtype=np.float64)
    cdef Py_ssize_t h = cm.shape[1], s = values.shape[0], q, m, kept, kept_pairs
    if (cm.shape[0] != 3 or h < 1 or s < 1 or frames.shape[0] != s or frames.shape[1] != 3
            or frames.shape[2] != 3 or triples.shape[0] != s or triples.shape[1] != 3
            or count < 0 or radii.shape[0] < h):
        raise ValueError('pruning_origin: need cols (3, h >= 1), frames (s >= 1, 3, 3), '
                         'values (s,), triples (s, 3), count >= 0, radii (>= h)')
    cdef double best = _largest(&values[0], s)
    cdef Py_ssize_t[::1] order = np.argsort(np.negative(values), kind='stable')
    cand_arr = np.empty((count + 1, 3))
    cdef double[:, ::1] cand = cand_arr
    cdef const double* x = &cm[0, 0]
    cdef const double* y = &cm[1, 0]
    cdef const double* z = &cm[2, 0]
    with nogil:
        m = _candidates(x, y, z, h, &frames[0, 0, 0], &triples[0, 0], &order[0], s, count,
                        &cand[0, 0])
    dist_arr = np.empty((m, h))
    cdef double[:, ::1] dist = dist_arr
    with nogil:
        for q in range(m):
            _distances(x, y, z, h, &cand[q, 0], -1.0, &dist[q, 0])
    dist_arr.sort(axis=1)    # -radii ascending: radii descending
    with nogil:
        kept = _fewest(&dist[0, 0], m, h, best, &kept_pairs)
        _distances(x, y, z, h, &cand[kept, 0], 1.0, &radii[0])
    return cand_arr[kept].copy(), kept_pairs
