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
Independent brute-force oracles and shape generators for the tests.

The oracles share no code with the solvers: the chord is the largest of all pairwise
distances; the triangle is the maximum over all ordered vertex triples of the closed form
(2 / sqrt 3) |z_a + z_b w + z_c w^2|, w = exp(-2 pi i / 3), which is the best rotation of an
equilateral frame for fixed contacts (exchange of maxima, see DESIGN_NOTES); the prism is
the maximum over all multisets of three vertices of the sum of the singular values of
M = sum_k v_k e_k^T, from numpy's SVD (the 3-D exchange of maxima).
"""

import numpy as np

__all__ = ['chord_oracle', 'min_width_oracle', 'prism_oracle', 'triangle_oracle',
           'random_convex', 'random_star']

#: Face normals' in-plane parts e_k = (cos 2 pi k / 3, sin 2 pi k / 3), (3, 2).
_E2 = np.array([[np.cos(2.0 * np.pi * k / 3.0), np.sin(2.0 * np.pi * k / 3.0)]
                for k in range(3)])


def chord_oracle(points):
    """Largest distance between any two of *points* ((n, 2) or (n, 3))."""
    p = np.asarray(points, dtype=np.float64)
    diff = p[:, None, :] - p[None, :, :]
    return float(np.sqrt(np.max(np.einsum('ijk,ijk->ij', diff, diff))))


def min_width_oracle(points):
    """Least width of a polygon (n, 2) over its hull's edges: no double normal is shorter."""
    from scipy.spatial import ConvexHull
    p = np.asarray(points, dtype=np.float64)
    hull = p[ConvexHull(p).vertices]
    widths = []
    for a, b in zip(hull, np.roll(hull, -1, axis=0)):
        edge = (b - a) / np.linalg.norm(b - a)
        widths.append(np.ptp((hull - a) @ np.array([-edge[1], edge[0]])))
    return float(min(widths))


def triangle_oracle(points):
    """Side of the largest circumscribing equilateral triangle, by all ordered triples."""
    p = np.asarray(points, dtype=np.float64)
    p = p - p.mean(axis=0)
    z = p[:, 0] + 1j * p[:, 1]
    w = np.exp(-2j * np.pi / 3.0)
    best = 0.0
    for a in range(len(z)):   # O(n^3) in O(n^2) memory
        s = z[a] + z[:, None] * w + z[None, :] * w * w
        best = max(best, float(np.abs(s).max()))
    return 2.0 / np.sqrt(3.0) * best


def prism_oracle(points, chunk=1 << 16):
    """
    Return (outer side, (3,) triple) of the largest circumscribing equilateral prism.

    Every multiset i <= j <= k of *points* ((n, 3)) is scored by numpy's SVD of
    M = v_i e_0^T + v_j e_1^T + v_k e_2^T (the best frame for fixed contacts is worth
    sigma_1 + sigma_2), in chunks of about ``chunk`` matrices: O(n^3), for small hulls.
    """
    p = np.asarray(points, dtype=np.float64)
    p = p - p.mean(axis=0)
    h = len(p)
    ii, jj = np.triu_indices(h)
    best, best_t = -1.0, None
    pairs_per = max(1, chunk // h)
    for lo in range(0, len(ii), pairs_per):
        a, b = ii[lo:lo + pairs_per], jj[lo:lo + pairs_per]
        r, c = np.nonzero(np.arange(h)[None, :] >= b[:, None])      # k >= j only
        m = (p[a[r], :, None] * _E2[0] + p[b[r], :, None] * _E2[1]
             + p[c, :, None] * _E2[2])
        sums = np.linalg.svd(m, compute_uv=False).sum(axis=-1)
        top = int(np.argmax(sums))
        if sums[top] > best:
            best, best_t = float(sums[top]), np.array([a[r[top]], b[r[top]], c[top]])
    return 2.0 / np.sqrt(3.0) * best, best_t


def random_convex(rng, count):
    """Vertices of a random convex polygon: sorted angles on a random ellipse, rotated."""
    angles = np.sort(rng.uniform(0.0, 2.0 * np.pi, count))
    axes = rng.uniform(0.2, 5.0, 2)
    pts = np.column_stack([axes[0] * np.cos(angles), axes[1] * np.sin(angles)])
    rot = rng.uniform(0.0, 2.0 * np.pi)
    c, s = np.cos(rot), np.sin(rot)
    return pts @ np.array([[c, s], [-s, c]]) + rng.normal(size=2)


def random_star(rng, count):
    """Vertices of a random star-shaped (generally non-convex) polygon."""
    angles = np.sort(rng.uniform(0.0, 2.0 * np.pi, count))
    radii = rng.uniform(0.2, 3.0, count)
    return np.column_stack([radii * np.cos(angles), radii * np.sin(angles)]) + rng.normal(size=2)
