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

"""The Akl-Toussaint pre-filter keeps every hull vertex and drops blobs' interiors."""

from grasp_planner_ros.core import hull
import numpy as np
import pytest
from scipy.spatial import ConvexHull


def _rows(points):
    return {tuple(p) for p in points}


def _blob(dim, n, seed):
    return np.random.default_rng(seed).normal(size=(n, dim))


def _sphere(dim, n, seed):
    pts = _blob(dim, n, seed)
    return pts / np.linalg.norm(pts, axis=1, keepdims=True)


@pytest.mark.parametrize('dim', [2, 3])
@pytest.mark.parametrize('seed', range(3))
def test_blob_is_filtered_and_keeps_every_hull_vertex(dim, seed):
    n = 4 * hull._MIN_FILTER[dim]
    pts = _blob(dim, n, seed)
    pts -= pts.mean(axis=0)
    radius = float(np.linalg.norm(pts, axis=1).max())
    kept = hull.prefilter(pts, radius)
    assert len(kept) < 0.25 * n
    assert _rows(pts[ConvexHull(pts).vertices]) <= _rows(kept)
    vertices, measure = hull.hull_vertices(pts, radius)
    assert _rows(vertices) == _rows(pts[ConvexHull(pts).vertices])
    assert measure == pytest.approx(ConvexHull(pts).volume, rel=1e-12)


@pytest.mark.parametrize('dim', [2, 3])
def test_points_on_a_sphere_skip_the_filter(dim):
    # Every point is a hull vertex: the sample decides at once and the input comes back.
    pts = _sphere(dim, 2 * hull._MIN_FILTER[dim], 7)
    assert hull.prefilter(pts, 1.0) is pts


@pytest.mark.parametrize('dim', [2, 3])
def test_small_inputs_skip_the_filter(dim):
    pts = _blob(dim, hull._MIN_FILTER[dim] - 1, 1)
    assert hull.prefilter(pts, float(np.linalg.norm(pts, axis=1).max())) is pts


def test_flat_extremes_keep_everything():
    # Points on a line in 3-D: the extremes span no volume, so nothing is dropped.
    t = np.linspace(-1.0, 1.0, hull._MIN_FILTER[3] * 2)
    pts = np.stack([t, 2.0 * t, -t], axis=1)
    assert hull.prefilter(pts, float(np.linalg.norm(pts, axis=1).max())) is pts
