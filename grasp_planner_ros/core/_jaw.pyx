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

# cython: boundscheck=False, wraparound=False, cdivision=True
# Indices are safe: the entry point checks every shape; vertex indices come from the
# adjacency (nbr, in 0..h-1), the face supports (written here from vertex indices) and the
# edges (0..h-1); edge and face indices come from nedge (0..E-1) and efaces (0..F-1), which
# the caller built and checked; every write to an output is tested against its capacity
# (writes past it are only counted).  cdivision: every divisor is tested positive first.
"""
The antipodal feature pairs of a convex polytope: its Gauss map against its reflection.

Each feature F of the polytope has a normal cone N(F) (a spherical polygon for a vertex, an
arc for an edge, a point for a face).  A double normal joins F and G with a chord along a
direction u in N(F) and -u in N(G): it lies in the overlay of the normal fan with its
reflection, whose cells, arcs and vertices are the antipodal pairs.  The kernel walks it:

- **faces**: for each face f (in the caller's order, in which consecutive normals are
  near; each descent starts from the last answer), the vertex minimising n_f . v by steepest descent on the hull graph, then the
  support set (every vertex within ``tol`` of that minimum: a vertex, an edge or a face,
  connected in the graph for a linear function) by a breadth-first search;
- **edges**: for each edge e = ab between faces f1 and f2, its arc u(t) = n1 + t (n2 - n1),
  t in [0, 1].  The antipodal vertex minimises u(t) . v = s1(v) + t D(v), the lower envelope
  of lines s1 + t D; the walk follows it from the support set of f1, moving to the
  neighbour whose line crosses first (its slope D strictly lower, so at most h moves), and
  at each crossing takes the support set of u(t) (an edge of the polytope, or a face when
  the arc passes through a reflected face normal).

Emitted (type, i, j) triples, always oriented "i is maximal along u, j minimal":
VV (vertex a or b of e, antipodal vertex), VE (antipodal vertex, e), VF (vertex, face),
EE (e, antipodal edge), EF (edge, face parallel to it), FF (face, antiparallel face).  The
kernel only proposes pairs: every double normal's feature pair (closed cones, to ``tol``)
is among them, and the Python layer builds and tests each chord.  Cost: O(h + k) pairs, k
the crossings, plus the lengths of the walks (short when each starts from a neighbour's
answer).
"""

from libc.math cimport sqrt

# Pair types (the Python layer names them).
cdef enum:
    T_VV, T_VE, T_VF, T_EE, T_EF, T_FF

PAIR_VV, PAIR_VE, PAIR_VF, PAIR_EE, PAIR_EF, PAIR_FF = T_VV, T_VE, T_VF, T_EE, T_EF, T_FF

# Result codes.
cdef enum:
    C_OK, C_SUPPORT_FULL, C_NO_PROGRESS

OK, SUPPORT_FULL, NO_PROGRESS = C_OK, C_SUPPORT_FULL, C_NO_PROGRESS


cdef struct Mesh:
    const double *v          # (h, 3) vertices
    const long long *nstart  # (h + 1,) adjacency runs
    const long long *nbr     # neighbours
    const long long *nedge   # edge of each adjacency entry
    const long long *efaces  # (E, 2) the two faces of each edge
    const double *fn         # (F, 3) unit outward face normals
    long long *mark          # (h,) scratch stamps
    long long *stack         # (2 h,) scratch support sets
    long long stamp
    long long h


cdef struct Out:
    long long *pairs         # (cap, 3)
    long long cap
    long long count


cdef inline double _dot(const double *u, const double *v, long long i) noexcept nogil:
    return u[0] * v[3 * i] + u[1] * v[3 * i + 1] + u[2] * v[3 * i + 2]


cdef inline void _emit(Out *out, long long kind, long long i, long long j) noexcept nogil:
    if out.count < out.cap:
        out.pairs[3 * out.count] = kind
        out.pairs[3 * out.count + 1] = i
        out.pairs[3 * out.count + 2] = j
    out.count += 1


cdef long long _descend(Mesh *m, const double *u, long long w) noexcept nogil:
    """Return a vertex minimising u . v, by steepest descent from *w*."""
    cdef long long k, x, best
    cdef double fw, fx, fb
    cdef long long steps = 0
    while steps <= m.h:
        fw = _dot(u, m.v, w)
        best = -1
        fb = fw
        for k in range(m.nstart[w], m.nstart[w + 1]):
            x = m.nbr[k]
            fx = _dot(u, m.v, x)
            if fx < fb:
                fb = fx
                best = x
        if best < 0:
            return w
        w = best
        steps += 1
    return w


cdef long long _support(Mesh *m, const double *u, long long w, double tol) noexcept nogil:
    """Fill m.stack with the vertices within tol |u| of u . v[w] (connected), return count."""
    cdef long long n = 1, head = 0, k, x, s
    cdef double thr = _dot(u, m.v, w) + tol * sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2])
    m.stamp += 1
    m.mark[w] = m.stamp
    m.stack[0] = w
    while head < n:
        s = m.stack[head]
        head += 1
        for k in range(m.nstart[s], m.nstart[s + 1]):
            x = m.nbr[k]
            if m.mark[x] != m.stamp and _dot(u, m.v, x) <= thr:
                m.mark[x] = m.stamp
                m.stack[n] = x
                n += 1
    return n


cdef long long _face_of(Mesh *m, const long long *sup, long long n, const double *u,
                        double cos_tol) noexcept nogil:
    """Return the face anti-parallel to u holding an edge of the marked set *sup*, or -1."""
    cdef long long i, k, x, e, side, f, best = -1
    cdef double un = sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]), c, cb = 1.0
    if un <= 0.0:
        return -1
    for i in range(n):
        for k in range(m.nstart[sup[i]], m.nstart[sup[i] + 1]):
            x = m.nbr[k]
            if m.mark[x] != m.stamp:
                continue
            e = m.nedge[k]
            for side in range(2):
                f = m.efaces[2 * e + side]
                c = (m.fn[3 * f] * u[0] + m.fn[3 * f + 1] * u[1] + m.fn[3 * f + 2] * u[2]) / un
                if c < cb:
                    cb = c
                    best = f
    if best >= 0 and cb <= -1.0 + cos_tol:
        return best
    return -1


cdef void _pairs_within(Mesh *m, Out *out, long long e, long long a, long long b,
                        const long long *sup, long long n) noexcept nogil:
    """Emit VV, VE for every vertex of the marked set and EE for every edge inside it."""
    cdef long long i, k, s
    for i in range(n):
        s = sup[i]
        _emit(out, T_VV, a, s)
        _emit(out, T_VV, b, s)
        _emit(out, T_VE, s, e)
        for k in range(m.nstart[s], m.nstart[s + 1]):
            if m.nbr[k] > s and m.mark[m.nbr[k]] == m.stamp:
                _emit(out, T_EE, e, m.nedge[k])


cdef long long _event(Mesh *m, Out *out, long long e, long long a, long long b,
                      const long long *sup, long long n, const double *u, const double *dn,
                      double dn_norm, long long w, double tol, double cos_tol) noexcept nogil:
    """
    Emit the pairs of edge e at a point u of its arc with antipodal support set *sup*.

    The set must be marked with the current stamp.  Returns the vertex that the walk
    continues from: the lowest slope D of the set (w itself unless strictly lower).
    """
    cdef long long i, k, s, g, nxt = w, tied = 0
    cdef double d, dbest = _dot(dn, m.v, w)
    # (the tied vertices are listed after the set: the stack holds 2 h entries)
    g = _face_of(m, sup, n, u, cos_tol) if n >= 3 else -1
    if g >= 0:
        _emit(out, T_EF, e, g)
        _emit(out, T_VF, a, g)
        _emit(out, T_VF, b, g)
    else:
        _pairs_within(m, out, e, a, b, sup, n)
    for i in range(n):
        d = _dot(dn, m.v, sup[i])
        if d < dbest:
            dbest = d
            nxt = sup[i]
    # Vertices tied with the next one in slope too: an edge parallel to e runs along the arc.
    for i in range(n):
        if _dot(dn, m.v, sup[i]) <= dbest + tol * dn_norm:
            tied += 1
    if g >= 0 and tied >= 2:
        m.stamp += 1
        k = 0
        for i in range(n):
            s = sup[i]
            if _dot(dn, m.v, s) <= dbest + tol * dn_norm:
                m.mark[s] = m.stamp
                m.stack[n + k] = s
                k += 1
        _pairs_within(m, out, e, a, b, &m.stack[n], k)
    return nxt


cdef int _walk_edge(Mesh *m, Out *out, long long e, long long a, long long b,
                    const long long *fsup_off, const long long *fsup_len,
                    const long long *fsup, double tol, double cos_tol) noexcept nogil:
    """Walk the arc of edge e, emitting its antipodal pairs; return a result code."""
    cdef long long f1 = m.efaces[2 * e], f2 = m.efaces[2 * e + 1]
    cdef const double *n1 = &m.fn[3 * f1]
    cdef const double *n2 = &m.fn[3 * f2]
    cdef double dn[3]
    cdef double u[3]
    cdef double dn_norm, lam = 0.0, best, root, s1w, dw, sx, dx
    cdef long long i, k, x, w, bw, n, steps = 0
    for i in range(3):
        dn[i] = n2[i] - n1[i]
    dn_norm = sqrt(dn[0] * dn[0] + dn[1] * dn[1] + dn[2] * dn[2])
    # Start: the support set of n1, copied into the scratch stack and marked.
    n = fsup_len[f1]
    m.stamp += 1
    for i in range(n):
        m.stack[i] = fsup[fsup_off[f1] + i]
        m.mark[m.stack[i]] = m.stamp
    w = _event(m, out, e, a, b, m.stack, n, n1, dn, dn_norm, m.stack[0], tol, cos_tol)
    while True:
        _emit(out, T_VV, a, w)
        _emit(out, T_VV, b, w)
        _emit(out, T_VE, w, e)
        s1w = _dot(n1, m.v, w)
        dw = _dot(dn, m.v, w)
        best = 2.0
        bw = -1
        for k in range(m.nstart[w], m.nstart[w + 1]):
            x = m.nbr[k]
            dx = _dot(dn, m.v, x)
            if dx < dw:
                sx = _dot(n1, m.v, x)
                root = (sx - s1w) / (dw - dx)
                if root < lam:
                    root = lam
                if root < best:
                    best = root
                    bw = x
        if bw < 0 or best >= 1.0:
            break
        for i in range(3):
            u[i] = n1[i] + best * dn[i]
        n = _support(m, u, w, tol)
        w = _event(m, out, e, a, b, m.stack, n, u, dn, dn_norm, w, tol, cos_tol)
        lam = best
        steps += 1
        if steps > m.h:
            return C_NO_PROGRESS
    n = fsup_len[f2]
    m.stamp += 1
    for i in range(n):
        m.stack[i] = fsup[fsup_off[f2] + i]
        m.mark[m.stack[i]] = m.stamp
    _event(m, out, e, a, b, m.stack, n, n2, dn, dn_norm, m.stack[0], tol, cos_tol)
    return C_OK


def antipodal_pairs(const double[:, ::1] v, const long long[::1] nstart,
                    const long long[::1] nbr, const long long[::1] nedge,
                    const long long[:, ::1] edges, const long long[:, ::1] efaces,
                    const double[:, ::1] fn, const long long[::1] forder, long long first,
                    double tol, double cos_tol, long long[::1] fsup_off,
                    long long[::1] fsup_len, long long[::1] fsup, long long[:, ::1] pairs, long long[::1] mark,
                    long long[::1] stack):
    """
    Propose the antipodal feature pairs of a convex polytope (see the module docstring).

    *v* (h, 3) vertices; *nstart* (h + 1,), *nbr* and *nedge* (2 E,) the adjacency (runs of
    neighbours and their edges); *edges* (E, 2); *efaces* (E, 2) the faces on either side;
    *fn* (F, 3) unit outward normals; *forder* (F,) the faces in an order where
    consecutive normals are near (any order is correct; a near one keeps descents short);
    *first* a vertex to start from; *tol* (length) the support tie tolerance; *cos_tol* how
    close to -1 a face normal's cosine with u must be to be u's antipodal face.  Scratch and
    outputs: *fsup_off*, *fsup_len* (F,) each face's support run in *fsup* (any capacity), *pairs* (any capacity, 3),
    *mark* (h,) and *stack* (2 h,).

    Returns
    -------
    (code, count) : (int, int)
        OK with count pairs written (more than ``len(pairs)``: retry with that capacity),
        SUPPORT_FULL (retry with a larger *fsup*), or NO_PROGRESS (internal failure).

    """
    cdef long long h = v.shape[0], E = edges.shape[0], F = fn.shape[0]
    cdef long long i, j, f, w, n, g, used = 0
    cdef int code = C_OK
    cdef Mesh m
    cdef Out out
    if (nstart.shape[0] != h + 1 or nbr.shape[0] != nedge.shape[0] or efaces.shape[0] != E
            or forder.shape[0] != F or fsup_off.shape[0] != F or fsup_len.shape[0] != F
            or mark.shape[0] != h
            or stack.shape[0] != 2 * h or not 0 <= first < h or nstart[h] != nbr.shape[0]
            or h < 4 or F < 4 or E < 6 or edges.shape[1] != 2 or efaces.shape[1] != 2
            or fn.shape[1] != 3 or v.shape[1] != 3 or pairs.shape[1] != 3
            or pairs.shape[0] < 1 or fsup.shape[0] < 1):
        raise ValueError('internal: antipodal_pairs called with inconsistent arrays')
    m.v = &v[0, 0]
    m.nstart = &nstart[0]
    m.nbr = &nbr[0]
    m.nedge = &nedge[0]
    m.efaces = &efaces[0, 0]
    m.fn = &fn[0, 0]
    m.mark = &mark[0]
    m.stack = &stack[0]
    m.stamp = 0
    m.h = h
    for i in range(h):
        mark[i] = 0
    out.pairs = &pairs[0, 0]
    out.cap = pairs.shape[0]
    out.count = 0
    with nogil:
        w = first
        for i in range(F):
            f = forder[i]
            w = _descend(&m, &m.fn[3 * f], w)
            n = _support(&m, &m.fn[3 * f], w, tol)
            if used + n > fsup.shape[0]:
                code = C_SUPPORT_FULL
                break
            for j in range(n):
                fsup[used + j] = m.stack[j]
            fsup_off[f] = used
            fsup_len[f] = n
            if n == 1:
                _emit(&out, T_VF, w, f)
            elif n >= 3:
                g = _face_of(&m, m.stack, n, &m.fn[3 * f], cos_tol)
                if g >= 0:
                    _emit(&out, T_FF, f, g)
                else:
                    for j in range(n):
                        _emit(&out, T_VF, m.stack[j], f)
            else:
                for j in range(n):
                    _emit(&out, T_VF, m.stack[j], f)
                for j in range(m.nstart[m.stack[0]], m.nstart[m.stack[0] + 1]):
                    if m.nbr[j] == m.stack[1]:
                        _emit(&out, T_EF, m.nedge[j], f)
            used += n
        if code == C_OK:
            code = _edges(&m, &out, edges, &fsup_off[0], &fsup_len[0], &fsup[0], tol,
                          cos_tol)
    return code, out.count


cdef int _edges(Mesh *m, Out *out, const long long[:, ::1] edges,
                const long long *fsup_off, const long long *fsup_len, long long *fsup,
                double tol, double cos_tol) noexcept nogil:
    """Walk every edge's arc; return a result code."""
    cdef long long e
    cdef int code
    for e in range(edges.shape[0]):
        code = _walk_edge(m, out, e, edges[e, 0], edges[e, 1], fsup_off, fsup_len, fsup,
                          tol, cos_tol)
        if code != C_OK:
            return code
    return C_OK


# Chord kinds written by pair_chords (the Python layer's KIND_NAMES indices).
cdef enum:
    K_VV, K_VE, K_VF, K_EE, K_EF, K_PEE, K_FF


cdef inline bint _maximal(const double *v, const long long *nstart, const long long *nbr,
                          const double *u, long long i, double tol) noexcept nogil:
    """Whether vertex i is maximal along u against every neighbour (closed cone, to tol)."""
    cdef long long k, x
    cdef double base = _dot(u, v, i)
    for k in range(nstart[i], nstart[i + 1]):
        x = nbr[k]
        if _dot(u, v, x) - base > tol:
            return False
    return True


cdef inline double _snap(double t, double eps) noexcept nogil:
    """Clamp t to [0, 1]; within eps of an end, the end itself."""
    if t <= eps:
        return 0.0
    if t >= 1.0 - eps:
        return 1.0
    return t


cdef inline long long _write(double *out, long long row, const double *p, const double *q,
                             int kind) noexcept nogil:
    cdef int a
    for a in range(3):
        out[7 * row + a] = p[a]
        out[7 * row + 3 + a] = q[a]
    out[7 * row + 6] = kind
    return row + 1


cdef bint _chord_ok(const double *v, const long long *nstart, const long long *nbr,
                    const double *p, const double *q, long long p0, long long p1,
                    long long q0, double tol) noexcept nogil:
    """Whether p - q is non-zero with p0, p1 maximal along it and q0 minimal (-1: none)."""
    cdef double u[3]
    cdef double nu[3]
    cdef double length = 0.0
    cdef int a
    for a in range(3):
        u[a] = p[a] - q[a]
        length += u[a] * u[a]
    length = sqrt(length)
    if length <= tol:
        return False
    for a in range(3):
        u[a] /= length
        nu[a] = -u[a]
    if p0 >= 0 and not _maximal(v, nstart, nbr, u, p0, tol):
        return False
    if p1 >= 0 and not _maximal(v, nstart, nbr, u, p1, tol):
        return False
    return q0 < 0 or _maximal(v, nstart, nbr, nu, q0, tol)


def pair_chords(const double[:, ::1] v, const long long[::1] nstart, const long long[::1] nbr,
                const long long[:, ::1] edges, const double[:, ::1] fn, const double[::1] fc,
                const long long[::1] fstart, const long long[::1] fa, const long long[::1] fb,
                const long long[:, ::1] pairs, double tol, double sin2_tol,
                double[:, ::1] out):
    """
    Build and test the chord of every VV, VE, VF and EE pair (rows of *pairs*).

    A pair's chord is kept when it is a double normal (closed cones, to *tol*) and its
    contacts are in the relative interiors of the pair's features (a foot at a vertex or on
    a face's boundary is the chord of a lower pair, which the walk proposes too).  Parallel
    edge pairs give the middle of their overlap.  Writes rows p (3), q (3), kind to *out*
    (at least as many rows as *pairs*); returns the count.
    """
    cdef long long n = pairs.shape[0], r, row = 0, i, j, a, b, k, x, y
    cdef double p[3]
    cdef double q[3]
    cdef double d1[3]
    cdef double w[3]
    cdef double t, s, dd, eps, side, ex, ey, ez
    cdef double *o
    cdef int c
    cdef bint inside
    if (out.shape[0] < n or out.shape[1] != 7 or pairs.shape[1] != 3 or v.shape[1] != 3
            or nstart.shape[0] != v.shape[0] + 1 or fstart.shape[0] != fn.shape[0] + 1
            or fc.shape[0] != fn.shape[0] or fa.shape[0] != fb.shape[0]):
        raise ValueError('internal: pair_chords called with inconsistent arrays')
    if n == 0:
        return 0
    o = &out[0, 0]
    with nogil:
        for r in range(n):
            i = pairs[r, 1]
            j = pairs[r, 2]
            if pairs[r, 0] == T_VV:
                if i == j:
                    continue
                for c in range(3):
                    p[c] = v[i, c]
                    q[c] = v[j, c]
                if _chord_ok(&v[0, 0], &nstart[0], &nbr[0], p, q, i, -1, j, tol):
                    row = _write(o, row, p, q, K_VV)
            elif pairs[r, 0] == T_VE:
                a = edges[j, 0]
                b = edges[j, 1]
                dd = 0.0
                t = 0.0
                for c in range(3):
                    d1[c] = v[b, c] - v[a, c]
                    dd += d1[c] * d1[c]
                    t += (v[i, c] - v[a, c]) * d1[c]
                t /= dd
                eps = tol / sqrt(dd)
                if t <= eps or t >= 1.0 - eps:
                    continue
                for c in range(3):
                    p[c] = v[a, c] + t * d1[c]
                    q[c] = v[i, c]
                if _chord_ok(&v[0, 0], &nstart[0], &nbr[0], p, q, a, b, i, tol):
                    row = _write(o, row, p, q, K_VE)
            elif pairs[r, 0] == T_VF:
                s = fc[j]
                for c in range(3):
                    s -= fn[j, c] * v[i, c]
                for c in range(3):
                    p[c] = v[i, c] + s * fn[j, c]
                    q[c] = v[i, c]
                inside = True
                for k in range(fstart[j], fstart[j + 1]):
                    x = fa[k]
                    y = fb[k]
                    ex = v[y, 0] - v[x, 0]
                    ey = v[y, 1] - v[x, 1]
                    ez = v[y, 2] - v[x, 2]
                    w[0] = ey * (p[2] - v[x, 2]) - ez * (p[1] - v[x, 1])
                    w[1] = ez * (p[0] - v[x, 0]) - ex * (p[2] - v[x, 2])
                    w[2] = ex * (p[1] - v[x, 1]) - ey * (p[0] - v[x, 0])
                    side = w[0] * fn[j, 0] + w[1] * fn[j, 1] + w[2] * fn[j, 2]
                    # Strictly inside only: on the boundary it is a vertex-edge chord.
                    if side <= tol * sqrt(ex * ex + ey * ey + ez * ez):
                        inside = False
                        break
                if inside and _chord_ok(&v[0, 0], &nstart[0], &nbr[0], p, q, -1, -1, i, tol):
                    row = _write(o, row, p, q, K_VF)
            elif pairs[r, 0] == T_EE:
                row = _edge_edge(&v[0, 0], &nstart[0], &nbr[0], edges[i, 0], edges[i, 1],
                                 edges[j, 0], edges[j, 1], tol, sin2_tol, o, row)
    return row


cdef long long _edge_edge(const double *v, const long long *nstart, const long long *nbr,
                          long long a1, long long b1, long long a2, long long b2, double tol,
                          double sin2_tol, double *o, long long row) noexcept nogil:
    """Common perpendicular of edges a1 b1 (maximal) and a2 b2 (minimal), interior feet."""
    cdef double d1[3]
    cdef double d2[3]
    cdef double rr[3]
    cdef double p[3]
    cdef double q[3]
    cdef double aa = 0.0, bb = 0.0, cc = 0.0, de = 0.0, ee = 0.0, den, s, t, e1, e2
    cdef double sa, sb, lo, hi, tb = 0.0
    cdef int c, kind = K_EE
    for c in range(3):
        d1[c] = v[3 * b1 + c] - v[3 * a1 + c]
        d2[c] = v[3 * b2 + c] - v[3 * a2 + c]
        rr[c] = v[3 * a1 + c] - v[3 * a2 + c]
        aa += d1[c] * d1[c]
        bb += d1[c] * d2[c]
        cc += d2[c] * d2[c]
        de += d1[c] * rr[c]
        ee += d2[c] * rr[c]
    den = aa * cc - bb * bb
    e1 = tol / sqrt(aa)
    e2 = tol / sqrt(cc)
    if den <= sin2_tol * aa * cc:
        # Parallel: the middle of the overlap of a2 b2's span on line 1 with a1 b1.
        sa = -de / aa
        for c in range(3):
            tb += (v[3 * b2 + c] - v[3 * a1 + c]) * d1[c]
        sb = tb / aa
        lo = max(0.0, min(sa, sb))
        hi = min(1.0, max(sa, sb))
        if hi - lo <= e1:
            return row          # a point: a vertex chord
        s = 0.5 * (lo + hi)
        t = 0.0
        for c in range(3):
            p[c] = v[3 * a1 + c] + s * d1[c]
            t += (p[c] - v[3 * a2 + c]) * d2[c]
        t = min(1.0, max(0.0, t / cc))
        kind = K_PEE
    else:
        s = (bb * ee - cc * de) / den
        t = (aa * ee - bb * de) / den
        if s <= e1 or s >= 1.0 - e1 or t <= e2 or t >= 1.0 - e2:
            return row          # outside, or a foot at a vertex: a lower pair's chord
        for c in range(3):
            p[c] = v[3 * a1 + c] + s * d1[c]
    for c in range(3):
        q[c] = v[3 * a2 + c] + t * d2[c]
    if _chord_ok(v, nstart, nbr, p, q, a1, b1, a2, tol) and \
            _chord_ok(v, nstart, nbr, p, q, -1, -1, b2, tol):
        row = _write(o, row, p, q, kind)
    return row
