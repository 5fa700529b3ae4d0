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

"""The README and docs/: the two set-up commands, links, generated tables, no machine paths."""

import os
import re
import subprocess

from grasp_planner_ros.ros.params import parameter_table
import pytest

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
#: The README is a user's page: what it does, set-up, one example, the interfaces, links.
README_MAX_BYTES = 12 * 1024


def _read(*parts):
    with open(os.path.join(REPO, *parts), encoding='utf-8') as stream:
        return stream.read()


def _setup_commands(text):
    blocks = re.findall(r'```bash\n(.*?)```', text, re.S)
    return [line for block in blocks for line in block.splitlines()
            if line.startswith('python3 -m venv .venv')]


def test_readme_has_exactly_two_setup_commands_and_ci_runs_the_second():
    commands = _setup_commands(_read('README.md'))
    assert len(commands) == 2, commands
    main_job, tests = commands
    assert '.venv/bin/grasp-planner plan builtin:' in main_job
    ci = [line for line in _read('.ci', 'run').splitlines() if line.startswith('python3')]
    assert ci == [tests]
    assert tests.endswith('-m pytest -q -p no:cacheprovider')


def test_readme_is_short_and_its_links_exist():
    text = _read('README.md')
    assert len(text.encode('utf-8')) <= README_MAX_BYTES
    links = re.findall(r'\]\(([^)#]+)\)', text)
    assert links, 'the README links to the rest of the documentation'
    for link in links:
        assert os.path.exists(os.path.join(REPO, link)), link


def test_readme_holds_no_benchmark_table():
    # The benchmark scripts write their tables into docs/; the README links to them.
    assert 'plan/hull' not in _read('README.md')


def test_node_page_parameter_table_is_the_schema():
    assert parameter_table() in _read('docs', 'node.md')


def test_parameter_table_can_disagree():
    # The check above fails when the page and the schema differ.
    assert parameter_table().replace('`0.5`', '`0.6`') not in _read('docs', 'node.md')


def _tracked_files():
    out = subprocess.run(['git', 'ls-files'], cwd=REPO, capture_output=True, text=True)
    if out.returncode != 0:
        pytest.skip('not a git checkout')
    return [f for f in out.stdout.splitlines() if not f.endswith(('.png', '.obj'))]


def test_no_file_names_a_path_of_one_machine():
    pattern = re.compile(r'(?<![\w.])/(work|root|home)/[\w.-]+')
    for name in _tracked_files():
        path = os.path.join(REPO, name)
        if not os.path.isfile(path):
            continue
        with open(path, encoding='utf-8', errors='replace') as stream:
            text = stream.read()
        assert not pattern.search(text), f'{name}: {pattern.search(text).group(0)}'
