"""The vision system (paper 4.2): the head camera's depth frames to the environment model
E, at the camera's rate, from the robot's own estimate of where the camera is.

``VisionSystem`` takes each new frame of the station's ``depth_image_m``; the camera's pose
from the IMU, the encoders and the stance sole's position the walking controller plans
with (:class:`lola.perception.camera_pose.CameraPoseEstimator`; the stance foot: the
plan's, in double support the one the foot sensors load more), plus the scenario's
optional odometry drift; the frame's clusters
(:func:`lola.perception.detection.detect_obstacles`) into the tracks
(:class:`lola.perception.tracking.ObstacleTracker`), with the stance foot and the next
foothold as the no-update zone. Output ``environment``: E of the tracks.

Bad input is logged and E kept as it was: no new frame since the last (a dropped frame),
a frame with too few returns (NaN, empty, the sky), sensor values the pose estimate
rejects (NaN), a pipeline error.
"""

import copy
from dataclasses import dataclass, field
import logging
import math
import time

import numpy as np
from pydrake.common.value import AbstractValue

from lola.perception.camera import DepthCameraConfig, check_depth_camera_config, check_in_range
from lola.perception.camera_pose import CameraPoseEstimator
from lola.perception.detection import DetectionConfig, detect_obstacles
from lola.perception.tracking import CameraView, ObstacleTracker, TrackerConfig
from lola.planning.motion import PlannedMotion
from lola.systems.leaf_system import LolaLeafSystem
from lola.systems.records import EMPTY_LOG
from lola.systems.timing import TIMING

_log = logging.getLogger(__name__)

#: The sources of the controller's environment model.
SOURCES = ("known", "vision")


@dataclass
class PerceptionConfig:
    """source: ``known`` (the scenario's obstacles, given) or ``vision`` (seen by the head
    camera). camera: the depth camera. odometry_drift_m_per_s: [vx, vy] added to the
    camera pose's estimate over time (paper 4.2's drift). processing_offset_s: the
    vision system runs this long after each capture. min_valid_share: a frame with a
    smaller share of pixels with a return in range is not used. obstacle_margin_m,
    obstacle_margin_per_m: the detected obstacles' SSV radius beyond the seen points'
    box, at least the first and the second times the obstacle's depth in the image.
    pixel_stride: every this-th row and column of the image is used. head_look_ahead_s: the
    head pans toward where the feet will be this long from now (the camera looks along the
    path; 0: straight ahead)."""

    source: str = "known"
    camera: DepthCameraConfig = field(default_factory=DepthCameraConfig)
    odometry_drift_m_per_s: list[float] = field(default_factory=lambda: [0.0, 0.0])
    processing_offset_s: float = 0.002
    min_valid_share: float = 0.02
    obstacle_margin_m: float = 0.01
    obstacle_margin_per_m: float = 0.005
    head_look_ahead_s: float = 1.6
    pixel_stride: int = 2


def check_perception_config(c: PerceptionConfig) -> None:
    """Raise ValueError, naming the field, for settings the vision system cannot use."""
    if c.source not in SOURCES:
        raise ValueError(f"source must be one of {SOURCES}, got {c.source!r}")
    try:
        check_depth_camera_config(c.camera)
    except ValueError as err:
        raise ValueError(f"camera.{err}") from err
    if len(c.odometry_drift_m_per_s) != 2 or not all(
            math.isfinite(v) for v in c.odometry_drift_m_per_s):
        raise ValueError(f"odometry_drift_m_per_s must be [vx, vy], got "
                         f"{c.odometry_drift_m_per_s!r}")
    check_in_range("processing_offset_s", c.processing_offset_s, 0.0,
                   1.0 / c.camera.rate_hz, hi_open=True)
    check_in_range("min_valid_share", c.min_valid_share, 0.0, 1.0, hi_open=True)
    check_in_range("obstacle_margin_m", c.obstacle_margin_m, 0.0, 0.2, lo_open=True)
    check_in_range("obstacle_margin_per_m", c.obstacle_margin_per_m, 0.0, 0.05)
    check_in_range("head_look_ahead_s", c.head_look_ahead_s, 0.0, 10.0)
    if not (isinstance(c.pixel_stride, int) and 1 <= c.pixel_stride <= 8):
        raise ValueError(f"pixel_stride must be an int in [1, 8], got {c.pixel_stride!r}")


@dataclass(frozen=True)
class VisionFrame:
    """What one frame gave: its capture time [s], the camera pose X_WC (4, 4) estimated,
    the pipeline's time [ms], the obstacles and surfaces detected in it, E's tracks after
    it and the reason it was not used ('' when it was)."""

    t_s: float
    X_WC: np.ndarray | None
    pipeline_ms: float
    detected: int
    tracks: int
    skipped: str = ""


class VisionSystem(LolaLeafSystem):
    """Depth frames to E (module docstring). Inputs ``depth_image_m``, ``image_time_s``,
    ``joint_position_rad``, ``imu_orientation_wxyz``, ``right_wrench``, ``left_wrench``,
    ``ideal_motion``. Outputs ``environment`` and ``frames`` (a RecordLog of
    VisionFrame)."""

    def __init__(self, config: PerceptionConfig, initial_plan: PlannedMotion,
                 detection: DetectionConfig | None = None,
                 tracker: TrackerConfig | None = None):
        super().__init__()
        check_perception_config(config)
        self._config = config
        self._intrinsics = config.camera.intrinsics()
        self._detection = DetectionConfig(
            range_m=tuple(config.camera.range_m), margin_m=config.obstacle_margin_m,
            margin_per_m=config.obstacle_margin_per_m,
            pixel_stride=config.pixel_stride) if detection is None else detection
        self._pose = CameraPoseEstimator(config.camera.mount_pitch_deg)
        blank = np.full((self._intrinsics.height, self._intrinsics.width), np.inf,
                        dtype=np.float32)
        self._depth = self.DeclareAbstractInputPort("depth_image_m", AbstractValue.Make(blank))
        self._image_time = self.DeclareVectorInputPort("image_time_s", 1)
        self._q = self.DeclareVectorInputPort("joint_position_rad", 24)
        self._imu = self.DeclareVectorInputPort("imu_orientation_wxyz", 4)
        self._wrench = {s: self.DeclareVectorInputPort(f"{s}_wrench", 6)
                        for s in ("right", "left")}
        self._plan = self.DeclareAbstractInputPort("ideal_motion",
                                                   AbstractValue.Make(initial_plan))
        tracker0 = ObstacleTracker(tracker, self._detection)
        # the pipeline's numba kernels loaded before the first frame, not within it
        detect_obstacles(np.full((self._intrinsics.height, self._intrinsics.width), 2.0,
                                 dtype=np.float32), self._intrinsics, np.eye(4),
                         self._detection, build_obstacles=False)
        self._tracker = self.DeclareAbstractState(AbstractValue.Make(tracker0))
        self._env = self.DeclareAbstractState(AbstractValue.Make(tracker0.environment()))
        self._frames = self.DeclareAbstractState(AbstractValue.Make(EMPTY_LOG))
        self._last_image = self.DeclareDiscreteState(np.array([-1.0]))
        self.DeclareStateOutputPort("environment", self._env)
        self.DeclareStateOutputPort("frames", self._frames)
        self.DeclarePeriodicUnrestrictedUpdateEvent(
            1.0 / config.camera.rate_hz, config.processing_offset_s, self._Update)

    @property
    def config(self) -> PerceptionConfig:
        return self._config

    @property
    def intrinsics(self):
        return self._intrinsics

    @property
    def detection_config(self) -> DetectionConfig:
        return self._detection

    def tracker(self, context) -> ObstacleTracker:
        return context.get_abstract_state(self._tracker).get_value()

    def frames(self, context) -> list[VisionFrame]:
        return list(context.get_abstract_state(self._frames).get_value())

    def camera_pose(self, context) -> np.ndarray:
        """X_WC (4, 4) estimated from the inputs in ``context`` (ValueError for bad
        ones)."""
        t = context.get_time()
        plan = self._plan.Eval(context)
        sample = plan.sample(t)
        if sample.support in ("right", "left"):
            stance = sample.support
        else:
            fz = {s: float(self._wrench[s].Eval(context)[5]) for s in ("right", "left")}
            stance = "right" if not fz["left"] > fz["right"] else "left"
        p_WS = np.array(sample.feet[stance].p_WS, dtype=float)
        drift = np.asarray(self._config.odometry_drift_m_per_s, dtype=float)
        p_WS[:2] += drift * t
        return self._pose.X_WC(self._q.Eval(context), self._imu.Eval(context), stance, p_WS)

    def _keep_xy(self, context) -> np.ndarray:
        """The no-update zone's centres: the feet now and the next foothold (xy, W)."""
        plan = self._plan.Eval(context)
        t = context.get_time()
        sample = plan.sample(t)
        pts = [np.asarray(sample.feet[s].p_WS, dtype=float)[:2] for s in ("right", "left")]
        steps = plan.motion.params.steps
        k = sample.step_index
        if 0 <= k < len(steps):
            pts.append(np.array(steps[k].xy, dtype=float))
        return np.array(pts)

    def _skip(self, state, t_s: float, why: str, X_WC=None) -> None:
        _log.warning("vision at t=%.3f s: %s; E kept", t_s, why)
        self._record(state, VisionFrame(t_s, X_WC, 0.0, 0, len(
            state.get_abstract_state(self._tracker).get_value().tracks), why))

    def _record(self, state, frame: VisionFrame) -> None:
        log = state.get_mutable_abstract_state(self._frames)
        log.set_value(log.get_value().append(frame))

    def _Update(self, context, state):
        t = context.get_time()
        t_image = float(self._image_time.Eval(context)[0])
        if t_image < 0.0:
            return  # the camera has not captured yet
        last = float(context.get_discrete_state(self._last_image).get_value()[0])
        if t_image <= last:
            self._skip(state, t, f"no new frame since {last:.3f} s (dropped)")
            return
        state.get_mutable_discrete_state(self._last_image).set_value([t_image])
        depth = np.asarray(self._depth.Eval(context))
        near, far = self._detection.range_m
        with np.errstate(invalid="ignore"):
            valid = np.isfinite(depth) & (depth >= near) & (depth <= far)
        if depth.size == 0 or valid.mean() < self._config.min_valid_share:
            self._skip(state, t, f"{100.0 * (valid.mean() if depth.size else 0.0):.1f} % of "
                       "the pixels with a return in range")
            return
        try:
            X_WC = self.camera_pose(context)
        except ValueError as err:
            self._skip(state, t, f"no camera pose ({err})")
            return
        t0 = time.perf_counter()
        # a copy (cheap: the tracks are immutable), taken into the state only on success
        tracker = copy.deepcopy(context.get_abstract_state(self._tracker).get_value())
        try:
            detection = detect_obstacles(depth, self._intrinsics, X_WC, self._detection,
                                         build_obstacles=False,
                                         robot_capsules_W=self._pose.robot_capsules_W(X_WC))
            tracker.update(detection, CameraView(depth, self._intrinsics, X_WC,
                                                 self._detection.range_m),
                           self._keep_xy(context))
        except ValueError as err:
            self._skip(state, t, f"pipeline error ({err})", X_WC)
            return
        state.get_mutable_abstract_state(self._tracker).set_value(tracker)
        env = tracker.environment()
        ms = (time.perf_counter() - t0) * 1e3
        TIMING.record("vision", ms * 1e3)
        if env.version != context.get_abstract_state(self._env).get_value().version:
            state.get_mutable_abstract_state(self._env).set_value(env)
        self._record(state, VisionFrame(t_image, X_WC, ms, len(detection.boxes),
                                        len(tracker.tracks)))
