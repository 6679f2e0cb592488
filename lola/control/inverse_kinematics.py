"""Velocity-level inverse kinematics of LOLA (paper 3.2; Whitney 1969, Liegeois 1977).

Task space (18 coordinates, all in the world frame W):

====  ==========================================  ======
rows  task                                        unit
====  ==========================================  ======
0-2   whole-robot CoM position                    m
3-5   upper-body orientation (angular velocity)   rad
6-8   right sole orientation                      rad
9-11  right sole position                         m
12-14 left sole orientation                       rad
15-17 left sole position                          m
====  ==========================================  ======

The generalized velocities are Drake's ``v`` of the internal model (30: floating base
angular velocity w_WB and translational velocity v_WB in W, then the 24 joints).

Resolved-rate control with feedback on the task error (closed-loop inverse kinematics):
``xdot_cmd = xdot_target + K e`` with ``e = x_target - x(q_d)`` (orientation errors as
rotation vectors of ``R_target R^T`` in W), and

``qdot = J^+ xdot_cmd + (I - J^+ J) qdot_0``,

``J^+ = J^T (J J^T + lambda^2 I)^-1`` a damped pseudo-inverse. Damping (Nakamura and
Hanafusa 1986 / Chiaverini 1997): ``lambda^2 = 0`` while the smallest singular value
sigma_min of J is at least ``damping_threshold``; below it ``lambda^2 = damping_max^2 (1 -
(sigma_min / damping_threshold)^2)``. sigma_min is estimated every cycle by warm-started
inverse iteration on ``J J^T`` (a few triangular solves with its Cholesky factor), so the
undamped solution is exact away from singularities and stays finite at and beyond them
(unreachable targets). The feedback term removes the residual drift: with any lambda, ``J
J^+`` is positive definite and the error decays.

``qdot_0`` is the nullspace motion (lola.control.nullspace): ``-alpha * grad H`` with ``H =
w_limits H_limits + w_posture H_posture``; then, each as its own nullspace column ``N (.)``
with ``N = I - J^+ J``, the self-collision motion ``-alpha w_collision grad H_collision``
(leg SSV pairs with a thigh or shank closer than ``collision_activation_m``) and a
velocity-level term that minimises the vertical angular momentum about the CoM with the
shoulder-flexion joints and the pelvis rotation (Schwienbacher et al. 2011). Both yield to
the joint limits (``nullspace.yield_to_limits``): a motion that would drive a joint deeper
into its limit band fades out. The self-collision term has little authority here (with both
soles, the CoM and the upper body prescribed, only the pelvis joints move the legs relative
to each other: ``|N grad d| / |grad d|`` is about 1 % for the thigh pair); the swing foot's
reactive collision avoidance (:mod:`lola.control.collision_avoidance`) modifies the swing
foot's target instead and uses :meth:`VelocityIK.collision_task_gradient`. The kinematics
(task values, task Jacobian, leg SSV distances and their gradients) are computed once per
configuration and shared by both.

The IK integrates its own desired velocities open loop in its internal model (the
floating base of this model is virtual, as on LOLA): ``q_d <- q_d + qdot dt``
(quaternion integrated exactly), joints clamped to the software limits (5 deg inside the
hardware limits), joint velocities limited by uniform scaling of ``qdot``.
"""

from dataclasses import dataclass, field
import logging
import math

import numpy as np
from pydrake.multibody.plant import MultibodyPlant

from lola.control import nullspace as ns
from lola.control.ik_kernels import (
    body_jacobians,
    ik_cycle,
    jjt_factor,
    leg_obstacle_distances,
    pair_distance_gradients,
    point_distance_gradients,
    ssv_points_world,
    task_change_yield,
    task_gradient,
    task_kinematics,
)
from lola.geometry.ssv_kernels import KIND_LINE, KIND_POINT
from lola.planning.types import SIDES, FootState, TaskSpaceSample
from lola.robot.kinematics import frames_in_tree, tree_from_plant
from lola.robot.parameters import (
    BASE_BODY,
    COM_HEIGHT_M,
    DEG,
    HIP_SPACING_M,
    JOINT_NAMES,
    NUM_JOINTS,
)
from lola.robot.ssv_model import ROBOT_SSVS

logger = logging.getLogger(__name__)
NUM_TASKS = 18
_PART_SIZES = (3, 3, 3, 9, 9, 9, 3, 3, 3, 3, 3, 3)
_TARGET_SIZE = sum(_PART_SIZES)
#: Leg segments whose SSVs are checked left against right for self-collision.
LEG_SEGMENTS = ("thigh", "shank", "foot", "toe")


@dataclass
class VelocityIKConfig:
    """Gains and nullspace weights of :class:`VelocityIK`.

    com_gain_per_s, body_orientation_gain_per_s, foot_position_gain_per_s,
    foot_orientation_gain_per_s: feedback gains K on the task errors [1/s] (the
    effective gain is limited to 1/dt so the discrete loop cannot overshoot).
    damping_max, damping_threshold: lambda_max and the sigma_min threshold of the
    damped pseudo-inverse (mixed task units m and rad; see the module docstring).
    nullspace_gain_per_s: alpha of ``qdot_0 = -alpha grad H`` [1/s].
    w_limits, w_collision, w_posture: weights of the cost terms (0 switches a term off;
    w_collision = 0 also switches off the swing foot's reactive collision avoidance,
    lola.control.collision_avoidance).
    w_momentum: share in [0, 1] of the vertical angular momentum cancelled each cycle by
    the nullspace (0 = off, 1 = all that the selected joints can cancel). When the limit
    term is on, the momentum motion fades out as it drives a joint into its limit band
    (``nullspace.yield_to_limits``): joint limits take precedence.
    limit_band_rad: the joint-limit barrier acts within this distance of a software limit.
    collision_activation_m: leg SSV pairs closer than this are pushed apart (the thigh
    capsules' tops are about 0.04-0.047 m apart below the hips in any stance, so with 0.05
    the thigh pair is always active, weakly).
    momentum_regularization: mu of the momentum term [(kg m^2)^2], keeps it finite when
    the selected joints have little effect.
    momentum_joints: joints that cancel the vertical angular momentum.
    max_joint_velocity_rad_s: joint speed limit (estimate; LOLA's is not published),
    enforced by scaling the whole qdot.
    posture_weights, posture_nominal_rad: per-joint posture term (joint name -> weight,
    nominal angle); joints not named have weight 0.
    compute_diagnostics: compute the leg-to-leg SSV distance and the momentum of the
    output each cycle even when the terms are off (for experiments; costs ~30 us).
    """

    com_gain_per_s: float = 50.0
    body_orientation_gain_per_s: float = 50.0
    foot_position_gain_per_s: float = 50.0
    foot_orientation_gain_per_s: float = 50.0
    damping_max: float = 0.05
    damping_threshold: float = 0.05
    nullspace_gain_per_s: float = 1.0
    w_limits: float = 1.0
    w_collision: float = 3.0
    w_posture: float = 1.0
    w_momentum: float = 1.0
    limit_band_rad: float = 5.0 * DEG
    collision_activation_m: float = 0.05
    momentum_regularization: float = 1e-4
    momentum_joints: tuple[str, ...] = (
        "right_shoulder_flexion", "left_shoulder_flexion", "pelvis_rotation")
    max_joint_velocity_rad_s: float = 10.0
    posture_weights: dict = field(default_factory=lambda: {
        "head_pan": 2.0, "head_tilt": 2.0,
        "right_toe_flexion": 2.0, "left_toe_flexion": 2.0,
        "right_shoulder_flexion": 1.0, "left_shoulder_flexion": 1.0,
        "right_shoulder_adduction": 1.0, "left_shoulder_adduction": 1.0,
        "right_elbow_flexion": 1.0, "left_elbow_flexion": 1.0,
        "pelvis_rotation": 0.5, "pelvis_adduction": 0.5,
    })
    posture_nominal_rad: dict = field(default_factory=lambda: {
        "right_shoulder_adduction": -10.0 * DEG, "left_shoulder_adduction": -10.0 * DEG,
        "right_elbow_flexion": -20.0 * DEG, "left_elbow_flexion": 20.0 * DEG,
    })
    compute_diagnostics: bool = False


#: Name used by lola.systems.local_control.
IkConfig = VelocityIKConfig


@dataclass
class IKDiagnostics:
    """What the last :meth:`VelocityIK.step` saw and did.

    task_error: e (18,) [m, rad] before the step. sigma_min: estimated smallest singular
    value of J. damping_sq: lambda^2 used. lz_task, lz: vertical angular momentum about
    the CoM [kg m^2/s] of the task solution without / with the momentum term (lz is NaN
    if neither the term nor diagnostics are on). min_leg_distance_m: smallest left-right
    leg SSV distance (NaN if not computed); min_thigh_shank_distance_m: the same over the
    pairs in the collision cost (with a thigh or shank). min_limit_margin_rad: smallest
    distance of a joint to its software limit. velocity_scale: factor applied for the speed
    limit. held: the step held q_d because of bad input.
    """

    task_error: np.ndarray
    sigma_min: float = math.nan
    damping_sq: float = 0.0
    lz_task: float = math.nan
    lz: float = math.nan
    min_leg_distance_m: float = math.nan
    min_thigh_shank_distance_m: float = math.nan
    min_limit_margin_rad: float = math.nan
    velocity_scale: float = 1.0
    held: bool = False


def _rpy_matrix(rpy: np.ndarray) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll) (Drake's RollPitchYaw convention)."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), \
        math.cos(y), math.sin(y)
    return np.array([
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ])


def build_ik_plant() -> MultibodyPlant:
    """A finalized continuous MultibodyPlant holding only LOLA (no scene graph): the IK's
    internal model."""
    from lola.robot.model import add_lola

    plant = MultibodyPlant(0.0)
    add_lola(plant)
    plant.Finalize()
    return plant


class VelocityIK:
    """LOLA's velocity-level IK on an internal model (see the module docstring).

    plant: a finalized MultibodyPlant that holds LOLA (``lola.robot.model.add_lola``) and
    nothing else that moves; it is the controller's own model, never the simulation's.
    ``VelocityIK(config)`` or ``VelocityIK()`` builds that plant itself.
    q0: initial desired configuration (plant positions: 7 floating base, quaternion
    first, then the joints in the plant's order), e.g. a standing configuration; default
    ``lola.robot.model.standing_configuration(plant, knee_bend_rad=0.5)`` (call
    :meth:`reset` to start elsewhere).
    config: gains and nullspace weights.
    """

    def __init__(self, plant: MultibodyPlant | VelocityIKConfig | None = None,
                 q0: np.ndarray | None = None,
                 config: VelocityIKConfig | None = None) -> None:
        if plant is None or isinstance(plant, VelocityIKConfig):
            if plant is not None and config is not None:
                raise ValueError("pass the config once")
            config = plant if plant is not None else config
            plant = build_ik_plant()
        if q0 is None:
            from lola.robot.model import standing_configuration

            q0 = standing_configuration(plant, knee_bend_rad=0.5)
        if not plant.is_finalized():
            raise ValueError("the IK's plant must be finalized")
        self.plant = plant
        self.config = config if config is not None else VelocityIKConfig()
        self._context = plant.CreateDefaultContext()
        self._context_synced = False
        nq, nv = plant.num_positions(), plant.num_velocities()
        if nv != 6 + NUM_JOINTS or nq != 7 + NUM_JOINTS:
            raise ValueError(f"expected LOLA's 31 positions / 30 velocities, got {nq} / {nv}")
        base = plant.GetBodyByName(BASE_BODY)
        if not base.is_floating_base_body():
            raise ValueError(f"{BASE_BODY} must be the floating base")
        # The hot kinematics run in compiled code on this tree (lola.robot.kinematics);
        # the plant's context is brought to q_d only when a method asks for it.
        self._tree = tree = tree_from_plant(plant)
        if tree.names[0] != BASE_BODY:
            raise ValueError(f"{BASE_BODY} must be the root of the kinematic tree")
        nb = len(tree.names)
        self._R_WB = np.empty((nb, 3, 3))
        self._p_WB = np.empty((nb, 3))
        self._a_W = np.empty((nb, 3))
        self._o_W = np.empty((nb, 3))
        self._A = np.empty((6, nv))
        self._p_com = np.empty(3)
        self._Jtmp = np.empty((6, nv))
        self._sole_tree, self._R_BS, self._p_BS = frames_in_tree(
            tree, [plant.GetFrameByName(f"{s}_sole") for s in SIDES])
        self._kin_R_S = np.empty((2, 3, 3))
        self._kin_p_S = np.empty((2, 3))
        self._bq = base.floating_positions_start()
        self._bv = base.floating_velocities_start_in_v()
        self._qj = np.array([plant.GetJointByName(n).position_start() for n in JOINT_NAMES])
        self._vj = np.array([plant.GetJointByName(n).velocity_start() for n in JOINT_NAMES])
        self._base_frame = base.body_frame()
        self._sole = {s: plant.GetFrameByName(f"{s}_sole") for s in SIDES}
        self._lower = ns.SOFTWARE_LOWER_RAD.copy()
        self._upper = ns.SOFTWARE_UPPER_RAD.copy()
        cfg = self.config
        self._band = np.full(NUM_JOINTS, cfg.limit_band_rad)
        idx = {n: i for i, n in enumerate(JOINT_NAMES)}
        for name in list(cfg.posture_weights) + list(cfg.posture_nominal_rad) + list(
                cfg.momentum_joints):
            if name not in idx:
                raise ValueError(f"unknown joint {name!r} in the IK config")
        self._posture_w = np.zeros(NUM_JOINTS)
        self._posture_nom = np.zeros(NUM_JOINTS)
        for n, w in cfg.posture_weights.items():
            self._posture_w[idx[n]] = w
        for n, a in cfg.posture_nominal_rad.items():
            self._posture_nom[idx[n]] = a
        self._mom_v = np.array([self._vj[idx[n]] for n in cfg.momentum_joints], dtype=int)
        self._K = np.concatenate([
            np.full(3, cfg.com_gain_per_s), np.full(3, cfg.body_orientation_gain_per_s),
            np.full(3, cfg.foot_orientation_gain_per_s), np.full(3, cfg.foot_position_gain_per_s),
            np.full(3, cfg.foot_orientation_gain_per_s), np.full(3, cfg.foot_position_gain_per_s),
        ])
        self._setup_leg_ssvs()
        self._mass_kg = float(plant.CalcTotalMass(self._context))
        self._zero_v = np.zeros(nv)
        self._R_S = np.zeros((2, 3, 3))
        self._p_S = np.zeros((2, 3))
        self._J = np.zeros((NUM_TASKS, nv))
        self._a_z = np.zeros(nv)
        # Per-configuration caches (cleared whenever q_d changes, see _set_q).
        self._kin = None
        self._legs = None
        self._coll = None
        self._jjt_L = None
        nb = len(self._ssv_frames)
        self._body_Jw = np.zeros((nb, 3, nv))
        self._body_Jv = np.zeros((nb, 3, nv))
        self._body_J_done = False
        flat = np.zeros(_TARGET_SIZE)
        self._target_flat = flat
        offs = np.cumsum((0,) + _PART_SIZES)
        self._target_views = [flat[a:b].reshape((3, 3) if b - a == 9 else (3,))
                              for a, b in zip(offs[:-1], offs[1:])]
        self._target_xdot = flat[36:54]
        self._target_shapes = tuple(v.shape for v in self._target_views)
        self._target_pos = flat[0:9].reshape(3, 3)
        self._target_rot = flat[9:36].reshape(3, 3, 3)
        self._x_warm = np.ones(NUM_TASKS)
        self._nan_steps = 0
        self.diagnostics = IKDiagnostics(task_error=np.zeros(NUM_TASKS))
        self.reset(q0)

    # -- state ---------------------------------------------------------------

    def reset(self, q0: np.ndarray) -> None:
        """Restart the integration from configuration q0 (plant positions, 31)."""
        q0 = np.asarray(q0, dtype=float).copy()
        if q0.shape != (self.plant.num_positions(),) or not np.all(np.isfinite(q0)):
            raise ValueError(f"q0 must be {self.plant.num_positions()} finite numbers")
        quat = q0[self._bq:self._bq + 4]
        nrm = np.linalg.norm(quat)
        if nrm < 1e-9:
            raise ValueError("q0 has a zero base quaternion")
        q0[self._bq:self._bq + 4] = quat / nrm
        q0[self._qj] = np.clip(q0[self._qj], self._lower, self._upper)
        self._v = np.zeros(self.plant.num_velocities())
        self._set_q(q0)

    def save_state(self) -> tuple:
        """Everything a :meth:`step` changes that the next step reads (for a caller that
        may have to undo a step: :meth:`restore_state`)."""
        return self._q.copy(), self._v.copy(), self._x_warm.copy(), self._nan_steps

    def restore_state(self, state: tuple) -> None:
        """Return to a :meth:`save_state` (diagnostics excepted)."""
        q, v, x_warm, nan_steps = state
        self._v = v.copy()
        self._x_warm[:] = x_warm
        self._nan_steps = nan_steps
        self._set_q(q.copy())

    def sync(self, q: np.ndarray) -> None:
        """Make q_d equal to q (plant positions, 31): a no-op when it already is, else
        :meth:`reset`. For a caller that keeps q_d in its own state (local control)."""
        if not (np.shape(q) == self._q.shape and np.array_equal(q, self._q)):
            self.reset(q)

    def _set_q(self, q: np.ndarray) -> None:
        """Set q_d and drop the kinematics caches (the plant's context follows on demand,
        :attr:`context`)."""
        self._q = q
        self._context_synced = False
        self._kin = None
        self._legs = None
        self._coll = None
        self._jjt_L = None
        self._body_J_done = False

    @property
    def context(self):
        """The internal model's plant context at q_d (for queries beyond the IK's own)."""
        if not self._context_synced:
            self.plant.SetPositions(self._context, self._q)
            self._context_synced = True
        return self._context

    @property
    def q_desired(self) -> np.ndarray:
        """The desired configuration q_d (plant positions, 31), a copy."""
        return self._q.copy()

    @property
    def v_desired(self) -> np.ndarray:
        """The last desired generalized velocity (plant velocities, 30), a copy."""
        return self._v.copy()

    @property
    def q_d(self) -> np.ndarray:
        """Alias of :attr:`q_desired`."""
        return self._q.copy()

    @property
    def num_positions(self) -> int:
        """Size of q_d (31)."""
        return self.plant.num_positions()

    @property
    def total_mass_kg(self) -> float:
        """Mass of the internal model [kg]."""
        return self._mass_kg

    def imu_rotation_in_body(self) -> np.ndarray:
        """R_BI (3x3): orientation of the ``imu`` frame in the upper-body frame."""
        X = self.plant.GetFrameByName("imu").CalcPose(self.context, self._base_frame)
        return X.rotation().matrix().copy()

    def set_posture_nominal(self, joint: str, angle_rad: float) -> None:
        """``joint``'s nominal angle [rad] in the posture term from now on."""
        if joint not in JOINT_NAMES or not math.isfinite(angle_rad):
            raise ValueError(f"set_posture_nominal: need a joint of JOINT_NAMES and a "
                             f"finite angle, got {joint!r}, {angle_rad!r}")
        self._posture_nom[JOINT_NAMES.index(joint)] = float(angle_rad)

    def joint_positions(self, q: np.ndarray) -> np.ndarray:
        """The 24 joint angles [rad] of plant positions q, in ``parameters.JOINTS`` order."""
        q = np.asarray(q, dtype=float)
        if q.shape != (self.plant.num_positions(),):
            raise ValueError(f"q must have {self.plant.num_positions()} entries, got {q.shape}")
        return q[self._qj].copy()

    @property
    def q_joints(self) -> np.ndarray:
        """Desired joint angles (24,) in ``parameters.JOINTS`` order [rad]."""
        return self._q[self._qj].copy()

    @property
    def joint_velocity_indices(self) -> np.ndarray:
        """Index into v of each joint of ``parameters.JOINTS``."""
        return self._vj.copy()

    # -- kinematics ----------------------------------------------------------

    def _setup_leg_ssvs(self) -> None:
        plant = self.plant
        bodies: list[str] = []
        pts: list[np.ndarray] = []
        radius: list[float] = []
        side_of: list[str] = []
        for s in ROBOT_SSVS:
            parts = s.body.split("_", 1)
            if len(parts) == 2 and parts[0] in SIDES and parts[1] in LEG_SEGMENTS:
                bodies.append(s.body)
                p = s.points_m
                pts.append(np.vstack([p[0], p[-1]]))  # a point SSV: a == b
                radius.append(s.radius_m)
                side_of.append(parts[0])
        self._ssv_body_names = tuple(dict.fromkeys(bodies))
        self._ssv_frames = [plant.GetBodyByName(b).body_frame() for b in self._ssv_body_names]
        body_idx = {b: i for i, b in enumerate(self._ssv_body_names)}
        self._ssv_body = np.array([body_idx[b] for b in bodies], dtype=int)
        self._ssv_points_B = np.array(pts)  # (n, 2, 3)
        self._ssv_radius = np.array(radius)
        self._ssv_kind = np.array([KIND_POINT if np.allclose(p[0], p[1]) else KIND_LINE
                                   for p in pts], dtype=np.int64)
        self._ssv_of_side = {side: np.array([i for i, s in enumerate(side_of) if s == side],
                                            dtype=np.int64) for side in SIDES}
        pairs = [(i, j) for i in range(len(bodies)) for j in range(len(bodies))
                 if side_of[i] == "left" and side_of[j] == "right"]
        self._ssv_pairs = np.array(pairs, dtype=np.int64).reshape(-1, 2)
        movable = [b.split("_", 1)[1] in ("thigh", "shank") for b in bodies]
        self._ssv_pair_in_cost = np.array([movable[i] or movable[j] for i, j in pairs],
                                          dtype=bool)
        self._ssv_pair_all = np.ones(len(pairs), dtype=bool)
        self._ssv_a0 = np.zeros((len(bodies), 3))
        self._ssv_a1 = np.zeros((len(bodies), 3))
        self._ssv_origin_W = np.zeros((len(self._ssv_frames), 3))
        self._ssv_tree_body = np.array([self._tree.index(b) for b in bodies], dtype=np.int64)
        self._ssv_body_tree = np.array([self._tree.index(b) for b in self._ssv_body_names],
                                       dtype=np.int64)

    def leg_distances(self) -> tuple[np.ndarray, ...]:
        """Left-vs-right leg SSV distances at the current q_d.

        Returns (d (m,) [m], witness on the left SSV (m, 3), witness on the right SSV
        (m, 3), unit normal right -> left (m, 3), core segment parameters (m, 2)), points
        in W; pairs as :attr:`leg_ssv_pairs`. Computed once per configuration (do not
        modify the arrays).
        """
        if self._legs is None:
            self._kinematics()  # the tree's poses at q_d
            ssv_points_world(self._R_WB, self._p_WB, self._ssv_tree_body, self._ssv_points_B,
                        self._ssv_body_tree, self._ssv_a0, self._ssv_a1, self._ssv_origin_W)
            self._legs = ns.capsule_pair_distances(self._ssv_a0, self._ssv_a1,
                                                   self._ssv_radius, self._ssv_pairs)
        return self._legs

    def leg_distances_at(self, q: np.ndarray) -> tuple[np.ndarray, ...]:
        """:meth:`leg_distances` at configuration q (plant positions, 31) as given (no
        clamping to the software limits: for evaluating a measured or simulated state).
        Leaves q as the IK's q_d; :meth:`reset` before integrating from elsewhere."""
        q = np.asarray(q, dtype=float)
        if q.shape != self._q.shape:
            raise ValueError(f"q must have {self._q.size} entries, got {q.shape}")
        self._set_q(q.copy())
        return self.leg_distances()

    @property
    def leg_ssv_pairs(self) -> list[tuple[str, str]]:
        """(left body, right body) of each pair of :meth:`leg_distances`."""
        names = [self._ssv_body_names[b] for b in self._ssv_body]
        return [(names[i], names[j]) for i, j in self._ssv_pairs]

    @property
    def leg_ssv_pair_in_cost(self) -> np.ndarray:
        """Mask of the pairs in the nullspace collision cost: those with a thigh or shank.
        Foot and toe pairs are fixed by the sole tasks (and the posture-held toes), so the
        nullspace cannot move them apart (the swing foot's reactive collision avoidance,
        :mod:`lola.control.collision_avoidance`, can: it uses all pairs)."""
        return self._ssv_pair_in_cost.copy()

    def leg_pair_gradients(self, pairs: np.ndarray) -> np.ndarray:
        """d(d_k)/dv (len(pairs), 30) of the leg SSV pair distances ``pairs`` (indices
        into :meth:`leg_distances`) at q_d: ``n^T (v_a - v_b)`` of the core witness points
        fixed on their bodies (exact since ``n^T (w x n) = 0`` for the radii)."""
        pairs = np.asarray(pairs, dtype=np.int64).reshape(-1)
        _, _, _, nrm, st = self.leg_distances()
        self._body_jacobians()
        return pair_distance_gradients(self._ssv_pairs, pairs, nrm, st, self._ssv_a0,
                                       self._ssv_a1, self._ssv_body, self._ssv_origin_W,
                                       self._body_Jw, self._body_Jv)

    def _body_jacobians(self) -> None:
        """Every leg-SSV body's Jacobian at its origin, once per configuration."""
        if not self._body_J_done:
            t = self._tree
            body_jacobians(self._ssv_body_tree, self._p_WB, t.parent, t.v_index, self._a_W,
                            self._o_W, self._body_Jw, self._body_Jv, self._Jtmp)
            self._body_J_done = True

    def _collision_terms(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(active pair indices, dH/dd of those pairs [1/m], their dd/dv (n_act, 30)) over
        all leg pairs closer than ``collision_activation_m``; once per configuration."""
        if self._coll is None:
            d = self.leg_distances()[0]
            act = np.nonzero(d < self.config.collision_activation_m)[0]
            if act.size:
                dHdd = ns.collision_cost(d[act], self.config.collision_activation_m)[1]
                G = self.leg_pair_gradients(act)
            else:
                dHdd, G = np.zeros(0), np.zeros((0, self.plant.num_velocities()))
            self._coll = (act, dHdd, G)
        return self._coll

    def collision_gradient_v(self, mask: np.ndarray | None = None
                             ) -> tuple[np.ndarray, float, np.ndarray]:
        """dH_collision/dv (30,) over the leg pairs in ``mask`` (default: all), the smallest
        distance of those pairs [m] and the indices of the active pairs (closer than
        ``collision_activation_m``); H as :func:`lola.control.nullspace.collision_cost`."""
        d = self.leg_distances()[0]
        act, dHdd, G = self._collision_terms()
        if mask is None:
            return dHdd @ G if act.size else np.zeros(G.shape[1]), float(d.min()), act
        keep = mask[act]
        grad = dHdd[keep] @ G[keep] if np.any(keep) else np.zeros(G.shape[1])
        return grad, float(np.min(d[mask])), act[keep]

    def collision_task_gradient(self) -> tuple[np.ndarray, float]:
        """dH_collision/dx (18,) over all leg pairs with respect to the task coordinates
        (rows as the module docstring; orientation rows per rotation vector in W), through
        the minimum-norm IK map ``dq = J^+ dx``: ``(J^+)^T dH/dv``. Also the smallest leg
        pair distance [m]. Zero when no pair is closer than ``collision_activation_m``."""
        g_v, d_min, act = self.collision_gradient_v()
        if act.size == 0:
            return np.zeros(NUM_TASKS), d_min
        return task_gradient(self._jjt(), self._kinematics()[1], g_v), d_min

    # -- obstacles (paper 4.5) ---------------------------------------------------

    def obstacle_task_gradient(self, side: str, obstacles, activation_m: float
                               ) -> tuple[np.ndarray, float]:
        """dH_obstacle/dx (18,) for the ``side`` leg's SSVs (thigh, shank, foot, toe)
        against obstacles (P (m, 3, 3) core points in W, kinds (m,), radii (m,), each SSV's
        obstacle index (m,), number of obstacles), H as the self-collision cost
        (:func:`lola.control.nullspace.collision_cost`) over the (leg SSV, obstacle) pairs
        closer than ``activation_m``, each at the distance to the obstacle's nearest SSV;
        through the minimum-norm map as :meth:`collision_task_gradient`. Also the smallest
        such distance [m] (inf without obstacles)."""
        P, kind, radius, owner, n_owner = obstacles
        if n_owner == 0:
            return np.zeros(NUM_TASKS), math.inf
        self.leg_distances()  # the leg SSVs' end points at q_d
        legs = self._ssv_of_side[side]
        d = np.empty((legs.size, n_owner))
        w = np.zeros((legs.size, n_owner, 3))
        nrm = np.zeros((legs.size, n_owner, 3))
        leg_obstacle_distances(self._ssv_a0, self._ssv_a1, self._ssv_radius, self._ssv_kind,
                               legs, P, kind, radius, owner, n_owner, d, w, nrm)
        d_min = float(d.min())
        act = np.nonzero(d < activation_m)
        if act[0].size == 0:
            return np.zeros(NUM_TASKS), d_min
        self._body_jacobians()
        dHdd = ns.collision_cost(d[act], activation_m)[1]
        G = point_distance_gradients(w[act], nrm[act], self._ssv_body[legs[act[0]]],
                                     self._ssv_origin_W, self._body_Jw, self._body_Jv)
        return task_gradient(self._jjt(), self._kinematics()[1], dHdd @ G), d_min

    def limit_yield(self, dx: np.ndarray) -> float:
        """Scale in [0, 1] for a task-space change dx (18,): 1 unless its minimum-norm joint
        motion ``J^+ dx`` drives a joint deeper into its limit band, then
        :func:`lola.control.nullspace.yield_to_limits` (0 at the limit). Always 1 with the
        limit term off. Joint limits take precedence over task modifications."""
        if not self.config.w_limits > 0.0:
            return 1.0
        return task_change_yield(self._jjt(), self._kinematics()[1],
                                  np.asarray(dx, dtype=float), self._q, self._qj, self._vj,
                                  self._lower, self._upper, self._band)

    def _jjt(self) -> np.ndarray:
        """Cholesky factor of J J^T (+ 1e-9 of its trace), once per configuration."""
        if self._jjt_L is None:
            self._jjt_L = jjt_factor(self._kinematics()[1])
        return self._jjt_L

    def _kinematics(self):
        """(p_WCoM, J (18, 30), R_WB, {side: (R_WS, p_WS)}) at q_d: the task values and
        the task Jacobian (rows as the module docstring), computed once per configuration.
        Also sets ``self._a_z``: the vertical angular momentum about the CoM per unit
        velocity, ``L_z = a_z . v`` [kg m^2].

        The CoM Jacobian and the momentum row come from the mass matrix: with the floating
        base's velocities [w_WB, v_WBo] in W first, the base rows of ``M v`` are the whole
        robot's spatial momentum about Bo in W, ``[L_Bo; P]``, so ``J_CoM = M[3:6] / m``
        and ``L_CoM = L_Bo - (p_WCoM - p_WBo) x P``. Everything is computed in one compiled
        call on the kinematic tree (:mod:`lola.robot.kinematics`), which equals the plant's
        kinematics to rounding (tests/test_kinematics.py).
        """
        if self._kin is None:
            t = self._tree
            J = np.empty((NUM_TASKS, t.nv))
            task_kinematics(self._q, t.parent, t.q_index, t.v_index, t.R_PF, t.p_PF,
                             t.R_MC, t.p_MC, t.axis, t.mass, t.com_B, t.I_cm_B,
                             self._sole_tree, self._R_BS, self._p_BS, self._R_WB, self._p_WB,
                             self._a_W, self._o_W, self._A, self._p_com, J, self._kin_R_S,
                             self._kin_p_S, self._a_z, self._Jtmp)
            soles = {s: (self._kin_R_S[k].copy(), self._kin_p_S[k].copy())
                     for k, s in enumerate(SIDES)}
            self._J = J
            self._kin = (self._p_com.copy(), J, self._R_WB[0].copy(), soles)
        return self._kin

    def task_pose(self) -> dict:
        """Current task-space values of q_d: {"com": p (3,), "body": R, "right": (R, p),
        "left": (R, p)} in W [m]."""
        plant, ctx = self.plant, self.context
        out = {"com": plant.CalcCenterOfMassPositionInWorld(ctx),
               "body": self._base_frame.CalcPoseInWorld(ctx).rotation().matrix()}
        for s in SIDES:
            X = self._sole[s].CalcPoseInWorld(ctx)
            out[s] = (X.rotation().matrix(), X.translation())
        return out

    # -- the cycle -----------------------------------------------------------

    def step(self, target: TaskSpaceSample, dt_s: float,
             foot_offsets: dict | None = None) -> tuple[np.ndarray, np.ndarray]:
        """One IK cycle: integrate q_d toward the target over dt_s.

        target: task-space sample (CoM, upper-body orientation, sole poses and their
        velocities, in W). dt_s: cycle time [s] (> 0). foot_offsets: optional
        {side: (dp_W (3,) [m], drpy_W (3,) [rad])} added to the target sole poses
        (position plus world-axes roll-pitch-yaw rotation applied on the left of R_WS),
        e.g. from contact force control; their rate is not fed forward.
        Returns (q_joints_desired (24,) [rad], v_joints_desired (24,) [rad/s]) in
        ``parameters.JOINTS`` order. A non-finite target or offset holds q_d (zero
        velocity) and logs a warning.
        """
        if not (dt_s > 0.0 and math.isfinite(dt_s)):
            raise ValueError(f"dt_s must be positive and finite, got {dt_s}")
        parsed = self._parse_target(target, foot_offsets)
        if parsed is None:
            return self._hold("non-finite task-space target or foot offset")
        x_pos, x_rot, xdot = parsed
        cfg = self.config

        # Task values and Jacobians at q_d (the context already holds q_d).
        p_com, J, R_WB, soles = self._kinematics()
        # Self-collision: its own nullspace column, so that it can yield to the limits.
        min_dist = min_dist_cost = math.nan
        qdot_c = self._zero_v
        has_c = False
        if cfg.w_collision > 0.0 or cfg.compute_diagnostics:
            d_all = self.leg_distances()[0]
            min_dist = float(d_all.min())
            min_dist_cost = float(np.min(d_all[self._ssv_pair_in_cost]))
        if cfg.w_collision > 0.0 and min_dist_cost < cfg.collision_activation_m:
            g_c = self.collision_gradient_v(self._ssv_pair_in_cost)[0]
            qdot_c = -cfg.nullspace_gain_per_s * cfg.w_collision * g_c
            has_c = True
        R_S = self._R_S
        p_S = self._p_S
        for k, s in enumerate(SIDES):
            R_S[k], p_S[k] = soles[s]
        use_mom = cfg.w_momentum > 0.0 and self._mom_v.size > 0
        ok, q_new, qdot, e, lam2, sig_min, lz_task, lz, scale = ik_cycle(
            J, p_com, R_WB, R_S, p_S, x_pos, x_rot, xdot, self._K, dt_s, self._q, self._qj,
            self._vj, self._bq, self._bv, self._lower, self._upper, self._band,
            float(cfg.w_limits), self._posture_nom, self._posture_w, float(cfg.w_posture),
            float(cfg.nullspace_gain_per_s), qdot_c, has_c, self._mom_v, use_mom,
            min(float(cfg.w_momentum), 1.0), float(cfg.momentum_regularization), self._a_z,
            self._x_warm, float(cfg.damping_threshold), float(cfg.damping_max),
            float(cfg.max_joint_velocity_rad_s), bool(cfg.compute_diagnostics))
        if not ok:
            return self._hold("non-finite IK solution")
        qj_new = q_new[self._qj]
        self._v = qdot
        self._set_q(q_new)

        d = self.diagnostics
        d.task_error = e
        d.sigma_min = sig_min
        d.damping_sq = lam2
        d.lz_task = lz_task
        d.lz = lz
        d.min_leg_distance_m = min_dist
        d.min_thigh_shank_distance_m = min_dist_cost
        d.min_limit_margin_rad = float(np.min(np.minimum(qj_new - self._lower,
                                                         self._upper - qj_new)))
        d.velocity_scale = scale
        d.held = False
        if self._nan_steps:
            logger.warning("IK input finite again after %d held cycles", self._nan_steps)
            self._nan_steps = 0
        return qj_new.copy(), qdot[self._vj].copy()

    def _hold(self, why: str) -> tuple[np.ndarray, np.ndarray]:
        if self._nan_steps == 0:
            logger.warning("IK holds the last desired configuration: %s", why)
        self._nan_steps += 1
        self._v = np.zeros(self.plant.num_velocities())
        self._set_q(self._q)
        self.diagnostics.held = True
        return self._q[self._qj].copy(), np.zeros(NUM_JOINTS)

    def _parse_target(self, target: TaskSpaceSample, foot_offsets: dict | None):
        """(positions [com, right, left], rotations [body, right, left], xdot (18,)) views
        into one buffer, or None if anything is non-finite."""
        feet = target.feet
        try:
            fr: FootState = feet["right"]
            fl: FootState = feet["left"]
        except (KeyError, TypeError):
            raise ValueError("target.feet must hold the 'right' and 'left' FootState") from None
        parts = (target.p_WCoM, fr.p_WS, fl.p_WS, target.R_WB, fr.R_WS, fl.R_WS,
                 target.v_WCoM, target.w_WB, fr.w_WS, fr.v_WS, fl.w_WS, fl.v_WS)
        flat = self._target_flat
        try:  # fast path: numpy arrays of the right shapes
            if tuple(p.shape for p in parts) != self._target_shapes:
                raise AttributeError
            np.concatenate(parts, axis=None, out=flat)
        except (AttributeError, TypeError, ValueError):
            try:
                for view, part in zip(self._target_views, parts):
                    if np.shape(part) != view.shape:
                        raise ValueError(f"shape {np.shape(part)}, expected {view.shape}")
                    view[...] = part
            except (ValueError, TypeError) as err:
                raise ValueError(f"malformed task-space target: {err}") from None
        if not np.isfinite(flat).all():
            return None
        x_pos = self._target_pos  # views (3, 3): CoM, right, left; (3, 3, 3): body, right, left
        x_rot = self._target_rot
        if foot_offsets:
            x_pos = x_pos.copy()
            x_rot = x_rot.copy()
            for s, off in foot_offsets.items():
                if s not in SIDES:
                    raise ValueError(f"foot_offsets key must be 'right' or 'left', got {s!r}")
                dp = np.asarray(off[0], float).reshape(3)
                drpy = np.asarray(off[1], float).reshape(3)
                if not (np.isfinite(dp).all() and np.isfinite(drpy).all()):
                    return None
                k = 1 + SIDES.index(s)
                x_pos[k] = x_pos[k] + dp
                x_rot[k] = _rpy_matrix(drpy) @ x_rot[k]
        return x_pos, x_rot, self._target_xdot


def standing_target(com_height_m: float = COM_HEIGHT_M, feet_y_m: float = HIP_SPACING_M / 2,
                    com_x_m: float = 0.0) -> TaskSpaceSample:
    """A static double-support target: soles flat at z = 0, x = 0, y = -+feet_y_m; CoM at
    (com_x_m, 0, com_height_m); upper body upright; all velocities zero (W, m)."""
    z3 = np.zeros(3)
    feet = {s: FootState(np.array([0.0, (-1.0 if s == "right" else 1.0) * feet_y_m, 0.0]),
                         np.eye(3), z3.copy(), z3.copy(), True) for s in SIDES}
    return TaskSpaceSample(
        t_s=0.0, p_WCoM=np.array([com_x_m, 0.0, com_height_m]), v_WCoM=z3.copy(),
        R_WB=np.eye(3), w_WB=z3.copy(), feet=feet, p_WCoP_ref=np.array([com_x_m, 0.0, 0.0]),
        support="double", step_index=-1, phase=0.0)


def settle(ik: VelocityIK, target: TaskSpaceSample, iterations: int = 600,
           dt_s: float = 0.005) -> float:
    """Run ``ik`` on a static target (its velocities are used as given; pass zero ones) for
    ``iterations`` cycles of dt_s; returns the largest remaining task error (m, rad)."""
    for _ in range(iterations):
        ik.step(target, dt_s)
    ik.step(target, dt_s)
    return float(np.max(np.abs(ik.diagnostics.task_error)))
