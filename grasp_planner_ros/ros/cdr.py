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
Serialized (CDR) shape messages to numpy arrays, without rclpy's per-element conversion.

A ``raw=True`` subscription hands over, and a rosbag2 stores, the message as CDR bytes.
rclpy's ``deserialize_message`` turns them into one Python object per point (rclpy issue
836); the parsers here read the same bytes through :func:`numpy.frombuffer` views instead,
with no Python loop over points or triangles.  Every count and length is checked against
the bytes that remain *before* anything is sliced or allocated, so a corrupt or hostile
buffer costs at most memory in proportion to its own size.  Every failure raises
:class:`~grasp_planner_ros.core.errors.MalformedMessageError` with one line that names the
message type, the field and the problem.

Wire format: CDR as Fast DDS writes it (XCDR1, plain).

- Bytes 0-1 are the encapsulation: ``00 01`` little-endian CDR, ``00 00`` big-endian CDR
  (rclpy never writes it, other DDS vendors may).  Anything else (``00 02``/``00 03``
  parameter lists, ``00 06``/``00 07`` XCDR2, ...) is rejected.  Bytes 2-3 (options) are
  ignored.
- Alignment is counted from byte 4, the start of the body.  A primitive aligns to its own
  size: int32, uint32, float32 to 4; float64 to 8; uint8 and bool to 1.  Pad bytes are
  skipped unread (Fast CDR leaves them uninitialised).
- ``T[]`` (sequence): a 4-aligned uint32 count, then the elements; an empty sequence adds
  no padding for its elements.  ``T[3]`` (fixed array): the elements, no count.
- ``string``: a 4-aligned uint32 length *including* the terminating NUL, then the bytes.
  They must be UTF-8 and end in NUL; a length of 0 reads as ``''``, as Fast CDR reads it.
- ``bool``: one byte, 0 or 1; any other value is rejected, as Fast CDR rejects it.
- Trailing bytes after the last field are accepted and ignored: Fast DDS pads a payload to
  a multiple of 4, other writers and bag tools may pad further, and Fast CDR's own
  deserializer ignores them too.  Only a *short* buffer is an error.

Layouts (offsets in the body; ``@k``: aligned to k)::

    std_msgs/Header
        int32    stamp.sec                          @4
        uint32   stamp.nanosec                      @4
        uint32   frame_id length n (with the NUL)   @4
        uint8[n] frame_id bytes, NUL-terminated

    shape_msgs/Mesh                                 (triangles come first)
        uint32   triangles count m                  @4
        uint32   triangles[i].vertex_indices[3]     @4, 12 bytes each, no count
        uint32   vertices count n                   @4
        float64  vertices[i].x, .y, .z              @8 (when n > 0), 24 bytes each

    geometry_msgs/PolygonStamped
        Header   header                             (as above)
        uint32   polygon.points count n             @4
        float32  polygon.points[i].x, .y, .z        @4, 12 bytes each

    sensor_msgs/PointCloud2
        Header   header                             (as above)
        uint32   height, width                      @4
        uint32   fields count f                     @4
        per field (at least 16 bytes each):
            string  name                            @4
            uint32  offset                          @4
            uint8   datatype                        @1
            uint32  count                           @4
        bool     is_bigendian                       @1
        uint32   point_step, row_step               @4
        uint32   data count d                       @4
        uint8[d] data
        bool     is_dense                           @1

``is_bigendian`` of a PointCloud2 is the byte order of the point data and is independent of
the CDR encapsulation's byte order; both are honoured.
"""

from dataclasses import dataclass
from functools import lru_cache
import struct
from types import MappingProxyType

from builtin_interfaces.msg import Time
import numpy as np
from std_msgs.msg import Header

from ..core.errors import MalformedMessageError

__all__ = [
    'MESH_TYPE',
    'POLYGON_TYPE',
    'CLOUD_TYPE',
    'Cloud',
    'parse_mesh',
    'parse_polygon',
    'parse_cloud',
    'cloud_points',
    'parse_shape',
    'PARSERS',
]

#: ROS 2 type names of the messages parsed here.
MESH_TYPE = 'shape_msgs/msg/Mesh'
POLYGON_TYPE = 'geometry_msgs/msg/PolygonStamped'
CLOUD_TYPE = 'sensor_msgs/msg/PointCloud2'
#: Inputs deserialized by rclpy rather than parsed here (small, or a list of points):
#: :func:`~grasp_planner_ros.ros.conversions.plan_from_bytes` handles them.
PRIMITIVE_TYPE = 'shape_msgs/msg/SolidPrimitive'
MARKER_TYPE = 'visualization_msgs/msg/Marker'
#: Input types without a header: the node and the bag tool stamp them on receipt (or at the
#: log time), in ``mesh_frame_id``.
HEADERLESS_TYPES = (MESH_TYPE, PRIMITIVE_TYPE)

_ENCAPSULATIONS = {b'\x00\x01': '<', b'\x00\x00': '>'}
_DATATYPES = {1: 'INT8', 2: 'UINT8', 3: 'INT16', 4: 'UINT16', 5: 'INT32', 6: 'UINT32',
              7: 'FLOAT32', 8: 'FLOAT64'}
_FLOAT_CODES = {7: 'f4', 8: 'f8'}
#: Fewest bytes a PointField takes: empty name (length 0), offset, datatype + pad, count.
_FIELD_MIN_BYTES = 16


@lru_cache(maxsize=None)
def _codec(fmt):
    return struct.Struct(fmt)


def _bytes_view(data, msg):
    """Return *data* as a flat memoryview of bytes, or raise for anything not bytes-like."""
    try:
        return memoryview(data).cast('B')
    except (TypeError, ValueError) as exc:
        raise MalformedMessageError(
            f'{msg}: data is not bytes-like ({type(data).__name__}: {exc})') from None


class _Reader:
    """A cursor over CDR bytes whose reads align, then check the bytes that remain."""

    __slots__ = ('msg', 'buf', 'end', 'pos', 'order')

    def __init__(self, data, msg):
        self.msg = msg
        self.buf = _bytes_view(data, msg)
        self.end = len(self.buf)
        if self.end < 4:
            self.fail(f'{self.end} bytes, fewer than the 4 of the CDR encapsulation header')
        kind = bytes(self.buf[:2])
        if kind not in _ENCAPSULATIONS:
            self.fail(f'unsupported CDR encapsulation {kind.hex(" ")}')
        self.order = _ENCAPSULATIONS[kind]
        self.pos = 4

    def fail(self, problem):
        raise MalformedMessageError(f'{self.msg}: {problem}')

    def align(self, size):
        self.pos += -(self.pos - 4) % size

    def record(self, fmt, field, alignment=4):
        """
        Read the primitives that struct format *fmt* (standard sizes, ``x`` for pad) packs.

        *fmt* must lay them out as CDR does from an *alignment*-aligned start, e.g.
        ``'iI'`` (a Time) or ``'IB3xI'`` (uint32, uint8, then a 4-aligned uint32).
        """
        codec = _codec(self.order + fmt)
        self.align(alignment)
        if self.pos + codec.size > self.end:
            self.fail(f'truncated in {field}')
        values = codec.unpack_from(self.buf, self.pos)
        self.pos += codec.size
        return values

    def uint32(self, field):
        return self.record('I', field)[0]

    def boolean(self, field):
        (value,) = self.record('B', field, 1)
        if value > 1:
            self.fail(f'{field} is {value}, not 0 or 1')
        return bool(value)

    def array(self, code, count, field):
        """Return a 1-D view of *count* numpy *code* (``'f8'``...) elements, checked first."""
        dtype = np.dtype(self.order + code)
        if count == 0:
            return np.empty(0, dtype)
        self.align(dtype.itemsize)
        need, remain = count * dtype.itemsize, max(self.end - self.pos, 0)
        if need > remain:
            self.fail(f'{field} needs {need} bytes, only {remain} remain')
        view = np.frombuffer(self.buf, dtype, count, self.pos)
        self.pos += need
        return view

    def sequence(self, code, field, width=1):
        """Read a sequence of *width*-element records; return its flat view."""
        count = self.uint32(f'{field} count')
        return self.array(code, count * width, f'{field} count {count}')

    def string(self, field):
        length = self.uint32(f'{field} length')
        remain = self.end - self.pos
        if length > remain:
            self.fail(f'{field} length {length} needs {length} bytes, only {remain} remain')
        raw = self.buf[self.pos:self.pos + length]
        self.pos += length
        if length == 0:
            return ''
        if raw[-1] != 0:
            self.fail(f'{field} is not NUL-terminated')
        try:
            return str(raw[:-1], 'utf-8')
        except UnicodeDecodeError as exc:
            self.fail(f'{field} is not UTF-8 ({exc.reason} at byte {exc.start})')


def _header(reader):
    sec, nanosec = reader.record('iI', 'header.stamp')
    frame_id = reader.string('header.frame_id')
    return Header(stamp=Time(sec=sec, nanosec=nanosec), frame_id=frame_id)


def parse_mesh(data):
    """
    Parse a serialized ``shape_msgs/msg/Mesh``.

    Parameters
    ----------
    data : bytes-like
        The CDR bytes, encapsulation header included (a ``raw=True`` callback's argument, a
        rosbag2 record's data).

    Returns
    -------
    vertices : numpy.ndarray
        (n, 3) float64, C-contiguous, a writable copy: the vertices in the mesh's frame (the
        message has none; the planner's input frame), in metres.
    triangles : numpy.ndarray
        (m, 3) int64, the ``vertex_indices`` of each triangle, as sent: they are not checked
        against n here (the planner's input validation does that).

    Raises
    ------
    MalformedMessageError
        If *data* is not bytes-like, has an unsupported encapsulation, is truncated, or a
        count needs more bytes than remain.

    """
    reader = _Reader(data, 'Mesh')
    triangles = reader.sequence('u4', 'triangles', 3)
    vertices = reader.sequence('f8', 'vertices', 3)
    return (vertices.reshape(-1, 3).astype(np.float64),
            triangles.reshape(-1, 3).astype(np.int64))


def parse_polygon(data):
    """
    Parse a serialized ``geometry_msgs/msg/PolygonStamped``.

    Parameters
    ----------
    data : bytes-like
        The CDR bytes, encapsulation header included.

    Returns
    -------
    header : std_msgs.msg.Header
        The message's stamp and frame_id.
    points : numpy.ndarray
        (n, 3) float64, a writable copy: the vertices in ``header.frame_id``, in metres;
        exactly the message's float32 values.

    Raises
    ------
    MalformedMessageError
        If *data* is not bytes-like, has an unsupported encapsulation, is truncated, a count
        or length needs more bytes than remain, or frame_id is not NUL-terminated UTF-8.

    """
    reader = _Reader(data, 'PolygonStamped')
    header = _header(reader)
    points = reader.sequence('f4', 'polygon.points', 3)
    return header, points.reshape(-1, 3).astype(np.float64)


@dataclass(frozen=True, eq=False)
class Cloud:
    """
    A parsed ``sensor_msgs/msg/PointCloud2``; :func:`cloud_points` reads its x, y, z.

    Attributes
    ----------
    header : std_msgs.msg.Header
        Stamp and frame_id; the points are in ``header.frame_id``.
    height, width : int
        Rows and points per row (height 1: unorganized).
    fields : tuple of tuple
        One ``(name, offset, datatype, count)`` per PointField, as sent (str, int, int, int).
    is_bigendian : bool
        Byte order of the point data (independent of the CDR encapsulation's).
    point_step, row_step : int
        Bytes per point and per row of ``data``.
    data : numpy.ndarray
        1-D read-only uint8 view of the message's data bytes (no copy; it keeps the
        serialized buffer alive).
    is_dense : bool
        The message's promise that no point is invalid.

    """

    header: Header
    height: int
    width: int
    fields: tuple
    is_bigendian: bool
    point_step: int
    row_step: int
    data: np.ndarray
    is_dense: bool


def _point_field(reader, where):
    name = reader.string(f'{where}.name')
    return (name,) + reader.record('IB3xI', f'{where}.offset, datatype, count')


def _point_fields(reader):
    count = reader.uint32('fields count')
    need, remain = count * _FIELD_MIN_BYTES, reader.end - reader.pos
    if need > remain:
        reader.fail(f'fields count {count} needs at least {need} bytes, only {remain} remain')
    return tuple(_point_field(reader, f'fields[{i}]') for i in range(count))


def parse_cloud(data):
    """
    Parse a serialized ``sensor_msgs/msg/PointCloud2`` without copying its point data.

    Only the wire format is checked here; whether the layout (fields, steps, data size)
    makes sense is checked by :func:`cloud_points`.

    Parameters
    ----------
    data : bytes-like
        The CDR bytes, encapsulation header included.

    Returns
    -------
    Cloud
        The message's fields; ``data`` is a read-only view into *data*.

    Raises
    ------
    MalformedMessageError
        If *data* is not bytes-like, has an unsupported encapsulation, is truncated, a count
        or length needs more bytes than remain, a string is not NUL-terminated UTF-8, or a
        bool is neither 0 nor 1.

    """
    reader = _Reader(data, 'PointCloud2')
    header = _header(reader)
    height, width = reader.record('II', 'height, width')
    fields = _point_fields(reader)
    is_bigendian = reader.boolean('is_bigendian')
    point_step, row_step = reader.record('II', 'point_step, row_step')
    raw = reader.sequence('u1', 'data')
    raw.flags.writeable = False
    return Cloud(header, height, width, fields, is_bigendian, point_step, row_step, raw,
                 reader.boolean('is_dense'))


def _fail(problem):
    raise MalformedMessageError(f'PointCloud2: {problem}')


def _axis(cloud, name):
    """Return ``(offset, dtype)`` of field *name*, checked to be a float within a point."""
    found = [f for f in cloud.fields if f[0] == name]
    if len(found) != 1:
        names = ', '.join(repr(f[0]) for f in cloud.fields[:12])
        _fail(f'missing field {name} (fields: {names or "none"})' if not found else
              f'field {name} appears {len(found)} times')
    _, offset, datatype, count = found[0]
    if datatype not in _FLOAT_CODES:
        _fail(f'unsupported datatype for {name}: {_DATATYPES.get(datatype, "unknown")} '
              f'({datatype}); FLOAT32 (7) or FLOAT64 (8) needed')
    dtype = np.dtype(('>' if cloud.is_bigendian else '<') + _FLOAT_CODES[datatype])
    end = offset + dtype.itemsize * max(count, 1)
    if end > cloud.point_step:
        _fail(f'field {name} (offset {offset}, count {count}, {dtype.itemsize}-byte '
              f'{_DATATYPES[datatype]}) ends at byte {end}, past point_step={cloud.point_step}')
    return offset, dtype


def _check_extent(cloud, size):
    height, width, step, row = cloud.height, cloud.width, cloud.point_step, cloud.row_step
    if height > 1 and row < width * step:
        _fail(f'row_step={row} < width * point_step = {width} * {step} = {width * step}')
    need = (height - 1) * row + width * step if height and width else 0
    if size < need:
        rows = f', row_step={row}' if height > 1 else ''
        _fail(f'data has {size} bytes, fewer than the {need} that height={height}, '
              f'width={width}, point_step={step}{rows} need')


def cloud_points(cloud):
    """
    Return the finite x, y, z of a :class:`Cloud` as a (k, 3) float64 array.

    x, y and z may each be FLOAT32 (datatype 7) or FLOAT64 (8), at any offsets within
    ``point_step`` (unaligned too), among any other fields; element 0 of each is read (a
    count of 0 counts as 1).  Rows are ``row_step`` apart, so padding at row ends is skipped;
    organized clouds (height > 1) are flattened row by row; an unorganized cloud's (height 1)
    ``row_step`` is not used, as ``sensor_msgs_py`` ignores it (some writers leave it 0).
    ``is_bigendian`` is honoured.
    ``data`` must hold at least ``(height - 1) * row_step + width * point_step`` bytes
    (the last row needs no padding); bytes beyond are ignored.

    Points with any of x, y, z NaN or infinite are dropped, always: for ``is_dense`` true
    the message promises there are none, and they are dropped anyway, never planned.

    Parameters
    ----------
    cloud : Cloud
        As :func:`parse_cloud` returns it.

    Returns
    -------
    numpy.ndarray
        (k, 3) float64, C-contiguous, k <= height * width: the points in
        ``cloud.header.frame_id``, in metres, in row-major order.

    Raises
    ------
    MalformedMessageError
        If field x, y or z is missing, duplicated, not FLOAT32/FLOAT64 or ends past
        ``point_step``; if ``row_step < width * point_step`` with height > 1; if ``data``
        is shorter than the layout needs or not bytes-like.

    """
    axes = [_axis(cloud, name) for name in 'xyz']
    buf = _bytes_view(cloud.data, 'PointCloud2')
    _check_extent(cloud, len(buf))
    shape, strides = (cloud.height, cloud.width), (cloud.row_step, cloud.point_step)
    if not cloud.height or not cloud.width:
        return np.empty((0, 3))
    out = np.empty(shape + (3,))
    for i, (offset, dtype) in enumerate(axes):
        out[..., i] = np.ndarray(shape, dtype, buf, offset, strides)
    out = out.reshape(-1, 3)
    finite = np.isfinite(out)
    if finite.all():
        return out
    # Column ands and compress: some 5x faster than .all(axis=1) and boolean indexing.
    return np.compress(finite[:, 0] & finite[:, 1] & finite[:, 2], out, axis=0)


#: Parser of each supported message type, by its ROS 2 type name (read-only).
PARSERS = MappingProxyType({
    MESH_TYPE: parse_mesh,
    POLYGON_TYPE: parse_polygon,
    CLOUD_TYPE: parse_cloud,
})


def parse_shape(msgtype, data):
    """
    Parse serialized *data* of type *msgtype* with its parser in :data:`PARSERS`.

    Parameters
    ----------
    msgtype : str
        ``'shape_msgs/msg/Mesh'``, ``'geometry_msgs/msg/PolygonStamped'`` or
        ``'sensor_msgs/msg/PointCloud2'`` (rosbag2's and rosbags' spelling).
    data : bytes-like
        The CDR bytes, encapsulation header included.

    Returns
    -------
    tuple or Cloud
        What :func:`parse_mesh` (``(vertices, triangles)``), :func:`parse_polygon`
        (``(header, points)``) or :func:`parse_cloud` (a :class:`Cloud`) returns.

    Raises
    ------
    MalformedMessageError
        If *msgtype* is not one of those, or as the parser raises.

    """
    try:
        parser = PARSERS[msgtype]
    except (KeyError, TypeError):
        raise MalformedMessageError(
            f'unsupported message type {msgtype!r}; expected one of {", ".join(PARSERS)}'
        ) from None
    return parser(data)
