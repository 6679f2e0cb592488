"""Parameter optimization (paper 4.4): R_coll against E by SceneGraph's queries, and the
change of a colliding swing."""

import math

import numpy as np
import pytest

from lola.control.inverse_kinematics import VelocityIK, VelocityIKConfig, build_ik_plant, settle
from lola.control.parameter_optimization import (
    ParameterOptimizationConfig, ParameterOptimizer, SwingCollisionChecker,
    candidate_changes, static_target)
from lola.geometry.ssv import LineSSV, PointSSV, pack_ssvs
from lola.planning.ideal_motion import plan_ideal_motion
from lola.planning.step_source import walk_straight
from lola.planning.types import Footstep, WalkingParameters
from lola.robot.model import standing_configuration
from lola.robot.ssv_model import ROBOT_SSVS
from lola.world.environment import (
    BoxObstacle, CylinderObstacle, EnvironmentModel, Obstacle, PlatformConfig,
    environment_from_scenery)


@pytest.fixture(scope="module")
def standing():
    plant = build_ik_plant()
    return plant, standing_configuration(plant, knee_bend_rad=0.5)


def robot_ssvs_in_world(plant, q):
    """The robot's SSV model posed at q (the planner's own model and kernels, apart from
    Drake's collision geometry and queries)."""
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, q)
    out = []
    for body, kind, pts, r in ROBOT_SSVS:
        X = plant.GetBodyByName(body).EvalPoseInWorld(ctx)
        w = np.array([X @ p for p in pts])
        out.append(PointSSV(w[0], r) if kind == "point" else LineSSV(w[0], w[1], r))
    return pack_ssvs(out)


@pytest.mark.parametrize("scenery", [
    # a box beside the right shank, a cylinder in front of the left knee, a sphere by a hand
    ("box", dict(center_m=[0.05, -0.33, 0.4], size_m=[0.3, 0.2, 0.3], yaw_deg=20.0)),
    ("cylinder", dict(center_m=[0.3, 0.1, 0.5], radius_m=0.08, height_m=1.0)),
])
def test_clearance_matches_the_ssv_distance(standing, scenery):
    plant, q = standing
    kind, kw = scenery
    env = (environment_from_scenery([BoxObstacle(name="b", **kw)]) if kind == "box" else
           environment_from_scenery(cylinders=[CylinderObstacle(name="c", **kw)]))
    d_drake, body, name = SwingCollisionChecker(env, query_distance_m=0.5).clearance(q)
    d_ssv = env.min_distance(robot_ssvs_in_world(plant, q))[0]
    assert body is not None and 0.0 < d_ssv < 0.3
    assert d_drake == pytest.approx(d_ssv, abs=2e-4)


def test_point_ssv_obstacle_and_penetration(standing):
    plant, q = standing
    env = EnvironmentModel()
    env.add_obstacle(Obstacle("ball", (PointSSV([0.25, 0.1, 0.3], 0.15),)))
    d_drake = SwingCollisionChecker(env, query_distance_m=0.5).clearance(q)[0]
    d_ssv = env.min_distance(robot_ssvs_in_world(plant, q))[0]
    assert d_ssv < 0.0  # the ball reaches into the left leg
    assert d_drake == pytest.approx(d_ssv, abs=2e-4)


def test_empty_environment_has_no_clearance_limit(standing):
    _, q = standing
    assert SwingCollisionChecker(EnvironmentModel()).clearance(q) == (0.05, None, None)


def test_candidates_start_with_the_plan_and_stay_below_the_cap():
    cfg = ParameterOptimizationConfig(max_swing_height_m=0.12)
    c = candidate_changes(cfg, Footstep("left", 0.3, 0.1, swing_height_m=0.06), 0.05)
    assert c[0] == (0.06, None, 0.0, 0.8)
    assert all(h <= 0.12 + 1e-12 for h, _, _, _ in c)
    assert len(set(c)) == len(c)
    assert {T for _, _, _, T in c} == {0.8, 1.0}
    assert {hold for _, _, hold, _ in c} == {0.0, 0.3}


def test_config_rejects_bad_values():
    with pytest.raises(ValueError, match="apex_shares"):
        ParameterOptimizationConfig(apex_shares=[1.2]).validate()
    with pytest.raises(ValueError, match="ik_dt_s"):
        ParameterOptimizationConfig(ik_dt_s=0.1).validate()


def _bar_walk():
    """Three 0.30 m steps straight ahead over a 0.05 m bar under the second step's swing
    (the left foot from x = 0 to 0.45), with the pattern's 0.05 m swing."""
    env = environment_from_scenery([BoxObstacle(name="bar", center_m=[0.26, 0.2, 0.025],
                                                size_m=[0.04, 0.3, 0.05])])
    params = walk_straight(n_steps=3, step_length_m=0.3, swing_height_m=0.05,
                           swing_pitch_rad=math.radians(8.0))
    return env, params


def test_optimization_raises_a_swing_that_hits_a_bar(standing):
    _, q = standing
    env, params = _bar_walk()
    opt = ParameterOptimizer(env, VelocityIKConfig(), q)

    def plan(p):
        return plan_ideal_motion(p, t0_s=0.0, initial_phase_s=0.5)

    first = plan(params)
    check0, _ = opt.check(first, 0)  # the first (right) step passes beside the bar
    assert check0.ok
    # the second step, as planned: the left toe or foot goes into the bar
    p1 = type(params)(params.steps[0], params.initial_left, params.steps[1:],
                      params.double_support_ratio, params.com_height_m,
                      params.swing_height_m, params.swing_pitch_rad)
    bad, _ = opt.check(plan(p1), 0)
    assert not bad.ok and bad.clearance_m < 0.0 and bad.obstacle == "bar"
    new_params, motion, accepted = opt.optimize(p1, plan, 1, 0.0)
    assert accepted
    step = new_params.steps[0]
    assert step.swing_height_m > 0.05 or step.step_time_s > 0.8
    good, _ = opt.check(motion, 0)
    assert good.ok and good.clearance_m >= 0.01
    rec = opt.records[-1]
    assert rec["planned"]["ok"] is False and "changed" in rec and not rec.get("rejected")
    # the footholds are the planner's: only the swing parameters changed
    assert (step.x_m, step.y_m, step.yaw_rad) == (p1.steps[0].x_m, p1.steps[0].y_m,
                                                  p1.steps[0].yaw_rad)


def test_a_step_no_variant_saves_is_rejected(standing):
    _, q = standing
    # a wall 0.5 m high across the way: no swing height the leg reaches clears it
    env = environment_from_scenery([BoxObstacle(name="wall", center_m=[0.33, 0.0, 0.25],
                                                size_m=[0.04, 1.0, 0.5])])
    params = walk_straight(n_steps=2, step_length_m=0.6, swing_height_m=0.05)
    opt = ParameterOptimizer(env, VelocityIKConfig(), q, ParameterOptimizationConfig(
        swing_height_additions_m=[0.05], apex_shares=[0.5], hold_shares=[],
        step_time_additions_s=[0.0]))
    new_params, motion, accepted = opt.optimize(
        params, lambda p: plan_ideal_motion(p, t0_s=0.0, initial_phase_s=0.5), 0, 0.0)
    assert not accepted
    assert opt.records[-1]["rejected"] is True
    assert len(opt.records[-1]["variants"]) == 2
    assert math.isfinite(opt.summary()["time_ms"]["avg"])


def test_stepping_down_from_a_platform_is_trackable(standing):
    """Both feet on a 0.10 m platform step down to the floor with 0.30 m steps: local
    control's IK tracks the ideal motion with no joint held at its limit (the trailing
    ankle's dorsiflexion stayed within its limit only once the CoM is lowered after the
    higher foot lifts off: before, that ankle was held at its limit and the swing foot
    fell 33 mm behind its target)."""
    plant, q = standing
    h = 0.10
    steps = (Footstep("right", 0.3, -0.1, 0.0), Footstep("left", 0.6, 0.1, 0.0),
             Footstep("right", 0.9, -0.1, 0.0), Footstep("left", 0.9, 0.1, 0.0))
    params = WalkingParameters(Footstep("right", 0.0, -0.1, h), Footstep("left", 0.0, 0.1, h),
                               steps, 0.2, 0.9, 0.05, math.radians(8.0))
    motion = plan_ideal_motion(params, t0_s=0.0, initial_phase_s=0.5)
    ik = VelocityIK(VelocityIKConfig())
    q_platform = q.copy()
    q_platform[6] += h  # the floating base's z
    ik.reset(q_platform)
    settle(ik, static_target(motion.sample(0.0)), 300, 0.001)
    worst_error_m, worst_margin_rad = 0.0, math.inf
    t_end = float(motion.step_end_times_s[-1])
    for i in range(1, int(round(t_end / 1e-3)) + 1):
        ik.step(motion.sample(i * 1e-3), 1e-3)
        d = ik.diagnostics
        worst_error_m = max(worst_error_m, float(np.max(np.abs(d.task_error))))
        worst_margin_rad = min(worst_margin_rad, d.min_limit_margin_rad)
    assert worst_error_m < 0.005, worst_error_m
    assert worst_margin_rad > 0.002, worst_margin_rad


def test_a_step_up_the_ik_cannot_track_is_walked_with_the_heel_lift(standing):
    """The trailing (left) foot steps from the floor onto a 0.10 m platform 0.66 m ahead:
    as planned, its ankle reaches its dorsiflexion limit just after lift-off and the IK
    falls behind (untrackable); the optimization walks it with the heel-first lift, which
    the IK tracks, the foothold unchanged."""
    _, q = standing
    h = 0.10
    env = environment_from_scenery(platforms=[PlatformConfig(
        name="platform", center_m=[0.98, 0.0, h / 2], size_m=[0.9, 1.0, h])])
    steps = (Footstep("right", 0.33, -0.1, 0.0), Footstep("left", 0.66, 0.1, h),
             Footstep("right", 0.99, -0.1, h), Footstep("left", 0.99, 0.1, h))
    params = WalkingParameters(Footstep("right", 0.0, -0.1), Footstep("left", 0.0, 0.1),
                               steps, 0.2, 0.9, 0.05, math.radians(8.0))
    opt = ParameterOptimizer(env, VelocityIKConfig(), q)

    def plan(p):
        return plan_ideal_motion(p, t0_s=0.0, initial_phase_s=0.5)

    up = WalkingParameters(steps[0], params.initial_left, steps[1:], 0.2, 0.9, 0.05,
                           math.radians(8.0))
    new_params, motion, accepted = opt.optimize(up, plan, 1, 0.0)
    rec = opt.records[-1]
    assert rec["planned"]["trackable"] is False
    assert rec["planned"]["max_task_error"] > 0.02
    assert accepted
    step = new_params.steps[0]
    assert step.heel_lift_rad == pytest.approx(math.radians(10.0))
    assert (step.x_m, step.y_m, step.z_m) == (0.66, 0.1, h)
    walked, _ = opt.check(motion, 0)
    assert walked.trackable and walked.max_task_error < 0.01
