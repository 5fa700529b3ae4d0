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

"""The exact 3-D prism solver against the O(h^3) enumeration, known answers and Lemma 3."""

from concurrent.futures import ThreadPoolExecutor
import math
import multiprocessing
import os
from pathlib import Path
import tracemalloc

from grasp_planner_ros.core.prism import solver as spatial
from grasp_planner_ros.core.errors import (
    DegenerateShapeError, InvalidParameterError, InvalidShapeError)
from grasp_planner_ros.core.tolerances import REL_BOUND_ROUNDING, REL_EXACT
import numpy as np
import pytest
from scipy.optimize import minimize
from scipy.spatial import ConvexHull
from scipy.spatial.transform import Rotation
import trimesh

MESH_DIR = Path(__file__).resolve().parents[1].parent / 'shared' / 'meshes'
#: Meshes small enough for the enumeration oracle inside the test time budget.
ORACLE_MESHES = ('cow', 'beetle', 'fandisk')
#: Lemma 3 residuals (coplanarity, concurrency), relative to the prism side.
LEMMA3_TOL = 1e-7
E = np.array([[np.cos(2 * np.pi * k / 3), np.sin(2 * np.pi * k / 3), 0.0] for k in range(3)])


def _hull(points):
    return points[ConvexHull(points).vertices]


def _random_polytope(seed):
    rng = np.random.default_rng(seed)
    kind = ('ball', 'sphere', 'aniso')[seed % 3]
    count = int(rng.integers(4, 81))
    if kind == 'sphere':
        pts = rng.normal(size=(count, 3))
        pts /= np.linalg.norm(pts, axis=1, keepdims=True)
    elif kind == 'ball':
        pts = rng.normal(size=(count, 3))
        pts *= (rng.random(count) ** (1 / 3) / np.linalg.norm(pts, axis=1))[:, None]
    else:
        pts = rng.normal(size=(count, 3)) * rng.uniform(0.05, 3.0, 3)
        pts = pts @ Rotation.random(random_state=seed).as_matrix().T
    return _hull(pts + rng.normal(size=3) * 0.1)


def _support_sum(points, frame):
    return (points @ (frame @ E.T)).max(axis=0).sum()


def _check_solution(points, sol):
    """Shared structural checks of a PrismSolution."""
    assert sol.upper_bound >= sol.outer_side
    assert sol.upper_bound - sol.outer_side <= REL_EXACT * sol.outer_side
    r = sol.frame
    assert np.allclose(r.T @ r, np.eye(3), atol=1e-12)
    assert np.linalg.det(r) == pytest.approx(1.0, abs=1e-12)
    assert np.allclose(sol.directions, (r @ E.T).T, atol=1e-12)
    assert np.allclose(sol.axis, r[:, 2])
    for arr in (sol.frame, sol.axis, sol.directions, sol.contact_indices):
        assert not arr.flags.writeable
    # The reported side is the support sum of the reported frame (Lemma 2) ...
    side = 2 / np.sqrt(3) * _support_sum(points, r)
    assert side == pytest.approx(sol.outer_side, rel=REL_EXACT)
    # ... and the contacts are support vertices of their faces.
    contacts = points[sol.contact_indices]
    proj = np.einsum('ki,ki->k', contacts, sol.directions)
    hmax = (points @ sol.directions.T).max(axis=0)
    scale = np.abs(points).max()
    assert np.all(hmax - proj <= 1e-9 * scale)


def _dense_max(va, vb, vc, rng, starts=24):
    """Maximise sum_k v_k.R e_k over SO(3) numerically (rotation-vector parametrisation)."""
    v = np.stack([va, vb, vc])

    def neg(x):
        return -np.einsum('ki,ki->', v, (Rotation.from_rotvec(x).as_matrix() @ E.T).T)

    best = -np.inf
    for _ in range(starts):
        res = minimize(neg, rng.uniform(-np.pi, np.pi, 3), method='BFGS',
                       options={'gtol': 1e-12})
        best = max(best, -res.fun)
    return best


@pytest.mark.parametrize('seed', range(6))
def test_closed_form_matches_dense_maximisation(seed):
    rng = np.random.default_rng(seed)
    va, vb, vc = rng.normal(size=(3, 3)) * rng.uniform(0.1, 3.0)
    closed = float(spatial.procrustes_value(va, vb, vc))
    assert closed == pytest.approx(_dense_max(va, vb, vc, rng), rel=1e-9)
    # The value depends on the unordered triple only (a mirror frame swaps two faces).
    assert float(spatial.procrustes_value(vb, va, vc)) == pytest.approx(closed, rel=1e-14)
    assert float(spatial.procrustes_value(vc, vb, va)) == pytest.approx(closed, rel=1e-14)
    # The closed-form frame attains the closed-form value.
    frame = spatial._procrustes_frames(va[None], vb[None], vc[None])[0]
    got = np.einsum('ki,ki->', np.stack([va, vb, vc]), (frame @ E.T).T)
    assert got == pytest.approx(closed, rel=1e-12)


@pytest.mark.parametrize('seed', range(240))
def test_matches_enumeration(seed):
    pts = _random_polytope(seed)
    expected, _, frame = spatial.prism_enumeration(pts)
    assert 2 / np.sqrt(3) * _support_sum(pts, frame) == pytest.approx(expected, rel=REL_EXACT)
    sol = spatial.max_circumscribing_prism(pts)
    assert sol.outer_side == pytest.approx(expected, rel=REL_EXACT)
    _check_solution(pts, sol)


#: Solver options that force the pruned enumeration whatever its predicted work.
FORCE_PRUNED = {'pruned_max': 10 ** 6, 'pruned_predicted': math.inf, 'pruned_work': math.inf,
                'band_round': math.inf}
#: The branch and bound alone (no pruned enumeration, no band search).
FORCE_BOXES = {'pruned_max': 3, 'band_round': math.inf}
#: The band search on any hull (its roundness and centre tests, work limit and rival lifted).
FORCE_BAND = {'band_round': 0.0, 'band_per_vertex': math.inf, 'pruned_max': 0,
              'band_centre': math.inf}


@pytest.mark.parametrize('seed', range(0, 240, 2))
@pytest.mark.parametrize('path', ['branch_and_bound', 'pruned_enumeration'])
@pytest.mark.parametrize('threads', [1, 2])
def test_solver_paths_match_enumeration(seed, path, threads):
    # Small hulls take the outright enumeration in the public function; force each of the
    # two other paths here, in one thread and shared out to two (from the first row).
    _check_forced_path(seed, path, threads)


@pytest.mark.parametrize('seed', range(3, 240, 8))
@pytest.mark.parametrize('threads', [1, 2])
def test_pruned_enumeration_hands_over_to_branch_and_bound(seed, threads):
    # Out of work at once, the pruned enumeration's best seeds the branch and bound.
    _check_forced_path(seed, 'handover', threads)


@pytest.mark.parametrize('seed', range(1, 240, 8))
def test_indexed_child_loops_match_enumeration(seed, monkeypatch):
    # Parents too large to gather are read through their indices: force that for all.
    monkeypatch.setattr(spatial, '_GATHER_MAX', 1)
    _check_forced_path(seed, 'branch_and_bound')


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
    kern = spatial._kernels()
    pts = _random_polytope(3 * seed + 1)
    pts = (pts - pts.mean(axis=0)) / np.linalg.norm(pts - pts.mean(axis=0), axis=1).max()
    cols, _, clusters = spatial._clustered(pts)
    frames = spatial._ROOT_FRAMES[::23].copy()
    values, triples = np.empty(len(frames)), np.empty((len(frames), 3), dtype=np.int64)
    kern.ascent(cols, clusters, frames, spatial._ASCENT_ITERS, values, triples)
    count = spatial._ORIGIN_TRIPLES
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

    origin, radii, got = spatial._pruning_origin(cols, frames, values, triples)
    expected = [pairs(c) for c in candidates]
    assert got == min(expected)
    assert min(np.linalg.norm(origin - c) for c in candidates) < 1e-12
    assert np.allclose(radii, np.linalg.norm(cols.T - origin, axis=1), atol=1e-14)


@pytest.mark.parametrize('seed', range(10))
def test_pair_count_matches_brute_force(seed):
    rng = np.random.default_rng(seed)
    radii = -np.sort(-rng.uniform(0.0, 1.0, rng.integers(1, 60)))
    best = rng.uniform(0.0, 3.0)
    i, j = np.triu_indices(len(radii))
    expected = int(np.count_nonzero(radii[i] + 2.0 * radii[j] >= best))
    assert spatial._kernels().pair_count(radii, best) == expected


def _sorted_about_centroid(pts):
    cols = np.ascontiguousarray(pts.T)
    origin = cols.mean(axis=1)
    radii = np.linalg.norm(cols.T - origin, axis=1)
    order = np.argsort(-radii, kind='stable')
    return np.ascontiguousarray(cols[:, order] - origin[:, None]), np.ascontiguousarray(
        radii[order])


@pytest.mark.parametrize('shape', ['sphere', 'needle', 'lumpy'])
def test_predicted_work_of_the_pruned_enumeration(shape):
    # With the optimum as its lower bound (so that it cannot change), the enumeration's work
    # is what the prediction gives: exactly when every pair is sampled, and within the
    # sampling error from 256 of them.
    kern = spatial._kernels()
    rng = np.random.default_rng(len(shape))
    pts = rng.normal(size=(400, 3))
    pts /= np.linalg.norm(pts, axis=1, keepdims=True)
    if shape == 'needle':
        pts *= (1.0, 0.2, 0.2)
    elif shape == 'lumpy':
        pts *= (1.0, 0.7, 0.5) * (1.0 + 0.01 * rng.normal(size=(400, 1)))
    cols, radii = _sorted_about_centroid(_hull(pts))
    h = cols.shape[1]

    def run(best, found):
        return kern.enumerate_pruned(cols, radii, best, found, REL_BOUND_ROUNDING, math.inf,
                                     np.empty(h), np.empty((5, h)), 0, 1)

    best, stop, _ = run(0.0, np.zeros(3, np.int64))
    assert stop == -1
    found = np.full(3, -1, np.int64)
    again, _, work = run(best, found)
    assert again == best and found[0] == -1
    pairs = kern.pair_count(radii, best / (1.0 + REL_BOUND_ROUNDING))
    assert pairs > 256

    def predicted(samples):
        return kern.pruned_work(cols, radii, best, REL_BOUND_ROUNDING, samples, np.empty(h),
                                np.empty((5, 1)))

    assert predicted(pairs) == pytest.approx(work, rel=1e-6)
    assert 0.7 * work <= predicted(256) <= 1.4 * work


@pytest.mark.parametrize('seed', range(5))
def test_pair_rows_and_second_order_third_vertex_bound(seed):
    # The compiled pair quantities match an SVD, and the pruned enumeration's bound
    # P(i, j, k) <= P2 - s2 + |s2 + r_k exp(i alpha_k)| holds for every third vertex (it
    # is tight for some: the test would fail on a bound that is too small anywhere).
    kern = spatial._kernels()
    rng = np.random.default_rng(seed)
    pts = rng.normal(size=(60, 3)) * rng.uniform(0.3, 2.0, 3)
    cols = np.ascontiguousarray(pts.T)
    e = np.array([[1.0, 0.0], [-0.5, np.sqrt(3) / 2], [-0.5, -np.sqrt(3) / 2]])
    for i in range(0, 60, 7):
        out = np.empty((5, 60))
        kern._pair_rows(cols[0], cols[1], cols[2], i, 0, 60, out)
        ratios = []
        for j in range(60):
            a = np.outer(pts[i], e[0]) + np.outer(pts[j], e[1])
            u, sv, vt = np.linalg.svd(a, full_matrices=False)
            assert out[0, j] == pytest.approx(sv.sum(), rel=1e-12, abs=1e-14)
            assert out[1, j] == pytest.approx(sv[1], rel=1e-9, abs=1e-14)
            if sv[1] < 1e-3 * sv[0]:
                continue
            assert np.allclose(out[2:, j], (u @ vt) @ e[2], atol=1e-9)
            value = spatial.procrustes_value(pts[i], pts[j], pts)
            radius = np.linalg.norm(pts, axis=1)
            along = pts @ out[2:, j]
            bound = sv.sum() - sv[1] + np.sqrt(sv[1] ** 2 + radius ** 2 + 2 * sv[1] * along)
            assert np.all(value <= bound * (1 + 1e-12))
            ratios.append((value / bound).max())
        assert max(ratios) > 0.999


@pytest.mark.parametrize('seed', range(6))
def test_larger_hulls_every_path_matches_enumeration(seed):
    # Hulls of 150 to 260 vertices (the pruned enumeration's own range), elongated and
    # lumpy like scanned parts: both the pruned enumeration and the branch and bound agree
    # with the numpy enumeration.
    rng = np.random.default_rng(100 + seed)
    pts = rng.normal(size=(rng.integers(150, 261), 3))
    pts /= np.linalg.norm(pts, axis=1, keepdims=True)
    pts *= rng.uniform(0.3, 2.0, 3) * (1.0 + 0.05 * rng.normal(size=(len(pts), 1)))
    pts = _hull(pts @ Rotation.random(random_state=seed).as_matrix().T)
    expected = spatial.prism_enumeration(pts)[0]
    local = pts - 0.5 * (pts.min(axis=0) + pts.max(axis=0))
    radius = np.linalg.norm(local, axis=1).max()
    for forced in (FORCE_BOXES, FORCE_PRUNED, dict(FORCE_PRUNED, pruned_work=50.0),
                   dict(FORCE_PRUNED, pruned_work=3000.0, pruned_serial=1000.0)):
        for threads in (1, 2):
            value, upper, triple, _ = spatial._solve(local / radius, enum_max=3,
                                                     threads=threads, **forced)
            assert value * 2 / np.sqrt(3) * radius == pytest.approx(expected, rel=REL_EXACT)
            assert upper - value <= REL_EXACT * value


def _check_forced_path(seed, path, threads=1):
    pts = _random_polytope(seed)
    expected = spatial.prism_enumeration(pts)[0]
    local = pts - 0.5 * (pts.min(axis=0) + pts.max(axis=0))
    radius = np.linalg.norm(local, axis=1).max()
    forced = {'pruned_enumeration': FORCE_PRUNED, 'branch_and_bound': FORCE_BOXES,
              'handover': dict(FORCE_PRUNED, pruned_work=0.0)}[path]
    value, upper, triple, _ = spatial._solve(local / radius, enum_max=3, threads=threads,
                                             pruned_serial=0.0, **forced)
    scale = 2 / np.sqrt(3) * radius
    assert value * scale == pytest.approx(expected, rel=REL_EXACT)
    assert upper >= value
    assert upper - value <= REL_EXACT * value
    got = spatial.procrustes_value(*(local[triple] / radius))
    assert got == pytest.approx(value, rel=1e-12)


def test_regular_tetrahedron():
    a = 1.7
    tet = np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]], float)
    tet *= a / (2 * np.sqrt(2))          # edge length 2 sqrt 2 -> a
    sol = spatial.max_circumscribing_prism(tet)
    assert sol.outer_side == pytest.approx(2 * a, rel=REL_EXACT)
    _check_solution(tet, sol)


def test_cube():
    a = 0.3
    cube = np.array([[i, j, k] for i in (0, a) for j in (0, a) for k in (0, a)], float)
    sol = spatial.max_circumscribing_prism(cube)
    assert sol.outer_side == pytest.approx(2 * np.sqrt(2) * a, rel=REL_EXACT)
    _check_solution(cube, sol)


def test_icosphere_tends_to_circumscribed_circle():
    r = 2.5
    sphere = trimesh.creation.icosphere(subdivisions=4, radius=r)
    pts = np.asarray(sphere.vertices)
    sol = spatial.max_circumscribing_prism(pts)
    # Inscribed in the ball of radius r (upper limit 2 sqrt3 r) and containing the polytope's
    # inscribed ball (radius >= r cos of the largest edge's half angle).
    assert sol.outer_side <= 2 * np.sqrt(3) * r * (1 + REL_EXACT)
    assert sol.outer_side >= 2 * np.sqrt(3) * r * (1 - 1e-3)
    assert sol.upper_bound <= 2 * np.sqrt(3) * r * (1 + REL_EXACT)


def test_ellipsoid_against_enumeration():
    ell = trimesh.creation.icosphere(subdivisions=2).vertices * np.array([3.0, 1.5, 0.7])
    ell = np.asarray(ell) @ Rotation.from_rotvec([0.3, -0.2, 0.5]).as_matrix().T
    expected = spatial.prism_enumeration(ell)[0]
    sol = spatial.max_circumscribing_prism(ell)
    assert sol.outer_side == pytest.approx(expected, rel=REL_EXACT)
    _check_solution(ell, sol)


@pytest.mark.parametrize('seed', range(20))
def test_lemma3_at_the_optimum(seed):
    rng = np.random.default_rng(1000 + seed)
    pts = _hull(rng.normal(size=(200, 3)) * rng.uniform(0.3, 2.0, 3))
    sol = spatial.max_circumscribing_prism(pts)
    s_o = sol.outer_side
    contacts = pts[sol.contact_indices]
    # Contacts lie in one plane normal to the axis.
    heights = contacts @ sol.axis
    assert np.ptp(heights) <= LEMMA3_TOL * s_o
    # Directions are unit, normal to the axis and 120 degrees apart.
    u = sol.directions
    assert np.allclose(np.linalg.norm(u, axis=1), 1.0)
    assert np.allclose(u @ sol.axis, 0.0, atol=1e-12)
    for i in range(3):
        assert u[i] @ u[(i + 1) % 3] == pytest.approx(-0.5, abs=1e-12)
    # Lines of action (through contact i along -u_i) are concurrent: in the grip plane the
    # signed distance of a common point c to each line, (c - p_i) x u_i . axis, vanishes.
    tang = np.cross(sol.axis, u)                     # in-plane line directions
    offs = np.einsum('ki,ki->k', contacts, tang)     # line i: x . tang_i = offs_i
    c, *_ = np.linalg.lstsq(tang, offs, rcond=None)
    assert np.abs(tang @ c - offs).max() <= LEMMA3_TOL * s_o


@pytest.mark.parametrize('seed', range(5))
def test_rigid_motion_and_scale_invariance(seed):
    rng = np.random.default_rng(2000 + seed)
    pts = _hull(rng.normal(size=(120, 3)) * rng.uniform(0.3, 2.0, 3))
    base = spatial.max_circumscribing_prism(pts)
    rot = Rotation.random(random_state=seed).as_matrix()
    scale = 10.0 ** rng.uniform(-6, 6)
    moved = scale * (pts @ rot.T) + rng.normal(size=3) * 1e3 * scale
    sol = spatial.max_circumscribing_prism(moved)
    assert sol.outer_side == pytest.approx(scale * base.outer_side, rel=REL_EXACT)
    assert sol.upper_bound - sol.outer_side <= REL_EXACT * sol.outer_side


@pytest.mark.parametrize('shape', ['flat', 'needle', 'duplicates', 'tiny'])
def test_degenerate_but_valid(shape):
    rng = np.random.default_rng(7)
    pts = rng.normal(size=(60, 3))
    if shape == 'flat':
        pts[:, 2] *= 1e-5
    elif shape == 'needle':
        pts[:, 1:] *= 1e-4
    elif shape == 'duplicates':
        pts = np.concatenate([pts, pts[:30], pts[:5]])
    else:
        pts *= 1e-9
    hull = pts if shape == 'duplicates' else _hull(pts)
    sol = spatial.max_circumscribing_prism(hull)
    assert np.isfinite(sol.outer_side) and np.isfinite(sol.upper_bound)
    assert np.all(np.isfinite(sol.frame))
    expected = spatial.prism_enumeration(hull)[0]
    assert sol.outer_side == pytest.approx(expected, rel=REL_EXACT)
    _check_solution(hull, sol)


def test_bad_inputs_raise():
    with pytest.raises(DegenerateShapeError):
        spatial.max_circumscribing_prism(np.eye(3))
    square = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], float)
    with pytest.raises(DegenerateShapeError):
        spatial.max_circumscribing_prism(square)
    with pytest.raises(DegenerateShapeError):
        spatial.max_circumscribing_prism(np.ones((5, 3)))
    with pytest.raises(InvalidShapeError):
        spatial.max_circumscribing_prism(np.full((5, 3), np.nan))
    with pytest.raises(InvalidShapeError):
        spatial.max_circumscribing_prism(np.zeros((5, 2)))


def _mesh_hulls():
    if not MESH_DIR.is_dir():
        return []
    return sorted(MESH_DIR.glob('*.obj'))


@pytest.mark.parametrize('path', _mesh_hulls() or [None], ids=lambda p: p and p.stem)
def test_real_meshes(path):
    if path is None:
        pytest.skip(f'no meshes at {MESH_DIR}')
    mesh = trimesh.load(path, force='mesh')
    pts = np.asarray(mesh.vertices, dtype=float)
    pts = _hull(pts - pts.mean(axis=0))
    sol = spatial.max_circumscribing_prism(pts)
    _check_solution(pts, sol)
    if path.stem in ORACLE_MESHES:
        assert sol.outer_side == pytest.approx(spatial.prism_enumeration(pts)[0], rel=REL_EXACT)


def _unit_clustered(seed, count=300):
    rng = np.random.default_rng(3000 + seed)
    pts = _hull(rng.normal(size=(count, 3)) * rng.uniform(0.3, 2.0, 3))
    pts = pts - 0.5 * (pts.min(axis=0) + pts.max(axis=0))
    pts /= np.linalg.norm(pts, axis=1).max()
    cols, order, clusters = spatial._clustered(pts)
    assert np.array_equal(cols, pts[order].T)
    return rng, np.ascontiguousarray(pts[order]), clusters


def _in_box(rng, centre, half, count):
    """Rotations drawn from the axis-angle box of the given centre and half-width."""
    return [Rotation.from_rotvec(centre + rng.uniform(-1.0, 1.0, 3) * half).as_matrix()
            for _ in range(count)]


@pytest.mark.parametrize('seed', range(4))
def test_clusters_partition_the_points_within_their_radii(seed):
    _, pts, clusters = _unit_clustered(seed)
    first, end = clusters[:, 4].astype(int), clusters[:, 5].astype(int)
    assert first[0] == 0 and end[-1] == len(pts)
    assert np.array_equal(first[1:], end[:-1])
    for (cx, cy, cz, rho, lo, hi) in clusters:
        d = np.linalg.norm(pts[int(lo):int(hi)] - [cx, cy, cz], axis=1)
        assert np.all(d <= rho)


@pytest.mark.parametrize('seed', range(4))
def test_box_bounds_and_inherited_candidates(seed):
    # Over random axis-angle boxes, the root bound (all three of its stages) and a child's
    # bound from the inherited lists cover F, and the lists hold every support.
    kern = spatial._kernels()
    rng, pts, clusters = _unit_clustered(seed)
    h = len(pts)
    cols, sqn = np.ascontiguousarray(pts.T), np.einsum('ij,ij->i', pts, pts)
    ibuf, work = np.empty(h, dtype=np.int32), np.empty((3, h))
    flags, tmp = np.empty(h + 3 * len(clusters), dtype=bool), np.empty((6, 4))
    cnt, sup = np.empty(3, dtype=np.int64), np.empty(3, dtype=np.int64)
    half = rng.uniform(0.02, 0.2)
    for centre in rng.uniform(-2.5, 2.5, size=(6, 3)):
        frame = Rotation.from_rotvec(centre).as_matrix()
        radius = np.sqrt(3) * half
        pool = np.empty(40 * h, dtype=np.int32)
        rough = kern.evaluate_root(cols, sqn, ibuf, clusters, frame, radius, 1e-12, np.inf,
                                   True, pool, work, flags, cnt, sup, tmp)
        # A floor at the first bound stops in the second stage (before any list is built),
        # and without lists the second stage's exact bound is returned.
        mid = kern.evaluate_root(cols, sqn, ibuf, clusters, frame, radius, 1e-12, rough,
                                 True, pool, work, flags, cnt, sup, tmp)
        nolists = kern.evaluate_root(cols, sqn, ibuf, clusters, frame, radius, 1e-12, -np.inf,
                                     False, pool, work, flags, cnt, sup, tmp)
        exact = kern.evaluate_root(cols, sqn, ibuf, clusters, frame, radius, 1e-12, -np.inf,
                                   True, pool, work, flags, cnt, sup, tmp)
        assert exact <= rough * (1 + 1e-12)
        assert nolists == pytest.approx(exact, rel=1e-12)
        assert exact * (1 - 1e-12) <= mid <= rough
        offs = np.array([0, cnt[0], cnt[0] + cnt[1]])
        lists = [pool[o:o + c].copy() for o, c in zip(offs, cnt)]
        child = centre + 0.5 * half * rng.choice([-1.0, 1.0], 3)
        cframe = Rotation.from_rotvec(child).as_matrix()
        ccnt = np.empty(3, dtype=np.int64)
        cb = kern.evaluate_box(cols, sqn, cframe, radius / 2, 1e-12, -np.inf, pool, offs,
                               cnt.copy(),
                               pool, int(cnt.sum()), work, flags, ccnt, sup, tmp)
        start = int(cnt.sum())
        clists, at = [], start
        for k in range(3):
            clists.append(pool[at:at + ccnt[k]].copy())
            at += ccnt[k]
        # The gathered (contiguous) evaluation gives the same bound and the same lists.
        gbuf, caps, gcnt = np.empty((4, start)), np.empty(h), np.empty(3, dtype=np.int64)
        kern._gather(cols, sqn, pool, 0, start, gbuf)
        gpool = pool[:start].copy()
        gpool = np.concatenate([gpool, np.empty(40 * h, dtype=np.int32)])
        gb = kern.evaluate_box_g(cols, sqn, gbuf, cframe, radius / 2, 1e-12, -np.inf, gpool,
                                 offs, cnt.copy(), gpool, start, work, flags, caps, gcnt, sup,
                                 tmp)
        assert gb == pytest.approx(cb, rel=1e-12)
        assert np.array_equal(gcnt, ccnt)
        assert np.array_equal(gpool[start:at], pool[start:at])
        # Below a floor above the bound both return the bound at once, with no lists.
        assert kern.evaluate_box_g(cols, sqn, gbuf, cframe, radius / 2, 1e-12, 2.0 * cb + 1.0,
                                   gpool, offs, cnt.copy(), gpool, start, work, flags, caps,
                                   gcnt, sup, tmp) == pytest.approx(cb, rel=1e-12)
        assert not gcnt.any()
        for r in _in_box(rng, centre, half, 40):
            s = pts @ (r @ E.T)
            assert s.max(axis=0).sum() <= exact * (1 + 1e-12)
            for k, best in enumerate(s.argmax(axis=0)):
                assert best in lists[k]
        for r in _in_box(rng, child, half / 2, 40):
            s = pts @ (r @ E.T)
            assert s.max(axis=0).sum() <= cb * (1 + 1e-12)
            for k, best in enumerate(s.argmax(axis=0)):
                assert best in clists[k]


@pytest.mark.parametrize('seed', range(20))
def test_compiled_procrustes_frame_attains_the_closed_form(seed):
    kern = spatial._kernels()
    rng = np.random.default_rng(seed)
    pts = rng.normal(size=(3, 3))
    if seed % 4 == 1:
        pts[2] = pts[1]                         # rank-1 M: two faces on one vertex
    elif seed % 4 == 2:
        pts[:] = pts[0]                         # M = 0: every frame attains 0
    frame = np.empty((3, 3))
    value = kern.triple_frame(np.ascontiguousarray(pts.T), 0, 1, 2, frame)
    assert value == pytest.approx(float(spatial.procrustes_value(*pts)), rel=1e-12, abs=1e-15)
    assert np.allclose(frame.T @ frame, np.eye(3), atol=1e-12)
    assert np.linalg.det(frame) == pytest.approx(1.0, abs=1e-12)
    got = np.einsum('ki,ki->', pts, (frame @ E.T).T)
    assert got == pytest.approx(value, rel=1e-12, abs=1e-14)


def test_budget_stop_reports_a_valid_upper_bound():
    # Points on a sphere have many near-tied maxima: a tiny budget stops the search, and the
    # reported upper bound must still cover the enumeration's optimum.
    rng = np.random.default_rng(11)
    pts = rng.normal(size=(150, 3))
    pts /= np.linalg.norm(pts, axis=1, keepdims=True)
    exact = spatial.prism_enumeration(pts)[0]
    budget = spatial._WORK_BUDGET
    try:
        spatial._WORK_BUDGET = 1.0
        sol = spatial.max_circumscribing_prism(pts)
    finally:
        spatial._WORK_BUDGET = budget
    assert sol.outer_side <= exact * (1 + REL_EXACT)
    assert sol.upper_bound >= exact * (1 - REL_EXACT)
    assert sol.upper_bound > sol.outer_side
    full = spatial.max_circumscribing_prism(pts)
    assert full.outer_side == pytest.approx(exact, rel=REL_EXACT)
    assert full.upper_bound - full.outer_side <= REL_EXACT * full.outer_side


def test_aa_frames_match_rotation_vectors():
    rng = np.random.default_rng(7)
    r = rng.uniform(-np.pi, np.pi, (500, 3))
    r[0] = 0.0
    expected = Rotation.from_rotvec(r).as_matrix()
    assert np.allclose(spatial._aa_frames(r), expected, atol=1e-13)


def test_cached_grids_are_read_only_and_in_domain():
    for arr in (spatial._ROOT_CEN, spatial._ROOT_FRAMES):
        assert not arr.flags.writeable
    assert np.array_equal(spatial._ROOT_CEN, spatial._grid(spatial._ROOT_GRID))
    expected = Rotation.from_rotvec(np.array(spatial._ROOT_CEN)).as_matrix()
    assert np.allclose(spatial._ROOT_FRAMES, expected)


@pytest.mark.parametrize('threads', [0, -1, 1.5, True, '2', None])
def test_threads_must_be_a_positive_integer(threads):
    pts = _random_polytope(5)
    if threads is None:
        assert spatial.max_circumscribing_prism(pts, threads=threads).outer_side > 0
        return
    with pytest.raises(InvalidParameterError, match='threads must be a positive integer'):
        spatial.max_circumscribing_prism(pts, threads=threads)


def test_thread_count_gives_the_same_prism():
    # A hull past the pruned enumeration's range takes the shared-out branch and bound.
    rng = np.random.default_rng(21)
    pts = rng.normal(size=(1500, 3))
    pts *= (1.0, 0.6, 0.3) / np.linalg.norm(pts, axis=1, keepdims=True)
    hull = _hull(pts * (1.0 + 0.001 * rng.normal(size=(len(pts), 1))))
    assert len(hull) > spatial._PRUNED_MAX
    one = spatial.max_circumscribing_prism(hull, threads=1)
    for threads in (2, np.int64(2), 3):
        got = spatial.max_circumscribing_prism(hull, threads=threads)
        assert got.outer_side == pytest.approx(one.outer_side, rel=REL_EXACT)
        assert got.upper_bound - got.outer_side <= REL_EXACT * got.outer_side


def test_default_threads_follows_the_environment(monkeypatch):
    monkeypatch.setenv('GRASP_PLANNER_THREADS', '1')
    assert spatial.default_threads() == 1
    monkeypatch.setenv('GRASP_PLANNER_THREADS', '64')
    assert spatial.default_threads() == spatial.MAX_THREADS
    monkeypatch.setenv('GRASP_PLANNER_THREADS', 'lots')
    assert 1 <= spatial.default_threads() <= spatial.MAX_THREADS
    monkeypatch.delenv('GRASP_PLANNER_THREADS')
    assert 1 <= spatial.default_threads() <= min(spatial.MAX_THREADS, os.cpu_count())


@pytest.mark.parametrize('count', [130, 600, 2500])
def test_thread_bytes_is_what_a_thread_allocates(count):
    # The planner decides on threads from thread_bytes: it must track the allocations.
    rng = np.random.default_rng(count)
    pts = rng.normal(size=(count, 3))
    pts /= np.linalg.norm(pts, axis=1, keepdims=True)
    cols, _, clusters = spatial._clustered(pts)
    sqn = np.einsum('ij,ij->j', cols, cols)
    spatial._branch_and_bound(cols, sqn, clusters, 0, 2, 2.9, np.zeros(3, np.int64), 1e3)
    tracemalloc.start()
    try:
        spatial._branch_and_bound(cols, sqn, clusters, 0, 2, 2.9, np.zeros(3, np.int64), 1e3)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    expected = spatial.thread_bytes(count)
    assert expected <= peak <= expected + 4096


def _plan_in_child(hull, queue):
    queue.put(spatial.max_circumscribing_prism(hull, threads=2).outer_side)


def test_threads_work_in_a_forked_child():
    # The worker pool's threads do not survive a fork: a child must make its own, not wait
    # forever on the parent's.
    rng = np.random.default_rng(4)
    pts = rng.normal(size=(1300, 3))
    hull = pts / np.linalg.norm(pts, axis=1, keepdims=True) * (1.0, 0.7, 0.4)
    here = spatial.max_circumscribing_prism(hull, threads=2).outer_side
    ctx = multiprocessing.get_context('fork')
    queue = ctx.Queue()
    child = ctx.Process(target=_plan_in_child, args=(hull, queue))
    child.start()
    try:
        got = queue.get(timeout=120)
    finally:
        child.join(timeout=30)
        if child.is_alive():
            child.kill()
    assert child.exitcode == 0
    assert got == pytest.approx(here, rel=REL_EXACT)


@pytest.mark.parametrize('shape', ['icosphere', 'cylinder', 'capsule'])
def test_round_shapes_agree_on_every_path(shape):
    # Round shapes are where the predicted work decides between the pruned enumeration and
    # the branch and bound: the default answer matches both, forced, and is certified.
    make = {'icosphere': lambda: trimesh.creation.icosphere(subdivisions=3),
            'cylinder': lambda: trimesh.creation.cylinder(radius=1.0, height=2.0,
                                                          sections=200),
            'capsule': lambda: trimesh.creation.capsule(height=2.0, radius=0.5,
                                                        count=[16, 16])}[shape]
    pts = _hull(np.asarray(make().vertices))
    assert spatial._ENUM_MAX < len(pts) <= spatial._PRUNED_MAX
    sol = spatial.max_circumscribing_prism(pts)
    assert sol.upper_bound - sol.outer_side <= REL_EXACT * sol.outer_side
    local = pts - 0.5 * (pts.min(axis=0) + pts.max(axis=0))
    radius = np.linalg.norm(local, axis=1).max()
    for forced in (FORCE_BOXES, FORCE_PRUNED, FORCE_BAND):
        value, upper, _, search = spatial._solve(local / radius, **forced)
        assert value * 2 / np.sqrt(3) * radius == pytest.approx(sol.outer_side, rel=REL_EXACT)
        assert upper - value <= REL_EXACT * value
        assert search == {id(FORCE_BOXES): 'boxes', id(FORCE_PRUNED): 'pruned',
                          id(FORCE_BAND): 'band'}[id(forced)]


@pytest.mark.parametrize('shape', ['cylinder', 'uv_sphere'])
def test_round_meshes_are_certified_within_the_budget(shape):
    # Round meshes have near-tied maxima along their symmetries: the boxes must refine them
    # all, and the work budget must leave room for that (a 512-section cylinder needs 1.3e7
    # vertex tests, a 32 x 32 UV sphere about 2e7).  Both have all their vertices on a
    # sphere; the UV sphere's bands are narrow, so by default the band search takes it
    # (the tall cylinder's two rings would give it nearly h^2 pairs), and must agree.
    mesh = {'cylinder': lambda: trimesh.creation.cylinder(radius=0.04, height=0.12,
                                                          sections=512),
            'uv_sphere': lambda: trimesh.creation.uv_sphere(count=[32, 32])}[shape]()
    pts = _hull(np.asarray(mesh.vertices))
    assert len(pts) > spatial._PRUNED_MAX
    local = pts - 0.5 * (pts.min(axis=0) + pts.max(axis=0))
    radius = np.linalg.norm(local, axis=1).max()
    value, upper, _, search = spatial._solve(local / radius, threads=1, **FORCE_BOXES)
    assert search == 'boxes' and upper - value <= REL_EXACT * value
    sol = spatial.max_circumscribing_prism(pts)
    assert sol.search == {'cylinder': 'boxes', 'uv_sphere': 'band'}[shape]
    assert sol.upper_bound - sol.outer_side <= REL_EXACT * sol.outer_side
    assert sol.outer_side == pytest.approx(value * 2 / np.sqrt(3) * radius, rel=REL_EXACT)
    if shape == 'uv_sphere':
        # A polytope inscribed in the unit sphere: at most the sphere's 2 sqrt(3), and close.
        assert 2 * np.sqrt(3) * (1 - 1e-4) < sol.outer_side <= 2 * np.sqrt(3) * (1 + 1e-12)


def _unit_local(pts):
    local = pts - 0.5 * (pts.min(axis=0) + pts.max(axis=0))
    return local / np.linalg.norm(local, axis=1).max()


@pytest.mark.parametrize('seed', range(0, 240, 3))
@pytest.mark.parametrize('threads', [1, 2])
def test_band_search_matches_enumeration(seed, threads):
    # The band search is exact on any hull (only its speed needs a round one): forced on
    # the random polytopes, from four vertices up, it must finish and match the oracle.
    pts = _random_polytope(seed)
    expected = spatial.prism_enumeration(pts)[0]
    unit = _unit_local(pts)
    value, upper, triple, search = spatial._solve(unit, enum_max=3, threads=threads,
                                                  **FORCE_BAND)
    assert search == 'band'
    scale = 2 / np.sqrt(3) * np.linalg.norm(pts - 0.5 * (pts.min(axis=0) + pts.max(axis=0)),
                                            axis=1).max()
    assert value * scale == pytest.approx(expected, rel=REL_EXACT)
    assert upper == value
    assert spatial.procrustes_value(*unit[triple]) == pytest.approx(value, rel=1e-12)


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
    return _hull(pts @ Rotation.random(random_state=len(name)).as_matrix().T + 0.3)


@pytest.mark.parametrize('name', ['sphere', 'cap', 'octahedron', 'cube', 'uv_sphere',
                                  'icosphere', 'noisy'])
def test_band_search_on_round_hulls(name):
    # Points on (or within 1 % of) a sphere, its poles, rings of equal height and a cap: the
    # band search agrees with the oracle, and takes the round hulls of many vertices by
    # default.
    pts = _cospherical(name)
    expected = spatial.prism_enumeration(pts)[0]
    unit = _unit_local(pts)
    for threads in (1, 2):
        value, upper, _, search = spatial._solve(unit, enum_max=3, threads=threads,
                                                 **FORCE_BAND)
        assert search == 'band' and upper == value
        scale = expected / (2 / np.sqrt(3) * value)
        assert scale == pytest.approx(
            np.linalg.norm(pts - 0.5 * (pts.min(axis=0) + pts.max(axis=0)), axis=1).max(),
            rel=REL_EXACT)
    sol = spatial.max_circumscribing_prism(pts)
    assert sol.outer_side == pytest.approx(expected, rel=REL_EXACT)
    _check_solution(pts, sol)
    if name in ('sphere', 'noisy'):
        rng = np.random.default_rng(4)
        many = rng.normal(size=(3000, 3))
        many /= np.linalg.norm(many, axis=1, keepdims=True)
        if name == 'noisy':
            many *= 1.0 + 0.01 * rng.random((len(many), 1))
        many = _hull(many)
        assert len(many) > spatial._PRUNED_MAX
        got = spatial.max_circumscribing_prism(many)
        assert got.search == 'band'
        value, _, _, search = spatial._solve(_unit_local(many), **FORCE_PRUNED)
        assert search == 'pruned'
        scale = 2 / np.sqrt(3) * np.linalg.norm(
            many - 0.5 * (many.min(axis=0) + many.max(axis=0)), axis=1).max()
        assert got.outer_side == pytest.approx(value * scale, rel=REL_EXACT)


@pytest.mark.parametrize('curvature_radius', [1e2, 1e4, 1e6])
def test_band_search_needs_a_centre_near_the_points(curvature_radius):
    # About a far centre every point set looks round (radii D +- 1 for points within 1):
    # a shallow spherical cap must not take the band search, and stays exact.
    rng = np.random.default_rng(12)
    d = rng.normal(size=(300, 3)) * [1 / curvature_radius, 1 / curvature_radius, 0]
    d[:, 2] = 1.0
    pts = _hull(d / np.linalg.norm(d, axis=1, keepdims=True) * curvature_radius)
    unit = _unit_local(pts)
    cols = np.ascontiguousarray(unit.T)
    sqn = np.einsum('ij,ij->j', cols, cols)
    centre = spatial._sphere_centre(cols, sqn)
    assert np.linalg.norm(centre) > spatial._BAND_MAX_CENTRE
    assert spatial._band_centre(cols, sqn, 0.0, 1.0) is None
    sol = spatial.max_circumscribing_prism(pts)
    assert sol.search != 'band'
    assert sol.outer_side == pytest.approx(spatial.prism_enumeration(pts)[0], rel=REL_EXACT)


@pytest.mark.parametrize('seed', range(4))
def test_band_search_hands_over_when_out_of_work(seed):
    # Out of work at once, the band search's best seeds the other searches: still exact.
    rng = np.random.default_rng(50 + seed)
    pts = rng.normal(size=(400, 3))
    pts = _hull(pts / np.linalg.norm(pts, axis=1, keepdims=True))
    expected = spatial.prism_enumeration(pts)[0]
    unit = _unit_local(pts)
    value, upper, _, search = spatial._solve(unit, band_work=50.0, **FORCE_BAND)
    assert search != 'band'
    scale = expected / (2 / np.sqrt(3) * value)
    assert scale == pytest.approx(
        np.linalg.norm(pts - 0.5 * (pts.min(axis=0) + pts.max(axis=0)), axis=1).max(),
        rel=REL_EXACT)
    assert upper - value <= REL_EXACT * value


def _band_setup(seed, count=400):
    rng = np.random.default_rng(seed)
    pts = rng.normal(size=(count, 3))
    pts /= np.linalg.norm(pts, axis=1, keepdims=True)
    pts *= 1.0 + 0.002 * rng.random((count, 1))
    cols = np.ascontiguousarray(pts.T)
    centre = spatial._sphere_centre(cols, np.einsum('ij,ij->j', cols, cols))
    index, order = spatial._band_index(cols, centre)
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
    kern = spatial._kernels()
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
            n = kern.band_runs(bins, zlim, q, lo, hi, u, c_lo, c_hi, 1e-9, out)
            inside = np.zeros(hi - lo, dtype=bool)
            for e in range(n):
                assert lo <= out[e, 0] <= out[e, 1] <= hi
                inside[out[e, 0] - lo:out[e, 1] - lo] = True
            wanted = (cos[lo:hi] >= c_lo) & (cos[lo:hi] <= c_hi)
            assert np.all(inside[wanted])


@pytest.mark.parametrize('seed', range(4))
def test_band_work_prediction_is_exact_when_every_vertex_is_sampled(seed):
    # From the optimum as lower bound the search raises nothing, so its work is what the
    # predictor counts when it samples every vertex.
    kern = spatial._kernels()
    pts, cols, centre, index, order = _band_setup(seed)
    best = spatial._solve(pts, **FORCE_PRUNED)[0]
    found = np.full(3, -1, dtype=np.int64)
    value, stop, work = kern.band_search(*index, best, found, REL_BOUND_ROUNDING, 1e-9,
                                         math.inf, 0, 1)
    assert stop == -1 and value >= best
    predicted, raised = kern.band_work(*index, best, found, REL_BOUND_ROUNDING, 1e-9,
                                       len(pts), math.inf)
    assert raised == best
    assert predicted == pytest.approx(work, rel=1e-12)
    # From a lower bound below the optimum the sample's own search raises it to a value a
    # triple attains.
    found[:] = -1
    _, raised = kern.band_work(*index, best * (1 - 1e-2), found, REL_BOUND_ROUNDING, 1e-9,
                               32, math.inf)
    assert best * (1 - 1e-2) < raised <= best * (1 + 1e-12)
    assert spatial.procrustes_value(*index[0][:, found].T) == pytest.approx(raised,
                                                                            rel=1e-12)
    assert work > 0
    # A budget stops it part way, at a vertex it did not search.
    value, stop, part = kern.band_search(*index, best, found, REL_BOUND_ROUNDING, 1e-9,
                                         0.5 * work, 0, 1)
    assert 0 < stop < len(pts) and part < work


def test_concurrent_callers_share_the_pool():
    # Library users may plan from several threads at once: each call shares its search with
    # the one pool worker, and every answer must be the one a lone call gives.
    rng = np.random.default_rng(8)
    hulls = []
    for scale in ((1.0, 0.7, 0.4), (1.0, 1.0, 0.3), (1.0, 0.5, 0.5), (1.0, 1.0, 1.0)):
        pts = rng.normal(size=(1100, 3))
        hulls.append(pts / np.linalg.norm(pts, axis=1, keepdims=True) * scale)
    alone = [spatial.max_circumscribing_prism(h, threads=2).outer_side for h in hulls]
    with ThreadPoolExecutor(max_workers=3) as pool:
        got = list(pool.map(lambda h: spatial.max_circumscribing_prism(h, threads=2), hulls))
    for sol, expected in zip(got, alone):
        assert sol.outer_side == pytest.approx(expected, rel=REL_EXACT)
        assert sol.upper_bound - sol.outer_side <= REL_EXACT * sol.outer_side
