"""Goal walks through seeded random box fields: how often LOLA reaches the goal.

Usage: python experiments/random_fields.py [--seeds 0-19] [--obstacles 10] [--workers 2]
           [--scheduler ADDRESS] [--results FILE] [--scenario-text YAML] [--test]

Each seed runs ``experiments/walk.py --random-field SEED --no-meshcat`` in its own process
(start (0, 0), goal (5, 0), ``--obstacles`` boxes of lola.world.obstacle_fields between
them; ``--scenario-text`` on top, e.g. ``'{perception: {source: vision}}'``) and records
from its report: reached_goal, the reason when not, goal error,
collisions (every robot body against every box, Drake's queries on the true state), fall,
smallest clearance and the planner's replans. A field without a global path is recorded as
such (``walk.py`` exits with status 2 and says why) and not counted. The walks run on Dask
(:mod:`lola.evaluation.campaign`: a LocalCluster of ``--workers`` processes, or the
cluster at ``--scheduler``); each one's line is appended to the results file (JSON lines)
when it ends, the file is read first and only the seeds missing from it are run, so a
campaign resumes where it stopped, even after a ``kill -9``. Prints the summary and writes
it beside the results (``FILE.summary.json``).
"""

from __future__ import annotations

import argparse
import functools
import json
from pathlib import Path
import subprocess
import sys
import tempfile
import time

from lola.evaluation.campaign import CampaignError, read_results, run_campaign
from lola.experiment import write_json
from lola.machine import machine_info

REPO = Path(__file__).resolve().parent.parent


def seed_list(text: str) -> list[int]:
    """"0-19" or "1,4,7" to a list of seeds."""
    out: list[int] = []
    for part in text.split(","):
        a, _, b = part.partition("-")
        out += list(range(int(a), int(b) + 1)) if b else [int(a)]
    return out


def run_seed(seed: int, obstacles: int, test: bool, scenario_text: str = "") -> dict:
    """One goal walk through field ``seed``; its outcome (see the module docstring)."""
    with tempfile.TemporaryDirectory() as tmp:
        report = Path(tmp) / "report.json"
        cmd = [sys.executable, str(REPO / "experiments" / "walk.py"), "--no-meshcat",
               "--random-field", str(seed), "--field-obstacles", str(obstacles),
               "--report", str(report)] + (["--test"] if test else []) + (
                   ["--scenario-text", scenario_text] if scenario_text else [])
        t0 = time.perf_counter()
        proc = subprocess.run(cmd, capture_output=True, text=True)
        wall_s = time.perf_counter() - t0
        if not report.exists():
            error = (proc.stderr.strip().splitlines() or ["no report"])[-1]
            return {"seed": seed, "has_path": "no global path" not in error,
                    "error": error, "wall_s": wall_s}
        r = json.loads(report.read_text())
    return {"seed": seed, "has_path": True, "reached_goal": r["reached_goal"],
            "reason": r["reason"], "goal_error_m": r["goal_error_m"], "fell": r["fell"],
            "collisions": [{k: c[k] for k in ("body", "t_s", "obstacle_name", "overlap_m")}
                           for c in r["collisions"]],
            "min_obstacle_clearance_m": r["min_obstacle_clearance_m"],
            "min_obstacle_clearance_body": r["min_obstacle_clearance_body"],
            "replans": r["planner"]["replans"],
            "budget_exhausted": r["planner"]["budget_exhausted"],
            "duration_s": r["duration_s"], "wall_s": wall_s}


def summary(runs: list[dict]) -> dict:
    with_path = [r for r in runs if r.get("has_path") and "error" not in r]
    reached = [r for r in with_path if r["reached_goal"]]
    return {"seeds": len(runs),
            "without_path": sum(r.get("has_path") is False for r in runs),
            "errors": [r for r in runs if r.get("has_path", True) and "error" in r],
            "with_path": len(with_path), "reached": len(reached),
            "with_collision": sum(bool(r["collisions"]) for r in with_path),
            "fell": sum(r["fell"] for r in with_path),
            "failures": [{"seed": r["seed"], "reason": r["reason"]}
                         for r in with_path if not r["reached_goal"]]}


def state_of(r: dict) -> str:
    """One run's outcome in words."""
    if "error" in r:
        return ("no global path" if r.get("has_path") is False else f"error: {r['error']}")
    return "reached" if r["reached_goal"] else f"missed: {r['reason']}"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", default="0-19", help="seeds, e.g. 0-19 or 1,4,7")
    ap.add_argument("--obstacles", type=int, default=10, help="boxes per field")
    ap.add_argument("--workers", "--jobs", dest="workers", type=int, default=2,
                    help="walks run at once (the LocalCluster's worker processes)")
    ap.add_argument("--scheduler", default=None,
                    help="a Dask scheduler's address (tcp://host:8786) instead of a "
                         "LocalCluster")
    ap.add_argument("--results", type=Path, default=Path("random_fields.jsonl"),
                    help="results file, JSON lines (read first: a campaign resumes)")
    ap.add_argument("--scenario-text", default="",
                    help="YAML applied on top of each walk's scenario (the campaign's "
                         "identity with --obstacles and --test: a file resumes only the "
                         "same campaign)")
    ap.add_argument("--test", action="store_true",
                    help="two seeds, each walk at walk.py's --test length")
    args = ap.parse_args()
    seeds = [0, 1] if args.test else seed_list(args.seeds)
    if args.workers < 1 or args.obstacles < 0:
        ap.error("--workers must be >= 1 and --obstacles >= 0")
    campaign = {"obstacles": args.obstacles, "test": args.test,
                "scenario_text": args.scenario_text}
    tasks = {f"seed-{s}": s for s in seeds}
    count = [0]

    def show(r: dict) -> None:
        count[0] += 1
        print(f"[{count[0]}/{len(seeds)}] seed {r.get('seed', r['run_id'])}: {state_of(r)} "
              f"({r.get('wall_s', 0.0):.0f} s)", flush=True)

    run = functools.partial(run_seed, obstacles=args.obstacles, test=args.test,
                            scenario_text=args.scenario_text)
    try:
        known = read_results(args.results, campaign)
        count[0] = sum(rid in known for rid in tasks)
        print(f"{len(seeds)} seeds, {count[0]} in {args.results}, "
              f"{len(seeds) - count[0]} to run", flush=True)
        runs = run_campaign(tasks, run, args.results, campaign=campaign,
                            scheduler=args.scheduler, workers=args.workers,
                            progress=False, on_result=show)
    except CampaignError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    s = summary([runs[t] for t in tasks])
    write_json(args.results.with_name(args.results.name + ".summary.json"),
               {"machine": machine_info(), **campaign, "summary": s})
    print(f"fields with a path: {s['with_path']} of {s['seeds']}; reached the goal: "
          f"{s['reached']}; with a collision: {s['with_collision']}; fell: {s['fell']}")
    for f in s["failures"]:
        print(f"  seed {f['seed']}: {f['reason']}")
    for e in s["errors"]:
        print(f"  {e.get('seed', e['run_id'])}: {e['error']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
