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

Run ``.venv/bin/python benchmarks/bench_spatial.py``; prints a Markdown table and writes it to
``docs/bench_spatial.md``.
"""

import os
from pathlib import Path
import sys
import time
import tracemalloc

from _bench_rows import interleaved_ms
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
    return (f'| {name} | {len(pts)} | {len(hv)} | {hull_ms:.2f} | {sol.search} | {threads} | '
            f'{solve_ms:.2f} | '
            f'{plan_ms:.2f} | {plan_ms / hull_ms:.2f} | {plan1_ms / hull_ms:.2f} | {enum_txt} | '
            f'{enum_ms / solve_ms:.3g} | {peak / pts.nbytes:.2f} | {gap:.1e} |')


def main():
    """Print the benchmark table and write it to docs/bench_spatial.md."""
    plan_note = ('full plan = `plan_grasp(points, fingers=3)`' if plan_grasp is not None
                 else 'plan_grasp not importable: "plan" = scipy hull + solver')
    lines = [
        f'# 3-D prism solver benchmark ({plan_note})',
        '',
        'Times are medians in ms (hull, solver and plan timed in alternation, so one load);',
        'search = the search that finished (enumeration, band = band search, pruned = pruned',
        'enumeration, boxes = branch and bound); threads = its threads in the plan (a second',
        'one only when its work space fits in the input); plan/hull (1 thread) = the plan',
        'with the search in one thread; memory is',
        "the tracemalloc peak of one plan divided by the input array's bytes;",
        'gap = (upper_bound - outer_side) / outer_side.',
        '',
        '| shape | n | hull vertices | ConvexHull ms | search | threads | solver ms | plan ms |'
        ' plan/hull | plan/hull (1 thread) | enumeration ms | speed-up | peak mem / input |'
        ' gap |',
        '|---|---|---|---|---|---|---|---|---|---|---|---|---|---|',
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
    out = ROOT / 'docs' / 'bench_spatial.md'
    out.write_text('\n'.join(lines + rows) + '\n')


if __name__ == '__main__':
    main()
