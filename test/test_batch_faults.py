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
A batch survives its objects: timeouts, killed workers, a killed run, an interrupt.

Each test runs a real ``grasp-planner batch`` process.

No test depends on speed: the slow object's plan takes many seconds even on a fast machine
(:data:`batch_helpers.SLOW`), and the waits are liveness limits.
"""

import os
import signal

from batch_helpers import (canonical, cpu_s, HUNG, LIVE_S, make_collection, run_batch_cli,
                           SLOW, start_batch, TIMEOUT_S, wait_for, worker_processes,
                           write_manifest)
from grasp_planner_ros.batch import read_rows
import pytest

_PROC = pytest.mark.skipif(not os.path.isdir('/proc'), reason='finds workers through /proc')


def _by_path(table):
    return {row['path']: row for row in read_rows(table)}


def test_a_plan_past_its_timeout_is_an_error_row(tmp_path):
    manifest = write_manifest(tmp_path / 'hung.csv', [HUNG, {'path': 'builtin:square'}])
    table = str(tmp_path / 't.jsonl')
    out = run_batch_cli(manifest, '--output', table, '--workers', '1',
                        '--timeout-per-object', str(TIMEOUT_S))
    assert out.returncode == 0, out.stderr
    rows = _by_path(table)
    assert rows[HUNG['path']]['status'] == 'error'
    assert rows[HUNG['path']]['error'] == f'timeout: the plan took more than {TIMEOUT_S} s'
    assert rows['builtin:square']['status'] == 'ok'     # planned by a new worker


def _started(batch, table):
    """Wait until the batch has written its table's marker (its workers are ready)."""
    wait_for(lambda: (table / '_grasp_batch.json').exists() or batch.poll() is not None,
             'the batch to start')
    assert batch.poll() is None, batch.communicate()


def _planning(worker, ready, extra_s):
    """Wait until *worker* has used *extra_s* CPU seconds more than *ready*."""
    wait_for(lambda: cpu_s(worker) > ready + extra_s, 'the slow plan')


@_PROC
def test_a_killed_worker_gives_an_error_row_and_the_batch_goes_on(tmp_path):
    manifest = write_manifest(tmp_path / 'slow.csv', [SLOW, {'path': 'builtin:square'}])
    table = tmp_path / 't.jsonl'
    batch = start_batch(manifest, '--output', str(table), '--workers', '1')
    _started(batch, table)
    worker, = worker_processes(batch.pid)
    # A fifth of a CPU second past its start-up, the worker plans the slow object.
    _planning(worker, cpu_s(worker), 0.2)
    os.kill(worker, signal.SIGKILL)
    out, err = batch.communicate(timeout=LIVE_S)
    assert batch.returncode == 0, err
    rows = _by_path(str(table))
    assert rows['builtin:icosphere']['error'] == 'worker died: killed by SIGKILL'
    assert rows['builtin:square']['status'] == 'ok'
    assert 'error 1' in out


def _parts(table):
    return len([n for n in os.listdir(table) if n.startswith('part-')]) if table.exists() else 0


def test_a_killed_run_resumes_where_it_stopped(tmp_path):
    manifest = make_collection(tmp_path)
    slow = write_manifest(tmp_path / 'slow.csv', [SLOW])
    clean = tmp_path / 'clean.parquet'
    table = tmp_path / 'run.parquet'
    args = [manifest, slow, '--workers', '1', '--part-rows', '1']
    batch = start_batch(*args, '--output', str(table))
    # Every object but the slow last one is done, one part each: kill the run mid-plan.
    wait_for(lambda: _parts(table) >= 11 or batch.poll() is not None, 'eleven parts')
    assert batch.poll() is None, batch.communicate()
    batch.send_signal(signal.SIGKILL)
    batch.wait(timeout=LIVE_S)
    assert len(read_rows(str(table))) == 11
    resumed = run_batch_cli(*args, '--output', str(table))
    assert resumed.returncode == 0, resumed.stderr
    assert 'batch: 1 rows' in resumed.stdout and '11 already present' in resumed.stdout
    full = run_batch_cli(*args, '--output', str(clean))
    assert full.returncode == 0, full.stderr
    assert canonical(str(table)) == canonical(str(clean))
    assert len(canonical(str(clean))) == 12


@_PROC
def test_an_interrupt_writes_the_finished_rows_and_exits_130(tmp_path):
    manifest = write_manifest(tmp_path / 'slow.csv', [{'path': 'builtin:square'}, SLOW])
    table = tmp_path / 't.jsonl'
    batch = start_batch(manifest, '--output', str(table), '--workers', '1',
                        '--part-rows', '100')
    _started(batch, table)
    worker, = worker_processes(batch.pid)
    # Half a CPU second past its start-up the worker is in the slow plan (the square takes
    # a few ms), so the square's row is finished and held for the part.
    _planning(worker, cpu_s(worker), 0.5)
    batch.send_signal(signal.SIGINT)
    out, err = batch.communicate(timeout=LIVE_S)
    assert batch.returncode == 130, err
    assert err.strip().splitlines()[-1] == 'grasp-planner: interrupted'
    assert [r['path'] for r in read_rows(str(table))] == ['builtin:square']
    assert not os.path.exists(f'/proc/{worker}')
