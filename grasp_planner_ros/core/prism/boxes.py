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
The branch and bound over axis-angle boxes of SO(3): the search that always finishes.

Boxes are cubes of half-width w in the rotation-vector cube [-pi, pi]^3, split into 8
children, and kept only while they may meet the Dirichlet fundamental domain of SO(3)
modulo the prism's symmetry group D3 (frames no farther from the identity than any of their
D3 images).  The exponential map is 1-Lipschitz for the bi-invariant metric, so every
rotation of a box is within d = sqrt(3) w of its centre and moves every face normal by at
most d.  Each box keeps, per face, the *candidate* vertices that can be the support somewhere
in its cap of directions; children inherit those lists.  The box bound is the sum over faces
of the exact maximum of the support over the cap, measured from the meeting point of the
centre supports' normal lines (second order near Lemma 3 configurations); boxes below the
lower bound are discarded, and a box whose lists are small is closed exactly by the best
Procrustes value over its candidate triples.  The loops are in ``_boxes.pyx``; the root
boxes skip whole clusters of the Morton-ordered vertices (:func:`.ascent.clustered`).

When every box is closed the value is the global maximum; when the work budget stops it,
the largest bound of the boxes left open is a certified upper bound.
"""

import functools
import math

import numpy as np

from . import _boxes
from ._closed_forms import rotation_of
from .choice import DEFAULT_TUNING
from ..tolerances import REL_BOUND_ROUNDING, REL_TINY_BOX

__all__ = ['CLUSTER', 'ROOT_GRID', 'branch_and_bound', 'root_boxes', 'symmetry_group',
           'thread_bytes']

#: Boxes per axis of the axis-angle grid of root boxes (and ascent starts).
ROOT_GRID = 14
#: Points per cluster (a run of the Morton order of :func:`.ascent.clustered`) that the
#: root boxes and the ascent skip when no point of it can matter.
CLUSTER = 16
#: Integer type of the stored candidate lists.
INDEX = np.int32
#: Candidate-list pool: initial entries per hull vertex and floor; it doubles when full, up
#: to the ceiling per vertex.
POOL_PER_VERTEX, POOL_MIN, POOL_MAX_PER_VERTEX = 4, 1 << 10, 256
#: Largest parent list total (entries over its three faces) gathered at once into
#: contiguous coordinates for its children's loops.  Small, to keep the solver's memory a
#: small multiple of the hull's.
GATHER_MAX = 512
#: Capacity of the depth-first stack (open boxes).
STACK_MAX = 256
#: Bounds of the unit-radius points' supports: 3 bounds F whatever the boxes say.
_TRIVIAL_BOUND = 3.0


@functools.lru_cache(maxsize=None)
def symmetry_group():
    """Return the five non-identity elements (5, 3, 3) of D3, the prism's symmetry group."""
    out = []
    for j in range(3):
        c, s = math.cos(2.0 * math.pi * j / 3.0), math.sin(2.0 * math.pi * j / 3.0)
        rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        if j:
            out.append(rz)
        out.append(np.diag([1.0, -1.0, -1.0]) @ rz)
    d3 = np.array(out)
    d3.setflags(write=False)
    return d3


@functools.lru_cache(maxsize=None)
def root_boxes(first=0, step=1):
    """
    Return the root boxes first, first + step, ... (centres (m, 3), frames (m, 3, 3)).

    The roots are the boxes of the ``ROOT_GRID``^3 grid of the axis-angle cube that may
    meet the fundamental domain (368 of them); computed once, read-only.
    """
    if (first, step) != (0, 1):
        cen, frames = root_boxes()
        return _frozen(cen[first::step]), _frozen(frames[first::step])
    half = math.pi / ROOT_GRID
    axis = -math.pi + half * (2.0 * np.arange(ROOT_GRID) + 1.0)
    grid = np.stack(np.meshgrid(axis, axis, axis, indexing='ij'), axis=-1).reshape(-1, 3)
    frames = np.empty((len(grid), 3, 3))
    for c, frame in zip(grid, frames):
        rotation_of(c[0], c[1], c[2], frame)
    d3 = symmetry_group()
    keep = [_boxes.in_domain(c[0], c[1], c[2], f, math.sqrt(3.0) * half, d3)
            for c, f in zip(grid, frames)]
    return _frozen(grid[keep]), _frozen(frames[keep])


def _frozen(arr):
    arr = np.ascontiguousarray(arr)
    arr.setflags(write=False)
    return arr


def thread_bytes(h):
    """
    Return the bytes of work space one thread of the branch and bound over h vertices needs.

    The initial candidate pool, scratch rows, flags, stacks, gather buffer and root bounds,
    as :func:`branch_and_bound` allocates them.  Each thread past the first adds this much.
    """
    index = np.dtype(INDEX).itemsize
    gather = min(h, GATHER_MAX)
    clusters = -(-h // CLUSTER)
    return (index * (POOL_PER_VERTEX * h + POOL_MIN) + 8 * 3 * h + 3 * clusters
            + 8 * 5 * STACK_MAX + 8 * 6 * STACK_MAX + 8 * 5 * gather
            + 8 * len(root_boxes()[0]))


def branch_and_bound(cols, sqn, clusters, first, step, best, best_t, budget,
                     tuning=DEFAULT_TUNING):
    """
    Run the branch and bound over the root boxes first, first + step, ...; own work space.

    ``cols`` (3, h) and ``clusters`` as :func:`.ascent.clustered` returns them, ``sqn``
    (h,) the squared norms; ``best`` and ``best_t`` (3,) int64 a lower bound and its triple.
    Returns (complete, best, best_t, upper): ``upper`` is a certified bound on F (``best``
    when complete).  ``tuning`` gives the resolve and domain thresholds
    (:class:`.choice.Tuning`).  The candidate pool doubles when it fills, up to its ceiling; every
    attempt counts against the one ``budget``.
    """
    h = cols.shape[1]
    roots, root_frames = root_boxes(first, step)
    pool_size = POOL_PER_VERTEX * h + POOL_MIN
    flags = np.empty(3 * len(clusters), dtype=np.uint8)
    work = np.empty((3, h))
    fstack = np.empty((STACK_MAX, 5))
    istack = np.empty((STACK_MAX, 6), dtype=np.int64)
    gbuf = np.empty((4, min(h, GATHER_MAX)))
    caps = np.empty(gbuf.shape[1])
    root_bounds = np.empty(len(roots))
    result = np.zeros(2)
    spent = 0.0
    while True:
        pool = np.empty(pool_size, dtype=INDEX)
        status, best = _boxes.branch_and_bound(
            cols, sqn, clusters, roots, root_frames, math.pi / ROOT_GRID,
            symmetry_group(), tuning.domain_min_radius, REL_BOUND_ROUNDING,
            tuning.resolve_max_triples,
            budget - spent, best, best_t, pool, fstack, istack, work, flags, gbuf, caps,
            root_bounds, result, REL_TINY_BOX)
        # A retry starts over from the raised lower bound, with what is left of the budget.
        spent += float(result[0])
        if (status != _boxes.POOL_FULL or spent >= budget
                or pool_size >= POOL_MAX_PER_VERTEX * h + POOL_MIN):
            break
        del pool
        pool_size *= 2
    if status == _boxes.DONE:
        return True, best, best_t, best
    return False, best, best_t, max(best, min(float(result[1]), _TRIVIAL_BOUND))
