"""experiments/speed/compare_speed.py (this checkout against a git revision, in one process) and
the machine facts every benchmark report carries."""

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from lola.machine import machine_info

REPO = Path(__file__).resolve().parents[1]


def test_machine_info_names_the_installed_drake():
    info = machine_info(speed_index=False)
    assert info["drake"] != "unknown" and info["drake"][0].isdigit()
    assert info["cpus_available"] >= 1


def _git_head():
    if shutil.which("git") is None:
        return None
    out = subprocess.run(["git", "-C", str(REPO), "rev-parse", "HEAD"], capture_output=True,
                         text=True)
    return out.stdout.strip() if out.returncode == 0 else None


@pytest.mark.skipif(_git_head() is None, reason="needs a git checkout")
def test_compare_speed_against_head_runs_both_and_finds_the_same_states(tmp_path):
    """HEAD against this checkout: both real-time factors, and the same plant state at the
    end when the working tree's simulation code is HEAD's."""
    report = tmp_path / "cmp.json"
    subprocess.run([sys.executable, str(REPO / "experiments" / "speed" / "compare_speed.py"), "--rev",
                    "HEAD", "--test", "--report", str(report)], check=True, cwd=tmp_path,
                   timeout=900)
    r = json.loads(report.read_text())
    assert r["commit"] == _git_head()
    assert r["chunks"] == 2 and 0 <= r["this_faster_in_chunks"] <= 2
    assert r["real_time_factor"]["rev"] > 0.0 and r["real_time_factor"]["this"] > 0.0
    dirty = subprocess.run(["git", "-C", str(REPO), "status", "--porcelain", "lola"],
                           capture_output=True, text=True).stdout.strip()
    if not dirty:
        assert r["plant_states_equal"]


@pytest.mark.skipif(_git_head() is None, reason="needs a git checkout")
def test_compare_speed_rejects_an_unknown_revision(tmp_path):
    run = subprocess.run([sys.executable, str(REPO / "experiments" / "speed" / "compare_speed.py"),
                          "--rev", "no-such-revision-xyz", "--test"], cwd=tmp_path,
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 2 and "no-such-revision-xyz" in run.stderr
