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
Generated solids: deterministic (n, 3) float64 point sets for the 3-D benchmark and tests.

Every generator is centred at the origin (axis of symmetry along z), in arbitrary units.
Curved surfaces are sampled quasi-uniformly without randomness: spheres and ellipsoids with
the Fibonacci (golden-angle) lattice, cylinder sides and tori with a golden-ratio lattice in
their two parameters, box faces with the R2 sequence (Roberts' plastic-number lattice).
Meshes (cones, cylinders) are vertex rings of ``sections`` points.  Only :func:`noisy` draws
random numbers, from ``numpy.random.default_rng(seed)``.
"""

import numpy as np

__all__ = ['box', 'capsule', 'cone', 'cylinder', 'ellipsoid', 'fibonacci_sphere', 'noisy',
           'shape_classes', 'torus']

#: 1 / golden ratio: the golden-ratio lattice's step, in turns.
_INV_PHI = (np.sqrt(5.0) - 1.0) / 2.0
#: Golden angle, radians.
_GOLDEN_ANGLE = np.pi * (3.0 - np.sqrt(5.0))
#: Sizes (points) of the classes whose size is free.
SIZES = (1000, 10000, 100000)


def fibonacci_sphere(n):
    """Return n unit vectors of the Fibonacci lattice (z = 1 - (2i + 1) / n, golden angle)."""
    i = np.arange(n, dtype=np.float64)
    z = 1.0 - (2.0 * i + 1.0) / n
    rho = np.sqrt(np.maximum(0.0, 1.0 - z * z))
    phi = _GOLDEN_ANGLE * i
    return np.column_stack([rho * np.cos(phi), rho * np.sin(phi), z])


def _ring(radius, sections, z):
    angles = 2.0 * np.pi * np.arange(sections) / sections
    return np.column_stack([radius * np.cos(angles), radius * np.sin(angles),
                            np.full(sections, float(z))])


def ellipsoid(axes, n):
    """Return n points on the ellipsoid of semi-axes ``axes`` (a Fibonacci sphere, scaled)."""
    return fibonacci_sphere(n) * np.asarray(axes, dtype=np.float64)


def capsule(radius, length, n):
    """
    Return n points on a capsule: a cylinder of ``length`` along z with hemispherical caps.

    The points are shared between the caps and the side by area; the caps are a Fibonacci
    sphere split at z = 0, the side a golden-ratio lattice.  Every point is at distance
    ``radius`` from the axis segment |z| <= length / 2.
    """
    cap_area, side_area = 4.0 * np.pi * radius ** 2, 2.0 * np.pi * radius * length
    caps = min(n, max(2, int(round(n * cap_area / (cap_area + side_area)))))
    ends = radius * fibonacci_sphere(caps)
    ends[:, 2] += np.where(ends[:, 2] >= 0.0, 0.5 * length, -0.5 * length)
    i = np.arange(n - caps, dtype=np.float64)
    theta = _GOLDEN_ANGLE * i
    z = length * ((i + 0.5) / max(1, n - caps) - 0.5)
    side = np.column_stack([radius * np.cos(theta), radius * np.sin(theta), z])
    return np.concatenate([ends, side])


def cone(radius, height, sections):
    """Return a cone's mesh vertices: apex (0, 0, height / 2), base ring at z = -height / 2."""
    apex = np.array([[0.0, 0.0, 0.5 * height]])
    return np.concatenate([apex, _ring(radius, sections, -0.5 * height)])


def cylinder(radius, height, sections):
    """Return a cylinder's mesh vertices: two rings of ``sections`` points at z = +-height / 2."""
    return np.concatenate([_ring(radius, sections, -0.5 * height),
                           _ring(radius, sections, 0.5 * height)])


def torus(major, minor, n):
    """
    Return n points on a torus about z (tube centre radius ``major``, tube radius ``minor``).

    The parameters (u about z, v about the tube) form a golden-ratio lattice: u = 2 pi i / n,
    v = 2 pi frac(i / phi), uniform in (u, v) (not in area).
    """
    i = np.arange(n, dtype=np.float64)
    u = 2.0 * np.pi * i / n
    v = 2.0 * np.pi * np.mod(i * _INV_PHI, 1.0)
    rho = major + minor * np.cos(v)
    return np.column_stack([rho * np.cos(u), rho * np.sin(u), minor * np.sin(v)])


def box(extents, per_face=0):
    """
    Return a box's 8 corners, then ``per_face`` points on each of its 6 faces (R2 sequence).

    The box is [-e/2, e/2] on each axis for ``extents`` e; face points stay strictly inside
    their face, so the corners are the only hull vertices.
    """
    half = 0.5 * np.asarray(extents, dtype=np.float64)
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)],
                     dtype=np.float64)
    parts = [signs * half]
    if per_face:
        g = 1.32471795724474602596                  # plastic number: R2's generator
        i = np.arange(1, per_face + 1, dtype=np.float64)
        s = np.mod(0.5 + i / g, 1.0)
        t = np.mod(0.5 + i / (g * g), 1.0)
        for axis in range(3):
            others = [k for k in range(3) if k != axis]
            for sign in (-1.0, 1.0):
                face = np.empty((per_face, 3))
                face[:, axis] = sign * half[axis]
                face[:, others[0]] = (2.0 * s - 1.0) * half[others[0]]
                face[:, others[1]] = (2.0 * t - 1.0) * half[others[1]]
                parts.append(face)
    return np.concatenate(parts)


def noisy(points, sigma, seed):
    """Return ``points`` plus independent normal noise of deviation sigma per coordinate."""
    pts = np.asarray(points, dtype=np.float64)
    return pts + np.random.default_rng(seed).normal(scale=sigma, size=pts.shape)


def _size_label(n):
    return f'{n:.0e}'.replace('e+0', 'e')


def shape_classes(sizes=SIZES):
    """
    Return the benchmark's rows: a list of (class name, size label, (n, 3) points).

    Surface samples come at every size in ``sizes``; meshes (cones, cylinders, box corners)
    have their size set by their sections, and their label says so.  Noisy rows add normal
    noise of about 1% of the shape's radius to a surface sample (seed: the size's index).
    """
    rows = []
    for n in sizes:
        size = _size_label(n)
        for ratio in (0.5, 2.0, 8.0):
            rows.append((f'capsule L/r={ratio:g}', size, capsule(1.0, ratio, n)))
        for axes in ((3.0, 1.0, 0.4), (1.0, 1.0, 0.1), (1.0, 0.1, 0.1), (2.0, 1.0, 1.0),
                     (1.0, 1.0, 1.0)):
            name = 'ellipsoid ' + ':'.join(f'{a:g}' for a in axes)
            rows.append((name, size, ellipsoid(axes, n)))
        for major, minor in ((1.0, 0.5), (1.0, 0.2)):
            rows.append((f'torus R/r={major / minor:g}', size, torus(major, minor, n)))
        rows.append(('box 1:0.6:0.3 faces', size, box((1.0, 0.6, 0.3), n // 6)))
    for sections in (16, 64, 256):
        rows.append((f'cone {sections}', f'{sections} sections', cone(1.0, 2.0, sections)))
    for sections in (16, 64, 256, 1024, 2048):
        rows.append((f'cylinder {sections}', f'{sections} sections',
                     cylinder(0.5, 2.0, sections)))
    rows.append(('box 1:0.6:0.3', 'corners', box((1.0, 0.6, 0.3))))
    rows.append(('box 1:1:1', 'corners', box((1.0, 1.0, 1.0))))
    noisy_sources = [('ellipsoid 3:1:0.4', lambda n: ellipsoid((3.0, 1.0, 0.4), n), 3.0),
                     ('capsule L/r=2', lambda n: capsule(1.0, 2.0, n), 2.0),
                     ('box 1:0.6:0.3 faces', lambda n: box((1.0, 0.6, 0.3), n // 6), 0.6)]
    for seed, n in enumerate(sizes):
        for name, make, radius in noisy_sources:
            rows.append((f'noisy {name}', _size_label(n), noisy(make(n), 0.01 * radius, seed)))
    rows.append(('noisy cylinder 1024', '1024 sections',
                 noisy(cylinder(0.5, 2.0, 1024), 0.005, len(sizes))))
    return rows
