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
Solid primitive files: a JSON or YAML object describing a :class:`~.primitives.Primitive`.

``{"type": "cylinder", "dimensions": [height, radius]}``; the type by name (any case) or
by shape_msgs' number 1..5, the dimensions in shape_msgs' order, and ``"polygon": [[x, y],
...]`` for a prism only (:func:`~.primitives.make_primitive` checks the values).
"""

import json
import numbers
import os

from .errors import first_line, GraspPlanningError, InvalidShapeError, ShapeLoadError
from .primitives import make_primitive

__all__ = ['PRIMITIVE_EXTENSIONS', 'load_primitive', 'primitive_from_dict']

#: File endings :func:`load_primitive` reads.
PRIMITIVE_EXTENSIONS = ('.json', '.yaml', '.yml')

_KEYS = ('type', 'dimensions', 'polygon')


def primitive_from_dict(data, source=None):
    """
    Return the :class:`Primitive` of a parsed JSON or YAML object.

    Parameters
    ----------
    data : dict
        ``{"type": "box" | ... | 1..5, "dimensions": [...], "polygon": [[x, y], ...]}``;
        the type name in any case, ``polygon`` for a prism only.
    source : str or None
        A file name that prefixes every error message.

    Raises
    ------
    InvalidShapeError
        Not an object, unknown or missing keys, and everything :func:`make_primitive`
        refuses.

    """
    try:
        return _from_dict(data)
    except GraspPlanningError as exc:
        if source is None:
            raise
        raise type(exc)(f'{source}: {exc}') from None


def _from_dict(data):
    if not isinstance(data, dict):
        raise InvalidShapeError('a primitive must be an object with "type" and "dimensions", '
                                f'got {type(data).__name__}')
    unknown = sorted(str(k) for k in data if k not in _KEYS)
    if unknown:
        raise InvalidShapeError(f'unknown primitive key(s) {", ".join(unknown)}; '
                                f'known: {", ".join(_KEYS)}')
    for key in _KEYS[:2]:
        if key not in data:
            raise InvalidShapeError(f'primitive has no "{key}"')
    dims = data['dimensions']
    if not isinstance(dims, (list, tuple)):
        raise InvalidShapeError(f'primitive "dimensions" must be a list of numbers, '
                                f'got {dims!r}')
    polygon = data.get('polygon')
    if polygon is not None:
        if not isinstance(polygon, (list, tuple)):
            raise InvalidShapeError('primitive "polygon" must be a list of [x, y] points')
        for row, point in enumerate(polygon):
            if (not isinstance(point, (list, tuple)) or len(point) != 2
                    or not all(isinstance(x, numbers.Real) and not isinstance(x, bool)
                               for x in point)):
                raise InvalidShapeError(f'primitive polygon point {row} is not [x, y]')
    return make_primitive(data['type'], dims, polygon)


def load_primitive(path):
    """
    Load a :class:`Primitive` from a ``.json``, ``.yaml`` or ``.yml`` file.

    The file holds one object as :func:`primitive_from_dict` reads it; YAML through
    PyYAML's ``safe_load``.

    Raises
    ------
    ShapeLoadError
        Another file ending, a missing or unreadable file, invalid JSON or YAML.
    InvalidShapeError
        A bad primitive (the message starts with the path).

    """
    if not isinstance(path, (str, os.PathLike)):
        raise ShapeLoadError(f'primitive file must be a path, got {path!r}')
    path = os.fspath(path)
    ext = os.path.splitext(path)[1].lower()
    if ext not in PRIMITIVE_EXTENSIONS:
        raise ShapeLoadError(f'{path}: a primitive file must end in '
                             f'{", ".join(PRIMITIVE_EXTENSIONS)}')
    if not os.path.isfile(path):
        what = 'is a directory, not a primitive file' if os.path.isdir(path) else 'no such file'
        raise ShapeLoadError(f'{what}: {path}')
    try:
        with open(path, 'r', encoding='utf-8') as handle:
            text = handle.read()
    except (OSError, UnicodeDecodeError) as exc:
        raise ShapeLoadError(f'cannot read {path}: {first_line(exc)}') from None
    data = _parse_json(text, path) if ext == '.json' else _parse_yaml(text, path)
    return primitive_from_dict(data, source=path)


def _parse_json(text, path):
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise ShapeLoadError(f'{path}: invalid JSON: {exc.msg} (line {exc.lineno})') from None


def _parse_yaml(text, path):
    import yaml   # only when a YAML file is read
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, 'problem_mark', None)
        where = f' (line {mark.line + 1})' if mark is not None else ''
        problem = getattr(exc, 'problem', None) or first_line(exc)
        raise ShapeLoadError(f'{path}: invalid YAML: {problem}{where}') from None
