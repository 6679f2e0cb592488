"""Robust walking as Drake systems (paper 5, 6.3): the state observer (1 kHz) and the
model-predictive trajectory adaptation within safe regions (about 100 Hz).

The algorithms live in ``lola.stabilization``; these systems feed them the IMU, the plan
and the safe regions, and hold their results. The EKF and the optimiser's warm start are
kept on the system objects (one simulation per diagram); everything the rest of the
diagram reads is in the context.
"""

from dataclasses import dataclass
import logging
import math
import time

import numpy as np
from pydrake.common.value import AbstractValue

from lola.planning.motion import FootstepModification, PlannedMotion, modification_from_port
from lola.stabilization.adaptation import AdaptationConfig
from lola.stabilization.constrained import MODES, FootstepAdapter
from lola.stabilization.observer import (
    InclinationObserver,
    ObserverConfig,
    inclinations_from_orientation,
)
from lola.planning.prediction_trajectories import FootOffsets
from lola.rotations import quaternion_to_matrix
from lola.systems.leaf_system import LolaLeafSystem
from lola.systems.timing import timed

_log = logging.getLogger(__name__)

FOOT_INDEX = {"right": 0, "left": 1}


def foot_offsets_T(modification: FootstepModification | None, trajectories, t_s: float,
                   plan: PlannedMotion | None = None) -> FootOffsets:
    """The feet's current modification state in the heading axes of T, relative to the
    plan the trajectories were built from: a modification of a step that this plan already
    contains as landed (or one not yet lifted off) is no offset."""
    if modification is None:
        return FootOffsets()
    if plan is not None:
        times = plan.step_times(modification.step_index)
        if times is None or t_s < times[1]:
            return FootOffsets()
    f = FOOT_INDEX[modification.foot]
    p, v, a = modification.evaluate(t_s)
    pos = np.zeros((2, 2))
    vel = np.zeros((2, 2))
    acc = np.zeros((2, 2))
    target = np.zeros((2, 2))
    t_end = np.full(2, -np.inf)
    pos[f] = trajectories.world_to_heading(p)
    vel[f] = trajectories.world_to_heading(v)
    acc[f] = trajectories.world_to_heading(a)
    target[f] = trajectories.world_to_heading(modification.delta_L_W)
    t_end[f] = modification.t1_s
    return FootOffsets(pos, vel, acc, target, t_end)


class StateObserverSystem(LolaLeafSystem):
    """The EKF state observer (paper 5.2) at the IMU rate.

    Inputs: ``imu_orientation_wxyz`` (4), ``imu_angular_velocity`` (3, IMU frame),
    ``ideal_motion`` (PlannedMotion), ``footstep_modification`` (optional).
    Output ``estimate`` (10): [z0_x (z, phi, zdot, phidot), z0_y (...), tau_d_x, tau_d_y]
    in the heading axes of T (m, rad, m/s, rad/s, N m).
    """

    def __init__(self, config: ObserverConfig, initial_plan: PlannedMotion,
                 R_BI: np.ndarray = np.eye(3)):
        super().__init__()
        self._config = config
        self._observer = InclinationObserver(config)
        self._R_BI = np.asarray(R_BI, dtype=float)
        self._imu_q = self.DeclareVectorInputPort("imu_orientation_wxyz", 4)
        self._imu_w = self.DeclareVectorInputPort("imu_angular_velocity", 3)
        self._plan_port = self.DeclareAbstractInputPort(
            "ideal_motion", AbstractValue.Make(initial_plan))
        self._mod_port = self.DeclareAbstractInputPort(
            "footstep_modification", AbstractValue.Make(object()))
        self._state = self.DeclareDiscreteState(10)
        self.DeclarePeriodicDiscreteUpdateEvent(config.dt_s, 0.0, self._Update)
        self.DeclareInitializationDiscreteUpdateEvent(self._Initialize)
        self.DeclareStateOutputPort("estimate", self._state)

    def _Initialize(self, context, discrete_state):
        self._observer.reset()
        discrete_state.set_value(self._state, np.zeros(10))

    @timed("state_observer")
    def _Update(self, context, discrete_state):
        t = context.get_time()
        plan: PlannedMotion = self._plan_port.Eval(context)
        tr = plan.prediction_trajectories()
        mod = modification_from_port(self._mod_port, context)
        R_WI = quaternion_to_matrix(self._imu_q.Eval(context))
        w_I = np.asarray(self._imu_w.Eval(context), dtype=float)
        if R_WI is None:
            phi = np.full(2, np.nan)
            phidot = np.full(2, np.nan)
        else:
            R_WB = R_WI @ self._R_BI.T
            phi, phidot = inclinations_from_orientation(R_WB, R_WI @ w_I, tr.yaw_W)
        if not (tr.t_s[0] <= t <= tr.t_s[-1]):
            return  # outside the plan's span (before the first sample)
        self._observer.step(t, phi, phidot, tr, foot_offsets_T(mod, tr, t, plan))
        discrete_state.set_value(self._state, self._observer.state_vector())


@dataclass
class TrajectoryAdaptationConfig:
    """mode: off, unconstrained, projected, penalty or exact (paper 6.3; exact is ours).
    rate_hz: adaptation rate (the paper: Adapt runs during each step, about 100 Hz).
    use_disturbance_estimate: feed the observer's disturbance torque into the prediction.
    compare_with: modes also run at every update on the same inputs, for comparison only
    (their results are recorded in ``comparisons``, never applied; their time is not in
    the timing)."""

    mode: str = "projected"
    rate_hz: float = 100.0
    use_disturbance_estimate: bool = False
    compare_with: tuple = ()
    #: A swing foot whose force sensor measures more than this normal force after
    #: ``touchdown_detect_after_share`` of its swing has touched the ground (early, when
    #: the robot leans into its step): its foothold is no longer modified, even if the
    #: impact bounces it off again.
    touchdown_force_N: float = 100.0
    touchdown_detect_after_share: float = 0.5

    def __post_init__(self) -> None:
        if not (self.touchdown_force_N > 0.0 and math.isfinite(self.touchdown_force_N)):
            raise ValueError("TrajectoryAdaptationConfig: touchdown_force_N must be positive, "
                             f"got {self.touchdown_force_N}")
        if not 0.0 <= self.touchdown_detect_after_share <= 1.0:
            raise ValueError("TrajectoryAdaptationConfig: touchdown_detect_after_share must "
                             f"be in [0, 1], got {self.touchdown_detect_after_share}")


class TrajectoryAdaptationSystem(LolaLeafSystem):
    """Model-predictive footstep adaptation within safe regions (paper 5.3, 6.3).

    Inputs: ``ideal_motion`` (PlannedMotion), ``estimate`` (10, from the observer),
    ``safe_regions`` (SafeRegions), and optionally ``right_wrench``, ``left_wrench`` (6,
    the foot force/torque sensors, [τ, f] in the sole frame): with them, a swing foot that
    touched the ground before its planned touch-down keeps its modification. Output
    ``footstep_modification``: the current FootstepModification (abstract).
    """

    def __init__(self, config: TrajectoryAdaptationConfig, adaptation: AdaptationConfig,
                 initial_plan: PlannedMotion, initial_regions):
        super().__init__()
        for m in (config.mode, *config.compare_with):
            if m not in MODES:
                raise ValueError(f"trajectory adaptation mode must be one of {MODES}, got "
                                 f"{m!r}")
        self._config = config
        self._adapter = FootstepAdapter(adaptation)
        self._shadows = {m: FootstepAdapter(adaptation) for m in config.compare_with
                         if m != config.mode}
        if config.mode != "off":
            self._adapter.warm_up((config.mode,))
            # A modification's quintic, evaluated at every call from the first on.
            FootstepModification.blend(0, "right", 0.0, 0.5, np.zeros(2), np.zeros(2),
                                       np.zeros(2), np.zeros(2)).evaluate(0.25)
        self._plan_port = self.DeclareAbstractInputPort(
            "ideal_motion", AbstractValue.Make(initial_plan))
        self._estimate_port = self.DeclareVectorInputPort("estimate", 10)
        self._regions_port = self.DeclareAbstractInputPort(
            "safe_regions", AbstractValue.Make(initial_regions))
        self._wrench_ports = {side: self.DeclareVectorInputPort(f"{side}_wrench", 6)
                              for side in FOOT_INDEX}
        #: (t, step_index, foot, f_z [N]) of each step whose swing foot touched down early.
        self.early_touchdowns: list = []
        self._mod_index = self.DeclareAbstractState(AbstractValue.Make(object()))
        self.DeclareStateOutputPort("footstep_modification", self._mod_index)
        # The global indices of the steps whose foot touched down early (frozenset).
        self._landed_index = self.DeclareAbstractState(AbstractValue.Make(frozenset()))
        self.DeclarePeriodicUnrestrictedUpdateEvent(1.0 / config.rate_hz, 0.0, self._Update)
        #: (t, step_index, delta_L_unconstrained_W (2,), delta_L_W (2,), result) per update.
        self.history: list = []
        #: CPU and wall time of each adapt() call (µs), for experiments/timing.py.
        self.cpu_times_us: list = []
        self.wall_times_us: list = []
        #: (t, step_index, mode, AdaptationResult of the applied mode, of ``mode``) per
        #: update and compared mode.
        self.comparisons: list = []

    @property
    def adaptation_config(self) -> AdaptationConfig:
        """The optimisation's settings (horizon, model, kinematic range, ...)."""
        return self._adapter.config

    def current_modification(self, context) -> FootstepModification | None:
        """The modification this system holds in ``context`` (None before the first)."""
        value = context.get_abstract_state(self._mod_index).get_value()
        return value if isinstance(value, FootstepModification) else None

    def _touched_down(self, context, state, plan: PlannedMotion, step: int, foot: int,
                      t_s: float) -> bool:
        """Whether the swing foot of ``step`` (``foot``: 0 right, 1 left) has measured
        ground contact in the late part of its swing, now or before (recorded in
        ``state``; False without wrench inputs)."""
        landed = state.get_abstract_state(self._landed_index).get_value()
        if step in landed:
            return True
        side = "right" if foot == 0 else "left"
        port = self._wrench_ports[side]
        times = plan.step_times(step)
        if times is None or not port.HasValue(context):
            return False
        _, t_lift, t_down = times
        if t_s < t_lift + self._config.touchdown_detect_after_share * (t_down - t_lift):
            return False
        f_z = float(port.Eval(context)[5])
        if not f_z > self._config.touchdown_force_N:  # (NaN: no contact detected)
            return False
        state.get_mutable_abstract_state(self._landed_index).set_value(landed | {step})
        self.early_touchdowns.append((t_s, step, side, f_z))
        _log.info("step %d (%s): touch-down at t=%.3f s, %.3f s early (f_z %.0f N); its "
                  "foothold is kept", step, side, t_s, t_down - t_s, f_z)
        return True

    @timed("trajectory_adaptation")
    def _Update(self, context, state):
        if self._config.mode == "off":
            return
        t = context.get_time()
        plan: PlannedMotion = self._plan_port.Eval(context)
        regions = self._regions_port.Eval(context)
        tr = plan.prediction_trajectories()
        if not (tr.t_s[0] <= t < tr.t_s[-1]):
            return
        est = np.asarray(self._estimate_port.Eval(context), dtype=float)
        current = state.get_abstract_state(self._mod_index).get_value()
        current = current if isinstance(current, FootstepModification) else None
        choice = tr.step_choice(t, self._adapter.config.min_time_to_touchdown_s)
        if choice is None:
            return
        step = plan.global_step_at_touchdown(choice.t_touchdown_s)
        if step is None:
            return
        if current is not None and current.step_index != step and t < current.t1_s:
            return  # the previous modification is still landing
        if self._touched_down(context, state, plan, step, choice.foot, t):
            return  # the foot has been on the ground: its foothold is where it is
        region_list = None
        x_id = None
        if regions is not None and getattr(regions, "step_index", None) == step:
            region_list = regions.packed
            x_id = regions.x_id
        elif self._config.mode in ("projected", "penalty", "exact"):
            return  # wait for this step's safe regions (computed at its start)
        tau = est[8:10] if self._config.use_disturbance_estimate else (0.0, 0.0)
        offsets = foot_offsets_T(current if current is not None and current.step_index == step
                                 else None, tr, t, plan)
        cpu0 = time.thread_time()
        try:
            result = self._adapter.adapt(self._config.mode, est[0:4], est[4:8], tr, x_id,
                                         region_list, t, offsets=offsets,
                                         disturbance_torque_Nm=tau, evaluate_cost=False)
        except ValueError as err:
            _log.warning("adaptation at t=%.3f s failed (%s); keeping the modification", t, err)
            return
        self.cpu_times_us.append((time.thread_time() - cpu0) * 1e6)
        self.wall_times_us.append(result.compute_time_s * 1e6)
        for m, shadow in self._shadows.items():
            try:
                other = shadow.adapt(m, est[0:4], est[4:8], tr, x_id, region_list, t,
                                     offsets=offsets, disturbance_torque_Nm=tau)
            except ValueError as err:
                _log.warning("comparison adaptation (%s) at t=%.3f s failed (%s)", m, t, err)
                continue
            self.comparisons.append((t, step, m, result, other))
        if result.foot < 0:
            return
        dL_W = tr.heading_to_world(result.delta_L_m)
        dLu_W = tr.heading_to_world(result.delta_L_unconstrained_m)
        times = plan.step_times(step)
        t0 = max(t, times[1]) if times is not None else t
        if current is not None and current.step_index == step:
            d0, v0, a0 = current.evaluate(t0)
        else:
            d0 = v0 = a0 = np.zeros(2)
        foot = "right" if result.foot == 0 else "left"
        mod = FootstepModification.blend(step, foot, t0, result.t_touchdown_s, d0, v0, a0,
                                         dL_W, dLu_W, self._config.mode)
        state.get_mutable_abstract_state(self._mod_index).set_value(mod)
        self.history.append((t, step, dLu_W, dL_W, result))
