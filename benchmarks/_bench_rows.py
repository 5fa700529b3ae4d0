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
Worker of ``bench_before_after.py``: times one tree's 3-D solver and planner on request.

``bench_before_after.py`` starts ``<tree's python> benchmarks/_bench_rows.py``, one
long-lived process per tree, and drives it over a pipe.  The worker imports whichever
``grasp_planner_ros`` its interpreter has: the layout after issue 12
(``grasp_planner_ros.core.prism.solver``) or the one before (``grasp_planner_ros.spatial``,
numba, which is warmed up here, untimed by the rows, and its time reported).  Requests and
replies are pickled plain Python values, one per message (arrays travel as bytes, so the
trees' numpy versions need not match).  Each call is timed here, around the call alone, so
the pipe costs nothing that is measured.

The module also holds :func:`fresh_env`, :func:`machine_cpu_s` and :func:`own_cpu_s`, shared
with ``bench_cold_start.py``, and the columns of section 5.1's inscribed prism shared by
``bench_spatial.py`` and ``bench_classes.py`` (:func:`inscribed_cells`: the plan's time and
gap, and the brute-force oracle of ``test/prism_inscribed_oracles.py`` run or estimated).
"""

import importlib
import os
from pathlib import Path
import pickle
import platform
import resource
import statistics
import struct
import subprocess
import sys
import time
import traceback

import numpy as np

#: Environment variable the ros-wheels bootstrap ``.pth`` sets once it has re-executed.
BOOTSTRAP_FLAG = '_ROS_WHEELS_BOOTSTRAP_COMPLETE'
_HEADER = struct.Struct('<Q')


def send(stream, value):
    """Write one length-prefixed pickled message to a binary *stream* and flush it."""
    data = pickle.dumps(value, protocol=4)
    stream.write(_HEADER.pack(len(data)) + data)
    stream.flush()


def receive(stream):
    """Read one message written by :func:`send`; raise EOFError if the stream ended."""
    head = stream.read(_HEADER.size)
    if len(head) < _HEADER.size:
        raise EOFError('worker pipe closed')
    (size,) = _HEADER.unpack(head)
    data = stream.read(size)
    if len(data) < size:
        raise EOFError('worker pipe closed mid-message')
    return pickle.loads(data)


def to_wire(array):
    """Return a (n, 3) float64 array as (rows, bytes) for :func:`send`."""
    array = np.ascontiguousarray(array, dtype=np.float64)
    return len(array), array.tobytes()


def from_wire(wire):
    """Return the (n, 3) float64 array of a :func:`to_wire` pair (a private writable copy)."""
    rows, data = wire
    return np.frombuffer(data, dtype=np.float64).reshape(rows, 3).copy()


def interleaved_ms(fns, repeats):
    """Return the median ms of each function, timed in alternation (same machine load)."""
    times = [[] for _ in fns]
    for _ in range(repeats):
        for fn, out in zip(fns, times):
            t = time.perf_counter()
            fn()
            out.append(1e3 * (time.perf_counter() - t))
    return [statistics.median(t) for t in times]


def machine_text():
    """Return 'CPU model, N usable cores, Python X.Y.Z' for a benchmark's header line."""
    cpu = platform.processor() or platform.machine()
    try:
        with open('/proc/cpuinfo', encoding='utf-8') as stream:
            names = [ln.split(':', 1)[1].strip() for ln in stream if ln.startswith('model name')]
        cpu = names[0] if names else cpu
    except OSError:
        pass
    cores = len(os.sched_getaffinity(0)) if hasattr(os, 'sched_getaffinity') else os.cpu_count()
    return f'{cpu}, {cores} usable cores, Python {platform.python_version()}'


def load_text():
    """Return the 1-minute load average as text ('unknown' where there is none)."""
    return f'{os.getloadavg()[0]:.2f}' if hasattr(os, 'getloadavg') else 'unknown'


def git_describe(tree):
    """Return ``git describe --always --dirty`` of *tree*, or 'unknown'."""
    try:
        out = subprocess.run(['git', '-C', str(tree), 'describe', '--always', '--dirty',
                              '--abbrev=7'], capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.TimeoutExpired):
        return 'unknown'
    return out.stdout.strip() or 'unknown'


def fresh_env(base=None):
    """
    Return a copy of *base* (default os.environ) as a shell would give a new process.

    A Python of a venv with the ROS 2 wheels re-executes itself once, with
    ``LD_LIBRARY_PATH`` extended and ``BOOTSTRAP_FLAG`` set; its children inherit both and
    skip that step.  This removes the flag and the library directories the bootstrap of
    *this* interpreter added, so a child (of any venv) pays its own bootstrap like a process
    started from a shell, and never borrows this venv's libraries.
    """
    env = dict(os.environ if base is None else base)
    if env.pop(BOOTSTRAP_FLAG, None) is None:
        return env
    site = Path(sys.prefix) / 'lib' / f'python{sys.version_info[0]}.{sys.version_info[1]}'
    added = {os.path.join(sys.prefix, 'lib')}
    added.update(str(p.resolve()) for p in (site / 'site-packages').glob('ros_*.libs'))
    kept = [p for p in env.get('LD_LIBRARY_PATH', '').split(os.pathsep) if p and p not in added]
    if kept:
        env['LD_LIBRARY_PATH'] = os.pathsep.join(kept)
    else:
        env.pop('LD_LIBRARY_PATH', None)
    return env


def machine_cpu_s():
    """Return the CPU seconds all cores of the machine have been busy since boot (/proc/stat)."""
    with open('/proc/stat', encoding='ascii') as stream:
        ticks = [int(x) for x in stream.readline().split()[1:9]]
    idle = ticks[3] + ticks[4]                 # idle, iowait
    return (sum(ticks) - idle) / os.sysconf('SC_CLK_TCK')


def own_cpu_s():
    """Return the CPU seconds of this process and of its children that have been waited for."""
    used = 0.0
    for who in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN):
        usage = resource.getrusage(who)
        used += usage.ru_utime + usage.ru_stime
    return used


# ---------------------------------------------------------------------------------------------
# Section 5.1's inscribed prism: the plan's timing and the brute-force oracle's, shared by
# bench_spatial.py and bench_classes.py.

#: The inscribed plan is repeated (median of INSCRIBED_REPEATS) only when one call is faster.
INSCRIBED_REPEAT_S = 4.0
INSCRIBED_REPEATS = 3
#: The oracle (test/prism_inscribed_oracles.py) runs in full only below this estimate
#: (the default; a script may pass its own)...
ORACLE_RUN_S = 40.0
#: ... else at this coarse resolution (directions, heights, polish, evaluations), if that
#: fits under that; else it is not run and only its estimated time is reported.
ORACLE_COARSE = (30, 6, 1, 100)
#: The oracle's default resolution (its signature's defaults).
ORACLE_FULL = (200, 12, 3, 800)
#: Normals of the oracle's fan whose crossings and sections feed the time estimate.
_ESTIMATE_NORMALS = 20
_SECTION_NORMALS = 4
_ORACLE = {}


def commit_text(tree):
    """Return '<short commit>' of *tree*, plus ' with uncommitted changes' if it has any."""
    env = dict(os.environ, GIT_OPTIONAL_LOCKS='0')
    try:
        commit = subprocess.run(['git', '-C', str(tree), 'rev-parse', '--short', 'HEAD'],
                                capture_output=True, text=True, timeout=30, env=env)
        status = subprocess.run(['git', '-C', str(tree), 'status', '--porcelain'],
                                capture_output=True, text=True, timeout=60, env=env)
    except (OSError, subprocess.SubprocessError):
        return 'unknown commit'
    text = commit.stdout.strip() or 'unknown commit'
    return text + (' with uncommitted changes' if status.stdout.strip() else '')


def inscribed_ms(plan_grasp, pts):
    """
    Time ``plan_grasp(pts, fingers=3, criterion='inscribed')``; return (ms, repeats, result).

    ms is the median of INSCRIBED_REPEATS calls when the first takes under
    INSCRIBED_REPEAT_S, else that one call.
    """
    times, result = [], None
    while True:
        start = time.perf_counter()
        result = plan_grasp(pts, fingers=3, criterion='inscribed')
        times.append(time.perf_counter() - start)
        if len(times) >= INSCRIBED_REPEATS or times[0] >= INSCRIBED_REPEAT_S:
            return 1e3 * statistics.median(times), len(times), result


#: Header of the inscribed columns (INSCRIBED_CELLS of them), for the tables' header rows.
INSCRIBED_HEADER = (' in plan ms | in repeats | in/hull | in gap | oracle ms | oracle/in |'
                    ' in >= oracle | in/oracle - 1 |')
INSCRIBED_CELLS = 8


def inscribed_note(run_s=None):
    """Return the tables' note on the inscribed columns (Markdown lines); see oracle_row."""
    run_s = ORACLE_RUN_S if run_s is None else run_s
    return [
        'Inscribed columns (section 5.1): in plan ms = the whole `plan_grasp(points, fingers=3,',
        "criterion='inscribed')`, the median of 3 calls, or of 1 when the first took over",
        f'{INSCRIBED_REPEAT_S:g} s (in repeats says which); in/hull = in plan ms / ConvexHull ms;',
        'in gap = upper_bound / inscribed_side - 1, the certified relative gap (the branch and',
        'bound stops at 1e-3 or at its 1200 cells); oracle ms = the brute-force oracle',
        '`prism_inscribed_oracle(hull vertices)` of `test/prism_inscribed_oracles.py` at its',
        'default resolution (200 plane normals x 12 heights, every facet plane, 3 Nelder-Mead',
        'polishes of at most 800 sections), measured where its estimate is under',
        f'{run_s:g} s; `~` = estimated, not run: every section it cuts priced by a cost',
        'model (seconds per vertex pair, per crossing pair hulled in Python, per polygon',
        'vertex cubed, fitted at the start of the run to timed sections of small sphere hulls,',
        'within 0.6x to 1.5x of them there, and some 25 % low on timed sections of the cow,',
        'beetle, spot and teapot hulls; on the Gaussian blobs the whole estimate was 1.3x to',
        '1.7x the measured run; on the largest hull, 1e5 vertices, two runs differed by 3x)',
        f'with the crossings counted exactly on {_ESTIMATE_NORMALS} of its normals x all its',
        f'heights (polygon sizes on {_SECTION_NORMALS} of them), and the polish priced at the',
        "plan's own plane and its full 800 sections",
        '(an upper-end figure: measured polishes stop at 500 to 600); oracle/in = oracle ms /',
        "in plan ms; in >= oracle = whether the plan's side is at least the oracle's best, up",
        'to the rounding slack REL_INSCRIBED_ROUNDING (1e-10; the oracle, for its part, takes',
        'points within 1e-12 of a plane as on it); "(coarse)" = the oracle too slow in',
        f'full, run at {ORACLE_COARSE[0]} normals x {ORACLE_COARSE[1]} heights, '
        f'{ORACLE_COARSE[2]} polish of {ORACLE_COARSE[3]} sections (a weaker lower bound);',
        '"not run" = even that over the limit; in/oracle - 1 = plan side / oracle side - 1.',
    ]


def inscribed_cells(plan_grasp, pts, hv, hull_ms, oracle=True, run_s=None):
    """
    Return the INSCRIBED_CELLS Markdown cells of one row's inscribed columns.

    *hv* are the hull vertices of *pts* (the oracle's input, centred here); with
    ``oracle=False`` the oracle's four cells are left empty; *run_s* as for oracle_row.
    """
    ms, repeats, res = inscribed_ms(plan_grasp, pts)
    side = float(res.inscribed_side)
    cells = [f'{ms:.0f}', str(repeats), f'{ms / hull_ms:.3g}',
             f'{float(res.upper_bound) / side - 1.0:.1e}']
    if not oracle:
        return cells + [''] * (INSCRIBED_CELLS - len(cells))
    centre = hv.mean(axis=0)
    found = oracle_row(hv - centre, res, centre, run_s)
    text = f'{found["ms"]:.4g}' if not found['estimated'] else f'~{found["ms"]:.2g}'
    cells += [text, ('~' if found['estimated'] else '') + f'{found["ms"] / ms:.2g}']
    if found['side'] is None:
        return cells + ['not run', '']
    rel = side / found['side'] - 1.0
    ok = 'yes' if rel >= -found['slack'] else '**NO**'
    return cells + [ok + (' (coarse)' if found['coarse'] else ''), f'{rel:+.1e}']


def _oracle_module():
    """Import test/prism_inscribed_oracles.py (and the slack) once."""
    if not _ORACLE:
        test_dir = str(Path(__file__).resolve().parents[1] / 'test')
        if test_dir not in sys.path:
            sys.path.insert(0, test_dir)
        _ORACLE['module'] = importlib.import_module('prism_inscribed_oracles')
        try:
            from grasp_planner_ros.core.tolerances import REL_INSCRIBED_ROUNDING as slack
        except ImportError:
            slack = 1e-10
        _ORACLE['slack'] = slack
    return _ORACLE['module']


def oracle_row(vertices, result, offset, run_s=None):
    """
    Run or estimate the oracle on centred hull vertices; compare with the plan's result.

    It runs in full when estimated under *run_s* seconds (default ORACLE_RUN_S), else at
    ORACLE_COARSE when that is, else not at all.

    Returns a dict: ms (measured, or estimated at the full resolution), estimated (bool),
    side (the oracle's best, None when not run), coarse (bool), slack (relative rounding).
    """
    from scipy.spatial import ConvexHull
    oracle = _oracle_module()
    axis = np.asarray(result.prism_axis, dtype=float)
    height = float(((np.asarray(result.contacts) - offset) @ axis).mean())
    hull = ConvexHull(vertices)
    run_s = ORACLE_RUN_S if run_s is None else run_s
    full_s = oracle_estimate_s(vertices, hull, ORACLE_FULL, (axis, height))
    found = {'ms': 1e3 * full_s, 'estimated': True, 'side': None, 'coarse': False,
             'slack': _ORACLE['slack']}
    if full_s <= run_s:
        start = time.perf_counter()
        found['side'] = float(oracle.prism_inscribed_oracle(vertices)[0])
        found.update(ms=1e3 * (time.perf_counter() - start), estimated=False)
    elif oracle_estimate_s(vertices, hull, ORACLE_COARSE, (axis, height)) <= run_s:
        directions, heights, polish, evaluations = ORACLE_COARSE
        found['side'] = float(oracle.prism_inscribed_oracle(
            vertices, directions=directions, heights=heights, polish=polish,
            evaluations=evaluations)[0])
        found['coarse'] = True
    return found


def oracle_estimate_s(vertices, hull, resolution, plane):
    """
    Estimate the oracle's seconds on *vertices* (*hull*: their ConvexHull) at *resolution*.

    Its cost is a sum over the sections it cuts: its grid (directions x heights planes),
    every distinct facet plane, and at most ``polish * (evaluations + 2)`` sections of the
    polish, taken at the plan's own *plane* (axis, height).  A section's seconds follow
    :func:`oracle_cost_model` from its vertex pairs, crossing pairs and polygon vertices;
    crossings are counted exactly on a subset of the grid's normals, polygon vertices on a
    smaller one.
    """
    oracle = _oracle_module()
    directions, heights, polish, evaluations = resolution
    v = np.asarray(vertices, dtype=float)
    m = len(v)
    pairs = m * (m - 1) / 2.0
    coef = oracle_cost_model()
    edges = np.unique(np.sort(np.vstack([hull.simplices[:, [0, 1]], hull.simplices[:, [1, 2]],
                                         hull.simplices[:, [0, 2]]]), axis=1), axis=0)
    fan = oracle._fibonacci_hemisphere(directions)
    pick = np.unique(np.linspace(0, directions - 1, min(directions, _ESTIMATE_NORMALS))
                     .round().astype(int))
    grid = []
    for k, normal in enumerate(fan[pick]):
        h = v @ normal
        for t in np.linspace(h.min(), h.max(), heights + 2)[1:-1]:
            corners = _polygon_vertices(v, edges, h, t) if k % (
                max(1, len(pick) // _SECTION_NORMALS)) == 0 else None
            grid.append((_crossings(h, t), corners))
    sides = np.mean([g[1] for g in grid if g[1] is not None])
    per_grid = np.mean([_section_s(coef, pairs, c, sides) for c, _ in grid])
    facets = len(np.unique(np.round(hull.equations, 9), axis=0))
    axis, height = plane
    h = v @ axis
    per_polish = _section_s(coef, pairs, _crossings(h, height),
                            _polygon_vertices(v, edges, h, height))
    per_facet = _section_s(coef, pairs, 0.0, 3.0)
    return (directions * heights * per_grid + facets * per_facet
            + polish * (evaluations + 2) * per_polish)


def _crossings(h, t):
    """Vertex pairs strictly on opposite sides of the plane x.n = t (h = heights)."""
    return float(np.count_nonzero(h > t)) * float(np.count_nonzero(h < t))


def _polygon_vertices(v, edges, h, t):
    """Vertices of the section polygon (the 2-D hull of the hull edges' crossings)."""
    from scipy.spatial import ConvexHull
    a, b = edges[:, 0], edges[:, 1]
    cross = (h[a] - t) * (h[b] - t) < 0.0
    a, b = a[cross], b[cross]
    lam = ((h[a] - t) / (h[a] - h[b]))[:, None]
    pts = v[a] + lam * (v[b] - v[a])
    if len(pts) < 3:
        return 3.0
    _, vt = np.linalg.svd(pts - pts.mean(axis=0), full_matrices=False)[1:]
    try:
        return float(len(ConvexHull((pts - pts.mean(axis=0)) @ vt[:2].T).vertices))
    except Exception:  # noqa: B902 - a sliver section: count it as a triangle
        return 3.0


def _section_s(coef, pairs, crossings, sides):
    """Seconds of one oracle section by the fitted model (see oracle_cost_model)."""
    return float(coef @ np.array([1.0, pairs, crossings, sides ** 3]))


def oracle_cost_model():
    """
    Return the fitted seconds of one oracle section: (constant, per pair, per crossing, per h^3).

    The oracle's section pairs every two vertices (cost per pair), hulls every crossing
    point in Python (per crossing) and enumerates vertex x edge x edge triples of the
    polygon of h vertices (per h^3).  The coefficients are fitted (non-negative least
    squares, relative errors) to timed sections of hulls of 8 to 768 points on a sphere
    (their model times are within 0.6x to 1.5x of the measured ones), once per process.
    """
    if 'model' in _ORACLE:
        return _ORACLE['model']
    from scipy.optimize import nnls
    oracle = _oracle_module()
    rng = np.random.default_rng(7)
    rows, secs = [], []
    for m in (8, 24, 48, 96, 192, 384, 768):
        gauss = rng.normal(size=(m, 3))
        v = gauss / np.linalg.norm(gauss, axis=1, keepdims=True)
        for normal in rng.normal(size=(6 if m < 768 else 3, 3)):
            normal /= np.linalg.norm(normal)
            t = float(rng.uniform(-0.8, 0.8))
            start = time.perf_counter()
            oracle._section_value(v, normal, t)
            secs.append(time.perf_counter() - start)
            poly = oracle.section(v, normal, t)[0]
            sides = 0.0 if poly is None else float(len(poly))
            rows.append([1.0, m * (m - 1) / 2.0, _crossings(v @ normal, t), sides ** 3])
    rows, secs = np.array(rows), np.array(secs)
    weight = 1.0 / secs                       # relative errors: cheap sections count too
    _ORACLE['model'] = nnls(rows * weight[:, None], secs * weight)[0]
    return _ORACLE['model']


def _load():
    """Import this interpreter's package and warm it; return (solver, plan, info)."""
    start = time.perf_counter()
    import grasp_planner_ros
    from grasp_planner_ros import plan_grasp
    try:
        from grasp_planner_ros.core.prism import solver
        layout = 'grasp_planner_ros.core.prism.solver'
    except ImportError:                       # the layout before issue 12
        from grasp_planner_ros import spatial as solver
        layout = 'grasp_planner_ros.spatial'
    import_ms = 1e3 * (time.perf_counter() - start)
    info = {'package': os.path.dirname(grasp_planner_ros.__file__), 'layout': layout,
            'import_ms': import_ms, 'numpy': np.__version__, 'python': sys.version.split()[0],
            'threads': solver.default_threads(), 'numba': None, 'warm_up_ms': None,
            'numba_index_files': None}
    warm_up = getattr(solver, 'warm_up', None)
    if warm_up is not None:                   # numba: load its cache (or compile) now
        numba = importlib.import_module('numba')   # the before tree's; main has none
        cache = Path(solver.__file__).parent / '__pycache__'
        info['numba'] = numba.__version__
        info['numba_index_files'] = len(list(cache.glob('*.nbi')))
        start = time.perf_counter()
        warm_up()
        info['warm_up_ms'] = 1e3 * (time.perf_counter() - start)
    return solver, plan_grasp, info


def _call(solver, plan_grasp, pts, hv, what):
    """Run one timed call; return (ms, answer)."""
    if what == 'solver':
        start = time.perf_counter()
        sol = solver.max_circumscribing_prism(hv, distinct=True, spare_bytes=pts.nbytes)
        ms = 1e3 * (time.perf_counter() - start)
        return ms, {'outer_side': float(sol.outer_side), 'search': sol.search,
                    'upper_bound': float(sol.upper_bound)}
    start = time.perf_counter()
    res = plan_grasp(pts, fingers=3)
    ms = 1e3 * (time.perf_counter() - start)
    return ms, {'outer_side': float(res.outer_side), 'hull_vertices': int(res.hull_vertices)}


def serve():
    """Answer requests on stdin until 'exit' or end of input (replies on the real stdout)."""
    out = os.fdopen(os.dup(1), 'wb')
    os.dup2(2, 1)                             # stray prints (also from C) go to stderr
    sys.stdout = sys.stderr
    inp = sys.stdin.buffer
    solver, plan_grasp, info = _load()
    send(out, info)
    store = {}
    while True:
        try:
            msg = receive(inp)
        except EOFError:
            return
        op = msg['op']
        try:
            if op == 'exit':
                send(out, {'ok': True})
                return
            if op == 'load':
                store[msg['key']] = (from_wire(msg['points']), from_wire(msg['hull']))
                reply = {'ok': True}
            elif op == 'drop':
                store.pop(msg['key'], None)
                reply = {'ok': True}
            elif op == 'run':
                pts, hv = store[msg['key']]
                ms, answer = _call(solver, plan_grasp, pts, hv, msg['what'])
                reply = {'ms': ms, 'answer': answer}
            else:
                reply = {'error': f'unknown op {op!r}'}
        except Exception:  # noqa: B902 - any failure goes back to the driver, with its trace
            reply = {'error': traceback.format_exc()}
        send(out, reply)


if __name__ == '__main__':
    serve()
