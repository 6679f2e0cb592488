"""The ideal trajectories of the prediction models' points (upper-body mass, foot masses,
mid-sole contacts) in the planning frame T (paper 5.1), built once per ideal-motion plan,
and the stepping decision they offer (:class:`StepChoice`)."""

from __future__ import annotations

from dataclasses import dataclass, field
import math

import numpy as np

from lola.planning.three_mass import ThreeMassModel
from lola.robot import parameters as lp

__all__ = [
    "FOOT_INDEX",
    "FootOffsets",
    "PredictionTrajectories",
    "StepChoice",
    "build_prediction_trajectories",
    "swing_ground_m",
    "synthetic_stepping_trajectories",
]


#: Foot order of every (2, ...) array: 0 right, 1 left (lola.planning.types.SIDES).
FOOT_INDEX = {"right": 0, "left": 1}


#: Point order in the resampled trajectories: upper-body mass, foot masses, contact points.
N_MODEL_POINTS = 5


#: Distance [m] of the mid sole in front of the sole origin (contact point of the model).
MID_SOLE_OFFSET_M = 0.5 * lp.FOOT_LENGTH_M - lp.ANKLE_FROM_HEEL_M


@dataclass(frozen=True)
class StepChoice:
    """Which step the adaptation modifies (the stepping decision).

    foot: 0 right / 1 left. t_liftoff_s, t_touchdown_s: the swing phase of that step [s]
    (lift-off may lie in the past). x_id_W: ideal foothold (sole origin xy in W) [m].
    stance_xy_W, stance_yaw_W: the other foot's sole origin and yaw during that step.
    swinging: the foot is in the air at the decision time. The arrays are read-only.
    """

    foot: int
    t_liftoff_s: float
    t_touchdown_s: float
    x_id_W: np.ndarray
    stance_xy_W: np.ndarray
    stance_yaw_W: float
    swinging: bool


@dataclass(frozen=True)
class FootOffsets:
    """Current modification state of both feet relative to the ideal motion, in the
    heading axes of T (x, y) [m, m/s, m/s²].

    position, velocity, acceleration: (2 feet, 2 directions) at the decision time.
    target: (2, 2) the committed final offset of each foot. t_end_s: (2,) when each
    foot's committed blend ends (touch-down); a foot whose blend ended holds ``position``.
    """

    position: np.ndarray = field(default_factory=lambda: np.zeros((2, 2)))
    velocity: np.ndarray = field(default_factory=lambda: np.zeros((2, 2)))
    acceleration: np.ndarray = field(default_factory=lambda: np.zeros((2, 2)))
    target: np.ndarray = field(default_factory=lambda: np.zeros((2, 2)))
    t_end_s: np.ndarray = field(default_factory=lambda: np.full(2, -np.inf))


@dataclass(frozen=True, eq=False)
class PredictionTrajectories:
    """Ideal trajectories of the prediction model's points in frame T on a uniform grid.

    t_s: (n,) times [s], uniform spacing dt_s. r_T, v_T, a_T: (5, n, 3) positions [m],
    velocities, accelerations of the points [upper-body mass, right foot mass, left foot
    mass, right contact (mid sole), left contact] in T. ground_z_T: (2, n) ground height [m]
    under each foot's contact (its current or next foothold). in_contact: (2, n) planned
    contact. p_WS: (2, n, 2) sole origins in W [m]; yaw_WS: (2, n) foot yaws [rad].
    m_body_kg, m_foot_kg: the point masses. origin_W (3,), yaw_W: pose of T in W (T is W
    translated to origin_W and rotated by yaw_W about z). prior_touchdown_s: (2,) when each
    foot last touched down before the data (−inf: unknown), so that a foot that landed
    just before a new plan keeps its landing compensation
    (:func:`landing_compensation_angles`) instead of losing it at the plan change.
    """

    t_s: np.ndarray
    r_T: np.ndarray
    v_T: np.ndarray
    a_T: np.ndarray
    ground_z_T: np.ndarray
    in_contact: np.ndarray
    p_WS: np.ndarray
    yaw_WS: np.ndarray
    m_body_kg: float
    m_foot_kg: float
    origin_W: np.ndarray
    yaw_W: float
    prior_touchdown_s: tuple[float, float] = (-math.inf, -math.inf)

    def __post_init__(self) -> None:
        n = self.t_s.shape[0]
        if n < 3:
            raise ValueError(f"PredictionTrajectories: need at least 3 samples, got {n}")
        dt = np.diff(self.t_s)
        if not np.all(dt > 0) or np.ptp(dt) > 1e-6 * max(1.0, float(np.max(np.abs(dt)))) \
                + 1e-9:
            raise ValueError("PredictionTrajectories: t_s must be uniform and increasing")
        for name, shape in (("r_T", (N_MODEL_POINTS, n, 3)), ("v_T", (N_MODEL_POINTS, n, 3)),
                            ("a_T", (N_MODEL_POINTS, n, 3)), ("ground_z_T", (2, n)),
                            ("in_contact", (2, n)), ("p_WS", (2, n, 2)), ("yaw_WS", (2, n))):
            arr = getattr(self, name)
            if arr.shape != shape:
                raise ValueError(f"PredictionTrajectories: {name} has shape {arr.shape}, "
                                 f"expected {shape}")
            if name != "in_contact" and not np.all(np.isfinite(arr)):
                raise ValueError(f"PredictionTrajectories: {name} contains NaN or inf")
        if not (self.m_body_kg > 0 and self.m_foot_kg >= 0):
            raise ValueError("PredictionTrajectories: need m_body_kg > 0, m_foot_kg >= 0")
        # swing phases per foot: (t_liftoff, t_touchdown, k_liftoff, k_touchdown)
        swings = []
        for f in range(2):
            c = self.in_contact[f].astype(bool)
            ends = []
            d = np.diff(c.astype(np.int8))
            lo_idx = np.flatnonzero(d == -1)  # last contact sample before a swing
            td_idx = np.flatnonzero(d == 1) + 1  # first contact sample after a swing
            for k_lo in lo_idx:
                later = td_idx[td_idx > k_lo]
                k_td = int(later[0]) if later.size else -1
                ends.append((int(k_lo), k_td))
            if not c[0]:  # swinging at the start: lift-off before the data
                later = td_idx
                ends.insert(0, (-1, int(later[0]) if later.size else -1))
            swings.append(tuple(ends))
        object.__setattr__(self, "_swings", tuple(swings))
        prior = tuple(float(x) for x in self.prior_touchdown_s)
        if len(prior) != 2 or any(math.isnan(x) for x in prior):
            raise ValueError(f"PredictionTrajectories: bad prior_touchdown_s {prior}")
        object.__setattr__(self, "prior_touchdown_s", prior)
        rows = []
        for f in range(2):
            if (self.in_contact[f, 0] and math.isfinite(prior[f])
                    and prior[f] <= self.t_s[0] + 1e-6):
                rows.append((f, -math.inf, prior[f]))  # landed before the data
            rows += [(f, self.t_s[0] + k_lo * (self.t_s[-1] - self.t_s[0]) / (n - 1)
                      if k_lo >= 0 else -math.inf,
                      self.t_s[0] + k_td * (self.t_s[-1] - self.t_s[0]) / (n - 1)
                      if k_td >= 0 else math.inf)
                     for k_lo, k_td in swings[f]]
        #: (m, 3) swing phases (foot, t_liftoff, t_touchdown) [s]; ±inf outside the data.
        object.__setattr__(self, "swing_table", np.array(rows, dtype=float).reshape(-1, 3))
        object.__setattr__(self, "dt_s", float((self.t_s[-1] - self.t_s[0]) / (n - 1)))
        for name in ("t_s", "r_T", "v_T", "a_T", "ground_z_T", "p_WS", "yaw_WS"):
            object.__setattr__(self, name, np.ascontiguousarray(getattr(self, name),
                                                                dtype=float))

    @property
    def n(self) -> int:
        return self.t_s.shape[0]

    @property
    def t_end_s(self) -> float:
        return float(self.t_s[-1])

    @property
    def total_mass_kg(self) -> float:
        return self.m_body_kg + 2.0 * self.m_foot_kg

    def heading_to_world(self, v_T: np.ndarray) -> np.ndarray:
        """Rotate a horizontal vector (2,) from T's heading axes to W."""
        c, s = math.cos(self.yaw_W), math.sin(self.yaw_W)
        return np.array([c * v_T[0] - s * v_T[1], s * v_T[0] + c * v_T[1]])

    def world_to_heading(self, v_W: np.ndarray) -> np.ndarray:
        """Rotate a horizontal vector (2,) from W to T's heading axes."""
        c, s = math.cos(self.yaw_W), math.sin(self.yaw_W)
        return np.array([c * v_W[0] + s * v_W[1], -s * v_W[0] + c * v_W[1]])

    def step_choice(self, t_s: float, min_time_to_touchdown_s: float = 0.05) -> StepChoice | None:
        """The stepping decision at ``t_s``: the step whose touch-down is the first one more
        than ``min_time_to_touchdown_s`` after ``t_s`` (the current swing foot, or, when the
        swing foot is on the ground or about to land, the next step). None if no such
        touch-down lies inside the data. The same decision returns the same (immutable)
        StepChoice."""
        best = None
        t0, dt = float(self.t_s[0]), self.dt_s  # sample k at t0 + k dt
        t_min = t_s + min_time_to_touchdown_s
        for f in range(2):
            for k_lo, k_td in self._swings[f]:
                if k_td < 0:
                    continue
                t_td = t0 + k_td * dt
                if t_td <= t_min:
                    continue
                if best is None or t_td < best[2]:
                    t_lo = t0 + k_lo * dt if k_lo >= 0 else -math.inf
                    best = (f, t_lo, t_td, k_td)
                break  # later swings of this foot touch down later still
        if best is None:
            return None
        f, t_lo, t_td, k_td = best
        key = (f, k_td, t_lo < t_s)
        choices = self.__dict__.setdefault("_step_choices", {})  # memo: asked at 100 Hz
        choice = choices.get(key)
        if choice is None:
            o = 1 - f
            x_id, stance = self.p_WS[f, k_td].copy(), self.p_WS[o, k_td].copy()
            x_id.setflags(write=False)
            stance.setflags(write=False)
            choice = choices[key] = StepChoice(
                foot=f, t_liftoff_s=float(t_lo), t_touchdown_s=float(t_td), x_id_W=x_id,
                stance_xy_W=stance, stance_yaw_W=float(self.yaw_WS[o, k_td]),
                swinging=bool(t_lo < t_s))
        return choice

    def sample(self, t_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Linear interpolation at ``t_s`` (clamped to the data): (r, v, a) each (5, 3) in T
        and the ground heights (2,)."""
        x = (t_s - self.t_s[0]) / self.dt_s
        k = int(min(max(math.floor(x), 0), self.n - 2))
        w = min(max(x - k, 0.0), 1.0)
        lin = lambda arr: (1.0 - w) * arr[:, k] + w * arr[:, k + 1]  # noqa: E731
        return lin(self.r_T), lin(self.v_T), lin(self.a_T), lin(self.ground_z_T)

    # --------------------------------------------------------------------- construction
    @classmethod
    def from_world_samples(
        cls,
        t_s: np.ndarray,
        p_WCoM: np.ndarray,
        p_WS: np.ndarray,
        yaw_WS: np.ndarray,
        in_contact: np.ndarray,
        masses: ThreeMassModel | None = None,
        yaw_W: float | None = None,
        origin_W: np.ndarray | None = None,
        mid_sole_offset_m: float = MID_SOLE_OFFSET_M,
        prior_touchdown_s: tuple[float, float] = (-math.inf, -math.inf),
    ) -> "PredictionTrajectories":
        """Build from world samples on a uniform grid ``t_s`` (n,).

        p_WCoM: (n, 3) whole-robot CoM. p_WS: (2, n, 3) sole origins (right, left); yaw_WS:
        (2, n); in_contact: (2, n). masses: the three-mass model (default LOLA's). The
        upper-body mass follows from the CoM: ``p_b = (M p_CoM − m_f Σ p_f) / m_b``, with
        each foot mass ``masses.foot_mass_height_m`` above its sole origin. yaw_W: heading
        of T (default the mean foot yaw at the first sample). origin_W: origin of T
        (default the mid sole of the stance foot at the first sample: the foot in contact
        longest). prior_touchdown_s: see the class. Velocities and accelerations are
        second-order finite differences.
        """
        t_s = np.asarray(t_s, dtype=float)
        n = t_s.shape[0]
        p_WCoM = np.asarray(p_WCoM, dtype=float).reshape(n, 3)
        p_WS = np.asarray(p_WS, dtype=float).reshape(2, n, 3)
        yaw_WS = np.asarray(yaw_WS, dtype=float).reshape(2, n)
        contact = np.asarray(in_contact, dtype=bool).reshape(2, n)
        for name, arr in (("t_s", t_s), ("p_WCoM", p_WCoM), ("p_WS", p_WS),
                          ("yaw_WS", yaw_WS)):
            if not np.all(np.isfinite(arr)):
                raise ValueError(f"from_world_samples: {name} contains NaN or inf")
        m = ThreeMassModel.from_robot_parameters() if masses is None else masses
        mb, mf = m.upper_body_mass_kg, m.foot_mass_kg
        if yaw_W is None:
            yaw_W = float(math.atan2(np.sin(yaw_WS[:, 0]).sum(), np.cos(yaw_WS[:, 0]).sum()))
        ux = np.stack((np.cos(yaw_WS), np.sin(yaw_WS), np.zeros_like(yaw_WS)), axis=-1)
        p_Wc = p_WS + mid_sole_offset_m * ux  # mid-sole contact points (2, n, 3)
        p_Wf = p_WS + np.array([0.0, 0.0, m.foot_mass_height_m])
        p_Wb = (m.total_mass_kg * p_WCoM - mf * (p_Wf[0] + p_Wf[1])) / mb
        if origin_W is None:
            # the foot in contact longest from the first sample on
            run = [int(np.argmin(contact[f])) if not contact[f].all() else n for f in range(2)]
            if not contact[0, 0] and not contact[1, 0]:
                run = [0, 0]
            fs = 0 if run[0] >= run[1] else 1
            origin_W = p_Wc[fs, 0].copy()
        origin_W = np.asarray(origin_W, dtype=float).reshape(3)
        c, s = math.cos(yaw_W), math.sin(yaw_W)
        R_TW = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
        pts_W = np.stack((p_Wb, p_Wf[0], p_Wf[1], p_Wc[0], p_Wc[1]))  # (5, n, 3)
        r_T = (pts_W - origin_W) @ R_TW.T
        dt = float(t_s[1] - t_s[0])
        v_T = np.gradient(r_T, dt, axis=1, edge_order=2)
        a_T = np.gradient(v_T, dt, axis=1, edge_order=2)
        ground = np.stack([swing_ground_m(r_T[3 + f, :, 2], contact[f]) for f in range(2)])
        return cls(t_s=t_s, r_T=r_T, v_T=v_T, a_T=a_T, ground_z_T=ground,
                   in_contact=contact, p_WS=p_WS[:, :, :2].copy(), yaw_WS=yaw_WS,
                   m_body_kg=mb, m_foot_kg=mf, origin_W=origin_W, yaw_W=float(yaw_W),
                   prior_touchdown_s=tuple(prior_touchdown_s))


def build_prediction_trajectories(
    motion,
    t_begin_s: float,
    t_end_s: float,
    grid_dt_s: float = 0.005,
    masses: ThreeMassModel | None = None,
    yaw_W: float | None = None,
    prior_touchdown_s: tuple[float, float] = (-math.inf, -math.inf),
) -> PredictionTrajectories:
    """PredictionTrajectories from an IdealMotion (``motion.sample(t) -> TaskSpaceSample``)
    over [t_begin_s, t_end_s] on a grid of ``grid_dt_s``. Build it once per ideal-motion plan
    (over the plan's whole span) and reuse it for every adaptation of that plan: the
    adaptation starts its horizon at any time inside the grid. The masses default to
    ``motion.model`` / ``motion.three_mass`` if the motion carries a ThreeMassModel, else
    LOLA's. yaw_W: heading of T (default the upper body's yaw at t_begin_s).
    prior_touchdown_s: see :class:`PredictionTrajectories`."""
    if not (t_end_s > t_begin_s and grid_dt_s > 0.0):
        raise ValueError(f"build_prediction_trajectories: bad span [{t_begin_s}, {t_end_s}] "
                         f"or grid {grid_dt_s}")
    n = max(3, int(math.floor((t_end_s - t_begin_s) / grid_dt_s + 1e-9)) + 1)
    t = t_begin_s + grid_dt_s * np.arange(n)
    if masses is None:
        for attr in ("model", "three_mass", "three_mass_model", "masses"):
            cand = getattr(motion, attr, None)
            if isinstance(cand, ThreeMassModel):
                masses = cand
                break
    feet = getattr(motion, "feet", None)
    times = getattr(motion, "times_s", None)
    if (times is not None and getattr(motion, "com_W", None) is not None
            and isinstance(feet, dict) and all(
                hasattr(feet.get(sd), a) for sd in FOOT_INDEX
                for a in ("p_WS", "yaw_rad", "in_contact"))):
        # fast path: interpolate the plan's arrays (lola.planning.ideal_motion.IdealMotion)
        times = np.asarray(times, dtype=float)
        tc = np.clip(t, times[0], times[-1])
        lin = lambda arr: np.column_stack(  # noqa: E731
            [np.interp(tc, times, arr[:, c]) for c in range(arr.shape[1])])
        com = lin(np.asarray(motion.com_W, dtype=float))
        pS = np.stack([lin(np.asarray(feet[sd].p_WS, dtype=float)) for sd in FOOT_INDEX])
        yaw = np.stack([np.interp(tc, times, np.asarray(feet[sd].yaw_rad, dtype=float))
                        for sd in FOOT_INDEX])
        idx = np.clip(np.searchsorted(times, tc, side="right") - 1, 0, len(times) - 1)
        contact = np.stack([np.asarray(feet[sd].in_contact, dtype=bool)[idx]
                            for sd in FOOT_INDEX])
        by = getattr(motion, "body_yaw_rad", None)
        yaw_b0 = float(np.interp(tc[0], times, by)) if by is not None else float(yaw[:, 0].mean())
        return PredictionTrajectories.from_world_samples(
            t, com, pS, yaw, contact, masses=masses, yaw_W=yaw_b0 if yaw_W is None else yaw_W,
            prior_touchdown_s=prior_touchdown_s)
    com = np.empty((n, 3))
    pS = np.empty((2, n, 3))
    yaw = np.empty((2, n))
    contact = np.empty((2, n), dtype=bool)
    yaw_b0 = 0.0
    for k, tk in enumerate(t):
        smp = motion.sample(float(tk))
        com[k] = smp.p_WCoM
        if k == 0:
            R = np.asarray(smp.R_WB)
            yaw_b0 = float(math.atan2(R[1, 0], R[0, 0]))
        for side, f in FOOT_INDEX.items():
            fs = smp.feet[side]
            pS[f, k] = fs.p_WS
            Rf = np.asarray(fs.R_WS)
            yaw[f, k] = math.atan2(Rf[1, 0], Rf[0, 0])
            contact[f, k] = bool(fs.in_contact)
    return PredictionTrajectories.from_world_samples(
        t, com, pS, np.unwrap(yaw, axis=1), contact, masses=masses,
        yaw_W=yaw_b0 if yaw_W is None else yaw_W, prior_touchdown_s=prior_touchdown_s)


def synthetic_stepping_trajectories(
    duration_s: float = 3.0,
    dt_s: float = 0.005,
    step_time_s: float = lp.STEP_TIME_S,
    double_support_ratio: float = 0.2,
    step_length_m: float = 0.0,
    step_width_m: float = lp.HIP_SPACING_M,
    com_height_m: float = lp.COM_HEIGHT_M,
    sway_m: float = 0.04,
    swing_height_m: float = 0.05,
    first_swing: str = "left",
    masses: ThreeMassModel | None = None,
) -> PredictionTrajectories:
    """A smooth synthetic walking pattern (for tests and benchmarks, not a planner): feet
    alternate with a sine swing profile, the CoM sways sinusoidally toward the stance foot
    and advances at ``step_length_m / step_time_s``. Starts in double support; W = T."""
    n = int(round(duration_s / dt_s)) + 1
    t = dt_s * np.arange(n)
    pS = np.zeros((2, n, 3))
    pS[0, :, 1] = -0.5 * step_width_m
    pS[1, :, 1] = 0.5 * step_width_m
    contact = np.ones((2, n), dtype=bool)
    f = FOOT_INDEX[first_swing]
    x_feet = [0.0, 0.0]
    t_ds = double_support_ratio * step_time_s
    t_ss = step_time_s - t_ds
    k_step = 0
    while True:
        t0 = k_step * step_time_s + t_ds
        if t0 >= duration_s:
            break
        x_start = x_feet[f]
        x_goal = x_start + (step_length_m * (2.0 if k_step > 0 else 1.0))
        in_sw = (t > t0) & (t < t0 + t_ss)
        after = t >= t0 + t_ss
        s = np.clip((t - t0) / t_ss, 0.0, 1.0)
        blend = 10 * s**3 - 15 * s**4 + 6 * s**5
        seg = (t > t0)
        pS[f, seg, 0] = x_start + (x_goal - x_start) * blend[seg]
        pS[f, in_sw, 2] = swing_height_m * np.sin(np.pi * s[in_sw])
        contact[f, in_sw] = False
        pS[f, after, 2] = 0.0
        x_feet[f] = x_goal
        f = 1 - f
        k_step += 1
    com = np.zeros((n, 3))
    com[:, 2] = com_height_m
    # the CoM starts above the mid soles (the model's contact points)
    com[:, 0] = MID_SOLE_OFFSET_M + np.clip(t - t_ds, 0.0, None) * step_length_m / step_time_s
    # sway toward the stance foot: the first swing is the left foot -> sway right first
    sgn = -1.0 if first_swing == "left" else 1.0
    ramp = np.clip(t / step_time_s, 0.0, 1.0)
    com[:, 1] = sgn * sway_m * ramp * np.sin(np.pi * (t - 0.5 * t_ds) / step_time_s)
    yaw = np.zeros((2, n))
    return PredictionTrajectories.from_world_samples(
        t, com, pS, yaw, contact, masses=masses, yaw_W=0.0,
        origin_W=np.array([0.0, 0.0, 0.0]))


def swing_ground_m(z_contact_m: np.ndarray, in_contact: np.ndarray) -> np.ndarray:
    """Ground height (n,) under a foot's contact point, from its planned heights (n,) and
    contact (n,): in contact its own height; in a swing the lift-off height until the point
    has risen above the touch-down height, then the touch-down height (a step up does not
    put the rising foot into the platform's plane; a step down lands on the lower ground);
    in a swing without touch-down in the data the lift-off height, or the point's lowest
    height if it descends below it (a step down beyond the data). A swing whose lift-off
    lies before the data takes the point's lowest height in that swing as its lift-off
    height; a foot never in contact has the ground at its lowest height."""
    z = np.asarray(z_contact_m, dtype=float)
    c = np.asarray(in_contact, dtype=bool)
    n = z.shape[0]
    ground = z.copy()
    if not c.any():
        ground[:] = float(z.min()) if n else 0.0
        return ground
    k = 0
    while k < n:
        if c[k]:
            k += 1
            continue
        k_end = k
        while k_end < n and not c[k_end]:
            k_end += 1  # the swing is samples k .. k_end - 1
        seg = z[k:k_end]
        lift = float(z[k - 1]) if k > 0 else float(seg.min())
        if k_end >= n:  # no touch-down in the data: not above the point's lowest height
            ground[k:k_end] = min(lift, float(seg.min()))
        else:
            land = float(z[k_end])
            cleared = np.maximum.accumulate(seg) >= land - 1e-9
            ground[k:k_end] = np.where(cleared, land, lift)
        k = k_end
    return ground
