"""Small rotation helpers on 3x3 numpy matrices (cheaper than pydrake objects per call).

Conventions: quaternions [w, x, y, z]; roll-pitch-yaw as Drake's (R = Rz(yaw) Ry(pitch)
Rx(roll)); rotation vectors in radians.
"""

from __future__ import annotations

import math

from numba import njit
import numpy as np


def quaternion_to_matrix(q) -> np.ndarray | None:
    """R of a quaternion [w, x, y, z] (normalised here); None if it is not finite or zero."""
    q = np.asarray(q, dtype=float)
    n = math.sqrt(q.dot(q))  # np.linalg.norm's own formula, without its overhead
    if not (math.isfinite(n) and n > 1e-9):
        return None
    w, x, y, z = (q / n).tolist()  # Python floats: the same arithmetic, faster than numpy's
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def matrix_to_quaternion(R: np.ndarray) -> np.ndarray:
    """Unit quaternion [w, x, y, z] (w >= 0) of a rotation matrix (Shepperd's method)."""
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    if tr > 0.0:
        s = 2.0 * math.sqrt(1.0 + tr)
        q = np.array([0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s,
                      (R[1, 0] - R[0, 1]) / s])
    elif R[0, 0] > R[1, 1] and R[0, 0] > R[2, 2]:
        s = 2.0 * math.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2])
        q = np.array([(R[2, 1] - R[1, 2]) / s, 0.25 * s, (R[0, 1] + R[1, 0]) / s,
                      (R[0, 2] + R[2, 0]) / s])
    elif R[1, 1] > R[2, 2]:
        s = 2.0 * math.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2])
        q = np.array([(R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s, 0.25 * s,
                      (R[1, 2] + R[2, 1]) / s])
    else:
        s = 2.0 * math.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1])
        q = np.array([(R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s,
                      (R[1, 2] + R[2, 1]) / s, 0.25 * s])
    if q[0] < 0.0:
        q = -q
    return q / math.sqrt(float(q @ q))


def rotation_vector_to_matrix(theta) -> np.ndarray:
    """R of a rotation vector (Rodrigues)."""
    theta = np.asarray(theta, dtype=float)
    angle = math.sqrt(float(theta @ theta))
    if angle < 1e-12:
        return np.eye(3)
    k = theta / angle
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + math.sin(angle) * K + (1.0 - math.cos(angle)) * (K @ K)


@njit(cache=True, nogil=True)
def rotation_vector_to_matrix_kernel(theta):
    """R of a rotation vector (Rodrigues), compiled, for numba kernels (the same formula as
    :func:`rotation_vector_to_matrix` with the products written out)."""
    angle = math.sqrt(theta[0] * theta[0] + theta[1] * theta[1] + theta[2] * theta[2])
    R = np.eye(3)
    if angle < 1e-12:
        return R
    k0, k1, k2 = theta[0] / angle, theta[1] / angle, theta[2] / angle
    s, c = math.sin(angle), 1.0 - math.cos(angle)
    K = np.array([[0.0, -k2, k1], [k2, 0.0, -k0], [-k1, k0, 0.0]])
    KK = np.zeros((3, 3))
    for i in range(3):
        for j in range(3):
            for m in range(3):
                KK[i, j] += K[i, m] * K[m, j]
    return R + s * K + c * KK


def matrix_to_rpy(R: np.ndarray) -> np.ndarray:
    """Roll, pitch, yaw (rad) of R."""
    roll = math.atan2(R[2, 1], R[2, 2])
    pitch = -math.asin(max(-1.0, min(1.0, R[2, 0])))
    yaw = math.atan2(R[1, 0], R[0, 0])
    return np.array([roll, pitch, yaw])


def rpy_to_matrix(rpy) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll)."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = (math.cos(r), math.sin(r), math.cos(p), math.sin(p),
                              math.cos(y), math.sin(y))
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def skew_to_vector(S: np.ndarray) -> np.ndarray:
    """The vector of the skew-symmetric part of S (for R near I: the rotation vector)."""
    return 0.5 * np.array([S[2, 1] - S[1, 2], S[0, 2] - S[2, 0], S[1, 0] - S[0, 1]])


def cross3(a, b) -> np.ndarray:
    """3-vector cross product (np.cross is slow for single vectors)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])


def inclination_error(R_WB_measured: np.ndarray, R_WB_desired: np.ndarray) -> np.ndarray:
    """Small-angle rotation vector (W axes, rad) taking the desired to the measured upper
    body orientation; its x, y components are the inclination error."""
    R_err = R_WB_measured @ R_WB_desired.T
    angle_axis = skew_to_vector(R_err)
    return angle_axis
