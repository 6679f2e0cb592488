"""The vision system in the walking Diagram (lola.systems.vision, perception: {source:
vision}): the camera pose from the robot's own sensors against the plant's true camera, no
obstacle seen while walking in an empty world (the robot's own arms taken out), and bad
frames or sensor values logged with E kept as it was."""

import logging

import numpy as np
import pytest
from pydrake.math import RigidTransform
from pydrake.systems.analysis import Simulator

from lola.diagram import build_walk_diagram
from lola.experiment import start_simulator
from lola.perception.camera import HEAD_BODY, X_HC_camera
from lola.scenario import DIAGRAMS_DIR, load_scenario
from lola.systems.vision import PerceptionConfig, VisionSystem
from lola.world.environment import EnvironmentModel

WALK_S = 3.0


@pytest.fixture(scope="module")
def walking():
    """walk.yaml seen by the head camera, walked for WALK_S, the true camera pose and the
    estimate sampled every 0.1 s."""
    scenario = load_scenario(DIAGRAMS_DIR / "walk.yaml",
                             text="{perception: {source: vision}, walk: {steps: 6}}")
    walk = build_walk_diagram(scenario)
    sim = start_simulator(walk)
    vision = walk.controller.vision
    head = walk.plant.GetBodyByName(HEAD_BODY)
    X_HC = RigidTransform(X_HC_camera(scenario.perception.camera.mount_pitch_deg))
    poses = []
    for t in np.arange(0.1, WALK_S + 1e-9, 0.1):
        sim.AdvanceTo(t)
        root = sim.get_context()
        plant_context = walk.plant.GetMyContextFromRoot(root)
        true = (walk.plant.EvalBodyPoseInWorld(plant_context, head) @ X_HC).GetAsMatrix4()
        poses.append((true, vision.camera_pose(vision.GetMyContextFromRoot(root))))
    return walk, sim, poses


def test_the_camera_pose_estimate_matches_the_plants_camera(walking):
    _, _, poses = walking
    dp = [np.linalg.norm(true[:3, 3] - est[:3, 3]) for true, est in poses]
    dR = [np.arccos(np.clip((np.trace(true[:3, :3].T @ est[:3, :3]) - 1) / 2, -1, 1))
          for true, est in poses]
    assert max(dp) < 0.01, dp
    assert max(dR) < 0.01, dR


def test_no_obstacle_is_seen_while_walking_in_an_empty_world(walking):
    walk, sim, _ = walking
    vision = walk.controller.vision
    frames = vision.frames(vision.GetMyContextFromRoot(sim.get_context()))
    used = [f for f in frames if not f.skipped]
    assert len(used) >= 0.9 * WALK_S * walk.scenario.perception.camera.rate_hz
    assert max(f.tracks for f in used) == 0, [(f.t_s, f.detected) for f in used if f.tracks]


def test_the_robots_own_legs_in_view_are_not_obstacles():
    """A camera pitched 65 deg down sees the legs and feet: with the robot's own SSVs
    taken out no cluster remains; without, they are obstacles."""
    from lola.perception.camera_pose import CameraPoseEstimator
    from lola.perception.detection import DetectionConfig, detect_obstacles

    scenario = load_scenario(DIAGRAMS_DIR / "walk.yaml", text=(
        "{perception: {source: vision, camera: {mount_pitch_deg: 65.0}}}"))
    walk = build_walk_diagram(scenario)
    root = walk.diagram.CreateDefaultContext()
    plant = walk.plant
    plant.SetPositions(plant.GetMyMutableContextFromRoot(root), walk.station.lola, walk.q0)
    camera = walk.station.camera
    depth = camera.render(camera.GetMyContextFromRoot(root))
    q, quat = sensor_values(walk, root)
    p_WS = walk.ideal_motion.initial_plan.sample(0.0).feet["right"].p_WS
    pose = CameraPoseEstimator(65.0)
    X_WC = pose.X_WC(q, quat, "right", p_WS)
    cfg = DetectionConfig(range_m=tuple(scenario.perception.camera.range_m))
    intrinsics = scenario.perception.camera.intrinsics()
    seen = detect_obstacles(depth, intrinsics, X_WC, cfg)
    assert len(seen.boxes) >= 1  # the legs
    filtered = detect_obstacles(depth, intrinsics, X_WC, cfg,
                                robot_capsules_W=pose.robot_capsules_W(X_WC))
    assert filtered.boxes == ()


def sensor_values(walk, root) -> tuple[np.ndarray, np.ndarray]:
    """What the encoders and the IMU read in ``root`` (before their first sample their
    outputs are not yet the plant's): the joint angles and R_WI as w, x, y, z."""
    from lola.robot.parameters import JOINT_NAMES

    plant = walk.plant
    pc = plant.GetMyContextFromRoot(root)
    q = np.array([plant.GetJointByName(n).GetOnePosition(pc) for n in JOINT_NAMES])
    quat = plant.GetFrameByName("imu").CalcPoseInWorld(pc).rotation().ToQuaternion().wxyz()
    return q, quat


def lone_vision(walk):
    """A VisionSystem of its own with the walk's sensor values at t = 0 fixed on its
    inputs, in a Simulator."""
    vision = VisionSystem(PerceptionConfig(source="vision"), walk.ideal_motion.initial_plan)
    context = vision.CreateDefaultContext()
    root = walk.diagram.CreateDefaultContext()
    walk.plant.SetPositions(walk.plant.GetMyMutableContextFromRoot(root), walk.station.lola,
                            walk.q0)
    q, quat = sensor_values(walk, root)
    vision.GetInputPort("joint_position_rad").FixValue(context, q)
    vision.GetInputPort("imu_orientation_wxyz").FixValue(context, quat)
    for side in ("right", "left"):  # standing: half the weight on each foot
        vision.GetInputPort(f"{side}_wrench").FixValue(context, [0, 0, 0, 0, 0, 500.0])
    vision.GetInputPort("ideal_motion").FixValue(context, walk.ideal_motion.initial_plan)
    camera = walk.station.camera
    good = camera.render(camera.GetMyContextFromRoot(root))
    return vision, context, good, Simulator(vision, context)


def test_bad_frames_and_sensor_values_keep_the_environment(walking, caplog):
    walk, _, _ = walking
    vision, context, good, sim = lone_vision(walk)
    depth_port, time_port = vision.GetInputPort("depth_image_m"), vision.GetInputPort(
        "image_time_s")
    # a box in front of the robot, painted into a good frame: one track
    box = good.copy()
    box[100:140, 140:180] = 1.5
    depth_port.FixValue(context, box)
    time_port.FixValue(context, [0.0])
    sim.AdvanceTo(0.01)
    env0 = vision.GetOutputPort("environment").Eval(context)
    assert isinstance(env0, EnvironmentModel) and len(env0.obstacles) == 1
    bad = [
        ("NaN frame", np.full_like(good, np.nan), [0.04], None),
        ("empty frame", np.zeros((0, 0), dtype=np.float32), [0.07], None),
        ("the sky", np.full_like(good, np.inf), [0.10], None),
        ("dropped frame", good, [0.10], None),  # the same capture time again
        ("NaN encoders", good, [0.14], ("joint_position_rad", np.full(24, np.nan))),
        ("NaN IMU", good, [0.17], ("imu_orientation_wxyz", np.full(4, np.nan))),
    ]
    t = 0.01
    caplog.set_level(logging.WARNING, logger="lola.systems.vision")
    for what, depth, t_image, sensor in bad:
        depth_port.FixValue(context, depth)
        time_port.FixValue(context, t_image)
        if sensor is not None:
            saved = vision.GetInputPort(sensor[0]).Eval(context).copy()
            vision.GetInputPort(sensor[0]).FixValue(context, sensor[1])
        caplog.clear()
        t += 1.0 / 30.0
        sim.AdvanceTo(t)
        env = vision.GetOutputPort("environment").Eval(context)
        assert env.version == env0.version, what
        assert [o.id for o in env.obstacles] == [o.id for o in env0.obstacles], what
        assert any("E kept" in r.getMessage() for r in caplog.records), what
        if sensor is not None:
            vision.GetInputPort(sensor[0]).FixValue(context, saved)
    skipped = [f.skipped for f in vision.frames(context)]
    assert sum(bool(s) for s in skipped) == len(bad), skipped


def test_the_odometry_drift_moves_the_camera_pose_estimate(walking):
    walk, _, _ = walking
    vision, context, _, _ = lone_vision(walk)
    drifting = VisionSystem(PerceptionConfig(source="vision", odometry_drift_m_per_s=[0.2, -0.1]),
                            walk.ideal_motion.initial_plan)
    other = drifting.CreateDefaultContext()
    for port in range(vision.num_input_ports()):
        name = vision.get_input_port(port).get_name()
        if name in ("depth_image_m", "image_time_s"):
            continue
        drifting.GetInputPort(name).FixValue(other, vision.GetInputPort(name).Eval(context))
    context.SetTime(2.0)
    other.SetTime(2.0)
    d = drifting.camera_pose(other)[:3, 3] - vision.camera_pose(context)[:3, 3]
    np.testing.assert_allclose(d, [0.4, -0.2, 0.0], atol=1e-9)


def test_the_head_looks_along_the_path():
    """The goal walk around a block turns right, then left: the head pans toward where the
    feet will be (right, negative) before the upper body has turned as far; on the
    straight walk it looks straight ahead."""
    scenario = load_scenario(DIAGRAMS_DIR / "walk_to_goal.yaml",
                             text="{perception: {source: vision}}")
    walk = build_walk_diagram(scenario)
    sim = start_simulator(walk)
    sim.AdvanceTo(3.0)
    pc = walk.plant.GetMyContextFromRoot(sim.get_context())
    pan = walk.plant.GetJointByName("head_pan").get_angle(pc)
    R = walk.plant.GetBodyByName("upper_body").EvalPoseInWorld(pc).rotation().matrix()
    yaw = np.arctan2(R[1, 0], R[0, 0])
    assert pan < np.radians(-10.0) and yaw < 0.0  # both to the right, the head ahead


def test_on_a_straight_walk_the_head_looks_straight_ahead(walking):
    walk, sim, _ = walking
    pc = walk.plant.GetMyContextFromRoot(sim.get_context())
    assert abs(walk.plant.GetJointByName("head_pan").get_angle(pc)) < np.radians(1.0)
