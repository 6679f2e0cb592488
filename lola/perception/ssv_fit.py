"""A conservative SSV model of one cluster (paper 4.2): every point of the cluster inside it.

The cluster's points are bounded in the ground plane by their smallest-area rectangle
(rotating calipers over the convex hull of their (x, y): one of the hull's edges is a side
of it) and in height from the floor to their highest point (an obstacle stands on the
floor; ground removal has cut away its lowest centimetres). That box, grown by
``margin_m`` (more for a box too thick to fill at that radius), is the obstacle:
:func:`lola.world.environment.box_obstacle`'s triangle SSVs of that radius, filled inside
(every point of the box has distance <= 0: a cylinder's seen side lies up to 4 cm inside
its box, farther than a margin from the faces), a convex obstacle. The camera sees an
object's front only: the box bounds what was seen.
"""

from __future__ import annotations

from dataclasses import dataclass
import logging
import math

import numpy as np

from numba import njit

from lola.geometry.polygon import hull_ccw
from lola.world.environment import MAX_BOX_FILL_SLICES, ObjectId, Obstacle, box_obstacle

_log = logging.getLogger(__name__)

#: The smallest box edge [m] (a cluster seen edge-on is flat).
MIN_EDGE_M = 0.01


@dataclass(frozen=True)
class FittedBox:
    """The bounding box of a cluster: centre [m] (3,), edge lengths [m] (3,) along its own
    axes, yaw [rad] about W's z."""

    center_m: np.ndarray
    size_m: np.ndarray
    yaw_rad: float


@njit(cache=True, nogil=True)
def _hull_candidates(xy):
    """Indices of the points (n, 2) that may be vertices of their convex hull: all but
    those strictly inside the polygon of their extremes along x, y, x + y and x - y (its
    corners are hull vertices, so nothing inside it is one: Akl and Toussaint's
    throw-away step)."""
    n = xy.shape[0]
    ext = np.zeros(8, dtype=np.int64)
    best = np.empty(8)
    for k in range(8):
        best[k] = np.inf
    for i in range(n):
        x, y = xy[i, 0], xy[i, 1]
        keys = (x, -x, y, -y, x + y, -(x + y), x - y, -(x - y))
        for k in range(8):
            if keys[k] < best[k]:
                best[k] = keys[k]
                ext[k] = i
    # the extremes in counter-clockwise order: min y, min(y - x)... by angle about their mean
    cx, cy = 0.0, 0.0
    for k in range(8):
        cx += xy[ext[k], 0] / 8.0
        cy += xy[ext[k], 1] / 8.0
    ang = np.empty(8)
    for k in range(8):
        ang[k] = np.arctan2(xy[ext[k], 1] - cy, xy[ext[k], 0] - cx)
    order = np.argsort(ang)
    px = np.empty(8)
    py = np.empty(8)
    m = 0
    for k in order:
        x, y = xy[ext[k], 0], xy[ext[k], 1]
        if m > 0 and x == px[m - 1] and y == py[m - 1]:
            continue
        px[m], py[m] = x, y
        m += 1
    if m > 1 and px[m - 1] == px[0] and py[m - 1] == py[0]:
        m -= 1
    keep = np.empty(n, dtype=np.int64)
    count = 0
    for i in range(n):
        inside = m >= 3
        for k in range(m):
            ax, ay = px[k], py[k]
            bx, by = px[(k + 1) % m], py[(k + 1) % m]
            ex, ey = bx - ax, by - ay
            cr = ex * (xy[i, 1] - ay) - ey * (xy[i, 0] - ax)
            if not cr > 1e-9 * np.sqrt(ex * ex + ey * ey):
                inside = False
                break
        if not inside:
            keep[count] = i
            count += 1
    return keep[:count]


@njit(cache=True, nogil=True)
def convex_hull_xy(xy):
    """The convex hull's vertices (m, 2) of points (n, 2), counter-clockwise (m < 3: the
    points are collinear); sorted by x before the monotone chain."""
    cand = xy[_hull_candidates(xy)]
    order = np.argsort(cand[:, 0], kind="mergesort")
    pts = cand[order].copy()
    out = np.empty((pts.shape[0] + 1, 2))
    m = hull_ccw(pts, pts.shape[0], out)
    return out[:m].copy()


def bounding_box(points_W: np.ndarray, floor_z_m: float = 0.0) -> FittedBox:
    """The smallest-area ground rectangle of the points, from the floor to their top.
    ValueError for fewer than 3 points or points below the floor."""
    p = np.asarray(points_W, dtype=float).reshape(-1, 3)
    if len(p) < 3 or not np.all(np.isfinite(p)):
        raise ValueError("bounding_box needs at least 3 finite points")
    top = float(p[:, 2].max())
    if top <= floor_z_m:
        raise ValueError(f"points no higher than the floor ({top:.3f} m)")
    hull = convex_hull_xy(np.ascontiguousarray(p[:, :2]))
    if len(hull) < 3:  # collinear in the plane (a thin wall seen edge-on): its two ends
        order = np.lexsort((p[:, 1], p[:, 0]))
        hull = p[[order[0], order[-1]], :2]
    # one side of the smallest rectangle lies on a hull edge (every edge's direction at
    # once; a linear function's extremes over the points are at their hull's vertices)
    d = np.roll(hull, -1, axis=0) - hull
    d = d[np.hypot(d[:, 0], d[:, 1]) > 0.0]
    yaws = np.arctan2(d[:, 1], d[:, 0])
    c, s = np.cos(yaws)[:, None], np.sin(yaws)[:, None]
    u = hull[None, :, 0] * c + hull[None, :, 1] * s
    v = -hull[None, :, 0] * s + hull[None, :, 1] * c
    lo_all = np.stack([u.min(axis=1), v.min(axis=1)], axis=1)
    hi_all = np.stack([u.max(axis=1), v.max(axis=1)], axis=1)
    areas = np.prod(np.maximum(hi_all - lo_all, MIN_EDGE_M), axis=1)
    best = int(np.argmin(areas))
    yaw, lo, hi = float(yaws[best]), lo_all[best], hi_all[best]
    mid = 0.5 * (lo + hi)
    c, s = math.cos(yaw), math.sin(yaw)
    center = np.array([c * mid[0] - s * mid[1], s * mid[0] + c * mid[1],
                       0.5 * (floor_z_m + top)])
    size = np.r_[np.maximum(hi - lo, MIN_EDGE_M), top - floor_z_m]
    return FittedBox(center, size, float(yaw))


def fit_obstacle(points_W: np.ndarray, obj_id: ObjectId, margin_m: float = 0.02,
                 floor_z_m: float = 0.0, name: str = "") -> tuple[Obstacle, FittedBox]:
    """The conservative obstacle of a cluster (module docstring) and its box."""
    if not margin_m > 0.0:
        raise ValueError(f"margin_m must be > 0, got {margin_m!r}")
    box = bounding_box(points_W, floor_z_m)
    return obstacle_of_box(box, obj_id, margin_m, name), box


def obstacle_of_box(box: FittedBox, obj_id: ObjectId, margin_m: float = 0.02,
                    name: str = "") -> Obstacle:
    """The filled triangle SSVs of ``box`` grown by ``margin_m`` (more for a box too thick
    to fill at that radius)."""
    if not margin_m > 0.0:
        raise ValueError(f"margin_m must be > 0, got {margin_m!r}")
    # box_obstacle fills a box with at most MAX_BOX_FILL_SLICES slices, ceil((h - r) / r)
    # for the half shortest side h: a thick box gets the radius that fills it (grown more)
    h = 0.5 * float(np.min(box.size_m))
    radius = max(margin_m, h / (MAX_BOX_FILL_SLICES + 1) * (1.0 + 1e-9))
    if radius > margin_m:
        _log.info("obstacle %s: SSV radius %.3f m (not %.3f) to fill a box of %s m", obj_id,
                  radius, margin_m, np.round(box.size_m, 3).tolist())
    return box_obstacle(obj_id, box.center_m, box.size_m, box.yaw_rad, radius, name=name)
