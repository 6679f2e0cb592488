"""Where one tick (1 ms) of the simulation goes: the main thread's callbacks, the plant's
step between them, and local control's worker.

Usage: python experiments/speed/tick_profile.py [--scenario FILE] [--scenario-text YAML]
                                          [--start S] [--seconds S] [--report FILE] [--test]

Runs the scenario headless to ``--start``, then records the start and end of every timed
callback (``lola.systems.timing``) for ``--seconds`` and prints, per tick (from one IMU
sample to the next), the median and mean of: the tick; each main-thread callback; what
is left between them (the plant's step and Drake's framework); the worker's cycle. Also
how many cycles local control computed again on the main thread (its inputs changed
after the worker started), and the plant's step alone: after every 0.1 s of the run,
``--plant-steps`` steps of the plant computed from a copy of the context (the same state
and commands, nothing else running), so that the tick can be read against the host's
speed at that moment. Writes the numbers as JSON. The host's speed drifts within minutes
(docs/performance.md): compare two variants in one run, not across runs.
"""

from __future__ import annotations

import argparse
import threading
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]

from lola.diagram import build_walk_diagram
from lola.scenario import load_scenario
from lola.experiment import collector_paused, clean_exits, start_simulator, write_json
from lola.machine import machine_info
from lola.systems.timing import TIMING, median_mean, tick_anatomy

CHUNK_S = 0.1


def plant_step_alone_us(walk, root_context, steps: int) -> list[float]:
    """Wall time [us] of each of ``steps`` plant steps from a copy of ``root_context``: the
    plant's step (contact solve included) at that state and joint command, with no other
    system and no simulator around it. The simulation's own context is not touched."""
    plant = walk.plant
    copy = root_context.Clone()
    pc = plant.GetMyMutableContextFromRoot(copy)
    x = plant.GetPositionsAndVelocities(pc).copy()
    next_state = plant.CreateDefaultContext()  # holds the State the step is written into
    out = []
    for _ in range(steps):
        plant.SetPositionsAndVelocities(pc, x)  # the same state; the caches computed again
        t0 = time.perf_counter()
        plant.CalcForcedUnrestrictedUpdate(pc, next_state.get_mutable_state())
        out.append((time.perf_counter() - t0) * 1e6)
    return out


@clean_exits
def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenario", type=Path, default=REPO / "diagrams" / "walk.yaml")
    ap.add_argument("--scenario-text", default="", help="YAML applied on top of the scenario")
    ap.add_argument("--start", type=float, default=1.0, help="simulated time before recording")
    ap.add_argument("--seconds", type=float, default=3.0, help="simulated time recorded")
    ap.add_argument("--report", type=Path, help="write the numbers as JSON here")
    ap.add_argument("--plant-steps", type=int, default=50,
                    help="plant steps timed alone after every 0.1 s (0: none)")
    ap.add_argument("--test", action="store_true", help="a short run (0.3 s, then 0.2 s)")
    args = ap.parse_args()
    start, seconds = (0.3, 0.2) if args.test else (args.start, args.seconds)
    if not (start >= 0.0 and seconds > 0.0):
        ap.error("--start must be >= 0 and --seconds > 0")
    if args.plant_steps < 0:
        ap.error("--plant-steps must be >= 0")
    scenario = load_scenario(args.scenario, text=args.scenario_text)
    walk = build_walk_diagram(scenario)
    simulator = start_simulator(walk)
    simulator.AdvanceTo(start)
    end = start + seconds
    wall, alone, paused = 0.0, [], []
    with collector_paused():
        TIMING.start_timeline()
        t = start
        while t < end - 1e-9:
            t = min(end, t + CHUNK_S)
            t0 = time.perf_counter()
            simulator.AdvanceTo(t)
            t1 = time.perf_counter()
            wall += t1 - t0
            if args.plant_steps:
                alone += plant_step_alone_us(walk, simulator.get_context(), args.plant_steps)
                paused.append((t1, time.perf_counter()))
        calls = TIMING.stop_timeline()
    out = {"machine": machine_info(), "scenario": str(args.scenario),
           "scenario_text": args.scenario_text, "start_s": start, "seconds": seconds,
           "real_time_factor": seconds / wall,
           "plant_step_alone_us": {**median_mean(alone), "steps": len(alone)} if alone else {},
           **tick_anatomy(calls, threading.main_thread().ident, exclude=paused)}
    t = out["tick_us"]
    # the project's overhead: the median tick beyond the plant's own step (issue's keys)
    out["tick_median_us"] = t["median"]
    out["plant_alone_median_us"] = out["plant_step_alone_us"].get("median")
    out["overhead_us"] = (None if out["plant_alone_median_us"] is None
                          else t["median"] - out["plant_alone_median_us"])
    print(f"{out['ticks']} ticks: median {t['median']:.0f} us, mean {t['mean']:.0f} us "
          f"(real-time factor {out['real_time_factor']:.2f})")
    if alone:
        a = out["plant_step_alone_us"]
        print(f"  the plant's step alone, {a['steps']} steps from copies of the context: "
              f"median {a['median']:.0f} us, mean {a['mean']:.0f} us; overhead (median "
              f"tick minus it) {out['overhead_us']:.0f} us")
    b = out["between_callbacks_us"]
    print(f"  {'between callbacks (plant step, framework)':45s} {b['median']:7.0f} "
          f"{b['mean']:7.0f}")
    for name, s in out["main_thread_us_per_tick"].items():
        print(f"  {name:45s} {s['median']:7.0f} {s['mean']:7.0f}")
    w = out["worker_cycle_us"]
    if w:
        print(f"  worker: local control's cycle {w['median']:.0f} / {w['mean']:.0f} us; "
              f"{out['cycles_recomputed_on_main_thread']} cycles computed again on the "
              f"main thread")
    if args.report:
        write_json(args.report, out)


if __name__ == "__main__":
    main()
