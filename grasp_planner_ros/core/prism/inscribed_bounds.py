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
Cells of plane normals and heights, and the certified upper bound on each (:mod:`.inscribed`).

A cell is a cap of plane normals {angle(n, nu) <= delta} (a gnomonic square on one of three
cube faces, which together hold every plane normal up to sign; delta is the largest angle
from nu to the square's corners, computed) times an interval [t0, t1] of triangle-centroid
heights g.nu.

The bound.  Let T, of side s and centroid g, lie in H with unit normal n, angle(n, nu) =
a <= delta.  With w the unit vector along n x nu and q = n x w, its vertices are
g + a_k w + b_k q, |b_k| <= rho = s / sqrt 3.  Rotating T about the line through g along w
takes n to nu and q to q' (normal to nu and w); the rotated triangle T' (equilateral, side
s, vertices g + a_k w + b_k q') lies in the plane x.nu = g.nu.  Projected along nu, q goes
to cos(a) q', so each vertex of T' is within r = rho (1 - cos delta) of the projection of a
vertex of T, a point of H whose height differs from g.nu by |b_k| sin a <= rho sin delta.
Hence proj(T') lies in K + D_r, K the projection of H's slab [t0 - rho sin delta,
t1 + rho sin delta], D_r the disc of radius r (proj is an isometry on T's plane).  A
triangle in K + D_r shrunk to {x : x + D_r in T'} lies in K (a point outside K is separated
by a line, which then cuts x + D_r off K + D_r), and has side s - 2 sqrt(3) r =
s (2 cos delta - 1).  So s <= I(K) / (2 cos delta - 1), with I(K) the largest equilateral
triangle *contained* in K (exact:
:func:`~grasp_planner_ros.core.inscribed.max_contained_side`): the error is second order in
delta, first order in the slab's thickness.  rho uses a global S >= s (:func:`first_scale`,
then the largest open bound).
"""

import math

import numpy as np

from .sections import plane_basis, shadow_polygon
from ..inscribed import max_contained_side
from ..tolerances import ANGLE_TOL, REL_DEGENERATE, REL_INSCRIBED_ROUNDING

__all__ = ['Cell', 'cap', 'cell_bound', 'children', 'first_scale', 'first_squares']

#: Squares per cube-face side of the first cells (3 faces, 8 x 8 each: delta <= 0.16 rad).
_FIRST_SPLIT = 8
#: Largest cap radius a bound is computed for: 2 cos(delta) - 1 must stay well positive.
_MAX_DELTA = 0.8
#: A height interval is split (rather than the cap) when wider than this many slab lifts.
_HEIGHT_SPLIT = 2.0
#: sqrt(3): side of the equilateral triangle inscribed in a unit circle.
_SQRT3 = math.sqrt(3.0)


class Cell:
    """A cap of plane normals (a gnomonic square) times an interval of centroid heights."""

    __slots__ = ('square', 'normal', 'delta', 't0', 't1', 'bound', 'candidate')

    def __init__(self, square, normal, delta, t0, t1):
        self.square, self.normal, self.delta = square, normal, delta
        self.t0, self.t1 = float(t0), float(t1)
        self.bound, self.candidate = math.inf, None


def first_squares():
    """Yield the first cells' squares (face, a0, a1, b0, b1), 3 faces of 8 x 8, in order."""
    edges = np.linspace(-1.0, 1.0, _FIRST_SPLIT + 1)
    for face in range(3):
        for i in range(_FIRST_SPLIT):
            for j in range(_FIRST_SPLIT):
                yield (face, edges[i], edges[i + 1], edges[j], edges[j + 1])


def cap(face, a0, a1, b0, b1):
    """Return (centre unit normal, covering angle) of a gnomonic square on a cube face."""
    a = np.array([0.5 * (a0 + a1), a0, a0, a1, a1])
    b = np.array([0.5 * (b0 + b1), b0, b1, b0, b1])
    d = np.empty((5, 3))
    d[:, face], d[:, (face + 1) % 3], d[:, (face + 2) % 3] = 1.0, a, b
    d /= np.sqrt(1.0 + a * a + b * b)[:, None]
    centre, corners = d[0], d[1:]
    # The square's great-circle edges make it the spherical hull of its corners, and a cap
    # about the centre is convex: the cap holds the square once it holds the corners.
    cos = corners @ centre
    sin = np.sqrt(np.maximum(0.0, 1.0 - cos * cos))
    return centre, float(np.max(np.arctan2(sin, cos))) + ANGLE_TOL


def first_scale(radius):
    """Return S >= s before any bound: the triangle lies in the ball of the vertex radius."""
    return _SQRT3 * radius


def _lift(delta, scale):
    """Height rho sin(delta) a cell's slab is widened by, with rho = scale / sqrt 3."""
    return math.sin(delta) * scale / _SQRT3


def cell_bound(solid, cell, heights, scale):
    """
    Return an upper bound on the side of the triangles in *cell*.

    *solid* is the :class:`~.sections.Solid`, *heights* = solid.vertices @ cell.normal and
    *scale* the global S >= s.
    """
    if cell.delta > _MAX_DELTA:
        return math.inf
    lift = _lift(cell.delta, scale)
    poly = shadow_polygon(solid.slab(cell.normal, heights, cell.t0 - lift, cell.t1 + lift),
                          plane_basis(cell.normal))
    if poly is None:
        # No area beyond convex_hull_2d's threshold (coordinates are below the vertex
        # radius): a triangle inside, of area (sqrt 3 / 4) s^2, has s below this.
        contained = math.sqrt(4.0 / _SQRT3 * REL_DEGENERATE) * solid.radius
    else:
        contained = max_contained_side(poly)
    # Rounding slack, relative and absolute (the merged vertices of shadow_polygon).
    slack = REL_INSCRIBED_ROUNDING * (contained + solid.radius)
    return (contained + slack) / (2.0 * math.cos(cell.delta) - 1.0)


def children(solid, cell, scale):
    """Split the height interval or the cap; yield (child cell, vertex heights)."""
    if cell.t1 - cell.t0 > _HEIGHT_SPLIT * _lift(cell.delta, scale) \
            or cell.delta <= 2.0 * ANGLE_TOL:
        mid = 0.5 * (cell.t0 + cell.t1)
        h = solid.vertices @ cell.normal
        for lo, hi in ((cell.t0, mid), (mid, cell.t1)):
            yield Cell(cell.square, cell.normal, cell.delta, lo, hi), h
        return
    face, a0, a1, b0, b1 = cell.square
    am, bm = 0.5 * (a0 + a1), 0.5 * (b0 + b1)
    for sub in ((a0, am, b0, bm), (am, a1, b0, bm), (a0, am, bm, b1), (am, a1, bm, b1)):
        square = (face,) + sub
        centre, delta = cap(*square)
        h = solid.vertices @ centre
        # Centroids lie in H, within the vertex radius of the origin: their heights
        # along the new centre differ from those along the old by at most radius |dn|.
        move = solid.radius * float(np.linalg.norm(centre - cell.normal))
        lo, hi = max(h.min(), cell.t0 - move), min(h.max(), cell.t1 + move)
        if lo <= hi:
            yield Cell(square, centre, delta, lo, hi), h
