"""Quintic swing-foot modification (paper 5.3, eq. 2).

The foothold modification ``ΔL`` is blended into the ideal swing-foot trajectory by a
quintic polynomial ``Δr(t)`` that starts at the current modification state (position
``d0``, velocity ``v0``, acceleration ``a0`` at ``t0``) and ends at ``ΔL`` with zero
velocity and acceleration at the touch-down time ``t1``; after ``t1`` the modification
stays constant at ``ΔL``, before ``t0`` it is held at ``d0``.

With ``T = t1 - t0``, ``τ = t - t0`` and the remaining errors at ``t1`` of the quadratic
part ``c0 + c1 τ + c2 τ²`` (``c0 = d0, c1 = v0, c2 = a0 / 2``)::

    e_p = ΔL - d0 - v0 T - a0 T² / 2,   e_v = -v0 - a0 T,   e_a = -a0

the cubic, quartic and quintic coefficients are::

    c3 = (10 e_p - 4 e_v T + e_a T² / 2) / T³
    c4 = (-15 e_p + 7 e_v T - e_a T²) / T⁴
    c5 = (6 e_p - 3 e_v T + e_a T² / 2) / T⁵

The polynomial is linear in ``ΔL``: ``Δr(t; ΔL) = Δr(t; 0) + ΔL β(t)`` with the
minimum-jerk blend ``β(s) = 10 s³ - 15 s⁴ + 6 s⁵``, ``s = τ / T`` (used by the prediction
model to precompute the modification). Units: whatever the caller's (metres, seconds).
If ``T`` is shorter than :data:`MIN_DURATION_S` the modification jumps to ``ΔL`` at ``t0``.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np
from numba import njit

__all__ = ["QuinticOffset", "MIN_DURATION_S", "quintic_coefficients", "quintic_evaluate"]

#: Below this duration [s] the modification is applied as a step at ``t0``.
MIN_DURATION_S = 1e-6


@njit(cache=True, nogil=True)
def quintic_coefficients(d0: float, v0: float, a0: float, target: float,
                         duration_s: float) -> np.ndarray:
    """Coefficients c0..c5 (in powers of ``τ = t - t0``) of the quintic from (d0, v0, a0)
    to (target, 0, 0) over ``duration_s``. For ``duration_s < MIN_DURATION_S`` returns the
    constant ``target``."""
    c = np.zeros(6)
    T = duration_s
    if T < MIN_DURATION_S:
        c[0] = target
        return c
    ep = target - d0 - v0 * T - 0.5 * a0 * T * T
    ev = -v0 - a0 * T
    ea = -a0
    T2 = T * T
    T3 = T2 * T
    c[0] = d0
    c[1] = v0
    c[2] = 0.5 * a0
    c[3] = (10.0 * ep - 4.0 * ev * T + 0.5 * ea * T2) / T3
    c[4] = (-15.0 * ep + 7.0 * ev * T - ea * T2) / (T3 * T)
    c[5] = (6.0 * ep - 3.0 * ev * T + 0.5 * ea * T2) / (T3 * T2)
    return c


@njit(cache=True, nogil=True)
def quintic_evaluate(c: np.ndarray, t0: float, t1: float, t: float):
    """Position, velocity, acceleration at ``t`` of the offset defined by coefficients ``c``
    on [t0, t1]: held at c(0) before ``t0`` and at c(t1 - t0) after ``t1`` (velocity and
    acceleration zero outside). For ``t1 - t0 < MIN_DURATION_S`` the constant ``c[0]``."""
    T = t1 - t0
    if T < MIN_DURATION_S:
        return c[0], 0.0, 0.0  # constant target (see quintic_coefficients)
    if t < t0:
        return c[0], 0.0, 0.0
    if t >= t1:
        return _poly(c, T), 0.0, 0.0
    tau = t - t0
    p = c[0] + tau * (c[1] + tau * (c[2] + tau * (c[3] + tau * (c[4] + tau * c[5]))))
    v = c[1] + tau * (2.0 * c[2] + tau * (3.0 * c[3] + tau * (4.0 * c[4] + tau * 5.0 * c[5])))
    a = 2.0 * c[2] + tau * (6.0 * c[3] + tau * (12.0 * c[4] + tau * 20.0 * c[5]))
    return p, v, a


@njit(cache=True, inline="always")
def _poly(c, tau):
    return c[0] + tau * (c[1] + tau * (c[2] + tau * (c[3] + tau * (c[4] + tau * c[5]))))


@dataclass(frozen=True)
class QuinticOffset:
    """One coordinate of a swing-foot modification (paper eq. 2).

    t0_s, t1_s: start (current time or lift-off) and end (touch-down) of the blend [s].
    d0, v0, a0: modification position [m], velocity [m/s], acceleration [m/s²] at t0.
    target: ΔL [m], reached at t1 with zero velocity and acceleration.
    """

    t0_s: float
    t1_s: float
    d0: float
    v0: float
    a0: float
    target: float

    def __post_init__(self) -> None:
        vals = (self.t0_s, self.t1_s, self.d0, self.v0, self.a0, self.target)
        if not all(math.isfinite(float(v)) for v in vals):
            raise ValueError(f"QuinticOffset: non-finite input {vals}")

    @property
    def coefficients(self) -> np.ndarray:
        """c0..c5 in powers of (t - t0_s)."""
        return quintic_coefficients(float(self.d0), float(self.v0), float(self.a0),
                                    float(self.target), float(self.t1_s - self.t0_s))

    def evaluate(self, t_s: float) -> tuple[float, float, float]:
        """(position, velocity, acceleration) of the modification at ``t_s``."""
        p, v, a = quintic_evaluate(self.coefficients, float(self.t0_s), float(self.t1_s),
                                   float(t_s))
        return float(p), float(v), float(a)
