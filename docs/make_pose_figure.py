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
Draw the pose figures of docs/node.md.

``pose_convention.png``: the finger poses (``grasp_contacts``) of a polygon grasp;
``hand_pose.png``: the hand pose (``grasp_pose``) of a two- and a three-finger grasp.
"""

import os

from grasp_planner_ros.ros.conversions import plan_from_message, polygon_from_points
from grasp_planner_ros.ros.params import PlannerConfig
from grasp_planner_ros.ros.poses import frame_from_pose
import matplotlib
matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from std_msgs.msg import Header  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))


def _polygon():
    angles = np.linspace(0.0, 2.0 * np.pi, 8)[:-1] + 0.2
    return np.column_stack([np.cos(angles) * 1.2, np.sin(angles) * 0.8])


def _plan(pts, fingers):
    return plan_from_message(polygon_from_points(pts, Header(frame_id='base_link')),
                             PlannerConfig(fingers=fingers))


def main():
    """Draw both figures."""
    finger_figure()
    hand_figure()


def finger_figure():
    """Plan a hexagon-like polygon and draw each finger's x (red) and y (green) axes."""
    pts = _polygon()
    out = _plan(pts, 3)
    fig, ax = plt.subplots(figsize=(6, 5))
    ring = np.vstack([pts, pts[:1]])
    ax.fill(ring[:, 0], ring[:, 1], color='0.9', edgecolor='0.4', label='polygon')
    for k, pose in enumerate(out.poses.poses):
        pos, rot = frame_from_pose(pose)
        for col, color, name in ((0, 'tab:red', 'x: push'), (1, 'tab:green', 'y = z × x')):
            d = rot[:2, col] * 0.35
            ax.annotate('', xy=pos[:2] + d, xytext=pos[:2],
                        arrowprops={'arrowstyle': '->', 'color': color, 'lw': 2})
            if k == 0:
                ax.text(*(pos[:2] + d * 1.15), name, color=color, fontsize=9)
        ax.plot(*pos[:2], 'o', color='tab:blue', ms=9, mfc='white', mew=2)
        ax.plot(*pos[:2], '.', color='tab:blue', ms=4)
        ax.text(pos[0] + 0.05, pos[1] - 0.12, f'finger {k + 1}', fontsize=8)
    center = out.result.grip_center
    ax.plot(center[0], center[1], '*', color='goldenrod', ms=12, label='grip center')
    ax.plot([], [], 'o', color='tab:blue', mfc='white', mew=2,
            label='z: grip-plane normal (out of page)')
    ax.set_xlim(pts[:, 0].min() - 0.6, pts[:, 0].max() + 0.6)
    ax.set_ylim(pts[:, 1].min() - 0.6, pts[:, 1].max() + 0.6)
    ax.set_aspect('equal')
    ax.set_xlabel('x (base_link)')
    ax.set_ylabel('y (base_link)')
    ax.set_title('grasp_contacts: position = contact, +x = push direction, '
                 '+z = plane normal', fontsize=9)
    ax.legend(loc='upper center', bbox_to_anchor=(0.5, -0.15), ncol=2, fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(HERE, 'pose_convention.png'), dpi=120)


def hand_figure():
    """Draw the hand pose of the same polygon grasped by two and by three fingers."""
    pts = _polygon()
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.6))
    for ax, fingers in zip(axes, (2, 3)):
        out = _plan(pts, fingers)
        ring = np.vstack([pts, pts[:1]])
        ax.fill(ring[:, 0], ring[:, 1], color='0.9', edgecolor='0.4')
        contacts = out.result.contacts
        loop = contacts if fingers == 2 else np.vstack([contacts, contacts[:1]])
        ax.plot(loop[:, 0], loop[:, 1], '--', color='0.5', lw=1)
        for k, c in enumerate(contacts):
            ax.plot(*c[:2], 'o', color='tab:blue', ms=8, mfc='white', mew=2)
            ax.text(c[0] + 0.06, c[1] + 0.06, f'finger {k + 1}', fontsize=8)
        pos, rot = frame_from_pose(out.pose.pose)
        for col, color, name in ((0, 'tab:red', '+x: toward finger 1'),
                                 (1, 'tab:green', '+y = z × x')):
            d = rot[:2, col] * 0.45
            ax.annotate('', xy=pos[:2] + d, xytext=pos[:2],
                        arrowprops={'arrowstyle': '->', 'color': color, 'lw': 2.5})
            ax.text(*(pos[:2] + d * 1.12), name, color=color, fontsize=8)
        ax.plot(*pos[:2], 'o', color='black', ms=7, mfc='gold')
        where = 'chord midpoint' if fingers == 2 else 'center of grip'
        ax.set_title(f'{fingers} fingers: origin = {where}, +z out of the page\n'
                     f'opening = {out.result.opening:.3g}', fontsize=9)
        ax.set_xlim(pts[:, 0].min() - 0.6, pts[:, 0].max() + 0.6)
        ax.set_ylim(pts[:, 1].min() - 0.6, pts[:, 1].max() + 0.6)
        ax.set_aspect('equal')
        ax.set_xlabel('x (base_link)')
    fig.suptitle('grasp_pose: the frame a hand controller aims for', fontsize=10)
    fig.tight_layout()
    fig.savefig(os.path.join(HERE, 'hand_pose.png'), dpi=110)


if __name__ == '__main__':
    main()
