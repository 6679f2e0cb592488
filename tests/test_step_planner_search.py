"""Tests of the compiled search of the A* step planner
(lola.planning.step_planner_search): its kinematic check of one step against
lola.planning.step_source.step_violations, and whole searches against the Python search
(StepSearch.run_reference) and its uniform-cost search.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from lola.planning.step_planner import StepPlannerConfig, StepSearch
from lola.planning.step_planner_scene import kernel_scene
from lola.planning.step_planner_search import step_is_valid
from lola.planning.step_source import LIMIT_TOL, step_violations
from lola.planning.types import Footstep
from lola.robot import parameters as lp
from lola.world.environment import EnvironmentModel, box_obstacle

from planner_fixtures import SMALL, START, random_field


def test_step_check_equals_step_violations_on_random_steps():
    """Footholds all around the reachable area (inside, outside, overlapping the stance
    sole, turned beyond the yaw limit) from stance feet of both sides and any yaw."""
    rng = np.random.default_rng(7)
    outline = np.ascontiguousarray(lp.FOOT_OUTLINE_M, dtype=float)
    counts = {True: 0, False: 0}
    overlap = 0
    for trial in range(6000):
        side = ("right", "left")[int(rng.integers(2))]
        sx, sy = rng.uniform(-3.0, 3.0, size=2)
        syaw = float(rng.uniform(-4.0, 4.0))
        stance = Footstep(side, float(sx), float(sy), 0.0, syaw)
        # a foothold in the stance frame, y toward the swing side, then to the world
        if trial % 2:  # anywhere near the area
            x, y = rng.uniform([-0.28, 0.12], [0.48, 0.45])
            dyaw = float(rng.uniform(-0.45, 0.45))
        else:  # close beside the stance sole, turned: where the outlines may overlap
            x, y = rng.uniform([-0.2, 0.16], [0.4, 0.22])
            dyaw = float(rng.uniform(-0.36, 0.36))
        sgn = 1.0 if side == "right" else -1.0
        c, s = math.cos(syaw), math.sin(syaw)
        fx, fy = sx + c * x - s * sgn * y, sy + s * x + c * sgn * y
        foot = Footstep("left" if side == "right" else "right", float(fx), float(fy), 0.0,
                        syaw + sgn * dyaw)
        ref = step_violations(stance, foot)
        got = step_is_valid(stance.x_m, stance.y_m, stance.yaw_rad, side == "left",
                            foot.x_m, foot.y_m, foot.yaw_rad, outline, lp.REACHABLE_A,
                            lp.REACHABLE_B, lp.MAX_STEP_YAW_RAD, LIMIT_TOL)
        assert got == (not ref), (stance, foot, ref)
        counts[got] += 1
        overlap += any("overlap" in r for r in ref)
    # both outcomes are common, and the outlines' overlap decides a share of them
    assert min(counts.values()) > 1000 and overlap > 100, (counts, overlap)


def _search(env, start, goal, cfg, use_heuristic=True):
    stance, swing = start
    return StepSearch(kernel_scene(env), cfg, stance, swing, goal, None, use_heuristic,
                      time.perf_counter())


def _same(a, b):
    assert a.steps == b.steps
    assert a.cost == b.cost
    assert (a.reached_goal, a.expanded_nodes, a.budget_exhausted, a.reason) == (
        b.reached_goal, b.expanded_nodes, b.budget_exhausted, b.reason)


@pytest.mark.parametrize("seed", range(3))
@pytest.mark.parametrize("horizon,weight", [(3, 1.0), (4, 1.0), (None, 1.0), (4, 3.0),
                                            (None, 3.0)])
def test_compiled_search_equals_the_python_search(seed, horizon, weight):
    """The same steps, cost and expansions as StepSearch.run_reference, with the tables'
    bounds taken at queueing or when a child first comes to the top of the queue, to
    goals ahead, aside and behind (the full searches to them mostly end at the expansion
    budget: the best partial sequences), and with the first step's foothold excluded."""
    env = random_field(seed, 5, x_range=(-0.8, 1.4), y_range=(-0.9, 0.9))
    cfg = StepPlannerConfig(horizon_steps=horizon, heuristic_weight=weight,
                            max_expanded_nodes=1500, **SMALL)
    for goal in ((1.6, 0.3, 0.0), (-1.2, 0.8, 2.4), (0.4, -1.3, -1.2)):
        ref = _search(env, START, goal, cfg).run_reference()
        for lazy in (True, False):
            _same(_search(env, START, goal, cfg).run(lazy=lazy), ref)
        if ref.steps:
            s = _search(env, START, goal, cfg)
            first = ref.steps[0]
            s.excluded_first = np.array([[first.x_m, first.y_m, first.yaw_rad]])
            r = _search(env, START, goal, cfg)
            r.excluded_first = s.excluded_first
            out = s.run()
            _same(out, r.run_reference())
            assert not out.steps or (out.steps[0].x_m, out.steps[0].y_m) != (first.x_m,
                                                                              first.y_m)


@pytest.mark.parametrize("seed", range(3))
def test_compiled_search_is_as_cheap_as_the_python_uniform_cost_search(seed):
    """The compiled A* (and its uniform-cost search) find the cost of the Python
    uniform-cost search over the same lattice, to a horizon and to the goal."""
    for horizon, goal, env in ((3, (2.5, -0.4, 0.3), random_field(seed, 4)),
                               (None, (0.5, 0.1, 0.2), random_field(seed, 3, (0.8, 1.5)))):
        cfg = StepPlannerConfig(horizon_steps=horizon, max_expanded_nodes=30_000, **SMALL)
        ref = _search(env, START, goal, cfg, use_heuristic=False).run_reference()
        assert not ref.budget_exhausted and ref.steps
        a = _search(env, START, goal, cfg).run()
        d = _search(env, START, goal, cfg, use_heuristic=False).run()
        assert a.cost == pytest.approx(ref.cost, abs=1e-9)
        assert d.cost == pytest.approx(ref.cost, abs=1e-9)
        assert a.reached_goal == ref.reached_goal == (horizon is None)
        assert a.expanded_nodes < ref.expanded_nodes


def test_compiled_search_keeps_the_expansion_budget_and_its_best_partial():
    env = random_field(3, 6)
    cfg = StepPlannerConfig(max_expanded_nodes=300, **SMALL)
    ref = _search(env, START, (4.0, 0.0, 0.0), cfg).run_reference()
    got = _search(env, START, (4.0, 0.0, 0.0), cfg).run()
    assert got.budget_exhausted and "300 expansions" in got.reason
    _same(got, ref)


def test_compiled_search_reports_a_walled_in_start_as_the_python_search():
    """Tall boxes in a ring close around the feet: no step is valid, the queue runs empty."""
    walls = [box_obstacle(f"w{k}", [0.43 * math.cos(a), 0.43 * math.sin(a), 0.4],
                          [0.3, 0.3, 0.8], a)
             for k, a in enumerate(np.linspace(0, 2 * math.pi, 12, endpoint=False))]
    env = EnvironmentModel(walls)
    cfg = StepPlannerConfig(**SMALL)
    ref = _search(env, START, (1.5, 0.0, 0.0), cfg).run_reference()
    got = _search(env, START, (1.5, 0.0, 0.0), cfg).run()
    assert not got.reached_goal and not got.steps and "no step sequence" in got.reason
    _same(got, ref)
