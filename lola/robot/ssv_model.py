"""LOLA's swept-sphere-volume (SSV) robot model R (paper section 4.1, Fig. 3).

Each entry of :data:`ROBOT_SSVS` is one SSV primitive rigidly attached to a body
of the model (``models/lola.sdf``):

- ``kind == "point"``: a point swept sphere (a sphere), one point;
- ``kind == "line"``: a line swept sphere (a capsule), two points.

Points are in the body frame (metres). Body frames sit on the joint axes of the
joint that carries the body (``lola.robot.make_model``): at the zero
configuration every body frame is parallel to the world frame (x forward, y
left, z up). The same primitives are written into the SDF as the robot's
collision geometry (``make_model``), so the planner's and the simulator's
robot geometry are one model.

The foot SSVs cover the foot above its 0.02 m thick rubber sole; the sole
itself is the compliant sole contact geometry (boxes) of the SDF. All foot and
toe SSVs lie inside the prism above their part of the sole, so they cannot
touch a flat floor that the sole stands on.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from lola.robot.parameters import (
    ANKLE_FROM_HEEL_M,
    ANKLE_HEIGHT_M,
    FOOT_HEEL_LENGTH_M,
    FOOT_WIDTH_M,
    HIP_SPACING_M,
    SHANK_LENGTH_M,
    THIGH_LENGTH_M,
    TOE_LENGTH_M,
)

#: Thickness of the rubber sole layer (compliant contact boxes), metres.
SOLE_THICKNESS_M = 0.02
#: Toe joint axis height above the sole (the middle of the sole layer), metres.
TOE_JOINT_HEIGHT_M = 0.5 * SOLE_THICKNESS_M

# --- Layout of the body frames (zero configuration), shared with make_model --
#: Upper-body box (x, y, z size) and its centre above the upper-body origin
#: (the pelvis joint), metres.
UPPER_BODY_SIZE_M = (0.25, 0.40, 0.55)
UPPER_BODY_BOX_BOTTOM_M = 0.02  # box bottom above the pelvis joint
#: Hip joint centres below the pelvis joint.
HIP_BELOW_PELVIS_M = 0.07
#: Pelvis box (x, y, z) and its centre in the pelvis frame.
PELVIS_SIZE_M = (0.15, 0.30, 0.12)
PELVIS_BOX_CENTER_Z_M = -0.01
#: Shoulder joints: lateral offset from the mid-plane and depth below the top
#: of the upper-body box.
SHOULDER_Y_M = 0.26
SHOULDER_BELOW_TOP_M = 0.05
UPPER_ARM_LENGTH_M = 0.30
FOREARM_LENGTH_M = 0.30
#: Head box (x, y, z); head tilt axis above the head pan joint (top of the
#: upper-body box); head box bottom relative to the tilt axis.
HEAD_SIZE_M = (0.15, 0.20, 0.15)
HEAD_TILT_ABOVE_PAN_M = 0.04
HEAD_BOX_BOTTOM_BELOW_TILT_M = 0.01


class RobotSSV(NamedTuple):
    """One SSV primitive of the robot model; unpacks as (body, kind, points_m, radius_m).

    body: body name in the model. kind: "point" (sphere) or "line" (capsule).
    points_m: (1, 3) or (2, 3) array, points in the body frame [m].
    radius_m: sweep radius [m].
    """

    body: str
    kind: str
    points_m: np.ndarray
    radius_m: float


def make_ssv(body: str, kind: str, points_m, radius_m: float) -> RobotSSV:
    """A checked :class:`RobotSSV`; ``ValueError`` on a bad kind, shape or radius."""
    pts = np.asarray(points_m, dtype=float)
    expected = {"point": 1, "line": 2}
    if kind not in expected:
        raise ValueError(f"SSV kind must be 'point' or 'line', got {kind!r}")
    if pts.shape != (expected[kind], 3) or not np.all(np.isfinite(pts)):
        raise ValueError(
            f"SSV {kind!r} on {body} needs {expected[kind]} finite points of 3, got {pts!r}"
        )
    if not float(radius_m) > 0.0:
        raise ValueError(f"SSV radius must be positive, got {radius_m}")
    pts.setflags(write=False)
    return RobotSSV(body, kind, pts, float(radius_m))


def _line(body: str, a, b, r: float) -> RobotSSV:
    return make_ssv(body, "line", [a, b], r)


def _point(body: str, a, r: float) -> RobotSSV:
    return make_ssv(body, "point", [a], r)


def _build() -> tuple[RobotSSV, ...]:
    out: list[RobotSSV] = []
    # Upper body (origin on the pelvis joint): two vertical capsules side by side.
    ub_bottom = UPPER_BODY_BOX_BOTTOM_M
    ub_top = ub_bottom + UPPER_BODY_SIZE_M[2]
    r_ub = 0.115
    for y in (-0.09, 0.09):
        out.append(_line("upper_body", (0.0, y, ub_bottom + r_ub), (0.0, y, ub_top - r_ub), r_ub))
    # Pelvis: one lateral capsule between the hips.
    out.append(
        _line("pelvis", (0.0, -HIP_SPACING_M / 2, PELVIS_BOX_CENTER_Z_M),
              (0.0, HIP_SPACING_M / 2, PELVIS_BOX_CENTER_Z_M), 0.07)
    )
    for side in ("right", "left"):
        # Thigh (origin at the hip centre) and shank (origin on the knee axis).
        out.append(_line(f"{side}_thigh", (0.0, 0.0, -0.05), (0.0, 0.0, -(THIGH_LENGTH_M - 0.04)),
                         0.07))
        out.append(_line(f"{side}_shank", (0.0, 0.0, -0.04), (0.0, 0.0, -(SHANK_LENGTH_M - 0.08)),
                         0.055))
        # Foot heel part (origin on the ankle axes): two longitudinal capsules
        # resting on the sole layer, inside the heel part's outline.
        r_f = 0.035
        z_f = -ANKLE_HEIGHT_M + SOLE_THICKNESS_M + r_f
        x_back = -ANKLE_FROM_HEEL_M + r_f
        x_front = FOOT_HEEL_LENGTH_M - ANKLE_FROM_HEEL_M - r_f
        for y in (-(FOOT_WIDTH_M / 2 - r_f), FOOT_WIDTH_M / 2 - r_f):
            out.append(_line(f"{side}_foot", (x_back, y, z_f), (x_front, y, z_f), r_f))
        # Toe segment (origin on the toe axis, mid-sole): one lateral capsule.
        r_t = 0.02
        z_t = SOLE_THICKNESS_M / 2 + r_t
        x_t = TOE_LENGTH_M / 2
        out.append(_line(f"{side}_toe", (x_t, -(FOOT_WIDTH_M / 2 - r_t), z_t),
                         (x_t, FOOT_WIDTH_M / 2 - r_t, z_t), r_t))
        # Arms (origins on the shoulder and elbow axes).
        out.append(_line(f"{side}_upper_arm", (0.0, 0.0, -0.03),
                         (0.0, 0.0, -(UPPER_ARM_LENGTH_M - 0.03)), 0.045))
        out.append(_line(f"{side}_forearm", (0.0, 0.0, -0.03),
                         (0.0, 0.0, -(FOREARM_LENGTH_M - 0.08)), 0.04))
        out.append(_point(f"{side}_forearm", (0.0, 0.0, -(FOREARM_LENGTH_M - 0.04)), 0.045))
    # Head (origin on the tilt axis): a lateral capsule.
    z_h = -HEAD_BOX_BOTTOM_BELOW_TILT_M + HEAD_SIZE_M[2] / 2
    out.append(_line("head", (0.0, -0.03, z_h), (0.0, 0.03, z_h), 0.085))
    return tuple(out)


#: The robot's SSV model: every primitive on every body.
ROBOT_SSVS: tuple[RobotSSV, ...] = _build()


def ssvs_of_body(body: str) -> list[RobotSSV]:
    """The SSV primitives attached to ``body`` (empty if it has none)."""
    return [s for s in ROBOT_SSVS if s.body == body]
