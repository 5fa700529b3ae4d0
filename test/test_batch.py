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
``grasp-planner batch`` on the local engine: inputs, rows, the schema, resuming, progress.

Every row is checked against a direct ``plan_grasp`` call on the same file and options
(the batch must not change an answer), and the square's chord against its closed form.
"""

import json
import math
import os
import pty
import subprocess
import sys

from batch_helpers import canonical, LIVE_S, make_collection, run_batch_cli
from grasp_planner_ros import plan_grasp
from grasp_planner_ros.batch import read_rows
from grasp_planner_ros.batch.inputs import expand_inputs
from grasp_planner_ros.batch.schema import COLUMNS, empty_row, flatten, PLAN_KEYS
from grasp_planner_ros.batch.store import Table
from grasp_planner_ros.core.errors import GraspPlanningError
from grasp_planner_ros.core.shapes import load_shape
import pytest


@pytest.fixture(scope='module')
def collection(tmp_path_factory):
    folder = tmp_path_factory.mktemp('collection')
    return folder, make_collection(folder)


@pytest.fixture(scope='module')
def table(collection):
    folder, manifest = collection
    out = run_batch_cli(manifest, '--output', str(folder / 'local.parquet'), '--workers', '2')
    assert out.returncode == 0, out.stderr
    return folder / 'local.parquet', out


def test_expand_folders_globs_and_manifests(collection):
    folder, manifest = collection
    shapes = str(folder / 'shapes')
    found = [os.path.relpath(item.path, shapes) for item in expand_inputs([shapes])]
    assert found == ['block.yaml', 'corrupt.stl', 'line.csv', 'square.csv',
                     'triangle.json', 'sub/box.stl', 'sub/cloud.npy']
    globbed = [i.path for i in expand_inputs([os.path.join(shapes, '**', '*.stl')])]
    assert [os.path.relpath(p, shapes) for p in globbed] == ['corrupt.stl', 'sub/box.stl']
    items = expand_inputs([manifest, 'builtin:cube'])
    assert len(items) == 12 and items[-1].path == 'builtin:cube'
    assert items[0].path == os.path.normpath(os.path.join(str(folder), 'shapes/square.csv'))
    assert items[0].overrides == {'fingers': 2}
    assert items[1].overrides == {'friction': 0.3}
    assert items[10].path == 'builtin:ellipse:a=3,b=1,n=64'


def test_jsonl_manifest_with_lists(tmp_path):
    manifest = tmp_path / 'm.jsonl'
    manifest.write_text(json.dumps({'path': 'builtin:cube', 'fingers': 2,
                                    'support_plane': [0, 0, 1, 0.5]}) + '\n\n'
                        + json.dumps({'path': 'a/b.obj'}) + '\n')
    items = expand_inputs([str(manifest)])
    assert items[0].overrides == {'fingers': 2, 'support_plane': [0, 0, 1, 0.5]}
    assert items[1].path == os.path.join(str(tmp_path), 'a', 'b.obj')


@pytest.mark.parametrize('text, words', [
    ('path,colour\nx.stl,red\n', "unknown manifest column 'colour'"),
    ('path,friction\nx.stl,high\n', 'm.csv:2: friction must be a number'),
    ('path,friction\nx.stl,0.5\ny.stl,-1\n', 'm.csv:3: friction must be >= 0'),
    ('path,fingers\n,2\n', 'm.csv:2: the row has no path'),
    ('path,max_span\nx.stl,0.1\n', 'm.csv:2: max_span limits three-finger'),
])
def test_bad_manifest_exits_2_and_creates_nothing(tmp_path, text, words):
    (tmp_path / 'm.csv').write_text(text)
    out_dir = tmp_path / 'out.parquet'
    extra = ['--fingers', '2'] if 'max_span' in text else []
    out = run_batch_cli(str(tmp_path / 'm.csv'), '--output', str(out_dir), *extra)
    assert out.returncode == 2, out.stderr
    assert words in out.stderr and len(out.stderr.strip().splitlines()) == 1, out.stderr
    assert not out_dir.exists()


def _foreign_folder(path):
    path.mkdir()
    (path / 'data.txt').write_text('not ours')
    return path


@pytest.mark.parametrize('args, words', [
    (['--output', 'FILE'], 'exists and is not a grasp-planner batch table'),
    (['--output', 'FOREIGN'], 'exists and is not a grasp-planner batch table'),
    (['--output', 'FOREIGN', '--overwrite'], 'exists and is not a grasp-planner batch table'),
    (['--output', 'NEW', '--scheduler', 'tcp://127.0.0.1:1'], '--scheduler needs --engine dask'),
    (['--output', 'NEW', '--engine', 'dask', '--scheduler', 'tcp://127.0.0.1:1',
      '--workers', '2'], 'the cluster at --scheduler has its own workers'),
    (['--output', 'NEW', '--chunk-size', '4'], '--chunk-size sets the objects per Dask task'),
    (['--output', 'NEW', '--timeout-per-object', '0'], '--timeout-per-object must be > 0'),
    (['--output', 'NEW', '--workers', '0'], '--workers must be an integer >= 1'),
    (['--output', 'NEW', '--friction', '-1'], 'friction must be >= 0'),
    (['--output', 'NEW', '--fingers', '2', '--max-span', '1'], 'max_span limits three'),
    (['--output', 'NEW', '--part-rows', '0'], '--part-rows must be an integer >= 1'),
])
def test_bad_arguments_exit_2_and_create_nothing(tmp_path, args, words):
    (tmp_path / 'file.parquet').write_text('x')
    _foreign_folder(tmp_path / 'foreign')
    names = {'FILE': 'file.parquet', 'FOREIGN': 'foreign', 'NEW': 'new.parquet'}
    args = [str(tmp_path / names[a]) if a in names else a for a in args]
    before = sorted(os.listdir(tmp_path)), (tmp_path / 'foreign' / 'data.txt').read_text()
    out = run_batch_cli('builtin:square', *args)
    assert out.returncode == 2, out.stderr
    assert words in out.stderr and len(out.stderr.strip().splitlines()) == 1, out.stderr
    assert (sorted(os.listdir(tmp_path)), (tmp_path / 'foreign' / 'data.txt').read_text()) \
        == before


def test_missing_input_exits_2(tmp_path):
    out = run_batch_cli(str(tmp_path / 'nothing*.stl'), '--output', str(tmp_path / 't'))
    assert out.returncode == 2 and 'no file matches' in out.stderr
    out = run_batch_cli(str(tmp_path / 'nothing.stl'), '--output', str(tmp_path / 't'))
    assert out.returncode == 2 and 'no such file or directory' in out.stderr
    assert not (tmp_path / 't').exists()


def test_table_of_another_format_or_version_is_refused(tmp_path):
    table = tmp_path / 'rows'
    out = run_batch_cli('builtin:square', '--output', str(tmp_path / 'rows.jsonl'))
    assert out.returncode == 0, out.stderr
    os.rename(tmp_path / 'rows.jsonl', table)    # a JSONL table under a Parquet name
    out = run_batch_cli('builtin:square', '--output', str(table))
    assert out.returncode == 2 and "another format 'jsonl'" in out.stderr, out.stderr
    marker = table / '_grasp_batch.json'
    meta = json.loads(marker.read_text())
    meta.update(format='parquet', version=0)
    marker.write_text(json.dumps(meta))
    out = run_batch_cli('builtin:square', '--output', str(table))
    assert out.returncode == 2 and 'another schema version 0' in out.stderr, out.stderr


def _direct(path, setting, monkeypatch):
    monkeypatch.setenv('GRASP_PLANNER_THREADS', '1')
    try:
        plan = plan_grasp(load_shape(path), **setting).to_dict()
    except GraspPlanningError as exc:
        return None, str(exc)
    return flatten(plan), None


def test_rows_are_the_direct_plans(table, monkeypatch):
    rows = read_rows(table[0])
    assert len(rows) == 11
    by_name = {}
    for row in rows:
        assert set(row) == {name for name, _ in COLUMNS}
        setting = json.loads(row['setting'])
        expected, problem = _direct(row['path'], setting, monkeypatch) \
            if os.path.exists(row['path']) or row['path'].startswith('builtin:') \
            else (None, 'no such file')
        if expected is None:
            assert row['status'] == 'error' and problem.split(':')[0] in row['error']
            assert row['q1'] is None and row['contacts'] is None
        else:
            assert row['status'] == 'ok' and row['error'] is None
            for key, value in expected.items():
                if key != 'plan_ms':
                    assert row[key] == value, (row['path'], key)
        assert row['fingers'] == setting['fingers'] and row['friction'] == setting['friction']
        by_name.setdefault(os.path.basename(row['path']), []).append(row)
    square, = by_name['square.csv']
    assert square['fingers'] == 2 and math.isclose(square['chord_length'], math.sqrt(2.0))
    assert square['contacts'][2] is None and square['contacts'][0][2] is None
    assert square['vertex_count'] == 4 and square['content_hash'].startswith('sha256:')
    assert 'cannot load mesh' in by_name['corrupt.stl'][0]['error']
    assert 'collinear' in by_name['line.csv'][0]['error']
    assert by_name['missing.ply'][0]['content_hash'] is None
    assert sorted(r['fingers'] for r in by_name['box.stl']) == [2, 3]
    assert by_name['block.yaml'][0]['vertex_count'] is None


def test_summary_counts_by_status_and_lists_the_slowest(table):
    out = table[1]
    assert 'batch: 11 rows (ok 8, infeasible 0, error 3)' in out.stdout, out.stdout
    assert 'slowest:' in out.stdout and out.stdout.count(' ms  ') == 5
    assert out.stderr == ''          # no terminal: no progress bar


def test_every_field_of_the_plan_json_has_a_column():
    shapes = [(load_shape('builtin:square'), {'fingers': 2}),
              (load_shape('builtin:star'), {'criterion': 'inscribed'}),
              (load_shape('builtin:box'), {'fingers': 2, 'torsional_friction': 0.01,
                                           'candidates': 3}),
              (load_shape('builtin:cube'), {}),
              (load_shape('builtin:square'), {'fingers': 2, 'max_opening': 0.5})]
    for shape, options in shapes:
        plan = plan_grasp(shape, **options).to_dict()
        assert set(plan) <= set(PLAN_KEYS), set(plan) - set(PLAN_KEYS)
        row = flatten(plan)
        assert set(row) <= {name for name, _ in COLUMNS}
    assert plan['feasible'] is False and row['reason']


def test_parquet_and_jsonl_hold_the_same_values(tmp_path):
    rows = []
    for spec, options in (('builtin:box', {'fingers': 2, 'candidates': 2}),
                          ('builtin:square', {'fingers': 2}),
                          ('builtin:square', {'fingers': 2, 'max_opening': 0.5})):
        row = dict(empty_row(), path=spec, content_hash='h', setting=json.dumps(options))
        row.update(flatten(plan_grasp(load_shape(spec), **options).to_dict()))
        row.update(status='ok', elapsed_ms=1.0)
        rows.append(row)
    read = []
    for name in ('t.parquet', 't.jsonl'):
        table = Table(str(tmp_path / name))
        table.create()
        table.write_part(rows)
        table.close()
        read.append(read_rows(str(tmp_path / name)))
    assert read[0] == read[1] == rows
    assert len(read[0][0]['candidates']) == 2 and read[0][0]['candidates'][1]['q1'] > 0


def test_resume_skips_present_rows_and_overwrite_starts_over(tmp_path):
    (tmp_path / 'a.csv').write_text('0 0\n1 0\n0 1\n')
    out_dir = str(tmp_path / 't.jsonl')
    first = run_batch_cli(str(tmp_path), '--output', out_dir, '--workers', '1')
    assert first.returncode == 0 and 'batch: 1 rows' in first.stdout, first.stdout
    (tmp_path / 'b.csv').write_text('0 0\n2 0\n0 1\n')
    (tmp_path / 'c.csv').write_text('0 0\n1 0\n0 1\n')    # the same bytes as a.csv
    second = run_batch_cli(str(tmp_path), 'builtin:star', '--output', out_dir)
    # c.csv holds a.csv's bytes: its (hash, setting) is present, under a.csv's path.
    assert 'batch: 2 rows' in second.stdout and '2 already present' in second.stdout, \
        second.stdout
    assert len(read_rows(out_dir)) == 3
    again = run_batch_cli(str(tmp_path), '--output', out_dir, '--friction', '0.7')
    assert 'batch: 2 rows' in again.stdout           # a new setting: new rows
    before = canonical(out_dir)
    third = run_batch_cli(str(tmp_path), 'builtin:star', '--output', out_dir, '--overwrite')
    assert 'batch: 3 rows' in third.stdout and '0 already present' in third.stdout
    after = canonical(out_dir)
    assert len(after) == 3 and all(row in before for row in after)


def test_progress_bar_on_a_terminal(tmp_path):
    leader, follower = pty.openpty()
    process = subprocess.Popen(
        [sys.executable, '-m', 'grasp_planner_ros.cli', 'batch', 'builtin:square',
         'builtin:star', 'builtin:triangle', '--output', str(tmp_path / 't.jsonl'),
         '--workers', '1'], stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=follower)
    os.close(follower)
    seen = b''
    while True:
        try:
            chunk = os.read(leader, 4096)
        except OSError:       # the terminal closed with the process
            break
        if not chunk:
            break
        seen += chunk
    process.communicate(timeout=LIVE_S)
    os.close(leader)
    assert process.returncode == 0
    bar = [line for line in seen.decode().split('\r') if line.strip()][-1]
    assert '3/3' in bar and 'obj/s' in bar and 'ETA' in bar and '(ok 3)' in bar, seen


#: The table's columns, version 1, as released: a change must bump SCHEMA_VERSION.
RELEASED_COLUMNS = (
    'path', 'content_hash', 'setting', 'vertex_count', 'status', 'error', 'elapsed_ms',
    'dimension', 'fingers', 'friction', 'norm', 'criterion', 'feasible', 'reason',
    'hull_vertices', 'plan_ms', 'contacts', 'normals', 'grip_center', 'category',
    'chord_length', 'outer_side', 'inner_side', 'inscribed_side', 'q1', 'q2', 'q_inplane',
    'min_altitude', 'force_closure', 'prism_axis', 'opening', 'pose_position',
    'pose_orientation', 'upper_bound', 'certified', 'q1_category_guaranteed', 'q_torsion',
    'force_closure_point', 'candidates')


def test_the_schema_is_the_released_one_and_documented():
    from grasp_planner_ros.batch.arrow import arrow_schema
    from grasp_planner_ros.batch.schema import SCHEMA_VERSION
    import pyarrow as pa
    assert SCHEMA_VERSION == 1 and tuple(n for n, _ in COLUMNS) == RELEASED_COLUMNS
    schema = arrow_schema()
    point = pa.list_(pa.float64(), 3)
    assert schema.field('contacts').type == pa.list_(point, 3)
    assert schema.field('pose_orientation').type == pa.list_(pa.float64(), 4)
    assert schema.field('candidates').type.value_type.names == list(
        RELEASED_COLUMNS[16:-1])
    doc = open(os.path.join(os.path.dirname(__file__), '..', 'docs', 'batch.md')).read()
    section = doc.split('### Schema (version 1)')[1].split('###')[0]
    documented = [line.split('`')[1] for line in section.splitlines()
                  if line.startswith('| `')]
    assert tuple(documented) == RELEASED_COLUMNS


def test_one_setting_has_one_text_however_it_is_written(tmp_path):
    (tmp_path / 'm.jsonl').write_text(json.dumps({'path': 'builtin:square', 'fingers': 2,
                                                  'max_opening': 2}) + '\n')
    (tmp_path / 'm.csv').write_text('path,fingers,max_opening\nbuiltin:square,2,2.0\n')
    table = str(tmp_path / 't.jsonl')
    first = run_batch_cli(str(tmp_path / 'm.jsonl'), '--output', table)
    assert 'batch: 1 rows' in first.stdout, first.stderr
    for args in ([str(tmp_path / 'm.csv')],
                 ['builtin:square', '--fingers', '2', '--max-opening', '2']):
        again = run_batch_cli(*args, '--output', table)
        assert 'batch: 0 rows' in again.stdout and '1 already present' in again.stdout, \
            again.stdout + again.stderr
    unlimited = run_batch_cli('builtin:square', '--fingers', '2', '--max-opening', 'inf',
                              '--output', str(tmp_path / 'u.jsonl'))
    assert unlimited.returncode == 0, unlimited.stderr
    assert json.loads(read_rows(str(tmp_path / 'u.jsonl'))[0]['setting'])['max_opening'] \
        is None


@pytest.mark.parametrize('text, words', [
    ('path,max_opening\nx.stl,-inf\n', 'max_opening must be a finite number >= 0'),
    ('path,fingers,fingers\nx.stl,2,3\n', "column 'fingers' appears twice"),
])
def test_more_bad_manifests_exit_2(tmp_path, text, words):
    (tmp_path / 'm.csv').write_text(text)
    out = run_batch_cli(str(tmp_path / 'm.csv'), '--fingers', '2', '--output',
                        str(tmp_path / 't'))
    assert out.returncode == 2 and words in out.stderr, out.stderr
    assert not (tmp_path / 't').exists()


def test_a_manifest_with_a_byte_order_mark_is_a_manifest(tmp_path):
    (tmp_path / 'm.csv').write_bytes('\ufeffpath,fingers\nbuiltin:square,2\n'.encode('utf-8'))
    items = expand_inputs([str(tmp_path / 'm.csv')])
    assert [(i.path, i.overrides) for i in items] == [('builtin:square', {'fingers': 2})]


def test_a_glob_or_folder_search_skips_batch_tables(tmp_path):
    (tmp_path / 'a.csv').write_text('0 0\n1 0\n0 1\n')
    table = str(tmp_path / 't.parquet')
    for _ in range(2):
        out = run_batch_cli(str(tmp_path / '**' / '*'), str(tmp_path), '--output', table)
        assert out.returncode == 0, out.stderr
    assert [os.path.basename(r['path']) for r in read_rows(table)] == ['a.csv']


def test_a_table_with_a_broken_part_exits_2(tmp_path):
    table = tmp_path / 't.jsonl'
    assert run_batch_cli('builtin:square', '--output', str(table)).returncode == 0
    (table / 'part-000009.jsonl').write_text('{"path": "x"\n')
    out = run_batch_cli('builtin:star', '--output', str(table))
    assert out.returncode == 2 and 'holds a part that is not a table part' in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1


def test_overwrite_removes_only_the_table_own_files(tmp_path):
    table = tmp_path / 't.jsonl'
    assert run_batch_cli('builtin:square', '--output', str(table)).returncode == 0
    (table / 'notes.md').write_text('mine')
    out = run_batch_cli('builtin:star', '--output', str(table), '--overwrite')
    assert out.returncode == 0, out.stderr
    assert (table / 'notes.md').read_text() == 'mine'
    assert [r['path'] for r in read_rows(str(table))] == ['builtin:star']


@pytest.mark.skipif(not hasattr(os, 'mkfifo'), reason='needs a named pipe')
def test_a_named_pipe_is_an_error_row_not_a_hang(tmp_path):
    os.mkfifo(tmp_path / 'pipe.xyz')
    table = str(tmp_path / 't.jsonl')
    out = run_batch_cli(str(tmp_path / 'pipe.xyz'), 'builtin:square', '--output', table)
    assert out.returncode == 0, out.stderr
    rows = {os.path.basename(r['path']): r for r in read_rows(table)}
    assert rows['pipe.xyz']['error'].startswith('not a regular file')
