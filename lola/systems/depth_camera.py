"""The head's depth camera as a station sensor (paper 4.2): Drake's RenderEngineVtk
(headless) renders the scene's perception geometry from the camera on LOLA's head at the
camera's rate; the frame, with the optional noise and dropouts of
:func:`lola.perception.camera.add_depth_noise`, is held until the next.

Output ``depth_image_m``: the last frame (height, width) float32 [m] along the optical
axis (0, inf or NaN: no return); ``image_time_s``: its capture time (-1 before the
first). The rendering time of each frame is recorded in :data:`lola.systems.timing.TIMING`
as ``render``.
"""

from __future__ import annotations

import time

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import (
    ClippingRange, DepthRange, DepthRenderCamera, MakeRenderEngineVtk, QueryObject,
    RenderCameraCore, RenderEngineVtkParams)
from pydrake.math import RigidTransform
from pydrake.systems.sensors import CameraInfo

from lola.perception.camera import HEAD_BODY, DepthCameraConfig, X_HC_camera, add_depth_noise
from lola.systems.leaf_system import LolaLeafSystem
from lola.systems.timing import TIMING

#: The renderer's name in the station's SceneGraph.
RENDERER = "lola_vtk"


def add_renderer(scene_graph) -> None:
    """Add the VTK renderer the head camera uses (before any context exists)."""
    if not scene_graph.HasRenderer(RENDERER):
        scene_graph.AddRenderer(RENDERER, MakeRenderEngineVtk(RenderEngineVtkParams()))


class HeadDepthCamera(LolaLeafSystem):
    """Renders the depth image of the camera on the plant's ``head`` body (module
    docstring). Input ``query_object`` (the SceneGraph's)."""

    def __init__(self, plant, config: DepthCameraConfig):
        super().__init__()
        self._config = config
        intr = config.intrinsics()
        near, far = (float(r) for r in config.range_m)
        self._camera = DepthRenderCamera(
            RenderCameraCore(RENDERER, CameraInfo(intr.width, intr.height,
                                                  np.radians(config.fov_y_deg)),
                             ClippingRange(0.5 * near, 1.5 * far), RigidTransform()),
            DepthRange(near, far))
        self._head_frame_id = plant.GetBodyFrameIdOrThrow(plant.GetBodyByName(HEAD_BODY).index())
        self._X_HC = RigidTransform(X_HC_camera(config.mount_pitch_deg))
        self._rng = np.random.default_rng(config.noise_seed)
        self._query = self.DeclareAbstractInputPort("query_object",
                                                    AbstractValue.Make(QueryObject()))
        blank = np.full((intr.height, intr.width), np.inf, dtype=np.float32)
        self._image = self.DeclareAbstractState(AbstractValue.Make(blank))
        self._time = self.DeclareDiscreteState(np.array([-1.0]))
        self.DeclareStateOutputPort("depth_image_m", self._image)
        self.DeclareStateOutputPort("image_time_s", self._time)
        self.DeclarePeriodicUnrestrictedUpdateEvent(1.0 / config.rate_hz, 0.0, self._Capture)

    @property
    def config(self) -> DepthCameraConfig:
        return self._config

    def render(self, context) -> np.ndarray:
        """The depth image [m] of the scene in ``context``, noise included."""
        query = self._query.Eval(context)
        t0 = time.perf_counter()
        image = query.RenderDepthImage(self._camera, self._head_frame_id, self._X_HC)
        depth = np.array(image.data, dtype=np.float32).reshape(image.height(), image.width())
        TIMING.record("render", (time.perf_counter() - t0) * 1e6)
        c = self._config
        if c.depth_noise_std_m > 0.0 or c.dropout_fraction > 0.0:
            depth = add_depth_noise(depth, c.depth_noise_std_m, c.dropout_fraction, self._rng)
        return depth

    def _Capture(self, context, state):
        state.get_mutable_abstract_state(self._image).set_value(self.render(context))
        state.get_mutable_discrete_state(self._time).set_value([context.get_time()])
