"""Scenario dataclasses, loading, and assembly of LOLA's walking Diagram (paper Fig. 2).

``load_scenario(path, overrides)`` reads a YAML file under ``diagrams/`` with
``yaml_load_typed`` (unknown keys are errors); ``build_walk_diagram(scenario)`` wires the
plant, the sensors, the control hierarchy and the visualisation, every system named.
"""


from dataclasses import dataclass, field
import logging
import math
from pathlib import Path

import numpy as np
from pydrake.common.yaml import yaml_load_typed
from pydrake.geometry import Meshcat, MeshcatVisualizer, MeshcatVisualizerParams, Role
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.systems.framework import DiagramBuilder

from lola.control.contact_force_control import ContactForceControlConfig
from lola.planning import step_source
from lola.planning.types import WalkingParameters
from lola.robot.model import CONTACT_MODEL, add_ground, add_lola, standing_configuration
from lola.robot.parameters import BASE_BODY
from lola.systems.ideal_motion_system import IdealMotionPlanner
from lola.systems.local_control import LocalControl, LocalControlConfig
from lola.systems.monitor import FallCriteria, Monitor
from lola.systems.push import Push, PushConfig
from lola.systems.environment import (
    KnownEnvironment, SafeRegionsConfig, SafeRegionsSystem, environment_from_boxes)
from lola.systems.sensors import (
    FootForceSensors, ImuConfig, ImuSensor, JointEncoders, check_imu_config,
    connect_foot_sensors)

_log = logging.getLogger(__name__)

REPO_ROOT = Path(__file__).resolve().parent.parent
DIAGRAMS_DIR = REPO_ROOT / "diagrams"

#: Discrete contact approximations of the SAP family (required by PD-controlled actuators).
SAP_FAMILY = ("sap", "similar", "lagged")


@dataclass
class WalkCommand:
    """The step source's command (until the step planner exists).

    pattern: "in_place", "straight", "turn" or "side". steps: number of steps.
    step_length_m: forward step length (straight). turn_deg: total turn (turn).
    side_step_m: lateral displacement per step pair (side); side_direction: "left"/"right".
    step_time_s, double_support_ratio, com_height_m, swing_height_m: walking parameters;
    swing_pitch_deg: the swing foot's toe-down pitch at the apex (WalkingParameters).
    start_delay_s: standing time before the first step.
    remaining_steps_follow_modification: after a modified step, the remaining footholds
    move with it (the command is relative to the real stance foot); False keeps them
    fixed in W (the ideal motion then walks back to them).
    """

    pattern: str = "straight"
    steps: int = 20
    step_length_m: float = 0.30
    turn_deg: float = 90.0
    side_step_m: float = 0.10
    side_direction: str = "left"
    step_time_s: float = 0.8
    double_support_ratio: float = 0.2
    com_height_m: float = 0.9
    swing_height_m: float = 0.05
    swing_pitch_deg: float = 0.0
    start_delay_s: float = 1.0
    remaining_steps_follow_modification: bool = False


@dataclass
class BoxObstacle:
    """A box obstacle on the ground. center_m: box centre in W; size_m: extents; yaw_deg."""

    name: str = "obstacle"
    center_m: list[float] = field(default_factory=lambda: [0.5, 0.0, 0.1])
    size_m: list[float] = field(default_factory=lambda: [0.1, 0.4, 0.2])
    yaw_deg: float = 0.0


@dataclass
class ObserverSettings:
    """The state observer (paper 5.2): rate and the EKF's measurement noise model."""

    rate_hz: float = 1000.0
    inclination_noise_std_rad: float = 2e-3
    rate_noise_std_rad_per_s: float = 1e-2


@dataclass
class AdaptationSettings:
    """The trajectory adaptation (paper 5.3, 6.3).

    mode: off, unconstrained, projected, penalty or exact. rate_hz: adaptation rate.
    horizon_s: prediction horizon. step_weight_per_m2: s_p of cost (4).
    penalty_weight_per_m2: beta of the penalty (15).
    """

    mode: str = "projected"
    rate_hz: float = 100.0
    #: Range of the modification along x and y (m), on top of the reachable area of the
    #: stance foot (which bounds it per step); y = [0, 0] adapts x only.
    delta_L_x_limits_m: list[float] = field(default_factory=lambda: [-0.25, 0.25])
    delta_L_y_limits_m: list[float] = field(default_factory=lambda: [-0.15, 0.15])
    #: Components of the optimum ΔL (x, y) smaller than this are not applied (m; planar
    #: modes, see AdaptationConfig.dead_band_m).
    delta_L_dead_band_m: list[float] = field(default_factory=lambda: [0.0, 0.0])
    horizon_s: float = 1.0
    #: Diagonals of Q (running, per s) and S_z (terminal) of cost (4) on [z, phi, zdot,
    #: phidot], the same for x and y.
    q_weights: list[float] = field(default_factory=lambda: [10.0, 1.0, 0.0, 0.05])
    terminal_weights: list[float] = field(default_factory=lambda: [0.0, 2.0, 0.0, 0.2])
    step_weight_per_m2: float = 0.02
    penalty_weight_per_m2: float = 100.0
    #: With a warm start, the coarse scan of J is run again when the optimum's cost rose
    #: above this ratio of the previous call's (0: whenever the cost is above the scan
    #: threshold of AdaptationConfig).
    rescan_cost_ratio: float = 2.0
    #: The real-time budget: cost evaluations (model runs with their sensitivities) per
    #: adaptation and direction, the scan's included; Newton goes on in the next call.
    max_evaluations_per_call: int = 10
    #: A step that lands sooner than this is not modified any more (the next one is): the
    #: foot cannot follow a late jump of the target.
    min_time_to_touchdown_s: float = 0.05
    #: Modes also run at every update on the same inputs, recorded for the report's
    #: comparison only (e.g. [projected] in a penalty run).
    compare_with: list[str] = field(default_factory=list)
    #: Early touch-down: a swing foot measuring more than this normal force after this
    #: share of its swing has landed; its foothold is no longer modified.
    touchdown_force_N: float = 100.0
    touchdown_detect_after_share: float = 0.5
    #: The prediction model's stabilizing torque T_s saturates at this share of what the
    #: feet can produce (the weight at the sole's edge). 1.0 measured best: the pitch
    #: predicted over the 1 s horizon from 5.2 s of the default push run is within
    #: 0.041 rad RMS of the simulated robot's (0.099 rad with 0.8).
    stabilizer_torque_share: float = 1.0


@dataclass
class RobustWalkingConfig:
    """Robust walking (paper 5, 6): observer, safe regions, trajectory adaptation.
    enabled: add these systems to the diagram (off: pure walking, as in walk.yaml)."""

    enabled: bool = False
    observer: ObserverSettings = field(default_factory=ObserverSettings)
    adaptation: AdaptationSettings = field(default_factory=AdaptationSettings)
    safe_regions: SafeRegionsConfig = field(default_factory=SafeRegionsConfig)


@dataclass
class VisualizationConfig:
    """meshcat: start Drake's Meshcat (localhost). publish_period_s: visualizer period."""

    meshcat: bool = True
    publish_period_s: float = 1.0 / 30.0


@dataclass
class Scenario:
    """Everything that defines a walking run. Fields left out of the YAML keep these
    defaults."""

    #: Simulated time (s); None = the walking pattern's end plus 1 s.
    simulation_time_s: float | None = None
    #: The plant: 1 ms discrete steps with a SAP-family contact solver, point contact
    #: (the model's soles are compliant contact points, lola.robot.model).
    plant: MultibodyPlantConfig = field(default_factory=lambda: MultibodyPlantConfig(
        time_step=0.001, discrete_contact_approximation="sap", contact_model=CONTACT_MODEL))
    #: Initial knee flexion of the standing pose (rad): LOLA walks with bent knees.
    initial_knee_bend_rad: float = 0.35
    imu: ImuConfig = field(default_factory=ImuConfig)
    foot_sensor_rate_hz: float = 1000.0
    encoder_rate_hz: float = 1000.0
    walk: WalkCommand = field(default_factory=WalkCommand)
    local_control: LocalControlConfig = field(default_factory=LocalControlConfig)
    push: PushConfig = field(default_factory=PushConfig)
    obstacles: list[BoxObstacle] = field(default_factory=list)
    robust: RobustWalkingConfig = field(default_factory=RobustWalkingConfig)
    fall: FallCriteria = field(default_factory=FallCriteria)
    visualization: VisualizationConfig = field(default_factory=VisualizationConfig)
    #: Monitor sampling period (s) for the report and plots.
    monitor_period_s: float = 0.005


class ScenarioError(ValueError):
    """A scenario that cannot be read, or whose values would break a run; the message
    names the source or the field."""


def load_scenario(path: str | Path | None = None, *, text: str | None = None,
                  defaults: Scenario | None = None) -> Scenario:
    """Load a Scenario from a YAML file, then apply ``text`` (YAML) on top of it.
    Raises ScenarioError for a missing file, malformed YAML, an unknown field or a value
    of the wrong type (:func:`validate_scenario` for the values)."""
    scenario = defaults if defaults is not None else Scenario()
    if path is not None:
        path = Path(path)
        if not path.exists():
            raise ScenarioError(f"scenario file not found: {path}")
        scenario = _load_typed(scenario, f"scenario file {path}", filename=str(path))
    if text:
        scenario = _load_typed(scenario, f"scenario text {text!r}", data=text)
    validate_scenario(scenario)
    return scenario


def _load_typed(defaults: Scenario, source: str, **where) -> Scenario:
    try:
        return yaml_load_typed(schema=Scenario, defaults=defaults, **where)
    except Exception as err:  # YAML syntax, unknown fields, wrong types: all the source's
        raise ScenarioError(f"{source}: {err}") from err


def validate_scenario(s: Scenario) -> None:
    """Raise ScenarioError for values that would break a run."""
    try:
        check_imu_config(s.imu)
    except ValueError as err:
        raise ScenarioError(f"imu: {err}") from None
    positive = [("foot_sensor_rate_hz", s.foot_sensor_rate_hz),
                ("encoder_rate_hz", s.encoder_rate_hz),
                ("local_control.rate_hz", s.local_control.rate_hz),
                ("monitor_period_s", s.monitor_period_s),
                ("visualization.publish_period_s", s.visualization.publish_period_s)]
    if s.simulation_time_s is not None:  # None: the walk's end plus 1 s
        positive.append(("simulation_time_s", s.simulation_time_s))
    for name, value in positive:
        if not (math.isfinite(value) and value > 0):
            raise ScenarioError(f"{name} must be positive and finite, got {value}")
    if s.plant.discrete_contact_approximation not in SAP_FAMILY:
        raise ScenarioError(
            "plant.discrete_contact_approximation must be one of "
            f"{SAP_FAMILY} (PD-controlled actuators need SAP), got "
            f"{s.plant.discrete_contact_approximation!r}")
    if not s.plant.time_step > 0:
        raise ScenarioError("plant.time_step must be > 0 (a discrete plant)")
    if s.plant.contact_model not in ("point", "hydroelastic_with_fallback"):
        raise ScenarioError(
            "plant.contact_model must be 'point' (the default) or "
            "'hydroelastic_with_fallback': the model's soles are point contacts, and strict "
            f"'hydroelastic' fails at the first contact; got {s.plant.contact_model!r}")
    w = s.walk
    if w.pattern not in ("in_place", "straight", "turn", "side"):
        raise ScenarioError(f"walk.pattern must be in_place, straight, turn or side, got "
                         f"{w.pattern!r}")
    if w.steps < 0:
        raise ScenarioError("walk.steps must be >= 0")
    if not (0.0 < w.double_support_ratio < 1.0):
        raise ScenarioError("walk.double_support_ratio must be in (0, 1)")
    if w.step_time_s <= 0.2:
        raise ScenarioError("walk.step_time_s must be > 0.2 s")
    for name, value in (("step_length_m", w.step_length_m), ("turn_deg", w.turn_deg),
                        ("side_step_m", w.side_step_m), ("com_height_m", w.com_height_m),
                        ("swing_pitch_deg", w.swing_pitch_deg)):
        if not math.isfinite(value):
            raise ScenarioError(f"walk.{name} must be finite")
    for o in s.obstacles:
        if len(o.center_m) != 3 or len(o.size_m) != 3 or min(o.size_m) <= 0:
            raise ScenarioError(
                f"obstacle {o.name!r}: center_m and size_m need 3 values, sizes > 0")
    from lola.stabilization.constrained import MODES

    if s.robust.adaptation.mode not in MODES:
        raise ScenarioError(f"robust.adaptation.mode must be one of {MODES}, got "
                            f"{s.robust.adaptation.mode!r}")
    if not s.robust.adaptation.rate_hz > 0 or not s.robust.observer.rate_hz > 0:
        raise ScenarioError("robust: rates must be > 0")


def walking_parameters(command: WalkCommand) -> WalkingParameters:
    """p_wp from the step source; its ValueError is raised with the walk's fields named."""
    try:
        return _walking_parameters(command)
    except ValueError as err:
        raise ValueError(f"walk (pattern {command.pattern!r}, steps {command.steps}): "
                         f"{err}") from err


def _walking_parameters(command: WalkCommand) -> WalkingParameters:
    common = dict(step_time_s=command.step_time_s,
                  double_support_ratio=command.double_support_ratio,
                  com_height_m=command.com_height_m,
                  swing_height_m=command.swing_height_m,
                  swing_pitch_rad=math.radians(command.swing_pitch_deg))
    if command.pattern == "in_place":
        return step_source.walk_in_place(command.steps, **common)
    if command.pattern == "straight":
        return step_source.walk_straight(command.steps, command.step_length_m, **common)
    if command.pattern == "turn":
        return step_source.turn(math.radians(command.turn_deg), command.steps, **common)
    return step_source.side_step(command.steps, command.side_step_m, command.side_direction,
                                 **common)


@dataclass
class WalkDiagram:
    """The built diagram and handles to its parts."""

    diagram: object
    plant: object
    scene_graph: object
    lola: object
    local_control: LocalControl
    ideal_motion: IdealMotionPlanner
    monitor: Monitor
    meshcat: Meshcat | None
    walking_parameters: WalkingParameters
    scenario: Scenario
    q0: np.ndarray
    stabilizer_log: object = None
    #: Robust walking systems (None unless scenario.robust.enabled).
    observer: object = None
    adaptation: object = None
    safe_regions: object = None
    environment: object = None
    #: The Simulator of the last run (set by lola.experiment.simulate).
    simulator: object = None


def build_walk_diagram(scenario: Scenario, *, meshcat: Meshcat | None = None) -> WalkDiagram:
    """Assemble LOLA's walking Diagram from a scenario. A value the systems reject (their
    ValueError, e.g. a swing height below zero) is raised as a ScenarioError with the
    system's message."""
    validate_scenario(scenario)
    try:
        return _build_walk_diagram(scenario, meshcat)
    except ScenarioError:
        raise
    except ValueError as err:
        raise ScenarioError(str(err)) from err


def _build_walk_diagram(scenario: Scenario, meshcat: Meshcat | None) -> WalkDiagram:
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(scenario.plant, builder)
    plant.set_name("plant")
    scene_graph.set_name("scene_graph")
    lola = add_lola(plant)
    add_ground(plant)
    obstacle_ids = {_add_box_obstacle(plant, o): o.name for o in scenario.obstacles}
    plant.Finalize()
    if plant.get_discrete_contact_approximation().name.lower().lstrip("k") not in SAP_FAMILY:
        raise RuntimeError("the plant must use a SAP-family discrete contact approximation")

    params = walking_parameters(scenario.walk)
    ideal = builder.AddNamedSystem("ideal_motion", IdealMotionPlanner(
        params, t0_s=0.0, standing_phase_s=scenario.walk.start_delay_s,
        shift_remaining=scenario.walk.remaining_steps_follow_modification))
    q0 = initial_configuration(plant, scenario, ideal.initial_plan.sample(0.0))
    plant.SetDefaultPositions(q0)
    imu = builder.AddNamedSystem("imu", ImuSensor(plant, scenario.imu))
    fts = builder.AddNamedSystem("foot_force_sensors", FootForceSensors(
        plant, rate_hz=scenario.foot_sensor_rate_hz))
    enc = builder.AddNamedSystem("joint_encoders", JointEncoders(
        plant, rate_hz=scenario.encoder_rate_hz))
    # The monitor before local control: systems publish in the order they were added, and
    # the monitor's record (Python) then runs before local control's worker cycle starts
    # (LocalControlConfig.parallel), not beside it competing for Python's lock.
    monitor = builder.AddNamedSystem("monitor", Monitor(
        plant, period_s=scenario.monitor_period_s, fall=scenario.fall,
        control_period_s=1.0 / scenario.local_control.rate_hz))
    local = builder.AddNamedSystem("local_control", LocalControl(
        scenario.local_control, ideal.initial_plan, q0))
    push = Push(plant, BASE_BODY, scenario.push)  # validates the push even when it is off

    builder.Connect(plant.get_state_output_port(), imu.GetInputPort("plant_state"))
    connect_foot_sensors(builder, plant, fts)
    builder.Connect(plant.get_state_output_port(), enc.get_input_port(0))
    builder.Connect(ideal.GetOutputPort("ideal_motion"), local.GetInputPort("motion"))
    builder.Connect(imu.GetOutputPort("orientation_wxyz"),
                    local.GetInputPort("imu_orientation_wxyz"))
    builder.Connect(imu.GetOutputPort("angular_velocity_I_rad_per_s"),
                    local.GetInputPort("imu_angular_velocity"))
    for side in ("right", "left"):
        builder.Connect(fts.GetOutputPort(f"{side}_wrench"), local.GetInputPort(f"{side}_wrench"))
        builder.Connect(fts.GetOutputPort(f"{side}_wrench"),
                        monitor.GetInputPort(f"{side}_wrench"))
    builder.Connect(enc.GetOutputPort("position_rad"), local.GetInputPort("joint_position"))
    desired_port = plant.get_desired_state_input_port(lola)
    builder.Connect(local.GetOutputPort("desired_state"), desired_port)
    builder.Connect(local.GetOutputPort("desired_state"), monitor.GetInputPort("desired_state"))
    if scenario.push.impulse_Ns != 0.0:  # no push: the plant's step calls no Python for it
        builder.AddNamedSystem("push", push)
        builder.Connect(push.get_output_port(0), plant.get_applied_spatial_force_input_port())
    builder.Connect(plant.get_state_output_port(), monitor.GetInputPort("plant_state"))
    builder.Connect(ideal.GetOutputPort("ideal_motion"), monitor.GetInputPort("ideal_motion"))

    if meshcat is not None:
        params_v = MeshcatVisualizerParams()
        params_v.role = Role.kIllustration
        params_v.publish_period = scenario.visualization.publish_period_s
        MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat, params_v)
        from lola.visualization.walking_overlay import WalkingOverlay
        overlay = builder.AddNamedSystem("walking_overlay", WalkingOverlay(
            meshcat, plant, params, period_s=scenario.visualization.publish_period_s))
        builder.Connect(ideal.GetOutputPort("ideal_motion"), overlay.GetInputPort("ideal_motion"))
        builder.Connect(plant.get_state_output_port(), overlay.GetInputPort("plant_state"))
        for side in ("right", "left"):
            builder.Connect(fts.GetOutputPort(f"{side}_wrench"),
                            overlay.GetInputPort(f"{side}_wrench"))
        builder.Connect(plant.get_body_poses_output_port(), overlay.GetInputPort("body_poses"))

    from pydrake.systems.primitives import LogVectorOutput
    stabilizer_log = LogVectorOutput(local.GetOutputPort("stabilizer_state"), builder,
                                     publish_period=scenario.monitor_period_s)
    stabilizer_log.set_name("stabilizer_log")
    robust = None
    if scenario.robust.enabled:
        robust = _add_robust_walking(builder, scenario, ideal, imu, fts, local, monitor, q0)
        if meshcat is not None:
            from lola.visualization.push_overlay import PushRecoveryOverlay
            # The robot's SSV collision model (proximity geometry), as in paper Fig. 16.
            proximity = MeshcatVisualizerParams()
            proximity.role = Role.kProximity
            proximity.prefix = "ssv_model"
            proximity.publish_period = scenario.visualization.publish_period_s
            MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat, proximity)
            overlay2 = builder.AddNamedSystem("push_recovery_overlay", PushRecoveryOverlay(
                meshcat, scenario.push, period_s=scenario.visualization.publish_period_s,
                base_body_index=int(plant.GetBodyByName(BASE_BODY).index())))
            _, adaptation_sys, regions_sys, _ = robust
            builder.Connect(regions_sys.GetOutputPort("safe_regions"),
                            overlay2.GetInputPort("safe_regions"))
            builder.Connect(adaptation_sys.GetOutputPort("footstep_modification"),
                            overlay2.GetInputPort("footstep_modification"))
            builder.Connect(plant.get_body_poses_output_port(),
                            overlay2.GetInputPort("body_poses"))

    diagram = builder.Build()
    diagram.set_name("lola_walk")
    if not _is_connected(diagram, plant, desired_port):
        raise RuntimeError("the plant's desired-state input port is not connected")
    check_obstacles_clear_of_robot(diagram, plant, q0, obstacle_ids)
    walk = WalkDiagram(diagram, plant, scene_graph, lola, local, ideal, monitor, meshcat,
                       params, scenario, q0, stabilizer_log)
    if robust is not None:
        walk.observer, walk.adaptation, walk.safe_regions, walk.environment = robust
    return walk


def _add_robust_walking(builder, scenario: Scenario, ideal, imu, fts, local, monitor, q0):
    """Known environment, safe regions, state observer and trajectory adaptation (paper
    Fig. 2 and 13), connected to the ideal motion and the local control."""
    from lola.stabilization.adaptation import AdaptationConfig
    from lola.stabilization.observer import ObserverConfig
    from lola.stabilization.prediction.config import PredictionModelConfig
    from lola.systems.stabilization import (
        StateObserverSystem, TrajectoryAdaptationConfig, TrajectoryAdaptationSystem)

    r = scenario.robust
    cfc = scenario.local_control.contact_force_control
    # The prediction model's stabilizing torque T_s models the contact force control.
    kp = cfc.inclination_kp_Nm_per_rad if cfc.enabled else 0.0
    kd = cfc.inclination_kd_Nms_per_rad if cfc.enabled else 0.0
    # Its saturation is what the feet can produce: the weight at the edge of the sole (the
    # CoP can move half a foot length forward and half a foot width sideways), a share of it.
    from lola.robot.parameters import FOOT_LENGTH_M, FOOT_WIDTH_M, SEGMENT_MASSES_KG
    weight_N = 9.81 * sum(SEGMENT_MASSES_KG.values())
    share = r.adaptation.stabilizer_torque_share
    t_max = (share * weight_N * 0.5 * FOOT_LENGTH_M, share * weight_N * 0.5 * FOOT_WIDTH_M)
    # The controller's landing compensation (roll, pitch weights) acts on (φ_y, φ_x).
    lc = cfc.landing_compensation_axes
    landing = (float(lc[1]), float(lc[0])) if (cfc.enabled and cfc.landing_compensation) \
        else (0.0, 0.0)
    model = PredictionModelConfig(
        landing_compensation=landing,
        landing_leak_time_constant_s=cfc.leak_time_constant_s,
        landing_max_rotation_rad=cfc.max_landing_rotation_rad,
        stabilizer_kp_Nm_per_rad=(kp, kp), stabilizer_kd_Nms_per_rad=(kd, kd),
        stabilizer_max_torque_Nm=(min(t_max[0], cfc.max_moment_Nm),
                                  min(t_max[1], cfc.max_moment_Nm)))
    env = environment_from_boxes(scenario.obstacles)
    known = builder.AddNamedSystem("known_environment", KnownEnvironment(env))
    regions = builder.AddNamedSystem("safe_regions", SafeRegionsSystem(
        r.safe_regions, ideal.initial_plan, env))
    observer = builder.AddNamedSystem("state_observer", StateObserverSystem(
        ObserverConfig(dt_s=1.0 / r.observer.rate_hz, model=model,
                       inclination_noise_std_rad=r.observer.inclination_noise_std_rad,
                       rate_noise_std_rad_per_s=r.observer.rate_noise_std_rad_per_s),
        ideal.initial_plan, R_BI=local.ik.imu_rotation_in_body()))
    a = r.adaptation
    w = (a.step_weight_per_m2, a.step_weight_per_m2)
    adaptation = builder.AddNamedSystem("trajectory_adaptation", TrajectoryAdaptationSystem(
        TrajectoryAdaptationConfig(mode=a.mode, rate_hz=a.rate_hz,
                                   compare_with=tuple(a.compare_with),
                                   touchdown_force_N=a.touchdown_force_N,
                                   touchdown_detect_after_share=a.touchdown_detect_after_share),
        AdaptationConfig(horizon_s=a.horizon_s, model=model, step_weights_per_m2=w,
                         q_weights=(tuple(a.q_weights), tuple(a.q_weights)),
                         terminal_weights=(tuple(a.terminal_weights),
                                           tuple(a.terminal_weights)),
                         penalty_weight_per_m2=a.penalty_weight_per_m2,
                         rescan_cost_ratio=a.rescan_cost_ratio,
                         max_evaluations=a.max_evaluations_per_call,
                         min_time_to_touchdown_s=a.min_time_to_touchdown_s,
                         delta_L_limits_m=(tuple(a.delta_L_x_limits_m),
                                           tuple(a.delta_L_y_limits_m)),
                         dead_band_m=tuple(a.delta_L_dead_band_m)),
        ideal.initial_plan, regions.compute(ideal.initial_plan, env)))
    builder.Connect(known.GetOutputPort("environment"), regions.GetInputPort("environment"))
    builder.Connect(ideal.GetOutputPort("ideal_motion"), regions.GetInputPort("ideal_motion"))
    builder.Connect(ideal.GetOutputPort("ideal_motion"), observer.GetInputPort("ideal_motion"))
    builder.Connect(imu.GetOutputPort("orientation_wxyz"),
                    observer.GetInputPort("imu_orientation_wxyz"))
    builder.Connect(imu.GetOutputPort("angular_velocity_I_rad_per_s"),
                    observer.GetInputPort("imu_angular_velocity"))
    builder.Connect(ideal.GetOutputPort("ideal_motion"), adaptation.GetInputPort("ideal_motion"))
    builder.Connect(observer.GetOutputPort("estimate"), adaptation.GetInputPort("estimate"))
    for side in ("right", "left"):
        builder.Connect(fts.GetOutputPort(f"{side}_wrench"),
                        adaptation.GetInputPort(f"{side}_wrench"))
    builder.Connect(regions.GetOutputPort("safe_regions"),
                    adaptation.GetInputPort("safe_regions"))
    mod = adaptation.GetOutputPort("footstep_modification")
    for sink in (local, ideal, observer, monitor):
        builder.Connect(mod, sink.GetInputPort("footstep_modification"))
    from pydrake.systems.primitives import LogVectorOutput
    log = LogVectorOutput(observer.GetOutputPort("estimate"), builder,
                          publish_period=scenario.monitor_period_s)
    log.set_name("observer_log")
    observer.log = log
    return observer, adaptation, regions, env


def initial_configuration(plant, scenario: Scenario, target) -> np.ndarray:
    """The robot's initial configuration: the IK's solution of the pattern's first
    task-space target (so the plan and the robot agree at t = 0), started from the
    standing pose with bent knees."""
    from lola.control.inverse_kinematics import VelocityIK, settle

    q_stand = standing_configuration(plant, knee_bend_rad=scenario.initial_knee_bend_rad)
    ik = VelocityIK(scenario.local_control.ik)
    ik.reset(q_stand)
    error = settle(ik, target, iterations=400, dt_s=0.005)
    if error > 1e-3:
        raise ScenarioError(
            f"the walk's initial pose (CoM height {scenario.walk.com_height_m} m, knee bend "
            f"{scenario.initial_knee_bend_rad} rad) is not reachable: task error {error:.4f}")
    return ik.q_d.copy()


def _is_connected(diagram, plant, port) -> bool:
    key = (plant, port.get_index())
    for (sys_in, idx_in) in diagram.connection_map().keys():
        if sys_in is plant and idx_in == port.get_index():
            return True
    return False


def check_obstacles_clear_of_robot(diagram, plant, q0: np.ndarray, obstacle_ids: dict,
                                   depth_m: float = 1e-3) -> None:
    """Raise ScenarioError when an obstacle's collision geometry penetrates the robot's (its
    SSVs or soles) by more than depth_m at the initial configuration q0: the simulation
    would start with the robot inside it. obstacle_ids: {GeometryId: obstacle name}."""
    if not obstacle_ids:
        return
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    plant.SetPositions(plant_context, q0)
    query = plant.get_geometry_query_input_port().Eval(plant_context)
    inspector = query.inspector()
    for pair in query.ComputePointPairPenetration():
        for mine, other in ((pair.id_A, pair.id_B), (pair.id_B, pair.id_A)):
            if mine in obstacle_ids and other not in obstacle_ids and pair.depth > depth_m:
                body = plant.GetBodyFromFrameId(inspector.GetFrameId(other))
                raise ScenarioError(
                    f"obstacle {obstacle_ids[mine]!r} overlaps the robot's {body.name()} "
                    "where the robot starts: move it")


def _add_box_obstacle(plant, o: BoxObstacle):
    """A rigid box welded to the world (scenery), with the model's rigid contact properties.
    Returns its collision geometry's id."""
    from pydrake.geometry import Box

    from lola.robot.model import rigid_contact_properties

    X = RigidTransform(RotationMatrix.MakeZRotation(math.radians(o.yaw_deg)), o.center_m)
    box = Box(*o.size_m)
    body = plant.world_body()
    geometry_id = plant.RegisterCollisionGeometry(body, X, box, o.name,
                                                  rigid_contact_properties(0.8))
    plant.RegisterVisualGeometry(body, X, box, o.name, [0.85, 0.45, 0.2, 1.0])
    return geometry_id
