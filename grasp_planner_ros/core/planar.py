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
Optimum planar grasps of convex polygons (Mirtich and Canny, sections 3.1 and 4.1).

Both solvers work on the support function h(u) = max_v v.u of the hull vertices.  With the
hull's edge normal angles phi_j sorted, the support vertex is constant between consecutive
phi_j, so

* the width w(theta) = h(u(theta)) + h(-u(theta)) (period pi) changes its antipodal pair only
  at the angles phi_j mod pi: the diameter (maximum chord) is the longest of those O(h)
  antipodal pairs (rotating calipers, vectorised);
* the triameter t(theta) = (2 / sqrt 3) sum_k h(u(theta + 2 pi k / 3)) (period 2 pi / 3)
  changes its support triple only at phi_j mod (2 pi / 3).  On each piece it equals
  (2 / sqrt 3) |S| cos(theta + arg S) with S = sum_k conj(z_k) omega^k, omega = exp(2 pi i / 3),
  whose maximum over the piece is closed form.  The global maximum is the best piece.

Everything is vectorised over the O(h) pieces; the only super-linear step is one sort of the
edge angles (the paper's linear-time merge of already cyclically sorted lists, done by numpy).
"""

from dataclasses import dataclass

import numpy as np
from scipy.spatial import QhullError

from .errors import DegenerateShapeError
from .hull import hull_vertices
from .tolerances import REL_DEGENERATE

__all__ = ['ChordSolution', 'TriangleSolution', 'convex_hull_2d', 'max_chord',
           'max_circumscribing_triangle', 'TWO_PI_3', 'SIDE_PER_SUPPORT']

#: Angle between the faces of an equilateral triangle (radians).
TWO_PI_3 = 2.0 * np.pi / 3.0

#: Side of an equilateral triangle per unit of summed support values: s = (2/sqrt3) sum h.
SIDE_PER_SUPPORT = 2.0 / np.sqrt(3.0)

#: Pieces of the width or triameter function evaluated per vectorised block.
_PIECE_CHUNK = 1 << 12


@dataclass(frozen=True)
class ChordSolution:
    """
    The maximum chord of a convex polygon.

    Attributes
    ----------
    indices : (2,) int array
        Hull-vertex indices of the chord's end points.
    length : float
        Chord length, input units.

    """

    indices: np.ndarray
    length: float


@dataclass(frozen=True)
class TriangleSolution:
    """
    The largest circumscribing equilateral triangle of a convex polygon.

    Attributes
    ----------
    theta : float
        Angle (radians) of the outward normal u_0 of the first side; u_k is at
        theta + 2 pi k / 3.
    directions : (3, 2) float array
        Outward unit normals u_k of the triangle's sides.
    indices : (3,) int array
        Hull-vertex index touching each side (the support vertex of u_k).
    outer_side : float
        Side length s_o, input units.

    """

    theta: float
    directions: np.ndarray
    indices: np.ndarray
    outer_side: float


def convex_hull_2d(points, noise=0.0):
    """
    Return the counter-clockwise hull vertices of *points*.

    Parameters
    ----------
    points : (n, 2) float array, finite, any units
        Points, preferably centred near the origin (the caller's job, for accuracy).
    noise : float
        Absolute uncertainty of the coordinates, input units (0: exact).  Centred points
        carry the rounding of the offset that was removed; a hull area below noise times the
        points' size is then only that rounding, and counts as zero.

    Returns
    -------
    hull : (h, 2) float array
        Hull vertices in counter-clockwise order, no duplicates, no collinear vertices.

    Raises
    ------
    DegenerateShapeError
        Fewer than three distinct points, or all points collinear (zero area).

    """
    scale = float(np.max(np.abs(points))) if points.size else 0.0
    if points.shape[0] < 3 or scale == 0.0:
        raise DegenerateShapeError(
            f'need at least 3 distinct points, got {_distinct_count(points)}')
    try:
        vertices, area = hull_vertices(points, scale)
    except QhullError:
        count = _distinct_count(points)
        if count < 3:
            raise DegenerateShapeError(
                f'need at least 3 distinct points, got {count}') from None
        raise DegenerateShapeError('all points are collinear (zero area)') from None
    if area <= max(REL_DEGENERATE * scale, noise) * scale:
        raise DegenerateShapeError('all points are collinear (zero area)')
    return vertices


def _distinct_count(points):
    return int(np.unique(points, axis=0).shape[0]) if points.size else 0


def _edge_normal_angles(hull):
    """Outward normal angle of edge j (hull[j] -> hull[j + 1]), in [0, 2 pi)."""
    edges = np.roll(hull, -1, axis=0) - hull
    # For a counter-clockwise polygon the outward normal of edge (dx, dy) is (dy, -dx).
    return np.mod(np.arctan2(-edges[:, 0], edges[:, 1]), 2.0 * np.pi)


class _Support:
    """Support-vertex look-up for a convex polygon from its sorted edge normal angles."""

    def __init__(self, hull):
        phi = _edge_normal_angles(hull)
        order = np.argsort(phi, kind='stable')
        self.phi = phi
        self.sorted_phi = phi[order]
        # Between phi_j and phi_{j+1} (cyclically) the support vertex is hull[j + 1].
        self.vertex_after = (order + 1) % hull.shape[0]

    def index(self, angles):
        """Support vertex index of each direction angle (radians, any range)."""
        a = np.mod(angles, 2.0 * np.pi)
        k = np.searchsorted(self.sorted_phi, a, side='right') - 1
        return self.vertex_after[k]   # k == -1 wraps to the last edge, as it should


def _pieces(phi, period):
    """Start and end angles of the pieces of [0, period) cut at phi mod period."""
    cuts = np.unique(np.mod(phi, period))
    lo = cuts
    hi = np.append(cuts[1:], cuts[0] + period)
    return lo, hi


def max_chord(hull):
    """
    Return the maximum chord (diameter) of a convex polygon.

    Parameters
    ----------
    hull : (h, 2) float array
        Counter-clockwise hull vertices, as from :func:`convex_hull_2d`.

    Returns
    -------
    ChordSolution

    """
    support = _Support(hull)
    lo, hi = _pieces(support.phi, np.pi)
    best, best_len2 = None, -1.0
    for start in range(0, len(lo), _PIECE_CHUNK):   # chunks bound the temporaries' memory
        mid = 0.5 * (lo[start:start + _PIECE_CHUNK] + hi[start:start + _PIECE_CHUNK])
        a = support.index(mid)
        b = support.index(mid + np.pi)
        d = hull[a] - hull[b]
        length2 = np.einsum('ij,ij->i', d, d)
        k = int(np.argmax(length2))
        if length2[k] > best_len2:
            best, best_len2 = (a[k], b[k]), float(length2[k])
    return ChordSolution(indices=np.array(best), length=float(np.sqrt(best_len2)))


def max_circumscribing_triangle(hull):
    """
    Return the largest circumscribing equilateral triangle of a convex polygon.

    Parameters
    ----------
    hull : (h, 2) float array
        Counter-clockwise hull vertices, as from :func:`convex_hull_2d`.

    Returns
    -------
    TriangleSolution

    """
    support = _Support(hull)
    lo, hi = _pieces(support.phi, TWO_PI_3)
    offsets = np.array([0.0, TWO_PI_3, 2.0 * TWO_PI_3])
    omega = np.exp(1j * offsets)
    best = (-np.inf, 0.0, None)
    for start in range(0, len(lo), _PIECE_CHUNK):   # chunks bound the temporaries' memory
        value, theta, idx = _best_pieces(hull, support, lo[start:start + _PIECE_CHUNK],
                                         hi[start:start + _PIECE_CHUNK], offsets, omega)
        k = int(np.argmax(value))
        if value[k] > best[0]:
            best = (float(value[k]), float(theta[k]), idx[k])
    _, th, indices = best
    angles = th + offsets
    directions = np.column_stack([np.cos(angles), np.sin(angles)])
    # Recompute the side from the chosen contacts in the chosen frame (no cancellation).
    total = float(np.einsum('ij,ij->', hull[indices], directions))
    return TriangleSolution(theta=th, directions=directions, indices=np.array(indices),
                            outer_side=SIDE_PER_SUPPORT * total)


def _best_pieces(hull, support, lo, hi, offsets, omega):
    """Closed-form maximum of the triameter on each piece [lo, hi]: (value, theta, triple)."""
    mid = 0.5 * (lo + hi)
    idx = support.index(mid[:, None] + offsets[None, :])          # (p, 3)
    pts = hull[idx]                                               # (p, 3, 2)
    s = ((pts[..., 0] - 1j * pts[..., 1]) * omega[None, :]).sum(axis=1)   # sum conj(z) w^k
    mag = np.abs(s)
    arg = np.angle(s)
    # Re(exp(i theta) S) = |S| cos(theta + arg S) peaks at theta = -arg S (mod 2 pi).
    delta = np.mod(-arg - lo, 2.0 * np.pi)
    inside = delta <= (hi - lo)
    val_lo = mag * np.cos(lo + arg)
    val_hi = mag * np.cos(hi + arg)
    theta = np.where(inside, lo + delta, np.where(val_lo >= val_hi, lo, hi))
    value = np.where(inside, mag, np.maximum(val_lo, val_hi))
    return value, theta, idx
