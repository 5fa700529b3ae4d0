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
A plan setting: the options of one ``plan_grasp`` call, validated and written canonically.

A setting is a dict of every option of ``plan`` (:data:`OPTIONS`, defaults filled in).
Checked, it is canonical: lengths are floats (None for no limit, whether given as None or
+inf), vectors flat lists of floats (None for none), counts ints.  Its canonical text
(:func:`setting_key`: JSON, sorted keys, floats as ``repr``) names it in the table's
``setting`` column, so that (content hash, setting) identifies a row across runs.
"""

import json
import math

import numpy as np

from ..core.errors import InvalidParameterError
from ..core.hand import check_hand
from ..core.validation import check_criterion, check_fingers, check_friction, check_norm

__all__ = ['DEFAULTS', 'OPTIONS', 'VECTOR_OPTIONS', 'check_setting', 'parse_option',
           'setting_key']

#: Every plan option and its default, as :func:`~grasp_planner_ros.core.planner.plan_grasp`.
DEFAULTS = {
    'fingers': 3, 'friction': 0.5, 'norm': 'l1', 'criterion': 'circumscribed',
    'min_opening': None, 'max_opening': None, 'max_span': None, 'support_plane': None,
    'clearance': 0.0, 'torsional_friction': 0.0, 'approach': None, 'candidates': 1,
}
OPTIONS = tuple(DEFAULTS)
#: Options that are lists of numbers; in a CSV manifest, numbers split by spaces.
VECTOR_OPTIONS = ('support_plane', 'approach')
_INTEGERS = ('fingers', 'candidates')
#: The approach a parallel jaw prefers when none is given (the planner's default).
DEFAULT_APPROACH = (0.0, 0.0, -1.0)
#: Limits where None and +inf both mean none.
_LENGTHS = ('min_opening', 'max_opening', 'max_span')
_WORDS = ('norm', 'criterion')


def check_setting(setting):
    """
    Validate a setting with the planner's own checks; return it with every option filled.

    The checks that need the shape (a support plane's size against the shape's dimension)
    are left to the plan: an object that fails them gets an error row.

    Raises
    ------
    InvalidParameterError
        An unknown option, or a value the planner refuses.

    """
    unknown = sorted(set(setting) - set(OPTIONS))
    if unknown:
        raise InvalidParameterError(f'unknown plan option {unknown[0]!r}; known: '
                                    f'{", ".join(OPTIONS)}')
    full = dict(DEFAULTS, **setting)
    fingers = check_fingers(full['fingers'])
    full['friction'] = check_friction(full['friction'])
    full['norm'] = check_norm(full['norm'])
    full['criterion'] = check_criterion(full['criterion'], fingers)
    hand = {k: full[k] for k in OPTIONS[4:]}
    options = check_hand(_plane_dimension(full['support_plane']), fingers,
                         criterion=full['criterion'], **hand)
    full.update({k: _flat(full[k]) for k in VECTOR_OPTIONS}, fingers=fingers,
                candidates=options.candidates)
    if full['approach'] is not None and tuple(options.approach) == DEFAULT_APPROACH:
        full['approach'] = None
    for name in _LENGTHS:
        value = full[name]
        full[name] = None if value is None or value == math.inf else float(value)
    for name in ('clearance', 'torsional_friction'):
        full[name] = float(full[name] or 0.0)
    return full


def _plane_dimension(plane):
    """Return the dimension a support plane's size implies: 2 for 3 numbers, else 3."""
    try:
        return 2 if plane is not None and np.size(plane) == 3 else 3
    except ValueError:          # a ragged list: check_hand names it
        return 3


def _flat(value):
    """Return a vector option as a flat list of floats (None for none or an empty list)."""
    if value is None:
        return None
    flat = [float(v) for v in np.asarray(value, dtype=np.float64).reshape(-1)]
    return flat or None


def setting_key(setting):
    """Return the canonical text of a checked setting (the table's ``setting`` column)."""
    return json.dumps(setting, sort_keys=True, separators=(',', ':'), allow_nan=False)


def parse_option(name, text):
    """
    Parse option *name* from the text of a command-line value or a CSV manifest cell.

    Raises
    ------
    InvalidParameterError
        Unknown option, or text that is not a number (an integer, a list of numbers).

    """
    if name not in DEFAULTS:
        raise InvalidParameterError(f'unknown plan option {name!r}')
    text = text.strip()
    if text.lower() in ('none', 'null'):
        return None
    if name in _WORDS:
        return text
    try:
        if name in VECTOR_OPTIONS:
            return [float(v) for v in text.replace(',', ' ').split()]
        if name in _INTEGERS:
            return int(text)
        value = float(text)
    except ValueError:
        kind = ('numbers' if name in VECTOR_OPTIONS
                else 'an integer' if name in _INTEGERS else 'a number')
        raise InvalidParameterError(f'{name} must be {kind}, got {text!r}') from None
    return value
