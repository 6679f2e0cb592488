"""Prediction models (paper 5.1, 6.3.2) and the quintic modification (eq. 2)."""

import math

import numpy as np
import pytest
import sympy as sp

from lola.planning.prediction_trajectories import (
    PredictionTrajectories,
    synthetic_stepping_trajectories,
)
from lola.planning.quintic import QuinticOffset
from lola.planning.three_mass import ThreeMassModel
from lola.stabilization.prediction.config import PredictionModelConfig
from lola.stabilization.prediction.landing_compensation import (
    compensate_stage_samples,
    contact_rotation,
    landing_compensation_angles,
)
from lola.stabilization.prediction.planar import (
    D_BASIS,
    D_BASIS_Z,
    D_CONTACT,
    planar_coeffs,
    planar_rhs,
)
from lola.stabilization.prediction.problem import PredictionProblem
from lola.stabilization.prediction.resampling import resample_horizon

K_C = 5e5
D_C = 3e3
G = 9.81


def _standing(duration_s=3.0, width=0.18, sway=0.0, length=0.0):
    # one very long step: both feet stay on the ground for the whole duration
    return synthetic_stepping_trajectories(duration_s=duration_s, step_time_s=100.0,
                                           step_length_m=length, step_width_m=width,
                                           sway_m=sway, swing_height_m=0.0)


# ------------------------------------------------------------------ quintic
@pytest.mark.parametrize("seed", range(5))
def test_quintic_boundary_conditions(seed):
    rng = np.random.default_rng(seed)
    d0, v0, a0, target = rng.normal(0, [0.05, 0.3, 2.0, 0.1])
    t0, T = 0.3, rng.uniform(0.1, 0.7)
    q = QuinticOffset(t0, t0 + T, d0, v0, a0, target)
    p, v, a = q.evaluate(t0)
    assert (p, v, a) == pytest.approx((d0, v0, a0), abs=1e-12)
    # just inside the interval: the right derivatives
    p, v, a = q.evaluate(t0 + T - 1e-9)  # the polynomial itself at touch-down
    assert (p, v, a) == pytest.approx((target, 0.0, 0.0), abs=1e-5)
    for t in (t0 + T, t0 + T + 0.5):  # constant after touch-down
        assert q.evaluate(t) == pytest.approx((target, 0.0, 0.0), abs=1e-12)
    assert q.evaluate(t0 - 0.2) == pytest.approx((d0, 0.0, 0.0), abs=1e-12)
    # velocity and acceleration are the derivatives of the position (central differences)
    h = 1e-5
    for t in np.linspace(t0 + 0.01, t0 + T - 0.01, 7):
        pm_, _, _ = q.evaluate(t - h)
        pp_, _, _ = q.evaluate(t + h)
        p_, v_, a_ = q.evaluate(t)
        assert v_ == pytest.approx((pp_ - pm_) / (2 * h), rel=1e-5, abs=1e-7)
        assert a_ == pytest.approx((pp_ - 2 * p_ + pm_) / h**2, rel=1e-3, abs=1e-4)


def test_quintic_is_linear_in_target():
    a = QuinticOffset(0.0, 0.6, 0.02, 0.1, -0.5, 0.0)
    b = QuinticOffset(0.0, 0.6, 0.0, 0.0, 0.0, 1.0)
    c = QuinticOffset(0.0, 0.6, 0.02, 0.1, -0.5, 0.17)
    for t in np.linspace(-0.1, 0.8, 19):
        assert np.allclose(np.add(a.evaluate(t), 0.17 * np.array(b.evaluate(t))),
                           c.evaluate(t), atol=1e-12)


def test_quintic_rejects_nan():
    with pytest.raises(ValueError):
        QuinticOffset(0.0, 1.0, 0.0, math.nan, 0.0, 0.1)


# ------------------------------------------------------------------ equations of motion
def _sympy_planar_oracle():
    """Euler-Lagrange equations of the planar model derived symbolically (independent of the
    module's hand derivation): returns a function of the point data -> (zdd, phidd)."""
    t = sp.symbols("t")
    z = sp.Function("z")(t)
    phi = sp.Function("phi")(t)
    m = sp.symbols("m0:3")
    a = [sp.Function(f"a{i}")(t) for i in range(3)]
    b = [sp.Function(f"b{i}")(t) for i in range(3)]
    g = sp.symbols("g")
    c, s = sp.cos(phi), sp.sin(phi)
    T = 0
    V = 0
    for i in range(3):
        px = c * a[i] + s * b[i]
        pz = -s * a[i] + c * b[i] + z
        T += m[i] * (sp.diff(px, t) ** 2 + sp.diff(pz, t) ** 2) / 2
        V += m[i] * g * pz
    L = T - V
    Qz, Qphi = sp.symbols("Qz Qphi")
    eqs = [sp.diff(sp.diff(L, sp.diff(q, t)), t) - sp.diff(L, q) - Q
           for q, Q in ((z, Qz), (phi, Qphi))]
    zdd, phidd = sp.symbols("zdd phidd")
    syms = {}
    subs = []
    for i in range(3):
        for k, f in enumerate((a[i], b[i])):
            names = sp.symbols(f"p{i}{k} v{i}{k} w{i}{k}")
            syms[(i, k)] = names
            subs += [(sp.diff(f, t, 2), names[2]), (sp.diff(f, t), names[1]), (f, names[0])]
    subs = [(sp.diff(z, t, 2), zdd), (sp.diff(phi, t, 2), phidd)] + subs
    zd_, phid_, z_, phi_ = sp.symbols("zd phid z_ phi_")
    subs += [(sp.diff(z, t), zd_), (sp.diff(phi, t), phid_), (z, z_), (phi, phi_)]
    eqs = [sp.expand(e.subs(subs)) for e in eqs]
    # the equations are linear in the accelerations: M [zdd, phidd] = -rest
    M = sp.Matrix([[sp.diff(e, v) for v in (zdd, phidd)] for e in eqs])
    rest = sp.Matrix([e.subs({zdd: 0, phidd: 0}) for e in eqs])
    args = [z_, phi_, zd_, phid_, g, Qz, Qphi, *m] + [x for i in range(3) for k in range(2)
                                                      for x in syms[(i, k)]]
    fM = sp.lambdify(args, M, "numpy")
    fr = sp.lambdify(args, rest, "numpy")

    def oracle(*vals):
        return np.linalg.solve(np.array(fM(*vals), dtype=float),
                               -np.array(fr(*vals), dtype=float).reshape(2))

    return oracle


def test_planar_rhs_matches_symbolic_lagrangian():
    oracle = _sympy_planar_oracle()
    rng = np.random.default_rng(3)
    for trial in range(6):
        mb, mf = 44.0, 8.0
        S = np.zeros((1, 5, 3, 3))
        S[0] = rng.normal(0, 0.3, (5, 3, 3))
        S[0, 0, 0, 2] += 0.9  # upper body up high
        G_ = rng.normal(0, 0.01, (1, 2))
        base = np.zeros((1, 2, 2, 3))
        basis = np.zeros((1, 2, 3))
        D = planar_coeffs(S, G_, base, basis, -1, mb, mf, contact_rotation(None, 1, 0.01))
        z, phi, zd, phid = rng.normal(0, [0.01, 0.1, 0.05, 0.5])
        par = np.array([mb, mf, K_C, D_C, G, 0.0, 300.0, 30.0, 0.5, 300.0, 30.0, 0.5, 5.0,
                        -3.0])
        for ax in (0, 1):
            zdd, phidd = planar_rhs(z, phi, zd, phid, 0, ax, 0.0, D, par)
            # independent generalized forces: contact forces at the contact points + T_s
            c, s = math.cos(phi), math.sin(phi)
            Qz = 0.0
            Qphi = 5.0 if ax == 0 else -3.0
            for f in range(2):
                a, ad = S[0, 3 + f, 0, ax], S[0, 3 + f, 1, ax]
                b, bd = S[0, 3 + f, 0, 2], S[0, 3 + f, 1, 2]
                pz = -s * a + c * b + z
                pzd = -s * ad + c * bd + phid * (-c * a - s * b) + zd
                pen = G_[0, f] - pz
                F = max(0.0, K_C * pen - D_C * pzd) if pen > 0 else 0.0
                Qz += F
                Qphi += F * (-c * a - s * b)  # ∂p_z/∂φ
            # T_s: saturated PD whose limit scales with the normal force share
            share = min(1.0, Qz / ((mb + 2 * mf) * G))
            Qphi += float(np.clip(-300.0 * phi - 30.0 * phid, -0.5 * share, 0.5 * share))
            pts = []
            for i in range(3):
                for k in (ax, 2):
                    pts += [S[0, i, 0, k], S[0, i, 1, k], S[0, i, 2, k]]
            ref = oracle(z, phi, zd, phid, G, Qz, Qphi, mb, mf, mf, *pts)
            assert zdd == pytest.approx(ref[0], rel=1e-9, abs=1e-9)
            assert phidd == pytest.approx(ref[1], rel=1e-9, abs=1e-9)


def test_static_equilibrium_standing():
    tr = _standing()
    cfg = PredictionModelConfig(sole_stiffness_N_per_m=K_C, sole_damping_Ns_per_m=D_C)
    pp = PredictionProblem(tr, 0.0, 2.5, cfg)
    z_static = -tr.total_mass_kg * G / (2 * K_C)
    assert pp.static_sinkage_m() == pytest.approx(z_static)
    for ax in (0, 1):
        X = pp.simulate_planar(ax, [0.0, 0.0, 0.0, 0.0])
        assert X[-1, 0] == pytest.approx(z_static, rel=1e-6)
        assert np.max(np.abs(X[:, 1])) < 1e-9
        assert abs(X[-1, 2]) < 1e-6
        assert np.all(X[:, 0] <= 1e-12)  # it only sinks in
    Xs = pp.simulate_spatial(np.zeros(6))
    assert Xs[-1, 0] == pytest.approx(z_static, rel=1e-6)
    assert np.max(np.abs(Xs[:, 1:3])) < 1e-9
    # a tilted start in y settles upright again (contacts and T_s stabilise)
    X = pp.simulate_planar(1, [z_static, 0.03, 0.0, 0.0])
    assert abs(X[-1, 1]) < 2e-3


def _energy(tr, X, ax, k_c, m_b, m_f, unilateral=False):
    """Kinetic + gravitational + spring energy for constant point positions (independent)."""
    r = tr.r_T[:, 0, :]  # constant in time
    E = np.zeros(len(X))
    for n_, (z, phi, zd, phid) in enumerate(X):
        c, s = math.cos(phi), math.sin(phi)
        e = 0.0
        for i in range(5):
            a, b = r[i, ax], r[i, 2]
            uh, uz = c * a + s * b, -s * a + c * b
            pz = uz + z
            if i < 3:
                m = m_b if i == 0 else m_f
                vx, vz = phid * uz, -phid * uh + zd  # ṗ = φ̇ w + ż e_z, w = (u_z, -u_h)
                e += 0.5 * m * (vx * vx + vz * vz) + m * G * pz
            else:
                pen = tr.ground_z_T[i - 3, 0] - pz
                if unilateral:
                    pen = max(pen, 0.0)
                e += 0.5 * k_c * pen * pen
        E[n_] = e
    return E


def test_energy_conserved_without_damping_and_decreasing_with_damping():
    tr = _standing()
    free = PredictionModelConfig(sole_stiffness_N_per_m=K_C, sole_damping_Ns_per_m=0.0,
                                 stabilizer_kp_Nm_per_rad=(0.0, 0.0),
                                 stabilizer_kd_Nms_per_rad=(0.0, 0.0),
                                 stabilizer_max_torque_Nm=(0.0, 0.0),
                                 bilateral_contacts=True, dt_s=0.001)
    pp = PredictionProblem(tr, 0.0, 2.0, free)
    z0 = [-0.001, 0.05, 0.01, 0.0]
    X = pp.simulate_planar(1, z0)
    E = _energy(tr, X, 1, K_C, tr.m_body_kg, tr.m_foot_kg)
    e_kin = 0.5 * tr.total_mass_kg * 0.9**2 * np.max(X[:, 3] ** 2)  # scale of the motion
    assert e_kin > 1.0
    assert np.max(np.abs(E - E[0])) < 1e-5 * e_kin
    assert np.max(np.abs(X[:, 1])) > 0.04  # it really oscillates
    # with damping (and unilateral contacts) the energy never increases
    damped = PredictionModelConfig(sole_stiffness_N_per_m=K_C, sole_damping_Ns_per_m=D_C,
                                   stabilizer_kp_Nm_per_rad=(0.0, 0.0),
                                   stabilizer_kd_Nms_per_rad=(0.0, 0.0),
                                   stabilizer_max_torque_Nm=(0.0, 0.0), dt_s=0.001)
    X = PredictionProblem(tr, 0.0, 2.0, damped).simulate_planar(1, z0)
    E = _energy(tr, X, 1, K_C, tr.m_body_kg, tr.m_foot_kg, unilateral=True)
    assert np.all(np.diff(E) <= 1e-6)
    assert E[-1] < E[0] - 1.0


def test_spatial_matches_planar_when_decoupled():
    # sagittal: every point at y = 0 (feet side by side at zero width, no sway)
    tr = synthetic_stepping_trajectories(duration_s=2.0, step_length_m=0.1, step_width_m=0.0,
                                         sway_m=0.0)
    cfg = PredictionModelConfig(sole_stiffness_N_per_m=K_C, sole_damping_Ns_per_m=D_C)
    step = tr.step_choice(0.3)
    pp = PredictionProblem(tr, 0.3, 1.0, cfg, step)
    z0 = [-0.001, 0.02, 0.0, 0.3]
    Xp = pp.simulate_planar(0, z0, 0.07)
    Xs = pp.simulate_spatial([z0[0], z0[1], 0.0, z0[2], z0[3], 0.0], (0.07, 0.0))
    assert np.allclose(Xs[:, [0, 1, 3, 4]], Xp, atol=1e-9)
    assert np.max(np.abs(Xs[:, [2, 5]])) < 1e-12
    # frontal: every point at x = 0 (contact at the sole origin, CoM above it)
    n = 301
    t = np.arange(n) * 0.005
    com = np.zeros((n, 3))
    com[:, 2] = 0.9
    com[:, 1] = 0.03 * np.sin(2 * np.pi * t / 1.6)
    pS = np.zeros((2, n, 3))
    pS[0, :, 1], pS[1, :, 1] = -0.09, 0.09
    contact = np.ones((2, n), dtype=bool)
    tr2 = PredictionTrajectories.from_world_samples(t, com, pS, np.zeros((2, n)), contact,
                                                    yaw_W=0.0, origin_W=np.zeros(3),
                                                    mid_sole_offset_m=0.0)
    pp2 = PredictionProblem(tr2, 0.0, 1.2, cfg)
    z0 = [-0.001, 0.03, 0.0, -0.2]
    Xp = pp2.simulate_planar(1, z0)
    Xs = pp2.simulate_spatial([z0[0], 0.0, z0[1], z0[2], 0.0, z0[3]])
    assert np.allclose(Xs[:, [0, 2, 3, 5]], Xp, atol=1e-9)


def test_swing_foot_modification_moves_the_contact():
    # massless feet: moving the swing foot acts only through its contact after touch-down
    tr = synthetic_stepping_trajectories(duration_s=3.0, step_length_m=0.15,
                                         masses=ThreeMassModel(52.0, 0.0))
    cfg = PredictionModelConfig(sole_stiffness_N_per_m=K_C, sole_damping_Ns_per_m=D_C)
    step = tr.step_choice(0.3)
    assert step.foot == 1 and step.swinging  # the left foot swings first
    pp = PredictionProblem(tr, 0.3, 1.0, cfg, step)
    f = step.foot
    j_td = int(round(2 * (step.t_touchdown_s - 0.3) / pp.dt_s))
    for ax in (0, 1):
        beta = pp.D[ax, :, D_BASIS + 2 * f]
        assert beta[0] == pytest.approx(0.0, abs=1e-12)
        assert np.all(beta[j_td:] == pytest.approx(1.0, abs=1e-12))
        assert np.all(pp.D[ax, :, D_BASIS + 2 * (1 - f)] == 0.0)
    # a forward modification of the swing foot changes the prediction only after touch-down
    z0 = [pp.static_sinkage_m(), 0.0, 0.0, 0.0]
    X0 = pp.simulate_planar(0, z0, 0.0)
    X1 = pp.simulate_planar(0, z0, 0.1)
    k_td = int(round((step.t_touchdown_s - 0.3) / pp.dt_s))
    # (identical until the tilted robot's swing foot reaches the ground, shortly before
    # the planned touch-down)
    k_early = k_td - int(round(0.05 / pp.dt_s))
    assert np.allclose(X0[:k_early], X1[:k_early], atol=1e-9)
    assert np.max(np.abs(X0[k_td + 5:, 1] - X1[k_td + 5:, 1])) > 1e-3


def test_step_choice():
    tr = synthetic_stepping_trajectories(duration_s=3.0, step_time_s=0.8,
                                         double_support_ratio=0.2, step_length_m=0.1)
    # double support at the start: the left foot lifts first
    s0 = tr.step_choice(0.05)
    assert s0.foot == 1 and not s0.swinging
    assert s0.t_liftoff_s == pytest.approx(0.16, abs=0.006)
    assert s0.t_touchdown_s == pytest.approx(0.8, abs=0.006)
    # swinging: the same foot
    s1 = tr.step_choice(0.5)
    assert s1.foot == 1 and s1.swinging
    # about to land: the next step (right foot)
    s2 = tr.step_choice(0.78, min_time_to_touchdown_s=0.05)
    assert s2.foot == 0 and s2.t_touchdown_s == pytest.approx(1.6, abs=0.006)
    k_td = int(round(s2.t_touchdown_s / tr.dt_s))
    assert np.allclose(s2.stance_xy_W, tr.p_WS[1, k_td])
    assert np.allclose(s2.x_id_W, tr.p_WS[0, k_td])
    assert tr.step_choice(2.95) is None


def test_bad_inputs():
    tr = _standing(1.0)
    cfg = PredictionModelConfig(sole_stiffness_N_per_m=K_C, sole_damping_Ns_per_m=D_C)
    pp = PredictionProblem(tr, 0.0, 0.5, cfg)
    with pytest.raises(ValueError):
        pp.simulate_planar(0, [0.0, math.nan, 0.0, 0.0])
    with pytest.raises(ValueError):
        pp.simulate_planar(0, [0.0, 0.0])
    with pytest.raises(ValueError):
        PredictionModelConfig(integrator="euler")
    with pytest.raises(ValueError):
        PredictionTrajectories.from_world_samples(
            np.arange(5) * 0.01, np.full((5, 3), np.nan), np.zeros((2, 5, 3)),
            np.zeros((2, 5)), np.ones((2, 5), bool))


def test_build_from_ideal_motion():
    from lola.planning.ideal_motion import plan_ideal_motion
    from lola.planning.prediction_trajectories import build_prediction_trajectories
    from lola.planning.types import Footstep, WalkingParameters

    steps, x = [], 0.0
    for k in range(4):
        foot = "left" if k % 2 == 0 else "right"
        x += 0.15
        steps.append(Footstep(foot, x, 0.09 if foot == "left" else -0.09))
    motion = plan_ideal_motion(WalkingParameters(Footstep("right", 0.0, -0.09),
                                                 Footstep("left", 0.0, 0.09), tuple(steps)))
    tr = build_prediction_trajectories(motion, motion.times_s[0], motion.t_end_s)

    class SampleOnly:  # the generic path through motion.sample()
        sample = motion.sample
        model = motion.model

    tr2 = build_prediction_trajectories(SampleOnly(), motion.times_s[0], motion.t_end_s)
    assert np.allclose(tr.r_T, tr2.r_T, atol=1e-12)
    assert np.array_equal(tr.in_contact, tr2.in_contact)
    assert tr.m_body_kg == motion.model.upper_body_mass_kg
    # the upper-body mass follows from the CoM as the planner's own upper-body trajectory
    ub_T = tr.r_T[0] + tr.origin_W  # yaw 0 here
    idx = np.searchsorted(motion.times_s, tr.t_s)
    assert np.allclose(ub_T, motion.upper_body_W[idx], atol=1e-6)
    # undisturbed, the prediction of the planned motion stays close to upright
    cfg = PredictionModelConfig(sole_stiffness_N_per_m=K_C, sole_damping_Ns_per_m=D_C)
    for t_s in (1.2, 1.6, 2.0):
        pp = PredictionProblem(tr, t_s, 1.0, cfg, tr.step_choice(t_s))
        z0 = [pp.static_sinkage_m(), 0.0, 0.0, 0.0]
        for ax in (0, 1):
            assert np.max(np.abs(pp.simulate_planar(ax, z0)[:, 1])) < 0.02


def test_contact_rotation_is_cos_sin_and_gradient():
    rng = np.random.default_rng(0)
    theta = rng.uniform(-0.3, 0.3, size=(41, 2, 2))
    theta[:, 1, 1] = 0.0
    theta[10:20, 0] = 0.0
    out = contact_rotation(theta, 41, 0.0025)
    np.testing.assert_array_equal(out[..., 0], np.cos(theta))
    np.testing.assert_array_equal(out[..., 1], np.sin(theta))
    np.testing.assert_array_equal(out[..., 2], np.gradient(theta, 0.0025, axis=0))
    np.testing.assert_array_equal(contact_rotation(theta[:1], 1, 0.0025)[..., 2], 0.0)
    none = contact_rotation(None, 3, 0.0025)
    assert np.all(none[..., 0] == 1.0) and not np.any(none[..., 1:])


def test_problem_data_is_that_of_the_public_steps():
    """The prediction problem's fused kernel gives what the separate steps give: the stage
    samples compensated with the landing compensation angles, their contact rotation and
    the coefficients."""
    tr = synthetic_stepping_trajectories(duration_s=2.0, step_length_m=0.15)
    t0 = 0.3
    step = tr.step_choice(t0)
    cfg = PredictionModelConfig(sole_stiffness_N_per_m=K_C, sole_damping_Ns_per_m=D_C,
                                landing_compensation=(1.0, 0.5))
    phi, rate = (0.08, -0.03), (0.4, 0.1)
    pp = PredictionProblem(tr, t0, 1.0, cfg, step, inclination_rad=phi,
                              inclination_rate_rad_per_s=rate)
    n = 2 * pp.n_steps + 1
    t = t0 + 0.5 * pp.dt_s * np.arange(n)
    theta = landing_compensation_angles(tr, t, phi, cfg.landing_compensation,
                                           cfg.landing_leak_time_constant_s, rate,
                                           cfg.landing_max_rotation_rad)
    S, G_ = resample_horizon(float(tr.t_s[0]), tr.dt_s, tr.r_T, tr.v_T, tr.a_T, tr.ground_z_T,
                         t0, pp.dt_s, n)
    S = compensate_stage_samples(S, theta, 0.5 * pp.dt_s)
    crot = contact_rotation(theta, n, 0.5 * pp.dt_s)
    D = planar_coeffs(S, G_, pp.base, pp.basis, pp.mod_foot, tr.m_body_kg, tr.m_foot_kg,
                          crot)
    np.testing.assert_array_equal(pp._stage_samples()[0], S)
    np.testing.assert_array_equal(pp._stage_samples()[1], G_)
    np.testing.assert_array_equal(pp.crot, crot)
    np.testing.assert_array_equal(pp.D, D)


def test_landing_compensation_lands_the_swing_foot_where_planned():
    """With the controller's landing compensation modelled, the swing foot's contact point,
    rotated with the tilted robot, is where the plan puts it (pivot at the origin of T)."""
    tr = synthetic_stepping_trajectories(duration_s=2.0, step_length_m=0.15)
    step = tr.step_choice(0.3)
    t = 0.3 + 0.0025 * np.arange(481)
    phi = (0.12, -0.05)
    theta = landing_compensation_angles(tr, t, phi, (1.0, 1.0), 0.5)
    f = step.foot
    k_mid = np.argmin(abs(t - 0.5 * (step.t_liftoff_s + step.t_touchdown_s)))
    np.testing.assert_allclose(theta[k_mid, f], phi)  # full weight from mid-swing
    assert np.all(theta[t < step.t_touchdown_s, 1 - f] == 0.0)  # the stance foot is not rotated
    k_after = np.argmin(abs(t - (step.t_touchdown_s + 0.5)))
    np.testing.assert_allclose(theta[k_after, f], np.asarray(phi) * math.exp(-1.0), rtol=0.02)
    # points rotated back by the model's R(φ) land on the planned (h, z) of the plan
    S = np.zeros((3, 5, 3, 3))
    S[:, 3 + f, 0] = [0.3, 0.1, 0.02]  # swing contact point
    S[:, 4 - f, 0] = 0.0  # stance contact at the origin of T
    th = np.zeros((3, 2, 2))
    th[:, f, 0] = 0.12
    out = compensate_stage_samples(S, th, 0.01)
    c, s = math.cos(0.12), math.sin(0.12)
    h, z = out[1, 3 + f, 0, 0], out[1, 3 + f, 0, 2]
    assert c * h + s * z == pytest.approx(0.3, abs=1e-12)
    assert -s * h + c * z == pytest.approx(0.02, abs=1e-12)
    assert out[1, 3 + f, 0, 1] == pytest.approx(0.1)  # y untouched by the x rotation
    assert np.array_equal(compensate_stage_samples(S, np.zeros((3, 2, 2)), 0.01), S)


def test_a_lengthened_step_lands_on_the_ground_of_the_tilted_model():
    """With the landing compensation, the modification ΔL of the swing foot turns with the
    foot: its contact point's height in I, at the model's own inclination, does not depend
    on ΔL (before, a step lengthened by 0.2 m on a robot tilted by 0.2 rad landed 40 mm deep
    in the model's ground and kicked it up)."""
    tr = synthetic_stepping_trajectories(duration_s=2.0, step_length_m=0.15)
    t0 = 0.3
    step = tr.step_choice(t0)
    f = step.foot
    phi = 0.2
    cfg = PredictionModelConfig(sole_stiffness_N_per_m=K_C, sole_damping_Ns_per_m=D_C,
                                landing_compensation=(1.0, 0.0))
    pp = PredictionProblem(tr, t0, 1.0, cfg, step, inclination_rad=(phi, 0.0))
    t_half = t0 + 0.5 * pp.dt_s * np.arange(2 * pp.n_steps + 1)
    mid = 0.5 * (step.t_liftoff_s + step.t_touchdown_s)
    js = np.flatnonzero((t_half > mid + 0.02) & (t_half < step.t_touchdown_s))  # θ = φ
    assert js.size > 5
    o = D_CONTACT + 5 * f
    c, s_ = math.cos(phi), math.sin(phi)
    for dL in (-0.15, 0.1, 0.25):
        a = pp.D[0, js, o] + dL * pp.D[0, js, D_BASIS + 2 * f]
        b = pp.D[0, js, o + 2] + dL * pp.D[0, js, D_BASIS_Z + 2 * f]
        a0, b0 = pp.D[0, js, o], pp.D[0, js, o + 2]
        np.testing.assert_allclose(-s_ * a + c * b, -s_ * a0 + c * b0, atol=1e-9)
        # and the horizontal place in I moves by ΔL times the quintic's progress
        beta = pp.basis[js, 0, 0]
        np.testing.assert_allclose((c * a + s_ * b) - (c * a0 + s_ * b0), dL * beta, atol=1e-9)
    # the spatial model sees the same ground contact: standing still it matches the planar one
    X = pp.simulate_planar(0, [0.0, phi, 0.0, 0.0], 0.2)
    Xs = pp.simulate_spatial([0.0, phi, 0.0, 0.0, 0.0, 0.0], (0.2, 0.0))
    np.testing.assert_allclose(Xs[:, 1], X[:, 1], rtol=0.02)

def test_landing_compensation_follows_the_extrapolated_inclination():
    """The controller rotates the swing target by the current inclination, so the model
    extrapolates φ with its rate until touch-down (saturated), then leaks that value."""
    tr = synthetic_stepping_trajectories(duration_s=2.0, step_length_m=0.15)
    step = tr.step_choice(0.3)
    f = step.foot
    t = 0.3 + 0.0025 * np.arange(481)
    phi, rate = (0.10, 0.0), (0.25, 0.0)
    theta = landing_compensation_angles(tr, t, phi, (1.0, 1.0), 0.5, rate, 0.35)
    mid = 0.5 * (step.t_liftoff_s + step.t_touchdown_s)
    k = np.flatnonzero((t > mid) & (t < step.t_touchdown_s))
    np.testing.assert_allclose(theta[k, f, 0], np.minimum(0.35, 0.10 + 0.25 * (t[k] - 0.3)))
    at_td = min(0.35, 0.10 + 0.25 * (step.t_touchdown_s - 0.3))
    k_after = np.argmin(abs(t - (step.t_touchdown_s + 0.5)))
    assert theta[k_after, f, 0] == pytest.approx(at_td * math.exp(-1.0), rel=0.02)
    # saturated like the controller
    sat = landing_compensation_angles(tr, t, (0.3, 0.0), (1.0, 1.0), 0.5, (2.0, 0.0), 0.35)
    assert np.max(np.abs(sat)) == pytest.approx(0.35)
    # a zero rate is the constant inclination; NaN is refused
    np.testing.assert_array_equal(
        landing_compensation_angles(tr, t, phi, (1.0, 1.0), 0.5, (0.0, 0.0), 0.35),
        landing_compensation_angles(tr, t, phi, (1.0, 1.0), 0.5))
    with pytest.raises(ValueError):
        landing_compensation_angles(tr, t, phi, (1.0, 1.0), 0.5, (math.nan, 0.0))


@pytest.mark.parametrize("direction", ["up", "down"])
def test_a_planned_step_up_or_down_leaves_the_model_at_rest(direction):
    """Walking up (or down) two 0.1 m stairs as planned, with no disturbance: the rising
    swing foot is never inside the model's ground, and the model's free response from rest
    stays upright over every 1 s horizon (with the touch-down height as the ground from
    lift-off on, the rising foot was 0.1 m inside a step's plane and launched the model)."""
    import dataclasses

    from lola.planning import step_source as ss
    from lola.planning.ideal_motion import plan_ideal_motion
    from lola.planning.prediction_trajectories import build_prediction_trajectories
    from lola.planning.types import Footstep

    p = ss.walk_straight(8, 0.3)
    sign = 1.0 if direction == "up" else -1.0
    steps = [dataclasses.replace(s, z_m=sign * (0.1 * (i >= 1) + 0.1 * (i >= 3)))
             for i, s in enumerate(p.steps)]
    motion = plan_ideal_motion(dataclasses.replace(p, steps=tuple(steps)))
    config = PredictionModelConfig()
    worst_pen, worst_phi, worst_z = 0.0, 0.0, 0.0
    levels = set()
    # as the controller does: T and the data from the decision time on (T's origin at the
    # stance foot, so that z is not φ times a long lever arm)
    for t0 in np.arange(motion.times_s[0] + 0.1, motion.t_end_s - 1.2, 0.25):
        tr = build_prediction_trajectories(motion, float(t0), float(t0) + 1.2)
        levels.update(np.round(tr.r_T[3:, :, 2][tr.in_contact] + tr.origin_W[2], 3).tolist())
        # planned contact points on or above their ground (1 mm: the grid's interpolation)
        worst_pen = max(worst_pen, float(np.max(tr.ground_z_T - tr.r_T[3:, :, 2])))
        pb = PredictionProblem(tr, float(t0), 1.0, config)
        z_rest = pb.static_sinkage_m()
        for axis in (0, 1):
            X = pb.simulate_planar(axis, [z_rest, 0.0, 0.0, 0.0])
            worst_phi = max(worst_phi, float(np.max(np.abs(X[:, 1]))))
            worst_z = max(worst_z, float(np.max(np.abs(X[:, 0] - z_rest))))
    assert {0.0, 0.2} <= {round(abs(v), 3) for v in levels}  # the contacts change level
    assert worst_pen < 1e-3
    assert math.degrees(worst_phi) < 1.5
    assert worst_z < 0.005, worst_z
