"""Generate ``models/lola.sdf`` from ``lola.robot.parameters`` and ``lola.robot.ssv_model``.

Run ``python -m lola.robot.make_model`` after changing either module; the SDF
is committed. ``python -m lola.robot.make_model --check`` exits non-zero if the
committed file differs from what the generator would write.

Layout (zero configuration = standing straight, arms hanging, soles flat on
z = 0; model frame on the floor midway between the sole frames, x forward, y
left, z up): every body frame is parallel to the model frame and sits on the
axis (or axis intersection) of the joint that carries it, so each joint's
frame is its child's frame and its axis is ``JointSpec.axis``.

Actuators: every joint has an effort limit (``JointSpec.effort_limit_Nm``), a
PD controller (``drake:controller_gains``, used by Drake's SAP-family discrete
solvers as implicit joint-level position control) and a motor reflected
inertia (``drake:rotor_inertia`` * ``drake:gear_ratio``^2). Derivative gains
are chosen for critical damping of the joint with its reflected inertia plus
the inertia it moves (``PD_DAMPING_RATIO``, ``STANCE_LOADED_JOINTS``).
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from lola.robot import parameters as P
from lola.robot import ssv_model as S

MODEL_NAME = "lola"

# --- Heights of the joint axes above the sole at q = 0 [m] -------------------
Z_ANKLE_M = P.ANKLE_HEIGHT_M
Z_KNEE_M = Z_ANKLE_M + P.SHANK_LENGTH_M
Z_HIP_M = Z_KNEE_M + P.THIGH_LENGTH_M
Z_PELVIS_M = Z_HIP_M + S.HIP_BELOW_PELVIS_M
Z_UPPER_BODY_TOP_M = Z_PELVIS_M + S.UPPER_BODY_BOX_BOTTOM_M + S.UPPER_BODY_SIZE_M[2]
Z_SHOULDER_M = Z_UPPER_BODY_TOP_M - S.SHOULDER_BELOW_TOP_M
Z_ELBOW_M = Z_SHOULDER_M - S.UPPER_ARM_LENGTH_M
Z_HEAD_PAN_M = Z_UPPER_BODY_TOP_M
Z_HEAD_TILT_M = Z_HEAD_PAN_M + S.HEAD_TILT_ABOVE_PAN_M
#: Toe joint axis: at the front of the heel part, in the middle of the sole layer.
X_TOE_M = P.FOOT_HEEL_LENGTH_M - P.ANKLE_FROM_HEEL_M

#: Masses of the small links that SEGMENT_MASSES_KG does not list, and the
#: segment each one's mass is taken from [kg].
SMALL_LINK_MASSES_KG = {
    "pelvis_rotation_link": (0.2, "pelvis"),
    "ankle_link": (0.2, "shank"),
    "shoulder_link": (0.2, "upper_arm"),
    "head_pan_link": (0.1, "head"),
}

#: Joint controller data per joint type: (kp [N m/rad], rotor inertia [kg m^2],
#: gear ratio). Reflected inertia = rotor * ratio^2. Estimates for LOLA's
#: harmonic-drive and roller-screw joints. The stiffnesses make the joints track as
#: LOLA's do (under 2 mrad, docs/robot.md): over the 0.30 m walk every joint stays within
#: 1.7 mrad of its command (hip adduction 1.7, the loaded stance knee 1.5; the walk
#: report's ``joint_tracking``). With a third of these stiffnesses the stance knees lag
#: by up to 6 mrad.
ACTUATOR_DATA = {
    "pelvis_rotation": (24000.0, 3.0e-5, 100.0),
    "pelvis_adduction": (45000.0, 4.0e-5, 100.0),
    "hip_rotation": (24000.0, 3.0e-5, 100.0),
    "hip_adduction": (45000.0, 4.0e-5, 100.0),
    "hip_flexion": (60000.0, 4.0e-5, 100.0),
    "knee_flexion": (80000.0, 4.0e-5, 100.0),
    "ankle_adduction": (45000.0, 3.0e-5, 100.0),
    "ankle_flexion": (60000.0, 4.0e-5, 100.0),
    "toe_flexion": (45000.0, 2.0e-6, 100.0),
    "shoulder_flexion": (4500.0, 1.0e-5, 100.0),
    "shoulder_adduction": (4500.0, 1.0e-5, 100.0),
    "elbow_flexion": (2400.0, 5.0e-6, 100.0),
    "head_pan": (900.0, 2.0e-6, 100.0),
    "head_tilt": (900.0, 2.0e-6, 100.0),
}
#: Damping ratio of the joint PD loops. The inertia each loop is damped for is
#: the reflected inertia plus the rigid distal subtree's inertia about the
#: axis; for the pelvis and leg joints, which carry the rest of the robot when
#: a foot is on the ground, the larger of the distal and proximal inertias.
#: The robot's sway on its compliant soles (about 1.3 Hz) is damped mainly by
#: the soles, little by the joints: a pitch-rate kick decayed by about 2x in
#: 3 s with these gains, 1.2x with distal-only damping. The toe is damped for
#: its own (distal) inertia so that it can follow fast toe-off motions.
PD_DAMPING_RATIO = 1.0
STANCE_LOADED_JOINTS = frozenset({
    "pelvis_rotation", "pelvis_adduction", "hip_rotation", "hip_adduction", "hip_flexion",
    "knee_flexion", "ankle_adduction", "ankle_flexion",
})

# --- Sole contact (compliant point contacts) ---------------------------------
#: Design vertical sole stiffness per foot (heel part + toe) [N/m] and damping
#: [N s/m]; see SOLE_DESIGN_NOTE. Each foot part's sole (a 0.02 m rubber layer,
#: the box below it) gets its share of them by area, spread over
#: SOLE_CONTACT_POINTS.
SOLE_STIFFNESS_DESIGN_N_PER_M = 5.0e6
SOLE_DAMPING_DESIGN_NS_PER_M = 1.0e4
SOLE_DESIGN_NOTE = """
The published estimate (docs/robot.md: 5e5 N/m, 3e3 N s/m per foot) makes the sole so soft in
rotation that the robot, holding its joints, tips over its foot edges long
before the CoM reaches them: leaning slowly backwards on both feet it tipped
with the CoM 3.6 cm inside the heel edge (a Winkler-foundation estimate gives a
margin growing like (F / k)^(1/3), so worse on one foot and across the narrow
foot). With 5e6 N/m the margin is about 0.9 cm (2e6: 1.8 cm), the static
sinkage 0.06 mm (double support), and the vertical bounce frequency
sqrt(2 k / m) about 410 rad/s (fine for SAP at 1 ms and for an RK4 prediction
model at 4 ms, |lambda dt| about 1.6). Rubber 5 mm thick (E about 3 MPa) over
the sole area would be stiffer still. d = 1e4 N s/m gives a vertical damping
ratio of about 0.4, as the estimate's pair did (SAP: tau = d / k = 2 ms).
"""
SOLE_AREA_M2 = P.FOOT_LENGTH_M * P.FOOT_WIDTH_M


#: Contact points of one sole box: (x, y) in units of the box's length and
#: width from its centre, and the point's share of the box's stiffness and
#: damping. The centre carries 2/3 and each corner 1/12: with the whole sole on
#: the ground this is exactly a uniform rubber layer (the same force, and the
#: same tilt stiffnesses k L^2 / 12 and k W^2 / 12 about the box's axes), and
#: the corners span the whole sole, so the foot can roll onto every edge.
#: Drake makes one SAP constraint of each; a compliant hydroelastic box makes 26 contact
#: polygons, and its plant step takes about twice as long (docs/performance.md).
SOLE_CONTACT_POINTS = ((0.0, 0.0, 2.0 / 3.0),) + tuple(
    (sx, sy, 1.0 / 12.0) for sx in (-0.5, 0.5) for sy in (-0.5, 0.5))
#: Radius [m] of the spheres that carry the contact points (their lowest points
#: on the sole's surface: the centre and the corners of its outline).
SOLE_POINT_RADIUS_M = 0.002


def sole_material(stiffness_N_per_m: float, damping_Ns_per_m: float) -> tuple[float, float]:
    """(relaxation time [s], Hunt-Crossley [s/m]) of the sole's contact points.

    Relaxation time: SAP's linear (Kelvin-Voigt) dissipation, d = tau k.
    Hunt-Crossley (TAMSI, lagged, similar): d = F d_hc, matched at the static
    load of half the robot's weight on one foot.
    """
    weight = sum(P.SEGMENT_MASSES_KG.values()) + sum(
        P.SEGMENT_MASSES_KG[k] for k in ("hip_links", "thigh", "shank", "foot", "toe",
                                         "upper_arm", "forearm"))
    return (damping_Ns_per_m / stiffness_N_per_m,
            damping_Ns_per_m / (0.5 * weight * 9.81))


SOLE_RELAXATION_TIME_S, SOLE_HUNT_CROSSLEY_S_PER_M = sole_material(
    SOLE_STIFFNESS_DESIGN_N_PER_M, SOLE_DAMPING_DESIGN_NS_PER_M)
SOLE_FRICTION = 0.9
#: SSV (self-)collision geometry: point contact.
SSV_POINT_STIFFNESS_N_PER_M = 2.0e5
SSV_RELAXATION_TIME_S = 0.01
SSV_HUNT_CROSSLEY_S_PER_M = 1.0
SSV_FRICTION = 0.5

#: Frames: IMU above the upper-body origin [m].
IMU_HEIGHT_M = 0.15

COLORS = {
    "body": "0.30 0.32 0.36 1",
    "trunk": "0.85 0.86 0.88 1",
    "link": "0.20 0.45 0.80 1",
    "joint": "0.15 0.15 0.18 1",
    "sole": "0.10 0.10 0.10 1",
    "head": "0.90 0.90 0.92 1",
    "camera": "0.05 0.05 0.05 1",
}


@dataclass
class Inertial:
    mass_kg: float
    com_m: tuple[float, float, float]  # in the body frame
    inertia_kgm2: np.ndarray  # about the CoM, body axes


@dataclass
class Link:
    name: str
    pose_m: tuple[float, float, float]  # body origin in the model frame (no rotation)
    inertial: Inertial
    visuals: list[str] = field(default_factory=list)
    collisions: list[str] = field(default_factory=list)


def box_inertia(m: float, size: tuple[float, float, float]) -> np.ndarray:
    """Inertia [kg m^2] of a solid box of mass m and size (x, y, z) about its centre."""
    a, b, c = size
    return m / 12.0 * np.diag([b * b + c * c, a * a + c * c, a * a + b * b])


def cylinder_inertia(m: float, radius: float, length: float) -> np.ndarray:
    """Inertia of a solid cylinder along z about its centre."""
    ixx = m * (3 * radius**2 + length**2) / 12.0
    return np.diag([ixx, ixx, 0.5 * m * radius**2])


def sphere_inertia(m: float, radius: float) -> np.ndarray:
    """Inertia of a solid sphere about its centre."""
    return np.eye(3) * 0.4 * m * radius**2


def _f(x: float) -> str:
    s = f"{x:.10g}"
    return "0" if s == "-0" else s


def _vec(v) -> str:
    return " ".join(_f(float(x)) for x in v)


def _pose(xyz, rpy=(0.0, 0.0, 0.0)) -> str:
    return f"<pose>{_vec(xyz)} {_vec(rpy)}</pose>"


def _material(color: str) -> str:
    return f"<material><diffuse>{color}</diffuse><ambient>{color}</ambient></material>"


def _visual(name: str, geometry: str, xyz, color: str, rpy=(0.0, 0.0, 0.0)) -> str:
    return (f'<visual name="{name}">{_pose(xyz, rpy)}<geometry>{geometry}</geometry>'
            f"{_material(color)}</visual>")


def _box(size) -> str:
    return f"<box><size>{_vec(size)}</size></box>"


def _cyl(r: float, length: float) -> str:
    return f"<cylinder><radius>{_f(r)}</radius><length>{_f(length)}</length></cylinder>"


def _sphere(r: float) -> str:
    return f"<sphere><radius>{_f(r)}</radius></sphere>"


def _capsule(r: float, length: float) -> str:
    return f"<capsule><radius>{_f(r)}</radius><length>{_f(length)}</length></capsule>"


def _rpy_z_to(direction: np.ndarray) -> tuple[float, float, float]:
    """Roll-pitch-yaw of a frame whose z axis points along ``direction``."""
    d = direction / np.linalg.norm(direction)
    pitch = math.atan2(math.hypot(d[0], d[1]), d[2])
    yaw = math.atan2(d[1], d[0]) if math.hypot(d[0], d[1]) > 1e-12 else 0.0
    return (0.0, pitch, yaw)


def _ssv_collisions(body: str) -> list[str]:
    props = (
        "<drake:proximity_properties>"
        f"<drake:point_contact_stiffness>{_f(SSV_POINT_STIFFNESS_N_PER_M)}"
        "</drake:point_contact_stiffness>"
        f"<drake:hunt_crossley_dissipation>{_f(SSV_HUNT_CROSSLEY_S_PER_M)}"
        "</drake:hunt_crossley_dissipation>"
        f"<drake:relaxation_time>{_f(SSV_RELAXATION_TIME_S)}</drake:relaxation_time>"
        f"<drake:mu_dynamic>{_f(SSV_FRICTION)}</drake:mu_dynamic>"
        f"<drake:mu_static>{_f(SSV_FRICTION)}</drake:mu_static>"
        "</drake:proximity_properties>"
    )
    out = []
    for i, ssv in enumerate(S.ssvs_of_body(body)):
        if ssv.kind == "point":
            geom, xyz, rpy = _sphere(ssv.radius_m), ssv.points_m[0], (0.0, 0.0, 0.0)
        else:
            a, b = ssv.points_m
            geom = _capsule(ssv.radius_m, float(np.linalg.norm(b - a)))
            xyz, rpy = 0.5 * (a + b), _rpy_z_to(b - a)
        out.append(f'<collision name="ssv_{i}">{_pose(xyz, rpy)}<geometry>{geom}</geometry>'
                   f"{props}</collision>")
    return out


def _sole_collision(name: str, size, xyz) -> list[str]:
    """The contact points (SOLE_CONTACT_POINTS) of a sole box of ``size`` centred at ``xyz``.

    Each point is the lowest point of a sphere of SOLE_POINT_RADIUS_M, on the box's
    bottom face (the corners' spheres reach r beyond the outline), with its share of
    the box's stiffness (the box's share of the foot's, by area) and the sole's
    relaxation time (so also its share of the damping).
    """
    lx, ly, t = size
    r = SOLE_POINT_RADIUS_M
    k_box = SOLE_STIFFNESS_DESIGN_N_PER_M * lx * ly / SOLE_AREA_M2
    out = []
    for i, (ux, uy, share) in enumerate(SOLE_CONTACT_POINTS):
        p = (xyz[0] + ux * lx, xyz[1] + uy * ly, xyz[2] - t / 2 + r)
        out.append(
            f'<collision name="{name}_{i}">{_pose(p)}<geometry>{_sphere(r)}</geometry>'
            "<drake:proximity_properties>"
            f"<drake:point_contact_stiffness>{_f(share * k_box)}"
            "</drake:point_contact_stiffness>"
            f"<drake:relaxation_time>{_f(SOLE_RELAXATION_TIME_S)}</drake:relaxation_time>"
            f"<drake:hunt_crossley_dissipation>{_f(SOLE_HUNT_CROSSLEY_S_PER_M)}"
            "</drake:hunt_crossley_dissipation>"
            f"<drake:mu_dynamic>{_f(SOLE_FRICTION)}</drake:mu_dynamic>"
            f"<drake:mu_static>{_f(SOLE_FRICTION)}</drake:mu_static>"
            "</drake:proximity_properties></collision>")
    return out


def build_links() -> dict[str, Link]:
    """All bodies of the model with their zero-configuration poses and inertials."""
    m = dict(P.SEGMENT_MASSES_KG)
    small = {k: v[0] for k, v in SMALL_LINK_MASSES_KG.items()}
    for _, (mk, src) in SMALL_LINK_MASSES_KG.items():
        m[src] -= mk
    C = COLORS
    links: dict[str, Link] = {}

    def add(link: Link) -> None:
        links[link.name] = link

    # Upper body: origin on the pelvis joint.
    ub = S.UPPER_BODY_SIZE_M
    ub_c = (0.0, 0.0, S.UPPER_BODY_BOX_BOTTOM_M + ub[2] / 2)
    add(Link("upper_body", (0.0, 0.0, Z_PELVIS_M),
             Inertial(m["upper_body"], ub_c, box_inertia(m["upper_body"], ub)),
             [_visual("torso", _box(ub), ub_c, C["trunk"])], _ssv_collisions("upper_body")))
    add(Link("pelvis_rotation_link", (0.0, 0.0, Z_PELVIS_M),
             Inertial(small["pelvis_rotation_link"], (0, 0, 0),
                      sphere_inertia(small["pelvis_rotation_link"], 0.04)),
             [_visual("joint", _sphere(0.045), (0, 0, 0), C["joint"])]))
    pv = S.PELVIS_SIZE_M
    pv_c = (0.0, 0.0, S.PELVIS_BOX_CENTER_Z_M)
    add(Link("pelvis", (0.0, 0.0, Z_PELVIS_M),
             Inertial(m["pelvis"], pv_c, box_inertia(m["pelvis"], pv)),
             [_visual("pelvis", _box(pv), pv_c, C["body"])], _ssv_collisions("pelvis")))
    for side in ("right", "left"):
        y = (-1.0 if side == "right" else 1.0) * P.HIP_SPACING_M / 2
        mh = m["hip_links"] / 2
        add(Link(f"{side}_hip_rotation_link", (0.0, y, Z_HIP_M),
                 Inertial(mh, (0, 0, 0.03), cylinder_inertia(mh, 0.05, 0.08)),
                 [_visual("motor", _cyl(0.05, 0.08), (0, 0, 0.03), C["joint"])]))
        add(Link(f"{side}_hip_adduction_link", (0.0, y, Z_HIP_M),
                 Inertial(mh, (0, 0, 0), sphere_inertia(mh, 0.06)),
                 [_visual("hip", _sphere(0.065), (0, 0, 0), C["joint"])]))
        th_c = (0.0, 0.0, -0.17)
        add(Link(f"{side}_thigh", (0.0, y, Z_HIP_M),
                 Inertial(m["thigh"], th_c, cylinder_inertia(m["thigh"], 0.06, P.THIGH_LENGTH_M)),
                 [_visual("thigh", _cyl(0.06, P.THIGH_LENGTH_M - 0.06),
                          (0, 0, -P.THIGH_LENGTH_M / 2), C["link"])],
                 _ssv_collisions(f"{side}_thigh")))
        sh_c = (0.0, 0.0, -0.17)
        add(Link(f"{side}_shank", (0.0, y, Z_KNEE_M),
                 Inertial(m["shank"], sh_c, cylinder_inertia(m["shank"], 0.045, P.SHANK_LENGTH_M)),
                 [_visual("knee", _sphere(0.055), (0, 0, 0), C["joint"]),
                  _visual("shank", _cyl(0.045, P.SHANK_LENGTH_M - 0.06),
                          (0, 0, -P.SHANK_LENGTH_M / 2), C["link"])],
                 _ssv_collisions(f"{side}_shank")))
        add(Link(f"{side}_ankle_link", (0.0, y, Z_ANKLE_M),
                 Inertial(small["ankle_link"], (0, 0, 0),
                          sphere_inertia(small["ankle_link"], 0.03)),
                 [_visual("ankle", _sphere(0.04), (0, 0, 0), C["joint"])]))
        # Foot heel part: origin on the ankle axes; sole layer below.
        hl = P.FOOT_HEEL_LENGTH_M
        x_mid = hl / 2 - P.ANKLE_FROM_HEEL_M
        t = S.SOLE_THICKNESS_M
        upper_h = 0.05
        z_sole_c = -P.ANKLE_HEIGHT_M + t / 2
        z_upper_c = -P.ANKLE_HEIGHT_M + t + upper_h / 2
        foot_size = (hl, P.FOOT_WIDTH_M, t + upper_h)
        add(Link(f"{side}_foot", (0.0, y, Z_ANKLE_M),
                 Inertial(m["foot"], (x_mid, 0.0, -P.ANKLE_HEIGHT_M + foot_size[2] / 2),
                          box_inertia(m["foot"], foot_size)),
                 [_visual("sole", _box((hl, P.FOOT_WIDTH_M, t)), (x_mid, 0, z_sole_c), C["sole"]),
                  _visual("plate", _box((hl, P.FOOT_WIDTH_M, upper_h)), (x_mid, 0, z_upper_c),
                          C["body"])],
                 _sole_collision("sole_heel", (hl, P.FOOT_WIDTH_M, t), (x_mid, 0.0, z_sole_c))
                 + _ssv_collisions(f"{side}_foot")))
        # Toe: origin on the toe axis (front of the heel part, mid-sole).
        tl = P.TOE_LENGTH_M
        toe_size = (tl, P.FOOT_WIDTH_M, t)
        add(Link(f"{side}_toe", (X_TOE_M, y, S.TOE_JOINT_HEIGHT_M),
                 Inertial(m["toe"], (tl / 2, 0, 0), box_inertia(m["toe"], toe_size)),
                 [_visual("toe", _box(toe_size), (tl / 2, 0, 0), C["sole"]),
                  _visual("toe_top", _box((tl, P.FOOT_WIDTH_M, 0.02)), (tl / 2, 0, t), C["body"])],
                 _sole_collision("sole_toe", toe_size, (tl / 2, 0.0, 0.0))
                 + _ssv_collisions(f"{side}_toe")))
        # Arm.
        ya = (-1.0 if side == "right" else 1.0) * S.SHOULDER_Y_M
        add(Link(f"{side}_shoulder_link", (0.0, ya, Z_SHOULDER_M),
                 Inertial(small["shoulder_link"], (0, 0, 0),
                          sphere_inertia(small["shoulder_link"], 0.04)),
                 [_visual("shoulder", _sphere(0.055), (0, 0, 0), C["joint"])]))
        ua = S.UPPER_ARM_LENGTH_M
        add(Link(f"{side}_upper_arm", (0.0, ya, Z_SHOULDER_M),
                 Inertial(m["upper_arm"], (0, 0, -0.13),
                          cylinder_inertia(m["upper_arm"], 0.04, ua)),
                 [_visual("upper_arm", _cyl(0.04, ua - 0.05), (0, 0, -ua / 2), C["link"])],
                 _ssv_collisions(f"{side}_upper_arm")))
        fa = S.FOREARM_LENGTH_M
        add(Link(f"{side}_forearm", (0.0, ya, Z_ELBOW_M),
                 Inertial(m["forearm"], (0, 0, -0.14), cylinder_inertia(m["forearm"], 0.035, fa)),
                 [_visual("elbow", _sphere(0.045), (0, 0, 0), C["joint"]),
                  _visual("forearm", _cyl(0.035, fa - 0.05), (0, 0, -fa / 2), C["link"]),
                  _visual("hand", _sphere(0.04), (0, 0, -fa + 0.04), C["joint"])],
                 _ssv_collisions(f"{side}_forearm")))
    add(Link("head_pan_link", (0.0, 0.0, Z_HEAD_PAN_M),
             Inertial(small["head_pan_link"], (0, 0, 0),
                      sphere_inertia(small["head_pan_link"], 0.03)),
             [_visual("neck", _cyl(0.035, 0.04), (0, 0, 0.02), C["joint"])]))
    hd = S.HEAD_SIZE_M
    hd_c = (0.0, 0.0, -S.HEAD_BOX_BOTTOM_BELOW_TILT_M + hd[2] / 2)
    add(Link("head", (0.0, 0.0, Z_HEAD_TILT_M),
             Inertial(m["head"], hd_c, box_inertia(m["head"], hd)),
             [_visual("head", _box(hd), hd_c, C["head"]),
              _visual("camera", _box((0.03, 0.18, 0.04)), (hd[0] / 2 + 0.015, 0, hd_c[2]),
                      C["camera"])],
             _ssv_collisions("head")))
    return links


def _children(links: dict[str, Link]) -> dict[str, list[str]]:
    kids: dict[str, list[str]] = {name: [] for name in links}
    for j in P.JOINTS:
        kids[j.parent].append(j.child)
    return kids


def subtree_inertia_about_axis(
    links: dict[str, Link], joint: P.JointSpec, distal: bool = True
) -> float:
    """Inertia [kg m^2] about ``joint``'s axis at q = 0 of the bodies on one side of it.

    ``distal``: the rigid subtree the joint carries; otherwise all the other
    bodies (the proximal side, e.g. the whole robot above a stance ankle).
    """
    kids = _children(links)
    origin = np.array(links[joint.child].pose_m)
    axis = np.array(joint.axis) / np.linalg.norm(joint.axis)
    subtree = set()
    stack = [joint.child]
    while stack:
        name = stack.pop()
        subtree.add(name)
        stack.extend(kids[name])
    total = 0.0
    for name, link in links.items():
        if (name in subtree) != distal:
            continue
        r = np.array(link.pose_m) + np.array(link.inertial.com_m) - origin
        r_perp = r - axis * (r @ axis)
        total += axis @ link.inertial.inertia_kgm2 @ axis
        total += link.inertial.mass_kg * (r_perp @ r_perp)
    return float(total)


def joint_base_name(name: str) -> str:
    """Joint type without the side prefix (``right_knee_flexion`` -> ``knee_flexion``)."""
    for prefix in ("right_", "left_"):
        if name.startswith(prefix):
            return name[len(prefix):]
    return name


def actuator_gains(links: dict[str, Link]) -> dict[str, tuple[float, float, float, float]]:
    """Per joint: (kp [N m/rad], kd [N m s/rad], rotor inertia [kg m^2], gear ratio)."""
    out = {}
    for j in P.JOINTS:
        kp, rotor, ratio = ACTUATOR_DATA[joint_base_name(j.name)]
        side_inertia = subtree_inertia_about_axis(links, j)
        if joint_base_name(j.name) in STANCE_LOADED_JOINTS:
            side_inertia = max(side_inertia, subtree_inertia_about_axis(links, j, distal=False))
        inertia = rotor * ratio**2 + side_inertia
        kd = 2.0 * PD_DAMPING_RATIO * math.sqrt(kp * inertia)
        out[j.name] = (kp, kd, rotor, ratio)
    return out


def _inertial_xml(inr: Inertial) -> str:
    i = inr.inertia_kgm2
    return (f"<inertial>{_pose(inr.com_m)}<mass>{_f(inr.mass_kg)}</mass><inertia>"
            f"<ixx>{_f(i[0, 0])}</ixx><ixy>{_f(i[0, 1])}</ixy><ixz>{_f(i[0, 2])}</ixz>"
            f"<iyy>{_f(i[1, 1])}</iyy><iyz>{_f(i[1, 2])}</iyz><izz>{_f(i[2, 2])}</izz>"
            "</inertia></inertial>")


#: Collision filter groups: bodies whose SSVs overlap at or near a joint.
def collision_filter_groups() -> dict[str, list[str]]:
    """Groups of bodies whose mutual collisions are ignored (adjacent segments)."""
    groups = {
        "trunk": ["upper_body", "pelvis_rotation_link", "pelvis", "head_pan_link", "head"],
    }
    for side in ("right", "left"):
        groups[f"{side}_hip"] = ["pelvis", f"{side}_hip_rotation_link",
                                 f"{side}_hip_adduction_link", f"{side}_thigh"]
        groups[f"{side}_knee"] = [f"{side}_thigh", f"{side}_shank"]
        groups[f"{side}_ankle"] = [f"{side}_shank", f"{side}_ankle_link", f"{side}_foot",
                                   f"{side}_toe"]
        groups[f"{side}_shoulder"] = ["upper_body", f"{side}_shoulder_link", f"{side}_upper_arm"]
        groups[f"{side}_elbow"] = [f"{side}_upper_arm", f"{side}_forearm"]
    return groups


HEADER = """<?xml version="1.0"?>
<!--
  LOLA humanoid, generated by `python -m lola.robot.make_model` from
  lola/robot/parameters.py (joints, limits, sizes, masses) and
  lola/robot/ssv_model.py (collision SSVs). Do not edit by hand.

  Floating base: upper_body (free). Zero configuration: standing straight,
  arms hanging, soles flat on z = 0 of the model frame (which lies on the
  floor midway between the sole frames). Every body frame is parallel to the
  model frame at q = 0 and sits on the axis of the joint that carries it.

  Frames:
    {side}_sole       on {side}_foot, on the undeformed sole surface directly
                      below the ankle axes (x forward, y left, z up).
    {side}_ft_sensor  on {side}_foot, at the ankle axes (6-axis F/T sensor).
    imu               on upper_body, 0.15 m above its origin (pelvis joint).

  Contact (use contact_model "point" and a SAP-family discrete solver): the
  rubber sole (0.02 m) under each foot's heel part and toe is five compliant
  contact points (centre 2/3 of the part's stiffness, corners 1/12 each: a
  uniform layer's force and tilt stiffness), designed for {k_sole:g} N/m and
  {d_sole:g} N s/m per foot (identified values: lola/robot/sole_contact.json;
  reasons: make_model.SOLE_DESIGN_NOTE); the floor must be rigid with zero
  relaxation time (lola.robot.model.add_ground). Everything else is the
  swept-sphere model (spheres, capsules) with point contact; adjacent segments
  are filtered. Actuators: PD (drake:controller_gains), effort limits,
  reflected inertia (drake:rotor_inertia, drake:gear_ratio).
-->
"""


def make_sdf() -> str:
    """The SDF text of the LOLA model."""
    links = build_links()
    gains = actuator_gains(links)
    header = HEADER.replace("{k_sole:g}", f"{SOLE_STIFFNESS_DESIGN_N_PER_M:g}").replace(
        "{d_sole:g}", f"{SOLE_DAMPING_DESIGN_NS_PER_M:g}")
    lines = [header, '<sdf version="1.9" xmlns:drake="http://drake.mit.edu">',
             f'<model name="{MODEL_NAME}">']
    for link in links.values():
        lines.append(f'  <link name="{link.name}">')
        lines.append(f"    {_pose(link.pose_m)}")
        lines.append(f"    {_inertial_xml(link.inertial)}")
        for v in link.visuals:
            lines.append(f"    {v}")
        for c in link.collisions:
            lines.append(f"    {c}")
        lines.append("  </link>")
    for j in P.JOINTS:
        kp, kd, rotor, ratio = gains[j.name]
        lines.append(
            f'  <joint name="{j.name}" type="revolute"><parent>{j.parent}</parent>'
            f"<child>{j.child}</child>\n"
            f"    <axis><xyz>{_vec(j.axis)}</xyz><limit><lower>{_f(j.lower_rad)}</lower>"
            f"<upper>{_f(j.upper_rad)}</upper><effort>{_f(j.effort_limit_Nm)}</effort></limit>"
            "</axis>\n"
            f'    <drake:controller_gains p="{_f(kp)}" d="{_f(kd)}"/>'
            f"<drake:rotor_inertia>{_f(rotor)}</drake:rotor_inertia>"
            f"<drake:gear_ratio>{_f(ratio)}</drake:gear_ratio>\n  </joint>"
        )
    for side in ("right", "left"):
        lines.append(f'  <frame name="{side}_sole" attached_to="{side}_foot">'
                     f"{_pose((0.0, 0.0, -P.ANKLE_HEIGHT_M))}</frame>")
        lines.append(f'  <frame name="{side}_ft_sensor" attached_to="{side}_foot">'
                     f"{_pose((0.0, 0.0, 0.0))}</frame>")
    lines.append(f'  <frame name="imu" attached_to="upper_body">'
                 f"{_pose((0.0, 0.0, IMU_HEIGHT_M))}</frame>")
    for name, members in collision_filter_groups().items():
        body = "".join(f"<drake:member>{b}</drake:member>" for b in members)
        lines.append(f'  <drake:collision_filter_group name="{name}">{body}'
                     f"<drake:ignored_collision_filter_group>{name}"
                     "</drake:ignored_collision_filter_group></drake:collision_filter_group>")
    lines.append("</model>")
    lines.append("</sdf>")
    return "\n".join(lines) + "\n"


def sdf_path() -> Path:
    """Path of the committed model file ``models/lola.sdf``."""
    return Path(__file__).resolve().parents[2] / "models" / "lola.sdf"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true",
                        help="exit 1 if models/lola.sdf is not what the generator writes")
    parser.add_argument("--output", type=Path, default=sdf_path())
    args = parser.parse_args(argv)
    text = make_sdf()
    if args.check:
        same = args.output.exists() and args.output.read_text() == text
        print(f"{args.output}: {'up to date' if same else 'OUT OF DATE'}")
        return 0 if same else 1
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text(text)
    print(f"wrote {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
