"""Collision and clearance evaluation of push-recovery runs against brute-force sampling."""

import numpy as np
import pytest

from lola.evaluation import box_footprint, foot_obstacle_contacts, foot_polygon, polygon_clearance_m


def _brute_distance(a, b, n=120):
    """Distance between two convex polygons from dense boundary samples (0 if overlapping)."""
    def boundary(p):
        v = p.vertices
        pts = [v[i] + s * (v[(i + 1) % len(v)] - v[i]) for i in range(len(v))
               for s in np.linspace(0, 1, n)]
        return np.array(pts)
    if np.any(b.contains(boundary(a), tol=0.0)) or np.any(a.contains(boundary(b), tol=0.0)):
        return 0.0
    pa, pb = boundary(a), boundary(b)
    return float(np.min(np.linalg.norm(pa[:, None] - pb[None], axis=2)))


def test_clearance_matches_sampling_when_apart_and_is_negative_when_overlapping():
    rng = np.random.default_rng(1)
    box = box_footprint([0.33, 0.12, 0.1], [0.08, 0.2, 0.2], 10.0)
    for _ in range(40):
        x, y, yaw = rng.uniform(-0.3, 0.6), rng.uniform(-0.2, 0.4), rng.uniform(-0.5, 0.5)
        foot = foot_polygon(x, y, yaw)
        c = polygon_clearance_m(foot, box)
        if c > 0:
            assert c == pytest.approx(_brute_distance(foot, box), abs=2e-3)
        else:
            assert foot.intersection(box) is not None
    # A cross-shaped overlap (no vertex of either polygon inside the other).
    assert polygon_clearance_m(foot_polygon(0.2, 0.12, 0.0),
                               box_footprint([0.33, 0.12, 0.1], [0.08, 0.2, 0.2], 0.0)) < -0.05


def test_collisions_counted_at_the_obstacles_height_only():
    box = box_footprint([0.33, 0.12, 0.1], [0.08, 0.2, 0.2], 0.0)
    t = np.linspace(0.0, 1.0, 11)
    inside = np.array([[0.2, 0.12, 0.05, 0, 0, 0]] * 11)
    above = inside.copy()
    above[:, 2] = 0.25
    far = np.array([[0.0, -0.09, 0.0, 0, 0, 0]] * 11)
    _, hits = foot_obstacle_contacts(t, {"left": inside, "right": far}, [box], [0.2])
    assert len(hits) == 1 and hits[0]["foot"] == "left"
    clearance, hits = foot_obstacle_contacts(t, {"left": above, "right": far}, [box], [0.2])
    assert hits == [] and clearance > 0.1
    # Under a raised obstacle (bottom 0.3 m, top 0.5 m) the foot is no collision; a foot
    # reaching up into it is.
    raised = box_footprint([0.33, 0.12, 0.4], [0.08, 0.2, 0.2], 0.0)
    _, hits = foot_obstacle_contacts(t, {"left": inside, "right": far}, [raised], [0.5],
                                     bottoms_m=[0.3])
    assert hits == []
    lifted = inside.copy()
    lifted[:, 2] = 0.25  # the foot's top at 0.35 m
    _, hits = foot_obstacle_contacts(t, {"left": lifted, "right": far}, [raised], [0.5],
                                     bottoms_m=[0.3])
    assert len(hits) == 1
