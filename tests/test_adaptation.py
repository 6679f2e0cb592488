"""Trajectory adaptation (paper 5.3) and footstep modification within safe regions (6.3)."""

import math

import numpy as np
import pytest

from lola.geometry.polygon import ConvexPolygon
from lola.planning.prediction_trajectories import synthetic_stepping_trajectories
from lola.stabilization.adaptation import AdaptationConfig, cost_matrices, optimize_planar
from lola.stabilization.constrained import MODES, FootstepAdapter, reachable_region_W
from lola.stabilization.prediction.config import PredictionModelConfig
from lola.stabilization.prediction.problem import PredictionProblem

MODEL = PredictionModelConfig(sole_stiffness_N_per_m=5e5, sole_damping_Ns_per_m=3e3)
CFG = AdaptationConfig(model=MODEL)


@pytest.fixture(scope="module")
def walk():
    return synthetic_stepping_trajectories(duration_s=3.0, step_length_m=0.15)


def _z0(problem, phi, rate):
    return np.array([problem.static_sinkage_m(), phi, 0.0, rate])


def test_planar_costs_and_newton_are_planar_eval(walk):
    """The batched costs and Newton's result (cost and sensitivities simulated apart) are
    exactly planar_eval's."""
    step = walk.step_choice(0.3)
    pp = PredictionProblem(walk, 0.3, CFG.horizon_s, MODEL, step)
    z0 = _z0(pp, 0.02, 0.4)
    mats = cost_matrices(CFG, 0, pp.static_sinkage_m())
    pts = [-0.1, 0.0, 0.05, 0.2]
    assert pp.planar_costs(0, z0, pts, *mats).tolist() == [
        pp.planar_eval(0, z0, d, *mats, False)[0] for d in pts]
    dL, J, g, H, _, _, _ = pp.planar_newton(0, z0, 0.0, -0.25, 0.25, *mats, max_iter=4)
    assert (J, g, H) == pp.planar_eval(0, z0, dL, *mats, True)


def test_newton_keeps_its_evaluation_budget_and_stops_at_a_jump(walk):
    """planar_newton never evaluates the cost more often than allowed, and a start whose
    cost is above ``jump_cost`` returns after that one evaluation."""
    pp = PredictionProblem(walk, 0.3, CFG.horizon_s, MODEL, walk.step_choice(0.3))
    z0 = _z0(pp, -0.01, -0.3)
    mats = cost_matrices(CFG, 0, pp.static_sinkage_m())
    J_free = pp.planar_newton(0, z0, -0.25, -0.25, 0.25, *mats, max_iter=50)
    assert J_free[5] > 3  # the budgets below cut it short
    for n in (1, 2, 3):
        dL, J, g, H, it, ne, jumped = pp.planar_newton(0, z0, -0.25, -0.25, 0.25, *mats,
                                                       max_iter=50, max_evaluations=n)
        assert ne <= n and not jumped
        assert (J, g, H) == pp.planar_eval(0, z0, dL, *mats, True)  # an accepted iterate
    J0 = pp.planar_eval(0, z0, 0.0, *mats, False)[0]
    dL, J, g, H, it, ne, jumped = pp.planar_newton(0, z0, 0.0, -0.25, 0.25, *mats,
                                                   jump_cost=0.5 * J0)
    assert jumped and (dL, J, it, ne) == (0.0, J0, 0, 1) and math.isnan(g) and math.isnan(H)


def test_optimize_planar_keeps_its_budget_and_rescans_after_a_jump(walk):
    """Every call stays within ``max_evaluations``; a warm start whose cost jumped (a
    disturbance) is replaced by the best point of a new scan, and one that did not jump
    is not (Newton goes on from it)."""
    pp = PredictionProblem(walk, 0.3, CFG.horizon_s, MODEL, walk.step_choice(0.3))
    mats = cost_matrices(CFG, 0, pp.static_sinkage_m())
    for phi, rate in ((0.02, 0.4), (-0.01, -0.3), (0.0, 0.6), (0.03, -0.5)):
        z0 = _z0(pp, phi, rate)
        cold = optimize_planar(pp, 0, z0, CFG, None, mats)
        assert cold.evaluations <= CFG.max_evaluations
        for warm in (-0.25, 0.0, 0.25):
            for prev in (None, math.nan, 1e-6, 1e3):
                r = optimize_planar(pp, 0, z0, CFG, warm, mats, previous_cost=prev)
                assert r.evaluations <= CFG.max_evaluations
    z0 = _z0(pp, -0.01, -0.3)
    best = optimize_planar(pp, 0, z0, CFG, None, mats)
    far = -0.25 if best.delta_L_m > 0 else 0.25
    J_far = pp.planar_eval(0, z0, far, *mats, False)[0]
    assert J_far > 2.0 * best.cost > 0.0
    grid = np.linspace(*CFG.delta_L_limits_m[0], CFG.scan_points)
    J_grid = [pp.planar_eval(0, z0, d, *mats, False)[0] for d in grid]
    jumped = optimize_planar(pp, 0, z0, CFG, far, mats, previous_cost=J_far / 10.0)
    assert jumped.cost <= min(J_grid)  # Newton from the scan's best point
    assert abs(jumped.delta_L_m - far) > 0.1
    kept = optimize_planar(pp, 0, z0, CFG, far, mats, previous_cost=J_far)
    assert kept.evaluations <= CFG.max_evaluations - CFG.scan_points  # no scan
    unknown = optimize_planar(pp, 0, z0, CFG, far, mats, previous_cost=math.nan)
    assert unknown.evaluations == kept.evaluations  # no known cost: no jump, no scan


@pytest.mark.parametrize("t_s, phi, rate", [(0.3, 0.02, 0.4), (0.5, -0.01, -0.3),
                                            (0.05, 0.0, 0.25)])
def test_newton_finds_the_scan_minimum_x(walk, t_s, phi, rate):
    step = walk.step_choice(t_s)
    pp = PredictionProblem(walk, t_s, CFG.horizon_s, MODEL, step)
    z0 = _z0(pp, phi, rate)
    mats = cost_matrices(CFG, 0, pp.static_sinkage_m())
    lo, hi = CFG.delta_L_limits_m[0]
    grid = np.arange(lo, hi + 1e-12, 0.001)
    J = np.array([pp.planar_eval(0, z0, d, *mats, False)[0] for d in grid])
    opt = optimize_planar(pp, 0, z0, CFG, None, mats)  # cold start: coarse scan + Newton
    # fixed-step contact events leave ripples of about 1-2 % on J (dips between the Newton
    # tolerance's points); the optimum must match the scan's to within them
    assert opt.cost <= 1.02 * J.min()
    assert abs(opt.delta_L_m - grid[np.argmin(J)]) < 0.01
    # the cost it reports is the true cost there
    assert opt.cost == pytest.approx(pp.planar_eval(0, z0, opt.delta_L_m, *mats, False)[0])
    # warm starts near the optimum (as at 100 Hz) converge to the same point
    for w in (-0.02, 0.02):
        opt2 = optimize_planar(pp, 0, z0, CFG, opt.delta_L_m + w, mats)
        assert abs(opt2.delta_L_m - opt.delta_L_m) < 0.002


def test_push_direction_gives_step_direction(walk):
    t_s = 0.3  # left foot swinging
    step = walk.step_choice(t_s)
    pp = PredictionProblem(walk, t_s, CFG.horizon_s, MODEL, step)
    ox_f = optimize_planar(pp, 0, _z0(pp, 0.0, 0.6), CFG)
    ox_b = optimize_planar(pp, 0, _z0(pp, 0.0, -0.6), CFG)
    ox_0 = optimize_planar(pp, 0, _z0(pp, 0.0, 0.0), CFG)
    assert ox_f.delta_L_m > ox_0.delta_L_m + 0.05
    assert ox_b.delta_L_m < ox_0.delta_L_m - 0.05
    oy_l = optimize_planar(pp, 1, _z0(pp, 0.0, 0.3), CFG)
    oy_0 = optimize_planar(pp, 1, _z0(pp, 0.0, 0.0), CFG)
    assert oy_l.delta_L_m > oy_0.delta_L_m + 0.02


def test_kinematic_range_clamps(walk):
    cfg = AdaptationConfig(model=MODEL, delta_L_limits_m=((-0.05, 0.05), (-0.05, 0.05)))
    step = walk.step_choice(0.3)
    pp = PredictionProblem(walk, 0.3, cfg.horizon_s, MODEL, step)
    opt = optimize_planar(pp, 0, _z0(pp, 0.02, 0.6), cfg)
    assert opt.delta_L_m == pytest.approx(0.05)


def test_a_direction_without_range_is_not_simulated_unless_its_cost_is_wanted(walk):
    # y fixed (as in the push scenario): without evaluate_cost its model is not simulated
    # and the result is the same; with it, its cost is in the total
    cfg = AdaptationConfig(model=MODEL, delta_L_limits_m=((-0.25, 0.25), (0.0, 0.0)))
    regions = [_box(*walk.step_choice(0.3).x_id_W, 0.5, 0.5)]
    for t_s, zx, zy, _ in _scenarios(walk):
        for mode in ("projected", "unconstrained"):
            full = FootstepAdapter(cfg).adapt(mode, zx, zy, walk, None, regions, t_s)
            fast = FootstepAdapter(cfg).adapt(mode, zx, zy, walk, None, regions, t_s,
                                              evaluate_cost=False)
            assert fast.delta_L_m == pytest.approx(full.delta_L_m, abs=1e-12)
            assert fast.evaluations == full.evaluations - 1 - 2 * full.projected
            assert fast.cost_unconstrained is None and full.cost_unconstrained > 0
    pp = PredictionProblem(walk, 0.3, cfg.horizon_s, MODEL, walk.step_choice(0.3),
                           planar_axes=(0,))
    with pytest.raises(ValueError, match="axis 1"):
        pp.planar_eval(1, _z0(pp, 0.0, 0.0), 0.0, *cost_matrices(cfg, 1, 0.0))
    with pytest.raises(ValueError, match="planar axis"):
        PredictionProblem(walk, 0.3, cfg.horizon_s, MODEL, planar_axes=(2,))


def test_a_modification_inside_the_dead_band_is_not_made(walk):
    band = 0.01
    plain = AdaptationConfig(model=MODEL)
    banded = AdaptationConfig(model=MODEL, dead_band_m=(0.0, band))
    inside = beyond = 0
    for t_s, zx, zy, regions in _scenarios(walk):
        big = [_box(*walk.step_choice(t_s).x_id_W, 1.0, 1.0)]
        for mode in ("projected", "exact", "penalty"):
            a = FootstepAdapter(plain).adapt(mode, zx, zy, walk, None, big, t_s)
            b = FootstepAdapter(banded).adapt(mode, zx, zy, walk, None, big, t_s)
            assert b.delta_L_unconstrained_m == pytest.approx(a.delta_L_unconstrained_m, abs=1e-12)
            assert b.delta_L_m[0] == pytest.approx(a.delta_L_m[0], abs=1e-12)
            if abs(a.delta_L_m[1]) < band:
                assert b.delta_L_m[1] == 0.0
                inside += 1
            else:
                assert b.delta_L_m[1] == pytest.approx(a.delta_L_m[1], abs=1e-12)
                beyond += 1
            assert b.cost is not None and math.isfinite(b.cost)  # the banded ΔL's cost
    assert inside and beyond  # both cases are exercised
    with pytest.raises(ValueError, match="dead_band_m"):
        AdaptationConfig(model=MODEL, dead_band_m=(0.0, -0.01))


def _box(cx, cy, hx, hy):
    return ConvexPolygon([[cx - hx, cy - hy], [cx + hx, cy - hy], [cx + hx, cy + hy],
                          [cx - hx, cy + hy]])


def _scenarios(walk):
    """(t_s, z0_x, z0_y, regions) with the unconstrained optimum often outside."""
    rng = np.random.default_rng(7)
    out = []
    for k in range(8):
        t_s = float(rng.uniform(0.2, 0.6))
        step = walk.step_choice(t_s)
        x = step.x_id_W
        regions = []
        for _ in range(int(rng.integers(1, 4))):
            c = x + rng.uniform([-0.3, -0.15], [0.35, 0.15])
            regions.append(_box(c[0], c[1], rng.uniform(0.03, 0.12), rng.uniform(0.03, 0.1)))
        zx = np.array([-5.9e-4, rng.uniform(-0.02, 0.03), 0.0, rng.uniform(-0.4, 0.6)])
        zy = np.array([-5.9e-4, rng.uniform(-0.02, 0.02), 0.0, rng.uniform(-0.3, 0.3)])
        out.append((t_s, zx, zy, regions))
    return out


def _inside_any(regions, p):
    return any(r.contains(p, tol=1e-7) for r in regions)


def test_constrained_results_lie_in_safe_regions(walk):
    ad = FootstepAdapter(CFG)
    n_projected = 0
    for t_s, zx, zy, regions in _scenarios(walk):
        for mode in ("projected", "penalty", "exact"):
            ad.reset()
            r = ad.adapt(mode, zx, zy, walk, None, regions, t_s)
            assert np.all(np.isfinite(r.foothold_W)) and np.all(np.isfinite(r.delta_L_m))
            assert _inside_any(regions, r.foothold_W), (mode, r)
            assert r.foothold_W == pytest.approx(
                r.x_id_W + walk.heading_to_world(r.delta_L_m), abs=1e-12)
            n_projected += r.projected
        r = ad.adapt("unconstrained", zx, zy, walk, None, regions, t_s)
        step = walk.step_choice(t_s)
        reach = reachable_region_W(step.stance_xy_W, step.stance_yaw_W, step.foot)
        assert reach.contains(r.foothold_W, tol=1e-7)
    assert n_projected >= 5  # the scenarios do exercise the restriction


def _brute_force_min(problem, z0, boxes, mats, step_m=2e-4):
    """The smallest true planar cost J_x(ΔL_x) + J_y(ΔL_y) over boxes of ΔL
    (((x_lo, x_hi), (y_lo, y_hi)), ...): the cost is a sum of one function of each
    component, so its minimum over a box is the sum of the minima of two dense scans."""
    best = math.inf
    for box in boxes:
        J = 0.0
        for ax, (lo, hi) in enumerate(box):
            grid = np.linspace(lo, hi, max(2, int(math.ceil((hi - lo) / step_m)) + 1))
            J += float(np.min(problem.planar_costs(ax, z0[ax], grid, *mats[ax])))
        best = min(best, J)
    return best


def test_exact_reaches_the_brute_force_optimum_over_the_safe_regions(walk):
    """Safe regions (2 x 2 cm boxes, inside the kinematic range) 5 and 7 cm from the
    unconstrained optimum along x and y: the exact mode's true cost is within 10 % of the
    optimum of a dense scan of the same cost over the regions (measured: at most 4.8 %;
    its quadratic model is not the true cost), never below it (its foothold is in a
    region), and the projected mode (the closest point, not the cheapest) is off by more
    than that in several of them (measured: up to 300 %)."""
    from lola.stabilization.constrained import prediction_problem

    assert walk.yaw_W == 0.0  # heading axes = W: a box of ΔL is a box in W
    ad = FootstepAdapter(CFG)
    rng = np.random.default_rng(3)
    gaps_exact, gaps_projected = [], []
    for _ in range(8):
        t_s = float(rng.uniform(0.2, 0.6))
        zx = np.array([-5.9e-4, rng.uniform(-0.02, 0.03), 0.0, rng.uniform(-0.4, 0.6)])
        zy = np.array([-5.9e-4, rng.uniform(-0.02, 0.02), 0.0, rng.uniform(-0.3, 0.3)])
        step = walk.step_choice(t_s, CFG.min_time_to_touchdown_s)
        x_id = step.x_id_W
        ad.reset()
        u = ad.adapt("unconstrained", zx, zy, walk, None, None, t_s).delta_L_m
        # the kinematic range of ΔL: the reachable area's extent within the limits
        v = reachable_region_W(step.stance_xy_W, step.stance_yaw_W, step.foot).vertices - x_id
        limits = [(max(v[:, d].min(), lo), min(v[:, d].max(), hi))
                  for d, (lo, hi) in enumerate(CFG.delta_L_limits_m)]
        boxes = []
        for offset in ([0.05, 0.0], [0.0, 0.07], [-0.05, 0.0], [0.0, -0.07]):
            c = u + offset
            box = [(max(c[d] - 0.01, limits[d][0]), min(c[d] + 0.01, limits[d][1]))
                   for d in (0, 1)]
            if all(hi - lo > 0.005 for lo, hi in box):
                boxes.append(box)
        regions = [_box(x_id[0] + 0.5 * (bx[0] + bx[1]), x_id[1] + 0.5 * (by[0] + by[1]),
                        0.5 * (bx[1] - bx[0]), 0.5 * (by[1] - by[0])) for bx, by in boxes]
        problem = prediction_problem(CFG, walk, t_s, step, zx, zy)
        z_st = problem.static_sinkage_m()
        mats = (cost_matrices(CFG, 0, z_st), cost_matrices(CFG, 1, z_st))
        J_min = _brute_force_min(problem, (zx, zy), boxes, mats)
        costs = {}
        for mode in ("exact", "projected"):
            ad.reset()
            r = ad.adapt(mode, zx, zy, walk, None, regions, t_s)
            assert _inside_any(regions, r.foothold_W)
            costs[mode] = r.cost
        gaps_exact.append((costs["exact"] - J_min) / J_min)
        gaps_projected.append((costs["projected"] - J_min) / J_min)
    assert len(gaps_exact) == 8
    assert min(gaps_exact) > -1e-4  # the scan's grid (0.2 mm) finds the optimum to this
    assert max(gaps_exact) < 0.10, gaps_exact
    assert sum(g > 0.10 for g in gaps_projected) >= 3, gaps_projected


def test_penalty_matches_spatial_optimum_when_unconstrained(walk):
    # one huge region: the penalty never acts, so the result is the spatial optimum
    t_s = 0.3
    step = walk.step_choice(t_s)
    regions = [_box(step.x_id_W[0], step.x_id_W[1], 1.0, 1.0)]
    zx = np.array([-5.9e-4, 0.01, 0.0, 0.3])
    zy = np.array([-5.9e-4, 0.0, 0.0, 0.1])
    import dataclasses

    # converged (not the real-time budget of one call)
    cfg = dataclasses.replace(CFG, max_iterations=20, max_evaluations=100)
    r = FootstepAdapter(cfg).adapt("penalty", zx, zy, walk, None, regions, t_s)
    assert not r.projected
    pp = PredictionProblem(walk, t_s, CFG.horizon_s, MODEL, step)
    from lola.stabilization.adaptation import spatial_cost_matrices

    zref, Q, Sz, Sp = spatial_cost_matrices(CFG, pp.static_sinkage_m())
    z0s = [zx[0], zx[1], zy[1], zx[2], zx[3], zy[3]]
    J0 = pp.spatial_eval(z0s, r.delta_L_m, zref, Q, Sz, Sp, False)[0]
    from lola.stabilization.constrained import reachable_region_W

    reach = reachable_region_W(step.stance_xy_W, step.stance_yaw_W, step.foot)
    checked = 0
    for d in ([0.005, 0], [-0.005, 0], [0, 0.005], [0, -0.005]):
        dL = r.delta_L_m + np.array(d)
        if not reach.contains(step.x_id_W + dL):
            continue  # outside the kinematic range the optimiser searches
        checked += 1
        Jd = pp.spatial_eval(z0s, dL, zref, Q, Sz, Sp, False)[0]
        assert J0 <= Jd * 1.01  # a local optimum (to the Newton tolerance on a kinky cost)
    assert checked >= 3


def test_off_empty_regions_and_bad_input(walk, caplog):
    ad = FootstepAdapter(CFG)
    zx = np.array([-5.9e-4, 0.02, 0.0, 0.4])
    zy = np.zeros(4)
    r = ad.adapt("off", zx, zy, walk, None, None, 0.3)
    assert np.all(r.delta_L_m == 0) and r.foothold_W == pytest.approx(r.x_id_W)
    for mode in ("projected", "penalty", "exact"):
        r = ad.adapt(mode, zx, zy, walk, None, [], 0.3)
        assert np.all(r.delta_L_m == 0) and r.note == "no safe region"
        assert r.foothold_W == pytest.approx(walk.step_choice(0.3).x_id_W)
    assert any("no safe region" in rec.getMessage() for rec in caplog.records)
    # no step left to modify
    r = ad.adapt("projected", zx, zy, walk, None, [_box(0, 0, 1, 1)], 2.95)
    assert r.foot == -1 and np.all(r.delta_L_m == 0)
    with pytest.raises(ValueError):
        ad.adapt("magic", zx, zy, walk, None, None, 0.3)
    with pytest.raises(ValueError):
        ad.adapt("projected", [0, math.nan, 0, 0], zy, walk, None, None, 0.3)
    assert set(MODES) == {"off", "unconstrained", "projected", "penalty", "exact"}


def test_stepping_decision_switches_to_next_step(walk):
    ad = FootstepAdapter(CFG)
    zx = np.array([-5.9e-4, 0.02, 0.0, 0.4])
    zy = np.zeros(4)
    big = [_box(0.3, 0.0, 1.0, 1.0)]
    r1 = ad.adapt("projected", zx, zy, walk, None, big, 0.5)
    r2 = ad.adapt("projected", zx, zy, walk, None, big, 0.79)  # swing foot about to land
    assert r1.foot == 1 and r2.foot == 0
    assert r2.t_touchdown_s > r1.t_touchdown_s
