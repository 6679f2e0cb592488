"""Planar prediction model (paper 5.1, eq. 1): per-stage data D, right-hand side, RK4 /
semi-implicit Euler simulation, tracking cost, its sensitivity to ΔL and the
Gauss-Newton search for ΔL."""

from __future__ import annotations

import math

from numba import njit
import numpy as np

from lola.stabilization.prediction.contact import contact_force, saturate, support_share
from lola.stabilization.prediction.landing_compensation import (
    compensate_kernel,
    compensation_angles_kernel,
    contact_rotation_kernel,
)
from lola.stabilization.prediction.resampling import (
    foot_modifications,
    offset_samples,
    resample_horizon,
)

#: Layout of the per-stage planar data D[ax, j, :] (see :func:`planar_coeffs`).
D_POLY = 0  # 9 sums x 3 polynomial coefficients in ΔL


D_CONTACT = 27  # per foot (a, ȧ, b, ḃ, ground) at ΔL = 0


D_BASIS = 37  # per foot (β, β̇): the foot moves by ΔL β(t) (zero if not modified)


D_BASIS_Z = 41  # per foot (γ, γ̇): its contact point rises by ΔL γ(t) (landing compensation)


D_SIZE = 45


@njit(cache=True, error_model="numpy", inline="always")
def _planar_stage(S, G, jj, base, basis, j, mod_foot, mb, mf, D, crot, axes=3):
    """Write D[:, j] from the stage samples S[jj], G[jj], the offsets base[j], basis[j] and
    the contact points' offset rotation crot[j] (see :func:`planar_coeffs`,
    :func:`contact_rotation`); only the directions in the bit mask ``axes`` (1 x, 2 y)."""
    for ax in range(2):
        if not (axes >> ax) & 1:
            continue
        # the sums over the masses (upper body, right foot, left foot), in registers
        s_a = 0.0
        s_bt = 0.0
        s_ad = 0.0
        s_btd = 0.0
        s_add = 0.0
        s_btdd = 0.0
        s_b = 0.0
        s_bd = 0.0
        s_bdd = 0.0
        s_r2 = 0.0
        s_r2_1 = 0.0
        s_r2_2 = 0.0
        s_k = 0.0
        s_k1 = 0.0
        s_l = 0.0
        s_l1 = 0.0
        s_l2 = 0.0
        for i in range(3):
            a = S[jj, i, 0, ax]
            ad = S[jj, i, 1, ax]
            add = S[jj, i, 2, ax]
            bt = 0.0
            btd = 0.0
            btdd = 0.0
            if i >= 1:
                f = i - 1
                a += base[j, f, ax, 0]
                ad += base[j, f, ax, 1]
                add += base[j, f, ax, 2]
                if f == mod_foot:
                    bt = basis[j, ax, 0]
                    btd = basis[j, ax, 1]
                    btdd = basis[j, ax, 2]
            b = S[jj, i, 0, 2]
            bd = S[jj, i, 1, 2]
            bdd = S[jj, i, 2, 2]
            m = mb if i == 0 else mf
            s_a += m * a
            s_bt += m * bt
            s_ad += m * ad
            s_btd += m * btd
            s_add += m * add
            s_btdd += m * btdd
            s_b += m * b
            s_bd += m * bd
            s_bdd += m * bdd
            s_r2 += m * (a * a + b * b)
            s_r2_1 += m * 2.0 * a * bt
            s_r2_2 += m * bt * bt
            s_k += m * (b * add - a * bdd)
            s_k1 += m * (b * btdd - bt * bdd)
            s_l += m * (a * ad + b * bd)
            s_l1 += m * (a * btd + bt * ad)
            s_l2 += m * bt * btd
        for q in range(D_CONTACT):
            D[ax, j, q] = 0.0
        D[ax, j, 0] = s_a
        D[ax, j, 1] = s_bt
        D[ax, j, 3] = s_ad
        D[ax, j, 4] = s_btd
        D[ax, j, 6] = s_add
        D[ax, j, 7] = s_btdd
        D[ax, j, 9] = s_b
        D[ax, j, 12] = s_bd
        D[ax, j, 15] = s_bdd
        D[ax, j, 18] = s_r2
        D[ax, j, 19] = s_r2_1
        D[ax, j, 20] = s_r2_2
        D[ax, j, 21] = s_k
        D[ax, j, 22] = s_k1
        D[ax, j, 24] = s_l
        D[ax, j, 25] = s_l1
        D[ax, j, 26] = s_l2
        for f in range(2):  # the contact points
            i = 3 + f
            bt = 0.0
            btd = 0.0
            if f == mod_foot:
                bt = basis[j, ax, 0]
                btd = basis[j, ax, 1]
            o = D_CONTACT + 5 * f
            cr = crot[j, f, ax, 0]
            sr = crot[j, f, ax, 1]
            wr = crot[j, f, ax, 2]
            d0 = base[j, f, ax, 0]
            d1 = base[j, f, ax, 1]
            D[ax, j, o] = S[jj, i, 0, ax] + cr * d0
            D[ax, j, o + 1] = S[jj, i, 1, ax] + cr * d1 - sr * wr * d0
            D[ax, j, o + 2] = S[jj, i, 0, 2] + sr * d0
            D[ax, j, o + 3] = S[jj, i, 1, 2] + sr * d1 + cr * wr * d0
            D[ax, j, o + 4] = G[jj, f]
            D[ax, j, D_BASIS + 2 * f] = cr * bt
            D[ax, j, D_BASIS + 2 * f + 1] = cr * btd - sr * wr * bt
            D[ax, j, D_BASIS_Z + 2 * f] = sr * bt
            D[ax, j, D_BASIS_Z + 2 * f + 1] = sr * btd + cr * wr * bt


@njit(cache=True, error_model="numpy", nogil=True)
def planar_coeffs(S, G, base, basis, mod_foot, mb, mf, crot, axes=3):
    """Per-stage data D (2 directions, n_half, 45) of the planar models (only the directions
    in the bit mask ``axes``, 1 x and 2 y; the other's rows are NaN).

    D[ax, j, 3 k + p] (k = 0..8, p = power of ΔL) are the mass-weighted sums (Σm a, Σm ȧ,
    Σm ä, Σm b, Σm ḃ, Σm b̈, Σm (a² + b²), Σm (b ä − a b̈), Σm (a ȧ + b ḃ)) as polynomials
    in the modified foot's target ΔL, with a the horizontal (x or y) and b the vertical
    coordinate in T; D[ax, j, 27 + 5 f + (0..4)] = (a, ȧ, b, ḃ, ground) of foot f's contact
    point at ΔL = 0; D[ax, j, 37 + 2 f + (0, 1)] = (β, β̇) of foot f (zero if not modified);
    D[ax, j, 41 + 2 f + (0, 1)] = (γ, γ̇), the vertical part of the contact point's
    modification (nonzero only with the landing compensation, crot)."""
    n_half = S.shape[0]
    D = np.empty((2, n_half, D_SIZE))
    for ax in range(2):
        if not (axes >> ax) & 1:
            D[ax] = np.nan
    for j in range(n_half):
        _planar_stage(S, G, j, base, basis, j, mod_foot, mb, mf, D, crot, axes)
    return D


@njit(cache=True, error_model="numpy", nogil=True)
def planar_problem_data(t0, dt_grid, r, v, a, ground, swings, t_start, dt, n_half,
                         position, velocity, acceleration, target, t_end, mod_foot, t_liftoff,
                         t_touchdown, phi, rate, max_angle, tau, mb, mf, axes):
    """The data of :class:`PredictionProblem` in one call: (mod, base, basis) of the foot
    offsets (:func:`foot_modifications`, :func:`offset_samples`), the stage samples (S, G) of
    :func:`resample_horizon` with the landing compensation (the angles of
    :func:`compensation_angles_kernel` at the stage times, their rotation crot of
    :func:`contact_rotation_kernel`, :func:`compensate_kernel`; none for zero ``phi`` and
    ``rate``) and
    D of :func:`planar_coeffs` for the directions ``axes``: (mod, base, basis, S, G, crot,
    D)."""
    mod = foot_modifications(position, velocity, acceleration, target, t_end, t_start, mod_foot,
                         t_liftoff, t_touchdown)
    base, basis = offset_samples(mod, mod_foot, t_start, dt, n_half)
    S, G = resample_horizon(t0, dt_grid, r, v, a, ground, t_start, dt, n_half)
    t = np.empty(n_half)
    for j in range(n_half):
        t[j] = t_start + 0.5 * dt * j
    theta = compensation_angles_kernel(t, swings, phi, rate, t_start, max_angle, tau)
    crot = contact_rotation_kernel(theta, 0.5 * dt)
    compensate_kernel(S, theta, crot, 0.5 * dt)
    D = planar_coeffs(S, G, base, basis, mod_foot, mb, mf, crot, axes)
    return mod, base, basis, S, G, crot, D


@njit(cache=True, error_model="numpy", inline="always")
def planar_rhs(z, phi, zd, phid, j, ax, dL, D, par):
    """Accelerations (z̈, φ̈) of the planar model (eq. 1) at stage sample ``j``.

    ax: 0 (x, sagittal) or 1 (y, frontal). dL: the modified foot's target in this
    direction [m]. D: from :func:`planar_coeffs`; par: packed parameters (see
    :class:`PredictionProblem`)."""
    A0 = D[ax, j, 0] + dL * (D[ax, j, 1] + dL * D[ax, j, 2])
    A1 = D[ax, j, 3] + dL * (D[ax, j, 4] + dL * D[ax, j, 5])
    A2 = D[ax, j, 6] + dL * (D[ax, j, 7] + dL * D[ax, j, 8])
    B0 = D[ax, j, 9]
    B1 = D[ax, j, 12]
    B2 = D[ax, j, 15]
    In = D[ax, j, 18] + dL * (D[ax, j, 19] + dL * D[ax, j, 20])
    K = D[ax, j, 21] + dL * (D[ax, j, 22] + dL * D[ax, j, 23])
    L = D[ax, j, 24] + dL * (D[ax, j, 25] + dL * D[ax, j, 26])
    mtot = par[0] + 2.0 * par[1]
    kc = par[2]
    dc = par[3]
    g = par[4]
    bil = par[5] > 0.5
    c = math.cos(phi)
    s = math.sin(phi)
    uh0 = c * A0 + s * B0  # Σ m u_h
    h1 = -s * A2 + c * B2 - 2.0 * phid * (c * A1 + s * B1) + phid * phid * (s * A0 - c * B0) \
        + mtot * g
    h2 = K + 2.0 * phid * L - g * uh0
    Q1 = 0.0
    Q2 = par[12 + ax]
    for f in range(2):
        o = D_CONTACT + 5 * f
        a = D[ax, j, o] + dL * D[ax, j, D_BASIS + 2 * f]
        ad = D[ax, j, o + 1] + dL * D[ax, j, D_BASIS + 2 * f + 1]
        b = D[ax, j, o + 2] + dL * D[ax, j, D_BASIS_Z + 2 * f]
        bd = D[ax, j, o + 3] + dL * D[ax, j, D_BASIS_Z + 2 * f + 1]
        uh = c * a + s * b
        pen = D[ax, j, o + 4] - (-s * a + c * b + z)
        pzd = -s * ad + c * bd - phid * uh + zd
        F = contact_force(pen, pzd, kc, dc, bil)
        Q1 += F
        Q2 -= F * uh
    Q2 += saturate(-par[6 + 3 * ax] * phi - par[7 + 3 * ax] * phid,
               par[8 + 3 * ax] * support_share(Q1, mtot * g, bil))
    r1 = Q1 - h1
    r2 = Q2 - h2
    # M_p = [[mtot, -uh0], [-uh0, In]]
    det = mtot * In - uh0 * uh0
    return (In * r1 + uh0 * r2) / det, (mtot * r2 + uh0 * r1) / det


@njit(cache=True, error_model="numpy", inline="always")
def planar_step(z, p, zd, pd, k, ax, dL, D, par, dt, method):
    """One integration step from the state (z, φ, ż, φ̇) at step k (stage 2k)."""
    j = 2 * k
    if method == 1:  # semi-implicit Euler
        a1, b1 = planar_rhs(z, p, zd, pd, j, ax, dL, D, par)
        zdn = zd + dt * a1
        pdn = pd + dt * b1
        return z + dt * zdn, p + dt * pdn, zdn, pdn
    h = 0.5 * dt
    a1, b1 = planar_rhs(z, p, zd, pd, j, ax, dL, D, par)
    zd2 = zd + h * a1
    pd2 = pd + h * b1
    a2, b2 = planar_rhs(z + h * zd, p + h * pd, zd2, pd2, j + 1, ax, dL, D, par)
    zd3 = zd + h * a2
    pd3 = pd + h * b2
    a3, b3 = planar_rhs(z + h * zd2, p + h * pd2, zd3, pd3, j + 1, ax, dL, D, par)
    zd4 = zd + dt * a3
    pd4 = pd + dt * b3
    a4, b4 = planar_rhs(z + dt * zd3, p + dt * pd3, zd4, pd4, j + 2, ax, dL, D, par)
    w = dt / 6.0
    return (z + w * (zd + 2.0 * zd2 + 2.0 * zd3 + zd4),
            p + w * (pd + 2.0 * pd2 + 2.0 * pd3 + pd4),
            zd + w * (a1 + 2.0 * a2 + 2.0 * a3 + a4),
            pd + w * (b1 + 2.0 * b2 + 2.0 * b3 + b4))


@njit(cache=True, error_model="numpy", nogil=True)
def simulate_planar_kernel(x0, ax, dL, D, par, dt, n_steps, method):
    """States (n_steps + 1, 4) [z, φ, ż, φ̇] of the planar model."""
    X = np.empty((n_steps + 1, 4))
    z, p, zd, pd = x0[0], x0[1], x0[2], x0[3]
    X[0, 0] = z
    X[0, 1] = p
    X[0, 2] = zd
    X[0, 3] = pd
    for k in range(n_steps):
        z, p, zd, pd = planar_step(z, p, zd, pd, k, ax, dL, D, par, dt, method)
        X[k + 1, 0] = z
        X[k + 1, 1] = p
        X[k + 1, 2] = zd
        X[k + 1, 3] = pd
    return X


@njit(cache=True, error_model="numpy", nogil=True)
def quadratic_form(e, Q):
    n = e.shape[0]
    acc = 0.0
    for i in range(n):
        for k in range(n):
            acc += e[i] * Q[i, k] * e[k]
    return acc


@njit(cache=True, error_model="numpy", nogil=True)
def bilinear_form(a, Q, b):
    n = a.shape[0]
    acc = 0.0
    for i in range(n):
        for k in range(n):
            acc += a[i] * Q[i, k] * b[k]
    return acc


@njit(cache=True, error_model="numpy", nogil=True)
def _planar_cost(x0, ax, dL, D, par, dt, n_steps, method, zref, Q, Sz, sp, X):
    """Cost (4) J(ΔL) (trapezoidal integral); the states go into X (n_steps + 1, 4) for
    :func:`_planar_sensitivity`."""
    z, p, zd, pd = x0[0], x0[1], x0[2], x0[3]
    J = 0.0
    e = np.empty(4)
    for k in range(n_steps + 1):
        w = dt if 0 < k < n_steps else 0.5 * dt
        X[k, 0] = z
        X[k, 1] = p
        X[k, 2] = zd
        X[k, 3] = pd
        e[0] = z - zref[0]
        e[1] = p - zref[1]
        e[2] = zd - zref[2]
        e[3] = pd - zref[3]
        J += w * quadratic_form(e, Q)
        if k == n_steps:
            break
        z, p, zd, pd = planar_step(z, p, zd, pd, k, ax, dL, D, par, dt, method)
    J += quadratic_form(e, Sz) + sp * dL * dL
    if not math.isfinite(J):
        J = np.inf
    return J


@njit(cache=True, error_model="numpy", nogil=True)
def _planar_sensitivity(x0, ax, dL, h_fd, D, par, dt, n_steps, method, zref, Q, Sz, sp, X):
    """Gauss-Newton gradient and Hessian (g, H) of cost (4) at ΔL from the forward-difference
    sensitivity ∂z/∂ΔL (step ``h_fd``: one more simulation), X the states of
    :func:`_planar_cost` at ΔL."""
    zq, pq, zdq, pdq = x0[0], x0[1], x0[2], x0[3]
    gr = 0.0
    H = 0.0
    e = np.empty(4)
    sv = np.empty(4)
    for k in range(n_steps + 1):
        w = dt if 0 < k < n_steps else 0.5 * dt
        e[0] = X[k, 0] - zref[0]
        e[1] = X[k, 1] - zref[1]
        e[2] = X[k, 2] - zref[2]
        e[3] = X[k, 3] - zref[3]
        sv[0] = (zq - X[k, 0]) / h_fd
        sv[1] = (pq - X[k, 1]) / h_fd
        sv[2] = (zdq - X[k, 2]) / h_fd
        sv[3] = (pdq - X[k, 3]) / h_fd
        gr += 2.0 * w * bilinear_form(sv, Q, e)
        H += 2.0 * w * quadratic_form(sv, Q)
        if k == n_steps:
            break
        zq, pq, zdq, pdq = planar_step(zq, pq, zdq, pdq, k, ax, dL + h_fd, D, par, dt,
                                        method)
    gr += 2.0 * bilinear_form(sv, Sz, e) + 2.0 * sp * dL
    H += 2.0 * quadratic_form(sv, Sz) + 2.0 * sp
    return gr, H


@njit(cache=True, error_model="numpy", nogil=True)
def planar_eval_kernel(x0, ax, dL, h_fd, want, D, par, dt, n_steps, method, zref, Q, Sz, sp):
    """Cost (4) J(ΔL) and, if ``want``, its Gauss-Newton gradient and Hessian
    (:func:`_planar_cost`, :func:`_planar_sensitivity`): (J, g, H), g = H = 0 without."""
    X = np.empty((n_steps + 1, 4))
    J = _planar_cost(x0, ax, dL, D, par, dt, n_steps, method, zref, Q, Sz, sp, X)
    if not want:
        return J, 0.0, 0.0
    g, H = _planar_sensitivity(x0, ax, dL, h_fd, D, par, dt, n_steps, method, zref, Q, Sz,
                               sp, X)
    return J, g, H


@njit(cache=True, error_model="numpy", nogil=True)
def planar_costs_kernel(x0, ax, dLs, D, par, dt, n_steps, method, zref, Q, Sz, sp):
    """Costs (4) J (len(dLs),) at each ΔL of ``dLs`` (:func:`_planar_cost`)."""
    X = np.empty((n_steps + 1, 4))
    J = np.empty(dLs.shape[0])
    for i in range(dLs.shape[0]):
        J[i] = _planar_cost(x0, ax, dLs[i], D, par, dt, n_steps, method, zref, Q, Sz, sp, X)
    return J


@njit(cache=True, error_model="numpy", nogil=True)
def gauss_newton_planar(x0, ax, dL0, lo, hi, max_iter, max_eval, jump_cost, tol, max_step, h_fd, D,
               par, dt, n_steps, method, zref, Q, Sz, sp):
    """Projected Newton with backtracking on ΔL in [lo, hi] (eq. 5), warm-started at
    ΔL0, with at most ``max_eval`` cost evaluations (the first included). Returns (ΔL, J,
    dJ/dΔL, d²J/dΔL² (Gauss-Newton), iterations, cost evaluations, jumped). The
    sensitivities are simulated only at accepted iterates (a rejected candidate of the line
    search needs its cost only). jumped: J(ΔL0) > ``jump_cost``; then nothing more is
    computed (g, H NaN, no iteration): the caller looks for another basin."""
    X = np.empty((n_steps + 1, 4))  # the states at dL
    Xc = np.empty((n_steps + 1, 4))  # at the candidate
    dL = min(max(dL0, lo), hi)
    J = _planar_cost(x0, ax, dL, D, par, dt, n_steps, method, zref, Q, Sz, sp, X)
    n_eval = 1
    if J > jump_cost:
        return dL, J, np.nan, np.nan, 0, n_eval, True
    g, H = _planar_sensitivity(x0, ax, dL, h_fd, D, par, dt, n_steps, method, zref, Q, Sz,
                               sp, X)
    it = 0
    Hsec = -1.0  # secant curvature from the last two gradients (<= 0: unavailable)
    while it < max_iter:
        it += 1
        # the Gauss-Newton curvature ignores the residual term and can be far too large on
        # this cost; the secant of two exact (forward-difference) gradients is used once
        # available and positive
        Hs = Hsec if Hsec > 0.0 else H
        if Hs < 1e-12:
            Hs = 1e-12
        step = -g / Hs
        if step > max_step:
            step = max_step
        elif step < -max_step:
            step = -max_step
        new = min(max(dL + step, lo), hi)
        step = new - dL
        if abs(step) < tol:
            break
        alpha = 1.0
        accepted = False
        while alpha > 0.1 and n_eval < max_eval:
            cand = dL + alpha * step
            Jn = _planar_cost(x0, ax, cand, D, par, dt, n_steps, method, zref, Q, Sz, sp, Xc)
            n_eval += 1
            if Jn <= J + 1e-4 * alpha * g * step:
                gn, Hn = _planar_sensitivity(x0, ax, cand, h_fd, D, par, dt, n_steps, method,
                                             zref, Q, Sz, sp, Xc)
                X, Xc = Xc, X
                dd = cand - dL
                Hsec = (gn - g) / dd if abs(dd) > 1e-9 else -1.0
                dL = cand
                J = Jn
                g = gn
                H = Hn
                accepted = True
                break
            alpha *= 0.5
        if not accepted or abs(alpha * step) < tol:
            break
    return dL, J, g, H, it, n_eval, False
