"""Ideal motion planning (paper 3.2): walking parameters p_wp -> ideal task-space
trajectories w_id(t), CoP reference and gait phase, on a three-mass model.

Timing convention (all times in s, absolute simulation time):

- ``[t0, t0 + T_init)``: initial phase, double support, ``step_index = -1``. For a
  standing start (no ``initial_com_state``) ``T_init = options.standing_phase_s``
  (default 1.0 s): the robot stands with the CoP reference between the feet and
  shifts its weight (see "start and stop" below). When continuing a walk
  (``initial_com_state`` given) ``T_init`` defaults to 0.
- step k (``steps[k]``, duration ``T_k = steps[k].step_time_s``) starts at
  ``step_start_times_s[k]`` with a double-support phase of ``ratio * T_k``
  (``ratio = double_support_ratio``) in which the CoP reference moves linearly from the
  previous stance foot to the stance foot of step k (the foot that is not
  ``steps[k].foot``); then single support on that stance foot while the swing foot
  ``steps[k].foot`` moves from its lift-off pose to ``steps[k]`` (see
  :mod:`lola.planning.swing`). Step k+1 starts when step k ends.
- after the last step: final phase of ``options.final_phase_s`` (default 2.0 s), double
  support, ``step_index = len(steps)``; the CoP reference moves to the middle of the feet
  in ``options.final_shift_s`` and stays there; the CoM comes to rest over it. After
  ``t_end_s`` the final pose is held with zero velocity.

CoP reference points on a foot are at ``cop_offset_x_m`` ahead of the sole origin
(along the foot's x); in single support the CoP moves from ``-cop_heel_to_toe_m / 2``
to ``+cop_heel_to_toe_m / 2`` about that point. For a standing start the walk starts
from the middle of the feet; when continuing, from the end point of the previous
single support, which is assumed to have been on ``steps[0].foot`` (alternating feet;
with no steps at all, from the middle of the feet).

CoM: the upper-body point mass of the three-mass model (:mod:`lola.planning.three_mass`)
has a height ``z_b(t) = z_ground(t) + offset`` with the offset chosen so that the whole
CoM is ``com_height_m`` above the ground when both feet stand on it, and
``z_ground(t)`` blending (minimum jerk) from the previous stance sole height to the new
one over each step (constant on flat ground); down onto lower ground, over the step's
single support only, so that the CoM is still high while the trailing foot stands on the
higher ground (lowered earlier, that ankle's dorsiflexion reaches its limit at lift-off).
Its horizontal trajectory minimises, over the whole horizon, the squared difference
between the model ZMP and the CoP reference plus a small jerk cost, with the final state
at rest over the final feet (finite-horizon preview control, Kajita 2003, with the feet's
ZMP contribution as a known term). The
ZMP is taken on the horizontal plane at the CoP reference's height.

Start and stop: from rest, a CoM cannot follow a CoP reference that starts walking
without anticipation (the divergent component of the motion must be prepared). In the
initial phase and in the settling part of the final phase the CoP reference therefore
gets smooth, zero-ended sin^2 bumps (at most a few cm, inside the support polygon)
whose amplitudes are chosen by least squares so that the model ZMP follows the
reference everywhere; this is the anticipatory weight shift of gait initiation.
Disable with ``options.consistent_start_stop = False``.

Replanning once per physical step: call :func:`plan_ideal_motion` at a step start
(both feet on the ground) with the feet where they are, the remaining/new steps,
``t0_s`` = that time and ``initial_com_state = previous.upper_body_state(t0_s)``.
"""

from __future__ import annotations

from bisect import bisect_right
from dataclasses import dataclass
import logging
import math

import numpy as np
from numba import njit

from lola.geometry.min_jerk import blend
from lola.geometry.polygon import ConvexPolygon
from lola.planning.swing import (
    MAX_HEEL_LIFT_DEG, heel_lift, max_swing_pitch_rad, swing_pitch, swing_trajectory)
from lola.planning.three_mass import GRAVITY_M_PER_S2, ThreeMassModel, track_zmp_lq
from lola.planning.types import (
    SIDES,
    FootState,
    Footstep,
    TaskSpaceSample,
    WalkingParameters,
    other_side,
)
from lola.robot.parameters import ANKLE_FROM_HEEL_M, FOOT_LENGTH_M, FOOT_OUTLINE_M

logger = logging.getLogger(__name__)

#: Largest heel-first lift (WalkingParameters.heel_lift_rad, Footstep.heel_lift_rad) [rad].
MAX_HEEL_LIFT_RAD = math.radians(MAX_HEEL_LIFT_DEG)

__all__ = [
    "FootTrajectory",
    "IdealMotion",
    "IdealMotionOptions",
    "UpperBodyState",
    "plan_ideal_motion",
]


@dataclass(frozen=True)
class IdealMotionOptions:
    """Settings of ideal motion planning (times s, lengths m).

    standing_phase_s: initial standing/weight-shift phase for a standing start.
    final_phase_s: final double support after the last step (settling).
    final_shift_s: time within the final phase in which the CoP reference moves to the
    middle of the feet. cop_offset_x_m: CoP reference point ahead of the sole origin along
    the foot x (0.04 is the foot centre). cop_heel_to_toe_m: CoP travel along the foot in
    single support. swing_apex_share: share of the swing time at which the apex is
    reached. zmp_weight (1/m^2) and jerk_weight_s6 (s^6/m^2): LQ cost weights.
    final_weights: terminal weights on the upper-body (position, velocity, acceleration).
    consistent_start_stop: add the start/stop weight-shift bumps (module docstring).
    """

    standing_phase_s: float = 1.0
    #: Length of the anticipatory weight shift at the end of the standing phase (s).
    start_shift_s: float = 1.0
    final_phase_s: float = 2.0
    final_shift_s: float = 0.4
    cop_offset_x_m: float = FOOT_LENGTH_M / 2 - ANKLE_FROM_HEEL_M  # the foot centre
    cop_heel_to_toe_m: float = 0.0
    swing_apex_share: float = 0.5
    zmp_weight: float = 1.0
    jerk_weight_s6: float = 1e-10
    final_weights: tuple[float, float, float] = (1e6, 1e6, 1e4)
    consistent_start_stop: bool = True


@dataclass(frozen=True)
class UpperBodyState:
    """Horizontal state of the three-mass model's upper-body mass in W.

    p_xy (m), v_xy (m/s), a_xy (m/s^2; None: chosen by the planner), each (2,).
    """

    p_xy: np.ndarray
    v_xy: np.ndarray
    a_xy: np.ndarray | None = None


@dataclass(frozen=True)
class FootTrajectory:
    """Planned sole-frame trajectory of one foot on the planning grid (for plots).

    p_WS, v_WS, a_WS: (N+1, 3) position (m), velocity, acceleration in W. yaw_rad,
    yaw_rate_rad_per_s: (N+1,) unwrapped yaw and its rate. in_contact: (N+1,) planned
    stance. pitch_rad, pitch_rate_rad_per_s: (N+1,) pitch about the sole's y axis (toe
    down positive; nonzero only in the air, see ``lola.planning.swing.swing_pitch``). The
    sole orientation is R_z(yaw) R_y(pitch).
    """

    p_WS: np.ndarray
    v_WS: np.ndarray
    a_WS: np.ndarray
    yaw_rad: np.ndarray
    yaw_rate_rad_per_s: np.ndarray
    in_contact: np.ndarray
    pitch_rad: np.ndarray
    pitch_rate_rad_per_s: np.ndarray


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def _check_heel_lift(heel_lift_rad: float, where: str) -> None:
    if not (math.isfinite(heel_lift_rad) and 0.0 <= heel_lift_rad <= MAX_HEEL_LIFT_RAD):
        raise ValueError(f"{where}: heel_lift_rad must be in [0, {MAX_HEEL_LIFT_RAD:.3f}], "
                         f"got {heel_lift_rad}")


def _check_footstep(fs: Footstep, where: str) -> None:
    if not isinstance(fs, Footstep):
        raise ValueError(f"{where}: expected a Footstep, got {type(fs).__name__}")
    if fs.foot not in SIDES:
        raise ValueError(f"{where}: foot must be 'right' or 'left', got {fs.foot!r}")
    vals = (fs.x_m, fs.y_m, fs.z_m, fs.yaw_rad, fs.step_time_s)
    if not all(math.isfinite(float(v)) for v in vals):
        raise ValueError(f"{where}: non-finite value in {fs}")
    if fs.swing_height_m is not None and not (
        math.isfinite(fs.swing_height_m) and fs.swing_height_m >= 0.0
    ):
        raise ValueError(f"{where}: swing_height_m must be >= 0, got {fs.swing_height_m}")
    if fs.heel_lift_rad is not None:
        _check_heel_lift(fs.heel_lift_rad, where)
    if fs.swing_apex_share is not None and not 0.0 < fs.swing_apex_share < 1.0:
        raise ValueError(f"{where}: swing_apex_share must be in (0, 1), got "
                         f"{fs.swing_apex_share}")
    if not (math.isfinite(fs.swing_hold_share) and 0.0 <= fs.swing_hold_share < 1.0):
        raise ValueError(f"{where}: swing_hold_share must be in [0, 1), got "
                         f"{fs.swing_hold_share}")


def _validate(params: WalkingParameters, t0_s: float, dt_s: float,
              opts: IdealMotionOptions, t_init: float) -> None:
    if not isinstance(params, WalkingParameters):
        raise ValueError(f"plan_ideal_motion: expected WalkingParameters, got {type(params)}")
    if not (math.isfinite(t0_s) and math.isfinite(dt_s) and 0.0 < dt_s <= 0.05):
        raise ValueError(f"plan_ideal_motion: need finite t0_s and 0 < dt_s <= 0.05, got "
                         f"{t0_s}, {dt_s}")
    _check_footstep(params.initial_right, "initial_right")
    _check_footstep(params.initial_left, "initial_left")
    if params.initial_right.foot != "right" or params.initial_left.foot != "left":
        raise ValueError("plan_ideal_motion: initial_right/initial_left must be the right/left "
                         "foot")
    r = params.double_support_ratio
    if not (math.isfinite(r) and 0.0 < r < 1.0):
        raise ValueError(f"plan_ideal_motion: double_support_ratio must be in (0, 1), got {r}")
    if not (math.isfinite(params.com_height_m) and params.com_height_m > 0.0):
        raise ValueError(f"plan_ideal_motion: com_height_m must be > 0, got "
                         f"{params.com_height_m}")
    if not (math.isfinite(params.swing_height_m) and params.swing_height_m >= 0.0):
        raise ValueError(f"plan_ideal_motion: swing_height_m must be >= 0, got "
                         f"{params.swing_height_m}")
    _check_heel_lift(params.heel_lift_rad, "plan_ideal_motion")
    if not math.isfinite(params.swing_pitch_rad):
        raise ValueError(f"plan_ideal_motion: swing_pitch_rad must be finite, got "
                         f"{params.swing_pitch_rad}")
    for k, st in enumerate(params.steps):
        _check_footstep(st, f"steps[{k}]")
        if params.swing_pitch_rad != 0.0:
            h = params.swing_height_m if st.swing_height_m is None else st.swing_height_m
            lo, hi = max_swing_pitch_rad(h, FOOT_LENGTH_M - ANKLE_FROM_HEEL_M,
                                         ANKLE_FROM_HEEL_M)
            if not lo <= params.swing_pitch_rad <= hi:
                raise ValueError(
                    f"steps[{k}]: swing_pitch_rad {params.swing_pitch_rad} would put a sole "
                    f"corner below the ground (swing height {h} m allows [{lo:.3f}, "
                    f"{hi:.3f}] rad)")
        if not st.step_time_s > 0.0:
            raise ValueError(f"steps[{k}]: step_time_s must be > 0, got {st.step_time_s}")
        if min(r, 1.0 - r) * st.step_time_s < 2.0 * dt_s:
            raise ValueError(f"steps[{k}]: double or single support shorter than 2 dt_s "
                             f"({st.step_time_s} s, ratio {r}, dt {dt_s} s)")
    if not (math.isfinite(t_init) and t_init >= 0.0):
        raise ValueError(f"plan_ideal_motion: initial phase must be >= 0 s, got {t_init}")
    if not (opts.final_phase_s > 0.0 and 0.0 < opts.final_shift_s < opts.final_phase_s):
        raise ValueError("plan_ideal_motion: need 0 < final_shift_s < final_phase_s, got "
                         f"{opts.final_shift_s}, {opts.final_phase_s}")
    if opts.final_shift_s < 2.0 * dt_s:
        raise ValueError("plan_ideal_motion: final_shift_s shorter than 2 dt_s")
    if not 0.0 < opts.swing_apex_share < 1.0:
        raise ValueError(f"plan_ideal_motion: swing_apex_share must be in (0, 1), got "
                         f"{opts.swing_apex_share}")


def _as_upper_body_state(state) -> UpperBodyState:
    """Accept UpperBodyState, (p, v), (p, v, a) or an array of shape (2, 2) / (3, 2)."""
    if isinstance(state, UpperBodyState):
        parts = [state.p_xy, state.v_xy] + ([] if state.a_xy is None else [state.a_xy])
    else:
        try:
            parts = [np.asarray(p, dtype=float) for p in state]
        except (TypeError, ValueError) as err:
            raise ValueError(f"initial_com_state: not understood: {err}") from None
    arr = [np.asarray(p, dtype=float).reshape(-1) for p in parts]
    if len(arr) not in (2, 3) or any(a.shape != (2,) for a in arr):
        raise ValueError("initial_com_state: need (p_xy, v_xy[, a_xy]), each of shape (2,)")
    if not all(np.all(np.isfinite(a)) for a in arr):
        raise ValueError("initial_com_state: contains NaN or inf")
    return UpperBodyState(arr[0], arr[1], arr[2] if len(arr) == 3 else None)


@njit(cache=True, nogil=True)
def _sample_kernel(P, V, COP, t_rel, dt, out):
    """Interpolate the packed grid at t_rel (s after t0) into ``out`` (57,).

    P, V: (N+1, 14) positions and velocities [com(3), right p(3), right yaw, left p(3),
    left yaw, body yaw, right pitch, left pitch]: cubic Hermite for positions, linear for
    velocities; a sole's orientation is R_z(yaw) R_y(pitch). COP: (N+1, 3),
    linear. After the end the last row is held with zero velocity.
    out: com p(3) v(3), R_WB(9), w_WB(3), cop(3), right p(3) R(9) v(3) w(3), left (same).
    """
    n = P.shape[0] - 1
    hold = False
    if t_rel <= 0.0:
        i = 0
        s = 0.0
    elif t_rel >= n * dt:
        i = n - 1
        s = 1.0
        hold = True
    else:
        x = t_rel / dt
        i = int(x)
        if i > n - 1:
            i = n - 1
        s = x - i
    h00 = (1.0 + 2.0 * s) * (1.0 - s) * (1.0 - s)
    h10 = s * (1.0 - s) * (1.0 - s) * dt
    h01 = s * s * (3.0 - 2.0 * s)
    h11 = s * s * (s - 1.0) * dt
    pos = np.empty(14)
    vel = np.empty(14)
    for c in range(14):
        pos[c] = h00 * P[i, c] + h01 * P[i + 1, c] + h10 * V[i, c] + h11 * V[i + 1, c]
        if hold:
            vel[c] = 0.0
        else:
            vel[c] = (1.0 - s) * V[i, c] + s * V[i + 1, c]
    for k in range(3):
        out[k] = pos[k]
        out[3 + k] = vel[k]
        out[18 + k] = (1.0 - s) * COP[i, k] + s * COP[i + 1, k]
    # body orientation: yaw only
    c = math.cos(pos[11])
    sn = math.sin(pos[11])
    _rzy(c, sn, 1.0, 0.0, out, 6)
    out[15] = 0.0
    out[16] = 0.0
    out[17] = vel[11]
    for f in range(2):
        src = 3 + 4 * f
        dst = 21 + 18 * f
        for k in range(3):
            out[dst + k] = pos[src + k]
            out[dst + 12 + k] = vel[src + k]
        cy = math.cos(pos[src + 3])
        sy = math.sin(pos[src + 3])
        th = pos[12 + f]
        _rzy(cy, sy, math.cos(th), math.sin(th), out, dst + 3)
        # ω = yaw rate e_z + pitch rate (R_z(yaw) e_y)
        out[dst + 15] = -sy * vel[12 + f]
        out[dst + 16] = cy * vel[12 + f]
        out[dst + 17] = vel[src + 3]


@njit(cache=True, nogil=True)
def _rzy(cy, sy, cp, sp, out, o):
    """R_z(yaw) R_y(pitch) row-major into out[o:o + 9]."""
    out[o + 0] = cy * cp
    out[o + 1] = -sy
    out[o + 2] = cy * sp
    out[o + 3] = sy * cp
    out[o + 4] = cy
    out[o + 5] = sy * sp
    out[o + 6] = -sp
    out[o + 7] = 0.0
    out[o + 8] = cp


class IdealMotion:
    """The planned ideal motion w_id(t) on a uniform grid (module docstring for timing).

    Public arrays (grid of N+1 points, W frame, SI units): times_s, com_W and
    com_vel_W (whole-robot CoM), cop_ref_W (CoP reference), zmp_W (three-mass model ZMP),
    upper_body_W, upper_body_vel_W, upper_body_acc_W (upper-body point mass),
    body_yaw_rad, feet {"right": FootTrajectory, "left": ...}.
    """

    def __init__(self, *, params, model, options, t0_s, dt_s, times_s, step_start_times_s,
                 step_liftoff_times_s, step_end_times_s, final_phase_start_s, com_W, com_vel_W,
                 cop_ref_W, zmp_W, ub_states, ub_jerks, z_b, z_b_dot, body_yaw, body_yaw_rate,
                 feet):
        self.params: WalkingParameters = params
        self.model: ThreeMassModel = model
        self.options: IdealMotionOptions = options
        self.t0_s = float(t0_s)
        self.dt_s = float(dt_s)
        self.times_s = times_s
        self.t_end_s = float(times_s[-1])
        self.step_start_times_s = step_start_times_s
        self.step_liftoff_times_s = step_liftoff_times_s
        self.step_end_times_s = step_end_times_s
        self.final_phase_start_s = float(final_phase_start_s)
        self.com_W = com_W
        self.com_vel_W = com_vel_W
        self.cop_ref_W = cop_ref_W
        self.zmp_W = zmp_W
        self.upper_body_W = np.column_stack([ub_states[:, 0, :], z_b])
        self.upper_body_vel_W = np.column_stack([ub_states[:, 1, :], z_b_dot])
        self.upper_body_acc_W = ub_states[:, 2, :].copy()
        self._ub_states = ub_states
        self._ub_jerks = ub_jerks
        self.body_yaw_rad = body_yaw
        self.feet: dict[str, FootTrajectory] = feet
        fr, fl = feet["right"], feet["left"]
        self._P = np.ascontiguousarray(np.column_stack(
            [com_W, fr.p_WS, fr.yaw_rad, fl.p_WS, fl.yaw_rad, body_yaw, fr.pitch_rad,
             fl.pitch_rad]))
        self._V = np.ascontiguousarray(np.column_stack(
            [com_vel_W, fr.v_WS, fr.yaw_rate_rad_per_s, fl.v_WS, fl.yaw_rate_rad_per_s,
             body_yaw_rate, fr.pitch_rate_rad_per_s, fl.pitch_rate_rad_per_s]))
        self._COP = np.ascontiguousarray(cop_ref_W)
        # phase table: start times and (support, step_index, step_start, duration, swing)
        n = len(params.steps)
        t_init = step_start_times_s[0] - t0_s if n else final_phase_start_s - t0_s
        self._phase_t: list[float] = []
        self._phase_info: list[tuple] = []
        if t_init > 0.0:
            self._phase_t.append(self.t0_s)
            self._phase_info.append(("double", -1, self.t0_s, t_init, None))
        for k, st in enumerate(params.steps):
            start, lift = float(step_start_times_s[k]), float(step_liftoff_times_s[k])
            dur = float(step_end_times_s[k]) - start
            self._phase_t += [start, lift]
            self._phase_info.append(("double", k, start, dur, None))
            self._phase_info.append((other_side(st.foot), k, start, dur, st.foot))
        self._phase_t.append(self.final_phase_start_s)
        self._phase_info.append(
            ("double", n, self.final_phase_start_s, self.t_end_s - self.final_phase_start_s, None))
        self._out_len = 57
        self._sample_kernel = _sample_kernel
        # an IdealMotion is shared as a Drake abstract value: freeze its arrays
        arrays = [self.times_s, self.step_start_times_s, self.step_liftoff_times_s,
                  self.step_end_times_s, self.com_W, self.com_vel_W, self.cop_ref_W, self.zmp_W,
                  self.upper_body_W, self.upper_body_vel_W, self.upper_body_acc_W,
                  self._ub_states, self._ub_jerks, self.body_yaw_rad, self._P, self._V, self._COP]
        for f in feet.values():
            arrays += [f.p_WS, f.v_WS, f.a_WS, f.yaw_rad, f.yaw_rate_rad_per_s, f.in_contact,
                       f.pitch_rad, f.pitch_rate_rad_per_s]
        for a in arrays:
            a.flags.writeable = False

    def __copy__(self):
        return self

    def __deepcopy__(self, memo):
        # Immutable (frozen arrays): Drake copies abstract values on state updates; share.
        return self

    # -- queries ------------------------------------------------------------------------

    def gait_phase(self, t_s: float) -> tuple[str, int, float, str | None]:
        """(support, step_index, phase in [0, 1], swing foot or None) at time t_s."""
        j = bisect_right(self._phase_t, t_s) - 1
        if j < 0:
            j = 0
        support, k, start, dur, swing = self._phase_info[j]
        phase = (t_s - start) / dur
        phase = 0.0 if phase < 0.0 else (1.0 if phase > 1.0 else phase)
        return support, k, phase, swing

    def sample(self, t_s: float) -> TaskSpaceSample:
        """w_id(t_s): task-space targets at t_s (s). Clamped to t0 before the start; the
        final pose with zero velocity after ``t_end_s``."""
        t = float(t_s)
        out = np.empty(self._out_len)
        self._sample_kernel(self._P, self._V, self._COP, t - self.t0_s, self.dt_s, out)
        support, k, phase, swing = self.gait_phase(t)
        feet = {
            "right": FootState(out[21:24], out[24:33].reshape(3, 3), out[33:36], out[36:39],
                               swing != "right"),
            "left": FootState(out[39:42], out[42:51].reshape(3, 3), out[51:54], out[54:57],
                              swing != "left"),
        }
        return TaskSpaceSample(t, out[0:3], out[3:6], out[6:15].reshape(3, 3), out[15:18], feet,
                               out[18:21], support, k, phase)

    def zmp_of_three_mass_model(self, t_s):
        """ZMP (3,) or (n, 3) in W of the planned three-mass motion at time(s) t_s
        (linear interpolation of the grid values; z is the ZMP plane height)."""
        t = np.asarray(t_s, dtype=float)
        res = np.stack([np.interp(t, self.times_s, self.zmp_W[:, k]) for k in range(3)], -1)
        return res

    def upper_body_state(self, t_s: float) -> UpperBodyState:
        """Exact horizontal state of the upper-body mass at t_s (piecewise-constant jerk);
        the input for ``initial_com_state`` when replanning at t_s."""
        tr = float(t_s) - self.t0_s
        n = len(self._ub_jerks)
        if tr >= n * self.dt_s:
            s = self._ub_states[-1]
            return UpperBodyState(s[0].copy(), np.zeros(2), np.zeros(2))
        tr = max(tr, 0.0)
        i = min(int(tr / self.dt_s), n - 1)
        tau = tr - i * self.dt_s
        x, v, a = self._ub_states[i]
        u = self._ub_jerks[i]
        return UpperBodyState(
            x + v * tau + 0.5 * a * tau**2 + u * tau**3 / 6.0,
            v + a * tau + 0.5 * u * tau**2,
            a + u * tau,
        )


def _foot_point(x, y, yaw, dx):
    return np.array([x + math.cos(yaw) * dx, y + math.sin(yaw) * dx])


def _sin2_bump(t: np.ndarray, t_start: float, duration: float, odd: bool = False) -> np.ndarray:
    s = (t - t_start) / duration
    inside = (s > 0.0) & (s < 1.0)
    b = np.where(inside, np.sin(math.pi * np.clip(s, 0.0, 1.0)) ** 2, 0.0)
    if odd:
        b = b * (2.0 * s - 1.0)
    return b


def _warn_outside_support(times, cop, fp, fyaw, masks) -> None:
    """Log a warning if the CoP reference leaves the double-support polygon where the
    start/stop bumps act (masks: grid points of each bump; the feet stand still there)."""
    for mask in masks:
        idx = np.flatnonzero(mask)
        if len(idx) == 0:
            continue
        i = idx[0]
        pts = []
        for s in SIDES:
            c, sn = math.cos(fyaw[s][i]), math.sin(fyaw[s][i])
            pts.append(FOOT_OUTLINE_M @ np.array([[c, -sn], [sn, c]]).T + fp[s][i, :2])
        poly = ConvexPolygon(np.vstack(pts))
        outside = np.max(cop[idx, :2] @ poly.A.T - poly.b, axis=1) > 0.0
        if np.any(outside):
            j = idx[np.argmax(outside)]
            logger.warning("plan_ideal_motion: start/stop weight shift puts the CoP reference "
                           "outside the feet at t = %.3f s (%s); lengthen the standing phase or "
                           "the first double support", times[j], cop[j, :2])
            return


def plan_ideal_motion(
    params: WalkingParameters,
    t0_s: float = 0.0,
    initial_com_state=None,
    dt_s: float = 0.005,
    *,
    initial_phase_s: float | None = None,
    options: IdealMotionOptions | None = None,
    model: ThreeMassModel | None = None,
) -> IdealMotion:
    """Plan the ideal motion for ``params`` starting at ``t0_s`` (s) on a ``dt_s`` grid.

    initial_com_state: state of the three-mass model's upper-body mass (not the whole
    CoM) at t0_s, as :class:`UpperBodyState` or ``(p_xy, v_xy[, a_xy])``; None for a
    standing start at rest (static balance over the middle of the feet).
    initial_phase_s: length of the initial double-support phase (default:
    ``options.standing_phase_s`` for a standing start, 0 when continuing).
    model: three-mass model (default: lumped from lola.robot.parameters).
    Raises ValueError on invalid parameters.
    """
    opts = IdealMotionOptions() if options is None else options
    model = ThreeMassModel.from_robot_parameters() if model is None else model
    standing = initial_com_state is None
    ub0 = None if standing else _as_upper_body_state(initial_com_state)
    t_init = (opts.standing_phase_s if standing else 0.0) if initial_phase_s is None \
        else float(initial_phase_s)
    t0_s = float(t0_s)
    dt_s = float(dt_s)
    _validate(params, t0_s, dt_s, opts, t_init)
    if 0.0 < t_init < 2.0 * dt_s:
        raise ValueError(f"plan_ideal_motion: initial phase {t_init} s shorter than 2 dt_s")

    steps = params.steps
    ratio = params.double_support_ratio
    g = GRAVITY_M_PER_S2
    m_b, m_f, h_f = model.upper_body_mass_kg, model.foot_mass_kg, model.foot_mass_height_m

    # --- schedule --------------------------------------------------------------------
    starts, lifts, ends, t_final, times = _schedule(steps, ratio, t0_s, t_init, dt_s,
                                                    opts.final_phase_s)
    t_end = float(times[-1])
    n1 = times.shape[0]

    # --- feet ------------------------------------------------------------------------
    (fp, fv, fa, fyaw, fyawd, fpitch, fpitchd, fcontact, cop, z_ground0,
     z_blends) = _feet_and_cop(params, opts, times, starts, lifts, ends, t_final, t0_s, t_init,
                               standing)

    # --- upper-body height and ZMP coefficients ----------------------------------------
    z_g = np.full(n1, z_ground0)
    z_gd = np.zeros(n1)
    z_gdd = np.zeros(n1)
    for ts, dur, dz in z_blends:
        zv, zd, zdd = blend(times, ts, dur, 0.0, dz)
        z_g += zv
        z_gd += zd
        z_gdd += zdd
    z_off = model.upper_body_height_offset_m(params.com_height_m)
    if z_off <= h_f:
        raise ValueError(f"plan_ideal_motion: com_height_m {params.com_height_m} too low for "
                         "the three-mass model")
    z_b = z_g + z_off
    z_p = cop[:, 2]
    den = m_b * (z_gdd + g)
    d_num = np.zeros((n1, 2))
    for s in SIDES:
        fz = m_f * (fa[s][:, 2] + g)
        den = den + fz
        d_num += fp[s][:, :2] * fz[:, None] - (m_f * (fp[s][:, 2] + h_f - z_p))[:, None] \
            * fa[s][:, :2]
    c0 = m_b * (z_gdd + g) / den
    c2 = -m_b * (z_b - z_p) / den
    d = d_num / den[:, None]
    target = cop[:, :2] - d

    # --- boundary states ---------------------------------------------------------------
    s_init = np.zeros((3, 2))
    if standing:
        s_init[0] = target[0] / c0[0]  # at rest in static balance
        free_a0 = False
    else:
        s_init[0], s_init[1] = ub0.p_xy, ub0.v_xy
        free_a0 = ub0.a_xy is None
        if not free_a0:
            s_init[2] = ub0.a_xy
    s_final = np.zeros((3, 2))
    s_final[0] = target[-1] / c0[-1]
    lq = dict(zmp_weight=opts.zmp_weight, jerk_weight=opts.jerk_weight_s6,
              final_weights=opts.final_weights)
    states, jerks = track_zmp_lq(c0, c2, target, dt_s, s_init, s_final,
                                 free_initial_acceleration=free_a0, **lq)

    # --- start/stop weight-shift bumps (see module docstring) --------------------------
    if opts.consistent_start_stop:
        _start_stop_bumps(opts, times, t0_s, t_init, t_final, t_end, c0, c2, target, dt_s,
                          free_a0, lq, states, jerks, cop, fp, fyaw)

    # --- assemble ----------------------------------------------------------------------
    return _assemble(params, model, opts, t0_s, dt_s, times, starts, lifts, ends, t_final,
                     states, jerks, c0, c2, d, z_p, z_b, z_gd, cop, fp, fv, fa, fyaw, fyawd,
                     fcontact, fpitch, fpitchd)


def _schedule(steps, ratio: float, t0_s: float, t_init: float, dt_s: float,
              final_phase_s: float):
    """(starts, lifts, ends, t_final, times): each step's start, lift-off and end time [s],
    the end of the last step and the time grid to the end of the final phase."""
    n_steps = len(steps)
    starts = np.empty(n_steps)
    lifts = np.empty(n_steps)
    ends = np.empty(n_steps)
    t = t0_s + t_init
    for k, st in enumerate(steps):
        starts[k] = t
        lifts[k] = t + ratio * st.step_time_s
        ends[k] = t + st.step_time_s
        t = ends[k]
    t_final = t
    n_grid = int(math.ceil((t_final + final_phase_s - t0_s) / dt_s - 1e-9))
    times = t0_s + dt_s * np.arange(n_grid + 1)
    return starts, lifts, ends, t_final, times


def _feet_and_cop(params: WalkingParameters, opts: IdealMotionOptions, times, starts, lifts,
                  ends, t_final: float, t0_s: float, t_init: float, standing: bool):
    """The feet's trajectories on ``times`` (position, velocity, acceleration, yaw, yaw
    rate, pitch, pitch rate, contact; dicts by side), the CoP reference (n, 3), the
    initial ground height and the ground-height blends (t_start, duration, dz)."""
    steps = params.steps
    n_steps = len(steps)
    n_grid = times.shape[0] - 1
    t_end = float(times[-1])
    init = {"right": params.initial_right, "left": params.initial_left}
    yaw_r = float(params.initial_right.yaw_rad)
    yaw_l = yaw_r + _wrap(float(params.initial_left.yaw_rad) - yaw_r)
    pose = {  # current (x, y, z, unwrapped yaw) of each sole
        "right": np.array([init["right"].x_m, init["right"].y_m, init["right"].z_m, yaw_r]),
        "left": np.array([init["left"].x_m, init["left"].y_m, init["left"].z_m, yaw_l]),
    }
    n1 = n_grid + 1
    fp = {s: np.tile(pose[s][:3], (n1, 1)) for s in SIDES}
    fv = {s: np.zeros((n1, 3)) for s in SIDES}
    fa = {s: np.zeros((n1, 3)) for s in SIDES}
    fyaw = {s: np.full(n1, pose[s][3]) for s in SIDES}
    fyawd = {s: np.zeros(n1) for s in SIDES}
    fpitch = {s: np.zeros(n1) for s in SIDES}
    fpitchd = {s: np.zeros(n1) for s in SIDES}
    fcontact = {s: np.ones(n1, dtype=bool) for s in SIDES}
    off, roll = opts.cop_offset_x_m, opts.cop_heel_to_toe_m

    def cop_point(side: str, dx: float) -> np.ndarray:
        x, y, z, yaw = pose[side]
        return np.r_[_foot_point(x, y, yaw, dx), z]

    # CoP knots and ground-height blends
    if standing or n_steps == 0:
        p_start = 0.5 * (cop_point("right", off) + cop_point("left", off))
    else:
        p_start = cop_point(steps[0].foot, off + 0.5 * roll)
    knots_t = [t0_s]
    knots_p = [p_start]
    if t_init > 0.0:
        knots_t.append(t0_s + t_init)
        knots_p.append(p_start)
    z_ground0 = float(p_start[2])
    z_blends = []  # (t_start, duration, dz)
    z_prev = z_ground0
    swing_heights = []
    for k, st in enumerate(steps):
        stance = other_side(st.foot)
        knots_t.append(float(lifts[k]))
        knots_p.append(cop_point(stance, off - 0.5 * roll))
        knots_t.append(float(ends[k]))
        knots_p.append(cop_point(stance, off + 0.5 * roll))
        z_st = float(pose[stance][2])
        if z_st != z_prev:
            if z_st < z_prev:  # stepping down: the trailing foot lifts off the higher ground first
                z_blends.append((float(lifts[k]), float(ends[k] - lifts[k]), z_st - z_prev))
            else:
                z_blends.append((float(starts[k]), st.step_time_s, z_st - z_prev))
            z_prev = z_st
        # swing foot
        a = pose[st.foot].copy()
        b = np.array([st.x_m, st.y_m, st.z_m, a[3] + _wrap(st.yaw_rad - a[3])])
        h = params.swing_height_m if st.swing_height_m is None else st.swing_height_m
        apex = opts.swing_apex_share if st.swing_apex_share is None else st.swing_apex_share
        swing_heights.append(h)
        i0 = int(np.searchsorted(times, lifts[k], side="left"))
        i1 = int(np.searchsorted(times, ends[k], side="left"))
        if i1 > i0:
            p, v, acc, yw, ywd, ywdd = swing_trajectory(
                times[i0:i1], float(lifts[k]), float(ends[k]), a, b, h, apex,
                st.swing_hold_share)
            fp[st.foot][i0:i1], fv[st.foot][i0:i1], fa[st.foot][i0:i1] = p, v, acc
            fyaw[st.foot][i0:i1], fyawd[st.foot][i0:i1] = yw, ywd
            if params.swing_pitch_rad != 0.0:
                fpitch[st.foot][i0:i1], fpitchd[st.foot][i0:i1] = swing_pitch(
                    times[i0:i1], float(lifts[k]), float(ends[k]), params.swing_pitch_rad,
                    apex, st.swing_hold_share)
            lift = params.heel_lift_rad if st.heel_lift_rad is None else st.heel_lift_rad
            if lift != 0.0:
                dp, dv, da, phi, phid = heel_lift(
                    times[i0:i1], float(lifts[k]), float(ends[k]), lift,
                    FOOT_LENGTH_M - ANKLE_FROM_HEEL_M, yw, ywd, ywdd)
                fp[st.foot][i0:i1] += dp
                fv[st.foot][i0:i1] += dv
                fa[st.foot][i0:i1] += da
                fpitch[st.foot][i0:i1] += phi
                fpitchd[st.foot][i0:i1] += phid
            fcontact[st.foot][i0:i1] = False
        fp[st.foot][i1:] = b[:3]
        fv[st.foot][i1:] = 0.0
        fa[st.foot][i1:] = 0.0
        fyaw[st.foot][i1:] = b[3]
        fyawd[st.foot][i1:] = 0.0
        pose[st.foot] = b
    p_mid_end = 0.5 * (cop_point("right", off) + cop_point("left", off))
    knots_t += [t_final + opts.final_shift_s, t_end]
    knots_p += [p_mid_end, p_mid_end]
    if float(p_mid_end[2]) != z_prev:
        z_blends.append((t_final, 0.5 * opts.final_phase_s, float(p_mid_end[2]) - z_prev))
    knots_t = np.asarray(knots_t)
    knots_p = np.asarray(knots_p)
    if np.any(np.diff(knots_t) <= 0.0):
        raise ValueError("plan_ideal_motion: CoP reference knots not increasing in time")
    cop = np.column_stack([np.interp(times, knots_t, knots_p[:, k]) for k in range(3)])
    return fp, fv, fa, fyaw, fyawd, fpitch, fpitchd, fcontact, cop, z_ground0, z_blends


def _start_stop_bumps(opts: IdealMotionOptions, times, t0_s: float, t_init: float,
                      t_final: float, t_end: float, c0, c2, target, dt_s: float,
                      free_a0: bool, lq: dict, states, jerks, cop, fp, fyaw) -> None:
    """Add the start/stop weight-shift bumps (see the module docstring) to the upper-body
    states and jerks and to the CoP reference, in place."""
    n1 = times.shape[0]
    bases = []
    if t_init > 0.0:
        # The anticipatory weight shift happens just before the first step.
        t_shift = min(t_init, opts.start_shift_s)
        t_b = t0_s + t_init - t_shift
        bases += [_sin2_bump(times, t_b, t_shift), _sin2_bump(times, t_b, t_shift, True)]
    t_settle = t_final + opts.final_shift_s
    bases.append(_sin2_bump(times, t_settle, t_end - t_settle))
    zmp0 = c0[:, None] * states[:, 0, :] + c2[:, None] * states[:, 2, :]
    err0 = zmp0 - target
    sols = []
    E = np.empty((n1, len(bases), 2))
    zero = np.zeros((3, 2))
    for j, bj in enumerate(bases):
        sj, uj = track_zmp_lq(c0, c2, np.column_stack([bj, bj]), dt_s, zero, zero,
                              free_initial_acceleration=free_a0, **lq)
        sols.append((sj, uj))
        E[:, j, :] = c0[:, None] * sj[:, 0, :] + c2[:, None] * sj[:, 2, :] - bj[:, None]
    for ax in range(2):
        coef, *_ = np.linalg.lstsq(E[:, :, ax], -err0[:, ax], rcond=None)
        for j, (sj, uj) in enumerate(sols):
            states[:, :, ax] += coef[j] * sj[:, :, ax]
            jerks[:, ax] += coef[j] * uj[:, ax]
            cop[:, ax] += coef[j] * bases[j]
    _warn_outside_support(times, cop, fp, fyaw, [b > 0.0 for b in bases])


def _assemble(params, model, opts, t0_s, dt_s, times, starts, lifts, ends, t_final, states,
              jerks, c0, c2, d, z_p, z_b, z_gd, cop, fp, fv, fa, fyaw, fyawd, fcontact, fpitch,
              fpitchd) -> IdealMotion:
    """The IdealMotion of the planned upper-body states and feet (ZMP, CoM, body yaw)."""
    m_b, m_f, h_f = model.upper_body_mass_kg, model.foot_mass_kg, model.foot_mass_height_m
    m_tot = model.total_mass_kg
    zmp = np.column_stack([c0[:, None] * states[:, 0, :] + c2[:, None] * states[:, 2, :] + d,
                           z_p])
    p_b = np.column_stack([states[:, 0, :], z_b])
    v_b = np.column_stack([states[:, 1, :], z_gd])
    com = m_b * p_b
    com_v = m_b * v_b
    for s in SIDES:
        com = com + m_f * (fp[s] + np.array([0.0, 0.0, h_f]))
        com_v = com_v + m_f * fv[s]
    com /= m_tot
    com_v /= m_tot
    body_yaw = 0.5 * (fyaw["right"] + fyaw["left"])
    body_yaw_rate = 0.5 * (fyawd["right"] + fyawd["left"])
    feet = {s: FootTrajectory(fp[s], fv[s], fa[s], fyaw[s], fyawd[s], fcontact[s],
                              fpitch[s], fpitchd[s])
            for s in SIDES}
    return IdealMotion(
        params=params, model=model, options=opts, t0_s=t0_s, dt_s=dt_s, times_s=times,
        step_start_times_s=starts, step_liftoff_times_s=lifts, step_end_times_s=ends,
        final_phase_start_s=t_final, com_W=com, com_vel_W=com_v, cop_ref_W=cop, zmp_W=zmp,
        ub_states=states, ub_jerks=jerks, z_b=z_b, z_b_dot=z_gd, body_yaw=body_yaw,
        body_yaw_rate=body_yaw_rate, feet=feet,
    )
