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
# Indices are safe: every vertex index runs over 0..h-1 with h = cols.shape[1] (in cols and
# in the (6, h) scaled rows), row[k] is written for k < h - j <= h, and the entry point
# checks cols (3, h), row (>= h) and best_t (>= 3) before entering the loops.
"""
The outright enumeration of the 3-D solver: every multiset i <= j <= k of hull vertices.

Exact by the exchange of maxima (``solver``): max F = max P(i, j, k).  Conventions as in
:mod:`._closed_forms`: ``cols`` (3, h) float64 holds the unit-radius vertices as rows x, y, z
(vertex v is cols[:, v]).
"""

from ._closed_forms cimport GP_SQRT3, procrustes_sq, triple_value

import numpy as np

cdef extern from *:
    # A row no other pointer of the loop reaches (C99 restrict, Cython's portable spelling):
    # the P^2 loop then needs no run-time alias check.
    ctypedef double* out_row "double * CYTHON_RESTRICT"


ctypedef struct Scaled:
    const double* hx      # v_k / 2, coordinate rows (h,)
    const double* hy
    const double* hz
    const double* qx      # (sqrt 3 / 2) v_k
    const double* qy
    const double* qz
    Py_ssize_t h


cdef inline void _pair_row(const Scaled* s, double ax, double ay, double az, double bx,
                           double by, double bz, Py_ssize_t j, out_row out) noexcept nogil:
    """
    Write P^2 of the triples (i, j, k), k = j..h-1, to out[:h - j] (vectorised).

    (ax, ay, az) = v_i - v_j / 2 and (bx, by, bz) = (sqrt 3 / 2) v_j: M's columns are then
    m1 = a - v_k / 2 and m2 = b - (sqrt 3 / 2) v_k, from the scaled rows ``s``.
    """
    cdef Py_ssize_t k
    for k in range(j, s.h):
        out[k - j] = procrustes_sq(ax - s.hx[k], ay - s.hy[k], az - s.hz[k],
                                   bx - s.qx[k], by - s.qy[k], bz - s.qz[k])


cdef double _enumerate(const double* x, const double* y, const double* z, const Scaled* s,
                       long long* best_t, double* row) noexcept nogil:
    """Return the largest P^2 over the multisets i <= j <= k; its triple goes to best_t."""
    cdef double best2 = -1.0
    cdef Py_ssize_t i, j, k, h = s.h
    for i in range(h):
        for j in range(i, h):
            # M's columns: m1 = v_i - (v_j + v_k) / 2, m2 = (sqrt 3 / 2) (v_j - v_k).
            _pair_row(s, x[i] - s.hx[j], y[i] - s.hy[j], z[i] - s.hz[j], s.qx[j], s.qy[j],
                      s.qz[j], j, row)
            for k in range(h - j):
                if row[k] > best2:
                    best2 = row[k]
                    best_t[0] = i
                    best_t[1] = j
                    best_t[2] = j + k
    return best2


cdef void _scale(const double* x, const double* y, const double* z, Py_ssize_t h,
                 double* out, Scaled* s) noexcept nogil:
    """Write v / 2 and (sqrt 3 / 2) v to the six rows of out (6, h) and point s at them."""
    cdef double r = 0.5 * GP_SQRT3
    cdef Py_ssize_t k
    for k in range(h):
        out[k] = 0.5 * x[k]
        out[h + k] = 0.5 * y[k]
        out[2 * h + k] = 0.5 * z[k]
        out[3 * h + k] = r * x[k]
        out[4 * h + k] = r * y[k]
        out[5 * h + k] = r * z[k]
    s.hx, s.hy, s.hz = out, out + h, out + 2 * h
    s.qx, s.qy, s.qz = out + 3 * h, out + 4 * h, out + 5 * h
    s.h = h


def enumerate_triples(cols, long long[::1] best_t, double[::1] row):
    """
    Return max P over all multisets i <= j <= k of vertices; write the argmax to best_t.

    ``cols`` (3, h) float64, the vertices as columns (h >= 1; any layout: copied once
    unless C-contiguous); ``best_t`` (3,) int64 receives the best triple (i <= j <= k,
    vertex indices, the first in that order on a tie); ``row`` (h,) float64 is scratch
    (not overlapping cols).  P^2 = tr G + 2 sqrt(det G) is compared instead of P (same
    order); the winner's P (input units) is recomputed by ``triple_value``.  The vertices
    scaled by 1/2 and sqrt(3)/2 are computed once ((6, h) float64, allocated here): the
    same values as scaling them in the loop, six products fewer per triple.  Releases the
    GIL.
    """
    cdef const double[:, ::1] cm = np.ascontiguousarray(cols, dtype=np.float64)
    cdef Py_ssize_t h = cm.shape[1]
    if cm.shape[0] != 3 or h < 1 or row.shape[0] < h or best_t.shape[0] < 3:
        raise ValueError('enumerate_triples: need cols (3, h >= 1), row (>= h), best_t (3,)')
    cdef double[::1] scaled = np.empty(6 * h)
    cdef const double* x = &cm[0, 0]
    cdef const double* y = &cm[1, 0]
    cdef const double* z = &cm[2, 0]
    cdef Scaled s
    cdef double value
    with nogil:
        _scale(x, y, z, h, &scaled[0], &s)
        _enumerate(x, y, z, &s, &best_t[0], &row[0])
        value = triple_value(x, y, z, best_t[0], best_t[1], best_t[2])
    return value
