"""The monitor's support-polygon margin (numba) equals ConvexPolygon's H-representation."""

import numpy as np

from lola.geometry.polygon import ConvexPolygon
from lola.robot.parameters import FOOT_OUTLINE_M
from lola.geometry.support import support_margin


def test_support_margin_matches_convex_polygon():
    rng = np.random.default_rng(5)
    for _ in range(500):
        feet = []
        for side in range(int(rng.integers(1, 3))):
            yaw = rng.uniform(-0.5, 0.5)
            c, s = np.cos(yaw), np.sin(yaw)
            R = np.array([[c, -s], [s, c]])
            feet.append((R @ FOOT_OUTLINE_M.T).T + rng.uniform(-0.3, 0.3, 2))
        pts = np.vstack(feet)
        p = rng.uniform(-0.4, 0.4, 2)
        hull = ConvexPolygon(pts)
        assert abs(support_margin(pts, p) - float(np.min(hull.b - hull.A @ p))) < 1e-12


def test_tracking_error_is_the_previous_command_minus_the_true_joints(plant):
    """The monitor records |q_d - v_d dt - q| per joint: the plant's state at a record time
    followed the command of one control period before."""
    from pydrake.systems.analysis import Simulator

    from lola.robot.model import standing_configuration
    from lola.robot.parameters import JOINT_NAMES
    from lola.systems.monitor import Monitor

    dt = 0.002
    monitor = Monitor(plant, period_s=0.005, control_period_s=dt)
    q = standing_configuration(plant)
    x = np.concatenate([q, np.zeros(plant.num_velocities())])
    idx = np.array([plant.GetJointByName(n).position_start() for n in JOINT_NAMES])
    rng = np.random.default_rng(3)
    q_d = q[idx] + rng.uniform(-0.01, 0.01, idx.size)
    v_d = rng.uniform(-1.0, 1.0, idx.size)
    ctx = monitor.CreateDefaultContext()
    monitor.GetInputPort("plant_state").FixValue(ctx, x)
    for side in ("right", "left"):
        monitor.GetInputPort(f"{side}_wrench").FixValue(ctx, np.zeros(6))
    monitor.GetInputPort("desired_state").FixValue(ctx, np.concatenate([q_d, v_d]))
    sim = Simulator(monitor, ctx)
    sim.AdvanceTo(0.012)
    e = np.asarray(monitor.joint_tracking_error_rad)
    assert e.shape == (3, idx.size)  # t = 0, 0.005, 0.010
    np.testing.assert_allclose(e, np.tile(np.abs(q_d - dt * v_d - q[idx]), (3, 1)), atol=1e-15)


def test_recorded_kinematics_equal_the_plants(plant):
    """Base pose, CoM, sole poses and the vertical angular momentum about the CoM (the
    monitor computes them in compiled code) equal MultibodyPlant's."""
    from pydrake.systems.analysis import Simulator

    from lola.robot.parameters import BASE_BODY
    from lola.rotations import matrix_to_rpy
    from lola.systems.monitor import Monitor

    rng = np.random.default_rng(11)
    pc = plant.CreateDefaultContext()
    q = plant.GetPositions(pc)
    q[:4] = rng.normal(size=4)
    q[:4] /= np.linalg.norm(q[:4])
    q[4:7] = rng.uniform(-1.0, 1.0, 3)
    q[7:] = rng.uniform(-0.5, 0.5, q.size - 7)
    v = rng.uniform(-1.0, 1.0, plant.num_velocities())
    plant.SetPositions(pc, q)
    plant.SetVelocities(pc, v)
    monitor = Monitor(plant, period_s=0.005)
    ctx = monitor.CreateDefaultContext()
    monitor.GetInputPort("plant_state").FixValue(ctx, np.concatenate([q, v]))
    for side in ("right", "left"):
        monitor.GetInputPort(f"{side}_wrench").FixValue(ctx, np.zeros(6))
    Simulator(monitor, ctx).AdvanceTo(0.0)
    X_WB = plant.EvalBodyPoseInWorld(pc, plant.GetBodyByName(BASE_BODY))
    np.testing.assert_allclose(monitor.p_WB[0], X_WB.translation(), atol=1e-12)
    np.testing.assert_allclose(monitor.rpy_WB[0], matrix_to_rpy(X_WB.rotation().matrix()),
                               atol=1e-12)
    p_com = plant.CalcCenterOfMassPositionInWorld(pc)
    np.testing.assert_allclose(monitor.p_WCoM[0], p_com, atol=1e-12)
    L = plant.CalcSpatialMomentumInWorldAboutPoint(pc, p_com).rotational()[2]
    assert abs(monitor.vertical_angular_momentum[0] - L) < 1e-12
    for side in ("right", "left"):
        X = plant.GetFrameByName(f"{side}_sole").CalcPoseInWorld(pc)
        np.testing.assert_allclose(monitor.soles[side][0][:3], X.translation(), atol=1e-12)
