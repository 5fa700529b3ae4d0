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

"""Double normals of polytopes and parallel-jaw grasps, against brute-force oracles."""

import glob
import itertools
import math
import os

from grasp_planner_ros.core.errors import (DegenerateShapeError, InvalidParameterError,
                                           InvalidShapeError)
from grasp_planner_ros.core.hand import Candidate, check_hand, ContactLimits, select_distinct
from grasp_planner_ros.core.jaw import best_jaws, double_normals_3d, KIND_NAMES
from jaw_oracles import dedupe_sorted, double_normals, double_normals_vectorised
import numpy as np
import pytest
from scipy.spatial import ConvexHull

MESHES = os.path.join(os.path.dirname(__file__), '..', '..', 'shared', 'meshes')
#: Relative agreement of contacts and lengths with the oracles.
AGREE = 1e-7


def _prism(n, half_height=1.0, turn=0.0):
    ang = np.arange(n) * 2 * np.pi / n + turn
    ring = np.stack([np.cos(ang), np.sin(ang)], axis=1)
    return np.vstack([np.hstack([ring, np.full((n, 1), z)])
                      for z in (half_height, -half_height)])


def _rotation(rng):
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    return q


def _random_shape(family, seed):
    """Seeded random polytope vertices of a family (centred hull vertices)."""
    rng = np.random.default_rng(seed)
    n = 6 + seed % 9
    if family == 'sphere':
        pts = rng.normal(size=(n, 3))
        pts /= np.linalg.norm(pts, axis=1)[:, None]
    elif family == 'ball':
        pts = rng.uniform(-1, 1, size=(3 * n, 3))
        pts = pts[np.linalg.norm(pts, axis=1) <= 1]
    elif family == 'ellipsoid':
        pts = rng.normal(size=(n, 3))
        pts = pts / np.linalg.norm(pts, axis=1)[:, None] * rng.uniform(0.3, 2.0, 3)
    elif family == 'box':
        pts = np.array(list(itertools.product([-1, 1], repeat=3))) * rng.uniform(0.2, 2, 3)
    else:                       # prism: random N-gon section, parallel top and bottom
        pts = _prism(3 + seed % 7, rng.uniform(0.2, 2.0))
        pts[:, :2] *= rng.uniform(0.5, 2.0, 2)
    pts = pts @ _rotation(rng).T + rng.normal(size=3)
    return _centred_hull(pts)


def _centred_hull(pts):
    pts = np.asarray(pts, dtype=np.float64)
    pts = pts[ConvexHull(pts).vertices]
    return pts - pts.mean(axis=0)


REGULAR = {
    'cube': np.array(list(itertools.product([-1.0, 1.0], repeat=3))),
    'octahedron': np.vstack([np.eye(3), -np.eye(3)]),
    'tetrahedron': np.array([[1.0, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]]),
    **{f'prism{n}': _prism(n, 0.7) for n in (3, 4, 5, 6, 7, 8, 12)},
    'cylinder24': _prism(24, 2.0, 0.1),
}

CASES = ([(f, s) for f in ('sphere', 'ball', 'ellipsoid') for s in range(50)]
         + [(f, s) for f in ('box', 'prism') for s in range(30)])


def _as_chords(dn):
    return list(zip(dn.lengths, dn.contacts[:, 0], dn.contacts[:, 1]))


def _same_sets(mine, ref, radius):
    """Whether two lists of (length, p, q) are the same set of chords (either order)."""
    tol = AGREE * radius
    union = dedupe_sorted(list(mine) + list(ref), tol)
    return len(union) == len(mine) == len(ref)


def _check_against_oracle(pts):
    dn = double_normals_3d(pts)
    ref = double_normals(pts)
    radius = np.max(np.linalg.norm(pts, axis=1))
    assert _same_sets(_as_chords(dn), ref, radius), (len(dn.lengths), len(ref))
    assert np.all(np.diff(dn.lengths) <= 0)
    assert np.allclose(np.linalg.norm(dn.contacts[:, 0] - dn.contacts[:, 1], axis=1),
                       dn.lengths)


@pytest.mark.parametrize('family,seed', CASES)
def test_random_polytopes_match_brute_force(family, seed):
    _check_against_oracle(_random_shape(family, seed))


@pytest.mark.parametrize('name', sorted(REGULAR))
def test_regular_shapes_with_ties_match_brute_force(name):
    _check_against_oracle(_centred_hull(REGULAR[name] @ _rotation(np.random.default_rng(7)).T))
    _check_against_oracle(_centred_hull(REGULAR[name]))


def test_cube_closed_form():
    # 12 edge-direction vertex pairs, 12 edge-face and 3 face-face middles of length 2; 12
    # face diagonals and 6 parallel opposite edges of length 2 sqrt 2; 4 space diagonals.
    dn = double_normals_3d(REGULAR['cube'])
    lengths, counts = np.unique(np.round(dn.lengths, 9), return_counts=True)
    assert np.allclose(lengths, [2.0, 2.0 * math.sqrt(2), 2.0 * math.sqrt(3)])
    assert counts.tolist() == [27, 18, 4]
    names = [KIND_NAMES[k] for k in dn.kinds]
    assert names.count('face-face') == 3 and names.count('parallel edge-edge') == 6
    centre = dn.contacts[np.array(names) == 'face-face'].mean(axis=1)
    assert np.allclose(centre, 0.0)


def test_vectorised_oracle_agrees_with_loop_oracle():
    for family, seed in [('sphere', 3), ('box', 4), ('prism', 5), ('ellipsoid', 6)]:
        pts = _random_shape(family, seed)
        radius = np.max(np.linalg.norm(pts, axis=1))
        assert _same_sets(double_normals_vectorised(pts), double_normals(pts), radius)


@pytest.mark.parametrize('seed', range(30))
def test_unlimited_single_answer_is_the_diameter(seed):
    rng = np.random.default_rng(100 + seed)
    pts = _centred_hull(rng.normal(size=(20 + 10 * seed, 3)) * rng.uniform(0.2, 2, 3))
    sols = best_jaws(pts, ContactLimits(), 1, 0.0)
    dist = np.linalg.norm(pts[:, None] - pts[None], axis=2)
    i, j = np.unravel_index(np.argmax(dist), dist.shape)
    (grasp,) = sols.grasps
    assert grasp.size == pytest.approx(dist.max(), rel=1e-12)
    assert {tuple(c) for c in grasp.contacts} == {tuple(pts[i]), tuple(pts[j])}
    push = grasp.normals[0]
    assert np.allclose(push, (grasp.contacts[1] - grasp.contacts[0]) / grasp.size)
    assert np.allclose(grasp.normals[1], -push)
    assert sols.reason is None and sols.upper_bound == grasp.size


def _random_limits(rng, lengths, radius):
    lo, hi = np.sort(rng.uniform(lengths.min() * 0.9, lengths.max() * 1.05, 2))
    normal = rng.normal(size=3)
    normal /= np.linalg.norm(normal)
    return ContactLimits(min_opening=lo, max_opening=hi, plane_normal=normal,
                         plane_offset=rng.uniform(0.0, 0.8) * radius,
                         slack=1e-12 * radius)


def _oracle_ranked(ref, limits):
    """Oracle chords meeting the limits, longest first, as (size, contacts)."""
    keep = [(length, np.stack([p, q])) for length, p, q in ref
            if limits.feasible(np.stack([p, q])[None])[0]]
    return sorted(keep, key=lambda c: -c[0])


@pytest.mark.parametrize('family,seed', [(f, s) for f in ('sphere', 'ellipsoid', 'ball')
                                         for s in range(25)])
def test_best_jaws_match_filtered_brute_force(family, seed):
    pts = _random_shape(family, 1000 + seed)
    radius = np.max(np.linalg.norm(pts, axis=1))
    ref = double_normals(pts)
    rng = np.random.default_rng(seed)
    limits = _random_limits(rng, np.array([c[0] for c in ref]), radius)
    ranked = _oracle_ranked(ref, limits)
    sols = best_jaws(pts, limits, 3, 0.2 * radius)
    if not ranked:
        assert sols.grasps == () and sols.reason
        return
    want = select_distinct([Candidate(c, None, s, {}) for s, c in ranked], 3, 0.2 * radius)
    assert [g.size for g in sols.grasps] == pytest.approx([w.size for w in want], rel=1e-9)
    for got, exp in zip(sols.grasps, want):
        assert np.allclose(np.sort(got.contacts, axis=0), np.sort(exp.contacts, axis=0),
                           atol=AGREE * radius)
        assert got.extra['kind'] in KIND_NAMES
    assert np.all(limits.feasible(np.array([g.contacts for g in sols.grasps])))


def test_infeasible_reasons_name_the_limit_and_nearest_value():
    pts = _random_shape('ellipsoid', 17)
    lengths = np.array(sorted(c[0] for c in double_normals(pts)))
    sols = best_jaws(pts, ContactLimits(max_opening=0.5 * lengths[0]), 1, 0.0)
    assert sols.grasps == ()
    assert sols.reason.startswith(f'max_opening {0.5 * lengths[0]:.6g} is below the shortest')
    assert sols.reason.endswith(f'{lengths[0]:.6g}')
    sols = best_jaws(pts, ContactLimits(min_opening=2 * lengths[-1]), 1, 0.0)
    assert sols.reason.endswith(f'longest double normal, {lengths[-1]:.6g}')
    gap = np.argmax(np.diff(lengths))
    mid_lo, mid_hi = lengths[gap] * 1.0001, lengths[gap + 1] * 0.9999
    sols = best_jaws(pts, ContactLimits(min_opening=mid_lo, max_opening=mid_hi), 1, 0.0)
    assert f'{lengths[gap]:.6g} and {lengths[gap + 1]:.6g}' in sols.reason
    top = np.max(pts[:, 2])
    sols = best_jaws(pts, ContactLimits(plane_normal=np.array([0.0, 0.0, 1.0]),
                                        plane_offset=-top), 1, 0.0)
    assert sols.grasps == () and sols.reason.startswith('support_plane')


def test_bad_input_raises_typed_errors():
    with pytest.raises(InvalidShapeError):
        double_normals_3d(np.zeros((5, 2)))
    with pytest.raises(InvalidShapeError):
        double_normals_3d([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, float('nan')]])
    with pytest.raises(DegenerateShapeError):
        double_normals_3d(np.eye(3))
    with pytest.raises(DegenerateShapeError):
        double_normals_3d([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0], [2, 3, 0]])
    with pytest.raises(InvalidParameterError):
        best_jaws(REGULAR['cube'], ContactLimits(), 0, 0.0)


def _mesh_files():
    return sorted(glob.glob(os.path.join(MESHES, '*.obj')))


@pytest.mark.skipif(not os.path.isdir(MESHES), reason='../shared/meshes is absent')
@pytest.mark.parametrize('path', _mesh_files(), ids=os.path.basename)
def test_real_meshes_on_a_table_with_an_8cm_opening(path):
    trimesh = pytest.importorskip('trimesh')
    verts = np.asarray(trimesh.load(path, force='mesh').vertices, dtype=np.float64)
    verts = verts * (0.15 / np.ptp(verts, axis=0).max())        # a 15 cm object
    pts = _centred_hull(verts)
    radius = float(np.max(np.linalg.norm(pts, axis=1)))
    # The table under the object, 5 mm of clearance; the object rests on it.
    table = (0.0, 0.0, 1.0, -float(pts[:, 2].min()))
    hand = check_hand(3, 2, radius, max_opening=0.08, support_plane=table, clearance=0.005)
    # Every double normal the jaws could close on: no longer than the opening (plus slack).
    longest = 0.08 + hand.limits.slack
    ref = double_normals_vectorised(pts, max_length=longest)
    dn = double_normals_3d(pts)
    mine = [c for c in _as_chords(dn) if c[0] <= longest]
    assert _same_sets(mine, ref, radius), (len(mine), len(ref))
    ranked = _oracle_ranked(ref, hand.limits)
    sols = best_jaws(pts, hand.limits, 5, 0.1 * radius)
    if not ranked:
        assert sols.grasps == () and sols.reason
        return
    want = select_distinct([Candidate(c, None, s, {}) for s, c in ranked], 5, 0.1 * radius)
    assert [g.size for g in sols.grasps] == pytest.approx([w.size for w in want], rel=1e-9)
    assert all(g.size <= 0.08 + 1e-12 for g in sols.grasps)
    assert np.all(hand.limits.feasible(np.array([g.contacts for g in sols.grasps])))
