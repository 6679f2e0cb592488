"""Identify the simulated sole's vertical stiffness and damping (per foot).

The model's soles are compliant contact points (``lola.robot.make_model``);
their effective linear spring-damper per foot is measured in the real
simulation of the whole robot standing on the rigid floor:

1. static: LOLA stands still (PD joints holding the standing configuration);
   the normal force F of each foot and the sinkage delta of its sole (the sole
   area centroid below z = 0) give ``k_static = F / delta``;
2. dynamic: the settled robot gets a small downward velocity of its floating
   base; the vertical bounce of the robot on its two soles decays. A
   second-order fit of the sampled sinkage deviation (its two poles) gives the
   damping ratio zeta and natural frequency omega_n of a mass m (the robot) on
   two feet: ``k_dyn = m omega_n^2 / 2``, ``d = zeta m omega_n``;
3. a least-squares fit ``F = k delta + d delta_dot + c`` of each foot's force
   over the bounce is reported as a cross-check.

The result used by the prediction model is k_c = k_static, d_c = d (bounce).
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass

import numpy as np
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlant, MultibodyPlantConfig
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from lola.robot import parameters as P
from lola.robot.model import (
    CONTACT_MODEL,
    SIDES,
    actuated_joint_positions,
    add_ground,
    add_lola,
    desired_state,
    foot_centre_in_sole_m,
    standing_configuration,
)

logger = logging.getLogger(__name__)
GRAVITY_M_PER_S2 = 9.81


@dataclass
class StandingSim:
    """A standing LOLA: diagram, simulator, plant, model instance, standing q."""

    diagram: object
    simulator: Simulator
    plant: MultibodyPlant
    instance: object
    q0: np.ndarray


def build_standing_sim(
    time_step_s: float = 1e-3, approximation: str = "sap", knee_bend_rad: float = 0.0
) -> StandingSim:
    """LOLA on the floor with its PD joints holding ``standing_configuration``."""
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(
        MultibodyPlantConfig(time_step=time_step_s, contact_model=CONTACT_MODEL,
                             discrete_contact_approximation=approximation), builder)
    instance = add_lola(plant)
    add_ground(plant)
    plant.Finalize()
    q0 = standing_configuration(plant, knee_bend_rad=knee_bend_rad, model_instance=instance)
    source = builder.AddSystem(ConstantVectorSource(desired_state(plant, q0, instance)))
    builder.Connect(source.get_output_port(), plant.get_desired_state_input_port(instance))
    diagram = builder.Build()
    simulator = Simulator(diagram)
    pctx = plant.GetMyMutableContextFromRoot(simulator.get_mutable_context())
    plant.SetPositions(pctx, q0)
    simulator.Initialize()
    return StandingSim(diagram, simulator, plant, instance, q0)


def foot_normal_forces_N(plant: MultibodyPlant, plant_context) -> dict[str, float]:
    """Normal (z) contact force [N] of the floor on each foot (heel part + toe)."""
    contact = plant.get_contact_results_output_port().Eval(plant_context)
    bodies = {}
    for side in SIDES:
        for name in (P.FOOT_BODIES[side], P.TOE_BODIES[side]):
            bodies[plant.GetBodyByName(name).index()] = side
    out = {side: 0.0 for side in SIDES}
    for i in range(contact.num_point_pair_contacts()):
        info = contact.point_pair_contact_info(i)
        for body_index in (info.bodyA_index(), info.bodyB_index()):
            if body_index in bodies:
                out[bodies[body_index]] += abs(info.contact_force()[2])
    return out


def sole_sinkage(plant: MultibodyPlant, plant_context) -> dict[str, tuple[float, float]]:
    """Per foot: (sinkage [m], sinkage rate [m/s]) of the sole area centroid below z = 0."""
    centre = np.array([*foot_centre_in_sole_m(), 0.0])
    out = {}
    for side in SIDES:
        frame = plant.GetFrameByName(f"{side}_sole")
        X_WS = frame.CalcPoseInWorld(plant_context)
        p = X_WS @ centre
        body = frame.body()
        V = body.EvalSpatialVelocityInWorld(plant_context)
        p_WBo = body.EvalPoseInWorld(plant_context).translation()
        v = V.translational() + np.cross(V.rotational(), p - p_WBo)
        out[side] = (-float(p[2]), -float(v[2]))
    return out


def _extrema(x: np.ndarray) -> np.ndarray:
    """Indices of the alternating-sign extrema of x between its zero crossings."""
    sign = np.sign(x)
    idx = []
    start = 0
    for i in range(1, len(x)):
        if sign[i] != sign[i - 1] and sign[i] != 0:
            if i - start > 2:
                idx.append(start + int(np.argmax(np.abs(x[start:i]))))
            start = i
    return np.array(idx, dtype=int)


def damped_oscillation(t_s: np.ndarray, x: np.ndarray,
                       floor_fraction: float = 1e-3) -> tuple[float, float]:
    """Damping ratio and natural frequency [rad/s] of a decaying oscillation x(t).

    A sampled second-order response obeys x[n] = c + a1 x[n-1] + a2 x[n-2]
    exactly, at any phase of the samples; a1, a2 (least squares, from the first
    extremum until |x| stays below floor_fraction of it) give the poles
    z = exp(s h), s = -zeta omega_n +- i omega_n sqrt(1 - zeta^2). Timing the
    extrema instead would quantize a half period of ten samples to 10 %.
    """
    x = np.asarray(x, dtype=float)
    idx = _extrema(x)
    if len(idx) < 2:
        raise ValueError("oscillation has fewer than two extrema; cannot identify damping")
    start = max(int(idx[0]), 2)
    above = np.nonzero(np.abs(x) >= floor_fraction * abs(x[idx[0]]))[0]
    stop = int(above[-1]) + 1
    if stop - start < 6:
        raise ValueError("oscillation decays within 6 samples; cannot identify damping")
    h = float(np.mean(np.diff(t_s)))
    A = np.column_stack([np.ones(stop - start), x[start - 1:stop - 1], x[start - 2:stop - 2]])
    _, a1, a2 = np.linalg.lstsq(A, x[start:stop], rcond=None)[0]
    poles = np.roots([1.0, -a1, -a2]).astype(complex)
    if abs(poles[0].imag) < 1e-12 or np.any(np.abs(poles) >= 1.0):
        raise ValueError(f"response is not a decaying oscillation (poles {poles})")
    s = np.log(poles[0]) / h
    omega_n = abs(s)
    return float(-s.real / omega_n), float(omega_n)


def identify_sole_contact(
    time_step_s: float = 1e-3,
    approximation: str = "sap",
    settle_s: float = 1.5,
    bounce_velocity_m_per_s: float = 0.02,
    bounce_s: float = 0.25,
) -> dict:
    """Identify k_c [N/m] and d_c [N s/m] per foot in the standing simulation."""
    sim = build_standing_sim(time_step_s, approximation)
    plant, simulator = sim.plant, sim.simulator
    pctx = plant.GetMyMutableContextFromRoot(simulator.get_mutable_context())
    mass = plant.CalcTotalMass(pctx, [sim.instance])
    t0 = time.perf_counter()
    simulator.AdvanceTo(settle_s)
    wall = time.perf_counter() - t0
    forces = foot_normal_forces_N(plant, pctx)
    sink = sole_sinkage(plant, pctx)
    k_static = {s: forces[s] / sink[s][0] for s in SIDES}
    # Bounce: push the base down, record sinkage and force per foot.
    v = plant.GetVelocities(pctx)
    base = plant.GetBodyByName(P.BASE_BODY, sim.instance)
    v[base.floating_velocities_start_in_v() + 5] -= bounce_velocity_m_per_s  # [w, v]: v_z
    plant.SetVelocities(pctx, v)
    n = int(round(bounce_s / time_step_s))
    t = np.empty(n)
    delta = np.empty((n, 2))
    rate = np.empty((n, 2))
    force = np.empty((n, 2))
    t_start = simulator.get_context().get_time()
    for i in range(n):
        simulator.AdvanceTo(t_start + (i + 1) * time_step_s)
        t[i] = simulator.get_context().get_time()
        s, f = sole_sinkage(plant, pctx), foot_normal_forces_N(plant, pctx)
        for j, side in enumerate(SIDES):
            delta[i, j], rate[i, j] = s[side]
            force[i, j] = f[side]
    dev = delta.mean(axis=1) - np.mean([sink[s][0] for s in SIDES])
    zeta, omega_n = damped_oscillation(t, dev)
    k_dyn = mass * omega_n**2 / 2.0
    d_dyn = zeta * mass * omega_n
    fit = {}
    for j, side in enumerate(SIDES):
        A = np.column_stack([delta[:, j], rate[:, j], np.ones(n)])
        coef, *_ = np.linalg.lstsq(A, force[:, j], rcond=None)
        fit[side] = {"k_N_per_m": float(coef[0]), "d_Ns_per_m": float(coef[1])}
    k_c = float(np.mean(list(k_static.values())))
    return {
        "k_c_N_per_m": k_c,
        "d_c_Ns_per_m": float(d_dyn),
        "method": (
            f"whole-robot standing simulation ({approximation}, {time_step_s * 1e3:g} ms, "
            f"{CONTACT_MODEL}): k_c = static foot force / sole sinkage; d_c from the "
            "second-order fit of a vertical bounce (d = zeta m omega_n, m = robot mass, "
            "two feet)"
        ),
        "approximation": approximation,
        "time_step_s": time_step_s,
        "robot_mass_kg": mass,
        "static": {
            side: {"force_N": forces[side], "sinkage_m": sink[side][0],
                   "k_N_per_m": k_static[side]} for side in SIDES
        },
        "bounce": {"zeta": zeta, "omega_n_rad_per_s": omega_n, "k_dyn_N_per_m": k_dyn,
                   "initial_velocity_m_per_s": bounce_velocity_m_per_s},
        "least_squares_fit": fit,
        "settle_real_time_factor": settle_s / wall,
    }


def standing_real_time_factor(
    duration_s: float = 5.0, time_step_s: float = 1e-3, approximation: str = "sap"
) -> dict:
    """Real-time factor of LOLA standing (plant + constant desired state only).

    Reports wall-clock and process-CPU-time factors (the latter is less
    sensitive to other load on the machine).
    """
    sim = build_standing_sim(time_step_s, approximation)
    pctx = sim.plant.GetMyMutableContextFromRoot(sim.simulator.get_mutable_context())
    t0, c0 = time.perf_counter(), time.process_time()
    sim.simulator.AdvanceTo(duration_s)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    q = sim.plant.GetPositions(pctx)
    base_drift = float(np.linalg.norm(q[4:7] - sim.q0[4:7]))
    err = actuated_joint_positions(sim.plant, q, sim.instance) - actuated_joint_positions(
        sim.plant, sim.q0, sim.instance)
    return {"approximation": approximation, "time_step_s": time_step_s,
            "duration_s": duration_s, "wall_s": wall, "real_time_factor": duration_s / wall,
            "cpu_s": cpu, "cpu_real_time_factor": duration_s / cpu,
            "base_drift_m": base_drift, "max_joint_error_rad": float(np.max(np.abs(err)))}
