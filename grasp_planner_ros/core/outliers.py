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
Statistical outlier removal for sensor clouds, as PCL's ``StatisticalOutlierRemoval``.

Hulls of raw sensor points are set by their worst outliers (flying pixels at depth edges),
and this filter removes most of them before planning; ``docs/bench_outliers.md`` has the
study behind its defaults.  A point's score is its mean distance to its k nearest other
points; a point is an outlier when its score exceeds the mean of all scores by
``std_ratio`` standard deviations.

The scores come from a compiled uniform-grid search (``_neighbours.pyx``), exact like a
k-d tree's and several times faster than ``scipy.spatial.cKDTree.query`` on object clouds
(the tests check it against cKDTree).
"""

import numpy as np

from ._neighbours import neighbour_scores as _grid_scores
from .prism.threads import default_threads, in_threads
from .tolerances import REL_OUTLIER_SLACK
from .validation import as_point_array, check_neighbours, check_std_ratio

__all__ = ['DEFAULT_NEIGHBOURS', 'DEFAULT_STD_RATIO', 'neighbour_scores', 'outlier_mask',
           'remove_outliers']

#: Default number of nearest neighbours (the point itself excluded) whose mean distance
#: scores a point (PCL's ``MeanK``); chosen by ``benchmarks/bench_outliers.py``.
DEFAULT_NEIGHBOURS = 8

#: Default multiple of the standard deviation of the scores above their mean beyond which a
#: point is an outlier (PCL's ``StddevMulThresh``); chosen by ``benchmarks/bench_outliers.py``.
DEFAULT_STD_RATIO = 3.0


def neighbour_scores(points, k):
    """
    Return each point's mean Euclidean distance to its *k* nearest other points.

    Parameters
    ----------
    points : (n, d) float64 array, d = 2 or 3, finite, n > k
        The cloud, any units (validated by the caller).
    k : int >= 1
        Neighbours per score.

    Returns
    -------
    (n,) float64 array, the points' units

    """
    pts = np.zeros((points.shape[0], 3))
    pts[:, :points.shape[1]] = points
    lo = pts.min(axis=0)
    extent = pts.max(axis=0) - lo
    if not extent.max() > 0.0:
        return np.zeros(pts.shape[0])            # all points coincide
    cell = _cell_side(pts, lo, extent, k)
    dims, cells, keys = _bin(pts, lo, extent, cell)
    order = np.argsort(keys, kind='stable')
    start = np.zeros(int(np.prod(dims)) + 1, dtype=np.int64)
    np.cumsum(np.bincount(keys, minlength=start.size - 1), out=start[1:])
    scores = np.empty(pts.shape[0])
    # Sorted by cell, so each cell's points are contiguous for the kernel's scans; the
    # points are dealt out to the planner's threads in runs (the kernel releases the GIL).
    grid = (pts[order], cells[order], start, dims, lo, cell, k)
    bounds = np.linspace(0, pts.shape[0], default_threads() + 1).astype(int)
    in_threads(lambda run: _grid_scores(*grid, run[0], run[1], np.empty(k), scores),
               zip(bounds[:-1], bounds[1:]))
    out = np.empty(pts.shape[0])
    out[order] = scores
    return out


def _bin(pts, lo, extent, cell):
    """Return the grid's (3,) dims, each point's (n, 3) cell and its (n,) linear cell key."""
    dims = np.maximum(np.ceil(extent / cell).astype(np.int64), 1)
    cells = np.minimum(((pts - lo) / cell).astype(np.int64), dims - 1)
    return dims, cells, (cells[:, 0] * dims[1] + cells[:, 1]) * dims[2] + cells[:, 2]


def _cell_side(pts, lo, extent, k):
    """
    Return a grid cell side at which a cell holds about k points (only the speed depends on it).

    A first grid of about n / k cells over the bounding box is refined by how full its
    occupied cells are, as for points on a surface (a cell's count grows with its area),
    the common case of an object cloud.  The grid is kept to at most 8 n cells.
    """
    n = pts.shape[0]
    side = float(extent.max())
    cell = side / max(1.0, (n / k) ** (1.0 / 3.0))
    dims, _, keys = _bin(pts, lo, extent, cell)
    occupied = np.count_nonzero(np.bincount(keys, minlength=int(np.prod(dims))))
    cell *= (k / (n / occupied)) ** 0.5
    cells = np.prod(np.maximum(np.ceil(extent / cell), 1.0))
    if cells > 8 * n:
        cell *= (cells / (8 * n)) ** (1.0 / 3.0)
    return cell


def outlier_mask(points, neighbours=DEFAULT_NEIGHBOURS, std_ratio=DEFAULT_STD_RATIO):
    """
    Return the keep mask of statistical outlier removal (PCL's StatisticalOutlierRemoval).

    Each point's score is its mean Euclidean distance to its *neighbours* nearest other
    points (:func:`neighbour_scores`).  A point is kept when its score is at most
    mean + std_ratio * std of all scores (std with Bessel's correction, ddof = 1, as PCL and
    Open3D compute it), up to a relative slack
    :data:`~grasp_planner_ros.core.tolerances.REL_OUTLIER_SLACK` for rounding.

    Parameters
    ----------
    points : (n, d) array_like, d = 2 or 3, finite
        The cloud, any units.
    neighbours : int, 1 to :data:`~grasp_planner_ros.core.validation.MAX_NEIGHBOURS`
        Neighbours per score (PCL's MeanK).
    std_ratio : float, finite, > 0
        Threshold in standard deviations (PCL's StddevMulThresh).

    Returns
    -------
    (n,) bool array
        True for the points kept.  A cloud of at most *neighbours* points has no statistics
        to judge by: every point is kept.

    Raises
    ------
    InvalidShapeError
        Points not an (n, 2) or (n, 3) array, empty, or not finite.
    InvalidParameterError
        *neighbours* not an integer from 1 to 1000, *std_ratio* not finite and > 0.

    """
    k, ratio = check_neighbours(neighbours), check_std_ratio(std_ratio)
    return _mask(as_point_array(points, dims=(2, 3), name='points'), k, ratio)


def _mask(pts, k, ratio):
    """:func:`outlier_mask` of valid points and parameters."""
    if len(pts) <= k:
        return np.ones(len(pts), dtype=bool)
    scores = neighbour_scores(pts, k)
    threshold = scores.mean() + ratio * scores.std(ddof=1)
    return scores <= threshold * (1.0 + REL_OUTLIER_SLACK)


def remove_outliers(points, neighbours=DEFAULT_NEIGHBOURS, std_ratio=DEFAULT_STD_RATIO):
    """
    Return the points that statistical outlier removal keeps, in input order.

    Parameters and rules as :func:`outlier_mask`.

    Returns
    -------
    (k, d) float64 array, input units and frame
        ``points[outlier_mask(points, neighbours, std_ratio)]``.

    """
    k, ratio = check_neighbours(neighbours), check_std_ratio(std_ratio)
    pts = as_point_array(points, dims=(2, 3), name='points')
    return pts[_mask(pts, k, ratio)]
