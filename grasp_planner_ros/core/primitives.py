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
Solid primitives (``shape_msgs/msg/SolidPrimitive``) and their optimum three-finger grasps.

Frame: shape_msgs' convention, the primitive's own frame centred at the origin, input units.
The box is axis-aligned, [-x/2, x/2] x [-y/2, y/2] x [-z/2, z/2]; the sphere is centred at
the origin; the cylinder, cone and prism have their axes along z.  The cylinder spans
z in [-h/2, h/2]; the cone has its base disc (radius r) at z = -h/2 and its apex at
(0, 0, h/2); the prism is its xy polygon extruded over z in [-h/2, h/2].

How each optimum is found (:func:`plan_primitive`, both criteria):

- sphere: closed form.  Its support function is r in every direction, so any great circle
  holds an optimum; three points at 120 degrees on the equator z = 0, planned in 3-D, give
  exactly its contacts, inward normals and sizes (outer side 2 sqrt(3) r circumscribed,
  contact side sqrt(3) r inscribed).
- box, prism: polytopes; their vertices are exact.
- cylinder, cone: the polytope P_N whose vertices are N points at equal angles on each rim
  circle (and the apex), N a multiple of 12.  A regular N-gon with vertices on a circle of
  radius r contains the disc of radius r cos(pi / N), so P_N is inside the solid S and S is
  inside P_N scaled by 1 / cos(pi / N) about the base centre (0, 0, -h/2): the scaled
  cross-section holds the full disc, and the scaled axis segment reaches past the apex or
  the top face.  The circumscribed size grows under inclusion and scales linearly, so the
  optimum of S lies in [size(P_N), size(P_N) / cos(pi / N)].  The inscribed size (vertices
  on the boundary) does not grow under inclusion, but the 3-D search's bound is a bound on
  the largest *contained* equilateral triangle, which does, and which is at least the
  inscribed one; so P_N's bound times 1 / cos(pi / N) bounds S's inscribed optimum too.  The
  result's ``upper_bound`` carries the factor; its size is P_N's (a lower end only for the
  circumscribed criterion).
"""

from dataclasses import dataclass, replace
import math
import numbers
import time
from typing import Optional

import numpy as np

from . import solids
from .errors import InvalidParameterError, InvalidShapeError
from .result import frozen_array
from .tolerances import PRIMITIVE_REL_ERROR, REL_BOUND_ROUNDING, REL_DEGENERATE
from .validation import check_criterion, check_fingers, check_friction, check_norm

__all__ = ['DEFAULT_SECTIONS', 'DIMENSION_NAMES', 'KINDS', 'MAX_PRIMITIVE_POINTS',
           'Primitive', 'SPHERE_SECTIONS', 'make_primitive', 'ngon_error', 'plan_primitive',
           'primitive_points', 'sections_for', 'sphere_error']

#: Primitive kinds, in shape_msgs' order: ``KINDS.index(kind) + 1`` is the message's type.
KINDS = ('box', 'sphere', 'cylinder', 'cone', 'prism')

#: Names of each kind's dimensions, in shape_msgs' order (input units; the box's are full
#: extents, not half extents).
DIMENSION_NAMES = {
    'box': ('x', 'y', 'z'),
    'sphere': ('radius',),
    'cylinder': ('height', 'radius'),
    'cone': ('height', 'radius'),
    'prism': ('height',),
}

#: Most points a tessellation may have (24 MB of float64): bounds ``sections``.
MAX_PRIMITIVE_POINTS = 10 ** 6

#: Sections of the sphere's default tessellation (:func:`primitive_points` only: the
#: sphere's own plan is closed form): 1106 points, relative error about 2e-3.
SPHERE_SECTIONS = 48

#: Keys of a primitive object in a JSON or YAML file.


@dataclass(frozen=True, eq=False)
class Primitive:
    """
    A validated solid primitive (build it with :func:`make_primitive`).

    Attributes
    ----------
    kind : str
        'box', 'sphere', 'cylinder', 'cone' or 'prism'.
    dimensions : tuple of float, input units
        shape_msgs' order: box (x, y, z) full extents; sphere (radius,); cylinder and cone
        (height, radius); prism (height,).
    polygon : (n, 2) float array or None, input units, primitive frame
        Prism only: the xy vertices of its cross-section (read-only).

    """

    kind: str
    dimensions: tuple
    polygon: Optional[np.ndarray] = None

    def __eq__(self, other):
        """Compare kind, dimensions and polygon (arrays by value)."""
        if not isinstance(other, Primitive):
            return NotImplemented
        if (self.kind, self.dimensions) != (other.kind, other.dimensions):
            return False
        if self.polygon is None or other.polygon is None:
            return self.polygon is None and other.polygon is None
        return bool(np.array_equal(self.polygon, other.polygon))

    def __hash__(self):
        """Hash kind, dimensions and the polygon's bytes."""
        poly = None if self.polygon is None else self.polygon.tobytes()
        return hash((self.kind, self.dimensions, poly))


def make_primitive(kind, dimensions, polygon=None):
    """
    Return a validated :class:`Primitive`.

    Parameters
    ----------
    kind : str or int
        A name of :data:`KINDS` (any case) or shape_msgs' type number 1..5.
    dimensions : sequence of float, input units
        As :attr:`Primitive.dimensions`; every value finite and > 0.
    polygon : (n, 2) array-like or None, input units
        A prism's cross-section, n >= 3 points not all collinear; only for a prism.

    Raises
    ------
    InvalidShapeError
        Unknown kind, wrong number of dimensions, a dimension not finite and > 0, a prism
        without a polygon or with a bad one, a polygon for another kind.

    """
    kind = _kind_name(kind)
    dims = _check_dimensions(kind, dimensions)
    if kind == 'prism':
        return Primitive(kind, dims, _check_polygon(polygon))
    if polygon is not None:
        raise InvalidShapeError(f'a polygon is only for a prism, not a {kind}')
    return Primitive(kind, dims)


def _kind_name(kind):
    if isinstance(kind, numbers.Integral) and not isinstance(kind, bool):
        if 1 <= int(kind) <= len(KINDS):
            return KINDS[int(kind) - 1]
        raise InvalidShapeError(f'primitive type {int(kind)} is not one of 1..{len(KINDS)} '
                                f'({", ".join(k.upper() for k in KINDS)})')
    if isinstance(kind, str) and kind.strip().lower() in KINDS:
        return kind.strip().lower()
    raise InvalidShapeError(f'unknown primitive type {kind!r}; known: {", ".join(KINDS)}')


def _check_dimensions(kind, dimensions):
    names = DIMENSION_NAMES[kind]
    if isinstance(dimensions, (str, bytes, dict)) or not hasattr(dimensions, '__len__'):
        raise InvalidShapeError(f'{kind} dimensions must be a list of numbers, '
                                f'got {dimensions!r}')
    if len(dimensions) != len(names):
        raise InvalidShapeError(f'a {kind} takes {len(names)} dimension(s) '
                                f'({", ".join(names)}), got {len(dimensions)}')
    values = []
    for name, value in zip(names, dimensions):
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            raise InvalidShapeError(f'{kind} {name} must be a number, got {value!r}')
        value = float(value)
        if not (math.isfinite(value) and value > 0.0):
            raise InvalidShapeError(f'{kind} {name} must be finite and > 0, got {value}')
        values.append(value)
    return tuple(values)


def _check_polygon(polygon):
    if polygon is None:
        raise InvalidShapeError('a prism needs a polygon (the xy vertices of its section)')
    try:
        arr = np.array(polygon, dtype=np.float64)
    except (TypeError, ValueError):
        raise InvalidShapeError('prism polygon must be a list of [x, y] points') from None
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise InvalidShapeError(f'prism polygon must be (n, 2) [x, y] points, '
                                f'got shape {arr.shape}')
    if arr.shape[0] < 3:
        raise InvalidShapeError(f'prism polygon needs at least 3 points, got {arr.shape[0]}')
    finite = np.isfinite(arr).all(axis=1)
    if not finite.all():
        raise InvalidShapeError(
            f'prism polygon point {int(np.argmin(finite))} is not finite')
    local = arr - arr.mean(axis=0)
    norms = np.hypot(local[:, 0], local[:, 1])
    radius = float(norms.max())
    far = local[int(np.argmax(norms))]
    # All points lie on the line through the centroid and the farthest point iff every
    # cross product with it vanishes (twice the triangle areas, relative to radius^2).
    cross = np.abs(far[0] * local[:, 1] - far[1] * local[:, 0])
    if radius == 0.0 or float(cross.max()) <= REL_DEGENERATE * radius * radius:
        raise InvalidShapeError('prism polygon points are collinear (zero area)')
    return frozen_array(arr)


def ngon_error(sections):
    """
    Return 1 / cos(pi / N) - 1 for N = *sections*: the relative error of a regular N-gon.

    Computed as 2 sin^2(pi / 2N) / cos(pi / N), without cancellation.
    """
    half = math.sin(math.pi / (2.0 * sections))
    return 2.0 * half * half / math.cos(math.pi / sections)


def sections_for(rel_error):
    """Return the smallest multiple of 12, N, with :func:`ngon_error` (N) <= *rel_error*."""
    n = 12 * max(1, math.ceil(math.pi / math.acos(1.0 / (1.0 + rel_error)) / 12.0))
    while n > 12 and ngon_error(n - 12) <= rel_error:
        n -= 12
    while ngon_error(n) > rel_error:
        n += 12
    return n


#: Sections of a cylinder's or cone's default tessellation: the smallest multiple of 12
#: whose relative error bound is at most :data:`PRIMITIVE_REL_ERROR` (708 for 1e-5).
DEFAULT_SECTIONS = sections_for(PRIMITIVE_REL_ERROR)


def sphere_error(sections):
    """
    Return the relative error of the sphere's tessellation of *sections* (N) sections.

    The tessellation (:func:`primitive_points`) has the poles and rings at latitudes
    -pi/2 + 2 pi j / N, each of N points at longitudes 2 pi k / N.  Its facets are the
    trapezoids (triangles at the poles) between adjacent rings; in the plane through the
    middle longitude of one, its plane is the line through the two chord midpoints
    (c cos phi, sin phi), c = cos(pi / N), whose distance to the centre is
    |A x B| / |B - A|.  The least over the rings is the inradius rho of the unit polytope,
    and the error is 1 / rho - 1.
    """
    phi = -0.5 * math.pi + 2.0 * math.pi * np.arange(sections // 2 + 1) / sections
    c = math.cos(math.pi / sections)
    a, z = c * np.cos(phi), np.sin(phi)
    a[0] = a[-1] = 0.0                       # the poles, exactly
    cross = np.abs(a[:-1] * z[1:] - a[1:] * z[:-1])
    rho = float(np.min(cross / np.hypot(a[1:] - a[:-1], z[1:] - z[:-1])))
    return (1.0 - rho) / rho


def _point_count(kind, n):
    return {'sphere': 2 + (n // 2 - 1) * n, 'cylinder': 2 * n, 'cone': n + 1}[kind]


def _check_sections(kind, sections):
    if sections is None:
        return SPHERE_SECTIONS if kind == 'sphere' else DEFAULT_SECTIONS
    if (isinstance(sections, bool) or not isinstance(sections, numbers.Integral)
            or sections < 12 or sections % 12):
        raise InvalidParameterError(
            f'sections must be a positive multiple of 12, got {sections!r}')
    if kind in ('sphere', 'cylinder', 'cone'):
        count = _point_count(kind, int(sections))
        if count > MAX_PRIMITIVE_POINTS:
            raise InvalidParameterError(f'sections {int(sections)} gives a {kind} of {count} '
                                        f'points, more than {MAX_PRIMITIVE_POINTS}')
    return int(sections)


def _check_primitive(p):
    if not isinstance(p, Primitive):
        raise InvalidShapeError(f'expected a Primitive, got {type(p).__name__}')
    return p


def _sphere_points(radius, n):
    step = 2.0 * np.pi / n
    phi = -0.5 * np.pi + step * np.arange(1, n // 2)
    lam = step * np.arange(n)
    ring = np.column_stack([np.cos(lam), np.sin(lam)])
    rings = np.concatenate([np.column_stack([np.cos(f) * ring, np.full(n, np.sin(f))])
                            for f in phi])
    poles = np.array([[0.0, 0.0, -1.0], [0.0, 0.0, 1.0]])
    return radius * np.concatenate([poles[:1], rings, poles[1:]])


def primitive_points(p, sections=None):
    """
    Return points whose hull brackets the primitive, and the bracket's relative error.

    Parameters
    ----------
    p : Primitive
        The solid, in its own frame.
    sections : int or None
        N, a positive multiple of 12: points per rim circle of a cylinder or cone
        (default :data:`DEFAULT_SECTIONS`), longitudes and latitude steps of a sphere
        (default :data:`SPHERE_SECTIONS`).  Validated but unused for a box or prism.

    Returns
    -------
    points : (m, 3) float array, input units, primitive frame
        Every point is on the primitive's surface; hull(points) is inside the primitive.
    relative_error : float
        e such that the primitive is inside hull(points) scaled by 1 + e about a point of
        its axis: 0 for a box or prism (their vertices), :func:`ngon_error` for a cylinder or
        cone, :func:`sphere_error` for a sphere.

    Raises
    ------
    InvalidShapeError
        *p* is not a :class:`Primitive`.
    InvalidParameterError
        *sections* not a positive multiple of 12, or more than :data:`MAX_PRIMITIVE_POINTS`
        points.

    """
    p = _check_primitive(p)
    n = _check_sections(p.kind, sections)
    if p.kind == 'box':
        return solids.box(p.dimensions), 0.0
    if p.kind == 'prism':
        half = 0.5 * p.dimensions[0]
        m = len(p.polygon)
        return np.concatenate([np.column_stack([p.polygon, np.full(m, z)])
                               for z in (-half, half)]), 0.0
    if p.kind == 'sphere':
        return _sphere_points(p.dimensions[0], n), sphere_error(n)
    height, radius = p.dimensions
    make = solids.cylinder if p.kind == 'cylinder' else solids.cone
    return make(radius, height, n), ngon_error(n)


def _great_circle(radius):
    """Three points at 120 degrees on the equator of a sphere: an exact optimum."""
    angles = 2.0 * np.pi * np.arange(3) / 3.0
    return radius * np.column_stack([np.cos(angles), np.sin(angles), np.zeros(3)])


def plan_primitive(p, fingers=3, friction=0.5, norm='l1', criterion='circumscribed',
                   sections=None):
    """
    Compute the optimum three-finger grasp of a solid primitive.

    Parameters
    ----------
    p : Primitive
        The solid, in its own frame.
    fingers, friction, norm, criterion
        As :func:`~grasp_planner_ros.core.planner.plan_grasp`; fingers must be 3.
    sections : int or None
        Tessellation of a cylinder or cone (:func:`primitive_points`); ignored otherwise.

    Returns
    -------
    GraspResult
        In the primitive's frame and units.  For a cylinder or cone the grasp is that of the
        polytope P_N; ``upper_bound`` is the planner's bound on P_N times 1 / cos(pi / N), a
        bound on the solid's optimum, and ``note`` says so.  Circumscribed, the contacts are
        vertices of P_N, on the rims or at the apex; inscribed, they are on P_N's boundary,
        which is inside the solid by at most r (1 - cos(pi / N)) on its flat side facets.

    Raises
    ------
    InvalidParameterError
        Two fingers (a solid needs three), bad friction, norm, criterion or sections.
    InvalidShapeError
        *p* is not a :class:`Primitive`.

    """
    start = time.perf_counter()
    p = _check_primitive(p)
    fingers = check_fingers(fingers)
    if fingers == 2:
        raise InvalidParameterError(
            'two-finger grasps are planar: a solid needs fingers=3 (section 5)')
    mu, norm = check_friction(friction), check_norm(norm)
    criterion = check_criterion(criterion, fingers)
    n = _check_sections(p.kind, sections)
    if p.kind == 'sphere':
        points, error = _great_circle(p.dimensions[0]), 0.0
        how = 'sphere: closed form, three contacts at 120 deg on the equator'
    else:
        points, error = primitive_points(p, n)
        how = (f'{p.kind}: exact, from its vertices' if error == 0.0 else
               f'{p.kind} as its {n}-gon polytope: the optimum is at most '
               f'{1.0 + error:.10g} times its own')
    result = _plan_points(points, fingers, mu, norm, criterion)
    bound = result.upper_bound
    if error > 0.0 and bound is not None:
        bound = bound * (1.0 + error) * (1.0 + REL_BOUND_ROUNDING)
    note = '; '.join(s for s in (result.note, how) if s)
    return replace(result, upper_bound=bound, note=note,
                   elapsed_ms=(time.perf_counter() - start) * 1e3)


def _plan_points(points, fingers, mu, norm, criterion):
    from .planner import plan_grasp   # here, not at the top: the planner imports us
    return plan_grasp(points, fingers=fingers, friction=mu, norm=norm, criterion=criterion)
