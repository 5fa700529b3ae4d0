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
# Indices are safe: every index is a vertex index below h or a fixed 0..8 frame slot, and
# the Python wrappers below check their arrays' shapes before calling in.
"""
The shared closed forms of :mod:`._closed_forms` (``.pxd``), with Python entry points.

The entry points exist so that each closed form is tested once against numpy (an SVD, a
brute-force maximum) and so that the numpy-level API (``procrustes_value``) uses the same
code as the searches.
"""

from libc.math cimport atan2, cos, fabs, sin, sqrt

import numpy as np


cdef double triple_frame(const double* x, const double* y, const double* z,
                         Py_ssize_t a, Py_ssize_t b, Py_ssize_t c, double rel_rank,
                         double* out) noexcept nogil:
    """
    Write the Procrustes frame of the triple (a, b, c) into out (3, 3); return P(a, b, c).

    The first two columns are the polar factor U V^T of M (thin SVD in closed form through
    the 2 x 2 Gram matrix); when M has rank < 2 (the second column below ``rel_rank`` of
    the first) any completion attains the same value.
    """
    cdef double r = 0.5 * GP_SQRT3
    cdef double m[3][2]
    cdef double u1[3]
    cdef double u2[3]
    cdef const double* col[3]
    col[0] = x
    col[1] = y
    col[2] = z
    cdef int i, j
    for i in range(3):
        m[i][0] = col[i][a] - 0.5 * (col[i][b] + col[i][c])
        m[i][1] = r * (col[i][b] - col[i][c])
    cdef double g11 = m[0][0] * m[0][0] + m[1][0] * m[1][0] + m[2][0] * m[2][0]
    cdef double g22 = m[0][1] * m[0][1] + m[1][1] * m[1][1] + m[2][1] * m[2][1]
    cdef double g12 = m[0][0] * m[0][1] + m[1][0] * m[1][1] + m[2][0] * m[2][1]
    # Leading eigenvector of G by the half-angle of the 2 x 2 rotation that diagonalises it.
    cdef double phi = 0.5 * atan2(2.0 * g12, g11 - g22)
    cdef double v1x = cos(phi), v1y = sin(phi)
    cdef double v2x = -v1y, v2y = v1x
    for i in range(3):
        u1[i] = m[i][0] * v1x + m[i][1] * v1y
        u2[i] = m[i][0] * v2x + m[i][1] * v2y
    cdef double n1 = sqrt(u1[0] * u1[0] + u1[1] * u1[1] + u1[2] * u1[2])
    if n1 == 0.0:
        u1[0] = 1.0
        u1[1] = 0.0
        u1[2] = 0.0
    else:
        for i in range(3):
            u1[i] /= n1
    cdef double d = u1[0] * u2[0] + u1[1] * u2[1] + u1[2] * u2[2]
    for i in range(3):
        u2[i] -= d * u1[i]
    cdef double n2 = sqrt(u2[0] * u2[0] + u2[1] * u2[1] + u2[2] * u2[2])
    if n2 == 0.0 or n2 <= rel_rank * n1:
        # Rank < 2: any unit vector normal to u1 completes an optimal frame.
        if fabs(u1[0]) <= fabs(u1[1]) and fabs(u1[0]) <= fabs(u1[2]):
            j = 0
        elif fabs(u1[1]) <= fabs(u1[2]):
            j = 1
        else:
            j = 2
        u2[0] = 0.0
        u2[1] = 0.0
        u2[2] = 0.0
        u2[j] = 1.0
        d = u1[j]
        for i in range(3):
            u2[i] -= d * u1[i]
        n2 = sqrt(u2[0] * u2[0] + u2[1] * u2[1] + u2[2] * u2[2])
    for i in range(3):
        u2[i] /= n2
    for i in range(3):
        out[3 * i] = u1[i] * v1x + u2[i] * v2x
        out[3 * i + 1] = u1[i] * v1y + u2[i] * v2y
    out[2] = out[3] * out[7] - out[6] * out[4]
    out[5] = out[6] * out[1] - out[0] * out[7]
    out[8] = out[0] * out[4] - out[3] * out[1]
    return triple_value(x, y, z, a, b, c)


def procrustes_values(const double[:, ::1] va, const double[:, ::1] vb,
                      const double[:, ::1] vc, double[::1] out):
    """Write P of the triples (va[i], vb[i], vc[i]) ((n, 3) each) into out (n,)."""
    cdef Py_ssize_t i, n = out.shape[0]
    cdef double r = 0.5 * GP_SQRT3
    with nogil:
        for i in range(n):
            out[i] = sqrt(procrustes_sq(
                va[i, 0] - 0.5 * (vb[i, 0] + vc[i, 0]), va[i, 1] - 0.5 * (vb[i, 1] + vc[i, 1]),
                va[i, 2] - 0.5 * (vb[i, 2] + vc[i, 2]), r * (vb[i, 0] - vc[i, 0]),
                r * (vb[i, 1] - vc[i, 1]), r * (vb[i, 2] - vc[i, 2])))


def frame_of_triple(const double[:, ::1] cols, Py_ssize_t a, Py_ssize_t b, Py_ssize_t c,
                    double rel_rank, double[:, ::1] out):
    """Write the Procrustes frame of vertices a, b, c of cols (3, h) into out (3, 3)."""
    return triple_frame(&cols[0, 0], &cols[1, 0], &cols[2, 0], a, b, c, rel_rank, &out[0, 0])


def pair_terms_of(double xi, double yi, double zi, double xj, double yj, double zj):
    """Return (P2, s2, u*_x, u*_y, u*_z) of a pair (see ``pair_terms``)."""
    cdef PairTerms p = pair_terms(xi, yi, zi, xj, yj, zj)
    return p.p2, p.s2, p.ux, p.uy, p.uz


def cap_max_of(double su, double w2, double cd, double sd):
    """Return the cap maximum (see ``cap_max``)."""
    return cap_max(su, w2, cd, sd)


def meeting_point_of(const double[:, ::1] cols, const long long[::1] sup,
                     const double[:, ::1] frame):
    """Return (t (3,), |t|^2): the meeting point of the faces of ``frame`` at vertices sup."""
    cdef double u[9]
    cdef double axis[3]
    cdef double t[4]
    face_normals(&frame[0, 0], u)
    axis[0] = frame[0, 2]
    axis[1] = frame[1, 2]
    axis[2] = frame[2, 2]
    meeting_point(&cols[0, 0], &cols[1, 0], &cols[2, 0], &sup[0], u, axis, t)
    return np.array([t[0], t[1], t[2]]), t[3]


def rotation_of(double cx, double cy, double cz, double[:, ::1] out):
    """Write exp([c]x) into out (3, 3) (see ``aa_frame``)."""
    aa_frame(cx, cy, cz, &out[0, 0])
