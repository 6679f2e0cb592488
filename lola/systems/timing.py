"""Wall-clock timing of system callbacks, for the report's ``timing_us``, and the tick's
anatomy from a timeline of them (experiments/speed/tick_profile.py)."""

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
        #: time.perf_counter]) of each timed call, for experiments/speed/tick_profile.py.
        self.timeline: list | None = None

    def record(self, name: str, duration_us: float) -> None:
        self._samples[name].append(duration_us)

    def samples(self, name: str) -> list[float]:
        """The list ``name``'s durations go to; it stays the same list across ``clear``."""
        return self._samples[name]

    def clear(self) -> None:
        for values in self._samples.values():
            values.clear()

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
            if not values:
                continue
            a = np.asarray(values)
            out[name] = {"avg": float(a.mean()), "p99": float(np.percentile(a, 99)),
                         "max": float(a.max()), "count": int(a.size)}
        return out


#: The process-wide registry the systems report to.
TIMING = TimingRegistry()


def timed(name: str):
    """Decorator: record each call's duration under ``name``."""

    def wrap(fn):
        append = TIMING.samples(name).append  # the callbacks run every tick: no lookups
        clock = time.perf_counter

        @functools.wraps(fn)
        def inner(*args, **kwargs):
            t0 = clock()
            try:
                return fn(*args, **kwargs)
            finally:
                t1 = clock()
                append((t1 - t0) * 1e6)
                if TIMING.timeline is not None:
                    TIMING.timeline.append((name, threading.get_ident(), t0, t1))

        return inner

    return wrap


def median_mean(values_us) -> dict:
    """{"median", "mean"} of ``values_us`` (empty: {})."""
    a = np.asarray(values_us, dtype=float)
    return {"median": float(np.median(a)), "mean": float(a.mean())} if a.size else {}


def tick_anatomy(calls: list, main_thread: int, exclude: list | None = None) -> dict:
    """Per-tick statistics of a timeline ``calls`` [(name, thread, start_s, end_s)] (as
    :meth:`TimingRegistry.stop_timeline` returns it): a tick runs from one ``imu`` call on
    ``main_thread`` to the next; a main-thread call inside another (a local-control cycle
    computed in the update) is counted once, in the outer one. The worker's cycles are the
    ``local_control`` calls on other threads. Ticks that overlap an interval of
    ``exclude`` [(start_s, end_s)] (time spent outside the simulation) are left out.
    Statistics in us (median, mean)."""
    exclude = exclude or []
    main = sorted((c for c in calls if c[1] == main_thread), key=lambda c: c[2])
    top = []  # main-thread calls not nested in another (a cycle computed in the update)
    for c in main:
        if top and c[3] <= top[-1][3]:
            continue
        top.append(c)
    imu = [c[2] for c in top if c[0] == "imu"]
    if len(imu) < 2:
        raise ValueError("tick_anatomy: fewer than two IMU samples recorded")
    names = sorted({c[0] for c in top})
    per_name = {n: [] for n in names}
    between = []
    ticks = []
    j = 0
    for k in range(len(imu) - 1):
        t0, t1 = imu[k], imu[k + 1]
        if any(a < t1 and b > t0 for a, b in exclude):
            continue
        sums = defaultdict(float)
        while j < len(top) and top[j][2] < t0:
            j += 1
        i = j
        while i < len(top) and top[i][2] < t1:
            sums[top[i][0]] += top[i][3] - top[i][2]
            i += 1
        tick = t1 - t0
        ticks.append(tick * 1e6)
        between.append((tick - sum(sums.values())) * 1e6)
        for name in names:
            per_name[name].append(sums.get(name, 0.0) * 1e6)
    worker = [(c[3] - c[2]) * 1e6 for c in calls
              if c[1] != main_thread and c[0] == "local_control"]
    return {
        "ticks": len(ticks),
        "tick_us": median_mean(ticks),
        "main_thread_us_per_tick": {n: median_mean(v) for n, v in per_name.items()},
        "between_callbacks_us": median_mean(between),
        "worker_cycle_us": median_mean(worker),
        "cycles_recomputed_on_main_thread": sum(
            1 for c in main if c[0] == "local_control"),
    }
