"""experiments/perception_check.py and its evaluation (lola.evaluation.perception): the
true geometry's distances and normals, and a short standing run's report against the
scenario's true obstacles and platform."""

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from lola.evaluation.perception import TrueObject, rounded_box_volume_m3

REPO = Path(__file__).resolve().parent.parent


def test_a_boxs_and_a_cylinders_distances_and_normals():
    box = TrueObject("b", "box", np.array([1.0, 2.0, 0.5]), np.array([0.4, 0.2, 1.0]),
                     math.radians(90.0))
    # turned by 90 deg: its local x along W's y
    on_faces = np.array([[1.0, 2.2, 0.5], [1.1, 2.0, 0.5], [1.0, 2.0, 1.0]])
    np.testing.assert_allclose(box.distance(on_faces), 0.0, atol=1e-12)
    np.testing.assert_allclose(box.normals(on_faces), [[0, 1, 0], [1, 0, 0], [0, 0, 1]],
                               atol=1e-12)
    assert box.distance(np.array([[1.0, 2.5, 0.5]]))[0] == pytest.approx(0.3)
    post = TrueObject("c", "cylinder", np.array([0.0, 0.0, 0.5]), radius_m=0.1, height_m=1.0)
    pts = np.array([[0.1, 0.0, 0.3], [0.0, -0.1, 0.7], [0.02, 0.0, 1.0]])
    np.testing.assert_allclose(post.distance(pts), 0.0, atol=1e-12)
    np.testing.assert_allclose(post.normals(pts), [[1, 0, 0], [0, -1, 0], [0, 0, 1]],
                               atol=1e-12)
    # a rounded box of radius 0 is the box; of a radius r, more than the box grown by r's
    # faces and less than the bounding box grown by r
    assert rounded_box_volume_m3([1, 2, 3], 0.0) == pytest.approx(6.0)
    v = rounded_box_volume_m3([1, 2, 3], 0.1)
    assert 6.0 + 0.2 * (2 + 6 + 3) < v < 1.2 * 2.2 * 3.2


def test_a_short_standing_check_reports_a_conservative_model(tmp_path):
    report = tmp_path / "r.json"
    out = subprocess.run([sys.executable, str(REPO / "experiments" / "perception_check.py"),
                          "--no-meshcat", "--test", "--report", str(report)],
                         capture_output=True, text=True, timeout=600, cwd=REPO)
    assert out.returncode == 0, out.stderr[-2000:]
    r = json.loads(report.read_text())
    assert r["frames"] >= 10
    assert set(r["timing_ms"]) == {"pipeline", "render"}
    assert r["camera"]["width"] == 320 and len(r["camera"]["X_WC"]) == 4
    s = r["summary"]
    assert s["min_coverage"] >= 0.99 and s["false_obstacles"] == [] and s["missed"] == []
    assert s["surface_corner_error_m"]["max"] <= 0.02
    assert s["camera_pose_error_m"]["max"] < 0.005
    # every seen object in the model: six obstacles' SSVs (a platform's side walls
    # among them) and the platform's top
    assert len(r["detected_surfaces"]) == 1
    kinds = {ssv["kind"] for o in r["detected_obstacles"] for ssv in o["ssvs"]}
    assert kinds == {"triangle"}
    assert len(r["detected_obstacles"]) == 7
