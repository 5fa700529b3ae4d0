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
One ``colcon build`` in a temporary workspace: a real ament_python install space.

Slow (tens of seconds), marked ``slow`` but run by default; one build serves every check.
"""

import json
import os
import shutil
import subprocess
import sys

from proc_helpers import interrupt
import pytest

# ros_helpers sets ROS_DOMAIN_ID and localhost-only discovery on import.
import ros_helpers
from ros_helpers import EXIT_TIMEOUT, Probe, Ros, STARTUP_TIMEOUT, unique_namespace

pytestmark = pytest.mark.slow

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PKG = 'grasp_planner_ros'
#: What a colcon build of the package needs from the source tree.
SOURCES = ['package.xml', 'setup.py', 'setup.cfg', 'resource', PKG, 'config', 'launch',
           'LICENSE']
#: Longest colcon build allowed.  A cold build compiles the Cython kernels with -O3 (minutes
#: on a loaded two-core machine); generous, because the test must not depend on a fast
#: machine, and the wait ends when colcon does.
BUILD_TIMEOUT = 900.0
#: The workspace's copy of the default config differs here, to prove the node read it.
FRICTION_IN_WORKSPACE = 0.375
assert ros_helpers.TIMEOUT > 0


def _colcon():
    found = shutil.which('colcon', path=os.path.dirname(sys.executable))
    if found is None:
        pytest.skip('colcon is not installed beside this Python')
    return found


@pytest.fixture(scope='module')
def workspace(tmp_path_factory):
    ws = tmp_path_factory.mktemp('ws')
    src = ws / 'src' / PKG
    src.mkdir(parents=True)
    for name in SOURCES:
        path = os.path.join(REPO, name)
        if os.path.isdir(path):
            shutil.copytree(path, src / name,
                            ignore=shutil.ignore_patterns('__pycache__', '*.egg-info'))
        elif os.path.exists(path):
            shutil.copy2(path, src / name)
    config = src / 'config' / 'grasp_planner.yaml'
    text = config.read_text()
    assert 'friction_coefficient: 0.5\n' in text
    config.write_text(text.replace('friction_coefficient: 0.5\n',
                                   f'friction_coefficient: {FRICTION_IN_WORKSPACE}\n'))
    env = os.environ.copy()
    env['PATH'] = os.path.dirname(sys.executable) + os.pathsep + env.get('PATH', '')
    listing = subprocess.run([_colcon(), 'list', '--base-paths', 'src'], cwd=ws, env=env,
                             capture_output=True, text=True, timeout=BUILD_TIMEOUT)
    build = subprocess.run([_colcon(), 'build', '--base-paths', 'src',
                            '--event-handlers', 'console_direct-'], cwd=ws, env=env,
                           capture_output=True, text=True, timeout=BUILD_TIMEOUT)
    assert build.returncode == 0, build.stdout + build.stderr
    return ws, listing.stdout


def test_colcon_sees_an_ament_python_package(workspace):
    _, listing = workspace
    fields = listing.split()
    assert fields[0] == PKG and '(ros.ament_python)' in fields, listing


def test_install_layout(workspace):
    ws, _ = workspace
    prefix = ws / 'install' / PKG
    assert os.access(prefix / 'lib' / PKG / 'grasp_planner', os.X_OK)
    share = prefix / 'share' / PKG
    for rel in ('package.xml', 'config/grasp_planner.yaml', 'launch/grasp_planner.launch.py'):
        assert (share / rel).is_file(), rel
    assert (prefix / 'share' / 'ament_index' / 'resource_index' / 'packages' / PKG).is_file()


def test_installed_node_finds_its_config_and_serves(workspace):
    ws, _ = workspace
    ns = unique_namespace('colcon')
    exe = ws / 'install' / PKG / 'lib' / PKG / 'grasp_planner'
    command = (f'source {ws}/install/setup.bash && '
               f'exec {exe} --ros-args -r __ns:={ns}')
    proc = subprocess.Popen(['bash', '-c', command], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=os.environ.copy())
    ros = Ros()
    try:
        probe = ros.add(Probe(ros.context, ns))
        # STARTUP_TIMEOUT (ros_helpers) is generous: a fresh install space has no caches.
        assert probe.wait_connected(STARTUP_TIMEOUT), 'installed node not discovered'
        values = probe.get_parameters('default_config_file', 'friction_coefficient')
        share = str(ws / 'install' / PKG / 'share' / PKG)
        assert values['default_config_file'] == os.path.join(share, 'config',
                                                             'grasp_planner.yaml')
        assert values['friction_coefficient'] == FRICTION_IN_WORKSPACE
        response = probe.plan()
        assert response is not None and not response.success
        assert probe.set_parameters(mesh_file='builtin:square')[0].successful
        response = probe.plan()
        assert response.success, response.message
        assert json.loads(response.message)['friction'] == FRICTION_IN_WORKSPACE
    finally:
        ros.close()
        code, out, err = interrupt(proc, EXIT_TIMEOUT)
    assert code == 0, err
    assert 'Traceback' not in out + err
    # The module came from the install space, not from the source checkout.
    assert f'{ws}/install' in values['default_config_file']
