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
A worker process that plans one object at a time, killed and replaced when it must be.

:class:`Sandbox` runs :mod:`.worker` as a child process (a fresh interpreter, so it works
the same under a process pool, a Dask worker or any thread).  A plan past its timeout has
its worker killed; a worker that dies (a crash, the out-of-memory killer, a signal) is
noticed at once.  Either gives an error row, and the next task starts a new worker.  The
child plans with one thread (``GRASP_PLANNER_THREADS=1``): the batch is parallel across
objects, and one thread count makes every engine's rows the same.

:func:`run_chunk` is the task a Dask worker runs: a list of objects through one of the
worker's idle sandboxes (:func:`warm_sandboxes` starts them with the engine).
"""

from multiprocessing import connection
import os
import queue
import signal
import subprocess
import sys
import threading
import time

from .schema import error_columns
from .worker import receive, send
from ..core.errors import GraspPlanningError
from ..core.prism.threads import THREADS_ENV

__all__ = ['Sandbox', 'WorkerStartError', 'run_chunk', 'warm_sandboxes']

#: Environment of a worker: one planner thread, one BLAS thread.
WORKER_ENV = {THREADS_ENV: '1', 'OMP_NUM_THREADS': '1', 'OPENBLAS_NUM_THREADS': '1',
              'MKL_NUM_THREADS': '1'}


#: Starts in a row a worker may fail (die before it is ready) before the batch stops.
START_ATTEMPTS = 3


#: Environment a worker does not inherit: the malloc tuning a Dask nanny gives its worker
#: process (it makes numpy's many small allocations slower in a planner).
UNSET_ENV = ('MALLOC_TRIM_THRESHOLD_', 'MALLOC_ARENA_MAX')


class WorkerStartError(GraspPlanningError):
    """A worker process exited before it was ready: the package cannot be imported there."""


def _death(returncode):
    if returncode is not None and returncode < 0:
        try:
            name = signal.Signals(-returncode).name
        except ValueError:
            name = f'signal {-returncode}'
        return f'worker died: killed by {name}'
    return f'worker died: exit status {returncode}'


class Sandbox:
    """
    One worker process: :meth:`start`, then :meth:`submit` and :meth:`collect`, or :meth:`run`.

    ``state`` is ``'stopped'``, ``'starting'`` (until :meth:`collect` reads its ready
    reply), ``'idle'`` or ``'busy'``.  ``peak_kb`` is the largest peak resident memory any
    of its processes reported (KiB).
    """

    def __init__(self):
        self.state = 'stopped'
        self.process = None
        self.task = None
        self.deadline = None
        self.peak_kb = 0

    def start(self):
        """Start the worker process; it is ready after :meth:`collect` returns None."""
        env = dict(os.environ, **WORKER_ENV)
        for name in UNSET_ENV:
            env.pop(name, None)
        self.process = subprocess.Popen(
            [sys.executable, '-m', 'grasp_planner_ros.batch.worker'],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, env=env)
        self.state = 'starting'
        self.deadline = None

    def fileno(self):
        """Return the descriptor to wait on for the worker's next reply."""
        return self.process.stdout.fileno()

    def submit(self, path, setting, timeout=None):
        """Send one object to the idle worker; *timeout* seconds from now it is overdue."""
        self.task = (path, setting)
        self.deadline = None if timeout is None else time.monotonic() + timeout
        self.state = 'busy'
        try:
            send(self.process.stdin, self.task)
        except OSError:           # it died while idle: collect() reports it
            pass

    def collect(self):
        """
        Read the worker's reply; return the task's row columns (None for the ready reply).

        Raises
        ------
        WorkerStartError
            The worker ended before it was ready.

        """
        reply = receive(self.process.stdout)
        if reply is None:
            return self._died()
        if reply[0] == 'ready':
            self.state = 'idle'
            return None
        _, columns, peak = reply
        self.peak_kb = max(self.peak_kb, peak)
        self.state, self.task, self.deadline = 'idle', None, None
        return columns

    def _died(self):
        starting = self.state == 'starting'
        returncode = self.stop()
        if starting:
            raise WorkerStartError(
                f'a batch worker exited before it was ready ({_death(returncode)}); is '
                f'grasp_planner_ros installed for {sys.executable}?')
        return error_columns(self._setting, _death(returncode))

    def expire(self, timeout):
        """Kill the overdue worker; return the task's timeout error columns."""
        self.stop()
        return error_columns(self._setting, f'timeout: the plan took more than {timeout:g} s')

    @property
    def _setting(self):
        setting = self.task[1] if self.task else {}
        self.task = None
        return setting

    def stop(self):
        """Stop the worker (killed if it is busy); return its exit status."""
        process, self.process = self.process, None
        self.state, self.deadline = 'stopped', None
        if process is None:
            return None
        if self.task is not None or process.poll() is not None:
            process.kill()
        else:
            process.stdin.close()       # an idle worker ends at the end of its input
        try:
            returncode = process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            process.kill()
            returncode = process.wait()
        for stream in (process.stdin, process.stdout):
            if not stream.closed:
                stream.close()
        return returncode

    def ready(self):
        """
        Start the worker if it is stopped and wait until it is ready.

        A worker that dies while it starts is started again, up to :data:`START_ATTEMPTS`
        times in a row.

        Raises
        ------
        WorkerStartError
            It died that many times before it was ready.

        """
        for attempt in range(START_ATTEMPTS):
            if self.state != 'stopped':
                return
            self.start()
            try:
                self.collect()
            except WorkerStartError:
                if attempt == START_ATTEMPTS - 1:
                    raise

    def run(self, path, setting, timeout=None):
        """Plan one object and wait for its row columns (starting the worker if needed)."""
        self.ready()
        self.submit(path, setting, timeout)
        wait = None if self.deadline is None else max(0.0, self.deadline - time.monotonic())
        if not connection.wait([self], wait):
            return self.expire(timeout)
        return self.collect()


#: The idle sandboxes of this process (a Dask worker's): a task takes one and gives it back.
_IDLE = queue.SimpleQueue()
#: How many sandboxes this process has made (a worker serves batch after batch).
_MADE = [0]
_MADE_LOCK = threading.Lock()


def _new_sandbox():
    with _MADE_LOCK:
        _MADE[0] += 1
    return Sandbox()


def warm_sandboxes(dask_worker=None, count=None):
    """
    Start *count* sandboxes (default: the Dask worker's threads) and keep them idle.

    Run on every worker by ``Client.run`` when the dask engine starts, so that the first
    tasks do not wait for a worker's imports; a worker that has them already starts none.
    Returns this process's pid.
    """
    if count is None:
        count = getattr(dask_worker, 'nthreads', 1)
    with _MADE_LOCK:
        missing = max(0, count - _MADE[0])
    started = [_new_sandbox() for _ in range(missing)]
    for sandbox in started:
        sandbox.start()
    for sandbox in started:
        if sandbox.state == 'starting':
            try:
                sandbox.collect()
            except WorkerStartError:
                pass                    # run_chunk starts it again
        _IDLE.put(sandbox)
    return os.getpid()


def run_chunk(tasks, timeout=None):
    """
    Plan *tasks* (a list of ``(index, path, setting)``) in one of this process's sandboxes.

    Returns ``(index, columns)`` per task and ``(owner, peak_kb)``: the sandbox's identity
    and its peak resident memory.  This is the function a Dask worker runs; the sandbox
    goes back to the idle ones after the chunk (a new one is started when none is idle).
    """
    try:
        sandbox = _IDLE.get_nowait()
    except queue.Empty:
        sandbox = _new_sandbox()
    try:
        rows = [(index, sandbox.run(path, setting, timeout)) for index, path, setting in tasks]
    finally:
        _IDLE.put(sandbox)
    return rows, (f'{os.getpid()}:{id(sandbox)}', sandbox.peak_kb)
