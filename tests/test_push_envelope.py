"""The LIPM bound of experiments/push_envelope.py: how much step-length adaptation can at
most widen the push envelope, as a function of the time between push and touch-down."""

from __future__ import annotations

import importlib.util
import math
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def envelope():
    spec = importlib.util.spec_from_file_location(
        "push_envelope", REPO / "experiments" / "push_envelope.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    return mod


def test_lipm_bound_single_touchdown(envelope):
    # one touch-down 0.5 s after the push's middle: 1 + dL / reach * exp(-omega 0.5)
    omega = math.sqrt(9.81 / 0.9)
    gain = envelope.lipm_step_gain(1.0, [1.55], 0.25, 0.1, 0.9)
    assert gain == pytest.approx(1.0 + 2.5 * math.exp(-omega * 0.5), rel=1e-12)


def test_lipm_bound_grows_as_the_push_nears_a_touchdown(envelope):
    touchdowns = [1.0, 1.8, 2.6, 3.4]
    gains = [envelope.lipm_step_gain(t, touchdowns, 0.25, 0.115, 0.9)
             for t in (1.0, 1.2, 1.4, 1.55)]
    assert all(a < b for a, b in zip(gains, gains[1:]))
    # a touch-down within the reaction time after the push's end does not count
    late = envelope.lipm_step_gain(1.75, touchdowns, 0.25, 0.115, 0.9, reaction_s=0.1)
    assert late < envelope.lipm_step_gain(1.55, touchdowns, 0.25, 0.115, 0.9)
    # nothing after the push: no gain
    assert envelope.lipm_step_gain(5.0, touchdowns, 0.25, 0.115, 0.9) == 1.0


def test_plan_facts_of_the_push_scenario(envelope):
    import argparse
    facts = envelope.plan_facts(argparse.Namespace(scenario_text=""))
    # walking in place, 0.8 s steps: step 4 lands at the default push time (5 s)
    assert any(abs(t - 5.0) < 1e-9 for t in facts["touchdowns_s"])
    assert facts["delta_L_x_max_m"] == pytest.approx(0.25)
    assert 55.0 <= facts["mass_kg"] <= 65.0
    assert facts["push_duration_s"] == pytest.approx(0.1)


def test_the_scan_reports_the_envelope_below_the_first_fall(envelope):
    recovered = {20.0: True, 22.0: True, 24.0: False, 26.0: True, 28.0: False}
    trials = [{"impulse_Ns": i, "recovered": ok} for i, ok in sorted(recovered.items())]
    r = envelope.scan_result("projected", 0.0, 5.35, trials)
    assert r["recovered_Ns"] == 22.0 and r["failed_Ns"] == 24.0
    assert r["largest_recovered_Ns"] == 26.0
    assert [t["impulse_Ns"] for t in r["trials"]] == sorted(recovered)


@pytest.mark.parametrize("flags", [["--workers", "0"], ["--low", "30", "--high", "20"],
                                   ["--iterations", "-1"], ["--modes", "fly"],
                                   ["--directions", "nan"], ["--impulses", "-5"],
                                   ["--after", "0"]])
def test_arguments_no_run_could_use_are_rejected_before_any_run(envelope, flags, capsys):
    with pytest.raises(SystemExit) as exit_info:
        envelope.main(flags)
    assert exit_info.value.code == 2
    assert "error:" in capsys.readouterr().err
