"""Numba kernels of the invalid area (paper 6.1, :mod:`lola.geometry.ground`): SSV ground
polygons and their shadows, Minkowski sums with the foot, the reachable and search
polygons, and the whole invalid area of one step in one call."""

from __future__ import annotations

import math

from numba import njit
import numpy as np

from lola.geometry.polygon import (
    bounding_box_extent,
    clip_halfplane,
    hull_ccw,
)

__all__ = [
    "MIN_SSV_RADIUS_M",
]


#: SSV radii below this [m] are raised to it where the projection of the core has no area
#: (a point, a line, a vertical triangle): every ground polygon has positive area. A core
#: whose projection has an area (a flat triangle, a box) with a smaller radius keeps its
#: exact projection.
MIN_SSV_RADIUS_M = 1e-6
KIND_CODES = {"point": 1, "line": 2, "triangle": 3}
_REL_TOL = 1e-12  # relative collinearity/area tolerance (as in lola.geometry.polygon)


@njit(cache=True, nogil=True)
def _area(v, n):
    """Signed (ccw positive) area of the polygon ``v[:n]`` [m^2]."""
    s = 0.0
    for i in range(n):
        j = i + 1 if i + 1 < n else 0
        s += v[i, 0] * v[j, 1] - v[j, 0] * v[i, 1]
    return 0.5 * s


@njit(cache=True, nogil=True)
def _is_proper(v, n):
    """True if ``v[:n]`` has positive area by the relative tolerance of ConvexPolygon."""
    if n < 3:
        return False
    ext = max(np.max(v[:n, 0]) - np.min(v[:n, 0]), np.max(v[:n, 1]) - np.min(v[:n, 1]))
    return _area(v, n) > _REL_TOL * ext * ext


@njit(cache=True, nogil=True)
def _separated(v1, n1, v2, n2):
    """True if an edge line of either ccw convex polygon strictly separates them (SAT).
    Touching polygons count as intersecting."""
    for rep in range(2):
        a = v1 if rep == 0 else v2
        na = n1 if rep == 0 else n2
        o = v2 if rep == 0 else v1
        no = n2 if rep == 0 else n1
        for i in range(na):
            j = i + 1 if i + 1 < na else 0
            nx = a[j, 1] - a[i, 1]
            ny = a[i, 0] - a[j, 0]
            b = nx * a[i, 0] + ny * a[i, 1]
            all_out = True
            for k in range(no):
                if nx * o[k, 0] + ny * o[k, 1] <= b:
                    all_out = False
                    break
            if all_out:
                return True
    return False


@njit(cache=True, nogil=True)
def _ngon(radius, n_circle, out):
    """Regular ``n_circle``-gon with inradius ``radius`` around the origin (ccw, starting at
    the angle pi / n_circle) into ``out``; returns n_circle."""
    R = radius / math.cos(math.pi / n_circle)
    for c in range(n_circle):
        th = (c + 0.5) * 2.0 * math.pi / n_circle
        out[c, 0] = R * math.cos(th)
        out[c, 1] = R * math.sin(th)
    return n_circle


@njit(cache=True, nogil=True)
def _circumscribed(core, k, radius, n_circle, out):
    """Hull of the regular ``n_circle``-gons with inradius ``radius`` around the ``k`` points
    ``core[:k]`` (ground xy) into ``out`` (>= k + n_circle + 1 rows); returns the count.
    Computed as hull(core) ⊕ n-gon (the hull of a union of translates of a convex set is
    the hull of the translation vectors plus that set)."""
    hull = np.empty((k + 1, 2))
    m = hull_ccw(core, k, hull)
    gon = np.empty((n_circle, 2))
    _ngon(radius, n_circle, gon)
    return minkowski_sum(hull, m, gon, n_circle, out)


@njit(cache=True, nogil=True)
def core_polygon(core, k, radius, n_circle, out):
    """Ground polygon of core points ``core[:k]`` swept by ``radius`` [m] into ``out``
    (>= k + n_circle + 1 rows): :func:`_circumscribed`; for a radius below
    MIN_SSV_RADIUS_M the exact hull of the core points if it has positive area (e.g. a
    flat triangle, a box), else the circumscribed polygon of radius MIN_SSV_RADIUS_M
    (e.g. a vertical triangle, whose projection is a segment)."""
    if radius < MIN_SSV_RADIUS_M:
        m = hull_ccw(core, k, out)
        if _is_proper(out, m):
            return m
        radius = MIN_SSV_RADIUS_M
    return _circumscribed(core, k, radius, n_circle, out)


@njit(cache=True, nogil=True)
def shadow_polygon(v, n, sx, sy, lox, loy, hix, hiy, out):
    """Obstacle ``v[:n]`` (ccw) plus the region behind it seen from s, cut at the box
    [lo, hi] (which must contain the obstacle). Writes into ``out`` (>= n + 8 rows).

    The set S = {x : segment [s, x] meets the obstacle} is the intersection of the cone
    from s spanned by the obstacle (two half-planes through s and the two tangent
    vertices) with the inner half-planes of the obstacle edges that face s; S ∩ box is
    computed exactly by clipping the box. Returns (count, status): status 1 means s is
    inside (or on the boundary of) the obstacle, then ``out`` holds the obstacle itself."""
    cap = n + 8
    buf0 = np.empty((cap, 2))
    buf1 = np.empty((cap, 2))
    buf0[0, 0] = lox
    buf0[0, 1] = loy
    buf0[1, 0] = hix
    buf0[1, 1] = loy
    buf0[2, 0] = hix
    buf0[2, 1] = hiy
    buf0[3, 0] = lox
    buf0[3, 1] = hiy
    m = 4
    ext = max(hix - lox, hiy - loy)
    facing = np.zeros(n, dtype=np.bool_)
    nf = 0
    cx = 0.0
    cy = 0.0
    for i in range(n):
        cx += v[i, 0] / n
        cy += v[i, 1] / n
    for i in range(n):
        j = i + 1 if i + 1 < n else 0
        ax = v[j, 1] - v[i, 1]
        ay = v[i, 0] - v[j, 0]
        b = ax * v[i, 0] + ay * v[i, 1]
        L = math.sqrt(ax * ax + ay * ay)
        if ax * sx + ay * sy - b > 1e-12 * L * ext:
            facing[i] = True
            nf += 1
            m = clip_halfplane(buf0, m, ax, ay, b, buf1)
            buf0, buf1 = buf1, buf0
    if nf == 0:
        out[:n] = v[:n]
        return n, 1
    for i in range(n):
        ip = i - 1 if i > 0 else n - 1
        if facing[i] != facing[ip]:  # vertex i is a tangent vertex (chain start or end)
            dx = v[i, 0] - sx
            dy = v[i, 1] - sy
            ax = dy
            ay = -dx
            if ax * (cx - sx) + ay * (cy - sy) > 0.0:
                ax = -ax
                ay = -ay
            m = clip_halfplane(buf0, m, ax, ay, ax * sx + ay * sy, buf1)
            buf0, buf1 = buf1, buf0
    # clean (clipping can leave near-duplicate or collinear vertices)
    return hull_ccw(buf0, m, out), 0


@njit(cache=True, nogil=True)
def minkowski_sum(v, n, w, k, out):
    """Minkowski sum of the convex ccw polygons ``v[:n]`` and ``w[:k]`` (each may also be a
    point, n = 1, or a segment, n = 2; no repeated vertices) into ``out`` (>= n + k + 1
    rows); returns the count. Exact: the edges of both merged by angle from the lowest
    vertices (O(n + k)), then collinear and duplicate vertices dropped with the relative
    tolerance of :func:`hull_ccw`."""
    if n == 0 or k == 0:
        return 0
    i0 = 0
    for i in range(1, n):
        if v[i, 1] < v[i0, 1] or (v[i, 1] == v[i0, 1] and v[i, 0] < v[i0, 0]):
            i0 = i
    j0 = 0
    for j in range(1, k):
        if w[j, 1] < w[j0, 1] or (w[j, 1] == w[j0, 1] and w[j, 0] < w[j0, 0]):
            j0 = j
    buf = np.empty((n + k, 2))
    i = 0
    j = 0
    m = 0
    # n and k edges (a point has none: its side never advances by choice)
    ni = n if n > 1 else 0
    nj = k if k > 1 else 0
    while True:
        a = (i0 + i) % n
        b = (j0 + j) % k
        buf[m, 0] = v[a, 0] + w[b, 0]
        buf[m, 1] = v[a, 1] + w[b, 1]
        m += 1
        if i >= ni and j >= nj:
            break
        if i >= ni:
            j += 1
        elif j >= nj:
            i += 1
        else:
            a1 = (a + 1) % n
            b1 = (b + 1) % k
            epx = v[a1, 0] - v[a, 0]
            epy = v[a1, 1] - v[a, 1]
            eqx = w[b1, 0] - w[b, 0]
            eqy = w[b1, 1] - w[b, 1]
            cr = epx * eqy - epy * eqx
            if cr > 0.0:
                i += 1
            elif cr < 0.0:
                j += 1
            else:
                i += 1
                j += 1
        if i >= ni and j >= nj:
            break  # back at the start vertex
    # drop collinear / duplicate vertices (cyclically, as hull_ccw would)
    ext = bounding_box_extent(buf, m)
    eps = _REL_TOL * ext * ext
    cnt = 0
    for q in range(m):  # a chain with left turns only (monotone-chain rule)
        while cnt >= 2:
            cr = (out[cnt - 1, 0] - out[cnt - 2, 0]) * (buf[q, 1] - out[cnt - 2, 1]) - (
                out[cnt - 1, 1] - out[cnt - 2, 1]) * (buf[q, 0] - out[cnt - 2, 0])
            if cr <= eps:
                cnt -= 1
            else:
                break
        if cnt == 1 and abs(buf[q, 0] - out[0, 0]) + abs(buf[q, 1] - out[0, 1]) <= 0.0:
            continue
        out[cnt, 0] = buf[q, 0]
        out[cnt, 1] = buf[q, 1]
        cnt += 1
    # close the loop: the last vertices against the first
    changed = True
    while changed and cnt >= 3:
        changed = False
        # vertex cnt-1 between cnt-2 and 0
        cr = (out[cnt - 1, 0] - out[cnt - 2, 0]) * (out[0, 1] - out[cnt - 2, 1]) - (
            out[cnt - 1, 1] - out[cnt - 2, 1]) * (out[0, 0] - out[cnt - 2, 0])
        if cr <= eps:
            cnt -= 1
            changed = True
            continue
        # vertex 0 between cnt-1 and 1
        cr = (out[0, 0] - out[cnt - 1, 0]) * (out[1, 1] - out[cnt - 1, 1]) - (
            out[0, 1] - out[cnt - 1, 1]) * (out[1, 0] - out[cnt - 1, 0])
        if cr <= eps:
            for q in range(cnt - 1):
                out[q, 0] = out[q + 1, 0]
                out[q, 1] = out[q + 1, 1]
            cnt -= 1
            changed = True
    return cnt


@njit(cache=True, nogil=True)
def minkowski_sum_hull(v, n, w, k, out):
    """The former Minkowski sum: hull of all n * k pairwise vertex sums (``out`` >= n*k + 1
    rows). Kept as the reference of :func:`minkowski_sum` in the tests."""
    pts = np.empty((n * k, 2))
    for i in range(n):
        for j in range(k):
            pts[i * k + j, 0] = v[i, 0] + w[j, 0]
            pts[i * k + j, 1] = v[i, 1] + w[j, 1]
    return hull_ccw(pts, n * k, out)


@njit(cache=True, nogil=True)
def _items(group):
    """Obstacle items of the SSVs: every SSV with group -1 is an item of its own (the
    paper's per-SSV polygons); SSVs sharing a group id >= 0 form one item (a convex
    obstacle). Returns (first (K,) index of each item's first SSV, count (K,), members
    (N,) the SSV indices ordered by item, start (K + 1,) offsets into members)."""
    N = group.shape[0]
    item = np.empty(N, dtype=np.int64)
    first = np.empty(N, dtype=np.int64)
    count = np.zeros(N, dtype=np.int64)
    K = 0
    for o in range(N):
        g = group[o]
        it = -1
        if g >= 0:
            if o > 0 and group[o - 1] == g:
                it = item[o - 1]  # the usual layout: a group's SSVs are consecutive
            else:
                for q in range(K):
                    if group[first[q]] == g:
                        it = q
                        break
        if it < 0:
            it = K
            first[K] = o
            K += 1
        item[o] = it
        count[it] += 1
    start = np.zeros(K + 1, dtype=np.int64)
    for q in range(K):
        start[q + 1] = start[q] + count[q]
    fill = start[:K].copy()
    members = np.empty(N, dtype=np.int64)
    for o in range(N):
        members[fill[item[o]]] = o
        fill[item[o]] += 1
    return first[:K].copy(), count[:K].copy(), members, start


@njit(cache=True, nogil=True)
def obstacles_kernel(P, radii, group, h, n_circle, sx, sy, search, neg_foot, reach):
    """All obstacles at once. P (N, 3, 3) core points [m] padded to three rows (unused rows
    repeat a used point), radii (N,) [m] (>= 0), group (N,) convex-obstacle ids
    (:func:`_items`; -1: the SSV on its own), h the step-over height [m], search (S, 2)
    and reach (R, 2) ccw, neg_foot (F, 2) the reflected foot at the foot yaw (ccw convex).

    Per item (an SSV on its own, or a convex obstacle: all SSVs of one group) returns raw
    (K, cr, 2), raw_n (K,), enl (K, ce, 2), enl_n (K,), keep (K,), status (K,), tops (K,),
    first (K,), count (K,): the ground polygon (for a group the hull of its SSVs' ground
    polygons), the large- and foot-enlarged polygon, whether the latter meets the
    reachable polygon, the shadow status (1: stance foot inside the obstacle), the top
    [m] (highest SSV top), the index of the item's first SSV and its SSV count. An item is
    large iff top > h; a large group casts the shadow of its whole hull."""
    first, count, members, start = _items(group)
    K = first.shape[0]
    F = neg_foot.shape[0]
    maxc = 1
    for q in range(K):
        maxc = max(maxc, count[q])
    cr = maxc * (3 + n_circle) + 1
    cs = cr + 8
    ce = cs + F + 1
    raw = np.empty((K, cr, 2))
    raw_n = np.zeros(K, dtype=np.int64)
    enl = np.empty((K, ce, 2))
    enl_n = np.zeros(K, dtype=np.int64)
    keep = np.zeros(K, dtype=np.bool_)
    status = np.zeros(K, dtype=np.int64)
    tops = np.empty(K)
    # shadows are cut at the search area's bounding box grown by the foot's extent: a
    # foothold p in the search area is invalid iff p + f meets the shadow for some foot
    # point f, and such p + f lie in that grown box, so the cut changes nothing there
    fx = 0.0
    fy = 0.0
    for i in range(F):
        fx = max(fx, abs(neg_foot[i, 0]))
        fy = max(fy, abs(neg_foot[i, 1]))
    slox = np.min(search[:, 0]) - fx
    sloy = np.min(search[:, 1]) - fy
    shix = np.max(search[:, 0]) + fx
    shiy = np.max(search[:, 1]) + fy
    sh = np.empty((cs, 2))
    core = np.empty((3 * maxc, 2))
    pts = np.empty((maxc * (3 + n_circle + 1), 2))
    one = np.empty((3 + n_circle + 1, 2))
    for q in range(K):
        top = -np.inf
        same_r = True
        r0 = radii[members[start[q]]]
        nc = 0
        for t in range(start[q], start[q + 1]):
            o = members[t]
            for i in range(3):
                core[nc, 0] = P[o, i, 0]
                core[nc, 1] = P[o, i, 1]
                nc += 1
                top = max(top, P[o, i, 2] + radii[o])
            if radii[o] != r0:
                same_r = False
        tops[q] = top
        if same_r:
            nr = core_polygon(core, nc, r0, n_circle, raw[q])
        else:  # hull of the members' own ground polygons
            npts = 0
            for t in range(start[q], start[q + 1]):
                o = members[t]
                m1 = core_polygon(core[3 * (t - start[q]): 3 * (t - start[q]) + 3], 3,
                                   radii[o], n_circle, one)
                pts[npts: npts + m1] = one[:m1]
                npts += m1
            nr = hull_ccw(pts, npts, raw[q])
        raw_n[q] = nr
        if tops[q] > h:
            lox = min(slox, np.min(raw[q, :nr, 0]))
            loy = min(sloy, np.min(raw[q, :nr, 1]))
            hix = max(shix, np.max(raw[q, :nr, 0]))
            hiy = max(shiy, np.max(raw[q, :nr, 1]))
            ns, st = shadow_polygon(raw[q], nr, sx, sy, lox, loy, hix, hiy, sh)
            status[q] = st
        else:
            ns = nr
            sh[:nr] = raw[q, :nr]
        ne = minkowski_sum(sh, ns, neg_foot, F, enl[q])
        enl_n[q] = ne
        keep[q] = ne >= 3 and not _separated(enl[q], ne, reach, reach.shape[0])
    return raw, raw_n, enl, enl_n, keep, status, tops, first, count


@njit(cache=True, nogil=True)
def transform_vertices(local, c, s, mirror, cx, cy):
    """World vertices of the stance-frame polygon ``local`` (ccw): rotate by (c, s) =
    (cos, sin) of the yaw after mirroring y if ``mirror`` (order reversed to stay ccw)."""
    n = local.shape[0]
    out = np.empty((n, 2))
    for i in range(n):
        k = n - 1 - i if mirror else i
        x = local[k, 0]
        y = -local[k, 1] if mirror else local[k, 1]
        out[i, 0] = cx + c * x - s * y
        out[i, 1] = cy + s * x + c * y
    return out


@njit(cache=True, nogil=True)
def margin_box(v, margin):
    """ccw axis-aligned bounding box of ``v`` grown by ``margin`` [m]."""
    lox = np.min(v[:, 0]) - margin
    loy = np.min(v[:, 1]) - margin
    hix = np.max(v[:, 0]) + margin
    hiy = np.max(v[:, 1]) + margin
    out = np.empty((4, 2))
    out[0, 0] = lox
    out[0, 1] = loy
    out[1, 0] = hix
    out[1, 1] = loy
    out[2, 0] = hix
    out[2, 1] = hiy
    out[3, 0] = lox
    out[3, 1] = hiy
    return out


@njit(cache=True, nogil=True)
def edges_Ab(v, n):
    """Unit outward normals (n, 2) and offsets (n,) of the ccw polygon ``v[:n]``."""
    A = np.empty((n, 2))
    b = np.empty(n)
    for i in range(n):
        j = i + 1 if i + 1 < n else 0
        ax = v[j, 1] - v[i, 1]
        ay = v[i, 0] - v[j, 0]
        L = math.sqrt(ax * ax + ay * ay)
        A[i, 0] = ax / L
        A[i, 1] = ay / L
        b[i] = A[i, 0] * v[i, 0] + A[i, 1] * v[i, 1]
    return A, b


@njit(cache=True, nogil=True)
def kinematic_kernel(reach, search):
    """Complement of the ccw reachable polygon ``reach`` (R, 2) inside the ccw convex
    ``search`` polygon: piece i = search ∩ (outside edge i) ∩ (cone from the vertex mean c
    of ``reach`` through the edge's end vertices). The cones partition the plane and inside
    cone i the reachable polygon is the triangle (c, v_i, v_i+1), so the pieces tile the
    complement. Returns (R, cap, 2) buffers and (R,) counts (0 for an empty piece)."""
    R = reach.shape[0]
    S = search.shape[0]
    cap = S + 4
    out = np.empty((R, cap, 2))
    cnt = np.zeros(R, dtype=np.int64)
    cx = 0.0
    cy = 0.0
    for i in range(R):
        cx += reach[i, 0] / R
        cy += reach[i, 1] / R
    buf0 = np.empty((cap, 2))
    buf1 = np.empty((cap, 2))
    for i in range(R):
        j = i + 1 if i + 1 < R else 0
        buf0[:S] = search
        m = S
        # outside edge i: -(n . x) <= -(n . v_i), n = outward normal (dy, -dx)
        nx = reach[j, 1] - reach[i, 1]
        ny = reach[i, 0] - reach[j, 0]
        m = clip_halfplane(buf0, m, -nx, -ny, -(nx * reach[i, 0] + ny * reach[i, 1]), buf1)
        buf0, buf1 = buf1, buf0
        # left of the ray c -> v_i: (u_y, -u_x) . (x - c) <= 0
        ux = reach[i, 0] - cx
        uy = reach[i, 1] - cy
        m = clip_halfplane(buf0, m, uy, -ux, uy * cx - ux * cy, buf1)
        buf0, buf1 = buf1, buf0
        # right of the ray c -> v_j: (-w_y, w_x) . (x - c) <= 0
        wx = reach[j, 0] - cx
        wy = reach[j, 1] - cy
        m = clip_halfplane(buf0, m, -wy, wx, -wy * cx + wx * cy, buf1)
        buf0, buf1 = buf1, buf0
        m = hull_ccw(buf0, m, buf1)  # clean near-duplicate / collinear vertices
        if _is_proper(buf1, m):
            out[i, :m] = buf1[:m]
            cnt[i] = m
    return out, cnt


@njit(cache=True, nogil=True)
def bad_ssv(P, r):
    """Index of the first SSV with a non-finite point or radius or a negative radius, or -1."""
    for o in range(P.shape[0]):
        if not (math.isfinite(r[o]) and r[o] >= 0.0):
            return o
        for i in range(3):
            for k in range(3):
                if not math.isfinite(P[o, i, k]):
                    return o
    return -1


@njit(cache=True, nogil=True)
def invalid_area_kernel(local, cx, cy, yaw, mirror, search_in, margin, P, radii, group, h,
                         n_circle, foot, foot_yaw):
    """Everything of :func:`invalid_area` on arrays. ``search_in`` (S, 2) ccw, or an empty
    array for the default box (reachable bounding box grown by ``margin``); ``group`` the
    convex-obstacle ids of the SSVs (-1: on its own)."""
    c = math.cos(yaw)
    s = math.sin(yaw)
    reach = transform_vertices(local, c, s, mirror, cx, cy)
    if search_in.shape[0] == 0:
        search = margin_box(reach, margin)
    else:
        search = search_in
    kin, kin_n = kinematic_kernel(reach, search)
    fc = math.cos(foot_yaw)
    fs = math.sin(foot_yaw)
    neg = np.empty_like(foot)
    for i in range(foot.shape[0]):
        neg[i, 0] = -(fc * foot[i, 0] - fs * foot[i, 1])
        neg[i, 1] = -(fs * foot[i, 0] + fc * foot[i, 1])
    neg_foot = np.empty((foot.shape[0] + 1, 2))
    nf = hull_ccw(neg, foot.shape[0], neg_foot)  # any vertex order in, ccw convex out
    neg_foot = neg_foot[:nf]
    raw, raw_n, enl, enl_n, keep, status, tops, first, count = obstacles_kernel(
        P, radii, group, h, n_circle, cx, cy, search, neg_foot, reach)
    # pack: all invalid polygons (kinematic pieces, then kept enlarged obstacles) padded
    # with normals and offsets; the kept raw polygons; ints = [counts (Pn), raw counts (K),
    # first SSV indices (K), shadow status (K), large flags (K), SSV counts (K)]
    n_kin = 0
    Nmax = 3
    for i in range(kin_n.shape[0]):
        if kin_n[i] > 0:
            n_kin += 1
            Nmax = max(Nmax, kin_n[i])
    K = 0
    Rmax = 3
    for o in range(keep.shape[0]):
        if keep[o]:
            K += 1
            Nmax = max(Nmax, enl_n[o])
            Rmax = max(Rmax, raw_n[o])
    Pn = n_kin + K
    V = np.zeros((Pn, Nmax, 2))
    A = np.zeros((Pn, Nmax, 2))
    b = np.zeros((Pn, Nmax))
    rawk = np.zeros((K, Rmax, 2))
    ints = np.zeros(Pn + 5 * K, dtype=np.int64)
    q = 0
    for i in range(kin_n.shape[0]):
        m = kin_n[i]
        if m > 0:
            V[q, :m] = kin[i, :m]
            ints[q] = m
            q += 1
    k = 0
    for o in range(keep.shape[0]):
        if keep[o]:
            m = enl_n[o]
            V[q, :m] = enl[o, :m]
            ints[q] = m
            rawk[k, : raw_n[o]] = raw[o, : raw_n[o]]
            ints[Pn + k] = raw_n[o]
            ints[Pn + K + k] = first[o]
            ints[Pn + 2 * K + k] = status[o]
            ints[Pn + 3 * K + k] = 1 if tops[o] > h else 0
            ints[Pn + 4 * K + k] = count[o]
            q += 1
            k += 1
    for q in range(Pn):
        m = ints[q]
        for i in range(m):
            j = i + 1 if i + 1 < m else 0
            ax = V[q, j, 1] - V[q, i, 1]
            ay = V[q, i, 0] - V[q, j, 0]
            L = math.sqrt(ax * ax + ay * ay)
            A[q, i, 0] = ax / L
            A[q, i, 1] = ay / L
            b[q, i] = A[q, i, 0] * V[q, i, 0] + A[q, i, 1] * V[q, i, 1]
    return reach, search, V, A, b, rawk, ints, n_kin


@njit(cache=True, nogil=True)
def obstacles_only(V, A, b, n, k, drop_contained):
    """Copies of the packed polygons k, k+1, ... without those contained in another one
    (if ``drop_contained``)."""
    P = n.shape[0] - k
    keep = np.ones(P, dtype=np.bool_)
    if drop_contained and P > 1:
        keep = not_contained(V[k:], A[k:], b[k:], n[k:])
    m = 0
    for i in range(P):
        if keep[i]:
            m += 1
    N = V.shape[1]
    V2 = np.empty((m, N, 2))
    A2 = np.empty((m, N, 2))
    b2 = np.empty((m, N))
    n2 = np.empty(m, dtype=np.int64)
    q = 0
    for i in range(P):
        if keep[i]:
            V2[q] = V[k + i]
            A2[q] = A[k + i]
            b2[q] = b[k + i]
            n2[q] = n[k + i]
            q += 1
    return V2, A2, b2, n2


@njit(cache=True, nogil=True)
def not_contained(V, A, b, n):
    """Mask of the polygons not contained in another (of two equal ones the first stays)."""
    P = n.shape[0]
    keep = np.ones(P, dtype=np.bool_)
    for i in range(P):
        for j in range(P):
            if i == j or not keep[j]:
                continue
            inside = True
            for v in range(n[i]):
                for e in range(n[j]):
                    if A[j, e, 0] * V[i, v, 0] + A[j, e, 1] * V[i, v, 1] > b[j, e] + 1e-12:
                        inside = False
                        break
                if not inside:
                    break
            if inside:
                keep[i] = False
                break
    return keep
