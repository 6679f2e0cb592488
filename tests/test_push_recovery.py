"""The robust-walking systems in the Diagram, and a --test push-recovery run."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from lola.diagram import build_walk_diagram
from lola.scenario import DIAGRAMS_DIR, load_scenario
from lola.geometry.next_foothold import compute_safe_regions
from lola.systems.stabilization import StateObserverSystem

REPO = Path(__file__).resolve().parent.parent


def _walk(text=""):
    return build_walk_diagram(load_scenario(DIAGRAMS_DIR / "push_recovery.yaml", text=text))


def test_push_recovery_diagram_has_the_robust_walking_systems():
    walk = _walk()
    names = {s.get_name() for s in walk.controller.diagram.GetSystems()}
    assert {"known_environment", "safe_regions", "state_observer",
            "trajectory_adaptation"} <= names
    # The first step's safe regions exclude the box in front of the left foot.
    sr = walk.safe_regions.initial_regions
    assert sr is not None and sr.step_index == 0
    assert sr.regions and sr.invalid is not None


def test_observer_rejects_nan_imu_samples_and_holds_its_estimate(caplog):
    walk = _walk()
    obs: StateObserverSystem = walk.observer
    oc = obs.CreateDefaultContext()
    obs.GetInputPort("imu_orientation_wxyz").FixValue(oc, np.full(4, np.nan))
    obs.GetInputPort("imu_angular_velocity").FixValue(oc, np.full(3, np.nan))
    obs.GetInputPort("ideal_motion").FixValue(oc, walk.ideal_motion.initial_plan)
    oc.SetTime(0.5)
    with caplog.at_level("WARNING"):
        for _ in range(5):
            x = obs.EvalUniquePeriodicDiscreteUpdate(oc)
            oc.SetDiscreteState(x.get_vector().get_value())
            oc.SetTime(oc.get_time() + 0.001)
    est = obs.GetOutputPort("estimate").Eval(oc)
    assert np.all(np.isfinite(est))
    assert abs(est[1]) < 1e-3 and abs(est[5]) < 1e-3  # held upright, no NaN
    assert any("rejected" in r.message for r in caplog.records)


def test_empty_valid_area_keeps_the_ideal_foothold(caplog):
    # A wall of boxes covering the whole reachable area: no safe region, logged.
    from lola.world.environment import EnvironmentModel, box_obstacle
    env = EnvironmentModel()
    env.add_obstacle(box_obstacle(0, [0.1, 0.3, 0.05], [1.2, 0.5, 0.1], 0.0))
    with caplog.at_level("WARNING"):
        sr = compute_safe_regions(0, "left", [0.0, 0.09], 0.0, [0.0, -0.09], 0.0,
                                  env.packed())
    assert sr.regions == ()
    assert any("no valid foothold" in r.message or "not valid" in r.message
               for r in caplog.records)


def test_a_foot_that_touched_down_early_keeps_its_foothold():
    """The adaptation stops moving a swing foot's foothold once the foot's force sensor
    measured ground contact late in its swing, even after it bounced off again; a loaded
    foot early in its swing (lift-off) does not count."""
    walk = _walk("{robust: {adaptation: {mode: unconstrained}}}")
    ad = walk.adaptation
    plan = walk.ideal_motion.initial_plan
    tr = plan.prediction_trajectories()
    step, t_lift, t_down = None, None, None
    for k in range(plan.first_step_index, plan.first_step_index + 4):
        times = plan.step_times(k)
        if times is not None and times[1] > 1.0:  # the first step after standing
            step, (_, t_lift, t_down) = k, times
            break
    assert step is not None
    ctx = ad.CreateDefaultContext()
    ad.GetInputPort("ideal_motion").FixValue(ctx, plan)
    ad.GetInputPort("safe_regions").FixValue(ctx, walk.safe_regions.initial_regions)
    leaning = np.zeros(10)
    leaning[1], leaning[3] = 0.08, 0.4  # leaning and falling forward: a step is needed
    ad.GetInputPort("estimate").FixValue(ctx, leaning)

    def update(t, fz_right, fz_left):
        for side, fz in (("right", fz_right), ("left", fz_left)):
            ad.GetInputPort(f"{side}_wrench").FixValue(ctx, [0, 0, 0, 0, 0, fz])
        ctx.SetTime(t)
        ad._Update(ctx, ctx.get_mutable_state())  # the periodic update, in place
        return ad.current_modification(ctx)

    swing = tr.step_choice(t_lift + 0.05, 0.05).foot  # 0 right, 1 left
    loaded = (500.0, 0.0) if swing == 0 else (0.0, 500.0)
    # Loaded just after lift-off: not a touch-down, the foothold is modified.
    mod = update(t_lift + 0.05, *loaded)
    assert mod is not None and mod.step_index == step and abs(mod.delta_L_W[0]) > 0.01
    # Late in the swing without contact: still modified.
    late = t_lift + 0.7 * (t_down - t_lift)
    mod = update(late, 0.0, 0.0)
    assert not list(ad.records(ctx).early_touchdowns)
    # Contact: the foothold is frozen, and stays frozen after the foot bounced off.
    before = mod
    leaning[1], leaning[3] = 0.0, -0.4
    ad.GetInputPort("estimate").FixValue(ctx, leaning)
    assert update(late + 0.01, *loaded) is before
    assert update(late + 0.02, 0.0, 0.0) is before
    assert [e[1] for e in ad.records(ctx).early_touchdowns] == [step]


@pytest.mark.slow
def test_short_push_recovery_run(tmp_path):
    report = tmp_path / "r.json"
    subprocess.run([sys.executable, str(REPO / "experiments" / "push_recovery.py"),
                    "--no-meshcat", "--test", "--report", str(report)], check=True,
                   cwd=tmp_path, timeout=1200)
    r = json.loads(report.read_text())
    for key in ("collisions", "min_obstacle_clearance_m", "max_inclination_error_rad", "push",
                "adaptation", "footholds", "fell"):
        assert key in r
    assert r["adaptation"] == "projected"
    assert r["push"]["impulse_ns"] > 0
    # No commanded foothold overlaps the box.
    assert r["commanded_foothold_collisions"] == []
    # The default push (off falls at it) is recovered, with the foot never over the box.
    assert not r["fell"]
    assert r["collisions"] == []
    assert r["max_inclination_error_rad"] < 0.3
    # No collision because the robot kept clear, not because the box went unseen: the left
    # foot, stepping towards it (limited by it), came within a few cm (1.7 cm measured).
    assert 0.005 < r["min_obstacle_clearance_m"] < 0.05
    assert r["min_obstacle_clearance_body"] in {"left_foot", "left_toe"}
    assert all(set(st) >= {"ideal", "executed"} for st in r["footholds"])


@pytest.mark.slow
def test_the_default_push_is_one_that_off_does_not_survive(tmp_path):
    """The default push must need the adaptation: without it the robot falls."""
    report = tmp_path / "off.json"
    subprocess.run([sys.executable, str(REPO / "experiments" / "push_recovery.py"),
                    "--no-meshcat", "--test", "--adaptation", "off", "--report", str(report)],
                   check=True, cwd=tmp_path, timeout=1200)
    r = json.loads(report.read_text())
    assert r["adaptation"] == "off"
    assert r["fell"]

def test_comparison_reports():
    """exact_vs_projected reads the projected candidate of each exact adaptation;
    mode_comparison measures the foothold difference per adaptation and per step."""
    from types import SimpleNamespace as NS

    from lola.evaluation.push_recovery import exact_cost_reduction, mode_comparison

    def res(cost, cands=(), x=(0.0, 0.0)):
        return NS(cost=cost, candidates=cands, foothold_W=np.asarray(x, dtype=float))

    hist = [(0.0, 5, None, None, res(1.0, (("projected", None, 1.5), ("region 0", None, 1.0)))),
            (0.01, 5, None, None, res(0.2)),  # unconstrained optimum valid: no reduction
            (0.02, 5, None, None, res(None))]  # no adaptation
    r = exact_cost_reduction(hist)
    assert r["instants"] == 2 and r["instants_lower"] == 1 and r["never_higher"]
    assert r["cost_reduction_max"] == pytest.approx(0.5)
    assert r["relative_reduction_max"] == pytest.approx(1.0 / 3.0)
    comp = [(0.0, 5, "projected", res(0, x=(0.1, 0.0)), res(0, x=(0.1, 0.03))),
            (0.01, 5, "projected", res(0, x=(0.2, 0.0)), res(0, x=(0.16, 0.0))),
            (0.02, 6, "projected", res(0, x=(0.0, 0.0)), res(0, x=(0.0, 0.0)))]
    m = mode_comparison(comp)["projected"]
    assert m["instants"] == 3
    assert m["foothold_difference_max_m"] == pytest.approx(0.04)
    assert [s["index"] for s in m["per_step"]] == [5, 6]
    assert m["per_step"][0]["difference_m"] == pytest.approx(0.04)  # the step's last one


def test_shadow_modes_are_recorded_but_not_applied():
    walk = _walk("{robust: {adaptation: {compare_with: [exact]}}}")
    from lola.experiment import simulate

    simulate(walk, 1.3)
    records = walk.adaptation_records()
    comparisons = list(records.comparisons)
    assert comparisons and all(c[2] == "exact" for c in comparisons)
    applied = {round(h[0], 3): h[4] for h in records.history}
    for t, _, _, a, b in comparisons:
        assert applied[round(t, 3)] is a  # the recorded applied result is the projected one
        assert a.mode == "projected" and b.mode == "exact"


def test_collector_paused_restores_the_garbage_collector():
    import gc

    from lola.experiment import collector_paused

    assert gc.isenabled()
    with pytest.raises(RuntimeError):
        with collector_paused():
            assert not gc.isenabled()
            raise RuntimeError("inside")
    assert gc.isenabled()
    gc.disable()
    try:
        with collector_paused():
            assert not gc.isenabled()
        assert not gc.isenabled()  # it was off before: stays off
    finally:
        gc.enable()


def test_no_compiled_kernel_is_first_loaded_mid_run(monkeypatch):
    """Every numba kernel the control loop uses loads (or compiles) before or in the first
    plant step, which simulate() times apart: local control's swing kernels and the ideal
    motion's replan kernels had loaded at the first swing and the first step start, where a
    cycle then took 22-24 ms instead of about 0.5."""
    from numba.core import dispatcher

    from lola.diagram import build_walk_diagram
    from lola.scenario import DIAGRAMS_DIR, load_scenario
    from lola.experiment import start_simulator

    walk = build_walk_diagram(load_scenario(DIAGRAMS_DIR / "push_recovery.yaml"))
    sim = start_simulator(walk)
    sim.AdvanceTo(walk.plant.time_step())
    loaded = []
    original = dispatcher.Dispatcher._compile_for_args

    def spy(self, *args, **kwargs):
        loaded.append((round(sim.get_context().get_time(), 3), self.py_func.__qualname__))
        return original(self, *args, **kwargs)

    monkeypatch.setattr(dispatcher.Dispatcher, "_compile_for_args", spy)
    sim.AdvanceTo(2.0)  # the first swing (1.16 s) and the first replan at a step start (1.8 s)
    assert loaded == []
