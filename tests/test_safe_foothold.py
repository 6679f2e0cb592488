"""The three safe-foothold methods (paper 6.2) against an independent exact oracle.

Oracle: the closest valid point lies on the boundary of the valid area, and on its edge it
is either the unconstrained projection or an end of a valid piece of that edge, i.e. an
edge end point or an intersection with another edge. So the oracle projects ``x`` onto
every edge, adds every vertex and every pairwise edge intersection, keeps the candidates
that are valid (numpy, tolerance 1e-9) and takes the closest one that is also in the
closure of the valid interior (some point at 1e-7 m around it is strictly valid: seams of
touching invalid polygons do not count).
"""

import logging
import math

import numpy as np
import pytest

from lola.geometry import ConvexPolygon
from lola.geometry.foothold_reference import DISK_GRID_M, nearest_disk_centre
from lola.geometry.safe_foothold import find_safe_foothold, random_scene

TOL = 1e-9
_ANG = np.linspace(0.0, 2.0 * np.pi, 64, endpoint=False)


def is_valid(pts, search, invalid, tol=TOL):
    pts = np.atleast_2d(pts)
    ok = np.all(pts @ search.A.T - search.b <= tol, axis=1)
    for p in invalid:
        ok &= np.max(pts @ p.A.T - p.b, axis=1) >= -tol
    return ok


def strictly_valid(pts, search, invalid):
    pts = np.atleast_2d(pts)
    ok = np.all(pts @ search.A.T - search.b <= 0.0, axis=1)
    for p in invalid:
        ok &= np.max(pts @ p.A.T - p.b, axis=1) > 1e-12
    return ok


def regularly_valid(c, search, invalid, a, d, r=1e-7):
    """Some point at distance r around c is strictly valid (directions: a fine fan plus
    the bisectors between the edge lines through c)."""
    n = np.column_stack((d[:, 1], -d[:, 0])) / np.linalg.norm(d, axis=1)[:, None]
    through = np.abs(np.einsum("ij,ij->i", c - a, n)) < 1e-9
    ang = np.arctan2(d[through, 1], d[through, 0])
    ang = np.sort(np.concatenate((ang, ang + np.pi)) % (2 * np.pi))
    if len(ang):
        gaps = np.diff(np.concatenate((ang, [ang[0] + 2 * np.pi])))
        ang = np.concatenate((_ANG, ang + gaps / 2))
    else:
        ang = _ANG
    ring = c + r * np.column_stack((np.cos(ang), np.sin(ang)))
    return bool(np.any(strictly_valid(ring, search, invalid)))


def exact_closest(x, search, invalid):
    if strictly_valid(x, search, invalid)[0]:
        return x.copy()
    polys = [search] + list(invalid)
    a = np.vstack([p.vertices for p in polys])
    b = np.vstack([np.roll(p.vertices, -1, axis=0) for p in polys])
    d = b - a
    t = np.clip(np.einsum("ij,ij->i", x - a, d) / np.einsum("ij,ij->i", d, d), 0.0, 1.0)
    cands = [a + t[:, None] * d, a]
    # pairwise segment intersections
    i, j = np.triu_indices(len(a), 1)
    den = d[i, 0] * d[j, 1] - d[i, 1] * d[j, 0]
    ok = np.abs(den) > 1e-14
    i, j, den = i[ok], j[ok], den[ok]
    w = a[j] - a[i]
    s = (w[:, 0] * d[j, 1] - w[:, 1] * d[j, 0]) / den
    u = (w[:, 0] * d[i, 1] - w[:, 1] * d[i, 0]) / den
    hit = (s >= -1e-12) & (s <= 1 + 1e-12) & (u >= -1e-12) & (u <= 1 + 1e-12)
    cands.append(a[i[hit]] + s[hit, None] * d[i[hit]])
    c = np.vstack(cands)
    c = c[is_valid(c, search, invalid)]
    for k in np.argsort(np.linalg.norm(c - x, axis=1)):
        if regularly_valid(c[k], search, invalid, a, d):
            return c[k]
    return None


def random_query(rng, search, invalid):
    """Mostly invalid points: inside an obstacle, or anywhere around the search area."""
    u = rng.uniform()
    if u < 0.6 and invalid:
        p = invalid[int(rng.integers(len(invalid)))]
        return rng.dirichlet(np.ones(p.n_edges)) @ p.vertices
    lo, hi = search.vertices.min(axis=0) - 0.05, search.vertices.max(axis=0) + 0.05
    return rng.uniform(lo, hi)


def pack_vertices(polys):
    """(V, A, b, n) padded arrays of the polygons (A unit outward normals, A x <= b)."""
    N = max((p.n_edges for p in polys), default=3)
    V = np.zeros((len(polys), N, 2))
    A = np.zeros((len(polys), N, 2))
    b = np.ones((len(polys), N))
    n = np.zeros(len(polys), dtype=np.int64)
    for k, p in enumerate(polys):
        V[k, : p.n_edges] = p.vertices
        A[k, : p.n_edges] = p.A
        b[k, : p.n_edges] = p.b
        n[k] = p.n_edges
    return V, A, b, n


def sampling_bound_check(x, q, d_ref, search, invalid, h):
    """(theorem holds, fat): the sampling guarantee of lola.geometry.safe_foothold checked
    independently: no disk of radius r > h / sqrt(2) inside the valid area has its centre
    closer to x than |x - q| - h / sqrt(2) (for q None: no such disk anywhere); fat: the
    valid area holds a disk of diameter h whose centre is within d_ref + h of x."""
    V, A, b, n = pack_vertices(invalid)
    sA, sb = search.A, search.b
    rho = h / math.sqrt(2.0)
    r = rho * (1.0 + 1e-6)
    ext = float(np.max(np.ptp(search.vertices, axis=0))) + float(np.max(
        np.abs(x - search.centroid)))
    dq = math.inf if q is None else float(np.linalg.norm(q - x))
    limit = ext + 1.0 if q is None else max(dq - rho - 1e-9, 0.0)
    inner = max(d_ref + r - 1e-9, 0.0)
    c = nearest_disk_centre(x[0], x[1], inner, limit, DISK_GRID_M, r, sA, sb, V, A, b, n)
    holds = not (c < limit) if q is not None else not math.isfinite(c)
    fat = nearest_disk_centre(x[0], x[1], max(d_ref + 0.5 * h - 1e-9, 0.0), d_ref + h,
                              DISK_GRID_M, 0.5 * h, sA, sb, V, A, b, n) <= d_ref + h
    return holds, fat


def run(n_scenes, seed, check_sampling_bound=False):
    """Errors of the sampling answers (inf for None), number of scenes with a valid point,
    and per scene whether the sampling guarantee held and whether the valid area is fat
    (sampling_bound_check; only with ``check_sampling_bound``)."""
    rng = np.random.default_rng(seed)
    err_sampling = []
    holds, fat = [], []
    n_checked = 0
    h = 0.01
    for _ in range(n_scenes):
        search, invalid = random_scene(rng)
        x = random_query(rng, search, invalid)
        ref = exact_closest(x, search, invalid)
        geo = find_safe_foothold(x, search, invalid, method="geometric")
        reg = find_safe_foothold(x, search, invalid, method="safe_regions")
        smp = find_safe_foothold(x, search, invalid, method="sampling", grid_spacing_m=h)
        if ref is None:
            assert geo is None and reg is None and smp is None
            continue
        n_checked += 1
        d_ref = np.linalg.norm(ref - x)
        assert geo is not None and is_valid(geo, search, invalid)[0]
        assert np.linalg.norm(geo - x) == pytest.approx(d_ref, abs=1e-6)
        assert reg is not None and is_valid(reg, search, invalid)[0]
        assert abs(np.linalg.norm(reg - x) - d_ref) <= 1e-3
        if smp is not None:
            assert strictly_valid(smp, search, invalid)[0]
            assert np.linalg.norm(smp - x) >= d_ref - 1e-9
            err_sampling.append(np.linalg.norm(smp - x) - d_ref)
        else:
            err_sampling.append(np.inf)
        if check_sampling_bound:
            ok, is_fat = sampling_bound_check(x, smp, d_ref, search, invalid, h)
            holds.append(ok)
            fat.append(is_fat)
    return np.array(err_sampling), n_checked, np.array(holds, bool), np.array(fat, bool)


def test_methods_vs_exact_oracle():
    err, n, holds, fat = run(2000, seed=0, check_sampling_bound=True)
    assert n > 1900
    h = 0.01
    # the guarantee of the sampling method (module doc of safe_foothold), checked by an
    # independent disk oracle: it holds in every scene
    assert holds.all(), np.flatnonzero(~holds)
    # where the valid area near the exact point is at least one spacing wide (a disk of
    # diameter h within d* + h of x), the refined sampling stays within one spacing; where
    # it is thinner (slivers, sharp corners) sampling may answer farther away or None
    assert fat.sum() > 0.8 * n
    assert np.all(err[fat] <= h), (np.flatnonzero(fat & (err > h)), err[fat].max())
    assert np.mean(err <= h) >= 0.98
    assert np.median(err) <= 0.1 * h


@pytest.mark.slow
def test_methods_vs_exact_oracle_long():
    err, n, holds, fat = run(8000, seed=1, check_sampling_bound=True)
    assert holds.all()
    assert np.all(err[fat] <= 0.01)
    assert np.mean(err <= 0.01) >= 0.98


def test_sampling_refinement_off_is_the_plain_grid():
    """refine_levels=0: the closest strictly valid point of the grid x + h (i, j) (brute
    force over that grid); the refined answer is never farther."""
    rng = np.random.default_rng(5)
    h = 0.02
    for _ in range(200):
        search, invalid = random_scene(rng)
        x = random_query(rng, search, invalid)
        q0 = find_safe_foothold(x, search, invalid, method="sampling", grid_spacing_m=h,
                                refine_levels=0)
        q5 = find_safe_foothold(x, search, invalid, method="sampling", grid_spacing_m=h)
        lo, hi = search.vertices.min(axis=0), search.vertices.max(axis=0)
        i = np.arange(np.ceil((lo[0] - x[0]) / h), np.floor((hi[0] - x[0]) / h) + 1)
        j = np.arange(np.ceil((lo[1] - x[1]) / h), np.floor((hi[1] - x[1]) / h) + 1)
        g = np.stack(np.meshgrid(x[0] + i * h, x[1] + j * h), -1).reshape(-1, 2)
        g = g[strictly_valid(g, search, invalid)] if len(g) else g
        if strictly_valid(x, search, invalid)[0]:
            np.testing.assert_array_equal(q0, x)
            continue
        if len(g) == 0:
            assert q0 is None and q5 is None
            continue
        d_grid = np.min(np.linalg.norm(g - x, axis=1))
        assert np.linalg.norm(q0 - x) == pytest.approx(d_grid, abs=1e-12)
        assert np.linalg.norm(q5 - x) <= d_grid + 1e-12
    with pytest.raises(ValueError, match="refine_levels"):
        find_safe_foothold([2.0, 0.0], search, [], method="sampling", refine_levels=-1)


def test_valid_point_returned_unchanged():
    search = ConvexPolygon([[0, 0], [1, 0], [1, 1], [0, 1]])
    obst = [ConvexPolygon([[0.4, 0.4], [0.6, 0.4], [0.6, 0.6], [0.4, 0.6]])]
    for x in ([0.2, 0.3], [0.4, 0.5], [1.0, 1.0]):  # interior, obstacle boundary, corner
        for method in ("safe_regions", "geometric", "sampling"):
            q = find_safe_foothold(x, search, obst, method)
            if method == "sampling" and x == [0.4, 0.5]:
                # sampling keeps only points strictly outside the invalid polygons
                assert np.linalg.norm(q - x) <= 0.01 * np.sqrt(2.0)
                continue
            np.testing.assert_array_equal(q, x)


def test_known_answers():
    search = ConvexPolygon([[0, 0], [1, 0], [1, 1], [0, 1]])
    obst = [ConvexPolygon([[0.4, 0.4], [0.6, 0.4], [0.6, 0.6], [0.4, 0.6]])]
    x = np.array([0.45, 0.5])
    for method in ("safe_regions", "geometric"):
        np.testing.assert_allclose(find_safe_foothold(x, search, obst, method), [0.4, 0.5],
                                   atol=1e-12)
    # two overlapping obstacles: the closest boundary point is inside the other one, the
    # next valid point along that boundary is the answer
    obst2 = obst + [ConvexPolygon([[0.3, 0.45], [0.42, 0.45], [0.42, 0.55], [0.3, 0.55]])]
    ref = exact_closest(x, search, obst2)
    for method in ("safe_regions", "geometric"):
        q = find_safe_foothold(x, search, obst2, method)
        assert np.linalg.norm(q - x) == pytest.approx(np.linalg.norm(ref - x), abs=1e-9)
    # outside the search area: projected onto it
    np.testing.assert_allclose(find_safe_foothold([1.5, 0.5], search, obst, "geometric"),
                               [1.0, 0.5])


def test_empty_valid_area_returns_none():
    search = ConvexPolygon([[0, 0], [1, 0], [1, 1], [0, 1]])
    cover = [ConvexPolygon([[-1, -1], [0.6, -1], [0.6, 2], [-1, 2]]),
             ConvexPolygon([[0.5, -1], [2, -1], [2, 2], [0.5, 2]])]
    for method in ("safe_regions", "geometric", "sampling"):
        assert find_safe_foothold([0.5, 0.5], search, cover, method) is None


def test_bad_input():
    search = ConvexPolygon([[0, 0], [1, 0], [1, 1], [0, 1]])
    with pytest.raises(ValueError, match="NaN"):
        find_safe_foothold([np.nan, 0.0], search, [])
    with pytest.raises(ValueError, match="unknown method"):
        find_safe_foothold([0.0, 0.0], search, [], method="magic")
    with pytest.raises(ValueError, match="no options"):
        find_safe_foothold([0.0, 0.0], search, [], method="geometric", grid_spacing_m=0.1)
    with pytest.raises(ValueError, match="grid_spacing_m"):
        find_safe_foothold([2.0, 0.0], search, [], method="sampling", grid_spacing_m=-1.0)
    with pytest.raises(ValueError, match="collinear"):
        find_safe_foothold([0.0, 0.0], search, [[[0, 0], [1, 1], [2, 2]]])


def test_invalid_first_seed_logged_not_raised(caplog):
    search = ConvexPolygon([[0, 0], [1, 0], [1, 1], [0, 1]])
    obst = [ConvexPolygon([[0.4, 0.4], [0.6, 0.4], [0.6, 0.6], [0.4, 0.6]])]
    with caplog.at_level(logging.WARNING, logger="lola.geometry.safe_foothold"):
        q = find_safe_foothold([0.45, 0.5], search, obst, first_seed=[0.5, 0.5])
    np.testing.assert_allclose(q, [0.4, 0.5], atol=1e-12)
    assert "first_seed" in caplog.text


def test_seam_between_touching_polygons_is_not_valid():
    # two invalid tiles touching along x = 1 (like the tiles of the unreachable area) and
    # flush with the search-area boundary: neither the seam nor the flush edges are valid
    search = ConvexPolygon([[0, 0], [3, 0], [3, 1], [0, 1]])
    tiles = [ConvexPolygon([[0, 0], [1, 0], [1, 1], [0, 1]]),
             ConvexPolygon([[1, 0], [2, 0], [2, 1], [1, 1]])]
    x = np.array([1.05, 0.5])
    for method in ("safe_regions", "geometric", "sampling"):
        q = find_safe_foothold(x, search, tiles, method)
        assert q[0] >= 2.0 - 1e-12, method
        assert np.linalg.norm(q - x) == pytest.approx(0.95, abs=0.011)
    np.testing.assert_allclose(find_safe_foothold(x, search, tiles, "geometric"), [2.0, 0.5])
    # only seams left: no valid point
    assert find_safe_foothold(x, ConvexPolygon([[0, 0], [2, 0], [2, 1], [0, 1]]), tiles,
                              "geometric") is None
