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

"""The generated shape classes: shapes, determinism and the surfaces they claim."""

from grasp_planner_ros.core import solids
import numpy as np
import pytest

#: Surface residuals allowed (relative to unit-size shapes): rounding only.
SURFACE_TOL = 1e-12

GENERATORS = [
    ('capsule', lambda: solids.capsule(0.7, 2.0, 999)),
    ('ellipsoid', lambda: solids.ellipsoid((3.0, 1.0, 0.4), 1000)),
    ('cone', lambda: solids.cone(1.0, 2.0, 64)),
    ('torus', lambda: solids.torus(1.0, 0.3, 1000)),
    ('cylinder', lambda: solids.cylinder(0.5, 2.0, 256)),
    ('box', lambda: solids.box((1.0, 0.6, 0.3), 50)),
    ('fibonacci_sphere', lambda: solids.fibonacci_sphere(1001)),
    ('noisy', lambda: solids.noisy(solids.ellipsoid((1.0, 1.0, 1.0), 500), 0.01, 3)),
]


@pytest.mark.parametrize('name, make', GENERATORS, ids=[g[0] for g in GENERATORS])
def test_shape_dtype_finite_deterministic(name, make):
    pts = make()
    assert pts.ndim == 2 and pts.shape[1] == 3 and len(pts) >= 4
    assert pts.dtype == np.float64
    assert np.isfinite(pts).all()
    assert np.array_equal(pts, make())
    assert len(np.unique(pts, axis=0)) == len(pts), f'{name}: repeated points'


def test_counts():
    assert len(solids.capsule(1.0, 3.0, 1234)) == 1234
    assert len(solids.ellipsoid((1.0, 2.0, 3.0), 777)) == 777
    assert len(solids.torus(2.0, 0.5, 4321)) == 4321
    assert len(solids.cone(1.0, 1.0, 16)) == 17
    assert len(solids.cylinder(1.0, 1.0, 16)) == 32
    assert len(solids.box((1.0, 1.0, 1.0))) == 8
    assert len(solids.box((1.0, 1.0, 1.0), 10)) == 8 + 60


def test_fibonacci_sphere_unit_and_even():
    u = solids.fibonacci_sphere(4000)
    assert np.abs(np.linalg.norm(u, axis=1) - 1.0).max() <= SURFACE_TOL
    assert np.linalg.norm(u.mean(axis=0)) < 1e-3          # quasi-uniform: centroid near 0
    # Every octant holds about an eighth of the points.
    octants = np.unique((u > 0) @ np.array([1, 2, 4]), return_counts=True)[1]
    assert len(octants) == 8 and np.abs(octants / len(u) - 0.125).max() < 0.01


@pytest.mark.parametrize('axes', [(3.0, 1.0, 0.4), (1.0, 1.0, 0.1), (1.0, 0.1, 0.1),
                                  (2.0, 1.0, 1.0), (1.0, 1.0, 1.0)])
def test_ellipsoid_on_quadric(axes):
    pts = solids.ellipsoid(axes, 2000)
    quadric = ((pts / np.asarray(axes)) ** 2).sum(axis=1)
    assert np.abs(quadric - 1.0).max() <= SURFACE_TOL
    assert np.allclose(np.abs(pts).max(axis=0), axes, rtol=1e-2)


@pytest.mark.parametrize('radius, length', [(1.0, 0.5), (1.0, 2.0), (0.25, 2.0)])
def test_capsule_at_radius_from_its_segment(radius, length):
    pts = solids.capsule(radius, length, 3001)
    z = np.clip(pts[:, 2], -0.5 * length, 0.5 * length)
    dist = np.linalg.norm(pts - np.column_stack([0.0 * z, 0.0 * z, z]), axis=1)
    assert np.abs(dist - radius).max() <= SURFACE_TOL
    assert np.abs(pts[:, 2]).max() == pytest.approx(0.5 * length + radius, rel=1e-3)
    # Both caps and the side hold points, shared by area.
    side = np.abs(pts[:, 2]) < 0.5 * length
    share = 2.0 * length / (4.0 * radius + 2.0 * length)
    assert side.mean() == pytest.approx(share, abs=0.01)


@pytest.mark.parametrize('sections', [16, 64, 256, 1024, 2048])
def test_cylinder_rings_on_radius(sections):
    pts = solids.cylinder(0.5, 2.0, sections)
    assert np.abs(np.hypot(pts[:, 0], pts[:, 1]) - 0.5).max() <= SURFACE_TOL
    assert set(pts[:, 2]) == {-1.0, 1.0}
    assert np.count_nonzero(pts[:, 2] > 0) == sections


def test_cone_apex_and_base():
    pts = solids.cone(1.5, 2.0, 64)
    assert np.array_equal(pts[0], [0.0, 0.0, 1.0])
    base = pts[1:]
    assert np.all(base[:, 2] == -1.0)
    assert np.abs(np.hypot(base[:, 0], base[:, 1]) - 1.5).max() <= SURFACE_TOL


@pytest.mark.parametrize('major, minor', [(1.0, 0.5), (1.0, 0.2)])
def test_torus_on_surface(major, minor):
    pts = solids.torus(major, minor, 3000)
    tube = (np.hypot(pts[:, 0], pts[:, 1]) - major) ** 2 + pts[:, 2] ** 2
    assert np.abs(tube - minor ** 2).max() <= SURFACE_TOL


def test_box_corners_and_faces():
    extents = np.array([1.0, 0.6, 0.3])
    corners = solids.box(extents)
    assert np.array_equal(np.sort(np.unique(np.abs(corners), axis=0), axis=0),
                          [0.5 * extents])
    pts = solids.box(extents, 200)
    scaled = np.abs(pts) / (0.5 * extents)
    assert np.all(scaled <= 1.0)
    # Every point is on a face (one coordinate at its bound), face points strictly inside.
    on_bound = np.isclose(scaled, 1.0, rtol=0.0, atol=SURFACE_TOL)
    assert np.all(on_bound.any(axis=1))
    assert np.all(on_bound[8:].sum(axis=1) == 1)
    assert np.array_equal(pts[:8], corners)


def test_noisy_within_k_sigma():
    base = solids.ellipsoid((3.0, 1.0, 0.4), 20000)
    sigma = 0.01
    pts = solids.noisy(base, sigma, 7)
    noise = pts - base
    assert np.abs(noise).max() <= 6.0 * sigma
    assert noise.std() == pytest.approx(sigma, rel=0.02)
    assert np.abs(noise.mean()) < 0.05 * sigma
    assert np.array_equal(pts, solids.noisy(base, sigma, 7))
    assert not np.array_equal(pts, solids.noisy(base, sigma, 8))
    assert np.array_equal(solids.noisy(base, 0.0, 7), base)


def test_shape_classes_rows():
    rows = solids.shape_classes(sizes=(1000,))
    keys = [(name, size) for name, size, _ in rows]
    assert len(set(keys)) == len(keys)
    for name, size, pts in rows:
        assert isinstance(name, str) and isinstance(size, str)
        assert pts.dtype == np.float64 and pts.shape[1] == 3 and np.isfinite(pts).all()
    names = {name for name, _, _ in rows}
    for sections in (16, 64, 256, 1024, 2048):
        assert f'cylinder {sections}' in names
    for sections in (16, 64, 256):
        assert f'cone {sections}' in names
    for axes in ('3:1:0.4', '1:1:0.1', '1:0.1:0.1', '2:1:1', '1:1:1'):
        assert f'ellipsoid {axes}' in names
    assert sum(name.startswith('capsule') for name in names) >= 3
    assert sum(name.startswith('torus') for name in names) == 2
    assert sum(name.startswith('box') for name in names) >= 2
    assert sum(name.startswith('noisy') for name in names) >= 3


def test_shape_classes_default_sizes():
    rows = solids.shape_classes()
    sizes = {size for _, size, _ in rows}
    assert {'1e3', '1e4', '1e5'} <= sizes
    big = [pts for name, size, pts in rows if size == '1e5' and name.startswith('ellipsoid')]
    assert big and all(len(pts) == 100000 for pts in big)
