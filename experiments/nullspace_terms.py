"""Effect of the IK's nullspace terms over a walk, replayed in the IK alone (paper 3.2).

The ideal motion of a walk (straight by default; ``--turn`` / ``--side`` as in
experiments/walk.py) is fed, as in local control, through the swing foot's reactive
self-collision avoidance (:mod:`lola.control.collision_avoidance`) to
:class:`lola.control.inverse_kinematics.VelocityIK` at 1 kHz, once with all terms on and
once with each of the joint-limit, self-collision (``w_collision = 0``: the nullspace
term and the swing-foot offset) and angular-momentum terms off (the others on).
``--collision-parts`` adds a run with only the nullspace part of the self-collision
avoidance (swing-foot offset off). Reported per run:

- smallest joint-limit margin [rad]: distance of a joint to its software limit, over the
  walk, for the leg and pelvis joints (the ones the walk moves) and for all joints, and
  the share of cycles with a walk joint clamped at a limit;
- smallest leg-to-leg SSV distance [m]: over all left-right leg pairs (all are in the
  swing foot's collision cost), and over the pairs with a thigh or shank (the ones the
  nullspace term acts on);
- vertical angular momentum about the CoM of the IK's output velocity [kg m^2/s]
  (max |L_z| and RMS): what would yaw the upper body of the real robot;
- task error (max, m/rad), the largest collision-avoidance offset of the swing foot, the
  largest sole position error at touch-down (the landing foothold), and the IK step time
  (median, 99th percentile, ms).

    python experiments/nullspace_terms.py --report nullspace_terms.json
    python experiments/nullspace_terms.py --turn 90 --steps 10
    python experiments/nullspace_terms.py --test          # 4 steps, fast
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import math
import sys
import time
from pathlib import Path

import numpy as np

from lola.control import nullspace as ns
from lola.control.collision_avoidance import (
    CollisionAvoidanceConfig,
    SelfCollisionAvoidance,
    swing_phase,
)
from lola.control.inverse_kinematics import (
    VelocityIK,
    VelocityIKConfig,
    build_ik_plant,
    settle,
)
from lola.scenario import load_scenario
from lola.planning.step_source import walking_parameters
from lola.experiment import positive_seconds
from lola.planning.ideal_motion import plan_ideal_motion
from lola.planning.types import FootState, TaskSpaceSample
from lola.robot.model import standing_configuration
from lola.robot.parameters import JOINT_NAMES

REPO = Path(__file__).resolve().parent.parent

#: Joints moved by walking: pelvis and legs (not the posture-held toes).
WALK_JOINTS = np.array([i for i, n in enumerate(JOINT_NAMES)
                        if n.startswith("pelvis") or "hip" in n or "knee" in n or "ankle" in n])


def static(sample: TaskSpaceSample) -> TaskSpaceSample:
    """The sample with all velocities zero (for settling on the first pose)."""
    z = np.zeros(3)
    feet = {s: FootState(f.p_WS, f.R_WS, z, z, f.in_contact) for s, f in sample.feet.items()}
    return TaskSpaceSample(sample.t_s, sample.p_WCoM, z, sample.R_WB, z, feet,
                           sample.p_WCoP_ref, sample.support, sample.step_index, sample.phase)


def run(plant, q0, motion, config: VelocityIKConfig, dt_s: float,
        avoidance: CollisionAvoidanceConfig | None = None) -> dict:
    """Replay ``motion`` from q0 in a VelocityIK with ``config``, the swing foot's reactive
    self-collision avoidance in front of it as in local control; the metrics."""
    ik = VelocityIK(plant, q0, config)
    rca = SelfCollisionAvoidance(avoidance or CollisionAvoidanceConfig(), ik)
    rca_state = rca.initial_state()
    max_offset = np.zeros(6)
    ends = np.asarray(motion.step_end_times_s)
    touchdown_error = 0.0
    mask = ik.leg_ssv_pair_in_cost
    n = int(math.floor((motion.t_end_s - motion.t0_s) / dt_s)) + 1
    margin_walk = margin_all = d_all = d_cost = math.inf
    lz = np.empty(n)
    err_pos = err_rot = 0.0
    times = np.empty(n)
    worst_joint = ""
    worst_time, worst_phase = math.nan, None
    sf = [JOINT_NAMES.index(n) for n in ("right_shoulder_flexion", "left_shoulder_flexion")]
    pr = JOINT_NAMES.index("pelvis_rotation")
    max_sf = max_pr = 0.0
    clamped = 0
    for k in range(n):
        t = motion.t0_s + k * dt_s
        target = motion.sample(t)
        t0 = time.perf_counter()
        rca_state, target_mod = rca.update(rca_state, target, swing_phase(motion, t), t, dt_s)
        qj, _ = ik.step(target_mod, dt_s)
        times[k] = time.perf_counter() - t0
        max_offset = np.maximum(max_offset, np.abs(rca.diagnostics.offset))
        if np.any(np.abs(ends - t) < 0.5 * dt_s):  # touch-down: the sole on its foothold
            pose = ik.task_pose()
            touchdown_error = max(touchdown_error, *(
                float(np.linalg.norm(pose[s][1] - target.feet[s].p_WS)) for s in ("right", "left")))
        dg = ik.diagnostics
        m = ns.joint_limit_margins_rad(qj)
        if m[WALK_JOINTS].min() < margin_walk:
            margin_walk = float(m[WALK_JOINTS].min())
            worst_joint = JOINT_NAMES[int(WALK_JOINTS[np.argmin(m[WALK_JOINTS])])]
            worst_time = t
            worst_phase = (target.support, target.step_index, round(target.phase, 3))
        margin_all = min(margin_all, float(m.min()))
        clamped += bool(m[WALK_JOINTS].min() <= 1e-12)
        max_sf = max(max_sf, float(np.abs(qj[sf]).max()))
        max_pr = max(max_pr, abs(float(qj[pr])))
        d = ik.leg_distances()[0]  # after the step, at the new q_d
        d_all = min(d_all, float(d.min()))
        d_cost = min(d_cost, float(d[mask].min()))
        lz[k] = dg.lz
        e = dg.task_error
        if k > 0:
            err_pos = max(err_pos, float(np.abs(e[[0, 1, 2, 9, 10, 11, 15, 16, 17]]).max()))
            err_rot = max(err_rot, float(np.abs(e[[3, 4, 5, 6, 7, 8, 12, 13, 14]]).max()))
    return {
        "min_limit_margin_walk_joints_rad": margin_walk,
        "min_limit_margin_walk_joint": worst_joint,
        "min_limit_margin_time_s": worst_time,
        "min_limit_margin_phase": worst_phase,
        "min_limit_margin_all_joints_rad": margin_all,
        "limit_clamped_share": clamped / n,
        "min_leg_distance_m": d_all,
        "min_thigh_shank_distance_m": d_cost,
        "max_abs_lz_kgm2_per_s": float(np.max(np.abs(lz))),
        "rms_lz_kgm2_per_s": float(np.sqrt(np.mean(lz ** 2))),
        "max_abs_shoulder_flexion_rad": max_sf,
        "max_abs_pelvis_rotation_rad": max_pr,
        "max_task_position_error_m": err_pos,
        "max_task_orientation_error_rad": err_rot,
        "max_abs_collision_offset": {"rotation_W_rad": max_offset[0:3].tolist(),
                                     "position_W_m": max_offset[3:6].tolist()},
        "max_sole_error_at_touchdown_m": touchdown_error,
        "step_time_median_ms": float(np.median(times) * 1e3),
        "step_time_p99_ms": float(np.percentile(times, 99) * 1e3),
        "cycles": n,
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=20, help="number of steps")
    parser.add_argument("--step-length", type=float, default=0.30, help="step length (m)")
    parser.add_argument("--turn", type=float, metavar="DEG", help="turn by DEG degrees")
    parser.add_argument("--side", type=int, metavar="N", help="N side steps")
    parser.add_argument("--swing-pitch", type=float, metavar="DEG",
                        help="swing foot toe-down pitch at the apex (default: walk.yaml's)")
    parser.add_argument("--dt", type=positive_seconds, default=1e-3, help="IK cycle (s)")
    parser.add_argument("--collision-parts", action="store_true",
                        help="also run the self-collision avoidance's nullspace part alone")
    parser.add_argument("--report", type=Path, help="write the JSON summary here")
    parser.add_argument("--test", action="store_true", help="short run (4 steps)")
    args = parser.parse_args(argv)
    if args.steps < 2 or (args.side is not None and args.side < 2):
        parser.error("--steps and --side need at least 2 steps")
    for name in ("step_length", "turn", "swing_pitch"):
        value = getattr(args, name)
        if value is not None and not math.isfinite(value):
            parser.error(f"--{name.replace('_', '-')} must be finite, got {value}")
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    n_steps = 4 if args.test else args.steps

    # the walking parameters of the walk scenario (step time, heights, swing pitch)
    walk = load_scenario(REPO / "diagrams" / "walk.yaml").walk
    command = dataclasses.replace(
        walk, pattern="straight", steps=n_steps, step_length_m=args.step_length,
        swing_pitch_deg=walk.swing_pitch_deg if args.swing_pitch is None else args.swing_pitch)
    if args.turn is not None:
        command.pattern, command.turn_deg = "turn", args.turn
    if args.side is not None:
        command.pattern, command.steps = "side", args.side
    motion = plan_ideal_motion(walking_parameters(command))
    plant = build_ik_plant()
    base = VelocityIKConfig(compute_diagnostics=True)
    # Start on the walk's first pose, settled with all terms on.
    ik0 = VelocityIK(plant, standing_configuration(plant, knee_bend_rad=0.5), base)
    err = settle(ik0, static(motion.sample(motion.t0_s)), 1500, 0.005)
    q0 = ik0.q_desired
    off = {"limits": "w_limits", "collision": "w_collision", "momentum": "w_momentum"}
    runs = {"all_on": run(plant, q0, motion, base, args.dt)}
    for name, field in off.items():
        cfg = VelocityIKConfig(compute_diagnostics=True, **{field: 0.0})
        runs[f"{name}_off"] = run(plant, q0, motion, cfg, args.dt)
    if args.collision_parts:
        runs["collision_nullspace_only"] = run(plant, q0, motion, base, args.dt,
                                               CollisionAvoidanceConfig(enabled=False))
    on = runs["all_on"]
    pairs = {
        "limits": {"metric": "min_limit_margin_walk_joints_rad",
                   "on": on["min_limit_margin_walk_joints_rad"],
                   "off": runs["limits_off"]["min_limit_margin_walk_joints_rad"],
                   "clamped_share_on": on["limit_clamped_share"],
                   "clamped_share_off": runs["limits_off"]["limit_clamped_share"]},
        "collision": {"metric": "min_leg_distance_m",
                      "on": on["min_leg_distance_m"],
                      "off": runs["collision_off"]["min_leg_distance_m"],
                      "thigh_shank_on": on["min_thigh_shank_distance_m"],
                      "thigh_shank_off": runs["collision_off"]["min_thigh_shank_distance_m"]},
        "momentum": {"metric": "max_abs_lz_kgm2_per_s",
                     "on": on["max_abs_lz_kgm2_per_s"],
                     "off": runs["momentum_off"]["max_abs_lz_kgm2_per_s"],
                     "rms_on": on["rms_lz_kgm2_per_s"],
                     "rms_off": runs["momentum_off"]["rms_lz_kgm2_per_s"]},
    }
    # The IK clamps at the software limits, so both margins can be 0: then the share of
    # cycles spent clamped decides.
    lim = pairs["limits"]
    lim["better_with_term"] = lim["on"] > lim["off"] or (
        lim["on"] == lim["off"] and lim["clamped_share_on"] < lim["clamped_share_off"])
    pairs["collision"]["better_with_term"] = pairs["collision"]["on"] > pairs["collision"]["off"]
    pairs["momentum"]["better_with_term"] = pairs["momentum"]["on"] < pairs["momentum"]["off"]
    report = {
        "walk": {"pattern": command.pattern, "steps": command.steps,
                 "step_length_m": args.step_length, "turn_deg": args.turn, "dt_s": args.dt,
                 "duration_s": motion.t_end_s - motion.t0_s, "initial_settle_error": err},
        "pairs": pairs,
        "runs": runs,
    }
    text = json.dumps(report, indent=2)
    print(text)
    if args.report:
        args.report.write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
