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
Draw ``jaw_grasps.png`` of the README: a parallel jaw on a mesh standing on a table.

The rocker arm of ``../shared/meshes`` (the script needs that directory), a machined part,
scaled to a 15 cm longest extent and stood on the table z = 0: the best parallel-jaw grasp
that fits an 8 cm opening with every contact 1 cm above the table, and its ranked
alternatives (fading with rank).  The jaws are drawn as two fingers along the hand's
approach axis.  Run it with ``.venv/bin/python docs/make_jaw_figure.py``.
"""

import os
import sys

from grasp_planner_ros import plan_grasp
import matplotlib
matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import trimesh  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
MESH = os.path.join(HERE, '..', '..', 'shared', 'meshes', 'rocker-arm.obj')
#: Object size, jaw opening, clearance above the table and finger length, metres.
SIZE, OPENING, CLEARANCE, FINGER = 0.15, 0.08, 0.01, 0.05
CANDIDATES = 4
COLOURS = ('#c0392b', '#2e86c1', '#27ae60', '#8e44ad')


def _mesh():
    mesh = trimesh.load(MESH, force='mesh')
    mesh.apply_scale(SIZE / float(np.ptp(mesh.vertices, axis=0).max()))
    mesh.apply_translation(-np.array([*mesh.bounds.mean(axis=0)[:2], mesh.bounds[0, 2]]))
    return mesh


def _draw_jaw(ax, grasp, colour, alpha, label):
    c = grasp.contacts
    ax.plot(*c.T, '-', color=colour, lw=2.5 if alpha == 1.0 else 1.6, alpha=alpha,
            label=label)
    ax.scatter(*c.T, s=40, color=colour, alpha=alpha)
    z = grasp.prism_axis                       # the hand's approach axis
    for point in c:
        finger = np.stack([point, point - FINGER * z])
        ax.plot(*finger.T, '-', color=colour, lw=5 if alpha == 1.0 else 3, alpha=0.5 * alpha)


def main():
    """Write docs/jaw_grasps.png."""
    if not os.path.exists(MESH):
        sys.exit(f'needs {MESH}')
    mesh = _mesh()
    result = plan_grasp(mesh, fingers=2, max_opening=OPENING, support_plane=[0, 0, 1, 0],
                        clearance=CLEARANCE, torsional_friction=0.005,
                        candidates=CANDIDATES)
    if not result.feasible:
        sys.exit(result.reason)
    fig = plt.figure(figsize=(7.2, 6.4))
    ax = fig.add_subplot(projection='3d')
    v = mesh.vertices
    ax.plot_trisurf(v[:, 0], v[:, 1], v[:, 2], triangles=mesh.faces, color='#b3b6b7',
                    alpha=0.25, linewidth=0.0, shade=True)
    half = 0.6 * SIZE
    xx, yy = np.meshgrid([-half, half], [-half, half])
    ax.plot_surface(xx, yy, np.zeros_like(xx), color='#a04000', alpha=0.15)
    for rank, grasp in enumerate(result.candidates or (result,)):
        alpha = 1.0 if rank == 0 else max(0.3, 0.8 - 0.2 * rank)
        label = f'#{rank + 1}: {100 * grasp.chord_length:.1f} cm'
        _draw_jaw(ax, grasp, COLOURS[rank % len(COLOURS)], alpha, label)
    ax.set_xlim(-half, half)
    ax.set_ylim(-half, half)
    ax.set_zlim(0.0, 2 * half)
    ax.set_box_aspect((1, 1, 1))
    ax.view_init(elev=22, azim=-35)
    ax.legend(loc='upper left', fontsize=8)
    ax.set_title(f'parallel jaw, opening <= {100 * OPENING:g} cm, contacts >= '
                 f'{100 * CLEARANCE:g} cm above the table:\nthe best grasp and its '
                 'distinct alternatives', fontsize=10)
    fig.savefig(os.path.join(HERE, 'jaw_grasps.png'), dpi=110, bbox_inches='tight')


if __name__ == '__main__':
    main()
