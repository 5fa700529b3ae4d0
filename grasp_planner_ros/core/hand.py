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
What a real hand can do: limits on a grasp's contacts, and ranked distinct alternatives.

A limit is a predicate on a grasp's contact set, applied inside the exact searches
(:mod:`.planar_hands`, :mod:`.jaw`, :mod:`.prism.limited`):

- two fingers: the chord (the opening) lies in ``[min_opening, max_opening]``;
- three fingers: no two contacts are farther apart than ``max_span``;
- any grasp: every contact lies at least ``clearance`` on the positive side of the
  ``support_plane`` a x + b y (+ c z) + d = 0 (``shape_msgs/Plane``'s convention, input
  frame; the normal need not be unit).

Lengths are in input units.  The searches see the limits in their own centred (and, for
flat input, in-plane) coordinates through :meth:`ContactLimits.in_frame`.
"""

from dataclasses import dataclass, replace
import math
import numbers
from typing import Optional

import numpy as np

from .errors import InvalidParameterError
from .tolerances import REL_CANDIDATE_SEPARATION, REL_LIMIT_ROUNDING

__all__ = ['ContactLimits', 'HandOptions', 'Candidate', 'Solutions', 'check_hand',
           'contact_distance', 'select_distinct', 'separation_for']


@dataclass(frozen=True)
class ContactLimits:
    """
    Limits on a contact set, in some frame; every field's default means "no limit".

    Attributes
    ----------
    min_opening, max_opening : float
        Range of a two-finger chord, input units (0 and inf: none).
    max_span : float
        Longest distance between two of three contacts, input units (inf: none).
    plane_normal : (d,) float array or None
        Normal n of the support half-space n . c + plane_offset >= 0 every contact must
        meet (``clearance`` already folded into the offset); None: no plane.
    plane_offset : float
        Offset of that half-space, input units times |n|.
    slack : float
        Absolute rounding allowance, input units: a limit met to within it is met.

    """

    min_opening: float = 0.0
    max_opening: float = math.inf
    max_span: float = math.inf
    plane_normal: Optional[np.ndarray] = None
    plane_offset: float = 0.0
    slack: float = 0.0

    @property
    def active(self):
        """Whether any limit is set."""
        return (self.min_opening > 0.0 or self.max_opening < math.inf
                or self.max_span < math.inf or self.plane_normal is not None)

    def height(self, points):
        """Return n . p + offset of (..., d) *points* (+inf everywhere without a plane)."""
        points = np.asarray(points, dtype=np.float64)
        if self.plane_normal is None:
            return np.full(points.shape[:-1], np.inf)
        return points @ self.plane_normal + self.plane_offset

    def above(self, points):
        """Bool mask (...,) of the (..., d) *points* allowed as contacts by the plane."""
        scale = 1.0 if self.plane_normal is None else float(np.linalg.norm(self.plane_normal))
        return self.height(points) >= -self.slack * scale

    def chord_ok(self, lengths):
        """Bool mask of chord *lengths* (any shape) within the opening range."""
        lengths = np.asarray(lengths, dtype=np.float64)
        return ((lengths >= self.min_opening - self.slack)
                & (lengths <= self.max_opening + self.slack))

    def span_ok(self, spans):
        """Bool mask of triangle *spans* (longest side, any shape) within ``max_span``."""
        return np.asarray(spans, dtype=np.float64) <= self.max_span + self.slack

    def feasible(self, contacts):
        """
        Bool mask (m,) of the contact sets *contacts* (m, k, d) meeting every limit.

        k = 2 checks the opening range, k = 3 the span; both check the plane.
        """
        contacts = np.asarray(contacts, dtype=np.float64)
        ok = np.all(self.above(contacts), axis=-1)
        if contacts.shape[-2] == 2:
            return ok & self.chord_ok(np.linalg.norm(contacts[..., 1, :] - contacts[..., 0, :],
                                                     axis=-1))
        return ok & self.span_ok(triangle_span(contacts))

    def in_frame(self, basis, origin):
        """
        Return these limits for local coordinates x with world point = x @ basis + origin.

        *basis* is (d_local, d_world) with orthonormal rows, *origin* (d_world,).  The
        plane's normal becomes basis @ n (zero when the plane is parallel to a flat
        shape's: then every contact is on the same side, and the offset decides).
        """
        if self.plane_normal is None:
            return self
        basis = np.asarray(basis, dtype=np.float64)
        normal = basis @ self.plane_normal
        offset = float(np.asarray(origin, dtype=np.float64) @ self.plane_normal
                       + self.plane_offset)
        return replace(self, plane_normal=normal, plane_offset=offset)


def triangle_span(contacts):
    """Return the longest side (...,) of the triangles *contacts* (..., 3, d)."""
    contacts = np.asarray(contacts, dtype=np.float64)
    sides = contacts - np.roll(contacts, -1, axis=-2)
    return np.sqrt(np.max(np.einsum('...ij,...ij->...i', sides, sides), axis=-1))


__all__ += ['triangle_span']


@dataclass(frozen=True)
class HandOptions:
    """
    Validated hand options of one plan (see :func:`check_hand`).

    Attributes
    ----------
    limits : ContactLimits
        The contact limits, in the input frame.
    torsional_friction : float
        Soft-finger torsional friction coefficient, input units of length: the torque a
        contact resists about its normal is at most this times its normal force.
    approach : (3,) float array
        Unit direction the hand moves in to reach the object (parallel-jaw grasps of solids).
    candidates : int
        Number k of ranked distinct grasps asked for (1: the optimum only).

    """

    limits: ContactLimits
    torsional_friction: float = 0.0
    approach: np.ndarray = None
    candidates: int = 1

    @property
    def constrained(self):
        """Whether a limit is set or alternatives are asked for."""
        return self.limits.active or self.candidates > 1


@dataclass(frozen=True)
class Candidate:
    """
    One grasp found by a search, in the search's (centred) coordinates.

    Attributes
    ----------
    contacts : (k, d) float array
        Contact points.
    normals : (k, d) float array
        Unit push directions of the fingers (inward normals).
    size : float
        What the search ranks by: the chord length (two fingers) or the outer side s_o.
    extra : dict
        Search-specific fields (for example ``outer_side``, ``prism_axis``, ``frame``).

    """

    contacts: np.ndarray
    normals: np.ndarray
    size: float
    extra: dict


@dataclass(frozen=True)
class Solutions:
    """
    Ranked distinct feasible grasps, best first, or the reason there are none.

    Attributes
    ----------
    grasps : tuple of Candidate
        At most the k asked for; empty when no grasp meets the limits.
    reason : str or None
        With no grasp: names the binding limit and the nearest value that would be feasible.
    upper_bound : float or None
        Certified bound on the best feasible size, when the search gives one (else the best
        size itself, for exact searches).

    """

    grasps: tuple
    reason: Optional[str] = None
    upper_bound: Optional[float] = None


def separation_for(radius):
    """Return the distance, input units, that distinct candidates' contact sets differ by."""
    return REL_CANDIDATE_SEPARATION * float(radius)


def contact_distance(a, b):
    """
    Return the Hausdorff distance between contact sets *a* (k, d) and *b* (k, d).

    The largest distance from a contact of either set to the nearest contact of the other:
    it does not depend on the order of the fingers.
    """
    return float(_distances(np.asarray(a, dtype=np.float64)[None], b)[0])


def _distances(many, b):
    """Return the Hausdorff distances (m,) of contact sets *many* (m, k, d) to *b* (k, d)."""
    d = np.linalg.norm(many[:, :, None, :] - np.asarray(b, dtype=np.float64)[None, None],
                       axis=-1)
    return np.maximum(d.min(axis=2).max(axis=1), d.min(axis=1).max(axis=1))


def select_distinct(candidates, k, separation):
    """
    Return the first *k* of *candidates* (ranked, best first) that are distinct.

    Greedy in rank order: a candidate is kept when its contact set is at least *separation*
    (:func:`contact_distance`) from every candidate kept before it.  So the list is
    exactly "the best, then the best distinct from it, then ...".  Each kept candidate
    strikes out, in one vectorised pass, every later one too close to it.
    """
    candidates = list(candidates)
    if not candidates:
        return ()
    contacts = np.stack([np.asarray(c.contacts, dtype=np.float64) for c in candidates])
    alive = np.ones(len(candidates), dtype=bool)
    kept = []
    while len(kept) < k and alive.any():
        first = int(np.argmax(alive))
        kept.append(first)
        alive[first] = False
        rest = np.flatnonzero(alive)
        alive[rest[_distances(contacts[rest], contacts[first]) < separation]] = False
    return tuple(candidates[i] for i in kept)


def _length(value, name, allow_inf=True, default=None):
    """Return *value* as a float length >= 0, or raise with one line naming *name*."""
    if value is None:
        return default
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise InvalidParameterError(f'{name} must be a number >= 0, got {value!r}')
    value = float(value)
    if math.isnan(value) or value < 0.0 or (math.isinf(value) and not allow_inf):
        raise InvalidParameterError(f'{name} must be a finite number >= 0, got {value}')
    return value


def _vector(value, size, name, what=''):
    """Return *value* as a finite float array of *size* numbers, or raise."""
    try:
        arr = np.asarray(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        arr = None
    if arr is None or arr.size != size or not np.all(np.isfinite(arr)):
        shown = list(value) if isinstance(value, (tuple, list, np.ndarray)) else value
        raise InvalidParameterError(
            f'{name} must be {size} finite numbers{what}, got {shown!r}')
    return arr


def _plane(support_plane, clearance, dimension, radius):
    """Return (unit normal, offset - clearance) of the support plane, or (None, 0)."""
    try:
        empty = support_plane is None or len(np.atleast_1d(support_plane)) == 0
    except ValueError:          # a ragged list: _vector names it
        empty = False
    if empty:
        if clearance:
            raise InvalidParameterError('clearance needs a support_plane')
        return None, 0.0
    size = dimension + 1
    names = ', '.join('abc'[:dimension])
    coef = _vector(support_plane, size, 'support_plane',
                   f' [{names}, d] for a {dimension}-D shape')
    length = float(np.linalg.norm(coef[:dimension]))
    if length == 0.0:
        raise InvalidParameterError('support_plane has a zero-length normal')
    return coef[:dimension] / length, float(coef[dimension] / length - clearance)


def check_hand(dimension, fingers, radius=1.0, min_opening=None, max_opening=None,
               max_span=None, support_plane=None, clearance=0.0, torsional_friction=0.0,
               approach=None, candidates=1, criterion='circumscribed'):
    """
    Validate the hand options of one plan; return :class:`HandOptions`.

    *dimension* (2 or 3), *fingers* and *criterion* are the plan's; *radius* is the shape's
    size, input units (it scales the rounding slack).  ``None`` (or inf) for a limit means
    none.  The planner, the CLI, the node and the bag tool all validate through this.

    Raises
    ------
    InvalidParameterError
        A negative or non-finite length, ``min_opening > max_opening``, an opening limit with
        three fingers or a span limit with two, a support plane of the wrong size or with a
        zero normal, ``clearance`` without a plane, a zero ``approach``, or ``candidates``
        not an integer >= 1, or limits or candidates with criterion 'inscribed'.

    """
    low = _length(min_opening, 'min_opening', allow_inf=False, default=0.0)
    high = _length(max_opening, 'max_opening', default=math.inf)
    span = _length(max_span, 'max_span', default=math.inf)
    if low > high:
        raise InvalidParameterError(
            f'min_opening {low:g} is greater than max_opening {high:g}')
    if fingers == 3 and (low > 0.0 or high < math.inf):
        raise InvalidParameterError(
            'min_opening and max_opening limit two-finger grasps; use max_span for three')
    if fingers == 2 and span < math.inf:
        raise InvalidParameterError(
            'max_span limits three-finger grasps; use max_opening for two')
    if span == 0.0:
        raise InvalidParameterError('max_span must be > 0, got 0')
    clear = _length(clearance, 'clearance', allow_inf=False, default=0.0)
    normal, offset = _plane(support_plane, clear, dimension, radius)
    torsion = _length(torsional_friction, 'torsional_friction', allow_inf=False, default=0.0)
    direction = _vector((0.0, 0.0, -1.0) if approach is None else approach, 3, 'approach')
    norm = float(np.linalg.norm(direction))
    if norm == 0.0:
        raise InvalidParameterError('approach must be a non-zero direction')
    if isinstance(candidates, bool) or not isinstance(candidates, numbers.Integral) \
            or int(candidates) < 1:
        raise InvalidParameterError(f'candidates must be an integer >= 1, got {candidates!r}')
    slack = REL_LIMIT_ROUNDING * float(radius)
    limits = ContactLimits(low, high, span, normal, offset, slack)
    hand = HandOptions(limits, torsion, direction / norm, int(candidates))
    if criterion == 'inscribed' and hand.constrained:
        raise InvalidParameterError(
            "hand limits and candidates apply to criterion 'circumscribed' only")
    return hand
