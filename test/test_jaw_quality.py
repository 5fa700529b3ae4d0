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
Tests of grasp_planner_ros.core.jaw_quality against independent 6-D wrench LPs and sampling.

The oracle shares no code with the module: each contact's friction cone is a polyhedral cone
of N edges ``n + mu (cos theta_j u + sin theta_j v)`` (unit normal projection, so the
normal force is the sum of the edge multipliers), each soft-finger edge is doubled with a
torque of +/- gamma about the normal, and the wrenches ``(e, r x e + s gamma n)`` are taken
about the chord's midpoint.  The inscribed N-gon of radius mu contains the circle of radius
mu cos(pi / N), so each polyhedral value lies within [cos(pi / N), 1] of the circular one.
"""

import math

from grasp_planner_ros.core.errors import (DegenerateShapeError, InvalidParameterError,
                                           InvalidShapeError)
from grasp_planner_ros.core.hand import ContactLimits
from grasp_planner_ros.core.jaw_quality import evaluate_jaw, frame_pose, jaw_frame
from grasp_planner_ros.core.pose import hand_frame
from grasp_planner_ros.core.quality import evaluate_grasp
import numpy as np
import pytest
from scipy.optimize import linprog
from scipy.spatial import ConvexHull
from scipy.spatial.transform import Rotation

NORMS = ('l1', 'linf')
#: Polyhedral cone sizes of the convergence test.
EDGE_COUNTS = (8, 16, 32, 64)
#: Absolute slack (on values of order 1) allowed for the LP solver's own tolerance.
LP_TOL = 1e-7
#: Directions of the circle normal to the chord sampled by the Q2 oracle.
Q2_AZIMUTHS = 12
#: Samples of the circle of hand rotations in the jaw_frame oracle.
CIRCLE_SAMPLES = 200_000
#: Frictions covering both branches of each Q1 closed form (1 / sqrt 3 = 0.577, 1).
FRICTIONS = (0.1, 0.4, 0.577, 0.7, 1.0, 1.6)


# ----------------------------------------------------------------------------------------
# Oracle: polyhedral cones, 6-D wrenches, linear programs
# ----------------------------------------------------------------------------------------

def _random_chord(rng):
    scale = 10.0 ** rng.uniform(-2.0, 2.0)
    c0 = rng.normal(size=3) * scale * rng.uniform(0.0, 3.0)
    c1 = c0 + rng.normal(size=3) * scale
    return np.array([c0, c1])


def _orthonormal(n, rng):
    """Two unit vectors normal to unit *n* and each other, from a random seed vector."""
    seed = rng.normal(size=3)
    u = seed - (seed @ n) * n
    u /= np.linalg.norm(u)
    return u, np.cross(n, u)


def _wrenches(contacts, mu, gamma, edges, rng, soft=True):
    """
    Return (W (6, m), owner (m,)): wrench generators about the midpoint with unit normal force.

    Finger 0 pushes toward contact 1 and finger 1 back; the polygon's phase is random (the
    same *rng* state gives the same phase for every N, so the polygons nest as N doubles).
    """
    mid = contacts.mean(axis=0)
    push = contacts[1] - contacts[0]
    push /= np.linalg.norm(push)
    phase = rng.uniform(0.0, 2.0 * math.pi, size=2)
    cols, owner = [], []
    for k, (point, n) in enumerate(zip(contacts, (push, -push))):
        u, v = _orthonormal(n, rng)
        arm = point - mid
        for j in range(edges):
            theta = phase[k] + 2.0 * math.pi * j / edges
            e = n + mu * (math.cos(theta) * u + math.sin(theta) * v)
            torques = (gamma, -gamma) if soft and gamma > 0.0 else (0.0,)
            for tau in torques:
                cols.append(np.concatenate([e, np.cross(arm, e) + tau * n]))
                owner.append(k)
    return np.array(cols).T, np.array(owner)


def _norm_rows(owner, norm):
    """Rows A, b of the finger-force norm <= 1 on the edge multipliers."""
    if norm == 'l1':
        return np.ones((1, owner.size)), np.ones(1)
    return np.array([(owner == k).astype(float) for k in (0, 1)]), np.ones(2)


def _radial(wrench, owner, norm, direction, free=()):
    """Largest rho with rho * direction produced (rows in *free* unconstrained), norm <= 1."""
    keep = [r for r in range(6) if r not in free]
    m = owner.size
    a_eq = np.hstack([wrench[keep], -np.asarray(direction, dtype=float)[keep, None]])
    a_ub, b_ub = _norm_rows(owner, norm)
    a_ub = np.hstack([a_ub, np.zeros((a_ub.shape[0], 1))])
    cost = np.zeros(m + 1)
    cost[-1] = -1.0
    res = linprog(cost, A_ub=a_ub, b_ub=b_ub, A_eq=a_eq, b_eq=np.zeros(len(keep)),
                  bounds=[(0.0, None)] * (m + 1), method='highs')
    assert res.status == 0, res.message
    return -float(res.fun)


def _force(direction):
    return np.concatenate([direction, np.zeros(3)])


def _moment(direction):
    return np.concatenate([np.zeros(3), direction])


def _q1_polytope(wrench, owner, norm):
    """Exact Q1 of the polyhedral cones: inradius of the force set, and its nearest normal."""
    forces = wrench[:3].T
    if norm == 'l1':
        pts = np.vstack([np.zeros(3), forces])
    else:
        sets = [np.vstack([np.zeros(3), forces[owner == k]]) for k in (0, 1)]
        pts = (sets[0][:, None, :] + sets[1][None, :, :]).reshape(-1, 3)
    hull = ConvexHull(pts)
    k = int(np.argmin(-hull.equations[:, 3]))
    return float(-hull.equations[k, 3]), hull.equations[k, :3]


def _closure_lp(wrench):
    """Origin strictly inside the generators' hull and rank 6: they positively span R^6."""
    sv = np.linalg.svd(wrench, compute_uv=False)
    if sv.size < 6 or sv[5] <= 1e-9 * sv[0]:
        return False
    m = wrench.shape[1]
    # max t  s.t.  W lambda = 0, sum lambda = 1, lambda_j >= t.
    a_eq = np.vstack([np.hstack([wrench, np.zeros((6, 1))]), np.append(np.ones(m), 0.0)])
    a_ub = np.hstack([-np.eye(m), np.ones((m, 1))])
    cost = np.zeros(m + 1)
    cost[-1] = -1.0
    res = linprog(cost, A_ub=a_ub, b_ub=np.zeros(m), A_eq=a_eq, b_eq=np.append(np.zeros(6), 1.0),
                  bounds=[(0.0, None)] * m + [(None, None)], method='highs')
    assert res.status == 0, res.message
    return -float(res.fun) > 1e-9


def _perp_directions(contacts, count):
    push = contacts[1] - contacts[0]
    push /= np.linalg.norm(push)
    u, v = _orthonormal(push, np.random.default_rng(0))
    angles = np.arange(count) * 2.0 * math.pi / count
    return push, [math.cos(t) * u + math.sin(t) * v for t in angles]


def _bracket(value, closed, edges, scale=1.0):
    """cos(pi / N) * closed <= value <= closed, to the LP tolerance (times *scale*)."""
    assert math.cos(math.pi / edges) * closed - LP_TOL * scale <= value, (value, closed, edges)
    assert value <= closed + LP_TOL * scale, (value, closed, edges)


# ----------------------------------------------------------------------------------------
# evaluate_jaw against the oracle
# ----------------------------------------------------------------------------------------

@pytest.mark.parametrize('norm', NORMS)
def test_polyhedral_lps_converge_to_the_closed_forms(norm):
    gaps = {'q1': [], 'q2': []}
    for seed in range(12):
        rng = np.random.default_rng(100 + seed)
        contacts = _random_chord(rng)
        mu, gamma = FRICTIONS[seed % len(FRICTIONS)], rng.uniform(0.01, 0.5)
        ev = evaluate_jaw(contacts, mu, gamma, norm)
        d = float(np.linalg.norm(contacts[1] - contacts[0]))
        push, perps = _perp_directions(contacts, Q2_AZIMUTHS)
        state = rng.bit_generator.state
        previous = {'q1': 0.0, 'q2': 0.0}
        for edges in EDGE_COUNTS:
            rng.bit_generator.state = state          # same phases: nested polygons
            wrench, owner = _wrenches(contacts, mu, gamma, edges, rng)
            q1, nearest = _q1_polytope(wrench, owner, norm)
            # The LP along the nearest facet's normal attains the polytope's inradius.
            assert _radial(wrench, owner, norm, _force(nearest), free=(3, 4, 5)) == \
                pytest.approx(q1, abs=LP_TOL)
            for u in perps[:3] + [push]:
                assert _radial(wrench, owner, norm, _force(u), free=(3, 4, 5)) >= q1 - LP_TOL
            _bracket(q1, ev.q1, edges)
            q2 = min(_radial(wrench, owner, norm, _moment(u)) for u in perps)
            _bracket(q2, ev.q2, edges, scale=d)
            for torsion in (push, -push):
                assert _radial(wrench, owner, norm, _moment(torsion)) == \
                    pytest.approx(ev.q_torsion, rel=1e-9, abs=LP_TOL * d)
            assert q1 >= previous['q1'] - LP_TOL and q2 >= previous['q2'] - LP_TOL * d
            previous = {'q1': q1, 'q2': q2}
        gaps['q1'].append(1.0 - previous['q1'] / ev.q1)
        gaps['q2'].append(1.0 - previous['q2'] / ev.q2)
    # At N = 64 both are within 1 - cos(pi / 64) = 1.2e-3 of the closed form.
    assert max(gaps['q1'] + gaps['q2']) <= 1.0 - math.cos(math.pi / 64) + LP_TOL


def test_hundreds_of_random_chords_against_the_lp():
    edges = 16
    for seed in range(200):
        rng = np.random.default_rng(seed)
        contacts = _random_chord(rng)
        mu = float(rng.choice([0.0, rng.uniform(0.05, 2.0)], p=[0.1, 0.9]))
        gamma = float(rng.choice([0.0, rng.uniform(0.01, 1.0)], p=[0.1, 0.9]))
        soft, owner = _wrenches(contacts, mu, gamma, edges, rng)
        point, _ = _wrenches(contacts, mu, gamma, edges, rng, soft=False)
        d = float(np.linalg.norm(contacts[1] - contacts[0]))
        push, perps = _perp_directions(contacts, 2)
        for norm in NORMS:
            ev = evaluate_jaw(contacts, mu, gamma, norm)
            assert ev.chord_length == pytest.approx(d, rel=1e-12)
            np.testing.assert_allclose(ev.grip_center, contacts.mean(axis=0), rtol=1e-12)
            for u in perps:
                _bracket(_radial(soft, owner, norm, _moment(u)), ev.q2, edges, scale=d)
            q1, _ = _q1_polytope(soft, owner, norm) if mu > 0.0 else (0.0, None)
            _bracket(q1, ev.q1, edges)
            assert _radial(soft, owner, norm, _moment(push)) == \
                pytest.approx(ev.q_torsion, rel=1e-9, abs=LP_TOL * d)
            assert ev.force_closure == _closure_lp(soft)
            assert ev.force_closure_point is False
        assert _closure_lp(point) is False
        assert evaluate_jaw(contacts, mu, gamma).force_closure == (mu > 0.0 and gamma > 0.0)


@pytest.mark.parametrize('norm', NORMS)
def test_no_friction_or_no_torsion_means_no_closure(norm):
    rng = np.random.default_rng(7)
    contacts = _random_chord(rng)
    push, perps = _perp_directions(contacts, 4)
    frictionless = evaluate_jaw(contacts, 0.0, 0.3, norm)
    assert (frictionless.q1, frictionless.q2) == (0.0, 0.0)
    assert not frictionless.force_closure and frictionless.q_torsion > 0.0
    wrench, owner = _wrenches(contacts, 0.0, 0.3, 8, rng)
    for u in perps:
        assert _radial(wrench, owner, norm, _force(u), free=(3, 4, 5)) <= LP_TOL
        assert _radial(wrench, owner, norm, _moment(u)) <= LP_TOL
    assert not _closure_lp(wrench)
    pointlike = evaluate_jaw(contacts, 0.5, 0.0, norm)
    assert pointlike.q_torsion == 0.0 and not pointlike.force_closure
    assert pointlike.q1 > 0.0 and pointlike.q2 > 0.0
    wrench, owner = _wrenches(contacts, 0.5, 0.0, 8, rng)
    assert _radial(wrench, owner, norm, _moment(push)) <= LP_TOL
    assert not _closure_lp(wrench)


def test_point_contacts_have_no_moment_about_the_chord():
    # Every point-contact wrench has a . M = 0 about the midpoint, whatever the friction.
    rng = np.random.default_rng(3)
    contacts = _random_chord(rng)
    wrench, _ = _wrenches(contacts, 2.0, 1.0, 32, rng, soft=False)
    push = (contacts[1] - contacts[0]) / np.linalg.norm(contacts[1] - contacts[0])
    np.testing.assert_allclose(push @ wrench[3:], 0.0, atol=1e-12 * np.abs(wrench).max())


@pytest.mark.parametrize('norm', NORMS)
def test_planar_reduction(norm):
    # A chord in a plane: Q1 and Q2 equal the planar colinear grasp's, in any 3-D pose.
    for seed in range(40):
        rng = np.random.default_rng(500 + seed)
        flat = rng.normal(size=(2, 2)) * 10.0 ** rng.uniform(-1, 1)
        a = (flat[1] - flat[0]) / np.linalg.norm(flat[1] - flat[0])
        mu = float(rng.uniform(0.0, 1.5))
        planar = evaluate_grasp(flat, [a, -a], mu, norm)
        assert planar.category == 'colinear'
        pose = Rotation.random(random_state=seed).as_matrix()
        solid = np.hstack([flat, np.zeros((2, 1))]) @ pose.T + rng.normal(size=3)
        ev = evaluate_jaw(solid, mu, 0.1, norm)
        assert ev.q1 == pytest.approx(planar.q1, rel=1e-9, abs=1e-15)
        assert ev.q2 == pytest.approx(planar.q2, rel=1e-9, abs=1e-15)
        assert ev.force_closure == planar.force_closure
        assert ev.category == 'colinear'
    # The paper's theorem 1 value, by hand: mu d / 2 under L1.
    ev = evaluate_jaw([[0.0, 0.0, 0.0], [0.0, 0.08, 0.0]], 0.5, 0.002, 'l1')
    assert (ev.q1, ev.q2, ev.q_torsion) == pytest.approx((0.5, 0.02, 0.002))


def test_evaluate_jaw_rejects_bad_input():
    good = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]]
    with pytest.raises(InvalidShapeError):
        evaluate_jaw([[0.0, 0.0], [1.0, 0.0]], 0.5)
    with pytest.raises(InvalidShapeError):
        evaluate_jaw([[0.0, 0.0, 0.0]] * 3, 0.5)
    with pytest.raises(InvalidShapeError):
        evaluate_jaw([[0.0, 0.0, math.nan], [1.0, 0.0, 0.0]], 0.5)
    with pytest.raises(DegenerateShapeError):
        evaluate_jaw([[1.0, 2.0, 3.0]] * 2, 0.5)
    for bad in (-0.1, math.inf, 'x', True):
        with pytest.raises(InvalidParameterError, match='torsional_friction'):
            evaluate_jaw(good, 0.5, bad)
    with pytest.raises(InvalidParameterError):
        evaluate_jaw(good, -1.0)
    with pytest.raises(InvalidParameterError):
        evaluate_jaw(good, 0.5, 0.0, 'l2')


# ----------------------------------------------------------------------------------------
# jaw_frame against a dense sampling of the circle of hand rotations
# ----------------------------------------------------------------------------------------

def _random_plane(rng, contacts):
    normal = rng.normal(size=3)
    normal /= np.linalg.norm(normal)
    offset = -float(np.min(contacts @ normal)) + rng.uniform(0.0, 0.5)
    return ContactLimits(plane_normal=normal, plane_offset=offset)


def _angle(z, p):
    return np.arctan2(np.linalg.norm(np.cross(z, p), axis=-1), z @ p)


def _check_rotation(rotation, contacts):
    np.testing.assert_allclose(rotation.T @ rotation, np.eye(3), atol=1e-12)
    assert np.linalg.det(rotation) == pytest.approx(1.0, abs=1e-12)
    x = contacts[0] - contacts.mean(axis=0)
    np.testing.assert_allclose(rotation[:, 0], x / np.linalg.norm(x), atol=1e-12)
    np.testing.assert_allclose(rotation[:, 1], np.cross(rotation[:, 2], rotation[:, 0]),
                               atol=1e-12)


def test_frame_is_the_closest_feasible_rotation():
    turned = 0
    for seed in range(150):
        rng = np.random.default_rng(900 + seed)
        contacts = _random_chord(rng)
        approach = rng.normal(size=3)
        limits = _random_plane(rng, contacts) if seed % 5 else None
        frame = jaw_frame(contacts, approach * rng.uniform(0.1, 10.0), limits)
        rot = frame.rotation
        _check_rotation(rot, contacts)
        z, x = rot[:, 2], rot[:, 0]
        p = approach / np.linalg.norm(approach)
        assert abs(z @ x) <= 1e-12
        assert frame.approach_angle == pytest.approx(float(_angle(z, p)), abs=1e-12)
        # Independent: sample the circle normal to x, keep the feasible rotations.
        u, v = _perp_directions(contacts, 4)[1][:2]      # 90 degrees apart
        theta = np.linspace(0.0, 2.0 * math.pi, CIRCLE_SAMPLES, endpoint=False)
        circle = np.cos(theta)[:, None] * u + np.sin(theta)[:, None] * v
        if limits is not None:
            assert z @ limits.plane_normal <= 1e-12
            # The finger rays c_i - t z stay above the plane.
            for t in (0.0, 1.0, 1e3):
                assert np.all(limits.height(contacts - t * z) >= -1e-9 * (1.0 + t))
            circle = circle[circle @ limits.plane_normal <= 0.0]
        angles = _angle(circle, p)
        assert frame.approach_angle <= angles.min() + 1e-9
        assert frame.approach_angle >= angles.min() - 2.0 * math.pi / CIRCLE_SAMPLES
        free = p - (p @ x) * x
        if frame.approach_ok:
            np.testing.assert_allclose(z, free / np.linalg.norm(free), atol=1e-12)
        else:
            turned += 1
            assert limits is not None and free @ limits.plane_normal > 0.0
    assert 10 < turned < 140          # both branches are exercised


def test_frame_top_down_on_a_table():
    # A horizontal chord on a table z >= 0: the default approach -z is kept exactly.
    contacts = np.array([[0.04, 0.0, 0.05], [-0.04, 0.0, 0.05]])
    limits = ContactLimits(plane_normal=np.array([0.0, 0.0, 1.0]), plane_offset=0.0)
    frame = jaw_frame(contacts, None, limits)
    assert frame.approach_ok and frame.approach_angle == 0.0
    np.testing.assert_allclose(frame.rotation, [[1, 0, 0], [0, -1, 0], [0, 0, -1]], atol=0)
    # A bottom-up preference is turned to the horizontal, 90 degrees away.
    frame = jaw_frame(contacts, [0.0, 0.3, 1.0], limits)
    assert not frame.approach_ok and 'support plane' in frame.note
    np.testing.assert_allclose(frame.rotation[:, 2], [0.0, 1.0, 0.0], atol=1e-15)
    assert frame.approach_angle == pytest.approx(math.atan2(1.0, 0.3))
    for part in ('finger width', 'palm size', 'arm'):
        assert part in frame.note


def test_frame_parallel_approach_is_deterministic():
    rng = np.random.default_rng(11)
    for _ in range(20):
        contacts = _random_chord(rng)
        x = (contacts[0] - contacts[1]) / np.linalg.norm(contacts[0] - contacts[1])
        limits = _random_plane(rng, contacts)
        for approach in (x, -x, x + 1e-9 * rng.normal(size=3)):
            frames = [jaw_frame(contacts, approach, lim) for lim in (limits, limits, None)]
            np.testing.assert_array_equal(frames[0].rotation, frames[1].rotation)
            assert not frames[0].approach_ok and 'parallel' in frames[0].note
            assert frames[0].approach_angle == pytest.approx(math.pi / 2, abs=1e-7)
            # With a plane: straight at it, -(n made normal to x).
            across = limits.plane_normal - (limits.plane_normal @ x) * x
            np.testing.assert_allclose(frames[0].rotation[:, 2],
                                       -across / np.linalg.norm(across), atol=1e-12)
            # Without: the input axis least aligned with x, made normal to it.
            axis = np.eye(3)[int(np.argmin(np.abs(x)))]
            axis = axis - (axis @ x) * x
            np.testing.assert_allclose(frames[2].rotation[:, 2], axis / np.linalg.norm(axis),
                                       atol=1e-12)
            _check_rotation(frames[2].rotation, contacts)


def test_vertical_chord_leaves_every_rotation_feasible():
    contacts = np.array([[0.0, 0.0, 0.1], [0.0, 0.0, 0.02]])
    limits = ContactLimits(plane_normal=np.array([0.0, 0.0, 1.0]))
    frame = jaw_frame(contacts, [1.0, 0.0, -1.0], limits)
    assert frame.approach_ok
    np.testing.assert_allclose(frame.rotation[:, 2], [1.0, 0.0, 0.0], atol=1e-15)


def test_frame_pose_matches_the_result_convention():
    rng = np.random.default_rng(21)
    for _ in range(30):
        contacts = _random_chord(rng)
        frame = jaw_frame(contacts, rng.normal(size=3), _random_plane(rng, contacts))
        centre = evaluate_jaw(contacts, 0.5).grip_center
        position, quaternion = frame_pose(frame, centre)
        np.testing.assert_array_equal(position, centre)
        assert quaternion[3] >= 0.0
        expect = Rotation.from_matrix(frame.rotation).as_quat()
        expect = -expect if expect[3] < 0 else expect
        np.testing.assert_allclose(quaternion, expect, atol=1e-12)
        # The planner's grasp_pose path (hand_frame with z as the grip normal) agrees.
        origin, rotation = hand_frame(contacts, centre, frame.rotation[:, 2])
        np.testing.assert_allclose(origin, position, atol=0)
        np.testing.assert_allclose(rotation, frame.rotation, atol=1e-12)


def test_jaw_frame_rejects_bad_input():
    contacts = np.array([[0.0, 0.0, 0.05], [0.1, 0.0, 0.05]])
    with pytest.raises(InvalidParameterError, match='approach'):
        jaw_frame(contacts, [0.0, 0.0, 0.0])
    with pytest.raises(InvalidParameterError, match='approach'):
        jaw_frame(contacts, [0.0, math.nan, 1.0])
    with pytest.raises(InvalidParameterError, match='approach'):
        jaw_frame(contacts, [0.0, 1.0])
    below = ContactLimits(plane_normal=np.array([0.0, 0.0, 1.0]), plane_offset=-0.06)
    with pytest.raises(InvalidParameterError, match='below the support plane'):
        jaw_frame(contacts, None, below)
    with pytest.raises(DegenerateShapeError):
        jaw_frame([[1.0, 1.0, 1.0]] * 2)
    frame = jaw_frame(contacts)
    with pytest.raises(InvalidShapeError):
        frame_pose(frame, [0.0, 1.0])
    with pytest.raises(InvalidShapeError):
        frame_pose(frame, [0.0, math.inf, 1.0])
