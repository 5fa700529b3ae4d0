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

"""The immutable result of planning or evaluating a grasp."""

from dataclasses import dataclass
from functools import cached_property
from typing import Optional

import numpy as np

from .errors import DegenerateShapeError
from .pose import hand_frame, quaternion_from_matrix
from .tolerances import REL_EXACT

__all__ = ['GraspResult', 'frozen_array']


def frozen_array(values, shape=None):
    """Return a read-only float64 copy of *values*, optionally checked against *shape*."""
    arr = np.array(values, dtype=np.float64, copy=True)
    if shape is not None and arr.shape != shape:
        raise AssertionError(f'internal: expected shape {shape}, got {arr.shape}')
    arr.setflags(write=False)
    return arr


def _vec(arr):
    return [float(x) for x in arr]


def _optional(value):
    return None if value is None else float(value)


@dataclass(frozen=True)
class GraspResult:
    """
    An optimum (or evaluated) grasp, in the input's own frame and units.

    Attributes
    ----------
    dimension : int
        2 for a planar shape, 3 for a solid.
    fingers : int
        Number of fingers, 2 or 3.
    friction : float
        Coulomb friction coefficient mu (dimensionless, >= 0).
    norm : str
        Finger-force norm, 'l1' or 'linf'.
    contacts : (k, d) float array, input units, input frame
        Contact points, one row per finger.
    normals : (k, d) float array, unit
        Direction each finger pushes: the inward normal at its contact.
    grip_center : (d,) float array, input units
        Center of grip (the paper's Definitions 4 and 5).
    category : str
        'colinear', 'parallel' or 'non-parallel' for two fingers,
        'equilateral' or 'non-equilateral' for three.
    chord_length : float or None
        Distance between the two contacts (two fingers only), input units.
    outer_side, inner_side : float or None
        Sides s_o and s_i of the outer and inner triangles (three fingers only), input units.
    criterion : str
        'circumscribed' (the paper's Criterion 1) or 'inscribed' (section 5.1: the largest
        equilateral triangle with its vertices on the hull's boundary, three fingers).
    min_altitude : float or None
        Smallest altitude of the contact triangle (three fingers only), input units.
    q_inplane : float or None
        Worst-case moment within the grip plane resisted with unit finger-force norm (three
        fingers only; :mod:`~grasp_planner_ros.core.inplane`), input units of length.
    inscribed_side : float or None
        Side of the contact triangle of an 'inscribed' result (equilateral), input units.
    feasible : bool
        False when no grasp meets the hand limits (:mod:`~grasp_planner_ros.core.hand`):
        then ``contacts`` and ``normals`` are empty (0, d), the qualities 0 and ``reason``
        says why.
    reason : str or None
        For an infeasible result: the binding limit and the nearest feasible value.
    candidates : tuple of GraspResult
        The ranked distinct alternatives asked for with ``candidates=k > 1``, best first
        (the first is this grasp); empty otherwise.
    q_torsion : float or None
        Parallel-jaw grasps of solids: the moment about the chord resisted with unit
        finger-force norm (soft fingers, :mod:`~grasp_planner_ros.core.jaw_quality`), input
        units of length.
    force_closure_point : bool or None
        Parallel-jaw grasps of solids: force closure under the point-contact model (never:
        two point contacts cannot resist a rotation about their chord).
    q1 : float
        Largest in-plane force through the grip center resisted with unit finger-force norm
        (dimensionless, scale-free).
    q2 : float
        Smallest worst-case pure moment normal to the grip plane resisted with unit
        finger-force norm (input units of length).
    force_closure : bool
        Whether the grasp resists every wrench of the planar problem (in the grip plane).
    hull_vertices : int
        Number of vertices of the convex hull of the input.
    elapsed_ms : float
        Planning time in milliseconds, loading excluded.
    prism_axis : (3,) float array or None
        Unit grip-plane normal of a result in 3-D coordinates: the axis of the
        circumscribing prism for three fingers; for a flat input, its plane's normal
        oriented toward +z (:func:`~grasp_planner_ros.core.pose.oriented_normal`).  None
        for a result in plane coordinates (``contacts`` (k, 2)), whose normal is +z.
    upper_bound : float or None
        A certified upper bound on the optimum's size (``opening``) over all grasps: equal
        to it for the exact planar algorithms, the branch and bound's bound in 3-D, widened
        by a tessellation's proven error for round primitives.
    q1_category_guaranteed : bool
        Whether the paper guarantees that the returned category maximises Q1 for this norm
        and friction angle (always under L1; Theorem 3 under L-infinity).
    note : str
        A short human note, for example on Theorem 3.

    """

    dimension: int
    fingers: int
    friction: float
    norm: str
    contacts: np.ndarray
    normals: np.ndarray
    grip_center: np.ndarray
    category: str
    q1: float
    q2: float
    force_closure: bool
    hull_vertices: int
    elapsed_ms: float
    chord_length: Optional[float] = None
    outer_side: Optional[float] = None
    inner_side: Optional[float] = None
    prism_axis: Optional[np.ndarray] = None
    upper_bound: Optional[float] = None
    q1_category_guaranteed: bool = True
    note: str = ''
    criterion: str = 'circumscribed'
    min_altitude: Optional[float] = None
    q_inplane: Optional[float] = None
    inscribed_side: Optional[float] = None
    feasible: bool = True
    reason: Optional[str] = None
    candidates: tuple = ()
    q_torsion: Optional[float] = None
    force_closure_point: Optional[bool] = None

    @property
    def opening(self):
        """
        Return the size the criterion maximises, input units.

        The chord length (two fingers), the outer side s_o ('circumscribed') or the contact
        triangle's side ('inscribed').
        """
        if not self.feasible:
            return None
        if self.fingers == 2:
            return self.chord_length
        if self.criterion == 'inscribed':
            return self.inscribed_side
        return self.outer_side

    @property
    def certified(self):
        """Whether ``upper_bound`` proves ``opening`` optimal to :data:`REL_EXACT`."""
        if self.upper_bound is None or self.opening is None:
            return False
        return bool(self.upper_bound <= self.opening * (1.0 + REL_EXACT))

    @cached_property
    def grasp_pose(self):
        """
        Return ``(position (3,), quaternion (4,) x, y, z, w)`` of the hand pose, input frame.

        See :mod:`grasp_planner_ros.core.pose`; a result in plane coordinates is lifted to
        z = 0 with +z as its grip normal.

        Raises
        ------
        DegenerateShapeError
            If finger 1 lies on the grip axis through the origin (never for a force-closure
            optimum), or the result has no grip normal.

        """
        contacts, center, normal = self.contacts, self.grip_center, self.prism_axis
        if contacts.shape[1] == 2:
            contacts = np.column_stack([contacts, np.zeros(contacts.shape[0])])
            center = np.append(center, 0.0)
            normal = np.array([0.0, 0.0, 1.0])
        if normal is None or not self.feasible:
            raise DegenerateShapeError('grasp pose: the result has no grip-plane normal')
        origin, rotation = hand_frame(contacts, center, normal)
        return frozen_array(origin), frozen_array(quaternion_from_matrix(rotation))

    def to_dict(self):
        """
        Return the CLI's JSON object: plain Python floats, lists and bools, no NaN.

        Beside the attributes it holds ``opening``, ``grasp_pose`` (``position`` and
        ``orientation`` x, y, z, w) and ``certified``; ``upper_bound`` is null when unknown,
        ``q_inplane`` and ``min_altitude`` are null for two fingers, and ``inscribed_side``
        is present for the 'inscribed' criterion only.

        An infeasible result gives ``feasible`` false, ``reason``, and the plan's settings
        only (no grasp fields).  ``candidates`` (a list of the same per-grasp objects) is
        present when alternatives were asked for.

        Raises
        ------
        DegenerateShapeError
            As :attr:`grasp_pose`.

        """
        if not self.feasible:
            return self._infeasible_dict()
        out = {
            'dimension': int(self.dimension),
            'fingers': int(self.fingers),
            'friction': float(self.friction),
            'norm': self.norm,
            'contacts': [_vec(c) for c in self.contacts],
            'normals': [_vec(n) for n in self.normals],
            'grip_center': _vec(self.grip_center),
            'category': self.category,
            'criterion': self.criterion,
        }
        if self.fingers == 2:
            out['chord_length'] = float(self.chord_length)
        else:
            out['outer_side'] = _optional(self.outer_side)
            out['inner_side'] = _optional(self.inner_side)
        if self.inscribed_side is not None:
            out['inscribed_side'] = float(self.inscribed_side)
        out['q1'] = float(self.q1)
        out['q2'] = float(self.q2)
        out['q_inplane'] = _optional(self.q_inplane)
        out['min_altitude'] = _optional(self.min_altitude)
        out['force_closure'] = bool(self.force_closure)
        out['hull_vertices'] = int(self.hull_vertices)
        out['elapsed_ms'] = float(self.elapsed_ms)
        if self.prism_axis is not None:
            out['prism_axis'] = _vec(self.prism_axis)
        out['opening'] = float(self.opening)
        position, orientation = self.grasp_pose
        out['grasp_pose'] = {'position': _vec(position), 'orientation': _vec(orientation)}
        out['upper_bound'] = _optional(self.upper_bound)
        out['certified'] = self.certified
        out['q1_category_guaranteed'] = bool(self.q1_category_guaranteed)
        if self.q_torsion is not None:
            out['q_torsion'] = float(self.q_torsion)
            out['force_closure_point'] = bool(self.force_closure_point)
        out['feasible'] = True
        if self.candidates:
            out['candidates'] = [c.to_dict() for c in self.candidates]
        return out

    def _infeasible_dict(self):
        out = {'dimension': int(self.dimension), 'fingers': int(self.fingers),
               'friction': float(self.friction), 'norm': self.norm,
               'criterion': self.criterion, 'feasible': False, 'reason': self.reason,
               'hull_vertices': int(self.hull_vertices),
               'elapsed_ms': float(self.elapsed_ms)}
        return out
