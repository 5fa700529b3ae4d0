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
The cluster-skipping support search, shared by the ascent and the root boxes (``cimport``).

The vertices are in Morton order, cut into clusters: rows of ``clusters`` (m, 6) float64,
C order, are (centre x, y, z, radius rho, first, end), cluster i being the (non-empty)
vertex range first:end, every vertex of it within rho of the centre.  ``check_clusters``
raises ValueError unless the ranges lie within 0..h.
"""


cdef Py_ssize_t cluster_support(const double* x, const double* y, const double* z,
                                const double* clusters, Py_ssize_t nc,
                                const double* u) noexcept nogil


cdef int check_clusters(const double[:, ::1] clusters, Py_ssize_t h) except -1
