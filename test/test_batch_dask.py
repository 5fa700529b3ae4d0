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
The ``dask`` engine gives the local engine's rows, bit for bit (timing aside).

It runs against real ``dask scheduler`` and ``dask worker`` processes, and on its own
LocalCluster.
"""

import os
import signal
import socket

from batch_helpers import (canonical, cpu_s, dask_cluster, HUNG, LIVE_S, make_collection,
                           run_batch_cli, SLOW, start_batch, TIMEOUT_S, wait_for,
                           worker_processes, write_manifest)
from grasp_planner_ros.batch import read_rows
import pytest


@pytest.fixture(scope='module')
def collection(tmp_path_factory):
    folder = tmp_path_factory.mktemp('dask')
    hung = write_manifest(folder / 'hung.csv', [HUNG])
    # The hung object meets the timeout on every engine: a timeout row is compared too.
    return folder, [make_collection(folder), hung, 'builtin:cube',
                    '--timeout-per-object', str(TIMEOUT_S)]


@pytest.fixture(scope='module')
def local_rows(collection):
    folder, args = collection
    out = run_batch_cli(*args, '--output', str(folder / 'local.parquet'), '--workers', '2')
    assert out.returncode == 0, out.stderr
    rows = canonical(str(folder / 'local.parquet'))
    assert len(rows) == 13
    assert {r['status'] for r in rows} == {'ok', 'error'}
    assert [r['path'] for r in rows if r['error'] and r['error'].startswith('timeout')] == [
        HUNG['path']]
    return rows


def test_rows_on_a_real_cluster_are_the_local_rows(collection, local_rows):
    folder, args = collection
    with dask_cluster(folder, workers=2) as cluster:
        for name, extra in (('one.parquet', []), ('chunks.jsonl', ['--chunk-size', '3'])):
            out = run_batch_cli(*args, '--output', str(folder / name), '--engine', 'dask',
                                '--scheduler', cluster.address, *extra)
            assert out.returncode == 0, out.stderr
            assert 'batch: 13 rows' in out.stdout, out.stdout
            assert canonical(str(folder / name)) == local_rows, name


def test_rows_on_its_own_local_cluster_are_the_local_rows(collection, local_rows):
    folder, args = collection
    out = run_batch_cli(*args, '--output', str(folder / 'own.jsonl'), '--engine', 'dask',
                        '--workers', '2')
    assert out.returncode == 0, out.stderr
    assert canonical(str(folder / 'own.jsonl')) == local_rows


def _closed_port():
    with socket.socket() as probe:
        probe.bind(('127.0.0.1', 0))
        return probe.getsockname()[1]


def test_an_unreachable_scheduler_exits_2_and_creates_nothing(tmp_path):
    table = tmp_path / 't.parquet'
    out = run_batch_cli('builtin:square', '--output', str(table), '--engine', 'dask',
                        '--scheduler', f'tcp://127.0.0.1:{_closed_port()}')
    assert out.returncode == 2, out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and 'cannot reach a Dask scheduler' in lines[0], out.stderr
    assert not table.exists()


@pytest.mark.skipif(not os.path.isdir('/proc'), reason='finds the workers through /proc')
def test_a_dask_worker_killed_mid_task_is_retried_by_dask(tmp_path):
    slow = tmp_path / 'slow.csv'
    slow.write_text(f"path,candidates\n{SLOW['path']},{SLOW['candidates']}\n"
                    'builtin:square,1\n')
    table = tmp_path / 't.jsonl'
    with dask_cluster(tmp_path, workers=2) as cluster:
        batch = start_batch(str(slow), '--output', str(table), '--engine', 'dask',
                            '--scheduler', cluster.address)
        wait_for(lambda: (table / '_grasp_batch.json').exists() or batch.poll() is not None,
                 'the batch to start')
        # The engine started a sandbox in each of the two Dask workers before it wrote the
        # table's marker; the one that plans the slow object uses CPU time.
        sandboxes = worker_processes(cluster.worker.pid)
        ready = {pid: cpu_s(pid) for pid in sandboxes}
        assert len(ready) == 2, ready
        busy = []
        wait_for(lambda: busy.extend(p for p, c in ready.items() if cpu_s(p) > c + 0.2)
                 or busy or batch.poll() is not None, 'the slow plan')
        assert busy, batch.communicate()
        os.kill(sandboxes[busy[0]], signal.SIGKILL)       # its Dask worker process
        out, err = batch.communicate(timeout=LIVE_S)
    assert batch.returncode == 0, err
    rows = {row['path']: row for row in canonical(str(table))}
    assert rows['builtin:icosphere']['status'] == 'ok', rows['builtin:icosphere']['error']
    assert rows['builtin:square']['status'] == 'ok'


def test_a_lost_scheduler_stops_the_run_and_a_resume_finishes_it(tmp_path):
    manifest = write_manifest(tmp_path / 'm.csv', [{'path': 'builtin:square'}, SLOW])
    table = tmp_path / 't.jsonl'
    args = [manifest, '--output', str(table), '--engine', 'dask', '--part-rows', '1',
            '--chunk-size', '1']
    with dask_cluster(tmp_path, workers=1) as cluster:
        batch = start_batch(*args, '--scheduler', cluster.address)
        # The square's part is written while the one worker plans the slow object.
        wait_for(lambda: len(read_rows(str(table))) == 1 if table.exists()
                 else batch.poll() is not None, 'the first row')
        cluster.scheduler.kill()
        out, err = batch.communicate(timeout=LIVE_S)
    assert batch.returncode == 1, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert 'the Dask scheduler was lost' in lines[0] and 'run again to resume' in lines[0]
    assert [r['path'] for r in read_rows(str(table))] == ['builtin:square']
    with dask_cluster(tmp_path, workers=1) as cluster:
        again = run_batch_cli(*args, '--scheduler', cluster.address)
    assert again.returncode == 0, again.stderr
    assert 'batch: 1 rows (ok 1' in again.stdout and '1 already present' in again.stdout
