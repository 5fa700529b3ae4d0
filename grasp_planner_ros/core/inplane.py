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
Resistance to moments within the grip plane (section 5.1): the measure ``q_inplane``.

A three-finger grasp with contacts ``p_k`` in the grip plane and normal forces ``a_k`` in
it resists a pure moment ``M`` lying in the plane with the frictional force components
``c_k`` normal to the plane, ``|c_k| <= mu a_k``.  Zero net force normal to the plane and
the moment give ``sum c_k = 0`` and ``sum c_k p_k = J M`` (``J`` a quarter turn), whose
unique solution is ``c_k = grad(lambda_k) . J M`` with ``lambda_k`` the barycentric
coordinates of the contact triangle; ``|grad lambda_k| = 1 / h_k`` (``h_k`` the altitude
from contact k).  Hence, with unit finger-force norm:

* L-infinity (``a_k <= 1``): ``q_inplane = mu * h_min``;
* L1 (``sum a_k <= 1``): ``q_inplane = mu * h_min / 2``, because ``sum |c_k| = 2 max |c_k|``
  for three numbers of zero sum;

the worst moment is parallel to the longest side, as the paper says.  The in-plane force
components are left to the other wrench classes (the paper's decoupled wrenches), as Q2
leaves the forces normal to the plane.  The derivation, and the linear program over the
contacts' 3-D wrenches that checks it, are in ``docs/algorithms.md``.
"""

import numpy as np

__all__ = ['min_altitude', 'inplane_moment']

#: Factor of ``mu * h_min`` by finger-force norm.
_NORM_FACTOR = {'l1': 0.5, 'linf': 1.0}


def min_altitude(contacts):
    """
    Return the smallest altitude of the triangle of three contacts, their units.

    *contacts* is a (3, 2) float array in the grip plane.  Collinear or coincident contacts
    give 0.0.
    """
    pts = np.asarray(contacts, dtype=np.float64)
    u, v = pts[1] - pts[0], pts[2] - pts[0]
    twice_area = abs(float(u[0] * v[1] - u[1] * v[0]))
    sides = np.hypot(*(pts - np.roll(pts, -1, axis=0)).T)
    longest = float(np.max(sides))
    if longest == 0.0:
        return 0.0
    return twice_area / longest


def inplane_moment(altitude, friction, norm):
    """
    Return ``q_inplane`` (units of length) from the contact triangle's minimum altitude.

    *friction* is the Coulomb coefficient mu >= 0 and *norm* 'l1' or 'linf' (validated by
    the caller).
    """
    return _NORM_FACTOR[norm] * friction * altitude
