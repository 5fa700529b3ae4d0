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
Benchmark the whole 3-D plan on generated shape classes against scipy's hull (issue 12).

The two smallest sizes of each class also time section 5.1's inscribed plan against the
hull and the brute-force oracle of ``test/prism_inscribed_oracles.py`` (see
``_bench_rows.inscribed_cells``).

Run ``.venv/bin/python benchmarks/bench_classes.py [--out PATH] [--match TEXT]``; prints a
Markdown table and writes it to ``docs/bench_classes.md`` (or ``--out``).  The rows are
:func:`grasp_planner_ros.core.solids.shape_classes`.  The package benchmarked is the one
the interpreter imports (its venv's install), so another checkout's venv can run this same
script; the generators then come from this file's tree if that package has none.
"""

import argparse
import datetime
import importlib.util
import os
from pathlib import Path
import time

from _bench_rows import (commit_text, INSCRIBED_CELLS, inscribed_cells, INSCRIBED_HEADER,
                         inscribed_note, interleaved_ms, load_text, machine_text,
                         oracle_cost_model)
import grasp_planner_ros
from grasp_planner_ros import plan_grasp
import numpy as np
from scipy.spatial import ConvexHull

try:
    from grasp_planner_ros.core.prism import solver as spatial
except ImportError:                          # the layout before grasp_planner_ros/core
    from grasp_planner_ros import spatial
try:
    from grasp_planner_ros.core import solids
except ImportError:                          # a package without the generators: this tree's
    _SOLIDS = Path(__file__).resolve().parents[1] / 'grasp_planner_ros' / 'core' / 'solids.py'
    _SPEC = importlib.util.spec_from_file_location('solids', _SOLIDS)
    solids = importlib.util.module_from_spec(_SPEC)
    _SPEC.loader.exec_module(solids)
try:
    from grasp_planner_ros.core.tolerances import REL_BOUND_ROUNDING
except ImportError:
    from grasp_planner_ros.tolerances import REL_BOUND_ROUNDING

ROOT = Path(__file__).resolve().parents[1]
TARGET = 3.0                # plan at most this many times the hull
ROW_BUDGET_S = 4.0          # timed seconds per row, about, before the repeats are capped
MAX_REPEATS = 21
MIN_REPEATS = 3
#: Sizes of each class (smallest first) that get the inscribed columns.
INSCRIBED_SIZES = 2


def _plan(pts):
    return plan_grasp(pts, fingers=3)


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


def _row(name, size, pts, max_repeats, inscribed):
    """
    Return (Markdown row, plan/hull, gap) of one shape, after one untimed call of each.

    With *inscribed* the row also gets the inscribed columns, else empty cells.
    """
    hull = ConvexHull(pts)
    hv = pts[hull.vertices]
    t = time.perf_counter()
    sol = spatial.max_circumscribing_prism(hv, distinct=True, spare_bytes=pts.nbytes)
    solve_s = time.perf_counter() - t
    gap = (sol.upper_bound - sol.outer_side) / sol.outer_side
    t = time.perf_counter()
    _plan(pts)
    _one_thread_plan(pts)
    ConvexHull(pts)
    once = time.perf_counter() - t + solve_s
    repeats = max(MIN_REPEATS, min(max_repeats, int(ROW_BUDGET_S / max(once, 1e-6))))
    hull_ms, solve_ms, plan_ms, plan1_ms = interleaved_ms(
        (lambda: ConvexHull(pts),
         lambda: spatial.max_circumscribing_prism(hv, distinct=True, spare_bytes=pts.nbytes),
         lambda: _plan(pts), lambda: _one_thread_plan(pts)), repeats)
    ratio = plan_ms / hull_ms
    cells = (inscribed_cells(plan_grasp, pts, hv, hull_ms) if inscribed
             else [''] * INSCRIBED_CELLS)
    line = (f'| {name} | {size} | {len(pts)} | {len(hv)} | {hull_ms:.2f} | {solve_ms:.2f} | '
            f'{plan_ms:.2f} | {sol.search} | {ratio:.2f} | {plan1_ms / hull_ms:.2f} | '
            f'{gap:.1e} | {repeats} | ' + ' | '.join(cells) + ' |')
    return line, ratio, gap


def _family(name, size):
    """Return the class of a row across its sizes: a mesh's name without its sections."""
    return name.rsplit(' ', 1)[0] if size.endswith('sections') else name


def _source():
    """Return where the benchmarked package lives, with its git commit when it has one."""
    where = Path(grasp_planner_ros.__file__).resolve().parents[1]
    # The checkout's folder name only: a table must not name a path of one machine.
    return f'`{where.name}` at {commit_text(where)}'


def main(argv=None):
    """Print the benchmark table and write it to docs/bench_classes.md (or --out)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--out', type=Path, default=ROOT / 'docs' / 'bench_classes.md')
    parser.add_argument('--match', default='', help='only rows whose class contains this')
    parser.add_argument('--max-repeats', type=int, default=MAX_REPEATS)
    args = parser.parse_args(argv)
    t0 = time.perf_counter()
    spatial.max_circumscribing_prism(np.eye(4)[:, :3] + 0.1)   # first call (imports): untimed
    first_s = time.perf_counter() - t0
    start_load = load_text()
    plan_grasp(np.eye(4)[:, :3] + 0.1, criterion='inscribed')   # likewise, untimed
    oracle_cost_model()                       # fitted once, before the rows
    today = datetime.date.today().isoformat()
    lines = [
        '# 3-D plan on generated shape classes (issue 12)',
        '',
        f'{today}; {machine_text()}; package {_source()};',
        f'numpy {np.__version__}; first solve (imports) {first_s:.1f} s, untimed; load average at'
        f' the start {start_load} (other work on the machine slows both columns alike).',
        '',
        "Columns: class and size (points, or the mesh's sections) from",
        '`grasp_planner_ros.core.solids.shape_classes()`; n = points; hull vertices = scipy',
        '`ConvexHull(points).vertices`; ConvexHull ms and plan ms = medians of `ConvexHull` and',
        'of the whole `plan_grasp(points, fingers=3)`, timed in alternation after one untimed',
        'call; solver ms = `max_circumscribing_prism(hull vertices, distinct=True,',
        "spare_bytes=points.nbytes)` alone (the rest of plan ms is the planner's own hull,",
        "quality measures and checks); search = that solution's `search`, the search that",
        'finished (enumeration, band, pruned, boxes); plan/hull = plan ms / ConvexHull ms;',
        f'plan/hull (1 thread) = the same with `{spatial.THREADS_ENV}=1`; gap =',
        '(upper_bound - outer_side) / outer_side of that solution (certified exact at the',
        f'rounding slack, {REL_BOUND_ROUNDING:.0e}; larger means the work budget stopped the',
        'search); repeats = timed repeats (fewer for slow rows).',
        '',
    ] + inscribed_note() + [
        '',
        f'The inscribed columns are run on the {INSCRIBED_SIZES} smallest sizes of each class',
        '(1e3 and 1e4 points; 16 and 64 sections; every single-size row) only: the',
        'inscribed plan takes seconds to minutes per row, and the whole run is kept near 20',
        'minutes; the other rows leave them empty.',
        '',
        '| class | size | n | hull vertices | ConvexHull ms | solver ms | plan ms | search |'
        ' plan/hull | plan/hull (1 thread) | gap | repeats |' + INSCRIBED_HEADER,
        '|---|---|---|---|---|---|---|---|---|---|---|---|' + '---|' * INSCRIBED_CELLS,
    ]
    print('\n'.join(lines), flush=True)
    rows, slow, open_gap, seen = [], [], [], {}
    for name, size, pts in solids.shape_classes():
        if args.match not in name:
            continue
        family = _family(name, size)
        seen[family] = seen.get(family, 0) + 1
        line, ratio, gap = _row(name, size, pts, args.max_repeats,
                                seen[family] <= INSCRIBED_SIZES)
        rows.append(line)
        print(line, flush=True)
        if ratio > TARGET:
            slow.append(f'- {name}, {size}: {ratio:.2f}x')
        if gap > 2.0 * REL_BOUND_ROUNDING:
            open_gap.append(f'- {name}, {size}: gap {gap:.1e}')
    tail = ['', f'Rows over {TARGET:g}x the hull: {len(slow)} of {len(rows)}.', ''] + slow
    tail += ['', f'Rows not certified at the rounding slack: {len(open_gap)}.', ''] + open_gap
    below = [row.split(' | ')[0][2:] + ', ' + row.split(' | ')[1] for row in rows
             if '**NO**' in row]
    tail += ['', "Inscribed rows whose side is below the oracle's best: "
             f'{len(below)}{": " if below else "."}' + '; '.join(below)]
    tail += ['', f'Whole run {time.perf_counter() - t0:.0f} s; '
             f'load average at the end {load_text()}.']
    print('\n'.join(tail), flush=True)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text('\n'.join(lines + rows + tail) + '\n')


if __name__ == '__main__':
    main()
