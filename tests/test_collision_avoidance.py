"""Reactive self-collision avoidance of the swing foot (lola.control.collision_avoidance)
and the IK's leg-collision kinematics it uses.

Oracles: Drake point Jacobians (pair distance gradients), finite differences (the cost's
task-space gradient), the IK's own task values (task errors), the swing window's
definition (zero at lift-off and touch-down).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from pydrake.multibody.tree import JacobianWrtVariable

from lola.control import nullspace as ns
from lola.control.collision_avoidance import (
    CollisionAvoidanceConfig,
    SelfCollisionAvoidance,
    SwingPhase,
    swing_window,
)
from lola.control.inverse_kinematics import VelocityIK, VelocityIKConfig, settle, standing_target
from lola.planning.types import FootState
from lola.robot.model import standing_configuration
from lola.rotations import rpy_to_matrix

#: Joint limits on (they take precedence over the collision avoidance), the momentum and
#: posture terms off so that the runs isolate the collision avoidance.
OFF = dict(w_collision=0.0, w_momentum=0.0, w_posture=0.0)
ON = {**OFF, "w_collision": 3.0}


@pytest.fixture(scope="module")
def close_swing(plant):
    """Single support on the right foot; the left (swing) foot lifted 4 cm, 1 cm inside its
    nominal track and yawed 0.2 rad inward: the knees touch (thigh capsules). Returns
    (target, q settled on it with the collision avoidance off, its smallest leg
    distance)."""
    tgt = standing_target()
    p = np.array([0.05, 0.08, 0.04])
    tgt.feet["left"] = FootState(p, rpy_to_matrix([0.0, 0.0, -0.2]), np.zeros(3),
                                 np.zeros(3), False)
    tgt.p_WCoM[1] = -0.06  # over the stance foot
    ik = VelocityIK(plant, standing_configuration(plant, knee_bend_rad=0.5),
                    VelocityIKConfig(**OFF))
    assert settle(ik, tgt, 800, 0.005) < 1e-8
    return tgt, ik.q_desired, float(ik.leg_distances()[0].min())


def task_errors(ik: VelocityIK, target) -> dict:
    """Position error [m] of CoM and each sole, orientation error [rad] of the body and
    each sole, of the IK's q_d against ``target``."""
    pose = ik.task_pose()
    out = {"com": float(np.linalg.norm(pose["com"] - target.p_WCoM)),
           "body": _angle(pose["body"], target.R_WB)}
    for s in ("right", "left"):
        R, p = pose[s]
        out[s] = float(np.linalg.norm(p - target.feet[s].p_WS))
        out[s + "_rot"] = _angle(R, target.feet[s].R_WS)
    return out


def _angle(Ra, Rb) -> float:
    c = (np.trace(Ra @ Rb.T) - 1.0) / 2.0
    return math.acos(min(1.0, max(-1.0, c)))


def run_swing(plant, q0, target, ik_config, rca_config, t_s=(0.3, 0.6), dt=1e-3,
              swing=SwingPhase("left", 0.0, 1.0)):
    """IK with the swing foot's collision avoidance in front, on a static target over the
    times t_s of ``swing``. Returns (ik, avoidance, last modified target)."""
    ik = VelocityIK(plant, q0, ik_config)
    rca = SelfCollisionAvoidance(rca_config, ik)
    state = rca.initial_state()
    mod = target
    for t in np.arange(t_s[0], t_s[1], dt):
        state, mod = rca.update(state, target, swing, float(t), dt)
        ik.step(mod, dt)
    return ik, rca, mod


def test_pair_gradients_match_drake_point_jacobians(plant):
    ik = VelocityIK(plant)
    rng = np.random.default_rng(3)
    q = ik.q_desired
    q[7:] += rng.uniform(-0.2, 0.2, q.size - 7)
    ik.reset(q)
    d, _, _, nrm, st = ik.leg_distances()
    G = ik.leg_pair_gradients(np.arange(d.size))
    W = plant.world_frame()
    for k, (i, j) in enumerate(ik._ssv_pairs):
        J = []
        for ssv, s in ((i, st[k, 0]), (j, st[k, 1])):
            P = ik._ssv_points_B[ssv]
            frame = ik._ssv_frames[ik._ssv_body[ssv]]
            J.append(plant.CalcJacobianTranslationalVelocity(
                ik.context, JacobianWrtVariable.kV, frame, P[0] + s * (P[1] - P[0]), W, W))
        np.testing.assert_allclose(G[k], nrm[k] @ (J[0] - J[1]), atol=1e-12)


def test_task_gradient_matches_finite_differences(plant, close_swing):
    """dH/dx of the swing sole's lateral position and yaw: moving the sole target by a
    small step (and letting the IK follow with the other tasks held) changes H as the
    gradient predicts."""
    target, q0, _ = close_swing
    ik = VelocityIK(plant, q0, VelocityIKConfig(**OFF))
    act = ik.config.collision_activation_m
    H0 = ns.collision_cost(ik.leg_distances()[0], act)[0]
    grad, _ = ik.collision_task_gradient()
    assert H0 > 0.0
    for row, h in ((16, 1e-4), (14, 1e-3)):  # left sole y, left sole yaw
        dx = np.zeros(3)
        drpy = np.zeros(3)
        if row == 16:
            dx[1] = h
        else:
            drpy[2] = h
        ik2 = VelocityIK(plant, q0, VelocityIKConfig(**OFF))
        assert settle(ik2, _moved(target, dx, drpy), 200, 0.005) < 1e-9
        H1 = ns.collision_cost(ik2.leg_distances()[0], act)[0]
        assert (H1 - H0) / h == pytest.approx(grad[row], rel=0.05)


def _moved(target, dp, drpy):
    f = target.feet["left"]
    feet = dict(target.feet)
    feet["left"] = FootState(f.p_WS + dp, rpy_to_matrix(drpy) @ f.R_WS, f.v_WS, f.w_WS,
                             f.in_contact)
    from dataclasses import replace
    return replace(target, feet=feet)


def test_moves_close_legs_apart_with_small_task_errors(plant, close_swing):
    target, q0, d0 = close_swing
    assert d0 < 0.005  # the legs are close
    ik_on, rca, mod = run_swing(plant, q0, target, VelocityIKConfig(**ON),
                                CollisionAvoidanceConfig())
    ik_ns, _, _ = run_swing(plant, q0, target, VelocityIKConfig(**ON),
                            CollisionAvoidanceConfig(enabled=False))
    ik_off, _, _ = run_swing(plant, q0, target, VelocityIKConfig(**OFF),
                             CollisionAvoidanceConfig())
    d_on = float(ik_on.leg_distances()[0].min())
    d_ns = float(ik_ns.leg_distances()[0].min())
    d_off = float(ik_off.leg_distances()[0].min())
    assert d_off == pytest.approx(d0, abs=1e-6)
    assert d_ns > d0  # the IK's nullspace term alone helps a little ...
    assert d_on > d_ns + 0.005  # ... the swing foot's offset by more than 5 mm
    # The offset is bounded and only the swing foot is modified ...
    bound = np.asarray(CollisionAvoidanceConfig().max_offset)
    assert np.all(np.abs(rca.diagnostics.offset) <= np.linalg.norm(bound[:3]) + 1e-12)
    assert np.linalg.norm(mod.feet["left"].p_WS - target.feet["left"].p_WS) > 1e-3
    np.testing.assert_array_equal(mod.feet["right"].p_WS, target.feet["right"].p_WS)
    np.testing.assert_array_equal(mod.p_WCoM, target.p_WCoM)
    # ... and the IK tracks it: the other tasks on their targets, the swing foot on the
    # modified one.
    e = task_errors(ik_on, target)
    e_mod = task_errors(ik_on, mod)
    assert max(e["com"], e["right"]) < 1e-4
    assert max(e["body"], e["right_rot"]) < 1e-3
    assert e_mod["left"] < 1e-3 and e_mod["left_rot"] < 1e-2


def test_window_and_offset_are_zero_at_liftoff_and_touchdown(plant, close_swing):
    swing = SwingPhase("left", 1.0, 1.6)
    cfg = CollisionAvoidanceConfig()
    early = 1.6 - cfg.early_share * 0.6
    for t in (0.9, 1.0, 1.0 + 0.6 * cfg.delay_share, early, early + 0.03, 1.6, 1.7):
        w, dw = swing_window(swing, t, cfg)
        assert abs(w) < 1e-12 and abs(dw) < 1e-9
    w_mid, dw_mid = swing_window(swing, 1.3, cfg)
    assert w_mid == 1.0 and dw_mid == 0.0
    # Smooth: the window's rate matches its finite difference, and it is continuous.
    ts = np.linspace(0.99, 1.61, 3101)
    w = np.array([swing_window(swing, t, cfg)[0] for t in ts])
    dw = np.array([swing_window(swing, t, cfg)[1] for t in ts])
    assert np.max(np.abs(np.diff(w))) < 0.02
    np.testing.assert_allclose(np.gradient(w, ts)[5:-5], dw[5:-5], atol=0.05)
    # Through a whole swing on the close target: the offset rises, then returns to zero
    # at touch-down with zero rate, where the target is the planned one again.
    target, q0, _ = close_swing
    ik = VelocityIK(plant, q0, VelocityIKConfig(**ON))
    rca = SelfCollisionAvoidance(cfg, ik)
    state = rca.initial_state()
    peak = 0.0
    for t in [*(1.0 + 1e-3 * np.arange(600)), swing.t_touchdown_s]:
        state, mod = rca.update(state, target, swing, float(t), 1e-3)
        peak = max(peak, float(np.abs(rca.diagnostics.offset).max()))
        ik.step(mod, 1e-3)
        if t >= early + 1e-9:
            assert mod is target and np.all(rca.diagnostics.offset == 0.0)
    assert peak > 1e-3
    e = task_errors(ik, target)
    assert e["left"] < 1e-3  # the IK has brought the sole back onto its foothold


def test_off_means_off(plant, close_swing):
    target, q0, _ = close_swing
    swing = SwingPhase("left", 0.0, 1.0)
    for ik_cfg, rca_cfg in ((VelocityIKConfig(w_collision=0.0), CollisionAvoidanceConfig()),
                            (VelocityIKConfig(), CollisionAvoidanceConfig(enabled=False))):
        ik = VelocityIK(plant, q0, ik_cfg)
        rca = SelfCollisionAvoidance(rca_cfg, ik)
        state = rca.initial_state()
        for t in (0.3, 0.4, 0.5):
            state, mod = rca.update(state, target, swing, t, 1e-3)
            assert mod is target
            assert not rca.diagnostics.active
            assert np.all(rca.diagnostics.offset == 0.0)
    # With w_collision = 0 the IK's nullspace ignores the leg distances altogether: the
    # same steps whatever the activation distance.
    qs = []
    for act in (0.05, 0.5):
        ik = VelocityIK(plant, q0, VelocityIKConfig(w_collision=0.0, collision_activation_m=act))
        for _ in range(50):
            ik.step(target, 1e-3)
        qs.append(ik.q_desired)
    np.testing.assert_array_equal(qs[0], qs[1])
    # And in double support (no swing) the mechanism leaves the target alone.
    ik = VelocityIK(plant, q0, VelocityIKConfig())
    rca = SelfCollisionAvoidance(CollisionAvoidanceConfig(), ik)
    state, mod = rca.update(rca.initial_state(), target, None, 0.5, 1e-3)
    assert mod is target and np.all(state[:12] == 0.0)


def test_far_apart_legs_are_left_alone(plant):
    """Feet 0.30 m apart, activation distance 0.04 m: no pair within it, no offset. (The
    thigh capsules' tops stay about 0.045 m apart below the hips whatever the feet do, so
    with the default 0.05 m the thigh-thigh pair is always within the activation
    distance.)"""
    tgt = standing_target(feet_y_m=0.15)
    cfg = VelocityIKConfig(**{**ON, "collision_activation_m": 0.04})
    ik0 = VelocityIK(plant, standing_configuration(plant, knee_bend_rad=0.5), cfg)
    assert settle(ik0, tgt, 600, 0.005) < 1e-8
    assert ik0.leg_distances()[0].min() > cfg.collision_activation_m
    ik, rca, mod = run_swing(plant, ik0.q_desired, tgt, cfg, CollisionAvoidanceConfig())
    assert rca.diagnostics.active
    np.testing.assert_array_equal(rca.diagnostics.offset, np.zeros(6))
    assert mod is tgt
    np.testing.assert_allclose(ik.q_desired, ik0.q_desired, atol=1e-12)  # nothing moved


def test_rejects_bad_config(plant):
    ik = VelocityIK(plant)
    with pytest.raises(ValueError):
        SelfCollisionAvoidance(CollisionAvoidanceConfig(gain=[-1.0] * 6), ik)
    with pytest.raises(ValueError):
        SelfCollisionAvoidance(CollisionAvoidanceConfig(ramp_in_share=0.6,
                                                        ramp_out_share=0.6), ik)
    with pytest.raises(ValueError):
        SelfCollisionAvoidance(CollisionAvoidanceConfig(early_share=-0.1), ik)


def test_configurable_from_the_scenario():
    from lola.scenario import DIAGRAMS_DIR, load_scenario

    s = load_scenario(DIAGRAMS_DIR / "walk.yaml", text=(
        "{local_control: {collision_avoidance: {enabled: false, "
        "max_offset: [0.1, 0.05, 0.1, 0.02, 0.04, 0.02]}}}"))
    cfg = s.local_control.collision_avoidance
    assert cfg.enabled is False and cfg.max_offset[4] == 0.04
