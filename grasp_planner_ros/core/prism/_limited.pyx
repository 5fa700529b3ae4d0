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


def face_lists(const double[:, ::1] pts, const long long[::1] lst, const double[::1] t,
               const double[::1] c, double d, double abs_tol, long long[::1] out):
    """
    Write into ``out`` the vertices of ``lst`` that can support direction c's cap; count.

    A vertex is kept when the cap maximum of (v - t).u reaches the largest cap minimum
    (less ``abs_tol``).
    """
    cdef Py_ssize_t n = lst.shape[0], i, k = 0
    cdef double lo_max = -INFINITY, qn, ang, hi
    cdef double qv[3]
    with nogil:
        for i in range(n):
            qv[0] = pts[lst[i], 0] - t[0]
            qv[1] = pts[lst[i], 1] - t[1]
            qv[2] = pts[lst[i], 2] - t[2]
            qn = sqrt(_dot(qv, qv))
            ang = acos(fmax(-1.0, fmin(1.0, _dot(qv, &c[0]) / qn))) if qn > 0.0 else 0.0
            lo_max = fmax(lo_max, qn * cos(fmin(M_PI, ang + d)))
        for i in range(n):
            qv[0] = pts[lst[i], 0] - t[0]
            qv[1] = pts[lst[i], 1] - t[1]
            qv[2] = pts[lst[i], 2] - t[2]
            qn = sqrt(_dot(qv, qv))
            ang = acos(fmax(-1.0, fmin(1.0, _dot(qv, &c[0]) / qn))) if qn > 0.0 else 0.0
            hi = qn * cos(fmax(0.0, ang - d))
            if hi >= lo_max - abs_tol:
                out[k] = lst[i]
                k += 1
    return k


def face_bounds(const double[:, ::1] pts, const long long[::1] lst, const double[::1] t,
                const double[::1] c, double d, bint cone, double tol, double[::1] out):
    """
    Write into ``out`` (n,) the bound of each vertex of ``lst`` over the cap of c, shift t.

    With ``cone`` the bound is the exact maximum over the part of the cap where the vertex
    beats every other one of ``lst`` (-inf where that part is empty; at most 16 vertices);
    else the cap maximum.
    """
    cdef Py_ssize_t n = lst.shape[0], i, j, m
    cdef double qv[3]
    cdef double nrm[3 * MAXC]
    cdef double qn, ang
    if cone and n > MAXC:
        raise ValueError('face_bounds: at most 16 vertices with cone=True')
    with nogil:
        for i in range(n):
            qv[0] = pts[lst[i], 0] - t[0]
            qv[1] = pts[lst[i], 1] - t[1]
            qv[2] = pts[lst[i], 2] - t[2]
            if not cone:
                qn = sqrt(_dot(qv, qv))
                ang = acos(fmax(-1.0, fmin(1.0, _dot(qv, &c[0]) / qn))) if qn > 0.0 else 0.0
                out[i] = qn * cos(fmax(0.0, ang - d))
                continue
            m = 0
            for j in range(n):
                if j == i:
                    continue
                nrm[3 * m] = pts[lst[i], 0] - pts[lst[j], 0]
                nrm[3 * m + 1] = pts[lst[i], 1] - pts[lst[j], 1]
                nrm[3 * m + 2] = pts[lst[i], 2] - pts[lst[j], 2]
                m += 1
            out[i] = _cone_max(qv, &c[0], d, nrm, <int>m, tol)
    return 0
