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
The maximum inscribed equilateral prism of a convex polytope (Mirtich and Canny, 5.1).

Definition.  Section 5.1: a three-finger grasp whose normal forces lie in the grip plane
resists worst-case moments within that plane in proportion to the minimum altitude of its
contact triangle, so the optimum is the maximum *inscribed* equilateral triangle, which in
3-D "generalises naturally to the maximum inscribed equilateral prism".  For the convex
hull H of the vertices we compute, over every plane P, the largest equilateral triangle
whose three vertices lie on the relative boundary of the section H n P (the boundary of H
when P cuts H's interior; the facet's boundary when P is a facet plane), and return the one
with the largest side s.  P is the grip plane and its unit normal the prism axis; the prism
is the equilateral prism with an edge through each vertex, normal to P: H meets each edge
of the prism at the contact, and the triangle lies in H.  Each finger pushes along the
section polygon's inward normal at its contact (in P, so the paper's "normal finger forces
lie in the grip plane" holds); at a section vertex, by the rule of
:func:`grasp_planner_ros.core.inscribed.max_inscribed_triangle`.

Relation to the largest *contained* equilateral triangle.  A triangle whose vertices lie in
H lies in H (convexity), so s <= s_c, the largest side of an equilateral triangle contained
in H.  Conversely some triangle of side s_c has all its vertices on the boundary of H: if no
vertex is on it, enlarge about the centroid; if only B is, rotate about B: C sweeps the
sphere of radius s_c about B, which is not inside the interior of H (else H would hold a
ball of radius s_c, which holds a triangle of side sqrt(3) s_c), so a first rotation puts a
second vertex on the boundary; if A alone is not on it, rotate about the line BC: A sweeps
a circle of radius (sqrt 3 / 2) s_c, not inside the interior of H (else its disc, which
holds a triangle of side 1.5 s_c, would be in H).  When that triangle's plane cuts H's
interior its vertices are on the section's boundary and s = s_c; only maximisers lying in a
facet, with a vertex inside the facet, can leave s < s_c.  In the plane the two differ
(an isosceles triangle with base angles above 60 degrees contains a triangle on its base
whose apex is interior), which is why the upper bound uses the contained side
(:func:`~grasp_planner_ros.core.inscribed.max_contained_side`).

The search.  Lower bounds are sections' exact triangles, sampled and polished
(:mod:`.inscribed_polish`); upper bounds come from a branch and bound over cells of plane
normals and triangle-centroid heights, each bounded through the contained triangle of a
projected slab (:mod:`.inscribed_bounds`, proof there; the planar geometry in
:mod:`.sections`).  Cells are refined best bound first; a cell closes when its bound is
within the relative gap of the best side.  The budget counts cells (bound evaluations),
never seconds, so the answer is deterministic.  Round shapes (spheres, cylinders) have
near-ties along whole families of planes: their bound does not close within the budget, and
the reported ``upper_bound`` says how far from the optimum the triangle may be.
"""

from dataclasses import dataclass
import heapq
import math
import numbers

import numpy as np

from .inscribed_bounds import cap, Cell, cell_bound, children, first_scale, first_squares
from .inscribed_polish import LowerBounds
from .sections import Solid
from ..errors import DegenerateShapeError, InvalidParameterError
from ..validation import as_point_array

__all__ = ['DEFAULT_MAX_CELLS', 'DEFAULT_RELATIVE_GAP', 'InscribedPrism',
           'max_inscribed_prism']

#: Relative gap at which the branch and bound stops: upper bound <= side (1 + gap).
DEFAULT_RELATIVE_GAP = 1e-3
#: Cells (bound evaluations) the branch and bound may spend.
DEFAULT_MAX_CELLS = 1200

#: Cells evaluated per polish allowed (of new bests, and of popped cells' centres).
_CELLS_PER_POLISH = 48
#: ... when its value is within this many times (bound - best) of the best.
_POLISH_REACH = 10.0
#: Heights (fractions of the hull's extent along each first cap's centre) sampled there.
_FIRST_HEIGHTS = (0.3, 0.5, 0.7)
#: Best samples of the first cells polished.
_POLISH_STARTS = 3


@dataclass(frozen=True)
class InscribedPrism:
    """
    The maximum inscribed equilateral prism of a convex polytope.

    Attributes
    ----------
    side : float
        Side of the contact triangle, input units.
    points : (3, 3) float array, input units and frame
        Contacts, counter-clockwise about ``axis``, on the boundary of the hull.
    pushes : (3, 3) float array, unit
        Inward push directions, in the grip plane (normal to ``axis``).
    axis : (3,) float array, unit
        Grip-plane normal, right-handed with the order of ``points``.
    upper_bound : float
        Certified upper bound on the side over all planes, >= ``side``.
    cells : int
        Cells of the branch and bound evaluated.

    """

    side: float
    points: np.ndarray
    pushes: np.ndarray
    axis: np.ndarray
    upper_bound: float
    cells: int


def max_inscribed_prism(vertices, relative_gap=DEFAULT_RELATIVE_GAP,
                        max_cells=DEFAULT_MAX_CELLS):
    """
    Return the largest equilateral triangle inscribed in a section of a convex polytope.

    Parameters
    ----------
    vertices : (m, 3) float array, any units and frame
        Points whose convex hull is full-dimensional, preferably centred (as from
        :func:`grasp_planner_ros.core.hull.hull_vertices`); interior points are ignored.
    relative_gap : float
        The search stops once ``upper_bound <= side * (1 + relative_gap)``; > 0.
    max_cells : int
        Budget of branch-and-bound cells, >= 1.  The first 192 cells are always evaluated.

    Returns
    -------
    InscribedPrism

    Raises
    ------
    InvalidShapeError
        Not an (m, 3) finite array.
    DegenerateShapeError
        Fewer than four points, or a hull of zero volume.
    InvalidParameterError
        relative_gap not finite and > 0, or max_cells not an integer >= 1.

    """
    pts = as_point_array(vertices, dims=(3,), name='vertices')
    gap = _check_gap(relative_gap)
    budget = _check_cells(max_cells)
    search = _Search(Solid(pts))
    upper, cells = search.branch_and_bound(gap, budget)
    return search.result(upper, cells)


def _check_gap(gap):
    if isinstance(gap, bool) or not isinstance(gap, numbers.Real):
        raise InvalidParameterError(f'relative_gap must be a number > 0, got {gap!r}')
    if not (math.isfinite(float(gap)) and float(gap) > 0.0):
        raise InvalidParameterError(f'relative_gap must be finite and > 0, got {gap}')
    return float(gap)


def _check_cells(cells):
    if isinstance(cells, bool) or not isinstance(cells, numbers.Integral) or cells < 1:
        raise InvalidParameterError(f'max_cells must be an integer >= 1, got {cells!r}')
    return int(cells)


class _Search:
    """The branch and bound: lower bounds from sections, upper bounds from the cells."""

    def __init__(self, solid):
        self.solid = solid
        self.lower = LowerBounds(solid)
        self.bound_scale = first_scale(solid.radius)     # S >= s, then the largest open bound

    def first_cells(self):
        """Return the heap of the first cells, after sampling and polishing their sections."""
        lower, heap, starts = self.lower, [], []
        for square in first_squares():
            normal, delta = cap(*square)
            h = self.solid.vertices @ normal
            for frac in _FIRST_HEIGHTS:
                cand = lower.section(normal, h.min() + frac * (h.max() - h.min()))
                if cand is not None:
                    starts.append((-cand.side, len(starts), cand))
            cell = Cell(square, normal, delta, h.min(), h.max())
            cell.bound = cell_bound(self.solid, cell, h, self.bound_scale)
            heap.append((-cell.bound, len(heap), cell))
        for _, _, cand in sorted(starts)[:_POLISH_STARTS]:
            lower.offer(cand)
            lower.polish(cand)
        lower.facet_planes()
        heapq.heapify(heap)
        return heap

    def branch_and_bound(self, gap, budget):
        """Refine cells; return (certified upper bound, cells evaluated)."""
        lower = self.lower
        heap = self.first_cells()
        cells = serial = len(heap)
        closed = 0.0
        while heap and cells < budget and -heap[0][0] > lower.best_side() * (1.0 + gap):
            _, _, cell = heapq.heappop(heap)
            self.bound_scale = min(self.bound_scale, cell.bound)   # the largest open bound
            # A popped cell's centre near the best (on the scale of the cell's own
            # uncertainty) is polished, within a budget: that finds other local maxima.
            if (cell.candidate is not None and self._may_polish(cells)
                    and cell.candidate.side >= lower.best_side() - _POLISH_REACH * (
                        cell.bound - lower.best_side())):
                lower.polish(cell.candidate)
            for child, h in children(self.solid, cell, self.bound_scale):
                cells += 1
                child.bound = min(cell.bound, cell_bound(self.solid, child, h, self.bound_scale))
                if child.bound <= lower.best_side() * (1.0 + gap):
                    closed = max(closed, child.bound)
                    continue
                child.candidate = lower.section(child.normal, 0.5 * (child.t0 + child.t1))
                if child.candidate is not None and child.candidate.side > lower.best_side():
                    lower.offer(child.candidate)
                    if self._may_polish(cells):
                        lower.polish(child.candidate)
                heapq.heappush(heap, (-child.bound, serial, child))
                serial += 1
        top = -heap[0][0] if heap else 0.0
        return max(closed, top, lower.best_side()), cells

    def _may_polish(self, cells):
        """Whether the polish budget (a share of the cells evaluated) allows another."""
        return self.lower.polishes < _POLISH_STARTS + cells // _CELLS_PER_POLISH

    def result(self, upper, cells):
        """Return the :class:`InscribedPrism` of the best candidate, in the input frame."""
        best = self.lower.best
        if best is None:
            raise DegenerateShapeError('no section of the hull has an area')
        tri = best.triangle
        basis = best.basis
        points = tri.points @ basis + best.height * best.normal
        pushes = tri.normals @ basis
        axis = np.cross(basis[0], basis[1])
        arrays = [points, pushes, axis]
        for arr in arrays:
            arr.flags.writeable = False
        return InscribedPrism(side=float(best.side), points=points, pushes=pushes, axis=axis,
                              upper_bound=float(max(upper, best.side)), cells=int(cells))
