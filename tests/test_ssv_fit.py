"""The conservative SSV model of a cluster (lola.perception.ssv_fit): every seen surface
point inside the obstacle's SSVs (the project's SSV distance kernels, point by point), the
box not much larger than the object."""

import math

import numpy as np
import pytest

from lola.geometry.ssv import PointSSV, pack_ssvs
from lola.perception.ssv_fit import bounding_box, fit_obstacle
from lola.world.environment import EnvironmentModel


def seen_box_points(rng, center, size, yaw, n=1500, noise_m=0.003):
    """Points on the top and the two faces of a yawed box turned to a camera at -x, -y."""
    c, s = math.cos(yaw), math.sin(yaw)
    R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    h = 0.5 * np.asarray(size)
    pts = []
    for axis, sign in ((2, 1.0), (0, -1.0), (1, -1.0)):
        local = rng.uniform(-h, h, (n // 3, 3))
        local[:, axis] = sign * h[axis]
        pts.append(local @ R.T + center)
    return np.vstack(pts) + rng.normal(0.0, noise_m, (3 * (n // 3), 3))


def inside_ssvs(obstacle, points):
    env = EnvironmentModel([obstacle])
    return np.array([env.min_distance(pack_ssvs([PointSSV(p, 0.0)]))[0] for p in points])


def test_a_seen_box_is_inside_its_fitted_obstacle_and_the_fit_is_tight():
    rng = np.random.default_rng(1)
    center, size, yaw = np.array([2.0, 0.5, 0.3]), [0.5, 0.3, 0.6], math.radians(25.0)
    pts = seen_box_points(rng, center, size, yaw)
    pts = pts[pts[:, 2] > 0.02]  # ground removal cuts the lowest 2 cm
    obstacle, box = fit_obstacle(pts, "seen", margin_m=0.02)
    d = inside_ssvs(obstacle, pts[::5])
    assert np.all(d <= 0.0), float(d.max())
    assert obstacle.convex
    # tight: the footprint and height within the noise of the true box's
    assert box.size_m[2] == pytest.approx(0.6, abs=0.015)
    assert sorted(box.size_m[:2]) == pytest.approx(sorted(size[:2]), abs=0.02)
    assert math.cos(4 * (box.yaw_rad - yaw)) > math.cos(4 * math.radians(3))  # mod 90°


def test_a_seen_cylinder_is_inside_and_bounded_by_its_square():
    rng = np.random.default_rng(2)
    r, h, c = 0.15, 1.0, np.array([1.3, -0.9])
    phi = rng.uniform(math.pi / 2, 3 * math.pi / 2, 1200)  # the half turned to -x
    z = rng.uniform(0.02, h, 1200)
    pts = np.column_stack([c[0] + r * np.cos(phi), c[1] + r * np.sin(phi), z])
    obstacle, box = fit_obstacle(pts, "post")
    assert np.all(inside_ssvs(obstacle, pts[::6]) <= 0.0)
    assert box.size_m[0] * box.size_m[1] <= (2 * r) ** 2 * 1.05


def test_bad_clusters_are_refused():
    with pytest.raises(ValueError, match="at least 3"):
        bounding_box(np.zeros((2, 3)))
    with pytest.raises(ValueError, match="floor"):
        bounding_box(np.array([[0.0, 0.0, -0.1], [1.0, 0.0, -0.1], [0.0, 1.0, -0.1]]))
    # collinear in the plane (a wall seen edge-on): still a (thin) box
    wall = np.column_stack([np.linspace(0, 1, 50), np.zeros(50), np.linspace(0.1, 0.5, 50)])
    box = bounding_box(wall)
    assert box.size_m[1] == pytest.approx(0.01) and box.size_m[0] == pytest.approx(1.0)


def test_the_fits_hull_equals_the_plain_convex_hull():
    """The box fit's hull (the extremes' polygon thrown away, sorted by x) against
    lola.geometry.polygon's hull, on clouds of several shapes, ties and collinear sets."""
    from lola.geometry.polygon import ConvexPolygon
    from lola.perception.ssv_fit import convex_hull_xy

    rng = np.random.default_rng(1)
    for trial in range(200):
        n = int(rng.integers(3, 2000))
        shape = trial % 4
        if shape == 0:
            xy = rng.normal(size=(n, 2))
        elif shape == 1:
            xy = rng.uniform(-1, 1, size=(n, 2)) * [2.0, 0.1]
        elif shape == 2:
            a = rng.uniform(0, 2 * np.pi, n)
            xy = np.column_stack([np.cos(a), np.sin(a)]) * rng.uniform(0.9, 1, (n, 1))
        else:  # a small integer grid: many ties and collinear points
            xy = rng.integers(0, 5, size=(n, 2)).astype(float)
        xy = np.round(xy, 3)
        got = convex_hull_xy(np.ascontiguousarray(xy))
        try:
            want = ConvexPolygon(xy).vertices
        except ValueError:  # collinear
            assert len(got) < 3
            continue
        assert got.shape == want.shape
        np.testing.assert_allclose(np.sort(got, axis=0), np.sort(want, axis=0))
