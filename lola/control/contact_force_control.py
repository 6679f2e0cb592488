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


from dataclasses import dataclass

import numpy as np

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
    max_rotation_rad, max_height_m: saturation of the modifications.
    contact_threshold_N: a foot with less normal force is not treated as in contact.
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


@dataclass
class ContactForceControlState:
    """Per-foot modifications: rotation (roll, pitch) in rad and height in m."""

    rotation_rad: dict
    height_m: dict

    @staticmethod
    def zero() -> "ContactForceControlState":
        return ContactForceControlState(
            {s: np.zeros(2) for s in SIDES}, {s: 0.0 for s in SIDES})

    def to_vector(self) -> np.ndarray:
        return np.array([*self.rotation_rad["right"], self.height_m["right"],
                         *self.rotation_rad["left"], self.height_m["left"]])

    @staticmethod
    def from_vector(x: np.ndarray) -> "ContactForceControlState":
        return ContactForceControlState(
            {"right": np.array(x[0:2]), "left": np.array(x[3:5])},
            {"right": float(x[2]), "left": float(x[5])})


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
) -> tuple[ContactForceControlState, dict]:
    """One stabilizer cycle. Returns the new state and diagnostics.

    measured_wrench_S: {side: (6,) [tau; f] about the sole origin in the sole frame}.
    R_WS: desired sole orientations (to express the measured wrenches in W axes).
    """
    if not config.enabled:
        return ContactForceControlState.zero(), {}
    if not (np.all(np.isfinite(inclination_rad)) and np.all(np.isfinite(
            inclination_rate_rad_per_s))):
        inclination_rad = np.zeros(2)
        inclination_rate_rad_per_s = np.zeros(2)
    moment = inclination_moment(inclination_rad, inclination_rate_rad_per_s, config)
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
    height = {}
    for s in SIDES:
        r = state.rotation_rad[s] * (1.0 - leak)
        if contact[s]:
            err = tau_d[s] - measured[s][0][:2]
            r = r - config.torque_gain_rad_per_Nms * err * dt_s
        rot[s] = np.clip(r, -config.max_rotation_rad, config.max_rotation_rad)
        height[s] = state.height_m[s] * (1.0 - leak)
    if contact["right"] and contact["left"]:
        err = (f_d["left"] - f_d["right"]) - (measured["left"][1][2] - measured["right"][1][2])
        dz = config.force_gain_m_per_Ns * err * dt_s
        height["left"] -= 0.5 * dz
        height["right"] += 0.5 * dz
    for s in SIDES:
        height[s] = float(np.clip(height[s], -config.max_height_m, config.max_height_m))
    diagnostics = {"moment_Nm": moment, "desired_force_N": f_d, "desired_torque_Nm": tau_d,
                   "contact": contact}
    return ContactForceControlState(rot, height), diagnostics


def foot_offsets(state: ContactForceControlState) -> dict:
    """The modifications as IK foot offsets: {side: (dp_W (3,), drpy_W (3,))}."""
    return {s: (np.array([0.0, 0.0, state.height_m[s]]),
                np.array([state.rotation_rad[s][0], state.rotation_rad[s][1], 0.0]))
            for s in SIDES}
