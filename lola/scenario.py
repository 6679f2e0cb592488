"""The scenario: everything that defines a walking run, read from a YAML file under
``diagrams/``.

Each component's settings are its own config dataclass, defined beside the code that
uses it and nested here; :func:`validate_scenario` runs each component's own check and
names the scenario field of a value it rejects. ``load_scenario(path, text=...)`` reads a
file with Drake's ``yaml_load_typed`` (unknown keys are errors) and applies YAML text on
top of it.
"""


from collections.abc import Callable, Iterator
import contextlib
from dataclasses import dataclass, field
import math
from pathlib import Path
import re

from pydrake.common.yaml import yaml_load_typed
from pydrake.multibody.plant import MultibodyPlantConfig
from pydrake.systems.analysis import SimulatorConfig
from pydrake.visualization import VisualizationConfig

from lola.control.parameter_optimization import ParameterOptimizationConfig
from lola.planning.step_source import WalkCommand, check_walk_command
from lola.robot.model import CONTACT_MODEL
from lola.systems.environment import SafeRegionsConfig, check_safe_regions_config
from lola.systems.local_control import LocalControlConfig, check_local_control_config
from lola.systems.monitor import FallCriteria, check_fall_criteria
from lola.systems.push import PushConfig, check_push_config
from lola.systems.sensors import ImuConfig, check_imu_config
from lola.systems.vision import PerceptionConfig, check_perception_config
from lola.systems.stabilization import (
    StateObserverConfig, TrajectoryAdaptationConfig, check_state_observer_config,
    check_trajectory_adaptation_config)
from lola.world.environment import (
    BoxObstacle, CylinderObstacle, PlatformConfig, check_box_obstacle, check_cylinder_obstacle,
    check_platform)

REPO_ROOT = Path(__file__).resolve().parent.parent
DIAGRAMS_DIR = REPO_ROOT / "diagrams"

#: Discrete contact approximations of the SAP family (required by PD-controlled actuators).
SAP_FAMILY = ("sap", "similar", "lagged")

#: A check's message that starts with the field it rejects.
_FIELD_MESSAGE = re.compile(r"^[A-Za-z_][A-Za-z0-9_.]* (must|needs) ")


@dataclass
class RobustWalkingConfig:
    """Robust walking (paper 5, 6): observer, safe regions, trajectory adaptation."""

    #: Add these systems to the controller (false: pure walking, as in walk.yaml).
    enabled: bool = False
    observer: StateObserverConfig = field(default_factory=StateObserverConfig)
    adaptation: TrajectoryAdaptationConfig = field(default_factory=TrajectoryAdaptationConfig)
    safe_regions: SafeRegionsConfig = field(default_factory=SafeRegionsConfig)


@dataclass
class Scenario:
    """Everything that defines a walking run. Fields left out of the YAML keep these
    defaults."""

    #: Simulated time (s); None = the walking pattern's end plus 1 s.
    simulation_time_s: float | None = None
    #: The plant: 1 ms discrete steps with a SAP-family contact solver, point contact
    #: (the model's soles are compliant contact points, lola.robot.model).
    plant: MultibodyPlantConfig = field(default_factory=lambda: MultibodyPlantConfig(
        time_step=0.001, discrete_contact_approximation="sap", contact_model=CONTACT_MODEL))
    #: Drake's simulator settings (the plant is discrete: its integrator is not used).
    simulator: SimulatorConfig = field(default_factory=SimulatorConfig)
    #: Initial knee flexion of the standing pose (rad): LOLA walks with bent knees.
    initial_knee_bend_rad: float = 0.35
    #: The IMU model (rate, noise, bias, latency).
    imu: ImuConfig = field(default_factory=ImuConfig)
    #: Sampling rates of the foot force/torque sensors and the joint encoders (Hz).
    foot_sensor_rate_hz: float = 1000.0
    encoder_rate_hz: float = 1000.0
    #: The step source's command: the walking pattern.
    walk: WalkCommand = field(default_factory=WalkCommand)
    #: The goal walk's parameter optimization (paper 4.4): each planned step checked with
    #: the whole kinematic model against E before it is executed.
    parameter_optimization: ParameterOptimizationConfig = field(
        default_factory=ParameterOptimizationConfig)
    #: Local control (paper 3.2): contact force control and inverse kinematics.
    local_control: LocalControlConfig = field(default_factory=LocalControlConfig)
    #: The push on the upper body (impulse 0: none).
    push: PushConfig = field(default_factory=PushConfig)
    #: Further pushes, each like ``push`` (experiments/walk_among_obstacles.py: three).
    pushes: list[PushConfig] = field(default_factory=list)
    #: Box obstacles on the ground: in the world, and the controller's environment model.
    obstacles: list[BoxObstacle] = field(default_factory=list)
    #: Platforms on the ground (boxes whose top is a steppable surface): in the world, and
    #: the controller's environment model as surface plus side walls.
    platforms: list[PlatformConfig] = field(default_factory=list)
    #: Vertical cylinder obstacles on the ground: in the world, and the controller's
    #: environment model (one capsule each).
    cylinders: list[CylinderObstacle] = field(default_factory=list)
    robust: RobustWalkingConfig = field(default_factory=RobustWalkingConfig)
    #: Where the controller's environment model comes from: the scenario's obstacles
    #: (``known``) or the head camera (``vision``, paper 4.2).
    perception: PerceptionConfig = field(default_factory=PerceptionConfig)
    #: What counts as a fall (the run stops 0.5 s after one).
    fall: FallCriteria = field(default_factory=FallCriteria)
    #: Drake's visualization settings: ``publish_period`` of the Meshcat visualizers and
    #: overlays, ``publish_proximity`` for the SSV collision model's layer.
    visualization: VisualizationConfig = field(
        default_factory=lambda: VisualizationConfig(publish_period=1.0 / 30.0))
    #: Monitor sampling period (s) for the report and plots.
    monitor_period_s: float = 0.005


class ScenarioError(ValueError):
    """A scenario that cannot be read, or whose values would break a run; the message
    names the source or the field."""


def load_scenario(path: str | Path | None = None, *, text: str | None = None,
                  defaults: Scenario | None = None) -> Scenario:
    """Load a Scenario from a YAML file, then apply ``text`` (YAML) on top of it.
    Raises ScenarioError for a missing file, malformed YAML, an unknown field, a value
    of the wrong type or one a component rejects (:func:`validate_scenario`)."""
    scenario = defaults if defaults is not None else Scenario()
    if path is not None:
        path = Path(path)
        if not path.exists():
            raise ScenarioError(f"scenario file not found: {path}")
        scenario = _load_typed(scenario, f"scenario file {path}", filename=str(path))
    if text:
        scenario = _load_typed(scenario, f"scenario text {text!r}", data=text)
    validate_scenario(scenario)
    return scenario


def _load_typed(defaults: Scenario, source: str, **where) -> Scenario:
    try:
        return yaml_load_typed(schema=Scenario, defaults=defaults, **where)
    except Exception as err:  # YAML syntax, unknown fields, wrong types: all the source's
        raise ScenarioError(f"{source}: {err}") from err


@contextlib.contextmanager
def scenario_field(name: str) -> Iterator[None]:
    """Raise a ValueError from inside as a ScenarioError naming the scenario field."""
    try:
        yield
    except ScenarioError:
        raise
    except ValueError as err:
        message = str(err)
        # "rate_hz must be ..." of local_control: "local_control.rate_hz must be ...".
        joined = f"{name}.{message}" if _FIELD_MESSAGE.match(message) else f"{name}: {message}"
        raise ScenarioError(joined) from err


def validate_scenario(s: Scenario) -> None:
    """Run each component's own check on its settings; raise ScenarioError naming the
    field of the first value rejected."""
    checks: list[tuple[str, Callable[[], None]]] = [
        ("simulation_time_s", lambda: _check_positive(s.simulation_time_s, none_ok=True)),
        ("plant", lambda: check_plant_config(s.plant)),
        ("imu", lambda: check_imu_config(s.imu)),
        ("foot_sensor_rate_hz", lambda: _check_positive(s.foot_sensor_rate_hz)),
        ("encoder_rate_hz", lambda: _check_positive(s.encoder_rate_hz)),
        ("walk", lambda: check_walk_command(s.walk)),
        ("local_control", lambda: check_local_control_config(s.local_control)),
        ("parameter_optimization", lambda: s.parameter_optimization.validate()),
        ("push", lambda: check_push_config(s.push)),
        ("robust.observer", lambda: check_state_observer_config(s.robust.observer)),
        ("robust.adaptation", lambda: check_trajectory_adaptation_config(s.robust.adaptation)),
        ("robust.safe_regions", lambda: check_safe_regions_config(s.robust.safe_regions)),
        ("perception", lambda: check_perception_config(s.perception)),
        ("fall", lambda: check_fall_criteria(s.fall)),
        ("visualization.publish_period",
         lambda: _check_positive(s.visualization.publish_period)),
        ("monitor_period_s", lambda: _check_positive(s.monitor_period_s)),
    ]
    checks += [(f"pushes[{i}]", lambda p=p: check_push_config(p))
               for i, p in enumerate(s.pushes)]
    checks += [(f"obstacles[{i}]", lambda o=o: check_box_obstacle(o))
               for i, o in enumerate(s.obstacles)]
    checks += [(f"platforms[{i}]", lambda p=p: check_platform(p))
               for i, p in enumerate(s.platforms)]
    checks += [(f"cylinders[{i}]", lambda c=c: check_cylinder_obstacle(c))
               for i, c in enumerate(s.cylinders)]
    for name, check in checks:
        with scenario_field(name):
            check()


def _check_positive(value: float | None, none_ok: bool = False) -> None:
    if value is None and none_ok:
        return
    if value is None or not (math.isfinite(value) and value > 0):
        raise ValueError(f"must be positive and finite, got {value}")


def check_plant_config(config: MultibodyPlantConfig) -> None:
    """Raise ValueError for a plant LOLA's model cannot be simulated with."""
    if config.discrete_contact_approximation not in SAP_FAMILY:
        raise ValueError(
            f"discrete_contact_approximation must be one of {SAP_FAMILY} (PD-controlled "
            f"actuators need SAP), got {config.discrete_contact_approximation!r}")
    if not config.time_step > 0:
        raise ValueError("time_step must be > 0 (a discrete plant)")
    if config.contact_model not in ("point", "hydroelastic_with_fallback"):
        raise ValueError(
            "contact_model must be 'point' (the default) or 'hydroelastic_with_fallback': "
            "the model's soles are point contacts, and strict 'hydroelastic' fails at the "
            f"first contact; got {config.contact_model!r}")
