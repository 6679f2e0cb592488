"""Experiment 2 of the paper (7.3, Fig. 22/23): LOLA walks to a goal among obstacles and is
pushed on the way.

    python experiments/walk_among_obstacles.py
    python experiments/walk_among_obstacles.py --no-meshcat --report r.json --plots out/
    python experiments/walk_among_obstacles.py --random-field 3   # a seeded random field

The default scenario (diagrams/walk_among_obstacles.yaml): a goal 5 m ahead; a 0.12 m bar
across the way to step over, a 0.10 m platform to step onto and off, boxes of several heights
and a cylinder; three pushes (``push`` and ``pushes``) in different directions and gait
phases. The A*-thread plans six steps ahead at every step from the measured footholds, the
parameter optimization checks each step with the whole robot, the safe regions and the
trajectory adaptation recover from the pushes, and the swing leg avoids the obstacles at
1 kHz. The report: the walking report, the goal walk's part (reached_goal, collisions,
footholds, planner, parameter_optimization; docs/report.md) and ``pushes`` (each with
``recovered``). ``--plots`` writes Fig. 22 (goal_walk_xy.png: the A*-thread's sequences as
outlines, the footholds walked on filled, the obstacles, the global path) and a filmstrip
(filmstrip.png, in the manner of Fig. 23: the run rendered at eight moments) beside the
walking plots; Meshcat shows the obstacles and the robot. ``--random-field SEED`` replaces the
scenario's obstacles by a seeded random field of ``--field-obstacles`` boxes (its pushes
kept). Exit status 0 when the run ends, 2 for a scenario that cannot be run (an unreachable
goal among them), 130 when interrupted.
"""

from __future__ import annotations

import argparse
import logging
from pathlib import Path

from lola.diagram import build_walk_diagram
from lola.experiment import (
    add_common_arguments, add_random_field_arguments, apply_random_field, clean_exits,
    exit_status, linger, meshcat_for, print_walking_summary, simulate, walking_plots,
    walking_run_report, write_outputs)
from lola.planning.goal_walk import expected_walk_time_s
from lola.scenario import load_scenario

REPO = Path(__file__).resolve().parent.parent


@clean_exits
def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    add_common_arguments(parser, REPO / "diagrams" / "walk_among_obstacles.yaml")
    add_random_field_arguments(parser)
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    scenario = load_scenario(args.scenario, text=args.scenario_text)
    apply_random_field(args, scenario)
    if scenario.walk.pattern != "goal":
        parser.error("the scenario must be a goal walk (walk.pattern: goal)")
    meshcat = meshcat_for(args)
    walk = build_walk_diagram(scenario, meshcat=meshcat)
    duration = args.duration or scenario.simulation_time_s or expected_walk_time_s(
        walk.controller.step_planner, scenario.walk.start_delay_s)
    if args.test:
        duration = min(duration, 3.0)
    sim = simulate(walk, duration, record=meshcat is not None)
    report = walking_run_report(walk, sim)
    print_walking_summary(report)
    write_outputs(args, walk, report, walking_plots)
    linger(args, walk)
    return exit_status(report)


if __name__ == "__main__":
    raise SystemExit(main())
