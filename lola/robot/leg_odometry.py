"""Leg odometry from the joint encoders: where one sole stands relative to the other.

With both feet on the ground, the pose of one sole in the other's frame follows from the
leg joints alone (forward kinematics of the robot model from the right sole through the
pelvis to the left sole), whatever the floating base does. The goal walk's A*-thread
plans from the foothold measured this way (paper 4.3; its outlook (1)), its heading from
the IMU's orientation (a foot that turned on the ground is not seen by the legs alone).
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RotationMatrix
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
        self._imu = plant.GetFrameByName("imu")

    def _set_joints(self, q_joints_rad) -> None:
        q_j = np.asarray(q_joints_rad, dtype=float).reshape(-1)
        if q_j.shape != (len(JOINT_NAMES),) or not np.all(np.isfinite(q_j)):
            raise ValueError(f"need {len(JOINT_NAMES)} finite joint angles [rad]")
        self._q[self._q_index] = q_j
        self._plant.SetPositions(self._context, self._q)

    def left_in_right(self, q_joints_rad) -> tuple[float, float, float]:
        """(x_m, y_m, yaw_rad) of the left sole in the right sole's frame, projected on
        the right sole's plane, from the 24 joint angles in JOINT_NAMES order. ValueError
        for a non-finite or wrongly sized vector."""
        self._set_joints(q_joints_rad)
        X = self._sole["left"].CalcPose(self._context, self._sole["right"])
        R = X.rotation().matrix()
        p = X.translation()
        return float(p[0]), float(p[1]), math.atan2(R[1, 0], R[0, 0])

    def sole_yaws_rad(self, q_joints_rad, imu_orientation_wxyz) -> dict[str, float]:
        """{"right": yaw, "left": yaw} [rad]: each sole's heading in W (its x axis
        projected on the ground) from the IMU's orientation R_WI (a unit quaternion w, x, y,
        z) and the joint angles (the sole's orientation in the IMU frame). ValueError for
        a non-finite input or a quaternion far from unit length."""
        quat = np.asarray(imu_orientation_wxyz, dtype=float).reshape(-1)
        if quat.shape != (4,) or not np.all(np.isfinite(quat)) or abs(
                float(np.linalg.norm(quat)) - 1.0) > 1e-3:
            raise ValueError(f"need a finite unit quaternion (w, x, y, z), got {quat}")
        self._set_joints(q_joints_rad)
        R_WI = RotationMatrix(Quaternion(quat / np.linalg.norm(quat)))
        out = {}
        for side, frame in self._sole.items():
            R = (R_WI @ frame.CalcPose(self._context, self._imu).rotation()).matrix()
            out[side] = math.atan2(R[1, 0], R[0, 0])
        return out
