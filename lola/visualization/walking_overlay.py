"""Meshcat overlay for walking: planned footholds, CoM, CoM ground projection, CoP
reference and measured CoP. Published at about 30 fps; also written into the Meshcat
recording when one is running, so ``--html`` replays show it."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import Box, Cylinder, Meshcat, Rgba, Sphere
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import EventStatus

from lola.planning.types import WalkingParameters
from lola.systems.leaf_system import LolaLeafSystem
from lola.geometry.support import measured_cop_W
from lola.robot.parameters import ANKLE_FROM_HEEL_M, FOOT_LENGTH_M, FOOT_WIDTH_M

FOOT_COLORS = {"right": Rgba(0.2, 0.4, 0.9, 0.45), "left": Rgba(0.9, 0.3, 0.3, 0.45)}
PREFIX = "/overlay"


def draw_footholds(meshcat: Meshcat, path: str, footsteps, colors=FOOT_COLORS,
                   thickness_m: float = 0.004) -> None:
    """Draw footholds as thin boxes of the foot outline at ``path/i``."""
    meshcat.Delete(path)
    for i, f in enumerate(footsteps):
        p = f"{path}/{i:03d}"
        meshcat.SetObject(p, Box(FOOT_LENGTH_M, FOOT_WIDTH_M, thickness_m), colors[f.foot])
        R = RotationMatrix.MakeZRotation(f.yaw_rad)
        centre = np.array([f.x_m, f.y_m, f.z_m + 0.5 * thickness_m]) + R.multiply(
            np.array([0.5 * FOOT_LENGTH_M - ANKLE_FROM_HEEL_M, 0.0, 0.0]))
        meshcat.SetTransform(p, RigidTransform(R, centre))


class WalkingOverlay(LolaLeafSystem):
    """Inputs: ``plant_state``, ``body_poses``, ``right_wrench``, ``left_wrench``,
    ``ideal_motion`` (PlannedMotion)."""

    def __init__(self, meshcat: Meshcat, plant: MultibodyPlant, params: WalkingParameters,
                 period_s: float = 1.0 / 30.0):
        super().__init__()
        self._meshcat = meshcat
        self._plant = plant
        self._plant_context = plant.CreateDefaultContext()
        self._soles = {}
        for side in ("right", "left"):
            frame = plant.GetFrameByName(f"{side}_sole")
            self._soles[side] = (int(frame.body().index()), frame.GetFixedPoseInBodyFrame())
        self.DeclareVectorInputPort("plant_state",
                                    plant.num_positions() + plant.num_velocities())
        self.DeclareAbstractInputPort("body_poses", AbstractValue.Make([RigidTransform()]))
        self.DeclareVectorInputPort("right_wrench", 6)
        self.DeclareVectorInputPort("left_wrench", 6)
        self._plan_port = self.DeclareAbstractInputPort("ideal_motion",
                                                        AbstractValue.Make(object()))
        self.DeclarePeriodicPublishEvent(period_s, 0.0, self._Publish)
        draw_footholds(meshcat, f"{PREFIX}/planned_footholds", params.steps)
        meshcat.SetObject(f"{PREFIX}/com", Sphere(0.03), Rgba(0.1, 0.8, 0.1, 1.0))
        meshcat.SetObject(f"{PREFIX}/com_ground", Cylinder(0.02, 0.003), Rgba(0.1, 0.8, 0.1, 0.8))
        meshcat.SetObject(f"{PREFIX}/cop_reference", Cylinder(0.015, 0.006),
                          Rgba(0.1, 0.9, 0.9, 1.0))
        meshcat.SetObject(f"{PREFIX}/cop_measured", Sphere(0.018), Rgba(0.95, 0.1, 0.1, 1.0))

    def _set(self, path: str, p: np.ndarray, t_s: float) -> None:
        X = RigidTransform(np.asarray(p, dtype=float))
        self._meshcat.SetTransform(path, X, time_in_recording=t_s)

    def _Publish(self, context):
        t = context.get_time()
        x = self.get_input_port(0).Eval(context)
        self._plant.SetPositionsAndVelocities(self._plant_context, x)
        p_com = self._plant.CalcCenterOfMassPositionInWorld(self._plant_context)
        self._set(f"{PREFIX}/com", p_com, t)
        self._set(f"{PREFIX}/com_ground", [p_com[0], p_com[1], 0.002], t)
        ref = self._plan_port.Eval(context).sample(t).p_WCoP_ref
        self._set(f"{PREFIX}/cop_reference", [ref[0], ref[1], 0.003], t)
        poses = self.get_input_port(1).Eval(context)
        X_WS = {side: poses[body].multiply(X_FS) for side, (body, X_FS) in self._soles.items()}
        wrenches = {side: self.get_input_port(2 + k).Eval(context)
                    for k, side in enumerate(("right", "left"))}
        cop, _ = measured_cop_W(X_WS, wrenches)
        if cop is not None:
            self._set(f"{PREFIX}/cop_measured", [cop[0], cop[1], 0.01], t)
        return EventStatus.Succeeded()
