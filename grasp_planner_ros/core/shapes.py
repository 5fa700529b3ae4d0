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

``load_shape(spec)`` accepts ``builtin:NAME``, ``builtin:NAME:key=value,...`` (the smooth
builtins of :data:`BUILTIN_PARAMETERS`) or a path.  Planar shapes come back as (n, 2) float
arrays, point files and point clouds (``.pcd``, point-only ``.ply``) as (n, 3) arrays,
meshes as :class:`trimesh.Trimesh`, solid primitive files (``.yaml``, ``.yml``, or a
``.json`` object with a ``"type"``) as :class:`~grasp_planner_ros.core.primitives.Primitive`.
"""

import json
import math
import os

import numpy as np

from . import solids
from .clouds import ply_is_point_cloud, read_pcd, read_ply_points
from .errors import first_line, ShapeLoadError
from .primitive_files import load_primitive, primitive_from_dict
from .validation import as_point_array

__all__ = ['BUILTIN_PARAMETERS', 'BUILTINS_2D', 'BUILTINS_3D', 'builtin_help', 'builtin_shape',
           'load_shape', 'MAX_BUILTIN_POINTS', 'MESH_EXTENSIONS']

#: File endings loaded as meshes by trimesh.
MESH_EXTENSIONS = ('.stl', '.obj', '.ply', '.off', '.glb', '.gltf', '.3mf', '.dae')


def _regular_polygon(count, radius=1.0, phase=0.0):
    angles = phase + 2.0 * np.pi * np.arange(count) / count
    return radius * np.column_stack([np.cos(angles), np.sin(angles)])


def _square():
    return np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])


def _triangle():
    return np.array([[0.0, 0.0], [1.0, 0.0], [0.5, np.sqrt(3.0) / 2.0]])


def _ellipse(a=2.0, b=1.0, n=256):
    angles = 2.0 * np.pi * np.arange(n) / n
    return np.column_stack([a * np.cos(angles), b * np.sin(angles)])


def _circle(r=1.0, n=256):
    return _regular_polygon(n, r)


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
    'ellipse': ('ellipse, semi-axes a=2 (x) and b=1 (y), n=256 vertices', _ellipse),
    'circle': ('circle, radius r=1, n=256 vertices', _circle),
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


def _ellipsoid(a=1.5, b=1.0, c=0.6, n=None):
    if n is not None:   # n points on the surface: a Fibonacci sphere, scaled
        return solids.ellipsoid((a, b, c), n)
    mesh = _trimesh().creation.icosphere(subdivisions=3, radius=1.0)
    mesh.apply_scale((a, b, c))
    return mesh


#: Solid builtins: name -> (description, generator).
BUILTINS_3D = {
    'tetrahedron': ('regular tetrahedron, edge 1', _tetrahedron),
    'cube': ('cube, edge 1', _cube),
    'box': ('box 1 x 0.6 x 0.3', _box),
    'icosphere': ('icosphere, radius 1, 642 vertices', _icosphere),
    'cylinder': ('cylinder, radius 0.5, height 2, 64 sections', _cylinder),
    'ellipsoid': ('ellipsoid, semi-axes a=1.5, b=1, c=0.6 (x, y, z): the icosphere mesh '
                  '(642 vertices) scaled, or n points on the surface if n is given',
                  _ellipsoid),
}

#: The smooth builtins' parameters (``builtin:NAME:key=value,...``; defaults in the
#: descriptions): lengths are semi-axes or radii, finite and > 0, in the shape's units;
#: ``n`` is the vertex (2-D) or point (3-D) count.
BUILTIN_PARAMETERS = {
    'circle': ('r', 'n'),
    'ellipse': ('a', 'b', 'n'),
    'ellipsoid': ('a', 'b', 'c', 'n'),
}

#: Most vertices or points a parameterised builtin may have (16 MB in 2-D, 24 MB in 3-D).
MAX_BUILTIN_POINTS = 10 ** 6
#: Fewest: a polygon needs 3 vertices, a solid 4 points.
_MIN_BUILTIN_POINTS = {2: 3, 3: 4}


def builtin_help():
    """
    Return the builtin names for a help text, parameters in brackets.

    For example ``circle[:r,n], ellipse[:a,b,n], ...; 3-D: box, ...``.
    """
    def names(table):
        return ', '.join(n + (f'[:{",".join(BUILTIN_PARAMETERS[n])}]'
                              if n in BUILTIN_PARAMETERS else '') for n in sorted(table))
    return f'{names(BUILTINS_2D)}; 3-D: {names(BUILTINS_3D)}'


def builtin_shape(name):
    """
    Return the builtin shape *name*: an (n, 2) array, an (n, 3) array or a trimesh.Trimesh.

    *name* is ``NAME`` or ``NAME:key=value,key=value`` for a name of
    :data:`BUILTIN_PARAMETERS` (for example ``ellipse:a=3,b=1,n=1024``); keys left out keep
    their defaults.  An ellipse or circle has n vertices at equal parameter steps from
    (a, 0); an ellipsoid with ``n`` is n surface points (a scaled Fibonacci sphere,
    :func:`~grasp_planner_ros.core.solids.ellipsoid`), without it the scaled icosphere mesh.

    Raises
    ------
    ShapeLoadError
        Unknown name; parameters for a builtin that takes none; a parameter not key=value,
        unknown, repeated, a length not finite and > 0, or n not an integer from 3 (2-D) or
        4 (3-D) to :data:`MAX_BUILTIN_POINTS`.

    """
    base, sep, text = name.partition(':')
    table = BUILTINS_2D if base in BUILTINS_2D else BUILTINS_3D
    if base not in table:
        known = ', '.join(sorted(BUILTINS_2D) + sorted(BUILTINS_3D))
        raise ShapeLoadError(f'unknown builtin shape {base!r}; known: {known}')
    if not sep:
        return table[base][1]()
    if base not in BUILTIN_PARAMETERS:
        raise ShapeLoadError(f'builtin {base!r} takes no parameters, got {text!r}')
    dimension = 2 if table is BUILTINS_2D else 3
    return table[base][1](**_builtin_parameters(base, text, dimension))


def _builtin_parameters(name, text, dimension):
    """Parse ``key=value,...`` of builtin *name*; return the keyword arguments."""
    if not text.strip():
        raise ShapeLoadError(f'builtin {name!r}: empty parameter list after ":"')
    keys = BUILTIN_PARAMETERS[name]
    values = {}
    for item in text.split(','):
        key, eq, value = (part.strip() for part in item.partition('='))
        if not eq or not key:
            raise ShapeLoadError(f'builtin {name!r}: parameter {item.strip()!r} is not '
                                 'key=value')
        if key not in keys:
            raise ShapeLoadError(f'builtin {name!r}: unknown parameter {key!r}; known: '
                                 f'{", ".join(keys)}')
        if key in values:
            raise ShapeLoadError(f'builtin {name!r}: parameter {key!r} given twice')
        values[key] = (_builtin_count(name, value, dimension) if key == 'n'
                       else _builtin_length(name, key, value))
    return values


def _builtin_length(name, key, text):
    try:
        value = float(text)
    except ValueError:
        raise ShapeLoadError(
            f'builtin {name!r}: parameter {key!r} must be a number, got {text!r}') from None
    if not (math.isfinite(value) and value > 0.0):
        raise ShapeLoadError(
            f'builtin {name!r}: parameter {key!r} must be finite and > 0, got {text!r}')
    return value


def _builtin_count(name, text, dimension):
    low = _MIN_BUILTIN_POINTS[dimension]
    try:
        count = int(text)
    except ValueError:
        raise ShapeLoadError(
            f"builtin {name!r}: parameter 'n' must be an integer, got {text!r}") from None
    if not low <= count <= MAX_BUILTIN_POINTS:
        raise ShapeLoadError(f"builtin {name!r}: parameter 'n' must be from {low} to "
                             f'{MAX_BUILTIN_POINTS}, got {count}')
    return count


def load_shape(spec):
    """
    Load a shape from ``builtin:NAME`` (see :func:`builtin_shape`) or a file path.

    Text (``.csv``, ``.txt``, ``.xyz``, anything else not listed below): rows of two or
    three numbers split by commas or white space, one optional header row, ``#`` comments.
    JSON: a list of points or an object with a ``"points"`` list.  ``.npy``: an (n, 2) or
    (n, 3) array.  Point clouds: ``.pcd`` (PCL; ascii, binary or binary_compressed, see
    :func:`~grasp_planner_ros.core.clouds.read_pcd`) and a ``.ply`` whose header declares
    vertices and no faces (:func:`~grasp_planner_ros.core.clouds.read_ply_points`) give
    their finite points as an (n, 3) array; points with a NaN or infinite coordinate (the
    holes of organized clouds) are dropped.  Meshes (:data:`MESH_EXTENSIONS`, a ``.ply``
    with faces among them): loaded with trimesh; scenes with many bodies are merged.
    Solid primitives: a ``.yaml`` or ``.yml`` file, or a ``.json`` file whose top-level
    object has a ``"type"`` key, is read by
    :func:`~grasp_planner_ros.core.primitives.primitive_from_dict` and comes back as a
    :class:`~grasp_planner_ros.core.primitives.Primitive`.

    Raises
    ------
    ShapeLoadError
        Missing or unreadable file, unparsable rows, unknown builtin, unsupported content,
        invalid JSON or YAML.
    InvalidShapeError
        Wrong column count, NaN or infinite values (a point cloud: no finite point), a bad
        primitive.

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
    if ext in ('.yaml', '.yml'):
        return load_primitive(spec)
    if ext == '.npy':
        try:
            data = np.load(spec, allow_pickle=False)
        except (OSError, ValueError) as exc:
            raise ShapeLoadError(f'cannot read {spec}: {first_line(exc)}') from None
        return as_point_array(data, name=os.path.basename(spec))
    try:
        with open(spec, 'r', encoding='utf-8') as handle:
            text = handle.read()
    except (OSError, UnicodeDecodeError) as exc:
        raise ShapeLoadError(f'cannot read {spec}: {first_line(exc)}') from None
    if ext == '.json':
        return _parse_json(text, spec)
    return _parse_text(text, spec)


def _load_mesh(path):
    trimesh = _trimesh()
    try:
        loaded = trimesh.load(path, force='mesh', process=False)
    except IndexError as exc:
        raise ShapeLoadError(
            f'cannot load mesh {path}: face index out of range ({first_line(exc)})') from None
    except Exception as exc:  # noqa: B902 - trimesh raises many unrelated types on bad files
        raise ShapeLoadError(f'cannot load mesh {path}: {first_line(exc)}') from None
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
    if isinstance(data, dict) and 'type' in data:
        return primitive_from_dict(data, source=path)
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
