"""Kernels shared by the planar and the spatial model: the unilateral sole contact force,
the saturated stabilizer torque and its support share."""

from __future__ import annotations

from numba import njit


@njit(cache=True, error_model="numpy", inline="always")
def saturate(u, umax):
    if u > umax:
        return umax
    if u < -umax:
        return -umax
    return u


@njit(cache=True, error_model="numpy", inline="always")
def contact_force(pen, pzd, kc, dc, bil):
    """Vertical force of a unilateral spring-damper (bilateral: linear, always active)."""
    if bil:
        return kc * pen - dc * pzd
    if pen <= 0.0:
        return 0.0
    F = kc * pen - dc * pzd
    return F if F > 0.0 else 0.0


@njit(cache=True, error_model="numpy", inline="always")
def support_share(total_force, weight, bil):
    """min(1, ΣF / (M g)): the stabilising torque's limit scales with the normal force (the
    CoP can only move within the feet), so T_s vanishes without ground contact."""
    if bil:
        return 1.0
    r = total_force / weight
    if r < 0.0:
        return 0.0
    return r if r < 1.0 else 1.0
