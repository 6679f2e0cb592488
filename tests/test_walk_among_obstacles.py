"""experiments/walk_among_obstacles.py (paper 7.3, experiment 2): at --test length it runs,
writes its plots and its report has the goal walk's keys and one entry per push; the whole
run reaches the goal."""

import json
from pathlib import Path
import subprocess
import sys

import pytest

REPO = Path(__file__).parents[1]


@pytest.mark.slow
def test_the_experiment_runs_and_reports_its_pushes(tmp_path):
    report = tmp_path / "r.json"
    plots = tmp_path / "plots"
    proc = subprocess.run([sys.executable, str(REPO / "experiments" / "walk_among_obstacles.py"),
                           "--no-meshcat", "--test", "--report", str(report),
                           "--plots", str(plots)],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    # Fig. 22's view and the filmstrip (Drake's VTK renderer, headless) are written
    for name in ("goal_walk_xy.png", "filmstrip.png"):
        assert (plots / name).stat().st_size > 10_000
    r = json.loads(report.read_text())
    for key in ("reached_goal", "goal_error_m", "collisions", "footholds", "planner",
                "parameter_optimization"):
        assert key in r
    assert [p["direction_deg"] for p in r["pushes"]] == [0.0, 90.0, 180.0]
    # the run (3 s) ends before the first push's recovery window: not counted as recovered
    assert not any(p["recovered"] for p in r["pushes"])
    assert r["parameter_optimization"]["steps_checked"] >= 1
    assert not r["fell"]


def test_a_scenario_that_is_no_goal_walk_is_refused():
    proc = subprocess.run([sys.executable, str(REPO / "experiments" / "walk_among_obstacles.py"),
                           "--no-meshcat", "--test", "--scenario",
                           str(REPO / "diagrams" / "walk.yaml")],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 2 and "goal walk" in proc.stderr


@pytest.mark.slow
def test_experiment_2_reaches_its_goal_recovering_every_push(tmp_path):
    """The whole default run (about 20 s simulated): over the bar, onto and off the
    platform, three pushes; the goal reached with no collision of any robot body (Drake's
    queries on the true state) and every push recovered."""
    report = tmp_path / "r.json"
    proc = subprocess.run([sys.executable, str(REPO / "experiments" / "walk_among_obstacles.py"),
                           "--no-meshcat", "--report", str(report)],
                          capture_output=True, text=True, timeout=1200)
    assert proc.returncode == 0, proc.stderr[-2000:]
    r = json.loads(report.read_text())
    assert r["reached_goal"]  # the true mid-point of the feet within 0.10 m of the goal
    assert r["collisions"] == [] and not r["fell"]
    assert [p["recovered"] for p in r["pushes"]] == [True, True, True]
    # it went up onto the platform (0.10 m) and back down: footholds measured at both levels
    heights = [f["measured"]["z"] for f in r["footholds"]]
    assert max(heights) > 0.09 and abs(heights[-1]) < 0.01
