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

"""The branch and bound over SO(3): exact when forced, its bounds, lists and certificate."""

import functools
import itertools
import math
import tracemalloc

from grasp_planner_ros.core import solids
from grasp_planner_ros.core.prism import _boxes, ascent, boxes, solver
from grasp_planner_ros.core.prism.choice import Step
from grasp_planner_ros.core.prism.enumeration import prism_enumeration, procrustes_value
from grasp_planner_ros.core.tolerances import REL_EXACT
import numpy as np
from oracles import prism_oracle
from prism_helpers import (assert_attained, E, FORCE_BOXES, forced, hull, random_polytope,
                           solve_forced, support_sum, unit_local)
import pytest
from scipy.spatial.transform import Rotation


def _check_forced_boxes(seed, threads=1):
    pts = random_polytope(seed)
    expected = prism_enumeration(pts)[0]
    side, upper, triple, search = solve_forced(pts, FORCE_BOXES, threads=threads)
    assert search == 'boxes'
    assert side == pytest.approx(expected, rel=REL_EXACT)
    assert upper >= side
    assert upper - side <= REL_EXACT * side
    assert_attained(pts, triple, side)


@pytest.mark.parametrize('seed', range(0, 240, 2))
@pytest.mark.parametrize('threads', [1, 2])
def test_forced_branch_and_bound_matches_enumeration(seed, threads):
    # Small hulls take the outright enumeration in the public function: force the boxes,
    # in one thread and with the root boxes shared out to two.
    _check_forced_boxes(seed, threads)


@pytest.mark.parametrize('seed', range(1, 240, 8))
def test_indexed_child_loops_match_enumeration(seed, monkeypatch):
    # Parents too large to gather are read through their indices, in chunks of the gather
    # buffer: force that for all (a buffer of one entry), and check that it took effect.
    monkeypatch.setattr(boxes, 'GATHER_MAX', 1)
    widths = []
    real = boxes._boxes.branch_and_bound

    def spy(*args):
        widths.append(args[18].shape[1])          # gbuf (4, g)
        return real(*args)

    monkeypatch.setattr(boxes._boxes, 'branch_and_bound', spy)
    _check_forced_boxes(seed)
    assert widths and set(widths) == {1}


def _unit_clustered(seed, count=300):
    rng = np.random.default_rng(3000 + seed)
    pts = hull(rng.normal(size=(count, 3)) * rng.uniform(0.3, 2.0, 3))
    pts = pts - 0.5 * (pts.min(axis=0) + pts.max(axis=0))
    pts /= np.linalg.norm(pts, axis=1).max()
    cols, order, clusters = ascent.clustered(pts)
    return rng, np.ascontiguousarray(pts[order]), clusters


def _in_box(rng, centre, half, count):
    """Rotations drawn from the axis-angle box of the given centre and half-width."""
    return [Rotation.from_rotvec(centre + rng.uniform(-1.0, 1.0, 3) * half).as_matrix()
            for _ in range(count)]


class _Buffers:
    """Scratch arrays of the box evaluations of an h-vertex hull with nc clusters."""

    def __init__(self, h, nc):
        self.work = np.empty((3, h))
        self.flags, self.tmp = np.empty(3 * nc, dtype=np.uint8), np.empty((6, 4))
        self.cnt, self.sup = np.empty(3, dtype=np.int64), np.empty(3, dtype=np.int64)


def _root(cols, sqn, clusters, frame, radius, floor, lists, pool, buf):
    return _boxes.evaluate_root(cols, sqn, clusters, frame, radius, 1e-12, floor,
                                lists, pool, buf.work, buf.flags, buf.cnt, buf.sup, buf.tmp)


def _child(cols, sqn, frame, radius, floor, pool, offs, cnt, start, gwidth, buf):
    """Evaluate a child box from the lists at pool[offs:], a gather buffer of gwidth."""
    out_cnt = np.empty(3, dtype=np.int64)
    bound = _boxes.evaluate_box(cols, sqn, frame, radius, 1e-12, floor, pool, offs,
                                cnt.copy(), pool, start, buf.work, np.empty((4, gwidth)),
                                np.empty(gwidth), out_cnt, buf.sup, buf.tmp)
    return bound, out_cnt


@pytest.mark.parametrize('seed', range(4))
def test_box_bounds_and_inherited_candidates(seed):
    # Over random axis-angle boxes, the root bound (all three of its stages) and a child's
    # bound from the inherited lists cover F, and the lists hold every support.
    rng, pts, clusters = _unit_clustered(seed)
    h = len(pts)
    cols, sqn = np.ascontiguousarray(pts.T), np.einsum('ij,ij->i', pts, pts)
    buf = _Buffers(h, len(clusters))
    half = rng.uniform(0.02, 0.2)
    for centre in rng.uniform(-2.5, 2.5, size=(6, 3)):
        frame = Rotation.from_rotvec(centre).as_matrix()
        radius = np.sqrt(3) * half
        pool = np.empty(40 * h, dtype=np.int32)
        rough = _root(cols, sqn, clusters, frame, radius, np.inf, True, pool, buf)
        # A floor at the first bound stops in the second stage (before any list is built),
        # and without lists the second stage's exact bound is returned.
        mid = _root(cols, sqn, clusters, frame, radius, rough, True, pool, buf)
        nolists = _root(cols, sqn, clusters, frame, radius, -np.inf, False, pool, buf)
        exact = _root(cols, sqn, clusters, frame, radius, -np.inf, True, pool, buf)
        cnt = buf.cnt.copy()
        assert exact <= rough * (1 + 1e-12)
        assert nolists == pytest.approx(exact, rel=1e-12)
        assert exact * (1 - 1e-12) <= mid <= rough
        offs = np.array([0, cnt[0], cnt[0] + cnt[1]])
        lists = [pool[o:o + c].copy() for o, c in zip(offs, cnt)]
        start = int(cnt.sum())
        child = centre + 0.5 * half * rng.choice([-1.0, 1.0], 3)
        cframe = Rotation.from_rotvec(child).as_matrix()
        # Gathered at once (the parent's lists fit the buffer) ...
        cb, ccnt = _child(cols, sqn, cframe, radius / 2, -np.inf, pool, offs, cnt, start,
                          start, buf)
        clists, at = [], start
        for k in range(3):
            clists.append(pool[at:at + ccnt[k]].copy())
            at += ccnt[k]
        # ... and in chunks of a smaller buffer: the same bound and the same lists.
        for width in (1, 7):
            got, gcnt = _child(cols, sqn, cframe, radius / 2, -np.inf, pool, offs, cnt,
                               start, width, buf)
            assert got == pytest.approx(cb, rel=1e-12)
            assert np.array_equal(gcnt, ccnt)
            assert np.array_equal(pool[start:at], np.concatenate(clists))
            # Below a floor above the bound it returns the bound at once, with no lists.
            over, gcnt = _child(cols, sqn, cframe, radius / 2, 2.0 * cb + 1.0, pool, offs, cnt,
                                start, width, buf)
            assert over == pytest.approx(cb, rel=1e-12) and not gcnt.any()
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


@pytest.mark.parametrize('seed', range(4))
def test_resolving_a_box_covers_every_frame_of_it(seed):
    # A box closed by its candidate triples: the value found is a candidate triple's P
    # (attained), at most the best P over the product of its lists, and at least F at
    # every frame of the box (whose supports are candidates).  From above the best P of the
    # lists nothing is found.
    rng, pts, clusters = _unit_clustered(seed, count=120)
    h = len(pts)
    cols, sqn = np.ascontiguousarray(pts.T), np.einsum('ij,ij->i', pts, pts)
    buf = _Buffers(h, len(clusters))
    pool = np.empty(40 * h, dtype=np.int32)
    half = 0.15
    centre = rng.uniform(-2.0, 2.0, 3)
    frame = Rotation.from_rotvec(centre).as_matrix()
    _root(cols, sqn, clusters, frame, np.sqrt(3) * half, -np.inf, True, pool, buf)
    cnt, offs = buf.cnt.copy(), np.array([0, buf.cnt[0], buf.cnt[0] + buf.cnt[1]])
    lists = [pool[o:o + c] for o, c in zip(offs, cnt)]
    triples = np.array(list(itertools.product(*lists)))
    assert len(triples) > 1
    values = procrustes_value(pts[triples[:, 0]], pts[triples[:, 1]], pts[triples[:, 2]])
    top = float(values.max())
    caps = np.empty((3, int(cnt.max())))
    found = np.full(3, -1, dtype=np.int64)
    best, scored = _boxes.resolve_pruned(cols, sqn, pool, offs, cnt, -np.inf, found, buf.tmp,
                                         np.sqrt(3) * half, 1e-12, caps)
    assert 1 <= scored <= len(triples)
    assert all(found[k] in lists[k] for k in range(3))
    assert float(procrustes_value(*pts[found])) == pytest.approx(best, rel=1e-14)
    assert best <= top * (1 + 1e-14)
    in_box = max(support_sum(pts, r) for r in _in_box(rng, centre, half, 300))
    assert best >= in_box * (1 - 1e-12)
    found[:] = -1
    above, _ = _boxes.resolve_pruned(cols, sqn, pool, offs, cnt, top * (1 + 1e-6), found,
                                     buf.tmp, np.sqrt(3) * half, 1e-12, caps)
    assert above == top * (1 + 1e-6) and found[0] == -1


def _budget_tuning(budget):
    """Return a tuning running the boxes alone, stopped by ``budget`` units whatever h."""
    return forced(pruned_predicted=-1.0, pruned_round_predicted=-1.0, band_round=math.inf,
                  boxes_budget=budget, boxes_budget_per_vertex=0.0)


@pytest.fixture(scope='module')
def sphere150():
    """Return 150 points on a sphere and their optimum s_o by the SVD oracle."""
    rng = np.random.default_rng(11)
    pts = rng.normal(size=(150, 3))
    pts /= np.linalg.norm(pts, axis=1, keepdims=True)
    return pts, prism_oracle(pts)[0]


@functools.lru_cache(maxsize=None)
def _ellipsoid150():
    """Return 150 points on an ellipsoid and their optimum s_o by the SVD oracle."""
    pts = solids.ellipsoid((1.0, 0.6, 0.3), 150)
    return pts, prism_oracle(pts)[0]


@pytest.mark.parametrize('shape', ['sphere', 'ellipsoid'])
@pytest.mark.parametrize('threads', [1, 2])
def test_budget_stop_reports_a_valid_upper_bound(sphere150, shape, threads):
    # A budget of one unit stops the boxes with most of them open.  The value is still
    # attained (at most the optimum) and the bound still covers the optimum, clearly above
    # the value.  On the sphere (near-tied maxima) the ascent's value is below the optimum
    # and the roots' bounds above the trivial bound; the ellipsoid's bound comes from its
    # roots.
    pts, exact = sphere150 if shape == 'sphere' else _ellipsoid150()
    side, upper, triple, search = solve_forced(pts, _budget_tuning(1.0), threads=threads)
    assert search == 'boxes'
    assert side <= exact * (1 + 1e-12)
    assert upper >= exact
    assert upper > side * (1 + 1e-6)
    trivial = 2 / np.sqrt(3) * 3.0 * unit_local(pts)[1]
    assert upper < 0.9 * trivial if shape == 'ellipsoid' else side < exact * (1 - 1e-6)
    assert_attained(pts, triple, side)
    # With the default budget the same search is certified.
    side, upper, _, _ = solve_forced(pts, FORCE_BOXES, threads=threads)
    assert side == pytest.approx(exact, rel=REL_EXACT)
    assert upper - side <= REL_EXACT * side


def test_budget_stops_anywhere_leave_a_valid_bound(sphere150):
    # Stopped at any point of the search (open boxes on the stack, roots not yet searched),
    # the value is a lower bound and the open bound an upper bound of the optimum.
    pts, exact = sphere150
    gaps = []
    for budget in np.geomspace(1e3, 3e6, 25):
        side, upper, _, _ = solve_forced(pts, _budget_tuning(budget))
        assert side <= exact * (1 + 1e-12) <= upper * (1 + 2e-12)
        gaps.append(upper - side)
    assert gaps[0] > 1e-3 * exact and gaps[-1] <= REL_EXACT * exact
    assert any(1e-9 * exact < g < gaps[0] for g in gaps)        # some stop past the roots


def test_budget_stop_through_the_public_function(sphere150, monkeypatch):
    # The public upper bound of a stopped search (the chooser's budget of one unit): in
    # input units, it covers the optimum of the scaled, moved points.
    pts, exact = sphere150
    monkeypatch.setattr(solver, 'choose', lambda features, tuning: (Step('boxes', 1.0),))
    sol = solver.max_circumscribing_prism(3.0 * pts + 5.0)
    assert sol.search == 'boxes'
    assert sol.outer_side <= 3.0 * exact * (1 + 1e-12)
    assert sol.upper_bound >= 3.0 * exact
    assert sol.upper_bound > sol.outer_side * (1 + 1e-6)
    assert 2 / np.sqrt(3) * support_sum(3.0 * pts + 5.0, sol.frame) == \
        pytest.approx(sol.outer_side, rel=1e-12)


def test_candidate_pool_grows_until_the_lists_fit(sphere150, monkeypatch):
    # A pool of one entry doubles until the lists fit: the same exact answer.  With no
    # room to grow the search stops with the trivial bound (3 for unit-radius points).
    pts, exact = sphere150
    monkeypatch.setattr(boxes, 'POOL_PER_VERTEX', 0)
    monkeypatch.setattr(boxes, 'POOL_MIN', 1)
    side, upper, _, _ = solve_forced(pts, FORCE_BOXES)
    assert side == pytest.approx(exact, rel=REL_EXACT)
    assert upper - side <= REL_EXACT * side
    monkeypatch.setattr(boxes, 'POOL_MAX_PER_VERTEX', 0)
    side, upper, _, _ = solve_forced(pts, FORCE_BOXES)
    assert side <= exact * (1 + 1e-12)
    assert upper == pytest.approx(2 / np.sqrt(3) * 3.0 * unit_local(pts)[1], rel=1e-15)


def test_root_boxes_are_read_only_rotations_meeting_the_domain():
    centres, frames = boxes.root_boxes()
    assert len(centres) == 368
    for arr in (centres, frames):
        assert not arr.flags.writeable
    assert np.allclose(frames, Rotation.from_rotvec(np.array(centres)).as_matrix(), atol=1e-13)
    # Centres of the ROOT_GRID^3 cells of the axis-angle cube.
    half = np.pi / boxes.ROOT_GRID
    cells = (centres + np.pi - half) / (2 * half)
    assert np.allclose(cells, np.round(cells), atol=1e-12)
    # Threads' shares: every root once, in turn.
    shares = [boxes.root_boxes(t, 3)[0] for t in range(3)]
    assert np.array_equal(np.concatenate(shares)[np.argsort(np.concatenate(
        [np.arange(t, len(centres), 3) for t in range(3)]))], centres)


def test_symmetry_group_maps_the_faces_to_each_other():
    d3 = boxes.symmetry_group()
    assert d3.shape == (5, 3, 3) and not d3.flags.writeable
    images = set()
    for g in d3:
        assert np.allclose(g.T @ g, np.eye(3), atol=1e-15)
        assert np.linalg.det(g) == pytest.approx(1.0)
        # g permutes the face normals e_k: F(R g) = F(R) for every frame R.
        perm = [int(np.argmin(np.linalg.norm(E - g @ e, axis=1))) for e in E]
        assert np.allclose(g @ E.T, E[perm].T, atol=1e-15)
        images.add(tuple(perm))
    assert len(images) == 5 and (0, 1, 2) not in images


def _angle(r):
    return np.arccos(np.clip(0.5 * (np.trace(r) - 1.0), -1.0, 1.0))


def _in_domain(r, d3):
    """Return whether frame r is no farther from I than any of its D3 images r g."""
    return _angle(r) <= min(_angle(r @ g) for g in d3)


def test_in_domain_keeps_every_box_meeting_the_fundamental_domain():
    # Boxes that hold a sampled frame of the fundamental domain (no farther from I than
    # any of its D3 images), as a rotation vector of the ball of radius pi, are never
    # dropped.  (Vectors past pi repeat frames of the ball, which other boxes hold.)
    rng = np.random.default_rng(6)
    d3 = boxes.symmetry_group()
    dropped = 0
    for _ in range(300):
        centre = rng.uniform(-np.pi, np.pi, 3)
        half = rng.uniform(0.02, 0.3)
        frame = Rotation.from_rotvec(centre).as_matrix()
        keep = _boxes.in_domain(*centre, np.ascontiguousarray(frame), np.sqrt(3) * half, d3)
        vectors = centre + rng.uniform(-1.0, 1.0, (30, 3)) * half
        inside = any(_in_domain(Rotation.from_rotvec(x).as_matrix(), d3)
                     for x in vectors if np.linalg.norm(x) <= np.pi)
        assert keep or not inside
        dropped += not keep
    assert 0 < dropped < 300


def test_root_boxes_cover_the_fundamental_domain():
    # Every frame has an image R g in the domain; its rotation vector lies in a root box.
    d3 = boxes.symmetry_group()
    half = np.pi / boxes.ROOT_GRID
    roots = {tuple(c) for c in np.round((boxes.root_boxes()[0] + np.pi - half) / (2 * half))
             .astype(int).tolist()}
    for r in Rotation.random(400, random_state=7).as_matrix():
        images = [r] + [r @ g for g in d3]
        best = images[int(np.argmin([_angle(x) for x in images]))]
        assert _in_domain(best, d3)
        vector = Rotation.from_matrix(best).as_rotvec()
        cell = tuple(np.minimum(((vector + np.pi) / (2 * half)).astype(int),
                                boxes.ROOT_GRID - 1).tolist())
        assert cell in roots


@pytest.mark.parametrize('count', [130, 600, 2500])
def test_thread_bytes_is_what_a_thread_allocates(count):
    # The planner decides on threads from thread_bytes: it must track the allocations.
    rng = np.random.default_rng(count)
    pts = rng.normal(size=(count, 3))
    pts /= np.linalg.norm(pts, axis=1, keepdims=True)
    cols, _, clusters = ascent.clustered(pts)
    sqn = np.einsum('ij,ij->j', cols, cols)
    boxes.branch_and_bound(cols, sqn, clusters, 0, 2, 2.9, np.zeros(3, np.int64), 1e3)
    tracemalloc.start()
    try:
        boxes.branch_and_bound(cols, sqn, clusters, 0, 2, 2.9, np.zeros(3, np.int64), 1e3)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    expected = boxes.thread_bytes(count)
    assert expected <= peak <= expected + 4096
