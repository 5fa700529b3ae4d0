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

# cython: cdivision=True
# (Directives of the .pyx files do not reach these inline functions: without it every
# division would check for zero under the GIL, and the loops over them would not vectorise.)
"""
The closed forms the 3-D searches share, each written once (``cimport`` them, never paste).

Conventions (as in every kernel of this package): the unit-radius hull vertices are held
as three contiguous coordinate rows x, y, z (``cols`` (3, h) float64, vertex v is
cols[:, v]); a frame R is a rotation whose first two columns span the grip plane; face k's
outward unit normal is u_k = R e_k with e_k = (cos 2 pi k/3, sin 2 pi k/3, 0).

All functions are ``noexcept nogil``: they take and return plain C values, so that loops
over them run without the GIL and inline.
"""

from libc.float cimport DBL_MIN
from libc.math cimport cos, sin, sqrt

cdef extern from *:
    """
    #define GP_SQRT3 1.7320508075688772935
    """
    double GP_SQRT3




cdef inline double positive(double x) noexcept nogil:
    """Return max(x, 0) as a select (libm's fmax is a call unless math is finite-only, and
    a call stops a loop from vectorising)."""
    return x if x > 0.0 else 0.0


cdef inline double procrustes_sq(double m1x, double m1y, double m1z,
                                 double m2x, double m2y, double m2z) noexcept nogil:
    """
    Return P^2 = tr G + 2 sqrt(det G) for M = [m1 m2] (3 x 2), G = M^T M.

    P = sigma_1(M) + sigma_2(M) is the Procrustes value max_R tr(R^T M E) of a triple: with
    M = sum_k v_k e_k^T, m1 = v_a - (v_b + v_c) / 2 and m2 = (sqrt 3 / 2) (v_b - v_c).
    sqrt(det G) is |m1 x m2|, from the cross product (no cancellation).
    """
    cdef double cx = m1y * m2z - m1z * m2y
    cdef double cy = m1z * m2x - m1x * m2z
    cdef double cz = m1x * m2y - m1y * m2x
    return (m1x * m1x + m1y * m1y + m1z * m1z + m2x * m2x + m2y * m2y + m2z * m2z
            + 2.0 * sqrt(cx * cx + cy * cy + cz * cz))


cdef inline double triple_value(const double* x, const double* y, const double* z,
                                Py_ssize_t a, Py_ssize_t b, Py_ssize_t c) noexcept nogil:
    """Return the Procrustes value P(a, b, c) of vertices a, b, c touching faces 0, 1, 2."""
    cdef double r = 0.5 * GP_SQRT3
    return sqrt(procrustes_sq(x[a] - 0.5 * (x[b] + x[c]), y[a] - 0.5 * (y[b] + y[c]),
                              z[a] - 0.5 * (z[b] + z[c]), r * (x[b] - x[c]),
                              r * (y[b] - y[c]), r * (z[b] - z[c])))


cdef inline double score(const double* x, const double* y, const double* z,
                         Py_ssize_t a, Py_ssize_t b, Py_ssize_t c, double best,
                         long long* best_t) noexcept nogil:
    """Return max(best, P(a, b, c)); write the triple to best_t[0:3] when it is larger."""
    cdef double p = triple_value(x, y, z, a, b, c)
    if p > best:
        best_t[0] = a
        best_t[1] = b
        best_t[2] = c
        return p
    return best


ctypedef struct PairTerms:
    double p2       # P2(i, j) = ||v_i e_0^T + v_j e_1^T||_*, the pair's best over all frames
    double s2       # the pair matrix's smaller singular value (0 when rank-deficient)
    double ux       # u* = Q e_2, the third face normal of the pair's best frame Q
    double uy
    double uz


cdef inline PairTerms pair_terms(double xi, double yi, double zi,
                                 double xj, double yj, double zj) noexcept nogil:
    """
    Return P2, s2 and u* of the pair of vertices i, j (faces 0 and 1).

    A = [m1 m2] (3 x 2) with m1 = v_i - v_j / 2, m2 = (sqrt 3 / 2) v_j is the pair's part
    of M; Q = A (A^T A)^(-1/2) its polar factor, from the 2 x 2 Gram matrix G in closed
    form: G^(1/2) = (G + sqrt(det G) I) / P2.  s2 = sqrt(det G) / s1 with
    s1 = (P2 + sqrt(tr G - 2 sqrt(det G))) / 2, to rounding even for (nearly) rank-1 pairs.
    Branch-free (selects only), so loops over it vectorise.
    """
    cdef PairTerms out
    cdef double r = 0.5 * GP_SQRT3
    cdef double ex = -0.5, ey = -0.5 * GP_SQRT3
    cdef double m1x = xi - 0.5 * xj, m1y = yi - 0.5 * yj, m1z = zi - 0.5 * zj
    cdef double m2x = r * xj, m2y = r * yj, m2z = r * zj
    cdef double g11 = m1x * m1x + m1y * m1y + m1z * m1z
    cdef double g22 = m2x * m2x + m2y * m2y + m2z * m2z
    cdef double g12 = m1x * m2x + m1y * m2y + m1z * m2z
    cdef double tr = g11 + g22
    cdef double cx = m1y * m2z - m1z * m2y
    cdef double cy = m1z * m2x - m1x * m2z
    cdef double cz = m1x * m2y - m1y * m2x
    cdef double rd = sqrt(cx * cx + cy * cy + cz * cz)
    cdef double big = sqrt(tr + 2.0 * rd)
    cdef double s1 = 0.5 * (big + sqrt(positive(tr - 2.0 * rd)))
    cdef bint ok = rd * big > DBL_MIN     # 1 / (rd big) stays finite
    cdef double f = 1.0 / (rd * big) if ok else 0.0
    cdef double y0 = f * ((g22 + rd) * ex - g12 * ey)
    cdef double y1 = f * (-g12 * ex + (g11 + rd) * ey)
    out.p2 = big
    out.s2 = rd / s1 if ok else 0.0
    out.ux = m1x * y0 + m2x * y1
    out.uy = m1y * y0 + m2y * y1
    out.uz = m1z * y0 + m2z * y1
    return out


cdef inline double cap_max(double su, double w2, double cd, double sd) noexcept nogil:
    """
    Return the maximum of w.u over the cap of directions within d of u0 (cos d, sin d).

    su = w.u0 and w2 = |w|^2: |w| when w is within d of u0, else w.u0 cos d + |w x u0| sin d.
    Branch-free (both forms computed, one selected), so loops over it vectorise.
    """
    cdef bint inside = (su >= 0.0) & (su * su >= w2 * cd * cd)
    cdef double r = sqrt(w2 if inside else positive(w2 - su * su))
    return r if inside else su * cd + r * sd


cdef inline void face_normals(const double* frame, double* u) noexcept nogil:
    """Write u_k = R e_k into u[3 k:3 k + 3]; ``frame`` is R (3, 3), C order."""
    cdef int i
    for i in range(3):
        u[i] = frame[3 * i]
        u[3 + i] = -0.5 * frame[3 * i] + 0.5 * GP_SQRT3 * frame[3 * i + 1]
        u[6 + i] = -0.5 * frame[3 * i] - 0.5 * GP_SQRT3 * frame[3 * i + 1]


cdef inline void meeting_point(const double* x, const double* y, const double* z,
                               const long long* sup, const double* u, const double* axis,
                               double* t) noexcept nogil:
    """
    Write into t[0:4] the least-squares meeting point of three faces' normal lines, and |t|^2.

    Face k's line passes through its contact v = sup[k] along u_k = u[3 k:3 k + 3]; t
    solves (sum_k (I - u_k u_k^T)) t = sum_k (v_k - (v_k.u_k) u_k), where
    sum_k u_k u_k^T = 1.5 (I - a a^T) for the prism axis a (``axis``).  F does not depend
    on the origin (sum_k u_k = 0); about this one the searches' cap bounds are second
    order near a Lemma 3 configuration, where the lines meet.
    """
    cdef double rx = 0.0, ry = 0.0, rz = 0.0, d, ar
    cdef int k
    cdef long long v
    for k in range(3):
        v = sup[k]
        d = x[v] * u[3 * k] + y[v] * u[3 * k + 1] + z[v] * u[3 * k + 2]
        rx += x[v] - d * u[3 * k]
        ry += y[v] - d * u[3 * k + 1]
        rz += z[v] - d * u[3 * k + 2]
    ar = 0.5 * (axis[0] * rx + axis[1] * ry + axis[2] * rz)
    t[0] = (rx - ar * axis[0]) / 1.5
    t[1] = (ry - ar * axis[1]) / 1.5
    t[2] = (rz - ar * axis[2]) / 1.5
    t[3] = t[0] * t[0] + t[1] * t[1] + t[2] * t[2]


cdef inline void aa_frame(double cx, double cy, double cz, double* out) noexcept nogil:
    """Write exp([c]x), the rotation of axis-angle vector c, into out (3, 3), C order."""
    cdef double th = sqrt(cx * cx + cy * cy + cz * cz)
    cdef double x = 1.0, y = 0.0, z = 0.0
    if th > 0.0:
        x = cx / th
        y = cy / th
        z = cz / th
    cdef double c = cos(th), a = sin(th)
    cdef double b = 1.0 - c
    out[0] = c + b * x * x
    out[1] = b * x * y - a * z
    out[2] = b * x * z + a * y
    out[3] = b * x * y + a * z
    out[4] = c + b * y * y
    out[5] = b * y * z - a * x
    out[6] = b * x * z - a * y
    out[7] = b * y * z + a * x
    out[8] = c + b * z * z


cdef double triple_frame(const double* x, const double* y, const double* z,
                         Py_ssize_t a, Py_ssize_t b, Py_ssize_t c, double rel_rank,
                         double* out) noexcept nogil
