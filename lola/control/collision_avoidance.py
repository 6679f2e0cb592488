"""Reactive collision avoidance in local control (paper 3.2 and 4.5), self-collision part.

Local control modifies the adapted motion ``w_ad,k`` before the inverse kinematics: the
swing foot's target pose (all six DoF, paper 4.5) is offset so that the legs move apart
when they come close, while the CoM, the upper body and the stance foot keep their
targets (the IK tracks the real CoM, so the offset does not disturb the balance).

Mechanism, each control cycle during a swing:

1. The cost is the IK's self-collision cost over all left-right leg SSV pairs (thigh,
   shank, foot, toe): ``H = sum_k ((d_act - d_k) / d_act)^2`` for the pairs closer than
   ``d_act = VelocityIKConfig.collision_activation_m``
   (:func:`lola.control.nullspace.collision_cost`), evaluated on the IK's internal model
   at q_d.
2. Its gradient with respect to the swing foot's task coordinates, through the IK's
   minimum-norm map (``dH/dx = (J^+)^T dH/dv``,
   :meth:`lola.control.inverse_kinematics.VelocityIK.collision_task_gradient`), gives
   the offset ``delta* = -K dH/dx``: K per axis of the swing foot's heading frame (foot
   yaw; roll, pitch, yaw, forward, lateral, up), each axis clipped to a bound.
3. ``delta*`` is smoothed by a critically damped second-order filter (time constant
   ``time_constant_s``) and multiplied by a swing window ``w(s)``: 0 just after
   lift-off, rising smoothly (quintic) to 1, 1 in the middle of the swing, back to 0 a
   little before touch-down (:func:`swing_window`). The offset and its rate are therefore
   zero around lift-off and touch-down: the stance foot is never moved and the swing foot
   lands on the planned foothold even if it lands a little early (footholds are planned
   and checked elsewhere).
4. The modified target gets the offset added to the swing foot's pose (position plus a
   world-frame rotation vector applied on the left) and its rate to the foot's velocity.

With no pair closer than ``d_act`` the gradient is zero and the offset decays to zero;
between swings (double support, standing) it is zero. The offset acts through feedback
(each cycle sees q_d with the previous offset applied): at steady state it balances the
repulsion ``-K dH/dx`` against the remaining closeness, like a spring.

Switch: the mechanism is on when ``CollisionAvoidanceConfig.enabled`` and the IK's
``w_collision > 0`` (``w_collision = 0`` switches off all self-collision avoidance: this
swing-foot part and the IK's nullspace term). Obstacle avoidance fits the same
mechanism: more pairs (swing leg vs. obstacle SSVs) in the same cost.

Units: m, rad, s. Offsets and gradients in W unless stated.
"""

from dataclasses import dataclass, field
import math
from typing import NamedTuple

from numba import njit
import numpy as np

from lola.control.ik_kernels import point_distance_gradients, task_change_yield
from lola.planning.types import SIDES, FootState, TaskSpaceSample
from lola.rotations import rotation_vector_to_matrix_kernel

_NO_GRADIENT = np.zeros(6)
#: E without obstacles, as SelfCollisionAvoidance passes obstacles to the IK.
_NO_OBSTACLES = (np.zeros((0, 3, 3)), np.zeros(0, np.int64), np.zeros(0),
                 np.zeros(0, np.int64), 0)
#: [offset (6), offset rate (6), lift-off time of the swing it belongs to (1)]; offset
#: and rate in W as [rotation vector (3), position (3)].
STATE_SIZE = 13


@dataclass
class CollisionAvoidanceConfig:
    """Self-collision avoidance of the swing foot (see the module docstring).

    enabled: switch (it also needs the IK's ``w_collision > 0``).
    gain: K per heading-frame axis [roll, pitch, yaw (rad^2), forward, lateral, up (m^2)]
    per unit of the cost gradient.
    max_offset: bound per heading-frame axis [rad, rad, rad, m, m, m].
    time_constant_s: time constant of the critically damped offset filter.
    delay_share: share of the swing time after lift-off with the window still 0 (the real
    foot may leave the ground a little late).
    ramp_in_share: share of the swing time over which the window then rises to 1.
    ramp_out_share: share of the swing time over which it falls back to 0, ending
    ``early_share`` before touch-down (the real foot may land a little early, and the
    sole must be on its foothold when it does).
    obstacles, obstacle_activation_m, obstacle_gain, obstacle_max_offset: the swing leg
    against E's obstacles (module docstring).
    """

    enabled: bool = True
    gain: list[float] = field(default_factory=lambda: [
        0.004, 0.0, 0.004, 0.0, 0.0015, 0.0])
    max_offset: list[float] = field(default_factory=lambda: [
        0.08, 0.05, 0.12, 0.02, 0.03, 0.02])
    time_constant_s: float = 0.03
    delay_share: float = 0.05
    ramp_in_share: float = 0.15
    ramp_out_share: float = 0.25
    early_share: float = 0.1
    #: Obstacle avoidance (paper 4.5): the swing leg's SSVs against E's obstacles join
    #: the cost (same form, activation ``obstacle_activation_m`` [m]) with their own gain
    #: and bounds per heading-frame axis (as ``gain``, ``max_offset``), mostly upward.
    obstacles: bool = True
    obstacle_activation_m: float = 0.08
    obstacle_gain: list[float] = field(default_factory=lambda: [
        0.004, 0.004, 0.004, 0.003, 0.004, 0.004])
    obstacle_max_offset: list[float] = field(default_factory=lambda: [
        0.1, 0.1, 0.1, 0.04, 0.06, 0.08])


class SwingPhase(NamedTuple):
    """The swing in progress: foot ("right"/"left"), lift-off and touch-down times [s]."""

    foot: str
    t_liftoff_s: float
    t_touchdown_s: float


def swing_phase(motion, t_s: float) -> SwingPhase | None:
    """The swing of ``motion`` (an IdealMotion) at t_s, or None in double support."""
    _, k, _, swing = motion.gait_phase(t_s)
    if swing is None or not 0 <= k < len(motion.step_liftoff_times_s):
        return None
    return SwingPhase(swing, float(motion.step_liftoff_times_s[k]),
                      float(motion.step_end_times_s[k]))


def _smoothstep(x: float) -> tuple[float, float]:
    """Quintic 10x^3 - 15x^4 + 6x^5 on [0, 1] (clipped) and its derivative."""
    x = min(1.0, max(0.0, x))
    return x * x * x * (10.0 + x * (-15.0 + 6.0 * x)), 30.0 * x * x * (1.0 - x) ** 2


def swing_window(swing: SwingPhase, t_s: float, config: "CollisionAvoidanceConfig"
                 ) -> tuple[float, float]:
    """(w, dw/dt [1/s]) of the swing window: 0 until ``delay_share`` of the swing, rising
    (quintic) over ``ramp_in_share``, 1, falling over ``ramp_out_share`` to 0 at
    ``early_share`` before touch-down, 0 after; C2."""
    T = swing.t_touchdown_s - swing.t_liftoff_s
    if not T > 0.0:
        return 0.0, 0.0
    s = (t_s - swing.t_liftoff_s) / T
    s_in, s_out = config.delay_share, 1.0 - config.early_share
    if s <= s_in or s >= s_out:
        return 0.0, 0.0
    r_in, r_out = config.ramp_in_share, config.ramp_out_share
    w_in, dw_in = _smoothstep((s - s_in) / r_in) if r_in > 0 else (1.0, 0.0)
    w_out, dw_out = _smoothstep((s_out - s) / r_out) if r_out > 0 else (1.0, 0.0)
    dw = 0.0
    if r_in > 0:
        dw += dw_in / (r_in * T) * w_out
    if r_out > 0:
        dw -= dw_out / (r_out * T) * w_in
    return w_in * w_out, dw


def heading_rotation(R_WS: np.ndarray) -> np.ndarray:
    """R_WH: the yaw of the foot's x axis as a rotation about z (heading frame H)."""
    yaw = math.atan2(R_WS[1, 0], R_WS[0, 0])
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def offset_target(grad_W: np.ndarray, R_WH: np.ndarray, gain: np.ndarray,
                  bound: np.ndarray) -> np.ndarray:
    """delta* (6,) in W [rotation vector, position] = -K dH/dx, K and the bounds per
    heading-frame axis. grad_W: dH/dx of the swing foot (6,) [rotation (1/rad), position
    (1/m)] in W."""
    g_H = (grad_W.reshape(2, 3) @ R_WH).reshape(6)  # R_WH^T g per block
    d_H = np.clip(-gain * g_H, -bound, bound).reshape(2, 3)
    return (d_H @ R_WH.T).reshape(6)


def apply_offset(target: TaskSpaceSample, foot: str, offset: np.ndarray,
                 rate: np.ndarray) -> TaskSpaceSample:
    """The target with ``offset`` (6,) [rotation vector, position] added to the pose of
    ``foot`` (rotation on the left, in W) and ``rate`` (6,) to its twist."""
    f = target.feet[foot]
    feet = dict(target.feet)
    R_WS = rotation_vector_to_matrix_kernel(offset[0:3]) @ f.R_WS
    feet[foot] = FootState(f.p_WS + offset[3:6], R_WS, f.v_WS + rate[3:6], f.w_WS + rate[0:3],
                           f.in_contact)
    t = target  # dataclasses.replace, spelled out (it is per control cycle)
    return TaskSpaceSample(t.t_s, t.p_WCoM, t.v_WCoM, t.R_WB, t.w_WB, feet, t.p_WCoP_ref,
                           t.support, t.step_index, t.phase, t.extras)


@njit(cache=True, nogil=True)
def _filter_step(x, goal, om, dt):
    """Critically damped second-order filter of the offset x[0:6] (rate x[6:12]) toward
    goal, one semi-implicit Euler step, in place."""
    for i in range(6):
        x[6 + i] += dt * (om * om * (goal[i] - x[i]) - 2.0 * om * x[6 + i])
        x[i] += dt * x[6 + i]


@njit(cache=True, nogil=True)
def _goal_offset(goal, grad_S, c, s, gain, bound):
    """goal += :func:`offset_target` (grad_S, heading cos c / sin s, gain, bound)."""
    for a in (0, 3):
        gx = c * grad_S[a] + s * grad_S[a + 1]  # R_WH^T g
        gy = -s * grad_S[a] + c * grad_S[a + 1]
        gz = grad_S[a + 2]
        dx = min(max(-gain[a] * gx, -bound[a]), bound[a])
        dy = min(max(-gain[a + 1] * gy, -bound[a + 1]), bound[a + 1])
        dz = min(max(-gain[a + 2] * gz, -bound[a + 2]), bound[a + 2])
        goal[a] += c * dx - s * dy  # R_WH d
        goal[a + 1] += s * dx + c * dy
        goal[a + 2] += dz


@njit(cache=True, nogil=True)
def _offset_cycle(x, grad_S, R_WS, gain, bound, om, dt, w, dw, limits_on, L, J, r, q, qj_idx,
                  vj_idx, lower, upper, band, grad_O, gain_O, bound_O, obstacles_on):
    """The numerical part of :meth:`SelfCollisionAvoidance.update`: the goal offset
    (:func:`offset_target` of the self-collision gradient grad_S, plus that of the
    obstacle gradient grad_O with its own gain and bounds when ``obstacles_on``), its
    growth limited by the joint-limit bands (``VelocityIK.limit_yield``), one filter step
    (:func:`_filter_step`) on x in place, then (applied offset, applied rate) =
    (w x, w xdot + dw x)."""
    yaw = math.atan2(R_WS[1, 0], R_WS[0, 0])
    c, s = math.cos(yaw), math.sin(yaw)
    goal = np.zeros(6)
    _goal_offset(goal, grad_S, c, s, gain, bound)
    if obstacles_on:
        _goal_offset(goal, grad_O, c, s, gain_O, bound_O)
    if limits_on:
        step = np.zeros(J.shape[0])
        moved = False
        for i in range(6):
            step[r + i] = goal[i] - x[i]
            moved = moved or step[r + i] != 0.0
        if moved:
            f = task_change_yield(L, J, step, q, qj_idx, vj_idx, lower, upper, band)
            for i in range(6):
                goal[i] = x[i] + f * (goal[i] - x[i])
    _filter_step(x, goal, om, dt)
    applied = np.empty(6)
    applied_rate = np.empty(6)
    for i in range(6):
        applied[i] = w * x[i]
        applied_rate[i] = w * x[6 + i] + dw * x[i]
    return applied, applied_rate


@dataclass
class CollisionAvoidanceDiagnostics:
    """Last cycle: offset (6,) applied [rad, m] in W, window value, smallest leg SSV
    distance [m] (NaN when not evaluated), whether the mechanism is active."""

    offset: np.ndarray = field(default_factory=lambda: np.zeros(6))
    window: float = 0.0
    min_leg_distance_m: float = math.nan
    #: The swing leg's smallest distance to an obstacle of E [m] (NaN when not evaluated).
    min_obstacle_distance_m: float = math.nan
    active: bool = False


class SelfCollisionAvoidance:
    """The swing foot's reactive self-collision avoidance (module docstring).

    ik: the VelocityIK whose internal model (at its current q_d) gives the distances and
    the gradient; config: the mechanism's parameters. The filter state is an explicit
    vector (:data:`STATE_SIZE`) so that a Drake system can hold it as discrete state.
    """

    def __init__(self, config: CollisionAvoidanceConfig, ik) -> None:
        self.config = config
        self.ik = ik
        self._gain = np.asarray(config.gain, dtype=float).reshape(6)
        self._bound = np.asarray(config.max_offset, dtype=float).reshape(6)
        self._gain_O = np.asarray(config.obstacle_gain, dtype=float).reshape(6)
        self._bound_O = np.asarray(config.obstacle_max_offset, dtype=float).reshape(6)
        if any(np.any(~(a >= 0)) for a in (self._gain, self._bound, self._gain_O,
                                             self._bound_O)):
            raise ValueError("collision avoidance gains and max offsets must be >= 0")
        if not (math.isfinite(config.obstacle_activation_m)
                and config.obstacle_activation_m > 0):
            raise ValueError("collision avoidance obstacle_activation_m must be > 0")
        self._environment_key = None
        self._obstacles = _NO_OBSTACLES
        if not config.time_constant_s > 0:
            raise ValueError("collision avoidance time_constant_s must be > 0")
        shares = (config.delay_share, config.ramp_in_share, config.ramp_out_share,
                  config.early_share)
        if not (min(shares) >= 0.0 and sum(shares) <= 1.0):
            raise ValueError("collision avoidance window shares must be >= 0, sum <= 1")
        self.diagnostics = CollisionAvoidanceDiagnostics()

    def warm_up(self) -> None:
        """Load this mechanism's compiled kernels from numba's cache now, with the IK's own
        arrays (the types of the run): lazily, they loaded in the first swing's cycle,
        which then took 22-24 ms instead of about 0.5. Changes no state (the IK's factor of J J^T
        at its q_d is what its next cycle computes anyway)."""
        from lola.control.ik_kernels import task_gradient

        ik = self.ik
        L, J = ik._jjt(), ik._kinematics()[1]
        grad = task_gradient(L, J, np.zeros(J.shape[1]))
        _offset_cycle(np.zeros(STATE_SIZE), grad[6:12], np.eye(3), self._gain, self._bound,
                      1.0, 1e-3, 0.0, 0.0, ik.config.w_limits > 0.0, L, J, 6, ik._q, ik._qj,
                      ik._vj, ik._lower, ik._upper, ik._band, np.zeros(6), self._gain_O,
                      self._bound_O, False)
        rotation_vector_to_matrix_kernel(np.zeros(3))
        if self.config.obstacles:  # the obstacle kernels: a box far below, no pair active
            from lola.world.environment import EnvironmentModel, box_obstacle

            self.set_environment(EnvironmentModel([box_obstacle(0, [0, 0, -5], [1, 1, 1])]))
            ik.obstacle_task_gradient("right", self._obstacles, self.config.obstacle_activation_m)
            point_distance_gradients(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0, np.int64),
                                     ik._ssv_origin_W, ik._body_Jw, ik._body_Jv)
            self.set_environment(None)

    @property
    def obstacles(self) -> tuple:
        """E's obstacles as :meth:`VelocityIK.obstacle_task_gradient` takes them."""
        return self._obstacles

    def set_environment(self, environment) -> None:
        """E's obstacles (an :class:`lola.world.environment.EnvironmentModel`, or None for
        none) for the obstacle part; a no-op for the model and version already set."""
        key = None if environment is None else (id(environment), environment.version)
        if key == self._environment_key:
            return
        self._environment_key = key
        obstacles = () if environment is None else environment.obstacles
        n = sum(len(o.ssvs) for o in obstacles)
        if n == 0:
            self._obstacles = _NO_OBSTACLES
            return
        packed = environment.packed()  # the obstacles' SSVs first, then surface edges
        owner = np.repeat(np.arange(len(obstacles), dtype=np.int64),
                          [len(o.ssvs) for o in obstacles])
        self._obstacles = (np.ascontiguousarray(packed.points_m[:n]),
                           np.ascontiguousarray(packed.kind[:n], dtype=np.int64),
                           np.ascontiguousarray(packed.radius_m[:n]), owner, len(obstacles))

    @property
    def active(self) -> bool:
        """On: enabled and the IK's collision weight positive."""
        return bool(self.config.enabled and self.ik.config.w_collision > 0.0)

    @staticmethod
    def initial_state() -> np.ndarray:
        s = np.zeros(STATE_SIZE)
        s[12] = math.nan
        return s

    def update(self, state: np.ndarray, target: TaskSpaceSample, swing: SwingPhase | None,
               t_s: float, dt_s: float) -> tuple[np.ndarray, TaskSpaceSample]:
        """One cycle: (new state, modified target). The IK must hold the q_d of this cycle
        (before its step). Off, or between swings: the target unchanged, the state zero."""
        diag = self.diagnostics
        diag.active = self.active
        diag.window = 0.0
        diag.offset = np.zeros(6)
        diag.min_leg_distance_m = math.nan
        diag.min_obstacle_distance_m = math.nan
        if not diag.active or swing is None or swing.foot not in SIDES:
            return self.initial_state(), target
        x = np.array(state, dtype=float).reshape(STATE_SIZE)
        if x[12] != swing.t_liftoff_s:  # a new swing: start from rest
            x[:] = 0.0
            x[12] = swing.t_liftoff_s
        w, dw = swing_window(swing, t_s, self.config)
        diag.window = w
        T = swing.t_touchdown_s - swing.t_liftoff_s
        if w <= 0.0 and t_s >= swing.t_liftoff_s + (1.0 - self.config.early_share) * T:
            return x, target  # closed until touch-down: the offset is not needed any more
        grad, d_min = self.ik.collision_task_gradient()
        diag.min_leg_distance_m = d_min
        r = 6 + 6 * SIDES.index(swing.foot)
        ik = self.ik
        grad_O, obstacles_on = _NO_GRADIENT, False
        if self.config.obstacles and self._obstacles[4] > 0:
            g, diag.min_obstacle_distance_m = ik.obstacle_task_gradient(
                swing.foot, self._obstacles, self.config.obstacle_activation_m)
            if np.any(g[r:r + 6]):
                grad_O, obstacles_on = g[r:r + 6].copy(), True
        applied, applied_rate = _offset_cycle(
            x, grad[r:r + 6], target.feet[swing.foot].R_WS, self._gain, self._bound,
            1.0 / self.config.time_constant_s, dt_s, w, dw, ik.config.w_limits > 0.0,
            ik._jjt(), ik._kinematics()[1], r, ik._q, ik._qj, ik._vj, ik._lower, ik._upper,
            ik._band, grad_O, self._gain_O, self._bound_O, obstacles_on)
        if w <= 0.0 or not (np.any(applied) or np.any(applied_rate)):
            return x, target
        diag.offset = applied
        return x, apply_offset(target, swing.foot, applied, applied_rate)
