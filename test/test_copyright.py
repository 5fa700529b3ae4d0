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

"""License headers (ament_copyright has no wheel, so a small check of our own)."""

import os
import re

import pytest

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
#: Build and install trees (pip, colcon) and the venv are not ours to check.
EXCLUDES = {'.venv', 'build', 'install', 'log', '.git'}
COPYRIGHT = re.compile(r'^# Copyright (\d{4})(-\d{4})? grasp_planner_ros maintainers$')
APACHE = """#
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
""".splitlines()


def _python_files():
    for root, dirs, files in os.walk(REPO):
        dirs[:] = sorted(d for d in dirs if d not in EXCLUDES and not d.startswith('.')
                         and not d.endswith('.egg-info') and d != '__pycache__')
        for name in sorted(files):
            if name.endswith('.py'):
                yield os.path.relpath(os.path.join(root, name), REPO)


def test_files_found():
    files = list(_python_files())
    assert 'setup.py' in files and os.path.join('launch', 'grasp_planner.launch.py') in files


@pytest.mark.parametrize('path', list(_python_files()))
def test_apache_header(path):
    with open(os.path.join(REPO, path), encoding='utf-8') as stream:
        lines = stream.read().splitlines()
    if lines and lines[0].startswith('#!'):
        lines = lines[1:]
    assert lines and COPYRIGHT.match(lines[0]), f'{path}: first line is not the copyright'
    assert lines[1:1 + len(APACHE)] == APACHE, f'{path}: Apache-2.0 notice missing or altered'
