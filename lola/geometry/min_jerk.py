"""Minimum-jerk (quintic) blends: the swing foot's profiles (``lola.planning.swing``) and the
paths of obstacles that move (``lola.world.obstacle_motion``)."""

from __future__ import annotations

import numpy as np

__all__ = ["blend", "min_jerk"]


def min_jerk(s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Quintic blend h(s) = 10 s^3 - 15 s^4 + 6 s^5 and its first two derivatives in s.

    s is clipped to [0, 1]; h(0) = 0, h(1) = 1, h' = h'' = 0 at both ends.
    """
    s = np.clip(np.asarray(s, dtype=float), 0.0, 1.0)
    s2 = s * s
    s3 = s2 * s
    h = s3 * (10.0 - 15.0 * s + 6.0 * s2)
    dh = 30.0 * s2 * (1.0 - 2.0 * s + s2)
    ddh = 60.0 * s * (1.0 - 3.0 * s + 2.0 * s2)
    return h, dh, ddh


def blend(t_s: np.ndarray, t_start_s: float, duration_s: float, a, b):
    """Minimum-jerk blend from value(s) a to b over [t_start_s, t_start_s + duration_s].

    a, b: scalars or (k,) arrays. Returns value, first and second time derivative,
    each (n,) or (n, k); constant a before and b after the interval.
    """
    if duration_s <= 0.0:
        raise ValueError(f"blend: duration_s must be positive, got {duration_s}")
    t = np.asarray(t_s, dtype=float)
    h, dh, ddh = min_jerk((t - t_start_s) / duration_s)
    a = np.asarray(a, dtype=float)
    d = np.asarray(b, dtype=float) - a
    if d.ndim == 0:
        return a + d * h, d * dh / duration_s, d * ddh / duration_s**2
    return (
        a + h[:, None] * d,
        (dh / duration_s)[:, None] * d,
        (ddh / duration_s**2)[:, None] * d,
    )
