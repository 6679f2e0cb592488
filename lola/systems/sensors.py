"""LOLA's sensors as sampled Drake systems: IMU, foot force/torque sensors, joint encoders.

These are the only way the controllers see the robot (DESIGN.md). Each sensor
samples the simulation plant at its own rate into discrete state, so its output
is a held sample, as on the real robot.
"""


from dataclasses import dataclass, field
import logging
import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.common.eigen_geometry import Quaternion
from pydrake.multibody.plant import ContactResults, MultibodyPlant
from pydrake.systems.framework import BasicVector, LeafSystem

from lola.rotations import cross3, matrix_to_quaternion, rotation_vector_to_matrix
from lola.robot.parameters import BASE_BODY, FOOT_BODIES, JOINT_NAMES, TOE_BODIES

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


def _frame_in_body(plant: MultibodyPlant, frame_name: str):
    frame = plant.GetFrameByName(frame_name)
    return frame.body(), frame.GetFixedPoseInBodyFrame()


class ImuSensor(LeafSystem):
    """Samples the upper body's ``imu`` frame: orientation in W and angular rate in the frame.

    Inputs: ``body_poses``, ``body_spatial_velocities`` (the plant's output ports).
    Outputs: ``orientation_wxyz`` (4, quaternion of R_WI), ``rpy_rad`` (3, roll-pitch-yaw
    of R_WI), ``angular_velocity_I_rad_per_s`` (3, w_WI expressed in I).
    """

    def __init__(self, plant: MultibodyPlant, config: ImuConfig, frame_name: str = "imu"):
        super().__init__()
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
        self._body_index = int(self._body.index())
        self._poses_port = self.DeclareAbstractInputPort(
            "body_poses", AbstractValue.Make([RigidTransform()]))
        self._velocities_port = self.DeclareAbstractInputPort(
            "body_spatial_velocities", plant.get_body_spatial_velocities_output_port().Allocate())
        # One sample = [qw, qx, qy, qz, wx, wy, wz]; the buffer holds delay + 1 samples.
        n = 7 * (self._delay_samples + 1)
        x0 = np.zeros(n)
        x0[0::7] = 1.0
        self._state = self.DeclareDiscreteState(x0)
        self.DeclarePeriodicDiscreteUpdateEvent(self._period_s, 0.0, self._UpdateSample)
        self.DeclareForcedDiscreteUpdateEvent(self._UpdateSample)
        self.DeclareVectorOutputPort("orientation_wxyz", 4, self._CalcOrientation,
                                     prerequisites_of_calc={self.xd_ticket()})
        self.DeclareVectorOutputPort("rpy_rad", 3, self._CalcRpy,
                                     prerequisites_of_calc={self.xd_ticket()})
        self.DeclareVectorOutputPort("angular_velocity_I_rad_per_s", 3, self._CalcRate,
                                     prerequisites_of_calc={self.xd_ticket()})

    def _true_sample(self, context) -> tuple[np.ndarray, np.ndarray]:
        X_WB = self._poses_port.Eval(context)[self._body_index]
        V_WB = self._velocities_port.Eval(context)[self._body_index]
        R_WI = X_WB.rotation().matrix() @ self._R_BI
        w_WI_I = R_WI.T @ V_WB.rotational()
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

    def _UpdateSample(self, context, discrete_state):
        R_WI, w_I = self._true_sample(context)
        if self._has_noise:
            step_index = int(round(context.get_time() / self._period_s))
            n = self._noise(step_index)
            dtheta = self._orientation_bias + self._config.orientation_noise_std_rad * n[:3]
            w_I = w_I + self._rate_bias + self._config.rate_noise_std_rad_per_s * n[3:]
            R_WI = R_WI @ rotation_vector_to_matrix(dtheta)
        old = context.get_discrete_state(self._state).get_value()
        new = np.empty_like(old)
        new[7:] = old[:-7]
        new[:4] = matrix_to_quaternion(R_WI)
        new[4:7] = w_I
        discrete_state.get_mutable_vector(self._state).set_value(new)

    def _output_sample(self, context) -> np.ndarray:
        return context.get_discrete_state(self._state).get_value()[-7:]

    def _CalcOrientation(self, context, output: BasicVector):
        output.SetFromVector(self._output_sample(context)[:4])

    def _CalcRpy(self, context, output: BasicVector):
        q = self._output_sample(context)[:4]
        output.SetFromVector(RollPitchYaw(Quaternion(q / np.linalg.norm(q))).vector())

    def _CalcRate(self, context, output: BasicVector):
        output.SetFromVector(self._output_sample(context)[4:])


class FootForceSensors(LeafSystem):
    """A 6-axis force/torque sensor per foot: the contact wrench on the foot (heel part and
    toe), about the sole frame origin, expressed in the sole frame.

    Inputs: ``contact_results``, ``body_poses``. Outputs: ``right_wrench``, ``left_wrench``:
    [tau_x, tau_y, tau_z, f_x, f_y, f_z] (N m, N) of the ground on the foot.
    """

    def __init__(self, plant: MultibodyPlant, scene_graph=None, rate_hz: float = 1000.0):
        super().__init__()
        self._period_s = 1.0 / rate_hz
        self._sides = ("right", "left")
        self._sole = {}
        self._body_side: dict[int, str] = {}
        for side in self._sides:
            body, X_FS = _frame_in_body(plant, f"{side}_sole")
            self._sole[side] = (int(body.index()), X_FS)
            self._body_side[int(plant.GetBodyByName(FOOT_BODIES[side]).index())] = side
            self._body_side[int(plant.GetBodyByName(TOE_BODIES[side]).index())] = side
        # Geometry id -> side, for hydroelastic contact surfaces.
        self._geometry_side = {}
        for body_index, side in self._body_side.items():
            body = plant.get_body(_body_index(body_index))
            for gid in plant.GetCollisionGeometriesForBody(body):
                self._geometry_side[gid] = side
        self._contacts_port = self.DeclareAbstractInputPort(
            "contact_results", AbstractValue.Make(ContactResults()))
        self._poses_port = self.DeclareAbstractInputPort(
            "body_poses", AbstractValue.Make([RigidTransform()]))
        self._state = self.DeclareDiscreteState(12)
        self.DeclarePeriodicDiscreteUpdateEvent(self._period_s, 0.0, self._UpdateSample)
        self.DeclareForcedDiscreteUpdateEvent(self._UpdateSample)
        self.DeclareVectorOutputPort(
            "right_wrench", 6, lambda c, o: o.SetFromVector(
                c.get_discrete_state(self._state).get_value()[:6]),
            prerequisites_of_calc={self.xd_ticket()})
        self.DeclareVectorOutputPort(
            "left_wrench", 6, lambda c, o: o.SetFromVector(
                c.get_discrete_state(self._state).get_value()[6:]),
            prerequisites_of_calc={self.xd_ticket()})

    def measure(self, context) -> dict[str, np.ndarray]:
        """The true contact wrenches now, {side: (6,)} in the sole frames."""
        results: ContactResults = self._contacts_port.Eval(context)
        poses = self._poses_port.Eval(context)
        # Accumulate force and torque about the world origin, in W.
        f_W = {s: np.zeros(3) for s in self._sides}
        t_W = {s: np.zeros(3) for s in self._sides}
        for i in range(results.num_point_pair_contacts()):
            info = results.point_pair_contact_info(i)
            f_B = info.contact_force()  # on body B, in W
            p = info.contact_point()
            a, b = int(info.bodyA_index()), int(info.bodyB_index())
            for body, sign in ((b, 1.0), (a, -1.0)):
                side = self._body_side.get(body)
                if side is not None:
                    f_W[side] += sign * f_B
                    t_W[side] += cross3(p, sign * f_B)
        for i in range(results.num_hydroelastic_contacts()):
            info = results.hydroelastic_contact_info(i)
            surface = info.contact_surface()
            F = info.F_Ac_W()  # on the body of geometry M, at the centroid, in W
            p_c = surface.centroid()
            for gid, sign in ((surface.id_M(), 1.0), (surface.id_N(), -1.0)):
                side = self._geometry_side.get(gid)
                if side is not None:
                    f = sign * F.translational()
                    f_W[side] += f
                    t_W[side] += sign * F.rotational() + cross3(p_c, f)
        out = {}
        for side in self._sides:
            body_index, X_FS = self._sole[side]
            X_WS = poses[body_index].multiply(X_FS)
            p_WS = X_WS.translation()
            R_SW = X_WS.rotation().inverse()
            tau_S_W = t_W[side] - cross3(p_WS, f_W[side])
            out[side] = np.concatenate([R_SW.multiply(tau_S_W), R_SW.multiply(f_W[side])])
        return out

    def _UpdateSample(self, context, discrete_state):
        w = self.measure(context)
        discrete_state.get_mutable_vector(self._state).set_value(
            np.concatenate([w["right"], w["left"]]))


def _body_index(i: int):
    from pydrake.multibody.tree import BodyIndex
    return BodyIndex(i)


def measured_cop_W(X_WS: dict, wrench_S: dict, min_force_N: float = 20.0):
    """The CoP measured by the foot sensors (W ground plane, m) and the feet in contact.

    X_WS: {side: RigidTransform of the sole frame}. wrench_S: {side: (6,) sensor wrench in
    the sole frame}. Returns (cop (2,) or None if the total normal force is below
    min_force_N, [sides carrying more than min_force_N])."""
    num = np.zeros(2)
    fz_total = 0.0
    loaded = []
    for side, X in X_WS.items():
        R = X.rotation().matrix()
        w = np.asarray(wrench_S[side], dtype=float)
        tau, f = R @ w[:3], R @ w[3:]
        if f[2] > min_force_N:
            p = X.translation()
            num += f[2] * np.array([p[0] - tau[1] / f[2], p[1] + tau[0] / f[2]])
            fz_total += f[2]
            loaded.append(side)
    if fz_total <= min_force_N:
        return None, loaded
    return num / fz_total, loaded


class JointEncoders(LeafSystem):
    """Joint encoders: sampled positions and velocities of LOLA's 24 joints in JOINT_NAMES order.

    Input: ``plant_state`` (the plant's state output). Outputs: ``position_rad`` (24),
    ``velocity_rad_per_s`` (24). resolution_rad quantizes the positions (0: off).
    """

    def __init__(self, plant: MultibodyPlant, rate_hz: float = 1000.0,
                 resolution_rad: float = 0.0):
        super().__init__()
        nq = plant.num_positions()
        self._q_index = np.array(
            [plant.GetJointByName(n).position_start() for n in JOINT_NAMES])
        self._v_index = nq + np.array(
            [plant.GetJointByName(n).velocity_start() for n in JOINT_NAMES])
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

    def _UpdateSample(self, context, discrete_state):
        x = self._state_port.Eval(context)
        q = x[self._q_index]
        if self._resolution > 0:
            q = np.round(q / self._resolution) * self._resolution
        discrete_state.get_mutable_vector(self._state).set_value(
            np.concatenate([q, x[self._v_index]]))


__all__ = ["ImuConfig", "ImuSensor", "FootForceSensors", "JointEncoders", "BASE_BODY"]
