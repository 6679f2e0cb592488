"""The vision system's model E against the scenario's true geometry (paper 4.2), for
``experiments/perception_check.py``; for evaluation only (the controller never sees this).

The true camera-facing surface points of a frame are the depth image back-projected from
the plant's true camera pose; a point belongs to the true object it lies on (within
``ON_SURFACE_M``). Per frame: each in-range obstacle's coverage (the share of its
camera-facing points, MAX_INCIDENCE_DEG, inside E's SSVs, by the project's SSV distance;
``coverage_all`` of all its points), the missed obstacles (seen, but with no
detected obstacle covering any of its points), the false obstacles (a detected one whose
centre is on no true object), the volume of the detected obstacles on the seen objects
against those objects' true volume (the overhead of the conservative fit), each
platform's surface corner errors.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np

from lola.geometry.ssv import PointSSV, pack_ssvs
from lola.world.environment import EnvironmentModel

#: A back-projected point lies on a true object when this close to its surface [m].
ON_SURFACE_M = 0.004
#: An obstacle counts as seen in a frame with at least this many of its points.
MIN_SEEN_POINTS = 50
#: Points sampled per obstacle for its coverage.
COVERAGE_SAMPLES = 400
#: A point counts as camera-facing when its surface's normal is within this of the
#: direction to the camera [deg]: nearer edge-on (a face seen within 10 deg of its plane)
#: a real depth sensor returns nothing, and the rendered image has a point every few
#: centimetres along it (coverage_all counts those too).
MAX_INCIDENCE_DEG = 80.0


@dataclass(frozen=True)
class TrueObject:
    """A true obstacle or platform: a box (center, size, yaw) or a vertical cylinder
    (center of its axis, radius, height)."""

    name: str
    kind: str  # "box", "cylinder" or "platform"
    center_m: np.ndarray
    size_m: np.ndarray | None = None
    yaw_rad: float = 0.0
    radius_m: float = 0.0
    height_m: float = 0.0

    def distance(self, points_W: np.ndarray) -> np.ndarray:
        """Unsigned distance [m] of points (n, 3) to the object's surface."""
        p = np.asarray(points_W, dtype=float).reshape(-1, 3) - self.center_m
        if self.kind == "cylinder":
            radial = np.hypot(p[:, 0], p[:, 1]) - self.radius_m
            vertical = np.abs(p[:, 2]) - 0.5 * self.height_m
            outside = np.hypot(np.maximum(radial, 0.0), np.maximum(vertical, 0.0))
            return np.abs(outside + np.minimum(np.maximum(radial, vertical), 0.0))
        c, s = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        local = np.column_stack([c * p[:, 0] + s * p[:, 1], -s * p[:, 0] + c * p[:, 1],
                                 p[:, 2]])
        e = np.abs(local) - 0.5 * self.size_m
        return np.abs(np.linalg.norm(np.maximum(e, 0.0), axis=1) + np.minimum(e.max(axis=1),
                                                                              0.0))

    def normals(self, points_W: np.ndarray) -> np.ndarray:
        """The outward unit normal (n, 3) of the surface at points on it."""
        p = np.asarray(points_W, dtype=float).reshape(-1, 3) - self.center_m
        if self.kind == "cylinder":
            radial = np.hypot(p[:, 0], p[:, 1])
            top = np.abs(np.abs(p[:, 2]) - 0.5 * self.height_m) < np.abs(radial - self.radius_m)
            n = np.column_stack([p[:, 0], p[:, 1], np.zeros(len(p))]) / np.maximum(
                radial, 1e-9)[:, None]
            n[top] = np.column_stack([np.zeros(top.sum()), np.zeros(top.sum()),
                                      np.sign(p[top, 2])])
            return n
        c, s = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        local = np.column_stack([c * p[:, 0] + s * p[:, 1], -s * p[:, 0] + c * p[:, 1],
                                 p[:, 2]])
        axis = np.argmax(np.abs(local) / (0.5 * self.size_m), axis=1)
        n_local = np.zeros_like(local)
        n_local[np.arange(len(p)), axis] = np.sign(local[np.arange(len(p)), axis])
        return np.column_stack([c * n_local[:, 0] - s * n_local[:, 1],
                                s * n_local[:, 0] + c * n_local[:, 1], n_local[:, 2]])

    @property
    def volume_m3(self) -> float:
        if self.kind == "cylinder":
            return math.pi * self.radius_m ** 2 * self.height_m
        return float(np.prod(self.size_m))

    def top_corners_m(self) -> np.ndarray:
        """A box's top corners (4, 3), counter-clockwise from above."""
        (sx, sy, sz), c, s = self.size_m, math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        xy = [(-sx / 2, -sy / 2), (sx / 2, -sy / 2), (sx / 2, sy / 2), (-sx / 2, sy / 2)]
        return np.array([[self.center_m[0] + c * x - s * y, self.center_m[1] + s * x + c * y,
                          self.center_m[2] + sz / 2] for x, y in xy])


def true_objects(scenario, t_s: float = 0.0) -> list[TrueObject]:
    """The scenario's boxes (where their moves have them at ``t_s``), cylinders and
    platforms."""
    from lola.world.obstacle_motion import center_at

    out = []
    for o in scenario.obstacles:
        c, _ = center_at(o.center_m, o.moves, t_s)
        out.append(TrueObject(o.name, "box", np.asarray(c, dtype=float),
                              np.asarray(o.size_m, dtype=float), math.radians(o.yaw_deg)))
    for c in scenario.cylinders:
        out.append(TrueObject(c.name, "cylinder", np.asarray(c.center_m, dtype=float),
                              radius_m=c.radius_m, height_m=c.height_m))
    for p in scenario.platforms:
        out.append(TrueObject(p.name, "platform", np.asarray(p.center_m, dtype=float),
                              np.asarray(p.size_m, dtype=float), math.radians(p.yaw_deg)))
    return out


def rounded_box_volume_m3(size_m, radius_m: float) -> float:
    """The volume of a box grown by ``radius_m`` with rounded edges (an SSV box)."""
    a, b, c = (float(v) for v in size_m)
    r = float(radius_m)
    return (a * b * c + 2 * r * (a * b + b * c + c * a) + math.pi * r * r * (a + b + c)
            + 4.0 / 3.0 * math.pi * r ** 3)


def evaluate_frame(points_W: np.ndarray, objects: list[TrueObject], env: EnvironmentModel,
                   tracks, rng: np.random.Generator,
                   camera_W: np.ndarray | None = None) -> dict:
    """One frame's metrics (module docstring): ``points_W`` the true back-projected cloud,
    ``env`` the vision system's E, ``tracks`` the tracker's tracks, ``camera_W`` the
    camera's position (for the camera-facing points: MAX_INCIDENCE_DEG; None: all)."""
    if len(points_W) and objects:
        d = np.array([o.distance(points_W) for o in objects])
        nearest, which = d.min(axis=0), d.argmin(axis=0)
    else:
        nearest, which = np.zeros(0), np.zeros(0, dtype=int)
    def reach_m(t) -> float:  # a track is on an object when its centre is this close
        return 0.5 * float(np.hypot(*t.box.size_m[:2])) + 0.1

    obstacles = [t for t in tracks if t.surface is None]
    per_object, seen_volume, matched = [], 0.0, set()
    for k, o in enumerate(objects):
        pts = points_W[(nearest < ON_SURFACE_M) & (which == k)]
        if o.kind == "platform" or len(pts) < MIN_SEEN_POINTS:
            continue
        seen_volume += o.volume_m3
        matched.update(t.id for t in obstacles
                       if float(o.distance(t.box.center_m[None])[0]) <= reach_m(t))
        facing = np.ones(len(pts), dtype=bool)
        if camera_W is not None:
            ray = np.asarray(camera_W, dtype=float) - pts
            ray /= np.linalg.norm(ray, axis=1)[:, None]
            facing = np.sum(o.normals(pts) * ray, axis=1) >= math.cos(
                math.radians(MAX_INCIDENCE_DEG))
        pick = rng.choice(len(pts), size=min(COVERAGE_SAMPLES, len(pts)), replace=False)
        if env.obstacles:
            inside = np.array([env.min_distance(pack_ssvs([PointSSV(p, 0.0)]))[0] <= 0.0
                               for p in pts[pick]])
        else:
            inside = np.zeros(len(pick), dtype=bool)
        f = facing[pick]
        per_object.append({"name": o.name, "seen_points": int(len(pts)),
                           "coverage": float(inside[f].mean()) if f.any() else 1.0,
                           "coverage_all": float(inside.mean())})
    detected_volume = sum(rounded_box_volume_m3(t.box.size_m, t.margin_m)
                          for t in obstacles if t.id in matched)
    false = [t.id for t in obstacles if not objects or min(
        float(o.distance(t.box.center_m[None])[0]) for o in objects) > reach_m(t)]
    surfaces = []
    for o in objects:
        if o.kind != "platform":
            continue
        truth = o.top_corners_m()
        best = None
        for s in env.surfaces:
            errors = [float(np.min(np.linalg.norm(s.corners_m - c, axis=1))) for c in truth]
            if best is None or max(errors) < max(best):
                best = errors
        surfaces.append({"name": o.name, "detected": best is not None,
                         "corner_errors_m": best})
    covered = [o["coverage"] for o in per_object]
    return {
        "obstacles": per_object,
        "min_coverage": min(covered) if covered else None,
        "missed": [o["name"] for o in per_object if o["coverage"] == 0.0],
        "false_obstacles": false,
        "volume_overhead": (detected_volume / seen_volume - 1.0) if seen_volume > 0 else None,
        "surfaces": surfaces,
    }
