"""Walking to a goal (lola.planning.goal_walk): the first plan, the replanning from where the
feet landed, bad goals, and a simulated walk around an obstacle measured on the true state."""

import math

import numpy as np
import pytest

from lola.planning.goal_walk import GoalStepPlanner, goal_error, goal_walking_parameters
from lola.planning.ideal_motion import plan_ideal_motion
from lola.planning.motion import FootstepModification, PlannedMotion, replan_at_step
from lola.planning.step_source import step_violations
from lola.planning.types import Footstep
from lola.scenario import ScenarioError, load_scenario
from lola.world.environment import EnvironmentModel, box_obstacle

WALK = dict(step_time_s=0.8, double_support_ratio=0.2, com_height_m=0.9, swing_height_m=0.05,
            swing_pitch_rad=0.0)


def tall_box(name, x, y, sx=0.4, sy=0.5, h=0.8):
    return box_obstacle(name, [x, y, h / 2], [sx, sy, h])


def test_first_plan_walks_right_foot_first_within_the_reachable_area():
    params, planner = goal_walking_parameters(EnvironmentModel(), [3.0, 0.0], 0.0, **WALK)
    steps = params.steps
    assert len(steps) == 6 and steps[0].foot == "right"
    assert [s.foot for s in steps] == ["right", "left"] * 3
    feet = {"right": params.initial_right, "left": params.initial_left}
    for s in steps:  # the step source's own checks, independent of the planner's lattice
        stance = feet["left" if s.foot == "right" else "right"]
        assert step_violations(stance, s) == [], s
        feet[s.foot] = s
    # free space: each foot 0.30 m ahead of the other, straight (the longest forward step
    # of the A*-thread's lattice): the last two at x = 1.5 and 1.8 m
    assert [s.x_m for s in steps] == pytest.approx([0.3, 0.6, 0.9, 1.2, 1.5, 1.8], abs=1e-9)
    assert all(s.yaw_rad == 0.0 and s.z_m == 0.0 for s in steps)
    assert planner.global_path.solved and len(planner.global_path.points_xy) == 2


@pytest.mark.parametrize("goal, match", [
    ([1.5, 0.0], "goal"),           # inside the box
    ([1.5, 0.2], "goal"),           # 0.05 m beside it: closer than the path's clearance
])
def test_goal_in_or_at_an_obstacle_is_a_clear_error(goal, match):
    env = EnvironmentModel([tall_box("block", 1.5, 0.0)])
    with pytest.raises(ValueError, match=match):
        goal_walking_parameters(env, goal, 0.0, **WALK)


def test_goal_on_a_platform_too_high_to_step_on_is_a_clear_error():
    from lola.world.environment import PlatformConfig, environment_from_scenery

    high = PlatformConfig("stage", [2.0, 0.0, 0.25], [0.8, 0.8, 0.5])
    with pytest.raises(ValueError, match="'stage', 0.50 m high"):
        goal_walking_parameters(environment_from_scenery(platforms=[high]), [2.0, 0.0], 0.0,
                                **WALK)
    low = PlatformConfig("step", [2.0, 0.0, 0.05], [0.8, 0.8, 0.1])
    _, planner = goal_walking_parameters(environment_from_scenery(platforms=[low]),
                                         [2.0, 0.0], 0.0, **WALK)
    assert planner.global_path.solved


def test_enclosed_goal_has_no_global_path():
    ring = [tall_box(f"wall{k}", 3.0 + 1.2 * math.cos(a), 1.2 * math.sin(a), 0.8, 0.8)
            for k, a in enumerate(np.linspace(0, 2 * math.pi, 10, endpoint=False))]
    with pytest.raises(ValueError, match="no global path"):
        goal_walking_parameters(EnvironmentModel(ring), [3.0, 0.0], 0.0, **WALK)


def test_goal_scenario_errors_name_the_field():
    with pytest.raises(ScenarioError, match="goal_xy_m"):
        load_scenario(text="walk: {pattern: goal}")
    with pytest.raises(ScenarioError, match="goal_xy_m"):
        load_scenario(text="walk: {pattern: goal, goal_xy_m: [1.0, .nan]}")


class RecordingPlanner:
    """A stand-in A*-thread: records the feet it is asked from, answers fixed steps."""

    def __init__(self, answer):
        self.answer = None if answer is None else tuple(answer)
        self.calls = []

    def next_steps(self, stance, swing, planned_before=0, t_s=None):
        self.calls.append((stance, swing, planned_before, t_s))
        return self.answer


def test_replanning_starts_from_the_modified_foothold_and_replaces_the_rest():
    right, left = Footstep("right", 0.0, -0.09), Footstep("left", 0.0, 0.09)
    steps = tuple(Footstep(f, 0.3 * (k + 1), -0.09 if f == "right" else 0.09)
                  for k, f in enumerate(["right", "left"] * 3))
    from lola.planning.types import WalkingParameters
    params = WalkingParameters(right, left, steps)
    plan = PlannedMotion(plan_ideal_motion(params, t0_s=0.0, initial_phase_s=0.5), 0, steps)
    starts = plan.motion.step_start_times_s
    # the first step (right, to x 0.3) was pushed 0.07 m forward and 0.02 m outward
    mod = FootstepModification(0, "right", 0.0, float(plan.motion.step_end_times_s[0]),
                               np.zeros((2, 6)), np.array([0.07, -0.02]))
    answer = [Footstep("left", 0.55, 0.10), Footstep("right", 0.8, -0.1),
              Footstep("left", 1.0, 0.09)]
    planner = RecordingPlanner(answer)
    new = replan_at_step(plan, mod, float(starts[1]), horizon_steps=4, step_planner=planner)
    (stance, swing, before, t_s), = planner.calls
    assert t_s == pytest.approx(float(starts[1]))
    assert stance.foot == "right" and (stance.x_m, stance.y_m) == pytest.approx((0.37, -0.11))
    assert swing == left and before == 5
    assert new.all_steps[1:] == tuple(answer)
    assert new.all_steps[0] == steps[0]
    assert tuple(new.motion.params.steps) == tuple(answer)
    # None keeps the steps planned before
    kept = replan_at_step(plan, mod, float(starts[1]), step_planner=RecordingPlanner(None))
    assert kept.all_steps == steps


def test_replanning_starts_from_the_foothold_measured_by_leg_odometry():
    right, left = Footstep("right", 0.0, -0.09), Footstep("left", 0.0, 0.09)
    steps = tuple(Footstep(f, 0.3 * (k + 1), -0.09 if f == "right" else 0.09)
                  for k, f in enumerate(["right", "left"] * 3))
    from lola.planning.types import WalkingParameters
    plan = PlannedMotion(plan_ideal_motion(WalkingParameters(right, left, steps), t0_s=0.0,
                                           initial_phase_s=0.5), 0, steps)
    t1 = float(plan.motion.step_start_times_s[1])
    planner = RecordingPlanner([Footstep("left", 0.6, 0.09)])
    # the right foot (step 0, commanded to x 0.3) measured 0.31 m ahead of the left one,
    # 0.19 m to its right and turned by -2 deg
    replan_at_step(plan, None, t1, step_planner=planner,
                   measured_left_in_right=(-0.31 * math.cos(math.radians(2.0))
                                           - 0.19 * math.sin(math.radians(2.0)),
                                           -0.31 * math.sin(math.radians(2.0))
                                           + 0.19 * math.cos(math.radians(2.0)),
                                           math.radians(2.0)))
    (stance, swing, _, _), = planner.calls
    assert stance.foot == "right" and swing == left
    assert (stance.x_m, stance.y_m) == pytest.approx((0.31, -0.10), abs=1e-12)
    assert stance.yaw_rad == pytest.approx(math.radians(-2.0), abs=1e-12)
    # the left foot (step 1, commanded to (0.6, 0.09)) measured 0.29 m ahead of the right
    # one (at its commanded (0.3, -0.09)), 0.19 m to its left, turned by 3 deg
    planner = RecordingPlanner([Footstep("right", 0.9, -0.09)])
    replan_at_step(plan, None, float(plan.motion.step_start_times_s[2]), step_planner=planner,
                   measured_left_in_right=(0.29, 0.19, math.radians(3.0)))
    (stance, _, _, _), = planner.calls
    assert stance.foot == "left"
    assert (stance.x_m, stance.y_m, stance.yaw_rad) == pytest.approx(
        (0.59, 0.10, math.radians(3.0)), abs=1e-12)
    # with the soles' headings from the IMU: both feet take them, and the offset turns
    # with the stance foot's (the right one measured at -1 deg, the left at +2 deg)
    planner = RecordingPlanner([Footstep("right", 0.9, -0.09)])
    replan_at_step(plan, None, float(plan.motion.step_start_times_s[2]), step_planner=planner,
                   measured_left_in_right=(0.29, 0.19, math.radians(3.0)),
                   measured_sole_yaws={"right": math.radians(-1.0), "left": math.radians(2.0)})
    (stance, swing, _, _), = planner.calls
    c, s = math.cos(math.radians(-1.0)), math.sin(math.radians(-1.0))
    assert (stance.x_m, stance.y_m) == pytest.approx(
        (0.3 + c * 0.29 - s * 0.19, -0.09 + s * 0.29 + c * 0.19), abs=1e-12)
    assert stance.yaw_rad == pytest.approx(math.radians(2.0), abs=1e-12)
    assert swing.yaw_rad == pytest.approx(math.radians(-1.0), abs=1e-12)
    # a heading 20 deg off is not believed (logged): the planned one stays
    planner = RecordingPlanner([Footstep("right", 0.9, -0.09)])
    replan_at_step(plan, None, float(plan.motion.step_start_times_s[2]), step_planner=planner,
                   measured_left_in_right=(0.29, 0.19, math.radians(3.0)),
                   measured_sole_yaws={"right": math.radians(20.0), "left": math.nan})
    (stance, swing, _, _), = planner.calls
    assert swing.yaw_rad == 0.0
    assert (stance.x_m, stance.y_m, stance.yaw_rad) == pytest.approx(
        (0.59, 0.10, math.radians(3.0)), abs=1e-12)
    # a measurement 0.5 m off is not believed: the commanded foothold stays
    planner = RecordingPlanner([Footstep("left", 0.6, 0.09)])
    replan_at_step(plan, None, t1, step_planner=planner,
                   measured_left_in_right=(-0.8, 0.18, 0.0))
    assert (planner.calls[0][0].x_m, planner.calls[0][0].y_m) == (0.3, -0.09)


def test_at_goal_and_goal_error():
    planner = GoalStepPlanner(EnvironmentModel(), (2.0, 1.0, math.radians(90)), None, None)
    a, b = Footstep("right", 2.09, 1.0, yaw_rad=math.radians(90)), \
        Footstep("left", 1.91, 1.0, yaw_rad=math.radians(80))
    d, dyaw = goal_error(a, b, planner.goal)
    assert d == pytest.approx(0.0, abs=1e-12) and dyaw == pytest.approx(math.radians(-5))
    assert planner.at_goal(a, b)
    assert not planner.at_goal(a, Footstep("left", 1.91, 1.2, yaw_rad=math.radians(90)))


def feet_after(stance, swing, steps):
    feet = {stance.foot: stance, swing.foot: swing}
    for s in steps:
        other = feet["left" if s.foot == "right" else "right"]
        assert step_violations(other, s) == [], s  # the step source's own checks
        feet[s.foot] = s
    return feet


def test_goal_change_is_taken_at_the_first_step_start_after_it():
    params, planner = goal_walking_parameters(
        EnvironmentModel(), [3.0, 0.0], 0.0, goal_changes=[(2.0, [1.0, 1.5], 90.0)], **WALK)
    right, left = Footstep("right", 0.6, -0.1), Footstep("left", 0.3, 0.1)
    before = planner.next_steps(right, left, 6, t_s=1.9)
    assert planner.changes_taken == 0 and planner.events == []
    assert feet_after(right, left, before)["left"].x_m > 1.5  # straight on toward (3, 0)
    after = planner.next_steps(right, left, 6, t_s=2.0)
    assert planner.changes_taken == 1
    assert planner.goal == pytest.approx((1.0, 1.5, math.radians(90.0)))
    event = planner.events[-1]
    assert event["solved"] and "goal change" in event["why"]
    path = planner.global_path.points_xy
    assert path[0] == pytest.approx([0.45, 0.0]) and path[-1] == pytest.approx([1.0, 1.5])
    # heading for the new goal: the feet end nearer to it and turned toward +90 deg
    feet = feet_after(right, left, after)
    mid = 0.5 * (feet["right"].xy + feet["left"].xy)
    assert np.hypot(*(mid - [1.0, 1.5])) < np.hypot(0.45 - 1.0, 0.0 - 1.5) - 0.5
    assert min(f.yaw_rad for f in feet.values()) > math.radians(30.0)


def test_a_goal_change_without_a_path_stops_the_robot_where_it_stands():
    env = EnvironmentModel([tall_box("block", 2.0, 2.0, 0.6, 0.6)])
    _, planner = goal_walking_parameters(
        env, [3.0, 0.0], 0.0, goal_changes=[(1.0, [2.0, 2.0], 0.0)], **WALK)
    right, left = Footstep("right", 0.6, -0.1), Footstep("left", 0.3, 0.1)
    steps = planner.next_steps(right, left, 6, t_s=1.2)
    assert "no global path" in planner.stopped_reason
    assert "goal change" in planner.stopped_reason
    # the left foot closes beside the right one, which stays: side by side where it stood
    feet = feet_after(right, left, steps)
    assert len(steps) <= 2 and feet["right"].xy == pytest.approx(right.xy, abs=0.05)
    assert feet["left"].xy == pytest.approx([0.6, 0.1], abs=0.05)


def test_leaving_the_corridor_plans_the_global_path_anew():
    _, planner = goal_walking_parameters(EnvironmentModel(), [3.0, 0.0], 0.0, **WALK)
    assert planner.global_path.distance_to_path_m([1.0, 0.8]) == pytest.approx(0.8)
    right, left = Footstep("right", 1.0, 0.7), Footstep("left", 1.0, 0.9)
    planner.next_steps(right, left, 6, t_s=3.0)
    assert len(planner.events) == 1 and "off the global path" in planner.events[0]["why"]
    assert planner.global_path.points_xy[0] == pytest.approx([1.0, 0.8])
    planner.next_steps(right, left, 6, t_s=3.8)  # now on its path: not planned again
    assert len(planner.events) == 1


def test_goal_changes_are_checked_when_the_scenario_loads():
    with pytest.raises(ScenarioError, match=r"goal_changes\[1\].time_s"):
        load_scenario(text="""
walk: {pattern: goal, goal_xy_m: [2.0, 0.0], goal_changes: [
  {time_s: 3.0, goal_xy_m: [1.0, 1.0]}, {time_s: 2.0, goal_xy_m: [0.0, 1.0]}]}
""")
    with pytest.raises(ScenarioError, match="goal_changes"):
        load_scenario(text="walk: {pattern: straight, goal_changes: [{time_s: 1.0, "
                           "goal_xy_m: [1.0, 1.0]}]}")


@pytest.mark.slow
def test_simulated_walk_reaches_the_goal_around_a_box_without_touching_it():
    from lola.diagram import build_walk_diagram
    from lola.evaluation.walking import goal_report
    from lola.experiment import simulate
    from lola.planning.goal_walk import expected_walk_time_s

    scenario = load_scenario(text="""
walk: {pattern: goal, goal_xy_m: [2.4, 0.0], swing_pitch_deg: 8.0}
obstacles:
  - {name: block, center_m: [1.3, 0.05, 0.4], size_m: [0.3, 0.4, 0.8], yaw_deg: 0.0}
""")
    walk = build_walk_diagram(scenario)
    planner = walk.controller.step_planner
    cap_s = expected_walk_time_s(planner, scenario.walk.start_delay_s)
    sim = simulate(walk, cap_s)
    r = goal_report(walk, planner)
    assert not walk.monitor.fell
    # the simulation ended before its cap, once the robot stood: the true soles still over
    # the last 1.9 s (the monitor's record, not the plan)
    assert sim["ended_at_goal_walk_end"] and sim["sim_s"] < cap_s - 1.0
    t = np.asarray(walk.monitor.t)
    last = t > t[-1] - 1.9
    for side in ("right", "left"):
        xy = np.asarray(walk.monitor.soles[side])[last, :2]
        assert np.ptp(xy, axis=0).max() < 2e-3
    assert r["collisions"] == [], r["collisions"]
    assert r["goal_error_m"] < 0.10 and r["reached_goal"], r["reason"]
    # it went around the box: the true feet's mid-point passed beside it, not through it
    soles = {s: np.asarray(walk.monitor.soles[s])[:, :2] for s in ("right", "left")}
    mid = 0.5 * (soles["right"] + soles["left"])
    beside = mid[np.abs(mid[:, 0] - 1.3) < 0.15]
    assert len(beside) and np.all(np.abs(beside[:, 1] - 0.05) > 0.2 + 0.15)
    assert r["min_obstacle_clearance_m"] > 0.03  # 77 mm measured (left thigh)
    assert r["planner"]["replans"] > 6


@pytest.mark.slow
def test_simulated_walk_follows_a_goal_change_and_stands_at_the_new_goal():
    from lola.diagram import build_walk_diagram
    from lola.evaluation.walking import goal_report
    from lola.experiment import simulate
    from lola.planning.goal_walk import expected_walk_time_s

    scenario = load_scenario(text="""
walk: {pattern: goal, goal_xy_m: [3.0, 0.0], swing_pitch_deg: 8.0,
       goal_changes: [{time_s: 3.0, goal_xy_m: [1.2, 0.9], goal_yaw_deg: 90.0}]}
""")
    walk = build_walk_diagram(scenario)
    planner = walk.controller.step_planner
    sim = simulate(walk, expected_walk_time_s(planner, scenario.walk.start_delay_s))
    r = goal_report(walk, planner)
    assert not walk.monitor.fell
    assert r["goal_changes"] == {"taken": 1, "not_taken": []}
    # the walk report's commanded steps are the last plan's: they end at the new goal
    from lola.evaluation.walking import walk_report
    w = walk_report(walk, sim)
    assert w["commanded_distance_m"] == pytest.approx(math.hypot(1.2, 0.9), abs=0.05)
    assert len(w["steps"]) > 6 and w["steps"][0]["foot"] == "right"
    assert r["goal"]["x"] == pytest.approx(1.2) and r["goal"]["y"] == pytest.approx(0.9)
    assert r["reached_goal"] and r["goal_error_m"] < 0.10, r["reason"]
    # leg odometry from the encoders at the end against the plant's true soles
    from lola.robot.leg_odometry import SoleOffset
    ctx = walk.station.joint_encoders.GetMyContextFromRoot(walk.simulator.get_context())
    q_j = walk.station.joint_encoders.GetOutputPort("position_rad").Eval(ctx)
    x, y, dyaw = SoleOffset().left_in_right(q_j)
    m = walk.monitor
    r_true, l_true = m.soles["right"][-1], m.soles["left"][-1]
    c, s = math.cos(r_true[5]), math.sin(r_true[5])
    d = np.asarray(l_true[:2]) - np.asarray(r_true[:2])
    assert (x, y) == pytest.approx((c * d[0] + s * d[1], -s * d[0] + c * d[1]), abs=1e-3)
    assert dyaw == pytest.approx(math.remainder(l_true[5] - r_true[5], 2 * math.pi), abs=2e-3)
    # the soles' headings from the IMU's orientation and the encoders against the true ones
    imu = walk.station.imu
    quat = imu.GetOutputPort("orientation_wxyz").Eval(
        imu.GetMyContextFromRoot(walk.simulator.get_context()))
    yaws = SoleOffset().sole_yaws_rad(q_j, quat)
    for side, true in (("right", r_true), ("left", l_true)):
        assert math.remainder(yaws[side] - true[5], 2 * math.pi) == pytest.approx(0.0, abs=3e-3)
    # the true feet stand turned to the new heading, side by side, and still
    yaws = [m.soles[s][-1][5] for s in ("right", "left")]
    assert all(abs(math.remainder(y - math.radians(90.0), 2 * math.pi)) < math.radians(10)
               for y in yaws)
    t = np.asarray(m.t)
    last = t > t[-1] - 1.0
    for s in ("right", "left"):
        xy = np.asarray(m.soles[s])[last, :2]
        assert np.ptp(xy, axis=0).max() < 0.005


def test_a_walk_that_makes_no_progress_stops_with_the_reason():
    """Step starts that find the feet where they were (a receding-horizon trap): after
    NO_PROGRESS_STEPS of them the walk stops, the feet close, the reason says so."""
    from lola.planning.goal_walk import NO_PROGRESS_STEPS

    _, planner = goal_walking_parameters(EnvironmentModel(), [3.0, 0.0], 0.0, **WALK)
    right, left = Footstep("right", 1.0, -0.09), Footstep("left", 0.8, 0.09)
    for k in range(NO_PROGRESS_STEPS):
        planner.next_steps(right, left, 6, t_s=1.0 + 0.8 * k)
        assert planner.stopped_reason == ""
    steps = planner.next_steps(right, left, 6, t_s=1.0 + 0.8 * NO_PROGRESS_STEPS)
    assert "no progress" in planner.stopped_reason
    feet = feet_after(right, left, steps)
    assert feet["left"].xy == pytest.approx([1.0, 0.09], abs=0.05)  # closed beside
    # progress resets the count: a walk that gains 0.3 m a step is never stopped
    _, moving = goal_walking_parameters(EnvironmentModel(), [9.0, 0.0], 0.0, **WALK)
    for k in range(3 * NO_PROGRESS_STEPS):
        x = 0.3 * k
        moving.next_steps(Footstep("right", x + 0.3, -0.09), Footstep("left", x, 0.09), 6,
                          t_s=1.0 + 0.8 * k)
    assert moving.stopped_reason == ""
