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
# Indices are safe: the entry points check cols (3, h), clusters (m >= 1, 6) with
# 0 <= first < end <= h in every row, frames (s, 3, 3), values (>= s) and triples
# (>= s, 3) before entering the loops, so every vertex index is a cluster's, below h (a
# support search opens a non-empty cluster first, so it returns one of them; coordinates
# are finite, as the solver checks).
"""
The ascent of the 3-D solver, and the cluster-skipping support search it shares.

Two moves each never decrease F(R) = sum_k h(R e_k): for a fixed frame, take the support
vertices; for fixed vertices, take their Procrustes frame.  Conventions as in
:mod:`._closed_forms`: ``cols`` (3, h) float64 holds the unit-radius vertices as rows
x, y, z; ``clusters`` (m, 6) float64 as in :mod:`._ascent` (``.pxd``), rows (centre x, y, z,
radius, first, end) of the Morton-ordered vertex runs.
"""

from libc.math cimport INFINITY

from ._closed_forms cimport face_normals, triple_frame

from ..tolerances import REL_RANK

# A running maximum is rarely raised: said so, the compiler keeps the (well predicted)
# branch instead of a select whose latency chains the loop (3 to 5 % of the ascent).
cdef extern from *:
    """
    #if defined(__GNUC__)
    #define GP_RARELY(c) __builtin_expect(!!(c), 0)
    #else
    #define GP_RARELY(c) (c)
    #endif
    """
    bint GP_RARELY(bint c) noexcept nogil


cdef inline void _scan(const double* x, const double* y, const double* z, Py_ssize_t lo,
                       Py_ssize_t hi, const double* u, double* best,
                       Py_ssize_t* arg) noexcept nogil:
    """Raise best[0] to the largest v.u of the vertices lo:hi; arg[0] to its first vertex."""
    cdef Py_ssize_t j, a = arg[0]
    cdef double s, m = best[0]
    for j in range(lo, hi):
        s = x[j] * u[0] + y[j] * u[1] + z[j] * u[2]
        if GP_RARELY(s > m):
            m = s
            a = j
    best[0] = m
    arg[0] = a


cdef inline double _upper(const double* c, const double* u) noexcept nogil:
    """Return c.u + rho, an upper bound of v.u over the cluster row c (centre c, radius rho)."""
    return c[0] * u[0] + c[1] * u[1] + c[2] * u[2] + c[3]


cdef Py_ssize_t cluster_support(const double* x, const double* y, const double* z,
                                const double* clusters, Py_ssize_t nc,
                                const double* u) noexcept nogil:
    """
    Return a support vertex of the direction u (3,): one with the largest v.u.

    ``clusters`` (nc >= 1, 6), C order, as in the ``.pxd``.  The cluster with the largest
    upper value c.u + rho is opened first, then, in order, every other cluster whose upper
    value beats the running maximum; on a tie the vertex met first wins.
    """
    cdef Py_ssize_t i, top = 0, arg = -1
    cdef double up, top_up = -INFINITY, best = -INFINITY
    for i in range(nc):
        up = _upper(clusters + 6 * i, u)
        if GP_RARELY(up > top_up):
            top = i
            top_up = up
    _scan(x, y, z, <Py_ssize_t>clusters[6 * top + 4], <Py_ssize_t>clusters[6 * top + 5], u,
          &best, &arg)
    for i in range(nc):
        if i == top or _upper(clusters + 6 * i, u) <= best:
            continue
        _scan(x, y, z, <Py_ssize_t>clusters[6 * i + 4], <Py_ssize_t>clusters[6 * i + 5], u,
              &best, &arg)
    return arg


cdef void _climb(const double* x, const double* y, const double* z, const double* clusters,
                 Py_ssize_t nc, double* frame, Py_ssize_t iters, double rel_rank,
                 double* value, long long* triple) noexcept nogil:
    """Climb F from ``frame`` (3, 3) in place; write the local maximum's value and triple."""
    cdef double u[9]
    cdef Py_ssize_t idx[3]
    cdef Py_ssize_t it, k
    triple[0] = triple[1] = triple[2] = -1
    value[0] = -INFINITY
    for it in range(iters):
        face_normals(frame, u)
        for k in range(3):
            idx[k] = cluster_support(x, y, z, clusters, nc, u + 3 * k)
        if idx[0] == triple[0] and idx[1] == triple[1] and idx[2] == triple[2]:
            break
        for k in range(3):
            triple[k] = idx[k]
        value[0] = triple_frame(x, y, z, idx[0], idx[1], idx[2], rel_rank, frame)


cdef int check_clusters(const double[:, ::1] clusters, Py_ssize_t h) except -1:
    """Raise ValueError unless clusters is (m >= 1, 6) with 0 <= first < end <= h rows."""
    cdef Py_ssize_t i
    if clusters.shape[0] < 1 or clusters.shape[1] != 6:
        raise ValueError('clusters must be (m >= 1, 6)')
    for i in range(clusters.shape[0]):
        if not 0.0 <= clusters[i, 4] < clusters[i, 5] <= h:
            raise ValueError('clusters: need 0 <= first < end <= h in every row')
    return 0


def ascent(const double[:, ::1] cols, const double[:, ::1] clusters, double[:, :, ::1] frames,
           Py_ssize_t iters, double[::1] values, long long[:, ::1] triples,
           double rel_rank=REL_RANK):
    """
    Climb F from each frame (s, 3, 3) float64, in place: supports, then Procrustes frame.

    Neither step decreases F; each start stops once its supports repeat, or after ``iters``
    steps.  Writes the local maxima's values (s,) float64 (F of the unit-radius vertices)
    and triples (s, 3) int64 (columns of ``cols`` (3, h) float64); the frames are left at
    the maxima.  ``clusters`` (m, 6) float64 as in the module docstring.  ``rel_rank``
    (``REL_RANK``): below this ratio of its singular directions a triple's matrix counts
    as rank 1 when its frame is completed.  Releases the GIL.
    """
    cdef Py_ssize_t h = cols.shape[1], s, ns = frames.shape[0]
    if cols.shape[0] != 3 or h < 1:
        raise ValueError('ascent: cols must be (3, h >= 1)')
    check_clusters(clusters, h)
    if (frames.shape[1] != 3 or frames.shape[2] != 3 or values.shape[0] < ns
            or triples.shape[0] < ns or triples.shape[1] != 3):
        raise ValueError('ascent: need frames (s, 3, 3), values (>= s,), triples (>= s, 3)')
    if ns == 0:
        return
    with nogil:
        for s in range(ns):
            _climb(&cols[0, 0], &cols[1, 0], &cols[2, 0], &clusters[0, 0], clusters.shape[0],
                   &frames[s, 0, 0], iters, rel_rank, &values[s], &triples[s, 0])


def cluster_support_of(const double[:, ::1] cols, const double[:, ::1] clusters,
                       const double[::1] u):
    """
    Return the support vertex (column of ``cols`` (3, h)) of the direction u (3,).

    The Python face of ``cluster_support`` (a def cannot share the cdef's name);
    ``clusters`` (m, 6) as in the module docstring.
    """
    cdef Py_ssize_t h = cols.shape[1]
    if cols.shape[0] != 3 or h < 1 or u.shape[0] != 3:
        raise ValueError('cluster_support_of: need cols (3, h >= 1) and u (3,)')
    check_clusters(clusters, h)
    return cluster_support(&cols[0, 0], &cols[1, 0], &cols[2, 0], &clusters[0, 0],
                           clusters.shape[0], &u[0])
