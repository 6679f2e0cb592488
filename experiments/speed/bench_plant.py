"""Benchmark of the simulation plant alone (paper 3.1's model in Drake): time per step.

Usage: python experiments/speed/bench_plant.py [--approximations sap,lagged] [--seconds S]
                                         [--report FILE] [--test]
LOLA stands on the floor under constant commands (its PD joints hold the standing
configuration; ``lola.robot.sole_identification.build_standing_sim``), 1 ms discrete steps
with each SAP-family approximation in turn. Prints the wall and CPU time per step [us]
after 0.5 s of settling, and the contact points in contact, and writes a JSON summary.
The walk's real-time factor (``experiments/walk.py --report``) adds the controllers'
Python and Drake's framework to this.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path


from lola.scenario import SAP_FAMILY
from lola.machine import machine_info
from lola.experiment import write_json
from lola.robot.sole_identification import build_standing_sim


def step_time_us(approximation: str, seconds: float) -> dict:
    """Wall and CPU time per 1 ms plant step of a standing LOLA [us]."""
    sim = build_standing_sim(time_step_s=1e-3, approximation=approximation)
    sim.simulator.AdvanceTo(0.5)
    t0, c0 = time.perf_counter(), time.process_time()
    sim.simulator.AdvanceTo(0.5 + seconds)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    steps = round(seconds / 1e-3)
    pctx = sim.plant.GetMyContextFromRoot(sim.simulator.get_context())
    contacts = sim.plant.get_contact_results_output_port().Eval(pctx)
    return {"wall_us_per_step": wall / steps * 1e6, "cpu_us_per_step": cpu / steps * 1e6,
            "steps": steps, "point_contacts": contacts.num_point_pair_contacts(),
            "hydroelastic_contacts": contacts.num_hydroelastic_contacts()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--approximations", default="sap,lagged",
                    help="comma-separated discrete contact approximations (SAP family)")
    ap.add_argument("--seconds", type=float, default=2.0, help="timed standing time [s]")
    ap.add_argument("--report", type=Path, help="write a JSON summary here")
    ap.add_argument("--test", action="store_true", help="short run (0.1 s)")
    args = ap.parse_args()
    seconds = 0.1 if args.test else args.seconds
    if not seconds > 0.0:
        ap.error("--seconds must be positive")
    approximations = [a.strip() for a in args.approximations.split(",") if a.strip()]
    bad = [a for a in approximations if a not in SAP_FAMILY]
    if bad or not approximations:
        ap.error(f"--approximations must be from {SAP_FAMILY} (the PD actuators need SAP), "
                 f"got {args.approximations!r}")
    report = {"machine": machine_info(), "seconds": seconds, "plant": {}}
    for approximation in approximations:
        r = step_time_us(approximation, seconds)
        report["plant"][approximation] = r
        print(f"{approximation:8s} wall {r['wall_us_per_step']:7.1f} us/step, CPU "
              f"{r['cpu_us_per_step']:7.1f} us/step, {r['point_contacts']} point contacts")
    if args.report:
        write_json(args.report, report)


if __name__ == "__main__":
    main()
