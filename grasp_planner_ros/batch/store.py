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
The batch table on disk: a folder of parts that appear atomically.

``TABLE/`` holds ``_grasp_batch.json`` (the schema's name, version, format and columns),
``part-NNNNNN.parquet`` (or ``.jsonl``) files, and ``_lock`` while a run writes.  A part
is written under a hidden temporary name, flushed to disk and renamed, so a killed run
leaves only whole parts.  A Parquet table is a dataset folder that pyarrow, pandas, Dask
and Spark read as one table (they skip names starting with ``_`` or ``.``); a JSONL table's
rows are the lines of its parts (``cat TABLE/part-*.jsonl``).
"""

import fcntl
import json
import os
import shutil

from .schema import COLUMNS, SCHEMA_NAME, SCHEMA_VERSION
from ..core.errors import GraspPlanningError

__all__ = ['BatchArgumentError', 'BatchEngineError', 'FORMATS', 'Table', 'output_format',
           'read_rows', 'row_key']

MARKER = '_grasp_batch.json'
LOCK = '_lock'
FORMATS = ('parquet', 'jsonl')


class BatchArgumentError(GraspPlanningError):
    """A batch's arguments cannot be used: the output, a manifest, the engine."""


class BatchEngineError(GraspPlanningError):
    """The engine failed under a running batch (a lost Dask scheduler): the rows written stay."""

    #: The command line's exit status: the run failed, its arguments were fine.
    exit_status = 1


def output_format(path):
    """Return 'jsonl' for a name ending in ``.jsonl``, else 'parquet'."""
    return 'jsonl' if path.rstrip('/').lower().endswith('.jsonl') else 'parquet'


def _marker(fmt):
    return {'schema': SCHEMA_NAME, 'version': SCHEMA_VERSION, 'format': fmt,
            'columns': [name for name, _ in COLUMNS]}


def _arrow():
    try:
        import pyarrow
        import pyarrow.parquet
    except ImportError:
        raise BatchArgumentError('a Parquet table needs pyarrow (the [batch] extra); or name '
                                 'the output *.jsonl') from None
    return pyarrow, pyarrow.parquet


class Table:
    """
    A batch table being written: open (checked and locked), then :meth:`write_part`.

    Raises
    ------
    BatchArgumentError
        *path* exists and is not a table of this schema and format, or another run holds
        its lock, or (Parquet) pyarrow is missing.

    """

    def __init__(self, path, overwrite=False):
        self.path = path
        self.format = output_format(path)
        if self.format == 'parquet':
            _arrow()
        self._lock = None
        self.existing = os.path.exists(path)
        if self.existing:
            self._check_existing()
            self._take_lock()
            if not overwrite:
                self.keys()             # every part readable, before anything runs
        self.overwrite = overwrite and self.existing
        self._next = 0

    def _check_existing(self):
        marker = os.path.join(self.path, MARKER)
        if not os.path.isdir(self.path) or not os.path.isfile(marker):
            raise BatchArgumentError(f'{self.path} exists and is not a grasp-planner batch table '
                                     f'(no {MARKER}); choose another output')
        try:
            with open(marker, encoding='utf-8') as stream:
                found = json.load(stream)
        except (OSError, ValueError) as exc:
            raise BatchArgumentError(f'{marker}: unreadable ({exc})') from None
        if not isinstance(found, dict):
            raise BatchArgumentError(f'{marker}: not a batch table marker')
        wanted = _marker(self.format)
        if found != wanted:
            what = (f"format {found.get('format')!r}" if found.get('format') != self.format
                    else f"schema version {found.get('version')!r}")
            raise BatchArgumentError(f'{self.path} is a table of another {what} than this run '
                                     f'writes ({self.format}, version {SCHEMA_VERSION})')

    def _take_lock(self):
        handle = open(os.path.join(self.path, LOCK), 'a')
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.close()
            raise BatchArgumentError(f'{self.path} is being written by another batch run') \
                from None
        self._lock = handle

    def keys(self):
        """
        Return the :func:`row_key` of every row present.

        Raises
        ------
        BatchArgumentError
            A part that cannot be read as this table's rows.

        """
        if not os.path.isdir(self.path):
            return set()
        try:
            return {row_key(row['path'], row['content_hash'], row['setting'])
                    for row in read_rows(self.path, ('path', 'content_hash', 'setting'))}
        except Exception as exc:  # noqa: B902 - pyarrow, json and OS errors alike
            raise BatchArgumentError(f'{self.path} holds a part that is not a table part '
                                     f'of this schema ({type(exc).__name__}: '
                                     f'{str(exc).splitlines()[0] if str(exc) else ""})') \
                from None

    def create(self):
        """
        Make the folder ready for parts (new, emptied for overwrite, or resumed), locked.

        Returns the keys of the rows it holds, read under the lock (a run that finished
        since this one started may have written some).

        Raises
        ------
        BatchArgumentError
            Another run holds the lock, or a part cannot be read.

        """
        os.makedirs(self.path, exist_ok=True)
        if self._lock is None:
            self._take_lock()
            if not self.existing and os.path.isfile(os.path.join(self.path, MARKER)):
                self._check_existing()      # another run made it meanwhile
        if self.overwrite:
            for name in os.listdir(self.path):
                if _is_part(name) or name == MARKER:
                    _remove(os.path.join(self.path, name))
        for name in os.listdir(self.path):
            if name.startswith('.part-'):      # a part a killed run did not finish
                os.unlink(os.path.join(self.path, name))
        _write_atomic(os.path.join(self.path, MARKER),
                      (json.dumps(_marker(self.format), indent=1) + '\n').encode())
        self._next = 1 + max([_part_number(n) for n in os.listdir(self.path)] + [0])
        return self.keys()

    def write_part(self, rows):
        """Write *rows* (dicts of every column) as the next part, atomically."""
        if not rows:
            return
        name = f'part-{self._next:06d}.{self.format}'
        self._next += 1
        target = os.path.join(self.path, name)
        if self.format == 'jsonl':
            data = ''.join(json.dumps(r, allow_nan=False) + '\n' for r in rows).encode()
            _write_atomic(target, data)
        else:
            pa, pq = _arrow()
            from .arrow import arrow_schema
            table = pa.Table.from_pylist(rows, schema=arrow_schema())
            temporary = os.path.join(self.path, '.' + name)
            pq.write_table(table, temporary)
            _sync_rename(temporary, target)

    def close(self):
        """Release the lock."""
        if self._lock is not None:
            self._lock.close()
            self._lock = None


def row_key(path, content_hash, setting):
    """
    Return what identifies a row across runs: (content hash, setting).

    An input that could not be read has no hash; its error row is keyed by its path, so
    a resumed run does not repeat it while the file stays unreadable.
    """
    return (content_hash or 'unread:' + path, setting)


def _is_part(name):
    return name.startswith(('part-', '.part-'))


def _part_number(name):
    stem = name.split('.', 1)[0]
    if name.startswith('part-') and stem[5:].isdigit():
        return int(stem[5:])
    return 0


def _remove(path):
    if os.path.isdir(path):
        shutil.rmtree(path)
    else:
        os.unlink(path)


def _write_atomic(target, data):
    folder, name = os.path.split(target)
    temporary = os.path.join(folder, '.' + name)
    with open(temporary, 'wb') as stream:
        stream.write(data)
    _sync_rename(temporary, target)


def _sync_rename(temporary, target):
    with open(temporary, 'rb+') as stream:
        os.fsync(stream.fileno())
    os.replace(temporary, target)
    folder = os.open(os.path.dirname(target) or '.', os.O_RDONLY)
    try:
        os.fsync(folder)
    finally:
        os.close(folder)


def read_rows(path, columns=None):
    """Return the rows of the table at *path* (a list of dicts), in part order."""
    parts = sorted(n for n in os.listdir(path) if n.startswith('part-'))
    rows = []
    for name in parts:
        full = os.path.join(path, name)
        if name.endswith('.jsonl'):
            with open(full, encoding='utf-8') as stream:
                part = [json.loads(line) for line in stream if line.strip()]
        else:
            _, pq = _arrow()
            part = pq.read_table(full, columns=list(columns) if columns else None).to_pylist()
        rows.extend({c: r.get(c) for c in columns} if columns else r for r in part)
    return rows
