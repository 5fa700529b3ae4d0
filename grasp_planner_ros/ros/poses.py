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
Poses as messages: finger frames (``grasp_contacts``) and the hand pose (``grasp_pose``).

Finger poses: position = contact point, +x along the finger's push direction (the inward
normal), +z along the grip-plane normal, +y = z cross x.  The hand pose is
:func:`grasp_planner_ros.core.pose.hand_frame`; the ranked alternatives
(``grasp_candidates``) are a PoseArray of such hand poses, best first.  Rotations go
through the core's quaternion functions (:mod:`grasp_planner_ros.core.pose`).
"""

from geometry_msgs.msg import Point, Pose, PoseArray, PoseStamped, Quaternion
import numpy as np

from ..core.pose import frame_from_axes, matrix_from_quaternion, quaternion_from_matrix

__all__ = ['pose_from_frame', 'pose_from_quaternion', 'frame_from_pose', 'grasp_from_poses',
           'finger_frame', 'hand_pose', 'candidate_poses']


def pose_from_quaternion(position, quaternion):
    """Return a ``geometry_msgs/Pose`` from a (3,) position and an (x, y, z, w) quaternion."""
    p, q = position, quaternion
    return Pose(position=Point(x=float(p[0]), y=float(p[1]), z=float(p[2])),
                orientation=Quaternion(x=float(q[0]), y=float(q[1]), z=float(q[2]),
                                       w=float(q[3])))


def pose_from_frame(position, rotation):
    """Return a ``geometry_msgs/Pose`` from a (3,) position and a (3, 3) rotation matrix."""
    return pose_from_quaternion(position, quaternion_from_matrix(rotation))


def frame_from_pose(pose):
    """Return ``(position (3,), rotation (3, 3))`` of a ``geometry_msgs/Pose``."""
    o = pose.orientation
    position = np.array([pose.position.x, pose.position.y, pose.position.z])
    return position, matrix_from_quaternion((o.x, o.y, o.z, o.w))


def grasp_from_poses(msg):
    """Return ``(contacts, push_directions, grip_normals)``, each (k, 3), of a PoseArray."""
    frames = [frame_from_pose(p) for p in msg.poses]
    contacts = np.array([f[0] for f in frames]).reshape(-1, 3)
    rotations = np.array([f[1] for f in frames]).reshape(-1, 3, 3)
    return contacts, rotations[:, :, 0], rotations[:, :, 2]


def hand_pose(result, header):
    """Return the ``geometry_msgs/PoseStamped`` of ``result.grasp_pose`` in *header*'s frame."""
    position, quaternion = result.grasp_pose
    return PoseStamped(header=header, pose=pose_from_quaternion(position, quaternion))


def candidate_poses(result, header):
    """
    Return the ``geometry_msgs/PoseArray`` of the hand poses of *result*'s ranked grasps.

    ``result.candidates`` best first (its first is *result* itself), or *result* alone when
    no alternatives were asked for; empty when *result* is infeasible.  Each grasp must be in
    *header*'s frame with its grip normal (``prism_axis``), as the node's results are.
    """
    msg = PoseArray(header=header)
    if not result.feasible:
        return msg
    for grasp in result.candidates or (result,):
        msg.poses.append(pose_from_quaternion(*grasp.grasp_pose))
    return msg


def finger_frame(push, grip_normal):
    """
    Return the (3, 3) rotation with columns x = push (made normal to z), y, z = grip_normal.

    Raises
    ------
    DegenerateShapeError
        If the push direction is parallel to the grip normal, or the grip normal is zero or
        not finite.

    """
    return frame_from_axes(push, grip_normal, 'finger push direction')
