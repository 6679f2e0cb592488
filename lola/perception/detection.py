"""One depth frame to obstacles (paper 4.2, without tracking yet): the cloud in W, the
ground removed, the rest clustered, each cluster a conservative obstacle of SSVs."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lola.perception.clustering import cluster_points
from lola.perception.depth_cloud import CameraIntrinsics, depth_to_points_W
from lola.perception.ground_removal import GroundFit, remove_ground
from lola.perception.ssv_fit import FittedBox, fit_obstacle
from lola.world.environment import Obstacle


@dataclass(frozen=True)
class DetectionConfig:
    """range_m: the sensor's [near, far] [m]. floor_z_m, ground_tolerance_m,
    ground_search_m: ground removal's known floor, its band and the band its plane is
    fitted in. voxel_m, min_cluster_points: clustering. margin_m:
    the obstacles' SSV radius (their inflation beyond the points' bounding box)."""

    range_m: tuple[float, float] = (0.3, 4.0)
    floor_z_m: float = 0.0
    ground_tolerance_m: float = 0.02
    ground_search_m: float = 0.06
    voxel_m: float = 0.03
    min_cluster_points: int = 30
    margin_m: float = 0.02


@dataclass(frozen=True)
class Detection:
    """The obstacles found in one frame (ids ``vision{k}``, largest cluster first), their
    boxes and the points of each (W), the ground fit and the cloud's size."""

    obstacles: tuple[Obstacle, ...]
    boxes: tuple[FittedBox, ...]
    cluster_points_W: tuple[np.ndarray, ...]
    ground: GroundFit
    n_points: int = 0


def detect_obstacles(depth_m: np.ndarray, intrinsics: CameraIntrinsics, X_WC: np.ndarray,
                     config: DetectionConfig | None = None) -> Detection:
    """The obstacles of one depth frame (module docstring)."""
    cfg = DetectionConfig() if config is None else config
    cloud = depth_to_points_W(depth_m, intrinsics, X_WC, cfg.range_m)
    rest, _, ground = remove_ground(cloud, cfg.floor_z_m, cfg.ground_tolerance_m,
                                    cfg.ground_search_m)
    obstacles, boxes, members = [], [], []
    for k, idx in enumerate(cluster_points(rest, cfg.voxel_m, cfg.min_cluster_points)):
        pts = rest[idx]
        obstacle, box = fit_obstacle(pts, f"vision{k}", cfg.margin_m, cfg.floor_z_m)
        obstacles.append(obstacle)
        boxes.append(box)
        members.append(pts)
    return Detection(tuple(obstacles), tuple(boxes), tuple(members), ground, len(cloud))
