"""The walking report: what a run did, measured from the monitor's records of the true
state (``walk``: a :class:`lola.diagram.WalkDiagram` after a run; ``sim``: the timing
facts of :func:`lola.experiment.simulate`)."""

from dataclasses import replace

import numpy as np

from lola.evaluation.geometry import robot_obstacle_contacts
from lola.robot.parameters import JOINT_NAMES
from lola.systems.timing import TIMING


def walk_report(walk, sim: dict) -> dict:
    """The report's common part (docs/report.md documents every key)."""
    m = walk.monitor
    params = walk.walking_parameters
    motion = walk.ideal_motion.motion
    starts = list(motion.step_start_times_s)
    if walk.controller.step_planner is not None:
        # a goal walk: the steps as the last plan holds them (those walked, then the
        # rest), not the first plan's six; their start times are not all known
        final = walk.ideal_motion.plan(
            walk.ideal_motion.GetMyContextFromRoot(walk.simulator.get_context()))
        params = replace(params, steps=tuple(final.all_steps))
        starts = []
    steps = [{"index": i, "foot": f.foot, "x": f.x_m, "y": f.y_m, "yaw": f.yaw_rad,
              "t_start": float(starts[i]) if i < len(starts) else None}
             for i, f in enumerate(params.steps)]
    soles = {s: np.asarray(m.soles[s]) for s in ("right", "left")}
    # Distance: travel of the feet's midpoint, from start to end of the run.
    mid = 0.5 * (soles["right"][:, :2] + soles["left"][:, :2])
    distance = float(np.linalg.norm(mid[-1] - mid[0])) if len(mid) else 0.0
    commanded = commanded_distance(params)
    cop_inside = np.asarray(m.cop_inside, dtype=bool)
    yaw = np.asarray(m.rpy_WB)[:, 2] if m.rpy_WB else np.zeros(1)
    landed = landed_footholds(walk)
    return {
        "fell": m.fell,
        "fall_time_s": m.fall_time_s,
        "duration_s": sim["sim_s"],
        "interrupted": bool(sim.get("interrupted", False)),
        "distance_m": distance,
        "commanded_distance_m": commanded,
        "yaw_change_rad": float(np.unwrap(yaw)[-1] - yaw[0]),
        "steps": steps,
        "max_inclination_rad": m.max_inclination_rad(),
        "cop_inside_support_share": float(cop_inside.mean()) if cop_inside.size else None,
        "min_cop_margin_m": float(np.min(m.cop_margin_m)) if m.cop_margin_m else None,
        "min_joint_limit_margin_rad": min_or_none(m.joint_limit_margin_rad),
        "min_leg_distance_m": min_or_none(m.leg_distance_m),
        "max_abs_vertical_angular_momentum_kgm2_per_s": max_abs_or_none(
            m.vertical_angular_momentum),
        "rms_vertical_angular_momentum_kgm2_per_s": (
            float(np.sqrt(np.mean(np.square(m.vertical_angular_momentum))))
            if m.vertical_angular_momentum else None),
        "real_time_factor": sim["real_time_factor"],
        "wall_time_s": sim["wall_s"],
        "first_step_wall_s": sim.get("first_step_wall_s"),
        "host_steal_s": sim.get("host_steal_s"),
        "timing_us": TIMING.summary(),
        "leg_distance": leg_distance_summary(walk),
        "joint_tracking": joint_tracking_summary(walk),
        "landed": landed,
        "max_landing_error_m": max((s["error_m"] for s in landed), default=None),
    }


def obstacle_report(walk) -> dict:
    """``collisions`` (each robot body against each obstacle, cylinder and platform of the
    scenario, by Drake's geometry queries on the true state over the run: time, body,
    obstacle, overlap), ``min_obstacle_clearance_m`` and ``min_obstacle_clearance_body``
    (None without obstacles)."""
    m, sc = walk.monitor, walk.scenario
    clearance, clearance_body, collisions = robot_obstacle_contacts(
        walk.diagram, walk.plant, [o.name for o in sc.obstacles + sc.cylinders],
        np.asarray(m.t), m.q, platform_names=[p.name for p in sc.platforms])
    return {"collisions": collisions, "min_obstacle_clearance_m": clearance,
            "min_obstacle_clearance_body": clearance_body}


def _pose(f) -> dict:
    """A Footstep's {x, y, z, yaw} [m, rad]."""
    return {"x": f.x_m, "y": f.y_m, "z": f.z_m, "yaw": f.yaw_rad}


def _measured_footholds(walk, planner) -> list[dict]:
    """Per replan at a step start, the foot that just landed: ``planned`` (that step in the
    A*-thread's plan before, None for the first), ``measured`` (the plant's true sole then,
    from the monitor, for evaluation only), ``odometry`` (the foothold as the A*-thread took
    it: leg odometry from the encoders, chained from the start) and ``error_m`` (odometry
    against measured, horizontal). Each pose {x, y, z, yaw} [m, rad]."""
    m = walk.monitor
    t = np.asarray(m.t)
    out = []
    previous = None
    for r in planner.records:
        if r.t_s is None or not len(t):
            continue
        k = min(int(np.searchsorted(t, r.t_s)), len(t) - 1)
        x, y, z, _, _, yaw = m.soles[r.stance.foot][k]
        f = r.stance
        planned = None
        if previous is not None:
            planned = next((_pose(s) for s in previous.plan.steps if s.foot == f.foot), None)
        out.append({"t_s": r.t_s, "foot": f.foot, "planned": planned,
                    "measured": {"x": float(x), "y": float(y), "z": float(z),
                                 "yaw": float(yaw)},
                    "odometry": _pose(f),
                    "error_m": float(np.hypot(f.x_m - x, f.y_m - y))})
        previous = r
    return out


def goal_report(walk, planner, tol_m: float = 0.10) -> dict:
    """A goal walk's part of the report: the feet's true mid-point at the end (monitor)
    against the (last) goal, ``reached_goal`` within ``tol_m``, not fallen, without a
    collision (every robot body against every obstacle, by Drake's geometry queries on the
    true state), not stopped for want of a path and with every goal change taken; the
    goal changes and global paths planned anew, and the A*-thread's plans (``planner``:
    :class:`lola.planning.goal_walk.GoalStepPlanner`)."""
    m = walk.monitor
    goal = planner.goal
    end = {s: np.asarray(m.soles[s][-1]) for s in ("right", "left")}
    mid = 0.5 * (end["right"][:2] + end["left"][:2])
    error = float(np.hypot(*(mid - np.asarray(goal[:2]))))
    plans = [r.plan for r in planner.records]
    t = np.array([p.planning_time_s for p in plans]) * 1e3
    reached = bool(error <= tol_m and not m.fell)
    reasons = [p.reason for p in plans if p.reason]
    obstacles = obstacle_report(walk)
    collisions = obstacles["collisions"]
    untaken = [{"time_s": t_c, "goal": list(g)}
               for t_c, g in planner.goal_changes[planner.changes_taken:]]
    stopped = planner.stopped_reason
    reached = reached and not collisions and not stopped and not untaken
    return {
        "goal": {"x": goal[0], "y": goal[1], "yaw": goal[2]},
        "reached_goal": reached,
        "goal_error_m": error,
        "reason": "" if reached else (
            "fell" if m.fell else f"{len(collisions)} collisions" if collisions else
            stopped if stopped else
            f"{len(untaken)} goal changes came after the walk had ended (the first at "
            f"{untaken[0]['time_s']:.2f} s): a standing robot does not start again"
            if untaken else
            reasons[-1] if reasons else f"the feet's mid-point ended {error:.3f} m from the goal"),
        "goal_changes": {"taken": planner.changes_taken, "not_taken": untaken},
        "global_path_events": planner.events,
        **obstacles,
        "footholds": _measured_footholds(walk, planner),
        "global_path": {"points_xy": planner.global_path.points_xy.tolist(),
                        "length_m": planner.global_path.length_m,
                        "min_clearance_m": planner.global_path.min_clearance_m,
                        "solve_time_s": planner.global_path.solve_time_s},
        "parameter_optimization": (
            walk.controller.parameter_optimizer.summary()
            if walk.controller.parameter_optimizer is not None else {"enabled": False}),
        "planner": {
            "replans": len(plans),
            "time_ms": {"avg": float(t.mean()), "p99": float(np.percentile(t, 99)),
                        "max": float(t.max())} if t.size else None,
            "expanded_nodes": {"avg": float(np.mean([p.expanded_nodes for p in plans])),
                               "max": int(max(p.expanded_nodes for p in plans))}
            if plans else None,
            "budget_exhausted": int(sum(p.budget_exhausted for p in plans)),
            "steps": [[{"foot": f.foot, "x": f.x_m, "y": f.y_m, "z": f.z_m, "yaw": f.yaw_rad}
                       for f in p.steps] for p in plans],
        },
    }


def landed_footholds(walk, settle_s: float = 0.1) -> list[dict]:
    """Where each planned step really landed: the true sole pose of its foot (monitor)
    ``settle_s`` after its planned touch-down, and the error to the planned foothold. The
    first plan's steps; of a goal walk only its first step (the A*-thread replaces the
    rest at every step, and their touch-down times are not recorded)."""
    m = walk.monitor
    t = np.asarray(m.t)
    motion = walk.ideal_motion.motion
    out = []
    last = 1 if walk.controller.step_planner is not None else len(motion.step_end_times_s)
    for i, (f, t_td) in enumerate(zip(walk.walking_parameters.steps[:last],
                                      motion.step_end_times_s)):
        k = int(np.searchsorted(t, float(t_td) + settle_s))
        if k >= len(t):
            break
        x, y, _, _, _, yaw = m.soles[f.foot][k]
        out.append({"index": i, "foot": f.foot, "x": float(x), "y": float(y),
                    "yaw": float(yaw),
                    "error_m": float(np.hypot(x - f.x_m, y - f.y_m)),
                    "yaw_error_rad": float(np.angle(np.exp(1j * (yaw - f.yaw_rad))))})
    return out


def leg_distance_summary(walk) -> dict:
    """The smallest left-right leg SSV distance of the true state (monitor), split by gait
    phase of the plan: single support (a swing in progress), double support while
    walking, and standing before the first / after the last step; and per step (its
    swing)."""
    m = walk.monitor
    t = np.asarray(m.t)
    d = np.asarray(m.leg_distance_m)
    motion = walk.ideal_motion.motion
    if not len(t):
        return {}
    phases = [motion.gait_phase(float(x)) for x in t]
    swing = np.array([p[3] is not None for p in phases])
    step = np.array([p[1] for p in phases])
    t_first, t_last = float(motion.step_start_times_s[0]), float(motion.step_end_times_s[-1])
    walking = (t >= t_first) & (t <= t_last)

    def low(mask):
        return float(d[mask].min()) if np.any(mask) else None

    return {"min_m": float(d.min()), "single_support_min_m": low(swing),
            "double_support_walking_min_m": low(walking & ~swing),
            "standing_min_m": low(~walking),
            "per_step_swing_min_m": [low(swing & (step == k))
                                     for k in range(len(motion.step_end_times_s))]}


def joint_tracking_summary(walk) -> dict:
    """How closely the joints followed their commands (monitor): the largest and the RMS
    error over all joints, until a fall (a falling robot's joints are pushed off their
    commands by the impact), and the joint and time of the largest."""
    m = walk.monitor
    e = np.asarray(m.joint_tracking_error_rad)
    t = np.asarray(m.t)[: len(e)]
    if m.fall_time_s is not None:
        e = e[t < m.fall_time_s]
        t = t[: len(e)]
    if not len(e):
        return {}
    k, j = np.unravel_index(int(np.argmax(e)), e.shape)
    return {"max_rad": float(e[k, j]), "max_joint": JOINT_NAMES[j], "max_time_s": float(t[k]),
            "rms_rad": float(np.sqrt(np.mean(e ** 2))),
            "max_per_joint_rad": {n: float(v) for n, v in zip(JOINT_NAMES, e.max(axis=0))}}


def min_or_none(values) -> float | None:
    return float(np.min(values)) if len(values) else None


def max_abs_or_none(values) -> float | None:
    return float(np.max(np.abs(values))) if len(values) else None


def commanded_distance(params) -> float:
    start = 0.5 * (params.initial_right.xy + params.initial_left.xy)
    last = {"right": params.initial_right.xy, "left": params.initial_left.xy}
    for f in params.steps:
        last[f.foot] = f.xy
    end = 0.5 * (last["right"] + last["left"])
    return float(np.linalg.norm(end - start))


#: A push counts as recovered when the robot has not fallen and its upper body's
#: inclination is back under PUSH_SETTLED_RAD this long after the push's start [s].
PUSH_RECOVERY_WINDOW_S = 3.0
PUSH_SETTLED_RAD = 0.05


def pushes_report(walk) -> list[dict]:
    """Per push of the scenario (``push`` and ``pushes``, those with an impulse): its
    time, impulse and direction, the largest upper-body inclination (true state) in the
    PUSH_RECOVERY_WINDOW_S after it, the inclination at the window's end, and
    ``recovered``: no fall up to then and the inclination under PUSH_SETTLED_RAD (a run
    that ends before the window does: not recovered)."""
    m = walk.monitor
    t = np.asarray(m.t)
    rpy = np.asarray(m.rpy_WB) if m.rpy_WB else np.zeros((0, 3))
    incl = np.hypot(rpy[:, 0], rpy[:, 1]) if len(rpy) else np.zeros(0)
    out = []
    s = walk.scenario
    for p in [s.push] + list(s.pushes):
        if p.impulse_Ns == 0.0:
            continue
        t_end = p.time_s + PUSH_RECOVERY_WINDOW_S
        window = (t >= p.time_s) & (t <= t_end)
        fell_before = m.fell and m.fall_time_s <= t_end
        covered = len(t) > 0 and t[-1] >= t_end - 1e-9
        last = float(incl[window][-1]) if window.any() else None
        out.append({"time_s": p.time_s, "impulse_Ns": p.impulse_Ns,
                    "direction_deg": p.direction_deg,
                    "max_inclination_rad": float(incl[window].max()) if window.any() else None,
                    "inclination_after_rad": last,
                    "recovered": bool(covered and not fell_before and last is not None
                                      and last < PUSH_SETTLED_RAD)})
    return out

