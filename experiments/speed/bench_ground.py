"""Benchmark of lola.geometry.ground.invalid_area (paper 6.1): time per call.

Usage: python experiments/speed/bench_ground.py [--report FILE] [--test]
Prints the best-of-repeats CPU time per call [us] for a scene with 4 obstacle SSVs (a low
sphere, a low capsule, a tall triangle, one far away), given as SSV objects and as
PackedSSVs, without and with building the ConvexPolygon views; and for an environment
model E with two boxes (12 triangle SSVs each, flagged convex: one polygon per box) next to
the same SSVs as a plain list (the paper's per-SSV polygons); writes a JSON summary.
"""

from __future__ import annotations

import argparse
import json
import time
import timeit


from lola.geometry import ground
from lola.geometry.ssv import LineSSV, PointSSV, TriangleSSV, pack_ssvs
from lola.world.environment import EnvironmentModel, box_obstacle


def scene():
    return [
        PointSSV([0.30, 0.30, 0.05], 0.05),
        LineSSV([0.00, 0.25, 0.05], [0.10, 0.35, 0.10], 0.03),
        TriangleSSV([0.20, 0.10, 0.0], [0.25, 0.15, 0.30], [0.30, 0.10, 0.0], 0.02),
        PointSSV([2.0, 2.0, 0.0], 0.05),
    ]


def best_us(fn, number: int, repeat: int) -> float:
    """Best-of-repeats CPU time per call [us] (process time: on a shared, loaded machine
    the wall time also counts the time other processes hold the core)."""
    t = timeit.repeat(fn, number=number, repeat=repeat, timer=time.process_time)
    return min(t) / number * 1e6


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--report", help="write a JSON summary here")
    ap.add_argument("--test", action="store_true", help="short run")
    args = ap.parse_args()
    number, repeat = (50, 3) if args.test else (2000, 7)
    ssvs = scene()
    packed = pack_ssvs(ssvs)
    args_ = ([0.0, 0.0], 0.0, "left", 0.1)
    ground.invalid_area(*args_, ssvs)  # compile / load the numba cache
    res = {
        "invalid_area_4_ssv_objects_us": best_us(
            lambda: ground.invalid_area(*args_, ssvs), number, repeat),
        "invalid_area_4_packed_ssvs_us": best_us(
            lambda: ground.invalid_area(*args_, packed), number, repeat),
        "invalid_area_no_obstacles_us": best_us(
            lambda: ground.invalid_area(*args_, ()), number, repeat),
        "invalid_area_4_ssvs_plus_polygon_views_us": best_us(
            lambda: ground.invalid_area(*args_, ssvs).all, max(number // 4, 1), repeat),
        "invalid_area_4_ssvs_plus_packed_us": best_us(
            lambda: ground.invalid_area(*args_, ssvs).packed(), max(number // 4, 1), repeat),
    }
    env = EnvironmentModel([box_obstacle(0, [0.25, 0.3, 0.1], [0.1, 0.15, 0.2], 0.4),
                            box_obstacle(1, [0.05, 0.35, 0.05], [0.08, 0.08, 0.1], -0.2)])
    box_ssvs = list(env.all_ssvs())
    ground.invalid_area(*args_, env)
    res["invalid_area_2_boxes_from_E_us"] = best_us(
        lambda: ground.invalid_area(*args_, env), number, repeat)
    res["invalid_area_2_boxes_per_ssv_us"] = best_us(
        lambda: ground.invalid_area(*args_, box_ssvs), number, repeat)
    ia = ground.invalid_area(*args_, ssvs)
    res["kept_obstacles"] = list(ia.obstacle_indices)
    res["n_invalid_polygons"] = len(ia.all_vertices)
    res["n_obstacle_polygons_2_boxes_from_E"] = len(ground.invalid_area(*args_, env).enlarged)
    res["n_obstacle_polygons_2_boxes_per_ssv"] = len(
        ground.invalid_area(*args_, box_ssvs).enlarged)
    for k, v in res.items():
        print(f"{k}: {v:.1f}" if isinstance(v, float) else f"{k}: {v}")
    if args.report:
        with open(args.report, "w") as f:
            json.dump(res, f, indent=2)


if __name__ == "__main__":
    main()
