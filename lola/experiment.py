"""Running a walking scenario: simulate, measure, write the report, replay and plots.

Shared by the experiment scripts (``experiments/walk.py``, ``experiments/push_recovery.py``).
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import gc
import json
import logging
import math
import sys
import time
from pathlib import Path

import numpy as np
from pydrake.geometry import Meshcat, MeshcatParams
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator

from lola.diagram import WalkDiagram
from lola.scenario import ScenarioError
from lola.machine import cpu_steal_s
from lola.systems.timing import TIMING

_log = logging.getLogger(__name__)


def add_common_arguments(parser: argparse.ArgumentParser, default_scenario: Path) -> None:
    """The flags every experiment takes (README, "Scenarios")."""
    parser.add_argument("--scenario", type=Path, default=default_scenario,
                        help="scenario YAML file (default: %(default)s)")
    parser.add_argument("--scenario-text", default="",
                        help="YAML applied on top of the scenario, e.g. '{walk: {steps: 4}}'")
    parser.add_argument("--no-meshcat", action="store_true", help="run headless")
    parser.add_argument("--report", type=Path, help="write a JSON report here")
    parser.add_argument("--html", type=Path,
                        help="save a self-contained Meshcat replay (also with --no-meshcat)")
    parser.add_argument("--plots", type=Path, help="write PNG plots into this folder")
    parser.add_argument("--test", action="store_true", help="a short run for tests")
    parser.add_argument("--duration", type=positive_seconds, help="simulated time (s)")
    parser.add_argument("--linger", type=float, default=None, metavar="S",
                        help="keep the Meshcat server (and its replay) up for S seconds after "
                             "the run (default: until Enter in a terminal, else 0)")


def add_random_field_arguments(parser: argparse.ArgumentParser) -> None:
    """``--random-field SEED`` and ``--field-obstacles N`` (see :func:`apply_random_field`)."""
    parser.add_argument("--random-field", type=int, metavar="SEED",
                        help="walk to the goal (5, 0) through the seeded random field of boxes "
                             "of lola.world.obstacle_fields (instead of the scenario's "
                             "obstacles)")
    parser.add_argument("--field-obstacles", type=int, default=10, metavar="N",
                        help="boxes in the random field (default 10)")


def apply_random_field(args, scenario) -> None:
    """With ``--random-field``, the scenario becomes a goal walk through that field."""
    if args.random_field is not None:
        from lola.world.obstacle_fields import use_random_field

        use_random_field(scenario, args.random_field, args.field_obstacles)


def positive_seconds(text: str) -> float:
    """argparse type: a positive, finite time in seconds."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not (math.isfinite(value) and value > 0.0):
        raise argparse.ArgumentTypeError(f"must be positive and finite, got {text}")
    return value


def clean_exits(main):
    """Decorator for an experiment's ``main``, exits without a traceback: a
    :class:`lola.scenario.ScenarioError` (a scenario that cannot be read or would break the
    run) prints ``error: ...`` and exits with status 2, as argparse does for a bad flag; a
    Ctrl-C that reaches it (outside :func:`simulate`, or the second one inside) prints
    ``aborted`` and exits with 130, as shells report an interrupted program."""

    @functools.wraps(main)
    def wrapper(*args, **kwargs):
        try:
            return main(*args, **kwargs)
        except ScenarioError as err:
            print(f"error: {err}", file=sys.stderr)
            raise SystemExit(2) from None
        except KeyboardInterrupt:
            print("\naborted", file=sys.stderr)
            raise SystemExit(130) from None

    return wrapper


def start_meshcat() -> Meshcat:
    """Drake's Meshcat server, on localhost only."""
    params = MeshcatParams()
    params.host = "localhost"
    meshcat = Meshcat(params)
    print(f"Meshcat: {meshcat.web_url()}", flush=True)
    return meshcat


def meshcat_for(args) -> Meshcat | None:
    """Meshcat for the live view, or only to record the ``--html`` replay when run with
    ``--no-meshcat`` (the run is then slower by the visualizer's publishing, and it does
    not linger afterwards); None when neither is asked for."""
    if args.no_meshcat and not args.html:
        return None
    return start_meshcat()


def start_simulator(walk: WalkDiagram) -> Simulator:
    """A Simulator of the diagram with the robot at its initial configuration, initialized
    (also kept as ``walk.simulator``)."""
    simulator = Simulator(walk.diagram)
    ApplySimulatorConfig(walk.scenario.simulator, simulator)
    walk.simulator = simulator
    context = simulator.get_mutable_context()
    walk.plant.SetPositions(walk.plant.GetMyMutableContextFromRoot(context), walk.station.lola,
                            walk.q0)
    simulator.Initialize()
    return simulator


@contextlib.contextmanager
def collector_paused():
    """Python's cyclic garbage collector off inside the block, after one full collection
    before it (restored after). The control loop then never stops for a collection at a
    point set by allocation counts: one took 2-3 ms inside whichever 1 kHz callback
    crossed the threshold (the adaptation's, in timing.py). The systems make almost no
    cyclic garbage (about 50 objects in a 9 s push run), so nothing piles up; reference
    counting frees the rest as before."""
    was_enabled = gc.isenabled()
    gc.collect()
    gc.disable()
    try:
        yield
    finally:
        if was_enabled:
            gc.enable()


#: Simulated time per ``AdvanceTo`` in :func:`simulate` (s): where a fall or a Ctrl-C
#: stops the run.
CHUNK_S = 0.25


@contextlib.contextmanager
def stop_requested_on_ctrl_c():
    """Inside the block the first Ctrl-C (SIGINT) only sets ``flag["stop"]`` (and says so
    on stderr), so that a loop can stop where its state is whole; a second one raises
    KeyboardInterrupt as usual. Yields the flag (never set off the main thread, where
    signal handlers cannot be installed)."""
    import signal
    import threading

    flag = {"stop": False}
    if threading.current_thread() is not threading.main_thread():
        yield flag
        return
    previous = signal.getsignal(signal.SIGINT)

    def on_sigint(signum, frame):
        flag["stop"] = True
        signal.signal(signal.SIGINT, previous)
        print(f"\ninterrupted: the run stops at the end of this {CHUNK_S:g} s chunk and "
              "writes what it has (Ctrl-C again to abort at once)", file=sys.stderr,
              flush=True)

    signal.signal(signal.SIGINT, on_sigint)
    try:
        yield flag
    finally:
        signal.signal(signal.SIGINT, previous)


#: A goal walk's simulation ends once the robot has stood this long after its plan's last
#: step [s] (:func:`goal_walk_done`).
GOAL_STAND_S = 2.0


def goal_walk_done(walk: WalkDiagram, context) -> bool:
    """Whether a goal walk is over at the root ``context``: its current plan's last step
    ended at least GOAL_STAND_S ago (the A*-thread plans no more: the robot stands at the
    goal, or where it stopped with the reason logged) and no goal change is still to come.
    False for a walk without a goal."""
    planner = walk.controller.step_planner
    if planner is None:
        return False
    t = context.get_time()
    if any(time_s > t for time_s, _ in planner.goal_changes[planner.changes_taken:]):
        return False
    ideal = walk.ideal_motion
    plan = ideal.plan(ideal.GetMyContextFromRoot(context))
    return t >= plan.motion.t_end_s + GOAL_STAND_S


def simulate(walk: WalkDiagram, duration_s: float, *, record: bool = False) -> dict:
    """Run the simulation for duration_s (stopping early after a fall, once a goal walk is
    over (:func:`goal_walk_done`), or at the end of the current :data:`CHUNK_S` after a
    Ctrl-C: :func:`stop_requested_on_ctrl_c`), with the
    garbage collector paused (:func:`collector_paused`). Returns the timing facts: wall
    time, simulated time, real-time factor, the CPU time the host took from this machine
    meanwhile (:func:`cpu_steal_s`; None where unknown), ``interrupted`` and
    ``ended_at_goal_walk_end`` (a goal walk over before ``duration_s``).

    The first plant step is timed apart (``first_step_wall_s``) and left out of the wall
    time, the real-time factor and :data:`TIMING`: in a fresh process its callbacks load
    their compiled kernels from numba's cache (84 ms in local control's first cycle, 38 ms
    in the IMU's first sample, in one measured walk), which is set-up, not the control
    loop."""
    TIMING.clear()
    simulator = start_simulator(walk)
    context = simulator.get_mutable_context()
    if record and walk.meshcat is not None:
        walk.meshcat.StartRecording(set_visualizations_while_recording=True)
    t = 0.0
    walk_over = False
    steal0 = cpu_steal_s()
    with collector_paused(), stop_requested_on_ctrl_c() as ctrl_c:
        t_first_s = min(duration_s, walk.plant.time_step())
        t_wall0 = time.perf_counter()
        simulator.AdvanceTo(t_first_s)
        first_step_wall_s = time.perf_counter() - t_wall0
        TIMING.clear()
        t_wall0 = time.perf_counter()
        while t < duration_s - 1e-9 and not ctrl_c["stop"]:
            t = min(duration_s, t + CHUNK_S)
            simulator.AdvanceTo(t)
            if walk.monitor.fell and t > walk.monitor.fall_time_s + 0.5:
                break
            if t < duration_s - 1e-9 and goal_walk_done(walk, context):
                walk_over = True
                break
        wall_s = time.perf_counter() - t_wall0
    steal1 = cpu_steal_s()
    if record and walk.meshcat is not None:
        walk.meshcat.StopRecording()
        walk.meshcat.PublishRecording()
    sim_s = context.get_time()
    timed_s = sim_s - t_first_s
    return {"wall_s": wall_s, "sim_s": sim_s, "interrupted": ctrl_c["stop"],
            "ended_at_goal_walk_end": walk_over,
            "first_step_wall_s": first_step_wall_s,
            "real_time_factor": timed_s / wall_s if wall_s > 0 and timed_s > 0 else math.inf,
            "host_steal_s": None if steal0 is None or steal1 is None else steal1 - steal0}


def write_json(path: Path, data: dict) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(_jsonable(data), indent=2))


def _jsonable(x):
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, (np.floating,)):
        return float(x)
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, (np.bool_,)):
        return bool(x)
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def save_html(meshcat: Meshcat, path: Path) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(meshcat.StaticHtml())
    print(f"replay written to {path}")


def write_outputs(args, walk: WalkDiagram, report: dict, plot=None) -> None:
    """The common outputs of an experiment: ``--report`` JSON, ``--html`` replay, and
    ``--plots`` through ``plot(walk, report, out_dir) -> [paths]``; first, for an
    interrupted run, a line saying how far it got."""
    if report.get("interrupted"):
        print(f"interrupted at t = {report['duration_s']:.2f} s: the report and plots cover "
              "the run to there")
    if args.report:
        write_json(args.report, report)
    if args.html and walk.meshcat is not None:
        save_html(walk.meshcat, args.html)
    if args.plots and plot is not None:
        for p in plot(walk, report, args.plots):
            print(f"plot: {p}")


def exit_status(report: dict) -> int:
    """An experiment's exit status: 130 (as shells report a program stopped by Ctrl-C) for
    an interrupted run, else 0."""
    return 130 if report.get("interrupted") else 0


def linger(args, walk: WalkDiagram) -> None:
    """Keep Meshcat alive after the run so the replay can be watched (see --linger)."""
    if walk.meshcat is None or args.test or args.no_meshcat:
        return
    try:  # Ctrl-C (or the end of input) ends the wait, quietly
        if args.linger is not None:
            if args.linger > 0:
                print(f"Meshcat stays up for {args.linger:.0f} s: {walk.meshcat.web_url()}")
                time.sleep(args.linger)
            return
        if sys.stdin is not None and sys.stdin.isatty():
            input(f"Replay at {walk.meshcat.web_url()} (the slider in the controls). "
                  "Press Enter to exit. ")
    except (KeyboardInterrupt, EOFError):
        print()


def walking_run_report(walk: WalkDiagram, sim: dict) -> dict:
    """The report of a walking run (docs/report.md): the walking part, a goal walk's part
    or, with obstacles, their collisions, and the pushes (``push``, ``pushes``) with
    whether each was recovered."""
    from lola.evaluation.walking import goal_report, obstacle_report, pushes_report, walk_report

    s = walk.scenario
    planner = walk.controller.step_planner
    report = walk_report(walk, sim)
    if planner is not None:
        report.update(goal_report(walk, planner))
    elif s.obstacles or s.cylinders or s.platforms:
        report.update(obstacle_report(walk))
    pushes = pushes_report(walk)
    if pushes:
        report["pushes"] = pushes
    if walk.controller.vision is not None:
        report["vision"] = vision_report(walk)
    w = s.walk
    report["scenario"] = {"pattern": w.pattern, "steps": w.steps,
                          "step_length_m": w.step_length_m,
                          "contact_force_control": s.local_control.contact_force_control.enabled,
                          "collision_avoidance": s.local_control.ik.w_collision > 0.0,
                          "push_impulse_Ns": s.push.impulse_Ns}
    return report


def vision_report(walk: WalkDiagram) -> dict:
    """The vision system's frames in the last run: how many were used and skipped (and the
    reasons), the pipeline's time per frame (avg / max, ms), the tracks after the last."""
    vision = walk.controller.vision
    frames = vision.frames(walk._context_of(vision))
    used = [f for f in frames if not f.skipped]
    ms = [f.pipeline_ms for f in used]
    reasons: dict[str, int] = {}
    for f in frames:
        if f.skipped:
            key = f.skipped.split(" (")[0]
            reasons[key] = reasons.get(key, 0) + 1
    return {"frames": len(used), "skipped": len(frames) - len(used),
            "skipped_reasons": reasons,
            "pipeline_ms": {"avg": float(np.mean(ms)), "max": float(np.max(ms))} if ms else {},
            "tracks": used[-1].tracks if used else 0}


def print_walking_summary(report: dict) -> None:
    """A walking run's report in a few lines."""
    if "reached_goal" in report:
        p = report["planner"]
        print(f"reached goal: {report['reached_goal']}  goal error: "
              f"{report['goal_error_m']:.3f} m  steps planned: {p['replans']} replans, "
              f"{p['time_ms']['avg']:.1f} / {p['time_ms']['max']:.1f} ms (avg / max)"
              + ("" if report["reached_goal"] else f"  ({report['reason']})"))
    po = report.get("parameter_optimization")
    if po and po.get("steps_checked"):
        print(f"parameter optimization: {po['steps_checked']} steps checked, "
              f"{po['steps_changed']} changed, {po['steps_below_margin']} walked below its "
              f"{po['min_clearance_m'] * 1e3:.0f} mm margin, {po['steps_rejected']} rejected; "
              f"{po['time_ms']['avg']:.0f} / {po['time_ms']['max']:.0f} ms per step (avg / max)")
    if "collisions" in report:
        c = report["collisions"]
        print(f"collisions with obstacles: {len(c)}"
              + (f" (first: {c[0]['body']} at {c[0]['t_s']:.3f} s)" if c else "")
              + f"  min clearance: {report['min_obstacle_clearance_m']:.4f} m "
              f"({report['min_obstacle_clearance_body']})")
    v = report.get("vision")
    if v:
        print(f"vision: {v['frames']} frames used, {v['skipped']} skipped; pipeline "
              + (f"{v['pipeline_ms']['avg']:.1f} / {v['pipeline_ms']['max']:.1f} ms "
                 "(avg / max)" if v["pipeline_ms"] else "-")
              + f"; {v['tracks']} obstacles and platforms tracked at the end")
    for p in report.get("pushes", []):
        incl = p["max_inclination_rad"]
        print(f"push {p['impulse_Ns']:.0f} N s at {p['time_s']:.2f} s, "
              f"{p['direction_deg']:.0f} deg: "
              f"{'recovered' if p['recovered'] else 'not recovered'}"
              + (f", largest inclination {incl:.3f} rad" if incl is not None else ""))
    print(f"fell: {report['fell']}  distance: {report['distance_m']:.3f} m "
          f"(commanded {report['commanded_distance_m']:.3f} m)  "
          f"max inclination: {report['max_inclination_rad']:.4f} rad  "
          f"real-time factor: {report['real_time_factor']:.2f}")


def walking_plots(walk: WalkDiagram, report: dict, out_dir) -> list:
    """The walking run's plots in out_dir (a goal walk's too: Fig. 22's view and the
    filmstrip); their paths."""
    from lola.visualization.walk_plots import plot_walk

    paths = plot_walk(walk, out_dir)
    if walk.controller.step_planner is not None:
        from lola.visualization.goal_plots import plot_goal_walk

        paths += plot_goal_walk(walk, walk.controller.step_planner, out_dir)
        paths.append(walk_filmstrip(walk, Path(out_dir) / "filmstrip.png"))
    return paths


def walk_filmstrip(walk: WalkDiagram, path: Path, n_frames: int = 8) -> Path:
    """Fig. 23's kind of filmstrip of the last run: ``n_frames`` renderings over the walk
    (each push's moment among them) of a station built anew for rendering with the
    scenario's scenery, at the plant positions the monitor recorded."""
    from lola.robot.parameters import BASE_BODY
    from lola.station import make_lola_station
    from lola.visualization.filmstrip import (
        add_filmstrip_renderer, frame_times, render_filmstrip)

    station = make_lola_station(walk.scenario)
    add_filmstrip_renderer(station.scene_graph)
    context = station.diagram.CreateDefaultContext()
    m = walk.monitor
    t_s, q = np.asarray(m.t), np.asarray(m.q)
    base = station.plant.GetBodyByName(BASE_BODY).floating_positions_start() + 4
    sc = walk.scenario
    pushes = [p for p in [sc.push, *sc.pushes] if p.impulse_Ns > 0.0]
    times = frame_times(t_s, q[:, base:base + 2], [p.time_s for p in pushes], n_frames)
    labels = []
    for t in times:
        near = [p for p in pushes if 0.0 <= t - p.time_s <= 0.3]
        labels.append(f"t = {t:.1f} s" + "".join(
            f", pushed {p.impulse_Ns:g} N s at {p.direction_deg:g}°" for p in near))
    return render_filmstrip(station.plant, station.scene_graph, context, t_s, q, base,
                            times, labels, path)

