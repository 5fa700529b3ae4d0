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

"""plan_grasp and the CLI on solids: meshes, point files, builtins, flat and bad input."""

import json
import math
from pathlib import Path
import subprocess
import sys

from grasp_planner_ros import (DegenerateShapeError, InvalidShapeError,
                               plan_grasp, ShapeLoadError)
from grasp_planner_ros.core import prism
from grasp_planner_ros.core.prism import boxes
from grasp_planner_ros.core.prism.choice import search_threads
from grasp_planner_ros.core.shapes import load_shape
import numpy as np
from oracles import triangle_oracle
import pytest
import trimesh


SHARED_MESHES = Path(__file__).resolve().parents[1].parent / 'shared' / 'meshes'
KEYS_3D = {'dimension', 'fingers', 'friction', 'norm', 'contacts', 'normals', 'grip_center',
           'category', 'outer_side', 'inner_side', 'q1', 'q2', 'force_closure',
           'hull_vertices', 'elapsed_ms', 'prism_axis',
           'opening', 'grasp_pose', 'upper_bound', 'certified', 'q1_category_guaranteed',
           'criterion', 'q_inplane', 'min_altitude', 'feasible'}
TIMEOUT_S = 300


def _random_rotation(rng):
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q *= np.sign(np.diag(r))
    if np.linalg.det(q) < 0:
        q[:, 0] *= -1
    return q


def _check_prism_grasp(result, points):
    axis = result.prism_axis
    assert np.linalg.norm(axis) == pytest.approx(1.0)
    n = result.normals
    assert np.allclose(np.linalg.norm(n, axis=1), 1.0)
    assert np.allclose(n @ axis, 0.0, atol=1e-9)                   # pushes in the grip plane
    for k in range(3):
        assert np.dot(n[k], n[(k + 1) % 3]) == pytest.approx(-0.5, abs=1e-9)
    offsets = np.einsum('ij,ij->i', -n, result.contacts)
    size = result.outer_side
    assert np.all(points @ (-n).T <= offsets + 1e-9 * size)        # the prism encloses
    assert np.ptp(result.contacts @ axis) <= 1e-6 * size           # Lemma 3: one plane
    assert result.upper_bound >= result.outer_side * (1 - 1e-12)


def test_regular_tetrahedron_two_a():
    for edge in (1e-9, 1.0, 40.0):
        mesh = load_shape('builtin:tetrahedron')
        mesh.apply_scale(edge)
        result = plan_grasp(mesh)
        assert result.outer_side == pytest.approx(2.0 * edge, rel=1e-9)
        _check_prism_grasp(result, np.asarray(mesh.vertices))


def test_cube_two_sqrt2_a():
    result = plan_grasp(load_shape('builtin:cube'))
    assert result.outer_side == pytest.approx(2.0 * math.sqrt(2.0), rel=1e-9)
    assert result.dimension == 3 and result.category == 'equilateral'
    assert result.force_closure


def test_sphere_two_sqrt3_r():
    mesh = trimesh.creation.icosphere(subdivisions=4, radius=2.0)
    result = plan_grasp(mesh)
    assert result.outer_side == pytest.approx(2.0 * math.sqrt(3.0) * 2.0, rel=2e-3)
    assert result.outer_side <= 2.0 * math.sqrt(3.0) * 2.0 * (1 + 1e-12)


def test_rigid_motion_and_offsets():
    rng = np.random.default_rng(11)
    pts = rng.normal(size=(300, 3)) * [3.0, 1.0, 0.5]
    ref = plan_grasp(pts)
    rot = _random_rotation(rng)
    for offset in (0.0, 1e9):
        moved = pts @ rot.T + offset
        res = plan_grasp(moved)
        tol = 1e-9 if offset == 0.0 else 1e-6
        assert res.outer_side == pytest.approx(ref.outer_side, rel=tol)
        assert res.q2 == pytest.approx(ref.q2, rel=tol * 100)
        assert abs(np.dot(res.prism_axis, rot @ ref.prism_axis)) == pytest.approx(1.0, abs=1e-6)


def test_flat_points_in_3d_match_the_planar_core():
    rng = np.random.default_rng(5)
    poly = rng.normal(size=(40, 2)) * [2.0, 1.0]
    rot = _random_rotation(rng)
    pts3 = np.column_stack([poly, np.zeros(len(poly))]) @ rot.T + [1.0, -2.0, 3.0]
    for fingers in (2, 3):
        flat = plan_grasp(pts3, fingers=fingers)
        plane = plan_grasp(poly, fingers=fingers)
        assert flat.dimension == 3
        assert flat.q1 == pytest.approx(plane.q1, rel=1e-9)
        assert flat.q2 == pytest.approx(plane.q2, rel=1e-9)
        if fingers == 3:
            assert flat.outer_side == pytest.approx(triangle_oracle(poly), rel=1e-9)
            assert abs(np.dot(flat.prism_axis, rot[:, 2])) == pytest.approx(1.0)
        else:
            assert flat.chord_length == pytest.approx(plane.chord_length, rel=1e-12)
        mapped = np.column_stack([plane.contacts, np.zeros(fingers)]) @ rot.T + [1, -2, 3]
        assert np.allclose(np.sort(mapped, axis=0), np.sort(flat.contacts, axis=0), atol=1e-9)


def test_needle_and_duplicates():
    rng = np.random.default_rng(2)
    needle = rng.normal(size=(500, 3)) * [100.0, 1e-3, 1e-3]
    result = plan_grasp(np.vstack([needle, needle]))
    assert np.isfinite(result.outer_side) and result.outer_side > 0
    _check_prism_grasp(result, needle)


def test_two_fingers_on_a_solid_are_a_parallel_jaw():
    # With no opening limit the jaw spans the cube's longest double normal: a diagonal.
    cube = load_shape('builtin:cube')
    result = plan_grasp(cube, fingers=2)
    assert result.dimension == 3 and result.category == 'colinear'
    edge = float(np.ptp(np.asarray(cube.vertices)[:, 0]))
    assert result.chord_length == pytest.approx(np.sqrt(3.0) * edge, rel=1e-12)


def test_bad_solids():
    with pytest.raises(InvalidShapeError, match='NaN or infinite'):
        plan_grasp(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, np.nan]]))
    with pytest.raises(InvalidShapeError, match='no vertices'):
        plan_grasp(trimesh.Trimesh())
    bad = trimesh.Trimesh(vertices=np.eye(3), faces=[[0, 1, 7]], process=False,
                          validate=False)
    with pytest.raises(InvalidShapeError, match='out of range'):
        plan_grasp(bad)
    with pytest.raises(DegenerateShapeError, match='collinear'):
        plan_grasp(np.array([[0.0, 0, 0], [1, 1, 1], [2, 2, 2], [3, 3, 3]]))
    with pytest.raises(DegenerateShapeError, match='at least 3 distinct'):
        plan_grasp(np.array([[1.0, 2.0, 3.0]] * 5))


def run_cli(*args):
    return subprocess.run([sys.executable, '-m', 'grasp_planner_ros.cli', *args],
                          capture_output=True, text=True, timeout=TIMEOUT_S)


@pytest.mark.parametrize('ext', ['pcd', 'ply'])
def test_cli_plans_point_cloud_files(tmp_path, ext):
    rng = np.random.default_rng(3)
    pts = (rng.normal(size=(500, 3)) * [0.05, 0.03, 0.02]).astype(np.float32)
    path = tmp_path / f'cloud.{ext}'
    if ext == 'pcd':
        head = ('VERSION .7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n'
                f'WIDTH {len(pts)}\nHEIGHT 1\nPOINTS {len(pts)}\nDATA binary\n')
        path.write_bytes(head.encode() + pts.astype('<f4').tobytes())
    else:
        trimesh.PointCloud(pts).export(path)
    out = run_cli('plan', str(path), '--format', 'json')
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    expect = plan_grasp(pts.astype(np.float64))
    np.testing.assert_allclose(data['contacts'], expect.contacts, atol=1e-12)
    assert data['certified'] is True


@pytest.mark.parametrize('ext', ['stl', 'obj', 'ply', 'off', 'glb'])
def test_cli_mesh_formats(tmp_path, ext):
    mesh = trimesh.creation.box(extents=(2.0, 1.0, 0.5))
    path = tmp_path / f'box.{ext}'
    mesh.export(path)
    out = run_cli('plan', str(path), '--format', 'json')
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert set(data) == KEYS_3D
    assert data['dimension'] == 3 and len(data['contacts'][0]) == 3
    reference = plan_grasp(mesh)
    assert data['outer_side'] == pytest.approx(reference.outer_side, rel=1e-9)


def test_cli_point_files_and_builtins(tmp_path):
    rng = np.random.default_rng(4)
    pts = rng.normal(size=(200, 3))
    np.save(tmp_path / 'p.npy', pts)
    (tmp_path / 'p.csv').write_text('x,y,z\n' + '\n'.join(
        ','.join(repr(v) for v in row) for row in pts.tolist()))
    expected = plan_grasp(pts).outer_side
    for name in ('p.npy', 'p.csv'):
        out = run_cli('plan', str(tmp_path / name), '--format', 'json')
        assert out.returncode == 0, out.stderr
        assert json.loads(out.stdout)['outer_side'] == pytest.approx(expected, rel=1e-9)
    for name in ('tetrahedron', 'cube', 'box', 'icosphere', 'cylinder', 'ellipsoid'):
        out = run_cli('plan', f'builtin:{name}', '--format', 'json',
                      '--plot', str(tmp_path / f'{name}.png'))
        assert out.returncode == 0, (name, out.stderr)
        assert set(json.loads(out.stdout)) == KEYS_3D
        assert (tmp_path / f'{name}.png').stat().st_size > 1000


def test_cli_bad_mesh_files(tmp_path):
    (tmp_path / 'garbage.stl').write_bytes(b'\x00\x01 not a mesh at all')
    (tmp_path / 'empty.obj').write_text('# nothing here\n')
    (tmp_path / 'range.obj').write_text('v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n')
    (tmp_path / 'nan.obj').write_text('v 0 0 0\nv 1 0 0\nv 0 1 0\nv nan 0 1\nf 1 2 4\n')
    cases = {'garbage.stl': 'cannot load mesh', 'empty.obj': 'no vertices',
             'range.obj': 'face index out of range', 'nan.obj': 'NaN or infinite',
             'missing.ply': 'no such file'}
    for name, needle in cases.items():
        out = run_cli('plan', str(tmp_path / name))
        assert out.returncode == 2, (name, out.stdout, out.stderr)
        assert 'Traceback' not in out.stderr
        assert len(out.stderr.strip().splitlines()) == 1, (name, out.stderr)
        assert needle in out.stderr, (name, out.stderr)


def test_load_shape_rejects_unsupported(tmp_path):
    path = tmp_path / 'shape.3mf'
    path.write_text('not really')
    with pytest.raises(ShapeLoadError):
        load_shape(str(path))


@pytest.mark.skipif(not SHARED_MESHES.is_dir(), reason='../shared/meshes not present')
def test_real_meshes_through_the_cli():
    for path in sorted(SHARED_MESHES.glob('*.obj')):
        out = run_cli('plan', str(path), '--format', 'json')
        assert out.returncode == 0, (path.name, out.stderr)
        data = json.loads(out.stdout)
        assert data['force_closure'] and data['category'] == 'equilateral', path.name
        assert data['inner_side'] <= 1e-6 * data['outer_side'], path.name


def test_second_thread_only_within_the_input_size(monkeypatch):
    # A second search thread brings its own work space (choice.search_threads): the
    # planner lets the solver spend it only while it is within the input's size.
    seen = []
    real = prism.max_circumscribing_prism

    def spy(points, distinct=False, threads=None, spare_bytes=None):
        seen.append((len(points), spare_bytes))
        return real(points, distinct=distinct, threads=threads, spare_bytes=spare_bytes)

    # The planner imports the solver from the prism package when it plans a solid.
    monkeypatch.setattr(prism, 'max_circumscribing_prism', spy)
    rng = np.random.default_rng(3)
    sphere = rng.normal(size=(1000, 3))
    sphere /= np.linalg.norm(sphere, axis=1, keepdims=True)
    plan_grasp(sphere, fingers=3)
    assert seen[-1] == (1000, sphere.nbytes)
    # All on the hull: the boxes and the pruned enumeration would search in one thread,
    # the band search (a few dozen bytes a thread) in two.
    expected = {'band': 2, 'pruned': 1, 'boxes': 1}
    assert search_threads(2, 1000, boxes.thread_bytes(1000), sphere.nbytes) == expected
    assert boxes.thread_bytes(1000) > sphere.nbytes
    inside = rng.normal(size=(20000, 3))
    inside *= 0.5 / np.linalg.norm(inside, axis=1, keepdims=True).max()
    solid = np.concatenate([sphere[:300], inside])
    result = plan_grasp(solid, fingers=3)
    assert seen[-1] == (300, solid.nbytes)
    assert search_threads(2, 300, boxes.thread_bytes(300), solid.nbytes) == \
        dict.fromkeys(expected, 2)
    assert search_threads(2, 300, boxes.thread_bytes(300), 0) == expected
    alone = real(sphere[:300], threads=1)
    assert result.outer_side == pytest.approx(alone.outer_side, rel=1e-9)
