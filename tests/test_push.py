"""The push system: a rectangular force pulse on a body, applied by the plant's steps."""

import numpy as np
import pytest
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.multibody.tree import SpatialInertia
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

import lola.systems.push as push_module
from lola.systems.push import Push, PushConfig

DT_S = 1e-3


def _pushed_steps(config: PushConfig, n_steps: int, monkeypatch):
    """(indices k of the plant steps k dt whose applied force is nonzero, their force along
    x, the times the output was computed)."""
    calls = []
    calc = Push._CalcForce

    def counting(self, context, output):
        calls.append(context.get_time())
        calc(self, context, output)

    monkeypatch.setattr(push_module.Push, "_CalcForce", counting)
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(MultibodyPlantConfig(time_step=DT_S), builder)
    plant.AddRigidBody("ball", SpatialInertia.SolidSphereWithMass(1.0, 0.1))
    plant.Finalize()
    push = builder.AddSystem(Push(plant, "ball", config))
    builder.Connect(push.get_output_port(0), plant.get_applied_spatial_force_input_port())
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.Initialize()
    port = plant.get_applied_spatial_force_input_port()
    forces = []
    for k in range(n_steps):
        simulator.AdvanceTo(max(0.0, (k - 0.01) * DT_S))  # before the plant's step k
        context = plant.GetMyContextFromRoot(simulator.get_context())
        forces.append(port.Eval(context)[0].F_Bq_W.translational()[0])
    forces = np.array(forces)
    return np.nonzero(forces)[0], forces, calls


@pytest.mark.parametrize("time_s, first, last", [(0.05, 50, 69), (0.0504, 51, 70), (0.029, 29, 48),
                                                 (0.0, 0, 19)])
def test_push_acts_in_the_steps_inside_the_pulse(time_s, first, last, monkeypatch):
    config = PushConfig(impulse_Ns=2.0, duration_s=0.02, time_s=time_s)
    steps, forces, calls = _pushed_steps(config, 120, monkeypatch)
    assert steps.tolist() == list(range(first, last + 1))  # t in [time_s, time_s + 0.02)
    assert forces[steps] == pytest.approx(100.0)  # 2 N s over 0.02 s
    assert forces[steps].sum() * DT_S == pytest.approx(2.0)
    # computed at the start and at its events (every duration_s), not at every step
    assert len(calls) <= 2 + 120 * DT_S / 0.02


def test_several_pulses_each_act_in_their_own_steps(monkeypatch):
    configs = [PushConfig(impulse_Ns=2.0, duration_s=0.02, time_s=0.01),
               PushConfig(impulse_Ns=0.0, duration_s=0.02, time_s=0.03),  # off
               PushConfig(impulse_Ns=1.0, duration_s=0.01, time_s=0.06),
               PushConfig(impulse_Ns=1.0, duration_s=0.02, time_s=0.065)]  # overlaps
    steps, forces, _ = _pushed_steps(configs, 120, monkeypatch)
    assert steps.tolist() == list(range(10, 30)) + list(range(60, 85))
    assert forces[10:30] == pytest.approx(100.0)
    assert forces[60:65] == pytest.approx(100.0)
    assert forces[65:70] == pytest.approx(150.0)  # the two add up
    assert forces[70:85] == pytest.approx(50.0)
    assert forces.sum() * DT_S == pytest.approx(4.0)


def test_push_rejects_bad_settings():
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(MultibodyPlantConfig(time_step=DT_S), builder)
    plant.AddRigidBody("ball", SpatialInertia.SolidSphereWithMass(1.0, 0.1))
    plant.Finalize()
    for bad in (PushConfig(impulse_Ns=1.0, duration_s=0.0), PushConfig(impulse_Ns=np.nan),
                PushConfig(impulse_Ns=1.0, time_s=-1.0)):
        with pytest.raises(ValueError):
            Push(plant, "ball", bad)
