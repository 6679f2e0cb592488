"""Shared data types between step source/planner, ideal motion, adaptation and local control.

All poses in the world frame W (z up, x the walking direction), SI units, radians.
The foot pose is that of the sole frame: origin on the sole below the ankle
axes, x forward along the foot, z along the sole normal.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

SIDES = ("right", "left")


def other_side(side: str) -> str:
    """The other foot: "right" <-> "left"."""
    if side not in SIDES:
        raise ValueError(f"side must be 'right' or 'left', got {side!r}")
    return "left" if side == "right" else "right"


@dataclass(frozen=True)
class Footstep:
    """A foothold: where the sole frame of ``foot`` is placed.

    foot: "right" or "left". x_m, y_m, z_m: sole origin in W. yaw_rad: foot yaw in W.
    step_time_s: duration of the step that places this foot (double + single support).
    swing_height_m: apex height of the swing foot above the higher of start and end, or None
    for the pattern's default. swing_apex_share: share of the swing time at which the apex
    is reached, in (0, 1), or None for the pattern's (IdealMotionOptions.swing_apex_share).
    swing_hold_share: share of the swing time the apex height is held, centred on the apex
    (0: a peak; ``lola.planning.swing.swing_trajectory``). heel_lift_rad: the swing foot's
    heel-first lift (``lola.planning.swing.heel_lift``), or None for the pattern's
    (WalkingParameters.heel_lift_rad).
    """

    foot: str
    x_m: float
    y_m: float
    z_m: float = 0.0
    yaw_rad: float = 0.0
    step_time_s: float = 0.8
    swing_height_m: float | None = None
    swing_apex_share: float | None = None
    swing_hold_share: float = 0.0
    heel_lift_rad: float | None = None

    @property
    def xy(self) -> np.ndarray:
        return np.array([self.x_m, self.y_m])

    @property
    def position(self) -> np.ndarray:
        return np.array([self.x_m, self.y_m, self.z_m])


@dataclass(frozen=True)
class WalkingParameters:
    """p_wp of the paper (3.2): footholds, step times, and motion parameters.

    initial_right, initial_left: where the feet stand when the pattern starts.
    steps: the footholds to be placed in order (alternating feet); each carries its
    step time. double_support_ratio: share of each step time spent in double
    support, at the start of the step. com_height_m: CoM height above the mean
    stance sole height. swing_height_m: default swing apex height. swing_pitch_rad: the
    swing foot's toe-down pitch at the apex (``lola.planning.swing.swing_pitch``; 0: flat).
    heel_lift_rad: the swing foot's heel-first lift about its toe tip just after lift-off
    (``lola.planning.swing.heel_lift``; 0: off).
    """

    initial_right: Footstep
    initial_left: Footstep
    steps: tuple[Footstep, ...]
    double_support_ratio: float = 0.2
    com_height_m: float = 0.9
    swing_height_m: float = 0.05
    swing_pitch_rad: float = 0.0
    heel_lift_rad: float = 0.0


@dataclass(frozen=True)
class FootState:
    """Desired pose and twist of one sole frame in W.

    R_WS: rotation (3x3). p_WS: position (3,). v_WS, w_WS: linear and angular velocity
    (3,). in_contact: the foot is planned to be on the ground (stance).
    """

    p_WS: np.ndarray
    R_WS: np.ndarray
    v_WS: np.ndarray
    w_WS: np.ndarray
    in_contact: bool


@dataclass(frozen=True)
class TaskSpaceSample:
    """w(t) of the paper: the task-space targets at one instant.

    p_WCoM, v_WCoM: whole-robot CoM position and velocity in W. R_WB, w_WB: upper
    body orientation and angular velocity. feet: {"right": FootState, "left": ...}.
    p_WCoP_ref: CoP reference (3,), on the ground. support: "double", "right" or
    "left" (the stance foot in single support). step_index: index into
    WalkingParameters.steps of the step in progress (-1 before the first, len at the
    end). phase: 0..1 within that step.
    """

    t_s: float
    p_WCoM: np.ndarray
    v_WCoM: np.ndarray
    R_WB: np.ndarray
    w_WB: np.ndarray
    feet: dict
    p_WCoP_ref: np.ndarray
    support: str
    step_index: int
    phase: float
    extras: dict = field(default_factory=dict)
