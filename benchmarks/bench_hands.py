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
Benchmark the plans under hand limits and the ranked alternatives (issue 15).

The issue's two targets: a constrained plan costs at most 2x the unconstrained one on the
same input, in 2-D and 3-D; ``candidates=10`` costs at most 3x ``candidates=1``.

Run ``.venv/bin/python benchmarks/bench_hands.py [--out PATH] [--match TEXT]``; prints a
Markdown table and writes it to ``docs/bench_hands.md`` (or ``--out``).  Each row is one
input and one hand; five calls are timed in alternation (``interleaved_ms``, after one
untimed call of each): scipy ``ConvexHull`` of the input (for scale), the plan with no
limit (``free``), the plan under the row's limits (``limited``), and both again with
``candidates=10``.  Rows:

* 2-D: Gaussian samples (a random polygon of a few dozen hull vertices) and points on a
  circle (every point a hull vertex), 1e2 to 1e5 points.  Two fingers:
  ``min_opening`` = 0.3 D, ``max_opening`` = 0.8 D (D the diameter, the free optimum's
  chord) and a support plane cutting off the lowest 20 % of the y extent.  Three fingers:
  ``max_span`` = 0.9 x the longest side of the free optimum's contact triangle, and the
  same plane (the issue's limits).  A second set, binding (the free optimum is excluded)
  and mostly feasible: two fingers ``max_opening`` = the median length of the hull's double
  normals; three fingers ``max_span`` = BINDING_SPAN x that longest side; no plane.
* 3-D: the classes of :func:`grasp_planner_ros.core.solids.shape_classes` at the two
  smallest sizes of each (1e3 and 1e4 points; 16 and 64 sections; the single-size rows),
  and the meshes ``../shared/meshes/*.obj`` (skipped when absent), every input scaled to a
  longest extent of 15 cm and set on a table (z min = 0).  The parallel jaw
  (``fingers=2``): no limit against ``max_opening=0.08, support_plane=[0, 0, 1, 0],
  clearance=0.01``; three fingers: no limit against ``max_span=0.08`` on the same table.

A call over ``CALL_CAP_S`` is interrupted (SIGALRM) and its cell marked; a search that
raises is reported with its error.  Each row also checks its answers: the limited optimum
is not larger than the free one, meets the limits, and heads its own k = 10 list; the free
k = 10 list is headed by the free optimum.
"""

import argparse
import datetime
import glob
import hashlib
import importlib.util
import math
from pathlib import Path
import signal
import sys
import time

from _bench_rows import commit_text, interleaved_ms, load_text, machine_text
from grasp_planner_ros import plan_grasp
from grasp_planner_ros.core import solids
from grasp_planner_ros.core.hand import triangle_span
from grasp_planner_ros.core.planar_hands import double_normals_2d
import numpy as np
from scipy.spatial import ConvexHull

ROOT = Path(__file__).resolve().parents[1]
MESHES = ROOT.parent / 'shared' / 'meshes'
LIMIT_TARGET = 2.0          # limited plan at most this many times the free one
K_TARGET = 3.0              # k = 10 at most this many times k = 1
K = 10
ROW_BUDGET_S = 3.0          # timed seconds per row, about, before the repeats are capped
MAX_REPEATS = 31
MIN_REPEATS = 3
CALL_CAP_S = 5.0            # one call longer than this is interrupted
SLOW_S = 3.0                # a call longer than this is measured once, not repeated
SIZES_2D = (100, 1000, 10000, 100000)
OBJECT_SIZE = 0.15          # m: longest extent of every 3-D input
JAW_LIMITS = {'max_opening': 0.08, 'support_plane': [0.0, 0.0, 1.0, 0.0], 'clearance': 0.01}
SPAN_LIMITS = {'max_span': 0.08, 'support_plane': [0.0, 0.0, 1.0, 0.0], 'clearance': 0.01}
#: Second 2-D limit set, binding and mostly feasible: max_span = this x the free span.
BINDING_SPAN = 0.99
#: Relative slack of the answer checks (sizes compared, limits met).
CHECK_REL = 1e-9
_COLUMNS = ('hull', 'free', 'limited', 'free k10', 'limited k10')


class _Overrun(Exception):
    """A timed call passed CALL_CAP_S."""


def _alarm(signum, frame):
    raise _Overrun()


def _capped(fn):
    """Return fn() or raise _Overrun after CALL_CAP_S seconds."""
    signal.setitimer(signal.ITIMER_REAL, CALL_CAP_S)
    try:
        return fn()
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0)


# ---------------------------------------------------------------------------------------------
# Inputs and limits.

def _cases_2d(match):
    rng = np.random.default_rng(2026)
    for kind in ('gaussian', 'circle'):
        for n in SIZES_2D:
            if kind == 'gaussian':
                pts = rng.normal(size=(n, 2))
            else:
                ang = rng.uniform(0.0, 2.0 * np.pi, n)
                pts = np.column_stack([np.cos(ang), np.sin(ang)])
            if match in kind:
                yield kind, f'{n:.0e}'.replace('e+0', 'e'), pts


def _on_table(pts):
    """Scale *pts* (n, 3) to a longest extent of OBJECT_SIZE, centred in x, y, z min 0."""
    low, high = pts.min(axis=0), pts.max(axis=0)
    out = (pts - 0.5 * (low + high)) * (OBJECT_SIZE / float(np.max(high - low)))
    out[:, 2] -= out[:, 2].min()
    return out


def _family(name, size):
    return name.rsplit(' ', 1)[0] if size.endswith('sections') else name


def _cases_3d(match, notes):
    seen = {}
    for name, size, pts in solids.shape_classes(sizes=solids.SIZES[:2]):
        family = _family(name, size)
        seen[family] = seen.get(family, 0) + 1
        if seen[family] <= 2 and match in name:
            yield name, size, _on_table(pts)
    paths = sorted(glob.glob(str(MESHES / '*.obj')))
    if not paths:
        notes.append(f'No meshes: {MESHES.name} not found next to the repository; '
                     'their rows are left out.')
        return
    try:
        import trimesh
    except ImportError:
        notes.append('trimesh is not installed: the mesh rows are left out.')
        return
    for path in paths:
        name = 'mesh ' + Path(path).stem
        if match in name:
            mesh = trimesh.load(path, force='mesh', process=False)
            pts = np.asarray(mesh.vertices, dtype=np.float64)
            yield name, f'{len(pts)} vertices', _on_table(pts)


def _plane_2d(pts):
    """Support plane [0, 1, d] of a planar input: y >= lowest 20 % of its y extent."""
    low, high = float(pts[:, 1].min()), float(pts[:, 1].max())
    return [0.0, 1.0, -(low + 0.2 * (high - low))]


def _limits(dim, fingers, pts, free, variant):
    """Return the row's limit keywords, from the free optimum *free* in 2-D."""
    if dim == 3:
        return dict(JAW_LIMITS if fingers == 2 else SPAN_LIMITS)
    if variant == 'binding' and fingers == 2:
        lengths, _ = double_normals_2d(pts[ConvexHull(pts).vertices])
        return {'max_opening': float(np.median(lengths))}
    if variant == 'binding':
        return {'max_span': BINDING_SPAN * float(triangle_span(np.asarray(free.contacts)))}
    plane = _plane_2d(pts)
    if fingers == 2:
        diameter = float(free.chord_length)
        return {'min_opening': 0.3 * diameter, 'max_opening': 0.8 * diameter,
                'support_plane': plane}
    span = float(triangle_span(np.asarray(free.contacts)))
    return {'max_span': 0.9 * span, 'support_plane': plane}


def _limits_text(dim, fingers, variant):
    if dim == 3:
        return ('max_opening 0.08, table, clearance 0.01' if fingers == 2
                else 'max_span 0.08, table, clearance 0.01')
    if variant == 'binding':
        return ('max_opening median DN' if fingers == 2
                else f'max_span {BINDING_SPAN:g} span*')
    if fingers == 2:
        return 'opening 0.3-0.8 D, plane 20 %'
    return 'max_span 0.9 span*, plane 20 %'


# ---------------------------------------------------------------------------------------------
# Answer checks.

def _size(res):
    """Return what the search ranks by: the chord (two fingers) or the outer side (three)."""
    value = res.chord_length if res.fingers == 2 else res.outer_side
    return None if value is None else float(value)


def _meets(res, limits, scale):
    """Whether the contacts of *res* meet *limits* (keywords of plan_grasp) up to *scale*."""
    contacts = np.asarray(res.contacts, dtype=np.float64)
    slack = CHECK_REL * scale
    ok = True
    if limits.get('support_plane') is not None:
        coef = np.asarray(limits['support_plane'], dtype=np.float64)
        normal = coef[:-1] / np.linalg.norm(coef[:-1])
        height = contacts @ normal + coef[-1] / np.linalg.norm(coef[:-1])
        ok &= bool(np.all(height >= limits.get('clearance', 0.0) - slack))
    if len(contacts) == 2:
        chord = float(np.linalg.norm(contacts[1] - contacts[0]))
        ok &= limits.get('min_opening', 0.0) - slack <= chord
        ok &= chord <= limits.get('max_opening', math.inf) + slack
    elif 'max_span' in limits:
        ok &= float(triangle_span(contacts)) <= limits['max_span'] + slack
    return ok


def _checks(res, limits, scale):
    """Return the failed checks among one row's answers *res* (column: result)."""
    free, lim = res.get('free'), res.get('limited')
    free10, lim10 = res.get('free k10'), res.get('limited k10')
    bad = []
    tol = CHECK_REL * scale
    if free is not None and not free.feasible:
        bad.append('free infeasible')
    if free is not None and free10 is not None and free10.feasible \
            and abs(_size(free10) - _size(free)) > tol:
        bad.append('free k10 best != free k1')
    if lim is not None and lim.feasible:
        if free is not None and _size(lim) > _size(free) + tol:
            bad.append('limited > free')
        if not _meets(lim, limits, scale):
            bad.append('limit violated')
    if lim is not None and lim10 is not None:
        if lim.feasible != lim10.feasible:
            bad.append('k10 feasibility != k1')
        elif lim.feasible and abs(_size(lim10) - _size(lim)) > tol:
            bad.append('limited k10 best != k1')
    if lim10 is not None and any(not _meets(c, limits, scale)
                                 for c in (lim10.candidates or ())[1:]):
        bad.append('k10 candidate violates a limit')
    return bad


def _found(res):
    if not res.feasible:
        return 0
    return len(res.candidates) if res.candidates else 1


# ---------------------------------------------------------------------------------------------
# Rows.

def _warm(fn, column, skip):
    """Run one untimed call of *fn*: (status, result or error text, seconds)."""
    if column in skip:
        return 'skip', None, None
    start = time.perf_counter()
    try:
        result = _capped(fn)
    except _Overrun:
        return 'over', None, None
    except Exception as exc:                 # a crash of a search is a finding: report it
        return 'crash', f'{type(exc).__name__}: {str(exc)[:160]}', None
    return 'ok', result, time.perf_counter() - start


def _row(dim, name, size, pts, fingers, variant, max_repeats, skip=()):
    """
    Time one input, hand and limit set; return a dict of the row's cells and values.

    Each column gets one untimed call first (capped at CALL_CAP_S).  A column whose call
    took over SLOW_S is measured by that call alone ('1 call'); the others are timed in
    alternation, ``repeats`` times.  Columns in *skip* are not run.
    """
    free = _capped(lambda: plan_grasp(pts, fingers=fingers))
    limits = _limits(dim, fingers, pts, free, variant)
    calls = (lambda: ConvexHull(pts), lambda: plan_grasp(pts, fingers=fingers),
             lambda: plan_grasp(pts, fingers=fingers, **limits),
             lambda: plan_grasp(pts, fingers=fingers, candidates=K),
             lambda: plan_grasp(pts, fingers=fingers, candidates=K, **limits))
    out = {'dim': dim, 'name': name, 'size': size, 'n': len(pts), 'fingers': fingers,
           'variant': variant, 'limits': _limits_text(dim, fingers, variant),
           'h': free.hull_vertices, 'status': {}, 'ms': {}, 'results': {}, 'errors': {}}
    fast, once = [], 0.0
    for column, fn in zip(_COLUMNS, calls):
        status, value, seconds = _warm(fn, column, skip)
        if status == 'ok':
            out['results'][column] = value
            if seconds > SLOW_S:
                status = 'one'
                out['ms'][column] = 1e3 * seconds
            else:
                fast.append((column, fn))
                once += seconds
        elif status == 'crash':
            out['errors'][column] = value
        out['status'][column] = status
    repeats = max(MIN_REPEATS, min(max_repeats, int(ROW_BUDGET_S / max(once, 1e-6))))
    if once > 2.0 * ROW_BUDGET_S:
        repeats = 1
    out['ms'].update(zip([c for c, _ in fast], interleaved_ms([f for _, f in fast], repeats)))
    out['repeats'] = repeats
    res = out['results']
    lim = res.get('limited')
    out['feasible'] = None if lim is None else lim.feasible
    out['reason'] = None if lim is None else lim.reason
    scale = float(np.max(np.ptp(pts, axis=0)))
    out['bad'] = _checks(res, limits, scale)
    out['found'] = {c: _found(res[c]) for c in ('free k10', 'limited k10') if c in res}
    out['bad'] += [f'{c} crashed: {e}' for c, e in out['errors'].items()]
    out['results'] = {}                       # the grasps are not kept past the row
    return out


def _cell_ms(r, column):
    status = r['status'][column]
    if status in ('ok', 'one'):
        return f"{r['ms'][column]:.3g}" + (' (1 call)' if status == 'one' else '')
    return {'over': f'> {CALL_CAP_S * 1e3:.0f}', 'skip': 'not run',
            'crash': '**crash**'}[status]


def _ratio(r, top, base):
    """Return (value or lower bound or None, is a lower bound) of ms[top] / ms[base]."""
    den = r['ms'].get(base)
    if den is None:
        return None, False
    if r['status'][top] == 'over':
        return CALL_CAP_S * 1e3 / den, True
    num = r['ms'].get(top)
    return (None, False) if num is None else (num / den, False)


def _ratio_cell(r, top, base, target):
    value, bound = _ratio(r, top, base)
    if value is None:
        return '-'
    text = ('> ' if bound else '') + f'{value:.2f}'
    return f'**{text}**' if value > target else text


def _line(r):
    head = (f"| {r['dim']}-D | {r['name']} | {r['size']} | {r['n']} | {r['h']} | "
            f"{'jaw' if r['dim'] == 3 and r['fingers'] == 2 else str(r['fingers']) + 'f'} | "
            f"{r['limits']} |")
    free_hull = _ratio(r, 'free', 'hull')[0]
    feasible = {None: '-', True: 'yes', False: 'no'}[r['feasible']]
    found = ' / '.join(str(r['found'].get(c, '-')) for c in ('free k10', 'limited k10'))
    return head + (f" {_cell_ms(r, 'hull')} | {_cell_ms(r, 'free')} | "
                   f"{_cell_ms(r, 'limited')} | "
                   f"{_ratio_cell(r, 'limited', 'free', LIMIT_TARGET)} | "
                   f"{_cell_ms(r, 'free k10')} | "
                   f"{_ratio_cell(r, 'free k10', 'free', K_TARGET)} | "
                   f"{_cell_ms(r, 'limited k10')} | "
                   f"{_ratio_cell(r, 'limited k10', 'limited', K_TARGET)} | "
                   f"{'-' if free_hull is None else f'{free_hull:.2g}'} | {feasible} | "
                   f'{found} | '
                   f"{'ok' if not r['bad'] else '**' + '; '.join(r['bad']) + '**'} | "
                   f"{r['repeats']} |")


HEADER = ('| dim | class | size | n | hull vertices | hand | limits | hull ms | free ms |'
          ' limited ms | limited/free | free k10 ms | k10/k1 free | limited k10 ms |'
          ' k10/k1 limited | free/hull | feasible | found k10 free / limited | checks |'
          ' repeats |')


def _group(r):
    hand = 'parallel jaw' if r['dim'] == 3 and r['fingers'] == 2 else f"{r['fingers']} fingers"
    limits = '' if r['dim'] == 3 else f", {r['variant']} limits"
    return f"{r['dim']}-D, {hand}{limits}"


def _target_text(members, key, base, target, label):
    """Return one sentence on one target over the rows *members*, or None."""
    ratios = [(v, bound, r) for r in members
              for v, bound in [_ratio(r, key, base)] if v is not None]
    missing = len(members) - len(ratios)
    if not ratios:
        return f'{label}: not measured ({missing} rows without both columns).'
    worst, wbound, wr = max(ratios, key=lambda t: t[0])
    over = [f"{x['name']} {x['size']} ({'> ' if b else ''}{v:.2f}x)"
            for v, b, x in ratios if v > target]
    med = float(np.median([v for v, _, _ in ratios]))
    verdict = ('holds' if not over else f'fails on {len(over)} of {len(ratios)}')
    text = (f'{label} <= {target:g}x {verdict}: median {med:.2f}x, worst '
            f"{'> ' if wbound else ''}{worst:.2f}x ({wr['name']} {wr['size']})")
    if over:
        text += '; over: ' + ', '.join(over[:6]) + (' ...' if len(over) > 6 else '')
    if missing:
        text += f' ({missing} rows not measured: a column passed the cap, crashed or was not run)'
    return text + '.'


def _summary(rows):
    """Return the paragraph lines: which targets hold, by how much, where."""
    lines = ['## Targets in this run', '',
             f'Ratios with ">" are lower bounds: the numerator call passed the {CALL_CAP_S:g} s',
             'cap and was interrupted.', '']
    groups = {}
    for r in rows:
        groups.setdefault(_group(r), []).append(r)
    for group, members in groups.items():
        text = [f'**{group}** ({len(members)} rows):']
        for key, base, target, label in (
                ('limited', 'free', LIMIT_TARGET, 'limited/free'),
                ('free k10', 'free', K_TARGET, 'k10/k1 free'),
                ('limited k10', 'limited', K_TARGET, 'k10/k1 limited')):
            text.append(_target_text(members, key, base, target, label))
        infeasible = [f"{r['name']} {r['size']}" for r in members if r['feasible'] is False]
        if infeasible:
            text.append(f'The limited plan is infeasible on {len(infeasible)} of '
                        f'{len(members)}.')
        lines += [' '.join(text), '']
    return lines


def _details(rows):
    """Return the lines listing crashes, failed checks and the reasons of infeasible rows."""
    lines = ['## Findings', '']
    for r in rows:
        where = f"{r['name']} {r['size']}, {_group(r)}"
        over = [c for c, st in r['status'].items() if st == 'over']
        if over:
            lines.append(f"- {where}: over {CALL_CAP_S:g} s: {', '.join(over)}")
        if r['bad']:
            lines.append(f"- {where}: checks failed: {'; '.join(r['bad'])}")
        if r['feasible'] is False:
            lines.append(f"- {where}: infeasible: {r['reason']}")
    if len(lines) == 2:
        lines.append('- none')
    return lines + ['']


#: The searches under test, uncommitted while issue 15 is written: hashed in the header.
SEARCH_FILES = ('core/hand.py', 'core/hand_plan.py', 'core/planar_hands.py', 'core/jaw.py',
                'core/prism/limited.py', 'core/prism/limited_bounds.py')


def _sources_text():
    """Return 'file sha1[:8]' of each search module, so a table names the code it timed."""
    parts = []
    for name in SEARCH_FILES:
        path = ROOT / 'grasp_planner_ros' / name
        digest = hashlib.sha1(path.read_bytes()).hexdigest()[:8] if path.exists() else 'absent'
        parts.append(f'`{Path(name).name}` {digest}')
    return ', '.join(parts)


def _jaw_available():
    return importlib.util.find_spec('grasp_planner_ros.core.jaw') is not None


def main(argv=None):
    """Print the benchmark table and write it to docs/bench_hands.md (or --out)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--out', type=Path, default=ROOT / 'docs' / 'bench_hands.md')
    parser.add_argument('--match', default='', help='only rows whose class contains this')
    parser.add_argument('--max-repeats', type=int, default=MAX_REPEATS)
    parser.add_argument('--dims', default='23', help="'2', '3' or '23' (default)")
    args = parser.parse_args(argv)
    signal.signal(signal.SIGALRM, _alarm)
    t0 = time.perf_counter()
    start_load = load_text()
    sources = _sources_text()
    plan_grasp(np.eye(4)[:, :3] + 0.1)               # imports and first call: untimed
    notes = []
    hands_3d = (2, 3) if _jaw_available() else (3,)
    if 2 not in hands_3d:
        notes.append('grasp_planner_ros.core.jaw is not importable: the parallel-jaw rows '
                     '(3-D, two fingers) are left out of this run.')
    rows = []
    print(HEADER + '\n|' + '---|' * 20, flush=True)
    cases = []
    if '2' in args.dims:
        cases += [(2, f, v, case) for case in _cases_2d(args.match) for f in (2, 3)
                  for v in ('issue', 'binding')]
    if '3' in args.dims:
        cases += [(3, f, 'issue', case) for case in _cases_3d(args.match, notes)
                  for f in hands_3d]
    overran = set()                 # (family, hand, column) that passed the cap: not rerun
    for dim, fingers, variant, (name, size, pts) in cases:
        key = (dim, _family(name, size), fingers, variant)
        skip = {c for c in _COLUMNS if key + (c,) in overran}
        row = _row(dim, name, size, pts, fingers, variant, args.max_repeats, skip)
        overran.update(key + (c,) for c, st in row['status'].items() if st == 'over')
        rows.append(row)
        print(_line(row), flush=True)
    for note in notes:
        print('Note: ' + note, file=sys.stderr)
    today = datetime.date.today().isoformat()
    lines = [
        '# Hand limits and ranked alternatives (issue 15)', '',
        f'{today}; {machine_text()}; commit {commit_text(ROOT)}; numpy {np.__version__};',
        f'load average at the start {start_load}, at the end {load_text()}; whole run '
        f'{time.perf_counter() - t0:.0f} s.  Generated by `benchmarks/bench_hands.py`'
        + (f' --match {args.match}' if args.match else '') + '.', '',
        f'Search modules at the start of the run (sha1): {sources}.', '',
        'Targets (issue 15): a constrained plan costs at most 2x the unconstrained one on the',
        'same input (limited/free), and `candidates=10` at most 3x `candidates=1` (k10/k1,',
        'with no limit and under the limits).  Ratios over a target are in bold.', '',
    ] + [f'Note: {note}' for note in notes] + ([''] if notes else []) + _summary(rows) + [
        '## Columns', '',
        'One row per input and hand.  hull ms = scipy `ConvexHull(points)`; free ms =',
        '`plan_grasp(points, fingers)` with no limit (for the parallel jaw of a solid this is',
        "already the double-normal search); limited ms = the same under the row's limits;",
        'free k10 / limited k10 ms = the same two with `candidates=10`; all five medians of',
        '`repeats` calls timed in alternation after one untimed call of each (repeats capped',
        f'at about {ROW_BUDGET_S:g} s of timed calls per row).  2-D limits: D = the free',
        "optimum's chord, span* = the longest side of the free optimum's contact triangle,",
        'plane 20 % = the support plane y = y_min + 0.2 (y_max - y_min) (the issue limits);',
        'the binding limits: median DN = the median length of the double normals of the',
        f'hull (`planar_hands.double_normals_2d`), {BINDING_SPAN:g} span* = {BINDING_SPAN:g}',
        'x span*, no plane (both exclude the free optimum).  3-D inputs are',
        f'scaled to a longest extent of {OBJECT_SIZE * 100:g} cm with z min = 0 (a table at',
        'z = 0).  feasible = whether the limited plan found a grasp (the reasons are under',
        'Findings); found = the length of the k = 10 lists (free / limited); checks: the',
        'limited optimum is not longer or wider than the free one, meets the limits, heads',
        'its k = 10 list, and the free k = 10 list is headed by the free optimum.  Times',
        'under about 0.1 ms swing by tens of percent between runs; their ratios are noisy.',
        '',
        HEADER, '|' + '---|' * 20] + [_line(r) for r in rows] + [''] + _details(rows)
    text = '\n'.join(lines) + '\n'
    print(text, flush=True)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(text)


if __name__ == '__main__':
    main()
