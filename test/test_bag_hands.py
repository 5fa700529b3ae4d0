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

"""``grasp-planner bag`` with the hand options (issue 15): candidates and infeasible shapes."""

from bag_helpers import polygon_msg, POLYGON_TOPIC, read_bag, Record, write_bag
from geometry_msgs.msg import PoseArray
from grasp_planner_ros import plan_grasp
from grasp_planner_ros.cli import main as cli_main
from grasp_planner_ros.ros.bagio import POLYGON_TYPE
import numpy as np
from oracles import min_width_oracle
from rclpy.serialization import deserialize_message, serialize_message
from visualization_msgs.msg import Marker, MarkerArray


def _polygon(rng, count=12):
    angles = np.sort(rng.uniform(0.0, 2.0 * np.pi, count))
    radii = rng.uniform(0.8, 1.2, count)
    pts = np.column_stack([0.05 * radii * np.cos(angles), 0.03 * radii * np.sin(angles)])
    return pts.astype(np.float32).astype(np.float64)


def _diameter(pts):
    return max(np.linalg.norm(p - q) for p in pts for q in pts)


def test_bag_candidates_and_max_opening(tmp_path, capsys):
    rng = np.random.default_rng(31)
    small, large = _polygon(rng), 3.0 * _polygon(rng)
    # An opening every double normal of the small polygon fits, none of the large one.
    limit = float(0.5 * (_diameter(small) + min_width_oracle(large)))
    assert _diameter(small) < limit < min_width_oracle(large)
    stamps = [1_000, 2_000, 3_000, 4_000]
    shapes = [small, large, large, small]
    records = [Record(POLYGON_TOPIC, POLYGON_TYPE, t,
                      bytes(serialize_message(polygon_msg(s, 'obj', t))))
               for t, s in zip(stamps, shapes)]
    write_bag(tmp_path / 'in', 'mcap', records)
    status = cli_main(['bag', str(tmp_path / 'in'), str(tmp_path / 'out'), '--fingers', '2',
                       '--candidates', '3', f'--max-opening={limit!r}', '--quiet'])
    out = capsys.readouterr()
    assert status == 0, out.err
    expect_large = plan_grasp(large, fingers=2, max_opening=limit, candidates=3)
    assert not expect_large.feasible
    assert 'planned 4, rejected 0, no feasible grasp 2' in out.out
    assert f'no feasible grasp (2): {expect_large.reason}' in out.out
    assert out.err.count('no feasible grasp') == 1          # once per shape
    written = read_bag(tmp_path / 'out')

    def at(suffix, stamp):
        return [r for r in written if r.topic == POLYGON_TOPIC + suffix and r.stamp == stamp]
    expect_small = plan_grasp(small, fingers=2, max_opening=limit, candidates=3)
    assert expect_small.feasible and len(expect_small.candidates) >= 2
    for stamp, shape in zip(stamps, shapes):
        contacts = deserialize_message(at('/grasp_contacts', stamp)[0].data, PoseArray)
        ranked = deserialize_message(at('/grasp_candidates', stamp)[0].data, PoseArray)
        markers = deserialize_message(at('/grasp_markers', stamp)[0].data, MarkerArray)
        if shape is large:
            assert contacts.poses == [] and ranked.poses == []
            assert at('/grasp_pose', stamp) == []
            assert [m.action for m in markers.markers] == [Marker.DELETEALL]
            continue
        assert len(contacts.poses) == 2 and len(at('/grasp_pose', stamp)) == 1
        assert len(ranked.poses) == len(expect_small.candidates)
        for got, want in zip(ranked.poses, expect_small.candidates):
            position = [got.position.x, got.position.y, got.position.z]
            np.testing.assert_allclose(position, want.grasp_pose[0], atol=1e-12)
            assert want.chord_length <= limit


def test_bag_refuses_bad_hand_option(tmp_path, capsys):
    write_bag(tmp_path / 'in', 'mcap', [])
    status = cli_main(['bag', str(tmp_path / 'in'), str(tmp_path / 'out'),
                       '--min-opening=0.2', '--max-opening=0.1', '--fingers', '2'])
    err = capsys.readouterr().err
    assert status == 2 and 'greater than max_opening' in err and 'Traceback' not in err
    assert not (tmp_path / 'out').exists()
