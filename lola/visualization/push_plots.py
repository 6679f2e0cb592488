"""Plots of a push-recovery run in the style of the paper's Fig. 14, 15, 16/17 and 20."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from lola.rotations import rpy_to_matrix  # noqa: E402
from lola.stabilization.observer import inclinations_from_orientation  # noqa: E402
from lola.visualization.ground_plots import plot_ground_polygons  # noqa: E402
from lola.visualization.walk_plots import save_figure  # noqa: E402

FOOT_COLORS = {"right": "tab:blue", "left": "tab:red"}


def plot_push_recovery(walk, report: dict, out_dir) -> list[Path]:
    """Write fig14_push_inclination.png, fig15_foot_x.png, fig16_step_polygons.png and
    fig20_delta_L.png into out_dir; return their paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    m = walk.monitor
    t = np.asarray(m.t)
    s = walk.scenario
    paths = []

    # Fig. 14: push force and inclination errors.
    fig, (a0, a1) = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    force = np.array([np.linalg.norm(s.push.force_W_N(ti)) for ti in t])
    a0.plot(t, force, color="k")
    a0.set_ylabel("push force [N]")
    a0.set_title(f"push {s.push.impulse_Ns:.0f} N s at {s.push.time_s:.1f} s, "
                 f"{s.push.direction_deg:.0f} deg; adaptation: {report['adaptation']}")
    incl = np.array([inclinations_from_orientation(rpy_to_matrix(r))[0] for r in m.rpy_WB])
    a1.plot(t, np.degrees(incl[:, 0]), label="phi_x (true)", color="tab:blue")
    a1.plot(t, np.degrees(incl[:, 1]), label="phi_y (true)", color="tab:red")
    log = walk.observer_log
    if log is not None and walk.simulator is not None:
        lg = log.FindLog(walk.simulator.get_context())
        a1.plot(lg.sample_times(), np.degrees(lg.data()[1]), "--", color="tab:blue", lw=0.8,
                label="phi_x (observer)")
        a1.plot(lg.sample_times(), np.degrees(lg.data()[5]), "--", color="tab:red", lw=0.8,
                label="phi_y (observer)")
    a1.set_ylabel("inclination error [deg]")
    a1.set_xlabel("t [s]")
    a1.legend(fontsize=8)
    paths.append(save_figure(fig, out / "fig14_push_inclination.png"))

    # Fig. 15: foot x trajectories, ideal and adapted (and measured).
    fig, ax = plt.subplots(figsize=(9, 4.5))
    for side in ("right", "left"):
        ideal = np.asarray(m.feet_ideal[side])
        target = np.asarray(m.feet_target[side])
        real = np.asarray(m.soles[side])
        n = min(len(ideal), len(t))
        ax.plot(t[:n], ideal[:n, 0], ":", color=FOOT_COLORS[side], label=f"{side} ideal")
        ax.plot(t[:n], target[:n, 0], "-", color=FOOT_COLORS[side], label=f"{side} adapted")
        ax.plot(t, real[:, 0], "-", color=FOOT_COLORS[side], alpha=0.35, lw=3,
                label=f"{side} measured")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("foot x [m]")
    ax.legend(fontsize=8, ncol=3)
    ax.set_title("Foot trajectories (x): ideal, adapted, measured")
    paths.append(save_figure(fig, out / "fig15_foot_x.png"))

    # Fig. 16/17: each modified step's ground polygons.
    regions = walk.safe_regions_history()
    shown = [k for k in sorted(regions) if k in set(report.get("modified_steps", []))]
    if not shown:
        shown = [k for k in sorted(regions) if s.push.time_s - 1.0 <= _step_start(walk, k)
                 <= s.push.time_s + 2.5][:4]
    if shown:
        n = len(shown)
        cols = min(n, 3)
        rows = math.ceil(n / cols)
        fig, axes = plt.subplots(rows, cols, figsize=(5 * cols, 4.6 * rows), squeeze=False)
        steps = {st["index"]: st for st in report["footholds"]}
        for ax, k in zip(axes.flat, shown):
            sr = regions[k]
            st = steps.get(k, {})
            ex = st.get("executed")
            x_mod = None if ex is None else np.array([ex["x"], ex["y"]])
            dlu = st.get("delta_L_unconstrained_m")
            x_req = None if dlu is None else sr.x_id + np.asarray(dlu)
            plot_ground_polygons(ax, sr.invalid, sr.regions, x_ideal=sr.x_id,
                                 x_modified=x_mod, x_requested=x_req,
                                 stance_foot=(sr.stance_xy[0], sr.stance_xy[1],
                                              sr.stance_yaw_rad),
                                 foot_yaw=sr.foot_yaw_rad, legend=(k == shown[0]),
                                 title=f"step {k} ({sr.foot} foot)")
        for ax in list(axes.flat)[n:]:
            ax.axis("off")
        paths.append(save_figure(fig, out / "fig16_step_polygons.png"))

    # Fig. 20: delta L_x before and after the safe-region constraint.
    records = walk.adaptation_records()
    hist = list(records.history) if records is not None else []
    if hist:
        th = np.array([h[0] for h in hist])
        du = np.array([h[2] for h in hist])
        dc = np.array([h[3] for h in hist])
        stp = np.array([h[1] for h in hist])
        fig, axes = plt.subplots(2, 1, figsize=(9, 5.5), sharex=True)
        for ax, k, name in ((axes[0], 0, "x"), (axes[1], 1, "y")):
            for g in np.unique(stp):
                sel = stp == g
                ax.plot(th[sel], du[sel, k], ":", color="tab:gray")
                ax.plot(th[sel], dc[sel, k], "-", color="tab:green")
            ax.plot([], [], ":", color="tab:gray", label=f"dL_{name} (unconstrained)")
            ax.plot([], [], "-", color="tab:green", label=f"dL*_{name} (safe)")
            ax.set_ylabel(f"dL_{name} [m]")
            lo, hi = ax.get_ylim()  # at least ±1 cm: rounding noise is not a modification
            ax.set_ylim(min(lo, -0.01), max(hi, 0.01))
            ax.legend(fontsize=8)
        axes[1].set_xlabel("t [s]")
        axes[0].set_title("Footstep modification before and after the collision check")
        paths.append(save_figure(fig, out / "fig20_delta_L.png"))
    return paths


def _step_start(walk, k: int) -> float:
    starts = walk.ideal_motion.motion.step_start_times_s
    return float(starts[k]) if k < len(starts) else math.inf
