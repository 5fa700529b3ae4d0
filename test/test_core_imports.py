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

"""The solver core must import and run without ROS."""

import json
import subprocess
import sys

import pytest

CORE_MODULES = ['grasp_planner_ros', 'grasp_planner_ros.core.planner', 'grasp_planner_ros.core.planar',
                'grasp_planner_ros.core.quality', 'grasp_planner_ros.core.prism',
                'grasp_planner_ros.core.shapes', 'grasp_planner_ros.cli']

PROBE = """
import json, sys
import numpy as np
import {module}
from grasp_planner_ros import plan_grasp
plan_grasp(np.array([[0., 0.], [1., 0.], [0., 1.]]))
ros = sorted(m for m in sys.modules
             if m.split('.')[0] in ('rclpy', 'rosidl_runtime_py', 'rpyutils')
             or m.split('.')[0].endswith('_msgs') or m.split('.')[0].endswith('_srvs')
             or m.startswith('grasp_planner_ros.ros.node') or m.startswith('grasp_planner_ros.conv'))
print(json.dumps(ros))
"""


@pytest.mark.parametrize('module', CORE_MODULES)
def test_core_loads_no_ros_module(module):
    out = subprocess.run([sys.executable, '-c', PROBE.format(module=module)],
                         capture_output=True, text=True, timeout=120, check=True)
    assert json.loads(out.stdout.strip().splitlines()[-1]) == []
