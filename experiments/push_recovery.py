"""Push recovery among obstacles: paper 7.2 and experiment 1 of 7.3 (Fig. 14-21).

LOLA walks in place with a box close in front of its left foot; at t = 5 s a push in the
walking direction hits its upper body. The trajectory adaptation modifies the next
footholds within the safe regions: the box limits the first modified step, the next step
makes the large modification.

    python experiments/push_recovery.py                        # Meshcat view (localhost)
    python experiments/push_recovery.py --no-meshcat --report r.json --plots out/
    python experiments/push_recovery.py --adaptation unconstrained   # steps into the box
    python experiments/push_recovery.py --adaptation off              # falls
    python experiments/push_recovery.py --no-obstacle --impulse 45 --push-direction 90
"""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent

from lola.diagram import build_walk_diagram
from lola.scenario import load_scenario
from lola.experiment import (
    add_common_arguments, clean_exits, exit_status, linger, meshcat_for, simulate,
    write_outputs)
from lola.evaluation.push_recovery import push_recovery_report
from lola.stabilization.constrained import MODES

REPO = Path(__file__).resolve().parent.parent


def parse_args(argv=None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    add_common_arguments(parser, REPO / "diagrams" / "push_recovery.yaml")
    parser.add_argument("--adaptation", choices=MODES, help="footstep adaptation mode "
                        "(default: the scenario's, projected)")
    parser.add_argument("--compare-with", choices=MODES, action="append",
                        help="also run this mode at every adaptation on the same inputs and "
                        "report the difference (repeatable; e.g. projected in a penalty run)")
    parser.add_argument("--impulse", type=float, help="push impulse (N s)")
    parser.add_argument("--push-time", type=float, help="push start (s)")
    parser.add_argument("--push-duration", type=float, help="push duration (s)")
    parser.add_argument("--push-direction", type=float, help="push direction (deg, 0 = +x)")
    parser.add_argument("--no-obstacle", action="store_true", help="remove the obstacles")
    parser.add_argument("--imu-noise", type=float, metavar="RAD",
                        help="IMU orientation noise std (rad); rate noise 10x per s")
    return parser.parse_args(argv)


def scenario_from_args(args):
    scenario = load_scenario(args.scenario, text=args.scenario_text)
    if args.adaptation:
        scenario.robust.adaptation.mode = args.adaptation
    if args.compare_with:
        scenario.robust.adaptation.compare_with = list(args.compare_with)
    if args.impulse is not None:
        scenario.push.impulse_Ns = args.impulse
    if args.push_time is not None:
        scenario.push.time_s = args.push_time
    if args.push_duration is not None:
        scenario.push.duration_s = args.push_duration
    if args.push_direction is not None:
        scenario.push.direction_deg = args.push_direction
    if args.no_obstacle:
        scenario.obstacles = []
    if args.imu_noise is not None:
        scenario.imu.orientation_noise_std_rad = args.imu_noise
        scenario.imu.rate_noise_std_rad_per_s = 10.0 * args.imu_noise
    return scenario


def run(args) -> dict:
    scenario = scenario_from_args(args)
    meshcat = meshcat_for(args)
    walk = build_walk_diagram(scenario, meshcat=meshcat)
    if meshcat is not None:
        from lola.visualization.push_overlay import add_static_scene
        add_static_scene(meshcat, walk)
    duration = args.duration or scenario.simulation_time_s or (
        walk.ideal_motion.motion.t_end_s + 0.5)
    if args.test:
        duration = min(duration, scenario.push.time_s + 2.5)
    sim = simulate(walk, duration, record=meshcat is not None)
    report = push_recovery_report(walk, sim)
    print(f"adaptation: {report['adaptation']}  fell: {report['fell']}  "
          f"collisions: {len(report['collisions'])}  "
          f"min clearance: {report['min_obstacle_clearance_m']}  "
          f"max inclination error: {report['max_inclination_error_rad']:.4f} rad  "
          f"real-time factor: {report['real_time_factor']:.2f}")
    from lola.visualization.push_plots import plot_push_recovery
    write_outputs(args, walk, report, plot_push_recovery)
    linger(args, walk)
    return report


@clean_exits
def main(argv=None) -> int:
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    report = run(parse_args(argv))
    return exit_status(report)


if __name__ == "__main__":
    sys.exit(main())
