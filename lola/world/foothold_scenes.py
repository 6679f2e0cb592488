"""Random scenes for the safe-foothold geometry (paper 6.1, 6.2): a stance foot (random
position, yaw and swing side), random obstacles around it (spheres, capsules, triangles and
boxes as SSVs of an environment model; some tall enough to cast a shadow, some overlapping
each other and the kinematic limits), the invalid area of the next foothold, a valid ideal
foothold x_id and an invalid requested foothold x_m = x_id + dx (:func:`make_scene`)."""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np

from lola.geometry.foothold_reference import halfplane_arrays, valid_points
from lola.geometry.ground import InvalidArea, foot_outline_world, invalid_area, ssv_ground_polygon
from lola.geometry.polygon import ConvexPolygon
from lola.geometry.ssv import SSV, LineSSV, PointSSV, TriangleSSV
from lola.robot.parameters import MAX_STEP_YAW_RAD
from lola.world.environment import EnvironmentModel, Obstacle, box_obstacle

#: Obstacle kinds of the random scenes.
KINDS = ("sphere", "capsule", "triangle", "box")


@dataclass
class Scene:
    """One benchmark scene (world ground plane, metres)."""

    index: int
    stance_xy: np.ndarray
    stance_yaw_rad: float
    swing_side: str
    foot_yaw_rad: float
    ssvs: list[SSV]
    kinds: list[str]
    env: EnvironmentModel
    area: InvalidArea
    search: ConvexPolygon
    invalid: list[ConvexPolygon]
    x_ideal: np.ndarray
    x_requested: np.ndarray

    @property
    def n_obstacles(self) -> int:
        return len(self.kinds)


def _rot2(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s], [s, c]])


def _random_obstacle(rng: np.random.Generator, kind: str, centre_xy: np.ndarray,
                     obj_id: int) -> list[SSV]:
    """SSVs of one random obstacle near ``centre_xy`` (world, m)."""
    cx, cy = centre_xy
    if kind == "sphere":
        r = rng.uniform(0.01, 0.045)
        return [PointSSV([cx, cy, rng.uniform(r, 0.22)], r)]
    if kind == "capsule":
        r = rng.uniform(0.005, 0.03)
        length = rng.uniform(0.03, 0.22)
        th = rng.uniform(-math.pi, math.pi)
        d = 0.5 * length * np.array([math.cos(th), math.sin(th)])
        za, zb = rng.uniform(r, 0.25, 2)
        return [LineSSV([cx - d[0], cy - d[1], za], [cx + d[0], cy + d[1], zb], r)]
    if kind == "triangle":
        r = rng.uniform(0.0, 0.015)
        while True:
            pts = np.column_stack((centre_xy + rng.uniform(-0.08, 0.08, (3, 2)),
                                   rng.uniform(0.0, 0.2, 3)))
            try:
                return [TriangleSSV(pts[0], pts[1], pts[2], r)]
            except ValueError:
                continue
    if kind == "box":
        size = [rng.uniform(0.03, 0.15), rng.uniform(0.03, 0.15), rng.uniform(0.02, 0.25)]
        ob = box_obstacle(obj_id, [cx, cy, 0.5 * size[2]], size, rng.uniform(-math.pi, math.pi),
                          0.0, solid=False)
        return list(ob.ssvs)
    raise ValueError(f"unknown obstacle kind {kind!r}")


def make_scene(rng: np.random.Generator, n_obstacles: int, index: int,
               max_tries: int = 200) -> tuple[Scene, int]:
    """A random scene with ``n_obstacles`` obstacles and a non-empty valid area; returns
    (scene, number of rejected draws)."""
    rejected = 0
    for _ in range(max_tries):
        stance = rng.uniform(-1.0, 1.0, 2)
        stance_yaw = float(rng.uniform(-math.pi, math.pi))
        side = "left" if rng.random() < 0.5 else "right"
        sgn = 1.0 if side == "left" else -1.0
        foot_yaw = stance_yaw + float(rng.uniform(-MAX_STEP_YAW_RAD, MAX_STEP_YAW_RAD))
        R = _rot2(stance_yaw)
        stance_foot = ConvexPolygon(foot_outline_world(stance, stance_yaw))
        ssvs: list[SSV] = []
        kinds: list[str] = []
        env = EnvironmentModel()
        for o in range(n_obstacles):
            for _attempt in range(50):
                kind = KINDS[int(rng.integers(len(KINDS)))]
                local = np.array([rng.uniform(-0.3, 0.5), sgn * rng.uniform(0.05, 0.5)])
                obst = _random_obstacle(rng, kind, R @ local + stance, o)
                # the robot stands on the stance foot: no obstacle may overlap it
                if all(stance_foot.intersection(ssv_ground_polygon(s)) is None for s in obst):
                    ssvs.extend(obst)
                    kinds.append(kind)
                    # E: a box is one convex obstacle (box_obstacle flags it), the others
                    # one SSV each
                    env.add_obstacle(Obstacle(o, tuple(obst), kind, convex=kind == "box"))
                    break
        area = invalid_area(stance, stance_yaw, side, foot_yaw, ssvs)
        search = area.search_area
        invalid = list(area.all)
        sA, sb = search.A, search.b
        A, b, _ = halfplane_arrays(area.all_vertices)
        # ideal foothold: a random valid point of the reachable polygon
        reach = area.reachable_vertices
        lo, hi = reach.min(axis=0), reach.max(axis=0)
        cand = rng.uniform(lo, hi, (400, 2))
        inside_reach = np.all(cand @ area.reachable.A.T - area.reachable.b < -1e-6, axis=1)
        cand = cand[inside_reach]
        ok = valid_points(cand, sA, sb, A, b, tol=-1e-6)  # strictly valid (margin 1 um)
        if not np.any(ok):
            rejected += 1
            continue
        x_id = cand[np.flatnonzero(ok)[0]]
        # requested foothold: x_id moved by up to 0.25 m, invalid
        x_req = None
        for _k in range(200):
            rad = 0.25 * math.sqrt(rng.random())
            th = rng.uniform(-math.pi, math.pi)
            q = x_id + rad * np.array([math.cos(th), math.sin(th)])
            if not valid_points(q[None], sA, sb, A, b, tol=-1e-6)[0]:
                x_req = q
                break
        if x_req is None:
            rejected += 1
            continue
        return Scene(index, stance, stance_yaw, side, foot_yaw, ssvs, kinds, env, area, search,
                     invalid, x_id, x_req), rejected
    raise RuntimeError(f"no valid scene with {n_obstacles} obstacles in {max_tries} draws")


def make_scenes(rng: np.random.Generator, n_scenes: int, obstacles: int | tuple[int, int]
                ) -> tuple[list[Scene], int]:
    """``n_scenes`` scenes of :func:`make_scene` with ``obstacles`` obstacles each, or a
    number drawn uniformly from ``obstacles`` = (lo, hi) (inclusive) for each; returns
    (scenes, rejected draws)."""
    scenes, rejected = [], 0
    for i in range(n_scenes):
        if isinstance(obstacles, tuple):
            k = int(rng.integers(obstacles[0], obstacles[1] + 1))
        else:
            k = obstacles
        sc, rej = make_scene(rng, k, i)
        scenes.append(sc)
        rejected += rej
    return scenes, rejected
