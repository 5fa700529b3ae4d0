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

"""
Tests of grasp_planner_ros.quality against hand-derived answers and independent LPs.

The oracles below share no code with the module: they parametrise finger forces by
friction-cone edge multipliers (the module uses normal and tangential components), work in
the raw input frame without scaling, and use scipy's qhull for polygons (the module has its
own hull).
"""

import dataclasses
import math

from grasp_planner_ros.core.errors import InvalidParameterError, InvalidShapeError
from grasp_planner_ros.core.quality import evaluate_grasp, GraspEvaluation, q1_category_guaranteed
from hypothesis import given, settings
from hypothesis import strategies as st
import numpy as np
import pytest
from scipy.optimize import linprog
from scipy.spatial import ConvexHull

NORMS = ('l1', 'linf')
#: Directions sampled by the brute-force Q1 oracle.
ORACLE_DIRECTIONS = 144
#: Agreement demanded between an exact value and an independent LP oracle.
LP_RTOL = 1e-7
LP_ATOL = 1e-8


# ------------------------------------------------------------------------------------------
# Independent oracles
# ------------------------------------------------------------------------------------------

def _unit(deg):
    rad = np.radians(deg)
    return np.array([np.cos(rad), np.sin(rad)])


def _edges(normals, mu):
    """Friction-cone edges (2k, 2) ordered [plus..., minus...] and their finger index."""
    n = np.asarray(normals, dtype=float)
    n = n / np.linalg.norm(n, axis=1)[:, None]
    t = np.column_stack([-n[:, 1], n[:, 0]])
    k = len(n)
    return np.vstack([n + mu * t, n - mu * t]), np.concatenate([np.arange(k), np.arange(k)])


def _norm_rows(finger, k, norm):
    """Inequality rows (on edge multipliers) of the unit finger-force-norm constraint."""
    if norm == 'l1':
        return np.ones((1, 2 * k)), np.ones(1)
    rows = np.zeros((k, 2 * k))
    rows[finger, np.arange(2 * k)] = 1.0
    return rows, np.ones(k)


def oracle_q1_ray(normals, mu, norm, direction):
    """Largest s such that s * direction is a reachable force (LP over edge multipliers)."""
    e, finger = _edges(normals, mu)
    k = len(normals)
    m = 2 * k
    a_ub, b_ub = _norm_rows(finger, k, norm)
    a_ub = np.hstack([a_ub, np.zeros((a_ub.shape[0], 1))])
    a_eq = np.hstack([e.T, -np.asarray(direction, dtype=float)[:, None]])
    cost = np.zeros(m + 1)
    cost[-1] = -1.0
    res = linprog(cost, A_ub=a_ub, b_ub=b_ub, A_eq=a_eq, b_eq=np.zeros(2),
                  bounds=[(0, None)] * (m + 1), method='highs')
    assert res.status == 0
    return -res.fun


def oracle_force_set(normals, mu, norm):
    """Points whose hull is the reachable force set (scipy hull used downstream)."""
    e, _ = _edges(normals, mu)
    k = len(normals)
    if norm == 'l1':
        return np.vstack([np.zeros((1, 2)), e])
    pts = np.zeros((1, 2))
    for i in range(k):
        choice = np.array([[0.0, 0.0], e[i], e[i + k]])
        pts = np.array([a + b for a in pts for b in choice])
    return pts


def oracle_q1(normals, mu, norm, rng):
    """Q1 by brute force: min over sampled directions of the LP ray length."""
    angles = rng.uniform(0, 2 * np.pi) + np.linspace(0, 2 * np.pi, ORACLE_DIRECTIONS,
                                                     endpoint=False)
    return min(oracle_q1_ray(normals, mu, norm, (np.cos(a), np.sin(a))) for a in angles)


def oracle_q2(contacts, normals, mu, norm):
    """Q2 by LP over edge multipliers, raw frame, moments about the input origin."""
    p = np.asarray(contacts, dtype=float)
    e, finger = _edges(normals, mu)
    k = len(p)
    mom = p[finger, 0] * e[:, 1] - p[finger, 1] * e[:, 0]
    a_ub, b_ub = _norm_rows(finger, k, norm)
    vals = []
    for sign in (1.0, -1.0):
        res = linprog(-sign * mom, A_ub=a_ub, b_ub=b_ub, A_eq=e.T, b_eq=np.zeros(2),
                      bounds=[(0, None)] * (2 * k), method='highs')
        assert res.status == 0
        vals.append(-res.fun)
    return max(0.0, min(vals))


def oracle_closure_margin(contacts, normals, mu):
    """
    Largest t: wrench edges combine to zero with weights >= t summing to 1 (-1 if none).

    Vectors positively span R^3 exactly when they span it and some strictly positive
    combination of them vanishes; -1 is also returned when they do not span R^3.
    """
    p = np.asarray(contacts, dtype=float)
    e, finger = _edges(normals, mu)
    w = np.column_stack([e, p[finger, 0] * e[:, 1] - p[finger, 1] * e[:, 0]])
    if np.linalg.matrix_rank(w, tol=1e-9 * np.abs(w).max()) < 3:
        return -1.0
    m = len(w)
    a_eq = np.vstack([np.hstack([w.T, np.zeros((3, 1))]), np.append(np.ones(m), 0.0)])
    a_ub = np.hstack([-np.eye(m), np.ones((m, 1))])          # t - lambda_j <= 0
    cost = np.zeros(m + 1)
    cost[-1] = -1.0
    res = linprog(cost, A_ub=a_ub, b_ub=np.zeros(m), A_eq=a_eq,
                  b_eq=np.append(np.zeros(3), 1.0), bounds=[(0, None)] * (m + 1),
                  method='highs')
    if res.status == 2:
        return -1.0                                # no vanishing nonnegative combination
    assert res.status == 0
    return -res.fun


def random_grasp(rng, k):
    """Return a random grasp: half arbitrary, half contacts on a circle pushing roughly inward."""
    if rng.random() < 0.5:
        return rng.normal(size=(k, 2)), rng.normal(size=(k, 2))
    ang = rng.uniform(0, 2 * np.pi, size=k)
    p = np.column_stack([np.cos(ang), np.sin(ang)]) * rng.uniform(0.5, 2.0)
    n = -p + 0.4 * rng.normal(size=(k, 2))
    return p + rng.normal(size=2), n


def equilateral_grasp(radius, offset, rotation_deg=0.0, center=(0.0, 0.0)):
    """
    Equilateral grasp: contacts at *radius* from *center*, lines of action shifted by offset.

    Normals n_k point to the center; each contact is moved by *offset* along t_k = J n_k,
    so every line of action misses the center by *offset*: s_o = 2 sqrt3 radius and
    s_i = 2 sqrt3 |offset| (three lines at distance |offset| from the incenter).
    """
    angles = rotation_deg + np.array([90.0, 210.0, 330.0])
    out = np.array([_unit(a) for a in angles])
    n = -out
    t = np.column_stack([-n[:, 1], n[:, 0]])
    return np.asarray(center) + radius * out + offset * t, n


def colinear_grasp(d, rotation_deg=0.0):
    u = _unit(rotation_deg)
    return np.array([-0.5 * d * u, 0.5 * d * u]), np.array([u, -u])


# ------------------------------------------------------------------------------------------
# Q1
# ------------------------------------------------------------------------------------------

@pytest.mark.parametrize('mu', [0.0, 0.1, 0.5, 1.0, 1.7, 4.0])
@pytest.mark.parametrize('rot', [0.0, 37.0])
def test_q1_colinear_known_answers(mu, rot):
    p, n = colinear_grasp(2.0, rot)
    phi = math.atan(mu)
    assert evaluate_grasp(p, n, mu, 'l1').q1 == pytest.approx(min(1.0, mu), abs=1e-12)
    assert evaluate_grasp(p, n, mu, 'linf').q1 == pytest.approx(
        min(1.0, 2.0 * math.sin(phi)), abs=1e-12)


@pytest.mark.parametrize('mu', [0.0, 0.2, 0.5, 1.0, 1.5])
def test_q1_equilateral_l1_by_hand(mu):
    # Hexagon of the six edges at radius sec(phi), angles theta_k +/- phi: the caps are at
    # distance 1, the chords joining neighbouring cones at sec(phi) cos(60 deg - phi).
    phi = math.atan(mu)
    expected = min(1.0, math.cos(math.radians(60.0) - phi) / math.cos(phi))
    p, n = equilateral_grasp(1.0, 0.1, rotation_deg=13.0)
    assert evaluate_grasp(p, n, mu, 'l1').q1 == pytest.approx(expected, abs=1e-12)


def test_q1_equilateral_linf_frictionless_by_hand():
    # Zonotope of three unit segments 120 degrees apart: a regular hexagon of circumradius 1.
    p, n = equilateral_grasp(1.0, 0.0)
    assert evaluate_grasp(p, n, 0.0, 'linf').q1 == pytest.approx(math.sqrt(3) / 2, abs=1e-12)


@pytest.mark.parametrize('norm', NORMS)
@pytest.mark.parametrize('mu', [0.0, 0.15, 1.3])
def test_q1_equilateral_against_brute_force(norm, mu):
    rng = np.random.default_rng(11)
    p, n = equilateral_grasp(1.0, 0.05, rotation_deg=7.0)
    q1 = evaluate_grasp(p, n, mu, norm).q1
    brute = oracle_q1(n, mu, norm, rng)
    # Sampled minimum is an upper bound, within sampling error (polygon radius <= 2.1).
    assert q1 <= brute + 1e-9
    assert brute - q1 <= 2.1 * (1 - math.cos(math.pi / ORACLE_DIRECTIONS)) + 1e-9


def test_q1_random_against_exact_facet_lp():
    rng = np.random.default_rng(5)
    for _ in range(40):
        k = int(rng.integers(2, 4))
        p, n = random_grasp(rng, k)
        mu = float(rng.uniform(0.0, 1.5))
        for norm in NORMS:
            q1 = evaluate_grasp(p, n, mu, norm).q1
            pts = oracle_force_set(n, mu, norm)
            try:
                hull = ConvexHull(pts)
            except Exception:                     # flat force set: no disc inside
                assert q1 == 0.0
                continue
            offsets = -hull.equations[:, -1]
            if offsets.min() <= 1e-12:
                assert q1 == pytest.approx(0.0, abs=1e-12)
                continue
            assert q1 == pytest.approx(offsets.min(), rel=1e-10)
            # Exact check: the LP ray along the closest facet normal has length Q1.
            f = int(np.argmin(offsets))
            ray = oracle_q1_ray(n, mu, norm, hull.equations[f, :2])
            assert q1 == pytest.approx(ray, rel=LP_RTOL, abs=LP_ATOL)


# ------------------------------------------------------------------------------------------
# Q2
# ------------------------------------------------------------------------------------------

@pytest.mark.parametrize('mu', [0.0, 0.3, 1.0, 2.5])
@pytest.mark.parametrize('d', [0.01, 1.0, 250.0])
def test_q2_colinear_closed_form_and_lp(mu, d):
    p, n = colinear_grasp(d, 21.0)
    p = p + np.array([3.0, -1.0])
    for norm, expected in (('l1', 0.5 * mu * d), ('linf', mu * d)):
        q2 = evaluate_grasp(p, n, mu, norm).q2
        assert q2 == pytest.approx(expected, rel=1e-12, abs=1e-15)
        assert q2 == pytest.approx(oracle_q2(p, n, mu, norm), rel=LP_RTOL, abs=LP_ATOL * d)


@pytest.mark.parametrize('mu', [0.2, 0.5, 1.0])
@pytest.mark.parametrize('h', [0.0, 0.3, 0.9, 2.5])
def test_q2_parallel_by_hand(mu, h):
    # p1 = (-1, 0), p2 = (1, h), pushing along +-x.  Balance forces a_1 = a_2 = a and
    # b_1 = b_2 = b, so M = a h - 2 b with |b| <= mu a: M in [a (h - 2 mu), a (h + 2 mu)].
    p = np.array([[-1.0, 0.0], [1.0, h]])
    n = np.array([[1.0, 0.0], [-1.0, 0.0]])
    ev1 = evaluate_grasp(p, n, mu, 'l1')
    evi = evaluate_grasp(p, n, mu, 'linf')
    assert ev1.category == ('colinear' if h == 0.0 else 'parallel')
    assert ev1.q2 == pytest.approx(max(0.0, mu - h / 2), abs=1e-9)
    assert evi.q2 == pytest.approx(max(0.0, 2 * mu - h), abs=1e-9)
    assert ev1.force_closure == (2 * mu > h)
    np.testing.assert_allclose(ev1.grip_center, [0.0, h / 2], atol=1e-15)


@pytest.mark.parametrize('mu', [0.1, 0.4, 1.0])
@pytest.mark.parametrize('offset', [0.0, 0.05, 0.2, 0.5])
def test_q2_equilateral_equation4_and_lp(mu, offset):
    radius = 2.0
    p, n = equilateral_grasp(radius, offset, rotation_deg=31.0, center=(5.0, -2.0))
    evi = evaluate_grasp(p, n, mu, 'linf')
    assert evi.category == 'equilateral'
    assert evi.outer_side == pytest.approx(2 * math.sqrt(3) * radius, rel=1e-12)
    assert evi.inner_side == pytest.approx(2 * math.sqrt(3) * offset, abs=1e-12)
    # By hand: about the incenter each normal force has arm offset, each tangential force
    # arm radius: all a_k = 1, b_k = mu gives 3 (mu radius - offset) = eq. 4.
    expected = max(0.0, 3.0 * (mu * radius - offset))
    assert evi.q2 == pytest.approx(expected, rel=1e-9, abs=1e-9)
    assert evi.q2 == pytest.approx(oracle_q2(p, n, mu, 'linf'), rel=LP_RTOL, abs=LP_ATOL)
    # L1: the grasp is 3-fold symmetric, so a symmetric optimum a_k = 1 / 3 exists.
    ev1 = evaluate_grasp(p, n, mu, 'l1')
    assert ev1.q2 == pytest.approx(expected / 3.0, rel=1e-9, abs=1e-9)
    assert ev1.q2 == pytest.approx(oracle_q2(p, n, mu, 'l1'), rel=LP_RTOL, abs=LP_ATOL)


def test_q2_equilateral_concurrent_unequal_arms_against_lp():
    rng = np.random.default_rng(3)
    for _ in range(20):
        rot = rng.uniform(0, 360)
        c = rng.normal(size=2)
        n = -np.array([_unit(rot + a) for a in (90.0, 210.0, 330.0)])
        arms = rng.uniform(0.1, 3.0, size=3)
        p = c - n * arms[:, None]
        mu = float(rng.uniform(0.05, 1.5))
        for norm in NORMS:
            ev = evaluate_grasp(p, n, mu, norm)
            assert ev.inner_side == pytest.approx(0.0, abs=1e-9)
            np.testing.assert_allclose(ev.grip_center, c, atol=1e-9)
            assert ev.q2 == pytest.approx(oracle_q2(p, n, mu, norm), rel=LP_RTOL, abs=LP_ATOL)
            if norm == 'linf':   # eq. 4 with s_i = 0 and Lemma 2: mu * sum of arms
                assert ev.q2 == pytest.approx(mu * arms.sum(), rel=1e-9)


def test_q2_random_against_lp():
    rng = np.random.default_rng(7)
    for _ in range(60):
        k = int(rng.integers(2, 4))
        p, n = random_grasp(rng, k)
        mu = float(rng.uniform(0.0, 1.5))
        for norm in NORMS:
            q2 = evaluate_grasp(p, n, mu, norm).q2
            scale = np.abs(p).max()
            assert q2 == pytest.approx(oracle_q2(p, n, mu, norm), rel=LP_RTOL,
                                       abs=LP_ATOL * scale)


def test_q2_three_parallel_frictionless_by_hand():
    # Fingers at x = 0 (up), 1 (down), 2 (up): lambda_1 + lambda_3 = lambda_2 and the moment
    # is -lambda_2 + 2 lambda_3, so under L1 (lambda_2 = 1 / 2) M spans [-1/2, 1/2].
    p = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])
    n = np.array([[0.0, 1.0], [0.0, -1.0], [0.0, 1.0]])
    ev = evaluate_grasp(p, n, 0.0, 'l1')
    assert ev.q2 == pytest.approx(0.5, abs=1e-12)
    assert ev.q1 == 0.0 and not ev.force_closure
    assert evaluate_grasp(p, n, 0.0, 'linf').q2 == pytest.approx(1.0, abs=1e-9)


@pytest.mark.parametrize('scale', [1e-9, 1e-3, 1.0, 1e4, 1e12])
def test_scaling_law(scale):
    rng = np.random.default_rng(13)
    for _ in range(8):
        k = int(rng.integers(2, 4))
        p, n = random_grasp(rng, k)
        mu = float(rng.uniform(0.1, 1.2))
        for norm in NORMS:
            base = evaluate_grasp(p, n, mu, norm)
            big = evaluate_grasp(p * scale, n, mu, norm)
            assert big.q1 == pytest.approx(base.q1, rel=1e-12, abs=1e-14)
            assert big.q2 == pytest.approx(base.q2 * scale, rel=1e-7, abs=1e-9 * scale)
            assert big.force_closure == base.force_closure
            assert big.category == base.category
            np.testing.assert_allclose(big.grip_center, base.grip_center * scale,
                                       rtol=1e-7, atol=1e-9 * scale)


@settings(max_examples=40, deadline=None)
@given(theta=st.floats(-math.pi, math.pi), tx=st.floats(-1e3, 1e3), ty=st.floats(-1e3, 1e3),
       seed=st.integers(0, 2 ** 32 - 1))
def test_rigid_motion_invariance(theta, tx, ty, seed):
    rng = np.random.default_rng(seed)
    k = int(rng.integers(2, 4))
    p, n = random_grasp(rng, k)
    mu = float(rng.uniform(0.0, 1.2))
    rot = np.array([[math.cos(theta), -math.sin(theta)], [math.sin(theta), math.cos(theta)]])
    shift = np.array([tx, ty])
    for norm in NORMS:
        a = evaluate_grasp(p, n, mu, norm)
        b = evaluate_grasp(p @ rot.T + shift, n @ rot.T, mu, norm)
        assert b.q1 == pytest.approx(a.q1, rel=1e-9, abs=1e-11)
        assert b.q2 == pytest.approx(a.q2, rel=1e-6, abs=1e-7)
        assert b.category == a.category
        if abs(oracle_closure_margin(p, n, mu)) > 1e-6:
            assert b.force_closure == a.force_closure
        np.testing.assert_allclose(b.grip_center, rot @ a.grip_center + shift,
                                   rtol=1e-6, atol=1e-6)


# ------------------------------------------------------------------------------------------
# Force closure
# ------------------------------------------------------------------------------------------

def test_force_closure_antipodal():
    p, n = colinear_grasp(1.0, 10.0)
    assert not evaluate_grasp(p, n, 0.0).force_closure
    assert evaluate_grasp(p, n, 0.2).force_closure
    assert evaluate_grasp(p, n, 1e-3, 'linf').force_closure


@pytest.mark.parametrize('mu', [0.1, 0.5])
def test_force_closure_equilateral_threshold(mu):
    radius = 1.5
    # mu s_o > s_i  <=>  mu radius > offset.
    for offset, expected in ((0.0, True), (0.5 * mu * radius, True),
                             (1.5 * mu * radius, False), (3 * mu * radius, False)):
        p, n = equilateral_grasp(radius, offset, rotation_deg=-20.0)
        ev = evaluate_grasp(p, n, mu, 'l1')
        assert ev.force_closure is expected
        assert (ev.q2 > 0) is expected
    p, n = equilateral_grasp(radius, 0.0)
    assert not evaluate_grasp(p, n, 0.0).force_closure


def test_force_closure_two_finger_cones():
    # Chord along x; finger 2 pushes 40 degrees off the chord, outside a 11.3 degree cone.
    mu = 0.2
    p = np.array([[-1.0, 0.0], [1.0, 0.0]])
    n_out = np.array([[1.0, 0.0], -_unit(40.0)])
    n_in = np.array([[1.0, 0.0], -_unit(8.0)])
    ev = evaluate_grasp(p, n_out, mu)
    assert ev.category == 'non-parallel' and not ev.force_closure
    assert evaluate_grasp(p, n_in, mu).force_closure


@pytest.mark.parametrize('norm', ['l1', 'linf'])
def test_force_closure_random_against_lp(norm):
    # Force closure is computed as Q1 > 0 and Q2 > 0; the oracle is the positive span of the
    # wrench edges, by its own linear program.  Opposed pairs and zero friction included.
    rng = np.random.default_rng(17 if norm == 'l1' else 18)
    seen = {True: 0, False: 0}
    for case in range(400):
        k = int(rng.integers(2, 4))
        p, n = random_grasp(rng, k)
        if case % 6 == 0:
            n[1] = -n[0]                              # an opposed pair
        mu = float(rng.choice([0.0, rng.uniform(0.0, 1.5)]))
        margin = oracle_closure_margin(p, n, mu)
        if 1e-10 < abs(margin) < 1e-6:
            continue                               # too close to the boundary to judge
        got = evaluate_grasp(p, n, mu, norm).force_closure
        assert got == (margin > 0), (p, n, mu, margin)
        seen[got] += 1
    assert min(seen.values()) >= 40


# ------------------------------------------------------------------------------------------
# Categories, centers of grip, sides
# ------------------------------------------------------------------------------------------

def test_two_finger_categories_and_centers():
    ev = evaluate_grasp([[0.0, 0.0], [4.0, 0.0]], [[1.0, 0.0], [-2.0, 0.0]], 0.3)
    assert ev.category == 'colinear' and ev.chord_length == pytest.approx(4.0)
    np.testing.assert_allclose(ev.grip_center, [2.0, 0.0])
    assert ev.outer_side is None and ev.inner_side is None
    ev = evaluate_grasp([[0.0, 0.0], [4.0, 1.0]], [[1.0, 0.0], [-1.0, 0.0]], 0.3)
    assert ev.category == 'parallel'
    np.testing.assert_allclose(ev.grip_center, [2.0, 0.5])
    # Lines of action y = x through (0, 0) and x = 3 through (3, 5): meet at (3, 3).
    ev = evaluate_grasp([[0.0, 0.0], [3.0, 5.0]], [[1.0, 1.0], [0.0, -1.0]], 0.3)
    assert ev.category == 'non-parallel'
    np.testing.assert_allclose(ev.grip_center, [3.0, 3.0], atol=1e-12)
    assert ev.chord_length == pytest.approx(math.hypot(3.0, 5.0))


def test_equilateral_center_is_inner_centroid():
    c = np.array([1.0, 2.0])
    p, n = equilateral_grasp(1.0, 0.3, rotation_deg=50.0, center=c)
    ev = evaluate_grasp(p, n, 0.5)
    assert ev.category == 'equilateral'
    np.testing.assert_allclose(ev.grip_center, c, atol=1e-12)   # incenter by symmetry
    assert ev.chord_length is None


def test_equilateral_tolerance():
    p, n = equilateral_grasp(1.0, 0.0)
    n = n.copy()
    turn = 1e-9
    n[0] = np.array([[math.cos(turn), -math.sin(turn)], [math.sin(turn), math.cos(turn)]]) @ n[0]
    assert evaluate_grasp(p, n, 0.5).category == 'equilateral'
    n[0] = np.array([[math.cos(0.01), -math.sin(0.01)], [math.sin(0.01), math.cos(0.01)]]) @ n[0]
    assert evaluate_grasp(p, n, 0.5).category == 'non-equilateral'


def test_non_equilateral_concurrent_center_and_sides():
    # Lines of action through (1, 1) from contacts (0, 1), (1, 0), (3, 3).
    p = np.array([[0.0, 1.0], [1.0, 0.0], [3.0, 3.0]])
    n = np.array([1.0, 1.0]) - p
    ev = evaluate_grasp(p, n, 0.4)
    assert ev.category == 'non-equilateral'
    np.testing.assert_allclose(ev.grip_center, [1.0, 1.0], atol=1e-12)
    assert ev.inner_side == pytest.approx(0.0, abs=1e-12)
    # Outer lines x = 0, y = 0, x + y = 6: sides 6, 6, 6 sqrt 2.
    assert ev.outer_side == pytest.approx((12.0 + 6.0 * math.sqrt(2.0)) / 3.0)


def test_non_equilateral_degenerate_never_nan():
    cases = [
        ([[0, 0], [1, 0], [2, 0]], [[0, 1], [0, -1], [0, 1]]),    # all parallel
        ([[0, 0], [0, 0], [0, 0]], [[1, 0], [0, 1], [-1, -1]]),   # coincident contacts
        ([[0, 0], [1, 0], [5, 5]], [[0, 1], [0, 1], [1, 0]]),     # two parallel
    ]
    for p, n in cases:
        for norm in NORMS:
            for mu in (0.0, 0.5):
                ev = evaluate_grasp(p, n, mu, norm)
                assert np.all(np.isfinite(ev.grip_center))
                assert math.isfinite(ev.q1) and math.isfinite(ev.q2)
    ev = evaluate_grasp(*cases[0], 0.5)
    assert ev.outer_side is None and ev.inner_side is None
    np.testing.assert_allclose(ev.grip_center, [1.0, 0.0], atol=1e-12)


def test_two_finger_degenerate_never_crash():
    for p, n in (([[0, 0], [0, 0]], [[1, 0], [-1, 0]]),
                 ([[0, 0], [1, 0]], [[1, 0], [1, 0]]),
                 ([[0, 0], [0, 1]], [[1, 0], [1, 0]])):
        for norm in NORMS:
            for mu in (0.0, 0.7):
                ev = evaluate_grasp(p, n, mu, norm)
                assert not ev.force_closure
                assert math.isfinite(ev.q2) and np.all(np.isfinite(ev.grip_center))


def test_result_is_frozen():
    p, n = colinear_grasp(1.0)
    ev = evaluate_grasp(p, n, 0.5)
    assert isinstance(ev, GraspEvaluation)
    with pytest.raises(ValueError):
        ev.grip_center[0] = 1.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        ev.q1 = 2.0
    assert type(ev.q1) is float and type(ev.force_closure) is bool


# ------------------------------------------------------------------------------------------
# Bad input and Theorem 3
# ------------------------------------------------------------------------------------------

GOOD_P = [[0.0, 0.0], [1.0, 0.0]]
GOOD_N = [[1.0, 0.0], [-1.0, 0.0]]


@pytest.mark.parametrize('contacts, normals, error', [
    ([0.0, 1.0], GOOD_N, InvalidShapeError),
    ([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]], GOOD_N, InvalidShapeError),
    ([[0.0, float('nan')], [1.0, 0.0]], GOOD_N, InvalidShapeError),
    ([[0.0, float('inf')], [1.0, 0.0]], GOOD_N, InvalidShapeError),
    ([['a', 'b'], [1.0, 0.0]], GOOD_N, InvalidShapeError),
    (GOOD_P, [[1.0, 0.0]], InvalidShapeError),
    (GOOD_P, [[0.0, 0.0], [-1.0, 0.0]], InvalidShapeError),
    (GOOD_P, [[1.0, float('nan')], [-1.0, 0.0]], InvalidShapeError),
    ([[0.0, 0.0]], [[1.0, 0.0]], InvalidParameterError),
    ([[0, 0], [1, 0], [2, 0], [3, 0]], [[1, 0]] * 4, InvalidParameterError),
    (np.zeros((0, 2)), np.zeros((0, 2)), InvalidShapeError),
])
def test_bad_geometry(contacts, normals, error):
    with pytest.raises(error):
        evaluate_grasp(contacts, normals, 0.5)


@pytest.mark.parametrize('friction', [-0.1, float('nan'), float('inf'), True, '0.5', None])
def test_bad_friction(friction):
    with pytest.raises(InvalidParameterError):
        evaluate_grasp(GOOD_P, GOOD_N, friction)


@pytest.mark.parametrize('norm', ['l2', '', None, 1])
def test_bad_norm(norm):
    with pytest.raises(InvalidParameterError):
        evaluate_grasp(GOOD_P, GOOD_N, 0.5, norm)


def test_q1_category_guaranteed():
    for fingers in (2, 3):
        assert q1_category_guaranteed(fingers, 100.0, 'l1')
    tan = math.tan
    assert q1_category_guaranteed(2, tan(math.radians(29.9)), 'linf')
    assert not q1_category_guaranteed(2, tan(math.radians(30.1)), 'linf')
    assert q1_category_guaranteed(3, tan(math.radians(9.9)), 'linf')
    assert not q1_category_guaranteed(3, tan(math.radians(10.1)), 'linf')
    assert q1_category_guaranteed(3, 0.0, 'LINF')
    for args in ((4, 0.5, 'l1'), (2, -1.0, 'l1'), (2, 0.5, 'l3'), (2.0, 0.5, 'l1')):
        with pytest.raises(InvalidParameterError):
            q1_category_guaranteed(*args)
