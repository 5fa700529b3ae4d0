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
Cold start: a new process's first 3-D plan, and the node's start from a fresh install space.

Run ``.venv/bin/python benchmarks/bench_cold_start.py [--out docs/bench_cold_start.md]
[--before-python PY] [--runs 10] [--starts 5] [--workspace DIR] [--skip-node]``.  Prints
the Markdown tables and writes them to ``--out``.

(a) First plan.  New processes of this venv's Python, started one at a time and in
alternation, round by round: one imports numpy, trimesh and the package, loads the stanford
bunny with trimesh and plans it in 3-D; the reference imports numpy, scipy and trimesh,
loads the same mesh the same way and computes ``scipy.spatial.ConvexHull`` of its vertices
alone.  Each is timed from ``Popen`` to exit (everything), and to its result (stamps of the
system-wide monotonic clock from the child).  Target: first plan at most 2x the hull.  The
before tree's venv (numba, loading its on-disk cache) runs the same plan for comparison.

(b) Node start.  ``colcon build`` of a copy of the package (what a fresh clone holds: no
Cython output, no caches) in a new workspace, then the installed ``grasp_planner`` started
with that install space's environment; an rclpy probe in this process measures, from
``Popen``, when it sees the ``grasp_contacts`` publisher, the ``object_mesh`` subscriber and
the ``~/plan`` service.  Target: all three within 3 s.  The venvs' own ``grasp_planner``
(this tree's and the before tree's) are started the same way, in alternation, for
comparison.

Every child gets the environment a shell would give it (:func:`_bench_rows.fresh_env`): the
ROS wheels' bootstrap ``.pth`` then re-executes each new Python process once, which both
sides of every comparison pay alike.
"""

import argparse
import datetime
import json
import os
from pathlib import Path
import platform
import re
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import time

from _bench_rows import fresh_env, git_describe, machine_cpu_s, own_cpu_s

ROOT = Path(__file__).resolve().parents[1]
BUNNY = ROOT.parent / 'shared' / 'meshes' / 'stanford-bunny.obj'
BEFORE_PYTHON = ROOT.parent / 'before' / '.venv' / 'bin' / 'python'
PKG = 'grasp_planner_ros'
#: What a colcon build of the package needs from the source tree (test_colcon_build.py).
SOURCES = ['package.xml', 'setup.py', 'setup.cfg', 'resource', PKG, 'config', 'launch',
           'LICENSE']
#: Left out of the copy: build products and caches a fresh clone does not have.
NOT_COPIED = ('__pycache__', '*.egg-info', '*.so', '*.c', '*.html')
#: Targets: first plan / hull, and seconds from Popen to the node's interface.
PLAN_TARGET = 2.0
NODE_TARGET_S = 3.0
#: The plans of both trees agree to this relative difference in outer side.
SAME_REL = 1e-12
#: Generous waits (a loaded machine): one child process, one colcon build, one node start,
#: one node exit after SIGINT.
CHILD_TIMEOUT_S = 300.0
BUILD_TIMEOUT_S = 900.0
NODE_TIMEOUT_S = 60.0
EXIT_TIMEOUT_S = 30.0
#: Poll period of the probe's graph queries.
POLL_S = 0.002
#: What the probe waits for.
ENDPOINTS = ('grasp_contacts publisher', 'object_mesh subscriber', '~/plan service')
#: The node's first log line (rcutils' default format, wall-clock stamp), written while it is
#: constructed: when the process got that far, whatever discovery then takes.
LOG_LINE = re.compile(r'\[INFO\] \[(\d+\.\d+)\] \[[^\]]*\]: default parameters from')

# The children: each prints the monotonic clock (system-wide on Linux, so comparable with
# this process's) at its start, after imports, after loading the mesh, at its result.
_STAMP = 'import time\nt = [time.monotonic()]\n'
_LOAD = ('t.append(time.monotonic())\n'
         "pts = np.asarray(trimesh.load(sys.argv[1], force='mesh').vertices, "
         'dtype=np.float64)\n'
         't.append(time.monotonic())\n')
_PRINT = ('t.append(time.monotonic())\nimport json\n'
          'print(json.dumps({"t": t, "answer": answer}))\n')
PLAN_CHILD = (_STAMP + 'import sys\nimport numpy as np\nimport trimesh\n'
              'from grasp_planner_ros import plan_grasp\n' + _LOAD
              + 'answer = plan_grasp(pts, fingers=3).outer_side\n' + _PRINT)
HULL_CHILD = (_STAMP + 'import sys\nimport numpy as np\nimport scipy.spatial\nimport trimesh\n'
              + _LOAD + 'answer = len(scipy.spatial.ConvexHull(pts).vertices)\n' + _PRINT)
EMPTY_CHILD = _STAMP + 'answer = None\n' + _PRINT


def _median(values):
    return statistics.median(values) if values else float('nan')


def _run_child(python, code, env):
    """Run one child; return (stamps relative to Popen, s; Popen to exit, s; answer)."""
    cwd = tempfile.gettempdir()               # not a checkout: `-c` imports from the cwd
    start = time.monotonic()
    proc = subprocess.run([str(python), '-c', code, str(BUNNY)], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=CHILD_TIMEOUT_S)
    total = time.monotonic() - start
    if proc.returncode != 0:
        raise RuntimeError(f'child of {python} failed:\n{proc.stderr}')
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    return [s - start for s in out['t']], total, out['answer']


def first_plan(args):
    """Part (a): return (rows, notes); each row is (label, {phase: median s}, runs)."""
    python = Path(args.python)
    variants = [('hull alone: numpy + scipy + trimesh, load, `ConvexHull`', python,
                 HULL_CHILD, fresh_env()),
                ('after: first `plan_grasp` (imports, load, plan)', python, PLAN_CHILD,
                 fresh_env())]
    before = Path(args.before_python) if args.before_python else None
    if before is not None and before.exists():
        variants.append(('before (numba cache warm): first `plan_grasp`', before, PLAN_CHILD,
                         fresh_env()))
    variants += [('reference: empty Python (with the bootstrap re-exec)', python,
                  EMPTY_CHILD, fresh_env()),
                 ('reference: empty Python (bootstrap already done)', python, EMPTY_CHILD,
                  dict(os.environ))]
    for _, py, code, env in variants:          # untimed: files into the page cache
        _run_child(py, code, env)
    samples = {v[0]: [] for v in variants}
    answers = {v[0]: set() for v in variants}
    for i in range(args.runs):
        k = i % len(variants)
        for label, py, code, env in variants[k:] + variants[:k]:
            stamps, total, answer = _run_child(py, code, env)
            samples[label].append((stamps, total))
            answers[label].add(answer)
            print(f'{label}: {total:.3f} s', file=sys.stderr, flush=True)
    rows = []
    for label, _, _, _ in variants:
        runs = samples[label]
        phases = {'up': _median([s[0] for s, _ in runs]), 'exit': _median([t for _, t in runs]),
                  'result': _median([s[-1] for s, _ in runs])}
        if len(runs[0][0]) == 4:            # start, imported, loaded, result
            phases['imports'] = _median([s[1] - s[0] for s, _ in runs])
            phases['load'] = _median([s[2] - s[1] for s, _ in runs])
            phases['compute'] = _median([s[3] - s[2] for s, _ in runs])
        rows.append((label, phases, len(runs)))
    sides = [x for label, a in answers.items() if 'plan_grasp' in label for x in a]
    notes = []
    if max(sides) - min(sides) > SAME_REL * max(sides):
        notes.append(f'the plans disagree: outer sides {sorted(sides)}')
    return rows, notes


def _copy_sources(ws):
    src = ws / 'src' / PKG
    shutil.rmtree(src, ignore_errors=True)
    src.mkdir(parents=True)
    for name in SOURCES:
        path = ROOT / name
        if path.is_dir():
            shutil.copytree(path, src / name, ignore=shutil.ignore_patterns(*NOT_COPIED))
        elif path.exists():
            shutil.copy2(path, src / name)


def _build(ws, python):
    """Build the package with colcon into *ws*; return the seconds it took."""
    colcon = shutil.which('colcon', path=str(Path(python).parent))
    if colcon is None:
        raise RuntimeError(f'colcon is not installed beside {python}')
    _copy_sources(ws)
    env = fresh_env()
    env['PATH'] = str(Path(python).parent) + os.pathsep + env.get('PATH', '')
    start = time.monotonic()
    build = subprocess.run([colcon, 'build', '--base-paths', 'src', '--event-handlers',
                            'console_direct-'], cwd=ws, env=env, capture_output=True,
                           text=True, timeout=BUILD_TIMEOUT_S)
    if build.returncode != 0:
        raise RuntimeError('colcon build failed:\n' + build.stdout + build.stderr)
    return time.monotonic() - start


def _sourced_env(ws):
    """Return the environment after ``source install/setup.bash`` (a fresh shell's)."""
    proc = subprocess.run(['bash', '-c', f'source {ws}/install/setup.bash && env -0'],
                          env=fresh_env(), capture_output=True, timeout=CHILD_TIMEOUT_S)
    if proc.returncode != 0:
        raise RuntimeError('sourcing the install space failed:\n' + proc.stderr.decode())
    pairs = (item.split('=', 1) for item in proc.stdout.decode().split('\0') if '=' in item)
    return dict(pairs)


def _imported_from(python, env):
    proc = subprocess.run([str(python), '-c', 'import grasp_planner_ros as p; print(p.__file__)'],
                          cwd=tempfile.gettempdir(), env=env, capture_output=True, text=True,
                          timeout=CHILD_TIMEOUT_S)
    return proc.stdout.strip()


def _logged(log_path, wall_start):
    """Return seconds from *wall_start* to the node's first log line, or None."""
    found = LOG_LINE.search(Path(log_path).read_text(errors='replace'))
    return None if found is None else float(found.group(1)) - wall_start


def _start_node(node, exe, env, namespace, log):
    """Start one node; return ({endpoint: seconds from Popen} of those seen, wall start)."""
    from std_srvs.srv import Trigger
    client = node.create_client(Trigger, f'{namespace}/grasp_planner/plan')
    checks = dict(zip(ENDPOINTS, (
        lambda: node.count_publishers(f'{namespace}/grasp_contacts') > 0,
        lambda: node.count_subscribers(f'{namespace}/object_mesh') > 0,
        client.service_is_ready)))
    seen = {}
    wall = time.time()
    start = time.monotonic()
    proc = subprocess.Popen([str(exe), '--ros-args', '-r', f'__ns:={namespace}'], env=env,
                            cwd=tempfile.gettempdir(), stdout=log, stderr=subprocess.STDOUT)
    try:
        while len(seen) < len(checks) and time.monotonic() - start < NODE_TIMEOUT_S:
            for name, check in checks.items():
                if name not in seen and check():
                    seen[name] = time.monotonic() - start
            if proc.poll() is not None:
                break
            time.sleep(POLL_S)
    finally:
        node.destroy_client(client)
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
        try:
            proc.wait(EXIT_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    return seen, wall


def node_start(args):
    """Part (b): return (rows, facts, notes); each row is (label, [start dicts])."""
    import rclpy
    from rclpy.node import Node

    python = Path(args.python)
    facts, notes = [], []
    keep = args.workspace is not None
    ws = Path(args.workspace) if keep else Path(tempfile.mkdtemp(prefix='cold_start_ws_'))
    try:
        if keep and (ws / 'install' / PKG).is_dir():
            facts.append('install space reused from an earlier build (`--workspace`): the '
                         'first start is not from a fresh one')
        else:
            seconds = _build(ws, python)
            facts.append(f'`colcon build` of a fresh copy (no Cython output, no caches): '
                         f'{seconds:.0f} s')
        start = time.monotonic()
        ws_env = _sourced_env(ws)
        facts.append(f'`source install/setup.bash`: {1e3 * (time.monotonic() - start):.0f} ms '
                     '(once, before the starts; not counted in them)')
        where = _imported_from(python, ws_env)
        inside = where.startswith(str(ws / 'install'))
        pyc = sum(1 for _ in (ws / 'install').rglob('*.pyc'))
        if os.environ.get('PYTHONDONTWRITEBYTECODE'):
            facts.append(f'this environment sets PYTHONDONTWRITEBYTECODE: the install space '
                         f"holds {pyc} .pyc files, so every start compiles the package's "
                         'modules from source')
        facts.append('with that environment the package imports from the install space'
                     if inside else f'with that environment the package imports from {where}'
                     ' (not the install space)')
        exe = ws / 'install' / PKG / 'lib' / PKG / 'grasp_planner'
        variants = [('after: colcon install space', exe, ws_env),
                    ("after: this venv's `grasp_planner` (editable install)",
                     python.parent / 'grasp_planner', fresh_env())]
        before = Path(args.before_python) if args.before_python else None
        if before is not None and (before.parent / 'grasp_planner').exists():
            variants.append(("before: its venv's `grasp_planner` (editable, numba cache warm)",
                             before.parent / 'grasp_planner', fresh_env()))
        context = rclpy.Context()
        rclpy.init(context=context)
        probe = Node('cold_start_probe', context=context)
        samples = {v[0]: [] for v in variants}
        log_dir = Path(tempfile.mkdtemp(prefix='cold_start_logs_'))
        try:
            for i in range(args.starts):
                k = i % len(variants)
                for j, (label, exe_path, env) in enumerate(variants[k:] + variants[:k]):
                    log_path = log_dir / f'{i}_{j}.log'
                    with open(log_path, 'w', encoding='utf-8') as log:
                        seen, wall = _start_node(probe, exe_path, env,
                                                 f'/cold{os.getpid()}_{i}_{j}', log)
                    logged = _logged(log_path, wall)
                    if logged is not None:
                        seen['logged'] = logged
                    samples[label].append(seen)
                    if not all(e in seen for e in ENDPOINTS):
                        tail = log_path.read_text(errors='replace')[-600:]
                        notes.append(f'{label}, start {i + 1}: saw only {sorted(seen)} within '
                                     f'{NODE_TIMEOUT_S:.0f} s; its output ends: {tail!r}')
                    print(f'{label}: {max(seen.values(), default=float("nan")):.3f} s',
                          file=sys.stderr, flush=True)
        finally:
            probe.destroy_node()
            rclpy.try_shutdown(context=context)
            shutil.rmtree(log_dir, ignore_errors=True)
        return [(label, samples[label]) for label, _, _ in variants], facts, notes
    finally:
        if not keep:
            shutil.rmtree(ws, ignore_errors=True)


def _ms(seconds):
    return f'{1e3 * seconds:.0f}'


def _report(args, plan_rows, plan_notes, node_part, started, loads):
    lines = [
        '# Cold start',
        '',
        f'Generated by `benchmarks/bench_cold_start.py` on {started:%Y-%m-%d %H:%M %Z} at '
        f'commit {git_describe(ROOT)}: {platform.node()}, {os.cpu_count()} logical cores, '
        f'{platform.system()} '
        f'{platform.release()}, Python {platform.python_version()}; load average (1 / 5 / 15 '
        f'min) {loads[0]} before, {loads[1]} after; other processes kept {loads[2]:.2f} '
        f'of the {os.cpu_count()} cores busy on average during the run (/proc/stat less this '
        "benchmark's own CPU time and its children's).",
        '',
        '## First 3-D plan in a new process',
        '',
        f'The stanford bunny (`../shared/meshes/stanford-bunny.obj`), loaded with '
        "`trimesh.load(path, force='mesh')` in every child.  Medians over "
        f'{args.runs} runs of each child, run one at a time and in alternation (after one '
        'untimed run of each, so every file is in the page cache).  Times in ms from '
        "`Popen`: *up* = the child's first statement (interpreter, site, the ROS wheels' "
        'bootstrap re-exec), *result* = its answer computed, *exit* = the process gone '
        "(everything); imports, load and compute are the child's own phases.  Every child "
        "of this venv re-executes itself once at start (the ROS wheels' bootstrap `.pth`, "
        'about the difference of the two reference rows); it hits both sides alike.',
        '',
        '| process | runs | up | imports | mesh load | compute | result | exit | '
        'exit / hull | result / hull |',
        '|---|---|---|---|---|---|---|---|---|---|',
    ]
    hull = plan_rows[0][1]
    verdicts = []
    for label, ph, runs in plan_rows:
        phases = ('up', 'imports', 'load', 'compute', 'result', 'exit')
        cells = [_ms(ph[k]) if k in ph else '' for k in phases]
        ratio_exit, ratio_result = ph['exit'] / hull['exit'], ph['result'] / hull['result']
        lines.append(f'| {label} | {runs} | ' + ' | '.join(cells)
                     + f' | {ratio_exit:.2f} | {ratio_result:.2f} |')
        if label.startswith('after'):
            verdicts.append(f'first plan / hull = {ratio_exit:.2f} (Popen to exit), '
                            f'{ratio_result:.2f} (Popen to result): target at most '
                            f'{PLAN_TARGET:g}, ' + ('met' if max(ratio_exit, ratio_result)
                                                    <= PLAN_TARGET else 'MISSED'))
    lines += [''] + [f'- {v}.' for v in verdicts] + [f'- Note: {n}.' for n in plan_notes]
    if node_part is None:
        lines += ['', '## Node start', '', 'Not run (`--skip-node`).']
        return '\n'.join(lines) + '\n'
    node_rows, facts, notes = node_part
    lines += [
        '',
        '## Node start from a fresh colcon install space',
        '',
        'Seconds from `Popen` of the node until an rclpy probe in the benchmark process sees '
        'its `grasp_contacts` publisher, `object_mesh` subscriber and `~/plan` service '
        f'(own `ROS_DOMAIN_ID`, localhost discovery, a new namespace each start, graph '
        f'polled every {1e3 * POLL_S:g} ms).  {args.starts} starts of each node, in '
        'alternation; the first start of the install-space node is its first ever.  '
        "*logged* = the stamp of the node's first log line, written while it is constructed "
        '(in the before tree just before its numba warm-up, in the after tree a few ms '
        'before its interfaces): how long the process itself took, before discovery.  '
        f'Target: all three seen within {NODE_TARGET_S:g} s.',
        '',
    ] + [f'- {f}.' for f in facts] + [
        '',
        '| node | starts | first start | median | max | logged (median) | '
        + ' | '.join(f'{e} (median)' for e in ENDPOINTS) + ' | each start: all seen (logged) '
        '| target |',
        '|---|---|---|---|---|---|---|---|---|---|---|',
    ]
    for label, starts in node_rows:
        full = [max(s[e] for e in ENDPOINTS) if all(e in s for e in ENDPOINTS)
                else float('inf') for s in starts]
        per = [_median([s[e] for s in starts if e in s]) for e in ('logged',) + ENDPOINTS]
        over = sum(t > NODE_TARGET_S for t in full)
        verdict = (f'median {"met" if _median(full) <= NODE_TARGET_S else "MISSED"}, '
                   f'{over} of {len(full)} starts over')
        each = ', '.join(f'{t:.2f} ({s["logged"]:.2f})' if 'logged' in s else f'{t:.2f}'
                         for t, s in zip(full, starts))
        lines.append(f'| {label} | {len(starts)} | {full[0]:.2f} | {_median(full):.2f} | '
                     f'{max(full):.2f} | ' + ' | '.join(f'{p:.2f}' for p in per)
                     + f' | {each} | {verdict} |')
    lines += [''] + [f'- Note: {n}.' for n in notes] if notes else []
    return '\n'.join(lines) + '\n'


def _parse():
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--out', default=str(ROOT / 'docs' / 'bench_cold_start.md'))
    parser.add_argument('--python', default=str(ROOT / '.venv' / 'bin' / 'python'),
                        help="this tree's venv interpreter (default: .venv/bin/python)")
    parser.add_argument('--before-python',
                        default=str(BEFORE_PYTHON) if BEFORE_PYTHON.exists() else None,
                        help="the before tree's venv interpreter (default: ../before/.venv, "
                        'if present; none: no before rows)')
    parser.add_argument('--runs', type=int, default=10, help='runs of each first-plan child')
    parser.add_argument('--starts', type=int, default=5, help='starts of each node')
    parser.add_argument('--workspace', default=None,
                        help='build into (or reuse the install space of) this workspace and '
                        'keep it; default: a new temporary one, removed after')
    parser.add_argument('--skip-node', action='store_true', help='part (a) only')
    return parser.parse_args()


def main():
    """Run both parts; print the tables and write them to --out."""
    args = _parse()
    if not BUNNY.is_file():
        print(f'skipped: {BUNNY.name} is not in ../shared/meshes', file=sys.stderr)
        return 0
    # Isolation before rclpy is initialised (here or in a child): our own domain, localhost.
    os.environ['ROS_DOMAIN_ID'] = str(os.getpid() % 90 + 10)
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    started = datetime.datetime.now().astimezone()
    load = ' / '.join(f'{x:.2f}' for x in os.getloadavg())
    busy, own, wall = machine_cpu_s(), own_cpu_s(), time.monotonic()
    plan_rows, plan_notes = first_plan(args)
    node_part = None if args.skip_node else node_start(args)
    other = (machine_cpu_s() - busy - (own_cpu_s() - own)) / (time.monotonic() - wall)
    loads = (load, ' / '.join(f'{x:.2f}' for x in os.getloadavg()), other)
    text = _report(args, plan_rows, plan_notes, node_part, started, loads)
    print(text)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text)
    print(f'wrote {out}', file=sys.stderr)
    return 0


if __name__ == '__main__':
    sys.exit(main())
