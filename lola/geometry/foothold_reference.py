"""Independent references for the closest safe foothold (paper 6.2), to test and
benchmark :func:`lola.geometry.safe_foothold.find_safe_foothold` against: the exact closest
valid point (:func:`reference_closest`: the projections of x onto every edge, every vertex
and every edge-edge intersection, first valid by distance), brute-force grid searches, the
valid-area coverage of regions, and a disk oracle for the sampling method's error bound
(:func:`sampling_bound`)."""

from __future__ import annotations

import math
from typing import Sequence

from numba import njit
import numpy as np

#: Validity tolerance [m] of the reference (points on a boundary are valid).
VALID_TOL_M = 1e-9


def halfplane_arrays(polys: Sequence[np.ndarray]):
    """Pack CCW vertex arrays into (A (P, N, 2), b (P, N), n (P,)) with padding rows
    A = 0, b = 1 (always satisfied); normals computed here from the vertices."""
    P = len(polys)
    N = max((len(v) for v in polys), default=1)
    A = np.zeros((P, N, 2))
    b = np.ones((P, N))
    n = np.zeros(P, dtype=np.int64)
    for k, v in enumerate(polys):
        e = np.roll(v, -1, axis=0) - v
        L = np.hypot(e[:, 0], e[:, 1])
        nrm = np.column_stack((e[:, 1], -e[:, 0])) / L[:, None]
        A[k, : len(v)] = nrm
        b[k, : len(v)] = np.einsum("ij,ij->i", nrm, v)
        n[k] = len(v)
    return A, b, n


def valid_points(p: np.ndarray, sA, sb, A, b, tol: float = VALID_TOL_M) -> np.ndarray:
    """(m,) bool: in the closed search area (sA, sb) and not deeper than ``tol`` inside any
    invalid polygon (A, b)."""
    ok = np.all(p @ sA.T - sb <= tol, axis=1)
    if A.shape[0]:
        res = np.einsum("pnk,mk->mpn", A, p) - b[None]  # (m, P, N)
        ok &= ~np.any(np.all(res < -tol, axis=2), axis=1)
    return ok


#: Perturbation [m] of the robust validity test (see :func:`robust_valid`).
PERTURB_M = 1e-7
#: Margin [m] the perturbed point must keep from every boundary (round-off is ~1e-16 m).
PERTURB_MARGIN_M = 1e-11
_UNIFORM_DIRS = np.column_stack((np.cos(np.arange(32) * 2 * np.pi / 32 + 0.05),
                                 np.sin(np.arange(32) * 2 * np.pi / 32 + 0.05)))


def _strictly_valid(p: np.ndarray, sA, sb, A, b, margin: float = 0.0) -> np.ndarray:
    """(m,) bool: in the search area and outside every closed invalid polygon, both by
    more than ``margin`` [m]."""
    ok = np.all(p @ sA.T - sb < -margin, axis=1) if margin > 0 else np.all(
        p @ sA.T - sb <= 0.0, axis=1)
    if A.shape[0]:
        res = np.einsum("pnk,mk->mpn", A, p) - b[None]  # (m, P, N)
        ok &= np.all(np.max(res, axis=2) > margin, axis=1)
    return ok


def robust_valid(q: np.ndarray, dirs: np.ndarray | None, sA, sb, A, b,
                 n_uniform: int = 32) -> np.ndarray:
    """(m,) bool: q (m, 2) is a limit of strictly valid points, tested as: some point
    q + PERTURB_M * u is valid with the margin PERTURB_MARGIN_M (so that a move along an
    edge line, which round-off could put on either side, never counts), u one of
    ``n_uniform`` uniform directions or of the candidate's own directions ``dirs``
    (m, K, 2) (edge normals, wedge bisectors). A valid wedge narrower than
    360 / n_uniform degrees is found only through ``dirs``.

    This is the right notion of "valid" for the closest point: the open-interior rule
    ("the boundary of an invalid polygon is valid") would also accept the seams between
    invalid polygons that share an edge (the kinematic pieces tile the unreachable area),
    which lie inside the union of the invalid polygons."""
    m = q.shape[0]
    if n_uniform == 32:
        base = _UNIFORM_DIRS
    else:
        th = np.arange(n_uniform) * 2 * np.pi / n_uniform + 0.05
        base = np.column_stack((np.cos(th), np.sin(th)))
    U = np.broadcast_to(base, (m, len(base), 2))
    D = U if dirs is None else np.concatenate((dirs, U), axis=1)
    pts = (q[:, None, :] + PERTURB_M * D).reshape(-1, 2)
    return _strictly_valid(pts, sA, sb, A, b, PERTURB_MARGIN_M).reshape(m, -1).any(axis=1)


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.maximum(np.hypot(v[..., 0], v[..., 1]), 1e-300)[..., None]


def reference_closest(x: np.ndarray, search_v: np.ndarray,
                      polys_v: Sequence[np.ndarray]) -> np.ndarray | None:
    """Exact closest valid point to ``x`` (independent of lola.geometry.safe_foothold).

    The valid set V is the closure of (search area minus the invalid polygons). Its
    closest point to an invalid x lies on an edge e of some polygon; on e the valid part
    is a union of closed intervals whose ends are vertices or intersections of e with
    other edges, and the distance along e is convex, so the answer is the projection of x
    onto e or one of those ends. All candidates are sorted by distance and the first one
    that passes :func:`robust_valid` is returned (None if none does)."""
    sA, sb, _ = halfplane_arrays([search_v])
    sA, sb = sA[0], sb[0]
    A, b, _ = halfplane_arrays(polys_v)
    if _strictly_valid(x[None], sA, sb, A, b)[0]:
        return x.copy()
    loops = [search_v] + list(polys_v)
    segs_a = np.vstack(loops)
    segs_b = np.vstack([np.roll(v, -1, axis=0) for v in loops])
    d = segs_b - segs_a
    nrm = _unit(np.column_stack((d[:, 1], -d[:, 0])))
    prev_n = np.vstack([np.roll(nrm[o:o + len(v)], 1, axis=0)
                        for o, v in zip(np.cumsum([0] + [len(v) for v in loops])[:-1], loops)])
    L2 = np.einsum("ij,ij->i", d, d)
    t = np.clip(np.einsum("ij,ij->i", x - segs_a, d) / L2, 0.0, 1.0)
    proj = segs_a + t[:, None] * d
    seg_dist = np.hypot(*(proj - x).T)

    def first_valid(points, dirs, bound):
        dist = np.hypot(*(points - x).T)
        order = np.argsort(dist, kind="stable")
        order = order[dist[order] <= bound]
        for k in range(0, len(order), 256):
            idx = order[k:k + 256]
            ok = robust_valid(points[idx], dirs[idx], sA, sb, A, b)
            if np.any(ok):
                j = idx[np.flatnonzero(ok)[0]]
                return points[j], float(dist[j])
        return None, math.inf

    # projections (both sides of the edge) and vertices (outward corner bisector)
    # (moves off the candidate's own lines only: a move along a line keeps round-off luck)
    dirs_p = np.stack((nrm, -nrm), axis=1)
    corner = _unit(nrm + prev_n)
    dirs_v = np.stack((corner, -corner), axis=1)
    best, best_d = first_valid(np.vstack((proj, segs_a)), np.vstack((dirs_p, dirs_v)),
                               math.inf)
    # edge-edge intersections not farther than the best so far
    keep = np.flatnonzero(seg_dist <= best_d + 1e-12)
    if len(keep) >= 2:
        i, j = np.triu_indices(len(keep), 1)
        i, j = keep[i], keep[j]
        den = d[i, 0] * d[j, 1] - d[i, 1] * d[j, 0]
        ok = np.abs(den) > 1e-15
        i, j, den = i[ok], j[ok], den[ok]
        w = segs_a[j] - segs_a[i]
        s = (w[:, 0] * d[j, 1] - w[:, 1] * d[j, 0]) / den
        u = (w[:, 0] * d[i, 1] - w[:, 1] * d[i, 0]) / den
        hit = (s >= -1e-12) & (s <= 1 + 1e-12) & (u >= -1e-12) & (u <= 1 + 1e-12)
        i, j, s = i[hit], j[hit], s[hit]
        pts = segs_a[i] + s[:, None] * d[i]
        di, dj = _unit(d[i]), _unit(d[j])
        dirs_x = np.stack((_unit(di + dj), _unit(di - dj), _unit(-di + dj), _unit(-di - dj)),
                          axis=1)
        q, qd = first_valid(pts, dirs_x, best_d)
        if q is not None and qd < best_d:
            best, best_d = q, qd
    return best


@njit(cache=True)
def _valid_one(px, py, sA, sb, A, b, n, tol):
    for i in range(sb.shape[0]):
        if sA[i, 0] * px + sA[i, 1] * py - sb[i] > tol:
            return False
    for k in range(n.shape[0]):
        inside = True
        for i in range(n[k]):
            if A[k, i, 0] * px + A[k, i, 1] * py - b[k, i] >= -tol:
                inside = False
                break
        if inside:
            return False
    return True


@njit(cache=True)
def _strict_valid_one(px, py, sA, sb, A, b, n):
    """In the closed search area and strictly outside every closed invalid polygon."""
    for i in range(sb.shape[0]):
        if sA[i, 0] * px + sA[i, 1] * py - sb[i] > 0.0:
            return False
    for k in range(n.shape[0]):
        inside = True
        for i in range(n[k]):
            if A[k, i, 0] * px + A[k, i, 1] * py - b[k, i] > 0.0:
                inside = False
                break
        if inside:
            return False
    return True


@njit(cache=True)
def _in_convex(px, py, A, b, n, tol):
    for i in range(n):
        if A[i, 0] * px + A[i, 1] * py - b[i] > tol:
            return False
    return True


@njit(cache=True)
def fine_grid_closest(px, py, radius, h, sA, sb, A, b, n):
    """Brute force: closest valid point of the grid x + h * (i, j) within ``radius``."""
    m = int(math.ceil(radius / h))
    best = np.inf
    bx = 0.0
    by = 0.0
    for j in range(-m, m + 1):
        dy = j * h
        if dy * dy >= best:
            continue
        for i in range(-m, m + 1):
            dx = i * h
            d2 = dx * dx + dy * dy
            if d2 >= best:
                continue
            if _strict_valid_one(px + dx, py + dy, sA, sb, A, b, n):
                best = d2
                bx = px + dx
                by = py + dy
    return bx, by, best


@njit(cache=True)
def coverage_counts(lox, loy, nx, ny, h, sA, sb, A, b, n, RA, Rb, Rn, IA, Ib, has_iris):
    """Counts over the cell centres of a grid: [valid, valid in the union of the regions,
    valid in region 0, valid in IRIS, points deep (1 um) inside both a region and an
    invalid polygon (or outside the search area), the same for IRIS]."""
    out = np.zeros(6, dtype=np.int64)
    R = Rn.shape[0]
    for j in range(ny):
        y = loy + (j + 0.5) * h
        for i in range(nx):
            x = lox + (i + 0.5) * h
            if _strict_valid_one(x, y, sA, sb, A, b, n):
                out[0] += 1
                for r in range(R):
                    if _in_convex(x, y, RA[r], Rb[r], Rn[r], 0.0):
                        out[1] += 1
                        break
                if R > 0 and _in_convex(x, y, RA[0], Rb[0], Rn[0], 0.0):
                    out[2] += 1
                if has_iris and _in_convex(x, y, IA, Ib, Ib.shape[0], 0.0):
                    out[3] += 1
            elif not _valid_one(x, y, sA, sb, A, b, n, 1e-6):
                for r in range(R):
                    if _in_convex(x, y, RA[r], Rb[r], Rn[r], -1e-6):
                        out[4] += 1
                        break
                if has_iris and _in_convex(x, y, IA, Ib, Ib.shape[0], -1e-6):
                    out[5] += 1
    return out


def n_redundant(polys: Sequence[np.ndarray], tol: float = 1e-9) -> int:
    """Number of polygons contained in another polygon of the list (their removal would not
    change the invalid area): e.g. the faces of a box project onto the same rectangle."""
    A, b, n = halfplane_arrays(polys)
    count = 0
    for i, v in enumerate(polys):
        for j in range(len(polys)):
            if j != i and np.all(v @ A[j, : n[j]].T - b[j, : n[j]] <= tol):
                if j > i or not np.all(polys[j] @ A[i, : n[i]].T - b[i, : n[i]] <= tol):
                    count += 1  # identical pairs count once
                    break
    return count


@njit(cache=True)
def _grid_closest_all(px, py, i0, i1, j0, j1, h, sA, sb, A, b, n):
    """Brute force: the closest strictly valid point of p + h * (i, j), i0 <= i <= i1,
    j0 <= j <= j1 (every point tested)."""
    best = np.inf
    bx = 0.0
    by = 0.0
    for j in range(j0, j1 + 1):
        for i in range(i0, i1 + 1):
            x = px + i * h
            y = py + j * h
            d2 = (x - px) ** 2 + (y - py) ** 2
            if _strict_valid_one(x, y, sA, sb, A, b, n) and d2 < best:
                best = d2
                bx = x
                by = y
    return bx, by, best


def same_grid_closest(x, sV, h, sA, sb, A, b, n) -> np.ndarray | None:
    """Brute force over the grid of the sampling method without refinement: every point
    x + h * (i, j) of the search area's bounding box; the closest strictly valid one (x
    itself if it is strictly valid)."""
    if _strict_valid_one(x[0], x[1], sA, sb, A, b, n):
        return x.copy()
    lo = sV.min(axis=0)
    hi = sV.max(axis=0)
    i0, i1 = math.ceil((lo[0] - x[0]) / h), math.floor((hi[0] - x[0]) / h)
    j0, j1 = math.ceil((lo[1] - x[1]) / h), math.floor((hi[1] - x[1]) / h)
    gx, gy, g2 = _grid_closest_all(x[0], x[1], i0, i1, j0, j1, h, sA, sb, A, b, n)
    return None if not math.isfinite(g2) else np.array((gx, gy))


def pack_vertices(polys: Sequence[np.ndarray]) -> np.ndarray:
    """(P, N, 2) vertex arrays padded like :func:`halfplane_arrays`."""
    N = max((len(v) for v in polys), default=1)
    V = np.zeros((len(polys), N, 2))
    for k, v in enumerate(polys):
        V[k, : len(v)] = v
    return V


@njit(cache=True)
def _disk_in_valid(cx, cy, r, sA, sb, V, A, b, n):
    """The disk B(c, r) lies in the valid area: inside the search area by r, and at least r
    from every invalid polygon (exact point-polygon distance)."""
    for i in range(sb.shape[0]):
        if sA[i, 0] * cx + sA[i, 1] * cy - sb[i] > -r:
            return False
    for k in range(n.shape[0]):
        worst = -np.inf
        for i in range(n[k]):
            worst = max(worst, A[k, i, 0] * cx + A[k, i, 1] * cy - b[k, i])
        if worst >= r:
            continue
        if worst <= 0.0:
            return False
        for i in range(n[k]):
            j = i + 1 if i + 1 < n[k] else 0
            ax = V[k, i, 0]
            ay = V[k, i, 1]
            ex = V[k, j, 0] - ax
            ey = V[k, j, 1] - ay
            t = min(1.0, max(0.0, ((cx - ax) * ex + (cy - ay) * ey) / (ex * ex + ey * ey)))
            if (ax + t * ex - cx) ** 2 + (ay + t * ey - cy) ** 2 < r * r:
                return False
    return True


@njit(cache=True)
def nearest_disk_centre(px, py, inner, limit, f, r, sA, sb, V, A, b, n):
    """Smallest |c - p| in [inner, limit] over c = p + f * (i, j) with B(c, r) in the valid
    area, inf if none (rings of growing max(|i|, |j|) until no closer point can follow)."""
    m = int(math.ceil(limit / f))
    best = np.inf
    for ring in range(int(inner / (f * math.sqrt(2.0))), m + 1):
        if (ring * f) ** 2 >= best:
            break
        for j in range(-ring, ring + 1):
            step = 1 if (j == -ring or j == ring or ring == 0) else 2 * ring
            i = -ring
            while i <= ring:
                d2 = (i * f) ** 2 + (j * f) ** 2
                if inner * inner <= d2 < best and d2 <= limit * limit and _disk_in_valid(
                        px + i * f, py + j * f, r, sA, sb, V, A, b, n):
                    best = d2
                i += step
    return math.sqrt(best)


#: Spacing [m] of the candidate disk centres of the sampling-bound oracle.
DISK_GRID_M = 5e-4


def sampling_bound(x: np.ndarray, q: np.ndarray | None, d_ref: float, h: float, sV, sA, sb,
                   V, A, b, n) -> tuple[bool, bool]:
    """(bound holds, fat) for one sampling answer q (None: no answer), by an oracle
    independent of the method: the guarantee of lola.geometry.safe_foothold is that no disk
    of radius r > h / sqrt(2) inside the valid area has its centre closer to x than
    |x - q| - h / sqrt(2) (for q None: there is no such disk at all); candidate centres
    are the points x + DISK_GRID_M * (i, j) (a subset: a violation found is a real one).
    fat: the valid area holds a disk of diameter h whose centre (a candidate point) is at
    most d_ref + h from x, i.e. the valid area near the exact point is one spacing wide.
    A disk inside the valid area has its centre at least d_ref + radius from x, so only
    that annulus is searched."""
    rho = h / math.sqrt(2.0)
    r = rho * (1.0 + 1e-6)
    if q is None:
        limit = float(np.max(np.hypot(*(sV - x).T))) + r
    else:
        limit = max(float(np.linalg.norm(q - x)) - rho - 1e-9, 0.0)
    c = nearest_disk_centre(x[0], x[1], max(d_ref + r - 1e-9, 0.0), limit, DISK_GRID_M, r,
                             sA, sb, V, A, b, n)
    holds = not math.isfinite(c) if q is None else not c < limit
    fat = nearest_disk_centre(x[0], x[1], max(d_ref + 0.5 * h - 1e-9, 0.0), d_ref + h,
                               DISK_GRID_M, 0.5 * h, sA, sb, V, A, b, n) <= d_ref + h
    return holds, bool(fat)
