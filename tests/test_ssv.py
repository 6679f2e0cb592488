"""Tests of lola.geometry.ssv against independent numpy oracles.

Oracles (no code shared with the kernels):
* exact: enumerate every pair of faces (vertex, edge, triangle interior) of the
  two cores, solve the least-squares problem on their affine hulls with
  numpy.linalg.lstsq, keep feasible solutions, take the minimum. The minimum of
  a convex quadratic over a product of simplices is attained at a feasible
  stationary point of some face pair, so this is exact.
* dense: sample both cores on fine barycentric grids; the best sampled pair is
  an upper bound on the true core distance.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from lola.geometry.ssv import (
    SSV,
    LineSSV,
    PackedSSVs,
    PointSSV,
    TriangleSSV,
    min_distance_packed,
    pack_ssvs,
    pairwise_distances_packed,
    ssv_distance,
)
from lola.geometry.ssv_kernels import KIND_LINE, KIND_POINT, KIND_TRIANGLE

FEAS_TOL = 1e-10


# ----------------------------------------------------------------------------- oracles


def _faces(points: np.ndarray):
    """Faces of a core as (origin, U (3, k), feasibility check of the k params)."""
    n = points.shape[0]
    faces = [(points[i], np.zeros((3, 0))) for i in range(n)]
    if n >= 2:
        for i, j in ([(0, 1)] if n == 2 else [(0, 1), (1, 2), (2, 0)]):
            faces.append((points[i], (points[j] - points[i]).reshape(3, 1)))
    if n == 3:
        faces.append((points[0], np.column_stack([points[1] - points[0], points[2] - points[0]])))
    return faces


def _feasible(u: np.ndarray) -> bool:
    if u.size == 0:
        return True
    return bool(np.all(u >= -FEAS_TOL) and np.sum(u) <= 1.0 + FEAS_TOL)


def exact_core_distance(pa: np.ndarray, pb: np.ndarray) -> float:
    best = math.inf
    for (oa, Ua), (ob, Ub) in itertools.product(_faces(pa), _faces(pb)):
        ka, kb = Ua.shape[1], Ub.shape[1]
        if ka + kb == 0:
            z = np.zeros(0)
        else:
            M = np.hstack([Ua, -Ub])
            z = np.linalg.lstsq(M, ob - oa, rcond=None)[0]
        u, v = z[:ka], z[ka:]
        if not (_feasible(u) and _feasible(v)):
            continue
        u = np.clip(u, 0.0, None)
        v = np.clip(v, 0.0, None)
        x = oa + Ua @ u
        y = ob + Ub @ v
        best = min(best, float(np.linalg.norm(x - y)))
    return best


def project_onto_core(points: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Closest point of a core to x, by face enumeration (independent of kernels)."""
    best, best_p = math.inf, None
    for o, U in _faces(points):
        if U.shape[1] == 0:
            u = np.zeros(0)
        else:
            u = np.linalg.lstsq(U, x - o, rcond=None)[0]
        if not _feasible(u):
            continue
        p = o + U @ np.clip(u, 0.0, None)
        d = np.linalg.norm(p - x)
        if d < best:
            best, best_p = d, p
    return best_p


def sample_core(points: np.ndarray, n: int) -> np.ndarray:
    k = points.shape[0]
    if k == 1:
        return points.copy()
    if k == 2:
        t = np.linspace(0.0, 1.0, 12 * n + 1)[:, None]
        return points[0] + t * (points[1] - points[0])
    i, j = np.meshgrid(np.arange(n + 1), np.arange(n + 1), indexing="ij")
    m = i + j <= n
    u, v = i[m] / n, j[m] / n
    return points[0] + u[:, None] * (points[1] - points[0]) + v[:, None] * (points[2] - points[0])


def dense_core_distance(pa: np.ndarray, pb: np.ndarray, n: int = 30) -> float:
    sa, sb = sample_core(pa, n), sample_core(pb, n)
    d2 = np.sum(sa**2, 1)[:, None] + np.sum(sb**2, 1)[None, :] - 2.0 * sa @ sb.T
    i, j = np.unravel_index(np.argmin(d2), d2.shape)
    return float(np.linalg.norm(sa[i] - sb[j]))


# ----------------------------------------------------------------------------- helpers

NPTS = {"point": 1, "line": 2, "triangle": 3}


def random_ssv(rng: np.random.Generator, kind: str, offset: np.ndarray) -> SSV:
    while True:
        pts = rng.uniform(-0.5, 0.5, size=(NPTS[kind], 3)) + offset
        r = float(rng.choice([0.0, rng.uniform(0.0, 0.2)]))
        try:
            if kind == "point":
                return PointSSV(pts[0], r)
            if kind == "line":
                return LineSSV(pts[0], pts[1], r)
            return TriangleSSV(pts[0], pts[1], pts[2], r)
        except ValueError:
            continue


def check_witnesses(a: SSV, b: SSV, d: float, wa: np.ndarray, wb: np.ndarray, tol: float = 1e-9):
    """Witnesses lie on the surfaces (d >= 0) or on the cores (d < 0)."""
    da = np.linalg.norm(wa - project_onto_core(a.points_m, wa))
    db = np.linalg.norm(wb - project_onto_core(b.points_m, wb))
    if d >= 0.0:
        assert da == pytest.approx(a.radius_m, abs=tol)
        assert db == pytest.approx(b.radius_m, abs=tol)
        assert np.linalg.norm(wa - wb) == pytest.approx(d, abs=tol)
    else:
        assert da <= tol and db <= tol
        assert np.linalg.norm(wa - wb) == pytest.approx(d + a.radius_m + b.radius_m, abs=tol)


PAIRS = [
    ("point", "point"),
    ("point", "line"),
    ("point", "triangle"),
    ("line", "line"),
    ("line", "triangle"),
    ("triangle", "triangle"),
]


# ----------------------------------------------------------------------------- tests


@pytest.mark.parametrize("kind_a,kind_b", PAIRS)
def test_random_pairs_match_oracles(kind_a: str, kind_b: str) -> None:
    rng = np.random.default_rng(hash((kind_a, kind_b)) % 2**32)
    n_cases = 60
    for case in range(n_cases):
        # Offsets from overlapping to well apart.
        offset = rng.normal(size=3)
        offset *= rng.uniform(0.0, 1.6) / np.linalg.norm(offset)
        a = random_ssv(rng, kind_a, np.zeros(3))
        b = random_ssv(rng, kind_b, offset)
        d, wa, wb = ssv_distance(a, b)
        exact = exact_core_distance(a.points_m, b.points_m) - a.radius_m - b.radius_m
        assert d == pytest.approx(exact, abs=1e-9), (case, a, b)
        if case % 4 == 0:
            dense = dense_core_distance(a.points_m, b.points_m) - a.radius_m - b.radius_m
            assert d <= dense + 1e-12
            assert dense - d < 0.05  # grid resolution ~1/30 of a <= 1.7 m edge
        check_witnesses(a, b, d, wa, wb)
        # Symmetry: swapped arguments swap the witnesses.
        d2, wb2, wa2 = ssv_distance(b, a)
        assert d2 == pytest.approx(d, abs=1e-12)
        check_witnesses(b, a, d2, wb2, wa2)


@pytest.mark.parametrize("kind_a,kind_b", PAIRS)
def test_dense_oracle_polished_agreement(kind_a: str, kind_b: str) -> None:
    """Dense sampling, then the exact face-pair polish around the best samples,
    agrees with the kernel to 1e-6 m (the brief's tolerance)."""
    rng = np.random.default_rng(7 + len(kind_a) * 10 + len(kind_b))
    for _ in range(10):
        a = random_ssv(rng, kind_a, np.zeros(3))
        b = random_ssv(rng, kind_b, rng.uniform(-1.0, 1.0, 3))
        # Alternating projection from the best dense pair (monotone upper bound).
        sa, sb = sample_core(a.points_m, 20), sample_core(b.points_m, 20)
        d2 = np.sum((sa[:, None, :] - sb[None, :, :]) ** 2, axis=2)
        i, j = np.unravel_index(np.argmin(d2), d2.shape)
        x, y = sa[i], sb[j]
        for _ in range(300):
            y = project_onto_core(b.points_m, x)
            x = project_onto_core(a.points_m, y)
        polished = float(np.linalg.norm(x - y)) - a.radius_m - b.radius_m
        d, _, _ = ssv_distance(a, b)
        assert d <= polished + 1e-12
        exact = exact_core_distance(a.points_m, b.points_m) - a.radius_m - b.radius_m
        assert d == pytest.approx(exact, abs=1e-6)


def test_parallel_segments() -> None:
    # Parallel with overlap: distance is the separation.
    a = LineSSV([0, 0, 0], [2, 0, 0], 0.1)
    b = LineSSV([1, 0.5, 0], [3, 0.5, 0], 0.05)
    d, wa, wb = ssv_distance(a, b)
    assert d == pytest.approx(0.5 - 0.15, abs=1e-12)
    check_witnesses(a, b, d, wa, wb)
    assert 1.0 - 1e-12 <= wa[0] <= 2.0 + 1e-12
    # Anti-parallel, no overlap: endpoint to endpoint.
    b = LineSSV([5, 1, 0], [3, 1, 0], 0.0)
    d, wa, wb = ssv_distance(a, b)
    assert d == pytest.approx(math.hypot(1.0, 1.0) - 0.1, abs=1e-12)
    # Collinear with a gap.
    b = LineSSV([2.5, 0, 0], [4, 0, 0], 0.1)
    d, _, _ = ssv_distance(a, b)
    assert d == pytest.approx(0.5 - 0.2, abs=1e-12)
    # Collinear overlapping: cores touch, d = -r_a - r_b.
    b = LineSSV([1.5, 0, 0], [4, 0, 0], 0.1)
    d, wa, wb = ssv_distance(a, b)
    assert d == pytest.approx(-0.2, abs=1e-12)
    np.testing.assert_allclose(wa, wb, atol=1e-12)
    # Nearly parallel.
    b = LineSSV([0, 0.3, 0], [2, 0.3 + 1e-9, 0], 0.0)
    d, _, _ = ssv_distance(a, b)
    assert d == pytest.approx(0.3 - 0.1, abs=1e-9)


def test_point_above_triangle_interior() -> None:
    t = TriangleSSV([0, 0, 0], [1, 0, 0], [0, 1, 0], 0.02)
    p = PointSSV([0.25, 0.25, 0.7], 0.1)
    d, wt, wp = ssv_distance(t, p)
    assert d == pytest.approx(0.7 - 0.12, abs=1e-12)
    np.testing.assert_allclose(wt, [0.25, 0.25, 0.02], atol=1e-12)
    np.testing.assert_allclose(wp, [0.25, 0.25, 0.6], atol=1e-12)
    # Exactly on the face.
    d, wt, wp = ssv_distance(t, PointSSV([0.25, 0.25, 0.0], 0.0))
    assert d == pytest.approx(-0.02, abs=1e-12)


def test_segment_piercing_triangle() -> None:
    t = TriangleSSV([0, 0, 0], [1, 0, 0], [0, 1, 0], 0.0)
    s = LineSSV([0.2, 0.3, -1.0], [0.2, 0.3, 2.0], 0.05)
    d, wt, ws = ssv_distance(t, s)
    assert d == pytest.approx(-0.05, abs=1e-12)
    np.testing.assert_allclose(wt, [0.2, 0.3, 0.0], atol=1e-12)
    np.testing.assert_allclose(ws, wt, atol=1e-12)
    # Segment lying in the triangle's plane, crossing it.
    s = LineSSV([-1.0, 0.2, 0.0], [2.0, 0.2, 0.0], 0.0)
    d, _, _ = ssv_distance(s, t)
    assert d == pytest.approx(0.0, abs=1e-12)


def test_intersecting_triangles() -> None:
    a = TriangleSSV([0, 0, 0], [1, 0, 0], [0, 1, 0], 0.03)
    b = TriangleSSV([0.2, 0.2, -0.5], [0.3, 0.2, 0.5], [0.2, 0.35, 0.5], 0.01)
    d, wa, wb = ssv_distance(a, b)
    assert d == pytest.approx(-0.04, abs=1e-12)
    np.testing.assert_allclose(wa, wb, atol=1e-12)
    check_witnesses(a, b, d, wa, wb)
    # Triangle crossing the other's interior with all its edges outside
    # (only the other triangle's edges pierce it).
    big = TriangleSSV([-5, -5, 0.1], [5, -5, 0.1], [0, 5, 0.1], 0.0)
    small = TriangleSSV([0.1, 0.1, -1], [0.4, 0.1, 1], [0.1, 0.4, 1], 0.0)
    assert ssv_distance(big, small)[0] == pytest.approx(0.0, abs=1e-12)
    # Coplanar: one inside the other; partly overlapping; disjoint.
    inner = TriangleSSV([0.1, 0.1, 0], [0.3, 0.1, 0], [0.1, 0.3, 0], 0.0)
    assert ssv_distance(a, inner)[0] == pytest.approx(-0.03, abs=1e-12)
    over = TriangleSSV([0.5, 0.5, 0], [1.5, 0.5, 0], [0.5, 1.5, 0], 0.0)
    assert ssv_distance(a, over)[0] == pytest.approx(-0.03, abs=1e-12)
    apart = TriangleSSV([1, 1, 0], [2, 1, 0], [1, 2, 0], 0.0)
    assert ssv_distance(a, apart)[0] == pytest.approx(math.sqrt(0.5) - 0.03, abs=1e-12)


def test_touching_shapes() -> None:
    d, wa, wb = ssv_distance(PointSSV([0, 0, 0], 0.3), PointSSV([0.5, 0, 0], 0.2))
    assert d == pytest.approx(0.0, abs=1e-15)
    np.testing.assert_allclose(wa, [0.3, 0, 0], atol=1e-15)
    np.testing.assert_allclose(wb, wa, atol=1e-15)
    # Binary-exact numbers so that d is exactly 0 (surface witnesses).
    cap = LineSSV([0, 0, 0.375], [1, 0, 0.375], 0.25)
    tri = TriangleSSV([0, -1, 0], [1, -1, 0], [0.5, 1, 0], 0.125)
    d, wa, wb = ssv_distance(cap, tri)
    assert d == 0.0
    assert wa[2] == pytest.approx(0.125, abs=1e-12) and wb[2] == pytest.approx(0.125, abs=1e-12)
    # Concentric spheres: cores coincide, witnesses are the centres.
    d, wa, wb = ssv_distance(PointSSV([1, 2, 3], 0.1), PointSSV([1, 2, 3], 0.2))
    assert d == pytest.approx(-0.3)
    np.testing.assert_allclose(wa, [1, 2, 3])
    np.testing.assert_allclose(wb, [1, 2, 3])


def test_validation() -> None:
    with pytest.raises(ValueError, match="degenerate"):
        LineSSV([1, 1, 1], [1, 1, 1], 0.1)
    with pytest.raises(ValueError, match="collinear"):
        TriangleSSV([0, 0, 0], [1, 1, 1], [2, 2, 2], 0.1)
    with pytest.raises(ValueError, match="radius"):
        PointSSV([0, 0, 0], -0.1)
    with pytest.raises(ValueError, match="radius"):
        PointSSV([0, 0, 0], float("nan"))
    with pytest.raises(ValueError, match="finite"):
        PointSSV([0, np.inf, 0], 0.1)
    with pytest.raises(ValueError, match="shape"):
        SSV("line", np.zeros((3, 3)), 0.1)
    with pytest.raises(ValueError, match="kind"):
        SSV("box", np.zeros((1, 3)), 0.1)
    s = PointSSV([0, 0, 0], 0.1)
    with pytest.raises(ValueError):
        s.points_m[0, 0] = 1.0  # read-only
    with pytest.raises(ValueError, match="rotation"):
        s.transformed(2.0 * np.eye(3), np.zeros(3))


def test_transformed_preserves_distance() -> None:
    rng = np.random.default_rng(3)
    for kind_a, kind_b in PAIRS:
        a = random_ssv(rng, kind_a, np.zeros(3))
        b = random_ssv(rng, kind_b, np.array([0.7, 0.0, 0.2]))
        q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        R = q * np.sign(np.linalg.det(q))
        p = rng.normal(size=3)
        d0, wa0, _ = ssv_distance(a, b)
        ta, tb = a.transformed(R, p), b.transformed(R, p)
        np.testing.assert_allclose(ta.points_m, a.points_m @ R.T + p)
        assert ta.radius_m == a.radius_m and ta.kind == a.kind
        d1, wa1, _ = ssv_distance(ta, tb)
        assert d1 == pytest.approx(d0, abs=1e-12)


def _random_set(rng: np.random.Generator, n: int, spread: float) -> list[SSV]:
    kinds = ["point", "line", "triangle"]
    return [
        random_ssv(rng, kinds[rng.integers(3)], rng.uniform(-spread, spread, 3)) for _ in range(n)
    ]


def test_packed_pairwise_and_min() -> None:
    rng = np.random.default_rng(11)
    for trial in range(6):
        sa = _random_set(rng, 30, 1.5)
        sb = _random_set(rng, 20, 1.5 + trial)
        pa, pb = pack_ssvs(sa), pack_ssvs(sb)
        D = pairwise_distances_packed(pa, pb)
        assert D.shape == (30, 20)
        for i, j in [(0, 0), (5, 7), (29, 19), (13, 2)]:
            assert D[i, j] == pytest.approx(ssv_distance(sa[i], sb[j])[0], abs=1e-14)
        d, i, j, wa, wb = min_distance_packed(pa, pb)
        assert d == pytest.approx(D.min(), abs=1e-14)
        assert D[i, j] == pytest.approx(D.min(), abs=1e-14)
        d_ref, wa_ref, wb_ref = ssv_distance(sa[i], sb[j])
        np.testing.assert_allclose(wa, wa_ref, atol=1e-14)
        np.testing.assert_allclose(wb, wb_ref, atol=1e-14)
        check_witnesses(sa[i], sb[j], d, wa, wb)


def test_packed_from_arrays_transform_and_empty() -> None:
    rng = np.random.default_rng(5)
    ssvs = _random_set(rng, 8, 1.0)
    p = pack_ssvs(ssvs)
    q = PackedSSVs.from_arrays(np.array(p.points_m), p.kind, p.radius_m)
    np.testing.assert_array_equal(q.points_m, p.points_m)
    np.testing.assert_allclose(q.bound_radius_m, p.bound_radius_m)
    for s, u in zip(ssvs, p.unpack()):
        assert s.kind == u.kind and s.radius_m == u.radius_m
        np.testing.assert_array_equal(s.points_m, u.points_m)
    R = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    t = np.array([0.1, 0.2, 0.3])
    pt = p.transformed(R, t)
    other = pack_ssvs(_random_set(rng, 5, 2.0))
    D1 = pairwise_distances_packed(pt, other)
    D2 = pairwise_distances_packed(pack_ssvs([s.transformed(R, t) for s in ssvs]), other)
    np.testing.assert_allclose(D1, D2, atol=1e-13)
    assert min_distance_packed(pt, other)[0] == pytest.approx(D2.min(), abs=1e-13)
    empty = pack_ssvs([])
    d, i, j, wa, wb = min_distance_packed(p, empty)
    assert d == math.inf and i == -1 and j == -1 and np.all(np.isfinite(wa))
    assert pairwise_distances_packed(empty, p).shape == (0, 8)
    with pytest.raises(ValueError, match="kind"):
        PackedSSVs.from_arrays(np.zeros((1, 3, 3)), [3], [0.1])
    with pytest.raises(ValueError, match="radii"):
        PackedSSVs.from_arrays(np.zeros((1, 3, 3)), [0], [-0.1])
    bad = np.zeros((1, 3, 3))
    bad[0, 1, 2] = np.nan
    with pytest.raises(ValueError, match="finite"):
        PackedSSVs.from_arrays(bad, [1], [0.1])
    PackedSSVs.from_arrays(bad, [0], [0.1])  # unused row of a point: ignored, padded
    with pytest.raises(ValueError, match="need points"):
        PackedSSVs.from_arrays(np.zeros((2, 3, 3)), [0], [0.1])
    with pytest.raises(ValueError, match="rotation"):
        p.transformed(np.diag([1.0, 1.0, -1.0]), np.zeros(3))
    # convex-obstacle group ids: optional, checked, kept by transforms
    assert p.group is None
    grp = pack_ssvs(ssvs, [0, 0, 0, -1, 1, 1, 2, -1])
    assert grp.group.tolist() == [0, 0, 0, -1, 1, 1, 2, -1] and not grp.group.flags.writeable
    assert grp.transformed(R, t).group is grp.group
    assert PackedSSVs.from_arrays(np.array(p.points_m), p.kind, p.radius_m,
                                  group=grp.group).group.tolist() == grp.group.tolist()
    with pytest.raises(ValueError, match="group"):
        pack_ssvs(ssvs, [0, 1])
    with pytest.raises(ValueError, match="group"):
        pack_ssvs(ssvs, [0.5] * 8)
    with pytest.raises(ValueError, match="group"):
        pack_ssvs(ssvs, [-2] * 8)
    with pytest.raises(ValueError, match="finite"):
        p.transformed(np.eye(3), [0.0, np.inf, 0.0])


def test_packed_degenerate_rows_are_handled() -> None:
    """Raw arrays may hold degenerate cores; they act as lower-dimensional shapes."""
    P = np.zeros((2, 3, 3))
    P[0] = [[0, 0, 0], [0, 0, 0], [0, 0, 0]]  # "line" of zero length -> point
    P[1] = [[0, 0, 1], [1, 0, 1], [2, 0, 1]]  # collinear "triangle" -> segment
    a = PackedSSVs.from_arrays(P, [KIND_LINE, KIND_TRIANGLE], [0.0, 0.0])
    b = pack_ssvs([PointSSV([1.5, 0.5, 1.0], 0.0)])
    D = pairwise_distances_packed(a, b)
    assert D[0, 0] == pytest.approx(math.sqrt(1.5**2 + 0.25 + 1.0), abs=1e-12)
    assert D[1, 0] == pytest.approx(0.5, abs=1e-12)
    assert np.all(np.isfinite(D))
    assert KIND_POINT == 0 and KIND_TRIANGLE == 2
