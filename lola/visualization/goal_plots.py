"""Top view of a walk to a goal (in the manner of the paper's Fig. 22): the obstacles'
footprints, the global path, every plan of the A*-thread as outlines, the footholds walked
on filled, and the true soles' paths."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.patches import Polygon  # noqa: E402
import numpy as np  # noqa: E402

from lola.planning.global_path import blocking_footprints  # noqa: E402
from lola.robot.parameters import FOOT_OUTLINE_M  # noqa: E402
from lola.visualization.walk_plots import FOOT_COLORS, save_figure  # noqa: E402


def _foot(x, y, yaw) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    return FOOT_OUTLINE_M @ np.array([[c, s], [-s, c]]) + [x, y]


def plot_goal_walk(walk, planner, out_dir: Path) -> list[Path]:
    """Write goal_walk_xy.png; return its path. ``planner``: the run's
    :class:`lola.planning.goal_walk.GoalStepPlanner`."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    env = planner.environment  # what the planner saw (E), not the plant
    high = blocking_footprints(env, planner.config.max_step_over_height_m)
    high_ids = {obj_id for obj_id, _ in high}
    low = [(i, p) for i, p in blocking_footprints(env, -1.0) if i not in high_ids]
    fig, ax = plt.subplots(figsize=(10, 5.5))
    for shapes, color, label in ((high, "tab:orange", "obstacles (E)"),
                                 (low, "navajowhite", "obstacles to step over (E)")):
        for k, (_, poly) in enumerate(shapes):
            ax.add_patch(Polygon(poly.vertices, closed=True, color=color, alpha=0.6,
                                 label=label if k == 0 else None))
    for k, surface in enumerate(env.surfaces):
        ax.add_patch(Polygon(np.asarray(surface.corners_m)[:, :2], closed=True, fill=False,
                             hatch="//", color="tab:brown",
                             label="steppable surfaces (E)" if k == 0 else None))
    for k, global_path in enumerate(planner.paths):
        pts = global_path.points_xy
        last = k == len(planner.paths) - 1
        ax.plot(pts[:, 0], pts[:, 1], "k--" if last else "k:", lw=1.2 if last else 0.8,
                label="global path (OMPL)" if last else "earlier global paths" if k == 0
                else None)
    for record in planner.records:
        for f in record.plan.steps:
            pts = _foot(f.x_m, f.y_m, f.yaw_rad)
            ax.plot(*np.vstack([pts, pts[:1]]).T, color=FOOT_COLORS[f.foot], lw=0.4,
                    alpha=0.35)
    for k, record in enumerate(planner.records):
        f = record.stance
        ax.add_patch(Polygon(_foot(f.x_m, f.y_m, f.yaw_rad), closed=True,
                             color=FOOT_COLORS[f.foot], alpha=0.55,
                             label="footholds walked on" if k == 0 else None))
    m = walk.monitor
    for side in ("right", "left"):
        sole = np.asarray(m.soles[side])
        ax.plot(sole[:, 0], sole[:, 1], color=FOOT_COLORS[side], lw=0.6,
                label=f"{side} sole (true)")
    gx, gy, gyaw = planner.goal
    ax.plot([gx], [gy], marker="*", ms=14, color="gold", mec="k", label="goal")
    if planner.changes_taken:  # the first goal and every one changed since
        earlier = [planner.paths[0].points_xy[-1]] + [
            goal[:2] for _, goal in planner.goal_changes[:planner.changes_taken - 1]]
        xy = np.asarray(earlier, dtype=float)
        ax.plot(xy[:, 0], xy[:, 1], ls="none", marker="*", ms=11, color="none", mec="k",
                label="earlier goals")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.legend(loc="upper left", fontsize=7, ncol=2)
    ax.set_title("Walk to the goal: plans of the A*-thread (outlines), footholds walked on "
                 "(filled)", fontsize=10)
    return [save_figure(fig, out_dir / "goal_walk_xy.png")]
