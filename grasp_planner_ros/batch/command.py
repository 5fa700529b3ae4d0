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
``grasp-planner batch``: plan every object of a collection into one table.

:func:`run_batch` is the driver, for the command line and for Python: it checks every
argument before it creates anything (a bad one raises :class:`~.store.BatchArgumentError`,
exit status 2), hashes the inputs, skips the (content hash, setting) pairs the table holds,
runs the rest on an engine and writes their rows in parts.  The order: the arguments and
settings, the output (checked, and locked if it exists), the engine's start (an unreachable
scheduler is refused here), then the table is made, locked and read, the inputs hashed.
"""

from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
import hashlib
import numbers
import os
import stat
import sys
import time

from .inputs import expand_inputs
from .progress import Progress
from .schema import empty_row, error_columns
from .setting import check_setting, setting_key
from .store import BatchArgumentError, row_key, Table
from ..core.errors import GraspPlanningError

__all__ = ['BatchSummary', 'ENGINES', 'PART_ROWS', 'PART_SECONDS', 'add_batch_options',
           'content_hash', 'default_workers', 'run_batch']

ENGINES = ('local', 'dask')
#: Rows per part, and the longest a finished row waits to be written (seconds).
PART_ROWS = 256
PART_SECONDS = 30.0
#: Longest --timeout-per-object (a week), in seconds.
MAX_TIMEOUT_S = 7 * 24 * 3600.0
_HASH_BLOCK = 1 << 20
_HASH_THREADS = 8


@dataclass
class BatchSummary:
    """
    What a run did: rows by status, inputs already present or named twice, workers' peaks.

    ``elapsed_s`` runs from the first task (after start-up and hashing) to the last row,
    ``start_s`` is the engine's start-up, ``peaks_kb`` each worker process's peak resident
    memory (KiB).
    """

    counts: dict
    present: int
    duplicates: int
    elapsed_s: float
    start_s: float
    workers: int
    peaks_kb: list = field(default_factory=list)
    text: str = ''


def default_workers():
    """Return the usable cores of this machine."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


def content_hash(path):
    """Return ``'sha256:<hex>'`` of a file's bytes (of the text of a ``builtin:`` spec)."""
    digest = hashlib.sha256()
    if path.startswith('builtin:'):
        digest.update(path.encode('utf-8'))
    else:
        with open(path, 'rb') as stream:
            for block in iter(lambda: stream.read(_HASH_BLOCK), b''):
                digest.update(block)
    return 'sha256:' + digest.hexdigest()


def _hash_or_error(path):
    if not path.startswith('builtin:'):
        try:
            regular = stat.S_ISREG(os.stat(path).st_mode)
        except (OSError, ValueError):
            regular = True           # open() below says why it cannot be read
        if not regular:
            kind = 'a directory' if os.path.isdir(path) else 'not a regular file'
            return None, f'{kind}, not a shape file: {path}'
    try:
        return content_hash(path), None
    except FileNotFoundError:
        return None, f'no such file: {path}'
    except OSError as exc:
        return None, f'cannot read {path}: {exc.strerror or exc}'
    except ValueError as exc:      # e.g. a NUL in the path
        return None, f'cannot read {path!r}: {exc}'


def add_batch_options(parser):
    """Add the batch command's own arguments (the plan options are added by the CLI)."""
    parser.add_argument('inputs', nargs='+', metavar='INPUT',
                        help='shape files, builtin:NAME specs, directories (searched '
                             'recursively), globs, or manifests (.jsonl, or .csv with a '
                             'path column; other columns override plan options)')
    parser.add_argument('--output', required=True, metavar='TABLE',
                        help='the table folder: Parquet parts, or JSONL if it ends in .jsonl')
    parser.add_argument('--engine', choices=ENGINES, default='local',
                        help='local: a process pool on this machine (default); dask: a '
                             'dask.distributed cluster')
    parser.add_argument('--workers', type=int, metavar='N',
                        help='worker processes of the local pool or of the LocalCluster the '
                             'dask engine starts; default: the usable cores')
    parser.add_argument('--scheduler', metavar='ADDRESS',
                        help='dask engine: the scheduler of a running cluster, e.g. '
                             'tcp://head:8786 (default: start a LocalCluster)')
    parser.add_argument('--chunk-size', type=int, metavar='N',
                        help='dask engine: objects per task; default: as many as take '
                             'about 0.5 s, learnt from the rows so far')
    parser.add_argument('--timeout-per-object', type=float, metavar='S',
                        help='seconds a plan may take before its worker is killed and the '
                             'object gets an error row; default: no limit')
    parser.add_argument('--part-rows', type=int, default=PART_ROWS, metavar='N',
                        help=f'rows per part of the table; default {PART_ROWS}')
    parser.add_argument('--overwrite', action='store_true',
                        help='empty an existing table first (else a run resumes it)')


def _positive_int(value, name):
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < 1:
        raise BatchArgumentError(f'{name} must be an integer >= 1, got {value!r}')
    return int(value)


def _check_engine(engine, workers, scheduler, chunk_size, timeout):
    if engine not in ENGINES:
        raise BatchArgumentError(f'engine must be one of {", ".join(ENGINES)}, got {engine!r}')
    if scheduler is not None and engine != 'dask':
        raise BatchArgumentError('--scheduler needs --engine dask')
    if scheduler is not None and workers is not None:
        raise BatchArgumentError('--workers sizes a pool this run starts; the cluster at '
                                 '--scheduler has its own workers')
    if chunk_size is not None and engine != 'dask':
        raise BatchArgumentError('--chunk-size sets the objects per Dask task; it needs '
                                 '--engine dask')
    if timeout is not None and not (isinstance(timeout, numbers.Real)
                                    and 0 < timeout <= MAX_TIMEOUT_S):
        raise BatchArgumentError(f'--timeout-per-object must be > 0 and at most '
                                 f'{MAX_TIMEOUT_S:g} s, got {timeout!r}')
    if workers is not None:
        _positive_int(workers, '--workers')
    if chunk_size is not None:
        _positive_int(chunk_size, '--chunk-size')


def _make_engine(engine, workers, scheduler, chunk_size, timeout):
    if engine == 'local':
        from .local import LocalEngine
        return LocalEngine(workers or default_workers(), timeout)
    from .dask_engine import DaskEngine
    if scheduler is None:
        workers = workers or default_workers()
    return DaskEngine(workers, timeout, scheduler, chunk_size)


def _settings(items, base):
    """Return each item's checked setting (base options, then its manifest overrides)."""
    try:
        base = check_setting(base)
    except GraspPlanningError as exc:
        raise BatchArgumentError(str(exc)) from None
    settings = []
    for item in items:
        try:
            settings.append(check_setting(dict(base, **item.overrides)) if item.overrides
                            else base)
        except GraspPlanningError as exc:
            raise BatchArgumentError(f'{item.origin}: {exc}') from None
    return settings


def _work(items, settings, present):
    """
    Return what to plan: tasks, their identity columns, rows of unreadable inputs, counts.

    The counts are the inputs whose (hash, setting) the table holds, and those named twice.
    A task names its file by its absolute path (a Dask worker's folder is not ours); the
    row keeps the path as given.
    """
    pool = ThreadPoolExecutor(_HASH_THREADS)
    try:
        hashes = list(pool.map(_hash_or_error, [item.path for item in items]))
    finally:                   # an interrupt cancels the hashes not begun
        pool.shutdown(wait=False, cancel_futures=True)
    tasks, identities, errors, seen = [], [], [], set()
    held = twice = 0
    texts = {}        # one canonical text per distinct setting object (most share one)
    for item, setting, (digest, problem) in zip(items, settings, hashes):
        text = texts.get(id(setting)) or texts.setdefault(id(setting), setting_key(setting))
        identity = {'path': item.path, 'content_hash': digest, 'setting': text}
        key = row_key(**identity)
        if key in present:
            held += 1
        elif key in seen:
            twice += 1
        elif digest is None:
            seen.add(key)
            errors.append(dict(empty_row(), **identity, **error_columns(setting, problem)))
        else:
            seen.add(key)
            identities.append(identity)
            where = item.path if item.path.startswith('builtin:') else os.path.abspath(item.path)
            tasks.append((len(tasks), where, setting))
    return tasks, identities, errors, held, twice


def run_batch(inputs, output, setting=None, *, engine='local', workers=None, scheduler=None,
              chunk_size=None, timeout=None, part_rows=PART_ROWS, overwrite=False,
              progress=None, out=None):
    """
    Plan every object of *inputs* with *setting* (plan options) into the table *output*.

    *progress* is the stream of the progress bar (drawn only on a terminal; default
    stderr), *out* the stream of the closing summary (default stdout; False: none).  The
    keywords are the command's options (:func:`add_batch_options`).  Returns a
    :class:`BatchSummary`.
    An interrupt (KeyboardInterrupt) writes the rows finished so far, then propagates.

    Raises
    ------
    BatchArgumentError
        A bad argument, manifest, output or engine; nothing is created then.
    GraspPlanningError
        A plan option the planner refuses.

    """
    _check_engine(engine, workers, scheduler, chunk_size, timeout)
    part_rows = _positive_int(part_rows, '--part-rows')
    items = expand_inputs(inputs)
    settings = _settings(items, dict(setting or {}))
    table = Table(output, overwrite)
    runner = _make_engine(engine, workers, scheduler, chunk_size, timeout)
    try:
        started = time.monotonic()
        runner.start()
        start_s = time.monotonic() - started
        present = table.create()
        tasks, identities, errors, held, twice = _work(items, settings, present)
        bar = Progress(len(tasks) + len(errors), sys.stderr if progress is None else progress)
        _drive(runner, tasks, identities, errors, table, bar, part_rows)
    finally:
        runner.close()
        table.close()
    summary = BatchSummary(dict(bar.counts), held, twice, bar.elapsed_s,
                           start_s, runner.workers, runner.peaks_kb(),
                           bar.summary(held, output))
    if out is not False:
        print(summary.text, file=out or sys.stdout)
    return summary


def _drive(runner, tasks, identities, errors, table, bar, part_rows):
    """Run the tasks, write their rows in parts; on an interrupt write what is done."""
    part, flushed = [], time.monotonic()

    def rows():
        yield from errors
        for index, columns in runner.run(tasks):
            yield dict(empty_row(), **identities[index], **columns)

    try:
        for row in rows():
            bar.add(row)
            part.append(row)
            if len(part) >= part_rows or time.monotonic() - flushed >= PART_SECONDS:
                table.write_part(part)
                part, flushed = [], time.monotonic()
    finally:
        bar.close()
        table.write_part(part)
