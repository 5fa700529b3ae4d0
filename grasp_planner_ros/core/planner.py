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

"""The public entry point :func:`plan_grasp`: validate, centre, hull, solve, evaluate."""

import time

import numpy as np
from scipy.spatial import QhullError

from . import planar
from .assemble import finish
from .errors import DegenerateShapeError, InvalidShapeError
from .hand import check_hand
from .hand_plan import plan_planar_limited, plan_solid_limited
from .hull import hull_vertices
from .pose import plane_axes, plane_normal, principal_axes
from .primitives import plan_primitive, Primitive, primitive_points
from .result import frozen_array
from .tolerances import OFFSET_ROUNDING_ULPS, REL_DEGENERATE, REL_PLANARITY
from .validation import (as_point_array, check_criterion, check_fingers, check_friction,
                         check_norm)

__all__ = ['plan_grasp', 'mesh_vertices']


def mesh_vertices(mesh):
    """
    Return the vertices of a :class:`trimesh.Trimesh` as a validated (n, 3) array.

    Raises
    ------
    InvalidShapeError
        Empty mesh, non-finite vertices, or face indices out of range.

    """
    vertices = np.asarray(mesh.vertices)
    if vertices.size == 0:
        raise InvalidShapeError('mesh has no vertices')
    vertices = as_point_array(vertices, dims=(3,), name='mesh vertices')
    faces = np.asarray(mesh.faces)
    if faces.size and (faces.min() < 0 or faces.max() >= vertices.shape[0]):
        raise InvalidShapeError(
            f'mesh face index out of range: {int(faces.max())} >= {vertices.shape[0]} vertices')
    return vertices


def _as_points(shape):
    if hasattr(shape, 'vertices') and hasattr(shape, 'faces'):
        return mesh_vertices(shape)
    return as_point_array(shape, dims=(2, 3), name='shape')


def plan_grasp(shape, fingers=3, friction=0.5, norm='l1', criterion='circumscribed', *,
               min_opening=None, max_opening=None, max_span=None, support_plane=None,
               clearance=0.0, torsional_friction=0.0, approach=None, candidates=1):
    """
    Compute the optimum grasp of a shape under the paper's Criterion 1 or section 5.1.

    Parameters
    ----------
    shape : (n, 2) float array, (n, 3) float array, trimesh.Trimesh, or Primitive
        Polygon vertices (any order; non-convex shapes are grasped through their hull), a
        point set, a mesh (only its vertices matter), or a solid primitive
        (:class:`~grasp_planner_ros.core.primitives.Primitive`, in its own frame).  Any
        units and frame; the result is in the same units and frame.
    fingers : int
        2 (the maximum chord of a planar shape; for a solid, a parallel jaw: the longest
        double normal) or 3 (the equilateral triangle in 2-D, prism in 3-D, circumscribing
        or inscribed by *criterion*).
    friction : float
        Coulomb friction coefficient mu >= 0 (dimensionless).
    norm : str
        Finger-force norm for Q1, Q2 and q_inplane: ``'l1'`` (sum of normal forces) or
        ``'linf'`` (largest normal force).
    criterion : str
        ``'circumscribed'`` (Criterion 1: the maximum chord, circumscribing triangle or
        prism) or ``'inscribed'`` (section 5.1, three fingers: the largest equilateral
        triangle with its vertices on the hull's boundary, in the plane or in space, which
        maximises the resistance to moments within the grip plane, ``q_inplane``).
    min_opening, max_opening : float or None
        Two fingers: the range of the chord (the jaw opening), input units; None: no limit.
    max_span : float or None
        Three fingers: the longest distance between two contacts, input units.
    support_plane : sequence of d + 1 floats or None
        The plane a x + b y (+ c z) + d = 0 in the input frame (``shape_msgs/Plane``), the
        object on its positive side; every contact must be ``clearance`` above it.
    clearance : float
        Distance, input units, every contact keeps from the support plane.
    torsional_friction : float
        Soft-finger coefficient of a parallel-jaw grasp of a solid, input units of length.
    approach : (3,) float or None
        Preferred approach direction of a parallel jaw (default -z of the input frame).
    candidates : int
        Number of ranked distinct grasps (``result.candidates``); 1: the optimum only.

    The limits are applied inside the exact searches (:mod:`.hand`); with none set the
    result is the unconstrained optimum.  ``criterion='inscribed'`` takes no limits.

    Returns
    -------
    GraspResult
        ``feasible`` is False (with a ``reason``) when no grasp meets the limits.

    Raises
    ------
    InvalidParameterError
        fingers not 2 or 3, friction negative or not finite, unknown norm or criterion,
        two fingers asked of the 'inscribed' criterion, bad hand limits
        (:func:`.hand.check_hand`).
    InvalidShapeError
        Wrong array shape, NaN or infinite coordinates, bad mesh faces.
    DegenerateShapeError
        Fewer than three distinct points, collinear points, a solid with fewer than four
        non-coplanar points.

    """
    start = time.perf_counter()
    fingers = check_fingers(fingers)
    mu = check_friction(friction)
    norm = check_norm(norm)
    criterion = check_criterion(criterion, fingers)
    options = {'min_opening': min_opening, 'max_opening': max_opening,
               'max_span': max_span, 'support_plane': support_plane,
               'clearance': clearance, 'torsional_friction': torsional_friction,
               'approach': approach, 'candidates': candidates}
    if isinstance(shape, Primitive):
        hand = check_hand(3, fingers, 1.0, criterion=criterion, **options)
        if fingers == 2 or hand.constrained:
            points, _ = primitive_points(shape)
            return plan_grasp(points, fingers, mu, norm, criterion, **options)
        return plan_primitive(shape, fingers, mu, norm, criterion)
    points = _as_points(shape)
    dimension = points.shape[1]
    # Centre first: huge offsets (1e9) would otherwise swamp the geometry in round-off.  The
    # centroid by one BLAS product: ten times faster than mean(axis=0) on (n, 2) arrays.
    centre = (np.ones(points.shape[0]) @ points) / points.shape[0]
    local = points - centre
    radius = float(np.sqrt(np.max(np.einsum('ij,ij->i', local, local))))
    hand = check_hand(dimension, fingers, radius, criterion=criterion, **options)
    if dimension == 2:
        def to_world(c2, n2, g2):
            return c2 + centre, n2, g2 + centre

        noise = _offset_noise(centre, local)
        if hand.constrained:
            return plan_planar_limited(local, noise, fingers, mu, norm, hand, start, to_world,
                                       (np.eye(2), centre, 2, None))
        contacts2, normals2, extra = _plan_planar(local, fingers, criterion, noise)
        return finish(2, fingers, mu, norm, contacts2, normals2, extra, start, to_world)
    return _plan_spatial(local, centre, fingers, mu, norm, criterion, start, hand)


def _offset_noise(centre, local):
    """Absolute rounding noise of centred points: ulps of the offset plus the size."""
    magnitude = float(np.max(np.abs(centre))) + float(np.max(np.abs(local)))
    return OFFSET_ROUNDING_ULPS * np.finfo(np.float64).eps * magnitude


def _plan_planar(local, fingers, criterion, noise=0.0):
    """Solve in 2-D on centred points; return contacts, normals and extra fields."""
    hull = planar.convex_hull_2d(local, noise)
    if criterion == 'inscribed':
        from .inscribed import max_inscribed_triangle
        tri = max_inscribed_triangle(hull)
        # Exact: the bound is the optimum itself.
        extra = {'hull_vertices': hull.shape[0], 'criterion': criterion,
                 'inscribed_side': tri.side, 'upper_bound': tri.side}
        return tri.points, tri.normals, extra
    if fingers == 2:
        chord = planar.max_chord(hull)
        contacts = hull[chord.indices]
        direction = (contacts[1] - contacts[0]) / chord.length
        normals = np.stack([direction, -direction])
        return contacts, normals, {'hull_vertices': hull.shape[0]}
    tri = planar.max_circumscribing_triangle(hull)
    contacts = hull[tri.indices]
    extra = {'hull_vertices': hull.shape[0], 'outer_side': tri.outer_side}
    return contacts, -tri.directions, extra


def _plan_spatial(local, centre, fingers, mu, norm, criterion, start, hand):
    radius = float(np.sqrt(np.max(np.einsum('ij,ij->i', local, local))))
    if radius == 0.0:
        raise DegenerateShapeError('need at least 3 distinct points, got 1')
    # Flat input (a polygon given in 3-D) is solved by the planar core in its own plane.
    normal = principal_axes(local)[2]
    thickness = float(np.max(np.abs(local @ normal)))
    hull = None
    if thickness > REL_PLANARITY * radius:
        try:
            vertices, volume = hull_vertices(local, radius)
            if volume > REL_DEGENERATE * radius ** 3:
                hull = vertices
        except QhullError:
            hull = None
    if hull is None:
        return _plan_flat(local, centre, normal, fingers, mu, norm, criterion, start, hand)
    if fingers == 2 or hand.constrained:
        return plan_solid_limited(hull, centre, fingers, mu, norm, hand, start)
    if criterion == 'inscribed':
        return _plan_inscribed_prism(hull, centre, mu, norm, start)
    from .prism import max_circumscribing_prism
    # Each search thread past the first brings its own work space: spent only while it is
    # within the input's size, so that a plan's peak memory stays a small multiple of its
    # input (points all on their hull, like samples of a sphere, search the boxes in one).
    prism = max_circumscribing_prism(hull, distinct=True, spare_bytes=local.nbytes)
    axis = prism.axis
    contacts3 = hull[prism.contact_indices]
    pushes3 = -prism.directions
    # (2, 3): rows span the grip plane, right-handed about the axis (the prism's frame).
    basis = prism.frame[:, :2].T
    height = float((contacts3 @ axis).mean())
    contacts2 = contacts3 @ basis.T
    normals2 = pushes3 @ basis.T

    def to_world(c2, n2, g2):
        return contacts3 + centre, pushes3, g2 @ basis + height * axis + centre

    extra = {'hull_vertices': hull.shape[0], 'outer_side': prism.outer_side,
             'prism_axis': frozen_array(axis), 'upper_bound': float(prism.upper_bound)}
    return finish(3, fingers, mu, norm, contacts2, normals2, extra, start, to_world)


def _plan_inscribed_prism(hull, centre, mu, norm, start):
    """Plan a solid under section 5.1: the maximum inscribed equilateral prism."""
    from .prism.inscribed import max_inscribed_prism
    prism = max_inscribed_prism(hull)
    axis = prism.axis
    basis = plane_axes(axis)[:2]
    height = float((prism.points @ axis).mean())
    contacts3, pushes3 = prism.points, prism.pushes

    def to_world(c2, n2, g2):
        return contacts3 + centre, pushes3, g2 @ basis + height * axis + centre

    extra = {'hull_vertices': hull.shape[0], 'criterion': 'inscribed',
             'inscribed_side': prism.side, 'prism_axis': frozen_array(axis),
             'upper_bound': float(prism.upper_bound)}
    return finish(3, 3, mu, norm, contacts3 @ basis.T, pushes3 @ basis.T, extra, start,
                  to_world)


def _plan_flat(local, centre, normal, fingers, mu, norm, criterion, start, hand):
    """
    Plan a flat 3-D point set in its plane; report in 3-D with the plane normal.

    The normal is oriented and the plane's axes chosen as for a polygon message
    (:mod:`.pose`), so a flat shape gets the same grasp and frame as any input type.
    """
    normal = plane_normal(local, normal)
    basis = plane_axes(normal)[:2]
    offset = float(np.mean(local @ normal))
    pts2 = local @ basis.T
    if pts2.shape[0] < 3:
        raise DegenerateShapeError(f'need at least 3 distinct points, got {pts2.shape[0]}')

    def to_world(c2, n2, g2):
        return (c2 @ basis + offset * normal + centre, n2 @ basis,
                g2 @ basis + offset * normal + centre)

    noise = _offset_noise(centre, local)
    if hand.constrained:
        return plan_planar_limited(pts2, noise, fingers, mu, norm, hand, start, to_world,
                                   (basis, offset * normal + centre, 3,
                                    frozen_array(normal)))
    contacts2, normals2, extra = _plan_planar(pts2, fingers, criterion, noise)
    extra['prism_axis'] = frozen_array(normal)
    return finish(3, fingers, mu, norm, contacts2, normals2, extra, start, to_world)
