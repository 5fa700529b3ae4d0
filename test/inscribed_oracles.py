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
A brute-force oracle for the maximum inscribed equilateral triangle, and shape generators.

The oracle shares nothing with the solver's per-vertex angular sweep.  For every ordered
triple (j, k, l) of polygon edges (repetition allowed) it writes A = p_j + a e_j,
B = p_k + b e_k, C = p_l + c e_l and the two linear equations C = A + R60 (B - A).  The
feasible set in the unit cube of (a, b, c) is a convex polygon and |B - A|^2 is convex on it,
so the maximum is at one of its vertices, which lie on the cube's faces (one parameter 0 or
1; a 2 x 2 solve) or, when the system has rank 1, on its edges (two parameters fixed; a
1-unknown least-squares solve).  Every such solution is checked against the full system
before it counts.  O(h^3), vectorised, for hulls of a few dozen vertices.
"""

import numpy as np

__all__ = ['inscribed_oracle', 'per_vertex_oracle', 'random_hull_points', 'regularish',
           'thin_polygon', 'star_polygon', 'regular_polygon']

_C, _S = 0.5, np.sqrt(3.0) / 2.0
#: R60 and I - R60 as 2 x 2 matrices.
_R = np.array([[_C, -_S], [_S, _C]])
_IR = np.eye(2) - _R
#: Parameters within this of [0, 1] count (and are clamped); residuals within this times the
#: polygon's radius count as solutions.
_PARAM_TOL = 1e-9
_RESIDUAL_TOL = 1e-9


def _systems(hull, fixed_a=None):
    """Columns (t, 2, 3) and right-hand sides (t, 2) of every edge triple's system."""
    p = np.asarray(hull, dtype=np.float64)
    e = np.roll(p, -1, axis=0) - p
    h = len(p)
    rows = [fixed_a] if fixed_a is not None else range(h)
    grids = np.meshgrid(rows, np.arange(h), np.arange(h), indexing='ij')
    ja, jb, jc = (g.ravel() for g in grids)       # edges holding A, B and C
    cols = np.stack([e[ja] @ _IR.T, e[jb] @ _R.T, -e[jc]], axis=2)
    rhs = -(p[ja] @ _IR.T + p[jb] @ _R.T - p[jc])
    return p, e, ja, jb, jc, cols, rhs


def _candidates(cols, rhs, fixed):
    """Solutions (t, 3) of cols x = rhs with the parameters in *fixed* set, NaN if none."""
    free = [i for i in range(3) if i not in fixed]
    best = []
    for values in np.ndindex(*([2] * len(fixed))):
        x = np.full((len(rhs), 3), np.nan)
        r = rhs.copy()
        for i, v in zip(fixed, values):
            x[:, i] = v
            r -= v * cols[:, :, i]
        m = cols[:, :, free]
        if len(free) == 2:
            det = m[:, 0, 0] * m[:, 1, 1] - m[:, 0, 1] * m[:, 1, 0]
            ok = det != 0.0
            safe = np.where(ok, det, 1.0)
            x[:, free[0]] = np.where(ok, (r[:, 0] * m[:, 1, 1] - m[:, 0, 1] * r[:, 1]) / safe,
                                     np.nan)
            x[:, free[1]] = np.where(ok, (m[:, 0, 0] * r[:, 1] - m[:, 1, 0] * r[:, 0]) / safe,
                                     np.nan)
        else:
            col = m[:, :, 0]
            x[:, free[0]] = np.einsum('ij,ij->i', col, r) / np.einsum('ij,ij->i', col, col)
        best.append(x)
    return best


def _best(hull, fixed_a=None):
    """Return (side, (3, 2) points) of the best feasible solution over the edge triples."""
    p, e, ja, jb, jc, cols, rhs = _systems(hull, fixed_a)
    radius = float(np.max(np.linalg.norm(p - p.mean(axis=0), axis=1)))
    faces = [(i,) for i in range(3)] + [(0, 1), (0, 2), (1, 2)]
    if fixed_a is not None:
        faces = [(0,), (0, 1), (0, 2)]     # a = 0 (A at vertex fixed_a) or a = 1 ...
    side, pts = -1.0, None
    for fixed in faces:
        for x in _candidates(cols, rhs, fixed):
            if fixed_a is not None:
                x = x.copy()
                x[x[:, 0] != 0.0] = np.nan      # ... only a = 0 puts A at the vertex
            inside = np.all((x >= -_PARAM_TOL) & (x <= 1.0 + _PARAM_TOL), axis=1)
            x = np.clip(np.where(inside[:, None], x, 0.0), 0.0, 1.0)
            a = p[ja] + x[:, :1] * e[ja]
            b = p[jb] + x[:, 1:2] * e[jb]
            c = p[jc] + x[:, 2:] * e[jc]
            c_rot = a + (b - a) @ _R.T
            ok = inside & (np.linalg.norm(c - c_rot, axis=1) <= _RESIDUAL_TOL * radius)
            if not ok.any():
                continue
            s = np.where(ok, np.linalg.norm(b - a, axis=1), -1.0)
            t = int(np.argmax(s))
            if s[t] > side:
                side, pts = float(s[t]), np.array([a[t], b[t], c[t]])
    return side, pts


def inscribed_oracle(hull):
    """Return (side, (3, 2) vertices) of the largest inscribed equilateral triangle."""
    return _best(hull)


def per_vertex_oracle(hull, vertex):
    """Side of the largest inscribed equilateral triangle with a vertex at hull[vertex]."""
    return _best(hull, fixed_a=vertex)[0]


def random_hull_points(rng, count, kind='gauss'):
    """Random points whose hull is a random convex polygon (Gaussian or uniform disc)."""
    if kind == 'gauss':
        return rng.normal(size=(count, 2)) * rng.uniform(0.3, 3.0, 2)
    r = np.sqrt(rng.uniform(0.0, 1.0, count))
    a = rng.uniform(0.0, 2.0 * np.pi, count)
    return np.column_stack([r * np.cos(a), r * np.sin(a)])


def regular_polygon(n, radius=1.0, phase=0.0):
    """Vertices of a regular n-gon of circumradius *radius*, counter-clockwise."""
    a = phase + 2.0 * np.pi * np.arange(n) / n
    return radius * np.column_stack([np.cos(a), np.sin(a)])


def regularish(rng, n):
    """Return a regular n-gon with its vertex angles and radii jittered by a few per cent."""
    a = 2.0 * np.pi * (np.arange(n) + rng.uniform(-0.2, 0.2, n)) / n
    r = 1.0 + rng.uniform(-0.03, 0.03, n)
    return np.column_stack([r * np.cos(a), r * np.sin(a)])


def thin_polygon(rng, n, aspect):
    """Points on an ellipse of axis ratio *aspect*, rotated: a thin convex polygon."""
    a = np.sort(rng.uniform(0.0, 2.0 * np.pi, n))
    pts = np.column_stack([np.cos(a), aspect * np.sin(a)])
    t = rng.uniform(0.0, np.pi)
    rot = np.array([[np.cos(t), -np.sin(t)], [np.sin(t), np.cos(t)]])
    return pts @ rot.T


def star_polygon(rng, n):
    """Vertices of a random star-shaped (generally non-convex) polygon."""
    a = np.sort(rng.uniform(0.0, 2.0 * np.pi, n))
    r = rng.uniform(0.3, 2.0, n)
    return np.column_stack([r * np.cos(a), r * np.sin(a)])
