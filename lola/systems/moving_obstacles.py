"""The plant's moving obstacles (scenario ``obstacles[i].moves``): a box on two prismatic
joints (x, then y in W) whose servos follow the scenario's path
(:func:`lola.world.obstacle_motion.center_at`).

:func:`add_moving_box` adds the box as its own model instance (a light carriage on the x
joint, the box on the y joint; both joints PD-servoed by the plant's SAP actuators, so the
robot that runs into it meets a stiff, massive body, not a wall that cannot yield).
:class:`MovingObstacleTargets` outputs each instance's desired state.
"""

import numpy as np
from pydrake.geometry import Box
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import (
    ModelInstanceIndex, PdControllerGains, PrismaticJoint, SpatialInertia, UnitInertia)

from lola.systems.leaf_system import LolaLeafSystem
from lola.world.obstacle_motion import center_at

#: The box's mass [kg] and its carriage's.
BOX_MASS_KG = 30.0
CARRIAGE_MASS_KG = 1.0
#: The servos' stiffness [N/m] and damping [N s/m] (about 16 Hz, near critical damping for
#: the box's mass; SAP's implicit PD keeps them stable at the plant's step): the box lags
#: its path by less than 3 mm in a 0.25 s move of 0.1 m (tests/test_moving_obstacles.py).
SERVO_STIFFNESS_N_PER_M = 3.0e5
SERVO_DAMPING_N_S_PER_M = 6.0e3
#: The box floats this high above the ground [m]: no ground contact to drag it.
GROUND_GAP_M = 0.002


def add_moving_box(plant: MultibodyPlant, o, props, rgba) -> tuple[ModelInstanceIndex, object]:
    """Add box obstacle ``o`` (a BoxObstacle with moves) as a servoed body: (its model
    instance, its collision GeometryId). Its joint positions are the centre's offset from
    ``o.center_m`` in W's x and y [m]."""
    instance = plant.AddModelInstance(f"moving_{o.name}")
    sx, sy, sz = o.size_m
    carriage = plant.AddRigidBody(f"{o.name}_carriage", instance, SpatialInertia(
        CARRIAGE_MASS_KG, np.zeros(3), UnitInertia.SolidSphere(0.05)))
    # at the joints' zero the bodies' frames are W; the box's mass and geometry sit at its
    # initial centre (lifted by GROUND_GAP_M)
    centre = np.asarray(o.center_m, dtype=float) + [0.0, 0.0, GROUND_GAP_M]
    box = plant.AddRigidBody(f"{o.name}_box", instance, SpatialInertia.SolidBoxWithMass(
        BOX_MASS_KG, sx, sy, sz).Shift(-centre))
    jx = plant.AddJoint(PrismaticJoint(f"{o.name}_x", plant.world_frame(),
                                       carriage.body_frame(), [1.0, 0.0, 0.0]))
    jy = plant.AddJoint(PrismaticJoint(f"{o.name}_y", carriage.body_frame(),
                                       box.body_frame(), [0.0, 1.0, 0.0]))
    for j in (jx, jy):
        a = plant.AddJointActuator(f"{j.name()}_servo", j)
        a.set_controller_gains(PdControllerGains(p=SERVO_STIFFNESS_N_PER_M,
                                                 d=SERVO_DAMPING_N_S_PER_M))
    X_BG = RigidTransform(RotationMatrix.MakeZRotation(np.radians(o.yaw_deg)), centre)
    geometry_id = plant.RegisterCollisionGeometry(box, X_BG, Box(sx, sy, sz), o.name, props)
    plant.RegisterVisualGeometry(box, X_BG, Box(sx, sy, sz), o.name, rgba)
    return instance, geometry_id


class MovingObstacleTargets(LolaLeafSystem):
    """Output ``desired_state_<name>`` per moving box: [x, y, vx, vy] of its joints (the
    centre's offset from its initial centre and its rate) at the context's time."""

    def __init__(self, boxes):
        super().__init__()
        self._boxes = list(boxes)
        for o in self._boxes:
            self.DeclareVectorOutputPort(
                f"desired_state_{o.name}", 4,
                lambda context, output, o=o: output.SetFromVector(self._target(o, context)))

    @staticmethod
    def _target(o, context) -> np.ndarray:
        p, v = center_at(o.center_m, o.moves, context.get_time())
        d = p - np.asarray(o.center_m, dtype=float)
        return np.array([d[0], d[1], v[0], v[1]])
