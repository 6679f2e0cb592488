"""The sagittal prediction model (paper 5.1) against the simulated robot during a push run.

At each ``--at`` time the simulation pauses; from the trajectory adaptation's own inputs
(plan, observer state, current modification) the planar x model is evaluated: the cost
J(ΔL) over the kinematic range and the predicted pitch φ(t) for the ΔL the controller
applies then. The run then continues, and the prediction is compared with the robot's
true pitch (heading axes) over the horizon, until a fall. The robot's later course includes
the controller's later decisions (the modification may change after the pause), so a
difference is the model's error only while the applied ΔL stays as it was.

    python experiments/prediction_check.py --at 5.2 5.85 5.95 --report pred.json
    python experiments/prediction_check.py --impulse 22 --no-obstacle --at 5.3 5.8

Takes push_recovery.py's flags (scenario, impulse, obstacle, adaptation mode).
"""

from __future__ import annotations

import math

import numpy as np

from lola.diagram import build_walk_diagram
from lola.experiment import (
    clean_exits, positive_seconds, start_simulator, write_json)
from lola.evaluation.push_recovery import true_inclinations
from lola.stabilization.adaptation import cost_matrices
from lola.stabilization.constrained import prediction_problem
from lola.stabilization.foot_offsets import foot_offsets_T


def predict_at(walk, context, t_s: float, grid_m: np.ndarray) -> dict | None:
    """The x model's cost over ``grid_m`` and its φ(t) for the applied ΔL, at t_s."""
    ad = walk.adaptation
    actx = ad.GetMyContextFromRoot(context)
    plan = ad.GetInputPort("ideal_motion").Eval(actx)
    est = np.asarray(ad.GetInputPort("estimate").Eval(actx), dtype=float)
    tr = plan.prediction_trajectories()
    cfg = ad.adaptation_config
    step = tr.step_choice(t_s, cfg.min_time_to_touchdown_s)
    if step is None:
        return None
    g = plan.global_step_at_touchdown(step.t_touchdown_s)
    cur = ad.current_modification(actx)
    cur = cur if cur is not None and cur.step_index == g else None
    offsets = foot_offsets_T(cur, tr, t_s, plan)
    pp = prediction_problem(cfg, tr, t_s, step, est[0:4], est[4:8], offsets)
    mats = cost_matrices(cfg, 0, pp.static_sinkage_m())
    z0 = est[0:4]
    J = np.array([pp.planar_eval(0, z0, float(d), *mats, False)[0] for d in grid_m])
    dL = 0.0 if cur is None else float(tr.world_to_heading(cur.delta_L_W)[0])
    X = pp.simulate_planar(0, z0, dL)
    return {"t_s": t_s, "step": g, "touchdown_s": step.t_touchdown_s, "z0_x": z0.tolist(),
            "applied_delta_L_m": dL, "grid_m": grid_m.tolist(), "cost": J.tolist(),
            "argmin_m": float(grid_m[int(np.argmin(J))]),
            "times_s": np.asarray(pp.times_s, dtype=float).tolist(),
            "phi_predicted_rad": X[:, 1].tolist()}


@clean_exits
def main(argv=None) -> int:
    import argparse

    import push_recovery as P

    pre = argparse.ArgumentParser(add_help=False)
    pre.add_argument("--at", type=positive_seconds, nargs="+", default=[5.2, 5.85, 5.95])
    known, rest = pre.parse_known_args(argv)
    if "-h" in rest or "--help" in rest:
        print(__doc__ + "\n  --at T [T ...]        pause times (s), default 5.2 5.85 5.95\n")
    args = P.parse_args(["--no-meshcat"] + rest)
    scenario = P.scenario_from_args(args)
    if not scenario.robust.enabled or scenario.robust.adaptation.mode == "off":
        raise SystemExit("prediction_check: needs the trajectory adaptation (not mode off)")
    walk = build_walk_diagram(scenario)
    sim = start_simulator(walk)
    context = sim.get_mutable_context()
    cfg = walk.adaptation.adaptation_config
    lo, hi = cfg.delta_L_limits_m[0]
    grid = np.linspace(lo, hi, 21)
    checks = []
    for t in sorted(known.at):
        sim.AdvanceTo(t)
        c = predict_at(walk, context, t, grid)
        if c is not None:
            checks.append(c)
    end = max(known.at) + cfg.horizon_s
    while context.get_time() < end - 1e-9 and not walk.monitor.fell:
        sim.AdvanceTo(min(end, context.get_time() + 0.25))
    m = walk.monitor
    t_true = np.asarray(m.t)
    phi_true = true_inclinations(m)[:, 0]
    t_stop = m.fall_time_s if m.fall_time_s is not None else math.inf
    print(f"{'t [s]':>6} {'phi0':>7} {'dL':>6} {'argmin J':>8}   phi predicted / true at "
          f"+0.1, +0.3, +0.5, +1.0 s   RMS [rad]")
    for c in checks:
        tp = np.asarray(c["times_s"])
        ok = tp < t_stop
        true = np.interp(tp, t_true, phi_true)
        pred = np.asarray(c["phi_predicted_rad"])
        c["phi_true_rad"] = true.tolist()
        c["rms_error_rad"] = (float(np.sqrt(np.mean((pred[ok] - true[ok]) ** 2)))
                              if ok.any() else None)
        marks = []
        for dt in (0.1, 0.3, 0.5, 1.0):
            tt = c["t_s"] + dt
            if tt <= tp[-1] and tt < t_stop:
                marks.append(f"{np.interp(tt, tp, pred):+.3f}/{np.interp(tt, tp, true):+.3f}")
            else:
                marks.append("   -   ")
        rms = "-" if c["rms_error_rad"] is None else f"{c['rms_error_rad']:.3f}"
        print(f"{c['t_s']:6.2f} {c['z0_x'][1]:+7.3f} {c['applied_delta_L_m']:+6.3f} "
              f"{c['argmin_m']:+8.3f}   {'  '.join(marks)}   {rms}")
    out = {"fell": bool(m.fell), "fall_time_s": m.fall_time_s, "checks": checks,
           "push": {"impulse_ns": scenario.push.impulse_Ns, "time_s": scenario.push.time_s},
           "obstacles": len(scenario.obstacles)}
    if args.report:
        write_json(args.report, out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
