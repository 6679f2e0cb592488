"""Leg odometry from the joint encoders: where one sole stands relative to the other.

With both feet on the ground, the pose of one sole in the other's frame follows from the
leg joints alone (forward kinematics of the robot model from the right sole through the
pelvis to the left sole), whatever the floating base does. The goal walk's A*-thread
plans from the foothold measured this way (paper 4.3; its outlook (1)).
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.multibody.plant import MultibodyPlant

from lola.robot.parameters import JOINT_NAMES

__all__ = ["SoleOffset"]


class SoleOffset:
    """The left sole's pose in the right sole's frame from the encoders' joint angles.

    Holds its own model of the robot (a MultibodyPlant of ``lola.robot.model.add_lola``,
    not the simulation's)."""

    def __init__(self) -> None:
        from lola.robot.model import add_lola

        plant = MultibodyPlant(0.0)
        add_lola(plant)
        plant.Finalize()
        self._plant = plant
        self._context = plant.CreateDefaultContext()
        self._q = plant.GetPositions(self._context)
        self._q_index = np.array([plant.GetJointByName(n).position_start()
                                  for n in JOINT_NAMES])
        self._sole = {s: plant.GetFrameByName(f"{s}_sole") for s in ("right", "left")}

    def left_in_right(self, q_joints_rad) -> tuple[float, float, float]:
        """(x_m, y_m, yaw_rad) of the left sole in the right sole's frame, projected on
        the right sole's plane, from the 24 joint angles in JOINT_NAMES order. ValueError
        for a non-finite or wrongly sized vector."""
        q_j = np.asarray(q_joints_rad, dtype=float).reshape(-1)
        if q_j.shape != (len(JOINT_NAMES),) or not np.all(np.isfinite(q_j)):
            raise ValueError(f"need {len(JOINT_NAMES)} finite joint angles [rad]")
        self._q[self._q_index] = q_j
        self._plant.SetPositions(self._context, self._q)
        X = self._sole["left"].CalcPose(self._context, self._sole["right"])
        R = X.rotation().matrix()
        p = X.translation()
        return float(p[0]), float(p[1]), math.atan2(R[1, 0], R[0, 0])
