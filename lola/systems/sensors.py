"""LOLA's sensors as sampled Drake systems: IMU, foot force/torque sensors, joint encoders.

These are the only way the controllers see the robot (docs/architecture.md). Each sensor
samples the simulation plant at its own rate into discrete state, so its output
is a held sample, as on the real robot.
"""


from dataclasses import dataclass, field
import logging
import math

import numpy as np
from numba import njit
from pydrake.math import RollPitchYaw
from pydrake.common.eigen_geometry import Quaternion
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import BasicVector

from lola.rotations import (
    matrix_to_quaternion, quaternion_to_matrix, rotation_vector_to_matrix)
from lola.systems.leaf_system import LolaLeafSystem
from lola.systems.timing import timed
from lola.robot.parameters import BASE_BODY, FOOT_BODIES, JOINT_NAMES, TOE_BODIES
from lola.robot.kinematics import (
    TreePoses, cross, frame_in_W, frames_in_tree, mat_t_vec, mat_vec,
    momentum_rate_minus_weight, tree_from_plant, tree_poses_into)

_log = logging.getLogger(__name__)


@dataclass
class ImuConfig:
    """IMU model: sampled orientation and angular rate of the ``imu`` frame.

    rate_hz: sampling rate. orientation_noise_std_rad: white noise on each axis of the
    orientation (a small rotation). rate_noise_std_rad_per_s: white noise on the rate.
    orientation_bias_rad, rate_bias_rad_per_s: constant biases (roll, pitch, yaw axes).
    latency_s: transport delay, rounded to whole samples. seed: noise seed.
    """

    rate_hz: float = 1000.0
    orientation_noise_std_rad: float = 0.0
    rate_noise_std_rad_per_s: float = 0.0
    orientation_bias_rad: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    rate_bias_rad_per_s: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    latency_s: float = 0.0
    seed: int = 0


_NOISE_BLOCK = 1000


def check_imu_config(config: ImuConfig) -> None:
    """Raise ValueError (naming the field) for an IMU model that cannot be sampled."""
    _check_rate("rate_hz", config.rate_hz)
    for name in ("orientation_noise_std_rad", "rate_noise_std_rad_per_s", "latency_s"):
        value = getattr(config, name)
        if not (math.isfinite(value) and value >= 0.0):
            raise ValueError(f"{name} must be >= 0 and finite, got {value}")
    for name in ("orientation_bias_rad", "rate_bias_rad_per_s"):
        value = np.asarray(getattr(config, name), dtype=float)
        if value.shape != (3,) or not np.all(np.isfinite(value)):
            raise ValueError(f"{name} must be 3 finite values, got {getattr(config, name)}")
    if not (isinstance(config.seed, (int, np.integer)) and config.seed >= 0):
        raise ValueError(f"seed must be an integer >= 0, got {config.seed!r}")


def _check_rate(name: str, rate_hz: float) -> None:
    if not (math.isfinite(rate_hz) and rate_hz > 0.0):
        raise ValueError(f"{name} must be positive and finite, got {rate_hz}")


def _frame_in_body(plant: MultibodyPlant, frame_name: str):
    frame = plant.GetFrameByName(frame_name)
    return frame.body(), frame.GetFixedPoseInBodyFrame()


@njit(cache=True, nogil=True)
def _imu_floating_base_sample(x, q_start, w_start, R_BI, delay_line):
    """The IMU's sample buffer after one noiseless sample of a floating-base body: R_WB
    from the state's (normalised) quaternion, R_WI = R_WB R_BI, w_I = R_WI^T w_WB, the
    sample [quaternion of R_WI (w >= 0), w_I] in front of the delay line (the newer
    samples, which move one place back)."""
    n = math.sqrt(x[q_start] ** 2 + x[q_start + 1] ** 2 + x[q_start + 2] ** 2
                  + x[q_start + 3] ** 2)
    w, a, b, c = x[q_start] / n, x[q_start + 1] / n, x[q_start + 2] / n, x[q_start + 3] / n
    R_WB = np.array([
        [1 - 2 * (b * b + c * c), 2 * (a * b - c * w), 2 * (a * c + b * w)],
        [2 * (a * b + c * w), 1 - 2 * (a * a + c * c), 2 * (b * c - a * w)],
        [2 * (a * c - b * w), 2 * (b * c + a * w), 1 - 2 * (a * a + b * b)]])
    R = np.zeros((3, 3))
    for i in range(3):
        for j in range(3):
            for k in range(3):
                R[i, j] += R_WB[i, k] * R_BI[k, j]
    new = np.empty(delay_line.size + 7)
    new[7:] = delay_line
    # matrix_to_quaternion (Shepperd), w >= 0, normalised
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    if tr > 0.0:
        s = 2.0 * math.sqrt(1.0 + tr)
        q0, q1, q2, q3 = 0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, \
            (R[1, 0] - R[0, 1]) / s
    elif R[0, 0] > R[1, 1] and R[0, 0] > R[2, 2]:
        s = 2.0 * math.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2])
        q0, q1, q2, q3 = (R[2, 1] - R[1, 2]) / s, 0.25 * s, (R[0, 1] + R[1, 0]) / s, \
            (R[0, 2] + R[2, 0]) / s
    elif R[1, 1] > R[2, 2]:
        s = 2.0 * math.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2])
        q0, q1, q2, q3 = (R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s, 0.25 * s, \
            (R[1, 2] + R[2, 1]) / s
    else:
        s = 2.0 * math.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1])
        q0, q1, q2, q3 = (R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s, \
            (R[1, 2] + R[2, 1]) / s, 0.25 * s
    if q0 < 0.0:
        q0, q1, q2, q3 = -q0, -q1, -q2, -q3
    nq = math.sqrt(q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3)
    new[0], new[1], new[2], new[3] = q0 / nq, q1 / nq, q2 / nq, q3 / nq
    for i in range(3):
        new[4 + i] = (R[0, i] * x[w_start] + R[1, i] * x[w_start + 1]
                      + R[2, i] * x[w_start + 2])
    return new


class ImuSensor(LolaLeafSystem):
    """Samples the upper body's ``imu`` frame: orientation in W and angular rate in the frame.

    Input: ``plant_state`` (the plant's state output). Outputs: ``orientation_wxyz`` (4,
    quaternion of R_WI), ``rpy_rad`` (3, roll-pitch-yaw of R_WI),
    ``angular_velocity_I_rad_per_s`` (3, w_WI expressed in I).

    The IMU's body is LOLA's floating base (the upper body), whose pose and angular
    velocity are state variables (quaternion, and w_WB in W): read directly, exact. On any
    other body the sensor evaluates the kinematics on its own context of the plant.
    """

    def __init__(self, plant: MultibodyPlant, config: ImuConfig, frame_name: str = "imu"):
        super().__init__()
        check_imu_config(config)
        self._config = config
        self._period_s = 1.0 / config.rate_hz
        self._delay_samples = int(round(config.latency_s / self._period_s))
        self._body, self._X_BI = _frame_in_body(plant, frame_name)
        self._R_BI = self._X_BI.rotation().matrix()
        self._orientation_bias = np.asarray(config.orientation_bias_rad, dtype=float)
        self._rate_bias = np.asarray(config.rate_bias_rad_per_s, dtype=float)
        self._has_noise = bool(config.orientation_noise_std_rad or config.rate_noise_std_rad_per_s
                               or np.any(self._orientation_bias) or np.any(self._rate_bias))
        self._noise_block_index = -1
        self._noise_block = None
        self._plant = plant
        self._nq = plant.num_positions()
        if self._body.is_floating_base_body():
            self._q_start = self._body.floating_positions_start()
            self._w_start = self._nq + self._body.floating_velocities_start_in_v()
            self._plant_context = None
        else:
            self._plant_context = plant.CreateDefaultContext()
        self._state_port = self.DeclareVectorInputPort(
            "plant_state", plant.num_positions() + plant.num_velocities())
        # One sample = [qw, qx, qy, qz, wx, wy, wz]; the buffer holds delay + 1 samples,
        # newest first: the delay line (the newer ``delay`` samples, possibly none), then the
        # output sample as two groups of its own (orientation, rate), which the controllers
        # read without a Python call.
        n = 7 * (self._delay_samples + 1)
        x0 = np.zeros(n)
        x0[0::7] = 1.0
        self._delay_line = self.DeclareDiscreteState(x0[:-7])
        self._no_delay_line = np.zeros(0)  # the delay line's value without latency
        self._orientation_state = self.DeclareDiscreteState(x0[-7:-3])
        self._rate_state = self.DeclareDiscreteState(x0[-3:])
        self.DeclarePeriodicDiscreteUpdateEvent(self._period_s, 0.0, self._UpdateSample)
        self.DeclareForcedDiscreteUpdateEvent(self._UpdateSample)
        self.DeclareStateOutputPort("orientation_wxyz", self._orientation_state)
        self.DeclareVectorOutputPort("rpy_rad", 3, self._CalcRpy,
                                     prerequisites_of_calc={self.xd_ticket()})
        self.DeclareStateOutputPort("angular_velocity_I_rad_per_s", self._rate_state)

    def _true_sample(self, context) -> tuple[np.ndarray, np.ndarray]:
        x = self._state_port.Eval(context)
        if self._plant_context is None:
            R_WB = quaternion_to_matrix(x[self._q_start:self._q_start + 4])
            w_WB = x[self._w_start:self._w_start + 3]
        else:
            self._plant.SetPositionsAndVelocities(self._plant_context, x)
            R_WB = self._plant.EvalBodyPoseInWorld(
                self._plant_context, self._body).rotation().matrix()
            w_WB = self._plant.EvalBodySpatialVelocityInWorld(
                self._plant_context, self._body).rotational()
        R_WI = R_WB @ self._R_BI
        w_WI_I = R_WI.T @ w_WB
        return R_WI, w_WI_I

    def _noise(self, step_index: int) -> np.ndarray:
        """(6,) standard normal samples for this sample index: a deterministic function of
        (seed, index), drawn in blocks so the per-sample cost is an array lookup."""
        block, i = divmod(step_index, _NOISE_BLOCK)
        if self._noise_block_index != block:
            rng = np.random.default_rng((self._config.seed, block))
            self._noise_block = rng.standard_normal((_NOISE_BLOCK, 6))
            self._noise_block_index = block
        return self._noise_block[i]

    @timed("imu")
    def _UpdateSample(self, context, discrete_state):
        if not self._has_noise and self._plant_context is None:  # the common case, compiled
            delay_line = (context.get_discrete_state(self._delay_line).get_value()
                          if self._delay_samples else self._no_delay_line)
            self._set(discrete_state, _imu_floating_base_sample(
                self._state_port.Eval(context), self._q_start, self._w_start, self._R_BI,
                delay_line))
            return
        R_WI, w_I = self._true_sample(context)
        if self._has_noise:
            step_index = int(round(context.get_time() / self._period_s))
            n = self._noise(step_index)
            dtheta = self._orientation_bias + self._config.orientation_noise_std_rad * n[:3]
            w_I = w_I + self._rate_bias + self._config.rate_noise_std_rad_per_s * n[3:]
            R_WI = R_WI @ rotation_vector_to_matrix(dtheta)
        new = np.empty(7 * (self._delay_samples + 1))
        new[7:] = context.get_discrete_state(self._delay_line).get_value()
        new[:4] = matrix_to_quaternion(R_WI)
        new[4:7] = w_I
        self._set(discrete_state, new)

    def _set(self, discrete_state, buffer: np.ndarray) -> None:
        if self._delay_samples:
            discrete_state.set_value(self._delay_line, buffer[:-7])
        discrete_state.set_value(self._orientation_state, buffer[-7:-3])
        discrete_state.set_value(self._rate_state, buffer[-3:])

    def _CalcRpy(self, context, output: BasicVector):
        q = context.get_discrete_state(self._orientation_state).get_value()
        output.SetFromVector(RollPitchYaw(Quaternion(q / np.linalg.norm(q))).vector())


class FootForceSensors(LolaLeafSystem):
    """A 6-axis force/torque sensor per foot: the contact wrench on the foot (heel part and
    toe), about the sole frame origin, expressed in the sole frame.

    The wrench is what the foot's two bodies take from outside besides the ankle: the
    ankle joint's reaction wrench (the plant's ``reaction_forces``), the bodies' weight
    and their momentum rate (Newton-Euler, with the plant's ``body_spatial_accelerations``)
    give the sum of every contact force on them, whatever the number of contact points.
    Equal to the contact results' sum to within 0.1 N and 0.02 N m over a walk (about
    1e-4 of the load; ``tests/test_sensors.py``); 37-44 us per sample on a warm loop,
    where summing the contact points in Python took 108-120 us with 8 of them touching.

    Inputs: ``reaction_forces``, ``body_spatial_accelerations``, ``plant_state`` (connect
    them with :func:`connect_foot_sensors`). Outputs: ``right_wrench``, ``left_wrench``:
    [tau_x, tau_y, tau_z, f_x, f_y, f_z] (N m, N) of the ground on the foot.
    """

    def __init__(self, plant: MultibodyPlant, scene_graph=None, rate_hz: float = 1000.0):
        super().__init__()
        _check_rate("rate_hz", rate_hz)
        self._period_s = 1.0 / rate_hz
        self._sides = ("right", "left")
        self._nq = plant.num_positions()
        # Poses and velocities from the compiled kinematic tree (lola.robot.kinematics).
        tree = tree_from_plant(plant)
        self._poses = TreePoses(tree)
        self._sole_body, self._R_BS, self._p_BS = frames_in_tree(
            tree, [plant.GetFrameByName(f"{s}_sole") for s in self._sides])
        # Per side: the ankle joint (the one whose child is the foot), its child frame on
        # the foot, and the foot's two bodies (tree and plant indices).
        from pydrake.multibody.tree import JointIndex

        joints = [plant.get_joint(JointIndex(i)) for i in range(plant.num_joints())]
        self._joint_index, self._body_plant_index = [], []
        joint_frames = []
        self._bodies = np.empty((2, 2), dtype=np.int64)
        for k, side in enumerate(self._sides):
            foot = plant.GetBodyByName(FOOT_BODIES[side])
            toe = plant.GetBodyByName(TOE_BODIES[side])
            (ankle,) = [jt for jt in joints if jt.child_body().index() == foot.index()]
            toe_joint = [jt for jt in joints if jt.child_body().index() == toe.index()]
            if len(toe_joint) != 1 or toe_joint[0].parent_body().index() != foot.index():
                raise ValueError(f"FootForceSensors: {TOE_BODIES[side]} must hang on "
                                 f"{FOOT_BODIES[side]}")
            if [jt for jt in joints if jt.parent_body().index() == toe.index()]:
                raise ValueError(f"FootForceSensors: {TOE_BODIES[side]} must be a leaf")
            self._joint_index.append(int(ankle.index()))
            joint_frames.append(ankle.frame_on_child())
            self._body_plant_index.append((int(foot.index()), int(toe.index())))
            self._bodies[k] = (tree.index(foot.name()), tree.index(toe.name()))
        self._joint_body, self._R_BJ, self._p_BJ = frames_in_tree(tree, joint_frames)
        self._gravity_W = np.asarray(plant.gravity_field().gravity_vector(), dtype=float)
        self._F_joint = np.empty((2, 6))  # [tau, f] on the foot at the joint frame, in it
        self._A_bodies = np.empty((2, 2, 6))  # [alpha, a_Bo] of each body, in W
        self._reaction_port = self.DeclareAbstractInputPort(
            "reaction_forces", plant.get_reaction_forces_output_port().Allocate())
        self._acceleration_port = self.DeclareAbstractInputPort(
            "body_spatial_accelerations",
            plant.get_body_spatial_accelerations_output_port().Allocate())
        self._state_port = self.DeclareVectorInputPort(
            "plant_state", plant.num_positions() + plant.num_velocities())
        # One state group per foot, each an output port without a Python call.
        self._states = (self.DeclareDiscreteState(6), self.DeclareDiscreteState(6))
        self.DeclarePeriodicDiscreteUpdateEvent(self._period_s, 0.0, self._UpdateSample)
        self.DeclareForcedDiscreteUpdateEvent(self._UpdateSample)
        self.DeclareStateOutputPort("right_wrench", self._states[0])
        self.DeclareStateOutputPort("left_wrench", self._states[1])

    def measure(self, context) -> dict[str, np.ndarray]:
        """The true contact wrenches now, {side: (6,)} in the sole frames."""
        w = self._measure_vector(context)
        return {"right": w[:6], "left": w[6:]}

    def _measure_vector(self, context) -> np.ndarray:
        """[right wrench, left wrench] (12,) in the sole frames."""
        reactions = self._reaction_port.Eval(context)
        accelerations = self._acceleration_port.Eval(context)
        F, A = self._F_joint, self._A_bodies
        for k in range(2):
            F[k] = reactions[self._joint_index[k]].get_coeffs()
            foot, toe = self._body_plant_index[k]
            A[k, 0] = accelerations[foot].get_coeffs()
            A[k, 1] = accelerations[toe].get_coeffs()
        poses = self._poses
        t = poses.tree
        return _foot_contact_wrenches_at(
            self._state_port.Eval(context), self._nq, F, A, t.parent, t.q_index, t.R_PF,
            t.p_PF, t.R_MC, t.p_MC, t.axis, poses.R_WB, poses.p_WB, poses.a_W, poses.o_W,
            t.v_index, t.mass, t.com_B, t.I_cm_B, self._bodies, self._joint_body, self._R_BJ,
            self._p_BJ, self._gravity_W, self._sole_body, self._R_BS, self._p_BS)

    @timed("foot_force_sensors")
    def _UpdateSample(self, context, discrete_state):
        w = self._measure_vector(context)
        discrete_state.set_value(self._states[0], w[:6])
        discrete_state.set_value(self._states[1], w[6:])


def connect_foot_sensors(builder, plant: MultibodyPlant, sensors: FootForceSensors) -> None:
    """Connect the plant's ports that ``sensors`` reads."""
    builder.Connect(plant.get_reaction_forces_output_port(),
                    sensors.GetInputPort("reaction_forces"))
    builder.Connect(plant.get_body_spatial_accelerations_output_port(),
                    sensors.GetInputPort("body_spatial_accelerations"))
    builder.Connect(plant.get_state_output_port(), sensors.GetInputPort("plant_state"))


@njit(cache=True, nogil=True)
def _foot_contact_wrenches_at(x, nq, F_joint, A_bodies, parent, q_index, R_PF, p_PF, R_MC,
                              p_MC, axis, R_WB, p_WB, a_W, o_W, v_index, mass, com_B, I_cm_B,
                              bodies, joint_body, R_BJ, p_BJ, g_W, sole_body, R_BS, p_BS):
    """:func:`_foot_contact_wrenches` at the plant state x = [q (nq), v], with the tree's
    poses computed into R_WB, p_WB, a_W, o_W first (lola.robot.kinematics.tree_poses_into):
    one compiled call per sample, as each call costs its arguments' unboxing."""
    tree_poses_into(x[:nq], parent, q_index, R_PF, p_PF, R_MC, p_MC, axis, R_WB, p_WB, a_W,
                    o_W)
    return _foot_contact_wrenches(F_joint, A_bodies, x[nq:], R_WB, p_WB, a_W, parent,
                                  v_index, mass, com_B, I_cm_B, bodies, joint_body, R_BJ,
                                  p_BJ, g_W, sole_body, R_BS, p_BS)


@njit(cache=True, nogil=True)
def _foot_contact_wrenches(F_joint, A_bodies, v, R_WB, p_WB, a_W, parent, v_index, mass,
                           com_B, I_cm_B, bodies, joint_body, R_BJ, p_BJ, g_W, sole_body,
                           R_BS, p_BS):
    """Contact wrenches on the feet, [right (6), left (6)], each [torque, force] about the
    sole origin in the sole frame. Per side k: F_joint[k] the joint's reaction on the foot
    [torque, force] at and in the joint's child frame (R_BJ[k], p_BJ[k] in tree body
    joint_body[k]); bodies[k] the foot's two tree bodies, A_bodies[k] their accelerations
    [alpha, a_Bo] in W; v the plant's velocities; R_WB, p_WB, a_W the tree's poses and
    joint axes; g_W gravity. Contact = momentum rate - weight - joint reaction (about W's
    origin; :func:`lola.robot.kinematics.momentum_rate_minus_weight`).
    """
    out = np.empty(12)
    w = np.empty(6)
    for k in range(2):
        # minus the joint's reaction, about W's origin, in W
        R_WJ, p = frame_in_W(R_WB, p_WB, joint_body[k], R_BJ[k], p_BJ[k])
        tj = mat_vec(R_WJ, F_joint[k, 0], F_joint[k, 1], F_joint[k, 2])
        fj = mat_vec(R_WJ, F_joint[k, 3], F_joint[k, 4], F_joint[k, 5])
        c = cross(p[0], p[1], p[2], fj[0], fj[1], fj[2])
        w[0], w[1], w[2] = -(tj[0] + c[0]), -(tj[1] + c[1]), -(tj[2] + c[2])
        w[3], w[4], w[5] = -fj[0], -fj[1], -fj[2]
        momentum_rate_minus_weight(bodies[k], A_bodies[k], v, R_WB, p_WB, a_W, parent,
                                   v_index, mass, com_B, I_cm_B, g_W, w)
        # about the sole origin, in the sole frame
        R_WS, ps = frame_in_W(R_WB, p_WB, sole_body[k], R_BS[k], p_BS[k])
        c = cross(ps[0], ps[1], ps[2], w[3], w[4], w[5])
        ts = mat_t_vec(R_WS, w[0] - c[0], w[1] - c[1], w[2] - c[2])
        fs = mat_t_vec(R_WS, w[3], w[4], w[5])
        for a in range(3):
            out[6 * k + a] = ts[a]
            out[6 * k + 3 + a] = fs[a]
    return out


class JointEncoders(LolaLeafSystem):
    """Joint encoders: sampled positions and velocities of LOLA's 24 joints in JOINT_NAMES order.

    Input: ``plant_state`` (the plant's state output). Outputs: ``position_rad`` (24),
    ``velocity_rad_per_s`` (24). resolution_rad quantizes the positions (0: off).
    """

    def __init__(self, plant: MultibodyPlant, rate_hz: float = 1000.0,
                 resolution_rad: float = 0.0):
        super().__init__()
        _check_rate("rate_hz", rate_hz)
        if not (math.isfinite(resolution_rad) and resolution_rad >= 0.0):
            raise ValueError(f"resolution_rad must be >= 0 and finite, got {resolution_rad}")
        nq = plant.num_positions()
        q_index = np.array(
            [plant.GetJointByName(n).position_start() for n in JOINT_NAMES])
        v_index = nq + np.array(
            [plant.GetJointByName(n).velocity_start() for n in JOINT_NAMES])
        self._qv_index = np.concatenate([q_index, v_index])  # [q, v] in the state
        self._resolution = resolution_rad
        self._state_port = self.DeclareVectorInputPort(
            "plant_state", plant.num_positions() + plant.num_velocities())
        n = len(JOINT_NAMES)
        self._state = self.DeclareDiscreteState(2 * n)
        self.DeclarePeriodicDiscreteUpdateEvent(1.0 / rate_hz, 0.0, self._UpdateSample)
        self.DeclareForcedDiscreteUpdateEvent(self._UpdateSample)
        self.DeclareVectorOutputPort(
            "position_rad", n, lambda c, o: o.SetFromVector(
                c.get_discrete_state(self._state).get_value()[:n]),
            prerequisites_of_calc={self.xd_ticket()})
        self.DeclareVectorOutputPort(
            "velocity_rad_per_s", n, lambda c, o: o.SetFromVector(
                c.get_discrete_state(self._state).get_value()[n:]),
            prerequisites_of_calc={self.xd_ticket()})

    @timed("joint_encoders")
    def _UpdateSample(self, context, discrete_state):
        sample = self._state_port.Eval(context)[self._qv_index]  # [q (24), v (24)]
        if self._resolution > 0:
            n = len(JOINT_NAMES)
            sample[:n] = np.round(sample[:n] / self._resolution) * self._resolution
        discrete_state.set_value(self._state, sample)


__all__ = ["ImuConfig", "ImuSensor", "FootForceSensors", "JointEncoders", "BASE_BODY",
           "check_imu_config"]
