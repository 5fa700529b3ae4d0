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

"""
Convex hulls with an Akl-Toussaint pre-filter, in 2-D and 3-D.

Before calling qhull, the extreme points of the set along a fixed fan of directions (8 in
2-D, 26 in 3-D) span a small polytope inside the hull; input points strictly inside it can
never be hull vertices and are dropped in one vectorised pass.  For blob-like inputs that
removes almost every point, so the whole plan costs less than qhull on the raw input; for
inputs whose points are all hull vertices (points on a circle or sphere) the filter keeps
everything and costs a few per cent.
"""

import numpy as np
from scipy.spatial import ConvexHull, QhullError

__all__ = ['extreme_directions', 'prefilter', 'hull_vertices']

#: Rows per chunk of the extremes pass; bounds its temporary memory to a few megabytes.
_CHUNK_ROWS = 1 << 15
#: Largest m n k of one matrix product here: OpenBLAS runs smaller products in the calling
#: thread (its GEMM_MULTITHREAD_THRESHOLD, 4 x 65536).  Larger ones it shares out to every
#: core, which collapses when another process or the 3-D search keeps a core busy (a 1e5-
#: point plan measured 20 ms alone, 600 ms beside a busy core); the chunked products keep
#: the same speed on an idle machine.
_SERIAL_PRODUCT = 1 << 18

#: Inputs smaller than this skip the pre-filter: qhull alone is faster (2-D, 3-D).
_MIN_FILTER = {2: 256, 3: 16384}
#: Rows of the evenly spaced sample that decides whether the filter pays, and the largest
#: fraction of the sample it may keep for it to run (surface meshes keep most points).
_SAMPLE_ROWS, _SAMPLE_MAX_KEPT = 1024, 0.25

#: Fraction of the radius by which a point must be inside the filter polytope to be dropped.
_FILTER_MARGIN = 1e-9


def extreme_directions(dim):
    """Return the pre-filter's direction fan: (8, 2) or (26, 3) float, not normalised."""
    if dim == 2:
        base = np.array([[1, 0], [1, 1], [0, 1], [-1, 1]], dtype=np.float64)
    else:
        grid = np.array(np.meshgrid([-1, 0, 1], [-1, 0, 1], [-1, 0, 1])).reshape(3, -1).T
        grid = grid[np.any(grid != 0, axis=1)]
        first = grid[np.argmax(grid != 0, axis=1)[:, None] == np.arange(3)]
        base = grid[first > 0].astype(np.float64)   # one of each +/- pair: 13
    return np.vstack([base, -base])


def prefilter(local, radius):
    """
    Return the rows of *local* that may be hull vertices.

    Parameters
    ----------
    local : (n, d) float array
        Centred points, d in {2, 3}.
    radius : float
        max |point|, for the margin.

    Returns
    -------
    (m, d) float array, m <= n
        A subset of *local* containing every hull vertex.

    """
    n, dim = local.shape
    if n < _MIN_FILTER[dim]:
        return local
    dirs = extreme_directions(dim)[: 4 if dim == 2 else 13]
    # Decide on an evenly spaced sample first: the polytope of its own extremes lies inside the
    # full one, so if even the sample mostly escapes it (surface meshes, spheres), the filter
    # cannot pay and the full pass over the input is skipped.
    sample = local[::max(1, n // _SAMPLE_ROWS)]
    proj = dirs @ sample.T
    planes = _inner_planes(sample, np.concatenate([proj.argmax(axis=1), proj.argmin(axis=1)]),
                           radius)
    if planes is None or _kept_fraction(sample, *planes) > _SAMPLE_MAX_KEPT:
        return local
    # Extreme points along +/- each direction, chunk by chunk: (directions, rows) blocks keep
    # the reductions row-wise (fast) and the temporaries a few megabytes.
    best_hi = np.full(len(dirs), -np.inf)
    best_lo = np.full(len(dirs), np.inf)
    arg_hi = np.zeros(len(dirs), dtype=np.intp)
    arg_lo = np.zeros(len(dirs), dtype=np.intp)
    step = _serial_rows(len(dirs), dim, _CHUNK_ROWS)
    for lo in range(0, n, step):
        proj = dirs @ local[lo:lo + step].T
        i_hi = proj.argmax(axis=1)
        i_lo = proj.argmin(axis=1)
        cols = np.arange(len(dirs))
        v_hi = proj[cols, i_hi]
        v_lo = proj[cols, i_lo]
        better = v_hi > best_hi
        best_hi[better], arg_hi[better] = v_hi[better], i_hi[better] + lo
        better = v_lo < best_lo
        best_lo[better], arg_lo[better] = v_lo[better], i_lo[better] + lo
    idx = np.unique(np.concatenate([arg_hi, arg_lo]))
    planes = _inner_planes(local, idx, radius)
    if planes is None:   # flat fan of extremes: no safe filter, keep everything
        return local
    normals, offsets = planes
    keep = np.empty(n, dtype=bool)
    # Rows per block so that a (facets, rows) block is at most the size of the input.
    rows = max(_MIN_FILTER[2], min(_CHUNK_ROWS, (n * dim) // len(normals)))
    rows = _serial_rows(len(normals), dim, rows)
    for lo in range(0, n, rows):
        block = normals @ local[lo:lo + rows].T     # (facets, rows)
        block += offsets[:, None]
        keep[lo:lo + rows] = block.max(axis=0) >= 0.0
    keep[idx] = True
    return local[keep]   # a copy of the survivors only: few, unless all are hull vertices


def _serial_rows(count, dim, rows):
    """Return at most *rows* rows per product with *count* directions (see _SERIAL_PRODUCT)."""
    return max(1, min(rows, _SERIAL_PRODUCT // (count * dim)))


def _inner_planes(points, extremes, radius):
    """
    Return (normals, offsets) of the hull of points[extremes], or None if it is flat.

    Facets satisfy normals.x + offsets <= 0 inside, offsets relaxed by the filter's margin.
    """
    try:
        inner = ConvexHull(points[np.unique(extremes)])
    except QhullError:
        return None
    return inner.equations[:, :-1], inner.equations[:, -1] + _FILTER_MARGIN * radius


def _kept_fraction(points, normals, offsets):
    """Return the fraction of *points* on or outside the polytope normals.x + offsets <= 0."""
    if len(normals) <= 8:
        # Few facets (2-D): a running maximum keeps the temporaries at one row of points.
        top = points @ normals[0] + offsets[0]
        for normal, offset in zip(normals[1:], offsets[1:]):
            np.maximum(top, points @ normal + offset, out=top)
    else:
        step = _serial_rows(len(normals), points.shape[1], len(points))
        top = np.concatenate([(normals @ points[lo:lo + step].T + offsets[:, None]).max(axis=0)
                              for lo in range(0, len(points), step)])
    return float(np.mean(top >= 0.0))


def hull_vertices(local, radius):
    """
    Return (hull vertices, hull measure) of centred points; qhull errors propagate.

    The vertices are an (h, d) array, counter-clockwise in 2-D; the measure is the area in
    2-D and the volume in 3-D.
    """
    candidates = prefilter(local, radius)
    hull = ConvexHull(candidates)
    return candidates[hull.vertices], float(hull.volume)
