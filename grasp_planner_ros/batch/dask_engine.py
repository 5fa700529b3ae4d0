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
(``--chunk-size``, default 1) run by :func:`~.sandbox.run_chunk` in one of the worker's
sandboxes (started with the engine, one per worker thread), so timeouts and crashes are
handled as in the local engine.  At most a few tasks
per worker thread are in flight: the scheduler holds a window, not the whole collection.
A chunk whose Dask worker dies is retried by Dask; if it keeps killing workers
(``KilledWorker``) or fails otherwise, its objects get error rows.
"""

import itertools

from .sandbox import run_chunk, warm_sandboxes
from .schema import error_columns
from .store import BatchArgumentError

__all__ = ['CONNECT_TIMEOUT_S', 'DaskEngine']

#: Seconds to reach a scheduler before the batch is refused.
CONNECT_TIMEOUT_S = 10
#: Tasks in flight per worker thread.
IN_FLIGHT_PER_THREAD = 4


def _distributed():
    try:
        import distributed
    except ImportError:
        raise BatchArgumentError('--engine dask needs dask.distributed (the [batch] '
                                 'extra)') from None
    return distributed


class DaskEngine:
    """Tasks of *chunk_size* objects on the cluster at *scheduler*, or on a LocalCluster."""

    name = 'dask'

    def __init__(self, workers=None, timeout=None, scheduler=None, chunk_size=1):
        self.workers = workers
        self.timeout = timeout
        self.scheduler = scheduler
        self.chunk_size = chunk_size
        self._client = self._cluster = None
        self._peaks = {}
        self._chunk_of = {}

    def start(self):
        """
        Connect to the scheduler, or start a LocalCluster; wait for a worker.

        Raises
        ------
        BatchArgumentError
            The scheduler cannot be reached, or it has no worker.

        """
        distributed = _distributed()
        if self.scheduler is None:
            self._cluster = _local_cluster(distributed, self.workers)
            address = self._cluster.scheduler_address
        else:
            address = self.scheduler
        try:
            self._client = distributed.Client(address, timeout=CONNECT_TIMEOUT_S)
            self._client.wait_for_workers(1, timeout=CONNECT_TIMEOUT_S)
        except (OSError, TimeoutError) as exc:
            self.close()
            raise BatchArgumentError(f'cannot reach a Dask scheduler with workers at '
                                     f'{address}: {exc}') from None
        self.workers = sum(self._client.nthreads().values())
        self._client.run(warm_sandboxes)

    def peaks_kb(self):
        """Return the peak resident memory of each worker thread's sandbox, KiB."""
        return list(self._peaks.values())

    def run(self, tasks):
        """Yield ``(index, columns)`` for each ``(index, path, setting)`` task, as they finish."""
        distributed = _distributed()
        chunks = iter(_chunks(tasks, self.chunk_size))
        window = distributed.as_completed()
        for chunk in itertools.islice(chunks, IN_FLIGHT_PER_THREAD * max(1, self.workers)):
            window.add(self._submit(chunk))
        for future in window:
            yield from self._results(future)
            following = next(chunks, None)
            if following is not None:
                window.add(self._submit(following))

    def _submit(self, chunk):
        future = self._client.submit(run_chunk, chunk, self.timeout, pure=False)
        self._chunk_of[future.key] = chunk
        return future

    def _results(self, future):
        chunk = self._chunk_of.pop(future.key)
        try:
            rows, (owner, peak) = future.result()
        except Exception as exc:  # noqa: B902 - a task's failure becomes its objects' rows
            message = f'dask: {type(exc).__name__}: {exc}'.splitlines()[0]
            for index, _, setting in chunk:
                yield index, error_columns(setting, message)
            return
        finally:
            future.release()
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


def _local_cluster(distributed, workers):
    """Start a LocalCluster; its HTTP routes on a free port (None would still bind 8787)."""
    import logging
    try:
        return distributed.LocalCluster(n_workers=workers, threads_per_worker=1,
                                        processes=True, dashboard_address=':0',
                                        silence_logs=logging.ERROR)
    except Exception as exc:  # noqa: B902 - whatever stops a cluster, say so in one line
        raise BatchArgumentError(f'cannot start a Dask LocalCluster: {exc}') from None


def _chunks(tasks, size):
    for start in range(0, len(tasks), size):
        yield tasks[start:start + size]
