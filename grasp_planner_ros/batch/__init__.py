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
Whole collections: ``grasp-planner batch``, one table row per object and plan setting.

ROS-free, like :mod:`grasp_planner_ros.core`.  :func:`run_batch` drives it; the table's
schema is :mod:`.schema` (docs/batch.md); the engines are :mod:`.local` (a process pool)
and :mod:`.dask_engine` (a ``dask.distributed`` cluster), both running each object in a
:class:`~.sandbox.Sandbox` worker process; :mod:`.store` writes the table in atomic parts.
"""

from .command import BatchSummary, run_batch
from .store import BatchArgumentError, read_rows

__all__ = ['BatchArgumentError', 'BatchSummary', 'read_rows', 'run_batch']
