"""What the step planner's tests share: the standing start, a small lattice and seeded
random box fields."""

import numpy as np

from lola.planning.types import Footstep
from lola.world.environment import EnvironmentModel, box_obstacle

START = (Footstep("right", 0.0, -0.09), Footstep("left", 0.0, 0.09))
#: A small lattice on which the uniform-cost search stays fast.
SMALL = dict(step_lengths_m=(0.0, 0.15, 0.30), step_widths_m=(0.18, 0.26),
             yaw_changes_deg=(-15.0, 0.0, 15.0), time_budget_s=None)


def random_field(seed: int, n: int, x_range=(0.3, 1.6), y_range=(-0.6, 0.6)) -> EnvironmentModel:
    """``n`` boxes (0.15 x 0.2 m, 0.08 or 0.3 m high, random yaw) in the given ranges."""
    rng = np.random.default_rng(seed)
    env = EnvironmentModel()
    for k in range(n):
        c = rng.uniform([x_range[0], y_range[0]], [x_range[1], y_range[1]])
        h = float(rng.choice([0.08, 0.3]))
        env.add_obstacle(box_obstacle(k, [c[0], c[1], h / 2], [0.15, 0.2, h],
                                      float(rng.uniform(-1, 1))))
    return env
