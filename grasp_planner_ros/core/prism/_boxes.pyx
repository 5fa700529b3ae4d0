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
# Indices are safe: the entry points check every array against the hull size h and each
# other (cols (3, h), sqn (h,), clusters' vertex ranges within 0..h, the entries of the
# lists they are given below h and within their pools, scratch rows of >= h (or the
# longest list), gbuf (4, g) with caps (>= g), stacks of equal length, flags >= 3 m).
# Inside, every list entry is a vertex index copied from such a list or a cluster range;
# pool writes are checked against the pool size (-1 when full), stack pushes against the
# stack size, gathers against g (only lists of at most g entries are gathered), the cap
# maxima of a list go to caps g at a time, and the root's runs to stack buffers _RUN at
# a time.
"""
The branch and bound of the 3-D solver: axis-angle boxes of SO(3) with candidate lists.

A box holds the rotations within d (its rotation radius, sqrt 3 times its half-width) of
its centre frame R0, so face k's normal stays in the cap of radius d about u0 = R0 e_k.
Per face a box keeps the *candidates*: the vertices that can be the support somewhere in
the cap.  Its bound is the sum over faces of the exact maximum of (v - t).u over the cap
and the candidates, measured from the meeting point t of the centre supports' normal lines
(``meeting_point``; F does not depend on the origin).  Children inherit their parent's
lists; a box whose lists are small is *resolved*: the best Procrustes value over its
candidate triples closes it.  Root boxes test all vertices, skipping whole clusters.

Conventions as in :mod:`._closed_forms`: ``cols`` (3, h) float64 holds the unit-radius
vertices as rows x, y, z; ``sqn`` (h,) their squared norms; frames are (3, 3) float64, C
order; ``clusters`` (m, 6) float64 as in :mod:`._ascent` (rows: centre x, y, z, radius,
first, end of the Morton-ordered vertex runs).  Candidate lists are int32 vertex indices;
``offs`` and ``cnts`` (3,) int64 place face k's list at src[offs[k]:offs[k] + cnts[k]].

One box evaluation serves every box.  Its loops read the parent's lists contiguously when
they fit in the gather buffer ``gbuf`` (4, g: rows x, y, z, squared norm; gathered once
for the eight children), so that they vectorise, else through the lists' indices
(gathering those in chunks for each pass measured slower).
"""

from libc.math cimport INFINITY, M_PI, acos, cos, sin, sqrt
from libc.string cimport memmove

from ._ascent cimport check_clusters, cluster_support
from ._closed_forms cimport (GP_SQRT3, aa_frame, cap_max, face_normals, meeting_point,
                             positive, procrustes_sq, score)

cdef enum:
    _DONE = 0
    _BUDGET = 1
    _POOL_FULL = 2

#: Status codes of :func:`branch_and_bound`.
DONE, BUDGET, POOL_FULL = _DONE, _BUDGET, _POOL_FULL

# Supports of unit-radius points are at most 1: 3 bounds F, the open bound reported when
# a full pool or stack stops the search.
cdef double _TRIVIAL_BOUND = 3.0

cdef enum:
    _RUN = 64       # vertices per pass over a root's cluster runs (stack buffers)

cdef enum:          # what became of a child box
    _CLOSED = 0     # outside the domain, below the lower bound, or resolved
    _PUSHED = 1     # left open on the stack
    _FULL = -1      # the pool or the stack is full


ctypedef struct Verts:
    const double* x
    const double* y
    const double* z
    const double* q         # squared norms
    Py_ssize_t h


ctypedef struct Coords:
    const double* x         # coordinates of some list entries: entry j's at [j], or at
    const double* y         # [idx[j]] when idx is not NULL
    const double* z
    const double* q
    const int* idx


ctypedef struct Scratch:
    double* s               # (3, stride): face k's dots v.u_k from s + k stride
    Py_ssize_t stride       # >= the longest list (h in the search)
    double* g               # (4, gcap) gather buffer: rows x, y, z, squared norm
    Py_ssize_t gcap
    double* caps            # (gcap,) cap maxima of up to gcap entries


ctypedef struct Lists:
    const int* idx[3]       # face k's candidates idx[k][0:cnt[k]] (vertex indices)
    Py_ssize_t cnt[3]
    bint gathered           # their coordinates are in g, face k's from column gofs[k]
    Py_ssize_t gofs[3]


ctypedef struct Cap:
    double radius           # rotation radius d of a box
    double cd               # cos d
    double sd               # sin d
    double chord            # 2 sin(d / 2), the largest move of a unit vector
    double c2               # chord^2


ctypedef struct Box:
    double u[9]             # face normals u_k = u[3 k:3 k + 3]
    double h0[3]            # centre support values h(u_k)
    long long sup[3]        # centre supports
    double t[4]             # origin (meeting point) and |t|^2
    Py_ssize_t cnt[3]       # candidates written per face (0 when none)


cdef inline Cap _cap(double radius) noexcept nogil:
    """Return the cap constants of rotation radius ``radius``."""
    cdef Cap c
    c.radius = radius
    c.cd = cos(radius)
    c.sd = sin(radius)
    c.chord = 2.0 * sin(0.5 * radius)
    c.c2 = c.chord * c.chord
    return c


cdef inline double _dot(const double* a, const double* b) noexcept nogil:
    """Return a.b for 3-vectors."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


cdef inline double _hi(double a, double b) noexcept nogil:
    """Return the larger of a and b (no NaN occurs; a select, where fmax is a libm call)."""
    return a if a > b else b


cdef inline double _lo(double a, double b) noexcept nogil:
    """Return the smaller of a and b (no NaN occurs)."""
    return a if a < b else b


# --- Loops over list entries ---------------------------------------------------------------
#
# A Coords reads entry j's coordinates at [j] (contiguous: gathered lists, vertex runs) or
# at [idx[j]] (lists read in place).  Each loop body is written once, as a function of the
# position i of the coordinates; each loop comes in both forms (the branch is outside it),
# so that the contiguous one vectorises.


cdef inline double _dot_at(const Coords* c, Py_ssize_t i, const double* u) noexcept nogil:
    """Return v.u for the coordinates at position i of c."""
    return c.x[i] * u[0] + c.y[i] * u[1] + c.z[i] * u[2]


cdef inline void _dots(const Coords* c, Py_ssize_t n, const double* u,
                       double* out) noexcept nogil:
    """Write out[j] = v_j.u for the entries j < n of c."""
    cdef Py_ssize_t j
    if c.idx == NULL:
        for j in range(n):
            out[j] = _dot_at(c, j, u)
    else:
        for j in range(n):
            out[j] = _dot_at(c, c.idx[j], u)


cdef inline double _cap_at(const Coords* c, Py_ssize_t i, double su, const double* t,
                           const Cap* cap) noexcept nogil:
    """Return the cap maximum of v - t for the coordinates at position i (su = (v - t).u0)."""
    cdef double w2 = c.q[i] - 2.0 * (c.x[i] * t[0] + c.y[i] * t[1] + c.z[i] * t[2]) + t[3]
    return cap_max(su, positive(w2), cap.cd, cap.sd)


cdef inline void _caps(const Coords* c, Py_ssize_t n, const double* s, double tu,
                       const double* t, const Cap* cap, double* out) noexcept nogil:
    """Write out[j] = the cap maximum of v_j - t (s[j] = v_j.u0, tu = t.u0), j < n."""
    cdef Py_ssize_t j
    if c.idx == NULL:
        for j in range(n):
            out[j] = _cap_at(c, j, s[j] - tu, t, cap)
    else:
        for j in range(n):
            out[j] = _cap_at(c, c.idx[j], s[j] - tu, t, cap)


cdef inline double _max(const double* a, Py_ssize_t n, double m) noexcept nogil:
    """Return max(m, a[0:n]): four running maxima (the order does not change a maximum)."""
    cdef Py_ssize_t j, n4 = n - n % 4
    cdef double m1 = m, m2 = m, m3 = m
    for j in range(0, n4, 4):
        m = _hi(a[j], m)
        m1 = _hi(a[j + 1], m1)
        m2 = _hi(a[j + 2], m2)
        m3 = _hi(a[j + 3], m3)
    for j in range(n4, n):
        m = _hi(a[j], m)
    return _hi(_hi(m, m1), _hi(m2, m3))


cdef inline Py_ssize_t _argmax(const double* a, Py_ssize_t n) noexcept nogil:
    """Return the first j < n (n >= 1) with the largest a[j]: its maximum, then a search."""
    cdef double top = _max(a, n, a[0])
    cdef Py_ssize_t j = 0
    while j < n - 1 and a[j] != top:
        j += 1
    return j


cdef inline bint _candidate_at(const Coords* c, Py_ssize_t i, double gap, double c2,
                               const double* w) noexcept nogil:
    """
    Return whether the vertex at position i of c may be a support somewhere in the cap.

    gap = h(u0) - slack - v.u0; kept when gap <= 0 or gap^2 <= c2 |v - w|^2, c2 the squared
    chord of the cap radius and w (4,) the centre support and its squared norm: every
    support of a direction in the cap passes.
    """
    cdef double d2 = c2 * (c.q[i] - 2.0 * (c.x[i] * w[0] + c.y[i] * w[1] + c.z[i] * w[2])
                           + w[3])
    return (gap <= 0.0) | (d2 >= gap * gap)


cdef inline Py_ssize_t _put(int* dst, Py_ssize_t size, Py_ssize_t write, int vertex,
                            bint keep) noexcept nogil:
    """
    Write vertex at dst[write]; return the end, past it when kept (-1: kept, dst full).

    Branch free on keep: the next entry overwrites one not kept.
    """
    if write >= size:
        return -1 if keep else write
    dst[write] = vertex
    return write + keep


cdef inline Py_ssize_t _append(const Coords* c, Py_ssize_t n, const double* s, double lim,
                               double c2, const double* w, const int* ids, Py_ssize_t first,
                               int* dst, Py_ssize_t size, Py_ssize_t write) noexcept nogil:
    """
    Append to dst[write:] the entries j < n of c that may be a support in the cap.

    Entry j is vertex ids[j] (first + j when ids is NULL); its gap is lim - s[j] with
    lim = h(u0) - slack and s[j] = v.u0 (:func:`_candidate_at`).  Returns the new end, -1
    when dst (``size`` entries) is full.
    """
    cdef Py_ssize_t j
    if c.idx == NULL:
        for j in range(n):
            write = _put(dst, size, write, <int>(first + j) if ids == NULL else ids[j],
                         _candidate_at(c, j, lim - s[j], c2, w))
            if write < 0:
                return -1
    else:
        for j in range(n):
            write = _put(dst, size, write, ids[j],
                         _candidate_at(c, c.idx[j], lim - s[j], c2, w))
            if write < 0:
                return -1
    return write


cdef inline void _vertex_row(const Verts* v, long long i, double* out) noexcept nogil:
    """Write vertex i and its squared norm to out (4,)."""
    out[0] = v.x[i]
    out[1] = v.y[i]
    out[2] = v.z[i]
    out[3] = v.q[i]


# --- One box evaluation --------------------------------------------------------------------


cdef void _gather_lists(const Verts* v, Lists* p, const Scratch* w) noexcept nogil:
    """Copy the coordinates of the lists p into w.g when they fit (else p.gathered is 0)."""
    cdef Py_ssize_t j, at = 0
    cdef int k, i
    p.gathered = p.cnt[0] + p.cnt[1] + p.cnt[2] <= w.gcap
    if not p.gathered:
        return
    for k in range(3):
        p.gofs[k] = at
        for j in range(p.cnt[k]):
            i = p.idx[k][j]
            w.g[at] = v.x[i]
            w.g[w.gcap + at] = v.y[i]
            w.g[2 * w.gcap + at] = v.z[i]
            w.g[3 * w.gcap + at] = v.q[i]
            at += 1


cdef inline void _face(const Verts* v, const Lists* p, const Scratch* w, int k,
                       Coords* c) noexcept nogil:
    """Point c at face k's entries: in w.g when gathered, else through their indices."""
    cdef Py_ssize_t at
    if p.gathered:
        at = p.gofs[k]
        c.x = w.g + at
        c.y = w.g + w.gcap + at
        c.z = w.g + 2 * w.gcap + at
        c.q = w.g + 3 * w.gcap + at
        c.idx = NULL
    else:
        c.x = v.x
        c.y = v.y
        c.z = v.z
        c.q = v.q
        c.idx = p.idx[k]


cdef inline void _from(const Coords* c, Py_ssize_t lo, Coords* out) noexcept nogil:
    """Point out at the entries of c from lo on."""
    out[0] = c[0]
    if c.idx == NULL:
        out.x = c.x + lo
        out.y = c.y + lo
        out.z = c.z + lo
        out.q = c.q + lo
    else:
        out.idx = c.idx + lo


cdef void _supports(const Verts* v, const Lists* p, const Scratch* w, Box* b) noexcept nogil:
    """Write the dots v.u_k of face k's entries to w.s row k, and the centre supports."""
    cdef Coords c
    cdef Py_ssize_t j
    cdef double* s
    cdef int k
    for k in range(3):
        s = w.s + k * w.stride
        _face(v, p, w, k, &c)
        _dots(&c, p.cnt[k], b.u + 3 * k, s)
        j = _argmax(s, p.cnt[k])
        b.h0[k] = s[j]
        b.sup[k] = p.idx[k][j]


cdef double _cap_bound(const Verts* v, const Lists* p, const Scratch* w, const Box* b,
                       const Cap* cap) noexcept nogil:
    """
    Return the sum over faces of the largest cap maximum of v - t over the entries.

    The cap maxima go to w.caps gcap at a time: the loop that computes them vectorises,
    the maximum is taken after it.
    """
    cdef Coords face, c
    cdef Py_ssize_t lo, n
    cdef double bound = 0.0, tu, top
    cdef int k
    for k in range(3):
        tu = _dot(b.t, b.u + 3 * k)
        top = b.h0[k] - tu
        _face(v, p, w, k, &face)
        lo = 0
        while lo < p.cnt[k]:
            n = min(w.gcap, p.cnt[k] - lo)
            _from(&face, lo, &c)
            _caps(&c, n, w.s + k * w.stride + lo, tu, b.t, cap, w.caps)
            top = _max(w.caps, n, top)
            lo += n
        bound += top
    return bound


cdef Py_ssize_t _write_lists(const Verts* v, const Lists* p, const Scratch* w, Box* b,
                             const Cap* cap, double slack, int* dst, Py_ssize_t size,
                             Py_ssize_t write) noexcept nogil:
    """Append each face's candidates to dst from ``write``; return the end (-1: full)."""
    cdef Coords c
    cdef Py_ssize_t begin
    cdef double sw[4]
    cdef int k
    for k in range(3):
        _vertex_row(v, b.sup[k], sw)
        _face(v, p, w, k, &c)
        begin = write
        write = _append(&c, p.cnt[k], w.s + k * w.stride, b.h0[k] - slack, cap.c2, sw,
                        p.idx[k], 0, dst, size, write)
        if write < 0:
            return -1
        b.cnt[k] = write - begin
    return write


cdef double _evaluate_box(const Verts* v, const Lists* p, const Scratch* w,
                          const double* frame, const Cap* cap, double slack, double floor,
                          int* dst, Py_ssize_t size, Py_ssize_t write, Box* b) noexcept nogil:
    """
    Bound F over one box from its parent's lists p; write its own lists to dst[write:].

    The bound is the sum over faces of the largest cap maximum of (v - t).u over p's
    entries, t the centre supports' meeting point: the entries hold every support in the
    box, and a vertex that is never a support in the cap cannot exceed them.  Below
    ``floor`` it is returned at once (no lists, b.cnt zero); else the candidates follow
    face after face, counted in b.cnt.  Returns the bound, -1 when dst (``size``
    entries) is full.
    """
    cdef double axis[3]
    cdef double bound
    face_normals(frame, b.u)
    _supports(v, p, w, b)
    axis[0] = frame[2]
    axis[1] = frame[5]
    axis[2] = frame[8]
    meeting_point(v.x, v.y, v.z, b.sup, b.u, axis, b.t)
    bound = _cap_bound(v, p, w, b, cap)
    b.cnt[0] = b.cnt[1] = b.cnt[2] = 0
    if bound < floor:
        return bound
    if _write_lists(v, p, w, b, cap, slack, dst, size, write) < 0:
        return -1.0
    return bound


# --- Root boxes: all vertices, whole clusters skipped --------------------------------------


cdef inline void _run(const Verts* v, Py_ssize_t lo, Coords* c) noexcept nogil:
    """Point c at the vertices from lo on (a run of the vertex order: contiguous)."""
    c.x = v.x + lo
    c.y = v.y + lo
    c.z = v.z + lo
    c.q = v.q + lo
    c.idx = NULL


cdef inline Py_ssize_t _first(const double* clusters, Py_ssize_t i) noexcept nogil:
    """Return the first vertex of cluster i."""
    return <Py_ssize_t>clusters[6 * i + 4]


cdef inline Py_ssize_t _end(const double* clusters, Py_ssize_t i) noexcept nogil:
    """Return the end (one past the last vertex) of cluster i."""
    return <Py_ssize_t>clusters[6 * i + 5]


cdef double _run_cap(const Verts* v, Py_ssize_t lo, Py_ssize_t hi, const double* u,
                     double tu, const double* t, const Cap* cap, double top) noexcept nogil:
    """Return max(top, the cap maxima of v - t for the vertices lo:hi)."""
    cdef double s[_RUN]
    cdef double caps[_RUN]
    cdef Coords c
    cdef Py_ssize_t n
    while lo < hi:
        n = min(<Py_ssize_t>_RUN, hi - lo)
        _run(v, lo, &c)
        _dots(&c, n, u, s)
        _caps(&c, n, s, tu, t, cap, caps)
        top = _max(caps, n, top)
        lo += n
    return top


cdef Py_ssize_t _run_candidates(const Verts* v, Py_ssize_t lo, Py_ssize_t hi, const Box* b,
                                int k, const Cap* cap, double slack, const double* sw,
                                int* dst, Py_ssize_t size, Py_ssize_t write,
                                double* top) noexcept nogil:
    """
    Append face k's candidates among the vertices lo:hi to dst[write:]; return the end.

    Raises top[0] to their cap maxima (-1 when dst is full); sw (4,) is the centre support
    and its squared norm.
    """
    cdef double s[_RUN]
    cdef Coords c
    cdef Py_ssize_t n, j, i, begin
    cdef double tu = _dot(b.t, b.u + 3 * k)
    while lo < hi:
        n = min(<Py_ssize_t>_RUN, hi - lo)
        _run(v, lo, &c)
        _dots(&c, n, b.u + 3 * k, s)
        begin = write
        write = _append(&c, n, s, b.h0[k] - slack, cap.c2, sw, NULL, lo, dst, size, write)
        if write < 0:
            return -1
        # The entries appended are the run's candidates: only their cap maxima count.
        for j in range(begin, write):
            i = dst[j] - lo
            top[0] = _hi(top[0], _cap_at(&c, i, s[i] - tu, b.t, cap))
        lo += n
    return write


cdef void _root_supports(const Verts* v, const double* clusters, Py_ssize_t nc,
                         const double* frame, Box* b) noexcept nogil:
    """Write the root's face normals, centre supports (cluster skipping) and origin."""
    cdef double axis[3]
    cdef long long i
    cdef int k
    face_normals(frame, b.u)
    for k in range(3):
        i = cluster_support(v.x, v.y, v.z, clusters, nc, b.u + 3 * k)
        b.sup[k] = i
        b.h0[k] = v.x[i] * b.u[3 * k] + v.y[i] * b.u[3 * k + 1] + v.z[i] * b.u[3 * k + 2]
    axis[0] = frame[2]
    axis[1] = frame[5]
    axis[2] = frame[8]
    meeting_point(v.x, v.y, v.z, b.sup, b.u, axis, b.t)
    b.cnt[0] = b.cnt[1] = b.cnt[2] = 0


cdef double _face_rough(const Verts* v, const double* clusters, Py_ssize_t nc, const Box* b,
                        int k, const Cap* cap, double slack, unsigned char* keep,
                        double* ups) noexcept nogil:
    """
    Return face k's first bound from its clusters; flag those that may hold candidates.

    Cluster i (centre c, radius rho) holds no candidate when
    h(u) - slack - c.u - rho > (|c - v*| + rho) chord (keep[i] is then 0); the cap maximum
    of its vertices is at most that of c plus rho (ups[i]; -inf when not kept).  The bound
    is the largest, and at least h(u) - t.u.
    """
    cdef const double* u = b.u + 3 * k
    cdef const double* cl
    cdef double sw[4]
    cdef double tu = _dot(b.t, u), lim = b.h0[k] - slack, inv_chord = 1.0 / cap.chord
    cdef double top = b.h0[k] - tu, cu, need, ex, ey, ez, dx, dy, dz
    cdef Py_ssize_t i
    _vertex_row(v, b.sup[k], sw)
    for i in range(nc):
        cl = clusters + 6 * i
        cu = _dot(cl, u)
        ex, ey, ez = cl[0] - sw[0], cl[1] - sw[1], cl[2] - sw[2]
        # gap <= (|c - v*| + rho) chord, without the square root.
        need = (lim - cu - cl[3]) * inv_chord - cl[3]
        keep[i] = need <= 0.0 or need * need <= ex * ex + ey * ey + ez * ez
        ups[i] = -INFINITY
        if keep[i]:
            dx, dy, dz = cl[0] - b.t[0], cl[1] - b.t[1], cl[2] - b.t[2]
            ups[i] = cap_max(cu - tu, dx * dx + dy * dy + dz * dz, cap.cd, cap.sd) + cl[3]
            top = _hi(top, ups[i])
    return top


cdef double _face_exact(const Verts* v, const double* clusters, Py_ssize_t nc, const Box* b,
                        int k, const Cap* cap, const double* ups,
                        double* tests) noexcept nogil:
    """
    Return face k's exact cap maximum, opening only the clusters whose upper value beats it.

    The cluster of the largest upper value (ups, face k's) first, then the others in
    order; the vertex tests made are added to tests[0].
    """
    cdef const double* u = b.u + 3 * k
    cdef double tu = _dot(b.t, u)
    cdef double top = b.h0[k] - tu
    cdef Py_ssize_t first = _argmax(ups, nc), step, i
    for step in range(nc + 1):
        i = first if step == 0 else step - 1
        if (step > 0 and i == first) or ups[i] <= top:
            continue
        top = _run_cap(v, _first(clusters, i), _end(clusters, i), u, tu, b.t, cap, top)
        tests[0] += _end(clusters, i) - _first(clusters, i)
    return top


cdef double _root_exact(const Verts* v, const double* clusters, Py_ssize_t nc, const Box* b,
                        const Cap* cap, double floor, bint lists, const double* ups,
                        const double* tops, double* tests) noexcept nogil:
    """
    Return the root's exact bound, face after face (:func:`_face_exact`).

    With ``lists``, as soon as the exact maxima of the faces done plus the first bounds
    ``tops`` of the others fall below ``floor``, that partial sum is returned instead.
    """
    cdef double exact = 0.0, partial
    cdef int k, j
    for k in range(3):
        partial = exact
        for j in range(k, 3):
            partial += tops[j]
        if k > 0 and lists and partial < floor:
            return partial
        exact += _face_exact(v, clusters, nc, b, k, cap, ups + k * nc, tests)
    return exact


cdef double _root_lists(const Verts* v, const double* clusters, Py_ssize_t nc, Box* b,
                        const Cap* cap, double slack, const unsigned char* keep, int* dst,
                        Py_ssize_t size, double* tests) noexcept nogil:
    """
    Write the root's candidates from the kept clusters to dst[0:]; return their bound.

    The bound is the sum over faces of the largest cap maximum of a candidate (-1 when dst
    is full); b.cnt receives the counts, tests[0] the vertices opened (when not full).
    """
    cdef double bound = 0.0, top, opened = 0.0
    cdef double sw[4]
    cdef Py_ssize_t write = 0, begin, i
    cdef int k
    for k in range(3):
        _vertex_row(v, b.sup[k], sw)
        begin = write
        top = -INFINITY
        for i in range(nc):
            if not keep[k * nc + i]:
                continue
            write = _run_candidates(v, _first(clusters, i), _end(clusters, i), b, k, cap,
                                    slack, sw, dst, size, write, &top)
            if write < 0:
                return -1.0
            opened += _end(clusters, i) - _first(clusters, i)
        b.cnt[k] = write - begin
        bound += top
    tests[0] += opened
    return bound


cdef double _evaluate_root(const Verts* v, const double* clusters, Py_ssize_t nc,
                           const double* frame, const Cap* cap, double slack, double floor,
                           bint lists, int* dst, Py_ssize_t size, double* ups,
                           unsigned char* keep, Box* b, double* tests) noexcept nogil:
    """
    The box evaluation over all vertices, skipping whole clusters without candidates.

    A first bound from the clusters alone (:func:`_face_rough`), returned when below
    ``floor`` (``floor`` = inf returns it).  Then, unless floor is -inf with ``lists``, the
    exact bound (:func:`_root_exact`), returned when below floor or without ``lists``.
    Else the kept clusters' candidates go to dst[0:] and their bound is returned (-1 when
    dst is full).  ``ups`` (3 nc) float and ``keep`` (3 nc) are scratch; tests[0]
    receives the vertex tests made.
    """
    cdef double tops[3]
    cdef double rough = 0.0, exact
    cdef int k
    _root_supports(v, clusters, nc, frame, b)
    for k in range(3):
        tops[k] = _face_rough(v, clusters, nc, b, k, cap, slack, keep + k * nc, ups + k * nc)
        rough += tops[k]
    tests[0] = 3.0 * nc
    if rough < floor:
        return rough
    if floor > -INFINITY or not lists:
        exact = _root_exact(v, clusters, nc, b, cap, floor, lists, ups, tops, tests)
        if exact < floor or not lists:
            return exact
    return _root_lists(v, clusters, nc, b, cap, slack, keep, dst, size, tests)


# --- Resolving a box: its candidate triples ------------------------------------------------


cdef double _list_caps(const Verts* v, const int* idx, Py_ssize_t n, const double* u,
                       const double* t, const Cap* cap, double* out) noexcept nogil:
    """Write the cap maxima of v - t for the vertices idx[0:n] to out; return the largest."""
    cdef Coords c
    cdef double tu = _dot(t, u), top = -INFINITY
    cdef Py_ssize_t i
    c.x, c.y, c.z, c.q, c.idx = v.x, v.y, v.z, v.q, idx
    for i in range(n):
        out[i] = _cap_at(&c, idx[i], _dot_at(&c, idx[i], u) - tu, t, cap)
        top = _hi(top, out[i])
    return top


cdef double _resolve_thirds(const Verts* v, Py_ssize_t a, Py_ssize_t b, double pair,
                            const int* idx, const double* caps, Py_ssize_t n, double grow,
                            double best, long long* best_t, double* scored) noexcept nogil:
    """Score the triples (a, b, idx[k]) whose bound pair + caps[k] may reach best."""
    cdef Py_ssize_t k
    for k in range(n):
        if (pair + caps[k]) * grow < best:
            continue
        best = score(v.x, v.y, v.z, a, b, idx[k], best, best_t)
        scored[0] += 1.0
    return best


cdef double _resolve(const Verts* v, const int* const* idx, const Py_ssize_t* cnt,
                     const double* u, const double* t, const Cap* cap, double slack,
                     double* caps, Py_ssize_t stride, double best, long long* best_t,
                     double* scored) noexcept nogil:
    """
    Return max(best, max P over one box's candidate triples); scored[0] counts them.

    With w = v - t, the face sum of a frame in the box is at most
    min(P2(a, b), cap_a + cap_b) + cap_c (cap_v the cap maximum of w_v, P2(a, b) the pair's
    best over all frames: procrustes_sq of w_a - w_b / 2 and (sqrt 3 / 2) w_b); P is
    attained and does not depend on t, so triples whose bound is below best are skipped
    and no triple that could beat best is.  ``caps`` (3, stride >= max(cnt)) is scratch.
    """
    cdef double top[3]
    cdef double grow = 1.0 + slack, r = 0.5 * GP_SQRT3, ca, cab, p2, pair
    cdef double ax, ay, az, bx, by, bz
    cdef Py_ssize_t i, j
    cdef int k, a, b
    for k in range(3):
        top[k] = _list_caps(v, idx[k], cnt[k], u + 3 * k, t, cap, caps + k * stride)
    for i in range(cnt[0]):
        ca = caps[i]
        if (ca + top[1] + top[2]) * grow < best:
            continue
        a = idx[0][i]
        ax, ay, az = v.x[a] - t[0], v.y[a] - t[1], v.z[a] - t[2]
        for j in range(cnt[1]):
            cab = ca + caps[stride + j]
            if (cab + top[2]) * grow < best:
                continue
            b = idx[1][j]
            bx, by, bz = v.x[b] - t[0], v.y[b] - t[1], v.z[b] - t[2]
            p2 = sqrt(procrustes_sq(ax - 0.5 * bx, ay - 0.5 * by, az - 0.5 * bz, r * bx,
                                    r * by, r * bz))
            pair = _lo(p2, cab)
            if (pair + top[2]) * grow < best:
                continue
            best = _resolve_thirds(v, a, b, pair, idx[2], caps + 2 * stride, cnt[2], grow,
                                   best, best_t, scored)
    return best


# --- The fundamental domain of SO(3) / D3 --------------------------------------------------


cdef inline double _angle(double trace) noexcept nogil:
    """Return the rotation angle of a rotation of trace ``trace``."""
    return acos(_lo(1.0, _hi(-1.0, 0.5 * (trace - 1.0))))


cdef bint _in_domain(double cx, double cy, double cz, const double* frame, double radius,
                     const double* d3, Py_ssize_t nd3) noexcept nogil:
    """
    Return whether a box may meet the fundamental domain of SO(3) / D3.

    The box holds the rotations within ``radius`` of exp([c]x) = ``frame`` (3, 3); the
    domain is the set of frames no farther from I than their D3 images (``d3`` (nd3, 3, 3),
    the non-identity elements).  The closest image has the largest trace.
    """
    cdef double best = -INFINITY, tr
    cdef Py_ssize_t s
    cdef int i, j
    if sqrt(cx * cx + cy * cy + cz * cz) - radius > M_PI:
        return False
    for s in range(nd3):
        tr = 0.0
        for i in range(3):
            for j in range(3):
                tr += frame[3 * i + j] * d3[9 * s + 3 * j + i]
        best = _hi(best, tr)
    return _angle(frame[0] + frame[4] + frame[8]) - _angle(best) <= 2.0 * radius


# --- The depth-first search ----------------------------------------------------------------


ctypedef struct Search:
    Verts v
    Scratch w
    const double* clusters
    Py_ssize_t nc
    const double* d3
    Py_ssize_t nd3
    unsigned char* keep     # (3 nc,) root scratch
    int* pool               # candidate lists of the open boxes (LIFO)
    Py_ssize_t pool_size
    double* fstack          # (stack_size, 5): centre x, y, z, half-width, bound
    long long* istack       # (stack_size, 6): offs (3), cnts (3) of the lists
    Py_ssize_t stack_size
    Py_ssize_t top          # open boxes on the stack
    double domain_min       # boxes of this rotation radius or more are tested on the domain
    double slack
    long long resolve_max
    double tiny_box         # boxes of a half-width below this are resolved
    double budget
    double best
    long long* best_t
    double work             # vertex-face tests and candidate triples


cdef inline double _floor(const Search* S) noexcept nogil:
    """Return the bound below which a box cannot beat the lower bound (rounding slack)."""
    return S.best / (1.0 + S.slack)


cdef inline bint _closed(const Search* S, double bound) noexcept nogil:
    """Return whether a box of this bound cannot beat the lower bound."""
    return bound * (1.0 + S.slack) < S.best


cdef bint _push(Search* S, double cx, double cy, double cz, double half, double bound,
                const Py_ssize_t* offs, const Py_ssize_t* cnts) noexcept nogil:
    """Push an open box whose lists are at pool[offs[k]:offs[k] + cnts[k]]; False if full."""
    cdef Py_ssize_t e = S.top
    cdef int k
    if e >= S.stack_size:
        return False
    S.fstack[5 * e] = cx
    S.fstack[5 * e + 1] = cy
    S.fstack[5 * e + 2] = cz
    S.fstack[5 * e + 3] = half
    S.fstack[5 * e + 4] = bound
    for k in range(3):
        S.istack[6 * e + k] = offs[k]
        S.istack[6 * e + 3 + k] = cnts[k]
    S.top = e + 1
    return True


cdef void _lists_of(const Search* S, Py_ssize_t e, Lists* p) noexcept nogil:
    """Point p at the lists of the stack entry e (not gathered)."""
    cdef int k
    for k in range(3):
        p.idx[k] = S.pool + S.istack[6 * e + k]
        p.cnt[k] = S.istack[6 * e + 3 + k]
    p.gathered = False


cdef void _drop_parent_lists(Search* S, Py_ssize_t parent, Py_ssize_t start) noexcept nogil:
    """
    Move the lists of the boxes pushed after ``parent`` down to pool[start:] (LIFO pool).

    The parent's lists began at ``start``, its children's right after them; the parent has
    just been replaced by its children on the stack (entries parent..top - 1).
    """
    cdef Py_ssize_t first = S.istack[6 * parent], last = S.top - 1, delta, e
    cdef Py_ssize_t end = S.istack[6 * last + 2] + S.istack[6 * last + 5]
    cdef int k
    delta = first - start
    memmove(S.pool + start, S.pool + first, (end - first) * sizeof(int))
    for e in range(parent, S.top):
        for k in range(3):
            S.istack[6 * e + k] -= delta


cdef void _close_by_triples(Search* S, const Box* b, const Py_ssize_t* offs,
                            const Cap* cap) noexcept nogil:
    """Resolve a box whose lists are at pool[offs[k]:]: score its candidate triples."""
    cdef const int* idx[3]
    cdef double scored = 0.0
    cdef int k
    for k in range(3):
        idx[k] = S.pool + offs[k]
    S.best = _resolve(&S.v, idx, b.cnt, b.u, b.t, cap, S.slack, S.w.s, S.w.stride, S.best,
                      S.best_t, &scored)
    S.work += <double>(b.cnt[0] + b.cnt[0] * b.cnt[1]) + scored


cdef int _child(Search* S, const Lists* parent, double cx, double cy, double cz,
                double half, const Cap* cap, Py_ssize_t* write) noexcept nogil:
    """
    Evaluate the child box of centre c (half-width ``half``) from its parent's lists.

    It is closed when it misses the domain, when its bound cannot beat the lower bound, or
    by its triples when its lists are small (or the box tiny); else it is pushed, its lists
    kept at pool[write:], and write moves past them.  Returns _CLOSED, _PUSHED or _FULL.
    """
    cdef double frame[9]
    cdef Py_ssize_t offs[3]
    cdef Box b
    cdef double bound
    aa_frame(cx, cy, cz, frame)
    if cap.radius >= S.domain_min and not _in_domain(cx, cy, cz, frame, cap.radius, S.d3,
                                                     S.nd3):
        return _CLOSED
    bound = _evaluate_box(&S.v, parent, &S.w, frame, cap, S.slack, _floor(S), S.pool,
                          S.pool_size, write[0], &b)
    S.work += <double>(parent.cnt[0] + parent.cnt[1] + parent.cnt[2])
    if bound < 0.0:
        return _FULL
    if _closed(S, bound):
        return _CLOSED
    offs[0] = write[0]
    offs[1] = offs[0] + b.cnt[0]
    offs[2] = offs[1] + b.cnt[1]
    if b.cnt[0] * b.cnt[1] * b.cnt[2] <= S.resolve_max or half < S.tiny_box:
        _close_by_triples(S, &b, offs, cap)
        return _CLOSED
    if not _push(S, cx, cy, cz, half, bound, offs, b.cnt):
        return _FULL
    write[0] = offs[2] + b.cnt[2]
    return _PUSHED


cdef bint _expand(Search* S) noexcept nogil:
    """
    Replace the box just popped (entry S.top) by its children left open; False if full.

    The parent's lists are gathered once when they fit, so that the children's loops run
    on contiguous coordinates; the children's lists are then moved down over the parent's.
    """
    cdef Py_ssize_t e = S.top
    cdef double px = S.fstack[5 * e], py = S.fstack[5 * e + 1], pz = S.fstack[5 * e + 2]
    cdef double half = 0.5 * S.fstack[5 * e + 3]
    cdef Cap cap = _cap(GP_SQRT3 * half)
    cdef Lists parent
    cdef Py_ssize_t start, write
    cdef int c, status
    _lists_of(S, e, &parent)
    _gather_lists(&S.v, &parent, &S.w)
    start = S.istack[6 * e]
    write = start + parent.cnt[0] + parent.cnt[1] + parent.cnt[2]
    for c in range(8):
        # Child c's offsets (-1 or 1 half-widths) are the bits of c: x from bit 2, z bit 0.
        status = _child(S, &parent, px + half * (2 * ((c >> 2) & 1) - 1),
                        py + half * (2 * ((c >> 1) & 1) - 1), pz + half * (2 * (c & 1) - 1),
                        half, &cap, &write)
        if status == _FULL:
            return False
    if S.top > e:
        _drop_parent_lists(S, e, start)
    return True


cdef int _descend(Search* S) noexcept nogil:
    """
    Search the stack depth first until it is empty (_DONE), full, or out of budget.

    On _BUDGET the box that was popped is left on the stack (open).
    """
    cdef Py_ssize_t e
    while S.top > 0:
        S.top -= 1
        e = S.top
        if _closed(S, S.fstack[5 * e + 4]):
            continue
        if S.work > S.budget:
            S.top += 1
            return _BUDGET
        if not _expand(S):
            return _POOL_FULL
    return _DONE


cdef int _open_root(Search* S, const double* centre, const double* frame, double root_half,
                    Box* b) noexcept nogil:
    """Evaluate a root box with lists from pool[0:]; push it unless closed (_CLOSED)."""
    cdef Cap cap = _cap(GP_SQRT3 * root_half)
    cdef Py_ssize_t offs[3]
    cdef double tests = 0.0, bound
    bound = _evaluate_root(&S.v, S.clusters, S.nc, frame, &cap, S.slack, _floor(S), True,
                           S.pool, S.pool_size, S.w.s, S.keep, b, &tests)
    S.work += tests
    if bound < 0.0:
        return _FULL
    if _closed(S, bound):
        return _CLOSED
    offs[0] = 0
    offs[1] = b.cnt[0]
    offs[2] = b.cnt[0] + b.cnt[1]
    _push(S, centre[0], centre[1], centre[2], root_half, bound, offs, b.cnt)   # stack empty
    return _PUSHED


cdef double _open_bound(Search* S, const double* root_frames, Py_ssize_t r, Py_ssize_t m,
                        double root_half, const double* root_bounds) noexcept nogil:
    """
    Return the largest bound of the boxes left open when the budget stops the search.

    The boxes on the stack, and the roots after r not yet searched (their exact bounds,
    without lists).
    """
    cdef Cap cap = _cap(GP_SQRT3 * root_half)
    cdef double bound = -INFINITY, tests = 0.0
    cdef Py_ssize_t e, rj
    cdef Box b
    for e in range(S.top):
        bound = _hi(bound, S.fstack[5 * e + 4])
    for rj in range(r + 1, m):
        if root_bounds[rj] > 0.0:
            bound = _hi(bound, _evaluate_root(&S.v, S.clusters, S.nc, root_frames + 9 * rj,
                                               &cap, S.slack, -INFINITY, False, S.pool,
                                               S.pool_size, S.w.s, S.keep, &b, &tests))
    return bound


cdef int _search(Search* S, const double* roots, const double* root_frames, Py_ssize_t m,
                 double root_half, double* root_bounds, double* open_bound) noexcept nogil:
    """
    Search the roots in turn (each with the stack to itself); return the status.

    ``root_bounds`` (m,) marks the roots searched (-inf) and those left (inf); only a budget
    stop needs the latter.  open_bound[0] receives the largest bound left open (the lower
    bound when done, the trivial bound when the pool or stack is full).
    """
    cdef Py_ssize_t r
    cdef int status
    cdef Box b
    for r in range(m):
        root_bounds[r] = INFINITY
    for r in range(m):
        S.top = 0
        status = _open_root(S, roots + 3 * r, root_frames + 9 * r, root_half, &b)
        root_bounds[r] = -INFINITY
        if status == _FULL:
            open_bound[0] = _TRIVIAL_BOUND
            return _POOL_FULL
        if status == _CLOSED:
            continue
        status = _descend(S)
        if status == _BUDGET:
            open_bound[0] = _open_bound(S, root_frames, r, m, root_half, root_bounds)
            return _BUDGET
        if status == _POOL_FULL:
            open_bound[0] = _TRIVIAL_BOUND
            return _POOL_FULL
    open_bound[0] = S.best
    return _DONE


# --- Entry points --------------------------------------------------------------------------


cdef Verts _verts(const double[:, ::1] cols, const double[::1] sqn) except *:
    """Return the vertex view of cols (3, h >= 1) and sqn (h,); raise on a shape mismatch."""
    cdef Verts v
    if cols.shape[0] != 3 or cols.shape[1] < 1 or sqn.shape[0] != cols.shape[1]:
        raise ValueError('need cols (3, h >= 1) and sqn (h,)')
    v.x = &cols[0, 0]
    v.y = &cols[1, 0]
    v.z = &cols[2, 0]
    v.q = &sqn[0]
    v.h = cols.shape[1]
    return v


cdef Scratch _scratch(double[:, ::1] work, Py_ssize_t rows_min, double[:, ::1] gbuf,
                      double[::1] caps) except *:
    """Return the scratch view of work (3, >= rows_min), gbuf (4, g >= 1) and caps (>= g)."""
    cdef Scratch w
    if work.shape[0] != 3 or work.shape[1] < max(rows_min, 1):
        raise ValueError('work must be (3, >= h) (or the longest list)')
    if gbuf.shape[0] != 4 or gbuf.shape[1] < 1 or caps.shape[0] < gbuf.shape[1]:
        raise ValueError('need gbuf (4, g >= 1) and caps (>= g,)')
    w.s = &work[0, 0]
    w.stride = work.shape[1]
    w.g = &gbuf[0, 0]
    w.gcap = gbuf.shape[1]
    w.caps = &caps[0]
    return w


cdef int _check_lists(const int[::1] src, const long long[::1] offs, const long long[::1] cnts,
                      Py_ssize_t h, Py_ssize_t* longest, bint nonempty) except -1:
    """Raise ValueError unless src[offs[k]:offs[k] + cnts[k]] are lists of vertices < h."""
    cdef Py_ssize_t k, i
    if offs.shape[0] != 3 or cnts.shape[0] != 3:
        raise ValueError('offs and cnts must be (3,)')
    longest[0] = 0
    for k in range(3):
        if offs[k] < 0 or cnts[k] < (1 if nonempty else 0) or offs[k] + cnts[k] > src.shape[0]:
            raise ValueError('lists must lie within their pool (and not be empty)')
        for i in range(offs[k], offs[k] + cnts[k]):
            if not 0 <= src[i] < h:
                raise ValueError('list entries must be vertex indices below h')
        longest[0] = max(longest[0], cnts[k])
    return 0


cdef void _export(const Box* b, long long[::1] out_cnt, long long[::1] out_sup,
                  double[:, ::1] tmp) noexcept:
    """Write a box's counts, supports and, to tmp (6, 4), its normals, h(u_k) and origin."""
    cdef int k, i
    for k in range(3):
        out_cnt[k] = b.cnt[k]
        out_sup[k] = b.sup[k]
        tmp[3, k] = b.h0[k]
        for i in range(3):
            tmp[k, i] = b.u[3 * k + i]
    for i in range(4):
        tmp[4, i] = b.t[i]


cdef int _check_box_out(long long[::1] out_cnt, long long[::1] out_sup,
                        double[:, ::1] tmp) except -1:
    """Raise ValueError unless out_cnt, out_sup are (>= 3,) and tmp is (6, 4)."""
    if out_cnt.shape[0] < 3 or out_sup.shape[0] < 3 or tmp.shape[0] != 6 or tmp.shape[1] != 4:
        raise ValueError('need out_cnt (3,), out_sup (3,) and tmp (6, 4)')
    return 0


def in_domain(double cx, double cy, double cz, const double[:, ::1] frame, double radius,
              const double[:, :, ::1] d3):
    """
    Return whether a box may meet the fundamental domain of SO(3) / D3.

    The box holds the rotations within ``radius`` (radians) of exp([c]x) = ``frame`` (3, 3)
    float64; the domain is the set of frames no farther from I than their D3 images.
    ``d3`` (5, 3, 3) float64 holds the non-identity elements of D3.
    """
    if frame.shape[0] != 3 or frame.shape[1] != 3 or d3.shape[1] != 3 or d3.shape[2] != 3:
        raise ValueError('in_domain: need frame (3, 3) and d3 (s, 3, 3)')
    return bool(_in_domain(cx, cy, cz, &frame[0, 0], radius,
                           &d3[0, 0, 0] if d3.shape[0] else NULL, d3.shape[0]))


def evaluate_box(const double[:, ::1] cols, const double[::1] sqn, const double[:, ::1] frame,
                 double radius, double slack, double floor, const int[::1] src,
                 const long long[::1] offs, const long long[::1] cnts, int[::1] dst,
                 Py_ssize_t write, double[:, ::1] work, double[:, ::1] gbuf, double[::1] caps,
                 long long[::1] out_cnt, long long[::1] out_sup, double[:, ::1] tmp):
    """
    Bound F over one box and write, per face, the vertices that may be its support there.

    The box holds the rotations within ``radius`` (radians, <= pi / 2) of ``frame`` (3, 3)
    float64.  Face k's vertices to test are ``src[offs[k]:offs[k] + cnts[k]]`` (int32
    vertex indices; offs, cnts (3,) int64, every cnts[k] >= 1), a superset of the supports
    anywhere in the box: a parent's lists.  The bound is the sum over faces of the exact
    maximum of (v - t).u over the cap and those vertices, t the meeting point of the centre
    supports' normal lines (F does not depend on the origin).  When it is below ``floor``
    it is returned at once, with no lists.  Otherwise a vertex is kept as a candidate when
    h(u_k) - v.u_k <= |v - v*| chord(radius) + ``slack`` (v* the centre support), which
    every support of a direction in the cap satisfies; candidates go to ``dst`` (int32)
    from ``write`` on (face after face), their counts to out_cnt (3,) int64, the centre
    supports to out_sup (3,) int64; dst[write:] must not overlap the lists.  The lists'
    coordinates are gathered into ``gbuf`` (4, g) float64 when they fit (all three faces),
    else read through their indices; ``work`` (3, >= max(cnts)) and ``caps`` (>= g,)
    float64 are scratch.  On return tmp (6, 4) float64 holds the face normals (rows 0:3),
    the centre support values (row 3, 0:3) and the origin t and |t|^2 (row 4).  Returns the
    bound (unit-radius units), or -1 when ``dst`` is too small.  Releases the GIL.
    """
    cdef Verts v = _verts(cols, sqn)
    cdef Py_ssize_t longest
    _check_lists(src, offs, cnts, v.h, &longest, True)
    cdef Scratch w = _scratch(work, longest, gbuf, caps)
    _check_box_out(out_cnt, out_sup, tmp)
    if frame.shape[0] != 3 or frame.shape[1] != 3 or not 0 <= write <= dst.shape[0]:
        raise ValueError('evaluate_box: need frame (3, 3) and 0 <= write <= len(dst)')
    cdef Lists p
    cdef Box b
    cdef Cap cap = _cap(radius)
    cdef double bound
    cdef int k
    for k in range(3):
        p.idx[k] = &src[offs[k]]
        p.cnt[k] = cnts[k]
    with nogil:
        _gather_lists(&v, &p, &w)
        bound = _evaluate_box(&v, &p, &w, &frame[0, 0], &cap, slack, floor,
                              &dst[0] if dst.shape[0] else NULL, dst.shape[0], write, &b)
    _export(&b, out_cnt, out_sup, tmp)
    return bound


def evaluate_root(const double[:, ::1] cols, const double[::1] sqn,
                  const double[:, ::1] clusters, const double[:, ::1] frame, double radius,
                  double slack, double floor, bint lists, int[::1] dst, double[:, ::1] work,
                  unsigned char[::1] flags, long long[::1] out_cnt, long long[::1] out_sup,
                  double[:, ::1] tmp):
    """
    The box evaluation of :func:`evaluate_box` over all vertices, skipping whole clusters.

    The vertices are ordered so that cluster i is the index range
    clusters[i, 4]:clusters[i, 5]; clusters[i] (m, 6) float64 also holds a centre c (0:3)
    and a radius rho (3) with |v - c| <= rho for its vertices.  Then v.u <= c.u + rho and
    |v - v*| <= |c - v*| + rho, so no vertex of the cluster is a candidate when
    h(u) - slack - c.u - rho > (|c - v*| + rho) chord; and the cap maximum of any of its
    vertices is at most that of c plus rho.  The sum over faces of the largest such cluster
    maximum is a first, cheap bound; the exact bound, opening only the clusters that may
    beat the running maximum, a second.  When one is below ``floor`` it is returned at once
    (no candidates written; ``floor`` = inf returns the first), and so is the second
    without ``lists``; otherwise the kept clusters are opened, the candidates written to
    ``dst`` (int32) from 0 (face after face) and their bound returned (-1 when ``dst`` is
    too small).  The number of vertex tests made goes to tmp[3, 3]; tmp (6, 4), out_cnt and
    out_sup as in :func:`evaluate_box`.  ``work`` (3, >= h) float64 and ``flags``
    (>= 3 m) uint8 (or bool) are scratch.  Releases the GIL.
    """
    cdef Verts v = _verts(cols, sqn)
    check_clusters(clusters, v.h)
    cdef Py_ssize_t nc = clusters.shape[0]
    if work.shape[0] * work.shape[1] < 3 * nc or flags.shape[0] < 3 * nc:
        raise ValueError('evaluate_root: need work (3, >= h) and flags (>= 3 m)')
    _check_box_out(out_cnt, out_sup, tmp)
    if frame.shape[0] != 3 or frame.shape[1] != 3:
        raise ValueError('evaluate_root: frame must be (3, 3)')
    cdef Box b
    cdef Cap cap = _cap(radius)
    cdef double bound, tests = 0.0
    with nogil:
        bound = _evaluate_root(&v, &clusters[0, 0], nc, &frame[0, 0], &cap, slack, floor,
                               lists, &dst[0] if dst.shape[0] else NULL, dst.shape[0],
                               &work[0, 0], &flags[0], &b, &tests)
    _export(&b, out_cnt, out_sup, tmp)
    tmp[3, 3] = tests
    return bound


def resolve_pruned(const double[:, ::1] cols, const double[::1] sqn, const int[::1] pool,
                   const long long[::1] offs, const long long[::1] cnts, double best,
                   long long[::1] best_t, const double[:, ::1] tmp, double radius,
                   double slack, double[:, ::1] caps):
    """
    Return (max(best, max P over one box's candidate triples), triples scored).

    The lists are pool[offs[k]:offs[k] + cnts[k]] (int32; offs, cnts (3,) int64);
    ``tmp`` (6, 4) float64 holds the box's face normals (rows 0:3) and origin t (row 4) as
    left by :func:`evaluate_box`, ``radius`` its rotation radius.  With w = v - t, the
    maximum of w_a.R e_0 + w_b.R e_1 + w_c.R e_2 over the box is at most
    min(P2(a, b), cap_a + cap_b) + cap_c, where cap_v is the maximum of w_v.u over face k's
    cap and P2(a, b) = ||w_a e_0^T + w_b e_1^T||_* its maximum over all frames; P(a, b, c)
    does not depend on t and is attained, so the triples left are scored (pruning with the
    relative ``slack``) and nothing that could beat best is skipped.  best_t (3,) int64
    receives the best triple when it is raised.  ``caps`` (3, >= max(cnts)) float64 is
    scratch.  Releases the GIL.
    """
    cdef Verts v = _verts(cols, sqn)
    cdef Py_ssize_t longest
    _check_lists(pool, offs, cnts, v.h, &longest, False)
    if (caps.shape[0] != 3 or caps.shape[1] < max(longest, 1) or tmp.shape[0] != 6
            or tmp.shape[1] != 4 or best_t.shape[0] < 3):
        raise ValueError('resolve_pruned: need caps (3, >= max(cnts)), tmp (6, 4), best_t (3,)')
    cdef const int* idx[3]
    cdef Py_ssize_t cnt[3]
    cdef double u[9]
    cdef double t[4]
    cdef double scored = 0.0
    cdef Cap cap = _cap(radius)
    cdef int k, i
    for k in range(3):
        idx[k] = &pool[offs[k]] if cnts[k] else NULL
        cnt[k] = cnts[k]
        for i in range(3):
            u[3 * k + i] = tmp[k, i]
    for i in range(4):
        t[i] = tmp[4, i]
    with nogil:
        best = _resolve(&v, idx, cnt, u, t, &cap, slack, &caps[0, 0], caps.shape[1], best,
                        &best_t[0], &scored)
    return best, int(scored)


cdef Search _search_state(const double[:, ::1] cols, const double[::1] sqn,
                          const double[:, ::1] clusters, const double[:, :, ::1] d3,
                          int[::1] pool, double[:, ::1] fstack, long long[:, ::1] istack,
                          double[:, ::1] scratch, unsigned char[::1] flags,
                          double[:, ::1] gbuf, double[::1] caps) except *:
    """Return the search's arrays and an empty stack (see :func:`branch_and_bound`)."""
    cdef Search S
    S.v = _verts(cols, sqn)
    check_clusters(clusters, S.v.h)
    S.w = _scratch(scratch, S.v.h, gbuf, caps)
    if (fstack.shape[0] < 1 or fstack.shape[1] != 5 or istack.shape[0] != fstack.shape[0]
            or istack.shape[1] != 6 or pool.shape[0] < 1
            or flags.shape[0] < 3 * clusters.shape[0] or d3.shape[1] != 3 or d3.shape[2] != 3):
        raise ValueError('branch_and_bound: need fstack (s >= 1, 5), istack (s, 6), pool, '
                         'flags (>= 3 m) and d3 (5, 3, 3)')
    S.clusters = &clusters[0, 0]
    S.nc = clusters.shape[0]
    S.d3 = &d3[0, 0, 0] if d3.shape[0] else NULL
    S.nd3 = d3.shape[0]
    S.keep = &flags[0]
    S.pool = &pool[0]
    S.pool_size = pool.shape[0]
    S.fstack = &fstack[0, 0]
    S.istack = &istack[0, 0]
    S.stack_size = fstack.shape[0]
    S.top = 0
    S.work = 0.0
    return S


def branch_and_bound(const double[:, ::1] cols, const double[::1] sqn,
                     const double[:, ::1] clusters, const double[:, ::1] roots,
                     const double[:, :, ::1] root_frames, double root_half,
                     const double[:, :, ::1] d3, double domain_min, double slack,
                     long long resolve_max, double budget, double best, long long[::1] best_t,
                     int[::1] pool, double[:, ::1] fstack, long long[:, ::1] istack,
                     double[:, ::1] scratch, unsigned char[::1] flags, double[:, ::1] gbuf,
                     double[::1] caps, double[::1] root_bounds, double[::1] result,
                     double tiny_box):
    """
    Depth-first branch and bound over axis-angle boxes; return (status, best).

    ``roots`` (m, 3) float64 are the centres of the initial boxes (half-width
    ``root_half``, radians) in the axis-angle cube, all meeting the fundamental domain, and
    ``root_frames`` (m, 3, 3) their rotations; each box splits into 8 children of half the
    width.  ``best`` and ``best_t`` (3,) int64 hold a lower bound and its triple on entry
    and the optimum on exit.  Boxes of rotation radius >= ``domain_min`` are skipped when
    they miss the fundamental domain (``d3`` (5, 3, 3) the non-identity elements of D3).
    Pruning is strict with the relative ``slack``; a box is resolved (its candidate triples
    scored) when their product is at most ``resolve_max``, or when its half-width is below
    ``tiny_box`` (radians: deeper boxes would gain nothing over their bounds' rounding).
    ``pool`` (int32) holds the candidate lists of the open boxes, ``fstack`` (s, 5) float64
    and ``istack`` (s, 6) int64 their records.  ``cols``, ``sqn`` and ``clusters`` as in
    :func:`evaluate_root`; ``scratch`` (3, >= h) float64, ``flags`` (>= 3 m) uint8 (or
    bool), ``gbuf`` (4, g) float64 (a parent's lists up to g entries in all are gathered
    there once for its children; larger ones are read through their indices), ``caps``
    (>= g,) float64 and ``root_bounds`` (m,) float64 are work space.  ``result`` (2,)
    float64 receives the work done (vertex-face tests and candidate triples) and, when the
    budget stops the search (status BUDGET) or the pool or stack is full (POOL_FULL, then
    3, the trivial bound), the largest bound of the boxes left open (the best value when
    DONE).  Releases the GIL.
    """
    cdef Py_ssize_t m = roots.shape[0]
    if (roots.shape[1] != 3 or root_frames.shape[0] != m or root_frames.shape[1] != 3
            or root_frames.shape[2] != 3 or root_bounds.shape[0] < m or result.shape[0] < 2
            or best_t.shape[0] < 3):
        raise ValueError('branch_and_bound: need roots (m, 3), root_frames (m, 3, 3), '
                         'root_bounds (>= m,), result (2,) and best_t (3,)')
    cdef Search S = _search_state(cols, sqn, clusters, d3, pool, fstack, istack, scratch,
                                  flags, gbuf, caps)
    S.domain_min = domain_min
    S.slack = slack
    S.resolve_max = resolve_max
    S.tiny_box = tiny_box
    S.budget = budget
    S.best = best
    S.best_t = &best_t[0]
    cdef double open_bound = 0.0
    cdef int status = _DONE
    if m > 0:
        with nogil:
            status = _search(&S, &roots[0, 0], &root_frames[0, 0, 0], m, root_half,
                             &root_bounds[0], &open_bound)
    else:
        open_bound = best
    result[0] = S.work
    result[1] = open_bound
    return status, S.best
