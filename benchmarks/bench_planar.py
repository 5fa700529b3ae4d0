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
writes it to docs/bench_planar.md, headed by the commit it ran at.  Medians over repeats
(7, or 3 at n = 1e6), all measured in one run.

Columns: scipy ConvexHull alone; the whole ``plan_grasp`` (validation, centring, hull,
solver, Q1/Q2) for two and three fingers under Criterion 1, and for three fingers under
section 5.1 (``criterion='inscribed'``); the brute-force oracles: all pairs of the input
points for the chord, all ordered triples of hull vertices (closed form per triple) for the
triangle, timed on a chunk and extrapolated when a full run would take over a minute
(marked ~); the inscribed oracle of ``test/inscribed_oracles.py`` (all ordered triples of
hull edges, O(h^3), 5 to 15 us per triple here; median of 3); peak traced memory of a
three-finger Criterion 1 plan over the input array's size.  The triangle and inscribed oracle times
include the hull's.

Shape classes: Gaussian blobs (a dozen hull vertices), points on a circle, on a thin ellipse
(axis ratio 1:0.01, rotated) and the vertices of a regular n-gon (every point a hull
vertex; the regular polygon's optima tie).

Caps, so that no cell runs for more than about a minute (``CAP_S``):

* The inscribed sweep is O(h^2) in the worst case.  Before each inscribed plan, its time is
  predicted from the class's previous row (ms per h^2).  Over ``CAP_S``, the plan is timed
  once on a smaller sample of the same class (n halved until the prediction is under a
  quarter of the cap) and scaled by (h / h_small)^2, marked ~: an upper-side estimate when
  the sweep's pruning makes it sub-quadratic (the hull's share is O(n log n)).  Otherwise
  repeats stop once another one would take the cell past ``CAP_S``.
* The inscribed oracle is not chunked (it vectorises all h^3 triples at once), and its work
  per triple is the same for every triple (the same fixed set of 2 x 2 and 1-unknown
  solves).  Past ``ORACLE_H`` hull vertices it is timed on the polygon of ``ORACLE_H``
  evenly spaced hull vertices and scaled by (h / ORACLE_H)^3, marked ~.  Every polygon it
  runs on is also solved by ``max_inscribed_triangle``; the two sides must agree.
"""

import argparse
import datetime
import os
import platform
import statistics
import subprocess
import sys
import time
import tracemalloc

from grasp_planner_ros import plan_grasp
from grasp_planner_ros.core.inscribed import max_inscribed_triangle
import numpy as np
from scipy.spatial import ConvexHull

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, 'test'))
from inscribed_oracles import inscribed_oracle, regular_polygon, thin_polygon  # noqa: E402, I100

CAP_S = 60.0
#: Largest hull the inscribed oracle runs on whole (48^3 triples: about 0.6 s), and its
#: repeats (its time per triple swings by 2x between runs here).
ORACLE_H = 48
ORACLE_REPEATS = 3
#: Relative agreement asked of the inscribed oracle's side and the sweep's.
AGREE_REL = 1e-9
KINDS = ('gaussian', 'circle', 'ellipse 1:0.01', 'regular n-gon')


def _points(kind, n, rng):
    if kind == 'gaussian':
        return rng.normal(size=(n, 2))
    if kind == 'circle':
        ang = rng.uniform(0, 2 * np.pi, n)
        return np.column_stack([np.cos(ang), np.sin(ang)])
    if kind == 'ellipse 1:0.01':
        return thin_polygon(rng, n, 0.01)
    return regular_polygon(n)


def _median_ms(func, repeats):
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        func()
        times.append((time.perf_counter() - start) * 1e3)
    return statistics.median(times)


def _capped_median_ms(func, repeats):
    """Median of up to *repeats* timings, stopping before the total passes ``CAP_S``."""
    times = []
    while len(times) < repeats:
        if times and sum(times) + times[-1] > CAP_S * 1e3:
            break
        start = time.perf_counter()
        func()
        times.append((time.perf_counter() - start) * 1e3)
    return statistics.median(times), len(times)


def _inscribed(points):
    return plan_grasp(points, fingers=3, criterion='inscribed')


def _inscribed_plan(kind, n, pts, h, repeats, rate, rng_small):
    """
    Time the inscribed plan, or extrapolate it when it would take over ``CAP_S``.

    *rate* is the class's previous row's ms per h^2 (None on the first row).  Return
    (ms, estimated, detail): detail is the small sample's (n, h, ms) when estimated, else
    the number of repeats.
    """
    if rate is None or rate * h * h <= CAP_S * 1e3:
        ms, count = _capped_median_ms(lambda: _inscribed(pts), repeats)
        return ms, False, count
    n_small = n
    while n_small > 1000 and rate * (h * n_small / n) ** 2 > CAP_S * 1e3 / 4:
        n_small //= 2
    small = _points(kind, n_small, rng_small)
    start = time.perf_counter()
    h_small = _inscribed(small).hull_vertices
    ms_small = (time.perf_counter() - start) * 1e3
    return ms_small * (h / h_small) ** 2, True, (n_small, h_small, ms_small)


def _inscribed_oracle_ms(hull):
    """Return (ms, estimated, agreed) of the edge-triples oracle on *hull* (h, 2)."""
    h = len(hull)
    sub = hull
    if h > ORACLE_H:
        sub = hull[np.linspace(0, h, ORACLE_H, endpoint=False).astype(np.intp)]
    side, _ = inscribed_oracle(sub)
    elapsed = _median_ms(lambda: inscribed_oracle(sub), ORACLE_REPEATS)
    swept = max_inscribed_triangle(sub).side
    agreed = abs(side - swept) <= AGREE_REL * max(side, swept)
    return elapsed * (h / len(sub)) ** 3, h > len(sub), agreed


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


def _row(kind, n, pts, rate, rng_small):
    """Measure one row; return it as a dict."""
    repeats = 7 if n <= 10 ** 5 else 3
    hull_ms = _median_ms(lambda: ConvexHull(pts), repeats)
    plan2 = _median_ms(lambda: plan_grasp(pts, fingers=2), repeats)
    plan3 = _median_ms(lambda: plan_grasp(pts, fingers=3), repeats)
    hull = pts[ConvexHull(pts).vertices]
    h = len(hull)
    plan_in, in_est, in_detail = _inscribed_plan(kind, n, pts, h, repeats, rate, rng_small)
    (chord_ms, chord_est), _ = _chord_oracle_ms(pts)
    tri_ms, tri_est = _triangle_oracle_ms(hull)
    ins_ms, ins_est, agreed = _inscribed_oracle_ms(hull)
    return {'kind': kind, 'n': n, 'h': h, 'hull': hull_ms, 'plan2': plan2, 'plan3': plan3,
            'plan_in': plan_in, 'in_est': in_est, 'in_detail': in_detail, 'chord': chord_ms,
            'chord_est': chord_est, 'tri': tri_ms + hull_ms, 'tri_est': tri_est,
            'ins': ins_ms + hull_ms, 'ins_est': ins_est, 'agreed': agreed,
            'peak': _peak_ratio(pts)}


def _line(r):
    approx_in = '~' if r['in_est'] else ''
    approx_or = '~' if r['in_est'] or r['ins_est'] else ''
    return (f"| {r['kind']} | {r['n']:.0e} | {r['h']} | {_fmt(r['hull'])} "
            f"| {_fmt(r['plan2'])} | {_fmt(r['plan3'])} | {_fmt(r['plan_in'], r['in_est'])} "
            f"| {r['plan2'] / r['hull']:.2f} | {r['plan3'] / r['hull']:.2f} "
            f"| {approx_in}{r['plan_in'] / r['hull']:.2f} | {_fmt(r['chord'], r['chord_est'])} "
            f"| {r['chord'] / r['plan2']:,.0f}x | {_fmt(r['tri'], r['tri_est'])} "
            f"| {r['tri'] / r['plan3']:,.0f}x | {_fmt(r['ins'], r['ins_est'])} "
            f"| {approx_or}{r['ins'] / r['plan_in']:,.0f}x | {r['peak']:.1f} |")


def _notes(rows):
    notes = ['', 'Inscribed plan (`plan in`): whole `plan_grasp(points, fingers=3, '
             "criterion='inscribed')`; its ratios are marked ~ when they use an estimate."]
    for r in rows:
        where = f"{r['kind']} {r['n']:.0e}"
        if r['in_est']:
            n_s, h_s, ms_s = r['in_detail']
            notes.append(f'- {where}: plan in ~ = one plan of n = {n_s} (h = {h_s}) in '
                         f'{ms_s:,.1f} ms, times (h / {h_s})^2: a single plan would pass the '
                         f'{CAP_S:.0f} s cap.')
        elif r['in_detail'] < (7 if r['n'] <= 10 ** 5 else 3):
            notes.append(f"- {where}: plan in is the median of {r['in_detail']} runs "
                         f'(more would pass the {CAP_S:.0f} s cap).')
    notes.append(f'- inscribed oracle ~: timed on {ORACLE_H} evenly spaced hull vertices '
                 f'({ORACLE_H ** 3:,} edge triples), times (h / {ORACLE_H})^3.')
    bad = [f"{r['kind']} {r['n']:.0e}" for r in rows if not r['agreed']]
    notes.append('- The inscribed oracle and `max_inscribed_triangle` gave the same side '
                 f'(relative {AGREE_REL:g}) on every polygon the oracle ran on.' if not bad
                 else '- The inscribed oracle and the sweep DISAGREED on: ' + ', '.join(bad))
    return notes


def _commit():
    env = dict(os.environ, GIT_OPTIONAL_LOCKS='0')   # read only: others share this tree
    try:
        commit = subprocess.run(['git', '-C', ROOT, 'rev-parse', '--short', 'HEAD'],
                                capture_output=True, text=True, timeout=30,
                                env=env).stdout.strip()
        dirty = subprocess.run(['git', '-C', ROOT, 'status', '--porcelain'],
                               capture_output=True, text=True, timeout=30,
                               env=env).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return 'an unknown commit'
    return (commit or 'an unknown commit') + (' with uncommitted changes' if dirty else '')


def _header(args, load_before, seconds):
    when = datetime.datetime.now(datetime.timezone.utc).strftime('%Y-%m-%d %H:%M UTC')
    mode = ' --quick' if args.quick else ''
    return [f'# Planar core against qhull and brute force, at commit {_commit()}', '',
            f'Generated by `benchmarks/bench_planar.py{mode}` on {when} in {seconds:.0f} s: '
            f'Python {platform.python_version()}, {os.cpu_count()} logical cores (shared); '
            f'load average (1 min) {load_before:.2f} at the start, '
            f'{os.getloadavg()[0]:.2f} at the end.  Times in ms, medians; '
            "~ marks an extrapolation (see the script's docstring).", '']


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--quick', action='store_true', help='n up to 1e5 only')
    args = parser.parse_args()
    load_before, started = os.getloadavg()[0], time.perf_counter()
    rng = np.random.default_rng(2026)
    rng_small = np.random.default_rng(2027)   # extrapolation samples: rows' data unchanged
    sizes = [10 ** 3, 10 ** 4, 10 ** 5] + ([] if args.quick else [10 ** 6])
    rows = []
    for kind in KINDS:
        rate = None
        for n in sizes:
            r = _row(kind, n, _points(kind, n, rng), rate, rng_small)
            rate = r['plan_in'] / r['h'] ** 2
            rows.append(r)
            print(f'{kind} n={n} done', file=sys.stderr)
    head = ('| points | n | hull vertices | hull ms | plan 2f ms | plan 3f ms | plan in ms '
            '| 2f / hull | 3f / hull | in / hull | chord oracle ms | oracle / 2f '
            '| triangle oracle ms | oracle / 3f | inscribed oracle ms | oracle / in '
            '| peak mem / input |')
    table = [head, '|' + '---|' * 17] + [_line(r) for r in rows] + _notes(rows)
    text = '\n'.join(_header(args, load_before, time.perf_counter() - started) + table)
    print(text)
    with open(os.path.join(ROOT, 'docs', 'bench_planar.md'), 'w', encoding='utf-8') as handle:
        handle.write(text + '\n')


if __name__ == '__main__':
    main()
