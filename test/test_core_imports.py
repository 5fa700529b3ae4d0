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
The layout rule: ``core/`` and ``batch/`` are ROS-free, and so is the package's import.

Statically, every file under ``core/`` and ``batch/`` is parsed and may not import rclpy, a
message or service package, rosbags, ament_index_python or ``grasp_planner_ros.ros``
(absolutely or relatively), not even lazily inside a function or a ``try``.  Dynamically, a
fresh Python that imports ``grasp_planner_ros`` or runs ``grasp-planner plan`` loads no ROS
module.
Both checkers are tested on inputs that break the rule, so they can fail.
"""

import ast
import os
import re
import subprocess
import sys

import pytest

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PACKAGE = 'grasp_planner_ros'
CORE = os.path.join(REPO, PACKAGE, 'core')
#: The ROS-free subpackages: the core and the batch tool built on it.
ROS_FREE = (CORE, os.path.join(REPO, PACKAGE, 'batch'))

#: Top-level modules the core must not import: ROS client library, interfaces, tooling.
FORBIDDEN_ROOTS = {'rclpy', 'rosbags', 'ament_index_python', 'rcl_interfaces',
                   'builtin_interfaces', 'rosidl_runtime_py', 'rpyutils', 'launch',
                   'launch_ros'}
#: Suffixes of ROS interface packages (geometry_msgs, std_srvs, ...).
FORBIDDEN_SUFFIXES = ('_msgs', '_srvs', '_interfaces')
#: The ROS side of this package.
FORBIDDEN_PACKAGE = f'{PACKAGE}.ros'

#: Longest run of one probe subprocess (s): generous, so a loaded machine cannot fail it;
#: each pays the numpy and scipy imports, and the CLI probe plans a square.
PROBE_TIMEOUT_S = 120.0

# Cython sources are not Python: their import lines are matched instead of parsed.
_CYTHON_IMPORT = re.compile(r'^\s*(?:from\s+(\.*[\w.]*)\s+c?import\b|c?import\s+([\w.]+))',
                            re.MULTILINE)


def is_forbidden(module):
    """Whether the absolute module name *module* breaks the layout rule."""
    root = module.split('.')[0]
    return (root in FORBIDDEN_ROOTS or root.endswith(FORBIDDEN_SUFFIXES)
            or module == FORBIDDEN_PACKAGE or module.startswith(FORBIDDEN_PACKAGE + '.'))


def _absolute(module, level, package):
    """Resolve a relative import of *level* dots in *package* (a dotted name)."""
    if level == 0:
        return module or ''
    base = package.split('.')[:len(package.split('.')) - level + 1]
    return '.'.join(base + ([module] if module else []))


def imported_modules(source, package, filename='<string>'):
    """
    Return ``(line, absolute module)`` of every import in Python *source*.

    *package* is the dotted package the source belongs to (for relative imports).  ``from
    X import a, b`` gives X and X.a, X.b (a name may be a submodule); calls of
    ``importlib.import_module`` or ``__import__`` with a constant name count too.
    """
    found = []
    for node in ast.walk(ast.parse(source, filename=filename)):
        if isinstance(node, ast.Import):
            found += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = _absolute(node.module, node.level, package)
            found.append((node.lineno, base))
            found += [(node.lineno, f'{base}.{alias.name}') for alias in node.names]
        elif isinstance(node, ast.Call) and _is_import_call(node):
            found.append((node.lineno, _absolute(node.args[0].value.lstrip('.'),
                                                 _dots(node.args[0].value), package)))
    return found


def _dots(name):
    return len(name) - len(name.lstrip('.'))


def _is_import_call(node):
    func = node.func
    name = getattr(func, 'attr', getattr(func, 'id', None))
    return (name in ('import_module', '__import__') and node.args
            and isinstance(node.args[0], ast.Constant) and isinstance(node.args[0].value, str))


def cython_imports(source, package):
    """Return ``(line, absolute module)`` of the import lines of a .pyx or .pxd source."""
    found = []
    for match in _CYTHON_IMPORT.finditer(source):
        name = match.group(1) if match.group(1) is not None else match.group(2)
        line = source.count('\n', 0, match.start()) + 1
        found.append((line, _absolute(name.lstrip('.'), _dots(name), package)))
    return found


def violations(source, package, filename='<string>', cython=False):
    """Return ``'file:line imports module'`` for every forbidden import in *source*."""
    pairs = cython_imports(source, package) if cython else imported_modules(
        source, package, filename)
    return [f'{filename}:{line} imports {module}' for line, module in pairs
            if is_forbidden(module)]


def _core_files():
    for top in ROS_FREE:
        for folder, _, names in os.walk(top):
            for name in sorted(names):
                if name.endswith(('.py', '.pyx', '.pxd')):
                    yield os.path.join(folder, name)


def _package_of(path):
    rel = os.path.relpath(os.path.dirname(path), REPO)
    return '.'.join(rel.split(os.sep))


# -- the checker can fail ------------------------------------------------------------------

@pytest.mark.parametrize('source', [
    'import rclpy',
    'import rclpy.node as rn',
    'from rclpy.node import Node',
    'from geometry_msgs.msg import Pose',
    'from std_srvs.srv import Trigger',
    'from rcl_interfaces.msg import ParameterDescriptor',
    'import rosbags.rosbag2',
    'from ament_index_python.packages import get_package_share_directory',
    'from grasp_planner_ros.ros import node',
    'import grasp_planner_ros.ros.params',
    'from ..ros import conversions',
    'from ..ros.params import PlannerConfig',
    'from .. import ros',
    'from ... import ros',              # from grasp_planner_ros/core/prism/
    'def f():\n    try:\n        import rclpy\n    except ImportError:\n        pass',
    'import importlib\nimportlib.import_module("rclpy")',
    '__import__("visualization_msgs.msg")',
])
def test_checker_finds_forbidden_imports(source):
    package = f'{PACKAGE}.core.prism' if 'from ...' in source else f'{PACKAGE}.core'
    assert violations(source, package), source


@pytest.mark.parametrize('source', [
    'import numpy as np',
    'from . import planar',
    'from .errors import GraspPlanningError',
    'from ..core import hull',
    'from .. import core',
    'import rosy',                       # not a ROS package, only a similar name
    'from grasp_planner_ros.core.result import GraspResult',
    'from grasp_planner_ros.rosetta import x',
])
def test_checker_allows_the_core_own_imports(source):
    assert violations(source, f'{PACKAGE}.core') == [], source


def test_cython_checker():
    prism = f'{PACKAGE}.core.prism'
    for bad in ('import rclpy', 'cimport rclpy', 'from ...ros cimport params',
                'from geometry_msgs.msg import Pose'):
        assert len(violations(bad + '\n', prism, cython=True)) == 1, bad
    good = ('# cython: boundscheck=False\ncimport numpy as cnp\n'
            'from libc.math cimport sqrt\nfrom ._closed_forms cimport procrustes\n')
    assert violations(good, prism, cython=True) == []


# -- the rule holds for every file under core/ -------------------------------------------

def test_core_tree_is_found():
    files = list(_core_files())
    assert any(f.endswith(os.path.join('core', 'planner.py')) for f in files)
    assert any(os.sep + 'prism' + os.sep in f for f in files)
    assert any(f.endswith(os.path.join('batch', 'command.py')) for f in files)


@pytest.mark.parametrize('path', list(_core_files()),
                         ids=[os.path.relpath(p, os.path.dirname(CORE))
                              for p in _core_files()])
def test_core_file_imports_nothing_of_ros(path):
    with open(path, encoding='utf-8') as stream:
        source = stream.read()
    found = violations(source, _package_of(path), os.path.relpath(path, REPO),
                       cython=not path.endswith('.py'))
    assert found == [], 'the core must not import ROS:\n' + '\n'.join(found)


# -- and at run time -------------------------------------------------------------------------

def _loaded_modules(args):
    """Return the modules a fresh ``python -X importtime ARGS`` imported, in order."""
    done = subprocess.run([sys.executable, '-X', 'importtime', *args], capture_output=True,
                          text=True, timeout=PROBE_TIMEOUT_S, cwd=REPO)
    assert done.returncode == 0, done.stderr[-2000:]
    return [line.rsplit('|', 1)[1].strip() for line in done.stderr.splitlines()
            if line.startswith('import time:') and '|' in line]


def _ros_modules(modules):
    return sorted({m for m in modules if is_forbidden(m)})


@pytest.mark.parametrize('args', [
    ['-c', 'import grasp_planner_ros'],
    ['-c', 'import grasp_planner_ros.core.prism, grasp_planner_ros.core.shapes'],
    ['-m', 'grasp_planner_ros.cli', 'plan', 'builtin:square'],
    ['-m', 'grasp_planner_ros.cli', 'plan', 'builtin:cube', '--format', 'json'],
], ids=['import', 'core', 'cli plan 2-D', 'cli plan 3-D'])
def test_run_time_loads_no_ros_module(args):
    modules = _loaded_modules(args)
    assert 'grasp_planner_ros' in modules
    assert _ros_modules(modules) == []


def test_run_time_probe_can_fail():
    modules = _loaded_modules(['-c', 'import grasp_planner_ros, rclpy'])
    assert 'rclpy' in _ros_modules(modules)
