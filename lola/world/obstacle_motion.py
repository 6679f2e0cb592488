"""Obstacles that move (scenario ``obstacles[i].moves``): where a box is at a time.

A move starts at ``time_s`` and takes the box's centre horizontally to ``center_m`` in
``duration_s`` along a minimum-jerk blend (zero velocity and acceleration at both ends);
between moves the box stands. Its height and yaw do not change. The plant drives the box
along this path (a servo on two prismatic joints, ``lola.station``), and the scenario's
environment model E follows it (``lola.systems.environment.KnownEnvironment``).
"""

from dataclasses import dataclass, field
import math

import numpy as np

from lola.geometry.min_jerk import blend

__all__ = ["ObstacleMove", "center_at", "check_moves", "moving_until_s"]


@dataclass
class ObstacleMove:
    """From ``time_s`` [s], the box's centre moves to ``center_m`` [m] (its z unchanged)
    in ``duration_s`` [s]."""

    time_s: float = 0.0
    center_m: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    duration_s: float = 0.5


def check_moves(center_m, moves: list[ObstacleMove]) -> None:
    """Raise ValueError, naming the field, for moves the box cannot make: non-finite
    values, a height change, a duration <= 0, or a move that starts before the one before
    it has ended."""
    t_free = 0.0
    for k, m in enumerate(moves):
        where = f"moves[{k}]."
        if not (math.isfinite(m.time_s) and m.time_s >= t_free):
            raise ValueError(f"{where}time_s must be finite and not before the move before "
                             f"it ends ({t_free} s), got {m.time_s}")
        if not (math.isfinite(m.duration_s) and m.duration_s > 0.0):
            raise ValueError(f"{where}duration_s must be > 0, got {m.duration_s}")
        if len(m.center_m) != 3 or not all(math.isfinite(v) for v in m.center_m):
            raise ValueError(f"{where}center_m needs 3 finite values, got {m.center_m}")
        if abs(m.center_m[2] - center_m[2]) > 1e-9:
            raise ValueError(f"{where}center_m must keep the box's height z = {center_m[2]} "
                             f"(moves are horizontal), got {m.center_m[2]}")
        t_free = m.time_s + m.duration_s


def center_at(center_m, moves: list[ObstacleMove], t_s: float
              ) -> tuple[np.ndarray, np.ndarray]:
    """(centre [m], its velocity [m/s]) of a box that starts at ``center_m`` and makes
    ``moves``, at time t_s."""
    p = np.asarray(center_m, dtype=float).copy()
    v = np.zeros(3)
    for m in moves:
        if t_s < m.time_s:
            break
        goal = np.asarray(m.center_m, dtype=float)
        if t_s >= m.time_s + m.duration_s:
            p = goal
            continue
        value, rate, _ = blend(np.array([t_s]), m.time_s, m.duration_s, p, goal)
        return value[0], rate[0]
    return p, v


def moving_until_s(moves: list[ObstacleMove]) -> float:
    """When the last move ends [s] (0 without moves)."""
    return max((m.time_s + m.duration_s for m in moves), default=0.0)
