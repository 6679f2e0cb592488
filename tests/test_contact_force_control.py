"""Contact force control: the numba kernel used by local control (update_vector) equals
the reference implementation (update_contact_force_control) on random inputs."""

from dataclasses import replace

import numpy as np
import pytest

from lola.control.contact_force_control import (
    SIDES,
    ContactForceControlConfig,
    ContactForceControlState,
    config_vector,
    update_contact_force_control,
    update_vector,
)
from lola.rotations import rpy_to_matrix


def _random_inputs(rng, planned):
    p_S = {"right": np.array([0.0, -0.09, 0.0]) + rng.normal(0, 0.05, 3),
           "left": np.array([0.1, 0.09, 0.0]) + rng.normal(0, 0.05, 3)}
    R_S = {s: rpy_to_matrix(rng.normal(0, 0.1, 3)) for s in SIDES}
    wrench = {s: np.concatenate([rng.normal(0, 20, 3), rng.normal(0, 30, 2),
                                 [rng.uniform(-50, 600)]]) for s in SIDES}
    return dict(
        p_WCoP_ref=np.array([0.05, 0.0, 0.0]) + rng.normal(0, 0.05, 3),
        p_WS=p_S, R_WS=R_S, planned_contact=planned, measured_wrench_S=wrench,
        inclination_rad=rng.normal(0, 0.05, 2), inclination_rate_rad_per_s=rng.normal(0, 0.3, 2),
        total_normal_force_N=588.6, swing_weight={s: rng.uniform() for s in SIDES})


@pytest.mark.parametrize("landing", [False, True])
def test_kernel_matches_reference(landing):
    rng = np.random.default_rng(7)
    cfg = replace(ContactForceControlConfig(), landing_compensation=landing,
                  landing_compensation_axes=[0.5, 1.0], max_moment_Nm=60.0)
    c = config_vector(cfg)
    for trial in range(300):
        planned = {"right": bool(rng.uniform() < 0.7), "left": bool(rng.uniform() < 0.7)}
        kw = _random_inputs(rng, planned)
        if trial % 50 == 7:
            kw["measured_wrench_S"]["left"][2] = np.nan
        if trial % 50 == 11:
            kw["inclination_rad"] = np.array([np.nan, 0.0])
        x = rng.normal(0, 0.01, 10)
        ref, diag = update_contact_force_control(ContactForceControlState.from_vector(x), cfg,
                                                 1e-3, **kw)
        out, moment, f_d, tau_d, contact = update_vector(
            x, c, 1e-3, kw["p_WCoP_ref"], np.array([kw["p_WS"][s] for s in SIDES]),
            np.array([kw["R_WS"][s] for s in SIDES]), np.array([planned[s] for s in SIDES]),
            np.array([kw["measured_wrench_S"][s] for s in SIDES]), kw["inclination_rad"],
            kw["inclination_rate_rad_per_s"], kw["total_normal_force_N"],
            np.array([kw["swing_weight"][s] for s in SIDES]))
        np.testing.assert_allclose(out, ref.to_vector(), rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(moment, diag["moment_Nm"], rtol=1e-12, atol=1e-12)
        for k, s in enumerate(SIDES):
            assert f_d[k] == pytest.approx(diag["desired_force_N"][s], rel=1e-12, abs=1e-9)
            np.testing.assert_allclose(tau_d[k], diag["desired_torque_Nm"][s], rtol=1e-12,
                                       atol=1e-9)
            assert bool(contact[k]) == bool(diag["contact"][s])


def test_kernel_off_gives_zero():
    c = config_vector(replace(ContactForceControlConfig(), enabled=False))
    out = update_vector(np.ones(10), c, 1e-3, np.zeros(3), np.zeros((2, 3)),
                        np.stack([np.eye(3)] * 2), np.ones(2, dtype=bool), np.zeros((2, 6)),
                        np.zeros(2), np.zeros(2), 500.0, np.zeros(2))[0]
    np.testing.assert_array_equal(out, np.zeros(10))


@pytest.mark.parametrize("cop_x_m, r_pitch", [(0.0, 0.0), (0.12, 0.0), (-0.08, 0.0),
                                              (0.05, -0.1), (0.12, -0.04)])
def test_landing_compensation_lands_where_planned_on_the_tilted_robot(cop_x_m, r_pitch):
    """The real robot is the commanded one (upper body upright, stance sole rotated by its
    modification r about its origin) moved rigidly so that the stance foot meets the real
    one, tilted by alpha = phi + r about its CoP (flat when r = -phi; on its toe when it
    leans there). The swing target lands where planned on that robot."""
    from lola.rotations import rotation_vector_to_matrix

    phi = 0.1
    cfg = replace(ContactForceControlConfig(), landing_compensation=True,
                  landing_compensation_axes=[1.0, 1.0], landing_time_constant_s=1e-3)
    fz = 580.0
    p_S = {"right": np.array([0.0, -0.09, 0.0]), "left": np.array([0.05, 0.09, 0.0])}
    R_S = {s: np.eye(3) for s in SIDES}
    wrench = {"right": np.array([0.0, -cop_x_m * fz, 0.0, 0.0, 0.0, fz]),
              "left": np.zeros(6)}
    start = ContactForceControlState.zero()
    start.rotation_rad["right"] = np.array([0.0, r_pitch])
    state, _ = update_contact_force_control(
        start, cfg, 1e-3, p_WCoP_ref=p_S["right"], p_WS=p_S,
        R_WS=R_S, planned_contact={"right": True, "left": False}, measured_wrench_S=wrench,
        inclination_rad=np.array([0.0, phi]), inclination_rate_rad_per_s=np.zeros(2),
        total_normal_force_N=fz, swing_weight={"right": 0.0, "left": 1.0})
    pivot = p_S["right"] + np.array([cop_x_m, 0.0, 0.0])
    commanded = p_S["left"] + state.position_m["left"]
    # commanded stance sole back to flat (about its origin), then tilted by alpha about the CoP
    flat = p_S["right"] + rotation_vector_to_matrix([0.0, -r_pitch, 0.0]) @ (
        commanded - p_S["right"])
    landed = pivot + rotation_vector_to_matrix([0.0, phi + r_pitch, 0.0]) @ (flat - pivot)
    np.testing.assert_allclose(landed, p_S["left"], atol=1e-9)


def test_a_long_step_on_a_leaning_robot_lands_where_planned_and_its_offset_leaks_out():
    """A step 0.35 m ahead on a robot leaning 0.21 rad needs a landing offset of about 7 cm,
    more than the force control's height limit: it is not cut there, and in stance it
    leaks out instead of jumping to the limit. The kernel agrees with the reference."""
    from lola.rotations import rotation_vector_to_matrix

    phi, fz = 0.21, 580.0
    cfg = replace(ContactForceControlConfig(), landing_compensation=True,
                  landing_compensation_axes=[0.0, 1.0], landing_time_constant_s=1e-3)
    c = config_vector(cfg)
    p_S = {"right": np.array([0.0, -0.09, 0.0]), "left": np.array([0.35, 0.09, 0.0])}
    R_S = {s: np.eye(3) for s in SIDES}
    wrench = {"right": np.array([0.0, 0.0, 0.0, 0.0, 0.0, fz]), "left": np.zeros(6)}

    def both(state, planned):
        kw = dict(p_WCoP_ref=p_S["right"], p_WS=p_S, R_WS=R_S, planned_contact=planned,
                  measured_wrench_S=wrench, inclination_rad=np.array([0.0, phi]),
                  inclination_rate_rad_per_s=np.zeros(2), total_normal_force_N=fz,
                  swing_weight={"right": 0.0, "left": 1.0})
        ref, _ = update_contact_force_control(state, cfg, 1e-3, **kw)
        out = update_vector(state.to_vector(), c, 1e-3, kw["p_WCoP_ref"],
                            np.array([p_S[s] for s in SIDES]),
                            np.array([R_S[s] for s in SIDES]),
                            np.array([planned[s] for s in SIDES]),
                            np.array([wrench[s] for s in SIDES]), kw["inclination_rad"],
                            kw["inclination_rate_rad_per_s"], fz, np.array([0.0, 1.0]))[0]
        np.testing.assert_allclose(out, ref.to_vector(), rtol=1e-12, atol=1e-15)
        return ref

    swing = both(ContactForceControlState.zero(), {"right": True, "left": False})
    dz = swing.position_m["left"][2]
    assert dz > 1.5 * cfg.max_height_m
    commanded = p_S["left"] + swing.position_m["left"]
    landed = p_S["right"] + rotation_vector_to_matrix([0.0, phi, 0.0]) @ (
        commanded - p_S["right"])
    np.testing.assert_allclose(landed, p_S["left"], atol=1e-9)
    stance = both(swing, {"right": True, "left": True})
    leak = 1e-3 / cfg.leak_time_constant_s
    assert stance.position_m["left"][2] == pytest.approx(dz * (1.0 - leak), abs=1e-6)
