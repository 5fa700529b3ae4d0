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
Solid primitives and the parameterised smooth builtins.

Oracles: the sphere's closed forms (outer side 2 sqrt(3) r, contact triangle side
sqrt(3) r); the brute-force prism oracle over vertex triples (test/oracles.py) and the exact
enumeration for boxes and prisms; for cylinders and cones an independent numeric maximum of
(2 / sqrt 3) sum_k h(R e_k) over frames R, from the analytic support functions (many random
frames, then Nelder-Mead polish), which must lie in the reported interval.
"""

import inspect
import json
import math

from grasp_planner_ros import (DegenerateShapeError, InvalidParameterError, InvalidShapeError,
                               plan_grasp, ShapeLoadError)
from grasp_planner_ros.core import primitive_files as pfiles
from grasp_planner_ros.core import primitives as prim
from grasp_planner_ros.core.prism import prism_enumeration
from grasp_planner_ros.core.shapes import (builtin_help, BUILTIN_PARAMETERS, BUILTINS_2D,
                                           BUILTINS_3D, load_shape, MAX_BUILTIN_POINTS)
import numpy as np
from oracles import prism_oracle
import pytest
from scipy.optimize import minimize
from scipy.spatial import ConvexHull
from scipy.spatial.transform import Rotation
import trimesh

#: Agreement of exact optima (closed forms, oracles) with the planner.
REL = 1e-9
#: Rounding allowed on a point claimed to lie on a surface (unit-size shapes).
SURFACE_TOL = 1e-12
#: Shortfall allowed of the numeric (Nelder-Mead) optimum below the true one, relative.
NUMERIC_TOL = 1e-10

CRITERION_SUPPORTED = 'criterion' in inspect.signature(plan_grasp).parameters
NO_CRITERION = 'plan_grasp has no criterion parameter yet (the inscribed criterion)'

#: Face normals' frame directions e_k, (3, 3).
_E = np.array([[math.cos(2 * math.pi * k / 3), math.sin(2 * math.pi * k / 3), 0.0]
               for k in range(3)])


def _one_line(exc_info, *words):
    text = str(exc_info.value)
    assert '\n' not in text, text
    for word in words:
        assert word in text, text


# ---- the sphere: closed forms ------------------------------------------------------------


@pytest.mark.parametrize('radius', [1.0, 0.037, 250.0])
def test_sphere_circumscribed_closed_form(radius):
    result = prim.plan_primitive(prim.make_primitive('sphere', [radius]))
    assert result.outer_side == pytest.approx(2.0 * math.sqrt(3.0) * radius, rel=REL)
    assert result.certified
    _check_sphere_contacts(result, radius)


@pytest.mark.skipif(not CRITERION_SUPPORTED, reason=NO_CRITERION)
@pytest.mark.parametrize('radius', [1.0, 0.037, 250.0])
def test_sphere_inscribed_closed_form(radius):
    result = prim.plan_primitive(prim.make_primitive('sphere', [radius]),
                                 criterion='inscribed')
    c = result.contacts
    sides = [np.linalg.norm(c[i] - c[(i + 1) % 3]) for i in range(3)]
    assert sides == pytest.approx([math.sqrt(3.0) * radius] * 3, rel=REL)
    assert result.opening == pytest.approx(math.sqrt(3.0) * radius, rel=REL)
    _check_sphere_contacts(result, radius)


def _check_sphere_contacts(result, radius):
    """Contacts on the sphere, 120 degrees apart, pushing to its centre, in the grip plane."""
    c, n = result.contacts, result.normals
    assert np.linalg.norm(c, axis=1) == pytest.approx([radius] * 3, rel=SURFACE_TOL)
    assert np.allclose(n, -c / radius, atol=1e-12)
    assert np.allclose(c @ result.prism_axis, 0.0, atol=1e-12 * radius)
    for k in range(3):
        assert np.dot(n[k], n[(k + 1) % 3]) == pytest.approx(-0.5, abs=1e-12)


def test_sphere_beats_every_sampled_sphere():
    """A Fibonacci sample of the sphere (inside it) never does better than the closed form."""
    from grasp_planner_ros.core.solids import fibonacci_sphere
    closed = prim.plan_primitive(prim.make_primitive('sphere', [1.0])).outer_side
    sampled = plan_grasp(fibonacci_sphere(500)).outer_side
    assert sampled <= closed * (1 + REL)
    assert sampled == pytest.approx(closed, rel=1e-2)


# ---- polytopes: the box and the prism ---------------------------------------------------


BOXES = [(1.0, 1.0, 1.0), (1.0, 0.6, 0.3), (3.0, 0.2, 0.2), (0.05, 2.0, 1.3)]


@pytest.mark.parametrize('extents', BOXES)
def test_box_against_the_oracles(extents):
    result = prim.plan_primitive(prim.make_primitive('box', extents))
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)],
                       dtype=np.float64) * 0.5 * np.asarray(extents)
    brute, _ = prism_oracle(corners)
    exact, _, _ = prism_enumeration(corners)
    assert result.outer_side == pytest.approx(brute, rel=REL)
    assert result.outer_side == pytest.approx(exact, rel=REL)
    assert result.certified
    # Every contact is a corner of the box.
    assert np.allclose(np.abs(result.contacts), 0.5 * np.asarray(extents), rtol=1e-12)


def test_unit_cube_two_sqrt2():
    result = prim.plan_primitive(prim.make_primitive('BOX', (1, 1, 1)))
    assert result.outer_side == pytest.approx(2.0 * math.sqrt(2.0), rel=REL)


@pytest.mark.parametrize('seed', range(3))
def test_prism_against_the_oracle(seed):
    rng = np.random.default_rng(seed)
    count = int(rng.integers(3, 9))
    angles = np.sort(rng.uniform(0.0, 2.0 * np.pi, count))
    radii = rng.uniform(0.3, 2.0, count)       # star-shaped: generally not convex
    polygon = np.column_stack([radii * np.cos(angles), radii * np.sin(angles)])
    height = float(rng.uniform(0.1, 3.0))
    result = prim.plan_primitive(prim.make_primitive('prism', [height], polygon))
    vertices = np.concatenate([np.column_stack([polygon, np.full(count, z)])
                               for z in (-height / 2, height / 2)])
    brute, _ = prism_oracle(vertices)
    assert result.outer_side == pytest.approx(brute, rel=REL)
    assert result.certified


@pytest.mark.skipif(not CRITERION_SUPPORTED, reason=NO_CRITERION)
def test_box_inscribed_is_the_planner_on_its_corners():
    p = prim.make_primitive('box', BOXES[1])
    points, error = prim.primitive_points(p)
    assert error == 0.0
    mine = prim.plan_primitive(p, criterion='inscribed')
    theirs = plan_grasp(points, criterion='inscribed')
    assert mine.opening == pytest.approx(theirs.opening, rel=REL)


# ---- cylinder and cone: the interval against an independent optimum ----------------------


def _support_cylinder(height, radius):
    def h(u):
        return radius * np.hypot(u[..., 0], u[..., 1]) + 0.5 * height * np.abs(u[..., 2])
    return h


def _support_cone(height, radius):
    def h(u):       # the larger of the apex's and the base disc's supports
        rim = -0.5 * height * u[..., 2] + radius * np.hypot(u[..., 0], u[..., 1])
        return np.maximum(0.5 * height * u[..., 2], rim)
    return h


def _rotation(v):
    """Rodrigues' formula (no scipy in the polish loop: it is called thousands of times)."""
    angle = math.sqrt(float(v @ v))
    if angle == 0.0:
        return np.eye(3)
    k = v / angle
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + math.sin(angle) * K + (1.0 - math.cos(angle)) * (K @ K)


def numeric_prism_side(support, starts=20000, polished=4, rounds=3, seed=0):
    """Max over frames of (2 / sqrt 3) sum_k h(R e_k): random frames, then Nelder-Mead."""
    frames = Rotation.random(starts, random_state=seed)
    values = support(np.einsum('mij,kj->mki', frames.as_matrix(), _E)).sum(axis=1)
    best = -np.inf
    for i in np.argsort(values)[-polished:]:
        x = frames[int(i)].as_rotvec()
        for _ in range(rounds):      # restarts: Nelder-Mead stalls on the kinks of h
            res = minimize(lambda v: -support(_E @ _rotation(v).T).sum(), x,
                           method='Nelder-Mead',
                           options={'xatol': 1e-12, 'fatol': 1e-15, 'maxiter': 5000})
            x = res.x
        best = max(best, -float(res.fun))
    return 2.0 / math.sqrt(3.0) * best


SMOOTH = [('cylinder', 2.0, 0.5, _support_cylinder), ('cylinder', 0.3, 1.0, _support_cylinder),
          ('cone', 2.0, 1.0, _support_cone), ('cone', 0.5, 1.5, _support_cone)]


@pytest.fixture(scope='module')
def numeric_optima():
    return {(k, h, r): numeric_prism_side(s(h, r)) for k, h, r, s in SMOOTH}


@pytest.mark.parametrize('kind, height, radius', [s[:3] for s in SMOOTH])
@pytest.mark.parametrize('sections', [12, 48, None])
def test_interval_holds_the_numeric_optimum(numeric_optima, kind, height, radius, sections):
    truth = numeric_optima[(kind, height, radius)]
    p = prim.make_primitive(kind, [height, radius])
    result = prim.plan_primitive(p, sections=sections)
    n = prim.DEFAULT_SECTIONS if sections is None else sections
    error = 1.0 / math.cos(math.pi / n) - 1.0
    assert result.opening * (1.0 - NUMERIC_TOL) <= truth <= result.upper_bound
    assert result.upper_bound >= result.opening * (1.0 + error)
    assert result.upper_bound <= result.opening * (1.0 + error) * (1.0 + 1e-9)
    assert not result.certified
    assert f'{n}-gon' in result.note


@pytest.mark.parametrize('kind, height, radius', [s[:3] for s in SMOOTH[::2]])
def test_interval_shrinks_as_sections_grow(kind, height, radius):
    p = prim.make_primitive(kind, [height, radius])
    results = [prim.plan_primitive(p, sections=n) for n in (12, 24, 48, 96)]
    widths = [r.upper_bound / r.opening - 1.0 for r in results]
    assert all(a > b for a, b in zip(widths, widths[1:])), widths
    # P_12 in P_24 in P_48 in P_96: the lower ends never fall.
    lows = [r.opening for r in results]
    assert all(a <= b * (1 + REL) for a, b in zip(lows, lows[1:])), lows


@pytest.mark.parametrize('kind', ['cylinder', 'cone'])
@pytest.mark.parametrize('sections', [12, 36])
def test_tessellation_brackets_the_solid(kind, sections):
    """P_N is in S (points on the surface) and S in P_N scaled by 1 / cos(pi / N)."""
    height, radius = 1.7, 0.8
    points, error = prim.primitive_points(prim.make_primitive(kind, [height, radius]),
                                          sections)
    assert error == pytest.approx(1.0 / math.cos(math.pi / sections) - 1.0, rel=1e-12)
    rim = np.hypot(points[:, 0], points[:, 1])
    on_rim = np.abs(np.abs(points[:, 2]) - height / 2) <= SURFACE_TOL
    assert on_rim.all()
    if kind == 'cylinder':
        assert len(points) == 2 * sections
        assert np.allclose(rim, radius, rtol=SURFACE_TOL)
    else:
        assert len(points) == sections + 1
        apex = points[:, 2] > 0
        assert apex.sum() == 1 and rim[apex][0] == 0.0
        assert np.allclose(rim[~apex], radius, rtol=SURFACE_TOL)
    # Dense samples of the solid's extreme set (rim circles, apex) inside the scaled hull.
    base = np.array([0.0, 0.0, -height / 2])
    scaled = base + (points - base) * (1.0 + error)
    planes = ConvexHull(scaled).equations
    t = np.linspace(0.0, 2 * np.pi, 20001)
    circle = np.column_stack([radius * np.cos(t), radius * np.sin(t)])
    tops = [height / 2] if kind == 'cylinder' else []
    samples = [np.column_stack([circle, np.full(len(t), z)]) for z in [-height / 2] + tops]
    samples.append(np.array([[0.0, 0.0, height / 2]]))
    samples = np.concatenate(samples)
    assert (samples @ planes[:, :3].T + planes[:, 3]).max() <= 1e-12
    # Without the stretch the rim sticks out of P_N: the factor is needed.
    planes = ConvexHull(points).equations
    assert (samples @ planes[:, :3].T + planes[:, 3]).max() > 1e-6


@pytest.mark.parametrize('sections', [12, 24, 48])
def test_sphere_tessellation_error_is_its_inradius(sections):
    points, error = prim.primitive_points(prim.make_primitive('sphere', [2.5]), sections)
    assert len(points) == 2 + (sections // 2 - 1) * sections
    assert np.allclose(np.linalg.norm(points, axis=1), 2.5, rtol=SURFACE_TOL)
    inradius = float(-ConvexHull(points).equations[:, 3].max())
    assert error == pytest.approx(2.5 / inradius - 1.0, rel=1e-9)


def test_default_sections_rule():
    n = prim.DEFAULT_SECTIONS
    assert n % 12 == 0
    assert 1.0 / math.cos(math.pi / n) - 1.0 <= prim.PRIMITIVE_REL_ERROR
    assert 1.0 / math.cos(math.pi / (n - 12)) - 1.0 > prim.PRIMITIVE_REL_ERROR
    for target in (1e-2, 1e-4, 3e-7):
        m = prim.sections_for(target)
        assert m % 12 == 0 and prim.ngon_error(m) <= target
        assert m == 12 or prim.ngon_error(m - 12) > target


def test_box_and_prism_points_are_their_vertices():
    box, error = prim.primitive_points(prim.make_primitive('box', [1.0, 2.0, 3.0]))
    assert error == 0.0 and len(box) == 8
    assert np.array_equal(np.unique(np.abs(box), axis=0), [[0.5, 1.0, 1.5]])
    tri = [[0.0, 0.0], [1.0, 0.0], [0.0, 2.0]]
    pts, error = prim.primitive_points(prim.make_primitive('prism', [4.0], tri))
    assert error == 0.0
    assert np.array_equal(pts, [[0, 0, -2], [1, 0, -2], [0, 2, -2], [0, 0, 2], [1, 0, 2],
                                [0, 2, 2]])


def test_primitive_equality_and_hash():
    tri = [[0.0, 0.0], [1.0, 0.0], [0.0, 2.0]]
    a = prim.make_primitive('prism', [4], tri)
    assert a == prim.make_primitive('PRISM', (4.0,), np.array(tri))
    assert hash(a) == hash(prim.make_primitive(5, [4.0], tri))
    assert a != prim.make_primitive('prism', [4.0], [[0, 0], [1, 0], [0, 3]])
    assert prim.make_primitive('sphere', [1]) != prim.make_primitive('sphere', [2])
    assert not a.polygon.flags.writeable


@pytest.mark.skipif(not CRITERION_SUPPORTED, reason=NO_CRITERION)
def test_plan_grasp_dispatches_primitives():
    p = prim.make_primitive('cylinder', [2.0, 0.5])
    try:
        theirs = plan_grasp(p)
    except InvalidShapeError:
        pytest.skip('plan_grasp does not take a Primitive yet')
    assert theirs.opening == pytest.approx(prim.plan_primitive(p).opening, rel=REL)


# ---- bad input: one line each -------------------------------------------------------------


BAD_PRIMITIVES = {
    'unknown kind': (('torus', [1.0]), 'unknown primitive type'),
    'type number': ((6, [1.0]), 'primitive type 6'),
    'bool type': ((True, [1.0]), 'unknown primitive type'),
    'too few': (('box', [1.0, 2.0]), 'takes 3 dimension'),
    'too many': (('sphere', [1.0, 2.0]), 'takes 1 dimension'),
    'none dims': (('cone', None), 'list of numbers'),
    'string dims': (('sphere', '1'), 'list of numbers'),
    'zero': (('cylinder', [0.0, 1.0]), 'cylinder height must be finite and > 0'),
    'negative': (('cone', [1.0, -2.0]), 'cone radius must be finite and > 0'),
    'nan': (('sphere', [float('nan')]), 'sphere radius must be finite'),
    'inf': (('box', [1.0, float('inf'), 1.0]), 'box y must be finite'),
    'not a number': (('box', [1.0, '2', 1.0]), 'box y must be a number'),
    'bool dim': (('sphere', [True]), 'sphere radius must be a number'),
    'prism no polygon': (('prism', [1.0]), 'needs a polygon'),
    'polygon on a box': (('box', [1, 1, 1], [[0, 0], [1, 0], [0, 1]]), 'only for a prism'),
    'two points': (('prism', [1.0], [[0, 0], [1, 0]]), 'at least 3 points'),
    'collinear': (('prism', [1.0], [[0, 0], [1, 1], [2, 2], [3, 3]]), 'collinear'),
    'coincident': (('prism', [1.0], [[1, 1]] * 3), 'collinear'),
    'polygon nan': (('prism', [1.0], [[0, 0], [1, 0], [0, float('nan')]]), 'point 2'),
    'polygon 3 columns': (('prism', [1.0], [[0, 0, 0], [1, 0, 0], [0, 1, 0]]), '(n, 2)'),
    'polygon ragged': (('prism', [1.0], [[0, 0], [1], [0, 1]]), '[x, y] points'),
}


@pytest.mark.parametrize('args, words', BAD_PRIMITIVES.values(), ids=BAD_PRIMITIVES.keys())
def test_make_primitive_refuses(args, words):
    with pytest.raises(InvalidShapeError) as info:
        prim.make_primitive(*args)
    _one_line(info, words)


def test_primitive_from_dict():
    tri = [[0, 0], [1, 0], [0, 1]]
    assert (pfiles.primitive_from_dict({'type': 'Cylinder', 'dimensions': [2, 0.5]})
            == prim.make_primitive('cylinder', [2.0, 0.5]))
    assert (pfiles.primitive_from_dict({'type': 5, 'dimensions': [1], 'polygon': tri})
            == prim.make_primitive('prism', [1.0], tri))


BAD_DICTS = {
    'list': ([1, 2], 'must be an object'),
    'no type': ({'dimensions': [1]}, 'no "type"'),
    'no dimensions': ({'type': 'sphere'}, 'no "dimensions"'),
    'unknown key': ({'type': 'sphere', 'dimensions': [1], 'radius': 1}, 'unknown primitive key'),
    'dimensions scalar': ({'type': 'sphere', 'dimensions': 1}, 'must be a list'),
    'polygon scalar': ({'type': 'prism', 'dimensions': [1], 'polygon': 3}, 'polygon'),
    'polygon row': ({'type': 'prism', 'dimensions': [1], 'polygon': [[0, 0], [1, 0], [1]]},
                    'polygon point 2'),
    'polygon bool': ({'type': 'prism', 'dimensions': [1],
                      'polygon': [[0, 0], [1, 0], [True, 1]]}, 'polygon point 2'),
    'type 0': ({'type': 0, 'dimensions': [1]}, 'primitive type 0'),
    'bad type': ({'type': 'cube', 'dimensions': [1]}, "unknown primitive type 'cube'"),
}


@pytest.mark.parametrize('data, words', BAD_DICTS.values(), ids=BAD_DICTS.keys())
def test_primitive_from_dict_refuses(data, words):
    with pytest.raises(InvalidShapeError) as info:
        pfiles.primitive_from_dict(data, source='x.json')
    _one_line(info, 'x.json: ', words)


BAD_PLANS = {
    'two fingers': ({'fingers': 2}, 'fingers=3'),
    'four fingers': ({'fingers': 4}, 'fingers'),
    'friction': ({'friction': -1.0}, 'friction'),
    'norm': ({'norm': 'l2'}, 'norm'),
    'criterion': ({'criterion': 'widest'}, 'criterion'),
    'sections 10': ({'sections': 10}, 'multiple of 12'),
    'sections 0': ({'sections': 0}, 'multiple of 12'),
    'sections float': ({'sections': 24.0}, 'multiple of 12'),
    'sections bool': ({'sections': True}, 'multiple of 12'),
    'sections huge': ({'sections': 12 * 10 ** 6}, 'points, more than'),
}


@pytest.mark.parametrize('kind, dims', [('sphere', [1.0]), ('cylinder', [1.0, 1.0])])
@pytest.mark.parametrize('kwargs, words', BAD_PLANS.values(), ids=BAD_PLANS.keys())
def test_plan_primitive_refuses(kind, dims, kwargs, words):
    with pytest.raises(InvalidParameterError) as info:
        prim.plan_primitive(prim.make_primitive(kind, dims), **kwargs)
    _one_line(info, words)


def test_not_a_primitive():
    for call in (prim.plan_primitive, prim.primitive_points):
        with pytest.raises(InvalidShapeError) as info:
            call(np.eye(3))
        _one_line(info, 'expected a Primitive')


# ---- files ---------------------------------------------------------------------------------


def test_load_primitive_files(tmp_path):
    tri = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]
    expected = prim.make_primitive('prism', [0.4], tri)
    (tmp_path / 'p.json').write_text(json.dumps({'type': 'PRISM', 'dimensions': [0.4],
                                                 'polygon': tri}))
    (tmp_path / 'p.yaml').write_text('type: prism\ndimensions: [0.4]\n'
                                     'polygon:\n  - [0, 0]\n  - [1, 0]\n  - [0, 1]\n')
    (tmp_path / 'p.yml').write_text('{type: 5, dimensions: [0.4], polygon: %s}' % tri)
    for name in ('p.json', 'p.yaml', 'p.yml'):
        assert pfiles.load_primitive(str(tmp_path / name)) == expected
        assert load_shape(str(tmp_path / name)) == expected
    assert pfiles.load_primitive(tmp_path / 'p.json') == expected      # a Path


def test_load_shape_json_points_unchanged(tmp_path):
    (tmp_path / 'a.json').write_text('[[0, 0], [1, 0], [0, 1]]')
    (tmp_path / 'b.json').write_text('{"points": [[0, 0], [1, 0], [0, 1]]}')
    for name in ('a.json', 'b.json'):
        assert np.array_equal(load_shape(str(tmp_path / name)), [[0, 0], [1, 0], [0, 1]])


@pytest.mark.parametrize('name, text, error, words', [
    ('bad.json', '{"type": "box", ', ShapeLoadError, 'invalid JSON'),
    ('bad.yaml', 'type: [box\n', ShapeLoadError, 'invalid YAML'),
    ('bad.yml', 'type: box\ndimensions: [1, 2]\n', InvalidShapeError, 'takes 3 dimension'),
    ('list.yaml', '- 1\n- 2\n', InvalidShapeError, 'must be an object'),
    ('empty.yaml', '', InvalidShapeError, 'got NoneType'),
    ('neg.json', '{"type": "sphere", "dimensions": [-1]}', InvalidShapeError, 'radius'),
    ('latin.yaml', b'type: \xff\n', ShapeLoadError, 'cannot read'),
])
def test_bad_primitive_files(tmp_path, name, text, error, words):
    path = tmp_path / name
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text)
    for load in (pfiles.load_primitive, load_shape):
        with pytest.raises(error) as info:
            load(str(path))
        _one_line(info, words)
        if error is InvalidShapeError:
            _one_line(info, f'{path}: ')


def test_load_primitive_refuses_paths(tmp_path):
    cases = [(str(tmp_path / 'none.yaml'), 'no such file'),
             (str(tmp_path), 'a primitive file must end in'),
             (str(tmp_path / 'x.txt'), 'a primitive file must end in'),
             (3, 'must be a path')]
    (tmp_path / 'dir.yaml').mkdir()
    cases.append((str(tmp_path / 'dir.yaml'), 'is a directory'))
    for path, words in cases:
        with pytest.raises(ShapeLoadError) as info:
            pfiles.load_primitive(path)
        _one_line(info, words)


# ---- parameterised smooth builtins ---------------------------------------------------------


def test_ellipse_parameters_honoured():
    pts = load_shape('builtin:ellipse:a=3,b=1,n=1024')
    assert pts.shape == (1024, 2)
    t = 2.0 * np.pi * np.arange(1024) / 1024
    assert np.allclose(pts, np.column_stack([3.0 * np.cos(t), np.sin(t)]), atol=1e-15)
    tall = load_shape('builtin:ellipse:a=0.5,b=4,n=7')          # a < b is allowed
    assert tall.shape == (7, 2)
    assert np.allclose((tall[:, 0] / 0.5) ** 2 + (tall[:, 1] / 4) ** 2, 1.0, atol=1e-14)
    assert np.array_equal(load_shape('builtin:ellipse:b=1.0'), load_shape('builtin:ellipse'))


def test_builtin_defaults_unchanged():
    t = 2.0 * np.pi * np.arange(256) / 256
    assert np.array_equal(load_shape('builtin:ellipse'),
                          np.column_stack([2.0 * np.cos(t), np.sin(t)]))
    assert np.array_equal(load_shape('builtin:circle'), np.column_stack([np.cos(t), np.sin(t)]))
    mesh = load_shape('builtin:ellipsoid')
    reference = trimesh.creation.icosphere(subdivisions=3, radius=1.0)
    assert isinstance(mesh, trimesh.Trimesh) and len(mesh.vertices) == 642
    assert np.array_equal(mesh.vertices, reference.vertices * [1.5, 1.0, 0.6])
    again = load_shape('builtin:ellipsoid:a=1.5,b=1,c=0.6')
    assert np.array_equal(again.vertices, mesh.vertices)
    for name in list(BUILTINS_2D) + list(BUILTINS_3D):
        load_shape(f'builtin:{name}')


def test_circle_and_ellipsoid_parameters_honoured():
    circle = load_shape('builtin:circle:r=2.5,n=12')
    assert circle.shape == (12, 2)
    assert np.allclose(np.hypot(circle[:, 0], circle[:, 1]), 2.5, rtol=1e-15)
    assert np.allclose(np.arctan2(circle[:, 1], circle[:, 0]) % (2 * np.pi),
                       2 * np.pi * np.arange(12) / 12, atol=1e-12)
    pts = load_shape('builtin:ellipsoid:a=1.5,b=1,c=0.6,n=4000')
    assert pts.shape == (4000, 3)
    assert np.allclose(((pts / [1.5, 1.0, 0.6]) ** 2).sum(axis=1), 1.0, atol=1e-12)
    assert np.allclose(np.abs(pts).max(axis=0), [1.5, 1.0, 0.6], rtol=1e-2)
    small = load_shape('builtin:ellipsoid:c=2,n=4')
    assert small.shape == (4, 3)
    assert plan_grasp(small).outer_side > 0


def test_builtin_help_lists_parameters():
    text = builtin_help()
    assert 'ellipse[:a,b,n]' in text and 'circle[:r,n]' in text
    assert 'ellipsoid[:a,b,c,n]' in text and 'square' in text and '3-D:' in text
    assert set(BUILTIN_PARAMETERS) <= set(BUILTINS_2D) | set(BUILTINS_3D)


BAD_BUILTINS = {
    'empty list': ('ellipse:', 'empty parameter list'),
    'unknown key': ('ellipse:a=3,q=1', "unknown parameter 'q'"),
    'key of another': ('circle:a=1', "unknown parameter 'a'"),
    'no equals': ('ellipse:a', "'a' is not key=value"),
    'no key': ('ellipse:=3', 'is not key=value'),
    'twice': ('ellipse:a=1,a=2', "'a' given twice"),
    'zero': ('ellipse:b=0', "'b' must be finite and > 0"),
    'negative': ('circle:r=-1', "'r' must be finite and > 0"),
    'nan': ('ellipsoid:c=nan', "'c' must be finite and > 0"),
    'inf': ('ellipse:a=inf', "'a' must be finite and > 0"),
    'text': ('ellipse:a=big', "'a' must be a number"),
    'n float': ('ellipse:n=10.5', "'n' must be an integer"),
    'n exponent': ('ellipsoid:n=1e3', "'n' must be an integer"),
    'n small 2-D': ('ellipse:n=2', "'n' must be from 3"),
    'n small 3-D': ('ellipsoid:n=3', "'n' must be from 4"),
    'n large': (f'circle:n={MAX_BUILTIN_POINTS + 1}', f'to {MAX_BUILTIN_POINTS}'),
    'no parameters': ('cube:a=1', "'cube' takes no parameters"),
    'unknown name': ('blob:a=1', 'unknown builtin'),
}


@pytest.mark.parametrize('spec, words', BAD_BUILTINS.values(), ids=BAD_BUILTINS.keys())
def test_bad_builtin_parameters(spec, words):
    with pytest.raises(ShapeLoadError) as info:
        load_shape(f'builtin:{spec}')
    _one_line(info, words)


def test_degenerate_error_types_stay_distinct():
    """Primitive checks raise InvalidShapeError, never a planner DegenerateShapeError."""
    assert not issubclass(InvalidShapeError, DegenerateShapeError)
    with pytest.raises(InvalidShapeError):
        prim.make_primitive('prism', [1.0], [[0, 0], [0, 0], [0, 0]])
