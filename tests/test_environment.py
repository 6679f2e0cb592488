"""Tests of the environment model E (lola.world.environment)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lola.geometry.ssv import (
    LineSSV,
    PointSSV,
    TriangleSSV,
    pack_ssvs,
    pairwise_distances_packed,
    ssv_distance,
)
from lola.world import EnvironmentModel, Obstacle, SteppableSurface, box_obstacle


def rot_z(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def rot_x(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0, 0], [0, c, -s], [0, s, c]])


def square(z: float = 0.0, x0: float = 0.0, y0: float = 0.0, side: float = 1.0) -> np.ndarray:
    return np.array(
        [[x0, y0, z], [x0 + side, y0, z], [x0 + side, y0 + side, z], [x0, y0 + side, z]]
    )


# ----------------------------------------------------------------------------- obstacles


def test_add_move_update_remove_and_version() -> None:
    env = EnvironmentModel()
    assert env.version == 0 and env.obstacles == () and env.all_ssvs() == ()
    ob = Obstacle(1, (PointSSV([1, 0, 0.5], 0.1), LineSSV([0, 0, 0], [0, 0, 1], 0.05)), "pole")
    env.add_obstacle(ob)
    assert env.version == 1 and env.obstacle(1) is ob
    with pytest.raises(ValueError, match="already used"):
        env.add_obstacle(Obstacle(1, (PointSSV([0, 0, 0], 0.1),)))
    R, p = rot_z(0.5), np.array([0.3, -0.2, 0.1])
    env.move_obstacle(1, R, p)
    assert env.version == 2
    moved = env.obstacle(1)
    assert moved.name == "pole"
    for old, new in zip(ob.ssvs, moved.ssvs):
        np.testing.assert_allclose(new.points_m, old.points_m @ R.T + p)
        assert new.radius_m == old.radius_m and new.kind == old.kind
    env.move_obstacle(1, R.T, -R.T @ p)  # inverse motion brings it back
    for old, new in zip(ob.ssvs, env.obstacle(1).ssvs):
        np.testing.assert_allclose(new.points_m, old.points_m, atol=1e-14)
    env.update_obstacle(1, [PointSSV([5, 5, 5], 0.2)])
    assert env.version == 4 and len(env.obstacle(1).ssvs) == 1
    env.add_obstacle(Obstacle("wall", (TriangleSSV([0, 0, 0], [1, 0, 0], [0, 0, 1], 0.0),)))
    assert [o.id for o in env.obstacles] == [1, "wall"]
    env.remove_obstacle(1)
    assert env.version == 6 and [o.id for o in env.obstacles] == ["wall"]
    for bad in (
        lambda: env.remove_obstacle(1),
        lambda: env.move_obstacle(1, np.eye(3), np.zeros(3)),
        lambda: env.update_obstacle(7, [PointSSV([0, 0, 0], 0.1)]),
        lambda: env.obstacle(1),
    ):
        with pytest.raises(ValueError, match="no obstacle"):
            bad()
    assert env.version == 6  # failed calls change nothing
    with pytest.raises(ValueError, match="rotation"):
        env.move_obstacle("wall", 1.5 * np.eye(3), np.zeros(3))
    with pytest.raises(ValueError):
        Obstacle(2, ())
    with pytest.raises(ValueError, match="id"):
        Obstacle(2.5, (PointSSV([0, 0, 0], 0.1),))


def test_packed_cache_and_owners() -> None:
    env = EnvironmentModel()
    env.add_obstacle(Obstacle("a", (PointSSV([0, 0, 1], 0.1), PointSSV([1, 0, 1], 0.1))))
    env.add_surface(SteppableSurface("step", square(0.1, 2.0), edge_radius_m=0.01))
    p1 = env.packed()
    assert env.packed() is p1  # cached
    assert len(p1) == 2 + 4
    assert env.ssv_owner_ids() == ("a", "a", "step", "step", "step", "step")
    for s, u in zip(env.all_ssvs(), p1.unpack()):
        np.testing.assert_array_equal(s.points_m, u.points_m)
    edges = env.all_ssvs()[2:]
    assert all(e.kind == "line" and e.radius_m == 0.01 for e in edges)
    env.move_obstacle("a", np.eye(3), [0, 0, 0.5])
    p2 = env.packed()
    assert p2 is not p1
    assert p2.points_m[0, 0, 2] == pytest.approx(1.5)
    # Robot query: nearest is obstacle "a"'s first sphere.
    robot = pack_ssvs([PointSSV([0, 0, 0.5], 0.2), LineSSV([5, 5, 0], [5, 5, 1], 0.1)])
    d, i, owner, pr, pe = env.min_distance(robot)
    assert owner == "a" and i == 0
    assert d == pytest.approx(1.0 - 0.3)
    assert d == pytest.approx(pairwise_distances_packed(robot, p2).min())
    np.testing.assert_allclose(pr, [0, 0, 0.7])
    np.testing.assert_allclose(pe, [0, 0, 1.4])
    assert EnvironmentModel().min_distance(robot)[2] is None
    # Copies are independent.
    snap = env.copy()
    env.remove_obstacle("a")
    assert [o.id for o in snap.obstacles] == ["a"] and len(snap.packed()) == 6
    assert len(env.packed()) == 4 and snap.version == env.version - 1
    with pytest.raises(ValueError, match="already used"):
        env.add_obstacle(Obstacle("step", (PointSSV([0, 0, 0], 0.1),)))


# ----------------------------------------------------------------------------- surfaces


def test_flat_surface_and_containment() -> None:
    s = SteppableSurface(0, square(0.12), name="platform")
    np.testing.assert_allclose(s.normal, [0, 0, 1])
    assert s.height_at(0.3, 0.7) == pytest.approx(0.12)
    assert s.contains_xy(0.5, 0.5) and s.contains_xy(0.0, 0.5) and s.contains_xy(1.0, 1.0)
    assert not s.contains_xy(1.01, 0.5) and not s.contains_xy(0.5, -1e-6)
    assert s.contains_xy(1.01, 0.5, tol_m=0.02) and not s.contains_xy(0.99, 0.5, tol_m=-0.02)
    xs = np.array([0.5, 1.5, -0.1, 0.9])
    np.testing.assert_array_equal(s.contains_xy(xs, 0.5), [True, False, False, True])
    assert len(s.edge_ssvs) == 4 and all(e.radius_m == 0.0 for e in s.edge_ssvs)
    np.testing.assert_allclose(s.edge_ssvs[1].points_m, [[1, 0, 0.12], [1, 1, 0.12]])
    # A hexagon: compare containment with an independent point-in-polygon test.
    ang = np.linspace(0, 2 * np.pi, 7)[:-1]
    hexa = np.column_stack([np.cos(ang), 0.7 * np.sin(ang), np.zeros(6)])
    h = SteppableSurface("hex", hexa)
    rng = np.random.default_rng(0)
    pts = rng.uniform(-1.2, 1.2, size=(400, 2))
    inside = h.contains_xy(pts[:, 0], pts[:, 1])
    # Oracle: inside a convex polygon iff the point is left of all edges (angles sum 2 pi).
    for (x, y), got in zip(pts, inside):
        v = hexa[:, :2] - [x, y]
        w = np.roll(v, -1, 0)
        a = np.arctan2(w[:, 1], w[:, 0]) - np.arctan2(v[:, 1], v[:, 0])
        a = (a + np.pi) % (2 * np.pi) - np.pi
        assert got == (abs(np.sum(a)) > np.pi)


def test_tilted_surface_height_and_foothold_pose() -> None:
    # A ramp: square tilted by 10 deg about x, then yawed and shifted.
    R = rot_z(0.4) @ rot_x(math.radians(10.0))
    corners = (square(0.0, -0.5, -0.5) @ R.T) + [1.0, 2.0, 0.3]
    s = SteppableSurface("ramp", corners)
    n_expected = R @ [0, 0, 1.0]
    np.testing.assert_allclose(s.normal, n_expected, atol=1e-12)
    for c in corners:
        assert s.height_at(c[0], c[1]) == pytest.approx(c[2], abs=1e-12)
    assert s.contains_xy(1.0, 2.0)
    rng = np.random.default_rng(1)
    for _ in range(20):
        x, y = 1.0 + rng.uniform(-0.3, 0.3), 2.0 + rng.uniform(-0.3, 0.3)
        yaw = rng.uniform(-math.pi, math.pi)
        p, Rf = s.foothold_pose(x, y, yaw)
        assert p[0] == x and p[1] == y
        assert np.dot(p - corners[0], s.normal) == pytest.approx(0.0, abs=1e-12)  # on the plane
        np.testing.assert_allclose(Rf.T @ Rf, np.eye(3), atol=1e-12)
        assert np.linalg.det(Rf) == pytest.approx(1.0)
        np.testing.assert_allclose(Rf[:, 2], s.normal, atol=1e-12)
        assert np.dot(Rf[:, 0], s.normal) == pytest.approx(0.0, abs=1e-12)
        assert math.atan2(Rf[1, 0], Rf[0, 0]) == pytest.approx(yaw, abs=1e-12)
    # Given normal (unnormalised) is accepted when consistent.
    s2 = SteppableSurface("ramp2", corners, normal=3.0 * n_expected)
    np.testing.assert_allclose(s2.normal, n_expected, atol=1e-12)


def test_surface_validation() -> None:
    with pytest.raises(ValueError, match="plane"):
        SteppableSurface(0, [[0, 0, 0], [1, 0, 0], [1, 1, 0.1], [0, 1, 0]])  # non-planar
    with pytest.raises(ValueError, match="convex"):
        SteppableSurface(0, [[0, 0, 0], [1, 0, 0], [0.4, 0.4, 0], [0, 1, 0]])
    with pytest.raises(ValueError, match="counter-clockwise"):
        SteppableSurface(0, square()[::-1])
    with pytest.raises(ValueError, match="point up"):
        SteppableSurface(0, square(), normal=[0, 0, -1])
    with pytest.raises(ValueError, match="plane"):
        SteppableSurface(0, square(), normal=[0, 0.3, 1])  # inconsistent with corners
    with pytest.raises(ValueError, match="counter-clockwise"):
        SteppableSurface(0, [[0, 0, 0], [1, 0, 0], [1, 0, 1]])  # vertical
    with pytest.raises(ValueError):
        SteppableSurface(0, [[0, 0, 0], [1, 0, 0]])
    with pytest.raises(ValueError, match="repeated"):
        SteppableSurface(0, [[0, 0, 0], [1, 0, 0], [1, 0, 0], [0, 1, 0]])
    star = [[math.cos(a), math.sin(a), 0.0] for a in np.arange(5) * 4 * math.pi / 5]
    with pytest.raises(ValueError, match="self-intersecting|convex"):
        SteppableSurface(0, star)
    with pytest.raises(ValueError, match="edge_radius"):
        SteppableSurface(0, square(), edge_radius_m=-0.1)


def test_surface_at_picks_highest() -> None:
    env = EnvironmentModel()
    assert env.surface_at(0.5, 0.5) is None and env.ground_height_at(0.5, 0.5) == 0.0
    low = SteppableSurface("low", square(0.1, 0.0, 0.0, 2.0))
    high = SteppableSurface("high", square(0.25, 0.5, 0.5, 0.5))
    env.add_surface(low)
    env.add_surface(high)
    assert env.version == 2
    assert env.surface_at(0.2, 0.2) is low
    assert env.surface_at(0.7, 0.7) is high
    assert env.ground_height_at(0.7, 0.7) == pytest.approx(0.25)
    assert env.surface_at(3.0, 0.5) is None
    env.remove_surface("high")
    assert env.surface_at(0.7, 0.7) is low and env.version == 3
    with pytest.raises(ValueError, match="no surface"):
        env.remove_surface("high")


# ----------------------------------------------------------------------------- boxes


def box_distance(p: np.ndarray, center, size, yaw: float) -> float:
    """Signed distance from p to a yawed box (independent oracle)."""
    q = rot_z(yaw).T @ (p - np.asarray(center))
    d = np.abs(q) - 0.5 * np.asarray(size)
    outside = np.linalg.norm(np.maximum(d, 0.0))
    return float(outside if outside > 0 else np.max(d))


@pytest.mark.parametrize("radius_m", [0.02, 0.05, 0.3])
def test_solid_box_is_box_grown_by_radius(radius_m: float) -> None:
    center, size, yaw = np.array([1.0, -0.5, 0.2]), np.array([0.6, 0.3, 0.4]), 0.7
    ob = box_obstacle("box", center, size, yaw, radius_m)
    n_expected = 12 + 2 * math.ceil(max(0.0, 0.15 - radius_m) / radius_m)  # 2 per slice
    assert len(ob.ssvs) == n_expected
    env = EnvironmentModel([ob])
    rng = np.random.default_rng(2)
    R = rot_z(yaw)
    inside = center + (rng.uniform(-0.5, 0.5, size=(600, 3)) * size) @ R.T
    unit_corners = np.array(np.meshgrid([-0.5, 0.5], [-0.5, 0.5], [-0.5, 0.5])).reshape(3, -1).T
    corners = center + (unit_corners * size) @ R.T
    pts = np.vstack([inside, corners])
    D = pairwise_distances_packed(pack_ssvs([PointSSV(p, 0.0) for p in pts]), env.packed())
    assert np.all(D.min(axis=1) <= 1e-12)
    # Outside the box the union is exactly the box grown by radius_m.
    outside = center + rng.uniform(-1.0, 1.0, size=(400, 3))
    D = pairwise_distances_packed(pack_ssvs([PointSSV(p, 0.0) for p in outside]), env.packed())
    for p, d in zip(outside, D.min(axis=1)):
        bd = box_distance(p, center, size, yaw)
        if bd > 0:
            assert d == pytest.approx(bd - radius_m, abs=1e-9)
        else:
            assert d <= 1e-12


def test_hollow_box_and_box_validation() -> None:
    center, size = np.array([0.0, 0.0, 0.5]), np.array([1.0, 0.8, 1.0])
    ob = box_obstacle(3, center, size, yaw=0.2)
    assert len(ob.ssvs) == 12 and all(s.kind == "triangle" and s.radius_m == 0.0 for s in ob.ssvs)
    packed = pack_ssvs(ob.ssvs)
    rng = np.random.default_rng(4)
    outside = center + rng.uniform(-1.5, 1.5, size=(300, 3))
    D = pairwise_distances_packed(pack_ssvs([PointSSV(p, 0.0) for p in outside]), packed).min(1)
    for p, d in zip(outside, D):
        bd = box_distance(p, center, size, 0.2)
        assert d == pytest.approx(abs(bd), abs=1e-9)  # surface only: |signed box distance|
    # The footprint is covered: a foot-like sphere on the ground inside it touches the bottom face.
    assert min(ssv_distance(PointSSV([0.1, 0.1, 0.01], 0.02), s)[0] for s in ob.ssvs) < 0
    with pytest.raises(ValueError, match="radius_m > 0"):
        box_obstacle(3, center, size, solid=True)
    with pytest.raises(ValueError, match="fill slices"):
        box_obstacle(3, center, [2.0, 2.0, 2.0], radius_m=0.001)
    assert len(box_obstacle(3, center, [2.0, 2.0, 2.0], radius_m=0.001, solid=False).ssvs) == 12
    with pytest.raises(ValueError, match="positive"):
        box_obstacle(3, center, [1.0, 0.0, 1.0])
    with pytest.raises(ValueError, match="finite"):
        box_obstacle(3, [0, np.nan, 0], size)


def test_convex_obstacles_are_grouped_in_the_packed_ssvs() -> None:
    """Boxes are flagged convex; E's packed SSVs mark each convex obstacle's SSVs with one
    group id (lola.geometry.ground.invalid_area makes one polygon of them); other
    obstacles and the edges of steppable surfaces are -1."""
    env = EnvironmentModel()
    box = box_obstacle("box", [0.3, 0.2, 0.1], [0.1, 0.2, 0.2], 0.3)
    assert box.convex and len(box.ssvs) == 12
    env.add_obstacle(Obstacle("balls", (PointSSV([0, 0, 1], 0.1), PointSSV([1, 0, 1], 0.1))))
    env.add_obstacle(box)
    env.add_surface(SteppableSurface("step", square(0.1, 2.0)))
    env.add_obstacle(box_obstacle("box2", [0.8, 0.2, 0.1], [0.1, 0.2, 0.2]))
    g = env.packed().group
    assert g.tolist() == [-1, -1] + [1] * 12 + [2] * 12 + [-1] * 4  # obstacles, then edges
    assert not g.flags.writeable
    # the flag survives moves and updates (unless changed), and is a bool
    env.move_obstacle("box", rot_z(0.5), [0.1, 0.0, 0.0])
    assert env.obstacle("box").convex
    env.update_obstacle("box", env.obstacle("box").ssvs[:6])
    assert env.obstacle("box").convex
    env.update_obstacle("box", env.obstacle("box").ssvs, convex=False)
    assert not env.obstacle("box").convex
    assert np.count_nonzero(env.packed().group >= 0) == 12
    with pytest.raises(ValueError, match="convex"):
        Obstacle("x", (PointSSV([0, 0, 0], 0.1),), convex="yes")
    # invalid_area takes E itself: per-SSV for -1, one polygon per convex obstacle
    from lola.geometry.ground import invalid_area

    e2 = EnvironmentModel([box_obstacle(0, [0.15, 0.3, 0.05], [0.1, 0.1, 0.1])])
    ia = invalid_area([0.0, 0.0], 0.0, "left", 0.0, e2)
    assert ia.obstacle_n_ssvs == (12,)
    ia_list = invalid_area([0.0, 0.0], 0.0, "left", 0.0, list(e2.all_ssvs()))
    assert set(ia_list.obstacle_n_ssvs) == {1} and len(ia_list.obstacles) > 1


# ------------------------------------------------------------- scenario platforms, cylinders

PLATFORM_AND_CYLINDER = """
platforms: [{name: step, center_m: [1.0, 0.5, 0.075], size_m: [0.4, 0.2, 0.15], yaw_deg: 90}]
cylinders: [{name: post, center_m: [-0.5, 0.8, 0.3], radius_m: 0.06, height_m: 0.6}]
"""


def _point_distances(points: np.ndarray, ssvs) -> np.ndarray:
    """Smallest signed distance of each point to the SSVs."""
    return pairwise_distances_packed(pack_ssvs([PointSSV(p, 0.0) for p in points]),
                                     pack_ssvs(list(ssvs))).min(axis=1)


def test_environment_from_a_scenario_with_a_platform_and_a_cylinder() -> None:
    """The platform's top is a surface with the hand-computed corners (yaw 90 deg: the
    0.4 m side along y), its sides an obstacle of 8 vertical triangles; the cylinder is one
    capsule containing it, exact at its side, exceeding its top by the radius."""
    from lola.scenario import load_scenario
    from lola.world.environment import environment_from_scenery

    s = load_scenario(text=PLATFORM_AND_CYLINDER)
    env = environment_from_scenery(s.obstacles, s.platforms, s.cylinders)
    assert [o.id for o in env.obstacles] == ["cylinders[0]", "platforms[0].sides"]
    (top,) = env.surfaces
    assert top.id == "platforms[0]" and top.name == "step"
    np.testing.assert_allclose(top.corners_m, [[1.1, 0.3, 0.15], [1.1, 0.7, 0.15],
                                               [0.9, 0.7, 0.15], [0.9, 0.3, 0.15]], atol=1e-12)
    np.testing.assert_allclose(top.normal, [0.0, 0.0, 1.0])
    assert env.ground_height_at(1.0, 0.5) == pytest.approx(0.15)
    assert env.ground_height_at(1.0, 0.75) == 0.0
    sides = env.obstacle("platforms[0].sides")
    assert len(sides.ssvs) == 8 and not sides.convex
    for tri in sides.ssvs:  # vertical walls on the footprint's edges, ground to top
        pts = tri.points_m
        assert tri.kind == "triangle" and np.ptp(pts[:, 2]) == pytest.approx(0.15)
        in_x_plane, in_y_plane = np.ptp(pts[:, 0]) < 1e-12, np.ptp(pts[:, 1]) < 1e-12
        assert in_x_plane != in_y_plane  # a wall normal to x or to y
        assert np.allclose(np.abs(pts[:, 0] - 1.0), 0.1) if in_x_plane else np.allclose(
            np.abs(pts[:, 1] - 0.5), 0.2)
    # A point in a side wall is in E; the top's inside is not (only its edges, as in the
    # paper): 5 cm above its middle the nearest SSVs are the long edges, 0.1 m aside.
    assert _point_distances(np.array([[1.1, 0.5, 0.05], [1.0, 0.5, 0.2]]),
                            env.all_ssvs()).tolist() == pytest.approx(
        [0.0, math.hypot(0.1, 0.05)], abs=1e-12)

    (post,) = env.obstacle("cylinders[0]").ssvs
    assert post.kind == "line" and post.radius_m == 0.06
    rng = np.random.default_rng(5)
    rho, phi = 0.06 * np.sqrt(rng.uniform(0, 1, 2000)), rng.uniform(0, 2 * np.pi, 2000)
    inside = np.column_stack([-0.5 + rho * np.cos(phi), 0.8 + rho * np.sin(phi),
                              rng.uniform(0.0, 0.6, 2000)])
    rim = np.column_stack([-0.5 + 0.06 * np.cos(phi[:50]), 0.8 + 0.06 * np.sin(phi[:50]),
                           np.repeat([0.0, 0.6], 25)])
    assert np.all(_point_distances(np.vstack([inside, rim]), [post]) <= 1e-12)
    # Exact at the side; above the top it reaches at most one radius (on the axis).
    side = np.column_stack([-0.5 + 0.1 * np.cos(phi[:50]), 0.8 + 0.1 * np.sin(phi[:50]),
                            rng.uniform(0.0, 0.6, 50)])
    np.testing.assert_allclose(_point_distances(side, [post]), 0.04, atol=1e-12)
    above = np.array([[-0.5, 0.8, 0.66 - 1e-9], [-0.5, 0.8, 0.661], [-0.44, 0.8, 0.601]])
    d = _point_distances(above, [post])
    assert d[0] <= 0 and d[1] == pytest.approx(0.001) and d[2] > 0


def test_a_foothold_on_a_platform_top_is_valid() -> None:
    """The platform's side walls and top edges make only strips along its edges invalid
    (grown by the foot): the foot fits on the top. The same box as an obstacle (convex,
    with a top face) makes the whole footprint invalid."""
    from lola.geometry.ground import invalid_area
    from lola.world.environment import PlatformConfig, environment_from_scenery

    platform = PlatformConfig("step", [0.2, 0.285, 0.05], [0.4, 0.23, 0.1], 0.0)
    on_top, on_edge = np.array([0.15, 0.28]), np.array([0.15, 0.17])
    # stance: the right foot at the origin; the left foot swings into +y
    ia = invalid_area([0.0, 0.0], 0.0, "left", 0.0, environment_from_scenery(
        platforms=[platform]))
    assert ia.obstacle_n_ssvs == (1,) * 12  # 8 wall triangles, 4 edges: one polygon each
    assert ia.is_invalid(np.array([on_top, on_edge])).tolist() == [False, True]
    boxed = invalid_area([0.0, 0.0], 0.0, "left", 0.0, environment_from_scenery(
        boxes=[platform]))
    assert boxed.is_invalid(on_top[None]).tolist() == [True]


def test_platform_and_cylinder_checks_name_the_field() -> None:
    from lola.world.environment import (
        CylinderObstacle, PlatformConfig, check_cylinder_obstacle, check_platform)

    check_platform(PlatformConfig())
    check_cylinder_obstacle(CylinderObstacle())
    check_platform(PlatformConfig(center_m=[0.6, 0.0, 0.0509], size_m=[0.4, 0.6, 0.1]))
    for bad, match in ((PlatformConfig(size_m=[0.4, -0.6, 0.1]), "size_m needs 3 positive"),
                       (PlatformConfig(center_m=[0.6, 0.0]), "center_m needs 3 finite"),
                       (PlatformConfig(yaw_deg=math.inf), "yaw_deg must be finite"),
                       (PlatformConfig(center_m=[0.6, 0.0, 0.052]), "center_m must put the "
                        "platform's bottom on the ground")):
        with pytest.raises(ValueError, match=match):
            check_platform(bad)
    for bad, match in ((CylinderObstacle(radius_m=0.0), "radius_m must be positive"),
                       (CylinderObstacle(height_m=math.nan), "height_m must be positive"),
                       (CylinderObstacle(center_m=[0.5, 0.3, 0.2]),
                        "center_m must put the cylinder's bottom on the ground")):
        with pytest.raises(ValueError, match=match):
            check_cylinder_obstacle(bad)
