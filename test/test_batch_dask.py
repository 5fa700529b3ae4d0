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

import csv
import os
import socket

from batch_helpers import (canonical, dask_cluster, make_collection, run_batch_cli, SLOW,
                           TIMEOUT_S)
import pytest


@pytest.fixture(scope='module')
def collection(tmp_path_factory):
    folder = tmp_path_factory.mktemp('dask')
    slow = os.path.join(str(folder), 'slow.csv')
    with open(slow, 'w', newline='') as stream:
        writer = csv.DictWriter(stream, ['path', 'candidates'])
        writer.writeheader()
        writer.writerow(SLOW)
    # The slow object meets the timeout on every engine: a timeout row is compared too.
    return folder, [make_collection(folder), slow, 'builtin:cube',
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
        'builtin:icosphere']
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
