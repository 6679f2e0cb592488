"""Meshcat overlay for push recovery: the environment's SSVs, each step's ground polygons
(kinematic limits, obstacles enlarged by the foot, safe regions), the ideal and modified
footholds and the push (paper Fig. 16, 21). Each step's drawing is shown while that step
is the next foothold, also in a recorded replay (visibility is recorded per frame)."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import Cylinder, Meshcat, Rgba
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import EventStatus

from lola.planning.motion import FootstepModification
from lola.systems.leaf_system import LolaLeafSystem
from lola.visualization.meshcat_geometry import draw_foothold, draw_ground_polygons, draw_ssvs

PREFIX = "/push_recovery"
KINEMATIC_RGBA = Rgba(0.5, 0.5, 0.5, 0.35)
OBSTACLE_RGBA = Rgba(0.95, 0.55, 0.15, 0.55)
ENLARGED_RGBA = Rgba(1.0, 0.75, 0.45, 0.35)
REGION_RGBA = Rgba(1.0, 1.0, 0.85, 0.55)
IDEAL_RGBA = Rgba(0.1, 0.1, 0.1, 0.6)
MODIFIED_RGBA = Rgba(0.1, 0.75, 0.2, 0.8)
PUSH_RGBA = Rgba(0.9, 0.0, 0.9, 1.0)


def add_static_scene(meshcat: Meshcat, walk) -> None:
    """The environment model E as SSVs (what the controllers know of the obstacles), and a
    camera looking at the robot and the box from the front right."""
    meshcat.SetCameraPose(camera_in_world=[1.8, -1.5, 1.3], target_in_world=[0.15, 0.0, 0.65])
    if walk.environment is not None:
        draw_ssvs(meshcat, f"{PREFIX}/environment_ssvs", walk.environment.all_ssvs(),
                  Rgba(0.9, 0.4, 0.1, 0.35))


def draw_step_polygons(meshcat: Meshcat, path: str, sr) -> None:
    """One step's ground polygons and its ideal foothold under ``path``."""
    ia = sr.invalid
    z = 0.001
    if ia is not None:
        draw_ground_polygons(meshcat, f"{path}/kinematic", list(ia.kinematic), KINEMATIC_RGBA,
                             z=z)
        draw_ground_polygons(meshcat, f"{path}/enlarged", list(ia.enlarged), ENLARGED_RGBA,
                             z=z + 0.001)
        draw_ground_polygons(meshcat, f"{path}/obstacles", list(ia.obstacles), OBSTACLE_RGBA,
                             z=z + 0.002)
    draw_ground_polygons(meshcat, f"{path}/safe_regions", list(sr.regions), REGION_RGBA,
                         z=z + 0.003)
    draw_foothold(meshcat, f"{path}/ideal_foothold", sr.x_id, sr.foot_yaw_rad, IDEAL_RGBA,
                  z=z + 0.004)


class PushRecoveryOverlay(LolaLeafSystem):
    """Inputs: ``safe_regions`` (SafeRegions), ``footstep_modification``. Draws the current
    step's polygons, the modified foothold, and the push arrow (``push``: a PushConfig or a
    list of them)."""

    def __init__(self, meshcat: Meshcat, push, period_s: float = 1.0 / 30.0,
                 body_poses_port_example=None, base_body_index: int = 0):
        super().__init__()
        self._meshcat = meshcat
        # one PushConfig or several (scenario push and pushes): the arrow shows their sum
        self._pushes = list(push) if isinstance(push, (list, tuple)) else [push]
        self._base = base_body_index
        self._regions_port = self.DeclareAbstractInputPort("safe_regions",
                                                           AbstractValue.Make(object()))
        self._mod_port = self.DeclareAbstractInputPort("footstep_modification",
                                                       AbstractValue.Make(object()))
        self._poses_port = self.DeclareAbstractInputPort(
            "body_poses", AbstractValue.Make([RigidTransform()]))
        self.DeclarePeriodicPublishEvent(period_s, 0.0, self._Publish)
        self._drawn: set[int] = set()
        self._shown: int | None = None
        meshcat.SetObject(f"{PREFIX}/push_arrow", Cylinder(0.015, 0.4), PUSH_RGBA)
        meshcat.SetProperty(f"{PREFIX}/push_arrow", "visible", False)

    def _Publish(self, context):
        t = context.get_time()
        mc = self._meshcat
        sr = self._regions_port.Eval(context)
        k = getattr(sr, "step_index", None)
        if k is not None and k != self._shown:
            path = f"{PREFIX}/steps/{k:03d}"
            if k not in self._drawn:
                draw_step_polygons(mc, path, sr)
                self._drawn.add(k)
            for j in self._drawn:
                mc.SetProperty(f"{PREFIX}/steps/{j:03d}", "visible", j == k, t)
            self._shown = k
        mod = self._mod_port.Eval(context)
        if isinstance(mod, FootstepModification) and sr is not None and \
                getattr(sr, "step_index", None) == mod.step_index:
            xy = sr.x_id + mod.delta_L_W
            p = f"{PREFIX}/modified_foothold"
            draw_foothold(mc, p, xy, sr.foot_yaw_rad, MODIFIED_RGBA, z=0.008)
        f = sum((p.force_W_N(t) for p in self._pushes), np.zeros(3))
        arrow = f"{PREFIX}/push_arrow"
        if np.linalg.norm(f) > 0:
            X_WB = self._poses_port.Eval(context)[self._base]
            d = f / np.linalg.norm(f)
            # The cylinder's axis is z: rotate it onto -d and place it behind the body.
            R = RotationMatrix.MakeFromOneVector(d, 2)
            p_tip = X_WB.translation() + np.array([0.0, 0.0, 0.1])
            mc.SetTransform(arrow, RigidTransform(R, p_tip - 0.32 * d), t)
            mc.SetProperty(arrow, "visible", True, t)
        else:
            mc.SetProperty(arrow, "visible", False, t)
        return EventStatus.Succeeded()
