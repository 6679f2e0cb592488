"""Obstacles that move (scenario obstacles[i].moves): the path, its checks, the servoed body
in the plant, E following it, and the swing leg's avoidance of a post that moves into it."""

from pathlib import Path

import numpy as np
import pytest

from lola.world.environment import BoxObstacle, check_box_obstacle
from lola.world.obstacle_motion import ObstacleMove, center_at, check_moves, moving_until_s

SCENARIO = Path(__file__).parents[1] / "diagrams" / "moving_obstacle.yaml"


def test_the_path_blends_between_the_moves():
    moves = [ObstacleMove(1.0, [1.0, 0.0, 0.1], 0.5), ObstacleMove(2.0, [1.0, 2.0, 0.1], 1.0)]
    start = [0.0, 0.0, 0.1]
    np.testing.assert_allclose(center_at(start, moves, 0.5)[0], start)
    p, v = center_at(start, moves, 1.25)  # half way: the quintic's middle
    np.testing.assert_allclose(p, [0.5, 0.0, 0.1], atol=1e-12)
    assert v[0] == pytest.approx(1.875 / 0.5)  # 15/8 of the mean speed
    np.testing.assert_allclose(center_at(start, moves, 1.9), ([1.0, 0.0, 0.1], np.zeros(3)))
    np.testing.assert_allclose(center_at(start, moves, 9.0)[0], [1.0, 2.0, 0.1])
    assert moving_until_s(moves) == 3.0


@pytest.mark.parametrize("moves, field", [
    ([ObstacleMove(1.0, [1.0, 0.0, 0.2], 0.5)], "center_m must keep"),
    ([ObstacleMove(1.0, [1.0, 0.0, 0.1], 0.5), ObstacleMove(1.2, [0.0, 0.0, 0.1], 0.5)],
     "moves\\[1\\].time_s"),
    ([ObstacleMove(1.0, [1.0, 0.0, 0.1], 0.0)], "duration_s"),
    ([ObstacleMove(1.0, [1.0, float("nan"), 0.1], 0.5)], "center_m needs"),
])
def test_bad_moves_are_errors(moves, field):
    with pytest.raises(ValueError, match=field):
        check_moves([0.0, 0.0, 0.1], moves)
    with pytest.raises(ValueError, match=field):
        check_box_obstacle(BoxObstacle("b", [0.0, 0.0, 0.1], [0.1, 0.1, 0.2], 0.0, moves))


def test_a_malformed_move_in_a_scenario_names_its_field():
    from lola.scenario import ScenarioError, load_scenario

    with pytest.raises(ScenarioError, match=r"obstacles\[0\]: moves\[0\]\.center_m"):
        load_scenario(SCENARIO, text="{obstacles: [{name: post, center_m: [0.45, -0.3, 0.15],"
                                     " size_m: [0.1, 0.1, 0.3], moves: [{time_s: 2.7, "
                                     "center_m: [0.45, -0.2, 0.3]}]}]}")


@pytest.mark.slow
def test_the_plant_and_e_follow_the_path():
    """The post's body in the plant and its SSVs in E (the controller's environment port)
    are where the scenario's path has it, during and after the move; LOLA's positions come
    first in the plant."""
    from lola.diagram import build_walk_diagram
    from lola.experiment import start_simulator
    from lola.scenario import load_scenario

    scenario = load_scenario(SCENARIO)
    walk = build_walk_diagram(scenario)
    plant = walk.plant
    assert plant.GetJointByName("upper_body").position_start() == 0
    sim = start_simulator(walk)
    o = scenario.obstacles[0]
    known = walk.controller.diagram.GetSubsystemByName("known_environment")
    for t in (2.8, 3.2):
        sim.AdvanceTo(t)
        ctx = plant.GetMyContextFromRoot(sim.get_context())
        box = plant.GetBodyByName("post_box").EvalPoseInWorld(ctx).translation()
        expected, _ = center_at(o.center_m, o.moves, t)
        # the body's frame is W at the joints' zero: its offset is the centre's
        np.testing.assert_allclose(box[:2], expected[:2] - np.asarray(o.center_m[:2]),
                                   atol=3e-3)
        env = known.environment_at(known.GetMyContextFromRoot(sim.get_context()))
        pts = np.vstack([s.points_m for s in env.obstacle(0).ssvs])
        np.testing.assert_allclose(pts.mean(axis=0)[:2], expected[:2], atol=0.011)


@pytest.mark.slow
@pytest.mark.parametrize("avoid", [True, False])
def test_the_swing_foot_avoids_a_post_that_moves_into_its_path_only_with_the_avoidance(avoid):
    """diagrams/moving_obstacle.yaml: the post moves 1 cm into the right foot's swing path
    after the step has started; with the reactive avoidance no contact, without it a hit."""
    from lola.diagram import build_walk_diagram
    from lola.evaluation.walking import obstacle_report
    from lola.experiment import simulate
    from lola.scenario import load_scenario

    text = None if avoid else "{local_control: {collision_avoidance: {obstacles: false}}}"
    walk = build_walk_diagram(load_scenario(SCENARIO, text=text))
    simulate(walk, 3.6)
    report = obstacle_report(walk)
    if avoid:
        assert report["collisions"] == []
        assert report["min_obstacle_clearance_m"] > 0.005
    else:
        assert [c["body"] for c in report["collisions"]][:1] in (["right_toe"], ["right_foot"])
