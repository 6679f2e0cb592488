"""Safe regions: paper Algorithm 1 (6.2.3) and the closest point in a set of convex regions.

``find_convex_regions`` divides the valid area ``A_S = search_area - union(invalid)`` into
convex valid regions ``C_V`` (possibly overlapping). The invalid polygons exclude their
*interiors*: a region may touch an invalid polygon's boundary. All coordinates are in the
caller's ground-plane frame, in metres.

Algorithm (per seed ``p``, paper Fig. 12): start with the search area; repeat: take the
active invalid polygon whose boundary is closest to ``p``, add the supporting line of its
closest edge (oriented to keep ``p``) as an inequality, clip the region, and deactivate
every invalid polygon whose interior no longer meets the region; stop when none is active.
The closest edge of a convex polygon that does not contain ``p`` separates ``p`` from it
(at a vertex, of the two adjacent edges the one ``p`` violates most), so each added line
removes its polygon, and a region needs at most one line per invalid polygon.

Seeds: ``first_seed`` (the ideal foothold), then a grid of spacing ``seed_spacing`` over the
search area; a seed is skipped if invalid or already inside a found region ("remove C_Vk
from A_S"). Refinement (not in the paper, on by default): a region grown from ``p``
contains the whole cell of ``p`` in the arrangement of all edge lines (invalid polygons and
search area), so Algorithm 1 covers ``A_S`` exactly if every valid cell holds a seed.
Every bounded cell has a corner at the intersection of two lines, inside one of the four
quadrants the two lines form; after the grid, extra seeds are therefore tried at distance
``REFINE_OFFSET_M`` along the four quadrant bisectors of every line intersection inside the
search area (skipped when the intersection is invalid or deep inside a found region).
Valid area missed this way lies in cells thinner than ``REFINE_OFFSET_M`` (negligible).
Only intersections that can be corners of the uncovered valid area are tried: on a line
that bounds no region so far (an edge line, not a search-area or cut line) only those within
the extent of its edges. The
grid seeds make the regions big; the refinement closes slivers that the grid misses
(measured on 1000 random scenes of ``safe_foothold.random_scene``, raster 4 mm: plain
Algorithm 1 covers at worst 97.8 % of the valid area, 11 scenes below 99 %; with the
refinement no valid raster point was left uncovered).

Bad input and empty results (choices): NaN/inf or degenerate polygons, a non-positive or
too fine ``seed_spacing`` and NaN in ``first_seed`` raise ``ValueError``. A ``first_seed``
outside the search area or inside an invalid polygon (tolerance 1e-9 m) raises
``ValueError`` only if the valid area is not empty; if it is empty (or of zero area: only
seams and touching boundaries are left) the result is ``[]``. Regions thinner than
``MIN_REGION_AREA_M2`` (e.g. grown from a seed on a seam) are dropped.
``closest_point_in_regions([], x)`` raises ``ValueError`` (there is no valid point);
``lola.geometry.safe_foothold.find_safe_foothold`` returns ``None`` instead.

Speed: all loops are numba kernels over packed arrays (polygons as padded vertex / normal /
offset arrays). ``find_convex_regions_packed`` returns the precomputed
:class:`PackedRegions` directly (also accepts packed invalid polygons, e.g.
``InvalidArea.packed()``); lists returned by ``find_convex_regions`` are pre-registered in
the packing cache of ``closest_point_in_regions``. Inside the kernel the region store has a
fixed capacity (the kernel reruns with a larger one if it overflows), seeds of a grid row
are tested against per-row intervals of the regions, the line pairs of the refinement are
filtered branch-free, and the four refinement candidates of an intersection are tested
on the few edges through it: all with the same decisions as the plain point tests.
"""

from __future__ import annotations

import math
from typing import Sequence

import numba
import numpy as np
from numba import njit

from lola.geometry.polygon import (
    ConvexPolygon,
    _area_centroid,
    _clip_halfplane,
    _closest_on_segment,
    _extent,
)

__all__ = [
    "find_convex_regions",
    "find_convex_regions_packed",
    "closest_point_in_regions",
    "PackedRegions",
    "pack_polygons",
    "DEFAULT_SEED_SPACING_M",
    "REFINE_OFFSET_M",
]

#: Default seed grid spacing [m] (brief: 0.02 m).
DEFAULT_SEED_SPACING_M = 0.02
#: Distance of the refinement seeds from their line intersection [m].
REFINE_OFFSET_M = 1e-6
#: Regions with a smaller area are dropped [m^2].
MIN_REGION_AREA_M2 = 1e-12
#: Overlap depth [m] under which an invalid polygon counts as separated from a region.
_SEP_TOL_M = 1e-12
#: Tolerance [m] for accepting the user's first seed as valid.
_FIRST_SEED_TOL_M = 1e-9
#: Seed grids larger than this are refused (spacing too fine for the search area).
_MAX_GRID_SEEDS = 4_000_000


# ===================================================================== packing
def pack_polygons(polygons: Sequence[ConvexPolygon]):
    """Pack polygons into padded arrays ``(V, A, b, n)``: ``V`` (P, N, 2) vertices, ``A``
    (P, N, 2) unit outward normals, ``b`` (P, N) offsets, ``n`` (P,) int64 vertex counts."""
    P = len(polygons)
    N = max((p.n_edges for p in polygons), default=3)
    V = np.zeros((P, N, 2))
    A = np.zeros((P, N, 2))
    b = np.zeros((P, N))
    n = np.zeros(P, dtype=np.int64)
    for k, p in enumerate(polygons):
        m = p.n_edges
        V[k, :m] = p.vertices
        A[k, :m] = p.A
        b[k, :m] = p.b
        n[k] = m
    return V, A, b, n


def _check_polygon(p, name: str) -> ConvexPolygon:
    if isinstance(p, ConvexPolygon):
        return p
    try:
        return ConvexPolygon(p)
    except ValueError as err:
        raise ValueError(f"{name}: {err}") from None


def _check_point(x, name: str) -> np.ndarray:
    try:
        x = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} is not a numeric point") from None
    if x.shape != (2,):
        raise ValueError(f"{name} must have shape (2,), got {x.shape}")
    a, b = x.tolist()
    if not (math.isfinite(a) and math.isfinite(b)):
        raise ValueError(f"{name} contains NaN or inf: {x}")
    return x


# ===================================================================== kernels
@njit(cache=True, nogil=True)
def _valid(px, py, sA, sb, ns, oA, ob, on, tol):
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
def _separated(V, n, W, m, tol):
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
    ext = _extent(src, n)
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
            _, _, d2, t = _closest_on_segment(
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
        if n_lines > 0 and _separated(oV[bk], on[bk], buf, n, _SEP_TOL_M):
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
        n = _clip_halfplane(buf, n, -oA[bk, e, 0], -oA[bk, e, 1], -ob[bk, e], tmp)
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
                    if la0 * oV[k, i, 0] + la1 * oV[k, i, 1] - lb0 < -_SEP_TOL_M:
                        beyond = False
                        break
                if beyond:
                    active[k] = False
                    n_active -= 1
    return n


@njit(cache=True, nogil=True)
def _in_regions(px, py, RA, Rb, Rn, RS, R):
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
def _extend_extent(li, x, y, LA, t_lo, t_hi, E):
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
def _add_region_lines(cut, line_of, RV, Rn, r, LA, Lb, t_lo, t_hi, E, in_set, order, n_set):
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
                g1 = _extend_extent(li, RV[r, i, 0], RV[r, i, 1], LA, t_lo, t_hi, E)
                g2 = _extend_extent(li, RV[r, j, 0], RV[r, j, 1], LA, t_lo, t_hi, E)
                grew = grew or g1 or g2
        if grew or not in_set[li]:
            in_set[li] = True
            order[n_set] = li
            n_set += 1
    return n_set


@njit(cache=True, nogil=True)
def _try_seed(px, py, tol, sV, sA, sb, oV, oA, ob, on, active0, min_area,
              RV, RA, Rb, Rn, RS, R, buf, tmp, clean, cut):
    """Algorithm 1, lines 6-14, for one valid, uncovered seed: grow its region and store it
    at index R (``RS[R] = (area, cx, cy, x_lo, y_lo, x_hi, y_hi)``) unless degenerate. The
    region arrays must have room for index R. Returns (new R, grown?)."""
    ns = sV.shape[0]
    n = _grow_region(px, py, sV, ns, oV, oA, ob, on, active0, buf, tmp, cut)
    n = _clean_convex(buf, n, clean)
    if n < 3:
        return R, True
    area, cx, cy = _area_centroid(clean[:n])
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
def _row_interval(RA, Rb, Rn, RS, r, y, x_lo, x_hi, RI):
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
def _sync_order_lines(OL, p0, order, n_set, LA, Lb, E):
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
        active0[k] = not _separated(oV[k], on[k], sV, ns, _SEP_TOL_M)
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
        _extend_extent(q, sV[i, 0], sV[i, 1], LA, t_lo, t_hi, E)
        _extend_extent(q, sV[j, 0], sV[j, 1], LA, t_lo, t_hi, E)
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
                _extend_extent(li, oV[k, i, 0], oV[k, i, 1], LA, t_lo, t_hi, E)
                _extend_extent(li, oV[k, j, 0], oV[k, j, 1], LA, t_lo, t_hi, E)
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
    # most seeds, the exact test of _in_regions for the others (same result).
    RI = np.empty((cap, 4))
    row_y = np.nan
    x_span_lo = np.min(seeds[:, 0]) if seeds.shape[0] else 0.0
    x_span_hi = np.max(seeds[:, 0]) if seeds.shape[0] else 0.0
    n_row = 0  # regions whose row intervals are up to date
    for s in range(seeds.shape[0]):
        px = seeds[s, 0]
        py = seeds[s, 1]
        if s == 0 and first_tol > 0.0:  # the user's first seed, not on the grid
            covered = _in_regions(px, py, RA, Rb, Rn, RS, R)
        else:
            if py != row_y:
                row_y = py
                n_row = 0
            for r in range(n_row, R):
                _row_interval(RA, Rb, Rn, RS, r, py, x_span_lo, x_span_hi, RI)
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
        if not _valid(px, py, sA, sb, ns, oA, ob, on, first_tol if s == 0 else 0.0):
            continue
        if R == cap:
            return RV[:R], RA[:R], Rb[:R], Rn[:R], RS[:R], -1
        R0 = R
        R, grown = _try_seed(px, py, 0.0, sV, sA, sb, oV, oA, ob, on,
                             active0, min_area, RV, RA, Rb, Rn, RS, R, buf, tmp, clean, cut)
        n_grown += grown
        if R > R0:
            n_set = _add_region_lines(cut, line_of, RV, Rn, R - 1, LA, Lb, t_lo, t_hi, E,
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
    _sync_order_lines(OL, 0, order, n_set, LA, Lb, E)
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
                # each candidate is tested on them with the same expressions as _in_regions /
                # _valid (same result). v deep inside a region: all four are covered.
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
                if not _valid(vx, vy, sA, sb, ns, oA, ob, on, 1e-9):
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
                        if _in_regions(px, py, RA, Rb, Rn, RS, R):
                            continue
                        if not _valid(px, py, sA, sb, ns, oA, ob, on, 0.0):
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
                    R, grown = _try_seed(px, py, 0.0, sV, sA, sb, oV, oA, ob, on, active0,
                                         min_area, RV, RA, Rb, Rn, RS, R, buf, tmp, clean, cut)
                    n_grown += grown
                    if R > R0:
                        grown_here = True
                        n_set = _add_region_lines(cut, line_of, RV, Rn, R - 1, LA, Lb,
                                                  t_lo, t_hi, E, in_set, order, n_set)
                if R > R_before and n_set > n_before:
                    # new region lines: some extents grew, which changes the filter for the
                    # pairs still to come
                    _sync_order_lines(OL, 0, order, n_set, LA, Lb, E)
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
            qx, qy, d2, _ = _closest_on_segment(
                px, py, data[r, i, 0], data[r, i, 1], data[r, j, 0], data[r, j, 1]
            )
            if d2 < best:
                best = d2
                bqx = qx
                bqy = qy
                bi = r
    return bqx, bqy, bi


@njit(cache=True, nogil=True)
def _closest_into(data, counts, px, py, out):
    """:func:`_closest_in_packed` writing the point into ``out`` (2,); returns the region
    index, or -2 (``out`` untouched) if p has a NaN/inf."""
    if not (math.isfinite(px) and math.isfinite(py)):
        return -2
    qx, qy, r = _closest_in_packed(data, counts, px, py)
    out[0] = qx
    out[1] = qy
    return r


# ===================================================================== public API
class PackedRegions:
    """Convex regions packed for fast closest-point queries (immutable).

    ``data`` (R, N, 5): per region and edge i: vertex i (x, y) [m], unit outward normal of
    edge i -> i+1, offset b [m]; ``counts`` (R,) vertex counts; ``regions`` the polygons
    (built on first access when made by :func:`find_convex_regions_packed`).
    """

    __slots__ = ("data", "counts", "_regions", "_props")

    def __init__(self, regions: Sequence[ConvexPolygon]) -> None:
        regions = tuple(_check_polygon(r, f"regions[{i}]") for i, r in enumerate(regions))
        if not regions:
            raise ValueError("PackedRegions: no regions (the valid area is empty)")
        V, A, b, n = pack_polygons(regions)
        self._set(np.concatenate((V, A, b[:, :, None]), axis=2), n, regions, None)

    def _set(self, data, counts, regions, props) -> None:
        self.data = np.ascontiguousarray(data)
        self.counts = np.ascontiguousarray(counts, dtype=np.int64)
        self.data.setflags(write=False)
        self.counts.setflags(write=False)
        self._regions = regions
        self._props = props

    @classmethod
    def _from_data(cls, data, counts, props) -> "PackedRegions":
        """From kernel output (taken over, made read-only): data (R, N, 5), counts (R,),
        props (R, 3)."""
        obj = cls.__new__(cls)
        obj._set(data, counts, None, props)
        return obj

    @property
    def regions(self) -> tuple[ConvexPolygon, ...]:
        """The regions as ConvexPolygon (same order as the packed rows)."""
        if self._regions is None:
            d = self.data
            RV = np.ascontiguousarray(d[:, :, 0:2])
            RA = np.ascontiguousarray(d[:, :, 2:4])
            Rb = np.ascontiguousarray(d[:, :, 4])
            for arr in (RV, RA, Rb):
                arr.setflags(write=False)
            S = self._props.tolist()
            # row slices RV[r, :n] are read-only C-contiguous views of the three copies
            self._regions = tuple([
                ConvexPolygon._from_readonly(RV[r, :n], RA[r, :n], Rb[r, :n], S[r])
                for r, n in enumerate(self.counts.tolist())
            ])
        return self._regions

    def __len__(self) -> int:
        return int(self.counts.shape[0])

    def closest_point(self, x) -> tuple[np.ndarray, int]:
        """Closest point [m] to ``x`` (2,) in the union of the regions and its region index
        (``x`` itself and the first region containing it if ``x`` is inside one)."""
        return closest_point_in_regions(self, x)


_CLOSEST_ENTRY = None


def _closest_entry():
    """``_closest_into`` for PackedRegions' array types, called without numba's per-call
    type dispatch (half of the call's overhead; the arrays of a PackedRegions always have
    these types: C-contiguous read-only float64 (R, N, 5) and int64 (R,), and ``out`` is a
    fresh float64 (2,)). The entry point converts px, py with ``float()`` and raises
    TypeError for anything that is not a number."""
    global _CLOSEST_ENTRY
    if _CLOSEST_ENTRY is None:
        data = np.zeros((1, 3, 5))
        data[0, :, :2] = ((0.0, 0.0), (1.0, 0.0), (0.0, 1.0))
        counts = np.full(1, 3, dtype=np.int64)
        data.setflags(write=False)
        counts.setflags(write=False)
        out = np.empty(2)
        _closest_into(data, counts, 0.0, 0.0, out)  # compiles or loads this signature
        sig = (numba.typeof(data), numba.typeof(counts), numba.float64, numba.float64,
               numba.typeof(out))
        cres = _closest_into.overloads.get(sig)
        _CLOSEST_ENTRY = _closest_into if cres is None else cres.entry_point
    return _CLOSEST_ENTRY


_PACK_CACHE: dict[tuple, PackedRegions] = {}
_PACK_CACHE_SIZE = 16


def _cache_put(key: tuple, pk: PackedRegions) -> None:
    if len(_PACK_CACHE) >= _PACK_CACHE_SIZE:
        _PACK_CACHE.pop(next(iter(_PACK_CACHE)))
    # the cached PackedRegions holds the polygons, so their ids cannot be reused meanwhile
    _PACK_CACHE[key] = pk


def _packed(regions) -> PackedRegions:
    if isinstance(regions, PackedRegions):
        return regions
    key = tuple(map(id, regions))
    pk = _PACK_CACHE.get(key)
    if pk is not None:
        return pk
    pk = PackedRegions(regions)  # raises ValueError on an empty list
    _cache_put(key, pk)
    return pk


def closest_point_in_regions(
    regions: "Sequence[ConvexPolygon] | PackedRegions", x
) -> tuple[np.ndarray, int]:
    """Closest point [m] to ``x`` (2,) in the union of convex ``regions`` (exact Euclidean
    projection onto each region, best of all) and the index of its region.

    ``regions``: a list of ConvexPolygon (packed on first use and cached by the identity of
    its polygons; lists returned by :func:`find_convex_regions` are cached already) or a
    :class:`PackedRegions`. Raises ``ValueError`` if ``regions`` is empty (no valid point
    exists) or ``x`` contains NaN/inf.
    """
    pk = regions if type(regions) is PackedRegions else _packed(regions)
    out = np.empty(2)
    try:
        px, py = x.tolist() if type(x) is np.ndarray else x
        r = (_CLOSEST_ENTRY or _closest_entry())(pk.data, pk.counts, px, py, out)
    except (TypeError, ValueError):
        raise ValueError(f"closest_point_in_regions: x must have 2 entries, both numbers, "
                         f"got {x!r}") from None
    if r == -2:
        raise ValueError(f"closest_point_in_regions: x contains NaN or inf: {x}")
    return out, r


def _check_packed(invalid, name="invalid"):
    try:
        V, A, b, n = invalid
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected packed arrays (V, A, b, n)") from None
    V = np.ascontiguousarray(V, dtype=float)
    A = np.ascontiguousarray(A, dtype=float)
    b = np.ascontiguousarray(b, dtype=float)
    n = np.ascontiguousarray(n, dtype=np.int64)
    P = n.shape[0] if n.ndim == 1 else -1
    if (P < 0 or V.ndim != 3 or V.shape[0] != P or V.shape[2] != 2 or A.shape != V.shape
            or b.shape != V.shape[:2]):
        raise ValueError(f"{name}: packed arrays have inconsistent shapes "
                         f"V {V.shape}, A {A.shape}, b {b.shape}, n {n.shape}")
    k = _first_nonfinite(V, A, b, n)
    if k == -2:
        raise ValueError(f"{name}: vertex counts must be in [3, {V.shape[1]}], got {n.tolist()}")
    if k >= 0:
        raise ValueError(f"{name}: polygon {k} contains NaN or inf")
    return V, A, b, n


@njit(cache=True, nogil=True)
def _first_nonfinite(V, A, b, n):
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
def _regions_all(first, has_first, sV, sA, sb, oV, oA, ob, on, h, refine, refine_offset,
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
        first_ok = _valid(first[0], first[1], sA, sb, sA.shape[0], oA, ob, on, first_tol)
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


def _regions_arrays(search_area, invalid, first_seed, seed_spacing, refine):
    """Validated inputs -> kernel output (data (R, N, 5), counts (R,), props (R, 3))."""
    search_area = _check_polygon(search_area, "search_area")
    if (isinstance(invalid, tuple) and len(invalid) == 4 and isinstance(invalid[0], np.ndarray)
            and invalid[0].ndim == 3):
        oV, oA, ob, on = _check_packed(invalid)
    else:
        oV, oA, ob, on = pack_polygons(
            [_check_polygon(p, f"invalid[{i}]") for i, p in enumerate(invalid)])
    if not (isinstance(seed_spacing, (int, float)) and math.isfinite(seed_spacing)
            and seed_spacing > 0.0):
        raise ValueError(f"seed_spacing must be a positive finite number, got {seed_spacing}")
    first = _check_point(first_seed, "first_seed") if first_seed is not None else None
    return _regions_checked(search_area.vertices, search_area.A, search_area.b,
                            (oV, oA, ob, on), first, float(seed_spacing), bool(refine),
                            search_area)


def _regions_checked(sV, sA, sb, invalid, first, seed_spacing, refine, search_area=None):
    """Algorithm 1 on checked inputs: the domain's ccw vertices, unit outward normals and
    offsets, packed invalid polygons, the first seed ((2,) finite or None). Returns
    (data, counts, props); raises the ValueErrors of :func:`find_convex_regions` for too
    fine a spacing and an invalid first seed."""
    oV, oA, ob, on = invalid
    has_first = first is not None
    data, counts, props, status, n_grid = _regions_all(
        first if has_first else _NO_POINT, has_first, sV, sA, sb, oV, oA, ob, on,
        seed_spacing, refine, REFINE_OFFSET_M, MIN_REGION_AREA_M2, _FIRST_SEED_TOL_M,
        _MAX_GRID_SEEDS)
    if status == 2:
        raise ValueError(
            f"seed_spacing {seed_spacing} m gives {n_grid} grid seeds over the search area "
            f"(limit {_MAX_GRID_SEEDS})"
        )
    if status == 1 and len(counts) > 0:
        if search_area is None:
            search_area = ConvexPolygon._from_clean(sV, sA, sb)
        where = ("outside the search area"
                 if not search_area.contains(first, tol=_FIRST_SEED_TOL_M)
                 else "inside an invalid polygon")
        raise ValueError(f"first_seed {first.tolist()} is not valid: it is {where}")
    return data, counts, props


_NO_POINT = np.zeros(2)


def find_convex_regions(
    search_area: ConvexPolygon,
    invalid: Sequence[ConvexPolygon],
    first_seed,
    seed_spacing: float = DEFAULT_SEED_SPACING_M,
    refine: bool = True,
) -> list[ConvexPolygon]:
    """Paper Algorithm 1: convex valid regions covering ``search_area`` minus the interiors
    of the ``invalid`` polygons (frame of the inputs, metres).

    invalid: ConvexPolygons (or anything ConvexPolygon accepts), or packed arrays
        ``(V, A, b, n)`` as from :func:`pack_polygons` / ``InvalidArea.packed()``.
    first_seed: the ideal foothold (2,) [m], grown first; ``None`` for grid seeds only.
    seed_spacing: seed grid spacing [m].
    refine: add the line-intersection seeds that close slivers the grid misses (module doc).

    Returns the regions (possibly overlapping; ``[]`` if the valid area is empty or has
    zero area); the first one contains ``first_seed`` unless its region is degenerate.
    Raises ``ValueError`` for NaN/degenerate input, a non-positive spacing, or a
    ``first_seed`` that is outside the search area or inside an invalid polygon while the
    valid area is not empty.
    """
    data, counts, props = _regions_arrays(search_area, invalid, first_seed, seed_spacing,
                                          refine)
    if len(counts) == 0:
        return []
    pk = PackedRegions._from_data(data, counts, props)
    RV = np.ascontiguousarray(data[:, :, 0:2])
    RA = np.ascontiguousarray(data[:, :, 2:4])
    Rb = np.ascontiguousarray(data[:, :, 4])
    for arr in (RV, RA, Rb):
        arr.setflags(write=False)
    # row slices RV[r, :n] are read-only C-contiguous views: no copies
    S = props.tolist()
    regions = [ConvexPolygon._from_readonly(RV[r, :n], RA[r, :n], Rb[r, :n], S[r])
               for r, n in enumerate(counts.tolist())]
    pk._regions = tuple(regions)
    _cache_put(tuple(map(id, regions)), pk)
    return regions


def find_convex_regions_packed(
    search_area: ConvexPolygon,
    invalid,
    first_seed,
    seed_spacing: float = DEFAULT_SEED_SPACING_M,
    refine: bool = True,
) -> "PackedRegions | None":
    """:func:`find_convex_regions` returning a :class:`PackedRegions` (no per-region Python
    objects until ``.regions`` is read), or ``None`` if there is no region. Same inputs and
    errors; the fast form for the real-time path."""
    data, counts, props = _regions_arrays(search_area, invalid, first_seed, seed_spacing,
                                          refine)
    if len(counts) == 0:
        return None
    return PackedRegions._from_data(data, counts, props)
