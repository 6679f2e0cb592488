"""Collision and clearance evaluation of push-recovery runs: the ground polygons against
brute-force sampling, the robot-obstacle distances against known motions."""

import numpy as np
import pytest

from lola.evaluation.geometry import box_footprint, foot_polygon, polygon_clearance_m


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


def test_every_robot_body_is_checked_against_the_obstacles():
    """A box at head height in front of the robot (no foot near it): the robot's base
    moved forward by dx brings the clearance down by dx (the head capsule's front meets
    the box's back face, normal to x), then the head enters it by dx minus the clearance
    (less than the head would need to leave it up or down); each contiguous penetration
    is one collision."""
    from lola.diagram import build_walk_diagram
    from lola.scenario import DIAGRAMS_DIR, load_scenario
    from lola.evaluation.geometry import robot_obstacle_contacts
    from lola.robot.parameters import BASE_BODY

    scenario = load_scenario(DIAGRAMS_DIR / "walk.yaml", text=(
        "{obstacles: [{name: shelf, center_m: [0.4, 0.0, 1.6], size_m: [0.2, 0.1, 0.1]}]}"))
    walk = build_walk_diagram(scenario)
    plant = walk.plant
    x_index = plant.GetBodyByName(BASE_BODY).floating_positions_start() + 4
    dx = np.array([0.0, 0.05, 0.1, 0.28, 0.3, 0.1, 0.27])
    q = np.tile(walk.q0, (len(dx), 1))
    q[:, x_index] += dx
    t = 0.1 * np.arange(len(dx))
    clear0, body0, hits0 = robot_obstacle_contacts(walk.diagram, plant, ["shelf"], t[:1], q[:1])
    assert body0 == "head" and 0.2 < clear0 < 0.4 and hits0 == []
    for k in (1, 2):
        c, body, _ = robot_obstacle_contacts(walk.diagram, plant, ["shelf"], t[k:k + 1],
                                             q[k:k + 1])
        assert body == "head" and c == pytest.approx(clear0 - dx[k], abs=1e-6)
    clear, body, hits = robot_obstacle_contacts(walk.diagram, plant, ["shelf"], t, q)
    assert [(h["body"], h["obstacle"], h["obstacle_name"]) for h in hits] == [
        ("head", 0, "shelf"), ("head", 0, "shelf")]
    assert [h["t_s"] for h in hits] == [pytest.approx(0.3), pytest.approx(0.6)]
    assert hits[0]["overlap_m"] == pytest.approx(0.3 - clear0, abs=1e-6)  # the deepest
    assert hits[1]["overlap_m"] == pytest.approx(0.27 - clear0, abs=1e-6)
    assert body == "head" and clear == pytest.approx(clear0 - 0.3, abs=1e-6)
    with pytest.raises(ValueError, match="no collision geometry"):
        robot_obstacle_contacts(walk.diagram, plant, ["wall"], t, q)
