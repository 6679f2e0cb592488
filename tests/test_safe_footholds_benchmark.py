"""The safe-foothold benchmark (experiments/safe_footholds.py) in its --test size: report
keys, method errors against the exact reference, the reference against brute force."""

from __future__ import annotations

import importlib.util
import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from lola.geometry.foothold_reference import (
    fine_grid_closest,
    halfplane_arrays,
    reference_closest,
)

REPO = Path(__file__).resolve().parent.parent


def _load():
    spec = importlib.util.spec_from_file_location(
        "safe_footholds_bench", REPO / "experiments" / "safe_footholds.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # dataclasses look their module up there
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def bench():
    return _load()


@pytest.fixture(scope="module")
def run(bench, tmp_path_factory):
    out = tmp_path_factory.mktemp("bench")
    report = bench.main(["--test", "--seed", "3", "--report", str(out / "r.json"),
                         "--plots", str(out / "plots")])
    return report, out


def test_report_keys_and_json(run):
    report, out = run
    on_disk = json.loads((out / "r.json").read_text())
    for key in ("config", "machine", "scenes", "methods", "iris", "coverage",
                "reference_check", "table1", "acceptance", "invalid_polygons"):
        assert key in on_disk, key
    for m in ("safe_regions", "geometric", "sampling"):
        r = on_disk["methods"][m]
        for k in ("avg", "p99", "max"):
            assert r["time_us"][k] > 0.0
        assert r["time_us"]["n"] == on_disk["config"]["scenes"] * on_disk["config"]["reps"]
        assert r["distance_excess_m"]["n"] + r["n_none_answers"] == on_disk["config"]["scenes"]
        # sampling may miss a valid area thinner than its grid (then None), the others not
        if m != "sampling":
            assert r["n_none_answers"] == 0
    t1 = on_disk["table1"]
    for row in ("comp_A_s", "find_closest_point"):
        assert t1[row]["avg_us"] > 0.0 and t1[row]["max_us"] >= 0.0
        assert {"paper_avg_us", "paper_max_us", "target_avg_us", "target_max_us"} <= set(t1[row])
    assert t1["comp_A_s"]["paper_avg_us"] == 600 and t1["find_closest_point"]["paper_max_us"] == 250
    assert t1["n_obstacles"] == 4
    iris = on_disk["iris"]
    assert iris["n_failed"] + iris["coverage_of_valid_area"]["n"] == on_disk["config"]["scenes"]
    assert len(report["plots"]) >= 1 and all(Path(p).stat().st_size > 10_000
                                             for p in report["plots"])


def test_errors_within_bounds(run):
    report, _ = run
    m = report["methods"]
    # no method answers a point inside the invalid area
    for name in m:
        assert m[name]["n_invalid_answers"] == 0, name
    # exact methods: the answer is as close as the exact reference (1 mm bound of the issue)
    assert m["safe_regions"]["distance_excess_m"]["max"] <= 1e-3
    assert m["safe_regions"]["distance_excess_m"]["min"] >= -1e-9
    assert m["geometric"]["distance_excess_m"]["max"] <= 1e-6
    # sampling: without refinement it finds the closest valid point of its grid (brute
    # force over the grid), the refinement never moves farther, neither is closer than the
    # exact reference; its proven bound (no disk of radius h/sqrt2 in the valid area with
    # centre c such that |x - q| > |x - c| + h/sqrt2) holds in every scene, and wherever
    # the valid area near the exact point holds a disk of diameter h the error is within h
    smp = m["sampling"]
    h = smp["grid_spacing_m"]
    assert smp["n_differs_from_brute_force_grid"] == 0
    assert smp["n_refined_farther_than_plain_grid"] == 0
    assert smp["distance_excess_m"]["min"] >= -1e-9
    assert smp["distance_excess_m"]["p50"] <= h
    assert smp["n_bound_violations"] == 0 and smp["plain_grid"]["n_bound_violations"] == 0
    assert smp["n_fat_scenes"] >= 1
    assert smp["share_within_grid_spacing_where_fat"] == 1.0
    assert report["acceptance"]["sampling_bound_holds"]
    assert report["acceptance"]["sampling_error_within_grid_spacing_where_fat"]
    rc = report["reference_check"]
    assert rc["n_grid_closer_than_reference"] == 0
    assert rc["n_sampling_closer_than_reference"] == 0
    # brute force at 0.5 mm finds a valid point near the reference (a few grid spacings
    # at most: at a narrow valid corner the nearest grid point can be farther)
    assert rc["grid_minus_reference_m"]["p50"] <= math.sqrt(2.0) * rc["fine_grid_m"]
    assert rc["grid_minus_reference_m"]["max"] <= 5.0 * rc["fine_grid_m"]


def test_coverage_is_sane(run):
    report, _ = run
    cov = report["coverage"]
    assert cov["safe_regions"]["min"] >= 0.99
    assert cov["n_scenes_regions_with_invalid_points"] == 0
    for key in ("safe_regions_first_region", "iris_single_region"):
        assert 0.0 < cov[key]["avg"] <= 1.0 + 1e-12
    assert report["iris"]["n_scenes_with_invalid_points"] == 0


def test_reference_matches_brute_force_on_a_tiling_seam(bench):
    """The kinematic pieces share edges; a point on the shared edge is not valid."""
    search = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    left = np.array([[0.0, 0.0], [0.5, 0.0], [0.5, 1.0], [0.0, 1.0]])
    right_lo = np.array([[0.5, 0.0], [1.0, 0.0], [1.0, 0.6], [0.5, 0.6]])
    x = np.array([0.52, 0.5])  # inside right_lo, next to the seam with left
    q = reference_closest(x, search, [left, right_lo])
    np.testing.assert_allclose(q, [0.52, 0.6], atol=1e-12)  # not the seam point (0.5, 0.5)
    A, b, n = halfplane_arrays([left, right_lo])
    sA, sb, _ = halfplane_arrays([search])
    gx, gy, g2 = fine_grid_closest(x[0], x[1], 0.2, 1e-3, sA[0], sb[0], A, b, n)
    assert 0.1 - 1e-9 <= math.sqrt(g2) <= 0.1 + 1.5e-3
    # a point strictly outside everything is its own answer
    np.testing.assert_allclose(reference_closest(np.array([0.7, 0.8]), search,
                                                       [left, right_lo]), [0.7, 0.8])


def test_obstacle_range_flag(bench):
    import argparse

    assert bench.obstacle_range("1-8") == (1, 8)
    assert bench.obstacle_range("4") == (4, 4)
    for bad in ("0-3", "5-2", "1-9", "x"):
        with pytest.raises(argparse.ArgumentTypeError):
            bench.obstacle_range(bad)
