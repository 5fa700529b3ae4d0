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

"""The enumeration of vertex triples: the Procrustes value, its frame, and the optimum."""

from grasp_planner_ros.core.errors import DegenerateShapeError
from grasp_planner_ros.core.prism import enumeration
import numpy as np
from oracles import prism_oracle
from prism_helpers import E, hull, random_polytope, SIDE_PER_F, support_sum
import pytest
from scipy.optimize import minimize
from scipy.spatial.transform import Rotation


def _dense_max(va, vb, vc, rng, starts=24):
    """Maximise sum_k v_k.R e_k over SO(3) numerically (rotation-vector parametrisation)."""
    v = np.stack([va, vb, vc])

    def neg(x):
        return -np.einsum('ki,ki->', v, (Rotation.from_rotvec(x).as_matrix() @ E.T).T)

    best = -np.inf
    for _ in range(starts):
        res = minimize(neg, rng.uniform(-np.pi, np.pi, 3), method='BFGS',
                       options={'gtol': 1e-12})
        best = max(best, -res.fun)
    return best


@pytest.mark.parametrize('seed', range(6))
def test_procrustes_value_is_the_maximum_over_rotations(seed):
    # The paper's constant-time check: the closed form is the best frame for fixed contacts.
    rng = np.random.default_rng(seed)
    va, vb, vc = rng.normal(size=(3, 3)) * rng.uniform(0.1, 3.0)
    closed = float(enumeration.procrustes_value(va, vb, vc))
    assert closed == pytest.approx(_dense_max(va, vb, vc, rng), rel=1e-9)
    # The value depends on the unordered triple only (a mirror frame swaps two faces).
    assert float(enumeration.procrustes_value(vb, va, vc)) == pytest.approx(closed, rel=1e-14)
    assert float(enumeration.procrustes_value(vc, vb, va)) == pytest.approx(closed, rel=1e-14)
    # The frame the solver reports attains it.
    frame = enumeration.triple_frame(np.stack([va, vb, vc]).T, (0, 1, 2))
    got = np.einsum('ki,ki->', np.stack([va, vb, vc]), (frame @ E.T).T)
    assert got == pytest.approx(closed, rel=1e-12)


def test_procrustes_value_broadcasts():
    rng = np.random.default_rng(1)
    va = rng.normal(size=(4, 1, 3))
    vb = rng.normal(size=(1, 5, 3))
    vc = rng.normal(size=3)
    got = enumeration.procrustes_value(va, vb, vc)
    assert got.shape == (4, 5)
    for i in range(4):
        for j in range(5):
            m = np.outer(va[i, 0], E[0]) + np.outer(vb[0, j], E[1]) + np.outer(vc, E[2])
            assert got[i, j] == pytest.approx(np.linalg.svd(m, compute_uv=False).sum(),
                                              rel=1e-12)


@pytest.mark.parametrize('seed', range(12))
def test_enumerate_triples_matches_the_svd_oracle(seed):
    # The compiled outright enumeration (unit radius, as the solver calls it).
    pts = random_polytope(seed)
    pts = (pts - pts.mean(axis=0)) / np.linalg.norm(pts - pts.mean(axis=0), axis=1).max()
    value, triple = enumeration.enumerate_triples(pts)
    expected, _ = prism_oracle(pts)
    assert SIDE_PER_F * value == pytest.approx(expected, rel=1e-12)
    assert triple[0] <= triple[1] <= triple[2]
    assert float(enumeration.procrustes_value(*pts[triple])) == pytest.approx(value, rel=1e-14)


def test_enumerate_triples_lets_one_vertex_touch_two_faces():
    # A needle: its best prism has two faces on one tip (a multiset, not a set).
    pts = np.array([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 1e-3, 0.0], [0.0, 0.0, 1e-3]])
    value, triple = enumeration.enumerate_triples(pts)
    expected, oracle_t = prism_oracle(pts)
    assert SIDE_PER_F * value == pytest.approx(expected, rel=1e-12)
    assert len(set(triple.tolist())) == 2 and len(set(oracle_t.tolist())) == 2


@pytest.mark.parametrize('seed', range(0, 60, 5))
def test_prism_enumeration_matches_the_svd_oracle(seed):
    pts = random_polytope(seed) * 10.0 ** (seed % 7 - 3)
    side, triple, frame = enumeration.prism_enumeration(pts)
    expected, _ = prism_oracle(pts)
    assert side == pytest.approx(expected, rel=1e-12)
    # Its frame is a rotation attaining it, and its triple is worth it.
    assert np.allclose(frame.T @ frame, np.eye(3), atol=1e-12)
    assert np.linalg.det(frame) == pytest.approx(1.0, abs=1e-12)
    assert SIDE_PER_F * support_sum(pts, frame) == pytest.approx(expected, rel=1e-12)
    centred = pts - pts.mean(axis=0)
    assert SIDE_PER_F * float(enumeration.procrustes_value(*centred[triple])) == \
        pytest.approx(expected, rel=1e-12)


def test_prism_enumeration_in_chunks():
    # More multisets than one chunk holds: the chunked loop must keep the best of all.
    rng = np.random.default_rng(4)
    pts = rng.normal(size=(200, 3))
    pts = hull(pts / np.linalg.norm(pts, axis=1, keepdims=True) * (1.0, 0.5, 0.3))
    assert len(pts) ** 2 > enumeration._CHUNK
    side, triple, _ = enumeration.prism_enumeration(pts)
    value, best_t = enumeration.enumerate_triples(pts - 0.5 * (pts.min(0) + pts.max(0)))
    assert side == pytest.approx(SIDE_PER_F * value, rel=1e-12)
    assert sorted(triple.tolist()) == sorted(best_t.tolist())


def test_prism_enumeration_needs_three_points():
    with pytest.raises(DegenerateShapeError, match='at least 3'):
        enumeration.prism_enumeration(np.eye(3)[:2])
