"""The A*-based step planner (paper 4.3): a sequence of footholds from where the robot
stands to a goal, among the obstacles and on the steppable surfaces of E.

The search runs on a lattice of steps in the stance-foot frame (x forward, y toward the
swing side, a yaw change): :func:`step_lattice`, every step inside the kinematically
reachable area (``lola.robot.parameters.REACHABLE_A``/``B``, paper Fig. 8) and the yaw
limit. A node is the pair of feet after a step (the foot just placed and the one that
swings next); positions are snapped to a grid of ``grid_m`` so that sequences that reach
the same pair merge. Every expansion evaluates all lattice steps at once
(:func:`lola.planning.step_planner_kernels.evaluate_footholds`: the surface and height of
the foothold, the simplified robot model R_A* against E's SSVs, the swing over obstacles,
step time and cost) and adds one step that places the swing foot exactly on its goal
footprint when that is reachable. R_A* is checked lazily: at an inner node when it is
taken from the queue (an invalid pair is dropped then, and its key barred), at a terminal
node when it is queued; the same pair is valid or not whatever way reaches it, so the
search's result is that of the eager check. Children valued above a queued terminal are
not queued: they would be taken after it.

The goal is reached when both feet stand side by side (``goal_step_width_m`` apart) at the
goal pose. With ``horizon_steps`` set, a node of that depth ends the search too, valued by
its cost so far plus a cost-to-go along the global path (or the straight line).

Optimality: every step costs at least ``cost_step + cost_distance_per_m * d`` for a swing
foot that moves ``d``, and no foot moves more than ``D`` in one step (the widest
displacement that the reachable area allows, :func:`max_foot_travel_m`); so
``h = (cost_step / D + cost_distance_per_m) * (d_right + d_left)``, with d the feet's
distances to their goal footprints, is a consistent lower bound, and the cost-to-go of a
horizon node is never below it. The first goal or horizon node taken from the queue is
then the cheapest one on the lattice: :func:`dijkstra_footsteps` (the same search with
h = 0) checks that. Below a node with a horizon, the exact search (weight 1) also takes
the larger direction-aware bound of :mod:`lola.planning.step_planner_bound` (how much the
lattice's steps can gain toward the carrot, turning included) and the heading-aware bound
of :class:`lola.planning.step_planner_bound.HeadingBound` (the horizon value's lateral
price in the terminal heading's frame); both hold for sequences of lattice steps, so near
the goal, where a step onto a goal footprint may come, they enter by their minimum with h
(consistent, and never above a horizon node's value). The children's values are computed
in :func:`lola.planning.step_planner_values.child_values`. The search loop runs in numba
(:func:`lola.planning.step_planner_search.search_kernel`, one call per plan);
:meth:`StepSearch.run_reference` is the Python loop whose plans it reproduces.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
import heapq
import math
import time

import numpy as np

from lola.geometry.ground import MAX_STEP_OVER_HEIGHT_M
from lola.planning.step_planner_bound import heading_bound, progress_gains
from lola.planning.step_planner_lattice import (
    horizon_carrot, lattice_foot_travel_m, lattice_hull_steps, matching_footholds, max_foot_travel_m, place_steps,
    step_lattice)
from lola.planning.step_planner_kernels import (
    clearance_ok, evaluate_footholds, kernel_foot_lines, kernel_params)
from lola.planning.step_planner_scene import kernel_scene
from lola.planning.step_planner_values import child_values, values_inputs
from lola.planning.step_planner_search import run_search
from lola.planning.step_source import standing_feet, step_violations
from lola.planning.types import Footstep, other_side
from lola.robot import parameters as lp
from lola.world.environment import EnvironmentModel, box_obstacle

__all__ = [
    "FootstepPlan",
    "KERNELS_READY",
    "StepPlannerConfig",
    "StepEvaluation",
    "compile_kernels",
    "dijkstra_footsteps",
    "horizon_carrot",
    "evaluate_steps",
    "lattice_foot_travel_m",
    "max_foot_travel_m",
    "plan_footsteps",
    "step_lattice",
]

#: The goal footprint is tried as a step from stance feet closer than this [m] (farther
#: than the reachable area's farthest point).
GOAL_STEP_RANGE_M = 0.6
#: The horizon value's cost of the mid-point's way across the feet's heading, per metre,
#: over its cost along it: a side-step pair moves the mid-point 0.12 m for about what a
#: forward pair pays for 0.6 m.
LATERAL_COST_FACTOR = 3.0
#: Two feet count as standing on their goal footprints within this [m].
GOAL_MATCH_TOL_M = 1e-6


@dataclass(frozen=True)
class StepPlannerConfig:
    """Parameters of the A* step planner (lengths m, angles deg, times s, costs unitless)."""

    #: The lattice: step lengths (stance frame x), widths (y toward the swing side) and
    #: yaw changes; combinations outside the reachable area (by ``grid_m``) are dropped.
    step_lengths_m: tuple[float, ...] = (-0.10, 0.0, 0.10, 0.20, 0.30, 0.36)
    step_widths_m: tuple[float, ...] = (0.18, 0.24, 0.30)
    yaw_changes_deg: tuple[float, ...] = (-15.0, -7.5, 0.0, 7.5, 15.0)
    #: Steps that turn are at most this long: long steps go straight. It also keeps the
    #: farthest a foot travels in a lattice step (the heuristic's bound) at the straight
    #: stride's 0.72 m instead of 0.78 m of a zig-zag of turning long steps.
    max_turning_step_length_m: float = 0.20
    #: Foothold positions are snapped to this grid.
    grid_m: float = 0.01
    #: Steps planned ahead (None: to the goal). The A*-thread plans 6.
    horizon_steps: int | None = None
    #: Wall-clock budget of one plan (None: none); when it runs out the best partial
    #: sequence is returned with ``budget_exhausted``.
    time_budget_s: float | None = 1.0
    #: The A*'s heuristic is multiplied by this (weighted A*): 1 finds the cheapest
    #: sequence on the lattice; w > 1 one that costs at most w times as much, in fewer
    #: expansions.
    heuristic_weight: float = 1.0
    #: Expansions at most (a bound for unreachable goals).
    max_expanded_nodes: int = 200_000
    #: Footholds farther than this from the bounding box of start and goal are not searched.
    search_margin_m: float = 2.0
    #: Distance of the two feet standing at the goal (sole origins).
    goal_step_width_m: float = lp.HIP_SPACING_M
    #: Smallest clearance of R_A* (feet and lower leg) to E.
    margin_m: float = 0.02
    #: Smallest clearance of R_A* to the SSVs of E whose top is above ``tall_height_m``
    #: (None: ``margin_m``): R_A* leaves out the thighs and hips, and it is checked where
    #: the foot lands, not along the swing, which passes the lower leg by what is too high
    #: to step over (the default: ``max_step_over_height_m``'s default).
    tall_margin_m: float | None = None
    tall_height_m: float = MAX_STEP_OVER_HEIGHT_M
    #: Largest height change of one step.
    max_step_up_m: float = 0.16
    #: Things under the swing path higher than this above the step's higher end cannot be
    #: stepped over.
    max_step_over_height_m: float = MAX_STEP_OVER_HEIGHT_M
    #: The swing apex clears what it passes over by this.
    swing_clearance_m: float = 0.05
    #: The walking pattern's default swing apex (above the higher end of the step).
    default_swing_height_m: float = 0.05
    #: Hip above the mean sole height at touch-down (for R_A*'s lower leg).
    hip_height_m: float = 0.88
    #: R_A*'s capsule radii: lower leg (as lola.robot.ssv_model) and foot.
    shank_radius_m: float = 0.055
    foot_radius_m: float = 0.035
    #: Step time: nominal, plus this per metre of height change, plus this to step over.
    nominal_step_time_s: float = lp.STEP_TIME_S
    step_time_per_m_height_s: float = 1.0
    step_over_time_s: float = 0.2
    #: Step cost: per step, per metre the swing foot travels, per radian of yaw change,
    #: per metre off the nominal width, per metre backward, per metre of height change,
    #: per step over an obstacle (and, below, per metre beyond the nominal step length).
    cost_step: float = 1.0
    cost_distance_per_m: float = 1.0
    cost_yaw_per_rad: float = 0.5
    cost_width_per_m: float = 1.0
    cost_backward_per_m: float = 2.0
    cost_height_per_m: float = 2.0
    cost_step_over: float = 0.5
    #: Per metre a step is longer (stance frame x) than ``nominal_step_length_m``: long
    #: steps only where they are needed (to step over something), not to save steps.
    cost_long_step_per_m: float = 0.0
    #: The nominal step length whose cost per metre of progress values the rest of the way
    #: at the horizon.
    nominal_step_length_m: float = 0.30

    def validate(self) -> None:
        """Raise ValueError naming the field of a value the planner cannot use."""
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name in ("step_lengths_m", "step_widths_m", "yaw_changes_deg"):
                if len(v) == 0 or not all(math.isfinite(float(a)) for a in v):
                    raise ValueError(f"{f.name} must be a non-empty list of finite values")
            elif f.name == "horizon_steps":
                if v is not None and (int(v) != v or v < 1):
                    raise ValueError(f"horizon_steps must be None or >= 1, got {v}")
            elif f.name == "time_budget_s":
                if v is not None and not (math.isfinite(v) and v > 0):
                    raise ValueError(f"time_budget_s must be None or > 0, got {v}")
            elif f.name == "tall_margin_m":
                if v is not None and not (math.isfinite(v) and v >= self.margin_m):
                    raise ValueError(f"tall_margin_m must be None or >= margin_m, got {v}")
            elif f.name == "max_expanded_nodes":
                if int(v) != v or v < 1:
                    raise ValueError(f"max_expanded_nodes must be >= 1, got {v}")
            elif not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f"{f.name} must be finite and >= 0, got {v}")
        if self.heuristic_weight < 1.0:
            raise ValueError(f"heuristic_weight must be >= 1, got {self.heuristic_weight}")
        for name in ("grid_m", "goal_step_width_m", "nominal_step_length_m", "cost_step",
                     "nominal_step_time_s"):
            if getattr(self, name) <= 0.0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")
        if len(step_lattice(self)) == 0:
            raise ValueError("the step lattice has no step inside the reachable area")


@dataclass(frozen=True)
class FootstepPlan:
    """A planned sequence of footholds.

    steps: alternating feet, z, step time and swing height filled in (swing_height_m None:
    the pattern's default). reached_goal: the sequence ends with both feet side by side at
    the goal. expanded_nodes: A* expansions. cost: the sequence's cost (at a horizon, plus
    the cost-to-go). budget_exhausted: the time or expansion budget ran out and ``steps``
    is the best partial sequence. reason: why the goal is not reached ("" if it is, or if
    the horizon ended the plan). planning_time_s: wall-clock time of the plan.
    """

    steps: tuple[Footstep, ...]
    reached_goal: bool
    expanded_nodes: int
    cost: float
    budget_exhausted: bool = False
    reason: str = ""
    planning_time_s: float = 0.0


def _extra_margins(scene, config: StepPlannerConfig) -> np.ndarray:
    """Per SSV of E: the clearance it needs beyond ``margin_m`` (tall ones) [m]."""
    if config.tall_margin_m is None:
        return np.zeros(len(scene.ssv_top))
    return np.where(scene.ssv_top > config.tall_height_m,
                    config.tall_margin_m - config.margin_m, 0.0)


def _check_start_goal(start, goal) -> tuple[Footstep, Footstep, tuple[float, float, float]]:
    try:
        stance, swing = start
    except (TypeError, ValueError):
        raise ValueError(f"start must be the (stance, swing) Footsteps, got {start!r}") from None
    for f in (stance, swing):
        if not isinstance(f, Footstep):
            raise ValueError(f"start must hold two Footsteps, got {f!r}")
        if not all(math.isfinite(v) for v in (f.x_m, f.y_m, f.z_m, f.yaw_rad)):
            raise ValueError(f"start foot {f.foot!r} is not finite: {f}")
    if swing.foot != other_side(stance.foot):
        raise ValueError("start must be one right and one left foot (stance, swing)")
    try:
        g = tuple(float(v) for v in goal)
    except (TypeError, ValueError):
        raise ValueError(f"goal must be (x_m, y_m, yaw_rad), got {goal!r}") from None
    if len(g) != 3 or not all(math.isfinite(v) for v in g):
        raise ValueError(f"goal must be three finite numbers (x_m, y_m, yaw_rad), got {goal!r}")
    return stance, swing, g


def plan_footsteps(environment: EnvironmentModel, start, goal,
                   config: StepPlannerConfig | None = None, *, global_path=None,
                   excluded_first=()) -> FootstepPlan:
    """A* footstep plan from ``start`` = (stance, swing) Footsteps to ``goal`` = (x_m, y_m,
    yaw_rad) in E. ``global_path``: an object with ``remaining_length_m(xy)`` (the OMPL
    path of :mod:`lola.planning.global_path`) that values the rest of the way at the
    horizon; None: the straight line. ``excluded_first``: (x_m, y_m, yaw_rad) footholds the
    first step may not take (rejected by the parameter optimization). See the module
    docstring."""
    return _search(environment, start, goal, config, global_path, use_heuristic=True,
                   excluded_first=excluded_first)


def dijkstra_footsteps(environment: EnvironmentModel, start, goal,
                       config: StepPlannerConfig | None = None, *, global_path=None
                       ) -> FootstepPlan:
    """The same search as :func:`plan_footsteps` with a zero heuristic: uniform-cost
    search over the whole lattice (the reference for the A*'s optimality)."""
    return _search(environment, start, goal, config, global_path, use_heuristic=False)


@dataclass(frozen=True)
class StepEvaluation:
    """What the planner finds of footholds of one swing foot (arrays, one entry each).

    valid: the step may be taken. z_m: the foothold's height (NaN if invalid on its surface).
    swing_height_m: the apex needed to clear what the swing passes over (NaN: the default).
    step_time_s, cost: of the step (NaN, inf if invalid). clearance_m: of R_A* (feet and
    lower leg) to E, at most ``step_planner_kernels.CLEARANCE_CAP_M`` (NaN where the surface already rules it out).
    """

    valid: np.ndarray
    z_m: np.ndarray
    swing_height_m: np.ndarray
    step_time_s: np.ndarray
    cost: np.ndarray
    clearance_m: np.ndarray


def evaluate_steps(environment: EnvironmentModel, stance: Footstep, swing: Footstep,
                   footholds_xy_yaw, config: StepPlannerConfig | None = None) -> StepEvaluation:
    """The planner's checks of footholds (n, 3: x_m, y_m, yaw_rad) for the foot ``swing``
    (where it stands now) with ``stance`` on the ground: the surface pose, the height
    change, R_A* against E, the swing over obstacles, time and cost (not the reachable
    area: see :func:`lola.planning.step_source.step_violations`)."""
    config = StepPlannerConfig() if config is None else config
    config.validate()
    stance, swing, _ = _check_start_goal((stance, swing), (0.0, 0.0, 0.0))
    cand = np.ascontiguousarray(np.asarray(footholds_xy_yaw, dtype=float).reshape(-1, 3))
    if not np.all(np.isfinite(cand)):
        raise ValueError("footholds must be finite (x_m, y_m, yaw_rad) rows")
    return _evaluate(kernel_scene(environment), config, stance, swing, cand)


def _evaluate(scene, config, stance: Footstep, swing: Footstep, cand) -> StepEvaluation:
    m = len(cand)
    valid = np.zeros(m, dtype=np.bool_)
    out = [np.empty(m) for _ in range(5)]
    pose = lambda f: np.array([f.x_m, f.y_m, f.z_m, f.yaw_rad])  # noqa: E731
    evaluate_footholds(cand, pose(stance), pose(swing), 1.0 if swing.foot == "left" else -1.0,
                       np.ascontiguousarray(lp.FOOT_OUTLINE_M, dtype=float),
                       kernel_foot_lines(config.foot_radius_m), scene.P, scene.kind, scene.rad,
                       scene.cen, scene.bnd, _extra_margins(scene, config), scene.obs_v, scene.obs_off, scene.obs_top,
                       scene.surf_v, scene.surf_off, scene.surf_plane, kernel_params(config),
                       valid, *out)
    return StepEvaluation(valid, *out)


def _blocked_goal(scene, config, goal_feet: dict) -> str:
    """Why the feet cannot stand at the goal ("" if they can): each goal footprint checked
    as a step beside the other."""
    for side in ("right", "left"):
        me, other = goal_feet[side], goal_feet[other_side(side)]
        ev = _evaluate(scene, config, other, me, np.array([[me.x_m, me.y_m, me.yaw_rad]]))
        if not ev.valid[0]:
            c = ev.clearance_m[0]
            why = (f"R_A* clearance {c:.3f} m short of its margin" if math.isfinite(c)
                   else "it lies partly on a surface or the height differs too much")
            return f"the {side} foot cannot stand at the goal: {why}"
    return ""


#: The search's numba kernels have been compiled (or loaded from numba's cache) in this
#: process: see compile_kernels.
KERNELS_READY = False


def compile_kernels() -> None:
    """Plan a short walk once per process, before any budget's clock starts: on a cold
    cache the kernels' first compilation takes seconds, which a search's budget is not
    for."""
    global KERNELS_READY
    KERNELS_READY = True
    from lola.planning.global_path import GlobalPath

    env = EnvironmentModel([box_obstacle(0, [0.6, 0.4, 0.1], [0.1, 0.1, 0.2])])
    start = (Footstep("right", 0.0, -0.1), Footstep("left", 0.0, 0.1))
    # the argument types of a walk's searches (a global path's read-only points, a first
    # foothold excluded, the exact and the weighted search), so that none compiles mid-walk
    path = GlobalPath(np.array([[0.0, 0.0], [0.6, 0.0]]), True, "", 0.6, math.inf, 0.0)
    for weight, excluded in ((3.0, ()), (3.0, ((0.3, -0.1, 0.0),)), (1.0, ())):
        config = StepPlannerConfig(time_budget_s=None, horizon_steps=2,
                                   heuristic_weight=weight)
        for global_path in (None, path):
            _search(env, start, (0.6, 0.0, 0.0), config, global_path, True, excluded)


def _search(environment, start, goal, config, global_path, use_heuristic,
            excluded_first=()) -> FootstepPlan:
    if not KERNELS_READY:
        compile_kernels()
    t0 = time.perf_counter()
    config = StepPlannerConfig() if config is None else config
    config.validate()
    stance, swing, goal = _check_start_goal(start, goal)
    scene = kernel_scene(environment)
    search = StepSearch(scene, config, stance, swing, goal, global_path, use_heuristic, t0)
    search.excluded_first = np.array([[float(v) for v in e] for e in excluded_first],
                                     dtype=float).reshape(-1, 3)
    blocked = _blocked_goal(scene, config, search.goal_feet)
    if blocked:
        return FootstepPlan((), False, 0, math.inf, False, blocked, time.perf_counter() - t0)
    return search.run()


class StepSearch:
    """One A* (or uniform-cost) search; nodes are kept in parallel lists.

    A node is the foot just placed (side, pose x y z yaw); its parent placed the other
    foot, which swings next. Values: a goal node is worth its cost; a horizon node its
    cost plus :meth:`_to_go`; an inner node is queued at its cost plus a lower bound of
    both (zero for the uniform-cost search)."""

    def __init__(self, scene, config, stance, swing, goal, global_path, use_heuristic, t0):
        self.scene, self.cfg, self.t0 = scene, config, t0
        self.use_h = use_heuristic
        self.excluded_first = np.zeros((0, 3))
        self.params = kernel_params(config)
        self.extra = _extra_margins(scene, config)
        self.lattice = step_lattice(config)
        self.lattice_far = lattice_hull_steps(self.lattice)
        self.outline = np.ascontiguousarray(lp.FOOT_OUTLINE_M, dtype=float)
        self.foot_lines = kernel_foot_lines(config.foot_radius_m)
        gr, gl = standing_feet(config.goal_step_width_m, goal[0], goal[1], goal[2])
        self.goal = goal
        self.goal_feet = {f.foot: Footstep(f.foot, f.x_m, f.y_m,
                                           scene.height_at(f.x_m, f.y_m), f.yaw_rad)
                          for f in (gr, gl)}
        self.goal_xy = {k: np.array([f.x_m, f.y_m]) for k, f in self.goal_feet.items()}
        self.goal_feet_arr = np.array([[f.x_m, f.y_m, f.z_m, f.yaw_rad] for f in
                                       (self.goal_feet["right"], self.goal_feet["left"])])
        self.travel_reach_m = max_foot_travel_m()
        self.travel_first_m = max_foot_travel_m(stance, swing)
        # snapping moves the old and the new foothold by up to grid_m / sqrt(2) each
        self.snap_m = math.sqrt(0.5) * config.grid_m
        self.travel_lattice_m = lattice_foot_travel_m(self.lattice) + 2.0 * self.snap_m
        L = config.nominal_step_length_m
        self.go_per_m = (config.cost_step + 2.0 * L * config.cost_distance_per_m) / L
        # turning: a step turns a foot at most MAX_STEP_YAW_RAD, both feet turn
        self.turn_per_rad = (config.cost_step / lp.MAX_STEP_YAW_RAD
                             + 2.0 * config.cost_yaw_per_rad)
        self.gains = progress_gains(self.lattice, config, self.go_per_m, self.snap_m,
                                    self.turn_per_rad) if (
            config.horizon_steps is not None and use_heuristic
            and config.heuristic_weight == 1.0) else None
        self.heading = heading_bound(self.lattice, config, self.go_per_m, self.snap_m,
                                     LATERAL_COST_FACTOR) if (
            config.horizon_steps is not None and use_heuristic
            and config.heuristic_weight == 1.0) else None
        mid0 = 0.5 * np.array([stance.x_m + swing.x_m, stance.y_m + swing.y_m])
        self.carrot, self.carrot_rest_m = horizon_carrot(global_path, mid0,
                                                         np.array(goal[:2]), config)
        self._compiled_inputs()
        pts = np.array([[stance.x_m, stance.y_m], [swing.x_m, swing.y_m], goal[:2]])
        self.lo = pts.min(axis=0) - config.search_margin_m
        self.hi = pts.max(axis=0) + config.search_margin_m
        self.g = float(config.grid_m)
        self.side: list[str] = []
        self.pose: list[np.ndarray] = []
        self.at_goal: list[bool] = []
        self.parent: list[int] = []
        self.depth: list[int] = []
        self.cost: list[float] = []
        self.step: list[tuple[float, float | None]] = []
        self.node_key: list[tuple] = []
        #: R_A* checked at the node's foothold (inner nodes are checked when taken from
        #: the queue, terminal ones when queued)
        self.checked: list[bool] = []
        self.keys: dict[tuple, float] = {}
        #: The least value of a queued terminal node: no child valued above it is popped
        #: before that node, so none is queued.
        self.upper = math.inf
        sw = self._add(swing.foot, np.array([swing.x_m, swing.y_m, swing.z_m, swing.yaw_rad]),
                       self._at_goal(swing.foot, swing.x_m, swing.y_m, swing.yaw_rad),
                       -1, -1, 0.0, (0.0, None), ())
        self.root = self._add(stance.foot, np.array([stance.x_m, stance.y_m, stance.z_m,
                                                     stance.yaw_rad]),
                              self._at_goal(stance.foot, stance.x_m, stance.y_m,
                                            stance.yaw_rad), sw, 0, 0.0, (0.0, None), ())

    def _compiled_inputs(self) -> None:
        """The arrays of :func:`lola.planning.step_planner_values.child_values`."""
        self.C, self.goal_arr, self.gains_arrays, self.heading_arrays = values_inputs(
            self, LATERAL_COST_FACTOR, GOAL_STEP_RANGE_M, GOAL_MATCH_TOL_M)

    def _at_goal(self, side, x, y, yaw) -> bool:
        gf = self.goal_feet[side]
        return bool(abs(x - gf.x_m) < GOAL_MATCH_TOL_M and abs(y - gf.y_m) < GOAL_MATCH_TOL_M
                    and abs(math.remainder(yaw - gf.yaw_rad, 2 * math.pi)) < 1e-9)

    def _add(self, side, pose, at_goal, parent, depth, cost, step, key) -> int:
        self.side.append(side)
        self.pose.append(pose)
        self.at_goal.append(at_goal)
        self.parent.append(parent)
        self.depth.append(depth)
        self.cost.append(cost)
        self.step.append(step)
        self.node_key.append(key)
        self.checked.append(True)
        return len(self.side) - 1

    def _h_goal(self, xy, yaw, side, next_xy, next_yaw, next_side) -> np.ndarray:
        """A lower bound of the cost to the goal when the foot ``side`` has just been placed
        at (xy, yaw) and the other foot, at (next_xy, next_yaw), swings next: each foot
        needs as many steps of its own as its distance and its yaw error require (its first
        step moves it at most travel_first_m, its last, onto the goal footprint,
        travel_reach_m, the others travel_lattice_m; the yaw 2 MAX_STEP_YAW_RAD a step),
        the feet alternate, and each step costs at least cost_step plus
        cost_distance_per_m per metre the foot moves. Returns (bound, steps)."""
        c = self.cfg
        counts, dist = [], 0.0
        for p, w, s in ((next_xy, next_yaw, next_side), (xy, yaw, side)):
            gf = self.goal_feet[s]
            d = np.hypot(p[..., 0] - gf.x_m, p[..., 1] - gf.y_m)
            dyaw = np.abs(np.remainder(np.asarray(w) - gf.yaw_rad + np.pi, 2 * np.pi) - np.pi)
            beyond = d - self.travel_first_m - self.travel_reach_m
            n_d = np.where(d <= self.travel_first_m, 1.0,
                           2.0 + np.ceil(np.maximum(beyond, 0.0) / self.travel_lattice_m - 1e-9))
            n = np.maximum(n_d, np.ceil(dyaw / (2.0 * lp.MAX_STEP_YAW_RAD) - 1e-9))
            n = np.where((d < GOAL_MATCH_TOL_M) & (dyaw < 1e-9), 0.0, np.maximum(n, 1.0))
            counts.append(n)
            dist = dist + d
        steps = np.maximum(2.0 * counts[0] - 1.0, 2.0 * counts[1])
        return c.cost_step * steps + c.cost_distance_per_m * dist, steps

    def _to_go(self, xy: np.ndarray, other_xy: np.ndarray, h_adm: np.ndarray,
               yaw=None, other_yaw=None) -> np.ndarray:
        """The value of the rest of the way after a horizon node: the nominal cost per metre
        of the feet's mid-point to the carrot, the part across the feet's heading
        LATERAL_COST_FACTOR times dearer (side steps), and along the global path from
        there; plus the turn toward the carrot (toward the goal's yaw within a step of
        it); never below the admissible bound ``h_adm``. Without yaws, the straight line
        (never above the value with them: fwd + k lat >= the distance)."""
        mid = 0.5 * (xy + other_xy)
        dx = self.carrot[0] - mid[..., 0]
        dy = self.carrot[1] - mid[..., 1]
        r = np.hypot(dx, dy)
        if yaw is None:
            return np.maximum(h_adm, self.go_per_m * (r + self.carrot_rest_m))
        heading = np.arctan2(np.sin(yaw) + np.sin(other_yaw), np.cos(yaw) + np.cos(other_yaw))
        c, s_ = np.cos(heading), np.sin(heading)
        fwd = np.abs(c * dx + s_ * dy)
        lat = np.abs(-s_ * dx + c * dy)
        far = (r + self.carrot_rest_m) > self.cfg.nominal_step_length_m
        target = np.where(far, np.arctan2(dy, dx), self.goal[2])
        turn = np.abs(np.remainder(target - heading + np.pi, 2.0 * np.pi) - np.pi)
        value = (self.go_per_m * (fwd + LATERAL_COST_FACTOR * lat + self.carrot_rest_m)
                 + self.turn_per_rad * turn)
        return np.maximum(h_adm, value)

    def _bound(self, xy, yaw, other_xy, side, h_adm, goal_steps, steps_left: int,
               j=None) -> np.ndarray:
        """A lower bound of the value of every goal or horizon node ``steps_left`` steps
        below nodes whose foot ``side`` was just placed at (xy, yaw), the other standing at
        ``other_xy`` (``h_adm``, ``goal_steps``: their :meth:`_h_goal`). Each step costs
        cost_step plus cost_distance_per_m per metre the foot moves, and moves the feet's
        mid-point half as far as the foot; the foot moves at most: in the next step, the
        farthest lattice step (or its goal footprint); later, travel_lattice_m, and one goal
        footprint step travel_reach_m (see the module docstring)."""
        if self.cfg.horizon_steps is None:
            return h_adm
        c = self.cfg
        mid = 0.5 * (xy + other_xy)
        r = np.hypot(mid[..., 0] - self.carrot[0], mid[..., 1] - self.carrot[1])
        sign = 1.0 if side == "right" else -1.0  # the next swing foot is the other one
        cy, sy = np.cos(yaw)[:, None], np.sin(yaw)[:, None]
        lx, ly = self.lattice[:, 0][None, :], sign * self.lattice[:, 1][None, :]
        nx = xy[:, 0:1] + cy * lx - sy * ly
        ny = xy[:, 1:2] + sy * lx + cy * ly
        nxt = np.max(np.hypot(nx - other_xy[0], ny - other_xy[1]), axis=1) + self.snap_m
        goal_next = self.goal_xy[other_side(side)]
        nxt = np.maximum(nxt, np.where(
            np.hypot(xy[:, 0] - goal_next[0], xy[:, 1] - goal_next[1]) < GOAL_STEP_RANGE_M,
            float(np.hypot(*(goal_next - other_xy))), 0.0))
        travel = nxt + (steps_left - 1) * self.travel_lattice_m
        near_goal = (np.minimum(np.hypot(xy[:, 0] - goal_next[0], xy[:, 1] - goal_next[1]),
                                np.hypot(*(self.goal_xy[side][None, :] - xy).T))
                     <= travel + GOAL_STEP_RANGE_M)
        travel = travel + np.where(near_goal, self.travel_reach_m - self.travel_lattice_m, 0.0)
        best = None
        for x in (np.zeros_like(r), np.minimum(2.0 * r, travel)):
            v = (steps_left * c.cost_step + c.cost_distance_per_m * x
                 + self.go_per_m * (np.maximum(0.0, r - 0.5 * x) + self.carrot_rest_m))
            best = v if best is None else np.minimum(best, v)
        if self.gains is not None:
            best = np.maximum(best, self.gains.bound(
                self.cfg, self.go_per_m, self.carrot, self.carrot_rest_m, self.goal_xy.values(),
                GOAL_STEP_RANGE_M, xy, yaw, other_xy, side, nx, ny, mid, r, steps_left, h_adm))
        if self.heading is not None and j is not None:
            best = np.maximum(best, self._heading_bound(xy, yaw, mid, r, side, j, steps_left,
                                                        h_adm))
        # the goal is a terminal below only if it can be reached in the steps left
        return np.where(goal_steps <= steps_left, np.minimum(h_adm, best), best)

    def _heading_bound(self, xy, yaw, mid, r, side, j, steps_left: int, h_adm
                       ) -> np.ndarray:
        """The :class:`lola.planning.step_planner_bound.HeadingBound` of nodes placed by
        lattice steps j (-inf where j < 0, a goal footprint step); where a goal footprint
        step may come in the steps left, its minimum with the goal bound ``h_adm``."""
        hb, c = self.heading, self.cfg
        out = np.full(len(r), -np.inf)
        ok = j >= 0
        if not np.any(ok):
            return out
        dist_goal = np.min([np.hypot(mid[ok, 0] - g[0], mid[ok, 1] - g[1])
                            for g in self.goal_xy.values()], axis=0)
        near = dist_goal <= (GOAL_STEP_RANGE_M + self.gains.half_span_m
                             + (steps_left - 1) * hb.max_mid_step_m)
        dx, dy = self.carrot[0] - mid[ok, 0], self.carrot[1] - mid[ok, 1]
        cy, sy = np.cos(yaw[ok]), np.sin(yaw[ok])
        px, py = cy * dx + sy * dy, -sy * dx + cy * dy
        rr = r[ok]
        reach = steps_left * hb.max_mid_step_m
        eps = np.where((reach < rr) & (rr - reach + self.carrot_rest_m > c.nominal_step_length_m),
                       np.arcsin(np.minimum(reach / np.maximum(rr, 1e-12), 1.0)), np.inf)
        alpha = np.arctan2(py, px)
        e = np.abs(np.remainder(alpha[:, None] - hb.psi_rad[None, :] + np.pi, 2 * np.pi) - np.pi)
        turn = self.turn_per_rad * np.maximum(0.0, e - eps[:, None])
        v = hb.bound(0 if side == "right" else 1, j[ok], steps_left, self.go_per_m * px,
                     self.go_per_m * py, turn)
        v = steps_left * c.cost_step + self.go_per_m * self.carrot_rest_m + v
        out[ok] = np.where(near, np.minimum(v, np.broadcast_to(h_adm, r.shape)[ok]), v)
        return out

    def _candidates(self, n: int) -> np.ndarray:
        """World (x, y, yaw) of the lattice steps from node n's placed foot, snapped, plus
        the swing foot's goal footprint when reachable."""
        pose = self.pose[n]
        swing_side = other_side(self.side[n])
        sign = 1.0 if swing_side == "left" else -1.0
        c = place_steps(np.array([pose[0], pose[1], pose[3]]), sign, self.lattice)
        c[:, :2] = np.round(c[:, :2] / self.g) * self.g
        inside = np.all((c[:, :2] >= self.lo) & (c[:, :2] <= self.hi), axis=1)
        j = np.arange(len(c))
        c, j = c[inside], j[inside]
        if self.at_goal[n] and n != self.root:
            c, j = c[:0], j[:0]  # after a goal footprint step only the other foot's follows
        if n == self.root and len(self.excluded_first):
            keep = ~matching_footholds(c, self.excluded_first, 0.5 * self.g)
            c, j = c[keep], j[keep]
        gf = self.goal_feet[swing_side]
        if math.hypot(gf.x_m - pose[0], gf.y_m - pose[1]) < GOAL_STEP_RANGE_M:
            st = Footstep(self.side[n], pose[0], pose[1], pose[2], pose[3])
            if not step_violations(st, gf) and not (
                    n == self.root and matching_footholds(np.array([[gf.x_m, gf.y_m, gf.yaw_rad]]),
                                                self.excluded_first, 0.5 * self.g)[0]):
                c = np.vstack([c, [gf.x_m, gf.y_m, gf.yaw_rad]])
                j = np.append(j, -1)
        return np.ascontiguousarray(c), j

    def _expand(self, n: int, heap: list, counter: list) -> int:
        """Queue node n's valid children; returns how many steps from n are valid."""
        cand, jl = self._candidates(n)
        m = len(cand)
        if m == 0:
            return 0
        valid = np.zeros(m, dtype=np.bool_)
        z, sw, tt, cost, clr = (np.empty(m) for _ in range(5))
        sc = self.scene
        swing_side = other_side(self.side[n])
        side_sign = 1.0 if swing_side == "left" else -1.0
        depth = self.depth[n] + 1
        H = self.cfg.horizon_steps
        terminal_depth = H is not None and depth >= H
        # R_A* now for terminal children, for inner ones when they are taken from the queue
        evaluate_footholds(cand, self.pose[n], self.pose[self.parent[n]], side_sign,
                           self.outline, self.foot_lines, sc.P, sc.kind, sc.rad, sc.cen, sc.bnd,
                           self.extra, sc.obs_v, sc.obs_off, sc.obs_top, sc.surf_v, sc.surf_off,
                           sc.surf_plane, self.params, valid, z, sw, tt, cost, clr, False,
                           terminal_depth)
        idx = np.flatnonzero(valid)
        gxy = self.goal_xy[swing_side]
        at_goal = np.hypot(cand[idx, 0] - gxy[0], cand[idx, 1] - gxy[1]) < GOAL_MATCH_TOL_M
        goal = at_goal & self.at_goal[n]
        if not terminal_depth and np.any(goal):
            keep = np.array([not gl or self._clear(np.array([cand[i, 0], cand[i, 1], z[i],
                                                              cand[i, 2]]), n, side_sign)
                             for i, gl in zip(idx, goal)], dtype=bool)
            idx, at_goal, goal = idx[keep], at_goal[keep], goal[keep]
        self._last = (cand[idx], z[idx], n, side_sign, terminal_depth)
        if idx.size == 0:
            return 0
        cand, z, sw, tt, jl = cand[idx], z[idx], sw[idx], tt[idx], jl[idx]
        g = self.cost[n] + cost[idx]
        here = self.pose[n][:2]
        h, goal_steps, value = np.empty(len(g)), np.empty(len(g)), np.empty(len(g))
        child_values(self.C, self.goal_arr, self.lattice, np.ascontiguousarray(cand), jl,
                     np.ascontiguousarray(here), float(self.pose[n][3]),
                     0 if swing_side == "right" else 1, H - depth if H is not None else 0,
                     terminal_depth or H is None, self.gains is not None, *self.gains_arrays,
                     self.heading is not None, *self.heading_arrays, h, goal_steps, value)
        if terminal_depth:
            f = g + np.where(goal, 0.0, value)
            terminal = np.ones(len(g), dtype=bool)
        else:
            if H is None:
                bound = h
            else:
                bound = np.where(goal_steps <= H - depth, np.minimum(h, value), value)
            if not self.use_h:
                bound = 0.0
            elif self.cfg.heuristic_weight > 1.0:
                # weighted A*: the informed estimate of the rest (the horizon value from
                # here), inflated; not admissible, the weight forfeits optimality anyway
                to_go = np.empty(len(g))
                child_values(self.C, self.goal_arr, self.lattice, np.ascontiguousarray(cand),
                             jl, np.ascontiguousarray(here), float(self.pose[n][3]),
                             0 if swing_side == "right" else 1, 0, True, False,
                             *self.gains_arrays, False, *self.heading_arrays, h, goal_steps,
                             to_go)
                bound = self.cfg.heuristic_weight * np.maximum(bound, to_go)
            f = g + np.where(goal, 0.0, bound)
            terminal = goal
        keep = f <= self.upper
        if not np.all(keep):
            cand, z, sw, tt, g, f = cand[keep], z[keep], sw[keep], tt[keep], g[keep], f[keep]
            at_goal, terminal, goal = at_goal[keep], terminal[keep], goal[keep]
        if np.any(terminal):
            self.upper = min(self.upper, float(np.min(f[terminal])))
        gi = np.round(cand[:, :2] / self.g).astype(np.int64)
        yi = np.round(np.degrees(cand[:, 2]) * 100.0).astype(np.int64)
        tail = (self.node_key[n][:4] if n != self.root else
                (round(self.pose[n][0] / self.g), round(self.pose[n][1] / self.g),
                 round(math.degrees(self.pose[n][3]) * 100), self.at_goal[n]),
                depth if H is not None else -1)
        poses = np.column_stack([cand[:, 0], cand[:, 1], z, cand[:, 2]])
        keys, push = self.keys, heapq.heappush
        for (ix, iy), iyaw, ag, gv, fv, pose, t, swh, term, gl in zip(
                gi.tolist(), yi.tolist(), at_goal.tolist(), g.tolist(), f.tolist(), poses,
                tt.tolist(), sw.tolist(), terminal.tolist(), goal.tolist()):
            key = (ix, iy, iyaw, ag) + tail
            if keys.get(key, math.inf) <= gv + 1e-12:
                continue
            keys[key] = gv
            k = self._add(swing_side, pose, ag, n, depth, gv,
                          (t, None if math.isnan(swh) else swh), key)
            self.checked[k] = terminal_depth or gl
            counter[0] += 1
            push(heap, (fv, -gv, counter[0], k, term, gl))
        return int(idx.size)

    def _clear(self, foothold: np.ndarray, stance: int, side_sign: float) -> bool:
        """R_A*'s check of a foothold (x, y, z, yaw) from node ``stance``."""
        sc = self.scene
        return bool(clearance_ok(foothold, self.pose[stance], side_sign, self.foot_lines, sc.P,
                                 sc.kind, sc.rad, sc.cen, sc.bnd, self.extra, self.params))

    def _any_clear_child(self) -> bool:
        """Whether a child of the last expansion keeps R_A*'s margin."""
        cand, z, n, side_sign, checked = self._last
        return checked or any(
            self._clear(np.array([c[0], c[1], zi, c[2]]), n, side_sign)
            for c, zi in zip(cand, z))

    def _node_to_go(self, n: int) -> float:
        """_to_go of node n (compiled)."""
        other = self.pose[self.parent[n]]
        out = np.empty((3, 1))
        child_values(self.C, self.goal_arr, self.lattice, self.pose[n][[0, 1, 3]][None, :],
                     np.full(1, -1, np.int64), np.ascontiguousarray(other[:2]), float(other[3]),
                     0 if self.side[n] == "right" else 1, 0, True, False, *self.gains_arrays,
                     False, *self.heading_arrays, out[0], out[1], out[2])
        return float(out[2, 0])

    def _plan(self, n: int, value: float, reached: bool, expanded: int, exhausted: bool,
              reason: str) -> FootstepPlan:
        steps = []
        while n != self.root and self.depth[n] > 0:
            p = self.pose[n]
            t, h = self.step[n]
            steps.append(Footstep(self.side[n], float(p[0]), float(p[1]), float(p[2]),
                                  float(p[3]), t, h))
            n = self.parent[n]
        return FootstepPlan(tuple(reversed(steps)), reached, expanded, float(value), exhausted,
                            reason, time.perf_counter() - self.t0)

    def run(self, lazy: bool = True) -> FootstepPlan:
        """The search in numba (:func:`lola.planning.step_planner_search.search_kernel`);
        ``lazy``: the tables' bounds of an inner child when it first comes to the top of the
        queue (same result; see that module)."""
        cfg, n0 = self.cfg, self.root
        if self.at_goal[n0] and self.at_goal[self.parent[n0]]:
            return self._plan(n0, 0.0, True, 0, False, "")
        return run_search(self, lazy)

    def run_reference(self) -> FootstepPlan:
        """The search in Python (heapq, dict, node lists): the reference of :meth:`run`."""
        heap: list = []
        counter = [0]
        cfg = self.cfg
        n0 = self.root
        if self.at_goal[n0] and self.at_goal[self.parent[n0]]:
            return self._plan(n0, 0.0, True, 0, False, "")
        heapq.heappush(heap, (0.0, 0.0, 0, n0, False, False))
        expanded = 0
        best = (math.inf, n0)  # the best partial: cost so far plus the value of the rest
        while heap:
            f, _, _, n, terminal, goal = heapq.heappop(heap)
            if terminal:
                return self._plan(n, f, goal, expanded, False, "")
            if n != n0 and self.keys[self.node_key[n]] < self.cost[n] - 1e-12:
                continue  # a cheaper way to the same pair was found after this one
            if not self.checked[n]:
                self.checked[n] = True
                if not self._clear(self.pose[n], self.parent[n],
                                   1.0 if self.side[n] == "left" else -1.0):
                    self.keys[self.node_key[n]] = -math.inf  # the pair is invalid
                    continue
            over_time = (cfg.time_budget_s is not None
                         and time.perf_counter() - self.t0 > cfg.time_budget_s)
            if over_time or expanded >= cfg.max_expanded_nodes:
                why = (f"time budget {cfg.time_budget_s} s" if over_time
                       else f"{cfg.max_expanded_nodes} expansions")
                return self._plan(best[1], best[0], False, expanded, True,
                                  f"search budget exhausted ({why}): best partial sequence")
            expanded += 1
            if self._expand(n, heap, counter) and n != n0:
                # a partial sequence ends only where the search could go on (no dead end)
                partial = (self.cost[n] + self._node_to_go(n), n)
                if partial < best and self._any_clear_child():
                    best = partial
        return self._plan(best[1], best[0], False, expanded, False,
                          f"no step sequence on the lattice reaches the goal within "
                          f"{cfg.search_margin_m} m of start and goal ({expanded} expansions)")
