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

"""The band search: exact on any hull when forced, its index, its runs and its prediction."""

import math

from grasp_planner_ros.core.prism import _band, band, solver
from grasp_planner_ros.core.prism.choice import DEFAULT_TUNING
from grasp_planner_ros.core.prism.enumeration import (enumerate_triples, prism_enumeration,
                                                      procrustes_value)
from grasp_planner_ros.core.tolerances import (REL_BOUND_ROUNDING, REL_DIRECTION_ROUNDING,
                                               REL_EXACT, REL_SHARP_S2, SHARP_SLACK_FACTOR)
import numpy as np
from prism_helpers import (assert_attained, check_solution, enumerated_side, FORCE_BAND,
                           FORCE_PRUNED, forced, HUGE, hull, random_polytope, solve_forced,
                           unit_local)
import pytest
from scipy.spatial.transform import Rotation
import trimesh


@pytest.mark.parametrize('seed', range(0, 240, 3))
@pytest.mark.parametrize('threads', [1, 2])
def test_band_search_matches_enumeration(seed, threads):
    # The band search is exact on any hull (only its speed needs a round one): forced on
    # the random polytopes, from four vertices up, it must finish and match the oracle.
    pts = random_polytope(seed)
    expected = prism_enumeration(pts)[0]
    side, upper, triple, search = solve_forced(pts, FORCE_BAND, threads=threads)
    assert search == 'band'
    assert side == pytest.approx(expected, rel=REL_EXACT)
    assert upper == side
    assert_attained(pts, triple, side)


def _cospherical(name):
    rng = np.random.default_rng(len(name))
    if name == 'sphere':
        pts = rng.normal(size=(300, 3))
    elif name == 'cap':          # within 60 degrees of the north pole: a poorly spread fit
        pts = rng.normal(size=(300, 3))
        pts /= np.linalg.norm(pts, axis=1, keepdims=True)
        pts = pts[pts[:, 2] > 0.5]
    elif name == 'octahedron':   # vertices on the poles
        pts = np.vstack([np.eye(3), -np.eye(3)])
    elif name == 'cube':
        pts = np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).reshape(3, -1).T.astype(float)
    elif name == 'uv_sphere':    # rings of equal z, both poles
        pts = np.unique(np.asarray(trimesh.creation.uv_sphere(count=[12, 12]).vertices)
                        .round(12), axis=0)
    elif name == 'icosphere':
        pts = np.asarray(trimesh.creation.icosphere(subdivisions=2).vertices)
    elif name == 'noisy':        # radii within 1 %
        pts = rng.normal(size=(300, 3))
        pts /= np.linalg.norm(pts, axis=1, keepdims=True)
        pts *= 1.0 + 0.01 * rng.random((len(pts), 1))
    pts = pts / np.linalg.norm(pts, axis=1, keepdims=True) if name != 'noisy' else pts
    return hull(pts @ Rotation.random(random_state=len(name)).as_matrix().T + 0.3)


@pytest.mark.parametrize('name', ['sphere', 'cap', 'octahedron', 'cube', 'uv_sphere',
                                  'icosphere', 'noisy'])
def test_band_search_on_round_hulls(name):
    # Points on (or within 1 % of) a sphere, its poles, rings of equal height and a cap: the
    # band search agrees with the oracle, and takes the round hulls of many vertices by
    # default.
    pts = _cospherical(name)
    expected = enumerated_side(pts)
    for threads in (1, 2):
        side, upper, _, search = solve_forced(pts, FORCE_BAND, threads=threads)
        assert search == 'band' and upper == side
        assert side == pytest.approx(expected, rel=REL_EXACT)
    sol = solver.max_circumscribing_prism(pts)
    assert sol.outer_side == pytest.approx(expected, rel=REL_EXACT)
    check_solution(pts, sol)
    if name in ('sphere', 'noisy'):
        rng = np.random.default_rng(4)
        many = rng.normal(size=(3000, 3))
        many /= np.linalg.norm(many, axis=1, keepdims=True)
        if name == 'noisy':
            many *= 1.0 + 0.01 * rng.random((len(many), 1))
        many = hull(many)
        assert len(many) > 1000
        got = solver.max_circumscribing_prism(many)
        assert got.search == 'band'
        side, _, _, search = solve_forced(many, FORCE_PRUNED, threads=2)
        assert search == 'pruned'
        assert got.outer_side == pytest.approx(side, rel=REL_EXACT)


@pytest.mark.parametrize('curvature_radius', [1e2, 1e4, 1e6])
def test_band_search_needs_a_centre_near_the_points(curvature_radius):
    # About a far centre every point set looks round (radii D +- 1 for points within 1):
    # a shallow spherical cap must not take the band search, and stays exact.
    rng = np.random.default_rng(12)
    d = rng.normal(size=(300, 3)) * [1 / curvature_radius, 1 / curvature_radius, 0]
    d[:, 2] = 1.0
    pts = hull(d / np.linalg.norm(d, axis=1, keepdims=True) * curvature_radius)
    unit, _ = unit_local(pts)
    cols = np.ascontiguousarray(unit.T)
    sqn = np.einsum('ij,ij->j', cols, cols)
    centre = band.sphere_centre(cols, sqn)
    assert np.linalg.norm(centre) > DEFAULT_TUNING.band_max_centre
    assert band.least_work(cols, sqn, 0.0, DEFAULT_TUNING) is None
    sol = solver.max_circumscribing_prism(pts)
    assert sol.search != 'band'
    assert sol.outer_side == pytest.approx(enumerated_side(pts), rel=REL_EXACT)


def test_sphere_centre_and_least_work():
    rng = np.random.default_rng(3)
    pts = rng.normal(size=(500, 3))
    pts = 0.8 * pts / np.linalg.norm(pts, axis=1, keepdims=True) + [0.1, -0.05, 0.15]
    cols = np.ascontiguousarray(pts.T)
    sqn = np.einsum('ij,ij->j', cols, cols)
    # Exact for points on a sphere.
    assert np.allclose(band.sphere_centre(cols, sqn), [0.1, -0.05, 0.15], atol=1e-12)
    centre, least = band.least_work(cols, sqn, 2.0, DEFAULT_TUNING)
    assert np.allclose(centre, [0.1, -0.05, 0.15], atol=1e-12)
    # The pairs to test: at most half of all, fewer from a higher lower bound (the band
    # narrows).
    _, less = band.least_work(cols, sqn, 2.07, DEFAULT_TUNING)
    assert 0.0 < less < least <= 0.5 * len(pts) ** 2
    # Not round: a needle's radii about its fit are far from equal.
    needle = np.ascontiguousarray((pts * (1.0, 0.1, 0.1)).T)
    assert band.least_work(needle, np.einsum('ij,ij->j', needle, needle), 0.0,
                           DEFAULT_TUNING) is None
    # Singular normal equations: every point the same.
    same = np.ascontiguousarray(np.tile([[0.5], [0.0], [0.0]], 4))
    assert band.sphere_centre(same, np.einsum('ij,ij->j', same, same)) is None


@pytest.mark.parametrize('seed', range(4))
def test_band_search_hands_over_when_out_of_work(seed):
    # Out of work at once (a budget of h units), the band search's best seeds the boxes:
    # still exact.
    rng = np.random.default_rng(50 + seed)
    pts = rng.normal(size=(400, 3))
    pts = hull(pts / np.linalg.norm(pts, axis=1, keepdims=True))
    tuning = forced(pruned_predicted=-1.0, pruned_round_predicted=-1.0, band_round=0.0,
                    band_work_per_vertex=HUGE, overrun=1.0 / HUGE)
    side, upper, _, search = solve_forced(pts, tuning)
    assert search == 'boxes'
    assert side == pytest.approx(enumerated_side(pts), rel=REL_EXACT)
    assert upper - side <= REL_EXACT * side


def _band_setup(seed, count=400):
    rng = np.random.default_rng(seed)
    pts = rng.normal(size=(count, 3))
    pts /= np.linalg.norm(pts, axis=1, keepdims=True)
    pts *= 1.0 + 0.002 * rng.random((count, 1))
    cols = np.ascontiguousarray(pts.T)
    centre = band.sphere_centre(cols, np.einsum('ij,ij->j', cols, cols))
    index, order = band.direction_index(cols, centre, DEFAULT_TUNING.band_rows_per_root)
    return pts, cols, centre, index, order


@pytest.mark.parametrize('seed', range(4))
def test_band_index_rows_and_longitude_table(seed):
    pts, cols, centre, index, order = _band_setup(seed)
    shifted, radii, rows, start, zlim, bins = index
    phi = np.arctan2(shifted[1], shifted[0])
    assert sorted(order) == list(range(len(pts)))
    assert np.array_equal(shifted, cols[:, order] - centre[:, None])
    assert np.allclose(radii, np.linalg.norm(shifted, axis=0), rtol=1e-15)
    z = shifted[2] / radii
    nrows = len(start) - 1
    assert nrows == max(1, round(DEFAULT_TUNING.band_rows_per_root * np.sqrt(len(pts))))
    # Rows of equal height, from z = 1 down, each sorted by longitude.
    assert np.array_equal(rows, np.minimum(((1 - z) * nrows / 2).astype(int), nrows - 1))
    assert np.all(np.diff(rows) >= 0)
    for q in range(nrows):
        run = slice(start[q], start[q + 1])
        assert np.all(rows[run] == q) and np.all(np.diff(phi[run]) >= 0)
        if start[q + 1] > start[q]:
            assert zlim[0, q] == z[run].min() and zlim[1, q] == z[run].max()
            assert np.allclose(zlim[2:, q], 1 / np.sqrt(1 - zlim[:2, q] ** 2), rtol=1e-15)
        nb = bins.shape[1] - 1
        for b in range(nb + 1):
            edge = -np.pi + 2 * np.pi * b / nb if b < nb else np.inf
            assert bins[q, b] == start[q] + np.count_nonzero(phi[run] < edge)


@pytest.mark.parametrize('seed', range(6))
def test_band_runs_hold_every_direction_of_the_band(seed):
    # The rows' longitude runs must be conservative: every vertex whose direction d has
    # c_lo <= u.d <= c_hi lies in one of them (bands of all widths, caps, the poles).
    pts, cols, centre, index, order = _band_setup(seed, count=2000)
    shifted, radii, rows, start, zlim, bins = index
    dirs = shifted / radii
    rng = np.random.default_rng(seed)
    out = np.empty((4, 2), dtype=np.int64)
    queries = [(np.array([0.0, 0.0, 1.0]), -0.6, -0.4), (np.array([0.0, 0.0, -1.0]), 0.9, 2.0)]
    for _ in range(60):
        u = rng.normal(size=3)
        u /= np.linalg.norm(u)
        width = 10.0 ** rng.uniform(-6, 0)
        if rng.random() < 0.5:
            c_lo, c_hi = -0.5 - width, -0.5 + width
        else:
            c_lo, c_hi = 1.0 - width, 2.0
        queries.append((u, c_lo, c_hi))
    for u, c_lo, c_hi in queries:
        cos = u @ dirs
        for q in range(len(start) - 1):
            lo, hi = start[q], start[q + 1]
            if lo == hi:
                continue
            n = _band.band_runs(bins, zlim, q, lo, hi, u, c_lo, c_hi, 1e-9, out)
            inside = np.zeros(hi - lo, dtype=bool)
            for e in range(n):
                assert lo <= out[e, 0] <= out[e, 1] <= hi
                inside[out[e, 0] - lo:out[e, 1] - lo] = True
            wanted = (cos[lo:hi] >= c_lo) & (cos[lo:hi] <= c_hi)
            assert np.all(inside[wanted])


def _search(index, best, found, budget=math.inf, first=0, step=1):
    return _band.band_search(*index, best, found, REL_BOUND_ROUNDING, REL_DIRECTION_ROUNDING,
                             budget, first, step, SHARP_SLACK_FACTOR, REL_SHARP_S2)


def _work(index, best, found, samples, limit=math.inf):
    return _band.band_work(*index, best, found, REL_BOUND_ROUNDING, REL_DIRECTION_ROUNDING,
                           samples, limit, SHARP_SLACK_FACTOR, REL_SHARP_S2)


@pytest.mark.parametrize('seed', range(4))
def test_band_work_prediction_is_exact_when_every_vertex_is_sampled(seed):
    # From the optimum as lower bound the search raises nothing, so its work is what the
    # predictor counts when it samples every vertex.
    pts, cols, centre, index, order = _band_setup(seed)
    best = enumerate_triples(pts - centre)[0]
    found = np.full(3, -1, dtype=np.int64)
    value, stop, work = _search(index, best, found)
    assert stop == -1 and value == best and found[0] == -1
    predicted, raised = _work(index, best, found, len(pts))
    assert raised == best
    assert predicted == pytest.approx(work, rel=1e-12)
    # From below the optimum the search finds it, in one share or in two.
    low = best * (1 - 1e-2)
    found[:] = -1
    assert _search(index, low, found)[0] == pytest.approx(best, rel=1e-14)
    assert float(procrustes_value(*index[0][:, found].T)) == pytest.approx(best, rel=1e-12)
    shares = [_search(index, low, np.full(3, -1, np.int64), first=t, step=2) for t in (0, 1)]
    assert all(s[1] == -1 for s in shares)
    assert max(s[0] for s in shares) == pytest.approx(best, rel=1e-14)
    # From a lower bound below the optimum the sample's own search raises it to a value a
    # triple attains.
    found[:] = -1
    _, raised = _work(index, low, found, 32)
    assert low < raised <= best * (1 + 1e-12)
    assert float(procrustes_value(*index[0][:, found].T)) == pytest.approx(raised, rel=1e-12)
    assert work > 0
    # A budget stops it part way, at a vertex it did not search.
    value, stop, part = _search(index, best, found, budget=0.5 * work)
    assert 0 < stop < len(pts) and part < work
    # A limit stops the prediction as soon as it is implied: it then exceeds the limit.
    early, _ = _work(index, best, np.full(3, -1, np.int64), len(pts), limit=0.1 * work)
    assert early > 0.1 * work


def test_band_plan_and_run():
    # The plan's sample raises the lower bound to an attained triple; the run, shared out
    # to two threads, completes at the optimum.
    pts, cols, centre, _, _ = _band_setup(7, count=800)
    cols = np.ascontiguousarray(cols)
    expected = enumerate_triples(pts)[0]
    the_plan = band.plan(cols, centre, 0.9 * expected, math.inf, DEFAULT_TUNING)
    assert 0.9 * expected < the_plan.best <= expected * (1 + 1e-12)
    assert the_plan.triple is not None
    assert float(procrustes_value(*pts[the_plan.triple])) == pytest.approx(the_plan.best,
                                                                           rel=1e-12)
    assert the_plan.predicted > 0.0
    value, triple, complete = band.run(the_plan, the_plan.best, 2, math.inf)
    assert complete
    best = value if triple is not None else the_plan.best
    assert best == pytest.approx(expected, rel=1e-12)
    # Out of budget: not complete.
    assert not band.run(the_plan, 0.9 * expected, 2, 1.0)[2]
