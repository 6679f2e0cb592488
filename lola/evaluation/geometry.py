"""Evaluation of a push-recovery run (the experimenter's view, from the true state):
robot-obstacle collisions and clearance (SceneGraph's geometry queries), and the ground
polygons of feet and boxes for the commanded footholds."""

from __future__ import annotations

import math

import numpy as np

from lola.geometry.polygon import ConvexPolygon
from lola.robot.parameters import FOOT_OUTLINE_M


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


def robot_geometry_ids(plant, inspector) -> dict:
    """{GeometryId: body name} of every proximity (collision) geometry of the robot: those
    not on the world body (the world holds the ground and the obstacles)."""
    from pydrake.geometry import Role

    world = plant.world_body().index()
    out = {}
    for g in inspector.GetAllGeometryIds(Role.kProximity):
        body = plant.GetBodyFromFrameId(inspector.GetFrameId(g))
        if body.index() != world:
            out[g] = body.name()
    return out


def obstacle_geometry_ids(plant, inspector, names) -> list:
    """The GeometryId of each named obstacle's collision geometry on the world body, in the
    order of names; ValueError if one is missing."""
    from pydrake.geometry import Role

    world_frame = plant.GetBodyFrameIdOrThrow(plant.world_body().index())
    on_world = {inspector.GetName(g): g
                for g in inspector.GetGeometries(world_frame, Role.kProximity)}
    missing = [n for n in names if n not in on_world]
    if missing:
        raise ValueError(f"no collision geometry on the world body named {missing}")
    return [on_world[n] for n in names]


def robot_obstacle_contacts(diagram, plant, obstacle_names, times_s, positions,
                            penetration_tolerance_m: float = 0.001):
    """Signed distance (m) between every robot collision geometry and each obstacle's, from
    SceneGraph's geometry queries at each sample's plant positions (the true state).

    diagram: the Diagram holding plant and its SceneGraph (a fresh context of it is used).
    obstacle_names: the obstacles' geometry names (as registered on the world body).
    positions: (n, nq) plant positions at times_s. penetration_tolerance_m: penetrations
    up to this are not counted (numerical contact). Returns (min clearance (m) or None,
    the body at it or None, collisions: list of {"body", "t_s", "obstacle" (index),
    "obstacle_name", "overlap_m" (the deepest penetration of the contact)}, one per body,
    obstacle and contiguous run of samples in penetration).
    """
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    query_port = plant.get_geometry_query_input_port()
    inspector = query_port.Eval(plant_context).inspector()
    robot = robot_geometry_ids(plant, inspector)
    obstacles = obstacle_geometry_ids(plant, inspector, obstacle_names)
    pairs = [(j, g_o, g_r) for j, g_o in enumerate(obstacles) for g_r in robot]
    min_clear, min_body = math.inf, None
    collisions = []
    open_contacts: dict = {}  # (body, obstacle) -> its entry in collisions
    for t, q in zip(times_s, positions):
        plant.SetPositions(plant_context, q)
        query = query_port.Eval(plant_context)
        depth: dict = {}
        for j, g_o, g_r in pairs:
            d = query.ComputeSignedDistancePairClosestPoints(g_o, g_r).distance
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
                         "obstacle_name": obstacle_names[key[1]], "overlap_m": 0.0}
                collisions.append(entry)
                open_contacts[key] = entry
            entry["overlap_m"] = max(entry["overlap_m"], float(overlap))
    if min_clear == math.inf:
        return None, None, collisions
    return float(min_clear), min_body, collisions
