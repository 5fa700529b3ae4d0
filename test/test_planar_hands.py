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

"""The planar searches under hand limits against brute-force oracles."""

import math

from grasp_planner_ros.core import planar
from grasp_planner_ros.core.hand import ContactLimits, select_distinct
from grasp_planner_ros.core.planar_hands import best_chords, best_triangles, double_normals_2d
from grasp_planner_ros.core.tolerances import REL_EXACT
import numpy as np
from oracles import random_convex
import planar_hand_oracles as orc
import pytest

KINDS = ['convex', 'rectangle', 'regular', 'symmetric', 'injected']
THIRD = 2.0 * np.pi / 3.0


def _ellipse(rng, angles):
    axes = rng.uniform(0.3, 4.0, 2)
    rot = rng.uniform(0.0, 2.0 * np.pi)
    c, s = np.cos(rot), np.sin(rot)
    pts = np.column_stack([axes[0] * np.cos(angles), axes[1] * np.sin(angles)])
    return pts @ np.array([[c, s], [-s, c]])


def _points(kind, rng, most=40):
    if kind == 'convex':
        return random_convex(rng, int(rng.integers(3, most)))
    if kind == 'rectangle':
        w, h = rng.uniform(0.2, 5.0, 2)
        return np.array([[0, 0], [w, 0], [w, h], [0, h]]) @ _rotation(rng)
    if kind == 'regular':
        n = int(rng.integers(3, 17))
        return rng.uniform(0.1, 10.0) * np.column_stack(
            [np.cos(2 * np.pi * np.arange(n) / n), np.sin(2 * np.pi * np.arange(n) / n)]
        ) @ _rotation(rng)
    base = np.sort(rng.uniform(0.0, np.pi if kind == 'symmetric' else 2 * np.pi,
                               int(rng.integers(2, most // 2))))
    if kind == 'symmetric':            # centrally symmetric: every edge has a twin
        angles = np.concatenate([base, base + np.pi])
    else:                              # a few edges get an antiparallel twin
        pick = rng.choice(len(base) - 1, size=min(2, len(base) - 1), replace=False) \
            if len(base) > 1 else []
        twins = [base[i + d] + np.pi for i in pick for d in (0, 1)]
        angles = np.concatenate([base, twins])
    return _ellipse(rng, angles) + rng.normal(size=2)


def _rotation(rng):
    r = rng.uniform(0.0, 2.0 * np.pi)
    return np.array([[np.cos(r), np.sin(r)], [-np.sin(r), np.cos(r)]])


def _hull(kind, seed, most=40):
    rng = np.random.default_rng(seed)
    pts = _points(kind, rng, most)
    return planar.convex_hull_2d(pts - pts.mean(axis=0)), rng


def _scale(hull):
    return float(np.max(np.linalg.norm(hull, axis=1)))


def _same_chords(mine, theirs, tol):
    """Each chord (2, 2) of *theirs* matches a distinct chord of *mine*, either order."""
    used = np.zeros(len(mine), dtype=bool)
    for c in theirs:
        d = np.minimum(np.max(np.abs(mine - c), axis=(1, 2)),
                       np.max(np.abs(mine - c[::-1]), axis=(1, 2)))
        d[used] = np.inf
        j = int(np.argmin(d))
        assert d[j] <= tol, (c, mine)
        used[j] = True


@pytest.mark.parametrize('kind', KINDS)
@pytest.mark.parametrize('seed', range(60))
def test_double_normals_match_definition(kind, seed):
    hull, _ = _hull(kind, seed)
    lengths, contacts = double_normals_2d(hull)
    want_len, want = orc.double_normals_oracle(hull)
    tol = REL_EXACT * _scale(hull)
    assert len(lengths) == len(want_len)
    assert np.allclose(np.sort(lengths), np.sort(want_len), rtol=0.0, atol=tol)
    assert np.allclose(lengths, np.linalg.norm(contacts[:, 0] - contacts[:, 1], axis=1))
    _same_chords(contacts, want, tol)
    diameter = planar.max_chord(hull).length
    assert lengths.max() == pytest.approx(diameter, rel=1e-12)


def test_known_double_normals():
    # Rectangle 2 x 1: two diagonals and the two mid-lines (middle of each edge overlap).
    rect = planar.convex_hull_2d(np.array([[-1.0, -0.5], [1, -0.5], [1, 0.5], [-1, 0.5]]))
    lengths, contacts = double_normals_2d(rect)
    assert np.allclose(np.sort(lengths), [1.0, 2.0, math.sqrt(5), math.sqrt(5)])
    mids = contacts[np.abs(lengths - 1.0) < 1e-12][0]
    assert np.allclose(np.sort(mids[:, 1]), [-0.5, 0.5]) and np.allclose(mids[:, 0], 0.0)
    # Offset parallel edges: overlap [1, 2] of the x axis, middle at 1.5.
    trap = planar.convex_hull_2d(np.array([[0.0, 0], [2, 0], [3, 1], [1, 1]]))
    lengths, contacts = double_normals_2d(trap)
    sel = contacts[np.abs(lengths - 1.0) < 1e-12]
    assert len(sel) == 1 and np.allclose(sel[0][:, 0], 1.5)
    # Equilateral triangle: the three altitudes (feet at the edge midpoints) and the three
    # sides (an acute triangle's side is in both end points' normal cones).
    tri = planar.convex_hull_2d(np.array([[1.0, 0], [-0.5, 0.75 ** 0.5], [-0.5, -0.75 ** 0.5]]))
    lengths, _ = double_normals_2d(tri)
    assert np.allclose(np.sort(lengths), [1.5] * 3 + [3 ** 0.5] * 3)


def _check_greedy(sizes, sets, pool_sizes, pool_sets, k, sep, rel):
    """
    *sizes*/*sets* are a greedy distinct choice from the pool under some order of its ties.

    Each pick is in the pool, at least *sep* from the earlier picks, and no pool member
    distinct from all earlier picks is longer (beyond *rel*); a short list leaves nothing.
    """
    assert len(sizes) <= k
    assert list(sizes) == sorted(sizes, reverse=True)
    scale = max(pool_sizes)
    for i, (size, pick) in enumerate(zip(sizes, sets)):
        assert min(orc.hausdorff(pick, p) for p in pool_sets) <= rel * scale
        assert all(orc.hausdorff(pick, sets[j]) >= sep for j in range(i))
        free = [s for s, p in zip(pool_sizes, pool_sets)
                if all(orc.hausdorff(p, sets[j]) >= sep * (1 + 1e-9) for j in range(i))]
        assert size >= max(free) - rel * scale
    if len(sizes) < k:
        assert all(any(orc.hausdorff(p, q) < sep * (1 + 1e-9) for q in sets) for p in pool_sets)


def _limits(rng, hull, lengths, kind):
    """Random opening range and plane, sometimes infeasible; (ContactLimits, oracle dict)."""
    lo_q, hi_q = np.sort(rng.uniform(-0.2, 1.2, 2))
    span = lengths.max() - lengths.min()
    low = max(0.0, lengths.min() + lo_q * span) if rng.random() < 0.6 else 0.0
    high = lengths.min() + hi_q * span if rng.random() < 0.7 else math.inf
    high = max(high, low)
    normal, offset = None, 0.0
    if rng.random() < 0.5:
        a = rng.uniform(0.0, 2 * np.pi)
        normal = np.array([np.cos(a), np.sin(a)])
        proj = hull @ normal
        frac = rng.uniform(0.0, 0.5) if rng.random() < 0.75 else rng.uniform(0.5, 1.05)
        offset = -(proj.min() + frac * (proj.max() - proj.min()))
    if kind == 'max_span':
        low, high = 0.0, math.inf
    slack = 1e-12 * _scale(hull)
    lim = {'min_opening': low, 'max_opening': high, 'max_span': math.inf, 'normal': normal,
           'offset': offset, 'slack': slack}
    return ContactLimits(low, high, math.inf, normal, offset, slack), lim


def _expected_chord_reason(hull, lim):
    """(limit name, nearest value) the reason must give, from the oracle's double normals."""
    lengths, contacts = orc.double_normals_oracle(hull)
    in_range = orc.chord_ok(lengths, lim)
    low = np.min(orc.heights(contacts, lim), axis=1)
    above = low >= -lim['slack']
    if in_range.any():
        return 'support_plane', -low[in_range].max()
    if not above.any():     # both bind: the reason names the plane and the range
        return 'support_plane', -low.max()
    usable = lengths[above]
    if lim['max_opening'] < usable.min():
        return 'max_opening', usable.min()
    if lim['min_opening'] > usable.max():
        return 'min_opening', usable.max()
    return 'opening range', usable[usable < lim['min_opening']].max()


@pytest.mark.parametrize('seed', range(300))
def test_best_chords_match_brute_force(seed):
    hull, rng = _hull(KINDS[seed % len(KINDS)], seed + 1000)
    all_len, _ = orc.double_normals_oracle(hull)
    limits, lim = _limits(rng, hull, all_len, 'opening')
    k = int(rng.integers(1, 6))
    sep = rng.uniform(0.0, 0.3) * _scale(hull)
    got = best_chords(hull, limits, k, sep)
    want_len, want = orc.chord_list_oracle(hull, lim)
    if len(want_len) == 0:
        assert got.grasps == () and got.upper_bound is None
        name, value = _expected_chord_reason(hull, lim)
        assert name in got.reason and f'{value:.6g}' in got.reason, got.reason
        assert '\n' not in got.reason
        return
    assert got.reason is None
    assert got.upper_bound == pytest.approx(want_len[0], rel=REL_EXACT)
    _check_greedy([g.size for g in got.grasps], [g.contacts for g in got.grasps],
                  want_len, list(want), k, sep, REL_EXACT)
    for g in got.grasps:
        push = (g.contacts[1] - g.contacts[0]) / g.size
        assert np.allclose(g.normals, [push, -push]) and g.extra == {}


@pytest.mark.parametrize('seed', range(100))
def test_chord_candidate_lists_on_small_polygons(seed):
    hull, rng = _hull(KINDS[seed % len(KINDS)], seed + 5000, most=12)
    lengths, contacts = orc.double_normals_oracle(hull)
    limits, lim = _limits(rng, hull, lengths, 'opening')
    got = best_chords(hull, limits, 1000, 0.0)
    want_len, want = orc.chord_list_oracle(hull, lim)
    assert len(got.grasps) == len(want_len)
    if len(want_len):
        assert np.allclose([g.size for g in got.grasps], want_len, rtol=REL_EXACT)
        _same_chords(np.array([g.contacts for g in got.grasps]), want,
                     REL_EXACT * _scale(hull))


def _triangle_limits(rng, hull):
    triples, _, length = orc.support_triples(hull)
    spans = np.array([max(np.linalg.norm(hull[t[a]] - hull[t[b]])
                          for a, b in ((0, 1), (1, 2), (0, 2))) for t in triples])
    lowest = spans.min() * (rng.uniform(0.5, 1.0) if rng.random() < 0.2 else 1.0)
    max_span = rng.uniform(lowest, spans.max() * 1.05) if rng.random() < 0.7 else math.inf
    normal, offset = None, 0.0
    if rng.random() < 0.5:
        a = rng.uniform(0.0, 2 * np.pi)
        normal = np.array([np.cos(a), np.sin(a)])
        proj = hull @ normal
        frac = rng.uniform(-0.05, 0.15) if rng.random() < 0.75 else rng.uniform(0.15, 0.8)
        offset = -(proj.min() + frac * (proj.max() - proj.min()))
    slack = 1e-12 * _scale(hull)
    lim = {'min_opening': 0.0, 'max_opening': math.inf, 'max_span': max_span,
           'normal': normal, 'offset': offset, 'slack': slack}
    return ContactLimits(0.0, math.inf, max_span, normal, offset, slack), lim


def _check_triangle(g, hull):
    u = -g.normals
    assert np.allclose(np.linalg.norm(u, axis=1), 1.0)
    th = g.extra['theta']
    assert np.allclose(u, [[np.cos(th + k * THIRD), np.sin(th + k * THIRD)] for k in range(3)])
    # Each contact is a hull vertex supporting its side: the triangle circumscribes.
    assert all(np.min(np.linalg.norm(hull - c, axis=1)) == 0.0 for c in g.contacts)
    offs = np.einsum('ij,ij->i', u, g.contacts)
    assert np.all(hull @ u.T <= offs + 1e-9 * _scale(hull))
    assert g.size == g.extra['outer_side']
    assert g.size == pytest.approx(2 / np.sqrt(3) * offs.sum(), rel=1e-12)


@pytest.mark.parametrize('seed', range(300))
def test_best_triangle_matches_triple_oracle(seed):
    hull, rng = _hull(KINDS[seed % len(KINDS)], seed + 2000, most=30)
    limits, lim = _triangle_limits(rng, hull)
    got = best_triangles(hull, limits, 1, 0.0)
    want = orc.triangle_by_triples(hull, lim)
    if want == -np.inf:
        assert got.grasps == ()
        triples, _, length = orc.support_triples(hull)
        pts = hull[triples]
        low = np.min(orc.heights(pts, lim), axis=1)
        spans = np.max(np.linalg.norm(pts - np.roll(pts, 1, axis=1), axis=2), axis=1)
        fits = spans <= lim['max_span'] + lim['slack']
        above = low >= -lim['slack']
        if fits.any():          # the plane binds: the best triple within the span
            assert 'support_plane' in got.reason and f'{-low[fits].max():.6g}' in got.reason
        elif not above.any():   # both bind
            assert 'support_plane' in got.reason and f'{-low.max():.6g}' in got.reason
            assert 'max_span' in got.reason
        else:
            shortest = spans[above].min()
            assert 'max_span' in got.reason and f'{shortest:.6g}' in got.reason, got.reason
        return
    assert got.grasps[0].size == pytest.approx(want, rel=REL_EXACT)
    assert orc.triangle_ok(got.grasps[0].contacts, lim)
    _check_triangle(got.grasps[0], hull)


@pytest.mark.parametrize('seed', range(100))
def test_best_triangle_matches_angle_oracle(seed):
    hull, rng = _hull(KINDS[seed % len(KINDS)], seed + 3000, most=24)
    limits, lim = _triangle_limits(rng, hull)
    got = best_triangles(hull, limits, 1, 0.0)
    want = orc.triangle_by_angles(hull, lim)
    if want == -np.inf:
        assert got.grasps == ()
        return
    # The grid misses an interior peak by O(step^2): the oracle is a tight lower bound.
    assert got.grasps[0].size >= want * (1 - 1e-13)
    assert got.grasps[0].size == pytest.approx(want, rel=REL_EXACT)


@pytest.mark.parametrize('seed', range(150))
def test_triangle_candidate_lists_are_the_local_maxima(seed):
    hull, rng = _hull(KINDS[seed % len(KINDS)], seed + 4000, most=12)
    limits, lim = _triangle_limits(rng, hull)
    got = best_triangles(hull, limits, 1000, 0.0)
    want = orc.triangle_local_maxima(hull, lim)
    assert len(got.grasps) == len(want)
    sizes = [g.size for g in got.grasps]
    assert sizes == sorted(sizes, reverse=True)
    used = set()
    for side, theta, contacts in want:      # match each oracle maximum (ties in any order)
        match = [i for i, g in enumerate(got.grasps) if i not in used
                 and abs(g.size - side) <= REL_EXACT * side
                 and _angle_gap(g.extra['theta'], theta) <= 1e-9
                 and orc.hausdorff(g.contacts, contacts) <= 1e-12 * _scale(hull)]
        assert match, (side, theta)
        used.add(match[0])
    for g in got.grasps:
        _check_triangle(g, hull)
    # With a separation, the list is a greedy choice among the local maxima.
    sep = rng.uniform(0.05, 0.5) * _scale(hull)
    k = int(rng.integers(1, 5))
    few = best_triangles(hull, limits, k, sep).grasps
    if want:
        _check_greedy([g.size for g in few], [g.contacts for g in few],
                      [w[0] for w in want], [w[2] for w in want], k, sep, REL_EXACT)


def _angle_gap(a, b):
    d = abs(np.mod(a, THIRD) - np.mod(b, THIRD))
    return min(d, THIRD - d)


@pytest.mark.parametrize('seed', range(100))
def test_no_limit_is_todays_answer(seed):
    hull, _ = _hull('convex', seed + 6000, most=200)
    tri = planar.max_circumscribing_triangle(hull)
    got = best_triangles(hull, ContactLimits(), 1, 0.0).grasps[0]
    assert got.size == pytest.approx(tri.outer_side, rel=1e-12)
    # The same contacts; the finger order may start a third of a turn later.
    assert any(np.array_equal(np.roll(got.contacts, r, axis=0), hull[tri.indices])
               for r in range(3))
    assert _angle_gap(got.extra['theta'], tri.theta) <= 1e-12
    assert 0.0 <= got.extra['theta'] < THIRD
    chord = planar.max_chord(hull)
    best = best_chords(hull, ContactLimits(), 1, 0.0).grasps[0]
    assert best.size == pytest.approx(chord.length, rel=1e-12)
    _same_chords(best.contacts[None], hull[chord.indices][None], 1e-9 * _scale(hull))


def test_reasons_name_the_limit_and_the_nearest_value():
    square = planar.convex_hull_2d(np.array([[-1.0, -1], [1, -1], [1, 1], [-1, 1]]))
    # Double normals: the mid-lines (2) and the diagonals (2.82843).
    got = best_chords(square, ContactLimits(max_opening=1.5), 1, 0.0)
    assert got.reason == 'max_opening 1.5 is below the shortest double normal, 2'
    got = best_chords(square, ContactLimits(min_opening=3.0), 1, 0.0)
    assert got.reason == 'min_opening 3 is above the longest double normal, 2.82843'
    got = best_chords(square, ContactLimits(min_opening=2.1, max_opening=2.5), 1, 0.0)
    assert 'opening range' in got.reason and '2 and 2.82843' in got.reason
    # Contacts must be 0.5 above y = 0 (clearance folded in): the horizontal mid-line,
    # ends at y = 0, is the nearest miss.
    plane = ContactLimits(plane_normal=np.array([0.0, 1.0]), plane_offset=-0.5)
    got = best_chords(square, plane, 1, 0.0)
    assert 'support_plane' in got.reason and '0.5 short' in got.reason
    got = best_triangles(square, plane, 1, 0.0)
    assert 'support_plane' in got.reason and got.grasps == ()
    got = best_triangles(square, ContactLimits(max_span=0.5), 1, 0.0)
    assert got.reason.startswith('max_span 0.5 is below the shortest span')
    # Contacts 0.1 above the middle: every double normal has an end at y <= 0.
    high = ContactLimits(plane_normal=np.array([0.0, 1.0]), plane_offset=-0.1)
    got = best_chords(square, high, 1, 0.0)
    assert got.grasps == () and '0.1 short' in got.reason
    # At the middle itself the horizontal mid-line is allowed (its ends are on the plane).
    half = ContactLimits(plane_normal=np.array([0.0, 1.0]), plane_offset=0.0)
    assert [g.size for g in best_chords(square, half, 3, 0.0).grasps] == [2.0]


def test_opening_window_picks_the_longest_inside():
    rect = planar.convex_hull_2d(np.array([[-2.0, -0.5], [2, -0.5], [2, 0.5], [-2, 0.5]]))
    got = best_chords(rect, ContactLimits(max_opening=3.0), 2, 0.1)
    assert [g.size for g in got.grasps] == [1.0]    # only the short mid-line fits
    got = best_chords(rect, ContactLimits(max_opening=4.0), 5, 0.1)
    assert [g.size for g in got.grasps] == [4.0, 1.0]
    full = best_chords(rect, ContactLimits(), 5, 0.1)
    assert [g.size for g in full.grasps] == pytest.approx([17 ** 0.5, 17 ** 0.5, 4.0, 1.0])


@pytest.mark.parametrize('seed', range(10))
def test_lists_are_select_distinct_of_the_full_ranking(seed):
    # Near-circles have a local maximum per piece: the partial ranking and the pre-filter
    # must give exactly select_distinct over the full ranked list.
    rng = np.random.default_rng(seed + 7000)
    a = np.sort(rng.uniform(0.0, 2 * np.pi, 600))
    pts = np.column_stack([np.cos(a), np.sin(a)]) * rng.uniform(0.5, 2.0)
    hull = planar.convex_hull_2d(pts - pts.mean(axis=0))
    lim = ContactLimits(plane_normal=np.array([0.0, 1.0]), plane_offset=0.7 * _scale(hull),
                        slack=1e-12)
    for search in (best_chords, best_triangles):
        full = search(hull, lim, 10 ** 6, 0.0).grasps
        assert len(full) > 30
        for k, sep in ((1, 0.0), (3, 0.05), (10, 0.2), (40, 0.5)):
            sep *= _scale(hull)
            got = search(hull, lim, k, sep).grasps
            want = select_distinct(full, k, sep)
            assert len(got) == len(want)
            for g, w in zip(got, want):
                assert np.array_equal(g.contacts, w.contacts) and g.size == w.size
