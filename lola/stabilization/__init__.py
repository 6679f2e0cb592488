"""Stabilization (paper 5 and 6.3): prediction models, state observer, trajectory adaptation
and footstep optimisation within safe regions.

Entry points: :class:`FootstepAdapter` (``adapt(mode, ...)``, about 100 Hz),
:class:`InclinationObserver` (1 kHz), :func:`build_prediction_trajectories` (once per
ideal-motion plan).
"""

from lola.stabilization.adaptation import AdaptationConfig, optimize_planar
from lola.stabilization.constrained import MODES, AdaptationResult, FootstepAdapter
from lola.stabilization.observer import (
    InclinationObserver,
    ObserverConfig,
    ObserverEstimate,
    inclinations_from_orientation,
)
from lola.stabilization.prediction.config import PredictionModelConfig
from lola.stabilization.prediction.problem import PredictionProblem

__all__ = [
    "MODES",
    "AdaptationConfig",
    "AdaptationResult",
    "FootstepAdapter",
    "InclinationObserver",
    "ObserverConfig",
    "ObserverEstimate",
    "PredictionModelConfig",
    "PredictionProblem",
    "inclinations_from_orientation",
    "optimize_planar",
]
