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
Brute-force double normals of a convex polytope, sharing no code with ``core/jaw.py``.

Every feature pair is tried: vertex-vertex, vertex-edge, vertex-face, edge-edge (common
perpendicular, or the middle of a parallel overlap), edge-face (the middle of the overlap
of the edge's projection with the face) and face-face (the area centroid of the overlap of
one face with the other's projection, when it has positive area).  A chord p q is a double
normal when p is a support point of the whole vertex set along u = (p - q) / |p - q| and q
one along -u (a scan over every vertex, to ``TIE`` times the radius).  Faces are the groups
of hull triangles with the same plane; edges are the vertex pairs two faces share.
"""

import numpy as np
from scipy.spatial import ConvexHull

#: Relative tolerance of ties and inclusions (as the module under test documents).
TIE = 1e-9
#: Relative distance below which two chords are the same.
SAME = 1e-8


def structure(points):
    """Return (vertices, faces [(normal, offset, ccw vertex indices)], edges [(i, j)])."""
    pts = np.asarray(points, dtype=np.float64)
    radius = np.max(np.linalg.norm(pts, axis=1))
    hull = ConvexHull(pts)
    tol = TIE * radius
    faces = []
    for eq in hull.equations:
        n, c = eq[:3], -eq[3]
        if any(abs(n @ m - 1.0) < 1e-12 and abs(c - cc) <= 2 * tol for m, cc, _ in faces):
            continue
        idx = np.nonzero(np.abs(pts @ n - c) <= 2 * tol)[0]
        faces.append((n, c, _ccw(pts, idx, n)))
    edges = set()
    for a in range(len(faces)):
        for b in range(a + 1, len(faces)):
            common = set(faces[a][2].tolist()) & set(faces[b][2].tolist())
            if len(common) == 2:
                edges.add(tuple(sorted(common)))
    return pts, faces, sorted(edges)


def _ccw(pts, idx, n):
    """Order the vertices *idx* of a face counter-clockwise about n."""
    c = pts[idx].mean(axis=0)
    e1 = pts[idx[0]] - c
    e1 /= np.linalg.norm(e1)
    e2 = _cross(n, e1)
    ang = np.arctan2((pts[idx] - c) @ e2, (pts[idx] - c) @ e1)
    return idx[np.argsort(ang)]


def double_normals(points):
    """Return a list of (length, p, q) of every double normal, deduplicated."""
    pts, faces, edges = structure(points)
    radius = np.max(np.linalg.norm(pts, axis=1))
    tol = TIE * radius
    verts = sorted({i for _, _, ring in faces for i in ring.tolist()})
    found = []

    def offer(p, q):
        d = p - q
        length = np.linalg.norm(d)
        if length <= tol:
            return
        u = d / length
        proj = pts @ u
        if p @ u >= proj.max() - tol and q @ u <= proj.min() + tol:
            found.append((length, p, q))

    for i in verts:
        for j in verts:
            if i < j:
                offer(pts[i], pts[j])
    for w in verts:
        for a, b in edges:
            t = _foot(pts[w], pts[a], pts[b], tol)
            if t is not None:
                offer(pts[a] + t * (pts[b] - pts[a]), pts[w])
        for n, c, ring in faces:
            p = pts[w] + (c - pts[w] @ n) * n
            if _in_face(p, pts, ring, n, tol):
                offer(p, pts[w])
    for x in range(len(edges)):
        for y in range(x + 1, len(edges)):
            pq = _edge_pair(pts, edges[x], edges[y], tol)
            if pq is not None:
                offer(*pq)
    for a, b in edges:
        for n, c, ring in faces:
            pq = _edge_face(pts, a, b, n, c, ring, tol)
            if pq is not None:
                offer(*pq)
    for x in range(len(faces)):
        for y in range(x + 1, len(faces)):
            pq = _face_face(pts, faces[x], faces[y], tol, radius)
            if pq is not None:
                offer(*pq)
    return dedupe(found, SAME * radius)


def _cross(a, b):
    """Cross product of two 3-vectors (numpy's is slow on single vectors)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])


def _foot(x, a, b, tol):
    d = b - a
    t = (x - a) @ d / (d @ d)
    eps = tol / np.linalg.norm(d)
    if t < -eps or t > 1 + eps:
        return None
    return 0.0 if t <= eps else 1.0 if t >= 1 - eps else t


def _in_face(p, pts, ring, n, tol):
    for k in range(len(ring)):
        x, y = pts[ring[k]], pts[ring[(k + 1) % len(ring)]]
        if _cross(y - x, p - x) @ n < -tol * np.linalg.norm(y - x):
            return False
    return True


def _edge_pair(pts, e1, e2, tol):
    a1, b1, a2, b2 = pts[e1[0]], pts[e1[1]], pts[e2[0]], pts[e2[1]]
    d1, d2 = b1 - a1, b2 - a2
    cr = _cross(d1, d2)
    if cr @ cr <= 1e-14 * (d1 @ d1) * (d2 @ d2):
        s0, s1 = sorted([(a2 - a1) @ d1 / (d1 @ d1), (b2 - a1) @ d1 / (d1 @ d1)])
        lo, hi = max(0.0, s0), min(1.0, s1)
        if lo > hi + tol / np.linalg.norm(d1):
            return None
        p = a1 + 0.5 * (lo + hi) * d1
        t = min(1.0, max(0.0, (p - a2) @ d2 / (d2 @ d2)))
        return p, a2 + t * d2
    # Solve a1 + s d1 - (a2 + t d2) perpendicular to both d1 and d2.
    m = np.array([[d1 @ d1, -(d1 @ d2)], [d1 @ d2, -(d2 @ d2)]])
    s, t = np.linalg.solve(m, [(a2 - a1) @ d1, (a2 - a1) @ d2])
    e1, e2 = tol / np.linalg.norm(d1), tol / np.linalg.norm(d2)
    if not (-e1 <= s <= 1 + e1 and -e2 <= t <= 1 + e2):
        return None
    s, t = min(1.0, max(0.0, s)), min(1.0, max(0.0, t))
    return a1 + s * d1, a2 + t * d2


def _edge_face(pts, a, b, n, c, ring, tol):
    """Middle of the overlap of the edge's projection with a face parallel to it."""
    pa, pb = pts[a], pts[b]
    if abs((pb - pa) @ n) > tol or abs(pa @ n - c) <= tol:
        return None
    lo, hi = 0.0, 1.0
    for k in range(len(ring)):
        x, y = pts[ring[k]], pts[ring[(k + 1) % len(ring)]]
        fa = _cross(y - x, pa - x) @ n + tol * np.linalg.norm(y - x)
        fb = _cross(y - x, pb - x) @ n + tol * np.linalg.norm(y - x)
        if fa < 0 and fb < 0:
            return None
        if fa < 0:
            lo = max(lo, fa / (fa - fb))
        elif fb < 0:
            hi = min(hi, fa / (fa - fb))
    if lo > hi + tol / np.linalg.norm(pb - pa):
        return None
    p = pa + 0.5 * (lo + hi) * (pb - pa)
    return p, p + (c - p @ n) * n


def _face_face(pts, fx, fy, tol, radius):
    """Area centroid of the overlap of two anti-parallel faces (None if not 2-D)."""
    (n1, c1, r1), (n2, c2, r2) = fx, fy
    if n1 @ n2 > -1.0 + 1e-12:
        return None
    # 2-D coordinates in face x's plane.
    e1 = pts[r1[1]] - pts[r1[0]]
    e1 /= np.linalg.norm(e1)
    e2 = _cross(n1, e1)
    p1 = np.stack([pts[r1] @ e1, pts[r1] @ e2], axis=1)
    p2 = np.stack([pts[r2] @ e1, pts[r2] @ e2], axis=1)
    cand = [p for p in p1 if _inside2(p, p2, tol)] + [p for p in p2 if _inside2(p, p1, tol)]
    for k in range(len(p1)):
        for m in range(len(p2)):
            x = _cross_point(p1[k], p1[(k + 1) % len(p1)], p2[m], p2[(m + 1) % len(p2)])
            if x is not None:
                cand.append(x)
    if len(cand) < 3:
        return None
    cand = np.array(cand)
    try:
        hull = ConvexHull(cand)
    except Exception:        # flat overlap: no area
        return None
    if hull.volume <= tol * radius:
        return None
    ring = cand[hull.vertices]
    x, y = ring[:, 0], ring[:, 1]
    xs, ys = np.roll(x, -1), np.roll(y, -1)
    cr = x * ys - xs * y
    area = cr.sum() / 2
    cx, cy = ((x + xs) * cr).sum() / (6 * area), ((y + ys) * cr).sum() / (6 * area)
    p = cx * e1 + cy * e2 + c1 * n1
    return p, p + (c2 - p @ n2) * n2


def _inside2(p, ring, tol):
    """Whether p is in the convex polygon *ring* (either orientation) to tol."""
    sides = []
    for k in range(len(ring)):
        d, r = ring[(k + 1) % len(ring)] - ring[k], p - ring[k]
        sides.append((d[0] * r[1] - d[1] * r[0]) / np.linalg.norm(d))
    sides = np.array(sides)
    return bool(np.all(sides >= -tol) or np.all(sides <= tol))


def _cross_point(a, b, c, d):
    """Intersection of segments a b and c d in the plane (None if parallel or apart)."""
    r, s = b - a, d - c
    den = r[0] * s[1] - r[1] * s[0]
    if abs(den) <= 1e-14 * np.linalg.norm(r) * np.linalg.norm(s):
        return None
    w = c - a
    t = (w[0] * s[1] - w[1] * s[0]) / den
    v = (w[0] * r[1] - w[1] * r[0]) / den
    if -1e-12 <= t <= 1 + 1e-12 and -1e-12 <= v <= 1 + 1e-12:
        return a + t * r
    return None


def dedupe(chords, tol):
    """Merge chords (length, p, q) whose end points agree to *tol* in either order."""
    kept = []
    for length, p, q in chords:
        if not any(_same(p, q, kp, kq, tol) for _, kp, kq in kept):
            kept.append((length, p, q))
    return kept


def _same(p, q, kp, kq, tol):
    return (max(np.abs(p - kp).max(), np.abs(q - kq).max()) <= tol
            or max(np.abs(p - kq).max(), np.abs(q - kp).max()) <= tol)


def double_normals_vectorised(points, block=1 << 14, max_length=np.inf):
    """
    Run the same brute force over every feature pair, vectorised with numpy (O(h^2) pairs).

    Vertex-vertex, vertex-edge, vertex-face and edge-edge pairs are tried in blocks of
    *block* pairs; each chord is screened against a sample of vertices (a chord beaten by
    any vertex is not a double normal) and then tested against every vertex.  Edge-face
    and face-face pairs (parallel features only) go through the loop oracle's helpers.
    Only chords up to *max_length* long are kept (dropped before their tests).  Returns the
    deduplicated list of (length, p, q).
    """
    pts, faces, edges = structure_vectorised(points)
    radius = np.max(np.linalg.norm(pts, axis=1))
    tol = TIE * radius
    verts = np.unique(np.concatenate([ring for _, _, ring in faces]))
    hv = pts[verts]
    sample = hv[np.unique(np.concatenate([np.argmax(hv @ _DIRS.T, axis=0),
                                          np.argmin(hv @ _DIRS.T, axis=0)]))]
    edges = np.array(edges)
    found = []

    def offer(p, q, ok=None):
        if ok is not None:
            p, q = p[ok], q[ok]
        d = p - q
        length = np.linalg.norm(d, axis=1)
        keep = (length > tol) & (length <= max_length)
        p, q, d, length = p[keep], q[keep], d[keep], length[keep]
        u = d / length[:, None]
        for pts_ in (sample, hv):
            proj = u @ pts_.T
            good = ((np.einsum('ij,ij->i', p, u) >= proj.max(axis=1) - tol)
                    & (np.einsum('ij,ij->i', q, u) <= proj.min(axis=1) + tol))
            p, q, u, length = p[good], q[good], u[good], length[good]
        found.extend(zip(length, p, q))

    ii, jj = np.triu_indices(len(verts), 1)
    for lo in range(0, len(ii), block):
        offer(hv[ii[lo:lo + block]], hv[jj[lo:lo + block]])
    a, b = pts[edges[:, 0]], pts[edges[:, 1]]
    d = b - a
    dd = np.einsum('ij,ij->i', d, d)
    eps = tol / np.sqrt(dd)
    step = max(1, block // len(edges))
    for lo in range(0, len(hv), step):
        w = hv[lo:lo + step, None, :]                       # (s, 1, 3)
        t = np.einsum('sej,ej->se', w - a, d) / dd
        ok = (t >= -eps) & (t <= 1 + eps)
        t = np.where(t <= eps, 0.0, np.where(t >= 1 - eps, 1.0, t))
        p = a + t[..., None] * d
        offer(p[ok], np.broadcast_to(w, p.shape)[ok])
    for n, c, ring in faces:
        p = hv + (c - hv @ n)[:, None] * n
        x, y = pts[ring], pts[np.roll(ring, -1)]
        side = np.einsum('pkj,j->pk', np.cross((y - x)[None], p[:, None] - x[None]), n)
        ok = np.all(side >= -tol * np.linalg.norm(y - x, axis=1), axis=1)
        offer(p, hv, ok)
    rows = max(1, block // len(edges))
    for lo in range(0, len(edges), rows):
        x, y = np.nonzero(np.arange(len(edges))[None, :] > np.arange(lo, min(lo + rows, len(
            edges)))[:, None])
        pq = _edge_pairs_vec(pts, edges[x + lo], edges[y], tol)
        if pq is not None:
            offer(*pq)
    normals = np.array([f[0] for f in faces])
    for x, y in zip(*np.nonzero(np.abs(d @ normals.T) <= tol)):
        n, c, ring = faces[y]
        pq = _edge_face(pts, edges[x, 0], edges[x, 1], n, c, ring, tol)
        if pq is not None:
            offer(pq[0][None], pq[1][None])
    for x, y in zip(*np.nonzero(np.triu(normals @ normals.T <= -1.0 + 1e-12))):
        pq = _face_face(pts, faces[x], faces[y], tol, radius)
        if pq is not None:
            offer(pq[0][None], pq[1][None])
    return dedupe_sorted(found, SAME * radius)


#: Directions of the screening sample: the 26 of a cube's faces, edges and corners.
_DIRS = np.array([[x, y, z] for x in (-1, 0, 1) for y in (-1, 0, 1) for z in (-1, 0, 1)
                  if (x, y, z) != (0, 0, 0)], dtype=np.float64)


def _edge_pairs_vec(pts, first, second, tol):
    """Chords of edge pairs (first[k], second[k]): common perpendiculars, middles."""
    a1, b1 = pts[first[:, 0]], pts[first[:, 1]]
    a2, b2 = pts[second[:, 0]], pts[second[:, 1]]
    d1, d2 = b1 - a1, b2 - a2

    def dot(u, v):
        return np.einsum('ij,ij->i', u, v)

    aa, bb, cc = dot(d1, d1), dot(d2, d1), dot(d2, d2)
    r = a2 - a1
    rd1, rd2 = dot(r, d1), dot(r, d2)
    den = aa * cc - bb * bb
    par = den <= 1e-14 * aa * cc
    den = np.where(par, 1.0, den)
    s = (rd1 * cc - bb * rd2) / den
    t = (bb * rd1 - aa * rd2) / den
    e1_, e2_ = tol / np.sqrt(aa), tol / np.sqrt(cc)
    ok = ~par & (s >= -e1_) & (s <= 1 + e1_) & (t >= -e2_) & (t <= 1 + e2_)
    s = np.clip(s, 0, 1)
    t = np.clip(t, 0, 1)
    # Parallel pairs: the middle of the overlap.
    sa, sb = rd1 / aa, dot(b2 - a1, d1) / aa
    lo, hi = np.maximum(0, np.minimum(sa, sb)), np.minimum(1, np.maximum(sa, sb))
    okp = par & (lo <= hi + e1_)
    s = np.where(par, 0.5 * (lo + hi), s)
    p = a1 + s[:, None] * d1
    tp = np.clip(dot(p - a2, d2) / cc, 0, 1)
    t = np.where(par, tp, t)
    q = a2 + t[:, None] * d2
    keep = ok | okp
    if not keep.any():
        return None
    return p[keep], q[keep]


def structure_vectorised(points):
    """Return (vertices, faces, edges) as :func:`structure`, faces grouped by a k-d tree."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree
    pts = np.asarray(points, dtype=np.float64)
    radius = np.max(np.linalg.norm(pts, axis=1))
    hull = ConvexHull(pts)
    tol = TIE * radius
    planes = np.hstack([hull.equations[:, :3], -hull.equations[:, 3:] / radius])
    pairs = cKDTree(planes).query_pairs(1e-9, output_type='ndarray')
    n = len(planes)
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    _, label = connected_components(graph, directed=False)
    faces, owner = [], {}
    for g in np.unique(label):
        k = int(np.nonzero(label == g)[0][0])
        nrm, c = hull.equations[k, :3], -hull.equations[k, 3]
        idx = np.unique(hull.simplices[label == g])
        idx = idx[np.abs(pts[idx] @ nrm - c) <= 2 * tol]
        faces.append((nrm, c, _ccw(pts, idx, nrm)))
        owner[int(g)] = len(faces) - 1
    edges = set()
    for t, nb in enumerate(hull.neighbors):
        for k in range(3):
            if label[t] != label[nb[k]]:
                tri = [int(v) for m, v in enumerate(hull.simplices[t]) if m != k]
                edges.add(tuple(sorted(tri)))
    return pts, faces, sorted(edges)


def dedupe_sorted(chords, tol):
    """:func:`dedupe`, comparing only chords whose lengths agree to *tol* (sorted first)."""
    chords = sorted(chords, key=lambda c: c[0])
    kept = []
    start = 0
    for length, p, q in chords:
        while start < len(kept) and kept[start][0] < length - tol:
            start += 1
        if not any(_same(p, q, kp, kq, tol) for _, kp, kq in kept[start:]):
            kept.append((length, p, q))
    return kept
