"""LOLA's head camera (paper 4.2): a depth camera's settings, its mounting in the head and
a real sensor's depth noise and dropouts.

The camera sits at the front of the head (the ``camera`` box of the model), looking along
the head's x axis pitched down by ``mount_pitch_deg``: at the standing height its image
spans the ground from about 0.9 m to beyond its far range ahead, and the robot's own
feet and hands stay below its lower edge (checked by ``tests/test_vision_system.py``: no
obstacle seen in an empty scene while walking). Drake's camera frame C: z forward (the
optical axis), x to the right in the image, y down.
"""

from dataclasses import dataclass, field
import math

import numpy as np

from lola.perception.depth_cloud import CameraIntrinsics
from lola.robot import ssv_model as S

#: The camera's parent body in the robot model.
HEAD_BODY = "head"

__all__ = ["HEAD_BODY", "DepthCameraConfig", "check_depth_camera_config", "check_in_range",
           "X_HC_camera", "add_depth_noise"]


@dataclass
class DepthCameraConfig:
    """width, height [px]; fov_y_deg: vertical field of view (320 x 240 at 45 deg is
    58 deg wide); range_m: [near, far] depth range [m]; rate_hz: frames per second;
    mount_pitch_deg: the optical axis below the head's x axis; depth_noise_std_m: the
    depth noise's standard deviation at 1 m (growing with the depth squared, as a
    structured-light sensor's); dropout_fraction: the share of pixels without a return
    (depth 0); noise_seed: the noise's random seed."""

    width: int = 320
    height: int = 240
    fov_y_deg: float = 45.0
    range_m: list[float] = field(default_factory=lambda: [0.3, 4.0])
    rate_hz: float = 30.0
    mount_pitch_deg: float = 40.0
    depth_noise_std_m: float = 0.0
    dropout_fraction: float = 0.0
    noise_seed: int = 0

    def intrinsics(self) -> CameraIntrinsics:
        return CameraIntrinsics.from_fov(self.width, self.height, math.radians(self.fov_y_deg))


def check_in_range(name: str, value, lo: float, hi: float, *, lo_open: bool = False,
                   hi_open: bool = False) -> None:
    """Raise ValueError naming ``name`` unless ``value`` is a finite number in [lo, hi]
    (an end open when asked)."""
    ok = (isinstance(value, (int, float)) and math.isfinite(value)
          and (lo < value if lo_open else lo <= value)
          and (value < hi if hi_open else value <= hi))
    if not ok:
        interval = f"{'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"
        raise ValueError(f"{name} must be in {interval}, got {value!r}")


def check_depth_camera_config(c: DepthCameraConfig) -> None:
    """Raise ValueError, naming the field, for a camera that cannot be rendered."""
    for name in ("width", "height"):
        v = getattr(c, name)
        if not (isinstance(v, int) and 8 <= v <= 4096):
            raise ValueError(f"{name} must be an int in [8, 4096], got {v!r}")
    check_in_range("fov_y_deg", c.fov_y_deg, 5.0, 120.0)
    if (len(c.range_m) != 2 or not all(math.isfinite(r) for r in c.range_m)
            or not 0.0 < c.range_m[0] < c.range_m[1]):
        raise ValueError(f"range_m must be [near, far] with 0 < near < far, got {c.range_m!r}")
    check_in_range("rate_hz", c.rate_hz, 0.0, 200.0, lo_open=True)
    check_in_range("mount_pitch_deg", c.mount_pitch_deg, -30.0, 80.0)
    check_in_range("depth_noise_std_m", c.depth_noise_std_m, 0.0, 1.0)
    check_in_range("dropout_fraction", c.dropout_fraction, 0.0, 1.0, hi_open=True)


def X_HC_camera(mount_pitch_deg: float) -> np.ndarray:
    """The camera frame C in the head frame H (4 x 4): at the front of the head box, its z
    axis the head's x pitched down by ``mount_pitch_deg``, its x axis the head's -y."""
    p = math.radians(mount_pitch_deg)
    z_C = np.array([math.cos(p), 0.0, -math.sin(p)])
    x_C = np.array([0.0, -1.0, 0.0])
    y_C = np.cross(z_C, x_C)
    X = np.eye(4)
    X[:3, :3] = np.column_stack([x_C, y_C, z_C])
    hx, _, hz = S.HEAD_SIZE_M
    X[:3, 3] = [0.5 * hx + 0.03, 0.0, -S.HEAD_BOX_BOTTOM_BELOW_TILT_M + 0.5 * hz]
    return X


def add_depth_noise(depth_m: np.ndarray, std_at_1m_m: float, dropout_fraction: float,
                    rng: np.random.Generator) -> np.ndarray:
    """A copy of ``depth_m`` with Gaussian noise of std ``std_at_1m_m`` z^2 and a share
    ``dropout_fraction`` of its pixels set to 0 (no return); pixels without a return
    (inf, NaN, 0) stay as they are."""
    d = np.array(depth_m, dtype=np.float32, copy=True)
    valid = np.isfinite(d) & (d > 0.0)
    if std_at_1m_m > 0.0:
        z = d[valid]
        d[valid] = z + rng.standard_normal(z.shape).astype(np.float32) * (
            std_at_1m_m * z * z)
    if dropout_fraction > 0.0:
        d[rng.random(d.shape) < dropout_fraction] = 0.0
    return d
