"""Numba kernels of Algorithm 1 (:mod:`lola.geometry.safe_regions`) for one region: the
validity of a point, the separation of two polygons, growing a convex region from a seed,
and the refinement's line extents and row intervals."""

from __future__ import annotations

import math

from numba import njit
import numpy as np

from lola.geometry.polygon import (
    area_centroid,
    bounding_box_extent,
    clip_halfplane,
    closest_on_segment_2d,
)

#: Overlap depth [m] under which an invalid polygon counts as separated from a region.
SEPARATION_TOL_M = 1e-12


@njit(cache=True, nogil=True)
def point_is_valid(px, py, sA, sb, ns, oA, ob, on, tol):
    """True if p is in the closed search area and in no invalid polygon's interior
    (interior shrunk by ``tol``; the search area grown by ``tol``)."""
    for i in range(ns):
        if sA[i, 0] * px + sA[i, 1] * py - sb[i] > tol:
            return False
    for k in range(on.shape[0]):
        inside = True
        for i in range(on[k]):
            if oA[k, i, 0] * px + oA[k, i, 1] * py - ob[k, i] >= -tol:
                inside = False
                break
        if inside:
            return False
    return True


@njit(cache=True, nogil=True)
def polygons_separated(V, n, W, m, tol):
    """True if the convex polygons V[:n] and W[:m] (both CCW) have disjoint interiors up to
    an overlap depth ``tol`` (separating-axis test over the edge normals of both)."""
    for pass_ in range(2):
        if pass_ == 0:
            P, np_, Q, nq = V, n, W, m
        else:
            P, np_, Q, nq = W, m, V, n
        for i in range(np_):
            j = i + 1 if i + 1 < np_ else 0
            ex = P[j, 0] - P[i, 0]
            ey = P[j, 1] - P[i, 1]
            L = math.sqrt(ex * ex + ey * ey)
            if L < 1e-12:
                continue
            nx = ey / L
            ny = -ex / L
            c = nx * P[i, 0] + ny * P[i, 1]
            lo = np.inf
            for k in range(nq):
                d = nx * Q[k, 0] + ny * Q[k, 1] - c
                if d < lo:
                    lo = d
            if lo >= -tol:
                return True
    return False


@njit(cache=True, nogil=True)
def _clean_convex(src, n, dst):
    """Copy the convex CCW polygon src[:n] to dst without (near-)duplicate and collinear
    vertices (same relative tolerance as ConvexPolygon). Returns the vertex count."""
    if n < 3:
        return 0
    ext = bounding_box_extent(src, n)
    eps = 1e-12 * ext * ext
    m = n
    for i in range(n):
        dst[i, 0] = src[i, 0]
        dst[i, 1] = src[i, 1]
    changed = True
    while changed and m >= 3:
        changed = False
        i = 0
        while i < m and m >= 3:
            a = i - 1 if i > 0 else m - 1
            c = i + 1 if i + 1 < m else 0
            cr = (dst[i, 0] - dst[a, 0]) * (dst[c, 1] - dst[a, 1]) - (dst[i, 1] - dst[a, 1]) * (
                dst[c, 0] - dst[a, 0]
            )
            if cr <= eps:
                for k in range(i, m - 1):
                    dst[k, 0] = dst[k + 1, 0]
                    dst[k, 1] = dst[k + 1, 1]
                m -= 1
                changed = True
            else:
                i += 1
    if m < 3:
        return 0
    return m


@njit(cache=True, nogil=True)
def _edges_Ab(v, n, A, b):
    for i in range(n):
        j = i + 1 if i + 1 < n else 0
        ex = v[j, 0] - v[i, 0]
        ey = v[j, 1] - v[i, 1]
        L = math.sqrt(ex * ex + ey * ey)
        A[i, 0] = ey / L
        A[i, 1] = -ex / L
        b[i] = A[i, 0] * v[i, 0] + A[i, 1] * v[i, 1]


@njit(cache=True, nogil=True)
def _grow_region(sx, sy, sV, ns, oV, oA, ob, on, active0, buf, tmp, cut):
    """Algorithm 1, lines 6-12, for one seed: grow the convex valid region around (sx, sy)
    inside the search area sV[:ns]. Writes the (uncleaned) region into ``buf`` and the
    index of the edge whose line was added for polygon k into ``cut[k]`` (-1: none).
    Returns the region's vertex count (0 if degenerate)."""
    for k in range(on.shape[0]):
        cut[k] = -1
    n = ns
    for i in range(ns):
        buf[i, 0] = sV[i, 0]
        buf[i, 1] = sV[i, 1]
    P = on.shape[0]
    active = active0.copy()
    n_active = 0
    for k in range(P):
        if active[k]:
            n_active += 1
    # closest boundary point (edge segment) of every active invalid polygon: the seed is
    # fixed, so it is computed once and the loop takes the polygons by increasing distance
    pd2 = np.empty(P)
    pe = np.empty(P, dtype=np.int64)
    pt = np.empty(P)
    for k in range(P):
        if not active[k]:
            continue
        m = on[k]
        best = np.inf
        for i in range(m):
            j = i + 1 if i + 1 < m else 0
            _, _, d2, t = closest_on_segment_2d(
                sx, sy, oV[k, i, 0], oV[k, i, 1], oV[k, j, 0], oV[k, j, 1]
            )
            if d2 < best:
                best = d2
                pe[k] = i
                pt[k] = t
        pd2[k] = best
    n_lines = 0
    while n_active > 0:
        # closest boundary of the active invalid polygons
        best = np.inf
        bk = -1
        for k in range(P):
            if active[k] and pd2[k] < best:
                best = pd2[k]
                bk = k
        be = pe[bk]
        bt = pt[bk]
        # lazy deactivation (same result as testing all after each cut): the closest
        # active polygon must still meet the region, else it is inactive
        if n_lines > 0 and polygons_separated(oV[bk], on[bk], buf, n, SEPARATION_TOL_M):
            active[bk] = False
            n_active -= 1
            continue
        m = on[bk]
        e = be
        res = oA[bk, e, 0] * sx + oA[bk, e, 1] * sy - ob[bk, e]
        # closest point at a vertex: of the two adjacent edges take the more violated one
        if bt <= 0.0 or bt >= 1.0:
            e2 = (e - 1 + m) % m if bt <= 0.0 else (e + 1) % m
            res2 = oA[bk, e2, 0] * sx + oA[bk, e2, 1] * sy - ob[bk, e2]
            if res2 > res:
                e = e2
                res = res2
        if res < 0.0:  # round-off (seed on the boundary): most violated edge
            for i in range(m):
                r = oA[bk, i, 0] * sx + oA[bk, i, 1] * sy - ob[bk, i]
                if r > res:
                    res = r
                    e = i
        # region side of the edge line: oA . x >= ob  <=>  -oA . x <= -ob
        n = clip_halfplane(buf, n, -oA[bk, e, 0], -oA[bk, e, 1], -ob[bk, e], tmp)
        for i in range(n):
            buf[i, 0] = tmp[i, 0]
            buf[i, 1] = tmp[i, 1]
        active[bk] = False
        n_active -= 1
        n_lines += 1
        cut[bk] = e
        if n < 3:
            return 0
        # cheap part of "remove all inactive boundaries": polygons beyond the new line
        la0 = -oA[bk, e, 0]
        la1 = -oA[bk, e, 1]
        lb0 = -ob[bk, e]
        for k in range(P):
            if active[k]:
                beyond = True
                for i in range(on[k]):
                    if la0 * oV[k, i, 0] + la1 * oV[k, i, 1] - lb0 < -SEPARATION_TOL_M:
                        beyond = False
                        break
                if beyond:
                    active[k] = False
                    n_active -= 1
    return n


@njit(cache=True, nogil=True)
def point_in_regions(px, py, RA, Rb, Rn, RS, R):
    """True if p is inside (or on) some region (``RS[r, 3:7]``: the region's bounding box
    (x_lo, y_lo, x_hi, y_hi), a quick reject 1e-9 m wide of round-off)."""
    for r in range(R):
        if (px < RS[r, 3] - 1e-9 or px > RS[r, 5] + 1e-9 or py < RS[r, 4] - 1e-9
                or py > RS[r, 6] + 1e-9):
            continue
        inside = True
        for i in range(Rn[r]):
            if RA[r, i, 0] * px + RA[r, i, 1] * py - Rb[r, i] > 0.0:
                inside = False
                break
        if inside:
            return True
    return False


@njit(cache=True, nogil=True)
def extend_line_extent(li, x, y, LA, t_lo, t_hi, E):
    """Grow the extent of line li (see the refinement) to contain the point (x, y) on it;
    True if it grew."""
    t = -LA[li, 1] * x + LA[li, 0] * y
    grew = False
    if t < t_lo[li]:
        t_lo[li] = t
        E[li, 0] = x
        E[li, 1] = y
        grew = True
    if t > t_hi[li]:
        t_hi[li] = t
        E[li, 2] = x
        E[li, 3] = y
        grew = True
    return grew


@njit(cache=True, nogil=True)
def add_region_lines(cut, line_of, RV, Rn, r, LA, Lb, t_lo, t_hi, E, in_set, order, n_set):
    """After region r was found: the lines it was cut by (``cut``) bound it on the
    segments of its edges that lie on them; grow each such line's extent by that segment
    and append the line to the refinement set (again, if it was in it already with a
    smaller extent: its pairs are then taken anew). Returns the new set size."""
    n = Rn[r]
    for k in range(cut.shape[0]):
        if cut[k] < 0:
            continue
        li = line_of[k, cut[k]]
        if li < 0:
            continue
        grew = False
        for i in range(n):
            j = i + 1 if i + 1 < n else 0
            if (abs(LA[li, 0] * RV[r, i, 0] + LA[li, 1] * RV[r, i, 1] - Lb[li]) <= 1e-9
                    and abs(LA[li, 0] * RV[r, j, 0] + LA[li, 1] * RV[r, j, 1] - Lb[li])
                    <= 1e-9):
                g1 = extend_line_extent(li, RV[r, i, 0], RV[r, i, 1], LA, t_lo, t_hi, E)
                g2 = extend_line_extent(li, RV[r, j, 0], RV[r, j, 1], LA, t_lo, t_hi, E)
                grew = grew or g1 or g2
        if grew or not in_set[li]:
            in_set[li] = True
            order[n_set] = li
            n_set += 1
    return n_set


@njit(cache=True, nogil=True)
def try_seed(px, py, tol, sV, sA, sb, oV, oA, ob, on, active0, min_area,
              RV, RA, Rb, Rn, RS, R, buf, tmp, clean, cut):
    """Algorithm 1, lines 6-14, for one valid, uncovered seed: grow its region and store it
    at index R (``RS[R] = (area, cx, cy, x_lo, y_lo, x_hi, y_hi)``) unless degenerate. The
    region arrays must have room for index R. Returns (new R, grown?)."""
    ns = sV.shape[0]
    n = _grow_region(px, py, sV, ns, oV, oA, ob, on, active0, buf, tmp, cut)
    n = _clean_convex(buf, n, clean)
    if n < 3:
        return R, True
    area, cx, cy = area_centroid(clean[:n])
    if area < min_area:
        return R, True
    for i in range(n):
        RV[R, i, 0] = clean[i, 0]
        RV[R, i, 1] = clean[i, 1]
    _edges_Ab(clean, n, RA[R], Rb[R])
    Rn[R] = n
    RS[R, 0] = area
    RS[R, 1] = cx
    RS[R, 2] = cy
    RS[R, 3] = np.min(clean[:n, 0])
    RS[R, 4] = np.min(clean[:n, 1])
    RS[R, 5] = np.max(clean[:n, 0])
    RS[R, 6] = np.max(clean[:n, 1])
    return R + 1, True


@njit(cache=True, nogil=True)
def row_interval(RA, Rb, Rn, RS, r, y, x_lo, x_hi, RI):
    """Conservative x-intervals of region r, {RA[r, :n] x <= Rb[r, :n]}, on the line of
    height y, for x in [x_lo, x_hi]: every x in [RI[r, 0], RI[r, 1]] passes the exact test
    ``RA[r, i, 0] * x + RA[r, i, 1] * y - Rb[r, i] <= 0`` for all i, every x outside
    [RI[r, 2], RI[r, 3]] fails it for some i (RS[r, 3:7]: the region's bounding box).
    (Whole arrays and an index, not row views: a view made in a loop costs reference
    counting.)
    Margins: 1e-9 m + 1e-12 |x| on the edge bounds (|A[i, 0]| >= 1e-3, so the round-off
    of the bound and of the test stay below them), 1e-10 on the residuals of the nearly
    horizontal edges, which are evaluated at both ends of the row."""
    if y < RS[r, 4] - 1e-9 or y > RS[r, 6] + 1e-9:
        RI[r, 0] = np.inf
        RI[r, 1] = -np.inf
        RI[r, 2] = np.inf
        RI[r, 3] = -np.inf
        return
    in_lo = -np.inf
    in_hi = np.inf
    out_lo = -np.inf
    out_hi = np.inf
    for i in range(Rn[r]):
        a0 = RA[r, i, 0]
        if abs(a0) >= 1e-3:
            bound = (Rb[r, i] - RA[r, i, 1] * y) / a0
            m = 1e-9 + 1e-12 * abs(bound)
            if a0 > 0.0:
                in_hi = min(in_hi, bound - m)
                out_hi = min(out_hi, bound + m)
            else:
                in_lo = max(in_lo, bound + m)
                out_lo = max(out_lo, bound - m)
        else:
            r0 = a0 * x_lo + RA[r, i, 1] * y - Rb[r, i]
            r1 = a0 * x_hi + RA[r, i, 1] * y - Rb[r, i]
            if r0 > 1e-10 and r1 > 1e-10:  # fails on the whole row
                in_lo = np.inf
                out_lo = np.inf
                break
            if not (r0 < -1e-10 and r1 < -1e-10):  # undecided: exact tests on this row
                in_lo = np.inf
    RI[r, 0] = in_lo
    RI[r, 1] = in_hi
    RI[r, 2] = out_lo
    RI[r, 3] = out_hi


@njit(cache=True, nogil=True)
def sync_order_lines(OL, p0, order, n_set, LA, Lb, E):
    """Fill OL[p] = (a0, a1, b, E0, E1, E2, E3) for the lines order[p], p0 <= p < n_set
    (see the refinement of _find_regions_kernel). Returns n_set."""
    for p in range(p0, n_set):
        li = order[p]
        OL[p, 0] = LA[li, 0]
        OL[p, 1] = LA[li, 1]
        OL[p, 2] = Lb[li]
        OL[p, 3] = E[li, 0]
        OL[p, 4] = E[li, 1]
        OL[p, 5] = E[li, 2]
        OL[p, 6] = E[li, 3]
    return n_set
