"""The swing leg's reactive obstacle avoidance (paper 4.5): the IK's leg-to-obstacle
distances and the cost's task gradient, checked against the plant's own body poses, the
SSV library's distance and finite differences of the cost along the IK's minimum-norm map."""

import math

import numpy as np
import pytest

from lola.control.inverse_kinematics import VelocityIK, VelocityIKConfig
from lola.control.collision_avoidance import CollisionAvoidanceConfig, SelfCollisionAvoidance
from lola.geometry.ssv import ssv_distance
from lola.robot.ssv_model import ROBOT_SSVS
from lola.world.environment import EnvironmentModel, box_obstacle

ACTIVATION_M = 0.06
LEG = ("thigh", "shank", "foot", "toe")


def plant_leg_distances(ik, q, side, env):
    """(leg SSV, obstacle) distances from Drake's body poses and lola.geometry.ssv."""
    plant = ik.plant
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, q)
    out = []
    for s in ROBOT_SSVS:
        part = s.body.split("_", 1)
        if part[0] != side or len(part) < 2 or part[1] not in LEG:
            continue
        X = plant.EvalBodyPoseInWorld(ctx, plant.GetBodyByName(s.body))
        from lola.geometry.ssv import SSV
        ssv_W = SSV(s.kind, s.points_m, s.radius_m).transformed(X.rotation().matrix(),
                                                                 X.translation())
        for o in env.obstacles:
            out.append(min(ssv_distance(ssv_W, b)[0] for b in o.ssvs))
    return np.array(out)


def cost(d):
    d = d[d < ACTIVATION_M]
    return float(np.sum(((ACTIVATION_M - d) / ACTIVATION_M) ** 2))


@pytest.fixture(scope="module")
def ik_and_box():
    ik = VelocityIK(VelocityIKConfig())
    ctx = ik.context
    X = ik.plant.EvalBodyPoseInWorld(ctx, ik.plant.GetBodyByName("right_foot"))
    p = X.translation()
    # a box just outside the right foot and ankle (to -y), 0.25 m tall
    env = EnvironmentModel([box_obstacle("box", [p[0], p[1] - 0.17, 0.125], [0.3, 0.1, 0.25])])
    rca = SelfCollisionAvoidance(CollisionAvoidanceConfig(), ik)
    rca.set_environment(env)
    return ik, rca, env


def test_leg_obstacle_distance_matches_the_plant_and_the_ssv_library(ik_and_box):
    ik, rca, env = ik_and_box
    _, d_min = ik.obstacle_task_gradient("right", rca.obstacles, ACTIVATION_M)
    d_ref = plant_leg_distances(ik, ik.q_d, "right", env)
    assert 0.0 < d_min < ACTIVATION_M  # the box is close enough to act
    assert d_min == pytest.approx(d_ref.min(), abs=1e-9)
    _, d_left = ik.obstacle_task_gradient("left", rca.obstacles, ACTIVATION_M)
    assert d_left == pytest.approx(plant_leg_distances(ik, ik.q_d, "left", env).min(),
                                   abs=1e-9)
    assert d_left > d_min + 0.1


def test_task_gradient_is_the_cost_change_along_the_minimum_norm_map(ik_and_box):
    ik, rca, env = ik_and_box
    g, _ = ik.obstacle_task_gradient("right", rca.obstacles, ACTIVATION_M)
    q0 = ik.q_d.copy()
    J = ik._kinematics()[1]
    plant, ctx = ik.plant, ik.plant.CreateDefaultContext()
    plant.SetPositions(ctx, q0)
    J_pinv = np.linalg.pinv(J)
    h = 1e-6
    scale = np.abs(g[6:12]).max()
    assert scale > 1.0
    for task in (6 + 4, 6 + 5, 6 + 3, 6 + 0, 6 + 1):  # right foot y, z, x, roll, pitch
        e = np.zeros(J.shape[0])
        e[task] = 1.0
        v = J_pinv @ e
        values = []
        for sign in (1.0, -1.0):
            qdot = plant.MapVelocityToQDot(ctx, sign * h * v)
            q = q0 + qdot
            q[0:4] /= np.linalg.norm(q[0:4])
            values.append(cost(plant_leg_distances(ik, q, "right", env)))
        fd = (values[0] - values[1]) / (2 * h)
        assert g[task] == pytest.approx(fd, rel=1e-3, abs=1e-5 * scale), (task, g[6:12])
    # the box is on the foot's -y side: moving the foot to +y, away from it, lowers the cost
    assert g[6 + 4] < 0.0


def test_no_obstacle_gives_no_gradient():
    ik = VelocityIK(VelocityIKConfig())
    rca = SelfCollisionAvoidance(CollisionAvoidanceConfig(), ik)
    rca.set_environment(EnvironmentModel())
    g, d = ik.obstacle_task_gradient("right", rca.obstacles, ACTIVATION_M)
    assert not np.any(g) and d == math.inf
    far = EnvironmentModel([box_obstacle(0, [3.0, 0.0, 0.2], [0.2, 0.2, 0.4])])
    rca.set_environment(far)
    g, d = ik.obstacle_task_gradient("right", rca.obstacles, ACTIVATION_M)
    assert not np.any(g) and d > 2.0


@pytest.mark.slow
@pytest.mark.parametrize("avoid", [True, False])
def test_the_swing_foot_passes_a_post_in_its_path_only_with_the_avoidance(avoid):
    """diagrams/obstacle_avoidance.yaml: a post 1 cm inside the right foot's swing path,
    unknown to the scripted pattern. Measured on the true state: with the avoidance no
    contact and the foot on its planned foothold; without it the right foot hits the post."""
    from pathlib import Path

    from lola.diagram import build_walk_diagram
    from lola.evaluation.walking import landed_footholds, obstacle_report
    from lola.experiment import simulate
    from lola.scenario import load_scenario

    scenario = load_scenario(
        Path(__file__).parents[1] / "diagrams" / "obstacle_avoidance.yaml",
        text=f"{{local_control: {{collision_avoidance: {{obstacles: {str(avoid).lower()}}}}}}}")
    walk = build_walk_diagram(scenario)
    simulate(walk, walk.ideal_motion.motion.t_end_s + 0.5)
    r = obstacle_report(walk)
    if avoid:
        assert r["collisions"] == [], r["collisions"]
        assert r["min_obstacle_clearance_m"] > 0.005  # 17.8 mm measured
        assert not walk.monitor.fell
        # the offset is gone by touch-down: the step past the post lands where planned
        past = [f for f in landed_footholds(walk) if f["foot"] == "right" and f["x"] > 0.6]
        assert past and past[0]["error_m"] < 0.01, past
    else:
        assert r["collisions"] and r["collisions"][0]["body"].startswith("right_")
