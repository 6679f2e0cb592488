"""Sensors: the IMU reports a known tilt; the foot sensors carry the body weight."""

import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.math import SpatialVelocity
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from lola.robot.model import add_ground, add_lola, standing_configuration
from lola.robot.parameters import BASE_BODY, JOINT_NAMES
from lola.systems.sensors import (
    FootForceSensors, ImuConfig, ImuSensor, JointEncoders, connect_foot_sensors)


def _standing_diagram(imu_config=ImuConfig()):
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(MultibodyPlantConfig(
        time_step=0.001, discrete_contact_approximation="sap",
        contact_model="point"), builder)
    lola = add_lola(plant)
    add_ground(plant)
    plant.Finalize()
    q0 = standing_configuration(plant, knee_bend_rad=0.3)
    plant.SetDefaultPositions(q0)
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, q0)
    q_j = np.array([plant.GetJointByName(n).get_angle(ctx) for n in JOINT_NAMES])
    src = builder.AddSystem(ConstantVectorSource(np.concatenate([q_j, np.zeros(24)])))
    builder.Connect(src.get_output_port(), plant.get_desired_state_input_port(lola))
    imu = builder.AddNamedSystem("imu", ImuSensor(plant, imu_config))
    fts = builder.AddNamedSystem("fts", FootForceSensors(plant))
    enc = builder.AddNamedSystem("enc", JointEncoders(plant))
    builder.Connect(plant.get_state_output_port(), imu.GetInputPort("plant_state"))
    connect_foot_sensors(builder, plant, fts)
    builder.Connect(plant.get_state_output_port(), enc.get_input_port(0))
    return builder.Build(), plant, imu, fts, enc, q0, q_j


def test_imu_reports_known_tilt():
    diagram, plant, imu, _, _, q0, _ = _standing_diagram()
    context = diagram.CreateDefaultContext()
    pc = plant.GetMyMutableContextFromRoot(context)
    plant.SetPositions(pc, q0)
    rpy = RollPitchYaw(0.1, -0.05, 0.3)
    plant.SetFreeBodyPose(pc, plant.GetBodyByName(BASE_BODY), RigidTransform(rpy, [0, 0, 1.2]))
    imu_ctx = imu.GetMyMutableContextFromRoot(context)
    imu.ExecuteForcedEvents(imu_ctx)
    got = imu.GetOutputPort("rpy_rad").Eval(imu_ctx)
    np.testing.assert_allclose(got, rpy.vector(), atol=1e-9)


def test_imu_reports_known_rate_and_matches_drake_kinematics():
    """Angular rate in the IMU frame, and the orientation, against Drake's frame
    kinematics (the sensor reads the floating base's state directly)."""
    diagram, plant, imu, _, _, q0, _ = _standing_diagram()
    context = diagram.CreateDefaultContext()
    pc = plant.GetMyMutableContextFromRoot(context)
    plant.SetPositions(pc, q0)
    body = plant.GetBodyByName(BASE_BODY)
    plant.SetFreeBodyPose(pc, body, RigidTransform(RollPitchYaw(-0.2, 0.1, 1.0), [0, 0, 1.1]))
    w_W = np.array([0.3, -0.4, 0.7])
    plant.SetFreeBodySpatialVelocity(pc, body, SpatialVelocity(w_W, [0.1, 0.0, 0.0]))
    imu_ctx = imu.GetMyMutableContextFromRoot(context)
    imu.ExecuteForcedEvents(imu_ctx)
    frame = plant.GetFrameByName("imu")
    R_WI = frame.CalcPoseInWorld(pc).rotation()
    w_I = R_WI.inverse().multiply(frame.CalcSpatialVelocityInWorld(pc).rotational())
    np.testing.assert_allclose(imu.GetOutputPort("angular_velocity_I_rad_per_s").Eval(imu_ctx),
                               w_I, atol=1e-12)
    q = imu.GetOutputPort("orientation_wxyz").Eval(imu_ctx)
    np.testing.assert_allclose(abs(np.dot(q, R_WI.ToQuaternion().wxyz())), 1.0, atol=1e-12)


def test_imu_noise_bias_and_latency():
    cfg = ImuConfig(orientation_bias_rad=[0.01, 0.0, 0.0], latency_s=0.003, seed=3)
    diagram, plant, imu, _, _, q0, _ = _standing_diagram(cfg)
    context = diagram.CreateDefaultContext()
    pc = plant.GetMyMutableContextFromRoot(context)
    plant.SetPositions(pc, q0)
    imu_ctx = imu.GetMyMutableContextFromRoot(context)
    imu.ExecuteForcedEvents(imu_ctx)
    # Latency 3 samples: after one sample the output still shows the initial value.
    np.testing.assert_allclose(imu.GetOutputPort("rpy_rad").Eval(imu_ctx), 0.0, atol=1e-12)
    for _ in range(3):
        imu.ExecuteForcedEvents(imu_ctx)
    roll = imu.GetOutputPort("rpy_rad").Eval(imu_ctx)[0]
    assert roll == pytest.approx(0.01, abs=1e-6)


def test_imu_latency_without_noise():
    """The compiled (noise-free) path keeps its delay line: 2 samples of latency."""
    diagram, plant, imu, _, _, q0, _ = _standing_diagram(ImuConfig(latency_s=0.002))
    context = diagram.CreateDefaultContext()
    pc = plant.GetMyMutableContextFromRoot(context)
    plant.SetPositions(pc, q0)
    rpy = RollPitchYaw(0.05, 0.02, -0.1)
    plant.SetFreeBodyPose(pc, plant.GetBodyByName(BASE_BODY), RigidTransform(rpy, [0, 0, 1.2]))
    imu_ctx = imu.GetMyMutableContextFromRoot(context)
    for _ in range(2):
        imu.ExecuteForcedEvents(imu_ctx)
        np.testing.assert_allclose(imu.GetOutputPort("rpy_rad").Eval(imu_ctx), 0.0, atol=1e-12)
    imu.ExecuteForcedEvents(imu_ctx)
    np.testing.assert_allclose(imu.GetOutputPort("rpy_rad").Eval(imu_ctx), rpy.vector(),
                               atol=1e-9)


def test_foot_sensors_carry_body_weight_and_encoders_read_joints():
    diagram, plant, _, fts, enc, q0, q_j = _standing_diagram()
    sim = Simulator(diagram)
    sim.AdvanceTo(1.0)
    context = sim.get_context()
    fts_ctx = fts.GetMyContextFromRoot(context)
    fz = sum(fts.GetOutputPort(f"{s}_wrench").Eval(fts_ctx)[5] for s in ("right", "left"))
    pc = plant.GetMyContextFromRoot(context)
    weight = plant.CalcTotalMass(pc) * 9.81
    assert fz == pytest.approx(weight, rel=0.02)
    # Standing symmetric: both feet carry about half.
    fr = fts.GetOutputPort("right_wrench").Eval(fts_ctx)[5]
    assert fr == pytest.approx(weight / 2, rel=0.1)
    q_enc = enc.GetOutputPort("position_rad").Eval(enc.GetMyContextFromRoot(context))
    assert np.max(np.abs(q_enc - q_j)) < 0.01


def _contact_wrenches_from_results(plant, plant_context) -> dict[str, np.ndarray]:
    """Oracle: every contact force on a foot's two bodies (ContactResults), summed about
    the sole origin, in the sole frame [torque, force]."""
    from lola.robot.parameters import FOOT_BODIES, TOE_BODIES

    results = plant.get_contact_results_output_port().Eval(plant_context)
    out = {}
    for side in ("right", "left"):
        bodies = {plant.GetBodyByName(FOOT_BODIES[side]).index(),
                  plant.GetBodyByName(TOE_BODIES[side]).index()}
        X_WS = plant.GetFrameByName(f"{side}_sole").CalcPoseInWorld(plant_context)
        tau, force = np.zeros(3), np.zeros(3)
        for i in range(results.num_point_pair_contacts()):
            info = results.point_pair_contact_info(i)
            for body, sign in ((info.bodyB_index(), 1.0), (info.bodyA_index(), -1.0)):
                if body in bodies:
                    f = sign * info.contact_force()
                    tau += np.cross(info.contact_point() - X_WS.translation(), f)
                    force += f
        R = X_WS.rotation().matrix()
        out[side] = np.concatenate([R.T @ tau, R.T @ force])
    return out


def test_foot_sensors_equal_the_summed_contact_forces_while_walking():
    """The sensors' Newton-Euler wrench (ankle reaction, weight, momentum rate) against
    the plant's contact results, in stance, swing, impact and double support."""
    from lola.diagram import build_walk_diagram
    from lola.scenario import load_scenario

    w = build_walk_diagram(load_scenario(
        "diagrams/walk.yaml", text="{walk: {steps: 3}}"))
    fts = w.station.foot_force_sensors
    sim = Simulator(w.diagram)
    sim.Initialize()
    worst_f, worst_t, loaded, swinging = 0.0, 0.0, 0, 0
    for t in np.arange(0.5, 3.6, 0.0137):
        sim.AdvanceTo(t)
        root = sim.get_context()
        measured = fts.measure(fts.GetMyContextFromRoot(root))
        oracle = _contact_wrenches_from_results(w.plant, w.plant.GetMyContextFromRoot(root))
        for side in ("right", "left"):
            worst_t = max(worst_t, np.max(np.abs(measured[side][:3] - oracle[side][:3])))
            worst_f = max(worst_f, np.max(np.abs(measured[side][3:] - oracle[side][3:])))
            loaded += oracle[side][5] > 100.0
            swinging += oracle[side][5] == 0.0
    assert loaded > 100 and swinging > 50  # both phases were sampled
    # measured: 0.086 N, 0.016 N m (horizontal, under 600 N loads)
    assert worst_f < 0.25 and worst_t < 0.05


def test_encoders_sample_the_joints_and_quantize_the_positions():
    """The encoders' sample is the plant's joint positions and rates in JOINT_NAMES order
    (the state after the step the sample follows); a resolution rounds the positions only."""
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(MultibodyPlantConfig(time_step=0.001), builder)
    add_lola(plant)
    plant.Finalize()
    exact = builder.AddSystem(JointEncoders(plant))
    coarse = builder.AddSystem(JointEncoders(plant, resolution_rad=0.01))
    for enc in (exact, coarse):
        builder.Connect(plant.get_state_output_port(), enc.get_input_port(0))
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    pc = plant.GetMyMutableContextFromRoot(context)
    rng = np.random.default_rng(3)
    joints = [plant.GetJointByName(n) for n in JOINT_NAMES]
    for k, j in enumerate(joints):
        j.set_angle(pc, 0.1 * rng.standard_normal())
        j.set_angular_rate(pc, 0.5 * rng.standard_normal() + k)
    q = np.array([j.get_angle(pc) for j in joints])
    v = np.array([j.get_angular_rate(pc) for j in joints])
    sampled = diagram.AllocateDiscreteVariables()
    diagram.CalcForcedDiscreteVariableUpdate(context, sampled)
    context.SetDiscreteState(sampled)
    for enc, q_expected in ((exact, q), (coarse, np.round(q / 0.01) * 0.01)):
        ec = enc.GetMyContextFromRoot(context)
        np.testing.assert_array_equal(enc.GetOutputPort("position_rad").Eval(ec), q_expected)
        np.testing.assert_array_equal(enc.GetOutputPort("velocity_rad_per_s").Eval(ec), v)


def test_sensors_reject_configurations_they_cannot_sample():
    plant, _ = AddMultibodyPlant(MultibodyPlantConfig(time_step=1e-3), DiagramBuilder())
    add_lola(plant)
    plant.Finalize()
    for config, field in ((ImuConfig(latency_s=-0.002), "latency_s"),
                          (ImuConfig(rate_hz=float("nan")), "rate_hz"),
                          (ImuConfig(orientation_noise_std_rad=-1e-3), "orientation_noise"),
                          (ImuConfig(rate_bias_rad_per_s=[0.0, float("inf"), 0.0]), "rate_bias"),
                          (ImuConfig(seed=-3), "seed")):
        with pytest.raises(ValueError, match=field):
            ImuSensor(plant, config)
    with pytest.raises(ValueError, match="rate_hz"):
        FootForceSensors(plant, rate_hz=0.0)
    with pytest.raises(ValueError, match="rate_hz"):
        JointEncoders(plant, rate_hz=-1.0)
    with pytest.raises(ValueError, match="resolution_rad"):
        JointEncoders(plant, resolution_rad=float("nan"))
