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

"""The batch table's Arrow schema (:data:`~.schema.COLUMNS` in pyarrow's types)."""

import functools

import pyarrow as pa

from .schema import COLUMNS, GRASP_COLUMNS, SCHEMA_NAME, SCHEMA_VERSION

__all__ = ['arrow_schema']


def _type(kind):
    if kind == 'grasps':
        return pa.list_(pa.struct([(n, _type(k)) for n, k in GRASP_COLUMNS]))
    point = pa.list_(pa.float64(), 3)
    return {
        'str': pa.string(), 'int': pa.int64(), 'float': pa.float64(), 'bool': pa.bool_(),
        'point': point, 'quat': pa.list_(pa.float64(), 4), 'points': pa.list_(point, 3),
    }[kind]


@functools.lru_cache(maxsize=1)
def arrow_schema():
    """Return the table's ``pyarrow.Schema``, the schema's name and version in its metadata."""
    return pa.schema([(name, _type(kind)) for name, kind in COLUMNS],
                     metadata={'schema': SCHEMA_NAME, 'version': str(SCHEMA_VERSION)})
