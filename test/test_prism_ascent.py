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

"""The ascent: the Morton clusters, the cluster-skipping support search and the climb."""

from grasp_planner_ros.core.prism import _ascent, ascent, boxes
from grasp_planner_ros.core.prism.choice import DEFAULT_TUNING
from grasp_planner_ros.core.prism.enumeration import procrustes_value
import numpy as np
from prism_helpers import E, hull, support_sum
import pytest


def _unit_hull(seed, count=300):
    rng = np.random.default_rng(3000 + seed)
    pts = hull(rng.normal(size=(count, 3)) * rng.uniform(0.3, 2.0, 3))
    pts = pts - 0.5 * (pts.min(axis=0) + pts.max(axis=0))
    return rng, pts / np.linalg.norm(pts, axis=1).max()


@pytest.mark.parametrize('seed', range(4))
def test_clusters_partition_the_points_within_their_radii(seed):
    _, pts = _unit_hull(seed)
    cols, order, clusters = ascent.clustered(pts)
    assert sorted(order.tolist()) == list(range(len(pts)))
    assert np.array_equal(cols, pts[order].T) and cols.flags.c_contiguous
    first, end = clusters[:, 4].astype(int), clusters[:, 5].astype(int)
    assert first[0] == 0 and end[-1] == len(pts)
    assert np.array_equal(first[1:], end[:-1])
    assert np.all(end - first <= boxes.CLUSTER) and np.all(end > first)
    for (cx, cy, cz, rho, lo, hi) in clusters:
        d = np.linalg.norm(cols.T[int(lo):int(hi)] - [cx, cy, cz], axis=1)
        assert np.all(d <= rho)


def test_clustered_single_and_repeated_points():
    # One cell: every point at the same place (the span is 0).
    cols, order, clusters = ascent.clustered(np.ones((5, 3)))
    assert np.array_equal(cols, np.ones((3, 5))) and len(clusters) == 1
    assert clusters[0, 3] >= 0.0 and tuple(clusters[0, 4:]) == (0.0, 5.0)


@pytest.mark.parametrize('seed', range(4))
def test_cluster_support_is_the_support(seed):
    rng, pts = _unit_hull(seed)
    cols, _, clusters = ascent.clustered(pts)
    for u in rng.normal(size=(200, 3)):
        u /= np.linalg.norm(u)
        got = _ascent.cluster_support_of(cols, clusters, u)
        assert got == int(np.argmax(u @ cols))


def test_cluster_support_on_ties_is_a_support():
    # A grid: axis directions have many tied supports; any of them is one.
    grid = np.array(np.meshgrid(*[np.linspace(-1.0, 1.0, 5)] * 3)).reshape(3, -1).T
    cols, _, clusters = ascent.clustered(grid)
    for u in np.vstack([np.eye(3), -np.eye(3)]):
        got = _ascent.cluster_support_of(cols, clusters, u)
        assert u @ cols[:, got] == (u @ cols).max()


def test_cluster_support_rejects_bad_clusters():
    cols = np.ascontiguousarray(np.eye(3))
    bad = np.array([[0.0, 0.0, 0.0, 1.0, 0.0, 4.0]])      # end past h
    with pytest.raises(ValueError, match='first < end <= h'):
        _ascent.cluster_support_of(cols, bad, np.array([1.0, 0.0, 0.0]))
    with pytest.raises(ValueError, match='m >= 1, 6'):
        _ascent.cluster_support_of(cols, np.empty((0, 6)), np.array([1.0, 0.0, 0.0]))


@pytest.mark.parametrize('seed', range(4))
def test_ascent_climbs_to_attained_values(seed):
    # Each start climbs (never below its start's F) to a value its triple attains and its
    # frame reaches; a start that converged has its triple as its frame's supports.
    _, pts = _unit_hull(seed)
    cols, _, clusters = ascent.clustered(pts)
    starts = boxes.root_boxes()[1][::17].copy()
    frames = starts.copy()
    values = np.empty(len(frames))
    triples = np.empty((len(frames), 3), dtype=np.int64)
    _ascent.ascent(cols, clusters, frames, DEFAULT_TUNING.ascent_iters, values, triples)
    local = cols.T
    converged = 0
    for start, frame, value, triple in zip(starts, frames, values, triples):
        assert value >= support_sum(local, start) * (1 - 1e-12)
        assert float(procrustes_value(*local[triple])) == pytest.approx(value, rel=1e-14)
        assert np.allclose(frame.T @ frame, np.eye(3), atol=1e-12)
        assert support_sum(local, frame) >= value * (1 - 1e-12)
        supports = (local @ (frame @ E.T)).argmax(axis=0)
        if np.array_equal(supports, triple):
            converged += 1
            assert support_sum(local, frame) == pytest.approx(value, rel=1e-12)
    assert converged >= len(frames) // 2


def test_ascend_starts_from_root_centres():
    _, pts = _unit_hull(0, count=2000)
    cols, _, clusters = ascent.clustered(pts)
    frames, values, triples = ascent.ascend(cols, clusters)
    assert len(values) >= DEFAULT_TUNING.ascent_min_starts
    assert len(frames) == len(values) == len(triples)
    for value, triple in zip(values, triples):
        assert float(procrustes_value(*cols.T[triple])) == pytest.approx(value, rel=1e-14)
