"""The push: an external force on the upper body (paper section 7)."""


from dataclasses import dataclass, field
import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce, MultibodyPlant
from pydrake.systems.framework import LeafSystem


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
        magnitude = self.impulse_Ns / self.duration_s
        a = math.radians(self.direction_deg)
        return magnitude * np.array([math.cos(a), math.sin(a), 0.0])


class Push(LeafSystem):
    """Outputs ``applied_spatial_force``: the push on the upper body as a list with one
    ExternallyAppliedSpatialForce (empty force outside the pulse)."""

    def __init__(self, plant: MultibodyPlant, body_name: str, config: PushConfig):
        super().__init__()
        if config.duration_s <= 0.0:
            raise ValueError(f"push duration_s must be > 0, got {config.duration_s}")
        if not math.isfinite(config.impulse_Ns):
            raise ValueError("push impulse_Ns must be finite")
        self._config = config
        self._body_index = plant.GetBodyByName(body_name).index()
        self._no_push = [self._make(np.zeros(3))]
        self.DeclareAbstractOutputPort(
            "applied_spatial_force",
            lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]),
            self._CalcForce)

    def _make(self, force_W_N: np.ndarray) -> ExternallyAppliedSpatialForce:
        f = ExternallyAppliedSpatialForce()
        f.body_index = self._body_index
        f.p_BoBq_B = np.asarray(self._config.p_BQ_m, dtype=float)
        f.F_Bq_W = SpatialForce(np.zeros(3), force_W_N)
        return f

    def _CalcForce(self, context, output):
        t = context.get_time()
        c = self._config
        if c.impulse_Ns == 0.0 or not (c.time_s <= t < c.time_s + c.duration_s):
            output.set_value(self._no_push)
        else:
            output.set_value([self._make(c.force_W_N(t))])
