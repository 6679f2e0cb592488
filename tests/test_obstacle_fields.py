"""Tests of lola.world.obstacle_fields: seeded fields clear of start and goal."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lola.world.obstacle_fields import ObstacleFieldConfig, random_obstacle_field


def test_a_field_is_seeded_and_keeps_start_and_goal_clear():
    cfg = ObstacleFieldConfig()
    a = random_obstacle_field(7, 20)
    assert a == random_obstacle_field(7, 20)
    assert a != random_obstacle_field(8, 20)
    assert len(a) == 20
    heights = []
    for b in a:
        corners_reach = 0.5 * math.hypot(b.size_m[0], b.size_m[1])
        for p in (cfg.start_xy_m, cfg.goal_xy_m):
            assert math.hypot(b.center_m[0] - p[0], b.center_m[1] - p[1]) >= (
                cfg.keep_clear_m + corners_reach)
        assert b.center_m[2] == pytest.approx(0.5 * b.size_m[2])  # on the ground
        assert cfg.x_min_m <= b.center_m[0] <= cfg.x_max_m
        assert abs(b.center_m[1]) <= cfg.half_width_m
        heights.append(b.size_m[2])
    heights = np.array(heights)
    assert np.any(heights <= cfg.low_height_range_m[1])
    assert np.any(heights >= cfg.tall_height_range_m[0])


def test_impossible_fields_are_an_error():
    with pytest.raises(ValueError, match="n_obstacles"):
        random_obstacle_field(0, -1)
    tiny = ObstacleFieldConfig(x_min_m=0.0, x_max_m=0.1, half_width_m=0.05)
    with pytest.raises(ValueError, match="clear of start and goal"):
        random_obstacle_field(0, 3, tiny)
