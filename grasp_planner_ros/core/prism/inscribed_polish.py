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
Lower bounds of the inscribed-prism search (:mod:`.inscribed`): exact sections, polished.

Any section's exact triangle
(:func:`~grasp_planner_ros.core.inscribed.max_inscribed_triangle`) is achieved: the search
offers sections at sampled planes and at cell centres, and every facet plane that could
beat the best (:meth:`LowerBounds.facet_planes`).  Promising ones are polished by SLSQP over
the three vertices (a local maximum of the contained triangle, :meth:`LowerBounds.polish`),
and the plane it ends in is cut exactly again, so the value never rests on the optimiser.
"""

from dataclasses import dataclass
import math

import numpy as np
from scipy.optimize import minimize

from .sections import plane_basis, section_polygon
from ..inscribed import max_inscribed_triangle
from ..tolerances import REL_INSCRIBED_ROUNDING

__all__ = ['Candidate', 'LowerBounds']

#: Box half-width (of the vertex radius), rounds and SLSQP iterations per round of a
#: polish; facets per vertex it starts with, and the cutting-plane solves per round.
_POLISH_BOX, _POLISH_ROUNDS, _POLISH_ITERATIONS = 0.05, 5, 40
_POLISH_FACETS, _POLISH_CUTS = 32, 4
#: Facet slacks (of the vertex radius) under which a polish's facets are taken as tight by
#: the Newton snap, tried in turn, and its steps.
_SNAP_ACTIVE, _SNAP_STEPS = (1e-9, 1e-7), 12
#: sqrt(3): the diagonal of a unit cube.
_SQRT3 = math.sqrt(3.0)


@dataclass(frozen=True)
class Candidate:
    """An achieved triangle: a section's exact inscribed triangle."""

    side: float
    normal: np.ndarray
    height: float
    basis: np.ndarray
    triangle: object


class LowerBounds:
    """The best achieved triangle of a :class:`~.sections.Solid`, and the polishes spent."""

    def __init__(self, solid):
        self.solid = solid
        self.best = None
        self.polishes = 0

    def section(self, normal, height):
        """Return the exact inscribed triangle of the section at (normal, height), or None."""
        basis = plane_basis(normal)
        poly = section_polygon(self.solid.cut(self.solid.vertices @ normal, height) @ basis.T)
        if poly is None:
            return None
        tri = max_inscribed_triangle(poly)
        return Candidate(tri.side, normal, float(height), basis, tri)

    def offer(self, candidate):
        """Keep *candidate* (a :class:`Candidate` or None) if it beats the best."""
        if candidate is not None and (self.best is None or candidate.side > self.best.side):
            self.best = candidate

    def best_side(self):
        """Return the best side achieved so far, 0 before any."""
        return 0.0 if self.best is None else self.best.side

    def facet_planes(self):
        """Offer every facet plane whose vertices span more than the best side."""
        v = self.solid.vertices
        for normal, offset in zip(self.solid.facets[:, :3], self.solid.facets[:, 3]):
            on = v[np.abs(v @ normal + offset) <= self.solid.tol]
            if len(on) >= 3 and 2.0 * np.max(np.linalg.norm(on - on.mean(axis=0), axis=1)) \
                    > self.best_side():
                self.offer(self.section(normal, -offset))

    def polish(self, start):
        """
        Refine a candidate: SLSQP over the three vertices, then the exact section.

        Maximise |P0 - P1|^2 subject to the vertices inside H and |P0 - P1|^2 = |P1 - P2|^2 =
        |P2 - P0|^2: a local maximum of the contained triangle, whose vertices the 3-D
        argument puts on the boundary.  Each round confines the vertices to a box of
        half-width _POLISH_BOX (of the vertex radius) about the last point (see _confined);
        it stops once the optimum is inside its box, and a Newton snap (_snap) then lands on
        the kink exactly.  The planes of the results are cut exactly and their sections
        offered, so the achieved value never rests on the optimiser's accuracy.
        """
        self.polishes += 1
        scale = self.solid.radius
        facets = self.solid.facets / np.r_[1.0, 1.0, 1.0, scale]
        x = ((start.triangle.points @ start.basis + start.height * start.normal)
             / scale).ravel()
        for _ in range(_POLISH_ROUNDS):
            lo, hi = x - _POLISH_BOX, x + _POLISH_BOX
            y = self._confined(x, facets, np.maximum(lo, -1.0), np.minimum(hi, 1.0))
            if y is None:
                return
            inner = np.all((y > lo + _POLISH_BOX * 1e-3) & (y < hi - _POLISH_BOX * 1e-3))
            x = y
            if inner:
                break
        for active in _SNAP_ACTIVE:
            self._offer_plane(_snap(x, facets, active), scale)
        self._offer_plane(x, scale)

    @staticmethod
    def _confined(x, facets, lo, hi):
        """
        SLSQP in the box lo <= x <= hi, with the facets that can bind there.

        Each vertex starts with the _POLISH_FACETS facets nearest it among those whose planes
        pass within the box's half-diagonal (the others cannot bind in the box); facets the
        optimum violates are added and the solve repeated (cutting planes).
        """
        slack = x.reshape(3, 3) @ facets[:, :3].T + facets[:, 3]             # (3, facets)
        reach = _SQRT3 * float(np.max(hi - lo)) * 0.5
        rows = []
        for e in slack:
            near = np.flatnonzero(e >= -reach)
            rows.append(near[np.argsort(-e[near], kind='stable')[:_POLISH_FACETS]])
        y = None
        for _ in range(_POLISH_CUTS):
            y = _slsqp(x, [facets[r] for r in rows], lo, hi)
            if y is None:
                return None
            excess = y.reshape(3, 3) @ facets[:, :3].T + facets[:, 3]
            cut = [np.flatnonzero(e > REL_INSCRIBED_ROUNDING) for e in excess]
            if not any(len(c) for c in cut):
                return y
            rows = [np.union1d(r, c) for r, c in zip(rows, cut)]
        return y

    def _offer_plane(self, x, scale):
        """Offer the exact section through the triangle x (9,), in vertex-radius units."""
        if x is None:
            return
        p = x.reshape(3, 3) * scale
        normal = np.cross(p[1] - p[0], p[2] - p[0])
        length = float(np.linalg.norm(normal))
        if length > 0.0 and np.isfinite(length):
            normal = normal / length
            self.offer(self.section(normal, float(np.mean(p @ normal))))


def _slsqp(x0, rows, lo, hi):
    """
    Maximise the side of an equilateral triangle x (9,) with vertex k inside rows[k].

    Coordinates are in units of the vertex radius, confined to the box lo <= x <= hi.
    Returns the (9,) optimum, or None when it is not finite.
    """
    normals = [r[:, :3] for r in rows]
    offsets = np.concatenate([r[:, 3] for r in rows])
    jac = np.zeros((len(offsets), 9))
    at = 0
    for k, n in enumerate(normals):
        jac[at:at + len(n), 3 * k:3 * k + 3] = -n
        at += len(n)

    def inside(x):
        return jac @ x - offsets

    def sides(x):
        p = x.reshape(3, 3)
        e = p[[1, 2, 0]] - p                           # e_k = p_(k+1) - p_k
        return np.einsum('ij,ij->i', e, e), e

    def equal(x):
        sq, _ = sides(x)
        return np.array([sq[0] - sq[1], sq[1] - sq[2]])

    def equal_jac(x):
        _, e = sides(x)
        g = np.zeros((3, 9))                           # gradients of |e_k|^2
        for k in range(3):
            g[k, 3 * k:3 * k + 3] -= 2.0 * e[k]
            g[k, 3 * ((k + 1) % 3):3 * ((k + 1) % 3) + 3] += 2.0 * e[k]
        return np.array([g[0] - g[1], g[1] - g[2]])

    def objective(x):
        sq, e = sides(x)
        grad = np.zeros(9)
        grad[0:3], grad[3:6] = 2.0 * e[0], -2.0 * e[0]
        return -sq[0], grad

    with np.errstate(all='ignore'):
        res = minimize(objective, x0, jac=True, method='SLSQP', bounds=list(zip(lo, hi)),
                       constraints=[{'type': 'ineq', 'fun': inside, 'jac': lambda x: jac},
                                    {'type': 'eq', 'fun': equal, 'jac': equal_jac}],
                       options={'maxiter': _POLISH_ITERATIONS, 'ftol': 1e-15})
    return res.x if np.all(np.isfinite(res.x)) else None


def _snap(x, facets, active):
    """
    Newton on the KKT system of the polish at x, with the facets within *active* as equalities.

    SLSQP stops a little short of a kink (the optimum is usually a vertex of the feasible
    set, several facets tight at each contact); the objective and the equilateral
    constraints are quadratic, so Newton on grad f = J^T lambda, g = 0 converges to the
    exact point.  Returns the (9,) point, or None when it fails or leaves H.
    """
    p = x.reshape(3, 3)
    slack = p @ facets[:, :3].T + facets[:, 3]                   # (3, facets)
    rows = [(k, f) for k in range(3) for f in np.flatnonzero(slack[k] >= -active)]
    if not rows:
        return None
    # Quadratic forms: |e_k|^2 = x^T Q_k x with e_k = p_(k+1) - p_k.
    quad = np.zeros((3, 9, 9))
    for k in range(3):
        d = np.zeros((3, 9))
        d[:, 3 * ((k + 1) % 3):3 * ((k + 1) % 3) + 3] += np.eye(3)
        d[:, 3 * k:3 * k + 3] -= np.eye(3)
        quad[k] = d.T @ d
    lin = np.zeros((len(rows), 9))
    off = np.empty(len(rows))
    for i, (k, f) in enumerate(rows):
        lin[i, 3 * k:3 * k + 3], off[i] = facets[f, :3], facets[f, 3]
    hess_g = [quad[0] - quad[1], quad[1] - quad[2]]
    y, lam = x.copy(), None
    for _ in range(_SNAP_STEPS):
        jac = np.vstack([lin, 2.0 * (hess_g[0] @ y), 2.0 * (hess_g[1] @ y)])
        grad = 2.0 * (quad[0] @ y)
        if lam is None:
            lam = np.linalg.lstsq(jac.T, grad, rcond=None)[0]
        g = np.concatenate([lin @ y + off, [y @ hess_g[0] @ y, y @ hess_g[1] @ y]])
        hess = 2.0 * quad[0] - 2.0 * (lam[-2] * hess_g[0] + lam[-1] * hess_g[1])
        kkt = np.block([[hess, -jac.T], [jac, np.zeros((len(jac), len(jac)))]])
        rhs = -np.concatenate([grad - jac.T @ lam, g])
        step = np.linalg.lstsq(kkt, rhs, rcond=None)[0]
        y, lam = y + step[:9], lam + step[9:]
        if not np.all(np.isfinite(y)):
            return None
        if np.max(np.abs(step[:9])) <= 1e-15:
            break
    inside = (y.reshape(3, 3) @ facets[:, :3].T + facets[:, 3]).max() <= REL_INSCRIBED_ROUNDING
    return y if inside else None
