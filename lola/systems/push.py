"""The push: an external force on the upper body (paper section 7)."""


from dataclasses import dataclass, field
import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce, MultibodyPlant

from lola.systems.leaf_system import LolaLeafSystem


@dataclass
class PushConfig:
    """A rectangular force pulse at a point of the upper body.

    impulse_Ns: impulse of the pulse (force = impulse / duration); 0 disables it.
    duration_s: length of the pulse. time_s: its start. direction_deg: horizontal
    direction in W (0 = +x, the walking direction; 90 = +y). p_BQ_m: point of
    application in the upper body frame (m).
    """

    impulse_Ns: float = 0.0
    duration_s: float = 0.1
    time_s: float = 5.0
    direction_deg: float = 0.0
    p_BQ_m: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.1])

    def force_W_N(self, t_s: float) -> np.ndarray:
        """The push force in W at time t_s (N)."""
        if self.impulse_Ns == 0.0 or not (self.time_s <= t_s < self.time_s + self.duration_s):
            return np.zeros(3)
        return self.pulse_force_W_N()

    def pulse_force_W_N(self) -> np.ndarray:
        """The force in W during the pulse (N): impulse / duration in the push direction."""
        magnitude = self.impulse_Ns / self.duration_s
        a = math.radians(self.direction_deg)
        return magnitude * np.array([math.cos(a), math.sin(a), 0.0])


def check_push_config(config: PushConfig) -> None:
    """Raise ValueError, naming the field, for a push that cannot be applied."""
    if not (math.isfinite(config.duration_s) and config.duration_s > 0.0):
        raise ValueError(f"duration_s must be > 0 and finite, got {config.duration_s}")
    if not math.isfinite(config.direction_deg):
        raise ValueError(f"direction_deg must be finite, got {config.direction_deg}")
    if not math.isfinite(config.impulse_Ns):
        raise ValueError(f"impulse_Ns must be finite, got {config.impulse_Ns}")
    if not (math.isfinite(config.time_s) and config.time_s >= 0.0):
        raise ValueError(f"time_s must be finite and >= 0, got {config.time_s}")
    if len(config.p_BQ_m) != 3 or not all(math.isfinite(v) for v in config.p_BQ_m):
        raise ValueError(f"p_BQ_m needs 3 finite values, got {config.p_BQ_m}")


class Push(LolaLeafSystem):
    """Outputs ``applied_spatial_force``: the pushes on the upper body as a list with one
    ExternallyAppliedSpatialForce (zero force outside the pulses).

    config: one PushConfig or a list of them (all at the same point ``p_BQ_m`` of the
    first; overlapping pulses add up). The plant's step at time t applies the sum of
    ``force_W_N(t)``: a pulse's force is on in the steps that start inside [time_s,
    time_s + duration_s). It is held in discrete state, switched by events half a plant
    step before a pulse's first pushed step and after its last one, so that the output is
    computed (in Python) only when it switches: the plant's other steps read it from
    Drake's cache, without a Python call.
    """

    def __init__(self, plant: MultibodyPlant, body_name: str, config):
        super().__init__()
        configs = list(config) if isinstance(config, (list, tuple)) else [config]
        if not configs:
            raise ValueError("Push needs at least one PushConfig")
        for c in configs:
            check_push_config(c)
        dt = plant.time_step()
        if not dt > 0.0:
            raise ValueError("Push needs a discrete plant (time_step > 0)")
        self._config = configs[0]
        self._body_index = plant.GetBodyByName(body_name).index()
        self._no_push = [self._make(np.zeros(3))]
        # Per pulse: its pushed steps first .. end - 1 of the plant's steps k dt, its force.
        self._dt_s = dt
        self._pulses = []
        for c in configs:
            first = math.ceil(c.time_s / dt - 1e-9)
            end = math.ceil((c.time_s + c.duration_s) / dt - 1e-9)
            force = c.pulse_force_W_N() if end > first else np.zeros(3)
            if np.any(force):
                self._pulses.append((first, end, force))
        self._force = self.DeclareDiscreteState(3)
        if self._pulses:
            self.DeclareInitializationDiscreteUpdateEvent(self._Switch)
        for first, end, _ in self._pulses:
            switch = first if first > 0 else end
            self.DeclarePeriodicDiscreteUpdateEvent((end - first) * dt, (switch - 0.5) * dt,
                                                    self._Switch)
        self.DeclareAbstractOutputPort(
            "applied_spatial_force",
            lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]),
            self._CalcForce, prerequisites_of_calc={self.xd_ticket()})

    def _make(self, force_W_N: np.ndarray) -> ExternallyAppliedSpatialForce:
        f = ExternallyAppliedSpatialForce()
        f.body_index = self._body_index
        f.p_BoBq_B = np.asarray(self._config.p_BQ_m, dtype=float)
        f.F_Bq_W = SpatialForce(np.zeros(3), force_W_N)
        return f

    def _Switch(self, context, discrete_state):
        """The force of the plant's next step (index ceil(t / dt))."""
        k = math.ceil(context.get_time() / self._dt_s - 1e-9)
        f = np.zeros(3)
        for first, end, force in self._pulses:
            if first <= k < end:
                f = f + force
        discrete_state.set_value(self._force, f)

    def _CalcForce(self, context, output):
        f = context.get_discrete_state(self._force).get_value()
        output.set_value([self._make(f)] if np.any(f) else self._no_push)
