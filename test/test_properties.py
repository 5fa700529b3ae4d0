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

"""Property tests: rigid motions and scaling act on plans as geometry says they must."""

import warnings

from grasp_planner_ros import (DegenerateShapeError, InvalidParameterError, InvalidShapeError,
                               plan_grasp)
from hypothesis import given, HealthCheck, settings, strategies as st
import numpy as np
from oracles import random_star
import pytest


SETTINGS = settings(max_examples=60, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow])


def _rotation(angle):
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s], [s, c]])


shapes = st.builds(lambda seed, count: random_star(np.random.default_rng(seed), count),
                   st.integers(0, 10_000), st.integers(3, 40))


@SETTINGS
@given(pts=shapes, angle=st.floats(0, 2 * np.pi), shift=st.tuples(
    st.floats(-1e3, 1e3), st.floats(-1e3, 1e3)), fingers=st.sampled_from([2, 3]),
    norm=st.sampled_from(['l1', 'linf']), mu=st.floats(0.0, 2.0))
def test_rigid_motion_invariance(pts, angle, shift, fingers, norm, mu):
    rot = _rotation(angle)
    moved = pts @ rot.T + np.array(shift)
    a = plan_grasp(pts, fingers=fingers, friction=mu, norm=norm)
    b = plan_grasp(moved, fingers=fingers, friction=mu, norm=norm)
    size = a.chord_length if fingers == 2 else a.outer_side
    scale = float(np.abs(moved).max())
    if fingers == 2:
        assert b.chord_length == pytest.approx(a.chord_length, rel=1e-9)
    else:
        assert b.outer_side == pytest.approx(a.outer_side, rel=1e-9)
    assert b.q1 == pytest.approx(a.q1, rel=1e-7, abs=1e-9)
    assert b.q2 == pytest.approx(a.q2, rel=1e-7, abs=1e-9 * size)
    assert b.force_closure == a.force_closure
    # The optimum can be non-unique (symmetric shapes); when the contacts map onto each
    # other, the grip center must follow the motion too.
    mapped = a.contacts @ rot.T + np.array(shift)
    if np.allclose(np.sort(mapped, axis=0), np.sort(b.contacts, axis=0),
                   atol=1e-9 * scale):
        assert np.allclose(a.grip_center @ rot.T + np.array(shift), b.grip_center,
                           atol=1e-7 * scale)


@SETTINGS
@given(pts=shapes, factor=st.floats(1e-6, 1e6), fingers=st.sampled_from([2, 3]),
       norm=st.sampled_from(['l1', 'linf']), mu=st.floats(0.05, 2.0))
def test_scaling(pts, factor, fingers, norm, mu):
    a = plan_grasp(pts, fingers=fingers, friction=mu, norm=norm)
    b = plan_grasp(pts * factor, fingers=fingers, friction=mu, norm=norm)
    if fingers == 2:
        assert b.chord_length == pytest.approx(a.chord_length * factor, rel=1e-9)
    else:
        assert b.outer_side == pytest.approx(a.outer_side * factor, rel=1e-9)
    assert b.q1 == pytest.approx(a.q1, rel=1e-7, abs=1e-12)      # Q1 is scale-free
    assert b.q2 == pytest.approx(a.q2 * factor, rel=1e-7, abs=1e-12 * factor)


finite = st.floats(-10, 10)


@SETTINGS
@given(pts=st.lists(st.tuples(finite, finite), min_size=3, max_size=12),
       bad=st.sampled_from([np.nan, np.inf, -np.inf]), row=st.integers(0, 11))
def test_non_finite_coordinates_raise(pts, bad, row):
    arr = np.array(pts)
    arr[row % len(arr), row % 2] = bad
    with pytest.raises(InvalidShapeError, match='NaN or infinite'):
        plan_grasp(arr)


@pytest.mark.parametrize('offset', [1.0, 1e3, 1e6])
def test_collinear_points_far_from_the_origin_raise(offset):
    # Centring leaves only the offset's rounding as area; it must not pass for a triangle
    # (hypothesis found x = 0, y = 1, steps of 9.8e-9), while a real one that size plans.
    step = 1e-8 * offset
    line = np.array([[offset + t * step, offset + t * step] for t in (0.0, 1.0, 2.0)])
    with pytest.raises(DegenerateShapeError, match='collinear'):
        plan_grasp(line)
    triangle = line + np.array([[0.0, 0.0], [0.0, 0.0], [0.0, 3 * step]])
    assert plan_grasp(triangle, fingers=3).outer_side > 0.0


def test_huge_finite_coordinates_are_not_mistaken_for_infinite():
    # Their sum overflows, which must not be read as a non-finite input (nor warn), while the
    # row of a real infinity is still named.
    from grasp_planner_ros.core.validation import as_point_array
    huge = np.array([[1e308, 1e308], [1e308, -1e308], [-1e308, 1e308], [1.7e308, 1e308]])
    with warnings.catch_warnings():
        warnings.simplefilter('error')
        assert as_point_array(huge) is not None
    huge[2, 1] = np.inf
    with pytest.raises(InvalidShapeError, match=r'NaN or infinite coordinate \(row 2\)'):
        as_point_array(huge)


@SETTINGS
@given(x=finite, y=finite, dx=finite, dy=finite,
       ts=st.lists(finite, min_size=3, max_size=20))
def test_collinear_points_raise(x, y, dx, dy, ts):
    pts = np.array([[x + t * dx, y + t * dy] for t in ts])
    with pytest.raises(DegenerateShapeError):
        plan_grasp(pts)


@SETTINGS
@given(fingers=st.one_of(st.integers(-5, 10).filter(lambda f: f not in (2, 3)),
                         st.just(2.5), st.just('3'), st.just(True)))
def test_bad_fingers_raise(fingers):
    with pytest.raises(InvalidParameterError, match='fingers'):
        plan_grasp(np.eye(3)[:, :2], fingers=fingers)


@SETTINGS
@given(mu=st.one_of(st.floats(max_value=-1e-12), st.just(np.nan), st.just(np.inf),
                    st.just('0.5'), st.none()))
def test_bad_friction_raises(mu):
    with pytest.raises(InvalidParameterError, match='friction'):
        plan_grasp(np.eye(3)[:, :2], friction=mu)


@SETTINGS
@given(norm=st.text(max_size=6).filter(lambda s: s.lower() not in ('l1', 'linf')))
def test_bad_norm_raises(norm):
    with pytest.raises(InvalidParameterError, match='norm'):
        plan_grasp(np.eye(3)[:, :2], norm=norm)


@pytest.mark.parametrize('bad', [np.zeros((3,)), np.zeros((3, 4)), np.zeros((0, 2)),
                                 [['a', 'b'], ['c', 'd'], ['e', 'f']], np.zeros((2, 2, 2))])
def test_bad_arrays_raise(bad):
    with pytest.raises(InvalidShapeError):
        plan_grasp(bad)
