"""The executed motion: replanning once per step, footstep modifications, fading out."""

import numpy as np
import pytest

from lola.planning import step_source
from lola.planning.ideal_motion import plan_ideal_motion
from lola.planning.motion import (
    FootstepModification,
    PlannedMotion,
    adapted_sample,
    landed_foothold,
    replan_at_step,
)
from lola.robot.parameters import REACHABLE_A, REACHABLE_B


def _plan(n=8):
    p = step_source.walk_in_place(n)
    return PlannedMotion(plan_ideal_motion(p), 0, p.steps)


def test_replanning_continues_the_com_and_keeps_the_schedule():
    plan = _plan()
    t = float(plan.motion.step_start_times_s[1])
    new = replan_at_step(plan, None, t, horizon_steps=4)
    assert new.first_step_index == 1 and new.plan_id == plan.plan_id + 1
    for dt in (0.0, 0.1, 0.4):
        a, b = plan.sample(t + dt), new.sample(t + dt)
        np.testing.assert_allclose(a.p_WCoM, b.p_WCoM, atol=5e-4)
        assert a.step_index == b.step_index == 1
    assert new.step_times(1)[0] == pytest.approx(t)


def test_a_new_plan_keeps_the_landing_compensation_of_the_foot_that_just_landed():
    """At a replanning (the touch-down of the step that ended) the prediction models must
    not forget that foot's landing compensation: it would jump to zero in one control
    cycle (measured: the observer's z estimate jumped by 18 mm and then diverged)."""
    from lola.stabilization.prediction.landing_compensation import landing_compensation_angles

    plan = _plan()
    t = float(plan.motion.step_start_times_s[1])  # step 0 has just touched down
    new = replan_at_step(plan, None, t, horizon_steps=4)
    landed = plan.all_steps[0].foot
    f = 0 if landed == "right" else 1
    assert new.prior_touchdowns_s[f] == pytest.approx(float(plan.motion.step_end_times_s[0]))
    assert new.prior_touchdowns_s[1 - f] == -np.inf
    phi = (0.2, 0.0)
    ts = t + np.array([0.0, 0.001, 0.5])
    old_th = landing_compensation_angles(plan.prediction_trajectories(), ts[:2], phi,
                                         (1.0, 0.0), 0.5)
    new_th = landing_compensation_angles(new.prediction_trajectories(), ts, phi, (1.0, 0.0),
                                         0.5)
    np.testing.assert_allclose(new_th[0, f], old_th[0, f], atol=1e-3)  # continuous
    assert new_th[0, f, 0] > 0.19 and new_th[0, 1 - f, 0] == 0.0
    assert new_th[2, f, 0] == pytest.approx(new_th[0, f, 0] * np.exp(-1.0), rel=0.02)

def test_modification_moves_only_the_swing_foot_after_lift_off():
    plan = _plan()
    start, lift, touch = plan.step_times(0)
    foot = plan.all_steps[0].foot
    mod = FootstepModification.blend(0, foot, lift, touch, np.zeros(2), np.zeros(2),
                                     np.zeros(2), np.array([0.2, 0.05]))
    before = adapted_sample(plan, mod, 0.5 * (start + lift))
    ideal = plan.sample(0.5 * (start + lift))
    np.testing.assert_allclose(before.feet[foot].p_WS, ideal.feet[foot].p_WS)
    at_touch = adapted_sample(plan, mod, touch)
    np.testing.assert_allclose(at_touch.feet[foot].p_WS[:2] - plan.sample(touch).feet[foot].p_WS[:2],
                               [0.2, 0.05], atol=1e-9)
    other = "left" if foot == "right" else "right"
    np.testing.assert_allclose(at_touch.feet[other].p_WS, plan.sample(touch).feet[other].p_WS)
    f = landed_foothold(plan, mod, 0)
    assert f.x_m == pytest.approx(plan.all_steps[0].x_m + 0.2)


def _first_step_modified(delta_L_W):
    """(plan, its first step's foot, a modification of that step by delta_L_W, the second
    step's start)."""
    plan = _plan()
    _, lift, touch = plan.step_times(0)
    foot = plan.all_steps[0].foot
    mod = FootstepModification.blend(0, foot, lift, touch, np.zeros(2), np.zeros(2),
                                     np.zeros(2), np.asarray(delta_L_W, dtype=float))
    return plan, foot, mod, float(plan.motion.step_start_times_s[1])


def test_after_a_modified_step_the_plan_starts_from_the_landed_foot_and_fades_back():
    plan, foot, mod, t1 = _first_step_modified([0.35, 0.0])
    new = replan_at_step(plan, mod, t1, horizon_steps=4)
    landed = new.motion.params.initial_right if foot == "right" else new.motion.params.initial_left
    assert landed.x_m == pytest.approx(plan.all_steps[0].x_m + 0.35)
    # The adapted sample of the old plan and the new plan agree on the landed foot.
    np.testing.assert_allclose(new.sample(t1).feet[foot].p_WS[:2],
                               adapted_sample(plan, mod, t1).feet[foot].p_WS[:2], atol=1e-9)
    # The next step (other foot, ideally back in place) is pulled into reach of the landed
    # foot: inside the seven inequalities in the stance frame.
    nxt = new.motion.params.steps[0]
    rel = np.array([nxt.x_m - landed.x_m, nxt.y_m - landed.y_m])
    rel[1] *= 1.0 if nxt.foot == "left" else -1.0
    assert np.all(REACHABLE_A @ rel <= REACHABLE_B + 1e-9)
    assert nxt.x_m > plan.all_steps[1].x_m + 0.1  # moved toward the landed foot
    # Two steps later the feet are back at their ideal in-place positions.
    for k in (2, 3):
        t = float(new.motion.step_start_times_s[k - 1])
        new = replan_at_step(new, None, t, horizon_steps=4)
    assert new.motion.params.steps[0].x_m == pytest.approx(plan.all_steps[3].x_m, abs=1e-9)


def test_with_shift_remaining_the_plan_continues_beside_the_landed_foot():
    plan, _, mod, t1 = _first_step_modified([0.2, 0.03])
    new = replan_at_step(plan, mod, t1, horizon_steps=4, shift_remaining=True)
    for g in range(1, len(plan.all_steps)):  # every later foothold moved with the step
        assert new.all_steps[g].x_m == pytest.approx(plan.all_steps[g].x_m + 0.2)
        assert new.all_steps[g].y_m == pytest.approx(plan.all_steps[g].y_m + 0.03)
    assert new.all_steps[0].x_m == plan.all_steps[0].x_m  # the plan's record is ideal
    # no modification: nothing moves
    same = replan_at_step(plan, None, t1, horizon_steps=4, shift_remaining=True)
    assert [s.x_m for s in same.all_steps] == [s.x_m for s in plan.all_steps]


def test_a_modifications_peak_acceleration_is_the_minimum_jerk_peak():
    """From rest, the blend to delta over T is a minimum-jerk move: its largest
    acceleration is 10 / sqrt(3) |delta| / T^2 (at 0.211 T), independent of the code's
    quintic."""
    delta = np.array([0.3, 0.4])
    for T in (0.07, 0.5):
        m = FootstepModification.blend(3, "right", 1.0, 1.0 + T, np.zeros(2), np.zeros(2),
                                       np.zeros(2), delta)
        expected = 10.0 / np.sqrt(3.0) * 0.5 / T ** 2
        assert m.peak_acceleration_m_per_s2(201) == pytest.approx(expected, rel=1e-3)
        assert m.peak_acceleration_m_per_s2() == pytest.approx(expected, rel=5e-3)
