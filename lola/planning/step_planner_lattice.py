"""The step planner's lattice and horizon geometry (:mod:`lola.planning.step_planner`): the
lattice of steps in the stance-foot frame, where a foot lands, how far a foot can travel
in one step (the heuristic's premise), and the point the horizon aims at.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from lola.geometry.polygon import halfplane_vertices, hull_ccw
from lola.planning.step_source import step_violations
from lola.planning.types import Footstep
from lola.robot import parameters as lp

__all__ = ["CARROT_CORNER_DEG", "YAW_SAMPLING_MARGIN_M", "horizon_carrot",
           "lattice_foot_travel_m", "lattice_hull_steps", "matching_footholds",
           "max_foot_travel_m", "place_steps", "step_lattice"]

#: Added to the reachable area's travel bound for the yaws between its samples [m].
YAW_SAMPLING_MARGIN_M = 0.005
#: A turn of the global path sharper than this [deg] is a corner the horizon's carrot does
#: not look past (see horizon_carrot).
CARROT_CORNER_DEG = 20.0


def step_lattice(config: StepPlannerConfig) -> np.ndarray:
    """(k, 3) lattice steps (x_m, y_m toward the swing side, dyaw_rad): the combinations of
    the config's lengths, widths and yaw changes that lie inside the reachable area by
    ``grid_m`` (so that snapping cannot leave it), within the yaw limit (turning ones no
    longer than ``max_turning_step_length_m``), and whose sole
    outline keeps clear of the stance foot's wherever snapping moves it."""
    return _lattice(tuple(config.step_lengths_m), tuple(config.step_widths_m),
                    tuple(config.yaw_changes_deg), float(config.max_turning_step_length_m),
                    float(config.grid_m)).copy()


@functools.lru_cache(maxsize=16)
def _lattice(lengths, widths, yaws_deg, max_turning_m, grid_m) -> np.ndarray:
    out = []
    stance = Footstep("right", 0.0, 0.0)
    g = grid_m
    for x in lengths:
        for y in widths:
            if np.any(lp.REACHABLE_A @ np.array([x, y]) > lp.REACHABLE_B - g):
                continue
            for dyaw_deg in yaws_deg:
                dyaw = math.radians(dyaw_deg)
                if abs(dyaw) > lp.MAX_STEP_YAW_RAD or (dyaw != 0.0 and x > max_turning_m):
                    continue
                if all(not step_violations(stance, Footstep("left", x + ex, y + ey, 0.0, dyaw))
                       for ex in (-g, g) for ey in (-g, g)):
                    out.append((float(x), float(y), dyaw))
    return np.array(out, dtype=float).reshape(-1, 3)


def lattice_hull_steps(lattice: np.ndarray) -> np.ndarray:
    """The lattice steps (rows of ``lattice``, one per position) whose positions (x_m, y_m)
    are vertices of the positions' convex hull: the farthest lattice position from any
    point is one of them."""
    lat = np.ascontiguousarray(lattice, dtype=float)
    return lat[_hull_rows(lat.tobytes(), lat.shape[0])].copy()


@functools.lru_cache(maxsize=16)
def _hull_rows(lattice_bytes: bytes, n: int) -> np.ndarray:
    xy = np.ascontiguousarray(np.frombuffer(lattice_bytes, dtype=float).reshape(n, 3)[:, :2])
    out = np.empty((n + 1, 2))
    m = hull_ccw(xy, n, out)  # strict vertices: interior and mid-edge points are nearer
    if m < 3:
        return np.arange(n)
    rows = {int(np.flatnonzero((xy[:, 0] == x) & (xy[:, 1] == y))[0]) for x, y in out[:m]}
    return np.array(sorted(rows), dtype=np.int64)


def place_steps(base: np.ndarray, side_sign: float, step: np.ndarray) -> np.ndarray:
    """World (x, y, yaw) of stance-frame steps (k, 3) from the stance pose base (x, y, yaw)."""
    c, s = math.cos(base[2]), math.sin(base[2])
    ys = side_sign * step[:, 1]
    return np.column_stack([base[0] + c * step[:, 0] - s * ys, base[1] + s * step[:, 0] + c * ys,
                            base[2] + side_sign * step[:, 2]])


def max_foot_travel_m(start_stance: Footstep | None = None,
                      start_swing: Footstep | None = None) -> float:
    """The farthest a swing foot can move in one step within the reachable area and yaw
    limit [m] (from where the stance foot's previous step left it); with a start pair, at
    least the swing foot's distance to the stance foot plus the area's farthest point."""
    best, far = _reach_travel_m()
    if start_stance is not None and start_swing is not None:
        best = max(best, float(np.hypot(start_swing.x_m - start_stance.x_m,
                                        start_swing.y_m - start_stance.y_m)) + far)
    return best


@functools.lru_cache(maxsize=1)
def _reach_travel_m() -> tuple[float, float]:
    """(farthest travel of one step over the reachable area's corners and 41 yaws, plus
    YAW_SAMPLING_MARGIN_M; the area's farthest point from the stance foot) [m]."""
    reach = halfplane_vertices(lp.REACHABLE_A, lp.REACHABLE_B)
    yaws = np.linspace(-lp.MAX_STEP_YAW_RAD, lp.MAX_STEP_YAW_RAD, 41)
    steps = np.array([(v[0], v[1], w) for v in reach for w in yaws])
    stances = place_steps(np.zeros(3), 1.0, steps)  # a left foot placed from a right one at 0
    best = 0.0
    for st in stances:
        new = place_steps(st, -1.0, steps)
        best = max(best, float(np.max(np.hypot(new[:, 0], new[:, 1]))))
    return best + YAW_SAMPLING_MARGIN_M, float(np.max(np.hypot(reach[:, 0], reach[:, 1])))


def lattice_foot_travel_m(lattice: np.ndarray) -> float:
    """The farthest a swing foot moves in one lattice step after a lattice step [m]."""
    lat = np.ascontiguousarray(lattice, dtype=float)
    return _lattice_travel_m(lat.tobytes(), lat.shape[0])


@functools.lru_cache(maxsize=16)
def _lattice_travel_m(lattice_bytes: bytes, n: int) -> float:
    lattice = np.frombuffer(lattice_bytes, dtype=float).reshape(n, 3)
    stances = place_steps(np.zeros(3), 1.0, lattice)
    best = 0.0
    for st in stances:
        new = place_steps(st, -1.0, lattice)
        best = max(best, float(np.max(np.hypot(new[:, 0], new[:, 1]))))
    return best


def horizon_carrot(global_path, mid_xy: np.ndarray, goal_xy: np.ndarray,
            config: StepPlannerConfig) -> tuple[np.ndarray, float]:
    """The point the horizon aims at and the path length from it to the goal [m]: with a
    global path and a horizon, the path's point ``horizon_steps * nominal_step_length_m``
    beyond the one nearest to ``mid_xy`` (the goal if that is past the end), or the first
    corner of the path before it (a turn of more than CARROT_CORNER_DEG) farther than a
    nominal step from ``mid_xy``: the straight line to a point beyond a corner cuts it,
    toward what the path goes around, and the horizon's value then holds the feet there;
    else the goal."""
    H = config.horizon_steps
    pts = None if global_path is None else np.asarray(global_path.points_xy, dtype=float)
    if H is None or pts is None or len(pts) < 2:
        return goal_xy, 0.0
    seg = np.diff(pts, axis=0)
    seg_len = np.hypot(seg[:, 0], seg[:, 1])
    s_at = np.concatenate([[0.0], np.cumsum(seg_len)])
    t = np.clip(np.einsum("ij,ij->i", mid_xy - pts[:-1], seg) / np.maximum(seg_len ** 2, 1e-18),
                0.0, 1.0)
    near = pts[:-1] + t[:, None] * seg
    k = int(np.argmin(np.hypot(near[:, 0] - mid_xy[0], near[:, 1] - mid_xy[1])))
    s = s_at[k] + t[k] * seg_len[k] + H * config.nominal_step_length_m
    # a corner of the path ahead, before the look-ahead point, that the straight line to that
    # point would cut: the carrot stops there until the feet are within a step of it
    heading = np.arctan2(seg[:, 1], seg[:, 0])
    for i in range(k + 1, len(pts) - 1):
        if s_at[i] >= s:
            break
        turn = abs(math.remainder(heading[i] - heading[i - 1], 2.0 * math.pi))
        if (turn > math.radians(CARROT_CORNER_DEG)
                and math.hypot(*(pts[i] - mid_xy)) > config.nominal_step_length_m):
            return pts[i].copy(), float(s_at[-1] - s_at[i])
    if s >= s_at[-1]:
        return pts[-1].copy(), 0.0
    j = int(np.searchsorted(s_at, s, side="right") - 1)
    u = (s - s_at[j]) / max(seg_len[j], 1e-18)
    return pts[j] + u * seg[j], float(s_at[-1] - s)


def matching_footholds(c: np.ndarray, excluded: np.ndarray, tol_m: float) -> np.ndarray:
    """Which rows (x, y, yaw) of c are within tol_m and 0.5 deg of an excluded one."""
    if len(excluded) == 0:
        return np.zeros(len(c), dtype=bool)
    dxy = np.hypot(c[:, None, 0] - excluded[None, :, 0], c[:, None, 1] - excluded[None, :, 1])
    dyaw = np.abs(np.remainder(c[:, None, 2] - excluded[None, :, 2] + np.pi, 2 * np.pi) - np.pi)
    return np.any((dxy <= tol_m) & (dyaw <= math.radians(0.5)), axis=1)
