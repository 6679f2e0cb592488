"""Footstep modification within safe regions (paper 6.3) and the adaptation entry point.

:class:`FootstepAdapter` ``.adapt(mode, ...)`` runs one trajectory adaptation (about
100 Hz): the stepping decision, the optimisation of ``ΔL = [ΔL_x, ΔL_y]`` (heading axes
of T) and its restriction to the safe regions ``A_S`` of the next foothold (convex
polygons in world ground coordinates). Modes:

- ``"off"``: no modification (ΔL = 0).
- ``"unconstrained"``: the planar x and y optima (5.3) inside the kinematic range of
  ΔL (the extent of the reachable area around the ideal foothold, within the configured
  ``delta_L_limits_m``), then projected onto the kinematically reachable area of the stance foot
  (``lola.robot.parameters.REACHABLE_A/B``); obstacles are ignored.
- ``"projected"`` (6.3.1): the planar optima projected onto the closest point of the safe
  regions (``lola.geometry.safe_regions.closest_point_in_regions``).
- ``"penalty"`` (6.3.2): the spatial model (13) with cost (14) plus the penalty (15)
  ``h = β |x_m − x_p|²`` (``x_p`` the closest valid point of ``x_m = x_id + Δx``);
  Gauss-Newton on Δx started from the projection of the warm start; the result is
  verified and projected if still invalid.
- ``"exact"`` (beyond the paper): a quadratic model of the planar costs at the
  unconstrained optimum (Gauss-Newton Hessians and gradients) is minimised in each safe
  region with Drake's ``MathematicalProgram`` (a QP: ``A x <= b`` of the region and the
  kinematic range); every candidate (snapped exactly into its region) and the projected
  solution are evaluated with the true cost (the simulated planar models) and the best
  is taken, so its true cost is never above the projected solution's.

Empty or missing safe regions (in the modes that need them) keep the ideal foothold
(ΔL = 0) with a logged warning; so does the absence of a step to modify.
"""

from __future__ import annotations

from dataclasses import dataclass
import logging
import math
import time
from typing import Sequence

import numpy as np

from lola.geometry.polygon import ConvexPolygon, halfplane_vertices
from lola.geometry.safe_regions import PackedRegions, closest_point_in_regions
from lola.planning.prediction_trajectories import FootOffsets, PredictionTrajectories, StepChoice
from lola.robot import parameters as lp
from lola.stabilization.adaptation import (
    AdaptationConfig,
    cost_matrices,
    fixed_optimum,
    has_range,
    optimize_planar,
    spatial_cost_matrices,
)
from lola.stabilization.prediction.problem import PredictionProblem

logger = logging.getLogger(__name__)

__all__ = ["MODES", "AdaptationResult", "FootstepAdapter", "prediction_problem",
           "reachable_region_W"]

MODES = ("off", "unconstrained", "projected", "penalty", "exact")


def prediction_problem(config: AdaptationConfig, trajectories: PredictionTrajectories,
                       t_s: float, step: StepChoice | None, z0_x, z0_y,
                       offsets: FootOffsets | None = None,
                       disturbance_torque_Nm=(0.0, 0.0),
                       planar_axes: tuple[int, ...] = (0, 1)) -> PredictionProblem:
    """The prediction models the adaptation optimises at ``t_s`` for ``step``: the
    horizon and model of ``config``, the landing compensation from the observer states
    z0_x, z0_y ([z, φ, ż, φ̇]: inclination and rate); the planar models of the directions
    ``planar_axes`` (0 x, 1 y)."""
    return PredictionProblem(trajectories, t_s, config.horizon_s, config.model, step, offsets,
                             disturbance_torque_Nm, inclination_rad=(z0_x[1], z0_y[1]),
                             inclination_rate_rad_per_s=(z0_x[3], z0_y[3]),
                             planar_axes=planar_axes)


def reachable_region_W(stance_xy_W, stance_yaw_W: float, swing_foot: int) -> ConvexPolygon:
    """Kinematically reachable area (paper Fig. 8, ``REACHABLE_A/B``) of the next foothold in
    W, for the stance foot at ``stance_xy_W`` with yaw ``stance_yaw_W`` and the swing foot
    ``swing_foot`` (0 right, 1 left; y of the table points toward the swing side)."""
    return ConvexPolygon.from_halfplanes(*_reachable_halfplanes_W(stance_xy_W, stance_yaw_W,
                                                                   swing_foot))


def _reachable_halfplanes_W(stance_xy_W, stance_yaw_W: float, swing_foot: int):
    """(A, b): the reachable area of :func:`reachable_region_W` is ``A x <= b`` in W."""
    A = np.array(lp.REACHABLE_A, dtype=float)
    if swing_foot == 0:
        A[:, 1] *= -1.0
    c, s = math.cos(stance_yaw_W), math.sin(stance_yaw_W)
    R = np.array([[c, -s], [s, c]])
    A_W = A @ R.T
    p = np.asarray(stance_xy_W, dtype=float).reshape(2)
    return A_W, lp.REACHABLE_B + A_W @ p


def dead_banded(dL: np.ndarray, band_m) -> tuple[np.ndarray, bool]:
    """(ΔL with each non-zero component smaller in magnitude than its ``band_m`` (x, y)
    set to 0, whether any was); ``dL`` itself when none is."""
    inside = (np.abs(dL) < np.asarray(band_m, dtype=float)) & (dL != 0.0)
    if not inside.any():
        return dL, False
    return np.where(inside, 0.0, dL), True


def _polygons(regions) -> Sequence[ConvexPolygon]:
    """The regions as ConvexPolygons (those of a PackedRegions are built once, cached)."""
    return regions.regions if isinstance(regions, PackedRegions) else regions


@dataclass(frozen=True)
class AdaptationResult:
    """One adaptation.

    mode: the mode run. delta_L_unconstrained_m: (2,) the optimiser's ΔL before any
    restriction to safe regions (heading axes of T) [m]. delta_L_m: (2,) the final ΔL*.
    foothold_W: (2,) modified foothold x_m* = x_id + R ΔL* (sole origin, W) [m]. x_id_W:
    (2,) ideal foothold. foot: modified foot (0 right, 1 left, -1 none); t_touchdown_s:
    its touch-down. cost_unconstrained, cost: true costs (the planar sum J_x + J_y, or the
    spatial J_s in the penalty mode) of the unconstrained and final ΔL (None if not
    evaluated). candidates: ((label, ΔL (2,), true cost), ...) evaluated by the exact mode
    (and the projected solution). iterations, evaluations: Newton iterations and cost
    evaluations (each of one nominal and its sensitivity simulations). projected: the
    optimiser's result was moved (into a safe region / the reachable area). region_index:
    the safe region containing the foothold (-1 if none used). note: why ΔL = 0, if so.
    compute_time_s: wall time of adapt().
    """

    mode: str
    delta_L_unconstrained_m: np.ndarray
    delta_L_m: np.ndarray
    foothold_W: np.ndarray
    x_id_W: np.ndarray
    foot: int
    t_touchdown_s: float
    cost_unconstrained: float | None
    cost: float | None
    candidates: tuple = ()
    iterations: int = 0
    evaluations: int = 0
    projected: bool = False
    region_index: int = -1
    note: str = ""
    compute_time_s: float = 0.0


class _RateLimitedLog:
    def __init__(self, interval_s: float = 1.0) -> None:
        self.interval_s = interval_s
        self._last: dict[str, float] = {}

    def warning(self, key: str, msg: str, *args) -> None:
        now = time.monotonic()
        if now - self._last.get(key, -math.inf) >= self.interval_s:
            self._last[key] = now
            logger.warning(msg, *args)


@dataclass
class _Warm:
    key: tuple = ()
    planar: np.ndarray | None = None  # None: no previous solution for this step
    planar_cost: tuple = (None, None)
    spatial: np.ndarray | None = None
    step: StepChoice | None = None  # the decision the key was last computed for


class FootstepAdapter:
    """Trajectory adaptation with safe regions: call :meth:`adapt` at about 100 Hz.

    Keeps the warm start (the previous solution of the same step) between calls.
    """

    def __init__(self, config: AdaptationConfig | None = None,
                 log_interval_s: float = 1.0) -> None:
        self.config = AdaptationConfig() if config is None else config
        self._log = _RateLimitedLog(log_interval_s)
        self._warm = _Warm()
        self._reach_cache: tuple | None = None
        self._range_cache: tuple | None = None
        self._rot_cache: tuple | None = None
        self._cost_cache: tuple | None = None
        self._qp_solver = None

    def reset(self) -> None:
        """Forget the warm start."""
        self._warm = _Warm()

    def warm_up(self, modes: Sequence[str] = ("projected",)) -> None:
        """Run ``modes`` once on a synthetic walk (tilted, so that every kernel is used),
        so that compiling or loading the compiled kernels does not fall into the first
        adaptations of a run; then forget the warm start."""
        from lola.planning.prediction_trajectories import synthetic_stepping_trajectories

        tr = synthetic_stepping_trajectories(duration_s=2.0, step_length_m=0.1)
        step = tr.step_choice(0.3)
        if step is None:
            return
        x, y = step.x_id_W
        region = ConvexPolygon([[x - 0.05, y - 0.05], [x + 0.02, y - 0.05],
                                [x + 0.02, y + 0.05], [x - 0.05, y + 0.05]])
        for z in (np.array([0.0, 0.05, 0.0, 0.2]), np.zeros(4)):  # tilted and upright
            for mode in modes:
                self.adapt(mode, z, 0.5 * z, tr, None, [region], 0.3)
                self.reset()

    # ----------------------------------------------------------------------- helpers
    def _rot(self, tr: PredictionTrajectories) -> np.ndarray:
        """Rotation (2, 2) from the heading axes of T to W (cached per heading; read-only)."""
        if self._rot_cache is None or self._rot_cache[0] != tr.yaw_W:
            c, s = math.cos(tr.yaw_W), math.sin(tr.yaw_W)
            R = np.array([[c, -s], [s, c]])
            R.setflags(write=False)
            self._rot_cache = (tr.yaw_W, R)
        return self._rot_cache[1]

    def _reachable(self, step: StepChoice) -> ConvexPolygon:
        key = (step.foot, float(step.stance_xy_W[0]), float(step.stance_xy_W[1]),
               float(step.stance_yaw_W))
        if self._reach_cache is None or self._reach_cache[0] != key:
            self._reach_cache = (key, reachable_region_W(step.stance_xy_W, step.stance_yaw_W,
                                                         step.foot))
        return self._reach_cache[1]

    def _kinematic_range(self, step: StepChoice, x_id, R) -> np.ndarray:
        """(2, 2) range [[x_lo, x_hi], [y_lo, y_hi]] of ΔL (heading axes) for this step:
        the reachable area's extent around x_id (eq. 5 with the kinematic limits of
        Fig. 8) within the configured ``delta_L_limits_m``, always containing 0."""
        key = (step.foot, float(step.stance_xy_W[0]), float(step.stance_xy_W[1]),
               float(step.stance_yaw_W), float(x_id[0]), float(x_id[1]), float(R[1, 0]))
        if self._range_cache is not None and self._range_cache[0] == key:
            return self._range_cache[1]
        vertices = halfplane_vertices(*_reachable_halfplanes_W(
            step.stance_xy_W, step.stance_yaw_W, step.foot))  # those of _reachable(step)
        v = ((vertices - x_id) @ R).tolist()  # in heading axes
        rows = []
        for d, (lo, hi) in enumerate(self.config.delta_L_limits_m):
            extent = [p[d] for p in v]
            rows.append([min(max(min(extent), lo), 0.0), max(min(max(extent), hi), 0.0)])
        out = np.array(rows)
        out.setflags(write=False)
        self._range_cache = (key, out)
        return out

    def _cost_matrices(self, z_st: float) -> tuple:
        """(x, y) :func:`cost_matrices` at the static sinkage ``z_st`` (cached: the same for
        every call with this configuration and robot)."""
        cfg = self.config
        c = self._cost_cache
        if c is None or c[0] is not cfg or c[1] != z_st:
            c = self._cost_cache = (cfg, z_st, (cost_matrices(cfg, 0, z_st),
                                                cost_matrices(cfg, 1, z_st)))
        return c[2]

    def _planar_true_cost(self, problem, z0x, z0y, dL, mats) -> float:
        Jx, _, _ = problem.planar_eval(0, z0x, float(dL[0]), *mats[0], False)
        Jy, _, _ = problem.planar_eval(1, z0y, float(dL[1]), *mats[1], False)
        return float(Jx + Jy)

    @staticmethod
    def _state(z, name: str) -> np.ndarray:
        x = np.asarray(z, dtype=float)
        if x.ndim != 1:
            x = x.reshape(-1)
        if x.shape[0] != 4 or not all(map(math.isfinite, x.tolist())):
            raise ValueError(f"adapt: {name} must be 4 finite numbers [z, phi, zdot, phidot], "
                             f"got {z}")
        return x

    # ----------------------------------------------------------------------- main
    def adapt(self, mode: str, z0_x, z0_y, trajectories: PredictionTrajectories,
              x_id=None, regions: Sequence[ConvexPolygon] | PackedRegions | None = None,
              t_s: float | None = None, *, offsets: FootOffsets | None = None,
              disturbance_torque_Nm=(0.0, 0.0), evaluate_cost: bool = True
              ) -> AdaptationResult:
        """One adaptation at time ``t_s`` (default the start of ``trajectories``).

        mode: one of :data:`MODES`. z0_x, z0_y: observer states [z, φ, ż, φ̇] of the x and
        y models. trajectories: the ideal motion in T. x_id: ideal foothold (2,) in W of
        the modified step (default the trajectories' own). regions: safe regions of that
        foothold (W), ConvexPolygons or packed (faster: what SafeRegions.packed holds).
        offsets: the feet's current modifications. disturbance_torque_Nm: constant torques
        (x, y) on φ over the horizon (e.g. the observer's τ_d).
        evaluate_cost: in the projected mode, also simulate the projected solution for its
        true cost (two more model runs; else ``cost`` is None when it was projected).
        """
        t_wall = time.perf_counter()
        if mode not in MODES:
            raise ValueError(f"adapt: mode must be one of {MODES}, got {mode!r}")
        cfg = self.config
        z0x = self._state(z0_x, "z0_x")
        z0y = self._state(z0_y, "z0_y")
        tr = trajectories
        t_s = float(tr.t_s[0]) if t_s is None else float(t_s)
        if not math.isfinite(t_s):
            raise ValueError(f"adapt: t_s is not finite: {t_s}")
        step = tr.step_choice(t_s, cfg.min_time_to_touchdown_s)
        R = self._rot(tr)

        def result(dLu, dL, x_id_, **kw):  # dLu, dL, x_id_: float arrays (2,)
            return AdaptationResult(
                mode=mode, delta_L_unconstrained_m=dLu, delta_L_m=dL,
                foothold_W=x_id_ + R.dot(dL),  # (.dot: as R @ dL, half the overhead)
                x_id_W=x_id_,
                foot=-1 if step is None else step.foot,
                t_touchdown_s=math.inf if step is None else step.t_touchdown_s,
                compute_time_s=time.perf_counter() - t_wall, **kw)

        if x_id is None:
            x_id = step.x_id_W if step is not None else np.zeros(2)
        x_id = np.asarray(x_id, dtype=float).reshape(2)
        if not all(map(math.isfinite, x_id.tolist())):
            raise ValueError(f"adapt: x_id is not finite: {x_id}")
        if step is None:
            self._log.warning("nostep", "adapt: no step to modify after t=%.3f s within the "
                              "trajectories; keeping the ideal foothold", t_s)
            return result(np.zeros(2), np.zeros(2), x_id, cost_unconstrained=None, cost=None,
                          note="no step to modify")
        if mode == "off":
            return result(np.zeros(2), np.zeros(2), x_id, cost_unconstrained=None, cost=None,
                          note="off")
        needs_regions = mode in ("projected", "penalty", "exact")
        if needs_regions and (regions is None or len(regions) == 0):
            self._log.warning("noregion", "adapt(%s): no safe region for the next foothold; "
                              "keeping the ideal foothold (dL = 0)", mode)
            return result(np.zeros(2), np.zeros(2), x_id, cost_unconstrained=None, cost=None,
                          note="no safe region")
        if step is not self._warm.step:
            key = (step.foot, round(step.t_touchdown_s, 3))
            if self._warm.key != key:
                self._warm = _Warm(key=key)
            self._warm.step = step
        limits = self._kinematic_range(step, x_id, R)
        lim = limits.tolist()
        # A direction without range has a fixed ΔL; its cost is needed only when costs are
        # reported (evaluate_cost) or compared (exact): otherwise it is not simulated.
        need_cost = evaluate_cost or mode == "exact"
        fixed = [mode != "penalty" and not need_cost and not has_range(*lim[ax], cfg)
                 for ax in (0, 1)]
        problem = prediction_problem(cfg, tr, t_s, step, z0x, z0y, offsets,
                                     disturbance_torque_Nm,
                                     tuple(ax for ax in (0, 1) if not fixed[ax]))
        z_st = problem.static_sinkage_m()
        if mode == "penalty":
            return self._penalty(problem, z0x, z0y, x_id, regions, R, result, z_st, limits)
        mats = self._cost_matrices(z_st)
        wp = (None, None) if self._warm.planar is None else self._warm.planar
        pc = self._warm.planar_cost
        derivatives = mode == "exact"  # only its quadratic model needs them
        ox, oy = (fixed_optimum(*lim[ax]) if fixed[ax] else
                  optimize_planar(problem, ax, z0, cfg, wp[ax], mats[ax], pc[ax],
                                  tuple(lim[ax]), derivatives)
                  for ax, z0 in ((0, z0x), (1, z0y)))
        u_opt = np.array([ox.delta_L_m, oy.delta_L_m])
        self._warm.planar = u_opt.copy()
        self._warm.planar_cost = (ox.cost, oy.cost)
        J_u = None if fixed[0] or fixed[1] else ox.cost + oy.cost
        its = ox.iterations + oy.iterations
        nev = ox.evaluations + oy.evaluations
        # a modification inside the dead band is not made (the warm start keeps the optimum)
        u, banded = dead_banded(u_opt, cfg.dead_band_m)
        J_b = J_u  # the true cost at u
        if banded:
            J_b = self._planar_true_cost(problem, z0x, z0y, u, mats) if need_cost else None
            nev += 2 if need_cost else 0
        x_u = x_id + R.dot(u)
        if mode == "unconstrained":
            return self._unconstrained(problem, z0x, z0y, step, x_id, R, x_u, u, u_opt, J_u,
                                       J_b, mats, need_cost, its, nev, result)
        x_p, idx = closest_point_in_regions(regions, x_u)
        moved = math.hypot(x_p[0] - x_u[0], x_p[1] - x_u[1]) > 1e-12
        dL_p = R.T.dot(x_p - x_id) if moved else u
        if not moved:  # the unconstrained optimum is valid: it is the constrained one too
            return result(u_opt, u, x_id, cost_unconstrained=J_u, cost=J_b, iterations=its,
                          evaluations=nev, projected=False, region_index=int(idx),
                          candidates=(("unconstrained", u, J_b),) if mode == "exact" else ())
        if mode == "projected" and not evaluate_cost:
            return result(u_opt, dL_p, x_id, cost_unconstrained=J_u, cost=None, iterations=its,
                          evaluations=nev, projected=True, region_index=int(idx))
        J_p = self._planar_true_cost(problem, z0x, z0y, dL_p, mats)
        nev += 2
        if mode == "projected":
            return result(u_opt, dL_p, x_id, cost_unconstrained=J_u, cost=J_p, iterations=its,
                          evaluations=nev, projected=True, region_index=int(idx))
        return self._exact(problem, z0x, z0y, x_id, regions, R, result, mats, limits, ox, oy,
                           u_opt, J_u, its, nev, dL_p, J_p, int(idx))

    def _unconstrained(self, problem, z0x, z0y, step, x_id, R, x_u, u, u_opt, J_u, J_b, mats,
                       need_cost, its, nev, result) -> AdaptationResult:
        """The unconstrained mode: the planar optimum u (foothold x_u), moved into the
        kinematically reachable area if outside."""
        reach = self._reachable(step)
        x_p = reach.closest_point(x_u)
        moved = math.hypot(x_p[0] - x_u[0], x_p[1] - x_u[1]) > 1e-12
        dL = R.T.dot(x_p - x_id) if moved else u
        evaluate = moved and need_cost
        J = self._planar_true_cost(problem, z0x, z0y, dL, mats) if evaluate else (
            None if moved else J_b)
        return result(u_opt, dL, x_id, cost_unconstrained=J_u, cost=J, iterations=its,
                      evaluations=nev + (2 if evaluate else 0), projected=moved)

    # ----------------------------------------------------------------------- exact
    def _exact(self, problem, z0x, z0y, x_id, regions, R, result, mats, limits, ox, oy, u_opt,
               J_u, its, nev, dL_p, J_p, idx) -> AdaptationResult:
        """The exact mode after the projection (dL_p, cost J_p, in region idx): the QP of the
        planar optima's quadratic model in every region, the best true cost wins."""
        cands = [("projected", dL_p, J_p, idx)]
        H = np.diag([max(ox.hessian, 2.0 * mats[0][3]), max(oy.hessian, 2.0 * mats[1][3])])
        g = np.array([ox.gradient, oy.gradient])
        lin = g - H @ u_opt  # model m(d) = ½ dᵀ H d + linᵀ d + const (about the optimum)
        for i, reg in enumerate(_polygons(regions)):
            d = self._solve_region_qp(H, lin, reg, x_id, R, limits)
            if d is None:
                continue
            x_c = reg.closest_point(x_id + R @ d)  # exactly inside region i
            d = R.T @ (x_c - x_id)
            J_c = self._planar_true_cost(problem, z0x, z0y, d, mats)
            nev += 2
            cands.append((f"region {i}", d, J_c, i))
        best = min(cands, key=lambda c: c[2])
        return result(u_opt, best[1], x_id, cost_unconstrained=J_u, cost=best[2],
                      iterations=its,
                      evaluations=nev, projected=True, region_index=best[3],
                      candidates=tuple((c[0], c[1], c[2]) for c in cands))

    def _solve_region_qp(self, H, lin, region: ConvexPolygon, x_id, R, limits):
        """argmin ½ dᵀ H d + linᵀ d  s.t.  A (x_id + R d) <= b, d in the kinematic range
        ``limits`` ((2, 2): x and y bounds)."""
        from pydrake.solvers import ClarabelSolver, MathematicalProgram, OsqpSolver

        if self._qp_solver is None:
            # OSQP: about 100 us per region here (Clarabel about 240 us); its tolerance does
            # not matter since every candidate is snapped exactly into its region
            osqp = OsqpSolver()
            self._qp_solver = osqp if osqp.available() else ClarabelSolver()
        prog = MathematicalProgram()
        d = prog.NewContinuousVariables(2, "d")
        prog.AddQuadraticCost(H, lin, d, is_convex=True)
        A = region.A @ R
        prog.AddLinearConstraint(A, np.full(A.shape[0], -np.inf), region.b - region.A @ x_id,
                                 d)
        (xlo, xhi), (ylo, yhi) = limits
        prog.AddBoundingBoxConstraint([xlo, ylo], [xhi, yhi], d)
        res = self._qp_solver.Solve(prog)
        if not res.is_success():
            # the region may lie outside the kinematic range: retry without the box
            prog = MathematicalProgram()
            d = prog.NewContinuousVariables(2, "d")
            prog.AddQuadraticCost(H, lin, d, is_convex=True)
            prog.AddLinearConstraint(A, np.full(A.shape[0], -np.inf),
                                     region.b - region.A @ x_id, d)
            res = self._qp_solver.Solve(prog)
            if not res.is_success():
                return None
        sol = np.asarray(res.GetSolution(d), dtype=float)
        return sol if np.all(np.isfinite(sol)) else None

    # ----------------------------------------------------------------------- penalty
    def _penalty(self, problem: PredictionProblem, z0x, z0y, x_id, regions, R, result,
                 z_st, limits):
        cfg = self.config
        zref, Q, Sz, Sp = spatial_cost_matrices(cfg, z_st)
        z0s = np.array([0.5 * (z0x[0] + z0y[0]), z0x[1], z0y[1], 0.5 * (z0x[2] + z0y[2]),
                        z0x[3], z0y[3]])
        beta = cfg.penalty_weight_per_m2
        lo, hi = limits[:, 0].copy(), limits[:, 1].copy()

        def total(d):
            J, g, H = problem.spatial_eval(z0s, d, zref, Q, Sz, Sp, True, cfg.fd_step_m)
            x_m = x_id + R @ d
            x_p, idx = closest_point_in_regions(regions, x_m)
            e = x_m - x_p
            dist = float(np.hypot(e[0], e[1]))
            if dist > 0.0:
                at_vertex = bool(np.min(np.hypot(
                    *(_polygons(regions)[idx].vertices - x_p).T)) < 1e-9)
                n = e / dist
                Hh = np.eye(2) if at_vertex else np.outer(n, n)
                J = J + beta * dist * dist
                g = g + 2.0 * beta * (R.T @ e)
                H = H + 2.0 * beta * (R.T @ Hh @ R)
            return float(J), np.asarray(g), np.asarray(H)

        # start: the warm start, or for a new step the planar optima, projected onto the
        # safe regions (the closest valid point, 6.3.2)
        it = 0
        nev = 0
        start = self._warm.spatial
        if start is None:
            mats = self._cost_matrices(z_st)
            ox = optimize_planar(problem, 0, z0x, cfg, None, mats[0], limits_m=tuple(limits[0]),
                                 derivatives=False)
            oy = optimize_planar(problem, 1, z0y, cfg, None, mats[1], limits_m=tuple(limits[1]),
                                 derivatives=False)
            start = np.array([ox.delta_L_m, oy.delta_L_m])
            it += ox.iterations + oy.iterations
            nev += ox.evaluations + oy.evaluations
        x0, _ = closest_point_in_regions(regions, x_id + R @ start)
        d = np.clip(R.T @ (x0 - x_id), lo, hi)
        J, g, H = total(d)
        nev += 1
        n_newton = 0
        while n_newton < cfg.max_iterations:
            n_newton += 1
            it += 1
            Hs = 0.5 * (H + H.T) + 1e-9 * np.eye(2)
            try:
                step = -np.linalg.solve(Hs, g)
            except np.linalg.LinAlgError:
                step = -g / max(float(np.trace(Hs)), 1e-9)
            nrm = float(np.hypot(step[0], step[1]))
            if nrm > cfg.max_step_m:
                step *= cfg.max_step_m / nrm
            step = np.clip(d + step, lo, hi) - d
            if float(np.hypot(step[0], step[1])) < cfg.tolerance_m:
                break
            alpha = 1.0
            accepted = False
            while alpha > 0.1:
                cand = d + alpha * step
                Jn, gn, Hn = total(cand)
                nev += 1
                if Jn <= J + 1e-4 * alpha * float(g @ step):
                    d, J, g, H = cand, Jn, gn, Hn
                    accepted = True
                    break
                alpha *= 0.5
            if not accepted:
                break
        self._warm.spatial = d.copy()
        # the dead band, as in the planar modes (the next call still starts from d)
        d_opt = d
        d, banded = dead_banded(d_opt, cfg.dead_band_m)
        # verify, project if needed; report the spatial cost without the penalty
        x_m = x_id + R @ d
        x_p, idx = closest_point_in_regions(regions, x_m)
        moved = math.hypot(x_p[0] - x_m[0], x_p[1] - x_m[1]) > 1e-12
        d_final = R.T @ (x_p - x_id) if moved else d
        J_u = float(problem.spatial_eval(z0s, d_opt, zref, Q, Sz, Sp, False)[0])
        other = moved or banded
        J_f = float(problem.spatial_eval(z0s, d_final, zref, Q, Sz, Sp, False)[0]) \
            if other else J_u
        return result(d_opt, d_final, x_id, cost_unconstrained=J_u, cost=J_f, iterations=it,
                      evaluations=nev + (2 if other else 1), projected=moved,
                      region_index=int(idx))
