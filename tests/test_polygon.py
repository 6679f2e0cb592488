"""ConvexPolygon against independent numpy oracles (rasterisation, support functions,
dense boundary sampling)."""

import math

import numpy as np
import pytest

from lola.geometry import ConvexPolygon
from lola.geometry.polygon import halfplane_vertices


def random_polygon(rng, n=None, size=1.0, center=(0.0, 0.0)):
    n = int(rng.integers(3, 9)) if n is None else n
    while True:
        pts = rng.uniform(-0.5, 0.5, size=(n, 2)) * size + np.asarray(center)
        try:
            return ConvexPolygon(pts), pts
        except ValueError:
            continue


def grid(lo, hi, step):
    xs = np.arange(lo[0], hi[0], step) + 0.5 * step
    ys = np.arange(lo[1], hi[1], step) + 0.5 * step
    X, Y = np.meshgrid(xs, ys)
    return np.column_stack((X.ravel(), Y.ravel()))


def test_hull_properties_random():
    rng = np.random.default_rng(0)
    for _ in range(300):
        p, pts = random_polygon(rng, n=int(rng.integers(3, 30)))
        v = p.vertices
        # every input point inside, every vertex is an input point
        assert np.all(p.contains(pts, tol=1e-12))
        for vi in v:
            assert np.min(np.linalg.norm(pts - vi, axis=1)) == 0.0
        # strictly convex and counter-clockwise
        e0 = np.roll(v, -1, axis=0) - v
        e1 = np.roll(v, -2, axis=0) - np.roll(v, -1, axis=0)
        cross = e0[:, 0] * e1[:, 1] - e0[:, 1] * e1[:, 0]
        assert np.all(cross > 0)
        # normalised rows, one per edge, both endpoints on the edge line
        assert p.A.shape == (len(v), 2) and p.b.shape == (len(v),)
        np.testing.assert_allclose(np.linalg.norm(p.A, axis=1), 1.0, atol=1e-12)
        res0 = np.einsum("ij,ij->i", p.A, v) - p.b
        res1 = np.einsum("ij,ij->i", p.A, np.roll(v, -1, axis=0)) - p.b
        np.testing.assert_allclose(res0, 0.0, atol=1e-12)
        np.testing.assert_allclose(res1, 0.0, atol=1e-12)
        # outward normal: centroid strictly inside
        assert np.all(p.A @ p.centroid - p.b < 0)
        # order invariance
        q = ConvexPolygon(rng.permutation(pts))
        assert {tuple(r) for r in q.vertices} == {tuple(r) for r in v}


def test_collinear_and_duplicates_removed():
    p = ConvexPolygon([[0, 0], [0.5, 0], [1, 0], [1, 1], [1, 1], [0, 1], [0, 0.5], [0.5, 0.5]])
    assert len(p.vertices) == 4
    assert p.area == pytest.approx(1.0)
    np.testing.assert_allclose(p.centroid, [0.5, 0.5])


def test_area_and_centroid_vs_rasterisation():
    rng = np.random.default_rng(1)
    for _ in range(20):
        p, _ = random_polygon(rng, size=1.0)
        g = grid((-0.5, -0.5), (0.5, 0.5), 0.002)
        inside = g[p.contains(g, tol=0.0)]
        area_grid = len(inside) * 0.002**2
        assert abs(area_grid - p.area) < 0.002 * 4.0  # perimeter * step bound
        if p.area > 0.05:
            np.testing.assert_allclose(inside.mean(axis=0), p.centroid, atol=3e-3)


def scaled_redundant_halfplanes(rng):
    """A random polygon and its half-planes, scaled, with two redundant ones added."""
    p, _ = random_polygon(rng)
    scale = rng.uniform(0.1, 10.0, size=len(p.b))
    A = np.vstack([p.A * scale[:, None], p.A[:2]])
    b = np.concatenate([p.b * scale, p.b[:2] + rng.uniform(0.0, 1.0, 2)])
    return p, A, b


def test_from_halfplanes_roundtrip_redundant_and_scaled():
    rng = np.random.default_rng(2)
    for _ in range(200):
        p, A, b = scaled_redundant_halfplanes(rng)
        q = ConvexPolygon.from_halfplanes(A, b)
        assert len(q.vertices) == len(p.vertices)
        # same vertex set (up to rounding)
        d = np.linalg.norm(q.vertices[:, None, :] - p.vertices[None, :, :], axis=2)
        assert np.all(d.min(axis=1) < 1e-9)
        np.testing.assert_allclose(np.linalg.norm(q.A, axis=1), 1.0)


def test_halfplane_vertices_are_those_of_from_halfplanes():
    rng = np.random.default_rng(3)
    for _ in range(200):
        _, A, b = scaled_redundant_halfplanes(rng)
        np.testing.assert_array_equal(halfplane_vertices(A, b),
                                      ConvexPolygon.from_halfplanes(A, b).vertices)


def test_contains_vectorised_and_tol():
    p = ConvexPolygon([[0, 0], [1, 0], [0, 1]])
    pts = np.array([[0.2, 0.2], [0.5, 0.5], [0.6, 0.6], [-1e-10, 0.3], [-1e-8, 0.3]])
    expect = [True, True, False, True, False]
    assert list(p.contains(pts)) == expect
    assert [p.contains(x) for x in pts] == expect
    assert isinstance(p.contains(pts[0]), bool)
    with pytest.raises(ValueError):
        p.contains(np.zeros(3))


def test_closest_point_vs_dense_boundary():
    rng = np.random.default_rng(3)
    t = np.linspace(0.0, 1.0, 4001)
    for _ in range(200):
        p, _ = random_polygon(rng)
        v = p.vertices
        w = np.roll(v, -1, axis=0)
        dense = (v[:, None, :] + t[None, :, None] * (w - v)[:, None, :]).reshape(-1, 2)
        x = rng.uniform(-1.5, 1.5, 2)
        q = p.closest_point(x)
        if p.contains(x, tol=0.0):
            np.testing.assert_array_equal(q, x)
            continue
        assert p.contains(q, tol=1e-12)
        d_oracle = np.min(np.linalg.norm(dense - x, axis=1))
        d = np.linalg.norm(q - x)
        assert d <= d_oracle + 1e-12
        assert d >= d_oracle - 1e-3  # dense sampling step is < 1 mm here
        assert p.signed_distance(x) == pytest.approx(d)


def test_intersection_vs_rasterisation():
    rng = np.random.default_rng(4)
    g = grid((-1.0, -1.0), (1.0, 1.0), 0.01)
    n_empty = 0
    for _ in range(200):
        p, _ = random_polygon(rng, center=rng.uniform(-0.4, 0.4, 2))
        q, _ = random_polygon(rng, center=rng.uniform(-0.4, 0.4, 2))
        r = p.intersection(q)
        both = p.contains(g, tol=0.0) & q.contains(g, tol=0.0)
        if r is None:
            n_empty += 1
            assert both.sum() <= 2  # at most grid points on a touching sliver
            continue
        assert np.all(p.contains(r.vertices, tol=1e-9)) and np.all(q.contains(r.vertices, tol=1e-9))
        inr = r.contains(g, tol=1e-12)
        assert np.sum(inr != both) <= 2 * (p.n_edges + q.n_edges)  # only boundary cases
    assert 0 < n_empty < 200
    s = ConvexPolygon([[0, 0], [1, 0], [1, 1], [0, 1]])
    assert s.intersection(s.translated([2.0, 0.0])) is None
    assert s.intersection(s.translated([1.0, 0.0])) is None  # touching only


def test_minkowski_sum_support_function():
    rng = np.random.default_rng(5)
    for _ in range(200):
        p, _ = random_polygon(rng)
        q, _ = random_polygon(rng, size=0.3)
        s = p.minkowski_sum(q)
        for ang in rng.uniform(0, 2 * math.pi, 16):
            d = np.array([math.cos(ang), math.sin(ang)])
            hs = np.max(s.vertices @ d)
            assert hs == pytest.approx(np.max(p.vertices @ d) + np.max(q.vertices @ d), abs=1e-12)
        assert s.area >= p.area + q.area - 1e-12


def test_translate_rotate():
    rng = np.random.default_rng(6)
    for _ in range(100):
        p, _ = random_polygon(rng)
        off = rng.uniform(-1, 1, 2)
        t = p.translated(off)
        np.testing.assert_allclose(t.centroid, p.centroid + off, atol=1e-12)
        yaw = rng.uniform(-math.pi, math.pi)
        c = rng.uniform(-1, 1, 2)
        r = p.rotated(yaw, about=c)
        assert r.area == pytest.approx(p.area)
        R = np.array([[math.cos(yaw), -math.sin(yaw)], [math.sin(yaw), math.cos(yaw)]])
        np.testing.assert_allclose(r.centroid, R @ (p.centroid - c) + c, atol=1e-12)
        # a rotated inside point stays inside
        x = p.centroid
        assert r.contains(R @ (x - c) + c)


@pytest.mark.parametrize(
    "verts, msg",
    [
        ([[0, 0], [1, 1], [2, 2]], "collinear"),
        ([[0, 0], [1, 0]], "at least 3"),
        ([[0, 0], [0, 0], [0, 0], [1, 1]], "at least 3"),
        ([[0, 0], [1, np.nan], [0, 1]], "NaN"),
        ([[0, 0], [1, np.inf], [0, 1]], "NaN or inf"),
        ([0, 1, 2], "shape"),
    ],
)
def test_degenerate_vertices(verts, msg):
    with pytest.raises(ValueError, match=msg):
        ConvexPolygon(verts)


@pytest.mark.parametrize(
    "A, b, msg",
    [
        ([[1, 0], [-1, 0]], [1, 1], "unbounded"),
        ([[1, 0], [-1, 0], [0, 1]], [1, 1, 1], "unbounded"),
        ([[1, 0], [-1, 0], [0, 1], [0, -1]], [1, -2, 1, 1], "empty"),
        ([[1, 0], [-1, 0], [0, 1], [0, -1]], [1, 1, 0, 0], "zero-area"),
        ([[1, 0], [0, 0], [0, 1], [-1, -1]], [1, 1, 1, 1], "zero normal"),
        ([[1, 0], [-1, 0], [0, 1], [0, -1]], [1, 1, np.nan, 1], "NaN"),
        ([[1, 0], [-1, 0], [0, 1]], [1, 1], "rows"),
    ],
)
def test_degenerate_halfplanes(A, b, msg):
    with pytest.raises(ValueError, match=msg):
        ConvexPolygon.from_halfplanes(A, b)


def test_readonly():
    p = ConvexPolygon([[0, 0], [1, 0], [0, 1]])
    with pytest.raises(ValueError):
        p.vertices[0, 0] = 5.0
