"""Depth image to point cloud (paper 4.2, the vision pipeline's first step).

A depth image holds, per pixel, the depth [m] along the camera's optical axis (Drake's
convention: the camera frame C has z forward, x to the right, y down in the image). The
principal point (cx, cy) is measured from the image's left and top edges (Drake's
``CameraInfo``), so pixel (u, v) (column, row) has its centre at (u + 0.5, v + 0.5), and
with depth d it is the point p_C = ((u + 0.5 - cx) d / fx, (v + 0.5 - cy) d / fy, d); the
cloud in the world is p_W = X_WC p_C. (Back-projecting Drake's own depth rendering of a
box so puts every point within 0.03 mm of the box; with the centre at (u, v) they are up
to 3.9 mm off: tests/test_perception_pipeline.py.) Pixels without a return (NaN, inf, 0: a real
sensor's dropouts) and depths outside the sensor's range are left out.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np
from numba import njit


@dataclass(frozen=True)
class CameraIntrinsics:
    """A pinhole camera: image size [px], focal lengths [px] and the principal point [px
    from the left and top edges]."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float

    def __post_init__(self) -> None:
        if not (isinstance(self.width, int) and isinstance(self.height, int)
                and self.width > 0 and self.height > 0):
            raise ValueError(f"CameraIntrinsics: width and height must be positive ints, got "
                             f"{self.width!r} x {self.height!r}")
        for name in ("fx", "fy", "cx", "cy"):
            v = getattr(self, name)
            if not math.isfinite(v) or (name in ("fx", "fy") and v <= 0.0):
                raise ValueError(f"CameraIntrinsics: {name} must be finite"
                                 f"{' and > 0' if name in ('fx', 'fy') else ''}, got {v!r}")

    @staticmethod
    def from_fov(width: int, height: int, fov_y_rad: float) -> "CameraIntrinsics":
        """Square pixels, the vertical field of view ``fov_y_rad``, the principal point
        where Drake's ``CameraInfo(width, height, fov_y)`` puts it (w / 2 - 0.5, h / 2 -
        0.5)."""
        if not 0.0 < fov_y_rad < math.pi:
            raise ValueError(f"fov_y_rad must be in (0, pi), got {fov_y_rad!r}")
        f = 0.5 * height / math.tan(0.5 * fov_y_rad)
        return CameraIntrinsics(width, height, f, f, 0.5 * width - 0.5, 0.5 * height - 0.5)

    @property
    def fov_x_rad(self) -> float:
        return 2.0 * math.atan(0.5 * self.width / self.fx)

    @property
    def fov_y_rad(self) -> float:
        return 2.0 * math.atan(0.5 * self.height / self.fy)


@njit(cache=True, nogil=True)
def _back_project(d, fx, fy, cx, cy, R, t, near, far, stride, points, pixels):
    """Every ``stride``-th pixel's point in W into ``points``, its flat index into
    ``pixels``; returns their count."""
    h, w = d.shape
    n = 0
    for v in range(0, h, stride):
        yc = (v + 0.5 - cy) / fy
        for u in range(0, w, stride):
            z = d[v, u]
            if not (z >= near and z <= far and z > 0.0):  # NaN fails every comparison
                continue
            xc = (u + 0.5 - cx) / fx
            px, py = xc * z, yc * z
            for k in range(3):
                points[n, k] = R[k, 0] * px + R[k, 1] * py + R[k, 2] * z + t[k]
            pixels[n] = v * w + u
            n += 1
    return n


def depth_to_points_W(depth_m: np.ndarray, intrinsics: CameraIntrinsics, X_WC: np.ndarray,
                      range_m: tuple[float, float], return_pixels: bool = False,
                      stride: int = 1):
    """The points (n, 3) in W of the pixels of ``depth_m`` (height, width) whose depth is
    finite and within ``range_m`` = (near, far) [m], every ``stride``-th row and column;
    ``X_WC`` the camera's pose (4, 4). With ``return_pixels``: (the points, each one's
    pixel as the flat index v * width + u). ValueError for an image of another size than
    ``intrinsics``' or a bad pose, range or stride; an image without a valid pixel gives
    (0, 3)."""
    d = np.asarray(depth_m, dtype=np.float64)
    if d.ndim == 3 and d.shape[2] == 1:
        d = d[:, :, 0]
    if d.shape != (intrinsics.height, intrinsics.width):
        raise ValueError(f"depth image of shape {d.shape}, the camera's is "
                         f"({intrinsics.height}, {intrinsics.width})")
    X = np.asarray(X_WC, dtype=np.float64)
    if X.shape != (4, 4) or not np.all(np.isfinite(X)):
        raise ValueError("X_WC must be a finite 4 x 4 pose")
    near, far = (float(r) for r in range_m)
    if not (0.0 <= near < far):
        raise ValueError(f"range_m must be 0 <= near < far, got {range_m!r}")
    if not (isinstance(stride, (int, np.integer)) and stride >= 1):
        raise ValueError(f"stride must be an int >= 1, got {stride!r}")
    h, w = d.shape
    m = ((h + stride - 1) // stride) * ((w + stride - 1) // stride)
    points, pixels = np.empty((m, 3)), np.empty(m, dtype=np.int64)
    n = _back_project(np.ascontiguousarray(d), intrinsics.fx, intrinsics.fy, intrinsics.cx,
                      intrinsics.cy, np.ascontiguousarray(X[:3, :3]),
                      np.ascontiguousarray(X[:3, 3]), near, far, int(stride), points, pixels)
    if return_pixels:
        return points[:n], pixels[:n]
    return points[:n]
