"""Simple step sources that build walking parameters p_wp (until the step planner exists).

Every generator starts from the feet at their standing positions (right sole at
y = -HIP_SPACING_M / 2, left at +HIP_SPACING_M / 2, x = 0, yaw 0) unless given, places
alternating feet (the right one first unless told otherwise) and validates every step
with :func:`validate_steps`:

- the foothold lies in the kinematically reachable area of the stance foot
  (``REACHABLE_A @ [x, y] <= REACHABLE_B`` in the stance sole frame, x forward, y toward
  the swing side, paper Fig. 8);
- the yaw of the foothold differs from the stance foot's by at most MAX_STEP_YAW_RAD;
- the foot outlines (FOOT_OUTLINE_M) of the foothold and the stance foot do not overlap.

A violation raises ValueError naming the step. Poses are sole frames in W (m, rad).
"""


from dataclasses import dataclass, field
import math
from typing import Iterable

import numpy as np

from lola.geometry.polygon import ConvexPolygon
from lola.planning.swing import MAX_HEEL_LIFT_DEG
from lola.planning.types import SIDES, Footstep, WalkingParameters, other_side
from lola.robot import parameters as lp

__all__ = [
    "foothold_in_stance_frame",
    "standing_feet",
    "step_violations",
    "validate_steps",
    "walk_in_place",
    "walk_straight",
    "turn",
    "side_step",
]

#: Tolerance (m, rad) on the kinematic inequalities.
LIMIT_TOL = 1e-9


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def standing_feet(
    step_width_m: float = lp.HIP_SPACING_M, x_m: float = 0.0, y_m: float = 0.0,
    yaw_rad: float = 0.0,
) -> tuple[Footstep, Footstep]:
    """Right and left footholds standing ``step_width_m`` apart about (x_m, y_m), heading yaw."""
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    h = 0.5 * step_width_m
    return (
        Footstep("right", x_m + s * h, y_m - c * h, 0.0, yaw_rad),
        Footstep("left", x_m - s * h, y_m + c * h, 0.0, yaw_rad),
    )


def foothold_in_stance_frame(stance: Footstep, foothold: Footstep) -> tuple[float, float, float]:
    """(x, y, dyaw) of ``foothold`` in the stance sole frame, y toward the swing side
    (mirrored for a left stance foot), dyaw = foothold yaw - stance yaw in (-pi, pi]."""
    c, s = math.cos(stance.yaw_rad), math.sin(stance.yaw_rad)
    dx, dy = foothold.x_m - stance.x_m, foothold.y_m - stance.y_m
    x = c * dx + s * dy
    y = -s * dx + c * dy
    dyaw = _wrap(foothold.yaw_rad - stance.yaw_rad)
    if stance.foot == "left":
        y, dyaw = -y, -dyaw
    return x, y, dyaw


def _outline(fs: Footstep) -> ConvexPolygon:
    c, s = math.cos(fs.yaw_rad), math.sin(fs.yaw_rad)
    R = np.array([[c, -s], [s, c]])
    return ConvexPolygon(lp.FOOT_OUTLINE_M @ R.T + np.array([fs.x_m, fs.y_m]))


def step_violations(stance: Footstep, foothold: Footstep) -> list[str]:
    """Which of the kinematic and collision limits ``foothold`` violates w.r.t. ``stance``
    (empty if it is valid)."""
    out = []
    if foothold.foot == stance.foot:
        out.append(f"swing foot {foothold.foot!r} is also the stance foot")
        return out
    x, y, dyaw = foothold_in_stance_frame(stance, foothold)
    viol = lp.REACHABLE_A @ np.array([x, y]) - lp.REACHABLE_B
    for i in np.flatnonzero(viol > LIMIT_TOL):
        a = lp.REACHABLE_A[i]
        out.append(f"reachable area row {i} ({a[0]:+.0f} x {a[1]:+.0f} y <= "
                   f"{lp.REACHABLE_B[i]:.2f}) violated by {viol[i]:.3f} m at x={x:.3f}, y={y:.3f}")
    if abs(dyaw) > lp.MAX_STEP_YAW_RAD + LIMIT_TOL:
        out.append(f"yaw change {math.degrees(dyaw):.1f} deg exceeds "
                   f"{math.degrees(lp.MAX_STEP_YAW_RAD):.1f} deg")
    if not out:
        inter = _outline(stance).intersection(_outline(foothold))
        if inter is not None and inter.area > 1e-8:
            out.append(f"foot outlines overlap ({inter.area * 1e4:.2f} cm^2)")
    return out


def validate_steps(initial_right: Footstep, initial_left: Footstep,
                   steps: Iterable[Footstep]) -> None:
    """Raise ValueError if any step violates the limits of :func:`step_violations` w.r.t.
    the stance foot at that time, or if the feet do not alternate."""
    current = {"right": initial_right, "left": initial_left}
    if initial_right.foot != "right" or initial_left.foot != "left":
        raise ValueError("validate_steps: initial feet must be the right and the left foot")
    prev = None
    for k, st in enumerate(steps):
        if st.foot not in SIDES:
            raise ValueError(f"step {k}: foot must be 'right' or 'left', got {st.foot!r}")
        if not all(math.isfinite(v) for v in (st.x_m, st.y_m, st.z_m, st.yaw_rad)):
            raise ValueError(f"step {k}: non-finite foothold {st}")
        if not (math.isfinite(st.step_time_s) and st.step_time_s > 0.0):
            raise ValueError(f"step {k}: step_time_s must be > 0, got {st.step_time_s}")
        if prev is not None and st.foot == prev:
            raise ValueError(f"step {k}: feet must alternate ({st.foot!r} twice)")
        problems = step_violations(current[other_side(st.foot)], st)
        if problems:
            raise ValueError(f"step {k} ({st.foot} foot to x={st.x_m:.3f}, y={st.y_m:.3f}, "
                             f"yaw={math.degrees(st.yaw_rad):.1f} deg): " + "; ".join(problems))
        current[st.foot] = st
        prev = st.foot


def _feet(initial_right, initial_left):
    if (initial_right is None) != (initial_left is None):
        raise ValueError("give both initial_right and initial_left, or neither")
    if initial_right is None:
        return standing_feet()
    return initial_right, initial_left


def _check_count(n_steps: int, minimum: int, name: str = "n_steps") -> int:
    if isinstance(n_steps, bool) or int(n_steps) != n_steps or n_steps < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {n_steps!r}")
    return int(n_steps)


def _check_time(step_time_s: float) -> float:
    if not (math.isfinite(step_time_s) and step_time_s > 0.0):
        raise ValueError(f"step_time_s must be > 0, got {step_time_s}")
    return float(step_time_s)


def _frame(right: Footstep, left: Footstep) -> tuple[np.ndarray, float]:
    """Centre (2,) and mean heading of a pair of feet."""
    yaw = right.yaw_rad + 0.5 * _wrap(left.yaw_rad - right.yaw_rad)
    return np.array([0.5 * (right.x_m + left.x_m), 0.5 * (right.y_m + left.y_m)]), yaw


def _place(side: str, centre: np.ndarray, yaw: float, x_fwd: float, width: float,
           z: float, step_time_s: float) -> Footstep:
    """Foothold of ``side`` at x_fwd ahead of ``centre`` along heading ``yaw``, width/2 to
    its side."""
    c, s = math.cos(yaw), math.sin(yaw)
    lat = 0.5 * width * (1.0 if side == "left" else -1.0)
    return Footstep(side, float(centre[0] + c * x_fwd - s * lat),
                    float(centre[1] + s * x_fwd + c * lat), z, float(yaw), step_time_s)


def _finish(initial_right, initial_left, steps, pattern) -> WalkingParameters:
    validate_steps(initial_right, initial_left, steps)
    return WalkingParameters(initial_right, initial_left, tuple(steps), **pattern)


def _check_side(first_foot: str) -> str:
    if first_foot not in SIDES:
        raise ValueError(f"first_foot must be 'right' or 'left', got {first_foot!r}")
    return first_foot


def walk_in_place(
    n_steps: int,
    step_time_s: float = lp.STEP_TIME_S,
    step_width_m: float = lp.HIP_SPACING_M,
    *,
    first_foot: str = "right",
    initial_right: Footstep | None = None,
    initial_left: Footstep | None = None,
    **pattern,
) -> WalkingParameters:
    """``n_steps`` steps on the spot, the feet ``step_width_m`` apart about the initial
    feet's centre and heading. pattern: further WalkingParameters fields
    (double_support_ratio, com_height_m, swing_height_m)."""
    n = _check_count(n_steps, 1)
    T = _check_time(step_time_s)
    foot = _check_side(first_foot)
    right, left = _feet(initial_right, initial_left)
    centre, yaw = _frame(right, left)
    z = {"right": right.z_m, "left": left.z_m}
    steps = []
    for _ in range(n):
        steps.append(_place(foot, centre, yaw, 0.0, step_width_m, z[foot], T))
        foot = other_side(foot)
    return _finish(right, left, steps, pattern)


def walk_straight(
    n_steps: int,
    step_length_m: float,
    step_time_s: float = lp.STEP_TIME_S,
    step_width_m: float = lp.HIP_SPACING_M,
    *,
    first_foot: str = "right",
    half_first_step: bool = True,
    initial_right: Footstep | None = None,
    initial_left: Footstep | None = None,
    **pattern,
) -> WalkingParameters:
    """Walk straight along the initial heading (negative step_length_m: backwards).

    n_steps >= 2 footholds: the first places the swing foot step_length_m / 2 (or a
    full step_length_m) ahead of the stance foot, the middle ones step_length_m ahead,
    and the last closes the feet (beside the stance foot). The step length is the
    distance between the feet along the heading.
    """
    n = _check_count(n_steps, 2)
    T = _check_time(step_time_s)
    foot = _check_side(first_foot)
    if not math.isfinite(step_length_m):
        raise ValueError("step_length_m must be finite")
    right, left = _feet(initial_right, initial_left)
    centre, yaw = _frame(right, left)
    z = {"right": right.z_m, "left": left.z_m}
    x_of = {"right": 0.0, "left": 0.0}
    steps = []
    for k in range(n):
        x_stance = x_of[other_side(foot)]
        if k == n - 1:
            x_new = x_stance
        elif k == 0 and half_first_step:
            x_new = x_stance + 0.5 * step_length_m
        else:
            x_new = x_stance + step_length_m
        x_of[foot] = x_new
        steps.append(_place(foot, centre, yaw, x_new, step_width_m, z[foot], T))
        foot = other_side(foot)
    return _finish(right, left, steps, pattern)


def turn(
    total_angle_rad: float,
    n_steps: int | None = None,
    step_time_s: float = lp.STEP_TIME_S,
    step_width_m: float = 0.20,
    *,
    first_foot: str | None = None,
    max_yaw_per_step_rad: float = lp.MAX_STEP_YAW_RAD,
    initial_right: Footstep | None = None,
    initial_left: Footstep | None = None,
    **pattern,
) -> WalkingParameters:
    """Turn on the spot by ``total_angle_rad`` (positive: counter-clockwise, to the left).

    The feet rotate about the centre of the initial feet, in pairs of steps: the foot on
    the turning side opens (its toes turn away from the stance foot) by
    ``theta = total / (n_steps // 2)``, then the other foot closes to the same heading,
    each step_width_m / 2 to its side of the centre. The feet are thus never pigeon-toed:
    toes turned toward each other bring the knees together (the IK replay of a 90 deg
    turn in 8 steps that alternated toes-out and toes-in by 12.9 deg each left 1.1 mm
    between a thigh or shank and the other leg; this pattern keeps about 30 mm). An odd ``n_steps`` ends with the
    opening foot stepping in place at the final heading. n_steps None: the fewest pairs
    with theta at most max_yaw_per_step_rad. first_foot must be the turning-side foot
    (None: that foot); any foot when the angle is 0.
    """
    if not math.isfinite(total_angle_rad):
        raise ValueError("total_angle_rad must be finite")
    if not (math.isfinite(max_yaw_per_step_rad) and max_yaw_per_step_rad > 0.0):
        raise ValueError("max_yaw_per_step_rad must be > 0")
    fewest = 2 * max(1, math.ceil(abs(total_angle_rad) / max_yaw_per_step_rad - 1e-12))
    n = fewest if n_steps is None else _check_count(n_steps, 2)
    T = _check_time(step_time_s)
    theta = total_angle_rad / (n // 2)
    if abs(theta) > max_yaw_per_step_rad + LIMIT_TOL:
        raise ValueError(f"turn: {math.degrees(theta):.1f} deg per pair of steps exceeds "
                         f"{math.degrees(max_yaw_per_step_rad):.1f} deg; use at least "
                         f"{fewest} steps")
    opening = "left" if total_angle_rad >= 0.0 else "right"
    if first_foot is None:
        first_foot = opening
    foot = _check_side(first_foot)
    if total_angle_rad != 0.0 and foot != opening:
        raise ValueError(f"turn: the first foot must be the {opening} foot (it opens); the "
                         f"{foot} foot first would turn its toes toward the stance foot")
    right, left = _feet(initial_right, initial_left)
    centre, yaw0 = _frame(right, left)
    z = {"right": right.z_m, "left": left.z_m}
    steps = []
    for k in range(n):
        heading = yaw0 + min(k // 2 + 1, n // 2) * theta
        steps.append(_place(foot, centre, heading, 0.0, step_width_m, z[foot], T))
        foot = other_side(foot)
    return _finish(right, left, steps, pattern)


def side_step(
    n_steps: int,
    step_width_change_m: float,
    direction: str = "left",
    step_time_s: float = lp.STEP_TIME_S,
    step_width_m: float = lp.HIP_SPACING_M,
    *,
    initial_right: Footstep | None = None,
    initial_left: Footstep | None = None,
    **pattern,
) -> WalkingParameters:
    """``n_steps`` side steps of ``step_width_change_m`` toward ``direction`` ("left" or
    "right"): each is two footholds, the leading foot (on the ``direction`` side) out to
    a width of step_width_m + step_width_change_m, then the trailing foot closing to
    step_width_m. The body moves n_steps * step_width_change_m sideways."""
    n = _check_count(n_steps, 1)
    T = _check_time(step_time_s)
    if direction not in SIDES:
        raise ValueError(f"direction must be 'left' or 'right', got {direction!r}")
    if not (math.isfinite(step_width_change_m) and step_width_change_m > 0.0):
        raise ValueError(f"step_width_change_m must be > 0, got {step_width_change_m}")
    right, left = _feet(initial_right, initial_left)
    centre, yaw = _frame(right, left)
    sgn = 1.0 if direction == "left" else -1.0
    lateral = np.array([-math.sin(yaw), math.cos(yaw)]) * sgn  # unit vector toward direction
    z = {"right": right.z_m, "left": left.z_m}
    lead, trail = direction, other_side(direction)
    steps = []
    for k in range(n):
        # leading foot out: centre of the pair moves by half the change
        c_out = centre + lateral * (k * step_width_change_m + 0.5 * step_width_change_m)
        steps.append(_place(lead, c_out, yaw, 0.0, step_width_m + step_width_change_m,
                            z[lead], T))
        c_in = centre + lateral * ((k + 1) * step_width_change_m)
        steps.append(_place(trail, c_in, yaw, 0.0, step_width_m, z[trail], T))
    return _finish(right, left, steps, pattern)

# The scenario's walk command (``Scenario.walk``) and its translation into p_wp.

#: The step source's patterns (WalkCommand.pattern).
WALK_PATTERNS = ("in_place", "straight", "turn", "side", "goal")


@dataclass
class GoalChange:
    """A new goal for a goal walk, commanded at ``time_s`` [s] (taken at the first step
    start at or after it): ``goal_xy_m`` [m], heading ``goal_yaw_deg``."""

    time_s: float = 0.0
    goal_xy_m: list[float] = field(default_factory=list)
    goal_yaw_deg: float = 0.0


@dataclass
class WalkCommand:
    """The step source's command (until the step planner exists).

    pattern: "in_place", "straight", "turn", "side" or "goal" (to ``goal_xy_m`` [m],
    heading ``goal_yaw_deg``, planned by the A* step planner among the scenario's
    obstacles: :mod:`lola.planning.goal_walk`; ``goal_changes``: new goals during the
    walk, in time order). steps: number of steps.
    step_length_m: forward step length (straight). turn_deg: total turn (turn).
    side_step_m: lateral displacement per step pair (side); side_direction: "left"/"right".
    step_time_s, double_support_ratio, com_height_m, swing_height_m: walking parameters;
    swing_pitch_deg: the swing foot's toe-down pitch at the apex (WalkingParameters).
    heel_lift_deg: the swing foot's heel-first lift about its toe tip after lift-off
    (WalkingParameters.heel_lift_rad; 0: off).
    start_delay_s: standing time before the first step.
    remaining_steps_follow_modification: after a modified step, the remaining footholds
    move with it (the command is relative to the real stance foot); False keeps them
    fixed in W (the ideal motion then walks back to them).
    """

    pattern: str = "straight"
    steps: int = 20
    step_length_m: float = 0.30
    turn_deg: float = 90.0
    side_step_m: float = 0.10
    side_direction: str = "left"
    step_time_s: float = 0.8
    double_support_ratio: float = 0.2
    com_height_m: float = 0.9
    swing_height_m: float = 0.05
    swing_pitch_deg: float = 0.0
    heel_lift_deg: float = 0.0
    start_delay_s: float = 1.0
    remaining_steps_follow_modification: bool = False
    goal_xy_m: list[float] = field(default_factory=list)
    goal_yaw_deg: float = 0.0
    goal_changes: list[GoalChange] = field(default_factory=list)


def _check_goal(where: str, xy, yaw_deg) -> None:
    if len(xy) != 2 or not all(isinstance(v, (int, float)) and math.isfinite(v) for v in xy):
        raise ValueError(f"{where}goal_xy_m must be [x, y] (m) for the goal pattern, got {xy!r}")
    if not (isinstance(yaw_deg, (int, float)) and math.isfinite(yaw_deg)):
        raise ValueError(f"{where}goal_yaw_deg must be finite, got {yaw_deg!r}")


def walking_parameters(command: WalkCommand) -> WalkingParameters:
    """p_wp from the step source; its ValueError is raised with the walk's fields named."""
    check_walk_command(command)
    if command.pattern == "goal":
        raise ValueError("the goal pattern is planned among the obstacles: "
                         "lola.planning.goal_walk.goal_walking_parameters")
    try:
        return _walking_parameters(command)
    except ValueError as err:
        raise ValueError(f"walk (pattern {command.pattern!r}, steps {command.steps}): "
                         f"{err}") from err


def _walking_parameters(command: WalkCommand) -> WalkingParameters:
    common = dict(step_time_s=command.step_time_s,
                  double_support_ratio=command.double_support_ratio,
                  com_height_m=command.com_height_m,
                  swing_height_m=command.swing_height_m,
                  swing_pitch_rad=math.radians(command.swing_pitch_deg),
                  heel_lift_rad=math.radians(command.heel_lift_deg))
    if command.pattern == "in_place":
        return walk_in_place(command.steps, **common)
    if command.pattern == "straight":
        return walk_straight(command.steps, command.step_length_m, **common)
    if command.pattern == "turn":
        return turn(math.radians(command.turn_deg), command.steps, **common)
    return side_step(command.steps, command.side_step_m, command.side_direction,
                                 **common)

def check_walk_command(command: WalkCommand) -> None:
    """Raise ValueError, naming the field, for a command no walk can follow."""
    if command.pattern not in WALK_PATTERNS:
        raise ValueError(f"pattern must be one of {WALK_PATTERNS}, got {command.pattern!r}")
    if command.pattern == "goal":
        _check_goal("", command.goal_xy_m, command.goal_yaw_deg)
        t_before = 0.0
        for k, change in enumerate(command.goal_changes):
            where = f"goal_changes[{k}]."
            if not (isinstance(change.time_s, (int, float)) and math.isfinite(change.time_s)
                    and change.time_s >= t_before):
                raise ValueError(f"{where}time_s must be finite, >= 0 and not before the "
                                 f"change before it ({t_before} s), got {change.time_s!r}")
            _check_goal(where, change.goal_xy_m, change.goal_yaw_deg)
            t_before = float(change.time_s)
    elif command.goal_changes:
        raise ValueError(f"goal_changes are for the goal pattern, not {command.pattern!r}")
    if command.steps < 0:
        raise ValueError(f"steps must be >= 0, got {command.steps}")
    if not (0.0 < command.double_support_ratio < 1.0):
        raise ValueError("double_support_ratio must be in (0, 1), got "
                         f"{command.double_support_ratio}")
    if not command.step_time_s > 0.2:
        raise ValueError(f"step_time_s must be > 0.2 s, got {command.step_time_s}")
    for name in ("step_length_m", "turn_deg", "side_step_m", "com_height_m",
                 "swing_pitch_deg"):
        if not math.isfinite(getattr(command, name)):
            raise ValueError(f"{name} must be finite, got {getattr(command, name)}")
    if not 0.0 <= command.heel_lift_deg <= MAX_HEEL_LIFT_DEG:
        raise ValueError(f"heel_lift_deg must be in [0, {MAX_HEEL_LIFT_DEG:g}], got "
                         f"{command.heel_lift_deg}")
