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

import math
import time

import numpy as np
from scipy.spatial import QhullError

from . import planar
from .errors import DegenerateShapeError, InvalidParameterError, InvalidShapeError
from .hull import hull_vertices
from .pose import plane_axes, plane_normal, principal_axes
from .primitives import plan_primitive, Primitive
from .quality import evaluate_grasp, q1_category_guaranteed
from .result import frozen_array, GraspResult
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


def plan_grasp(shape, fingers=3, friction=0.5, norm='l1', criterion='circumscribed'):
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
        2 (maximum chord, planar shapes only) or 3 (the equilateral triangle in 2-D, prism
        in 3-D, circumscribing or inscribed by *criterion*).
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

    Returns
    -------
    GraspResult

    Raises
    ------
    InvalidParameterError
        fingers not 2 or 3, friction negative or not finite, unknown norm or criterion,
        two fingers asked of a solid or of the 'inscribed' criterion.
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
    if isinstance(shape, Primitive):
        return plan_primitive(shape, fingers, mu, norm, criterion)
    points = _as_points(shape)
    dimension = points.shape[1]
    # Centre first: huge offsets (1e9) would otherwise swamp the geometry in round-off.  The
    # centroid by one BLAS product: ten times faster than mean(axis=0) on (n, 2) arrays.
    centre = (np.ones(points.shape[0]) @ points) / points.shape[0]
    local = points - centre
    if dimension == 2:
        contacts2, normals2, extra = _plan_planar(local, fingers, criterion,
                                                  _offset_noise(centre, local))

        def to_world(c2, n2, g2):
            return c2 + centre, n2, g2 + centre

        return _finish(2, fingers, mu, norm, contacts2, normals2, extra, start, to_world)
    return _plan_spatial(local, centre, fingers, mu, norm, criterion, start)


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


def _finish(dimension, fingers, mu, norm, contacts, normals, extra, start, to_world):
    """
    Evaluate the grasp in its plane and build the result in the input's frame.

    *contacts* and *normals* are (k, 2) in centred grip-plane coordinates; *to_world* maps
    contacts, normals and the grip centre back to the input frame.
    """
    evaluation = evaluate_grasp(contacts, normals, mu, norm)
    world_contacts, world_normals, world_grip = to_world(contacts, normals,
                                                         evaluation.grip_center)
    outer = extra.get('outer_side', evaluation.outer_side)
    inscribed = extra.get('inscribed_side')
    # The planar algorithms are exact: their bound is the optimum itself.
    bound = extra.get('upper_bound', evaluation.chord_length if fingers == 2 else outer)
    three = fingers == 3
    guaranteed = q1_category_guaranteed(fingers, mu, norm)
    note = _theorem3_note(fingers, mu, norm, guaranteed)
    criterion = extra.get('criterion', 'circumscribed')
    if criterion == 'inscribed':
        # Section 5.1's grasp is chosen for the contact triangle, not for Q1.
        guaranteed = False
        note = ('section 5.1: the largest inscribed equilateral triangle, chosen for '
                'moments within the grip plane (q_inplane), not for Q1')
    return GraspResult(
        dimension=dimension,
        fingers=fingers,
        friction=mu,
        norm=norm,
        contacts=frozen_array(world_contacts),
        normals=frozen_array(world_normals),
        grip_center=frozen_array(world_grip),
        category=evaluation.category,
        q1=float(evaluation.q1),
        q2=float(evaluation.q2),
        force_closure=bool(evaluation.force_closure),
        hull_vertices=int(extra['hull_vertices']),
        elapsed_ms=(time.perf_counter() - start) * 1e3,
        chord_length=evaluation.chord_length if fingers == 2 else None,
        outer_side=_optional(outer) if three else None,
        inner_side=_optional(evaluation.inner_side) if three else None,
        prism_axis=extra.get('prism_axis'),
        upper_bound=float(bound),
        q1_category_guaranteed=guaranteed,
        note=note,
        criterion=criterion,
        min_altitude=evaluation.min_altitude,
        q_inplane=evaluation.q_inplane,
        inscribed_side=_optional(inscribed),
    )


def _optional(value):
    return None if value is None else float(value)


def _theorem3_note(fingers, mu, norm, guaranteed):
    phi = math.degrees(math.atan(mu))
    if norm == 'l1':
        return 'L1 norm: the returned category maximises Q1 (sections 3 and 4)'
    limit = 30.0 if fingers == 2 else 10.0
    if guaranteed:
        return (f'L-infinity norm, friction angle {phi:.1f} deg < {limit:.0f} deg: '
                'Theorem 3 guarantees the returned category maximises Q1')
    return (f'L-infinity norm, friction angle {phi:.1f} deg >= {limit:.0f} deg: '
            'Theorem 3 does not guarantee the returned category maximises Q1')


def _plan_spatial(local, centre, fingers, mu, norm, criterion, start):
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
        return _plan_flat(local, centre, normal, fingers, mu, norm, criterion, start)
    if fingers == 2:
        raise InvalidParameterError(
            'two-finger grasps are planar: a solid needs fingers=3 (section 5)')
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
    return _finish(3, fingers, mu, norm, contacts2, normals2, extra, start, to_world)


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
    return _finish(3, 3, mu, norm, contacts3 @ basis.T, pushes3 @ basis.T, extra, start,
                   to_world)


def _plan_flat(local, centre, normal, fingers, mu, norm, criterion, start):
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
    contacts2, normals2, extra = _plan_planar(pts2, fingers, criterion,
                                              _offset_noise(centre, local))

    def to_world(c2, n2, g2):
        return (c2 @ basis + offset * normal + centre, n2 @ basis,
                g2 @ basis + offset * normal + centre)

    extra['prism_axis'] = frozen_array(normal)
    return _finish(3, fingers, mu, norm, contacts2, normals2, extra, start, to_world)
