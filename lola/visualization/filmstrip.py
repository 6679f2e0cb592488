"""A filmstrip of a walk (in the manner of the paper's Fig. 23): the simulated robot and its
scenery rendered by Drake's VTK renderer (headless) at chosen times, from a camera that
follows the robot, one panel per time, in a grid.

The frames come from the plant's positions recorded by the monitor, set into a context of
a plant with the same geometry (the caller's: a station built for rendering, with a
renderer added before its context), so the pictures show what the simulation did.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from pydrake.geometry import (  # noqa: E402
    ClippingRange, ColorRenderCamera, MakeRenderEngineVtk, RenderCameraCore,
    RenderEngineVtkParams)
from pydrake.math import RigidTransform, RotationMatrix  # noqa: E402
from pydrake.systems.sensors import CameraInfo  # noqa: E402

from lola.visualization.walk_plots import save_figure  # noqa: E402

#: Name of the renderer :func:`add_filmstrip_renderer` adds.
RENDERER = "filmstrip_vtk"
#: The camera relative to the robot's base (x ahead, y to its left, W's axes) [m]: behind
#: and to the right of it, above, looking at a point just ahead of it at hip height.
CAMERA_OFFSET_M = np.array([-1.2, -3.3, 1.9])
TARGET_OFFSET_M = np.array([0.15, 0.0, 0.6])
PANEL_PX = (400, 340)
FIELD_OF_VIEW_Y_DEG = 50.0


def add_filmstrip_renderer(scene_graph) -> None:
    """Add the VTK renderer to ``scene_graph`` (before any of its contexts exists)."""
    scene_graph.AddRenderer(RENDERER, MakeRenderEngineVtk(RenderEngineVtkParams()))


def look_at(p_WC: np.ndarray, target_W: np.ndarray) -> RigidTransform:
    """X_WC of a camera at ``p_WC`` looking at ``target_W``, image up along +z (Drake's
    camera frame: z forward, x right, y down)."""
    z = np.asarray(target_W, float) - np.asarray(p_WC, float)
    z /= np.linalg.norm(z)
    x = np.cross(z, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return RigidTransform(RotationMatrix(np.column_stack([x, y, z])), np.asarray(p_WC, float))


def frame_times(t_s: np.ndarray, base_xy: np.ndarray, events_s=(), n_frames: int = 8
                ) -> np.ndarray:
    """``n_frames`` times from the first to the last motion of the base (moving faster
    than 2 cm/s), evenly spaced, with each event time (a push) + 0.15 s replacing the
    nearest of them; sorted."""
    speed = np.r_[0.0, np.hypot(*np.diff(base_xy, axis=0).T) / np.diff(t_s)]
    moving = np.flatnonzero(speed > 0.02)
    t0, t1 = (t_s[moving[0]], t_s[moving[-1]]) if moving.size else (t_s[0], t_s[-1])
    times = list(np.linspace(t0, t1, n_frames))
    for e in events_s:
        te = float(e) + 0.15
        if t_s[0] <= te <= t_s[-1]:
            k = int(np.argmin([abs(t - te) for t in times]))
            times[k] = te
    return np.array(sorted(times))


def render_filmstrip(plant, scene_graph, root_context, t_s: np.ndarray, q: np.ndarray,
                     base_index: int, times_s, labels, path: Path, columns: int = 4) -> Path:
    """Render the plant at positions ``q`` (n, nq) recorded at ``t_s`` (n,), at each of
    ``times_s`` (the nearest record), with its label, into a grid figure at ``path``.
    ``base_index``: index in q of the floating base's x (its y, z follow). The renderer
    of :func:`add_filmstrip_renderer` must be in ``scene_graph``."""
    camera = ColorRenderCamera(RenderCameraCore(
        RENDERER, CameraInfo(PANEL_PX[0], PANEL_PX[1], np.radians(FIELD_OF_VIEW_Y_DEG)),
        ClippingRange(0.1, 30.0), RigidTransform()), False)
    plant_context = plant.GetMyMutableContextFromRoot(root_context)
    sg_context = scene_graph.GetMyContextFromRoot(root_context)
    rows = -(-len(times_s) // columns)
    fig, axes = plt.subplots(rows, columns, figsize=(3.2 * columns, 2.9 * rows),
                             squeeze=False)
    for ax in axes.ravel():
        ax.axis("off")
    for ax, t, label in zip(axes.ravel(), times_s, labels):
        k = int(np.argmin(np.abs(t_s - t)))
        plant.SetPositions(plant_context, q[k])
        base = q[k][base_index:base_index + 3]
        X_WC = look_at(base * [1, 1, 0] + CAMERA_OFFSET_M, base * [1, 1, 0] + TARGET_OFFSET_M)
        image = scene_graph.get_query_output_port().Eval(sg_context).RenderColorImage(
            camera, scene_graph.world_frame_id(), X_WC)
        ax.imshow(np.array(image.data)[:, :, :3])
        ax.set_title(label, fontsize=9)
    fig.tight_layout()
    return save_figure(fig, path)
