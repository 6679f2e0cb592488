"""The tick's anatomy from a timeline (lola.systems.timing), and a short run of
experiments/speed/tick_profile.py."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from lola.systems.timing import tick_anatomy

REPO = Path(__file__).resolve().parents[1]

MAIN, WORKER = 1, 2


def _timeline():
    """Three ticks of 1 ms: IMU 40 us, foot sensors 60 us, local control's update 100 us
    (in the last tick with a cycle of 80 us computed inside it), the worker's cycle 500 us
    per tick."""
    calls = []
    for k in range(3):
        t = k * 1e-3
        calls += [("imu", MAIN, t, t + 40e-6), ("foot_force_sensors", MAIN, t + 50e-6,
                                                 t + 110e-6),
                  ("local_control_update", MAIN, t + 120e-6, t + 220e-6),
                  ("local_control", WORKER, t + 300e-6, t + 800e-6)]
        if k == 2:
            calls.append(("local_control", MAIN, t + 130e-6, t + 210e-6))
    calls.append(("imu", MAIN, 3e-3, 3e-3 + 40e-6))
    return calls


def test_tick_anatomy_splits_the_tick():
    a = tick_anatomy(_timeline(), MAIN)
    assert a["ticks"] == 3
    assert a["tick_us"]["median"] == pytest.approx(1000.0)
    m = a["main_thread_us_per_tick"]
    assert m["imu"]["mean"] == pytest.approx(40.0)
    assert m["foot_force_sensors"]["mean"] == pytest.approx(60.0)
    # the cycle inside the update is not counted twice
    assert m["local_control_update"]["mean"] == pytest.approx(100.0)
    assert "local_control" not in m
    assert a["between_callbacks_us"]["mean"] == pytest.approx(800.0)
    assert a["worker_cycle_us"]["median"] == pytest.approx(500.0)
    assert a["cycles_recomputed_on_main_thread"] == 1


def test_tick_anatomy_leaves_out_ticks_that_overlap_an_excluded_interval():
    calls = _timeline()
    a = tick_anatomy(calls, MAIN, exclude=[(1.5e-3, 1.6e-3)])  # inside the second tick
    assert a["ticks"] == 2
    assert a["main_thread_us_per_tick"]["local_control_update"]["mean"] == pytest.approx(100.0)
    assert tick_anatomy(calls, MAIN, exclude=[(5e-3, 6e-3)])["ticks"] == 3  # after the run


def test_tick_anatomy_needs_two_ticks():
    with pytest.raises(ValueError):
        tick_anatomy([("imu", MAIN, 0.0, 1e-5)], MAIN)


def test_tick_profile_writes_its_report(tmp_path):
    report = tmp_path / "tick.json"
    subprocess.run([sys.executable, str(REPO / "experiments" / "speed" / "tick_profile.py"), "--test",
                    "--report", str(report)], check=True, cwd=tmp_path, timeout=600)
    r = json.loads(report.read_text())
    assert 150 <= r["ticks"] <= 200  # 0.2 s of 1 ms ticks
    main = r["main_thread_us_per_tick"]
    for name in ("imu", "foot_force_sensors", "joint_encoders", "local_control_update",
                 "local_control_prepare"):
        assert main[name]["median"] > 0.0
    assert r["between_callbacks_us"]["median"] > 0.0 and r["worker_cycle_us"]["median"] > 0.0
    # 50 plant steps alone after each 0.1 s of the 0.2 s recorded
    assert r["plant_step_alone_us"]["steps"] == 100
    assert 0.0 < r["plant_step_alone_us"]["median"] < r["tick_us"]["mean"] * 10
    # the overhead keys: the median tick beyond the plant's step alone, both as measured
    assert r["tick_median_us"] == r["tick_us"]["median"]
    assert r["plant_alone_median_us"] == r["plant_step_alone_us"]["median"]
    assert r["overhead_us"] == pytest.approx(r["tick_median_us"] - r["plant_alone_median_us"])
