"""Steppable surfaces from clusters (paper 4.1, 4.2, Fig. 4): a cluster whose top is a
horizontal patch large enough for a foot, low enough to step onto, is a platform.

Its top points (within ``top_band_m`` of the highest) give the surface: their
smallest-area rectangle (:func:`lola.perception.ssv_fit.bounding_box`) at their median
height, normal +z. Seen points lie on the true top, so the rectangle lies inside it (by
about the pixels' spacing on the top): a foothold placed on it is on the true top. The
platform's body below the top is an obstacle of its side walls (as for the scenario's
platforms, :func:`lola.world.environment.environment_from_scenery`), grown by the
detection's margin.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lola.perception.ssv_fit import FittedBox, bounding_box
from lola.robot.parameters import FOOT_LENGTH_M, FOOT_WIDTH_M
from lola.world.environment import ObjectId, SteppableSurface

__all__ = ["SurfaceConfig", "fit_surface"]


@dataclass(frozen=True)
class SurfaceConfig:
    """top_band_m: the top points' band below the highest. min_height_m, max_height_m:
    the heights a platform may have [m] (lower: the floor; higher: not steppable).
    min_top_share: the top rectangle's area over the cluster's footprint at least this
    (a flat top, not a sloped or rounded one). min_length_m, min_width_m: the top's
    sides at least these (a foot and 5 cm on every side: a low box that a foot would only
    just fit on stays an obstacle to step over or around)."""

    top_band_m: float = 0.015
    min_height_m: float = 0.04
    max_height_m: float = 0.20
    min_top_share: float = 0.8
    min_length_m: float = FOOT_LENGTH_M + 0.10
    min_width_m: float = FOOT_WIDTH_M + 0.10


def fit_surface(points_W: np.ndarray, box: FittedBox, obj_id: ObjectId,
                config: SurfaceConfig | None = None, floor_z_m: float = 0.0
                ) -> SteppableSurface | None:
    """The steppable top of a cluster (points (n, 3) in W and their ``box``), or None
    when the cluster is no platform (module docstring)."""
    cfg = SurfaceConfig() if config is None else config
    p = np.asarray(points_W, dtype=float).reshape(-1, 3)
    height = float(box.size_m[2])
    if not cfg.min_height_m <= height <= cfg.max_height_m:
        return None
    top_z = floor_z_m + height
    top = p[p[:, 2] >= top_z - cfg.top_band_m]
    if len(top) < 3:
        return None
    try:
        top_box = bounding_box(top, floor_z_m)
    except ValueError:
        return None
    sides = np.sort(top_box.size_m[:2])
    if sides[0] < cfg.min_width_m or sides[1] < cfg.min_length_m:
        return None
    if np.prod(top_box.size_m[:2]) < cfg.min_top_share * np.prod(box.size_m[:2]):
        return None
    z = float(np.median(top[:, 2]))
    c, s = np.cos(top_box.yaw_rad), np.sin(top_box.yaw_rad)
    hx, hy = 0.5 * top_box.size_m[:2]
    local = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
    xy = local @ np.array([[c, s], [-s, c]]) + top_box.center_m[:2]
    corners = np.column_stack([xy, np.full(4, z)])
    return SteppableSurface(obj_id, corners, np.array([0.0, 0.0, 1.0]))
