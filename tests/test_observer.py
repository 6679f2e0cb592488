"""State observer (paper 5.2): EKF on the nonlinear planar models."""

import logging
import math

import numpy as np
import pytest

from lola.planning.prediction_trajectories import synthetic_stepping_trajectories
from lola.stabilization.observer import (
    InclinationObserver,
    ObserverConfig,
    inclinations_from_orientation,
)
from lola.stabilization.prediction.config import PredictionModelConfig
from lola.stabilization.prediction.problem import PredictionProblem

MODEL = PredictionModelConfig(sole_stiffness_N_per_m=5e5, sole_damping_Ns_per_m=3e3,
                              dt_s=0.001)
TAU = (5.0, -5.0)  # true constant disturbance torques [N m] (unknown to the observer)


@pytest.fixture(scope="module")
def truth():
    tr = synthetic_stepping_trajectories(duration_s=2.6, step_length_m=0.1)
    pp = PredictionProblem(tr, 0.2, 2.0, MODEL, disturbance_torque_Nm=TAU)
    z0 = np.array([pp.static_sinkage_m(), 0.01, 0.0, 0.05])
    X = np.stack([pp.simulate_planar(ax, z0) for ax in (0, 1)])
    return tr, pp.times_s, X


def _run(truth, corrupt=None, seed=0):
    tr, t, X = truth
    rng = np.random.default_rng(seed)
    obs = InclinationObserver(ObserverConfig(model=MODEL))
    est = []
    for k in range(1, len(t)):
        phi = X[:, k, 1] + rng.normal(0, 2e-3, 2)
        rate = X[:, k, 3] + rng.normal(0, 1e-2, 2)
        if corrupt is not None:
            corrupt(k, phi, rate)
        e = obs.update(t[k], phi, rate, tr)
        est.append(e)
    return obs, est


def test_observer_converges_and_estimates_the_disturbance(truth):
    tr, t, X = truth
    obs, est = _run(truth)
    Z = np.stack([e.z for e in est])  # (n, 2, 4)
    tau = np.stack([e.disturbance_Nm for e in est])
    last = slice(-1000, None)  # the last second
    err = Z[last] - np.transpose(X[:, 1:], (1, 0, 2))[last]
    assert np.sqrt(np.mean(err[:, :, 1] ** 2)) < 5e-4  # inclination [rad], noise 2e-3
    assert np.sqrt(np.mean(err[:, :, 3] ** 2)) < 1e-2  # rate [rad/s], noise 1e-2
    assert np.sqrt(np.mean(err[:, :, 0] ** 2)) < 1e-4  # z [m], never measured
    # τ_d is well observable in x; in y the stiff double-support contacts (about 8e3 N m/rad)
    # hide a few N m below the inclination noise, so only its size and sign are checked
    mean_tau = np.mean(tau[last], axis=0)
    assert mean_tau[0] == pytest.approx(TAU[0], rel=0.25)
    assert mean_tau[1] == pytest.approx(TAU[1], abs=4.0)
    assert est[-1].n_rejected == 0 and est[-1].used.all()


def test_observer_rejects_nan_and_out_of_range_samples(truth, caplog):
    tr, t, X = truth

    def corrupt(k, phi, rate):
        if 500 <= k < 600:
            phi[0] = math.nan
        if 700 <= k < 720:
            rate[1] = 50.0  # beyond max_abs_rate_rad_per_s
        if 900 <= k < 905:
            phi[:] = math.nan
            rate[:] = math.inf

    with caplog.at_level(logging.WARNING, logger="lola.stabilization.observer"):
        obs, est = _run(truth, corrupt)
    Z = np.stack([e.z for e in est])
    assert np.all(np.isfinite(Z))
    assert not est[550 - 1].used[0, 0] and est[550 - 1].used[0, 1]
    assert not est[710 - 1].used[1, 1]
    assert est[-1].n_rejected == 100 + 20 + 5
    warnings = [r for r in caplog.records if "rejected" in r.getMessage()]
    assert 1 <= len(warnings) <= 2  # rate-limited (one per second of samples)
    # during the gaps the prediction holds the estimate close to the truth
    truthZ = np.transpose(X[:, 1:], (1, 0, 2))
    assert np.max(np.abs(Z[500:600, 0, 1] - truthZ[500:600, 0, 1])) < 5e-3
    assert np.max(np.abs(Z[-500:, :, 1] - truthZ[-500:, :, 1])) < 2e-3


def test_observer_rejects_bad_time_step(truth):
    tr, _, _ = truth
    obs = InclinationObserver(ObserverConfig(model=MODEL))
    with pytest.raises(ValueError):
        obs.update(0.1, [0.0, 0.0], [0.0, 0.0], tr, dt_s=0.0)
    with pytest.raises(ValueError):
        obs.reset(z_x=[0.0, math.nan, 0.0, 0.0])


def _Ry(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _Rx(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _Rz(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


@pytest.mark.parametrize("yaw", [0.0, 0.7, -2.5])
def test_inclinations_from_orientation(yaw):
    px, py = 0.12, -0.07
    R = _Rz(yaw) @ _Ry(px) @ _Rx(-py)
    phi, rate = inclinations_from_orientation(R, np.zeros(3), yaw)
    assert phi == pytest.approx([px, py], abs=1e-12)
    # forward tilt makes the body z axis lean toward +x of the heading
    ez = _Rz(-yaw) @ R[:, 2]
    assert ez[0] > 0 and ez[1] < 0
    # rates from a finite-difference angular velocity
    dpx, dpy, h = 0.3, -0.2, 1e-6
    R2 = _Rz(yaw) @ _Ry(px + dpx * h) @ _Rx(-(py + dpy * h))
    W = (R2 - R) / h @ R.T  # skew(ω) in W
    w = np.array([W[2, 1], W[0, 2], W[1, 0]])
    _, rate = inclinations_from_orientation(R, w, yaw)
    assert rate == pytest.approx([dpx, dpy], abs=1e-5)


@pytest.mark.parametrize("phi", [-0.2, 0.05, 0.3])
def test_state_is_reexpressed_when_the_frame_moves(phi):
    """One configuration, two frames T: the points' heights agree after the re-expression,
    and so do their vertical velocities."""
    from lola.stabilization.observer import reexpress_in_frame

    def rot(p):
        c, s = math.cos(p), math.sin(p)
        return np.array([[c, s], [-s, c]])

    def rot_d(p):
        c, s = math.cos(p), math.sin(p)
        return np.array([[-s, c], [-c, -s]])

    x1 = np.array([0.004, phi, -0.03, 0.4, 7.0])
    delta = np.array([0.17, 0.02])  # origin of T2 in T1 (along h, up)
    x2 = reexpress_in_frame(x1, *delta)
    assert x2[1] == x1[1] and x2[3] == x1[3] and x2[4] == x1[4]
    for r2 in (np.array([0.3, 0.9]), np.array([-0.1, 0.05]), np.zeros(2)):
        r1 = r2 + delta
        p1 = rot(phi) @ r1 + np.array([0.0, x1[0]])  # in the inertial frame of T1
        p2 = rot(phi) @ r2 + np.array([0.0, x2[0]]) + delta  # same frame, from T2
        assert p2[1] == pytest.approx(p1[1], abs=1e-12)
        v1 = x1[3] * rot_d(phi) @ r1 + np.array([0.0, x1[2]])
        v2 = x2[3] * rot_d(phi) @ r2 + np.array([0.0, x2[2]])
        assert v2[1] == pytest.approx(v1[1], abs=1e-12)


def test_measurements_do_not_correct_the_vertical_states(truth):
    """The inclination measurements update φ, φ̇ and τ_d only: z and ż follow the model
    (a noisy innovation once drove them into a flight of metres, through their weak
    correlation with φ). The same step with very different measurements gives the same
    z, ż and different inclinations."""
    tr, t, X = truth
    out = []
    for bias in (0.0, 0.05):
        obs, _ = _run(truth, seed=3)  # the same filter state before the step
        e = obs.update(t[-1] + 1e-3, X[:, -1, 1] + bias, X[:, -1, 3] - 10 * bias, tr)
        out.append(e.z)
    assert np.array_equal(out[0][:, [0, 2]], out[1][:, [0, 2]])
    assert np.all(np.abs(out[0][:, 1] - out[1][:, 1]) > 1e-4)


def test_a_non_finite_estimate_restarts_upright(truth, caplog):
    """Trajectories that make the model step non-finite: the filter logs an error and
    restarts upright (P0); its output stays finite."""
    import dataclasses

    tr, t, X = truth
    # the ground 1e300 m up: the contact force overflows to inf
    tr_bad = dataclasses.replace(tr, ground_z_T=np.full_like(tr.ground_z_T, 1e300))
    obs = InclinationObserver(ObserverConfig(model=MODEL))
    obs.update(t[1], X[:, 1, 1], X[:, 1, 3], tr)
    with caplog.at_level(logging.ERROR, logger="lola.stabilization.observer"):
        e = obs.update(t[2], X[:, 2, 1], X[:, 2, 3], tr_bad)
    assert "non-finite estimate" in caplog.text
    assert np.all(e.z == 0.0) and np.all(e.disturbance_Nm == 0.0)
    assert np.all(np.isfinite(e.std)) and np.all(np.isfinite(obs.state_vector()))


@pytest.mark.slow
def test_observer_follows_the_plants_true_inclinations_in_a_pushed_walk():
    """The observer in the simulated push-recovery walk (a 15 N s push at 1.5 s, in the
    first steps) against the upper body's inclinations computed from the plant's state
    (MultibodyPlant's body pose, the prediction models' convention R_y(φx) R_x(−φy) in
    the body's heading axes): at most 1 mrad apart (measured 0.22 mrad in x, 0.21 in y)
    while the push tilts the robot forward by more than 0.02 rad (measured 0.031)."""
    from lola.diagram import build_walk_diagram
    from lola.scenario import DIAGRAMS_DIR, load_scenario
    from lola.experiment import simulate
    from lola.robot.parameters import BASE_BODY

    walk = build_walk_diagram(load_scenario(
        DIAGRAMS_DIR / "push_recovery.yaml",
        text="{push: {time_s: 1.5, impulse_Ns: 15.0}, obstacles: []}"))
    simulate(walk, 3.0)
    assert not walk.monitor.fell
    plant = walk.plant
    context = plant.CreateDefaultContext()
    body = plant.GetBodyByName(BASE_BODY)
    t = np.asarray(walk.monitor.t)
    true_phi = []
    for q in walk.monitor.q:
        plant.SetPositions(context, q)
        R = plant.EvalBodyPoseInWorld(context, body).rotation().matrix()
        yaw = math.atan2(R[1, 0], R[0, 0])
        ez = _Rz(-yaw) @ R[:, 2]  # the body z axis in its heading axes
        true_phi.append([math.atan2(ez[0], ez[2]), math.asin(ez[1])])
    true_phi = np.array(true_phi)
    log = walk.observer_log.FindLog(walk.simulator.get_context())
    est = np.stack([np.interp(t, log.sample_times(), log.data()[k]) for k in (1, 5)], axis=1)
    after_start = t > 0.05
    err = np.abs(est - true_phi)[after_start]
    pushed = (t > 1.5) & (t < 2.5)
    assert np.max(np.abs(true_phi[pushed, 0])) > 0.02
    assert np.max(err) < 1e-3, np.max(err, axis=0)
