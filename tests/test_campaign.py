"""Campaigns on Dask (lola.evaluation.campaign): every run once in the results file, also
after a kill -9 in the middle and a restart; a torn last line repaired; another
campaign's file refused."""

import json
import os
from pathlib import Path
import signal
import subprocess
import sys
import textwrap
import time

import pytest

from lola.evaluation.campaign import CampaignError, read_results, run_campaign

#: A campaign of 16 runs of 0.3 s each on two workers, in its own process.
SCRIPT = textwrap.dedent("""
    import sys, time
    from lola.evaluation.campaign import run_campaign

    def square(k):
        time.sleep(0.3)
        return {"value": k * k, "pid_note": "worker"}

    if __name__ == "__main__":  # the workers' processes import this file again
        tasks = {f"r{k:02d}": k for k in range(16)}
        run_campaign(tasks, square, sys.argv[1], campaign={"name": "squares"}, workers=2,
                     progress=False)
""")


def _lines(path: Path) -> list[dict]:
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def test_a_campaign_killed_with_sigkill_and_started_again_has_every_run_once(tmp_path):
    results = tmp_path / "runs.jsonl"
    script = tmp_path / "campaign.py"
    script.write_text(SCRIPT)
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen([sys.executable, str(script), str(results)], env=env,
                            start_new_session=True, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120.0
    while time.monotonic() < deadline:
        if results.exists() and len(results.read_text().splitlines()) >= 5:
            break
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)  # the campaign, its scheduler and its workers
    proc.wait(timeout=30)
    before = results.read_text().splitlines() if results.exists() else []
    assert 5 <= len(before) < 16, "the kill came too late or too early to test a resume"
    # started again: only the missing runs are run, none twice, all there
    subprocess.run([sys.executable, str(script), str(results)], env=env, check=True,
                   timeout=300, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    lines = _lines(results)
    ids = [r["run_id"] for r in lines]
    assert sorted(ids) == [f"r{k:02d}" for k in range(16)]  # each exactly once
    assert all(r["value"] == int(r["run_id"][1:]) ** 2 for r in lines)
    assert all(r["campaign"] == {"name": "squares"} for r in lines)
    # the runs recorded before the kill were kept as they were, not run again
    complete = [line for line in before if line.endswith("}")]  # a torn one is dropped
    assert results.read_text().splitlines()[:len(complete)] == complete


def test_a_torn_last_line_is_removed_and_that_run_done_again(tmp_path):
    results = tmp_path / "runs.jsonl"
    results.write_text('{"run_id": "a", "campaign": {}, "value": 1}\n'
                       '{"run_id": "b", "campaign": {}, "val')  # cut by a kill
    assert set(read_results(results)) == {"a"}
    assert results.read_text().endswith("}\n")  # repaired in the file
    def double(x):
        return {"value": 2 * x}

    out = run_campaign({"a": 1, "b": 5, "c": 7}, double, results, scheduler=None,
                       workers=1, progress=False)
    # "a" read from the file (run again it would be 2), "b" and "c" run
    assert {k: v["value"] for k, v in out.items()} == {"a": 1, "b": 10, "c": 14}
    ids = [r["run_id"] for r in _lines(results)]
    assert ids[0] == "a" and sorted(ids[1:]) == ["b", "c"]


def test_a_failing_run_is_recorded_with_its_error_and_not_run_again(tmp_path):
    results = tmp_path / "runs.jsonl"

    def fragile(x):
        if x < 0:
            raise ValueError("negative input")
        return {"value": x}

    out = run_campaign({"ok": 1, "bad": -1}, fragile, results, workers=1, progress=False)
    assert out["ok"]["value"] == 1
    assert out["bad"]["error"] == "ValueError: negative input"
    again = run_campaign({"ok": 1, "bad": -1}, fragile, results, workers=1,
                         progress=False)  # nothing to run: no cluster started
    assert again == out and len(_lines(results)) == 2


def test_another_campaigns_file_or_a_bad_line_is_refused(tmp_path):
    results = tmp_path / "runs.jsonl"
    results.write_text('{"run_id": "a", "campaign": {"obstacles": 10}, "value": 1}\n')
    with pytest.raises(CampaignError, match="another campaign"):
        read_results(results, {"obstacles": 5})
    results.write_text('{"run_id": "a"}\n{"run_id": "a"}\n')
    with pytest.raises(CampaignError, match="recorded twice"):
        read_results(results)
    results.write_text('not json\n')
    with pytest.raises(CampaignError, match="not a JSON line"):
        read_results(results)
