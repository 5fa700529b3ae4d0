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
Typed exceptions raised by the grasp planner.

Every error is a :class:`ValueError` subclass carrying a one-line message that names the
problem, so a CLI can print it and exit with status 2 and a node can log it as one warning.
"""

__all__ = [
    'GraspPlanningError',
    'InvalidShapeError',
    'DegenerateShapeError',
    'InvalidParameterError',
    'ShapeLoadError',
    'MalformedMessageError',
    'first_line',
]


class GraspPlanningError(ValueError):
    """Base class of every error the planner raises on bad input."""


class InvalidShapeError(GraspPlanningError):
    """The shape is malformed: wrong array shape, NaN or infinite values, bad indices."""


class DegenerateShapeError(GraspPlanningError):
    """The shape is well formed but cannot be grasped: too few points, zero area or volume."""


class InvalidParameterError(GraspPlanningError):
    """A planning parameter is out of range: finger count, friction, norm, limits."""


class ShapeLoadError(GraspPlanningError):
    """A shape file or builtin name cannot be read: missing, unreadable, unparsable, unknown."""


class MalformedMessageError(InvalidShapeError):
    """Serialized message bytes are malformed: truncated, a count past the end, bad layout."""


def first_line(exc):
    """Return the first line of an exception's message (its type name if it has none)."""
    text = str(exc).strip().splitlines()
    return text[0] if text else type(exc).__name__
