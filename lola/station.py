"""The LOLA station: the simulated robot in its world, with the ports a real LOLA's bus
offers (the manipulation station / hardware_sim pattern).

``make_lola_station(scenario)`` builds a Diagram named ``lola_station`` holding the
MultibodyPlant (LOLA, the ground and the scenario's box obstacles, platforms and cylinders;
a box that moves is a servoed body of its own, ``lola.systems.moving_obstacles``),
the SceneGraph, the sensors (IMU, foot force/torque sensors, joint encoders; with
``perception.source: vision`` the head's depth camera, rendered by RenderEngineVtk) and,
when the scenario has one, the push on the upper body. Its exported ports:

========================================  =====  ==========================================
port                                       size   what
========================================  =====  ==========================================
input ``desired_state``                    48     joint position then velocity commands of
                                                  the joint controllers (JOINT_NAMES order)
input ``applied_spatial_force``            list   external forces on bodies; only when the
                                                  scenario has no push (else the station's
                                                  push drives the plant's port)
output ``imu_orientation_wxyz``            4      IMU orientation in W (quaternion)
output ``imu_angular_velocity_rad_per_s``  3      IMU rate, IMU frame
output ``imu_rpy_rad``                     3      IMU orientation as roll, pitch, yaw
output ``right_foot_wrench``,              6      [tau, f] of the ground on the foot, in the
``left_foot_wrench``                              sole frame (N m, N)
output ``joint_position_rad``,             24     joint encoders (JOINT_NAMES order)
``joint_velocity_rad_per_s``
output ``depth_image_m``,                  -, 1   vision only: the head camera's last depth
``image_time_s``                                  frame [m] and its capture time [s]
output ``color_image``                     -      vision only: the RgbdSensor's RGBA image
output ``plant_state``                     nq+nv  the true state: for evaluation only
output ``body_poses``, ``query_object``    -      for visualization and evaluation only
========================================  =====  ==========================================

A controller connects only to the sensor outputs and ``desired_state``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math

from pydrake.geometry import Box, Cylinder, GeometryId, SceneGraph
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlant
from pydrake.multibody.tree import ModelInstanceIndex, QuaternionFloatingJoint
from pydrake.systems.framework import Diagram, DiagramBuilder

from lola.robot.model import add_ground, add_lola, rigid_contact_properties
from lola.robot.parameters import BASE_BODY
from lola.scenario import SAP_FAMILY, Scenario
from lola.systems.depth_camera import HeadDepthCamera, add_renderer
from lola.systems.moving_obstacles import MovingObstacleTargets, add_moving_box
from lola.systems.push import Push
from lola.systems.sensors import (
    FootForceSensors, ImuSensor, JointEncoders, connect_foot_sensors)
from lola.world.environment import BoxObstacle, CylinderObstacle, PlatformConfig

#: The station's sensor outputs: what a controller may read.
SENSOR_PORTS = ("imu_orientation_wxyz", "imu_angular_velocity_rad_per_s", "imu_rpy_rad",
                "right_foot_wrench", "left_foot_wrench", "joint_position_rad",
                "joint_velocity_rad_per_s")
#: The head camera's outputs (``perception.source: vision``).
CAMERA_PORTS = ("depth_image_m", "image_time_s")

#: Colour (RGBA) of the platforms: grey-blue, apart from the obstacles' orange.
PLATFORM_RGBA = [0.5, 0.58, 0.7, 1.0]
#: Colour (RGBA) of the box and cylinder obstacles.
OBSTACLE_RGBA = [0.85, 0.45, 0.2, 1.0]


@dataclass(frozen=True)
class LolaStation:
    """The built station and handles to its parts."""

    diagram: Diagram
    plant: MultibodyPlant
    scene_graph: SceneGraph
    #: LOLA's model instance in the plant.
    lola: ModelInstanceIndex
    imu: ImuSensor
    foot_force_sensors: FootForceSensors
    joint_encoders: JointEncoders
    #: The pushes (``push`` and ``pushes``; None when every impulse is 0).
    push: Push | None
    #: {GeometryId: obstacle name} of the box and cylinder obstacles' collision geometries.
    obstacle_geometry_ids: dict[GeometryId, str]
    #: {GeometryId: platform name} of the platforms' collision geometries (apart from the
    #: obstacles: a foot on a platform's top is contact, not a collision).
    platform_geometry_ids: dict[GeometryId, str] = field(default_factory=dict)
    #: The head's depth camera (``perception.source: vision``), else None.
    camera: HeadDepthCamera | None = None


def make_lola_station(scenario: Scenario) -> LolaStation:
    """The station of ``scenario`` (its ``plant``, ``imu``, ``foot_sensor_rate_hz``,
    ``encoder_rate_hz``, ``push``, ``obstacles``, ``platforms`` and ``cylinders``; their
    geometries are registered in this order, after the ground). The systems' ValueError
    for a rejected value propagates."""
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(scenario.plant, builder)
    plant.set_name("plant")
    scene_graph.set_name("scene_graph")
    lola = add_lola(plant)
    add_ground(plant)
    obstacle_ids = {}
    moving = {}  # name -> (BoxObstacle, model instance)
    if any(o.moves for o in scenario.obstacles):
        # LOLA's floating joint made explicit before the moving boxes' joints: the plant
        # then numbers LOLA's 31 positions and 30 velocities first, as the controller's
        # and the monitor's models expect (an implicit one would come after the boxes')
        base = plant.GetBodyByName(BASE_BODY)
        plant.AddJoint(QuaternionFloatingJoint(BASE_BODY, plant.world_frame(),
                                               base.body_frame()))
    for o in scenario.obstacles:
        if o.moves:
            instance, g = add_moving_box(plant, o, rigid_contact_properties(0.8), OBSTACLE_RGBA)
            moving[o.name] = (o, instance)
        else:
            g = add_box_obstacle(plant, o)
        obstacle_ids[g] = o.name
    platform_ids = {add_platform(plant, p): p.name for p in scenario.platforms}
    obstacle_ids.update((add_cylinder_obstacle(plant, c), c.name) for c in scenario.cylinders)
    plant.Finalize()
    if plant.get_discrete_contact_approximation().name.lower().lstrip("k") not in SAP_FAMILY:
        raise RuntimeError("the plant must use a SAP-family discrete contact approximation")

    imu = builder.AddNamedSystem("imu", ImuSensor(plant, scenario.imu))
    fts = builder.AddNamedSystem("foot_force_sensors", FootForceSensors(
        plant, rate_hz=scenario.foot_sensor_rate_hz))
    enc = builder.AddNamedSystem("joint_encoders", JointEncoders(
        plant, rate_hz=scenario.encoder_rate_hz))
    builder.Connect(plant.get_state_output_port(), imu.GetInputPort("plant_state"))
    connect_foot_sensors(builder, plant, fts)
    builder.Connect(plant.get_state_output_port(), enc.GetInputPort("plant_state"))
    camera = None
    if scenario.perception.source == "vision":
        add_renderer(scene_graph)
        camera = builder.AddNamedSystem("head_camera", HeadDepthCamera(
            plant, scenario.perception.camera))
        builder.Connect(scene_graph.get_query_output_port(),
                        camera.GetInputPort("query_object"))
        builder.ExportOutput(camera.GetOutputPort("depth_image_m"), "depth_image_m")
        builder.ExportOutput(camera.GetOutputPort("image_time_s"), "image_time_s")
        builder.ExportOutput(camera.GetOutputPort("color_image"), "color_image")

    if moving:
        targets = builder.AddNamedSystem("moving_obstacles", MovingObstacleTargets(
            [o for o, _ in moving.values()]))
        for name, (_, instance) in moving.items():
            builder.Connect(targets.GetOutputPort(f"desired_state_{name}"),
                            plant.get_desired_state_input_port(instance))
    pushes = [scenario.push] + list(scenario.pushes)
    push = Push(plant, BASE_BODY, pushes)  # validates the pushes even when they are off
    builder.ExportInput(plant.get_desired_state_input_port(lola), "desired_state")
    if any(p.impulse_Ns != 0.0 for p in pushes):  # none: the plant's step calls no Python
        builder.AddNamedSystem("push", push)
        builder.Connect(push.GetOutputPort("applied_spatial_force"),
                        plant.get_applied_spatial_force_input_port())
    else:
        push = None
        builder.ExportInput(plant.get_applied_spatial_force_input_port(),
                            "applied_spatial_force")
    builder.ExportOutput(imu.GetOutputPort("orientation_wxyz"), "imu_orientation_wxyz")
    builder.ExportOutput(imu.GetOutputPort("angular_velocity_I_rad_per_s"),
                         "imu_angular_velocity_rad_per_s")
    builder.ExportOutput(imu.GetOutputPort("rpy_rad"), "imu_rpy_rad")
    for side in ("right", "left"):
        builder.ExportOutput(fts.GetOutputPort(f"{side}_wrench"), f"{side}_foot_wrench")
    builder.ExportOutput(enc.GetOutputPort("position_rad"), "joint_position_rad")
    builder.ExportOutput(enc.GetOutputPort("velocity_rad_per_s"), "joint_velocity_rad_per_s")
    builder.ExportOutput(plant.get_state_output_port(), "plant_state")
    builder.ExportOutput(plant.get_body_poses_output_port(), "body_poses")
    builder.ExportOutput(scene_graph.get_query_output_port(), "query_object")
    diagram = builder.Build()
    diagram.set_name("lola_station")
    return LolaStation(diagram, plant, scene_graph, lola, imu, fts, enc, push, obstacle_ids,
                       platform_ids, camera)


def add_box_obstacle(plant: MultibodyPlant, o: BoxObstacle) -> GeometryId:
    """A rigid box welded to the world (scenery),
    with the model's rigid contact properties. Returns its collision geometry's id."""
    return _weld_scenery(plant, _box_pose(o), Box(*o.size_m), o.name, OBSTACLE_RGBA)


def add_platform(plant: MultibodyPlant, p: PlatformConfig) -> GeometryId:
    """A platform: a rigid box welded to the world like :func:`add_box_obstacle`, in
    PLATFORM_RGBA. Returns its collision geometry's id."""
    return _weld_scenery(plant, _box_pose(p), Box(*p.size_m), p.name, PLATFORM_RGBA)


def add_cylinder_obstacle(plant: MultibodyPlant, c: CylinderObstacle) -> GeometryId:
    """A rigid vertical cylinder welded to the world like :func:`add_box_obstacle`.
    Returns its collision geometry's id."""
    return _weld_scenery(plant, RigidTransform(c.center_m), Cylinder(c.radius_m, c.height_m),
                         c.name, OBSTACLE_RGBA)


def _box_pose(b: BoxObstacle | PlatformConfig) -> RigidTransform:
    """X_WB of a box on the ground: its centre, turned by its yaw about W's z axis."""
    return RigidTransform(RotationMatrix.MakeZRotation(math.radians(b.yaw_deg)), b.center_m)


def _weld_scenery(plant: MultibodyPlant, X_WG: RigidTransform, shape, name: str,
                  rgba: list[float]) -> GeometryId:
    """Collision geometry (the model's rigid contact properties, friction 0.8) and then
    visual geometry of ``shape`` at X_WG on the world body; the collision geometry's id."""
    body = plant.world_body()
    geometry_id = plant.RegisterCollisionGeometry(body, X_WG, shape, name,
                                                  rigid_contact_properties(0.8))
    plant.RegisterVisualGeometry(body, X_WG, shape, name, rgba)
    return geometry_id
