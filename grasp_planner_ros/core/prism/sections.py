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
Exact sections and projected slabs of a convex polytope, as planar polygons.

The inscribed-prism search (:mod:`.inscribed`) needs two planar views of the hull H, both
in the frame :func:`plane_basis` gives the plane normal to a unit nu:

* the section H n {x.nu = t}: the vertices of H on the plane and the crossings of its
  edges (:meth:`Solid.cut`), which all lie on the section's boundary, ordered by
  :func:`section_polygon`; its inscribed triangle is a lower bound (it is achieved);
* the projection along nu of the slab {lo <= x.nu <= hi} of H (:meth:`Solid.slab`, hulled
  by :func:`shadow_polygon`), whose contained triangle bounds the cells from above.

Both polygons only move inwards under rounding (points dropped, never added), as a lower
bound may; the upper bound adds its own slack for that (:mod:`.inscribed_bounds`).
"""

import math

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from ..errors import DegenerateShapeError
from ..planar import convex_hull_2d
from ..tolerances import ANGLE_TOL, REL_DEGENERATE, REL_DUPLICATE

__all__ = ['Solid', 'plane_basis', 'section_polygon', 'shadow_polygon']

#: Vertices of a polygon closer than this many REL_DUPLICATE of its span are merged.
_DUPLICATE_FACTOR = 4.0


class Solid:
    """
    A convex polytope's vertices and edges, and its sections and projected slabs.

    Parameters
    ----------
    points : (m, 3) float array, any units and frame
        Finite points (validated by the caller); interior points are dropped.

    Raises
    ------
    DegenerateShapeError
        Fewer than four points, or a hull of zero volume.

    """

    def __init__(self, points):
        radius = float(np.sqrt(np.max(np.einsum('ij,ij->i', points, points))))
        if points.shape[0] < 4 or radius == 0.0:
            raise DegenerateShapeError(
                f'need at least 4 non-coplanar points, got {points.shape[0]}')
        try:
            hull = ConvexHull(points)
        except QhullError:
            raise DegenerateShapeError('vertices are coplanar (zero volume)') from None
        if hull.volume <= REL_DEGENERATE * radius ** 3:
            raise DegenerateShapeError('vertices are coplanar (zero volume)')
        index = np.full(points.shape[0], -1)
        index[hull.vertices] = np.arange(len(hull.vertices))
        self.vertices = points[hull.vertices]
        tri = index[hull.simplices]
        pairs = np.sort(np.vstack([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [0, 2]]]), axis=1)
        self.edges = np.unique(pairs, axis=0)
        # Distinct facet planes (unit normal, offset), coplanar simplices merged.
        scaled = hull.equations / np.r_[1.0, 1.0, 1.0, radius]
        _, first = np.unique(np.round(scaled, 9), axis=0, return_index=True)
        self.facets = hull.equations[np.sort(first)]
        # Vertex-simplex incidences sorted by vertex, for the silhouette test of slab().
        owner = tri.ravel()
        order = np.argsort(owner, kind='stable')
        self._incident = np.repeat(np.arange(len(tri)), 3)[order]
        self._starts = np.flatnonzero(np.r_[True, owner[order][1:] != owner[order][:-1]])
        self._normals = hull.equations[:, :3]
        self.radius = radius
        self.tol = REL_DUPLICATE * radius

    def cut(self, heights, t, with_vertices=True):
        """Points of H in the plane x.nu = t ((k, 3)); *heights* = vertices @ nu."""
        off = heights - t
        a, b = self.edges[:, 0], self.edges[:, 1]
        oa, ob = off[a], off[b]
        cross = ((oa > self.tol) & (ob < -self.tol)) | ((oa < -self.tol) & (ob > self.tol))
        a, b, oa, ob = a[cross], b[cross], oa[cross], ob[cross]
        lam = (oa / (oa - ob))[:, None]
        points = self.vertices[a] + lam * (self.vertices[b] - self.vertices[a])
        if not with_vertices:
            return points
        return np.vstack([self.vertices[np.abs(off) <= self.tol], points])

    def slab(self, normal, heights, lo, hi):
        """
        Points whose projection along *normal* has the hull of H's slab lo <= x.nu <= hi.

        A vertex of the slab projects to a vertex of its shadow only if its normal cone holds
        a vector normal to nu, i.e. its incident facet normals have nu-components of both
        signs (the silhouette); other vertices of H strictly inside the slab are dropped.
        """
        along = self._normals @ normal
        incident = along[self._incident]
        low = np.minimum.reduceat(incident, self._starts)
        high = np.maximum.reduceat(incident, self._starts)
        near = (heights >= lo - self.tol) & (heights <= hi + self.tol)
        rim = (np.abs(heights - lo) <= self.tol) | (np.abs(heights - hi) <= self.tol)
        keep = near & ((low <= ANGLE_TOL) & (high >= -ANGLE_TOL) | rim)
        return np.vstack([self.vertices[keep], self.cut(heights, lo, False),
                          self.cut(heights, hi, False)])


def plane_basis(normal):
    """
    Return the (2, 3) rows e1, e2 of the plane of a unit *normal*, with e1 x e2 = normal.

    e1 = normal x e, e the frame axis least aligned with the normal.  (The same frame as
    :func:`~grasp_planner_ros.core.pose.plane_axes` up to order and sign, but rounded
    differently: the search's numbers are recorded with this one.)
    """
    x, y, z = normal
    if abs(x) <= abs(y) and abs(x) <= abs(z):       # helper e_x: e1 = normal x e_x
        e1 = np.array([0.0, z, -y])
    elif abs(y) <= abs(z):
        e1 = np.array([-z, 0.0, x])
    else:
        e1 = np.array([y, -x, 0.0])
    e1 /= math.sqrt(e1 @ e1)
    e2 = np.array([y * e1[2] - z * e1[1], z * e1[0] - x * e1[2], x * e1[1] - y * e1[0]])
    return np.stack([e1, e2])


def _merge_distance(span):
    """Distance under which two vertices of a polygon of the given span are one."""
    return _DUPLICATE_FACTOR * REL_DUPLICATE * span


def shadow_polygon(points3, basis):
    """
    Return the CCW 2-D hull of (k, 3) *points3* @ basis.T, (h, 2), or None without area.

    Vertices the planar kernel would call repeated (edges below REL_DUPLICATE of the
    polygon's scale) are merged, in order: the polygon moves by rounding only, inwards.
    """
    if len(points3) < 3:
        return None
    try:
        poly = convex_hull_2d(points3 @ basis.T)
    except DegenerateShapeError:
        return None
    merge = _merge_distance(2.0 * float(np.max(np.abs(poly - poly.mean(axis=0)))))
    step = np.abs(poly - _previous(poly)).max(axis=1)
    if np.all(step > merge):
        return poly
    kept = [poly[0]]
    for p in poly[1:]:
        if np.abs(p - kept[-1]).max() > merge:
            kept.append(p)
    while len(kept) > 1 and np.abs(kept[-1] - kept[0]).max() <= merge:
        kept.pop()
    return np.array(kept) if len(kept) >= 3 else None


def section_polygon(points):
    """
    Return the CCW polygon (h, 2) of (k, 2) points all on its boundary (a section's), or None.

    Sorted by angle about their mean; then repeated points (closer than REL_DUPLICATE of the
    span) and points collinear with their neighbours are dropped.  Used for lower bounds
    only: dropping a point that rounding put just outside only moves the polygon inwards.
    """
    if len(points) < 3:
        return None
    rel = points - points.mean(axis=0)
    poly = points[np.argsort(np.arctan2(rel[:, 1], rel[:, 0]), kind='stable')]
    span = 2.0 * float(np.max(np.abs(rel)))
    if span == 0.0:
        return None
    step = np.abs(poly - _previous(poly)).max(axis=1)
    poly = poly[step > _merge_distance(span)]
    if len(poly) < 3:
        return None
    prev = poly - _previous(poly)
    nxt = _following(poly) - poly
    turn = prev[:, 0] * nxt[:, 1] - prev[:, 1] * nxt[:, 0]
    poly = poly[turn > ANGLE_TOL * np.hypot(*prev.T) * np.hypot(*nxt.T)]
    if len(poly) < 3:
        return None
    x, y = poly[:, 0], poly[:, 1]
    area = 0.5 * float(x @ _following(y) - _following(x) @ y)
    return poly if area > REL_DEGENERATE * span * span else None


def _following(a):
    """Rows shifted back by one, cyclically: row i holds a[i + 1]."""
    return np.concatenate((a[1:], a[:1]))


def _previous(a):
    """Rows shifted forward by one, cyclically: row i holds a[i - 1]."""
    return np.concatenate((a[-1:], a[:-1]))
