"""Checks of the safe-foothold methods (:func:`lola.geometry.safe_foothold.find_safe_foothold`)
and the safe regions on one scene of :mod:`lola.world.foothold_scenes`, against the
independent references of :mod:`lola.geometry.foothold_reference`: the exact closest valid
point cross-checked by a fine grid, the answers' errors, the sampling method's plain grid
and error bound, and the share of the valid area the safe regions and Drake's IRIS cover."""

from __future__ import annotations

import math
import time

import numpy as np

from lola.geometry.foothold_reference import (
    coverage_counts,
    fine_grid_closest,
    halfplane_arrays,
    pack_vertices,
    reference_closest,
    robust_valid,
    same_grid_closest,
    sampling_bound,
)
from lola.geometry.polygon import ConvexPolygon
from lola.geometry.safe_foothold import DEFAULT_GRID_SPACING_M, find_safe_foothold
from lola.geometry.safe_regions import find_convex_regions
from lola.world.foothold_scenes import Scene

#: Spacing [m] of the brute-force grid that cross-checks the reference.
FINE_GRID_M = 5e-4
#: Spacing [m] of the grid that measures valid-area coverage.
COVERAGE_GRID_M = 1e-3


def iris_region(scene: Scene):
    """(ConvexPolygon or None, elapsed µs total, elapsed µs of the Iris call, error)."""
    from pydrake.geometry.optimization import HPolyhedron, Iris, IrisOptions, VPolytope

    t0 = time.perf_counter_ns()
    obstacles = [VPolytope(np.asfortranarray(v.T)) for v in scene.area.all_vertices]
    domain = HPolyhedron(scene.search.A, scene.search.b)
    t1 = time.perf_counter_ns()
    try:
        region = Iris(obstacles, scene.x_ideal, domain, IrisOptions())
    except Exception as err:  # noqa: BLE001 (IRIS failures are results, not crashes)
        t2 = time.perf_counter_ns()
        return None, (t2 - t0) * 1e-3, (t2 - t1) * 1e-3, str(err)
    t2 = time.perf_counter_ns()
    try:
        poly = ConvexPolygon.from_halfplanes(region.A(), region.b())
    except ValueError as err:
        return None, (t2 - t0) * 1e-3, (t2 - t1) * 1e-3, f"degenerate IRIS region: {err}"
    return poly, (t2 - t0) * 1e-3, (t2 - t1) * 1e-3, None


def scene_arrays(sc: Scene) -> tuple:
    """(sV, sA, sb, A, b, n): the search area's vertices and half-planes, and the invalid
    polygons' half-planes packed (:func:`halfplane_arrays`)."""
    A, b, n = halfplane_arrays(sc.area.all_vertices)
    return (np.asarray(sc.search.vertices), np.asarray(sc.search.A), np.asarray(sc.search.b),
            A, b, n)


def reference_check(sc: Scene, arrays: tuple) -> tuple:
    """(exact closest valid point, its distance to x_m, distance of the fine brute-force
    grid's closest point minus it, whether that grid point is closer)."""
    sV, sA, sb, A, b, n = arrays
    ref = reference_closest(sc.x_requested, sV, sc.area.all_vertices)
    d_ref = float(np.linalg.norm(ref - sc.x_requested))
    gx, gy, g2 = fine_grid_closest(sc.x_requested[0], sc.x_requested[1],
                                    d_ref + 3 * FINE_GRID_M, FINE_GRID_M, sA, sb, A, b, n)
    d_grid = math.sqrt(g2)
    return ref, d_ref, d_grid - d_ref, d_grid < d_ref - 1e-9


def answer_errors(sc: Scene, answers: dict, ref, d_ref: float, arrays: tuple) -> dict:
    """{method of ``answers``: None (no answer) or (valid, distance excess [m], distance to
    the exact point [m], closer than the exact distance)}."""
    sV, sA, sb, A, b, n = arrays
    out = {}
    for m, q in answers.items():
        if q is None:
            out[m] = None
            continue
        valid = robust_valid(np.asarray(q, dtype=float)[None], None, sA, sb, A, b,
                             n_uniform=3600)[0]
        dq = float(np.linalg.norm(q - sc.x_requested))
        out[m] = (bool(valid), dq - d_ref, float(np.linalg.norm(q - ref)), dq < d_ref - 1e-9)
    return out


def sampling_detail(sc: Scene, q_ref, d_ref: float, arrays: tuple) -> dict:
    """The sampling method in detail: its plain grid (refine_levels=0) against brute force
    over that grid, the refined answer ``q_ref`` never farther, and the error bound of both
    by the independent disk oracle (:func:`sampling_bound`)."""
    sV, sA, sb, A, b, n = arrays
    h, x = DEFAULT_GRID_SPACING_M, sc.x_requested
    q_plain = find_safe_foothold(x, sc.search, sc.invalid, method="sampling",
                                 refine_levels=0)
    g = same_grid_closest(x, sV, h, sA, sb, A, b, n)
    out = {"grid_mismatch": (g is None) != (q_plain is None) or (
        g is not None and abs(math.dist(g, x) - math.dist(q_plain, x)) > 1e-12),
        "refined_farther": q_ref is not None and (
            q_plain is None or math.dist(q_ref, x) > math.dist(q_plain, x) + 1e-12)}
    Vv = pack_vertices(sc.area.all_vertices)
    for key, q in (("refined", q_ref), ("plain", q_plain)):
        ok, fat = sampling_bound(x, q, d_ref, h, sV, sA, sb, Vv, A, b, n)
        out[key] = (math.inf if q is None else math.dist(q, x) - d_ref, ok)
    out["fat"] = fat
    return out


def coverage(sc: Scene, arrays: tuple, iris: ConvexPolygon | None) -> dict:
    """The scene's safe regions (with and without refinement) and the counts of the
    COVERAGE_GRID_M grid's points (:func:`coverage_counts`) in the valid area that they and
    the IRIS region ``iris`` (:func:`iris_region`) cover."""
    sV, sA, sb, A, b, n = arrays
    regions = find_convex_regions(sc.search, sc.invalid, sc.x_ideal)
    regions_nr = find_convex_regions(sc.search, sc.invalid, sc.x_ideal, refine=False)
    RA, Rb, Rn = halfplane_arrays([np.asarray(r.vertices) for r in regions])
    IA = np.asarray(iris.A) if iris is not None else np.zeros((1, 2))
    Ib = np.asarray(iris.b) if iris is not None else np.ones(1)
    lo = sV.min(axis=0)
    hi = sV.max(axis=0)
    nx = int(math.ceil((hi[0] - lo[0]) / COVERAGE_GRID_M))
    ny = int(math.ceil((hi[1] - lo[1]) / COVERAGE_GRID_M))
    cnt = coverage_counts(lo[0], lo[1], nx, ny, COVERAGE_GRID_M, sA, sb, A, b, n,
                          RA, Rb, Rn, IA, Ib, iris is not None)
    n_valid = max(int(cnt[0]), 1)
    RA2, Rb2, Rn2 = halfplane_arrays([np.asarray(r.vertices) for r in regions_nr])
    cnt_nr = coverage_counts(lo[0], lo[1], nx, ny, COVERAGE_GRID_M, sA, sb, A, b, n,
                             RA2, Rb2, Rn2, IA, Ib, False)
    return {"regions": regions, "iris": iris, "counts": cnt, "n_valid": n_valid,
            "coverage_without_refinement": cnt_nr[1] / n_valid,
            "n_regions_without_refinement": len(regions_nr)}
