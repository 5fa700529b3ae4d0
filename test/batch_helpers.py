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

"""Shared by the batch tests: a small collection, the CLI as a process, rows compared."""

import csv
import json
import os
import shutil
import subprocess
import sys
import time

from grasp_planner_ros.batch import read_rows
from grasp_planner_ros.batch.schema import TIMING_COLUMNS
import numpy as np
import trimesh

__all__ = ['HUNG', 'LIVE_S', 'SLOW', 'TIMEOUT_S', 'canonical', 'cpu_s', 'dask_cluster',
           'descendants', 'make_collection', 'run_batch_cli', 'start_batch', 'wait_for',
           'worker_processes', 'write_manifest']

#: Longest a batch process or a cluster start may take (s): a liveness limit, far above
#: any run on a slow, shared machine; no test depends on a run being fast.
LIVE_S = 600.0
#: A manifest row of an object whose plan takes many seconds (about 16 s on one core of
#: the reference machine): the icosphere's ten best distinct prisms.
SLOW = {'path': 'builtin:icosphere', 'candidates': 10}
#: A manifest row whose plan takes far longer still (about 38 s on one reference core):
#: an ellipsoid's ten best prisms under a span limit; the object of the timeout tests.
HUNG = {'path': 'builtin:ellipsoid:n=20000', 'max_span': 1.0, 'candidates': 10}
#: A timeout far above every other object's plan (tens of ms) and far below HUNG's.
TIMEOUT_S = 3


def make_collection(folder):
    """
    Write a small mixed collection under *folder*; return its manifest's path.

    Shapes: a square (CSV, two fingers by the manifest, so its chord is the diagonal), a
    triangle (JSON), a box mesh (STL), a 3-D cloud (NPY), a box primitive (YAML), a
    corrupt STL, collinear points (degenerate), a missing file, and two builtins; the
    manifest overrides fingers and friction on some rows.
    """
    folder = str(folder)
    shapes = os.path.join(folder, 'shapes')
    os.makedirs(os.path.join(shapes, 'sub'), exist_ok=True)
    with open(os.path.join(shapes, 'square.csv'), 'w') as stream:
        stream.write('x,y\n0,0\n1,0\n1,1\n0,1\n')
    with open(os.path.join(shapes, 'triangle.json'), 'w') as stream:
        json.dump({'points': [[0, 0], [2, 0], [1, 1.5]]}, stream)
    trimesh.creation.box(extents=(1.0, 0.6, 0.3)).export(os.path.join(shapes, 'sub', 'box.stl'))
    cloud = np.random.default_rng(7).normal(size=(300, 3)) * [1.0, 0.7, 0.4]
    np.save(os.path.join(shapes, 'sub', 'cloud.npy'), cloud)
    with open(os.path.join(shapes, 'block.yaml'), 'w') as stream:
        stream.write('type: box\ndimensions: [0.2, 0.1, 0.05]\n')
    with open(os.path.join(shapes, 'corrupt.stl'), 'wb') as stream:
        stream.write(b'solid x\n facet normal 0 0 1\n  outer loop\n   vertex 0 0')
    with open(os.path.join(shapes, 'line.csv'), 'w') as stream:
        stream.write('0 0\n1 1\n2 2\n')
    manifest = os.path.join(folder, 'objects.csv')
    with open(manifest, 'w') as stream:
        stream.write('path,fingers,friction\n'
                     'shapes/square.csv,2,\n'
                     'shapes/triangle.json,,0.3\n'
                     'shapes/sub/box.stl,,\n'
                     'shapes/sub/box.stl,2,0.8\n'
                     'shapes/sub/cloud.npy,,\n'
                     'shapes/block.yaml,,\n'
                     'shapes/corrupt.stl,,\n'
                     'shapes/line.csv,,\n'
                     'shapes/missing.ply,,\n'
                     'builtin:star,,\n'
                     '"builtin:ellipse:a=3,b=1,n=64",2,\n')
    return manifest


def run_batch_cli(*args, cwd=None, env=None):
    """Run ``grasp-planner batch ARGS`` to its end; return the CompletedProcess."""
    return subprocess.run([sys.executable, '-m', 'grasp_planner_ros.cli', 'batch', *args],
                          capture_output=True, text=True, timeout=LIVE_S, cwd=cwd, env=env)


def start_batch(*args, **kwargs):
    """Start ``grasp-planner batch ARGS`` in the background; return the Popen."""
    return subprocess.Popen([sys.executable, '-m', 'grasp_planner_ros.cli', 'batch', *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            **kwargs)


def canonical(path):
    """Return the rows of the table at *path*, timing columns left out, sorted."""
    rows = [{k: v for k, v in row.items() if k not in TIMING_COLUMNS}
            for row in read_rows(path)]
    return sorted(rows, key=lambda r: (r['path'], r['setting']))


def write_manifest(path, rows):
    """Write *rows* (dicts) as a CSV manifest at *path*; return its path as a string."""
    names = ['path'] + sorted({k for row in rows for k in row} - {'path'})
    with open(path, 'w', newline='') as stream:
        writer = csv.DictWriter(stream, names)
        writer.writeheader()
        writer.writerows(rows)
    return str(path)


def _stat(pid):
    with open(f'/proc/{pid}/stat') as stream:
        return stream.read().rsplit(')', 1)[1].split()


def cpu_s(pid):
    """Return the CPU seconds process *pid* has used, 0 once it is gone (Linux /proc)."""
    try:
        fields = _stat(pid)
    except OSError:
        return 0.0
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def descendants(pid):
    """Return {pid: parent pid} of every process descended from *pid* (Linux /proc)."""
    parents = {}
    for entry in filter(str.isdigit, os.listdir('/proc')):
        try:
            parents[int(entry)] = int(_stat(entry)[1])
        except (OSError, IndexError, ValueError):
            continue
    found, frontier = {}, {pid}
    while frontier:
        frontier = {p for p, parent in parents.items() if parent in frontier and p not in found}
        found.update({p: parents[p] for p in frontier})
    return found


def worker_processes(ancestor):
    """Return {pid: parent pid} of the batch worker processes descended from *ancestor*."""
    found = {}
    for pid, parent in descendants(ancestor).items():
        try:
            with open(f'/proc/{pid}/cmdline', 'rb') as stream:
                if b'grasp_planner_ros.batch.worker' in stream.read():
                    found[pid] = parent
        except OSError:
            continue
    return found


def wait_for(predicate, what, limit=LIVE_S):
    """Poll *predicate* until it is true; fail naming *what* after *limit* seconds."""
    end = time.monotonic() + limit
    while not predicate():
        if time.monotonic() > end:
            raise AssertionError(f'gave up waiting for {what}')
        time.sleep(0.05)


def _dask():
    return os.path.join(os.path.dirname(sys.executable), 'dask')


class dask_cluster:
    """A real cluster: a ``dask scheduler`` and ``dask worker`` processes (context manager)."""

    def __init__(self, folder, workers=2):
        self.folder = str(folder)
        self.workers = workers
        self.processes = []
        self.address = None

    def __enter__(self):
        if shutil.which(_dask()) is None:
            raise AssertionError('the dask command is not installed beside this Python')
        info = os.path.join(self.folder, 'scheduler.json')
        if os.path.exists(info):          # an earlier cluster's
            os.unlink(info)
        common = ['--no-dashboard']
        self._start('scheduler', '--scheduler-file', info, '--port', '0', *common)
        wait_for(lambda: os.path.exists(info), 'the dask scheduler file')
        wait_for(lambda: _readable_json(info), 'the dask scheduler address')
        with open(info) as stream:
            self.address = json.load(stream)['address']
        self._start('worker', '--scheduler-file', info, '--nworkers', str(self.workers),
                    '--nthreads', '1', *common)
        import distributed
        with distributed.Client(self.address, timeout=LIVE_S) as client:
            client.wait_for_workers(self.workers, timeout=LIVE_S)
        return self

    @property
    def scheduler(self):
        """Return the ``dask scheduler`` process."""
        return self.processes[0]

    @property
    def worker(self):
        """Return the ``dask worker`` process (its nannies and workers descend from it)."""
        return self.processes[1]

    def _start(self, *args):
        log = open(os.path.join(self.folder, f'{args[0]}.log'), 'w')
        self.processes.append(subprocess.Popen([_dask(), *args], stdout=log, stderr=log,
                                               cwd=self.folder))

    def __exit__(self, *exc):
        for process in reversed(self.processes):
            process.terminate()
        for process in reversed(self.processes):
            try:
                process.wait(timeout=60)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()


def _readable_json(path):
    try:
        with open(path) as stream:
            return 'address' in json.load(stream)
    except ValueError:
        return False
