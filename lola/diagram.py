"""LOLA's walking Diagram (paper Fig. 2): the station, the walking controller, the
monitor and the visualization, wired in the style of Drake's ``hardware_sim``.

``build_walk_diagram(scenario, meshcat=...)`` returns a :class:`WalkDiagram`: the Diagram
``lola_walk`` and typed handles to its parts. The controller is connected to the
station's sensor outputs only (:data:`lola.controller.SENSOR_INPUTS`) and drives the
station's ``desired_state``; the monitor and the visualization read the station's true
state, for evaluation only. Exported ports: ``applied_spatial_force`` (input; only when
the scenario has no push) and the station's ``plant_state`` and ``body_poses``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.geometry import GeometryId, Meshcat, MeshcatVisualizer, MeshcatVisualizerParams, Role
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import ModelInstanceIndex
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput, VectorLogSink

from lola.controller import (
    CAMERA_INPUTS, SENSOR_INPUTS, WalkingController, make_walking_controller)
from lola.planning.types import WalkingParameters
from lola.robot.model import standing_configuration
from lola.robot.parameters import BASE_BODY
from lola.scenario import Scenario, ScenarioError, scenario_field, validate_scenario
from lola.station import LolaStation, make_lola_station
from lola.systems.monitor import Monitor


@dataclass
class WalkDiagram:
    """The built diagram and handles to its parts."""

    diagram: Diagram
    station: LolaStation
    controller: WalkingController
    monitor: Monitor
    meshcat: Meshcat | None
    scenario: Scenario
    #: The contact force control's state (6), sampled at the monitor period.
    stabilizer_log: VectorLogSink
    #: The observer's estimate (10), sampled at the monitor period (robust only).
    observer_log: VectorLogSink | None = None
    #: The Simulator of the last run (set by :func:`lola.experiment.start_simulator`).
    simulator: Simulator | None = None

    @property
    def plant(self) -> MultibodyPlant:
        return self.station.plant

    @property
    def scene_graph(self):
        return self.station.scene_graph

    @property
    def lola(self) -> ModelInstanceIndex:
        return self.station.lola

    @property
    def q0(self) -> np.ndarray:
        return self.controller.q0

    @property
    def walking_parameters(self) -> WalkingParameters:
        return self.controller.walking_parameters

    @property
    def ideal_motion(self):
        return self.controller.ideal_motion

    @property
    def local_control(self):
        return self.controller.local_control

    @property
    def observer(self):
        return self.controller.observer

    @property
    def adaptation(self):
        return self.controller.adaptation

    @property
    def safe_regions(self):
        return self.controller.safe_regions

    @property
    def environment(self):
        return self.controller.environment

    def _context_of(self, system):
        if self.simulator is None:
            raise RuntimeError("no simulation has run (lola.experiment.start_simulator)")
        return system.GetMyContextFromRoot(self.simulator.get_context())

    def adaptation_records(self):
        """The trajectory adaptation's records in the last run (None without robust
        walking): :class:`lola.systems.stabilization.AdaptationRecords`, as lists."""
        if self.adaptation is None:
            return None
        return self.adaptation.records(self._context_of(self.adaptation))

    def safe_regions_history(self) -> dict:
        """Every SafeRegions computed in the last run, by global step index ({} without
        robust walking)."""
        if self.safe_regions is None:
            return {}
        return self.safe_regions.history(self._context_of(self.safe_regions))


def build_walk_diagram(scenario: Scenario, *, meshcat: Meshcat | None = None) -> WalkDiagram:
    """Assemble LOLA's walking Diagram from a scenario. A value a system rejects (its
    ValueError, e.g. a swing height below zero) is raised as a ScenarioError naming the
    field."""
    validate_scenario(scenario)
    builder = DiagramBuilder()
    with scenario_field("station"):
        station = make_lola_station(scenario)
    builder.AddSystem(station.diagram)
    q_standing = station.plant.GetPositionsFromArray(station.lola, standing_configuration(
        station.plant, knee_bend_rad=scenario.initial_knee_bend_rad))
    controller = make_walking_controller(scenario, q_standing)
    station.plant.SetDefaultPositions(station.lola, controller.q0)
    # The monitor before the controller: systems publish in the order they were added, and
    # the monitor's record (Python) then runs before local control's worker cycle starts
    # (LocalControlConfig.parallel), not beside it competing for Python's lock.
    monitor = builder.AddNamedSystem("monitor", Monitor(
        station.plant, period_s=scenario.monitor_period_s, fall=scenario.fall,
        control_period_s=1.0 / scenario.local_control.rate_hz))
    builder.AddSystem(controller.diagram)
    _connect(builder, station, controller, monitor)
    if meshcat is not None:
        _add_visualization(builder, scenario, station, controller, meshcat)
    stabilizer_log = LogVectorOutput(controller.diagram.GetOutputPort("stabilizer_state"),
                                     builder, publish_period=scenario.monitor_period_s)
    stabilizer_log.set_name("stabilizer_log")
    observer_log = None
    if controller.observer is not None:
        observer_log = LogVectorOutput(controller.diagram.GetOutputPort("state_estimate"),
                                       builder, publish_period=scenario.monitor_period_s)
        observer_log.set_name("observer_log")
    if station.push is None:
        builder.ExportInput(station.diagram.GetInputPort("applied_spatial_force"),
                            "applied_spatial_force")
    for name in ("plant_state", "body_poses"):
        builder.ExportOutput(station.diagram.GetOutputPort(name), name)
    diagram = builder.Build()
    diagram.set_name("lola_walk")
    check_obstacles_clear_of_robot(
        diagram, station.plant, controller.q0,
        {**station.obstacle_geometry_ids, **station.platform_geometry_ids})
    return WalkDiagram(diagram, station, controller, monitor, meshcat, scenario,
                       stabilizer_log, observer_log)


def _connect(builder: DiagramBuilder, station: LolaStation, controller: WalkingController,
             monitor: Monitor) -> None:
    """The controller to the station's sensors and desired state; the monitor to both."""
    s, c = station.diagram, controller.diagram
    for name in SENSOR_INPUTS + (CAMERA_INPUTS if controller.vision is not None else ()):
        builder.Connect(s.GetOutputPort(name), c.GetInputPort(name))
    builder.Connect(c.GetOutputPort("desired_state"), s.GetInputPort("desired_state"))
    builder.Connect(s.GetOutputPort("plant_state"), monitor.GetInputPort("plant_state"))
    for side in ("right", "left"):
        builder.Connect(s.GetOutputPort(f"{side}_foot_wrench"),
                        monitor.GetInputPort(f"{side}_wrench"))
    builder.Connect(c.GetOutputPort("desired_state"), monitor.GetInputPort("desired_state"))
    builder.Connect(c.GetOutputPort("ideal_motion"), monitor.GetInputPort("ideal_motion"))
    if controller.adaptation is not None:
        builder.Connect(c.GetOutputPort("footstep_modification"),
                        monitor.GetInputPort("footstep_modification"))


def _add_visualization(builder: DiagramBuilder, scenario: Scenario, station: LolaStation,
                       controller: WalkingController, meshcat: Meshcat) -> None:
    """Meshcat: the robot and the scene (illustration), the walking overlay, with vision the
    environment model it saw and, for robust walking, the SSV collision model (proximity, paper Fig. 16) and the push
    recovery overlay (safe regions, modifications, the push)."""
    from lola.visualization.push_overlay import PushRecoveryOverlay
    from lola.visualization.walking_overlay import WalkingOverlay

    s, c = station.diagram, controller.diagram
    vis = scenario.visualization
    period_s = vis.publish_period
    if vis.publish_illustration:
        params = MeshcatVisualizerParams()
        params.role = Role.kIllustration
        params.publish_period = period_s
        MeshcatVisualizer.AddToBuilder(builder, s.GetOutputPort("query_object"), meshcat,
                                       params)
    overlay = builder.AddNamedSystem("walking_overlay", WalkingOverlay(
        meshcat, station.plant, controller.walking_parameters, period_s=period_s))
    builder.Connect(c.GetOutputPort("ideal_motion"), overlay.GetInputPort("ideal_motion"))
    builder.Connect(s.GetOutputPort("plant_state"), overlay.GetInputPort("plant_state"))
    for side in ("right", "left"):
        builder.Connect(s.GetOutputPort(f"{side}_foot_wrench"),
                        overlay.GetInputPort(f"{side}_wrench"))
    builder.Connect(s.GetOutputPort("body_poses"), overlay.GetInputPort("body_poses"))
    if controller.vision is not None:
        from lola.visualization.vision_overlay import VisionOverlay

        seen = builder.AddNamedSystem("vision_overlay", VisionOverlay(meshcat))
        builder.Connect(c.GetOutputPort("environment"), seen.GetInputPort("environment"))
    if controller.adaptation is None:
        return
    if vis.publish_proximity:
        proximity = MeshcatVisualizerParams()
        proximity.role = Role.kProximity
        proximity.prefix = "ssv_model"
        proximity.publish_period = period_s
        MeshcatVisualizer.AddToBuilder(builder, s.GetOutputPort("query_object"), meshcat,
                                       proximity)
    push = builder.AddNamedSystem("push_recovery_overlay", PushRecoveryOverlay(
        meshcat, [scenario.push] + list(scenario.pushes), period_s=period_s,
        base_body_index=int(station.plant.GetBodyByName(BASE_BODY).index())))
    builder.Connect(c.GetOutputPort("safe_regions"), push.GetInputPort("safe_regions"))
    builder.Connect(c.GetOutputPort("footstep_modification"),
                    push.GetInputPort("footstep_modification"))
    builder.Connect(s.GetOutputPort("body_poses"), push.GetInputPort("body_poses"))


def check_obstacles_clear_of_robot(diagram: Diagram, plant: MultibodyPlant, q0: np.ndarray,
                                   obstacle_ids: dict[GeometryId, str],
                                   depth_m: float = 1e-3) -> None:
    """Raise ScenarioError when an obstacle's collision geometry penetrates the robot's (its
    SSVs or soles) by more than depth_m at the initial configuration q0: the simulation
    would start with the robot inside it. obstacle_ids: {GeometryId: obstacle name} of the
    scenery (box and cylinder obstacles and platforms); their overlaps with each other are
    not checked."""
    if not obstacle_ids:
        return
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    plant.SetPositions(plant_context, plant.GetBodyByName(BASE_BODY).model_instance(), q0)
    query = plant.get_geometry_query_input_port().Eval(plant_context)
    inspector = query.inspector()
    for pair in query.ComputePointPairPenetration():
        for mine, other in ((pair.id_A, pair.id_B), (pair.id_B, pair.id_A)):
            if mine in obstacle_ids and other not in obstacle_ids and pair.depth > depth_m:
                body = plant.GetBodyFromFrameId(inspector.GetFrameId(other))
                raise ScenarioError(
                    f"obstacle {obstacle_ids[mine]!r} overlaps the robot's {body.name()} "
                    "where the robot starts: move it")
