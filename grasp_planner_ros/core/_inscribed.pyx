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
# Indices are safe: every vertex index is reduced into 0..h-1 by _at (local offsets k are
# 0..h-1, so i + k < 2 h), the sweep's pointers m and q stay in 1..h-2 (the loop ends when
# q + 1 reaches h - 1, B-events only run while m + 1 <= h - 2), and the entry point checks
# every shape.  cdivision: every divisor is tested non-zero first.
"""
The maximum inscribed equilateral triangle of a convex polygon (compiled sweep).

For each polygon vertex v = A, every equilateral triangle (A, B, C) counter-clockwise with
B and C on the boundary has C = v + R60 (B - v).  Seen from v, with rho(theta) the distance
to the far boundary along direction theta, B far and C far means rho(theta) =
rho(theta + 60 deg) for theta in [theta_1, theta_0 - 60 deg] (theta_1 along the edge leaving
v, theta_0 along the edge entering it).  The breakpoints of rho(theta) (directions to the
vertices) and of rho(theta + 60 deg) (the same, turned by -60 deg) are merged by two
pointers; on every sub-interval B and C run on one fixed pair of edges (m, q) and

    f(theta) = rho(theta) - rho(theta + 60) has the sign of g . w(theta),
    g = h_m R(-60) n_q - h_q n_m,

(n the outward normals, h the distances of the edge lines from v), whose root w is normal to
g: closed form.  f is continuous, so its sign, evaluated once per breakpoint by an exact
predicate (which side of an edge line a rotated vertex lies), brackets every root; no angle
is ever computed.  B on the edge leaving v (C far) and C on the edge entering v (B far) are
the two ends of the sweep.  All of it is O(h) per vertex, O(h^2) in all.

Pruning, exact: distance from v is convex along an edge, so an edge whose two ends are both
nearer to v than the best side so far holds no B (or C) of a better triangle; the sweep
jumps over such runs.  On round shapes that leaves O(1) events per vertex and a cheap
distance scan (the first vertex swept is the one nearest the mean); on thin shapes it
prunes little.

Coordinates are centred on the vertex mean, then scaled by a power of two (exactly).
"""

from libc.float cimport DBL_MAX
from libc.math cimport fabs, frexp, ldexp, sqrt

#: cos and sin of 60 degrees.
cdef double _C = 0.5
cdef double _S = 0.8660254037844386

# Result codes of the entry point (the Python layer turns them into typed errors).
cdef enum:
    C_OK, C_NOT_CONVEX, C_REPEATED_VERTEX, C_ZERO_AREA, C_OVERFLOW

OK, NOT_CONVEX, REPEATED_VERTEX, ZERO_AREA, OVERFLOW = (
    C_OK, C_NOT_CONVEX, C_REPEATED_VERTEX, C_ZERO_AREA, C_OVERFLOW)


cdef struct Poly:
    double* x            # centred, scaled vertex coordinates
    double* y
    double* ex           # edge vectors: edge j runs from vertex j to vertex j + 1
    double* ey
    Py_ssize_t h


cdef struct Best:
    double side2         # squared side of the best triangle so far (-1: none)
    double px[3]         # its vertices A, B, C (counter-clockwise)
    double py[3]
    Py_ssize_t edge[3]   # edge holding each vertex (A's is the edge leaving it)


cdef inline double _cross(double ax, double ay, double bx, double by) noexcept nogil:
    return ax * by - ay * bx


cdef inline Py_ssize_t _at(Py_ssize_t i, Py_ssize_t k, Py_ssize_t h) noexcept nogil:
    """Global index of the vertex k steps after i (0 <= i, k < h)."""
    cdef Py_ssize_t j = i + k
    return j - h if j >= h else j


cdef inline double _side_of(const Poly* P, Py_ssize_t j, double x, double y) noexcept nogil:
    """Positive when (x, y) is right of (outside) the line of edge j, negative inside."""
    return _cross(x - P.x[j], y - P.y[j], P.ex[j], P.ey[j])


cdef inline double _ray_hit(const Poly* P, Py_ssize_t j, double vx, double vy, double wx,
                            double wy, double* bx, double* by) noexcept nogil:
    """Point of edge j (clamped to it) hit by the ray from v along w; return |B - v|^2."""
    cdef double den = _cross(P.ex[j], P.ey[j], wx, wy)
    cdef double t = 0.0
    cdef Py_ssize_t k = j + 1 if j + 1 < P.h else 0
    if den != 0.0:
        t = _cross(vx - P.x[j], vy - P.y[j], wx, wy) / den
        t = 0.0 if t < 0.0 else (1.0 if t > 1.0 else t)
    if t <= 0.5:                 # from the nearer end: B near a vertex keeps its digits
        bx[0] = P.x[j] + t * P.ex[j]
        by[0] = P.y[j] + t * P.ey[j]
    else:
        bx[0] = P.x[k] - (1.0 - t) * P.ex[j]
        by[0] = P.y[k] - (1.0 - t) * P.ey[j]
    return (bx[0] - vx) * (bx[0] - vx) + (by[0] - vy) * (by[0] - vy)


cdef inline void _offer(Best* best, double side2, double vx, double vy, double bx, double by,
                        double cx, double cy, Py_ssize_t ea, Py_ssize_t eb,
                        Py_ssize_t ec) noexcept nogil:
    """Keep triangle (v, B, C) if it is the largest so far."""
    if side2 <= best.side2:
        return
    best.side2 = side2
    best.px[0], best.py[0], best.px[1], best.py[1] = vx, vy, bx, by
    best.px[2], best.py[2] = cx, cy
    best.edge[0], best.edge[1], best.edge[2] = ea, eb, ec


cdef void _offer_b(const Poly* P, Best* best, Py_ssize_t i, Py_ssize_t m, Py_ssize_t q,
                   double wx, double wy) noexcept nogil:
    """Offer the triangle whose B is where the ray from vertex i along w meets edge m."""
    cdef double vx = P.x[i], vy = P.y[i], bx, by
    cdef double s2 = _ray_hit(P, m, vx, vy, wx, wy, &bx, &by)
    cdef double dx = bx - vx, dy = by - vy
    _offer(best, s2, vx, vy, bx, by, vx + _C * dx - _S * dy, vy + _S * dx + _C * dy,
           i, m, q)


cdef void _offer_c(const Poly* P, Best* best, Py_ssize_t i, Py_ssize_t m, Py_ssize_t q,
                   double wx, double wy) noexcept nogil:
    """Offer the triangle whose C is where the ray from vertex i along w meets edge q."""
    cdef double vx = P.x[i], vy = P.y[i], cx, cy
    cdef double s2 = _ray_hit(P, q, vx, vy, wx, wy, &cx, &cy)
    cdef double dx = cx - vx, dy = cy - vy
    _offer(best, s2, vx, vy, vx + _C * dx + _S * dy, vy - _S * dx + _C * dy, cx, cy,
           i, m, q)


cdef void _root(const Poly* P, Best* best, Py_ssize_t i, Py_ssize_t m, Py_ssize_t q,
                double ax, double ay, double bx, double by) noexcept nogil:
    """Offer the root of f between directions a and b, B on edge m and C on edge q."""
    cdef double vx = P.x[i], vy = P.y[i]
    cdef double hm = _cross(P.ex[m], P.ey[m], vx - P.x[m], vy - P.y[m])
    cdef double hq = _cross(P.ex[q], P.ey[q], vx - P.x[q], vy - P.y[q])
    # Outward normals n = (ey, -ex); n_q turned by -60 degrees.
    cdef double nqx = _C * P.ey[q] - _S * P.ex[q], nqy = -_S * P.ey[q] - _C * P.ex[q]
    cdef double gx = hm * nqx - hq * P.ey[m], gy = hm * nqy + hq * P.ex[m]
    cdef double wx = -gy, wy = gx, ca, cb
    if _cross(ax, ay, bx, by) <= 0.0 or (gx == 0.0 and gy == 0.0):
        wx, wy = bx, by          # empty arc, or f identically zero on it: an end will do
    else:
        ca, cb = _cross(ax, ay, wx, wy), _cross(wx, wy, bx, by)
        if ca <= 0.0 and cb <= 0.0:
            wx, wy, ca, cb = -wx, -wy, -ca, -cb
        if ca < 0.0 or cb < 0.0:
            # Outside the arc by rounding only (the signs bracket a root): nearer end.
            if ca * ca * (bx * bx + by * by) < cb * cb * (ax * ax + ay * ay):
                wx, wy = ax, ay
            else:
                wx, wy = bx, by
    _offer_b(P, best, i, m, q, wx, wy)


cdef inline bint _brackets(double fa, double fb) noexcept nogil:
    return (fa <= 0.0 and fb >= 0.0) or (fa >= 0.0 and fb <= 0.0)


cdef inline double _d2(const Poly* P, Py_ssize_t i, Py_ssize_t k) noexcept nogil:
    """Squared distance from vertex i to the vertex k steps after it."""
    cdef Py_ssize_t j = _at(i, k, P.h)
    cdef double dx = P.x[j] - P.x[i], dy = P.y[j] - P.y[i]
    return dx * dx + dy * dy


cdef Py_ssize_t _first_past(const Poly* P, Py_ssize_t i, Py_ssize_t lo, Py_ssize_t hi,
                            double rx, double ry) noexcept nogil:
    """
    Smallest k in lo..hi whose direction u_k from vertex i is strictly past r, else hi + 1.

    The u_k turn counter-clockwise with k (convexity) and r lies within half a turn of them,
    so the predicate is monotone in k: bisection.
    """
    cdef Py_ssize_t mid, j
    while lo <= hi:
        mid = (lo + hi) >> 1
        j = _at(i, mid, P.h)
        if _cross(rx, ry, P.x[j] - P.x[i], P.y[j] - P.y[i]) > 0.0:
            hi = mid - 1
        else:
            lo = mid + 1
    return lo


cdef void _ends(const Poly* P, Best* best, Py_ssize_t i, Py_ssize_t q) noexcept nogil:
    """Offer B on the edge leaving v (C far, on edge q), and C on the edge entering v."""
    cdef Py_ssize_t h = P.h, j = _at(i, 1, h), m
    cdef double vx = P.x[i], vy = P.y[i], ux = P.x[j] - vx, uy = P.y[j] - vy, bx, by
    cdef double rx = _C * ux - _S * uy, ry = _S * ux + _C * uy          # R60 u_1
    if _side_of(P, _at(i, q, h), vx + rx, vy + ry) >= 0.0:   # rho(theta_1 + 60) <= |u_1|
        _offer_c(P, best, i, i, _at(i, q, h), rx, ry)
    j = _at(i, h - 1, h)
    ux, uy = P.x[j] - vx, P.y[j] - vy
    bx, by = _C * ux + _S * uy, -_S * ux + _C * uy                     # R(-60) u_{h-1}
    m = _first_past(P, i, 2, h - 2, bx, by) - 1
    if _side_of(P, _at(i, m, h), vx + bx, vy + by) >= 0.0:   # rho(theta_0 - 60) <= |u_{h-1}|
        _offer_b(P, best, i, _at(i, m, h), j, bx, by)


cdef void _sweep(const Poly* P, Best* best, Py_ssize_t i) noexcept nogil:
    """
    Offer every equilateral triangle with its vertex A at polygon vertex i that can beat the
    best so far.

    Local index k names the vertex k steps after i, u_k its direction from v; B runs on edge
    m (u_m to u_{m+1}), C on edge q, 1 <= m, q <= h - 2.  Events are the B-breakpoints u_k
    and the C-breakpoints R(-60) u_k in angular order; fa is the sign of f at the last one.
    An edge whose two ends are nearer to v than the best side cannot hold B (or C) of a
    better triangle (distance from v is convex along an edge): the sweep jumps past such
    runs of edges, resynchronising the other pointer by bisection.
    """
    cdef Py_ssize_t h = P.h, m = 1, q, k, j
    cdef double vx = P.x[i], vy = P.y[i]
    cdef double ax, ay, bx, by, cx, cy, fa, fb, dm, dq
    j = _at(i, 1, h)
    ax, ay = P.x[j] - vx, P.y[j] - vy                                    # theta_1: u_1
    bx, by = _C * ax - _S * ay, _S * ax + _C * ay
    q = _first_past(P, i, 2, h - 2, bx, by) - 1
    _ends(P, best, i, q)
    fa = _side_of(P, _at(i, q, h), vx + bx, vy + by)
    dm = max(_d2(P, i, 1), _d2(P, i, 2))
    dq = max(_d2(P, i, q), _d2(P, i, q + 1))
    while True:
        if dm < best.side2:                       # jump B to the next far vertex's edge
            k = m + 2
            while k <= h - 1 and _d2(P, i, k) < best.side2:
                k += 1
            m = k - 1
            if m > h - 2:
                return
            j = _at(i, m, h)
            ax, ay = P.x[j] - vx, P.y[j] - vy
            bx, by = _C * ax - _S * ay, _S * ax + _C * ay
            j = _at(i, h - 1, h)
            if _cross(bx, by, P.x[j] - vx, P.y[j] - vy) < 0.0:     # past theta_0 - 60
                return
            q = _first_past(P, i, q + 1, h - 2, bx, by) - 1
            fa = _side_of(P, _at(i, q, h), vx + bx, vy + by)
            dm = max(_d2(P, i, m), _d2(P, i, m + 1))
            dq = max(_d2(P, i, q), _d2(P, i, q + 1))
            continue
        if dq < best.side2:                       # jump C likewise
            k = q + 2
            while k <= h - 1 and _d2(P, i, k) < best.side2:
                k += 1
            q = k - 1
            if q > h - 2:
                return
            j = _at(i, q, h)
            cx, cy = P.x[j] - vx, P.y[j] - vy
            ax, ay = _C * cx + _S * cy, -_S * cx + _C * cy
            m = _first_past(P, i, m + 1, h - 2, ax, ay) - 1
            fa = -_side_of(P, _at(i, m, h), vx + ax, vy + ay)
            dm = max(_d2(P, i, m), _d2(P, i, m + 1))
            dq = max(_d2(P, i, q), _d2(P, i, q + 1))
            continue
        j = _at(i, q + 1, h)                                  # next C-event, R(-60) u_{q+1}
        cx, cy = P.x[j] - vx, P.y[j] - vy
        bx, by = _C * cx + _S * cy, -_S * cx + _C * cy
        j = _at(i, m + 1, h)                                  # next B-event, u_{m+1}
        if m + 1 <= h - 2 and _cross(P.x[j] - vx, P.y[j] - vy, bx, by) > 0.0:
            bx, by = P.x[j] - vx, P.y[j] - vy
            fb = _side_of(P, _at(i, q, h), vx + _C * bx - _S * by, vy + _S * bx + _C * by)
            if _brackets(fa, fb):
                _root(P, best, i, _at(i, m, h), _at(i, q, h), ax, ay, bx, by)
            m += 1
            dm = max(_d2(P, i, m), _d2(P, i, m + 1))
        else:
            fb = -_side_of(P, _at(i, m, h), vx + bx, vy + by)
            if _brackets(fa, fb):
                _root(P, best, i, _at(i, m, h), _at(i, q, h), ax, ay, bx, by)
            q += 1
            if q == h - 1:                                    # theta_0 - 60: the end
                return
            dq = max(_d2(P, i, q), _d2(P, i, q + 1))
        ax, ay, fa = bx, by, fb


cdef double _turn60(const Poly* P, Py_ssize_t i) noexcept nogil:
    """sin(interior angle at vertex i - 60 deg), >= 0 when a triangle can have A there."""
    cdef Py_ssize_t h = P.h, k = _at(i, h - 1, h)
    cdef double ux = P.ex[i], uy = P.ey[i], wx = -P.ex[k], wy = -P.ey[k]
    return (_cross(_C * ux - _S * uy, _S * ux + _C * uy, wx, wy)
            / sqrt((ux * ux + uy * uy) * (wx * wx + wy * wy)))


cdef int _prepare(const double[:, ::1] hull, double[:, ::1] work, double rel_duplicate,
                  double rel_degenerate, double angle_tol, double* centre,
                  int* exponent) noexcept nogil:
    """Centre, scale and check the polygon into *work*; return a result code."""
    cdef Py_ssize_t h = hull.shape[0], j, k, wind = 0
    cdef double mx = 0.0, my = 0.0, big = 0.0, area = 0.0, turn, la, lb
    for j in range(h):                          # the mean, without overflow of the sum
        mx += hull[j, 0] / h
        my += hull[j, 1] / h
    for j in range(h):
        big = max(big, max(fabs(hull[j, 0] - mx), fabs(hull[j, 1] - my)))
    if big == 0.0:
        return C_REPEATED_VERTEX
    if not big <= 0.125 * DBL_MAX:              # sides up to 2 sqrt 2 big stay finite
        return C_OVERFLOW
    frexp(big, exponent)                        # big = f 2^e, 0.5 <= f < 1: exact scaling
    centre[0], centre[1] = mx, my
    for j in range(h):
        work[0, j] = ldexp(hull[j, 0] - mx, -exponent[0])
        work[1, j] = ldexp(hull[j, 1] - my, -exponent[0])
    for j in range(h):
        k = j + 1 if j + 1 < h else 0
        work[2, j] = work[0, k] - work[0, j]
        work[3, j] = work[1, k] - work[1, j]
        if max(fabs(work[2, j]), fabs(work[3, j])) <= rel_duplicate:
            return C_REPEATED_VERTEX
        area += _cross(work[0, j], work[1, j], work[0, k], work[1, k])
    for j in range(h):
        k = j - 1 if j > 0 else h - 1
        la = sqrt(work[2, k] * work[2, k] + work[3, k] * work[3, k])
        lb = sqrt(work[2, j] * work[2, j] + work[3, j] * work[3, j])
        turn = _cross(work[2, k], work[3, k], work[2, j], work[3, j])
        if turn < -angle_tol * la * lb:
            return C_NOT_CONVEX
        # Winding: edge directions enter the half-open upper half plane once per turn.
        if (work[3, k] < 0.0 or (work[3, k] == 0.0 and work[2, k] < 0.0)) and (
                work[3, j] > 0.0 or (work[3, j] == 0.0 and work[2, j] > 0.0)):
            wind += 1
    if wind != 1:
        return C_NOT_CONVEX
    if 0.5 * area <= rel_degenerate:
        return C_ZERO_AREA
    return C_OK


cdef void _normal(const Poly* P, double px, double py, Py_ssize_t edge, Py_ssize_t vertex,
                  double gx, double gy, double* out) noexcept nogil:
    """Unit inward push direction at (px, py): see :mod:`..inscribed` for the rule."""
    cdef Py_ssize_t h = P.h, k
    cdef double lx, ly, rx, ry, dx = gx - px, dy = gy - py, n
    rx, ry = -P.ey[edge], P.ex[edge]            # inward normal of the holding edge
    if vertex >= 0:
        k = vertex - 1 if vertex > 0 else h - 1
        lx, ly = -P.ey[k], P.ex[k]              # inward normal of the edge entering it
        n = sqrt(lx * lx + ly * ly)
        lx, ly = lx / n, ly / n
        n = sqrt(rx * rx + ry * ry)
        rx, ry = rx / n, ry / n
        if _cross(lx, ly, dx, dy) >= 0.0 and _cross(dx, dy, rx, ry) >= 0.0:
            rx, ry = dx, dy                     # inside the normal cone: towards centroid
        elif lx * dx + ly * dy > rx * dx + ry * dy:
            rx, ry = lx, ly
    n = sqrt(rx * rx + ry * ry)
    out[0], out[1] = rx / n, ry / n


cdef Py_ssize_t _vertex_of(const Poly* P, double px, double py, Py_ssize_t edge,
                           double tol) noexcept nogil:
    """Hull vertex within *tol* of (px, py) among the ends of *edge*, else -1."""
    cdef Py_ssize_t k = edge + 1 if edge + 1 < P.h else 0
    cdef double d0 = max(fabs(px - P.x[edge]), fabs(py - P.y[edge]))
    cdef double d1 = max(fabs(px - P.x[k]), fabs(py - P.y[k]))
    if d0 <= tol and d0 <= d1:
        return edge
    if d1 <= tol:
        return k
    return -1


cdef void _solve(const Poly* P, Best* best) noexcept nogil:
    """Sweep every vertex whose angle admits a triangle, the one nearest the mean first."""
    cdef Py_ssize_t h = P.h, i, k, first = 0, chosen = 0
    cdef double top = P.x[0] * P.x[0] + P.y[0] * P.y[0], turn
    for i in range(h):                      # on thin shapes a better first bound
        if P.x[i] * P.x[i] + P.y[i] * P.y[i] < top:
            top, first = P.x[i] * P.x[i] + P.y[i] * P.y[i], i
    best.side2 = -1.0
    top = -2.0
    for k in range(h):
        i = _at(first, k, h)
        turn = _turn60(P, i)
        if turn >= 0.0:
            _sweep(P, best, i)
        elif turn > top:
            top, chosen = turn, i
    if best.side2 < 0.0:                    # every angle below 60 deg, by rounding only
        _sweep(P, best, chosen)


cdef void _fill(const Poly* P, const Best* best, double rel_duplicate, double[:, ::1] points,
                double[:, ::1] normals, Py_ssize_t[::1] edges,
                Py_ssize_t[::1] at_vertex) noexcept nogil:
    """Write the best triangle's vertices (scaled coordinates), normals, edges, vertices."""
    cdef double gx = (best.px[0] + best.px[1] + best.px[2]) / 3.0
    cdef double gy = (best.py[0] + best.py[1] + best.py[2]) / 3.0
    cdef double nrm[2]
    cdef Py_ssize_t k
    for k in range(3):
        at_vertex[k] = _vertex_of(P, best.px[k], best.py[k], best.edge[k], rel_duplicate)
        edges[k] = at_vertex[k] if at_vertex[k] >= 0 else best.edge[k]
        _normal(P, best.px[k], best.py[k], edges[k], at_vertex[k], gx, gy, nrm)
        normals[k, 0], normals[k, 1] = nrm[0], nrm[1]
        points[k, 0], points[k, 1] = best.px[k], best.py[k]


def inscribed_triangle(const double[:, ::1] hull, double[:, ::1] work,
                       double[:, ::1] points, double[:, ::1] normals,
                       Py_ssize_t[::1] edges, Py_ssize_t[::1] at_vertex,
                       double rel_duplicate, double rel_degenerate, double angle_tol):
    """
    Fill the maximum inscribed equilateral triangle of *hull*; return (code, side).

    *hull* (h, 2) float64, h >= 3, finite, counter-clockwise; *work* (4, h) scratch;
    *points*, *normals* (3, 2), *edges*, *at_vertex* (3,) outputs (see
    :func:`grasp_planner_ros.core.inscribed.max_inscribed_triangle`).  *code* is OK or
    NOT_CONVEX, REPEATED_VERTEX, ZERO_AREA, OVERFLOW (outputs then unset).  Tolerances are
    relative to the polygon's radius (*angle_tol*: sine of a turn that still counts as
    convex).
    """
    cdef Py_ssize_t h = hull.shape[0], k
    cdef double centre[2]
    cdef int exponent = 0, code
    cdef Poly P
    cdef Best best
    if (h < 3 or hull.shape[1] != 2 or work.shape[0] != 4 or work.shape[1] != h
            or points.shape[0] != 3 or points.shape[1] != 2 or normals.shape[0] != 3
            or normals.shape[1] != 2 or edges.shape[0] != 3 or at_vertex.shape[0] != 3):
        raise ValueError('internal: inscribed_triangle called with inconsistent arrays')
    with nogil:
        code = _prepare(hull, work, rel_duplicate, rel_degenerate, angle_tol, centre,
                        &exponent)
        if code == C_OK:
            P.x, P.y, P.ex, P.ey, P.h = &work[0, 0], &work[1, 0], &work[2, 0], &work[3, 0], h
            _solve(&P, &best)
            _fill(&P, &best, rel_duplicate, points, normals, edges, at_vertex)
            for k in range(3):                  # back to input units and frame
                points[k, 0] = ldexp(points[k, 0], exponent) + centre[0]
                points[k, 1] = ldexp(points[k, 1], exponent) + centre[1]
    if code != C_OK:
        return code, 0.0
    return code, ldexp(sqrt(best.side2), exponent)
