"""Step source: generated footholds respect LOLA's kinematic limits (paper Fig. 8) and
the requested motion; invalid requests raise."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lola.planning import step_source as ss
from lola.planning.types import Footstep, WalkingParameters
from lola.robot import parameters as lp


def _rel(stance: Footstep, new: Footstep):
    """Independent oracle: foothold in the stance frame with y toward the swing side."""
    R = np.array([[math.cos(stance.yaw_rad), -math.sin(stance.yaw_rad)],
                  [math.sin(stance.yaw_rad), math.cos(stance.yaw_rad)]])
    d = R.T @ (new.xy - stance.xy)
    dyaw = math.remainder(new.yaw_rad - stance.yaw_rad, 2 * math.pi)
    if stance.foot == "left":
        d[1] = -d[1]
    return d, dyaw


def _check_pattern(p: WalkingParameters):
    feet = {"right": p.initial_right, "left": p.initial_left}
    prev = None
    for st in p.steps:
        assert st.foot != prev
        stance = feet["left" if st.foot == "right" else "right"]
        d, dyaw = _rel(stance, st)
        assert np.all(lp.REACHABLE_A @ d <= lp.REACHABLE_B + 1e-9), (st, d)
        assert abs(dyaw) <= lp.MAX_STEP_YAW_RAD + 1e-9
        feet[st.foot] = st
        prev = st.foot
    return feet


PATTERNS = [
    ss.walk_in_place(5),
    ss.walk_in_place(4, 0.7, 0.22, first_foot="left"),
    ss.walk_straight(10, 0.3),
    ss.walk_straight(6, 0.38, half_first_step=False),
    ss.walk_straight(5, -0.2),
    ss.turn(math.pi / 2),
    ss.turn(-math.pi, n_steps=21),  # odd: the last step in place
    ss.side_step(3, 0.1, "left"),
    ss.side_step(2, 0.2, "right"),
]


@pytest.mark.parametrize("p", PATTERNS)
def test_generated_steps_satisfy_kinematic_limits(p):
    _check_pattern(p)
    assert all(st.step_time_s > 0 for st in p.steps)
    # validate_steps agrees
    ss.validate_steps(p.initial_right, p.initial_left, p.steps)


def test_standing_start_and_default_first_foot():
    p = ss.walk_straight(4, 0.3)
    assert p.initial_right.position.tolist() == [0.0, -0.09, 0.0]
    assert p.initial_left.position.tolist() == [0.0, 0.09, 0.0]
    assert p.steps[0].foot == "right"
    assert ss.walk_in_place(3).steps[0].foot == "right"
    assert ss.walk_straight(4, 0.3, first_foot="left").steps[0].foot == "left"


def test_walk_straight_lengths_and_closing_step():
    n, L = 8, 0.3
    p = ss.walk_straight(n, L)
    xs = [st.x_m for st in p.steps]
    assert xs[0] == pytest.approx(L / 2)
    np.testing.assert_allclose(np.diff(xs[:-1]), L)
    assert xs[-1] == pytest.approx(xs[-2])  # feet closed
    feet = _check_pattern(p)
    assert feet["left"].y_m - feet["right"].y_m == pytest.approx(0.18)
    full = ss.walk_straight(4, 0.3, half_first_step=False)
    assert full.steps[0].x_m == pytest.approx(0.3)


def test_walk_in_place_keeps_the_feet():
    p = ss.walk_in_place(4)
    for st in p.steps:
        init = p.initial_right if st.foot == "right" else p.initial_left
        np.testing.assert_allclose(st.position, init.position, atol=1e-12)


def test_walk_straight_follows_the_initial_heading():
    right, left = ss.standing_feet(0.18, 1.0, 2.0, math.radians(30))
    p = ss.walk_straight(6, 0.3, initial_right=right, initial_left=left)
    feet = _check_pattern(p)
    centre = 0.5 * (feet["right"].xy + feet["left"].xy)
    d = centre - np.array([1.0, 2.0])
    assert math.atan2(d[1], d[0]) == pytest.approx(math.radians(30))
    assert np.linalg.norm(d) == pytest.approx(0.15 + 4 * 0.3)


@pytest.mark.parametrize("angle", [math.pi / 2, -math.pi / 3, math.radians(15)])
def test_turn_rotates_the_feet_about_their_centre(angle):
    p = ss.turn(angle)
    feet = _check_pattern(p)
    n = len(p.steps)
    assert n == 2 * max(1, math.ceil(abs(angle) / lp.MAX_STEP_YAW_RAD - 1e-12))
    for f in feet.values():
        assert f.yaw_rad == pytest.approx(angle)
    centre = 0.5 * (feet["right"].xy + feet["left"].xy)
    np.testing.assert_allclose(centre, [0.0, 0.0], atol=1e-12)
    for st in p.steps:  # every foothold on the circle of radius width / 2
        assert np.linalg.norm(st.xy) == pytest.approx(0.10)
    assert p.steps[0].foot == ("left" if angle > 0 else "right")


@pytest.mark.parametrize("angle, n", [(math.pi / 2, None), (-math.pi / 2, 20),
                                      (math.pi, 21), (math.radians(15), None)])
def test_turn_never_turns_the_toes_toward_each_other(angle, n):
    """After every step the foot on the turning side is yawed at least as far as the other
    (toes apart or parallel), by at most MAX_STEP_YAW_RAD."""
    p = ss.turn(angle, n)
    feet = {"right": p.initial_right, "left": p.initial_left}
    opening = "left" if angle > 0 else "right"
    sign = 1.0 if angle > 0 else -1.0
    for st in p.steps:
        feet[st.foot] = st
        other = feet["right" if opening == "left" else "left"]
        spread = sign * (feet[opening].yaw_rad - other.yaw_rad)
        assert -1e-12 <= spread <= lp.MAX_STEP_YAW_RAD + 1e-12
    assert feet["right"].yaw_rad == pytest.approx(angle)
    assert feet["left"].yaw_rad == pytest.approx(angle)


def test_side_step_moves_the_body_sideways():
    n, dw = 3, 0.12
    for direction, sgn in (("left", 1.0), ("right", -1.0)):
        p = ss.side_step(n, dw, direction)
        feet = _check_pattern(p)
        assert len(p.steps) == 2 * n
        assert p.steps[0].foot == direction
        centre = 0.5 * (feet["right"].xy + feet["left"].xy)
        np.testing.assert_allclose(centre, [0.0, sgn * n * dw], atol=1e-12)
        assert feet["left"].y_m - feet["right"].y_m == pytest.approx(0.18)
        assert max(abs(st.y_m - o.y_m) for st, o in zip(p.steps[1:], p.steps)) == \
            pytest.approx(0.18 + dw)


def test_pattern_fields_pass_through():
    p = ss.walk_straight(4, 0.3, 0.7, double_support_ratio=0.25, com_height_m=0.85,
                         swing_height_m=0.07)
    assert (p.double_support_ratio, p.com_height_m, p.swing_height_m) == (0.25, 0.85, 0.07)
    assert all(st.step_time_s == 0.7 for st in p.steps)


@pytest.mark.parametrize("make", [
    lambda: ss.walk_straight(6, 0.45),  # too long for the reachable area
    lambda: ss.walk_straight(6, -0.3),  # too far backward
    lambda: ss.walk_straight(1, 0.3),  # no closing step
    lambda: ss.walk_straight(4, float("inf")),
    lambda: ss.walk_in_place(0),
    lambda: ss.walk_in_place(2.5),
    lambda: ss.walk_in_place(3, step_width_m=0.1),  # feet too close
    lambda: ss.walk_in_place(3, step_time_s=0.0),
    lambda: ss.walk_in_place(3, first_foot="middle"),
    lambda: ss.turn(math.pi, n_steps=4),  # 60 deg per step
    lambda: ss.turn(math.pi / 2, step_width_m=0.12),  # 18 deg per pair: heels overlap
    lambda: ss.turn(math.pi / 2, n_steps=8),  # 22.5 deg per pair
    lambda: ss.turn(math.pi / 2, first_foot="right"),  # would close first: toes in
    lambda: ss.turn(float("nan")),
    lambda: ss.side_step(2, 0.3),  # width 0.48 > 0.40
    lambda: ss.side_step(2, -0.1),
    lambda: ss.side_step(2, 0.1, "up"),
    lambda: ss.walk_straight(4, 0.3, initial_right=Footstep("right", 0.0, -0.09)),
])
def test_invalid_requests_raise(make):
    with pytest.raises(ValueError):
        make()


def test_validate_steps_rejects_hand_made_violations():
    right, left = ss.standing_feet()
    ok = Footstep("right", 0.2, -0.09)
    ss.validate_steps(right, left, [ok])
    bad = [
        [Footstep("right", 0.2, -0.09), Footstep("right", 0.4, -0.09)],  # same foot twice
        [Footstep("right", 0.0, 0.05)],  # crosses under the stance foot
        [Footstep("right", 0.1, -0.09, yaw_rad=math.radians(25))],  # yaw limit
        [Footstep("right", 0.1, -0.09, step_time_s=0.0)],
        [Footstep("left", 0.1, float("nan"))],
    ]
    for steps in bad:
        with pytest.raises(ValueError):
            ss.validate_steps(right, left, steps)
    # a rotated stance foot: the same relative step is valid in its own frame
    yaw = math.radians(90)
    r2, l2 = ss.standing_feet(0.18, yaw_rad=yaw)
    ss.validate_steps(r2, l2, [Footstep("right", r2.x_m, r2.y_m + 0.3, yaw_rad=yaw)])
    x, y, dyaw = ss.foothold_in_stance_frame(l2, Footstep("right", r2.x_m, r2.y_m + 0.3,
                                                          yaw_rad=yaw))
    assert (x, y, dyaw) == pytest.approx((0.3, 0.18, 0.0))
