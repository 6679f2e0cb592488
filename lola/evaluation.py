"""Evaluation of a push-recovery run (the experimenter's view, from the true state):
foot-obstacle collisions and clearance, inclination errors, executed footholds."""

from __future__ import annotations

import math

import numpy as np

from lola.geometry.polygon import ConvexPolygon
from lola.robot.parameters import ANKLE_HEIGHT_M, FOOT_OUTLINE_M


def foot_polygon(x_m: float, y_m: float, yaw_rad: float) -> ConvexPolygon:
    """The foot outline (heel part and toe) on the ground at a sole pose."""
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    R = np.array([[c, -s], [s, c]])
    return ConvexPolygon(FOOT_OUTLINE_M @ R.T + np.array([x_m, y_m]))


def box_footprint(center_m, size_m, yaw_deg: float) -> ConvexPolygon:
    """The ground footprint of a box obstacle."""
    hx, hy = 0.5 * size_m[0], 0.5 * size_m[1]
    c, s = math.cos(math.radians(yaw_deg)), math.sin(math.radians(yaw_deg))
    R = np.array([[c, -s], [s, c]])
    corners = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]]) @ R.T
    return ConvexPolygon(corners + np.asarray(center_m[:2], dtype=float))


def polygon_clearance_m(a: ConvexPolygon, b: ConvexPolygon) -> float:
    """Signed distance between two convex polygons (m): the distance when apart (the closest
    points of disjoint convex polygons include a vertex of one of them), minus the
    penetration depth when they overlap (the smallest translation that separates them, by
    the separating-axis theorem over both polygons' edge normals)."""
    inter = a.intersection(b)
    if inter is not None and inter.area > 1e-12:
        depth = math.inf
        for n in np.vstack([a.A, b.A]):
            pa, pb = a.vertices @ n, b.vertices @ n
            depth = min(depth, pa.max() - pb.min(), pb.max() - pa.min())
        return -float(depth)
    return float(min([max(b.signed_distance(v), 0.0) for v in a.vertices]
                     + [max(a.signed_distance(v), 0.0) for v in b.vertices]))


def foot_obstacle_contacts(times_s, soles: dict, footprints: list[ConvexPolygon],
                           heights_m: list[float], ground_clearance_m: float = 0.001,
                           bottoms_m: list[float] | None = None,
                           foot_height_m: float = ANKLE_HEIGHT_M):
    """Per foot and sample, clearance between the foot outline and each obstacle footprint,
    counted only while the foot is at the obstacle's height: the sole lower than its top
    (heights_m) and the foot's top (sole + foot_height_m) higher than its bottom (bottoms_m,
    default 0: on the ground). Then an overlap means the foot is inside the box: a
    collision, on the ground or in the swing; under a raised obstacle it is none.

    soles: {side: (n, 6) [x, y, z, roll, pitch, yaw]}. ground_clearance_m: overlaps smaller
    than this are not counted (numerical contact). Returns (min clearance (m), collisions:
    list of {"foot", "t_s", "obstacle", "overlap_m"}, one per contiguous overlap).
    """
    bottoms_m = [0.0] * len(heights_m) if bottoms_m is None else bottoms_m
    min_clear = math.inf
    collisions = []
    for side, arr in soles.items():
        arr = np.asarray(arr)
        in_collision = False
        for i, row in enumerate(arr):
            fp = foot_polygon(row[0], row[1], row[5])
            for j, (ob, h, b) in enumerate(zip(footprints, heights_m, bottoms_m)):
                if row[2] > h or row[2] + foot_height_m < b:
                    continue
                c = polygon_clearance_m(fp, ob)
                min_clear = min(min_clear, c)
                if c < -ground_clearance_m:
                    if not in_collision:
                        collisions.append({"foot": side, "t_s": float(times_s[i]),
                                           "obstacle": j, "overlap_m": -c})
                    in_collision = True
                    break
            else:
                in_collision = False
    return (None if min_clear == math.inf else float(min_clear)), collisions
