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

"""plan_grasp's hand options: validation, frames, infeasible answers, candidates, the CLI."""

import json
import math
import subprocess
import sys

from grasp_planner_ros import InvalidParameterError, make_primitive, plan_grasp
from grasp_planner_ros.core.hand import check_hand, contact_distance
import numpy as np
import pytest

#: A 4 x 2 rectangle: its double normals are easy to list by hand.
RECT = np.array([[0.0, 0.0], [4.0, 0.0], [4.0, 2.0], [0.0, 2.0]])


@pytest.mark.parametrize('kwargs, message', [
    ({'min_opening': -1.0}, 'min_opening must be'),
    ({'max_opening': float('nan')}, 'max_opening must be'),
    ({'min_opening': 3.0, 'max_opening': 2.0}, 'greater than max_opening'),
    ({'support_plane': [0.0, 0.0, 1.0]}, 'support_plane'),
    ({'support_plane': [0.0, 0.0, 0.0, 1.0]}, 'zero-length normal'),
    ({'clearance': 0.1}, 'needs a support_plane'),
    ({'clearance': -0.1, 'support_plane': [0, 0, 1, 0]}, 'clearance must be'),
    ({'candidates': 0}, 'candidates must be'),
    ({'candidates': 2.5}, 'candidates must be'),
    ({'approach': [0.0, 0.0, 0.0]}, 'approach must be'),
    ({'approach': [0.0, 1.0]}, 'approach must be'),
    ({'torsional_friction': -0.01}, 'torsional_friction must be'),
    ({'max_span': 0.1}, 'max_span limits three-finger'),
])
def test_bad_hand_options_are_one_line(kwargs, message):
    cube = np.array(np.meshgrid([0, 1], [0, 1], [0, 1])).reshape(3, -1).T.astype(float)
    with pytest.raises(InvalidParameterError, match=message) as info:
        plan_grasp(cube, fingers=2, **kwargs)
    assert '\n' not in str(info.value)


def test_limits_of_the_other_finger_count_are_refused():
    with pytest.raises(InvalidParameterError, match='use max_span'):
        plan_grasp(RECT, fingers=3, max_opening=1.0)
    with pytest.raises(InvalidParameterError, match="'circumscribed' only"):
        plan_grasp(RECT, fingers=3, criterion='inscribed', candidates=2)


def test_a_plane_of_the_wrong_dimension_names_the_expected_form():
    with pytest.raises(InvalidParameterError, match=r'\[a, b, d\] for a 2-D shape'):
        plan_grasp(RECT, fingers=2, support_plane=[0, 0, 1, 0])


def test_explicit_no_limit_values_give_todays_answer():
    rng = np.random.default_rng(3)
    for points in (rng.normal(size=(40, 2)), rng.normal(size=(60, 3))):
        plain = plan_grasp(points).to_dict()
        same = plan_grasp(points, min_opening=None, max_opening=math.inf,
                          max_span=math.inf, support_plane=None, clearance=0.0,
                          candidates=1).to_dict()
        plain.pop('elapsed_ms')
        same.pop('elapsed_ms')
        assert plain == same


def test_rectangle_opening_range_picks_the_longest_double_normal_inside():
    # Double normals of a 4 x 2 rectangle: the diagonals (sqrt 20), the long sides' pair
    # (width 2, taken at the middle of the overlap) and the short sides' pair (width 4).
    result = plan_grasp(RECT, fingers=2, max_opening=3.0)
    assert result.feasible and result.chord_length == pytest.approx(2.0, rel=1e-12)
    assert result.contacts[:, 0] == pytest.approx([2.0, 2.0])     # middle of the overlap
    result = plan_grasp(RECT, fingers=2, min_opening=3.0, max_opening=4.2)
    assert result.chord_length == pytest.approx(4.0, rel=1e-12)
    assert plan_grasp(RECT, fingers=2).chord_length == pytest.approx(math.sqrt(20.0))


def test_infeasible_is_an_answer_naming_the_limit_and_nearest_value():
    result = plan_grasp(RECT, fingers=2, max_opening=1.5)
    assert not result.feasible and result.opening is None
    assert 'max_opening' in result.reason and '2' in result.reason
    data = result.to_dict()
    assert data['feasible'] is False and data['reason'] == result.reason
    assert 'contacts' not in data
    assert json.loads(json.dumps(data)) == data


def test_flat_3d_input_sees_the_plane_in_its_own_frame():
    # The rectangle tilted into 3-D, and a table plane through its lower long side: the
    # contacts must keep the clearance above the tilted table, as in the plane itself.
    angle = 0.4
    rot = np.array([[1.0, 0.0, 0.0],
                    [0.0, math.cos(angle), -math.sin(angle)],
                    [0.0, math.sin(angle), math.cos(angle)]])
    offset = np.array([10.0, -3.0, 2.0])
    points3 = np.column_stack([RECT, np.zeros(4)]) @ rot.T + offset
    normal3 = rot @ np.array([0.0, 1.0, 0.0])
    plane3 = list(normal3) + [-float(normal3 @ offset) - 0.5]   # y_plane >= 0.5
    flat = plan_grasp(points3, fingers=2, support_plane=plane3, clearance=0.25)
    planar = plan_grasp(RECT, fingers=2, support_plane=[0.0, 1.0, -0.5], clearance=0.25)
    assert flat.feasible and planar.feasible
    assert flat.chord_length == pytest.approx(planar.chord_length, rel=1e-12)
    heights = flat.contacts @ normal3 + plane3[3]
    assert np.all(heights >= 0.25 - 1e-9)
    back = (flat.contacts - offset) @ rot
    assert back[:, :2] == pytest.approx(planar.contacts, abs=1e-9)


def test_candidates_are_ranked_distinct_and_led_by_the_optimum():
    rng = np.random.default_rng(11)
    points = rng.normal(size=(30, 2))
    best = plan_grasp(points, fingers=3)
    ranked = plan_grasp(points, fingers=3, candidates=4)
    assert ranked.outer_side == pytest.approx(best.outer_side, rel=1e-12)
    assert ranked.candidates[0].outer_side == ranked.outer_side
    sizes = [c.outer_side for c in ranked.candidates]
    assert sizes == sorted(sizes, reverse=True) and 2 <= len(sizes) <= 4
    radius = float(np.max(np.linalg.norm(points - points.mean(axis=0), axis=1)))
    for i, a in enumerate(ranked.candidates):
        for b in ranked.candidates[:i]:
            assert contact_distance(a.contacts, b.contacts) >= 0.1 * radius * (1 - 1e-12)
    # The bound is over all feasible grasps: it certifies the best, not the alternatives.
    assert ranked.certified and ranked.upper_bound == pytest.approx(best.outer_side)
    for alt in ranked.candidates[1:]:
        assert alt.upper_bound == ranked.upper_bound
        assert alt.certified == (alt.outer_side >= ranked.outer_side * (1 - 1e-9))
    data = ranked.to_dict()
    assert len(data['candidates']) == len(sizes) and 'candidates' not in data['candidates'][0]


def test_box_primitive_in_an_eight_centimetre_jaw():
    # A 15 x 6 x 4 cm box: the jaw cannot span 15 cm or the 16.6 cm diagonals; the longest
    # double normal under 8 cm joins two opposite edges across the 6 x 4 cross-section.
    box = make_primitive('box', [0.15, 0.06, 0.04])
    result = plan_grasp(box, fingers=2, max_opening=0.08)
    assert result.feasible and result.dimension == 3
    assert result.chord_length == pytest.approx(math.hypot(0.06, 0.04), rel=1e-12)
    on_table = plan_grasp(box, fingers=2, max_opening=0.08, support_plane=[0, 0, 1, 0.02],
                          clearance=0.005)
    assert on_table.feasible
    assert np.all(on_table.contacts[:, 2] >= -0.02 + 0.005 - 1e-12)


def test_hand_validation_is_the_planners():
    hand = check_hand(3, 2, 1.0, max_opening=0.08, support_plane=[0, 0, 2, 0.2],
                      clearance=0.01, candidates=3)
    assert hand.constrained and hand.candidates == 3
    assert hand.limits.plane_normal == pytest.approx([0.0, 0.0, 1.0])
    assert hand.limits.plane_offset == pytest.approx(0.1 - 0.01)
    assert hand.approach == pytest.approx([0.0, 0.0, -1.0])


def _cli(*args):
    return subprocess.run([sys.executable, '-m', 'grasp_planner_ros.cli', 'plan', *args],
                          capture_output=True, text=True, timeout=300)


def test_cli_infeasible_exits_zero_with_the_reason():
    run = _cli('builtin:square', '--fingers', '2', '--max-opening', '0.01', '--format', 'json')
    assert run.returncode == 0, run.stderr
    data = json.loads(run.stdout)
    assert data['feasible'] is False and 'max_opening' in data['reason']


def test_cli_bad_limit_exits_two_with_one_line():
    run = _cli('builtin:square', '--fingers', '2', '--min-opening', '2', '--max-opening', '1')
    assert run.returncode == 2
    assert run.stderr.strip().count('\n') == 0 and 'max_opening' in run.stderr


def test_cli_candidates_json():
    run = _cli('builtin:star', '--candidates', '3', '--format', 'json')
    assert run.returncode == 0, run.stderr
    data = json.loads(run.stdout)
    assert data['feasible'] is True and 1 <= len(data['candidates']) <= 3
    assert data['candidates'][0]['outer_side'] == data['outer_side']
