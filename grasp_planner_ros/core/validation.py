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

"""Validation and coercion of public inputs; private helpers downstream assume valid data."""

import math
import numbers

import numpy as np

from .errors import InvalidParameterError, InvalidShapeError

__all__ = ['FINGER_COUNTS', 'MIN_FRICTION', 'NORMS', 'CRITERIA', 'MAX_NEIGHBOURS', 'check_fingers',
           'check_friction', 'check_neighbours', 'check_std_ratio',
           'check_norm', 'check_criterion', 'as_point_array']

#: Finger counts the planner solves: the maximum chord (2) and the triangle or prism (3).
FINGER_COUNTS = (2, 3)

#: Smallest Coulomb friction coefficient (frictionless contacts); there is no upper bound.
MIN_FRICTION = 0.0

#: Finger-force norms understood by the planner.
NORMS = ('l1', 'linf')

#: Optimality criteria: the paper's Criterion 1 (maximum chord, circumscribing triangle or
#: prism) and section 5.1's moments within the grip plane (maximum inscribed equilateral
#: triangle or prism, three fingers only).
CRITERIA = ('circumscribed', 'inscribed')


def check_fingers(fingers):
    """Return *fingers* as an int, or raise :class:`InvalidParameterError` unless 2 or 3."""
    counts = ' or '.join(str(k) for k in FINGER_COUNTS)
    if isinstance(fingers, bool) or not isinstance(fingers, numbers.Integral):
        raise InvalidParameterError(f'fingers must be the integer {counts}, got {fingers!r}')
    if int(fingers) not in FINGER_COUNTS:
        raise InvalidParameterError(f'fingers must be {counts}, got {int(fingers)}')
    return int(fingers)


def check_friction(friction):
    """Return mu as a float, or raise :class:`InvalidParameterError` unless finite and >= 0."""
    if isinstance(friction, bool) or not isinstance(friction, numbers.Real):
        raise InvalidParameterError(f'friction must be a number >= 0, got {friction!r}')
    mu = float(friction)
    if not math.isfinite(mu):
        raise InvalidParameterError(f'friction must be finite, got {mu}')
    if mu < MIN_FRICTION:
        raise InvalidParameterError(f'friction must be >= {MIN_FRICTION:g}, got {mu}')
    return mu


def check_norm(norm):
    """Return the norm name, or raise :class:`InvalidParameterError` unless 'l1' or 'linf'."""
    if not isinstance(norm, str) or norm.lower() not in NORMS:
        names = ', '.join(repr(n) for n in NORMS)
        raise InvalidParameterError(f'norm must be one of {names}, got {norm!r}')
    return norm.lower()


def check_criterion(criterion, fingers=3):
    """
    Return the criterion name, or raise :class:`InvalidParameterError`.

    Unknown names are refused, and 'inscribed' with two fingers: section 5.1's criterion
    is about the triangle of three contacts.
    """
    if not isinstance(criterion, str) or criterion.lower() not in CRITERIA:
        names = ', '.join(repr(c) for c in CRITERIA)
        raise InvalidParameterError(f'criterion must be one of {names}, got {criterion!r}')
    criterion = criterion.lower()
    if criterion == 'inscribed' and fingers == 2:
        raise InvalidParameterError(
            "criterion 'inscribed' needs fingers=3: it maximises the contact triangle")
    return criterion


#: Most neighbours the outlier filter scores a point by: beyond this the score is no longer
#: a local statistic, and the k-d tree query grows with it.
MAX_NEIGHBOURS = 1000


def check_neighbours(neighbours):
    """Return the outlier filter's neighbour count as an int, or raise if not 1..1000."""
    if isinstance(neighbours, bool) or not isinstance(neighbours, numbers.Integral):
        raise InvalidParameterError(f'neighbours must be an integer, got {neighbours!r}')
    if not 1 <= int(neighbours) <= MAX_NEIGHBOURS:
        raise InvalidParameterError(
            f'neighbours must be from 1 to {MAX_NEIGHBOURS}, got {int(neighbours)}')
    return int(neighbours)


def check_std_ratio(std_ratio):
    """Return the outlier filter's standard-deviation ratio, or raise if not finite > 0."""
    if isinstance(std_ratio, bool) or not isinstance(std_ratio, numbers.Real):
        raise InvalidParameterError(f'std_ratio must be a number, got {std_ratio!r}')
    ratio = float(std_ratio)
    if not (math.isfinite(ratio) and ratio > 0.0):
        raise InvalidParameterError(f'std_ratio must be finite and > 0, got {ratio}')
    return ratio


def as_point_array(points, dims=(2, 3), name='points'):
    """
    Coerce *points* to a C-contiguous (n, d) float64 array with d in *dims*, all finite.

    Raises
    ------
    InvalidShapeError
        If the array is not two-dimensional with a permitted column count, is empty, or holds
        NaN or infinite values.

    """
    try:
        arr = np.asarray(points, dtype=np.float64)   # no copy: callers never write to it
    except (TypeError, ValueError) as exc:
        raise InvalidShapeError(f'{name} must be numeric, could not convert: {exc}') from None
    if arr.ndim != 2 or arr.shape[1] not in dims:
        want = ' or '.join(f'(n, {d})' for d in dims)
        raise InvalidShapeError(f'{name} must be an array of shape {want}, got {arr.shape}')
    if arr.shape[0] == 0:
        raise InvalidShapeError(f'{name} is empty')
    # One pairwise sum is finite exactly when no NaN or infinity is present, unless huge
    # finite values overflow it; only then is the elementwise test needed.
    with np.errstate(over='ignore', invalid='ignore'):
        total = float(arr.sum())
    if not math.isfinite(total):
        bad = ~np.isfinite(arr)
        if bad.any():
            row = int(np.argwhere(bad)[0][0])
            raise InvalidShapeError(f'{name} has a NaN or infinite coordinate (row {row})')
    return np.ascontiguousarray(arr)
