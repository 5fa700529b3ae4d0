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

"""Evaluate a solved grasp in its grip plane and build the :class:`GraspResult`."""

import math
import time

import numpy as np

from .quality import evaluate_grasp, q1_category_guaranteed
from .result import frozen_array, GraspResult

__all__ = ['finish', 'infeasible', 'theorem3_note']


def finish(dimension, fingers, mu, norm, contacts, normals, extra, start, to_world):
    """
    Evaluate the grasp in its plane and build the result in the input's frame.

    *contacts* and *normals* are (k, 2) in centred grip-plane coordinates; *to_world* maps
    contacts, normals and the grip centre back to the input frame.
    """
    evaluation = evaluate_grasp(contacts, normals, mu, norm)
    world_contacts, world_normals, world_grip = to_world(contacts, normals,
                                                         evaluation.grip_center)
    outer = extra.get('outer_side', evaluation.outer_side)
    inscribed = extra.get('inscribed_side')
    # The planar algorithms are exact: their bound is the optimum itself.
    bound = extra.get('upper_bound', evaluation.chord_length if fingers == 2 else outer)
    three = fingers == 3
    guaranteed = q1_category_guaranteed(fingers, mu, norm)
    note = theorem3_note(fingers, mu, norm, guaranteed)
    criterion = extra.get('criterion', 'circumscribed')
    if criterion == 'inscribed':
        # Section 5.1's grasp is chosen for the contact triangle, not for Q1.
        guaranteed = False
        note = ('section 5.1: the largest inscribed equilateral triangle, chosen for '
                'moments within the grip plane (q_inplane), not for Q1')
    return GraspResult(
        dimension=dimension,
        fingers=fingers,
        friction=mu,
        norm=norm,
        contacts=frozen_array(world_contacts),
        normals=frozen_array(world_normals),
        grip_center=frozen_array(world_grip),
        category=evaluation.category,
        q1=float(evaluation.q1),
        q2=float(evaluation.q2),
        force_closure=bool(evaluation.force_closure),
        hull_vertices=int(extra['hull_vertices']),
        elapsed_ms=(time.perf_counter() - start) * 1e3,
        chord_length=evaluation.chord_length if fingers == 2 else None,
        outer_side=_optional(outer) if three else None,
        inner_side=_optional(evaluation.inner_side) if three else None,
        prism_axis=extra.get('prism_axis'),
        upper_bound=float(bound),
        q1_category_guaranteed=guaranteed,
        note=note,
        criterion=criterion,
        min_altitude=evaluation.min_altitude,
        q_inplane=evaluation.q_inplane,
        inscribed_side=_optional(inscribed),
    )


def _optional(value):
    return None if value is None else float(value)


def theorem3_note(fingers, mu, norm, guaranteed):
    phi = math.degrees(math.atan(mu))
    if norm == 'l1':
        return 'L1 norm: the returned category maximises Q1 (sections 3 and 4)'
    limit = 30.0 if fingers == 2 else 10.0
    if guaranteed:
        return (f'L-infinity norm, friction angle {phi:.1f} deg < {limit:.0f} deg: '
                'Theorem 3 guarantees the returned category maximises Q1')
    return (f'L-infinity norm, friction angle {phi:.1f} deg >= {limit:.0f} deg: '
            'Theorem 3 does not guarantee the returned category maximises Q1')


def infeasible(dimension, fingers, mu, norm, criterion, reason, hull_vertices, start):
    """Return the result of a plan whose hand limits no grasp meets (``feasible`` False)."""
    empty = frozen_array(np.zeros((0, dimension)))
    return GraspResult(
        dimension=dimension, fingers=fingers, friction=mu, norm=norm, contacts=empty,
        normals=empty, grip_center=frozen_array(np.zeros(dimension)), category='none',
        q1=0.0, q2=0.0, force_closure=False, hull_vertices=int(hull_vertices),
        elapsed_ms=(time.perf_counter() - start) * 1e3, q1_category_guaranteed=False,
        note=reason, criterion=criterion, feasible=False, reason=reason)
