"""The recoverable push envelope: the largest impulse of a 0.1 s push that the robot
survives, found by bisection, per adaptation mode and push direction.

    python experiments/push_envelope.py --report envelope.json
    python experiments/push_envelope.py --modes off projected --directions 0 --iterations 4
    python experiments/push_envelope.py --modes projected --directions 90 \
        --scenario-text '{robust: {adaptation: {delta_L_y_limits_m: [-0.15, 0.15]}}}'

Each evaluation is a full push-recovery simulation (walking in place, push at
``--push-time``, simulated to the end of the scenario, or ``--after`` seconds after the
push); "recovered" means no fall. The cells (a bisection each, or each scanned impulse)
run on Dask (:mod:`lola.evaluation.campaign`: a LocalCluster of ``--workers`` processes, or
the cluster at ``--scheduler``), each appended to ``--results`` (JSON lines) as it ends: a
campaign started again with the same file runs only what is missing.
``--push-times`` repeats the whole envelope for several push times (gait phases).
``--impulses`` evaluates a list of impulses instead of bisecting: recovery is not always
monotonic in the impulse (a harder push can land the first step at a better moment), so
the scan reports the envelope (largest impulse up to which every scanned one was
recovered), the first that fell, and the largest recovered.

Beside each result the table prints a bound from the linear inverted pendulum (LIPM,
:func:`lipm_step_gain`): how much a step-length-only adaptation can at most widen the
envelope of ``off`` at that push time, given the ankle strategy's reach implied by the
``off`` result and the touch-down times of the plan. A push that ends just before a
touch-down leaves no time for a step to help (the default push at 5 s comes as step 4
lands, so the first step that can be modified lands 0.8 s later).
"""

from __future__ import annotations

import argparse
import functools
import json
import math
import subprocess
import sys
import tempfile
from pathlib import Path

from lola.evaluation.campaign import run_campaign
from lola.experiment import clean_exits, positive_seconds, write_json
from lola.stabilization.constrained import MODES
from lola.planning.three_mass import GRAVITY_M_PER_S2

REPO = Path(__file__).resolve().parent.parent


def lipm_step_gain(push_time_s: float, touchdowns_s, delta_L_max_m: float,
                   ankle_reach_m: float, com_height_m: float,
                   reaction_s: float = 0.1, push_duration_s: float = 0.1) -> float:
    """Upper bound of (recoverable impulse with step adaptation) / (without), LIPM.

    The push (``push_duration_s`` long) is taken as an impulse at its middle, t_p, that moves the capture
    point by ``xi_0 = dv / omega`` (omega = sqrt(g / z_c)). Without adaptation only the
    ankle holds it: recoverable while ``xi_0 <= ankle_reach_m`` (the CoP's reach ahead of
    the CoM's rest position). Each later touch-down t_k can move the support's front edge
    on by at most ``delta_L_max_m``; between touch-downs ``xi - front`` grows as
    ``exp(omega t)``. The pendulum is then capturable while
    ``xi_0 <= ankle_reach_m + delta_L_max_m * sum_k exp(-omega (t_k - t_p))``, over the
    touch-downs at least ``reaction_s`` after the push's end (a foot about to land can no
    longer be moved); the ratio of the two bounds is returned. An ideal bound: no
    swing-foot dynamics, no impact, no observer delay.
    """
    omega = math.sqrt(GRAVITY_M_PER_S2 / com_height_m)
    t_p = push_time_s + 0.5 * push_duration_s
    t_first = push_time_s + push_duration_s + reaction_s
    gain = sum(math.exp(-omega * (t - t_p)) for t in touchdowns_s if t >= t_first - 1e-9)
    return 1.0 + delta_L_max_m / ankle_reach_m * gain


def plan_facts(args) -> dict:
    """Touch-down times, CoM height, the larger ΔL_x limit (forward or backward), the
    push's duration and the robot's mass, of the scenario as the simulations run it."""
    from lola.planning.step_source import walking_parameters
    from lola.scenario import load_scenario
    from lola.planning.ideal_motion import plan_ideal_motion
    from lola.planning.three_mass import total_mass_kg
    scenario = load_scenario(REPO / "diagrams" / "push_recovery.yaml", text=args.scenario_text)
    motion = plan_ideal_motion(walking_parameters(scenario.walk))
    return {"touchdowns_s": [float(t) for t in motion.step_end_times_s],
            "com_height_m": scenario.walk.com_height_m,
            "delta_L_x_max_m": float(max(abs(v) for v in
                                         scenario.robust.adaptation.delta_L_x_limits_m)),
            "push_duration_s": scenario.push.duration_s,
            "mass_kg": total_mass_kg()}


def survives(mode: str, impulse: float, direction: float, push_time: float, args) -> bool:
    with tempfile.TemporaryDirectory() as tmp:
        report = Path(tmp) / "r.json"
        cmd = [sys.executable, str(REPO / "experiments" / "push_recovery.py"), "--no-meshcat",
               "--adaptation", mode, "--impulse", f"{impulse}", "--push-direction",
               f"{direction}", "--push-time", f"{push_time}", "--report", str(report)]
        if args.after is not None:
            cmd += ["--duration", f"{push_time + args.after}"]
        if not args.obstacle:
            cmd.append("--no-obstacle")
        if args.scenario_text:
            cmd += ["--scenario-text", args.scenario_text]
        subprocess.run(cmd, check=True, capture_output=True, timeout=3600)
        return not json.loads(report.read_text())["fell"]


def bisect(mode: str, direction: float, push_time: float, args) -> dict:
    lo, hi = args.low, args.high
    trials = []
    for _ in range(args.iterations):
        mid = 0.5 * (lo + hi)
        ok = survives(mode, mid, direction, push_time, args)
        trials.append({"impulse_Ns": mid, "recovered": ok})
        lo, hi = (mid, hi) if ok else (lo, mid)
    return {"mode": mode, "direction_deg": direction, "push_time_s": push_time,
            "recovered_Ns": lo, "failed_Ns": hi, "trials": trials}


def _survives_task(task, args) -> dict:
    mode, direction, push_time, impulse = task
    return {"recovered": survives(mode, impulse, direction, push_time, args)}


def _bisect_task(task, args) -> dict:
    return bisect(*task, args)


def run_cells(cases, args) -> list[dict]:
    """Every case (mode, direction, push time) bisected, or scanned at every impulse of
    ``args.impulses``, as one campaign (see the module docstring)."""
    campaign = {"low": args.low, "high": args.high, "iterations": args.iterations,
                "impulses": sorted(args.impulses or []), "after_s": args.after,
                "obstacle": args.obstacle, "scenario_text": args.scenario_text}
    if args.impulses:
        tasks = {f"{m}/{d:g}deg/{t:g}s/{i:g}Ns": (m, d, t, i)
                 for m, d, t in cases for i in sorted(args.impulses)}
        run = functools.partial(_survives_task, args=args)
    else:
        tasks = {f"{m}/{d:g}deg/{t:g}s": (m, d, t) for m, d, t in cases}
        run = functools.partial(_bisect_task, args=args)
    with tempfile.TemporaryDirectory() as tmp:
        path = args.results or Path(tmp) / "cells.jsonl"
        runs = run_campaign(tasks, run, path, campaign=campaign, scheduler=args.scheduler,
                            workers=args.workers)
    bad = [rid for rid, r in runs.items() if "error" in r]
    if bad:
        raise RuntimeError(f"{len(bad)} runs failed, first {bad[0]}: {runs[bad[0]]['error']}")
    if not args.impulses:
        return [{k: v for k, v in runs[f"{m}/{d:g}deg/{t:g}s"].items()
                 if k not in ("run_id", "campaign")} for m, d, t in cases]
    return [scan_result(mode, direction, push_time, [
        {"impulse_Ns": i,
         "recovered": runs[f"{mode}/{direction:g}deg/{push_time:g}s/{i:g}Ns"]["recovered"]}
        for i in sorted(args.impulses)]) for mode, direction, push_time in cases]


def scan_result(mode: str, direction: float, push_time: float, trials: list[dict]) -> dict:
    """A scanned case's result from its trials (``impulse_Ns``, ``recovered``, in impulse
    order): the envelope (the largest impulse below the first fall), the first fall and
    the largest recovered."""
    first_fail = next((t["impulse_Ns"] for t in trials if not t["recovered"]), math.inf)
    below = [t["impulse_Ns"] for t in trials if t["impulse_Ns"] < first_fail]
    recovered = [t["impulse_Ns"] for t in trials if t["recovered"]]
    return {"mode": mode, "direction_deg": direction, "push_time_s": push_time,
            "recovered_Ns": max(below, default=0.0), "failed_Ns": first_fail,
            "largest_recovered_Ns": max(recovered, default=None), "trials": trials}


def _middle(r: dict) -> float:
    """The envelope's estimate: between the last recovered and the first fallen impulse."""
    if math.isinf(r["failed_Ns"]):
        return r["recovered_Ns"]
    return 0.5 * (r["recovered_Ns"] + r["failed_Ns"])


def add_ratios(results: list[dict], facts: dict) -> None:
    """Set ``ratio_to_off`` (envelope midpoint over ``off``'s at the same direction and
    push time) and, for sagittal pushes of adapting modes, ``lipm_bound_ratio`` (with the
    ankle reach implied by ``off``'s midpoint, xi_0 = I / (m omega)) on each result."""
    off = {(r["direction_deg"], r["push_time_s"]): _middle(r)
           for r in results if r["mode"] == "off"}
    omega = math.sqrt(GRAVITY_M_PER_S2 / facts["com_height_m"])
    for r in results:
        ref = off.get((r["direction_deg"], r["push_time_s"]), 0.0)
        ratio = bound = None
        if ref > 0.0:
            ratio = _middle(r) / ref
            if r["mode"] != "off" and r["direction_deg"] % 180.0 == 0.0:
                bound = lipm_step_gain(r["push_time_s"], facts["touchdowns_s"],
                                       facts["delta_L_x_max_m"],
                                       ref / facts["mass_kg"] / omega, facts["com_height_m"],
                                       push_duration_s=facts["push_duration_s"])
        r["ratio_to_off"], r["lipm_bound_ratio"] = ratio, bound


def check_arguments(parser: argparse.ArgumentParser, args) -> None:
    """parser.error for values no run could use."""
    def finite(values):
        return all(math.isfinite(v) for v in values)

    if not (finite([args.low, args.high]) and 0.0 <= args.low < args.high):
        parser.error(f"need 0 <= --low < --high, got {args.low} and {args.high}")
    if args.iterations < 0:
        parser.error(f"--iterations must be >= 0, got {args.iterations}")
    if args.workers < 1:
        parser.error(f"--workers must be >= 1, got {args.workers}")
    if not finite(args.directions):
        parser.error(f"--directions must be finite, got {args.directions}")
    times = args.push_times or [args.push_time]
    if not (finite(times) and min(times) >= 0.0):
        parser.error(f"push times must be finite and >= 0, got {times}")
    if args.impulses and not (finite(args.impulses) and min(args.impulses) >= 0.0):
        parser.error(f"--impulses must be finite and >= 0 (the direction sets the sign), "
                     f"got {args.impulses}")


@clean_exits
def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--modes", nargs="+", default=["off", "projected", "exact"],
                   choices=MODES)
    p.add_argument("--directions", nargs="+", type=float, default=[0.0, 180.0, 90.0],
                   help="push directions (deg): forward, backward, sideways")
    p.add_argument("--low", type=float, default=0.0, help="impulse known to be recovered")
    p.add_argument("--high", type=float, default=60.0, help="impulse known to fail")
    p.add_argument("--iterations", type=int, default=5)
    p.add_argument("--push-time", type=float, default=5.0)
    p.add_argument("--push-times", nargs="+", type=float, metavar="S",
                   help="several push times (replaces --push-time)")
    p.add_argument("--impulses", nargs="+", type=float, metavar="NS",
                   help="scan these impulses instead of bisecting")
    p.add_argument("--after", type=positive_seconds, default=None, metavar="S",
                   help="simulate only this long after the push (default: the whole "
                   "scenario; falls 3.5 s after the push were seen)")
    p.add_argument("--obstacle", action=argparse.BooleanOptionalAction, default=False,
                   help="keep the scenario's obstacles (default: without them)")
    p.add_argument("--scenario-text", default="",
                   help="YAML applied on top of the scenario (as in push_recovery.py)")
    p.add_argument("--workers", "--jobs", dest="workers", type=int, default=2,
                   help="simulations run at once (the LocalCluster's worker processes)")
    p.add_argument("--scheduler", default=None,
                   help="a Dask scheduler's address (tcp://host:8786) instead of a "
                        "LocalCluster")
    p.add_argument("--results", type=Path, default=None,
                   help="results file, JSON lines, read first: a campaign resumes "
                        "(default: none kept)")
    p.add_argument("--report", type=Path)
    args = p.parse_args(argv)
    check_arguments(p, args)
    facts = plan_facts(args)  # loads the scenario: a bad --scenario-text fails here
    push_times = args.push_times or [args.push_time]
    cases = [(m, d, t) for t in push_times for d in args.directions for m in args.modes]
    results = run_cells(cases, args)
    add_ratios(results, facts)
    print(f"{'push [s]':>8} {'mode':<14} {'direction':>9} {'recovered [N s]':>16} "
          f"{'fails at [N s]':>15} {'x off':>6} {'LIPM bound':>10}")
    for r in results:
        ratio, bound = r["ratio_to_off"], r["lipm_bound_ratio"]
        print(f"{r['push_time_s']:>8.2f} {r['mode']:<14} {r['direction_deg']:>9.0f} "
              f"{r['recovered_Ns']:>16.1f} {r['failed_Ns']:>15.1f} "
              f"{'' if ratio is None else f'{ratio:.2f}':>6} "
              f"{'' if bound is None else f'{bound:.2f}':>10}"
              + ("" if r.get("largest_recovered_Ns") in (None, r["recovered_Ns"]) else
                 f"   (largest recovered: {r['largest_recovered_Ns']:.1f})"))
    if args.report:
        write_json(args.report, {"results": results,
                                 "push_duration_s": facts["push_duration_s"],
                                 "plan": facts,
                                 "iterations": args.iterations, "obstacle": args.obstacle,
                                 "after_push_s": args.after,
                                 "scenario_text": args.scenario_text})
    return 0


if __name__ == "__main__":
    sys.exit(main())
