"""Numba kernel of the A* step planner's values (:mod:`lola.planning.step_planner`): one
call gives, for every child of one expansion, the goal bound and its step count
(``StepSearch._h_goal``), the value of the rest at the horizon (``StepSearch._to_go``) and the
lower bound below an inner node (``StepSearch._bound``: the straight-line bound, the
direction-aware :class:`lola.planning.step_planner_bound.ProgressGains` and the
heading-aware :class:`lola.planning.step_planner_bound.HeadingBound`), the same formulas
as those methods, which stay the reference.

Arrays are world-frame metres and radians; constants are packed in ``C`` (see C_NAMES).
"""

from __future__ import annotations

import math

from numba import njit
import numpy as np

from lola.planning.step_planner_bound import ANGLE_STEP_RAD
from lola.robot import parameters as lp

__all__ = ["C_COUNT", "C_NAMES", "child_values", "goal_bound", "horizon_value",
           "plain_bound", "tables_bound", "values_inputs"]

#: Layout of the constants vector C of :func:`child_values`.
C_NAMES = (
    "cost_step", "cost_distance_per_m", "cost_yaw_per_rad", "cost_width_per_m",
    "cost_backward_per_m", "cost_long_step_per_m", "goal_step_width_m",
    "nominal_step_length_m", "grid_m", "snap_m", "go_per_m", "turn_per_rad",
    "lateral_cost_factor", "carrot_x_m", "carrot_y_m", "carrot_rest_m", "goal_yaw_rad",
    "travel_first_m", "travel_reach_m", "travel_lattice_m", "goal_step_range_m",
    "goal_match_tol_m", "max_step_yaw_rad", "gains_max_mid_m", "gains_half_span_m",
    "angle_step_rad", "heading_max_mid_m",
)
C_COUNT = len(C_NAMES)
(_CS, _CD, _CY, _CW, _CB, _CL, _WNOM, _LNOM, _GRID, _SNAP, _GO, _TURN, _FLAT, _CX, _CYR,
 _REST, _GYAW, _TFIRST, _TREACH, _TLAT, _RANGE, _TOL, _MAXYAW, _GMID, _GSPAN, _ASTEP,
 _HMID) = range(C_COUNT)


@njit(cache=True, inline="always")
def _wrap(a):
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@njit(cache=True)
def goal_bound(C, goal, x, y, yaw, side, nx_, ny_, nyaw):
    """(bound, steps) of StepSearch._h_goal: the foot on ``side`` just placed at (x, y, yaw),
    the other at (nx_, ny_, nyaw) swings next; goal (2, 3) per side (0 right)."""
    dist = 0.0
    c0 = 0.0
    c1 = 0.0
    for which in range(2):
        if which == 0:
            s, px, py, w = 1 - side, nx_, ny_, nyaw
        else:
            s, px, py, w = side, x, y, yaw
        d = math.hypot(px - goal[s, 0], py - goal[s, 1])
        dyaw = abs(_wrap(w - goal[s, 2]))
        beyond = d - C[_TFIRST] - C[_TREACH]
        if d <= C[_TFIRST]:
            n_d = 1.0
        else:
            n_d = 2.0 + math.ceil(max(beyond, 0.0) / C[_TLAT] - 1e-9)
        n = max(n_d, math.ceil(dyaw / (2.0 * C[_MAXYAW]) - 1e-9))
        if d < C[_TOL] and dyaw < 1e-9:
            n = 0.0
        else:
            n = max(n, 1.0)
        if which == 0:
            c0 = n
        else:
            c1 = n
        dist += d
    steps = max(2.0 * c0 - 1.0, 2.0 * c1)
    return C[_CS] * steps + C[_CD] * dist, steps


@njit(cache=True)
def horizon_value(C, x, y, yaw, ox, oy, oyaw, h_adm):
    """StepSearch._to_go of one horizon node."""
    mx, my = 0.5 * (x + ox), 0.5 * (y + oy)
    dx, dy = C[_CX] - mx, C[_CYR] - my
    r = math.hypot(dx, dy)
    heading = math.atan2(math.sin(yaw) + math.sin(oyaw), math.cos(yaw) + math.cos(oyaw))
    c, s = math.cos(heading), math.sin(heading)
    fwd = abs(c * dx + s * dy)
    lat = abs(-s * dx + c * dy)
    if (r + C[_REST]) > C[_LNOM]:
        target = math.atan2(dy, dx)
    else:
        target = C[_GYAW]
    turn = abs(_wrap(target - heading))
    value = C[_GO] * (fwd + C[_FLAT] * lat + C[_REST]) + C[_TURN] * turn
    return max(h_adm, value)


@njit(cache=True)
def _gains_bound(C, goal, lattice, W, levels, slack, dyaw_samples, abs_dyaw, x, y, yaw,
                 ox, oy, side, mx, my, r, steps_left, h_adm):
    """ProgressGains.bound of one node (near the goal, its minimum with h_adm)."""
    dist_goal = min(math.hypot(mx - goal[0, 0], my - goal[0, 1]),
                    math.hypot(mx - goal[1, 0], my - goal[1, 1]))
    near = dist_goal <= C[_RANGE] + C[_GSPAN] + (steps_left - 1) * C[_GMID]
    ux = (C[_CX] - mx) / max(r, 1e-12)
    uy = (C[_CYR] - my) / max(r, 1e-12)
    g = C[_GRID]
    cy_, sy_ = math.cos(yaw), math.sin(yaw)
    sign = 1.0 if side == 0 else -1.0  # the next swing foot's side
    reach = steps_left * C[_GMID]
    if reach < r and r - reach + C[_REST] > C[_LNOM]:
        eps = math.asin(min(reach / max(r, 1e-12), 1.0))
    else:
        eps = np.inf
    level = np.searchsorted(levels, eps - 1e-12)
    n_ang = W.shape[4]
    alpha = math.atan2(uy, ux) - yaw
    idx = int(np.rint(((alpha + math.pi) % (2.0 * math.pi)) / C[_ASTEP])) % n_ang
    sq = 1.0 if side == 0 else -1.0
    m = steps_left - 1
    best = -np.inf
    for jp in range(lattice.shape[0]):
        lx, ly = lattice[jp, 0], sign * lattice[jp, 1]
        gx = np.rint((x + cy_ * lx - sy_ * ly) / g) * g
        gy = np.rint((y + sy_ * lx + cy_ * ly) / g) * g
        ddx, ddy = gx - ox, gy - oy
        rx, ry = gx - x, gy - y
        xs = cy_ * rx + sy_ * ry
        ys = sign * (-sy_ * rx + cy_ * ry)
        extra = (C[_CD] * math.hypot(ddx, ddy) + C[_CY] * abs_dyaw[jp]
                 + C[_CW] * abs(ys - C[_WNOM]) + C[_CB] * max(0.0, -xs)
                 + C[_CL] * max(0.0, xs - C[_LNOM]))
        first = C[_GO] * 0.5 * (ddx * ux + ddy * uy) - extra
        k = (idx - int(sq * dyaw_samples[jp])) % n_ang
        v = first + W[level, 1 - side, m, jp, k] + slack[m]
        if v > best:
            best = v
    v = steps_left * C[_CS] + C[_GO] * C[_REST] + max(0.0, C[_GO] * r - best)
    return min(v, h_adm) if near else v


@njit(cache=True)
def _heading_bound(C, goal, A, wx, wy, psi_rad, q_lo, q_hi, x, y, yaw, side, j, mx, my, r,
                   steps_left, h_adm):
    """StepSearch._heading_bound of one node (-inf for j < 0; near the goal, its minimum with
    h_adm); A, wx, wy as
    HeadingBound's with the functionals last, the terminal headings of m steps in
    psi_rad[q_lo[m]:q_hi[m]]."""
    if j < 0:
        return -np.inf
    dist_goal = min(math.hypot(mx - goal[0, 0], my - goal[0, 1]),
                    math.hypot(mx - goal[1, 0], my - goal[1, 1]))
    near = dist_goal <= C[_RANGE] + C[_GSPAN] + (steps_left - 1) * C[_HMID]
    dx, dy = C[_CX] - mx, C[_CYR] - my
    cy_, sy_ = math.cos(yaw), math.sin(yaw)
    px, py = cy_ * dx + sy_ * dy, -sy_ * dx + cy_ * dy
    reach = steps_left * C[_HMID]
    if reach < r and r - reach + C[_REST] > C[_LNOM]:
        eps = math.asin(min(reach / max(r, 1e-12), 1.0))
    else:
        eps = np.inf
    alpha = math.atan2(py, px)
    gpx, gpy = C[_GO] * px, C[_GO] * py
    best = np.inf
    for q in range(q_lo[steps_left], q_hi[steps_left]):
        e = abs(_wrap(alpha - psi_rad[q]))
        turn = C[_TURN] * max(0.0, e - eps)
        if turn >= best:
            continue
        lin = -np.inf
        for s in range(A.shape[4]):
            v = wx[q, s] * gpx + wy[q, s] * gpy - A[side, steps_left, j, q, s]
            if v > lin:
                lin = v
        if lin + turn < best:
            best = lin + turn
    v = steps_left * C[_CS] + C[_GO] * C[_REST] + best
    return min(v, h_adm) if near else v


@njit(cache=True)
def child_values(C, goal, lattice, cand, jl, here, here_yaw, side, steps_left, terminal,
                 use_gains, W, levels, slack, dyaw_samples, abs_dyaw,
                 use_heading, A, wx, wy, psi_rad, q_lo, q_hi, h_out, steps_out, value_out):
    """For each child (x, y, yaw) of ``cand`` (m, 3), placed by lattice step ``jl`` (-1: a
    goal footprint step) on ``side`` (0 right) from the stance foot at ``here`` (x, y) and
    ``here_yaw``: h_out, steps_out (the goal bound and its steps) and value_out: the
    horizon value (``terminal``) or the bound with ``steps_left`` steps left (without the
    minimum with the goal bound where the goal can be reached in them: the caller's)."""
    ox, oy = here[0], here[1]
    for i in range(cand.shape[0]):
        x, y, yaw = cand[i, 0], cand[i, 1], cand[i, 2]
        h, st = goal_bound(C, goal, x, y, yaw, side, ox, oy, here_yaw)
        h_out[i] = h
        steps_out[i] = st
        if terminal:
            value_out[i] = horizon_value(C, x, y, yaw, ox, oy, here_yaw, h)
            continue
        best = plain_bound(C, goal, lattice, x, y, yaw, side, ox, oy, steps_left)
        value_out[i] = tables_bound(C, goal, lattice, use_gains, W, levels, slack,
                                    dyaw_samples, abs_dyaw, use_heading, A, wx, wy, psi_rad,
                                    q_lo, q_hi, x, y, yaw, side, jl[i], ox, oy, steps_left, h,
                                    best)


@njit(cache=True)
def plain_bound(C, goal, lattice, x, y, yaw, side, ox, oy, steps_left):
    """The straight-line part of StepSearch._bound of one child (x, y, yaw) on ``side``
    (0 right) placed from the stance foot at (ox, oy): the mid-point moving straight at
    the carrot, each step at most as far as a foot can travel."""
    k = lattice.shape[0]
    sign = 1.0 if side == 0 else -1.0
    go = 1 - side
    mx, my = 0.5 * (x + ox), 0.5 * (y + oy)
    r = math.hypot(mx - C[_CX], my - C[_CYR])
    cy_, sy_ = math.cos(yaw), math.sin(yaw)
    nxt2 = 0.0
    for jp in range(k):
        lx, ly = lattice[jp, 0], sign * lattice[jp, 1]
        ex = x + cy_ * lx - sy_ * ly - ox
        ey = y + sy_ * lx + cy_ * ly - oy
        nxt2 = max(nxt2, ex * ex + ey * ey)
    nxt = math.sqrt(nxt2) + C[_SNAP]
    d_next = math.hypot(x - goal[go, 0], y - goal[go, 1])
    if d_next < C[_RANGE]:
        nxt = max(nxt, math.hypot(goal[go, 0] - ox, goal[go, 1] - oy))
    travel = nxt + (steps_left - 1) * C[_TLAT]
    if min(d_next, math.hypot(goal[side, 0] - x, goal[side, 1] - y)) <= travel + C[_RANGE]:
        travel += C[_TREACH] - C[_TLAT]
    best = np.inf
    for which in range(2):
        xx = 0.0 if which == 0 else min(2.0 * r, travel)
        v = (steps_left * C[_CS] + C[_CD] * xx
             + C[_GO] * (max(0.0, r - 0.5 * xx) + C[_REST]))
        best = min(best, v)
    return best


@njit(cache=True)
def tables_bound(C, goal, lattice, use_gains, W, levels, slack, dyaw_samples, abs_dyaw,
                 use_heading, A, wx, wy, psi_rad, q_lo, q_hi, x, y, yaw, side, j, ox, oy,
                 steps_left, h_adm, plain):
    """StepSearch._bound of one child placed by lattice step j (-1: a goal footprint step)
    from (ox, oy), given its ``plain_bound`` and goal bound ``h_adm``: the largest of the
    plain bound and the tables' bounds in use (without the minimum with h_adm where the
    goal can be reached in the steps left: the caller's)."""
    best = plain
    if use_gains or use_heading:
        mx, my = 0.5 * (x + ox), 0.5 * (y + oy)
        r = math.hypot(mx - C[_CX], my - C[_CYR])
        if use_gains:
            best = max(best, _gains_bound(C, goal, lattice, W, levels, slack, dyaw_samples,
                                          abs_dyaw, x, y, yaw, ox, oy, side, mx, my, r,
                                          steps_left, h_adm))
        if use_heading:
            best = max(best, _heading_bound(C, goal, A, wx, wy, psi_rad, q_lo, q_hi, x, y,
                                            yaw, side, j, mx, my, r, steps_left, h_adm))
    return best


def values_inputs(search, lateral_cost_factor: float, goal_step_range_m: float,
                  goal_match_tol_m: float) -> tuple:
    """(C, goal, gains arrays, heading arrays) of :func:`child_values` for a
    :class:`lola.planning.step_planner.StepSearch` (its constants, goal footprints and
    bound tables; placeholders for tables not in use)."""
    self = search
    c = self.cfg
    gains, hb = self.gains, self.heading
    values = {
        "cost_step": c.cost_step, "cost_distance_per_m": c.cost_distance_per_m,
        "cost_yaw_per_rad": c.cost_yaw_per_rad, "cost_width_per_m": c.cost_width_per_m,
        "cost_backward_per_m": c.cost_backward_per_m,
        "cost_long_step_per_m": c.cost_long_step_per_m,
        "goal_step_width_m": c.goal_step_width_m,
        "nominal_step_length_m": c.nominal_step_length_m, "grid_m": c.grid_m,
        "snap_m": self.snap_m, "go_per_m": self.go_per_m, "turn_per_rad": self.turn_per_rad,
        "lateral_cost_factor": lateral_cost_factor, "carrot_x_m": self.carrot[0],
        "carrot_y_m": self.carrot[1], "carrot_rest_m": self.carrot_rest_m,
        "goal_yaw_rad": self.goal[2], "travel_first_m": self.travel_first_m,
        "travel_reach_m": self.travel_reach_m, "travel_lattice_m": self.travel_lattice_m,
        "goal_step_range_m": goal_step_range_m, "goal_match_tol_m": goal_match_tol_m,
        "max_step_yaw_rad": lp.MAX_STEP_YAW_RAD,
        "gains_max_mid_m": gains.max_mid_step_m if gains is not None else 0.0,
        "gains_half_span_m": gains.half_span_m if gains is not None else 0.0,
        "angle_step_rad": ANGLE_STEP_RAD,
        "heading_max_mid_m": hb.max_mid_step_m if hb is not None else 0.0,
    }
    C = np.array([float(values[k]) for k in C_NAMES])
    goal = np.array([[f.x_m, f.y_m, f.yaw_rad] for f in
                              (self.goal_feet["right"], self.goal_feet["left"])])
    e2, e5 = np.zeros((1, 1)), np.zeros((1, 1, 1, 1, 1))
    gains_arrays = ((gains.W, gains.levels, gains.slack, gains.dyaw_samples,
                          gains.abs_dyaw) if gains is not None else
                         (e5, np.zeros(1), np.zeros(1), np.zeros(1), np.zeros(1)))
    heading_arrays = ((hb.A_last, hb.wx.T.copy(), hb.wy.T.copy(), hb.psi_rad,
                            hb.q_lo, hb.q_hi) if hb is not None else
                           (e5, e2, e2, np.zeros(1), np.zeros(1, np.int64),
                            np.zeros(1, np.int64)))
    return C, goal, gains_arrays, heading_arrays
