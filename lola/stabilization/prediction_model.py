r"""Dynamic prediction models of the trajectory adaptation (paper 5.1, Fig. 5; 6.3.2).

Model
-----
Three point masses (upper body ``m_b``, one per foot ``m_f``; the masses of
:class:`lola.planning.three_mass.ThreeMassModel`) move on their ideal trajectories
``T r_i(t)`` in the planning frame T, which rotates with the robot's upper body. Frame T
(see :class:`PredictionTrajectories`): origin on the ground under the stance foot's mid
sole, x along the upper body's heading, z up. The foot contacts are one point per foot at
the middle of the sole (``T c_f(t)``, rigidly attached to the foot), with a unilateral
linear spring-damper acting along z of the inertial frame I.

Unactuated DoFs, planar model (one per direction, x sagittal with coordinate ``h = x``, y
frontal with ``h = y``; translation along h neglected): ``q = [z, φ]``. ``φ`` is the
inclination, positive when the upper body tilts toward +h (so ``φ_x`` = pitch forward,
``φ_y`` = roll toward +y, i.e. minus the roll angle about x). A point ``r = (a, b)``
(horizontal, vertical) of T is in I at

    p = R(φ) r + z e_z,    R(φ) = [[c, s], [-s, c]],  c = cos φ, s = sin φ,

so ``p = (u_h, u_z + z)`` with ``u = R r = (c a + s b, -s a + c b)``. With
``R' = dR/dφ`` (``R'' = -R``, ``R'^T R = [[0, -1], [1, 0]]``) and ``w = R' r = (u_z, -u_h)``
(``|w| = |r|``):

    ṗ = R ṙ + φ̇ w + ż e_z
    p̈ = R r̈ + 2 φ̇ R' ṙ + φ̈ w − φ̇² u + z̈ e_z .

Projecting Newton's law of every mass on the DoFs (d'Alembert / Kane: the Jacobian of
``p`` is ``[e_z, w]``) gives eq. (1), ``M_p q̈ + h_p = λ_p + T_s``, with

    M_p = [[Σ m_i,          −Σ m_i u_h,i ],
           [−Σ m_i u_h,i,    Σ m_i |r_i|²]]
    h_z = Σ m_i (−s ä_i + c b̈_i − 2 φ̇ (c ȧ_i + s ḃ_i) + φ̇² (s a_i − c b_i) + g)
    h_φ = Σ m_i (b_i ä_i − a_i b̈_i + 2 φ̇ (a_i ȧ_i + b_i ḃ_i) − g u_h,i)
    λ_p = [Σ F_f, −Σ F_f u_h(c_f)]           (vertical contact forces F_f at c_f)
    T_s = [0, sat(−k_p φ − k_d φ̇, T_max min(1, Σ F_f / (M g))) + τ_d]

(``τ_d`` an optional constant disturbance torque, e.g. the observer's estimate). The
saturation limit of the contact force control's torque scales with the normal force
(the CoP can only move inside the feet), so there is no stabilising torque without
ground contact (otherwise a prediction that leaves the ground would look stable). The
contact force of foot f, with penetration ``δ = g_f − p_z(c_f)`` below its ground height
``g_f`` and ``δ̇ = −ṗ_z(c_f)``, is ``F_f = max(0, k_c δ + d_c δ̇)`` if ``δ > 0``, else 0
(``bilateral=True`` drops both conditions; for tests). Every contact is a separate spring
per foot; ``k_c``, ``d_c`` per foot (:func:`default_sole_contact`).

Spatial model (6.3.2, eq. 13): ``q_s = [z, φ_x, φ_y]`` with
``R = R_y(φ_x) R_x(−φ_y)`` (reduces to the planar rotations when the other angle is 0),
``p = R r + z e_z``, Jacobian ``J = [e_z, R_1 r, R_2 r]`` (``R_k = ∂R/∂φ_k``), and

    M_s = Σ m_i J_iᵀ J_i,
    h_s = Σ m_i J_iᵀ (R r̈_i + 2 Σ_k φ̇_k R_k ṙ_i + Σ_kl φ̇_k φ̇_l R_kl r_i + g e_z),
    λ_s = Σ_f J(c_f)ᵀ F_f e_z,    T_s = [0, T_s,x, T_s,y].

Swing-foot modification (eq. 2, :mod:`lola.stabilization.quintic`): the horizontal
offset (x, y in T) of each foot is a quintic that is linear in the modified foot's target
``ΔL``; both the foot mass and its contact point move with it. With the controller's
landing compensation (a swinging foot's target turned by the inclination about the stance
foot, so that it lands flat and where planned on the tilted robot) the foot's points are
turned by −θ(t) about the stance contact (:func:`landing_compensation_angles`: θ follows
the inclination extrapolated with its rate, then leaks after touch-down, and a foot that
landed just before a new plan keeps it), and the contact point's offset turns with it
(:func:`contact_rotation`), so a lengthened step lands on the model's ground instead of
below it.

Integration: fixed-step RK4 (default) or semi-implicit Euler in numba. The ideal
trajectories are first resampled at the half steps of the horizon (one pass), so every
simulation of the Newton iterations only does arithmetic.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import functools
import logging
import math

import numpy as np
from numba import njit

from lola.planning.three_mass import GRAVITY_M_PER_S2, ThreeMassModel
from lola.robot import parameters as lp
from lola.stabilization.quintic import quintic_coefficients, quintic_evaluate

logger = logging.getLogger(__name__)

__all__ = [
    "FOOT_INDEX",
    "FootOffsets",
    "PredictionModelConfig",
    "PredictionProblem",
    "PredictionTrajectories",
    "StepChoice",
    "build_prediction_trajectories",
    "default_sole_contact",
    "synthetic_stepping_trajectories",
]

#: Foot order of every (2, ...) array: 0 right, 1 left (lola.planning.types.SIDES).
FOOT_INDEX = {"right": 0, "left": 1}
#: Point order in the resampled trajectories: upper-body mass, foot masses, contact points.
_NPTS = 5
#: Distance [m] of the mid sole in front of the sole origin (contact point of the model).
MID_SOLE_OFFSET_M = 0.5 * lp.FOOT_LENGTH_M - lp.ANKLE_FROM_HEEL_M

_INTEGRATORS = {"rk4": 0, "semi_implicit_euler": 1}


@functools.lru_cache(maxsize=1)
def default_sole_contact() -> tuple[float, float]:
    """(k_c [N/m], d_c [N s/m]) per foot: identified values from
    ``lola.robot.model.sole_contact_parameters`` when available, else the estimate in ``lola.robot.parameters``.
    Read once per process (``default_sole_contact.cache_clear()`` to re-read)."""
    try:
        from lola.robot.model import sole_contact_parameters

        sc = sole_contact_parameters()
        return float(sc.stiffness_N_per_m), float(sc.damping_Ns_per_m)
    except Exception as err:  # pydrake missing or the model module broken: log and fall back
        logger.warning("sole contact parameters unavailable (%s); using the estimate", err)
        return lp.SOLE_STIFFNESS_N_PER_M_ESTIMATE, lp.SOLE_DAMPING_NS_PER_M_ESTIMATE


@dataclass(frozen=True)
class PredictionModelConfig:
    """Parameters of the prediction models (planar x, planar y, spatial).

    sole_stiffness_N_per_m, sole_damping_Ns_per_m: k_c, d_c per foot (None: from
    :func:`default_sole_contact`). stabilizer_kp_Nm_per_rad, stabilizer_kd_Nms_per_rad,
    stabilizer_max_torque_Nm: the saturated PD T_s modelling contact force control, per
    direction (x, y). dt_s: integration step [s] (RK4 at 5 ms gives the same optimal ΔL as
    at 1 ms within about 1 mm on the synthetic walking cases, at a fifth of the cost; the
    contact mode, about 90-130 rad/s with k_c = 5e5 N/m, stays well inside RK4's
    stability limit 2.8 / dt). integrator: "rk4" or
    "semi_implicit_euler". gravity_m_per_s2: g. bilateral_contacts: contacts pull as well
    as push and act without penetration (tests only).
    landing_compensation: weights (x, y) of the contact force control's landing
    compensation (:class:`lola.control.contact_force_control.ContactForceControlConfig`;
    0 = off): a swinging foot's target is rotated about the stance foot by the negative
    inclination so that it lands flat and where planned on the tilted robot; the model
    rotates the swing foot's points likewise (see :func:`landing_compensation_angles`).
    landing_leak_time_constant_s: after touch-down that rotation decays with this time
    constant (the controller's leak). landing_max_rotation_rad: the controller's
    saturation of that rotation (the rotation follows the inclination extrapolated with
    its rate over the horizon, as the controller tracks the current inclination until
    touch-down).
    """

    sole_stiffness_N_per_m: float | None = None
    sole_damping_Ns_per_m: float | None = None
    stabilizer_kp_Nm_per_rad: tuple[float, float] = (2000.0, 2000.0)
    stabilizer_kd_Nms_per_rad: tuple[float, float] = (200.0, 200.0)
    stabilizer_max_torque_Nm: tuple[float, float] = (60.0, 40.0)
    dt_s: float = 0.005
    integrator: str = "rk4"
    gravity_m_per_s2: float = GRAVITY_M_PER_S2
    bilateral_contacts: bool = False
    landing_compensation: tuple[float, float] = (0.0, 0.0)
    landing_leak_time_constant_s: float = 0.5
    landing_max_rotation_rad: float = 0.35

    def __post_init__(self) -> None:
        if self.integrator not in _INTEGRATORS:
            raise ValueError(f"integrator must be one of {list(_INTEGRATORS)}, got "
                             f"{self.integrator!r}")
        if not (self.dt_s > 0.0 and math.isfinite(self.dt_s)):
            raise ValueError(f"dt_s must be positive, got {self.dt_s}")
        for name in ("stabilizer_kp_Nm_per_rad", "stabilizer_kd_Nms_per_rad",
                     "stabilizer_max_torque_Nm"):
            v = getattr(self, name)
            if len(v) != 2 or not all(math.isfinite(x) and x >= 0.0 for x in v):
                raise ValueError(f"{name} must be two finite non-negative numbers, got {v}")
        if len(self.landing_compensation) != 2 or not all(
                math.isfinite(w) and w >= 0.0 for w in self.landing_compensation):
            raise ValueError("landing_compensation must be two finite non-negative weights, "
                             f"got {self.landing_compensation}")
        if not (self.landing_leak_time_constant_s > 0.0):
            raise ValueError("landing_leak_time_constant_s must be positive")
        if not (self.landing_max_rotation_rad > 0.0):
            raise ValueError("landing_max_rotation_rad must be positive")
        for name in ("sole_stiffness_N_per_m", "sole_damping_Ns_per_m"):
            v = getattr(self, name)
            if v is not None and not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f"{name} must be finite and >= 0, got {v}")

    def contact(self) -> tuple[float, float]:
        """(k_c, d_c) per foot."""
        k, d = self.sole_stiffness_N_per_m, self.sole_damping_Ns_per_m
        if k is None or d is None:
            k0, d0 = default_sole_contact()
            k = k0 if k is None else k
            d = d0 if d is None else d
        return float(k), float(d)


# ============================================================================ trajectories
@dataclass(frozen=True)
class StepChoice:
    """Which step the adaptation modifies (the stepping decision).

    foot: 0 right / 1 left. t_liftoff_s, t_touchdown_s: the swing phase of that step [s]
    (lift-off may lie in the past). x_id_W: ideal foothold (sole origin xy in W) [m].
    stance_xy_W, stance_yaw_W: the other foot's sole origin and yaw during that step.
    swinging: the foot is in the air at the decision time. The arrays are read-only.
    """

    foot: int
    t_liftoff_s: float
    t_touchdown_s: float
    x_id_W: np.ndarray
    stance_xy_W: np.ndarray
    stance_yaw_W: float
    swinging: bool


@dataclass(frozen=True)
class FootOffsets:
    """Current modification state of both feet relative to the ideal motion, in the
    heading axes of T (x, y) [m, m/s, m/s²].

    position, velocity, acceleration: (2 feet, 2 directions) at the decision time.
    target: (2, 2) the committed final offset of each foot. t_end_s: (2,) when each
    foot's committed blend ends (touch-down); a foot whose blend ended holds ``position``.
    """

    position: np.ndarray = field(default_factory=lambda: np.zeros((2, 2)))
    velocity: np.ndarray = field(default_factory=lambda: np.zeros((2, 2)))
    acceleration: np.ndarray = field(default_factory=lambda: np.zeros((2, 2)))
    target: np.ndarray = field(default_factory=lambda: np.zeros((2, 2)))
    t_end_s: np.ndarray = field(default_factory=lambda: np.full(2, -np.inf))


@dataclass(frozen=True, eq=False)
class PredictionTrajectories:
    """Ideal trajectories of the prediction model's points in frame T on a uniform grid.

    t_s: (n,) times [s], uniform spacing dt_s. r_T, v_T, a_T: (5, n, 3) positions [m],
    velocities, accelerations of the points [upper-body mass, right foot mass, left foot
    mass, right contact (mid sole), left contact] in T. ground_z_T: (2, n) ground height [m]
    under each foot's contact (its current or next foothold). in_contact: (2, n) planned
    contact. p_WS: (2, n, 2) sole origins in W [m]; yaw_WS: (2, n) foot yaws [rad].
    m_body_kg, m_foot_kg: the point masses. origin_W (3,), yaw_W: pose of T in W (T is W
    translated to origin_W and rotated by yaw_W about z). prior_touchdown_s: (2,) when each
    foot last touched down before the data (−inf: unknown), so that a foot that landed
    just before a new plan keeps its landing compensation
    (:func:`landing_compensation_angles`) instead of losing it at the plan change.
    """

    t_s: np.ndarray
    r_T: np.ndarray
    v_T: np.ndarray
    a_T: np.ndarray
    ground_z_T: np.ndarray
    in_contact: np.ndarray
    p_WS: np.ndarray
    yaw_WS: np.ndarray
    m_body_kg: float
    m_foot_kg: float
    origin_W: np.ndarray
    yaw_W: float
    prior_touchdown_s: tuple[float, float] = (-math.inf, -math.inf)

    def __post_init__(self) -> None:
        n = self.t_s.shape[0]
        if n < 3:
            raise ValueError(f"PredictionTrajectories: need at least 3 samples, got {n}")
        dt = np.diff(self.t_s)
        if not np.all(dt > 0) or np.ptp(dt) > 1e-6 * max(1.0, float(np.max(np.abs(dt)))) \
                + 1e-9:
            raise ValueError("PredictionTrajectories: t_s must be uniform and increasing")
        for name, shape in (("r_T", (_NPTS, n, 3)), ("v_T", (_NPTS, n, 3)),
                            ("a_T", (_NPTS, n, 3)), ("ground_z_T", (2, n)),
                            ("in_contact", (2, n)), ("p_WS", (2, n, 2)), ("yaw_WS", (2, n))):
            arr = getattr(self, name)
            if arr.shape != shape:
                raise ValueError(f"PredictionTrajectories: {name} has shape {arr.shape}, "
                                 f"expected {shape}")
            if name != "in_contact" and not np.all(np.isfinite(arr)):
                raise ValueError(f"PredictionTrajectories: {name} contains NaN or inf")
        if not (self.m_body_kg > 0 and self.m_foot_kg >= 0):
            raise ValueError("PredictionTrajectories: need m_body_kg > 0, m_foot_kg >= 0")
        # swing phases per foot: (t_liftoff, t_touchdown, k_liftoff, k_touchdown)
        swings = []
        for f in range(2):
            c = self.in_contact[f].astype(bool)
            ends = []
            d = np.diff(c.astype(np.int8))
            lo_idx = np.flatnonzero(d == -1)  # last contact sample before a swing
            td_idx = np.flatnonzero(d == 1) + 1  # first contact sample after a swing
            for k_lo in lo_idx:
                later = td_idx[td_idx > k_lo]
                k_td = int(later[0]) if later.size else -1
                ends.append((int(k_lo), k_td))
            if not c[0]:  # swinging at the start: lift-off before the data
                later = td_idx
                ends.insert(0, (-1, int(later[0]) if later.size else -1))
            swings.append(tuple(ends))
        object.__setattr__(self, "_swings", tuple(swings))
        prior = tuple(float(x) for x in self.prior_touchdown_s)
        if len(prior) != 2 or any(math.isnan(x) for x in prior):
            raise ValueError(f"PredictionTrajectories: bad prior_touchdown_s {prior}")
        object.__setattr__(self, "prior_touchdown_s", prior)
        rows = []
        for f in range(2):
            if (self.in_contact[f, 0] and math.isfinite(prior[f])
                    and prior[f] <= self.t_s[0] + 1e-6):
                rows.append((f, -math.inf, prior[f]))  # landed before the data
            rows += [(f, self.t_s[0] + k_lo * (self.t_s[-1] - self.t_s[0]) / (n - 1)
                      if k_lo >= 0 else -math.inf,
                      self.t_s[0] + k_td * (self.t_s[-1] - self.t_s[0]) / (n - 1)
                      if k_td >= 0 else math.inf)
                     for k_lo, k_td in swings[f]]
        #: (m, 3) swing phases (foot, t_liftoff, t_touchdown) [s]; ±inf outside the data.
        object.__setattr__(self, "swing_table", np.array(rows, dtype=float).reshape(-1, 3))
        object.__setattr__(self, "dt_s", float((self.t_s[-1] - self.t_s[0]) / (n - 1)))
        for name in ("t_s", "r_T", "v_T", "a_T", "ground_z_T", "p_WS", "yaw_WS"):
            object.__setattr__(self, name, np.ascontiguousarray(getattr(self, name),
                                                                dtype=float))

    @property
    def n(self) -> int:
        return self.t_s.shape[0]

    @property
    def t_end_s(self) -> float:
        return float(self.t_s[-1])

    @property
    def total_mass_kg(self) -> float:
        return self.m_body_kg + 2.0 * self.m_foot_kg

    def heading_to_world(self, v_T: np.ndarray) -> np.ndarray:
        """Rotate a horizontal vector (2,) from T's heading axes to W."""
        c, s = math.cos(self.yaw_W), math.sin(self.yaw_W)
        return np.array([c * v_T[0] - s * v_T[1], s * v_T[0] + c * v_T[1]])

    def world_to_heading(self, v_W: np.ndarray) -> np.ndarray:
        """Rotate a horizontal vector (2,) from W to T's heading axes."""
        c, s = math.cos(self.yaw_W), math.sin(self.yaw_W)
        return np.array([c * v_W[0] + s * v_W[1], -s * v_W[0] + c * v_W[1]])

    def step_choice(self, t_s: float, min_time_to_touchdown_s: float = 0.05) -> StepChoice | None:
        """The stepping decision at ``t_s``: the step whose touch-down is the first one more
        than ``min_time_to_touchdown_s`` after ``t_s`` (the current swing foot, or, when the
        swing foot is on the ground or about to land, the next step). None if no such
        touch-down lies inside the data. The same decision returns the same (immutable)
        StepChoice."""
        best = None
        t0, dt = float(self.t_s[0]), self.dt_s  # sample k at t0 + k dt
        t_min = t_s + min_time_to_touchdown_s
        for f in range(2):
            for k_lo, k_td in self._swings[f]:
                if k_td < 0:
                    continue
                t_td = t0 + k_td * dt
                if t_td <= t_min:
                    continue
                if best is None or t_td < best[2]:
                    t_lo = t0 + k_lo * dt if k_lo >= 0 else -math.inf
                    best = (f, t_lo, t_td, k_td)
                break  # later swings of this foot touch down later still
        if best is None:
            return None
        f, t_lo, t_td, k_td = best
        key = (f, k_td, t_lo < t_s)
        choices = self.__dict__.setdefault("_step_choices", {})  # memo: asked at 100 Hz
        choice = choices.get(key)
        if choice is None:
            o = 1 - f
            x_id, stance = self.p_WS[f, k_td].copy(), self.p_WS[o, k_td].copy()
            x_id.setflags(write=False)
            stance.setflags(write=False)
            choice = choices[key] = StepChoice(
                foot=f, t_liftoff_s=float(t_lo), t_touchdown_s=float(t_td), x_id_W=x_id,
                stance_xy_W=stance, stance_yaw_W=float(self.yaw_WS[o, k_td]),
                swinging=bool(t_lo < t_s))
        return choice

    def sample(self, t_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Linear interpolation at ``t_s`` (clamped to the data): (r, v, a) each (5, 3) in T
        and the ground heights (2,)."""
        x = (t_s - self.t_s[0]) / self.dt_s
        k = int(min(max(math.floor(x), 0), self.n - 2))
        w = min(max(x - k, 0.0), 1.0)
        lin = lambda arr: (1.0 - w) * arr[:, k] + w * arr[:, k + 1]  # noqa: E731
        return lin(self.r_T), lin(self.v_T), lin(self.a_T), lin(self.ground_z_T)

    # --------------------------------------------------------------------- construction
    @classmethod
    def from_world_samples(
        cls,
        t_s: np.ndarray,
        p_WCoM: np.ndarray,
        p_WS: np.ndarray,
        yaw_WS: np.ndarray,
        in_contact: np.ndarray,
        masses: ThreeMassModel | None = None,
        yaw_W: float | None = None,
        origin_W: np.ndarray | None = None,
        mid_sole_offset_m: float = MID_SOLE_OFFSET_M,
        prior_touchdown_s: tuple[float, float] = (-math.inf, -math.inf),
    ) -> "PredictionTrajectories":
        """Build from world samples on a uniform grid ``t_s`` (n,).

        p_WCoM: (n, 3) whole-robot CoM. p_WS: (2, n, 3) sole origins (right, left); yaw_WS:
        (2, n); in_contact: (2, n). masses: the three-mass model (default LOLA's). The
        upper-body mass follows from the CoM: ``p_b = (M p_CoM − m_f Σ p_f) / m_b``, with
        each foot mass ``masses.foot_mass_height_m`` above its sole origin. yaw_W: heading
        of T (default the mean foot yaw at the first sample). origin_W: origin of T
        (default the mid sole of the stance foot at the first sample: the foot in contact
        longest). prior_touchdown_s: see the class. Velocities and accelerations are
        second-order finite differences.
        """
        t_s = np.asarray(t_s, dtype=float)
        n = t_s.shape[0]
        p_WCoM = np.asarray(p_WCoM, dtype=float).reshape(n, 3)
        p_WS = np.asarray(p_WS, dtype=float).reshape(2, n, 3)
        yaw_WS = np.asarray(yaw_WS, dtype=float).reshape(2, n)
        contact = np.asarray(in_contact, dtype=bool).reshape(2, n)
        for name, arr in (("t_s", t_s), ("p_WCoM", p_WCoM), ("p_WS", p_WS),
                          ("yaw_WS", yaw_WS)):
            if not np.all(np.isfinite(arr)):
                raise ValueError(f"from_world_samples: {name} contains NaN or inf")
        m = ThreeMassModel.from_robot_parameters() if masses is None else masses
        mb, mf = m.upper_body_mass_kg, m.foot_mass_kg
        if yaw_W is None:
            yaw_W = float(math.atan2(np.sin(yaw_WS[:, 0]).sum(), np.cos(yaw_WS[:, 0]).sum()))
        ux = np.stack((np.cos(yaw_WS), np.sin(yaw_WS), np.zeros_like(yaw_WS)), axis=-1)
        p_Wc = p_WS + mid_sole_offset_m * ux  # mid-sole contact points (2, n, 3)
        p_Wf = p_WS + np.array([0.0, 0.0, m.foot_mass_height_m])
        p_Wb = (m.total_mass_kg * p_WCoM - mf * (p_Wf[0] + p_Wf[1])) / mb
        if origin_W is None:
            # the foot in contact longest from the first sample on
            run = [int(np.argmin(contact[f])) if not contact[f].all() else n for f in range(2)]
            if not contact[0, 0] and not contact[1, 0]:
                run = [0, 0]
            fs = 0 if run[0] >= run[1] else 1
            origin_W = p_Wc[fs, 0].copy()
        origin_W = np.asarray(origin_W, dtype=float).reshape(3)
        c, s = math.cos(yaw_W), math.sin(yaw_W)
        R_TW = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
        pts_W = np.stack((p_Wb, p_Wf[0], p_Wf[1], p_Wc[0], p_Wc[1]))  # (5, n, 3)
        r_T = (pts_W - origin_W) @ R_TW.T
        dt = float(t_s[1] - t_s[0])
        v_T = np.gradient(r_T, dt, axis=1, edge_order=2)
        a_T = np.gradient(v_T, dt, axis=1, edge_order=2)
        # ground under each contact point: its height at the current or next contact,
        # else at the last one
        ground = np.empty((2, n))
        for f in range(2):
            zc = r_T[3 + f, :, 2]
            idx = np.where(contact[f], np.arange(n), n)
            nxt = np.minimum.accumulate(idx[::-1])[::-1]  # next contact index (n if none)
            prv = np.maximum.accumulate(np.where(contact[f], np.arange(n), -1))
            k = np.where(nxt < n, nxt, prv)
            ground[f] = np.where(k >= 0, zc[np.clip(k, 0, n - 1)], 0.0)
        return cls(t_s=t_s, r_T=r_T, v_T=v_T, a_T=a_T, ground_z_T=ground,
                   in_contact=contact, p_WS=p_WS[:, :, :2].copy(), yaw_WS=yaw_WS,
                   m_body_kg=mb, m_foot_kg=mf, origin_W=origin_W, yaw_W=float(yaw_W),
                   prior_touchdown_s=tuple(prior_touchdown_s))


def build_prediction_trajectories(
    motion,
    t_begin_s: float,
    t_end_s: float,
    grid_dt_s: float = 0.005,
    masses: ThreeMassModel | None = None,
    yaw_W: float | None = None,
    prior_touchdown_s: tuple[float, float] = (-math.inf, -math.inf),
) -> PredictionTrajectories:
    """PredictionTrajectories from an IdealMotion (``motion.sample(t) -> TaskSpaceSample``)
    over [t_begin_s, t_end_s] on a grid of ``grid_dt_s``. Build it once per ideal-motion plan
    (over the plan's whole span) and reuse it for every adaptation of that plan: the
    adaptation starts its horizon at any time inside the grid. The masses default to
    ``motion.model`` / ``motion.three_mass`` if the motion carries a ThreeMassModel, else
    LOLA's. yaw_W: heading of T (default the upper body's yaw at t_begin_s).
    prior_touchdown_s: see :class:`PredictionTrajectories`."""
    if not (t_end_s > t_begin_s and grid_dt_s > 0.0):
        raise ValueError(f"build_prediction_trajectories: bad span [{t_begin_s}, {t_end_s}] "
                         f"or grid {grid_dt_s}")
    n = max(3, int(math.floor((t_end_s - t_begin_s) / grid_dt_s + 1e-9)) + 1)
    t = t_begin_s + grid_dt_s * np.arange(n)
    if masses is None:
        for attr in ("model", "three_mass", "three_mass_model", "masses"):
            cand = getattr(motion, attr, None)
            if isinstance(cand, ThreeMassModel):
                masses = cand
                break
    feet = getattr(motion, "feet", None)
    times = getattr(motion, "times_s", None)
    if (times is not None and getattr(motion, "com_W", None) is not None
            and isinstance(feet, dict) and all(
                hasattr(feet.get(sd), a) for sd in FOOT_INDEX
                for a in ("p_WS", "yaw_rad", "in_contact"))):
        # fast path: interpolate the plan's arrays (lola.planning.ideal_motion.IdealMotion)
        times = np.asarray(times, dtype=float)
        tc = np.clip(t, times[0], times[-1])
        lin = lambda arr: np.column_stack(  # noqa: E731
            [np.interp(tc, times, arr[:, c]) for c in range(arr.shape[1])])
        com = lin(np.asarray(motion.com_W, dtype=float))
        pS = np.stack([lin(np.asarray(feet[sd].p_WS, dtype=float)) for sd in FOOT_INDEX])
        yaw = np.stack([np.interp(tc, times, np.asarray(feet[sd].yaw_rad, dtype=float))
                        for sd in FOOT_INDEX])
        idx = np.clip(np.searchsorted(times, tc, side="right") - 1, 0, len(times) - 1)
        contact = np.stack([np.asarray(feet[sd].in_contact, dtype=bool)[idx]
                            for sd in FOOT_INDEX])
        by = getattr(motion, "body_yaw_rad", None)
        yaw_b0 = float(np.interp(tc[0], times, by)) if by is not None else float(yaw[:, 0].mean())
        return PredictionTrajectories.from_world_samples(
            t, com, pS, yaw, contact, masses=masses, yaw_W=yaw_b0 if yaw_W is None else yaw_W,
            prior_touchdown_s=prior_touchdown_s)
    com = np.empty((n, 3))
    pS = np.empty((2, n, 3))
    yaw = np.empty((2, n))
    contact = np.empty((2, n), dtype=bool)
    yaw_b0 = 0.0
    for k, tk in enumerate(t):
        smp = motion.sample(float(tk))
        com[k] = smp.p_WCoM
        if k == 0:
            R = np.asarray(smp.R_WB)
            yaw_b0 = float(math.atan2(R[1, 0], R[0, 0]))
        for side, f in FOOT_INDEX.items():
            fs = smp.feet[side]
            pS[f, k] = fs.p_WS
            Rf = np.asarray(fs.R_WS)
            yaw[f, k] = math.atan2(Rf[1, 0], Rf[0, 0])
            contact[f, k] = bool(fs.in_contact)
    return PredictionTrajectories.from_world_samples(
        t, com, pS, np.unwrap(yaw, axis=1), contact, masses=masses,
        yaw_W=yaw_b0 if yaw_W is None else yaw_W, prior_touchdown_s=prior_touchdown_s)


def synthetic_stepping_trajectories(
    duration_s: float = 3.0,
    dt_s: float = 0.005,
    step_time_s: float = lp.STEP_TIME_S,
    double_support_ratio: float = 0.2,
    step_length_m: float = 0.0,
    step_width_m: float = lp.HIP_SPACING_M,
    com_height_m: float = lp.COM_HEIGHT_M,
    sway_m: float = 0.04,
    swing_height_m: float = 0.05,
    first_swing: str = "left",
    masses: ThreeMassModel | None = None,
) -> PredictionTrajectories:
    """A smooth synthetic walking pattern (for tests and benchmarks, not a planner): feet
    alternate with a sine swing profile, the CoM sways sinusoidally toward the stance foot
    and advances at ``step_length_m / step_time_s``. Starts in double support; W = T."""
    n = int(round(duration_s / dt_s)) + 1
    t = dt_s * np.arange(n)
    pS = np.zeros((2, n, 3))
    pS[0, :, 1] = -0.5 * step_width_m
    pS[1, :, 1] = 0.5 * step_width_m
    contact = np.ones((2, n), dtype=bool)
    f = FOOT_INDEX[first_swing]
    x_feet = [0.0, 0.0]
    t_ds = double_support_ratio * step_time_s
    t_ss = step_time_s - t_ds
    k_step = 0
    while True:
        t0 = k_step * step_time_s + t_ds
        if t0 >= duration_s:
            break
        x_start = x_feet[f]
        x_goal = x_start + (step_length_m * (2.0 if k_step > 0 else 1.0))
        in_sw = (t > t0) & (t < t0 + t_ss)
        after = t >= t0 + t_ss
        s = np.clip((t - t0) / t_ss, 0.0, 1.0)
        blend = 10 * s**3 - 15 * s**4 + 6 * s**5
        seg = (t > t0)
        pS[f, seg, 0] = x_start + (x_goal - x_start) * blend[seg]
        pS[f, in_sw, 2] = swing_height_m * np.sin(np.pi * s[in_sw])
        contact[f, in_sw] = False
        pS[f, after, 2] = 0.0
        x_feet[f] = x_goal
        f = 1 - f
        k_step += 1
    com = np.zeros((n, 3))
    com[:, 2] = com_height_m
    # the CoM starts above the mid soles (the model's contact points)
    com[:, 0] = MID_SOLE_OFFSET_M + np.clip(t - t_ds, 0.0, None) * step_length_m / step_time_s
    # sway toward the stance foot: the first swing is the left foot -> sway right first
    sgn = -1.0 if first_swing == "left" else 1.0
    ramp = np.clip(t / step_time_s, 0.0, 1.0)
    com[:, 1] = sgn * sway_m * ramp * np.sin(np.pi * (t - 0.5 * t_ds) / step_time_s)
    yaw = np.zeros((2, n))
    return PredictionTrajectories.from_world_samples(
        t, com, pS, yaw, contact, masses=masses, yaw_W=0.0,
        origin_W=np.array([0.0, 0.0, 0.0]))


# ================================================================== numba kernels
@njit(cache=True, error_model="numpy", inline="always")
def _sample_stage(t0, dt_grid, r, v, a, ground, t, S, G, row):
    """Write the trajectories at time t (linear interpolation, clamped to the grid) into
    S[row] (points, (p, v, a), xyz) and G[row] (ground height per foot)."""
    n = r.shape[1]
    x = (t - t0) / dt_grid
    k = int(math.floor(x))
    if k < 0:
        k = 0
    elif k > n - 2:
        k = n - 2
    w = x - k
    if w < 0.0:
        w = 0.0
    elif w > 1.0:
        w = 1.0
    w0 = 1.0 - w
    for i in range(_NPTS):
        for c in range(3):
            S[row, i, 0, c] = w0 * r[i, k, c] + w * r[i, k + 1, c]
            S[row, i, 1, c] = w0 * v[i, k, c] + w * v[i, k + 1, c]
            S[row, i, 2, c] = w0 * a[i, k, c] + w * a[i, k + 1, c]
    for f in range(2):
        G[row, f] = w0 * ground[f, k] + w * ground[f, k + 1]


@njit(cache=True, error_model="numpy", nogil=True)
def _resample(t0, dt_grid, r, v, a, ground, t_start, dt, n_half):
    """Stage samples at t_start + j dt / 2, j = 0..n_half-1: S[j, point, (p, v, a), xyz],
    G[j, foot]. Linear interpolation, clamped to the grid."""
    S = np.empty((n_half, _NPTS, 3, 3))
    G = np.empty((n_half, 2))
    for j in range(n_half):
        _sample_stage(t0, dt_grid, r, v, a, ground, t_start + 0.5 * dt * j, S, G, j)
    return S, G


@njit(cache=True, error_model="numpy", nogil=True)
def _modifications(position, velocity, acceleration, target, t_end, t_start, mod_foot,
                   t_liftoff, t_touchdown):
    """mod[f, d] = (t_begin, t_end, d0, v0, a0, target) of the foot offsets from t_start on
    (see :class:`FootOffsets`; a finished blend holds its position): the modified foot
    (-1: none) blends from max(t_start, t_liftoff) to t_touchdown, at rest until lift-off."""
    mod = np.zeros((2, 2, 6))
    for f in range(2):
        for d in range(2):
            mod[f, d, 0] = t_start
            mod[f, d, 2] = position[f, d]
            mod[f, d, 3] = velocity[f, d]
            mod[f, d, 4] = acceleration[f, d]
            if t_end[f] > t_start:
                mod[f, d, 1] = t_end[f]
                mod[f, d, 5] = target[f, d]
            else:  # finished: hold the current position
                mod[f, d, 1] = t_start
                mod[f, d, 5] = position[f, d]
    if mod_foot >= 0:
        for d in range(2):
            mod[mod_foot, d, 0] = max(t_start, t_liftoff)
            mod[mod_foot, d, 1] = t_touchdown
            if t_liftoff >= t_start:  # still on the ground: at rest until lift-off
                mod[mod_foot, d, 3] = 0.0
                mod[mod_foot, d, 4] = 0.0
    return mod


@njit(cache=True, error_model="numpy", nogil=True)
def _offset_samples(mod, mod_foot, t_start, dt, n_half):
    """Foot offsets at the stage times. mod[f, d] = (t_begin, t_end, d0, v0, a0, target).
    base[j, f, d, (p, v, a)]: offsets with the modified foot's target replaced by 0;
    basis[j, d, (p, v, a)]: derivative of the modified foot's offset w.r.t. its target."""
    base = np.zeros((n_half, 2, 2, 3))
    basis = np.zeros((n_half, 2, 3))
    for f in range(2):
        for d in range(2):
            tb = mod[f, d, 0]
            te = mod[f, d, 1]
            tgt = 0.0 if f == mod_foot else mod[f, d, 5]
            c = quintic_coefficients(mod[f, d, 2], mod[f, d, 3], mod[f, d, 4], tgt, te - tb)
            cb = quintic_coefficients(0.0, 0.0, 0.0, 1.0, te - tb)
            for j in range(n_half):
                t = t_start + 0.5 * dt * j
                p, vv, aa = quintic_evaluate(c, tb, te, t)
                base[j, f, d, 0] = p
                base[j, f, d, 1] = vv
                base[j, f, d, 2] = aa
                if f == mod_foot:
                    p, vv, aa = quintic_evaluate(cb, tb, te, t)
                    basis[j, d, 0] = p
                    basis[j, d, 1] = vv
                    basis[j, d, 2] = aa
    return base, basis


@njit(cache=True, error_model="numpy", inline="always")
def _sat(u, umax):
    if u > umax:
        return umax
    if u < -umax:
        return -umax
    return u


@njit(cache=True, error_model="numpy", inline="always")
def _contact_force(pen, pzd, kc, dc, bil):
    """Vertical force of a unilateral spring-damper (bilateral: linear, always active)."""
    if bil:
        return kc * pen - dc * pzd
    if pen <= 0.0:
        return 0.0
    F = kc * pen - dc * pzd
    return F if F > 0.0 else 0.0


@njit(cache=True, error_model="numpy", inline="always")
def _support_share(total_force, weight, bil):
    """min(1, ΣF / (M g)): the stabilising torque's limit scales with the normal force (the
    CoP can only move within the feet), so T_s vanishes without ground contact."""
    if bil:
        return 1.0
    r = total_force / weight
    if r < 0.0:
        return 0.0
    return r if r < 1.0 else 1.0


# ------------------------------------------------------------ landing compensation
def landing_compensation_angles(trajectories: "PredictionTrajectories", t_s: np.ndarray,
                                inclination_rad, weights, leak_time_constant_s: float,
                                inclination_rate_rad_per_s=(0.0, 0.0),
                                max_angle_rad: float = math.inf) -> np.ndarray:
    """Rotation angles θ[j, f, d] (rad) of foot f's points about the stance foot in the
    plane of direction d at the times ``t_s[j]``.

    The controller rotates a swinging foot's target by the current inclination, so the
    model uses the inclination extrapolated from the start of the horizon ``t_s[0]``,
    ``φ(t) = φ_d + φ̇_d (t - t_s[0])`` (clipped to ±``max_angle_rad``, the controller's
    saturation): during a swing ``w_d s(t) φ(t)`` (s the controller's swing weight: 0 at
    lift-off rising linearly to 1 at mid-swing, ``lola.systems.local_control``), after its
    touch-down the value at touch-down decaying as ``exp(-(t - t_td) / τ)``; 0 for a foot
    on the ground since before the data. With a zero rate the inclination is constant: a
    foot landing later on a robot that tilts on would otherwise land in the model's
    ground and kick the model up."""
    tr = trajectories
    t = np.ascontiguousarray(t_s, dtype=float)
    w = np.asarray(weights, dtype=float).reshape(2)
    phi = np.asarray(inclination_rad, dtype=float).reshape(2) * w
    rate = np.asarray(inclination_rate_rad_per_s, dtype=float).reshape(2) * w
    if not (np.all(np.isfinite(phi)) and np.all(np.isfinite(rate))):
        raise ValueError("landing_compensation_angles: inclination or rate is not finite")
    if (not np.any(phi) and not np.any(rate)) or t.shape[0] == 0:
        return np.zeros((t.shape[0], 2, 2))
    return _compensation_angles(t, tr.swing_table, phi, rate, float(t[0]),
                                float(max_angle_rad), float(leak_time_constant_s))


@njit(cache=True, error_model="numpy", nogil=True)
def _extrapolated(phi, rate, dt, lim):
    v = phi + rate * dt
    return min(lim, max(-lim, v))


@njit(cache=True, error_model="numpy", nogil=True)
def _compensation_angles(t, swings, phi, rate, t0, lim, tau):
    """Kernel of :func:`landing_compensation_angles`; swings[k] = (foot, t_lo, t_td) in
    time order per foot (t_lo = -inf: swinging before the data)."""
    n = t.shape[0]
    m = swings.shape[0]
    out = np.zeros((n, 2, 2))
    for k in range(m):
        f = int(swings[k, 0])
        t_lo = swings[k, 1]
        t_td = swings[k, 2]
        half = 0.5 * (t_td - t_lo)
        if not half > 1e-6:
            half = 1e-6
        # the inclination the foot lands with (now, if it landed before the horizon)
        dt_td = max(0.0, t_td - t0) if t_td < np.inf else 0.0
        # the foot's next swing overwrites everything from its lift-off on
        t_next = swings[k + 1, 1] if k + 1 < m and int(swings[k + 1, 0]) == f else np.inf
        for j in range(n):
            tj = t[j]
            if tj >= t_next:
                break
            if tj < t_lo:
                continue
            if tj < t_td:
                w = 1.0 if t_lo == -np.inf else min(1.0, max(0.0, (tj - t_lo) / half))
                dtj = tj - t0
                out[j, f, 0] = w * _extrapolated(phi[0], rate[0], dtj, lim)
                out[j, f, 1] = w * _extrapolated(phi[1], rate[1], dtj, lim)
            else:
                w = math.exp(-(tj - t_td) / tau)
                out[j, f, 0] = w * _extrapolated(phi[0], rate[0], dt_td, lim)
                out[j, f, 1] = w * _extrapolated(phi[1], rate[1], dt_td, lim)
    return out


def compensate_stage_samples(S: np.ndarray, theta: np.ndarray, dt_half_s: float) -> np.ndarray:
    """Stage samples S[j, point, (p, v, a), xyz] with each foot's mass and contact point
    rotated by −θ[j, f, d] about the other foot's contact point in the (h, z) plane of
    direction d (x: d = 0, y: d = 1); velocities and accelerations of the moved points by
    second-order finite differences over the stage spacing ``dt_half_s``."""
    if not np.any(theta) or S.shape[0] < 3:
        return S
    th = np.ascontiguousarray(theta, dtype=float)
    return _compensate(np.array(S, dtype=float, order="C"), th,
                       _contact_rotation(th, float(dt_half_s)), float(dt_half_s))


@njit(cache=True, error_model="numpy", nogil=True)
def _diff2(p, h, out):
    """Second-order finite-difference derivative of p (3, n) with spacing h into out (the
    samples along the contiguous axis, so that the divisions vectorise)."""
    n = p.shape[1]
    for c in range(3):
        out[c, 0] = (-3.0 * p[c, 0] + 4.0 * p[c, 1] - p[c, 2]) / (2.0 * h)
        out[c, n - 1] = (3.0 * p[c, n - 1] - 4.0 * p[c, n - 2] + p[c, n - 3]) / (2.0 * h)
        for j in range(1, n - 1):
            out[c, j] = (p[c, j + 1] - p[c, j - 1]) / (2.0 * h)


@njit(cache=True, error_model="numpy", nogil=True)
def _compensate(S, theta, rot, h):
    """In place: S is overwritten (the moved points' rows are computed from the unmoved
    samples of the other foot, which this foot's pass does not touch). rot: (cos θ, sin θ,
    ...) of theta (:func:`_contact_rotation`)."""
    out = S
    n = S.shape[0]
    p = np.empty((3, n))
    v = np.empty((3, n))
    a = np.empty((3, n))
    for f in range(2):
        moving = False
        for j in range(n):
            if theta[j, f, 0] != 0.0 or theta[j, f, 1] != 0.0:
                moving = True
                break
        if not moving:
            continue
        o = 3 + (1 - f)  # the other foot's contact point: the pivot
        for i in (1 + f, 3 + f):
            for j in range(n):
                ph = S[j, i, 0, 0]
                py = S[j, i, 0, 1]
                pz = S[j, i, 0, 2]
                for d in range(2):
                    c = rot[j, f, d, 0]  # the rotation by -θ: cos θ, -sin θ
                    s_ = -rot[j, f, d, 1]
                    rh = (ph if d == 0 else py) - S[j, o, 0, d]
                    rz = pz - S[j, o, 0, 2]
                    # the model's rotation R(x) = [[c, s], [-s, c]] on (h, z)
                    nh = S[j, o, 0, d] + c * rh + s_ * rz
                    pz = S[j, o, 0, 2] - s_ * rh + c * rz
                    if d == 0:
                        ph = nh
                    else:
                        py = nh
                p[0, j] = ph
                p[1, j] = py
                p[2, j] = pz
            _diff2(p, h, v)
            _diff2(v, h, a)
            for j in range(n):
                if theta[j, f, 0] != 0.0 or theta[j, f, 1] != 0.0:
                    for c3 in range(3):
                        out[j, i, 0, c3] = p[c3, j]
                        out[j, i, 1, c3] = v[c3, j]
                        out[j, i, 2, c3] = a[c3, j]
    return out


# ------------------------------------------------------------------ planar model
#: Layout of the per-stage planar data D[ax, j, :] (see :func:`_planar_coeffs`).
_D_POLY = 0  # 9 sums x 3 polynomial coefficients in ΔL
_D_CONTACT = 27  # per foot (a, ȧ, b, ḃ, ground) at ΔL = 0
_D_BASIS = 37  # per foot (β, β̇): the foot moves by ΔL β(t) (zero if not modified)
_D_BASIS_Z = 41  # per foot (γ, γ̇): its contact point rises by ΔL γ(t) (landing compensation)
_D_SIZE = 45


def contact_rotation(theta: np.ndarray | None, n: int, dt_half_s: float) -> np.ndarray:
    """(n, 2 feet, 2 directions, 3) = (cos θ, sin θ, θ̇) of the landing compensation angles
    θ (n, 2, 2) at the stage samples (spacing ``dt_half_s``); None: no rotation. The offsets
    of a foot's contact point from the ideal motion (its modification) are rotated with
    the foot: an offset Δ along h moves the point by (Δ cos θ, Δ sin θ) in (h, z), so a
    step lengthened on the tilted robot still lands on the ground."""
    if theta is None or not np.any(theta):
        out = np.zeros((n, 2, 2, 3))
        out[..., 0] = 1.0
        return out
    return _contact_rotation(np.ascontiguousarray(theta, dtype=float).reshape(n, 2, 2),
                             float(dt_half_s))


@njit(cache=True, error_model="numpy", nogil=True)
def _contact_rotation(theta, h):
    """Kernel of :func:`contact_rotation`: θ̇ by central differences, one-sided (first
    order) at the ends, as ``np.gradient``; zero for a single sample."""
    n = theta.shape[0]
    out = np.empty((n, 2, 2, 3))
    for j in range(n):
        lo = max(j - 1, 0)
        hi = min(j + 1, n - 1)
        for f in range(2):
            for d in range(2):
                th = theta[j, f, d]
                if th == 0.0:  # often (a direction without weight, a foot on the ground)
                    out[j, f, d, 0] = 1.0  # cos(±0), sin(±0) exactly
                    out[j, f, d, 1] = th
                else:
                    out[j, f, d, 0] = math.cos(th)
                    out[j, f, d, 1] = math.sin(th)
                out[j, f, d, 2] = ((theta[hi, f, d] - theta[lo, f, d]) / ((hi - lo) * h)
                                   if hi > lo else 0.0)
    return out


@njit(cache=True, error_model="numpy", inline="always")
def _planar_stage(S, G, jj, base, basis, j, mod_foot, mb, mf, D, crot, axes=3):
    """Write D[:, j] from the stage samples S[jj], G[jj], the offsets base[j], basis[j] and
    the contact points' offset rotation crot[j] (see :func:`_planar_coeffs`,
    :func:`contact_rotation`); only the directions in the bit mask ``axes`` (1 x, 2 y)."""
    for ax in range(2):
        if not (axes >> ax) & 1:
            continue
        # the sums over the masses (upper body, right foot, left foot), in registers
        s_a = 0.0
        s_bt = 0.0
        s_ad = 0.0
        s_btd = 0.0
        s_add = 0.0
        s_btdd = 0.0
        s_b = 0.0
        s_bd = 0.0
        s_bdd = 0.0
        s_r2 = 0.0
        s_r2_1 = 0.0
        s_r2_2 = 0.0
        s_k = 0.0
        s_k1 = 0.0
        s_l = 0.0
        s_l1 = 0.0
        s_l2 = 0.0
        for i in range(3):
            a = S[jj, i, 0, ax]
            ad = S[jj, i, 1, ax]
            add = S[jj, i, 2, ax]
            bt = 0.0
            btd = 0.0
            btdd = 0.0
            if i >= 1:
                f = i - 1
                a += base[j, f, ax, 0]
                ad += base[j, f, ax, 1]
                add += base[j, f, ax, 2]
                if f == mod_foot:
                    bt = basis[j, ax, 0]
                    btd = basis[j, ax, 1]
                    btdd = basis[j, ax, 2]
            b = S[jj, i, 0, 2]
            bd = S[jj, i, 1, 2]
            bdd = S[jj, i, 2, 2]
            m = mb if i == 0 else mf
            s_a += m * a
            s_bt += m * bt
            s_ad += m * ad
            s_btd += m * btd
            s_add += m * add
            s_btdd += m * btdd
            s_b += m * b
            s_bd += m * bd
            s_bdd += m * bdd
            s_r2 += m * (a * a + b * b)
            s_r2_1 += m * 2.0 * a * bt
            s_r2_2 += m * bt * bt
            s_k += m * (b * add - a * bdd)
            s_k1 += m * (b * btdd - bt * bdd)
            s_l += m * (a * ad + b * bd)
            s_l1 += m * (a * btd + bt * ad)
            s_l2 += m * bt * btd
        for q in range(_D_CONTACT):
            D[ax, j, q] = 0.0
        D[ax, j, 0] = s_a
        D[ax, j, 1] = s_bt
        D[ax, j, 3] = s_ad
        D[ax, j, 4] = s_btd
        D[ax, j, 6] = s_add
        D[ax, j, 7] = s_btdd
        D[ax, j, 9] = s_b
        D[ax, j, 12] = s_bd
        D[ax, j, 15] = s_bdd
        D[ax, j, 18] = s_r2
        D[ax, j, 19] = s_r2_1
        D[ax, j, 20] = s_r2_2
        D[ax, j, 21] = s_k
        D[ax, j, 22] = s_k1
        D[ax, j, 24] = s_l
        D[ax, j, 25] = s_l1
        D[ax, j, 26] = s_l2
        for f in range(2):  # the contact points
            i = 3 + f
            bt = 0.0
            btd = 0.0
            if f == mod_foot:
                bt = basis[j, ax, 0]
                btd = basis[j, ax, 1]
            o = _D_CONTACT + 5 * f
            cr = crot[j, f, ax, 0]
            sr = crot[j, f, ax, 1]
            wr = crot[j, f, ax, 2]
            d0 = base[j, f, ax, 0]
            d1 = base[j, f, ax, 1]
            D[ax, j, o] = S[jj, i, 0, ax] + cr * d0
            D[ax, j, o + 1] = S[jj, i, 1, ax] + cr * d1 - sr * wr * d0
            D[ax, j, o + 2] = S[jj, i, 0, 2] + sr * d0
            D[ax, j, o + 3] = S[jj, i, 1, 2] + sr * d1 + cr * wr * d0
            D[ax, j, o + 4] = G[jj, f]
            D[ax, j, _D_BASIS + 2 * f] = cr * bt
            D[ax, j, _D_BASIS + 2 * f + 1] = cr * btd - sr * wr * bt
            D[ax, j, _D_BASIS_Z + 2 * f] = sr * bt
            D[ax, j, _D_BASIS_Z + 2 * f + 1] = sr * btd + cr * wr * bt


@njit(cache=True, error_model="numpy", nogil=True)
def _planar_coeffs(S, G, base, basis, mod_foot, mb, mf, crot, axes=3):
    """Per-stage data D (2 directions, n_half, 45) of the planar models (only the directions
    in the bit mask ``axes``, 1 x and 2 y; the other's rows are NaN).

    D[ax, j, 3 k + p] (k = 0..8, p = power of ΔL) are the mass-weighted sums (Σm a, Σm ȧ,
    Σm ä, Σm b, Σm ḃ, Σm b̈, Σm (a² + b²), Σm (b ä − a b̈), Σm (a ȧ + b ḃ)) as polynomials
    in the modified foot's target ΔL, with a the horizontal (x or y) and b the vertical
    coordinate in T; D[ax, j, 27 + 5 f + (0..4)] = (a, ȧ, b, ḃ, ground) of foot f's contact
    point at ΔL = 0; D[ax, j, 37 + 2 f + (0, 1)] = (β, β̇) of foot f (zero if not modified);
    D[ax, j, 41 + 2 f + (0, 1)] = (γ, γ̇), the vertical part of the contact point's
    modification (nonzero only with the landing compensation, crot)."""
    n_half = S.shape[0]
    D = np.empty((2, n_half, _D_SIZE))
    for ax in range(2):
        if not (axes >> ax) & 1:
            D[ax] = np.nan
    for j in range(n_half):
        _planar_stage(S, G, j, base, basis, j, mod_foot, mb, mf, D, crot, axes)
    return D


@njit(cache=True, error_model="numpy", nogil=True)
def _planar_problem_data(t0, dt_grid, r, v, a, ground, swings, t_start, dt, n_half,
                         position, velocity, acceleration, target, t_end, mod_foot, t_liftoff,
                         t_touchdown, phi, rate, max_angle, tau, mb, mf, axes):
    """The data of :class:`PredictionProblem` in one call: (mod, base, basis) of the foot
    offsets (:func:`_modifications`, :func:`_offset_samples`), the stage samples (S, G) of
    :func:`_resample` with the landing compensation (the angles of
    :func:`_compensation_angles` at the stage times, their rotation crot of
    :func:`_contact_rotation`, :func:`_compensate`; none for zero ``phi`` and ``rate``) and
    D of :func:`_planar_coeffs` for the directions ``axes``: (mod, base, basis, S, G, crot,
    D)."""
    mod = _modifications(position, velocity, acceleration, target, t_end, t_start, mod_foot,
                         t_liftoff, t_touchdown)
    base, basis = _offset_samples(mod, mod_foot, t_start, dt, n_half)
    S, G = _resample(t0, dt_grid, r, v, a, ground, t_start, dt, n_half)
    t = np.empty(n_half)
    for j in range(n_half):
        t[j] = t_start + 0.5 * dt * j
    theta = _compensation_angles(t, swings, phi, rate, t_start, max_angle, tau)
    crot = _contact_rotation(theta, 0.5 * dt)
    _compensate(S, theta, crot, 0.5 * dt)
    D = _planar_coeffs(S, G, base, basis, mod_foot, mb, mf, crot, axes)
    return mod, base, basis, S, G, crot, D


@njit(cache=True, error_model="numpy", inline="always")
def planar_rhs(z, phi, zd, phid, j, ax, dL, D, par):
    """Accelerations (z̈, φ̈) of the planar model (eq. 1) at stage sample ``j``.

    ax: 0 (x, sagittal) or 1 (y, frontal). dL: the modified foot's target in this
    direction [m]. D: from :func:`_planar_coeffs`; par: packed parameters (see
    :class:`PredictionProblem`)."""
    A0 = D[ax, j, 0] + dL * (D[ax, j, 1] + dL * D[ax, j, 2])
    A1 = D[ax, j, 3] + dL * (D[ax, j, 4] + dL * D[ax, j, 5])
    A2 = D[ax, j, 6] + dL * (D[ax, j, 7] + dL * D[ax, j, 8])
    B0 = D[ax, j, 9]
    B1 = D[ax, j, 12]
    B2 = D[ax, j, 15]
    In = D[ax, j, 18] + dL * (D[ax, j, 19] + dL * D[ax, j, 20])
    K = D[ax, j, 21] + dL * (D[ax, j, 22] + dL * D[ax, j, 23])
    L = D[ax, j, 24] + dL * (D[ax, j, 25] + dL * D[ax, j, 26])
    mtot = par[0] + 2.0 * par[1]
    kc = par[2]
    dc = par[3]
    g = par[4]
    bil = par[5] > 0.5
    c = math.cos(phi)
    s = math.sin(phi)
    uh0 = c * A0 + s * B0  # Σ m u_h
    h1 = -s * A2 + c * B2 - 2.0 * phid * (c * A1 + s * B1) + phid * phid * (s * A0 - c * B0) \
        + mtot * g
    h2 = K + 2.0 * phid * L - g * uh0
    Q1 = 0.0
    Q2 = par[12 + ax]
    for f in range(2):
        o = _D_CONTACT + 5 * f
        a = D[ax, j, o] + dL * D[ax, j, _D_BASIS + 2 * f]
        ad = D[ax, j, o + 1] + dL * D[ax, j, _D_BASIS + 2 * f + 1]
        b = D[ax, j, o + 2] + dL * D[ax, j, _D_BASIS_Z + 2 * f]
        bd = D[ax, j, o + 3] + dL * D[ax, j, _D_BASIS_Z + 2 * f + 1]
        uh = c * a + s * b
        pen = D[ax, j, o + 4] - (-s * a + c * b + z)
        pzd = -s * ad + c * bd - phid * uh + zd
        F = _contact_force(pen, pzd, kc, dc, bil)
        Q1 += F
        Q2 -= F * uh
    Q2 += _sat(-par[6 + 3 * ax] * phi - par[7 + 3 * ax] * phid,
               par[8 + 3 * ax] * _support_share(Q1, mtot * g, bil))
    r1 = Q1 - h1
    r2 = Q2 - h2
    # M_p = [[mtot, -uh0], [-uh0, In]]
    det = mtot * In - uh0 * uh0
    return (In * r1 + uh0 * r2) / det, (mtot * r2 + uh0 * r1) / det


@njit(cache=True, error_model="numpy", inline="always")
def _planar_step(z, p, zd, pd, k, ax, dL, D, par, dt, method):
    """One integration step from the state (z, φ, ż, φ̇) at step k (stage 2k)."""
    j = 2 * k
    if method == 1:  # semi-implicit Euler
        a1, b1 = planar_rhs(z, p, zd, pd, j, ax, dL, D, par)
        zdn = zd + dt * a1
        pdn = pd + dt * b1
        return z + dt * zdn, p + dt * pdn, zdn, pdn
    h = 0.5 * dt
    a1, b1 = planar_rhs(z, p, zd, pd, j, ax, dL, D, par)
    zd2 = zd + h * a1
    pd2 = pd + h * b1
    a2, b2 = planar_rhs(z + h * zd, p + h * pd, zd2, pd2, j + 1, ax, dL, D, par)
    zd3 = zd + h * a2
    pd3 = pd + h * b2
    a3, b3 = planar_rhs(z + h * zd2, p + h * pd2, zd3, pd3, j + 1, ax, dL, D, par)
    zd4 = zd + dt * a3
    pd4 = pd + dt * b3
    a4, b4 = planar_rhs(z + dt * zd3, p + dt * pd3, zd4, pd4, j + 2, ax, dL, D, par)
    w = dt / 6.0
    return (z + w * (zd + 2.0 * zd2 + 2.0 * zd3 + zd4),
            p + w * (pd + 2.0 * pd2 + 2.0 * pd3 + pd4),
            zd + w * (a1 + 2.0 * a2 + 2.0 * a3 + a4),
            pd + w * (b1 + 2.0 * b2 + 2.0 * b3 + b4))


@njit(cache=True, error_model="numpy", nogil=True)
def _simulate_planar(x0, ax, dL, D, par, dt, n_steps, method):
    """States (n_steps + 1, 4) [z, φ, ż, φ̇] of the planar model."""
    X = np.empty((n_steps + 1, 4))
    z, p, zd, pd = x0[0], x0[1], x0[2], x0[3]
    X[0, 0] = z
    X[0, 1] = p
    X[0, 2] = zd
    X[0, 3] = pd
    for k in range(n_steps):
        z, p, zd, pd = _planar_step(z, p, zd, pd, k, ax, dL, D, par, dt, method)
        X[k + 1, 0] = z
        X[k + 1, 1] = p
        X[k + 1, 2] = zd
        X[k + 1, 3] = pd
    return X


@njit(cache=True, error_model="numpy", nogil=True)
def _quad(e, Q):
    n = e.shape[0]
    acc = 0.0
    for i in range(n):
        for k in range(n):
            acc += e[i] * Q[i, k] * e[k]
    return acc


@njit(cache=True, error_model="numpy", nogil=True)
def _bilin(a, Q, b):
    n = a.shape[0]
    acc = 0.0
    for i in range(n):
        for k in range(n):
            acc += a[i] * Q[i, k] * b[k]
    return acc


@njit(cache=True, error_model="numpy", nogil=True)
def _planar_cost(x0, ax, dL, D, par, dt, n_steps, method, zref, Q, Sz, sp, X):
    """Cost (4) J(ΔL) (trapezoidal integral); the states go into X (n_steps + 1, 4) for
    :func:`_planar_sensitivity`."""
    z, p, zd, pd = x0[0], x0[1], x0[2], x0[3]
    J = 0.0
    e = np.empty(4)
    for k in range(n_steps + 1):
        w = dt if 0 < k < n_steps else 0.5 * dt
        X[k, 0] = z
        X[k, 1] = p
        X[k, 2] = zd
        X[k, 3] = pd
        e[0] = z - zref[0]
        e[1] = p - zref[1]
        e[2] = zd - zref[2]
        e[3] = pd - zref[3]
        J += w * _quad(e, Q)
        if k == n_steps:
            break
        z, p, zd, pd = _planar_step(z, p, zd, pd, k, ax, dL, D, par, dt, method)
    J += _quad(e, Sz) + sp * dL * dL
    if not math.isfinite(J):
        J = np.inf
    return J


@njit(cache=True, error_model="numpy", nogil=True)
def _planar_sensitivity(x0, ax, dL, h_fd, D, par, dt, n_steps, method, zref, Q, Sz, sp, X):
    """Gauss-Newton gradient and Hessian (g, H) of cost (4) at ΔL from the forward-difference
    sensitivity ∂z/∂ΔL (step ``h_fd``: one more simulation), X the states of
    :func:`_planar_cost` at ΔL."""
    zq, pq, zdq, pdq = x0[0], x0[1], x0[2], x0[3]
    gr = 0.0
    H = 0.0
    e = np.empty(4)
    sv = np.empty(4)
    for k in range(n_steps + 1):
        w = dt if 0 < k < n_steps else 0.5 * dt
        e[0] = X[k, 0] - zref[0]
        e[1] = X[k, 1] - zref[1]
        e[2] = X[k, 2] - zref[2]
        e[3] = X[k, 3] - zref[3]
        sv[0] = (zq - X[k, 0]) / h_fd
        sv[1] = (pq - X[k, 1]) / h_fd
        sv[2] = (zdq - X[k, 2]) / h_fd
        sv[3] = (pdq - X[k, 3]) / h_fd
        gr += 2.0 * w * _bilin(sv, Q, e)
        H += 2.0 * w * _quad(sv, Q)
        if k == n_steps:
            break
        zq, pq, zdq, pdq = _planar_step(zq, pq, zdq, pdq, k, ax, dL + h_fd, D, par, dt,
                                        method)
    gr += 2.0 * _bilin(sv, Sz, e) + 2.0 * sp * dL
    H += 2.0 * _quad(sv, Sz) + 2.0 * sp
    return gr, H


@njit(cache=True, error_model="numpy", nogil=True)
def _planar_eval(x0, ax, dL, h_fd, want, D, par, dt, n_steps, method, zref, Q, Sz, sp):
    """Cost (4) J(ΔL) and, if ``want``, its Gauss-Newton gradient and Hessian
    (:func:`_planar_cost`, :func:`_planar_sensitivity`): (J, g, H), g = H = 0 without."""
    X = np.empty((n_steps + 1, 4))
    J = _planar_cost(x0, ax, dL, D, par, dt, n_steps, method, zref, Q, Sz, sp, X)
    if not want:
        return J, 0.0, 0.0
    g, H = _planar_sensitivity(x0, ax, dL, h_fd, D, par, dt, n_steps, method, zref, Q, Sz,
                               sp, X)
    return J, g, H


@njit(cache=True, error_model="numpy", nogil=True)
def _planar_costs(x0, ax, dLs, D, par, dt, n_steps, method, zref, Q, Sz, sp):
    """Costs (4) J (len(dLs),) at each ΔL of ``dLs`` (:func:`_planar_cost`)."""
    X = np.empty((n_steps + 1, 4))
    J = np.empty(dLs.shape[0])
    for i in range(dLs.shape[0]):
        J[i] = _planar_cost(x0, ax, dLs[i], D, par, dt, n_steps, method, zref, Q, Sz, sp, X)
    return J


@njit(cache=True, error_model="numpy", nogil=True)
def _gn_planar(x0, ax, dL0, lo, hi, max_iter, max_eval, jump_cost, tol, max_step, h_fd, D,
               par, dt, n_steps, method, zref, Q, Sz, sp):
    """Projected Newton with backtracking on ΔL in [lo, hi] (eq. 5), warm-started at
    ΔL0, with at most ``max_eval`` cost evaluations (the first included). Returns (ΔL, J,
    dJ/dΔL, d²J/dΔL² (Gauss-Newton), iterations, cost evaluations, jumped). The
    sensitivities are simulated only at accepted iterates (a rejected candidate of the line
    search needs its cost only). jumped: J(ΔL0) > ``jump_cost``; then nothing more is
    computed (g, H NaN, no iteration): the caller looks for another basin."""
    X = np.empty((n_steps + 1, 4))  # the states at dL
    Xc = np.empty((n_steps + 1, 4))  # at the candidate
    dL = min(max(dL0, lo), hi)
    J = _planar_cost(x0, ax, dL, D, par, dt, n_steps, method, zref, Q, Sz, sp, X)
    n_eval = 1
    if J > jump_cost:
        return dL, J, np.nan, np.nan, 0, n_eval, True
    g, H = _planar_sensitivity(x0, ax, dL, h_fd, D, par, dt, n_steps, method, zref, Q, Sz,
                               sp, X)
    it = 0
    Hsec = -1.0  # secant curvature from the last two gradients (<= 0: unavailable)
    while it < max_iter:
        it += 1
        # the Gauss-Newton curvature ignores the residual term and can be far too large on
        # this cost; the secant of two exact (forward-difference) gradients is used once
        # available and positive
        Hs = Hsec if Hsec > 0.0 else H
        if Hs < 1e-12:
            Hs = 1e-12
        step = -g / Hs
        if step > max_step:
            step = max_step
        elif step < -max_step:
            step = -max_step
        new = min(max(dL + step, lo), hi)
        step = new - dL
        if abs(step) < tol:
            break
        alpha = 1.0
        accepted = False
        while alpha > 0.1 and n_eval < max_eval:
            cand = dL + alpha * step
            Jn = _planar_cost(x0, ax, cand, D, par, dt, n_steps, method, zref, Q, Sz, sp, Xc)
            n_eval += 1
            if Jn <= J + 1e-4 * alpha * g * step:
                gn, Hn = _planar_sensitivity(x0, ax, cand, h_fd, D, par, dt, n_steps, method,
                                             zref, Q, Sz, sp, Xc)
                X, Xc = Xc, X
                dd = cand - dL
                Hsec = (gn - g) / dd if abs(dd) > 1e-9 else -1.0
                dL = cand
                J = Jn
                g = gn
                H = Hn
                accepted = True
                break
            alpha *= 0.5
        if not accepted or abs(alpha * step) < tol:
            break
    return dL, J, g, H, it, n_eval, False


# ------------------------------------------------------------------ spatial model
@njit(cache=True, error_model="numpy", inline="always")
def _ry(ca, sa, p0, p1, p2):
    return ca * p0 + sa * p2, p1, -sa * p0 + ca * p2


@njit(cache=True, error_model="numpy", nogil=True)
def spatial_rhs(x, j, dLx, dLy, S, G, base, basis, mod_foot, par, crot):
    """Accelerations (z̈, φ̈x, φ̈y) of the spatial model (eq. 13) at stage sample ``j``,
    x = (z, φx, φy, ż, φ̇x, φ̇y). R = R_y(φx) R_x(−φy): with B = R_x(−φy),
    ∂R/∂φx = E_y R (E_y r = e_y × r), ∂R/∂φy = R_y B', ∂²R/∂φy² = R_y B''."""
    mb = par[0]
    mf = par[1]
    kc = par[2]
    dc = par[3]
    g = par[4]
    bil = par[5] > 0.5
    z = x[0]
    ca = math.cos(x[1])
    sa = math.sin(x[1])
    cb = math.cos(x[2])
    sb = math.sin(x[2])
    zd = x[3]
    w1 = x[4]
    w2 = x[5]
    M00 = 0.0
    M01 = 0.0
    M02 = 0.0
    M11 = 0.0
    M12 = 0.0
    M22 = 0.0
    q0 = 0.0
    q1 = 0.0
    q2 = 0.0
    ftot = 0.0
    for i in range(5):
        rx = S[j, i, 0, 0]
        ry = S[j, i, 0, 1]
        rz = S[j, i, 0, 2]
        vx = S[j, i, 1, 0]
        vy = S[j, i, 1, 1]
        vz = S[j, i, 1, 2]
        if i >= 1:
            f = (i - 1) % 2
            dx = base[j, f, 0, 0]
            dy = base[j, f, 1, 0]
            dvx = base[j, f, 0, 1]
            dvy = base[j, f, 1, 1]
            if f == mod_foot:
                dx += dLx * basis[j, 0, 0]
                dy += dLy * basis[j, 1, 0]
                dvx += dLx * basis[j, 0, 1]
                dvy += dLy * basis[j, 1, 1]
            if i < 3:
                rx += dx
                ry += dy
                vx += dvx
                vy += dvy
            else:  # the contact point's offset turns with the landing compensation
                cx, sx, wx = crot[j, f, 0, 0], crot[j, f, 0, 1], crot[j, f, 0, 2]
                cy, sy, wy = crot[j, f, 1, 0], crot[j, f, 1, 1], crot[j, f, 1, 2]
                rx += cx * dx
                ry += cy * dy
                rz += sx * dx + sy * dy
                vx += cx * dvx - sx * wx * dx
                vy += cy * dvy - sy * wy * dy
                vz += sx * dvx + cx * wx * dx + sy * dvy + cy * wy * dy
        # B r, B' r and R r, R2 r (= ∂R/∂φy r), R1 r = e_y × R r
        Bry = cb * ry + sb * rz
        Brz = -sb * ry + cb * rz
        ux, uy, uz = _ry(ca, sa, rx, Bry, Brz)
        j2x, j2y, j2z = _ry(ca, sa, 0.0, -sb * ry + cb * rz, -cb * ry - sb * rz)
        j1x = uz
        j1z = -ux
        Bvy = cb * vy + sb * vz
        Bvz = -sb * vy + cb * vz
        Rvx, Rvy, Rvz = _ry(ca, sa, vx, Bvy, Bvz)
        if i < 3:
            ax_ = S[j, i, 2, 0]
            ay_ = S[j, i, 2, 1]
            az_ = S[j, i, 2, 2]
            if i >= 1:
                f = (i - 1) % 2
                ax_ += base[j, f, 0, 2]
                ay_ += base[j, f, 1, 2]
                if f == mod_foot:
                    ax_ += dLx * basis[j, 0, 2]
                    ay_ += dLy * basis[j, 1, 2]
            m = mb if i == 0 else mf
            Rax, Ray, Raz = _ry(ca, sa, ax_, cb * ay_ + sb * az_, -sb * ay_ + cb * az_)
            R2vx, R2vy, R2vz = _ry(ca, sa, 0.0, -sb * vy + cb * vz, -cb * vy - sb * vz)
            R22x, R22y, R22z = _ry(ca, sa, 0.0, -Bry, -Brz)
            # p̈ − z̈ e_z − Σ φ̈_k R_k r = R r̈ + 2 Σ φ̇_k R_k ṙ + Σ φ̇_k φ̇_l R_kl r
            # with R1 ṙ = e_y × R ṙ, R11 r = e_y × (e_y × R r), R12 r = e_y × R2 r
            accx = Rax + 2.0 * (w1 * Rvz + w2 * R2vx) + w1 * w1 * (-ux) \
                + 2.0 * w1 * w2 * j2z + w2 * w2 * R22x
            accy = Ray + 2.0 * w2 * R2vy + w2 * w2 * R22y
            accz = Raz + 2.0 * (w1 * (-Rvx) + w2 * R2vz) + w1 * w1 * (-uz) \
                + 2.0 * w1 * w2 * (-j2x) + w2 * w2 * R22z + g
            M00 += m
            M01 += m * j1z
            M02 += m * j2z
            M11 += m * (j1x * j1x + j1z * j1z)
            M12 += m * (j1x * j2x + j1z * j2z)
            M22 += m * (j2x * j2x + j2y * j2y + j2z * j2z)
            q0 -= m * accz
            q1 -= m * (j1x * accx + j1z * accz)
            q2 -= m * (j2x * accx + j2y * accy + j2z * accz)
        else:
            f = i - 3
            pen = G[j, f] - (uz + z)
            pzd = Rvz + w1 * j1z + w2 * j2z + zd
            F = _contact_force(pen, pzd, kc, dc, bil)
            ftot += F
            q0 += F
            q1 += j1z * F
            q2 += j2z * F
    share = _support_share(ftot, (mb + 2.0 * mf) * g, bil)
    q1 += _sat(-par[6] * x[1] - par[7] * w1, par[8] * share) + par[12]
    q2 += _sat(-par[9] * x[2] - par[10] * w2, par[11] * share) + par[13]
    c00 = M11 * M22 - M12 * M12
    c01 = M02 * M12 - M01 * M22
    c02 = M01 * M12 - M02 * M11
    c11 = M00 * M22 - M02 * M02
    c12 = M01 * M02 - M00 * M12
    c22 = M00 * M11 - M01 * M01
    det = M00 * c00 + M01 * c01 + M02 * c02
    return ((c00 * q0 + c01 * q1 + c02 * q2) / det,
            (c01 * q0 + c11 * q1 + c12 * q2) / det,
            (c02 * q0 + c12 * q1 + c22 * q2) / det)


@njit(cache=True, error_model="numpy", nogil=True)
def _spatial_step(x, out, y, k, dLx, dLy, S, G, base, basis, mod_foot, par, dt, method, crot):
    """One integration step of the spatial model from x (6,) into out (6,); y: work (6,)."""
    j = 2 * k
    if method == 1:
        a0, a1, a2 = spatial_rhs(x, j, dLx, dLy, S, G, base, basis, mod_foot, par, crot)
        out[3] = x[3] + dt * a0
        out[4] = x[4] + dt * a1
        out[5] = x[5] + dt * a2
        out[0] = x[0] + dt * out[3]
        out[1] = x[1] + dt * out[4]
        out[2] = x[2] + dt * out[5]
        return
    h = 0.5 * dt
    w = dt / 6.0
    a0, a1, a2 = spatial_rhs(x, j, dLx, dLy, S, G, base, basis, mod_foot, par, crot)
    # RK4: out accumulates k1 + 2 k2 + 2 k3 (+ k4 at the end) while y holds the stage state
    for i in range(3):
        out[i] = x[3 + i]
    out[3] = a0
    out[4] = a1
    out[5] = a2
    for stage in range(3):  # stages 2 and 3 at the half step, stage 4 at the full step
        step = h if stage < 2 else dt
        for i in range(3):
            y[i] = x[i] + step * (x[3 + i] if stage == 0 else y[3 + i])
        y[3] = x[3] + step * a0
        y[4] = x[4] + step * a1
        y[5] = x[5] + step * a2
        a0, a1, a2 = spatial_rhs(y, j + (1 if stage < 2 else 2), dLx, dLy, S, G, base,
                                 basis, mod_foot, par, crot)
        if stage < 2:
            for i in range(3):
                out[i] += 2.0 * y[3 + i]
            out[3] += 2.0 * a0
            out[4] += 2.0 * a1
            out[5] += 2.0 * a2
    for i in range(3):
        out[i] = x[i] + w * (out[i] + y[3 + i])
    out[3] = x[3] + w * (out[3] + a0)
    out[4] = x[4] + w * (out[4] + a1)
    out[5] = x[5] + w * (out[5] + a2)


@njit(cache=True, error_model="numpy", nogil=True)
def _simulate_spatial(x0, dLx, dLy, S, G, base, basis, mod_foot, par, dt, n_steps, method,
                      crot):
    """States (n_steps + 1, 6) [z, φx, φy, ż, φ̇x, φ̇y] of the spatial model."""
    X = np.empty((n_steps + 1, 6))
    X[0] = x0
    y = np.empty(6)
    for k in range(n_steps):
        _spatial_step(X[k], X[k + 1], y, k, dLx, dLy, S, G, base, basis, mod_foot, par, dt,
                      method, crot)
    return X


@njit(cache=True, error_model="numpy", nogil=True)
def _spatial_eval(x0, dLx, dLy, h_fd, want, S, G, base, basis, mod_foot, par, dt, n_steps,
                  method, zref, Q, Sz, Sp, crot):
    """Cost (14) without the penalty, J_s(Δx), and if ``want`` its Gauss-Newton gradient (2,)
    and Hessian (2, 2) from forward-difference sensitivities. Returns (J, g, H)."""
    x = x0.copy()
    xa = x0.copy()
    xb = x0.copy()
    nx = np.empty(6)
    y = np.empty(6)
    J = 0.0
    gr = np.zeros(2)
    H = np.zeros((2, 2))
    e = np.empty(6)
    s1 = np.empty(6)
    s2 = np.empty(6)
    for k in range(n_steps + 1):
        w = dt if 0 < k < n_steps else 0.5 * dt
        for i in range(6):
            e[i] = x[i] - zref[i]
        J += w * _quad(e, Q)
        if want:
            for i in range(6):
                s1[i] = (xa[i] - x[i]) / h_fd
                s2[i] = (xb[i] - x[i]) / h_fd
            gr[0] += 2.0 * w * _bilin(s1, Q, e)
            gr[1] += 2.0 * w * _bilin(s2, Q, e)
            H[0, 0] += 2.0 * w * _quad(s1, Q)
            H[1, 1] += 2.0 * w * _quad(s2, Q)
            H[0, 1] += 2.0 * w * _bilin(s1, Q, s2)
        if k == n_steps:
            break
        _spatial_step(x, nx, y, k, dLx, dLy, S, G, base, basis, mod_foot, par, dt, method,
                      crot)
        x[:] = nx
        if want:
            _spatial_step(xa, nx, y, k, dLx + h_fd, dLy, S, G, base, basis, mod_foot, par, dt,
                          method, crot)
            xa[:] = nx
            _spatial_step(xb, nx, y, k, dLx, dLy + h_fd, S, G, base, basis, mod_foot, par, dt,
                          method, crot)
            xb[:] = nx
    J += _quad(e, Sz) + Sp[0, 0] * dLx * dLx + 2.0 * Sp[0, 1] * dLx * dLy \
        + Sp[1, 1] * dLy * dLy
    if want:
        gr[0] += 2.0 * _bilin(s1, Sz, e) + 2.0 * (Sp[0, 0] * dLx + Sp[0, 1] * dLy)
        gr[1] += 2.0 * _bilin(s2, Sz, e) + 2.0 * (Sp[0, 1] * dLx + Sp[1, 1] * dLy)
        H[0, 0] += 2.0 * _quad(s1, Sz) + 2.0 * Sp[0, 0]
        H[1, 1] += 2.0 * _quad(s2, Sz) + 2.0 * Sp[1, 1]
        H[0, 1] += 2.0 * _bilin(s1, Sz, s2) + 2.0 * Sp[0, 1]
    H[1, 0] = H[0, 1]
    if not math.isfinite(J):
        J = np.inf
    return J, gr, H


# ================================================================ prepared problem
class PredictionProblem:
    """The prediction models prepared for one decision time: the ideal trajectories
    resampled over the horizon and the foot modifications set up.

    trajectories: the ideal motion in T. t_s: start of the horizon (the current time) [s].
    horizon_s: length (clipped to the data). step: the modified step (None: no foot is
    modified, ΔL has no effect). offsets: the current modification state of both feet.
    disturbance_torque_Nm: constant extra torque (x, y) on φ over the horizon.
    inclination_rad, inclination_rate_rad_per_s: (φ_x, φ_y) and their rates at t_s, for the
    landing compensation (:func:`landing_compensation_angles`). planar_axes: the directions
    (0 x, 1 y) whose planar model is prepared (the others cannot be evaluated; the spatial
    model is always available).
    """

    def __init__(self, trajectories: PredictionTrajectories, t_s: float, horizon_s: float,
                 config: PredictionModelConfig, step: StepChoice | None = None,
                 offsets: FootOffsets | None = None,
                 disturbance_torque_Nm: tuple[float, float] = (0.0, 0.0),
                 inclination_rad: tuple[float, float] = (0.0, 0.0),
                 inclination_rate_rad_per_s: tuple[float, float] = (0.0, 0.0),
                 planar_axes: tuple[int, ...] = (0, 1)) -> None:
        tr = trajectories
        axes_mask = 0
        for ax in planar_axes:
            if ax not in (0, 1):
                raise ValueError(f"PredictionProblem: planar axis must be 0 or 1, got {ax!r}")
            axes_mask |= 1 << ax
        self.planar_axes = tuple(sorted(set(planar_axes)))
        if not math.isfinite(t_s):
            raise ValueError(f"PredictionProblem: t_s is not finite: {t_s}")
        dt = float(config.dt_s)
        span = min(float(horizon_s), tr.t_end_s - t_s)
        self.n_steps = max(1, int(math.floor(span / dt + 1e-9)))
        self.dt_s = dt
        self.t_s = float(t_s)
        self.config = config
        self.trajectories = tr
        self.step = step
        self.method = _INTEGRATORS[config.integrator]
        n_half = 2 * self.n_steps + 1
        off = FootOffsets() if offsets is None else offsets
        self.mod_foot = -1 if step is None else int(step.foot)
        wx, wy = config.landing_compensation
        phi_x, phi_y = inclination_rad
        rate_x, rate_y = inclination_rate_rad_per_s
        # the swing feet land where planned on the tilted robot (the controller's landing
        # compensation, :func:`landing_compensation_angles`): the stage samples are rotated
        phi = (wx * float(phi_x), wy * float(phi_y))
        rate = (wx * float(rate_x), wy * float(rate_y))
        if not all(map(math.isfinite, phi + rate)):
            raise ValueError("PredictionProblem: inclination or rate is not finite")
        self.mod, self.base, self.basis, S, G, self.crot, self.D = _planar_problem_data(
            float(tr.t_s[0]), tr.dt_s, tr.r_T, tr.v_T, tr.a_T, tr.ground_z_T, tr.swing_table,
            self.t_s, dt, n_half, np.asarray(off.position, dtype=float),
            np.asarray(off.velocity, dtype=float), np.asarray(off.acceleration, dtype=float),
            np.asarray(off.target, dtype=float), np.asarray(off.t_end_s, dtype=float),
            self.mod_foot, -math.inf if step is None else float(step.t_liftoff_s),
            math.inf if step is None else float(step.t_touchdown_s), np.array(phi),
            np.array(rate), float(config.landing_max_rotation_rad),
            float(config.landing_leak_time_constant_s), float(tr.m_body_kg),
            float(tr.m_foot_kg), axes_mask)
        self._S = (S, G)
        k_c, d_c = config.contact()
        self._k_c, self._gravity = k_c, float(config.gravity_m_per_s2)  # as in par
        kp, kd, tm = (config.stabilizer_kp_Nm_per_rad, config.stabilizer_kd_Nms_per_rad,
                      config.stabilizer_max_torque_Nm)
        self.par = np.array([tr.m_body_kg, tr.m_foot_kg, k_c, d_c, config.gravity_m_per_s2,
                             1.0 if config.bilateral_contacts else 0.0,
                             kp[0], kd[0], tm[0], kp[1], kd[1], tm[1],
                             float(disturbance_torque_Nm[0]), float(disturbance_torque_Nm[1])])

    def _stage_samples(self):
        """Resampled trajectories (S, G) at the half steps, with the landing compensation
        (the spatial model's inputs)."""
        return self._S

    @property
    def times_s(self) -> np.ndarray:
        """(n_steps + 1,) times of the simulated states [s]."""
        return self.t_s + self.dt_s * np.arange(self.n_steps + 1)

    def static_sinkage_m(self, n_contacts: int = 2) -> float:
        """z of the static equilibrium standing on ``n_contacts`` feet: −M g / (n k_c)."""
        return -self.trajectories.total_mass_kg * self._gravity / (n_contacts * self._k_c)

    def simulate_planar(self, axis: int, z0, dL: float = 0.0) -> np.ndarray:
        """States (n_steps + 1, 4) [z, φ, ż, φ̇] of the planar model in direction ``axis``
        (0 x, 1 y) from z0 with the modified foot's target ``dL`` [m]."""
        self._check_axis(axis)
        x0 = _state(z0, 4)
        return _simulate_planar(x0, int(axis), float(dL), self.D, self.par, self.dt_s,
                                self.n_steps, self.method)

    def simulate_spatial(self, z0, dL=(0.0, 0.0)) -> np.ndarray:
        """States (n_steps + 1, 6) [z, φx, φy, ż, φ̇x, φ̇y] of the spatial model."""
        x0 = _state(z0, 6)
        S, G = self._stage_samples()
        return _simulate_spatial(x0, float(dL[0]), float(dL[1]), S, G, self.base,
                                 self.basis, self.mod_foot, self.par, self.dt_s, self.n_steps,
                                 self.method, self.crot)

    def planar_eval(self, axis: int, z0, dL: float, zref, Q, Sz, sp: float,
                    want_derivatives: bool = True, h_fd: float = 1e-4):
        """(J, dJ/dΔL, d²J/dΔL² (Gauss-Newton)) of cost (4) for the planar model."""
        self._check_axis(axis)
        return _planar_eval(_state(z0, 4), int(axis), float(dL), float(h_fd),
                            bool(want_derivatives), self.D, self.par, self.dt_s, self.n_steps,
                            self.method, zref, Q, Sz, float(sp))

    def planar_costs(self, axis: int, z0, dLs, zref, Q, Sz, sp: float) -> np.ndarray:
        """Costs J of cost (4) for the planar model at each ΔL of ``dLs`` (one call)."""
        self._check_axis(axis)
        return _planar_costs(_state(z0, 4), int(axis), np.ascontiguousarray(dLs, dtype=float),
                             self.D, self.par, self.dt_s, self.n_steps, self.method, zref, Q,
                             Sz, float(sp))

    def planar_newton(self, axis: int, z0, dL0: float, lo: float, hi: float, zref, Q, Sz,
                      sp: float, max_iter: int = 5, tol: float = 1e-4,
                      max_step: float = 0.15, h_fd: float = 1e-4,
                      max_evaluations: int | None = None, jump_cost: float = math.inf):
        """Gauss-Newton on ΔL in [lo, hi]: (ΔL, J, dJ/dΔL, d²J/dΔL², iterations,
        cost evaluations, jumped), with at most ``max_evaluations`` cost evaluations
        (None: no limit but the iterations'). jumped: the cost at dL0 is above
        ``jump_cost``; then only that cost was computed (the gradient and curvature are
        NaN)."""
        self._check_axis(axis)
        n_max = 1 << 30 if max_evaluations is None else max(1, int(max_evaluations))
        dL, J, g, H, it, ne, jumped = _gn_planar(
            _state(z0, 4), int(axis), float(dL0), float(lo), float(hi), int(max_iter), n_max,
            float(jump_cost), float(tol), float(max_step), float(h_fd), self.D, self.par,
            self.dt_s, self.n_steps, self.method, zref, Q, Sz, float(sp))
        return float(dL), float(J), float(g), float(H), int(it), int(ne), bool(jumped)

    def _check_axis(self, axis: int) -> None:
        if axis not in self.planar_axes:
            raise ValueError(f"PredictionProblem: the planar model of axis {axis!r} was not "
                             f"prepared (planar_axes={self.planar_axes})")

    def spatial_eval(self, z0, dL, zref, Q, Sz, Sp, want_derivatives: bool = True,
                     h_fd: float = 1e-4):
        """(J_s, gradient (2,), Gauss-Newton Hessian (2, 2)) of cost (14) without penalty."""
        return _spatial_eval(_state(z0, 6), float(dL[0]), float(dL[1]), float(h_fd),
                             bool(want_derivatives), *self._stage_samples(), self.base,
                             self.basis,
                             self.mod_foot, self.par, self.dt_s, self.n_steps, self.method,
                             zref, Q, Sz, Sp, self.crot)


def _state(z0, n: int) -> np.ndarray:
    x = np.asarray(z0, dtype=float)
    if x.ndim != 1:
        x = x.reshape(-1)
    if x.shape[0] != n:
        raise ValueError(f"initial state must have {n} entries, got {x.shape[0]}")
    if not all(map(math.isfinite, x.tolist())):  # (np.isfinite costs more on 4 numbers)
        raise ValueError(f"initial state contains NaN or inf: {x}")
    return np.ascontiguousarray(x)
