"""Wall-clock timing of system callbacks, for the report's ``timing_us``."""

from __future__ import annotations

import functools
import threading
import time
from collections import defaultdict

import numpy as np


class TimingRegistry:
    """Collects callback durations per system name (microseconds)."""

    def __init__(self) -> None:
        self._samples: dict[str, list[float]] = defaultdict(list)
        #: While a list (``start_timeline``): (name, thread id, start, end [s,
        #: time.perf_counter]) of each timed call, for experiments/tick_profile.py.
        self.timeline: list | None = None

    def record(self, name: str, duration_us: float) -> None:
        self._samples[name].append(duration_us)

    def clear(self) -> None:
        self._samples.clear()

    def start_timeline(self) -> None:
        """Record every timed call's start and end from now on (until ``stop_timeline``)."""
        self.timeline = []

    def stop_timeline(self) -> list:
        """The calls recorded since ``start_timeline``; recording stops."""
        out, self.timeline = self.timeline or [], None
        return out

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
                t1 = time.perf_counter()
                TIMING.record(name, (t1 - t0) * 1e6)
                if TIMING.timeline is not None:
                    TIMING.timeline.append((name, threading.get_ident(), t0, t1))

        return inner

    return wrap
