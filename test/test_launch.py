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

"""The launch file, read with ``ast`` (the ``launch`` packages do not exist here)."""

import ast
import glob
import importlib
import os

from lxml import etree
import yaml

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
LAUNCH = os.path.join(REPO, 'launch', 'grasp_planner.launch.py')


def _tree(path):
    with open(path, encoding='utf-8') as stream:
        return ast.parse(stream.read(), filename=path)


def _calls(tree, name):
    return [n for n in ast.walk(tree) if isinstance(n, ast.Call)
            and getattr(n.func, 'id', getattr(n.func, 'attr', None)) == name]


def _keywords(call):
    return {k.arg: k.value for k in call.keywords}


def _console_scripts():
    """``name -> module:function`` from setup.py's entry_points, read with ast."""
    scripts = {}
    for const in ast.walk(_tree(os.path.join(REPO, 'setup.py'))):
        if isinstance(const, ast.Constant) and isinstance(const.value, str) \
                and '=' in const.value and ':' in const.value:
            name, target = (s.strip() for s in const.value.split('=', 1))
            scripts[name] = target
    return scripts


def test_launch_file_defines_generate_launch_description():
    tree = _tree(LAUNCH)
    names = [f.name for f in tree.body if isinstance(f, ast.FunctionDef)]
    assert 'generate_launch_description' in names


def test_node_package_and_executable_exist():
    (node,) = _calls(_tree(LAUNCH), 'Node')
    kw = _keywords(node)
    package = kw['package'].value
    executable = kw['executable'].value
    name = etree.parse(os.path.join(REPO, 'package.xml')).findtext('name')
    assert package == name
    scripts = _console_scripts()
    assert executable in scripts, f'{executable} is not a console script of setup.py'
    module, function = scripts[executable].split(':')
    assert callable(getattr(importlib.import_module(module), function))
    assert kw['name'].value == 'grasp_planner'


def test_config_file_exists_is_installed_and_valid():
    tree = _tree(LAUNCH)
    (share,) = _calls(tree, 'get_package_share_directory')
    assert share.args[0].value == 'grasp_planner_ros'
    (join,) = [c for c in _calls(tree, 'join') if share in c.args]
    parts = [a.value for a in join.args[1:]]
    rel = os.path.join(*parts)
    path = os.path.join(REPO, rel)
    assert os.path.isfile(path), f'launch file names missing {rel}'
    # setup.py installs config/*.yaml into share/<pkg>/config.
    assert rel in [os.path.relpath(p, REPO) for p in glob.glob(os.path.join(REPO,
                                                                            'config/*.yaml'))]
    setup_text = open(os.path.join(REPO, 'setup.py'), encoding='utf-8').read()
    assert "glob('config/*.yaml')" in setup_text and "glob('launch/*.launch.py')" in setup_text
    with open(path, encoding='utf-8') as stream:
        data = yaml.safe_load(stream)
    from grasp_planner_ros.ros.params import PARAMETER_FIELDS
    assert set(data['/**']['ros__parameters']) == set(PARAMETER_FIELDS)


def test_launch_arguments_are_used():
    tree = _tree(LAUNCH)
    declared = {c.args[0].value for c in _calls(tree, 'DeclareLaunchArgument')}
    used = {c.args[0].value for c in _calls(tree, 'LaunchConfiguration')}
    assert declared == used == {'params_file', 'namespace', 'use_sim_time'}
