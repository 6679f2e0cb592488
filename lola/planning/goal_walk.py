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
planned before and logs why.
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
#: The A*-thread's clearance of R_A* (feet and lower legs) to E [m]: wider than the step
#: planner's default, for the thighs and hips that R_A* leaves out (a thigh grazed a
#: 0.8 m block with 0.02 m, came within 0.1 mm with 0.10 m; the paper's parameter
#: optimization with R_coll is not built).
THREAD_MARGIN_M = 0.15
#: The global path's time budget [s]: long enough that OMPL's iteration cap, not the
#: clock, ends the search (about 30 ms among 10 boxes), so that the path, and the walk,
#: do not depend on the machine's speed.
GLOBAL_PATH_SOLVE_TIME_S = 5.0
#: The A*-thread's budget per replan, in expansions (not wall time, so that a simulated
#: walk does not depend on the machine's speed; about 2 ms each among 10 obstacles:
#: experiments/step_planner_bench.py).
THREAD_MAX_EXPANSIONS = 1500
#: The A*-thread's horizon (the paper's n_step).
THREAD_HORIZON_STEPS = 6
#: The A*-thread's step lengths [m]: the lattice's, up to the walk's 0.30 m steps (the
#: paper's experiment 2), not the reachable area's 0.36 m.
THREAD_STEP_LENGTHS_M = (-0.10, 0.0, 0.10, 0.20, 0.30)


@dataclass(frozen=True)
class ReplanRecord:
    """One plan of the A*-thread: the stance and swing feet it started from, and its result
    (steps, reached_goal, expanded nodes, budget, reason, wall time [s])."""

    stance: Footstep
    swing: Footstep
    plan: FootstepPlan


@dataclass
class GoalStepPlanner:
    """The A*-thread's planner for a goal (x_m, y_m, yaw_rad) in ``environment``.

    records: every plan made, in order (for the report).
    """

    environment: EnvironmentModel
    goal: tuple[float, float, float]
    config: StepPlannerConfig
    global_path: GlobalPath
    records: list[ReplanRecord] = field(default_factory=list)

    def plan(self, stance: Footstep, swing: Footstep) -> FootstepPlan:
        """The next footholds from ``stance`` (on the ground) and ``swing`` (to move next)."""
        plan = plan_footsteps(self.environment, (stance, swing), self.goal, self.config,
                              global_path=self.global_path)
        self.records.append(ReplanRecord(stance, swing, plan))
        if plan.budget_exhausted:
            _log.info("step plan from %s: budget exhausted after %d expansions; %d steps kept",
                      swing.foot, plan.expanded_nodes, len(plan.steps))
        return plan

    def next_steps(self, stance: Footstep, swing: Footstep, planned_before: int = 0
                   ) -> tuple[Footstep, ...]:
        """The footholds the ideal motion walks next, or () to keep the ``planned_before``
        steps planned before: at the goal, or when the plan has no step, or when it is a
        partial sequence (budget exhausted) shorter than two steps and shorter than those
        (the reason logged)."""
        if self.at_goal(stance, swing):
            return ()
        plan = self.plan(stance, swing)
        short = (not plan.reached_goal and len(plan.steps) < 2
                 and len(plan.steps) < planned_before)
        if not plan.steps or short:
            _log.warning("step plan from (%.3f, %.3f) and (%.3f, %.3f): %d steps (%s); the %d "
                         "steps planned before are kept", stance.x_m, stance.y_m, swing.x_m,
                         swing.y_m, len(plan.steps), plan.reason or "no reason given",
                         planned_before)
            return ()
        return plan.steps

    def at_goal(self, stance: Footstep, swing: Footstep, tol_m: float = 0.05,
                tol_deg: float = 10.0) -> bool:
        """Both feet stand side by side at the goal (mid-point within ``tol_m``, mean yaw
        within ``tol_deg``)."""
        distance_m, dyaw_rad = goal_error(stance, swing, self.goal)
        return distance_m <= tol_m and abs(dyaw_rad) <= math.radians(tol_deg)


def expected_walk_time_s(planner: GoalStepPlanner, start_delay_s: float) -> float:
    """A generous walk time [s] to the goal: the global path's length in steps of the
    longest forward lattice step, 1.5 times, plus 6 steps, at the nominal step time, after
    ``start_delay_s``, plus 2 s standing."""
    stride_m = max(planner.config.step_lengths_m)
    n = 1.5 * planner.global_path.length_m / stride_m + 6.0
    return start_delay_s + n * planner.config.nominal_step_time_s + 2.0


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
                            global_path_config: GlobalPathConfig | None = None
                            ) -> tuple[WalkingParameters, GoalStepPlanner]:
    """p_wp of the walk's first plan (the first ``horizon_steps`` footholds toward the goal
    from the feet standing at the origin, the right foot first) and the planner that plans
    the rest at every step. ValueError with the reason when the goal cannot be reached."""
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
        global_path_config = GlobalPathConfig(solve_time_s=GLOBAL_PATH_SOLVE_TIME_S)
    path = plan_global_path(environment, start_xy, goal_xy, global_path_config)
    if not path.solved:
        raise ValueError(f"no global path to the goal ({goal[0]:.2f}, {goal[1]:.2f}) m: "
                         f"{path.reason}")
    config = StepPlannerConfig(step_lengths_m=THREAD_STEP_LENGTHS_M,
                               horizon_steps=horizon_steps, margin_m=THREAD_MARGIN_M,
                               time_budget_s=None,
                               max_expanded_nodes=THREAD_MAX_EXPANSIONS,
                               heuristic_weight=THREAD_HEURISTIC_WEIGHT,
                               nominal_step_time_s=step_time_s,
                               default_swing_height_m=swing_height_m)
    planner = GoalStepPlanner(environment, goal, config, path)
    right = replace(right, step_time_s=step_time_s)
    left = replace(left, step_time_s=step_time_s)
    first = planner.plan(left, right)
    if not first.steps:
        raise ValueError(f"no first step toward the goal ({goal[0]:.2f}, {goal[1]:.2f}) m: "
                         f"{first.reason or 'the step planner found none'}")
    params = WalkingParameters(right, left, first.steps, double_support_ratio, com_height_m,
                               swing_height_m, swing_pitch_rad)
    return params, planner
