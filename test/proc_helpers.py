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

"""Subprocess helpers shared by the tests that start nodes and tools as processes."""

import signal
import subprocess

__all__ = ['interrupt']


def interrupt(proc, timeout):
    """
    SIGINT *proc* (if still running) and return (returncode, stdout, stderr).

    Raises
    ------
    AssertionError
        If the process has not exited *timeout* seconds later; it is killed first.

    """
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, err = proc.communicate()
        raise AssertionError(f'no exit {timeout} s after SIGINT; stderr: {err}') from None
    return proc.returncode, out, err
