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

"""ament_pep257 over the package sources and tests."""

import os

from ament_pep257.main import main
import pytest

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
#: Build and install trees (pip, colcon) and the venv are not ours to lint.
EXCLUDES = ['.venv', 'build', 'install', 'log']


@pytest.mark.pep257
def test_pep257():
    rc = main(argv=[REPO, '--exclude', *[os.path.join(REPO, d) for d in EXCLUDES]])
    assert rc == 0, 'Found code style errors / warnings'
