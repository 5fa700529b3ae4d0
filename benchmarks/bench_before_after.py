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
The 3-D benchmark rows before (the last numba commit) and after (Cython), side by side.

Run ``.venv/bin/python benchmarks/bench_before_after.py --before-python OTHER/.venv/bin/python
[--after-python PY] [--out docs/bench_before_after.md] [--quick]``.  Prints the Markdown
table and writes it to ``--out``.

Each tree gets one long-lived worker (``_bench_rows.py`` run by that tree's interpreter,
so it imports that tree's installed package), driven over a pipe.  Only one worker computes
at a time, and their calls alternate, repeat by repeat, in alternating order, so machine
load falls on both alike; each row's repeats are spread over a few passes through all the
rows, so a burst of other work dilutes over many rows.  Every call is warm: the numba
worker loads (or compiles) its kernels first, untimed, its time reported in the header,
and each row is run once per tree untimed before the timed repeats.  The rows are those of
``bench_spatial.py`` (same meshes, same seeds) up to 1e5 points, then a few generated shape
classes held out of that benchmark (``core/solids.py`` of this tree, loaded by path).  This
process builds every point set and its hull once and sends the same bytes to both workers.
"""

import argparse
import datetime
import importlib.util
import os
from pathlib import Path
import platform
import statistics
import subprocess
import sys
import tempfile

from _bench_rows import fresh_env, git_describe, machine_cpu_s, own_cpu_s, receive, send, to_wire
import numpy as np
from scipy.spatial import ConvexHull
import trimesh

ROOT = Path(__file__).resolve().parents[1]
WORKER = Path(__file__).resolve().parent / '_bench_rows.py'
MESH_DIR = ROOT.parent / 'shared' / 'meshes'
SOLIDS = ROOT / 'grasp_planner_ros' / 'core' / 'solids.py'
#: bench_spatial.py's random sizes, without its 1e6 row (same seed, same draws in order).
SIZES = (1000, 10000, 100000)
#: Held-out shape classes (names of ``shape_classes(sizes=(1000,))``), one of each kind.
CLASSES = ('capsule L/r=2', 'ellipsoid 3:1:0.4', 'ellipsoid 1:1:0.1', 'ellipsoid 1:0.1:0.1',
           'torus R/r=2', 'box 1:0.6:0.3 faces', 'cone 64', 'cylinder 256',
           'noisy capsule L/r=2')
#: No row may be slower than this, after / before.
TARGET = 1.10
#: "Same answer": outer sides equal to this relative difference.
SAME_REL = 1e-12


class Worker:
    """One tree's worker process; :meth:`call` sends a request and returns its reply."""

    def __init__(self, label, python):
        """Start ``python _bench_rows.py`` in a neutral directory and read its greeting."""
        self.label = label
        self.proc = subprocess.Popen([str(python), str(WORKER)], stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE, cwd=tempfile.gettempdir(),
                                     env=fresh_env())
        self.info = self._reply()

    def _reply(self):
        try:
            reply = receive(self.proc.stdout)
        except EOFError:
            raise RuntimeError(f'{self.label} worker exited (code {self.proc.wait()})')
        if 'error' in reply:
            raise RuntimeError(f'{self.label} worker: {reply["error"]}')
        return reply

    def call(self, **msg):
        """Send one request and return the reply."""
        send(self.proc.stdin, msg)
        return self._reply()

    def close(self):
        """Ask the worker to exit and wait for it."""
        if self.proc.poll() is None:
            try:
                self.call(op='exit')
            except (RuntimeError, BrokenPipeError):
                pass
        self.proc.wait(60)


def _solids():
    spec = importlib.util.spec_from_file_location('solids', SOLIDS)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _rows(all_classes):
    """Yield (group, row name, (n, 3) points) in bench_spatial.py's order, then the classes."""
    for path in sorted(MESH_DIR.glob('*.obj')) if MESH_DIR.is_dir() else []:
        pts = np.asarray(trimesh.load(path, force='mesh').vertices, dtype=np.float64)
        yield 'mesh', path.stem, pts
    rng = np.random.default_rng(0)
    for n in SIZES:
        gauss = rng.normal(size=(n, 3))
        sphere = gauss / np.linalg.norm(gauss, axis=1, keepdims=True)
        label = f'{n:.0e}'.replace('e+0', 'e')
        yield 'random', f'sphere n={label}', sphere
        yield 'random', f'gaussian n={label}', gauss
    for name, size, pts in _solids().shape_classes(sizes=(1000,)):
        if all_classes or name in CLASSES:
            yield 'class', f'{name} ({size})', pts


def _same(a, b):
    return abs(a - b) <= SAME_REL * max(abs(a), abs(b))


def _verdict(answers):
    """Return the 'same answer' cell from each tree's answers to the row's calls."""
    notes = []
    for tree, calls in answers.items():
        for what in ('solver', 'plan'):
            sides = [a['outer_side'] for a in calls[what]]
            if not all(_same(s, sides[0]) for s in sides):
                notes.append(f'{tree} {what} varies between calls')
    before, after = answers['before'], answers['after']
    for what in ('solver', 'plan'):
        a, b = before[what][0]['outer_side'], after[what][0]['outer_side']
        if not _same(a, b):
            notes.append(f'{what} outer_side {a!r} vs {b!r} (rel {abs(a - b) / abs(a):.1e})')
    s_before, s_after = before['solver'][0]['search'], after['solver'][0]['search']
    if s_before != s_after:
        notes.append(f'search {s_before} before, {s_after} after')
    return ('yes' if not notes else 'no: ' + '; '.join(notes)), s_before, s_after


def _warm_row(workers, key, pts, hv, args):
    """Load one row into both workers and run it once on each, untimed; return its repeats."""
    wire = {'points': to_wire(pts), 'hull': to_wire(hv)}
    answers = {w.label: {'solver': [], 'plan': []} for w in workers}
    cost = 0.0
    for w in workers:
        w.call(op='load', key=key, **wire)
    for w in workers:
        for what in ('solver', 'plan'):
            reply = w.call(op='run', key=key, what=what)
            answers[w.label][what].append(reply['answer'])
            cost += reply['ms'] / 1e3
    repeats = int(min(args.max_repeats, max(args.min_repeats, args.budget / max(cost, 1e-6))))
    return repeats, answers


def _time_row(workers, key, repeats, times, answers):
    """Run *repeats* timed rounds of one row, both trees alternating, into *times*."""
    for _ in range(repeats):
        done = len(times[workers[0].label, 'solver'])
        order = workers if done % 2 == 0 else workers[::-1]
        for what in ('solver', 'plan'):
            for w in order:
                reply = w.call(op='run', key=key, what=what)
                times[w.label, what].append(reply['ms'])
                answers[w.label][what].append(reply['answer'])


def _cpu():
    try:
        with open('/proc/cpuinfo', encoding='utf-8') as stream:
            for line in stream:
                if line.startswith('model name'):
                    return line.split(':', 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _load_text(load):
    return ' / '.join(f'{x:.2f}' for x in load)


def _tree_text(info, tree):
    text = (f'commit {git_describe(tree)}, `{info["layout"]}`, Python {info["python"]}, '
            f'numpy {info["numpy"]}, {info["threads"]} solver threads')
    if info['numba'] is not None:
        text += f', numba {info["numba"]}'
    return text


def _warm_text(info):
    if info['warm_up_ms'] is None:
        return 'none (no numba)'
    what = ('loaded the cache' if info['numba_index_files'] else
            'compiled: no cache was present')
    return (f'{info["warm_up_ms"]:.0f} ms (`warm_up()` in the worker, before any row and '
            f'untimed by them; {info["numba_index_files"]} numba cache index files were '
            f'present, so it {what})')


def _parse():
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--before-python', required=True,
                        help="interpreter of the before tree's venv")
    parser.add_argument('--after-python', default=str(ROOT / '.venv' / 'bin' / 'python'),
                        help="interpreter of the after tree's venv (default: this tree's)")
    parser.add_argument('--out', default=str(ROOT / 'docs' / 'bench_before_after.md'))
    parser.add_argument('--budget', type=float, default=6.0,
                        help='timed seconds per row, about, that set its repeats')
    parser.add_argument('--min-repeats', type=int, default=10)
    parser.add_argument('--max-repeats', type=int, default=41)
    parser.add_argument('--passes', type=int, default=5,
                        help="passes through all rows that share out each row's repeats")
    parser.add_argument('--all-classes', action='store_true',
                        help='every shape class of size 1e3, not only a few')
    parser.add_argument('--quick', action='store_true', help='3 to 7 repeats, a smoke test')
    args = parser.parse_args()
    if args.quick:
        args.budget, args.min_repeats, args.max_repeats, args.passes = 0.5, 3, 7, 1
    return args


def main():
    """Run both workers over every row; print the table and write it to --out."""
    args = _parse()
    started = datetime.datetime.now().astimezone()
    load_before = os.getloadavg()
    busy, own = machine_cpu_s(), own_cpu_s()
    # The numba side first: its warm-up (cache load, or compile) happens while nothing runs.
    workers = [Worker('before', args.before_python)]
    workers.append(Worker('after', args.after_python))
    rows = []
    try:
        for key, (group, name, pts) in enumerate(_rows(args.all_classes)):
            hv = pts[ConvexHull(pts).vertices]
            repeats, answers = _warm_row(workers, key, pts, hv, args)
            times = {(w.label, what): [] for w in workers for what in ('solver', 'plan')}
            rows.append((group, name, len(pts), len(hv), repeats, times, answers))
        # The repeats of each row are spread over several passes through all rows, so that a
        # burst of other work on the machine falls on many rows a little, not on one.
        for p in range(args.passes):
            for key, (_, name, _, _, repeats, times, answers) in enumerate(rows):
                share = repeats * (p + 1) // args.passes - repeats * p // args.passes
                _time_row(workers, key, share, times, answers)
            print(f'pass {p + 1} of {args.passes} done', file=sys.stderr, flush=True)
    finally:
        for w in workers:
            w.close()
    busy = machine_cpu_s() - busy
    busy -= own_cpu_s() - own
    results = []
    for group, name, n, h, repeats, times, answers in rows:
        medians = {k: statistics.median(v) for k, v in times.items()}
        for what in ('solver', 'plan'):       # repeat by repeat: the same moment's pair
            medians['ratio', what] = statistics.median(
                a / b for a, b in zip(times['after', what], times['before', what]))
        same, s_before, s_after = _verdict(answers)
        results.append((group, name, n, h, medians, repeats, same, s_before, s_after))
    load_after = os.getloadavg()
    finished = datetime.datetime.now().astimezone()
    elapsed = (finished - started).total_seconds()
    loads = (_load_text(load_before), _load_text(load_after), busy / elapsed)
    text = _report(args, workers, results, started, finished, loads)
    print(text)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text)
    print(f'wrote {out}', file=sys.stderr)


def _report(args, workers, results, started, finished, loads):
    before, after = (w.info for w in workers)
    over = []
    table = ['| row | n | hull vertices | search (before / after) | before solver ms | '
             'after solver ms | ratio | before plan ms | after plan ms | ratio | '
             'same answer | repeats |',
             '|---|---|---|---|---|---|---|---|---|---|---|---|']
    groups = {'mesh': 'meshes (`../shared/meshes`)', 'random': 'random (bench_spatial seeds)',
              'class': 'held-out classes (`core/solids.py`, 1e3 points)'}
    shown = None
    for group, name, n, h, med, repeats, same, s_before, s_after in results:
        if group != shown:
            table.append(f'| *{groups[group]}* | | | | | | | | | | | |')
            shown = group
        cells = []
        for what in ('solver', 'plan'):
            b, a = med['before', what], med['after', what]
            ratio = med['ratio', what]
            mark = f'**{ratio:.2f}**' if ratio > TARGET else f'{ratio:.2f}'
            if ratio > TARGET:
                over.append(f'{name} {what}: {b:.2f} -> {a:.2f} ms (ratio {ratio:.2f})')
            cells.append(f'{b:.2f} | {a:.2f} | {mark}')
        search = s_before if s_before == s_after else f'{s_before} / {s_after}'
        table.append(f'| {name} | {n} | {h} | {search} | {cells[0]} | {cells[1]} | {same} | '
                     f'{repeats} |')
    mesh_note = ('' if MESH_DIR.is_dir() else
                 ' (`../shared/meshes` is absent here: no mesh rows)')
    lines = [
        '# 3-D solver and plan: before (numba) and after (Cython), side by side',
        '',
        f'Generated by `benchmarks/bench_before_after.py{" --quick" if args.quick else ""}` '
        f'on {started:%Y-%m-%d %H:%M %Z} (took {(finished - started).total_seconds():.0f} s).',
        '',
        f'- Machine: {platform.node()}, {_cpu()}, {os.cpu_count()} logical cores, '
        f'{platform.system()} {platform.release()}.',
        f'- Load average (1 / 5 / 15 min): {loads[0]} before the run, {loads[1]} after; '
        f'other processes kept {loads[2]:.2f} of the {os.cpu_count()} cores busy on average '
        "during it (/proc/stat less this benchmark's own CPU time).",
        f'- Before: {_tree_text(before, Path(before["package"]).parent)}.  Kernel warm-up: '
        f'{_warm_text(before)}.',
        f'- After: {_tree_text(after, Path(after["package"]).parent)}.  Kernel warm-up: none '
        '(compiled when the package was built).',
        '- solver = `max_circumscribing_prism(hull vertices, distinct=True, '
        'spare_bytes=input bytes)` as in bench_spatial.py; plan = `plan_grasp(points, '
        "fingers=3)`.  Medians in ms over the repeats (set by each row's cost, spread over "
        f'{args.passes} passes through all rows), warm: each row ran once per tree, untimed, '
        "first.  The two trees' calls alternate, in alternating order, one process "
        'computing at a time.',
        '- ratio = the median over the repeats of after / before within a repeat (the two '
        "calls run back to back, so a drift of the machine's speed between repeats cancels; "
        'close to the ratio of the medians, not always equal to it); target: at most '
        f'{TARGET:.2f} on every row.  Same answer: '
        f'the outer sides of solver and plan agree to {SAME_REL:g} relative, and the same '
        'search finished.',
        f"- Rows{mesh_note}: bench_spatial.py's meshes and random sets up to 1e5 points "
        '(`default_rng(0)`, the same draws); the held-out classes are generated shapes '
        "that are not among bench_spatial.py's rows.",
        '',
        f'Rows over {TARGET:.2f}: ' + ('; '.join(over) if over else 'none') + '.',
        '',
    ]
    return '\n'.join(lines + table) + '\n'


if __name__ == '__main__':
    main()
