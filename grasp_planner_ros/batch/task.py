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
One object's plan: load, plan, flatten, in a worker process (:mod:`.worker`).

:func:`plan_object` never raises for a bad object: a load or planning error, and any other
exception (a defect, reported with its type), becomes the row's ``error``.  The identity
columns (path, hash, setting) are the caller's.
"""

import time

import numpy as np

from .schema import error_columns, flatten
from ..core.errors import first_line, GraspPlanningError
from ..core.planner import plan_grasp
from ..core.shapes import load_shape

__all__ = ['plan_object', 'vertex_count']


def vertex_count(shape):
    """Return the vertex or point count of a loaded shape (None for a solid primitive)."""
    if isinstance(shape, np.ndarray):
        return int(shape.shape[0])
    vertices = getattr(shape, 'vertices', None)
    return None if vertices is None else int(len(vertices))


def plan_object(path, setting):
    """Return the row columns of planning *path* (a file or builtin spec) with *setting*."""
    start = time.perf_counter()
    count = None
    try:
        shape = load_shape(path)
        count = vertex_count(shape)
        plan = plan_grasp(shape, **setting).to_dict()
    except GraspPlanningError as exc:
        message = first_line(exc)
    except MemoryError:
        message = 'out of memory'
    except Exception as exc:   # noqa: B902 - a defect must not stop the batch; it is reported
        message = f'{type(exc).__name__}: {first_line(exc)}'
    else:
        row = flatten(plan)
        row.update(vertex_count=count, error=None,
                   status='ok' if plan['feasible'] else 'infeasible',
                   elapsed_ms=1000.0 * (time.perf_counter() - start))
        return row
    row = error_columns(setting, message, 1000.0 * (time.perf_counter() - start))
    row['vertex_count'] = count
    return row
