"""Benchmark of the A* step planner (paper 4.3) and the OMPL global path in random fields.

Usage: python experiments/step_planner_bench.py [--obstacles 0,5,10,20] [--seeds N]
           [--horizon 6] [--weights 1,3] [--budget-s 0.5] [--dijkstra N] [--report FILE]
           [--thread] [--test]

For each obstacle count and seed (``lola.world.obstacle_fields.random_obstacle_field``,
start (0, 0), goal (5, 0)): the OMPL path once, then a receding-horizon walk as the
A*-thread plans it: a plan of ``--horizon`` steps from where the feet stand, the first
step taken, again, until the plan reaches the goal. Prints and writes per obstacle count
and heuristic weight: the time per replan (avg / p99 / max, ms), the nodes expanded, how
often the budget ran out, the fields whose goal was reached, OMPL's solve time, and the
optimality gap (the A*'s cost minus a uniform-cost search's on the same lattice, for the
first ``--dijkstra`` replans of each field; 0 for an admissible heuristic, weight 1).
"""

from __future__ import annotations

import argparse
from pathlib import Path
import time

import numpy as np

from lola.experiment import write_json
from lola.machine import machine_info
from lola.planning.goal_walk import (
    THREAD_LONG_STEP_COST_PER_M, THREAD_MARGIN_M, THREAD_STEP_LENGTHS_M)
from lola.planning.global_path import GlobalPathConfig, plan_global_path
from lola.planning.step_planner import StepPlannerConfig, dijkstra_footsteps, plan_footsteps
from lola.planning.types import Footstep
from lola.world.environment import environment_from_scenery
from lola.world.obstacle_fields import random_obstacle_field

START = (Footstep("right", 0.0, -0.09), Footstep("left", 0.0, 0.09))
GOAL = (5.0, 0.0, 0.0)


def walk_field(env, path, config: StepPlannerConfig, max_replans: int, n_dijkstra: int,
               dijkstra_config: StepPlannerConfig) -> dict:
    """Replan from where the feet stand after each first step until the goal is reached."""
    feet = START
    times, nodes, gaps, dijkstra_s = [], [], [], []
    exhausted = 0
    reached = False
    reason = ""
    for r in range(max_replans):
        plan = plan_footsteps(env, feet, GOAL, config, global_path=path)
        times.append(plan.planning_time_s)
        nodes.append(plan.expanded_nodes)
        exhausted += plan.budget_exhausted
        if r < n_dijkstra:
            ref = dijkstra_footsteps(env, feet, GOAL, dijkstra_config, global_path=path)
            dijkstra_s.append(ref.planning_time_s)
            if not ref.budget_exhausted:
                gaps.append(plan.cost - ref.cost)
        if not plan.steps:
            reason = plan.reason or "no step"
            break
        if plan.reached_goal:
            reached = True
            break
        feet = (plan.steps[0], feet[0])
    else:
        reason = f"not at the goal after {max_replans} replans"
    return {"times_s": times, "nodes": nodes, "exhausted": exhausted, "reached": reached,
            "reason": reason, "gaps": gaps, "dijkstra_s": dijkstra_s}


def summarize(runs: list[dict], ompl_s: list[float]) -> dict:
    t = np.array([x for r in runs for x in r["times_s"]]) * 1e3
    n = np.array([x for r in runs for x in r["nodes"]])
    gaps = [g for r in runs for g in r["gaps"]]
    return {
        "replans": int(t.size),
        "time_ms": {"avg": float(t.mean()), "p99": float(np.percentile(t, 99)),
                    "max": float(t.max())} if t.size else None,
        "expanded_nodes": {"avg": float(n.mean()), "max": int(n.max())} if n.size else None,
        "budget_exhausted": int(sum(r["exhausted"] for r in runs)),
        "fields": len(runs), "reached_goal": int(sum(r["reached"] for r in runs)),
        "not_reached": [r["reason"] for r in runs if not r["reached"]],
        "optimality_gap": {"compared": len(gaps), "max": float(max(gaps)) if gaps else None,
                           "min": float(min(gaps)) if gaps else None},
        "dijkstra_time_s_max": max((x for r in runs for x in r["dijkstra_s"]), default=None),
        "ompl_solve_ms": {"avg": float(np.mean(ompl_s) * 1e3),
                          "max": float(np.max(ompl_s) * 1e3)} if ompl_s else None,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--obstacles", default="0,5,10,20", help="obstacle counts")
    ap.add_argument("--seeds", type=int, default=5, help="fields per obstacle count")
    ap.add_argument("--horizon", type=int, default=6, help="steps planned ahead (n_step)")
    ap.add_argument("--weights", default="1,3", help="heuristic weights (1: exact)")
    ap.add_argument("--budget-s", type=float, default=0.5, help="time budget per replan [s]")
    ap.add_argument("--max-replans", type=int, default=40)
    ap.add_argument("--dijkstra", type=int, default=1,
                    help="replans per field compared with the uniform-cost search")
    ap.add_argument("--dijkstra-budget", type=int, default=200_000,
                    help="expansions at most of one uniform-cost search")
    ap.add_argument("--report", type=Path, help="write a JSON summary here")
    ap.add_argument("--thread", action="store_true",
                    help="the A*-thread's lattice and margin (lola.planning.goal_walk: 0.30 m "
                         "steps, 0.36 m ones at a cost, R_A* clearance 0.15 m to what is too "
                         "high to step over) instead of the planner's defaults")
    ap.add_argument("--test", action="store_true", help="short run: 1 field of 0 and 5, horizon 2")
    args = ap.parse_args()
    counts = [0, 5] if args.test else [int(v) for v in args.obstacles.split(",")]
    seeds = 1 if args.test else args.seeds
    horizon = 2 if args.test else args.horizon
    max_replans = 3 if args.test else args.max_replans
    weights = [float(v) for v in args.weights.split(",")]
    if horizon < 1 or seeds < 1 or not all(w >= 1.0 for w in weights) or args.budget_s <= 0:
        ap.error("--horizon and --seeds must be >= 1, --weights >= 1, --budget-s > 0")
    report = {"machine": machine_info(), "horizon_steps": horizon, "budget_s": args.budget_s,
              "thread_lattice": args.thread,
              "goal": GOAL, "results": {}}
    plan_footsteps(environment_from_scenery(), START, (1.0, 0.0, 0.0))  # compile the kernels
    for n in counts:
        fields = []
        for seed in range(seeds):
            env = environment_from_scenery(random_obstacle_field(seed, n))
            t0 = time.perf_counter()
            path = plan_global_path(env, np.zeros(2), np.array(GOAL[:2]),
                                    GlobalPathConfig(seed=seed + 1))
            fields.append((env, path, time.perf_counter() - t0))
        ompl_s = [p.solve_time_s for _, p, _ in fields]
        for w in weights:
            lattice = (dict(step_lengths_m=THREAD_STEP_LENGTHS_M, tall_margin_m=THREAD_MARGIN_M,
                            cost_long_step_per_m=THREAD_LONG_STEP_COST_PER_M)
                       if args.thread else {})
            cfg = StepPlannerConfig(horizon_steps=horizon, time_budget_s=args.budget_s,
                                    heuristic_weight=w, **lattice)
            ref_cfg = StepPlannerConfig(horizon_steps=horizon, time_budget_s=None,
                                        max_expanded_nodes=args.dijkstra_budget, **lattice)
            # the first plan of a config builds its tables (lola.planning.step_planner_bound)
            plan_footsteps(environment_from_scenery(), START, (1.0, 0.0, 0.0), cfg)
            runs = []
            for env, path, _ in fields:
                if not path.solved:
                    runs.append({"times_s": [], "nodes": [], "exhausted": 0, "reached": False,
                                 "reason": f"global path: {path.reason}", "gaps": [],
                                 "dijkstra_s": []})
                    continue
                runs.append(walk_field(env, path, cfg, max_replans, args.dijkstra, ref_cfg))
            s = summarize(runs, ompl_s)
            report["results"][f"{n} obstacles, weight {w:g}"] = s
            tm = s["time_ms"] or {"avg": float("nan"), "p99": float("nan"), "max": float("nan")}
            gap = s["optimality_gap"]
            print(f"{n:2d} obstacles, weight {w:g}: {s['replans']} replans, "
                  f"{tm['avg']:.1f} / {tm['p99']:.1f} / {tm['max']:.1f} ms (avg / p99 / max), "
                  f"nodes avg {s['expanded_nodes']['avg'] if s['expanded_nodes'] else 0:.0f}, "
                  f"budget out {s['budget_exhausted']}, goal {s['reached_goal']}/{s['fields']}, "
                  f"gap max {gap['max']} over {gap['compared']}, OMPL "
                  f"{s['ompl_solve_ms']['avg']:.1f} / {s['ompl_solve_ms']['max']:.1f} ms",
                  flush=True)
    if args.report:
        write_json(args.report, report)


if __name__ == "__main__":
    main()
