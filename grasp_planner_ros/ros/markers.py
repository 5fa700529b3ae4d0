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
RViz markers of a grasp: ``visualization_msgs/MarkerArray`` building, nothing else.

One array per grasp, in namespace ``grasp``: DELETEALL first (so RViz drops the previous
set), an arrow per finger ending at its contact along the push direction (ids 0..k-1), the
chord or the outer triangle (the contact triangle for the 'inscribed' criterion), the center
of grip and a text with the category, Q1, Q2 and q_inplane.  The ranked alternatives
(``candidates`` > 1) follow, rank r (1, 2, ...) with ids from r * :data:`RANK_IDS`: arrows,
outline and center, their alpha :func:`rank_alpha` (r) fading with rank (the best is opaque,
as without alternatives), and a text ``#r`` with its Q1.
"""

import math

from builtin_interfaces.msg import Duration, Time
from geometry_msgs.msg import Point, Pose, Quaternion
import numpy as np
from std_msgs.msg import ColorRGBA, Header
from visualization_msgs.msg import Marker, MarkerArray

from ..core.tolerances import ANGLE_TOL

__all__ = ['NAMESPACE', 'RANK_IDS', 'clear_markers', 'copy_header', 'grasp_markers',
           'rank_alpha']

#: Marker namespace of every grasp marker.
NAMESPACE = 'grasp'

# Marker ids inside the namespace: fingers 0..k-1, then these (k at most 3).
_ID_SHAPE, _ID_CENTER, _ID_TEXT = 10, 11, 12
#: Ids per rank: alternative r uses r * RANK_IDS + the ids above.
RANK_IDS = 100
_RED = (0.9, 0.2, 0.2, 1.0)
_GREEN = (0.2, 0.8, 0.3, 1.0)
_YELLOW = (1.0, 0.85, 0.1, 1.0)
_WHITE = (1.0, 1.0, 1.0, 1.0)

#: Marker sizes as fractions of the marker scale: arrow shaft, head width, head length;
#: line width; sphere diameter; text height and its lift above the grip center.
_ARROW = (0.08, 0.16, 0.25)
_LINE_WIDTH = 0.03
_SPHERE = 0.15
_TEXT_HEIGHT, _TEXT_LIFT = 0.2, 0.5
#: Automatic scale: this fraction of the chord or outer side.
_AUTO_SCALE = 0.25


def clear_markers(header):
    """Return a MarkerArray holding one DELETEALL in the grasp namespace."""
    return MarkerArray(markers=[Marker(header=copy_header(header), ns=NAMESPACE,
                                       action=Marker.DELETEALL)])


def rank_alpha(rank):
    """Return the alpha of the markers of the grasp of *rank* (0 the best: 1.0; then 1/(1+r))."""
    return 1.0 / (1.0 + rank)


def grasp_markers(result, contacts, rotations, center, grip_normal, header, scale,
                  alternatives=None):
    """
    Return the MarkerArray of one grasp and its ranked alternatives.

    Parameters
    ----------
    result : GraspResult
        The grasp (fingers, chord or outer side, category, Q1, Q2).
    contacts : (k, 3) float array, header frame
        Contact points.
    rotations : sequence of (3, 3) float arrays
        Each finger's frame: columns push direction, y, grip normal.
    center, grip_normal : (3,) float arrays, header frame
        Center of grip and the unit grip-plane normal.
    header : std_msgs.msg.Header
        Frame and stamp of every marker (copied).
    scale : float
        Marker size in metres; 0 (or less) sizes them from the grasp.
    alternatives : callable or None
        Returns the alternatives, ranks 1, 2, ...: a list of ``(result, contacts, rotations,
        center, grip_normal)`` as above.

    """
    size = _marker_size(result, scale)
    items = clear_markers(header).markers
    items += _one_grasp(header, size, result, contacts, rotations, center, grip_normal,
                        _label(result))
    for rank, alt in enumerate(alternatives() if alternatives else (), start=1):
        items += _ranked(header, rank, size, *alt)
    return MarkerArray(markers=items)


def _one_grasp(header, size, result, contacts, rotations, center, grip_normal, words):
    """Return one grasp's markers: finger arrows, outline, center of grip and a text."""
    items = [_arrow(header, k, c, r, size) for k, (c, r) in enumerate(zip(contacts, rotations))]
    items.append(_outline(header, result, contacts, rotations, center, size))
    dot = _marker(header, Marker.SPHERE, _ID_CENTER, _YELLOW)
    dot.pose.position = _point(center)
    dot.scale.x = dot.scale.y = dot.scale.z = _SPHERE * size
    items.append(dot)
    text = _marker(header, Marker.TEXT_VIEW_FACING, _ID_TEXT, _WHITE)
    text.pose.position = _point(center + _TEXT_LIFT * size * grip_normal)
    text.scale.z = _TEXT_HEIGHT * size
    text.text = words
    items.append(text)
    return items


def _ranked(header, rank, size, result, contacts, rotations, center, grip_normal):
    """Return the faded markers of the alternative of *rank*, ids from rank * RANK_IDS."""
    base, alpha = rank * RANK_IDS, rank_alpha(rank)
    items = _one_grasp(header, size, result, contacts, rotations, center, grip_normal,
                       f'#{rank}  Q1={result.q1:.4g}')
    for item in items:
        item.id += base
        item.color.a = alpha
    return items


def _label(result):
    """Return the text marker's words: category, Q1, Q2 and (three fingers) q_inplane."""
    words = f'{result.category}  Q1={result.q1:.4g}  Q2={result.q2:.4g}'
    if result.q_inplane is not None:
        words += f'  Qin={result.q_inplane:.4g}'
    if result.criterion == 'inscribed':
        words += '  (inscribed)'
    return words


def _marker_size(result, scale):
    if scale > 0.0:
        return scale
    span = result.opening
    span = float(span) if span and math.isfinite(span) and span > 0.0 else 1.0
    return _AUTO_SCALE * span


def _arrow(header, ident, contact, rotation, size):
    """Return the finger's arrow: it ends at the contact, pointing along the push direction."""
    arrow = _marker(header, Marker.ARROW, ident, _RED)
    arrow.points = [_point(contact - size * rotation[:, 0]), _point(contact)]
    arrow.scale.x, arrow.scale.y, arrow.scale.z = (f * size for f in _ARROW)
    return arrow


def _outline(header, result, contacts, rotations, center, size):
    """
    Return the grasp's shape as a line strip.

    The chord (two fingers), the closed outer triangle (three, 'circumscribed') or the
    contact triangle itself (three, 'inscribed').
    """
    shape = _marker(header, Marker.LINE_STRIP, _ID_SHAPE, _GREEN)
    shape.scale.x = _LINE_WIDTH * size
    if result.fingers == 2:
        shape.points = [_point(contacts[0]), _point(contacts[1])]
        return shape
    corners = None
    if result.criterion != 'inscribed':
        corners = _outer_triangle(contacts, rotations, center)
    corners = contacts if corners is None else corners
    shape.points = [_point(p) for p in corners] + [_point(corners[0])]
    return shape


def _outer_triangle(contacts, rotations, center):
    """
    Return the (3, 3) corners of the triangle whose sides pass through the contacts.

    Each side is normal to its finger's push direction, in the grip plane through *center*;
    None if two sides are parallel.
    """
    z = rotations[0][:, 2]
    a = rotations[0][:, 0]
    b = np.cross(z, a)
    n2 = np.array([[r[:, 0] @ a, r[:, 0] @ b] for r in rotations])
    d = np.array([(c - center) @ a * n[0] + (c - center) @ b * n[1]
                  for c, n in zip(contacts, n2)])
    corners = []
    for i, j in ((0, 1), (1, 2), (2, 0)):
        mat = np.array([n2[i], n2[j]])
        if abs(np.linalg.det(mat)) < ANGLE_TOL:
            return None
        xy = np.linalg.solve(mat, [d[i], d[j]])
        corners.append(center + xy[0] * a + xy[1] * b)
    return np.array(corners)


def copy_header(header):
    """Return a new ``std_msgs/Header`` with the frame and stamp of *header*."""
    return Header(frame_id=header.frame_id,
                  stamp=Time(sec=header.stamp.sec, nanosec=header.stamp.nanosec))


def _color(rgba):
    return ColorRGBA(r=rgba[0], g=rgba[1], b=rgba[2], a=rgba[3])


def _point(p):
    return Point(x=float(p[0]), y=float(p[1]), z=float(p[2]))


def _marker(header, kind, ident, rgba):
    return Marker(header=copy_header(header), ns=NAMESPACE, id=ident, type=kind,
                  action=Marker.ADD, color=_color(rgba), lifetime=Duration(),
                  pose=Pose(orientation=Quaternion(w=1.0)))
