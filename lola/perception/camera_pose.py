"""The head camera's pose in the world from the robot's own estimate (paper 4.2), never
from the plant: the IMU's orientation R_WI, the joint encoders' angles (forward
kinematics of the controller's own robot model from the IMU to the stance sole and to the
head) and the stance sole's position in W as the walking controller believes it (its
planned or odometry-measured foothold).

With the stance sole S at p_WS: R_WC = R_WI R_IC(q) and p_WC = p_WS + R_WI (p_IC(q) -
p_IS(q)). An error of the stance foothold's estimate shifts the whole cloud by the same
amount: the environment model is then where the robot believes it is, which is what its
planner needs (the paper's drift argument, 4.2).
"""

from __future__ import annotations

import numpy as np
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RigidTransform, RotationMatrix

from lola.perception.camera import HEAD_BODY, X_HC_camera
from lola.robot.leg_odometry import SoleOffset

__all__ = ["CameraPoseEstimator"]


class CameraPoseEstimator(SoleOffset):
    """X_WC of the head camera from the IMU, the encoders and the stance sole's position,
    on the leg odometry's own model of the robot (:class:`lola.robot.leg_odometry.SoleOffset`)."""

    def __init__(self, mount_pitch_deg: float) -> None:
        super().__init__()
        plant = self._plant
        self._head = plant.GetBodyByName(HEAD_BODY).body_frame()
        self._X_HC = RigidTransform(X_HC_camera(mount_pitch_deg))
        from lola.robot.ssv_model import ROBOT_SSVS

        self._ssv_frames = [plant.GetBodyByName(s.body).body_frame() for s in ROBOT_SSVS]
        self._ssv_a = np.array([s.points_m[0] for s in ROBOT_SSVS])
        self._ssv_b = np.array([s.points_m[-1] for s in ROBOT_SSVS])
        self._ssv_r = np.array([s.radius_m for s in ROBOT_SSVS])

    def X_WC(self, q_joints_rad, imu_orientation_wxyz, stance: str, p_WS_m) -> np.ndarray:
        """The camera's pose (4, 4) in W. ValueError for non-finite or wrongly sized
        inputs, a quaternion far from unit length or an unknown stance side."""
        quat = np.asarray(imu_orientation_wxyz, dtype=float).reshape(-1)
        p_WS = np.asarray(p_WS_m, dtype=float).reshape(-1)
        if quat.shape != (4,) or not np.all(np.isfinite(quat)) or abs(
                float(np.linalg.norm(quat)) - 1.0) > 1e-3:
            raise ValueError(f"need a finite unit quaternion (w, x, y, z), got {quat}")
        if p_WS.shape != (3,) or not np.all(np.isfinite(p_WS)):
            raise ValueError(f"need a finite stance sole position, got {p_WS}")
        if stance not in self._sole:
            raise ValueError(f"stance must be 'right' or 'left', got {stance!r}")
        self._set_joints(q_joints_rad)
        R_WI = RotationMatrix(Quaternion(quat / np.linalg.norm(quat)))
        X_IS = self._sole[stance].CalcPose(self._context, self._imu)
        X_IC = self._head.CalcPose(self._context, self._imu) @ self._X_HC
        X = np.eye(4)
        X[:3, :3] = (R_WI @ X_IC.rotation()).matrix()
        X[:3, 3] = p_WS + R_WI.matrix() @ (X_IC.translation() - X_IS.translation())
        return X

    def robot_capsules_W(self, X_WC: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The robot's SSVs (:data:`lola.robot.ssv_model.ROBOT_SSVS`) in W at the joint
        angles of the last :meth:`X_WC` call, placed by the camera pose ``X_WC``: their
        segments' ends a, b (k, 3) and radii (k,)."""
        X_CH = self._X_HC.inverse()
        X = RigidTransform(np.asarray(X_WC, dtype=float)) @ X_CH
        a, b = np.empty_like(self._ssv_a), np.empty_like(self._ssv_b)
        for k, frame in enumerate(self._ssv_frames):
            X_WB = X @ frame.CalcPose(self._context, self._head)
            a[k], b[k] = X_WB @ self._ssv_a[k], X_WB @ self._ssv_b[k]
        return a, b, self._ssv_r.copy()
