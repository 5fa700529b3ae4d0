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
with ``bench_cold_start.py``.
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
