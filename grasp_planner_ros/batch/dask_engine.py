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
The ``dask`` engine: the same tasks on a ``dask.distributed`` cluster.

It connects to the scheduler at ``--scheduler`` or starts its own ``LocalCluster`` (one
single-threaded worker process per core, or ``--workers``).  A task is a chunk of objects
(``--chunk-size``, or by default as many as take about :data:`TARGET_TASK_S`, learnt from
the rows so far) run by :func:`~.sandbox.run_chunk` in one of the worker's sandboxes
(started with the engine, one per worker thread), so timeouts and crashes are handled as in
the local engine.
At most a few tasks per worker thread are in flight: the scheduler holds a window, not the
whole collection.
A chunk whose Dask worker dies is retried by Dask; if it keeps killing workers
(``KilledWorker``) or fails otherwise, its objects get error rows.
"""

import collections
import logging

from .sandbox import run_chunk, warm_sandboxes
from .schema import error_columns
from .store import BatchArgumentError, BatchEngineError

__all__ = ['CONNECT_TIMEOUT_S', 'DaskEngine']

#: Seconds to reach a scheduler before the batch is refused.
CONNECT_TIMEOUT_S = 10
#: Seconds to wait for the cluster's first worker (a queued Slurm job, say).
WORKER_WAIT_S = 300
#: Tasks in flight per worker thread.
IN_FLIGHT_PER_THREAD = 4
#: Seconds of planning a task holds when ``--chunk-size`` is not given: long enough that
#: the cost of a Dask task (several ms: a submit, a result fetch, a release) is about 2 %
#: of it, short enough that a worker lost mid-task loses little and the tail stays even.
TARGET_TASK_S = 0.5
#: Tasks per second one Dask scheduler is asked to handle: it spends a few hundred
#: microseconds to a millisecond on each, so on a large cluster tasks get longer
#: (threads / SCHEDULER_TASKS_PER_S seconds) rather than the scheduler saturating.
SCHEDULER_TASKS_PER_S = 1000


def _distributed():
    try:
        import distributed
    except ImportError:
        raise BatchArgumentError('--engine dask needs dask.distributed (the [batch] '
                                 'extra)') from None
    return distributed


class DaskEngine:
    """
    Tasks on the cluster at *scheduler*, or on a LocalCluster of *workers* processes.

    *chunk_size* fixes the objects per task; None sizes tasks to about TARGET_TASK_S.
    """

    name = 'dask'

    def __init__(self, workers=None, timeout=None, scheduler=None, chunk_size=None):
        self.workers = workers
        self.timeout = timeout
        self.scheduler = scheduler
        self.chunk_size = chunk_size
        self._client = self._cluster = None
        self._peaks = {}
        self._chunk_of = {}
        self._log_levels = {}
        self._planned = 0          # rows timed by a worker so far, and their plan seconds
        self._planned_s = 0.0

    def start(self):
        """
        Connect to the scheduler, or start a LocalCluster; wait for a worker.

        Raises
        ------
        BatchArgumentError
            The scheduler cannot be reached, or it has no worker.

        """
        distributed = _distributed()
        # The batch reports what matters in one line; Dask's own log would add tracebacks
        # of a lost connection.  Restored by close().
        self._log_levels = _quiet_dask_logs()
        if self.scheduler is None:
            self._cluster = _local_cluster(distributed, self.workers)
            address = self._cluster.scheduler_address
        else:
            address = self.scheduler
        try:
            self._client = distributed.Client(address, timeout=CONNECT_TIMEOUT_S)
        except Exception as exc:  # noqa: B902 - OSError, TimeoutError, ValueError (address)
            self.close()
            raise BatchArgumentError(f'cannot reach a Dask scheduler at {address}: '
                                     f'{_line(exc)}') from None
        try:
            self._client.wait_for_workers(1, timeout=WORKER_WAIT_S)
            self._client.run(warm_sandboxes)
        except Exception as exc:  # noqa: B902 - no worker came, or one cannot run the package
            self.close()
            raise BatchArgumentError(f'the Dask cluster at {address} cannot plan: '
                                     f'{_line(exc)}') from None
        self.workers = self._threads()

    def _threads(self):
        """Return the worker threads the scheduler last reported (workers come and go)."""
        info = self._client.scheduler_info().get('workers', {})
        return max(1, sum(w.get('nthreads', 1) for w in info.values()))

    def peaks_kb(self):
        """Return the peak resident memory of each worker thread's sandbox, KiB."""
        return list(self._peaks.values())

    def run(self, tasks):
        """Yield ``(index, columns)`` for each ``(index, path, setting)`` task, as they finish."""
        distributed = _distributed()
        pending = collections.deque(tasks)
        window = distributed.as_completed()
        for _ in range(IN_FLIGHT_PER_THREAD * self.workers):
            if pending:
                window.add(self._submit(self._take(pending)))
        for future in window:
            self.workers = self._threads()
            done = list(self._results(future))
            for _, columns in done:
                if columns.get('elapsed_ms') is not None:
                    self._planned += 1
                    self._planned_s += columns['elapsed_ms'] / 1000.0
            while pending and window.count() < IN_FLIGHT_PER_THREAD * self.workers:
                window.add(self._submit(self._take(pending)))
            yield from done

    def _take(self, pending):
        """Pop the next chunk: ``chunk_size`` objects, or as many as TARGET_TASK_S holds."""
        size = self.chunk_size or self._adaptive_size(len(pending))
        return [pending.popleft() for _ in range(min(size, len(pending)))]

    def _adaptive_size(self, remaining):
        """
        Return the objects a task should hold for it to take about TARGET_TASK_S.

        The time is longer on a cluster of more than SCHEDULER_TASKS_PER_S x TARGET_TASK_S
        threads.  The size comes from the mean plan time of the rows so far (one object
        per task until a row is in), and is never so large that fewer than two tasks per
        worker thread remain, so the last tasks still spread over the cluster.
        """
        if not self._planned:
            return 1
        mean_s = max(self._planned_s / self._planned, 1e-6)
        target_s = max(TARGET_TASK_S, self.workers / SCHEDULER_TASKS_PER_S)
        size = int(target_s / mean_s)
        return max(1, min(size, remaining // (2 * max(1, self.workers))))

    def _submit(self, chunk):
        if self._client.status != 'running':
            raise BatchEngineError(f'the Dask scheduler was lost (client {self._client.status}); '
                                   'the rows written stay: run again to resume')
        future = self._client.submit(run_chunk, chunk, self.timeout, pure=False)
        self._chunk_of[future.key] = chunk
        return future

    def _results(self, future):
        chunk = self._chunk_of.pop(future.key)
        try:
            rows, (owner, peak) = future.result()
        except Exception as exc:  # noqa: B902 - a task's failure becomes its objects' rows
            if future.cancelled() or self._client.status != 'running':
                # The scheduler was lost: no row, so that a resumed run plans these.
                raise BatchEngineError(f'the Dask scheduler was lost ({_line(exc)}); the rows '
                                       'written stay: run again to resume') from None
            message = f'dask: {type(exc).__name__}: {_line(exc)}'
            for index, _, setting in chunk:
                yield index, error_columns(setting, message)
            return
        finally:
            _release(future)
        self._peaks[owner] = max(self._peaks.get(owner, 0), peak)
        yield from rows

    def close(self):
        """Close the client and the cluster this engine started."""
        for resource in (self._client, self._cluster):
            if resource is not None:
                try:
                    resource.close()
                except Exception:  # noqa: B902 - closing a broken cluster must not mask why
                    pass
        self._client = self._cluster = None
        for name, level in self._log_levels.items():
            logging.getLogger(name).setLevel(level)
        self._log_levels = {}


def _quiet_dask_logs():
    """Set Dask's loggers (each has its own level) to CRITICAL; return their old levels."""
    names = ['distributed'] + [n for n in logging.root.manager.loggerDict
                               if n.startswith('distributed.')]
    old = {name: logging.getLogger(name).level for name in names}
    for name in names:
        logging.getLogger(name).setLevel(logging.CRITICAL)
    return old


def _release(future):
    try:
        future.release()
    except Exception:  # noqa: B902 - a closed client cannot release; nothing is held then
        pass


def _line(exc):
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__


def _local_cluster(distributed, workers):
    """Start a LocalCluster; its HTTP routes on a free port (None would still bind 8787)."""
    try:
        return distributed.LocalCluster(n_workers=workers, threads_per_worker=1,
                                        processes=True, dashboard_address=':0',
                                        silence_logs=logging.ERROR)
    except Exception as exc:  # noqa: B902 - whatever stops a cluster, say so in one line
        raise BatchArgumentError(f'cannot start a Dask LocalCluster: {exc}') from None
