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
Provably optimum force-closure grasps after Mirtich and Canny.

Two subpackages: :mod:`grasp_planner_ros.core`, the ROS-free solver (numpy, scipy, trimesh
and compiled kernels), and :mod:`grasp_planner_ros.ros`, the rclpy node, message conversions,
parameter schema and bag tools.  Importing this package loads no ROS module.  The one public
entry point is :func:`plan_grasp`; :func:`make_primitive` describes a solid primitive for it.
"""

from .core.errors import (DegenerateShapeError, GraspPlanningError, InvalidParameterError,
                          InvalidShapeError, MalformedMessageError, ShapeLoadError)
from .core.planner import plan_grasp
from .core.primitives import make_primitive, Primitive
from .core.result import GraspResult

__all__ = [
    'plan_grasp',
    'make_primitive',
    'Primitive',
    'GraspResult',
    'GraspPlanningError',
    'InvalidShapeError',
    'DegenerateShapeError',
    'InvalidParameterError',
    'ShapeLoadError',
    'MalformedMessageError',
]
