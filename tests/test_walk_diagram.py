"""The walking Diagram: scenario loading, assembly checks, and a short walk that does not fall."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from lola.diagram import build_walk_diagram
from lola.scenario import DIAGRAMS_DIR, ScenarioError, load_scenario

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
                       ("{local_control: {rate_hz: 0}}", "local_control.rate_hz must be positive"),
                       ("{monitor_period_s: 0}", "monitor_period_s"),
                       ("{simulation_time_s: -1}", "simulation_time_s"),
                       ("{robust: {adaptation: {mode: magic}}}", "robust.adaptation: mode"),
                       ("{robust: {adaptation: {touchdown_force_N: 0}}}",
                        "robust.adaptation.touchdown_force_N must be positive"),
                       ("{robust: {observer: {rate_hz: 0}}}", "robust.observer.rate_hz"),
                       ("{robust: {safe_regions: {n_circle: 2}}}",
                        "robust.safe_regions.n_circle"),
                       ("{push: {duration_s: 0}}", "push.duration_s"),
                       ("{fall: {min_height_m: .nan}}", "fall.min_height_m"),
                       ("{obstacles: [{size_m: [0.1, 0, 0.1]}]}",
                        r"obstacles\[0\]\.size_m needs 3 positive"),
                       ("{visualization: {publish_period: 0}}", "visualization.publish_period"),
                       ("{walk: {step_time_s: 0.1}}", "walk.step_time_s must be > 0.2")):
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


def _names(diagram) -> set[str]:
    return {system.get_name() for system in diagram.GetSystems()}


def test_diagram_is_a_station_a_controller_and_a_monitor_every_system_named():
    s = load_scenario(DIAGRAMS_DIR / "walk.yaml", text="{walk: {steps: 2}}")
    walk = build_walk_diagram(s)
    assert {"lola_station", "walking_controller", "monitor"} <= _names(walk.diagram)
    assert {"plant", "scene_graph", "imu", "foot_force_sensors",
            "joint_encoders"} <= _names(walk.station.diagram)
    assert {"ideal_motion", "known_environment", "local_control"} == _names(
        walk.controller.diagram)
    assert "push" not in _names(walk.station.diagram)  # no push: nothing is added for it
    assert walk.station.diagram.HasInputPort("applied_spatial_force")
    assert walk.plant.get_desired_state_input_port(walk.lola).size() == 48
    pushed = build_walk_diagram(load_scenario(
        DIAGRAMS_DIR / "walk.yaml", text="{walk: {steps: 2}, push: {impulse_Ns: 20.0}}"))
    assert "push" in _names(pushed.station.diagram)
    assert not pushed.diagram.HasInputPort("applied_spatial_force")


@pytest.mark.parametrize("source", ["known", "vision"])
def test_the_controller_reads_only_sensor_ports_and_drives_the_desired_state(source):
    """The rule that controllers see the robot only through its sensors, read off the
    built diagram: every input of the controller comes from a station sensor output (with
    vision, the head camera's among them), the controller holds no plant, and the
    station's desired state comes from the controller."""
    from pydrake.multibody.plant import MultibodyPlant

    from lola.station import CAMERA_PORTS, SENSOR_PORTS

    walk = build_walk_diagram(load_scenario(
        DIAGRAMS_DIR / "push_recovery.yaml",
        text=f"{{walk: {{steps: 2}}, perception: {{source: {source}}}}}"))
    allowed = SENSOR_PORTS + (CAMERA_PORTS if source == "vision" else ())
    controller = walk.controller.diagram
    sources = {}
    for (sink, sink_port), (origin, origin_port) in walk.diagram.connection_map().items():
        sources[(sink.get_name(), sink.get_input_port(sink_port).get_name())] = (
            origin.get_name(), origin.get_output_port(origin_port).get_name())
    controller_inputs = [controller.get_input_port(i).get_name()
                         for i in range(controller.num_input_ports())]
    assert controller_inputs  # the check below is over something
    for name in controller_inputs:
        origin = sources[("walking_controller", name)]
        assert origin[0] == "lola_station" and origin[1] in allowed, (name, origin)
    assert not [s for s in controller.GetSystems() if isinstance(s, MultibodyPlant)]
    assert sources[("lola_station", "desired_state")] == ("walking_controller",
                                                           "desired_state")
    environment = "known_environment" if source == "known" else "vision"
    assert {environment, "safe_regions", "state_observer",
            "trajectory_adaptation"} <= _names(controller)
    assert ({"known_environment", "vision"} - {environment}).isdisjoint(_names(controller))


SCENERY = """
platforms: [{name: step, center_m: [1.0, 0.5, 0.075], size_m: [0.4, 0.2, 0.15], yaw_deg: 90}]
cylinders: [{name: post, center_m: [-0.5, 0.8, 0.3], radius_m: 0.06, height_m: 0.6}]
"""


def test_platforms_and_cylinders_are_read_checked_and_built_into_plant_and_environment():
    """The scenario's ``platforms`` and ``cylinders``: read from YAML, rejected with the
    field's name, welded into the plant (collision and visual geometry, their ids in the
    station's dicts), in the controller's E, and checked against the robot's start."""
    from pydrake.geometry import Role

    from lola.station import OBSTACLE_RGBA, PLATFORM_RGBA
    from lola.world.environment import CylinderObstacle, PlatformConfig

    s = load_scenario(DIAGRAMS_DIR / "push_recovery.yaml",
                      text="walk: {steps: 2}" + SCENERY)
    assert s.platforms == [PlatformConfig("step", [1.0, 0.5, 0.075], [0.4, 0.2, 0.15], 90.0)]
    assert s.cylinders == [CylinderObstacle("post", [-0.5, 0.8, 0.3], 0.06, 0.6)]
    for bad, field in (("{platforms: [{size_m: [0.4, 0.6, 0]}]}",
                        r"platforms\[0\]\.size_m needs 3 positive"),
                       ("{platforms: [{}, {center_m: [1.0, 0.0, 0.2]}]}",
                        r"platforms\[1\]\.center_m must put the platform's bottom on the "
                        "ground"),
                       ("{cylinders: [{radius_m: -0.05}]}",
                        r"cylinders\[0\]\.radius_m must be positive"),
                       ("{cylinders: [{center_m: [0.5, 0.3, 0.3], height_m: 0.5}]}",
                        r"cylinders\[0\]\.center_m must put the cylinder's bottom"),
                       ("{cylinders: [{diameter_m: 0.1}]}", "diameter_m")):
        with pytest.raises(ScenarioError, match=field):
            load_scenario(text=bad)
    walk = build_walk_diagram(s)
    station = walk.station
    assert list(station.platform_geometry_ids.values()) == ["step"]
    assert list(station.obstacle_geometry_ids.values()) == ["box", "post"]
    inspector = station.scene_graph.model_inspector()
    (g_step,), (g_post,) = station.platform_geometry_ids, [
        g for g, name in station.obstacle_geometry_ids.items() if name == "post"]
    step, post = inspector.GetShape(g_step), inspector.GetShape(g_post)
    assert type(step).__name__ == "Box" and np.allclose(step.size(), [0.4, 0.2, 0.15])
    assert type(post).__name__ == "Cylinder" and (post.radius(), post.length()) == (0.06, 0.6)
    np.testing.assert_allclose(inspector.GetPoseInFrame(g_step).translation(), [1.0, 0.5, 0.075])
    np.testing.assert_allclose(inspector.GetPoseInFrame(g_step).rotation().matrix()[:2, 0],
                               [0.0, 1.0], atol=1e-12)
    world = walk.plant.GetBodyFrameIdOrThrow(walk.plant.world_body().index())
    visual = {inspector.GetName(g) for g in inspector.GetGeometries(world, Role.kIllustration)}
    assert {"step", "post", "box"} <= visual
    colour = {inspector.GetName(g): inspector.GetIllustrationProperties(g).GetProperty(
        "phong", "diffuse").rgba for g in inspector.GetGeometries(world, Role.kIllustration)}
    np.testing.assert_allclose(colour["step"], PLATFORM_RGBA)
    np.testing.assert_allclose(colour["post"], OBSTACLE_RGBA)
    env = walk.environment
    assert [o.id for o in env.obstacles] == [0, "cylinders[0]", "platforms[0].sides"]
    assert [x.id for x in env.surfaces] == ["platforms[0]"]
    # Scenery where the robot starts: a platform under its right foot, a cylinder at its left.
    for scenery, body in (
            ("platforms: [{center_m: [0.0, -0.1, 0.05], size_m: [0.3, 0.2, 0.1]}]",
             "right_foot"),
            ("cylinders: [{center_m: [0.0, 0.1, 0.3], radius_m: 0.05, height_m: 0.6}]",
             "left_")):
        with pytest.raises(ScenarioError, match=f"overlaps the robot's {body}"):
            build_walk_diagram(load_scenario(DIAGRAMS_DIR / "walk.yaml",
                                             text=f"{{{scenery}}}"))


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
    assert "error: imu.latency_s must be >= 0" in out.stderr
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

    from lola.experiment import simulate
    from lola.evaluation.walking import walk_report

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
