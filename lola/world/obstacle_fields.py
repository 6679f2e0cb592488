"""Seeded random obstacle fields between a start and a goal, for benchmarks and tests.

A field is a list of :class:`lola.world.environment.BoxObstacle` on the ground in a strip
from x = ``x_min_m`` to ``x_max_m`` and |y| <= ``half_width_m``: low boxes that can be
stepped over and tall ones that cannot, of random sizes and yaws, none within
``keep_clear_m`` of the start or the goal.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lola.world.environment import BoxObstacle

__all__ = ["ObstacleFieldConfig", "random_obstacle_field"]


@dataclass(frozen=True)
class ObstacleFieldConfig:
    """Where and what the obstacles of a random field are (metres, degrees)."""

    x_min_m: float = 0.6
    x_max_m: float = 4.4
    half_width_m: float = 1.2
    #: Heights of the low boxes (stepped over) and of the tall ones; the share of low ones.
    low_height_range_m: tuple[float, float] = (0.05, 0.12)
    tall_height_range_m: tuple[float, float] = (0.3, 0.9)
    low_share: float = 0.4
    #: Side lengths: [min, max] of the longer side; the shorter is 0.3-1.0 times it.
    size_range_m: tuple[float, float] = (0.10, 0.45)
    #: Obstacles keep this far from the start (0, 0) and the goal (their centres' footprint).
    keep_clear_m: float = 0.7
    start_xy_m: tuple[float, float] = (0.0, 0.0)
    goal_xy_m: tuple[float, float] = (5.0, 0.0)


def random_obstacle_field(seed: int, n_obstacles: int,
                          config: ObstacleFieldConfig | None = None) -> list[BoxObstacle]:
    """``n_obstacles`` boxes drawn with ``numpy.random.default_rng(seed)``."""
    if n_obstacles < 0:
        raise ValueError(f"n_obstacles must be >= 0, got {n_obstacles}")
    c = ObstacleFieldConfig() if config is None else config
    rng = np.random.default_rng(seed)
    out: list[BoxObstacle] = []
    tries = 0
    while len(out) < n_obstacles:
        tries += 1
        if tries > 1000 * (n_obstacles + 1):
            raise ValueError(f"cannot place {n_obstacles} obstacles clear of start and goal")
        x = rng.uniform(c.x_min_m, c.x_max_m)
        y = rng.uniform(-c.half_width_m, c.half_width_m)
        long_side = rng.uniform(*c.size_range_m)
        size = [long_side, long_side * rng.uniform(0.3, 1.0)]
        rng.shuffle(size)
        low = rng.uniform() < c.low_share
        h = rng.uniform(*(c.low_height_range_m if low else c.tall_height_range_m))
        reach = 0.5 * float(np.hypot(*size))
        if any(np.hypot(x - p[0], y - p[1]) < c.keep_clear_m + reach
               for p in (c.start_xy_m, c.goal_xy_m)):
            continue
        out.append(BoxObstacle(f"box{len(out)}", [float(x), float(y), 0.5 * h],
                               [float(size[0]), float(size[1]), float(h)],
                               float(rng.uniform(-90.0, 90.0))))
    return out


def use_random_field(scenario, seed: int, n_obstacles: int = 10,
                     config: ObstacleFieldConfig | None = None) -> None:
    """Make ``scenario`` (a lola.scenario.Scenario) a goal walk to the field's goal through
    the seeded field of ``n_obstacles`` boxes, instead of its own obstacles, platforms and
    cylinders (its pushes and other settings kept)."""
    field = ObstacleFieldConfig() if config is None else config
    scenario.obstacles = random_obstacle_field(seed, n_obstacles, field)
    scenario.cylinders, scenario.platforms = [], []
    w = scenario.walk
    w.pattern, w.goal_xy_m, w.goal_yaw_deg = "goal", list(field.goal_xy_m), 0.0

