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
Benchmark of the planar core: plan time against the convex hull and brute force.

Run: ``.venv/bin/python benchmarks/bench_planar.py [--quick]``.  Prints a Markdown table and
writes it to docs/bench_planar.md.  Medians over repeats, all measured in one run.

Columns: scipy ConvexHull alone; the whole ``plan_grasp`` (validation, centring, hull,
solver, Q1/Q2) for two and three fingers; the brute-force oracles: all pairs of the input
points for the chord, all ordered triples of hull vertices (closed form per triple) for the
triangle, timed on a chunk and extrapolated when a full run would take over a minute
(marked ~); peak traced memory of a three-finger plan over the input array's size.
"""

import argparse
import os
import statistics
import sys
import time
import tracemalloc

from grasp_planner_ros import plan_grasp
import numpy as np
from scipy.spatial import ConvexHull

CAP_S = 60.0


def _median_ms(func, repeats):
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        func()
        times.append((time.perf_counter() - start) * 1e3)
    return statistics.median(times)


def _chord_oracle_ms(points):
    n = len(points)
    chunk = max(1, int(2e7 // n))
    rows = min(n, chunk)
    start = time.perf_counter()
    best = 0.0
    done = 0
    while done < n:
        block = points[done:done + chunk]
        d = block[:, None, :] - points[None, :, :]
        best = max(best, float(np.einsum('ijk,ijk->ij', d, d).max()))
        done += len(block)
        if time.perf_counter() - start > CAP_S / 6:
            break
    elapsed = (time.perf_counter() - start) * 1e3
    return (elapsed * n / done, done < n) if done else (elapsed, False), rows


def _triangle_oracle_ms(hull):
    z = hull[:, 0] + 1j * hull[:, 1]
    w = np.exp(-2j * np.pi / 3)
    n = len(z)
    chunk = max(1, int(4e6 // n))   # rows of b per block: bounded memory
    start = time.perf_counter()
    best = 0.0
    pairs = 0
    for a in range(n):
        for b0 in range(0, n, chunk):
            s = z[a] + z[b0:b0 + chunk, None] * w + z[None, :] * w * w
            best = max(best, float(np.abs(s).max()))
            pairs += min(chunk, n - b0)
            if time.perf_counter() - start > CAP_S / 6:
                break
        else:
            continue
        break
    elapsed = (time.perf_counter() - start) * 1e3
    return elapsed * n * n / pairs, pairs < n * n


def _peak_ratio(points):
    tracemalloc.start()
    plan_grasp(points, fingers=3)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return peak / points.nbytes


def _fmt(ms, estimated=False):
    text = f'{ms:,.1f}' if ms < 1e5 else f'{ms:.3g}'
    return ('~' + text) if estimated else text


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--quick', action='store_true', help='n up to 1e5 only')
    args = parser.parse_args()
    rng = np.random.default_rng(2026)
    sizes = [10 ** 3, 10 ** 4, 10 ** 5] + ([] if args.quick else [10 ** 6])
    rows = []
    for kind in ('gaussian', 'circle'):
        for n in sizes:
            if kind == 'gaussian':
                pts = rng.normal(size=(n, 2))
            else:
                ang = rng.uniform(0, 2 * np.pi, n)
                pts = np.column_stack([np.cos(ang), np.sin(ang)])
            repeats = 7 if n <= 10 ** 5 else 3
            hull_ms = _median_ms(lambda: ConvexHull(pts), repeats)
            plan2 = _median_ms(lambda: plan_grasp(pts, fingers=2), repeats)
            plan3 = _median_ms(lambda: plan_grasp(pts, fingers=3), repeats)
            hull = pts[ConvexHull(pts).vertices]
            (chord_ms, chord_est), _ = _chord_oracle_ms(pts)
            tri_ms, tri_est = _triangle_oracle_ms(hull)
            tri_ms += hull_ms
            rows.append((kind, n, len(hull), hull_ms, plan2, plan3, plan2 / hull_ms,
                         plan3 / hull_ms, chord_ms, chord_est, chord_ms / plan2, tri_ms,
                         tri_est, tri_ms / plan3, _peak_ratio(pts)))
            print(f'{kind} n={n} done', file=sys.stderr)
    head = ('| points | n | hull vertices | hull ms | plan 2f ms | plan 3f ms | 2f / hull '
            '| 3f / hull | chord oracle ms | oracle / 2f | triangle oracle ms | oracle / 3f '
            '| peak mem / input |')
    lines = [head, '|' + '---|' * 13]
    for r in rows:
        lines.append(
            f'| {r[0]} | {r[1]:.0e} | {r[2]} | {_fmt(r[3])} | {_fmt(r[4])} | {_fmt(r[5])} '
            f'| {r[6]:.2f} | {r[7]:.2f} | {_fmt(r[8], r[9])} | {r[10]:,.0f}x '
            f'| {_fmt(r[11], r[12])} | {r[13]:,.0f}x | {r[14]:.1f} |')
    table = '\n'.join(lines)
    print(table)
    out = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), 'docs',
                       'bench_planar.md')
    with open(out, 'w', encoding='utf-8') as handle:
        handle.write(table + '\n')


if __name__ == '__main__':
    main()
