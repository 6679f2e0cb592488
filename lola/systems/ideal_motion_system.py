"""The ideal motion planning module as a Drake system (paper 3.2, 8.2).

Plans the ideal walking pattern (w_id(t), CoP reference, gait phase) from the walking
parameters p_wp, and plans it anew once per physical step: at the start of every step
the plan continues from the feet where they really landed (the footstep modification of
the step that just ended) and from the previous plan's CoM state.
"""

import logging
import time

import numpy as np
from pydrake.common.value import AbstractValue

from lola.geometry.ground import reachable_polygon
from lola.planning.ideal_motion import plan_ideal_motion
from lola.planning.motion import PlannedMotion, modification_from_port, replan_at_step
from lola.planning.types import WalkingParameters
from lola.robot.leg_odometry import SoleOffset
from lola.robot.parameters import JOINT_NAMES
from lola.systems.leaf_system import LolaLeafSystem
from lola.systems.timing import TIMING

_log = logging.getLogger(__name__)


class IdealMotionPlanner(LolaLeafSystem):
    """Input ``footstep_modification`` (abstract FootstepModification or None; optional).
    Output ``ideal_motion``: the current PlannedMotion.

    replan_per_step: plan anew at each step start (else one plan for the whole walk).
    horizon_steps: n_steps of the paper: each replanning plans this many steps ahead.
    check_period_s: how often the step start is checked (the plan's grid, 5 ms).
    shift_remaining: after a modified step the remaining footholds move with it
    (:func:`lola.planning.motion.replan_at_step`).
    step_planner: the A*-thread (:class:`lola.planning.goal_walk.GoalStepPlanner`): at
    each step start it plans the next footholds from where the feet landed, the foot that
    just landed measured relative to the other by leg odometry from the input
    ``joint_position_rad`` (the encoders, 24; optional: unconnected, the commanded
    foothold with its modification), the soles' headings from the input
    ``imu_orientation_wxyz`` (4, optional) and the encoders. parameter_optimizer: the
    A*-thread's parameter optimization
    (:class:`lola.control.parameter_optimization.ParameterOptimizer`): the step starting
    at each replan (and the first step) is checked with the whole robot and its swing
    parameters changed if needed.
    """

    def __init__(self, params: WalkingParameters, t0_s: float = 0.0,
                 standing_phase_s: float | None = None, *, replan_per_step: bool = True,
                 check_period_s: float = 0.005, horizon_steps: int = 4,
                 shift_remaining: bool = False, step_planner=None,
                 parameter_optimizer=None):
        super().__init__()
        t = time.perf_counter()

        def plan(p: WalkingParameters):
            return plan_ideal_motion(p, t0_s=t0_s, initial_phase_s=standing_phase_s)

        if parameter_optimizer is not None and params.steps:
            params, motion, _ = parameter_optimizer.optimize(params, plan, 0, t0_s)
        else:
            motion = plan(params)
        TIMING.record("ideal_motion", (time.perf_counter() - t) * 1e6)
        self._initial = PlannedMotion(motion, 0, tuple(params.steps))
        self._params = params
        self._replan = replan_per_step
        self._period_s = check_period_s
        self._horizon_steps = horizon_steps
        self._shift_remaining = shift_remaining
        self._step_planner = step_planner
        self._parameter_optimizer = parameter_optimizer
        self._plan_index = self.DeclareAbstractState(AbstractValue.Make(self._initial))
        self._modification_port = self.DeclareAbstractInputPort(
            "footstep_modification", AbstractValue.Make(object()))
        # The encoders (24, JOINT_NAMES order; optional): a goal walk's A*-thread plans
        # from the foothold measured by leg odometry.
        self._encoder_port = self.DeclareVectorInputPort("joint_position_rad",
                                                         len(JOINT_NAMES))
        self._odometry = SoleOffset() if step_planner is not None else None
        # the IMU's orientation (optional): the soles' headings for the leg odometry
        self._imu_port = self.DeclareVectorInputPort("imu_orientation_wxyz", 4)
        # E (optional): the A*-thread and the parameter optimization plan in E as it is at
        # the step start (an obstacle that moved, a new model from the vision system).
        self._environment_port = self.DeclareAbstractInputPort(
            "environment", AbstractValue.Make(object()))
        self.DeclareStateOutputPort("ideal_motion", self._plan_index)
        if replan_per_step and len(params.steps) > 0:
            self.DeclarePeriodicUnrestrictedUpdateEvent(check_period_s, 0.0, self._Replan)
            # The replan's reachable-area kernels load from numba's cache now, not in the
            # first replan (a step start, mid-run).
            reachable_polygon(params.steps[0].xy, params.steps[0].yaw_rad, params.steps[0].foot)

    @property
    def initial_plan(self) -> PlannedMotion:
        """The plan at t = 0."""
        return self._initial

    @property
    def motion(self):
        """The IdealMotion of the first plan."""
        return self._initial.motion

    @property
    def walking_parameters(self) -> WalkingParameters:
        return self._params

    def plan(self, context) -> PlannedMotion:
        """The current plan in ``context``."""
        return context.get_abstract_state(self._plan_index).get_value()

    def _Replan(self, context, state):
        plan: PlannedMotion = context.get_abstract_state(self._plan_index).get_value()
        t = context.get_time()
        m = plan.motion
        starts = m.step_start_times_s
        # Replan when a step of this plan other than its first starts now.
        if len(starts) < 2:
            return
        # The step in progress (robust to rounding of t at the step start): replan as soon
        # as a step of this plan other than its first has started, at that step's start.
        k = m.gait_phase(t + 1e-6)[1]
        if k <= 0 or k >= len(starts):
            return
        mod = modification_from_port(self._modification_port, context)
        t0 = time.perf_counter()
        measured = yaws = None
        if self._odometry is not None and self._encoder_port.HasValue(context):
            q_j = self._encoder_port.Eval(context)
            if np.all(np.isfinite(q_j)):
                measured = self._odometry.left_in_right(q_j)
                if self._imu_port.HasValue(context):
                    try:
                        yaws = self._odometry.sole_yaws_rad(q_j, self._imu_port.Eval(context))
                    except ValueError as err:
                        _log.warning("t=%.3f s: no sole headings from the IMU (%s)", t, err)
            else:
                _log.warning("t=%.3f s: an encoder reads NaN; no leg odometry this step", t)
        if self._step_planner is not None and self._environment_port.HasValue(context):
            env = self._environment_port.Eval(context)
            self._step_planner.set_environment(env, t)
            if self._parameter_optimizer is not None:
                self._parameter_optimizer.environment = env
        try:
            new_plan = replan_at_step(plan, mod, float(starts[k]),
                                      horizon_steps=self._horizon_steps,
                                      shift_remaining=self._shift_remaining,
                                      step_planner=self._step_planner,
                                      measured_left_in_right=measured,
                                      measured_sole_yaws=yaws,
                                      parameter_optimizer=self._parameter_optimizer)
        except ValueError as err:
            _log.error("replanning at t=%.3f s failed (%s); keeping the current plan", t, err)
            return
        TIMING.record("ideal_motion", (time.perf_counter() - t0) * 1e6)
        state.get_mutable_abstract_state(self._plan_index).set_value(new_plan)
