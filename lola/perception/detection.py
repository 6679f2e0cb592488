"""One depth frame to obstacles and surfaces (paper 4.2; tracking over frames is
:mod:`lola.perception.tracking`): the cloud in W, the ground removed, the rest clustered,
each cluster a conservative obstacle of SSVs or, when its top is steppable, a surface
(:mod:`lola.perception.surfaces`) above an obstacle of its side walls."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from lola.perception.clustering import cluster_points
from lola.perception.depth_cloud import CameraIntrinsics, depth_to_points_W
from lola.perception.ground_removal import GroundFit, remove_ground
from lola.perception.self_filter import outside_capsules
from lola.perception.ssv_fit import FittedBox, bounding_box, obstacle_of_box
from lola.perception.surfaces import SurfaceConfig, fit_surface
from lola.world.environment import Obstacle, SteppableSurface, box_obstacle


#: A full-resolution pixel belongs to its sample's surface when their depths differ by
#: less than this [m] (see _full_resolution).
FULL_RESOLUTION_DEPTH_STEP_M = 0.1


@dataclass(frozen=True)
class DetectionConfig:
    """range_m: the sensor's [near, far] [m]. floor_z_m, ground_tolerance_m,
    ground_search_m: ground removal's known floor, its band and the band its plane is
    fitted in. voxel_m, min_cluster_points: clustering. margin_m, margin_per_m: the
    obstacles' SSV radius (their inflation beyond the points' bounding box), at least
    margin_m and margin_per_m times the cluster's farthest depth (a pixel's footprint
    grows with the depth: paper 4.2's detail decreasing with distance).
    surfaces: the steppable surfaces' settings; None: no surfaces, every cluster an
    obstacle. pixel_stride: every this-th row and column of the image is used.
    self_margin_m: a point this close to the robot's own SSVs is the robot's."""

    range_m: tuple[float, float] = (0.3, 4.0)
    floor_z_m: float = 0.0
    ground_tolerance_m: float = 0.02
    ground_search_m: float = 0.06
    voxel_m: float = 0.05
    min_cluster_points: int = 30
    margin_m: float = 0.01
    margin_per_m: float = 0.005
    surfaces: SurfaceConfig | None = SurfaceConfig()
    pixel_stride: int = 2
    self_margin_m: float = 0.06


@dataclass(frozen=True)
class Detection:
    """What one frame shows, per cluster (ids ``vision{k}``, largest cluster first): its
    obstacle (a platform's: its side walls), its box, its surface (None: not steppable),
    its points (W) and their pixels (flat indices v * width + u); the ground fit and the
    cloud's size."""

    obstacles: tuple[Obstacle, ...]
    boxes: tuple[FittedBox, ...]
    cluster_points_W: tuple[np.ndarray, ...]
    ground: GroundFit
    n_points: int = 0
    surfaces: tuple[SteppableSurface | None, ...] = ()
    cluster_pixels: tuple[np.ndarray, ...] = ()
    margins_m: tuple[float, ...] = ()


def box_and_surface(points_W: np.ndarray, obj_id, config: DetectionConfig
                    ) -> tuple[FittedBox, SteppableSurface | None]:
    """One cluster's box and its steppable top (None: not steppable; id ``obj_id``)."""
    box = bounding_box(points_W, config.floor_z_m)
    surface = None if config.surfaces is None else fit_surface(
        points_W, box, obj_id, config.surfaces, config.floor_z_m)
    return box, surface


def obstacle_of(box: FittedBox, surface: SteppableSurface | None, obj_id,
                margin_m: float) -> Obstacle:
    """A cluster's obstacle: its box's filled SSVs, or a platform's side walls
    (``f"{obj_id}.sides"``), grown by ``margin_m``."""
    if surface is None:
        return obstacle_of_box(box, obj_id, margin_m)
    return box_obstacle(f"{obj_id}.sides", box.center_m, box.size_m, box.yaw_rad,
                        margin_m, sides_only=True)


def margin_of(points_W: np.ndarray, X_WC: np.ndarray, config: DetectionConfig) -> float:
    """A cluster's SSV radius [m]: the larger of ``margin_m`` and ``margin_per_m`` times
    its farthest point's depth along the camera's optical axis."""
    X = np.asarray(X_WC, dtype=float)
    depth = float(np.max((np.asarray(points_W) - X[:3, 3]) @ X[:3, 2])) if len(points_W) else 0.0
    return max(config.margin_m, config.margin_per_m * depth)


def detect_obstacles(depth_m: np.ndarray, intrinsics: CameraIntrinsics, X_WC: np.ndarray,
                     config: DetectionConfig | None = None,
                     build_obstacles: bool = True, robot_capsules_W=None) -> Detection:
    """The obstacles of one depth frame (module docstring); without ``build_obstacles``
    the clusters' boxes and surfaces only (``obstacles`` empty: the tracker builds the
    SSVs of what changed). ``robot_capsules_W``: (a, b, radii) of the robot's own SSVs in
    W, whose points are taken out (:mod:`lola.perception.self_filter`)."""
    cfg = DetectionConfig() if config is None else config
    cloud, pixels = depth_to_points_W(depth_m, intrinsics, X_WC, cfg.range_m,
                                      return_pixels=True, stride=cfg.pixel_stride)
    rest, ground_mask, ground = remove_ground(cloud, cfg.floor_z_m, cfg.ground_tolerance_m,
                                              cfg.ground_search_m)
    rest_pixels = pixels[~ground_mask]
    if robot_capsules_W is not None:
        mine = ~outside_capsules(rest, *robot_capsules_W, cfg.self_margin_m)
        rest, rest_pixels = rest[~mine], rest_pixels[~mine]
    obstacles, boxes, members, surfaces, member_pixels, margins = [], [], [], [], [], []
    for k, idx in enumerate(cluster_points(rest, cfg.voxel_m, cfg.min_cluster_points)):
        if not rest[idx, 2].max() > cfg.floor_z_m + cfg.ground_tolerance_m:
            continue  # below the floor: a pose estimate's error, not an obstacle
        pts, pix = rest[idx], rest_pixels[idx]
        if cfg.pixel_stride > 1:
            pts, pix = _full_resolution(depth_m, intrinsics, X_WC, cfg, pix, ground,
                                        robot_capsules_W)
        box, surface = box_and_surface(pts, f"vision{k}", cfg)
        margin = margin_of(pts, X_WC, cfg)
        if build_obstacles:
            obstacles.append(obstacle_of(box, surface, f"vision{k}", margin))
        margins.append(margin)
        boxes.append(box)
        members.append(pts)
        surfaces.append(surface)
        member_pixels.append(pix)
    return Detection(tuple(obstacles), tuple(boxes), tuple(members), ground, len(cloud),
                     tuple(surfaces), tuple(member_pixels), tuple(margins))


@njit(cache=True, nogil=True)
def _neighbour_pixels(d, samples, n, near, far, step, seen, out):
    """The pixels within n - 1 of each sample (flat indices) in range and within ``step``
    of the sample's depth, each once, into ``out``; their count."""
    h, w = d.shape
    m = 0
    for s in samples:
        v0, u0 = s // w, s % w
        z0 = d[v0, u0]
        for v in range(max(v0 - n + 1, 0), min(v0 + n, h)):
            for u in range(max(u0 - n + 1, 0), min(u0 + n, w)):
                k = v * w + u
                if seen[k]:
                    continue
                z = d[v, u]
                if z >= near and z <= far and abs(z - z0) < step:
                    seen[k] = True
                    out[m] = k
                    m += 1
    return m


def _full_resolution(depth_m, intrinsics: CameraIntrinsics, X_WC, cfg: DetectionConfig,
                     sample_pixels: np.ndarray, ground: GroundFit, robot_capsules_W
                     ) -> tuple[np.ndarray, np.ndarray]:
    """A cluster found on every ``pixel_stride``-th pixel, at full resolution: the pixels
    within ``pixel_stride - 1`` of its samples whose depth is within
    ``FULL_RESOLUTION_DEPTH_STEP_M`` of their sample's (the same surface, not what lies
    behind or before it), above the ground band and off the robot; (points, pixels). Its
    box then bounds what the camera saw to a pixel, not to the stride."""
    d = np.asarray(depth_m, dtype=np.float64)
    d = np.ascontiguousarray(d[:, :, 0] if d.ndim == 3 else d)
    near, far = cfg.range_m
    flat = np.empty(len(sample_pixels) * (2 * cfg.pixel_stride - 1) ** 2, dtype=np.int64)
    m = _neighbour_pixels(d, np.asarray(sample_pixels, dtype=np.int64), cfg.pixel_stride,
                          float(near), float(far), FULL_RESOLUTION_DEPTH_STEP_M,
                          np.zeros(d.size, dtype=np.bool_), flat)
    flat = flat[:m]
    v, u = np.divmod(flat, d.shape[1])
    z = d[v, u]
    X = np.asarray(X_WC, dtype=float)
    p_C = np.column_stack([(u + 0.5 - intrinsics.cx) * z / intrinsics.fx,
                           (v + 0.5 - intrinsics.cy) * z / intrinsics.fy, z])
    p = p_C @ X[:3, :3].T + X[:3, 3]
    keep = ground.height_above(p) > cfg.ground_tolerance_m
    if robot_capsules_W is not None:
        keep &= outside_capsules(p, *robot_capsules_W, cfg.self_margin_m)
    return p[keep], flat[keep]
