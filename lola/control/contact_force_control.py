"""Contact force control: LOLA's stabilizer (paper 3.2; Buschmann et al. 2011).

Two stages run every local-control cycle (1 kHz):

1. Inclination control: the upper body's inclination error (roll, pitch from the IMU,
   against the upright desired orientation) gives a desired stabilizing moment
   ``dT = -Kp * phi - Kd * phidot`` about the ideal CoP (world-aligned axes, N m).
   The ideal contact wrench (total weight at the ideal CoP) plus ``dT`` is distributed to
   the feet: normal forces by the load share that places the CoP at its reference, the
   moment component about the line between the feet by a normal-force difference, the
   rest as local foot torques shared by load.
2. Hybrid position/force control: the desired foot poses are modified so the measured
   foot wrenches track the desired ones. Each foot's roll/pitch is rotated at a rate
   proportional to its torque error (a foot rotated by +theta into the ground produces
   about -k_rot * theta, so ``dtheta/dt = -K_rot * (tau_d - tau_m)`` converges); in double
   support the feet's heights are moved in opposite directions to track the desired
   normal-force difference. Every modification leaks back to zero with a time constant,
   and a swinging foot's modification only leaks.

Frames: foot wrenches are about the sole origin in the sole frame (as the foot sensors
give them); modifications are expressed in the world frame's axes (roll about x_W,
pitch about y_W, height along z_W) and added to the desired sole pose.
"""


from dataclasses import dataclass, field
import math

import numpy as np
from numba import njit

from lola.robot.parameters import FOOT_OUTLINE_M
from lola.rotations import rotation_vector_to_matrix, rotation_vector_to_matrix_kernel

SIDES = ("right", "left")


@dataclass
class ContactForceControlConfig:
    """Gains and limits of the stabilizer.

    enabled: off gives zero modifications (pure position control).
    inclination_kp_Nm_per_rad, inclination_kd_Nms_per_rad: PD of the inclination controller.
    max_moment_Nm: saturation of the stabilizing moment.
    torque_gain_rad_per_Nms: rotation rate per N m of foot torque error.
    force_gain_m_per_Ns: height rate per N of normal-force-difference error.
    leak_time_constant_s: modifications decay to zero with this time constant.
    max_rotation_rad, max_height_m: saturation of the modifications (a swinging foot's
    landing offset is bounded by ``max_landing_rotation_rad`` instead, and leaks out in
    stance from above ``max_height_m``).
    contact_threshold_N: a foot with less normal force is not treated as in contact.
    cop_margin_m: desired foot torques are limited so that the CoP stays this far inside
    the sole (anti-windup of the torque control at the foot's edge).
    landing_compensation (off by default; measured: with it, walking in place survives a
    21 N s push without adaptation less often than without it): while a foot swings, rotate its target about the stance foot by
    the negative inclination error (weighted by ``swing_weight``), so it lands flat and
    where planned on the real, tilted robot; the offset then leaks out in stance, which
    brings the upper body back upright (our addition; the paper adapts the final foot
    orientation in the trajectory adaptation, Wittmann et al. 2015b).
    landing_compensation_axes: weights of the roll (about x) and pitch (about y) parts;
    measured: the roll part makes the lateral motion diverge after a push, so it is off.
    max_landing_rotation_rad: saturation of that rotation. landing_time_constant_s: its
    first-order filter.
    """

    enabled: bool = True
    inclination_kp_Nm_per_rad: float = 1500.0
    inclination_kd_Nms_per_rad: float = 150.0
    max_moment_Nm: float = 150.0
    torque_gain_rad_per_Nms: float = 0.01
    force_gain_m_per_Ns: float = 2.0e-5
    leak_time_constant_s: float = 0.5
    max_rotation_rad: float = 0.15
    max_height_m: float = 0.03
    contact_threshold_N: float = 30.0
    cop_margin_m: float = 0.02
    landing_compensation: bool = False
    landing_compensation_axes: list[float] = field(default_factory=lambda: [0.0, 1.0])
    max_landing_rotation_rad: float = 0.35
    landing_time_constant_s: float = 0.02


@dataclass
class ContactForceControlState:
    """Per-foot modifications: rotation (roll, pitch about the W axes, rad) and position
    offset (W, m; z is the height of the force control, x and y come from the landing
    compensation)."""

    rotation_rad: dict
    position_m: dict

    @staticmethod
    def zero() -> "ContactForceControlState":
        return ContactForceControlState(
            {s: np.zeros(2) for s in SIDES}, {s: np.zeros(3) for s in SIDES})

    @property
    def height_m(self) -> dict:
        return {s: float(self.position_m[s][2]) for s in SIDES}

    def to_vector(self) -> np.ndarray:
        """[rot_right (2), pos_right (3), rot_left (2), pos_left (3)]."""
        return np.concatenate([self.rotation_rad["right"], self.position_m["right"],
                               self.rotation_rad["left"], self.position_m["left"]])

    @staticmethod
    def from_vector(x: np.ndarray) -> "ContactForceControlState":
        x = np.asarray(x, dtype=float)
        return ContactForceControlState(
            {"right": x[0:2].copy(), "left": x[5:7].copy()},
            {"right": x[2:5].copy(), "left": x[7:10].copy()})


STATE_SIZE = 10


def desired_foot_wrenches(
    p_WCoP_ref: np.ndarray,
    p_WS: dict,
    in_contact: dict,
    total_normal_force_N: float,
    moment_W_Nm: np.ndarray,
) -> tuple[dict, dict]:
    """Distribute the ideal contact force plus a stabilizing moment to the feet.

    p_WCoP_ref: CoP reference (3,). p_WS: sole origins {side: (3,)}. in_contact: planned
    contact {side: bool}. total_normal_force_N: weight to carry. moment_W_Nm: stabilizing
    moment (x, y used) about the CoP reference.
    Returns (normal force {side: N}, torque about the sole origin {side: (2,) x,y in W axes}).
    """
    feet = [s for s in SIDES if in_contact[s]]
    forces = {s: 0.0 for s in SIDES}
    torques = {s: np.zeros(2) for s in SIDES}
    if not feet:
        return forces, torques
    m = np.asarray(moment_W_Nm[:2], dtype=float)
    if len(feet) == 1:
        s = feet[0]
        forces[s] = total_normal_force_N
        r = p_WCoP_ref[:2] - p_WS[s][:2]
        # Ideal torque of the weight at the CoP reference about the sole origin.
        torques[s] = np.array([r[1], -r[0]]) * total_normal_force_N + m
        return forces, torques
    pr, pl = p_WS["right"][:2], p_WS["left"][:2]
    d = pl - pr
    dist = float(np.linalg.norm(d))
    if dist < 1e-6:
        share_left = 0.5
        u = np.zeros(2)
    else:
        share_left = float(np.clip(np.dot(p_WCoP_ref[:2] - pr, d) / dist**2, 0.0, 1.0))
        u = np.array([d[1], -d[0]]) / dist  # (d x z)/|d|: moment axis of a force difference
    # Moment about the line between the feet -> normal-force difference (left minus right).
    m_u = float(np.dot(m, u))
    delta_f = 2.0 * m_u / dist if dist > 1e-6 else 0.0
    f_left = share_left * total_normal_force_N + 0.5 * delta_f
    f_right = (1.0 - share_left) * total_normal_force_N - 0.5 * delta_f
    f_left = float(np.clip(f_left, 0.0, total_normal_force_N))
    f_right = float(np.clip(f_right, 0.0, total_normal_force_N))
    forces["left"], forces["right"] = f_left, f_right
    m_rest = m - m_u * u
    torques["left"] = share_left * m_rest
    torques["right"] = (1.0 - share_left) * m_rest
    return forces, torques


def inclination_moment(
    inclination_rad: np.ndarray, inclination_rate_rad_per_s: np.ndarray,
    config: ContactForceControlConfig,
) -> np.ndarray:
    """The stabilizing moment (x, y; N m) from the upper body's roll/pitch error and rate."""
    m = -(config.inclination_kp_Nm_per_rad * np.asarray(inclination_rad[:2])
          + config.inclination_kd_Nms_per_rad * np.asarray(inclination_rate_rad_per_s[:2]))
    norm = float(np.linalg.norm(m))
    if norm > config.max_moment_Nm:
        m *= config.max_moment_Nm / norm
    return m


def _achievable_torque(fz_N: float, margin_m: float) -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper) torque (x, y) about the sole origin (N m) with the CoP inside the
    foot outline shrunk by margin_m, at normal force fz_N."""
    f = max(float(fz_N), 0.0)
    x_lo, y_lo = FOOT_OUTLINE_M.min(axis=0) + margin_m
    x_hi, y_hi = FOOT_OUTLINE_M.max(axis=0) - margin_m
    # tau_x = y_cop * f, tau_y = -x_cop * f
    return np.array([y_lo * f, -x_hi * f]), np.array([y_hi * f, -x_lo * f])


def stance_pivot_W(p_WS, R_WS, wrench_S, contact_threshold_N: float) -> np.ndarray:
    """The point the tilted robot pivots about: the stance foot's measured CoP (from its
    sensor wrench [tau; f] about the sole origin, clipped to the sole outline), on the
    desired sole pose; the sole origin when the foot carries less than the threshold or
    the wrench is not finite. A robot leaning on its toe pivots about the toe, not the
    sole origin: rotating about the origin would land the swing foot too high."""
    p = np.asarray(p_WS, dtype=float).reshape(3)
    w = np.asarray(wrench_S, dtype=float).reshape(6)
    if not np.all(np.isfinite(w)) or w[5] <= contact_threshold_N:
        return p.copy()
    lo, hi = FOOT_OUTLINE_M.min(axis=0), FOOT_OUTLINE_M.max(axis=0)
    cop_S = np.array([np.clip(-w[1] / w[5], lo[0], hi[0]),
                      np.clip(w[0] / w[5], lo[1], hi[1]), 0.0])
    return p + np.asarray(R_WS, dtype=float).reshape(3, 3) @ cop_S


def update_contact_force_control(
    state: ContactForceControlState,
    config: ContactForceControlConfig,
    dt_s: float,
    *,
    p_WCoP_ref: np.ndarray,
    p_WS: dict,
    R_WS: dict,
    planned_contact: dict,
    measured_wrench_S: dict,
    inclination_rad: np.ndarray,
    inclination_rate_rad_per_s: np.ndarray,
    total_normal_force_N: float,
    swing_weight: dict | None = None,
) -> tuple[ContactForceControlState, dict]:
    """One stabilizer cycle. Returns the new state and diagnostics.

    measured_wrench_S: {side: (6,) [tau; f] about the sole origin in the sole frame}.
    R_WS: desired sole orientations (to express the measured wrenches in W axes).
    swing_weight: {side: 0..1} weight of the landing compensation of a swinging foot
    (its target rotates about the stance foot's measured CoP, :func:`stance_pivot_W`).
    """
    if not config.enabled:
        return ContactForceControlState.zero(), {}
    if not (np.all(np.isfinite(inclination_rad)) and np.all(np.isfinite(
            inclination_rate_rad_per_s))):
        inclination_rad = np.zeros(2)
        inclination_rate_rad_per_s = np.zeros(2)
    incl = np.asarray(inclination_rad[:2], dtype=float)
    moment = inclination_moment(incl, inclination_rate_rad_per_s, config)
    f_d, tau_d = desired_foot_wrenches(
        p_WCoP_ref, p_WS, planned_contact, total_normal_force_N, moment)
    measured = {}
    for s in SIDES:
        w = np.asarray(measured_wrench_S[s], dtype=float)
        if not np.all(np.isfinite(w)):
            w = np.zeros(6)
        R = np.asarray(R_WS[s])
        measured[s] = (R @ w[:3], R @ w[3:])
    contact = {s: planned_contact[s] and measured[s][1][2] > config.contact_threshold_N
               for s in SIDES}
    leak = dt_s / config.leak_time_constant_s
    rot = {}
    pos = {}
    z_limit = {}
    for s in SIDES:
        r = state.rotation_rad[s] * (1.0 - leak)
        p = state.position_m[s] * (1.0 - leak)
        other = "left" if s == "right" else "right"
        if not planned_contact[s] and config.landing_compensation and planned_contact[other]:
            # Swing: land flat and where planned on the tilted robot.
            w = 1.0 if swing_weight is None else float(swing_weight.get(s, 1.0))
            theta = -w * np.clip(incl, -config.max_landing_rotation_rad,
                                 config.max_landing_rotation_rad)
            axes = np.asarray(config.landing_compensation_axes, dtype=float)
            theta = theta * axes
            # The real robot is the commanded one moved rigidly so that the commanded
            # stance foot (rotated by its modification r about its sole origin) meets the
            # real one, tilted by alpha = phi + r about its pivot. The target undoes both.
            r_st = w * axes * state.rotation_rad[other]
            p_plan = np.asarray(p_WS[s], dtype=float)
            p_so = np.asarray(p_WS[other], dtype=float)
            pivot = stance_pivot_W(p_so, R_WS[other], measured_wrench_S[other],
                                   config.contact_threshold_N)
            alpha = r_st - theta
            q1 = pivot + rotation_vector_to_matrix([-alpha[0], -alpha[1], 0.0]) @ (
                p_plan - pivot)
            p_cmd = p_so + rotation_vector_to_matrix([r_st[0], r_st[1], 0.0]) @ (q1 - p_so)
            p_target = p_cmd - p_plan
            a = min(1.0, dt_s / config.landing_time_constant_s)
            r = state.rotation_rad[s] + a * (theta - state.rotation_rad[s])
            p = state.position_m[s] + a * (p_target - state.position_m[s])
            limit = config.max_landing_rotation_rad
            z_limit[s] = math.inf  # bounded by the rotation's saturation
        else:
            # A landing offset above the height limit leaks out, it is not cut off.
            z_limit[s] = max(config.max_height_m, abs(float(p[2])))
            if contact[s]:
                # Anti-windup: ask only for torques the foot can produce with its CoP a
                # margin inside the sole, at the measured normal force.
                fz = measured[s][1][2]
                tau_lim = _achievable_torque(fz, config.cop_margin_m)
                tau_c = np.clip(tau_d[s], tau_lim[0], tau_lim[1])
                err = tau_c - measured[s][0][:2]
                r = r - config.torque_gain_rad_per_Nms * err * dt_s
            limit = max(config.max_rotation_rad, config.max_landing_rotation_rad
                        if config.landing_compensation else 0.0)
        rot[s] = np.clip(r, -limit, limit)
        pos[s] = p
    if contact["right"] and contact["left"]:
        err = (f_d["left"] - f_d["right"]) - (measured["left"][1][2] - measured["right"][1][2])
        dz = config.force_gain_m_per_Ns * err * dt_s
        pos["left"][2] -= 0.5 * dz
        pos["right"][2] += 0.5 * dz
    for s in SIDES:
        pos[s][2] = float(np.clip(pos[s][2], -z_limit[s], z_limit[s]))
    diagnostics = {"moment_Nm": moment, "desired_force_N": f_d, "desired_torque_Nm": tau_d,
                   "contact": contact}
    return ContactForceControlState(rot, pos), diagnostics


def foot_offsets(state: ContactForceControlState) -> dict:
    """The modifications as IK foot offsets: {side: (dp_W (3,), drpy_W (3,))}."""
    return {s: (np.asarray(state.position_m[s], dtype=float).copy(),
                np.array([state.rotation_rad[s][0], state.rotation_rad[s][1], 0.0]))
            for s in SIDES}


# --- the same cycle as one numba kernel (used by local control) -------------------------

_X_LO, _Y_LO = (float(v) for v in FOOT_OUTLINE_M.min(axis=0))
_X_HI, _Y_HI = (float(v) for v in FOOT_OUTLINE_M.max(axis=0))


def config_vector(config: ContactForceControlConfig) -> np.ndarray:
    """The config's numbers for :func:`update_vector` (and the foot outline's bounds)."""
    axes = np.asarray(config.landing_compensation_axes, dtype=float).reshape(2)
    return np.array([
        float(config.enabled), config.inclination_kp_Nm_per_rad,
        config.inclination_kd_Nms_per_rad, config.max_moment_Nm,
        config.torque_gain_rad_per_Nms, config.force_gain_m_per_Ns,
        config.leak_time_constant_s, config.max_rotation_rad, config.max_height_m,
        config.contact_threshold_N, config.cop_margin_m, float(config.landing_compensation),
        axes[0], axes[1], config.max_landing_rotation_rad, config.landing_time_constant_s,
        _X_LO, _Y_LO, _X_HI, _Y_HI], dtype=float)


@njit(cache=True, nogil=True)
def _desired_wrenches(moment, planned, p_cop, p_S, total_fz, f_d, tau_d):
    """Desired normal forces f_d (2,) and torques tau_d (2, 2) of the planned feet for the
    total normal force, the reference CoP p_cop and the inclination moment, in place."""
    n_feet = int(planned[0]) + int(planned[1])
    if n_feet == 1:
        k = 0 if planned[0] else 1
        f_d[k] = total_fz
        r0, r1 = p_cop[0] - p_S[k, 0], p_cop[1] - p_S[k, 1]
        tau_d[k, 0] = r1 * total_fz + moment[0]
        tau_d[k, 1] = -r0 * total_fz + moment[1]
    elif n_feet == 2:
        d0, d1 = p_S[1, 0] - p_S[0, 0], p_S[1, 1] - p_S[0, 1]
        dist = math.sqrt(d0 * d0 + d1 * d1)
        if dist < 1e-6:
            share = 0.5
            u0 = u1 = 0.0
        else:
            share = ((p_cop[0] - p_S[0, 0]) * d0 + (p_cop[1] - p_S[0, 1]) * d1) / dist ** 2
            share = min(max(share, 0.0), 1.0)
            u0, u1 = d1 / dist, -d0 / dist
        m_u = moment[0] * u0 + moment[1] * u1
        delta_f = 2.0 * m_u / dist if dist > 1e-6 else 0.0
        f_left = share * total_fz + 0.5 * delta_f
        f_right = (1.0 - share) * total_fz - 0.5 * delta_f
        f_d[1] = min(max(f_left, 0.0), total_fz)
        f_d[0] = min(max(f_right, 0.0), total_fz)
        mr0, mr1 = moment[0] - m_u * u0, moment[1] - m_u * u1
        tau_d[1, 0], tau_d[1, 1] = share * mr0, share * mr1
        tau_d[0, 0], tau_d[0, 1] = (1.0 - share) * mr0, (1.0 - share) * mr1


@njit(cache=True, nogil=True)
def _measured_wrenches(wrench_S, R_S, planned, contact_threshold_N, contact):
    """(tau_m, f_m) (2, 3): the sensor wrenches in W axes (zero where not finite); the feet
    in contact (planned and above the threshold) into ``contact``."""
    tau_m = np.zeros((2, 3))
    f_m = np.zeros((2, 3))
    for k in range(2):
        ok = True
        for i in range(6):
            ok = ok and math.isfinite(wrench_S[k, i])
        if ok:
            for i in range(3):
                for j in range(3):
                    tau_m[k, i] += R_S[k, i, j] * wrench_S[k, j]
                    f_m[k, i] += R_S[k, i, j] * wrench_S[k, 3 + j]
        contact[k] = planned[k] and f_m[k, 2] > contact_threshold_N
    return tau_m, f_m


@njit(cache=True, nogil=True)
def update_vector(x, c, dt, p_cop, p_S, R_S, planned, wrench_S, incl_in, rate_in, total_fz,
                  swing_w):
    """:func:`update_contact_force_control` on vectors: x the state
    (:meth:`ContactForceControlState.to_vector`), c :func:`config_vector`, p_S (2, 3) and
    R_S (2, 3, 3) the desired sole poses (right, left), planned (2,) bool, wrench_S (2, 6)
    the sensor wrenches, swing_w (2,). Returns (new state (10,), moment (2,), desired
    normal forces (2,), desired torques (2, 2), contact (2,) bool)."""
    moment = np.zeros(2)
    f_d = np.zeros(2)
    tau_d = np.zeros((2, 2))
    contact = np.zeros(2, dtype=np.bool_)
    if c[0] == 0.0:
        return np.zeros(10), moment, f_d, tau_d, contact
    incl = np.zeros(2)
    rate = np.zeros(2)
    if (math.isfinite(incl_in[0]) and math.isfinite(incl_in[1])
            and math.isfinite(rate_in[0]) and math.isfinite(rate_in[1])):
        incl[0], incl[1] = incl_in[0], incl_in[1]
        rate[0], rate[1] = rate_in[0], rate_in[1]
    # Inclination moment.
    for i in range(2):
        moment[i] = -(c[1] * incl[i] + c[2] * rate[i])
    norm = math.sqrt(moment[0] ** 2 + moment[1] ** 2)
    if norm > c[3]:
        moment *= c[3] / norm
    _desired_wrenches(moment, planned, p_cop, p_S, total_fz, f_d, tau_d)
    tau_m, f_m = _measured_wrenches(wrench_S, R_S, planned, c[9], contact)
    leak = dt / c[6]
    out = np.empty(10)
    z_limit = np.empty(2)
    landing = c[11] != 0.0
    for k in range(2):
        o = 5 * k
        other = 1 - k
        r = np.empty(2)
        p = np.empty(3)
        for i in range(2):
            r[i] = x[o + i] * (1.0 - leak)
        for i in range(3):
            p[i] = x[o + 2 + i] * (1.0 - leak)
        if (not planned[k]) and landing and planned[other]:
            w = swing_w[k]
            th0 = -w * min(max(incl[0], -c[14]), c[14]) * c[12]
            th1 = -w * min(max(incl[1], -c[14]), c[14]) * c[13]
            # pivot: the stance foot's measured CoP (stance_pivot_W)
            cop0 = 0.0
            cop1 = 0.0
            fzo = wrench_S[other, 5]
            ok = fzo > c[9]
            for i in range(6):
                ok = ok and math.isfinite(wrench_S[other, i])
            if ok:
                cop0 = min(max(-wrench_S[other, 1] / fzo, c[16]), c[18])
                cop1 = min(max(wrench_S[other, 0] / fzo, c[17]), c[19])
            # undo the stance foot's tilt alpha = phi + r about its pivot, then redo its
            # commanded rotation r about its sole origin (see the reference)
            oo = 5 * other
            rs0 = w * c[12] * x[oo]
            rs1 = w * c[13] * x[oo + 1]
            Ra = rotation_vector_to_matrix_kernel(np.array([-(rs0 - th0), -(rs1 - th1), 0.0]))
            Rr = rotation_vector_to_matrix_kernel(np.array([rs0, rs1, 0.0]))
            piv = np.empty(3)
            rel = np.empty(3)
            for i in range(3):
                piv[i] = p_S[other, i] + R_S[other, i, 0] * cop0 + R_S[other, i, 1] * cop1
                rel[i] = p_S[k, i] - piv[i]
            q1 = np.empty(3)
            for i in range(3):
                q1[i] = piv[i] + Ra[i, 0] * rel[0] + Ra[i, 1] * rel[1] + Ra[i, 2] * rel[2]
            for i in range(3):
                rel[i] = q1[i] - p_S[other, i]
            a = min(1.0, dt / c[15])
            for i in range(3):
                pt = (p_S[other, i] + Rr[i, 0] * rel[0] + Rr[i, 1] * rel[1]
                      + Rr[i, 2] * rel[2] - p_S[k, i])
                p[i] = x[o + 2 + i] + a * (pt - x[o + 2 + i])
            r[0] = x[o] + a * (th0 - x[o])
            r[1] = x[o + 1] + a * (th1 - x[o + 1])
            limit = c[14]
            z_limit[k] = math.inf
        else:
            z_limit[k] = max(c[8], abs(p[2]))
            if contact[k]:
                fz = f_m[k, 2]
                f = max(fz, 0.0)
                margin = c[10]
                lo0, hi0 = (c[17] + margin) * f, (c[19] - margin) * f
                lo1, hi1 = -(c[18] - margin) * f, -(c[16] + margin) * f
                tc0 = min(max(tau_d[k, 0], lo0), hi0)
                tc1 = min(max(tau_d[k, 1], lo1), hi1)
                r[0] -= c[4] * (tc0 - tau_m[k, 0]) * dt
                r[1] -= c[4] * (tc1 - tau_m[k, 1]) * dt
            limit = max(c[7], c[14] if landing else 0.0)
        for i in range(2):
            out[o + i] = min(max(r[i], -limit), limit)
        for i in range(3):
            out[o + 2 + i] = p[i]
    if contact[0] and contact[1]:
        err = (f_d[1] - f_d[0]) - (f_m[1, 2] - f_m[0, 2])
        dz = c[5] * err * dt
        out[9] -= 0.5 * dz
        out[4] += 0.5 * dz
    out[4] = min(max(out[4], -z_limit[0]), z_limit[0])
    out[9] = min(max(out[9], -z_limit[1]), z_limit[1])
    return out, moment, f_d, tau_d, contact
