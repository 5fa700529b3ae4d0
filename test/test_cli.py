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

"""The grasp-planner command line, run as a real subprocess."""

import json
import math
import subprocess
import sys

import numpy as np
from oracles import chord_oracle, triangle_oracle
import pytest


PLANAR_KEYS = {'dimension', 'fingers', 'friction', 'norm', 'contacts', 'normals',
               'grip_center', 'category', 'q1', 'q2', 'force_closure', 'hull_vertices',
               'elapsed_ms',
               'opening', 'grasp_pose', 'upper_bound', 'certified', 'q1_category_guaranteed',
               'criterion', 'q_inplane', 'min_altitude', 'feasible'}
#: Longest run of one CLI subprocess (s).  Generous, so the tests do not depend on a fast
#: machine: each run pays the Python, numpy, scipy and trimesh imports, on a machine that
#: may be 2-3x slower and shared.
TIMEOUT_S = 120.0


def run_cli(*args):
    return subprocess.run([sys.executable, '-m', 'grasp_planner_ros.cli', *args],
                          capture_output=True, text=True, timeout=TIMEOUT_S)


def plan_json(*args):
    out = run_cli('plan', *args, '--format', 'json')
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


def _no_nan(value):
    if isinstance(value, float):
        return math.isfinite(value)
    if isinstance(value, list):
        return all(_no_nan(v) for v in value)
    return True


@pytest.mark.parametrize('name', ['square', 'triangle', 'ellipse', 'star', 'circle', 'lshape'])
@pytest.mark.parametrize('fingers', ['2', '3'])
def test_builtins_json(name, fingers):
    data = plan_json(f'builtin:{name}', '--fingers', fingers)
    extra = {'chord_length'} if fingers == '2' else {'outer_side', 'inner_side'}
    assert set(data) == PLANAR_KEYS | extra
    assert data['dimension'] == 2 and data['fingers'] == int(fingers)
    assert all(_no_nan(v) for v in data.values())
    for n in data['normals']:
        assert math.hypot(*n) == pytest.approx(1.0)


def test_known_builtin_answers():
    assert plan_json('builtin:triangle')['outer_side'] == pytest.approx(2.0, rel=1e-12)
    square = plan_json('builtin:square', '--fingers', '2')
    assert square['chord_length'] == pytest.approx(math.sqrt(2.0), rel=1e-12)
    assert square['q1'] == pytest.approx(0.5)                  # min(1, mu) with mu = 0.5
    assert square['q2'] == pytest.approx(0.5 * 0.5 * math.sqrt(2.0), rel=1e-9)   # mu d / 2
    linf = plan_json('builtin:square', '--fingers', '2', '--norm', 'linf', '--friction', '0.3')
    assert linf['q1'] == pytest.approx(min(1.0, 2 * math.sin(math.atan(0.3))), rel=1e-9)


def test_text_output_and_help():
    out = run_cli('plan', 'builtin:star')
    assert out.returncode == 0
    assert 'equilateral' in out.stdout and 'Q1' in out.stdout
    for args in (['--help'], ['plan', '--help']):
        out = run_cli(*args)
        assert out.returncode == 0
        assert 'usage' in out.stdout.lower()
    assert '--friction' in run_cli('plan', '--help').stdout


def test_csv_with_header_and_whitespace_text(tmp_path):
    rng = np.random.default_rng(3)
    pts = rng.normal(size=(25, 2))
    csv = tmp_path / 'poly.csv'
    csv.write_text('x,y\n' + '\n'.join(f'{x!r},{y!r}' for x, y in pts.tolist()) + '\n')
    txt = tmp_path / 'poly.txt'
    txt.write_text('# comment\n' + '\n'.join(f'{x!r}   {y!r}' for x, y in pts.tolist()) + '\n')
    for path in (csv, txt):
        data = plan_json(str(path), '--fingers', '3')
        assert data['outer_side'] == pytest.approx(triangle_oracle(pts), rel=1e-9)
    data = plan_json(str(csv), '--fingers', '2')
    assert data['chord_length'] == pytest.approx(chord_oracle(pts), rel=1e-9)


def test_json_list_object_and_npy(tmp_path):
    pts = [[0.0, 0.0], [4.0, 0.0], [4.0, 3.0], [0.0, 3.0]]
    (tmp_path / 'a.json').write_text(json.dumps(pts))
    (tmp_path / 'b.json').write_text(json.dumps({'points': pts}))
    np.save(tmp_path / 'c.npy', np.array(pts))
    for name in ('a.json', 'b.json', 'c.npy'):
        data = plan_json(str(tmp_path / name), '--fingers', '2')
        assert data['chord_length'] == pytest.approx(5.0)


def test_plot_writes_png(tmp_path):
    for fingers in ('2', '3'):
        png = tmp_path / f'g{fingers}.png'
        out = run_cli('plan', 'builtin:star', '--fingers', fingers, '--plot', str(png))
        assert out.returncode == 0, out.stderr
        assert png.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'


def _bad_files(tmp_path):
    (tmp_path / 'rows.csv').write_text('x,y\n1,2\n3,four\n')
    (tmp_path / 'cols.csv').write_text('1,2,3,4\n')
    (tmp_path / 'few.csv').write_text('0,0\n1,1\n')
    (tmp_path / 'line.csv').write_text('0,0\n1,1\n2,2\n5,5\n')
    (tmp_path / 'nan.csv').write_text('0,0\n1,0\nnan,1\n')
    (tmp_path / 'inf.csv').write_text('0,0\n1,0\ninf,1\n')
    (tmp_path / 'bad.json').write_text('{"points": [[0, 0], [1]]}')
    (tmp_path / 'broken.json').write_text('[[0, 0], ')
    (tmp_path / 'empty.txt').write_text('')
    (tmp_path / 'binary.csv').write_bytes(b'\xff\xfe\x00garbage')
    return {
        'missing': ([str(tmp_path / 'nope.csv')], 'no such file'),
        'unparsable': ([str(tmp_path / 'rows.csv')], 'cannot parse'),
        'columns': ([str(tmp_path / 'cols.csv')], 'columns'),
        'too few': ([str(tmp_path / 'few.csv')], 'at least 3 distinct'),
        'collinear': ([str(tmp_path / 'line.csv')], 'collinear'),
        'nan': ([str(tmp_path / 'nan.csv')], 'NaN or infinite'),
        'inf': ([str(tmp_path / 'inf.csv')], 'NaN or infinite'),
        'bad json point': ([str(tmp_path / 'bad.json')], 'point 1'),
        'broken json': ([str(tmp_path / 'broken.json')], 'invalid JSON'),
        'empty': ([str(tmp_path / 'empty.txt')], 'no points'),
        'binary': ([str(tmp_path / 'binary.csv')], 'cannot read'),
        'directory': ([str(tmp_path)], 'directory'),
        'builtin': (['builtin:dodecagon'], 'unknown builtin'),
        'friction': (['builtin:square', '--friction', '-1'], 'friction'),
        'friction nan': (['builtin:square', '--friction', 'nan'], 'friction'),
        'fingers': (['builtin:square', '--fingers', '4'], 'fingers'),
        'norm': (['builtin:square', '--norm', 'l2'], 'norm'),
    }


def test_bad_input_exits_2_with_one_line(tmp_path):
    for label, (args, needle) in _bad_files(tmp_path).items():
        out = run_cli('plan', *args)
        assert out.returncode == 2, (label, out.stdout, out.stderr)
        assert 'Traceback' not in out.stderr, label
        lines = [line for line in out.stderr.splitlines() if line.strip()]
        assert needle in lines[-1], (label, out.stderr)
        if not label.startswith(('fingers', 'norm')):   # argparse prints usage first
            assert len(lines) == 1, (label, out.stderr)
        assert out.stdout == '', label


def test_large_offset_and_tiny_shape(tmp_path):
    pts = np.array([[0.0, 0.0], [3.0, 0.0], [3.0, 1.0], [1.0, 2.0], [0.0, 1.0]])
    for scale, offset in ((1.0, 1e9), (1e-9, 0.0)):
        path = tmp_path / f's{scale}.csv'
        p = pts * scale + offset
        path.write_text('\n'.join(f'{x!r} {y!r}' for x, y in p.tolist()))
        data = plan_json(str(path))
        assert data['outer_side'] == pytest.approx(triangle_oracle(pts) * scale, rel=1e-6)
        assert all(_no_nan(v) for v in data.values())


def test_ros_commands_are_listed_and_dispatched():
    top = run_cli('--help')
    assert top.returncode == 0 and 'bag' in top.stdout and 'replay' in top.stdout
    bag = run_cli('bag', '--help')
    assert bag.returncode == 0, bag.stderr
    assert 'grasp-planner bag' in bag.stdout and '--friction' in bag.stdout
    assert '--mesh-frame-id' in bag.stdout and '--planarity-tolerance' in bag.stdout
    replay = run_cli('replay', '--help')
    assert replay.returncode == 0 and '--rate' in replay.stdout


def test_ros_command_without_ros_is_a_one_line_error():
    # Importing a module whose sys.modules entry is None raises ImportError: as if the
    # [bag] extra were not installed.
    probe = ("import sys; sys.modules['rosbags'] = None\n"
             'from grasp_planner_ros.cli import main\n'
             "sys.exit(main(['bag', 'in.mcap', 'out']))\n")
    out = subprocess.run([sys.executable, '-c', probe], capture_output=True, text=True,
                         timeout=TIMEOUT_S)
    assert out.returncode == 2, out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and 'Traceback' not in out.stderr, out.stderr
    assert lines[0].startswith('grasp-planner: error: bag needs the ROS side')
    assert '[bag] extras' in lines[0]


def test_inscribed_criterion_json():
    data = plan_json('builtin:triangle', '--criterion', 'inscribed', '--norm', 'linf')
    assert set(data) == PLANAR_KEYS | {'outer_side', 'inner_side', 'inscribed_side'}
    assert data['criterion'] == 'inscribed'
    # The largest equilateral triangle inscribed in an equilateral triangle is itself.
    assert data['inscribed_side'] == pytest.approx(1.0, rel=1e-12)
    assert data['opening'] == data['inscribed_side'] and data['certified'] is True
    assert data['min_altitude'] == pytest.approx(math.sqrt(3.0) / 2.0, rel=1e-12)
    assert data['q_inplane'] == pytest.approx(0.5 * math.sqrt(3.0) / 2.0, rel=1e-12)
    text = run_cli('plan', 'builtin:triangle', '--criterion', 'inscribed')
    assert text.returncode == 0 and 'inscribed equilateral triangle, side 1' in text.stdout
    assert 'q_inplane' in text.stdout


def test_primitive_files_are_planned(tmp_path):
    box = tmp_path / 'box.yaml'
    box.write_text('type: box\ndimensions: [0.3, 0.2, 0.1]\n')
    data = plan_json(str(box))
    assert data['dimension'] == 3 and data['certified'] is True
    sphere = tmp_path / 'sphere.json'
    sphere.write_text(json.dumps({'type': 'sphere', 'dimensions': [0.5]}))
    data = plan_json(str(sphere))
    assert data['outer_side'] == pytest.approx(2.0 * math.sqrt(3.0) * 0.5, rel=1e-12)


@pytest.mark.parametrize('args,words', [
    (['builtin:square', '--criterion', 'largest'], 'invalid choice'),
    (['builtin:square', '--criterion', 'inscribed', '--fingers', '2'], 'needs fingers=3'),
    (['PRIMITIVE', ], 'radius'),
])
def test_bad_criterion_and_primitives_exit_2(tmp_path, args, words):
    bad = tmp_path / 'bad.yaml'
    bad.write_text('type: sphere\ndimensions: [-1.0]\n')
    out = run_cli('plan', *[str(bad) if a == 'PRIMITIVE' else a for a in args])
    assert out.returncode == 2
    assert words in out.stderr and 'Traceback' not in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1 or 'usage' in out.stderr
