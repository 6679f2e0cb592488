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
    with pytest.raises(ValueError, match="no obstacle collision geometry"):
        robot_obstacle_contacts(walk.diagram, plant, ["wall"], t, q)


def test_a_foot_on_a_platform_top_is_contact_a_shin_in_a_cylinder_a_collision():
    """The robot posed (its base moved by dx, dy, dz from the start): standing on the
    platform's top with the soles 3 mm into it (beyond the 1 mm tolerance) is no
    collision and no clearance; feet pushed into the platform's side, shins in it through
    its top and a shin (and foot) inside the cylinder are collisions. The platform's
    index follows the obstacles'."""
    from lola.diagram import build_walk_diagram
    from lola.evaluation.geometry import robot_obstacle_contacts
    from lola.robot.parameters import BASE_BODY
    from lola.scenario import DIAGRAMS_DIR, load_scenario

    scenario = load_scenario(DIAGRAMS_DIR / "walk.yaml", text=(
        "{platforms: [{name: step, center_m: [0.6, 0.0, 0.05], size_m: [0.4, 0.6, 0.1]}], "
        "cylinders: [{name: post, center_m: [0.0, -0.6, 0.3], radius_m: 0.06, "
        "height_m: 0.6}]}"))
    walk = build_walk_diagram(scenario)
    plant = walk.plant
    xyz = plant.GetBodyByName(BASE_BODY).floating_positions_start() + np.arange(4, 7)

    def contacts(dx, dy, dz, obstacles=("post",), platforms=("step",)):
        q = walk.q0.copy()
        q[xyz] += [dx, dy, dz]
        return robot_obstacle_contacts(walk.diagram, plant, list(obstacles), [0.0], q[None],
                                       platform_names=platforms)

    assert contacts(0.0, 0.0, 0.0)[2] == []  # at the start nothing touches
    clear, body, hits = contacts(0.6, 0.0, 0.097)  # standing on the top, 3 mm deep
    assert hits == [] and body == "left_shank" and clear > 0.1
    # measured as an obstacle, the same pose is a collision of every foot body
    _, _, as_obstacle = contacts(0.6, 0.0, 0.097, obstacles=("post", "step"), platforms=())
    assert {h["body"] for h in as_obstacle} == {"right_foot", "right_toe", "left_foot",
                                               "left_toe"}
    # the toes (front 0.17 m ahead of the ankles) 0.13 m into the platform's side (x = 0.4)
    _, _, side = contacts(0.36, 0.0, 0.0)
    assert {(h["body"], h["obstacle"], h["obstacle_name"]) for h in side} >= {
        ("right_toe", 1, "step"), ("left_toe", 1, "step")}
    # sunk 0.2 m: the shins in the platform through its top are collisions
    _, _, shins = contacts(0.6, 0.0, -0.1)
    assert {"left_shank", "right_shank"} <= {h["body"] for h in shins}
    # the left leg inside the cylinder
    _, body, inside = contacts(0.0, -0.69, 0.0)
    assert body == "left_shank"
    assert {(h["body"], h["obstacle_name"]) for h in inside} == {("left_shank", "post"),
                                                                 ("left_foot", "post")}


def test_cylinder_footprint_contains_the_circle():
    from lola.evaluation.geometry import cylinder_footprint

    fp = cylinder_footprint([0.3, -0.2, 0.25], 0.05)
    a = np.linspace(0.0, 2.0 * np.pi, 200)
    circle = np.column_stack([0.3 + 0.05 * np.cos(a), -0.2 + 0.05 * np.sin(a)])
    assert np.all(fp.contains(circle, tol=1e-12))
    assert np.pi * 0.05 ** 2 < fp.area < 1.03 * np.pi * 0.05 ** 2  # 16 sides: 1.3 % more
