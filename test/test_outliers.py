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

"""Statistical outlier removal: the grid scores against cKDTree, the mask against brute force."""

from grasp_planner_ros import InvalidParameterError, InvalidShapeError
from grasp_planner_ros.core import outliers
from grasp_planner_ros.core.outliers import neighbour_scores
import numpy as np
import pytest
from scipy.spatial import cKDTree


def kdtree_scores(points, k):
    """Return the oracle's scores: scipy's k-d tree, k + 1 nearest, the point itself dropped."""
    return cKDTree(points).query(points, k=k + 1)[0][:, 1:].mean(axis=1)


def _clouds(rng):
    """Clouds of every kind the grid must handle: its speed depends on them, not its answer."""
    sphere = rng.normal(size=(3000, 3))
    sphere /= np.linalg.norm(sphere, axis=1, keepdims=True)
    return {
        'cube': rng.random((3000, 3)),
        'sphere surface': sphere,
        'flat square': np.column_stack([rng.random((2000, 2)), np.zeros(2000)]),
        'line': np.column_stack([np.linspace(0.0, 1.0, 800), np.zeros(800), np.zeros(800)]),
        'duplicates': np.repeat(rng.random((300, 3)), 3, axis=0),
        'cluster and far points': np.vstack([0.01 * rng.normal(size=(1500, 3)),
                                             5.0 * rng.normal(size=(30, 3))]),
        'two far clusters': np.vstack([rng.random((500, 3)), rng.random((500, 3)) + 1e3]),
        'thin slab': rng.random((2000, 3)) * [1.0, 1.0, 1e-9],
        'just over k': rng.random((17, 3)),
        'plane in 2-D': rng.random((500, 2)),
    }


@pytest.mark.parametrize('k', [1, 2, 8, 16])
def test_grid_scores_are_the_k_d_tree_scores(k):
    for name, pts in _clouds(np.random.default_rng(k)).items():
        if len(pts) <= k:
            continue
        np.testing.assert_allclose(neighbour_scores(pts, k), kdtree_scores(pts, k),
                                   rtol=1e-12, atol=0.0, err_msg=name)


def test_grid_scores_of_coincident_points_are_zero():
    assert neighbour_scores(np.ones((50, 3)), 4).tolist() == [0.0] * 50


def oracle_mask(points, neighbours, std_ratio, ddof=1):
    """Brute force: sorted rows of the full distance matrix, self (column 0) dropped."""
    diff = points[:, None, :] - points[None, :, :]
    dist = np.sort(np.sqrt((diff * diff).sum(axis=2)), axis=1)
    scores = dist[:, 1:neighbours + 1].mean(axis=1)
    return scores <= scores.mean() + std_ratio * scores.std(ddof=ddof)


def planted(rng, n, dims, outliers):
    """Return n points in a unit cube (or near a sphere) and *outliers* far points, shuffled."""
    if rng.random() < 0.5:
        inliers = rng.random((n, dims))
    else:
        g = rng.normal(size=(n, dims))
        inliers = g / np.linalg.norm(g, axis=1, keepdims=True) + 0.01 * rng.normal(
            size=(n, dims))
    far = rng.normal(size=(outliers, dims)) * rng.uniform(2.0, 5.0)
    pts = np.concatenate([inliers, far])
    return pts[rng.permutation(len(pts))]


def test_outlier_mask_matches_the_brute_force_oracle():
    rng = np.random.default_rng(7)
    for _ in range(60):
        dims = int(rng.choice([2, 3]))
        pts = planted(rng, int(rng.integers(20, 400)), dims, int(rng.integers(0, 12)))
        k = int(rng.integers(1, 24))
        ratio = float(rng.uniform(0.2, 3.5))
        mask = outliers.outlier_mask(pts, k, ratio)
        if len(pts) <= k:
            assert mask.all()
            continue
        np.testing.assert_array_equal(mask, oracle_mask(pts, k, ratio))
        np.testing.assert_array_equal(outliers.remove_outliers(pts, k, ratio), pts[mask])


def test_outlier_mask_is_not_a_near_variant():
    # Sets on which one neighbour fewer or more, or the population std (ddof 0), would
    # give another mask: the filter must agree with the oracle there too.
    rng = np.random.default_rng(13)
    found = {'k - 1': 0, 'k + 1': 0, 'ddof 0': 0}
    while min(found.values()) < 3:
        pts = planted(rng, int(rng.integers(12, 40)), 3, int(rng.integers(1, 4)))
        k, ratio = int(rng.integers(2, 8)), float(rng.uniform(0.3, 2.0))
        mask = outliers.outlier_mask(pts, k, ratio)
        np.testing.assert_array_equal(mask, oracle_mask(pts, k, ratio))
        variants = {'k - 1': oracle_mask(pts, k - 1, ratio),
                    'k + 1': oracle_mask(pts, k + 1, ratio),
                    'ddof 0': oracle_mask(pts, k, ratio, ddof=0)}
        for name, other in variants.items():
            found[name] += int((other != mask).any())


def test_remove_outliers_defaults_drop_planted_outliers():
    rng = np.random.default_rng(11)
    inliers = rng.random((2000, 3))
    far = np.array([[3.0, 0.5, 0.5], [-2.0, -2.0, 0.0], [0.5, 0.5, 9.0]])
    kept = outliers.remove_outliers(np.concatenate([inliers, far]))
    assert len(kept) >= 0.9 * len(inliers)
    assert not (kept[:, None, :] == far[None, :, :]).all(axis=2).any()
    assert kept.dtype == np.float64 and kept.shape[1] == 3


def test_remove_outliers_small_clouds_lattices_and_parameters():
    pts = np.random.default_rng(2).random((5, 3))
    np.testing.assert_array_equal(outliers.remove_outliers(pts, neighbours=5), pts)
    assert outliers.outlier_mask(pts, neighbours=4).shape == (5,)
    angles = 2.0 * np.pi * np.arange(360) / 360.0
    ring = 3.0 * np.column_stack([np.cos(angles), np.sin(angles), np.zeros(360)])
    assert outliers.outlier_mask(ring, 4, 1.0).all()       # equal scores up to rounding
    for bad in (0, -1, 2.5, True, '8', None):
        with pytest.raises(InvalidParameterError, match='neighbours'):
            outliers.outlier_mask(pts, neighbours=bad)
    for bad in (0.0, -1.0, float('nan'), float('inf'), True, 'x', None):
        with pytest.raises(InvalidParameterError, match='std_ratio'):
            outliers.remove_outliers(pts, std_ratio=bad)
    with pytest.raises(InvalidShapeError):
        outliers.remove_outliers(np.zeros((0, 3)))
    with pytest.raises(InvalidShapeError):
        outliers.remove_outliers([[0.0, 1.0, np.nan]] * 30)
