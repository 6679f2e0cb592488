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
from lola.systems.sensors import FootForceSensors, ImuConfig, ImuSensor, JointEncoders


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
    builder.Connect(plant.get_contact_results_output_port(), fts.GetInputPort("contact_results"))
    builder.Connect(plant.get_state_output_port(), fts.GetInputPort("plant_state"))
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
