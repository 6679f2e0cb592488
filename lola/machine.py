"""What a timing was measured on: the machine, its load and its speed at the moment."""

import math
import os
from pathlib import Path
import time

import numpy as np


def python_speed_index_s(n: int = 3_000_000, repeats: int = 3) -> float:
    """Best-of-``repeats`` wall time [s] of a pure-Python loop of ``n`` additions to a local
    variable: a rough index of this machine's single-core speed at the moment, to compare
    timings measured on different machines (the same loop at module level, with a global
    variable, takes about twice as long)."""
    best = math.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        acc = 0
        for i in range(n):
            acc += i
        best = min(best, time.perf_counter() - t0)
    return best


def _distribution_version(name: str) -> str:
    """The installed version of the distribution ``name`` (pydrake has no __version__)."""
    from importlib import metadata

    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return "unknown"


def machine_info(speed_index: bool = True) -> dict:
    """What the timings were measured on: CPU model, CPUs available, load average, versions
    and (``speed_index``) :func:`python_speed_index_s`."""
    import os
    import platform

    import numba

    cpu = platform.processor()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    try:
        n_cpu = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        n_cpu = None
    try:
        load = list(os.getloadavg())
    except (AttributeError, OSError):
        load = None
    info = {"cpu": cpu, "cpus_available": n_cpu, "load_average": load,
            "python": platform.python_version(), "numpy": np.__version__,
            "numba": numba.__version__, "drake": _distribution_version("drake"),
            "platform": platform.platform()}
    if speed_index:
        info["python_loop_3M_additions_s"] = python_speed_index_s()
    return info


def cpu_steal_s() -> float | None:
    """CPU time the hypervisor has taken from this machine's CPUs since boot, summed over
    them [s] (the ``steal`` column of /proc/stat; None where there is none). The
    difference over a run says how much of its wall time the host kept."""
    try:
        fields = Path("/proc/stat").read_text().split("\n", 1)[0].split()
        return int(fields[8]) / os.sysconf("SC_CLK_TCK")
    except (OSError, IndexError, ValueError, AttributeError):
        return None
