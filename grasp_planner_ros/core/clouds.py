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
Point cloud files: PCL ``.pcd`` and point-only ``.ply``.

Readers return (n, 3) float64 arrays of the finite points, in the file's own frame and units
(a PCD ``VIEWPOINT`` is validated but not applied, as PCL's reader does).  Points with a NaN
or infinite coordinate (the holes of organized clouds) are dropped.  Errors about the file,
its header or its layout are :class:`ShapeLoadError`; a file that parses but holds no finite
point raises :class:`InvalidShapeError`.

Sensor clouds have flying pixels that set the hull: :mod:`.outliers` removes them.
"""

import math
import os
import struct

import numpy as np

from .errors import first_line, InvalidShapeError, ShapeLoadError

__all__ = ['lzf_decompress', 'ply_is_point_cloud', 'read_pcd', 'read_ply_points']

#: PCD header keys, in the order the format writes them.
_PCD_KEYS = ('VERSION', 'FIELDS', 'SIZE', 'TYPE', 'COUNT', 'WIDTH', 'HEIGHT', 'VIEWPOINT',
             'POINTS', 'DATA')
#: PCD DATA encodings understood here.
_PCD_ENCODINGS = ('ascii', 'binary', 'binary_compressed')
#: Byte sizes allowed per PCD TYPE letter (F float, I signed, U unsigned integer).
_PCD_SIZES = {'F': (4, 8), 'I': (1, 2, 4, 8), 'U': (1, 2, 4, 8)}
#: Longest PCD header line read before giving up, bytes (a line is a few dozen bytes).
_PCD_MAX_LINE = 1 << 16
#: Longest PLY header read when telling a point cloud from a mesh, bytes.
_PLY_MAX_HEADER = 1 << 16


def read_pcd(path):
    """
    Read the finite x, y, z of a PCL ``.pcd`` file (``DATA ascii``, ``binary``, compressed).

    Parameters
    ----------
    path : str or os.PathLike
        The file.  Header keys VERSION, FIELDS, SIZE, TYPE, COUNT, WIDTH, HEIGHT, VIEWPOINT,
        POINTS, DATA (FIELDS, SIZE, TYPE and DATA required; COUNT defaults to ones, POINTS
        to WIDTH x HEIGHT); ``#`` lines are comments.  Fields x, y and z must be TYPE F,
        SIZE 4 or 8, COUNT 1; other fields (rgb, intensity, normal_x, ``_`` padding, any
        COUNT) are skipped.  Binary data is little-endian, packed (no padding beyond the
        declared fields); ``binary_compressed`` is LZF over the fields stored one after the
        other, as PCL writes it.

    Returns
    -------
    (n, 3) float64 array, file units and frame
        The points whose three coordinates are finite, in file order.

    Raises
    ------
    ShapeLoadError
        Unreadable file, bad or inconsistent header, missing or non-float x, y or z,
        truncated or overlong data, corrupt compressed data.
    InvalidShapeError
        No point with three finite coordinates.

    """
    name = os.fspath(path)
    try:
        with open(name, 'rb') as stream:
            raw = stream.read()
    except OSError as exc:
        raise ShapeLoadError(f'cannot read {name}: {first_line(exc)}') from None
    header, start = _pcd_header(raw, name)
    layout = _pcd_layout(header, name)
    if header['DATA'] == 'ascii':
        xyz = _pcd_ascii(raw[start:], layout, name)
    elif header['DATA'] == 'binary':
        xyz = _pcd_binary(raw[start:], layout, name)
    else:
        xyz = _pcd_compressed(raw[start:], layout, name)
    return _finite_points(xyz, name)


def _finite_points(xyz, name):
    """Return the rows of (n, 3) *xyz* with three finite values, as contiguous float64."""
    xyz = np.asarray(xyz, dtype=np.float64)
    keep = np.isfinite(xyz).all(axis=1)
    if not keep.any():
        raise InvalidShapeError(f'{name}: no point with finite x, y and z '
                                f'({len(xyz)} points in the file)')
    return np.ascontiguousarray(xyz[keep])


def _pcd_header(raw, name):
    """Return ({key: value tokens or DATA encoding}, offset of the data) of a PCD file."""
    header, pos, lineno = {}, 0, 0
    while True:
        end = raw.find(b'\n', pos, pos + _PCD_MAX_LINE)
        if end < 0:
            raise ShapeLoadError(f'{name}: not a PCD file (no DATA line in its header)')
        lineno += 1
        try:
            line = raw[pos:end].decode('ascii').strip()
        except UnicodeDecodeError:
            raise ShapeLoadError(
                f'{name}: not a PCD file (header line {lineno} is not ASCII text)') from None
        pos = end + 1
        if not line or line.startswith('#'):
            continue
        key, *values = line.split()
        if key not in _PCD_KEYS:
            raise ShapeLoadError(f'{name}: header line {lineno}: unknown key {key!r} '
                                 f'(not a PCD file?)')
        if key in header:
            raise ShapeLoadError(f'{name}: header line {lineno}: {key} given twice')
        header[key] = values
        if key == 'DATA':
            return _pcd_check_keys(header, name), pos


def _pcd_check_keys(header, name):
    missing = [k for k in ('FIELDS', 'SIZE', 'TYPE') if k not in header]
    if missing:
        raise ShapeLoadError(f'{name}: PCD header has no {", ".join(missing)} line')
    data = header['DATA']
    if len(data) != 1 or data[0].lower() not in _PCD_ENCODINGS:
        got = ' '.join(data) or 'nothing'
        raise ShapeLoadError(f'{name}: DATA must be ascii, binary or binary_compressed, '
                             f'got {got!r}')
    header['DATA'] = data[0].lower()
    return header


def _pcd_ints(header, key, name, count=None, minimum=0):
    """Return the integer tokens of header *key* (all >= *minimum*), *count* of them."""
    values = header[key]
    if count is not None and len(values) != count:
        raise ShapeLoadError(f'{name}: {key} has {len(values)} values for {count} FIELDS')
    try:
        ints = [int(v) for v in values]
    except ValueError:
        raise ShapeLoadError(f'{name}: {key} must be integers, got {" ".join(values)!r}') \
            from None
    if any(v < minimum for v in ints):
        raise ShapeLoadError(f'{name}: {key} values must be >= {minimum}, '
                             f'got {" ".join(values)!r}')
    return ints


def _pcd_scalar(header, key, name):
    if len(header[key]) != 1:
        raise ShapeLoadError(f'{name}: {key} must be one integer, got {" ".join(header[key])!r}')
    return _pcd_ints(header, key, name)[0]


def _pcd_points(header, name):
    """Return POINTS, checked against WIDTH x HEIGHT (either may stand for the other)."""
    width = _pcd_scalar(header, 'WIDTH', name) if 'WIDTH' in header else None
    height = _pcd_scalar(header, 'HEIGHT', name) if 'HEIGHT' in header else None
    points = _pcd_scalar(header, 'POINTS', name) if 'POINTS' in header else None
    if width is None and height is None and points is None:
        raise ShapeLoadError(f'{name}: PCD header has neither POINTS nor WIDTH and HEIGHT')
    if points is None:
        if width is None or height is None:
            raise ShapeLoadError(f'{name}: PCD header without POINTS needs WIDTH and HEIGHT')
        return width * height
    if width is not None and width * (1 if height is None else height) != points:
        raise ShapeLoadError(f'{name}: WIDTH {width} x HEIGHT {height or 1} '
                             f'!= POINTS {points}')
    return points


def _pcd_viewpoint(header, name):
    if 'VIEWPOINT' not in header:
        return
    try:
        values = [float(v) for v in header['VIEWPOINT']]
    except ValueError:
        values = []
    if len(values) != 7 or not all(math.isfinite(v) for v in values):
        raise ShapeLoadError(f'{name}: VIEWPOINT must be 7 finite numbers (tx ty tz qw qx qy '
                             f'qz), got {" ".join(header["VIEWPOINT"])!r}')


def _pcd_layout(header, name):
    """
    Return the data layout of a parsed PCD header as a dict.

    Keys: ``points`` (int), ``point_size`` (bytes), ``values`` (numbers per ascii row),
    and for each of x, y, z a tuple (byte offset in a point, byte size, value index in an
    ascii row).  In compressed data, the plane of a field starts at its byte offset in a
    point times the point count.
    """
    fields = header['FIELDS']
    if not fields:
        raise ShapeLoadError(f'{name}: FIELDS is empty')
    sizes = _pcd_ints(header, 'SIZE', name, len(fields), 1)
    types = header['TYPE']
    if len(types) != len(fields):
        raise ShapeLoadError(f'{name}: TYPE has {len(types)} values for {len(fields)} FIELDS')
    counts = (_pcd_ints(header, 'COUNT', name, len(fields), 1) if 'COUNT' in header
              else [1] * len(fields))
    for field, kind, size in zip(fields, types, sizes):
        if kind not in _PCD_SIZES or size not in _PCD_SIZES[kind]:
            raise ShapeLoadError(f'{name}: field {field!r} has TYPE {kind} SIZE {size} '
                                 f'(allowed: F 4 or 8, I or U 1, 2, 4 or 8)')
    _pcd_viewpoint(header, name)
    layout = {'points': _pcd_points(header, name),
              'point_size': sum(s * c for s, c in zip(sizes, counts)),
              'values': sum(counts)}
    offsets = np.cumsum([0] + [s * c for s, c in zip(sizes, counts)])
    indices = np.cumsum([0] + counts)
    for axis in 'xyz':
        where = [i for i, field in enumerate(fields) if field == axis]
        if len(where) != 1:
            problem = 'has no' if not where else 'has more than one'
            raise ShapeLoadError(f'{name}: PCD FIELDS {problem} {axis!r} field '
                                 f'(FIELDS {" ".join(fields)})')
        i = where[0]
        if types[i] != 'F' or counts[i] != 1:
            raise ShapeLoadError(f'{name}: field {axis!r} must be TYPE F COUNT 1, got TYPE '
                                 f'{types[i]} COUNT {counts[i]}')
        layout[axis] = (int(offsets[i]), sizes[i], int(indices[i]))
    return layout


def _pcd_ascii(body, layout, name):
    """Return the (points, 3) x, y, z of ascii PCD data (one row of numbers per point)."""
    try:
        text = body.decode('ascii')
    except UnicodeDecodeError:
        raise ShapeLoadError(f'{name}: DATA ascii holds non-ASCII bytes') from None
    rows = [row for row in text.splitlines() if row.strip()]
    points, width = layout['points'], layout['values']
    if len(rows) != points:
        raise ShapeLoadError(f'{name}: DATA ascii has {len(rows)} rows, POINTS says {points}')
    try:
        values = np.array(' '.join(rows).split(), dtype=np.float64)
    except ValueError:
        raise ShapeLoadError(f'{name}: {_ascii_problem(rows, width)}') from None
    if values.size != points * width:
        raise ShapeLoadError(f'{name}: {_ascii_problem(rows, width)}')
    table = values.reshape(points, width)
    return table[:, [layout[axis][2] for axis in 'xyz']]


def _ascii_problem(rows, width):
    """Describe the first ascii data row that is not *width* numbers."""
    for number, row in enumerate(rows, start=1):
        tokens = row.split()
        if len(tokens) != width:
            return f'data row {number} has {len(tokens)} values, FIELDS and COUNT say {width}'
        for token in tokens:
            try:
                float(token)
            except ValueError:
                return f'data row {number}: {token!r} is not a number'
    return 'DATA ascii does not parse'


def _xyz_dtype(layout, itemsize):
    """Return the structured little-endian dtype of x, y, z in one point of *itemsize*."""
    names = list('xyz')
    formats = [f'<f{layout[axis][1]}' for axis in names]
    offsets = [layout[axis][0] for axis in names]
    return np.dtype({'names': names, 'formats': formats, 'offsets': offsets,
                     'itemsize': itemsize})


def _pcd_binary(body, layout, name):
    """Return the (points, 3) x, y, z of packed little-endian binary PCD data."""
    points, size = layout['points'], layout['point_size']
    if len(body) != points * size:
        what = 'truncated' if len(body) < points * size else 'too long'
        raise ShapeLoadError(f'{name}: DATA binary {what}: {len(body)} bytes, POINTS {points} '
                             f'x {size} bytes per point = {points * size}')
    rec = np.frombuffer(body, dtype=_xyz_dtype(layout, size), count=points)
    return np.column_stack([rec['x'], rec['y'], rec['z']])


def _pcd_compressed(body, layout, name):
    """Return the (points, 3) x, y, z of ``binary_compressed`` PCD data (LZF, by field)."""
    head = struct.Struct('<II')
    if len(body) < head.size:
        raise ShapeLoadError(f'{name}: DATA binary_compressed truncated: no size words')
    packed, unpacked = head.unpack_from(body)
    points, size = layout['points'], layout['point_size']
    if unpacked != points * size:
        raise ShapeLoadError(f'{name}: DATA binary_compressed holds {unpacked} bytes, POINTS '
                             f'{points} x {size} bytes per point = {points * size}')
    if len(body) - head.size != packed:
        what = 'truncated' if len(body) - head.size < packed else 'too long'
        raise ShapeLoadError(f'{name}: DATA binary_compressed {what}: '
                             f'{len(body) - head.size} bytes after the size words, '
                             f'{packed} declared')
    try:
        data = lzf_decompress(body[head.size:], unpacked)
    except ValueError as exc:
        raise ShapeLoadError(f'{name}: DATA binary_compressed is corrupt: {exc}') from None
    columns = []
    for axis in 'xyz':
        offset, width, _ = layout[axis]
        columns.append(np.frombuffer(data, dtype=f'<f{width}', count=points,
                                     offset=offset * points))
    return np.column_stack(columns)


def lzf_decompress(data, size):
    """
    Decompress LZF *data* (liblzf's format, as PCL writes it) to exactly *size* bytes.

    Pure Python, one loop step per literal run or back reference (a few MB per second).

    Parameters
    ----------
    data : bytes-like
        The compressed stream.
    size : int
        The uncompressed length, bytes.

    Returns
    -------
    bytes
        The *size* bytes.

    Raises
    ------
    ValueError
        A run or reference past either end, or an output of another length.

    """
    src = memoryview(bytes(data))
    out = bytearray()
    pos, end = 0, len(src)
    while pos < end:
        ctrl = src[pos]
        pos += 1
        if ctrl < 32:                          # literal run of ctrl + 1 bytes
            run = ctrl + 1
            if pos + run > end:
                raise ValueError(f'literal run of {run} bytes past the end of the input')
            out += src[pos:pos + run]
            pos += run
        else:                                  # back reference
            length = ctrl >> 5
            if length == 7:
                if pos >= end:
                    raise ValueError('back reference cut short by the end of the input')
                length += src[pos]
                pos += 1
            if pos >= end:
                raise ValueError('back reference cut short by the end of the input')
            distance = ((ctrl & 0x1f) << 8) + src[pos] + 1
            pos += 1
            length += 2
            _copy_back(out, distance, length)
        if len(out) > size:
            raise ValueError(f'output exceeds the declared {size} bytes')
    if len(out) != size:
        raise ValueError(f'output has {len(out)} bytes, {size} declared')
    return bytes(out)


def _copy_back(out, distance, length):
    """Append *length* bytes copied from *distance* back in *out* (may overlap itself)."""
    start = len(out) - distance
    if start < 0:
        raise ValueError(f'back reference {distance} bytes before the start of the output')
    if distance >= length:
        out += out[start:start + length]
    else:                                      # overlapping: the last *distance* bytes repeat
        pattern = out[start:]
        out += (pattern * (length // distance + 1))[:length]


def ply_is_point_cloud(path):
    """
    Return whether the ``.ply`` file *path* declares vertices and no faces (its header).

    Only the ASCII header is read: a point cloud has an ``element vertex`` of a positive
    count and no ``element face`` (or ``tristrips``) of a positive count.  A file whose header
    does not parse returns False (the mesh loader then reports the problem).
    """
    try:
        with open(os.fspath(path), 'rb') as stream:
            head = stream.read(_PLY_MAX_HEADER)
    except OSError:
        return False
    if not head.startswith(b'ply'):
        return False
    end = head.find(b'end_header')
    if end < 0:
        return False
    counts = {}
    for line in head[:end].decode('ascii', errors='replace').splitlines():
        tokens = line.split()
        if len(tokens) == 3 and tokens[0] == 'element':
            try:
                counts[tokens[1]] = int(tokens[2])
            except ValueError:
                return False
    faces = counts.get('face', 0) + counts.get('tristrips', 0)
    return counts.get('vertex', 0) > 0 and faces == 0


def read_ply_points(path):
    """
    Read the finite vertices of a point-cloud ``.ply`` (vertices, no faces) with trimesh.

    Parameters
    ----------
    path : str or os.PathLike
        An ascii or binary PLY whose header declares vertices and no faces.

    Returns
    -------
    (n, 3) float64 array, file units and frame
        The vertices with three finite coordinates, in file order.

    Raises
    ------
    ShapeLoadError
        Unreadable or unparsable file, or a file with faces (a mesh: load it as one).
    InvalidShapeError
        No vertex with three finite coordinates.

    """
    name = os.fspath(path)
    if not os.path.isfile(name):
        raise ShapeLoadError(f'no such file: {name}')
    if not ply_is_point_cloud(name):
        raise ShapeLoadError(f'{name}: not a PLY point cloud (no vertices, or it has faces)')
    import trimesh
    try:
        loaded = trimesh.load(name, file_type='ply', process=False)
    except Exception as exc:  # noqa: B902 - trimesh raises many unrelated types on bad files
        raise ShapeLoadError(f'cannot load point cloud {name}: {first_line(exc)}') from None
    vertices = getattr(loaded, 'vertices', None)
    faces = getattr(loaded, 'faces', None)
    if vertices is None or len(vertices) == 0 or (faces is not None and len(faces)):
        raise ShapeLoadError(f'cannot load point cloud {name}: no vertices read')
    return _finite_points(np.asarray(vertices, dtype=np.float64).reshape(-1, 3), name)
