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

"""PNG pictures of planned grasps (matplotlib, headless Agg backend)."""

import numpy as np

from .errors import ShapeLoadError

__all__ = ['plot_grasp', 'outer_triangle']


def outer_triangle(contacts, pushes):
    """
    Vertices of the triangle bounded by the lines through each contact normal to its push.

    Parameters
    ----------
    contacts : (3, 2) float array
        Contact points in a plane.
    pushes : (3, 2) float array
        Unit push directions (inward normals); the sides' outward normals are -pushes.

    Returns
    -------
    (3, 2) float array
        Vertex k is where the sides of fingers k and k + 1 meet.

    """
    u = -np.asarray(pushes, dtype=np.float64)
    c = np.einsum('ij,ij->i', u, contacts)
    verts = []
    for k in range(3):
        j = (k + 1) % 3
        verts.append(np.linalg.solve(np.stack([u[k], u[j]]), np.array([c[k], c[j]])))
    return np.array(verts)


def _title(result):
    head = f'{result.fingers}-finger {result.category} grasp'
    if result.fingers == 2:
        size = f'chord {result.chord_length:.4g}'
    elif result.criterion == 'inscribed':
        size = (f'inscribed side {result.inscribed_side:.4g}, '
                f'q_inplane = {result.q_inplane:.4g}')
    else:
        size = f's_o {result.outer_side:.4g}, s_i {result.inner_side:.2g}'
    return (f'{head}: {size}\nQ1 = {result.q1:.4g}, Q2 = {result.q2:.4g} '
            f'(mu = {result.friction:g}, {result.norm}), force closure: '
            f'{"yes" if result.force_closure else "no"}')


def _triangle(contacts, pushes, result):
    """Return the triangle the criterion maximises, (3, 2), and its legend label."""
    if result.criterion == 'inscribed':
        return contacts, 'inscribed equilateral triangle'
    return outer_triangle(contacts, pushes), 'circumscribing equilateral triangle'


def _cone_segments(contacts, pushes, mu, length):
    segs = []
    phi = np.arctan(mu)
    for c, n in zip(contacts, pushes):
        t = np.array([-n[1], n[0]])
        for sign in (-1.0, 1.0):
            d = np.cos(phi) * n + sign * np.sin(phi) * t
            segs.append((c, c + length * d))
    return segs


def plot_grasp(shape, result, path):
    """
    Write a PNG picture of *result* on *shape* to *path*.

    Raises
    ------
    ShapeLoadError
        The file cannot be written.

    """
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    from .primitives import Primitive, primitive_points
    if isinstance(shape, Primitive):
        shape = primitive_points(shape)[0]
    if result.dimension == 2:
        fig = _plot_planar(plt, np.asarray(shape, dtype=np.float64), result)
    else:
        fig = _plot_spatial(plt, shape, result)
    try:
        fig.savefig(path, dpi=120, bbox_inches='tight')
    except (OSError, ValueError) as exc:
        raise ShapeLoadError(f'cannot write plot {path}: {exc}') from None
    finally:
        plt.close(fig)


def _plot_planar(plt, points, result):
    from scipy.spatial import ConvexHull
    fig, ax = plt.subplots(figsize=(6.4, 6.0))
    ring = np.vstack([points, points[:1]])
    ax.fill(ring[:, 0], ring[:, 1], color='#d9e6f2', zorder=0, label='object')
    ax.plot(ring[:, 0], ring[:, 1], color='#3b6e9c', lw=1.2)
    hull = points[ConvexHull(points).vertices]
    hring = np.vstack([hull, hull[:1]])
    ax.plot(hring[:, 0], hring[:, 1], '--', color='#7f7f7f', lw=1.0, label='convex hull')
    span = float(np.ptp(points, axis=0).max())
    contacts, pushes = result.contacts, result.normals
    if result.fingers == 2:
        ax.plot(contacts[:, 0], contacts[:, 1], '-', color='#c0392b', lw=2.0,
                label='maximum chord')
    else:
        tri, label = _triangle(contacts, pushes, result)
        tring = np.vstack([tri, tri[:1]])
        ax.plot(tring[:, 0], tring[:, 1], '-', color='#c0392b', lw=1.8, label=label)
    for k, (a, b) in enumerate(_cone_segments(contacts, pushes, result.friction,
                                              0.25 * span)):
        ax.plot([a[0], b[0]], [a[1], b[1]], color='#e67e22', lw=1.0,
                label='friction cones' if k == 0 else None)
    g = result.grip_center
    for k, (c, n) in enumerate(zip(contacts, pushes)):
        reach = max(float(np.dot(g - c, n)), 0.0) + 0.1 * span
        ax.plot([c[0], c[0] + reach * n[0]], [c[1], c[1] + reach * n[1]], ':', color='#555555',
                lw=1.0, label='lines of action' if k == 0 else None)
    for c, n in zip(contacts, pushes):
        ax.annotate('', xy=c, xytext=c - 0.2 * span * n,
                    arrowprops={'arrowstyle': '->', 'color': '#27ae60', 'lw': 2.0})
    ax.plot(contacts[:, 0], contacts[:, 1], 'o', color='#27ae60', ms=8, label='fingers')
    ax.plot([g[0]], [g[1]], 'x', color='k', ms=10, mew=2, label='center of grip')
    ax.set_aspect('equal')
    ax.margins(0.15)
    ax.legend(loc='upper left', bbox_to_anchor=(1.02, 1.0), fontsize=8)
    ax.set_title(_title(result), fontsize=10)
    return fig


def _plot_spatial(plt, shape, result):
    fig = plt.figure(figsize=(7.0, 6.4))
    ax = fig.add_subplot(projection='3d')
    vertices = np.asarray(getattr(shape, 'vertices', shape), dtype=np.float64)
    faces = getattr(shape, 'faces', None)
    if faces is not None and len(faces):
        faces = np.asarray(faces)
        if len(faces) > 4000:   # keep the picture light: a uniform subset of faces
            faces = faces[np.linspace(0, len(faces) - 1, 4000).astype(int)]
        ax.plot_trisurf(vertices[:, 0], vertices[:, 1], vertices[:, 2], triangles=faces,
                        color='#aac4de', alpha=0.35, linewidth=0.0)
    else:
        step = max(1, len(vertices) // 4000)
        ax.scatter(*vertices[::step].T, s=2, color='#3b6e9c', alpha=0.4)
    contacts, pushes = result.contacts, result.normals
    span = float(np.ptp(vertices, axis=0).max())
    axis = result.prism_axis if result.prism_axis is not None else np.array([0.0, 0.0, 1.0])
    if result.fingers == 3:
        e1 = pushes[0] - np.dot(pushes[0], axis) * axis
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(axis, e1)
        basis = np.stack([e1, e2])
        height = float(np.mean(contacts @ axis))
        tri2, label = _triangle(contacts @ basis.T, pushes @ basis.T, result)
        tri3 = tri2 @ basis + height * axis
        ring = np.vstack([tri3, tri3[:1]])
        ax.plot(ring[:, 0], ring[:, 1], ring[:, 2], '-', color='#c0392b', lw=1.8,
                label='prism cross-section: ' + label)
    else:
        ax.plot(contacts[:, 0], contacts[:, 1], contacts[:, 2], '-', color='#c0392b', lw=2,
                label='parallel jaw: double normal')
    for c, n in zip(contacts, pushes):
        tail = c - 0.25 * span * n
        ax.quiver(tail[0], tail[1], tail[2], *(0.25 * span * n), color='#27ae60', lw=2)
    ax.scatter(*contacts.T, s=50, color='#27ae60', label='fingers')
    g = result.grip_center
    ax.scatter([g[0]], [g[1]], [g[2]], marker='x', s=80, color='k', label='center of grip')
    lo = vertices.min(axis=0)
    hi = vertices.max(axis=0)
    mid = 0.5 * (lo + hi)
    half = 0.6 * float((hi - lo).max())
    ax.set_xlim(mid[0] - half, mid[0] + half)
    ax.set_ylim(mid[1] - half, mid[1] + half)
    ax.set_zlim(mid[2] - half, mid[2] + half)
    ax.legend(loc='upper left', fontsize=8)
    ax.set_title(_title(result), fontsize=10)
    return fig
