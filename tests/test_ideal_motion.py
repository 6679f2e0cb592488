"""Ideal motion planning (paper 3.2): three-mass ZMP vs CoP reference, swing feet, CoM
boundary conditions, replanning continuity, gait phase, invalid input."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from lola.geometry.polygon import ConvexPolygon
from lola.planning import step_source as ss
from lola.planning.ideal_motion import (
    IdealMotionOptions,
    UpperBodyState,
    plan_ideal_motion,
)
from lola.planning.swing import heel_lift, swing_pitch, swing_trajectory
from lola.planning.three_mass import ThreeMassModel, track_zmp_lq
from lola.planning.types import Footstep, WalkingParameters, other_side
from lola.robot import parameters as lp

G = 9.81


def _stairs() -> WalkingParameters:
    """Straight walk up two 0.1 m stairs (steps 1-2 on the first, 3+ on the second)."""
    p = ss.walk_straight(8, 0.3)
    steps = [dataclasses.replace(s, z_m=0.1 * (i >= 1) + 0.1 * (i >= 3))
             for i, s in enumerate(p.steps)]
    return dataclasses.replace(p, steps=tuple(steps))


PATTERNS = {
    "straight": lambda: ss.walk_straight(8, 0.3),
    "in_place": lambda: ss.walk_in_place(5, 0.7),
    "turn": lambda: ss.turn(math.pi / 2),
    "side_step": lambda: ss.side_step(2, 0.1, "right"),
    "fast_short_ds": lambda: ss.walk_straight(6, 0.35, 0.6, double_support_ratio=0.1),
    "stairs": _stairs,
}

_CACHE: dict = {}


def _motion(name):
    if name not in _CACHE:
        _CACHE[name] = plan_ideal_motion(PATTERNS[name]())
    return _CACHE[name]


def _point_masses(motion, t):
    """Positions (3 masses, 3) from a sample: upper body recovered from the whole CoM."""
    s = motion.sample(t)
    m = motion.model
    off = np.array([0.0, 0.0, m.foot_mass_height_m])
    pf = [s.feet["right"].p_WS + off, s.feet["left"].p_WS + off]
    pb = (m.total_mass_kg * s.p_WCoM - m.foot_mass_kg * (pf[0] + pf[1])) / m.upper_body_mass_kg
    return np.array([pb, pf[0], pf[1]]), s


def _fd_zmp(motion, t, h=2e-3):
    """ZMP of the three point masses from finite differences of sampled trajectories, on
    the horizontal plane at the CoP reference height."""
    p_minus, _ = _point_masses(motion, t - h)
    p0, s = _point_masses(motion, t)
    p_plus, _ = _point_masses(motion, t + h)
    acc = (p_plus - 2.0 * p0 + p_minus) / h**2
    m = motion.model
    masses = np.array([m.upper_body_mass_kg, m.foot_mass_kg, m.foot_mass_kg])
    zp = s.p_WCoP_ref[2]
    fz = masses * (acc[:, 2] + G)
    num = (masses[:, None] * (p0[:, :2] * (acc[:, 2:3] + G) - (p0[:, 2:3] - zp) * acc[:, :2]))
    return num.sum(axis=0) / fz.sum(), s


def test_three_mass_lumping_from_segment_masses():
    sm = lp.SEGMENT_MASSES_KG
    per_side = ("hip_links", "thigh", "shank", "foot", "toe", "upper_arm", "forearm")
    total = sum(v * (2 if k in per_side else 1) for k, v in sm.items())
    model = ThreeMassModel.from_robot_parameters()
    assert model.total_mass_kg == pytest.approx(total)
    assert model.foot_mass_kg == pytest.approx(0.5 * sm["thigh"] + sm["shank"] + sm["foot"]
                                               + sm["toe"])
    assert 7.0 <= model.foot_mass_kg <= 8.5
    # upper-body height puts the standing whole CoM at the requested height
    zb = model.upper_body_height_offset_m(0.9)
    z_com = (model.upper_body_mass_kg * zb + 2 * model.foot_mass_kg * lp.ANKLE_HEIGHT_M) / total
    assert z_com == pytest.approx(0.9)
    with pytest.raises(ValueError):
        ThreeMassModel.from_robot_parameters({"thigh": 1.5})
    with pytest.raises(ValueError):
        ThreeMassModel.from_robot_parameters({"tail": 0.5})


def test_lq_recovers_a_known_lipm_trajectory():
    """Oracle: build the ZMP of a known smooth CoM motion, the LQ must reproduce it."""
    dt, z = 0.005, 1.0
    t = np.arange(0.0, 6.0 + 1e-9, dt)
    s = np.clip((t - 1.0) / 4.0, 0.0, 1.0)
    x = 0.5 * (10 * s**3 - 15 * s**4 + 6 * s**5)
    a = 0.5 * (60 * s - 180 * s**2 + 120 * s**3) / 16.0
    x2 = 0.1 * np.sin(2 * np.pi * s) ** 4  # second axis: zero-ended wiggle
    a2 = np.gradient(np.gradient(x2, dt), dt)
    ref = np.column_stack([x - z / G * a, x2 - z / G * a2])
    c0 = np.ones_like(t)
    c2 = -z / G * np.ones_like(t)
    s_final = np.zeros((3, 2))
    s_final[0, 0] = 0.5
    states, jerks = track_zmp_lq(c0, c2, ref, dt, np.zeros((3, 2)), s_final)
    assert np.max(np.abs(states[:, 0, 0] - x)) < 2e-4
    assert np.max(np.abs(states[:, 0, 1] - x2)) < 2e-4
    assert jerks.shape == (len(t) - 1, 2)


@pytest.mark.parametrize("name", list(PATTERNS))
def test_three_mass_zmp_follows_cop_reference(name):
    motion = _motion(name)
    rng = np.random.default_rng(0)
    ts = np.concatenate([
        rng.uniform(motion.t0_s + 0.01, motion.t_end_s - 0.01, 300),
        motion.step_liftoff_times_s, motion.step_end_times_s - 0.003,
    ])
    worst = 0.0
    for t in ts:
        zmp, s = _fd_zmp(motion, t)
        worst = max(worst, float(np.max(np.abs(zmp - s.p_WCoP_ref[:2]))))
    assert worst < 5e-3, f"{name}: finite-difference ZMP off the CoP reference by {worst} m"
    # the planner's own model ZMP on its grid is tighter still
    grid_err = np.max(np.abs(motion.zmp_W[:, :2] - motion.cop_ref_W[:, :2]))
    assert grid_err < 1e-3
    np.testing.assert_allclose(motion.zmp_of_three_mass_model(ts[:20])[:, :2],
                               [motion.sample(t).p_WCoP_ref[:2] for t in ts[:20]], atol=1e-3)


def _outline(p, yaw):
    c, s = math.cos(yaw), math.sin(yaw)
    return lp.FOOT_OUTLINE_M @ np.array([[c, -s], [s, c]]).T + p[:2]


@pytest.mark.parametrize("name", ["straight", "turn", "side_step"])
def test_cop_reference_inside_support_polygon(name):
    motion = _motion(name)
    for t in np.linspace(motion.t0_s, motion.t_end_s, 700):
        s = motion.sample(t)
        pts = []
        for side, f in s.feet.items():
            if f.in_contact:
                pts.append(_outline(f.p_WS, math.atan2(f.R_WS[1, 0], f.R_WS[0, 0])))
        poly = ConvexPolygon(np.vstack(pts))
        assert poly.signed_distance(s.p_WCoP_ref[:2]) < -0.005, (name, t, s.support)


def test_gait_phase_and_contacts_follow_the_schedule():
    p = ss.walk_straight(4, 0.3)
    motion = plan_ideal_motion(p)
    r = p.double_support_ratio
    starts = motion.step_start_times_s
    assert starts[0] == pytest.approx(1.0)  # standing phase
    np.testing.assert_allclose(np.diff(starts), [st.step_time_s for st in p.steps[:-1]])
    s = motion.sample(0.5)
    assert (s.support, s.step_index) == ("double", -1)
    for k, st in enumerate(p.steps):
        T = st.step_time_s
        s = motion.sample(starts[k] + 0.5 * r * T)
        assert (s.support, s.step_index) == ("double", k)
        assert s.phase == pytest.approx(0.5 * r)
        assert s.feet["right"].in_contact and s.feet["left"].in_contact
        s = motion.sample(starts[k] + (r + 0.5 * (1 - r)) * T)
        assert s.support == other_side(st.foot) and s.step_index == k
        assert not s.feet[st.foot].in_contact and s.feet[other_side(st.foot)].in_contact
        i_mid_swing = np.searchsorted(motion.times_s, starts[k] + 0.7 * T)
        assert not motion.feet[st.foot].in_contact[i_mid_swing]
    s = motion.sample(motion.t_end_s - 0.1)
    assert (s.support, s.step_index) == ("double", len(p.steps))


@pytest.mark.parametrize("name", ["straight", "turn", "stairs"])
def test_swing_foot_boundary_conditions_and_apex(name):
    motion = _motion(name)
    p = motion.params
    prev = {"right": p.initial_right, "left": p.initial_left}
    for k, st in enumerate(p.steps):
        t_lift, t_td = motion.step_liftoff_times_s[k], motion.step_end_times_s[k]
        a, b = prev[st.foot], st
        for t, fs in ((t_lift, a), (t_td, b)):
            f = motion.sample(t).feet[st.foot]
            np.testing.assert_allclose(f.p_WS, fs.position, atol=1e-9)
            yaw = math.atan2(f.R_WS[1, 0], f.R_WS[0, 0])
            assert abs((yaw - fs.yaw_rad + math.pi) % (2 * math.pi) - math.pi) < 1e-9
            np.testing.assert_allclose(f.v_WS, 0.0, atol=1e-9)
            np.testing.assert_allclose(f.w_WS, 0.0, atol=1e-9)
            np.testing.assert_allclose(f.R_WS[2], [0.0, 0.0, 1.0], atol=1e-12)  # flat
        # finite-difference velocity just inside the swing is small (zero at the ends)
        h = 1e-3
        v_fd = (motion.sample(t_lift + h).feet[st.foot].p_WS - a.position) / h
        assert np.max(np.abs(v_fd)) < 0.02
        # apex: dense sampling of the swing
        ts = np.linspace(t_lift, t_td, 400)
        z = np.array([motion.sample(t).feet[st.foot].p_WS[2] for t in ts])
        h_sw = p.swing_height_m if st.swing_height_m is None else st.swing_height_m
        assert z.max() == pytest.approx(max(a.z_m, b.z_m) + h_sw, abs=2e-4)
        # stance foot does not move
        other = other_side(st.foot)
        for t in ts[::40]:
            np.testing.assert_allclose(motion.sample(t).feet[other].p_WS,
                                       prev[other].position, atol=1e-12)
        prev[st.foot] = st


def test_swing_polynomials_directly():
    t = np.linspace(0.0, 0.6, 601)
    p, v, a, yaw, yr, ya = swing_trajectory(t, 0.0, 0.6, np.array([0.0, 0.1, 0.0, 0.0]),
                                            np.array([0.4, 0.12, 0.15, 0.3]), 0.05, 0.4)
    for arr in (v, a):
        np.testing.assert_allclose(arr[[0, -1]], 0.0, atol=1e-12)
    np.testing.assert_allclose(yr[[0, -1]], 0.0, atol=1e-12)
    np.testing.assert_allclose(p[-1], [0.4, 0.12, 0.15], atol=1e-12)
    assert p[:, 2].max() == pytest.approx(0.20, abs=1e-9)
    assert t[np.argmax(p[:, 2])] == pytest.approx(0.24, abs=2e-3)
    assert np.all(np.diff(p[:, 0]) >= 0.0)
    # continuity (C2) of z at the apex: derivatives from finite differences match
    dz = np.gradient(p[:, 2], t)
    assert np.max(np.abs(dz - v[:, 2])[1:-1]) < 2e-3
    assert yaw[-1] == pytest.approx(0.3)
    with pytest.raises(ValueError):
        swing_trajectory(t, 0.5, 0.5, np.zeros(4), np.zeros(4), 0.05)


def test_swing_apex_held():
    t = np.linspace(0.0, 0.6, 6001)
    a, b = np.array([0.0, 0.1, 0.0, 0.0]), np.array([0.4, 0.12, 0.1, 0.0])
    p, v, acc, *_ = swing_trajectory(t, 0.0, 0.6, a, b, 0.05, 0.5, 0.3)
    held = (t >= 0.6 * 0.35) & (t <= 0.6 * 0.65)
    np.testing.assert_allclose(p[held, 2], 0.15, atol=1e-12)  # the apex, held
    assert np.all(p[~held, 2] < 0.15)
    np.testing.assert_allclose(v[held, 2], 0.0, atol=1e-12)
    # C1 at the hold's ends: the finite-difference rate matches
    dz = np.gradient(p[:, 2], t)
    assert np.max(np.abs(dz - v[:, 2])[1:-1]) < 2e-3
    np.testing.assert_allclose(p[-1], b[:3], atol=1e-12)
    # no hold: the peak of before
    p0 = swing_trajectory(t, 0.0, 0.6, a, b, 0.05, 0.5)[0]
    np.testing.assert_array_equal(p0, swing_trajectory(t, 0.0, 0.6, a, b, 0.05, 0.5, 0.0)[0])
    with pytest.raises(ValueError, match="hold_share"):
        swing_trajectory(t, 0.0, 0.6, a, b, 0.05, 0.3, 0.6)


def test_swing_pitch_profile():
    t = np.linspace(0.0, 0.6, 601)
    th, thd = swing_pitch(t, 0.0, 0.6, 0.14, 0.4)
    np.testing.assert_allclose([th[0], th[-1], thd[0], thd[-1]], 0.0, atol=1e-12)
    assert th.max() == pytest.approx(0.14, abs=1e-12)
    assert t[np.argmax(th)] == pytest.approx(0.24, abs=2e-3)
    assert np.max(np.abs(np.gradient(th, t) - thd)[1:-1]) < 2e-3
    # w^2 (2 - w) of the height's profile w above the lift-off plane: never more than w,
    # and quadratic near the ground
    p = swing_trajectory(t, 0.0, 0.6, np.zeros(4), np.array([0.3, 0.0, 0.0, 0.0]), 0.05,
                         0.4)[0]
    w = p[:, 2] / 0.05
    np.testing.assert_allclose(th / 0.14, w * w * (2.0 - w), atol=1e-12)
    assert np.all(th / 0.14 <= w + 1e-12)


def test_swing_foot_pitch_in_the_plan():
    """The swing foot's orientation is R_z(yaw) R_y(pitch): flat on the ground, pitched
    toe down in the air, with a consistent angular velocity and no sole corner below the
    ground; a pitch that would put the toe into the ground is refused."""
    params = dataclasses.replace(ss.walk_straight(4, 0.3), swing_pitch_rad=math.radians(8))
    motion = plan_ideal_motion(params)
    corners = np.c_[lp.FOOT_OUTLINE_M, np.zeros(4)].T
    max_pitch, lowest = 0.0, math.inf
    for t in np.arange(motion.t0_s, motion.t_end_s, 0.004):
        a, b = motion.sample(t), motion.sample(t + 1e-6)
        for side in ("right", "left"):
            fa, fb = a.feet[side], b.feet[side]
            R = fa.R_WS
            np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
            pitch = math.asin(-R[2, 0])
            if fa.in_contact:
                assert abs(pitch) < 1e-12
            W = (fb.R_WS - R) / 1e-6 @ R.T
            np.testing.assert_allclose([W[2, 1], W[0, 2], W[1, 0]], fa.w_WS, atol=2e-3)
            max_pitch = max(max_pitch, pitch)
            lowest = min(lowest, float((fa.p_WS[:, None] + R @ corners)[2].min()))
    assert max_pitch == pytest.approx(math.radians(8), abs=1e-3)
    assert lowest > -1e-12
    with pytest.raises(ValueError, match="sole corner below the ground"):
        plan_ideal_motion(dataclasses.replace(params, swing_pitch_rad=math.radians(20)))


def test_heel_lift_pivots_the_swing_foot_about_its_toe_tip():
    """With the heel-first lift on a turning walk, the toe tip (front of the sole, toe_m
    ahead of the sole origin) follows the same path as without it: the foot pitches about
    the tip, it does not slide or sink; the extra pitch reaches its value after a fifth of
    the swing."""
    toe_m = lp.FOOT_LENGTH_M - lp.ANKLE_FROM_HEEL_M
    base = ss.turn(math.pi / 3)
    plain = plan_ideal_motion(base)
    lifted = plan_ideal_motion(dataclasses.replace(base, heel_lift_rad=math.radians(12)))
    tip = np.array([toe_m, 0.0, 0.0])
    largest_pitch, largest_offset = 0.0, 0.0
    for t in np.arange(plain.t0_s, plain.t_end_s, 0.003):
        a, b = plain.sample(t), lifted.sample(t)
        for side in ("right", "left"):
            fa, fb = a.feet[side], b.feet[side]
            np.testing.assert_allclose(fb.p_WS + fb.R_WS @ tip, fa.p_WS + fa.R_WS @ tip,
                                       atol=1e-6)
            largest_pitch = max(largest_pitch, math.asin(-fb.R_WS[2, 0]))
            largest_offset = max(largest_offset, float(np.linalg.norm(fb.p_WS - fa.p_WS)))
    assert largest_pitch == pytest.approx(math.radians(12), abs=2e-3)
    # the heel rises by toe_m sin(12 deg) at most, the origin moves no more than the chord
    assert largest_offset == pytest.approx(2 * toe_m * math.sin(math.radians(6)), rel=2e-2)
    with pytest.raises(ValueError, match="heel_lift_rad"):
        plan_ideal_motion(dataclasses.replace(base, heel_lift_rad=-0.1))


def test_heel_lift_rates_match_finite_differences():
    """heel_lift's offset, rate and acceleration and its pitch rate against central
    differences of its own sampled values, on a foot that turns as it swings."""
    t = np.linspace(0.0, 0.8, 80001)
    yaw, yaw_rate, yaw_acc = 0.5 * t ** 2, t, np.ones_like(t)
    p, v, a, phi, phid = heel_lift(t, 0.1, 0.7, math.radians(15), 0.17, yaw, yaw_rate, yaw_acc)
    dt = t[1] - t[0]
    np.testing.assert_allclose(np.gradient(p, dt, axis=0)[1:-1], v[1:-1], atol=1e-5)
    # (the jerk jumps where the quintics meet: central differences err by about jerk * dt / 4)
    np.testing.assert_allclose(np.gradient(v, dt, axis=0)[1:-1], a[1:-1], atol=1e-2)
    np.testing.assert_allclose(np.gradient(phi, dt)[1:-1], phid[1:-1], atol=1e-5)
    assert phi.max() == pytest.approx(math.radians(15)) and phi[0] == phi[-1] == 0.0
    assert t[np.argmax(phi)] == pytest.approx(0.1 + 0.2 * 0.6, abs=1e-3)


@pytest.mark.parametrize("name", ["straight", "turn", "side_step", "stairs"])
def test_com_ends_at_rest_over_final_feet(name):
    motion = _motion(name)
    s = motion.sample(motion.t_end_s)
    mid = 0.5 * (s.feet["right"].p_WS + s.feet["left"].p_WS)
    # The CoP reference point of each foot lies cop_offset_x_m ahead of its sole origin.
    off = motion.options.cop_offset_x_m
    ahead = np.mean([s.feet[f].R_WS[:, 0] for f in ("right", "left")], axis=0)
    np.testing.assert_allclose(s.p_WCoM[:2], mid[:2] + off * ahead[:2], atol=1e-3)
    assert s.p_WCoM[2] == pytest.approx(mid[2] + motion.params.com_height_m, abs=1e-6)
    assert np.linalg.norm(s.v_WCoM) < 1e-3
    # the final steps really were placed
    last = motion.params.steps[-1]
    np.testing.assert_allclose(s.feet[last.foot].p_WS, last.position, atol=1e-9)
    later = motion.sample(motion.t_end_s + 3.0)
    np.testing.assert_allclose(later.p_WCoM, s.p_WCoM, atol=1e-9)
    assert np.all(later.v_WCoM == 0.0) and later.step_index == len(motion.params.steps)
    assert later.phase == 1.0


def test_standing_start_at_rest():
    motion = _motion("straight")
    s = motion.sample(motion.t0_s)
    np.testing.assert_allclose(s.v_WCoM, 0.0, atol=1e-12)
    off = motion.options.cop_offset_x_m  # standing over the feet's CoP reference points
    np.testing.assert_allclose(s.p_WCoM[:2], [off, 0.0], atol=1e-12)
    early = motion.sample(motion.t0_s - 1.0)
    np.testing.assert_allclose(early.p_WCoM, s.p_WCoM)


def test_sampled_velocities_match_finite_differences():
    motion = _motion("turn")
    h = 1e-4
    for t in np.linspace(0.3, motion.t_end_s - 0.3, 150):
        a, s, b = motion.sample(t - h), motion.sample(t), motion.sample(t + h)
        np.testing.assert_allclose(s.v_WCoM, (b.p_WCoM - a.p_WCoM) / (2 * h), atol=2e-3)
        for side in ("right", "left"):
            fa, fs, fb = a.feet[side], s.feet[side], b.feet[side]
            np.testing.assert_allclose(fs.v_WS, (fb.p_WS - fa.p_WS) / (2 * h), atol=5e-3)
            dR = (fb.R_WS - fa.R_WS) / (2 * h) @ fs.R_WS.T  # skew(w)
            np.testing.assert_allclose(fs.w_WS[2], dR[1, 0], atol=5e-3)


def test_upper_body_yaw_follows_mean_foot_yaw():
    motion = _motion("turn")
    for t in np.linspace(0.0, motion.t_end_s, 200):
        s = motion.sample(t)
        yr = math.atan2(s.feet["right"].R_WS[1, 0], s.feet["right"].R_WS[0, 0])
        yl = math.atan2(s.feet["left"].R_WS[1, 0], s.feet["left"].R_WS[0, 0])
        mean = math.atan2(math.sin(yr) + math.sin(yl), math.cos(yr) + math.cos(yl))
        yb = math.atan2(s.R_WB[1, 0], s.R_WB[0, 0])
        assert abs(yb - mean) < 1e-6
        np.testing.assert_allclose(s.R_WB @ s.R_WB.T, np.eye(3), atol=1e-12)
        np.testing.assert_allclose(s.R_WB[2], [0, 0, 1], atol=1e-12)  # roll = pitch = 0
        assert s.w_WB[0] == 0.0 and s.w_WB[1] == 0.0
        assert s.w_WB[2] == pytest.approx(0.5 * (s.feet["right"].w_WS[2]
                                                 + s.feet["left"].w_WS[2]))
    end = motion.sample(motion.t_end_s)
    assert math.atan2(end.R_WB[1, 0], end.R_WB[0, 0]) == pytest.approx(math.pi / 2)


@pytest.mark.parametrize("given_acceleration", [True, False])
def test_replanning_mid_walk_is_continuous(given_acceleration):
    p = ss.walk_straight(12, 0.3)
    first = plan_ideal_motion(p)
    k = 4
    t_re = float(first.step_start_times_s[k])
    s_old = first.sample(t_re)
    feet = {side: Footstep(side, *s_old.feet[side].p_WS) for side in ("right", "left")}
    # a different future: longer steps from step k + 2 on, then stop
    new_steps = list(p.steps[k:k + 2])
    x = {st.foot: st.x_m for st in p.steps[:k + 2]}
    foot = other_side(new_steps[-1].foot)
    for j in range(5):
        x[foot] = x[other_side(foot)] + (0.35 if j < 4 else 0.0)
        new_steps.append(Footstep(foot, x[foot], -0.09 if foot == "right" else 0.09))
        foot = other_side(foot)
    params = WalkingParameters(feet["right"], feet["left"], tuple(new_steps))
    ss.validate_steps(params.initial_right, params.initial_left, params.steps)
    ub = first.upper_body_state(t_re)
    state = ub if given_acceleration else UpperBodyState(ub.p_xy, ub.v_xy)
    second = plan_ideal_motion(params, t0_s=t_re, initial_com_state=state)
    assert second.step_start_times_s[0] == pytest.approx(t_re)
    s_new = second.sample(t_re)
    np.testing.assert_allclose(s_new.p_WCoM, s_old.p_WCoM, atol=1e-9)
    np.testing.assert_allclose(s_new.v_WCoM, s_old.v_WCoM, atol=1e-9)
    np.testing.assert_allclose(s_new.p_WCoP_ref, s_old.p_WCoP_ref, atol=1e-9)
    # just after the switch the two plans still agree closely (same near future)
    for dt in (0.01, 0.05, 0.1):
        a, b = first.sample(t_re + dt), second.sample(t_re + dt)
        np.testing.assert_allclose(b.p_WCoM, a.p_WCoM, atol=1e-3)
        np.testing.assert_allclose(b.v_WCoM, a.v_WCoM, atol=2e-2)
    # the new plan is dynamically consistent from its first instant
    worst = max(np.max(np.abs(_fd_zmp(second, t)[0] - second.sample(t).p_WCoP_ref[:2]))
                for t in np.linspace(t_re + 0.003, second.t_end_s - 0.01, 250))
    assert worst < 5e-3
    # upper_body_state is consistent with the sampled whole-body CoM
    m = first.model
    t = t_re + 0.0123
    pts, s = _point_masses(first, t)
    np.testing.assert_allclose(first.upper_body_state(t).p_xy, pts[0, :2], atol=1e-6)
    assert m.total_mass_kg == pytest.approx(60.0)


def test_cop_reference_offsets_heel_to_toe():
    p = ss.walk_straight(4, 0.3)
    opts = IdealMotionOptions(cop_offset_x_m=0.03, cop_heel_to_toe_m=0.04)
    motion = plan_ideal_motion(p, options=opts)
    k = 1
    st = p.steps[k]
    stance = p.steps[k - 1]  # the foot placed by step k - 1 carries step k
    assert stance.foot == other_side(st.foot)
    s0 = motion.sample(motion.step_liftoff_times_s[k])
    s1 = motion.sample(motion.step_end_times_s[k] - 1e-9)
    assert s0.p_WCoP_ref[0] == pytest.approx(stance.x_m + 0.01, abs=1e-6)
    assert s1.p_WCoP_ref[0] == pytest.approx(stance.x_m + 0.05, abs=1e-6)
    assert s0.p_WCoP_ref[1] == pytest.approx(stance.y_m, abs=1e-9)
    worst = max(np.max(np.abs(_fd_zmp(motion, t)[0] - motion.sample(t).p_WCoP_ref[:2]))
                for t in np.linspace(0.01, motion.t_end_s - 0.01, 200))
    assert worst < 5e-3


def test_empty_pattern_stands_still():
    right, left = ss.standing_feet()
    motion = plan_ideal_motion(WalkingParameters(right, left, ()))
    for t in np.linspace(0.0, motion.t_end_s, 50):
        s = motion.sample(t)
        np.testing.assert_allclose(s.p_WCoM[:2], [motion.options.cop_offset_x_m, 0.0],
                                   atol=1e-9)
        assert s.support == "double"


def _params(**kw):
    base = ss.walk_straight(4, 0.3)
    return dataclasses.replace(base, **kw)


@pytest.mark.parametrize("make", [
    lambda: plan_ideal_motion(_params(double_support_ratio=0.0)),
    lambda: plan_ideal_motion(_params(double_support_ratio=1.0)),
    lambda: plan_ideal_motion(_params(com_height_m=-0.9)),
    lambda: plan_ideal_motion(_params(com_height_m=float("nan"))),
    lambda: plan_ideal_motion(_params(swing_height_m=-0.01)),
    lambda: plan_ideal_motion(_params(steps=(Footstep("middle", 0.1, 0.0),))),
    lambda: plan_ideal_motion(_params(steps=(Footstep("right", 0.1, -0.09, step_time_s=-1),))),
    lambda: plan_ideal_motion(_params(steps=(Footstep("right", 0.1, -0.09, step_time_s=0.02),))),
    lambda: plan_ideal_motion(_params(steps=(Footstep("right", float("nan"), -0.09),))),
    lambda: plan_ideal_motion(_params(initial_right=Footstep("left", 0.0, 0.09))),
    lambda: plan_ideal_motion(_params(), dt_s=0.0),
    lambda: plan_ideal_motion(_params(), initial_com_state=np.zeros(5)),
    lambda: plan_ideal_motion(_params(), initial_com_state=(np.zeros(2), np.full(2, np.nan))),
    lambda: plan_ideal_motion(_params(), options=IdealMotionOptions(final_shift_s=3.0)),
    lambda: plan_ideal_motion("not parameters"),
])
def test_invalid_input_raises(make):
    with pytest.raises(ValueError):
        make()


def test_start_weight_shift_makes_the_start_consistent(caplog):
    p = ss.walk_straight(4, 0.3)
    plain = plan_ideal_motion(p, options=IdealMotionOptions(consistent_start_stop=False))
    shifted = plan_ideal_motion(p)
    err = [np.max(np.abs(m.zmp_W[:, :2] - m.cop_ref_W[:, :2])) for m in (plain, shifted)]
    assert err[0] > 3e-3 > 1e-4 > err[1]
    # the shift goes toward the swing foot first (the CoM is pushed onto the stance foot)
    i = np.searchsorted(shifted.times_s, 0.5)
    assert shifted.cop_ref_W[i, 1] < -0.01  # right (swing) foot side
    # an impossible start is reported, not hidden
    with caplog.at_level("WARNING", logger="lola.planning.ideal_motion"):
        plan_ideal_motion(ss.walk_straight(4, 0.3, 0.5, double_support_ratio=0.05),
                          initial_phase_s=0.05)
    assert any("outside the feet" in r.message for r in caplog.records)
