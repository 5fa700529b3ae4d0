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
Built-in shapes and shape files: polygons, point sets and meshes.

``load_shape(spec)`` accepts ``builtin:NAME`` or a path.  Planar shapes come back as
(n, 2) float arrays, point files and point clouds (``.pcd``, point-only ``.ply``) as (n, 3)
arrays, meshes as :class:`trimesh.Trimesh`.
"""

import json
import os

import numpy as np

from .clouds import ply_is_point_cloud, read_pcd, read_ply_points
from .errors import ShapeLoadError
from .validation import as_point_array

__all__ = ['BUILTINS_2D', 'BUILTINS_3D', 'builtin_shape', 'load_shape', 'MESH_EXTENSIONS']

#: File endings loaded as meshes by trimesh.
MESH_EXTENSIONS = ('.stl', '.obj', '.ply', '.off', '.glb', '.gltf', '.3mf', '.dae')


def _regular_polygon(count, radius=1.0, phase=0.0):
    angles = phase + 2.0 * np.pi * np.arange(count) / count
    return radius * np.column_stack([np.cos(angles), np.sin(angles)])


def _square():
    return np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])


def _triangle():
    return np.array([[0.0, 0.0], [1.0, 0.0], [0.5, np.sqrt(3.0) / 2.0]])


def _ellipse():
    angles = 2.0 * np.pi * np.arange(256) / 256
    return np.column_stack([2.0 * np.cos(angles), np.sin(angles)])


def _circle():
    return _regular_polygon(256)


def _star():
    outer = _regular_polygon(5, 1.0, np.pi / 2.0)
    inner = _regular_polygon(5, 0.4, np.pi / 2.0 + np.pi / 5.0)
    return np.stack([outer, inner], axis=1).reshape(-1, 2)


def _l_shape():
    return np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 0.5], [0.5, 0.5], [0.5, 1.5], [0.0, 1.5]])


#: Planar builtins: name -> (description, generator).  Units are arbitrary (metres, say).
BUILTINS_2D = {
    'square': ('unit square, side 1', _square),
    'triangle': ('equilateral triangle, side 1', _triangle),
    'ellipse': ('ellipse, semi-axes 2 and 1, 256 vertices', _ellipse),
    'circle': ('circle, radius 1, 256 vertices', _circle),
    'star': ('non-convex five-pointed star, radii 1 and 0.4', _star),
    'lshape': ('non-convex L shape, 2 by 1.5', _l_shape),
}


def _trimesh():
    import trimesh
    return trimesh


def _tetrahedron():
    t = _trimesh()
    v = np.array([[1.0, 1.0, 1.0], [1.0, -1.0, -1.0], [-1.0, 1.0, -1.0], [-1.0, -1.0, 1.0]])
    v /= 2.0 * np.sqrt(2.0)   # edge length 1
    return t.Trimesh(v, [[0, 1, 2], [0, 3, 1], [0, 2, 3], [1, 3, 2]], process=False)


def _cube():
    return _trimesh().creation.box(extents=(1.0, 1.0, 1.0))


def _box():
    return _trimesh().creation.box(extents=(1.0, 0.6, 0.3))


def _icosphere():
    return _trimesh().creation.icosphere(subdivisions=3, radius=1.0)


def _cylinder():
    return _trimesh().creation.cylinder(radius=0.5, height=2.0, sections=64)


def _ellipsoid():
    mesh = _trimesh().creation.icosphere(subdivisions=3, radius=1.0)
    mesh.apply_scale((1.5, 1.0, 0.6))
    return mesh


#: Solid builtins: name -> (description, generator).
BUILTINS_3D = {
    'tetrahedron': ('regular tetrahedron, edge 1', _tetrahedron),
    'cube': ('cube, edge 1', _cube),
    'box': ('box 1 x 0.6 x 0.3', _box),
    'icosphere': ('icosphere, radius 1, 642 vertices', _icosphere),
    'cylinder': ('cylinder, radius 0.5, height 2, 64 sections', _cylinder),
    'ellipsoid': ('ellipsoid, semi-axes 1.5, 1, 0.6', _ellipsoid),
}


def builtin_shape(name):
    """
    Return the builtin shape *name*: an (n, 2) array or a trimesh.Trimesh.

    Raises
    ------
    ShapeLoadError
        Unknown name.

    """
    if name in BUILTINS_2D:
        return BUILTINS_2D[name][1]()
    if name in BUILTINS_3D:
        return BUILTINS_3D[name][1]()
    known = ', '.join(sorted(BUILTINS_2D) + sorted(BUILTINS_3D))
    raise ShapeLoadError(f'unknown builtin shape {name!r}; known: {known}')


def load_shape(spec):
    """
    Load a shape from ``builtin:NAME`` or a file path.

    Text (``.csv``, ``.txt``, ``.xyz``, anything else not listed below): rows of two or
    three numbers split by commas or white space, one optional header row, ``#`` comments.
    JSON: a list of points or an object with a ``"points"`` list.  ``.npy``: an (n, 2) or
    (n, 3) array.  Point clouds: ``.pcd`` (PCL; ascii, binary or binary_compressed, see
    :func:`~grasp_planner_ros.core.clouds.read_pcd`) and a ``.ply`` whose header declares
    vertices and no faces (:func:`~grasp_planner_ros.core.clouds.read_ply_points`) give
    their finite points as an (n, 3) array; points with a NaN or infinite coordinate (the
    holes of organized clouds) are dropped.  Meshes (:data:`MESH_EXTENSIONS`, a ``.ply``
    with faces among them): loaded with trimesh; scenes with many bodies are merged.

    Raises
    ------
    ShapeLoadError
        Missing or unreadable file, unparsable rows, unknown builtin, unsupported content.
    InvalidShapeError
        Wrong column count, NaN or infinite values (a point cloud: no finite point).

    """
    if not isinstance(spec, str) or not spec:
        raise ShapeLoadError(f'shape must be a path or builtin:NAME, got {spec!r}')
    if spec.startswith('builtin:'):
        return builtin_shape(spec[len('builtin:'):])
    if not os.path.exists(spec):
        raise ShapeLoadError(f'no such file: {spec}')
    if os.path.isdir(spec):
        raise ShapeLoadError(f'is a directory, not a shape file: {spec}')
    ext = os.path.splitext(spec)[1].lower()
    if ext == '.pcd':
        return read_pcd(spec)
    if ext == '.ply' and ply_is_point_cloud(spec):
        return read_ply_points(spec)
    if ext in MESH_EXTENSIONS:
        return _load_mesh(spec)
    if ext == '.npy':
        try:
            data = np.load(spec, allow_pickle=False)
        except (OSError, ValueError) as exc:
            raise ShapeLoadError(f'cannot read {spec}: {_first_line(exc)}') from None
        return as_point_array(data, name=os.path.basename(spec))
    try:
        with open(spec, 'r', encoding='utf-8') as handle:
            text = handle.read()
    except (OSError, UnicodeDecodeError) as exc:
        raise ShapeLoadError(f'cannot read {spec}: {_first_line(exc)}') from None
    if ext == '.json':
        return _parse_json(text, spec)
    return _parse_text(text, spec)


def _first_line(exc):
    text = str(exc).strip().splitlines()
    return text[0] if text else type(exc).__name__


def _load_mesh(path):
    trimesh = _trimesh()
    try:
        loaded = trimesh.load(path, force='mesh', process=False)
    except IndexError as exc:
        raise ShapeLoadError(
            f'cannot load mesh {path}: face index out of range ({_first_line(exc)})') from None
    except Exception as exc:  # noqa: B902 - trimesh raises many unrelated types on bad files
        raise ShapeLoadError(f'cannot load mesh {path}: {_first_line(exc)}') from None
    if not isinstance(loaded, trimesh.Trimesh):
        raise ShapeLoadError(f'cannot load mesh {path}: no triangle mesh in file')
    if len(loaded.vertices) == 0:
        kind = os.path.splitext(path)[1].lstrip('.').upper()
        raise ShapeLoadError(
            f'cannot load mesh {path}: no vertices (empty, or not a valid {kind} file)')
    return loaded


def _parse_json(text, path):
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ShapeLoadError(f'{path}: invalid JSON: {exc.msg} (line {exc.lineno})') from None
    if isinstance(data, dict):
        if 'points' not in data:
            raise ShapeLoadError(f'{path}: JSON object has no "points" list')
        data = data['points']
    if not isinstance(data, list):
        raise ShapeLoadError(f'{path}: JSON must be a list of points or {{"points": [...]}}')
    for row, item in enumerate(data):
        if (not isinstance(item, list) or len(item) not in (2, 3)
                or not all(isinstance(x, (int, float)) and not isinstance(x, bool)
                           for x in item)):
            raise ShapeLoadError(f'{path}: point {row} is not a list of 2 or 3 numbers')
    return as_point_array(data, name=os.path.basename(path))


def _parse_text(text, path):
    rows = []
    width = None
    first = True
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.split('#', 1)[0].strip()
        if not line:
            continue
        fields = line.replace(',', ' ').replace(';', ' ').split()
        try:
            values = [float(f) for f in fields]
        except ValueError:
            if first:   # one header row is allowed
                first = False
                continue
            raise ShapeLoadError(
                f'{path}: line {lineno}: cannot parse {line!r} as numbers') from None
        first = False
        if width is None:
            width = len(values)
            if width not in (2, 3):
                raise ShapeLoadError(
                    f'{path}: line {lineno}: expected 2 or 3 columns, got {width}')
        elif len(values) != width:
            raise ShapeLoadError(
                f'{path}: line {lineno}: expected {width} columns, got {len(values)}')
        rows.append(values)
    if not rows:
        raise ShapeLoadError(f'{path}: no points found')
    return as_point_array(rows, name=os.path.basename(path))
