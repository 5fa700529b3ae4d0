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
Brute-force oracles for the maximum inscribed equilateral prism, sharing no solver code.

* :func:`polygon_inscribed` -- the largest equilateral triangle with its vertices on a convex
  polygon's boundary.  Some vertex of the optimum is a polygon vertex (for fixed edges the
  feasible edge parameters form a convex set on which the squared side is convex), so every
  candidate is a polygon vertex P, an edge j holding Q, an edge k holding R = P + rot(Q - P)
  (one 2 x 2 solve each, O(h^3) in all), plus every pair of polygon vertices P, Q with R
  tested on the boundary (the parallel cases).
* :func:`polygon_contained` -- the largest equilateral triangle *contained* in a convex
  polygon, by a linear program in (centre, side) for each of a dense fan of orientations,
  polished: an achieved value (a lower bound on the true maximum).
* :func:`section` -- the section of conv(V) by a plane: the crossing points of *all* vertex
  pairs on opposite sides (not only hull edges), hulled by a monotone chain.
* :func:`prism_inscribed_oracle` -- the 3-D search: every plane normal of a Fibonacci fan and
  every height of a grid, plus every facet plane, then Nelder-Mead polish of the best few.
  Its value is achieved by an explicit triangle, so it is a lower bound on the optimum.
"""

import numpy as np
from scipy.optimize import linprog, minimize, minimize_scalar
from scipy.spatial import ConvexHull

__all__ = ['box', 'cube', 'octahedron', 'polygon_contained', 'polygon_inscribed',
           'prism_inscribed_oracle', 'random_polytope', 'section', 'tetrahedron']

#: Relative tolerance of the oracles' boundary tests.
_EPS = 1e-11


def tetrahedron(edge=1.0):
    """Regular tetrahedron of the given edge, centred, (4, 3)."""
    v = np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]], dtype=float)
    return v * edge / (2.0 * np.sqrt(2.0))


def cube(edge=1.0):
    """Axis-aligned cube of the given edge, centred, (8, 3)."""
    return box((edge, edge, edge))


def box(sides):
    """Axis-aligned box with the given side lengths, centred, (8, 3)."""
    corners = np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).reshape(3, -1).T
    return 0.5 * corners * np.asarray(sides, dtype=float)


def octahedron(radius=1.0):
    """Regular octahedron with vertices +/- radius e_i, (6, 3)."""
    return radius * np.vstack([np.eye(3), -np.eye(3)])


def random_polytope(seed, count=None):
    """Hull vertices of a seeded random point set (5 to 12 points), centred, (m, 3)."""
    rng = np.random.default_rng(seed)
    count = int(rng.integers(5, 13)) if count is None else count
    pts = rng.normal(size=(count, 3)) * rng.uniform(0.3, 1.5, size=3)
    pts = pts[ConvexHull(pts).vertices]
    return pts - pts.mean(axis=0)


#: Rotations by +60 and -60 degrees, (2, 2, 2).
_ROTATIONS = np.array([[[0.5, -sign * np.sqrt(0.75)], [sign * np.sqrt(0.75), 0.5]]
                       for sign in (1.0, -1.0)])


def _edges(poly):
    """Edge vectors (h, 2), outward unit normals (h, 2) and offsets (h,) of a CCW polygon."""
    d = poly[np.r_[1:len(poly), 0]] - poly
    n = np.stack([d[:, 1], -d[:, 0]], axis=1) / np.sqrt(np.einsum('ij,ij->i', d, d))[:, None]
    return d, n, np.einsum('ij,ij->i', n, poly)


def polygon_inscribed(poly):
    """
    Return (side, (3, 2) points) of the largest boundary-inscribed equilateral triangle.

    *poly* is an (h, 2) counter-clockwise convex polygon; O(h^3) time and memory.
    """
    p = np.asarray(poly, dtype=float)
    tol = _EPS * float(np.abs(p).max())
    d, n, c = _edges(p)
    # Q = p_j + u d_j, R = P + rot (Q - P) = base + u rot d_j = p_k + w d_k; axes
    # (rotation, P, j, k, xy).
    rd = np.einsum('sab,jb->sja', _ROTATIONS, d)[:, None, :, None, :]
    rp = np.einsum('sab,mjb->smja', _ROTATIONS, p[None, :, :] - p[:, None, :])
    rhs = p[None, None, None, :, :] - (p[None, :, None, :] + rp)[:, :, :, None, :]
    det = -rd[..., 0] * d[:, 1] + rd[..., 1] * d[:, 0]
    ok = np.abs(det) > 1e-300
    safe = np.where(ok, det, 1.0)
    u = (-rhs[..., 0] * d[:, 1] + rhs[..., 1] * d[:, 0]) / safe
    w = (rd[..., 0] * rhs[..., 1] - rd[..., 1] * rhs[..., 0]) / safe
    ok = ok & (u >= -_EPS) & (u <= 1.0 + _EPS) & (w >= -_EPS) & (w <= 1.0 + _EPS)
    q = p[None, None, :, None, :] + u[..., None] * d[None, None, :, None, :]
    side = np.where(ok, np.linalg.norm(q - p[None, :, None, None, :], axis=-1), -1.0)
    s, m, j, k = np.unravel_index(int(np.argmax(side)), side.shape)
    best_side = float(side[s, m, j, k])
    best = np.array([p[m], q[s, m, j, k], p[m] + _ROTATIONS[s] @ (q[s, m, j, k] - p[m])])
    # Two polygon vertices P, Q and R = P + rot (Q - P) anywhere on the boundary.
    r = (p[None, :, None, :] + rp).reshape(-1, 2)
    excess = (r @ n.T - c).max(axis=1).reshape(2, len(p), len(p))
    dist = np.linalg.norm(p[None, :, :] - p[:, None, :], axis=-1)
    side = np.where(np.abs(excess) <= tol, dist[None], -1.0)
    s, i, j = np.unravel_index(int(np.argmax(side)), side.shape)
    if side[s, i, j] > best_side:
        best_side = float(side[s, i, j])
        best = np.array([p[i], p[j], p[i] + _ROTATIONS[s] @ (p[j] - p[i])])
    return (best_side, best) if best_side > 0.0 else (0.0, None)


def _lp_side(normals, offsets, theta):
    """Largest s with c + (s / sqrt 3) e(theta + 2 pi k / 3) in the polygon, and c."""
    angles = theta + 2.0 * np.pi * np.arange(3) / 3.0
    w = np.stack([np.cos(angles), np.sin(angles)], axis=1) / np.sqrt(3.0)
    rows = np.vstack([np.hstack([normals, (normals @ wk)[:, None]]) for wk in w])
    res = linprog([0.0, 0.0, -1.0], A_ub=rows, b_ub=np.tile(offsets, 3),
                  bounds=[(None, None), (None, None), (0.0, None)], method='highs')
    return (float(res.x[2]), res.x[:2]) if res.status == 0 else (0.0, None)


def polygon_contained(poly, count=90):
    """Side of the largest equilateral triangle contained in a CCW convex polygon (achieved)."""
    _, n, c = _edges(np.asarray(poly, dtype=float))
    thetas = 2.0 * np.pi / 3.0 * np.arange(count) / count
    values = np.array([_lp_side(n, c, t)[0] for t in thetas])
    best = float(values.max())
    step = 2.0 * np.pi / 3.0 / count
    for k in np.argsort(values)[-3:]:
        res = minimize_scalar(lambda t: -_lp_side(n, c, t)[0], method='bounded',
                              bounds=(thetas[k] - step, thetas[k] + step),
                              options={'xatol': 1e-12})
        best = max(best, -float(res.fun))
    return best


def _monotone_chain(points):
    """Counter-clockwise hull of (n, 2) points, collinear points dropped."""
    pts = sorted(set(map(tuple, np.round(points, 15))))
    if len(pts) < 3:
        return np.array(pts)

    def half(seq):
        out = []
        for q in seq:
            while len(out) >= 2 and ((out[-1][0] - out[-2][0]) * (q[1] - out[-2][1])
                                     - (out[-1][1] - out[-2][1]) * (q[0] - out[-2][0])) <= 0:
                out.pop()
            out.append(q)
        return out

    lower, upper = half(pts), half(reversed(pts))
    return np.array(lower[:-1] + upper[:-1])


def _cross(a, b):
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])


def plane_basis(normal):
    """(2, 3) orthonormal rows spanning the plane of unit *normal*, right-handed with it."""
    helper = np.eye(3)[int(np.argmin(np.abs(normal)))]
    u = _cross(normal, helper)
    u /= np.sqrt(u @ u)
    return np.stack([u, _cross(normal, u)])


def section(vertices, normal, height):
    """Return (polygon (h, 2) CCW or None, basis (2, 3)) of conv(V) cut by x.normal = height."""
    v = np.asarray(vertices, dtype=float)
    normal = np.asarray(normal, dtype=float) / np.linalg.norm(normal)
    scale = float(np.linalg.norm(v, axis=1).max())
    off = v @ normal - height
    on = np.abs(off) <= 1e-12 * scale
    i, j = np.triu_indices(len(v), 1)
    cross = (off[i] * off[j] < 0) & ~on[i] & ~on[j]
    i, j = i[cross], j[cross]
    lam = (off[i] / (off[i] - off[j]))[:, None]
    pts = np.vstack([v[on], v[i] + lam * (v[j] - v[i])])
    basis = plane_basis(normal)
    if len(pts) < 3:
        return None, basis
    poly = _monotone_chain(pts @ basis.T)
    if len(poly) < 3:
        return None, basis
    x, y = poly[:, 0], poly[:, 1]
    area = 0.5 * float(np.sum(x * y[np.r_[1:len(x), 0]] - x[np.r_[1:len(x), 0]] * y))
    if area <= 1e-12 * scale * scale:
        return None, basis
    return poly, basis


def _section_value(vertices, normal, height):
    poly, basis = section(vertices, normal, height)
    if poly is None:
        return 0.0, None
    side, pts2 = polygon_inscribed(poly)
    if pts2 is None:
        return 0.0, None
    unit = normal / np.linalg.norm(normal)
    return side, pts2 @ basis + height * unit


def _fibonacci_hemisphere(count):
    k = np.arange(count) + 0.5
    z = k / count
    phi = np.pi * (1.0 + np.sqrt(5.0)) * k
    r = np.sqrt(1.0 - z * z)
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)


def _direction(params):
    theta, phi = params[0], params[1]
    return np.array([np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)])


def prism_inscribed_oracle(vertices, directions=200, heights=12, polish=3, evaluations=800):
    """
    Return (side, (3, 3) triangle) of the best section-inscribed triangle found.

    Samples *directions* normals x *heights* heights plus every facet plane, then polishes
    the *polish* best samples by Nelder-Mead in (polar angle, azimuth, height), at most
    *evaluations* sections each.
    """
    v = np.asarray(vertices, dtype=float)
    samples = []
    for normal in _fibonacci_hemisphere(directions):
        h = v @ normal
        for t in np.linspace(h.min(), h.max(), heights + 2)[1:-1]:
            samples.append((_section_value(v, normal, t)[0], normal, t))
    hull = ConvexHull(v)
    facets = []
    for eq in np.unique(np.round(hull.equations, 9), axis=0):
        side, tri = _section_value(v, eq[:3], -eq[3])
        facets.append((side, tri))
    samples.sort(key=lambda s: -s[0])
    best_side, best_tri = max(facets, key=lambda f: f[0])
    for _, normal, t in samples[:polish]:
        start = np.array([np.arccos(np.clip(normal[2], -1, 1)),
                          np.arctan2(normal[1], normal[0]), t])
        res = minimize(lambda x: -_section_value(v, _direction(x), x[2])[0], start,
                       method='Nelder-Mead',
                       options={'xatol': 1e-11, 'fatol': 1e-13, 'maxfev': evaluations,
                                'initial_simplex': start + np.vstack(
                                    [np.zeros(3), 0.05 * np.eye(3)])})
        for x in (res.x, start):
            side, tri = _section_value(v, _direction(x), x[2])
            if side > best_side:
                best_side, best_tri = side, tri
    return best_side, best_tri
