"""The head's RGB-D camera as a station sensor (paper 4.2): Drake's ``RgbdSensor`` on the
plant's ``head`` body (after ``head_pan`` and ``head_tilt``), rendered by RenderEngineVtk
(headless), sampled at the camera's rate by :class:`DepthFrameSampler`, which adds the
optional noise and dropouts of :func:`lola.perception.camera.add_depth_noise` and holds
the frame until the next.

:class:`HeadDepthCamera` is the Diagram of the two. Input ``query_object`` (the
SceneGraph's). Outputs ``depth_image_m``: the last frame (height, width) float32 [m] along
the optical axis (0, inf or NaN: no return); ``image_time_s``: its capture time (-1 before
the first); ``color_image``: the sensor's RGBA image of the present instant, rendered only
when asked for (the vision system uses depth). The rendering time of each frame is
recorded in :data:`lola.systems.timing.TIMING` as ``render``.
"""

from __future__ import annotations

import time

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import (
    ClippingRange, ColorRenderCamera, DepthRange, DepthRenderCamera, MakeRenderEngineVtk,
    RenderCameraCore, RenderEngineVtkParams)
from pydrake.math import RigidTransform
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.sensors import CameraInfo, ImageDepth32F, RgbdSensor

from lola.perception.camera import HEAD_BODY, DepthCameraConfig, X_HC_camera, add_depth_noise
from lola.systems.leaf_system import LolaLeafSystem
from lola.systems.timing import TIMING

#: The renderer's name in the station's SceneGraph.
RENDERER = "lola_vtk"


def add_renderer(scene_graph) -> None:
    """Add the VTK renderer the head camera uses (before any context exists)."""
    if not scene_graph.HasRenderer(RENDERER):
        scene_graph.AddRenderer(RENDERER, MakeRenderEngineVtk(RenderEngineVtkParams()))


def head_rgbd_sensor(plant, config: DepthCameraConfig) -> RgbdSensor:
    """Drake's RgbdSensor on the plant's head body, at the mount of ``config``, with its
    intrinsics and depth range (the color camera shares them)."""
    intr = config.intrinsics()
    near, far = (float(r) for r in config.range_m)
    core = RenderCameraCore(RENDERER, CameraInfo(intr.width, intr.height,
                                                 np.radians(config.fov_y_deg)),
                            ClippingRange(0.5 * near, 1.5 * far), RigidTransform())
    head_id = plant.GetBodyFrameIdOrThrow(plant.GetBodyByName(HEAD_BODY).index())
    return RgbdSensor(head_id, RigidTransform(X_HC_camera(config.mount_pitch_deg)),
                      ColorRenderCamera(core, False), DepthRenderCamera(core,
                                                                        DepthRange(near, far)))


class DepthFrameSampler(LolaLeafSystem):
    """Samples the sensor's depth image (input ``depth_image_32f``) at ``config.rate_hz``,
    adds the configured noise and dropouts and holds it (outputs ``depth_image_m``,
    ``image_time_s``)."""

    def __init__(self, config: DepthCameraConfig):
        super().__init__()
        self._config = config
        intr = config.intrinsics()
        self._rng = np.random.default_rng(config.noise_seed)
        self._depth_in = self.DeclareAbstractInputPort(
            "depth_image_32f", AbstractValue.Make(ImageDepth32F(intr.width, intr.height)))
        blank = np.full((intr.height, intr.width), np.inf, dtype=np.float32)
        self._image = self.DeclareAbstractState(AbstractValue.Make(blank))
        self._time = self.DeclareDiscreteState(np.array([-1.0]))
        self.DeclareStateOutputPort("depth_image_m", self._image)
        self.DeclareStateOutputPort("image_time_s", self._time)
        self.DeclarePeriodicUnrestrictedUpdateEvent(1.0 / config.rate_hz, 0.0, self._Capture)

    def render(self, context) -> np.ndarray:
        """The sensor's depth image [m] at ``context``, noise included."""
        t0 = time.perf_counter()
        image = self._depth_in.Eval(context)
        depth = np.array(image.data, dtype=np.float32).reshape(image.height(), image.width())
        TIMING.record("render", (time.perf_counter() - t0) * 1e6)
        c = self._config
        if c.depth_noise_std_m > 0.0 or c.dropout_fraction > 0.0:
            depth = add_depth_noise(depth, c.depth_noise_std_m, c.dropout_fraction, self._rng)
        return depth

    def _Capture(self, context, state):
        state.get_mutable_abstract_state(self._image).set_value(self.render(context))
        state.get_mutable_discrete_state(self._time).set_value([context.get_time()])


class HeadDepthCamera(Diagram):
    """The head's RgbdSensor and its sampler (module docstring)."""

    def __init__(self, plant, config: DepthCameraConfig):
        super().__init__()
        self._config = config
        builder = DiagramBuilder()
        self._sensor = builder.AddNamedSystem("rgbd_sensor", head_rgbd_sensor(plant, config))
        self._sampler = builder.AddNamedSystem("sampler", DepthFrameSampler(config))
        builder.Connect(self._sensor.depth_image_32F_output_port(),
                        self._sampler.GetInputPort("depth_image_32f"))
        builder.ExportInput(self._sensor.query_object_input_port(), "query_object")
        builder.ExportOutput(self._sampler.GetOutputPort("depth_image_m"), "depth_image_m")
        builder.ExportOutput(self._sampler.GetOutputPort("image_time_s"), "image_time_s")
        builder.ExportOutput(self._sensor.color_image_output_port(), "color_image")
        builder.BuildInto(self)

    @property
    def config(self) -> DepthCameraConfig:
        return self._config

    @property
    def sensor(self) -> RgbdSensor:
        return self._sensor

    def render(self, context) -> np.ndarray:
        """The depth image [m] of the scene in this diagram's ``context``, noise included."""
        return self._sampler.render(self.GetSubsystemContext(self._sampler, context))
