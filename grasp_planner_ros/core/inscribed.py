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
The maximum inscribed equilateral triangle of a convex polygon (Mirtich and Canny, 5.1).

Among all equilateral triangles with their three vertices on the boundary of a convex
polygon P, the one with the largest side; three fingers at its vertices, pushing along P's
inward normals, best resist moments in the plane.

Why a polygon vertex is always a triangle vertex.  Fix the edges holding A, B and C, with
C = A + R60 (B - A) (counter-clockwise).  The edge parameters (a, b, c) lie in the unit cube
and satisfy two linear equations, so the feasible set is a convex polygon (usually a
segment), and the squared side |B - A|^2 is a convex quadratic on it: its maximum is at a
vertex of that set, where some parameter is 0 or 1, i.e. some triangle vertex is a polygon
vertex.  Relabelling cyclically, that vertex can be A.

So for every polygon vertex v whose interior angle is at least 60 degrees, the compiled
kernel ``_inscribed.pyx`` finds every B on the boundary with C = v + R60 (B - v) also on it
(a merge of the angular breakpoints of rho(theta) and rho(theta + 60 deg) seen from v, with
a closed-form root on each of the O(h) sub-intervals, bracketed by exact side-of-line signs)
and keeps the longest: O(h) per vertex, O(h^2) in all, exact up to rounding.  Edges all of
whose points are nearer to v than the best side so far are skipped (exactly: distance is
convex along an edge), which makes round shapes much cheaper than h^2.

The largest *contained* equilateral triangle (:func:`max_contained_side`; the inscribed
prism's upper bound needs it) can be larger: an isosceles triangle with base angles above
60 degrees contains a triangle on its base whose apex is interior.  Its side I(K) is exact:
some maximiser has two vertices B, C on K's boundary (if none is, enlarge about the
centroid; if one is, rotate about it until a second is).  If the third is interior, no
similarity may lengthen BC, so K lies between the lines through B and C normal to BC: BC is
a double normal.  So I(K) is the larger of the boundary-inscribed side and the longest
double normal whose equilateral apex lies in K (vertex-vertex, vertex-edge and parallel
edge-edge chords, by rotating calipers).
"""

from dataclasses import dataclass
import math

import numpy as np

from . import _inscribed
from .errors import DegenerateShapeError, InvalidShapeError
from .tolerances import ANGLE_TOL, REL_DEGENERATE, REL_DUPLICATE
from .tolerances import REL_INSCRIBED_ROUNDING
from .validation import as_point_array

__all__ = ['InscribedTriangle', 'max_contained_side', 'max_inscribed_triangle']

#: sqrt(3): twice the height of a unit equilateral triangle.
_SQRT3 = math.sqrt(3.0)

_ERRORS = {
    _inscribed.NOT_CONVEX: (InvalidShapeError,
                            'hull must be a convex polygon in counter-clockwise order'),
    _inscribed.REPEATED_VERTEX: (InvalidShapeError, 'hull has repeated consecutive vertices'),
    _inscribed.ZERO_AREA: (DegenerateShapeError, 'hull has zero area (collinear vertices)'),
    _inscribed.OVERFLOW: (InvalidShapeError, 'hull coordinates are too large (overflow)'),
}


@dataclass(frozen=True)
class InscribedTriangle:
    """
    The maximum inscribed equilateral triangle of a convex polygon.

    Attributes
    ----------
    side : float
        Side length, input units.
    points : (3, 2) float array, input units and frame
        Vertices A, B, C on the polygon's boundary, counter-clockwise; A is a hull vertex.
    normals : (3, 2) float array, unit
        Inward push directions at the vertices.  On the interior of an edge, that edge's
        inward unit normal.  At a hull vertex (``at_vertex >= 0``) the normal cone spans the
        inward normals of the two edges meeting there; the direction is the one inside that
        cone closest in angle to the direction from the point towards the triangle's
        centroid (that direction itself when it lies in the cone, else the nearer of the
        two edge normals).
    edges : (3,) int array
        Index j of the hull edge hull[j] -> hull[(j + 1) % h] holding each vertex; for a
        vertex at a hull vertex, the edge leaving it (j = ``at_vertex``).
    at_vertex : (3,) int array
        Hull vertex index when the point is that vertex (within ``REL_DUPLICATE`` of the
        polygon's radius), else -1.  ``at_vertex[0] >= 0`` always.

    """

    side: float
    points: np.ndarray
    normals: np.ndarray
    edges: np.ndarray
    at_vertex: np.ndarray


def max_inscribed_triangle(hull):
    """
    Return the largest equilateral triangle with its vertices on a convex polygon's boundary.

    Parameters
    ----------
    hull : (h, 2) float array, any units and frame
        Vertices of a convex polygon, counter-clockwise, h >= 3, as from
        :func:`grasp_planner_ros.core.planar.convex_hull_2d`.  Centred coordinates are the
        most accurate (the kernel also centres on the vertex mean).  Nearly collinear
        vertices are accepted; turns clockwise by more than ``ANGLE_TOL`` are not.

    Returns
    -------
    InscribedTriangle
        One of the largest triangles when several tie (regular polygons).

    Raises
    ------
    InvalidShapeError
        Not an (h, 2) finite array, not convex and counter-clockwise, repeated vertices.
    DegenerateShapeError
        Fewer than 3 vertices, or zero area.

    """
    pts = as_point_array(hull, dims=(2,), name='hull')
    h = pts.shape[0]
    if h < 3:
        raise DegenerateShapeError(f'hull needs at least 3 vertices, got {h}')
    points = np.empty((3, 2))
    normals = np.empty((3, 2))
    edges = np.empty(3, dtype=np.intp)
    at_vertex = np.empty(3, dtype=np.intp)
    code, side = _inscribed.inscribed_triangle(pts, np.empty((4, h)), points, normals, edges,
                                               at_vertex, REL_DUPLICATE, REL_DEGENERATE,
                                               ANGLE_TOL)
    if code != _inscribed.OK:
        error, message = _ERRORS[code]
        raise error(message)
    for arr in (points, normals, edges, at_vertex):
        arr.flags.writeable = False
    return InscribedTriangle(side=side, points=points, normals=normals, edges=edges,
                             at_vertex=at_vertex)


def max_contained_side(hull):
    """
    Return the side of the largest equilateral triangle contained in a convex polygon.

    The larger of the boundary-inscribed side (:func:`max_inscribed_triangle`) and the
    longest double normal whose equilateral apex lies in the polygon (see the module
    docstring for why that is exact).

    Parameters
    ----------
    hull : (h, 2) float array, any units and frame
        Vertices of a strictly convex polygon, counter-clockwise, h >= 3, as from
        :func:`grasp_planner_ros.core.planar.convex_hull_2d`; centred coordinates are the
        most accurate.

    Returns
    -------
    float
        The side, input units; exact up to rounding, and any error is upwards (the tests
        are widened by ``REL_INSCRIBED_ROUNDING`` of the polygon's size).

    Raises
    ------
    InvalidShapeError, DegenerateShapeError
        As :func:`max_inscribed_triangle`.

    """
    pts = as_point_array(hull, dims=(2,), name='hull')
    inscribed = max_inscribed_triangle(pts).side
    return max(inscribed, _double_normal_side(pts, inscribed))


def _edge_frame(poly):
    """Edge vectors, lengths, outward unit normals, offsets and normal angles of a polygon."""
    d = np.roll(poly, -1, axis=0) - poly
    length = np.hypot(d[:, 0], d[:, 1])
    n = np.stack([d[:, 1], -d[:, 0]], axis=1) / length[:, None]
    return d, length, n, np.einsum('ij,ij->i', n, poly), np.arctan2(n[:, 1], n[:, 0])


class _Calipers:
    """Support vertices of a convex polygon by direction angle (edge normal angles phi)."""

    def __init__(self, phi):
        self.order = np.argsort(phi, kind='stable')
        self.sorted = phi[self.order]

    def __call__(self, angles):
        wrapped = np.mod(angles + np.pi, 2.0 * np.pi) - np.pi       # phi's range
        k = np.searchsorted(self.sorted, wrapped, side='right') - 1
        # Between the normals of edges j and j + 1 the support is vertex j + 1; k == -1
        # wraps to the edge of largest angle, as it should.
        return (self.order[k] + 1) % len(self.order)


def _double_normal_side(poly, floor=0.0):
    """
    Longest double normal of a CCW convex polygon whose apex lies in it, if above *floor*.

    Returns 0 when there is none longer than *floor*.

    A double normal is a chord BC with the polygon between the lines through B and C normal
    to it: vertex-edge (the foot of the antipodal vertex inside the edge), vertex-vertex (the
    chord's direction inside both normal cones) or a family between antiparallel edges.  The
    tests are widened by rounding slack, so the value can only err upwards.
    """
    d, length, n, c, phi = _edge_frame(poly)
    h = len(poly)
    scale = float(np.max(np.abs(poly)))
    tol = REL_INSCRIBED_ROUNDING * scale
    support = _Calipers(phi)
    b = support(phi + np.pi)
    foot = poly[b] + (c - np.einsum('ij,ij->i', n, poly[b]))[:, None] * n   # on edge j's line
    lam = np.einsum('ij,ij->i', foot - poly, d) / length ** 2
    inside = (lam >= -REL_INSCRIBED_ROUNDING) & (lam <= 1.0 + REL_INSCRIBED_ROUNDING)
    # On each piece of constant antipodal pair (a, b) the chord a - b is a double normal
    # when its own direction lies in the piece.
    cuts = np.unique(np.mod(np.concatenate([phi, phi + np.pi]), 2.0 * np.pi))
    span = np.append(cuts[1:], cuts[0] + 2.0 * np.pi) - cuts
    mid = cuts + 0.5 * span
    va, vb = support(mid), support(mid + np.pi)
    chord = poly[va] - poly[vb]
    offset = np.mod(np.arctan2(chord[:, 1], chord[:, 0]) - cuts + ANGLE_TOL, 2.0 * np.pi)
    good = offset <= span + 2.0 * ANGLE_TOL
    start = np.vstack([poly[b][inside], poly[vb][good]])
    end = np.vstack([foot[inside], poly[va][good]])
    chord = end - start
    long = np.einsum('ij,ij->i', chord, chord) > floor * floor
    # K lies in the disc about its vertex mean through its farthest vertex: apexes outside
    # that disc are rejected before the edge tests (all of them, for round polygons).
    disc = (poly.mean(axis=0), float(np.max(np.hypot(*(poly - poly.mean(axis=0)).T))) + tol)
    best = _best_apex_chord(start[long], end[long], n, c, tol, disc)
    width = c - np.einsum('ij,ij->i', n, poly[b])
    for k in ((b - 1) % h, b):       # the two edges at edge j's antipodal vertex
        par = np.flatnonzero((np.abs(np.mod(phi[k] - phi, 2.0 * np.pi) - np.pi) <= ANGLE_TOL)
                             & (width + 2.0 * ANGLE_TOL * scale > max(floor, best)))
        if len(par):
            best = max(best, _family_side(d[par] / length[par, None], n[par], c[par],
                                          poly[par], poly[(par + 1) % h], poly[k[par]],
                                          poly[(k[par] + 1) % h], n, c, tol, disc))
    return best


def _best_apex_chord(start, end, n, c, tol, disc):
    """Longest chord start -> end (k, 2) whose equilateral apex, either side, is inside."""
    chord = np.tile(end - start, (2, 1))
    perp = np.stack([-chord[:, 1], chord[:, 0]], axis=1) * (0.5 * _SQRT3)
    perp[len(start):] *= -1.0
    apex = np.tile(0.5 * (start + end), (2, 1)) + perp
    near = np.hypot(*(apex - disc[0]).T) <= disc[1]
    apex, chord = apex[near], chord[near]
    ok = (apex @ n.T - c).max(axis=1) <= tol
    return float(np.hypot(chord[ok, 0], chord[ok, 1]).max()) if np.any(ok) else 0.0


def _family_side(u, nj, cj, a0, a1, k0, k1, n, c, tol, disc):
    """Widest family (edges a0 a1 along u and k0 k1 opposite) with an apex inside."""
    def along(p):
        return np.einsum('ij,ij->i', p, u)

    lo = np.maximum(along(a0), np.minimum(along(k0), along(k1)))
    hi = np.minimum(along(a1), np.maximum(along(k0), along(k1)))
    width = np.maximum(cj - np.einsum('ij,ij->i', k0, nj), cj - np.einsum('ij,ij->i', k1, nj))
    base = a0 + (lo - along(a0))[:, None] * u - 0.5 * width[:, None] * nj
    best = 0.0
    for sign in (1.0, -1.0):
        # The apex slides along u over [0, hi - lo]: clip that range by every edge, for the
        # pairs whose apex segment reaches the disc holding K.
        start = base + (sign * 0.5 * _SQRT3 * width)[:, None] * u
        along_centre = np.clip(np.einsum('ij,ij->i', disc[0] - start, u), 0.0,
                               np.maximum(hi - lo, 0.0))
        gap = disc[0] - start - along_centre[:, None] * u
        keep = (lo <= hi + tol) & (np.hypot(gap[:, 0], gap[:, 1]) <= disc[1])
        if not np.any(keep):
            continue
        rate = u[keep] @ n.T                                           # (pairs, edges)
        slack = c + tol - start[keep] @ n.T
        with np.errstate(divide='ignore', invalid='ignore'):
            ratio = slack / rate
        upper = np.min(np.where(rate > 0.0, ratio, np.inf), axis=1)
        lower = np.max(np.where(rate < 0.0, ratio, -np.inf), axis=1)
        blocked = np.any((rate == 0.0) & (slack < 0.0), axis=1)
        ok = ~blocked & (np.maximum(lower, 0.0) <= np.minimum(upper, (hi - lo)[keep] + tol))
        if np.any(ok):
            best = max(best, float(width[keep][ok].max()))
    return best
