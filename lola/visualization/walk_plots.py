"""Plots of a walking run: footprints with CoM and CoP, inclination, foot heights."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from lola.robot.parameters import FOOT_OUTLINE_M  # noqa: E402


def save_figure(fig, path: Path) -> Path:
    """Lay out, write (130 dpi) and close ``fig``; returns ``path``."""
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path

FOOT_COLORS = {"right": "tab:blue", "left": "tab:red"}


def _footprint(ax, x, y, yaw, color, **kw):
    c, s = np.cos(yaw), np.sin(yaw)
    R = np.array([[c, -s], [s, c]])
    pts = (R @ FOOT_OUTLINE_M.T).T + [x, y]
    pts = np.vstack([pts, pts[:1]])
    ax.plot(pts[:, 0], pts[:, 1], color=color, **kw)


def plot_walk(walk, out_dir: Path) -> list[Path]:
    """Write walk_xy.png (top view), walk_time.png (time series); return the paths."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    m = walk.monitor
    motion = walk.ideal_motion.motion
    t = np.asarray(m.t)
    com = np.asarray(m.p_WCoM)
    cop = np.asarray(m.cop_W) if m.cop_W else np.zeros((0, 2))
    params = walk.walking_parameters
    paths = []

    fig, ax = plt.subplots(figsize=(9, 5))
    for f in (params.initial_right, params.initial_left, *params.steps):
        _footprint(ax, f.x_m, f.y_m, f.yaw_rad, FOOT_COLORS[f.foot], lw=1.0, alpha=0.8)
    ref = np.asarray(m.cop_ref)[:, :2] if m.cop_ref else np.array(
        [motion.sample(ti).p_WCoP_ref[:2] for ti in t])
    ax.plot(ref[:, 0], ref[:, 1], color="tab:cyan", lw=1.2, label="CoP reference")
    if len(cop):
        ax.plot(cop[:, 0], cop[:, 1], ".", color="tab:orange", ms=1.5, label="CoP measured")
    ax.plot(com[:, 0], com[:, 1], color="tab:green", lw=1.5, label="CoM (true)")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.legend(loc="upper left", fontsize=8)
    ax.set_title("Footholds (blue right, red left), CoM and CoP")
    paths.append(save_figure(fig, out_dir / "walk_xy.png"))

    fig, axes = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    rpy = np.asarray(m.rpy_WB)
    axes[0].plot(t, np.degrees(rpy[:, 0]), label="roll")
    axes[0].plot(t, np.degrees(rpy[:, 1]), label="pitch")
    axes[0].set_ylabel("upper body [deg]")
    axes[0].legend(fontsize=8)
    com_ref = np.asarray(m.com_ideal) if m.com_ideal else np.array(
        [motion.sample(ti).p_WCoM for ti in t])
    axes[1].plot(t, com[:, 0], label="CoM x true")
    axes[1].plot(t, com_ref[:, 0], "--", label="CoM x ideal")
    axes[1].plot(t, com[:, 1], label="CoM y true")
    axes[1].plot(t, com_ref[:, 1], "--", label="CoM y ideal")
    axes[1].set_ylabel("CoM [m]")
    axes[1].legend(fontsize=8, ncol=2)
    for side in ("right", "left"):
        s = np.asarray(m.soles[side])
        axes[2].plot(t, s[:, 2], color=FOOT_COLORS[side], label=f"{side} sole z")
    axes[2].set_ylabel("sole height [m]")
    axes[2].set_xlabel("t [s]")
    axes[2].legend(fontsize=8)
    paths.append(save_figure(fig, out_dir / "walk_time.png"))
    return paths
