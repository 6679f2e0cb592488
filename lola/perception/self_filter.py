"""The robot's own body taken out of the cloud (paper 4.2): a camera on the head sees the
arms swing into its view. The robot knows where its body is from its joint angles: its
SSV model (:data:`lola.robot.ssv_model.ROBOT_SSVS`) posed in W by the camera pose's own
kinematics (:meth:`lola.perception.camera_pose.CameraPoseEstimator.robot_capsules_W`);
every point within an SSV's radius plus a margin (the visual shape beyond the SSV, the
pose's error) is the robot's.
"""

import numpy as np
from numba import njit

__all__ = ["outside_capsules"]


@njit(cache=True, nogil=True)
def _outside(points, a, b, r2, out):
    for i in range(points.shape[0]):
        px, py, pz = points[i, 0], points[i, 1], points[i, 2]
        keep = True
        for k in range(a.shape[0]):
            dx, dy, dz = b[k, 0] - a[k, 0], b[k, 1] - a[k, 1], b[k, 2] - a[k, 2]
            wx, wy, wz = px - a[k, 0], py - a[k, 1], pz - a[k, 2]
            dd = dx * dx + dy * dy + dz * dz
            t = 0.0
            if dd > 0.0:
                t = min(max((wx * dx + wy * dy + wz * dz) / dd, 0.0), 1.0)
            ex, ey, ez = wx - t * dx, wy - t * dy, wz - t * dz
            if ex * ex + ey * ey + ez * ez <= r2[k]:
                keep = False
                break
        out[i] = keep


def outside_capsules(points_W: np.ndarray, a_W: np.ndarray, b_W: np.ndarray,
                     radius_m: np.ndarray, margin_m: float) -> np.ndarray:
    """Whether each point (n, 3) lies farther than its radius + ``margin_m`` from every
    capsule (segments a-b (k, 3), radii (k,); a point SSV has a = b)."""
    p = np.ascontiguousarray(points_W, dtype=float).reshape(-1, 3)
    out = np.ones(len(p), dtype=np.bool_)
    if len(p) and len(radius_m):
        r = np.asarray(radius_m, dtype=float) + float(margin_m)
        _outside(p, np.ascontiguousarray(a_W, dtype=float),
                 np.ascontiguousarray(b_W, dtype=float), r * r, out)
    return out
