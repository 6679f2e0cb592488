"""Swing-foot trajectories for ideal motion planning (paper 3.2).

During single support the swing foot's sole frame moves from its lift-off pose to the
footstep pose: x, y and yaw along quintic (minimum-jerk) polynomials with zero velocity
and acceleration at both ends; z rises along one quintic to the apex
``max(z_start, z_end) + swing_height_m`` and falls along a second quintic to z_end,
both with zero velocity and acceleration at their ends (so z is C2, the apex is
exactly the maximum, and the foot lifts off and touches down with zero velocity and
acceleration). Roll stays 0; the pitch (toe down, about the sole frame's y axis, in
:func:`swing_pitch`) is ``swing_pitch_rad`` (0 by default: the foot stays flat) times
w^2 (2 - w), w the height's rise-and-fall profile normalised to 0 .. 1: the apex pitch
at the apex, zero with zero rate and acceleration at lift-off and touch-down, and
near the ground the foot is nearly flat (pitch ~ 2 w^2 against the height's w), so that
its toe does not touch down first. Lowering the toe in the air relieves the ankle:
at the apex LOLA's swing knee is bent by about 70 degrees and a flat foot needs the ankle
at its flexion limit.

Heel-first lift (:func:`heel_lift`, off by default): the foot leaving the ground behind the
body first pitches toe down about its toe tip, which stays where it is while the heel
rises, and levels again by the apex. A trailing foot that rises steeply (onto a platform,
over a bar, off a platform's edge) otherwise needs more ankle dorsiflexion than LOLA's
ankle has just after lift-off.

All positions are in W (metres), times in seconds, yaw in radians.
"""

from __future__ import annotations

import numpy as np

from lola.geometry.min_jerk import blend


def swing_trajectory(
    t_s: np.ndarray,
    t_liftoff_s: float,
    t_touchdown_s: float,
    start_xyz_yaw: np.ndarray,
    end_xyz_yaw: np.ndarray,
    swing_height_m: float,
    apex_share: float = 0.5,
    hold_share: float = 0.0,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Sole-frame trajectory of a swing foot, sampled at times ``t_s`` (clipped to the swing).

    start_xyz_yaw, end_xyz_yaw: (4,) lift-off and touch-down sole pose (x, y, z in W, yaw;
    the yaw difference is taken as given, so unwrap it beforehand). swing_height_m: apex
    height above max(z_start, z_end). apex_share: share of the swing time at which the
    apex is reached, in (0, 1). hold_share: share of the swing time the apex height is
    held, centred on apex_share (0: a peak; the rise and the fall then take
    apex_share - hold_share / 2 and 1 - apex_share - hold_share / 2 of it, each > 0), so
    that a long foot is over an obstacle at full height.
    Returns p (n, 3), v (n, 3), a (n, 3), yaw (n,), yaw rate (n,), yaw acceleration (n,).
    """
    duration = t_touchdown_s - t_liftoff_s
    if not duration > 0.0:
        raise ValueError(f"swing_trajectory: touch-down must follow lift-off, got {duration} s")
    if not 0.0 < apex_share < 1.0:
        raise ValueError(f"swing_trajectory: apex_share must be in (0, 1), got {apex_share}")
    if not swing_height_m >= 0.0:
        raise ValueError(f"swing_trajectory: swing_height_m must be >= 0, got {swing_height_m}")
    _check_hold(apex_share, hold_share)
    t = np.asarray(t_s, dtype=float)
    a = np.asarray(start_xyz_yaw, dtype=float)
    b = np.asarray(end_xyz_yaw, dtype=float)
    n = t.shape[0]
    p = np.empty((n, 3))
    v = np.empty((n, 3))
    acc = np.empty((n, 3))
    # horizontal position and yaw: one quintic over the whole swing
    hv, hd, hdd = blend(t, t_liftoff_s, duration, np.r_[a[:2], a[3]], np.r_[b[:2], b[3]])
    p[:, :2], v[:, :2], acc[:, :2] = hv[:, :2], hd[:, :2], hdd[:, :2]
    yaw, yaw_rate, yaw_acc = hv[:, 2], hd[:, 2], hdd[:, 2]
    # height: rise to the apex, then fall
    z_apex = max(a[2], b[2]) + swing_height_m
    p[:, 2], v[:, 2], acc[:, 2] = _rise_and_fall(t, t_liftoff_s, duration, apex_share, a[2],
                                                 z_apex, b[2], hold_share)
    return p, v, acc, yaw, yaw_rate, yaw_acc


def _check_hold(apex_share: float, hold_share: float) -> None:
    if not (hold_share >= 0.0 and apex_share - 0.5 * hold_share > 0.0
            and apex_share + 0.5 * hold_share < 1.0):
        raise ValueError(f"swing hold_share must be >= 0 and leave time to rise and fall "
                         f"around apex_share {apex_share}, got {hold_share}")


def _rise_and_fall(t, t_liftoff_s, duration, apex_share, start, apex, end, hold_share=0.0):
    """Value, rate, acceleration of a quintic rise from ``start`` to ``apex`` until
    ``apex_share - hold_share / 2`` of the swing, the apex held until ``apex_share +
    hold_share / 2``, and a quintic fall to ``end`` over the rest."""
    # (written so that hold_share 0 gives the peak's values to the last bit)
    rise_s = (apex_share - 0.5 * hold_share) * duration
    t_down = t_liftoff_s + (apex_share + 0.5 * hold_share) * duration
    rising = t < t_liftoff_s + rise_s
    r = blend(t, t_liftoff_s, rise_s, start, apex)
    f = blend(t, t_down, (1.0 - apex_share - 0.5 * hold_share) * duration, apex, end)
    return tuple(np.where(rising, ri, fi) for ri, fi in zip(r, f))


def max_swing_pitch_rad(swing_height_m: float, toe_m: float, heel_m: float) -> tuple[float, float]:
    """(lo, hi) pitch range [rad] for which no sole corner goes below the lift-off /
    touch-down height. The height is at least ``swing_height_m * w`` for the profile w(t)
    in [0, 1] and the pitch is θ p(w) with p(w) = w^2 (2 - w) <= w; toe down lowers the
    toe tip (``toe_m`` ahead of the sole origin) by toe_m sin(θ p) <= toe_m θ w, so
    θ <= swing_height_m / toe_m keeps it above the ground at every w (the apex-only
    bound asin(h / toe_m) is slightly larger); toe up likewise for the heel (``heel_m``
    behind it)."""
    return -swing_height_m / heel_m, swing_height_m / toe_m


def swing_pitch(t_s: np.ndarray, t_liftoff_s: float, t_touchdown_s: float,
                swing_pitch_rad: float, apex_share: float = 0.5, hold_share: float = 0.0
                ) -> tuple[np.ndarray, np.ndarray]:
    """Pitch θ(t) [rad] (toe down positive) and its rate of a swing foot:
    ``swing_pitch_rad`` w^2 (2 - w), w the height profile of :func:`swing_trajectory`
    normalised to 0 .. 1 (quintic rise to the apex at ``apex_share`` of the swing, held
    for ``hold_share`` of it, quintic fall). Near the ground the pitch falls like w^2, so the toe tip stays at at least half
    the sole's height; a pitch proportional to w brings an 8° swing foot's toe tip within
    2.3 mm of the ground 60 ms before touch-down, and the foot strikes toe first, early
    (up to 1.3 kN), landing short by 4-7 mm a step.
    """
    duration = t_touchdown_s - t_liftoff_s
    if not duration > 0.0:
        raise ValueError(f"swing_pitch: touch-down must follow lift-off, got {duration} s")
    _check_hold(apex_share, hold_share)
    w, wd, _ = _rise_and_fall(np.asarray(t_s, dtype=float), t_liftoff_s, duration,
                              apex_share, 0.0, 1.0, 0.0, hold_share)
    shape = w * w * (2.0 - w)
    return swing_pitch_rad * shape, swing_pitch_rad * (4.0 * w - 3.0 * w * w) * wd


#: The largest heel-first lift [deg] (a walk's, a step's, the parameter optimization's).
MAX_HEEL_LIFT_DEG = 30.0
#: Heel-first lift: share of the swing time over which the extra pitch rises to its value,
#: and the share by which it is back to zero.
HEEL_LIFT_RISE_SHARE = 0.2
HEEL_LIFT_END_SHARE = 0.5


def heel_lift(t_s: np.ndarray, t_liftoff_s: float, t_touchdown_s: float, heel_lift_rad: float,
              toe_m: float, yaw_rad: np.ndarray, yaw_rate_rad_s: np.ndarray,
              yaw_acc_rad_s2: np.ndarray
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The heel-first lift added to a swing foot's trajectory, sampled at ``t_s``: an extra
    toe-down pitch φ(t) rising (quintic) from 0 to ``heel_lift_rad`` over the first
    HEEL_LIFT_RISE_SHARE of the swing and back to 0 by HEEL_LIFT_END_SHARE of it, about
    the toe tip ``toe_m`` ahead of the sole origin along the foot's heading ``yaw_rad``
    (with its rate and acceleration): the sole origin moves by toe_m (1 - cos φ) forward
    and toe_m sin φ up. Returns the origin's offset p (n, 3), its rate v and acceleration
    a, and φ and its rate. The toe tip is never lower than without it (the swing's own
    pitch on top lowers it by at most what it would alone)."""
    duration = t_touchdown_s - t_liftoff_s
    if not duration > 0.0:
        raise ValueError(f"heel_lift: touch-down must follow lift-off, got {duration} s")
    t = np.asarray(t_s, dtype=float)
    rise_s = HEEL_LIFT_RISE_SHARE * duration
    up = blend(t, t_liftoff_s, rise_s, 0.0, heel_lift_rad)
    down = blend(t, t_liftoff_s + rise_s, (HEEL_LIFT_END_SHARE - HEEL_LIFT_RISE_SHARE)
                 * duration, 0.0, -heel_lift_rad)
    phi, phid, phidd = (u + d for u, d in zip(up, down))
    c_phi, s_phi = np.cos(phi), np.sin(phi)
    # forward (along the heading) and vertical offset of the sole origin, with derivatives
    f = toe_m * (1.0 - c_phi)
    fd = toe_m * s_phi * phid
    fdd = toe_m * (c_phi * phid ** 2 + s_phi * phidd)
    z = toe_m * s_phi
    zd = toe_m * c_phi * phid
    zdd = toe_m * (c_phi * phidd - s_phi * phid ** 2)
    c, s = np.cos(yaw_rad), np.sin(yaw_rad)
    w, wd = np.asarray(yaw_rate_rad_s, dtype=float), np.asarray(yaw_acc_rad_s2, dtype=float)
    p = np.column_stack([c * f, s * f, z])
    v = np.column_stack([c * fd - s * w * f, s * fd + c * w * f, zd])
    a = np.column_stack([c * fdd - 2.0 * s * w * fd - c * w * w * f - s * wd * f,
                         s * fdd + 2.0 * c * w * fd - s * w * w * f + c * wd * f, zdd])
    return p, v, a, phi, phid
