"""experiments/speed/bench_plant.py: a short run writes its JSON; a non-SAP solver is refused."""

import json
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def test_bench_plant_writes_its_report(tmp_path):
    report = tmp_path / "plant.json"
    subprocess.run([sys.executable, str(REPO / "experiments" / "speed" / "bench_plant.py"), "--test",
                    "--approximations", "sap", "--report", str(report)],
                   check=True, cwd=tmp_path, timeout=600)
    r = json.loads(report.read_text())["plant"]["sap"]
    assert r["steps"] == 100 and r["wall_us_per_step"] > 0.0
    # standing on both feet: the five points of each of the four foot parts
    assert r["point_contacts"] == 20 and r["hydroelastic_contacts"] == 0


def test_bench_plant_refuses_a_solver_without_pd_actuators(tmp_path):
    done = subprocess.run([sys.executable, str(REPO / "experiments" / "speed" / "bench_plant.py"),
                           "--test", "--approximations", "tamsi"],
                          cwd=tmp_path, timeout=600, capture_output=True, text=True)
    assert done.returncode == 2 and "SAP" in done.stderr
