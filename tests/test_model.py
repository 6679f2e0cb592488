"""Tests of the LOLA model (models/lola.sdf) and lola.robot.model."""

from __future__ import annotations

import logging

import numpy as np
import pytest
from pydrake.geometry import Box, Capsule, Cylinder, Role, Sphere
from pydrake.math import RigidTransform
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import (
    AddMultibodyPlant,
    MultibodyPlant,
    MultibodyPlantConfig,
)
from pydrake.systems.framework import DiagramBuilder

from lola.robot import make_model
from lola.robot import parameters as P
from lola.robot.model import (
    MODEL_URL,
    actuated_joint_positions,
    add_ground,
    add_lola,
    foot_centre_in_sole_m,
    lola_joint_names,
    model_directory,
    sole_contact_parameters,
    standing_configuration,
)
from lola.robot.ssv_model import ROBOT_SSVS, make_ssv


@pytest.fixture(scope="module")
def plant_only():
    """A finalized plant with LOLA and the ground, with a SceneGraph."""
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(
        MultibodyPlantConfig(time_step=1e-3, contact_model="point",
                             discrete_contact_approximation="sap"), builder)
    instance = add_lola(plant)
    add_ground(plant)
    plant.Finalize()
    diagram = builder.Build()
    return diagram, plant, scene_graph, instance


def test_parses_through_package_url():
    plant = MultibodyPlant(1e-3)
    parser = Parser(plant)
    parser.package_map().AddPackageXml(str(model_directory() / "package.xml"))
    instances = parser.AddModelsFromUrl(MODEL_URL)
    assert len(instances) == 1
    plant.Finalize()
    assert plant.num_actuators() == 24
    # Floating base: the upper body is the only free body and it is not welded.
    bases = plant.GetFloatingBaseBodies()
    assert [plant.get_body(b).name() for b in bases] == [P.BASE_BODY]
    assert plant.num_positions() == 7 + 24 and plant.num_velocities() == 6 + 24


def test_sdf_is_up_to_date():
    assert make_model.sdf_path().read_text() == make_model.make_sdf()


def test_actuators_in_joint_order_with_pd_gains(plant_only):
    _, plant, _, instance = plant_only
    indices = plant.GetJointActuatorIndices(instance)
    joints = [plant.get_joint_actuator(i).joint().name() for i in indices]
    assert tuple(joints) == P.JOINT_NAMES == lola_joint_names()
    for i, spec in zip(indices, P.JOINTS):
        act = plant.get_joint_actuator(i)
        assert act.has_controller()
        gains = act.get_controller_gains()
        assert gains.p > 0.0 and gains.d > 0.0
        assert act.effort_limit() == pytest.approx(spec.effort_limit_Nm)
        assert act.default_reflected_inertia() > 0.0


def test_joints_follow_the_table(plant_only):
    _, plant, _, instance = plant_only
    for spec in P.JOINTS:
        joint = plant.GetJointByName(spec.name, instance)
        assert joint.type_name() == "revolute"
        assert joint.parent_body().name() == spec.parent
        assert joint.child_body().name() == spec.child
        np.testing.assert_allclose(joint.revolute_axis(), spec.axis, atol=1e-12)
        assert joint.position_lower_limits()[0] == pytest.approx(spec.lower_rad, abs=1e-6)
        assert joint.position_upper_limits()[0] == pytest.approx(spec.upper_rad, abs=1e-6)


def test_mass_and_com(plant_only):
    _, plant, _, instance = plant_only
    ctx = plant.CreateDefaultContext()
    mass = plant.CalcTotalMass(ctx, [instance])
    assert 55.0 <= mass <= 65.0
    plant.SetPositions(ctx, standing_configuration(plant))
    com = plant.CalcCenterOfMassPositionInWorld(ctx, [instance])
    assert 0.9 <= com[2] <= 1.1
    # Every body has positive mass and a positive-definite inertia.
    for body_index in plant.GetBodyIndices(instance):
        body = plant.get_body(body_index)
        assert body.default_mass() > 0.0
        inertia = body.default_rotational_inertia().CopyToFullMatrix3()
        assert np.all(np.linalg.eigvalsh(inertia) > 0.0)


def _max_z_of_shape(shape, X_WG: RigidTransform) -> float:
    """Highest world z of a primitive shape at pose X_WG (independent oracle)."""
    R, p = X_WG.rotation().matrix(), X_WG.translation()
    if isinstance(shape, Sphere):
        return p[2] + shape.radius()
    if isinstance(shape, Box):
        half = np.array([shape.width(), shape.depth(), shape.height()]) / 2
        corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        return float(np.max((corners * half) @ R.T[:, 2] + p[2]))
    if isinstance(shape, (Capsule, Cylinder)):
        axis_z = R[2, 2] * shape.length() / 2
        if isinstance(shape, Capsule):
            return p[2] + abs(axis_z) + shape.radius()
        return p[2] + abs(axis_z) + shape.radius() * np.hypot(R[2, 0], R[2, 1])
    raise AssertionError(f"unexpected shape {shape}")


def test_standing_height_and_frames(plant_only):
    diagram, plant, scene_graph, instance = plant_only
    ctx = diagram.CreateDefaultContext()
    pctx = plant.GetMyMutableContextFromRoot(ctx)
    plant.SetPositions(pctx, standing_configuration(plant))
    inspector = scene_graph.model_inspector()
    head = plant.GetBodyByName("head", instance)
    X_WH = plant.EvalBodyPoseInWorld(pctx, head)
    top = -np.inf
    for gid in (plant.GetVisualGeometriesForBody(head)
                + plant.GetCollisionGeometriesForBody(head)):
        X_HG = inspector.GetPoseInFrame(gid)
        top = max(top, _max_z_of_shape(inspector.GetShape(gid), X_WH @ X_HG))
    soles = {s: plant.GetFrameByName(f"{s}_sole", instance).CalcPoseInWorld(pctx)
             for s in ("right", "left")}
    sole_z = np.mean([X.translation()[2] for X in soles.values()])
    assert 1.75 <= top - sole_z <= 1.85
    for side, X_WS in soles.items():
        # Soles flat on z = 0, 0.18 m apart, directly below the ankle (F/T) frame.
        assert X_WS.translation()[2] == pytest.approx(0.0, abs=1e-9)
        np.testing.assert_allclose(X_WS.rotation().matrix(), np.eye(3), atol=1e-9)
        X_WF = plant.GetFrameByName(f"{side}_ft_sensor", instance).CalcPoseInWorld(pctx)
        np.testing.assert_allclose(X_WF.translation() - X_WS.translation(),
                                   [0.0, 0.0, P.ANKLE_HEIGHT_M], atol=1e-9)
        assert plant.GetFrameByName(f"{side}_sole", instance).body().name() == f"{side}_foot"
    assert soles["left"].translation()[1] - soles["right"].translation()[1] == pytest.approx(
        P.HIP_SPACING_M)
    imu = plant.GetFrameByName("imu", instance)
    assert imu.body().name() == P.BASE_BODY


@pytest.mark.parametrize("knee_bend_rad", [0.0, 0.5])
def test_standing_configuration_is_flat_and_balanced(plant_only, knee_bend_rad):
    _, plant, _, instance = plant_only
    q = standing_configuration(plant, knee_bend_rad=knee_bend_rad, com_offset_x_m=0.01)
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, q)
    centre = np.zeros(2)
    for side, sign in (("right", 1.0), ("left", -1.0)):
        X_WS = plant.GetFrameByName(f"{side}_sole", instance).CalcPoseInWorld(ctx)
        assert X_WS.translation()[2] == pytest.approx(0.0, abs=1e-9)
        np.testing.assert_allclose(X_WS.rotation().matrix(), np.eye(3), atol=1e-9)
        centre += 0.5 * (X_WS.translation()[:2] + foot_centre_in_sole_m())
        knee = plant.GetJointByName(f"{side}_knee_flexion", instance).get_angle(ctx)
        assert knee == pytest.approx(sign * knee_bend_rad, abs=1e-12)
    X_WB = plant.EvalBodyPoseInWorld(ctx, plant.GetBodyByName(P.BASE_BODY, instance))
    np.testing.assert_allclose(X_WB.rotation().matrix(), np.eye(3), atol=1e-12)
    com = plant.CalcCenterOfMassPositionInWorld(ctx, [instance])
    assert com[0] == pytest.approx(centre[0] + 0.01, abs=1e-6)
    assert com[1] == pytest.approx(centre[1], abs=1e-9)
    qa = actuated_joint_positions(plant, q, instance)
    assert np.all(qa >= P.LOWER_LIMITS_RAD) and np.all(qa <= P.UPPER_LIMITS_RAD)


def test_collision_filters_and_no_self_contact_when_standing(plant_only):
    diagram, plant, scene_graph, instance = plant_only
    inspector = scene_graph.model_inspector()

    def gid(body: str, index: int = 0):
        return plant.GetCollisionGeometriesForBody(plant.GetBodyByName(body, instance))[index]

    assert inspector.CollisionFiltered(gid("right_thigh"), gid("right_shank"))
    assert inspector.CollisionFiltered(gid("right_shank"), gid("right_foot"))
    assert inspector.CollisionFiltered(gid("upper_body"), gid("right_upper_arm"))
    assert not inspector.CollisionFiltered(gid("right_thigh"), gid("left_thigh"))
    assert not inspector.CollisionFiltered(gid("right_shank"), gid("left_shank"))
    assert not inspector.CollisionFiltered(gid("right_foot"), gid("left_foot"))
    assert not inspector.CollisionFiltered(gid("right_forearm"), gid("upper_body"))


def test_no_self_contact_when_standing():
    """At the standing configuration no two robot geometries are within 5 mm."""
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(MultibodyPlantConfig(time_step=1e-3), builder)
    instance = add_lola(plant)
    plant.Finalize()
    diagram = builder.Build()
    ctx = diagram.CreateDefaultContext()
    pctx = plant.GetMyMutableContextFromRoot(ctx)
    for knee_bend_rad in (0.0, 0.6):
        q = standing_configuration(plant, knee_bend_rad, model_instance=instance)
        plant.SetPositions(pctx, q)
        query = plant.get_geometry_query_input_port().Eval(pctx)
        pairs = query.ComputeSignedDistancePairwiseClosestPoints(max_distance=0.005)
        inspector = scene_graph.model_inspector()
        close = [(inspector.GetName(p.id_A), inspector.GetName(p.id_B), p.distance) for p in pairs]
        assert close == []


def test_ssv_model_geometry_matches_sdf(plant_only):
    _, plant, scene_graph, instance = plant_only
    inspector = scene_graph.model_inspector()
    for body_name in {s.body for s in ROBOT_SSVS}:
        body = plant.GetBodyByName(body_name, instance)
        shapes = [inspector.GetShape(g) for g in plant.GetCollisionGeometriesForBody(body)
                  if "ssv_" in inspector.GetName(g)]  # not the soles' contact points
        n_ssv = sum(isinstance(s, (Sphere, Capsule)) for s in shapes)
        assert n_ssv == sum(s.body == body_name for s in ROBOT_SSVS)
    with pytest.raises(ValueError):
        make_ssv("head", "line", [[0, 0, 0]], 0.1)
    with pytest.raises(ValueError):
        make_ssv("head", "point", [[0, 0, 0]], -0.1)


def test_sole_points_act_as_a_uniform_layer(plant_only):
    """Each foot part's sole: five contact points whose stiffnesses sum to the part's
    share (by area) of the design stiffness, centred on the part, with the tilt
    stiffnesses of a uniform layer, and corners on the outline.

    Oracle: a uniform layer of stiffness k over an L x W rectangle has tilt
    stiffnesses k L^2 / 12 and k W^2 / 12 about its centre lines.
    """
    _, plant, scene_graph, instance = plant_only
    inspector = scene_graph.model_inspector()
    for side in ("right", "left"):
        total = 0.0
        for body_name, length in ((P.FOOT_BODIES[side], P.FOOT_HEEL_LENGTH_M),
                                  (P.TOE_BODIES[side], P.TOE_LENGTH_M)):
            body = plant.GetBodyByName(body_name, instance)
            pts, ks = [], []
            for g in plant.GetCollisionGeometriesForBody(body):
                if "sole_" not in inspector.GetName(g):
                    continue
                shape = inspector.GetShape(g)
                assert isinstance(shape, Sphere)
                props = inspector.GetProximityProperties(g)
                assert not props.HasGroup("hydroelastic")
                ks.append(props.GetProperty("material", "point_contact_stiffness"))
                pts.append(inspector.GetPoseInFrame(g).translation()
                           - [0.0, 0.0, shape.radius()])
            pts, ks = np.array(pts), np.array(ks)
            assert len(ks) == len(make_model.SOLE_CONTACT_POINTS) == 5
            k_part = (make_model.SOLE_STIFFNESS_DESIGN_N_PER_M * length * P.FOOT_WIDTH_M
                      / make_model.SOLE_AREA_M2)
            assert ks.sum() == pytest.approx(k_part, rel=1e-9)
            centre = ks @ pts / ks.sum()
            assert np.all(np.abs(pts[:, 2] - pts[0, 2]) < 1e-12)  # one plane
            d = pts - centre
            assert ks @ d[:, 0] ** 2 == pytest.approx(k_part * length ** 2 / 12, rel=1e-9)
            assert ks @ d[:, 1] ** 2 == pytest.approx(k_part * P.FOOT_WIDTH_M ** 2 / 12,
                                                      rel=1e-9)
            assert ks @ (d[:, 0] * d[:, 1]) == pytest.approx(0.0, abs=1e-9)
            extent = pts.max(axis=0) - pts.min(axis=0)
            assert extent[:2] == pytest.approx([length, P.FOOT_WIDTH_M], abs=1e-12)
            total += ks.sum()
        assert total == pytest.approx(make_model.SOLE_STIFFNESS_DESIGN_N_PER_M, rel=1e-9)


def test_sole_contact_fallback(tmp_path, caplog):
    with caplog.at_level(logging.WARNING, logger="lola.robot.model"):
        params = sole_contact_parameters(tmp_path / "missing.json")
    assert params.stiffness_N_per_m == P.SOLE_STIFFNESS_N_PER_M_ESTIMATE
    assert "estimate" in caplog.text
    default = sole_contact_parameters()
    assert default.stiffness_N_per_m > 0.0 and default.damping_Ns_per_m > 0.0


def test_stands_one_second_with_sap():
    from lola.robot.sole_identification import build_standing_sim

    sim = build_standing_sim(time_step_s=1e-3, approximation="sap")
    plant, instance, q0, simulator = sim.plant, sim.instance, sim.q0, sim.simulator
    pctx = plant.GetMyMutableContextFromRoot(simulator.get_mutable_context())
    simulator.AdvanceTo(1.0)
    q = plant.GetPositions(pctx)
    base = plant.GetBodyByName(P.BASE_BODY, instance)
    X_WB = plant.EvalBodyPoseInWorld(pctx, base)
    # Did not fall: base within 5 mm of where it started, upright within 10 mrad.
    assert np.linalg.norm(X_WB.translation() - q0[4:7]) < 5e-3
    tilt = np.arccos(np.clip(X_WB.rotation().matrix()[2, 2], -1.0, 1.0))
    assert tilt < 0.01
    err = actuated_joint_positions(plant, q, instance) - actuated_joint_positions(plant, q0,
                                                                                 instance)
    assert np.max(np.abs(err)) < 5e-3
    contact = plant.get_contact_results_output_port().Eval(pctx)
    # Normal force magnitudes (the force's sign depends on the pair's order).
    assert contact.num_point_pair_contacts() == 4 * len(make_model.SOLE_CONTACT_POINTS)
    fz = sum(abs(contact.point_pair_contact_info(i).contact_force()[2])
             for i in range(contact.num_point_pair_contacts()))
    weight = plant.CalcTotalMass(pctx, [instance]) * 9.81
    assert fz == pytest.approx(weight, rel=0.02)


def test_sole_identification_matches_the_design():
    """Identified sole stiffness and damping vs the design values.

    Oracle: the sole's contact points are linear springs in parallel whose
    stiffnesses sum to the design stiffness per foot; SAP's linear dissipation
    gives d = relaxation_time * k.
    """
    from lola.robot.sole_identification import identify_sole_contact

    result = identify_sole_contact(settle_s=0.5, bounce_s=0.2)
    k_design = make_model.SOLE_STIFFNESS_DESIGN_N_PER_M
    assert result["k_c_N_per_m"] == pytest.approx(k_design, rel=0.05)
    for side in ("right", "left"):
        fit = result["least_squares_fit"][side]
        assert fit["k_N_per_m"] == pytest.approx(k_design, rel=0.05)
        assert fit["d_Ns_per_m"] == pytest.approx(
            make_model.SOLE_RELAXATION_TIME_S * fit["k_N_per_m"], rel=0.1)
        static = result["static"][side]
        assert static["force_N"] == pytest.approx(result["robot_mass_kg"] * 9.81 / 2, rel=0.02)
    # The bounce's damping ratio: Kelvin-Voigt tau omega / 2 plus the implicit
    # (backward-Euler-like) step's numerical damping, dt omega / 2.
    omega = result["bounce"]["omega_n_rad_per_s"]
    zeta_expected = (make_model.SOLE_RELAXATION_TIME_S + result["time_step_s"]) * omega / 2
    assert result["bounce"]["zeta"] == pytest.approx(zeta_expected, rel=0.15)
    # The committed parameters agree with a fresh identification.
    committed = sole_contact_parameters()
    assert committed.stiffness_N_per_m == pytest.approx(result["k_c_N_per_m"], rel=0.02)
    assert committed.damping_Ns_per_m == pytest.approx(result["d_c_Ns_per_m"], rel=0.1)


@pytest.mark.parametrize("phase_s", [0.0, 2.5e-4, 5e-4, 7.5e-4])
def test_damped_oscillation_between_samples(phase_s):
    """A damped oscillation sampled at 1 ms, half period ~10 samples, at four phases.

    Oracle: x = c + exp(-zeta wn t) sin(wd t + phi); timing its extrema to the
    sample would err by up to a sample in ten.
    """
    from lola.robot.sole_identification import damped_oscillation

    zeta, omega_n = 0.55, 370.0
    omega_d = omega_n * np.sqrt(1.0 - zeta**2)
    t = np.arange(1, 120) * 1e-3 + phase_s
    x = 1e-7 + 2e-5 * np.exp(-zeta * omega_n * t) * np.sin(omega_d * t + 0.7)
    z, w = damped_oscillation(t, x)
    assert z == pytest.approx(zeta, rel=1e-3)
    assert w == pytest.approx(omega_n, rel=1e-3)
    with pytest.raises(ValueError, match="extrema"):
        damped_oscillation(t, np.exp(-t / 0.01))


def test_ground_and_scenery_properties():
    from lola.robot.model import rigid_contact_properties

    props = rigid_contact_properties(0.7)
    assert props.GetProperty("material", "relaxation_time") == 0.0
    assert props.GetProperty("material", "coulomb_friction").dynamic_friction() == 0.7
    with pytest.raises(ValueError):
        rigid_contact_properties(0.0)
    with pytest.raises(ValueError):
        add_ground(MultibodyPlant(1e-3))  # no SceneGraph
