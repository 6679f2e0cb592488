"""Spatial prediction model (paper 6.3.2, eq. 13): right-hand side, simulation and the
cost's value, gradient and Gauss-Newton matrix in (ΔL_x, ΔL_y)."""

from __future__ import annotations

import math

from numba import njit
import numpy as np

from lola.stabilization.prediction.contact import contact_force, saturate, support_share
from lola.stabilization.prediction.planar import bilinear_form, quadratic_form


@njit(cache=True, error_model="numpy", inline="always")
def _ry(ca, sa, p0, p1, p2):
    return ca * p0 + sa * p2, p1, -sa * p0 + ca * p2


@njit(cache=True, error_model="numpy", inline="always")
def _modified_point(S, j, i, base, basis, mod_foot, dLx, dLy, crot):
    """Position and velocity (rx, ry, rz, vx, vy, vz) in T of point ``i`` (see
    :func:`spatial_rhs`) at stage sample ``j`` with its foot's modification; a contact
    point's offset turned with the landing compensation."""
    rx = S[j, i, 0, 0]
    ry = S[j, i, 0, 1]
    rz = S[j, i, 0, 2]
    vx = S[j, i, 1, 0]
    vy = S[j, i, 1, 1]
    vz = S[j, i, 1, 2]
    if i >= 1:
        f = (i - 1) % 2
        dx = base[j, f, 0, 0]
        dy = base[j, f, 1, 0]
        dvx = base[j, f, 0, 1]
        dvy = base[j, f, 1, 1]
        if f == mod_foot:
            dx += dLx * basis[j, 0, 0]
            dy += dLy * basis[j, 1, 0]
            dvx += dLx * basis[j, 0, 1]
            dvy += dLy * basis[j, 1, 1]
        if i < 3:
            rx += dx
            ry += dy
            vx += dvx
            vy += dvy
        else:  # the contact point's offset turns with the landing compensation
            cx, sx, wx = crot[j, f, 0, 0], crot[j, f, 0, 1], crot[j, f, 0, 2]
            cy, sy, wy = crot[j, f, 1, 0], crot[j, f, 1, 1], crot[j, f, 1, 2]
            rx += cx * dx
            ry += cy * dy
            rz += sx * dx + sy * dy
            vx += cx * dvx - sx * wx * dx
            vy += cy * dvy - sy * wy * dy
            vz += sx * dvx + cx * wx * dx + sy * dvy + cy * wy * dy
    return rx, ry, rz, vx, vy, vz


@njit(cache=True, error_model="numpy", nogil=True)
def spatial_rhs(x, j, dLx, dLy, S, G, base, basis, mod_foot, par, crot):
    """Accelerations (z̈, φ̈x, φ̈y) of the spatial model (eq. 13) at stage sample ``j``,
    x = (z, φx, φy, ż, φ̇x, φ̇y). R = R_y(φx) R_x(−φy): with B = R_x(−φy),
    ∂R/∂φx = E_y R (E_y r = e_y × r), ∂R/∂φy = R_y B', ∂²R/∂φy² = R_y B''."""
    mb = par[0]
    mf = par[1]
    kc = par[2]
    dc = par[3]
    g = par[4]
    bil = par[5] > 0.5
    z = x[0]
    ca = math.cos(x[1])
    sa = math.sin(x[1])
    cb = math.cos(x[2])
    sb = math.sin(x[2])
    zd = x[3]
    w1 = x[4]
    w2 = x[5]
    M00 = 0.0
    M01 = 0.0
    M02 = 0.0
    M11 = 0.0
    M12 = 0.0
    M22 = 0.0
    q0 = 0.0
    q1 = 0.0
    q2 = 0.0
    ftot = 0.0
    for i in range(5):
        rx, ry, rz, vx, vy, vz = _modified_point(S, j, i, base, basis, mod_foot, dLx, dLy,
                                                 crot)
        # B r, B' r and R r, R2 r (= ∂R/∂φy r), R1 r = e_y × R r
        Bry = cb * ry + sb * rz
        Brz = -sb * ry + cb * rz
        ux, uy, uz = _ry(ca, sa, rx, Bry, Brz)
        j2x, j2y, j2z = _ry(ca, sa, 0.0, -sb * ry + cb * rz, -cb * ry - sb * rz)
        j1x = uz
        j1z = -ux
        Bvy = cb * vy + sb * vz
        Bvz = -sb * vy + cb * vz
        Rvx, Rvy, Rvz = _ry(ca, sa, vx, Bvy, Bvz)
        if i < 3:
            ax_ = S[j, i, 2, 0]
            ay_ = S[j, i, 2, 1]
            az_ = S[j, i, 2, 2]
            if i >= 1:
                f = (i - 1) % 2
                ax_ += base[j, f, 0, 2]
                ay_ += base[j, f, 1, 2]
                if f == mod_foot:
                    ax_ += dLx * basis[j, 0, 2]
                    ay_ += dLy * basis[j, 1, 2]
            m = mb if i == 0 else mf
            Rax, Ray, Raz = _ry(ca, sa, ax_, cb * ay_ + sb * az_, -sb * ay_ + cb * az_)
            R2vx, R2vy, R2vz = _ry(ca, sa, 0.0, -sb * vy + cb * vz, -cb * vy - sb * vz)
            R22x, R22y, R22z = _ry(ca, sa, 0.0, -Bry, -Brz)
            # p̈ − z̈ e_z − Σ φ̈_k R_k r = R r̈ + 2 Σ φ̇_k R_k ṙ + Σ φ̇_k φ̇_l R_kl r
            # with R1 ṙ = e_y × R ṙ, R11 r = e_y × (e_y × R r), R12 r = e_y × R2 r
            accx = Rax + 2.0 * (w1 * Rvz + w2 * R2vx) + w1 * w1 * (-ux) \
                + 2.0 * w1 * w2 * j2z + w2 * w2 * R22x
            accy = Ray + 2.0 * w2 * R2vy + w2 * w2 * R22y
            accz = Raz + 2.0 * (w1 * (-Rvx) + w2 * R2vz) + w1 * w1 * (-uz) \
                + 2.0 * w1 * w2 * (-j2x) + w2 * w2 * R22z + g
            M00 += m
            M01 += m * j1z
            M02 += m * j2z
            M11 += m * (j1x * j1x + j1z * j1z)
            M12 += m * (j1x * j2x + j1z * j2z)
            M22 += m * (j2x * j2x + j2y * j2y + j2z * j2z)
            q0 -= m * accz
            q1 -= m * (j1x * accx + j1z * accz)
            q2 -= m * (j2x * accx + j2y * accy + j2z * accz)
        else:
            f = i - 3
            pen = G[j, f] - (uz + z)
            pzd = Rvz + w1 * j1z + w2 * j2z + zd
            F = contact_force(pen, pzd, kc, dc, bil)
            ftot += F
            q0 += F
            q1 += j1z * F
            q2 += j2z * F
    share = support_share(ftot, (mb + 2.0 * mf) * g, bil)
    q1 += saturate(-par[6] * x[1] - par[7] * w1, par[8] * share) + par[12]
    q2 += saturate(-par[9] * x[2] - par[10] * w2, par[11] * share) + par[13]
    c00 = M11 * M22 - M12 * M12
    c01 = M02 * M12 - M01 * M22
    c02 = M01 * M12 - M02 * M11
    c11 = M00 * M22 - M02 * M02
    c12 = M01 * M02 - M00 * M12
    c22 = M00 * M11 - M01 * M01
    det = M00 * c00 + M01 * c01 + M02 * c02
    return ((c00 * q0 + c01 * q1 + c02 * q2) / det,
            (c01 * q0 + c11 * q1 + c12 * q2) / det,
            (c02 * q0 + c12 * q1 + c22 * q2) / det)


@njit(cache=True, error_model="numpy", nogil=True)
def _spatial_step(x, out, y, k, dLx, dLy, S, G, base, basis, mod_foot, par, dt, method, crot):
    """One integration step of the spatial model from x (6,) into out (6,); y: work (6,)."""
    j = 2 * k
    if method == 1:
        a0, a1, a2 = spatial_rhs(x, j, dLx, dLy, S, G, base, basis, mod_foot, par, crot)
        out[3] = x[3] + dt * a0
        out[4] = x[4] + dt * a1
        out[5] = x[5] + dt * a2
        out[0] = x[0] + dt * out[3]
        out[1] = x[1] + dt * out[4]
        out[2] = x[2] + dt * out[5]
        return
    h = 0.5 * dt
    w = dt / 6.0
    a0, a1, a2 = spatial_rhs(x, j, dLx, dLy, S, G, base, basis, mod_foot, par, crot)
    # RK4: out accumulates k1 + 2 k2 + 2 k3 (+ k4 at the end) while y holds the stage state
    for i in range(3):
        out[i] = x[3 + i]
    out[3] = a0
    out[4] = a1
    out[5] = a2
    for stage in range(3):  # stages 2 and 3 at the half step, stage 4 at the full step
        step = h if stage < 2 else dt
        for i in range(3):
            y[i] = x[i] + step * (x[3 + i] if stage == 0 else y[3 + i])
        y[3] = x[3] + step * a0
        y[4] = x[4] + step * a1
        y[5] = x[5] + step * a2
        a0, a1, a2 = spatial_rhs(y, j + (1 if stage < 2 else 2), dLx, dLy, S, G, base,
                                 basis, mod_foot, par, crot)
        if stage < 2:
            for i in range(3):
                out[i] += 2.0 * y[3 + i]
            out[3] += 2.0 * a0
            out[4] += 2.0 * a1
            out[5] += 2.0 * a2
    for i in range(3):
        out[i] = x[i] + w * (out[i] + y[3 + i])
    out[3] = x[3] + w * (out[3] + a0)
    out[4] = x[4] + w * (out[4] + a1)
    out[5] = x[5] + w * (out[5] + a2)


@njit(cache=True, error_model="numpy", nogil=True)
def simulate_spatial_kernel(x0, dLx, dLy, S, G, base, basis, mod_foot, par, dt, n_steps, method,
                      crot):
    """States (n_steps + 1, 6) [z, φx, φy, ż, φ̇x, φ̇y] of the spatial model."""
    X = np.empty((n_steps + 1, 6))
    X[0] = x0
    y = np.empty(6)
    for k in range(n_steps):
        _spatial_step(X[k], X[k + 1], y, k, dLx, dLy, S, G, base, basis, mod_foot, par, dt,
                      method, crot)
    return X


@njit(cache=True, error_model="numpy", nogil=True)
def spatial_eval_kernel(x0, dLx, dLy, h_fd, want, S, G, base, basis, mod_foot, par, dt, n_steps,
                  method, zref, Q, Sz, Sp, crot):
    """Cost (14) without the penalty, J_s(Δx), and if ``want`` its Gauss-Newton gradient (2,)
    and Hessian (2, 2) from forward-difference sensitivities. Returns (J, g, H)."""
    x = x0.copy()
    xa = x0.copy()
    xb = x0.copy()
    nx = np.empty(6)
    y = np.empty(6)
    J = 0.0
    gr = np.zeros(2)
    H = np.zeros((2, 2))
    e = np.empty(6)
    s1 = np.empty(6)
    s2 = np.empty(6)
    for k in range(n_steps + 1):
        w = dt if 0 < k < n_steps else 0.5 * dt
        for i in range(6):
            e[i] = x[i] - zref[i]
        J += w * quadratic_form(e, Q)
        if want:
            for i in range(6):
                s1[i] = (xa[i] - x[i]) / h_fd
                s2[i] = (xb[i] - x[i]) / h_fd
            gr[0] += 2.0 * w * bilinear_form(s1, Q, e)
            gr[1] += 2.0 * w * bilinear_form(s2, Q, e)
            H[0, 0] += 2.0 * w * quadratic_form(s1, Q)
            H[1, 1] += 2.0 * w * quadratic_form(s2, Q)
            H[0, 1] += 2.0 * w * bilinear_form(s1, Q, s2)
        if k == n_steps:
            break
        _spatial_step(x, nx, y, k, dLx, dLy, S, G, base, basis, mod_foot, par, dt, method,
                      crot)
        x[:] = nx
        if want:
            _spatial_step(xa, nx, y, k, dLx + h_fd, dLy, S, G, base, basis, mod_foot, par, dt,
                          method, crot)
            xa[:] = nx
            _spatial_step(xb, nx, y, k, dLx, dLy + h_fd, S, G, base, basis, mod_foot, par, dt,
                          method, crot)
            xb[:] = nx
    J += quadratic_form(e, Sz) + Sp[0, 0] * dLx * dLx + 2.0 * Sp[0, 1] * dLx * dLy \
        + Sp[1, 1] * dLy * dLy
    if want:
        gr[0] += 2.0 * bilinear_form(s1, Sz, e) + 2.0 * (Sp[0, 0] * dLx + Sp[0, 1] * dLy)
        gr[1] += 2.0 * bilinear_form(s2, Sz, e) + 2.0 * (Sp[0, 1] * dLx + Sp[1, 1] * dLy)
        H[0, 0] += 2.0 * quadratic_form(s1, Sz) + 2.0 * Sp[0, 0]
        H[1, 1] += 2.0 * quadratic_form(s2, Sz) + 2.0 * Sp[1, 1]
        H[0, 1] += 2.0 * bilinear_form(s1, Sz, s2) + 2.0 * Sp[0, 1]
    H[1, 0] = H[0, 1]
    if not math.isfinite(J):
        J = np.inf
    return J, gr, H
