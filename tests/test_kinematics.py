"""The compiled kinematic tree (lola.robot.kinematics) against MultibodyPlant."""

import numpy as np
import pytest
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable, PrismaticJoint, SpatialInertia

from lola.control.inverse_kinematics import VelocityIK
from lola.robot.kinematics import (
    forward_kinematics,
    momentum_matrix,
    point_jacobian,
    tree_from_plant,
)
from lola.robot.parameters import JOINT_NAMES


def _random_q(tree, rng):
    q = np.zeros(tree.nq)
    quat = rng.normal(size=4)
    q[0:4] = quat / np.linalg.norm(quat)
    q[4:7] = rng.normal(size=3)
    q[7:] = rng.uniform(-1.2, 1.2, tree.nq - 7)
    return q


@pytest.fixture(scope="module")
def tree(plant):
    return tree_from_plant(plant)


def test_tree_reads_lola(plant, tree):
    assert tree.names[0] == "upper_body" and len(tree.names) == plant.num_bodies() - 1
    assert tree.total_mass_kg == pytest.approx(plant.CalcTotalMass(plant.CreateDefaultContext()))
    for i in range(1, len(tree.names)):
        assert tree.parent[i] < i  # a parent before its children
    joints = {plant.GetJointByName(n).velocity_start() for n in JOINT_NAMES}
    assert set(tree.v_index[1:].tolist()) == joints


def test_poses_jacobians_and_momentum_equal_the_plant(plant, tree):
    ctx = plant.CreateDefaultContext()
    W = plant.world_frame()
    rng = np.random.default_rng(3)
    for _ in range(10):
        q = _random_q(tree, rng)
        plant.SetPositions(ctx, q)
        R_WB, p_WB = forward_kinematics(tree, q)
        for i, name in enumerate(tree.names):
            X = plant.GetBodyByName(name).body_frame().CalcPoseInWorld(ctx)
            np.testing.assert_allclose(R_WB[i], X.rotation().matrix(), atol=1e-12)
            np.testing.assert_allclose(p_WB[i], X.translation(), atol=1e-12)
        for name in ("upper_body", "pelvis", "right_toe", "left_shank", "right_forearm"):
            p_B = rng.normal(size=3) * 0.2
            J = plant.CalcJacobianSpatialVelocity(
                ctx, JacobianWrtVariable.kV, plant.GetBodyByName(name).body_frame(), p_B, W, W)
            np.testing.assert_allclose(point_jacobian(tree, q, tree.index(name), p_B), J,
                                       atol=1e-12)
        A, p_com = momentum_matrix(tree, q)
        np.testing.assert_allclose(A, plant.CalcMassMatrix(ctx)[0:6], atol=1e-11)
        np.testing.assert_allclose(p_com, plant.CalcCenterOfMassPositionInWorld(ctx),
                                   atol=1e-12)


def test_ik_task_kinematics_equal_the_plant(plant):
    """The IK's task Jacobian, task values and leg SSV points (compiled) against the
    plant's calls at random configurations of the IK's own model."""
    ik = VelocityIK()
    ctx = ik.plant.CreateDefaultContext()
    p, W = ik.plant, ik.plant.world_frame()
    rng = np.random.default_rng(4)
    tree = tree_from_plant(p)
    for _ in range(5):
        q = _random_q(tree, rng)
        ik.leg_distances_at(q)
        p_com, J, R_WB, soles = ik._kinematics()
        p.SetPositions(ctx, q)
        np.testing.assert_allclose(p_com, p.CalcCenterOfMassPositionInWorld(ctx), atol=1e-12)
        np.testing.assert_allclose(J[0:3], p.CalcJacobianCenterOfMassTranslationalVelocity(
            ctx, JacobianWrtVariable.kV, W, W), atol=1e-12)
        np.testing.assert_allclose(R_WB, p.GetBodyByName("upper_body").body_frame()
                                   .CalcPoseInWorld(ctx).rotation().matrix(), atol=1e-12)
        for k, side in enumerate(("right", "left")):
            frame = p.GetFrameByName(f"{side}_sole")
            X = frame.CalcPoseInWorld(ctx)
            np.testing.assert_allclose(soles[side][0], X.rotation().matrix(), atol=1e-12)
            np.testing.assert_allclose(soles[side][1], X.translation(), atol=1e-12)
            Js = p.CalcJacobianSpatialVelocity(ctx, JacobianWrtVariable.kV, frame,
                                               np.zeros(3), W, W)
            np.testing.assert_allclose(J[6 + 6 * k:12 + 6 * k], Js, atol=1e-12)
        for n, body in enumerate(ik._ssv_body_names[b] for b in ik._ssv_body):
            frame = p.GetBodyByName(body).body_frame()
            P = p.CalcPointsPositions(ctx, frame, ik._ssv_points_B[n].T, W)
            np.testing.assert_allclose(ik._ssv_a0[n], P[:, 0], atol=1e-12)
            np.testing.assert_allclose(ik._ssv_a1[n], P[:, 1], atol=1e-12)
        # the context the IK hands out follows q_d
        np.testing.assert_array_equal(p.GetPositions(ik.context), q)


def test_tree_rejects_other_joints():
    plant = MultibodyPlant(0.0)
    a = plant.AddRigidBody("a", SpatialInertia.SolidSphereWithMass(1.0, 0.1))
    b = plant.AddRigidBody("b", SpatialInertia.SolidSphereWithMass(1.0, 0.1))
    plant.AddJoint(PrismaticJoint("slide", a.body_frame(), b.body_frame(), [1.0, 0.0, 0.0]))
    plant.Finalize()
    with pytest.raises(ValueError, match="prismatic"):
        tree_from_plant(plant)
    with pytest.raises(ValueError, match="finalized"):
        tree_from_plant(MultibodyPlant(0.0))


def test_momentum_rate_minus_weight_equals_inverse_dynamics(plant, tree):
    """All bodies' momentum rate minus weight, at a random state and acceleration.

    Oracle: MultibodyPlant's inverse dynamics without any applied force; its
    floating-base rows are the robot's momentum rate [torque about the base origin,
    force] in W, from which the weight's wrench is taken away."""
    from pydrake.multibody.tree import MultibodyForces

    from lola.robot.kinematics import TreePoses, momentum_rate_minus_weight

    rng = np.random.default_rng(3)
    ctx = plant.CreateDefaultContext()
    poses = TreePoses(tree)
    for _ in range(3):
        q = _random_q(tree, rng)
        v, vdot = rng.normal(size=tree.nv), rng.normal(size=tree.nv)
        plant.SetPositions(ctx, q)
        plant.SetVelocities(ctx, v)
        A_all = plant.CalcSpatialAccelerationsFromVdot(ctx, vdot)
        A = np.array([A_all[int(plant.GetBodyByName(n).index())].get_coeffs()
                      for n in tree.names])
        poses.update(q)
        wrench = np.zeros(6)
        momentum_rate_minus_weight(
            np.arange(len(tree.names)), A, v, poses.R_WB, poses.p_WB, poses.a_W,
            tree.parent, tree.v_index, tree.mass, tree.com_B, tree.I_cm_B,
            np.asarray(plant.gravity_field().gravity_vector(), dtype=float), wrench)
        tau = plant.CalcInverseDynamics(ctx, vdot, MultibodyForces(plant))[:6]
        weight = plant.CalcTotalMass(ctx) * plant.gravity_field().gravity_vector()
        p_com = plant.CalcCenterOfMassPositionInWorld(ctx)
        expected = np.concatenate([tau[:3] + np.cross(q[4:7], tau[3:])
                                   - np.cross(p_com, weight), tau[3:] - weight])
        np.testing.assert_allclose(wrench, expected, rtol=1e-9, atol=1e-8)
