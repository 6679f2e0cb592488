"""The step planner's direction-aware progress bound (see :mod:`lola.planning.step_planner`).

A horizon node's value is its cost plus a cost-to-go of at least ``go_per_m`` per metre
of the feet's mid-point to the carrot. Over the ``k`` steps left below a node, with ``u``
the unit vector from the node's mid-point to the carrot and ``r`` its distance,

    value >= k cost_step + go_per_m (rest + max(0, r - sum_i Delta_i . u))
             + sum_i extra_i
          >= k cost_step + go_per_m rest + max(0, go_per_m r - sum_i G_i),

where Delta_i is step i's mid-point displacement (half the swing foot's), extra_i the
step's cost beyond ``cost_step`` and G_i = go_per_m Delta_i . u - extra_i. A lattice
step's Delta and extra depend only on the two lattice steps that place the feet (the one
that placed the stance foot and the one taken) and on the angle alpha of u in the stance
foot's frame, which each step turns by its yaw change: the largest sum of G over m
lattice steps is a dynamic program over (lattice step, alpha), computed once per lattice.
Walking sideways or turning thus no longer looks as cheap as walking straight at the
carrot. The bound holds for lattice steps only: near the goal, where a step onto a goal
footprint may follow, the planner takes its minimum with the goal bound, which bounds
every sequence with such a step (the goal bound is consistent, and a horizon node is
worth at least its goal bound).
"""

from __future__ import annotations

import functools
import math

import numpy as np

__all__ = ["HeadingBound", "ProgressGains", "heading_bound", "progress_gains"]

#: Angle samples of the gain tables [rad].
ANGLE_STEP_RAD = math.radians(0.5)
#: The tables' bounds of how far the carrot's direction from the terminal mid-point may
#: turn away from u [rad]: a node takes the smallest at least its own (the last: none).
TURN_LEVELS_RAD = tuple(math.radians(d) for d in (10.0, 25.0, 45.0)) + (math.inf,)


class ProgressGains:
    """The most gain m more lattice steps can make (m >= 1), by dynamic programming over
    the lattice: ``best(side, m, j, alpha)`` bounds sum_i G_i over every sequence of m
    lattice steps whose first is taken from a stance foot on ``side`` (0 right, 1 left)
    that was itself placed by lattice step j, with u at the angle alpha in that stance
    foot's frame (each step turns the next stance frame by its yaw change, so alpha
    follows exactly)."""

    def __init__(self, W: np.ndarray, slack: np.ndarray, dyaw_samples: np.ndarray,
                 max_mid_step_m: float, lattice: np.ndarray, snap_m: float):
        self.W = W  # (levels, 2, m_max + 1, k, n_angles)
        self.levels = np.array(TURN_LEVELS_RAD)
        self.slack = slack  # (m_max + 1,)
        self.dyaw_samples = dyaw_samples  # (k,) yaw changes in angle samples (rounded)
        self.max_mid_step_m = max_mid_step_m
        self.abs_dyaw = np.abs(lattice[:, 2])
        # the feet of a pair one lattice step apart are at most this far from their mid-point
        self.half_span_m = 0.5 * (float(np.max(np.hypot(lattice[:, 0], lattice[:, 1]))) + snap_m)
        self.n = W.shape[4]

    def bound(self, c, go_per_m, carrot, carrot_rest_m, goal_xys, goal_step_range_m, xy, yaw,
              other_xy, side: str, nx, ny, mid, r, steps_left: int, h_adm=None
              ) -> np.ndarray:
        """The bound of the module docstring for nodes whose foot ``side`` was just placed
        at (xy, yaw) (n, 2), (n,), the other at ``other_xy``, (nx, ny) (n, k) the unsnapped
        lattice footholds of their next step, ``mid`` and ``r`` their mid-points and
        distances to the ``carrot``; config ``c``; where a step onto a goal footprint
        (within ``goal_step_range_m`` of its stance foot) may come in the steps left, its
        minimum with the goal bound ``h_adm`` (n,) (None: -inf there)."""
        dist_goal = np.min([np.hypot(mid[:, 0] - g[0], mid[:, 1] - g[1]) for g in goal_xys],
                           axis=0)
        far = dist_goal > (goal_step_range_m + self.half_span_m
                           + (steps_left - 1) * self.max_mid_step_m)
        if not np.any(far) and h_adm is None:
            return np.full(len(r), -np.inf)
        ux = (carrot[0] - mid[:, 0]) / np.maximum(r, 1e-12)
        uy = (carrot[1] - mid[:, 1]) / np.maximum(r, 1e-12)
        # the first step exactly: every lattice foothold of the other foot, snapped
        g = c.grid_m
        gx, gy = np.round(nx / g) * g, np.round(ny / g) * g
        ddx, ddy = gx - other_xy[0], gy - other_xy[1]
        cy_, sy_ = np.cos(yaw)[:, None], np.sin(yaw)[:, None]
        sign = 1.0 if side == "right" else -1.0  # the next swing foot's side
        rx, ry = gx - xy[:, 0:1], gy - xy[:, 1:2]
        xs = cy_ * rx + sy_ * ry
        ys = sign * (-sy_ * rx + cy_ * ry)
        extra = (c.cost_distance_per_m * np.hypot(ddx, ddy)
                 + c.cost_yaw_per_rad * self.abs_dyaw[None, :]
                 + c.cost_width_per_m * np.abs(ys - c.goal_step_width_m)
                 + c.cost_backward_per_m * np.maximum(0.0, -xs)
                 + c.cost_long_step_per_m * np.maximum(0.0, xs - c.nominal_step_length_m))
        alpha = np.arctan2(uy, ux) - yaw
        first = go_per_m * 0.5 * (ddx * ux[:, None] + ddy * uy[:, None]) - extra
        # the carrot's direction from the terminal mid-point is within eps of u's; the
        # turn counts only where every terminal is farther than a nominal step from it
        reach = steps_left * self.max_mid_step_m
        eps = np.where((reach < r) & (r - reach + carrot_rest_m > c.nominal_step_length_m),
                       np.arcsin(np.minimum(reach / np.maximum(r, 1e-12), 1.0)), np.inf)
        rest = self.after_first(0 if side == "right" else 1, steps_left - 1, alpha, eps)
        gain = np.max(first + rest, axis=1)
        v = (steps_left * c.cost_step + go_per_m * carrot_rest_m
             + np.maximum(0.0, go_per_m * r - gain))
        return np.where(far, v, -np.inf if h_adm is None else np.minimum(v, h_adm))

    def index(self, alpha: np.ndarray) -> np.ndarray:
        """The angle sample nearest to alpha [rad] (any shape)."""
        return np.rint(np.remainder(alpha + math.pi, 2.0 * math.pi) / ANGLE_STEP_RAD
                       ).astype(np.int64) % self.n

    def after_first(self, side: int, m: int, alpha: np.ndarray, eps_rad: np.ndarray
                    ) -> np.ndarray:
        """(n, k): the most the m steps after a first lattice step j' can gain, less the
        terminal's turn beyond eps_rad (n,), the first taken from a stance foot on
        ``side`` with u at alpha (n,) in its frame."""
        sq = 1.0 if side == 0 else -1.0  # the first step's swing side: left from a right foot
        k = (self.index(alpha)[:, None] - (sq * self.dyaw_samples)[None, :].astype(np.int64)
             ) % self.n
        level = np.searchsorted(self.levels, eps_rad - 1e-12)
        return (self.W[level[:, None], 1 - side, m, np.arange(self.W.shape[3])[None, :], k]
                + self.slack[m])


@functools.lru_cache(maxsize=16)
def _cached(lattice_bytes: bytes, n: int, costs: tuple, max_steps: int) -> ProgressGains:
    lattice = np.frombuffer(lattice_bytes, dtype=float).reshape(n, 3)
    return _build(lattice, costs, max_steps)


def _cost_key(c, go_per_m: float, snap_m: float, last: float) -> tuple:
    """The step cost's weights of config ``c``, the horizon value's ``go_per_m``, the snap
    and one table's own factor, as the tables' cache key (floats)."""
    return tuple(float(v) for v in (
        go_per_m, c.cost_distance_per_m, c.cost_yaw_per_rad, c.cost_width_per_m,
        c.cost_backward_per_m, c.cost_long_step_per_m, c.goal_step_width_m,
        c.nominal_step_length_m, snap_m, last))


def progress_gains(lattice: np.ndarray, config, go_per_m: float, snap_m: float,
                   turn_per_rad: float) -> ProgressGains:
    """The gain tables of ``lattice`` (k, 3: x_m, y_m toward the swing side, dyaw_rad) for
    the step cost's weights of ``config`` (a StepPlannerConfig with a horizon), the
    horizon value's ``go_per_m`` and ``turn_per_rad``, positions snapped by up to
    ``snap_m``."""
    lat = np.ascontiguousarray(lattice, dtype=float)
    return _cached(lat.tobytes(), lat.shape[0],
                   _cost_key(config, go_per_m, snap_m, turn_per_rad), int(config.horizon_steps))


def _build(lattice: np.ndarray, costs: tuple, max_steps: int) -> ProgressGains:
    go, cd, cy, cw, cb, cl, w_nom, L, snap, turn = costs
    x, y, dyaw = lattice[:, 0], lattice[:, 1], lattice[:, 2]
    k = len(x)
    # the step's own cost beyond cost_step, except the distance (below), at least; snapping
    # moves the foothold by up to snap in the stance frame
    own = (cy * np.abs(dyaw) + cw * np.maximum(np.abs(y - w_nom) - snap, 0.0)
           + cb * np.maximum(-x - snap, 0.0) + cl * np.maximum(x - L - snap, 0.0))
    n = int(round(2.0 * math.pi / ANGLE_STEP_RAD))
    angles = np.arange(n) * ANGLE_STEP_RAD - math.pi
    e = np.stack([np.cos(angles), np.sin(angles)])  # (2, n)
    G = np.empty((2, k, k, n))  # side of the stance foot, j, j', alpha
    max_mid = 0.0
    for side, sign_p in ((0, -1.0), (1, 1.0)):  # the stance foot's side: right -1, left +1
        sign_q = -sign_p  # the swing foot is the other one
        # the swing foot O before the step, in the stance foot P's frame: P was placed from
        # O by a lattice step j with P's side toward +y of O's frame (sign_p)
        c, s = np.cos(-sign_p * dyaw), np.sin(-sign_p * dyaw)
        ox = -(c * x - s * sign_p * y)
        oy = -(s * x + c * sign_p * y)
        # the new foothold N from P by a lattice step j' toward the swing side
        dx = x[None, :] - ox[:, None]  # (j, j')
        dy = sign_q * y[None, :] - oy[:, None]
        disp = np.hypot(dx, dy)
        max_mid = max(max_mid, float(disp.max()) / 2.0 + snap)
        extra = cd * np.maximum(disp - 2.0 * snap, 0.0) + own[None, :]
        # G = go (N - O) / 2 . e - extra, each (N - O) / 2 within snap of the lattice's
        G[side] = (go * (0.5 * (dx[:, :, None] * e[0] + dy[:, :, None] * e[1]) + snap)
                   - extra[:, :, None])
    shift = dyaw / ANGLE_STEP_RAD
    dyaw_samples = np.rint(shift)
    half_samples = np.rint(0.5 * shift)
    err_rad = float(max(np.max(np.abs(shift - dyaw_samples)),
                        np.max(np.abs(0.5 * shift - half_samples)))) * ANGLE_STEP_RAD
    idx = np.arange(n)
    W = np.zeros((len(TURN_LEVELS_RAD), 2, max_steps + 1, k, n))
    for level, eps in enumerate(TURN_LEVELS_RAD):
        # the terminal: the feet's heading after the last step j' (placed a foot on side_N)
        # is half its yaw change back from the new stance frame, alpha' + sq dyaw_j' / 2
        for side_n in range(2):
            sq = 1.0 if side_n == 1 else -1.0
            e_u = angles[None, :] + sq * half_samples[:, None] * ANGLE_STEP_RAD
            e_u = np.remainder(e_u + math.pi, 2.0 * math.pi) - math.pi
            W[level, side_n, 0] = -turn * np.maximum(0.0, np.abs(e_u) - eps)
        for m in range(1, max_steps + 1):
            for side in range(2):
                sq = 1.0 if side == 0 else -1.0
                best = np.full((k, n), -np.inf)
                for jp in range(k):
                    nxt = W[level, 1 - side, m - 1, jp, (idx - int(sq * dyaw_samples[jp])) % n]
                    best = np.maximum(best, G[side, :, jp, :] + nxt[None, :])
                W[level, side, m] = best
    # alpha is rounded to a sample once and each turn by up to err_rad; G changes by at
    # most go * max |Delta| per radian of alpha, the terminal's turn by ``turn``
    m_all = np.arange(max_steps + 1)
    slack = (go * max_mid * m_all + turn) * (0.5 * ANGLE_STEP_RAD + (m_all + 1) * err_rad)
    return ProgressGains(W, slack, dyaw_samples, max_mid, lattice, snap)


#: HeadingBound's functionals (s1, s2): s1 fwd + s2 f_lat lat <= |fwd| + f_lat |lat|;
#: (0, 0) bounds the steps' own costs alone.
_SIGNS = tuple((s1, s2 * f) for s1 in (1.0, -1.0) for s2 in (1.0, -1.0)
               for f in (1.0, 2.0 / 3.0, 1.0 / 3.0)) + ((1.0, 0.0), (-1.0, 0.0), (0.0, 0.0))


class HeadingBound:
    """A lower bound of a horizon node's value that sees the terminal heading: with
    (fwd, lat) the carrot from the terminal mid-point in the feet's heading frame,
    ``|fwd| + f_lat |lat| >= w_s . (P - sum_i Delta_i)`` for each ``w_s = (s1, f_lat s2)``
    of ``_SIGNS`` in that frame (P the carrot from the node's mid-point). The
    terminal heading is the node's plus a sum of the lattice's yaw changes (multiples of
    ``unit_rad``), so grouping sequences by it,

        value >= k cost_step + go rest
                 + min_psi [turn(psi) + max_s (go w_s(psi) . P - A_s(k, j, psi))],

    with A_s(k, j, psi) the most ``sum_i (go w_s(psi) . Delta_i - extra_i)`` over the k
    lattice steps after a stance foot placed by lattice step j whose terminal heading is
    psi from that foot's yaw: a dynamic program over (step, j, psi), exact up to snapping
    (each Delta within ``snap_m`` of the lattice's, each cost term as in
    :class:`ProgressGains`). turn(psi) bounds the terminal's turn toward the carrot as
    :class:`ProgressGains` does. Grouping by the heading keeps the lateral price, which
    one straight-line direction loses."""

    def __init__(self, A: np.ndarray, psi0: int, unit_rad: float, lat_factor: float,
                 max_mid_step_m: float):
        self.max_mid_step_m = max_mid_step_m  # farthest the mid-point moves in a step [m]
        self.A = A  # (functionals, 2 sides, m_max + 1, k, n_psi), snapping's slack included
        self.A_last = np.ascontiguousarray(np.moveaxis(A, 0, -1))  # functionals last
        # the terminal headings m steps can reach: psi_rad[q_lo[m]:q_hi[m]]
        live = np.any(np.isfinite(A), axis=(0, 1, 3))  # (m_max + 1, n_psi)
        self.q_lo = np.array([np.argmax(row) if row.any() else 0 for row in live], np.int64)
        self.q_hi = np.array([len(row) - np.argmax(row[::-1]) if row.any() else 0
                              for row in live], np.int64)
        self.psi0 = psi0  # the index of psi = 0
        self.psi_rad = (np.arange(A.shape[4]) - psi0) * unit_rad
        self.lat_factor = lat_factor
        w = np.array(_SIGNS)
        c, s = np.cos(self.psi_rad), np.sin(self.psi_rad)
        # w_s(psi) in the stance frame: s1 (c, s) + f_lat s2 (-s, c)
        self.wx = w[:, 0:1] * c[None, :] - lat_factor * w[:, 1:2] * s[None, :]
        self.wy = w[:, 0:1] * s[None, :] + lat_factor * w[:, 1:2] * c[None, :]

    def bound(self, side: int, j: np.ndarray, m: int, px: np.ndarray, py: np.ndarray,
              turn_lb: np.ndarray) -> np.ndarray:
        """(n,) min over psi of turn_lb(psi) + max_s (w_s(psi) . P - A_s) for nodes placed by
        lattice steps j (n,) on ``side`` (0 right), m steps left, P = (px, py) go times the
        carrot from the node's mid-point in the node's stance frame (n,), turn_lb (n, n_psi)
        the terminal turn's bound; the caller adds k cost_step + go rest."""
        A = self.A[:, side, m][:, j, :]  # (functionals, n, n_psi)
        lin = (self.wx[:, None, :] * px[None, :, None] + self.wy[:, None, :] * py[None, :, None]
               - A)
        return np.min(np.max(lin, axis=0) + turn_lb, axis=1)


def heading_bound(lattice: np.ndarray, config, go_per_m: float, snap_m: float,
                  lat_factor: float) -> HeadingBound | None:
    """The :class:`HeadingBound` tables of ``lattice`` for ``config`` (with a horizon); None
    if the lattice's yaw changes are not multiples of 0.01 deg."""
    lat = np.ascontiguousarray(lattice, dtype=float)
    return _heading_cached(lat.tobytes(), lat.shape[0],
                           _cost_key(config, go_per_m, snap_m, lat_factor),
                           int(config.horizon_steps))


@functools.lru_cache(maxsize=16)
def _heading_cached(lattice_bytes: bytes, n: int, costs: tuple, max_steps: int):
    lattice = np.frombuffer(lattice_bytes, dtype=float).reshape(n, 3)
    return _heading_build(lattice, costs, max_steps)


def _heading_build(lattice: np.ndarray, costs: tuple, max_steps: int):
    go, cd, cy, cw, cb, cl, w_nom, L, snap, f_lat = costs
    x, y, dyaw = lattice[:, 0], lattice[:, 1], lattice[:, 2]
    k = len(x)
    cdeg = np.rint(np.degrees(dyaw) * 100.0).astype(np.int64)  # 0.01 deg
    if np.max(np.abs(np.degrees(dyaw) * 100.0 - cdeg)) > 1e-6:
        return None
    g = int(np.gcd.reduce(np.abs(cdeg))) if np.any(cdeg) else 1
    q = cdeg // g  # yaw changes in units of 2 unit
    unit_rad = math.radians(0.5 * g / 100.0)
    qmax = int(np.max(np.abs(q)))
    n_half = qmax * (2 * max_steps + 1)
    n_psi = 2 * n_half + 1
    own = (cy * np.abs(dyaw) + cw * np.maximum(np.abs(y - w_nom) - snap, 0.0)
           + cb * np.maximum(-x - snap, 0.0) + cl * np.maximum(x - L - snap, 0.0))
    psi_rad = (np.arange(n_psi) - n_half) * unit_rad
    w = np.array(_SIGNS)
    cps, sps = np.cos(psi_rad), np.sin(psi_rad)
    wx = w[:, 0:1] * cps[None, :] - f_lat * w[:, 1:2] * sps[None, :]  # (functionals, n_psi)
    wy = w[:, 0:1] * sps[None, :] + f_lat * w[:, 1:2] * cps[None, :]
    wn = np.hypot(wx, wy)
    A = np.full((len(_SIGNS), 2, max_steps + 1, k, n_psi), -np.inf)
    max_mid = 0.0
    gain = []  # per stance side: (functionals, j, j', n_psi) go w . Delta - extra, snapped
    for side, sign_p in ((0, -1.0), (1, 1.0)):
        sign_q = -sign_p
        cc, ss = np.cos(-sign_p * dyaw), np.sin(-sign_p * dyaw)
        ox = -(cc * x - ss * sign_p * y)
        oy = -(ss * x + cc * sign_p * y)
        dx = x[None, :] - ox[:, None]
        dy = sign_q * y[None, :] - oy[:, None]
        disp = np.hypot(dx, dy)
        max_mid = max(max_mid, float(disp.max()) / 2.0 + snap)
        extra = cd * np.maximum(disp - 2.0 * snap, 0.0) + own[None, :]
        gain.append(go * (0.5 * (dx[None, :, :, None] * wx[:, None, None, :]
                                 + dy[None, :, :, None] * wy[:, None, None, :])
                          + snap * wn[:, None, None, :]) - extra[None, :, :, None])
        # the terminal: the pair's heading is half the placing step's yaw change back
        A[:, side, 0, np.arange(k), n_half - int(sign_p) * q] = 0.0
    for m in range(1, max_steps + 1):
        for side in range(2):
            sign_q = 1.0 if side == 0 else -1.0
            best = np.full((len(_SIGNS), k, n_psi), -np.inf)
            for jp in range(k):
                r = int(sign_q) * 2 * int(q[jp])  # the child's stance frame turns by r units
                nxt = np.full((len(_SIGNS), n_psi), -np.inf)
                # A_{m-1}(child, psi - r)
                if r >= 0:
                    nxt[:, r:] = A[:, 1 - side, m - 1, jp, :n_psi - r]
                else:
                    nxt[:, :r] = A[:, 1 - side, m - 1, jp, -r:]
                best = np.maximum(best, gain[side][:, :, jp, :] + nxt[:, None, :])
            A[:, side, m] = best
    return HeadingBound(A, n_half, unit_rad, f_lat, max_mid)
