"""The recoverable push envelope: the largest impulse of a 0.1 s push that the robot
survives, found by bisection, per adaptation mode and push direction.

    python experiments/push_envelope.py --report envelope.json
    python experiments/push_envelope.py --modes off projected --directions 0 --iterations 4
    python experiments/push_envelope.py --modes projected --directions 90 \
        --scenario-text '{robust: {adaptation: {delta_L_y_limits_m: [-0.15, 0.15]}}}'

Each evaluation is a full push-recovery simulation (walking in place, push at
``--push-time``, simulated to the end of the scenario, or ``--after`` seconds after the
push); "recovered" means no fall. Runs in parallel on ``--jobs`` processes.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from lola.experiment import write_json  # noqa: E402


def survives(mode: str, impulse: float, direction: float, args) -> bool:
    with tempfile.TemporaryDirectory() as tmp:
        report = Path(tmp) / "r.json"
        cmd = [sys.executable, str(REPO / "experiments" / "push_recovery.py"), "--no-meshcat",
               "--adaptation", mode, "--impulse", f"{impulse}", "--push-direction",
               f"{direction}", "--push-time", f"{args.push_time}", "--report", str(report)]
        if args.after is not None:
            cmd += ["--duration", f"{args.push_time + args.after}"]
        if not args.obstacle:
            cmd.append("--no-obstacle")
        if args.scenario_text:
            cmd += ["--scenario-text", args.scenario_text]
        subprocess.run(cmd, check=True, capture_output=True, timeout=3600)
        return not json.loads(report.read_text())["fell"]


def bisect(mode: str, direction: float, args) -> dict:
    lo, hi = args.low, args.high
    trials = []
    for _ in range(args.iterations):
        mid = 0.5 * (lo + hi)
        ok = survives(mode, mid, direction, args)
        trials.append({"impulse_Ns": mid, "recovered": ok})
        lo, hi = (mid, hi) if ok else (lo, mid)
    return {"mode": mode, "direction_deg": direction, "recovered_Ns": lo, "failed_Ns": hi,
            "trials": trials}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--modes", nargs="+", default=["off", "projected", "exact"])
    p.add_argument("--directions", nargs="+", type=float, default=[0.0, 180.0, 90.0],
                   help="push directions (deg): forward, backward, sideways")
    p.add_argument("--low", type=float, default=0.0, help="impulse known to be recovered")
    p.add_argument("--high", type=float, default=60.0, help="impulse known to fail")
    p.add_argument("--iterations", type=int, default=5)
    p.add_argument("--push-time", type=float, default=5.0)
    p.add_argument("--after", type=float, default=None, metavar="S",
                   help="simulate only this long after the push (default: the whole "
                   "scenario; falls 3.5 s after the push were seen)")
    p.add_argument("--obstacle", action=argparse.BooleanOptionalAction, default=False,
                   help="keep the scenario's obstacles (default: without them)")
    p.add_argument("--scenario-text", default="",
                   help="YAML applied on top of the scenario (as in push_recovery.py)")
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--report", type=Path)
    args = p.parse_args(argv)
    if args.scenario_text:
        # fail here, not in every simulation
        from lola.diagram import load_scenario
        load_scenario(REPO / "diagrams" / "push_recovery.yaml", text=args.scenario_text)
    cases = [(m, d) for d in args.directions for m in args.modes]
    with ThreadPoolExecutor(max_workers=args.jobs) as pool:
        results = list(pool.map(lambda c: bisect(c[0], c[1], args), cases))
    print(f"{'mode':<14} {'direction':>9} {'recovered [N s]':>16} {'fails at [N s]':>15}")
    for r in results:
        print(f"{r['mode']:<14} {r['direction_deg']:>9.0f} {r['recovered_Ns']:>16.1f} "
              f"{r['failed_Ns']:>15.1f}")
    if args.report:
        write_json(args.report, {"results": results, "push_duration_s": 0.1,
                                 "iterations": args.iterations, "obstacle": args.obstacle,
                                 "after_push_s": args.after,
                                 "scenario_text": args.scenario_text})
    return 0


if __name__ == "__main__":
    sys.exit(main())
