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
# Indices are safe whatever the index arrays hold: the entry points check every shape (and
# that start[0] >= 0, start is non-decreasing and start[nrows] <= h), every run end read
# from ``bins`` is clamped into its row's start[q]:start[q + 1] (:func:`_phi_index`),
# every row read from ``rows`` into 0..nrows-1 (:func:`_row_at`) and every computed row by
# :func:`_row_of`, so vertex indices stay in 0..h-1, rows in 0..nrows-1 and bins in 0..nb.
# cdivision: C division, no zero checks.  Divisors are non-zero on any valid index (radii
# > 0, s2 > 0 where divided by, guarded cosines); a zero one (degenerate input) gives inf or
# NaN as numpy would, never an exception.  The tests on inf (``== INFINITY``) are exact: no
# build uses -ffinite-math-only (-ffast-math).
"""
The band search (compiled): every vertex triple of a round hull that can beat a lower bound.

About an origin o, with a = |v_i - o|, b = |v_j - o| and phi the angle between them, the
pair value is P2(i, j)^2 = a^2 + b^2 + 2 a b cos(phi - 120 deg), and
P(i, j, k) <= P2(i, j) + r_k <= P2(i, j) + R (R the largest radius).  So a pair can reach a
lower bound L only if its directions are about 120 degrees apart: with b <= R and
T = L - R, either a >= T or cos(phi - 120 deg) >= (T^2 - a^2 - R^2) / (2 a R) (P2^2 is
convex in b, so its largest value on [0, R] is at an end).  When the radii are all close to
R (points on a sphere, about its centre) that band is narrow, and the second-order bound of
the pruned enumeration confines the third vertex to a small cap around the pair's u*.
The index (built on the Python side) sorts the unit directions into rows of equal z
height (equal areas) and each row by longitude, so that a band or a cap is a few contiguous
runs per row, found in O(1) from a per-row longitude table.  Each multiset i <= j <= k (in
index order) is met once, from its pair (i, j): queries only look at rows from their own
row down.

Work is counted in units of about 10 ns (see :func:`band_search`).  No loop reassociates
or contracts (the build has no FMA), so values and work counts are those of the same
operations in the order written, whatever the vector width.

The index arrays: ``cols`` (3, h) float64 C-contiguous, the vertices minus the origin, in
index order (vertex k is cols[:, k]); ``radii`` (h,) float64 their norms;
``rows`` (h,) int32 their rows; ``start`` (nrows + 1,) int64, row q holds
start[q]:start[q + 1]; ``zlim`` (4, nrows) float64, the least and largest direction z of
each row and 1 / sqrt(1 - z^2) there (inf at a pole); ``bins`` (nrows, nb + 1) int32,
bins[q, b] the first index of row q with longitude >= -pi + 2 pi b / nb (its end at nb).
"""

from libc.math cimport INFINITY, M_PI, acos, atan2, cos, fabs, floor, sqrt

from ._closed_forms cimport PairTerms, pair_terms, score

cdef extern from *:
    """
    /* acos(x) ~ sqrt(1 - x) p(x) on [0, 1] (Abramowitz and Stegun 4.4.46), p's
       coefficients from degree 0 up.  The approximation's error is 2e-8 (A and S), 2.2e-8
       measured on 2e6 points; GP_ACOS_ERROR bounds it with rounding to spare, and the
       band runs widen by it. */
    static const double GP_ACOS_POLY[8] = {
        1.5707963050, -0.2145988016, 0.0889789874, -0.0501743046, 0.0308918810,
        -0.0170881256, 0.0066700901, -0.0012624911};
    #define GP_ACOS_ERROR 1e-7
    /* A cosine bound outside [-1, 1]: c_lo = -GP_ALL_COS, c_hi = GP_ALL_COS take every
       direction (and zu / c = GP_ALL_COS is no row's height). */
    #define GP_ALL_COS 2.0
    """
    const double GP_ACOS_POLY[8]
    const double GP_ACOS_ERROR
    const double ALL_COS "GP_ALL_COS"

#: Coefficients of acos(x) ~ sqrt(1 - x) p(x) on [0, 1] (Abramowitz and Stegun 4.4.46).
_ACOS_POLY = tuple([GP_ACOS_POLY[c] for c in range(8)])
#: Bound on the error of that approximation (2.2e-8 measured on 2e6 points), radians.
_ACOS_ERROR = GP_ACOS_ERROR

cdef enum:
    WORK_ROW = 15       # work units per row whose runs are found
    WORK_PAIR = 10      # per pair kept (past its P2 + R test)


cdef struct Index:
    # The direction index (see the module docstring), as raw pointers.
    const double* x             # coordinates of vertex k: x[k], y[k], z[k]
    const double* y
    const double* z
    const double* radii
    const int* rows
    const long long* start
    const double* zlim          # (4, nrows), C order
    const int* bins             # (nrows, nb + 1), C order
    Py_ssize_t h
    Py_ssize_t nrows
    Py_ssize_t nb
    double big_r                # the largest and least radius
    double small_r


cdef struct Search:
    # A search's parameters and state.
    double grow                 # 1 + slack: every prune is strict by this factor
    double loose                # 1 + loose_factor * slack, for the sharper (cap) test
    double margin               # widening of the direction tests (cosines and radians)
    double rel_s2_min           # s2 below this times P2: u* not trusted, no cap
    bint score                  # False: only count the work
    long long* best_t
    double best
    double work


cdef struct Vertex:
    # What vertex i's pair band sets up for the rows of j.
    Py_ssize_t i
    Py_ssize_t row
    double dx, dy, dz           # its unit direction
    double phi                  # its longitude
    double c_lo, c_hi           # the band: c_lo <= cos(angle(v_i, v_j)) <= c_hi
    double inv_rho, zs_lo, zs_hi
    double low_z                # the rows of j end where they cannot reach this
    Py_ssize_t q_first, q_last


# --- The runs of a band in one row ------------------------------------------------------------


cdef inline double _max(double a, double b) noexcept nogil:
    """Return max(a, b) as Python's max does (a single maxsd; libm's fmax is a call)."""
    return b if b > a else a


cdef inline double _min(double a, double b) noexcept nogil:
    """Return min(a, b) as Python's min does (a single minsd)."""
    return b if b < a else a


cdef inline double _acos(double x) noexcept nogil:
    """Return acos(x) for x in [-1, 1] to within GP_ACOS_ERROR (a quarter of libm's cost)."""
    cdef double t = fabs(x)
    cdef double p = GP_ACOS_POLY[7]
    cdef int c
    for c in range(6, -1, -1):
        p = p * t + GP_ACOS_POLY[c]
    cdef double a = sqrt(_max(0.0, 1.0 - t)) * p
    return a if x >= 0.0 else M_PI - a


cdef inline Py_ssize_t _phi_index(const Index* ix, Py_ssize_t q, Py_ssize_t lo, Py_ssize_t hi,
                                  double a, bint after) noexcept nogil:
    """
    Return a run end of row q (clamped into lo:hi) from its longitude table alone.

    With ``after`` False an index at or before the row's first with longitude >= a; with
    ``after`` True one past every index with longitude <= a: one bin of slack each way.
    (Refining it on the longitudes themselves would cost two cache misses a run on large
    hulls.)
    """
    cdef Py_ssize_t nb = ix.nb
    cdef double b = floor((a + M_PI) * (nb / (2.0 * M_PI)))
    b = b + 2.0 if after else b - 1.0
    cdef Py_ssize_t v = ix.bins[q * (nb + 1) + <Py_ssize_t>_min(_max(b, 0.0), <double>nb)]
    return lo if v < lo else (hi if v > hi else v)


cdef Py_ssize_t _arc(const Index* ix, Py_ssize_t q, Py_ssize_t lo, Py_ssize_t hi, double a,
                     double b, Py_ssize_t* out, Py_ssize_t m) noexcept nogil:
    """Append the runs of row q with longitude in [a, b] (b - a < 2 pi wraps) to out[2 m:]."""
    cdef double two_pi = 2.0 * M_PI
    if b - a >= two_pi:
        out[2 * m] = lo
        out[2 * m + 1] = hi
        return m + 1
    while a >= M_PI:
        a -= two_pi
        b -= two_pi
    while a < -M_PI:
        a += two_pi
        b += two_pi
    out[2 * m] = _phi_index(ix, q, lo, hi, a, False)
    if b <= M_PI:
        out[2 * m + 1] = _phi_index(ix, q, lo, hi, b, True)
        return m + 1
    out[2 * m + 1] = hi
    out[2 * m + 2] = lo
    out[2 * m + 3] = _phi_index(ix, q, lo, hi, b - two_pi, True)
    return m + 2


cdef inline void _cos_range(const Index* ix, Py_ssize_t q, double zu, double c_lo,
                            double c_hi, double zs_lo, double zs_hi, double* xa,
                            double* xb) noexcept nogil:
    """
    Write the least X_a of (c_lo - zu z) / sqrt(1 - z^2) and the largest X_b of (c_hi - ...).

    Over the heights z of row q: each at an end or at z = zu / c (zs_lo, zs_hi), the only
    stationary point.  The row's ends are finite (not at a pole).
    """
    cdef Py_ssize_t n = ix.nrows
    cdef double z0 = ix.zlim[q], z1 = ix.zlim[n + q]
    cdef double inv0 = ix.zlim[2 * n + q], inv1 = ix.zlim[3 * n + q]
    xa[0] = _min((c_lo - zu * z0) * inv0, (c_lo - zu * z1) * inv1)
    if z0 < zs_lo < z1:
        xa[0] = _min(xa[0], (c_lo - zu * zs_lo) / sqrt(1.0 - zs_lo * zs_lo))
    xb[0] = _max((c_hi - zu * z0) * inv0, (c_hi - zu * z1) * inv1)
    if z0 < zs_hi < z1:
        xb[0] = _max(xb[0], (c_hi - zu * zs_hi) / sqrt(1.0 - zs_hi * zs_hi))


cdef Py_ssize_t _band_runs(const Index* ix, Py_ssize_t q, Py_ssize_t lo, Py_ssize_t hi,
                           double phi_u, double zu, double inv_rho, double c_lo, double c_hi,
                           double zs_lo, double zs_hi, double margin,
                           Py_ssize_t* out) noexcept nogil:
    """
    Write the runs of row q that may hold directions d with c_lo <= u.d <= c_hi; count them.

    The runs [out[2 e], out[2 e + 1]) lie in the row's indices lo:hi (at most 4 runs, out
    holds 8).  u = (rho_u cos phi_u, rho_u sin phi_u, zu), ``inv_rho`` = 1 / rho_u (inf on
    the axis); ``zs_lo``, ``zs_hi`` = zu / c_lo, zu / c_hi (anything outside [-1, 1] when c
    is 0).  For d at height z and longitude offset t, u.d = rho_u sqrt(1 - z^2) cos t + zu z,
    increasing in cos t, so the row's offsets in the band have cos t in [X_a, X_b] / rho_u
    (:func:`_cos_range`).  A query on the axis, or a row with a direction on it, takes the
    whole row.  Widened by ``margin`` (cosines and radians) against rounding.
    """
    cdef Py_ssize_t n = ix.nrows, m
    cdef double xa, xb, t0, t1
    if (inv_rho == INFINITY or ix.zlim[2 * n + q] == INFINITY
            or ix.zlim[3 * n + q] == INFINITY):
        out[0] = lo
        out[1] = hi
        return 1
    _cos_range(ix, q, zu, c_lo, c_hi, zs_lo, zs_hi, &xa, &xb)
    xa = xa * inv_rho - margin
    xb = xb * inv_rho + margin
    if xa > 1.0 or xb < -1.0 or xa > xb:
        return 0
    t0 = _max(0.0, (_acos(xb) if xb < 1.0 else 0.0) - margin - GP_ACOS_ERROR)
    t1 = _min(M_PI, (_acos(xa) if xa > -1.0 else M_PI) + margin + GP_ACOS_ERROR)
    if t0 <= 2.0 * margin:
        if t1 >= M_PI - 2.0 * margin:
            out[0] = lo
            out[1] = hi
            return 1
        return _arc(ix, q, lo, hi, phi_u - t1, phi_u + t1, out, 0)
    if t1 >= M_PI - 2.0 * margin:
        return _arc(ix, q, lo, hi, phi_u + t0, phi_u + 2.0 * M_PI - t0, out, 0)
    m = _arc(ix, q, lo, hi, phi_u + t0, phi_u + t1, out, 0)
    return _arc(ix, q, lo, hi, phi_u - t1, phi_u - t0, out, m)


cdef inline double _inv_rho(double uz) noexcept nogil:
    """Return 1 / rho_u = 1 / sqrt(1 - uz^2) for :func:`_band_runs` (inf on the axis)."""
    cdef double rho = sqrt(_max(0.0, 1.0 - uz * uz))
    return 1.0 / rho if rho > 0.0 else INFINITY


cdef inline double _z_stationary(double uz, double c) noexcept nogil:
    """Return zu / c for :func:`_band_runs` (ALL_COS, outside [-1, 1], when c is 0)."""
    return uz / c if c != 0.0 else ALL_COS


cdef inline Py_ssize_t _row_of(double z, Py_ssize_t rows_count) noexcept nogil:
    """Return the row of direction height z (rows of equal height, from z = 1 down)."""
    cdef double r = (1.0 - z) * (0.5 * rows_count)
    if not r >= 0.0:            # also NaN
        return 0
    if r >= rows_count - 1:
        return rows_count - 1
    return <Py_ssize_t>r


cdef inline Py_ssize_t _row_at(const Index* ix, Py_ssize_t v) noexcept nogil:
    """Return the row of vertex v, clamped into 0..nrows-1 (a no-op on a valid index)."""
    cdef Py_ssize_t r = ix.rows[v]
    return 0 if r < 0 else (ix.nrows - 1 if r >= ix.nrows else r)


cdef inline double _band_count(const Index* ix, Py_ssize_t lo, Py_ssize_t hi, double ux,
                               double uy, double uz, double c_lo, double c_hi) noexcept nogil:
    """
    Return how many k in lo:hi have c_lo r_k <= u.w_k <= c_hi r_k (the band test of j).

    Contiguous and branch-free: the loop vectorises.  The count is summed as a double of
    selected 1.0s (exact), which GCC vectorises in order; an integer sum of the compare
    masks does not vectorise with SSE2 alone.  Its arithmetic is the visit's, so the visit
    that follows a non-zero count finds the same vertices.
    """
    cdef const double* x = ix.x
    cdef const double* y = ix.y
    cdef const double* z = ix.z
    cdef const double* r = ix.radii
    cdef Py_ssize_t k
    cdef double c, n = 0.0
    for k in range(lo, hi):
        c = ux * x[k] + uy * y[k] + uz * z[k]
        n += 1.0 if (c >= c_lo * r[k]) & (c <= c_hi * r[k]) else 0.0
    return n


# --- The multisets from one vertex ------------------------------------------------------------


cdef void _angle_band(const Index* ix, double margin, double beta, Vertex* v) noexcept nogil:
    """
    Set v's band to the pair angles [120 deg - beta, 120 deg + beta], and its rows of j.

    The rows are those the band's polar angles can reach from v's polar angle th.
    """
    cdef Py_ssize_t n = ix.nrows
    cdef double third = 2.0 * M_PI / 3.0
    cdef double a0 = _max(0.0, third - beta), a1 = _min(M_PI, third + beta)
    cdef double th, pmin, pmax
    v.c_hi = cos(a0) + margin
    v.c_lo = cos(a1) - margin
    th = acos(_min(1.0, _max(-1.0, v.dz)))
    pmin = 0.0 if a0 <= th <= a1 else _min(fabs(th - a0), fabs(th - a1))
    if th + a0 <= M_PI <= th + a1:
        pmax = M_PI
    else:
        pmax = _max(_min(th + a0, 2.0 * M_PI - th - a0), _min(th + a1, 2.0 * M_PI - th - a1))
    v.q_first = max(v.row, _row_of(cos(_max(0.0, pmin - margin)) + margin, n))
    v.q_last = _row_of(cos(_min(M_PI, pmax + margin)) - margin, n)


cdef bint _vertex_band(const Index* ix, const Search* s, Py_ssize_t i,
                       Vertex* v) noexcept nogil:
    """
    Set up vertex i's pair band and rows of j in v; return False if i starts no multiset.

    Every multiset that can reach ``best`` has its centroid m within mu of the origin: with
    w = v - o, P^2 <= 2 tr G = sum over pairs |w_a - w_b|^2 = 3 sum |w_a|^2 - 9 |m|^2, so
    |m|^2 <= R^2 - P^2 / 9.  So its highest vertex has w_z >= -mu (i, first in index order,
    cannot lie lower than that), and the other two, below i, have w_z summing to at least
    -3 mu - w_i,z (which ends the rows j is looked for in).
    """
    cdef double big_r = ix.big_r, margin = s.margin, best = s.best
    cdef double a = ix.radii[i], floor_, mu, t, g
    if (a + 2.0 * big_r) * s.grow < best:
        return False
    v.i = i
    v.dx = ix.x[i] / a
    v.dy = ix.y[i] / a
    v.dz = ix.z[i] / a
    v.row = _row_at(ix, i)
    floor_ = best / s.grow
    mu = sqrt(_max(0.0, big_r * big_r - floor_ * floor_ / 9.0)) + margin * big_r
    if v.row > _row_of(-mu / ix.small_r - margin, ix.nrows):
        return False
    v.low_z = -3.0 * mu - ix.z[i] - margin * big_r
    v.q_first = v.row
    v.q_last = ix.nrows - 1
    v.c_lo = -ALL_COS
    v.c_hi = ALL_COS
    t = best / s.grow - big_r
    if t > 0.0 and a < t:
        g = (t * t - a * a - big_r * big_r) / (2.0 * a * big_r)
        if g > 1.0 + margin:
            return False
        if g > -1.0:
            _angle_band(ix, margin, acos(_min(g, 1.0)), v)
    v.inv_rho = _inv_rho(v.dz)
    v.zs_lo = _z_stationary(v.dz, v.c_lo)
    v.zs_hi = _z_stationary(v.dz, v.c_hi)
    v.phi = atan2(ix.y[i], ix.x[i])
    return True


cdef void _cap_run(const Index* ix, Search* s, Py_ssize_t i, Py_ssize_t j, Py_ssize_t k0,
                   Py_ssize_t k1, double cx, double cy, double cz, double need) noexcept nogil:
    """Score the k in k0:k1 with 2 s2 u*.w_k + r_k^2 >= need (c = 2 s2 u*): one cap run."""
    cdef const double* x = ix.x
    cdef const double* y = ix.y
    cdef const double* z = ix.z
    cdef const double* r = ix.radii
    cdef Py_ssize_t k
    cdef double best = s.best
    if k1 <= k0:
        return
    s.work += k1 - k0
    for k in range(k0, k1):
        if cx * x[k] + cy * y[k] + cz * z[k] + r[k] * r[k] < need:
            continue
        if s.score:
            best = score(x, y, z, i, j, k, best, s.best_t)
    s.best = best


cdef void _third_in_cap(const Index* ix, Search* s, Py_ssize_t i, Py_ssize_t j,
                        const PairTerms* pt, double need, Py_ssize_t* runs3) noexcept nogil:
    """
    Search the third vertices k >= j of the pair (i, j) in the cap about its u*.

    2 s2 u*.w_k + r_k^2 >= need (the pruned enumeration's sharper test) implies
    cos(w_k, u*) >= (need - r_k^2) / (2 s2 r_k) >= g3 (decreasing in r_k): a cap of
    directions, a few runs in each row it reaches.
    """
    cdef double big_r = ix.big_r, margin = s.margin
    cdef double g3 = (need - big_r * big_r) / (2.0 * pt.s2 * big_r) - margin
    cdef double un, uzn, th, psi, inv_rho_u, zs3, phi_u, cc
    cdef Py_ssize_t rj, k_first, k_last, qq, lo3, hi3, first3, n3, e3
    if g3 > 1.0:
        return
    un = sqrt(pt.ux * pt.ux + pt.uy * pt.uy + pt.uz * pt.uz)
    uzn = _min(1.0, _max(-1.0, pt.uz / un))
    th = acos(uzn)
    psi = acos(_max(-1.0, g3)) + margin
    rj = _row_at(ix, j)
    k_first = max(rj, _row_of(cos(_max(0.0, th - psi)) + margin, ix.nrows))
    k_last = _row_of(cos(_min(M_PI, th + psi)) - margin, ix.nrows)
    inv_rho_u = _inv_rho(uzn)
    zs3 = _z_stationary(uzn, g3)
    phi_u = atan2(pt.uy, pt.ux)
    cc = 2.0 * pt.s2
    for qq in range(k_first, k_last + 1):
        lo3 = ix.start[qq]
        hi3 = ix.start[qq + 1]
        first3 = j if qq == rj else lo3
        if first3 >= hi3:
            continue
        s.work += WORK_ROW
        # No upper bound on the cosine: c_hi = ALL_COS, zs_hi = 1 (never inside a row).
        n3 = _band_runs(ix, qq, lo3, hi3, phi_u, uzn, inv_rho_u, g3, ALL_COS, zs3, 1.0,
                        margin, runs3)
        for e3 in range(n3):
            _cap_run(ix, s, i, j, max(first3, runs3[2 * e3]), runs3[2 * e3 + 1],
                     cc * pt.ux, cc * pt.uy, cc * pt.uz, need)


cdef void _third_in_all(const Index* ix, Search* s, Py_ssize_t i, Py_ssize_t j,
                        double p2) noexcept nogil:
    """Search the third vertices k >= j of the pair (i, j) by P2 + r_k alone (no cap)."""
    cdef const double* r = ix.radii
    cdef Py_ssize_t k, n = 0
    cdef double grow = s.grow, best = s.best
    for k in range(j, ix.h):
        if (p2 + r[k]) * grow < best:
            continue
        n += 1
        if s.score:
            best = score(ix.x, ix.y, ix.z, i, j, k, best, s.best_t)
    s.work += n
    s.best = best


cdef void _pair(const Index* ix, Search* s, Py_ssize_t i, Py_ssize_t j,
                Py_ssize_t* runs3) noexcept nogil:
    """
    Search the multisets (i, j, k >= j) of a pair of vertex i's band.

    The pair passes when P2 + R can reach the best; then its third vertices are looked for
    in the cap about its u* when the sharper test applies (s2 not tiny, so that u* is to be
    trusted), else among all k >= j.
    """
    cdef PairTerms pt = pair_terms(ix.x[i], ix.y[i], ix.z[i], ix.x[j], ix.y[j], ix.z[j])
    cdef double tau, need
    if (pt.p2 + ix.big_r) * s.grow < s.best:
        return
    s.work += WORK_PAIR
    tau = s.best / s.loose - pt.p2 + pt.s2
    need = tau * tau - pt.s2 * pt.s2
    if pt.s2 > s.rel_s2_min * pt.p2 and tau > 0.0 and need > 0.0:
        _third_in_cap(ix, s, i, j, &pt, need, runs3)
    else:
        _third_in_all(ix, s, i, j, pt.p2)


cdef void _rows_of_j(const Index* ix, Search* s, const Vertex* v, Py_ssize_t* runs,
                     Py_ssize_t* runs3) noexcept nogil:
    """Search the pairs (i, j >= i) of v's band, row by row, and their third vertices."""
    cdef const double* x = ix.x
    cdef const double* y = ix.y
    cdef const double* z = ix.z
    cdef const double* r = ix.radii
    cdef Py_ssize_t n = ix.nrows, i = v.i
    cdef Py_ssize_t q, lo, hi, first, n_runs, e, j_lo, j_hi, j
    cdef double top, cj
    for q in range(v.q_first, v.q_last + 1):
        lo = ix.start[q]
        hi = ix.start[q + 1]
        first = i if q == v.row else lo
        if first >= hi:
            continue
        top = ix.zlim[n + q]
        if 2.0 * (ix.big_r * top if top >= 0.0 else ix.small_r * top) < v.low_z:
            break
        s.work += WORK_ROW
        if v.c_lo < -1.0:
            n_runs = 1
            runs[0] = lo
            runs[1] = hi
        else:
            n_runs = _band_runs(ix, q, lo, hi, v.phi, v.dz, v.inv_rho, v.c_lo, v.c_hi,
                                v.zs_lo, v.zs_hi, s.margin, runs)
        for e in range(n_runs):
            j_lo = max(first, runs[2 * e])
            j_hi = runs[2 * e + 1]
            if j_lo >= j_hi:
                continue
            s.work += j_hi - j_lo
            # Most runs hold no pair of the band: count first, vectorised, then visit.
            if j_lo != i and _band_count(ix, j_lo, j_hi, v.dx, v.dy, v.dz, v.c_lo,
                                         v.c_hi) == 0.0:
                continue
            for j in range(j_lo, j_hi):
                # The cosine of the pair's angle, times r_j, against the band.
                cj = v.dx * x[j] + v.dy * y[j] + v.dz * z[j]
                if j != i and (cj < v.c_lo * r[j] or cj > v.c_hi * r[j]):
                    continue
                _pair(ix, s, i, j, runs3)


cdef void _band_vertex(const Index* ix, Search* s, Py_ssize_t i) noexcept nogil:
    """
    Search the multisets i <= j <= k from vertex i: raise s.best, add to s.work.

    Work units (about 10 ns): WORK_ROW per row whose runs are found, one per vertex tested
    in them, WORK_PAIR per pair kept.  With s.score False only count the work (the best is
    not raised; the count is then the same as when scoring does not raise it).
    """
    cdef Vertex v
    cdef Py_ssize_t runs[8]
    cdef Py_ssize_t runs3[8]
    if _vertex_band(ix, s, i, &v):
        _rows_of_j(ix, s, &v, runs, runs3)


# --- Entry points -----------------------------------------------------------------------------


cdef void _radius_range(const double* r, Py_ssize_t h, double* big,
                        double* small) noexcept nogil:
    """Write the largest and least of r[0:h] (h >= 1), four lanes at a time."""
    cdef double b[4]
    cdef double s[4]
    cdef Py_ssize_t k, e
    for e in range(4):
        b[e] = r[0]
        s[e] = r[0]
    for k in range(0, h - 3, 4):
        for e in range(4):
            b[e] = _max(b[e], r[k + e])
            s[e] = _min(s[e], r[k + e])
    for k in range(h - h % 4, h):
        b[0] = _max(b[0], r[k])
        s[0] = _min(s[0], r[k])
    big[0] = _max(_max(b[0], b[1]), _max(b[2], b[3]))
    small[0] = _min(_min(s[0], s[1]), _min(s[2], s[3]))


cdef void _index_of(const double[:, ::1] cols, const double[::1] radii, const int[::1] rows,
                    const long long[::1] start, const double[:, ::1] zlim,
                    const int[:, ::1] bins, Index* ix) except *:
    """Fill ix from the index arrays, checking their shapes (ValueError if they do not fit)."""
    cdef Py_ssize_t h = cols.shape[1], n = start.shape[0] - 1, q
    if cols.shape[0] != 3 or h < 1 or radii.shape[0] != h or rows.shape[0] != h:
        raise ValueError('cols (3, h) with h >= 1, radii (h,) and rows (h,) expected')
    if n < 1 or zlim.shape[0] != 4 or zlim.shape[1] != n or bins.shape[0] != n:
        raise ValueError('start (nrows + 1,), zlim (4, nrows), bins (nrows, nb + 1) expected')
    if bins.shape[1] < 1:
        raise ValueError('bins (nrows, nb + 1) with nb >= 0 expected')
    if start[0] < 0 or start[n] > h:
        raise ValueError('start must partition 0..h')
    for q in range(n):
        if start[q + 1] < start[q]:
            raise ValueError('start must be non-decreasing')
    ix.x = &cols[0, 0]
    ix.y = &cols[1, 0]
    ix.z = &cols[2, 0]
    ix.radii = &radii[0]
    ix.rows = &rows[0]
    ix.start = &start[0]
    ix.zlim = &zlim[0, 0]
    ix.bins = &bins[0, 0]
    ix.h = h
    ix.nrows = n
    ix.nb = bins.shape[1] - 1
    with nogil:
        _radius_range(&radii[0], h, &ix.big_r, &ix.small_r)


cdef void _search_of(double best, long long[::1] best_t, double slack, double margin,
                     double loose_factor, double rel_s2_min, Search* s) except *:
    """Fill s with a search's parameters, from the lower bound ``best`` (attained)."""
    if best_t.shape[0] < 3:
        raise ValueError('best_t (3,) int64 expected')
    s.grow = 1.0 + slack
    s.loose = 1.0 + loose_factor * slack
    s.margin = margin
    s.rel_s2_min = rel_s2_min
    s.score = True
    s.best_t = &best_t[0]
    s.best = best
    s.work = 0.0


def band_runs(const int[:, ::1] bins, const double[:, ::1] zlim, Py_ssize_t q, Py_ssize_t lo,
              Py_ssize_t hi, const double[::1] u, double c_lo, double c_hi, double margin,
              long long[:, ::1] out):
    """
    Return how many index runs of row q may hold directions d with c_lo <= u.d <= c_hi.

    The runs [out[e, 0], out[e, 1]) (``out`` (4, 2) int64) lie in lo:hi (the row's
    start[q]:start[q + 1]); ``u`` (3,) float64 is a unit direction, ``bins`` and ``zlim``
    those of the index (module docstring), ``margin`` the widening of the direction tests
    (cosines and radians).  For tests: the searches call the same code.
    """
    cdef Index ix
    cdef Py_ssize_t runs[8]
    cdef Py_ssize_t n = zlim.shape[1], m, e
    if zlim.shape[0] != 4 or bins.shape[0] != n or bins.shape[1] < 1 or not 0 <= q < n:
        raise ValueError('zlim (4, nrows), bins (nrows, nb + 1) and 0 <= q < nrows expected')
    if u.shape[0] != 3 or out.shape[0] < 4 or out.shape[1] != 2:
        raise ValueError('u (3,) and out (4, 2) expected')
    ix.zlim = &zlim[0, 0]
    ix.bins = &bins[0, 0]
    ix.nrows = n
    ix.nb = bins.shape[1] - 1
    with nogil:
        m = _band_runs(&ix, q, lo, hi, atan2(u[1], u[0]), u[2], _inv_rho(u[2]), c_lo, c_hi,
                       _z_stationary(u[2], c_lo), _z_stationary(u[2], c_hi), margin, runs)
    for e in range(m):
        out[e, 0] = runs[2 * e]
        out[e, 1] = runs[2 * e + 1]
    return m


def band_search(const double[:, ::1] cols, const double[::1] radii, const int[::1] rows,
                const long long[::1] start, const double[:, ::1] zlim, const int[:, ::1] bins,
                double best, long long[::1] best_t, double slack, double margin, double budget,
                Py_ssize_t first, Py_ssize_t step, double loose_factor, double rel_s2_min):
    """
    Return (max(best, max P over the multisets i <= j <= k), stop, work) by the band search.

    The index: ``cols`` (3, h) float64 C-contiguous, the vertices minus the origin (unit-radius
    coordinates), ``radii`` (h,) float64 their norms, ``rows`` (h,) int32 their rows;
    vertices sorted by row, then longitude; row q holds start[q]:start[q + 1] (``start``
    (nrows + 1,) int64), its directions' z in [zlim[0, q], zlim[1, q]] and
    zlim[2:, q] = 1 / sqrt(1 - z^2) there (``zlim`` (4, nrows) float64, inf at a pole);
    ``bins`` (nrows, nb + 1) int32: bins[q, b] the first index of row q with longitude
    >= -pi + 2 pi b / nb (the row's end for b = nb).  ``best`` is a lower bound (attained,
    same units); ``best_t`` (3,) int64 receives the triple (index columns) when the search
    raises it.
    Only the vertices i = first, first + step, ... start multisets (threads share them
    out).  ``stop`` is -1 when the search is complete, else the first vertex i not searched
    because ``work`` (units of about 10 ns: WORK_ROW per row whose runs are found, one per
    vertex tested in them, WORK_PAIR per pair kept) passed ``budget``.  Pruning is strict
    with the relative ``slack`` (the cap test with ``loose_factor`` times more, and only
    when s2 > ``rel_s2_min`` P2, as u* then carries rounding); every direction test is
    widened by ``margin`` (cosines and radians).
    """
    cdef Index ix
    cdef Search s
    cdef Py_ssize_t i = first
    if step < 1 or first < 0:
        raise ValueError('first >= 0 and step >= 1 expected')
    _index_of(cols, radii, rows, start, zlim, bins, &ix)
    _search_of(best, best_t, slack, margin, loose_factor, rel_s2_min, &s)
    with nogil:
        while i < ix.h:
            if s.work > budget:
                break
            _band_vertex(&ix, &s, i)
            i += step
    return s.best, (i if i < ix.h else -1), s.work


def band_work(const double[:, ::1] cols, const double[::1] radii, const int[::1] rows,
              const long long[::1] start, const double[:, ::1] zlim, const int[:, ::1] bins,
              double best, long long[::1] best_t, double slack, double margin,
              Py_ssize_t samples, double limit, double loose_factor, double rel_s2_min):
    """
    Return (predicted work of :func:`band_search`, raised lower bound).

    ``samples`` vertices evenly spread over the index are searched twice: first scoring,
    which raises ``best`` (``best_t`` (3,) int64 receives the triple when it does), then
    from that bound without scoring, whose mean work times h is the prediction (the
    search's own best only grows, so it does about this much or less).  The first pass
    stops once its work passes four times ``limit``'s share; the second with a prediction
    above ``limit`` as soon as the sampled work alone implies one.  The other arguments are
    :func:`band_search`'s.
    """
    cdef Index ix
    cdef Search s
    cdef Py_ssize_t h, count, k, i, done = 1
    cdef double acc = 0.0
    cdef int scoring
    _index_of(cols, radii, rows, start, zlim, bins, &ix)
    _search_of(best, best_t, slack, margin, loose_factor, rel_s2_min, &s)
    h = ix.h
    count = min(samples, h)
    with nogil:
        for scoring in range(1, -1, -1):
            s.score = scoring
            acc = 0.0
            for k in range(count):
                i = min(<Py_ssize_t>((k + 0.5) * h / count), h - 1)
                s.work = 0.0
                _band_vertex(&ix, &s, i)
                acc += s.work
                done = k + 1
                if acc * h > (4.0 if scoring else 1.0) * limit * count:
                    break
    return acc * h / done, s.best
