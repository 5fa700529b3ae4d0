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
The worker process of a batch: ``python -m grasp_planner_ros.batch.worker``.

It reads tasks from stdin and writes replies to its original stdout, each a pickled tuple
behind an 8-byte length (:func:`send`, :func:`receive`).  The first reply is
``('ready', pid)``, sent once a few warm-up plans are done; each task ``(path, setting)``
gets ``('row', columns, peak_kb)``.
It ends at the end of stdin, and on Linux it is killed when the process that started it
dies (``PR_SET_PDEATHSIG``), so it never outlives its batch.  Anything
the planner prints goes to stderr, so that stdout carries only replies.
"""

import os
import pickle
import struct
import sys
import warnings

__all__ = ['main', 'peak_kb', 'receive', 'send']

_HEADER = struct.Struct('<Q')
_PR_SET_PDEATHSIG = 1


def send(stream, message):
    """Write one message to a binary *stream* and flush it."""
    data = pickle.dumps(message, protocol=pickle.HIGHEST_PROTOCOL)
    stream.write(_HEADER.pack(len(data)) + data)
    stream.flush()


def receive(stream):
    """Return the next message of a binary *stream*, or None at its end."""
    header = stream.read(_HEADER.size)
    if len(header) < _HEADER.size:
        return None
    size, = _HEADER.unpack(header)
    data = stream.read(size)
    if len(data) < size:
        return None
    return pickle.loads(data)


def _die_with_parent():
    """Ask Linux to kill this process when its parent dies (elsewhere: do nothing)."""
    import ctypes
    import ctypes.util
    import signal
    try:
        libc = ctypes.CDLL(ctypes.util.find_library('c') or 'libc.so.6', use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL))
    except (OSError, AttributeError):
        pass


def peak_kb():
    """
    Return this process's own peak resident memory, KiB.

    Linux's ``VmHWM``: ``ru_maxrss`` would include the peak of the process that started
    this one (it survives fork and exec).  Elsewhere, ``ru_maxrss``.
    """
    try:
        with open('/proc/self/status') as stream:
            for line in stream:
                if line.startswith('VmHWM:'):
                    return int(line.split()[1])
    except (OSError, ValueError, IndexError):
        pass
    import resource
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss


def _warm_up(plan_object):
    """
    Plan a square and a cube once, before the worker says it is ready.

    A new process's first plans pay one-time costs (lazy imports, the thread pool, first
    calls); paid here, they count in no object's ``elapsed_ms`` or timeout.
    """
    from .setting import DEFAULTS
    for spec, fingers in (('builtin:square', 2), ('builtin:square', 3), ('builtin:cube', 2),
                          ('builtin:cube', 3)):
        plan_object(spec, dict(DEFAULTS, fingers=fingers))


def main():
    """Serve tasks until stdin ends."""
    import signal
    signal.signal(signal.SIGINT, signal.SIG_IGN)    # the batch's driver stops its workers
    if sys.platform.startswith('linux'):
        _die_with_parent()
    replies = os.fdopen(os.dup(sys.stdout.fileno()), 'wb')
    os.dup2(sys.stderr.fileno(), sys.stdout.fileno())
    warnings.simplefilter('ignore')
    from .task import plan_object
    _warm_up(plan_object)
    send(replies, ('ready', os.getpid()))
    tasks = sys.stdin.buffer
    while True:
        task = receive(tasks)
        if task is None:
            return 0
        columns = plan_object(*task)
        send(replies, ('row', columns, peak_kb()))


if __name__ == '__main__':
    sys.exit(main())
