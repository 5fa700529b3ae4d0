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
# Indices are safe: the entry point checks every shape; cell indices come from ``cells``,
# which the caller computed in 0..dims-1 and which are clamped again here; every cell read
# is bounds-tested against the grid; ``start`` has one entry per cell plus one, from 0 to
# n, so a run start[c]..start[c + 1] stays in 0..n (the caller builds it by a cumsum).
# cdivision: the only divisors are k >= 1.
"""
Mean distance of every point to its k nearest other points, on a uniform grid (compiled).

The points come binned into cubic cells of side ``cell`` and sorted by cell, with
``start[c]:start[c + 1]`` the run of cell c (so a cell's points are contiguous in memory).  Each point searches the cells in growing
Chebyshev shells around its own, keeping its k smallest squared distances, and stops once
the k-th is within the distance from the point to the outside of the searched block: no
point outside can be nearer, so the k found are the k nearest (up to ties of equal
distance, which do not change the mean).  The cell side only sets the speed.
"""

from libc.math cimport sqrt

import numpy as np


cdef inline void _offer(double d2, double *best, Py_ssize_t k, Py_ssize_t *count) \
        noexcept nogil:
    """Insert *d2* into the ascending best[0:count], keeping at most k."""
    cdef Py_ssize_t t = count[0]
    if t == k:
        if d2 >= best[k - 1]:
            return
        t = k - 1
    else:
        count[0] = t + 1
    while t > 0 and best[t - 1] > d2:
        best[t] = best[t - 1]
        t -= 1
    best[t] = d2


# The helpers take raw pointers into the C-contiguous arrays the entry point checked:
# memoryview arguments would cost a reference count update on every call.

cdef inline double _gap(double p, double low, double cell) noexcept nogil:
    """Distance along one axis from coordinate *p* to the interval [low, low + cell]."""
    if p < low:
        return low - p
    if p > low + cell:
        return p - low - cell
    return 0.0


cdef inline void _visit_cell(const double *pts, const long long *start,
                             const long long *dims,
                             const double *lo, double cell, Py_ssize_t x, Py_ssize_t y,
                             Py_ssize_t z, Py_ssize_t i, double *best, Py_ssize_t k,
                             Py_ssize_t *count) noexcept nogil:
    """Offer every point of cell (x, y, z) but *i* itself, unless the cell is too far."""
    cdef Py_ssize_t q, c = (x * dims[1] + y) * dims[2] + z
    cdef double dx, dy, dz
    cdef double px = pts[3 * i], py = pts[3 * i + 1], pz = pts[3 * i + 2]
    if start[c] == start[c + 1]:
        return
    if count[0] == k:
        # No point of the cell can beat the k-th: it is at least this far.
        dx = _gap(px, lo[0] + x * cell, cell)
        dy = _gap(py, lo[1] + y * cell, cell)
        dz = _gap(pz, lo[2] + z * cell, cell)
        if dx * dx + dy * dy + dz * dz >= best[k - 1]:
            return
    for q in range(start[c], start[c + 1]):
        if q == i:
            continue
        dx = pts[3 * q] - px
        dy = pts[3 * q + 1] - py
        dz = pts[3 * q + 2] - pz
        _offer(dx * dx + dy * dy + dz * dz, best, k, count)


cdef inline double _margin(const double *pts, Py_ssize_t i, const double *lo,
                           const long long *home, Py_ssize_t r, double cell) noexcept nogil:
    """Distance from point *i* to the outside of the block of cells within shell *r*."""
    cdef double m = 1e308, low, high
    cdef int a
    for a in range(3):
        low = pts[3 * i + a] - (lo[a] + (home[a] - r) * cell)
        high = (lo[a] + (home[a] + r + 1) * cell) - pts[3 * i + a]
        m = min(m, min(low, high))
    return m


cdef void _shell(const double *pts, const long long *start,
                 const long long *dims, const double *lo, double cell,
                 const long long *home, Py_ssize_t r, Py_ssize_t i, double *best,
                 Py_ssize_t k, Py_ssize_t *count) noexcept nogil:
    """Visit the cells at Chebyshev distance exactly *r* from *home* inside the grid."""
    cdef Py_ssize_t x, y, z
    for x in range(max(home[0] - r, 0), min(home[0] + r + 1, dims[0])):
        for y in range(max(home[1] - r, 0), min(home[1] + r + 1, dims[1])):
            if abs(x - home[0]) == r or abs(y - home[1]) == r:
                for z in range(max(home[2] - r, 0), min(home[2] + r + 1, dims[2])):
                    _visit_cell(pts, start, dims, lo, cell, x, y, z, i, best, k,
                                count)
                continue
            # Inside the shell's x-y square: only its bottom and top faces (r > 0 here).
            z = home[2] - r
            if z >= 0:
                _visit_cell(pts, start, dims, lo, cell, x, y, z, i, best, k, count)
            z = home[2] + r
            if z < dims[2]:
                _visit_cell(pts, start, dims, lo, cell, x, y, z, i, best, k, count)


# The 26 neighbours of a cell, faces first, then edges, then corners: the nearest cells
# first, so that the k found early prune the far ones (_visit_cell).
cdef int _RING1[26][3]
_RING1[:] = [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1],
             [1, 1, 0], [1, -1, 0], [-1, 1, 0], [-1, -1, 0], [1, 0, 1], [1, 0, -1],
             [-1, 0, 1], [-1, 0, -1], [0, 1, 1], [0, 1, -1], [0, -1, 1], [0, -1, -1],
             [1, 1, 1], [1, 1, -1], [1, -1, 1], [1, -1, -1], [-1, 1, 1], [-1, 1, -1],
             [-1, -1, 1], [-1, -1, -1]]


cdef void _ring1(const double *pts, const long long *start,
                 const long long *dims, const double *lo, double cell,
                 const long long *home, Py_ssize_t i, double *best, Py_ssize_t k,
                 Py_ssize_t *count) noexcept nogil:
    """Visit the 26 cells around *home* (the shell r = 1), nearest first."""
    cdef Py_ssize_t t, x, y, z
    for t in range(26):
        x = home[0] + _RING1[t][0]
        y = home[1] + _RING1[t][1]
        z = home[2] + _RING1[t][2]
        if 0 <= x < dims[0] and 0 <= y < dims[1] and 0 <= z < dims[2]:
            _visit_cell(pts, start, dims, lo, cell, x, y, z, i, best, k, count)


cdef double _score(const double *pts, const long long *start,
                   const long long *dims, const double *lo, double cell,
                   const long long *home, Py_ssize_t i, double *best,
                   Py_ssize_t k) noexcept nogil:
    """Return the mean distance from point *i* to its k nearest other points."""
    cdef Py_ssize_t count = 0, r = 0, t
    cdef Py_ssize_t last = max(dims[0], max(dims[1], dims[2]))
    cdef double margin, total = 0.0
    while True:
        if r == 1:
            _ring1(pts, start, dims, lo, cell, home, i, best, k, &count)
        else:
            _shell(pts, start, dims, lo, cell, home, r, i, best, k, &count)
        if count == k:
            margin = _margin(pts, i, lo, home, r, cell)
            if margin > 0.0 and best[k - 1] <= margin * margin:
                break
        r += 1
        if r > last:                  # every cell visited
            break
    for t in range(k):
        total += sqrt(best[t])
    return total / k


def neighbour_scores(const double[:, ::1] pts, const long long[:, ::1] cells,
                     const long long[::1] start, const long long[::1] dims,
                     const double[::1] lo, double cell, Py_ssize_t k, Py_ssize_t first,
                     Py_ssize_t stop, double[::1] best, double[::1] out):
    """
    Fill out[first:stop] with those points' mean distances to their *k* nearest others.

    *pts* (n, 3) float64, sorted by linear cell index (x * dims[1] + y) * dims[2] + z;
    *cells* (n, 3) each point's cell index; *start* (cells + 1,) each cell's run in *pts*;
    *dims* (3,) the grid; *lo* (3,) its corner; *cell* the cell side; *best* (k,)
    scratch.  Needs n > k and 0 <= first <= stop <= n.  Threads may fill disjoint ranges
    of one *out* at once (each with its own *best*).  See
    :func:`grasp_planner_ros.core.outliers.neighbour_scores`.
    """
    cdef Py_ssize_t n = pts.shape[0], i, a
    cdef long long[::1] home = np.empty(3, dtype=np.int64)
    if (cells.shape[0] != n or cells.shape[1] != 3 or k < 1 or n <= k
            or best.shape[0] != k or out.shape[0] != n or dims.shape[0] != 3
            or lo.shape[0] != 3 or start.shape[0] != dims[0] * dims[1] * dims[2] + 1
            or pts.shape[1] != 3 or not cell > 0.0 or start[0] != 0
            or start[start.shape[0] - 1] != n or not 0 <= first <= stop <= n):
        raise ValueError('internal: neighbour_scores called with inconsistent arrays')
    with nogil:
        for i in range(first, stop):
            for a in range(3):
                home[a] = min(max(cells[i, a], 0), dims[a] - 1)
            out[i] = _score(&pts[0, 0], &start[0], &dims[0], &lo[0], cell, &home[0], i,
                            &best[0], k)
