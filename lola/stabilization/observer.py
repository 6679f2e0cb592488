"""State observer of the prediction models (paper 5.2).

An extended Kalman filter per direction (x sagittal, y frontal) on the nonlinear planar
model (1) of :mod:`lola.stabilization.prediction`, with the IMU's absolute
inclination and inclination rate ``(φ_m, φ̇_m)`` as measurements. Model errors and
external disturbances are compensated by augmenting the state with a disturbance torque
``τ_d`` on φ, modelled as a random walk:

    x = [z, φ, ż, φ̇, τ_d],   x_{k+1} = f_RK4(x_k; τ_d) + w_k,   y_k = [φ, φ̇] + v_k.

The model's inputs (the ideal trajectories in T and the current foot modifications) are
taken at the half steps of each filter step from a
:class:`~lola.planning.prediction_trajectories.PredictionTrajectories`. The Jacobian of the
propagation is a central finite difference; the measurement update is sequential per
channel (Joseph form). The measurements correct φ, φ̇ and τ_d only: the vertical states
z, ż follow the model (a Schmidt "consider" update, the Joseph form keeping P right for
that gain). They are barely observable through φ, and with IMU noise and a lateral
modification their correction once pumped the y model into a flight of metres.
Inclinations are in the heading axes of T (``φ_x`` forward tilt,
``φ_y`` tilt toward +y; see :func:`inclinations_from_orientation`).

Frame changes: each ideal-motion plan has its own frame T (origin under its first stance
foot). When the trajectories of a new plan arrive, the state is re-expressed in the new T
(:func:`reexpress_in_frame`): the same configuration rotated about another origin has
another vertical offset, ``z₂ = z₁ − sin φ Δh + (cos φ − 1) Δz`` and
``ż₂ = ż₁ − φ̇ (cos φ Δh + sin φ Δz)`` for an origin shift (Δh, Δz) along the direction;
φ, φ̇ and τ_d are frame independent.

Measurement rejection: a channel that is NaN/inf or out of range
(``|φ| > max_abs_inclination_rad``, ``|φ̇| > max_abs_rate_rad_per_s``) is not used; the
filter then only predicts, and a warning is logged at most every ``warning_interval_s``.
A non-finite estimate (which should not happen) resets the filter to the upright state
with an error log. The output is never NaN.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import logging
import math

from numba import njit
import numpy as np

from lola.planning.prediction_trajectories import FootOffsets, PredictionTrajectories
from lola.stabilization.prediction.config import INTEGRATORS, PredictionModelConfig
from lola.stabilization.prediction.planar import planar_problem_data, planar_step

logger = logging.getLogger(__name__)

_NO_OFFSETS = FootOffsets()  # read only

__all__ = ["InclinationObserver", "ObserverConfig", "ObserverEstimate",
           "inclinations_from_orientation", "reexpress_in_frame"]

_NX = 5


def inclinations_from_orientation(R_WB: np.ndarray, w_WB: np.ndarray | None = None,
                                  yaw_rad: float | None = None):
    """Inclinations (φ_x, φ_y) [rad] of the upper body and, if ``w_WB`` (angular velocity in
    W [rad/s]) is given, their rates, in the heading axes of yaw ``yaw_rad`` (default the
    body's own yaw). Convention of the prediction models: ``R_tilt = R_y(φ_x) R_x(−φ_y)``,
    so the body z axis in heading axes is (sin φ_x cos φ_y, sin φ_y, cos φ_x cos φ_y).
    Returns (phi (2,), phidot (2,) or None)."""
    R = np.asarray(R_WB, dtype=float).reshape(3, 3)
    yaw = math.atan2(R[1, 0], R[0, 0]) if yaw_rad is None else float(yaw_rad)
    c, s = math.cos(yaw), math.sin(yaw)
    Rz_T = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])  # W -> heading axes
    ez = Rz_T @ R[:, 2]
    phi_y = math.asin(max(-1.0, min(1.0, ez[1])))
    phi_x = math.atan2(ez[0], ez[2])
    phi = np.array([phi_x, phi_y])
    if w_WB is None:
        return phi, None
    w = Rz_T @ np.asarray(w_WB, dtype=float).reshape(3)
    # ω = φ̇x e_y + R_y(φx) (−φ̇y e_x) (+ yaw rate about z, ignored)
    ca = math.cos(phi_x)
    phidot_y = -w[0] / ca if abs(ca) > 1e-6 else 0.0
    return phi, np.array([w[1], phidot_y])


@dataclass(frozen=True)
class ObserverConfig:
    """EKF settings (both directions share them).

    dt_s: filter step [s] (the IMU rate). model: prediction model parameters (contacts,
    stabilizer; its dt_s and integrator are not used, the filter steps one RK4 of dt_s).
    process_noise_std: per sqrt(s) of [z (m), φ (rad), ż (m/s), φ̇ (rad/s)].
    disturbance_random_walk_Nm: std of τ_d's random walk per sqrt(s) [N m].
    inclination_noise_std_rad, rate_noise_std_rad_per_s: measurement noise.
    initial_std: P0 standard deviations of [z, φ, ż, φ̇, τ_d].
    max_abs_inclination_rad, max_abs_rate_rad_per_s: measurements beyond are rejected.
    max_abs_disturbance_Nm: the τ_d estimate is clamped to this.
    warning_interval_s: at most one rejection warning per interval (per observer).
    """

    dt_s: float = 0.001
    model: PredictionModelConfig = field(default_factory=PredictionModelConfig)
    process_noise_std: tuple[float, float, float, float] = (1e-3, 1e-3, 0.05, 0.2)
    disturbance_random_walk_Nm: float = 200.0
    inclination_noise_std_rad: float = 2e-3
    rate_noise_std_rad_per_s: float = 1e-2
    initial_std: tuple[float, float, float, float, float] = (1e-3, 0.02, 0.01, 0.1, 20.0)
    max_abs_inclination_rad: float = 0.8
    max_abs_rate_rad_per_s: float = 10.0
    max_abs_disturbance_Nm: float = 300.0
    warning_interval_s: float = 1.0

    def __post_init__(self) -> None:
        if not (self.dt_s > 0.0 and math.isfinite(self.dt_s)):
            raise ValueError(f"ObserverConfig: dt_s must be positive, got {self.dt_s}")
        vals = (*self.process_noise_std, self.disturbance_random_walk_Nm,
                self.inclination_noise_std_rad, self.rate_noise_std_rad_per_s,
                *self.initial_std, self.max_abs_inclination_rad, self.max_abs_rate_rad_per_s,
                self.max_abs_disturbance_Nm)
        if not all(math.isfinite(v) and v >= 0.0 for v in vals):
            raise ValueError(f"ObserverConfig: noise and limits must be finite and >= 0: {vals}")
        if self.inclination_noise_std_rad <= 0.0 or self.rate_noise_std_rad_per_s <= 0.0:
            raise ValueError("ObserverConfig: measurement noise std must be > 0")


@dataclass(frozen=True)
class ObserverEstimate:
    """Observer output at t_s.

    z: (2, 4) model states [z (m), φ (rad), ż (m/s), φ̇ (rad/s)] for the x (row 0) and y
    (row 1) models (the z0 of the adaptation). disturbance_Nm: (2,) τ_d estimates.
    std: (2, 5) standard deviations of [z, φ, ż, φ̇, τ_d]. used: (2, 2) whether the φ and φ̇
    measurements of each direction were used in this update. n_rejected: samples
    rejected since the start.
    """

    t_s: float
    z: np.ndarray
    disturbance_Nm: np.ndarray
    std: np.ndarray
    used: np.ndarray
    n_rejected: int

    @property
    def z_x(self) -> np.ndarray:
        return self.z[0]

    @property
    def z_y(self) -> np.ndarray:
        return self.z[1]


@njit(cache=True, error_model="numpy", nogil=True)
def _propagate(x, ax, D, par, dt, method, tau_max):
    """One model step of the augmented state (τ_d constant)."""
    p = par.copy()
    td = x[4]
    if td > tau_max:
        td = tau_max
    elif td < -tau_max:
        td = -tau_max
    p[12 + ax] = td
    z, ph, zd, phd = planar_step(x[0], x[1], x[2], x[3], 0, ax, 0.0, D, p, dt, method)
    out = np.empty(5)
    out[0] = z
    out[1] = ph
    out[2] = zd
    out[3] = phd
    out[4] = td
    return out


@njit(cache=True, error_model="numpy", nogil=True)
def _mat_abat(A, B):
    """A B Aᵀ for small square matrices (numba without BLAS)."""
    n = A.shape[0]
    T = np.zeros((n, n))
    for i in range(n):
        for k in range(n):
            a = A[i, k]
            if a != 0.0:
                for j in range(n):
                    T[i, j] += a * B[k, j]
    out = np.zeros((n, n))
    for i in range(n):
        for j in range(n):
            acc = 0.0
            for k in range(n):
                acc += T[i, k] * A[j, k]
            out[i, j] = acc
    return out


@njit(cache=True, error_model="numpy", nogil=True)
def _ekf_step(x, P, ax, D, par, dt, method, Qd, y, valid, Rm, tau_max):
    """EKF predict + sequential update. Returns (x, P)."""
    xn = _propagate(x, ax, D, par, dt, method, tau_max)
    F = np.empty((5, 5))
    eps = np.array([1e-6, 1e-5, 1e-5, 1e-4, 1e-2])
    for i in range(5):
        xp = x.copy()
        xm = x.copy()
        xp[i] += eps[i]
        xm[i] -= eps[i]
        fp = _propagate(xp, ax, D, par, dt, method, tau_max)
        fm = _propagate(xm, ax, D, par, dt, method, tau_max)
        for r in range(5):
            F[r, i] = (fp[r] - fm[r]) / (2.0 * eps[i])
    Pn = _mat_abat(F, P)
    for i in range(5):
        Pn[i, i] += Qd[i]
    # sequential scalar updates: channel 0 -> state 1 (φ), channel 1 -> state 3 (φ̇)
    for ch in range(2):
        if not valid[ch]:
            continue
        si = 1 if ch == 0 else 3
        S = Pn[si, si] + Rm[ch]
        K = Pn[:, si] / S
        # z, ż are not corrected (Schmidt "consider" update: module docstring)
        K[0] = 0.0
        K[2] = 0.0
        innov = y[ch] - xn[si]
        for r in range(5):
            xn[r] += K[r] * innov
        # Joseph form: (I - K h) P (I - K h)^T + K R K^T with h = e_si
        IKH = np.eye(5)
        for r in range(5):
            IKH[r, si] -= K[r]
        Pn = _mat_abat(IKH, Pn)
        for r in range(5):
            for c in range(5):
                Pn[r, c] += K[r] * Rm[ch] * K[c]
    # symmetrize
    for r in range(5):
        for c in range(r + 1, 5):
            m = 0.5 * (Pn[r, c] + Pn[c, r])
            Pn[r, c] = m
            Pn[c, r] = m
    if xn[4] > tau_max:
        xn[4] = tau_max
    elif xn[4] < -tau_max:
        xn[4] = -tau_max
    return xn, Pn


@njit(cache=True, error_model="numpy", nogil=True)
def _filter_step(x, P, phi_m, phidot_m, t0, dt, grid_t0, grid_dt, r, v, a, ground,
                 swing_table, off_position, off_velocity, off_acceleration, off_target,
                 off_t_end, comp_weights, comp_tau_s, comp_max_rad, mb, mf, par, method, Qd,
                 Rm, tau_max, max_phi, max_rate, P0_diag, used, reset):
    """One filter step of both directions from t0 to t0 + dt, in place: x (2, 5), P
    (2, 5, 5); used (2, 2) gets whether each measurement was used, reset (2,) whether a
    direction's estimate was not finite (then restarted upright with P0_diag). The model's
    inputs are the prediction problem's (:func:`planar_problem_data`, no modified foot);
    the other arguments are :meth:`InclinationObserver.update`'s, as arrays and numbers."""
    # the swing feet land where planned (as in the prediction): the landing compensation
    # of the inclination and rate estimates, weighted per direction
    phi = np.empty(2)
    rate = np.empty(2)
    for d in range(2):
        phi[d] = x[d, 1] * comp_weights[d]
        rate[d] = x[d, 3] * comp_weights[d]
    D = planar_problem_data(grid_t0, grid_dt, r, v, a, ground, swing_table, t0, dt, 3,
                             off_position, off_velocity, off_acceleration, off_target,
                             off_t_end, -1, -np.inf, np.inf, phi, rate, comp_max_rad,
                             comp_tau_s, mb, mf, 3)[6]
    valid = np.empty(2, dtype=np.bool_)
    y = np.empty(2)
    for d in range(2):
        valid[0] = math.isfinite(phi_m[d]) and abs(phi_m[d]) <= max_phi
        valid[1] = math.isfinite(phidot_m[d]) and abs(phidot_m[d]) <= max_rate
        y[0] = phi_m[d] if valid[0] else 0.0
        y[1] = phidot_m[d] if valid[1] else 0.0
        used[d, 0] = valid[0]
        used[d, 1] = valid[1]
        xn, Pn = _ekf_step(x[d], P[d], d, D, par, dt, method, Qd, y, valid, Rm, tau_max)
        finite = True
        for i in range(5):
            if not math.isfinite(xn[i]):
                finite = False
            for k in range(5):
                if not math.isfinite(Pn[i, k]):
                    finite = False
        reset[d] = not finite
        for i in range(5):
            x[d, i] = xn[i] if finite else 0.0
            for k in range(5):
                P[d, i, k] = Pn[i, k] if finite else (P0_diag[i] if i == k else 0.0)


def reexpress_in_frame(x: np.ndarray, delta_h_m: float, delta_z_m: float) -> np.ndarray:
    """State [z, φ, ż, φ̇, ...] of one direction re-expressed for a frame T whose origin is
    shifted by (delta_h_m along the direction, delta_z_m up): the horizontal part of the
    shift, second order in φ, is neglected like the model's horizontal translation."""
    out = np.array(x, dtype=float, copy=True)
    c, s = math.cos(out[1]), math.sin(out[1])
    out[0] = x[0] - s * delta_h_m + (c - 1.0) * delta_z_m
    out[2] = x[2] - x[3] * (c * delta_h_m + s * delta_z_m)
    return out


class InclinationObserver:
    """EKF state observer for the x and y prediction models (paper 5.2).

    Call :meth:`update` at every IMU sample with the measured inclinations and rates in
    the heading axes of T, the ideal trajectories and the current foot modifications.
    """

    def __init__(self, config: ObserverConfig | None = None) -> None:
        self.config = ObserverConfig() if config is None else config
        c = self.config
        k_c, d_c = c.model.contact()
        self._kc, self._dc = k_c, d_c
        self._method = INTEGRATORS[c.model.integrator]
        q = np.array([*c.process_noise_std, c.disturbance_random_walk_Nm]) ** 2 * c.dt_s
        self._Qd = q
        self._Rm = np.array([c.inclination_noise_std_rad ** 2, c.rate_noise_std_rad_per_s ** 2])
        self._last_warning_t = -np.inf
        self._n_rejected = 0
        self._n_rejected_reported = 0
        self._t = None
        self._used = np.zeros((2, 2), dtype=bool)
        self._reset = np.zeros(2, dtype=bool)
        self._P0_diag = np.asarray(c.initial_std, dtype=float) ** 2
        self._landing_weights = np.asarray(c.model.landing_compensation,
                                           dtype=float).reshape(2)
        self._par_of = (None, None)  # (trajectories, their model parameters)
        self._frame = None  # (origin_W (3,), yaw_W) of the trajectories last used
        self.reset()

    def reset(self, z_x=None, z_y=None) -> None:
        """Restart at the given states [z, φ, ż, φ̇] (default upright at rest), τ_d = 0."""
        c = self.config
        self._x = np.zeros((2, _NX))
        for d, z0 in enumerate((z_x, z_y)):
            if z0 is not None:
                z0 = np.asarray(z0, dtype=float).reshape(4)
                if not np.all(np.isfinite(z0)):
                    raise ValueError(f"InclinationObserver.reset: non-finite state {z0}")
                self._x[d, :4] = z0
        P0 = np.diag(np.asarray(c.initial_std, dtype=float) ** 2)
        self._P = np.stack((P0.copy(), P0.copy()))
        self._frame = None

    def _follow_frame(self, tr: PredictionTrajectories) -> None:
        """Re-express the state when the trajectories' frame T has moved."""
        origin = np.asarray(tr.origin_W, dtype=float)
        if self._frame is not None:
            o_prev, _ = self._frame
            d_W = origin - o_prev
            if float(np.abs(d_W).max()) > 1e-9:
                d_T = tr.world_to_heading(d_W[:2])
                for d in range(2):
                    self._x[d] = reexpress_in_frame(self._x[d], float(d_T[d]), float(d_W[2]))
        self._frame = (origin.copy(), float(tr.yaw_W))

    def _par(self, tr: PredictionTrajectories) -> np.ndarray:
        """The model parameters of the filter's steps on ``tr`` (kept while it is the same)."""
        if self._par_of[0] is tr:
            return self._par_of[1]
        m = self.config.model
        kp, kd, tm = (m.stabilizer_kp_Nm_per_rad, m.stabilizer_kd_Nms_per_rad,
                      m.stabilizer_max_torque_Nm)
        par = np.array([tr.m_body_kg, tr.m_foot_kg, self._kc, self._dc, m.gravity_m_per_s2,
                        1.0 if m.bilateral_contacts else 0.0, kp[0], kd[0], tm[0], kp[1],
                        kd[1], tm[1], 0.0, 0.0])
        self._par_of = (tr, par)
        return par

    def update(self, t_s: float, phi_m, phidot_m, trajectories: PredictionTrajectories,
               offsets: FootOffsets | None = None, dt_s: float | None = None
               ) -> ObserverEstimate:
        """One filter step ending at ``t_s``; returns :attr:`estimate`.

        phi_m, phidot_m: (2,) measured inclinations [rad] and rates [rad/s] (x, y), NaN for
        a missing sample. trajectories: the ideal motion (the model's inputs). offsets:
        foot modifications (default none). dt_s: step length (default config.dt_s).
        """
        self.step(t_s, phi_m, phidot_m, trajectories, offsets, dt_s)
        return self.estimate

    def step(self, t_s: float, phi_m, phidot_m, trajectories: PredictionTrajectories,
             offsets: FootOffsets | None = None, dt_s: float | None = None) -> None:
        """:meth:`update` without building the estimate (read :meth:`state_vector`)."""
        c = self.config
        dt = c.dt_s if dt_s is None else float(dt_s)
        if not (dt > 0.0 and math.isfinite(dt)):
            raise ValueError(f"InclinationObserver.update: dt_s must be positive, got {dt}")
        if not math.isfinite(t_s):
            raise ValueError(f"InclinationObserver.update: t_s is not finite: {t_s}")
        phi_m = np.asarray(phi_m, dtype=float).reshape(2)
        phidot_m = np.asarray(phidot_m, dtype=float).reshape(2)
        self._follow_frame(trajectories)
        tr = trajectories
        off = _NO_OFFSETS if offsets is None else offsets
        m = c.model
        _filter_step(self._x, self._P, phi_m, phidot_m, float(t_s) - dt, dt,
                     float(tr.t_s[0]), tr.dt_s, tr.r_T, tr.v_T, tr.a_T, tr.ground_z_T,
                     tr.swing_table, off.position, off.velocity, off.acceleration,
                     off.target, off.t_end_s, self._landing_weights,
                     float(m.landing_leak_time_constant_s), float(m.landing_max_rotation_rad),
                     float(tr.m_body_kg), float(tr.m_foot_kg), self._par(tr), self._method,
                     self._Qd, self._Rm, float(c.max_abs_disturbance_Nm),
                     float(c.max_abs_inclination_rad), float(c.max_abs_rate_rad_per_s),
                     self._P0_diag, self._used, self._reset)
        for d in range(2):
            if self._reset[d]:
                logger.error("observer: non-finite estimate in direction %s at t=%.3f s; "
                             "resetting to upright", "xy"[d], t_s)
        rejected = not bool(self._used.all())
        if rejected:
            self._n_rejected += 1
            if t_s - self._last_warning_t >= c.warning_interval_s:
                logger.warning(
                    "observer: rejected IMU sample(s) at t=%.3f s (phi=%s, rate=%s; "
                    "limits %.2f rad, %.1f rad/s); %d rejected since last warning; "
                    "predicting only", t_s, phi_m, phidot_m, c.max_abs_inclination_rad,
                    c.max_abs_rate_rad_per_s, self._n_rejected - self._n_rejected_reported)
                self._last_warning_t = t_s
                self._n_rejected_reported = self._n_rejected
        self._t = float(t_s)

    def state_vector(self) -> np.ndarray:
        """[z_x (z, φ, ż, φ̇), z_y (...), τ_d_x, τ_d_y] (10,): the estimate's states."""
        x = self._x
        return np.array([x[0, 0], x[0, 1], x[0, 2], x[0, 3], x[1, 0], x[1, 1], x[1, 2],
                         x[1, 3], x[0, 4], x[1, 4]])

    @property
    def estimate(self) -> ObserverEstimate:
        """The current estimate (copies)."""
        std = np.sqrt(np.maximum(np.stack((np.diag(self._P[0]), np.diag(self._P[1]))), 0.0))
        return ObserverEstimate(
            t_s=-math.inf if self._t is None else self._t,
            z=self._x[:, :4].copy(), disturbance_Nm=self._x[:, 4].copy(), std=std,
            used=self._used.copy(), n_rejected=self._n_rejected)
