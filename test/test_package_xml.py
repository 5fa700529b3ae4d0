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
package.xml: format 3, parsed and validated as colcon does, every import declared.

The format 3 XSD is not available offline, so the check uses catkin_pkg (the parser
colcon-ros itself uses; an invalid file makes colcon silently build a plain Python
package) plus the structural rules of REP 149 that matter here.
"""

import ast
import os
import re
import sys

from catkin_pkg.package import parse_package
from lxml import etree
import pytest

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PACKAGE_XML = os.path.join(REPO, 'package.xml')

#: Python top-level module -> rosdep key (or ROS package) that provides it.
ROSDEP = {
    'rclpy': 'rclpy',
    'rcl_interfaces': 'rcl_interfaces',
    'builtin_interfaces': 'builtin_interfaces',
    'std_msgs': 'std_msgs',
    'std_srvs': 'std_srvs',
    'geometry_msgs': 'geometry_msgs',
    'shape_msgs': 'shape_msgs',
    'visualization_msgs': 'visualization_msgs',
    'rosgraph_msgs': 'rosgraph_msgs',
    'sensor_msgs': 'sensor_msgs',
    'diagnostic_msgs': 'diagnostic_msgs',
    'ament_index_python': 'ament_index_python',
    'launch': 'launch',
    'launch_ros': 'launch_ros',
    'numpy': 'python3-numpy',
    'scipy': 'python3-scipy',
    'trimesh': 'python3-trimesh-pip',
    'matplotlib': 'python3-matplotlib',
    'yaml': 'python3-yaml',
    'rosbags': 'python3-rosbags-pip',
    'pyarrow': 'python3-pyarrow-pip',
    'dask': 'python3-dask-pip',
    'distributed': 'python3-distributed-pip',
    'pytest': 'python3-pytest',
    'hypothesis': 'python3-hypothesis',
    'lxml': 'python3-lxml',
    'catkin_pkg': 'python3-catkin-pkg',
    'ament_flake8': 'ament_flake8',
    'ament_pep257': 'ament_pep257',
    'setuptools': 'python3-setuptools',
    'Cython': 'cython3',
    'cython': 'cython3',
    'wheel': 'python3-wheel',
}
#: Local modules: the package itself and the helper modules beside tests and benchmarks.
LOCAL = {'grasp_planner_ros'} | {
    os.path.splitext(name)[0] for folder in ('test', 'benchmarks')
    if os.path.isdir(os.path.join(REPO, folder))
    for name in os.listdir(os.path.join(REPO, folder)) if name.endswith('.py')}
#: Folders whose code ships (exec_depend) and folders that only run in tests.
EXEC_DIRS = ('grasp_planner_ros', 'launch')
TEST_DIRS = ('test', 'benchmarks', 'docs')


def _imports(folder):
    found = {}
    root = os.path.join(REPO, folder)
    for dirpath, dirs, files in os.walk(root):
        dirs[:] = [d for d in dirs if not d.startswith(('.', '_'))]
        for name in files:
            if not name.endswith('.py'):
                continue
            path = os.path.join(dirpath, name)
            with open(path, encoding='utf-8') as stream:
                tree = ast.parse(stream.read(), filename=path)
            for node in ast.walk(tree):
                if isinstance(node, ast.Import):
                    mods = [a.name for a in node.names]
                elif isinstance(node, ast.ImportFrom) and node.level == 0:
                    mods = [node.module]
                else:
                    continue
                for mod in mods:
                    top = mod.split('.')[0]
                    if top not in sys.stdlib_module_names and top not in LOCAL:
                        found.setdefault(top, os.path.relpath(path, REPO))
    return found


def _declared(*tags):
    root = etree.parse(PACKAGE_XML).getroot()
    return {e.text.strip() for tag in tags for e in root.iter(tag)}


def test_format3_and_valid_for_colcon():
    root = etree.parse(PACKAGE_XML).getroot()
    assert root.tag == 'package' and root.get('format') == '3'
    pkg = parse_package(PACKAGE_XML)
    pkg.validate()                       # raises InvalidPackage, e.g. on a bad e-mail
    assert pkg.name == 'grasp_planner_ros'
    assert pkg.get_build_type() == 'ament_python'
    assert pkg.licenses and pkg.maintainers


def test_version_matches_setup_py():
    setup = open(os.path.join(REPO, 'setup.py'), encoding='utf-8').read()
    assert f"version='{parse_package(PACKAGE_XML).version}'" in setup


@pytest.mark.parametrize('folder', EXEC_DIRS)
def test_runtime_imports_are_exec_depends(folder):
    declared = _declared('exec_depend', 'depend')
    for module, where in sorted(_imports(folder).items()):
        assert module in ROSDEP, f'{where}: import {module} has no rosdep key in this test'
        assert ROSDEP[module] in declared, f'{where}: {ROSDEP[module]} not an exec_depend'


@pytest.mark.parametrize('folder', TEST_DIRS)
def test_test_imports_are_declared(folder):
    declared = _declared('exec_depend', 'depend', 'test_depend')
    for module, where in sorted(_imports(folder).items()):
        assert module in ROSDEP, f'{where}: import {module} has no rosdep key in this test'
        assert ROSDEP[module] in declared, f'{where}: {ROSDEP[module]} not declared'


def test_build_requirements_are_build_depends():
    """pyproject.toml's [build-system] requires and setup.py's imports, for rosdep too."""
    with open(os.path.join(REPO, 'pyproject.toml'), encoding='utf-8') as stream:
        text = stream.read()
    block = re.search(r'\[build-system\].*?requires\s*=\s*\[(.*?)\]', text, re.S)
    assert block, 'pyproject.toml has no [build-system] requires'
    names = {re.split(r'[<>=!~ ;\[]', item.strip().strip('"\''))[0]
             for item in block.group(1).split(',') if item.strip()}
    with open(os.path.join(REPO, 'setup.py'), encoding='utf-8') as stream:
        tree = ast.parse(stream.read())
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.level == 0:
            top = node.module.split('.')[0]
            if top not in sys.stdlib_module_names:
                names.add(top)
    declared = _declared('build_depend', 'buildtool_depend', 'depend')
    assert {'setuptools', 'cython'} <= {n.lower() for n in names}
    for name in sorted(names):
        assert name in ROSDEP, f'build requirement {name} has no rosdep key in this test'
        assert ROSDEP[name] in declared, f'{ROSDEP[name]} ({name}) not a build_depend'
