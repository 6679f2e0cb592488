"""Compare the simulation's speed of this checkout with another git revision, in one process.

Usage: python experiments/speed/compare_speed.py --rev REV [--scenario FILE] [--start S]
                                           [--end S] [--chunk S] [--report FILE] [--test]

The host's speed drifts by more than most changes gain, within minutes (docs/performance.md),
so runs one after the other mislead. This script loads REV's ``lola`` package beside this
checkout's (``git archive`` into a cache directory, the package renamed ``lola_rev`` in its
import statements), builds the scenario's diagram with each, runs both to ``--start``,
then advances them in turn by ``--chunk`` of simulated time up to ``--end``, swapping which
goes first at every chunk, and sums each one's wall time. Prints both real-time factors,
how many chunks this checkout was faster in, and whether the two plant states are equal
at the end (bit for bit); writes the numbers as JSON.

REV's numba kernels compile on its first use (they are cached with the extracted tree in
``~/.cache/lola/compare_speed/<commit>``), so run a comparison twice and read the second.
"""

from __future__ import annotations

import argparse
import importlib.util
import re
import shutil
import subprocess
import sys
import tarfile
import tempfile
import time
from io import BytesIO
from pathlib import Path

import numpy as np

from lola.experiment import collector_paused, write_json
from lola.machine import machine_info

REPO = Path(__file__).resolve().parents[2]

CACHE = Path.home() / ".cache" / "lola" / "compare_speed"
PACKAGE = "lola_rev"
_IMPORT = re.compile(r"^(\s*)(from|import) lola(?=[. ]|$)", re.M)


def resolve(rev: str) -> str:
    """The commit hash of ``rev`` in this checkout (ValueError if git does not know it)."""
    try:
        out = subprocess.run(["git", "-C", str(REPO), "rev-parse", "--verify",
                              f"{rev}^{{commit}}"], capture_output=True, text=True)
    except FileNotFoundError:
        raise ValueError("git is not installed") from None
    if out.returncode != 0:
        raise ValueError(f"git does not know revision {rev!r}: {out.stderr.strip()}")
    return out.stdout.strip()


def _cache_root() -> Path:
    """``CACHE``, or a folder in the system's temporary directory where the home directory
    cannot be written."""
    try:
        CACHE.mkdir(parents=True, exist_ok=True)
        return CACHE
    except OSError:
        return Path(tempfile.gettempdir()) / "lola_compare_speed"


def extract(commit: str) -> Path:
    """A directory holding ``commit``'s package as ``lola_rev`` and its ``models/``."""
    cache = _cache_root()
    root = cache / commit
    if (root / PACKAGE / "__init__.py").exists():
        return root
    data = subprocess.run(["git", "-C", str(REPO), "archive", "--format=tar", commit, "lola",
                           "models"], capture_output=True, check=True).stdout
    cache.mkdir(parents=True, exist_ok=True)
    work = Path(tempfile.mkdtemp(dir=cache))  # renamed into place only when complete
    with tarfile.open(fileobj=BytesIO(data)) as tar:
        tar.extractall(work, filter="data")
    (work / "lola").rename(work / PACKAGE)
    for path in (work / PACKAGE).rglob("*.py"):
        path.write_text(_IMPORT.sub(rf"\1\2 {PACKAGE}", path.read_text()))
    try:
        work.rename(root)
    except OSError:  # another run put it there first
        shutil.rmtree(work, ignore_errors=True)
    return root


def import_package(name: str, root: Path):
    """Import the package directory ``root/name`` as ``name`` (its submodules found
    there), without putting ``root`` on the module search path."""
    spec = importlib.util.spec_from_file_location(
        name, root / name / "__init__.py", submodule_search_locations=[str(root / name)])
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


def build(package: str, scenario: Path):
    diagram = importlib.import_module(f"{package}.diagram")
    experiment = importlib.import_module(f"{package}.experiment")
    try:  # the scenario's own module (older revisions load it from the diagram's)
        load_scenario = importlib.import_module(f"{package}.scenario").load_scenario
    except ModuleNotFoundError:
        load_scenario = diagram.load_scenario
    walk = diagram.build_walk_diagram(load_scenario(scenario))
    return walk, experiment.start_simulator(walk)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--rev", required=True, help="the git revision to compare with")
    ap.add_argument("--scenario", type=Path, default=REPO / "diagrams" / "walk.yaml")
    ap.add_argument("--start", type=float, default=1.0, help="simulated time before timing")
    ap.add_argument("--end", type=float, default=7.0, help="simulated time at the end")
    ap.add_argument("--chunk", type=float, default=0.25, help="simulated time per turn")
    ap.add_argument("--report", type=Path, help="write the numbers as JSON here")
    ap.add_argument("--test", action="store_true", help="a short run (0.2 s, then 0.2 s)")
    args = ap.parse_args()
    start, end, chunk = (0.2, 0.4, 0.1) if args.test else (args.start, args.end, args.chunk)
    if not (0.0 <= start < end and chunk > 0.0):
        ap.error("need 0 <= --start < --end and --chunk > 0")
    try:
        commit = resolve(args.rev)
    except ValueError as err:
        ap.error(str(err))
    import_package(PACKAGE, extract(commit))
    sims = {"rev": build(PACKAGE, args.scenario), "this": build("lola", args.scenario)}
    for _, simulator in sims.values():
        simulator.AdvanceTo(start)
    wall = {"rev": 0.0, "this": 0.0}
    faster = chunks = 0
    order = ["rev", "this"]
    with collector_paused():
        t = start
        while t < end - 1e-9:
            t = min(end, t + chunk)
            dt = {}
            for name in order:
                t0 = time.perf_counter()
                sims[name][1].AdvanceTo(t)
                dt[name] = time.perf_counter() - t0
                wall[name] += dt[name]
            faster += dt["this"] < dt["rev"]
            chunks += 1
            order.reverse()
    states = [walk.plant.GetPositionsAndVelocities(walk.plant.GetMyContextFromRoot(
        simulator.get_context())) for walk, simulator in sims.values()]
    out = {"machine": machine_info(), "rev": args.rev, "commit": commit,
           "scenario": str(args.scenario), "start_s": start, "end_s": end, "chunk_s": chunk,
           "real_time_factor": {n: (end - start) / wall[n] for n in wall},
           "chunks": chunks, "this_faster_in_chunks": faster,
           "plant_states_equal": bool(np.array_equal(states[0], states[1]))}
    rtf = out["real_time_factor"]
    print(f"{args.rev} ({commit[:8]}): real-time factor {rtf['rev']:.3f}; this checkout: "
          f"{rtf['this']:.3f}; this checkout faster in {faster} of {chunks} chunks; plant "
          f"states {'equal' if out['plant_states_equal'] else 'different'} at t = {end:g} s")
    if args.report:
        write_json(args.report, out)


if __name__ == "__main__":
    main()
