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

"""The hand-limited circumscribing prism against independent brute-force oracles."""

import math
import os
import re

from grasp_planner_ros.core.errors import InvalidParameterError, InvalidShapeError
from grasp_planner_ros.core.hand import ContactLimits
from grasp_planner_ros.core.prism import _limited, max_circumscribing_prism
from grasp_planner_ros.core.prism.limited import limited_prisms
from grasp_planner_ros.core.tolerances import REL_LIMITED_GAP
import numpy as np
from oracles import prism_oracle
import prism_limited_oracles as orc
import pytest
from scipy.spatial import ConvexHull

MESHES = os.path.join(os.path.dirname(__file__), '..', '..', 'shared', 'meshes')
SIDE = 2.0 / math.sqrt(3.0)


def small_hull(seed, low=5, high=11):
    """Return the centred hull vertices of 5 to 10 random points (at most 10 vertices)."""
    rng = np.random.default_rng(seed)
    pts = rng.normal(size=(int(rng.integers(low, high)), 3)) * rng.uniform(0.3, 2.0, 3)
    hull = pts[ConvexHull(pts).vertices]
    return hull - hull.mean(axis=0)


def hand_of(limits):
    return (limits.max_span, limits.plane_normal, limits.plane_offset, limits.slack)


def limits_for(hull, seed):
    """Return limits that cut the unconstrained optimum: a span, a plane, or both."""
    radius = float(np.linalg.norm(hull, axis=1).max())
    best = orc.self_supporting(hull, (math.inf, None, 0.0, 0.0))[0]
    contacts = hull[best[2]]
    span = max(np.linalg.norm(contacts[i] - contacts[j]) for i in range(3) for j in range(3))
    kind = seed % 3
    normal, offset = None, 0.0
    if kind:
        normal = np.array([0.0, 0.0, 1.0])
        offset = -float(contacts[:, 2].min()) - 0.05 * radius
    limit = 0.85 * span if kind != 1 else math.inf
    return ContactLimits(max_span=limit, plane_normal=normal, plane_offset=offset,
                         slack=1e-12 * radius)


def check_attained(hull, limits, grasp):
    """Check a real prism: support contacts at its frame, feasible, size (2 / sqrt 3) F."""
    frame = grasp.extra['frame']
    assert np.allclose(frame.T @ frame, np.eye(3), atol=1e-10)
    assert np.linalg.det(frame) == pytest.approx(1.0, abs=1e-10)
    dirs = orc.E @ frame.T
    assert np.allclose(grasp.normals, -dirs, atol=1e-12)
    radius = float(np.linalg.norm(hull, axis=1).max())
    proj = hull @ dirs.T
    assert np.all(np.einsum('kj,kj->k', grasp.contacts, dirs)
                  >= proj.max(axis=0) - 1e-9 * radius)
    assert all(any(np.array_equal(c, v) for v in hull) for c in grasp.contacts)
    assert orc.allowed(grasp.contacts, hand_of(limits))
    value = orc.support_triple(hull, frame[None])[0][0]
    assert grasp.size == pytest.approx(SIDE * value, rel=1e-12)
    assert grasp.extra['outer_side'] == grasp.size
    assert np.allclose(grasp.extra['prism_axis'], frame[:, 2])


@pytest.mark.parametrize('seed', range(30))
def test_no_limits_is_todays_answer(seed):
    hull = small_hull(seed, 5, 40)
    res = limited_prisms(hull, ContactLimits(), 1)
    sol = max_circumscribing_prism(hull, distinct=True)
    assert len(res.grasps) == 1 and res.reason is None
    assert res.grasps[0].size == sol.outer_side
    assert np.array_equal(res.grasps[0].contacts, hull[sol.contact_indices])
    assert res.grasps[0].size == pytest.approx(prism_oracle(hull)[0], rel=1e-9)
    assert res.upper_bound == sol.upper_bound


@pytest.mark.parametrize('seed', range(150))
def test_constrained_optimum_against_sampling(seed):
    hull = small_hull(seed)
    limits = limits_for(hull, seed)
    hand = hand_of(limits)
    res = limited_prisms(hull, limits, 1)
    sampled = orc.sampled_optimum(hull, hand, samples=6000, seed=seed)
    feasible_p = [v for v, _, t in orc.self_supporting(hull, hand)]
    if not res.grasps:
        assert sampled == -math.inf and res.reason
        return
    grasp = res.grasps[0]
    check_attained(hull, limits, grasp)
    assert res.upper_bound >= grasp.size
    if res.upper_bound - grasp.size > 1.01 * REL_LIMITED_GAP * grasp.size:
        # The box budget stopped it (still certified): only at a degenerate optimum, one
        # vertex on two faces (a needle's tip), whose best frames form a curve.
        assert len({tuple(c) for c in grasp.contacts}) < 3
    # Attained, so at most the true optimum; certified, so at least every real sample.
    assert grasp.size >= SIDE * sampled * (1.0 - REL_LIMITED_GAP) - 1e-12
    assert res.upper_bound >= SIDE * sampled * (1.0 - 1e-12)
    if feasible_p:
        assert grasp.size >= SIDE * feasible_p[0] * (1.0 - 1e-12)


@pytest.mark.parametrize('seed', range(60))
def test_candidates_against_brute_force(seed):
    hull = small_hull(seed, 6, 10)
    limits = limits_for(hull, seed) if seed % 2 else ContactLimits(slack=1e-12)
    radius = float(np.linalg.norm(hull, axis=1).max())
    sep = 0.1 * radius
    res = limited_prisms(hull, limits, 6, sep)
    if not res.grasps:
        assert orc.sampled_optimum(hull, hand_of(limits), samples=4000) == -math.inf
        return
    for grasp in res.grasps:
        check_attained(hull, limits, grasp)
    first = res.grasps[0]
    ranked = [(first.contacts, first.size)] + [
        (hull[t], SIDE * v) for v, _, t in orc.self_supporting(hull, hand_of(limits))]
    want = orc.greedy(ranked, 6, sep)
    assert len(res.grasps) == len(want)
    for got, (contacts, size) in zip(res.grasps, want):
        assert got.size == pytest.approx(size, rel=1e-9)
        assert sorted(map(tuple, got.contacts)) == sorted(map(tuple, contacts))
    for a, b in zip(res.grasps, res.grasps[1:]):
        assert a.size >= b.size * (1.0 - 1e-12)


@pytest.mark.parametrize('seed', range(10))
def test_span_too_small_names_the_nearest_span(seed):
    hull = small_hull(seed)
    radius = float(np.linalg.norm(hull, axis=1).max())
    res = limited_prisms(hull, ContactLimits(max_span=0.05 * radius, slack=1e-12), 1)
    assert res.grasps == () and res.reason.startswith('max_span')
    assert '\n' not in res.reason
    low = float(re.search(r'at least ([0-9.e+-]+)', res.reason).group(1))
    hit = float(re.search(r'one spans ([0-9.e+-]+)', res.reason).group(1))
    assert low <= hit
    # A span a little below the certified least is still infeasible (the sampling agrees)...
    hand = (0.999 * low, None, 0.0, 0.0)
    assert orc.sampled_optimum(hull, hand, samples=4000, polish=0) == -math.inf
    # ... and the reported real span is feasible.
    again = limited_prisms(hull, ContactLimits(max_span=hit * (1 + 1e-5), slack=1e-12), 1)
    assert again.grasps


def test_plane_above_the_shape_is_infeasible():
    hull = small_hull(3)
    top = float(hull[:, 2].max())
    res = limited_prisms(hull, ContactLimits(plane_normal=np.array([0.0, 0.0, 1.0]),
                                             plane_offset=-top - 0.5), 1)
    assert res.grasps == () and res.reason.startswith('support_plane')
    assert '0.5' in res.reason


@pytest.mark.parametrize('seed', range(40))
def test_cone_bound_kernel_against_sampling(seed):
    rng = np.random.default_rng(seed)
    pts = rng.normal(size=(int(rng.integers(1, 6)), 3))
    c = rng.normal(size=3)
    c /= np.linalg.norm(c)
    d = float(rng.uniform(0.05, 1.0))
    t = rng.normal(size=3) * 0.3
    out = np.empty(len(pts))
    _limited.face_bounds(pts, np.arange(len(pts), dtype=np.int64), t, c, d, True, 1e-9, out)
    for i in range(len(pts)):
        others = [pts[i] - pts[j] for j in range(len(pts)) if j != i]
        want = orc.cap_region_max(pts[i] - t, c, d, others, seed=seed)
        if want == -math.inf:
            continue                    # an empty sample says nothing of a thin region
        assert out[i] >= want - 1e-12
        assert out[i] <= want + 1e-2 * np.linalg.norm(pts[i] - t)   # thin regions sample slowly


def test_bad_input_raises_one_line():
    hull = small_hull(1)
    with pytest.raises(InvalidParameterError):
        limited_prisms(hull, ContactLimits(), 0)
    with pytest.raises(InvalidParameterError):
        limited_prisms(hull, None, 1)
    with pytest.raises(InvalidShapeError):
        limited_prisms(hull[:, :2], ContactLimits(), 1)


def _mesh(name):
    path = os.path.join(MESHES, name)
    if not os.path.exists(path):
        pytest.skip('../shared/meshes is not present')
    with open(path) as f:
        verts = np.array([[float(x) for x in line.split()[1:4]] for line in f
                          if line.startswith('v ')])
    verts *= 0.15 / float(np.ptp(verts, axis=0).max())
    hull = verts[ConvexHull(verts).vertices]
    return hull - hull.mean(axis=0)


@pytest.mark.parametrize('name', ['beetle.obj'])
def test_real_mesh_on_a_table(name):
    # The smallest mesh only (208 hull vertices, about 30 s): the search is numpy-bound.
    hull = _mesh(name)
    normal = np.array([0.0, 0.0, 1.0])
    limits = ContactLimits(max_span=0.09, plane_normal=normal,
                           plane_offset=-float(hull[:, 2].min()) - 0.01, slack=1e-13)
    res = limited_prisms(hull, limits, 1)
    assert res.grasps, res.reason
    assert res.grasps[0].size <= max_circumscribing_prism(hull).upper_bound
    for grasp in res.grasps:
        check_attained(hull, limits, grasp)
    assert res.upper_bound - res.grasps[0].size <= 1.01 * REL_LIMITED_GAP * res.upper_bound
    sampled = orc.sampled_optimum(hull, hand_of(limits), samples=3000, polish=2)
    assert res.grasps[0].size >= SIDE * sampled * (1.0 - REL_LIMITED_GAP)
