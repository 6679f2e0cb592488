"""LOLA's data: joints, limits, segment sizes and masses, foot and step limits.

Sources and status (published or estimate) are in ``docs/robot.md``. This module
is the single place these numbers live; the model generator
(``lola.robot.make_model``), the controllers and the planners read them here.

Conventions: SI units, radians. Robot frame: x forward, y left, z up. Flexion
axes are mirrored between the legs and arms (right +y, left -y), so that the
same physical motion has opposite signs, as in LOLA's joint tables.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np

DEG = math.pi / 180.0


@dataclass(frozen=True)
class JointSpec:
    """One revolute joint of LOLA.

    name: joint name in the model (also the actuator name + "_motor").
    parent, child: body names in the model.
    axis: unit rotation axis in the child frame (= parent frame at q = 0).
    lower_rad, upper_rad: hardware limits.
    effort_limit_Nm: motor torque limit at the joint.
    """

    name: str
    parent: str
    child: str
    axis: tuple[float, float, float]
    lower_rad: float
    upper_rad: float
    effort_limit_Nm: float


def _leg(side: str) -> list[JointSpec]:
    s = 1.0 if side == "right" else -1.0  # axis mirror for flexion/adduction/rotation
    r = side == "right"
    lim = {
        # (right, left) hardware limits in degrees, docs/robot.md
        "hip_rotation": ((-26.1, 24.7), (-24.3, 25.7)),
        "hip_adduction": ((-34.5, 40.4), (-31.3, 38.1)),
        "hip_flexion": ((-92.0, 44.9), (-44.0, 91.3)),
        "knee_flexion": ((-4.5, 120.0), (-119.5, 4.4)),
        "ankle_adduction": ((-23.5, 23.9), (-23.0, 24.5)),
        "ankle_flexion": ((-49.0, 43.8), (-44.0, 48.0)),
        "toe_flexion": ((-49.5, 14.3), (-15.8, 48.8)),
    }
    effort = {
        "hip_rotation": 150.0,
        "hip_adduction": 250.0,
        "hip_flexion": 300.0,
        "knee_flexion": 300.0,
        "ankle_adduction": 150.0,
        "ankle_flexion": 250.0,
        "toe_flexion": 40.0,
    }
    # Kinematic chain: pelvis -> hip_rotation(z) -> hip_adduction(x) ->
    # hip_flexion(y) -> thigh -> knee_flexion(y) -> shank -> ankle_flexion(y) ->
    # ankle_adduction(x) -> foot -> toe_flexion(y) -> toe.
    chain = [
        ("hip_rotation", "pelvis", f"{side}_hip_rotation_link", (0.0, 0.0, s)),
        ("hip_adduction", f"{side}_hip_rotation_link", f"{side}_hip_adduction_link", (s, 0.0, 0.0)),
        ("hip_flexion", f"{side}_hip_adduction_link", f"{side}_thigh", (0.0, s, 0.0)),
        ("knee_flexion", f"{side}_thigh", f"{side}_shank", (0.0, s, 0.0)),
        ("ankle_flexion", f"{side}_shank", f"{side}_ankle_link", (0.0, s, 0.0)),
        ("ankle_adduction", f"{side}_ankle_link", f"{side}_foot", (s, 0.0, 0.0)),
        ("toe_flexion", f"{side}_foot", f"{side}_toe", (0.0, s, 0.0)),
    ]
    specs = {}
    for base, parent, child, axis in chain:
        lo, hi = lim[base][0 if r else 1]
        specs[base] = JointSpec(f"{side}_{base}", parent, child, axis, lo * DEG, hi * DEG, effort[base])
    order = ["hip_rotation", "hip_adduction", "hip_flexion", "knee_flexion",
             "ankle_adduction", "ankle_flexion", "toe_flexion"]
    return [specs[k] for k in order]


def _arm(side: str) -> list[JointSpec]:
    s = 1.0 if side == "right" else -1.0
    r = side == "right"
    lim = {
        "shoulder_flexion": ((-170.0, 60.0), (-60.0, 170.0)),
        "shoulder_adduction": ((-120.0, 1.5), (-120.0, 1.5)),
        "elbow_flexion": ((-120.0, 5.0), (-5.0, 120.0)),
    }
    chain = [
        ("shoulder_flexion", "upper_body", f"{side}_shoulder_link", (0.0, s, 0.0)),
        ("shoulder_adduction", f"{side}_shoulder_link", f"{side}_upper_arm", (s, 0.0, 0.0)),
        ("elbow_flexion", f"{side}_upper_arm", f"{side}_forearm", (0.0, s, 0.0)),
    ]
    out = []
    for base, parent, child, axis in chain:
        lo, hi = lim[base][0 if r else 1]
        out.append(JointSpec(f"{side}_{base}", parent, child, axis, lo * DEG, hi * DEG, 60.0))
    return out


#: LOLA's 24 joints in the robot software's order (docs/robot.md). The upper body is
#: the floating base; the pelvis hangs below it on pelvis_rotation (z) and
#: pelvis_adduction (x).
JOINTS: tuple[JointSpec, ...] = tuple(
    [
        JointSpec("pelvis_rotation", "upper_body", "pelvis_rotation_link", (0.0, 0.0, 1.0),
                  -19.4 * DEG, 19.4 * DEG, 200.0),
        JointSpec("pelvis_adduction", "pelvis_rotation_link", "pelvis", (1.0, 0.0, 0.0),
                  -15.1 * DEG, 14.7 * DEG, 300.0),
    ]
    + _leg("right")
    + _leg("left")
    + _arm("right")
    + _arm("left")
    + [
        JointSpec("head_pan", "upper_body", "head_pan_link", (0.0, 0.0, 1.0),
                  -113.0 * DEG, 113.0 * DEG, 20.0),
        JointSpec("head_tilt", "head_pan_link", "head", (0.0, 1.0, 0.0),
                  -51.0 * DEG, 11.0 * DEG, 20.0),
    ]
)

JOINT_NAMES: tuple[str, ...] = tuple(j.name for j in JOINTS)
NUM_JOINTS = len(JOINTS)
assert NUM_JOINTS == 24

#: Software limits sit this far inside the hardware limits (docs/robot.md).
SOFTWARE_LIMIT_MARGIN_RAD = 5.0 * DEG

LOWER_LIMITS_RAD = np.array([j.lower_rad for j in JOINTS])
UPPER_LIMITS_RAD = np.array([j.upper_rad for j in JOINTS])

#: Name of the floating-base body, which carries the IMU.
BASE_BODY = "upper_body"
#: Feet: body names of the heel part (with the force/torque sensor) and toe.
FOOT_BODIES = {"right": "right_foot", "left": "left_foot"}
TOE_BODIES = {"right": "right_toe", "left": "left_toe"}

# --- Geometry (estimates, docs/robot.md) ------------------------------------------

HIP_SPACING_M = 0.18  # lateral distance between the hip joints
THIGH_LENGTH_M = 0.44
SHANK_LENGTH_M = 0.44
ANKLE_HEIGHT_M = 0.10  # ankle axes above the sole
FOOT_HEEL_LENGTH_M = 0.19  # heel part of the foot (with sensor)
TOE_LENGTH_M = 0.07
FOOT_LENGTH_M = FOOT_HEEL_LENGTH_M + TOE_LENGTH_M  # 0.26
FOOT_WIDTH_M = 0.14
#: Ankle axis position along the foot, measured from the heel.
ANKLE_FROM_HEEL_M = 0.09

#: Foot outline in the foot frame (origin below the ankle, on the sole; x
#: forward), counter-clockwise, heel and toe included.
FOOT_OUTLINE_M = np.array(
    [
        [-ANKLE_FROM_HEEL_M, -FOOT_WIDTH_M / 2],
        [FOOT_LENGTH_M - ANKLE_FROM_HEEL_M, -FOOT_WIDTH_M / 2],
        [FOOT_LENGTH_M - ANKLE_FROM_HEEL_M, FOOT_WIDTH_M / 2],
        [-ANKLE_FROM_HEEL_M, FOOT_WIDTH_M / 2],
    ]
)

SEGMENT_MASSES_KG = {
    "upper_body": 20.0,
    "pelvis": 5.0,
    "hip_links": 3.0,  # hip rotation + adduction links, per leg
    "thigh": 6.0,
    "shank": 3.0,
    "foot": 1.6,
    "toe": 0.4,
    "upper_arm": 1.75,
    "forearm": 1.0,
    "head": 1.5,
}

# --- Walking (estimates) ----------------------------------------------------

STEP_TIME_S = 0.8
COM_HEIGHT_M = 0.9

#: Kinematically reachable area of the next foothold (paper Fig. 8): rows of
#: ``A x <= b`` in the stance-foot frame with x forward and y toward the swing
#: side (so for a left stance foot y is mirrored). Seven inequalities.
REACHABLE_A = np.array(
    [
        [1.0, 0.0],  # x <= 0.40
        [-1.0, 0.0],  # x >= -0.20
        [0.0, -1.0],  # y >= 0.16
        [0.0, 1.0],  # y <= 0.40
        [1.0, 1.0],  # x + y <= 0.65
        [-1.0, 1.0],  # y - x <= 0.45
        [1.0, -1.0],  # x - y <= 0.20
    ]
)
REACHABLE_B = np.array([0.40, 0.20, -0.16, 0.40, 0.65, 0.45, 0.20])
#: Change of foot yaw per step (docs/robot.md estimate).
MAX_STEP_YAW_RAD = 20.0 * DEG

#: Sole contact (docs/robot.md estimate per foot; the simulated value is identified
#: by ``experiments/identify_sole.py`` and stored in ``SOLE_CONTACT``).
SOLE_STIFFNESS_N_PER_M_ESTIMATE = 5e5
SOLE_DAMPING_NS_PER_M_ESTIMATE = 3e3
