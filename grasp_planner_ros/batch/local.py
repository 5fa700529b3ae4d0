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
The ``local`` engine: a pool of :class:`~.sandbox.Sandbox` workers on this machine.

One driver thread keeps every worker busy: it sends each idle worker the next object and
waits on all of them at once for the first reply or the nearest deadline.  A worker that
times out or dies is replaced by a new one, started without stopping the others; only
:data:`~.sandbox.START_ATTEMPTS` replacements in a row dying before they are ready stop
the batch (the package cannot run here).
"""

import collections
from multiprocessing import connection
import time

from .sandbox import Sandbox, START_ATTEMPTS, WorkerStartError

__all__ = ['LocalEngine']


class LocalEngine:
    """A process pool of *workers* sandboxes; *timeout* seconds per object (None: none)."""

    name = 'local'

    def __init__(self, workers, timeout=None):
        self.workers = workers
        self.timeout = timeout
        self._pool = []
        self._failed_starts = 0      # replacements in a row that died before ready

    def start(self):
        """
        Start the workers and wait until each is ready (they import in parallel).

        Raises
        ------
        WorkerStartError
            A worker died :data:`~.sandbox.START_ATTEMPTS` times before it was ready.

        """
        self._pool = [Sandbox() for _ in range(self.workers)]
        for sandbox in self._pool:
            sandbox.start()
        for sandbox in self._pool:
            try:
                sandbox.collect()
            except WorkerStartError:
                sandbox.ready()       # once more, alone

    def peaks_kb(self):
        """Return each worker's peak resident memory, KiB."""
        return [s.peak_kb for s in self._pool]

    def run(self, tasks):
        """Yield ``(index, columns)`` for each ``(index, path, setting)`` task, as they finish."""
        pending = collections.deque(tasks)
        owner = {}
        while pending or owner:
            self._feed(pending, owner)
            done = list(self._next_replies(owner))
            # Every worker has its next object before the caller handles these rows (and
            # writes a part): the workers never wait for the table.
            self._feed(pending, owner)
            yield from done

    def _feed(self, pending, owner):
        """Restart stopped workers and give every idle one the next object."""
        for sandbox in self._pool:
            if sandbox.state == 'idle' and sandbox.process.poll() is not None:
                sandbox.stop()        # it died idle: no object of ours is to blame
            if sandbox.state == 'stopped':
                sandbox.start()
            if sandbox.state == 'idle' and pending:
                index, path, setting = pending.popleft()
                owner[sandbox] = index
                sandbox.submit(path, setting, self.timeout)

    def _next_replies(self, owner):
        waiting = [s for s in self._pool if s.state in ('starting', 'busy')]
        deadlines = [s.deadline for s in waiting if s.deadline is not None]
        wait = max(0.0, min(deadlines) - time.monotonic()) if deadlines else None
        readable = connection.wait(waiting, wait)
        for sandbox in readable:
            try:
                columns = sandbox.collect()
            except WorkerStartError:
                self._failed_starts += 1      # a replacement died as it started
                if self._failed_starts >= START_ATTEMPTS:
                    raise
                continue
            if columns is None:
                self._failed_starts = 0
            else:
                yield owner.pop(sandbox), columns
        now = time.monotonic()
        for sandbox in waiting:
            if sandbox.state == 'busy' and sandbox.deadline is not None \
                    and sandbox.deadline <= now and sandbox not in readable:
                yield owner.pop(sandbox), sandbox.expire(self.timeout)

    def close(self):
        """Stop every worker."""
        for sandbox in self._pool:
            sandbox.stop()
