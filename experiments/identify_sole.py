"""Identify the simulated sole's vertical stiffness k_c and damping d_c per foot.

Writes ``lola/robot/sole_contact.json`` (read by
``lola.robot.model.sole_contact_parameters``) and prints it; also measures the
real-time factor of LOLA standing (plant alone, 1 ms) for the contact
approximations given.

    python experiments/identify_sole.py [--approximation sap] [--report FILE] [--test]
"""

from __future__ import annotations

import argparse
import datetime
import json
from pathlib import Path


from lola.robot.sole_identification import (
    identify_sole_contact, standing_real_time_factor)

SOLE_JSON = Path(__file__).resolve().parents[1] / "lola" / "robot" / "sole_contact.json"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--approximation", default="sap",
                        help="discrete contact approximation used for the identification")
    parser.add_argument("--time-step", type=float, default=1e-3, help="plant time step [s]")
    parser.add_argument("--rtf-approximations", default="sap,lagged",
                        help="comma-separated approximations to time (empty: skip)")
    parser.add_argument("--rtf-seconds", type=float, default=5.0, help="standing time to time")
    parser.add_argument("--output", type=Path, default=SOLE_JSON,
                        help="where to write the identified parameters")
    parser.add_argument("--report", type=Path, help="JSON report of everything measured")
    parser.add_argument("--test", action="store_true",
                        help="short run; does not overwrite the committed parameters")
    args = parser.parse_args(argv)

    result = identify_sole_contact(time_step_s=args.time_step, approximation=args.approximation,
                                   settle_s=0.5 if args.test else 1.5)
    result["date"] = datetime.date.today().isoformat()
    if not args.test:
        args.output.write_text(json.dumps(result, indent=2) + "\n")
        print(f"wrote {args.output}")
    print(json.dumps(result, indent=2))
    timings = []
    for approx in filter(None, args.rtf_approximations.split(",")):
        r = standing_real_time_factor(0.5 if args.test else args.rtf_seconds, args.time_step,
                                      approx.strip())
        timings.append(r)
        print(f"standing {r['duration_s']:g} s, {approx}: real-time factor "
              f"{r['real_time_factor']:.2f} (CPU time: {r['cpu_real_time_factor']:.2f}), "
              f"base drift {r['base_drift_m'] * 1e3:.2f} mm, "
              f"max joint error {r['max_joint_error_rad'] * 1e3:.2f} mrad")
    if args.report:
        args.report.write_text(json.dumps({"sole_contact": result, "standing": timings},
                                          indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
