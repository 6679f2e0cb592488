"""Numba kernels of Algorithm 1 (:mod:`lola.geometry.safe_regions`) over all seeds: the
region search with its refinement, the seed grid, and the closest point in packed
regions."""

from __future__ import annotations

import math

from numba import njit
import numpy as np

from lola.geometry.polygon import (
    closest_on_segment_2d,
)
from lola.geometry.region_growth import (
    SEPARATION_TOL_M,
    add_region_lines,
    extend_line_extent,
    point_in_regions,
    point_is_valid,
    polygons_separated,
    row_interval,
    sync_order_lines,
    try_seed,
)


# One kernel: Algorithm 1's loop carries the region store and the refinement's line sets
# (a dozen arrays and their counters), which helpers would all take and return on every call.
@njit(cache=True, nogil=True)
def _find_regions_kernel(
    seeds, first_tol, sV, sA, sb, oV, oA, ob, on, refine, refine_offset, min_area, cap
):
    """Algorithm 1 over ``seeds`` (row 0 checked with tolerance ``first_tol``), then the
    refinement seeds. Returns the packed regions (V, A, b, n), their (area, cx, cy, bounding
    box) and the number of seeds grown, or -1 for it if more than ``cap`` regions were
    needed (then call again with a larger ``cap``: the store is never reallocated inside the
    loops, because an array variable reassigned in a numba loop costs reference counting
    in every iteration, measured 70 ns per iteration for four arrays)."""
    ns = sV.shape[0]
    P = on.shape[0]
    # invalid polygons that meet the search area's interior
    active0 = np.zeros(P, dtype=np.bool_)
    for k in range(P):
        active0[k] = not polygons_separated(oV[k], on[k], sV, ns, SEPARATION_TOL_M)
    nmax = ns + P + 2
    RV = np.zeros((cap, nmax, 2))
    RA = np.zeros((cap, nmax, 2))
    Rb = np.zeros((cap, nmax))
    Rn = np.zeros(cap, dtype=np.int64)
    RS = np.zeros((cap, 7))
    R = 0
    buf = np.empty((2 * nmax + 8, 2))
    tmp = np.empty((2 * nmax + 8, 2))
    clean = np.empty((2 * nmax + 8, 2))
    n_grown = 0

    cut = np.empty(P, dtype=np.int64)
    # Lines for the refinement (deduplicated, either orientation): search-area edges and
    # edges of active invalid polygons; line_of[k, e] = line of edge e of polygon k.
    n_lines = ns
    for k in range(P):
        if active0[k]:
            n_lines += on[k]
    LA = np.empty((n_lines, 2))
    Lb = np.empty(n_lines)
    line_of = np.full((P, oA.shape[1]), -1, dtype=np.int64)
    # extent of a line: the two extreme end points E[l] = (x_lo, y_lo, x_hi, y_hi) along
    # its direction (-a1, a0) (t_lo, t_hi) of the segments on which it can bound the
    # uncovered valid area: its edges (search area, invalid polygons) and the edges of the
    # found regions on it (see the refinement below)
    t_lo = np.full(n_lines, np.inf)
    t_hi = np.full(n_lines, -np.inf)
    E = np.zeros((n_lines, 4))
    q = 0
    for i in range(ns):
        LA[q, 0] = sA[i, 0]
        LA[q, 1] = sA[i, 1]
        Lb[q] = sb[i]
        j = i + 1 if i + 1 < ns else 0
        extend_line_extent(q, sV[i, 0], sV[i, 1], LA, t_lo, t_hi, E)
        extend_line_extent(q, sV[j, 0], sV[j, 1], LA, t_lo, t_hi, E)
        q += 1
    for k in range(P):
        if active0[k]:
            for i in range(on[k]):
                a0 = oA[k, i, 0]
                a1 = oA[k, i, 1]
                c = ob[k, i]
                line_of[k, i] = q
                for r in range(q):
                    if (abs(LA[r, 0] - a0) < 1e-12 and abs(LA[r, 1] - a1) < 1e-12
                            and abs(Lb[r] - c) < 1e-12) or (
                            abs(LA[r, 0] + a0) < 1e-12 and abs(LA[r, 1] + a1) < 1e-12
                            and abs(Lb[r] + c) < 1e-12):
                        line_of[k, i] = r
                        break
                if line_of[k, i] == q:
                    LA[q, 0] = a0
                    LA[q, 1] = a1
                    Lb[q] = c
                    q += 1
                li = line_of[k, i]
                j = i + 1 if i + 1 < on[k] else 0
                extend_line_extent(li, oV[k, i, 0], oV[k, i, 1], LA, t_lo, t_hi, E)
                extend_line_extent(li, oV[k, j, 0], oV[k, j, 1], LA, t_lo, t_hi, E)
    n_lines = q
    # The refinement only needs the lines that can bound the uncovered valid area: the
    # search-area lines, lines of edges not strictly inside another invalid polygon (a
    # superset of the valid area's boundary) and lines cut by a found region (added as the
    # regions appear). in_set / order: membership and enumeration order of that set (a
    # line appears again each time a new region grows its extent). Size: each line once,
    # plus at most one line per invalid polygon (``cut``) for each of at most cap regions.
    in_set = np.zeros(n_lines, dtype=np.bool_)
    order = np.empty(n_lines + cap * P, dtype=np.int64)
    n_set = 0
    for i in range(ns):
        in_set[i] = True
        order[n_set] = i
        n_set += 1
    for k in range(P):
        if not active0[k]:
            continue
        m = on[k]
        for e in range(m):
            li = line_of[k, e]
            if in_set[li]:
                continue
            f = e + 1 if e + 1 < m else 0
            hidden = False
            for k2 in range(P):
                if k2 == k:
                    continue
                strictly = True
                for i in range(on[k2]):
                    r0 = oA[k2, i, 0] * oV[k, e, 0] + oA[k2, i, 1] * oV[k, e, 1] - ob[k2, i]
                    r1 = oA[k2, i, 0] * oV[k, f, 0] + oA[k2, i, 1] * oV[k, f, 1] - ob[k2, i]
                    if r0 > -1e-12 or r1 > -1e-12:
                        strictly = False
                        break
                if strictly:
                    hidden = True
                    break
            if not hidden:
                in_set[li] = True
                order[n_set] = li
                n_set += 1

    # 1) the seed grid, first seed first. The grid seeds come row by row (equal y); per
    # row and region a conservative x-interval certainly inside (RI[r, 0:2]) and the
    # complement of one certainly outside (RI[r, 2:4]) decide "inside a found region" for
    # most seeds, the exact test of point_in_regions for the others (same result).
    RI = np.empty((cap, 4))
    row_y = np.nan
    x_span_lo = np.min(seeds[:, 0]) if seeds.shape[0] else 0.0
    x_span_hi = np.max(seeds[:, 0]) if seeds.shape[0] else 0.0
    n_row = 0  # regions whose row intervals are up to date
    for s in range(seeds.shape[0]):
        px = seeds[s, 0]
        py = seeds[s, 1]
        if s == 0 and first_tol > 0.0:  # the user's first seed, not on the grid
            covered = point_in_regions(px, py, RA, Rb, Rn, RS, R)
        else:
            if py != row_y:
                row_y = py
                n_row = 0
            for r in range(n_row, R):
                row_interval(RA, Rb, Rn, RS, r, py, x_span_lo, x_span_hi, RI)
            n_row = R
            covered = False
            for r in range(R):
                if px < RI[r, 2] or px > RI[r, 3]:
                    continue
                if RI[r, 0] <= px <= RI[r, 1]:
                    covered = True
                    break
                inside = True
                for i in range(Rn[r]):
                    if RA[r, i, 0] * px + RA[r, i, 1] * py - Rb[r, i] > 0.0:
                        inside = False
                        break
                if inside:
                    covered = True
                    break
        if covered:
            continue
        if not point_is_valid(px, py, sA, sb, ns, oA, ob, on, first_tol if s == 0 else 0.0):
            continue
        if R == cap:
            return RV[:R], RA[:R], Rb[:R], Rn[:R], RS[:R], -1
        R0 = R
        R, grown = try_seed(px, py, 0.0, sV, sA, sb, oV, oA, ob, on,
                             active0, min_area, RV, RA, Rb, Rn, RS, R, buf, tmp, clean, cut)
        n_grown += grown
        if R > R0:
            n_set = add_region_lines(cut, line_of, RV, Rn, R - 1, LA, Lb, t_lo, t_hi, E,
                                      in_set, order, n_set)
    if not refine:
        return RV[:R], RA[:R], Rb[:R], Rn[:R], RS[:R], n_grown
    # 2) refinement seeds around the intersections of pairs of lines of the set (pairs
    # (i, j), i < j, by increasing j: lines appended by new regions are paired too). A
    # corner of the uncovered valid area U is where two pieces of its boundary meet; a
    # piece lies on the valid area's boundary (an edge of the search area or an invalid
    # polygon) or on a found region's boundary (an edge of the region, on a search-area
    # line or a cut line). So only the intersections within both lines' extents (the
    # hull of those segments on each) can be corners of U: each line must separate (or
    # touch) the other's extent end points (tested before the intersection).
    bx_lo = np.min(sV[:, 0]) - 1e-9
    bx_hi = np.max(sV[:, 0]) + 1e-9
    by_lo = np.min(sV[:, 1]) - 1e-9
    by_hi = np.max(sV[:, 1]) + 1e-9
    # buffers of the candidate tests (see below): regions, search-area and obstacle edges
    # near an intersection v
    near_e = np.empty(cap * RA.shape[1] + 1, dtype=np.int64)
    near_r = np.empty(cap + 1, dtype=np.int64)
    near_r0 = np.empty(cap + 2, dtype=np.int64)
    near_s = np.empty(ns, dtype=np.int64)
    s_norm = np.empty(ns)
    for i in range(ns):
        s_norm[i] = math.sqrt(sA[i, 0] * sA[i, 0] + sA[i, 1] * sA[i, 1])
    near_o = np.empty(P + 1, dtype=np.int64)
    near_o0 = np.empty(P + 2, dtype=np.int64)
    near_oe = np.empty(P * oA.shape[1] + 1, dtype=np.int64)
    o_norm = np.empty((P, oA.shape[1]))
    for k in range(P):
        for i in range(on[k]):
            o_norm[k, i] = math.sqrt(oA[k, i, 0] * oA[k, i, 0] + oA[k, i, 1] * oA[k, i, 1])
    # the lines of the set in their order, contiguous (OL[p] = (a0, a1, b, E0, E1, E2, E3)
    # of order[p]), for the branch-free pair filter below
    OL = np.zeros((order.shape[0], 7))
    sync_order_lines(OL, 0, order, n_set, LA, Lb, E)
    keep = np.empty(order.shape[0], dtype=np.int64)
    jj = 1
    while jj < n_set:
        lj = order[jj]
        c0 = LA[lj, 0]
        c1 = LA[lj, 1]
        cb = Lb[lj]
        ej0 = E[lj, 0]
        ej1 = E[lj, 1]
        ej2 = E[lj, 2]
        ej3 = E[lj, 3]
        start = 0
        while start < jj:
            # the pairs (ii, jj) whose intersection can be a corner of the uncovered valid
            # area: not parallel, each line crossed (or touched) by the other within its
            # extent
            nk = 0
            for ii in range(start, jj):
                a0 = OL[ii, 0]
                a1 = OL[ii, 1]
                det = a0 * c1 - a1 * c0
                s_lo = a0 * ej0 + a1 * ej1 - OL[ii, 2]
                s_hi = a0 * ej2 + a1 * ej3 - OL[ii, 2]
                miss_j = ((s_lo > 1e-9) & (s_hi > 1e-9)) | ((s_lo < -1e-9) & (s_hi < -1e-9))
                s_lo = c0 * OL[ii, 3] + c1 * OL[ii, 4] - cb
                s_hi = c0 * OL[ii, 5] + c1 * OL[ii, 6] - cb
                miss_i = ((s_lo > 1e-9) & (s_hi > 1e-9)) | ((s_lo < -1e-9) & (s_hi < -1e-9))
                ok = (abs(det) >= 1e-9) & (not miss_j) & (not miss_i)
                keep[nk] = ii
                nk += np.int64(ok)
            restart = -1
            for t in range(nk):
                ii = keep[t]
                li = order[ii]
                a0 = LA[li, 0]
                a1 = LA[li, 1]
                inv = 1.0 / (a0 * c1 - a1 * c0)
                n_before = n_set
                R_before = R
                vx = (Lb[li] * c1 - a1 * Lb[lj]) * inv
                vy = (a0 * Lb[lj] - Lb[li] * c0) * inv
                if vx < bx_lo or vx > bx_hi or vy < by_lo or vy > by_hi:
                    continue  # outside the search area's bounding box
                outside = False
                for r in range(ns):
                    if sA[r, 0] * vx + sA[r, 1] * vy - sb[r] > 1e-9:
                        outside = True  # outside the search area (then not valid either)
                        break
                if outside:
                    continue
                # The four candidates p = v + offset * u (|u| = 1) differ from v by at most
                # offset |a| in every residual a . x - b. So an edge whose residual at v is
                # below -2 offset |a| holds at every p, one above +2 offset |a| fails at every
                # p, and only the edges in between (lines through v, up to round-off) decide:
                # one pass over regions, search area and obstacles at v collects those, and
                # each candidate is tested on them with the same expressions as point_in_regions /
                # point_is_valid (same result). v deep inside a region: all four are covered.
                d2 = 2.0 * refine_offset
                deep = False
                n_near_r = 0
                n_near_e = 0
                for r in range(R):
                    if (vx < RS[r, 3] - d2 or vx > RS[r, 5] + d2 or vy < RS[r, 4] - d2
                            or vy > RS[r, 6] + d2):
                        continue  # no candidate can be inside, v not deep inside
                    e0 = n_near_e
                    possible = True
                    for i in range(Rn[r]):
                        res = RA[r, i, 0] * vx + RA[r, i, 1] * vy - Rb[r, i]
                        if res > d2:
                            possible = False
                            break
                        if res > -d2:
                            near_e[n_near_e] = i
                            n_near_e += 1
                    if not possible:
                        n_near_e = e0
                    elif n_near_e == e0:
                        deep = True
                        break
                    else:
                        near_r[n_near_r] = r
                        near_r0[n_near_r] = e0
                        n_near_r += 1
                        near_r0[n_near_r] = n_near_e
                if deep:
                    continue
                # a corner of a valid cell is a (closed) valid point
                if not point_is_valid(vx, vy, sA, sb, ns, oA, ob, on, 1e-9):
                    continue
                n_near_s = 0
                for i in range(ns):
                    if sA[i, 0] * vx + sA[i, 1] * vy - sb[i] > -d2 * s_norm[i]:
                        near_s[n_near_s] = i
                        n_near_s += 1
                n_near_o = 0
                n_near_oe = 0
                all_invalid = False
                for k in range(P):
                    e0 = n_near_oe
                    possible = True
                    for i in range(on[k]):
                        res = oA[k, i, 0] * vx + oA[k, i, 1] * vy - ob[k, i]
                        if res > d2 * o_norm[k, i]:
                            possible = False
                            break
                        if res > -d2 * o_norm[k, i]:
                            near_oe[n_near_oe] = i
                            n_near_oe += 1
                    if not possible:
                        n_near_oe = e0
                    elif n_near_oe == e0:
                        all_invalid = True
                        break
                    else:
                        near_o[n_near_o] = k
                        near_o0[n_near_o] = e0
                        n_near_o += 1
                        near_o0[n_near_o] = n_near_oe
                if all_invalid:
                    continue
                grown_here = False
                for quad in range(4):
                    s1 = 1.0 if (quad & 1) == 0 else -1.0
                    s2 = 1.0 if (quad & 2) == 0 else -1.0
                    # quadrant bisector: sum of the signed unit line directions
                    bx = s1 * -a1 + s2 * -c1
                    by = s1 * a0 + s2 * c0
                    L = math.sqrt(bx * bx + by * by)
                    px = vx + refine_offset * bx / L
                    py = vy + refine_offset * by / L
                    if grown_here:  # a region found at this v: the full tests
                        if point_in_regions(px, py, RA, Rb, Rn, RS, R):
                            continue
                        if not point_is_valid(px, py, sA, sb, ns, oA, ob, on, 0.0):
                            continue
                    else:
                        covered = False
                        for t in range(n_near_r):
                            r = near_r[t]
                            inside = True
                            for q in range(near_r0[t], near_r0[t + 1]):
                                i = near_e[q]
                                if RA[r, i, 0] * px + RA[r, i, 1] * py - Rb[r, i] > 0.0:
                                    inside = False
                                    break
                            if inside:
                                covered = True
                                break
                        if covered:
                            continue
                        ok = True
                        for q in range(n_near_s):
                            i = near_s[q]
                            if sA[i, 0] * px + sA[i, 1] * py - sb[i] > 0.0:
                                ok = False
                                break
                        if not ok:
                            continue
                        for t in range(n_near_o):
                            k = near_o[t]
                            inside = True
                            for q in range(near_o0[t], near_o0[t + 1]):
                                i = near_oe[q]
                                if oA[k, i, 0] * px + oA[k, i, 1] * py - ob[k, i] >= 0.0:
                                    inside = False
                                    break
                            if inside:
                                ok = False
                                break
                        if not ok:
                            continue
                    if R == cap:
                        return RV[:R], RA[:R], Rb[:R], Rn[:R], RS[:R], -1
                    R0 = R
                    R, grown = try_seed(px, py, 0.0, sV, sA, sb, oV, oA, ob, on, active0,
                                         min_area, RV, RA, Rb, Rn, RS, R, buf, tmp, clean, cut)
                    n_grown += grown
                    if R > R0:
                        grown_here = True
                        n_set = add_region_lines(cut, line_of, RV, Rn, R - 1, LA, Lb,
                                                  t_lo, t_hi, E, in_set, order, n_set)
                if R > R_before and n_set > n_before:
                    # new region lines: some extents grew, which changes the filter for the
                    # pairs still to come
                    sync_order_lines(OL, 0, order, n_set, LA, Lb, E)
                    restart = ii + 1
                    break
            if restart < 0:
                break
            start = restart
        jj += 1
    return RV[:R], RA[:R], Rb[:R], Rn[:R], RS[:R], n_grown


@njit(cache=True, nogil=True)
def _grid_seeds(first, has_first, lo_x, lo_y, hi_x, hi_y, h, sA, sb):
    """First seed (if any) followed by the grid points (spacing h, centred in the bounding
    box, half a spacing or more from its sides) inside the search area."""
    nx = max(1, int(math.ceil((hi_x - lo_x) / h - 1e-9)))
    ny = max(1, int(math.ceil((hi_y - lo_y) / h - 1e-9)))
    ox = lo_x + 0.5 * ((hi_x - lo_x) - (nx - 1) * h)
    oy = lo_y + 0.5 * ((hi_y - lo_y) - (ny - 1) * h)
    out = np.empty((nx * ny + 1, 2))
    m = 0
    if has_first:
        out[0, 0] = first[0]
        out[0, 1] = first[1]
        m = 1
    ns = sb.shape[0]
    for j in range(ny):
        y = oy + j * h
        for i in range(nx):
            x = ox + i * h
            inside = True
            for r in range(ns):
                if sA[r, 0] * x + sA[r, 1] * y > sb[r]:
                    inside = False
                    break
            if inside:
                out[m, 0] = x
                out[m, 1] = y
                m += 1
    return out[:m]


@njit(cache=True, nogil=True)
def _closest_in_packed(data, counts, px, py):
    """Closest point to p in the union of the packed convex regions.
    ``data[r, i] = (vx, vy, ax, ay, b)``. Returns (qx, qy, region index)."""
    best = np.inf
    bi = -1
    bqx = px
    bqy = py
    for r in range(counts.shape[0]):
        n = counts[r]
        worst = -np.inf
        for i in range(n):
            res = data[r, i, 2] * px + data[r, i, 3] * py - data[r, i, 4]
            if res > worst:
                worst = res
        if worst <= 0.0:
            return px, py, r
        # the largest violation is a lower bound of the distance to the region
        if worst * worst >= best:
            continue
        for i in range(n):
            # from outside, the closest point lies on an edge that p violates
            if data[r, i, 2] * px + data[r, i, 3] * py - data[r, i, 4] <= 0.0:
                continue
            j = i + 1 if i + 1 < n else 0
            qx, qy, d2, _ = closest_on_segment_2d(
                px, py, data[r, i, 0], data[r, i, 1], data[r, j, 0], data[r, j, 1]
            )
            if d2 < best:
                best = d2
                bqx = qx
                bqy = qy
                bi = r
    return bqx, bqy, bi


@njit(cache=True, nogil=True)
def closest_into(data, counts, px, py, out):
    """:func:`_closest_in_packed` writing the point into ``out`` (2,); returns the region
    index, or -2 (``out`` untouched) if p has a NaN/inf."""
    if not (math.isfinite(px) and math.isfinite(py)):
        return -2
    qx, qy, r = _closest_in_packed(data, counts, px, py)
    out[0] = qx
    out[1] = qy
    return r


@njit(cache=True, nogil=True)
def first_nonfinite(V, A, b, n):
    """Index of the first packed polygon with a NaN/inf in its used rows, -2 if a vertex
    count is outside [3, V.shape[1]], else -1."""
    for k in range(n.shape[0]):
        if n[k] < 3 or n[k] > V.shape[1]:
            return -2
    for k in range(n.shape[0]):
        for i in range(n[k]):
            if not (math.isfinite(V[k, i, 0]) and math.isfinite(V[k, i, 1])
                    and math.isfinite(A[k, i, 0]) and math.isfinite(A[k, i, 1])
                    and math.isfinite(b[k, i])):
                return k
    return -1


@njit(cache=True, nogil=True)
def regions_all(first, has_first, sV, sA, sb, oV, oA, ob, on, h, refine, refine_offset,
                 min_area, first_tol, max_seeds):
    """Everything of :func:`find_convex_regions` after the input checks, in one kernel.
    Returns (data (R, N, 5) = per region and edge (vx, vy, ax, ay, b), counts (R,),
    props (R, 3) = (area, cx, cy), status, n_grid): status 0 ok, 1 the first seed is not
    valid (it was left out), 2 too many grid seeds (nothing computed)."""
    lo_x = np.min(sV[:, 0])
    lo_y = np.min(sV[:, 1])
    hi_x = np.max(sV[:, 0])
    hi_y = np.max(sV[:, 1])
    n_grid = int(math.ceil((hi_x - lo_x) / h)) * int(math.ceil((hi_y - lo_y) / h))
    if n_grid > max_seeds:
        return (np.zeros((0, 3, 5)), np.zeros(0, dtype=np.int64), np.zeros((0, 3)), 2,
                n_grid)
    first_ok = True
    if has_first:
        first_ok = point_is_valid(first[0], first[1], sA, sb, sA.shape[0], oA, ob, on, first_tol)
    seeds = _grid_seeds(first, has_first and first_ok, lo_x, lo_y, hi_x, hi_y, h, sA, sb)
    cap = 32
    while True:
        RV, RA, Rb, Rn, RS, n_grown = _find_regions_kernel(
            seeds, first_tol if (has_first and first_ok) else 0.0, sV, sA, sb, oV, oA, ob,
            on, refine, refine_offset, min_area, cap)
        if n_grown >= 0:
            break
        cap *= 4
    R = Rn.shape[0]
    N = RV.shape[1]
    data = np.empty((R, N, 5))
    for r in range(R):
        for i in range(N):
            data[r, i, 0] = RV[r, i, 0]
            data[r, i, 1] = RV[r, i, 1]
            data[r, i, 2] = RA[r, i, 0]
            data[r, i, 3] = RA[r, i, 1]
            data[r, i, 4] = Rb[r, i]
    return data, Rn.copy(), np.ascontiguousarray(RS[:, :3]), 0 if first_ok else 1, n_grid
