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


"""Session set-up shared by every test module."""

from grasp_planner_ros.core.prism import solver as spatial


def pytest_sessionstart(session):
    """
    Compile (or load) the 3-D solver's numba loops once, before any test runs.

    On a fresh clone numba's on-disk cache is empty; compiling here writes it, so the node
    and CLI subprocesses that the tests start load the loops instead of each compiling them.
    """
    spatial.warm_up()
