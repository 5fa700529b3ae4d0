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
The ROS 2 side, a thin skin around :mod:`grasp_planner_ros.core`.

- :mod:`.params`: the parameter schema, :class:`~.params.PlannerConfig` and what derives
  from them (descriptors, validation, the bag tool's options, parameter files);
- :mod:`.conversions`: messages to arrays and back, poses, planning a message;
- :mod:`.markers`: the RViz MarkerArray of a grasp;
- :mod:`.node`: the ``grasp_planner`` node;
- :mod:`.bag` and :mod:`.replay`: ``grasp-planner bag`` and ``grasp-planner replay``, with
  what they share in :mod:`.bagio`.

Nothing is imported here, so ``import grasp_planner_ros.ros`` stays cheap.
"""
