"""The walking Diagram: scenario loading, assembly checks, and a short walk that does not fall."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from lola.diagram import DIAGRAMS_DIR, ScenarioError, build_walk_diagram, load_scenario

REPO = Path(__file__).resolve().parent.parent


def test_scenario_loads_and_rejects_bad_input(tmp_path):
    s = load_scenario(DIAGRAMS_DIR / "walk.yaml")
    assert s.plant.time_step == pytest.approx(0.001)
    assert s.plant.discrete_contact_approximation == "sap"
    with pytest.raises(ScenarioError, match="unknown"):
        load_scenario(DIAGRAMS_DIR / "walk.yaml", text="{walk: {stepz: 3}}")
    with pytest.raises(ScenarioError, match="scenario text"):  # YAML syntax
        load_scenario(text="{walk: {steps: 4")
    with pytest.raises(ScenarioError, match="four"):  # a value of the wrong type
        load_scenario(text="{walk: {steps: four}}")
    for bad, field in (("{imu: {latency_s: -0.001}}", "latency_s"),
                       ("{imu: {rate_hz: 0}}", "rate_hz"),
                       ("{imu: {rate_noise_std_rad_per_s: .nan}}", "rate_noise"),
                       ("{imu: {orientation_bias_rad: [0, 0]}}", "orientation_bias"),
                       ("{imu: {seed: -1}}", "seed"),
                       ("{encoder_rate_hz: -1000}", "encoder_rate_hz"),
                       ("{foot_sensor_rate_hz: .inf}", "foot_sensor_rate_hz"),
                       ("{local_control: {rate_hz: 0}}", "local_control.rate_hz"),
                       ("{monitor_period_s: 0}", "monitor_period_s"),
                       ("{simulation_time_s: -1}", "simulation_time_s")):
        with pytest.raises(ScenarioError, match=field):
            load_scenario(text=bad)
    # An obstacle the robot would start inside: at its left foot, around its thigh.
    for box, body in (("{center_m: [0.0, 0.1, 0.05], size_m: [0.3, 0.1, 0.1]}", "left_foot"),
                      ("{center_m: [0.0, 0.1, 0.5], size_m: [0.3, 0.1, 0.1]}", "left_thigh")):
        with pytest.raises(ScenarioError, match=f"overlaps the robot's {body}"):
            build_walk_diagram(load_scenario(DIAGRAMS_DIR / "walk.yaml",
                                             text=f"{{obstacles: [{box}]}}"))
    # Values only a system checks come out of the build as ScenarioError too.
    for bad, field in (("{push: {direction_deg: .nan}}", "direction_deg"),
                       ("{walk: {swing_height_m: -0.1}}", "swing_height_m")):
        with pytest.raises(ScenarioError, match=field):
            build_walk_diagram(load_scenario(DIAGRAMS_DIR / "walk.yaml", text=bad))
    with pytest.raises(ValueError, match="SAP"):
        load_scenario(text="{plant: {discrete_contact_approximation: tamsi}}")
    with pytest.raises(ValueError, match="pattern"):
        load_scenario(text="{walk: {pattern: moonwalk}}")
    with pytest.raises(ValueError, match="contact_model"):
        load_scenario(text="{plant: {contact_model: hydroelastic}}")
    with pytest.raises(ValueError, match="not found"):
        load_scenario(tmp_path / "missing.yaml")


def test_diagram_names_every_system_and_connects_the_desired_state():
    s = load_scenario(DIAGRAMS_DIR / "walk.yaml", text="{walk: {steps: 2}}")
    walk = build_walk_diagram(s)
    names = {sys_.get_name() for sys_ in walk.diagram.GetSystems()}
    for required in ("plant", "scene_graph", "imu", "foot_force_sensors", "joint_encoders",
                     "ideal_motion", "local_control", "monitor"):
        assert required in names
    assert "push" not in names  # no push in this scenario: nothing is added for it
    assert walk.plant.get_desired_state_input_port(walk.lola).size() == 48
    pushed = build_walk_diagram(load_scenario(
        DIAGRAMS_DIR / "walk.yaml", text="{walk: {steps: 2}, push: {impulse_Ns: 20.0}}"))
    assert "push" in {sys_.get_name() for sys_ in pushed.diagram.GetSystems()}


def test_short_walk_does_not_fall(tmp_path):
    report = tmp_path / "r.json"
    subprocess.run([sys.executable, str(REPO / "experiments" / "walk.py"), "--no-meshcat",
                    "--test", "--report", str(report)], check=True, cwd=tmp_path,
                   timeout=900)
    r = json.loads(report.read_text())
    assert r["fell"] is False
    assert r["duration_s"] >= 4.9
    assert r["cop_inside_support_share"] > 0.99
    # LOLA's joint controllers track within 2 mrad (docs/robot.md); so do the simulated ones.
    assert 0.0 < r["joint_tracking"]["max_rad"] < 2e-3, r["joint_tracking"]
    for key in ("fall_time_s", "distance_m", "steps", "max_inclination_rad",
                "real_time_factor", "timing_us"):
        assert key in r
    assert {"avg", "p99", "max"} <= set(r["timing_us"]["local_control"])


def test_html_replay_is_written_without_the_live_view(tmp_path):
    html = tmp_path / "replay.html"
    out = subprocess.run([sys.executable, str(REPO / "experiments" / "walk.py"),
                          "--no-meshcat", "--test", "--duration", "0.5", "--html", str(html)],
                         check=True, cwd=tmp_path, timeout=900, capture_output=True, text=True)
    assert "localhost" in out.stdout  # the recording's Meshcat server, local only
    text = html.read_text()
    assert "<html" in text.lower() and "meshcat" in text.lower()
    assert len(text) > 10_000  # the scene and its animation, not an empty page


def test_a_bad_scenario_exits_with_a_message_not_a_traceback(tmp_path):
    out = subprocess.run([sys.executable, str(REPO / "experiments" / "walk.py"), "--no-meshcat",
                          "--test", "--scenario-text", "{imu: {latency_s: -1}}"],
                         cwd=tmp_path, timeout=300, capture_output=True, text=True)
    assert out.returncode == 2
    assert "error: imu: latency_s must be >= 0" in out.stderr
    assert "Traceback" not in out.stderr


def test_duration_flag_must_be_a_positive_time():
    import argparse

    from lola.experiment import positive_seconds

    assert positive_seconds("2.5") == 2.5
    for bad in ("0", "-1", "nan", "inf", "abc"):
        with pytest.raises(argparse.ArgumentTypeError):
            positive_seconds(bad)


def test_ctrl_c_stops_the_run_at_a_chunk_end_with_the_report_of_what_ran():
    import os
    import signal
    import threading
    import time

    from lola.experiment import simulate, walk_report

    walk = build_walk_diagram(load_scenario(DIAGRAMS_DIR / "walk.yaml",
                                            text="{walk: {steps: 4}}"))

    def interrupt_once_running():
        deadline = time.monotonic() + 300.0
        while time.monotonic() < deadline:
            sim = walk.simulator
            if sim is not None and sim.get_context().get_time() > 0.3:
                os.kill(os.getpid(), signal.SIGINT)
                return
            time.sleep(0.01)

    previous = signal.getsignal(signal.SIGINT)
    threading.Thread(target=interrupt_once_running, daemon=True).start()
    sim = simulate(walk, 20.0)
    assert signal.getsignal(signal.SIGINT) is previous  # restored
    assert sim["interrupted"]
    assert 0.3 < sim["sim_s"] < 20.0
    assert sim["sim_s"] == pytest.approx(round(sim["sim_s"] / 0.25) * 0.25)  # a chunk's end
    report = walk_report(walk, sim)
    assert report["interrupted"] and report["duration_s"] == sim["sim_s"]
