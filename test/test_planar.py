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

"""The planar core against brute-force oracles, known answers and invariances."""

from grasp_planner_ros import DegenerateShapeError, plan_grasp
from grasp_planner_ros.core import planar
from grasp_planner_ros.core.tolerances import REL_EXACT
import numpy as np
from oracles import chord_oracle, random_convex, random_star, triangle_oracle
import pytest


SEEDS = range(150)


def _shape(kind, seed):
    rng = np.random.default_rng(seed)
    count = int(rng.integers(3, 48))
    return random_convex(rng, count) if kind == 'convex' else random_star(rng, count)


@pytest.mark.parametrize('kind', ['convex', 'star'])
@pytest.mark.parametrize('seed', SEEDS)
def test_chord_matches_all_pairs(kind, seed):
    pts = _shape(kind, seed)
    result = plan_grasp(pts, fingers=2)
    expected = chord_oracle(pts)
    assert result.chord_length == pytest.approx(expected, rel=REL_EXACT)
    # The contacts are input vertices and their distance is the chord.
    d = np.linalg.norm(result.contacts[0] - result.contacts[1])
    assert d == pytest.approx(expected, rel=REL_EXACT)
    for c in result.contacts:
        assert np.min(np.linalg.norm(pts - c, axis=1)) <= 1e-9 * expected
    assert result.category == 'colinear'


@pytest.mark.parametrize('kind', ['convex', 'star'])
@pytest.mark.parametrize('seed', SEEDS)
def test_triangle_matches_all_triples(kind, seed):
    pts = _shape(kind, seed)
    result = plan_grasp(pts, fingers=3)
    expected = triangle_oracle(pts)
    assert result.outer_side == pytest.approx(expected, rel=REL_EXACT)
    # Theorem 2: at the maximum the lines of action are concurrent.
    assert result.inner_side <= 1e-6 * expected
    assert result.category == 'equilateral'
    # Normals are unit and 120 degrees apart.
    n = result.normals
    assert np.allclose(np.linalg.norm(n, axis=1), 1.0)
    for k in range(3):
        assert np.dot(n[k], n[(k + 1) % 3]) == pytest.approx(-0.5, abs=1e-12)
    # The triangle really circumscribes: every vertex lies inside all three sides.
    u = -n
    offsets = np.einsum('ij,ij->i', u, result.contacts)
    assert np.all(pts @ u.T <= offsets + 1e-9 * expected)


def test_triangle_solver_is_exact_on_regular_polygons():
    for count in (3, 4, 5, 6, 7, 12):
        angles = 2 * np.pi * np.arange(count) / count
        pts = np.column_stack([np.cos(angles), np.sin(angles)])
        sol = planar.max_circumscribing_triangle(planar.convex_hull_2d(pts))
        assert sol.outer_side == pytest.approx(triangle_oracle(pts), rel=REL_EXACT)


@pytest.mark.parametrize('radius', [1e-6, 1.0, 37.5])
def test_circle_gives_two_sqrt3_r(radius):
    count = 4000
    angles = 2 * np.pi * np.arange(count) / count
    pts = radius * np.column_stack([np.cos(angles), np.sin(angles)])
    result = plan_grasp(pts, fingers=3)
    # A regular N-gon lies between the circles of radius r cos(pi/N) and r.
    assert 2 * np.sqrt(3) * radius * np.cos(np.pi / count) <= result.outer_side * (1 + 1e-12)
    assert result.outer_side <= 2 * np.sqrt(3) * radius * (1 + 1e-12)
    assert plan_grasp(pts, fingers=2).chord_length == pytest.approx(2 * radius, rel=1e-12)


@pytest.mark.parametrize('side', [1e-9, 1.0, 250.0])
def test_equilateral_triangle_gives_two_a(side):
    pts = side * np.array([[0.0, 0.0], [1.0, 0.0], [0.5, np.sqrt(3) / 2]])
    result = plan_grasp(pts, fingers=3)
    assert result.outer_side == pytest.approx(2 * side, rel=1e-12)


@pytest.mark.parametrize('side', [1e-9, 1.0, 3.0])
def test_square_diameter(side):
    pts = side * np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    result = plan_grasp(pts, fingers=2)
    assert result.chord_length == pytest.approx(side * np.sqrt(2), rel=1e-12)
    assert result.grip_center == pytest.approx([side / 2, side / 2], rel=1e-9)


def test_duplicate_and_collinear_points_are_harmless():
    base = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [0.0, 1.0]])
    extra = np.array([[1.0, 0.0], [2.0, 0.5], [1.0, 1.0], [0.0, 0.5], [0.0, 0.0], [2.0, 1.0]])
    pts = np.vstack([base, extra, base])
    assert plan_grasp(pts, fingers=2).chord_length == pytest.approx(np.sqrt(5.0), rel=1e-12)
    expected = triangle_oracle(base)
    assert plan_grasp(pts, fingers=3).outer_side == pytest.approx(expected, rel=REL_EXACT)
    assert plan_grasp(pts, fingers=3).hull_vertices == 4


@pytest.mark.parametrize('offset', [1e6, 1e9])
def test_large_offsets(offset):
    rng = np.random.default_rng(7)
    pts = random_convex(rng, 30)
    ref = plan_grasp(pts, fingers=3)
    far = plan_grasp(pts + offset, fingers=3)
    # Input coordinates at 1e9 carry about 1e-7 absolute precision.
    tol = 1e-15 * offset * 8
    assert far.outer_side == pytest.approx(ref.outer_side, abs=tol)
    assert np.allclose(far.contacts - offset, ref.contacts, atol=tol)
    assert np.allclose(far.grip_center - offset, ref.grip_center, atol=tol * 10)


def test_degenerate_inputs_raise():
    with pytest.raises(DegenerateShapeError, match='collinear'):
        plan_grasp(np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 2.0], [3.0, 3.0]]))
    with pytest.raises(DegenerateShapeError, match='at least 3 distinct'):
        plan_grasp(np.array([[0.0, 0.0], [1.0, 1.0], [1.0, 1.0]]))
    with pytest.raises(DegenerateShapeError, match='at least 3 distinct'):
        plan_grasp(np.array([[1.0, 1.0]]))
