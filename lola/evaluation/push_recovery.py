"""The push-recovery report (experiments/push_recovery.py): what happened, measured."""

from __future__ import annotations

import math

import numpy as np

from lola.evaluation.geometry import (box_footprint, cylinder_footprint, foot_polygon,
                                      polygon_clearance_m)
from lola.evaluation.walking import obstacle_report, walk_report
from lola.planning.motion import executed_footholds
from lola.rotations import rpy_to_matrix
from lola.stabilization.observer import inclinations_from_orientation


def true_inclinations(monitor) -> np.ndarray:
    """(n, 2) inclination errors (φx, φy) of the true upper body against upright, in its
    heading axes, at the monitor's samples."""
    return np.array([inclinations_from_orientation(rpy_to_matrix(rpy))[0]
                     for rpy in monitor.rpy_WB]).reshape(-1, 2)


def push_recovery_report(walk, sim: dict) -> dict:
    """walk_report plus collisions, clearance, inclination errors, push, adaptation and the
    ideal and executed foothold of every step."""
    report = walk_report(walk, sim)
    s = walk.scenario
    m = walk.monitor
    t = np.asarray(m.t)
    # The obstacles' footprints (a foothold on a platform's top is allowed).
    footprints = [box_footprint(o.center_m, o.size_m, o.yaw_deg) for o in s.obstacles]
    footprints += [cylinder_footprint(c.center_m, c.radius_m) for c in s.cylinders]
    obstacles = obstacle_report(walk)
    collisions = obstacles["collisions"]
    incl = true_inclinations(m)
    # How upright the robot was at each collision (a limb flailing in a fall vs. a step).
    for c in collisions:
        k = int(np.searchsorted(t, c["t_s"]))
        if len(incl):
            c["inclination_rad"] = float(np.max(np.abs(incl[min(k, len(incl) - 1)])))
    report.update(obstacles)
    report["max_inclination_error_rad"] = float(np.max(np.abs(incl))) if len(incl) else 0.0
    report["max_inclination_error_x_rad"] = float(np.max(np.abs(incl[:, 0]))) if len(incl) else 0.0
    report["max_inclination_error_y_rad"] = float(np.max(np.abs(incl[:, 1]))) if len(incl) else 0.0
    report["push"] = {"impulse_ns": s.push.impulse_Ns, "duration_s": s.push.duration_s,
                      "direction_deg": s.push.direction_deg, "time_s": s.push.time_s}
    report["adaptation"] = s.robust.adaptation.mode if s.robust.enabled else "off"
    plan = m.plan
    executed = executed_footholds(plan, m.modification) if plan is not None else {}
    steps = []
    for i, ideal in enumerate(walk.walking_parameters.steps):
        e = executed.get(i)
        mod = m.modifications.get(i)
        steps.append({
            "index": i, "foot": ideal.foot,
            "ideal": {"x": ideal.x_m, "y": ideal.y_m, "yaw": ideal.yaw_rad},
            "executed": None if e is None else {"x": e.x_m, "y": e.y_m, "yaw": e.yaw_rad},
            "delta_L_m": None if mod is None else [float(v) for v in mod.delta_L_W],
            "delta_L_unconstrained_m": None if mod is None else [
                float(v) for v in mod.delta_L_unconstrained_W],
        })
    report["footholds"] = steps
    # The planner's guarantee: no commanded foothold puts the foot outline over an obstacle.
    report["commanded_foothold_collisions"] = [
        st["index"] for st in steps if st["executed"] is not None and any(
            polygon_clearance_m(foot_polygon(st["executed"]["x"], st["executed"]["y"],
                                             st["executed"]["yaw"]), fp) < -1e-6
            for fp in footprints)]
    report["modified_steps"] = [st["index"] for st in steps
                                if st["delta_L_m"] is not None
                                and np.linalg.norm(st["delta_L_m"]) > 0.01]
    obs_log = walk.observer_log
    if obs_log is not None and walk.simulator is not None:
        log = obs_log.FindLog(walk.simulator.get_context())
        tl, data = log.sample_times(), log.data()
        if len(tl) and len(t):
            est_x = np.interp(t, tl, data[1])
            est_y = np.interp(t, tl, data[5])
            err = np.stack([est_x - incl[:, 0], est_y - incl[:, 1]], axis=1)
            # Until a fall (afterwards the model no longer describes the robot).
            t_stop = m.fall_time_s if m.fall_time_s is not None else math.inf
            mask = (t > 0.05) & (t < t_stop)
            report["observer_inclination_rms_error_rad"] = [
                float(np.sqrt(np.mean(err[mask, k] ** 2))) for k in range(2)]
            report["observer_inclination_max_error_rad"] = [
                float(np.max(np.abs(err[mask, k]))) for k in range(2)]
            report["observer_max_disturbance_Nm"] = [float(np.max(np.abs(data[8]))),
                                                     float(np.max(np.abs(data[9])))]
    records = walk.adaptation_records() if walk.simulator is not None else None
    history = list(records.history) if records is not None else []
    if history:
        times_us = [h[4].compute_time_s * 1e6 for h in history]
        report["adapt_compute_us"] = {"avg": float(np.mean(times_us)),
                                      "max": float(np.max(times_us)),
                                      "count": len(times_us)}
        if report["adaptation"] == "exact":
            report["exact_vs_projected"] = exact_cost_reduction(history)
    if records is not None:
        report["early_touchdowns"] = [
            {"index": int(k), "foot": side, "time_s": float(t_s), "force_N": float(f_z)}
            for t_s, k, side, f_z in records.early_touchdowns]
        report["unreachable_modifications"] = [
            {"index": int(k), "time_s": float(t_s), "delta_L_W_m": [float(v) for v in d]}
            for t_s, k, d in records.unreachable]
    comparisons = list(records.comparisons) if records is not None else []
    if comparisons:
        report["mode_comparison"] = mode_comparison(comparisons)
    return report


def exact_cost_reduction(history) -> dict:
    """How much lower the exact mode's true cost is than the projected solution's, over
    the adaptations of a run. The projected solution is one of the exact mode's candidates
    (when the unconstrained optimum is valid both are that optimum: reduction 0)."""
    J_p, J_e = [], []
    for _, _, _, _, r in history:
        if r.cost is None:
            continue
        proj = [c[2] for c in r.candidates if c[0] == "projected"]
        J_p.append(proj[0] if proj else r.cost)
        J_e.append(r.cost)
    if not J_e:
        return {"instants": 0}
    J_p, J_e = np.asarray(J_p), np.asarray(J_e)
    red = J_p - J_e
    rel = red / np.maximum(J_p, 1e-12)
    return {"instants": int(len(J_e)), "instants_lower": int(np.sum(red > 1e-12)),
            "never_higher": bool(np.all(red >= -1e-12)),
            "cost_reduction_mean": float(np.mean(red)), "cost_reduction_max": float(np.max(red)),
            "relative_reduction_mean": float(np.mean(rel)),
            "relative_reduction_max": float(np.max(rel)),
            "projected_cost_mean": float(np.mean(J_p)), "exact_cost_mean": float(np.mean(J_e))}


def mode_comparison(comparisons) -> dict:
    """Per compared mode: the distance between the applied mode's modified foothold and the
    compared mode's, at every adaptation (same inputs) and at the last adaptation of each
    step (the foothold each would have landed on)."""
    out: dict = {}
    for mode in sorted({c[2] for c in comparisons}):
        rows = [c for c in comparisons if c[2] == mode]
        d = np.array([float(np.linalg.norm(a.foothold_W - b.foothold_W)) for _, _, _, a, b in rows])
        last: dict = {}
        for t, step, _, a, b in rows:
            last[step] = (a, b)
        per_step = [{"index": int(k), "applied_m": [float(v) for v in a.foothold_W],
                     "compared_m": [float(v) for v in b.foothold_W],
                     "difference_m": float(np.linalg.norm(a.foothold_W - b.foothold_W))}
                    for k, (a, b) in sorted(last.items())]
        out[mode] = {"instants": int(len(d)), "foothold_difference_mean_m": float(np.mean(d)),
                     "foothold_difference_max_m": float(np.max(d)),
                     "foothold_difference_rms_m": float(np.sqrt(np.mean(d ** 2))),
                     "per_step": per_step}
    return out
