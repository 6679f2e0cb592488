"""Benchmark of the safe-foothold geometry (paper 6.1, 6.2, Table 1).

Random scenes: a stance foot (random position, yaw and swing side), 1-8 random obstacles
around it (spheres, capsules, triangles and boxes as SSVs of E; some tall enough to cast a
shadow, some overlapping each other and the kinematic limits), the invalid area of the
next foothold (``lola.geometry.ground.invalid_area``), a valid ideal foothold x_id and an
invalid requested foothold x_m = x_id + dx. For every scene:

- the three methods of ``lola.geometry.safe_foothold.find_safe_foothold`` (safe_regions
  seeded at x_id, geometric, sampling): time per call and error against an exact
  reference computed here independently (closest valid point among the projections of x_m
  onto every edge, every vertex and every edge-edge intersection, first valid by
  distance), itself cross-checked against a fine brute-force grid;
- sampling in detail: its plain grid (``refine_levels=0``) against a brute-force search of
  that grid, and its error bound (lola.geometry.safe_foothold module doc: for every disk
  B(c, h/sqrt2) inside the valid area, |x - q| <= |x - c| + h/sqrt2) against an
  independent disk oracle (:func:`sampling_bound`); the share of answers within one grid
  spacing h of the exact distance, over all scenes and over the scenes whose valid area
  near the exact point holds a disk of diameter h ("fat"; in slivers thinner than the grid
  sampling may answer far away or None);
- Drake's IRIS (``pydrake.geometry.optimization.Iris``) seeded at x_id with the invalid
  polygons as obstacles and the search area as domain: time, share of the valid area its
  single region covers, whether it contains the seed; next to it the coverage of the safe
  regions (all, and the first one, grown from x_id);

then paper Table 1: "Comp. A_s" (invalid_area + find_convex_regions for scenes with 4
obstacles) and "Find closest point" (closest_point_in_regions), with the paper's numbers.

    python experiments/safe_footholds.py                      # 1000 scenes
    python experiments/safe_footholds.py --scenes 200 --obstacles 4 --report r.json
    python experiments/safe_footholds.py --test --plots /tmp/plots

Times are wall-clock ``time.perf_counter_ns`` of single calls in this process after a
warm-up (numba compilation), with the garbage collector off while timing.
"""

from __future__ import annotations

import argparse
import gc
import json
import logging
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np
from numba import njit

from lola.experiment import machine_info
from lola.geometry.ground import InvalidArea, invalid_area, ssv_ground_polygon
from lola.geometry.polygon import ConvexPolygon
from lola.geometry.safe_foothold import (
    DEFAULT_GRID_SPACING_M,
    DEFAULT_REFINE_LEVELS,
    find_safe_foothold,
)
from lola.geometry.safe_regions import (
    DEFAULT_SEED_SPACING_M,
    PackedRegions,
    closest_point_in_regions,
    find_convex_regions,
    find_convex_regions_packed,
)
from lola.geometry.ssv import SSV, LineSSV, PointSSV, TriangleSSV, pack_ssvs
from lola.robot.parameters import MAX_STEP_YAW_RAD
from lola.visualization.ground_plots import foot_outline_world, save_ground_plot
from lola.geometry.next_foothold import compute_safe_regions, safe_regions_packed
from lola.world.environment import EnvironmentModel, Obstacle, box_obstacle

REPO = Path(__file__).resolve().parent.parent

log = logging.getLogger("safe_footholds")

METHODS = ("safe_regions", "geometric", "sampling")
#: Paper Table 1 (i7-4770S, QNX), microseconds.
PAPER_TABLE1_US = {"comp_A_s": (600.0, 2000.0), "find_closest_point": (4.0, 250.0)}
#: Acceptance targets of the issue on this machine, microseconds (avg, max).
TARGET_US = {"comp_A_s": (150.0, 600.0), "find_closest_point": (2.0, 20.0)}
#: Error bounds of the issue: safe regions within 1 mm of the exact distance.
SAFE_REGIONS_ERROR_BOUND_M = 1e-3
#: Validity tolerance [m] of the reference (points on a boundary are valid).
VALID_TOL_M = 1e-9
#: Spacing [m] of the brute-force grid that cross-checks the reference.
FINE_GRID_M = 5e-4
#: Spacing [m] of the grid that measures valid-area coverage.
COVERAGE_GRID_M = 1e-3
#: Obstacle kinds of the random scenes.
KINDS = ("sphere", "capsule", "triangle", "box")


# ============================================================================ scenes
@dataclass
class Scene:
    """One benchmark scene (world ground plane, metres)."""

    index: int
    stance_xy: np.ndarray
    stance_yaw_rad: float
    swing_side: str
    foot_yaw_rad: float
    ssvs: list[SSV]
    kinds: list[str]
    env: EnvironmentModel
    area: InvalidArea
    search: ConvexPolygon
    invalid: list[ConvexPolygon]
    x_ideal: np.ndarray
    x_requested: np.ndarray

    @property
    def n_obstacles(self) -> int:
        return len(self.kinds)


def _rot2(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s], [s, c]])


def _random_obstacle(rng: np.random.Generator, kind: str, centre_xy: np.ndarray,
                     obj_id: int) -> list[SSV]:
    """SSVs of one random obstacle near ``centre_xy`` (world, m)."""
    cx, cy = centre_xy
    if kind == "sphere":
        r = rng.uniform(0.01, 0.045)
        return [PointSSV([cx, cy, rng.uniform(r, 0.22)], r)]
    if kind == "capsule":
        r = rng.uniform(0.005, 0.03)
        length = rng.uniform(0.03, 0.22)
        th = rng.uniform(-math.pi, math.pi)
        d = 0.5 * length * np.array([math.cos(th), math.sin(th)])
        za, zb = rng.uniform(r, 0.25, 2)
        return [LineSSV([cx - d[0], cy - d[1], za], [cx + d[0], cy + d[1], zb], r)]
    if kind == "triangle":
        r = rng.uniform(0.0, 0.015)
        while True:
            pts = np.column_stack((centre_xy + rng.uniform(-0.08, 0.08, (3, 2)),
                                   rng.uniform(0.0, 0.2, 3)))
            try:
                return [TriangleSSV(pts[0], pts[1], pts[2], r)]
            except ValueError:
                continue
    if kind == "box":
        size = [rng.uniform(0.03, 0.15), rng.uniform(0.03, 0.15), rng.uniform(0.02, 0.25)]
        ob = box_obstacle(obj_id, [cx, cy, 0.5 * size[2]], size, rng.uniform(-math.pi, math.pi),
                          0.0, solid=False)
        return list(ob.ssvs)
    raise ValueError(f"unknown obstacle kind {kind!r}")


def _poly_arrays(polys: Sequence[np.ndarray]):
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


def _valid_points(p: np.ndarray, sA, sb, A, b, tol: float = VALID_TOL_M) -> np.ndarray:
    """(m,) bool: in the closed search area (sA, sb) and not deeper than ``tol`` inside any
    invalid polygon (A, b)."""
    ok = np.all(p @ sA.T - sb <= tol, axis=1)
    if A.shape[0]:
        res = np.einsum("pnk,mk->mpn", A, p) - b[None]  # (m, P, N)
        ok &= ~np.any(np.all(res < -tol, axis=2), axis=1)
    return ok


def make_scene(rng: np.random.Generator, n_obstacles: int, index: int,
               max_tries: int = 200) -> tuple[Scene, int]:
    """A random scene with ``n_obstacles`` obstacles and a non-empty valid area; returns
    (scene, number of rejected draws)."""
    rejected = 0
    for _ in range(max_tries):
        stance = rng.uniform(-1.0, 1.0, 2)
        stance_yaw = float(rng.uniform(-math.pi, math.pi))
        side = "left" if rng.random() < 0.5 else "right"
        sgn = 1.0 if side == "left" else -1.0
        foot_yaw = stance_yaw + float(rng.uniform(-MAX_STEP_YAW_RAD, MAX_STEP_YAW_RAD))
        R = _rot2(stance_yaw)
        stance_foot = ConvexPolygon(foot_outline_world(stance, stance_yaw))
        ssvs: list[SSV] = []
        kinds: list[str] = []
        env = EnvironmentModel()
        for o in range(n_obstacles):
            for _attempt in range(50):
                kind = KINDS[int(rng.integers(len(KINDS)))]
                local = np.array([rng.uniform(-0.3, 0.5), sgn * rng.uniform(0.05, 0.5)])
                obst = _random_obstacle(rng, kind, R @ local + stance, o)
                # the robot stands on the stance foot: no obstacle may overlap it
                if all(stance_foot.intersection(ssv_ground_polygon(s)) is None for s in obst):
                    ssvs.extend(obst)
                    kinds.append(kind)
                    # E: a box is one convex obstacle (box_obstacle flags it), the others
                    # one SSV each
                    env.add_obstacle(Obstacle(o, tuple(obst), kind, convex=kind == "box"))
                    break
        area = invalid_area(stance, stance_yaw, side, foot_yaw, ssvs)
        search = area.search_area
        invalid = list(area.all)
        sA, sb = search.A, search.b
        A, b, _ = _poly_arrays(area.all_vertices)
        # ideal foothold: a random valid point of the reachable polygon
        reach = area.reachable_vertices
        lo, hi = reach.min(axis=0), reach.max(axis=0)
        cand = rng.uniform(lo, hi, (400, 2))
        inside_reach = np.all(cand @ area.reachable.A.T - area.reachable.b < -1e-6, axis=1)
        cand = cand[inside_reach]
        ok = _valid_points(cand, sA, sb, A, b, tol=-1e-6)  # strictly valid (margin 1 um)
        if not np.any(ok):
            rejected += 1
            continue
        x_id = cand[np.flatnonzero(ok)[0]]
        # requested foothold: x_id moved by up to 0.25 m, invalid
        x_req = None
        for _k in range(200):
            rad = 0.25 * math.sqrt(rng.random())
            th = rng.uniform(-math.pi, math.pi)
            q = x_id + rad * np.array([math.cos(th), math.sin(th)])
            if not _valid_points(q[None], sA, sb, A, b, tol=-1e-6)[0]:
                x_req = q
                break
        if x_req is None:
            rejected += 1
            continue
        return Scene(index, stance, stance_yaw, side, foot_yaw, ssvs, kinds, env, area, search,
                     invalid, x_id, x_req), rejected
    raise RuntimeError(f"no valid scene with {n_obstacles} obstacles in {max_tries} draws")


# ============================================================================ reference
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
    sA, sb, _ = _poly_arrays([search_v])
    sA, sb = sA[0], sb[0]
    A, b, _ = _poly_arrays(polys_v)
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


@njit(cache=False)  # the script runs as __main__ and as a test import: no cache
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


@njit(cache=False)  # the script runs as __main__ and as a test import: no cache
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


@njit(cache=False)  # the script runs as __main__ and as a test import: no cache
def _in_convex(px, py, A, b, n, tol):
    for i in range(n):
        if A[i, 0] * px + A[i, 1] * py - b[i] > tol:
            return False
    return True


@njit(cache=False)  # the script runs as __main__ and as a test import: no cache
def _fine_grid_closest(px, py, radius, h, sA, sb, A, b, n):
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


@njit(cache=False)  # the script runs as __main__ and as a test import: no cache
def _coverage_counts(lox, loy, nx, ny, h, sA, sb, A, b, n, RA, Rb, Rn, IA, Ib, has_iris):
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
    A, b, n = _poly_arrays(polys)
    count = 0
    for i, v in enumerate(polys):
        for j in range(len(polys)):
            if j != i and np.all(v @ A[j, : n[j]].T - b[j, : n[j]] <= tol):
                if j > i or not np.all(polys[j] @ A[i, : n[i]].T - b[i, : n[i]] <= tol):
                    count += 1  # identical pairs count once
                    break
    return count


@njit(cache=False)  # the script runs as __main__ and as a test import: no cache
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


def _same_grid_closest(x, sV, h, sA, sb, A, b, n) -> np.ndarray | None:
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


def _pack_vertices(polys: Sequence[np.ndarray]) -> np.ndarray:
    """(P, N, 2) vertex arrays padded like :func:`_poly_arrays`."""
    N = max((len(v) for v in polys), default=1)
    V = np.zeros((len(polys), N, 2))
    for k, v in enumerate(polys):
        V[k, : len(v)] = v
    return V


@njit(cache=False)  # the script runs as __main__ and as a test import: no cache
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


@njit(cache=False)  # the script runs as __main__ and as a test import: no cache
def _nearest_disk_centre(px, py, inner, limit, f, r, sA, sb, V, A, b, n):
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
    c = _nearest_disk_centre(x[0], x[1], max(d_ref + r - 1e-9, 0.0), limit, DISK_GRID_M, r,
                             sA, sb, V, A, b, n)
    holds = not math.isfinite(c) if q is None else not c < limit
    fat = _nearest_disk_centre(x[0], x[1], max(d_ref + 0.5 * h - 1e-9, 0.0), d_ref + h,
                               DISK_GRID_M, 0.5 * h, sA, sb, V, A, b, n) <= d_ref + h
    return holds, bool(fat)


# ============================================================================ timing
def _stats(values: Sequence[float]) -> dict:
    a = np.asarray(values, dtype=float)
    if a.size == 0:
        return {"n": 0}
    return {"n": int(a.size), "avg": float(a.mean()), "min": float(a.min()),
            "p50": float(np.percentile(a, 50)),
            "p99": float(np.percentile(a, 99)), "max": float(a.max())}


def _time_call(fn: Callable[[], Any]) -> tuple[Any, float]:
    """(result, elapsed µs) of one call."""
    t0 = time.perf_counter_ns()
    out = fn()
    return out, (time.perf_counter_ns() - t0) * 1e-3


class _NoGC:
    """Garbage collector off (collected once on entry). A collection right before a timed
    call makes that call several times slower (measured: invalid_area 87 -> 286 µs, cold
    caches), so the phases run with gc off instead of collecting per call."""

    def __enter__(self):
        self._was = gc.isenabled()
        if self._was:
            gc.collect()
            gc.disable()

    def __exit__(self, *exc):
        if self._was:
            gc.enable()


def _iris_region(scene: Scene):
    """(ConvexPolygon or None, elapsed µs total, elapsed µs of the Iris call, error)."""
    from pydrake.geometry.optimization import HPolyhedron, Iris, IrisOptions, VPolytope

    t0 = time.perf_counter_ns()
    obstacles = [VPolytope(np.asfortranarray(v.T)) for v in scene.area.all_vertices]
    domain = HPolyhedron(scene.search.A, scene.search.b)
    t1 = time.perf_counter_ns()
    try:
        region = Iris(obstacles, scene.x_ideal, domain, IrisOptions())
    except Exception as err:  # noqa: BLE001 (IRIS failures are results, not crashes)
        t2 = time.perf_counter_ns()
        return None, (t2 - t0) * 1e-3, (t2 - t1) * 1e-3, str(err)
    t2 = time.perf_counter_ns()
    try:
        poly = ConvexPolygon.from_halfplanes(region.A(), region.b())
    except ValueError as err:
        return None, (t2 - t0) * 1e-3, (t2 - t1) * 1e-3, f"degenerate IRIS region: {err}"
    return poly, (t2 - t0) * 1e-3, (t2 - t1) * 1e-3, None


def _method_options(method: str, scene: Scene) -> dict:
    if method == "safe_regions":
        return {"first_seed": scene.x_ideal}
    return {}


# ============================================================================ runs
def run_methods(scenes: Sequence[Scene], reps: int) -> tuple[dict, list[dict]]:
    """Times, errors, IRIS and coverage for every scene."""
    times = {m: [] for m in METHODS}
    excess = {m: [] for m in METHODS}
    point_err = {m: [] for m in METHODS}
    bad_answers = {m: 0 for m in METHODS}
    none_answers = {m: 0 for m in METHODS}
    iris_total, iris_call = [], []
    iris_cov, iris_seed, iris_fail, iris_err_msgs, iris_invalid = [], [], 0, [], []
    sr_cov, sr_first_cov, sr_n_regions, sr_invalid = [], [], [], []
    sr_nr_cov, sr_nr_n, redundant = [], [], []
    ref_gap, ref_closer, sampling_closer, sampling_grid_mismatch = [], 0, 0, 0
    smp_err, smp_plain_err, smp_fat, smp_bound, smp_plain_bound = [], [], [], [], []
    smp_refined_farther = 0
    per_scene: list[dict] = []
    h_sampling = DEFAULT_GRID_SPACING_M
    t_start = time.perf_counter()
    for sc in scenes:
        if sc.index and sc.index % 100 == 0:
            print(f"  scene {sc.index}/{len(scenes)} ({time.perf_counter() - t_start:.0f} s)",
                  file=sys.stderr, flush=True)
        sV = np.asarray(sc.search.vertices)
        sA, sb = np.asarray(sc.search.A), np.asarray(sc.search.b)
        A, b, n = _poly_arrays(sc.area.all_vertices)
        redundant.append(n_redundant(sc.area.all_vertices))
        ref = reference_closest(sc.x_requested, sV, sc.area.all_vertices)
        d_ref = float(np.linalg.norm(ref - sc.x_requested))
        # cross-check of the reference with a fine brute-force grid around x
        gx, gy, g2 = _fine_grid_closest(sc.x_requested[0], sc.x_requested[1],
                                        d_ref + 3 * FINE_GRID_M, FINE_GRID_M, sA, sb, A, b, n)
        d_grid = math.sqrt(g2)
        ref_gap.append(d_grid - d_ref)
        if d_grid < d_ref - 1e-9:
            ref_closer += 1
        answers = {}
        with _NoGC():
            for m in METHODS:
                opts = _method_options(m, sc)
                for _ in range(reps):
                    q, us = _time_call(lambda: find_safe_foothold(
                        sc.x_requested, sc.search, sc.invalid, method=m, **opts))
                    times[m].append(us)
                answers[m] = q
        for m in METHODS:
            q = answers[m]
            if q is None:
                none_answers[m] += 1
                continue
            if not robust_valid(np.asarray(q, dtype=float)[None], None, sA, sb, A, b,
                                n_uniform=3600)[0]:
                bad_answers[m] += 1
            dq = float(np.linalg.norm(q - sc.x_requested))
            excess[m].append(dq - d_ref)
            point_err[m].append(float(np.linalg.norm(q - ref)))
            if m == "sampling" and dq < d_ref - 1e-9:
                sampling_closer += 1
        # sampling: the plain grid (refine_levels=0) against brute force over that grid; the
        # refined answer never farther; the error bound by the independent disk oracle
        x = sc.x_requested
        q_plain = find_safe_foothold(x, sc.search, sc.invalid, method="sampling",
                                     refine_levels=0)
        g = _same_grid_closest(x, sV, h_sampling, sA, sb, A, b, n)
        if (g is None) != (q_plain is None) or (
                g is not None and abs(math.dist(g, x) - math.dist(q_plain, x)) > 1e-12):
            sampling_grid_mismatch += 1
        q_ref = answers["sampling"]
        if q_ref is not None and (q_plain is None
                                  or math.dist(q_ref, x) > math.dist(q_plain, x) + 1e-12):
            smp_refined_farther += 1
        Vv = _pack_vertices(sc.area.all_vertices)
        for q, errs, bounds in ((q_ref, smp_err, smp_bound),
                                (q_plain, smp_plain_err, smp_plain_bound)):
            errs.append(math.inf if q is None else math.dist(q, x) - d_ref)
            ok, fat = sampling_bound(x, q, d_ref, h_sampling, sV, sA, sb, Vv, A, b, n)
            bounds.append(ok)
        smp_fat.append(fat)
        # safe regions and IRIS, coverage of the valid area
        regions = find_convex_regions(sc.search, sc.invalid, sc.x_ideal)
        regions_nr = find_convex_regions(sc.search, sc.invalid, sc.x_ideal, refine=False)
        with _NoGC():
            iris, t_tot, t_call, err = _iris_region(sc)
        iris_total.append(t_tot)
        iris_call.append(t_call)
        if iris is None:
            iris_fail += 1
            if len(iris_err_msgs) < 5:
                iris_err_msgs.append(err)
        RA, Rb, Rn = _poly_arrays([np.asarray(r.vertices) for r in regions])
        IA = np.asarray(iris.A) if iris is not None else np.zeros((1, 2))
        Ib = np.asarray(iris.b) if iris is not None else np.ones(1)
        lo = sV.min(axis=0)
        hi = sV.max(axis=0)
        nx = int(math.ceil((hi[0] - lo[0]) / COVERAGE_GRID_M))
        ny = int(math.ceil((hi[1] - lo[1]) / COVERAGE_GRID_M))
        cnt = _coverage_counts(lo[0], lo[1], nx, ny, COVERAGE_GRID_M, sA, sb, A, b, n,
                               RA, Rb, Rn, IA, Ib, iris is not None)
        n_valid = max(int(cnt[0]), 1)
        RA2, Rb2, Rn2 = _poly_arrays([np.asarray(r.vertices) for r in regions_nr])
        cnt_nr = _coverage_counts(lo[0], lo[1], nx, ny, COVERAGE_GRID_M, sA, sb, A, b, n,
                                  RA2, Rb2, Rn2, IA, Ib, False)
        sr_nr_cov.append(cnt_nr[1] / n_valid)
        sr_nr_n.append(len(regions_nr))
        sr_cov.append(cnt[1] / n_valid)
        sr_first_cov.append(cnt[2] / n_valid)
        sr_n_regions.append(len(regions))
        sr_invalid.append(int(cnt[4]))
        if iris is not None:
            iris_cov.append(cnt[3] / n_valid)
            iris_seed.append(bool(iris.contains(sc.x_ideal)))
            iris_invalid.append(int(cnt[5]))
        per_scene.append({
            "index": sc.index, "n_obstacles": sc.n_obstacles, "n_ssvs": len(sc.ssvs),
            "n_invalid_polygons": len(sc.invalid), "d_ref_m": d_ref,
            "answers": {m: (None if answers[m] is None else np.asarray(answers[m]).tolist())
                        for m in METHODS},
            "reference": ref.tolist(), "regions": regions, "iris": iris,
            "valid_area_m2": cnt[0] * COVERAGE_GRID_M ** 2,
            "coverage_safe_regions": sr_cov[-1],
            "coverage_iris": iris_cov[-1] if iris is not None else None,
        })
    out = {"methods": {}, "iris": {}, "coverage": {}, "reference_check": {}}
    for m in METHODS:
        out["methods"][m] = {
            "time_us": _stats(times[m]),
            "distance_excess_m": _stats(excess[m]),
            "point_error_m": _stats(point_err[m]),
            "n_invalid_answers": bad_answers[m],
            "n_none_answers": none_answers[m],
        }
    fat = np.asarray(smp_fat, dtype=bool)

    def _shares(err, bound):
        err = np.asarray(err, dtype=float)
        return {
            "share_within_grid_spacing": float(np.mean(err <= h_sampling)),
            "share_within_grid_spacing_where_fat": (
                float(np.mean(err[fat] <= h_sampling)) if fat.any() else None),
            "max_error_where_fat_m": float(np.max(err[fat])) if fat.any() else None,
            "max_error_m": float(np.max(err)),
            "n_bound_violations": int(np.count_nonzero(~np.asarray(bound, dtype=bool))),
        }

    smp = out["methods"]["sampling"]
    smp["grid_spacing_m"] = h_sampling
    smp["refine_levels"] = DEFAULT_REFINE_LEVELS
    # None answers count as not within; fat: a disk of diameter h inside the valid area
    # with its centre within d* + h of x (see sampling_bound)
    smp.update(_shares(smp_err, smp_bound))
    smp["n_fat_scenes"] = int(np.count_nonzero(fat))
    smp["plain_grid"] = _shares(smp_plain_err, smp_plain_bound)
    smp["plain_grid"]["n_differs_from_brute_force_grid"] = sampling_grid_mismatch
    smp["n_differs_from_brute_force_grid"] = sampling_grid_mismatch
    smp["n_refined_farther_than_plain_grid"] = smp_refined_farther
    smp["disk_oracle_grid_m"] = DISK_GRID_M
    out["methods"]["safe_regions"]["seed_spacing_m"] = DEFAULT_SEED_SPACING_M
    out["iris"] = {
        "time_us": _stats(iris_total),
        "iris_call_time_us": _stats(iris_call),
        "coverage_of_valid_area": _stats(iris_cov),
        "contains_seed_share": float(np.mean(iris_seed)) if iris_seed else None,
        "n_failed": iris_fail,
        "failures": iris_err_msgs,
        "n_scenes_with_invalid_points": int(np.count_nonzero(iris_invalid)),
    }
    out["coverage"] = {
        "grid_m": COVERAGE_GRID_M,
        "safe_regions": _stats(sr_cov),
        "safe_regions_share_scenes_full": float(np.mean(np.asarray(sr_cov) >= 0.999)),
        "safe_regions_first_region": _stats(sr_first_cov),
        "safe_regions_without_refinement": _stats(sr_nr_cov),
        "n_regions_without_refinement": _stats(sr_nr_n),
        "iris_single_region": _stats(iris_cov),
        "n_regions": _stats(sr_n_regions),
        "n_scenes_regions_with_invalid_points": int(np.count_nonzero(sr_invalid)),
    }
    out["invalid_polygons"] = {
        "n": _stats([len(s.invalid) for s in scenes]),
        "n_edges": _stats([sum(len(v) for v in s.area.all_vertices) for s in scenes]),
        "n_contained_in_another": _stats(redundant),
    }
    out["reference_check"] = {
        "fine_grid_m": FINE_GRID_M,
        "n_scenes": len(ref_gap),
        "n_grid_closer_than_reference": ref_closer,
        "n_sampling_closer_than_reference": sampling_closer,
        "grid_minus_reference_m": _stats(ref_gap),
    }
    return out, per_scene


def run_table1(scenes: Sequence[Scene], reps: int, queries: int, loop: int,
               rng: np.random.Generator) -> dict:
    """Paper Table 1: Comp. A_s and Find closest point.

    Comp. A_s is the robot's real-time call, ``compute_safe_regions`` as
    ``SafeRegionsSystem.compute`` makes it, from the environment model E (its cached packed
    SSVs: a box is one convex obstacle) and the stance foot: invalid area, then Algorithm 1
    with the reachable polygon as the domain and the enlarged obstacles as invalid
    polygons, giving the packed regions the adaptation queries (their ConvexPolygon objects
    are built on first access, for plots and the exact mode, not in this call). Per scene
    the best of ``reps`` calls (the other processes of this machine only add time); avg and
    max are over scenes. All single calls are kept as well, and the parts and other paths are timed
    next to it: invalid_area from E, safe_regions_packed; the paper's construction (per-SSV
    polygons from the SSV list, search area with the kinematic pieces as invalid polygons,
    the path this row measured before) with and without refinement; the ConvexPolygon-list
    API (find_convex_regions) on that.
    Find closest point: per query point the best of 3 loops of ``loop`` calls gives the
    average; the max is the worst query point's best of 3 single calls (all single calls
    are kept as well)."""
    total, t_area, t_regions, t_norefine, t_area_ssvs = [], [], [], [], []
    best_total, best_cpu, loop_cpu, best_list_path, first_total = [], [], [], [], []
    loop_avg, single, single_list, t_pack, single_best = [], [], [], [], []
    best_parts, best_paper, best_paper_nr = [], [], []
    n_regions, n_polys_E, n_polys_ssv, t_pack_E = [], [], [], []
    for sc in scenes:
        scene_times, scene_cpu, scene_list, scene_parts, scene_paper, scene_paper_nr = (
            [], [], [], [], [], [])
        env = sc.env
        # E keeps its SSVs packed, rebuilt when E changes (EnvironmentModel.packed): done
        # here, timed on its own; the calls below use that cache (the same E every call)
        t_pack_E.append(_time_call(env.packed)[1])
        with _NoGC():
            for _ in range(reps):
                # the robot's real-time call: from E and the stance foot to the regions
                c0 = time.thread_time_ns()
                t0 = time.perf_counter_ns()
                sr = compute_safe_regions(0, sc.swing_side, sc.x_ideal, sc.foot_yaw_rad,
                                          sc.stance_xy, sc.stance_yaw_rad, env)
                t1 = time.perf_counter_ns()
                scene_cpu.append((time.thread_time_ns() - c0) * 1e-3)
                scene_times.append((t1 - t0) * 1e-3)
                # its parts: invalid area from E, Algorithm 1 (packed regions)
                t2 = time.perf_counter_ns()
                area = invalid_area(sc.stance_xy, sc.stance_yaw_rad, sc.swing_side,
                                    sc.foot_yaw_rad, env)
                t3 = time.perf_counter_ns()
                packed = safe_regions_packed(area, sc.x_ideal)
                t4 = time.perf_counter_ns()
                t_area.append((t3 - t2) * 1e-3)
                t_regions.append((t4 - t3) * 1e-3)
                scene_parts.append((t4 - t2) * 1e-3)
                # the paper's construction: per-SSV polygons, search area + kinematic pieces
                t5 = time.perf_counter_ns()
                area_s = invalid_area(sc.stance_xy, sc.stance_yaw_rad, sc.swing_side,
                                      sc.foot_yaw_rad, sc.ssvs)
                t6 = time.perf_counter_ns()
                find_convex_regions_packed(area_s.search_area, area_s.packed(), sc.x_ideal)
                t7 = time.perf_counter_ns()
                t_area_ssvs.append((t6 - t5) * 1e-3)
                scene_paper.append((t7 - t5) * 1e-3)
                # ... without refinement (paper Algorithm 1 with the seed grid only)
                t8 = time.perf_counter_ns()
                area_s = invalid_area(sc.stance_xy, sc.stance_yaw_rad, sc.swing_side,
                                      sc.foot_yaw_rad, sc.ssvs)
                find_convex_regions_packed(area_s.search_area, area_s.packed(), sc.x_ideal,
                                           refine=False)
                t9 = time.perf_counter_ns()
                scene_paper_nr.append((t9 - t8) * 1e-3)
                t_norefine.append((t9 - t8) * 1e-3)
                # the object path: ConvexPolygon views in, a list of ConvexPolygon out
                t10 = time.perf_counter_ns()
                area2 = invalid_area(sc.stance_xy, sc.stance_yaw_rad, sc.swing_side,
                                     sc.foot_yaw_rad, sc.ssvs)
                find_convex_regions(area2.search_area, area2.all, sc.x_ideal)
                scene_list.append((time.perf_counter_ns() - t10) * 1e-3)
        total.extend(scene_times)
        first_total.append(scene_times[0])
        best_total.append(min(scene_times))
        best_cpu.append(min(scene_cpu))
        best_list_path.append(min(scene_list))
        best_parts.append(min(scene_parts))
        best_paper.append(min(scene_paper))
        best_paper_nr.append(min(scene_paper_nr))
        regions = list(sr.regions)
        n_regions.append(len(regions))
        n_polys_E.append(len(area.invalid_n))
        n_polys_ssv.append(len(area_s.invalid_n))
        if not regions or packed is None:
            continue
        t_pack.append(_time_call(lambda: PackedRegions(regions))[1])
        # query points: random points of the search area's bounding box grown by 5 cm
        lo = area.search_area_vertices.min(axis=0) - 0.05
        hi = area.search_area_vertices.max(axis=0) + 0.05
        pts = rng.uniform(lo, hi, (queries, 2))
        closest_point_in_regions(regions, pts[0])  # pack the list once (cached)
        with _NoGC():
            for p in pts:
                best = best_c = math.inf
                for _rep in range(3):
                    c0 = time.thread_time_ns()
                    t0 = time.perf_counter_ns()
                    for _ in range(loop):
                        closest_point_in_regions(packed, p)
                    best = min(best, (time.perf_counter_ns() - t0) * 1e-3 / loop)
                    best_c = min(best_c, (time.thread_time_ns() - c0) * 1e-3 / loop)
                loop_avg.append(best)
                loop_cpu.append(best_c)
                point_single = []
                for _ in range(3):
                    _, us = _time_call(lambda: closest_point_in_regions(packed, p))
                    point_single.append(us)
                    _, us = _time_call(lambda: closest_point_in_regions(regions, p))
                    single_list.append(us)
                single.extend(point_single)
                single_best.append(min(point_single))
    comp = {"avg_us": float(np.mean(best_total)), "max_us": float(np.max(best_total)),
            "best_of_reps_us": _stats(best_total), "all_calls_us": _stats(total),
            "first_call_per_scene_us": _stats(first_total),
            "cpu_time_best_of_reps_us": _stats(best_cpu),
            "path": "compute_safe_regions(step, foot, x_id, foot_yaw, stance_xy, stance_yaw, E)"
                    " = invalid_area(E) -> safe_regions_packed (reachable polygon as the "
                    "domain, enlarged obstacles) -> PackedRegions (their ConvexPolygons are "
                    "built on first access, outside this call)",
            "breakdown_us": {"invalid_area_from_E": _stats(t_area),
                             "safe_regions_packed": _stats(t_regions),
                             "invalid_area_from_ssv_list_per_ssv": _stats(t_area_ssvs)},
            "parts_best_of_reps_us": _stats(best_parts),
            "pack_E_after_a_change_us": _stats(t_pack_E),
            "paper_construction_best_of_reps_us": _stats(best_paper),
            "paper_construction_without_refinement_best_of_reps_us": _stats(best_paper_nr),
            "paper_construction_path": "invalid_area(SSV list, per-SSV polygons) -> "
                                       "find_convex_regions_packed(search_area, all "
                                       "invalid polygons incl. kinematic pieces, x_id)",
            "convex_polygon_path_best_of_reps_us": _stats(best_list_path),
            "n_regions": _stats(n_regions),
            "n_invalid_polygons_from_E": _stats(n_polys_E),
            "n_invalid_polygons_per_ssv": _stats(n_polys_ssv),
            "paper_avg_us": PAPER_TABLE1_US["comp_A_s"][0],
            "paper_max_us": PAPER_TABLE1_US["comp_A_s"][1],
            "target_avg_us": TARGET_US["comp_A_s"][0], "target_max_us": TARGET_US["comp_A_s"][1]}
    cp = {"avg_us": float(np.mean(loop_avg)), "max_us": float(np.max(single_best)),
          "single_call_best_of_3_us": _stats(single_best),
          "loop_avg_us": _stats(loop_avg), "single_call_us": _stats(single),
          "cpu_time_loop_avg_us": _stats(loop_cpu),
          "single_call_region_list_us": _stats(single_list),
          "pack_regions_us": _stats(t_pack),
          "paper_avg_us": PAPER_TABLE1_US["find_closest_point"][0],
          "paper_max_us": PAPER_TABLE1_US["find_closest_point"][1],
          "target_avg_us": TARGET_US["find_closest_point"][0],
          "target_max_us": TARGET_US["find_closest_point"][1]}
    return {"comp_A_s": comp, "find_closest_point": cp}


def warm_up(scenes: Sequence[Scene]) -> float:
    """Run every timed function on a few scenes (numba compilation); returns seconds."""
    t0 = time.perf_counter()
    for sc in scenes[:3]:
        for m in METHODS:
            find_safe_foothold(sc.x_requested, sc.search, sc.invalid, method=m,
                               **_method_options(m, sc))
        area = invalid_area(sc.stance_xy, sc.stance_yaw_rad, sc.swing_side, sc.foot_yaw_rad,
                            sc.ssvs)
        invalid_area(sc.stance_xy, sc.stance_yaw_rad, sc.swing_side, sc.foot_yaw_rad,
                     pack_ssvs(sc.ssvs))  # read-only packed arrays: their own numba types
        compute_safe_regions(0, sc.swing_side, sc.x_ideal, sc.foot_yaw_rad, sc.stance_xy,
                             sc.stance_yaw_rad, sc.env)
        find_convex_regions_packed(area.search_area, area.packed(), sc.x_ideal)
        find_convex_regions_packed(area.search_area, area.packed(), sc.x_ideal, refine=False)
        regions = find_convex_regions(area.search_area, area.all, sc.x_ideal)
        if regions:
            packed = PackedRegions(regions)
            for _ in range(100):
                closest_point_in_regions(packed, sc.x_requested)
        _iris_region(sc)
        sV = np.asarray(sc.search.vertices)
        A, b, n = _poly_arrays(sc.area.all_vertices)
        _fine_grid_closest(sc.x_requested[0], sc.x_requested[1], 0.01, FINE_GRID_M,
                           np.asarray(sc.search.A), np.asarray(sc.search.b), A, b, n)
        RA, Rb, Rn = _poly_arrays([np.asarray(r.vertices) for r in regions] or [sV])
        _coverage_counts(sV[0, 0], sV[0, 1], 2, 2, 0.01, np.asarray(sc.search.A),
                         np.asarray(sc.search.b), A, b, n, RA, Rb, Rn, np.zeros((1, 2)),
                         np.ones(1), False)
    return time.perf_counter() - t0


# ============================================================================ output
def _git_state() -> dict:
    """HEAD commit and the uncommitted files of lola/geometry (the code measured)."""
    import subprocess

    def git(*args: str) -> str:
        try:
            return subprocess.run(["git", "-C", str(REPO), *args], capture_output=True,
                                  text=True, timeout=10).stdout.rstrip("\n")
        except (OSError, subprocess.SubprocessError):
            return ""

    dirty = [line[3:] for line in git("status", "--porcelain", "--", "lola/geometry",
                                      "lola/world").splitlines()]
    return {"head": git("rev-parse", "--short", "HEAD").strip(),
            "uncommitted_geometry_files": dirty}


def format_table(report: dict) -> str:
    L = []
    cfg = report["config"]
    L.append(f"Safe-foothold benchmark: {cfg['scenes']} scenes, {cfg['obstacles'][0]}-"
             f"{cfg['obstacles'][1]} obstacles, seed {cfg['seed']}  ({report['machine']['cpu']}, "
             f"{report['machine']['cpus_available']} CPUs, load average at start "
             f"{(report['load_average_at_start'] or [math.nan])[0]:.1f}, Python loop of 3 M "
             f"additions {report['machine']['python_loop_3M_additions_s']:.2f} s"
             f"; git {report['git']['head']}"
             + (f" + uncommitted {', '.join(report['git']['uncommitted_geometry_files'])}"
                if report['git']['uncommitted_geometry_files'] else "") + ")")
    sc = report["scenes"]
    L.append(f"  SSVs per scene {sc['n_ssvs']['avg']:.1f} avg / {sc['n_ssvs']['max']:.0f} max, "
             f"invalid polygons {sc['n_invalid_polygons']['avg']:.1f} avg / "
             f"{sc['n_invalid_polygons']['max']:.0f} max, distance x_m -> valid "
             f"{1e3 * sc['d_ref_m']['avg']:.1f} mm avg")
    ip = report["invalid_polygons"]
    L.append(f"  invalid polygon edges {ip['n_edges']['avg']:.0f} avg / {ip['n_edges']['max']:.0f}"
             f" max; polygons contained in another {ip['n_contained_in_another']['avg']:.1f} avg"
             f" / {ip['n_contained_in_another']['max']:.0f} max")
    L.append("")
    L.append(f"{'method':<14}{'avg µs':>10}{'p99 µs':>10}{'max µs':>10}"
             f"{'err avg mm':>12}{'err max mm':>12}{'invalid':>9}")
    for m in METHODS:
        r = report["methods"][m]
        t, e = r["time_us"], r["distance_excess_m"]
        e_avg, e_max = (0.0 if abs(v) < 1e-12 else v for v in (e["avg"], e["max"]))
        L.append(f"{m:<14}{t['avg']:>10.1f}{t['p99']:>10.1f}{t['max']:>10.1f}"
                 f"{1e3 * e_avg:>12.4f}{1e3 * e_max:>12.4f}{r['n_invalid_answers']:>9d}")
    ir = report["iris"]
    L.append(f"{'IRIS':<14}{ir['time_us']['avg']:>10.1f}{ir['time_us']['p99']:>10.1f}"
             f"{ir['time_us']['max']:>10.1f}{'(one region)':>24}")
    L.append("  (err = distance to the answer minus exact distance to the valid area; invalid ="
             " answers inside an invalid polygon)")
    smp = report["methods"]["sampling"]
    pg = smp["plain_grid"]
    fat_pct = (lambda v: "n/a" if v is None else f"{100 * v:.1f} %")
    L.append(f"  sampling grid {1e3 * smp['grid_spacing_m']:.0f} mm + {smp['refine_levels']} "
             f"refinement levels: error within one spacing in "
             f"{100 * smp['share_within_grid_spacing']:.1f} % of all scenes, in "
             f"{fat_pct(smp['share_within_grid_spacing_where_fat'])} of the "
             f"{smp['n_fat_scenes']} where the valid area near x* holds a disk of diameter "
             f"h (max {1e3 * (smp['max_error_where_fat_m'] or 0.0):.1f} mm there); "
             f"bound |x - q| <= |x - c| + h/sqrt2 violated in {smp['n_bound_violations']}")
    L.append(f"  plain grid (refine_levels=0, the paper's method): within one spacing in "
             f"{100 * pg['share_within_grid_spacing']:.1f} % / where fat "
             f"{fat_pct(pg['share_within_grid_spacing_where_fat'])} (max "
             f"{1e3 * (pg['max_error_where_fat_m'] or 0.0):.1f} mm), bound violated in "
             f"{pg['n_bound_violations']}; differs from a brute-force search of its grid in "
             f"{smp['n_differs_from_brute_force_grid']} scenes; refined farther than plain in "
             f"{smp['n_refined_farther_than_plain_grid']}")
    rc = report["reference_check"]
    L.append(f"  reference vs {1e3 * rc['fine_grid_m']:.1f} mm brute-force grid: "
             f"{rc['n_grid_closer_than_reference']} of {rc['n_scenes']} grids closer than the "
             f"reference, grid - reference {1e3 * rc['grid_minus_reference_m']['avg']:.3f} mm avg"
             f" / {1e3 * rc['grid_minus_reference_m']['max']:.3f} mm max")
    L.append("")
    cov = report["coverage"]
    L.append(f"Coverage of the valid area ({1e3 * cov['grid_m']:.0f} mm grid)   "
             f"{'avg':>7}{'min':>8}{'p50':>8}")
    for key, label in (("safe_regions", "safe regions (all)"),
                       ("safe_regions_first_region", "safe regions (first, at x_id)"),
                       ("safe_regions_without_refinement", "safe regions (refine=False)"),
                       ("iris_single_region", "IRIS (single region at x_id)")):
        s = cov[key]
        if s.get("n", 0):
            L.append(f"  {label:<38}{100 * s['avg']:>6.1f}%{100 * s['min']:>7.1f}%"
                     f"{100 * s['p50']:>7.1f}%")
    L.append(f"  safe regions per scene {cov['n_regions']['avg']:.1f} avg / "
             f"{cov['n_regions']['max']:.0f} max; scenes fully covered (>= 99.9 %) "
             f"{100 * cov['safe_regions_share_scenes_full']:.1f} %")
    seed = ir["contains_seed_share"]
    L.append(f"  IRIS: contains the seed in {100 * seed:.1f} % of scenes, failed in "
             f"{ir['n_failed']}, Iris() call alone {ir['iris_call_time_us']['avg']:.0f} µs avg")
    L.append("")
    t1 = report["table1"]
    L.append("(Comp. A_s per scene: best of the repetitions; find closest point: avg of the "
             "best of 3 loops, max of the best of 3 single calls per query point)")
    L.append(f"Paper Table 1 ({t1['n_scenes']} scenes with {t1['n_obstacles']} obstacles)"
             f"{'avg µs':>10}{'max µs':>10}   paper avg/max (i7-4770S)   target avg/max")
    c = t1["comp_A_s"]
    L.append(f"  {'Comp. A_s':<44}{c['avg_us']:>10.1f}{c['max_us']:>10.1f}"
             f"   {c['paper_avg_us']:>6.0f} / {c['paper_max_us']:<6.0f}"
             f"             {c['target_avg_us']:.0f} / {c['target_max_us']:.0f}")
    f = t1["find_closest_point"]
    L.append(f"  {'Find closest point':<44}{f['avg_us']:>10.2f}{f['max_us']:>10.2f}"
             f"   {f['paper_avg_us']:>6.0f} / {f['paper_max_us']:<6.0f}"
             f"             {f['target_avg_us']:.0f} / {f['target_max_us']:.0f}")
    L.append("  Comp. A_s = compute_safe_regions from E and the stance foot (the robot's "
             "call: invalid area, Algorithm 1 on the reachable polygon, packed regions)")
    bd = c["breakdown_us"]
    pt, pp, pn = (c["parts_best_of_reps_us"], c["paper_construction_best_of_reps_us"],
                  c["paper_construction_without_refinement_best_of_reps_us"])
    L.append(f"  parts avg/max µs (all calls): invalid_area(E) {bd['invalid_area_from_E']['avg']:.1f}"
             f"/{bd['invalid_area_from_E']['max']:.1f}, safe_regions_packed "
             f"{bd['safe_regions_packed']['avg']:.1f}/{bd['safe_regions_packed']['max']:.1f}; "
             f"both, best of reps {pt['avg']:.1f}/{pt['max']:.1f}")
    L.append(f"  paper construction (per-SSV polygons, search area + kinematic pieces; "
             f"{c['n_invalid_polygons_per_ssv']['avg']:.1f} invalid polygons avg vs "
             f"{c['n_invalid_polygons_from_E']['avg']:.1f} from E): {pp['avg']:.1f} avg / "
             f"{pp['max']:.1f} max µs, refine=False {pn['avg']:.1f} / {pn['max']:.1f}; "
             f"invalid_area from the SSV list {bd['invalid_area_from_ssv_list_per_ssv']['avg']:.1f}"
             f" avg")
    fc = c["first_call_per_scene_us"]
    L.append(f"  Comp. A_s first call per scene (colder caches): {fc['avg']:.1f} avg / "
             f"{fc['max']:.1f} max µs; all calls {c['all_calls_us']['avg']:.1f} avg / "
             f"{c['all_calls_us']['max']:.1f} max; packing E once after a change of E "
             f"(before the calls) {c['pack_E_after_a_change_us']['avg']:.1f} avg / "
             f"{c['pack_E_after_a_change_us']['max']:.1f} max")
    cpp = c["convex_polygon_path_best_of_reps_us"]
    L.append(f"  paper construction through ConvexPolygon lists (area.all -> find_convex_regions):"
             f" {cpp['avg']:.1f} avg / {cpp['max']:.1f} max µs")
    L.append(f"  thread CPU time (not counting time other processes take): Comp. A_s "
             f"{c['cpu_time_best_of_reps_us']['avg']:.1f} avg / "
             f"{c['cpu_time_best_of_reps_us']['max']:.1f} max, find closest point "
             f"{f['cpu_time_loop_avg_us']['avg']:.2f} avg µs")
    L.append(f"  Table 1 scenes: {t1['n_ssvs']['avg']:.1f} SSVs, "
             f"{c['n_regions']['avg']:.1f} safe regions avg")
    L.append(f"  Find closest point: loop avg {f['loop_avg_us']['avg']:.2f} µs, single call "
             f"avg {f['single_call_us']['avg']:.2f} / p99 {f['single_call_us']['p99']:.2f} / "
             f"max {f['single_call_us']['max']:.2f} µs (all single calls, PackedRegions); "
             f"region list "
             f"avg {f['single_call_region_list_us']['avg']:.2f} / max "
             f"{f['single_call_region_list_us']['max']:.2f} µs")
    acc = report["acceptance"]
    L.append("  targets met: " + ", ".join(f"{k} {'yes' if v else 'NO'}" for k, v in acc.items()))
    return "\n".join(L)


def pick_plot_scenes(scenes: Sequence[Scene], per_scene: Sequence[dict], n: int) -> list[int]:
    """Indices of example scenes: the scenes whose valid area is at least 15 % of the search
    area and that need at least two safe regions, spread over the obstacle counts (most
    regions first for each count); filled up with the other scenes."""
    good: dict[int, list[int]] = {}
    for i, (sc, ps) in enumerate(zip(scenes, per_scene)):
        if ps["valid_area_m2"] >= 0.15 * sc.search.area and len(ps["regions"]) >= 2:
            good.setdefault(sc.n_obstacles, []).append(i)
    for k in good:
        good[k].sort(key=lambda i: -len(per_scene[i]["regions"]))
    out: list[int] = []
    while len(out) < n and any(good.values()):
        for k in sorted(good, reverse=True):
            if good[k] and len(out) < n:
                out.append(good[k].pop(0))
    out += [i for i in range(len(scenes)) if i not in out][: n - len(out)]
    return out


def write_plots(out_dir: Path, scenes: Sequence[Scene], per_scene: Sequence[dict],
                n: int = 4) -> list[Path]:
    """Example scene pictures with the three methods' answers and the IRIS region."""
    paths = []
    for i in pick_plot_scenes(scenes, per_scene, n):
        sc, ps = scenes[i], per_scene[i]
        ans = {f"{m}": ps["answers"][m] for m in METHODS}
        ans["exact reference"] = ps["reference"]
        extra = {"IRIS region (seed $x_{id}$)": ps["iris"]} if ps["iris"] is not None else None
        iris = (f"{100 * ps['coverage_iris']:.1f} %" if ps["coverage_iris"] is not None
                else "failed")
        title = (f"scene {sc.index}: {sc.n_obstacles} obstacles ({', '.join(sc.kinds)}), "
                 f"{len(sc.ssvs)} SSVs\n{len(ps['regions'])} safe regions covering "
                 f"{100 * ps['coverage_safe_regions']:.1f} % of the valid area, "
                 f"IRIS {iris}; $|x_m - x_m^*|$ = {1e3 * ps['d_ref_m']:.1f} mm")
        p = save_ground_plot(
            out_dir / f"safe_footholds_scene_{sc.index:04d}.png", sc.area, ps["regions"],
            sc.x_ideal, ps["answers"]["safe_regions"],
            (sc.stance_xy[0], sc.stance_xy[1], sc.stance_yaw_rad),
            x_requested=sc.x_requested, answers=ans, extra_regions=extra, title=title)
        paths.append(p)
    return paths


def _obstacle_range(text: str) -> tuple[int, int]:
    try:
        parts = [int(p) for p in text.split("-")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"--obstacles must be N or LO-HI, got {text!r}") from None
    lo, hi = (parts[0], parts[0]) if len(parts) == 1 else (parts[0], parts[1])
    if len(parts) > 2 or lo < 1 or hi < lo or hi > 8:
        raise argparse.ArgumentTypeError(f"--obstacles must lie in 1-8 with LO <= HI, got {text!r}")
    return lo, hi


def main(argv: Sequence[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenes", type=int, default=1000, help="number of random scenes")
    parser.add_argument("--obstacles", type=_obstacle_range, default=(1, 8),
                        help="obstacles per scene, N or LO-HI within 1-8 (default 1-8)")
    parser.add_argument("--table1-obstacles", type=int, default=4,
                        help="obstacles per scene for paper Table 1 (default 4)")
    parser.add_argument("--seed", type=int, default=0, help="random seed")
    parser.add_argument("--reps", type=int, default=3, help="timed calls per scene and method")
    parser.add_argument("--report", type=Path, help="write the JSON report here")
    parser.add_argument("--plots", type=Path, help="write example scene pictures here")
    parser.add_argument("--test", action="store_true", help="a short run for tests")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    logging.getLogger("lola.geometry.ground").setLevel(logging.ERROR)  # shadow warnings
    if args.scenes < 1 or args.reps < 1:
        parser.error(f"--scenes and --reps must be >= 1, got {args.scenes} and {args.reps}")
    if not 1 <= args.table1_obstacles <= 8:
        parser.error(f"--table1-obstacles must lie in 1-8, got {args.table1_obstacles}")
    n_scenes = 12 if args.test else args.scenes
    reps = 1 if args.test else args.reps
    queries, loop = (5, 20) if args.test else (20, 200)

    git_state = _git_state()
    try:
        import os
        load = os.getloadavg()
    except (AttributeError, OSError):
        load = None
    rng = np.random.default_rng(args.seed)
    t0 = time.perf_counter()
    scenes, rejected = [], 0
    for i in range(n_scenes):
        k = int(rng.integers(args.obstacles[0], args.obstacles[1] + 1))
        sc, rej = make_scene(rng, k, i)
        scenes.append(sc)
        rejected += rej
    rng_t1 = np.random.default_rng(args.seed + 1_000_003)
    t1_scenes = []
    for i in range(n_scenes):
        sc, rej = make_scene(rng_t1, args.table1_obstacles, i)
        t1_scenes.append(sc)
    t_gen = time.perf_counter() - t0
    t_warm = warm_up(scenes)
    print(f"{n_scenes} + {n_scenes} scenes in {t_gen:.1f} s, warm-up {t_warm:.1f} s",
          flush=True)

    t0 = time.perf_counter()
    with _NoGC():
        res, per_scene = run_methods(scenes, reps)
    t_methods = time.perf_counter() - t0
    t0 = time.perf_counter()
    with _NoGC():
        table1 = run_table1(t1_scenes, reps, queries, loop, np.random.default_rng(args.seed + 7))
    t_table1 = time.perf_counter() - t0
    table1["n_scenes"] = len(t1_scenes)
    table1["n_obstacles"] = args.table1_obstacles
    table1["n_ssvs"] = _stats([len(s.ssvs) for s in t1_scenes])
    table1["n_invalid_polygons"] = _stats([len(s.invalid) for s in t1_scenes])

    c, f = table1["comp_A_s"], table1["find_closest_point"]
    report = {
        "config": {"scenes": n_scenes, "obstacles": list(args.obstacles), "seed": args.seed,
                   "reps": reps, "test": args.test, "table1_obstacles": args.table1_obstacles,
                   "closest_point_queries_per_scene": queries, "closest_point_loop": loop,
                   "gc_disabled_while_timing": True},
        "machine": machine_info(),
        "git": git_state,
        "scenes": {
            "n": n_scenes, "rejected_draws": rejected,
            "n_obstacles": _stats([s.n_obstacles for s in scenes]),
            "n_ssvs": _stats([len(s.ssvs) for s in scenes]),
            "n_invalid_polygons": _stats([len(s.invalid) for s in scenes]),
            "kinds": {k: int(sum(s.kinds.count(k) for s in scenes)) for k in KINDS},
            "d_ref_m": _stats([p["d_ref_m"] for p in per_scene]),
            "valid_area_m2": _stats([p["valid_area_m2"] for p in per_scene]),
        },
        **res,
        "table1": table1,
        "acceptance": {
            "comp_A_s_avg": c["avg_us"] <= TARGET_US["comp_A_s"][0],
            "comp_A_s_max": c["max_us"] <= TARGET_US["comp_A_s"][1],
            "find_closest_point_avg": f["avg_us"] <= TARGET_US["find_closest_point"][0],
            "find_closest_point_max": f["max_us"] <= TARGET_US["find_closest_point"][1],
            "safe_regions_error_within_1mm": (
                res["methods"]["safe_regions"]["distance_excess_m"]["max"]
                <= SAFE_REGIONS_ERROR_BOUND_M),
            # sampling: its proven bound in every scene; within one spacing wherever the
            # valid area near the exact point is one spacing wide (not in slivers)
            "sampling_bound_holds": res["methods"]["sampling"]["n_bound_violations"] == 0,
            "sampling_error_within_grid_spacing_where_fat": (
                res["methods"]["sampling"]["share_within_grid_spacing_where_fat"] in (None, 1.0)),
        },
        "load_average_at_start": load,
        "wall_time_s": {"generate": t_gen, "warm_up": t_warm, "methods": t_methods,
                        "table1": t_table1},
    }
    print(format_table(report), flush=True)
    if args.plots:
        paths = write_plots(args.plots, scenes, per_scene, n=3 if args.test else 6)
        report["plots"] = [str(p) for p in paths]
        print(f"plots: {', '.join(str(p) for p in paths)}")
    if args.report:
        args.report.parent.mkdir(parents=True, exist_ok=True)
        args.report.write_text(json.dumps(report, indent=2))
        print(f"report: {args.report}")
    return report


if __name__ == "__main__":
    main()
