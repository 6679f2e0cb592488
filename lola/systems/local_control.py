"""Local control as a Drake system (paper 3.2): reactive (self-)collision avoidance and
contact force control modify the adapted motion, then velocity-level inverse kinematics
with nullspace optimisation, at 1 kHz.

Reads only sensors (IMU, foot force/torque sensors; encoders at start-up) and the
planned/adapted motion. Writes the desired joint state for LOLA's joint controllers.
"""


from dataclasses import dataclass, field
import logging
import math
import queue
import sys
import threading

import numpy as np
from pydrake.common.value import AbstractValue

from lola.control.collision_avoidance import (
    STATE_SIZE as RCA_STATE_SIZE,
    CollisionAvoidanceConfig,
    SelfCollisionAvoidance,
    swing_phase,
)
from lola.control.contact_force_control import (
    ContactForceControlConfig,
    STATE_SIZE as CFC_STATE_SIZE,
    config_vector,
    update_vector,
)
from lola.control.inverse_kinematics import IkConfig, VelocityIK
from lola.planning.motion import adapted_sample, modification_from_port
from lola.robot.parameters import NUM_JOINTS
from lola.rotations import inclination_error, quaternion_to_matrix
from lola.systems.leaf_system import LolaLeafSystem
from lola.systems.timing import timed

_log = logging.getLogger(__name__)

#: The head's look-ahead (``head_look_ahead_s > 0``): the pan target's bound [rad], how often
#: it is set [s], and the feet's travel below which it is straight ahead [m].
HEAD_PAN_LIMIT_RAD = math.radians(45.0)
HEAD_TARGET_PERIOD_S = 0.05
HEAD_LOOK_MIN_M = 0.10

#: The cycle's sensor vector: (name, slice) of its parts.
_SENSOR_PARTS = (("IMU orientation", slice(0, 4)), ("IMU rate", slice(4, 7)),
                 ("right foot wrench", slice(7, 13)), ("left foot wrench", slice(13, 19)))


@dataclass
class LocalControlConfig:
    """rate_hz: control rate. contact_force_control: the stabilizer. ik: the inverse
    kinematics (task gains, nullspace weights). collision_avoidance: the swing foot's
    reactive self-collision avoidance (on only while ``ik.w_collision > 0``)."""

    rate_hz: float = 1000.0
    contact_force_control: ContactForceControlConfig = field(
        default_factory=ContactForceControlConfig)
    ik: IkConfig = field(default_factory=IkConfig)
    collision_avoidance: CollisionAvoidanceConfig = field(
        default_factory=CollisionAvoidanceConfig)
    #: Compute each cycle on a worker thread, started by a publish event at the same
    #: instant from the same inputs, so that it runs while the plant steps (in C++,
    #: without Python's lock). The discrete update then takes the result: bit-identical
    #: to computing it in the update (false), which it falls back to whenever the
    #: inputs it finds differ from those the worker used.
    parallel: bool = True


def check_local_control_config(config: LocalControlConfig) -> None:
    """Raise ValueError, naming the field, for a rate local control cannot run at."""
    if not (math.isfinite(config.rate_hz) and config.rate_hz > 0.0):
        raise ValueError(f"rate_hz must be positive and finite, got {config.rate_hz}")


class LocalControl(LolaLeafSystem):
    """Inputs: ``motion`` (abstract PlannedMotion), ``footstep_modification`` (abstract
    FootstepModification; optional: unconnected means none),
    ``imu_orientation_wxyz`` (4), ``imu_angular_velocity`` (3, in the IMU frame),
    ``right_wrench``, ``left_wrench`` (6 each). The joints follow the commanded
    positions (the plant's PD actuators), so the cycle integrates its own q_d rather than
    reading the encoders.
    Output: ``desired_state`` (48: joint positions then velocities, JOINT_NAMES order).

    With ``config.parallel`` each cycle runs on a worker thread, started by a publish event
    at the same instant from the same inputs, while the plant steps; the update takes its
    result when its own inputs are bit for bit the worker's, else computes the cycle
    itself (``speculation_misses`` counts those).
    """

    def __init__(self, config: LocalControlConfig, motion_example, q0_full: np.ndarray,
                 head_look_ahead_s: float = 0.0):
        super().__init__()
        check_local_control_config(config)
        if not (math.isfinite(head_look_ahead_s) and head_look_ahead_s >= 0.0):
            raise ValueError(f"head_look_ahead_s must be >= 0, got {head_look_ahead_s!r}")
        self._config = config
        self._look_ahead_s = float(head_look_ahead_s)
        self._head_key = None
        self._dt_s = 1.0 / config.rate_hz
        self._ik = VelocityIK(config.ik)
        self._ik.reset(q0_full)
        self._nq = self._ik.num_positions
        self._mass_kg = self._ik.total_mass_kg
        self._R_BI = self._ik.imu_rotation_in_body()
        self._rca = SelfCollisionAvoidance(config.collision_avoidance, self._ik)
        self._rca.warm_up()  # its kernels' first use is in the first swing, mid-run
        self._cfc_config = config_vector(config.contact_force_control)
        self._weight_N = self._mass_kg * 9.81
        self._motion_port = self.DeclareAbstractInputPort(
            "motion", AbstractValue.Make(motion_example))
        self._modification_port = self.DeclareAbstractInputPort(
            "footstep_modification", AbstractValue.Make(object()))
        # E (EnvironmentModel; optional): the swing leg avoids its obstacles (paper 4.5).
        self._environment_port = self.DeclareAbstractInputPort(
            "environment", AbstractValue.Make(object()))
        self._imu_q_port = self.DeclareVectorInputPort("imu_orientation_wxyz", 4)
        self._imu_w_port = self.DeclareVectorInputPort("imu_angular_velocity", 3)
        self._wrench_ports = {
            "right": self.DeclareVectorInputPort("right_wrench", 6),
            "left": self.DeclareVectorInputPort("left_wrench", 6),
        }
        # Discrete state: [q_d (nq), v_joints_d (24), stabilizer (6), collision avoidance
        # (13)].
        self._cfc_slice = slice(self._nq + NUM_JOINTS, self._nq + NUM_JOINTS + CFC_STATE_SIZE)
        self._rca_slice = slice(self._cfc_slice.stop, self._cfc_slice.stop + RCA_STATE_SIZE)
        x0 = np.concatenate([q0_full, np.zeros(NUM_JOINTS), np.zeros(CFC_STATE_SIZE),
                             self._rca.initial_state()])
        self._state = self.DeclareDiscreteState(x0)
        # The joint command [q_j, v_j] (48) as its own state group, so that the plant reads
        # it without a Python call.
        self._desired = self.DeclareDiscreteState(
            np.concatenate([self._ik.joint_positions(q0_full), np.zeros(NUM_JOINTS)]))
        self.DeclarePeriodicDiscreteUpdateEvent(self._dt_s, 0.0, self._Update)
        self.DeclareStateOutputPort("desired_state", self._desired)
        self.DeclareVectorOutputPort(
            "stabilizer_state", CFC_STATE_SIZE, self._CalcStabilizerState,
            prerequisites_of_calc={self.xd_ticket()})
        self._last_diagnostics: dict = {}
        self._bad_sensor_cycles = 0  # consecutive cycles with a non-finite sensor sample
        #: Cycles whose worker result was discarded (inputs changed in between).
        self.speculation_misses = 0
        self._pending: _Job | None = None
        if config.parallel:
            # Publish events at t come before the discrete updates at t and see the same
            # context: the worker starts from exactly the update's inputs.
            self.DeclarePeriodicPublishEvent(self._dt_s, 0.0, self._Prepare)
            # The simulator's thread takes Python's lock back within 50 us (default 5 ms)
            # when it needs it for another system while the worker computes.
            sys.setswitchinterval(min(sys.getswitchinterval(), 5e-5))

    @property
    def ik(self) -> VelocityIK:
        """The internal model (waits for a running worker cycle; its q_d may then be one
        cycle ahead of the context's)."""
        self._wait()
        return self._ik

    @property
    def last_diagnostics(self) -> dict:
        self._wait()
        return self._last_diagnostics

    def _wait(self) -> None:
        if self._pending is not None:
            self._pending.wait()

    def _read_inputs(self, context) -> "_CycleInputs":
        sensors = np.concatenate([
            self._imu_q_port.Eval(context), self._imu_w_port.Eval(context),
            self._wrench_ports["right"].Eval(context), self._wrench_ports["left"].Eval(context)])
        env = (self._environment_port.Eval(context)
               if self._environment_port.HasValue(context) else None)
        return _CycleInputs(
            context.get_time(), context.get_discrete_state(self._state).get_value().copy(),
            self._motion_port.Eval(context),
            modification_from_port(self._modification_port, context), sensors, env)

    @timed("local_control_prepare")
    def _Prepare(self, context) -> None:
        """Publish event: start this instant's cycle on the worker."""
        if self._pending is not None:  # never taken by an update: undo its effects
            self._discard(self._pending)
        inputs = self._read_inputs(context)
        self._pending = _worker().submit(self._cycle, inputs, self._ik.save_state())

    def _discard(self, job: "_Job") -> None:
        job.wait(rethrow=False)
        self._ik.restore_state(job.ik_state)
        self._pending = None

    @timed("local_control_update")
    def _Update(self, context, discrete_state):
        inputs = self._read_inputs(context)
        job = self._pending
        if job is not None and job.inputs.same_as(inputs):
            self._pending = None
            x_new, desired = job.wait()
        else:
            if job is not None:
                self._discard(job)
                self.speculation_misses += 1
            x_new, desired = self._cycle(inputs)
        discrete_state.set_value(self._state, x_new)
        discrete_state.set_value(self._desired, desired)

    @timed("local_control")
    def _cycle(self, inputs: "_CycleInputs") -> tuple[np.ndarray, np.ndarray]:
        """One control cycle from ``inputs``: (new state, joint command [q_j, v_j])."""
        x, t, plan = inputs.x, inputs.t_s, inputs.plan
        q_d = x[: self._nq]
        dt = self._dt_s
        target = adapted_sample(plan, inputs.modification, t)
        ik = self._ik
        ik.sync(q_d)
        self._rca.set_environment(inputs.environment)
        # Reactive collision avoidance on the internal model at q_d (w_ad -> w_ad').
        rca, target = self._rca.update(x[self._rca_slice], target,
                                       swing_phase(plan.motion, t), t, dt)
        sensors = inputs.sensors
        self._check_sensors(sensors, t)
        quat, w_I = sensors[0:4], sensors[4:7]
        R_WI = quaternion_to_matrix(quat)
        if R_WI is None:  # a NaN or zero IMU sample: no inclination feedback this cycle
            R_WI = target.R_WB @ self._R_BI
            w_I = np.zeros(3)
        R_WB = R_WI @ self._R_BI.T
        incl = inclination_error(R_WB, target.R_WB)
        rate = R_WI @ w_I - target.w_WB
        # Contact force control (update_vector: update_contact_force_control on vectors).
        fr, fl = target.feet["right"], target.feet["left"]
        sw = _swing_weights(plan, t, target.feet)
        cfc, moment, f_d, tau_d, contact = update_vector(
            x[self._cfc_slice], self._cfc_config, dt, target.p_WCoP_ref,
            np.array([fr.p_WS, fl.p_WS]), np.array([fr.R_WS, fl.R_WS]),
            np.array([fr.in_contact, fl.in_contact]),
            np.array([sensors[7:13], sensors[13:19]]),
            incl[:2], rate[:2], self._weight_N, np.array([sw["right"], sw["left"]]))
        self._last_diagnostics = {
            "moment_Nm": moment, "desired_force_N": {"right": f_d[0], "left": f_d[1]},
            "desired_torque_Nm": {"right": tau_d[0], "left": tau_d[1]},
            "contact": {"right": bool(contact[0]), "left": bool(contact[1])},
            "inclination_rad": incl[:2],
            "collision_avoidance_offset": self._rca.diagnostics.offset}
        offsets = {"right": (cfc[2:5], np.array([cfc[0], cfc[1], 0.0])),
                   "left": (cfc[7:10], np.array([cfc[5], cfc[6], 0.0]))}
        if self._look_ahead_s > 0.0:
            self._look_ahead(plan, t, target)
        q_joints, v_joints = ik.step(target, dt, foot_offsets=offsets)
        q_new = ik.q_d
        if not (np.all(np.isfinite(q_new)) and np.all(np.isfinite(v_joints))):
            _log.error("local control produced a non-finite command at t=%.3f s; holding", t)
            q_new, v_joints = q_d, np.zeros(NUM_JOINTS)
        return (np.concatenate([q_new, v_joints, cfc, rca]),
                np.concatenate([ik.joint_positions(q_new), v_joints]))

    def _look_ahead(self, plan, t_s: float, target) -> None:
        """The head's pan posture toward where the feet will be ``head_look_ahead_s`` from
        now (the plan's feet mid-point then, seen from now's), relative to the upper body's
        planned heading, within HEAD_PAN_LIMIT_RAD; set every HEAD_TARGET_PERIOD_S from the
        plan and the time alone (so that a worker's cycle and the update's agree)."""
        key = (plan.plan_id, int(t_s / HEAD_TARGET_PERIOD_S))
        if key == self._head_key:
            return
        self._head_key = key
        ahead = plan.sample(t_s + self._look_ahead_s)
        now = 0.5 * (target.feet["right"].p_WS + target.feet["left"].p_WS)
        then = 0.5 * (ahead.feet["right"].p_WS + ahead.feet["left"].p_WS)
        d = then[:2] - now[:2]
        pan = 0.0
        if np.hypot(*d) > HEAD_LOOK_MIN_M:
            yaw_B = math.atan2(target.R_WB[1, 0], target.R_WB[0, 0])
            pan = math.remainder(math.atan2(d[1], d[0]) - yaw_B, math.tau)
        self._ik.set_posture_nominal("head_pan", float(np.clip(pan, -HEAD_PAN_LIMIT_RAD,
                                                               HEAD_PAN_LIMIT_RAD)))

    def _check_sensors(self, sensors: np.ndarray, t_s: float) -> None:
        """Log where a sensor sample is not finite (once per episode, and when it ends).
        The cycle's fallbacks: no inclination feedback without a finite IMU sample, and a
        foot without a finite wrench is treated as not in contact by the stabilizer."""
        if np.isfinite(sensors).all():
            if self._bad_sensor_cycles:
                _log.warning("local control: sensor samples finite again at t=%.3f s after "
                             "%d cycles", t_s, self._bad_sensor_cycles)
                self._bad_sensor_cycles = 0
            return
        if self._bad_sensor_cycles == 0:
            bad = [name for name, part in _SENSOR_PARTS
                   if not np.all(np.isfinite(sensors[part]))]
            _log.warning("local control: non-finite sensor sample at t=%.3f s (%s): no "
                         "inclination feedback without the IMU, a foot without its wrench "
                         "taken as not in contact, until they are finite", t_s, ", ".join(bad))
        self._bad_sensor_cycles += 1

    def _CalcStabilizerState(self, context, output):
        x = context.get_discrete_state(self._state).get_value()
        output.SetFromVector(x[self._cfc_slice])


@dataclass
class _CycleInputs:
    """What one local-control cycle reads: time, its state, the plan, the modification,
    the sensors [IMU quaternion (4), rate (3), right wrench (6), left wrench (6)]."""

    t_s: float
    x: np.ndarray
    plan: object
    modification: object
    sensors: np.ndarray
    environment: object = None

    def same_as(self, other: "_CycleInputs") -> bool:
        """Bit for bit (NaN included)."""
        return (self.t_s == other.t_s and self.plan is other.plan
                and self.modification is other.modification
                and self.environment is other.environment
                and self.x.tobytes() == other.x.tobytes()
                and self.sensors.tobytes() == other.sensors.tobytes())


class _Job:
    """``fn(inputs)`` run on the worker thread; ``wait`` returns its result or raises its
    error. ``ik_state``: the IK's state before it, to undo it (VelocityIK.save_state)."""

    def __init__(self, fn, inputs: _CycleInputs, ik_state):
        self.fn, self.inputs, self.ik_state = fn, inputs, ik_state
        # Held until the job is done (a lock costs a tenth of a threading.Event to make).
        self._running = threading.Lock()
        self._running.acquire()
        self._result = self._error = None

    def run(self) -> None:
        try:
            self._result = self.fn(self.inputs)
        except BaseException as e:  # handed to the simulator's thread by wait()
            self._error = e
        finally:
            self._running.release()

    def wait(self, rethrow: bool = True):
        with self._running:  # returns once run() has released it; can be called again
            pass
        if self._error is not None and rethrow:
            raise self._error
        return self._result


class _Worker:
    """One daemon thread that runs jobs in order (shared by all LocalControl systems)."""

    def __init__(self) -> None:
        self._queue: queue.SimpleQueue = queue.SimpleQueue()
        threading.Thread(target=self._loop, name="lola-local-control", daemon=True).start()

    def _loop(self) -> None:
        while True:
            self._queue.get().run()

    def submit(self, fn, inputs: _CycleInputs, ik_state) -> _Job:
        job = _Job(fn, inputs, ik_state)
        self._queue.put(job)
        return job


_WORKER_THREAD: _Worker | None = None


def _worker() -> _Worker:
    global _WORKER_THREAD
    if _WORKER_THREAD is None:
        _WORKER_THREAD = _Worker()
    return _WORKER_THREAD


def _swing_weights(plan, t_s: float, feet: dict) -> dict:
    """Landing-compensation weight of each swinging foot: 0 at lift-off rising smoothly to
    1 at mid-swing (a stance foot: 0)."""
    out = {}
    support, k, _, swing = plan.motion.gait_phase(t_s)
    for side in feet:
        out[side] = 0.0
    if swing is not None and 0 <= k < len(plan.motion.step_liftoff_times_s):
        t_lift = float(plan.motion.step_liftoff_times_s[k])
        t_td = float(plan.motion.step_end_times_s[k])
        s = min(1.0, max(0.0, (t_s - t_lift) / max(0.5 * (t_td - t_lift), 1e-6)))
        out[swing] = s * s * (3.0 - 2.0 * s)
    return out
