"""The environment as the controllers see it (paper 4.1, 4.2), and the safe regions of the
next foothold computed from it once per physical step (paper 6.1, 6.2)."""

from dataclasses import dataclass
import logging
import math

import numpy as np
from pydrake.common.value import AbstractValue

from lola.geometry.next_foothold import SafeRegions, compute_safe_regions
from lola.planning.motion import PlannedMotion
from lola.systems.leaf_system import LolaLeafSystem
from lola.systems.records import EMPTY_LOG
from lola.systems.timing import TIMING
from lola.world.environment import EnvironmentModel
from lola.world.foothold_surface import foothold_ssvs
from lola.world.obstacle_motion import center_at

_log = logging.getLogger(__name__)


@dataclass
class SafeRegionsConfig:
    """seed_spacing_m: Algorithm 1's seed grid. max_step_over_height_m: taller obstacles
    shadow the area behind them. n_circle: sides of the polygons around SSV discs.
    check_period_s: how often a new step (a new plan) is looked for."""

    seed_spacing_m: float = 0.02
    max_step_over_height_m: float = 0.15
    n_circle: int = 8
    check_period_s: float = 0.005
    #: The foot outline is enlarged by this on every side for the obstacle enlargement: a
    #: margin for the execution error of the landing foot.
    foot_margin_m: float = 0.02


def check_safe_regions_config(config: SafeRegionsConfig) -> None:
    """Raise ValueError, naming the field, for settings Algorithm 1 cannot run with."""
    for name in ("seed_spacing_m", "check_period_s", "max_step_over_height_m"):
        value = getattr(config, name)
        if not (math.isfinite(value) and value > 0.0):
            raise ValueError(f"{name} must be positive and finite, got {value}")
    if config.n_circle < 3:
        raise ValueError(f"n_circle must be >= 3, got {config.n_circle}")
    if not (math.isfinite(config.foot_margin_m) and config.foot_margin_m >= 0.0):
        raise ValueError(f"foot_margin_m must be >= 0, got {config.foot_margin_m}")


def enlarged_foot_outline(margin_m: float) -> np.ndarray:
    """The foot outline (sole frame, a rectangle) grown by margin_m on every side."""
    from lola.robot.parameters import FOOT_OUTLINE_M

    if margin_m <= 0.0:
        return FOOT_OUTLINE_M
    lo = FOOT_OUTLINE_M.min(axis=0) - margin_m
    hi = FOOT_OUTLINE_M.max(axis=0) + margin_m
    return np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]])


class KnownEnvironment(LolaLeafSystem):
    """The scenario's environment model E (paper 7.3, experiment 1: the obstacle is given,
    not seen). Output ``environment``: an EnvironmentModel snapshot.

    moving: {obstacle id in E: BoxObstacle with ``moves``}: while one moves, E is made anew
    every ``period_s`` with the box where the scenario's path has it then
    (:func:`lola.world.obstacle_motion.center_at`); otherwise E is constant."""

    def __init__(self, environment: EnvironmentModel, moving: dict | None = None,
                 period_s: float = 0.01):
        super().__init__()
        self._env = environment.copy()
        self._moving = dict(moving or {})
        # (E, the moving boxes' centres in it): E is made anew when a box has moved
        placed = tuple(np.asarray(o.center_m, dtype=float) for o in self._moving.values())
        self._state = self.DeclareAbstractState(AbstractValue.Make((self._env, placed)))
        self.DeclareAbstractOutputPort(
            "environment", lambda: AbstractValue.Make(self._env),
            lambda context, output: output.set_value(self.environment_at(context)),
            prerequisites_of_calc={self.abstract_state_ticket(self._state)})
        if self._moving:
            self.DeclarePeriodicUnrestrictedUpdateEvent(period_s, 0.0, self._Move)

    @property
    def environment(self) -> EnvironmentModel:
        """E at the start."""
        return self._env

    def environment_at(self, context) -> EnvironmentModel:
        """E in ``context``."""
        return context.get_abstract_state(self._state).get_value()[0]

    def _Move(self, context, state):
        env, placed = context.get_abstract_state(self._state).get_value()
        t = context.get_time()
        new_env, new_placed = None, list(placed)
        for i, (k, o) in enumerate(self._moving.items()):
            p, _ = center_at(o.center_m, o.moves, t)
            d = p - placed[i]
            if float(np.max(np.abs(d))) > 1e-6:
                if new_env is None:
                    new_env = env.copy()
                new_env.move_obstacle(k, np.eye(3), d)
                new_placed[i] = p
        if new_env is not None:
            state.get_mutable_abstract_state(self._state).set_value(
                (new_env, tuple(new_placed)))


class SafeRegionsSystem(LolaLeafSystem):
    """Computes the safe regions of the next foothold once per physical step.

    Inputs: ``ideal_motion`` (PlannedMotion), ``environment`` (EnvironmentModel).
    Outputs: ``safe_regions`` (SafeRegions of the plan's first step; None before any),
    ``history`` (a RecordLog of every SafeRegions computed, oldest first).
    """

    def __init__(self, config: SafeRegionsConfig, initial_plan: PlannedMotion,
                 environment: EnvironmentModel):
        super().__init__()
        check_safe_regions_config(config)
        self._config = config
        self._plan_port = self.DeclareAbstractInputPort(
            "ideal_motion", AbstractValue.Make(initial_plan))
        self._env_port = self.DeclareAbstractInputPort(
            "environment", AbstractValue.Make(environment))
        initial = self.compute(initial_plan, environment)
        self._initial = initial
        self._regions_index = self.DeclareAbstractState(AbstractValue.Make(initial))
        # Every SafeRegions computed (a RecordLog), oldest first.
        self._history_index = self.DeclareAbstractState(AbstractValue.Make(
            EMPTY_LOG if initial is None else EMPTY_LOG.append(initial)))
        self.DeclareStateOutputPort("history", self._history_index)
        self._plan_id_index = self.DeclareDiscreteState(np.array([initial_plan.plan_id]))
        self.DeclareStateOutputPort("safe_regions", self._regions_index)
        self.DeclarePeriodicUnrestrictedUpdateEvent(config.check_period_s, 0.0, self._Update)

    @property
    def initial_regions(self) -> SafeRegions | None:
        """The safe regions of the initial plan's first step (the output at t = 0)."""
        return self._initial

    def compute(self, plan: PlannedMotion, environment: EnvironmentModel) -> SafeRegions | None:
        """The safe regions of the plan's first step (None if the plan has no steps), on
        the level it was planned on (:func:`lola.world.foothold_surface.foothold_ssvs`)."""
        m = plan.motion
        if not m.params.steps:
            return None
        step = m.params.steps[0]
        stance = m.params.initial_left if step.foot == "right" else m.params.initial_right
        result = compute_safe_regions(
            plan.first_step_index, step.foot, step.xy, step.yaw_rad, stance.xy,
            stance.yaw_rad, foothold_ssvs(environment, step.x_m, step.y_m, step.z_m),
            self._config.seed_spacing_m,
            max_step_over_height_m=self._config.max_step_over_height_m,
            n_circle=self._config.n_circle,
            foot_outline=enlarged_foot_outline(self._config.foot_margin_m))
        TIMING.record("safe_regions", result.compute_time_us)
        return result

    def history(self, context) -> dict[int, SafeRegions]:
        """Every SafeRegions computed in ``context``, by global step index."""
        log = context.get_abstract_state(self._history_index).get_value()
        return {regions.step_index: regions for regions in log}

    def _Update(self, context, state):
        plan = self._plan_port.Eval(context)
        last_id = int(context.get_discrete_state(self._plan_id_index).get_value()[0])
        if plan.plan_id == last_id:
            return
        state.get_mutable_discrete_state().get_mutable_vector(self._plan_id_index).set_value(
            [plan.plan_id])
        env = self._env_port.Eval(context)
        regions = self.compute(plan, env)
        state.get_mutable_abstract_state(self._regions_index).set_value(regions)
        if regions is not None:
            history = state.get_mutable_abstract_state(self._history_index)
            history.set_value(history.get_value().append(regions))
