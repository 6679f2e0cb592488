"""Paper Table 1 measured over a push-recovery run: Comp. A_s (safe regions from E, once
per step), Find closest point (in the safe regions), Adapt (one trajectory adaptation),
avg and max in µs, with at most 4 obstacles.

    python experiments/timing.py --report timing.json [--adaptation projected] [--test]

CPU time (time.thread_time) is reported beside wall time: on a loaded machine, or a
virtual one whose host takes its CPUs for a while (``steal`` in /proc/stat), the wall
time includes waiting for a core; the script counts the Adapt calls that waited and
reports the host's steal time over the run. The simulation runs with Python's garbage collector
paused (``lola.experiment.simulate``), so no collection lands inside a timed call.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

from lola.diagram import build_walk_diagram
from lola.experiment import clean_exits, simulate, write_json
from lola.machine import machine_info
from lola.geometry.safe_regions import closest_point_in_regions

REPO = Path(__file__).resolve().parent.parent

PAPER_US = {"Comp. A_s": (600.0, 2000.0), "Find closest point": (4.0, 250.0),
            "Adapt": (1000.0, 2500.0)}
TARGET_US = {"Comp. A_s": (150.0, 600.0), "Find closest point": (2.0, 20.0),
             "Adapt": (500.0, 1200.0)}


def _stats(values) -> dict:
    a = np.asarray(values, dtype=float)
    return {"avg": float(a.mean()), "max": float(a.max()), "p99": float(np.percentile(a, 99)),
            "count": int(a.size)} if a.size else {"avg": None, "max": None, "count": 0}


def closest_point_times(regions_by_step, n_queries: int = 2000, seed: int = 0):
    """Per-call wall time (µs) of closest_point_in_regions on every step's regions, for
    random query points around the ideal foothold (the numba kernel, warmed up)."""
    rng = np.random.default_rng(seed)
    single = []
    for sr in regions_by_step:
        packed = sr.packed
        if packed is None:
            continue
        pts = sr.x_id + rng.uniform(-0.3, 0.3, size=(n_queries, 2))
        closest_point_in_regions(packed, pts[0])
        for p in pts:
            t0 = time.perf_counter_ns()
            closest_point_in_regions(packed, p)
            single.append((time.perf_counter_ns() - t0) / 1e3)
    return single


@clean_exits
def main(argv=None) -> int:
    import push_recovery as P  # the script beside this one (its directory is on the path)

    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--report", type=Path, help="write the table as JSON")
    parser.add_argument("--adaptation", default="projected")
    parser.add_argument("--test", action="store_true", help="a short run")
    parser.add_argument("--scenario", type=Path, default=REPO / "diagrams" / "push_recovery.yaml")
    args = parser.parse_args(argv)
    pargs = P.parse_args(["--no-meshcat", "--scenario", str(args.scenario),
                          "--adaptation", args.adaptation] + (["--test"] if args.test else []))
    scenario = P.scenario_from_args(pargs)
    if len(scenario.obstacles) > 4:
        raise ValueError("Table 1 is for at most 4 obstacles")
    machine = machine_info()
    print(f"{machine['cpu']}, {machine['cpus_available']} CPUs, load average "
          f"{(machine['load_average'] or [math.nan])[0]:.2f}, Python loop of 3 M additions "
          f"{machine['python_loop_3M_additions_s']:.2f} s (timings scale with it)")
    walk = build_walk_diagram(scenario)
    duration = scenario.push.time_s + (2.0 if args.test else 4.0)
    sim = simulate(walk, duration)
    wall_s, steal_s = sim["wall_s"], sim["host_steal_s"]
    regions = list(walk.safe_regions_history().values())
    records = walk.adaptation_records()
    wall_us, cpu_us = list(records.wall_times_us), list(records.cpu_times_us)
    rows = {
        "Comp. A_s": {"wall": _stats([r.compute_time_us for r in regions[1:]]),
                      "cpu": _stats([r.compute_cpu_time_us for r in regions[1:]])},
        "Find closest point": {"wall": _stats(closest_point_times(regions))},
        "Adapt": {"wall": _stats(wall_us[5:]), "cpu": _stats(cpu_us[5:])},
    }
    print(f"{'method':<20} {'avg [us]':>10} {'p99 [us]':>10} {'max [us]':>10} {'cpu avg':>9} "
          f"{'cpu max':>9} {'paper avg/max':>15} {'target avg/max':>15}")
    for name, row in rows.items():
        w, c = row["wall"], row.get("cpu", {})
        fmt = lambda v: "-" if v is None else f"{v:.1f}"  # noqa: E731
        print(f"{name:<20} {fmt(w['avg']):>10} {fmt(w.get('p99')):>10} {fmt(w['max']):>10} "
              f"{fmt(c.get('avg')):>9} "
              f"{fmt(c.get('max')):>9} {PAPER_US[name][0]:>7.0f}/{PAPER_US[name][1]:<7.0f}"
              f" {TARGET_US[name][0]:>7.0f}/{TARGET_US[name][1]:<7.0f}")
    # a call whose wall time exceeds its CPU time waited for a core (the host or another
    # process had it): that part of its time is not the algorithm's
    gap = np.asarray(wall_us[5:]) - np.asarray(cpu_us[5:])
    waited = {"calls": int(gap.size), "calls_waiting_over_100us": int(np.sum(gap > 100.0)),
              "max_wait_us": float(gap.max()) if gap.size else None,
              "host_steal_during_run_s": steal_s, "run_wall_s": wall_s}
    print(f"Adapt calls that waited for a core over 100 us: "
          f"{waited['calls_waiting_over_100us']} of {waited['calls']} (largest wait "
          f"{waited['max_wait_us'] or 0:.0f} us); CPU time the host took during the "
          f"{wall_s:.1f} s run: " + ("unknown" if steal_s is None else f"{steal_s:.2f} s"))
    out = {"rows": rows, "paper_us": PAPER_US, "target_us": TARGET_US,
           "obstacles": len(scenario.obstacles), "adaptation": args.adaptation,
           "simulated_s": duration, "adapt_waits": waited, "machine": machine}
    if args.report:
        write_json(args.report, out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
