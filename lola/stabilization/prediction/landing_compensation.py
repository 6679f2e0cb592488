"""The landing compensation in the prediction models: the angles θ(t) by which a swinging
foot's points turn about the stance contact, and the stage samples and contact offsets
turned by them."""

from __future__ import annotations

import math

from numba import njit
import numpy as np

from lola.planning.prediction_trajectories import PredictionTrajectories


def landing_compensation_angles(trajectories: PredictionTrajectories, t_s: np.ndarray,
                                inclination_rad, weights, leak_time_constant_s: float,
                                inclination_rate_rad_per_s=(0.0, 0.0),
                                max_angle_rad: float = math.inf) -> np.ndarray:
    """Rotation angles θ[j, f, d] (rad) of foot f's points about the stance foot in the
    plane of direction d at the times ``t_s[j]``.

    The controller rotates a swinging foot's target by the current inclination, so the
    model uses the inclination extrapolated from the start of the horizon ``t_s[0]``,
    ``φ(t) = φ_d + φ̇_d (t - t_s[0])`` (clipped to ±``max_angle_rad``, the controller's
    saturation): during a swing ``w_d s(t) φ(t)`` (s the controller's swing weight: 0 at
    lift-off rising linearly to 1 at mid-swing, ``lola.systems.local_control``), after its
    touch-down the value at touch-down decaying as ``exp(-(t - t_td) / τ)``; 0 for a foot
    on the ground since before the data. With a zero rate the inclination is constant: a
    foot landing later on a robot that tilts on would otherwise land in the model's
    ground and kick the model up."""
    tr = trajectories
    t = np.ascontiguousarray(t_s, dtype=float)
    w = np.asarray(weights, dtype=float).reshape(2)
    phi = np.asarray(inclination_rad, dtype=float).reshape(2) * w
    rate = np.asarray(inclination_rate_rad_per_s, dtype=float).reshape(2) * w
    if not (np.all(np.isfinite(phi)) and np.all(np.isfinite(rate))):
        raise ValueError("landing_compensation_angles: inclination or rate is not finite")
    if (not np.any(phi) and not np.any(rate)) or t.shape[0] == 0:
        return np.zeros((t.shape[0], 2, 2))
    return compensation_angles_kernel(t, tr.swing_table, phi, rate, float(t[0]),
                                float(max_angle_rad), float(leak_time_constant_s))


@njit(cache=True, error_model="numpy", nogil=True)
def _extrapolated(phi, rate, dt, lim):
    v = phi + rate * dt
    return min(lim, max(-lim, v))


@njit(cache=True, error_model="numpy", nogil=True)
def compensation_angles_kernel(t, swings, phi, rate, t0, lim, tau):
    """Kernel of :func:`landing_compensation_angles`; swings[k] = (foot, t_lo, t_td) in
    time order per foot (t_lo = -inf: swinging before the data)."""
    n = t.shape[0]
    m = swings.shape[0]
    out = np.zeros((n, 2, 2))
    for k in range(m):
        f = int(swings[k, 0])
        t_lo = swings[k, 1]
        t_td = swings[k, 2]
        half = 0.5 * (t_td - t_lo)
        if not half > 1e-6:
            half = 1e-6
        # the inclination the foot lands with (now, if it landed before the horizon)
        dt_td = max(0.0, t_td - t0) if t_td < np.inf else 0.0
        # the foot's next swing overwrites everything from its lift-off on
        t_next = swings[k + 1, 1] if k + 1 < m and int(swings[k + 1, 0]) == f else np.inf
        for j in range(n):
            tj = t[j]
            if tj >= t_next:
                break
            if tj < t_lo:
                continue
            if tj < t_td:
                w = 1.0 if t_lo == -np.inf else min(1.0, max(0.0, (tj - t_lo) / half))
                dtj = tj - t0
                out[j, f, 0] = w * _extrapolated(phi[0], rate[0], dtj, lim)
                out[j, f, 1] = w * _extrapolated(phi[1], rate[1], dtj, lim)
            else:
                w = math.exp(-(tj - t_td) / tau)
                out[j, f, 0] = w * _extrapolated(phi[0], rate[0], dt_td, lim)
                out[j, f, 1] = w * _extrapolated(phi[1], rate[1], dt_td, lim)
    return out


def compensate_stage_samples(S: np.ndarray, theta: np.ndarray, dt_half_s: float) -> np.ndarray:
    """Stage samples S[j, point, (p, v, a), xyz] with each foot's mass and contact point
    rotated by −θ[j, f, d] about the other foot's contact point in the (h, z) plane of
    direction d (x: d = 0, y: d = 1); velocities and accelerations of the moved points by
    second-order finite differences over the stage spacing ``dt_half_s``."""
    if not np.any(theta) or S.shape[0] < 3:
        return S
    th = np.ascontiguousarray(theta, dtype=float)
    return compensate_kernel(np.array(S, dtype=float, order="C"), th,
                       contact_rotation_kernel(th, float(dt_half_s)), float(dt_half_s))


@njit(cache=True, error_model="numpy", nogil=True)
def _diff2(p, h, out):
    """Second-order finite-difference derivative of p (3, n) with spacing h into out (the
    samples along the contiguous axis, so that the divisions vectorise)."""
    n = p.shape[1]
    for c in range(3):
        out[c, 0] = (-3.0 * p[c, 0] + 4.0 * p[c, 1] - p[c, 2]) / (2.0 * h)
        out[c, n - 1] = (3.0 * p[c, n - 1] - 4.0 * p[c, n - 2] + p[c, n - 3]) / (2.0 * h)
        for j in range(1, n - 1):
            out[c, j] = (p[c, j + 1] - p[c, j - 1]) / (2.0 * h)


@njit(cache=True, error_model="numpy", nogil=True)
def compensate_kernel(S, theta, rot, h):
    """In place: S is overwritten (the moved points' rows are computed from the unmoved
    samples of the other foot, which this foot's pass does not touch). rot: (cos θ, sin θ,
    ...) of theta (:func:`contact_rotation_kernel`)."""
    out = S
    n = S.shape[0]
    p = np.empty((3, n))
    v = np.empty((3, n))
    a = np.empty((3, n))
    for f in range(2):
        moving = False
        for j in range(n):
            if theta[j, f, 0] != 0.0 or theta[j, f, 1] != 0.0:
                moving = True
                break
        if not moving:
            continue
        o = 3 + (1 - f)  # the other foot's contact point: the pivot
        for i in (1 + f, 3 + f):
            for j in range(n):
                ph = S[j, i, 0, 0]
                py = S[j, i, 0, 1]
                pz = S[j, i, 0, 2]
                for d in range(2):
                    c = rot[j, f, d, 0]  # the rotation by -θ: cos θ, -sin θ
                    s_ = -rot[j, f, d, 1]
                    rh = (ph if d == 0 else py) - S[j, o, 0, d]
                    rz = pz - S[j, o, 0, 2]
                    # the model's rotation R(x) = [[c, s], [-s, c]] on (h, z)
                    nh = S[j, o, 0, d] + c * rh + s_ * rz
                    pz = S[j, o, 0, 2] - s_ * rh + c * rz
                    if d == 0:
                        ph = nh
                    else:
                        py = nh
                p[0, j] = ph
                p[1, j] = py
                p[2, j] = pz
            _diff2(p, h, v)
            _diff2(v, h, a)
            for j in range(n):
                if theta[j, f, 0] != 0.0 or theta[j, f, 1] != 0.0:
                    for c3 in range(3):
                        out[j, i, 0, c3] = p[c3, j]
                        out[j, i, 1, c3] = v[c3, j]
                        out[j, i, 2, c3] = a[c3, j]
    return out


def contact_rotation(theta: np.ndarray | None, n: int, dt_half_s: float) -> np.ndarray:
    """(n, 2 feet, 2 directions, 3) = (cos θ, sin θ, θ̇) of the landing compensation angles
    θ (n, 2, 2) at the stage samples (spacing ``dt_half_s``); None: no rotation. The offsets
    of a foot's contact point from the ideal motion (its modification) are rotated with
    the foot: an offset Δ along h moves the point by (Δ cos θ, Δ sin θ) in (h, z), so a
    step lengthened on the tilted robot still lands on the ground."""
    if theta is None or not np.any(theta):
        out = np.zeros((n, 2, 2, 3))
        out[..., 0] = 1.0
        return out
    return contact_rotation_kernel(np.ascontiguousarray(theta, dtype=float).reshape(n, 2, 2),
                             float(dt_half_s))


@njit(cache=True, error_model="numpy", nogil=True)
def contact_rotation_kernel(theta, h):
    """Kernel of :func:`contact_rotation`: θ̇ by central differences, one-sided (first
    order) at the ends, as ``np.gradient``; zero for a single sample."""
    n = theta.shape[0]
    out = np.empty((n, 2, 2, 3))
    for j in range(n):
        lo = max(j - 1, 0)
        hi = min(j + 1, n - 1)
        for f in range(2):
            for d in range(2):
                th = theta[j, f, d]
                if th == 0.0:  # often (a direction without weight, a foot on the ground)
                    out[j, f, d, 0] = 1.0  # cos(±0), sin(±0) exactly
                    out[j, f, d, 1] = th
                else:
                    out[j, f, d, 0] = math.cos(th)
                    out[j, f, d, 1] = math.sin(th)
                out[j, f, d, 2] = ((theta[hi, f, d] - theta[lo, f, d]) / ((hi - lo) * h)
                                   if hi > lo else 0.0)
    return out
