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
Draw ``ellipse_grasps.png`` of docs/smooth_shapes.md: the paper's figure 9.

Both optimum three-finger grasps of the ellipse x^2/4 + y^2 = 1, planned on a fine
regular-parameter tessellation: the maximum circumscribing equilateral triangle (contacts
f_i, Criterion 1) and the maximum inscribed one (contacts g_i, section 5.1).  Run it with
``.venv/bin/python docs/make_ellipse_figure.py``.
"""

import os

from grasp_planner_ros import plan_grasp
import matplotlib
matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
#: Semi-axes of the ellipse and the tessellation's vertex count.
A, B, N = 2.0, 1.0, 4096
#: Length of a push arrow, units of b.
ARROW = 0.55


def _ellipse(n):
    t = 2.0 * np.pi * np.arange(n) / n
    return np.column_stack([A * np.cos(t), B * np.sin(t)])


def _outer_triangle(contacts, normals):
    """Corners of the triangle whose sides pass through the contacts, normal to the pushes."""
    u = -normals
    offsets = np.einsum('ij,ij->i', u, contacts)
    corners = []
    for i, j in ((1, 2), (2, 0), (0, 1)):
        corners.append(np.linalg.solve(np.stack([u[i], u[j]]), [offsets[i], offsets[j]]))
    return np.array(corners)


def _fingers(ax, contacts, normals, color, name):
    centre = contacts.mean(axis=0)
    for k, (c, n) in enumerate(zip(contacts, normals)):
        ax.annotate('', xy=c, xytext=c - ARROW * n,
                    arrowprops={'arrowstyle': '-|>', 'color': color, 'lw': 2})
        ax.plot(*c, 'o', color=color, ms=7, mfc='white', mew=2)
        away = c - centre
        ax.text(*(c - ARROW * n + 0.12 * away / np.linalg.norm(away)), f'${name}_{k + 1}$',
                color=color, fontsize=12, ha='center', va='center')


def main():
    """Plan both grasps and draw them on one ellipse."""
    pts = _ellipse(N)
    outer = plan_grasp(pts, fingers=3)
    inner = plan_grasp(pts, fingers=3, criterion='inscribed')
    fig, ax = plt.subplots(figsize=(6.0, 7.0))
    ring = np.vstack([pts, pts[:1]])
    ax.fill(ring[:, 0], ring[:, 1], color='0.9', edgecolor='0.3', lw=1.5,
            label='ellipse $x^2/4 + y^2 = 1$')
    tri = _outer_triangle(outer.contacts, outer.normals)
    loop = np.vstack([tri, tri[:1]])
    ax.plot(loop[:, 0], loop[:, 1], '-', color='tab:blue', lw=1.5,
            label=f'circumscribed triangle, side {outer.opening:.4f} (Criterion 1)')
    loop = np.vstack([inner.contacts, inner.contacts[:1]])
    ax.plot(loop[:, 0], loop[:, 1], '-', color='tab:red', lw=1.5,
            label=f'inscribed triangle, side {inner.opening:.4f} (section 5.1)')
    _fingers(ax, outer.contacts, outer.normals, 'tab:blue', 'f')
    _fingers(ax, inner.contacts, inner.normals, 'tab:red', 'g')
    ax.plot([], [], 'o', color='0.3', mfc='white', mew=2, label='contact, arrow: push')
    ax.set_aspect('equal')
    ax.set_xlim(tri[:, 0].min() - 0.4, tri[:, 0].max() + 0.4)
    ax.set_ylim(tri[:, 1].min() - 0.4, tri[:, 1].max() + 0.4)
    ax.set_xlabel('x')
    ax.set_ylabel('y')
    ax.set_title('Two optimum grasps of an ellipse (a = 2, b = 1), '
                 f'planned on a {N}-gon\n'
                 f'$f_i$: q2 = {outer.q2:.3f}, q_inplane = {outer.q_inplane:.3f};   '
                 f'$g_i$: q2 = {inner.q2:.3f}, q_inplane = {inner.q_inplane:.3f}',
                 fontsize=10)
    ax.legend(loc='upper center', bbox_to_anchor=(0.5, -0.12), ncol=1, fontsize=9)
    fig.tight_layout()
    fig.savefig(os.path.join(HERE, 'ellipse_grasps.png'), dpi=110)


if __name__ == '__main__':
    main()
