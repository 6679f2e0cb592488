"""Local control's worker thread (LocalControlConfig.parallel) changes nothing but time."""

import numpy as np
from pydrake.systems.analysis import Simulator

from lola.diagram import build_walk_diagram
from lola.scenario import DIAGRAMS_DIR, load_scenario


def _run(parallel: bool, t_end_s: float, interrupt_at_s: float | None = None):
    s = load_scenario(DIAGRAMS_DIR / "walk.yaml", text=(
        "{walk: {steps: 2, start_delay_s: 0.1, step_time_s: 0.5}, "
        f"local_control: {{parallel: {str(parallel).lower()}}}}}"))
    walk = build_walk_diagram(s)
    sim = Simulator(walk.diagram)
    sim.Initialize()
    if interrupt_at_s is not None:
        sim.AdvanceTo(interrupt_at_s)
        # A sensor's sample changes between the worker's start (the publish at the stop
        # time) and the update: the worker's result must not be used.
        fts = walk.station.foot_force_sensors
        state = fts.GetMyMutableContextFromRoot(sim.get_mutable_context()) \
            .get_mutable_discrete_state(0)  # the right foot's wrench
        sample = state.CopyToVector()
        sample[5] += 20.0  # right foot f_z [N]
        state.SetFromVector(sample)
    sim.AdvanceTo(t_end_s)
    ctx = sim.get_context()
    return (walk.plant.GetPositionsAndVelocities(walk.plant.GetMyContextFromRoot(ctx)),
            walk.local_control.GetOutputPort("desired_state").Eval(
                walk.local_control.GetMyContextFromRoot(ctx)),
            walk.local_control)


def test_parallel_local_control_is_bit_identical_to_sequential():
    # 0.9 s: standing, then the first step's lift-off, swing and a replan at its start.
    x_seq, u_seq, _ = _run(False, 0.9)
    x_par, u_par, local = _run(True, 0.9)
    np.testing.assert_array_equal(x_par, x_seq)
    np.testing.assert_array_equal(u_par, u_seq)
    assert 0 < local.speculation_misses <= 5  # the replans (a plan that changed) only


def test_parallel_local_control_discards_a_stale_cycle():
    x_seq, u_seq, _ = _run(False, 0.4, interrupt_at_s=0.25)
    x_par, u_par, local = _run(True, 0.4, interrupt_at_s=0.25)
    np.testing.assert_array_equal(x_par, x_seq)
    np.testing.assert_array_equal(u_par, u_seq)
    assert local.speculation_misses >= 1


def test_a_non_finite_sensor_sample_is_logged_and_never_reaches_the_joints(caplog):
    s = load_scenario(DIAGRAMS_DIR / "walk.yaml",
                      text="{walk: {steps: 2, start_delay_s: 0.1, step_time_s: 0.5}}")
    walk = build_walk_diagram(s)
    sim = Simulator(walk.diagram)
    sim.Initialize()
    sim.AdvanceTo(0.25)
    ctx = sim.get_mutable_context()
    for name, group in (("imu", 1), ("foot_force_sensors", 0)):  # IMU quaternion, right wrench
        state = walk.station.diagram.GetSubsystemByName(name).GetMyMutableContextFromRoot(ctx) \
            .get_mutable_discrete_state(group)
        state.SetFromVector(np.full(state.size(), np.nan))
    local = walk.local_control
    with caplog.at_level("WARNING", logger="lola.systems.local_control"):
        for k in range(1, 51):
            sim.AdvanceTo(0.25 + 1e-3 * k)
            u = local.GetOutputPort("desired_state").Eval(local.GetMyContextFromRoot(
                sim.get_context()))
            assert np.all(np.isfinite(u))
    text = caplog.text
    assert "non-finite sensor sample at t=0.250 s (IMU orientation, right foot wrench)" in text
    assert "finite again at t=0.251 s after 1 cycles" in text
