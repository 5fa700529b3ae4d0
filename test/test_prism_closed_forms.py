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
The closed forms every 3-D search shares (``_closed_forms``), each once against numpy.

The references share no code with the kernels: singular values and polar factors from
numpy's SVD, cap maxima from dense sampling of the cap, meeting points from a least-squares
solve, rotations from scipy.
"""

from grasp_planner_ros.core.prism import _closed_forms
from grasp_planner_ros.core.tolerances import REL_RANK
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

#: The face normals' in-plane parts e_k (3, 2).
E2 = np.array([[np.cos(2 * np.pi * k / 3), np.sin(2 * np.pi * k / 3)] for k in range(3)])


def _triples(seed, count=200):
    """Return va, vb, vc (count, 3): random triples, a quarter of rank 1 and some of rank 0."""
    rng = np.random.default_rng(seed)
    v = rng.normal(size=(3, count, 3)) * 10.0 ** rng.uniform(-6, 6, (1, count, 1))
    v[2, 0::4] = v[1, 0::4]                 # two faces on one vertex: M of rank 1
    v[1:, 1::8] = v[0, 1::8]                # one vertex on all faces: M = 0
    return v


def _nuclear(v):
    """Return sigma_1 + sigma_2 of M = sum_k v_k e_k^T (v (3, n, 3)), by numpy's SVD."""
    m = np.einsum('kni,kj->nij', v, E2)
    return np.linalg.svd(m, compute_uv=False).sum(axis=1)


@pytest.mark.parametrize('seed', range(4))
def test_procrustes_values_is_the_nuclear_norm(seed):
    v = _triples(seed)
    out = np.empty(v.shape[1])
    _closed_forms.procrustes_values(*(np.ascontiguousarray(x) for x in v), out)
    expected = _nuclear(v)
    scale = np.abs(v).max(axis=(0, 2))
    assert np.all(np.abs(out - expected) <= 1e-12 * expected + 1e-14 * scale)
    assert np.all(out[1::8] == 0.0)


@pytest.mark.parametrize('seed', range(4))
def test_frame_of_triple_attains_the_value_and_is_a_rotation(seed):
    v = _triples(seed, count=60)
    expected = _nuclear(v)
    frame = np.empty((3, 3))
    for n in range(v.shape[1]):
        cols = np.ascontiguousarray(v[:, n].T)
        value = _closed_forms.frame_of_triple(cols, 0, 1, 2, REL_RANK, frame)
        scale = np.abs(cols).max()
        assert value == pytest.approx(expected[n], rel=1e-12, abs=1e-14 * scale)
        assert np.allclose(frame.T @ frame, np.eye(3), atol=1e-12)
        assert np.linalg.det(frame) == pytest.approx(1.0, abs=1e-12)
        # The frame attains it: sum_k v_k.(R e_k) is the value.
        got = np.einsum('ki,ik->', v[:, n], frame[:, :2] @ E2.T)
        assert got == pytest.approx(expected[n], rel=1e-12, abs=1e-14 * scale)


def test_frame_of_triple_reads_columns_of_any_vertices():
    # A triple of columns of a larger hull, in any order and with repeats.
    rng = np.random.default_rng(3)
    cols = np.ascontiguousarray(rng.normal(size=(3, 9)))
    frame = np.empty((3, 3))
    for a, b, c in ((0, 1, 2), (8, 3, 5), (4, 4, 7), (6, 6, 6)):
        value = _closed_forms.frame_of_triple(cols, a, b, c, REL_RANK, frame)
        expected = _nuclear(cols.T[[a, b, c]][:, None, :])[0]
        assert value == pytest.approx(expected, rel=1e-12, abs=1e-15)
        got = np.einsum('ki,ik->', cols.T[[a, b, c]], frame[:, :2] @ E2.T)
        assert got == pytest.approx(expected, rel=1e-12, abs=1e-15)


def _pair_matrix(vi, vj):
    """Return the pair's part of M (3, 2): v_i e_0^T + v_j e_1^T."""
    return np.outer(vi, E2[0]) + np.outer(vj, E2[1])


@pytest.mark.parametrize('seed', range(4))
def test_pair_terms_are_the_pair_svd_and_polar_factor(seed):
    rng = np.random.default_rng(seed)
    for _ in range(200):
        vi, vj = rng.normal(size=(2, 3)) * rng.uniform(0.01, 3.0)
        p2, s2, *u = _closed_forms.pair_terms_of(*vi, *vj)
        left, sv, right = np.linalg.svd(_pair_matrix(vi, vj), full_matrices=False)
        assert p2 == pytest.approx(sv.sum(), rel=1e-12)
        assert s2 == pytest.approx(sv[1], rel=1e-9)
        if sv[1] > 1e-3 * sv[0]:
            # u* = Q e_2, Q = U V^T the polar factor: the pair's best frame.
            assert np.allclose(u, (left @ right) @ E2[2], atol=1e-9)


def test_pair_terms_of_rank_deficient_and_nearly_rank_one_pairs():
    rng = np.random.default_rng(8)
    v = rng.normal(size=3)
    # m1 = v_i - v_j / 2 = 0 (rank 1), v_j = 0 (rank 1) and both zero: s2 = 0, u* = 0.
    for vi, vj in ((v, 2.0 * v), (v, np.zeros(3)), (np.zeros(3), np.zeros(3))):
        p2, s2, *u = _closed_forms.pair_terms_of(*vi, *vj)
        assert p2 == pytest.approx(np.linalg.svd(_pair_matrix(vi, vj),
                                                 compute_uv=False).sum(), rel=1e-12)
        assert s2 == 0.0 and u == [0.0, 0.0, 0.0]
    # Nearly rank 1: s2 to rounding relative to itself, not to P2.
    for eps in (1e-4, 1e-6):
        vj = 2.0 * v + eps * rng.normal(size=3)
        _, s2, *_ = _closed_forms.pair_terms_of(*v, *vj)
        sv = np.linalg.svd(_pair_matrix(v, vj), compute_uv=False)
        assert s2 == pytest.approx(sv[1], rel=1e-7)


def _cap_directions(u0, d, polar=201, around=2001):
    """Return unit directions (n, 3) sampling the cap of radius d about u0 densely."""
    p = np.cross(u0, [1.0, 0.0, 0.0] if abs(u0[0]) < 0.9 else [0.0, 1.0, 0.0])
    p /= np.linalg.norm(p)
    q = np.cross(u0, p)
    theta = np.linspace(0.0, d, polar)[:, None]
    phi = np.linspace(0.0, 2 * np.pi, around, endpoint=False)[None, :]
    dirs = (np.cos(theta)[..., None] * u0 + np.sin(theta)[..., None]
            * (np.cos(phi)[..., None] * p + np.sin(phi)[..., None] * q))
    return dirs.reshape(-1, 3)


@pytest.mark.parametrize('seed', range(4))
def test_cap_max_is_the_maximum_over_the_cap(seed):
    rng = np.random.default_rng(seed)
    for _ in range(6):
        u0 = rng.normal(size=3)
        u0 /= np.linalg.norm(u0)
        w = rng.normal(size=3) * rng.uniform(0.1, 2.0)
        d = rng.uniform(0.01, 0.5 * np.pi)
        got = _closed_forms.cap_max_of(w @ u0, w @ w, np.cos(d), np.sin(d))
        sampled = float((_cap_directions(u0, d) @ w).max())
        # Never below a direction of the cap (a valid bound), and tight up to the sampling.
        assert got >= sampled - 1e-14
        assert got <= sampled + 1e-5 * np.linalg.norm(w)


@pytest.mark.parametrize('seed', range(4))
def test_cap_max_inside_and_outside_the_cap(seed):
    rng = np.random.default_rng(10 + seed)
    for _ in range(50):
        u0 = rng.normal(size=3)
        u0 /= np.linalg.norm(u0)
        d = rng.uniform(0.01, 0.5 * np.pi)
        w = rng.normal(size=3) * rng.uniform(0.1, 2.0)
        norm = np.linalg.norm(w)
        angle = np.arccos(np.clip(w @ u0 / norm, -1.0, 1.0))
        got = _closed_forms.cap_max_of(w @ u0, w @ w, np.cos(d), np.sin(d))
        if angle <= d:
            # w's own direction is in the cap: |w|.
            assert got == pytest.approx(norm, rel=1e-12)
        else:
            # The nearest direction of the cap is on its rim, d from u0 towards w.
            assert got == pytest.approx(norm * np.cos(angle - d), rel=1e-9, abs=1e-12 * norm)
    # On the axis, pointing away, and zero.
    u0 = np.array([0.0, 0.0, 1.0])
    d = 0.3
    for w, expected in ((2.0 * u0, 2.0), (-2.0 * u0, -2.0 * np.cos(d)), (0.0 * u0, 0.0)):
        got = _closed_forms.cap_max_of(w @ u0, w @ w, np.cos(d), np.sin(d))
        assert got == pytest.approx(expected, rel=1e-12, abs=1e-15)


def _normal_lines_point(contacts, frame):
    """Least-squares point of the lines through contacts[k] along u_k = R e_k (numpy)."""
    u = (frame[:, :2] @ E2.T).T
    proj = np.eye(3)[None] - u[:, :, None] * u[:, None, :]
    lhs = proj.reshape(9, 3)
    rhs = np.einsum('kij,kj->ki', proj, contacts).reshape(9)
    return np.linalg.lstsq(lhs, rhs, rcond=None)[0]


@pytest.mark.parametrize('seed', range(4))
def test_meeting_point_is_the_least_squares_point_of_the_normal_lines(seed):
    rng = np.random.default_rng(seed)
    cols = np.ascontiguousarray(rng.normal(size=(3, 12)))
    for _ in range(20):
        sup = rng.integers(0, 12, 3).astype(np.int64)
        frame = Rotation.random(random_state=rng).as_matrix()
        t, t2 = _closed_forms.meeting_point_of(cols, sup, frame)
        expected = _normal_lines_point(cols.T[sup], frame)
        assert np.allclose(t, expected, atol=1e-12)
        assert t2 == pytest.approx(expected @ expected, rel=1e-12)


def test_meeting_point_of_concurrent_lines_is_their_common_point():
    # Contacts c + lambda_k u_k (a Lemma 3 configuration): the lines meet at c.
    rng = np.random.default_rng(5)
    frame = Rotation.random(random_state=5).as_matrix()
    u = (frame[:, :2] @ E2.T).T
    c = rng.normal(size=3)
    contacts = c + rng.uniform(0.5, 2.0, (3, 1)) * u
    cols = np.ascontiguousarray(contacts.T)
    t, t2 = _closed_forms.meeting_point_of(cols, np.arange(3, dtype=np.int64), frame)
    assert np.allclose(t, c, atol=1e-12)
    assert t2 == pytest.approx(c @ c, rel=1e-12)


def test_rotation_of_matches_rotation_vectors():
    rng = np.random.default_rng(7)
    vectors = rng.uniform(-np.pi, np.pi, (500, 3))
    vectors[0] = 0.0
    vectors[1] = [1e-20, 0.0, 0.0]
    vectors[2] = [0.0, 0.0, np.pi]
    expected = Rotation.from_rotvec(vectors).as_matrix()
    out = np.empty((3, 3))
    for c, r in zip(vectors, expected):
        _closed_forms.rotation_of(c[0], c[1], c[2], out)
        assert np.allclose(out, r, atol=1e-13)
