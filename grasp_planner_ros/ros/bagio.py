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
What the bag tools share: reading rosbag2 bags with rosbags, message types, CLI plumbing.

Used by :mod:`~grasp_planner_ros.ros.bag` (offline planning) and
:mod:`~grasp_planner_ros.ros.replay`.  Every failure to read a bag becomes a
:class:`BagError` with a one-line message.
"""

import contextlib
import importlib
from pathlib import Path
import signal
import sys
import threading

from rosbags import rosbag2
import yaml

from .cdr import CLOUD_TYPE, MARKER_TYPE, MESH_TYPE, POLYGON_TYPE, PRIMITIVE_TYPE
from ..core.errors import ShapeLoadError

__all__ = [
    'BagError',
    'MESH_TYPE',
    'POLYGON_TYPE',
    'CLOUD_TYPE',
    'PRIMITIVE_TYPE',
    'MARKER_TYPE',
    'POSE_TYPE',
    'POSES_TYPE',
    'MARKERS_TYPE',
    'CLOCK_TYPE',
    'STORAGES',
    'EXIT_OK',
    'EXIT_BAD_INPUT',
    'EXIT_INTERRUPTED',
    'one_line',
    'open_reader',
    'messages',
    'message_class',
    'warn_to_stderr',
    'fail',
    'terminate_as_interrupt',
]

POSE_TYPE = 'geometry_msgs/msg/PoseStamped'
POSES_TYPE = 'geometry_msgs/msg/PoseArray'
MARKERS_TYPE = 'visualization_msgs/msg/MarkerArray'
CLOCK_TYPE = 'rosgraph_msgs/msg/Clock'

#: Storage plugins rosbags reads and writes.
STORAGES = ('mcap', 'sqlite3')

#: Exit status for bad input (CLI convention of the package) and for an interrupted run.
EXIT_OK = 0
EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130

_STORAGE_SUFFIX = {'.mcap': 'mcap', '.db3': 'sqlite3'}


class BagError(ShapeLoadError):
    """A bag cannot be read or written: missing, corrupt, truncated, unknown storage, exists."""


def one_line(exc):
    """Return an exception's message on one line."""
    text = ' '.join(str(exc).split())
    return text or type(exc).__name__


def _bag_storage(path):
    """Return the storage id ('mcap', 'sqlite3', ...) of a bag directory or storage file."""
    if path.is_file():
        storage = _STORAGE_SUFFIX.get(path.suffix)
        if storage is None:
            raise BagError(f'{path}: not a bag (expected a directory with metadata.yaml, '
                           f'or a .mcap or .db3 file)')
        return storage
    meta = path / 'metadata.yaml'
    if not meta.is_file():
        raise BagError(f'{path}: not a bag, no metadata.yaml')
    try:
        info = yaml.safe_load(meta.read_text())
        storage = info['rosbag2_bagfile_information']['storage_identifier']
    except Exception as exc:  # noqa: B902 - any parse failure means corrupt metadata
        raise BagError(f'{meta}: corrupt bag metadata ({one_line(exc)})') from None
    if storage not in STORAGES:
        raise BagError(f'{path}: unknown storage format {storage!r} '
                       f"(supported: {', '.join(STORAGES)})")
    return storage


def open_reader(path):
    """Return ``(open rosbags Reader, storage id)`` of a bag, or raise :class:`BagError`."""
    path = Path(path)
    if not path.exists():
        raise BagError(f'{path}: no such bag')
    storage = _bag_storage(path)
    try:
        reader = rosbag2.Reader(path)
        reader.open()
    except Exception as exc:  # noqa: B902 - rosbags, sqlite and OS errors all mean unreadable
        raise BagError(f'{path}: cannot read bag ({one_line(exc)})') from None
    return reader, storage


def messages(reader, path, connections=()):
    """Yield (connection, log time ns, bytes) from *reader*; corruption raises BagError."""
    iterator = reader.messages(connections=connections)
    while True:
        try:
            item = next(iterator)
        except StopIteration:
            return
        except Exception as exc:  # noqa: B902 - a truncated storage fails in many ways
            raise BagError(f'{path}: corrupt or truncated bag ({one_line(exc)})') from None
        conn, stamp, data = item
        yield conn, stamp, data if isinstance(data, bytes) else bytes(data)


def message_class(msgtype):
    """Return the rclpy message class of 'pkg/msg/Name', or raise :class:`BagError`."""
    parts = msgtype.split('/')
    if len(parts) == 2:
        parts = [parts[0], 'msg', parts[1]]
    if len(parts) != 3 or not all(parts):
        raise BagError(f'bad message type name {msgtype!r}')
    try:
        return getattr(importlib.import_module(f'{parts[0]}.{parts[1]}'), parts[2])
    except (ImportError, AttributeError):
        raise BagError(f'message type {msgtype} is not installed') from None


def warn_to_stderr(text):
    """Write one warning line to stderr (the tools' default ``warn``)."""
    sys.stderr.write(text + '\n')


def fail(exc):
    """Print *exc* as the CLI's one-line error; return the bad-input exit status."""
    sys.stderr.write(f'grasp-planner: error: {one_line(exc)}\n')
    return EXIT_BAD_INPUT


def _raise_interrupt(signum, frame):
    raise KeyboardInterrupt()


@contextlib.contextmanager
def terminate_as_interrupt():
    """Turn SIGTERM into KeyboardInterrupt inside the block (main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGTERM, _raise_interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)
