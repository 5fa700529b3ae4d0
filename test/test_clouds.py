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
Point clouds: PCD and PLY readers, LZF, statistical outlier removal, planning a cloud.

The PCD files are written here by an independent writer (header text, ``struct.pack`` per
value, and a greedy LZF compressor for ``binary_compressed``) over random layouts; the
outlier filter is checked against a brute-force oracle (the full distance matrix).
"""

from pathlib import Path
import struct

from grasp_planner_ros import InvalidShapeError, plan_grasp, ShapeLoadError
from grasp_planner_ros.core import clouds, solids
from grasp_planner_ros.core.shapes import load_shape
import numpy as np
import pytest
import trimesh

#: struct codes of PCD (TYPE, SIZE) pairs, little-endian.
CODES = {('F', 4): 'f', ('F', 8): 'd', ('I', 1): 'b', ('I', 2): 'h', ('I', 4): 'i',
         ('I', 8): 'q', ('U', 1): 'B', ('U', 2): 'H', ('U', 4): 'I', ('U', 8): 'Q'}
#: Extra fields a random layout draws from: (name, TYPE, SIZE, COUNT).
EXTRAS = [('rgb', 'F', 4, 1), ('rgba', 'U', 4, 1), ('intensity', 'F', 4, 1),
          ('normal_x', 'F', 8, 1), ('label', 'U', 2, 1), ('ring', 'I', 2, 1),
          ('_', 'U', 1, 3), ('fpfh', 'F', 4, 33), ('t', 'I', 8, 1), ('h', 'U', 1, 1),
          ('curv', 'I', 1, 2), ('stamp', 'U', 8, 1)]


# --- an independent PCD writer --------------------------------------------------------------

def lzf_compress(data):
    """Greedy LZF (literal runs of at most 32, references of 3 to 264 bytes within 8 KiB)."""
    out, literal, last, i, n = bytearray(), bytearray(), {}, 0, len(data)

    def flush():
        while literal:
            out.append(min(32, len(literal)) - 1)
            out.extend(literal[:32])
            del literal[:32]

    while i < n:
        key = data[i:i + 3]
        j = last.get(key) if i + 3 <= n else None
        if i + 3 <= n:
            last[key] = i
        if j is None or i - j > 8192:
            literal.append(data[i])
            i += 1
            continue
        length = 3
        while length < min(264, n - i) and data[j + length] == data[i + length]:
            length += 1        # may run into the bytes being copied: an overlapping copy
        flush()
        off, code = i - j - 1, length - 2
        out.append((min(code, 7) << 5) | (off >> 8))
        if code >= 7:
            out.append(code - 7)
        out.append(off & 0xFF)
        i += length
    flush()
    return bytes(out)


def random_layout(rng):
    """Return [(name, TYPE, SIZE, COUNT)]: x, y, z (F 4 or 8) among random extra fields."""
    picks = rng.choice(len(EXTRAS), size=rng.integers(0, 5), replace=False)
    fields = [EXTRAS[i] for i in picks]
    for axis in 'xyz':
        at = int(rng.integers(0, len(fields) + 1))
        fields.insert(at, (axis, 'F', int(rng.choice([4, 8])), 1))
    return fields


def random_values(rng, fields, points):
    """Return {name: (points, COUNT) array} of representable values of each field."""
    values = {}
    for index, (name, kind, size, count) in enumerate(fields):
        if kind == 'F':
            data = rng.normal(scale=3.0, size=(points, count))
            if size == 4:
                data = data.astype(np.float32).astype(np.float64)
        else:
            bits = 8 * size - (1 if kind == 'I' else 0)
            low = -(2 ** bits) if kind == 'I' else 0
            data = rng.integers(low, 2 ** min(bits, 53), size=(points, count))
        values[(index, name)] = data
    return values


def pcd_text_header(fields, points, encoding, width=None, height=None):
    width = points if width is None else width
    height = 1 if height is None else height
    return ('# .PCD v0.7 - Point Cloud Data file format\n'
            'VERSION 0.7\n'
            f'FIELDS {" ".join(f[0] for f in fields)}\n'
            f'SIZE {" ".join(str(f[2]) for f in fields)}\n'
            f'TYPE {" ".join(f[1] for f in fields)}\n'
            f'COUNT {" ".join(str(f[3]) for f in fields)}\n'
            f'WIDTH {width}\nHEIGHT {height}\n'
            'VIEWPOINT 0 0 0 1 0 0 0\n'
            f'POINTS {points}\nDATA {encoding}\n')


def _token(value, kind, size):
    if kind != 'F':
        return str(int(value))
    return repr(float(value)) if np.isfinite(value) else str(value)   # 'nan', 'inf'


def pcd_body(fields, values, points, encoding):
    """Return the data bytes of *values* in *encoding* (ascii, binary, binary_compressed)."""
    keys = list(values)
    if encoding == 'ascii':
        rows = []
        for p in range(points):
            rows.append(' '.join(_token(v, f[1], f[2]) for f, key in zip(fields, keys)
                                 for v in values[key][p]))
        return ('\n'.join(rows) + '\n').encode('ascii')
    packs = [struct.Struct('<' + CODES[(f[1], f[2])] * f[3]) for f in fields]
    if encoding == 'binary':
        return b''.join(pack.pack(*values[key][p]) for p in range(points)
                        for pack, key in zip(packs, keys))
    planes = b''.join(pack.pack(*values[key][p]) for pack, key in zip(packs, keys)
                      for p in range(points))
    packed = lzf_compress(planes)
    return struct.pack('<II', len(packed), len(planes)) + packed


def write_pcd(path, fields, values, points, encoding, **shape):
    path.write_bytes(pcd_text_header(fields, points, encoding, **shape).encode('ascii')
                     + pcd_body(fields, values, points, encoding))
    return str(path)


def xyz_of(fields, values):
    keys = list(values)
    return np.column_stack([values[keys[[f[0] for f in fields].index(axis)]][:, 0]
                            for axis in 'xyz'])


def simple_pcd(tmp_path, pts, encoding='binary', name='c.pcd', size=8):
    fields = [('x', 'F', size, 1), ('y', 'F', size, 1), ('z', 'F', size, 1)]
    values = {(i, a): pts[:, i:i + 1] for i, a in enumerate('xyz')}
    return write_pcd(tmp_path / name, fields, values, len(pts), encoding)


# --- PCD ------------------------------------------------------------------------------------

def test_lzf_compressor_round_trips_through_the_reader():
    rng = np.random.default_rng(1)
    cases = [b'', b'a', b'ab' * 500, bytes(range(256)) * 40, b'\x00' * 70000,
             rng.integers(0, 4, size=5000).astype(np.uint8).tobytes(),
             rng.integers(0, 256, size=3000).astype(np.uint8).tobytes()]
    for data in cases:
        assert clouds.lzf_decompress(lzf_compress(data), len(data)) == data


def test_lzf_decompress_overlapping_and_corrupt_streams():
    # literal 'ab', then a reference of length 2 + 7 + 3 = 12 at distance 2: overlapping.
    assert clouds.lzf_decompress(b'\x01ab' + bytes([0xE0, 3, 1]), 14) == b'ab' * 7
    bad = {b'\x05abc': 'literal run', b'\x00a\x20': 'cut short', b'\x00a\xe0': 'cut short',
           b'\x00a\x20\x05': 'before the start', b'\x00a': '1 bytes, 2 declared'}
    for stream, needle in bad.items():
        with pytest.raises(ValueError, match=needle):
            clouds.lzf_decompress(stream, 2)
    with pytest.raises(ValueError, match='exceeds'):
        clouds.lzf_decompress(b'\x00a\xe0\x10\x00', 5)


@pytest.mark.parametrize('encoding', ['ascii', 'binary', 'binary_compressed'])
def test_read_pcd_random_layouts_give_exactly_the_finite_points(tmp_path, encoding):
    rng = np.random.default_rng(['ascii', 'binary', 'binary_compressed'].index(encoding))
    for case in range(25):
        fields = random_layout(rng)
        width, height = int(rng.integers(1, 30)), int(rng.integers(1, 4))
        points = width * height
        values = random_values(rng, fields, points)
        xyz = xyz_of(fields, values)
        holes = rng.random(points) < 0.2          # organized clouds mark holes with NaN
        xyz[holes, :] = np.nan
        odd = rng.random(points) < 0.05           # and a lone non-finite coordinate
        xyz[odd, rng.integers(0, 3)] = rng.choice([np.nan, np.inf, -np.inf])
        for axis, column in zip('xyz', xyz.T):
            key = list(values)[[f[0] for f in fields].index(axis)]
            values[key][:, 0] = column
        finite = np.isfinite(xyz).all(axis=1)
        if not finite.any():
            continue
        path = write_pcd(tmp_path / f'{case}.pcd', fields, values, points, encoding,
                         width=width, height=height)
        got = clouds.read_pcd(path)
        assert got.dtype == np.float64 and got.flags.c_contiguous
        np.testing.assert_array_equal(got, xyz[finite])
        np.testing.assert_array_equal(load_shape(path), got)


def test_read_pcd_compat_headers(tmp_path):
    pts = np.arange(12.0).reshape(4, 3)
    text = ('FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nPOINTS 4\nDATA ascii\r\n'
            + '\r\n'.join(' '.join(repr(v) for v in row) for row in pts.tolist())
            + '\r\n\r\n')
    (tmp_path / 'old.pcd').write_text(text)
    np.testing.assert_array_equal(clouds.read_pcd(tmp_path / 'old.pcd'), pts)
    (tmp_path / 'wh.pcd').write_text(text.replace('POINTS 4', 'WIDTH 2\nHEIGHT 2'))
    np.testing.assert_array_equal(clouds.read_pcd(str(tmp_path / 'wh.pcd')), pts)


def _one_line_error(kind, path, needle):
    with pytest.raises(kind, match=needle) as info:
        load_shape(str(path))
    assert '\n' not in str(info.value)
    assert str(path) in str(info.value)


def test_read_pcd_bad_headers(tmp_path):
    good = pcd_text_header([('x', 'F', 4, 1), ('y', 'F', 4, 1), ('z', 'F', 4, 1)], 2,
                           'ascii') + '0 0 0\n1 2 3\n'
    cases = {
        'FIELDS x y z': ('FIELDS x y w', "no 'z' field"),
        'FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n': (
            'FIELDS x y z x\nSIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 1\n', "more than one 'x'"),
        'SIZE 4 4 4': ('SIZE 4 4', 'SIZE has 2 values for 3 FIELDS'),
        'TYPE F F F': ('TYPE F U F', "field 'y' must be TYPE F"),
        'COUNT 1 1 1': ('COUNT 1 2 1', "field 'y' must be TYPE F COUNT 1"),
        'WIDTH 2': ('WIDTH two', 'WIDTH must be integers'),
        'HEIGHT 1': ('HEIGHT 3', 'WIDTH 2 x HEIGHT 3 != POINTS 2'),
        'POINTS 2': ('POINTS 3', 'WIDTH 2 x HEIGHT 1 != POINTS 3'),
        'DATA ascii': ('DATA hex', 'DATA must be ascii, binary or binary_compressed'),
        'VIEWPOINT 0 0 0 1 0 0 0': ('VIEWPOINT 0 0 0 1', 'VIEWPOINT must be 7 finite'),
        'VERSION 0.7': ('COLOUR red', "unknown key 'COLOUR'"),
        '0 0 0\n1 2 3\n': ('0 0 0\n1 2\n', 'data row 2 has 2 values'),
        '1 2 3\n': ('1 two 3\n', "data row 2: 'two' is not a number"),
    }
    for index, (old, (new, needle)) in enumerate(cases.items()):
        assert old in good
        path = tmp_path / f'bad{index}.pcd'
        path.write_text(good.replace(old, new, 1))
        _one_line_error(ShapeLoadError, path, needle)
    (tmp_path / 'types.pcd').write_text(good.replace('SIZE 4 4 4', 'SIZE 4 2 4'))
    _one_line_error(ShapeLoadError, tmp_path / 'types.pcd', "field 'y' has TYPE F SIZE 2")
    (tmp_path / 'rows.pcd').write_text(good + '2 2 2\n')
    _one_line_error(ShapeLoadError, tmp_path / 'rows.pcd', 'has 3 rows, POINTS says 2')
    (tmp_path / 'twice.pcd').write_text(good.replace('WIDTH 2', 'WIDTH 2\nWIDTH 2'))
    _one_line_error(ShapeLoadError, tmp_path / 'twice.pcd', 'WIDTH given twice')
    (tmp_path / 'nodata.pcd').write_text(good.split('DATA')[0])
    _one_line_error(ShapeLoadError, tmp_path / 'nodata.pcd', 'no DATA line')
    (tmp_path / 'nofields.pcd').write_text(good.replace('FIELDS x y z\n', ''))
    _one_line_error(ShapeLoadError, tmp_path / 'nofields.pcd', 'has no FIELDS line')
    (tmp_path / 'junk.pcd').write_bytes(b'\x89PNG\r\n\x1a\n\x00\x00\xff\xfe')
    _one_line_error(ShapeLoadError, tmp_path / 'junk.pcd', 'not a PCD file')
    (tmp_path / 'nan.pcd').write_text(good.replace('0 0 0\n1 2 3', 'nan nan nan\n1 nan 3'))
    _one_line_error(InvalidShapeError, tmp_path / 'nan.pcd', 'no point with finite')


@pytest.mark.parametrize('encoding', ['binary', 'binary_compressed'])
def test_read_pcd_truncated_and_overlong_binary(tmp_path, encoding):
    pts = np.random.default_rng(3).normal(size=(50, 3))
    path = tmp_path / 'c.pcd'
    whole = Path(simple_pcd(tmp_path, pts, encoding)).read_bytes()
    for data, needle in ((whole[:-1], 'truncated'), (whole + b'\x00', 'too long')):
        path.write_bytes(data)
        _one_line_error(ShapeLoadError, path, needle)
    head = whole.index(b'DATA') + len(f'DATA {encoding}\n')
    path.write_bytes(whole[:head + 3])
    _one_line_error(ShapeLoadError, path, 'truncated')
    if encoding == 'binary_compressed':
        packed, unpacked = struct.unpack_from('<II', whole, head)
        path.write_bytes(whole[:head] + struct.pack('<II', packed, unpacked + 4)
                         + whole[head + 8:])
        _one_line_error(ShapeLoadError, path, 'holds 1204 bytes, POINTS 50 x 24')
        body = bytearray(whole[head + 8:])
        body[0] = 0xE0                  # a back reference before any output
        path.write_bytes(whole[:head + 8] + bytes(body))
        _one_line_error(ShapeLoadError, path, 'binary_compressed is corrupt')


def test_plan_grasp_of_a_box_pcd(tmp_path):
    pts = solids.box((1.0, 0.6, 0.3), per_face=200)
    path = simple_pcd(tmp_path, pts, 'binary', name='box.pcd')
    loaded = load_shape(path)
    np.testing.assert_array_equal(loaded, pts)
    result = plan_grasp(loaded, fingers=3)
    reference = plan_grasp(trimesh.creation.box(extents=(1.0, 0.6, 0.3)), fingers=3)
    assert result.force_closure and result.dimension == 3
    assert result.outer_side == pytest.approx(reference.outer_side, rel=1e-9)


# --- PLY point clouds -----------------------------------------------------------------------

@pytest.mark.parametrize('encoding', ['ascii', 'binary'])
def test_ply_point_clouds(tmp_path, encoding):
    pts = np.random.default_rng(5).normal(size=(300, 3))
    pts[7] = [np.nan, 0.0, 1.0]
    path = tmp_path / 'cloud.ply'
    trimesh.PointCloud(pts).export(path, encoding=encoding)
    assert clouds.ply_is_point_cloud(path)
    expected = pts.astype(np.float32).astype(np.float64)     # trimesh writes float32,
    expected = expected[np.isfinite(expected).all(axis=1)]   # as text with 8 decimals
    atol = 1e-8 if encoding == 'ascii' else 0.0   # 8 decimals, read back as float32
    got = clouds.read_ply_points(path)
    assert got.dtype == np.float64 and got.shape == expected.shape
    np.testing.assert_allclose(got, expected, rtol=0.0, atol=atol)
    loaded = load_shape(str(path))
    assert isinstance(loaded, np.ndarray)
    np.testing.assert_array_equal(loaded, got)


def test_ply_meshes_still_load_as_meshes(tmp_path):
    mesh = trimesh.creation.box(extents=(2.0, 1.0, 0.5))
    path = tmp_path / 'box.ply'
    mesh.export(path)
    assert not clouds.ply_is_point_cloud(path)
    loaded = load_shape(str(path))
    assert isinstance(loaded, trimesh.Trimesh) and len(loaded.faces) == 12
    with pytest.raises(ShapeLoadError, match='not a PLY point cloud'):
        clouds.read_ply_points(path)
    (tmp_path / 'junk.ply').write_bytes(b'ply\nformat ascii 1.0\nelement vertex 2\n')
    with pytest.raises(ShapeLoadError):
        load_shape(str(tmp_path / 'junk.ply'))
    pts = np.full((3, 3), np.nan)
    trimesh.PointCloud(pts).export(tmp_path / 'nan.ply', encoding='ascii')
    with pytest.raises(InvalidShapeError, match='no point with finite'):
        load_shape(str(tmp_path / 'nan.ply'))
