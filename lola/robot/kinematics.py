"""LOLA's kinematic tree in compiled code: body poses, point Jacobians, the centre of mass,
the whole robot's spatial momentum matrix and bodies' momentum rates, for a robot with a quaternion floating base
and revolute joints only.

The controllers call these every millisecond; MultibodyPlant gives the same numbers (the
tests compare them to 1e-12), but each of its calls from Python costs a few µs of binding
overhead and a context update, which adds up to about a fifth of the local control's
time. The model is read once from a finalized MultibodyPlant (:func:`tree_from_plant`).

Conventions as MultibodyPlant's: q = [quaternion (w, x, y, z), p_WB (3), joint angles],
v = [w_WB (3), v_WBo (3), joint rates], both expressed in W; a Jacobian's rows are
[angular (3); translational (3)] in W. Bodies are numbered in tree order (a parent
before its children), the floating base 0.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np
from numba import njit

__all__ = ["KinematicTree", "tree_from_plant", "frames_in_tree", "TreePoses",
           "tree_poses_into", "forward_kinematics", "point_jacobian", "momentum_matrix",
           "momentum_rate_minus_weight", "frame_in_W", "cross", "mat_vec", "mat_t_vec"]


@dataclass(frozen=True)
class KinematicTree:
    """The tree's constant data (arrays indexed by body; see the module docstring).

    names: body names. parent: parent body (-1 for the base). q_index, v_index: the
    body's joint's position and velocity index (-1 for the base). R_PF, p_PF: the joint's
    parent frame F in the parent body. R_MC, p_MC: the child body in the joint's child
    frame M (X_FM is the rotation about ``axis`` by the joint angle). axis: unit joint
    axis in F. mass [kg], com_B [m] (in the body frame), I_cm_B [kg m²] (about the body's
    centre of mass, body axes). nq, nv: sizes of q and v.
    """

    names: tuple[str, ...]
    parent: np.ndarray
    q_index: np.ndarray
    v_index: np.ndarray
    R_PF: np.ndarray
    p_PF: np.ndarray
    R_MC: np.ndarray
    p_MC: np.ndarray
    axis: np.ndarray
    mass: np.ndarray
    com_B: np.ndarray
    I_cm_B: np.ndarray
    nq: int
    nv: int

    def index(self, body_name: str) -> int:
        """The index of body ``body_name``."""
        try:
            return self.names.index(body_name)
        except ValueError:
            raise ValueError(f"no body {body_name!r} in the kinematic tree") from None

    @property
    def total_mass_kg(self) -> float:
        return float(self.mass.sum())


def tree_from_plant(plant, model_instance=None) -> KinematicTree:
    """The KinematicTree of ``model_instance`` (default: the plant's only floating body's
    instance) in a finalized MultibodyPlant: one quaternion floating base and revolute
    joints. Raises ValueError for anything else (another joint type, a welded or second
    floating body in the instance)."""
    from pydrake.multibody.tree import JointIndex

    if not plant.is_finalized():
        raise ValueError("tree_from_plant: the plant must be finalized")
    joints = [plant.get_joint(JointIndex(i)) for i in range(plant.num_joints())]
    floating = [j for j in joints if j.type_name() == "quaternion_floating"
                and (model_instance is None or j.model_instance() == model_instance)]
    if len(floating) != 1:
        raise ValueError(f"tree_from_plant: expected one quaternion floating joint, found "
                         f"{len(floating)}")
    base_joint = floating[0]
    instance = base_joint.model_instance()
    base = base_joint.child_body()
    by_parent: dict[int, list] = {}
    for j in joints:
        if j.model_instance() != instance or j is base_joint:
            continue
        if j.type_name() != "revolute":
            raise ValueError(f"tree_from_plant: joint {j.name()!r} is {j.type_name()}; only "
                             "revolute joints are supported")
        by_parent.setdefault(int(j.parent_body().index()), []).append(j)
    order = [(base, None)]
    k = 0
    while k < len(order):  # breadth first: a parent before its children
        body, _ = order[k]
        for j in by_parent.get(int(body.index()), []):
            order.append((j.child_body(), j))
        k += 1
    n = len(order)
    index_of = {int(b.index()): i for i, (b, _) in enumerate(order)}
    parent = np.full(n, -1, dtype=np.int64)
    q_index = np.full(n, -1, dtype=np.int64)
    v_index = np.full(n, -1, dtype=np.int64)
    R_PF = np.tile(np.eye(3), (n, 1, 1))
    p_PF = np.zeros((n, 3))
    R_MC = np.tile(np.eye(3), (n, 1, 1))
    p_MC = np.zeros((n, 3))
    axis = np.zeros((n, 3))
    mass = np.zeros(n)
    com_B = np.zeros((n, 3))
    I_cm_B = np.zeros((n, 3, 3))
    ctx = plant.CreateDefaultContext()
    for i, (body, joint) in enumerate(order):
        M = body.CalcSpatialInertiaInBodyFrame(ctx)
        mass[i] = M.get_mass()
        com_B[i] = M.get_com()
        I_cm_B[i] = M.Shift(M.get_com()).CalcRotationalInertia().CopyToFullMatrix3()
        if joint is None:
            continue
        parent[i] = index_of[int(joint.parent_body().index())]
        q_index[i] = joint.position_start()
        v_index[i] = joint.velocity_start()
        X_PF = joint.frame_on_parent().GetFixedPoseInBodyFrame()
        X_CM = joint.frame_on_child().GetFixedPoseInBodyFrame()
        X_MC = X_CM.inverse()
        R_PF[i], p_PF[i] = X_PF.rotation().matrix(), X_PF.translation()
        R_MC[i], p_MC[i] = X_MC.rotation().matrix(), X_MC.translation()
        axis[i] = joint.revolute_axis()
    if (base_joint.position_start(), base_joint.velocity_start()) != (0, 0):
        raise ValueError("tree_from_plant: the floating base must come first in q and v")
    return KinematicTree(tuple(b.name() for b, _ in order), parent, q_index, v_index, R_PF,
                         p_PF, R_MC, p_MC, axis, mass, com_B, I_cm_B,
                         int(plant.num_positions()), int(plant.num_velocities()))


@njit(cache=True, inline="always")
def mul33(A, B, C, transpose_b=False):
    """C = A B (or A Bᵀ) of 3x3 matrices, in place."""
    for r in range(3):
        for c in range(3):
            acc = 0.0
            for k in range(3):
                acc += A[r, k] * (B[c, k] if transpose_b else B[k, c])
            C[r, c] = acc


@njit(cache=True, nogil=True)
def tree_poses_into(q, parent, q_index, R_PF, p_PF, R_MC, p_MC, axis, R_WB, p_WB, a_W, o_W):
    """Body poses (R_WB, p_WB) and joint axes a_W and joint origins o_W in W, in place."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    s = 1.0 / (w * w + x * x + y * y + z * z)
    R_WB[0, 0, 0] = 1.0 - 2.0 * s * (y * y + z * z)
    R_WB[0, 0, 1] = 2.0 * s * (x * y - z * w)
    R_WB[0, 0, 2] = 2.0 * s * (x * z + y * w)
    R_WB[0, 1, 0] = 2.0 * s * (x * y + z * w)
    R_WB[0, 1, 1] = 1.0 - 2.0 * s * (x * x + z * z)
    R_WB[0, 1, 2] = 2.0 * s * (y * z - x * w)
    R_WB[0, 2, 0] = 2.0 * s * (x * z - y * w)
    R_WB[0, 2, 1] = 2.0 * s * (y * z + x * w)
    R_WB[0, 2, 2] = 1.0 - 2.0 * s * (x * x + y * y)
    for r in range(3):
        p_WB[0, r] = q[4 + r]
        a_W[0, r] = 0.0
        o_W[0, r] = q[4 + r]
    R_WF = np.empty((3, 3))
    R_WM = np.empty((3, 3))
    Rj = np.empty((3, 3))
    for i in range(1, parent.shape[0]):
        b = parent[i]
        mul33(R_WB[b], R_PF[i], R_WF)
        for r in range(3):
            acc = p_WB[b, r]
            for k in range(3):
                acc += R_WB[b, r, k] * p_PF[i, k]
            o_W[i, r] = acc
            acc = 0.0
            for k in range(3):
                acc += R_WF[r, k] * axis[i, k]
            a_W[i, r] = acc
        # X_FM: rotation by the joint angle about the unit axis (Rodrigues)
        th = q[q_index[i]]
        ct, st = math.cos(th), math.sin(th)
        vt = 1.0 - ct
        ux, uy, uz = axis[i, 0], axis[i, 1], axis[i, 2]
        Rj[0, 0] = ct + ux * ux * vt
        Rj[0, 1] = ux * uy * vt - uz * st
        Rj[0, 2] = ux * uz * vt + uy * st
        Rj[1, 0] = uy * ux * vt + uz * st
        Rj[1, 1] = ct + uy * uy * vt
        Rj[1, 2] = uy * uz * vt - ux * st
        Rj[2, 0] = uz * ux * vt - uy * st
        Rj[2, 1] = uz * uy * vt + ux * st
        Rj[2, 2] = ct + uz * uz * vt
        mul33(R_WF, Rj, R_WM)
        mul33(R_WM, R_MC[i], R_WB[i])
        for r in range(3):
            acc = o_W[i, r]
            for k in range(3):
                acc += R_WM[r, k] * p_MC[i, k]
            p_WB[i, r] = acc


def _poses(tree: KinematicTree, q: np.ndarray):
    """(R_WB, p_WB, a_W, o_W) of :func:`tree_poses_into` at q (nq,), in new arrays."""
    q = np.ascontiguousarray(q, dtype=float)
    if q.shape != (tree.nq,):
        raise ValueError(f"q must have {tree.nq} entries, got {q.shape}")
    n = tree.parent.shape[0]
    R_WB, p_WB = np.empty((n, 3, 3)), np.empty((n, 3))
    a_W, o_W = np.empty((n, 3)), np.empty((n, 3))
    tree_poses_into(q, tree.parent, tree.q_index, tree.R_PF, tree.p_PF, tree.R_MC, tree.p_MC,
                    tree.axis, R_WB, p_WB, a_W, o_W)
    return R_WB, p_WB, a_W, o_W


def frames_in_tree(tree: KinematicTree, frames) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(body (k,) tree indices, R_BF (k, 3, 3), p_BF (k, 3)) of plant frames fixed on the
    tree's bodies: a frame's pose in W is R_WB[body] R_BF, p_WB[body] + R_WB[body] p_BF."""
    X = [f.GetFixedPoseInBodyFrame() for f in frames]
    return (np.array([tree.index(f.body().name()) for f in frames], dtype=np.int64),
            np.array([x.rotation().matrix() for x in X]).reshape(-1, 3, 3),
            np.array([x.translation() for x in X]).reshape(-1, 3))


class TreePoses:
    """Every body's pose (R_WB, p_WB) and joint axis and origin (a_W, o_W) of a tree at one
    configuration, in arrays kept for reuse: :meth:`update` recomputes them in place."""

    def __init__(self, tree: KinematicTree):
        self.tree = tree
        n = tree.parent.shape[0]
        self.R_WB, self.p_WB = np.empty((n, 3, 3)), np.empty((n, 3))
        self.a_W, self.o_W = np.empty((n, 3)), np.empty((n, 3))

    def update(self, q: np.ndarray) -> None:
        """The arrays at configuration q (nq,)."""
        t = self.tree
        tree_poses_into(np.ascontiguousarray(q, dtype=float), t.parent, t.q_index, t.R_PF, t.p_PF,
            t.R_MC, t.p_MC, t.axis, self.R_WB, self.p_WB, self.a_W, self.o_W)

    def momentum(self, A: np.ndarray, p_com: np.ndarray) -> None:
        """A (6, nv) and p_com (3,) of :func:`momentum_matrix` at the last update, in place."""
        t = self.tree
        momentum_matrix_kernel(self.R_WB, self.p_WB, t.parent, t.v_index, self.a_W, self.o_W,
                               t.mass, t.com_B, t.I_cm_B, A, p_com)


def forward_kinematics(tree: KinematicTree, q: np.ndarray):
    """(R_WB (n, 3, 3), p_WB (n, 3)) of every body at configuration q (nq,)."""
    return _poses(tree, q)[:2]


@njit(cache=True, nogil=True)
def point_jacobian_kernel(b, p, parent, v_index, a_W, o_W, J):
    """J (6, nv) of a point at p (W) fixed on body b, rows [w; v] in W, into J (zeroed
    here)."""
    for r in range(6):
        for c in range(J.shape[1]):
            J[r, c] = 0.0
    i = b
    while i > 0:
        c = v_index[i]
        ax, ay, az = a_W[i, 0], a_W[i, 1], a_W[i, 2]
        dx, dy, dz = p[0] - o_W[i, 0], p[1] - o_W[i, 1], p[2] - o_W[i, 2]
        J[0, c] = ax
        J[1, c] = ay
        J[2, c] = az
        J[3, c] = ay * dz - az * dy
        J[4, c] = az * dx - ax * dz
        J[5, c] = ax * dy - ay * dx
        i = parent[i]
    # the floating base: w (columns 0-2) and v_WBo (3-5), both in W
    dx, dy, dz = p[0] - o_W[0, 0], p[1] - o_W[0, 1], p[2] - o_W[0, 2]
    for r in range(3):
        J[r, r] = 1.0
        J[3 + r, 3 + r] = 1.0
    # v += w x d: the columns of -[d]x
    J[3, 1] = dz
    J[3, 2] = -dy
    J[4, 0] = -dz
    J[4, 2] = dx
    J[5, 0] = dy
    J[5, 1] = -dx


def point_jacobian(tree: KinematicTree, q: np.ndarray, body: int,
                   p_B: np.ndarray | None = None) -> np.ndarray:
    """J (6, nv) of the point p_B (body frame; default its origin) fixed on ``body``."""
    R_WB, p_WB, a_W, o_W = _poses(tree, q)
    p = p_WB[body] + (R_WB[body] @ np.asarray(p_B, dtype=float) if p_B is not None else 0.0)
    J = np.empty((6, tree.nv))
    point_jacobian_kernel(int(body), np.ascontiguousarray(p, dtype=float), tree.parent,
                    tree.v_index, a_W, o_W, J)
    return J


@njit(cache=True, nogil=True)
def momentum_matrix_kernel(R_WB, p_WB, parent, v_index, a_W, o_W, mass, com_B, I_cm_B, A, p_com):
    """The base rows of the mass matrix, A (6, nv): A v = [L_Bo; P], the robot's angular
    momentum about the base origin and its linear momentum, in W; and p_com (3,). In
    place. Per body i (mass m, centre c, inertia I about c in W, d = c - p_WBo) and column
    (w, v_c) of its centre's Jacobian: A[0:3] += I w + d x m v_c, A[3:6] += m v_c."""
    nv = A.shape[1]
    for r in range(6):
        for c in range(nv):
            A[r, c] = 0.0
    m_tot = 0.0
    for r in range(3):
        p_com[r] = 0.0
    c_W = np.empty(3)
    I_W = np.empty((3, 3))
    T = np.empty((3, 3))
    w = np.empty(3)
    u = np.empty(3)
    for i in range(parent.shape[0]):
        m = mass[i]
        for r in range(3):
            acc = p_WB[i, r]
            for k in range(3):
                acc += R_WB[i, r, k] * com_B[i, k]
            c_W[r] = acc
            p_com[r] += m * acc
        m_tot += m
        mul33(I_cm_B[i], R_WB[i], T, True)  # I_W = R I Rᵀ
        mul33(R_WB[i], T, I_W)
        dx, dy, dz = c_W[0] - p_WB[0, 0], c_W[1] - p_WB[0, 1], c_W[2] - p_WB[0, 2]
        j = i
        while True:
            # the columns of joint j (the base: its six) for this body's centre
            n_cols = 6 if j == 0 else 1
            for col in range(n_cols):
                if j == 0:
                    c = col
                    for r in range(3):
                        w[r] = 0.0
                    if col < 3:  # w_WB: v_c = e x d
                        w[col] = 1.0
                        ex, ey, ez = w[0], w[1], w[2]
                        u[0] = m * (ey * dz - ez * dy)
                        u[1] = m * (ez * dx - ex * dz)
                        u[2] = m * (ex * dy - ey * dx)
                    else:  # v_WBo: v_c = e
                        u[0] = m if col == 3 else 0.0
                        u[1] = m if col == 4 else 0.0
                        u[2] = m if col == 5 else 0.0
                else:
                    c = v_index[j]
                    ax, ay, az = a_W[j, 0], a_W[j, 1], a_W[j, 2]
                    rx, ry, rz = c_W[0] - o_W[j, 0], c_W[1] - o_W[j, 1], c_W[2] - o_W[j, 2]
                    w[0], w[1], w[2] = ax, ay, az
                    u[0] = m * (ay * rz - az * ry)
                    u[1] = m * (az * rx - ax * rz)
                    u[2] = m * (ax * ry - ay * rx)
                A[0, c] += I_W[0, 0] * w[0] + I_W[0, 1] * w[1] + I_W[0, 2] * w[2] \
                    + dy * u[2] - dz * u[1]
                A[1, c] += I_W[1, 0] * w[0] + I_W[1, 1] * w[1] + I_W[1, 2] * w[2] \
                    + dz * u[0] - dx * u[2]
                A[2, c] += I_W[2, 0] * w[0] + I_W[2, 1] * w[1] + I_W[2, 2] * w[2] \
                    + dx * u[1] - dy * u[0]
                A[3, c] += u[0]
                A[4, c] += u[1]
                A[5, c] += u[2]
            if j == 0:
                break
            j = parent[j]
    for r in range(3):
        p_com[r] /= m_tot


@njit(cache=True, inline="always")
def cross(a0, a1, a2, b0, b1, b2):
    """(a0, a1, a2) x (b0, b1, b2)."""
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@njit(cache=True, inline="always")
def mat_vec(R, x0, x1, x2):
    """R (3, 3) times (x0, x1, x2)."""
    return (R[0, 0] * x0 + R[0, 1] * x1 + R[0, 2] * x2,
            R[1, 0] * x0 + R[1, 1] * x1 + R[1, 2] * x2,
            R[2, 0] * x0 + R[2, 1] * x1 + R[2, 2] * x2)


@njit(cache=True, inline="always")
def mat_t_vec(R, x0, x1, x2):
    """R (3, 3) transposed times (x0, x1, x2)."""
    return (R[0, 0] * x0 + R[1, 0] * x1 + R[2, 0] * x2,
            R[0, 1] * x0 + R[1, 1] * x1 + R[2, 1] * x2,
            R[0, 2] * x0 + R[1, 2] * x1 + R[2, 2] * x2)


@njit(cache=True, inline="always")
def frame_in_W(R_WB, p_WB, b, R_BF, p_BF):
    """The pose (R (3, 3), p (3,)) in W of a frame fixed at (R_BF, p_BF) on body b."""
    R = np.empty((3, 3))
    for r in range(3):
        for c in range(3):
            R[r, c] = R_WB[b, r, 0] * R_BF[0, c] + R_WB[b, r, 1] * R_BF[1, c] \
                + R_WB[b, r, 2] * R_BF[2, c]
    d = mat_vec(R_WB[b], p_BF[0], p_BF[1], p_BF[2])
    return R, (p_WB[b, 0] + d[0], p_WB[b, 1] + d[1], p_WB[b, 2] + d[2])


@njit(cache=True, nogil=True)
def momentum_rate_minus_weight(bodies, A_bodies, v, R_WB, p_WB, a_W, parent, v_index, mass,
                               com_B, I_cm_B, g_W, wrench):
    """Add to ``wrench`` [torque about W's origin (3), force (3)], in W, the bodies'
    spatial momentum rate minus their weight: the wrench all other forces on them sum
    to (Newton-Euler). bodies: tree indices; A_bodies (n, 6): their spatial accelerations
    [alpha, a_Bo] in W; v: the velocities; R_WB .. a_W: the poses and joint axes
    (TreePoses); g_W: gravity."""
    for s in range(bodies.shape[0]):
        b = bodies[s]
        # the body's angular velocity, in W
        w0, w1, w2 = v[0], v[1], v[2]
        i = b
        while i > 0:
            qd = v[v_index[i]]
            ax, ay, az = a_W[i, 0], a_W[i, 1], a_W[i, 2]
            w0 += ax * qd
            w1 += ay * qd
            w2 += az * qd
            i = parent[i]
        r = mat_vec(R_WB[b], com_B[b, 0], com_B[b, 1], com_B[b, 2])
        pc0, pc1, pc2 = p_WB[b, 0] + r[0], p_WB[b, 1] + r[1], p_WB[b, 2] + r[2]
        m = mass[b]
        al0, al1, al2 = A_bodies[s, 0], A_bodies[s, 1], A_bodies[s, 2]
        # a_cm = a_Bo + alpha x r + w x (w x r)
        c1 = cross(al0, al1, al2, r[0], r[1], r[2])
        wr = cross(w0, w1, w2, r[0], r[1], r[2])
        c2 = cross(w0, w1, w2, wr[0], wr[1], wr[2])
        # momentum rate minus weight: m (a_cm - g), and its moment about W's origin
        h0 = m * (A_bodies[s, 3] + c1[0] + c2[0] - g_W[0])
        h1 = m * (A_bodies[s, 4] + c1[1] + c2[1] - g_W[1])
        h2 = m * (A_bodies[s, 5] + c1[2] + c2[2] - g_W[2])
        # d/dt (I w) = I alpha + w x I w, with I = R I_B R^T
        I_B = I_cm_B[b]
        wb = mat_t_vec(R_WB[b], w0, w1, w2)
        ab = mat_t_vec(R_WB[b], al0, al1, al2)
        iw = mat_vec(I_B, wb[0], wb[1], wb[2])
        ia = mat_vec(I_B, ab[0], ab[1], ab[2])
        Iw = mat_vec(R_WB[b], iw[0], iw[1], iw[2])
        Ia = mat_vec(R_WB[b], ia[0], ia[1], ia[2])
        gy = cross(w0, w1, w2, Iw[0], Iw[1], Iw[2])
        c = cross(pc0, pc1, pc2, h0, h1, h2)
        wrench[0] += c[0] + Ia[0] + gy[0]
        wrench[1] += c[1] + Ia[1] + gy[1]
        wrench[2] += c[2] + Ia[2] + gy[2]
        wrench[3] += h0
        wrench[4] += h1
        wrench[5] += h2


def momentum_matrix(tree: KinematicTree, q: np.ndarray):
    """(A (6, nv), p_WCoM (3,)): A = M[0:6], the mass matrix's base rows (A v is the
    robot's spatial momentum [L_Bo; P] about the base origin, in W), and the centre of
    mass."""
    R_WB, p_WB, a_W, o_W = _poses(tree, q)
    A, p_com = np.empty((6, tree.nv)), np.empty(3)
    momentum_matrix_kernel(R_WB, p_WB, tree.parent, tree.v_index, a_W, o_W, tree.mass, tree.com_B,
              tree.I_cm_B, A, p_com)
    return A, p_com
