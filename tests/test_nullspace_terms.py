"""The IK's nullspace terms over a short straight walk (experiments/nullspace_terms.py
--test, 4 steps of 0.30 m with walk.yaml's walking parameters): each term, switched off
alone, makes its own metric worse."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent


@pytest.mark.slow
def test_each_nullspace_term_improves_its_metric(tmp_path):
    report = tmp_path / "nullspace_terms.json"
    subprocess.run([sys.executable, str(REPO / "experiments" / "nullspace_terms.py"), "--test",
                    "--report", str(report)], check=True, cwd=tmp_path, timeout=1200)
    pairs = json.loads(report.read_text())["pairs"]
    lim, col, mom = pairs["limits"], pairs["collision"], pairs["momentum"]
    # strictly: no joint sits at its software limit with the term on, and the margin is
    # smaller without it
    assert lim["on"] > 0.0 and lim["clamped_share_on"] == 0.0
    assert lim["on"] > lim["off"]
    assert col["on"] > col["off"]
    assert mom["on"] < mom["off"]
