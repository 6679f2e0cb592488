"""Benchmark of the safe-foothold geometry (paper 6.1, 6.2, Table 1).

Random scenes of :mod:`lola.world.foothold_scenes` (a stance foot, 1-8 random obstacles,
the invalid area of the next foothold, a valid ideal foothold x_id and an invalid requested
foothold x_m), checked by :mod:`lola.world.foothold_checks`. For every scene:

- the three methods of ``lola.geometry.safe_foothold.find_safe_foothold`` (safe_regions
  seeded at x_id, geometric, sampling): time per call and error against an exact
  reference computed here independently (closest valid point among the projections of x_m
  onto every edge, every vertex and every edge-edge intersection, first valid by
  distance), itself cross-checked against a fine brute-force grid;
- sampling in detail: its plain grid (``refine_levels=0``) against a brute-force search of
  that grid, and its error bound (lola.geometry.safe_foothold module doc: for every disk
  B(c, h/sqrt2) inside the valid area, |x - q| <= |x - c| + h/sqrt2) against an
  independent disk oracle (:func:`sampling_bound`); the share of answers within one grid
  spacing h of the exact distance, over all scenes and over the scenes whose valid area
  near the exact point holds a disk of diameter h ("fat"; in slivers thinner than the grid
  sampling may answer far away or None);
- Drake's IRIS (``pydrake.geometry.optimization.Iris``) seeded at x_id with the invalid
  polygons as obstacles and the search area as domain: time, share of the valid area its
  single region covers, whether it contains the seed; next to it the coverage of the safe
  regions (all, and the first one, grown from x_id);

then paper Table 1: "Comp. A_s" (invalid_area + find_convex_regions for scenes with 4
obstacles) and "Find closest point" (closest_point_in_regions), with the paper's numbers.

    python experiments/safe_footholds.py                      # 1000 scenes
    python experiments/safe_footholds.py --scenes 200 --obstacles 4 --report r.json
    python experiments/safe_footholds.py --test --plots /tmp/plots

Times are wall-clock ``time.perf_counter_ns`` of single calls in this process after a
warm-up (numba compilation), with the garbage collector off while timing.
"""

from __future__ import annotations

import argparse
import gc
import json
import logging
import math
import os
import sys
import time
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from lola.machine import machine_info
from lola.geometry.foothold_reference import (
    DISK_GRID_M,
    coverage_counts,
    fine_grid_closest,
    halfplane_arrays,
    n_redundant,
)
from lola.geometry.ground import invalid_area
from lola.geometry.safe_foothold import (
    DEFAULT_GRID_SPACING_M,
    DEFAULT_REFINE_LEVELS,
    find_safe_foothold,
)
from lola.geometry.safe_regions import (
    DEFAULT_SEED_SPACING_M,
    PackedRegions,
    closest_point_in_regions,
    find_convex_regions,
    find_convex_regions_packed,
)
from lola.geometry.ssv import pack_ssvs
from lola.visualization.ground_plots import save_ground_plot
from lola.geometry.next_foothold import compute_safe_regions, safe_regions_packed
from lola.world.foothold_checks import (
    COVERAGE_GRID_M,
    FINE_GRID_M,
    answer_errors,
    coverage,
    iris_region,
    reference_check,
    sampling_detail,
    scene_arrays,
)
from lola.world.foothold_scenes import KINDS, Scene, make_scenes

REPO = Path(__file__).resolve().parent.parent

log = logging.getLogger("safe_footholds")

METHODS = ("safe_regions", "geometric", "sampling")
#: Paper Table 1 (i7-4770S, QNX), microseconds.
PAPER_TABLE1_US = {"comp_A_s": (600.0, 2000.0), "find_closest_point": (4.0, 250.0)}
#: Acceptance targets of the issue on this machine, microseconds (avg, max).
TARGET_US = {"comp_A_s": (150.0, 600.0), "find_closest_point": (2.0, 20.0)}
#: Error bounds of the issue: safe regions within 1 mm of the exact distance.
SAFE_REGIONS_ERROR_BOUND_M = 1e-3


# ============================================================================ timing
def _stats(values: Sequence[float]) -> dict:
    a = np.asarray(values, dtype=float)
    if a.size == 0:
        return {"n": 0}
    return {"n": int(a.size), "avg": float(a.mean()), "min": float(a.min()),
            "p50": float(np.percentile(a, 50)),
            "p99": float(np.percentile(a, 99)), "max": float(a.max())}


def _time_call(fn: Callable[[], Any]) -> tuple[Any, float]:
    """(result, elapsed µs) of one call."""
    t0 = time.perf_counter_ns()
    out = fn()
    return out, (time.perf_counter_ns() - t0) * 1e-3


class _NoGC:
    """Garbage collector off (collected once on entry). A collection right before a timed
    call makes that call several times slower (measured: invalid_area 87 -> 286 µs, cold
    caches), so the phases run with gc off instead of collecting per call."""

    def __enter__(self):
        self._was = gc.isenabled()
        if self._was:
            gc.collect()
            gc.disable()

    def __exit__(self, *exc):
        if self._was:
            gc.enable()


def _method_options(method: str, scene: Scene) -> dict:
    if method == "safe_regions":
        return {"first_seed": scene.x_ideal}
    return {}


# ============================================================================ runs
def _time_methods(sc: Scene, reps: int) -> tuple[dict, dict]:
    """({method: answer}, {method: [µs of each of the ``reps`` calls]})."""
    answers, times = {}, {m: [] for m in METHODS}
    with _NoGC():
        for m in METHODS:
            opts = _method_options(m, sc)
            for _ in range(reps):
                q, us = _time_call(lambda: find_safe_foothold(
                    sc.x_requested, sc.search, sc.invalid, method=m, **opts))
                times[m].append(us)
            answers[m] = q
    return answers, times


def run_methods(scenes: Sequence[Scene], reps: int) -> tuple[dict, list[dict]]:
    """Times, errors, IRIS and coverage for every scene: (summary, per-scene records)."""
    records: list[dict] = []
    per_scene: list[dict] = []
    t_start = time.perf_counter()
    for sc in scenes:
        if sc.index and sc.index % 100 == 0:
            print(f"  scene {sc.index}/{len(scenes)} ({time.perf_counter() - t_start:.0f} s)",
                  file=sys.stderr, flush=True)
        arrays = scene_arrays(sc)
        redundant = n_redundant(sc.area.all_vertices)
        ref, d_ref, ref_gap, grid_closer = reference_check(sc, arrays)
        answers, times = _time_methods(sc, reps)
        errors = answer_errors(sc, answers, ref, d_ref, arrays)
        sampling = sampling_detail(sc, answers["sampling"], d_ref, arrays)
        with _NoGC():
            iris, t_iris, t_iris_call, iris_error = iris_region(sc)
        cov = coverage(sc, arrays, iris)
        cov.update(iris_time_us=t_iris, iris_call_us=t_iris_call, iris_error=iris_error)
        records.append({"times": times, "errors": errors, "sampling": sampling, "cov": cov,
                        "ref_gap": ref_gap, "grid_closer": grid_closer,
                        "redundant": redundant})
        cnt, n_valid, iris = cov["counts"], cov["n_valid"], cov["iris"]
        per_scene.append({
            "index": sc.index, "n_obstacles": sc.n_obstacles, "n_ssvs": len(sc.ssvs),
            "n_invalid_polygons": len(sc.invalid), "d_ref_m": d_ref,
            "answers": {m: (None if answers[m] is None else np.asarray(answers[m]).tolist())
                        for m in METHODS},
            "reference": ref.tolist(), "regions": cov["regions"], "iris": iris,
            "valid_area_m2": cnt[0] * COVERAGE_GRID_M ** 2,
            "coverage_safe_regions": cnt[1] / n_valid,
            "coverage_iris": cnt[3] / n_valid if iris is not None else None,
        })
    return _methods_summary(scenes, records), per_scene


def _sampling_shares(err, bound, fat: np.ndarray) -> dict:
    """Shares of the sampling errors ``err`` within one grid spacing (all scenes, the fat
    ones), their maxima and the violations of the error bound."""
    h = DEFAULT_GRID_SPACING_M
    err = np.asarray(err, dtype=float)
    return {
        "share_within_grid_spacing": float(np.mean(err <= h)),
        "share_within_grid_spacing_where_fat": (
            float(np.mean(err[fat] <= h)) if fat.any() else None),
        "max_error_where_fat_m": float(np.max(err[fat])) if fat.any() else None,
        "max_error_m": float(np.max(err)),
        "n_bound_violations": int(np.count_nonzero(~np.asarray(bound, dtype=bool))),
    }


def _methods_summary(scenes: Sequence[Scene], records: Sequence[dict]) -> dict:
    """The report of :func:`run_methods` from its per-scene records."""
    out = {"methods": {}, "iris": {}, "coverage": {}, "reference_check": {}}
    for m in METHODS:
        answered = [r["errors"][m] for r in records if r["errors"][m] is not None]
        out["methods"][m] = {
            "time_us": _stats([t for r in records for t in r["times"][m]]),
            "distance_excess_m": _stats([e[1] for e in answered]),
            "point_error_m": _stats([e[2] for e in answered]),
            "n_invalid_answers": sum(not e[0] for e in answered),
            "n_none_answers": len(records) - len(answered),
        }
    smp_records = [r["sampling"] for r in records]
    fat = np.asarray([s["fat"] for s in smp_records], dtype=bool)
    smp = out["methods"]["sampling"]
    smp["grid_spacing_m"] = DEFAULT_GRID_SPACING_M
    smp["refine_levels"] = DEFAULT_REFINE_LEVELS
    # None answers count as not within; fat: a disk of diameter h inside the valid area
    # with its centre within d* + h of x (see sampling_bound)
    smp.update(_sampling_shares([s["refined"][0] for s in smp_records],
                                [s["refined"][1] for s in smp_records], fat))
    smp["n_fat_scenes"] = int(np.count_nonzero(fat))
    smp["plain_grid"] = _sampling_shares([s["plain"][0] for s in smp_records],
                                         [s["plain"][1] for s in smp_records], fat)
    mismatch = sum(s["grid_mismatch"] for s in smp_records)
    smp["plain_grid"]["n_differs_from_brute_force_grid"] = mismatch
    smp["n_differs_from_brute_force_grid"] = mismatch
    smp["n_refined_farther_than_plain_grid"] = sum(s["refined_farther"] for s in smp_records)
    smp["disk_oracle_grid_m"] = DISK_GRID_M
    out["methods"]["safe_regions"]["seed_spacing_m"] = DEFAULT_SEED_SPACING_M
    covs = [r["cov"] for r in records]
    with_iris = [c for c in covs if c["iris"] is not None]
    iris_cov = [c["counts"][3] / c["n_valid"] for c in with_iris]
    iris_seed = [bool(c["iris"].contains(sc.x_ideal))
                 for sc, c in zip(scenes, covs) if c["iris"] is not None]
    out["iris"] = {
        "time_us": _stats([c["iris_time_us"] for c in covs]),
        "iris_call_time_us": _stats([c["iris_call_us"] for c in covs]),
        "coverage_of_valid_area": _stats(iris_cov),
        "contains_seed_share": float(np.mean(iris_seed)) if iris_seed else None,
        "n_failed": len(covs) - len(with_iris),
        "failures": [c["iris_error"] for c in covs if c["iris"] is None][:5],
        "n_scenes_with_invalid_points": sum(int(c["counts"][5]) != 0 for c in with_iris),
    }
    sr_cov = [c["counts"][1] / c["n_valid"] for c in covs]
    out["coverage"] = {
        "grid_m": COVERAGE_GRID_M,
        "safe_regions": _stats(sr_cov),
        "safe_regions_share_scenes_full": float(np.mean(np.asarray(sr_cov) >= 0.999)),
        "safe_regions_first_region": _stats([c["counts"][2] / c["n_valid"] for c in covs]),
        "safe_regions_without_refinement": _stats(
            [c["coverage_without_refinement"] for c in covs]),
        "n_regions_without_refinement": _stats(
            [c["n_regions_without_refinement"] for c in covs]),
        "iris_single_region": _stats(iris_cov),
        "n_regions": _stats([len(c["regions"]) for c in covs]),
        "n_scenes_regions_with_invalid_points": sum(int(c["counts"][4]) != 0 for c in covs),
    }
    out["invalid_polygons"] = {
        "n": _stats([len(s.invalid) for s in scenes]),
        "n_edges": _stats([sum(len(v) for v in s.area.all_vertices) for s in scenes]),
        "n_contained_in_another": _stats([r["redundant"] for r in records]),
    }
    out["reference_check"] = {
        "fine_grid_m": FINE_GRID_M,
        "n_scenes": len(records),
        "n_grid_closer_than_reference": sum(r["grid_closer"] for r in records),
        "n_sampling_closer_than_reference": sum(
            r["errors"]["sampling"] is not None and r["errors"]["sampling"][3]
            for r in records),
        "grid_minus_reference_m": _stats([r["ref_gap"] for r in records]),
    }
    return out


def _time_comp_A_s(sc: Scene, reps: int) -> dict:
    """``reps`` timed calls per path of Comp. A_s on one scene (see :func:`run_table1`):
    lists of µs per call and the last call's results."""
    r = {k: [] for k in ("total", "cpu", "list", "parts", "paper", "paper_nr", "t_area",
                         "t_regions", "t_area_ssvs")}
    env = sc.env
    with _NoGC():
        for _ in range(reps):
            # the robot's real-time call: from E and the stance foot to the regions
            c0 = time.thread_time_ns()
            t0 = time.perf_counter_ns()
            sr = compute_safe_regions(0, sc.swing_side, sc.x_ideal, sc.foot_yaw_rad,
                                      sc.stance_xy, sc.stance_yaw_rad, env)
            t1 = time.perf_counter_ns()
            r["cpu"].append((time.thread_time_ns() - c0) * 1e-3)
            r["total"].append((t1 - t0) * 1e-3)
            # its parts: invalid area from E, Algorithm 1 (packed regions)
            t2 = time.perf_counter_ns()
            area = invalid_area(sc.stance_xy, sc.stance_yaw_rad, sc.swing_side,
                                sc.foot_yaw_rad, env)
            t3 = time.perf_counter_ns()
            packed = safe_regions_packed(area, sc.x_ideal)
            t4 = time.perf_counter_ns()
            r["t_area"].append((t3 - t2) * 1e-3)
            r["t_regions"].append((t4 - t3) * 1e-3)
            r["parts"].append((t4 - t2) * 1e-3)
            # the paper's construction: per-SSV polygons, search area + kinematic pieces
            t5 = time.perf_counter_ns()
            area_s = invalid_area(sc.stance_xy, sc.stance_yaw_rad, sc.swing_side,
                                  sc.foot_yaw_rad, sc.ssvs)
            t6 = time.perf_counter_ns()
            find_convex_regions_packed(area_s.search_area, area_s.packed(), sc.x_ideal)
            t7 = time.perf_counter_ns()
            r["t_area_ssvs"].append((t6 - t5) * 1e-3)
            r["paper"].append((t7 - t5) * 1e-3)
            # ... without refinement (paper Algorithm 1 with the seed grid only)
            t8 = time.perf_counter_ns()
            area_s = invalid_area(sc.stance_xy, sc.stance_yaw_rad, sc.swing_side,
                                  sc.foot_yaw_rad, sc.ssvs)
            find_convex_regions_packed(area_s.search_area, area_s.packed(), sc.x_ideal,
                                       refine=False)
            t9 = time.perf_counter_ns()
            r["paper_nr"].append((t9 - t8) * 1e-3)
            # the object path: ConvexPolygon views in, a list of ConvexPolygon out
            t10 = time.perf_counter_ns()
            area2 = invalid_area(sc.stance_xy, sc.stance_yaw_rad, sc.swing_side,
                                 sc.foot_yaw_rad, sc.ssvs)
            find_convex_regions(area2.search_area, area2.all, sc.x_ideal)
            r["list"].append((time.perf_counter_ns() - t10) * 1e-3)
    r.update(regions_list=list(sr.regions), area=area, packed=packed, area_s=area_s)
    return r


def _time_closest_point(regions: list, packed, area, queries: int, loop: int,
                        rng: np.random.Generator) -> dict:
    """Find closest point on one scene's regions at ``queries`` random points of the search
    area's bounding box grown by 5 cm (see :func:`run_table1`), µs per call."""
    r = {k: [] for k in ("loop_avg", "loop_cpu", "single", "single_best", "single_list")}
    lo = area.search_area_vertices.min(axis=0) - 0.05
    hi = area.search_area_vertices.max(axis=0) + 0.05
    pts = rng.uniform(lo, hi, (queries, 2))
    closest_point_in_regions(regions, pts[0])  # pack the list once (cached)
    with _NoGC():
        for p in pts:
            best = best_c = math.inf
            for _rep in range(3):
                c0 = time.thread_time_ns()
                t0 = time.perf_counter_ns()
                for _ in range(loop):
                    closest_point_in_regions(packed, p)
                best = min(best, (time.perf_counter_ns() - t0) * 1e-3 / loop)
                best_c = min(best_c, (time.thread_time_ns() - c0) * 1e-3 / loop)
            r["loop_avg"].append(best)
            r["loop_cpu"].append(best_c)
            point_single = []
            for _ in range(3):
                _, us = _time_call(lambda: closest_point_in_regions(packed, p))
                point_single.append(us)
                _, us = _time_call(lambda: closest_point_in_regions(regions, p))
                r["single_list"].append(us)
            r["single"].extend(point_single)
            r["single_best"].append(min(point_single))
    return r


def run_table1(scenes: Sequence[Scene], reps: int, queries: int, loop: int,
               rng: np.random.Generator) -> dict:
    """Paper Table 1: Comp. A_s and Find closest point.

    Comp. A_s is the robot's real-time call, ``compute_safe_regions`` as
    ``SafeRegionsSystem.compute`` makes it, from the environment model E (its cached packed
    SSVs: a box is one convex obstacle) and the stance foot: invalid area, then Algorithm 1
    with the reachable polygon as the domain and the enlarged obstacles as invalid
    polygons, giving the packed regions the adaptation queries (their ConvexPolygon objects
    are built on first access, for plots and the exact mode, not in this call). Per scene
    the best of ``reps`` calls (the other processes of this machine only add time); avg and
    max are over scenes. All single calls are kept as well, and the parts and other paths are timed
    next to it: invalid_area from E, safe_regions_packed; the paper's construction (per-SSV
    polygons from the SSV list, search area with the kinematic pieces as invalid polygons,
    the path this row measured before) with and without refinement; the ConvexPolygon-list
    API (find_convex_regions) on that.
    Find closest point: per query point the best of 3 loops of ``loop`` calls gives the
    average; the max is the worst query point's best of 3 single calls (all single calls
    are kept as well)."""
    comps, closest, t_pack, t_pack_E = [], [], [], []
    for sc in scenes:
        # E keeps its SSVs packed, rebuilt when E changes (EnvironmentModel.packed): done
        # here, timed on its own; the calls below use that cache (the same E every call)
        t_pack_E.append(_time_call(sc.env.packed)[1])
        c = _time_comp_A_s(sc, reps)
        comps.append(c)
        regions, packed = c["regions_list"], c["packed"]
        if not regions or packed is None:
            continue
        t_pack.append(_time_call(lambda: PackedRegions(regions))[1])
        closest.append(_time_closest_point(regions, packed, c["area"], queries, loop, rng))
    return {"comp_A_s": _comp_A_s_summary(comps, t_pack_E),
            "find_closest_point": _closest_point_summary(closest, t_pack)}


def _comp_A_s_summary(comps: Sequence[dict], t_pack_E: list) -> dict:
    """The Comp. A_s row of :func:`run_table1` from the scenes' timings."""
    best = {k: [min(c[k]) for c in comps] for k in ("total", "cpu", "list", "parts", "paper",
                                                     "paper_nr")}
    every = {k: [t for c in comps for t in c[k]] for k in ("total", "t_area", "t_regions",
                                                          "t_area_ssvs")}
    return {"avg_us": float(np.mean(best["total"])), "max_us": float(np.max(best["total"])),
            "best_of_reps_us": _stats(best["total"]), "all_calls_us": _stats(every["total"]),
            "first_call_per_scene_us": _stats([c["total"][0] for c in comps]),
            "cpu_time_best_of_reps_us": _stats(best["cpu"]),
            "path": "compute_safe_regions(step, foot, x_id, foot_yaw, stance_xy, stance_yaw, E)"
                    " = invalid_area(E) -> safe_regions_packed (reachable polygon as the "
                    "domain, enlarged obstacles) -> PackedRegions (their ConvexPolygons are "
                    "built on first access, outside this call)",
            "breakdown_us": {"invalid_area_from_E": _stats(every["t_area"]),
                             "safe_regions_packed": _stats(every["t_regions"]),
                             "invalid_area_from_ssv_list_per_ssv": _stats(every["t_area_ssvs"])},
            "parts_best_of_reps_us": _stats(best["parts"]),
            "pack_E_after_a_change_us": _stats(t_pack_E),
            "paper_construction_best_of_reps_us": _stats(best["paper"]),
            "paper_construction_without_refinement_best_of_reps_us": _stats(best["paper_nr"]),
            "paper_construction_path": "invalid_area(SSV list, per-SSV polygons) -> "
                                       "find_convex_regions_packed(search_area, all "
                                       "invalid polygons incl. kinematic pieces, x_id)",
            "convex_polygon_path_best_of_reps_us": _stats(best["list"]),
            "n_regions": _stats([len(c["regions_list"]) for c in comps]),
            "n_invalid_polygons_from_E": _stats([len(c["area"].invalid_n) for c in comps]),
            "n_invalid_polygons_per_ssv": _stats([len(c["area_s"].invalid_n) for c in comps]),
            "paper_avg_us": PAPER_TABLE1_US["comp_A_s"][0],
            "paper_max_us": PAPER_TABLE1_US["comp_A_s"][1],
            "target_avg_us": TARGET_US["comp_A_s"][0], "target_max_us": TARGET_US["comp_A_s"][1]}


def _closest_point_summary(closest: Sequence[dict], t_pack: list) -> dict:
    """The Find closest point row of :func:`run_table1` from the scenes' timings."""
    every = {k: [t for c in closest for t in c[k]]
             for k in ("loop_avg", "loop_cpu", "single", "single_best", "single_list")}
    return {"avg_us": float(np.mean(every["loop_avg"])),
            "max_us": float(np.max(every["single_best"])),
            "single_call_best_of_3_us": _stats(every["single_best"]),
            "loop_avg_us": _stats(every["loop_avg"]), "single_call_us": _stats(every["single"]),
            "cpu_time_loop_avg_us": _stats(every["loop_cpu"]),
            "single_call_region_list_us": _stats(every["single_list"]),
            "pack_regions_us": _stats(t_pack),
            "paper_avg_us": PAPER_TABLE1_US["find_closest_point"][0],
            "paper_max_us": PAPER_TABLE1_US["find_closest_point"][1],
            "target_avg_us": TARGET_US["find_closest_point"][0],
            "target_max_us": TARGET_US["find_closest_point"][1]}


def warm_up(scenes: Sequence[Scene]) -> float:
    """Run every timed function on a few scenes (numba compilation); returns seconds."""
    t0 = time.perf_counter()
    for sc in scenes[:3]:
        for m in METHODS:
            find_safe_foothold(sc.x_requested, sc.search, sc.invalid, method=m,
                               **_method_options(m, sc))
        area = invalid_area(sc.stance_xy, sc.stance_yaw_rad, sc.swing_side, sc.foot_yaw_rad,
                            sc.ssvs)
        invalid_area(sc.stance_xy, sc.stance_yaw_rad, sc.swing_side, sc.foot_yaw_rad,
                     pack_ssvs(sc.ssvs))  # read-only packed arrays: their own numba types
        compute_safe_regions(0, sc.swing_side, sc.x_ideal, sc.foot_yaw_rad, sc.stance_xy,
                             sc.stance_yaw_rad, sc.env)
        find_convex_regions_packed(area.search_area, area.packed(), sc.x_ideal)
        find_convex_regions_packed(area.search_area, area.packed(), sc.x_ideal, refine=False)
        regions = find_convex_regions(area.search_area, area.all, sc.x_ideal)
        if regions:
            packed = PackedRegions(regions)
            for _ in range(100):
                closest_point_in_regions(packed, sc.x_requested)
        iris_region(sc)
        sV = np.asarray(sc.search.vertices)
        A, b, n = halfplane_arrays(sc.area.all_vertices)
        fine_grid_closest(sc.x_requested[0], sc.x_requested[1], 0.01, FINE_GRID_M,
                           np.asarray(sc.search.A), np.asarray(sc.search.b), A, b, n)
        RA, Rb, Rn = halfplane_arrays([np.asarray(r.vertices) for r in regions] or [sV])
        coverage_counts(sV[0, 0], sV[0, 1], 2, 2, 0.01, np.asarray(sc.search.A),
                         np.asarray(sc.search.b), A, b, n, RA, Rb, Rn, np.zeros((1, 2)),
                         np.ones(1), False)
    return time.perf_counter() - t0


# ============================================================================ output
def _git_state() -> dict:
    """HEAD commit and the uncommitted files of lola/geometry (the code measured)."""
    import subprocess

    def git(*args: str) -> str:
        try:
            return subprocess.run(["git", "-C", str(REPO), *args], capture_output=True,
                                  text=True, timeout=10).stdout.rstrip("\n")
        except (OSError, subprocess.SubprocessError):
            return ""

    dirty = [line[3:] for line in git("status", "--porcelain", "--", "lola/geometry",
                                      "lola/world").splitlines()]
    return {"head": git("rev-parse", "--short", "HEAD").strip(),
            "uncommitted_geometry_files": dirty}


def _format_methods(report: dict) -> list[str]:
    """Lines of :func:`format_table`: the scenes, the methods' times and errors, sampling in
    detail and the reference check."""
    L = []
    cfg = report["config"]
    L.append(f"Safe-foothold benchmark: {cfg['scenes']} scenes, {cfg['obstacles'][0]}-"
             f"{cfg['obstacles'][1]} obstacles, seed {cfg['seed']}  ({report['machine']['cpu']}, "
             f"{report['machine']['cpus_available']} CPUs, load average at start "
             f"{(report['load_average_at_start'] or [math.nan])[0]:.1f}, Python loop of 3 M "
             f"additions {report['machine']['python_loop_3M_additions_s']:.2f} s"
             f"; git {report['git']['head']}"
             + (f" + uncommitted {', '.join(report['git']['uncommitted_geometry_files'])}"
                if report['git']['uncommitted_geometry_files'] else "") + ")")
    sc = report["scenes"]
    L.append(f"  SSVs per scene {sc['n_ssvs']['avg']:.1f} avg / {sc['n_ssvs']['max']:.0f} max, "
             f"invalid polygons {sc['n_invalid_polygons']['avg']:.1f} avg / "
             f"{sc['n_invalid_polygons']['max']:.0f} max, distance x_m -> valid "
             f"{1e3 * sc['d_ref_m']['avg']:.1f} mm avg")
    ip = report["invalid_polygons"]
    L.append(f"  invalid polygon edges {ip['n_edges']['avg']:.0f} avg / {ip['n_edges']['max']:.0f}"
             f" max; polygons contained in another {ip['n_contained_in_another']['avg']:.1f} avg"
             f" / {ip['n_contained_in_another']['max']:.0f} max")
    L.append("")
    L.append(f"{'method':<14}{'avg µs':>10}{'p99 µs':>10}{'max µs':>10}"
             f"{'err avg mm':>12}{'err max mm':>12}{'invalid':>9}")
    for m in METHODS:
        r = report["methods"][m]
        t, e = r["time_us"], r["distance_excess_m"]
        e_avg, e_max = (0.0 if abs(v) < 1e-12 else v for v in (e["avg"], e["max"]))
        L.append(f"{m:<14}{t['avg']:>10.1f}{t['p99']:>10.1f}{t['max']:>10.1f}"
                 f"{1e3 * e_avg:>12.4f}{1e3 * e_max:>12.4f}{r['n_invalid_answers']:>9d}")
    ir = report["iris"]
    L.append(f"{'IRIS':<14}{ir['time_us']['avg']:>10.1f}{ir['time_us']['p99']:>10.1f}"
             f"{ir['time_us']['max']:>10.1f}{'(one region)':>24}")
    L.append("  (err = distance to the answer minus exact distance to the valid area; invalid ="
             " answers inside an invalid polygon)")
    smp = report["methods"]["sampling"]
    pg = smp["plain_grid"]
    fat_pct = (lambda v: "n/a" if v is None else f"{100 * v:.1f} %")
    L.append(f"  sampling grid {1e3 * smp['grid_spacing_m']:.0f} mm + {smp['refine_levels']} "
             f"refinement levels: error within one spacing in "
             f"{100 * smp['share_within_grid_spacing']:.1f} % of all scenes, in "
             f"{fat_pct(smp['share_within_grid_spacing_where_fat'])} of the "
             f"{smp['n_fat_scenes']} where the valid area near x* holds a disk of diameter "
             f"h (max {1e3 * (smp['max_error_where_fat_m'] or 0.0):.1f} mm there); "
             f"bound |x - q| <= |x - c| + h/sqrt2 violated in {smp['n_bound_violations']}")
    L.append(f"  plain grid (refine_levels=0, the paper's method): within one spacing in "
             f"{100 * pg['share_within_grid_spacing']:.1f} % / where fat "
             f"{fat_pct(pg['share_within_grid_spacing_where_fat'])} (max "
             f"{1e3 * (pg['max_error_where_fat_m'] or 0.0):.1f} mm), bound violated in "
             f"{pg['n_bound_violations']}; differs from a brute-force search of its grid in "
             f"{smp['n_differs_from_brute_force_grid']} scenes; refined farther than plain in "
             f"{smp['n_refined_farther_than_plain_grid']}")
    rc = report["reference_check"]
    L.append(f"  reference vs {1e3 * rc['fine_grid_m']:.1f} mm brute-force grid: "
             f"{rc['n_grid_closer_than_reference']} of {rc['n_scenes']} grids closer than the "
             f"reference, grid - reference {1e3 * rc['grid_minus_reference_m']['avg']:.3f} mm avg"
             f" / {1e3 * rc['grid_minus_reference_m']['max']:.3f} mm max")
    return L


def _format_coverage(report: dict) -> list[str]:
    """Lines of :func:`format_table`: the valid area's coverage by the regions and IRIS."""
    L = []
    ir = report["iris"]
    cov = report["coverage"]
    L.append(f"Coverage of the valid area ({1e3 * cov['grid_m']:.0f} mm grid)   "
             f"{'avg':>7}{'min':>8}{'p50':>8}")
    for key, label in (("safe_regions", "safe regions (all)"),
                       ("safe_regions_first_region", "safe regions (first, at x_id)"),
                       ("safe_regions_without_refinement", "safe regions (refine=False)"),
                       ("iris_single_region", "IRIS (single region at x_id)")):
        s = cov[key]
        if s.get("n", 0):
            L.append(f"  {label:<38}{100 * s['avg']:>6.1f}%{100 * s['min']:>7.1f}%"
                     f"{100 * s['p50']:>7.1f}%")
    L.append(f"  safe regions per scene {cov['n_regions']['avg']:.1f} avg / "
             f"{cov['n_regions']['max']:.0f} max; scenes fully covered (>= 99.9 %) "
             f"{100 * cov['safe_regions_share_scenes_full']:.1f} %")
    seed = ir["contains_seed_share"]
    L.append(f"  IRIS: contains the seed in {100 * seed:.1f} % of scenes, failed in "
             f"{ir['n_failed']}, Iris() call alone {ir['iris_call_time_us']['avg']:.0f} µs avg")
    return L


def _format_table1(report: dict) -> list[str]:
    """Lines of :func:`format_table`: paper Table 1 and its parts."""
    L = []
    t1 = report["table1"]
    L.append("(Comp. A_s per scene: best of the repetitions; find closest point: avg of the "
             "best of 3 loops, max of the best of 3 single calls per query point)")
    L.append(f"Paper Table 1 ({t1['n_scenes']} scenes with {t1['n_obstacles']} obstacles)"
             f"{'avg µs':>10}{'max µs':>10}   paper avg/max (i7-4770S)   target avg/max")
    c = t1["comp_A_s"]
    L.append(f"  {'Comp. A_s':<44}{c['avg_us']:>10.1f}{c['max_us']:>10.1f}"
             f"   {c['paper_avg_us']:>6.0f} / {c['paper_max_us']:<6.0f}"
             f"             {c['target_avg_us']:.0f} / {c['target_max_us']:.0f}")
    f = t1["find_closest_point"]
    L.append(f"  {'Find closest point':<44}{f['avg_us']:>10.2f}{f['max_us']:>10.2f}"
             f"   {f['paper_avg_us']:>6.0f} / {f['paper_max_us']:<6.0f}"
             f"             {f['target_avg_us']:.0f} / {f['target_max_us']:.0f}")
    L.append("  Comp. A_s = compute_safe_regions from E and the stance foot (the robot's "
             "call: invalid area, Algorithm 1 on the reachable polygon, packed regions)")
    bd = c["breakdown_us"]
    pt, pp, pn = (c["parts_best_of_reps_us"], c["paper_construction_best_of_reps_us"],
                  c["paper_construction_without_refinement_best_of_reps_us"])
    L.append(f"  parts avg/max µs (all calls): invalid_area(E) "
             f"{bd['invalid_area_from_E']['avg']:.1f}"
             f"/{bd['invalid_area_from_E']['max']:.1f}, safe_regions_packed "
             f"{bd['safe_regions_packed']['avg']:.1f}/{bd['safe_regions_packed']['max']:.1f}; "
             f"both, best of reps {pt['avg']:.1f}/{pt['max']:.1f}")
    L.append(f"  paper construction (per-SSV polygons, search area + kinematic pieces; "
             f"{c['n_invalid_polygons_per_ssv']['avg']:.1f} invalid polygons avg vs "
             f"{c['n_invalid_polygons_from_E']['avg']:.1f} from E): {pp['avg']:.1f} avg / "
             f"{pp['max']:.1f} max µs, refine=False {pn['avg']:.1f} / {pn['max']:.1f}; "
             f"invalid_area from the SSV list {bd['invalid_area_from_ssv_list_per_ssv']['avg']:.1f}"
             f" avg")
    fc = c["first_call_per_scene_us"]
    L.append(f"  Comp. A_s first call per scene (colder caches): {fc['avg']:.1f} avg / "
             f"{fc['max']:.1f} max µs; all calls {c['all_calls_us']['avg']:.1f} avg / "
             f"{c['all_calls_us']['max']:.1f} max; packing E once after a change of E "
             f"(before the calls) {c['pack_E_after_a_change_us']['avg']:.1f} avg / "
             f"{c['pack_E_after_a_change_us']['max']:.1f} max")
    cpp = c["convex_polygon_path_best_of_reps_us"]
    L.append(f"  paper construction through ConvexPolygon lists (area.all -> find_convex_regions):"
             f" {cpp['avg']:.1f} avg / {cpp['max']:.1f} max µs")
    L.append(f"  thread CPU time (not counting time other processes take): Comp. A_s "
             f"{c['cpu_time_best_of_reps_us']['avg']:.1f} avg / "
             f"{c['cpu_time_best_of_reps_us']['max']:.1f} max, find closest point "
             f"{f['cpu_time_loop_avg_us']['avg']:.2f} avg µs")
    L.append(f"  Table 1 scenes: {t1['n_ssvs']['avg']:.1f} SSVs, "
             f"{c['n_regions']['avg']:.1f} safe regions avg")
    L.append(f"  Find closest point: loop avg {f['loop_avg_us']['avg']:.2f} µs, single call "
             f"avg {f['single_call_us']['avg']:.2f} / p99 {f['single_call_us']['p99']:.2f} / "
             f"max {f['single_call_us']['max']:.2f} µs (all single calls, PackedRegions); "
             f"region list "
             f"avg {f['single_call_region_list_us']['avg']:.2f} / max "
             f"{f['single_call_region_list_us']['max']:.2f} µs")
    acc = report["acceptance"]
    L.append("  targets met: " + ", ".join(f"{k} {'yes' if v else 'NO'}" for k, v in acc.items()))
    return L


def format_table(report: dict) -> str:
    """The report as a text table."""
    return "\n".join(_format_methods(report) + [""] + _format_coverage(report) + [""]
                     + _format_table1(report))


def pick_plot_scenes(scenes: Sequence[Scene], per_scene: Sequence[dict], n: int) -> list[int]:
    """Indices of example scenes: the scenes whose valid area is at least 15 % of the search
    area and that need at least two safe regions, spread over the obstacle counts (most
    regions first for each count); filled up with the other scenes."""
    good: dict[int, list[int]] = {}
    for i, (sc, ps) in enumerate(zip(scenes, per_scene)):
        if ps["valid_area_m2"] >= 0.15 * sc.search.area and len(ps["regions"]) >= 2:
            good.setdefault(sc.n_obstacles, []).append(i)
    for k in good:
        good[k].sort(key=lambda i: -len(per_scene[i]["regions"]))
    out: list[int] = []
    while len(out) < n and any(good.values()):
        for k in sorted(good, reverse=True):
            if good[k] and len(out) < n:
                out.append(good[k].pop(0))
    out += [i for i in range(len(scenes)) if i not in out][: n - len(out)]
    return out


def write_plots(out_dir: Path, scenes: Sequence[Scene], per_scene: Sequence[dict],
                n: int = 4) -> list[Path]:
    """Example scene pictures with the three methods' answers and the IRIS region."""
    paths = []
    for i in pick_plot_scenes(scenes, per_scene, n):
        sc, ps = scenes[i], per_scene[i]
        ans = {f"{m}": ps["answers"][m] for m in METHODS}
        ans["exact reference"] = ps["reference"]
        extra = {"IRIS region (seed $x_{id}$)": ps["iris"]} if ps["iris"] is not None else None
        iris = (f"{100 * ps['coverage_iris']:.1f} %" if ps["coverage_iris"] is not None
                else "failed")
        title = (f"scene {sc.index}: {sc.n_obstacles} obstacles ({', '.join(sc.kinds)}), "
                 f"{len(sc.ssvs)} SSVs\n{len(ps['regions'])} safe regions covering "
                 f"{100 * ps['coverage_safe_regions']:.1f} % of the valid area, "
                 f"IRIS {iris}; $|x_m - x_m^*|$ = {1e3 * ps['d_ref_m']:.1f} mm")
        p = save_ground_plot(
            out_dir / f"safe_footholds_scene_{sc.index:04d}.png", sc.area, ps["regions"],
            sc.x_ideal, ps["answers"]["safe_regions"],
            (sc.stance_xy[0], sc.stance_xy[1], sc.stance_yaw_rad),
            x_requested=sc.x_requested, answers=ans, extra_regions=extra, title=title)
        paths.append(p)
    return paths


def obstacle_range(text: str) -> tuple[int, int]:
    try:
        parts = [int(p) for p in text.split("-")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"--obstacles must be N or LO-HI, got {text!r}") from None
    lo, hi = (parts[0], parts[0]) if len(parts) == 1 else (parts[0], parts[1])
    if len(parts) > 2 or lo < 1 or hi < lo or hi > 8:
        raise argparse.ArgumentTypeError(f"--obstacles must lie in 1-8 with LO <= HI, got {text!r}")
    return lo, hi


def main(argv: Sequence[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenes", type=int, default=1000, help="number of random scenes")
    parser.add_argument("--obstacles", type=obstacle_range, default=(1, 8),
                        help="obstacles per scene, N or LO-HI within 1-8 (default 1-8)")
    parser.add_argument("--table1-obstacles", type=int, default=4,
                        help="obstacles per scene for paper Table 1 (default 4)")
    parser.add_argument("--seed", type=int, default=0, help="random seed")
    parser.add_argument("--reps", type=int, default=3, help="timed calls per scene and method")
    parser.add_argument("--report", type=Path, help="write the JSON report here")
    parser.add_argument("--plots", type=Path, help="write example scene pictures here")
    parser.add_argument("--test", action="store_true", help="a short run for tests")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    logging.getLogger("lola.geometry.ground").setLevel(logging.ERROR)  # shadow warnings
    if args.scenes < 1 or args.reps < 1:
        parser.error(f"--scenes and --reps must be >= 1, got {args.scenes} and {args.reps}")
    if not 1 <= args.table1_obstacles <= 8:
        parser.error(f"--table1-obstacles must lie in 1-8, got {args.table1_obstacles}")
    n_scenes = 12 if args.test else args.scenes
    reps = 1 if args.test else args.reps
    queries, loop = (5, 20) if args.test else (20, 200)

    git_state = _git_state()
    load = os.getloadavg() if hasattr(os, "getloadavg") else None
    t0 = time.perf_counter()
    scenes, rejected = make_scenes(np.random.default_rng(args.seed), n_scenes, args.obstacles)
    t1_scenes, _ = make_scenes(np.random.default_rng(args.seed + 1_000_003), n_scenes,
                               args.table1_obstacles)
    t_gen = time.perf_counter() - t0
    t_warm = warm_up(scenes)
    print(f"{n_scenes} + {n_scenes} scenes in {t_gen:.1f} s, warm-up {t_warm:.1f} s",
          flush=True)

    t0 = time.perf_counter()
    with _NoGC():
        res, per_scene = run_methods(scenes, reps)
    t_methods = time.perf_counter() - t0
    t0 = time.perf_counter()
    with _NoGC():
        table1 = run_table1(t1_scenes, reps, queries, loop, np.random.default_rng(args.seed + 7))
    t_table1 = time.perf_counter() - t0
    table1.update(n_scenes=len(t1_scenes), n_obstacles=args.table1_obstacles)
    table1["n_ssvs"] = _stats([len(s.ssvs) for s in t1_scenes])
    table1["n_invalid_polygons"] = _stats([len(s.invalid) for s in t1_scenes])

    c, f = table1["comp_A_s"], table1["find_closest_point"]
    report = {
        "config": {"scenes": n_scenes, "obstacles": list(args.obstacles), "seed": args.seed,
                   "reps": reps, "test": args.test, "table1_obstacles": args.table1_obstacles,
                   "closest_point_queries_per_scene": queries, "closest_point_loop": loop,
                   "gc_disabled_while_timing": True},
        "machine": machine_info(),
        "git": git_state,
        "scenes": {
            "n": n_scenes, "rejected_draws": rejected,
            "n_obstacles": _stats([s.n_obstacles for s in scenes]),
            "n_ssvs": _stats([len(s.ssvs) for s in scenes]),
            "n_invalid_polygons": _stats([len(s.invalid) for s in scenes]),
            "kinds": {k: int(sum(s.kinds.count(k) for s in scenes)) for k in KINDS},
            "d_ref_m": _stats([p["d_ref_m"] for p in per_scene]),
            "valid_area_m2": _stats([p["valid_area_m2"] for p in per_scene]),
        },
        **res,
        "table1": table1,
        "acceptance": {
            "comp_A_s_avg": c["avg_us"] <= TARGET_US["comp_A_s"][0],
            "comp_A_s_max": c["max_us"] <= TARGET_US["comp_A_s"][1],
            "find_closest_point_avg": f["avg_us"] <= TARGET_US["find_closest_point"][0],
            "find_closest_point_max": f["max_us"] <= TARGET_US["find_closest_point"][1],
            "safe_regions_error_within_1mm": (
                res["methods"]["safe_regions"]["distance_excess_m"]["max"]
                <= SAFE_REGIONS_ERROR_BOUND_M),
            # sampling: its proven bound in every scene; within one spacing wherever the
            # valid area near the exact point is one spacing wide (not in slivers)
            "sampling_bound_holds": res["methods"]["sampling"]["n_bound_violations"] == 0,
            "sampling_error_within_grid_spacing_where_fat": (
                res["methods"]["sampling"]["share_within_grid_spacing_where_fat"] in (None, 1.0)),
        },
        "load_average_at_start": load,
        "wall_time_s": {"generate": t_gen, "warm_up": t_warm, "methods": t_methods,
                        "table1": t_table1},
    }
    print(format_table(report), flush=True)
    if args.plots:
        paths = write_plots(args.plots, scenes, per_scene, n=3 if args.test else 6)
        report["plots"] = [str(p) for p in paths]
        print(f"plots: {', '.join(str(p) for p in paths)}")
    if args.report:
        args.report.parent.mkdir(parents=True, exist_ok=True)
        args.report.write_text(json.dumps(report, indent=2))
        print(f"report: {args.report}")
    return report


if __name__ == "__main__":
    main()
