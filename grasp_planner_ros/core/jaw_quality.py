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
A parallel-jaw grasp of a solid: its honest contact model, and the hand pose.

Two contacts ``c_0``, ``c_1`` on a double normal, chord ``d = |c_1 - c_0|`` and unit
``a = (c_1 - c_0) / d``: finger 0 pushes along ``a``, finger 1 along ``-a``.  A finger
applies a normal force ``alpha_k >= 0``, a friction force ``t_k`` normal to ``a`` with
``|t_k| <= mu alpha_k`` (a circular Coulomb cone) and, as a soft finger, a torque ``tau_k``
about its normal with ``|tau_k| <= gamma alpha_k`` (``gamma``, the ``torsional_friction``,
is a length).  The finger-force norm is over the normal forces, as in :mod:`.quality`: L1
``alpha_0 + alpha_1``, L-infinity ``max alpha_k``.  About the grip centre (the midpoint)
the net force and moment are::

    F = (alpha_0 - alpha_1) a + t_0 + t_1
    M = (d / 2) a x (t_1 - t_0) + (tau_0 - tau_1) a

Closed forms (docs/jaw.md derives them):

* Q1 (dimensionless, forces through the grip centre, as the planar Q1 and the paper's
  region F: the moment is not constrained): L1 ``min(1, mu)``; L-infinity
  ``min(1, 2 mu / sqrt(1 + mu^2))``.  The 3-D force set is the planar one revolved about
  the chord, so its inradius is the planar one.
* Q2 (length, worst pure moment normal to the chord): L1 ``mu d / 2``; L-infinity ``mu d``.
* ``q_torsion`` (length, pure moment about the chord): L1 ``gamma``; L-infinity
  ``2 gamma``.
* Soft fingers are in force closure iff ``mu > 0`` and ``gamma > 0``.  Point contacts
  never are: every force applied at a point of the chord's line has zero moment about that
  line, so every grasp wrench has ``a . M = 0`` and the wrench cone lies in a hyperplane.
"""

from dataclasses import dataclass
import math
import numbers

import numpy as np

from .errors import DegenerateShapeError, InvalidParameterError, InvalidShapeError
from .pose import frame_from_axes, plane_axes, quaternion_from_matrix
from .result import frozen_array
from .tolerances import ANGLE_TOL, REL_DUPLICATE
from .validation import as_point_array, check_friction, check_norm

__all__ = ['JawEvaluation', 'JawFrame', 'evaluate_jaw', 'jaw_frame', 'frame_pose']

#: The parts of a real hand that :func:`jaw_frame` does not check.
HAND_MODEL_NOTE = ('hand model: zero-width fingers along the rays c_i - t z (t >= 0) and the '
                   'palm between them, kept above the support plane; not checked: finger '
                   'width and thickness, palm size, collisions with the object, the arm')


@dataclass(frozen=True)
class JawEvaluation:
    """
    Quality of a parallel-jaw grasp of a solid, input frame and units.

    Attributes
    ----------
    grip_center : (3,) float array, read-only, input units, input frame
        The chord's midpoint.
    chord_length : float
        The opening d = |c_1 - c_0|, input units.
    q1 : float
        Largest force through the grip centre resisted in every 3-D direction with unit
        finger-force norm (dimensionless).
    q2 : float
        Worst-case pure moment normal to the chord resisted with unit finger-force norm,
        input units of length.
    q_torsion : float
        Pure moment about the chord resisted with unit finger-force norm (soft fingers),
        input units of length; 0 when ``torsional_friction`` is 0 (point contacts).
    force_closure : bool
        Whether soft fingers resist every 3-D wrench (mu > 0 and torsional_friction > 0).
    force_closure_point : bool
        The same for point contacts: always False (no moment about the chord).
    category : str
        Always 'colinear': both pushes lie on the chord.

    """

    grip_center: np.ndarray
    chord_length: float
    q1: float
    q2: float
    q_torsion: float
    force_closure: bool
    force_closure_point: bool
    category: str = 'colinear'


@dataclass(frozen=True)
class JawFrame:
    """
    Orientation of a parallel-jaw hand, input frame.

    Attributes
    ----------
    rotation : (3, 3) float array, read-only
        Columns x, y, z of the hand: x from the grip centre toward finger 1's contact
        (``contacts[0]``, as :mod:`.pose`), z the approach (the direction the hand moves
        in toward the object), y = z cross x; right-handed.
    approach_ok : bool
        True when z is the preferred approach made normal to the chord; False when the
        support plane forced another z or the approach is parallel to the chord.
    approach_angle : float
        Angle between z and the preferred approach, radians, in [0, pi].
    note : str
        One line: what was changed, and what the hand model does not check.

    """

    rotation: np.ndarray
    approach_ok: bool
    approach_angle: float
    note: str


def evaluate_jaw(contacts, friction, torsional_friction=0.0, norm='l1'):
    """
    Evaluate the parallel-jaw grasp on the double normal *contacts* (see the module).

    Parameters
    ----------
    contacts : (2, 3) float, input units and frame
        Finger 1's then finger 2's contact; each pushes toward the other.
    friction : float
        Coulomb coefficient mu >= 0.
    torsional_friction : float
        Soft-finger coefficient gamma >= 0, input units of length.
    norm : str
        Finger-force norm, 'l1' or 'linf'.

    Returns
    -------
    JawEvaluation

    Raises
    ------
    InvalidShapeError
        If *contacts* is not a finite (2, 3) numeric array.
    DegenerateShapeError
        If the two contacts coincide.
    InvalidParameterError
        If *friction* or *torsional_friction* is not a finite number >= 0, or *norm* is
        unknown.

    """
    mu = check_friction(friction)
    gamma = _check_torsion(torsional_friction)
    norm = check_norm(norm)
    pts = _check_contacts(contacts)
    d = _chord(pts)
    linf = norm == 'linf'
    if linf:
        q1 = min(1.0, 2.0 * mu / math.sqrt(1.0 + mu * mu))
    else:
        q1 = min(1.0, mu)
    return JawEvaluation(
        grip_center=frozen_array(0.5 * (pts[0] + pts[1]), shape=(3,)),
        chord_length=d,
        q1=float(q1),
        q2=float(mu * d * (1.0 if linf else 0.5)),
        q_torsion=float(gamma * (2.0 if linf else 1.0)),
        force_closure=bool(mu > 0.0 and gamma > 0.0),
        force_closure_point=False,
    )


def jaw_frame(contacts, approach=None, limits=None):
    """
    Choose the jaws' rotation about the chord closest to the preferred *approach*.

    z ranges over the circle of unit vectors normal to the chord.  The hand is modelled as
    two zero-width fingers along the rays ``c_i - t z`` (t >= 0: back along the approach)
    with the palm between them.  With a support plane ``n . p + offset >= 0`` and both
    contacts above it, every point of that model has height ``h(c_i) - t (z . n) >= 0``
    exactly when ``z . n <= 0``: the hand comes from the plane's positive side.  The
    feasible z are a closed half circle (all of it when the chord is along n).  The
    closest feasible z is the approach projected normal to the chord when that is
    feasible, else the end ``+/- (x cross nu)`` of the half circle nearer to it (``nu`` the
    unit part of n normal to x; ``+ x cross nu`` on a tie).  When the approach is within
    ``ANGLE_TOL`` of the chord every z is as close: z is then ``-nu`` (straight at the
    plane), or without a plane direction the input axis least aligned with x, made normal
    to it (:func:`.pose.plane_axes`).

    Parameters
    ----------
    contacts : (2, 3) float, input units and frame
        Finger 1's then finger 2's contact.
    approach : (3,) float or None
        Preferred approach direction, any non-zero length; None: (0, 0, -1), top-down.
    limits : ContactLimits or None
        Its ``plane_normal`` ((3,) or None), ``plane_offset`` and ``slack`` are used, in the
        frame of *contacts*.

    Returns
    -------
    JawFrame

    Raises
    ------
    InvalidShapeError
        If *contacts* is not a finite (2, 3) numeric array.
    DegenerateShapeError
        If the two contacts coincide.
    InvalidParameterError
        If *approach* is not three finite numbers of non-zero length, the plane normal is
        not three numbers, or a contact lies below the support plane.

    """
    pts = _check_contacts(contacts)
    _chord(pts)
    p = _check_approach(approach)
    normal = _plane_normal(pts, limits)
    reach = pts[0] - 0.5 * (pts[0] + pts[1])
    x = reach / np.linalg.norm(reach)
    z, ok, why = _choose_z(x, p, normal)
    rotation = frame_from_axes(x, z, 'the chord')
    z = rotation[:, 2]
    angle = math.atan2(float(np.linalg.norm(np.cross(z, p))), float(z @ p))
    note = HAND_MODEL_NOTE if ok else f'{why}; {HAND_MODEL_NOTE}'
    return JawFrame(frozen_array(rotation, shape=(3, 3)), bool(ok), float(angle), note)


def frame_pose(frame, grip_center):
    """
    Return ``(position (3,), quaternion (4,) x, y, z, w)`` of *frame* at *grip_center*.

    *grip_center* is a (3,) point, input units and frame (:attr:`JawEvaluation.grip_center`).
    The quaternion has w >= 0 (:func:`.pose.quaternion_from_matrix`).

    Raises
    ------
    InvalidShapeError
        If *grip_center* is not three finite numbers.

    """
    centre = as_point_array([grip_center], dims=(3,), name='grip_center')[0]
    return frozen_array(centre), frozen_array(quaternion_from_matrix(frame.rotation))


def _check_torsion(value):
    """Return gamma as a float, or raise unless a finite number >= 0."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise InvalidParameterError(f'torsional_friction must be a number >= 0, got {value!r}')
    gamma = float(value)
    if not (math.isfinite(gamma) and gamma >= 0.0):
        raise InvalidParameterError(f'torsional_friction must be finite and >= 0, got {gamma}')
    return gamma


def _check_contacts(contacts):
    """Return *contacts* as a finite (2, 3) float array, or raise InvalidShapeError."""
    pts = as_point_array(contacts, dims=(3,), name='contacts')
    if pts.shape[0] != 2:
        raise InvalidShapeError(f'a parallel jaw has 2 contacts, got {pts.shape[0]}')
    return pts


def _chord(pts):
    """Return the chord length of validated *pts*, raising if the contacts coincide."""
    diff = pts[1] - pts[0]
    peak = float(np.max(np.abs(diff)))
    scale = float(np.max(np.abs(pts)))
    if not peak > REL_DUPLICATE * scale or not math.isfinite(peak):
        raise DegenerateShapeError('the two jaw contacts coincide: no chord to grasp along')
    return peak * float(np.linalg.norm(diff / peak))


def _check_approach(approach):
    """Return the unit approach direction, (0, 0, -1) for None, or raise."""
    if approach is None:
        return np.array([0.0, 0.0, -1.0])
    try:
        vec = np.asarray(approach, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise InvalidParameterError(f'approach must be 3 numbers, got {approach!r}') from None
    if vec.size != 3 or not np.all(np.isfinite(vec)):
        raise InvalidParameterError(f'approach must be 3 finite numbers, got {approach!r}')
    peak = float(np.max(np.abs(vec)))
    if peak == 0.0:
        raise InvalidParameterError('approach must be a non-zero direction')
    vec = vec / peak
    return vec / np.linalg.norm(vec)


def _plane_normal(pts, limits):
    """Return the support plane's normal (3,) or None, checking the contacts are above."""
    if limits is None or limits.plane_normal is None:
        return None
    normal = np.asarray(limits.plane_normal, dtype=np.float64).reshape(-1)
    if normal.size != 3 or not np.all(np.isfinite(normal)):
        raise InvalidParameterError(
            f'support plane normal must be 3 finite numbers, got {limits.plane_normal!r}')
    above = limits.above(pts)
    for k in np.flatnonzero(~above):
        depth = -float(limits.height(pts[k])) / float(np.linalg.norm(normal))
        raise InvalidParameterError(
            f'jaw contact {int(k)} lies {depth:.6g} below the support plane (clearance '
            f'included)')
    return normal


def _choose_z(x, p, normal):
    """Return (z (3,), approach_ok, why) for unit chord *x*, unit approach *p* (docstring)."""
    nu = None
    if normal is not None:
        across = normal - (normal @ x) * x
        length = float(np.linalg.norm(across))
        nu = across / length if length > 0.0 else None
    along = p - (p @ x) * x
    length = float(np.linalg.norm(along))
    if not length > ANGLE_TOL:
        z = -nu if nu is not None else plane_axes(x)[0]
        return _normal_to(z, x), False, 'approach parallel to the chord: z chosen by rule'
    z = along / length
    if nu is None or float(z @ nu) <= 0.0:
        return z, True, ''
    edge = np.cross(x, nu)
    z = edge if float(edge @ z) >= 0.0 else -edge
    return _normal_to(z, x), False, 'approach turned to keep the hand above the support plane'


def _normal_to(z, x):
    """Return unit *z* made exactly normal to unit *x* (one Gram-Schmidt step)."""
    z = z - (z @ x) * x
    return z / np.linalg.norm(z)
