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
Fixtures shared by the tests that talk over real DDS.

``ros_helpers`` is imported inside the fixtures, so tests that use none of them never load
rclpy (the core must import without ROS).

A suite started as a shell's background job inherits SIGINT ignored, and so would every
process a test starts; Python then installs no KeyboardInterrupt handler, and the tests that
interrupt a tool would fail.  SIGINT is given its usual handler here, so the processes the
tests start get the default disposition.
"""

import signal

import pytest

if signal.getsignal(signal.SIGINT) == signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)


@pytest.fixture
def ros():
    """Give a :class:`ros_helpers.Ros` context for one test."""
    from ros_helpers import Ros
    env = Ros()
    yield env
    env.close()


@pytest.fixture
def start(ros):
    """Give a function that starts a planner (solver, parameters): (node, probe), connected."""
    from ros_helpers import start_planners
    yield from start_planners(ros)
