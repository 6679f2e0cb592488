"""Evaluation of a push-recovery run (the experimenter's view, from the true state):
robot-obstacle collisions and clearance (SceneGraph's geometry queries), and the ground
polygons of feet and boxes for the commanded footholds.

Platforms (scenario ``platforms``) are measured like obstacles, except that a foot on a
platform's top is contact, not a collision (:func:`robot_obstacle_contacts`)."""

from __future__ import annotations

import math

import numpy as np

from lola.geometry.polygon import ConvexPolygon
from lola.robot.model import robot_geometry_ids
from lola.robot.parameters import FOOT_BODIES, FOOT_OUTLINE_M, TOE_BODIES

#: The bodies that may stand on a platform: the feet (heel part) and the toes.
STANDING_BODIES = frozenset(FOOT_BODIES.values()) | frozenset(TOE_BODIES.values())
#: A foot geometry meets a platform through its top when the direction from the geometry
#: to the platform (the signed distance's ``nhat_BA_W``) is within this angle of straight
#: down.
PLATFORM_TOP_MAX_TILT_DEG = 45.0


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


def cylinder_footprint(center_m, radius_m: float, n_sides: int = 16) -> ConvexPolygon:
    """The ground footprint of a vertical cylinder: the regular n_sides-gon around its
    circle (inradius radius_m: it contains the circle)."""
    R = radius_m / math.cos(math.pi / n_sides)
    a = 2.0 * math.pi * (np.arange(n_sides) + 0.5) / n_sides
    return ConvexPolygon(np.column_stack([np.cos(a), np.sin(a)]) * R
                         + np.asarray(center_m[:2], dtype=float))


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


def obstacle_geometry_ids(plant, inspector, names) -> list:
    """The GeometryId of each named obstacle's collision geometry (not the robot's: on the
    world body, or on a moving obstacle's body), in the order of names; ValueError if one
    is missing."""
    from pydrake.geometry import Role

    robot = robot_geometry_ids(plant, inspector)
    others = {inspector.GetName(g).split("::")[-1]: g  # unscoped, as the scenario names it
              for g in inspector.GetAllGeometryIds(Role.kProximity)
              if g not in robot}
    missing = [n for n in names if n not in others]
    if missing:
        raise ValueError(f"no obstacle collision geometry named {missing}")
    return [others[n] for n in names]


def robot_obstacle_contacts(diagram, plant, obstacle_names, times_s, positions,
                            penetration_tolerance_m: float = 0.001, platform_names=()):
    """Signed distance (m) between every robot collision geometry and each obstacle's, from
    SceneGraph's geometry queries at each sample's plant positions (the true state).

    diagram: the Diagram holding plant and its SceneGraph (a fresh context of it is used).
    obstacle_names: the obstacles' geometry names (as registered on the world body).
    positions: (n, nq) plant positions at times_s. penetration_tolerance_m: penetrations
    up to this are not counted (numerical contact). Returns (min clearance (m) or None,
    the body at it or None, collisions: list of {"body", "t_s", "obstacle" (index),
    "obstacle_name", "overlap_m" (the deepest penetration of the contact)}, one per body,
    obstacle and contiguous run of samples in penetration).

    platform_names: the platforms' geometry names; they are measured like obstacles (their
    index in "obstacle" follows the obstacles': ``len(obstacle_names) + k``), except for
    the feet's geometries (sole contact points and SSVs of the STANDING_BODIES) at a
    platform's top: a pair of a foot geometry and a platform whose direction from the
    geometry to the platform (from the signed distance's ``nhat_BA_W``) is within
    PLATFORM_TOP_MAX_TILT_DEG of straight down is standing on the platform, neither a
    collision nor a clearance (at any depth while the top is the nearest way out). A foot
    pressed into a platform's side (a direction nearer the horizontal) is a collision, and
    so is any other body (a shin, a hand) in a platform, from any side.
    """
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    query_port = plant.get_geometry_query_input_port()
    inspector = query_port.Eval(plant_context).inspector()
    robot = robot_geometry_ids(plant, inspector)
    names = list(obstacle_names) + list(platform_names)
    obstacles = obstacle_geometry_ids(plant, inspector, names)
    n_obstacles = len(obstacle_names)
    # (index, obstacle geometry, robot geometry, whether a top contact is standing on it)
    pairs = [(j, g_o, g_r, j >= n_obstacles and robot[g_r] in STANDING_BODIES)
             for j, g_o in enumerate(obstacles) for g_r in robot]
    max_nz_down = -math.cos(math.radians(PLATFORM_TOP_MAX_TILT_DEG))
    min_clear, min_body = math.inf, None
    collisions = []
    open_contacts: dict = {}  # (body, obstacle) -> its entry in collisions
    for t, q in zip(times_s, positions):
        plant.SetPositions(plant_context, q)
        query = query_port.Eval(plant_context)
        depth: dict = {}
        for j, g_o, g_r, may_stand in pairs:
            pair = query.ComputeSignedDistancePairClosestPoints(g_o, g_r)
            # nhat_BA_W points from B to A; Drake may return the pair as (robot, platform)
            if may_stand and (pair.nhat_BA_W[2] if pair.id_A == g_o
                              else -pair.nhat_BA_W[2]) <= max_nz_down:
                continue  # a foot above (or on) a platform's top
            d = pair.distance
            if d < min_clear:
                min_clear, min_body = d, robot[g_r]
            if d < -penetration_tolerance_m:
                key = (robot[g_r], j)
                depth[key] = max(depth.get(key, 0.0), -d)
        for key in list(open_contacts):
            if key not in depth:
                del open_contacts[key]
        for key, overlap in depth.items():
            entry = open_contacts.get(key)
            if entry is None:
                entry = {"body": key[0], "t_s": float(t), "obstacle": key[1],
                         "obstacle_name": names[key[1]], "overlap_m": 0.0}
                collisions.append(entry)
                open_contacts[key] = entry
            entry["overlap_m"] = max(entry["overlap_m"], float(overlap))
    if min_clear == math.inf:
        return None, None, collisions
    return float(min_clear), min_body, collisions
