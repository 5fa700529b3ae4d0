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
Benchmark of the double normals of a polytope (``core/jaw.py``) against O(h^2) enumerations.

Run: ``.venv/bin/python benchmarks/bench_jaw.py [--quick]``.  Prints a Markdown table and
writes it to docs/bench_jaw.md, headed by the commit it ran at.

Inputs: the hull vertices of every mesh of ``../shared/meshes`` (scaled to a 15 cm object)
and of points on the unit sphere (1e3 and 1e4, every point a hull vertex).  Columns:

- ``qhull in``: scipy ConvexHull of the raw input (mesh vertices or sphere points);
- ``qhull h``: ConvexHull of the h hull vertices alone (``double_normals_3d`` runs it
  again: its input is the hull's vertex set, and it needs the facets);
- ``ours``: :func:`double_normals_3d` (face structure, the compiled Gauss-map walk, the
  chords), median of ``REPEATS``; ``/qhull h`` its cost over the hull's;
- ``numpy O(h^2)``: the vectorised brute force of ``test/jaw_oracles.py`` (every vertex
  pair, vertex-edge, vertex-face and edge pair in numpy blocks, screened and tested against
  the vertex set), one run, and the factor ours is faster;
- ``compiled all pairs``: every vertex pair, vertex-edge, vertex-face and edge pair sent
  through the same compiled chord test as ours (``_jaw.pair_chords``): what the walk saves
  over the strongest O(h^2) enumeration, and its factor.

Both baselines must return the same double normals as ours (checked on every row that
runs them in full).  Cells marked ~ are extrapolated: at 1e4 sphere points the baselines
would run for minutes, so each is timed on the 1e3 sphere and scaled by the ratio of the
pair counts (exactly quadratic work: every pair costs the same).
"""

import argparse
import datetime
import glob
import os
import statistics
import subprocess
import sys
import time

from grasp_planner_ros.core import _jaw, jaw
import numpy as np
from scipy.spatial import ConvexHull

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, '..', 'test'))
from jaw_oracles import dedupe_sorted, double_normals_vectorised  # noqa: E402,I100

MESHES = os.path.join(HERE, '..', '..', 'shared', 'meshes')
DOC = os.path.join(HERE, '..', 'docs', 'bench_jaw.md')
REPEATS = 5
#: Pairs per block of the compiled all-pairs baseline.
BLOCK = 1 << 20


def _timed(fn, repeats):
    times, out = [], None
    for _ in range(repeats):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times), out


def compiled_all_pairs(points):
    """Every VV, VE, VF, EE pair through the compiled chord test; return the chord count."""
    poly = jaw._polytope(points)
    h, ne, nf = len(poly.v), len(poly.edges), len(poly.fn)
    rows = np.empty((BLOCK, 7))
    count = 0
    kinds = ((_jaw.PAIR_VV, h, h), (_jaw.PAIR_VE, h, ne), (_jaw.PAIR_VF, h, nf),
             (_jaw.PAIR_EE, ne, ne))
    for kind, ni, nj in kinds:
        total = ni * nj
        for lo in range(0, total, BLOCK):
            flat = np.arange(lo, min(total, lo + BLOCK), dtype=np.int64)
            i, j = flat // nj, flat % nj
            if kind in (_jaw.PAIR_VV, _jaw.PAIR_EE):
                keep = i < j
                i, j = i[keep], j[keep]
            pairs = np.stack([np.full(len(i), kind), i, j], axis=1)
            count += _jaw.pair_chords(poly.v, poly.nstart, poly.nbr, poly.edges, poly.fn,
                                      poly.fc, poly.fstart, poly.fa, poly.fb, pairs,
                                      poly.tol, jaw.ANGLE_TOL ** 2, rows)
    return count, (h * h / 2 + h * ne + h * nf + ne * ne / 2)


def _same(dn, ref, radius):
    mine = list(zip(dn.lengths, dn.contacts[:, 0], dn.contacts[:, 1]))
    return len(dedupe_sorted(mine + list(ref), 1e-7 * radius)) == len(mine) == len(ref)


def row(name, raw, pts, estimate=None):
    """Time one input; *estimate* (1e3 row, pair ratio) scales its baselines instead."""
    t_in, _ = _timed(lambda: ConvexHull(raw), 3)
    t_h, _ = _timed(lambda: ConvexHull(pts), 3)
    t_ours, dn = _timed(lambda: jaw.double_normals_3d(pts), REPEATS)
    radius = float(np.max(np.linalg.norm(pts, axis=1)))
    poly = jaw._polytope(pts)
    h, ne, nf = len(poly.v), len(poly.edges), len(poly.fn)
    pairs = h * h / 2 + h * ne + h * nf + ne * ne / 2
    if estimate is None:
        t_np, ref = _timed(lambda: double_normals_vectorised(pts), 1)
        t_cp, _ = _timed(lambda: compiled_all_pairs(pts), 1)
        if not _same(dn, ref, radius):
            raise SystemExit(f'{name}: the numpy brute force disagrees with double_normals_3d')
        mark = ''
    else:
        base, base_pairs = estimate
        t_np, t_cp = base['numpy'] * pairs / base_pairs, base['compiled'] * pairs / base_pairs
        mark = '~'
    return {'name': name, 'n': len(raw), 'h': h, 'dn': len(dn.lengths), 'qhull_in': t_in,
            'qhull_h': t_h, 'ours': t_ours, 'numpy': t_np, 'compiled': t_cp, 'mark': mark,
            'pairs': pairs}


def _ms(t):
    return f'{1e3 * t:.1f}'


def table(rows):
    head = ('| input | n | h | double normals | qhull in ms | qhull h ms | ours ms | '
            '/qhull h | numpy O(h^2) ms | x faster | compiled all pairs ms | x faster |')
    lines = [head, '|' + '---|' * 12]
    for r in rows:
        m = r['mark']
        lines.append(
            f"| {r['name']} | {r['n']} | {r['h']} | {r['dn']} | {_ms(r['qhull_in'])} | "
            f"{_ms(r['qhull_h'])} | {_ms(r['ours'])} | {r['ours'] / r['qhull_h']:.1f} | "
            f"{m}{_ms(r['numpy'])} | {m}{r['numpy'] / r['ours']:.0f} | "
            f"{m}{_ms(r['compiled'])} | {m}{r['compiled'] / r['ours']:.1f} |")
    return '\n'.join(lines)


def _sphere(n, seed=0):
    pts = np.random.default_rng(seed).normal(size=(n, 3))
    return pts / np.linalg.norm(pts, axis=1)[:, None]


def _hull_of(raw):
    pts = raw[ConvexHull(raw).vertices]
    return pts - pts.mean(axis=0)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--quick', action='store_true', help='meshes only, no 1e4 sphere')
    args = parser.parse_args()
    import trimesh
    rows = []
    for path in sorted(glob.glob(os.path.join(MESHES, '*.obj'))):
        raw = np.asarray(trimesh.load(path, force='mesh').vertices, dtype=np.float64)
        raw = raw * (0.15 / np.ptp(raw, axis=0).max())
        rows.append(row(os.path.basename(path), raw, _hull_of(raw)))
        print(table(rows[-1:]).splitlines()[-1], flush=True)
    small = row('sphere 1e3', _sphere(1000), _hull_of(_sphere(1000)))
    rows.append(small)
    if not args.quick:
        raw = _sphere(10000)
        rows.append(row('sphere 1e4', raw, _hull_of(raw), (small, small['pairs'])))
    text = table(rows)
    print(text)
    commit = subprocess.run(['git', 'rev-parse', '--short', 'HEAD'], cwd=HERE,
                            capture_output=True, text=True).stdout.strip()
    with open(DOC, 'w') as out:
        out.write(f'# Double normals of a polytope: benchmark\n\n'
                  f'Commit {commit}, {datetime.date.today()}, '
                  f'`benchmarks/bench_jaw.py` (see its docstring for the columns).\n\n'
                  f'{text}\n')


if __name__ == '__main__':
    main()
