"""Campaigns of independent runs on Dask (``dask.distributed``), resumable from their
results file.

A campaign is a mapping ``run_id -> task`` and a function ``run(task) -> dict``. The runs
go to a Dask cluster: a ``LocalCluster`` of one single-threaded worker process per core by
default, or the scheduler at ``scheduler`` (``tcp://host:8786``). Each finished run is
appended at once to the results file as one JSON line (``run_id``, ``campaign``: the
campaign's identity, then the run's own fields), flushed and synced by this process
alone, so that a campaign killed at any moment (even ``kill -9``) loses at most the runs
in flight and never writes one twice. Started again with the same file, it reads the
lines first (a torn last line, cut by the kill, is removed), skips the runs done and runs
the rest. A run that raises is recorded with its ``error`` (and counts as done). A
results file of another campaign (another identity) is refused: a campaign resumes only
what it started.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
import json
import logging
import os
from pathlib import Path
import sys
import time
import traceback
from typing import Any

__all__ = ["CampaignError", "read_results", "run_campaign"]

_log = logging.getLogger(__name__)


class CampaignError(ValueError):
    """A results file that cannot be resumed (another campaign's, or unreadable)."""


def read_results(path: Path, campaign: Mapping[str, Any] | None = None) -> dict[str, dict]:
    """The runs recorded in the JSON-lines file ``path`` by run_id (empty if it does not
    exist). A last line without its newline (a write cut by a kill) is removed from the
    file (logged). CampaignError for a line that is not a JSON object with a ``run_id``,
    for a run_id recorded twice, or, with ``campaign`` given, for a line of another
    campaign."""
    path = Path(path)
    if not path.exists():
        return {}
    data = path.read_bytes()
    if data and not data.endswith(b"\n"):
        cut = data.rfind(b"\n") + 1
        _log.warning("%s: its last line is incomplete (%d bytes, a write cut short); "
                     "removed, that run is run again", path, len(data) - cut)
        with open(path, "r+b") as f:
            f.truncate(cut)
            f.flush()
            os.fsync(f.fileno())
        data = data[:cut]
    runs: dict[str, dict] = {}
    for n, line in enumerate(data.decode().splitlines(), start=1):
        if not line.strip():
            continue
        try:
            record = json.loads(line)
        except json.JSONDecodeError as err:
            raise CampaignError(f"{path}:{n}: not a JSON line ({err})") from None
        if not isinstance(record, dict) or not isinstance(record.get("run_id"), str):
            raise CampaignError(f"{path}:{n}: a run's line needs a string run_id")
        if campaign is not None and record.get("campaign") != dict(campaign):
            raise CampaignError(
                f"{path}:{n}: a run of another campaign ({record.get('campaign')!r}, this "
                f"one is {dict(campaign)!r}); use another results file")
        if record["run_id"] in runs:
            raise CampaignError(f"{path}:{n}: run {record['run_id']!r} recorded twice")
        runs[record["run_id"]] = record
    return runs


def _plain(x: Any) -> Any:
    """JSON for numpy's scalars and arrays (json.dumps's default)."""
    if hasattr(x, "tolist"):
        return x.tolist()
    raise TypeError(f"{type(x).__name__} is not JSON-able")


def _guarded(run: Callable[[Any], dict], task: Any) -> dict:
    """run(task), or {"error": ...} with the traceback's last lines if it raises."""
    try:
        out = run(task)
    except Exception as err:  # noqa: BLE001 (a run's failure is its result)
        return {"error": f"{type(err).__name__}: {err}",
                "traceback": traceback.format_exc(limit=-3)}
    if not isinstance(out, dict):
        return {"error": f"the run returned {type(out).__name__}, not a dict"}
    return out


class _Progress:
    """A one-line progress bar on stderr: done of total, the last run, elapsed time."""

    def __init__(self, total: int, done: int, enabled: bool) -> None:
        self.total, self.done, self.enabled = total, done, enabled
        self.t0 = time.perf_counter()

    def step(self, run_id: str) -> None:
        self.done += 1
        if not self.enabled:
            return
        width = 30
        filled = int(round(width * self.done / max(self.total, 1)))
        sys.stderr.write(f"\r[{'#' * filled}{'.' * (width - filled)}] {self.done}/"
                         f"{self.total} ({run_id}, {time.perf_counter() - self.t0:.0f} s)")
        if self.done >= self.total:
            sys.stderr.write("\n")
        sys.stderr.flush()


def _client(scheduler: str | None, workers: int | None):
    """A Dask client: of the scheduler at ``scheduler``, else of a new LocalCluster with
    ``workers`` single-threaded worker processes (default: one per core)."""
    from dask.distributed import Client, LocalCluster

    if scheduler:
        return Client(scheduler), None
    n = workers if workers is not None else (os.cpu_count() or 1)
    if not (isinstance(n, int) and n >= 1):
        raise ValueError(f"workers must be an int >= 1, got {workers!r}")
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                           dashboard_address=None, silence_logs=logging.ERROR)
    return Client(cluster), cluster


def run_campaign(tasks: Mapping[str, Any], run: Callable[[Any], dict], results: Path, *,
                 campaign: Mapping[str, Any] | None = None, scheduler: str | None = None,
                 workers: int | None = None, progress: bool = True,
                 on_result: Callable[[dict], None] | None = None) -> dict[str, dict]:
    """Run ``run(task)`` for every ``run_id -> task`` of ``tasks`` not yet in the JSON-lines
    file ``results`` on Dask (see the module docstring); each result is appended as it
    comes, with its ``run_id`` and ``campaign`` (the campaign's identity: JSON-able, the
    same for every line of a file). ``on_result`` sees each new record. Returns every
    record of the campaign's runs by run_id (those read and those run)."""
    results = Path(results)
    ident = dict(campaign or {})
    done = read_results(results, ident)
    todo = [rid for rid in tasks if rid not in done]
    bar = _Progress(len(tasks), len(tasks) - len(todo), progress and bool(todo))
    if not todo:
        return {rid: done[rid] for rid in tasks if rid in done}
    from dask.distributed import as_completed

    results.parent.mkdir(parents=True, exist_ok=True)
    client, cluster = _client(scheduler, workers)
    try:
        futures = {client.submit(_guarded, run, tasks[rid], key=f"run-{rid}-{os.getpid()}",
                                 pure=False): rid for rid in todo}
        with open(results, "a", encoding="utf-8") as f:
            for future in as_completed(futures):
                rid = futures[future]
                record = {"run_id": rid, "campaign": ident, **future.result()}
                f.write(json.dumps(record, default=_plain) + "\n")
                f.flush()
                os.fsync(f.fileno())
                done[rid] = record
                bar.step(rid)
                if on_result is not None:
                    on_result(record)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    return {rid: done[rid] for rid in tasks if rid in done}
