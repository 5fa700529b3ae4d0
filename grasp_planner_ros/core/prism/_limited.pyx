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

# cython: boundscheck=False, wraparound=False, cdivision=True, initializedcheck=False

"""
Per-face candidate lists and certified bounds of the hand-limited prism search's boxes.

See :mod:`.limited_bounds` for the geometry: the cap test that keeps a vertex when its cap
maximum reaches the largest cap minimum, and the exact maximum of (v - t).u over the part of
the cap where v beats every other candidate (the critical points of a linear function on a
spherical polygon cut by a cap).
"""

from libc.math cimport acos, cos, fmax, fmin, INFINITY, M_PI, sin, sqrt

import numpy as np

from ._closed_forms cimport aa_frame, face_normals, GP_SQRT3, meeting_point, procrustes_sq

DEF MAXC = 16


cdef inline double _dot(const double* a, const double* b) noexcept nogil:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


cdef inline void _cross(const double* a, const double* b, double* out) noexcept nogil:
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]


cdef inline bint _normalise(double* x) noexcept nogil:
    cdef double n = sqrt(_dot(x, x))
    if not n > 1e-300:
        return False
    x[0] /= n
    x[1] /= n
    x[2] /= n
    return True


cdef inline double _score(const double* u, const double* q, const double* c, double cd,
                          const double* nrm, const double* nlen, int m,
                          double tol) noexcept nogil:
    """Return q.u when u is in the cap and on the allowed side of every normal, else -inf."""
    cdef int j
    if _dot(u, c) < cd - tol:
        return -INFINITY
    for j in range(m):
        if _dot(&nrm[3 * j], u) < -tol * nlen[j]:
            return -INFINITY
    return _dot(q, u)


cdef double _cone_max(const double* q, const double* c, double d, const double* nrm,
                      int m, double tol) noexcept nogil:
    """Max of q.u over the cap (c, d) cut by the half-spaces nrm[j].u >= 0 (-inf: empty)."""
    cdef double cd = cos(d), sd = sin(d), best = -INFINITY, a, b, along, cpn
    cdef double u[3]
    cdef double p[3]
    cdef double nh[3]
    cdef double cp[3]
    cdef double side[3]
    cdef double nlen[MAXC]
    cdef int j, l, i
    for j in range(m):
        nlen[j] = sqrt(_dot(&nrm[3 * j], &nrm[3 * j]))
    best = fmax(best, _score(c, q, c, cd, nrm, nlen, m, tol))
    for i in range(3):
        u[i] = q[i]
    if _normalise(u):
        along = _dot(u, c)
        if along < cd:
            for i in range(3):
                p[i] = u[i] - along * c[i]
            if not _normalise(p):
                p[0], p[1], p[2] = -c[1], c[0], 0.0
                if not _normalise(p):
                    p[0], p[1], p[2] = 0.0, -c[2], c[1]
                    _normalise(p)
            for i in range(3):
                u[i] = cd * c[i] + sd * p[i]
        best = fmax(best, _score(u, q, c, cd, nrm, nlen, m, tol))
    for j in range(m):
        for i in range(3):
            nh[i] = nrm[3 * j + i]
        if not _normalise(nh):
            continue
        a = _dot(q, nh)
        for i in range(3):
            u[i] = q[i] - a * nh[i]
        if _normalise(u):
            best = fmax(best, _score(u, q, c, cd, nrm, nlen, m, tol))
        a = _dot(c, nh)
        for i in range(3):
            cp[i] = c[i] - a * nh[i]
        cpn = sqrt(_dot(cp, cp))
        if not cpn > 1e-300:
            continue
        for i in range(3):
            cp[i] /= cpn
        a = cd / cpn
        if a > 1.0:
            continue
        b = sqrt(fmax(0.0, 1.0 - a * a))
        _cross(nh, cp, side)
        for i in range(3):
            u[i] = a * cp[i] + b * side[i]
        best = fmax(best, _score(u, q, c, cd, nrm, nlen, m, tol))
        for i in range(3):
            u[i] = a * cp[i] - b * side[i]
        best = fmax(best, _score(u, q, c, cd, nrm, nlen, m, tol))
    for j in range(m):
        for l in range(j + 1, m):
            _cross(&nrm[3 * j], &nrm[3 * l], u)
            if _normalise(u):
                best = fmax(best, _score(u, q, c, cd, nrm, nlen, m, tol))
                for i in range(3):
                    u[i] = -u[i]
                best = fmax(best, _score(u, q, c, cd, nrm, nlen, m, tol))
    return best


cdef inline double _cap_hi_lo(const double* pts, long long v, const double* t, const double* c,
                              double cd, double sd, double* lo) noexcept nogil:
    """
    Return the cap maximum of (v - t).u over the cap (c, d); write its minimum to lo.

    With a the angle of q = v - t from c: |q| cos(max(0, a - d)) and |q| cos(min(pi, a + d)),
    from cos a = q.c / |q| and sin a = |q x c| / |q| (accurate at small angles too).
    """
    cdef double qv[3]
    cdef double cx[3]
    cdef double along, across
    qv[0] = pts[3 * v] - t[0]
    qv[1] = pts[3 * v + 1] - t[1]
    qv[2] = pts[3 * v + 2] - t[2]
    _cross(qv, c, cx)
    along = _dot(qv, c)
    across = sqrt(_dot(cx, cx))
    if along <= -cd * sqrt(_dot(qv, qv)):
        lo[0] = -sqrt(_dot(qv, qv))
    else:
        lo[0] = along * cd - across * sd
    if along >= cd * sqrt(_dot(qv, qv)):
        return sqrt(_dot(qv, qv))
    return along * cd + across * sd


cdef Py_ssize_t _face_lists(const double* pts, const long long* lst, Py_ssize_t n,
                            const double* t, const double* c, double d, double abs_tol,
                            long long* out) noexcept nogil:
    cdef Py_ssize_t i, k = 0
    cdef double lo_max = -INFINITY, lo, hi, cd = cos(d), sd = sin(d)
    for i in range(n):
        _cap_hi_lo(pts, lst[i], t, c, cd, sd, &lo)
        lo_max = fmax(lo_max, lo)
    for i in range(n):
        hi = _cap_hi_lo(pts, lst[i], t, c, cd, sd, &lo)
        if hi >= lo_max - abs_tol:
            out[k] = lst[i]
            k += 1
    return k


cdef void _face_bounds(const double* pts, const long long* lst, Py_ssize_t n, const double* t,
                       const double* c, double d, bint cone, double tol,
                       double* out) noexcept nogil:
    cdef Py_ssize_t i, j, m
    cdef double qv[3]
    cdef double nrm[3 * MAXC]
    cdef double lo, cd = cos(d), sd = sin(d)
    for i in range(n):
        if not cone:
            out[i] = _cap_hi_lo(pts, lst[i], t, c, cd, sd, &lo)
            continue
        qv[0] = pts[3 * lst[i]] - t[0]
        qv[1] = pts[3 * lst[i] + 1] - t[1]
        qv[2] = pts[3 * lst[i] + 2] - t[2]
        m = 0
        for j in range(n):
            if j == i:
                continue
            nrm[3 * m] = pts[3 * lst[i]] - pts[3 * lst[j]]
            nrm[3 * m + 1] = pts[3 * lst[i] + 1] - pts[3 * lst[j] + 1]
            nrm[3 * m + 2] = pts[3 * lst[i] + 2] - pts[3 * lst[j] + 2]
            m += 1
        out[i] = _cone_max(qv, c, d, nrm, <int>m, tol)


def face_lists(const double[:, ::1] pts, const long long[::1] lst, const double[::1] t,
               const double[::1] c, double d, double abs_tol, long long[::1] out):
    """
    Write into ``out`` the vertices of ``lst`` that can support direction c's cap; count.

    A vertex is kept when the cap maximum of (v - t).u reaches the largest cap minimum
    (less ``abs_tol``).
    """
    cdef Py_ssize_t k
    with nogil:
        k = _face_lists(&pts[0, 0], &lst[0], lst.shape[0], &t[0], &c[0], d, abs_tol, &out[0])
    return k


def face_bounds(const double[:, ::1] pts, const long long[::1] lst, const double[::1] t,
                const double[::1] c, double d, bint cone, double tol, double[::1] out):
    """
    Write into ``out`` (n,) the bound of each vertex of ``lst`` over the cap of c, shift t.

    With ``cone`` the bound is the exact maximum over the part of the cap where the vertex
    beats every other one of ``lst`` (-inf where that part is empty; at most 16 vertices);
    else the cap maximum.
    """
    if cone and lst.shape[0] > MAXC:
        raise ValueError('face_bounds: at most 16 vertices with cone=True')
    if lst.shape[0] == 0:
        return 0
    with nogil:
        _face_bounds(&pts[0, 0], &lst[0], lst.shape[0], &t[0], &c[0], d, cone, tol, &out[0])
    return 0


cdef inline double _dist(const double* pts, const double* dist, Py_ssize_t h, long long a,
                         long long b) noexcept nogil:
    cdef double dx, dy, dz
    if dist != NULL:
        return dist[a * h + b]
    dx = pts[3 * a] - pts[3 * b]
    dy = pts[3 * a + 1] - pts[3 * b + 1]
    dz = pts[3 * a + 2] - pts[3 * b + 2]
    return sqrt(dx * dx + dy * dy + dz * dz)


cdef inline double _procrustes(const double* pts, long long a, long long b,
                               long long c) noexcept nogil:
    cdef double r = 0.5 * GP_SQRT3
    cdef const double* va = &pts[3 * a]
    cdef const double* vb = &pts[3 * b]
    cdef const double* vc = &pts[3 * c]
    return sqrt(procrustes_sq(va[0] - 0.5 * (vb[0] + vc[0]), va[1] - 0.5 * (vb[1] + vc[1]),
                              va[2] - 0.5 * (vb[2] + vc[2]), r * (vb[0] - vc[0]),
                              r * (vb[1] - vc[1]), r * (vb[2] - vc[2])))


cdef struct Best:
    double bound
    long long triple[3]
    bint has_triple
    double span_lo
    double height_hi


cdef Best _best_triple(const double* pts, const double* dist, Py_ssize_t h,
                       const unsigned char* allowed, const double* heights,
                       long long** lists, double** ubs, Py_ssize_t* lens, long long* work,
                       double* wub, bint span_active, double span_cap, long long triple_max,
                       long long procrustes_max, long long pair_max) noexcept nogil:
    """The best feasible candidate triple's bound (see limited_bounds' Python original)."""
    cdef Best out
    cdef Py_ssize_t k, i, j, l, a, b, q
    cdef Py_ssize_t m[3]
    cdef Py_ssize_t off[3]
    cdef double hmax, tot, sp, s01, s12, s02, best, pair, rest, dd, top2
    cdef long long* fl[3]
    cdef double* fu[3]
    cdef bint cap
    cdef int pi, pj
    out.bound = -INFINITY
    out.has_triple = False
    out.span_lo = INFINITY
    out.height_hi = -INFINITY
    for k in range(3):
        if lens[k] == 0:
            return out
    out.height_hi = INFINITY
    for k in range(3):
        hmax = -INFINITY
        for i in range(lens[k]):
            hmax = fmax(hmax, heights[lists[k][i]])
        out.height_hi = fmin(out.height_hi, hmax)
    off[0] = 0
    for k in range(3):
        fl[k] = &work[off[k]]
        fu[k] = &wub[off[k]]
        m[k] = 0
        for i in range(lens[k]):
            if allowed[lists[k][i]]:
                fl[k][m[k]] = lists[k][i]
                fu[k][m[k]] = ubs[k][i]
                m[k] += 1
        if m[k] == 0:
            return out
        if k < 2:
            off[k + 1] = off[k] + m[k]
    if <long long>m[0] * m[1] * m[2] > triple_max:
        best = 0.0
        for k in range(3):
            hmax = -INFINITY
            for i in range(m[k]):
                hmax = fmax(hmax, fu[k][i])
            best += hmax
        out.span_lo = 0.0
        if span_active:
            for q in range(3):
                pi = 0 if q == 0 else (1 if q == 1 else 0)
                pj = 1 if q == 0 else 2
                if <long long>m[pi] * m[pj] > pair_max:
                    continue
                sp = INFINITY
                pair = -INFINITY
                for a in range(m[pi]):
                    for b in range(m[pj]):
                        dd = _dist(pts, dist, h, fl[pi][a], fl[pj][b])
                        sp = fmin(sp, dd)
                        if dd <= span_cap:
                            pair = fmax(pair, fu[pi][a] + fu[pj][b])
                out.span_lo = fmax(out.span_lo, sp)
                rest = -INFINITY
                l = 3 - pi - pj
                for a in range(m[l]):
                    rest = fmax(rest, fu[l][a])
                best = fmin(best, pair + rest)
        out.bound = best
        return out
    cap = <long long>m[0] * m[1] * m[2] <= procrustes_max
    top2 = -INFINITY
    for l in range(m[2]):
        top2 = fmax(top2, fu[2][l])
    best = -INFINITY
    # Triples that cannot beat ``best`` are skipped (the first maximiser in C order is
    # kept); the least span is needed only when no triple is feasible (below).
    for i in range(m[0]):
        for j in range(m[1]):
            if not fu[0][i] + fu[1][j] + top2 > best:
                continue
            if span_active:
                s01 = _dist(pts, dist, h, fl[0][i], fl[1][j])
                if not s01 <= span_cap:
                    continue
            for l in range(m[2]):
                tot = fu[0][i] + fu[1][j] + fu[2][l]
                if not tot > best:
                    continue
                if span_active:
                    if not (_dist(pts, dist, h, fl[1][j], fl[2][l]) <= span_cap
                            and _dist(pts, dist, h, fl[0][i], fl[2][l]) <= span_cap):
                        continue
                if cap:
                    tot = fmin(tot, _procrustes(pts, fl[0][i], fl[1][j], fl[2][l]))
                if tot > best:
                    best = tot
                    out.triple[0] = fl[0][i]
                    out.triple[1] = fl[1][j]
                    out.triple[2] = fl[2][l]
    out.span_lo = 0.0
    if span_active and best == -INFINITY:
        out.span_lo = INFINITY
        for i in range(m[0]):
            for j in range(m[1]):
                s01 = _dist(pts, dist, h, fl[0][i], fl[1][j])
                if s01 >= out.span_lo:
                    continue
                for l in range(m[2]):
                    s12 = _dist(pts, dist, h, fl[1][j], fl[2][l])
                    s02 = _dist(pts, dist, h, fl[0][i], fl[2][l])
                    out.span_lo = fmin(out.span_lo, fmax(fmax(s01, s12), s02))
    out.bound = best
    out.has_triple = best > -INFINITY
    return out


cdef tuple _box_core(const double[:, ::1] pts, const double[:, ::1] dist,
                     const unsigned char[::1] allowed, const double[::1] heights, parents,
                     const double[:, ::1] shifts, const double[:, ::1] dirs, double d,
                     double abs_tol, Py_ssize_t small_max, double cone_tol, bint has_floor,
                     double floor, bint span_active, double span_cap, long long triple_max,
                     long long procrustes_max, long long pair_max, buf, ubuf, work, wub):
    """
    Return (bound, lists, triple, small, span_lo, height_hi) of a box (one call per box).

    The compiled body of :func:`.limited_bounds.evaluate` after the frame and the shifts:
    the candidate lists from the parents' (shift 0), the per-vertex bounds for each shift,
    the drop below the floor (``has_floor``), and the best feasible candidate triple.
    ``bound`` is before the rounding margin; -inf when no feasible candidate triple is left
    (``lists``/``triple`` then None).  ``dist`` is the (h, h) distance table or (0, 0);
    ``buf``, ``ubuf``, ``work``, ``wub`` are scratch arrays (3 h,) int64 / float64.
    """
    cdef Py_ssize_t h = pts.shape[0], k, i, s, total = 0, nmax = 0
    cdef const long long[::1] par
    cdef long long* lp[3]
    cdef double* up[3]
    cdef Py_ssize_t lens[3]
    cdef double tops[3]
    cdef double rest, bound = INFINITY
    cdef bint small, drop_all
    cdef Best res
    cdef Best first
    cdef const double* dptr = &dist[0, 0] if dist.shape[0] > 0 else NULL
    first.bound = -INFINITY
    first.has_triple = False
    first.span_lo = INFINITY
    first.height_hi = -INFINITY
    res = first
    cdef long long[::1] bv = buf
    cdef double[::1] uv = ubuf
    cdef long long[::1] wv = work
    cdef double[::1] wuv = wub
    total = 0
    for k in range(3):
        par = parents[k]
        lp[k] = &bv[total]
        up[k] = &uv[total]
        if par.shape[0]:
            lens[k] = _face_lists(&pts[0, 0], &par[0], par.shape[0], &shifts[0, 0],
                                  &dirs[k, 0], d, abs_tol, lp[k])
        else:
            lens[k] = 0
        total += par.shape[0]
        nmax = max(nmax, lens[k])
    small = nmax <= small_max
    with nogil:
        for s in range(shifts.shape[0]):
            for k in range(3):
                _face_bounds(&pts[0, 0], lp[k], lens[k], &shifts[s, 0], &dirs[k, 0], d,
                             small, cone_tol, up[k])
            if s == 0:
                for k in range(3):
                    tops[k] = -INFINITY
                    for i in range(lens[k]):
                        if allowed[lp[k][i]]:
                            tops[k] = fmax(tops[k], up[k][i])
                drop_all = False
                if has_floor:
                    for k in range(3):
                        if tops[k] == -INFINITY:
                            drop_all = True
                for k in range(3):
                    total = 0
                    rest = tops[0] + tops[1] + tops[2] - tops[k]
                    for i in range(lens[k]):
                        if small and not (up[k][i] > -INFINITY and up[k][i] < INFINITY):
                            continue
                        if has_floor and (drop_all or
                                          not up[k][i] + rest >= floor - 3.0 * abs_tol):
                            continue
                        lp[k][total] = lp[k][i]
                        up[k][total] = up[k][i]
                        total += 1
                    lens[k] = total
            res = _best_triple(&pts[0, 0], dptr, h, &allowed[0], &heights[0], lp, up, lens,
                               &wv[0], &wuv[0], span_active, span_cap, triple_max,
                               procrustes_max, pair_max)
            if s == 0:
                first = res
            bound = fmin(bound, res.bound)
            if bound == -INFINITY:
                break
    if bound == -INFINITY:
        return bound, None, None, small, res.span_lo, res.height_hi
    lists = [buf[lp[k] - &bv[0]:lp[k] - &bv[0] + lens[k]].copy() for k in range(3)]
    triple = None
    if first.has_triple:
        triple = np.array([first.triple[0], first.triple[1], first.triple[2]], dtype=np.int64)
    return bound, lists, triple, small, first.span_lo, first.height_hi


cdef class Kernel:
    """
    The compiled box evaluation of one hand-limited search (its hull and limits, fixed).

    ``pts`` (h, 3) the centred hull, ``cols`` its (3, h) transpose, ``dist`` the (h, h)
    distance table or (0, 0), ``allowed`` (h,) uint8 the plane mask, ``heights`` (h,) the
    heights above the plane, ``d3`` (5, 3, 3) the symmetries, ``in_domain`` the domain test
    of :mod:`._boxes`; the other arguments are the constants of :mod:`.limited_bounds`.
    """

    cdef const double[:, ::1] pts
    cdef const double[:, ::1] cols
    cdef const double[:, ::1] dist
    cdef const unsigned char[::1] allowed
    cdef const double[::1] heights
    cdef object d3, in_domain, buf, ubuf, work, wub
    cdef double abs_tol, cone_tol, span_cap
    cdef Py_ssize_t small_max
    cdef bint span_active
    cdef long long triple_max, procrustes_max, pair_max

    def __init__(self, pts, cols, dist, allowed, heights, d3, in_domain, double abs_tol,
                 Py_ssize_t small_max, double cone_tol, bint span_active, double span_cap,
                 long long triple_max, long long procrustes_max, long long pair_max):
        self.pts = pts
        self.cols = cols
        self.dist = dist
        self.allowed = allowed
        self.heights = heights
        self.d3 = d3
        self.in_domain = in_domain
        self.abs_tol = abs_tol
        self.small_max = small_max
        self.cone_tol = cone_tol
        self.span_active = span_active
        self.span_cap = span_cap
        self.triple_max = triple_max
        self.procrustes_max = procrustes_max
        self.pair_max = pair_max
        n = 3 * pts.shape[0] + 1
        self.buf = np.empty(n, dtype=np.int64)
        self.ubuf = np.empty(n, dtype=np.float64)
        self.work = np.empty(n, dtype=np.int64)
        self.wub = np.empty(n, dtype=np.float64)

    def evaluate(self, centre, double half, parents, t_star, bint has_floor, double floor):
        """
        Return the box dict of :func:`.limited_bounds.evaluate` (bound before rounding).

        None when the box misses the fundamental domain; ``sup_span`` is the span of the
        centre's support triple.
        """
        cdef double cx = centre[0], cy = centre[1], cz = centre[2]
        cdef double d = fmin(M_PI, GP_SQRT3 * half), best, p, value = 0.0
        cdef double u[9]
        cdef double axis[3]
        cdef double t[4]
        cdef long long sup[3]
        cdef Py_ssize_t h = self.pts.shape[0], i, k
        frame = np.empty((3, 3))
        cdef double[:, ::1] fv = frame
        aa_frame(cx, cy, cz, &fv[0, 0])
        if not self.in_domain(cx, cy, cz, frame, d, self.d3):
            return None
        face_normals(&fv[0, 0], u)
        for k in range(3):
            best = -INFINITY
            sup[k] = 0
            for i in range(h):
                p = _dot(&self.pts[i, 0], &u[3 * k])
                if p > best:
                    best = p
                    sup[k] = i
            value += best
        axis[0] = fv[0, 2]
        axis[1] = fv[1, 2]
        axis[2] = fv[2, 2]
        meeting_point(&self.cols[0, 0], &self.cols[1, 0], &self.cols[2, 0], sup, u, axis, t)
        shifts = np.empty((1 if t_star is None else 2, 3))
        cdef double[:, ::1] sv = shifts
        sv[0, 0] = t[0]
        sv[0, 1] = t[1]
        sv[0, 2] = t[2]
        if t_star is not None:
            sv[1, 0] = t_star[0]
            sv[1, 1] = t_star[1]
            sv[1, 2] = t_star[2]
        dirs = np.empty((3, 3))
        cdef double[:, ::1] dv = dirs
        for k in range(9):
            dv[k // 3, k % 3] = u[k]
        support = np.array([sup[0], sup[1], sup[2]], dtype=np.int64)
        cdef const double* dptr = &self.dist[0, 0] if self.dist.shape[0] > 0 else NULL
        cdef double sup_span = fmax(fmax(_dist(&self.pts[0, 0], dptr, h, sup[0], sup[1]),
                                         _dist(&self.pts[0, 0], dptr, h, sup[1], sup[2])),
                                    _dist(&self.pts[0, 0], dptr, h, sup[0], sup[2]))
        bound, lists, triple, small, span_lo, height_hi = _box_core(
            self.pts, self.dist, self.allowed, self.heights, parents, shifts, dirs, d,
            self.abs_tol, self.small_max, self.cone_tol, has_floor, floor, self.span_active,
            self.span_cap, self.triple_max, self.procrustes_max, self.pair_max, self.buf,
            self.ubuf, self.work, self.wub)
        if bound == -INFINITY:
            return {'bound': bound, 'span_lo': span_lo, 'height_hi': height_hi,
                    'support': support, 'sup_span': sup_span}
        return {'bound': bound, 'lists': lists, 'triple': triple, 'frame': frame,
                'small': small, 'support': support, 'value': value, 'centre': centre,
                'half': half, 'sup_span': sup_span}
