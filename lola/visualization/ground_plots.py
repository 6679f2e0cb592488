"""Top-view plots of the next foothold's ground geometry (paper Fig. 12, 16 and 17).

Everything is drawn in the world ground plane (x, y in metres), as in the paper's 2D
plots: the search area A, the kinematically unreachable pieces (grey), the obstacle
polygons of the SSVs (orange) and the same enlarged by shadow and foot (light orange), the
safe convex regions (ivory, outlined), the stance foot (blue), the ideal foothold
(``x`` marker) and the modified foothold (dot). The functions only use matplotlib's
object API (no pyplot state), so they work headless.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch, Polygon

from lola.geometry.ground import InvalidArea, foot_outline_world
from lola.geometry.polygon import ConvexPolygon

__all__ = ["COLORS", "plot_ground_polygons", "save_ground_plot"]

#: Colours of the plot elements (matplotlib colour specs).
COLORS = {
    "search_area": "#303030",
    "kinematic": "#b4b4b4",
    "obstacle": "#f07f00",
    "enlarged": "#ffd49a",
    "region_fill": "#fffbd8",  # ivory, a touch darker than "ivory" to show on white
    "region_edge": "#8c7a1e",
    "stance_foot": "#1f5fd0",
    "ideal": "#1a8f2a",
    "modified": "#c0102a",
    "requested": "#404040",
}
#: Marker and colour for extra method answers (label -> point), in order of appearance.
_ANSWER_STYLES = (
    ("s", "#7b2cbf"),
    ("^", "#0a8f8f"),
    ("D", "#b05a00"),
    ("v", "#555555"),
    ("P", "#d02090"),
)


def _vertices(poly: Any) -> np.ndarray:
    """(n, 2) vertices of a ConvexPolygon or of an (n, 2) array-like [m]."""
    if isinstance(poly, ConvexPolygon):
        return np.asarray(poly.vertices)
    v = np.asarray(poly, dtype=float)
    if v.ndim != 2 or v.shape[1] != 2 or len(v) < 3 or not np.all(np.isfinite(v)):
        raise ValueError(f"polygon must be a ConvexPolygon or a finite (n>=3, 2) array, "
                         f"got shape {v.shape}")
    return v


def _point(x: Any, name: str) -> np.ndarray:
    p = np.asarray(x, dtype=float).reshape(-1)
    if p.shape[0] not in (2, 3) or not np.all(np.isfinite(p)):
        raise ValueError(f"{name} must be a finite (2,) point, got {x!r}")
    return p[:2]


def _stance_outline(stance_foot: Any) -> np.ndarray:
    """Stance foot given as (x, y, yaw), a ConvexPolygon or an (n, 2) outline."""
    if isinstance(stance_foot, ConvexPolygon):
        return np.asarray(stance_foot.vertices)
    arr = np.asarray(stance_foot, dtype=float)
    if arr.shape == (3,):
        return foot_outline_world(arr[:2], arr[2])
    return _vertices(arr)


def _add_polys(ax: Axes, polys: Sequence[np.ndarray], *, zorder: float, **kw) -> None:
    for v in polys:
        ax.add_patch(Polygon(v, closed=True, zorder=zorder, **kw))


def _draw_areas(ax: Axes, invalid_area: InvalidArea, regions, extra_regions,
                handles: list) -> np.ndarray:
    """Draw the search area, kinematic pieces, safe regions, obstacles, reachable polygon
    and extra regions of :func:`plot_ground_polygons`, appending their legend handles;
    returns the search area's vertices."""
    search = np.asarray(invalid_area.search_area_vertices)
    ax.add_patch(Polygon(search, closed=True, facecolor="white",
                         edgecolor=COLORS["search_area"], lw=1.2, zorder=0))
    handles.append(Patch(facecolor="white", edgecolor=COLORS["search_area"],
                         label="search area $\\mathcal{A}$"))

    if invalid_area.kinematic_vertices:
        _add_polys(ax, invalid_area.kinematic_vertices, zorder=1, facecolor=COLORS["kinematic"],
                   edgecolor="#8a8a8a", lw=0.6)
        handles.append(Patch(facecolor=COLORS["kinematic"], edgecolor="#8a8a8a",
                             label="kinematic limits"))

    if regions:
        _add_polys(ax, [_vertices(r) for r in regions], zorder=2,
                   facecolor=COLORS["region_fill"], edgecolor=COLORS["region_edge"],
                   lw=0.8, alpha=0.9)
        handles.append(Patch(facecolor=COLORS["region_fill"], edgecolor=COLORS["region_edge"],
                             label=f"safe regions $\\mathcal{{C}}_V$ ({len(regions)})"))

    if invalid_area.enlarged_vertices:
        _add_polys(ax, invalid_area.enlarged_vertices, zorder=3, facecolor=COLORS["enlarged"],
                   edgecolor="#e0a050", lw=0.6, alpha=0.85)
        handles.append(Patch(facecolor=COLORS["enlarged"], edgecolor="#e0a050",
                             label="obstacles enlarged (foot, shadow)"))
    if invalid_area.obstacle_vertices:
        _add_polys(ax, invalid_area.obstacle_vertices, zorder=4, facecolor=COLORS["obstacle"],
                   edgecolor="#a05000", lw=0.6)
        handles.append(Patch(facecolor=COLORS["obstacle"], edgecolor="#a05000",
                             label="obstacles (SSV ground polygons)"))

    ax.add_patch(Polygon(np.asarray(invalid_area.reachable_vertices), closed=True, fill=False,
                         edgecolor="#707070", lw=0.8, ls=":", zorder=5))
    handles.append(Line2D([], [], color="#707070", lw=0.8, ls=":", label="reachable polygon"))

    if extra_regions:
        for k, (label, poly) in enumerate(extra_regions.items()):
            color = ("#0050a0", "#a00050", "#007050")[k % 3]
            ax.add_patch(Polygon(_vertices(poly), closed=True, fill=False, edgecolor=color,
                                 lw=1.4, ls="--", zorder=6))
            handles.append(Line2D([], [], color=color, lw=1.4, ls="--", label=label))
    return search


def _set_view(ax: Axes, search: np.ndarray, view_pts: list, points, title, legend: bool,
              handles: list) -> None:
    """Limits (the search area, ``view_pts`` and ``points``), axes style, title and legend
    of :func:`plot_ground_polygons`."""
    for p in points:
        if p is not None:
            view_pts.append(_point(p, "point")[None, :])
    allv = np.vstack([search, *view_pts])
    lo = allv.min(axis=0)
    hi = allv.max(axis=0)
    pad = 0.04 * float(np.max(hi - lo))
    ax.set_xlim(lo[0] - pad, hi[0] + pad)
    ax.set_ylim(lo[1] - pad, hi[1] + pad)
    ax.set_aspect("equal")
    ax.set_facecolor("#f4f4f4")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(True, lw=0.3, color="#d0d0d0", zorder=-1)
    ax.set_axisbelow(True)
    if title:
        ax.set_title(title, fontsize=10)
    if legend:
        ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8,
                  frameon=False, borderaxespad=0.0)


def plot_ground_polygons(
    ax: Axes,
    invalid_area: InvalidArea,
    regions: Sequence[Any] | None = None,
    x_ideal=None,
    x_modified=None,
    stance_foot=None,
    foot_yaw: float | None = None,
    *,
    x_requested=None,
    answers: Mapping[str, Any] | None = None,
    extra_regions: Mapping[str, Any] | None = None,
    show_foot_at_modified: bool = True,
    legend: bool = True,
    title: str | None = None,
) -> Axes:
    """Draw the ground geometry of the next foothold on ``ax`` (world ground plane, m).

    invalid_area: the invalid area (:func:`lola.geometry.ground.invalid_area`): search area,
        kinematic pieces (grey), raw obstacle polygons (orange), enlarged ones (light orange).
    regions: safe convex regions (ConvexPolygon or (n, 2) arrays), ivory with outlines.
    x_ideal: ideal foothold (2,) [m], drawn as an ``x``.
    x_modified: modified (safe) foothold (2,) [m], drawn as a dot; with
        ``show_foot_at_modified`` the foot outline at ``foot_yaw`` is drawn around it.
    stance_foot: (x, y, yaw) of the stance foot, or its outline; drawn in blue.
    foot_yaw: yaw [rad] of the swing foot outline; default ``invalid_area.foot_yaw_rad``.
    x_requested: the (possibly invalid) foothold asked for [m]: a hollow circle with an
        arrow to ``x_modified``.
    answers: extra labelled points (e.g. each method's answer), one marker style each.
    extra_regions: extra labelled convex polygons drawn as dashed outlines (e.g. IRIS).
    Returns ``ax``.
    """
    if not isinstance(invalid_area, InvalidArea):
        raise ValueError(f"invalid_area must be an InvalidArea, got {type(invalid_area).__name__}")
    yaw = invalid_area.foot_yaw_rad if foot_yaw is None else float(foot_yaw)
    handles: list[Any] = []
    view_pts: list[np.ndarray] = []  # everything that must be in view besides the search area

    search = _draw_areas(ax, invalid_area, regions, extra_regions, handles)

    if stance_foot is not None:
        stance_v = _stance_outline(stance_foot)
        view_pts.append(stance_v)
        ax.add_patch(Polygon(stance_v, closed=True, facecolor=(0.12, 0.37, 0.82, 0.25),
                             edgecolor=COLORS["stance_foot"], lw=1.6, zorder=7))
        handles.append(Patch(facecolor=(0.12, 0.37, 0.82, 0.25),
                             edgecolor=COLORS["stance_foot"], lw=1.6, label="stance foot"))

    if x_requested is not None:
        xr = _point(x_requested, "x_requested")
        ax.plot(*xr, "o", mfc="none", mec=COLORS["requested"], ms=8, mew=1.4, zorder=9)
        handles.append(Line2D([], [], marker="o", mfc="none", mec=COLORS["requested"], ms=8,
                              mew=1.4, ls="none", label="requested foothold $x_m$"))
        if x_modified is not None:
            xm = _point(x_modified, "x_modified")
            if np.linalg.norm(xm - xr) > 1e-4:
                ax.annotate("", xy=xm, xytext=xr, zorder=8,
                            arrowprops=dict(arrowstyle="->", color=COLORS["requested"],
                                            lw=1.0, shrinkA=4, shrinkB=3))

    if answers:
        for k, (label, p) in enumerate(answers.items()):
            if p is None:
                continue
            marker, color = _ANSWER_STYLES[k % len(_ANSWER_STYLES)]
            q = _point(p, f"answers[{label!r}]")
            ax.plot(*q, marker, mfc="none", mec=color, ms=9 + 2 * k, mew=1.3, zorder=10)
            handles.append(Line2D([], [], marker=marker, mfc="none", mec=color, ms=8, mew=1.3,
                                  ls="none", label=label))

    if x_ideal is not None:
        xi = _point(x_ideal, "x_ideal")
        ax.plot(*xi, "x", color=COLORS["ideal"], ms=10, mew=2.2, zorder=11)
        handles.append(Line2D([], [], marker="x", color=COLORS["ideal"], ms=9, mew=2.2,
                              ls="none", label="ideal foothold $x_{id}$"))

    if x_modified is not None:
        xm = _point(x_modified, "x_modified")
        if show_foot_at_modified:
            ax.add_patch(Polygon(foot_outline_world(xm, yaw), closed=True, fill=False,
                                 edgecolor=COLORS["modified"], lw=1.2, ls="--", zorder=8))
        ax.plot(*xm, "o", color=COLORS["modified"], ms=7, zorder=12)
        handles.append(Line2D([], [], marker="o", color=COLORS["modified"], ms=7, ls="none",
                              label="modified foothold $x_m^*$"))
        if show_foot_at_modified:
            handles.append(Line2D([], [], color=COLORS["modified"], lw=1.2, ls="--",
                                  label="swing foot at $x_m^*$"))

    points = (x_ideal, x_modified, x_requested, *(answers or {}).values())
    _set_view(ax, search, view_pts, points, title, legend, handles)
    return ax


def save_ground_plot(path, invalid_area: InvalidArea, regions: Sequence[Any] | None = None,
                     x_ideal=None, x_modified=None, stance_foot=None,
                     foot_yaw: float | None = None, *, dpi: int = 140,
                     figsize: tuple[float, float] | None = None, **kwargs) -> Path:
    """Render :func:`plot_ground_polygons` into a new figure and save it to ``path`` (PNG,
    SVG or PDF by the suffix). Extra keyword arguments go to ``plot_ground_polygons``.
    Returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if figsize is None:
        ext = np.ptp(np.asarray(invalid_area.search_area_vertices), axis=0)
        aspect = float(ext[1] / max(ext[0], 1e-9))
        width = 9.0
        figsize = (width, max(3.0, min(9.0, 0.62 * width * aspect + 1.2)))
    fig = Figure(figsize=figsize)
    ax = fig.add_subplot(1, 1, 1)
    plot_ground_polygons(ax, invalid_area, regions, x_ideal, x_modified, stance_foot,
                         foot_yaw, **kwargs)
    fig.savefig(path, dpi=dpi, bbox_inches="tight")
    return path
