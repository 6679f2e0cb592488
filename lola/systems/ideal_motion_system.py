"""The ideal motion planning module as a Drake system (paper 3.2).

Holds the ideal walking pattern (an ``IdealMotion``: w_id(t), CoP reference, gait phase)
planned from the walking parameters p_wp, and outputs it as an abstract value.
"""

from __future__ import annotations

from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem

from lola.planning.ideal_motion import plan_ideal_motion
from lola.planning.types import WalkingParameters
from lola.systems.timing import TIMING
import time


class IdealMotionPlanner(LeafSystem):
    """Output ``ideal_motion``: the planned IdealMotion (planned once from p_wp)."""

    def __init__(self, params: WalkingParameters, t0_s: float = 0.0,
                 standing_phase_s: float | None = None):
        super().__init__()
        t = time.perf_counter()
        self._motion = plan_ideal_motion(params, t0_s=t0_s, initial_phase_s=standing_phase_s)
        TIMING.record("ideal_motion", (time.perf_counter() - t) * 1e6)
        self._params = params
        self.DeclareAbstractOutputPort(
            "ideal_motion", lambda: AbstractValue.Make(self._motion),
            lambda context, output: output.set_value(self._motion))

    @property
    def motion(self):
        """The planned IdealMotion."""
        return self._motion

    @property
    def walking_parameters(self) -> WalkingParameters:
        return self._params
