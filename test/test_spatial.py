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

"""The exact 3-D prism solver against the O(h^3) enumeration, known answers and Lemma 3."""

from pathlib import Path

from grasp_planner_ros import spatial
from grasp_planner_ros.errors import DegenerateShapeError, InvalidShapeError
from grasp_planner_ros.tolerances import REL_EXACT
import numpy as np
import pytest
from scipy.optimize import minimize
from scipy.spatial import ConvexHull
from scipy.spatial.transform import Rotation
import trimesh

MESH_DIR = Path(__file__).resolve().parents[1].parent / 'shared' / 'meshes'
#: Meshes small enough for the enumeration oracle inside the test time budget.
ORACLE_MESHES = ('cow', 'beetle', 'fandisk')
#: Lemma 3 residuals (coplanarity, concurrency), relative to the prism side.
LEMMA3_TOL = 1e-7
E = np.array([[np.cos(2 * np.pi * k / 3), np.sin(2 * np.pi * k / 3), 0.0] for k in range(3)])


def _hull(points):
    return points[ConvexHull(points).vertices]


def _random_polytope(seed):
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
    return _hull(pts + rng.normal(size=3) * 0.1)


def _support_sum(points, frame):
    return (points @ (frame @ E.T)).max(axis=0).sum()


def _check_solution(points, sol):
    """Shared structural checks of a PrismSolution."""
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
    side = 2 / np.sqrt(3) * _support_sum(points, r)
    assert side == pytest.approx(sol.outer_side, rel=REL_EXACT)
    # ... and the contacts are support vertices of their faces.
    contacts = points[sol.contact_indices]
    proj = np.einsum('ki,ki->k', contacts, sol.directions)
    hmax = (points @ sol.directions.T).max(axis=0)
    scale = np.abs(points).max()
    assert np.all(hmax - proj <= 1e-9 * scale)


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
def test_closed_form_matches_dense_maximisation(seed):
    rng = np.random.default_rng(seed)
    va, vb, vc = rng.normal(size=(3, 3)) * rng.uniform(0.1, 3.0)
    closed = float(spatial.procrustes_value(va, vb, vc))
    assert closed == pytest.approx(_dense_max(va, vb, vc, rng), rel=1e-9)
    # The value depends on the unordered triple only (a mirror frame swaps two faces).
    assert float(spatial.procrustes_value(vb, va, vc)) == pytest.approx(closed, rel=1e-14)
    assert float(spatial.procrustes_value(vc, vb, va)) == pytest.approx(closed, rel=1e-14)
    # The closed-form frame attains the closed-form value.
    frame = spatial._procrustes_frames(va[None], vb[None], vc[None])[0]
    got = np.einsum('ki,ki->', np.stack([va, vb, vc]), (frame @ E.T).T)
    assert got == pytest.approx(closed, rel=1e-12)


@pytest.mark.parametrize('seed', range(240))
def test_matches_enumeration(seed):
    pts = _random_polytope(seed)
    expected, _, frame = spatial.prism_enumeration(pts)
    assert 2 / np.sqrt(3) * _support_sum(pts, frame) == pytest.approx(expected, rel=REL_EXACT)
    sol = spatial.max_circumscribing_prism(pts)
    assert sol.outer_side == pytest.approx(expected, rel=REL_EXACT)
    _check_solution(pts, sol)


@pytest.mark.parametrize('seed', range(0, 240, 2))
def test_branch_and_bound_matches_enumeration(seed):
    # Small hulls are enumerated by the public function; force the branch and bound here.
    pts = _random_polytope(seed)
    expected = spatial.prism_enumeration(pts)[0]
    local = pts - 0.5 * (pts.min(axis=0) + pts.max(axis=0))
    radius = np.linalg.norm(local, axis=1).max()
    value, upper, triple = spatial._solve(local / radius, enum_max=3)
    scale = 2 / np.sqrt(3) * radius
    assert value * scale == pytest.approx(expected, rel=REL_EXACT)
    assert upper >= value
    assert upper - value <= REL_EXACT * value
    got = spatial.procrustes_value(*(local[triple] / radius))
    assert got == pytest.approx(value, rel=1e-12)


def test_regular_tetrahedron():
    a = 1.7
    tet = np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]], float)
    tet *= a / (2 * np.sqrt(2))          # edge length 2 sqrt 2 -> a
    sol = spatial.max_circumscribing_prism(tet)
    assert sol.outer_side == pytest.approx(2 * a, rel=REL_EXACT)
    _check_solution(tet, sol)


def test_cube():
    a = 0.3
    cube = np.array([[i, j, k] for i in (0, a) for j in (0, a) for k in (0, a)], float)
    sol = spatial.max_circumscribing_prism(cube)
    assert sol.outer_side == pytest.approx(2 * np.sqrt(2) * a, rel=REL_EXACT)
    _check_solution(cube, sol)


def test_icosphere_tends_to_circumscribed_circle():
    r = 2.5
    sphere = trimesh.creation.icosphere(subdivisions=4, radius=r)
    pts = np.asarray(sphere.vertices)
    sol = spatial.max_circumscribing_prism(pts)
    # Inscribed in the ball of radius r (upper limit 2 sqrt3 r) and containing the polytope's
    # inscribed ball (radius >= r cos of the largest edge's half angle).
    assert sol.outer_side <= 2 * np.sqrt(3) * r * (1 + REL_EXACT)
    assert sol.outer_side >= 2 * np.sqrt(3) * r * (1 - 1e-3)
    assert sol.upper_bound <= 2 * np.sqrt(3) * r * (1 + REL_EXACT)


def test_ellipsoid_against_enumeration():
    ell = trimesh.creation.icosphere(subdivisions=2).vertices * np.array([3.0, 1.5, 0.7])
    ell = np.asarray(ell) @ Rotation.from_rotvec([0.3, -0.2, 0.5]).as_matrix().T
    expected = spatial.prism_enumeration(ell)[0]
    sol = spatial.max_circumscribing_prism(ell)
    assert sol.outer_side == pytest.approx(expected, rel=REL_EXACT)
    _check_solution(ell, sol)


@pytest.mark.parametrize('seed', range(20))
def test_lemma3_at_the_optimum(seed):
    rng = np.random.default_rng(1000 + seed)
    pts = _hull(rng.normal(size=(200, 3)) * rng.uniform(0.3, 2.0, 3))
    sol = spatial.max_circumscribing_prism(pts)
    s_o = sol.outer_side
    contacts = pts[sol.contact_indices]
    # Contacts lie in one plane normal to the axis.
    heights = contacts @ sol.axis
    assert np.ptp(heights) <= LEMMA3_TOL * s_o
    # Directions are unit, normal to the axis and 120 degrees apart.
    u = sol.directions
    assert np.allclose(np.linalg.norm(u, axis=1), 1.0)
    assert np.allclose(u @ sol.axis, 0.0, atol=1e-12)
    for i in range(3):
        assert u[i] @ u[(i + 1) % 3] == pytest.approx(-0.5, abs=1e-12)
    # Lines of action (through contact i along -u_i) are concurrent: in the grip plane the
    # signed distance of a common point c to each line, (c - p_i) x u_i . axis, vanishes.
    tang = np.cross(sol.axis, u)                     # in-plane line directions
    offs = np.einsum('ki,ki->k', contacts, tang)     # line i: x . tang_i = offs_i
    c, *_ = np.linalg.lstsq(tang, offs, rcond=None)
    assert np.abs(tang @ c - offs).max() <= LEMMA3_TOL * s_o


@pytest.mark.parametrize('seed', range(5))
def test_rigid_motion_and_scale_invariance(seed):
    rng = np.random.default_rng(2000 + seed)
    pts = _hull(rng.normal(size=(120, 3)) * rng.uniform(0.3, 2.0, 3))
    base = spatial.max_circumscribing_prism(pts)
    rot = Rotation.random(random_state=seed).as_matrix()
    scale = 10.0 ** rng.uniform(-6, 6)
    moved = scale * (pts @ rot.T) + rng.normal(size=3) * 1e3 * scale
    sol = spatial.max_circumscribing_prism(moved)
    assert sol.outer_side == pytest.approx(scale * base.outer_side, rel=REL_EXACT)
    assert sol.upper_bound - sol.outer_side <= REL_EXACT * sol.outer_side


@pytest.mark.parametrize('shape', ['flat', 'needle', 'duplicates', 'tiny'])
def test_degenerate_but_valid(shape):
    rng = np.random.default_rng(7)
    pts = rng.normal(size=(60, 3))
    if shape == 'flat':
        pts[:, 2] *= 1e-5
    elif shape == 'needle':
        pts[:, 1:] *= 1e-4
    elif shape == 'duplicates':
        pts = np.concatenate([pts, pts[:30], pts[:5]])
    else:
        pts *= 1e-9
    hull = pts if shape == 'duplicates' else _hull(pts)
    sol = spatial.max_circumscribing_prism(hull)
    assert np.isfinite(sol.outer_side) and np.isfinite(sol.upper_bound)
    assert np.all(np.isfinite(sol.frame))
    expected = spatial.prism_enumeration(hull)[0]
    assert sol.outer_side == pytest.approx(expected, rel=REL_EXACT)
    _check_solution(hull, sol)


def test_bad_inputs_raise():
    with pytest.raises(DegenerateShapeError):
        spatial.max_circumscribing_prism(np.eye(3))
    square = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], float)
    with pytest.raises(DegenerateShapeError):
        spatial.max_circumscribing_prism(square)
    with pytest.raises(DegenerateShapeError):
        spatial.max_circumscribing_prism(np.ones((5, 3)))
    with pytest.raises(InvalidShapeError):
        spatial.max_circumscribing_prism(np.full((5, 3), np.nan))
    with pytest.raises(InvalidShapeError):
        spatial.max_circumscribing_prism(np.zeros((5, 2)))


def _mesh_hulls():
    if not MESH_DIR.is_dir():
        return []
    return sorted(MESH_DIR.glob('*.obj'))


@pytest.mark.parametrize('path', _mesh_hulls() or [None], ids=lambda p: p and p.stem)
def test_real_meshes(path):
    if path is None:
        pytest.skip(f'no meshes at {MESH_DIR}')
    mesh = trimesh.load(path, force='mesh')
    pts = np.asarray(mesh.vertices, dtype=float)
    pts = _hull(pts - pts.mean(axis=0))
    sol = spatial.max_circumscribing_prism(pts)
    _check_solution(pts, sol)
    if path.stem in ORACLE_MESHES:
        assert sol.outer_side == pytest.approx(spatial.prism_enumeration(pts)[0], rel=REL_EXACT)


@pytest.mark.parametrize('seed', range(4))
def test_box_bounds_and_inherited_candidates(seed):
    # Over random axis-angle boxes, the bound covers F and the candidate lists hold every
    # support, both for a box and, through the inherited lists, for its children.
    rng = np.random.default_rng(3000 + seed)
    pts = _hull(rng.normal(size=(300, 3)) * rng.uniform(0.3, 2.0, 3))
    pts = pts - 0.5 * (pts.min(axis=0) + pts.max(axis=0))
    pts /= np.linalg.norm(pts, axis=1).max()
    h = len(pts)
    cols, sqn = np.ascontiguousarray(pts.T), np.einsum('ij,ij->i', pts, pts)
    half = rng.uniform(0.02, 0.2)
    cen = rng.uniform(-2.5, 2.5, size=(6, 3))
    frames = Rotation.from_rotvec(cen).as_matrix()[:, None]
    bnd, sup, mask = spatial._evaluate(cols, sqn, frames, None, np.sqrt(3) * half, 1e-12)
    mask = mask[:, 0]
    cnt = mask.sum(axis=2)
    gidx = np.broadcast_to(np.arange(h, dtype=np.int32), mask.shape)
    lists = spatial._compact(gidx, mask, cnt, sup[:, 0])
    child_frames = np.empty((6, 8, 3, 3))
    offs = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)], float)
    child_cen = cen[:, None] + 0.5 * half * offs[None]
    child_frames[:] = Rotation.from_rotvec(child_cen.reshape(-1, 3)).as_matrix().reshape(
        6, 8, 3, 3)
    data = (lists, pts[lists][:, None], sqn[lists][:, None])
    cb, csup, cmask = spatial._evaluate(cols, sqn, child_frames, data, np.sqrt(3) * half / 2,
                                        1e-12)
    cmask &= np.arange(lists.shape[2])[None, None, None] < cnt[:, None, :, None]
    for b in range(6):
        for c in range(8):
            for _ in range(40):
                r = child_cen[b, c] + rng.uniform(-0.5, 0.5, 3) * half
                u = (Rotation.from_rotvec(r).as_matrix() @ E.T).T
                s = pts @ u.T
                best = s.argmax(axis=0)
                assert s.max(axis=0).sum() <= bnd[b, 0] * (1 + 1e-12)
                assert s.max(axis=0).sum() <= cb[b, c] * (1 + 1e-12)
                for k in range(3):
                    assert mask[b, k, best[k]]
                    pos = np.flatnonzero(lists[b, k, :cnt[b, k]] == best[k])
                    assert len(pos) and cmask[b, c, k, pos[0]]


def test_aa_frames_match_rotation_vectors():
    rng = np.random.default_rng(7)
    r = rng.uniform(-np.pi, np.pi, (500, 3))
    r[0] = 0.0
    expected = Rotation.from_rotvec(r).as_matrix()
    assert np.allclose(spatial._aa_frames(r), expected, atol=1e-13)


def test_cached_grids_are_read_only_and_in_domain():
    for cen in (spatial._GRID0_CEN, spatial._GRID_BB_CEN):
        assert not cen.flags.writeable
    assert np.array_equal(spatial._GRID_BB_CEN, spatial._grid(spatial._GRID_BB))
