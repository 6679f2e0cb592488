"""The global path (paper 4.3): a 2D polyline from the robot to the goal around the
obstacles it cannot step over, planned with OMPL. The A* step planner uses it as its
heuristic (:meth:`GlobalPath.remaining_length_m`) and its corridor
(:meth:`GlobalPath.distance_to_path_m`).

Model. The state is a point (x, y) in the world ground plane [m] (a 2D
``RealVectorStateSpace``: the path is a corridor for the feet, the heading is the step
planner's). An obstacle of E blocks when its top (max over its SSVs of
:func:`~lola.geometry.ground.ssv_top_m`) is above ``max_step_over_height_m``; its ground
footprint is one polygon per SSV (:func:`~lola.geometry.ground.ssv_ground_polygon`), or for
a ``convex`` obstacle the hull of them. Steppable surfaces never block (the robot steps
onto them). A state is valid when its distance to every blocking footprint is at least
``clearance_m``; a motion (straight segment) is valid when the segment's exact distance to
every footprint is (segment-to-convex-polygon distance, not sampled).

Planner and objective. BIT* (asymptotically optimal; it orders its edges by heuristics, so
it evaluates few true costs and checks few motions, which matters because every cost and
check is a Python callback) with the cost

    J = integral over the path of (1 + CLEARANCE_WEIGHT * phi(c(s))) ds,
    phi(c) = max(0, 1 - (c - clearance_m) / CLEARANCE_BAND_M) ** 2,

c(s) the distance of the path point to the nearest blocking footprint. Far from obstacles
(c >= clearance_m + CLEARANCE_BAND_M) J is the path length; closer it costs up to
1 + CLEARANCE_WEIGHT per metre, so among paths of similar length the one with more room
wins, while the hard constraint stays ``clearance_m``. J is one objective whose
motion-cost heuristic is the segment length (admissible: J >= length), which BIT* uses for
its cost-to-come and cost-to-go estimates. Why not a MultiOptimizationObjective of path
length plus a weight of MaximizeMinClearance: that objective is not bound in ompl 2.0.1's
Python module; it is a minimax cost (combined by min, better when larger), which the
weighted sum adds and compares as if it were additive and better when smaller, so the
planner would optimise something else than intended; and a MultiOptimizationObjective has
no motion-cost heuristic (its default is zero), which leaves BIT* without its guidance. The
integral is additive and monotone as the planners need. It is integrated with samples every
MOTION_COST_STEP_M (at most MOTION_COST_MAX_SAMPLES per motion) over the footprints near the
segment; an invalid motion costs its length (the motion validator rejects it anyway).

BIT*'s pruning is off: pruning needs a cost-to-go heuristic in the objective, which cannot
be set from Python in ompl 2.0.1 (``setCostToGoHeuristic`` takes a C++ function), so it
would remove little, and OMPL's BIT* was seen to crash (null vertex in
``bestPathFromGoalToStart``) with pruning on and the clock ending the search. For the same
reason the informed sampler is OMPL's rejection sampler, which warns once per plan; the log
level is LOG_ERROR.

The search stops after ``max_iterations`` checks of the termination condition (about one per
BIT* iteration) or at SEARCH_TIME_SHARE of ``solve_time_s`` after the call began (the rest
is for the simplifier). With OMPL's RNG seeded (``seed``) the result is the same for the same inputs as
long as the iteration cap, not the clock, ends the search. The solution is simplified
(``og.PathSimplifier`` with J: shortcuts, B-spline smoothing, every motion checked exactly)
and checked again independently: every DENSE_CHECK_STEP_M along the polyline, and every
segment exactly, must keep ``clearance_m``; else the unsimplified path is used.

Before any OMPL call, a straight segment start-goal that keeps the clearance is returned.
A start closer than the clearance (the robot pushed toward an obstacle, or an obstacle seen
late) may first leave along a short straight escape (``start_escape_m``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
import logging
import math
import time
from typing import Any

from numba import njit, types
import numpy as np
from ompl import base as ob
from ompl import geometric as og
from ompl import util as ou

from lola.geometry.ground import MAX_STEP_OVER_HEIGHT_M, ssv_ground_polygon, ssv_top_m
from lola.geometry.polygon import ConvexPolygon

__all__ = [
    "CLEARANCE_BAND_M",
    "CLEARANCE_WEIGHT",
    "DENSE_CHECK_STEP_M",
    "GlobalPath",
    "GlobalPathConfig",
    "blocking_footprints",
    "escape_point",
    "plan_global_path",
]

_log = logging.getLogger(__name__)

# OMPL's console output: its informational messages ("BITstar: Searching for a solution
# ...", "Found an initial solution ...") and its warnings (the rejection sampler's "The
# optimization objective does not have a cost-to-go heuristic defined") are not printed;
# errors still are.
ou.setLogLevel(ou.LOG_ERROR)

# nanobind's report at interpreter exit ("nanobind: leaked N instances!", "... types!",
# "... functions!"): it lists OMPL objects still alive when Python shuts down. ompl 2.0.1
# does not expose nanobind's set_leak_warnings (no such name in ompl, ompl.base, ompl.util),
# so the report is avoided instead: every OMPL object of a plan is local to _run_ompl, the
# callbacks hold only numpy arrays (no reference cycle through C++), and the results are
# numpy (tests/test_global_path.py checks a planning process's stderr). A later ompl that
# exposes the switch gets it turned off here.
for _module in (ou, ob):
    if callable(getattr(_module, "set_leak_warnings", None)):
        _module.set_leak_warnings(False)
del _module

#: Weight of the clearance penalty in the cost (extra cost per metre at clearance_m).
CLEARANCE_WEIGHT = 0.25
#: Width [m] of the band above clearance_m in which the clearance penalty acts.
CLEARANCE_BAND_M = 0.25
#: Sample spacing [m] of the motion-cost integral.
MOTION_COST_STEP_M = 0.05
#: Most samples of one motion's cost integral (long motions are sampled more coarsely).
MOTION_COST_MAX_SAMPLES = 32
#: Spacing [m] of the independent check of the final path.
DENSE_CHECK_STEP_M = 0.02
#: Share of solve_time_s for the BIT* search; the rest is for the simplifier.
SEARCH_TIME_SHARE = 0.75
#: Tolerance [m] of the final clearance checks (round-off of the simplifier's states).
CLEARANCE_TOL_M = 1e-9


@dataclass(frozen=True)
class GlobalPathConfig:
    """Parameters of :func:`plan_global_path` (metres, seconds).

    clearance_m: every point of the path keeps at least this distance from every blocking
        obstacle's ground footprint (robot half-width plus margin).
    max_step_over_height_m: obstacles whose top is at most this high are stepped over and do
        not block the path.
    solve_time_s: time budget of :func:`plan_global_path`, counted from when the blocking
        footprints are ready (their first computation in a process may compile kernels): the search
        ends at SEARCH_TIME_SHARE of it, the simplification at its end (one simplification
        pass always runs).
    bounds_margin_m: the planning rectangle is the bounding box of start, goal and the
        blocking footprints grown by this.
    seed: seed of OMPL's RNG (>= 1): the same inputs give the same path.
    simplify: simplify (shortcut and smooth) OMPL's solution.
    max_iterations: the search stops after this many checks of its termination condition
        (about one per BIT* iteration) unless the time is up first.
    start_escape_m: a start closer than ``clearance_m`` to a footprint (not on it) first
        leaves along the shortest straight segment of at most this length that comes no
        closer to any footprint than the start is, to a point that keeps the clearance
        (:func:`escape_point`); 0: such a start is not solved.
    """

    clearance_m: float = 0.30
    max_step_over_height_m: float = MAX_STEP_OVER_HEIGHT_M
    solve_time_s: float = 0.05
    bounds_margin_m: float = 2.0
    seed: int = 1
    simplify: bool = True
    max_iterations: int = 500
    start_escape_m: float = 0.0

    def __post_init__(self) -> None:
        for name in ("clearance_m", "max_step_over_height_m", "bounds_margin_m",
                     "start_escape_m"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0.0):
                raise ValueError(f"GlobalPathConfig: {name} must be finite and >= 0, got {v!r}")
        t = self.solve_time_s
        if not (isinstance(t, (int, float)) and math.isfinite(t) and t > 0.0):
            raise ValueError(f"GlobalPathConfig: solve_time_s must be finite and > 0, got {t!r}")
        for name in ("seed", "max_iterations"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
                raise ValueError(f"GlobalPathConfig: {name} must be an int >= 1, got {v!r}")


@dataclass(frozen=True)
class GlobalPath:
    """A planned global path in the ground plane (metres, seconds).

    points_xy: (n, 2) polyline from start to goal, n >= 2 when solved; (0, 2) when not.
    solved: whether a path that keeps the clearance was found.
    reason: "" when solved; else why not.
    length_m: length of the polyline; inf when not solved.
    min_clearance_m: smallest distance of the polyline to a blocking footprint (exact per
        segment); inf without blocking obstacles or when not solved.
    solve_time_s: wall time of :func:`plan_global_path`.
    """

    points_xy: np.ndarray
    solved: bool
    reason: str
    length_m: float
    min_clearance_m: float
    solve_time_s: float
    _cum_m: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        pts = np.array(self.points_xy, dtype=np.float64).reshape(-1, 2)
        pts.setflags(write=False)
        object.__setattr__(self, "points_xy", pts)
        seg = np.hypot(*np.diff(pts, axis=0).T) if len(pts) > 1 else np.zeros(0)
        cum = np.concatenate(([0.0], np.cumsum(seg)))
        cum.setflags(write=False)
        object.__setattr__(self, "_cum_m", cum)

    def _nearest(self, xy: Any) -> tuple[float, int, float]:
        """(distance to the polyline, segment index, parameter in [0, 1] on it)."""
        p = _as_xy(xy, "xy")
        pts = self.points_xy
        if len(pts) == 0:
            return math.inf, -1, 0.0
        if len(pts) == 1:
            return float(np.hypot(*(p - pts[0]))), 0, 0.0
        d, i, t = _nearest_on_polyline(p[0], p[1], pts)
        return d, i, t

    def distance_to_path_m(self, xy: Any) -> float:
        """Distance [m] from the point ``xy`` (2,) to the polyline; inf when not solved."""
        return self._nearest(xy)[0]

    def remaining_length_m(self, xy: Any) -> float:
        """Length [m] along the path from its point nearest to ``xy`` to the goal, plus the
        distance from ``xy`` to that point; inf when not solved."""
        d, i, t = self._nearest(xy)
        if not math.isfinite(d):
            return math.inf
        cum = self._cum_m
        if len(cum) < 2:
            return d
        along = cum[i] + t * (cum[i + 1] - cum[i])
        return float(d + cum[-1] - along)


def _as_xy(xy: Any, name: str) -> np.ndarray:
    """A finite ground point (2,) from (2,) or (3,) input (z dropped); ValueError else."""
    try:
        p = np.asarray(xy, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a point (x, y) [m], got {xy!r}") from None
    if p.shape[0] not in (2, 3):
        raise ValueError(f"{name} must be a point (x, y) or (x, y, z) [m], got {xy!r}")
    if not np.all(np.isfinite(p)):
        raise ValueError(f"{name} must be finite, got {xy!r}")
    return p[:2].copy()


# ===================================================================== footprints
def blocking_footprints(environment: Any, max_step_over_height_m: float
                        ) -> list[tuple[object, ConvexPolygon]]:
    """(obstacle id, ground polygon) of each obstacle that is too high to step over.

    An obstacle blocks when its top (max over its SSVs of ``ssv_top_m``) is above
    ``max_step_over_height_m`` [m]; then each of its SSVs gives its ground polygon
    (``ssv_ground_polygon``), or, for a ``convex`` obstacle, the hull of them gives one.
    Steppable surfaces do not block. Order: the environment's obstacle order."""
    h = float(max_step_over_height_m)
    if not math.isfinite(h):
        raise ValueError(f"max_step_over_height_m must be finite, got {max_step_over_height_m!r}")
    out: list[tuple[object, ConvexPolygon]] = []
    for obstacle in environment.obstacles:
        if max(ssv_top_m(s) for s in obstacle.ssvs) <= h:
            continue
        polygons = [ssv_ground_polygon(s) for s in obstacle.ssvs]
        if obstacle.convex and len(polygons) > 1:
            polygons = [ConvexPolygon(np.vstack([p.vertices for p in polygons]))]
        out.extend((obstacle.id, p) for p in polygons)
    return out


def _pack(polygons: list[ConvexPolygon]) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (V, 2) of all polygons (ccw each) and offsets (P + 1,) into them."""
    if not polygons:
        return np.zeros((0, 2)), np.zeros(1, dtype=np.int64)
    verts = np.ascontiguousarray(np.vstack([p.vertices for p in polygons]), dtype=np.float64)
    starts = np.concatenate(([0], np.cumsum([p.n_edges for p in polygons]))).astype(np.int64)
    return verts, starts


# ===================================================================== numba kernels
@njit("f8(f8, f8, f8, f8, f8, f8)", cache=True, nogil=True)
def _point_segment_d2(px, py, ax, ay, bx, by):
    """Squared distance from (px, py) to the segment a-b."""
    ex = bx - ax
    ey = by - ay
    wx = px - ax
    wy = py - ay
    ee = ex * ex + ey * ey
    t = 0.0
    if ee > 0.0:
        t = min(1.0, max(0.0, (wx * ex + wy * ey) / ee))
    dx = wx - t * ex
    dy = wy - t * ey
    return dx * dx + dy * dy


@njit("f8(f8, f8, f8[:, :], i8, i8)", cache=True, nogil=True)
def _point_polygon_distance(px, py, verts, s, e):
    """Distance from (px, py) to the ccw convex polygon verts[s:e]; 0 inside."""
    n = e - s
    inside = True
    d2 = np.inf
    for i in range(n):
        ax, ay = verts[s + i, 0], verts[s + i, 1]
        j = s + (i + 1) % n
        bx, by = verts[j, 0], verts[j, 1]
        if (bx - ax) * (py - ay) - (by - ay) * (px - ax) < 0.0:
            inside = False
        d2 = min(d2, _point_segment_d2(px, py, ax, ay, bx, by))
    return 0.0 if inside else math.sqrt(d2)


@njit("Tuple((f8, i8))(f8, f8, f8[:, :], i8[:])", cache=True, nogil=True)
def point_clearance(px, py, verts, starts):
    """(distance from (px, py) to the nearest polygon (0 inside one), its index; -1 and inf
    without polygons). Polygons: ccw verts[starts[k]:starts[k + 1]]."""
    best = np.inf
    arg = -1
    for k in range(starts.shape[0] - 1):
        d = _point_polygon_distance(px, py, verts, starts[k], starts[k + 1])
        if d < best:
            best = d
            arg = k
    return best, arg


@njit("f8(f8, f8, f8, f8, f8[:, :], i8, i8)", cache=True, nogil=True)
def _segment_polygon_distance(ax, ay, bx, by, verts, s, e):
    """Exact distance from the segment a-b to the ccw convex polygon verts[s:e]; 0 when
    they intersect."""
    if _point_polygon_distance(ax, ay, verts, s, e) == 0.0:
        return 0.0
    n = e - s
    d2 = np.inf
    for i in range(n):
        px, py = verts[s + i, 0], verts[s + i, 1]
        j = s + (i + 1) % n
        qx, qy = verts[j, 0], verts[j, 1]
        o1 = (bx - ax) * (py - ay) - (by - ay) * (px - ax)
        o2 = (bx - ax) * (qy - ay) - (by - ay) * (qx - ax)
        o3 = (qx - px) * (ay - py) - (qy - py) * (ax - px)
        o4 = (qx - px) * (by - py) - (qy - py) * (bx - px)
        if o1 * o2 < 0.0 and o3 * o4 < 0.0:
            return 0.0  # proper crossing; touching gives 0 below
        d2 = min(d2, _point_segment_d2(ax, ay, px, py, qx, qy),
                 _point_segment_d2(bx, by, px, py, qx, qy),
                 _point_segment_d2(px, py, ax, ay, bx, by))
    return math.sqrt(d2)


@njit("Tuple((f8, i8))(f8, f8, f8, f8, f8[:, :], i8[:])", cache=True, nogil=True)
def segment_clearance(ax, ay, bx, by, verts, starts):
    """(exact distance from the segment a-b to the nearest polygon, its index)."""
    best = np.inf
    arg = -1
    for k in range(starts.shape[0] - 1):
        d = _segment_polygon_distance(ax, ay, bx, by, verts, starts[k], starts[k + 1])
        if d < best:
            best = d
            arg = k
    return best, arg


@njit("f8(f8, f8, f8)", cache=True, nogil=True)
def _penalty(c, clearance_m, band_m):
    """phi(c) of the module docstring."""
    u = 1.0 - (c - clearance_m) / band_m
    u = min(1.0, max(0.0, u))
    return u * u


@njit("f8(f8, f8, f8, f8, f8[:, :], i8[:], f8, f8, f8, f8, i8)", cache=True, nogil=True)
def motion_cost(ax, ay, bx, by, verts, starts, clearance_m, weight, band_m, step_m,
                max_samples):
    """Cost J of the segment a-b (trapezoidal rule with samples every <= step_m; only the
    polygons closer than clearance_m + band_m to the segment are sampled)."""
    length = math.hypot(bx - ax, by - ay)
    n_poly = starts.shape[0] - 1
    if length == 0.0 or n_poly < 1:
        return length
    near = np.empty(n_poly, dtype=np.int64)
    m = 0
    for k in range(n_poly):
        d = _segment_polygon_distance(ax, ay, bx, by, verts, starts[k], starts[k + 1])
        if d < clearance_m:
            return length  # an invalid motion: the motion validator rejects it
        if d < clearance_m + band_m:
            near[m] = k
            m += 1
    if m == 0:
        return length  # no penalty anywhere on the segment
    n = min(max(1, int(math.ceil(length / step_m))), max_samples)
    acc = 0.0
    for i in range(n + 1):
        t = i / n
        px = ax + t * (bx - ax)
        py = ay + t * (by - ay)
        c = np.inf
        for j in range(m):
            k = near[j]
            c = min(c, _point_polygon_distance(px, py, verts, starts[k], starts[k + 1]))
        w = 0.5 if (i == 0 or i == n) else 1.0
        acc += w * _penalty(c, clearance_m, band_m)
    return length * (1.0 + weight * acc / n)


@njit("Tuple((f8, i8))(f8[:, :], f8[:, :], i8[:])", cache=True, nogil=True)
def polyline_clearance(pts, verts, starts):
    """(smallest exact segment distance of the polyline pts (n, 2) to the polygons, the
    polygon's index)."""
    best = np.inf
    arg = -1
    if pts.shape[0] == 1:
        return point_clearance(pts[0, 0], pts[0, 1], verts, starts)
    for i in range(pts.shape[0] - 1):
        d, k = segment_clearance(pts[i, 0], pts[i, 1], pts[i + 1, 0], pts[i + 1, 1],
                                 verts, starts)
        if d < best:
            best = d
            arg = k
    return best, arg


@njit("f8(f8[:, :], f8[:, :], i8[:], f8)", cache=True, nogil=True)
def dense_min_clearance(pts, verts, starts, step_m):
    """Smallest point distance to the polygons over the polyline sampled every <= step_m
    (every vertex included)."""
    best = np.inf
    for i in range(pts.shape[0]):
        c, _ = point_clearance(pts[i, 0], pts[i, 1], verts, starts)
        best = min(best, c)
        if i + 1 < pts.shape[0]:
            dx = pts[i + 1, 0] - pts[i, 0]
            dy = pts[i + 1, 1] - pts[i, 1]
            n = int(math.ceil(math.hypot(dx, dy) / step_m))
            for k in range(1, n):
                c, _ = point_clearance(pts[i, 0] + k / n * dx, pts[i, 1] + k / n * dy,
                                       verts, starts)
                best = min(best, c)
    return best


@njit([types.Tuple((types.f8, types.i8, types.f8))(types.f8, types.f8, a)
       for a in (types.f8[:, :], types.Array(types.f8, 2, "A", readonly=True))],
      cache=True, nogil=True)
def _nearest_on_polyline(px, py, pts):
    """(distance, segment index, parameter t in [0, 1]) of the point of the polyline pts
    (n >= 2) nearest to (px, py); the first one on ties."""
    best = np.inf
    arg = 0
    arg_t = 0.0
    for i in range(pts.shape[0] - 1):
        ax, ay = pts[i, 0], pts[i, 1]
        ex = pts[i + 1, 0] - ax
        ey = pts[i + 1, 1] - ay
        ee = ex * ex + ey * ey
        t = 0.0
        if ee > 0.0:
            t = min(1.0, max(0.0, ((px - ax) * ex + (py - ay) * ey) / ee))
        dx = px - ax - t * ex
        dy = py - ay - t * ey
        d2 = dx * dx + dy * dy
        if d2 < best:
            best = d2
            arg = i
            arg_t = t
    return math.sqrt(best), arg, arg_t


# ===================================================================== OMPL callbacks
def _hold_footprints(callback, verts, starts, clearance_m) -> None:
    """What every callback below reads: the packed footprints and the clearance [m]."""
    callback._verts = verts
    callback._starts = starts
    callback._clearance_m = clearance_m


class _ClearanceChecker(ob.StateValidityChecker):
    """Valid: distance to every footprint >= clearance_m. clearance(): that distance minus
    clearance_m (OMPL's convention: > 0 for valid states)."""

    def __init__(self, si, verts, starts, clearance_m):
        super().__init__(si)
        _hold_footprints(self, verts, starts, clearance_m)

    def isValid(self, state):  # noqa: N802 (OMPL's name)
        return point_clearance(state[0], state[1], self._verts, self._starts)[0] \
            >= self._clearance_m

    def clearance(self, state):
        return point_clearance(state[0], state[1], self._verts, self._starts)[0] \
            - self._clearance_m


class _SegmentValidator(ob.MotionValidator):
    """A motion is valid when the segment's exact distance to every footprint is at least
    clearance_m (end points included)."""

    def __init__(self, si, verts, starts, clearance_m):
        super().__init__(si)
        _hold_footprints(self, verts, starts, clearance_m)

    def checkMotion(self, s1, s2):  # noqa: N802 (OMPL's name)
        return segment_clearance(s1[0], s1[1], s2[0], s2[1], self._verts, self._starts)[0] \
            >= self._clearance_m


class _ClearanceCost(ob.OptimizationObjective):
    """The cost J of the module docstring; the motion-cost heuristic is the length."""

    def __init__(self, si, verts, starts, clearance_m):
        super().__init__(si)
        _hold_footprints(self, verts, starts, clearance_m)

    def stateCost(self, state):  # noqa: N802 (OMPL's name)
        c = point_clearance(state[0], state[1], self._verts, self._starts)[0]
        return ob.Cost(1.0 + CLEARANCE_WEIGHT * _penalty(c, self._clearance_m,
                                                         CLEARANCE_BAND_M))

    def motionCost(self, s1, s2):  # noqa: N802 (OMPL's name)
        return ob.Cost(motion_cost(s1[0], s1[1], s2[0], s2[1], self._verts, self._starts,
                                   self._clearance_m, CLEARANCE_WEIGHT, CLEARANCE_BAND_M,
                                   MOTION_COST_STEP_M, MOTION_COST_MAX_SAMPLES))

    def motionCostHeuristic(self, s1, s2):  # noqa: N802 (OMPL's name)
        return ob.Cost(math.hypot(s2[0] - s1[0], s2[1] - s1[1]))


def _seed_ompl(seed: int) -> None:
    """Reset OMPL's seed generator: RNGs created afterwards (the planner's, the samplers',
    the simplifier's) get the same seeds again. OMPL logs an error when seeds were handed
    out before (they were, by the previous plan); it is expected here and muted."""
    level = ou.getLogLevel()
    ou.setLogLevel(ou.LOG_NONE)
    try:
        ou.RNG.setSeed(int(seed))
    finally:
        ou.setLogLevel(level)


def _path_points(path) -> np.ndarray:
    """(n, 2) states of an OMPL PathGeometric."""
    return np.array([(s[0], s[1]) for s in (path.getState(i)
                                            for i in range(path.getStateCount()))],
                    dtype=np.float64).reshape(-1, 2)


def _run_ompl(start, goal, verts, starts, clearance_m: float, cfg: GlobalPathConfig,
              t0: float) -> tuple[list[np.ndarray], str]:
    """OMPL's candidate polylines (simplified first, then the raw solution), or ([], why);
    the budget counts from ``t0`` (perf_counter). Every OMPL object lives only in this call
    (nothing for nanobind to report at exit)."""
    lo = np.minimum(np.minimum(start, goal), verts.min(axis=0)) - cfg.bounds_margin_m
    hi = np.maximum(np.maximum(start, goal), verts.max(axis=0)) + cfg.bounds_margin_m
    _seed_ompl(cfg.seed)
    space = ob.RealVectorStateSpace(2)
    bounds = ob.RealVectorBounds(2)
    for k in range(2):
        bounds.setLow(k, float(lo[k]))
        bounds.setHigh(k, float(hi[k]))
    space.setBounds(bounds)
    si = ob.SpaceInformation(space)
    checker = _ClearanceChecker(si, verts, starts, clearance_m)
    validator = _SegmentValidator(si, verts, starts, clearance_m)
    si.setStateValidityChecker(checker)
    si.setMotionValidator(validator)
    si.setup()
    pdef = ob.ProblemDefinition(si)
    a, b = si.allocState(), si.allocState()
    a[0], a[1], b[0], b[1] = float(start[0]), float(start[1]), float(goal[0]), float(goal[1])
    pdef.setStartAndGoalStates(a, b)
    objective = _ClearanceCost(si, verts, starts, clearance_m)
    pdef.setOptimizationObjective(objective)
    planner = og.BITstar(si)
    planner.setPruning(False)  # see the module docstring
    planner.setProblemDefinition(pdef)
    planner.setup()
    deadline = t0 + SEARCH_TIME_SHARE * cfg.solve_time_s
    count = [0]

    def stop() -> bool:
        count[0] += 1
        return count[0] > cfg.max_iterations or time.perf_counter() >= deadline

    planner.solve(ob.PlannerTerminationCondition(stop))
    if not pdef.hasExactSolution():
        return [], f"no path found within {cfg.solve_time_s:.2f} s"
    path = pdef.getSolutionPath()
    raw = _path_points(path)
    candidates = [raw]
    if cfg.simplify:
        end = t0 + cfg.solve_time_s
        simplifier = og.PathSimplifier(si, pdef.getGoal(), objective)
        simplifier.simplify(path, ob.PlannerTerminationCondition(
            lambda: time.perf_counter() >= end), True)
        candidates.insert(0, _path_points(path))
    return candidates, ""


# ===================================================================== planning
def _too_close(name: str, d: float, obstacle: object, clearance_m: float) -> str:
    """Why ``name`` (start or goal) is not valid: ``d`` [m] from ``obstacle`` (its name,
    else its id)."""
    obstacle_id = obstacle
    if d <= 0.0:
        return f"{name} inside obstacle {obstacle_id!r} (clearance {clearance_m:.2f} m)"
    return (f"{name} {d:.3f} m from obstacle {obstacle_id!r}, closer than the clearance "
            f"{clearance_m:.2f} m")


def _clean(pts: np.ndarray, start: np.ndarray, goal: np.ndarray) -> np.ndarray | None:
    """The polyline from exactly start to exactly goal without repeated points, or None when
    its ends are not start and goal (within 1 um)."""
    if len(pts) < 2 or np.hypot(*(pts[0] - start)) > 1e-6 or np.hypot(*(pts[-1] - goal)) > 1e-6:
        return None
    pts = pts.copy()
    pts[0], pts[-1] = start, goal
    keep = np.concatenate(([True], np.hypot(*np.diff(pts, axis=0).T) > 1e-12))
    keep[-1] = True
    pts = pts[keep]
    if len(pts) > 2 and np.hypot(*(pts[-2] - goal)) <= 1e-12:
        pts = np.delete(pts, -2, axis=0)
    return pts if len(pts) >= 2 else np.array([start, goal])


def plan_global_path(environment: Any, start_xy: Any, goal_xy: Any,
                     config: GlobalPathConfig | None = None) -> GlobalPath:
    """The global path from ``start_xy`` to ``goal_xy`` (ground points [m], (2,) or (3,)
    with z dropped) around the blocking obstacles of ``environment`` (see the module
    docstring). ValueError for non-finite points; an unreachable or blocked start or goal
    gives ``solved`` False with the reason."""
    t_call = time.perf_counter()
    cfg = GlobalPathConfig() if config is None else config
    if not isinstance(cfg, GlobalPathConfig):
        raise ValueError(f"config must be a GlobalPathConfig, got {type(cfg).__name__}")
    start = _as_xy(start_xy, "start_xy")
    goal = _as_xy(goal_xy, "goal_xy")
    footprints = blocking_footprints(environment, cfg.max_step_over_height_m)
    names = {o.id: o.name for o in environment.obstacles if getattr(o, "name", "")}
    ids = [names.get(obstacle_id, obstacle_id) for obstacle_id, _ in footprints]
    verts, starts = _pack([polygon for _, polygon in footprints])
    clearance_m = max(cfg.clearance_m, 1e-9)  # a point on a footprint is never valid
    # the budget starts here: the footprints' first computation in a process may compile
    # the geometry kernels (seconds on a cold numba cache), which is no search time
    t0 = time.perf_counter()

    def result(pts: np.ndarray | None, reason: str, min_clearance_m: float) -> GlobalPath:
        elapsed = time.perf_counter() - t_call
        if pts is None:
            return GlobalPath(np.zeros((0, 2)), False, reason, math.inf, math.inf, elapsed)
        length = float(np.sum(np.hypot(*np.diff(pts, axis=0).T)))
        return GlobalPath(pts, True, "", length, float(min_clearance_m), elapsed)

    d, k = point_clearance(goal[0], goal[1], verts, starts)
    if d < clearance_m:
        return result(None, _too_close("goal", d, ids[k], cfg.clearance_m), math.inf)
    lead = np.zeros((0, 2))  # the escape segment's start, when the start is too close
    d, k = point_clearance(start[0], start[1], verts, starts)
    if d < clearance_m:
        exit_xy = (escape_point(start, verts, starts, clearance_m, cfg.start_escape_m)
                   if d > 0.0 and cfg.start_escape_m > 0.0 else None)
        if exit_xy is None:
            reason = _too_close("start", d, ids[k], cfg.clearance_m)
            if d > 0.0 and cfg.start_escape_m > 0.0:
                reason += f"; no way out within {cfg.start_escape_m:.2f} m"
            return result(None, reason, math.inf)
        _log.info("start (%.3f, %.3f) m is %.3f m from %r: the path first leaves to "
                  "(%.3f, %.3f) m", start[0], start[1], d, ids[k], exit_xy[0], exit_xy[1])
        lead, start = start[None, :], exit_xy

    def with_lead(pts: np.ndarray, min_clearance_m: float) -> GlobalPath:
        if len(lead) == 0:
            return result(pts, "", min_clearance_m)
        full = np.vstack((lead, pts))
        return result(full, "", polyline_clearance(full, verts, starts)[0])

    straight = np.array([start, goal])
    d, _ = polyline_clearance(straight, verts, starts)
    if d >= clearance_m:
        return with_lead(straight, d)
    candidates, reason = _run_ompl(start, goal, verts, starts, clearance_m, cfg, t0)
    for raw in candidates:
        pts = _clean(raw, start, goal)
        if pts is None:
            continue
        exact, _ = polyline_clearance(pts, verts, starts)
        dense = dense_min_clearance(pts, verts, starts, DENSE_CHECK_STEP_M)
        if min(exact, dense) >= clearance_m - CLEARANCE_TOL_M:
            return with_lead(pts, exact)
    return result(None, reason or "OMPL's path failed the clearance check", math.inf)


#: Directions and coarse length step of :func:`escape_point`'s search; the first clear
#: length along a direction is then refined by bisection to ESCAPE_TOL_M.
ESCAPE_DIRECTIONS = 72
ESCAPE_STEP_M = 0.01
ESCAPE_TOL_M = 1e-4


def escape_point(start: np.ndarray, verts: np.ndarray, starts: np.ndarray,
                 clearance_m: float, max_length_m: float) -> np.ndarray | None:
    """The nearest point (2,) at most ``max_length_m`` from ``start`` (over
    ESCAPE_DIRECTIONS directions) that keeps ``clearance_m`` from the packed footprints,
    reached by a straight segment that comes no closer to any footprint than ``start`` is
    (exact segment distance); None if there is none."""
    d0, _ = point_clearance(start[0], start[1], verts, starts)
    target = clearance_m + 1e-6  # a valid state for OMPL's checker, with round-off

    def clear(p: np.ndarray) -> bool:
        return point_clearance(p[0], p[1], verts, starts)[0] >= target

    n_len = max(1, int(math.ceil(max_length_m / ESCAPE_STEP_M)))
    best, best_s = None, math.inf
    for j in range(ESCAPE_DIRECTIONS):
        a = 2.0 * math.pi * j / ESCAPE_DIRECTIONS
        u = np.array([math.cos(a), math.sin(a)])
        lo = 0.0
        for i in range(1, n_len + 1):
            hi = min(i * ESCAPE_STEP_M, max_length_m)
            if lo >= best_s:
                break
            if not clear(start + hi * u):
                lo = hi
                continue
            while hi - lo > ESCAPE_TOL_M:  # the first clear length along u
                mid = 0.5 * (lo + hi)
                lo, hi = (lo, mid) if clear(start + mid * u) else (mid, hi)
            p = start + hi * u
            if hi < best_s and segment_clearance(start[0], start[1], p[0], p[1], verts,
                                                 starts)[0] >= d0 - 1e-9:
                best, best_s = p, hi
            break  # farther along this direction is longer
    return best
