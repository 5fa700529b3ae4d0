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
CDR parsers against real rclpy serialization: equivalence, big-endian, fuzzing, errors.

The test's own CDR writer (:class:`_Writer`, one field at a time with :mod:`struct`) is
checked byte for byte against ``serialize_message`` (pad bytes aside: Fast CDR leaves them
uninitialised), then used to write the same messages big-endian and to find the byte
offsets of every count and length field.
"""

import math
import random
import struct
import tracemalloc

from geometry_msgs.msg import Point, Point32, PolygonStamped
from grasp_planner_ros.core.errors import MalformedMessageError
from grasp_planner_ros.ros.cdr import (Cloud, cloud_points, parse_cloud, parse_mesh,
                                       parse_polygon, parse_shape, PARSERS)
from hypothesis import given, HealthCheck, settings, strategies as st
import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import PointCloud2, PointField
from shape_msgs.msg import Mesh, MeshTriangle
from std_msgs.msg import Header

SETTINGS = settings(max_examples=60, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
MESH, POLYGON, CLOUD = 'shape_msgs/msg/Mesh', 'geometry_msgs/msg/PolygonStamped', \
    'sensor_msgs/msg/PointCloud2'
TYPES = {MESH: Mesh, POLYGON: PolygonStamped, CLOUD: PointCloud2}
#: PointField datatype -> (struct format, size).
FORMATS = {1: ('b', 1), 2: ('B', 1), 3: ('h', 2), 4: ('H', 2), 5: ('i', 4), 6: ('I', 4),
           7: ('f', 4), 8: ('d', 8)}
UINT32_MAX = 0xffffffff


# --- an independent CDR writer -------------------------------------------------------------

class _Writer:
    """Write CDR field by field; remember the pad bytes and where labelled fields are."""

    def __init__(self, order):
        self.order = order
        self.out = bytearray(b'\x00\x01\x00\x00' if order == '<' else b'\x00\x00\x00\x00')
        self.pad = []
        self.at = {}

    def put(self, fmt, value, label=None):
        size = struct.calcsize(fmt)
        while (len(self.out) - 4) % size:
            self.pad.append(len(self.out))
            self.out.append(0)
        if label is not None:
            self.at[label] = len(self.out)
        self.out += struct.pack(self.order + fmt, value)

    def string(self, text, label):
        raw = text.encode('utf-8') + b'\x00'
        self.put('I', len(raw), label)
        self.out += raw


def _write_header(w, header):
    w.put('i', header.stamp.sec)
    w.put('I', header.stamp.nanosec)
    w.string(header.frame_id, 'header.frame_id length')


def write_mesh(msg, order):
    w = _Writer(order)
    w.put('I', len(msg.triangles), 'triangles count')
    for t in msg.triangles:
        for i in t.vertex_indices:
            w.put('I', int(i))
    w.put('I', len(msg.vertices), 'vertices count')
    for p in msg.vertices:
        for v in (p.x, p.y, p.z):
            w.put('d', v)
    return w


def write_polygon(msg, order):
    w = _Writer(order)
    _write_header(w, msg.header)
    w.put('I', len(msg.polygon.points), 'polygon.points count')
    for p in msg.polygon.points:
        for v in (p.x, p.y, p.z):
            w.put('f', v)
    return w


def write_cloud(msg, order):
    w = _Writer(order)
    _write_header(w, msg.header)
    w.put('I', msg.height, 'height')
    w.put('I', msg.width, 'width')
    w.put('I', len(msg.fields), 'fields count')
    for i, f in enumerate(msg.fields):
        w.string(f.name, f'fields[{i}].name length')
        w.put('I', f.offset, f'fields[{f.name}].offset')
        w.put('B', f.datatype)
        w.put('I', f.count, f'fields[{f.name}].count')
    w.put('B', msg.is_bigendian)
    w.put('I', msg.point_step, 'point_step')
    w.put('I', msg.row_step, 'row_step')
    w.put('I', len(msg.data), 'data count')
    w.out += bytes(msg.data)
    w.put('B', msg.is_dense)
    return w


WRITERS = {MESH: write_mesh, POLYGON: write_polygon, CLOUD: write_cloud}


def _checked_writer(msgtype, msg, ser):
    """Write *msg* little-endian and assert it is *ser* (pad bytes aside); return the writer."""
    w = WRITERS[msgtype](msg, '<')
    assert 0 <= len(ser) - len(w.out) <= 3
    masked = bytearray(ser[:len(w.out)])
    for i in w.pad:
        masked[i] = 0
    assert bytes(masked) == bytes(w.out)
    return w


# --- comparisons and the brute-force point oracle ---------------------------------------------

def _same(actual, expected, dtype=np.float64):
    assert actual.dtype == dtype and actual.shape == expected.shape
    if dtype != np.float64:
        assert np.array_equal(actual, expected)
        return
    assert np.array_equal(actual, expected, equal_nan=True)
    real = ~np.isnan(expected)
    assert np.array_equal(np.signbit(actual[real]), np.signbit(expected[real]))


def _xyz(points):
    return np.array([(p.x, p.y, p.z) for p in points], dtype=np.float64).reshape(-1, 3)


def _fields(msg):
    return tuple((f.name, f.offset, f.datatype, f.count) for f in msg.fields)


def _cloud_tuple(c):
    return (c.header, c.height, c.width, c.fields, c.is_bigendian, c.point_step, c.row_step,
            bytes(c.data), c.is_dense)


def _msg_cloud_tuple(m):
    return (m.header, m.height, m.width, _fields(m), m.is_bigendian, m.point_step, m.row_step,
            bytes(m.data), m.is_dense)


def oracle_points(msg):
    """Unpack x, y, z of every point with struct, one at a time; keep the finite ones."""
    data, order = bytes(msg.data), '>' if msg.is_bigendian else '<'
    by_name = {f.name: f for f in msg.fields}
    out = []
    for r in range(msg.height):
        for c in range(msg.width):
            base = r * msg.row_step + c * msg.point_step
            xyz = [struct.unpack_from(order + FORMATS[by_name[n].datatype][0], data,
                                      base + by_name[n].offset)[0] for n in 'xyz']
            if all(math.isfinite(v) for v in xyz):
                out.append(xyz)
    return np.array(out, dtype=np.float64).reshape(-1, 3)


# --- strategies ---------------------------------------------------------------------------------

frames = st.one_of(st.sampled_from(['', 'map', 'wörld/カメラ']), st.text(
    st.characters(exclude_characters='\x00', exclude_categories=('Cs',)), max_size=12))


def _header_strategy():
    return st.builds(lambda f, s, n: Header(frame_id=f, stamp=_time(s, n)), frames,
                     st.integers(-2**31, 2**31 - 1), st.integers(0, UINT32_MAX))


def _time(sec, nanosec):
    h = Header()
    h.stamp.sec, h.stamp.nanosec = sec, nanosec
    return h.stamp


@st.composite
def meshes(draw):
    f64 = st.floats(allow_nan=True, allow_infinity=True)
    verts = draw(st.lists(st.tuples(f64, f64, f64), max_size=12))
    tris = draw(st.lists(st.lists(st.integers(0, UINT32_MAX), min_size=3, max_size=3),
                         max_size=12))
    return Mesh(vertices=[Point(x=x, y=y, z=z) for x, y, z in verts],
                triangles=[MeshTriangle(vertex_indices=t) for t in tris])


@st.composite
def polygons(draw):
    f32 = st.floats(width=32, allow_nan=True, allow_infinity=True)
    pts = draw(st.lists(st.tuples(f32, f32, f32), max_size=12))
    msg = PolygonStamped(header=draw(_header_strategy()))
    msg.polygon.points = [Point32(x=x, y=y, z=z) for x, y, z in pts]
    return msg


def _value(draw, datatype):
    fmt, size = FORMATS[datatype]
    if datatype in (7, 8):
        special = st.sampled_from([math.nan, math.inf, -math.inf, -0.0])
        return draw(st.one_of(st.floats(-1e3, 1e3, width=8 * size), special))
    lo = -(1 << (8 * size - 1)) if fmt.islower() else 0
    return draw(st.integers(lo, lo + (1 << (8 * size)) - 1))


@st.composite
def clouds(draw, bigendian=st.booleans()):
    wanted = [(n, draw(st.sampled_from([7, 8]))) for n in 'xyz']
    extras = [('rgb', 6), ('intensity', 7), ('ring', 4), ('t', 8), ('flag', 1)]
    wanted += draw(st.lists(st.sampled_from(extras), unique_by=lambda f: f[0], max_size=3))
    fields, offset = [], 0
    for name, datatype in draw(st.permutations(wanted)):
        offset += draw(st.integers(0, 3))
        fields.append(PointField(name=name, offset=offset, datatype=datatype, count=1))
        offset += FORMATS[datatype][1]
    point_step = offset + draw(st.integers(0, 5))
    height, width = draw(st.integers(1, 3)), draw(st.integers(0, 6))
    row_step = width * point_step + draw(st.integers(0, 7))
    size = (height - 1) * row_step + width * point_step + draw(st.sampled_from(
        [0, row_step - width * point_step, 5]))
    data = bytearray(random.Random(draw(st.integers(0, 2**32))).randbytes(size))
    order = '>' if draw(bigendian) else '<'
    dense = True
    for r in range(height):
        for c in range(width):
            base = r * row_step + c * point_step
            for f in fields:
                value = _value(draw, f.datatype)
                dense &= f.name not in ('x', 'y', 'z') or math.isfinite(value)
                struct.pack_into(order + FORMATS[f.datatype][0], data, base + f.offset, value)
    return PointCloud2(header=draw(_header_strategy()), height=height, width=width,
                       fields=fields, is_bigendian=order == '>', point_step=point_step,
                       row_step=row_step, data=bytes(data), is_dense=dense)


# --- equivalence with rclpy, little- and big-endian -------------------------------------------

def _round_trip(msgtype, msg):
    """Serialize with rclpy; return (bytes, deserialized, big-endian bytes by our writer)."""
    ser = serialize_message(msg)
    back = deserialize_message(ser, TYPES[msgtype])
    _checked_writer(msgtype, back, ser)
    return ser, back, bytes(WRITERS[msgtype](back, '>').out)


@SETTINGS
@given(meshes())
def test_mesh_equals_rclpy(msg):
    ser, back, big = _round_trip(MESH, msg)
    for data in (ser, big):
        vertices, triangles = parse_mesh(data)
        _same(vertices, _xyz(back.vertices))
        assert vertices.flags.c_contiguous and vertices.flags.writeable
        expected = np.array([t.vertex_indices for t in back.triangles], np.int64)
        _same(triangles, expected.reshape(-1, 3), np.int64)


@SETTINGS
@given(polygons())
def test_polygon_equals_rclpy(msg):
    ser, back, big = _round_trip(POLYGON, msg)
    for data in (ser, big):
        header, points = parse_polygon(data)
        assert isinstance(header, Header) and header == back.header == msg.header
        _same(points, _xyz(back.polygon.points))


@SETTINGS
@given(clouds())
def test_cloud_equals_rclpy_and_oracle(msg):
    ser, back, big = _round_trip(CLOUD, msg)
    expected = oracle_points(back)
    for data in (ser, big):
        cloud = parse_cloud(data)
        assert _cloud_tuple(cloud) == _msg_cloud_tuple(back)
        assert cloud.data.dtype == np.uint8 and not cloud.data.flags.writeable
        _same(cloud_points(cloud), expected)
    assert expected.shape[0] == msg.height * msg.width or not msg.is_dense


def test_big_endian_point_data():
    data = struct.pack('>ffff', 1.5, -2.0, 3.25, 0.0) + struct.pack('>ffff', 4.0, 5.0, 6.0, 0.0)
    msg = PointCloud2(height=1, width=2, point_step=16, row_step=32, data=data,
                      is_bigendian=True, is_dense=True,
                      fields=[PointField(name=n, offset=4 * i, datatype=7, count=1)
                              for i, n in enumerate('xyz')])
    for encoded in (serialize_message(msg), bytes(write_cloud(msg, '>').out)):
        np.testing.assert_array_equal(cloud_points(parse_cloud(encoded)),
                                      [[1.5, -2.0, 3.25], [4.0, 5.0, 6.0]])


def test_parse_shape_dispatches():
    assert set(PARSERS) == set(TYPES)
    mesh, poly, cloud = _samples()
    assert parse_shape(MESH, serialize_message(mesh))[0].shape == (3, 3)
    assert parse_shape(POLYGON, serialize_message(poly))[1].shape == (4, 3)
    assert isinstance(parse_shape(CLOUD, serialize_message(cloud)), Cloud)
    for bad in ('shape_msgs/Mesh', 'std_msgs/msg/String', None, ['x']):
        with pytest.raises(MalformedMessageError, match='unsupported message type'):
            parse_shape(bad, serialize_message(mesh))


# --- fixed samples for truncation, count overwriting and error messages -----------------------

def _samples():
    mesh = Mesh(vertices=[Point(x=float(i), y=-1.0, z=0.5) for i in range(3)],
                triangles=[MeshTriangle(vertex_indices=[0, 1, 2]),
                           MeshTriangle(vertex_indices=[2, 1, 0])])
    poly = PolygonStamped(header=Header(frame_id='wörld', stamp=_time(7, 8)))
    poly.polygon.points = [Point32(x=float(i), y=2.0, z=-3.0) for i in range(4)]
    fields = [PointField(name='rgb', offset=0, datatype=6, count=1),
              PointField(name='x', offset=4, datatype=7, count=1),
              PointField(name='y', offset=8, datatype=8, count=1),
              PointField(name='z', offset=17, datatype=7, count=1)]
    rows = []
    for r in range(2):
        row = b''.join(struct.pack('<Ifd', 0xff00ff, r, c) + b'\x01' + struct.pack('<f', 2.5)
                       + b'\x00\x00\x00' for c in range(3))
        rows.append(row + b'\xee' * 5)
    cloud = PointCloud2(header=Header(frame_id='cam'), height=2, width=3, fields=fields,
                        point_step=24, row_step=77, data=b''.join(rows), is_dense=True)
    return mesh, poly, cloud


#: The count and length fields of each sample, as wire format (parse_* must fail) or as
#: layout (cloud_points must fail); the writer must find every one.
WIRE_COUNTS = {
    MESH: {'triangles count', 'vertices count'},
    POLYGON: {'header.frame_id length', 'polygon.points count'},
    CLOUD: {'header.frame_id length', 'fields count', 'data count'}
    | {f'fields[{i}].name length' for i in range(4)},
}
LAYOUT_COUNTS = {'height', 'width', 'point_step', 'row_step'} | {
    f'fields[{n}].{k}' for n in 'xyz' for k in ('offset', 'count')}
#: Offset and count of a field that cloud_points does not read: not checked, so no error.
UNREAD = {'fields[rgb].offset', 'fields[rgb].count'}


def _parse_all(msgtype, data):
    out = parse_shape(msgtype, data)
    return cloud_points(out) if msgtype == CLOUD else out


def _sample_items():
    return list(zip((MESH, POLYGON, CLOUD), _samples()))


def test_samples_parse():
    (_, mesh), (_, poly), (_, cloud) = _sample_items()
    vertices, triangles = parse_mesh(serialize_message(mesh))
    np.testing.assert_array_equal(vertices, [[0, -1, 0.5], [1, -1, 0.5], [2, -1, 0.5]])
    np.testing.assert_array_equal(triangles, [[0, 1, 2], [2, 1, 0]])
    header, points = parse_polygon(serialize_message(poly))
    assert header.frame_id == 'wörld' and (header.stamp.sec, header.stamp.nanosec) == (7, 8)
    expected = [[r, c, 2.5] for r in range(2) for c in range(3)]
    np.testing.assert_array_equal(cloud_points(parse_cloud(serialize_message(cloud))),
                                  expected)


@pytest.mark.parametrize('index', range(3))
def test_every_truncation_raises(index):
    msgtype, msg = _sample_items()[index]
    ser = serialize_message(msg)
    end = len(_checked_writer(msgtype, msg, ser).out)
    for k in range(end):
        with pytest.raises(MalformedMessageError):
            parse_shape(msgtype, ser[:k])
    whole = parse_shape(msgtype, ser)
    for k in range(end, len(ser) + 1):
        assert type(parse_shape(msgtype, ser[:k])) is type(whole)


def _failing_peak(msgtype, data):
    """Return (peak traced bytes, error text) of a parse that must raise."""
    tracemalloc.start()
    try:
        with pytest.raises(MalformedMessageError) as info:
            _parse_all(msgtype, data)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    return peak, str(info.value)


@pytest.mark.parametrize('index', range(3))
def test_huge_counts_raise_without_allocating(index):
    msgtype, msg = _sample_items()[index]
    ser = serialize_message(msg)
    w = _checked_writer(msgtype, msg, ser)
    expected = WIRE_COUNTS[msgtype] | (LAYOUT_COUNTS | UNREAD if msgtype == CLOUD else set())
    assert set(w.at) == expected
    _parse_all(msgtype, ser)
    for label, offset in sorted(w.at.items()):
        patched = bytearray(ser)
        struct.pack_into('<I', patched, offset, UINT32_MAX)
        if label in UNREAD:
            assert _parse_all(msgtype, bytes(patched)).shape == (6, 3)
            continue
        if label in LAYOUT_COUNTS:
            parse_cloud(bytes(patched))
        peak, text = _failing_peak(msgtype, bytes(patched))
        assert peak < 4 * len(ser) + 65536, (label, peak)
        assert '\n' not in text and text.startswith(msgtype.split('/')[-1] + ': '), text


@pytest.mark.parametrize('label, pattern', [
    ('vertices count', r'^Mesh: vertices count 4294967295 needs 103079215080 bytes, '
                       r'only 72 remain$'),
    ('triangles count', r'^Mesh: triangles count 4294967295 needs 51539607540 bytes'),
])
def test_count_messages(label, pattern):
    mesh = _samples()[0]
    patched = bytearray(serialize_message(mesh))
    struct.pack_into('<I', patched, write_mesh(mesh, '<').at[label], UINT32_MAX)
    with pytest.raises(MalformedMessageError, match=pattern):
        parse_mesh(bytes(patched))


# --- fuzzing -------------------------------------------------------------------------------------

def _parses_or_malformed(msgtype, data):
    try:
        _parse_all(msgtype, data)
    except MalformedMessageError as exc:
        assert '\n' not in str(exc)


HEADS = st.sampled_from([b'', b'\x00\x01\x00\x00', b'\x00\x00\x00\x00'])


@settings(max_examples=300, deadline=None)
@given(st.sampled_from(sorted(TYPES)), HEADS, st.binary(max_size=160))
def test_random_bytes_parse_or_raise_malformed(msgtype, head, tail):
    _parses_or_malformed(msgtype, head + tail)


@settings(max_examples=300, deadline=None)
@given(st.integers(0, 2), st.lists(st.tuples(st.integers(0, 10**6), st.integers(0, 255)),
                                   min_size=1, max_size=4))
def test_mutated_messages_parse_or_raise_malformed(index, edits):
    msgtype, msg = _sample_items()[index]
    data = bytearray(serialize_message(msg))
    for where, value in edits:
        data[where % len(data)] = value
    _parses_or_malformed(msgtype, bytes(data))


# --- specific errors and edge cases -------------------------------------------------------

def _sample_bytes(index):
    msgtype, msg = _sample_items()[index]
    return msgtype, msg, bytearray(serialize_message(msg))


@pytest.mark.parametrize('data', ['abc', None, 12, [0, 1, 0, 0],
                                  np.arange(24, dtype=np.uint8)[::2]])
def test_not_bytes_like(data):
    for parse in (parse_mesh, parse_polygon, parse_cloud):
        with pytest.raises(MalformedMessageError, match='not bytes-like'):
            parse(data)


def test_bytes_like_inputs():
    ser = serialize_message(_samples()[0])
    expected = parse_mesh(ser)[0]
    for data in (bytearray(ser), memoryview(ser), np.frombuffer(ser, np.uint8)):
        np.testing.assert_array_equal(parse_mesh(data)[0], expected)


@pytest.mark.parametrize('head', [b'\x00\x07', b'\x00\x03', b'\x01\x01'])
def test_unsupported_encapsulation(head):
    ser = head + serialize_message(_samples()[0])[2:]
    with pytest.raises(MalformedMessageError, match=f'^Mesh: unsupported CDR encapsulation '
                                                    f'{head.hex(" ")}$'):
        parse_mesh(ser)


def test_trailing_bytes_are_accepted():
    for msgtype, msg in _sample_items():
        ser = serialize_message(msg)
        a, b = _parse_all(msgtype, ser), _parse_all(msgtype, ser + b'\x5a' * 13)
        np.testing.assert_array_equal(a[-1] if msgtype != CLOUD else a,
                                      b[-1] if msgtype != CLOUD else b)


def test_frame_id_must_be_nul_terminated_utf8():
    _, poly, data = _sample_bytes(1)
    start = write_polygon(poly, '<').at['header.frame_id length'] + 4
    length = len(poly.header.frame_id.encode()) + 1
    bad = bytearray(data)
    bad[start + length - 1] = ord('x')
    with pytest.raises(MalformedMessageError,
                       match='^PolygonStamped: header.frame_id is not NUL-terminated$'):
        parse_polygon(bytes(bad))
    bad = bytearray(data)
    bad[start + 1] = 0xff
    with pytest.raises(MalformedMessageError,
                       match=r'^PolygonStamped: header.frame_id is not UTF-8 \('):
        parse_polygon(bytes(bad))
    with pytest.raises(MalformedMessageError,
                       match='^PolygonStamped: truncated in header.frame_id length$'):
        parse_polygon(bytes(data[:14]))


def test_zero_length_string_reads_empty():
    data = b'\x00\x01\x00\x00' + struct.pack('<iIII', 1, 2, 0, 0)
    header, points = parse_polygon(data)
    assert header.frame_id == '' and header.stamp.sec == 1 and points.shape == (0, 3)


def test_bool_must_be_0_or_1():
    _, _, data = _sample_bytes(2)
    data[-1] = 2
    with pytest.raises(MalformedMessageError, match='^PointCloud2: is_dense is 2, not 0 or 1$'):
        parse_cloud(bytes(data))


def _cloud(fields, height=1, width=2, point_step=12, row_step=None, data=None, **kw):
    row_step = width * point_step if row_step is None else row_step
    data = bytes(height * row_step) if data is None else data
    return PointCloud2(height=height, width=width, point_step=point_step, row_step=row_step,
                       data=data, fields=[PointField(name=n, offset=o, datatype=t, count=c)
                                          for n, o, t, c in fields], **kw)


XYZ = [('x', 0, 7, 1), ('y', 4, 7, 1), ('z', 8, 7, 1)]


@pytest.mark.parametrize('msg, pattern', [
    (_cloud(XYZ[1:]), r"^PointCloud2: missing field x \(fields: 'y', 'z'\)$"),
    (_cloud([]), r'^PointCloud2: missing field x \(fields: none\)$'),
    (_cloud(XYZ + [('x', 0, 7, 1)]), '^PointCloud2: field x appears 2 times$'),
    (_cloud([('x', 0, 3, 1)] + XYZ[1:]),
     r'^PointCloud2: unsupported datatype for x: INT16 \(3\); FLOAT32 \(7\) or FLOAT64 '),
    (_cloud(XYZ[:2] + [('z', 8, 42, 1)]), r'unsupported datatype for z: unknown \(42\)'),
    (_cloud(XYZ[:2] + [('z', 8, 8, 1)]), r'^PointCloud2: field z \(offset 8, count 1, '
                                         r'8-byte FLOAT64\) ends at byte 16, past point_step=12$'),
    (_cloud(XYZ[:2] + [('z', 8, 7, 2)]), 'field z .* ends at byte 16, past point_step=12$'),
    (_cloud(XYZ, height=2, row_step=20, data=bytes(48)),
     r'^PointCloud2: row_step=20 < width \* point_step = 2 \* 12 = 24$'),
    (_cloud(XYZ, width=10, data=bytes(100)), '^PointCloud2: data has 100 bytes, fewer than the '
                                             '120 that height=1, width=10, point_step=12 need$'),
    (_cloud(XYZ, height=3, row_step=30, data=bytes(83)), '^PointCloud2: data has 83 bytes, fewer '
     'than the 84 that height=3, width=2, point_step=12, row_step=30 need$'),
])
def test_cloud_layout_errors(msg, pattern):
    cloud = parse_cloud(serialize_message(msg))
    with pytest.raises(MalformedMessageError, match=pattern):
        cloud_points(cloud)


def test_cloud_edge_cases():
    last_row_unpadded = _cloud(XYZ, height=3, row_step=30, data=bytes(84))
    assert cloud_points(parse_cloud(serialize_message(last_row_unpadded))).shape == (6, 3)
    assert cloud_points(parse_cloud(serialize_message(_cloud(XYZ, width=0)))).shape == (0, 3)
    count_zero = _cloud([(n, o, t, 0) for n, o, t, _ in XYZ])
    assert cloud_points(parse_cloud(serialize_message(count_zero))).shape == (2, 3)
    nan_in_dense = _cloud(XYZ, data=struct.pack('<6f', 1, 2, math.nan, 4, 5, 6), is_dense=True)
    np.testing.assert_array_equal(cloud_points(parse_cloud(serialize_message(nan_in_dense))),
                                  [[4, 5, 6]])


def test_cloud_data_is_a_read_only_view():
    _, _, data = _sample_bytes(2)
    cloud = parse_cloud(data)
    assert not cloud.data.flags.writeable
    assert np.shares_memory(cloud.data, np.frombuffer(data, np.uint8))


def test_unorganized_cloud_ignores_row_step():
    # sensor_msgs_py ignores row_step of a one-row cloud; some writers leave it 0.
    pts = np.array([[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]], dtype='<f4')
    msg = _cloud(XYZ, row_step=0, data=pts.tobytes())
    np.testing.assert_array_equal(cloud_points(parse_cloud(serialize_message(msg))), pts)
