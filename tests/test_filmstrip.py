"""The filmstrip's camera and frame choice (lola.visualization.filmstrip); its rendering
runs in tests/test_walk_among_obstacles.py."""

import numpy as np

from lola.visualization.filmstrip import frame_times, look_at


def test_look_at_points_the_optical_axis_at_the_target_with_the_image_up():
    p, target = np.array([1.0, -3.0, 2.0]), np.array([2.0, 0.5, 0.6])
    X = look_at(p, target)
    R = X.rotation().matrix()
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) > 0.0
    # the target on the camera's +z axis, straight ahead
    c = X.inverse() @ target
    np.testing.assert_allclose(c[:2], 0.0, atol=1e-12)
    assert c[2] > 0.0
    # the camera's y (image down) points down in W, its x horizontal
    assert R[2, 1] < 0.0 and abs(R[2, 0]) < 1e-12


def test_frames_span_the_motion_and_take_in_each_push():
    t = np.arange(0.0, 20.0, 0.01)
    x = np.clip(0.3 * (t - 2.0), 0.0, 4.5)  # standing until 2 s and from 17 s on
    base = np.c_[x, np.zeros_like(x)]
    times = frame_times(t, base, events_s=[9.5], n_frames=8)
    assert len(times) == 8 and np.all(np.diff(times) > 0)
    assert abs(times[0] - 2.0) < 0.02 and abs(times[-1] - 17.0) < 0.02
    assert np.any(np.abs(times - 9.65) < 1e-9)
