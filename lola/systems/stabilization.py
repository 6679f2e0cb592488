"""Robust walking as Drake systems (paper 5, 6.3): the state observer (1 kHz) and the
model-predictive trajectory adaptation within safe regions (about 100 Hz).

The algorithms live in ``lola.stabilization``; these systems feed them the IMU, the plan
and the safe regions, and hold their results. The EKF and the optimiser's warm start are
kept on the system objects (one simulation per diagram); everything the rest of the
diagram reads is in the context.
"""

from dataclasses import dataclass, field, replace
import logging
import math
import time

import numpy as np
from pydrake.common.value import AbstractValue

from lola.control.contact_force_control import ContactForceControlConfig
from lola.planning.motion import FootstepModification, PlannedMotion, modification_from_port
from lola.stabilization.adaptation import AdaptationConfig
from lola.stabilization.constrained import MODES, FootstepAdapter
from lola.stabilization.observer import (
    InclinationObserver,
    ObserverConfig,
    inclinations_from_orientation,
)
from lola.stabilization.foot_offsets import foot_offsets_T
from lola.planning.prediction_trajectories import FOOT_INDEX
from lola.stabilization.prediction.config import PredictionModelConfig
from lola.robot.parameters import FOOT_LENGTH_M, FOOT_WIDTH_M, SEGMENT_MASSES_KG
from lola.rotations import quaternion_to_matrix
from lola.systems.leaf_system import LolaLeafSystem
from lola.systems.records import EMPTY_LOG, RecordLog
from lola.systems.timing import timed

_log = logging.getLogger(__name__)

@dataclass
class StateObserverConfig:
    """The state observer (paper 5.2): ``Scenario.robust.observer``. rate_hz: the filter
    rate (the IMU's); the EKF's measurement noise model. The filter's other settings keep
    :class:`lola.stabilization.observer.ObserverConfig`'s defaults."""

    rate_hz: float = 1000.0
    inclination_noise_std_rad: float = 2e-3
    rate_noise_std_rad_per_s: float = 1e-2

    def observer_config(self, model: PredictionModelConfig) -> ObserverConfig:
        """The EKF's settings (the algorithm's config) for prediction ``model``; its
        ValueError names the field."""
        if not (self.rate_hz > 0.0 and math.isfinite(self.rate_hz)):
            raise ValueError(f"rate_hz must be positive, got {self.rate_hz}")
        return ObserverConfig(dt_s=1.0 / self.rate_hz, model=model,
                              inclination_noise_std_rad=self.inclination_noise_std_rad,
                              rate_noise_std_rad_per_s=self.rate_noise_std_rad_per_s)


def check_state_observer_config(config: StateObserverConfig) -> None:
    """Raise ValueError, naming the field, for settings the EKF cannot run with."""
    config.observer_config(PredictionModelConfig())


class StateObserverSystem(LolaLeafSystem):
    """The EKF state observer (paper 5.2) at the IMU rate.

    Inputs: ``imu_orientation_wxyz`` (4), ``imu_angular_velocity`` (3, IMU frame),
    ``ideal_motion`` (PlannedMotion), ``footstep_modification`` (optional).
    Output ``estimate`` (10): [z0_x (z, phi, zdot, phidot), z0_y (...), tau_d_x, tau_d_y]
    in the heading axes of T (m, rad, m/s, rad/s, N m).
    """

    def __init__(self, settings: StateObserverConfig, model: PredictionModelConfig,
                 initial_plan: PlannedMotion, R_BI: np.ndarray = np.eye(3)):
        super().__init__()
        config = settings.observer_config(model)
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
    """The trajectory adaptation (paper 5.3, 6.3): ``Scenario.robust.adaptation``.

    mode: off, unconstrained, projected, penalty or exact (exact is ours). rate_hz: the
    adaptation rate (the paper: Adapt runs during each step, about 100 Hz). horizon_s: the
    prediction horizon. step_weight_per_m2: s_p of cost (4). penalty_weight_per_m2: beta
    of the penalty (15). The optimisation's settings the scenario does not set keep
    :class:`lola.stabilization.adaptation.AdaptationConfig`'s defaults.
    """

    mode: str = "projected"
    rate_hz: float = 100.0
    #: Range of the modification along x and y (m), on top of the reachable area of the
    #: stance foot (which bounds it per step); y = [0, 0] adapts x only.
    delta_L_x_limits_m: list[float] = field(default_factory=lambda: [-0.25, 0.25])
    delta_L_y_limits_m: list[float] = field(default_factory=lambda: [-0.15, 0.15])
    #: Components of the optimum ΔL (x, y) smaller than this are not applied (m; planar
    #: modes, see AdaptationConfig.dead_band_m).
    delta_L_dead_band_m: list[float] = field(default_factory=lambda: [0.0, 0.0])
    horizon_s: float = 1.0
    #: Diagonals of Q (running, per s) and S_z (terminal) of cost (4) on [z, phi, zdot,
    #: phidot], the same for x and y.
    q_weights: list[float] = field(default_factory=lambda: [10.0, 1.0, 0.0, 0.05])
    terminal_weights: list[float] = field(default_factory=lambda: [0.0, 2.0, 0.0, 0.2])
    step_weight_per_m2: float = 0.02
    penalty_weight_per_m2: float = 100.0
    #: With a warm start, the coarse scan of J is run again when the optimum's cost rose
    #: above this ratio of the previous call's (0: whenever the cost is above the scan
    #: threshold of AdaptationConfig).
    rescan_cost_ratio: float = 2.0
    #: The real-time budget: cost evaluations (model runs with their sensitivities) per
    #: adaptation and direction, the scan's included; Newton goes on in the next call.
    max_evaluations_per_call: int = 10
    #: A step that lands sooner than this is not modified any more (the next one is): the
    #: foot cannot follow a late jump of the target.
    min_time_to_touchdown_s: float = 0.05
    #: A new modification of the step already being modified whose blend from the current
    #: one would accelerate the swing foot's offset beyond this is not taken (the current
    #: one stays): late in a swing the foot cannot follow a jump of the optimum (one of
    #: 0.32 m 0.07 s before touch-down, from an optimum that moved to its bound, slammed a
    #: foot onto a platform with 2.7 kN).
    max_offset_acceleration_m_per_s2: float = 30.0
    #: Modes also run at every update on the same inputs, for the report's comparison
    #: only (e.g. [projected] in a penalty run): recorded in ``comparisons``, never
    #: applied, their time not in the timing.
    compare_with: list[str] = field(default_factory=list)
    #: Early touch-down: a swing foot whose force sensor measures more than this normal
    #: force after this share of its swing has landed (early, when the robot leans into
    #: its step): its foothold is no longer modified, even if the impact bounces it off.
    touchdown_force_N: float = 100.0
    touchdown_detect_after_share: float = 0.5
    #: The prediction model's stabilizing torque T_s saturates at this share of what the
    #: feet can produce (the weight at the sole's edge; :func:`prediction_model_config`).
    #: 1.0 measured best: the pitch predicted over the 1 s horizon from 5.2 s of the
    #: default push run is within 0.041 rad RMS of the simulated robot's (0.099 rad with
    #: 0.8; experiments/prediction_check.py).
    stabilizer_torque_share: float = 1.0
    #: Feed the observer's disturbance torque estimate into the prediction.
    use_disturbance_estimate: bool = False

    def adaptation_config(self, model: PredictionModelConfig) -> AdaptationConfig:
        """The optimisation's settings (the algorithm's config) for prediction ``model``."""
        w = (self.step_weight_per_m2, self.step_weight_per_m2)
        return AdaptationConfig(
            horizon_s=self.horizon_s, model=model, step_weights_per_m2=w,
            q_weights=(tuple(self.q_weights), tuple(self.q_weights)),
            terminal_weights=(tuple(self.terminal_weights), tuple(self.terminal_weights)),
            penalty_weight_per_m2=self.penalty_weight_per_m2,
            rescan_cost_ratio=self.rescan_cost_ratio,
            max_evaluations=self.max_evaluations_per_call,
            min_time_to_touchdown_s=self.min_time_to_touchdown_s,
            delta_L_limits_m=(tuple(self.delta_L_x_limits_m), tuple(self.delta_L_y_limits_m)),
            dead_band_m=tuple(self.delta_L_dead_band_m))


def check_trajectory_adaptation_config(config: TrajectoryAdaptationConfig) -> None:
    """Raise ValueError, naming the field, for settings the adaptation cannot run with
    (the optimisation's own checks: :class:`AdaptationConfig`)."""
    for m in (config.mode, *config.compare_with):
        if m not in MODES:
            raise ValueError(f"mode and compare_with must be among {MODES}, got {m!r}")
    if not (config.rate_hz > 0.0 and math.isfinite(config.rate_hz)):
        raise ValueError(f"rate_hz must be positive, got {config.rate_hz}")
    if not (config.touchdown_force_N > 0.0 and math.isfinite(config.touchdown_force_N)):
        raise ValueError(f"touchdown_force_N must be positive, got {config.touchdown_force_N}")
    if not config.max_offset_acceleration_m_per_s2 > 0.0:
        raise ValueError("max_offset_acceleration_m_per_s2 must be positive, got "
                         f"{config.max_offset_acceleration_m_per_s2}")
    if not 0.0 <= config.touchdown_detect_after_share <= 1.0:
        raise ValueError("touchdown_detect_after_share must be in [0, 1], got "
                         f"{config.touchdown_detect_after_share}")
    if not (config.stabilizer_torque_share > 0.0
            and math.isfinite(config.stabilizer_torque_share)):
        raise ValueError("stabilizer_torque_share must be positive, got "
                         f"{config.stabilizer_torque_share}")
    config.adaptation_config(PredictionModelConfig())  # AdaptationConfig's own checks


def prediction_model_config(cfc: ContactForceControlConfig,
                            stabilizer_torque_share: float) -> PredictionModelConfig:
    """The prediction model of the robot under local control ``cfc``: its stabilizing
    torque T_s is the contact force control's PD (zero when it is off), saturated at
    ``stabilizer_torque_share`` of what the feet can produce (the weight at the sole's
    edge: the CoP can move half a foot length forward and half a foot width sideways, and
    no more than the controller's moment limit); its landing compensation is the
    controller's (roll, pitch weights act on (φ_y, φ_x))."""
    kp = cfc.inclination_kp_Nm_per_rad if cfc.enabled else 0.0
    kd = cfc.inclination_kd_Nms_per_rad if cfc.enabled else 0.0
    weight_N = 9.81 * sum(SEGMENT_MASSES_KG.values())
    share = stabilizer_torque_share
    t_max = (share * weight_N * 0.5 * FOOT_LENGTH_M, share * weight_N * 0.5 * FOOT_WIDTH_M)
    lc = cfc.landing_compensation_axes
    landing = (float(lc[1]), float(lc[0])) if (cfc.enabled and cfc.landing_compensation) \
        else (0.0, 0.0)
    return PredictionModelConfig(
        landing_compensation=landing,
        landing_leak_time_constant_s=cfc.leak_time_constant_s,
        landing_max_rotation_rad=cfc.max_landing_rotation_rad,
        stabilizer_kp_Nm_per_rad=(kp, kp), stabilizer_kd_Nms_per_rad=(kd, kd),
        stabilizer_max_torque_Nm=(min(t_max[0], cfc.max_moment_Nm),
                                  min(t_max[1], cfc.max_moment_Nm)))


@dataclass(frozen=True)
class AdaptationRecords:
    """The trajectory adaptation's records (lola.systems.records.RecordLog, oldest first)."""

    #: (t, step_index, delta_L_unconstrained_W (2,), delta_L_W (2,), result) per update.
    history: RecordLog = EMPTY_LOG
    #: CPU and wall time of each adapt() call (µs).
    cpu_times_us: RecordLog = EMPTY_LOG
    wall_times_us: RecordLog = EMPTY_LOG
    #: (t, step_index, mode, AdaptationResult of the applied mode, of ``mode``) per update
    #: and compared mode.
    comparisons: RecordLog = EMPTY_LOG
    #: (t, step_index, foot, f_z [N]) of each step whose swing foot touched down early.
    early_touchdowns: RecordLog = EMPTY_LOG
    #: (t, step_index, delta_L_W (2,)) of each new optimum not taken: its blend would
    #: accelerate the swing foot's offset beyond max_offset_acceleration_m_per_s2.
    unreachable: RecordLog = EMPTY_LOG

    def __deepcopy__(self, memo) -> "AdaptationRecords":
        return self  # immutable


class TrajectoryAdaptationSystem(LolaLeafSystem):
    """Model-predictive footstep adaptation within safe regions (paper 5.3, 6.3).

    Inputs: ``ideal_motion`` (PlannedMotion), ``estimate`` (10, from the observer),
    ``safe_regions`` (SafeRegions), and optionally ``right_wrench``, ``left_wrench`` (6,
    the foot force/torque sensors, [τ, f] in the sole frame): with them, a swing foot that
    touched the ground before its planned touch-down keeps its modification. Output
    ``footstep_modification``: the current FootstepModification (abstract); ``records``:
    the :class:`AdaptationRecords` so far.
    """

    def __init__(self, config: TrajectoryAdaptationConfig, model: PredictionModelConfig,
                 initial_plan: PlannedMotion, initial_regions):
        super().__init__()
        check_trajectory_adaptation_config(config)
        adaptation = config.adaptation_config(model)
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
        self._mod_index = self.DeclareAbstractState(AbstractValue.Make(object()))
        self.DeclareStateOutputPort("footstep_modification", self._mod_index)
        # The global indices of the steps whose foot touched down early (frozenset).
        self._landed_index = self.DeclareAbstractState(AbstractValue.Make(frozenset()))
        self.DeclarePeriodicUnrestrictedUpdateEvent(1.0 / config.rate_hz, 0.0, self._Update)
        self._records_index = self.DeclareAbstractState(AbstractValue.Make(AdaptationRecords()))
        self.DeclareStateOutputPort("records", self._records_index)

    @property
    def adaptation_config(self) -> AdaptationConfig:
        """The optimisation's settings (horizon, model, kinematic range, ...)."""
        return self._adapter.config

    def records(self, context) -> "AdaptationRecords":
        """What this system has done in ``context`` (its ``records`` output)."""
        return context.get_abstract_state(self._records_index).get_value()

    def _record(self, state, **entries) -> None:
        """Append ``entries`` ({AdaptationRecords field: record}) to the records."""
        value = state.get_mutable_abstract_state(self._records_index)
        records = value.get_value()
        value.set_value(replace(records, **{name: getattr(records, name).append(entry)
                                            for name, entry in entries.items()}))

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
        self._record(state, early_touchdowns=(t_s, step, side, f_z))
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
        self._record(state, cpu_times_us=(time.thread_time() - cpu0) * 1e6,
                     wall_times_us=result.compute_time_s * 1e6)
        for m, shadow in self._shadows.items():
            try:
                other = shadow.adapt(m, est[0:4], est[4:8], tr, x_id, region_list, t,
                                     offsets=offsets, disturbance_torque_Nm=tau)
            except ValueError as err:
                _log.warning("comparison adaptation (%s) at t=%.3f s failed (%s)", m, t, err)
                continue
            self._record(state, comparisons=(t, step, m, result, other))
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
        if (current is not None and current.step_index == step
                and mod.peak_acceleration_m_per_s2()
                > self._config.max_offset_acceleration_m_per_s2):
            self._record(state, unreachable=(t, step, dL_W))
            return  # the foot cannot get there in time: the current modification stays
        state.get_mutable_abstract_state(self._mod_index).set_value(mod)
        self._record(state, history=(t, step, dLu_W, dL_W, result))
