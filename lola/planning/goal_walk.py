"""Walking to a goal (paper 4.1, 4.3): the walk command's ``goal`` pattern.

:class:`GoalStepPlanner` holds what the A*-thread plans with: the environment model E,
the goal pose, the OMPL global path (planned once, from where the robot stands to the goal)
and the step planner's configuration with its horizon (n_step). :meth:`GoalStepPlanner.plan`
plans the next ``horizon_steps`` footholds from the two feet as they stand; the ideal
motion calls it at the start of every step with the feet where they really landed (the
push-modified foothold of the step that just ended), so a push's modification is walked on
from, not walked back. :func:`goal_walking_parameters` gives the walk's first plan.

An unreachable goal (no global path, a blocked goal pose, no first step) is a ValueError
with the reason before the simulation starts; a replan that finds no step keeps the steps
planned before and logs why. A goal change (``walk.goal_changes``) is taken at the next
step start; the global path is then planned anew, as it is when the feet leave its
corridor; a new goal without a path stops the robot where it stands, with the reason.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
import logging
import math

import numpy as np

from lola.planning.global_path import GlobalPath, GlobalPathConfig, plan_global_path
from lola.planning.step_planner import FootstepPlan, StepPlannerConfig, plan_footsteps
from lola.planning.step_source import standing_feet
from lola.planning.types import Footstep, WalkingParameters
from lola.world.environment import EnvironmentModel

__all__ = ["GoalStepPlanner", "ReplanRecord", "expected_walk_time_s", "goal_error",
           "goal_walking_parameters"]

_log = logging.getLogger(__name__)

#: The A*-thread's heuristic weight: weighted A* (a sequence at most this many times the
#: lattice's cheapest, found in few expansions: experiments/step_planner_bench.py).
THREAD_HEURISTIC_WEIGHT = 3.0
#: The A*-thread's clearance of R_A* (feet and lower legs) to the obstacles of E too high
#: to step over (StepPlannerConfig.tall_height_m) [m]: wider than the step planner's
#: default, for the thighs and hips that R_A* leaves out and the swing it does not check
#: (a thigh grazed a 0.8 m block with 0.02 m, came within 0.1 mm with 0.10 m; shanks
#: swung into 0.36 m boxes with 0.02 m; the paper's parameter optimization with R_coll is
#: not built). What is stepped over, a platform's sides among it, keeps the default.
THREAD_MARGIN_M = 0.15
#: The global path's clearance to what cannot be stepped over [m]: room for the feet
#: beside the mid-point (half the hip spacing, 0.09 m, and the foot's half width and
#: capsule, 0.07 m) and R_A*'s THREAD_MARGIN_M, so that footholds fit along it.
GLOBAL_PATH_CLEARANCE_M = 0.35
#: The global path's time budget [s]: long enough that OMPL's iteration cap, not the
#: clock, ends a search that finds a path (about 30 ms among 10 boxes), so that the path,
#: and the walk, do not depend on the machine's speed; a search that finds none runs to
#: it, and whether it finds one in a hard field then depends on the machine's load
#: (docs/planning.md, random fields).
GLOBAL_PATH_SOLVE_TIME_S = 5.0


def goal_walk_path_config() -> GlobalPathConfig:
    """The goal walk's global path settings: GLOBAL_PATH_CLEARANCE_M, GLOBAL_PATH_SOLVE_TIME_S
    and an escape of up to the clearance for a robot that stands closer than it to an
    obstacle (pushed there, or the obstacle seen late): it walks out first."""
    return GlobalPathConfig(solve_time_s=GLOBAL_PATH_SOLVE_TIME_S,
                            clearance_m=GLOBAL_PATH_CLEARANCE_M,
                            start_escape_m=GLOBAL_PATH_CLEARANCE_M)
#: The A*-thread's budget per replan, in expansions (not wall time, so that a simulated
#: walk does not depend on the machine's speed; about 0.5 ms each among 10 obstacles:
#: experiments/step_planner_bench.py).
THREAD_MAX_EXPANSIONS = 1500
#: The global path is planned anew when the feet's mid-point is farther than this from
#: it [m].
CORRIDOR_M = 0.5
#: A walk that has not come this much closer to the goal along the global path [m] over the
#: last NO_PROGRESS_STEPS step starts, while more than NO_PROGRESS_NEAR_GOAL_M from it,
#: stops where it stands with the reason (a receding-horizon trap), instead of stepping
#: on the spot until the run ends.
NO_PROGRESS_M = 0.10
NO_PROGRESS_STEPS = 10
NO_PROGRESS_NEAR_GOAL_M = 0.5
#: The A*-thread's horizon (the paper's n_step).
THREAD_HORIZON_STEPS = 6
#: The A*-thread's step lengths [m]: the walk's 0.30 m steps (the paper's experiment 2) and
#: the reachable area's 0.36 m, the shortest that steps over a bar (the 0.27 m foot, the
#: bar and R_A*'s margins on both sides), which cost THREAD_LONG_STEP_COST_PER_M per metre
#: beyond 0.30 m so that the walk takes them only to step over something.
THREAD_STEP_LENGTHS_M = (-0.10, 0.0, 0.10, 0.20, 0.30, 0.36)
THREAD_LONG_STEP_COST_PER_M = 20.0


@dataclass(frozen=True)
class ReplanRecord:
    """One plan of the A*-thread: the stance and swing feet it started from (the stance
    foot as measured: it just landed), its result (steps, reached_goal, expanded nodes,
    budget, reason, wall time [s]) and the step start it was made at [s] (None outside a
    walk)."""

    stance: Footstep
    swing: Footstep
    plan: FootstepPlan
    t_s: float | None = None


@dataclass
class GoalStepPlanner:
    """The A*-thread's planner for a goal (x_m, y_m, yaw_rad) in ``environment``.

    goal_changes: (time_s, goal) pairs in time order, each taken at the first step start at
    or after its time: the global path is planned anew from the feet to the new goal.
    corridor_m: the global path is planned anew from the feet when their mid-point is
    farther than this from it (a push, a detour of the step planner).
    records: every plan made, in order; events: every goal change taken, global path
    planned anew and stop, in order (dicts, for the report); paths: every global path
    followed, the first one first. stopped_reason: why the walk
    stopped short of the goal ("" while it goes on): a goal change without a path to it,
    a corridor without one, or no progress along the global path (NO_PROGRESS_M over
    NO_PROGRESS_STEPS step starts); the robot then closes its feet where it stands.
    """

    environment: EnvironmentModel
    goal: tuple[float, float, float]
    config: StepPlannerConfig
    global_path: GlobalPath
    global_path_config: GlobalPathConfig = field(default_factory=goal_walk_path_config)
    goal_changes: tuple[tuple[float, tuple[float, float, float]], ...] = ()
    corridor_m: float = CORRIDOR_M
    records: list[ReplanRecord] = field(default_factory=list)
    events: list[dict] = field(default_factory=list)
    stopped_reason: str = ""
    changes_taken: int = 0
    paths: list[GlobalPath] = field(default_factory=list)
    _stop_goal: tuple[float, float, float] | None = None
    _remaining_m: list[float] = field(default_factory=list)

    def __post_init__(self) -> None:
        if self.global_path is not None and not self.paths:
            self.paths.append(self.global_path)
        self._env_version = self.environment.version
        self._env_changed_at: float | None = None

    def plan(self, stance: Footstep, swing: Footstep, t_s: float | None = None,
             excluded=()) -> FootstepPlan:
        """The next footholds from ``stance`` (on the ground) and ``swing`` (to move next)
        toward the goal (or, once stopped, to the feet side by side at the stance foot),
        at the step start ``t_s`` [s]; the first not at an ``excluded`` (x_m, y_m,
        yaw_rad)."""
        target = self.goal if self._stop_goal is None else self._stop_goal
        path = self.global_path if self._stop_goal is None else None
        plan = plan_footsteps(self.environment, (stance, swing), target, self.config,
                              global_path=path, excluded_first=excluded)
        self.records.append(ReplanRecord(stance, swing, plan, t_s))
        if plan.budget_exhausted:
            _log.info("step plan from %s: budget exhausted after %d expansions; %d steps kept",
                      swing.foot, plan.expanded_nodes, len(plan.steps))
        return plan

    def next_steps(self, stance: Footstep, swing: Footstep, planned_before: int = 0,
                   t_s: float | None = None, excluded=()) -> tuple[Footstep, ...] | None:
        """The footholds the ideal motion walks next from the step starting at ``t_s`` [s]
        (goal changes due by then are taken first), or None to keep the
        ``planned_before`` steps planned before: at the goal, or when the plan has no step,
        or when it is a partial sequence (budget exhausted) shorter than two steps and
        shorter than those (the reason logged). Once stopped: the steps that close the
        feet where they stand, or the swing foot stepping in place if none is found.
        ``excluded``: first footholds (x_m, y_m, yaw_rad) the parameter optimization
        rejected; with any, the plan is made again without them (None if it finds none)."""
        if excluded:
            plan = self.plan(stance, swing, t_s, excluded)
            return plan.steps or None
        if t_s is not None:
            self._take_goal_changes(stance, swing, float(t_s))
        if self._env_changed_at is not None:
            when, self._env_changed_at = self._env_changed_at, None
            self._replan_path(stance, swing, t_s, f"E changed at {when:.3f} s")
        if self._stop_goal is None:
            self._follow_corridor(stance, swing, t_s)
        if self._stop_goal is None and t_s is not None:
            self._check_progress(stance, swing, t_s)
        if self._stop_goal is not None:
            plan = self.plan(stance, swing, t_s)
            if plan.reached_goal and plan.steps:
                return plan.steps
            return (replace(swing, step_time_s=self.config.nominal_step_time_s,
                            swing_height_m=None),)
        if self.at_goal(stance, swing):
            return None
        plan = self.plan(stance, swing, t_s)
        short = (not plan.reached_goal and len(plan.steps) < 2
                 and len(plan.steps) < planned_before)
        if not plan.steps or short:
            _log.warning("step plan from (%.3f, %.3f) and (%.3f, %.3f): %d steps (%s); the %d "
                         "steps planned before are kept", stance.x_m, stance.y_m, swing.x_m,
                         swing.y_m, len(plan.steps), plan.reason or "no reason given",
                         planned_before)
            return None
        return plan.steps

    def set_environment(self, environment: EnvironmentModel, t_s: float | None = None) -> None:
        """Plan in ``environment`` from now on: a copy of the model planned in (the
        controller's known_environment hands E on as copies of one model, whose version
        counts its changes); when its version differs, the global path is planned anew at
        the next step start."""
        changed = environment.version != self._env_version
        self.environment = environment
        if not changed:
            return
        self._env_version = environment.version
        self._env_changed_at = t_s

    def at_goal(self, stance: Footstep, swing: Footstep, tol_m: float = 0.05,
                tol_deg: float = 10.0) -> bool:
        """Both feet stand side by side at the goal (mid-point within ``tol_m``, mean yaw
        within ``tol_deg``)."""
        distance_m, dyaw_rad = goal_error(stance, swing, self.goal)
        return distance_m <= tol_m and abs(dyaw_rad) <= math.radians(tol_deg)

    def _take_goal_changes(self, stance: Footstep, swing: Footstep, t_s: float) -> None:
        while (self.changes_taken < len(self.goal_changes)
               and self.goal_changes[self.changes_taken][0] <= t_s + 1e-9):
            time_s, goal = self.goal_changes[self.changes_taken]
            self.changes_taken += 1
            self.goal = tuple(float(v) for v in goal)
            self._stop_goal = None
            self.stopped_reason = ""
            self._remaining_m.clear()
            _log.info("t=%.3f s: goal changed to (%.2f, %.2f) m, %.0f deg", t_s, goal[0],
                      goal[1], math.degrees(goal[2]))
            self._replan_path(stance, swing, t_s, f"goal change of {time_s:.3f} s")

    def _follow_corridor(self, stance: Footstep, swing: Footstep, t_s: float | None) -> None:
        mid = 0.5 * (stance.xy + swing.xy)
        off_m = self.global_path.distance_to_path_m(mid)
        if off_m > self.corridor_m:
            self._replan_path(stance, swing, t_s,
                              f"{off_m:.2f} m off the global path (corridor {self.corridor_m} m)")

    def _replan_path(self, stance: Footstep, swing: Footstep, t_s: float | None,
                     why: str) -> None:
        mid = 0.5 * (stance.xy + swing.xy)
        path = plan_global_path(self.environment, mid, self.goal[:2], self.global_path_config)
        event = {"time_s": t_s, "why": why, "goal": list(self.goal),
                 "from_xy": mid.tolist(), "solved": bool(path.solved),
                 "reason": path.reason, "length_m": path.length_m if path.solved else None}
        self.events.append(event)
        if path.solved:
            self.global_path = path
            self.paths.append(path)
            self._remaining_m.clear()  # progress is measured along the new path
            return
        self._stop(stance, swing, f"{why}: no global path from ({mid[0]:.2f}, {mid[1]:.2f}) "
                                  f"to the goal ({self.goal[0]:.2f}, {self.goal[1]:.2f}) m: "
                                  f"{path.reason}")

    def _check_progress(self, stance: Footstep, swing: Footstep, t_s: float) -> None:
        remaining = self.global_path.remaining_length_m(0.5 * (stance.xy + swing.xy))
        self._remaining_m.append(remaining)
        n = NO_PROGRESS_STEPS
        if (len(self._remaining_m) > n and remaining > NO_PROGRESS_NEAR_GOAL_M
                and self._remaining_m[-1 - n] - min(self._remaining_m[-n:]) < NO_PROGRESS_M):
            self.events.append({"time_s": t_s, "why": "no progress", "goal": list(self.goal),
                                "from_xy": (0.5 * (stance.xy + swing.xy)).tolist(),
                                "solved": False, "reason": "", "length_m": None})
            self._stop(stance, swing, f"no progress at t={t_s:.2f} s: less than "
                                      f"{NO_PROGRESS_M:.2f} m closer to the goal along the "
                                      f"global path over {n} steps, {remaining:.2f} m left")

    def _stop(self, stance: Footstep, swing: Footstep, reason: str) -> None:
        """Stop where the robot stands, for ``reason`` (logged, reported): the swing foot
        closes beside the stance foot."""
        self.stopped_reason = reason
        _log.warning("%s; the robot stops where it stands", reason)
        sign = 1.0 if swing.foot == "left" else -1.0
        c, s = math.cos(stance.yaw_rad), math.sin(stance.yaw_rad)
        half = 0.5 * sign * self.config.goal_step_width_m
        self._stop_goal = (stance.x_m - s * half, stance.y_m + c * half, stance.yaw_rad)


#: :func:`expected_walk_time_s`: the global path's length in nominal steps times this,
#: plus WALK_TIME_EXTRA_STEPS steps.
WALK_TIME_PATH_FACTOR = 2.5
WALK_TIME_EXTRA_STEPS = 10.0


def expected_walk_time_s(planner: GoalStepPlanner, start_delay_s: float) -> float:
    """A generous walk time [s] to the goal, the simulation's cap (a goal walk's simulation
    ends 2 s after the robot stops stepping: :func:`lola.experiment.goal_walk_done`): the
    global path's length in steps of the nominal length (the longer lattice steps cost
    extra and are walked only to step over something), WALK_TIME_PATH_FACTOR times, plus
    WALK_TIME_EXTRA_STEPS steps (short steps before an obstacle seen late, detours), at the
    nominal step time, after ``start_delay_s``, plus 2 s standing; for each goal change,
    the same from its time over 1.5 times the straight distance to its goal from the
    farthest earlier goal or start."""
    stride_m = min(max(planner.config.step_lengths_m), planner.config.nominal_step_length_m)

    def walk_s(length_m: float) -> float:
        return ((WALK_TIME_PATH_FACTOR * length_m / stride_m + WALK_TIME_EXTRA_STEPS)
                * planner.config.nominal_step_time_s + 2.0)

    t_s = start_delay_s + walk_s(planner.global_path.length_m)
    points = [planner.global_path.points_xy[0], np.asarray(planner.goal[:2])]
    for time_s, goal in planner.goal_changes:
        d_m = max(float(np.hypot(*(np.asarray(goal[:2]) - p))) for p in points)
        t_s = max(t_s, time_s + walk_s(1.5 * d_m))
        points.append(np.asarray(goal[:2], dtype=float))
    return t_s


def goal_error(a: Footstep, b: Footstep, goal) -> tuple[float, float]:
    """(distance [m] of the feet's mid-point to the goal, mean yaw minus goal yaw [rad])."""
    mid = 0.5 * (a.xy + b.xy)
    yaw = math.atan2(math.sin(a.yaw_rad) + math.sin(b.yaw_rad),
                     math.cos(a.yaw_rad) + math.cos(b.yaw_rad))
    dyaw = (yaw - goal[2] + math.pi) % (2.0 * math.pi) - math.pi
    return float(np.hypot(*(mid - np.asarray(goal[:2], dtype=float)))), float(dyaw)


def goal_walking_parameters(environment: EnvironmentModel, goal_xy_m, goal_yaw_deg: float, *,
                            step_time_s: float, double_support_ratio: float,
                            com_height_m: float, swing_height_m: float,
                            swing_pitch_rad: float, horizon_steps: int = THREAD_HORIZON_STEPS,
                            heel_lift_rad: float = 0.0,
                            global_path_config: GlobalPathConfig | None = None,
                            goal_changes=()) -> tuple[WalkingParameters, GoalStepPlanner]:
    """p_wp of the walk's first plan (the first ``horizon_steps`` footholds toward the goal
    from the feet standing at the origin, the right foot first) and the planner that plans
    the rest at every step. ``goal_changes``: (time_s, goal_xy_m, goal_yaw_deg) triples in
    time order (:class:`GoalStepPlanner`). ValueError with the reason when the goal cannot
    be reached."""
    goal_xy = np.asarray(goal_xy_m, dtype=float).reshape(-1)
    if goal_xy.shape != (2,) or not np.all(np.isfinite(goal_xy)):
        raise ValueError(f"goal_xy_m must be two finite numbers [m], got {goal_xy_m!r}")
    if not math.isfinite(goal_yaw_deg):
        raise ValueError(f"goal_yaw_deg must be finite, got {goal_yaw_deg!r}")
    if not (isinstance(horizon_steps, int) and horizon_steps >= 2):
        raise ValueError(f"horizon_steps must be an int >= 2, got {horizon_steps!r}")
    goal = (float(goal_xy[0]), float(goal_xy[1]), math.radians(goal_yaw_deg))
    right, left = standing_feet()
    start_xy = 0.5 * (right.xy + left.xy)
    if global_path_config is None:
        global_path_config = goal_walk_path_config()
    surface = environment.surface_at(goal[0], goal[1])
    if surface is not None:
        top_m = surface.height_at(goal[0], goal[1])
        if top_m > global_path_config.max_step_over_height_m:
            raise ValueError(
                f"the goal ({goal[0]:.2f}, {goal[1]:.2f}) m is on {surface.name or surface.id!r}, "
                f"{top_m:.2f} m high: higher than the robot steps up "
                f"({global_path_config.max_step_over_height_m:.2f} m)")
    path = plan_global_path(environment, start_xy, goal_xy, global_path_config)
    if not path.solved:
        raise ValueError(f"no global path to the goal ({goal[0]:.2f}, {goal[1]:.2f}) m: "
                         f"{path.reason}")
    config = StepPlannerConfig(step_lengths_m=THREAD_STEP_LENGTHS_M,
                               horizon_steps=horizon_steps, tall_margin_m=THREAD_MARGIN_M,
                               time_budget_s=None,
                               max_expanded_nodes=THREAD_MAX_EXPANSIONS,
                               heuristic_weight=THREAD_HEURISTIC_WEIGHT,
                               cost_long_step_per_m=THREAD_LONG_STEP_COST_PER_M,
                               nominal_step_time_s=step_time_s,
                               default_swing_height_m=swing_height_m)
    changes = []
    for time_s, xy, yaw_deg in goal_changes:
        xy = np.asarray(xy, dtype=float).reshape(-1)
        if (xy.shape != (2,) or not np.all(np.isfinite(xy)) or not math.isfinite(yaw_deg)
                or not math.isfinite(time_s) or (changes and time_s < changes[-1][0])):
            raise ValueError(f"goal change ({time_s!r}, {xy!r}, {yaw_deg!r}): a finite time "
                             "in order, two finite numbers [m] and a finite yaw [deg]")
        changes.append((float(time_s), (float(xy[0]), float(xy[1]), math.radians(yaw_deg))))
    planner = GoalStepPlanner(environment, goal, config, path, global_path_config,
                              tuple(changes))
    right = replace(right, step_time_s=step_time_s)
    left = replace(left, step_time_s=step_time_s)
    first = planner.plan(left, right)
    if not first.steps:
        raise ValueError(f"no first step toward the goal ({goal[0]:.2f}, {goal[1]:.2f}) m: "
                         f"{first.reason or 'the step planner found none'}")
    params = WalkingParameters(right, left, first.steps, double_support_ratio, com_height_m,
                               swing_height_m, swing_pitch_rad, heel_lift_rad)
    return params, planner
