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
Study statistical outlier removal before the 3-D plan, on synthetic single-view depth scans.

Run ``.venv/bin/python benchmarks/bench_outliers.py [--meshes DIR] [--out PATH]``; prints
Markdown tables and writes them to ``docs/bench_outliers.md`` (or ``--out``).  The objects
are the meshes in ``../shared/meshes`` (beside the repository; ``--meshes`` for another
folder; skipped with a message when missing) and a few generated solids of the classes of
:mod:`grasp_planner_ros.core.solids` (meshed with ``trimesh.creation``).

Each object is scanned from a few viewpoints by a virtual pinhole depth camera, ray cast
here in numpy (Moller-Trumbore on the pixels inside each triangle's projected bounding box:
exact for a pinhole camera with the object in front of it, and needs no ray library).  The
clean scan is the hits; the noisy scan moves each hit along its ray by Gaussian range noise
and turns 1 % of the hits, at depth edges, into flying (mixed) pixels.  The three-finger
optimum grasps of the mesh, the clean, noisy and filtered scans are compared.
"""

import argparse
import datetime
import itertools
import math
from pathlib import Path
import statistics
import time
import zlib

from _bench_rows import git_describe, load_text, machine_text
from grasp_planner_ros import plan_grasp
from grasp_planner_ros.core import outliers
import numpy as np
import trimesh

ROOT = Path(__file__).resolve().parents[1]
MESH_DIR = ROOT.parent / 'shared' / 'meshes'

WIDTH, HEIGHT = 320, 240        # pixels of the virtual depth camera (QVGA)
DISTANCE = 2.5                  # camera to the object's centroid, in object sizes
FILL = 0.95                     # the object's bounding sphere spans this much of the height
VIEWS = 3                       # viewpoints per object
DEPTH_NOISE = 0.005             # range noise sigma, in object sizes (bounding-box diagonal)
FLYING = 0.01                   # flying pixels, as a fraction of the hits
EDGE_JUMP = 0.05                # a neighbour this much farther (object sizes) makes an edge
BEHIND = 1.0                    # mixed depth behind a silhouette: up to this many sizes
PAIR_CHUNK = 300000             # (triangle, pixel) pairs tested at once
NEIGHBOURS = (4, 8, 16, 32)     # the sweep
STD_RATIOS = (1.0, 2.0, 3.0, 4.0)
GENUINE_CAP = 2.0               # % of a clean scan a recommended setting may remove
WORST_CAP = 10.0                # % size error no noisy scan may keep, filtered, to be recommended

SOLIDS = (   # name, mesh: the classes of grasp_planner_ros.core.solids.shape_classes()
    ('capsule L/r=2', lambda: trimesh.creation.capsule(height=2.0, radius=1.0, count=[48, 48])),
    ('ellipsoid 3:1:0.4', lambda: _scaled(trimesh.creation.icosphere(4), (3.0, 1.0, 0.4))),
    ('torus R/r=2', lambda: trimesh.creation.torus(1.0, 0.5, major_sections=96,
                                                   minor_sections=48)),
    ('box 1:0.6:0.3', lambda: trimesh.creation.box(extents=(1.0, 0.6, 0.3))),
    ('cone 64', lambda: trimesh.creation.cone(radius=1.0, height=2.0, sections=64)),
    ('cylinder 64', lambda: trimesh.creation.cylinder(radius=0.5, height=2.0, sections=64)),
)


def _scaled(mesh, axes):
    mesh.apply_scale(axes)
    return mesh


# --- the virtual camera ---------------------------------------------------------------------

def _camera(vertices, direction):
    """Return (eye, camera-to-world rotation, focal length in pixels, object size)."""
    lo, hi = vertices.min(axis=0), vertices.max(axis=0)
    size = float(np.linalg.norm(hi - lo))
    center = vertices.mean(axis=0)
    radius = float(np.linalg.norm(vertices - center, axis=1).max())
    eye = center + DISTANCE * size * direction
    forward = -direction
    helper = np.eye(3)[np.argmin(np.abs(forward))]
    right = np.cross(forward, helper)
    right /= np.linalg.norm(right)
    down = np.cross(forward, right)          # x right, y down, z forward: right x down = fwd
    rot = np.column_stack([right, down, forward])
    focal = FILL * 0.5 * HEIGHT / math.tan(math.asin(radius / (DISTANCE * size)))
    return eye, rot, focal, size


def _pixel_rays(focal):
    """Return the (HEIGHT, WIDTH, 3) camera-frame rays through pixel centres, z = 1."""
    cols, rows = np.meshgrid(np.arange(WIDTH), np.arange(HEIGHT))
    return np.stack([(cols - 0.5 * WIDTH + 0.5) / focal, (rows - 0.5 * HEIGHT + 0.5) / focal,
                     np.ones(cols.shape)], axis=-1)


def _moller_trumbore(d, v0, v1, v2):
    """Return the z-depth t of rays d (z = 1, from the origin) on triangles, inf on a miss."""
    e1, e2 = v1 - v0, v2 - v0
    p = np.cross(d, e2)
    det = np.einsum('ij,ij->i', e1, p)
    with np.errstate(divide='ignore', invalid='ignore'):
        inv = 1.0 / det
        s = -v0
        u = np.einsum('ij,ij->i', s, p) * inv
        q = np.cross(s, e1)
        v = np.einsum('ij,ij->i', d, q) * inv
        t = np.einsum('ij,ij->i', e2, q) * inv
    hit = (det != 0.0) & (u >= 0.0) & (v >= 0.0) & (u + v <= 1.0) & (t > 0.0)
    return np.where(hit, t, np.inf)


def _cast(vertices, faces, eye, rot, focal):
    """Return the (HEIGHT, WIDTH) z-depth image of the mesh (inf where a ray misses)."""
    cam = (vertices - eye) @ rot
    if cam[:, 2].min() <= 0.0:
        raise RuntimeError('mesh behind the camera')
    px = focal * cam[:, 0] / cam[:, 2] + 0.5 * WIDTH - 0.5     # pixel i's centre at px = i
    py = focal * cam[:, 1] / cam[:, 2] + 0.5 * HEIGHT - 0.5
    tx, ty = px[faces], py[faces]
    i0 = np.clip(np.ceil(tx.min(axis=1)), 0, WIDTH).astype(np.int64)
    i1 = np.clip(np.floor(tx.max(axis=1)), -1, WIDTH - 1).astype(np.int64)
    j0 = np.clip(np.ceil(ty.min(axis=1)), 0, HEIGHT).astype(np.int64)
    j1 = np.clip(np.floor(ty.max(axis=1)), -1, HEIGHT - 1).astype(np.int64)
    nx, ny = np.maximum(0, i1 - i0 + 1), np.maximum(0, j1 - j0 + 1)
    counts = nx * ny
    ends = np.cumsum(counts)
    cuts = np.searchsorted(ends, np.arange(PAIR_CHUNK, max(1, ends[-1]), PAIR_CHUNK))
    depth = np.full(HEIGHT * WIDTH, np.inf)
    for group in np.split(np.arange(len(faces)), cuts):
        group = group[counts[group] > 0]
        if not len(group):
            continue
        c = counts[group]
        tri = np.repeat(group, c)
        local = np.arange(len(tri)) - np.repeat(np.cumsum(c) - c, c)
        col = i0[tri] + local % nx[tri]
        row = j0[tri] + local // nx[tri]
        d = np.column_stack([(col - 0.5 * WIDTH + 0.5) / focal,
                             (row - 0.5 * HEIGHT + 0.5) / focal, np.ones(len(tri))])
        f = faces[tri]
        t = _moller_trumbore(d, cam[f[:, 0]], cam[f[:, 1]], cam[f[:, 2]])
        np.minimum.at(depth, row * WIDTH + col, t)
    return depth.reshape(HEIGHT, WIDTH)


def _edges(depth, size):
    """Return (edge mask, background z-depth) of hit pixels next to a much farther pixel."""
    padded = np.pad(depth, 1, constant_values=np.inf)      # outside the image: background
    back = np.full(depth.shape, -np.inf)
    for dj, di in ((-1, 0), (1, 0), (0, -1), (0, 1)):
        near = padded[1 + dj:1 + dj + HEIGHT, 1 + di:1 + di + WIDTH]
        farther = near > depth + EDGE_JUMP * size
        back = np.where(farther, np.maximum(back, near), back)
    edge = np.isfinite(depth) & (back > -np.inf)
    back = np.where(np.isinf(back), depth + BEHIND * size, back)   # silhouette: no depth
    return edge, back


def scan(mesh, direction, rng):
    """
    Return (clean, noisy, flying mask of noisy, edge pixel count) of one view of *mesh*.

    clean and noisy are (hits, 3) world-frame points, one per hit pixel in row order.
    """
    vertices = np.asarray(mesh.vertices, dtype=np.float64)
    faces = np.asarray(mesh.faces, dtype=np.int64)
    eye, rot, focal, size = _camera(vertices, direction)
    depth = _cast(vertices, faces, eye, rot, focal)
    rays = _pixel_rays(focal)
    hit = np.isfinite(depth)
    edge, back = _edges(depth, size)
    length = np.linalg.norm(rays, axis=-1)
    noisy_z = depth + rng.normal(scale=DEPTH_NOISE * size, size=depth.shape) / length
    candidates = np.flatnonzero(edge[hit])
    count = min(len(candidates), int(round(FLYING * hit.sum())))
    flying = np.zeros(int(hit.sum()), dtype=bool)
    flying[rng.choice(candidates, size=count, replace=False)] = True
    z_hit = noisy_z[hit]
    z_hit[flying] = rng.uniform(depth[hit][flying], back[hit][flying])
    cam_rays = rays[hit]
    clean = eye + (depth[hit][:, None] * cam_rays) @ rot.T
    noisy = eye + (z_hit[:, None] * cam_rays) @ rot.T
    return clean, noisy, flying, int(edge.sum()), size


# --- comparing grasps -----------------------------------------------------------------------

def _plan(points):
    start = time.perf_counter()
    result = plan_grasp(points, fingers=3)
    return result, 1e3 * (time.perf_counter() - start)


def _size_error(result, reference):
    """Return the signed relative error of the outer side, %."""
    return 100.0 * (result.outer_side - reference.outer_side) / reference.outer_side


def _displacement(result, reference, size):
    """Return min over the 3! matchings of the largest contact distance, % of object size."""
    c, r = np.asarray(result.contacts), np.asarray(reference.contacts)
    best = min(np.linalg.norm(c[list(p)] - r, axis=1).max()
               for p in itertools.permutations(range(3)))
    return 100.0 * best / size


def _objects(mesh_dir):
    """Return [(name, kind, trimesh)]: the shared meshes (if any), then the solids."""
    found = []
    if mesh_dir.is_dir():
        for path in sorted(mesh_dir.glob('*.obj')):
            found.append((path.stem, 'mesh', trimesh.load(path, force='mesh', process=False)))
    return found + [(name, 'solid', make()) for name, make in SOLIDS]


def _directions(name):
    """Return VIEWS unit view directions, seeded by the object's name (any mesh set)."""
    g = np.random.default_rng(zlib.crc32(name.encode('utf-8'))).normal(size=(VIEWS, 3))
    return g / np.linalg.norm(g, axis=1, keepdims=True)


def study_scan(name, kind, mesh, view, direction, full):
    """Scan one view, plan every variant; return a dict of the measurements."""
    rng = np.random.default_rng(zlib.crc32(f'{name}/{view}'.encode('utf-8')))
    clean, noisy, flying, edges, size = scan(mesh, direction, rng)
    ref_clean, _ = _plan(clean)
    raw, raw_ms = _plan(noisy)
    row = {'name': name, 'kind': kind, 'hits': len(clean), 'flying': int(flying.sum()),
           'edges': edges, 'size': size, 'full': full, 'clean': ref_clean, 'raw': raw,
           'raw_ms': raw_ms, 'configs': {}}
    for k, ratio in itertools.product(NEIGHBOURS, STD_RATIOS):
        start = time.perf_counter()
        keep = outliers.outlier_mask(noisy, neighbours=k, std_ratio=ratio)
        filter_ms = 1e3 * (time.perf_counter() - start)
        result, plan_ms = _plan(noisy[keep])
        keep_clean = outliers.outlier_mask(clean, neighbours=k, std_ratio=ratio)
        row['configs'][(k, ratio)] = {
            'result': result, 'filter_ms': filter_ms, 'plan_ms': plan_ms,
            'removed': 100.0 * (1.0 - keep.mean()),
            'genuine': 100.0 * (~keep[~flying]).mean(),
            'caught': 100.0 * (~keep[flying]).mean() if flying.any() else float('nan'),
            'clean_removed': 100.0 * (1.0 - keep_clean.mean()),
            'clean_result': _plan(clean[keep_clean])[0]}
    return row


# --- tables ---------------------------------------------------------------------------------

def _median(values):
    values = [v for v in values if not math.isnan(v)]
    return statistics.median(values) if values else float('nan')


def _worst(values):
    """Return the value of largest magnitude (signed)."""
    return max(values, key=abs)


def _worst_scan(values, rows):
    """Return 'name, view i' of the scan whose value has the largest magnitude."""
    i = max(range(len(values)), key=lambda j: abs(values[j]))
    view = sum(1 for r in rows[:i] if r['name'] == rows[i]['name'])
    return f'{rows[i]["name"]}, view {view}'


def _config_stats(rows, key):
    """Return the sweep's statistics of one (neighbours, std_ratio) over all scans."""
    cfg = [r['configs'][key] for r in rows]
    signed = [_size_error(c['result'], r['clean']) for c, r in zip(cfg, rows)]
    err = [abs(e) for e in signed]
    clean = [_size_error(c['clean_result'], r['clean']) for c, r in zip(cfg, rows)]
    stats = {
        'all': _median(err),
        'mesh': _median([e for e, r in zip(err, rows) if r['kind'] == 'mesh']),
        'solid': _median([e for e, r in zip(err, rows) if r['kind'] == 'solid']),
        'p90': float(np.percentile(err, 90)), 'worst': _worst(signed),
        'worst_scan': _worst_scan(signed, rows), 'clean_worst_scan': _worst_scan(clean, rows),
        'shift': _median([_displacement(c['result'], r['clean'], r['size'])
                          for c, r in zip(cfg, rows)]),
        'removed': _median([c['removed'] for c in cfg]),
        'genuine': _median([c['genuine'] for c in cfg]),
        'caught': _median([c['caught'] for c in cfg]),
        'clean_removed': _median([c['clean_removed'] for c in cfg]),
        'clean_err': _median([abs(e) for e in clean]), 'clean_worst': _worst(clean),
        'ms': _median([c['filter_ms'] for c in cfg])}
    stats['balance'] = max(stats['all'], stats['clean_err'])
    return stats


def _sweep_table(rows):
    lines = ['| neighbours | std_ratio | noisy: size error | meshes | solids | 90th percentile | '
             'worst | contact shift | removed | genuine removed | flying removed | '
             'clean: removed | size error | worst | worse median | filter ms |',
             '|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|']
    raw = [_size_error(r['raw'], r['clean']) for r in rows]
    kinds = [r['kind'] for r in rows]
    lines.append(
        f'| (unfiltered) | | {_median([abs(e) for e in raw]):.2f} | '
        f'{_median([abs(e) for e, k in zip(raw, kinds) if k == "mesh"]):.2f} | '
        f'{_median([abs(e) for e, k in zip(raw, kinds) if k == "solid"]):.2f} | '
        f'{np.percentile(np.abs(raw), 90):.2f} | {_worst(raw):+.2f} | '
        f'{_median([_displacement(r["raw"], r["clean"], r["size"]) for r in rows]):.2f} | '
        '0 | 0 | 0 | 0 | 0 | | | |')
    summary = {}
    for key in itertools.product(NEIGHBOURS, STD_RATIOS):
        s = summary[key] = _config_stats(rows, key)
        lines.append(f'| {key[0]} | {key[1]:g} | {s["all"]:.2f} | {s["mesh"]:.2f} | '
                     f'{s["solid"]:.2f} | {s["p90"]:.2f} | {s["worst"]:+.2f} | '
                     f'{s["shift"]:.2f} | {s["removed"]:.2f} | {s["genuine"]:.2f} | '
                     f'{s["caught"]:.1f} | {s["clean_removed"]:.2f} | {s["clean_err"]:.2f} | '
                     f'{s["clean_worst"]:+.2f} | {s["balance"]:.2f} | {s["ms"]:.1f} |')
    return lines, summary


def _recommend(summary):
    """
    Return the recommended (neighbours, std_ratio) of the sweep.

    Among the settings that remove at most GENUINE_CAP % of a clean scan (median; there
    every point is genuine) and leave no noisy scan more than WORST_CAP % off, the lowest
    median size error of the filtered noisy scans against the clean ones; ties (to 0.01 %)
    go to fewer neighbours (faster).  Without such a setting, the lowest worse median.
    """
    fair = {k: s for k, s in summary.items()
            if s['clean_removed'] <= GENUINE_CAP and abs(s['worst']) <= WORST_CAP}
    if not fair:
        return min(summary, key=lambda k: (round(summary[k]['balance'], 2), k[0]))
    return min(fair, key=lambda k: (round(fair[k]['all'], 2), k[0]))


def _object_values(mine, key):
    cfg = [r['configs'][key] for r in mine]
    pairs = list(zip(cfg, mine))
    return [
        _median([r['hits'] for r in mine]), _median([r['flying'] for r in mine]),
        _median([c['removed'] for c in cfg]), _median([c['clean_removed'] for c in cfg]),
        _median([_size_error(r['raw'], r['clean']) for r in mine]),
        _median([_size_error(c['result'], r['clean']) for c, r in pairs]),
        _median([_size_error(c['clean_result'], r['clean']) for c, r in pairs]),
        _median([_size_error(r['clean'], r['full']) for r in mine]),
        _median([_size_error(r['raw'], r['full']) for r in mine]),
        _median([_size_error(c['result'], r['full']) for c, r in pairs]),
        _median([_displacement(r['raw'], r['clean'], r['size']) for r in mine]),
        _median([_displacement(c['result'], r['clean'], r['size']) for c, r in pairs]),
        _median([_displacement(r['clean'], r['full'], r['size']) for r in mine]),
        _median([_displacement(c['result'], r['full'], r['size']) for c, r in pairs]),
        _median([c['filter_ms'] for c in cfg]), _median([c['plan_ms'] for c in cfg]),
        _median([r['raw_ms'] for r in mine])]


def _object_table(rows, key):
    head = ['| object | kind | hits | flying | removed: noisy | clean | size error vs clean: '
            'noisy | filtered | clean filtered | size error vs mesh: clean | noisy | filtered '
            '| contact shift vs clean: noisy | filtered | contact shift vs mesh: clean | '
            'filtered | filter ms | plan ms: filtered | noisy |',
            '|' + '---|' * 19]
    per_object, lines = [], []
    for name in dict.fromkeys(r['name'] for r in rows):
        mine = [r for r in rows if r['name'] == name]
        v = _object_values(mine, key)
        per_object.append(v)
        lines.append(f'| {name} | {mine[0]["kind"]} | {v[0]:.0f} | {v[1]:.0f} | {v[2]:.2f} | '
                     f'{v[3]:.2f} | ' + ' | '.join(f'{x:+.2f}' for x in v[4:10]) + ' | '
                     + ' | '.join(f'{x:.2f}' for x in v[10:14]) + ' | '
                     + ' | '.join(f'{x:.1f}' for x in v[14:]) + ' |')
    med = [_median([abs(v[i]) for v in per_object]) for i in range(len(per_object[0]))]
    lines.append(f'| **median over objects** (of absolute values) | | {med[0]:.0f} | '
                 f'{med[1]:.0f} | ' + ' | '.join(f'{x:.2f}' for x in med[2:14]) + ' | '
                 + ' | '.join(f'{x:.1f}' for x in med[14:]) + ' |')
    return head + lines, med


def _conclusions(summary, best, med, rows):
    default = (outliers.DEFAULT_NEIGHBOURS, outliers.DEFAULT_STD_RATIO)
    s, d = summary[best], summary[default]
    raw = _median([abs(_size_error(r['raw'], r['clean'])) for r in rows])
    agree = ('The defaults of `grasp_planner_ros.core.outliers` are this setting'
             if default == best else
             f'**The defaults of `grasp_planner_ros.core.outliers` ({default[0]}, '
             f"{default[1]:g}) differ from this run's recommendation**")
    low = min(summary, key=lambda k: summary[k]['all'])
    fair = [k for k in summary if summary[k]['clean_removed'] <= GENUINE_CAP]
    low_fair = min(fair, key=lambda k: summary[k]['all']) if fair else best
    return [
        '## Conclusions',
        '',
        f"- Unfiltered, the flying pixels set the hull: the noisy scan's grasp is a median "
        f"{raw:.2f} % larger than the clean scan's over the {len(rows)} scans, and its "
        f'contacts move a median {med[10]:.2f} % of the object size.  Filtered at the '
        f'defaults the median error is {d["all"]:.2f} % (worst {d["worst"]:+.2f} %), the '
        f'contacts move {d["shift"]:.2f} %.',
        '- The filter also removes genuine points: run on the clean scans (no outlier at '
        'all), every setting removes some, and they are the sparse ones (silhouettes, '
        "surfaces seen at a grazing angle), which are exactly the hull's extremes.  A "
        f'small std_ratio is best on the noisy scans (lowest median: {low[0]}, {low[1]:g}, '
        f'{summary[low]["all"]:.2f} %) but removes {summary[low]["clean_removed"]:.1f} % of '
        f'a clean scan and shrinks its grasp by a median {summary[low]["clean_err"]:.2f} % '
        f'(worst {summary[low]["clean_worst"]:+.2f} %); a large one keeps the clean scans '
        'but lets flying pixels through.  With few neighbours, two flying pixels side by '
        f'side vouch for each other: ({low_fair[0]}, {low_fair[1]:g}) has the lowest median '
        f'({summary[low_fair]["all"]:.2f} %) of the settings that remove at most '
        f'{GENUINE_CAP:g} % of a clean scan, but its worst noisy scan '
        f'({summary[low_fair]["worst_scan"]}) is {summary[low_fair]["worst"]:+.2f} % off.',
        f'- Recommended: neighbours = {best[0]}, std_ratio = {best[1]:g}: the lowest median '
        f'size error on the noisy scans ({s["all"]:.2f} %; meshes {s["mesh"]:.2f} %, solids '
        f'{s["solid"]:.2f} %) among the settings that remove at most {GENUINE_CAP:g} % of a '
        f'clean scan and leave no noisy scan more than {WORST_CAP:g} % off (worst '
        f'{s["worst"]:+.2f} %, {s["worst_scan"]}).  It removes {s["caught"]:.0f} % of the '
        'flying pixels (those it keeps are near the surface, where they do little harm) and '
        f'{s["clean_removed"]:.2f} % of a clean scan, shrinking the clean grasp by a median '
        f'{s["clean_err"]:.2f} %, but by {s["clean_worst"]:+.2f} % on '
        f'{s["clean_worst_scan"]}: filter only clouds that need it.  {agree}.',
        f'- What is left after filtering is mostly the range noise (sigma '
        f'{100 * DEPTH_NOISE:g} % of the size): the hull of noisy points grows outward.  '
        f'Against the full mesh a single view is the larger error (clean scan {med[7]:.2f} '
        f'% in size, contacts {med[12]:.2f} % of the size, medians over objects): the '
        'camera does not see the far side; no filter undoes that.',
        f'- Cost at the defaults: the filter takes a median {med[14]:.1f} ms per scan, against '
        f'{med[15]:.1f} ms for the plan of the filtered scan and {med[16]:.1f} ms for the '
        "plan of the unfiltered one (the filter's compiled grid search and the plan may "
        'each use two threads).',
    ]


def _header(rows, start):
    meshes = sorted({r['name'] for r in rows if r['kind'] == 'mesh'})
    return [
        '# Outlier removal before planning: synthetic depth scans',
        '',
        f'Generated by `benchmarks/bench_outliers.py` on '
        f'{datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M} UTC at commit '
        f'{git_describe(ROOT)}; {machine_text()}; numpy {np.__version__}, trimesh '
        f'{trimesh.__version__}; load average {start[1]} at the start, {load_text()} at the '
        f'end; the study took {time.perf_counter() - start[0]:.0f} s.',
        '',
        f'Objects: the {len(meshes)} meshes of `../shared/meshes` '
        f'({", ".join(meshes) or "not found: skipped"}) and {len(SOLIDS)} generated solids '
        'of the classes of `grasp_planner_ros.core.solids` ('
        + ', '.join(name for name, _ in SOLIDS) + ', meshed with `trimesh.creation`).',
        '',
        f'Scans: {VIEWS} views per object ({len(rows)} scans), each a {WIDTH} x {HEIGHT} '
        f'pinhole depth camera {DISTANCE:g} object sizes (size = bounding-box diagonal) from '
        'the vertex centroid, looking at it, its focal length set so that the bounding '
        f'sphere fills {100 * FILL:g} % of the image height; view directions from '
        '`default_rng(crc32(name))`, noise from `default_rng(crc32(name/view))`.  Rays are '
        'cast exactly (Moller-Trumbore, in numpy).  *clean* = the hit points.  *noisy* = '
        f'each hit moved along its ray by Gaussian range noise of sigma {100 * DEPTH_NOISE:g} '
        f'% of the size, then {100 * FLYING:g} % of the hits, drawn among the depth-edge '
        f'pixels (a 4-neighbour misses the object or is more than {100 * EDGE_JUMP:g} % of '
        'the size farther), replaced by a flying (mixed) pixel on the same ray, at a depth '
        "uniform between its own and the farthest such neighbour's (a miss: up to "
        f'{BEHIND:g} size behind).',
        '',
        'Grasps: `plan_grasp(points, fingers=3)` of the mesh vertices, the clean scan, the '
        'noisy scan, and both scans after `outlier_mask(points, neighbours, std_ratio)`.  '
        '*size error* = signed relative error of `outer_side`, % (against the clean scan '
        'unless said otherwise); *contact shift* = over the 3! matchings of the fingers, '
        'the smallest largest distance between matched contacts, % of the object size (when '
        'the optimum jumps to another prism of about the same size, as on symmetric solids, '
        'this is large: reported as it is).  *removed* = % of the points removed; *genuine '
        "removed* = % of the noisy scan's non-flying points removed; *flying removed* = % of "
        'its flying pixels removed; *clean:* the filter run on the clean scan, where every '
        'point is genuine; *worse median* = the larger of the two median size errors.  '
        'Times are medians in ms, one call each.',
        '',
        '## Sweep',
        '',
        'Medians over all scans (absolute size errors; meshes and solids: over their own '
        'scans; worst: signed).',
        '',
    ]


def main(argv=None):
    """Run the study, print the tables and write them to docs/bench_outliers.md (or --out)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--meshes', type=Path, default=MESH_DIR)
    parser.add_argument('--out', type=Path, default=ROOT / 'docs' / 'bench_outliers.md')
    args = parser.parse_args(argv)
    start = (time.perf_counter(), load_text())
    default = (outliers.DEFAULT_NEIGHBOURS, outliers.DEFAULT_STD_RATIO)
    if not args.meshes.is_dir():
        print(f'meshes folder {args.meshes} not found: the shared meshes are skipped, only '
              'the generated solids are scanned', flush=True)
    rows = []
    for name, kind, mesh in _objects(args.meshes):
        full, _ = _plan(np.asarray(mesh.vertices, dtype=np.float64))
        for view, direction in enumerate(_directions(name)):
            rows.append(study_scan(name, kind, mesh, view, direction, full))
            r = rows[-1]
            print(f'{name} view {view}: {r["hits"]} hits, {r["flying"]} flying, noisy '
                  f'{_size_error(r["raw"], r["clean"]):+.2f} %, filtered '
                  f'{_size_error(r["configs"][default]["result"], r["clean"]):+.2f} %',
                  flush=True)
    sweep, summary = _sweep_table(rows)
    best = _recommend(summary)
    objects, med = _object_table(rows, default)
    lines = _header(rows, start) + sweep + [
        '',
        f'## Per object, at the defaults (neighbours = {default[0]}, std_ratio = '
        f'{default[1]:g})',
        '',
        "Medians over the object's views (signed errors, %).",
        '',
    ] + objects + [''] + _conclusions(summary, best, med, rows)
    text = '\n'.join(lines)
    print(text, flush=True)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(text + '\n')


if __name__ == '__main__':
    main()
