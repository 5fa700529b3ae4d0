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
Smooth shapes: the ellipse's analytic optima, and tessellations converging to them.

The oracles (ellipse_oracles) are checked against the circle's closed forms and against
brute force; the planner's sizes on the regular-parameter n-gon P_n are then bracketed by
size(P_n) <= optimum <= size(P_n) / cos(pi / n) (docs/smooth_shapes.md), and its contacts
are checked against the oracle's.  The ellipsoid's prism is approached from below by
surface samples.
"""

import inspect

import ellipse_oracles as eo
from grasp_planner_ros import plan_grasp
from grasp_planner_ros.core import solids
import numpy as np
from oracles import triangle_oracle
import pytest

#: Relative rounding allowed between a planned size and an exact bound.
ROUNDING = 1e-12
#: Relative slack on parameter and angle bounds: atan2's rounding at exact ties.
ANGLE_SLACK = 1e-6
#: Aspect ratios a / b (b = 1) of the oracle table and of the convergence tests.
ORACLE_ASPECTS = (1.0, 1.25, 1.5, 2.0, 3.0, 5.0, 10.0)
ASPECTS = (1.0, 1.5, 2.0, 4.0)
#: Tessellation sizes: every one a multiple of 4 and of 3 (vertices at both axes' ends).
SIZES = (48, 96, 192, 384, 768, 1536)
#: Semi-axes a >= b >= c of the sampled ellipsoids, and their sample sizes.
ELLIPSOIDS = ((3.0, 1.0, 0.4), (2.0, 1.5, 1.0))
SAMPLES = (1000, 4000, 16000)


def _inscribed_available():
    try:
        import grasp_planner_ros.core.inscribed  # noqa: F401
    except ImportError:
        return False
    return 'criterion' in inspect.signature(plan_grasp).parameters


needs_inscribed = pytest.mark.skipif(
    not _inscribed_available(),
    reason="plan_grasp(criterion='inscribed') is not available yet "
           '(grasp_planner_ros.core.inscribed missing)')


def tessellation(a, b, n):
    """Return P_n: the n vertices (a cos t, b sin t), t = 2 pi k / n, (n, 2)."""
    return eo.point(a, b, 2.0 * np.pi * np.arange(n) / n)


def _gauge(a, b, p):
    return (p[..., 0] / a) ** 2 + (p[..., 1] / b) ** 2


def _wrap(angle):
    return (angle + np.pi) % (2.0 * np.pi) - np.pi


def _param(a, b, p):
    """Parameter of the radial projection of p onto the ellipse (affine maps keep rays)."""
    return np.arctan2(p[..., 1] / b, p[..., 0] / a)


def _contact_error(a, b, contacts, expected):
    """Hausdorff distance, in parameter, from the contacts to the nearest symmetric optimum."""
    t = _param(a, b, contacts)
    best = np.inf
    for image in eo.symmetric_images(expected):
        d = np.abs(_wrap(t[:, None] - _param(a, b, image)[None, :]))
        best = min(best, float(max(np.max(np.min(d, axis=1)), np.max(np.min(d, axis=0)))))
    return best


# ---- the oracles -------------------------------------------------------------------------

@pytest.mark.parametrize('radius', [0.3, 1.0, 7.0])
def test_oracles_give_the_circle_closed_forms(radius):
    # Chord 2r, circumscribed side 2 sqrt3 r, inscribed side sqrt3 r.
    r = radius
    assert eo.max_chord_numeric(r, r).side == pytest.approx(2 * r, rel=1e-14)
    assert eo.max_circumscribed(r, r).side == pytest.approx(2 * np.sqrt(3) * r, rel=1e-14)
    assert eo.max_inscribed(r, r).side == pytest.approx(np.sqrt(3) * r, rel=1e-14)
    assert eo.circumscribed_closed_form(r, r).side == pytest.approx(2 * np.sqrt(3) * r,
                                                                    rel=1e-15)
    assert eo.inscribed_closed_form(r, r).side == pytest.approx(np.sqrt(3) * r, rel=1e-15)


@pytest.mark.parametrize('aspect', ORACLE_ASPECTS)
def test_chord_is_the_major_axis(aspect):
    numeric = eo.max_chord_numeric(aspect, 1.0)
    assert numeric.side == pytest.approx(2 * aspect, rel=1e-14)
    if aspect > 1:
        expected = eo.max_chord(aspect, 1.0).contacts
        assert _contact_error(aspect, 1.0, numeric.contacts, expected) <= 1e-6
    # Brute force: all pairs of an odd m-gon, which lies within [cos(pi/m) E, E].
    m = 999
    pts = tessellation(aspect, 1.0, m)
    d = np.sqrt(np.max(np.sum((pts[:, None] - pts[None, :]) ** 2, axis=-1)))
    assert d <= 2 * aspect * (1 + ROUNDING)
    assert 2 * aspect <= d / np.cos(np.pi / m) * (1 + ROUNDING)


@pytest.mark.parametrize('aspect', ORACLE_ASPECTS)
def test_circumscribed_numeric_is_the_closed_form(aspect):
    numeric = eo.max_circumscribed(aspect, 1.0)
    closed = eo.circumscribed_closed_form(aspect, 1.0)
    assert numeric.side == pytest.approx(closed.side, rel=1e-14)
    assert closed.side == pytest.approx(
        2 / np.sqrt(3) * (aspect + np.sqrt(aspect ** 2 + 3)), rel=1e-15)
    if aspect > 1:
        assert _contact_error(aspect, 1.0, numeric.contacts, closed.contacts) <= 1e-6
    # The side depends on theta through cos(6 theta) alone and increases with it: it falls
    # on [0, pi/6] to the minimum (2/sqrt3)(b + sqrt(3a^2 + b^2)) and is pi/3-periodic.
    theta = np.linspace(0.0, np.pi / 6, 20001)
    s = eo.circumscribed_side(aspect, 1.0, theta)
    assert np.all(np.diff(s) <= ROUNDING * s[0])
    assert s[-1] == pytest.approx(2 / np.sqrt(3) * (1 + np.sqrt(3 * aspect ** 2 + 1)),
                                  rel=1e-14)
    np.testing.assert_allclose(eo.circumscribed_side(aspect, 1.0, theta + np.pi / 3), s,
                               rtol=1e-14)
    np.testing.assert_allclose(eo.circumscribed_side(aspect, 1.0, -theta), s, rtol=1e-14)


@pytest.mark.parametrize('aspect', ORACLE_ASPECTS)
def test_circumscribed_against_all_triples(aspect):
    # The all-triples brute force on an m-gon brackets the ellipse's optimum.
    m = 101
    brute = triangle_oracle(tessellation(aspect, 1.0, m))
    side = eo.max_circumscribed(aspect, 1.0).side
    assert brute <= side * (1 + ROUNDING)
    assert side <= brute / np.cos(np.pi / m) * (1 + ROUNDING)


@pytest.mark.parametrize('aspect', ORACLE_ASPECTS)
def test_inscribed_numeric_is_the_closed_form(aspect):
    numeric = eo.max_inscribed(aspect, 1.0)
    closed = eo.inscribed_closed_form(aspect, 1.0)
    assert numeric.side == pytest.approx(closed.side, rel=1e-14)
    for grasp in (numeric, closed):
        p = grasp.contacts
        sides = np.linalg.norm(p - np.roll(p, 1, axis=0), axis=1)
        assert sides == pytest.approx(np.full(3, grasp.side), rel=1e-12)
        assert _gauge(aspect, 1.0, p) == pytest.approx(np.ones(3), abs=1e-14)
        # Inward: the push at each vertex points into the ellipse, normal to it.
        inside = p + 1e-6 * grasp.pushes
        assert np.all(_gauge(aspect, 1.0, inside) < 1.0)
    if aspect > 1:
        assert _contact_error(aspect, 1.0, numeric.contacts, closed.contacts) <= 1e-6
    # The other symmetric candidate, an apex at (a, 0), is smaller: by (a - b)^3 > 0.
    other = 4 * np.sqrt(3) * aspect / (aspect ** 2 + 3)
    assert other <= closed.side * (1 + ROUNDING)
    assert (other < closed.side) == (aspect > 1)


@pytest.mark.parametrize('aspect', (1.0, 1.5, 2.0, 5.0))
def test_inscribed_against_point_pairs(aspect):
    """
    All ordered pairs (A, B) of m points on the ellipse, C = A + R(60)(B - A).

    Shrunk about the centre by 1 / sqrt(max(1, gauge C)) the triangle lies in the ellipse, so
    its side is at most the optimum (no largest contained triangle of an ellipse has a vertex
    off the boundary, see docs/smooth_shapes.md).  The pair nearest the optimum's, within a
    parameter step pi / m of it, moves C by at most d = 2 a pi / m, which bounds the gap.
    """
    a, b, m = aspect, 1.0, 1500
    pts = tessellation(a, b, m)
    best = 0.0
    rot = np.array([[0.5, -np.sqrt(3) / 2], [np.sqrt(3) / 2, 0.5]])
    for lo in range(0, m, 250):
        A = pts[lo:lo + 250, None, :]
        c = A + (pts[None, :, :] - A) @ rot.T
        side = np.linalg.norm(pts[None, :, :] - A, axis=-1)
        best = max(best, float(np.max(side / np.sqrt(np.maximum(1.0, _gauge(a, b, c))))))
    optimum = eo.max_inscribed(a, b).side
    d = 2 * a * np.pi / m
    assert best <= optimum * (1 + ROUNDING)
    assert best >= (optimum - d) / np.sqrt(1 + 2 * a / b ** 2 * d + (d / b) ** 2)


# ---- the tessellations --------------------------------------------------------------------

@pytest.mark.parametrize('aspect', ASPECTS)
def test_tessellation_lies_between_the_scaled_ellipses(aspect):
    # P_n is the affine image diag(a, b) of the regular n-gon, which lies between the discs
    # of radius cos(pi/n) and 1: so cos(pi/n) E is inside P_n, and P_n is inside E.
    a, b = aspect, 1.0
    for n in SIZES:
        pts = tessellation(a, b, n)
        assert np.all(_gauge(a, b, pts) <= 1 + ROUNDING)
        edge = np.roll(pts, -1, axis=0) - pts
        normal = np.column_stack([edge[:, 1], -edge[:, 0]])
        offset = np.einsum('ij,ij->i', normal, pts)
        # The support of cos(pi/n) E in each edge's outward normal is the edge's offset.
        h = np.cos(np.pi / n) * eo.support(a, b, normal)
        assert h == pytest.approx(offset, rel=1e-13)


def _sizes(aspect, plan):
    out = []
    for n in SIZES:
        result = plan(tessellation(aspect, 1.0, n))
        out.append((n, result))
    return out


def _check_bracket(sizes, optimum):
    errors = []
    for n, result in sizes:
        size = result.opening
        assert size <= optimum * (1 + ROUNDING), n
        assert optimum <= size / np.cos(np.pi / n) * (1 + ROUNDING), n
        errors.append(optimum - size)
    # P_n is inside P_2n: the sizes never decrease, the errors never increase.
    assert np.all(np.diff(errors) <= ROUNDING * optimum), errors
    return errors


@pytest.mark.parametrize('aspect', ASPECTS)
def test_two_fingers_converge(aspect):
    sizes = _sizes(aspect, lambda p: plan_grasp(p, fingers=2))
    errors = _check_bracket(sizes, eo.max_chord(aspect, 1.0).side)
    # Both ends of the major axis are vertices of every P_n: exact from the first.
    assert np.max(np.abs(errors)) <= ROUNDING * 2 * aspect
    for n, result in sizes:
        c = result.contacts
        assert np.linalg.norm(c[0] + c[1]) <= ROUNDING * aspect
        if aspect > 1:
            assert _contact_error(aspect, 1.0, c, eo.max_chord(aspect, 1.0).contacts) \
                <= 1e-12


def _orientation_slack(aspect, n):
    """
    Half-width in theta of {theta : s(theta) >= cos(pi/n) s*}, around an optimal theta.

    s falls monotonically from theta = 0 to pi / 6, so this is one root.
    """
    target = np.cos(np.pi / n) * eo.circumscribed_side(aspect, 1.0, 0.0)
    if eo.circumscribed_side(aspect, 1.0, np.pi / 6) >= target:
        return np.pi / 6
    lo, hi = 0.0, np.pi / 6
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if eo.circumscribed_side(aspect, 1.0, mid) >= target else (lo, mid)
    return hi


@pytest.mark.parametrize('aspect', ASPECTS)
def test_three_fingers_converge(aspect):
    a, b = aspect, 1.0
    optimum = eo.circumscribed_closed_form(a, b)
    sizes = _sizes(aspect, lambda p: plan_grasp(p, fingers=3))
    _check_bracket(sizes, optimum.side)
    for n, result in sizes:
        u = -result.normals
        # The planned orientation is nearly optimal for the ellipse itself:
        # s_E(theta_n) >= s_Pn(theta_n) = size(P_n) >= cos(pi/n) s*.
        s_e = 2 / np.sqrt(3) * float(np.sum(eo.support(a, b, u)))
        assert s_e >= np.cos(np.pi / n) * optimum.side * (1 - ROUNDING)
        # Each contact is P_n's support vertex in its side's direction: within a parameter
        # step pi / n of the ellipse's support point t(u_k).
        t = _param(a, b, result.contacts)
        step = np.pi / n * (1 + ANGLE_SLACK)
        assert np.all(np.abs(_wrap(t - eo.support_param(a, b, u))) <= step)
        if aspect > 1:
            # theta_n is within the slack of an optimal theta, and t(u) moves at most a / b
            # times as fast as u's angle.
            bound = np.pi / n + a / b * _orientation_slack(a, n)
            assert _contact_error(a, b, result.contacts, optimum.contacts) <= bound


def _locally_maximal_pairs(a, b, n, pts):
    """Return (i, j) with p_i - p_j in P_n's normal cone at p_i and p_j - p_i in p_j's."""
    t = 2.0 * np.pi * np.arange(n) / n
    d = pts[:, None, :] - pts[None, :, :]
    half = np.pi / n * (1 + ANGLE_SLACK)
    cone_i = np.abs(_wrap(eo.support_param(a, b, d) - t[:, None])) <= half
    cone_j = np.abs(_wrap(eo.support_param(a, b, -d) - t[None, :])) <= half
    return np.nonzero(cone_i & cone_j & ~np.eye(n, dtype=bool))


@pytest.mark.parametrize('aspect', ASPECTS)
def test_inscribed_bracket_hypothesis(aspect):
    """
    P_n's largest contained equilateral triangle has its vertices on P_n's boundary.

    Otherwise two of its vertices would span a locally maximal chord of P_n (a vertex pair,
    each end in the other's normal cone) of length at least cos(pi/n) s*, with the apex in
    P_n (docs/smooth_shapes.md); no such chord has its apex even in the ellipse.
    """
    a, b = aspect, 1.0
    optimum = eo.inscribed_closed_form(a, b).side
    for n in SIZES:
        pts = tessellation(a, b, n)
        i, j = _locally_maximal_pairs(a, b, n, pts)
        d = pts[i] - pts[j]
        long = np.linalg.norm(d, axis=1) >= np.cos(np.pi / n) * optimum * (1 - 1e-9)
        mid, perp = 0.5 * (pts[i] + pts[j]), np.column_stack([-d[:, 1], d[:, 0]])
        for sign in (1.0, -1.0):
            apex = mid + sign * np.sqrt(3) / 2 * perp
            assert np.all(_gauge(a, b, apex[long]) > 1.0), n


@needs_inscribed
@pytest.mark.parametrize('aspect', ASPECTS)
def test_inscribed_converges(aspect):
    a, b = aspect, 1.0
    optimum = eo.inscribed_closed_form(a, b)
    sizes = _sizes(aspect, lambda p: plan_grasp(p, fingers=3, criterion='inscribed'))
    _check_bracket(sizes, optimum.side)
    for n, result in sizes:
        assert result.criterion == 'inscribed'
        assert result.inscribed_side == pytest.approx(result.opening, rel=ROUNDING)
        p = result.contacts
        sides = np.linalg.norm(p - np.roll(p, 1, axis=0), axis=1)
        assert sides == pytest.approx(np.full(3, result.opening), rel=1e-9)
        # On P_n's boundary: between cos(pi/n) E and E.
        g = _gauge(a, b, p)
        assert np.all(g <= 1 + ROUNDING) and np.all(g >= np.cos(np.pi / n) ** 2 * (1 - ROUNDING))
        # Pushes are P_n's inward normals there; the ellipse's inward normal at the radial
        # projection turns at most a / b times the parameter, which is within pi / n of the
        # edge's mid-parameter (whose normal the edge's is).
        expected = eo.inward_normal(a, b, _param(a, b, p))
        angle = np.arccos(np.clip(np.einsum('ij,ij->i', expected, result.normals), -1, 1))
        assert np.all(angle <= a / b * np.pi / n * (1 + ANGLE_SLACK))
        if aspect > 1:
            # The contacts converge to the oracle's (up to the ellipse's symmetries): within
            # one parameter step 2 pi / n.  Measured, not proved (docs/smooth_shapes.md).
            assert _contact_error(a, b, p, optimum.contacts) <= 2 * np.pi / n, n


# ---- the ellipsoid ------------------------------------------------------------------------

@pytest.mark.parametrize('axes', ELLIPSOIDS + ((2.0, 1.0, 1.0), (1.0, 1.0, 1.0)))
def test_prism_optimum_is_the_largest_section_triangle(axes):
    side, frame = eo.max_prism(axes, starts=24)
    assert side == pytest.approx(eo.prism_closed_form(axes), rel=1e-13)
    a, b, c = sorted(axes, reverse=True)
    if b > c:
        # The prism's axis is the smallest semi-axis.
        smallest = int(np.argmin(axes))
        assert abs(frame[smallest, 2]) == pytest.approx(1.0, abs=1e-6)


@pytest.mark.parametrize('axes', ELLIPSOIDS)
def test_sampled_ellipsoid_converges_from_below(axes):
    a, b, c = axes
    optimum = eo.prism_closed_form(axes)
    # The optimum's frame: axis z, side normals at 0, 120, 240 degrees in the a-b plane.
    u = np.array([[np.cos(2 * np.pi * k / 3), np.sin(2 * np.pi * k / 3), 0.0]
                  for k in range(3)])
    gaps = []
    for n in SAMPLES:
        pts = solids.ellipsoid(axes, n)
        result = plan_grasp(pts, fingers=3)
        # Points on the surface: their hull is inside the ellipsoid.
        assert result.opening <= optimum * (1 + ROUNDING)
        # The hull's optimum is at least its value in the ellipsoid's optimal frame.
        fixed = 2 / np.sqrt(3) * float(np.sum(np.max(pts @ u.T, axis=0)))
        assert result.opening >= fixed * (1 - ROUNDING)
        assert abs(result.prism_axis[2]) == pytest.approx(1.0, abs=1e-2)
        gaps.append((optimum - result.opening) / optimum)
    assert gaps[-1] < gaps[0]
