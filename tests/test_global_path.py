"""The global path (lola.planning.global_path) against independent truth: distances to the
obstacles' rectangles computed here with plain numpy, the shortest path around a square with
clearance from its tangent lines, and a hand-made L-shaped path."""

import math
import subprocess
import sys
import time

import numpy as np
import pytest

from lola.planning.global_path import (
    GlobalPath,
    GlobalPathConfig,
    blocking_footprints,
    plan_global_path,
)
from lola.world.environment import EnvironmentModel, Obstacle, SteppableSurface, box_obstacle

#: Planning budget of the tests [s]: large enough that the iteration cap, not the clock,
#: ends the search on a loaded machine and in the first plan of a process (which loads
#: OMPL's libraries from a cold disk: 2.5 s seen in a new virtual environment).
SOLVE_TIME_S = 5.0


def rectangle_distance(points: np.ndarray, center_xy, size_xy, yaw_rad: float = 0.0
                       ) -> np.ndarray:
    """Distance [m] of points (n, 2) to a filled rectangle (0 inside)."""
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    d = np.asarray(points, float) - np.asarray(center_xy, float)
    local = np.column_stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]])
    excess = np.maximum(np.abs(local) - 0.5 * np.asarray(size_xy, float), 0.0)
    return np.hypot(excess[:, 0], excess[:, 1])


def resample(points: np.ndarray, step_m: float = 0.005) -> np.ndarray:
    """The polyline's points every <= step_m, vertices included."""
    out = [points[:1]]
    for a, b in zip(points[:-1], points[1:]):
        n = max(1, int(math.ceil(np.hypot(*(b - a)) / step_m)))
        out.append(a + (b - a) * (np.arange(1, n + 1) / n)[:, None])
    return np.vstack(out)


def polyline_length(points: np.ndarray) -> float:
    return float(np.sum(np.hypot(*np.diff(points, axis=0).T)))


def tall_box(obj_id, center_xy, size_xy, yaw_rad=0.0, height_m=1.0):
    return box_obstacle(obj_id, [center_xy[0], center_xy[1], height_m / 2],
                        [size_xy[0], size_xy[1], height_m], yaw_rad)


def config(**kw) -> GlobalPathConfig:
    return GlobalPathConfig(**{"solve_time_s": SOLVE_TIME_S, **kw})


def square_detour_length(side_m: float, clearance_m: float, half_span_m: float) -> float:
    """Shortest path from (-L, 0) to (L, 0) around the square [-h, h]^2 (h = side / 2) kept
    clearance_m away: tangent from the start to the circle of radius clearance_m around the
    corner (-h, h), the arc to the top, the top side, and the mirror image."""
    h, c, L = side_m / 2, clearance_m, half_span_m
    d = math.hypot(L - h, h)
    alpha = math.atan2(h, L - h) + math.asin(c / d)  # heading of the tangent line
    return 2.0 * (math.sqrt(d * d - c * c) + c * alpha) + side_m


def test_no_obstacles_gives_the_straight_segment():
    r = plan_global_path(EnvironmentModel(), [0.5, -1.0], (4.5, 2.0))
    assert r.solved and r.reason == ""
    np.testing.assert_array_equal(r.points_xy, [[0.5, -1.0], [4.5, 2.0]])
    assert r.length_m == pytest.approx(5.0, abs=1e-12)
    assert r.min_clearance_m == math.inf
    assert r.remaining_length_m([0.5, -1.0]) == pytest.approx(5.0)


def test_path_goes_through_the_gap_of_a_wall_and_keeps_the_clearance():
    # wall at x = 3 (0.2 m thick) with a gap for y in [1, 2]; the line y = 0 is blocked
    walls = [((3.0, -1.0), (0.2, 4.0)), ((3.0, 3.5), (0.2, 3.0))]
    env = EnvironmentModel([tall_box(f"wall{i}", c, s) for i, (c, s) in enumerate(walls)])
    cfg = config()
    r = plan_global_path(env, [0.0, 0.0], [6.0, 0.0], cfg)
    assert r.solved, r.reason
    pts = r.points_xy
    np.testing.assert_array_equal(pts[0], [0.0, 0.0])
    np.testing.assert_array_equal(pts[-1], [6.0, 0.0])
    dense = resample(pts)
    clearance = np.min([rectangle_distance(dense, c, s) for c, s in walls], axis=0)
    assert np.all(clearance >= cfg.clearance_m - 1e-6), float(clearance.min())
    assert r.min_clearance_m >= cfg.clearance_m - 1e-9
    assert r.min_clearance_m == pytest.approx(float(clearance.min()), abs=1e-3)
    # it crosses the wall's plane inside the gap, with the clearance on both sides
    i = np.flatnonzero(np.diff(np.sign(dense[:, 0] - 3.0)) != 0)
    y_cross = dense[i, 1]
    assert len(y_cross) >= 1 and np.all((y_cross > 1.3 - 1e-6) & (y_cross < 1.7 + 1e-6))
    assert r.length_m == pytest.approx(polyline_length(pts))
    # the shortest way through the gap: the two corners' clearance circles bound it
    assert r.length_m < 1.1 * 2.0 * math.hypot(2.9, 1.3 - 0.0)


def test_low_box_and_platform_do_not_block():
    low = box_obstacle("low", [2.0, 0.0, 0.05], [0.4, 1.0, 0.10])
    platform = SteppableSurface("platform", np.array(
        [[3.0, -0.5, 0.2], [3.6, -0.5, 0.2], [3.6, 0.5, 0.2], [3.0, 0.5, 0.2]]))
    env = EnvironmentModel([low], [platform])
    assert blocking_footprints(env, 0.15) == []
    r = plan_global_path(env, [0.0, 0.0], [5.0, 0.0])
    assert r.solved
    np.testing.assert_array_equal(r.points_xy, [[0.0, 0.0], [5.0, 0.0]])
    assert r.min_clearance_m == math.inf
    # the same box is blocking once the step-over height is below its top
    assert [i for i, _ in blocking_footprints(env, 0.05)] == ["low"]
    r2 = plan_global_path(env, [0.0, 0.0], [5.0, 0.0], config(max_step_over_height_m=0.05))
    assert r2.solved and len(r2.points_xy) > 2
    assert np.all(rectangle_distance(resample(r2.points_xy), (2.0, 0.0), (0.4, 1.0)) >= 0.3 - 1e-6)


def test_footprints_per_ssv_or_hull_and_all_ssvs_of_a_tall_obstacle():
    low = box_obstacle("a", [0.0, 0.0, 0.05], [1.0, 1.0, 0.1])   # top 0.10 m
    tall = box_obstacle("b", [2.0, 0.0, 0.5], [0.5, 0.5, 1.0])   # top 1.00 m
    ssvs = low.ssvs + tall.ssvs
    env = EnvironmentModel([Obstacle("mixed", ssvs, convex=False)])
    fp = blocking_footprints(env, 0.15)
    assert len(fp) == len(ssvs) and {i for i, _ in fp} == {"mixed"}
    # the low part's footprints block too: some polygon contains the low box's centre
    assert any(p.contains([0.0, 0.0]) for _, p in fp)
    env_hull = EnvironmentModel([Obstacle("hull", ssvs, convex=True)])
    (obj_id, hull), = blocking_footprints(env_hull, 0.15)
    assert obj_id == "hull" and hull.contains([1.0, 0.0])  # between the two boxes
    corners = np.array([[-0.5, -0.5], [0.5, -0.5], [2.25, -0.25], [2.25, 0.25], [0.5, 0.5],
                        [-0.5, 0.5]])  # the hull of the two squares, counter-clockwise
    x, y = corners.T
    area = 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))
    assert hull.area == pytest.approx(area, rel=1e-4)


def test_goal_or_start_in_an_obstacle_is_reported():
    env = EnvironmentModel([tall_box("box1", (3.0, 0.0), (1.0, 1.0))])
    r = plan_global_path(env, [0.0, 0.0], [3.0, 0.1])
    assert not r.solved
    assert "goal" in r.reason and "'box1'" in r.reason
    assert r.points_xy.shape == (0, 2) and r.length_m == math.inf
    assert r.distance_to_path_m([0.0, 0.0]) == math.inf
    assert r.remaining_length_m([0.0, 0.0]) == math.inf
    near = plan_global_path(env, [2.3, 0.0], [6.0, 0.0])  # 0.2 m from the box, < 0.3 m
    assert not near.solved and "start" in near.reason and "'box1'" in near.reason


def test_a_start_within_the_clearance_leaves_by_the_shortest_escape_first():
    """A robot 0.2 m from a box (clearance 0.3 m) with an escape allowed: the path first
    goes 0.1 m straight away from the box's nearest side (the shortest way to the
    clearance, by rectangle_distance here), then keeps the clearance to the goal; on the
    box itself, or with no room to get out, it is not solved."""
    env = EnvironmentModel([tall_box("box1", (3.0, 0.0), (1.0, 1.0))])
    cfg = GlobalPathConfig(solve_time_s=SOLVE_TIME_S, start_escape_m=0.3)
    r = plan_global_path(env, [3.0, -0.7], [3.0, -3.0], cfg)  # 0.2 m below the box
    assert r.solved, r.reason
    assert r.points_xy[0] == pytest.approx([3.0, -0.7])
    assert r.points_xy[1] == pytest.approx([3.0, -0.8], abs=0.006)  # straight down
    dense = resample(r.points_xy)
    d = rectangle_distance(dense, (3.0, 0.0), (1.0, 1.0))
    assert np.min(d) == pytest.approx(0.2, abs=1e-6)  # never closer than it started
    after = rectangle_distance(resample(r.points_xy[1:]), (3.0, 0.0), (1.0, 1.0))
    assert np.min(after) >= 0.3 - 1e-6  # from the escape point on: the clearance
    assert r.min_clearance_m == pytest.approx(0.2, abs=1e-6)
    # around the box, with the escape on its far side: the path still leaves first
    around = plan_global_path(env, [2.3, 0.0], [6.0, 0.0], cfg)
    assert around.solved and around.points_xy[1] == pytest.approx([2.2, 0.0], abs=0.006)
    assert np.min(rectangle_distance(resample(around.points_xy[1:]), (3.0, 0.0),
                                     (1.0, 1.0))) >= 0.3 - 1e-6
    inside = plan_global_path(env, [3.0, 0.2], [3.0, -3.0], cfg)
    assert not inside.solved and "inside" in inside.reason
    # between two boxes 0.4 m apart there is no point with 0.3 m of clearance nearby
    pinched = EnvironmentModel([tall_box("a", (3.0, 0.7), (1.0, 1.0)),
                                tall_box("b", (3.0, -0.7), (1.0, 1.0))])
    stuck = plan_global_path(pinched, [3.0, 0.0], [8.0, 0.0], cfg)
    assert not stuck.solved and "no way out within 0.30 m" in stuck.reason


def test_enclosed_goal_is_not_solved_within_bounded_time():
    n, radius = 12, 1.0
    ring = [tall_box(f"ring{k}", (2.0 + radius * math.cos(2 * math.pi * k / n),
                                  radius * math.sin(2 * math.pi * k / n)), (0.6, 0.6),
                     2 * math.pi * k / n) for k in range(n)]
    cfg = GlobalPathConfig()  # the default budget
    t0 = time.perf_counter()
    r = plan_global_path(EnvironmentModel(ring), [-2.0, 0.0], [2.0, 0.0], cfg)
    elapsed = time.perf_counter() - t0
    assert not r.solved and "no path found" in r.reason
    assert r.points_xy.shape == (0, 2)
    assert elapsed < cfg.solve_time_s + 0.5 and r.solve_time_s <= elapsed


def test_the_budget_is_the_searchs_not_the_footprints_preparation(monkeypatch):
    # a cold numba cache makes the footprints' first computation take seconds (4.6 s seen in
    # a fresh checkout): that time must not end the search before it began
    import lola.planning.global_path as gp

    real = gp.blocking_footprints

    def slow(*args, **kw):
        time.sleep(1.2)
        return real(*args, **kw)

    monkeypatch.setattr(gp, "blocking_footprints", slow)
    walls = [((3.0, -1.0), (0.2, 4.0)), ((3.0, 3.5), (0.2, 3.0))]
    env = EnvironmentModel([tall_box(f"wall{i}", c, s) for i, (c, s) in enumerate(walls)])
    r = gp.plan_global_path(env, [0.0, 0.0], [6.0, 0.0], config(solve_time_s=1.0))
    assert r.solved, r.reason
    assert r.solve_time_s >= 1.2


def test_same_inputs_give_the_same_path():
    env = EnvironmentModel([tall_box("b0", (2.0, 0.1), (0.8, 0.8)),
                            tall_box("b1", (3.5, -0.6), (0.6, 1.2), 0.4)])
    first = plan_global_path(env, [0.0, 0.0], [5.0, 0.0], config())
    second = plan_global_path(env, [0.0, 0.0], [5.0, 0.0], config())
    assert first.solved and len(first.points_xy) > 2
    np.testing.assert_array_equal(first.points_xy, second.points_xy)
    other = plan_global_path(env, [0.0, 0.0], [5.0, 0.0], config(seed=7))
    assert other.solved and other.min_clearance_m >= 0.3 - 1e-9


def test_remaining_length_and_distance_on_an_l_shaped_path():
    path = GlobalPath(np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 1.0]]), True, "", 3.0,
                      math.inf, 0.0)
    cases = {  # query: (distance to the path, remaining length)
        (1.0, 0.5): (0.5, 0.5 + 1.0 + 1.0),
        (3.0, 0.5): (1.0, 1.0 + 0.5),
        (2.0, 2.0): (1.0, 1.0),
        (-1.0, 0.0): (1.0, 1.0 + 3.0),
        (2.5, -0.5): (math.sqrt(0.5), math.sqrt(0.5) + 1.0),
        (2.0, 0.25): (0.0, 0.75),
    }
    for xy, (dist, remaining) in cases.items():
        assert path.distance_to_path_m(xy) == pytest.approx(dist, abs=1e-12), xy
        assert path.remaining_length_m(np.array(xy)) == pytest.approx(remaining, abs=1e-12), xy
    with pytest.raises(ValueError):
        path.distance_to_path_m([np.nan, 0.0])


def test_length_around_a_square_is_near_the_shortest():
    side, half_span = 1.0, 3.0
    env = EnvironmentModel([tall_box("square", (0.0, 0.0), (side, side))])
    cfg = config()
    r = plan_global_path(env, [-half_span, 0.0], [half_span, 0.0], cfg)
    assert r.solved, r.reason
    optimum = square_detour_length(side, cfg.clearance_m, half_span)
    assert optimum < 2 * half_span + 0.5  # the formula itself: a short detour
    assert optimum * (1 - 1e-6) <= r.length_m <= 1.10 * optimum, (r.length_m, optimum)
    clearance = rectangle_distance(resample(r.points_xy), (0.0, 0.0), (side, side))
    assert clearance.min() >= cfg.clearance_m - 1e-6


def test_bad_inputs_raise_clear_errors():
    env = EnvironmentModel()
    with pytest.raises(ValueError, match="start_xy"):
        plan_global_path(env, [np.nan, 0.0], [1.0, 0.0])
    with pytest.raises(ValueError, match="goal_xy"):
        plan_global_path(env, [0.0, 0.0], [1.0, math.inf])
    with pytest.raises(ValueError, match="goal_xy"):
        plan_global_path(env, [0.0, 0.0], [1.0])
    with pytest.raises(ValueError, match="clearance_m"):
        GlobalPathConfig(clearance_m=-0.1)
    with pytest.raises(ValueError, match="solve_time_s"):
        GlobalPathConfig(solve_time_s=0.0)
    with pytest.raises(ValueError, match="seed"):
        GlobalPathConfig(seed=0)


def test_a_planning_process_prints_nothing():
    """No OMPL log lines while planning and no nanobind leak report at interpreter exit."""
    script = (
        "from lola.planning.global_path import plan_global_path\n"
        "from lola.world.environment import EnvironmentModel, box_obstacle\n"
        "env = EnvironmentModel([box_obstacle('b', [2.0, 0.0, 0.5], [0.6, 0.6, 1.0])])\n"
        "solved = plan_global_path(env, [0.0, 0.0], [4.0, 0.1])\n"
        "inside = plan_global_path(env, [0.0, 0.0], [2.0, 0.0])\n"
        "assert solved.solved and len(solved.points_xy) > 2 and not inside.solved\n"
    )
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 0, done.stderr
    assert done.stderr == "" and done.stdout == ""
