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

"""The maximum inscribed equilateral triangle against a brute-force oracle and closed forms."""

from grasp_planner_ros.core.errors import DegenerateShapeError, InvalidShapeError
from grasp_planner_ros.core.inscribed import max_contained_side, max_inscribed_triangle
from grasp_planner_ros.core.planar import convex_hull_2d
from grasp_planner_ros.core.tolerances import REL_DUPLICATE, REL_EXACT
from inscribed_oracles import (inscribed_oracle, per_vertex_oracle, random_hull_points,
                               regular_polygon, regularish, star_polygon, thin_polygon)
import numpy as np
import pytest

SEEDS = range(60)
KINDS = ['gauss', 'disc', 'regularish', 'thin', 'star']
#: Distance of a returned point from its edge allowed, per unit of polygon radius.
ON_BOUNDARY = 1e-12


def _hull(kind, seed):
    """Return a seeded random hull of the given kind, centred as the planner centres."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(3, 28))
    if kind in ('gauss', 'disc'):
        pts = random_hull_points(rng, n, kind)
    elif kind == 'regularish':
        pts = regularish(rng, n)
    elif kind == 'thin':
        pts = thin_polygon(rng, n, 10.0 ** rng.uniform(-3.0, -0.5))
    else:
        pts = star_polygon(rng, n)    # grasped through its hull
    return convex_hull_2d(pts - pts.mean(axis=0))


def _segment_distance(p, a, b):
    d = b - a
    t = np.clip(np.dot(p - a, d) / np.dot(d, d), 0.0, 1.0)
    return float(np.linalg.norm(a + t * d - p))


def _angle(v):
    return np.arctan2(v[1], v[0])


def _expected_normal(hull, vertex, point, centroid):
    """Return the documented vertex rule's normal, by angles: nearest the centroid's."""
    h = len(hull)
    e_in = hull[vertex] - hull[vertex - 1]
    e_out = hull[(vertex + 1) % h] - hull[vertex]
    lo = _angle([-e_in[1], e_in[0]])
    width = np.mod(_angle([-e_out[1], e_out[0]]) - lo, 2 * np.pi)   # cone, counter-clockwise
    target = np.mod(_angle(centroid - point) - lo, 2 * np.pi)
    if target <= width:
        best = target
    else:   # outside the cone: the nearer boundary, angles measured both ways round
        best = width if target - width <= 2 * np.pi - target else 0.0
    return np.array([np.cos(lo + best), np.sin(lo + best)])


def check_triangle(hull, tri, rel=REL_EXACT):
    """Assert every documented property of *tri* for *hull* (independent checks)."""
    h = len(hull)
    p, n, side = tri.points, tri.normals, tri.side
    assert np.all(np.isfinite(p)) and np.all(np.isfinite(n)) and np.isfinite(side)
    assert side > 0.0
    unit = 2.0 ** np.round(np.log2(np.max(np.abs(hull))))   # exact rescaling: no overflow
    hull, p, side = hull / unit, p / unit, side / unit
    radius = float(np.max(np.linalg.norm(hull - hull.mean(axis=0), axis=1)))
    sides = np.linalg.norm(p - np.roll(p, -1, axis=0), axis=1)
    assert sides == pytest.approx(np.full(3, side), rel=rel)
    u, w = p[1] - p[0], p[2] - p[0]
    assert u[0] * w[1] - u[1] * w[0] > 0.0                       # counter-clockwise
    assert tri.at_vertex[0] >= 0                                 # a hull vertex is a corner
    centroid = p.mean(axis=0)
    for k in range(3):
        j = int(tri.edges[k])
        a, b = hull[j], hull[(j + 1) % h]
        assert _segment_distance(p[k], a, b) <= ON_BOUNDARY * radius
        assert np.linalg.norm(n[k]) == pytest.approx(1.0, abs=1e-14)
        v = int(tri.at_vertex[k])
        gaps = np.max(np.abs(hull - p[k]), axis=1)
        if v < 0:
            assert np.min(gaps) > REL_DUPLICATE * radius / 2.0
            edge = b - a
            inward = np.array([-edge[1], edge[0]]) / np.linalg.norm(edge)
            assert n[k] == pytest.approx(inward, abs=1e-12)
        else:
            assert j == v and gaps[v] <= REL_DUPLICATE * radius
            assert n[k] == pytest.approx(_expected_normal(hull, v, p[k], centroid), abs=1e-9)
        # Inward: the push direction points into the polygon from the contact.
        assert np.dot(n[k], centroid - p[k]) > 0.0


@pytest.mark.parametrize('kind', KINDS)
@pytest.mark.parametrize('seed', SEEDS)
def test_matches_edge_triple_oracle(kind, seed):
    hull = _hull(kind, seed)
    tri = max_inscribed_triangle(hull)
    expected, _ = inscribed_oracle(hull)
    assert tri.side == pytest.approx(expected, rel=REL_EXACT)
    check_triangle(hull, tri)


@pytest.mark.parametrize('scale', [1e-200, 1e-100, 1e-30, 1e-8, 1e8, 1e30, 1e100, 1e200])
def test_scales(scale):
    for seed in range(8):
        hull = _hull(KINDS[seed % len(KINDS)], 1000 + seed)
        expected, _ = inscribed_oracle(hull)
        tri = max_inscribed_triangle(hull * scale)
        assert tri.side == pytest.approx(expected * scale, rel=REL_EXACT)
        check_triangle(hull * scale, tri)


@pytest.mark.parametrize('offset', [1e3, 1e6, 1e9])
def test_large_offsets(offset):
    rng = np.random.default_rng(11)
    for seed in range(8):
        hull = _hull(KINDS[seed % len(KINDS)], 2000 + seed)
        shift = offset * rng.normal(size=2)
        expected, _ = inscribed_oracle(hull)
        # Coordinates at the offset carry about 1e-16 of it as absolute error.
        tol = 64 * np.finfo(float).eps * offset
        assert max_inscribed_triangle(hull + shift).side == pytest.approx(expected, abs=tol)
        # The planner's path: centre the raw points, then take the hull.
        far = hull + shift
        local = far - far.mean(axis=0)
        assert max_inscribed_triangle(convex_hull_2d(local)).side == pytest.approx(
            expected, abs=tol)


@pytest.mark.parametrize('angle', [0.0, 0.3, np.pi / 4, 2.0])
@pytest.mark.parametrize('side', [1e-6, 1.0, 42.0])
def test_square_closed_form(angle, side):
    sq = side * (np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]) - 0.5)
    rot = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    tri = max_inscribed_triangle(sq @ rot.T)
    # Corner at the origin, B = (1, t), C = (t, 1): 2 (1 - t)^2 = 1 + t^2, t = 2 - sqrt 3.
    assert tri.side == pytest.approx(side * (np.sqrt(6.0) - np.sqrt(2.0)), rel=1e-14)
    assert tri.side == pytest.approx(1.0352761804100830 * side, rel=1e-14)
    check_triangle(sq @ rot.T, tri)


@pytest.mark.parametrize('radius', [1e-9, 1.0, 250.0])
def test_equilateral_triangle_is_its_own(radius):
    rng = np.random.default_rng(3)
    for _ in range(10):
        tri_poly = regular_polygon(3, radius, rng.uniform(0.0, 2.0 * np.pi))
        tri = max_inscribed_triangle(tri_poly)
        assert tri.side == pytest.approx(np.sqrt(3.0) * radius, rel=1e-14)
        assert sorted(tri.at_vertex) == [0, 1, 2]
        check_triangle(tri_poly, tri)


@pytest.mark.parametrize('k', [1, 2, 3, 4, 7, 12, 50, 1000])
def test_regular_3k_gons_give_sqrt3_r(k):
    # Every k-th vertex is an equilateral triangle inscribed in the circumcircle, and no
    # equilateral triangle inside that circle is larger.
    poly = regular_polygon(3 * k, 2.5, 0.1)
    tri = max_inscribed_triangle(poly)
    assert tri.side == pytest.approx(np.sqrt(3.0) * 2.5, rel=1e-13)
    check_triangle(poly, tri)


@pytest.mark.parametrize('n', [4, 5, 7, 8, 10, 11, 13, 16])
def test_regular_polygons_match_oracle(n):
    poly = regular_polygon(n, 1.0, 0.2)
    tri = max_inscribed_triangle(poly)
    assert tri.side == pytest.approx(inscribed_oracle(poly)[0], rel=REL_EXACT)
    # Inside the circumcircle, and at least the 3k-gon bound of its circumcircle's chords.
    assert tri.side <= np.sqrt(3.0) * (1.0 + 1e-15)
    check_triangle(poly, tri)


@pytest.mark.parametrize('length', [2.0 / np.sqrt(3.0), 1.5, 10.0, 1e4])
def test_long_rectangle_gives_the_strip_bound(length):
    # An equilateral triangle in a strip of width 1 has altitude <= 1, so side <= 2/sqrt 3;
    # a base on one long side and the apex on the other attains it (a sliding family: the
    # optimum is not unique, its ends have B on the edge leaving A or C on the entering one).
    rect = np.array([[0.0, 0.0], [length, 0.0], [length, 1.0], [0.0, 1.0]])
    rect = rect - rect.mean(axis=0)
    tri = max_inscribed_triangle(rect)
    assert tri.side == pytest.approx(2.0 / np.sqrt(3.0), rel=1e-14)
    check_triangle(rect, tri)


def test_every_vertex_is_tried():
    # A hull whose unique optimum has its corner at a vertex that is neither the widest
    # angle, nor the farthest from or nearest to the centroid, nor index 0; rolling the
    # vertex order puts that vertex at every position of the enumeration.
    rng = np.random.default_rng(8)
    pts = random_hull_points(rng, 12)
    hull = convex_hull_2d(pts - pts.mean(axis=0))
    h = len(hull)
    per_vertex = np.array([per_vertex_oracle(hull, v) for v in range(h)])
    star = int(np.argmax(per_vertex))
    assert np.sort(per_vertex)[-2] < per_vertex[star] * (1.0 - 1e-3)    # unique, by a margin
    e_out = np.roll(hull, -1, axis=0) - hull
    e_in = hull - np.roll(hull, 1, axis=0)
    turn = np.arctan2(e_in[:, 0] * e_out[:, 1] - e_in[:, 1] * e_out[:, 0],
                      np.einsum('ij,ij->i', e_in, e_out))
    dist = np.linalg.norm(hull - hull.mean(axis=0), axis=1)
    assert star not in (int(np.argmin(turn)), int(np.argmax(dist)), int(np.argmin(dist)), 0)
    for shift in range(h):
        rolled = np.roll(hull, -shift, axis=0)
        tri = max_inscribed_triangle(rolled)
        assert tri.side == pytest.approx(per_vertex[star], rel=REL_EXACT)
        assert (star - shift) % h in {int(v) for v in tri.at_vertex}
        check_triangle(rolled, tri)


def test_triangles_from_equilateral_to_flat():
    # h = 3 with one angle from 60 degrees up to nearly 180 (very obtuse, nearly parallel).
    for height in [np.sqrt(3.0), 1.0, 0.3, 1e-2, 1e-3]:
        for apex in [0.0, 0.3, 0.9, 1.7]:
            poly = np.array([[-1.0, 0.0], [1.0, 0.0], [apex, height]])
            poly = poly - poly.mean(axis=0)
            tri = max_inscribed_triangle(poly)
            assert tri.side == pytest.approx(inscribed_oracle(poly)[0], rel=REL_EXACT)
            check_triangle(poly, tri)


def test_near_degenerate_inputs_stay_finite():
    rng = np.random.default_rng(5)
    cases = [
        # Thousands of nearly collinear vertices (a fine circle, 3000 is a multiple of 3).
        regular_polygon(3000, 1.0),
        # Very thin slivers: nearly parallel long edges.
        np.array([[-1.0, -1e-7], [1.0, -1e-7], [1.0, 1e-7], [-1.0, 1.3e-7]]),
        np.array([[-1.0, 0.0], [1.0, 0.0], [0.2, 1e-6]]),
        # A vertex exactly collinear with its neighbours, and one nearly so.
        np.array([[0.0, 0.0], [0.5, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]) - 0.5,
        np.array([[0.0, 0.0], [0.5, -1e-15], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]) - 0.5,
        # Points on a short arc of a circle (all angles near 180 degrees but two).
        np.column_stack([np.cos(np.linspace(0.0, 0.1, 40)), np.sin(np.linspace(0.0, 0.1, 40))]),
    ]
    cases += [thin_polygon(rng, 30, 1e-6) for _ in range(5)]
    for poly in cases:
        poly = np.asarray(poly, dtype=np.float64)
        tri = max_inscribed_triangle(poly)
        scale = float(np.max(np.abs(poly)))
        assert np.isfinite(tri.side) and 0.0 < tri.side <= 2.0 * np.sqrt(2.0) * scale
        assert np.all(np.isfinite(tri.points)) and np.all(np.isfinite(tri.normals))
        sides = np.linalg.norm(tri.points - np.roll(tri.points, -1, axis=0), axis=1)
        assert sides == pytest.approx(np.full(3, tri.side), rel=1e-6)
    assert max_inscribed_triangle(cases[0]).side == pytest.approx(np.sqrt(3.0), rel=1e-12)
    square = np.sqrt(6.0) - np.sqrt(2.0)
    assert max_inscribed_triangle(cases[3]).side == pytest.approx(square, rel=1e-14)


def test_result_is_read_only():
    tri = max_inscribed_triangle(regular_polygon(5))
    for arr in (tri.points, tri.normals, tri.edges, tri.at_vertex):
        with pytest.raises(ValueError):
            arr[0] = 0
    assert tri.edges.dtype.kind == 'i' and tri.at_vertex.dtype.kind == 'i'
    assert tri.points.shape == (3, 2) and tri.normals.shape == (3, 2)


@pytest.mark.parametrize('bad, error, message', [
    (np.zeros((4, 3)), InvalidShapeError, 'shape'),
    (np.zeros(6), InvalidShapeError, 'shape'),
    (np.array([[0.0, 0.0], [1.0, np.nan], [0.0, 1.0]]), InvalidShapeError, 'NaN'),
    (np.array([[0.0, 0.0], [np.inf, 0.0], [0.0, 1.0]]), InvalidShapeError, 'NaN'),
    (np.array([[0.0, 0.0], [1.0, 0.0]]), DegenerateShapeError, 'at least 3'),
    (np.array([[0.0, 0.0], [0.0, 1.0], [1.0, 0.0]]), InvalidShapeError, 'counter-clockwise'),
    (np.array([[0.0, 0.0], [2.0, 0.0], [1.0, 0.2], [1.0, 1.0]]), InvalidShapeError,
     'convex'),
    (regular_polygon(5)[[0, 2, 4, 1, 3]], InvalidShapeError, 'convex'),   # a pentagram
    (np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 0.0], [0.0, 1.0]]), InvalidShapeError,
     'repeated'),
    (np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]]), DegenerateShapeError, 'zero area'),
    (np.array([[0.0, 0.0], [1e308, 0.0], [0.0, 1e308]]), InvalidShapeError, 'too large'),
])
@pytest.mark.parametrize('solve', [max_inscribed_triangle, max_contained_side])
def test_bad_input_raises(bad, error, message, solve):
    with pytest.raises(error, match=message):
        solve(bad)


@pytest.mark.parametrize('ratio', [2.0 / np.sqrt(3.0), 1.5, 4.0, 50.0])
def test_contained_side_of_a_long_rectangle(ratio):
    # An equilateral triangle of side s is at least s sqrt(3) / 2 wide in every direction,
    # so a strip of width 1 holds none longer than 2 / sqrt(3); one stands on the long side.
    rect = [[0.0, 0.0], [ratio, 0.0], [ratio, 1.0], [0.0, 1.0]]
    assert max_contained_side(rect) == pytest.approx(2.0 / np.sqrt(3.0), rel=1e-12)


@pytest.mark.parametrize('n', [3, 6, 12])
def test_contained_side_of_regular_polygons(n):
    # A regular n-gon with 3 | n holds the triangle on every (n / 3)-th vertex, of side
    # sqrt(3) R, and no larger (that triangle is the largest in the circumscribed circle).
    poly = regular_polygon(n, 2.0, 0.3)
    assert max_contained_side(poly) == pytest.approx(2.0 * np.sqrt(3.0), rel=1e-12)
    assert max_contained_side(poly) >= max_inscribed_triangle(poly).side
