"""Invalid area of the next foothold in the ground plane (paper 6.1, Fig. 8-11).

Everything here lives in the world ground plane (x, y in metres, z up is dropped). The
invalid area of the next foothold is a union of convex polygons (paper eq. 8):

1. **Kinematic limits** (6.1.1, Fig. 8): the reachable polygon, LOLA's seven inequalities
   (``REACHABLE_A``, ``REACHABLE_B`` in :mod:`lola.robot.parameters`) placed at the stance
   foot, and its complement inside the search area as one convex piece per reachable edge
   (:func:`kinematic_invalid_polygons`).
2. **Obstacles** (6.1.2, Fig. 9): every SSV of the environment projected to the ground as a
   convex polygon that contains the projection (:func:`ssv_ground_polygon`). An obstacle
   known to be convex (``Obstacle.convex`` of E, e.g. a box: 12 triangle SSVs) gives one
   polygon instead, the hull of its SSVs' polygons (the projection of a convex body is the
   hull of the projections of its parts), see :func:`invalid_area`.
3. **Large obstacles** (6.1.3, Fig. 10): an SSV taller than the step-over height also blocks
   the region behind it as seen from the stance foot; its polygon is enlarged to the convex
   "shadow" (:func:`enlarge_large_obstacle`), cut at the search area's bounding box grown
   by the foot's extent (so the next step changes nothing inside the search area).
4. **Foot geometry** (6.1.4, Fig. 11): every obstacle polygon is grown by the reflected foot
   outline at the planned foot yaw, so the foothold can be tested as one point
   (:func:`enlarge_by_foot`).

:func:`invalid_area` does all of it in one call (the safe-regions system calls it once per
step). The heavy lifting is in numba kernels working on vertex arrays (Minkowski sums by
merging the edge sequences, O(n + k)); :class:`ConvexPolygon`
objects are only built on demand (see :class:`InvalidArea`), because building one costs far
more than computing it.

Conventions: the foothold point is the origin of the foot frame (below the ankle, on the
sole, ``FOOT_OUTLINE_M``). Polygons are counter-clockwise. A swing side of ``"left"`` means
the left foot swings, so the stance foot is the right one and the reachable area lies on
the stance foot's +y side; ``"right"`` mirrors it to the stance foot's -y side.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
import logging
import math
from typing import Any, Iterable, Sequence

import numpy as np
from numba import njit

from lola.geometry.polygon import (
    ConvexPolygon,
    _clip_halfplane,
    _clip_polygon,
    _extent,
    _hull_ccw,
)
from lola.geometry.ssv import PackedSSVs
from lola.robot.parameters import FOOT_OUTLINE_M, REACHABLE_A, REACHABLE_B

__all__ = [
    "MAX_STEP_OVER_HEIGHT_M",
    "DEFAULT_N_CIRCLE",
    "MIN_SSV_RADIUS_M",
    "GroundObstacle",
    "InvalidArea",
    "circumscribed_area_factor",
    "default_search_area",
    "enlarge_by_foot",
    "enlarge_large_obstacle",
    "invalid_area",
    "kinematic_invalid_polygons",
    "obstacle_polygons",
    "reachable_polygon",
    "ssv_ground_polygon",
    "ssv_top_m",
]

logger = logging.getLogger(__name__)

#: Height [m] above the ground up to which an obstacle can be stepped over. An SSV whose
#: top (highest core point + radius) is higher is a *large obstacle* (paper 6.1.3).
#: Estimate (no published value, docs/robot.md); a parameter of every function that uses it.
MAX_STEP_OVER_HEIGHT_M = 0.15
#: Sides of the regular polygon circumscribed around each projected SSV disc.
DEFAULT_N_CIRCLE = 8
#: SSV radii below this [m] are raised to it where the projection of the core has no area
#: (a point, a line, a vertical triangle): every ground polygon has positive area. A core
#: whose projection has an area (a flat triangle, a box) with a smaller radius keeps its
#: exact projection.
MIN_SSV_RADIUS_M = 1e-6
#: Default margin [m] of the search area around the reachable polygon's bounding box.
DEFAULT_SEARCH_MARGIN_M = 0.05

_KINDS = {"point": 1, "line": 2, "triangle": 3}
_REL_TOL = 1e-12  # relative collinearity/area tolerance (as in lola.geometry.polygon)


# ============================================================================ kernels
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
    m = _hull_ccw(core, k, hull)
    gon = np.empty((n_circle, 2))
    _ngon(radius, n_circle, gon)
    return _minkowski(hull, m, gon, n_circle, out)


@njit(cache=True, nogil=True)
def _core_polygon(core, k, radius, n_circle, out):
    """Ground polygon of core points ``core[:k]`` swept by ``radius`` [m] into ``out``
    (>= k + n_circle + 1 rows): :func:`_circumscribed`; for a radius below
    MIN_SSV_RADIUS_M the exact hull of the core points if it has positive area (e.g. a
    flat triangle, a box), else the circumscribed polygon of radius MIN_SSV_RADIUS_M
    (e.g. a vertical triangle, whose projection is a segment)."""
    if radius < MIN_SSV_RADIUS_M:
        m = _hull_ccw(core, k, out)
        if _is_proper(out, m):
            return m
        radius = MIN_SSV_RADIUS_M
    return _circumscribed(core, k, radius, n_circle, out)


@njit(cache=True, nogil=True)
def _shadow(v, n, sx, sy, lox, loy, hix, hiy, out):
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
            m = _clip_halfplane(buf0, m, ax, ay, b, buf1)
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
            m = _clip_halfplane(buf0, m, ax, ay, ax * sx + ay * sy, buf1)
            buf0, buf1 = buf1, buf0
    # clean (clipping can leave near-duplicate or collinear vertices)
    return _hull_ccw(buf0, m, out), 0


@njit(cache=True, nogil=True)
def _minkowski(v, n, w, k, out):
    """Minkowski sum of the convex ccw polygons ``v[:n]`` and ``w[:k]`` (each may also be a
    point, n = 1, or a segment, n = 2; no repeated vertices) into ``out`` (>= n + k + 1
    rows); returns the count. Exact: the edges of both merged by angle from the lowest
    vertices (O(n + k)), then collinear and duplicate vertices dropped with the relative
    tolerance of :func:`_hull_ccw`."""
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
    # drop collinear / duplicate vertices (cyclically, as _hull_ccw would)
    ext = _extent(buf, m)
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
def _minkowski_hull(v, n, w, k, out):
    """The former Minkowski sum: hull of all n * k pairwise vertex sums (``out`` >= n*k + 1
    rows). Kept as the reference of :func:`_minkowski` in the tests."""
    pts = np.empty((n * k, 2))
    for i in range(n):
        for j in range(k):
            pts[i * k + j, 0] = v[i, 0] + w[j, 0]
            pts[i * k + j, 1] = v[i, 1] + w[j, 1]
    return _hull_ccw(pts, n * k, out)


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
def _obstacles_kernel(P, radii, group, h, n_circle, sx, sy, search, neg_foot, reach):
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
            nr = _core_polygon(core, nc, r0, n_circle, raw[q])
        else:  # hull of the members' own ground polygons
            npts = 0
            for t in range(start[q], start[q + 1]):
                o = members[t]
                m1 = _core_polygon(core[3 * (t - start[q]): 3 * (t - start[q]) + 3], 3,
                                   radii[o], n_circle, one)
                pts[npts: npts + m1] = one[:m1]
                npts += m1
            nr = _hull_ccw(pts, npts, raw[q])
        raw_n[q] = nr
        if tops[q] > h:
            lox = min(slox, np.min(raw[q, :nr, 0]))
            loy = min(sloy, np.min(raw[q, :nr, 1]))
            hix = max(shix, np.max(raw[q, :nr, 0]))
            hiy = max(shiy, np.max(raw[q, :nr, 1]))
            ns, st = _shadow(raw[q], nr, sx, sy, lox, loy, hix, hiy, sh)
            status[q] = st
        else:
            ns = nr
            sh[:nr] = raw[q, :nr]
        ne = _minkowski(sh, ns, neg_foot, F, enl[q])
        enl_n[q] = ne
        keep[q] = ne >= 3 and not _separated(enl[q], ne, reach, reach.shape[0])
    return raw, raw_n, enl, enl_n, keep, status, tops, first, count


@njit(cache=True, nogil=True)
def _transform(local, c, s, mirror, cx, cy):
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
def _box(v, margin):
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
def _edges_Ab(v, n):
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
def _kinematic_kernel(reach, search):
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
        m = _clip_halfplane(buf0, m, -nx, -ny, -(nx * reach[i, 0] + ny * reach[i, 1]), buf1)
        buf0, buf1 = buf1, buf0
        # left of the ray c -> v_i: (u_y, -u_x) . (x - c) <= 0
        ux = reach[i, 0] - cx
        uy = reach[i, 1] - cy
        m = _clip_halfplane(buf0, m, uy, -ux, uy * cx - ux * cy, buf1)
        buf0, buf1 = buf1, buf0
        # right of the ray c -> v_j: (-w_y, w_x) . (x - c) <= 0
        wx = reach[j, 0] - cx
        wy = reach[j, 1] - cy
        m = _clip_halfplane(buf0, m, -wy, wx, -wy * cx + wx * cy, buf1)
        buf0, buf1 = buf1, buf0
        m = _hull_ccw(buf0, m, buf1)  # clean near-duplicate / collinear vertices
        if _is_proper(buf1, m):
            out[i, :m] = buf1[:m]
            cnt[i] = m
    return out, cnt


@njit(cache=True, nogil=True)
def _bad_ssv(P, r):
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
def _invalid_area_kernel(local, cx, cy, yaw, mirror, search_in, margin, P, radii, group, h,
                         n_circle, foot, foot_yaw):
    """Everything of :func:`invalid_area` on arrays. ``search_in`` (S, 2) ccw, or an empty
    array for the default box (reachable bounding box grown by ``margin``); ``group`` the
    convex-obstacle ids of the SSVs (-1: on its own)."""
    c = math.cos(yaw)
    s = math.sin(yaw)
    reach = _transform(local, c, s, mirror, cx, cy)
    if search_in.shape[0] == 0:
        search = _box(reach, margin)
    else:
        search = search_in
    kin, kin_n = _kinematic_kernel(reach, search)
    fc = math.cos(foot_yaw)
    fs = math.sin(foot_yaw)
    neg = np.empty_like(foot)
    for i in range(foot.shape[0]):
        neg[i, 0] = -(fc * foot[i, 0] - fs * foot[i, 1])
        neg[i, 1] = -(fs * foot[i, 0] + fc * foot[i, 1])
    neg_foot = np.empty((foot.shape[0] + 1, 2))
    nf = _hull_ccw(neg, foot.shape[0], neg_foot)  # any vertex order in, ccw convex out
    neg_foot = neg_foot[:nf]
    raw, raw_n, enl, enl_n, keep, status, tops, first, count = _obstacles_kernel(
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


def _local_reachable_vertices() -> np.ndarray:
    """Vertices (ccw) of the reachable polygon in the stance-foot frame (x forward, y toward
    the swing side) from REACHABLE_A x <= REACHABLE_B."""
    box = np.array([[-10.0, -10.0], [10.0, -10.0], [10.0, 10.0], [-10.0, 10.0]])
    buf, n = _clip_polygon(box, np.asarray(REACHABLE_A, float), np.asarray(REACHABLE_B, float), 16)
    hull = np.empty((n + 1, 2))
    m = _hull_ccw(buf[:n].copy(), n, hull)
    if m < 3:
        raise ValueError("REACHABLE_A, REACHABLE_B define an empty or degenerate polygon")
    return hull[:m].copy()


_REACH_LOCAL = _local_reachable_vertices()
_REACH_LOCAL.setflags(write=False)


# ============================================================================ helpers
def _point2(x: Any, name: str) -> np.ndarray:
    p = np.asarray(x, dtype=float).reshape(-1)
    if p.shape[0] < 2 or p.shape[0] > 3 or not np.all(np.isfinite(p)):
        raise ValueError(f"{name} must be a finite (2,) point (or (3,), z dropped), got {x!r}")
    return p[:2]


def _xy(x: Any, name: str) -> tuple[float, float]:
    """(x, y) of a point given as (2,) or (3,) (z dropped), checked finite."""
    try:
        n = len(x)
        px, py = float(x[0]), float(x[1])
    except (TypeError, ValueError, IndexError):
        raise ValueError(f"{name} must be a (2,) point, got {x!r}") from None
    if n not in (2, 3) or not (math.isfinite(px) and math.isfinite(py)):
        raise ValueError(f"{name} must be a finite (2,) point (or (3,), z dropped), got {x!r}")
    return px, py


def _foot_array(foot_outline: Any) -> np.ndarray:
    f = np.ascontiguousarray(foot_outline, dtype=float)
    if f.ndim != 2 or f.shape[1] != 2 or f.shape[0] < 1 or not np.all(np.isfinite(f)):
        raise ValueError(f"foot_outline must be a finite (m, 2) array, got shape {f.shape}")
    return f


_FOOT_DEFAULT = _foot_array(FOOT_OUTLINE_M)
_EMPTY_SEARCH = np.empty((0, 2))


def _finite_angle(a: float, name: str) -> float:
    a = float(a)
    if not math.isfinite(a):
        raise ValueError(f"{name} must be finite, got {a}")
    return a


def _rot(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s], [s, c]])


def _check_n_circle(n_circle: int) -> int:
    n = int(n_circle)
    if n != n_circle or n < 3:
        raise ValueError(f"n_circle must be an integer >= 3, got {n_circle!r}")
    return n


def _ssv_arrays(ssv: Any) -> tuple[np.ndarray, float, float]:
    """(core points (k, 3) [m], radius [m] (>= 0), top z [m])."""
    kind = getattr(ssv, "kind", None)
    if kind not in _KINDS:
        raise ValueError(f"SSV kind must be one of {sorted(_KINDS)}, got {kind!r}")
    pts = np.asarray(ssv.points_m, dtype=float)
    k = _KINDS[kind]
    if pts.shape != (k, 3):
        raise ValueError(f"a {kind} SSV needs points_m of shape ({k}, 3), got {pts.shape}")
    r = float(ssv.radius_m)
    if not (np.all(np.isfinite(pts)) and math.isfinite(r)) or r < 0.0:
        raise ValueError(f"SSV points_m/radius_m must be finite and radius >= 0, got r={r}")
    top = float(np.max(pts[:, 2])) + r
    return pts, r, top


def _neg_foot(foot_yaw_rad: float, foot_outline: Any) -> np.ndarray:
    """Reflected foot outline at the given yaw: the ccw hull of {-R(yaw) f} for f in the
    outline [m] (any vertex order in)."""
    f = _foot_array(foot_outline)
    neg = np.ascontiguousarray(-(f @ _rot(foot_yaw_rad).T))
    out = np.empty((len(neg) + 1, 2))
    m = _hull_ccw(neg, len(neg), out)
    return np.ascontiguousarray(out[:m])


def _as_vertices(poly: Any, name: str) -> np.ndarray:
    if isinstance(poly, ConvexPolygon):
        return np.array(poly.vertices, dtype=float)  # writeable copy (one numba type)
    raise ValueError(f"{name} must be a ConvexPolygon, got {type(poly).__name__}")


def _polygon(v: np.ndarray) -> ConvexPolygon:
    """ConvexPolygon of vertices that the kernels made ccw, strictly convex, positive area."""
    v = np.ascontiguousarray(v)
    if _FROM_CLEAN is not None:
        A, b = _edges_Ab(v, v.shape[0])
        return _FROM_CLEAN(v, A, b)
    return ConvexPolygon._from_ccw(v)


def _polygon_Ab(v: np.ndarray, A: np.ndarray, b: np.ndarray) -> ConvexPolygon:
    """ConvexPolygon of kernel output with its normals and offsets already computed."""
    if _FROM_CLEAN is not None:
        return _FROM_CLEAN(v, A, b)
    return ConvexPolygon._from_ccw(v)


# Fast trusted constructor of lola.geometry.polygon when present (skips the re-hull).
_FROM_CLEAN = getattr(ConvexPolygon, "_from_clean", None)


def circumscribed_area_factor(n_circle: int = DEFAULT_N_CIRCLE) -> float:
    """Bound on area(ground polygon) / area(exact ground projection) of an SSV:
    ``1 / cos(pi / n_circle)`` (1.0824 for 8 sides).

    Why: the projection of an SSV is K ⊕ D_r (K the projected core: point, segment or
    triangle; D_r the disc of the radius), our polygon is K ⊕ P with P the regular n-gon
    circumscribed around D_r. By Steiner's formula area(K ⊕ B) = area(K) + 2 V(K, B) +
    area(B) with the mixed area V monotone in B. P ⊂ D_r / cos(pi/n) gives
    V(K, P) <= V(K, D_r) / cos(pi/n), and area(P) = n r^2 tan(pi/n) <= pi r^2 / cos(pi/n).
    Hence area(K ⊕ P) <= area(K ⊕ D_r) / cos(pi/n). (For a sphere the factor is the smaller
    n tan(pi/n) / pi = 1.0548 for 8 sides.)"""
    n = _check_n_circle(n_circle)
    return 1.0 / math.cos(math.pi / n)


# ============================================================================ 6.1.1
def _reachable_vertices(stance_xy, stance_yaw_rad, swing_side) -> np.ndarray:
    c = _point2(stance_xy, "stance_xy")
    yaw = _finite_angle(stance_yaw_rad, "stance_yaw_rad")
    local = _REACH_LOCAL
    if swing_side not in ("left", "right"):
        raise ValueError(f"swing_side must be 'left' or 'right', got {swing_side!r}")
    return _transform(local, math.cos(yaw), math.sin(yaw), swing_side == "right", c[0], c[1])


def reachable_polygon(stance_xy, stance_yaw_rad: float, swing_side: str) -> ConvexPolygon:
    """Kinematically reachable area of the next foothold in the world ground plane [m]
    (paper Fig. 8): ``REACHABLE_A p <= REACHABLE_B`` with p the foothold in the stance-foot
    frame (origin ``stance_xy``, rotated by ``stance_yaw_rad``), x forward and y toward the
    swing side. ``swing_side`` "left": p_y along the stance foot's +y; "right": along -y."""
    return _polygon(_reachable_vertices(stance_xy, stance_yaw_rad, swing_side))


def default_search_area(reachable: ConvexPolygon,
                        margin_m: float = DEFAULT_SEARCH_MARGIN_M) -> ConvexPolygon:
    """Search area A (paper eq. 9): the axis-aligned bounding box of ``reachable`` grown by
    ``margin_m`` [m] on every side, in the world ground plane."""
    return _polygon(_search_box(_as_vertices(reachable, "reachable"), margin_m))


def _search_box(reach_v: np.ndarray, margin_m: float) -> np.ndarray:
    margin_m = float(margin_m)
    if not math.isfinite(margin_m) or margin_m < 0.0:
        raise ValueError(f"margin_m must be finite and >= 0, got {margin_m}")
    return _box(reach_v, margin_m)


def _kinematic_vertex_list(search_v: np.ndarray, reach_v: np.ndarray) -> list[np.ndarray]:
    out, cnt = _kinematic_kernel(reach_v, search_v)
    return [out[i, : cnt[i]].copy() for i in range(len(cnt)) if cnt[i] >= 3]


def kinematic_invalid_polygons(search_area: ConvexPolygon,
                               reachable: ConvexPolygon) -> list[ConvexPolygon]:
    """The part of ``search_area`` outside ``reachable`` as convex polygons (paper eq. 10),
    at most one per reachable edge: piece i is the search area outside edge i and inside the
    cone from the reachable polygon's vertex mean through the edge's two vertices. The
    pieces and the reachable polygon tile the search area (shared boundaries only); empty
    pieces are left out."""
    return [_polygon(v) for v in _kinematic_vertex_list(
        _as_vertices(search_area, "search_area"), _as_vertices(reachable, "reachable"))]


# ============================================================================ 6.1.2
def ssv_top_m(ssv: Any) -> float:
    """Highest point of the SSV above the ground [m]: max core z + radius."""
    return _ssv_arrays(ssv)[2]


def ssv_ground_polygon(ssv: Any, n_circle: int = DEFAULT_N_CIRCLE) -> ConvexPolygon:
    """Convex polygon containing the ground projection of an SSV (paper Fig. 9) [m].

    ``ssv`` is any object with ``kind`` ("point", "line" or "triangle"), ``points_m``
    (k, 3) world-frame core points and ``radius_m``. The polygon is the convex hull of the
    regular ``n_circle``-gons (inradius = radius, so each contains its disc) around every
    projected core point: a circumscribed polygon for a sphere, a capsule-shaped hull for a
    line, a rounded triangle for a triangle. It equals K ⊕ P (projected core ⊕ n-gon) and
    its area exceeds the exact projection's by at most the factor
    :func:`circumscribed_area_factor` (1.082 for 8 sides). For a radius below
    MIN_SSV_RADIUS_M the polygon is the exact projection (the hull of the projected core
    points) if that has positive area, else the circumscribed polygon with the radius
    raised to MIN_SSV_RADIUS_M (a vertical segment or triangle, a point)."""
    n = _check_n_circle(n_circle)
    pts, r, _ = _ssv_arrays(ssv)
    core = np.ascontiguousarray(pts[:, :2])
    out = np.empty((len(core) + n + 1, 2))
    m = _core_polygon(core, len(core), r, n, out)
    return _polygon(out[:m])


@dataclass(frozen=True, eq=False)
class GroundObstacle:
    """One SSV, or one convex obstacle (a group of SSVs), reduced to the ground (world
    ground plane, metres).

    index: position of the SSV (of a group: its first SSV) in the input sequence.
    polygon: ground polygon of the SSV (:func:`ssv_ground_polygon`); of a group the hull of
        its SSVs' ground polygons.
    top_m: highest point of the SSV (of the group's SSVs) [m].
    is_large: top_m > max_step_over_height_m (it blocks the region behind it).
    enlarged: polygon grown by the shadow (if large) and by the reflected foot: the
        footholds at the given foot yaw that are invalid because of this SSV.
    n_ssvs: number of SSVs merged into this polygon (1 unless a convex group).
    """

    index: int
    polygon: ConvexPolygon
    top_m: float
    is_large: bool
    enlarged: ConvexPolygon
    n_ssvs: int = 1


def _pack_ssvs(ssvs: Any, convex_groups: Any = None
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Core points padded to (N, 3, 3) (unused rows repeat the last used point), radii
    (N,) (checked finite, >= 0) and convex-group ids (N,) int64, from

    - a sequence of SSV-like objects (``kind``, ``points_m``, ``radius_m``): groups -1;
    - a :class:`lola.geometry.ssv.PackedSSVs` (anything with 3-D ``points_m`` and
      ``radius_m`` arrays, already padded that way): groups from its ``group`` array if it
      has one, else -1;
    - an environment model (anything with a ``packed()`` method returning such packed
      SSVs, e.g. :class:`lola.world.environment.EnvironmentModel`): its packed SSVs.

    ``convex_groups`` (N,) ints, if given, replaces the groups: SSVs that share an id >= 0
    are one convex obstacle (see :func:`invalid_area`)."""
    if not isinstance(ssvs, (list, tuple)) and callable(getattr(ssvs, "packed", None)):
        ssvs = ssvs.packed()
    if isinstance(ssvs, PackedSSVs) and (convex_groups is None or ssvs.group is None):
        # checked on construction (finite, radii >= 0, int64 groups): no copies, no checks
        n = len(ssvs)
        g = ssvs.group if convex_groups is None else None
        if g is None:
            g = (np.full(n, -1, dtype=np.int64) if convex_groups is None
                 else _groups(convex_groups, n))
        return ssvs.points_m, ssvs.radius_m, g
    pts = getattr(ssvs, "points_m", None)
    group = None
    if isinstance(pts, np.ndarray) and pts.ndim == 3:
        P = np.ascontiguousarray(pts, dtype=float)
        r = np.asarray(ssvs.radius_m, dtype=float).reshape(-1)
        if P.shape[1:] != (3, 3) or r.shape != (P.shape[0],):
            raise ValueError(f"packed SSVs need points (N, 3, 3) and radii (N,), got "
                             f"{P.shape} and {r.shape}")
        group = getattr(ssvs, "group", None)
    else:
        if not isinstance(ssvs, (list, tuple)):
            ssvs = list(ssvs)
        N = len(ssvs)
        P = np.empty((N, 3, 3))
        r = np.empty(N)
        for i, ssv in enumerate(ssvs):
            k = _KINDS.get(getattr(ssv, "kind", None))
            if k is None:
                raise ValueError(f"SSV {i}: kind must be one of {sorted(_KINDS)}, "
                                 f"got {getattr(ssv, 'kind', None)!r}")
            q = ssv.points_m
            if not isinstance(q, np.ndarray):
                q = np.asarray(q, dtype=float)
            if q.shape != (k, 3):
                raise ValueError(f"SSV {i}: a {ssv.kind} SSV needs points_m of shape ({k}, 3), "
                                 f"got {q.shape}")
            P[i, :k] = q
            P[i, k:] = q[k - 1]
            r[i] = ssv.radius_m
    bad = _bad_ssv(P, r)
    if bad >= 0:
        raise ValueError(f"SSV {bad}: points_m/radius_m must be finite and radius >= 0")
    if convex_groups is not None:
        group = convex_groups
    if group is None:
        return P, r, np.full(P.shape[0], -1, dtype=np.int64)
    return P, r, _groups(group, P.shape[0])


def _groups(group: Any, n: int) -> np.ndarray:
    g = np.asarray(group)
    if g.shape != (n,) or not (np.issubdtype(g.dtype, np.integer) or g.size == 0):
        raise ValueError(f"convex_groups must be {n} integers (one per SSV), got "
                         f"shape {g.shape} dtype {g.dtype}")
    return np.ascontiguousarray(g, dtype=np.int64)


def _run_obstacles(ssvs, reach_v, search_v, stance_xy, foot_yaw_rad, n_circle,
                   max_step_over_height_m, foot_outline, convex_groups=None):
    """The kernel outputs per obstacle item (an SSV, or a convex group) + large flags."""
    n = _check_n_circle(n_circle)
    h = float(max_step_over_height_m)
    if not math.isfinite(h):
        raise ValueError(f"max_step_over_height_m must be finite, got {h}")
    s = _point2(stance_xy, "stance_xy")
    neg_foot = _neg_foot(_finite_angle(foot_yaw_rad, "foot_yaw_rad"), foot_outline)
    P, radii, group = _pack_ssvs(ssvs, convex_groups)
    raw, raw_n, enl, enl_n, keep, status, tops, first, count = _obstacles_kernel(
        P, radii, group, h, n, s[0], s[1], search_v, neg_foot, reach_v)
    if status.any():
        for i in np.flatnonzero(status):
            logger.warning(
                "stance foot %s is inside the ground polygon of large obstacle SSV %d; "
                "its shadow is left out (only the obstacle itself is invalid)", s, first[i])
    return raw, raw_n, enl, enl_n, keep, tops, tops > h, first, count


def obstacle_polygons(ssvs: Iterable[Any], reachable: ConvexPolygon, stance_xy,
                      foot_yaw_rad: float, *, n_circle: int = DEFAULT_N_CIRCLE,
                      max_step_over_height_m: float = MAX_STEP_OVER_HEIGHT_M,
                      foot_outline=FOOT_OUTLINE_M,
                      search_area: ConvexPolygon | None = None,
                      convex_groups=None) -> list[GroundObstacle]:
    """Ground polygons of the SSVs that matter for the next foothold (paper 6.1.2-6.1.4);
    ``ssvs`` and ``convex_groups`` as in :func:`invalid_area` (a convex group is one
    polygon).

    An SSV is kept iff its final invalid polygon (the ground polygon, enlarged by the
    shadow if it is large, then by the reflected foot at ``foot_yaw_rad``) intersects
    ``reachable``: an obstacle just outside the reachable area still matters if the foot
    would overlap it, and a tall one between the stance foot and the reachable area still
    casts its shadow into it. Shadows are cut at the bounding box of ``search_area``
    (default: :func:`default_search_area` of ``reachable``) grown by the foot's extent
    and of the obstacle: inside the search area the foot-enlarged polygon is then the
    same as with the unbounded shadow."""
    reach_v = _as_vertices(reachable, "reachable")
    search_v = (_search_box(reach_v, DEFAULT_SEARCH_MARGIN_M) if search_area is None
                else _as_vertices(search_area, "search_area"))
    raw, raw_n, enl, enl_n, keep, tops, large, first, count = _run_obstacles(
        ssvs, reach_v, search_v, stance_xy, foot_yaw_rad, n_circle,
        max_step_over_height_m, foot_outline, convex_groups)
    return [
        GroundObstacle(int(first[i]), _polygon(raw[i, : raw_n[i]]), float(tops[i]),
                       bool(large[i]), _polygon(enl[i, : enl_n[i]]), int(count[i]))
        for i in np.flatnonzero(keep)
    ]


# ============================================================================ 6.1.3
def enlarge_large_obstacle(polygon: ConvexPolygon, stance_xy,
                           bound: ConvexPolygon) -> ConvexPolygon:
    """Large obstacle grown by the region it makes inaccessible (paper Fig. 10) [m].

    The inaccessible region behind the obstacle O seen from the stance foot s is
    S = {x : the segment [s, x] meets O}. S is convex and unbounded: the cone from s spanned
    by O (bounded by the rays from s through O's two tangent vertices) intersected with the
    inner half-planes of O's edges that face s. The result is S cut at the axis-aligned
    bounding box of ``bound`` (normally the search area) and O, computed exactly by
    clipping that box. It contains O and stays convex. If s is inside O, a warning is
    logged and O is returned unchanged."""
    v = _as_vertices(polygon, "polygon")
    s = _point2(stance_xy, "stance_xy")
    bv = _as_vertices(bound, "bound")
    lo = np.minimum(bv.min(axis=0), v.min(axis=0))
    hi = np.maximum(bv.max(axis=0), v.max(axis=0))
    out = np.empty((len(v) + 8, 2))
    m, status = _shadow(v, len(v), s[0], s[1], lo[0], lo[1], hi[0], hi[1], out)
    if status:
        logger.warning("stance foot %s is inside the large obstacle; shadow left out", s)
        return polygon
    return _polygon(out[:m])


# ============================================================================ 6.1.4
def enlarge_by_foot(polygon: ConvexPolygon, foot_yaw_rad: float,
                    foot_outline=FOOT_OUTLINE_M) -> ConvexPolygon:
    """Obstacle grown by the foot (paper Fig. 11) [m]: O ⊕ (-R(yaw) F), F the foot outline
    in the foot frame (``FOOT_OUTLINE_M``), yaw the planned world foot yaw. This is exactly
    the set of foothold points (foot frame origins) at which the foot at that yaw overlaps
    O, so the foothold can be checked as one point."""
    v = _as_vertices(polygon, "polygon")
    w = _neg_foot(_finite_angle(foot_yaw_rad, "foot_yaw_rad"), foot_outline)
    out = np.empty((len(v) + len(w) + 1, 2))
    m = _minkowski(v, len(v), w, len(w), out)
    return _polygon(out[:m])


# ============================================================================ all of 6.1
@dataclass(frozen=True, eq=False)
class InvalidArea:
    """Invalid area of the next foothold (paper eq. 8), world ground plane, metres.

    Stored as arrays (cheap to make; treat them as read-only). The invalid polygons
    (kinematic pieces first, then the enlarged SSVs) are padded arrays in the layout of
    ``lola.geometry.safe_regions.pack_polygons``; :meth:`packed` returns them. The
    ConvexPolygon views (``search_area``, ``reachable``, ``kinematic``, ``obstacles``,
    ``enlarged``, ``all``) are built on first access and cached.

    search_area_vertices: (S, 2) search area A (ccw).
    reachable_vertices: (7, 2) reachable polygon (ccw).
    invalid_V, invalid_A, invalid_b, invalid_n: (P, N, 2) vertices, (P, N, 2) unit outward
        normals, (P, N) offsets, (P,) vertex counts of all invalid polygons.
    n_kinematic: the first n_kinematic of them are the kinematic pieces.
    obstacle_vertices: raw ground polygon (n, 2) of every kept obstacle item (an SSV, or a
        convex group of SSVs: the hull of their ground polygons).
    obstacle_indices: index of each kept SSV (of a group: its first SSV) in the input.
    obstacle_is_large: whether each kept item is a large obstacle.
    foot_yaw_rad: foot yaw the enlargement was made for.
    obstacle_n_ssvs: number of SSVs of each kept item (1 unless a convex group).
    """

    search_area_vertices: np.ndarray
    reachable_vertices: np.ndarray
    invalid_V: np.ndarray
    invalid_A: np.ndarray
    invalid_b: np.ndarray
    invalid_n: np.ndarray
    n_kinematic: int
    obstacle_vertices: tuple[np.ndarray, ...]
    obstacle_indices: tuple[int, ...]
    obstacle_is_large: tuple[bool, ...]
    foot_yaw_rad: float
    obstacle_n_ssvs: tuple[int, ...] = ()
    _reachable_Ab: tuple[np.ndarray, np.ndarray] | None = None

    def packed(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """All invalid polygons as padded arrays ``(V, A, b, n)``: V (P, N, 2) vertices,
        A (P, N, 2) unit outward normals, b (P, N) offsets [m], n (P,) int64 counts."""
        return self.invalid_V, self.invalid_A, self.invalid_b, self.invalid_n

    def packed_obstacles(self, drop_contained: bool = True
                         ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The enlarged obstacle polygons only, packed like :meth:`packed`, without those
        contained in another one (they change nothing in the invalid area). With the
        reachable polygon as the domain this is the same valid area as the search area
        minus :meth:`packed`, described by fewer, shorter boundaries."""
        V, A, b, n = self.packed()
        return _obstacles_only(V, A, b, n, self.n_kinematic, drop_contained)

    @cached_property
    def reachable_Ab(self) -> tuple[np.ndarray, np.ndarray]:
        """Unit outward normals (7, 2) and offsets (7,) of the reachable polygon."""
        if self._reachable_Ab is not None:
            return self._reachable_Ab
        return _edges_Ab(self.reachable_vertices, self.reachable_vertices.shape[0])

    @property
    def all_vertices(self) -> tuple[np.ndarray, ...]:
        """(n, 2) vertices of every invalid polygon: kinematic pieces, then enlarged SSVs."""
        return tuple(self.invalid_V[k, :m] for k, m in enumerate(self.invalid_n.tolist()))

    @property
    def kinematic_vertices(self) -> tuple[np.ndarray, ...]:
        """Vertices of the kinematic pieces."""
        return self.all_vertices[: self.n_kinematic]

    @property
    def enlarged_vertices(self) -> tuple[np.ndarray, ...]:
        """Vertices of the enlarged SSVs."""
        return self.all_vertices[self.n_kinematic:]

    def _views(self, lo: int, hi: int) -> tuple[ConvexPolygon, ...]:
        V, A, b, n = self.packed()
        return tuple(_polygon_Ab(V[k, : n[k]], A[k, : n[k]], b[k, : n[k]])
                     for k in range(lo, hi))

    @cached_property
    def search_area(self) -> ConvexPolygon:
        """Search area A."""
        return _polygon(self.search_area_vertices)

    @cached_property
    def reachable(self) -> ConvexPolygon:
        """Kinematically reachable polygon."""
        return _polygon(self.reachable_vertices)

    @cached_property
    def kinematic(self) -> tuple[ConvexPolygon, ...]:
        """Kinematic invalid pieces (search area minus reachable polygon)."""
        return self._views(0, self.n_kinematic)

    @cached_property
    def obstacles(self) -> tuple[ConvexPolygon, ...]:
        """Raw ground polygons of the kept SSVs."""
        return tuple(_polygon(v) for v in self.obstacle_vertices)

    @cached_property
    def enlarged(self) -> tuple[ConvexPolygon, ...]:
        """Kept SSVs enlarged by shadow (large ones) and foot: invalid for the foothold."""
        return self._views(self.n_kinematic, len(self.invalid_n))

    @cached_property
    def all(self) -> tuple[ConvexPolygon, ...]:
        """All invalid polygons: kinematic pieces, then enlarged obstacles."""
        return self.kinematic + self.enlarged

    def is_invalid(self, points) -> np.ndarray:
        """(m,) bool: points (m, 2) [m] outside the search area or inside any invalid
        polygon (boundaries count as invalid)."""
        p = np.atleast_2d(np.asarray(points, dtype=float))
        bad = ~_inside(self.search_area_vertices, p, 0.0)
        for v in self.all_vertices:
            bad |= _inside(v, p, 0.0)
        return bad


@njit(cache=True, nogil=True)
def _obstacles_only(V, A, b, n, k, drop_contained):
    """Copies of the packed polygons k, k+1, ... without those contained in another one
    (if ``drop_contained``)."""
    P = n.shape[0] - k
    keep = np.ones(P, dtype=np.bool_)
    if drop_contained and P > 1:
        keep = _not_contained(V[k:], A[k:], b[k:], n[k:])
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
def _not_contained(V, A, b, n):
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


def _inside(v: np.ndarray, p: np.ndarray, tol: float) -> np.ndarray:
    e = np.roll(v, -1, axis=0) - v
    cr = e[None, :, 0] * (p[:, None, 1] - v[None, :, 1]) - e[None, :, 1] * (
        p[:, None, 0] - v[None, :, 0])
    return np.all(cr >= -tol, axis=1)


def invalid_area(stance_xy, stance_yaw_rad: float, swing_side: str, foot_yaw_rad: float,
                 obstacle_ssvs: Sequence[Any] | Any = (),
                 search_area: ConvexPolygon | None = None, *,
                 max_step_over_height_m: float = MAX_STEP_OVER_HEIGHT_M,
                 n_circle: int = DEFAULT_N_CIRCLE,
                 foot_outline=FOOT_OUTLINE_M,
                 convex_groups=None) -> InvalidArea:
    """The invalid area of the next foothold (paper 6.1): kinematic pieces around the
    stance foot (``stance_xy`` [m], ``stance_yaw_rad``, ``swing_side`` "left"/"right")
    plus the obstacle SSVs that matter (see :func:`obstacle_polygons`) enlarged by their
    shadow if taller than ``max_step_over_height_m`` and by the foot at ``foot_yaw_rad``.
    ``search_area`` defaults to :func:`default_search_area` of the reachable polygon.

    ``obstacle_ssvs``: SSV-like objects (``kind``, ``points_m``, ``radius_m``), a
    :class:`lola.geometry.ssv.PackedSSVs` (faster: no per-SSV Python work) or the
    environment model E itself (:class:`lola.world.environment.EnvironmentModel`: its
    cached ``packed()`` SSVs, with the convex obstacles grouped).

    Convex obstacles: SSVs sharing a group id >= 0 (``convex_groups``, one int per SSV,
    or the ``group`` array of packed SSVs; -1 = on its own) are one convex obstacle and
    give one polygon: the hull of their ground polygons (exact for a convex body: the
    union of the projections of its parts is the projection of the body, which is convex),
    large if its highest SSV is, then shadowed and foot-enlarged once. For a box (12
    triangle SSVs, whose top face covers the footprint) this is the same invalid area as
    the paper's per-SSV polygons with 1 polygon instead of 12; for a convex obstacle only
    partly taller than the step-over height the shadow of the whole hull is a superset of
    the per-SSV shadows (conservative). SSVs with group -1 get the paper's per-SSV
    polygons (paper 6.1.2, footnote 2)."""
    args, (cx, cy, fyaw) = _invalid_area_args(
        stance_xy, stance_yaw_rad, swing_side, foot_yaw_rad, obstacle_ssvs, search_area,
        max_step_over_height_m, n_circle, foot_outline, convex_groups)
    return _invalid_area_result(_invalid_area_kernel(*args), cx, cy, fyaw)


def _invalid_area_args(stance_xy, stance_yaw_rad, swing_side, foot_yaw_rad, obstacle_ssvs,
                       search_area=None, max_step_over_height_m=MAX_STEP_OVER_HEIGHT_M,
                       n_circle=DEFAULT_N_CIRCLE, foot_outline=FOOT_OUTLINE_M,
                       convex_groups=None):
    """Checked arguments of :func:`_invalid_area_kernel` and (cx, cy, foot yaw)."""
    cx, cy = _xy(stance_xy, "stance_xy")
    yaw = _finite_angle(stance_yaw_rad, "stance_yaw_rad")
    fyaw = _finite_angle(foot_yaw_rad, "foot_yaw_rad")
    if swing_side not in ("left", "right"):
        raise ValueError(f"swing_side must be 'left' or 'right', got {swing_side!r}")
    n = _check_n_circle(n_circle)
    h = float(max_step_over_height_m)
    if not math.isfinite(h):
        raise ValueError(f"max_step_over_height_m must be finite, got {h}")
    foot = (_FOOT_DEFAULT if foot_outline is FOOT_OUTLINE_M
            else _foot_array(foot_outline))
    search_in = (_EMPTY_SEARCH if search_area is None
                 else _as_vertices(search_area, "search_area"))
    P, radii, group = _pack_ssvs(obstacle_ssvs, convex_groups)
    return ((_REACH_LOCAL, cx, cy, yaw, swing_side == "right", search_in,
             DEFAULT_SEARCH_MARGIN_M, P, radii, group, h, n, foot, fyaw), (cx, cy, fyaw))


def _log_unshadowed(out, cx, cy) -> None:
    """Log every large obstacle whose shadow was left out (the stance foot is inside its
    ground polygon), from the outputs of :func:`_invalid_area_kernel`."""
    V, raw, ints = out[2], out[5], out[6]
    Pn = V.shape[0]
    K = raw.shape[0]
    status = ints[Pn + 2 * K: Pn + 3 * K]
    if K and status.any():
        for k in np.flatnonzero(status).tolist():
            logger.warning(
                "stance foot (%.3f, %.3f) is inside the ground polygon of large obstacle "
                "SSV %d; its shadow is left out (only the obstacle itself is invalid)",
                cx, cy, int(ints[Pn + K + k]))


def _invalid_area_result(out, cx, cy, fyaw, reachable_Ab=None, log=True) -> InvalidArea:
    """The InvalidArea of the outputs of :func:`_invalid_area_kernel` (``log``: log the
    large obstacles whose shadow was left out, see :func:`_log_unshadowed`)."""
    if log:
        _log_unshadowed(out, cx, cy)
    reach_v, search_v, V, A, b, raw, ints, n_kin = out
    Pn = V.shape[0]
    K = raw.shape[0]
    il = ints.tolist()
    raw_n = il[Pn: Pn + K]
    idx = tuple(il[Pn + K: Pn + 2 * K])
    return InvalidArea(
        search_area_vertices=search_v,
        reachable_vertices=reach_v,
        invalid_V=V,
        invalid_A=A,
        invalid_b=b,
        invalid_n=ints[:Pn],
        n_kinematic=int(n_kin),
        obstacle_vertices=tuple([raw[k, : raw_n[k]] for k in range(K)]),
        obstacle_indices=idx,
        obstacle_is_large=tuple([x == 1 for x in il[Pn + 3 * K: Pn + 4 * K]]),
        foot_yaw_rad=fyaw,
        obstacle_n_ssvs=tuple(il[Pn + 4 * K:]),
        _reachable_Ab=reachable_Ab,
    )
