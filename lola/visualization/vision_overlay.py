"""Meshcat overlay of the vision system's environment model E (``perception: {source:
vision}``): each obstacle's SSV cores as a translucent green mesh (their radius not
drawn), each steppable surface as a blue polygon, redrawn when E's version changes."""

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import Meshcat, Rgba

from lola.systems.leaf_system import LolaLeafSystem

PREFIX = "/vision_model"
OBSTACLE_RGBA = Rgba(0.2, 0.8, 0.3, 0.35)
SURFACE_RGBA = Rgba(0.3, 0.5, 0.95, 0.6)


def draw_environment(meshcat: Meshcat, env, prefix: str = PREFIX) -> None:
    """E's obstacles (their triangle, line and point SSV cores) and surfaces at ``prefix``."""
    meshcat.Delete(prefix)
    for o in env.obstacles:
        tris = [s.points_m for s in o.ssvs if s.kind == "triangle"]
        if not tris:
            continue
        vertices = np.vstack(tris).T
        faces = np.arange(vertices.shape[1]).reshape(-1, 3).T
        meshcat.SetTriangleMesh(f"{prefix}/obstacles/{o.id}", vertices, faces, OBSTACLE_RGBA)
    for s in env.surfaces:
        c = np.asarray(s.corners_m, dtype=float) + [0.0, 0.0, 0.002]
        faces = np.array([[0, k, k + 1] for k in range(1, len(c) - 1)]).T
        meshcat.SetTriangleMesh(f"{prefix}/surfaces/{s.id}", c.T, faces, SURFACE_RGBA)


class VisionOverlay(LolaLeafSystem):
    """Input ``environment`` (the vision system's E); draws it at ``period_s`` when its
    version changed."""

    def __init__(self, meshcat: Meshcat, period_s: float = 0.1):
        super().__init__()
        self._meshcat = meshcat
        self._port = self.DeclareAbstractInputPort("environment", AbstractValue.Make(object()))
        self._drawn = -1
        self.DeclarePeriodicPublishEvent(period_s, 0.0, self._Publish)

    def _Publish(self, context):
        env = self._port.Eval(context)
        if env.version != self._drawn:
            draw_environment(self._meshcat, env)
            self._drawn = env.version
