"""Model-predictive trajectory adaptation (paper 5.3): footstep modification by direct
shooting and Newton's method.

For the modified step (the stepping decision of
:meth:`~lola.planning.prediction_trajectories.PredictionTrajectories.step_choice`: the
current swing foot, or the next step's foot once the swing foot is on the ground or about
to land) the final swing-foot position is displaced by ``ΔL`` (heading axes of T) through
the quintic of eq. (2). The prediction model (3) is integrated from the observer's state
``z0`` over the horizon and the cost (4)

    J(ΔL) = Δz(t_f)ᵀ S_z Δz(t_f) + s_p ΔL² + ∫ Δzᵀ Q Δz dt,   Δz = z − z_ref,

(``z_ref``: upright, at the static sinkage) is minimised over ``ΔL`` inside the kinematic
range (eq. 5) by a projected Newton method: the gradient comes from the forward-difference
sensitivity ``∂z/∂ΔL`` (one extra simulation run, at accepted iterates only); the curvature
is the Gauss-Newton one at the first iterate and then the secant of the last two gradients (a
finite-difference Hessian; Gauss-Newton alone overestimates the curvature several times
on this cost), with backtracking (Armijo) and a step limit, warm-started from the
previous solution (a coarse scan of J picks the start for a new step). For the planar
models this is done separately in x and y (1D each).
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math

import numpy as np

from lola.stabilization.prediction.config import PredictionModelConfig
from lola.stabilization.prediction.problem import PredictionProblem

__all__ = ["AdaptationConfig", "PlanarOptimum", "cost_matrices", "fixed_optimum",
           "has_range", "optimize_planar",
           "spatial_cost_matrices"]


@dataclass(frozen=True)
class AdaptationConfig:
    """Settings of the trajectory adaptation (both directions).

    horizon_s: prediction horizon [s] (about until the end of the next step).
    model: the prediction models' parameters.
    q_weights: diagonal of Q for [z, φ, ż, φ̇] (per second), per direction (x, y). The
    small weight on z makes a predicted loss of ground contact (free fall) expensive; without
    it a prediction that leaves the ground looks stable.
    terminal_weights: diagonal of S_z, per direction. step_weights_per_m2: s_p (x, y).
    delta_L_limits_m: kinematic range of ΔL in the heading axes, ((x_lo, x_hi), (y_lo, y_hi)).
    max_iterations: Newton iterations per optimisation (a real-time budget: the next call,
    10 ms later, continues from this one's result). tolerance_m: stop when the step
    is smaller. max_step_m: step limit per iteration. fd_step_m: finite-difference step of
    the sensitivities. min_time_to_touchdown_s: a step that lands sooner is not modified
    any more (the next one is). penalty_weight_per_m2: β of eq. (15).
    scan_points: without a warm start (a new step), J is first evaluated at this many
    points evenly spread over the kinematic range and Newton starts at the best (the cost
    is not convex: unilateral contacts and predicted falls make it piecewise smooth with
    cliffs). rescan_cost_ratio, rescan_min_cost: with a warm start, if the cost at the
    previous call's optimum rose above this ratio of that call's cost (a disturbance
    arrived; the optimum may have jumped to another basin) and above the minimum, the scan
    is run and Newton starts from its best point (or the warm start, if still the best).
    max_evaluations: cost evaluations per call and direction, scan included (the
    real-time budget: Newton stops when it is spent and the next call continues).
    dead_band_m: (x, y) [m]: a component of the optimiser's ΔL smaller than this in
    magnitude is not applied (set to 0 before the restriction to the safe regions; the
    next call still starts from the optimum). In every mode but the exact mode's region
    candidates (its projected candidate is banded).
    """

    horizon_s: float = 1.0
    model: PredictionModelConfig = field(default_factory=PredictionModelConfig)
    q_weights: tuple[tuple[float, float, float, float], ...] = (
        (10.0, 1.0, 0.0, 0.05), (10.0, 1.0, 0.0, 0.05))
    terminal_weights: tuple[tuple[float, float, float, float], ...] = (
        (10.0, 2.0, 0.0, 0.2), (10.0, 2.0, 0.0, 0.2))
    step_weights_per_m2: tuple[float, float] = (0.02, 0.02)
    delta_L_limits_m: tuple[tuple[float, float], tuple[float, float]] = (
        (-0.25, 0.25), (-0.15, 0.15))
    max_iterations: int = 4
    tolerance_m: float = 5e-4
    max_step_m: float = 0.15
    fd_step_m: float = 1e-4
    min_time_to_touchdown_s: float = 0.05
    penalty_weight_per_m2: float = 100.0
    scan_points: int = 5
    rescan_cost_ratio: float = 2.0
    rescan_min_cost: float = 2e-3
    max_evaluations: int = 10
    dead_band_m: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self) -> None:
        if not (self.horizon_s > 0.0 and math.isfinite(self.horizon_s)):
            raise ValueError(f"AdaptationConfig: horizon_s must be positive, got {self.horizon_s}")
        for name in ("q_weights", "terminal_weights"):
            w = getattr(self, name)
            if len(w) != 2 or any(len(r) != 4 for r in w) or not all(
                    math.isfinite(v) and v >= 0.0 for r in w for v in r):
                raise ValueError(f"AdaptationConfig: {name} must be two rows of four "
                                 f"non-negative numbers, got {w}")
        if len(self.step_weights_per_m2) != 2 or not all(
                math.isfinite(v) and v > 0.0 for v in self.step_weights_per_m2):
            raise ValueError("AdaptationConfig: step_weights_per_m2 must be two positive "
                             f"numbers, got {self.step_weights_per_m2}")
        if len(self.dead_band_m) != 2 or not all(
                math.isfinite(v) and v >= 0.0 for v in self.dead_band_m):
            raise ValueError("AdaptationConfig: dead_band_m must be two non-negative numbers, "
                             f"got {self.dead_band_m}")
        lim = self.delta_L_limits_m
        if len(lim) != 2 or any(len(r) != 2 or not r[0] <= 0.0 <= r[1] for r in lim):
            raise ValueError("AdaptationConfig: delta_L_limits_m must be ((lo, hi), (lo, hi)) "
                             f"with lo <= 0 <= hi, got {lim}")
        least = self.scan_points + 3 if self.scan_points > 0 else 2
        if self.max_evaluations < least:
            raise ValueError("AdaptationConfig: max_evaluations must leave Newton a step "
                             f"after a scan (at least {least}), got {self.max_evaluations}")
        if self.max_iterations < 1 or not (self.tolerance_m > 0 and self.max_step_m > 0
                                           and self.fd_step_m > 0):
            raise ValueError("AdaptationConfig: max_iterations >= 1 and positive tolerance, "
                             "step limit and fd step required")
        if not (self.penalty_weight_per_m2 > 0 and math.isfinite(self.penalty_weight_per_m2)):
            raise ValueError("AdaptationConfig: penalty_weight_per_m2 must be positive")


def cost_matrices(config: AdaptationConfig, axis: int, z_static_m: float):
    """(z_ref (4,), Q (4, 4), S_z (4, 4), s_p) of cost (4) for direction ``axis``."""
    zref = np.array([z_static_m, 0.0, 0.0, 0.0])
    Q = np.diag(np.asarray(config.q_weights[axis], dtype=float))
    Sz = np.diag(np.asarray(config.terminal_weights[axis], dtype=float))
    return zref, Q, Sz, float(config.step_weights_per_m2[axis])


def spatial_cost_matrices(config: AdaptationConfig, z_static_m: float):
    """(z_ref (6,), Q (6, 6), S_z (6, 6), S_p (2, 2)) of cost (14) (without the penalty) for
    the spatial model: the x weights on φx, the y weights on φy, the mean on z."""
    qx, qy = config.q_weights
    sx, sy = config.terminal_weights
    Q = np.diag([0.5 * (qx[0] + qy[0]), qx[1], qy[1], 0.5 * (qx[2] + qy[2]), qx[3], qy[3]])
    Sz = np.diag([0.5 * (sx[0] + sy[0]), sx[1], sy[1], 0.5 * (sx[2] + sy[2]), sx[3], sy[3]])
    zref = np.array([z_static_m, 0.0, 0.0, 0.0, 0.0, 0.0])
    Sp = np.diag(np.asarray(config.step_weights_per_m2, dtype=float))
    return zref, Q, Sz, Sp


@dataclass(frozen=True)
class PlanarOptimum:
    """Result of the 1D optimisation in one direction.

    delta_L_m: optimum ΔL [m]; cost: J there; gradient, hessian: Gauss-Newton derivatives
    of J there (NaN if not computed: see :func:`optimize_planar`); iterations, evaluations:
    Newton iterations and cost evaluations.
    """

    delta_L_m: float
    cost: float
    gradient: float
    hessian: float
    iterations: int
    evaluations: int


def has_range(lo: float, hi: float, config: AdaptationConfig) -> bool:
    """Whether the range [lo, hi] of ΔL leaves anything to optimise (wider than the
    tolerance); without range ΔL is :func:`fixed_delta_L`."""
    return hi - lo > config.tolerance_m


def fixed_delta_L(lo: float, hi: float) -> float:
    """ΔL of a direction without range: the point of [lo, hi] closest to 0."""
    return min(max(0.0, lo), hi)


def fixed_optimum(lo: float, hi: float) -> PlanarOptimum:
    """The optimum of a direction without range, not simulated: :func:`fixed_delta_L`,
    cost and derivatives NaN, no evaluation."""
    return PlanarOptimum(fixed_delta_L(lo, hi), math.nan, math.nan, math.nan, 0, 0)


def optimize_planar(problem: PredictionProblem, axis: int, z0, config: AdaptationConfig,
                    warm_start_m: float | None = None, matrices=None,
                    previous_cost: float | None = None,
                    limits_m: tuple[float, float] | None = None,
                    derivatives: bool = True) -> PlanarOptimum:
    """Minimise J(ΔL) of the planar model in direction ``axis`` (eq. 5) over the kinematic
    range ``limits_m`` (default ``config.delta_L_limits_m[axis]``), starting at
    ``warm_start_m`` (None: a coarse scan picks the start; see :class:`AdaptationConfig`).
    previous_cost: the cost found by the previous call for this step (decides the rescan).
    derivatives: False skips the sensitivities of the single evaluation when there is
    nothing to search (gradient and hessian NaN then).
    ``evaluations`` counts cost evaluations, Newton's (at most ``config.max_evaluations``
    with the scan's) and the scan's (one per point; the warm start's cost, known, is
    reused in a rescan)."""
    zref, Q, Sz, sp = (cost_matrices(config, axis, problem.static_sinkage_m())
                       if matrices is None else matrices)
    lo, hi = config.delta_L_limits_m[axis] if limits_m is None else limits_m
    if warm_start_m is not None and math.isfinite(warm_start_m):
        warm_start_m = min(max(float(warm_start_m), lo), hi)
    if problem.mod_foot < 0 or not has_range(lo, hi, config):
        # nothing to modify (ΔL has no effect) or no range to search: one evaluation
        d = 0.0 if problem.mod_foot < 0 else fixed_delta_L(lo, hi)
        want = derivatives and problem.mod_foot >= 0
        J, g, H = problem.planar_eval(axis, z0, d, zref, Q, Sz, sp, want)
        if problem.mod_foot < 0:
            g, H = 0.0, 2.0 * sp
        elif not derivatives:
            g, H = math.nan, math.nan
        return PlanarOptimum(d, float(J), float(g), float(H), 0, 1)
    budget = config.max_evaluations

    def newton(start, max_evaluations, jump_cost=math.inf):
        return problem.planar_newton(axis, z0, start, lo, hi, zref, Q, Sz, sp,
                                     max_iter=config.max_iterations, tol=config.tolerance_m,
                                     max_step=config.max_step_m, h_fd=config.fd_step_m,
                                     max_evaluations=max_evaluations,
                                     jump_cost=jump_cost)

    def scan(extra, extra_cost=None):
        # the best of a grid over the range and the point ``extra``, whose cost is reused
        # when known (the warm start when rescanning); returns (point, evaluations)
        grid = np.linspace(lo, hi, config.scan_points)
        pts = np.append(grid, extra)
        if extra_cost is None:
            costs = problem.planar_costs(axis, z0, pts, zref, Q, Sz, sp)
        else:
            costs = np.append(problem.planar_costs(axis, z0, grid, zref, Q, Sz, sp), extra_cost)
        k = int(np.argmin(costs))
        return float(pts[k]), len(pts) if extra_cost is None else len(grid)

    if warm_start_m is None or not math.isfinite(warm_start_m):
        w0, n_scan = scan(0.0) if config.scan_points > 0 else (0.0, 0)
        dL, J, g, H, it, ne, _ = newton(w0, budget - n_scan)
        return PlanarOptimum(dL, J, g, H, it, ne + n_scan)
    known = previous_cost is not None and math.isfinite(previous_cost)
    jump = (max(config.rescan_min_cost, config.rescan_cost_ratio * previous_cost)
            if config.scan_points > 0 and known else math.inf)
    dL, J, g, H, it, ne, jumped = newton(float(warm_start_m), budget, jump)
    if jumped:  # a disturbance arrived: Newton starts from the best of a new scan
        s0, n_scan = scan(dL, J)
        dL, J, g, H, it, ne2, _ = newton(s0, budget - ne - n_scan)
        ne += ne2 + n_scan
    return PlanarOptimum(dL, J, g, H, it, ne)
