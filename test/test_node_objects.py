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
The node's object inputs and the ``criterion`` parameter, on real rclpy and Fast DDS.

``object_primitive`` (shape_msgs/SolidPrimitive), ``object_marker`` (visualization_msgs
Marker TRIANGLE_LIST) and section 5.1's inscribed criterion, each checked against the core
planning the same shape directly.
"""

import itertools
import json

from geometry_msgs.msg import Point, Point32, Pose, Quaternion, Vector3
from grasp_planner_ros import plan_grasp
from grasp_planner_ros.core.primitives import make_primitive
from grasp_planner_ros.ros.conversions import polygon_from_points
from grasp_planner_ros.ros.poses import grasp_from_poses
import numpy as np
from rcl_interfaces.msg import Log
from rclpy.qos import QoSProfile
from ros_helpers import header, TIMEOUT
from scipy.spatial.transform import Rotation
from shape_msgs.msg import SolidPrimitive
from visualization_msgs.msg import Marker

#: An irregular convex heptagon in the xy-plane, float32-exact (Point32 stores float32).
HEPTAGON = np.array([[1.0, 0.0], [0.7, 0.6], [0.0, 0.9], [-0.8, 0.5], [-1.0, -0.2],
                     [-0.3, -0.9], [0.6, -0.7]]).astype(np.float32).astype(np.float64)


def _same_contacts(poses_msg, contacts, atol):
    got = grasp_from_poses(poses_msg)[0]
    return min(np.abs(got[list(p)] - contacts).max()
               for p in itertools.permutations(range(len(got)))) <= atol


def _wait_latest(probe, predicate):
    """Wait until the latest PoseArray satisfies *predicate*; return it."""
    assert probe.wait_for(lambda: bool(probe.poses) and predicate(probe.poses[-1])), \
        'no matching grasp_contacts'
    return probe.poses[-1]


def test_solid_primitive_is_planned_in_mesh_frame_id(start):
    node, probe = start(mesh_frame_id='table')
    probe.primitive_pub.publish(SolidPrimitive(type=SolidPrimitive.BOX,
                                               dimensions=[0.3, 0.2, 0.1]))
    expected = plan_grasp(make_primitive('box', (0.3, 0.2, 0.1))).contacts
    poses = _wait_latest(probe, lambda m: m.header.frame_id == 'table')
    assert _same_contacts(poses, expected, atol=1e-9)
    small = (HEPTAGON * 0.1).astype(np.float32).astype(np.float64)
    prism = SolidPrimitive(type=SolidPrimitive.PRISM, dimensions=[0.2])
    prism.polygon.points = [Point32(x=float(x), y=float(y)) for x, y in small]
    probe.primitive_pub.publish(prism)
    expected = plan_grasp(make_primitive('prism', (0.2,), small)).contacts
    _wait_latest(probe, lambda m: _same_contacts(m, expected, atol=1e-12))


def _marker(points, kind=Marker.TRIANGLE_LIST):
    msg = Marker(header=header('camera', 301), type=kind, action=Marker.ADD)
    msg.scale = Vector3(x=2.0, y=0.5, z=1.5)
    quat = Rotation.from_euler('zyx', [0.3, -0.4, 0.9]).as_quat()
    msg.pose = Pose(position=Point(x=0.1, y=-0.2, z=0.3),
                    orientation=Quaternion(x=quat[0], y=quat[1], z=quat[2], w=quat[3]))
    msg.points = [Point(x=float(x), y=float(y), z=float(z)) for x, y, z in points]
    return msg


def test_triangle_list_marker_is_planned_through_its_scale_and_pose(start):
    node, probe = start()
    # Twelve irregular points as four triangles (only the vertices matter to the planner).
    points = np.random.default_rng(3).normal(size=(12, 3)) * [0.05, 0.03, 0.02]
    msg = _marker(points)
    probe.marker_pub.publish(msg)
    # Independent transform: scale each axis, then rotate and translate by the pose.
    rot = Rotation.from_quat([msg.pose.orientation.x, msg.pose.orientation.y,
                              msg.pose.orientation.z, msg.pose.orientation.w])
    world = rot.apply(points * [2.0, 0.5, 1.5]) + [0.1, -0.2, 0.3]
    poses = probe.wait_poses(301)
    assert poses is not None and poses.header.frame_id == 'camera'
    assert _same_contacts(poses, plan_grasp(world).contacts, atol=1e-9)


def test_other_marker_types_are_refused_with_a_warning(start):
    node, probe = start()
    logs = probe.collect(Log, '/rosout', QoSProfile(depth=100))
    probe.marker_pub.publish(_marker(np.zeros((3, 3)), kind=Marker.CUBE))
    assert probe.wait_for(lambda: node.stats.rejected.get('InvalidShapeError', 0) == 1)
    assert probe.wait_for(lambda: any('TRIANGLE_LIST' in m.msg and 'CUBE' in m.msg
                                      for m in logs)), 'no warning naming the type'
    assert not probe.poses
    bad = SolidPrimitive(type=SolidPrimitive.SPHERE, dimensions=[-1.0])
    probe.primitive_pub.publish(bad)
    assert probe.wait_for(lambda: sum(node.stats.rejected.values()) == 2)
    assert not probe.poses


def test_criterion_parameter_switches_to_the_inscribed_triangle(start):
    node, probe = start(criterion='inscribed')
    probe.polygon_pub.publish(polygon_from_points(HEPTAGON, header('f', 311)))
    poses = probe.wait_poses(311)
    assert poses is not None
    expected = plan_grasp(HEPTAGON, criterion='inscribed')
    lifted = np.column_stack([expected.contacts, np.zeros(3)])
    assert _same_contacts(poses, lifted, atol=1e-9)
    reply = probe.plan()
    assert reply.success, reply.message
    data = json.loads(reply.message)
    assert data['criterion'] == 'inscribed'
    assert data['inscribed_side'] == expected.inscribed_side
    assert data['q_inplane'] == expected.q_inplane > 0.0


def test_bad_criterion_values_are_refused_by_name(start):
    node, probe = start()
    results = probe.set_parameters(criterion='largest')
    assert results is not None and not results[0].successful
    assert 'criterion' in results[0].reason and 'largest' in results[0].reason
    # Set one by one: fingers 2 is taken, then criterion 'inscribed' is refused with it.
    results = probe.set_parameters(fingers=2, criterion='inscribed')
    assert results[0].successful and not results[1].successful
    assert 'needs fingers=3' in results[1].reason
    assert (node.config.fingers, node.config.criterion) == (2, 'circumscribed')
    assert probe.set_parameters(fingers=3)[0].successful
    results = probe.set_parameters(criterion='INSCRIBED')
    assert results[0].successful
    assert probe.wait_for(lambda: node.config.criterion == 'inscribed', TIMEOUT)
    results = probe.set_parameters(fingers=2)
    assert not results[0].successful and 'fingers=3' in results[0].reason
    assert node.config.fingers == 3
