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

from lola.evaluation.geometry import box_footprint, cylinder_footprint  # noqa: E402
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
    s = walk.scenario
    fig, ax = plt.subplots(figsize=(10, 5.5))
    shapes = [box_footprint(o.center_m, o.size_m, o.yaw_deg) for o in s.obstacles]
    shapes += [cylinder_footprint(c.center_m, c.radius_m) for c in s.cylinders]
    for k, poly in enumerate(shapes):
        ax.add_patch(Polygon(poly.vertices, closed=True, color="tab:orange", alpha=0.6,
                             label="obstacles" if k == 0 else None))
    for k, p in enumerate(s.platforms):
        ax.add_patch(Polygon(box_footprint(p.center_m, p.size_m, p.yaw_deg).vertices,
                             closed=True, fill=False, hatch="//", color="tab:brown",
                             label="platforms" if k == 0 else None))
    path = planner.global_path.points_xy
    ax.plot(path[:, 0], path[:, 1], "k--", lw=1.2, label="global path (OMPL)")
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
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.legend(loc="upper left", fontsize=7, ncol=2)
    ax.set_title("Walk to the goal: plans of the A*-thread (outlines), footholds walked on "
                 "(filled)", fontsize=10)
    return [save_figure(fig, out_dir / "goal_walk_xy.png")]
