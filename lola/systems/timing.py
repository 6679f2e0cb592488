"""Wall-clock timing of system callbacks, for the report's ``timing_us``."""

from __future__ import annotations

import functools
import time
from collections import defaultdict

import numpy as np


class TimingRegistry:
    """Collects callback durations per system name (microseconds)."""

    def __init__(self) -> None:
        self._samples: dict[str, list[float]] = defaultdict(list)

    def record(self, name: str, duration_us: float) -> None:
        self._samples[name].append(duration_us)

    def clear(self) -> None:
        self._samples.clear()

    def summary(self) -> dict[str, dict[str, float]]:
        """{name: {"avg", "p99", "max", "count"}} in microseconds."""
        out = {}
        for name, values in sorted(self._samples.items()):
            a = np.asarray(values)
            out[name] = {"avg": float(a.mean()), "p99": float(np.percentile(a, 99)),
                         "max": float(a.max()), "count": int(a.size)}
        return out


#: The process-wide registry the systems report to.
TIMING = TimingRegistry()


def timed(name: str):
    """Decorator: record each call's duration under ``name``."""

    def wrap(fn):
        @functools.wraps(fn)
        def inner(*args, **kwargs):
            t0 = time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                TIMING.record(name, (time.perf_counter() - t0) * 1e6)

        return inner

    return wrap
