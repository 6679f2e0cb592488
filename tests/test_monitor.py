"""The monitor's support-polygon margin (numba) equals ConvexPolygon's H-representation."""

import numpy as np

from lola.geometry.polygon import ConvexPolygon
from lola.robot.parameters import FOOT_OUTLINE_M
from lola.systems.monitor import support_margin


def test_support_margin_matches_convex_polygon():
    rng = np.random.default_rng(5)
    for _ in range(500):
        feet = []
        for side in range(int(rng.integers(1, 3))):
            yaw = rng.uniform(-0.5, 0.5)
            c, s = np.cos(yaw), np.sin(yaw)
            R = np.array([[c, -s], [s, c]])
            feet.append((R @ FOOT_OUTLINE_M.T).T + rng.uniform(-0.3, 0.3, 2))
        pts = np.vstack(feet)
        p = rng.uniform(-0.4, 0.4, 2)
        hull = ConvexPolygon(pts)
        assert abs(support_margin(pts, p) - float(np.min(hull.b - hull.A @ p))) < 1e-12
