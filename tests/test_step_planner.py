"""Tests of the A* step planner (lola.planning.step_planner, paper 4.3).

The search is compared with a uniform-cost search over the same lattice; the checks of a
single step (surface pose, R_A*'s lower leg, the swing over obstacles) with geometry
computed here; whole plans with the step limits of lola.planning.step_source and the
obstacles' footprints.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from lola.geometry.polygon import ConvexPolygon
from lola.planning.step_planner import (
    StepPlannerConfig,
    dijkstra_footsteps,
    evaluate_steps,
    lattice_foot_travel_m,
    max_foot_travel_m,
    plan_footsteps,
    step_lattice,
)
from lola.planning.step_source import step_violations
from lola.planning.types import Footstep
from lola.robot import parameters as lp
from lola.world.environment import EnvironmentModel, SteppableSurface, box_obstacle

from planner_fixtures import SMALL, START, random_field


def outline(f: Footstep) -> ConvexPolygon:
    c, s = math.cos(f.yaw_rad), math.sin(f.yaw_rad)
    return ConvexPolygon(lp.FOOT_OUTLINE_M @ np.array([[c, s], [-s, c]]) + [f.x_m, f.y_m])


def box_footprint(center, size, yaw) -> ConvexPolygon:
    c, s = math.cos(yaw), math.sin(yaw)
    hx, hy = size[0] / 2, size[1] / 2
    local = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
    return ConvexPolygon(local @ np.array([[c, s], [-s, c]]) + center[:2])


def check_sequence(start, steps):
    """Feet alternate and each step is inside the reachable area of the stance foot."""
    feet = {start[0].foot: start[0], start[1].foot: start[1]}
    prev = start[0].foot
    for k, st in enumerate(steps):
        assert st.foot != prev, f"step {k}: feet do not alternate"
        stance = feet[prev]
        assert not step_violations(stance, st), (k, step_violations(stance, st))
        feet[st.foot] = st
        prev = st.foot
    return feet


# --- the lattice and the travel bounds --------------------------------------------------


def test_lattice_steps_are_inside_the_reachable_area_also_when_snapped():
    cfg = StepPlannerConfig()
    lat = step_lattice(cfg)
    assert len(lat) > 20
    stance = Footstep("right", 0.0, 0.0)
    rng = np.random.default_rng(0)
    for x, y, dyaw in lat:
        for ex, ey in rng.uniform(-cfg.grid_m, cfg.grid_m, (4, 2)):
            assert not step_violations(stance, Footstep("left", x + ex, y + ey, 0.0, dyaw))


def test_travel_bounds_exceed_every_sampled_step_pair():
    """The heuristic's premise: no foot moves farther in one step than the bound (sampled
    independently: random points of the reachable area and random yaws)."""
    rng = np.random.default_rng(1)
    bound = max_foot_travel_m()
    lat = step_lattice(StepPlannerConfig())
    lat_bound = lattice_foot_travel_m(lat)
    worst = worst_lat = 0.0
    for _ in range(4000):
        a = [rng.uniform(-0.2, 0.4), rng.uniform(0.16, 0.4), rng.uniform(-0.35, 0.35)]
        b = [rng.uniform(-0.2, 0.4), rng.uniform(0.16, 0.4), rng.uniform(-0.35, 0.35)]
        if (np.any(lp.REACHABLE_A @ a[:2] > lp.REACHABLE_B)
                or np.any(lp.REACHABLE_A @ b[:2] > lp.REACHABLE_B)):
            continue
        old = Footstep("right", 0.0, 0.0)
        st = Footstep("left", a[0], a[1], 0.0, a[2])
        c, s = math.cos(a[2]), math.sin(a[2])
        new = (a[0] + c * b[0] + s * b[1], a[1] + s * b[0] - c * b[1])
        worst = max(worst, math.hypot(*new))
        i, j = rng.integers(len(lat), size=2)
        c, s = math.cos(lat[i, 2]), math.sin(lat[i, 2])
        new = (lat[i, 0] + c * lat[j, 0] + s * lat[j, 1], lat[i, 1] + s * lat[j, 0] - c * lat[j, 1])
        worst_lat = max(worst_lat, math.hypot(*new))
        assert st is not None
    assert worst <= bound + 1e-9
    assert worst_lat <= lat_bound + 1e-9
    assert worst > 0.8 * bound  # the samples reach near the bound: it is not vacuous


# --- A* against the uniform-cost search -------------------------------------------------


@pytest.mark.parametrize("seed", range(4))
def test_astar_cost_equals_uniform_cost_search_at_a_horizon(seed):
    env = random_field(seed, 4)
    cfg = StepPlannerConfig(horizon_steps=3, **SMALL)
    for goal in ((3.0, 0.3, 0.0), (2.5, -0.4, 0.3)):
        a = plan_footsteps(env, START, goal, cfg)
        d = dijkstra_footsteps(env, START, goal, cfg)
        assert len(a.steps) == 3 and not a.budget_exhausted
        assert a.cost == pytest.approx(d.cost, abs=1e-9)
        assert a.expanded_nodes <= d.expanded_nodes
        check_sequence(START, a.steps)


@pytest.mark.parametrize("seed", range(3))
def test_astar_cost_equals_uniform_cost_search_turning_to_a_goal_aside(seed):
    """Goals aside and behind, where the feet must turn: the A* stays exact, and the
    direction-aware progress bound (lola.planning.step_planner_bound) spares most of the
    uniform-cost search's expansions toward a goal 45 degrees aside (the straight-line
    bound alone expanded 71 % of them there)."""
    env = random_field(seed, 3, x_range=(-0.8, 0.8), y_range=(0.3, 1.2))
    cfg = StepPlannerConfig(horizon_steps=4, **SMALL)
    for goal in ((0.5, 3.0, 1.57), (-2.5, 1.5, 2.5), (2.0, -2.0, -0.8)):
        a = plan_footsteps(env, START, goal, cfg)
        d = dijkstra_footsteps(env, START, goal, cfg)
        assert len(a.steps) == 4 and not a.budget_exhausted
        assert a.cost == pytest.approx(d.cost, abs=1e-9), goal
        check_sequence(START, a.steps)
    assert a.expanded_nodes < 0.2 * d.expanded_nodes, (a.expanded_nodes, d.expanded_nodes)


@pytest.mark.parametrize("boxes", [
    [("low", [0.3, 0.1, 0.04], [0.1, 0.2, 0.08], 0.0)],
    [("tall", [0.35, -0.35, 0.3], [0.2, 0.3, 0.6], 0.3)],
])
def test_astar_cost_equals_uniform_cost_search_to_the_goal(boxes):
    env = EnvironmentModel([box_obstacle(n, c, sz, yaw) for n, c, sz, yaw in boxes])
    cfg = StepPlannerConfig(max_expanded_nodes=30_000, **SMALL)
    goal = (0.5, 0.05, 0.0)
    a = plan_footsteps(env, START, goal, cfg)
    d = dijkstra_footsteps(env, START, goal, cfg)
    assert a.reached_goal and d.reached_goal, (a.reason, d.reason)
    assert a.cost == pytest.approx(d.cost, abs=1e-9)
    assert a.expanded_nodes < d.expanded_nodes


def test_plan_reaches_the_goal_side_by_side_and_clear_of_the_boxes():
    boxes = [([0.8, 0.35, 0.3], [0.3, 0.3, 0.6], 0.3),  # tall, beside the way
             ([1.2, 0.0, 0.04], [0.04, 1.2, 0.08], 0.0)]  # a low bar across it
    env = EnvironmentModel()
    for k, (c, sz, yaw) in enumerate(boxes):
        env.add_obstacle(box_obstacle(k, c, sz, yaw))
    goal = (1.8, 0.1, math.radians(20.0))
    plan = plan_footsteps(env, START, goal, StepPlannerConfig(heuristic_weight=3.0))
    assert plan.reached_goal, plan.reason
    over = [st for st in plan.steps if st.swing_height_m is not None]
    assert over and all(st.swing_height_m >= 0.08 + 0.05 - 1e-9 for st in over)
    feet = check_sequence(START, plan.steps)
    mid = 0.5 * (feet["right"].xy + feet["left"].xy)
    assert np.hypot(*(mid - goal[:2])) <= 0.05
    for f in feet.values():
        assert abs(math.remainder(f.yaw_rad - goal[2], 2 * math.pi)) <= math.radians(10.0)
    for st in plan.steps:
        for c, sz, yaw in boxes:
            inter = outline(st).intersection(box_footprint(np.array(c), sz, yaw))
            assert inter is None or inter.area < 1e-9, st


def test_the_package_api_plans_the_whole_way_with_the_defaults():
    """The issue's call: lola.planning.plan_footsteps(E, (right, left), goal, None)."""
    import lola.planning

    start = (Footstep("right", 0.0, -0.1), Footstep("left", 0.0, 0.1))
    plan = lola.planning.plan_footsteps(EnvironmentModel(), start, (1.5, 0.0, 0.0), None)
    assert isinstance(plan, lola.planning.FootstepPlan) and plan.reached_goal, plan.reason
    assert [s.foot for s in plan.steps] == ["left", "right"] * (len(plan.steps) // 2) + (
        ["left"] if len(plan.steps) % 2 else [])
    feet = check_sequence(start, plan.steps)
    mid = 0.5 * (feet["right"].xy + feet["left"].xy)
    assert np.hypot(mid[0] - 1.5, mid[1]) <= 0.05
    assert plan.expanded_nodes > 0 and plan.cost > 0.0


def test_budget_gives_the_best_partial_sequence():
    cfg = StepPlannerConfig(time_budget_s=1e-4)
    plan = plan_footsteps(random_field(3, 6), START, (4.0, 0.0, 0.0), cfg)
    assert plan.budget_exhausted and not plan.reached_goal
    assert "budget" in plan.reason
    check_sequence(START, plan.steps)


# --- the checks of one step -------------------------------------------------------------


def test_foothold_on_a_platform_takes_its_height_and_half_on_is_invalid():
    top = 0.10
    corners = np.array([[0.3, -0.5, top], [0.9, -0.5, top], [0.9, 0.5, top], [0.3, 0.5, top]])
    env = EnvironmentModel(surfaces=[SteppableSurface("platform", corners)])
    stance, swing = START
    ev = evaluate_steps(env, stance, swing, [[0.5, 0.09, 0.0], [0.30, 0.09, 0.0],
                                             [0.05, 0.09, 0.0]])
    assert ev.valid.tolist() == [True, False, True]
    assert ev.z_m[0] == pytest.approx(top) and ev.z_m[2] == pytest.approx(0.0)
    # stepping up: the default apex above the higher end clears the platform's edge
    assert math.isnan(ev.swing_height_m[0])


def test_foothold_on_a_tilted_surface_takes_the_plane_height():
    n = np.array([0.0, -0.1, 1.0]) / math.sqrt(1.01)  # rises toward +y by 0.1 per metre
    corners = np.array([[0.2, -0.6, 0.0], [1.0, -0.6, 0.0], [1.0, 0.6, 0.12],
                        [0.2, 0.6, 0.12]]) + [0.0, 0.0, 0.06]
    env = EnvironmentModel(surfaces=[SteppableSurface("ramp", corners, n)])
    ev = evaluate_steps(env, START[0], START[1], [[0.6, 0.2, 0.0]])
    assert ev.valid[0]
    assert ev.z_m[0] == pytest.approx(0.06 + 0.1 * (0.2 + 0.6))


def test_swing_over_a_low_bar_raises_the_apex_and_a_wall_is_not_stepped_over():
    stance = Footstep("right", 0.0, -0.09)
    swing = Footstep("left", -0.30, 0.09)
    step = [[0.30, 0.09, 0.0]]
    for height, ok in ((0.10, True), (0.30, False)):
        env = EnvironmentModel([box_obstacle("bar", [0.0, 0.12, height / 2],
                                             [0.04, 0.2, height])])
        ev = evaluate_steps(env, stance, swing, step)
        assert bool(ev.valid[0]) is ok
        if ok:
            assert ev.swing_height_m[0] == pytest.approx(height + 0.05)
            assert ev.step_time_s[0] > StepPlannerConfig().nominal_step_time_s
    ev = evaluate_steps(EnvironmentModel(), stance, swing, step)
    assert math.isnan(ev.swing_height_m[0])


def test_the_lower_leg_rotates_with_the_step():
    """The knee bends forward: with the hip above the ankle (a foothold beside the stance
    foot) the lower leg leans forward into a plate at shin height ahead of the foot; at the
    end of a long step the hip is behind, the lower leg steeper, and it clears the plate."""
    swing = Footstep("left", -0.2, 0.09)
    x_foot = 0.35
    env = EnvironmentModel([box_obstacle("plate", [x_foot + 0.22, 0.09, 0.42],
                                         [0.04, 0.3, 0.10])])
    long_step = evaluate_steps(env, Footstep("right", 0.0, -0.09), swing, [[x_foot, 0.09, 0.0]])
    upright = evaluate_steps(env, Footstep("right", x_foot, -0.09), swing, [[x_foot, 0.09, 0.0]])
    assert long_step.clearance_m[0] > upright.clearance_m[0] + 0.03
    assert long_step.valid[0] and not upright.valid[0]
    # without the plate both are valid: it is the lower leg, not the foot, that collides
    free = evaluate_steps(EnvironmentModel([box_obstacle("far", [3, 3, 0.1], [0.1, 0.1, 0.2])]),
                          Footstep("right", x_foot, -0.09), swing, [[x_foot, 0.09, 0.0]])
    assert free.valid[0]


def test_goal_inside_an_obstacle_is_reported_without_a_search():
    env = EnvironmentModel([box_obstacle("block", [2.0, 0.0, 0.3], [0.6, 0.6, 0.6])])
    plan = plan_footsteps(env, START, (2.0, 0.0, 0.0))
    assert not plan.reached_goal and plan.steps == () and plan.expanded_nodes == 0
    assert "cannot stand at the goal" in plan.reason


@pytest.mark.parametrize("start, goal, match", [
    ((Footstep("right", math.nan, 0.0), START[1]), (1.0, 0.0, 0.0), "not finite"),
    ((START[0], START[0]), (1.0, 0.0, 0.0), "one right and one left"),
    (START, (1.0, math.inf, 0.0), "finite"),
    (START, (1.0, 0.0), "three finite"),
])
def test_bad_input_is_a_clear_error(start, goal, match):
    with pytest.raises(ValueError, match=match):
        plan_footsteps(EnvironmentModel(), start, goal)


def test_config_is_validated():
    with pytest.raises(ValueError, match="heuristic_weight"):
        plan_footsteps(EnvironmentModel(), START, (1, 0, 0), StepPlannerConfig(heuristic_weight=0.5))
    with pytest.raises(ValueError, match="reachable area"):
        StepPlannerConfig(step_lengths_m=(0.9,)).validate()


def test_tall_obstacles_keep_the_tall_margin_and_low_ones_the_default():
    """R_A* (feet, lower legs) 0.08 m from a box: invalid with tall_margin_m 0.15 when the
    box is too high to step over (tall_height_m), valid when it is low (the default margin
    applies)."""
    stance = Footstep("right", 0.0, -0.09)
    swing = Footstep("left", 0.0, 0.09)
    cfg = StepPlannerConfig(tall_margin_m=0.15)
    foothold = np.array([[0.3, 0.09, 0.0]])
    for height, valid in ((0.8, False), (0.3, False), (0.1, True)):
        # the box's -x face 0.08 m ahead of the sole's toe (at x 0.3 + 0.17)
        env = EnvironmentModel([box_obstacle(0, [0.47 + 0.08 + 0.1, 0.09, height / 2],
                                             [0.2, 0.3, height])])
        ev = evaluate_steps(env, stance, swing, foothold, cfg)
        assert bool(ev.valid[0]) is valid, (height, ev.clearance_m[0])
        default = evaluate_steps(env, stance, swing, foothold, StepPlannerConfig())
        assert bool(default.valid[0])


def test_the_horizon_carrot_stops_at_a_corner_ahead():
    """The horizon aims at the path's point 1.8 m ahead, but not past a sharp corner that
    the straight line to it would cut, until the feet are within a step of the corner."""
    from types import SimpleNamespace

    from lola.planning.step_planner import horizon_carrot

    cfg = StepPlannerConfig(horizon_steps=6)
    corner = SimpleNamespace(points_xy=np.array([[0.0, 0.0], [1.0, -1.0], [3.0, -1.0]]))
    c, rest = horizon_carrot(corner, np.array([0.2, -0.2]), np.array([3.0, -1.0]), cfg)
    np.testing.assert_allclose(c, [1.0, -1.0])
    assert rest == pytest.approx(2.0)
    # within a step of the corner: the look-ahead point beyond it
    c, rest = horizon_carrot(corner, np.array([0.85, -0.85]), np.array([3.0, -1.0]), cfg)
    assert c[1] == pytest.approx(-1.0) and c[0] > 1.5
    # a gentle bend (10 degrees) is looked past
    bend = SimpleNamespace(points_xy=np.array([[0.0, 0.0], [1.0, 0.0],
                                               [3.0, -2.0 * np.tan(np.radians(10.0))]]))
    c, _ = horizon_carrot(bend, np.array([0.0, 0.0]), np.array([3.0, -0.35]), cfg)
    assert c[0] > 1.0


def test_heading_bound_is_below_the_uniform_cost_search_from_lattice_placed_feet():
    """The heading-aware bound (lola.planning.step_planner_bound.HeadingBound) of a pair of
    feet whose stance foot a lattice step placed never exceeds the value the uniform-cost
    search finds below it, toward goals all around (obstacles beside the way included);
    and it is not vacuous: within 10 % of that value on average."""
    import time

    from lola.planning.step_planner import StepSearch
    from lola.planning.step_planner_lattice import place_steps
    from lola.planning.step_planner_scene import kernel_scene

    rng = np.random.default_rng(3)
    H = 3
    cfg = StepPlannerConfig(horizon_steps=H, **SMALL)
    lat = step_lattice(cfg)
    ratios = []
    for trial in range(12):
        env = random_field(trial, 3, x_range=(-1.0, 1.0), y_range=(-1.0, 1.0))
        j = int(rng.integers(len(lat)))
        yaw0 = float(rng.uniform(-math.pi, math.pi))
        side = ("right", "left")[trial % 2]  # of the stance foot
        swing = Footstep("left" if side == "right" else "right", 0.0, 0.0, 0.0, yaw0)
        sx, sy, syaw = place_steps(np.array([0.0, 0.0, yaw0]),
                                   -1.0 if side == "right" else 1.0, lat[j:j + 1])[0]
        stance = Footstep(side, float(sx), float(sy), 0.0, float(syaw))
        a = float(rng.uniform(-math.pi, math.pi))
        goal = (4.0 * math.cos(a), 4.0 * math.sin(a), a)
        d = dijkstra_footsteps(env, (stance, swing), goal, cfg)
        if not d.steps:
            continue  # boxed in by the boxes
        assert not d.budget_exhausted and len(d.steps) == H
        s = StepSearch(kernel_scene(env), cfg, stance, swing, goal, None, True,
                       time.perf_counter())
        xy = np.array([[stance.x_m, stance.y_m]])
        mid = 0.5 * (xy + [swing.x_m, swing.y_m])
        r = np.hypot(*(mid[0] - s.carrot))
        b = s._heading_bound(xy, np.array([stance.yaw_rad]), mid, np.array([r]), side,
                             np.array([j]), H, np.inf)[0]
        assert math.isfinite(b)
        assert b <= d.cost + 1e-9, (trial, b, d.cost)
        ratios.append(b / d.cost)
    assert len(ratios) >= 8 and np.mean(ratios) > 0.9, ratios


@pytest.mark.parametrize("goal", [(4.0, 0.5, 0.0), (-1.0, 3.5, 2.0), (0.6, -0.3, -0.5)])
def test_compiled_values_equal_the_numpy_reference(goal):
    """lola.planning.step_planner_values.child_values against StepSearch's numpy methods
    (_h_goal, _bound, _to_go) at a node's lattice footholds, goal footprints included."""
    import time

    from lola.planning.step_planner import StepSearch
    from lola.planning.step_planner_scene import kernel_scene
    from lola.planning.step_planner_values import child_values

    env = random_field(1, 3)
    cfg = StepPlannerConfig(horizon_steps=4, **SMALL)
    stance, swing = START
    s = StepSearch(kernel_scene(env), cfg, stance, swing, goal, None, True,
                   time.perf_counter())
    cand, jl = s._candidates(s.root)
    gf = s.goal_feet["left"]
    cand = np.vstack([cand, [gf.x_m, gf.y_m, gf.yaw_rad]])  # a goal footprint step
    jl = np.append(jl, -1)
    here, here_yaw = s.pose[s.root][:2], float(s.pose[s.root][3])
    h_ref, steps_ref = s._h_goal(cand[:, :2], cand[:, 2], "left", here, here_yaw, "right")
    for steps_left in (0, 1, 3):
        h, steps, value = (np.empty(len(cand)) for _ in range(3))
        child_values(s.C, s.goal_arr, s.lattice, np.ascontiguousarray(cand), jl,
                     np.ascontiguousarray(here), here_yaw, 1, steps_left, steps_left == 0,
                     True, *s.gains_arrays, True, *s.heading_arrays, h, steps, value)
        np.testing.assert_allclose(h, h_ref, rtol=1e-12, atol=1e-12)
        np.testing.assert_array_equal(steps, steps_ref)
        if steps_left == 0:
            ref = s._to_go(cand[:, :2], here, h_ref, cand[:, 2], here_yaw)
        else:
            ref = s._bound(cand[:, :2], cand[:, 2], here, "left", h_ref, steps_ref,
                           steps_left, jl)
            # the compiled bound leaves the minimum with the goal bound to the caller
            value = np.where(steps_ref <= steps_left, np.minimum(h, value), value)
        np.testing.assert_allclose(value, ref, rtol=1e-9, atol=1e-9)
    mid = 0.5 * (cand[:, :2] + here)
    r = np.hypot(mid[:, 0] - s.carrot[0], mid[:, 1] - s.carrot[1])
    assert np.all(np.isfinite(s._heading_bound(cand[:, :2], cand[:, 2], mid, r, "left", jl,
                                               3, np.inf)) == (jl >= 0))


@pytest.mark.parametrize("seed", range(3))
def test_every_planned_step_passes_the_full_check(seed):
    """The search checks R_A* only at the nodes it takes from the queue; every step of its
    plans among many boxes passes evaluate_steps' full check from where the feet stood."""
    env = random_field(seed, 8, x_range=(0.2, 1.4), y_range=(-0.5, 0.5))
    cfg = StepPlannerConfig(horizon_steps=4, **SMALL)
    for goal in ((2.5, 0.0, 0.0), (1.0, 1.0, 1.0)):
        plan = plan_footsteps(env, START, goal, cfg)
        assert plan.steps and not plan.budget_exhausted
        feet = {START[0].foot: START[0], START[1].foot: START[1]}
        prev = START[0].foot
        for st in plan.steps:
            ev = evaluate_steps(env, feet[prev], feet[st.foot], [[st.x_m, st.y_m, st.yaw_rad]],
                                cfg)
            assert ev.valid[0] and ev.clearance_m[0] >= cfg.margin_m, st
            feet[st.foot] = st
            prev = st.foot


def test_the_budget_is_the_searchs_not_the_kernels_compilation(monkeypatch):
    """On a cold numba cache the kernels compile for seconds at the first plan: that comes
    before the budget's clock (compilation slowed to 1.2 s here, the budget 1 s)."""
    import time

    import lola.planning.step_planner as sp

    compile_kernels = sp.compile_kernels

    def slow_compile():
        time.sleep(1.2)
        compile_kernels()

    monkeypatch.setattr(sp, "KERNELS_READY", False)
    monkeypatch.setattr(sp, "compile_kernels", slow_compile)
    plan = plan_footsteps(EnvironmentModel(), (Footstep("right", 0.0, -0.1),
                                               Footstep("left", 0.0, 0.1)), (1.0, 0.0, 0.0),
                          StepPlannerConfig(time_budget_s=1.0))
    assert plan.reached_goal and not plan.budget_exhausted
