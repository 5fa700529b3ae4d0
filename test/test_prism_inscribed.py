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

"""The maximum inscribed equilateral prism against brute-force oracles and known answers."""

import functools
import math
import os

from grasp_planner_ros.core.errors import (DegenerateShapeError, InvalidParameterError,
                                           InvalidShapeError)
from grasp_planner_ros.core.inscribed import max_contained_side
from grasp_planner_ros.core.planar import convex_hull_2d
from grasp_planner_ros.core.prism import inscribed
from grasp_planner_ros.core.prism.inscribed import max_inscribed_prism
import numpy as np
from prism_inscribed_oracles import (box, cube, octahedron, polygon_contained,
                                     polygon_inscribed, prism_inscribed_oracle,
                                     random_polytope, section, tetrahedron)
import pytest
from scipy.spatial import ConvexHull
from scipy.spatial.transform import Rotation

#: The shared meshes, next to the repository (absent: their tests are skipped).
MESH_DIR = os.path.join(os.path.dirname(__file__), '..', '..', 'shared', 'meshes')
#: Geometric checks of a returned triangle, relative to the shape's vertex radius.
REL_CHECK = 1e-9
#: Agreement of the module's side with the oracle's achieved side: both are exact section
#: values, but the oracle treats points within 1e-12 of a plane as on it.
REL_ORACLE = 1e-9
#: The LP oracle of the contained triangle is feasible only to HiGHS's tolerance.
REL_LP = 1e-6

SMALL = {
    'tetrahedron': tetrahedron,
    'cube': cube,
    'octahedron': octahedron,
    'box 1x2x3': lambda: box((1.0, 2.0, 3.0)),
    'flat box': lambda: box((1.0, 1.0, 0.3)),
}
SMALL.update({f'random {seed}': functools.partial(random_polytope, seed) for seed in range(5)})


@functools.lru_cache(maxsize=None)
def _oracle(name):
    return prism_inscribed_oracle(SMALL[name]())


@functools.lru_cache(maxsize=None)
def _solve(name):
    return max_inscribed_prism(SMALL[name]())


def check_prism(vertices, sol):
    """Assert the triangle is equilateral, on the hull's boundary, pushes unit and inward."""
    v = np.asarray(vertices, dtype=float)
    radius = float(np.linalg.norm(v, axis=1).max())
    tol = REL_CHECK * radius
    p, pushes, axis = sol.points, sol.pushes, sol.axis
    assert p.shape == (3, 3) and pushes.shape == (3, 3) and axis.shape == (3,)
    assert np.isfinite(sol.side) and sol.side > 0.0
    assert sol.upper_bound >= sol.side
    sides = np.linalg.norm(p - np.roll(p, -1, axis=0), axis=1)
    np.testing.assert_allclose(sides, sol.side, rtol=REL_CHECK)
    assert np.linalg.norm(axis) == pytest.approx(1.0, abs=1e-12)
    # In the grip plane, counter-clockwise about the axis.
    np.testing.assert_allclose((p - p[0]) @ axis, 0.0, atol=tol)
    assert np.cross(p[1] - p[0], p[2] - p[0]) @ axis > 0.0
    # Inside the hull and on its boundary (some facet tight).
    eq = ConvexHull(v).equations
    excess = p @ eq[:, :3].T + eq[:, 3]
    assert excess.max() <= tol
    assert np.all(excess.max(axis=1) >= -tol)
    # Pushes: unit, in the plane, inward normals of the section at the contacts.
    np.testing.assert_allclose(np.linalg.norm(pushes, axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(pushes @ axis, 0.0, atol=1e-12)
    poly, basis = section(v, axis, float(np.mean(p @ axis)))
    assert poly is not None
    lifted = poly @ basis + float(np.mean(p @ axis)) * axis
    for contact, push in zip(p, pushes):
        assert np.min((lifted - contact) @ push) >= -tol


@pytest.mark.parametrize('name', sorted(SMALL))
def test_small_polytopes_against_the_oracle(name):
    v = SMALL[name]()
    sol = _solve(name)
    check_prism(v, sol)
    expected, _ = _oracle(name)
    # The module is at least as good as the dense search, and its bound is above both.
    assert sol.side >= expected * (1.0 - REL_ORACLE)
    assert sol.upper_bound >= expected
    assert sol.upper_bound <= sol.side * (1.0 + inscribed.DEFAULT_RELATIVE_GAP) or (
        sol.cells >= inscribed.DEFAULT_MAX_CELLS)


def test_tetrahedron_face_is_the_maximum():
    # Every two points of a regular tetrahedron of edge 1 are at most 1 apart (its
    # diameter is the edge), so no triangle beats a face, and the face is found.
    sol = _solve('tetrahedron')
    assert sol.side == pytest.approx(1.0, rel=1e-12)
    assert sol.upper_bound >= 1.0
    assert _oracle('tetrahedron')[0] == pytest.approx(1.0, rel=REL_ORACLE)


def test_cube_corner_triangle():
    # The triangle through the three neighbours of a corner has side sqrt 2; the oracle
    # finds nothing better, and the certified bound leaves at most the gap above it.
    sol = _solve('cube')
    assert sol.side == pytest.approx(math.sqrt(2.0), rel=1e-12)
    assert _oracle('cube')[0] == pytest.approx(math.sqrt(2.0), rel=REL_ORACLE)
    assert math.sqrt(2.0) <= sol.upper_bound <= math.sqrt(2.0) * (
        1.0 + inscribed.DEFAULT_RELATIVE_GAP)
    corners = np.sort(np.abs(sol.points), axis=None)
    np.testing.assert_allclose(corners, 0.5, atol=1e-9)   # at cube vertices


def test_octahedron_square_section():
    # The octahedron's equator is a square of side sqrt 2, whose largest inscribed
    # triangle has side sqrt 2 (sqrt 6 - sqrt 2): better than a face (sqrt 2).
    sol = _solve('octahedron')
    expected = math.sqrt(2.0) * (math.sqrt(6.0) - math.sqrt(2.0))
    assert sol.side == pytest.approx(expected, rel=1e-9)
    assert _oracle('octahedron')[0] == pytest.approx(expected, rel=REL_ORACLE)


@pytest.mark.parametrize('subdivisions', [2, 3])
def test_sphere_like_mesh(subdivisions):
    trimesh = pytest.importorskip('trimesh')
    radius = 0.7
    mesh = trimesh.creation.icosphere(subdivisions=subdivisions, radius=radius)
    v = np.asarray(mesh.vertices)
    sol = max_inscribed_prism(v)
    check_prism(v, sol)
    # H lies in the ball of the vertices (no triangle beats sqrt 3 r) and holds the ball
    # of its smallest facet distance, whose great discs hold triangles of sqrt 3 r_in.
    inner = float(-ConvexHull(v).equations[:, 3].max())
    assert sol.side <= math.sqrt(3.0) * radius
    assert sol.upper_bound >= math.sqrt(3.0) * inner
    assert sol.side >= math.sqrt(3.0) * inner * (1.0 - 2e-2)
    assert sol.side == pytest.approx(math.sqrt(3.0) * radius, rel=1e-2)


def test_triangular_prism_beats_its_end_face():
    # Equilateral end faces of side 2, height 0.5: the faces are sections with a triangle
    # of side 2, but a tilted section does better, and the oracle's search agrees.
    ring = np.array([[math.cos(a), math.sin(a)] for a in 2 * np.pi * np.arange(3) / 3])
    ring *= 2.0 / math.sqrt(3.0)
    v = np.vstack([np.c_[ring, np.full(3, z)] for z in (-0.25, 0.25)])
    sol = max_inscribed_prism(v)
    check_prism(v, sol)
    expected = _oracle_of(v)
    assert sol.side >= expected * (1.0 - REL_ORACLE)
    assert sol.upper_bound >= expected
    assert sol.side > 2.0 and abs(sol.axis[2]) < 1.0 - 1e-3


def _oracle_of(v):
    return prism_inscribed_oracle(v, directions=120, heights=10, polish=2)[0]


def test_bound_intervals_agree_under_rotation():
    # The cells are aligned with the frame, so a rotated copy takes another path; both
    # certified intervals [side, upper_bound] must hold the same optimum.
    v = random_polytope(7)
    a = max_inscribed_prism(v)
    b = max_inscribed_prism(v @ Rotation.from_rotvec([0.3, -0.7, 0.2]).as_matrix().T)
    assert a.side <= b.upper_bound and b.side <= a.upper_bound


def test_deterministic():
    v = random_polytope(3)
    a, b = max_inscribed_prism(v), max_inscribed_prism(v)
    assert a.side == b.side and a.upper_bound == b.upper_bound and a.cells == b.cells
    np.testing.assert_array_equal(a.points, b.points)


def test_budget_is_in_cells():
    v = random_polytope(1)
    small = max_inscribed_prism(v, relative_gap=1e-12, max_cells=300)
    large = max_inscribed_prism(v, relative_gap=1e-12, max_cells=600)
    assert small.cells < 300 + 8 and large.cells < 600 + 8   # one split past the budget
    assert large.upper_bound <= small.upper_bound
    assert small.upper_bound >= large.side and large.upper_bound >= small.side


def test_result_is_read_only():
    sol = _solve('cube')
    for arr in (sol.points, sol.pushes, sol.axis):
        with pytest.raises(ValueError):
            arr[0] = 1.0


@pytest.mark.parametrize('bad, error', [
    (np.zeros((5, 2)), InvalidShapeError),
    (np.full((5, 3), np.nan), InvalidShapeError),
    (np.zeros((0, 3)), InvalidShapeError),
    (np.eye(3), DegenerateShapeError),
    (np.c_[np.random.default_rng(0).normal(size=(20, 2)), np.zeros(20)], DegenerateShapeError),
])
def test_bad_shapes(bad, error):
    with pytest.raises(error):
        max_inscribed_prism(bad)


@pytest.mark.parametrize('kwargs', [
    {'relative_gap': 0.0}, {'relative_gap': -1.0}, {'relative_gap': float('nan')},
    {'relative_gap': True}, {'relative_gap': '1e-3'}, {'max_cells': 0},
    {'max_cells': 1.5}, {'max_cells': True},
])
def test_bad_parameters(kwargs):
    with pytest.raises(InvalidParameterError):
        max_inscribed_prism(cube(), **kwargs)


# The planar ingredients of the bound, against their own oracles.

def _isosceles(base_angle):
    return np.array([[0.0, 0.0], [1.0, 0.0], [0.5, 0.5 * math.tan(base_angle)]])


def test_contained_exceeds_inscribed_in_an_isosceles_triangle():
    # Base angles above 60 degrees: the triangle on the base (side 1, apex inside) is
    # contained, while the best with all vertices on the boundary is shorter.
    poly = _isosceles(math.radians(60.0) + 0.1)
    assert polygon_inscribed(poly)[0] == pytest.approx(
        math.sin(math.pi / 3 + 0.1) / math.sin(math.pi / 3 + 0.2), rel=1e-12)
    assert max_contained_side(poly) == pytest.approx(1.0, rel=1e-12)
    assert polygon_contained(poly) == pytest.approx(1.0, rel=REL_LP)


def _named_polygons():
    shapes = {f'rectangle {r}': [[0, 0], [r, 0], [r, 1], [0, 1]] for r in (1.0, 1.1, 1.5, 4.0)}
    shapes.update({f'regular {k}': [[math.cos(a), math.sin(a)]
                                    for a in 2 * np.pi * np.arange(k) / k]
                   for k in (3, 5, 6, 8, 12)})
    shapes.update({f'isosceles {deg}': _isosceles(math.radians(deg)).tolist()
                   for deg in (50, 61, 70, 80, 89)})
    shapes['trapezoid'] = [[0, 0], [3, 0], [2, 1], [1, 1]]
    shapes['kite'] = [[0, 0], [1, -0.3], [2.5, 0], [1, 0.3]]
    return shapes


def _random_polygon(seed):
    rng = np.random.default_rng(seed)
    count = int(rng.integers(3, 12))
    return rng.normal(size=(count, 2)) * [1.0, rng.uniform(0.1, 1.0)]


@pytest.mark.parametrize('name', [f'random {seed}' for seed in range(12)]
                         + sorted(_named_polygons()))
def test_contained_side_matches_the_lp(name):
    # Parallel edges (rectangles, even regular polygons) exercise the edge-edge double
    # normals, isosceles triangles with base angles above 60 degrees the interior apex.
    pts = np.asarray(_named_polygons().get(name) or _random_polygon(int(name.split()[-1])),
                     dtype=float)
    poly = convex_hull_2d(pts - pts.mean(axis=0))
    value = max_contained_side(poly)
    assert value >= polygon_inscribed(poly)[0] * (1.0 - 1e-12)
    assert value == pytest.approx(polygon_contained(poly), rel=REL_LP)


def test_planar_oracle_known_values():
    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    assert polygon_inscribed(square)[0] == pytest.approx(math.sqrt(6) - math.sqrt(2), rel=1e-12)
    hexagon = np.array([[math.cos(a), math.sin(a)] for a in np.pi / 3 * np.arange(6)])
    assert polygon_inscribed(hexagon)[0] == pytest.approx(math.sqrt(3.0), rel=1e-12)


# The shared meshes: every one finishes with a valid, certified triangle.

def _mesh_paths():
    if not os.path.isdir(MESH_DIR):
        return [None]
    return sorted(os.path.join(MESH_DIR, f) for f in os.listdir(MESH_DIR)
                  if f.endswith('.obj'))


@pytest.mark.parametrize('path', _mesh_paths())
def test_real_meshes(path):
    if path is None:
        pytest.skip(f'no meshes at {MESH_DIR}')
    trimesh = pytest.importorskip('trimesh')
    from grasp_planner_ros.core.hull import hull_vertices
    pts = np.asarray(trimesh.load(path, force='mesh').vertices, dtype=float)
    pts = pts - pts.mean(axis=0)
    v, _ = hull_vertices(pts, float(np.linalg.norm(pts, axis=1).max()))
    sol = max_inscribed_prism(v)
    check_prism(v, sol)
    assert sol.cells <= inscribed.DEFAULT_MAX_CELLS + 8
