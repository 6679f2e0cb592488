"""The prediction models prepared for one decision time (:class:`PredictionProblem`)."""

from __future__ import annotations

import math

import numpy as np

from lola.planning.prediction_trajectories import FootOffsets, PredictionTrajectories, StepChoice
from lola.stabilization.prediction.config import INTEGRATORS, PredictionModelConfig
from lola.stabilization.prediction.planar import (
    gauss_newton_planar,
    planar_costs_kernel,
    planar_eval_kernel,
    planar_problem_data,
    simulate_planar_kernel,
)
from lola.stabilization.prediction.spatial import simulate_spatial_kernel, spatial_eval_kernel

__all__ = [
    "PredictionProblem",
]


class PredictionProblem:
    """The prediction models prepared for one decision time: the ideal trajectories
    resampled over the horizon and the foot modifications set up.

    trajectories: the ideal motion in T. t_s: start of the horizon (the current time) [s].
    horizon_s: length (clipped to the data). step: the modified step (None: no foot is
    modified, ΔL has no effect). offsets: the current modification state of both feet.
    disturbance_torque_Nm: constant extra torque (x, y) on φ over the horizon.
    inclination_rad, inclination_rate_rad_per_s: (φ_x, φ_y) and their rates at t_s, for the
    landing compensation (:func:`landing_compensation_angles`). planar_axes: the directions
    (0 x, 1 y) whose planar model is prepared (the others cannot be evaluated; the spatial
    model is always available).
    """

    def __init__(self, trajectories: PredictionTrajectories, t_s: float, horizon_s: float,
                 config: PredictionModelConfig, step: StepChoice | None = None,
                 offsets: FootOffsets | None = None,
                 disturbance_torque_Nm: tuple[float, float] = (0.0, 0.0),
                 inclination_rad: tuple[float, float] = (0.0, 0.0),
                 inclination_rate_rad_per_s: tuple[float, float] = (0.0, 0.0),
                 planar_axes: tuple[int, ...] = (0, 1)) -> None:
        tr = trajectories
        axes_mask = 0
        for ax in planar_axes:
            if ax not in (0, 1):
                raise ValueError(f"PredictionProblem: planar axis must be 0 or 1, got {ax!r}")
            axes_mask |= 1 << ax
        self.planar_axes = tuple(sorted(set(planar_axes)))
        if not math.isfinite(t_s):
            raise ValueError(f"PredictionProblem: t_s is not finite: {t_s}")
        dt = float(config.dt_s)
        span = min(float(horizon_s), tr.t_end_s - t_s)
        self.n_steps = max(1, int(math.floor(span / dt + 1e-9)))
        self.dt_s = dt
        self.t_s = float(t_s)
        self.config = config
        self.trajectories = tr
        self.step = step
        self.method = INTEGRATORS[config.integrator]
        n_half = 2 * self.n_steps + 1
        off = FootOffsets() if offsets is None else offsets
        self.mod_foot = -1 if step is None else int(step.foot)
        wx, wy = config.landing_compensation
        phi_x, phi_y = inclination_rad
        rate_x, rate_y = inclination_rate_rad_per_s
        # the swing feet land where planned on the tilted robot (the controller's landing
        # compensation, :func:`landing_compensation_angles`): the stage samples are rotated
        phi = (wx * float(phi_x), wy * float(phi_y))
        rate = (wx * float(rate_x), wy * float(rate_y))
        if not all(map(math.isfinite, phi + rate)):
            raise ValueError("PredictionProblem: inclination or rate is not finite")
        self.mod, self.base, self.basis, S, G, self.crot, self.D = planar_problem_data(
            float(tr.t_s[0]), tr.dt_s, tr.r_T, tr.v_T, tr.a_T, tr.ground_z_T, tr.swing_table,
            self.t_s, dt, n_half, np.asarray(off.position, dtype=float),
            np.asarray(off.velocity, dtype=float), np.asarray(off.acceleration, dtype=float),
            np.asarray(off.target, dtype=float), np.asarray(off.t_end_s, dtype=float),
            self.mod_foot, -math.inf if step is None else float(step.t_liftoff_s),
            math.inf if step is None else float(step.t_touchdown_s), np.array(phi),
            np.array(rate), float(config.landing_max_rotation_rad),
            float(config.landing_leak_time_constant_s), float(tr.m_body_kg),
            float(tr.m_foot_kg), axes_mask)
        self._S = (S, G)
        k_c, d_c = config.contact()
        self._k_c, self._gravity = k_c, float(config.gravity_m_per_s2)  # as in par
        kp, kd, tm = (config.stabilizer_kp_Nm_per_rad, config.stabilizer_kd_Nms_per_rad,
                      config.stabilizer_max_torque_Nm)
        self.par = np.array([tr.m_body_kg, tr.m_foot_kg, k_c, d_c, config.gravity_m_per_s2,
                             1.0 if config.bilateral_contacts else 0.0,
                             kp[0], kd[0], tm[0], kp[1], kd[1], tm[1],
                             float(disturbance_torque_Nm[0]), float(disturbance_torque_Nm[1])])

    def _stage_samples(self):
        """Resampled trajectories (S, G) at the half steps, with the landing compensation
        (the spatial model's inputs)."""
        return self._S

    @property
    def times_s(self) -> np.ndarray:
        """(n_steps + 1,) times of the simulated states [s]."""
        return self.t_s + self.dt_s * np.arange(self.n_steps + 1)

    def static_sinkage_m(self, n_contacts: int = 2) -> float:
        """z of the static equilibrium standing on ``n_contacts`` feet: −M g / (n k_c)."""
        return -self.trajectories.total_mass_kg * self._gravity / (n_contacts * self._k_c)

    def simulate_planar(self, axis: int, z0, dL: float = 0.0) -> np.ndarray:
        """States (n_steps + 1, 4) [z, φ, ż, φ̇] of the planar model in direction ``axis``
        (0 x, 1 y) from z0 with the modified foot's target ``dL`` [m]."""
        self._check_axis(axis)
        x0 = _state(z0, 4)
        return simulate_planar_kernel(x0, int(axis), float(dL), self.D, self.par, self.dt_s,
                                self.n_steps, self.method)

    def simulate_spatial(self, z0, dL=(0.0, 0.0)) -> np.ndarray:
        """States (n_steps + 1, 6) [z, φx, φy, ż, φ̇x, φ̇y] of the spatial model."""
        x0 = _state(z0, 6)
        S, G = self._stage_samples()
        return simulate_spatial_kernel(x0, float(dL[0]), float(dL[1]), S, G, self.base,
                                 self.basis, self.mod_foot, self.par, self.dt_s, self.n_steps,
                                 self.method, self.crot)

    def planar_eval(self, axis: int, z0, dL: float, zref, Q, Sz, sp: float,
                    want_derivatives: bool = True, h_fd: float = 1e-4):
        """(J, dJ/dΔL, d²J/dΔL² (Gauss-Newton)) of cost (4) for the planar model."""
        self._check_axis(axis)
        return planar_eval_kernel(_state(z0, 4), int(axis), float(dL), float(h_fd),
                            bool(want_derivatives), self.D, self.par, self.dt_s, self.n_steps,
                            self.method, zref, Q, Sz, float(sp))

    def planar_costs(self, axis: int, z0, dLs, zref, Q, Sz, sp: float) -> np.ndarray:
        """Costs J of cost (4) for the planar model at each ΔL of ``dLs`` (one call)."""
        self._check_axis(axis)
        return planar_costs_kernel(_state(z0, 4), int(axis), np.ascontiguousarray(dLs, dtype=float),
                             self.D, self.par, self.dt_s, self.n_steps, self.method, zref, Q,
                             Sz, float(sp))

    def planar_newton(self, axis: int, z0, dL0: float, lo: float, hi: float, zref, Q, Sz,
                      sp: float, max_iter: int = 5, tol: float = 1e-4,
                      max_step: float = 0.15, h_fd: float = 1e-4,
                      max_evaluations: int | None = None, jump_cost: float = math.inf):
        """Gauss-Newton on ΔL in [lo, hi]: (ΔL, J, dJ/dΔL, d²J/dΔL², iterations,
        cost evaluations, jumped), with at most ``max_evaluations`` cost evaluations
        (None: no limit but the iterations'). jumped: the cost at dL0 is above
        ``jump_cost``; then only that cost was computed (the gradient and curvature are
        NaN)."""
        self._check_axis(axis)
        n_max = 1 << 30 if max_evaluations is None else max(1, int(max_evaluations))
        dL, J, g, H, it, ne, jumped = gauss_newton_planar(
            _state(z0, 4), int(axis), float(dL0), float(lo), float(hi), int(max_iter), n_max,
            float(jump_cost), float(tol), float(max_step), float(h_fd), self.D, self.par,
            self.dt_s, self.n_steps, self.method, zref, Q, Sz, float(sp))
        return float(dL), float(J), float(g), float(H), int(it), int(ne), bool(jumped)

    def _check_axis(self, axis: int) -> None:
        if axis not in self.planar_axes:
            raise ValueError(f"PredictionProblem: the planar model of axis {axis!r} was not "
                             f"prepared (planar_axes={self.planar_axes})")

    def spatial_eval(self, z0, dL, zref, Q, Sz, Sp, want_derivatives: bool = True,
                     h_fd: float = 1e-4):
        """(J_s, gradient (2,), Gauss-Newton Hessian (2, 2)) of cost (14) without penalty."""
        return spatial_eval_kernel(_state(z0, 6), float(dL[0]), float(dL[1]), float(h_fd),
                             bool(want_derivatives), *self._stage_samples(), self.base,
                             self.basis,
                             self.mod_foot, self.par, self.dt_s, self.n_steps, self.method,
                             zref, Q, Sz, Sp, self.crot)


def _state(z0, n: int) -> np.ndarray:
    x = np.asarray(z0, dtype=float)
    if x.ndim != 1:
        x = x.reshape(-1)
    if x.shape[0] != n:
        raise ValueError(f"initial state must have {n} entries, got {x.shape[0]}")
    if not all(map(math.isfinite, x.tolist())):  # (np.isfinite costs more on 4 numbers)
        raise ValueError(f"initial state contains NaN or inf: {x}")
    return np.ascontiguousarray(x)
