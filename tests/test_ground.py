"""Tests of lola.geometry.ground (paper 6.1): each part against an independent oracle."""

from __future__ import annotations

from dataclasses import dataclass
import logging
import math

import numpy as np
import pytest

from lola.geometry import ground, ground_kernels, polygon
from lola.geometry.polygon import ConvexPolygon
from lola.robot.parameters import FOOT_OUTLINE_M, REACHABLE_A, REACHABLE_B


@dataclass(frozen=True)
class FakeSSV:
    """Anything with kind, points_m, radius_m is accepted by lola.geometry.ground."""

    kind: str
    points_m: np.ndarray
    radius_m: float


def rot(yaw):
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s], [s, c]])


def to_stance_frame(p, stance_xy, yaw, swing_side):
    """World points (m, 2) -> stance-foot frame with y toward the swing side."""
    local = (np.atleast_2d(p) - stance_xy) @ rot(yaw)  # R^T (p - c)
    if swing_side == "right":
        local = local * np.array([1.0, -1.0])
    return local


STANCES = [
    (np.array([0.0, 0.0]), 0.0),
    (np.array([1.3, -0.7]), 0.6),
    (np.array([-2.0, 4.0]), -2.5),
]


# ----------------------------------------------------------------------------- 6.1.1
@pytest.mark.parametrize("side", ["left", "right"])
@pytest.mark.parametrize("stance", STANCES)
def test_reachable_polygon_is_the_seven_inequalities(side, stance):
    c, yaw = stance
    poly = ground.reachable_polygon(c, yaw, side)
    v = poly.vertices
    assert v.shape == (7, 2)
    loc = to_stance_frame(v, c, yaw, side)
    res = loc @ REACHABLE_A.T - REACHABLE_B  # <= 0 inside
    assert np.all(res <= 1e-12)
    # every vertex lies on exactly two of the lines, every edge on exactly one, and each
    # inequality bounds exactly one edge
    assert np.all(np.sum(np.abs(res) < 1e-12, axis=1) == 2)
    mid = 0.5 * (loc + np.roll(loc, -1, axis=0))
    active = np.abs(mid @ REACHABLE_A.T - REACHABLE_B) < 1e-12
    assert np.all(active.sum(axis=1) == 1)
    assert sorted(np.argmax(active, axis=1).tolist()) == list(range(7))
    # points are inside iff they satisfy the inequalities (away from the boundary)
    rng = np.random.default_rng(1)
    pts = c + rng.uniform(-0.6, 0.6, size=(4000, 2))
    r = to_stance_frame(pts, c, yaw, side) @ REACHABLE_A.T - REACHABLE_B
    clear = np.abs(r).min(axis=1) > 1e-9
    assert np.array_equal(poly.contains(pts[clear], tol=0.0), np.all(r[clear] <= 0, axis=1))
    # the area lies on the swing side of the stance foot
    lateral = ((v - c) @ rot(yaw))[:, 1]
    assert np.all(lateral > 0.1) if side == "left" else np.all(lateral < -0.1)


def test_reachable_sides_mirror_each_other():
    left = ground.reachable_polygon([0.0, 0.0], 0.0, "left")
    right = ground.reachable_polygon([0.0, 0.0], 0.0, "right")
    assert left.area == pytest.approx(right.area, rel=1e-12)
    assert np.all(right.contains(left.vertices * [1.0, -1.0], tol=1e-12))


def _tiles(search, reach, pieces, rng):
    inter = search.intersection(reach)
    a_reach = inter.area if inter is not None else 0.0
    assert a_reach + sum(p.area for p in pieces) == pytest.approx(search.area, rel=1e-9)
    lo, hi = search.vertices.min(axis=0), search.vertices.max(axis=0)
    pts = rng.uniform(lo, hi, size=(5000, 2))
    pts = pts[search.contains(pts, tol=-1e-7)]  # strictly inside the search area
    sets = [reach] + list(pieces)
    loose = np.stack([s.contains(pts, tol=1e-9) for s in sets])
    strict = np.stack([s.contains(pts, tol=-1e-9) for s in sets])
    assert np.all(loose.sum(axis=0) >= 1)  # covered
    assert np.all(strict.sum(axis=0) <= 1)  # no overlap
    # the pieces are outside the reachable polygon
    outside = ~reach.contains(pts, tol=1e-9)
    assert np.all(loose[1:].any(axis=0)[outside])


@pytest.mark.parametrize("side", ["left", "right"])
@pytest.mark.parametrize("stance", STANCES)
@pytest.mark.parametrize("margin", [0.05, 0.0])
def test_kinematic_pieces_tile_the_search_area(side, stance, margin):
    rng = np.random.default_rng(2)
    c, yaw = stance
    reach = ground.reachable_polygon(c, yaw, side)
    search = ground.default_search_area(reach, margin)
    lo, hi = search.vertices.min(axis=0), search.vertices.max(axis=0)
    assert np.allclose(lo, reach.vertices.min(axis=0) - margin)
    assert np.allclose(hi, reach.vertices.max(axis=0) + margin)
    pieces = ground.kinematic_invalid_polygons(search, reach)
    assert 1 <= len(pieces) <= 7
    for p in pieces:  # clean polygons: no tiny edges, unit normals
        e = np.roll(p.vertices, -1, axis=0) - p.vertices
        assert np.all(np.linalg.norm(e, axis=1) > 1e-9)
        assert np.allclose(np.linalg.norm(p.A, axis=1), 1.0)
    _tiles(search, reach, pieces, rng)
    ia = ground.invalid_area(c, yaw, side, 0.0, [], search_area=search)
    assert len(ia.kinematic) == len(pieces)
    for p, q in zip(ia.kinematic, pieces):
        assert np.allclose(p.vertices, q.vertices)


def test_kinematic_pieces_with_a_search_area_cutting_the_reachable_polygon():
    rng = np.random.default_rng(3)
    reach = ground.reachable_polygon([0.2, -0.1], 0.3, "left")
    quad = np.array([[-0.2, -0.1], [0.3, 0.0], [0.2, 0.35], [-0.1, 0.3]])
    search = ConvexPolygon(quad @ rot(0.4).T).translated([0.2, 0.1])
    assert search.intersection(reach).area < 0.9 * reach.area
    pieces = ground.kinematic_invalid_polygons(search, reach)
    _tiles(search, reach, pieces, rng)


# ----------------------------------------------------------------------------- 6.1.2
def random_ssv(kind, rng, radius=None):
    k = {"point": 1, "line": 2, "triangle": 3}[kind]
    pts = rng.uniform([-0.3, -0.3, 0.0], [0.3, 0.3, 0.4], size=(k, 3))
    r = rng.uniform(0.0, 0.08) if radius is None else radius
    return FakeSSV(kind, pts, r)


def ssv_samples(ssv, rng, n=6000):
    """Points of the SSV volume (core point + vector of length <= r), projected to xy;
    half of them on the swept surface (length exactly r)."""
    k = len(ssv.points_m)
    w = rng.dirichlet(np.ones(k), size=n)
    core = w @ ssv.points_m
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    length = ssv.radius_m * np.where(np.arange(n) % 2 == 0, 1.0, rng.uniform(size=n) ** (1 / 3))
    # also the core's own vertices pushed horizontally, the extreme points of the projection
    th = rng.uniform(0, 2 * math.pi, size=n)
    horiz = np.column_stack((np.cos(th), np.sin(th), np.zeros(n)))
    pts = core + d * length[:, None]
    ext = ssv.points_m[np.arange(n) % k] + ssv.radius_m * horiz
    return np.vstack((pts, ext))[:, :2]


def exact_projected_area(ssv):
    """Steiner: area(K + disc_r) = area(K) + perimeter(K) r + pi r^2, K the projected core
    (point: 0, 0; segment: 0, 2L; triangle: |cross|/2, sum of the sides)."""
    p = ssv.points_m[:, :2]
    r = ssv.radius_m
    if len(p) == 1:
        a, per = 0.0, 0.0
    elif len(p) == 2:
        a, per = 0.0, 2.0 * np.linalg.norm(p[1] - p[0])
    else:
        e1, e2 = p[1] - p[0], p[2] - p[0]
        a = 0.5 * abs(e1[0] * e2[1] - e1[1] * e2[0])
        per = sum(np.linalg.norm(p[(i + 1) % 3] - p[i]) for i in range(3))
    return a + per * r + math.pi * r * r


def dist_to_core_hull(x, core2d):
    """Distance of each point x (m, 2) to the convex hull of 1-3 points (brute force)."""
    k = len(core2d)
    if k == 1:
        return np.linalg.norm(x - core2d[0], axis=1)

    def seg(a, b):
        d = b - a
        L2 = max(float(d @ d), 1e-300)
        t = np.clip((x - a) @ d / L2, 0.0, 1.0)
        return np.linalg.norm(x - (a + t[:, None] * d), axis=1)

    if k == 2:
        return seg(core2d[0], core2d[1])
    dmin = np.minimum(np.minimum(seg(core2d[0], core2d[1]), seg(core2d[1], core2d[2])),
                      seg(core2d[2], core2d[0]))
    # inside the triangle: barycentric signs
    a, b, c = core2d
    def cr(u, v, q):
        return (v[0] - u[0]) * (q[:, 1] - u[1]) - (v[1] - u[1]) * (q[:, 0] - u[0])
    s1, s2, s3 = cr(a, b, x), cr(b, c, x), cr(c, a, x)
    inside = ((s1 >= 0) & (s2 >= 0) & (s3 >= 0)) | ((s1 <= 0) & (s2 <= 0) & (s3 <= 0))
    return np.where(inside, 0.0, dmin)


@pytest.mark.parametrize("n_circle", [6, 8, 16])
@pytest.mark.parametrize("kind", ["point", "line", "triangle"])
def test_ssv_polygon_contains_projection_and_is_tight(kind, n_circle):
    rng = np.random.default_rng(10 + n_circle)
    factor = ground.circumscribed_area_factor(n_circle)
    assert factor == pytest.approx(1.0 / math.cos(math.pi / n_circle))
    ssvs = [random_ssv(kind, rng) for _ in range(15)]
    # special cases: vertical line, vertical triangle (collinear projection), zero radius
    ssvs.append(FakeSSV("line", np.array([[0.1, 0.2, 0.0], [0.1, 0.2, 0.5]]), 0.04))
    ssvs.append(FakeSSV("triangle", np.array([[0.0, 0.0, 0.0], [0.2, 0.1, 0.3],
                                               [0.1, 0.05, 0.6]]), 0.03))
    ssvs.append(random_ssv(kind, rng, radius=0.0))
    for ssv in ssvs:
        poly = ground.ssv_ground_polygon(ssv, n_circle)
        pts = ssv_samples(ssv, rng)
        assert np.all(poly.contains(pts, tol=1e-12)), ssv
        exact = exact_projected_area(ssv)
        if ssv.radius_m >= 1e-3:  # (radius floored at MIN_SSV_RADIUS_M)
            assert exact * (1 - 1e-9) <= poly.area <= factor * exact + 1e-12
        # no vertex further from the projected core than the circumradius
        R = max(ssv.radius_m, ground_kernels.MIN_SSV_RADIUS_M) / math.cos(math.pi / n_circle)
        assert np.all(dist_to_core_hull(poly.vertices, ssv.points_m[:, :2]) <= R + 1e-12)


def test_sphere_polygon_is_the_circumscribed_regular_polygon():
    ssv = FakeSSV("point", np.array([[0.4, -0.2, 0.3]]), 0.05)
    poly = ground.ssv_ground_polygon(ssv, 8)
    assert poly.n_edges == 8
    assert poly.area == pytest.approx(8 * 0.05**2 * math.tan(math.pi / 8), rel=1e-12)
    assert np.allclose(poly.b - poly.A @ np.array([0.4, -0.2]), 0.05)  # inradius


def test_ssv_top_and_bad_input():
    ssv = FakeSSV("line", np.array([[0.0, 0.0, 0.1], [0.1, 0.0, 0.3]]), 0.05)
    assert ground.ssv_top_m(ssv) == pytest.approx(0.35)
    with pytest.raises(ValueError, match="kind"):
        ground.ssv_ground_polygon(FakeSSV("box", np.zeros((1, 3)), 0.1))
    with pytest.raises(ValueError, match="shape"):
        ground.ssv_ground_polygon(FakeSSV("line", np.zeros((1, 3)), 0.1))
    with pytest.raises(ValueError, match="radius"):
        ground.ssv_ground_polygon(FakeSSV("point", np.zeros((1, 3)), -0.1))
    with pytest.raises(ValueError, match="finite"):
        ground.ssv_ground_polygon(FakeSSV("point", np.full((1, 3), np.nan), 0.1))
    with pytest.raises(ValueError, match="n_circle"):
        ground.ssv_ground_polygon(ssv, 2)
    with pytest.raises(ValueError, match="swing_side"):
        ground.reachable_polygon([0, 0], 0.0, "middle")
    with pytest.raises(ValueError, match="stance_xy"):
        ground.reachable_polygon([np.nan, 0], 0.0, "left")


# ----------------------------------------------------------------------------- 6.1.3
def segment_meets_polygon(s, x, poly, tol):
    """Cyrus-Beck: for each point x (m, 2), does the segment [s, x] meet the polygon grown
    by tol (tol < 0: shrunk)?"""
    A, b = poly.A, poly.b + tol
    d = x - s  # (m, 2)
    t0 = np.zeros(len(x))
    t1 = np.ones(len(x))
    ok = np.ones(len(x), dtype=bool)
    for a, bb in zip(A, b):
        num = bb - a @ s  # a.(s + t d) <= bb  <=>  t (a.d) <= num
        den = d @ a
        par = np.abs(den) < 1e-15
        ok &= ~(par & (num < 0))
        with np.errstate(divide="ignore", invalid="ignore"):
            t = num / den
        t1 = np.where(~par & (den > 0), np.minimum(t1, t), t1)
        t0 = np.where(~par & (den < 0), np.maximum(t0, t), t0)
    return ok & (t0 <= t1)


@pytest.mark.parametrize("case", range(6))
def test_large_obstacle_covers_exactly_the_region_behind_it(case):
    rng = np.random.default_rng(100 + case)
    c = rng.uniform(-1, 1, size=2)
    yaw = rng.uniform(-math.pi, math.pi)
    side = ["left", "right"][case % 2]
    reach = ground.reachable_polygon(c, yaw, side)
    search = ground.default_search_area(reach)
    kind = ["point", "line", "triangle"][case % 3]
    # an obstacle near the middle of the reachable area (partly outside it sometimes)
    centre = reach.centroid + rng.uniform(-0.12, 0.12, size=2)
    pts = np.column_stack((centre + rng.uniform(-0.08, 0.08, size=(3, 2)), np.full(3, 0.3)))
    ssv = FakeSSV(kind, pts[: {"point": 1, "line": 2, "triangle": 3}[kind]], 0.03)
    obst = ground.ssv_ground_polygon(ssv)
    check_shadow(obst, c, search, reach)


def check_shadow(obst, c, search, reach):
    big = ground.enlarge_large_obstacle(obst, c, search)
    assert np.all(big.contains(obst.vertices, tol=1e-9))
    lo, hi = search.vertices.min(axis=0), search.vertices.max(axis=0)
    g = np.stack(np.meshgrid(np.linspace(lo[0], hi[0], 90), np.linspace(lo[1], hi[1], 90)),
                 -1).reshape(-1, 2)
    behind = segment_meets_polygon(c, g, obst, 1e-9)
    assert behind.sum() > 20
    # covers every grid point whose segment from the stance foot meets the obstacle ...
    assert np.all(big.contains(g[behind], tol=1e-9))
    in_reach = reach.contains(g, tol=0.0)
    assert np.any(behind & in_reach)
    # ... and nothing else (inside the search box)
    strictly = big.contains(g, tol=-1e-9)
    assert np.all(segment_meets_polygon(c, g[strictly], obst, 1e-6))


@pytest.mark.parametrize("gap_m", [1e-2, 1e-4])
def test_large_obstacle_right_next_to_the_stance_foot(gap_m):
    c = np.array([0.0, 0.0])
    reach = ground.reachable_polygon(c, 0.0, "left")
    search = ground.default_search_area(reach)
    # a wall just beside the stance foot: seen under almost 180 degrees
    wall = ConvexPolygon([[-0.15, gap_m], [0.3, gap_m], [0.3, gap_m + 0.05],
                          [-0.15, gap_m + 0.05]])
    check_shadow(wall, c, search, reach)


def test_large_obstacle_with_stance_foot_inside_is_left_unchanged(caplog):
    obst = ConvexPolygon([[0, 0], [1, 0], [1, 1], [0, 1]])
    bound = ConvexPolygon([[-2, -2], [2, -2], [2, 2], [-2, 2]])
    with caplog.at_level(logging.WARNING, logger="lola.geometry.ground"):
        out = ground.enlarge_large_obstacle(obst, [0.5, 0.5], bound)
    assert out is obst
    assert "inside" in caplog.text


# ----------------------------------------------------------------------------- 6.1.4
def sat_gap(P, Q):
    """Largest separating gap of two convex polygons over their edge normals (> 0:
    disjoint, < 0: overlapping by that depth)."""
    best = -np.inf
    for V, W in ((P, Q), (Q, P)):
        e = np.roll(V, -1, axis=0) - V
        n = np.column_stack((e[:, 1], -e[:, 0]))
        n /= np.linalg.norm(n, axis=1, keepdims=True)
        best = max(best, float(np.max((W @ n.T).min(axis=0) - (V @ n.T).max(axis=0))))
    return best


@pytest.mark.parametrize("yaw", [0.0, 0.35, -1.2, 2.9])
@pytest.mark.parametrize("kind", ["point", "line", "triangle"])
def test_foot_enlargement_is_the_set_of_overlapping_footholds(kind, yaw):
    rng = np.random.default_rng(int(1000 * (yaw + 2)) + len(kind))
    ssv = random_ssv(kind, rng, radius=0.04)
    obst = ground.ssv_ground_polygon(ssv)
    big = ground.enlarge_by_foot(obst, yaw)
    assert big.area == pytest.approx(
        obst.minkowski_sum(ConvexPolygon(-(FOOT_OUTLINE_M @ rot(yaw).T))).area, rel=1e-12)
    lo = obst.vertices.min(axis=0) - 0.3
    hi = obst.vertices.max(axis=0) + 0.3
    g = np.stack(np.meshgrid(np.linspace(lo[0], hi[0], 45), np.linspace(lo[1], hi[1], 45)),
                 -1).reshape(-1, 2)
    foot = FOOT_OUTLINE_M @ rot(yaw).T
    n_in = 0
    for p in g:
        gap = sat_gap(foot + p, obst.vertices)
        if abs(gap) < 1e-9:
            continue
        assert big.contains(p, tol=1e-12) == (gap < 0), (p, gap)
        n_in += gap < 0
    assert 50 < n_in < len(g) - 50


# ----------------------------------------------------------------------------- 6.1
def test_invalid_area_matches_a_brute_force_classification():
    rng = np.random.default_rng(7)
    c, yaw, side, foot_yaw = np.array([0.3, -0.2]), 0.25, "right", 0.4
    reach = ground.reachable_polygon(c, yaw, side)
    ctr = reach.centroid
    fwd, lat = rot(yaw)[:, 0], rot(yaw)[:, 1]  # stance-foot axes (swing side is -lat)
    ssvs = [
        FakeSSV("point", np.array([[*(ctr + 0.25 * fwd - 0.05 * lat), 0.05]]), 0.03),  # low
        FakeSSV("line", np.array([[*(ctr - 0.3 * fwd), 0.02],
                                  [*(ctr - 0.25 * fwd - 0.1 * lat), 0.1]]), 0.02),  # low
        FakeSSV("triangle", np.array([[*(ctr + 0.05 * fwd), 0.0],
                                      [*(ctr + 0.07 * fwd - 0.02 * lat), 0.5],
                                      [*(ctr + 0.1 * fwd), 0.0]]), 0.02),  # large
        FakeSSV("point", np.array([[*(c + [5.0, 5.0]), 0.0]]), 0.05),  # far away
    ]
    ia = ground.invalid_area(c, yaw, side, foot_yaw, ssvs, max_step_over_height_m=0.15)
    assert ia.obstacle_indices == (0, 1, 2)
    assert ia.obstacle_is_large == (False, False, True)
    assert len(ia.all) == len(ia.kinematic) + 3
    assert np.allclose(ia.reachable.vertices, reach.vertices)
    search = ia.search_area
    lo, hi = search.vertices.min(axis=0), search.vertices.max(axis=0)
    g = rng.uniform(lo, hi, size=(1500, 2))
    got = ia.is_invalid(g)
    foot = FOOT_OUTLINE_M @ rot(foot_yaw).T
    polys = [ground.ssv_ground_polygon(s) for s in ssvs[:3]]
    shadow = ground.enlarge_large_obstacle(polys[2], c, search)  # checked on its own above
    # dense points of the foot outline's interior, for a direct shadow oracle
    u = np.linspace(0.0, 1.0, 7)
    fl = FOOT_OUTLINE_M
    foot_pts = np.array([[x, y] for x in fl[0, 0] + u * (fl[1, 0] - fl[0, 0])
                         for y in fl[0, 1] + u * (fl[2, 1] - fl[1, 1])]) @ rot(foot_yaw).T
    n_checked = 0
    for p, bad in zip(g, got):
        in_reach = reach.contains(p, tol=0.0)
        gaps = [sat_gap(foot + p, P.vertices) for P in (polys[0], polys[1], shadow)]
        if min(abs(gp) for gp in gaps) < 1e-9 or reach.signed_distance(p) ** 2 < 1e-18:
            continue
        n_checked += 1
        assert bad == ((not in_reach) or min(gaps) < 0), p
        # independent: a foot point whose segment from the stance foot meets the tall
        # obstacle makes the foothold invalid
        if segment_meets_polygon(c, foot_pts + p, polys[2], -1e-9).any():
            assert bad, p
    assert n_checked > 1400
    in_reach_all = reach.contains(g, tol=0.0)
    assert np.sum(~got) > 50 and np.sum(got & in_reach_all) > 50  # both classes in reach
    # the low obstacles alone are never enlarged beyond the foot Minkowski sum
    for k in (0, 1):
        assert ia.enlarged[k].area == pytest.approx(
            ground.enlarge_by_foot(ia.obstacles[k], foot_yaw).area, rel=1e-12)


def test_tall_obstacle_between_stance_foot_and_reach_casts_its_shadow():
    c = np.array([0.0, 0.0])
    # a post at y = 0.06 (outside the reachable area, which starts at y = 0.16)
    post = FakeSSV("point", np.array([[0.1, 0.06, 0.5]]), 0.02)
    far_from_reach = ground.enlarge_by_foot(ground.ssv_ground_polygon(post), 0.0)
    reach = ground.reachable_polygon(c, 0.0, "left")
    tall = ground.invalid_area(c, 0.0, "left", 0.0, [post])
    low = ground.invalid_area(c, 0.0, "left", 0.0, [post], max_step_over_height_m=1.0)
    assert tall.obstacle_indices == (0,) and tall.obstacle_is_large == (True,)
    behind = 0.35 / np.linalg.norm([0.1, 0.06]) * np.array([0.1, 0.06])
    assert reach.contains(behind)
    assert tall.enlarged[0].contains(behind)
    assert tall.is_invalid(behind[None])[0]
    # low: even grown by the foot the post stays outside the reachable area: dropped
    assert far_from_reach.intersection(reach) is None
    assert low.obstacle_indices == ()
    assert not low.is_invalid(behind[None])[0]


def test_obstacle_polygons_keeps_what_reaches_the_reachable_area():
    c = np.array([0.0, 0.0])
    reach = ground.reachable_polygon(c, 0.0, "left")
    # centre 0.22 m beyond the front edge x = 0.40: raw polygon outside, foot reaches in
    near = FakeSSV("point", np.array([[0.40 + 0.03 + 0.14, 0.22, 0.0]]), 0.03)
    far = FakeSSV("point", np.array([[1.5, 0.22, 0.0]]), 0.03)
    inside = FakeSSV("line", np.array([[0.1, 0.3, 0.0], [0.2, 0.3, 0.05]]), 0.02)
    out = ground.obstacle_polygons([near, far, inside], reach, c, 0.0)
    assert [o.index for o in out] == [0, 2]
    assert ground.ssv_ground_polygon(near).intersection(reach) is None
    for o in out:
        assert not o.is_large
        assert o.enlarged.intersection(reach) is not None
        assert o.top_m == pytest.approx(ground.ssv_top_m([near, far, inside][o.index]))


def test_invalid_area_without_obstacles_and_custom_search_area():
    c = np.array([0.5, 0.5])
    reach = ground.reachable_polygon(c, 1.0, "left")
    search = ground.default_search_area(reach, margin_m=0.2)
    ia = ground.invalid_area(c, 1.0, "left", 1.0, [], search_area=search)
    assert ia.obstacles == () and ia.enlarged == ()
    assert ia.search_area.area == pytest.approx(search.area)
    assert sum(p.area for p in ia.all) == pytest.approx(search.area - reach.area, rel=1e-9)


def test_real_ssvs_packed_and_unpacked_give_the_same_invalid_area():
    ssv_mod = pytest.importorskip("lola.geometry.ssv")
    ssvs = [
        ssv_mod.PointSSV([0.25, 0.3, 0.05], 0.04),
        ssv_mod.LineSSV([0.0, 0.2, 0.0], [0.1, 0.35, 0.3], 0.03),
        ssv_mod.TriangleSSV([0.3, 0.2, 0.0], [0.35, 0.25, 0.0], [0.3, 0.3, 0.1], 0.02),
    ]
    a = ground.invalid_area([0.0, 0.0], 0.0, "left", 0.2, ssvs)
    b = ground.invalid_area([0.0, 0.0], 0.0, "left", 0.2, ssv_mod.pack_ssvs(ssvs))
    assert a.obstacle_indices == b.obstacle_indices == (0, 1, 2)
    assert a.obstacle_is_large == b.obstacle_is_large == (False, True, False)
    for u, v in zip(a.all_vertices, b.all_vertices):
        assert np.array_equal(u, v)
    for s, p in zip(ssvs, a.obstacles):
        assert np.allclose(p.vertices, ground.ssv_ground_polygon(s).vertices)
    V, A, bb, n = a.packed()
    assert V.shape[0] == len(a.all) and np.all(n == [p.n_edges for p in a.all])
    for k, p in enumerate(a.all):
        assert np.allclose(A[k, : n[k]], p.A) and np.allclose(bb[k, : n[k]], p.b)


def test_invalid_area_bad_input():
    with pytest.raises(ValueError, match="swing_side"):
        ground.invalid_area([0, 0], 0.0, "up", 0.0)
    with pytest.raises(ValueError, match="stance_xy"):
        ground.invalid_area([0, np.inf], 0.0, "left", 0.0)
    with pytest.raises(ValueError, match="foot_yaw_rad"):
        ground.invalid_area([0, 0], 0.0, "left", np.nan)
    with pytest.raises(ValueError, match="SSV 1"):
        ground.invalid_area([0, 0], 0.0, "left", 0.0,
                            [FakeSSV("point", np.zeros((1, 3)), 0.1),
                             FakeSSV("point", np.full((1, 3), np.nan), 0.1)])
    with pytest.raises(ValueError, match="SSV 0"):
        ground.invalid_area([0, 0], 0.0, "left", 0.0, [FakeSSV("blob", np.zeros((1, 3)), 0.1)])


# ----------------------------------------------------------------------------- kernels
def test_minkowski_merge_equals_the_hull_of_all_vertex_sums():
    """The O(n + k) edge merge against the hull of the n * k pairwise sums, also for points,
    segments and parallel edges."""
    rng = np.random.default_rng(31)
    for _ in range(3000):
        polys = []
        for n in rng.integers(1, 10, size=2):
            pts = rng.normal(size=(n, 2)) * rng.uniform(0.01, 1.0)
            if rng.random() < 0.3:
                pts = np.round(pts, 1)  # parallel edges and repeated points
            out = np.empty((n + 1, 2))
            m = polygon.hull_ccw(pts, n, out)
            v = out[:m]
            polys.append(v[np.r_[True, np.any(np.diff(v, axis=0) != 0, axis=1)]])
        v, w = polys
        if rng.random() < 0.3:
            w = -(FOOT_OUTLINE_M @ rot(rng.uniform(-3, 3)).T)
        got = np.empty((len(v) + len(w) + 1, 2))
        m1 = ground_kernels.minkowski_sum(v, len(v), w, len(w), got)
        ref = np.empty((len(v) * len(w) + 1, 2))
        m2 = ground_kernels.minkowski_sum_hull(v, len(v), w, len(w), ref)
        if m2 < 3:
            assert m1 < 3
            continue
        assert m1 == m2
        k = int(np.argmin(np.linalg.norm(got[:m1] - ref[0], axis=1)))
        np.testing.assert_allclose(np.roll(got[:m1], -k, axis=0), ref[:m2], atol=1e-12)


# ----------------------------------------------------------------------------- convex groups
def _box_scene(rng, n_boxes=4, tall=None):
    """E with random boxes around a stance foot (none overlapping the stance foot), the
    stance pose and the foot yaw."""
    from lola.geometry.ground import foot_outline_world
    from lola.world.environment import EnvironmentModel, box_obstacle

    c = rng.uniform(-1.0, 1.0, 2)
    yaw = rng.uniform(-math.pi, math.pi)
    foot = ConvexPolygon(foot_outline_world(c, yaw))
    env = EnvironmentModel()
    while len(env.obstacles) < n_boxes:
        h = rng.uniform(0.02, 0.25) if tall is None else (0.3 if tall else 0.1)
        size = [rng.uniform(0.03, 0.15), rng.uniform(0.03, 0.15), h]
        centre = c + rot(yaw) @ [rng.uniform(-0.3, 0.5), rng.uniform(0.0, 0.5)]
        ob = box_obstacle(len(env.obstacles), [*centre, 0.5 * h], size,
                          rng.uniform(-math.pi, math.pi), rng.choice([0.0, 0.01]),
                          solid=False)
        if all(foot.intersection(ground.ssv_ground_polygon(s)) is None for s in ob.ssvs):
            env.add_obstacle(ob)
    return env, c, yaw, yaw + rng.uniform(-0.3, 0.3)


@pytest.mark.parametrize("tall", [None, True, False])
def test_convex_obstacle_is_one_polygon_with_the_same_invalid_area(tall):
    """A box flagged convex (box_obstacle) gives one polygon instead of 12 per-SSV ones, and
    exactly the same invalid area (its top face covers its footprint, so the shadow of the
    hull is the union of the per-SSV shadows)."""
    rng = np.random.default_rng(41 if tall is None else 42 + tall)
    n_per, n_grp = 0, 0
    for _ in range(25):
        env, c, yaw, fyaw = _box_scene(rng, tall=tall)
        per_ssv = ground.invalid_area(c, yaw, "left", fyaw, list(env.all_ssvs()))
        grouped = ground.invalid_area(c, yaw, "left", fyaw, env)
        assert grouped.obstacle_n_ssvs == (12,) * len(grouped.obstacles)
        assert set(grouped.obstacle_indices) <= {12 * k for k in range(4)}
        assert per_ssv.obstacle_n_ssvs == (1,) * len(per_ssv.obstacles)
        n_per += len(per_ssv.enlarged)
        n_grp += len(grouped.enlarged)
        lo = per_ssv.search_area_vertices.min(axis=0)
        hi = per_ssv.search_area_vertices.max(axis=0)
        p = rng.uniform(lo, hi, size=(3000, 2))
        assert np.array_equal(per_ssv.is_invalid(p), grouped.is_invalid(p))
        # the group's ground polygon is the box footprint (grown by the SSV radius)
        for k, v in zip(grouped.obstacle_indices, grouped.obstacles):
            ob = env.obstacles[k // 12]
            corners = np.vstack([s.points_m[:, :2] for s in ob.ssvs])
            r = ob.ssvs[0].radius_m
            foot = ConvexPolygon(corners)
            assert np.all(v.contains(corners, tol=1e-12))
            if r == 0.0:
                assert v.n_edges == 4  # the exact rectangle
                assert v.area == pytest.approx(foot.area, rel=1e-12)
            else:  # rectangle + circumscribed octagon of the radius (Steiner)
                octagon = 8 * r * r * math.tan(math.pi / 8)
                grown = foot.area + r * sum(np.linalg.norm(np.roll(foot.vertices, -1, 0)
                                                           - foot.vertices, axis=1))
                assert grown + math.pi * r * r <= v.area <= grown / math.cos(math.pi / 8) \
                    + octagon + 1e-12
    assert n_grp * 8 <= n_per  # ~12 times fewer polygons


def test_convex_group_of_mixed_ssvs_is_the_hull_of_their_polygons():
    ssvs = [FakeSSV("point", np.array([[0.3, 0.3, 0.05]]), 0.04),
            FakeSSV("line", np.array([[0.2, 0.25, 0.05], [0.35, 0.4, 0.1]]), 0.02),
            FakeSSV("triangle", np.array([[0.25, 0.3, 0.0], [0.3, 0.35, 0.0],
                                          [0.22, 0.38, 0.12]]), 0.0)]
    ia = ground.invalid_area([0.0, 0.0], 0.0, "left", 0.2, ssvs, convex_groups=[5, 5, 5])
    assert ia.obstacle_indices == (0,) and ia.obstacle_n_ssvs == (3,)
    hull = ConvexPolygon(np.vstack([ground.ssv_ground_polygon(s).vertices for s in ssvs]))
    np.testing.assert_allclose(ia.obstacles[0].area, hull.area, rtol=1e-12)
    assert np.all(hull.contains(ia.obstacles[0].vertices, tol=1e-12))
    # two groups and an SSV on its own, groups given out of order
    ia2 = ground.invalid_area([0.0, 0.0], 0.0, "left", 0.2, ssvs, convex_groups=[1, -1, 1])
    assert ia2.obstacle_indices == (0, 1) and ia2.obstacle_n_ssvs == (2, 1)
    with pytest.raises(ValueError, match="convex_groups"):
        ground.invalid_area([0.0, 0.0], 0.0, "left", 0.2, ssvs, convex_groups=[1, 1])
    with pytest.raises(ValueError, match="convex_groups"):
        ground.invalid_area([0.0, 0.0], 0.0, "left", 0.2, ssvs, convex_groups=[0.5, 1, 1])


def test_convex_group_partly_tall_is_conservative():
    """A convex obstacle only partly above the step-over height: the shadow of the whole
    hull covers the per-SSV shadows (a superset: safe)."""
    ssvs = [FakeSSV("triangle", np.array([[0.1, 0.25, 0.0], [0.2, 0.25, 0.0],
                                          [0.15, 0.3, 0.0]]), 0.0),  # low part
            FakeSSV("point", np.array([[0.2, 0.3, 0.3]]), 0.02)]  # tall part
    per = ground.invalid_area([0.0, 0.0], 0.0, "left", 0.0, ssvs)
    grp = ground.invalid_area([0.0, 0.0], 0.0, "left", 0.0, ssvs, convex_groups=[0, 0])
    assert grp.obstacle_is_large == (True,)
    rng = np.random.default_rng(5)
    lo, hi = per.search_area_vertices.min(axis=0), per.search_area_vertices.max(axis=0)
    p = rng.uniform(lo, hi, size=(20000, 2))
    a, b = per.is_invalid(p), grp.is_invalid(p)
    assert np.all(b[a]) and np.count_nonzero(b & ~a) > 100


@pytest.mark.parametrize("grouped", [False, True])
def test_shadow_is_not_cut_short_next_to_the_search_area(grouped):
    """A tall obstacle whose shadow leaves the search area's bounding box: a foothold in the
    reachable area whose foot reaches into the shadow only beyond that box is invalid too
    (the shadows are cut at the box grown by the foot's extent; cut at the box itself, 10
    of these footholds were missed)."""
    c = np.array([0.0, 0.0])
    ia0 = ground.invalid_area(c, 0.0, "left", 0.0, [])
    lo = ia0.search_area_vertices.min(axis=0)
    hi = ia0.search_area_vertices.max(axis=0)
    # a post 7 cm inside the search area's +x side: its shadow runs out of the box
    post = FakeSSV("point", np.array([[hi[0] - 0.07, 0.2, 0.4]]), 0.02)
    ia = ground.invalid_area(c, 0.0, "left", 0.0, [post],
                             convex_groups=[0] if grouped else None)
    obst = ground.ssv_ground_polygon(post)
    g = np.stack(np.meshgrid(np.linspace(lo[0], hi[0], 120), np.linspace(lo[1], hi[1], 120)),
                 -1).reshape(-1, 2)
    g = g[ia.reachable.contains(g, tol=-1e-9)]  # (outside it everything is invalid)
    u = np.linspace(0.0, 1.0, 21)
    fl = FOOT_OUTLINE_M
    foot_pts = np.array([[x, y] for x in fl[0, 0] + u * (fl[1, 0] - fl[0, 0])
                         for y in fl[0, 1] + u * (fl[2, 1] - fl[1, 1])])
    q = (g[:, None, :] + foot_pts[None]).reshape(-1, 2)
    hit = segment_meets_polygon(c, q, obst, -1e-9).reshape(len(g), -1)
    in_box = ia.search_area.contains(q, tol=0.0).reshape(len(g), -1)
    oracle = hit.any(axis=1)
    only_beyond = oracle & ~np.any(hit & in_box, axis=1)
    assert only_beyond.sum() >= 5
    got = ia.is_invalid(g)
    assert np.all(got[oracle]), g[oracle & ~got]
