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
Quality of a given planar grasp after Mirtich and Canny: Q1, Q2, force closure, category.

Conventions (all in the grip plane):

* ``n_k`` is the unit inward push direction of finger ``k``, ``t_k = J n_k`` its tangent
  (``J`` the rotation by +90 degrees), and the two friction-cone edges are ``n_k +/- mu t_k``
  (unit normal projection, angle ``phi = atan(mu)`` with ``n_k``).
* A finger applies ``a_k n_k + b_k t_k`` with ``a_k >= 0`` and ``|b_k| <= mu a_k``.  The finger
  force norm is taken over the normal components: L1 ``sum a_k``, L-infinity ``max a_k``.
* The moment of a planar force ``f`` applied at ``r`` is the scalar ``r x f``; note that
  ``r x t_k = r . n_k``.

Q1 (dimensionless) is the radius of the largest origin-centred disc inside the set of forces
reachable with unit norm, computed exactly as a polygon: the convex hull of the origin and the
cone edges under L1, the Minkowski sum of the cones truncated at unit normal force under
L-infinity (figures 4 and 5 of the paper).  It does not depend on the contact positions.

Q2 (input units of length) is the worst-case (either sign) pure moment normal to the plane
resisted with unit norm and zero net force.  The paper's closed forms are used where a
per-finger bound certifies them exact (colinear opposed pairs; equilateral triples under
L-infinity, equation 4); every other grasp solves two small linear programs.

Force closure holds when the contact wrench edges ``(e, r x e)`` positively span R^3, i.e.
the origin lies strictly inside their convex hull.  That is exactly Q1 > 0 and Q2 > 0, which
is how it is computed: Q1 > 0 says every planar force is reached by some wrench of the cone,
Q2 > 0 that pure moments of both signs are, and adding pure moments to the former reaches
every wrench (the converse is immediate).
"""

from dataclasses import dataclass
import itertools
import math
from typing import Optional

import numpy as np
from scipy.optimize import linprog

from .errors import InvalidParameterError, InvalidShapeError
from .inplane import inplane_moment, min_altitude
from .result import frozen_array
from .tolerances import ANGLE_TOL, REL_CATEGORY, REL_LP_ZERO, REL_QUALITY_ZERO
from .validation import as_point_array, check_fingers, check_friction, check_norm

__all__ = ['GraspEvaluation', 'evaluate_grasp', 'q1_category_guaranteed']

_SQRT3 = math.sqrt(3.0)
_TWO_THIRDS_PI = 2.0 * math.pi / 3.0

#: Theorem 3: largest friction angle (degrees, exclusive) for which, under L-infinity, the
#: paper's categories still maximise Q1, by finger count.
_THEOREM3_MAX_PHI_DEG = {2: 30.0, 3: 10.0}


@dataclass(frozen=True)
class GraspEvaluation:
    """
    Quality of one planar grasp, in the input's frame and units.

    Attributes
    ----------
    category : str
        'colinear', 'parallel' or 'non-parallel' for two fingers; 'equilateral' or
        'non-equilateral' for three.
    grip_center : (2,) float array, read-only, input units, input frame
        Center of grip (Definitions 4 and 5; see :func:`evaluate_grasp` for other cases).
    q1 : float
        Largest in-plane force resisted in every direction with unit finger-force norm
        (dimensionless).
    q2 : float
        Smallest worst-case pure moment normal to the plane resisted with unit finger-force
        norm (input units of length).
    force_closure : bool
        Whether the grasp resists every planar wrench.
    chord_length : float or None
        Distance between the two contacts (two fingers only), input units.
    outer_side, inner_side : float or None
        Sides s_o and s_i of the outer and inner triangles (three fingers only), input units;
        None when the triangle is not defined (two of its lines parallel).
    min_altitude : float or None
        Smallest altitude of the contact triangle (three fingers only), input units.
    q_inplane : float or None
        Worst-case moment within the grip plane resisted with unit finger-force norm (three
        fingers only; :mod:`.inplane`), input units of length.

    """

    category: str
    grip_center: np.ndarray
    q1: float
    q2: float
    force_closure: bool
    chord_length: Optional[float] = None
    outer_side: Optional[float] = None
    inner_side: Optional[float] = None
    min_altitude: Optional[float] = None
    q_inplane: Optional[float] = None


def q1_category_guaranteed(fingers, friction, norm):
    """
    Return whether the paper's category provably maximises Q1 (Theorem 3).

    Always True under L1.  Under L-infinity True only when the friction angle
    ``phi = atan(mu)`` is below 30 degrees for two fingers or below 10 degrees for three.

    Raises
    ------
    InvalidParameterError
        If *fingers* is not 2 or 3, *friction* is not a finite number >= 0 or *norm* is not
        'l1' or 'linf'.

    """
    fingers = check_fingers(fingers)
    mu = check_friction(friction)
    norm = check_norm(norm)
    if norm == 'l1':
        return True
    return math.degrees(math.atan(mu)) < _THEOREM3_MAX_PHI_DEG[fingers]


def evaluate_grasp(contacts, normals, friction, norm='l1'):
    """
    Evaluate a two- or three-finger planar grasp.

    Parameters
    ----------
    contacts : (k, 2) float, any units, any frame
        Contact points, k in {2, 3}.
    normals : (k, 2) float, same frame
        Inward push directions; normalised here, any nonzero length accepted.
    friction : float
        Coulomb friction coefficient mu >= 0.
    norm : str
        Finger-force norm, 'l1' or 'linf'.

    Returns
    -------
    GraspEvaluation
        Category, center of grip, Q1, Q2, force closure, the chord or triangle sides and,
        for three fingers, the contact triangle's minimum altitude and ``q_inplane``.
        Two fingers: lines of action within ``ANGLE_TOL`` of parallel are 'colinear' when
        they are within ``REL_CATEGORY`` times the chord of each other (whatever the push
        senses, as in the paper's definition by lines of action), else 'parallel'.  Three
        fingers: 'equilateral' when every pair of normals is within ``ANGLE_TOL`` of 120
        degrees apart; the center of grip is then the centroid of the inner triangle (the
        concurrency point when it is degenerate).  For a non-equilateral triple the center
        is the point minimising the summed squared distances to the three lines of action
        (the symmedian point of their triangle; when all three lines are parallel the
        minimiser closest to the contact centroid), and the reported sides are the mean side
        lengths (perimeter / 3) of the triangles formed by the lines perpendicular to the
        normals through the contacts (outer) and by the lines of action (inner).

    Raises
    ------
    InvalidShapeError
        If *contacts* or *normals* is not an (k, 2) finite numeric array, the two shapes
        differ, or a normal has zero length.
    InvalidParameterError
        If k is not 2 or 3, *friction* is not a finite number >= 0 or *norm* is unknown.

    """
    mu = check_friction(friction)
    norm = check_norm(norm)
    pts = as_point_array(contacts, dims=(2,), name='contacts')
    k = pts.shape[0]
    if k not in (2, 3):
        raise InvalidParameterError(f'a grasp needs 2 or 3 contacts, got {k}')
    nrm = as_point_array(normals, dims=(2,), name='normals')
    if nrm.shape != pts.shape:
        raise InvalidShapeError(
            f'normals must have the shape of contacts {pts.shape}, got {nrm.shape}')
    nrm = _unit_rows(nrm)
    return _evaluate(pts, nrm, mu, norm)


def _unit_rows(vecs):
    """Return the rows of *vecs* normalised, raising on a zero-length row."""
    peak = np.max(np.abs(vecs), axis=1)
    for row in np.flatnonzero(peak == 0.0):
        raise InvalidShapeError(f'normals row {int(row)} has zero length')
    pre = vecs / peak[:, None]          # pre-scaled: no overflow or underflow in hypot
    return pre / np.hypot(pre[:, 0], pre[:, 1])[:, None]


def _perp(vecs):
    """Rotate (..., 2) vectors by +90 degrees."""
    return np.stack([-vecs[..., 1], vecs[..., 0]], axis=-1)


def _cross(a, b):
    """Scalar cross products of (..., 2) vectors."""
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def _evaluate(pts, nrm, mu, norm):
    """Evaluate a validated grasp: pts (k, 2) finite, nrm (k, 2) unit."""
    # Work in a unit-size frame: divide by the largest coordinate (no overflow), centre on the
    # contact centroid and divide by the largest centroid distance.  Lengths are multiplied
    # back by ``size`` at the end.
    mag = float(np.max(np.abs(pts)))
    mag = mag if mag > 0.0 else 1.0
    scaled = pts / mag
    centroid = scaled.mean(axis=0)
    rel = scaled - centroid
    spread = float(np.max(np.hypot(rel[:, 0], rel[:, 1])))
    spread = spread if spread > 0.0 else 1.0
    unit = rel / spread
    size = mag * spread

    tang = _perp(nrm)
    q1 = _q1(nrm, tang, mu, norm)
    if pts.shape[0] == 2:
        geo = _two_finger_geometry(unit, nrm)
    else:
        geo = _three_finger_geometry(unit, nrm)
    category, center, chord, outer, inner = geo
    q2 = None
    if category == 'colinear' and float(np.dot(nrm[0], nrm[1])) < 0.0:
        q2 = _colinear_q2(chord, mu, norm)
    elif category == 'equilateral' and norm == 'linf':
        q2 = _equilateral_q2(unit, nrm, center, outer, inner, mu)
    elif norm == 'l1':
        q2 = _q2_l1_vertices(unit, nrm, tang, mu)
    if q2 is None:
        q2 = _q2_lp(unit, nrm, tang, mu, norm)
    closure = q1 > 0.0 and q2 > 0.0
    altitude = min_altitude(unit) * size if pts.shape[0] == 3 else None
    grip_center = frozen_array((centroid + spread * center) * mag, shape=(2,))

    def _length(value):
        return None if value is None else float(value * size)

    return GraspEvaluation(
        category=category,
        grip_center=grip_center,
        q1=float(q1),
        q2=float(max(0.0, q2) * size),
        force_closure=bool(closure),
        chord_length=_length(chord),
        outer_side=_length(outer),
        inner_side=_length(inner),
        min_altitude=altitude,
        q_inplane=None if altitude is None else inplane_moment(altitude, mu, norm),
    )


# ----------------------------------------------------------------------------------------
# Categories and centers of grip (unit frame)
# ----------------------------------------------------------------------------------------

def _line_angle(n_a, n_b):
    """Angle in [0, pi/2] between the lines spanned by unit vectors *n_a* and *n_b*."""
    return math.atan2(abs(float(_cross(n_a, n_b))), abs(float(np.dot(n_a, n_b))))


def _two_finger_geometry(unit, nrm):
    """Category, center, chord and sides (None) of a two-finger grasp (unit frame)."""
    p1, p2 = unit
    n1, n2 = nrm
    chord = float(np.hypot(*(p2 - p1)))
    if _line_angle(n1, n2) <= ANGLE_TOL:
        center = 0.5 * (p1 + p2)
        offset = abs(float(_cross(n1, p2 - p1)))     # distance between the lines of action
        if offset <= REL_CATEGORY * chord:
            return 'colinear', center, chord, None, None
        return 'parallel', center, chord, None, None
    # Definition 4: the intersection p1 + s n1 of the two lines of action.
    s = float(_cross(p2 - p1, n2) / _cross(n1, n2))
    return 'non-parallel', p1 + s * n1, chord, None, None


def _colinear_q2(chord, mu, norm):
    """
    Closed-form Q2 (unit frame) of an opposed colinear pair of chord length *chord*.

    About the midpoint the normal forces have no moment and each tangential force has lever
    arm chord / 2, so ``s * M <= mu (chord / 2) (a_1 + a_2)``; equality holds for the balanced
    choice a_1 = a_2, b_1 = b_2 = +/- mu a_1.  Hence Q2 = mu chord / 2 under L1 (the paper's
    theorem 1) and mu chord under L-infinity.
    """
    return mu * chord * (0.5 if norm == 'l1' else 1.0)


def _three_finger_geometry(unit, nrm):
    """Category, center, chord (None) and sides of a three-finger grasp (unit frame)."""
    pairs = ((0, 1), (1, 2), (0, 2))
    equilateral = all(
        abs(math.atan2(float(_cross(nrm[i], nrm[j])), float(np.dot(nrm[i], nrm[j])))
            - _TWO_THIRDS_PI * math.copysign(1.0, float(_cross(nrm[i], nrm[j]))))
        <= ANGLE_TOL
        for i, j in pairs)
    v_in = _perp(nrm)                               # unit normals of the lines of action
    if equilateral:
        # Three lines x . v_k = c_k with the v_k 120 degrees apart (sum zero): side
        # (2 / sqrt 3) |sum c_k|, centroid (2 / 3) sum c_k v_k.
        c_in = np.einsum('ij,ij->i', unit, v_in)
        c_out = -np.einsum('ij,ij->i', unit, nrm)   # outer faces: outward normals -n_k
        inner = 2.0 / _SQRT3 * abs(float(c_in.sum()))
        outer = 2.0 / _SQRT3 * abs(float(c_out.sum()))
        center = 2.0 / 3.0 * (c_in[:, None] * v_in).sum(axis=0)
        return 'equilateral', center, None, outer, inner
    center = _least_squares_point(unit, nrm)
    outer = _mean_side(unit, nrm)
    inner = _mean_side(unit, v_in)
    return 'non-equilateral', center, None, outer, inner


def _least_squares_point(unit, nrm):
    """
    Point minimising the summed squared distances to the lines of action.

    Solves ``(sum P_k) x = sum P_k p_k`` with ``P_k = I - n_k n_k^T`` by pseudo-inverse, so
    that all-parallel lines give the minimiser closest to the contact centroid (the origin of
    the unit frame), never NaN.
    """
    proj = np.eye(2)[None, :, :] - nrm[:, :, None] * nrm[:, None, :]
    lhs = proj.sum(axis=0)
    rhs = np.einsum('kij,kj->i', proj, unit)
    return np.linalg.pinv(lhs, rcond=ANGLE_TOL ** 2) @ rhs


def _mean_side(unit, line_normals):
    """Perimeter / 3 of the triangle of lines ``x . m_k = p_k . m_k``, or None if undefined."""
    offsets = np.einsum('ij,ij->i', unit, line_normals)
    verts = []
    for i, j in ((0, 1), (1, 2), (2, 0)):
        det = float(_cross(line_normals[i], line_normals[j]))
        if abs(det) <= math.sin(ANGLE_TOL):
            return None
        # Cramer's rule for m_i . x = c_i, m_j . x = c_j.
        x = (offsets[i] * line_normals[j, 1] - offsets[j] * line_normals[i, 1]) / det
        y = (line_normals[i, 0] * offsets[j] - line_normals[j, 0] * offsets[i]) / det
        verts.append((x, y))
    verts = np.asarray(verts)
    edges = verts - np.roll(verts, -1, axis=0)
    return float(np.hypot(edges[:, 0], edges[:, 1]).sum() / 3.0)


def _equilateral_q2(unit, nrm, center, outer, inner, mu):
    """
    Closed-form Q2 (unit frame) of an equilateral grasp under L-infinity, if certified.

    About the center of grip let ``A_k = r_k x n_k`` and ``B_k = r_k . n_k`` (the moment arms
    of the normal and tangential forces).  For either sign s, ``s M <= sum a_k (s A_k +
    mu |B_k|)``.  When the B_k share one sign and ``mu |B_k| >= |A_k|`` for every finger, the
    balanced choice a_k = 1, b_k = +/- mu attains this bound for both signs, and the worst
    sign gives the paper's equation 4, ``(sqrt 3 / 2)(mu s_o - s_i)``.  Otherwise None is
    returned and the LP decides.
    """
    arm = unit - center
    a_arm = _cross(arm, nrm)
    b_arm = np.einsum('ij,ij->i', arm, nrm)
    same_sign = bool(np.all(b_arm >= 0.0) or np.all(b_arm <= 0.0))
    if not same_sign or not bool(np.all(mu * np.abs(b_arm) >= np.abs(a_arm))):
        return None
    return max(0.0, 0.5 * _SQRT3 * (mu * outer - inner))


# ----------------------------------------------------------------------------------------
# Q1: exact force polygons
# ----------------------------------------------------------------------------------------

def _hull_2d(points):
    """
    Counter-clockwise convex hull of 2-D points (monotone chain, strict turns only).

    *points* is a list of (x, y) float tuples (a few dozen at most: plain Python is faster
    than array calls here); returns the hull as such a list.
    """
    pts = sorted(points)

    def turn(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower, upper = [], []
    for p in pts:
        while len(lower) >= 2 and turn(lower[-2], lower[-1], p) <= 0.0:
            lower.pop()
        lower.append(p)
    for p in reversed(pts):
        while len(upper) >= 2 and turn(upper[-2], upper[-1], p) <= 0.0:
            upper.pop()
        upper.append(p)
    return lower[:-1] + upper[:-1]


def _force_points(nrm, tang, mu, norm):
    """Vertices (with redundancy) of the force set reachable with unit finger-force norm."""
    edges = [((n[0] + mu * t[0], n[1] + mu * t[1]), (n[0] - mu * t[0], n[1] - mu * t[1]))
             for n, t in zip(nrm.tolist(), tang.tolist())]
    if norm == 'l1':
        return [(0.0, 0.0)] + [e[0] for e in edges] + [e[1] for e in edges]
    # Minkowski sum of the triangles {0, plus_k, minus_k}: every choice of one vertex each.
    sums = [(0.0, 0.0)]
    for plus, minus in edges:
        sums = [(sx + vx, sy + vy) for sx, sy in sums
                for vx, vy in ((0.0, 0.0), plus, minus)]
    return sums


def _q1(nrm, tang, mu, norm):
    """Q1: distance from the origin to the boundary of the force polygon, 0 if not inside."""
    pts = _force_points(nrm, tang, mu, norm)
    hull = _hull_2d(pts)
    if len(hull) < 3:
        return 0.0
    # Signed distance of the origin to the left of each counter-clockwise edge a -> b.
    dist = min((a[0] * b[1] - a[1] * b[0]) / math.hypot(b[0] - a[0], b[1] - a[1])
               for a, b in zip(hull, hull[1:] + hull[:1]))
    scale = max(math.hypot(x, y) for x, y in pts)
    return dist if dist > REL_QUALITY_ZERO * scale else 0.0


# ----------------------------------------------------------------------------------------
# Q2: exact vertex enumeration (L1) and linear program (general)
# ----------------------------------------------------------------------------------------

#: Index triples of the friction-cone edges, by finger count (2k edges).
_EDGE_TRIPLES = {k: np.array(list(itertools.combinations(range(2 * k), 3))) for k in (2, 3)}


def _q2_l1_vertices(unit, nrm, tang, mu):
    """
    Q2 in the unit frame under L1 by enumerating the vertices of the balanced force set.

    With edge multipliers ``lambda_j >= 0`` (edge ``e_j = n_k +/- mu t_k`` has unit normal
    projection, so the L1 norm is ``sum lambda_j``), the balanced set ``{lambda >= 0, sum
    lambda_j e_j = 0, sum lambda_j <= 1}`` is the hull of the origin and the normalised
    extreme rays of the cone, whose supports are edge triples (antiparallel pairs appear as
    triples with one zero weight).  A triple's weights are ``(e_j x e_l, e_l x e_i, e_i x
    e_j)``, valid when of one sign.  Returns None when some triple is nearly all-parallel
    (tiny or zero friction with parallel normals), leaving the case to the LP.
    """
    # Plain Python floats: at most 20 triples of 6 edges, faster than array calls.
    normal, tangent, arms = nrm.tolist(), tang.tolist(), unit.tolist() * 2
    edges = ([(a + mu * c, b + mu * d) for (a, b), (c, d) in zip(normal, tangent)]
             + [(a - mu * c, b - mu * d) for (a, b), (c, d) in zip(normal, tangent)])
    moments = [p[0] * e[1] - p[1] * e[0] for p, e in zip(arms, edges)]
    weights = []
    for i, j, m in _EDGE_TRIPLES[unit.shape[0]].tolist():
        (xi, yi), (xj, yj), (xm, ym) = edges[i], edges[j], edges[m]
        lam = (xj * ym - yj * xm, xm * yi - ym * xi, xi * yj - yi * xj)
        peak = max(abs(lam[0]), abs(lam[1]), abs(lam[2]))
        if peak <= ANGLE_TOL * (1.0 + mu * mu):
            return None
        weights.append((lam, peak, (i, j, m)))
    values = []
    for lam, peak, triple in weights:
        sign = -1.0 if lam[0] + lam[1] + lam[2] < 0.0 else 1.0
        lam = [sign * w for w in lam]
        if min(lam) < -REL_QUALITY_ZERO * peak:
            continue
        lam = [max(w, 0.0) for w in lam]
        values.append(sum(w * moments[e] for w, e in zip(lam, triple)) / sum(lam))
    if not values:
        return 0.0
    best = min(max(0.0, max(values)), max(0.0, -min(values)))
    return best if best > REL_QUALITY_ZERO else 0.0


def _q2_lp(unit, nrm, tang, mu, norm):
    """
    Q2 in the unit frame by LP over normal forces a_k and tangential forces b_k.

    Maximises ``s * sum_k (a_k r_k x n_k + b_k r_k . n_k)`` for s = +1 and -1 subject to zero
    net force, ``|b_k| <= mu a_k``, ``0 <= a_k <= 1`` and, under L1, ``sum a_k <= 1``; returns
    the smaller optimum.
    """
    k = unit.shape[0]
    moment = np.concatenate([_cross(unit, nrm), np.einsum('ij,ij->i', unit, nrm)])
    a_eq = np.hstack([nrm.T, tang.T])
    eye = np.eye(k)
    a_ub = [np.hstack([-mu * eye, eye]), np.hstack([-mu * eye, -eye])]
    if norm == 'l1':
        a_ub.append(np.concatenate([np.ones(k), np.zeros(k)])[None, :])
    a_ub = np.vstack(a_ub)
    b_ub = np.zeros(a_ub.shape[0])
    if norm == 'l1':
        b_ub[-1] = 1.0
    bounds = [(0.0, 1.0)] * k + [(None, None)] * k
    best = math.inf
    for sign in (1.0, -1.0):
        res = linprog(-sign * moment, A_ub=a_ub, b_ub=b_ub, A_eq=a_eq, b_eq=np.zeros(2),
                      bounds=bounds, method='highs')
        if res.status != 0:
            raise AssertionError(f'internal: Q2 linear program failed: {res.message}')
        best = min(best, -float(res.fun))
    return best if best > REL_LP_ZERO else 0.0
