"""Numba kernels of the velocity IK (:mod:`lola.control.inverse_kinematics`): the damped
least squares, the rotation error and quaternion integration, the task kinematics and SSV
points of the internal model, and one IK cycle (tasks, null-space terms, joint limits)."""

import math

from numba import njit
import numpy as np

from lola.geometry.ssv_kernels import core_closest_points
from lola.robot.kinematics import (
    momentum_matrix_kernel,
    mul33,
    point_jacobian_kernel,
    tree_poses_into,
)


@njit(cache=True, nogil=True)
def _gram(J):
    """J J^T (m, m) of J (m, n)."""
    m, n = J.shape
    M = np.zeros((m, m))
    for i in range(m):
        for j in range(i, m):
            s = 0.0
            for k in range(n):
                s += J[i, k] * J[j, k]
            M[i, j] = s
            M[j, i] = s
    return M


@njit(cache=True, nogil=True)
def _cholesky(M: np.ndarray, shift: float) -> np.ndarray:
    """Lower Cholesky factor of M + shift I (pivots floored at 1e-300)."""
    n = M.shape[0]
    L = np.zeros_like(M)
    for j in range(n):
        s = M[j, j] + shift
        for k in range(j):
            s -= L[j, k] * L[j, k]
        if s < 1e-300:
            s = 1e-300
        ljj = math.sqrt(s)
        L[j, j] = ljj
        for i in range(j + 1, n):
            s = M[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            L[i, j] = s / ljj
    return L


@njit(cache=True, nogil=True)
def _chol_solve_inplace(L: np.ndarray, X: np.ndarray) -> None:
    """Solve (L L^T) X = X for all columns of X, in place."""
    n = L.shape[0]
    for c in range(X.shape[1]):
        for i in range(n):
            s = X[i, c]
            for k in range(i):
                s -= L[i, k] * X[k, c]
            X[i, c] = s / L[i, i]
        for i in range(n - 1, -1, -1):
            s = X[i, c]
            for k in range(i + 1, n):
                s -= L[k, i] * X[k, c]
            X[i, c] = s / L[i, i]


@njit(cache=True, nogil=True)
def damped_least_squares(
    J: np.ndarray, R: np.ndarray, x_warm: np.ndarray, threshold: float, lam_max: float
) -> tuple[np.ndarray, float, float]:
    """``Y = J^T (J J^T + lambda^2 I)^-1 R`` with adaptive damping.

    J: (m, n); R: (m, k); x_warm: (m,) start vector of the inverse iteration for the
    smallest eigenvalue of J J^T, overwritten with the new estimate's eigenvector.
    Returns (Y (n, k), lambda^2, sigma_min).
    """
    m, n = J.shape
    M = _gram(J)
    # Smallest eigenvalue of M by inverse iteration (warm start, 3 sweeps).
    scale = 0.0
    for i in range(m):
        scale = max(scale, M[i, i])
    L = _cholesky(M, 1e-12 * (scale + 1e-30))
    x = x_warm.reshape(m, 1).copy()
    nx = math.sqrt(np.sum(x * x))
    if not nx > 0.0 or not math.isfinite(nx):
        x[:, 0] = 1.0
        nx = math.sqrt(m)
    x /= nx
    rq = 0.0
    for _ in range(3):
        y = x.copy()
        _chol_solve_inplace(L, y)
        rq = np.sum(x * y)  # x^T M^-1 x <= 1 / sigma_min^2
        ny = math.sqrt(np.sum(y * y))
        x = y / ny
    x_warm[:] = x[:, 0]
    sig2 = 1.0 / rq if rq > 0.0 else 0.0
    thr2 = threshold * threshold
    lam2 = 0.0
    if sig2 < thr2:
        lam2 = lam_max * lam_max * (1.0 - sig2 / thr2)
    if lam2 > 0.0:
        L = _cholesky(M, lam2)
    X = R.copy()
    _chol_solve_inplace(L, X)
    Y = np.zeros((n, R.shape[1]))
    for c in range(R.shape[1]):
        for k in range(n):
            s = 0.0
            for i in range(m):
                s += J[i, k] * X[i, c]
            Y[k, c] = s
    return Y, lam2, math.sqrt(max(sig2, 0.0))


@njit(cache=True, nogil=True)
def pair_distance_gradients(pairs, act, nrm, st, a0, a1, ssv_body, origin_W, Jw, Jv):
    """d(d_k)/dv (len(act), nv) of leg SSV pair distances: ``n^T (v_a - v_b)`` of the core
    witness points ``a0 + s (a1 - a0)`` fixed on their bodies, from the body Jacobians at
    the body origins (Jw, Jv: (n_bodies, 3, nv) in W; :func:`_add_point_gradient`)."""
    G = np.zeros((act.shape[0], Jw.shape[2]))
    for row in range(act.shape[0]):
        k = act[row]
        n0, n1, n2 = nrm[k, 0], nrm[k, 1], nrm[k, 2]
        for side in range(2):
            ssv = pairs[k, side]
            sgn = 1.0 if side == 0 else -1.0
            s = st[k, side]
            b = ssv_body[ssv]
            _add_point_gradient(G, row, sgn, a0[ssv, 0] + s * (a1[ssv, 0] - a0[ssv, 0]),
                                a0[ssv, 1] + s * (a1[ssv, 1] - a0[ssv, 1]),
                                a0[ssv, 2] + s * (a1[ssv, 2] - a0[ssv, 2]), n0, n1, n2, b,
                                origin_W, Jw, Jv)
    return G


@njit(cache=True, nogil=True, inline="always")
def _add_point_gradient(G, row, sgn, p0, p1, p2, n0, n1, n2, b, origin_W, Jw, Jv):
    """G[row] += sgn n^T v_p of the point p fixed on body b: ``v_p = v_o + w x (p - o)``
    from the body Jacobians at the origins, and ``n . (w x r) = w . (r x n)``."""
    r0 = p0 - origin_W[b, 0]
    r1 = p1 - origin_W[b, 1]
    r2 = p2 - origin_W[b, 2]
    c0 = r1 * n2 - r2 * n1  # r x n
    c1 = r2 * n0 - r0 * n2
    c2 = r0 * n1 - r1 * n0
    for j in range(G.shape[1]):
        G[row, j] += sgn * (n0 * Jv[b, 0, j] + n1 * Jv[b, 1, j] + n2 * Jv[b, 2, j]
                            + c0 * Jw[b, 0, j] + c1 * Jw[b, 1, j] + c2 * Jw[b, 2, j])


@njit(cache=True, nogil=True)
def rotation_error(R_target: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Rotation vector (3,) [rad] of R_target R^T, in W: the rotation taking R to R_target."""
    E = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            E[i, j] = R_target[i, 0] * R[j, 0] + R_target[i, 1] * R[j, 1] + R_target[i, 2] * R[j, 2]
    tr = E[0, 0] + E[1, 1] + E[2, 2]
    # Quaternion of E (Shepperd), w >= 0.
    if tr > 0.0:
        s = math.sqrt(tr + 1.0) * 2.0
        w = 0.25 * s
        x = (E[2, 1] - E[1, 2]) / s
        y = (E[0, 2] - E[2, 0]) / s
        z = (E[1, 0] - E[0, 1]) / s
    elif E[0, 0] > E[1, 1] and E[0, 0] > E[2, 2]:
        s = math.sqrt(1.0 + E[0, 0] - E[1, 1] - E[2, 2]) * 2.0
        w = (E[2, 1] - E[1, 2]) / s
        x = 0.25 * s
        y = (E[0, 1] + E[1, 0]) / s
        z = (E[0, 2] + E[2, 0]) / s
    elif E[1, 1] > E[2, 2]:
        s = math.sqrt(1.0 + E[1, 1] - E[0, 0] - E[2, 2]) * 2.0
        w = (E[0, 2] - E[2, 0]) / s
        x = (E[0, 1] + E[1, 0]) / s
        y = 0.25 * s
        z = (E[1, 2] + E[2, 1]) / s
    else:
        s = math.sqrt(1.0 + E[2, 2] - E[0, 0] - E[1, 1]) * 2.0
        w = (E[1, 0] - E[0, 1]) / s
        x = (E[0, 2] + E[2, 0]) / s
        y = (E[1, 2] + E[2, 1]) / s
        z = 0.25 * s
    if w < 0.0:
        w, x, y, z = -w, -x, -y, -z
    nv = math.sqrt(x * x + y * y + z * z)
    out = np.zeros(3)
    if nv < 1e-15:
        return out
    angle = 2.0 * math.atan2(nv, w)
    out[0] = angle * x / nv
    out[1] = angle * y / nv
    out[2] = angle * z / nv
    return out


@njit(cache=True, nogil=True)
def integrate_quaternion(q_wxyz: np.ndarray, w_W: np.ndarray, dt_s: float) -> np.ndarray:
    """Quaternion of exp([w_W] dt) R(q): rotation by the world-frame rate w_W over dt."""
    th = math.sqrt(w_W[0] ** 2 + w_W[1] ** 2 + w_W[2] ** 2) * dt_s
    if th < 1e-12:
        dw, dx, dy, dz = 1.0, 0.5 * w_W[0] * dt_s, 0.5 * w_W[1] * dt_s, 0.5 * w_W[2] * dt_s
    else:
        sh = math.sin(0.5 * th) / th * dt_s
        dw, dx, dy, dz = math.cos(0.5 * th), sh * w_W[0], sh * w_W[1], sh * w_W[2]
    w, x, y, z = q_wxyz[0], q_wxyz[1], q_wxyz[2], q_wxyz[3]
    out = np.empty(4)
    out[0] = dw * w - dx * x - dy * y - dz * z
    out[1] = dw * x + dx * w + dy * z - dz * y
    out[2] = dw * y - dx * z + dy * w + dz * x
    out[3] = dw * z + dx * y - dy * x + dz * w
    n = math.sqrt(out[0] ** 2 + out[1] ** 2 + out[2] ** 2 + out[3] ** 2)
    return out / n


@njit(cache=True, nogil=True)
def _yield(dq, vj, s_lo, s_hi):
    """:func:`lola.control.nullspace.yield_to_limits` of the joint part ``dq[vj]``."""
    f = 1.0
    for i in range(vj.shape[0]):
        d = dq[vj[i]]
        if d < 0.0 and s_lo[i] > 0.0:
            f = min(f, 1.0 - s_lo[i])
        elif d > 0.0 and s_hi[i] > 0.0:
            f = min(f, 1.0 - s_hi[i])
    return min(1.0, max(0.0, f))


@njit(cache=True, nogil=True)
def _task_errors(x_pos, x_rot, p_com, R_WB, R_S, p_S):
    """e (18,): the task errors [CoM, body rotation, right sole rotation and position, left
    sole rotation and position] of the targets x_pos, x_rot (see :func:`ik_cycle`)."""
    e = np.empty(18)
    for i in range(3):
        e[i] = x_pos[0, i] - p_com[i]
    e[3:6] = rotation_error(x_rot[0], R_WB)
    for k in range(2):
        r = 6 + 6 * k
        e[r:r + 3] = rotation_error(x_rot[1 + k], R_S[k])
        for i in range(3):
            e[r + 3 + i] = x_pos[1 + k, i] - p_S[k, i]
    return e


@njit(cache=True, nogil=True)
def _limit_and_posture_terms(q, qj_idx, vj_idx, nv, lower, upper, band, w_limits,
                             posture_nom, posture_w, w_posture, alpha):
    """(qj, qdot0, s_lo, s_hi): the joint angles, the nullspace velocity of the joint-limit
    and posture gradients, and the limit activations at the lower and upper bands."""
    nj = qj_idx.shape[0]
    qj = np.empty(nj)
    for i in range(nj):
        qj[i] = q[qj_idx[i]]
    qdot0 = np.zeros(nv)
    s_lo = np.zeros(nj)
    s_hi = np.zeros(nj)
    for i in range(nj):
        g = 0.0
        b = min(band[i], 0.5 * (upper[i] - lower[i]))
        if b > 0.0:
            lo = (lower[i] + b - qj[i]) / b
            hi = (qj[i] - (upper[i] - b)) / b
            s_lo[i] = max(0.0, lo)
            s_hi[i] = max(0.0, hi)
            if w_limits > 0.0:
                if lo > 0.0:
                    g -= w_limits * 2.0 * lo / b
                elif hi > 0.0:
                    g += w_limits * 2.0 * hi / b
        if w_posture > 0.0:
            g += w_posture * posture_w[i] * (qj[i] - posture_nom[i])
        qdot0[vj_idx[i]] = -alpha * g
    return qj, qdot0, s_lo, s_hi


@njit(cache=True, nogil=True)
def ik_cycle(J, p_com, R_WB, R_S, p_S, x_pos, x_rot, xdot, K, dt, q, qj_idx, vj_idx, bq, bv,
              lower, upper, band, w_limits, posture_nom, posture_w, w_posture, alpha,
              qdot_c, has_c, mom_v, use_mom, w_mom, mu, a_z, x_warm, thr, lam_max, v_max,
              diag_lz):
    """The numerical part of :meth:`VelocityIK.step` (see there and the module docstring):
    task errors, nullspace terms, damped least squares, momentum term, speed limit and
    integration with the joint clamp. x_pos: (3, 3) rows CoM, right, left sole; x_rot:
    (3, 3, 3) body, right, left; R_S, p_S: the soles' current poses (right, left).
    Returns (ok, q_new, qdot, e, lam2, sig_min, lz_task, lz, scale); ok False: a
    non-finite solution (nothing integrated)."""
    nv = J.shape[1]
    nj = qj_idx.shape[0]
    e = _task_errors(x_pos, x_rot, p_com, R_WB, R_S, p_S)
    xdot_cmd = np.empty(18)
    for i in range(18):
        xdot_cmd[i] = xdot[i] + min(K[i], 1.0 / dt) * e[i]
    qj, qdot0, s_lo, s_hi = _limit_and_posture_terms(
        q, qj_idx, vj_idx, nv, lower, upper, band, w_limits, posture_nom, posture_w, w_posture,
        alpha)
    nm = mom_v.shape[0] if use_mom else 0
    nc = 1 if has_c else 0
    R = np.empty((18, 1 + nc + nm))
    for i in range(18):
        s = 0.0
        for j in range(nv):
            s += J[i, j] * qdot0[j]
        R[i, 0] = xdot_cmd[i] - s
        if nc:
            s = 0.0
            for j in range(nv):
                s += J[i, j] * qdot_c[j]
            R[i, 1] = s
        for c in range(nm):
            R[i, 1 + nc + c] = J[i, mom_v[c]]
    Y, lam2, sig_min = damped_least_squares(J, R, x_warm, thr, lam_max)
    qdot = qdot0 + Y[:, 0]
    if nc:
        dq_c = qdot_c - Y[:, 1]
        if w_limits > 0.0:  # the collision motion yields near the joint limits
            dq_c *= _yield(dq_c, vj_idx, s_lo, s_hi)
        qdot += dq_c
    lz_task = math.nan
    lz = math.nan
    if nm:
        NS = -Y[:, 1 + nc:]
        for c in range(nm):
            NS[mom_v[c], c] += 1.0  # N S = S - J^+ J S
        lz_task = 0.0
        for j in range(nv):
            lz_task += a_z[j] * qdot[j]
        bvec = np.zeros(nm)
        for c in range(nm):
            for j in range(nv):
                bvec[c] += a_z[j] * NS[j, c]
        den = 0.0
        for c in range(nm):
            den += bvec[c] * bvec[c]
        z = -w_mom * bvec * lz_task / (den + mu)
        dq_mom = np.zeros(nv)
        for j in range(nv):
            for c in range(nm):
                dq_mom[j] += NS[j, c] * z[c]
        if w_limits > 0.0:  # the momentum term yields near the joint limits
            fade = _yield(dq_mom, vj_idx, s_lo, s_hi)
            dq_mom *= fade
            z = z * fade
        qdot += dq_mom
        lz = lz_task
        for c in range(nm):
            lz += bvec[c] * z[c]
    for j in range(nv):
        if not math.isfinite(qdot[j]):
            return False, q, qdot, e, lam2, sig_min, lz_task, lz, 1.0
    vmax = 0.0
    for i in range(nj):
        vmax = max(vmax, abs(qdot[vj_idx[i]]))
    scale = 1.0
    if vmax > v_max:
        scale = v_max / vmax
        qdot *= scale
    if nm:
        lz *= scale
    elif diag_lz:
        lz_task = 0.0
        for j in range(nv):
            lz_task += a_z[j] * qdot[j]
        lz = lz_task
    q_new = q.copy()
    q_new[bq:bq + 4] = integrate_quaternion(q[bq:bq + 4], qdot[bv:bv + 3], dt)
    for i in range(3):
        q_new[bq + 4 + i] = q[bq + 4 + i] + dt * qdot[bv + 3 + i]
    for i in range(nj):
        v = qj[i] + dt * qdot[vj_idx[i]]
        v = min(max(v, lower[i]), upper[i])
        q_new[qj_idx[i]] = v
        qdot[vj_idx[i]] = (v - qj[i]) / dt  # consistent with the clamp
    return True, q_new, qdot, e, lam2, sig_min, lz_task, lz, scale


@njit(cache=True, nogil=True)
def jjt_factor(J):
    """Lower Cholesky factor of J J^T + 1e-9 trace(J J^T) I (the minimum-norm map)."""
    m, n = J.shape
    M = _gram(J)
    tr = 0.0
    for i in range(m):
        tr += M[i, i]
    return _cholesky(M, 1e-9 * (tr + 1e-30))


@njit(cache=True, nogil=True)
def task_gradient(L, J, g_v):
    """(J J^T)^-1 J g_v with the factor L of :func:`jjt_factor`: (J^+)^T g_v."""
    m, n = J.shape
    x = np.zeros((m, 1))
    for i in range(m):
        s = 0.0
        for k in range(n):
            s += J[i, k] * g_v[k]
        x[i, 0] = s
    _chol_solve_inplace(L, x)
    return x[:, 0]


@njit(cache=True, nogil=True)
def task_change_yield(L, J, dx, q, qj_idx, vj_idx, lower, upper, band):
    """yield_to_limits of the joint motion J^+ dx (see VelocityIK.limit_yield)."""
    m, n = J.shape
    x = dx.copy().reshape(m, 1)
    _chol_solve_inplace(L, x)
    dq = np.zeros(n)
    for k in range(n):
        s = 0.0
        for i in range(m):
            s += J[i, k] * x[i, 0]
        dq[k] = s
    nj = qj_idx.shape[0]
    s_lo = np.zeros(nj)
    s_hi = np.zeros(nj)
    for i in range(nj):
        b = min(band[i], 0.5 * (upper[i] - lower[i]))
        qi = q[qj_idx[i]]
        s_lo[i] = max(0.0, (lower[i] + b - qi) / b)
        s_hi[i] = max(0.0, (qi - (upper[i] - b)) / b)
    return _yield(dq, vj_idx, s_lo, s_hi)


@njit(cache=True, nogil=True)
def task_kinematics(q, parent, q_index, v_index, R_PF, p_PF, R_MC, p_MC, axis, mass, com_B,
                     I_cm_B, sole_body, R_BS, p_BS, R_WB, p_WB, a_W, o_W, A, p_com, J, R_S,
                     p_S, a_z, Jtmp):
    """The tree's poses (R_WB, p_WB, a_W, o_W) at q, then the task Jacobian J (18, nv)
    (rows as the module docstring; the floating base is body 0 with v columns 0-5), the
    CoM p_com, the sole poses (R_S, p_S) and a_z (nv,): the vertical angular momentum
    about the CoM per unit velocity. All in place."""
    tree_poses_into(q, parent, q_index, R_PF, p_PF, R_MC, p_MC, axis, R_WB, p_WB, a_W, o_W)
    momentum_matrix_kernel(R_WB, p_WB, parent, v_index, a_W, o_W, mass, com_B, I_cm_B, A, p_com)
    m = 0.0
    for i in range(mass.shape[0]):
        m += mass[i]
    nv = J.shape[1]
    rx, ry = p_com[0] - p_WB[0, 0], p_com[1] - p_WB[0, 1]
    for c in range(nv):
        for r in range(3):
            J[r, c] = A[3 + r, c] / m
            J[3 + r, c] = 0.0
        a_z[c] = A[2, c] - (rx * A[4, c] - ry * A[3, c])
    for r in range(3):
        J[3 + r, r] = 1.0
    for k in range(2):
        b = sole_body[k]
        for r in range(3):
            acc = p_WB[b, r]
            for i in range(3):
                acc += R_WB[b, r, i] * p_BS[k, i]
            p_S[k, r] = acc
        mul33(R_WB[b], R_BS[k], R_S[k])
        point_jacobian_kernel(b, p_S[k], parent, v_index, a_W, o_W, Jtmp)
        for r in range(6):
            for c in range(nv):
                J[6 + 6 * k + r, c] = Jtmp[r, c]


@njit(cache=True, nogil=True)
def ssv_points_world(R_WB, p_WB, ssv_tree_body, pts_B, body_tree_index, a0, a1, origin_W):
    """The leg SSVs' end points a0, a1 (n, 3) in W from their body-frame points pts_B
    (n, 2, 3) on tree bodies ``ssv_tree_body``, and the origins (nb, 3) of the SSV
    bodies (tree indices ``body_tree_index``). In place."""
    for n in range(pts_B.shape[0]):
        b = ssv_tree_body[n]
        for r in range(3):
            acc0 = p_WB[b, r]
            acc1 = p_WB[b, r]
            for i in range(3):
                acc0 += R_WB[b, r, i] * pts_B[n, 0, i]
                acc1 += R_WB[b, r, i] * pts_B[n, 1, i]
            a0[n, r] = acc0
            a1[n, r] = acc1
    for k in range(body_tree_index.shape[0]):
        for r in range(3):
            origin_W[k, r] = p_WB[body_tree_index[k], r]


@njit(cache=True, nogil=True)
def body_jacobians(body_tree_index, p_WB, parent, v_index, a_W, o_W, Jw, Jv, Jtmp):
    """J_w, J_v (nb, 3, nv) in W of the bodies ``body_tree_index`` at their origins, in
    place."""
    for k in range(body_tree_index.shape[0]):
        b = body_tree_index[k]
        point_jacobian_kernel(b, p_WB[b], parent, v_index, a_W, o_W, Jtmp)
        for r in range(3):
            for c in range(Jtmp.shape[1]):
                Jw[k, r, c] = Jtmp[r, c]
                Jv[k, r, c] = Jtmp[3 + r, c]


@njit(cache=True, nogil=True)
def leg_obstacle_distances(a0, a1, radius, kind, legs, P, obs_kind, obs_radius, owner,
                           n_owner, d, w_leg, nrm):
    """For each leg SSV ``legs[i]`` (end points a0, a1 (n, 3) in W, radius, kind) and each
    obstacle o of E (its SSVs: core points P (m, 3, 3), kinds, radii, owner index in
    [0, n_owner)): the smallest signed distance over o's SSVs d[i, o] [m], the witness
    point on the leg SSV's core w_leg[i, o] and the unit normal from the obstacle to it
    nrm[i, o] (zero when the cores touch). In place; d is +inf for an obstacle without
    SSVs."""
    Pa = np.empty((3, 3))
    for i in range(legs.shape[0]):
        s = legs[i]
        for r in range(3):
            Pa[0, r] = a0[s, r]
            Pa[1, r] = a1[s, r]
            Pa[2, r] = a1[s, r]
        for o in range(n_owner):
            d[i, o] = np.inf
        for j in range(P.shape[0]):
            dc, xa, xb = core_closest_points(Pa, kind[s], P[j], obs_kind[j])
            dist = dc - radius[s] - obs_radius[j]
            o = owner[j]
            if dist < d[i, o]:
                d[i, o] = dist
                for r in range(3):
                    w_leg[i, o, r] = xa[r]
                    nrm[i, o, r] = (xa[r] - xb[r]) / dc if dc > 1e-12 else 0.0


@njit(cache=True, nogil=True)
def point_distance_gradients(points, nrm, bodies, origin_W, Jw, Jv):
    """d(d_k)/dv (k, nv) of distances whose witness point points[k] (W) is fixed on SSV
    body bodies[k] and moves along the unit normal nrm[k] away from a fixed obstacle:
    ``n^T v_p`` (:func:`_add_point_gradient`)."""
    G = np.zeros((points.shape[0], Jw.shape[2]))
    for k in range(points.shape[0]):
        _add_point_gradient(G, k, 1.0, points[k, 0], points[k, 1], points[k, 2], nrm[k, 0],
                            nrm[k, 1], nrm[k, 2], bodies[k], origin_W, Jw, Jv)
    return G
