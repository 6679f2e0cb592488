"""Benchmark of ideal motion planning (lola.planning.ideal_motion, paper 3.2).

Usage: python experiments/speed/bench_ideal_motion.py [--report FILE] [--test]
Prints the planning time of a straight 20-step pattern (first call, which may include
numba compilation or cache loading, and best of repeats), the time per
``IdealMotion.sample`` call (1 kHz in local control), and the tracking error of the
three-mass model ZMP against the CoP reference; writes a JSON summary.
"""

from __future__ import annotations

import argparse
import json
import time
import timeit

import numpy as np


from lola.planning.ideal_motion import plan_ideal_motion
from lola.planning.step_source import walk_straight


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--report", help="write a JSON summary here")
    ap.add_argument("--test", action="store_true", help="short run")
    args = ap.parse_args()
    n_steps = 6 if args.test else 20
    repeat, n_samples = (2, 200) if args.test else (7, 20000)
    params = walk_straight(n_steps, 0.3)
    t = time.perf_counter()
    motion = plan_ideal_motion(params)
    first_ms = (time.perf_counter() - t) * 1e3
    plan_ms = min(timeit.repeat(lambda: plan_ideal_motion(params), number=1,
                                repeat=repeat)) * 1e3
    ts = np.random.default_rng(0).uniform(0.0, motion.t_end_s, n_samples)
    t = time.perf_counter()
    for ti in ts:
        motion.sample(ti)
    sample_us = (time.perf_counter() - t) / n_samples * 1e6
    err_mm = float(np.max(np.abs(motion.zmp_W[:, :2] - motion.cop_ref_W[:, :2]))) * 1e3
    report = {
        "n_steps": n_steps,
        "duration_s": motion.t_end_s - motion.t0_s,
        "grid_points": len(motion.times_s),
        "plan_first_call_ms": first_ms,
        "plan_best_ms": plan_ms,
        "sample_us": sample_us,
        "max_zmp_minus_cop_ref_mm": err_mm,
    }
    for k, v in report.items():
        print(f"{k}: {v:.4g}" if isinstance(v, float) else f"{k}: {v}")
    if args.report:
        with open(args.report, "w") as f:
            json.dump(report, f, indent=2)


if __name__ == "__main__":
    main()
