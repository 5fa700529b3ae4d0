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
``q_inplane`` against linear programs over the contacts' real 3-D wrenches.

The oracle shares nothing with :mod:`grasp_planner_ros.core.inplane`: each finger's force
is a non-negative combination of the N edges ``n + mu (cos t T + sin t Z)`` of a polyhedral
friction cone (unit normal component each, so a finger's normal force is the sum of its
multipliers), the wrench of an edge is ``(e, p x e)`` in 3-D, and scipy's HiGHS finds the
largest pure moment ``m u`` within the grip plane (``u`` a unit vector in it) that the
grasp balances with zero force normal to the plane under the finger-force norm.  The
in-plane force and the moment normal to the plane are other wrench classes (the paper's
decoupled wrenches); a second oracle also demands their balance, to check what the docs say
about it.  The polygon inscribed in the circular cone reaches ``mu`` normal to the plane
exactly when an edge points along Z (N a multiple of 4); otherwise its reach is ``mu``
times the largest ``|sin t|``, which brackets the LP in ``[cos(pi / N), 1]`` of the truth.
"""

import math

from grasp_planner_ros.core.inplane import inplane_moment, min_altitude
from grasp_planner_ros.core.planner import plan_grasp
from grasp_planner_ros.core.quality import evaluate_grasp
import numpy as np
from oracles import random_convex
import pytest
from scipy.optimize import linprog

NORMS = ('l1', 'linf')
DIRECTIONS = 180
LP_RTOL = 1e-7


def _edge_wrenches(contacts, normals, mu, edges):
    """(6, 3 * edges) wrench columns; contacts and normals (3, 2) in the grip plane z = 0."""
    cols = []
    for (px, py), (nx, ny) in zip(contacts, normals):
        length = math.hypot(nx, ny)
        n3 = np.array([nx, ny, 0.0]) / length
        t3 = np.array([-ny, nx, 0.0]) / length
        p3 = np.array([px, py, 0.0])
        for j in range(edges):
            angle = 2.0 * math.pi * j / edges
            e = n3 + mu * (math.cos(angle) * t3 + math.sin(angle) * np.array([0.0, 0.0, 1.0]))
            cols.append(np.concatenate([e, np.cross(p3, e)]))
    return np.array(cols).T


def _radial(wrenches, u, norm, edges, coupled=False):
    """Largest m with the in-plane moment m u (u unit, in the plane) balanced."""
    count = wrenches.shape[1]
    # Variables: the edge multipliers, then m.  Balanced: f_z = 0, (M_x, M_y) = m u, and in
    # the coupled oracle also f_x = f_y = M_z = 0.
    rows = [2, 3, 4] + ([0, 1, 5] if coupled else [])
    a_eq = np.hstack([wrenches[rows], np.zeros((len(rows), 1))])
    a_eq[1, -1], a_eq[2, -1] = -u[0], -u[1]
    fingers = count // edges
    if norm == 'l1':
        a_ub = np.hstack([np.ones((1, count)), np.zeros((1, 1))])
        b_ub = [1.0]
    else:
        a_ub = np.hstack([np.kron(np.eye(fingers), np.ones((1, edges))),
                          np.zeros((fingers, 1))])
        b_ub = np.ones(fingers)
    cost = np.zeros(count + 1)
    cost[-1] = -1.0
    res = linprog(cost, A_ub=a_ub, b_ub=b_ub, A_eq=a_eq, b_eq=np.zeros(len(rows)),
                  bounds=[(0.0, None)] * (count + 1), method='highs')
    assert res.status == 0, res.message
    return -res.fun


def _worst_direction(contacts):
    """Return the unit vector along the longest side of the contact triangle."""
    sides = [contacts[(k + 1) % 3] - contacts[k] for k in range(3)]
    side = max(sides, key=np.linalg.norm)
    return side / np.linalg.norm(side)


def _lp_profile(contacts, normals, mu, norm, edges, coupled=False):
    wrenches = _edge_wrenches(contacts, normals, mu, edges)
    angles = np.linspace(0.0, math.pi, DIRECTIONS, endpoint=False)   # m(u) = m(-u)
    sampled = [_radial(wrenches, (math.cos(a), math.sin(a)), norm, edges, coupled)
               for a in angles]
    worst = _radial(wrenches, _worst_direction(contacts), norm, edges, coupled)
    return worst, min(sampled)


def _random_grasp(rng):
    contacts = rng.normal(size=(3, 2)) * rng.uniform(0.1, 10.0)
    normals = rng.normal(size=(3, 2))
    return contacts, normals


@pytest.mark.parametrize('norm', NORMS)
@pytest.mark.parametrize('seed', range(12))
def test_closed_form_is_the_lp_optimum(seed, norm):
    rng = np.random.default_rng(seed)
    contacts, normals = _random_grasp(rng)
    mu = float(rng.uniform(0.05, 1.5))
    ev = evaluate_grasp(contacts, normals, mu, norm)
    worst, sampled = _lp_profile(contacts, normals, mu, norm, edges=8)
    # The worst direction is parallel to the longest side and reaches the closed form; no
    # sampled direction does worse.
    assert worst == pytest.approx(ev.q_inplane, rel=LP_RTOL, abs=1e-12)
    assert sampled >= ev.q_inplane * (1.0 - LP_RTOL)


@pytest.mark.parametrize('edges', [5, 6, 7, 9, 12, 16])
def test_polyhedral_cone_error_is_bracketed(edges):
    rng = np.random.default_rng(100 + edges)
    contacts, normals = _random_grasp(rng)
    mu = 0.6
    exact = evaluate_grasp(contacts, normals, mu, 'linf').q_inplane
    worst, _ = _lp_profile(contacts, normals, mu, 'linf', edges)
    reach = max(abs(math.sin(2.0 * math.pi * j / edges)) for j in range(edges))
    assert worst == pytest.approx(exact * reach, rel=LP_RTOL)
    assert exact * math.cos(math.pi / edges) * (1.0 - LP_RTOL) <= worst <= exact
    if edges % 4 == 0:
        assert worst == pytest.approx(exact, rel=LP_RTOL)


def test_hand_values():
    # A 3-4-5 right triangle: altitudes 4, 3 and 12 / 5; the longest side is the hypotenuse.
    contacts = np.array([[0.0, 0.0], [3.0, 0.0], [0.0, 4.0]])
    normals = -contacts + contacts.mean(axis=0)
    assert min_altitude(contacts) == pytest.approx(2.4)
    assert evaluate_grasp(contacts, normals, 0.5, 'linf').q_inplane == pytest.approx(1.2)
    assert evaluate_grasp(contacts, normals, 0.5, 'l1').q_inplane == pytest.approx(0.6)
    assert inplane_moment(2.4, 0.0, 'l1') == 0.0
    assert min_altitude(np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]])) == 0.0
    assert min_altitude(np.zeros((3, 2))) == 0.0
    two = evaluate_grasp(contacts[:2], normals[:2], 0.5, 'l1')
    assert two.q_inplane is None and two.min_altitude is None


def test_scale_and_offset():
    rng = np.random.default_rng(7)
    contacts, normals = _random_grasp(rng)
    base = evaluate_grasp(contacts, normals, 0.4, 'l1').q_inplane
    moved = evaluate_grasp(contacts * 1e3 + 1e6, normals, 0.4, 'l1').q_inplane
    assert moved == pytest.approx(base * 1e3, rel=1e-6)


@pytest.mark.parametrize('seed', range(4))
def test_circumscribed_optimum_coupled_balance(seed):
    """
    At Criterion 1's optimum (normals 120 degrees apart and concurrent) the coupled problem.

    Demanding the in-plane force and the normal moment balanced as well changes nothing
    under L-infinity (equal normal forces and no in-plane friction balance them) and can
    only lower the value under L1, never below a third of mu h_min (the equal-force choice).
    """
    rng = np.random.default_rng(200 + seed)
    result = plan_grasp(random_convex(rng, 12), fingers=3, friction=0.5)
    contacts, normals = result.contacts, result.normals
    h = min_altitude(contacts)
    worst, sampled = _lp_profile(contacts, normals, 0.5, 'linf', edges=8, coupled=True)
    assert worst == pytest.approx(0.5 * h, rel=LP_RTOL)
    assert sampled >= 0.5 * h * (1.0 - LP_RTOL)
    _, sampled = _lp_profile(contacts, normals, 0.5, 'l1', edges=8, coupled=True)
    assert 0.5 * h / 3.0 * (1.0 - LP_RTOL) <= sampled <= 0.5 * h / 2.0 * (1.0 + LP_RTOL)


def test_the_equilateral_contact_triangle_is_not_always_the_best_in_plane():
    """
    Section 5.1's perturbation argument does not hold at the boundary (docs/inscribed.md).

    Grasping this triangle at its own corners gives a larger minimum altitude, so a larger
    q_inplane, than its largest inscribed equilateral triangle; the planner returns the
    latter, as the paper (and the criterion) define it.
    """
    triangle = np.array([[0.0, 0.0], [1.0, 0.0], [0.2, 0.6]])
    inscribed = plan_grasp(triangle, criterion='inscribed')
    assert min_altitude(triangle) == pytest.approx(0.6)
    assert inscribed.min_altitude < 0.53 < 0.6
    corners = evaluate_grasp(triangle, triangle.mean(axis=0) - triangle, 0.5, 'l1')
    assert corners.q_inplane > 1.1 * inscribed.q_inplane
