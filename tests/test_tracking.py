"""Obstacles tracked over Drake-rendered depth frames (lola.perception.tracking) and
steppable surfaces (lola.perception.surfaces): stable ids, a moving box's model following
it, removal only when the place is seen free, kept out of view, the no-update zone, a
platform's top within 2 cm of its true corners."""

import math

import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw

from lola.perception.depth_cloud import CameraIntrinsics
from lola.perception.detection import DetectionConfig, detect_obstacles
from lola.perception.tracking import CameraView, ObstacleTracker

INTRINSICS = CameraIntrinsics.from_fov(320, 240, math.radians(45.0))
RANGE_M = (0.3, 4.0)


def camera_pose(yaw_rad: float = 0.0, pitch_down_deg: float = 40.0, height_m: float = 1.6):
    """X_WC of a camera at (0, 0, height) looking along yaw, pitched down."""
    return RigidTransform(RollPitchYaw(-math.pi / 2 - math.radians(pitch_down_deg), 0.0,
                                       yaw_rad - math.pi / 2), [0.0, 0.0, height_m])


def frame(render_depth, tracker: ObstacleTracker, boxes, X_WC=None, keep_xy=None) -> None:
    X = camera_pose() if X_WC is None else X_WC
    depth = render_depth(X, INTRINSICS, RANGE_M, boxes)
    det = detect_obstacles(depth, INTRINSICS, X.GetAsMatrix4(), tracker.detection,
                           build_obstacles=False)
    tracker.update(det, CameraView(depth, INTRINSICS, X.GetAsMatrix4(), RANGE_M), keep_xy)


def track_near(tracker: ObstacleTracker, xy, within_m: float = 0.3):
    near = [t for t in tracker.tracks if np.hypot(*(t.box.center_m[:2] - xy)) < within_m]
    assert len(near) == 1, [(t.id, t.box.center_m) for t in tracker.tracks]
    return near[0]


STATIC = ([2.6, -0.6, 0.15], [0.5, 0.3, 0.3], 0.0)


def moving_box(y_m: float):
    return ([2.0, y_m, 0.3], [0.4, 0.4, 0.6], math.radians(20.0))


def test_a_moving_box_keeps_its_id_and_its_model_follows_within_two_frames(render_depth):
    tracker = ObstacleTracker(detection=DetectionConfig(range_m=RANGE_M))
    step_m = 0.02  # per frame: 0.6 m/s at 30 Hz
    frame(render_depth, tracker, [moving_box(0.3), STATIC])
    first = track_near(tracker, [2.0, 0.3])
    static_id = track_near(tracker, STATIC[0][:2]).id
    errors = []
    for k in range(1, 9):
        y = 0.3 + step_m * k
        frame(render_depth, tracker, [moving_box(y), STATIC])
        t = track_near(tracker, [2.0, y])
        assert t.id == first.id
        assert track_near(tracker, STATIC[0][:2]).id == static_id
        errors.append(float(np.hypot(*(t.box.center_m[:2] - [2.0, y]))))
    # the model lags the box by at most two frames' travel (and the fit's own error)
    assert max(errors) <= 2 * step_m + 0.01, errors
    # and it moved with it: at the end it is nearer the box's place than its start
    assert abs(t.box.center_m[1] - (0.3 + 8 * step_m)) < abs(t.box.center_m[1] - 0.3)


def test_a_removed_box_is_dropped_only_once_its_place_is_seen_free(render_depth):
    tracker = ObstacleTracker(detection=DetectionConfig(range_m=RANGE_M))
    frame(render_depth, tracker, [moving_box(0.3), STATIC])
    gone = track_near(tracker, [2.0, 0.3]).id
    frame(render_depth, tracker, [STATIC])  # its place seen free once: kept (remove_after_frames = 2)
    assert gone in [t.id for t in tracker.tracks]
    frame(render_depth, tracker, [STATIC])
    assert gone not in [t.id for t in tracker.tracks]
    assert len(tracker.tracks) == 1
    assert tracker.environment().version > 0


def test_a_box_out_of_view_is_kept_and_one_in_the_no_update_zone_is_not_changed(render_depth):
    tracker = ObstacleTracker(detection=DetectionConfig(range_m=RANGE_M))
    frame(render_depth, tracker, [moving_box(0.3), STATIC])
    before = {t.id: t.box for t in tracker.tracks}
    for _ in range(3):  # looking the other way at an empty floor
        frame(render_depth, tracker, [moving_box(0.3), STATIC], X_WC=camera_pose(yaw_rad=math.pi))
    assert {t.id for t in tracker.tracks} == set(before)
    # the box moves by 0.2 m and then vanishes, next to a foot: its model stays as it was
    keep = np.array([[2.0, 0.0]])
    version = tracker.environment().version
    frame(render_depth, tracker, [moving_box(0.5), STATIC], keep_xy=keep)
    for _ in range(3):
        frame(render_depth, tracker, [STATIC], keep_xy=keep)
    t = track_near(tracker, [2.0, 0.3])
    np.testing.assert_allclose(t.box.center_m, before[t.id].center_m)
    assert tracker.environment().version == version
    # without the zone, the same frames remove it
    for _ in range(2):
        frame(render_depth, tracker, [STATIC])
    assert len(tracker.tracks) == 1


PLATFORM = ([1.9, 0.0, 0.05], [0.9, 1.2, 0.1], math.radians(10.0))


def true_corners(box):
    (cx, cy, cz), (sx, sy, sz), yaw = box
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[cx + c * x - s * y, cy + s * x + c * y, cz + sz / 2]
                     for x, y in ((-sx / 2, -sy / 2), (sx / 2, -sy / 2), (sx / 2, sy / 2),
                                  (-sx / 2, sy / 2))])


def test_a_platform_is_a_surface_within_2_cm_of_its_corners_and_boxes_are_not(render_depth):
    bar = ([1.2, 0.0, 0.06], [0.05, 1.2, 0.12], 0.0)
    tall = ([2.8, -0.9, 0.3], [0.5, 0.5, 0.6], 0.0)
    low = ([2.7, 0.9, 0.035], [0.3, 0.3, 0.07], 0.3)  # a foot fits, without room to spare
    tracker = ObstacleTracker(detection=DetectionConfig(range_m=RANGE_M))
    frame(render_depth, tracker, [PLATFORM, bar, tall, low])
    env = tracker.environment()
    assert len(env.surfaces) == 1
    surface = env.surfaces[0]
    truth = true_corners(PLATFORM)
    # each detected corner near a distinct true corner, inside the true top
    errors = [float(np.min(np.linalg.norm(truth - c, axis=1))) for c in surface.corners_m]
    assert max(errors) <= 0.02, errors
    assert surface.corners_m[:, 2] == pytest.approx(0.1, abs=0.005)
    # the platform's side walls are an obstacle, the bar, the tall and the low box obstacles
    ids = {o.id for o in env.obstacles}
    assert f"{surface.id}.sides" in ids and len(ids) == 4
