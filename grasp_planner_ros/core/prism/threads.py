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
Threads for the 3-D searches: their compiled loops release the GIL.

A search's work (root boxes, enumeration rows, band vertices) is dealt out in turn to a few
threads, each with its own work space and share of the budget; the answer is the best of
theirs and the search is complete only when every share is, so the certificate does not
depend on the thread count.  A worker's exception is re-raised in the caller.
"""

from concurrent.futures import ThreadPoolExecutor
import os
import threading

__all__ = ['MAX_THREADS', 'THREADS_ENV', 'default_threads', 'in_threads']

#: Most threads a 3-D solve shares its search out to.
MAX_THREADS = 2
#: Environment variable that overrides :func:`default_threads`.
THREADS_ENV = 'GRASP_PLANNER_THREADS'


def default_threads():
    """
    Return the threads a 3-D solve uses by default: the usable cores, at most ``MAX_THREADS``.

    ``GRASP_PLANNER_THREADS`` in the environment overrides it (an unparsable value is
    ignored).
    """
    env = os.environ.get(THREADS_ENV, '').strip()
    if env:
        try:
            return max(1, min(MAX_THREADS, int(env)))
        except ValueError:
            pass
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:                    # not on Linux
        cores = os.cpu_count() or 1
    return max(1, min(MAX_THREADS, cores))


def in_threads(fn, args):
    """Return [fn(a) for a in args], the first in this thread and the others in the pool."""
    args = list(args)
    if len(args) == 1:
        return [fn(args[0])]
    pool = _thread_pool(len(args) - 1)
    futures = [pool.submit(fn, a) for a in args[1:]]
    try:
        first = fn(args[0])
    finally:
        rest = [f.result() for f in futures]
    return [first] + rest


def _thread_pool(workers):
    """
    Return the shared worker pool (created on first use, replaced by a larger one as needed).

    A replaced pool is not shut down: a caller may hold it and not yet have submitted its
    work.  Its idle threads end once nothing refers to it.
    """
    global _POOL
    with _POOL_LOCK:
        if _POOL is None or _POOL[0] < workers:
            _POOL = (workers, ThreadPoolExecutor(max_workers=workers,
                                                 thread_name_prefix='grasp_prism'))
        return _POOL[1]


def _forget_pool():
    """Drop the pool in a forked child: its worker threads were not forked with it."""
    global _POOL, _POOL_LOCK
    _POOL = None
    _POOL_LOCK = threading.Lock()


_POOL = None
_POOL_LOCK = threading.Lock()
if hasattr(os, 'register_at_fork'):
    os.register_at_fork(after_in_child=_forget_pool)
