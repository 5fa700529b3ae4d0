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
Independent oracles of the hand-limited circumscribing prism (numpy and scipy only).

Nothing here imports the search under test.  A hand is (max_span, plane normal n, offset o):
a contact triple is allowed when its longest side is at most max_span and n.p + o >= 0 for
every contact.  F(R) = sum_k max_v v.(R e_k); the outer side is (2 / sqrt 3) F.
"""

import itertools
import math

import numpy as np
from scipy.optimize import minimize
from scipy.spatial.transform import Rotation

__all__ = ['E', 'allowed', 'cap_region_max', 'greedy', 'procrustes', 'sampled_optimum',
           'self_supporting', 'support_triple']

#: Unit face normals e_k (3, 3) of the identity frame.
E = np.array([[math.cos(2 * math.pi * k / 3), math.sin(2 * math.pi * k / 3), 0.0]
              for k in range(3)])
#: Relative tolerance of a support tie.
TIE = 1e-9


def allowed(contacts, hand):
    """Return whether the (..., 3, 3) contact triples meet the hand ((..,) bool)."""
    span, normal, offset, slack = hand
    c = np.asarray(contacts)
    sides = [np.linalg.norm(c[..., i, :] - c[..., j, :], axis=-1)
             for i, j in ((0, 1), (1, 2), (0, 2))]
    ok = np.max(sides, axis=0) <= span + slack
    if normal is not None:
        ok &= np.all(c @ normal + offset >= -slack, axis=-1)
    return ok


def support_triple(points, frames):
    """Return (F (m,), support triples (m, 3)) at the frames (m, 3, 3)."""
    dirs = np.einsum('mij,kj->mki', frames, E)          # (m, 3 faces, 3)
    proj = np.einsum('hi,mki->mkh', points, dirs)
    return proj.max(axis=-1).sum(axis=-1), proj.argmax(axis=-1)


def procrustes(points, triple):
    """Return (P, frame) of the vertex triple by numpy's SVD of N = sum_k e_k v_k^T."""
    n = sum(np.outer(E[k], points[triple[k]]) for k in range(3))
    u, s, vt = np.linalg.svd(n)
    sign = np.sign(np.linalg.det(vt.T @ u.T)) or 1.0
    frame = vt.T @ np.diag([1.0, 1.0, sign]) @ u.T
    return float(np.einsum('ij,ij->', frame, n.T)), frame


def _is_support(points, triple, frame, radius, tie=TIE):
    dirs = E @ frame.T
    proj = points @ dirs.T
    return bool(np.all(proj[triple, [0, 1, 2]] >= proj.max(axis=0) - tie * radius))


def self_supporting(points, hand):
    """
    Return [(P, frame, triple)] of the feasible self-supporting triples, best first.

    Triples of three distinct vertices (M of rank 2, one best frame): a repeated vertex has
    a circle of best frames and is never a strict local maximum.
    """
    radius = float(np.linalg.norm(points, axis=1).max())
    out = []
    for triple in itertools.combinations(range(len(points)), 3):
        triple = np.array(triple)
        if not allowed(points[triple], hand):
            continue
        value, frame = procrustes(points, triple)
        if _is_support(points, triple, frame, radius):
            out.append((value, frame, triple))
    return sorted(out, key=lambda item: -item[0])


def _local(points, triple, frame0):
    """Maximise L_T over the frames where T is the support (SLSQP); (value, frame) or None."""
    verts = points[triple]
    diffs = np.concatenate([verts[k] - points for k in range(3)])
    face = np.repeat(np.arange(3), len(points))

    def dirs_of(r):
        return E @ (frame0 @ Rotation.from_rotvec(r).as_matrix()).T

    res = minimize(lambda r: -float(np.einsum('kj,kj->', verts, dirs_of(r))), np.zeros(3),
                   method='SLSQP', options={'ftol': 1e-14, 'maxiter': 300},
                   constraints=[{'type': 'ineq', 'fun': lambda r: np.einsum(
                       'ij,ij->i', diffs, dirs_of(r)[face])}])
    frame = frame0 @ Rotation.from_rotvec(res.x).as_matrix()
    radius = float(np.linalg.norm(points, axis=1).max())
    if not _is_support(points, triple, frame, radius, tie=1e-9):
        return None
    return float(support_triple(points, frame[None])[0][0]), frame


def sampled_optimum(points, hand, samples=20000, seed=0, polish=4):
    """
    Return the best feasible F found by dense sampling of SO(3) plus local optimisation.

    A lower estimate of the constrained optimum: the random frames whose support triple is
    feasible, then SLSQP over the region of each of the ``polish`` best sampled triples.
    """
    frames = Rotation.random(samples, random_state=seed).as_matrix()
    values, triples = support_triple(points, frames)
    ok = allowed(points[triples], hand)
    if not np.any(ok):
        return -math.inf
    best = float(values[ok].max())
    order = np.argsort(-np.where(ok, values, -np.inf))
    done = set()
    for i in order:
        if not ok[i] or len(done) >= polish:
            break
        key = tuple(triples[i])
        if key in done:
            continue
        done.add(key)
        found = _local(points, triples[i], frames[i])
        if found is not None and found[0] > best:
            best = found[0]
    return best


def greedy(cands, k, separation):
    """Return the first k of (contacts (3, 3), ...) ranked items pairwise >= separation apart."""
    kept = []
    for cand in cands:
        far = True
        for other in kept:
            d = np.linalg.norm(cand[0][:, None] - other[0][None], axis=-1)
            if max(d.min(axis=1).max(), d.min(axis=0).max()) < separation:
                far = False
                break
        if far:
            kept.append(cand)
            if len(kept) == k:
                break
    return kept


def cap_region_max(q, c, d, normals, samples=60000, seed=0):
    """Return max q.u over sampled u in the cap (c, d) with normals[j].u >= 0 (-inf: none)."""
    rng = np.random.default_rng(seed)
    a = np.cross(c, [1.0, 0.0, 0.0] if abs(c[0]) < 0.9 else [0.0, 1.0, 0.0])
    a /= np.linalg.norm(a)
    b = np.cross(c, a)
    theta = d * np.sqrt(rng.random(samples))
    theta[:2000] = d                                        # the cap's rim as well
    phi = rng.uniform(0.0, 2.0 * math.pi, samples)
    u = (np.cos(theta)[:, None] * c + (np.sin(theta) * np.cos(phi))[:, None] * a
         + (np.sin(theta) * np.sin(phi))[:, None] * b)
    ok = np.ones(samples, dtype=bool)
    if len(normals):
        ok &= np.all(u @ np.asarray(normals).T >= 0.0, axis=1)
    return float((u[ok] @ q).max()) if np.any(ok) else -math.inf
