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
Shapes, forced searches and solution checks shared by the 3-D prism solver's tests.

The searches are forced through :func:`grasp_planner_ros.core.prism.solver._solve` with a
:class:`~grasp_planner_ros.core.prism.choice.Tuning` that leaves the chooser one choice.
``_solve`` takes unit-radius points: :func:`unit_local` makes them, and its radius turns a
value F back into a side, s_o = (2 / sqrt 3) F radius.
"""

import dataclasses
import math

from grasp_planner_ros.core.prism import solver
from grasp_planner_ros.core.prism.choice import DEFAULT_TUNING
from grasp_planner_ros.core.prism.enumeration import enumerate_triples, procrustes_value
from grasp_planner_ros.core.tolerances import REL_EXACT
import numpy as np
import pytest
from scipy.spatial import ConvexHull
from scipy.spatial.transform import Rotation

__all__ = ['E', 'FORCE_BAND', 'FORCE_BOXES', 'FORCE_PRUNED', 'HUGE', 'SIDE_PER_F',
           'check_solution', 'enumerated_side', 'forced', 'hull', 'pruned_with_budget',
           'random_polytope', 'solve_forced', 'support_sum', 'unit_local']

#: The in-plane face normals e_k (3, 3) of the identity frame.
E = np.array([[np.cos(2 * np.pi * k / 3), np.sin(2 * np.pi * k / 3), 0.0] for k in range(3)])
#: s_o per unit of F (Lemma 2 of the paper).
SIDE_PER_F = 2.0 / math.sqrt(3.0)
#: A limit no prediction reaches (finite, so that a tiny ``overrun`` makes a budget of it).
HUGE = 1e300


def forced(**changes):
    """Return the default tuning with ``changes``, enumerating outright only 3 vertices."""
    return dataclasses.replace(DEFAULT_TUNING, **dict({'enum_max': 3}, **changes))


#: The branch and bound alone (no pruned enumeration, no band search).
FORCE_BOXES = forced(pruned_predicted=-1.0, pruned_round_predicted=-1.0, band_round=math.inf)
#: The pruned enumeration whatever its predicted work (then the boxes, never run).
FORCE_PRUNED = forced(pruned_predicted=math.inf,
                      pruned_round_predicted=math.inf, band_round=math.inf)
#: The band search on any hull: its roundness and centre tests and its work limit lifted.
FORCE_BAND = forced(pruned_predicted=-1.0, pruned_round_predicted=-1.0, band_round=0.0,
                    band_work_per_vertex=math.inf, band_max_centre=math.inf)


def pruned_with_budget(budget, **changes):
    """
    Return a tuning forcing the pruned enumeration with a work ``budget`` (its units).

    The chooser gives it ``overrun`` times its limit: a limit no prediction reaches times
    a tiny ``overrun`` is the budget.
    """
    return forced(**dict({'pruned_predicted': HUGE,
                          'pruned_round_predicted': HUGE, 'band_round': math.inf,
                          'overrun': budget / HUGE}, **changes))


def hull(points):
    """Return the convex hull vertices of (n, 3) points (qhull)."""
    return points[ConvexHull(points).vertices]


def random_polytope(seed):
    """Return the hull of 4 to 80 random points: in a ball, on a sphere or anisotropic."""
    rng = np.random.default_rng(seed)
    kind = ('ball', 'sphere', 'aniso')[seed % 3]
    count = int(rng.integers(4, 81))
    if kind == 'sphere':
        pts = rng.normal(size=(count, 3))
        pts /= np.linalg.norm(pts, axis=1, keepdims=True)
    elif kind == 'ball':
        pts = rng.normal(size=(count, 3))
        pts *= (rng.random(count) ** (1 / 3) / np.linalg.norm(pts, axis=1))[:, None]
    else:
        pts = rng.normal(size=(count, 3)) * rng.uniform(0.05, 3.0, 3)
        pts = pts @ Rotation.random(random_state=seed).as_matrix().T
    return hull(pts + rng.normal(size=3) * 0.1)


def support_sum(points, frame):
    """Return F(R) = sum_k max_v v.(R e_k), by numpy."""
    return float((points @ (frame @ E.T)).max(axis=0).sum())


def unit_local(points):
    """Return (points centred on their bounding box and scaled to unit radius, radius)."""
    local = points - 0.5 * (points.min(axis=0) + points.max(axis=0))
    radius = float(np.linalg.norm(local, axis=1).max())
    return local / radius, radius


def enumerated_side(points):
    """
    Return the optimum s_o of points (h, 3) by the compiled outright enumeration (O(h^3)).

    The reference for hulls too large for the numpy oracles (it is checked against the SVD
    oracle in test_prism_enumeration); the points are centred first, for precision.
    """
    local = points - 0.5 * (points.min(axis=0) + points.max(axis=0))
    return SIDE_PER_F * enumerate_triples(local)[0]


def solve_forced(points, tuning, threads=1, spare_bytes=math.inf):
    """
    Return (side, upper side, triple, search) of ``_solve`` on points (h, 3), input units.

    The triple indexes ``points``; the sides are s_o = (2 / sqrt 3) F radius.
    """
    unit, radius = unit_local(points)
    value, upper, triple, search = solver._solve(unit, tuning=tuning, threads=threads,
                                                 spare_bytes=spare_bytes)
    scale = SIDE_PER_F * radius
    return value * scale, upper * scale, np.asarray(triple), search


def assert_attained(points, triple, side):
    """Assert that the vertex triple (indices into points) attains the outer side ``side``."""
    centred = points - 0.5 * (points.min(axis=0) + points.max(axis=0))
    assert 2 / np.sqrt(3) * float(procrustes_value(*centred[triple])) == \
        pytest.approx(side, rel=1e-12)


def check_solution(points, sol):
    """Check a PrismSolution's structure: a certified, attained prism with its contacts."""
    assert sol.upper_bound >= sol.outer_side
    assert sol.upper_bound - sol.outer_side <= REL_EXACT * sol.outer_side
    r = sol.frame
    assert np.allclose(r.T @ r, np.eye(3), atol=1e-12)
    assert np.linalg.det(r) == pytest.approx(1.0, abs=1e-12)
    assert np.allclose(sol.directions, (r @ E.T).T, atol=1e-12)
    assert np.allclose(sol.axis, r[:, 2])
    for arr in (sol.frame, sol.axis, sol.directions, sol.contact_indices):
        assert not arr.flags.writeable
    # The reported side is the support sum of the reported frame (Lemma 2) ...
    assert SIDE_PER_F * support_sum(points, r) == pytest.approx(sol.outer_side, rel=REL_EXACT)
    # ... and the contacts are support vertices of their faces.
    contacts = points[sol.contact_indices]
    proj = np.einsum('ki,ki->k', contacts, sol.directions)
    hmax = (points @ sol.directions.T).max(axis=0)
    assert np.all(hmax - proj <= 1e-9 * np.abs(points).max())
