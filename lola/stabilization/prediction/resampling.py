"""Kernels that resample the ideal trajectories at the half steps of the prediction horizon
and set up the swing-foot modification (quintic of eq. 2, linear in ΔL)."""

from __future__ import annotations

import math

from numba import njit
import numpy as np

from lola.planning.prediction_trajectories import N_MODEL_POINTS
from lola.planning.quintic import quintic_coefficients, quintic_evaluate


@njit(cache=True, error_model="numpy", inline="always")
def _sample_stage(t0, dt_grid, r, v, a, ground, t, S, G, row):
    """Write the trajectories at time t (linear interpolation, clamped to the grid) into
    S[row] (points, (p, v, a), xyz) and G[row] (ground height per foot)."""
    n = r.shape[1]
    x = (t - t0) / dt_grid
    k = int(math.floor(x))
    if k < 0:
        k = 0
    elif k > n - 2:
        k = n - 2
    w = x - k
    if w < 0.0:
        w = 0.0
    elif w > 1.0:
        w = 1.0
    w0 = 1.0 - w
    for i in range(N_MODEL_POINTS):
        for c in range(3):
            S[row, i, 0, c] = w0 * r[i, k, c] + w * r[i, k + 1, c]
            S[row, i, 1, c] = w0 * v[i, k, c] + w * v[i, k + 1, c]
            S[row, i, 2, c] = w0 * a[i, k, c] + w * a[i, k + 1, c]
    for f in range(2):
        G[row, f] = w0 * ground[f, k] + w * ground[f, k + 1]


@njit(cache=True, error_model="numpy", nogil=True)
def resample_horizon(t0, dt_grid, r, v, a, ground, t_start, dt, n_half):
    """Stage samples at t_start + j dt / 2, j = 0..n_half-1: S[j, point, (p, v, a), xyz],
    G[j, foot]. Linear interpolation, clamped to the grid."""
    S = np.empty((n_half, N_MODEL_POINTS, 3, 3))
    G = np.empty((n_half, 2))
    for j in range(n_half):
        _sample_stage(t0, dt_grid, r, v, a, ground, t_start + 0.5 * dt * j, S, G, j)
    return S, G


@njit(cache=True, error_model="numpy", nogil=True)
def foot_modifications(position, velocity, acceleration, target, t_end, t_start, mod_foot,
                   t_liftoff, t_touchdown):
    """mod[f, d] = (t_begin, t_end, d0, v0, a0, target) of the foot offsets from t_start on
    (see :class:`FootOffsets`; a finished blend holds its position): the modified foot
    (-1: none) blends from max(t_start, t_liftoff) to t_touchdown, at rest until lift-off."""
    mod = np.zeros((2, 2, 6))
    for f in range(2):
        for d in range(2):
            mod[f, d, 0] = t_start
            mod[f, d, 2] = position[f, d]
            mod[f, d, 3] = velocity[f, d]
            mod[f, d, 4] = acceleration[f, d]
            if t_end[f] > t_start:
                mod[f, d, 1] = t_end[f]
                mod[f, d, 5] = target[f, d]
            else:  # finished: hold the current position
                mod[f, d, 1] = t_start
                mod[f, d, 5] = position[f, d]
    if mod_foot >= 0:
        for d in range(2):
            mod[mod_foot, d, 0] = max(t_start, t_liftoff)
            mod[mod_foot, d, 1] = t_touchdown
            if t_liftoff >= t_start:  # still on the ground: at rest until lift-off
                mod[mod_foot, d, 3] = 0.0
                mod[mod_foot, d, 4] = 0.0
    return mod


@njit(cache=True, error_model="numpy", nogil=True)
def offset_samples(mod, mod_foot, t_start, dt, n_half):
    """Foot offsets at the stage times. mod[f, d] = (t_begin, t_end, d0, v0, a0, target).
    base[j, f, d, (p, v, a)]: offsets with the modified foot's target replaced by 0;
    basis[j, d, (p, v, a)]: derivative of the modified foot's offset w.r.t. its target."""
    base = np.zeros((n_half, 2, 2, 3))
    basis = np.zeros((n_half, 2, 3))
    for f in range(2):
        for d in range(2):
            tb = mod[f, d, 0]
            te = mod[f, d, 1]
            tgt = 0.0 if f == mod_foot else mod[f, d, 5]
            c = quintic_coefficients(mod[f, d, 2], mod[f, d, 3], mod[f, d, 4], tgt, te - tb)
            cb = quintic_coefficients(0.0, 0.0, 0.0, 1.0, te - tb)
            for j in range(n_half):
                t = t_start + 0.5 * dt * j
                p, vv, aa = quintic_evaluate(c, tb, te, t)
                base[j, f, d, 0] = p
                base[j, f, d, 1] = vv
                base[j, f, d, 2] = aa
                if f == mod_foot:
                    p, vv, aa = quintic_evaluate(cb, tb, te, t)
                    basis[j, d, 0] = p
                    basis[j, d, 1] = vv
                    basis[j, d, 2] = aa
    return base, basis
