"""Closest valid foothold (paper 6.2): sampling (6.2.1), geometric testing (6.2.2) and safe
regions (6.2.3, Algorithm 1).

A point is *valid* if it lies in the closed ``search_area`` and in no ``invalid`` polygon's
interior (the boundary of an invalid polygon is valid), and, more precisely, in the closure
of the valid area's interior: a seam between two touching invalid polygons (e.g. the
tiles of the unreachable area) or an invalid polygon's edge lying on the search-area
boundary is not valid. All coordinates are in the caller's ground-plane frame, in metres.
Every method returns ``x`` itself when ``x`` is valid (the sampling method only when ``x``
is strictly outside every invalid polygon; grid points must be too).

- ``"safe_regions"``: Algorithm 1 (:func:`lola.geometry.safe_regions.find_convex_regions`,
  packed form) then the closest point in the regions. Options: ``first_seed`` (the ideal foothold, default
  none: grid seeds only; an invalid first seed is logged and dropped here, never raised),
  ``seed_spacing`` [m], ``refine``.
- ``"geometric"``: for every edge (invalid polygons and search area) the closest point of
  its valid part: the edge is clipped to the search area, the open intervals covered by the
  other invalid polygons' interiors are removed, and the valid parameter nearest to the
  unconstrained projection is taken (distance along a line grows with ``|t - t*|``, so this
  is the closest valid point of that edge). The best over all edges is the exact closest
  valid point, since it lies on the valid area's boundary.
- ``"sampling"`` (paper 6.2.1, "discretize the area around the modified foothold"): the grid
  ``x + h (i, j)`` of spacing ``h = grid_spacing_m`` (default 0.01 m) anchored at ``x``,
  clipped to the search area's bounding box, searched in rings of growing
  ``max(|i|, |j|)`` until no closer point can follow; the closest strictly valid grid point
  is the coarse answer (``refine_levels=0``: the paper's method). Then ``refine_levels``
  (default 5) refinements near the best sample: on the grids ``x + (h / 2^k) (i, j)``,
  k = 1, 2, ..., the best point moves to the closest strictly valid point of its 5 x 5
  neighbourhood while that is closer (at most 16 moves per level).

  Guarantee of the sampling method (V the valid area, d* the exact distance from ``x`` to
  V, q the answer, rho = h / sqrt(2) the grid's covering radius: every disk of radius rho
  contains a grid point): q is strictly valid and ``|x - q| >= d*``; and for every disk
  B(c, rho) inside V, ``|x - q| <= |x - c| + rho`` (the grid point in that disk is
  sampled; the refinement only shortens the distance; strictly: for every disk of radius
  r > rho, so that the grid point in it is strictly valid). Hence the error ``|x - q| - d*``
  is at most ``h * sqrt(2)`` when V contains a disk of radius rho touching the exact
  closest point q* (q* on a straight stretch of boundary with valid area at least
  ``h * sqrt(2)`` deep behind it), and at most ``|q* - c| + rho`` for any such disk B(c,
  rho) near q*. There is no bound where the valid area near q* is thinner than the grid
  (a sliver or a sharp corner): the answer may then lie far from q*, or be ``None`` if no
  grid point is valid at all. Measured on the 1000 random scenes of
  ``experiments/safe_footholds.py`` (h = 1 cm, seed 0): with the refinement the error
  stays within h in all 911 scenes where V holds a disk of diameter h whose centre is at
  most d* + h from x (max 6.3 mm), and in 99.5 % of all scenes; without it (the paper's
  grid) in 97.3 % and 92.8 % (max 13.6 mm where V is that wide).

Returns ``None`` if no valid point exists. Malformed input (NaN in ``x``, a degenerate
polygon, an unknown method or option) raises ``ValueError``.
"""

from __future__ import annotations

import functools
import logging
import math
from typing import Sequence

from numba import njit
import numpy as np

from lola.geometry.polygon import ConvexPolygon
from lola.geometry.region_growth import point_is_valid
from lola.geometry.safe_regions import (
    DEFAULT_SEED_SPACING_M,
    checked_point,
    checked_polygon,
    find_convex_regions_packed,
    pack_polygons,
)

__all__ = ["find_safe_foothold", "random_scene", "METHODS", "DEFAULT_GRID_SPACING_M",
           "DEFAULT_REFINE_LEVELS"]

log = logging.getLogger(__name__)

METHODS = ("safe_regions", "geometric", "sampling")
#: Default grid spacing of the sampling method [m].
DEFAULT_GRID_SPACING_M = 0.01
_MAX_SAMPLES = 25_000_000
#: Default number of refinement levels of the sampling method (spacing halved per level).
DEFAULT_REFINE_LEVELS = 5
#: Moves per refinement level at most (each strictly decreases the distance).
_MAX_REFINE_MOVES = 16
#: Parallel-line / interval tolerance of the geometric method.
_EPS = 1e-12


# ===================================================================== kernels
@njit(cache=True, nogil=True)
def _nearest_valid_t(tstar, t0, t1, lo, hi, m):
    """Nearest t to tstar in the closure of [t0, t1] minus the union of the open intervals
    (lo_i, hi_i), i < m, keeping only valid pieces longer than ``_EPS`` (isolated points
    are not in the closure of the valid interior). Returns (t, found)."""
    # insertion sort of the intervals by lo
    for i in range(1, m):
        a = lo[i]
        b = hi[i]
        j = i - 1
        while j >= 0 and lo[j] > a:
            lo[j + 1] = lo[j]
            hi[j + 1] = hi[j]
            j -= 1
        lo[j + 1] = a
        hi[j + 1] = b
    # merge overlapping or touching forbidden intervals
    k = 0
    for i in range(m):
        if k > 0 and lo[i] <= hi[k - 1] + _EPS:
            if hi[i] > hi[k - 1]:
                hi[k - 1] = hi[i]
        else:
            lo[k] = lo[i]
            hi[k] = hi[i]
            k += 1
    best_t = 0.0
    best_d = np.inf
    # the valid pieces are the closed gaps between the merged forbidden intervals
    start = t0
    for i in range(k + 1):
        end = t1 if i == k else min(lo[i], t1)
        if end - start > _EPS:
            t = min(max(tstar, start), end)
            d = abs(t - tstar)
            if d < best_d:
                best_d = d
                best_t = t
        if i < k:
            start = max(start, hi[i])
            if start >= t1:
                break
    return best_t, best_d < np.inf


@njit(cache=True, nogil=True)
def _strictly_valid(px, py, sA, sb, oA, ob, on):
    """p in the closed search area and strictly outside every invalid polygon (by more
    than ``_EPS``): then p is in the closure of the valid area's interior."""
    for i in range(sb.shape[0]):
        if sA[i, 0] * px + sA[i, 1] * py - sb[i] > 0.0:
            return False
    for k in range(on.shape[0]):
        worst = -np.inf
        for i in range(on[k]):
            r = oA[k, i, 0] * px + oA[k, i, 1] * py - ob[k, i]
            if r > worst:
                worst = r
        if worst <= _EPS:
            return False
    return True


@njit(cache=True, nogil=True)
def _geometric_kernel(px, py, sV, sA, sb, oV, oA, ob, on):
    """Exact closest valid point to p (paper 6.2.2). Returns (qx, qy, found).

    A boundary point counts as valid if the valid area continues on the free side of its
    edge (outside an invalid polygon's edge, inside a search-area edge): points on a seam
    between two touching invalid polygons, or on an invalid polygon's edge lying along the
    search-area boundary, are excluded (they are not in the closure of the valid
    interior)."""
    ns = sb.shape[0]
    if _strictly_valid(px, py, sA, sb, oA, ob, on):
        return px, py, True
    P = on.shape[0]
    lo = np.empty(P)
    hi = np.empty(P)
    best = np.inf
    bqx = 0.0
    bqy = 0.0
    for owner in range(-1, P):
        m_edges = ns if owner < 0 else on[owner]
        for e in range(m_edges):
            f = e + 1 if e + 1 < m_edges else 0
            if owner < 0:
                ax, ay, bx, by = sV[e, 0], sV[e, 1], sV[f, 0], sV[f, 1]
                fx, fy = -sA[e, 0], -sA[e, 1]  # free side: into the search area
            else:
                ax, ay = oV[owner, e, 0], oV[owner, e, 1]
                bx, by = oV[owner, f, 0], oV[owner, f, 1]
                fx, fy = oA[owner, e, 0], oA[owner, e, 1]  # free side: out of the polygon
            dx = bx - ax
            dy = by - ay
            # clip [0, 1] to the closed search area
            t0 = 0.0
            t1 = 1.0
            ok = True
            for i in range(ns):
                if owner < 0 and i == e:
                    continue
                num = sb[i] - (sA[i, 0] * ax + sA[i, 1] * ay)
                den = sA[i, 0] * dx + sA[i, 1] * dy
                if abs(den) < _EPS:
                    # parallel: outside, or on the boundary with the free side leaving it
                    if num < -_EPS or (num <= _EPS and sA[i, 0] * fx + sA[i, 1] * fy > _EPS):
                        ok = False
                        break
                    continue
                t = num / den
                if den > 0.0:
                    t1 = min(t1, t)
                else:
                    t0 = max(t0, t)
            if not ok or t0 > t1:
                continue
            # intervals of the edge whose free side lies in another invalid polygon
            m = 0
            for k in range(P):
                if k == owner:
                    continue
                l = -np.inf
                h = np.inf
                inside = True
                for i in range(on[k]):
                    num = ob[k, i] - (oA[k, i, 0] * ax + oA[k, i, 1] * ay)
                    den = oA[k, i, 0] * dx + oA[k, i, 1] * dy
                    if abs(den) < _EPS:
                        if num > _EPS:
                            continue  # strictly inside this half-plane along the edge
                        if num >= -_EPS and oA[k, i, 0] * fx + oA[k, i, 1] * fy < -_EPS:
                            continue  # on its line, the free side enters polygon k
                        inside = False
                        break
                    t = num / den
                    if den > 0.0:
                        h = min(h, t)
                    else:
                        l = max(l, t)
                if inside and l < h:
                    lo[m] = l
                    hi[m] = h
                    m += 1
            L2 = dx * dx + dy * dy
            tstar = ((px - ax) * dx + (py - ay) * dy) / L2 if L2 > 0.0 else 0.0
            t, found = _nearest_valid_t(tstar, t0, t1, lo, hi, m)
            if not found:
                continue
            qx = ax + t * dx
            qy = ay + t * dy
            d2 = (qx - px) ** 2 + (qy - py) ** 2
            if d2 < best:
                best = d2
                bqx = qx
                bqy = qy
    return bqx, bqy, best < np.inf


@njit(cache=True, nogil=True)
def _sampling_kernel(px, py, lo_x, lo_y, hi_x, hi_y, h, levels, sA, sb, oA, ob, on):
    """Sampling (paper 6.2.1) around p: the closest strictly valid point of the grid
    p + h * (i, j) inside the box [lo, hi], then ``levels`` refinements (module doc).
    Returns (qx, qy, found, d2 of the best grid point before the refinement)."""
    if _strictly_valid(px, py, sA, sb, oA, ob, on):
        return px, py, True, 0.0
    i0 = int(math.ceil((lo_x - px) / h))
    i1 = int(math.floor((hi_x - px) / h))
    j0 = int(math.ceil((lo_y - py) / h))
    j1 = int(math.floor((hi_y - py) / h))
    rmax = max(max(abs(i0), abs(i1)), max(abs(j0), abs(j1)))
    best = np.inf
    bqx = 0.0
    bqy = 0.0
    # rings max(|i|, |j|) = r by increasing r: a point of ring r is >= r * h away from p
    for r in range(1, rmax + 1):
        if (r * h) * (r * h) >= best:
            break
        for j in range(max(-r, j0), min(r, j1) + 1):
            dy = j * h
            dy2 = dy * dy
            if dy2 >= best:
                continue
            full = j == -r or j == r
            step = 1 if full else 2 * r
            i = -r
            while i <= r:
                if i0 <= i <= i1:
                    dx = i * h
                    d2 = dx * dx + dy2
                    if d2 < best and _strictly_valid(px + dx, py + dy, sA, sb, oA, ob, on):
                        best = d2
                        bqx = px + dx
                        bqy = py + dy
                i += step
    coarse = best
    if best == np.inf:
        return bqx, bqy, False, coarse
    # refinement: nested grids p + (h / 2^k) * (i, j), each searched in the 5 x 5
    # neighbourhood of the current best point (moving while it improves)
    s = h
    for _lev in range(levels):
        s *= 0.5
        for _move in range(_MAX_REFINE_MOVES):
            nb = best
            nqx = bqx
            nqy = bqy
            for j in range(-2, 3):
                qy = bqy + j * s
                dy2 = (qy - py) ** 2
                if dy2 >= nb:
                    continue
                for i in range(-2, 3):
                    if i == 0 and j == 0:
                        continue
                    qx = bqx + i * s
                    d2 = (qx - px) ** 2 + dy2
                    if d2 < nb and _strictly_valid(qx, qy, sA, sb, oA, ob, on):
                        nb = d2
                        nqx = qx
                        nqy = qy
            if nb >= best:
                break
            best = nb
            bqx = nqx
            bqy = nqy
    return bqx, bqy, True, coarse


# ===================================================================== public API
def find_safe_foothold(
    x,
    search_area: ConvexPolygon,
    invalid: Sequence[ConvexPolygon],
    method: str = "safe_regions",
    **options,
) -> "np.ndarray | None":
    """Closest valid foothold [m] to ``x`` (2,) (module doc), or ``None`` if the valid area
    is empty. ``method``: ``"safe_regions"`` (options ``first_seed``, ``seed_spacing``,
    ``refine``), ``"geometric"`` (no options) or ``"sampling"`` (options
    ``grid_spacing_m``, ``refine_levels``; its error bound is in the module doc)."""
    x = checked_point(x, "x")
    search_area = checked_polygon(search_area, "search_area")
    invalid = [checked_polygon(p, f"invalid[{i}]") for i, p in enumerate(invalid)]
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; expected one of {METHODS}")
    allowed = {
        "safe_regions": {"first_seed", "seed_spacing", "refine"},
        "geometric": set(),
        "sampling": {"grid_spacing_m", "refine_levels"},
    }[method]
    unknown = set(options) - allowed
    if unknown:
        raise ValueError(f"method {method!r} has no options {sorted(unknown)}")
    sV = np.ascontiguousarray(search_area.vertices)
    sA = np.ascontiguousarray(search_area.A)
    sb = np.ascontiguousarray(search_area.b)
    oV, oA, ob, on = pack_polygons(invalid)

    if method == "geometric":
        qx, qy, found = _geometric_kernel(x[0], x[1], sV, sA, sb, oV, oA, ob, on)
        return np.array((qx, qy)) if found else None

    if method == "sampling":
        h = options.get("grid_spacing_m", DEFAULT_GRID_SPACING_M)
        if not (isinstance(h, (int, float)) and math.isfinite(h) and h > 0.0):
            raise ValueError(f"grid_spacing_m must be a positive finite number, got {h}")
        levels = options.get("refine_levels", DEFAULT_REFINE_LEVELS)
        if isinstance(levels, bool) or not isinstance(levels, (int, np.integer)) or levels < 0:
            raise ValueError(f"refine_levels must be an integer >= 0, got {levels!r}")
        lo = sV.min(axis=0)
        hi = sV.max(axis=0)
        # grid p + h (i, j) in the bounding box: a window of the full grid around x
        nx = math.floor((hi[0] - x[0]) / h) - math.ceil((lo[0] - x[0]) / h) + 1
        ny = math.floor((hi[1] - x[1]) / h) - math.ceil((lo[1] - x[1]) / h) + 1
        if max(nx, 0) * max(ny, 0) > _MAX_SAMPLES:
            raise ValueError(f"grid_spacing_m {h} m gives {nx * ny} samples (limit {_MAX_SAMPLES})")
        qx, qy, found, _ = _sampling_kernel(
            x[0], x[1], lo[0], lo[1], hi[0], hi[1], float(h), int(levels), sA, sb, oA, ob, on
        )
        return np.array((qx, qy)) if found else None

    # safe regions
    if _strictly_valid(x[0], x[1], sA, sb, oA, ob, on):
        return x.copy()
    first = options.get("first_seed")
    if first is not None:
        first = checked_point(first, "first_seed")
        if not point_is_valid(first[0], first[1], sA, sb, sA.shape[0], oA, ob, on, 1e-9):
            log.warning("find_safe_foothold: first_seed %s is not valid; using grid seeds only",
                        first.tolist())
            first = None
    packed = find_convex_regions_packed(
        search_area,
        (oV, oA, ob, on),
        first,
        seed_spacing=options.get("seed_spacing", DEFAULT_SEED_SPACING_M),
        refine=options.get("refine", True),
    )
    if packed is None:
        return None
    q, _ = packed.closest_point(x)
    return q


@functools.lru_cache(maxsize=1)
def _limit_scene():
    """(reachable polygon, box 0.1 m around it, one overlapping invalid piece per reachable
    edge, one invalid tile per reachable edge)."""
    from lola.robot.parameters import REACHABLE_A, REACHABLE_B

    reach = ConvexPolygon.from_halfplanes(REACHABLE_A, REACHABLE_B)
    lo = reach.vertices.min(axis=0) - 0.1
    hi = reach.vertices.max(axis=0) + 0.1
    box = ConvexPolygon([lo, [hi[0], lo[1]], hi, [lo[0], hi[1]]])
    pieces = []
    for a, b in zip(reach.A, reach.b):
        # the part of the box beyond this edge of the reachable polygon
        pieces.append(ConvexPolygon.from_halfplanes(np.vstack((box.A, -a)),
                                                    np.concatenate((box.b, [-b]))))
    # tiles: the same area cut by the cones from the centroid through the vertices, so that
    # neighbouring tiles touch along seams (as lola.geometry.ground builds them)
    c = reach.centroid
    v = reach.vertices
    tiles = []
    for i, (a, b) in enumerate(zip(reach.A, reach.b)):
        u = v[i] - c
        w = v[(i + 1) % len(v)] - c
        rows = np.vstack((box.A, -a, [u[1], -u[0]], [-w[1], w[0]]))
        offs = np.concatenate((box.b, [-b, u[1] * c[0] - u[0] * c[1],
                                       -w[1] * c[0] + w[0] * c[1]]))
        tiles.append(ConvexPolygon.from_halfplanes(rows, offs))
    return reach, box, tuple(pieces), tuple(tiles)


def random_scene(
    rng: np.random.Generator,
    kind: str = "mixed",
    n_obstacles: "int | None" = None,
) -> tuple[ConvexPolygon, list[ConvexPolygon]]:
    """A random test/benchmark scene ``(search_area, invalid)`` in metres.

    kind: ``"rectangle"`` (a random rectangle 0.2-0.6 m wide), ``"reachable"`` (the
    reachable polygon ``REACHABLE_A x <= REACHABLE_B`` of ``lola.robot.parameters``),
    ``"limits"`` (a box 0.1 m larger than the reachable polygon, the unreachable part as
    one convex invalid polygon per reachable edge, overlapping at the corners), ``"tiles"``
    (the same box, the unreachable part tiled by cones from the reachable polygon's
    centroid: the tiles touch along seams), or ``"mixed"`` (one of the four at random). Obstacles: ``n_obstacles`` (default 1-8)
    convex hulls of 3-8 random points, 0.03-0.2 m in size, centred in the search area's
    bounding box (they may overlap each other and the limits)."""
    if kind == "mixed":
        kind = ("rectangle", "reachable", "limits", "tiles")[int(rng.integers(4))]
    invalid: list[ConvexPolygon] = []
    if kind == "rectangle":
        w, hgt = rng.uniform(0.2, 0.6, 2)
        c = rng.uniform(-0.2, 0.2, 2)
        search = ConvexPolygon(c + np.array([[-w, -hgt], [w, -hgt], [w, hgt], [-w, hgt]]) / 2)
    elif kind in ("reachable", "limits", "tiles"):
        reach, box, pieces, tiles = _limit_scene()
        search = reach if kind == "reachable" else box
        if kind == "limits":
            invalid.extend(pieces)
        elif kind == "tiles":
            invalid.extend(tiles)
    else:
        raise ValueError(f"unknown scene kind {kind!r}")
    lo = search.vertices.min(axis=0)
    hi = search.vertices.max(axis=0)
    n = int(rng.integers(1, 9)) if n_obstacles is None else int(n_obstacles)
    for _ in range(n):
        while True:
            size = rng.uniform(0.03, 0.2)
            c = rng.uniform(lo, hi)
            pts = c + rng.uniform(-0.5, 0.5, size=(int(rng.integers(3, 9)), 2)) * size
            try:
                invalid.append(ConvexPolygon(pts))
                break
            except ValueError:
                continue
    return search, invalid
