"""Obstacles and surfaces tracked over frames (paper 4.2, 6.4): stable ids, a moved
obstacle's model following it, a vanished one removed only when its place is in view and
seen free, and no change near the next step.

Each frame's clusters (:func:`lola.perception.detection.detect_obstacles`) are matched to
the track whose ground rectangle they overlap (grown by ``match_gap_m``; of several, the
nearest: tracks are never merged, since one box around two objects would wall off the
space between them). A matched track takes the cluster's model
when the cluster was seen whole (none of its pixels at the image's border, at the far
range or next to a nearer surface that may hide part of it: :meth:`CameraView.complete`);
otherwise its model bounds both its old box and the new points (a partial view only grows
it; unchanged when the new points lie inside it). A cluster that matches no track is a new track. A track no cluster matched is
removed after ``remove_after_frames`` frames in which its place was in view and the camera
saw beyond it (:meth:`CameraView.seen_free`); out of view it is kept as it was. Tracks
within ``no_update_radius_m`` of the given points (the stance foot and the next foothold:
paper 6.4, E does not change under a step being executed) are neither changed nor
removed.

The environment model E of the tracks (:meth:`ObstacleTracker.environment`): a track's
obstacle ``vision{id}`` (a platform's surface ``vision{id}`` above its side walls
``vision{id}.sides``), kept up to date track by track, so that its version counts the
changes.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
import math

import numpy as np

from lola.perception.depth_cloud import CameraIntrinsics
from lola.perception.detection import (
    Detection, DetectionConfig, box_and_surface, obstacle_of)
from lola.perception.ssv_fit import FittedBox
from lola.world.environment import EnvironmentModel, Obstacle, SteppableSurface

__all__ = ["CameraView", "ObstacleTracker", "Track", "TrackerConfig", "box_corners"]


@dataclass(frozen=True)
class TrackerConfig:
    """match_gap_m: a cluster and a track match when their ground rectangles, each grown by
    this, overlap. remove_after_frames: frames a track's place must be seen free before
    it is removed. free_tolerance_m: the camera sees past a point when its pixel's depth
    exceeds the point's by this. occlusion_m, border_px: a cluster is seen whole when no
    pixel of another cluster within ``border_px`` of one of its own is nearer by more
    than ``occlusion_m``
    and none of its pixels is that close to the image's border. no_update_radius_m: the
    no-update zone's radius around each given point (the feet). min_change_m: a track
    takes a new model only when one of its box's corners moves by more than this (E
    stays the same object while nothing changed); at most half the track's SSV radius,
    so that the model kept still covers every point of the one not taken (all within
    this of the kept box)."""

    match_gap_m: float = 0.05
    remove_after_frames: int = 2
    free_tolerance_m: float = 0.05
    occlusion_m: float = 0.10
    border_px: int = 2
    no_update_radius_m: float = 0.35
    min_change_m: float = 0.005


def box_corners(box: FittedBox) -> np.ndarray:
    """The 8 corners (8, 3) of a box in W."""
    c, s = math.cos(box.yaw_rad), math.sin(box.yaw_rad)
    hx, hy, hz = 0.5 * np.asarray(box.size_m, dtype=float)
    out = []
    for sz in (-1.0, 1.0):
        for sx, sy in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
            x, y = sx * hx, sy * hy
            out.append([box.center_m[0] + c * x - s * y, box.center_m[1] + s * x + c * y,
                        box.center_m[2] + sz * hz])
    return np.array(out)


def _rectangles_overlap(a: FittedBox, b: FittedBox, gap_m: float, ra=None, rb=None) -> bool:
    """Whether the ground rectangles of two boxes, each grown by ``gap_m``, overlap
    (separating axes: the 4 edge normals); ``ra``, ``rb``: their corners if known."""
    ra = box_corners(a)[:4, :2] if ra is None else ra
    rb = box_corners(b)[:4, :2] if rb is None else rb
    for yaw in (a.yaw_rad, a.yaw_rad + 0.5 * math.pi, b.yaw_rad, b.yaw_rad + 0.5 * math.pi):
        n = np.array([math.cos(yaw), math.sin(yaw)])
        pa, pb = ra @ n, rb @ n
        if pa.max() + gap_m < pb.min() - gap_m or pb.max() + gap_m < pa.min() - gap_m:
            return False
    return True


def _distance_to_rectangle(box: FittedBox, xy: np.ndarray) -> np.ndarray:
    """Ground-plane distance [m] of points (k, 2) to a box's rectangle (0 inside)."""
    c, s = math.cos(box.yaw_rad), math.sin(box.yaw_rad)
    d = np.asarray(xy, dtype=float).reshape(-1, 2) - box.center_m[:2]
    u = np.abs(d[:, 0] * c + d[:, 1] * s) - 0.5 * box.size_m[0]
    v = np.abs(-d[:, 0] * s + d[:, 1] * c) - 0.5 * box.size_m[1]
    return np.hypot(np.maximum(u, 0.0), np.maximum(v, 0.0))


def _distance_to_box(box: FittedBox, points_W: np.ndarray) -> np.ndarray:
    """Distance [m] of points (k, 3) outside a box (0 inside)."""
    p = np.asarray(points_W, dtype=float).reshape(-1, 3)
    ground = _distance_to_rectangle(box, p[:, :2])
    dz = np.maximum(np.abs(p[:, 2] - box.center_m[2]) - 0.5 * box.size_m[2], 0.0)
    return np.hypot(ground, dz)


class CameraView:
    """One depth frame with its camera: which points it sees, sees past, or sees whole."""

    def __init__(self, depth_m: np.ndarray, intrinsics: CameraIntrinsics, X_WC: np.ndarray,
                 range_m: tuple[float, float]):
        d = np.asarray(depth_m, dtype=np.float64)
        self.depth = d[:, :, 0] if d.ndim == 3 else d
        self.intrinsics = intrinsics
        self.X_WC = np.asarray(X_WC, dtype=float)
        self.range_m = (float(range_m[0]), float(range_m[1]))
        self._labels = np.full(self.depth.shape, -1, dtype=np.int64)
        self._clusters: list[np.ndarray] = []

    def project(self, points_W: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(u, v, z): each point's pixel column and row (ints, may lie outside the image)
        and depth along the optical axis [m]."""
        p = np.asarray(points_W, dtype=float).reshape(-1, 3)
        R, t = self.X_WC[:3, :3], self.X_WC[:3, 3]
        p_C = (p - t) @ R
        z = p_C[:, 2]
        i = self.intrinsics
        with np.errstate(divide="ignore", invalid="ignore"):
            u = np.floor(p_C[:, 0] * i.fx / z + i.cx + 0.5)
            v = np.floor(p_C[:, 1] * i.fy / z + i.cy + 0.5)
        bad = ~(z > 0.0) | ~np.isfinite(u) | ~np.isfinite(v)
        u[bad], v[bad] = -1, -1
        return u.astype(np.int64), v.astype(np.int64), z

    def in_view(self, points_W: np.ndarray) -> np.ndarray:
        """Whether each point lies inside the image and the depth range."""
        u, v, z = self.project(points_W)
        i = self.intrinsics
        return ((u >= 0) & (u < i.width) & (v >= 0) & (v < i.height)
                & (z >= self.range_m[0]) & (z <= self.range_m[1]))

    def seen_free(self, points_W: np.ndarray, tolerance_m: float) -> np.ndarray:
        """Whether the camera sees past each point: in view, and its pixel's depth beyond
        the point's by ``tolerance_m`` (no return within range counts as beyond; a dropout,
        depth 0, does not)."""
        u, v, z = self.project(points_W)
        ok = self.in_view(points_W)
        out = np.zeros(len(z), dtype=bool)
        d = self.depth[v[ok], u[ok]]
        with np.errstate(invalid="ignore"):
            out[ok] = (d > z[ok] + tolerance_m) | ((~np.isfinite(d)) & ~np.isnan(d))
        return out

    def label_clusters(self, cluster_pixels) -> None:
        """Mark each cluster's pixels (flat indices) for :meth:`complete`."""
        self._clusters = [np.asarray(p, dtype=np.int64) for p in cluster_pixels]
        labels = np.full(self.depth.size, -1, dtype=np.int64)
        for k, pixels in enumerate(self._clusters):
            labels[pixels] = k
        self._labels = labels.reshape(self.depth.shape)

    def complete(self, k: int, occlusion_m: float, border_px: int) -> bool:
        """Whether cluster ``k`` of :meth:`label_clusters` was seen whole: none of its
        pixels near the image's border or at the far range, none next to a nearer pixel of
        another cluster (which may hide part of it)."""
        i = self.intrinsics
        v, u = np.divmod(self._clusters[k], i.width)
        if len(u) == 0:
            return False
        if (u.min() < border_px or v.min() < border_px or u.max() >= i.width - border_px
                or v.max() >= i.height - border_px):
            return False
        d = self.depth[v, u]
        if np.any(d >= self.range_m[1] - occlusion_m):
            return False
        v0, v1 = v.min() - border_px, v.max() + border_px + 1
        u0, u1 = u.min() - border_px, u.max() + border_px + 1
        lab = self._labels[v0:v1, u0:u1]
        others = np.where((lab >= 0) & (lab != k), self.depth[v0:v1, u0:u1], np.inf)
        nearest = _window_minimum(others, border_px)[v - v0, u - u0]
        return not np.any(nearest < d - occlusion_m)


@dataclass(frozen=True)
class Track:
    """A tracked obstacle: its stable id, model (obstacle, box, surface or None), the
    frame it was last updated in, how many frames running its place was seen free and
    its SSV radius [m]."""

    id: int
    obstacle: Obstacle | None
    box: FittedBox
    surface: SteppableSurface | None
    updated_frame: int
    free_frames: int = 0
    margin_m: float = 0.02


class ObstacleTracker:
    """The tracks over frames (module docstring)."""

    def __init__(self, config: TrackerConfig | None = None,
                 detection: DetectionConfig | None = None):
        self.config = TrackerConfig() if config is None else config
        self.detection = DetectionConfig() if detection is None else detection
        if not 0.0 <= self.config.min_change_m <= 0.5 * self.detection.margin_m:
            raise ValueError(f"min_change_m ({self.config.min_change_m}) must be in [0, half "
                             f"the detection's margin_m ({self.detection.margin_m})]")
        self._tracks: dict[int, Track] = {}
        self._next_id = 0
        self.frame = 0
        self._env = EnvironmentModel()

    def __deepcopy__(self, memo):
        # Drake copies abstract state at each update: tracks and models are immutable
        other = ObstacleTracker.__new__(ObstacleTracker)
        other.__dict__.update(self.__dict__)
        other._tracks = dict(self._tracks)
        other._env = self._env.copy()
        return other

    @property
    def tracks(self) -> tuple[Track, ...]:
        return tuple(self._tracks.values())

    def _model(self, track_id: int, points_W: np.ndarray, frame: int,
               margin_m: float) -> Track:
        """The track of these points (its obstacle None: built by _put when taken)."""
        box, surface = box_and_surface(points_W, f"vision{track_id}", self.detection)
        return Track(track_id, None, box, surface, frame, margin_m=margin_m)

    def _detected(self, track_id: int, detection: Detection, k: int) -> Track:
        """The track of cluster ``k`` as detected (its obstacle None)."""
        s = detection.surfaces[k] if detection.surfaces else None
        if s is not None:
            s = SteppableSurface(f"vision{track_id}", s.corners_m, s.normal, s.name,
                                 s.edge_radius_m)
        margin = detection.margins_m[k] if detection.margins_m else self.detection.margin_m
        return Track(track_id, None, detection.boxes[k], s, self.frame, margin_m=margin)

    def _put(self, track: Track) -> None:
        """Set a track, in the tracks and in E (a model within min_change_m of the old
        one is not taken)."""
        old = self._tracks.get(track.id)
        if old is not None:
            moved = np.max(np.linalg.norm(box_corners(old.box) - box_corners(track.box),
                                          axis=1))
            if moved <= self._tolerance_m(old) and (old.surface is None) == (
                    track.surface is None) and track.margin_m <= old.margin_m:
                self._tracks[track.id] = replace(old, updated_frame=track.updated_frame,
                                                 free_frames=0)
                return
            self._drop(old.id)
        track = replace(track, obstacle=obstacle_of(track.box, track.surface,
                                                    f"vision{track.id}", track.margin_m))
        self._tracks[track.id] = track
        self._env.add_obstacle(track.obstacle)
        if track.surface is not None:
            self._env.add_surface(track.surface)

    def _tolerance_m(self, track: Track) -> float:
        """How far a new view may lie outside a track's box and leave it as it is."""
        return min(self.config.min_change_m, 0.5 * track.margin_m)

    def _drop(self, track_id: int) -> Track:
        track = self._tracks.pop(track_id)
        self._env.remove_obstacle(track.obstacle.id)
        if track.surface is not None:
            self._env.remove_surface(track.surface.id)
        return track

    def _frozen(self, track: Track, keep_xy: np.ndarray) -> bool:
        return len(keep_xy) > 0 and bool(np.any(
            _distance_to_rectangle(track.box, keep_xy) < self.config.no_update_radius_m))

    def update(self, detection: Detection, view: CameraView,
               keep_xy: np.ndarray | None = None) -> None:
        """Take one frame's clusters (module docstring); ``keep_xy`` (k, 2): the
        no-update zone's centres [m]."""
        cfg = self.config
        self.frame += 1
        view.label_clusters(detection.cluster_pixels)  # full-resolution pixels
        keep = np.zeros((0, 2)) if keep_xy is None else np.asarray(keep_xy, float).reshape(-1, 2)
        # clusters by the track they overlap, the nearest of several (negative: none)
        groups: dict[int, list[int]] = {}
        corners = {t.id: box_corners(t.box)[:4, :2] for t in self._tracks.values()}
        for k, box in enumerate(detection.boxes):
            rb = box_corners(box)[:4, :2]
            hits = [t for t in self._tracks.values()
                    if _rectangles_overlap(t.box, box, cfg.match_gap_m, corners[t.id], rb)]
            if not hits:
                groups.setdefault(-1 - k, []).append(k)  # a new track of its own
                continue
            nearest = min(hits, key=lambda t: float(np.hypot(*(t.box.center_m[:2]
                                                               - box.center_m[:2]))))
            groups.setdefault(nearest.id, []).append(k)
        for key, members in groups.items():
            points = [detection.cluster_points_W[k] for k in members]
            if key < 0:
                track_id, self._next_id = self._next_id, self._next_id + 1
                self._put(self._detected(track_id, detection, members[0]))
                continue
            track = self._tracks.get(key)
            if track is None or not members or self._frozen(track, keep):
                continue
            whole = all(view.complete(k, cfg.occlusion_m, cfg.border_px) for k in members)
            if not whole:
                if np.all(_distance_to_box(track.box, np.vstack(points))
                          <= self._tolerance_m(track)):
                    # a partial view inside the model: nothing new
                    self._tracks[key] = replace(track, updated_frame=self.frame, free_frames=0)
                    continue
                points.append(box_corners(track.box))
            elif len(members) == 1:  # seen whole: the detection's own model
                self._put(self._detected(key, detection, members[0]))
                continue
            margin = max(detection.margins_m[k] for k in members) if detection.margins_m \
                else self.detection.margin_m
            self._put(self._model(key, np.vstack(points), self.frame, margin))
        for track_id, track in list(self._tracks.items()):
            if track.updated_frame == self.frame or self._frozen(track, keep):
                continue
            samples = _box_samples(track.box)
            seen = view.in_view(samples)
            if seen.mean() >= 0.5 and np.all(view.seen_free(samples[seen],
                                                            cfg.free_tolerance_m)):
                track = replace(track, free_frames=track.free_frames + 1)
            else:
                track = replace(track, free_frames=0)
            if track.free_frames >= cfg.remove_after_frames:
                self._drop(track_id)
            else:
                self._tracks[track_id] = track

    def environment(self) -> EnvironmentModel:
        """E of the current tracks (a copy: its version counts the tracks' changes)."""
        return self._env.copy()


def _window_minimum(image: np.ndarray, half: int) -> np.ndarray:
    """Each pixel's minimum over the (2 half + 1)^2 window around it (edges repeated)."""
    out = np.pad(image, half, mode="edge")
    for axis in (0, 1):  # separable: the rows' minima, then the columns'
        n = out.shape[axis] - 2 * half
        m = out.take(range(0, n), axis=axis)
        for k in range(1, 2 * half + 1):
            m = np.minimum(m, out.take(range(k, k + n), axis=axis))
        out = m
    return out


def _box_samples(box: FittedBox) -> np.ndarray:
    """Points of a box to look for: its top's corners, edges' middles and centre, and its
    centre, shrunk 10 % toward the middle (points on a seen face are not behind it)."""
    top = box_corners(box)[4:]
    mids = 0.5 * (top + np.roll(top, -1, axis=0))
    centre_top = top.mean(axis=0)
    pts = np.vstack([top, mids, centre_top[None], np.asarray(box.center_m)[None]])
    middle = np.asarray(box.center_m, dtype=float)
    return middle + 0.9 * (pts - middle)
