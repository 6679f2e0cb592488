"""World: the environment model E (SSV obstacles and steppable surfaces, paper 4.1)."""

from lola.world.environment import (
    EnvironmentModel,
    Obstacle,
    SteppableSurface,
    box_obstacle,
)

__all__ = ["EnvironmentModel", "Obstacle", "SteppableSurface", "box_obstacle"]
