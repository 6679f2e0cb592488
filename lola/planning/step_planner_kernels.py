"""Numba kernel of the A* step planner (:mod:`lola.planning.step_planner`): one call
evaluates every candidate foothold of one node expansion.

For each candidate (x, y, yaw) of the swing foot, given the stance foot and where the swing
foot stands now, the kernel finds

* the foothold's surface: the sole outline wholly inside a steppable surface (its plane's
  height), or wholly outside every surface (the ground, z = 0); partly on a surface is
  invalid (paper 4.3: the foothold's pose from the surface);
* the height change against the stance foot (at most ``max_step_up_m``);
* the clearance of the simplified robot model R_A* (the foot's two capsules and the lower
  leg's capsule, the lower leg rotating with the step: its knee from the two-link leg
  between the ankle and the hip at touch-down) to E's SSVs, at least ``margin_m`` (and
  more for tall obstacles, by a per-SSV extra margin);
* the obstacles under the swing path (their ground polygons overlapping the convex hull of
  the old and new sole outlines): each at most ``max_step_over_height_m`` above the higher
  end of the step, and the swing apex raised to clear the highest by ``swing_clearance_m``;
* the step time and the step's cost.

Arrays are world-frame metres and radians; see :func:`evaluate_footholds` for the layout.
"""

from __future__ import annotations

import math

from numba import njit
import numpy as np

from lola.geometry.ssv_kernels import KIND_LINE, ssv_distance_kernel
from lola.robot import parameters as lp

__all__ = ["CLEARANCE_CAP_M", "P_COUNT", "P_NAMES", "SWING_BOX_GAP_M", "clearance_ok",
           "evaluate_footholds",
           "kernel_foot_lines", "kernel_params"]

#: Parameter vector layout of :func:`evaluate_footholds` (index, name).
P_NAMES = (
    "margin_m", "max_step_up_m", "max_step_over_height_m", "swing_clearance_m",
    "default_swing_height_m", "nominal_width_m", "ankle_height_m", "hip_height_m",
    "hip_half_spacing_m", "thigh_length_m", "shank_length_m", "shank_radius_m",
    "foot_radius_m", "nominal_step_time_s", "step_time_per_m_height_s",
    "step_over_time_s", "cost_step", "cost_distance_per_m", "cost_yaw_per_rad",
    "cost_width_per_m", "cost_backward_per_m", "cost_height_per_m", "cost_step_over",
    "nominal_step_length_m", "cost_long_step_per_m",
)
P_COUNT = len(P_NAMES)
#: Clearances above this [m] are reported as this (farther SSV pairs are not computed).
CLEARANCE_CAP_M = 0.25
#: The swing's convex hull and an obstacle's ground polygon whose bounding boxes are this
#: far apart [m] are taken as separated without their separating-axis test (which finds
#: them separated: the gap is far above its rounding).
SWING_BOX_GAP_M = 1e-6
(_MARGIN, _MAX_UP, _MAX_OVER, _SWING_CLR, _SWING_DEF, _W_NOM, _ANKLE_H, _HIP_H, _HIP_HALF,
 _THIGH, _SHANK, _SHANK_R, _FOOT_R, _T_NOM, _T_PER_H, _T_OVER, _C_STEP, _C_DIST, _C_YAW,
 _C_WIDTH, _C_BACK, _C_HEIGHT, _C_OVER, _L_NOM, _C_LONG) = range(P_COUNT)


@njit(cache=True, inline="always")
def _wrap(a):
    """a wrapped to [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@njit(cache=True, inline="always")
def _inside_convex(px, py, V, a, b, tol):
    """(px, py) inside the ccw polygon V[a:b] with ``tol`` >= 0 inside every edge."""
    n = b - a
    for i in range(n):
        x0, y0 = V[a + i, 0], V[a + i, 1]
        x1, y1 = V[a + (i + 1) % n, 0], V[a + (i + 1) % n, 1]
        ex, ey = x1 - x0, y1 - y0
        L = math.sqrt(ex * ex + ey * ey)
        if L <= 0.0:
            continue
        if (ex * (py - y0) - ey * (px - x0)) / L < tol:
            return False
    return True


@njit(cache=True)
def _separated(A, na, B, a, b):
    """Whether the convex polygons A[:na] and B[a:b] (any orientation) have a separating
    axis among their edge normals (touching counts as separated)."""
    for which in range(2):
        if which == 0:
            P, p0, n = A, 0, na
        else:
            P, p0, n = B, a, b - a
        for i in range(n):
            ex = P[p0 + (i + 1) % n, 0] - P[p0 + i, 0]
            ey = P[p0 + (i + 1) % n, 1] - P[p0 + i, 1]
            nx, ny = -ey, ex
            amin, amax = np.inf, -np.inf
            for k in range(na):
                s = nx * A[k, 0] + ny * A[k, 1]
                amin, amax = min(amin, s), max(amax, s)
            bmin, bmax = np.inf, -np.inf
            for k in range(a, b):
                s = nx * B[k, 0] + ny * B[k, 1]
                bmin, bmax = min(bmin, s), max(bmax, s)
            if amax <= bmin or bmax <= amin:
                return True
    return False


@njit(cache=True)
def _hull8(P, n, out):
    """Convex hull (monotone chain) of P[:n] into out; returns the vertex count."""
    idx = np.argsort(P[:n, 0] + 1e-9 * P[:n, 1])
    Q = P[idx]
    m = 0
    for k in range(2):
        start = m
        rng = range(n) if k == 0 else range(n - 1, -1, -1)
        for i in rng:
            while m >= start + 2:
                ox, oy = out[m - 2, 0], out[m - 2, 1]
                ax, ay = out[m - 1, 0] - ox, out[m - 1, 1] - oy
                bx, by = Q[i, 0] - ox, Q[i, 1] - oy
                if ax * by - ay * bx <= 0.0:
                    m -= 1
                else:
                    break
            out[m, 0], out[m, 1] = Q[i, 0], Q[i, 1]
            m += 1
        m -= 1
    return m


@njit(cache=True)
def _outline_world(outline, x, y, yaw, out, o):
    c, s = math.cos(yaw), math.sin(yaw)
    for k in range(outline.shape[0]):
        out[o + k, 0] = x + c * outline[k, 0] - s * outline[k, 1]
        out[o + k, 1] = y + s * outline[k, 0] + c * outline[k, 1]


@njit(cache=True)
def _min_clearance(S, ks, rs, cs, bs, nS, P, kind, rad, cen, bnd, extra, cutoff, cap):
    """Smallest signed distance between the robot SSVs S[:nS] and E's SSVs, each less the
    SSV's ``extra`` margin [m], capped at ``cap`` (bounding-sphere culled; stops early
    below ``cutoff``)."""
    best = cap
    for i in range(nS):
        for j in range(P.shape[0]):
            dx = cs[i, 0] - cen[j, 0]
            dy = cs[i, 1] - cen[j, 1]
            dz = cs[i, 2] - cen[j, 2]
            if math.sqrt(dx * dx + dy * dy + dz * dz) - bs[i] - bnd[j] - extra[j] >= best:
                continue
            d, _, _ = ssv_distance_kernel(S[i], ks[i], rs[i], P[j], kind[j], rad[j])
            d -= extra[j]
            if d < best:
                best = d
                if best < cutoff:
                    return best
    return best


@njit(cache=True)
def _robot_ssvs(x, y, z, yaw, hip, p, foot_lines, S, ks, rs, cs, bs):
    """R_A* at the foothold: the foot's capsules (sole frame ``foot_lines``) and the lower
    leg from the ankle to the knee of the two-link leg reaching ``hip``; returns the count."""
    c, s = math.cos(yaw), math.sin(yaw)
    n = 0
    r_f = p[_FOOT_R]
    for k in range(foot_lines.shape[0]):
        for e in range(2):
            lx, ly, lz = foot_lines[k, e, 0], foot_lines[k, e, 1], foot_lines[k, e, 2]
            S[n, e, 0] = x + c * lx - s * ly
            S[n, e, 1] = y + s * lx + c * ly
            S[n, e, 2] = z + lz
        S[n, 2] = S[n, 1]
        ks[n], rs[n] = KIND_LINE, r_f
        n += 1
    ax, ay, az = x, y, z + p[_ANKLE_H]
    vx, vy, vz = hip[0] - ax, hip[1] - ay, hip[2] - az
    L = math.sqrt(vx * vx + vy * vy + vz * vz)
    lt, ls = p[_THIGH], p[_SHANK]
    if L >= lt + ls or L <= 1e-9:
        f = ls / max(L, 1e-9)
        kx, ky, kz = ax + f * vx, ay + f * vy, az + f * vz
    else:
        a = (ls * ls - lt * lt + L * L) / (2.0 * L)  # ankle to the knee's foot point
        h = math.sqrt(max(ls * ls - a * a, 0.0))
        ux, uy, uz = vx / L, vy / L, vz / L
        fx, fy, fz = c, s, 0.0  # the knee bends forward, along the foot
        dot = fx * ux + fy * uy + fz * uz
        px, py, pz = fx - dot * ux, fy - dot * uy, fz - dot * uz
        pn = math.sqrt(px * px + py * py + pz * pz)
        if pn > 1e-9:
            px, py, pz = px / pn, py / pn, pz / pn
        kx, ky, kz = ax + a * ux + h * px, ay + a * uy + h * py, az + a * uz + h * pz
    wx, wy, wz = kx - ax, ky - ay, kz - az
    wn = max(math.sqrt(wx * wx + wy * wy + wz * wz), 1e-9)
    wx, wy, wz = wx / wn, wy / wn, wz / wn
    lo, hi = 0.08, wn - 0.04  # as the shank's SSV of lola.robot.ssv_model
    S[n, 0, 0], S[n, 0, 1], S[n, 0, 2] = ax + lo * wx, ay + lo * wy, az + lo * wz
    S[n, 1, 0], S[n, 1, 1], S[n, 1, 2] = ax + hi * wx, ay + hi * wy, az + hi * wz
    S[n, 2] = S[n, 1]
    ks[n], rs[n] = KIND_LINE, p[_SHANK_R]
    n += 1
    for i in range(n):
        mx = 0.5 * (S[i, 0, 0] + S[i, 1, 0])
        my = 0.5 * (S[i, 0, 1] + S[i, 1, 1])
        mz = 0.5 * (S[i, 0, 2] + S[i, 1, 2])
        cs[i, 0], cs[i, 1], cs[i, 2] = mx, my, mz
        hx, hy, hz = S[i, 1, 0] - mx, S[i, 1, 1] - my, S[i, 1, 2] - mz
        bs[i] = math.sqrt(hx * hx + hy * hy + hz * hz) + rs[i]
    return n


@njit(cache=True)
def _clearance(x, y, z, yaw, stance, side_sign, foot_lines, P, kind, rad, cen, bnd, extra,
               params, cap, hip, S, ks, rs, cs, bs):
    """R_A*'s clearance at the foothold (x, y, z, yaw) with the hip between it and the
    stance foot, capped at ``cap`` (hip, S .. bs: work arrays)."""
    zm = 0.5 * (z + stance[2])
    mean_yaw = stance[3] + 0.5 * _wrap(yaw - stance[3])
    lat_x, lat_y = -math.sin(mean_yaw) * side_sign, math.cos(mean_yaw) * side_sign
    hip[0] = 0.5 * (x + stance[0]) + params[_HIP_HALF] * lat_x
    hip[1] = 0.5 * (y + stance[1]) + params[_HIP_HALF] * lat_y
    hip[2] = zm + params[_HIP_H]
    nS = _robot_ssvs(x, y, z, yaw, hip, params, foot_lines, S, ks, rs, cs, bs)
    return _min_clearance(S, ks, rs, cs, bs, nS, P, kind, rad, cen, bnd, extra,
                          params[_MARGIN], cap)


@njit(cache=True)
def clearance_ok(foothold, stance, side_sign, foot_lines, P, kind, rad, cen, bnd, extra,
                 params):
    """Whether R_A* keeps ``margin_m`` at ``foothold`` (4,: x, y, z, yaw) of the swing foot
    with the stance foot at ``stance`` (4,), as :func:`evaluate_footholds` checks it."""
    n = foot_lines.shape[0] + 1
    clr = _clearance(foothold[0], foothold[1], foothold[2], foothold[3], stance, side_sign,
                     foot_lines, P, kind, rad, cen, bnd, extra, params, params[_MARGIN],
                     np.empty(3), np.empty((n, 3, 3)), np.empty(n, dtype=np.int64),
                     np.empty(n), np.empty((n, 3)), np.empty(n))
    return clr >= params[_MARGIN]


@njit(cache=True)
def _boxes(V, off):
    """(n, 4) x_min, y_min, x_max, y_max of the polygons V[off[k]:off[k + 1]]."""
    out = np.empty((off.shape[0] - 1, 4))
    for k in range(off.shape[0] - 1):
        out[k, 0], out[k, 1] = np.inf, np.inf
        out[k, 2], out[k, 3] = -np.inf, -np.inf
        for q in range(off[k], off[k + 1]):
            out[k, 0] = min(out[k, 0], V[q, 0])
            out[k, 1] = min(out[k, 1], V[q, 1])
            out[k, 2] = max(out[k, 2], V[q, 0])
            out[k, 3] = max(out[k, 3], V[q, 1])
    return out


@njit(cache=True)
def _swing_top(pts, hull, obs_box, obs_v, obs_off, obs_top):
    """The highest top of the obstacles whose ground polygon meets the convex hull of the
    old and new sole outlines ``pts`` (8, 2) (-inf: none); an obstacle whose bounding box
    ``obs_box`` is SWING_BOX_GAP_M clear of the points' is clear of the hull."""
    x0, y0 = np.inf, np.inf
    x1, y1 = -np.inf, -np.inf
    for q in range(8):
        x0, y0 = min(x0, pts[q, 0]), min(y0, pts[q, 1])
        x1, y1 = max(x1, pts[q, 0]), max(y1, pts[q, 1])
    top = -np.inf
    nh = -1
    for k in range(obs_top.shape[0]):
        if (x0 > obs_box[k, 2] + SWING_BOX_GAP_M or obs_box[k, 0] > x1 + SWING_BOX_GAP_M
                or y0 > obs_box[k, 3] + SWING_BOX_GAP_M or obs_box[k, 1] > y1 + SWING_BOX_GAP_M):
            continue
        if nh < 0:
            nh = _hull8(pts, 8, hull)
        if not _separated(hull, nh, obs_v, obs_off[k], obs_off[k + 1]):
            top = max(top, obs_top[k])
    return top


@njit(cache=True)
def evaluate_footholds(cand, stance, old, side_sign, outline, foot_lines,
                       P, kind, rad, cen, bnd, extra,
                       obs_v, obs_off, obs_top,
                       surf_v, surf_off, surf_plane, params,
                       valid, z_out, swing_out, time_out, cost_out, clear_out,
                       report_clearance=True, check_clearance=True):
    """Evaluate the candidate footholds ``cand`` (m, 3: x, y, yaw) of the swing foot.

    stance, old: (4,) x, y, z, yaw of the stance foot and of the swing foot where it stands.
    side_sign: +1 when the swing foot is the left one (its side is the stance frame's +y).
    outline: (4, 2) sole outline (sole frame); foot_lines: (k, 2, 3) the foot's capsule
    axes (sole frame). P, kind, rad, cen, bnd: E's packed SSVs (with bounding spheres);
    extra (n,): clearance each needs beyond ``margin_m`` [m] (R_A*'s clearance is taken
    less it).
    obs_v (q, 2), obs_off (n_o + 1), obs_top (n_o): ground polygons (ccw) and tops of the
    things a swing must clear. surf_v, surf_off: surfaces' ccw polygons; surf_plane
    (n_s, 4): unit normal and offset d of n . p = d. params: see P_NAMES.
    Writes valid, z_out, swing_out (NaN: the default swing height), time_out, cost_out and
    clear_out (R_A*'s clearance, m, at most CLEARANCE_CAP_M) for every candidate; with
    ``report_clearance`` False, clear_out is only below ``margin_m`` where the clearance is
    (SSV pairs farther apart than the margin are not computed: the search's case). With
    ``check_clearance`` False, R_A* is left out (clear_out NaN; see :func:`clearance_ok`).
    """
    m = cand.shape[0]
    corners = np.empty((4, 2))
    hullpts = np.empty((8, 2))
    hull = np.empty((9, 2))
    S = np.empty((foot_lines.shape[0] + 1, 3, 3))
    ks = np.empty(foot_lines.shape[0] + 1, dtype=np.int64)
    rs = np.empty(foot_lines.shape[0] + 1)
    cs = np.empty((foot_lines.shape[0] + 1, 3))
    bs = np.empty(foot_lines.shape[0] + 1)
    hip = np.empty(3)
    n_surf = surf_off.shape[0] - 1
    _outline_world(outline, old[0], old[1], old[3], hullpts, 0)
    obs_box = _boxes(obs_v, obs_off)
    cy, sy = math.cos(stance[3]), math.sin(stance[3])
    for i in range(m):
        x, y, yaw = cand[i, 0], cand[i, 1], cand[i, 2]
        valid[i] = False
        z_out[i] = np.nan
        swing_out[i] = np.nan
        time_out[i] = np.nan
        cost_out[i] = np.inf
        clear_out[i] = np.nan
        # --- the surface under the sole
        _outline_world(outline, x, y, yaw, corners, 0)
        z = 0.0
        partial = False
        best_h = -np.inf
        for k in range(n_surf):
            a, b = surf_off[k], surf_off[k + 1]
            n_in = 0
            for q in range(4):
                if _inside_convex(corners[q, 0], corners[q, 1], surf_v, a, b, 0.0):
                    n_in += 1
            if n_in == 4:
                h = (surf_plane[k, 3] - surf_plane[k, 0] * x - surf_plane[k, 1] * y) \
                    / surf_plane[k, 2]
                best_h = max(best_h, h)
            elif n_in > 0 or _inside_convex(x, y, surf_v, a, b, 0.0):
                partial = True
        if best_h > -np.inf:
            z = best_h
        elif partial:
            continue
        dz = z - stance[2]
        if abs(dz) > params[_MAX_UP]:
            continue
        # --- R_A* against E
        if check_clearance:
            clr = _clearance(x, y, z, yaw, stance, side_sign, foot_lines, P, kind, rad, cen,
                             bnd, extra, params,
                             CLEARANCE_CAP_M if report_clearance else params[_MARGIN],
                             hip, S, ks, rs, cs, bs)
            clear_out[i] = clr
            if clr < params[_MARGIN]:
                continue
        # --- what the swing passes over
        for q in range(4):
            hullpts[4 + q, 0], hullpts[4 + q, 1] = corners[q, 0], corners[q, 1]
        top = _swing_top(hullpts, hull, obs_box, obs_v, obs_off, obs_top)
        z_hi = max(z, old[2])
        if top - z_hi > params[_MAX_OVER]:
            continue
        need = top + params[_SWING_CLR] - z_hi
        over = top > -np.inf and need > params[_SWING_DEF] + 1e-9
        if over:
            swing_out[i] = need
        # --- step time and cost (the step in the stance frame, y toward the swing side)
        dx, dy = x - stance[0], y - stance[1]
        xs = cy * dx + sy * dy
        ys = side_sign * (-sy * dx + cy * dy)
        dyaw = _wrap(yaw - stance[3])
        disp = math.sqrt((x - old[0]) ** 2 + (y - old[1]) ** 2)
        time_out[i] = params[_T_NOM] + params[_T_PER_H] * abs(dz) + (
            params[_T_OVER] if over else 0.0)
        cost_out[i] = (params[_C_STEP] + params[_C_DIST] * disp + params[_C_YAW] * abs(dyaw)
                       + params[_C_WIDTH] * abs(ys - params[_W_NOM])
                       + params[_C_BACK] * max(0.0, -xs) + params[_C_HEIGHT] * abs(dz)
                       + params[_C_LONG] * max(0.0, xs - params[_L_NOM])
                       + (params[_C_OVER] if over else 0.0))
        z_out[i] = z
        valid[i] = True


def kernel_params(config) -> np.ndarray:
    """The parameter vector (P_NAMES) of a StepPlannerConfig."""
    values = {
        "margin_m": config.margin_m, "max_step_up_m": config.max_step_up_m,
        "max_step_over_height_m": config.max_step_over_height_m,
        "swing_clearance_m": config.swing_clearance_m,
        "default_swing_height_m": config.default_swing_height_m,
        "nominal_width_m": config.goal_step_width_m, "ankle_height_m": lp.ANKLE_HEIGHT_M,
        "hip_height_m": config.hip_height_m, "hip_half_spacing_m": 0.5 * lp.HIP_SPACING_M,
        "thigh_length_m": lp.THIGH_LENGTH_M, "shank_length_m": lp.SHANK_LENGTH_M,
        "shank_radius_m": config.shank_radius_m, "foot_radius_m": config.foot_radius_m,
        "nominal_step_time_s": config.nominal_step_time_s,
        "step_time_per_m_height_s": config.step_time_per_m_height_s,
        "step_over_time_s": config.step_over_time_s, "cost_step": config.cost_step,
        "cost_distance_per_m": config.cost_distance_per_m,
        "cost_yaw_per_rad": config.cost_yaw_per_rad,
        "cost_width_per_m": config.cost_width_per_m,
        "cost_backward_per_m": config.cost_backward_per_m,
        "cost_height_per_m": config.cost_height_per_m,
        "cost_step_over": config.cost_step_over,
        "nominal_step_length_m": config.nominal_step_length_m,
        "cost_long_step_per_m": config.cost_long_step_per_m,
    }
    return np.array([values[n] for n in P_NAMES], dtype=float)


def kernel_foot_lines(radius_m: float) -> np.ndarray:
    """R_A*'s foot: two capsule axes along the sole outline (sole frame), side by side."""
    x0 = float(lp.FOOT_OUTLINE_M[:, 0].min()) + radius_m
    x1 = float(lp.FOOT_OUTLINE_M[:, 0].max()) - radius_m
    yh = 0.5 * lp.FOOT_WIDTH_M - radius_m
    z = radius_m + 0.005  # just above the sole: the floor is not an obstacle
    return np.array([[[x0, -yh, z], [x1, -yh, z]], [[x0, yh, z], [x1, yh, z]]], dtype=float)
