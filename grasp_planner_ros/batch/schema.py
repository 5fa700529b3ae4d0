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
The batch table's schema: one row per object and plan setting (documented in docs/batch.md).

:data:`COLUMNS` is the schema, in order: ``(name, kind)`` with ``kind`` one of ``str``,
``int``, ``float``, ``bool``, ``point`` (3 floats), ``quat`` (4 floats), ``points`` (3
points), and ``grasps`` (a list of grasp structs, the ranked candidates).  Points are in
the object's frame and units; a planar object's points have a null z, a two-finger grasp's
third contact and normal are null.  Every column but the identity ones may be null.

:func:`flatten` turns the plan's JSON (:meth:`GraspResult.to_dict`) into a row; the same
flattening gives a candidate's struct.  :data:`SCHEMA_VERSION` changes with any change of
the columns, and a table of another version is refused rather than mixed.
"""

__all__ = ['COLUMNS', 'GRASP_COLUMNS', 'PLAN_KEYS', 'SCHEMA_NAME', 'SCHEMA_VERSION',
           'SETTING_COLUMNS', 'STATUSES', 'TIMING_COLUMNS', 'empty_row', 'error_columns',
           'flatten']

SCHEMA_NAME = 'grasp_planner_ros.batch'
SCHEMA_VERSION = 1
#: Row status: a feasible plan, a plan with no feasible grasp under the limits, an error.
STATUSES = ('ok', 'infeasible', 'error')

#: The columns of one grasp: the top-level row's and each candidate's.
GRASP_COLUMNS = (
    ('contacts', 'points'), ('normals', 'points'), ('grip_center', 'point'),
    ('category', 'str'), ('chord_length', 'float'), ('outer_side', 'float'),
    ('inner_side', 'float'), ('inscribed_side', 'float'), ('q1', 'float'), ('q2', 'float'),
    ('q_inplane', 'float'), ('min_altitude', 'float'), ('force_closure', 'bool'),
    ('prism_axis', 'point'), ('opening', 'float'), ('pose_position', 'point'),
    ('pose_orientation', 'quat'), ('upper_bound', 'float'), ('certified', 'bool'),
    ('q1_category_guaranteed', 'bool'), ('q_torsion', 'float'),
    ('force_closure_point', 'bool'),
)

#: Every column of the table, in order.
COLUMNS = (
    ('path', 'str'), ('content_hash', 'str'), ('setting', 'str'), ('vertex_count', 'int'),
    ('status', 'str'), ('error', 'str'), ('elapsed_ms', 'float'),
    ('dimension', 'int'), ('fingers', 'int'), ('friction', 'float'), ('norm', 'str'),
    ('criterion', 'str'), ('feasible', 'bool'), ('reason', 'str'),
    ('hull_vertices', 'int'), ('plan_ms', 'float'),
) + GRASP_COLUMNS + (('candidates', 'grasps'),)

#: Columns that measure time, the only ones that differ between two runs of one row.
TIMING_COLUMNS = ('elapsed_ms', 'plan_ms')

#: Keys of the plan's JSON and the column each goes to (``grasp_pose`` goes to two).
PLAN_KEYS = {name: name for name, _ in COLUMNS if name not in (
    'path', 'content_hash', 'setting', 'vertex_count', 'status', 'error', 'plan_ms',
    'pose_position', 'pose_orientation')}
PLAN_KEYS.update({'elapsed_ms': 'plan_ms', 'grasp_pose': None})
_GRASP_NAMES = tuple(name for name, _ in GRASP_COLUMNS)


#: Plan options that are also columns of every row, error rows included.
SETTING_COLUMNS = ('fingers', 'friction', 'norm', 'criterion')


def error_columns(setting, message, elapsed_ms=None):
    """Return the columns of an error row for *setting*."""
    row = {name: setting[name] for name in SETTING_COLUMNS}
    row.update(status='error', error=message, elapsed_ms=elapsed_ms)
    return row


def empty_row():
    """Return a row with every column null."""
    return dict.fromkeys(name for name, _ in COLUMNS)


def _points(values):
    """Pad a list of 2- or 3-vectors to 3 points of 3 coordinates (nulls)."""
    padded = [_point(v) for v in values]
    return padded + [None] * (3 - len(padded))


def _point(value):
    return None if value is None else [float(x) for x in value] + [None] * (3 - len(value))


def flatten(plan):
    """
    Return the columns of a plan's JSON: the row's plan fields (without the identity ones).

    Raises
    ------
    KeyError
        A key of the plan's JSON that the schema does not know (the schema is stale).

    """
    out = {}
    for key, value in plan.items():
        column = PLAN_KEYS[key]
        if key == 'grasp_pose':
            out['pose_position'] = _point(value['position'])
            out['pose_orientation'] = [float(x) for x in value['orientation']]
        elif key in ('contacts', 'normals'):
            out[column] = _points(value)
        elif key in ('grip_center', 'prism_axis'):
            out[column] = _point(value)
        elif key == 'candidates':
            out[column] = [_grasp(flatten(c)) for c in value]
        else:
            out[column] = value
    return out


def _grasp(columns):
    """Return a candidate's struct: the grasp columns of its flattened JSON."""
    return {name: columns.get(name) for name in _GRASP_NAMES}
