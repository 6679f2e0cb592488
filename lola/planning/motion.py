"""The motion the local control executes: the ideal motion of the current plan plus the
trajectory adaptation's footstep modification (paper 3.2, 5.3, 8.2).

- :class:`PlannedMotion`: one plan of the ideal motion, made once per physical step, with
  the global index of its first step (the walk's step list is global; each replanning
  starts from the feet where they really landed and keeps the steps still to come).
- :class:`FootstepModification`: the adaptation's modification of one step's final
  swing-foot position by ΔL (world x, y), blended in by the quintic of eq. (2).
- :func:`adapted_sample`: w_ad(t) = w_id(t) with the modified swing foot.
- :func:`replan_at_step`: the next plan at the start of a step, from the landed feet, with
  the remaining ideal footholds pulled into the kinematically reachable area (so the
  modifications fade out over the next steps once the disturbance has decayed).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
import logging
import math

import numpy as np

from lola.planning.ideal_motion import IdealMotion, IdealMotionOptions, plan_ideal_motion
from lola.planning.types import Footstep, FootState, TaskSpaceSample, WalkingParameters
from lola.planning.quintic import MIN_DURATION_S, quintic_coefficients, quintic_evaluate

_log = logging.getLogger(__name__)


@dataclass(frozen=True)
class PlannedMotion:
    """An IdealMotion and the global index of its first step.

    all_steps: the walk's ideal footholds (global list). landed: the footholds really
    placed so far (global index -> Footstep), including modifications.
    prior_touchdowns_s: (right, left) touch-down time, before the plan's start, of the foot
    whose step ended at the replanning (−inf for the other foot; see
    :func:`last_touchdowns`), for the prediction models' landing compensation.
    """

    motion: IdealMotion
    first_step_index: int
    all_steps: tuple[Footstep, ...]
    landed: tuple[tuple[int, Footstep], ...] = ()
    plan_id: int = 0
    prior_touchdowns_s: tuple[float, float] = (-math.inf, -math.inf)

    def __copy__(self):
        return self

    def __deepcopy__(self, memo):
        # Immutable: Drake copies abstract values on every state update; share instead.
        return self

    def global_step(self, local_index: int) -> int:
        return self.first_step_index + local_index

    def prediction_trajectories(self, grid_dt_s: float = 0.005):
        """The plan's trajectories in the frame T for the prediction models (paper 5.1),
        over the whole plan; built on first use and shared (the plan is immutable)."""
        cached = self.__dict__.get("_prediction_trajectories")
        if cached is None or cached[0] != grid_dt_s:
            from lola.planning.prediction_trajectories import build_prediction_trajectories

            m = self.motion
            tr = build_prediction_trajectories(m, m.t0_s, m.t_end_s, grid_dt_s,
                                               prior_touchdown_s=self.prior_touchdowns_s)
            cached = (grid_dt_s, tr)
            object.__setattr__(self, "_prediction_trajectories", cached)
        return cached[1]

    def global_step_at_touchdown(self, t_touchdown_s: float, tol_s: float = 1e-6) -> int | None:
        """The global index of the step of this plan that touches down at t_touchdown_s."""
        ends = self.motion.step_end_times_s
        for k, t in enumerate(ends):
            if abs(float(t) - t_touchdown_s) <= tol_s:
                return self.first_step_index + k
        return None

    def step_times(self, global_index: int) -> tuple[float, float, float] | None:
        """(start, lift-off, touch-down) times of a global step if it is in this plan."""
        k = global_index - self.first_step_index
        m = self.motion
        if 0 <= k < len(m.params.steps):
            return (float(m.step_start_times_s[k]), float(m.step_liftoff_times_s[k]),
                    float(m.step_end_times_s[k]))
        return None

    def planned_step(self, global_index: int) -> Footstep | None:
        """The foothold of a global step as this plan places it."""
        k = global_index - self.first_step_index
        steps = self.motion.params.steps
        return steps[k] if 0 <= k < len(steps) else None

    def sample(self, t_s: float) -> TaskSpaceSample:
        """w_id(t) with the global step index."""
        s = self.motion.sample(t_s)
        return replace(s, step_index=self.global_step(s.step_index))


@dataclass(frozen=True)
class FootstepModification:
    """The modification of global step ``step_index`` (placing ``foot``): its final position
    moves by ``delta_L_W`` (m, world x, y) through quintics from the current modification
    state at ``t0_s`` to ``delta_L_W`` at touch-down ``t1_s``.

    coefficients: (2, 6) quintic coefficients (x, y) in powers of (t - t0_s).
    delta_L_unconstrained_W: the optimum before the safe-region constraint (for plots).
    """

    step_index: int
    foot: str
    t0_s: float
    t1_s: float
    coefficients: np.ndarray
    delta_L_W: np.ndarray
    delta_L_unconstrained_W: np.ndarray = field(default_factory=lambda: np.zeros(2))
    mode: str = "off"

    def __copy__(self):
        return self

    def __deepcopy__(self, memo):
        # Immutable: Drake copies abstract values on every state update; share instead.
        return self

    @staticmethod
    def blend(step_index: int, foot: str, t0_s: float, t1_s: float, d0, v0, a0, delta_L_W,
              delta_L_unconstrained_W=None, mode: str = "off") -> "FootstepModification":
        """The quintic from (d0, v0, a0) (each (2,)) at t0 to delta_L_W at t1."""
        T = max(float(t1_s) - float(t0_s), 0.0)
        c = np.array([quintic_coefficients(float(d0[i]), float(v0[i]), float(a0[i]),
                                           float(delta_L_W[i]), T) for i in range(2)])
        du = delta_L_W if delta_L_unconstrained_W is None else delta_L_unconstrained_W
        return FootstepModification(step_index, foot, float(t0_s), float(t1_s), c,
                                    np.asarray(delta_L_W, dtype=float).copy(),
                                    np.asarray(du, dtype=float).copy(), mode)

    def peak_acceleration_m_per_s2(self, samples: int = 21) -> float:
        """The largest |acceleration| of the offset over [t0_s, t1_s] (at ``samples``
        times): 2 c2 + 6 c3 tau + 12 c4 tau^2 + 20 c5 tau^3 of the coefficients."""
        if self.t1_s - self.t0_s < MIN_DURATION_S:
            return 0.0  # a constant offset (quintic_evaluate)
        tau = np.linspace(0.0, self.t1_s - self.t0_s, samples)
        c = self.coefficients
        a = (2.0 * c[:, 2:3] + 6.0 * c[:, 3:4] * tau + 12.0 * c[:, 4:5] * tau ** 2
             + 20.0 * c[:, 5:6] * tau ** 3)
        return float(np.max(np.hypot(a[0], a[1])))

    def evaluate(self, t_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Offset position, velocity, acceleration (each (2,), W) at t_s."""
        p = np.empty(2)
        v = np.empty(2)
        a = np.empty(2)
        for i in range(2):
            p[i], v[i], a[i] = quintic_evaluate(self.coefficients[i], self.t0_s, self.t1_s,
                                                float(t_s))
        return p, v, a


def modification_from_port(port, context) -> FootstepModification | None:
    """The FootstepModification on an optional abstract input port (None if the port is
    unconnected or holds anything else, e.g. before the first adaptation)."""
    if not port.HasValue(context):
        return None
    value = port.Eval(context)
    return value if isinstance(value, FootstepModification) else None


def adapted_sample(plan: PlannedMotion, modification: FootstepModification | None,
                   t_s: float) -> TaskSpaceSample:
    """w_ad(t): the plan's sample with the modification added to its swing foot.

    The offset acts only on a step that this plan still has to place (a plan made after
    the step landed already contains the landed foothold) and only from that step's
    lift-off on: a stance foot is never moved.
    """
    s = plan.sample(t_s)
    if modification is None:
        return s
    times = plan.step_times(modification.step_index)
    if times is None:
        return s
    _, t_lift, _ = times
    if t_s < t_lift:
        return s
    d, v, _ = modification.evaluate(t_s)
    f = s.feet[modification.foot]
    p = f.p_WS.copy()
    p[:2] += d
    vel = f.v_WS.copy()
    vel[:2] += v
    feet = dict(s.feet)
    feet[modification.foot] = FootState(p, f.R_WS, vel, f.w_WS, f.in_contact)
    return replace(s, feet=feet)


def landed_foothold(plan: PlannedMotion, modification: FootstepModification | None,
                    global_index: int) -> Footstep | None:
    """Where global step ``global_index`` is placed: the plan's foothold plus the final
    modification if it applies to that step."""
    step = plan.planned_step(global_index)
    if step is None:
        return None
    if modification is not None and modification.step_index == global_index:
        d = modification.delta_L_W
        step = replace(step, x_m=step.x_m + float(d[0]), y_m=step.y_m + float(d[1]))
    return step


def replan_at_step(plan: PlannedMotion, modification: FootstepModification | None,
                   t_s: float, *, horizon_steps: int | None = None,
                   options: IdealMotionOptions | None = None,
                   shift_remaining: bool = False, step_planner=None,
                   measured_left_in_right=None, measured_sole_yaws=None,
                   parameter_optimizer=None) -> PlannedMotion:
    """The plan at the start of the next step (at t_s, both feet on the ground).

    The feet stand where they landed (the modified foothold of the step that just ended).
    shift_remaining: the remaining ideal footholds move with the step that just ended by
    its modification (the command is relative, as a step planner would plan it from the
    real stance foot: walking in place continues beside the landed foot); False keeps them
    fixed in W. Each is then pulled into the kinematically reachable area of the foot
    before it if needed (a logged projection). The CoM continues from the previous plan's
    upper-body state. horizon_steps: plan only this many steps ahead (the paper's n_steps;
    None: all remaining). step_planner: an object whose ``next_steps(stance, swing,
    planned_before, t_s)`` gives the footholds from the feet as they landed (the A*-thread,
    :class:`lola.planning.goal_walk.GoalStepPlanner`); they replace the remaining ones
    (None keeps them). measured_left_in_right: (x_m, y_m, yaw_rad) of the left sole in the
    right sole's frame, measured now (leg odometry from the encoders,
    :class:`lola.robot.leg_odometry.SoleOffset`): the foot that just landed is then taken
    to stand there relative to the other foot, unless that is more than
    MAX_ODOMETRY_CORRECTION_M from where it was commanded (logged; the commanded one is
    kept). measured_sole_yaws: {"right": yaw_rad, "left": yaw_rad}, the soles' yaws in W
    from the IMU's orientation and the encoders (:meth:`SoleOffset.sole_yaws_rad`): with
    the leg odometry, both feet take them, and the measured offset is turned by the
    stance foot's (a foot that turned on the ground is not seen by the legs alone, and
    its yaw error would shift every later foothold sideways). parameter_optimizer: an
    object whose ``optimize(params, plan, global_index, t_s)`` checks the step starting
    now with the whole robot and returns (params, motion, accepted) with its swing
    parameters changed if needed (paper 4.4,
    :class:`lola.control.parameter_optimization.ParameterOptimizer`).
    """

    m = plan.motion
    local = m.gait_phase(t_s)[1]
    next_global = plan.global_step(local)  # the step starting now
    feet = {"right": m.params.initial_right, "left": m.params.initial_left}
    landed = dict(plan.landed)
    for g in range(plan.first_step_index, next_global):
        f = landed_foothold(plan, modification, g)
        if f is not None:
            feet[f.foot] = f
            landed[g] = f
    all_steps = plan.all_steps
    ended = next_global - 1
    if measured_left_in_right is not None and 0 <= ended < len(all_steps):
        if measured_sole_yaws is not None:
            feet = _with_yaws(feet, measured_sole_yaws, t_s)
        f = _measured_foothold(feet, all_steps[ended].foot, measured_left_in_right, t_s)
        if f is not None:
            feet[f.foot] = f
            landed[ended] = f
    if (shift_remaining and modification is not None and modification.step_index == ended
            and ended >= plan.first_step_index):
        d = modification.delta_L_W
        if float(np.hypot(d[0], d[1])) > 0.0:
            all_steps = all_steps[:next_global] + tuple(
                replace(st, x_m=st.x_m + float(d[0]), y_m=st.y_m + float(d[1]))
                for st in all_steps[next_global:])
    stance_foot = swing_foot = None
    if step_planner is not None and next_global < len(all_steps):
        swing_foot = all_steps[next_global].foot
        stance_foot = "left" if swing_foot == "right" else "right"
        new = step_planner.next_steps(feet[stance_foot], feet[swing_foot],
                                      len(all_steps) - next_global, t_s)
        if new is not None:
            all_steps = tuple(all_steps[:next_global]) + tuple(new)
    com_state = m.upper_body_state(t_s)

    def plan_motion(p: WalkingParameters):
        return plan_ideal_motion(p, t0_s=t_s, initial_com_state=com_state, dt_s=m.dt_s,
                                 initial_phase_s=0.0,
                                 options=options if options is not None else m.options)

    params = _parameters(m.params, feet, all_steps, next_global, horizon_steps)
    if parameter_optimizer is None or not params.steps:
        motion = plan_motion(params)
    else:
        params, motion, accepted = parameter_optimizer.optimize(params, plan_motion,
                                                                next_global, t_s)
        excluded = []
        first = params.steps[0]
        # a step no swing variant makes safe: the A* is asked for another foothold
        while (not accepted and swing_foot is not None
               and len(excluded) < MAX_REJECTED_FOOTHOLDS):
            excluded.append((first.x_m, first.y_m, first.yaw_rad))
            new = step_planner.next_steps(feet[stance_foot], feet[swing_foot],
                                          len(all_steps) - next_global, t_s,
                                          excluded=tuple(excluded))
            if not new:
                break
            p2 = _parameters(m.params, feet, tuple(all_steps[:next_global]) + tuple(new),
                             next_global, horizon_steps)
            first = p2.steps[0]
            p2, motion2, accepted = parameter_optimizer.optimize(
                p2, plan_motion, next_global, t_s, excluded=tuple(excluded))
            if accepted:
                params, motion = p2, motion2
                all_steps = tuple(all_steps[:next_global]) + tuple(new)
        all_steps = (tuple(all_steps[:next_global]) + (params.steps[0],)
                     + tuple(all_steps[next_global + 1:]))
    return PlannedMotion(motion, next_global, tuple(all_steps),
                         tuple(sorted(landed.items())), plan.plan_id + 1,
                         last_touchdowns(plan, t_s))


#: The parameter optimization's rejections of one step's foothold before the best
#: variant of the step planned first is walked.
MAX_REJECTED_FOOTHOLDS = 2


def _parameters(base: WalkingParameters, feet: dict, all_steps, next_global: int,
                horizon_steps: int | None) -> WalkingParameters:
    """p_wp from the feet as they stand through the next ``horizon_steps`` of
    ``all_steps`` (all: None), each pulled into the reachable area of the foot before it
    if needed (logged)."""
    from lola.geometry.ground import reachable_polygon

    remaining = []
    last = dict(feet)
    last_global = len(all_steps) if horizon_steps is None else min(
        len(all_steps), next_global + int(horizon_steps))
    for g in range(next_global, last_global):
        step = all_steps[g]
        stance = last["left" if step.foot == "right" else "right"]
        reach = reachable_polygon(stance.xy, stance.yaw_rad, step.foot)
        if not reach.contains(step.xy, tol=1e-9):
            xy = reach.closest_point(step.xy)
            _log.info("step %d pulled into the reachable area: (%.3f, %.3f) -> (%.3f, %.3f)",
                      g, step.x_m, step.y_m, xy[0], xy[1])
            step = replace(step, x_m=float(xy[0]), y_m=float(xy[1]))
        remaining.append(step)
        last[step.foot] = step
    return WalkingParameters(feet["right"], feet["left"], tuple(remaining),
                             base.double_support_ratio, base.com_height_m,
                             base.swing_height_m, base.swing_pitch_rad, base.heel_lift_rad)


#: A measured foothold farther than this from the commanded one is not used [m].
MAX_ODOMETRY_CORRECTION_M = 0.10


#: A sole yaw measured farther than this from the planned one is not used [rad].
MAX_YAW_CORRECTION_RAD = math.radians(10.0)


def _with_yaws(feet: dict, yaws: dict, t_s: float) -> dict:
    """The feet with their measured yaws (each unless not finite or more than
    MAX_YAW_CORRECTION_RAD from the planned one: logged, kept)."""
    out = dict(feet)
    for side, f in feet.items():
        d = math.remainder(float(yaws[side]) - f.yaw_rad, 2.0 * math.pi)
        if not math.isfinite(d) or abs(d) > MAX_YAW_CORRECTION_RAD:
            _log.warning("t=%.3f s: the %s sole's measured yaw is %s from its planned one; the "
                         "planned one is kept", t_s, side, f"{d:.3f} rad" if math.isfinite(d)
                         else "not finite")
            continue
        out[side] = replace(f, yaw_rad=f.yaw_rad + d)
    return out


def _measured_foothold(feet: dict, foot: str, left_in_right, t_s: float) -> Footstep | None:
    """The foothold of ``foot`` (it just landed) from the other foot's and the measured
    left-in-right offset, or None (logged) when it is not finite or too far from the
    commanded ``feet[foot]``."""
    x, y, dyaw = (float(v) for v in left_in_right)
    commanded = feet[foot]
    if not all(math.isfinite(v) for v in (x, y, dyaw)):
        _log.warning("t=%.3f s: leg odometry not finite; the commanded %s foothold is kept",
                     t_s, foot)
        return None
    if foot == "left":
        ref = feet["right"]
        yaw = ref.yaw_rad + dyaw
        c, s = math.cos(ref.yaw_rad), math.sin(ref.yaw_rad)
        xy = (ref.x_m + c * x - s * y, ref.y_m + s * x + c * y)
    else:
        ref = feet["left"]
        yaw = ref.yaw_rad - dyaw
        c, s = math.cos(yaw), math.sin(yaw)
        xy = (ref.x_m - (c * x - s * y), ref.y_m - (s * x + c * y))
    off_m = math.hypot(xy[0] - commanded.x_m, xy[1] - commanded.y_m)
    if off_m > MAX_ODOMETRY_CORRECTION_M:
        _log.warning("t=%.3f s: the %s foot measured %.3f m from its commanded foothold "
                     "(more than %.2f m); the commanded one is kept", t_s, foot, off_m,
                     MAX_ODOMETRY_CORRECTION_M)
        return None
    yaw = commanded.yaw_rad + math.remainder(yaw - commanded.yaw_rad, 2.0 * math.pi)
    return replace(commanded, x_m=xy[0], y_m=xy[1], yaw_rad=yaw)


def last_touchdowns(plan: PlannedMotion, t_s: float) -> tuple[float, float]:
    """(right, left): the touch-down time of the foot whose step ended last at or before
    t_s in the plan (−inf for the other foot, and for both if none). The prediction models
    take the inclination at that touch-down to be the current one, which holds for the
    step that just ended, not for one a whole step earlier (its compensation has leaked
    for a step and its inclination then is not known to the model)."""
    m = plan.motion
    best = (None, -math.inf)
    for st, t_end in zip(m.params.steps, m.step_end_times_s):
        if best[1] < float(t_end) <= t_s + 1e-9:
            best = (st.foot, float(t_end))
    if best[0] is None:
        return (-math.inf, -math.inf)
    return (best[1], -math.inf) if best[0] == "right" else (-math.inf, best[1])


def executed_footholds(plan: PlannedMotion, modification: FootstepModification | None
                       ) -> dict[int, Footstep]:
    """All footholds placed or planned, by global index (landed ones as executed)."""
    out = dict(plan.landed)
    for g in range(plan.first_step_index, len(plan.all_steps)):
        f = landed_foothold(plan, modification, g)
        if f is not None:
            out[g] = f
    return out
