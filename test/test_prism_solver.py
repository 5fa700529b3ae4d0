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

"""The exact 3-D prism solver against the oracles, known answers and Lemma 3; its threads."""

from concurrent.futures import ThreadPoolExecutor
import dataclasses
import multiprocessing
import os
from pathlib import Path

from grasp_planner_ros.core import solids
from grasp_planner_ros.core.errors import (
    DegenerateShapeError, InvalidParameterError, InvalidShapeError)
from grasp_planner_ros.core.prism import (max_circumscribing_prism, PrismSolution, solver,
                                          threads)
from grasp_planner_ros.core.prism.choice import DEFAULT_TUNING, Features
from grasp_planner_ros.core.prism.enumeration import prism_enumeration
from grasp_planner_ros.core.tolerances import REL_EXACT
import numpy as np
from oracles import prism_oracle
from prism_helpers import (check_solution, enumerated_side, FORCE_BAND, FORCE_BOXES,
                           FORCE_PRUNED, hull, pruned_with_budget, random_polytope,
                           SIDE_PER_F, solve_forced, support_sum)
import pytest
from scipy.spatial.transform import Rotation
import trimesh

#: The shared meshes, next to the repository (absent: their tests are skipped).
MESH_DIR = Path(__file__).resolve().parents[1].parent / 'shared' / 'meshes'
#: Meshes small enough for the numpy enumeration oracle inside the test time budget.
ORACLE_MESHES = ('cow', 'beetle', 'fandisk')
#: Lemma 3 residuals (coplanarity, concurrency), relative to the prism side.
LEMMA3_TOL = 1e-7
#: The certificate asked of every generated shape class: upper bound within this of s_o.
REL_CERTIFIED = 1e-11


@pytest.mark.parametrize('seed', range(240))
def test_matches_enumeration(seed):
    pts = random_polytope(seed)
    expected, _, frame = prism_enumeration(pts)
    assert SIDE_PER_F * support_sum(pts, frame) == pytest.approx(expected, rel=REL_EXACT)
    sol = max_circumscribing_prism(pts)
    assert sol.outer_side == pytest.approx(expected, rel=REL_EXACT)
    check_solution(pts, sol)


@pytest.mark.parametrize('seed', range(0, 240, 40))
def test_matches_the_svd_oracle(seed):
    pts = random_polytope(seed)
    sol = max_circumscribing_prism(pts)
    assert sol.outer_side == pytest.approx(prism_oracle(pts)[0], rel=REL_EXACT)


@pytest.mark.parametrize('seed', range(6))
def test_larger_hulls_every_search_matches_enumeration(seed):
    # Hulls of 150 to 260 vertices (the pruned enumeration's own range), elongated and
    # lumpy like scanned parts: the branch and bound, the pruned enumeration, and the pruned
    # enumeration stopped by small budgets (handing over to the boxes) all agree with the
    # enumeration.
    rng = np.random.default_rng(100 + seed)
    pts = rng.normal(size=(rng.integers(150, 261), 3))
    pts /= np.linalg.norm(pts, axis=1, keepdims=True)
    pts *= rng.uniform(0.3, 2.0, 3) * (1.0 + 0.05 * rng.normal(size=(len(pts), 1)))
    pts = hull(pts @ Rotation.random(random_state=seed).as_matrix().T)
    expected = prism_enumeration(pts)[0]
    for tuning, searches in ((FORCE_BOXES, {'boxes'}), (FORCE_PRUNED, {'pruned'}),
                             (pruned_with_budget(50.0), {'boxes'}),
                             (pruned_with_budget(3000.0, pruned_serial_work=1000.0),
                              {'pruned', 'boxes'})):
        for count in (1, 2):
            side, upper, _, search = solve_forced(pts, tuning, threads=count)
            assert search in searches
            assert side == pytest.approx(expected, rel=REL_EXACT)
            assert upper - side <= REL_EXACT * side


def test_regular_tetrahedron():
    a = 1.7
    tet = np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]], float)
    tet *= a / (2 * np.sqrt(2))          # edge length 2 sqrt 2 -> a
    sol = max_circumscribing_prism(tet)
    assert sol.outer_side == pytest.approx(2 * a, rel=REL_EXACT)
    check_solution(tet, sol)


def test_cube():
    a = 0.3
    cube = np.array([[i, j, k] for i in (0, a) for j in (0, a) for k in (0, a)], float)
    sol = max_circumscribing_prism(cube)
    assert sol.outer_side == pytest.approx(2 * np.sqrt(2) * a, rel=REL_EXACT)
    check_solution(cube, sol)


def test_icosphere_tends_to_circumscribed_circle():
    r = 2.5
    sphere = trimesh.creation.icosphere(subdivisions=4, radius=r)
    pts = np.asarray(sphere.vertices)
    sol = max_circumscribing_prism(pts)
    # Inscribed in the ball of radius r (upper limit 2 sqrt3 r) and containing the polytope's
    # inscribed ball (radius >= r cos of the largest edge's half angle).
    assert sol.outer_side <= 2 * np.sqrt(3) * r * (1 + REL_EXACT)
    assert sol.outer_side >= 2 * np.sqrt(3) * r * (1 - 1e-3)
    assert sol.upper_bound <= 2 * np.sqrt(3) * r * (1 + REL_EXACT)


def test_ellipsoid_against_enumeration():
    ell = trimesh.creation.icosphere(subdivisions=2).vertices * np.array([3.0, 1.5, 0.7])
    ell = np.asarray(ell) @ Rotation.from_rotvec([0.3, -0.2, 0.5]).as_matrix().T
    expected = prism_enumeration(ell)[0]
    sol = max_circumscribing_prism(ell)
    assert sol.outer_side == pytest.approx(expected, rel=REL_EXACT)
    check_solution(ell, sol)


@pytest.mark.parametrize('seed', range(20))
def test_lemma3_at_the_optimum(seed):
    rng = np.random.default_rng(1000 + seed)
    pts = hull(rng.normal(size=(200, 3)) * rng.uniform(0.3, 2.0, 3))
    sol = max_circumscribing_prism(pts)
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
    pts = hull(rng.normal(size=(120, 3)) * rng.uniform(0.3, 2.0, 3))
    base = max_circumscribing_prism(pts)
    rot = Rotation.random(random_state=seed).as_matrix()
    scale = 10.0 ** rng.uniform(-6, 6)
    moved = scale * (pts @ rot.T) + rng.normal(size=3) * 1e3 * scale
    sol = max_circumscribing_prism(moved)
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
    points = pts if shape == 'duplicates' else hull(pts)
    sol = max_circumscribing_prism(points)
    assert np.isfinite(sol.outer_side) and np.isfinite(sol.upper_bound)
    assert np.all(np.isfinite(sol.frame))
    expected = prism_enumeration(points)[0]
    assert sol.outer_side == pytest.approx(expected, rel=REL_EXACT)
    check_solution(points, sol)


def test_distinct_points_skip_the_deduplication():
    # distinct=True gives the same prism on distinct points; duplicates stay correct.
    rng = np.random.default_rng(17)
    pts = hull(rng.normal(size=(400, 3)) * (1.0, 0.7, 0.4))
    sol = max_circumscribing_prism(pts, distinct=True)
    assert sol.outer_side == pytest.approx(max_circumscribing_prism(pts).outer_side,
                                           rel=REL_EXACT)
    check_solution(pts, sol)
    doubled = np.concatenate([pts, pts[::3]])
    again = max_circumscribing_prism(doubled, distinct=True)
    assert again.outer_side == pytest.approx(sol.outer_side, rel=REL_EXACT)
    check_solution(doubled, again)


def test_bad_inputs_raise():
    with pytest.raises(DegenerateShapeError):
        max_circumscribing_prism(np.eye(3))
    square = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], float)
    with pytest.raises(DegenerateShapeError):
        max_circumscribing_prism(square)
    with pytest.raises(DegenerateShapeError):
        max_circumscribing_prism(np.ones((5, 3)))
    with pytest.raises(DegenerateShapeError, match='at least 4 distinct'):
        max_circumscribing_prism(np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 1, 0]]))
    with pytest.raises(InvalidShapeError):
        max_circumscribing_prism(np.full((5, 3), np.nan))
    with pytest.raises(InvalidShapeError):
        max_circumscribing_prism(np.zeros((5, 2)))


def test_prism_solution_is_frozen_and_names_its_search():
    rng = np.random.default_rng(5)
    sol = max_circumscribing_prism(rng.normal(size=(30, 3)))
    assert isinstance(sol, PrismSolution)
    with pytest.raises(dataclasses.FrozenInstanceError):
        sol.outer_side = 1.0
    assert sol.search == 'enumeration'
    assert sol.contact_indices.dtype == np.intp and sol.contact_indices.shape == (3,)
    assert isinstance(sol.outer_side, float) and isinstance(sol.upper_bound, float)


def test_enumerated_up_to_enum_max_vertices():
    # The outright enumeration takes hulls up to enum_max vertices, and only those.
    pts = solids.fibonacci_sphere(DEFAULT_TUNING.enum_max + 1) * (1.0, 0.8, 0.6)
    assert max_circumscribing_prism(pts[:-1], distinct=True).search == 'enumeration'
    sol = max_circumscribing_prism(pts, distinct=True)
    assert sol.search != 'enumeration'
    assert sol.outer_side == pytest.approx(prism_enumeration(pts)[0], rel=REL_EXACT)


def _mesh_paths():
    if not MESH_DIR.is_dir():
        return []
    return sorted(MESH_DIR.glob('*.obj'))


@pytest.mark.parametrize('path', _mesh_paths() or [None], ids=lambda p: p and p.stem)
def test_real_meshes(path):
    if path is None:
        pytest.skip(f'no meshes at {MESH_DIR}')
    mesh = trimesh.load(path, force='mesh')
    pts = np.asarray(mesh.vertices, dtype=float)
    pts = hull(pts - pts.mean(axis=0))
    sol = max_circumscribing_prism(pts)
    check_solution(pts, sol)
    assert sol.outer_side == pytest.approx(enumerated_side(pts), rel=REL_EXACT)
    if path.stem in ORACLE_MESHES:
        assert sol.outer_side == pytest.approx(prism_enumeration(pts)[0], rel=REL_EXACT)


@pytest.mark.parametrize('shape', ['icosphere', 'cylinder', 'capsule'])
def test_round_shapes_agree_on_every_search(shape):
    # Round shapes are where the predicted work decides between the searches: the default
    # answer matches each of them, forced, and is certified.
    make = {'icosphere': lambda: trimesh.creation.icosphere(subdivisions=3),
            'cylinder': lambda: trimesh.creation.cylinder(radius=1.0, height=2.0,
                                                          sections=200),
            'capsule': lambda: trimesh.creation.capsule(height=2.0, radius=0.5,
                                                        count=[16, 16])}[shape]
    pts = hull(np.asarray(make().vertices))
    assert DEFAULT_TUNING.enum_max < len(pts) <= 1000
    sol = max_circumscribing_prism(pts)
    assert sol.upper_bound - sol.outer_side <= REL_EXACT * sol.outer_side
    for tuning, name in ((FORCE_BOXES, 'boxes'), (FORCE_PRUNED, 'pruned'),
                         (FORCE_BAND, 'band')):
        side, upper, _, search = solve_forced(pts, tuning, threads=2)
        assert search == name
        assert side == pytest.approx(sol.outer_side, rel=REL_EXACT)
        assert upper - side <= REL_EXACT * side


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
    pts = hull(np.asarray(mesh.vertices))
    assert len(pts) > 1000
    side, upper, _, search = solve_forced(pts, FORCE_BOXES, threads=1)
    assert search == 'boxes' and upper - side <= REL_EXACT * side
    sol = max_circumscribing_prism(pts)
    assert sol.search == {'cylinder': 'boxes', 'uv_sphere': 'band'}[shape]
    assert sol.upper_bound - sol.outer_side <= REL_EXACT * sol.outer_side
    assert sol.outer_side == pytest.approx(side, rel=REL_EXACT)
    if shape == 'uv_sphere':
        # A polytope inscribed in the unit sphere: at most the sphere's 2 sqrt(3), and close.
        assert 2 * np.sqrt(3) * (1 - 1e-4) < sol.outer_side <= 2 * np.sqrt(3) * (1 + 1e-12)


def _shape_classes():
    """Return the benchmark's shape classes at 1000 points, meshes up to 256 sections."""
    rows = solids.shape_classes(sizes=(1000,))
    return [(f'{name} ({size})', pts) for name, size, pts in rows
            if name not in ('cylinder 1024', 'cylinder 2048')]


SHAPE_CLASSES = _shape_classes()


@pytest.mark.parametrize('name, points', SHAPE_CLASSES, ids=[r[0] for r in SHAPE_CLASSES])
def test_shape_classes_are_certified_and_exact(name, points):
    # Every generated class is certified; its side is the oracle's (the numpy SVD oracle
    # for small hulls, the numpy enumeration up to 260 vertices, the compiled enumeration
    # beyond), and that of a second search forced on it.
    pts = hull(points)
    sol = max_circumscribing_prism(pts, distinct=True)
    check_solution(pts, sol)
    assert sol.upper_bound - sol.outer_side <= REL_CERTIFIED * sol.outer_side
    if len(pts) <= 130:
        expected = prism_oracle(pts)[0]
    elif len(pts) <= 260:
        expected = prism_enumeration(pts)[0]
    else:
        expected = enumerated_side(pts)
    assert sol.outer_side == pytest.approx(expected, rel=REL_EXACT)
    if sol.search != 'enumeration':
        other = FORCE_PRUNED if sol.search != 'pruned' else FORCE_BOXES
        side, upper, _, search = solve_forced(pts, other, threads=2)
        assert search != sol.search
        assert side == pytest.approx(sol.outer_side, rel=REL_EXACT)
        assert upper - side <= REL_CERTIFIED * side


@pytest.mark.parametrize('count', [0, -1, 1.5, True, '2', None])
def test_threads_must_be_a_positive_integer(count):
    pts = random_polytope(5)
    if count is None:
        assert max_circumscribing_prism(pts, threads=count).outer_side > 0
        return
    with pytest.raises(InvalidParameterError, match='threads must be a positive integer'):
        max_circumscribing_prism(pts, threads=count)


@pytest.mark.parametrize('spare', [-1, -0.5, float('nan'), True, '1000', [1]])
def test_spare_bytes_must_be_a_non_negative_number(spare):
    with pytest.raises(InvalidParameterError, match='spare_bytes must be a non-negative'):
        max_circumscribing_prism(random_polytope(5), spare_bytes=spare)


def test_spare_bytes_do_not_change_the_prism():
    rng = np.random.default_rng(23)
    pts = rng.normal(size=(1500, 3))
    pts *= (1.0, 0.6, 0.3) / np.linalg.norm(pts, axis=1, keepdims=True)
    alone = max_circumscribing_prism(pts, threads=1)
    for spare in (0, 10 ** 3, np.int64(10 ** 6), 1e12, None):
        got = max_circumscribing_prism(pts, threads=2, spare_bytes=spare)
        assert got.outer_side == pytest.approx(alone.outer_side, rel=REL_EXACT)


def test_thread_count_gives_the_same_prism():
    # A hull past the pruned enumeration's range takes the shared-out branch and bound.
    rng = np.random.default_rng(21)
    pts = rng.normal(size=(1500, 3))
    pts *= (1.0, 0.6, 0.3) / np.linalg.norm(pts, axis=1, keepdims=True)
    points = hull(pts * (1.0 + 0.001 * rng.normal(size=(len(pts), 1))))
    assert len(points) > 1000
    one = max_circumscribing_prism(points, threads=1)
    for count in (2, np.int64(2), 3):
        got = max_circumscribing_prism(points, threads=count)
        assert got.outer_side == pytest.approx(one.outer_side, rel=REL_EXACT)
        assert got.upper_bound - got.outer_side <= REL_EXACT * got.outer_side


def test_default_threads_follows_the_environment(monkeypatch):
    monkeypatch.setenv(threads.THREADS_ENV, '1')
    assert threads.default_threads() == 1
    monkeypatch.setenv(threads.THREADS_ENV, '64')
    assert threads.default_threads() == threads.MAX_THREADS
    monkeypatch.setenv(threads.THREADS_ENV, '0')
    assert threads.default_threads() == 1
    monkeypatch.setenv(threads.THREADS_ENV, 'lots')
    assert 1 <= threads.default_threads() <= threads.MAX_THREADS
    monkeypatch.delenv(threads.THREADS_ENV)
    assert 1 <= threads.default_threads() <= min(threads.MAX_THREADS, os.cpu_count())
    assert threads.THREADS_ENV == 'GRASP_PLANNER_THREADS'


def test_in_threads_keeps_the_order_and_reraises():
    assert threads.in_threads(lambda a: a * a, range(5)) == [0, 1, 4, 9, 16]
    assert threads.in_threads(lambda a: -a, [3]) == [-3]

    def fail(a):
        if a == 2:
            raise RuntimeError('share 2 failed')
        return a

    with pytest.raises(RuntimeError, match='share 2 failed'):
        threads.in_threads(fail, range(3))


def test_a_growing_pool_does_not_break_a_caller_holding_the_old_one(monkeypatch):
    # Concurrent callers: one is handed the pool, another grows it (threads=3 and more)
    # before the first submits its shares.  The first must still run them.
    real = threads._thread_pool

    def racing(workers):
        pool = real(workers)
        real(threads._POOL[0] + 1)  # another caller's larger request, in between
        return pool

    monkeypatch.setattr(threads, '_thread_pool', racing)
    assert threads.in_threads(lambda a: a + 1, range(3)) == [1, 2, 3]


def _plan_in_child(points, queue):
    queue.put(max_circumscribing_prism(points, threads=2).outer_side)


def test_threads_work_in_a_forked_child():
    # The worker pool's threads do not survive a fork: a child must make its own, not wait
    # forever on the parent's.
    rng = np.random.default_rng(4)
    pts = rng.normal(size=(1300, 3))
    points = pts / np.linalg.norm(pts, axis=1, keepdims=True) * (1.0, 0.7, 0.4)
    here = max_circumscribing_prism(points, threads=2).outer_side
    ctx = multiprocessing.get_context('fork')
    queue = ctx.Queue()
    child = ctx.Process(target=_plan_in_child, args=(points, queue))
    child.start()
    try:
        got = queue.get(timeout=120)
    finally:
        child.join(timeout=30)
        if child.is_alive():
            child.kill()
    assert child.exitcode == 0
    assert got == pytest.approx(here, rel=REL_EXACT)


def test_concurrent_callers_share_the_pool():
    # Library users may plan from several threads at once: each call shares its search with
    # the one pool worker, and every answer must be the one a lone call gives.
    rng = np.random.default_rng(8)
    hulls = []
    for scale in ((1.0, 0.7, 0.4), (1.0, 1.0, 0.3), (1.0, 0.5, 0.5), (1.0, 1.0, 1.0)):
        pts = rng.normal(size=(1100, 3))
        hulls.append(pts / np.linalg.norm(pts, axis=1, keepdims=True) * scale)
    alone = [max_circumscribing_prism(h, threads=1).outer_side for h in hulls]
    with ThreadPoolExecutor(max_workers=3) as pool:
        got = list(pool.map(lambda h: max_circumscribing_prism(h, threads=2), hulls))
    for sol, expected in zip(got, alone):
        assert sol.outer_side == pytest.approx(expected, rel=REL_EXACT)
        assert sol.upper_bound - sol.outer_side <= REL_EXACT * sol.outer_side


def test_solve_follows_the_chosen_searches(monkeypatch):
    # The solver runs what choose() returns, in order, until one completes.
    pts = solids.fibonacci_sphere(400)
    seen = []
    real = solver.choose

    def spy(features, tuning):
        steps = real(features, tuning)
        seen.append((features, steps))
        return steps

    monkeypatch.setattr(solver, 'choose', spy)
    sol = max_circumscribing_prism(pts)
    # First the size alone (is it small enough to enumerate?), then every feature.
    (small, first), (features, steps) = seen
    assert small == Features(400) and first[0].search != 'enumeration'
    assert features.h == 400 and features.band_predicted is not None
    assert sol.search == steps[0].search == 'band'
