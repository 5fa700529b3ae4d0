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

"""The pruned enumeration: exact when forced, its origin, its bounds and its prediction."""

import math

from grasp_planner_ros.core.prism import _ascent, _closed_forms, _pruned, ascent, boxes, pruned
from grasp_planner_ros.core.prism.choice import DEFAULT_TUNING
from grasp_planner_ros.core.prism.enumeration import (enumerate_triples, prism_enumeration,
                                                      procrustes_value)
from grasp_planner_ros.core.tolerances import (REL_BOUND_ROUNDING, REL_EXACT, REL_SHARP_S2,
                                               SHARP_SLACK_FACTOR)
import numpy as np
from prism_helpers import (assert_attained, E, FORCE_PRUNED, hull, pruned_with_budget,
                           random_polytope, solve_forced)
import pytest

#: The pruned enumeration, its first rows in this thread only up to no work at all.
FORCE_PRUNED_SHARED = pruned_with_budget(math.inf, pruned_serial_work=0.0)
#: The pruned enumeration out of work at once: it hands its best to the boxes.
HANDOVER = pruned_with_budget(0.0, pruned_serial_work=0.0)


@pytest.mark.parametrize('seed', range(0, 240, 2))
@pytest.mark.parametrize('threads', [1, 2])
def test_forced_pruned_enumeration_matches_enumeration(seed, threads):
    # Small hulls take the outright enumeration in the public function: force the pruned
    # one, in one thread and shared out to two from its first row.
    pts = random_polytope(seed)
    expected = prism_enumeration(pts)[0]
    for tuning in (FORCE_PRUNED, FORCE_PRUNED_SHARED):
        side, upper, triple, search = solve_forced(pts, tuning, threads=threads)
        assert search == 'pruned'
        assert side == pytest.approx(expected, rel=REL_EXACT)
        assert upper == side
        assert_attained(pts, triple, side)


@pytest.mark.parametrize('seed', range(3, 240, 8))
@pytest.mark.parametrize('threads', [1, 2])
def test_pruned_enumeration_hands_over_to_the_boxes(seed, threads):
    # Out of work after its first row, the pruned enumeration's best seeds the boxes.
    pts = random_polytope(seed)
    expected = prism_enumeration(pts)[0]
    side, upper, triple, search = solve_forced(pts, HANDOVER, threads=threads)
    assert search == 'boxes'
    assert side == pytest.approx(expected, rel=REL_EXACT)
    assert side <= upper <= side * (1 + REL_EXACT)


def _meeting_point(cols, triple, frame):
    """Least-squares meeting point of a triple's face-normal lines (v_k along u_k = R e_k)."""
    u = (frame @ E.T).T
    v = cols[:, triple].T
    projections = np.eye(3)[None] - u[:, :, None] * u[:, None, :]
    return np.linalg.solve(projections.sum(axis=0), np.einsum('kij,kj->i', projections, v))


@pytest.mark.parametrize('seed', range(6))
def test_pruning_origin_is_the_candidate_leaving_fewest_pairs(seed):
    # The compiled choice against numpy: the centroid and the meeting points of the best
    # distinct ascent triples, each scored by the pairs its radii leave.
    pts = random_polytope(3 * seed + 1)
    pts = (pts - pts.mean(axis=0)) / np.linalg.norm(pts - pts.mean(axis=0), axis=1).max()
    cols, _, clusters = ascent.clustered(pts)
    frames = boxes.root_boxes()[1][::23].copy()
    values, triples = np.empty(len(frames)), np.empty((len(frames), 3), dtype=np.int64)
    _ascent.ascent(cols, clusters, frames, DEFAULT_TUNING.ascent_iters, values, triples)
    count = DEFAULT_TUNING.origin_triples
    candidates, seen = [cols.mean(axis=1)], set()
    for r in np.argsort(-values, kind='stable'):
        key = tuple(sorted(triples[r]))
        if key not in seen and len(candidates) <= count:
            seen.add(key)
            candidates.append(_meeting_point(cols, triples[r], frames[r]))

    def pairs(origin):
        radii = np.sort(np.linalg.norm(cols.T - origin, axis=1))[::-1]
        i, j = np.triu_indices(len(radii))
        return int(np.count_nonzero(radii[i] + 2 * radii[j] >= values.max()))

    radii = np.empty(cols.shape[1])
    origin, got = _pruned.pruning_origin(cols, frames, values, triples, count, radii)
    expected = [pairs(c) for c in candidates]
    assert got == min(expected)
    assert min(np.linalg.norm(origin - c) for c in candidates) < 1e-12
    assert expected[int(np.argmin([np.linalg.norm(origin - c) for c in candidates]))] == got
    assert np.allclose(radii, np.linalg.norm(cols.T - origin, axis=1), atol=1e-14)


@pytest.mark.parametrize('seed', range(10))
def test_pair_count_matches_brute_force(seed):
    rng = np.random.default_rng(seed)
    radii = -np.sort(-rng.uniform(0.0, 1.0, rng.integers(1, 60)))
    best = rng.uniform(0.0, 3.0)
    i, j = np.triu_indices(len(radii))
    expected = int(np.count_nonzero(radii[i] + 2.0 * radii[j] >= best))
    assert _pruned.pair_count(radii, best) == expected
    assert _pruned.pair_count(np.empty(0), best) == 0


def _sorted_about_centroid(pts):
    cols = np.ascontiguousarray(pts.T)
    origin = cols.mean(axis=1)
    radii = np.linalg.norm(cols.T - origin, axis=1)
    order = np.argsort(-radii, kind='stable')
    return np.ascontiguousarray(cols[:, order] - origin[:, None]), np.ascontiguousarray(
        radii[order])


def _enumerate(cols, radii, best, found, budget=math.inf, first=0, step=1):
    h = cols.shape[1]
    return _pruned.enumerate_pruned(cols, radii, best, found, REL_BOUND_ROUNDING, budget,
                                    np.empty(h), np.empty((5, h)), first, step,
                                    SHARP_SLACK_FACTOR, REL_SHARP_S2)


@pytest.mark.parametrize('shape', ['sphere', 'needle', 'lumpy'])
def test_predicted_work_of_the_pruned_enumeration(shape):
    # With the optimum as its lower bound (so that it cannot change), the enumeration's work
    # is what the prediction gives: exactly when every pair is sampled, and within the
    # sampling error from 256 of them.
    rng = np.random.default_rng(len(shape))
    pts = rng.normal(size=(400, 3))
    pts /= np.linalg.norm(pts, axis=1, keepdims=True)
    if shape == 'needle':
        pts *= (1.0, 0.2, 0.2)
    elif shape == 'lumpy':
        pts *= (1.0, 0.7, 0.5) * (1.0 + 0.01 * rng.normal(size=(400, 1)))
    cols, radii = _sorted_about_centroid(hull(pts))
    h = cols.shape[1]
    best, stop, _ = _enumerate(cols, radii, 0.0, np.zeros(3, np.int64))
    assert stop == -1
    assert best == pytest.approx(enumerate_triples(cols.T)[0], rel=1e-12)
    found = np.full(3, -1, np.int64)
    again, _, work = _enumerate(cols, radii, best, found)
    assert again == best and found[0] == -1
    pairs = _pruned.pair_count(radii, best / (1.0 + REL_BOUND_ROUNDING))
    assert pairs > 256

    def predicted(samples):
        return _pruned.pruned_work(cols, radii, best, REL_BOUND_ROUNDING, samples, np.empty(h),
                                   np.empty((5, 1)), SHARP_SLACK_FACTOR, REL_SHARP_S2)

    assert predicted(pairs) == pytest.approx(work, rel=1e-6)
    assert 0.7 * work <= predicted(256) <= 1.4 * work
    # Nothing passes the radius test above the largest possible value: no work at all.
    assert predicted(256) > 0.0 and _pruned.pruned_work(
        cols, radii, 3.1 * radii[0], REL_BOUND_ROUNDING, 256, np.empty(h), np.empty((5, 1)),
        SHARP_SLACK_FACTOR, REL_SHARP_S2) == 0.0


def test_budget_stops_the_rows_and_rows_can_be_shared():
    # A budget stops it at a row it did not search; rows dealt out in turn to two shares
    # (first 0 and 1, step 2) together find the optimum.
    rng = np.random.default_rng(9)
    pts = rng.normal(size=(300, 3))
    cols, radii = _sorted_about_centroid(hull(pts / np.linalg.norm(pts, axis=1)[:, None]))
    best, stop, work = _enumerate(cols, radii, 0.0, np.zeros(3, np.int64))
    assert stop == -1
    floor = 0.9 * best
    _, stop, part = _enumerate(cols, radii, floor, np.full(3, -1, np.int64),
                               budget=0.2 * work)
    assert 0 < stop < cols.shape[1] and part < work
    shares = [_enumerate(cols, radii, floor, np.full(3, -1, np.int64), first=t, step=2)
              for t in (0, 1)]
    assert all(s[1] == -1 for s in shares)
    assert max(s[0] for s in shares) == best


@pytest.mark.parametrize('seed', range(5))
def test_pair_rows_and_second_order_third_vertex_bound(seed):
    # The compiled rows hold the pair terms of every pair, and the pruned enumeration's
    # bound P(i, j, k) <= P2 - s2 + |s2 + r_k exp(i alpha_k)| holds for every third vertex
    # (it is tight for some: the test would fail on a bound that is too small anywhere).
    rng = np.random.default_rng(seed)
    pts = rng.normal(size=(60, 3)) * rng.uniform(0.3, 2.0, 3)
    cols = np.ascontiguousarray(pts.T)
    for i in range(0, 60, 7):
        out = np.empty((5, 60))
        _pruned.pair_rows(cols[0], cols[1], cols[2], i, 0, 60, out)
        ratios = []
        for j in range(60):
            terms = _closed_forms.pair_terms_of(*pts[i], *pts[j])
            assert np.array_equal(out[:, j], terms)
            p2, s2 = terms[:2]
            if s2 < 1e-3 * p2:
                continue
            value = procrustes_value(pts[i], pts[j], pts)
            radius = np.linalg.norm(pts, axis=1)
            along = pts @ out[2:, j]
            bound = p2 - s2 + np.sqrt(s2 ** 2 + radius ** 2 + 2 * s2 * along)
            assert np.all(value <= bound * (1 + 1e-12))
            ratios.append((value / bound).max())
        assert max(ratios) > 0.999
    # A slice of the row: columns from 0, the pairs (i, lo..hi-1).
    part = np.empty((5, 10))
    _pruned.pair_rows(cols[0], cols[1], cols[2], 3, 20, 30, part)
    full = np.empty((5, 60))
    _pruned.pair_rows(cols[0], cols[1], cols[2], 3, 0, 60, full)
    assert np.array_equal(part, full[:, 20:30])


def test_pair_rows_rejects_bad_ranges():
    x = np.zeros(4)
    with pytest.raises(ValueError, match='pair_rows'):
        _pruned.pair_rows(x, x, x, 0, 2, 6, np.empty((5, 4)))
    with pytest.raises(ValueError, match='pair_rows'):
        _pruned.pair_rows(x, x, x, 4, 0, 1, np.empty((5, 4)))


@pytest.mark.parametrize('kind', ['sphere', 'needle'])
def test_plan_orders_by_radius_about_its_origin(kind):
    # The plan's arrays: the hull's columns by radius about the origin, and its roundness.
    rng = np.random.default_rng(2)
    pts = rng.normal(size=(500, 3))
    pts /= np.linalg.norm(pts, axis=1, keepdims=True)
    if kind == 'needle':
        pts *= (1.0, 0.1, 0.1)
    pts = hull(pts)
    pts = pts / np.linalg.norm(pts, axis=1).max()
    cols, _, clusters = ascent.clustered(pts)
    climb = ascent.ascend(cols, clusters)
    the_plan = pruned.plan(cols, *climb, float(climb[1].max()), DEFAULT_TUNING)
    assert sorted(the_plan.order.tolist()) == list(range(cols.shape[1]))
    assert np.all(np.diff(the_plan.radii) <= 0.0)
    origin = cols[:, the_plan.order[0]] - the_plan.shifted[:, 0]
    assert np.allclose(the_plan.shifted, cols[:, the_plan.order] - origin[:, None], atol=1e-15)
    assert np.allclose(the_plan.radii, np.linalg.norm(the_plan.shifted, axis=0), rtol=1e-14)
    assert the_plan.is_round == (kind == 'sphere')
    assert the_plan.predicted > 0.0
    value, triple, complete = pruned.run(the_plan, float(climb[1].max()), 2, math.inf, 0.0)
    assert complete
    expected = enumerate_triples(cols.T)[0]
    best = max(value, float(climb[1].max()))
    assert best == pytest.approx(expected, rel=1e-12)
    if triple is not None:
        assert float(procrustes_value(*cols.T[triple])) == pytest.approx(value, rel=1e-14)
