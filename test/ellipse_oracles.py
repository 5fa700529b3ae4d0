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
High-accuracy optima of the analytic ellipse x^2/a^2 + y^2/b^2 = 1 and of the ellipsoid.

No tessellation and no code from the package.  The ellipse is P(t) = (a cos t, b sin t); its
support function is h(u) = sqrt(a^2 u_x^2 + b^2 u_y^2), attained at the parameter
t(u) = atan2(b u_y, a u_x).  Each optimum is computed numerically (a dense grid, then a
bracketing polish) and, separately, in closed form (docs/smooth_shapes.md derives them); the
tests compare the two.  Sides are in the units of a and b, parameters and angles in radians.
"""

from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq, minimize, minimize_scalar
from scipy.spatial.transform import Rotation

__all__ = ['EllipseGrasp', 'circumscribed_closed_form', 'circumscribed_side',
           'inscribed_closed_form', 'inscribed_triangles', 'inward_normal', 'max_chord',
           'max_chord_numeric', 'max_circumscribed', 'max_inscribed', 'max_prism',
           'point', 'prism_closed_form', 'prism_side', 'support', 'support_param',
           'symmetric_images']

ROOT3 = np.sqrt(3.0)
#: Rotation by +60 degrees (counter-clockwise), (2, 2).
_R60 = np.array([[0.5, -ROOT3 / 2.0], [ROOT3 / 2.0, 0.5]])
#: Polishing tolerance on a parameter, radians: the optima are quadratic maxima, so the
#: value is then exact to rounding (about 1e-16 relative).
_XTOL = 1e-12


@dataclass(frozen=True)
class EllipseGrasp:
    """
    An optimum grasp of the ellipse.

    Attributes
    ----------
    side : float
        Chord length or triangle side, units of a and b.
    params : (k,) float
        Ellipse parameters t of the contacts, radians.
    contacts : (k, 2) float
        Contacts P(t).
    pushes : (k, 2) float, unit
        Finger push directions: the ellipse's inward normals at the contacts.

    """

    side: float
    params: np.ndarray
    contacts: np.ndarray
    pushes: np.ndarray


def point(a, b, t):
    """Return P(t) = (a cos t, b sin t), shape t.shape + (2,)."""
    t = np.asarray(t, dtype=np.float64)
    return np.stack([a * np.cos(t), b * np.sin(t)], axis=-1)


def inward_normal(a, b, t):
    """Return the unit inward normal at P(t): -(b cos t, a sin t) normalised."""
    t = np.asarray(t, dtype=np.float64)
    n = -np.stack([b * np.cos(t), a * np.sin(t)], axis=-1)
    return n / np.linalg.norm(n, axis=-1, keepdims=True)


def support(a, b, u):
    """Return h(u) = sqrt(a^2 u_x^2 + b^2 u_y^2) for (..., 2) directions u."""
    u = np.asarray(u, dtype=np.float64)
    return np.hypot(a * u[..., 0], b * u[..., 1])


def support_param(a, b, u):
    """Return the parameter t(u) = atan2(b u_y, a u_x) of the support point in direction u."""
    u = np.asarray(u, dtype=np.float64)
    return np.arctan2(b * u[..., 1], a * u[..., 0])


def _grasp(a, b, side, params):
    params = np.asarray(params, dtype=np.float64)
    return EllipseGrasp(float(side), params, point(a, b, params), inward_normal(a, b, params))


def symmetric_images(points):
    """Return the 4 images of (k, 2) *points* under the ellipse's symmetries, (4, k, 2)."""
    p = np.asarray(points, dtype=np.float64)
    return np.stack([p * s for s in ((1, 1), (-1, 1), (1, -1), (-1, -1))])


# ---- two fingers: the maximum chord -------------------------------------------------------

def max_chord(a, b):
    """Return the maximum chord in closed form: the major axis, length 2 max(a, b)."""
    params = (0.0, np.pi) if a >= b else (np.pi / 2.0, 3.0 * np.pi / 2.0)
    return _grasp(a, b, 2.0 * max(a, b), params)


def max_chord_numeric(a, b, grid=1024):
    """Return the longest chord |P(t) - P(s)| over a grid x grid of parameters, polished."""
    t = 2.0 * np.pi * np.arange(grid) / grid
    p = point(a, b, t)
    d2 = np.sum((p[:, None, :] - p[None, :, :]) ** 2, axis=-1)
    i, j = np.unravel_index(np.argmax(d2), d2.shape)

    def minus_length(x):
        return -np.linalg.norm(point(a, b, x[0]) - point(a, b, x[1]))

    res = minimize(minus_length, [t[i], t[j]], method='Nelder-Mead',
                   options={'xatol': _XTOL, 'fatol': 1e-16, 'maxiter': 4000})
    return _grasp(a, b, -res.fun, res.x)


# ---- three fingers: the maximum circumscribing equilateral triangle -----------------------

def _directions(theta):
    """Return the outward side normals u_k(theta), k = 0, 1, 2, shape theta.shape + (3, 2)."""
    ang = np.add.outer(np.asarray(theta, dtype=np.float64), 2.0 * np.pi * np.arange(3) / 3.0)
    return np.stack([np.cos(ang), np.sin(ang)], axis=-1)


def circumscribed_side(a, b, theta):
    """Return s(theta) = (2 / sqrt 3) sum_k h(u_k(theta)) (any shape of theta)."""
    return 2.0 / ROOT3 * support(a, b, _directions(theta)).sum(axis=-1)


def _circumscribed_grasp(a, b, theta):
    u = _directions(theta)
    return _grasp(a, b, circumscribed_side(a, b, theta), support_param(a, b, u))


def max_circumscribed(a, b, grid=4096):
    """Return the maximum circumscribing triangle: theta on a grid over [0, 2 pi / 3), Brent."""
    theta = 2.0 * np.pi / 3.0 * np.arange(grid) / grid
    i = int(np.argmax(circumscribed_side(a, b, theta)))
    step = theta[1] - theta[0]
    res = minimize_scalar(lambda x: -circumscribed_side(a, b, x), method='bounded',
                          bounds=(theta[i] - step, theta[i] + step),
                          options={'xatol': _XTOL})
    return _circumscribed_grasp(a, b, res.x)


def circumscribed_closed_form(a, b):
    """
    Return the closed-form optimum for a >= b: theta = 0, one side tangent at (a, 0).

    Side (2 / sqrt 3) (a + sqrt(a^2 + 3 b^2)); contacts at t = 0 and t = +-atan2(sqrt3 b, -a).
    """
    if a < b:
        raise ValueError('closed form written for a >= b')
    return _circumscribed_grasp(a, b, 0.0)


# ---- three fingers: the maximum inscribed equilateral triangle ----------------------------

def _third_vertex_gauge(a, b, alpha, beta):
    """Return x^2/a^2 + y^2/b^2 - 1 at C = A + R60 (B - A), A = P(alpha), B = P(beta)."""
    pa, pb = point(a, b, alpha), point(a, b, beta)
    c = pa + (pb - pa) @ _R60.T
    return (c[..., 0] / a) ** 2 + (c[..., 1] / b) ** 2 - 1.0


def _third_param(a, b, alpha, beta):
    pa, pb = point(a, b, alpha), point(a, b, beta)
    c = pa + (pb - pa) @ _R60.T
    return np.arctan2(c[..., 1] / b, c[..., 0] / a)


def inscribed_triangles(a, b, alpha, grid=2048):
    """
    Return every counter-clockwise equilateral triangle P(alpha), P(beta), C on the ellipse.

    The roots beta of the gauge of C = A + R(60 deg)(B - A) over (alpha, alpha + 2 pi), the
    trivial root beta = alpha excluded, are bracketed on a grid and solved by Brent's
    method.  Labelling any vertex A and the next one B reaches every inscribed equilateral
    triangle, so no -60 degree branch is needed.  Returns a list of (side, (3,) params).
    """
    margin = 2.0 * np.pi / grid
    beta = alpha + np.linspace(margin, 2.0 * np.pi - margin, grid)
    g = _third_vertex_gauge(a, b, alpha, beta)
    found = []
    for k in np.nonzero(np.signbit(g[:-1]) != np.signbit(g[1:]))[0]:
        root = brentq(lambda x: _third_vertex_gauge(a, b, alpha, x), beta[k], beta[k + 1],
                      xtol=1e-15, rtol=4.0 * np.finfo(float).eps)
        side = float(np.linalg.norm(point(a, b, root) - point(a, b, alpha)))
        found.append((side, np.array([alpha, root, _third_param(a, b, alpha, root)])))
    return found


def _best_inscribed(a, b, alpha):
    found = inscribed_triangles(a, b, alpha)
    return max(found, key=lambda item: item[0]) if found else (0.0, None)


def _refine_roots(a, b, alpha, lo, hi, glo, ghi, iterations=80):
    """Solve the gauge for beta in every bracket [lo, hi] at once (Illinois regula falsi)."""
    for _ in range(iterations):
        mid = hi - ghi * (hi - lo) / (ghi - glo)
        mid = np.where(np.isfinite(mid) & (mid > lo) & (mid < hi), mid, 0.5 * (lo + hi))
        gm = _third_vertex_gauge(a, b, alpha, mid)
        same = np.signbit(gm) == np.signbit(ghi)
        # Illinois: halve the stale end's value when the same end is replaced twice.
        glo = np.where(same, glo * 0.5, ghi)
        lo = np.where(same, lo, hi)
        hi, ghi = mid, gm
    return hi


def _grid_inscribed(a, b, alphas, grid):
    """Return the largest side per alpha, every bracketed root solved by regula falsi."""
    margin = 2.0 * np.pi / grid
    beta = alphas[:, None] + np.linspace(margin, 2.0 * np.pi - margin, grid)[None, :]
    g = _third_vertex_gauge(a, b, alphas[:, None], beta)
    rows, cols = np.nonzero(np.signbit(g[:, :-1]) != np.signbit(g[:, 1:]))
    root = _refine_roots(a, b, alphas[rows], beta[rows, cols], beta[rows, cols + 1],
                         g[rows, cols], g[rows, cols + 1])
    side = np.linalg.norm(point(a, b, root) - point(a, b, alphas[rows]), axis=-1)
    best = np.zeros(len(alphas))
    np.maximum.at(best, rows, side)
    return best


def max_inscribed(a, b, grid=1440, beta_grid=2048):
    """
    Return the maximum inscribed equilateral triangle, vertices on the ellipse.

    A vertex's parameter alpha runs over a grid on [0, 2 pi) (all roots beta per alpha,
    interpolated), then the best alpha is polished by Brent's method on its grid
    neighbours with the roots solved exactly.
    """
    alphas = 2.0 * np.pi * np.arange(grid) / grid
    i = int(np.argmax(_grid_inscribed(a, b, alphas, beta_grid)))
    step = alphas[1] - alphas[0]
    res = minimize_scalar(lambda x: -_best_inscribed(a, b, x)[0], method='bounded',
                          bounds=(alphas[i] - step, alphas[i] + step),
                          options={'xatol': _XTOL})
    side, params = _best_inscribed(a, b, res.x)
    return _grasp(a, b, side, params)


def inscribed_closed_form(a, b):
    """
    Return the symmetric candidate for a >= b: apex at (0, b), base parallel to the x axis.

    Side 4 sqrt3 a^2 b / (3 a^2 + b^2); base vertices at t = atan2(b^2 - 3 a^2, +-2 sqrt3 a b).
    """
    if a < b:
        raise ValueError('closed form written for a >= b')
    side = 4.0 * ROOT3 * a * a * b / (3.0 * a * a + b * b)
    t1 = np.arctan2(b * b - 3.0 * a * a, 2.0 * ROOT3 * a * b)
    return _grasp(a, b, side, [np.pi / 2.0, np.pi - t1, t1])


# ---- the ellipsoid: the maximum circumscribing equilateral prism --------------------------

def prism_side(axes, frame):
    """
    Return (2 / sqrt 3) sum_k h(R e_k) for the ellipsoid of semi-axes *axes*.

    *frame* is a (3, 3) rotation R; e_k = (cos 2 pi k / 3, sin 2 pi k / 3, 0) are the side
    normals in the prism's frame, and h(u) = sqrt(sum_j axes_j^2 u_j^2).
    """
    e = np.array([[np.cos(2.0 * np.pi * k / 3.0), np.sin(2.0 * np.pi * k / 3.0), 0.0]
                  for k in range(3)])
    u = e @ np.asarray(frame).T
    return 2.0 / ROOT3 * float(np.sum(np.sqrt(np.sum((u * axes) ** 2, axis=1))))


def max_prism(axes, starts=64, seed=0):
    """
    Return (side, frame (3, 3)) maximising :func:`prism_side` over SO(3) numerically.

    Each of ``starts`` random frames (seeded) is polished by BFGS over a rotation vector
    applied to it (no coordinate singularity), and the best polished frame is returned.
    """
    axes = np.asarray(axes, dtype=np.float64)
    best, best_frame = -np.inf, None
    for base in Rotation.random(starts, random_state=seed):

        def minus_side(w, base=base):
            return -prism_side(axes, (base * Rotation.from_rotvec(w)).as_matrix())

        res = minimize(minus_side, np.zeros(3), method='BFGS', options={'gtol': 1e-12})
        if -res.fun > best:
            best, best_frame = -res.fun, (base * Rotation.from_rotvec(res.x)).as_matrix()
    return float(best), best_frame


def prism_closed_form(axes):
    """Return the prism optimum: the circumscribed triangle of the two largest semi-axes."""
    a, b = sorted(axes, reverse=True)[:2]
    return circumscribed_closed_form(a, b).side
