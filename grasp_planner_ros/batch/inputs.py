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
The objects of a batch: INPUT arguments expanded into (path, overrides) items.

An INPUT is a shape file, ``builtin:NAME...``, a directory (searched recursively for the
files ``plan`` reads, :data:`SHAPE_EXTENSIONS`), a glob (``**`` recursive), or a manifest:
a ``.jsonl`` file of objects, or a ``.csv`` file whose header row has a ``path`` column.
A manifest's other columns override plan options for its row (an empty CSV cell or a
missing JSON key keeps the command line's value); a relative path is relative to the
manifest's folder.  Paths are normalised, the order is the order given (sorted within a
directory or glob).  A directory search skips hidden names and batch tables, and a glob
skips what lies in a batch table.
"""

import csv
import glob
import json
import os

from .setting import OPTIONS, parse_option
from .store import MARKER as TABLE_MARKER
from ..core.errors import GraspPlanningError, InvalidParameterError, ShapeLoadError
from ..core.shapes import MESH_EXTENSIONS

__all__ = ['Item', 'SHAPE_EXTENSIONS', 'expand_inputs', 'is_manifest']

#: File endings a directory search collects: the formats ``grasp-planner plan`` reads.
SHAPE_EXTENSIONS = tuple(sorted(set(MESH_EXTENSIONS) | {
    '.csv', '.txt', '.xyz', '.json', '.npy', '.pcd', '.ply', '.yaml', '.yml'}))
_GLOB_CHARS = '*?['


class Item:
    """One object to plan: its ``path`` (or builtin spec) and plan-option ``overrides``."""

    __slots__ = ('path', 'overrides', 'origin')

    def __init__(self, path, overrides=None, origin=None):
        self.path = path
        self.overrides = dict(overrides or {})
        self.origin = origin or path     # where it was named, for error messages

    def __repr__(self):
        return f'Item({self.path!r}, {self.overrides!r})'


def is_manifest(path):
    """Return True if *path* is a manifest: ``.jsonl``, or ``.csv`` with a ``path`` header."""
    ext = os.path.splitext(path)[1].lower()
    if ext == '.jsonl':
        return True
    if ext != '.csv':
        return False
    try:
        with open(path, newline='', encoding='utf-8-sig') as stream:
            header = next(csv.reader(stream), [])
    except (OSError, UnicodeDecodeError, csv.Error):
        return False
    return 'path' in (cell.strip() for cell in header)


def expand_inputs(inputs):
    """
    Return the :class:`Item` list of the INPUT arguments.

    Raises
    ------
    ShapeLoadError
        An INPUT that does not exist, a glob or directory that matches nothing.
    InvalidParameterError
        A manifest with unknown columns, a row without a path or with a bad value
        (the message names the file and line).

    """
    items = []
    for text in inputs:
        items.extend(_expand_one(text))
    return items


def _expand_one(text):
    if text.startswith('builtin:'):
        return [Item(text)]
    if any(c in text for c in _GLOB_CHARS) and not os.path.exists(text):
        found = [p for p in sorted(glob.glob(text, recursive=True)) if not _in_table(p)]
        if not found:
            raise ShapeLoadError(f'no file matches {text}')
        return [item for path in found for item in _expand_path(path, in_search=True)]
    if not os.path.exists(text):
        raise ShapeLoadError(f'no such file or directory: {text}')
    return _expand_path(text, in_search=False)


def _in_table(path):
    """Return True if *path* is a batch table or lies inside one."""
    folder = os.path.abspath(path)
    while True:
        if os.path.isfile(os.path.join(folder, TABLE_MARKER)):
            return True
        parent = os.path.dirname(folder)
        if parent == folder:
            return False
        folder = parent


def _expand_path(path, in_search):
    if os.path.isdir(path):
        found = _search(path)
        if not found and not in_search:
            raise ShapeLoadError(f'no shape file ({", ".join(SHAPE_EXTENSIONS)}) under {path}')
        return [Item(p) for p in found]
    if is_manifest(path):
        return _read_manifest(path)
    return [Item(os.path.normpath(path))]


def _search(folder):
    """
    Return the shape files under *folder*, sorted.

    Hidden files and folders, manifests, and batch tables (folders holding
    ``_grasp_batch.json``) are left out.
    """
    found = []
    for root, dirs, files in os.walk(folder):
        if TABLE_MARKER in files:
            dirs[:] = []
            continue
        dirs[:] = sorted(d for d in dirs if not d.startswith('.'))
        for name in sorted(files):
            path = os.path.normpath(os.path.join(root, name))
            if (not name.startswith('.') and name.lower().endswith(SHAPE_EXTENSIONS)
                    and not is_manifest(path)):
                found.append(path)
    return found


def _read_manifest(path):
    try:
        with open(path, newline='', encoding='utf-8-sig') as stream:
            if path.lower().endswith('.jsonl'):
                rows = list(_jsonl_rows(stream, path))
            else:
                rows = list(_csv_rows(stream, path))
    except (OSError, UnicodeDecodeError) as exc:
        raise ShapeLoadError(f'cannot read manifest {path}: {exc}') from None
    except csv.Error as exc:
        raise InvalidParameterError(f'{path}: not a CSV manifest: {exc}') from None
    base = os.path.dirname(path)
    items = []
    for line, record in rows:
        where = f'{path}:{line}'
        items.append(_manifest_item(record, base, where))
    if not items:
        raise ShapeLoadError(f'manifest {path} lists no object')
    return items


def _jsonl_rows(stream, path):
    for line, text in enumerate(stream, start=1):
        if not text.strip():
            continue
        try:
            record = json.loads(text)
        except json.JSONDecodeError as exc:
            raise InvalidParameterError(f'{path}:{line}: invalid JSON: {exc.msg}') from None
        if not isinstance(record, dict):
            raise InvalidParameterError(f'{path}:{line}: a manifest row must be a JSON object')
        _check_columns(record, f'{path}:{line}')
        yield line, {k: v for k, v in record.items() if v is not None}


def _csv_rows(stream, path):
    reader = csv.DictReader(stream)
    header = [name.strip() for name in reader.fieldnames or []]
    _check_columns(header, f'{path}:1')
    twice = sorted({name for name in header if header.count(name) > 1})
    if twice:
        raise InvalidParameterError(f'{path}:1: manifest column {twice[0]!r} appears twice')
    reader.fieldnames = header
    for record in reader:
        line = reader.line_num
        if None in record:
            raise InvalidParameterError(f'{path}:{line}: more cells than header columns')
        values = {}
        for name, cell in record.items():
            cell = (cell or '').strip()
            if not cell:
                continue
            values[name] = cell if name == 'path' else _parse_cell(name, cell, path, line)
        yield line, values


def _parse_cell(name, cell, path, line):
    try:
        return parse_option(name, cell)
    except GraspPlanningError as exc:
        raise InvalidParameterError(f'{path}:{line}: {exc}') from None


def _check_columns(names, where):
    unknown = [n for n in names if n != 'path' and n not in OPTIONS]
    if unknown:
        raise InvalidParameterError(
            f'{where}: unknown manifest column {unknown[0]!r}; known: path, {", ".join(OPTIONS)}')


def _manifest_item(record, base, where):
    target = record.pop('path', None)
    if not isinstance(target, str) or not target.strip():
        raise InvalidParameterError(f'{where}: the row has no path')
    target = target.strip()
    if not target.startswith('builtin:'):
        target = os.path.normpath(os.path.join(base, target))
    return Item(target, record, origin=where)
