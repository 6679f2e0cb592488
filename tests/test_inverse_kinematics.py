"""Velocity-level IK (lola.control.inverse_kinematics) and its nullspace terms.

Oracles: Drake forward kinematics and momentum on a fresh context of the model (for the
task values and the vertical angular momentum), numpy linear algebra (damped least
squares), finite differences (cost gradients), lola.geometry.ssv (capsule distances).
"""

from __future__ import annotations

import logging
import math

import numpy as np
import pytest
from pydrake.math import RollPitchYaw, RotationMatrix
from pydrake.multibody.tree import JacobianWrtVariable

from lola.control import nullspace as ns
from lola.control.ik_kernels import damped_least_squares, integrate_quaternion, rotation_error
from lola.control.inverse_kinematics import VelocityIK, VelocityIKConfig, settle, standing_target
from lola.geometry.ssv import LineSSV, PointSSV, ssv_distance
from lola.planning.types import FootState, TaskSpaceSample
from lola.robot.model import standing_configuration
from lola.robot.parameters import JOINT_NAMES

OFF = dict(w_limits=0.0, w_collision=0.0, w_momentum=0.0, w_posture=0.0)


@pytest.fixture(scope="module")
def q_stand(plant) -> np.ndarray:
    """Standing at CoM height 0.9 m, solved by the IK itself."""
    ik = VelocityIK(plant, standing_configuration(plant, knee_bend_rad=0.5))
    assert settle(ik, standing_target(), 600, 0.005) < 1e-8
    return ik.q_desired


def fk(plant, q) -> dict:
    """Task values by Drake on a fresh context (the oracle)."""
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, q)
    out = {"com": plant.CalcCenterOfMassPositionInWorld(ctx),
           "body": plant.GetBodyByName("upper_body").body_frame().CalcPoseInWorld(ctx)}
    for s in ("right", "left"):
        out[s] = plant.GetFrameByName(f"{s}_sole").CalcPoseInWorld(ctx)
    return out


def target_from(plant, q, v=None) -> TaskSpaceSample:
    """The task-space sample of configuration q (velocities from v, else zero)."""
    t = fk(plant, q)
    z = np.zeros(3)
    vel = {"com": z, "body": z, "right": (z, z), "left": (z, z)}
    if v is not None:
        ctx = plant.CreateDefaultContext()
        plant.SetPositions(ctx, q)
        W = plant.world_frame()
        vel["com"] = plant.CalcJacobianCenterOfMassTranslationalVelocity(
            ctx, JacobianWrtVariable.kV, W, W) @ v
        vel["body"] = v[0:3]
        for s in ("right", "left"):
            Js = plant.CalcJacobianSpatialVelocity(ctx, JacobianWrtVariable.kV,
                                                   plant.GetFrameByName(f"{s}_sole"),
                                                   z, W, W)
            tw = Js @ v
            vel[s] = (tw[0:3], tw[3:6])
    feet = {s: FootState(t[s].translation().copy(), t[s].rotation().matrix().copy(),
                         vel[s][1], vel[s][0], True) for s in ("right", "left")}
    return TaskSpaceSample(0.0, t["com"].copy(), vel["com"], t["body"].rotation().matrix().copy(),
                           vel["body"], feet, np.zeros(3), "double", 0, 0.0)


def task_errors(plant, q, target: TaskSpaceSample) -> tuple[float, float]:
    """Largest position error [m] (CoM, soles) and orientation error [rad] of q."""
    t = fk(plant, q)
    pos = [np.linalg.norm(t["com"] - target.p_WCoM)]
    rot = [RotationMatrix(target.R_WB @ t["body"].rotation().matrix().T).ToAngleAxis().angle()]
    for s in ("right", "left"):
        pos.append(np.linalg.norm(t[s].translation() - target.feet[s].p_WS))
        rot.append(RotationMatrix(target.feet[s].R_WS @ t[s].rotation().matrix().T)
                   .ToAngleAxis().angle())
    return max(pos), max(rot)


def joint_index(name: str) -> int:
    return JOINT_NAMES.index(name)


def perturbed(plant, q_stand, rng, scale_rad=0.08) -> np.ndarray:
    """A random configuration near standing, inside the software limits."""
    q = q_stand.copy()
    qi = np.array([plant.GetJointByName(n).position_start() for n in JOINT_NAMES])
    q[qi] = np.clip(q[qi] + rng.uniform(-scale_rad, scale_rad, len(qi)),
                    ns.SOFTWARE_LOWER_RAD + 0.05, ns.SOFTWARE_UPPER_RAD - 0.05)
    rpy = rng.uniform(-0.05, 0.05, 3)
    q[0:4] = RollPitchYaw(rpy).ToQuaternion().wxyz()
    q[4:7] += rng.uniform(-0.02, 0.02, 3)
    return q


# --- reaching ----------------------------------------------------------------


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_reaches_random_reachable_target(plant, q_stand, seed):
    rng = np.random.default_rng(seed)
    q_goal = perturbed(plant, q_stand, rng)
    target = target_from(plant, q_goal)
    ik = VelocityIK(plant, q_stand)
    e_pos0, _ = task_errors(plant, ik.q_desired, target)
    assert e_pos0 > 0.005  # the target is a real move
    for _ in range(400):
        qj, vj = ik.step(target, 0.005)
        assert np.all(np.isfinite(qj)) and np.all(np.isfinite(vj))
    e_pos, e_rot = task_errors(plant, ik.q_desired, target)
    assert e_pos < 1e-3
    assert e_rot < 1e-3
    # Output in JOINTS order and inside the software limits.
    assert np.all(qj >= ns.SOFTWARE_LOWER_RAD - 1e-12)
    assert np.all(qj <= ns.SOFTWARE_UPPER_RAD + 1e-12)
    qi = [plant.GetJointByName(n).position_start() for n in JOINT_NAMES]
    np.testing.assert_array_equal(qj, ik.q_desired[qi])


def test_tracks_moving_target_with_feedforward(plant, q_stand):
    """A target moving along a joint-space line is followed with a small lag."""
    rng = np.random.default_rng(5)
    qdot = np.zeros(30)
    qdot[0:6] = rng.uniform(-0.05, 0.05, 6)
    qdot[6:] = rng.uniform(-0.2, 0.2, 24)
    ik = VelocityIK(plant, q_stand, VelocityIKConfig(**OFF))
    worst = 0.0
    q_ref = q_stand.copy()
    dt = 0.001
    for k in range(200):
        ctx = plant.CreateDefaultContext()
        plant.SetPositions(ctx, q_ref)
        vdot_q = plant.MapVelocityToQDot(ctx, qdot)
        q_ref = q_ref + dt * vdot_q
        q_ref[0:4] /= np.linalg.norm(q_ref[0:4])
        ik.step(target_from(plant, q_ref, qdot), dt)
        worst = max(worst, task_errors(plant, ik.q_desired, target_from(plant, q_ref))[0])
    assert worst < 1e-3


# --- nullspace ---------------------------------------------------------------


def drake_task_jacobian(plant, q) -> np.ndarray:
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, q)
    W, kV, z = plant.world_frame(), JacobianWrtVariable.kV, np.zeros(3)
    rows = [plant.CalcJacobianCenterOfMassTranslationalVelocity(ctx, kV, W, W),
            plant.CalcJacobianSpatialVelocity(
                ctx, kV, plant.GetBodyByName("upper_body").body_frame(), z, W, W)[0:3]]
    for s in ("right", "left"):
        rows.append(plant.CalcJacobianSpatialVelocity(ctx, kV, plant.GetFrameByName(f"{s}_sole"),
                                                      z, W, W))
    return np.vstack(rows)


def test_nullspace_motion_does_not_disturb_task(plant, q_stand):
    """The difference between the IK velocity with and without the nullspace terms is
    in the nullspace of the (Drake) task Jacobian."""
    rng = np.random.default_rng(3)
    q = perturbed(plant, q_stand, rng, 0.15)  # arms and head off nominal, joints moved
    v_t = np.zeros(30)
    v_t[6:] = rng.uniform(-0.5, 0.5, 24)  # moving target: momentum term is active
    target = target_from(plant, q, v_t)
    J = drake_task_jacobian(plant, q)
    v = {}
    for name, cfg in (("off", VelocityIKConfig(**OFF)),
                      ("on", VelocityIKConfig(w_limits=1.0, w_collision=0.05, w_momentum=1.0,
                                              w_posture=2.0))):
        ik = VelocityIK(plant, q, cfg)
        ik.step(target, 1e-3)
        assert ik.diagnostics.velocity_scale == 1.0
        v[name] = ik.v_desired
    dv = v["on"] - v["off"]
    assert np.linalg.norm(dv) > 0.1  # the terms do something
    assert np.linalg.norm(J @ dv) < 1e-6 * np.linalg.norm(dv)
    # And the task part is the commanded task velocity (zero error: xdot_target).
    xdot = J @ v["on"]
    np.testing.assert_allclose(xdot, J @ v_t, atol=1e-6)


def test_limit_term_pushes_joint_away_from_limit(plant, q_stand):
    name = "pelvis_rotation"
    i = joint_index(name)
    q = q_stand.copy()
    q[plant.GetJointByName(name).position_start()] = ns.SOFTWARE_UPPER_RAD[i] - 1.0 * math.pi / 180
    target = target_from(plant, q)
    margins = {}
    for w in (0.0, 0.5):
        ik = VelocityIK(plant, q, VelocityIKConfig(**{**OFF, "w_limits": w}))
        _, vj = ik.step(target, 1e-3)
        if w > 0:
            assert vj[i] < -0.05
        else:
            assert abs(vj[i]) < 1e-9
        for _ in range(300):
            ik.step(target, 2e-3)
        margins[w] = ns.joint_limit_margins_rad(ik.q_joints)[i]
        assert task_errors(plant, ik.q_desired, target)[0] < 1e-4
    assert margins[0.5] > margins[0.0] + 2.0 * math.pi / 180


def test_collision_term_increases_small_leg_distance(plant, q_stand):
    """Feet close together and apart in x (y = -+0.07 m, x = +-0.1 m) bring the thighs
    within the activation distance; the collision term alone moves them apart in the
    nullspace. Its authority is small: with both sole poses and the CoM as tasks, only the
    pelvis joints (and arms, head, toes) are redundant, so the test checks the direction
    and the task, not a large change."""
    tgt = standing_target(feet_y_m=0.07)
    tgt.feet["right"] = FootState(np.array([0.1, -0.07, 0.0]), np.eye(3), np.zeros(3),
                                  np.zeros(3), True)
    tgt.feet["left"] = FootState(np.array([-0.1, 0.07, 0.0]), np.eye(3), np.zeros(3),
                                 np.zeros(3), True)
    ik0 = VelocityIK(plant, q_stand, VelocityIKConfig(**OFF))
    assert settle(ik0, tgt, 600, 0.005) < 1e-8
    q_close = ik0.q_desired
    mask = ik0.leg_ssv_pair_in_cost
    d0 = ik0.leg_distances()[0][mask].min()
    assert d0 < ik0.config.collision_activation_m
    target = target_from(plant, q_close)
    d1 = {}
    for w in (0.0, 0.05):
        ik = VelocityIK(plant, q_close, VelocityIKConfig(**{**OFF, "w_collision": w}))
        ik.step(target, 2e-3)
        rate = (ik.leg_distances()[0][mask].min() - d0) / 2e-3
        for _ in range(500):
            ik.step(target, 2e-3)
        d1[w] = ik.leg_distances()[0][mask].min()
        assert task_errors(plant, ik.q_desired, target)[0] < 1e-4
        if w > 0:
            assert rate > 1e-5
    assert abs(d1[0.0] - d0) < 1e-7
    assert d1[0.05] > d0 + 5e-5


def test_momentum_term_reduces_vertical_angular_momentum(plant, q_stand):
    """A swinging right foot (yaw-inducing) target: the IK velocity's vertical angular
    momentum about the CoM, by Drake on a fresh context, is smaller with the term on."""
    target = standing_target()
    v_swing = np.array([0.8, 0.0, 0.1])
    rf = target.feet["right"]
    feet = dict(target.feet)
    feet["right"] = FootState(rf.p_WS, rf.R_WS, v_swing, np.zeros(3), False)
    moving = TaskSpaceSample(0.0, target.p_WCoM, np.array([0.2, 0.0, 0.0]), target.R_WB,
                             target.w_WB, feet, target.p_WCoP_ref, "left", 0, 0.3)
    lz = {}
    for w in (0.0, 1.0):
        ik = VelocityIK(plant, q_stand, VelocityIKConfig(**{**OFF, "w_momentum": w}))
        ik.step(moving, 1e-3)
        ctx = plant.CreateDefaultContext()
        plant.SetPositions(ctx, q_stand)
        plant.SetVelocities(ctx, ik.v_desired)
        com = plant.CalcCenterOfMassPositionInWorld(ctx)
        lz[w] = plant.CalcSpatialMomentumInWorldAboutPoint(ctx, com).rotational()[2]
        if w > 0:
            assert abs(ik.diagnostics.lz - lz[w]) < 1e-9
    assert abs(lz[0.0]) > 0.05
    assert abs(lz[1.0]) < 0.2 * abs(lz[0.0])


# --- robustness --------------------------------------------------------------


def test_nan_target_holds_and_logs(plant, q_stand, caplog):
    ik = VelocityIK(plant, q_stand)
    target = standing_target()
    q_before, _ = ik.step(target, 1e-3)
    bad = TaskSpaceSample(0.0, np.array([np.nan, 0.0, 0.9]), target.v_WCoM, target.R_WB,
                          target.w_WB, target.feet, target.p_WCoP_ref, "double", 0, 0.0)
    with caplog.at_level(logging.WARNING, logger="lola.control.inverse_kinematics"):
        qj, vj = ik.step(bad, 1e-3)
        qj2, _ = ik.step(target, 1e-3, foot_offsets={"left": (np.array([np.inf, 0, 0]),
                                                              np.zeros(3))})
    assert any("holds" in r.message for r in caplog.records)
    np.testing.assert_array_equal(qj, q_before)
    np.testing.assert_array_equal(qj2, q_before)
    np.testing.assert_array_equal(vj, np.zeros(24))
    assert ik.diagnostics.held
    qj3, vj3 = ik.step(target, 1e-3)
    assert np.all(np.isfinite(qj3)) and not ik.diagnostics.held
    with pytest.raises(ValueError):
        ik.step(target, 0.0)
    with pytest.raises(ValueError):
        ik.step(target, 1e-3, foot_offsets={"middle": (np.zeros(3), np.zeros(3))})


def test_unreachable_target_stays_finite_and_in_limits(plant, q_stand):
    target = standing_target(com_height_m=1.5)  # legs cannot stretch that far
    ik = VelocityIK(plant, q_stand)
    for _ in range(400):
        qj, vj = ik.step(target, 2e-3)
        assert np.all(np.isfinite(qj)) and np.all(np.isfinite(vj))
    assert np.all(qj >= ns.SOFTWARE_LOWER_RAD - 1e-12)
    assert np.all(qj <= ns.SOFTWARE_UPPER_RAD + 1e-12)
    assert np.all(np.abs(vj) <= ik.config.max_joint_velocity_rad_s + 1e-9)
    assert ik.diagnostics.damping_sq > 0.0  # near the stretched-leg singularity


def test_foot_offsets_are_applied(plant, q_stand):
    target = standing_target()
    dp = np.array([0.01, -0.005, 0.02])
    drpy = np.array([0.03, -0.02, 0.0])
    ik = VelocityIK(plant, q_stand)
    for _ in range(400):
        ik.step(target, 0.005, foot_offsets={"right": (dp, drpy)})
    t = fk(plant, ik.q_desired)
    np.testing.assert_allclose(t["right"].translation(), target.feet["right"].p_WS + dp,
                               atol=1e-4)
    R_expected = RollPitchYaw(drpy).ToRotationMatrix().matrix() @ target.feet["right"].R_WS
    assert RotationMatrix(R_expected @ t["right"].rotation().matrix().T).ToAngleAxis().angle() \
        < 1e-4
    np.testing.assert_allclose(t["left"].translation(), target.feet["left"].p_WS, atol=1e-4)


# --- kernels -----------------------------------------------------------------


def test_damped_least_squares_matches_numpy():
    rng = np.random.default_rng(0)
    for cond in (1.0, 1e-3):
        U, _ = np.linalg.qr(rng.normal(size=(18, 18)))
        V, _ = np.linalg.qr(rng.normal(size=(30, 30)))
        s = np.linspace(1.0, cond, 18)
        J = U @ np.diag(s) @ V[:, :18].T
        R = rng.normal(size=(18, 4))
        x = np.ones(18)
        for _ in range(10):  # warm start converges
            Y, lam2, smin = damped_least_squares(J, R, x, 0.05, 0.05)
        assert smin == pytest.approx(s.min(), rel=1e-3)
        expected_lam2 = 0.0 if s.min() >= 0.05 else 0.05 ** 2 * (1 - (s.min() / 0.05) ** 2)
        assert lam2 == pytest.approx(expected_lam2, rel=1e-3, abs=1e-12)
        Y_np = J.T @ np.linalg.solve(J @ J.T + lam2 * np.eye(18), R)
        np.testing.assert_allclose(Y, Y_np, rtol=1e-8, atol=1e-10)


def test_rotation_error_and_quaternion_integration_match_drake():
    rng = np.random.default_rng(1)
    for _ in range(50):
        Ra = RotationMatrix(RollPitchYaw(rng.uniform(-3, 3, 3)))
        Rb = RotationMatrix(RollPitchYaw(rng.uniform(-3, 3, 3)))
        aa = (Ra @ Rb.inverse()).ToAngleAxis()
        np.testing.assert_allclose(rotation_error(Ra.matrix(), Rb.matrix()),
                                   aa.angle() * aa.axis(), atol=1e-9)
        w = rng.normal(size=3)
        dt = 0.3
        q = integrate_quaternion(Rb.ToQuaternion().wxyz(), w, dt)
        n = np.linalg.norm(w)
        from pydrake.common.eigen_geometry import AngleAxis
        R_exp = RotationMatrix(AngleAxis(n * dt, w / n)) @ Rb
        from pydrake.common.eigen_geometry import Quaternion
        np.testing.assert_allclose(RotationMatrix(Quaternion(q)).matrix(), R_exp.matrix(),
                                   atol=1e-12)


def test_cost_gradients_match_finite_differences():
    rng = np.random.default_rng(2)
    lo, hi = ns.SOFTWARE_LOWER_RAD, ns.SOFTWARE_UPPER_RAD
    band = np.full(24, 0.1)
    q = rng.uniform(lo, hi)
    q[:6] = lo[:6] + rng.uniform(0, 0.1, 6)  # some inside the bands
    q[6:12] = hi[6:12] - rng.uniform(0, 0.1, 6)
    h, g = ns.joint_limit_cost(q, lo, hi, band)
    eps = 1e-7
    g_fd = np.array([(ns.joint_limit_cost(q + eps * e, lo, hi, band)[0]
                      - ns.joint_limit_cost(q - eps * e, lo, hi, band)[0]) / (2 * eps)
                     for e in np.eye(24)])
    np.testing.assert_allclose(g, g_fd, atol=1e-5)
    assert h > 0 and np.all(g[:6] <= 0) and np.all(g[6:12] >= 0)
    d = np.array([0.1, 0.04, 0.01, -0.02])
    hc, gc = ns.collision_cost(d, 0.05)
    gc_fd = np.array([(ns.collision_cost(d + eps * e, 0.05)[0]
                       - ns.collision_cost(d - eps * e, 0.05)[0]) / (2 * eps) for e in np.eye(4)])
    np.testing.assert_allclose(gc, gc_fd, atol=1e-5)
    assert gc[0] == 0.0 and np.all(gc[1:] < 0)


def test_capsule_distances_match_ssv_module():
    rng = np.random.default_rng(4)
    n = 40
    a0 = rng.uniform(-0.3, 0.3, (n, 3))
    a1 = a0 + rng.uniform(-0.3, 0.3, (n, 3))
    a1[::7] = a0[::7]  # some point SSVs
    r = rng.uniform(0.02, 0.08, n)
    pairs = np.array([(i, j) for i in range(n) for j in range(i + 1, n)], dtype=np.int64)
    d, wa, wb, nrm, st = ns.capsule_pair_distances(a0, a1, r, pairs)

    def ssv(i):
        return PointSSV(a0[i], r[i]) if np.allclose(a0[i], a1[i]) else LineSSV(a0[i], a1[i], r[i])

    for k, (i, j) in enumerate(pairs):
        d_ref, _, _ = ssv_distance(ssv(i), ssv(j))
        assert d[k] == pytest.approx(d_ref, abs=1e-9)
        core_a = a0[i] + st[k, 0] * (a1[i] - a0[i])
        core_b = a0[j] + st[k, 1] * (a1[j] - a0[j])
        assert np.linalg.norm(core_a - core_b) - r[i] - r[j] == pytest.approx(d[k], abs=1e-9)
        if d[k] > 0:
            assert np.linalg.norm(wa[k] - wb[k]) == pytest.approx(d[k], abs=1e-9)
            np.testing.assert_allclose(nrm[k], (wa[k] - wb[k]) / d[k], atol=1e-7)


def test_builds_its_own_model_and_maps_joints(plant, q_stand):
    ik = VelocityIK(VelocityIKConfig(w_momentum=0.0))
    assert ik.plant is not plant and ik.num_positions == 31
    assert ik.total_mass_kg == pytest.approx(plant.CalcTotalMass(plant.CreateDefaultContext()))
    ik.reset(q_stand)
    qj = ik.joint_positions(q_stand)
    for i, name in enumerate(JOINT_NAMES):
        assert qj[i] == q_stand[plant.GetJointByName(name).position_start()]
    q_out, _ = ik.step(standing_target(), 1e-3)
    np.testing.assert_allclose(q_out, qj, atol=1e-4)  # only slow nullspace motion
    assert task_errors(plant, ik.q_d, standing_target())[0] < 1e-6
    np.testing.assert_array_equal(ik.joint_positions(ik.q_d), q_out)


def test_limit_activation_and_yield():
    lo, hi = np.array([-1.0, -1.0, -1.0]), np.array([1.0, 1.0, 1.0])
    band = np.full(3, 0.2)
    q = np.array([-0.95, 0.0, 0.9])
    s_lo, s_hi = ns.limit_activation(q, lo, hi, band)
    np.testing.assert_allclose(s_lo, [0.75, 0.0, 0.0])
    np.testing.assert_allclose(s_hi, [0.0, 0.0, 0.5])
    h, _ = ns.joint_limit_cost(q, lo, hi, band)
    assert h == pytest.approx(0.75 ** 2 + 0.5 ** 2)
    assert ns.yield_to_limits(np.array([-1.0, 5.0, 1.0]), s_lo, s_hi) == pytest.approx(0.25)
    assert ns.yield_to_limits(np.array([1.0, 5.0, -1.0]), s_lo, s_hi) == 1.0  # moving away
