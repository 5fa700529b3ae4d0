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
The exact maximum circumscribing equilateral prism (paper section 5.2): one module a search.

:mod:`.solver` normalises the points and runs the searches that :mod:`.choice` picks, one
module each (:mod:`.enumeration`, :mod:`.ascent`, :mod:`.band`, :mod:`.pruned`,
:mod:`.boxes`), each over its compiled kernel (``_<search>.pyx``); the closed forms they
share are written once, in ``_closed_forms.pxd``.

Section 5.1's maximum *inscribed* equilateral prism is :mod:`.inscribed` (the entry point,
``max_inscribed_prism``), over :mod:`.sections` (exact sections and projections of the
polytope), :mod:`.inscribed_bounds` (the certified cell bounds) and :mod:`.inscribed_polish`
(the achieved triangles); the planner imports it when asked for that criterion.
"""

from .solver import (default_threads, max_circumscribing_prism, MAX_THREADS,
                     prism_enumeration, PrismSolution, procrustes_value, THREADS_ENV)

__all__ = ['MAX_THREADS', 'PrismSolution', 'THREADS_ENV', 'default_threads',
           'max_circumscribing_prism', 'prism_enumeration', 'procrustes_value']
