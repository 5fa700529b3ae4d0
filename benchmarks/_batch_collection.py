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
The collections of ``bench_batch.py``: a mixed one of real sizes, and one of tiny objects.

:func:`make_collection` writes, with ``numpy.random.default_rng(seed)``, and lists,
shuffled, in one CSV manifest whose columns set each row's ``fingers`` and ``friction``
(and ``max_opening`` on some planar two-finger rows): the 2-D and 3-D builtins of
:mod:`grasp_planner_ros.core.shapes` (the parameterised ellipse, circle and ellipsoid
among them) scaled by random factors per axis, as ``.npy`` and ``.csv`` polygons and
``.stl``/``.ply``/``.obj`` meshes; noisy samples, tens to 1e4 points: the solids of
:mod:`grasp_planner_ros.core.solids` and Gaussian blobs as ``.npy``, ``.xyz`` and
point-cloud ``.ply``, noisy polygons (an ellipse, a random convex polygon, the star,
sampled on their edges) and planar blobs; and the meshes of ``../shared/meshes``
referenced in place (never copied), each in rows of different fingers and friction (left
out, with a note, when absent).

:func:`make_tiny_collection` writes copies of a 3-point triangle, each with distinct
contents (so none is skipped as a duplicate): objects whose plan costs next to nothing,
so that a batch's rate on them is its per-task overhead.

:func:`identities` names a collection's rows as ``run_batch`` does, :func:`compare` checks
an engine's rows against the plain loop's, :func:`composition_lines` tabulates the classes.
"""

import csv
import math
import os
from pathlib import Path
import statistics

from grasp_planner_ros.batch.command import content_hash
from grasp_planner_ros.batch.inputs import expand_inputs
from grasp_planner_ros.batch.schema import COLUMNS, TIMING_COLUMNS
from grasp_planner_ros.batch.setting import check_setting, setting_key
from grasp_planner_ros.core import solids
from grasp_planner_ros.core.shapes import builtin_shape, BUILTINS_2D, BUILTINS_3D
import numpy as np

__all__ = ['compare', 'composition_lines', 'identities', 'make_collection',
           'make_tiny_collection', 'warm_sample', 'write_manifest']

MESHES = Path(__file__).resolve().parents[2] / 'shared' / 'meshes'
#: Share of the rows given to the shared meshes, and their (fingers, friction) settings.
MESH_SHARE = 0.12
MESH_SETTINGS = ((3, 0.5), (2, 0.5), (3, 0.3), (2, 0.3), (3, 0.8), (2, 0.8), (3, 1.0),
                 (2, 1.0))
#: Shares of the generated rows, by class.
SHARES = (('2-D builtin', 0.15), ('3-D builtin', 0.15), ('noisy 2-D', 0.30),
          ('noisy 3-D', 0.40))
FRICTIONS = (0.3, 0.5, 0.8)
MAX_POINTS = 10000
#: Probability of the parallel jaw (fingers=2) on a smooth builtin mesh, where it is slow.
SMOOTH_JAW = 0.1
MANIFEST_COLUMNS = ('path', 'fingers', 'friction', 'max_opening')


def _log_int(rng, low, high):
    """Return an integer log-uniform in [low, high]."""
    return int(round(math.exp(rng.uniform(math.log(low), math.log(high)))))


def _axes(rng, dim):
    """Return random per-axis scale factors: an overall size times 0.7 to 1.4 per axis."""
    return 10.0 ** rng.uniform(-1.5, 1.0) * rng.uniform(0.7, 1.4, dim)


def _save_points(path_stem, pts, rng, formats):
    """Write an (n, d) array in one of *formats*; return the file name."""
    ext = formats[rng.integers(len(formats))]
    path = path_stem.with_suffix(ext)
    if ext == '.npy':
        np.save(path, pts)
    elif ext == '.csv':
        np.savetxt(path, pts, delimiter=',', header='x,y', comments='')
    elif ext == '.xyz':
        np.savetxt(path, pts, delimiter=' ')
    else:                                   # .ply point cloud (float32, binary)
        import trimesh
        trimesh.PointCloud(pts).export(path)
    return path.name


def _row(name, fingers, rng, max_opening=None):
    return {'path': name, 'fingers': fingers,
            'friction': float(FRICTIONS[rng.integers(len(FRICTIONS))]),
            'max_opening': max_opening}


def _planar_row(name, pts, rng):
    """Return a 2-D row: 2 or 3 fingers; a fifth of the two-finger rows with max_opening."""
    fingers = int(rng.integers(2, 4))
    limit = None
    if fingers == 2 and rng.random() < 0.2:
        limit = float(rng.uniform(0.5, 1.0) * np.ptp(pts, axis=0).max())
    return _row(name, fingers, rng, limit)


def _builtin_2d(folder, index, rng):
    names = sorted(BUILTINS_2D) + ['ellipse:', 'circle:']
    name = names[rng.integers(len(names))]
    if name == 'ellipse:':
        name += f'a={rng.uniform(1, 4):.3g},b=1,n={_log_int(rng, 16, 4096)}'
    elif name == 'circle:':
        name += f'n={_log_int(rng, 16, 4096)}'
    pts = builtin_shape(name) * _axes(rng, 2)
    file = _save_points(folder / f'b2-{index:04d}', pts, rng, ('.npy', '.csv'))
    return _planar_row(file, pts, rng), name.split(':')[0]


def _builtin_3d(folder, index, rng):
    names = sorted(BUILTINS_3D) + ['ellipsoid:']
    name = names[rng.integers(len(names))]
    scale = _axes(rng, 3)
    smooth = name in ('icosphere', 'ellipsoid', 'cylinder', 'ellipsoid:')
    fingers = 2 if rng.random() < (SMOOTH_JAW if smooth else 0.4) else 3
    if name == 'ellipsoid:':
        spec = f'ellipsoid:a={rng.uniform(1, 3):.3g},b=1,c={rng.uniform(0.2, 1):.3g},' \
               f'n={_log_int(rng, 100, 3000)}'
        file = _save_points(folder / f'b3-{index:04d}', builtin_shape(spec) * scale, rng,
                            ('.npy',))
        return _row(file, fingers, rng), 'ellipsoid (points)'
    mesh = builtin_shape(name)
    mesh.apply_scale(scale)
    ext = ('.stl', '.ply', '.obj')[rng.integers(3)]
    file = f'b3-{index:04d}{ext}'
    mesh.export(folder / file)
    return _row(file, fingers, rng), name


def _noisy_2d(folder, index, rng):
    n = _log_int(rng, 20, MAX_POINTS)
    kind = ('ellipse', 'polygon', 'star', 'blob')[rng.integers(4)]
    if kind == 'blob':
        pts = rng.normal(size=(n, 2))
    else:
        if kind == 'ellipse':
            corners = builtin_shape(f'ellipse:a={rng.uniform(1, 4):.3g},b=1,n=64')
        elif kind == 'star':
            corners = builtin_shape('star')
        else:
            angles = np.sort(rng.uniform(0, 2 * np.pi, int(rng.integers(3, 13))))
            corners = np.column_stack([np.cos(angles), np.sin(angles)])
        edge = rng.integers(len(corners), size=n)
        t = rng.random((n, 1))
        pts = (1 - t) * corners[edge] + t * np.roll(corners, -1, axis=0)[edge]
        pts += rng.normal(scale=rng.uniform(0.002, 0.02), size=pts.shape)
    pts = pts * _axes(rng, 2)
    file = _save_points(folder / f'n2-{index:04d}', pts, rng, ('.npy', '.csv'))
    return _planar_row(file, pts, rng), kind


def _solid_sample(kind, n, rng):
    if kind == 'capsule':
        return solids.capsule(1.0, rng.uniform(0.5, 4.0), n)
    if kind == 'ellipsoid':
        return solids.ellipsoid((rng.uniform(1, 3), 1.0, rng.uniform(0.1, 1)), n)
    if kind == 'torus':
        return solids.torus(1.0, rng.uniform(0.2, 0.5), n)
    if kind == 'box faces':
        return solids.box(rng.uniform(0.2, 1.0, 3), max(1, n // 6))
    if kind == 'cylinder':
        return solids.cylinder(0.5, rng.uniform(0.5, 3.0), max(8, n // 2))
    return rng.normal(size=(n, 3))


def _noisy_3d(folder, index, rng):
    n = _log_int(rng, 50, MAX_POINTS)
    kind = ('capsule', 'ellipsoid', 'torus', 'box faces', 'cylinder', 'blob')[rng.integers(6)]
    pts = _solid_sample(kind, n, rng)
    pts = pts + rng.normal(scale=rng.uniform(0.002, 0.02), size=pts.shape)
    file = _save_points(folder / f'n3-{index:04d}', pts * _axes(rng, 3), rng,
                        ('.npy', '.npy', '.xyz', '.ply'))
    return _row(file, int(rng.integers(2, 4)), rng), kind


_MAKERS = {'2-D builtin': _builtin_2d, '3-D builtin': _builtin_3d, 'noisy 2-D': _noisy_2d,
           'noisy 3-D': _noisy_3d}


def _mesh_rows(objects, notes):
    """Return the rows of the shared meshes (absolute paths, in place), or [] with a note."""
    meshes = sorted(MESHES.glob('*.obj')) if MESHES.is_dir() else []
    if not meshes:
        notes.append(f'{MESHES.name}: no `../shared/meshes/*.obj` next to the repository; '
                     'the collection has no real meshes in this run.')
        return []
    count = min(len(meshes) * len(MESH_SETTINGS), max(1, round(MESH_SHARE * objects)))
    rows = []
    for i in range(count):
        fingers, friction = MESH_SETTINGS[i // len(meshes)]
        rows.append({'path': str(meshes[i % len(meshes)]), 'fingers': fingers,
                     'friction': friction, 'max_opening': None})
    return rows


def make_collection(folder, objects, seed, notes):
    """
    Write the collection to *folder*; return (manifest path, {path: class}).

    The manifest lists *objects* rows, shuffled; the class of a generated file is
    'class: kind', of a shared mesh 'shared mesh: name'.  A missing ``../shared/meshes``
    appends a sentence to the list *notes*.
    """
    rng = np.random.default_rng(seed)
    rows, classes = [], {}
    for row in _mesh_rows(objects, notes):
        rows.append(row)
        classes[row['path']] = f'shared mesh: {Path(row["path"]).stem}'
    left = objects - len(rows)
    counts = [round(share * left) for _, share in SHARES]
    counts[-1] = left - sum(counts[:-1])
    index = 0
    for (label, _), count in zip(SHARES, counts):
        for _ in range(count):
            row, kind = _MAKERS[label](folder, index, rng)
            rows.append(row)
            classes[str(folder / row['path'])] = f'{label}: {kind}'
            index += 1
    manifest = folder / 'collection.csv'
    _write_rows(manifest, [rows[i] for i in rng.permutation(len(rows))])
    return manifest, classes


def make_tiny_collection(folder, count):
    """
    Write *count* 3-point triangles to *folder* (made if needed); return *folder*.

    Triangle i has the corners (0, 0), (1, 0) and (0, 1 + i / count): every file's bytes
    differ, so a batch over the folder plans each one.
    """
    folder.mkdir(parents=True, exist_ok=True)
    for i in range(count):
        (folder / f'tri-{i:05d}.csv').write_text(f'x,y\n0,0\n1,0\n0,{1 + i / count!r}\n')
    return folder


def _write_rows(path, rows):
    with open(path, 'w', newline='', encoding='utf-8') as stream:
        writer = csv.DictWriter(stream, MANIFEST_COLUMNS)
        writer.writeheader()
        for row in rows:
            writer.writerow({k: ('' if v is None else v) for k, v in row.items()})


def write_manifest(path, work):
    """Write a manifest of *work*'s ``(identity columns, setting)`` rows (path, overrides)."""
    _write_rows(path, [dict({k: setting[k] for k in MANIFEST_COLUMNS[1:]}, path=ident['path'])
                       for ident, setting in work])
    return path


def warm_sample(work, classes):
    """Return two rows of every class: the untimed warm-up of the plain loop."""
    picked, seen = [], {}
    for ident, setting in work:
        group = classes[ident['path']].split(':')[0]
        if seen.get(group, 0) < 2:
            seen[group] = seen.get(group, 0) + 1
            picked.append((ident, setting))
    return picked


def identities(inputs):
    """Return the (identity columns, setting) of each row, as run_batch names them."""
    out, seen = [], set()
    base = check_setting({})
    for item in expand_inputs([str(x) for x in inputs]):
        setting = check_setting(dict(base, **item.overrides)) if item.overrides else base
        ident = {'path': item.path, 'content_hash': content_hash(item.path),
                 'setting': setting_key(setting)}
        if (ident['content_hash'], ident['setting']) not in seen:
            seen.add((ident['content_hash'], ident['setting']))
            out.append((ident, setting))
    return out


def _same(a, b):
    """Return whether two column values are equal (NaN equal to NaN; lists and dicts deep)."""
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    return a == b


_COMPARED = [name for name, _ in COLUMNS if name not in TIMING_COLUMNS]


def compare(rows, reference):
    """Return '' if the (path, setting)-sorted rows equal the reference's, else the first miss."""
    def key(r):
        return (r['path'], r['setting'])
    rows, reference = sorted(rows, key=key), sorted(reference, key=key)
    if len(rows) != len(reference):
        return f'{len(rows)} rows, the plain loop has {len(reference)}'
    for row, ref in zip(rows, reference):
        if key(row) != key(ref):
            return f'row {Path(row["path"]).name} is not in the plain loop'
        for name in _COMPARED:
            if not _same(row.get(name), ref.get(name)):
                return f'{Path(row["path"]).name}: column {name} differs'
    return ''


def composition_lines(work, reference, classes):
    """Return the collection's Markdown table: rows, fingers, vertices and bytes per class."""
    groups = {}
    for (ident, setting), row in zip(work, reference):
        group = groups.setdefault(classes[ident['path']].split(':')[0], {
            'rows': 0, 'fingers': [0, 0], 'files': set(), 'vertices': [], 'ms': []})
        group['rows'] += 1
        group['fingers'][setting['fingers'] - 2] += 1
        group['files'].add(ident['path'])
        group['vertices'].append(row['vertex_count'] or 0)
        group['ms'].append(row['elapsed_ms'])
    lines = ['| class | rows | files | 2 / 3 fingers | vertices or points | MB | kinds | '
             'plain loop ms median / max |', '|' + '---|' * 8]
    for name, g in sorted(groups.items()):
        size = sum(os.path.getsize(p) for p in g['files']) / 1e6
        kinds = sorted({classes[p].split(': ', 1)[1] for p in g['files']})
        lines.append(f'| {name} | {g["rows"]} | {len(g["files"])} | {g["fingers"][0]} / '
                     f'{g["fingers"][1]} | {min(g["vertices"])} to {max(g["vertices"])} | '
                     f'{size:.1f} | {", ".join(kinds)} | {statistics.median(g["ms"]):.1f} / '
                     f'{max(g["ms"]):.0f} |')
    return lines
