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
A batch's progress bar (on a terminal) and closing summary.

The bar is redrawn at most :data:`REDRAW_S` apart on one line of stderr: done and total,
a bar, the rate in objects per second, the estimated time left, and the counts by status.
On anything but a terminal it draws nothing; the summary is always printed.
"""

import time

from .schema import STATUSES

__all__ = ['Progress', 'REDRAW_S', 'SLOWEST']

#: Seconds between redraws of the bar.
REDRAW_S = 0.1
#: Objects listed as the slowest in the summary.
SLOWEST = 5
_WIDTH = 24


def _clock(seconds):
    seconds = int(round(seconds))
    hours, rest = divmod(seconds, 3600)
    minutes = f'{rest // 60:02d}' if hours else f'{rest // 60}'
    return (f'{hours}:' if hours else '') + f'{minutes}:{rest % 60:02d}'


class Progress:
    """Counts rows by status, times them, and draws the bar on *stream* if it is a tty."""

    def __init__(self, total, stream):
        self.total = total
        self.stream = stream
        self.tty = bool(getattr(stream, 'isatty', lambda: False)())
        self.counts = dict.fromkeys(STATUSES, 0)
        self.slow = []
        self.start = self.last = time.monotonic()
        self._drawn = 0.0

    @property
    def done(self):
        """Rows finished so far."""
        return sum(self.counts.values())

    def add(self, row):
        """Count one finished row and redraw the bar when due."""
        self.counts[row['status']] += 1
        if row['elapsed_ms'] is not None:
            self.slow.append((row['elapsed_ms'], row['path'], row['status']))
            if len(self.slow) > 4 * SLOWEST:
                self.slow = sorted(self.slow, reverse=True)[:SLOWEST]
        now = self.last = time.monotonic()
        if self.tty and (now - self._drawn >= REDRAW_S or self.done == self.total):
            self._drawn = now
            self.stream.write('\r' + self.line(now) + '\x1b[K')
            self.stream.flush()

    def line(self, now=None):
        """Return the bar's text."""
        elapsed = (now or time.monotonic()) - self.start
        done = self.done
        rate = done / elapsed if elapsed > 0 else 0.0
        left = (self.total - done) / rate if rate > 0 else None
        filled = int(_WIDTH * done / self.total) if self.total else _WIDTH
        counts = ', '.join(f'{s} {n}' for s, n in self.counts.items() if n)
        eta = _clock(left) if left is not None else '?'
        return (f'[{"#" * filled}{"." * (_WIDTH - filled)}] {done}/{self.total} '
                f'{rate:.1f} obj/s, ETA {eta}' + (f' ({counts})' if counts else ''))

    def close(self):
        """End the bar's line."""
        if self.tty and self._drawn:
            self.stream.write('\n')
            self.stream.flush()

    @property
    def elapsed_s(self):
        """Seconds from the start to the last row."""
        return self.last - self.start

    def summary(self, skipped, written_to):
        """Return the closing summary: rows by status, the rate, the slowest objects."""
        elapsed = self.elapsed_s
        done = self.done
        counts = ', '.join(f'{s} {n}' for s, n in self.counts.items())
        rate = done / elapsed if elapsed > 0 else 0.0
        lines = [f'batch: {done} rows ({counts}) in {elapsed:.1f} s, {rate:.1f} objects/s; '
                 f'{skipped} already present; table {written_to}']
        slowest = sorted(self.slow, reverse=True)[:SLOWEST]
        if slowest:
            lines.append('slowest:')
            lines += [f'  {ms:10.1f} ms  {status:10s} {path}' for ms, path, status in slowest]
        return '\n'.join(lines)
