"""LOLA walks on flat ground under its own hierarchical controller (paper 3.1, 3.2).

    python experiments/walk.py --steps 20 --step-length 0.30
    python experiments/walk.py --no-meshcat --steps 20 --step-length 0.30 --report r.json
    python experiments/walk.py --pattern in_place --duration 20
    python experiments/walk.py --turn 90          # turn in place by 90 degrees
    python experiments/walk.py --side 6           # 6 side steps
    python experiments/walk.py --scenario diagrams/walk_to_goal.yaml   # to a goal (4.3)
    python experiments/walk.py --random-field 3   # to (5, 0) through a random box field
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
    add_common_arguments, add_random_field_arguments, apply_random_field, clean_exits,
    exit_status, linger, meshcat_for, print_walking_summary, simulate, walking_plots,
    walking_run_report, write_outputs)
from lola.planning.goal_walk import expected_walk_time_s

REPO = Path(__file__).resolve().parent.parent


@clean_exits
def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    add_common_arguments(parser, REPO / "diagrams" / "walk.yaml")
    parser.add_argument("--pattern", choices=["in_place", "straight", "turn", "side"])
    parser.add_argument("--steps", type=int, help="number of steps")
    parser.add_argument("--step-length", type=float, help="step length (m), straight walking")
    parser.add_argument("--turn", type=float, metavar="DEG", help="turn by DEG degrees")
    parser.add_argument("--side", type=int, metavar="N", help="N side steps")
    parser.add_argument("--side-step", type=float, default=None, help="side step width (m)")
    parser.add_argument("--no-contact-force-control", action="store_true",
                        help="switch the stabilizer off (pure position control)")
    parser.add_argument("--no-collision-avoidance", action="store_true",
                        help="switch the self-collision avoidance off (w_collision = 0: the "
                             "IK's nullspace term and the swing foot's offset)")
    parser.add_argument("--push-impulse", type=float, help="push at the upper body (N s)")
    parser.add_argument("--push-time", type=float, help="push start time (s)")
    parser.add_argument("--push-direction", type=float, help="push direction (deg, 0 = +x)")
    add_random_field_arguments(parser)
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")

    scenario = load_scenario(args.scenario, text=args.scenario_text)
    w = scenario.walk
    if args.pattern:
        w.pattern = args.pattern
    if args.turn is not None:
        w.pattern, w.turn_deg = "turn", args.turn
    if args.side is not None:
        w.pattern, w.steps = "side", args.side
    if args.side_step is not None:
        w.side_step_m = args.side_step
    if args.step_length is not None:
        w.pattern, w.step_length_m = "straight", args.step_length
    if args.steps is not None:
        w.steps = args.steps
    if args.no_contact_force_control:
        scenario.local_control.contact_force_control.enabled = False
    if args.no_collision_avoidance:
        scenario.local_control.ik.w_collision = 0.0
    if args.push_impulse is not None:
        scenario.push.impulse_Ns = args.push_impulse
    if args.push_time is not None:
        scenario.push.time_s = args.push_time
    if args.push_direction is not None:
        scenario.push.direction_deg = args.push_direction
    apply_random_field(args, scenario)
    if args.test:
        w.steps = min(w.steps, 4)
    meshcat = meshcat_for(args)
    walk = build_walk_diagram(scenario, meshcat=meshcat)
    planner = walk.controller.step_planner
    duration = args.duration or scenario.simulation_time_s or (
        expected_walk_time_s(planner, w.start_delay_s) if planner is not None
        else walk.ideal_motion.motion.t_end_s + 1.0)
    if args.test:
        duration = min(duration, 5.0)
    sim = simulate(walk, duration, record=meshcat is not None)
    report = walking_run_report(walk, sim)
    print_walking_summary(report)
    write_outputs(args, walk, report, walking_plots)
    linger(args, walk)
    return exit_status(report)


if __name__ == "__main__":
    sys.exit(main())
