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
Plans for real hands: the searches under limits, with ranked alternatives (issue 15).

:func:`~grasp_planner_ros.core.planner.plan_grasp` comes here when a hand limit is set,
alternatives are asked for, or two fingers are asked of a solid (a parallel jaw).  Each
search (:mod:`.planar_hands`, :mod:`.jaw`, :mod:`.prism.limited`) sees the limits in its own
centred coordinates and returns ranked :class:`~.hand.Candidate` grasps; this module turns
each into a :class:`~.result.GraspResult` in the input frame, the first carrying the list.
"""

from dataclasses import replace
import time

import numpy as np

from .assemble import finish, infeasible
from .hand import separation_for
from .result import frozen_array, GraspResult

__all__ = ['plan_planar_limited', 'plan_solid_limited']


def _ranked(results, k):
    """Return the best result, carrying the ranked list when more than one was asked for."""
    best = results[0]
    if k > 1:
        best = replace(best, candidates=tuple(results))
    return best


def plan_planar_limited(pts2, noise, fingers, mu, norm, hand, start, to_world, frame):
    """
    Plan a planar shape (centred plane coordinates *pts2*, (n, 2)) under *hand*'s limits.

    *to_world* maps contacts, normals and grip centre to the input frame, as
    :func:`.assemble.finish` wants; *frame* is ``(basis (2, d), origin (d,), dimension,
    prism_axis or None)``: plane coordinates x are the world point x @ basis + origin.
    """
    from . import planar, planar_hands
    basis, origin, dimension, axis = frame
    hull = planar.convex_hull_2d(pts2, noise)
    limits = hand.limits.in_frame(basis, origin)
    radius = float(np.sqrt(np.max(np.einsum('ij,ij->i', hull, hull))))
    search = planar_hands.best_chords if fingers == 2 else planar_hands.best_triangles
    sols = search(hull, limits, hand.candidates, separation_for(radius))
    if not sols.grasps:
        return infeasible(dimension, fingers, mu, norm, 'circumscribed', sols.reason,
                          hull.shape[0], start)
    results = []
    for cand in sols.grasps:
        extra = {'hull_vertices': hull.shape[0], 'upper_bound': _bound(sols)}
        if fingers == 3:
            extra['outer_side'] = cand.extra.get('outer_side', cand.size)
        if axis is not None:
            extra['prism_axis'] = axis
        results.append(finish(dimension, fingers, mu, norm, cand.contacts, cand.normals,
                              extra, start, to_world))
    return _ranked(results, hand.candidates)


def _bound(sols):
    """
    Return the certified bound on the best feasible size, shared by every ranked grasp.

    ``upper_bound`` bounds the optimum over all feasible grasps, so an alternative smaller
    than the best is (rightly) not ``certified``.
    """
    best = float(sols.grasps[0].size)
    return best if sols.upper_bound is None else max(float(sols.upper_bound), best)


def plan_solid_limited(hull, centre, fingers, mu, norm, hand, start):
    """
    Plan a solid (centred hull vertices *hull*, (h, 3)) under *hand*: a jaw or a prism.

    The input frame's point of a centred point x is x + centre.
    """
    limits = hand.limits.in_frame(np.eye(3), centre)
    radius = float(np.sqrt(np.max(np.einsum('ij,ij->i', hull, hull))))
    separation = separation_for(radius)
    if fingers == 2:
        from .jaw import best_jaws
        sols = best_jaws(hull, limits, hand.candidates, separation)
        build = _jaw_result
    else:
        from .prism.limited import limited_prisms
        sols = limited_prisms(hull, limits, hand.candidates, separation)
        build = _prism_result
    if not sols.grasps:
        return infeasible(3, fingers, mu, norm, 'circumscribed', sols.reason,
                          hull.shape[0], start)
    results = [build(cand, centre, mu, norm, hand, hull.shape[0], _bound(sols), start)
               for cand in sols.grasps]
    return _ranked(results, hand.candidates)


def _prism_result(cand, centre, mu, norm, hand, hull_count, bound, start):
    """Build a three-finger prism grasp, evaluated in its grip plane as the planner does."""
    frame = np.asarray(cand.extra['frame'], dtype=np.float64)
    axis = frame[:, 2]
    contacts3, pushes3 = cand.contacts, cand.normals
    basis = frame[:, :2].T
    height = float((contacts3 @ axis).mean())

    def to_world(c2, n2, g2):
        return contacts3 + centre, pushes3, g2 @ basis + height * axis + centre

    extra = {'hull_vertices': hull_count, 'outer_side': cand.extra['outer_side'],
             'prism_axis': frozen_array(axis), 'upper_bound': bound}
    return finish(3, 3, mu, norm, contacts3 @ basis.T, pushes3 @ basis.T, extra, start,
                  to_world)


def _jaw_result(cand, centre, mu, norm, hand, hull_count, bound, start):
    """Build a parallel-jaw grasp of a solid: the soft-finger model, the approach frame."""
    from .jaw_quality import evaluate_jaw, jaw_frame
    contacts = cand.contacts + centre
    ev = evaluate_jaw(contacts, mu, hand.torsional_friction, norm)
    frame = jaw_frame(contacts, hand.approach, hand.limits)
    note = (f'parallel jaw: the longest double normal within the limits '
            f'({cand.extra.get("kind", "double normal")}); {frame.note}')
    return GraspResult(
        dimension=3, fingers=2, friction=mu, norm=norm, contacts=frozen_array(contacts),
        normals=frozen_array(cand.normals), grip_center=frozen_array(ev.grip_center),
        category=ev.category, q1=float(ev.q1), q2=float(ev.q2),
        force_closure=bool(ev.force_closure), hull_vertices=int(hull_count),
        elapsed_ms=(time.perf_counter() - start) * 1e3,
        chord_length=float(ev.chord_length), prism_axis=frozen_array(frame.rotation[:, 2]),
        upper_bound=float(bound), q1_category_guaranteed=True, note=note,
        q_torsion=float(ev.q_torsion), force_closure_point=bool(ev.force_closure_point))
