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
Benchmark the exact 3-D prism solver against scipy's hull and the O(h^3) enumeration.

The same rows time section 5.1's inscribed plan against the hull and the brute-force oracle
of ``test/prism_inscribed_oracles.py`` (see ``_bench_rows.inscribed_cells``).  Run
``.venv/bin/python benchmarks/bench_spatial.py``; prints a Markdown table and writes it to
``docs/bench_spatial.md``.
"""

import datetime
import os
from pathlib import Path
import sys
import time
import tracemalloc

from _bench_rows import (commit_text, INSCRIBED_CELLS, inscribed_cells, INSCRIBED_HEADER,
                         inscribed_note, interleaved_ms, load_text, machine_text,
                         oracle_cost_model)
import numpy as np
from scipy.spatial import ConvexHull
import trimesh

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from grasp_planner_ros.core.prism import solver as spatial  # noqa: E402, I100

try:
    from grasp_planner_ros import plan_grasp  # noqa: E402
except ImportError:                       # planner not there yet: hull + solver instead
    plan_grasp = None

MESH_DIR = ROOT.parent / 'shared' / 'meshes'
ENUM_CAP_S = 20.0           # run the enumeration in full only below this estimate
SIZES = (1000, 10000, 100000, 1000000)
#: Hulls above this many vertices get no inscribed columns (the 1e5-point sphere, all on
#: its hull, already takes minutes).
INSCRIBED_MAX_HULL = 100000
#: The oracle runs in full below this estimate (seconds): the Gaussian blobs' 59 and 77
#: vertex hulls too.
ORACLE_RUN_S = 150.0


def _plan(pts):
    if plan_grasp is not None:
        return plan_grasp(pts, fingers=3)
    hull = ConvexHull(pts - pts.mean(axis=0))
    return spatial.max_circumscribing_prism(hull.points[hull.vertices])


def _enumeration_ms(hv):
    """Return (ms, estimated?) of the enumeration, timing one chunk when it would be slow."""
    h = len(hv)
    local = hv - hv.mean(axis=0)
    pairs = h * (h + 1) // 2
    sample = min(pairs, max(1, 200000 // h))
    jj = np.arange(sample) % h          # any sample of pairs costs the same per pair
    t = time.perf_counter()
    spatial.procrustes_value(local[:1, None], local[jj, None], local[None])
    per_pair = (time.perf_counter() - t) / sample
    estimate = per_pair * pairs
    if estimate > ENUM_CAP_S:
        return 1e3 * estimate, True
    t = time.perf_counter()
    spatial.prism_enumeration(hv)
    return 1e3 * (time.perf_counter() - t), False


def _one_thread_plan(pts):
    """Plan with the search in one thread (the environment override of the default)."""
    saved = os.environ.get(spatial.THREADS_ENV)
    os.environ[spatial.THREADS_ENV] = '1'
    try:
        return _plan(pts)
    finally:
        if saved is None:
            del os.environ[spatial.THREADS_ENV]
        else:
            os.environ[spatial.THREADS_ENV] = saved


def _row(name, pts, repeats):
    hull = ConvexHull(pts)
    hv = pts[hull.vertices]
    # The planner's choice: a second thread only when its work space fits in the input.
    sol = spatial.max_circumscribing_prism(hv, distinct=True, spare_bytes=pts.nbytes)
    threads = 1 if sol.search == 'enumeration' else spatial.search_threads(
        spatial.default_threads(), len(hv), pts.nbytes)[sol.search]
    _one_thread_plan(pts)
    hull_ms, solve_ms, plan_ms, plan1_ms = interleaved_ms(
        (lambda: ConvexHull(pts),
         lambda: spatial.max_circumscribing_prism(hv, distinct=True, spare_bytes=pts.nbytes),
         lambda: _plan(pts), lambda: _one_thread_plan(pts)), repeats)
    enum_ms, est = _enumeration_ms(hv)
    tracemalloc.start()
    _plan(pts)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    gap = (sol.upper_bound - sol.outer_side) / sol.outer_side
    enum_txt = f'{enum_ms:.4g}' + (' (est.)' if est else '')
    if plan_grasp is None or len(hv) > INSCRIBED_MAX_HULL:
        inscribed = ['not run'] + [''] * (INSCRIBED_CELLS - 1)
    else:
        inscribed = inscribed_cells(plan_grasp, pts, hv, hull_ms, run_s=ORACLE_RUN_S)
    return (f'| {name} | {len(pts)} | {len(hv)} | {hull_ms:.2f} | {sol.search} | {threads} | '
            f'{solve_ms:.2f} | '
            f'{plan_ms:.2f} | {plan_ms / hull_ms:.2f} | {plan1_ms / hull_ms:.2f} | {enum_txt} | '
            f'{enum_ms / solve_ms:.3g} | {peak / pts.nbytes:.2f} | {gap:.1e} | '
            + ' | '.join(inscribed) + ' |')


def main():
    """Print the benchmark table and write it to docs/bench_spatial.md."""
    t0 = time.perf_counter()
    plan_note = ('full plan = `plan_grasp(points, fingers=3)`' if plan_grasp is not None
                 else 'plan_grasp not importable: "plan" = scipy hull + solver')
    start_load = load_text()
    if plan_grasp is not None:                # first inscribed plan (imports): untimed
        plan_grasp(np.eye(4)[:, :3] + 0.1, criterion='inscribed')
    oracle_cost_model()                       # fitted once, before the rows
    lines = [
        f'# 3-D prism solver benchmark ({plan_note})',
        '',
        f'{datetime.date.today().isoformat()}; {machine_text()}; commit {commit_text(ROOT)};',
        f'numpy {np.__version__}; load average at the start {start_load}.',
        '',
        'Times are medians in ms (hull, solver and plan timed in alternation, so one load);',
        'search = the search that finished (enumeration, band = band search, pruned = pruned',
        'enumeration, boxes = branch and bound); threads = its threads in the plan (a second',
        'one only when its work space fits in the input); plan/hull (1 thread) = the plan',
        'with the search in one thread; memory is',
        "the tracemalloc peak of one plan divided by the input array's bytes;",
        'gap = (upper_bound - outer_side) / outer_side.',
        '',
    ] + inscribed_note(ORACLE_RUN_S) + [
        '',
        f'The inscribed columns are not run on hulls of more than {INSCRIBED_MAX_HULL}',
        'vertices (the 1e6-point sphere).',
        '',
        '| shape | n | hull vertices | ConvexHull ms | search | threads | solver ms | plan ms |'
        ' plan/hull | plan/hull (1 thread) | enumeration ms | speed-up | peak mem / input |'
        ' gap |' + INSCRIBED_HEADER,
        '|---|---|---|---|---|---|---|---|---|---|---|---|---|---|' + '---|' * INSCRIBED_CELLS,
    ]
    print('\n'.join(lines), flush=True)
    rows = []
    for path in sorted(MESH_DIR.glob('*.obj')) if MESH_DIR.is_dir() else []:
        pts = np.asarray(trimesh.load(path, force='mesh').vertices, dtype=np.float64)
        rows.append(_row(path.stem, pts, 21))
        print(rows[-1], flush=True)
    rng = np.random.default_rng(0)
    for n in SIZES:
        repeats = 5 if n < 1000000 else 2
        gauss = rng.normal(size=(n, 3))
        sphere = gauss / np.linalg.norm(gauss, axis=1, keepdims=True)
        for name, pts in (('sphere', sphere), ('gaussian', gauss)):
            rows.append(_row(name, pts, repeats))
            print(rows[-1], flush=True)
    below = [row.split(' | ')[0][2:] + ', ' + row.split(' | ')[1] for row in rows
             if '**NO**' in row]
    tail = ['', "Inscribed rows whose side is below the oracle's best: "
            f'{len(below)}{": " if below else "."}' + '; '.join(below)]
    tail += ['', f'Whole run {time.perf_counter() - t0:.0f} s; load average at the end '
             f'{load_text()}.']
    print('\n'.join(tail), flush=True)
    out = ROOT / 'docs' / 'bench_spatial.md'
    out.write_text('\n'.join(lines + rows + tail) + '\n')


if __name__ == '__main__':
    main()
