"""Nullspace cost terms of LOLA's velocity-level inverse kinematics (paper 3.2).

The redundancy of LOLA (30 generalized velocities for 18 task coordinates) is used to
minimise a cost ``H`` (Schwienbacher et al. 2011): joint-limit avoidance, self-collision
avoidance between the legs with the swept-sphere (SSV) robot model, a posture term
(head and toes at zero, arms near a nominal pose) and, at the velocity level, the
vertical angular momentum about the CoM. This module holds the terms as plain
functions (numba kernels where hot); :mod:`lola.control.inverse_kinematics` combines
them. Gradients are with respect to the joint positions (rad) and, for the collision
term, with respect to the generalized velocities ``v`` (the map from ``v`` to the
rate of a distance is ``n^T (J_a - J_b)``).

Units: rad, m; costs are dimensionless.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from lola.robot.parameters import (
    LOWER_LIMITS_RAD,
    SOFTWARE_LIMIT_MARGIN_RAD,
    UPPER_LIMITS_RAD,
)

#: Software joint limits (rad), 24 joints in ``parameters.JOINTS`` order: 5 degrees
#: inside the hardware limits.
SOFTWARE_LOWER_RAD = LOWER_LIMITS_RAD + SOFTWARE_LIMIT_MARGIN_RAD
SOFTWARE_UPPER_RAD = UPPER_LIMITS_RAD - SOFTWARE_LIMIT_MARGIN_RAD


# --- joint limits -----------------------------------------------------------


@njit(cache=True, nogil=True)
def joint_limit_cost(
    q: np.ndarray, lower: np.ndarray, upper: np.ndarray, band: np.ndarray
) -> tuple[float, np.ndarray]:
    """Barrier on the joint limits, zero in the interior, growing inside a band.

    For each joint, with s_lo = max(0, (lower + band - q) / band) and
    s_hi = max(0, (q - (upper - band)) / band): ``H = sum s_lo^2 + s_hi^2``, C1,
    equal to 1 per joint at a limit. The band is clipped to half the range, so a
    joint is never inside both bands at once. lower, upper: the (software) limits
    [rad]; band: width of the active zone per joint [rad]. Returns (H, dH/dq (n,))
    [1/rad].
    """
    n = q.shape[0]
    grad = np.zeros(n)
    h = 0.0
    for i in range(n):
        b = min(band[i], 0.5 * (upper[i] - lower[i]))
        if b <= 0.0:
            continue
        s_lo = (lower[i] + b - q[i]) / b
        s_hi = (q[i] - (upper[i] - b)) / b
        if s_lo > 0.0:
            h += s_lo * s_lo
            grad[i] -= 2.0 * s_lo / b
        elif s_hi > 0.0:
            h += s_hi * s_hi
            grad[i] += 2.0 * s_hi / b
    return h, grad


def limit_activation(
    q: np.ndarray, lower: np.ndarray, upper: np.ndarray, band: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(s_lo, s_hi) per joint of :func:`joint_limit_cost`: 0 outside the band, 1 at the
    lower / upper limit."""
    b = np.minimum(band, 0.5 * (upper - lower))
    return np.maximum(0.0, (lower + b - q) / b), np.maximum(0.0, (q - (upper - b)) / b)


def yield_to_limits(dq: np.ndarray, s_lo: np.ndarray, s_hi: np.ndarray) -> float:
    """Scale in [0, 1] for a joint motion dq so that it fades out near the limits it
    moves toward: the smallest ``1 - s`` over joints inside a band that dq moves deeper
    into (1 if none)."""
    toward = np.concatenate([(1.0 - s_lo)[(dq < 0.0) & (s_lo > 0.0)],
                             (1.0 - s_hi)[(dq > 0.0) & (s_hi > 0.0)]])
    return float(np.clip(toward.min(), 0.0, 1.0)) if toward.size else 1.0


def joint_limit_margins_rad(
    q_joints: np.ndarray,
    lower: np.ndarray = SOFTWARE_LOWER_RAD,
    upper: np.ndarray = SOFTWARE_UPPER_RAD,
) -> np.ndarray:
    """Per-joint distance to the nearer limit (rad; negative outside)."""
    q = np.asarray(q_joints, dtype=float)
    return np.minimum(q - lower, upper - q)


# --- posture ----------------------------------------------------------------


def posture_cost(
    q: np.ndarray, q_nominal: np.ndarray, weights: np.ndarray
) -> tuple[float, np.ndarray]:
    """Quadratic posture term ``H = 1/2 sum w_i (q_i - q_nom_i)^2``.

    Returns (H, dH/dq) [1/rad]; weights are dimensionless per joint (0 = free).
    """
    e = q - q_nominal
    return 0.5 * float(np.dot(weights * e, e)), weights * e


# --- self-collision (SSV capsules) -----------------------------------------


@njit(cache=True, nogil=True)
def _segment_closest(p0, p1, q0, q1):
    """Closest points of segments [p0, p1] and [q0, q1] (degenerate allowed).

    Returns (s, t) parameters in [0, 1] (Ericson, Real-Time Collision Detection 5.1.9).
    """
    d1 = p1 - p0
    d2 = q1 - q0
    r = p0 - q0
    a = d1[0] * d1[0] + d1[1] * d1[1] + d1[2] * d1[2]
    e = d2[0] * d2[0] + d2[1] * d2[1] + d2[2] * d2[2]
    f = d2[0] * r[0] + d2[1] * r[1] + d2[2] * r[2]
    eps = 1e-14
    if a <= eps and e <= eps:
        return 0.0, 0.0
    if a <= eps:
        return 0.0, min(max(f / e, 0.0), 1.0)
    c = d1[0] * r[0] + d1[1] * r[1] + d1[2] * r[2]
    if e <= eps:
        return min(max(-c / a, 0.0), 1.0), 0.0
    b = d1[0] * d2[0] + d1[1] * d2[1] + d1[2] * d2[2]
    denom = a * e - b * b
    if denom > eps * a * e:
        s = min(max((b * f - c * e) / denom, 0.0), 1.0)
    else:
        s = 0.0
    t = (b * s + f) / e
    if t < 0.0:
        t = 0.0
        s = min(max(-c / a, 0.0), 1.0)
    elif t > 1.0:
        t = 1.0
        s = min(max((b - c) / a, 0.0), 1.0)
    return s, t


@njit(cache=True, nogil=True)
def capsule_pair_distances(
    seg_a0: np.ndarray,
    seg_a1: np.ndarray,
    radius: np.ndarray,
    pairs: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Signed distances between pairs of capsules (points: a0 == a1).

    seg_a0, seg_a1: (n, 3) segment end points in W [m]; radius: (n,) [m];
    pairs: (m, 2) indices. Returns (d (m,) [m] surface distance, negative when
    penetrating; w_a (m, 3), w_b (m, 3) witness points on the swept spheres' surfaces
    (the core witness points pushed out by the radii along the normal); n (m, 3) unit
    normal from b to a; st (m, 2) segment parameters in [0, 1] of the core witness points,
    ``a0 + s (a1 - a0)``). When the cores touch the normal is +z (arbitrary, defined).
    Since ``n^T (w x n) = 0``, the rate of d is ``n^T (v_core_a - v_core_b)`` for the
    core witness points fixed on their bodies.
    """
    m = pairs.shape[0]
    d = np.empty(m)
    st = np.empty((m, 2))
    wa = np.empty((m, 3))
    wb = np.empty((m, 3))
    nrm = np.empty((m, 3))
    for k in range(m):
        i = pairs[k, 0]
        j = pairs[k, 1]
        s, t = _segment_closest(seg_a0[i], seg_a1[i], seg_a0[j], seg_a1[j])
        st[k, 0] = s
        st[k, 1] = t
        ca = seg_a0[i] + s * (seg_a1[i] - seg_a0[i])
        cb = seg_a0[j] + t * (seg_a1[j] - seg_a0[j])
        diff = ca - cb
        dist = np.sqrt(diff[0] * diff[0] + diff[1] * diff[1] + diff[2] * diff[2])
        if dist > 1e-12:
            u = diff / dist
        else:
            u = np.array([0.0, 0.0, 1.0])
        d[k] = dist - radius[i] - radius[j]
        nrm[k] = u
        wa[k] = ca - radius[i] * u
        wb[k] = cb + radius[j] * u
    return d, wa, wb, nrm, st


def collision_cost(distances_m: np.ndarray, activation_m: float) -> tuple[float, np.ndarray]:
    """Self-collision cost of pair distances, and dH/dd per pair [1/m].

    ``H = sum_k ((d_act - d_k) / d_act)^2`` over pairs with d_k < d_act (zero above):
    C1 at the activation distance, growing as the distance falls to and below zero.
    """
    if activation_m <= 0.0:
        raise ValueError(f"activation distance must be positive, got {activation_m}")
    s = np.maximum(0.0, (activation_m - distances_m) / activation_m)
    return float(np.dot(s, s)), -2.0 * s / activation_m


# --- vertical angular momentum ---------------------------------------------


def momentum_compensation(
    lz_task: float, lz_per_column: np.ndarray, gain: float, regularization: float
) -> np.ndarray:
    """Nullspace coefficients z that reduce the vertical angular momentum.

    The velocity is ``qdot = qdot_task + N S z`` with N the task nullspace projector and
    S the selected joints (arms' shoulder flexion, pelvis rotation); its vertical angular
    momentum about the CoM is ``L_z = lz_task + b^T z`` with ``b = A_Gz N S``
    (lz_per_column). Minimising ``(L_z)^2 + mu |z|^2`` gives
    ``z = -b lz_task / (b^T b + mu)``; ``gain`` in [0, 1] scales it (1 = full
    cancellation when mu -> 0). Units: lz in kg m^2/s, z in rad/s, mu in (kg m^2)^2.
    """
    b = np.asarray(lz_per_column, dtype=float)
    return -gain * b * lz_task / (float(np.dot(b, b)) + regularization)
