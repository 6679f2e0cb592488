"""Algorithm 1 (safe regions) and the closest point in regions, against independent oracles:
a raster of the valid area (its own small numba kernel) and brute-force projections."""

import math

import numpy as np
import pytest
from numba import njit

from lola.geometry import ConvexPolygon
from lola.geometry.safe_foothold import random_scene
from lola.geometry.safe_regions import (
    PackedRegions,
    closest_point_in_regions,
    find_convex_regions,
)

# raster offsets (fractions of the raster step) chosen so that raster points do not fall
# exactly on the scenes' axis-aligned or 45-degree lines
_OFF = (0.3183098861837907, 0.2718281828459045)


@njit(cache=True)
def _raster(lo_x, lo_y, nx, ny, h, ox, oy, sA, sb, oA, ob, on, RA, Rb, Rn):
    """(number of valid raster points, number of those inside some region)."""
    n_valid = 0
    n_cov = 0
    for j in range(ny):
        y = lo_y + (j + oy) * h
        for i in range(nx):
            x = lo_x + (i + ox) * h
            ok = True
            for r in range(sb.shape[0]):
                if sA[r, 0] * x + sA[r, 1] * y > sb[r]:
                    ok = False
            for k in range(on.shape[0]):
                if not ok:
                    break
                strictly_in = True
                for r in range(on[k]):
                    if oA[k, r, 0] * x + oA[k, r, 1] * y - ob[k, r] >= 0.0:
                        strictly_in = False
                if strictly_in:
                    ok = False
            if not ok:
                continue
            n_valid += 1
            for g in range(Rn.shape[0]):
                inside = True
                for r in range(Rn[g]):
                    if RA[g, r, 0] * x + RA[g, r, 1] * y - Rb[g, r] > 0.0:
                        inside = False
                if inside:
                    n_cov += 1
                    break
    return n_valid, n_cov


def _pack(polys, pad=3):
    P = len(polys)
    N = max([p.n_edges for p in polys] + [pad])
    A = np.zeros((P, N, 2))
    b = np.zeros((P, N))
    n = np.zeros(P, dtype=np.int64)
    for k, p in enumerate(polys):
        A[k, : p.n_edges] = p.A
        b[k, : p.n_edges] = p.b
        n[k] = p.n_edges
    return A, b, n


def coverage(search, invalid, regions, h):
    lo = search.vertices.min(axis=0)
    hi = search.vertices.max(axis=0)
    nx = int(math.ceil((hi[0] - lo[0]) / h))
    ny = int(math.ceil((hi[1] - lo[1]) / h))
    oA, ob, on = _pack(invalid)
    RA, Rb, Rn = _pack(regions)
    return _raster(lo[0], lo[1], nx, ny, h, _OFF[0], _OFF[1], np.array(search.A),
                   np.array(search.b), oA, ob, on, RA, Rb, Rn)


def check_regions_valid(rng, search, invalid, regions, tol=1e-9):
    """Region vertices and random interior points: in the search area, in no invalid
    polygon's interior."""
    for r in regions:
        w = rng.dirichlet(np.ones(r.n_edges), size=20)
        pts = np.vstack((r.vertices, w @ r.vertices))
        assert np.all(search.contains(pts, tol=tol)), "region leaves the search area"
        for p in invalid:
            depth = np.max(pts @ p.A.T - p.b, axis=1)  # < 0 strictly inside p
            assert np.all(depth >= -tol), "region overlaps an invalid polygon"


def run_scenes(n_scenes, seed, raster_h):
    rng = np.random.default_rng(seed)
    worst = 1.0
    n_nonempty = 0
    for _ in range(n_scenes):
        search, invalid = random_scene(rng)
        first = None
        if rng.uniform() < 0.5:  # a valid first seed, found by rejection
            lo, hi = search.vertices.min(axis=0), search.vertices.max(axis=0)
            for _ in range(50):
                c = rng.uniform(lo, hi)
                if search.contains(c) and all(np.max(p.A @ c - p.b) >= 0 for p in invalid):
                    first = c
                    break
        regions = find_convex_regions(search, invalid, first)
        check_regions_valid(rng, search, invalid, regions)
        if first is not None and regions:
            assert regions[0].contains(first, tol=1e-9)  # the first seed is grown first
        n_valid, n_cov = coverage(search, invalid, regions, raster_h)
        if n_valid:
            n_nonempty += 1
            assert n_cov >= 0.99 * n_valid, f"coverage {n_cov / n_valid:.4f}"
            worst = min(worst, n_cov / n_valid)
    return worst, n_nonempty


def test_regions_valid_and_cover_random_scenes():
    worst, n_nonempty = run_scenes(2000, seed=0, raster_h=0.006)
    assert n_nonempty > 1900
    assert worst >= 0.99


@pytest.mark.slow
def test_regions_valid_and_cover_random_scenes_long():
    worst, _ = run_scenes(8000, seed=1, raster_h=0.004)
    assert worst >= 0.99


def test_plain_algorithm_valid_and_refinement_adds_coverage():
    rng = np.random.default_rng(2)
    tot_plain = tot_ref = tot_valid = 0
    for _ in range(300):
        search, invalid = random_scene(rng)
        plain = find_convex_regions(search, invalid, None, refine=False)
        ref = find_convex_regions(search, invalid, None)
        check_regions_valid(rng, search, invalid, plain)
        nv, nc_plain = coverage(search, invalid, plain, 0.006)
        _, nc_ref = coverage(search, invalid, ref, 0.006)
        assert nc_ref >= nc_plain
        tot_plain += nc_plain
        tot_ref += nc_ref
        tot_valid += nv
    assert tot_ref == tot_valid  # the refined regions cover every valid raster point
    assert 0.95 * tot_valid < tot_plain <= tot_ref


def test_touching_obstacle_exact_regions():
    # unit square minus a vertical band: exactly two valid rectangles, touching the band
    search = ConvexPolygon([[0, 0], [1, 0], [1, 1], [0, 1]])
    band = ConvexPolygon([[0.4, -0.5], [0.6, -0.5], [0.6, 1.5], [0.4, 1.5]])
    regions = find_convex_regions(search, [band], [0.1, 0.5])
    assert len(regions) == 2
    areas = sorted(r.area for r in regions)
    np.testing.assert_allclose(areas, [0.4, 0.4], atol=1e-12)
    assert regions[0].vertices[:, 0].max() == pytest.approx(0.4, abs=1e-12)


def test_ring_around_central_obstacle():
    # Fig. 12-like: one obstacle in the middle; the union must be the ring, every region
    # bounded by one line of the obstacle (paper: one inequality per invalid polygon)
    search = ConvexPolygon([[0, 0], [1, 0], [1, 1], [0, 1]])
    obst = ConvexPolygon([[0.4, 0.4], [0.6, 0.4], [0.6, 0.6], [0.4, 0.6]])
    regions = find_convex_regions(search, [obst], [0.1, 0.1], seed_spacing=0.05)
    assert len(regions) == 4
    for r in regions:
        assert r.area == pytest.approx(0.4, abs=1e-12)  # 1 x 0.4 strip
    rng = np.random.default_rng(3)
    pts = rng.uniform(0, 1, size=(20000, 2))
    valid = ~obst.contains(pts, tol=-1e-12)
    cov = np.any([r.contains(pts) for r in regions], axis=0)
    assert np.all(cov[valid])


def test_first_seed_invalid_raises():
    search = ConvexPolygon([[0, 0], [1, 0], [1, 1], [0, 1]])
    obst = ConvexPolygon([[0.4, 0.4], [0.6, 0.4], [0.6, 0.6], [0.4, 0.6]])
    with pytest.raises(ValueError, match="inside an invalid polygon"):
        find_convex_regions(search, [obst], [0.5, 0.5])
    with pytest.raises(ValueError, match="outside the search area"):
        find_convex_regions(search, [obst], [1.5, 0.5])
    # on the boundary of an invalid polygon is valid
    regions = find_convex_regions(search, [obst], [0.4, 0.5])
    assert regions and regions[0].contains([0.4, 0.5])


def test_empty_valid_area_returns_empty_list():
    search = ConvexPolygon([[0, 0], [1, 0], [1, 1], [0, 1]])
    left = ConvexPolygon([[-1, -1], [0.6, -1], [0.6, 2], [-1, 2]])
    right = ConvexPolygon([[0.5, -1], [2, -1], [2, 2], [0.5, 2]])
    assert find_convex_regions(search, [left, right], None) == []
    # an invalid first seed does not raise when nothing is valid
    assert find_convex_regions(search, [left, right], [0.5, 0.5]) == []
    # touching halves: the valid area is a line (zero area) -> no region
    right2 = ConvexPolygon([[0.6, -1], [2, -1], [2, 2], [0.6, 2]])
    assert find_convex_regions(search, [left, right2], None) == []
    with pytest.raises(ValueError, match="no regions"):
        closest_point_in_regions([], [0.0, 0.0])


def test_bad_input():
    search = ConvexPolygon([[0, 0], [1, 0], [1, 1], [0, 1]])
    with pytest.raises(ValueError, match="NaN"):
        find_convex_regions(search, [], [np.nan, 0.5])
    with pytest.raises(ValueError, match=r"invalid\[0\].*collinear"):
        find_convex_regions(search, [np.array([[0, 0], [1, 1], [2, 2]])], None)
    with pytest.raises(ValueError, match="seed_spacing"):
        find_convex_regions(search, [], None, seed_spacing=0.0)
    with pytest.raises(ValueError, match="seed_spacing"):
        find_convex_regions(search, [], None, seed_spacing=1e-6)
    with pytest.raises(ValueError, match="search_area"):
        find_convex_regions([[0, 0], [1, 0]], [], None)
    regions = find_convex_regions(search, [], None)
    assert len(regions) == 1 and regions[0].area == pytest.approx(1.0)
    with pytest.raises(ValueError, match="NaN"):
        closest_point_in_regions(regions, [0.1, np.inf])
    with pytest.raises(ValueError, match="2 entries"):
        closest_point_in_regions(regions, [0.1, 0.2, 0.3])


def test_obstacles_outside_search_area_ignored():
    search = ConvexPolygon([[0, 0], [1, 0], [1, 1], [0, 1]])
    far = ConvexPolygon([[3, 3], [4, 3], [4, 4]])
    regions = find_convex_regions(search, [far], [0.5, 0.5])
    assert len(regions) == 1 and regions[0].area == pytest.approx(1.0)


def test_closest_point_in_regions_vs_brute_force():
    rng = np.random.default_rng(4)
    for _ in range(300):
        search, invalid = random_scene(rng)
        regions = find_convex_regions(search, invalid, None)
        if not regions:
            continue
        packed = PackedRegions(regions)
        lo, hi = search.vertices.min(axis=0) - 0.1, search.vertices.max(axis=0) + 0.1
        for x in rng.uniform(lo, hi, size=(10, 2)):
            q, k = closest_point_in_regions(regions, x)
            q2, k2 = packed.closest_point(x)
            np.testing.assert_array_equal(q, q2)
            assert k == k2
            proj = [r.closest_point(x) for r in regions]
            d = [np.linalg.norm(p - x) for p in proj]
            assert np.linalg.norm(q - x) == pytest.approx(min(d), abs=1e-12)
            assert regions[k].contains(q, tol=1e-12)
            if any(r.contains(x, tol=0.0) for r in regions):
                np.testing.assert_array_equal(q, x)


def test_pack_cache_follows_the_list_content():
    a = ConvexPolygon([[0, 0], [1, 0], [1, 1], [0, 1]])
    b = a.translated([3.0, 0.0])
    regions = [a]
    q, k = closest_point_in_regions(regions, [3.5, 0.5])
    np.testing.assert_allclose(q, [1.0, 0.5])
    regions.append(b)  # mutated list: the cache must not return the old packing
    q, k = closest_point_in_regions(regions, [3.5, 0.5])
    np.testing.assert_allclose(q, [3.5, 0.5])
    assert k == 1


def test_packed_inputs_and_outputs_match_list_api():
    from lola.geometry.safe_regions import find_convex_regions_packed, pack_polygons

    rng = np.random.default_rng(7)
    for _ in range(100):
        search, invalid = random_scene(rng)
        regions = find_convex_regions(search, invalid, None)
        packed = find_convex_regions_packed(search, pack_polygons(invalid), None)
        if not regions:
            assert packed is None
            continue
        assert len(packed) == len(regions)
        for r, q in zip(regions, packed.regions):
            np.testing.assert_array_equal(r.vertices, q.vertices)
            np.testing.assert_array_equal(r.A, q.A)
            assert r.area == pytest.approx(q.area)
            np.testing.assert_allclose(r.centroid, ConvexPolygon(r.vertices).centroid,
                                       atol=1e-12)
        x = rng.uniform(-0.5, 0.5, 2)
        np.testing.assert_array_equal(closest_point_in_regions(regions, x)[0],
                                      closest_point_in_regions(packed, x)[0])
    V, A, b, n = pack_polygons(invalid)
    with pytest.raises(ValueError, match="shapes"):
        find_convex_regions(search, (V, A, b[:, :1], n), None)
    # a tuple of four vertex arrays is a list of polygons, not packed arrays
    quad = tuple(np.array([[0, 0], [1, 0], [0, 1]]) * 0.01 + 0.1 * i for i in range(4))
    assert find_convex_regions(search, quad, None)
    V2 = V.copy()
    V2[0, 0, 0] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        find_convex_regions(search, (V2, A, b, n), None)


def test_robot_path_from_E_matches_the_public_api_and_covers_the_valid_area():
    """next_foothold.safe_regions_packed (the robot's call: the reachable polygon as the
    domain, the enlarged obstacles of an invalid area made from E, arrays not re-checked)
    gives the regions of the public find_convex_regions_packed on the same input; they
    avoid the full invalid area (kinematic pieces included) and cover its valid area."""
    from lola.geometry.ground import invalid_area
    from lola.geometry.next_foothold import safe_regions_packed
    from lola.geometry.safe_regions import find_convex_regions_packed
    from lola.geometry.ssv import LineSSV, PointSSV
    from lola.world.environment import EnvironmentModel, Obstacle, box_obstacle

    rng = np.random.default_rng(12)
    n_checked = 0
    for _ in range(60):
        c = rng.uniform(-1.0, 1.0, 2)
        yaw = rng.uniform(-math.pi, math.pi)
        R = np.array([[math.cos(yaw), -math.sin(yaw)], [math.sin(yaw), math.cos(yaw)]])
        env = EnvironmentModel()
        for k in range(4):
            p = c + R @ [rng.uniform(-0.2, 0.5), rng.uniform(0.15, 0.5)]
            kind = rng.integers(3)
            if kind == 0:
                h = rng.uniform(0.05, 0.3)
                env.add_obstacle(box_obstacle(k, [*p, h / 2], [*rng.uniform(0.03, 0.12, 2), h],
                                              rng.uniform(-3, 3)))
            elif kind == 1:
                env.add_obstacle(Obstacle(k, (PointSSV([*p, 0.05], 0.03),)))
            else:
                q = p + rng.uniform(-0.1, 0.1, 2)
                env.add_obstacle(Obstacle(k, (LineSSV([*p, 0.02], [*q, 0.25], 0.02),)))
        ia = invalid_area(c, yaw, "left", yaw + rng.uniform(-0.3, 0.3), env)
        # a valid first seed of the full invalid area, by rejection
        search, invalid = ia.search_area, list(ia.all)
        lo, hi = search.vertices.min(axis=0), search.vertices.max(axis=0)
        first = None
        for _ in range(200):
            x = rng.uniform(lo, hi)
            if ia.reachable.contains(x, tol=-1e-6) and not ia.is_invalid(x[None])[0]:
                first = x
                break
        if first is None:
            continue
        got = safe_regions_packed(ia, first)
        ref = find_convex_regions_packed(ia.reachable, ia.packed_obstacles(), first)
        assert np.array_equal(got.data, ref.data) and np.array_equal(got.counts, ref.counts)
        regions = list(got.regions)
        assert regions[0].contains(first, tol=1e-9)
        check_regions_valid(rng, search, invalid, regions)
        n_valid, n_cov = coverage(search, invalid, regions, 0.004)
        assert n_valid > 0 and n_cov >= 0.99 * n_valid
        n_checked += 1
        # an invalid first seed: the same error as the public API
        bad = ia.enlarged[0].centroid if ia.enlarged else lo - 1.0
        with pytest.raises(ValueError, match="first_seed"):
            safe_regions_packed(ia, bad)
    assert n_checked >= 40
