"""LOLA's walking controller: the paper's modules (Fig. 2) in one Diagram whose only inputs
are the robot's sensors.

``make_walking_controller(scenario, q_standing)`` builds a Diagram named
``walking_controller`` holding the ideal motion planner, the known environment E (the
scenario's obstacles, which the local control's swing leg avoids, paper 4.5) and the local
control (paper 3.2) and, for robust walking (``scenario.robust.enabled``), the safe
regions, the state observer and the trajectory adaptation (paper 5, 6). Its exported ports:

=========================================  =====  ==========================================
port                                        size   what
=========================================  =====  ==========================================
input ``imu_orientation_wxyz``              4      from the station's IMU
input ``imu_angular_velocity_rad_per_s``    3      from the station's IMU (IMU frame)
input ``right_foot_wrench``,                6      from the station's foot force/torque
``left_foot_wrench``                               sensors ([tau, f], sole frame)
input ``joint_position_rad``                24     from the station's joint encoders (a goal
                                                   walk's leg odometry, its heading from the
                                                   IMU)
input ``depth_image_m``, ``image_time_s``   -, 1   vision only: the head camera's frames
output ``desired_state``                    48     the joint commands [q_d, v_d]
output ``ideal_motion``                     -      the current PlannedMotion
output ``stabilizer_state``                 6      the contact force control's state
output ``footstep_modification``            -      robust only: the current modification
output ``safe_regions``                     -      robust only: the next foothold's regions
output ``state_estimate``                   10     robust only: the observer's estimate
output ``environment``                      -      vision only: E as the camera saw it
=========================================  =====  ==========================================

With ``perception.source: vision`` the environment model E is the vision system's
(:class:`lola.systems.vision.VisionSystem`: what the head camera has seen), not the
scenario's obstacles. The controller sees the robot only through these inputs: it holds no
plant.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np
from pydrake.systems.framework import Diagram, DiagramBuilder

from lola.control.inverse_kinematics import IkConfig, VelocityIK, settle
from lola.control.parameter_optimization import ParameterOptimizer
from lola.planning.goal_walk import GoalStepPlanner, goal_walking_parameters
from lola.planning.step_source import check_walk_command, walking_parameters
from lola.planning.types import WalkingParameters
from lola.scenario import Scenario, scenario_field
from lola.systems.environment import KnownEnvironment, SafeRegionsSystem
from lola.systems.ideal_motion_system import IdealMotionPlanner
from lola.systems.local_control import LocalControl
from lola.systems.stabilization import (
    StateObserverSystem, TrajectoryAdaptationSystem, prediction_model_config)
from lola.systems.vision import VisionSystem
from lola.world.environment import EnvironmentModel, environment_from_scenery

#: The controller's sensor inputs: (controller input, station output of the same name).
SENSOR_INPUTS = ("imu_orientation_wxyz", "imu_angular_velocity_rad_per_s",
                 "right_foot_wrench", "left_foot_wrench", "joint_position_rad")
#: The controller's camera inputs (``perception.source: vision``), the station's outputs of
#: the same name.
CAMERA_INPUTS = ("depth_image_m", "image_time_s")


@dataclass(frozen=True)
class WalkingController:
    """The built controller and handles to its parts (the robust ones None unless
    ``scenario.robust.enabled``)."""

    diagram: Diagram
    ideal_motion: IdealMotionPlanner
    local_control: LocalControl
    walking_parameters: WalkingParameters
    #: The initial configuration the controller starts from (floating base then joints,
    #: the plant's order): the IK's solution of the plan's first target.
    q0: np.ndarray
    observer: StateObserverSystem | None = None
    adaptation: TrajectoryAdaptationSystem | None = None
    safe_regions: SafeRegionsSystem | None = None
    #: The environment model E the controller was given (robust only).
    environment: EnvironmentModel | None = None
    #: The A*-thread's planner of a goal walk (walk.pattern "goal"), else None.
    step_planner: GoalStepPlanner | None = None
    #: The goal walk's parameter optimization (paper 4.4), else None.
    parameter_optimizer: ParameterOptimizer | None = None
    #: The vision system (``perception.source: vision``), else None.
    vision: VisionSystem | None = None


def make_walking_controller(scenario: Scenario, q_standing: np.ndarray) -> WalkingController:
    """The controller of ``scenario`` (its ``walk``, ``local_control``, ``robust`` and, as
    the environment model, ``obstacles``), starting from ``q_standing`` (the standing pose
    with bent knees, the plant's position order). Raises ScenarioError for a value its
    systems reject, naming the scenario field."""
    builder = DiagramBuilder()
    use_vision = scenario.perception.source == "vision"
    # with vision, E starts empty: the robot knows only what its camera has seen
    env = EnvironmentModel() if use_vision else environment_from_scenery(
        scenario.obstacles, scenario.platforms, scenario.cylinders)
    step_planner = None
    with scenario_field("walk"):
        w = scenario.walk
        if w.pattern == "goal":
            check_walk_command(w)
            params, step_planner = goal_walking_parameters(
                env, w.goal_xy_m, w.goal_yaw_deg, step_time_s=w.step_time_s,
                double_support_ratio=w.double_support_ratio, com_height_m=w.com_height_m,
                swing_height_m=w.swing_height_m, swing_pitch_rad=math.radians(w.swing_pitch_deg),
                heel_lift_rad=math.radians(w.heel_lift_deg),
                goal_changes=[(c.time_s, c.goal_xy_m, c.goal_yaw_deg) for c in w.goal_changes])
        else:
            params = walking_parameters(w)
    optimizer = None
    if step_planner is not None and scenario.parameter_optimization.enabled:
        with scenario_field("parameter_optimization"):
            optimizer = ParameterOptimizer(env, scenario.local_control.ik, q_standing,
                                           scenario.parameter_optimization)
    with scenario_field("walk"):
        ideal = builder.AddNamedSystem("ideal_motion", IdealMotionPlanner(
            params, t0_s=0.0, standing_phase_s=w.start_delay_s,
            shift_remaining=w.remaining_steps_follow_modification, step_planner=step_planner,
            parameter_optimizer=optimizer))
        params = ideal.walking_parameters
        q0 = initial_configuration(q_standing, scenario.local_control.ik,
                                   ideal.initial_plan.sample(0.0))
    with scenario_field("local_control"):
        local = builder.AddNamedSystem("local_control", LocalControl(
            scenario.local_control, ideal.initial_plan, q0, head_look_ahead_s=(
                scenario.perception.head_look_ahead_s if use_vision else 0.0)))
    builder.Connect(ideal.GetOutputPort("ideal_motion"), local.GetInputPort("motion"))
    imu_q = builder.ExportInput(local.GetInputPort("imu_orientation_wxyz"),
                                "imu_orientation_wxyz")
    imu_w = builder.ExportInput(local.GetInputPort("imu_angular_velocity"),
                                "imu_angular_velocity_rad_per_s")
    wrench = {side: builder.ExportInput(local.GetInputPort(f"{side}_wrench"),
                                        f"{side}_foot_wrench")
              for side in ("right", "left")}
    q_in = builder.ExportInput(ideal.GetInputPort("joint_position_rad"), "joint_position_rad")
    builder.ConnectInput(imu_q, ideal.GetInputPort("imu_orientation_wxyz"))
    vision = None
    if use_vision:
        with scenario_field("perception"):
            vision = builder.AddNamedSystem("vision", VisionSystem(
                scenario.perception, ideal.initial_plan))
        for name in CAMERA_INPUTS:
            builder.ExportInput(vision.GetInputPort(name), name)
        builder.ConnectInput(q_in, vision.GetInputPort("joint_position_rad"))
        builder.ConnectInput(imu_q, vision.GetInputPort("imu_orientation_wxyz"))
        for side in ("right", "left"):
            builder.ConnectInput(wrench[side], vision.GetInputPort(f"{side}_wrench"))
        builder.Connect(ideal.GetOutputPort("ideal_motion"), vision.GetInputPort("ideal_motion"))
        env_out = vision.GetOutputPort("environment")
        builder.ExportOutput(env_out, "environment")
    else:
        moving = {i: o for i, o in enumerate(scenario.obstacles) if o.moves}  # E's box ids
        known = builder.AddNamedSystem("known_environment", KnownEnvironment(env, moving))
        env_out = known.GetOutputPort("environment")
    builder.Connect(env_out, local.GetInputPort("environment"))
    builder.Connect(env_out, ideal.GetInputPort("environment"))
    builder.ExportOutput(local.GetOutputPort("desired_state"), "desired_state")
    builder.ExportOutput(ideal.GetOutputPort("ideal_motion"), "ideal_motion")
    builder.ExportOutput(local.GetOutputPort("stabilizer_state"), "stabilizer_state")
    robust = {}
    if scenario.robust.enabled:
        robust = _add_robust_walking(builder, scenario, env, env_out, ideal, local, imu_q,
                                     imu_w, wrench)
    diagram = builder.Build()
    diagram.set_name("walking_controller")
    return WalkingController(diagram, ideal, local, params, q0, step_planner=step_planner,
                             parameter_optimizer=optimizer, vision=vision, **robust)


def _add_robust_walking(builder: DiagramBuilder, scenario, env: EnvironmentModel,
                        env_out, ideal: IdealMotionPlanner,
                        local: LocalControl, imu_q, imu_w, wrench: dict) -> dict:
    """Safe regions, state observer and trajectory adaptation (paper Fig. 2 and 13),
    connected to the environment model's output ``env_out``, the ideal motion, the local control and the
    exported sensor inputs; their outputs exported."""
    r = scenario.robust
    model = prediction_model_config(scenario.local_control.contact_force_control,
                                    r.adaptation.stabilizer_torque_share)
    with scenario_field("robust.safe_regions"):
        regions = builder.AddNamedSystem("safe_regions", SafeRegionsSystem(
            r.safe_regions, ideal.initial_plan, env))
    with scenario_field("robust.observer"):
        observer = builder.AddNamedSystem("state_observer", StateObserverSystem(
            r.observer, model, ideal.initial_plan, R_BI=local.ik.imu_rotation_in_body()))
    with scenario_field("robust.adaptation"):
        adaptation = builder.AddNamedSystem("trajectory_adaptation", TrajectoryAdaptationSystem(
            r.adaptation, model, ideal.initial_plan, regions.initial_regions))
    builder.Connect(env_out, regions.GetInputPort("environment"))
    for sink in (regions, observer, adaptation):
        builder.Connect(ideal.GetOutputPort("ideal_motion"), sink.GetInputPort("ideal_motion"))
    builder.ConnectInput(imu_q, observer.GetInputPort("imu_orientation_wxyz"))
    builder.ConnectInput(imu_w, observer.GetInputPort("imu_angular_velocity"))
    builder.Connect(observer.GetOutputPort("estimate"), adaptation.GetInputPort("estimate"))
    for side in ("right", "left"):
        builder.ConnectInput(wrench[side], adaptation.GetInputPort(f"{side}_wrench"))
    builder.Connect(regions.GetOutputPort("safe_regions"),
                    adaptation.GetInputPort("safe_regions"))
    mod = adaptation.GetOutputPort("footstep_modification")
    for sink in (local, ideal, observer):
        builder.Connect(mod, sink.GetInputPort("footstep_modification"))
    builder.ExportOutput(mod, "footstep_modification")
    builder.ExportOutput(regions.GetOutputPort("safe_regions"), "safe_regions")
    builder.ExportOutput(observer.GetOutputPort("estimate"), "state_estimate")
    return dict(observer=observer, adaptation=adaptation, safe_regions=regions,
                environment=env)


def initial_configuration(q_standing: np.ndarray, ik_config: IkConfig, target) -> np.ndarray:
    """The robot's initial configuration: the IK's solution of the pattern's first
    task-space target (so the plan and the robot agree at t = 0), started from the
    standing pose ``q_standing``. Raises ValueError when the IK cannot reach it."""
    ik = VelocityIK(ik_config)
    ik.reset(q_standing)
    error = settle(ik, target, iterations=400, dt_s=0.005)
    if error > 1e-3:
        raise ValueError(f"the walk's initial pose (CoM height {target.p_WCoM[2]:.3f} m) "
                         f"is not reachable from the standing pose: task error {error:.4f}")
    return ik.q_d.copy()
