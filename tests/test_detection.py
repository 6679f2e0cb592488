"""One Drake-rendered depth frame of a scene of boxes and a cylinder to obstacles
(lola.perception.detection): the camera-facing surface points of every object inside the
detected SSVs, no obstacle where there is none, none at all in an empty scene."""

import math

import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw

from lola.geometry.ssv import PointSSV, pack_ssvs
from lola.perception.depth_cloud import CameraIntrinsics, depth_to_points_W
from lola.perception.detection import detect_obstacles
from lola.world.environment import EnvironmentModel

INTRINSICS = CameraIntrinsics.from_fov(320, 240, math.radians(45.0))
#: The camera 1.5 m up (a head), looking along +x, pitched 35 degrees down.
X_WC = RigidTransform(RollPitchYaw(-math.pi / 2 - math.radians(35.0), 0.0, -math.pi / 2),
                      [0.0, 0.0, 1.5])
BOXES = [  # (center, size, yaw)
    ([2.0, 0.5, 0.3], [0.4, 0.4, 0.6], math.radians(20.0)),
    ([2.6, -0.6, 0.15], [0.5, 0.3, 0.3], 0.0),
]
CYLINDER = ([1.8, -0.3], 0.12, 0.8)  # (center xy, radius, height)


def render(render_depth, with_objects: bool) -> np.ndarray:
    return render_depth(X_WC, INTRINSICS, (0.3, 4.0), BOXES if with_objects else (),
                        [CYLINDER] if with_objects else ())


def true_distance(p):
    """Distance of points (n, 3) to the nearest true object's surface, and its index."""
    ds = []
    for c, s, yaw in BOXES:
        q = np.asarray(p) - c
        co, si = math.cos(yaw), math.sin(yaw)
        local = np.column_stack([co * q[:, 0] + si * q[:, 1], -si * q[:, 0] + co * q[:, 1],
                                 q[:, 2]])
        e = np.abs(local) - 0.5 * np.asarray(s)
        ds.append(np.abs(np.linalg.norm(np.maximum(e, 0), axis=1) + np.minimum(e.max(axis=1), 0)))
    (cx, cy), r, h = CYLINDER
    radial = np.hypot(p[:, 0] - cx, p[:, 1] - cy) - r
    vertical = np.abs(p[:, 2] - h / 2) - h / 2
    ds.append(np.abs(np.hypot(np.maximum(radial, 0), np.maximum(vertical, 0))
                     + np.minimum(np.maximum(radial, vertical), 0)))
    d = np.array(ds)
    return d.min(axis=0), d.argmin(axis=0)


def test_every_seen_object_point_is_inside_the_detected_obstacles(render_depth):
    depth = render(render_depth, True)
    det = detect_obstacles(depth, INTRINSICS, X_WC.GetAsMatrix4())
    assert len(det.obstacles) == 3
    cloud = depth_to_points_W(depth, INTRINSICS, X_WC.GetAsMatrix4(), (0.3, 4.0))
    d, which = true_distance(cloud)
    on_objects = d < 0.003
    env = EnvironmentModel(list(det.obstacles))
    for k in range(3):  # per object: its camera-facing points (those rendered) inside
        pts = cloud[on_objects & (which == k) & (cloud[:, 2] > 0.001)]
        assert len(pts) > 100
        sample = pts[:: max(1, len(pts) // 300)]
        inside = [env.min_distance(pack_ssvs([PointSSV(p, 0.0)]))[0] <= 0.0 for p in sample]
        assert np.mean(inside) >= 0.99, (k, np.mean(inside))
    # no false obstacle: every detected box's centre is on or next to a true object
    for box in det.boxes:
        assert true_distance(box.center_m[None])[0][0] < 0.3


def test_an_empty_scene_gives_no_obstacle(render_depth):
    det = detect_obstacles(render(render_depth, False), INTRINSICS, X_WC.GetAsMatrix4())
    assert det.obstacles == () and det.ground.fitted
    assert det.ground.c == pytest.approx(0.0, abs=2e-3)


def test_a_noisy_frame_with_dropouts_still_bounds_every_object(render_depth):
    """Depth noise (2 mm at 1 m, growing with the depth squared) and 5 % dropouts: the
    true (noise-free) camera-facing points of every object inside the detected SSVs, and
    no obstacle away from the objects."""
    from lola.perception.camera import add_depth_noise

    clean = render(render_depth, True)
    noisy = add_depth_noise(clean, 0.002, 0.05, np.random.default_rng(3))
    det = detect_obstacles(noisy, INTRINSICS, X_WC.GetAsMatrix4())
    assert len(det.obstacles) == 3
    cloud = depth_to_points_W(clean, INTRINSICS, X_WC.GetAsMatrix4(), (0.3, 4.0))
    d, which = true_distance(cloud)
    env = EnvironmentModel(list(det.obstacles))
    for k in range(3):
        pts = cloud[(d < 0.003) & (which == k) & (cloud[:, 2] > 0.001)]
        sample = pts[:: max(1, len(pts) // 300)]
        inside = [env.min_distance(pack_ssvs([PointSSV(p, 0.0)]))[0] <= 0.0 for p in sample]
        assert np.mean(inside) >= 0.99, (k, np.mean(inside))
    for box in det.boxes:
        assert true_distance(box.center_m[None])[0][0] < 0.3
