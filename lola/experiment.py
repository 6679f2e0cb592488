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
import os
import sys
import time
from pathlib import Path

import numpy as np
from pydrake.geometry import Meshcat, MeshcatParams
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator

from lola.diagram import WalkDiagram
from lola.scenario import ScenarioError
from lola.robot.parameters import JOINT_NAMES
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
    walk.plant.SetPositions(walk.plant.GetMyMutableContextFromRoot(context), walk.q0)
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


def simulate(walk: WalkDiagram, duration_s: float, *, record: bool = False) -> dict:
    """Run the simulation for duration_s (stopping early after a fall, or at the end of the
    current :data:`CHUNK_S` after a Ctrl-C: :func:`stop_requested_on_ctrl_c`), with the
    garbage collector paused (:func:`collector_paused`). Returns the timing facts: wall
    time, simulated time, real-time factor, the CPU time the host took from this machine
    meanwhile (:func:`cpu_steal_s`; None where unknown) and ``interrupted``.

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
        wall_s = time.perf_counter() - t_wall0
    steal1 = cpu_steal_s()
    if record and walk.meshcat is not None:
        walk.meshcat.StopRecording()
        walk.meshcat.PublishRecording()
    sim_s = context.get_time()
    timed_s = sim_s - t_first_s
    return {"wall_s": wall_s, "sim_s": sim_s, "interrupted": ctrl_c["stop"],
            "first_step_wall_s": first_step_wall_s,
            "real_time_factor": timed_s / wall_s if wall_s > 0 and timed_s > 0 else math.inf,
            "host_steal_s": None if steal0 is None or steal1 is None else steal1 - steal0}


def walk_report(walk: WalkDiagram, sim: dict) -> dict:
    """The report's common part (docs/report.md documents every key)."""
    m = walk.monitor
    params = walk.walking_parameters
    motion = walk.ideal_motion.motion
    starts = list(motion.step_start_times_s)
    steps = [{"index": i, "foot": f.foot, "x": f.x_m, "y": f.y_m, "yaw": f.yaw_rad,
              "t_start": float(starts[i]) if i < len(starts) else None}
             for i, f in enumerate(params.steps)]
    soles = {s: np.asarray(m.soles[s]) for s in ("right", "left")}
    # Distance: travel of the feet's midpoint, from start to end of the run.
    mid = 0.5 * (soles["right"][:, :2] + soles["left"][:, :2])
    distance = float(np.linalg.norm(mid[-1] - mid[0])) if len(mid) else 0.0
    commanded = _commanded_distance(params)
    cop_inside = np.asarray(m.cop_inside, dtype=bool)
    yaw = np.asarray(m.rpy_WB)[:, 2] if m.rpy_WB else np.zeros(1)
    landed = landed_footholds(walk)
    return {
        "fell": m.fell,
        "fall_time_s": m.fall_time_s,
        "duration_s": sim["sim_s"],
        "interrupted": bool(sim.get("interrupted", False)),
        "distance_m": distance,
        "commanded_distance_m": commanded,
        "yaw_change_rad": float(np.unwrap(yaw)[-1] - yaw[0]),
        "steps": steps,
        "max_inclination_rad": m.max_inclination_rad(),
        "cop_inside_support_share": float(cop_inside.mean()) if cop_inside.size else None,
        "min_cop_margin_m": float(np.min(m.cop_margin_m)) if m.cop_margin_m else None,
        "min_joint_limit_margin_rad": _min_or_none(m.joint_limit_margin_rad),
        "min_leg_distance_m": _min_or_none(m.leg_distance_m),
        "max_abs_vertical_angular_momentum_kgm2_per_s": _max_abs_or_none(
            m.vertical_angular_momentum),
        "rms_vertical_angular_momentum_kgm2_per_s": (
            float(np.sqrt(np.mean(np.square(m.vertical_angular_momentum))))
            if m.vertical_angular_momentum else None),
        "real_time_factor": sim["real_time_factor"],
        "wall_time_s": sim["wall_s"],
        "first_step_wall_s": sim.get("first_step_wall_s"),
        "host_steal_s": sim.get("host_steal_s"),
        "timing_us": TIMING.summary(),
        "leg_distance": leg_distance_summary(walk),
        "joint_tracking": joint_tracking_summary(walk),
        "landed": landed,
        "max_landing_error_m": max((s["error_m"] for s in landed), default=None),
    }


def landed_footholds(walk, settle_s: float = 0.1) -> list[dict]:
    """Where each planned step really landed: the true sole pose of its foot (monitor)
    ``settle_s`` after its planned touch-down, and the error to the planned foothold."""
    m = walk.monitor
    t = np.asarray(m.t)
    motion = walk.ideal_motion.motion
    out = []
    for i, (f, t_td) in enumerate(zip(walk.walking_parameters.steps, motion.step_end_times_s)):
        k = int(np.searchsorted(t, float(t_td) + settle_s))
        if k >= len(t):
            break
        x, y, _, _, _, yaw = m.soles[f.foot][k]
        out.append({"index": i, "foot": f.foot, "x": float(x), "y": float(y),
                    "yaw": float(yaw),
                    "error_m": float(np.hypot(x - f.x_m, y - f.y_m)),
                    "yaw_error_rad": float(np.angle(np.exp(1j * (yaw - f.yaw_rad))))})
    return out


def leg_distance_summary(walk) -> dict:
    """The smallest left-right leg SSV distance of the true state (monitor), split by gait
    phase of the plan: single support (a swing in progress), double support while
    walking, and standing before the first / after the last step; and per step (its
    swing)."""
    m = walk.monitor
    t = np.asarray(m.t)
    d = np.asarray(m.leg_distance_m)
    motion = walk.ideal_motion.motion
    if not len(t):
        return {}
    phases = [motion.gait_phase(float(x)) for x in t]
    swing = np.array([p[3] is not None for p in phases])
    step = np.array([p[1] for p in phases])
    t_first, t_last = float(motion.step_start_times_s[0]), float(motion.step_end_times_s[-1])
    walking = (t >= t_first) & (t <= t_last)

    def low(mask):
        return float(d[mask].min()) if np.any(mask) else None

    return {"min_m": float(d.min()), "single_support_min_m": low(swing),
            "double_support_walking_min_m": low(walking & ~swing),
            "standing_min_m": low(~walking),
            "per_step_swing_min_m": [low(swing & (step == k))
                                     for k in range(len(motion.step_end_times_s))]}


def joint_tracking_summary(walk) -> dict:
    """How closely the joints followed their commands (monitor): the largest and the RMS
    error over all joints, until a fall (a falling robot's joints are pushed off their
    commands by the impact), and the joint and time of the largest."""
    m = walk.monitor
    e = np.asarray(m.joint_tracking_error_rad)
    t = np.asarray(m.t)[: len(e)]
    if m.fall_time_s is not None:
        e = e[t < m.fall_time_s]
        t = t[: len(e)]
    if not len(e):
        return {}
    k, j = np.unravel_index(int(np.argmax(e)), e.shape)
    return {"max_rad": float(e[k, j]), "max_joint": JOINT_NAMES[j], "max_time_s": float(t[k]),
            "rms_rad": float(np.sqrt(np.mean(e ** 2))),
            "max_per_joint_rad": {n: float(v) for n, v in zip(JOINT_NAMES, e.max(axis=0))}}


def _min_or_none(values) -> float | None:
    return float(np.min(values)) if len(values) else None


def _max_abs_or_none(values) -> float | None:
    return float(np.max(np.abs(values))) if len(values) else None


def _commanded_distance(params) -> float:
    start = 0.5 * (params.initial_right.xy + params.initial_left.xy)
    last = {"right": params.initial_right.xy, "left": params.initial_left.xy}
    for f in params.steps:
        last[f.foot] = f.xy
    end = 0.5 * (last["right"] + last["left"])
    return float(np.linalg.norm(end - start))


def python_speed_index_s(n: int = 3_000_000, repeats: int = 3) -> float:
    """Best-of-``repeats`` wall time [s] of a pure-Python loop of ``n`` additions to a local
    variable: a rough index of this machine's single-core speed at the moment, to compare
    timings measured on different machines (the same loop at module level, with a global
    variable, takes about twice as long)."""
    best = math.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        acc = 0
        for i in range(n):
            acc += i
        best = min(best, time.perf_counter() - t0)
    return best


def _distribution_version(name: str) -> str:
    """The installed version of the distribution ``name`` (pydrake has no __version__)."""
    from importlib import metadata

    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return "unknown"


def machine_info(speed_index: bool = True) -> dict:
    """What the timings were measured on: CPU model, CPUs available, load average, versions
    and (``speed_index``) :func:`python_speed_index_s`."""
    import os
    import platform

    import numba

    cpu = platform.processor()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    try:
        n_cpu = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        n_cpu = None
    try:
        load = list(os.getloadavg())
    except (AttributeError, OSError):
        load = None
    info = {"cpu": cpu, "cpus_available": n_cpu, "load_average": load,
            "python": platform.python_version(), "numpy": np.__version__,
            "numba": numba.__version__, "drake": _distribution_version("drake"),
            "platform": platform.platform()}
    if speed_index:
        info["python_loop_3M_additions_s"] = python_speed_index_s()
    return info


def cpu_steal_s() -> float | None:
    """CPU time the hypervisor has taken from this machine's CPUs since boot, summed over
    them [s] (the ``steal`` column of /proc/stat; None where there is none). The
    difference over a run says how much of its wall time the host kept."""
    try:
        fields = Path("/proc/stat").read_text().split("\n", 1)[0].split()
        return int(fields[8]) / os.sysconf("SC_CLK_TCK")
    except (OSError, IndexError, ValueError, AttributeError):
        return None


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
