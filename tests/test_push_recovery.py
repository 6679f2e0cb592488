"""The robust-walking systems in the Diagram, and a --test push-recovery run."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from lola.diagram import DIAGRAMS_DIR, build_walk_diagram, load_scenario
from lola.geometry.next_foothold import compute_safe_regions
from lola.systems.stabilization import StateObserverSystem

REPO = Path(__file__).resolve().parent.parent


def _walk(text=""):
    return build_walk_diagram(load_scenario(DIAGRAMS_DIR / "push_recovery.yaml", text=text))


def test_push_recovery_diagram_has_the_robust_walking_systems():
    walk = _walk()
    names = {s.get_name() for s in walk.diagram.GetSystems()}
    assert {"known_environment", "safe_regions", "state_observer",
            "trajectory_adaptation"} <= names
    # The first step's safe regions exclude the box in front of the left foot.
    sr = walk.safe_regions.history[0]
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
    assert r["collisions"] == []
    assert all(set(st) >= {"ideal", "executed"} for st in r["footholds"])
