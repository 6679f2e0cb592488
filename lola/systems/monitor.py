"""Evaluation monitor: records what happened in a run, for the report and the plots.

This is the experimenter's view, not the controller's: it may read the plant's true
state (it feeds nothing back).
"""


from dataclasses import dataclass
import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.plant import MultibodyPlant
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import EventStatus

from lola.control.nullspace import joint_limit_margins_rad
from lola.geometry.support import measured_cop_W, support_margin
from lola.robot.kinematics import TreePoses, frames_in_tree, tree_from_plant
from lola.rotations import matrix_to_rpy
from lola.systems.leaf_system import LolaLeafSystem
from lola.systems.timing import timed
from lola.robot.parameters import (BASE_BODY, FOOT_OUTLINE_M, JOINT_NAMES,
                                   NUM_JOINTS)


@dataclass
class FallCriteria:
    """A fall: the upper body inclination above max_inclination_rad or its height below
    min_height_m."""

    max_inclination_rad: float = 0.6
    min_height_m: float = 0.8


def check_fall_criteria(fall: FallCriteria) -> None:
    """Raise ValueError, naming the field, for criteria that cannot be evaluated."""
    for name in ("max_inclination_rad", "min_height_m"):
        value = getattr(fall, name)
        if not math.isfinite(value):
            raise ValueError(f"{name} must be finite, got {value}")


class Monitor(LolaLeafSystem):
    """Periodically records the plant's positions, the true base pose, CoM, sole poses,
    sensor wrenches, the measured CoP and the joints' tracking errors; detects falls.

    Inputs: ``plant_state`` (poses are evaluated on the monitor's own context of the
    plant), ``right_wrench``, ``left_wrench``, ``ideal_motion``, ``footstep_modification``,
    ``desired_state`` (optional: the joint commands [q_d, v_d] (48), in JOINT_NAMES order).

    control_period_s: the period of the joint commands. The plant's state at a record
    time followed the command of one control period earlier, ``q_d - v_d dt`` (the IK
    integrates ``q_d`` with ``v_d``): the tracking error is that minus the true q.
    """

    def __init__(self, plant: MultibodyPlant, period_s: float = 0.005,
                 fall: FallCriteria | None = None, control_period_s: float = 0.001):
        super().__init__()
        self._fall = fall or FallCriteria()
        # Poses, CoM and momentum from the compiled kinematic tree (lola.robot.kinematics;
        # equal to MultibodyPlant's to rounding), the base being its body 0.
        tree = tree_from_plant(plant)
        if tree.names[0] != BASE_BODY:
            raise ValueError(f"the plant's floating base is {tree.names[0]!r}, not {BASE_BODY!r}")
        self._poses = TreePoses(tree)
        self._A = np.empty((6, tree.nv))
        body, R_BS, p_BS = frames_in_tree(
            tree, [plant.GetFrameByName(f"{side}_sole") for side in ("right", "left")])
        self._soles = {side: (body[k], R_BS[k], p_BS[k])
                       for k, side in enumerate(("right", "left"))}
        self._state_port = self.DeclareVectorInputPort(
            "plant_state", plant.num_positions() + plant.num_velocities())
        self._wrench_ports = {s: self.DeclareVectorInputPort(f"{s}_wrench", 6)
                              for s in ("right", "left")}
        self._plan_port = self.DeclareAbstractInputPort("ideal_motion",
                                                        AbstractValue.Make(object()))
        self._modification_port = self.DeclareAbstractInputPort(
            "footstep_modification", AbstractValue.Make(object()))
        self._desired_port = self.DeclareVectorInputPort("desired_state", 2 * NUM_JOINTS)
        self._control_period_s = float(control_period_s)
        self.DeclarePeriodicPublishEvent(period_s, 0.0, self._Record)
        from lola.control.inverse_kinematics import VelocityIK
        # A kinematic evaluator (not a controller) for leg-to-leg SSV distances.
        self._kinematics = VelocityIK()
        self._q_joint_index = np.array(
            [plant.GetJointByName(n).position_start() for n in JOINT_NAMES])
        self._leg_and_pelvis = np.array(
            [i for i, n in enumerate(JOINT_NAMES)
             if not n.startswith(("head", "right_shoulder", "left_shoulder", "right_elbow",
                                  "left_elbow"))])
        self.reset()

    #: The recorded series (lists, or {side: list}), derived from the raw samples on first
    #: read: see :meth:`_Record`.
    SERIES = ("t", "q", "p_WB", "rpy_WB", "p_WCoM", "soles", "cop_W", "cop_inside", "cop_margin_m",
              "wrench", "joint_limit_margin_rad", "leg_distance_m", "vertical_angular_momentum",
              "joint_tracking_error_rad", "com_ideal", "cop_ref", "feet_target", "feet_ideal",
              "plan", "modification")

    def reset(self) -> None:
        self._raw: list[tuple] = []
        s = {name: [] for name in self.SERIES}
        for name in ("soles", "wrench", "feet_target", "feet_ideal"):
            s[name] = {"right": [], "left": []}
        s["plan"] = s["modification"] = None
        #: per record: |q_d - v_d dt - q| of each joint (24,) [rad] (joint_tracking_error_rad)
        self._series = s
        self.fall_time_s: float | None = None
        self.modifications = {}

    @timed("monitor")
    def _Record(self, context):
        """Store the raw sample (time, plant state, sensor wrenches, command, plan and
        modification) and detect a fall; the series are derived from the samples when
        first read (:meth:`_derive_pending`, the same numbers), so the loop pays only
        for the copies."""
        t = context.get_time()
        x = np.array(self._state_port.Eval(context))
        poses = self._poses
        poses.update(x[: poses.tree.nq])
        incl = math.acos(max(-1.0, min(1.0, poses.R_WB[0, 2, 2])))
        plan = self._plan_port.Eval(context) if self._plan_port.HasValue(context) else None
        if plan is not None and not hasattr(plan, "sample"):
            plan = None
        mod = None
        if plan is not None:
            from lola.planning.motion import modification_from_port

            mod = modification_from_port(self._modification_port, context)
            if mod is not None:
                self.modifications[mod.step_index] = mod
        desired = (np.array(self._desired_port.Eval(context))
                   if self._desired_port.HasValue(context) else None)
        self._raw.append((t, x, np.array(self._wrench_ports["right"].Eval(context)),
                          np.array(self._wrench_ports["left"].Eval(context)), desired, plan,
                          mod))
        if self.fall_time_s is None and (
                incl > self._fall.max_inclination_rad
                or poses.p_WB[0, 2] < self._fall.min_height_m):
            self.fall_time_s = t
        return EventStatus.Succeeded()

    def _derive_pending(self) -> None:
        raw, self._raw = self._raw, []
        for sample in raw:
            self._derive(*sample)

    def _derive(self, t, x, wrench_right, wrench_left, desired, plan, mod) -> None:
        """One record's series from its raw sample."""
        S = self._series
        poses = self._poses
        nq = poses.tree.nq
        q = x[:nq]
        poses.update(q)
        R_WB, p_WB, A, p_com = poses.R_WB, poses.p_WB, self._A, np.empty(3)
        poses.momentum(A, p_com)
        R = R_WB[0].copy()
        p_base = p_WB[0].copy()
        S["t"].append(t)
        S["q"].append(q)  # the plant's positions (a view of this sample's own copy)
        S["p_WB"].append(p_base)
        S["rpy_WB"].append(matrix_to_rpy(R))
        S["p_WCoM"].append(p_com)
        self._record_motion(plan, mod, t)
        margins = joint_limit_margins_rad(q[self._q_joint_index])
        S["joint_limit_margin_rad"].append(float(np.min(margins[self._leg_and_pelvis])))
        S["leg_distance_m"].append(float(np.min(self._kinematics.leg_distances_at(
            q[: self._kinematics.num_positions])[0])))  # LOLA's positions come first
        if desired is not None:
            n = desired.size // 2
            q_cmd = desired[:n] - self._control_period_s * desired[n:]
            S["joint_tracking_error_rad"].append(np.abs(q_cmd - q[self._q_joint_index]))
        h = A @ x[nq:]  # [L about the base origin; P], in W
        d = p_com - p_base
        # about the CoM: L_Bo - d x P, its z component
        S["vertical_angular_momentum"].append(float(h[2] - (d[0] * h[4] - d[1] * h[3])))
        X_WS = {}
        wrenches = {"right": wrench_right, "left": wrench_left}
        for side in ("right", "left"):
            b, R_BS, p_BS = self._soles[side]
            X_WS[side] = RigidTransform(RotationMatrix(R_WB[b] @ R_BS), p_WB[b] + R_WB[b] @ p_BS)
            S["soles"][side].append(np.concatenate(
                [X_WS[side].translation(), matrix_to_rpy(X_WS[side].rotation().matrix())]))
            S["wrench"][side].append(wrenches[side])
        cop, loaded = measured_cop_W(X_WS, wrenches)
        if cop is not None:
            corners = [(X_WS[s].rotation().matrix()[:2, :2] @ FOOT_OUTLINE_M.T).T
                       + X_WS[s].translation()[:2] for s in loaded]
            margin = support_margin(np.vstack(corners), cop)
            S["cop_W"].append(cop)
            S["cop_inside"].append(margin >= -1e-3)
            S["cop_margin_m"].append(margin)

    def _record_motion(self, plan, mod, t: float) -> None:
        from lola.planning.motion import adapted_sample

        if plan is None:
            return
        S = self._series
        ideal = plan.sample(t)
        target = ideal if mod is None else adapted_sample(plan, mod, t)
        S["com_ideal"].append(ideal.p_WCoM.copy())
        S["cop_ref"].append(ideal.p_WCoP_ref.copy())
        for side in ("right", "left"):
            S["feet_target"][side].append(target.feet[side].p_WS.copy())
            S["feet_ideal"][side].append(ideal.feet[side].p_WS.copy())
        S["plan"] = plan
        S["modification"] = mod

    @property
    def fell(self) -> bool:
        return self.fall_time_s is not None

    def max_inclination_rad(self) -> float:
        if not self.rpy_WB:
            return 0.0
        rpy = np.asarray(self.rpy_WB)
        return float(np.max(np.hypot(rpy[:, 0], rpy[:, 1])))


def _series_property(name: str) -> property:
    def get(self):
        self._derive_pending()
        return self._series[name]

    return property(get, doc=f"The recorded series {name!r}, derived on first read.")


# Properties, not __getattr__: a Python __getattr__ runs at every failed attribute lookup,
# the bindings' lookups of overrides included.
for _name in Monitor.SERIES:
    setattr(Monitor, _name, _series_property(_name))
del _name
