"""Three-mass model of LOLA for ideal motion planning (paper 3.2, Buschmann 2010).

The robot is reduced to three point masses: the upper body ``m_b`` (everything that
moves with the trunk) and one point mass ``m_f`` per leg that moves rigidly with the
foot's sole frame, at ``foot_mass_height_m`` above the sole origin (the feet stay flat,
so this offset is vertical in W).

Lumping (:data:`LEG_LUMP_FRACTIONS`): each leg segment of
``lola.robot.parameters.SEGMENT_MASSES_KG`` is split between the upper body and the
foot point mass by the fraction of the foot's motion it follows. The hip links move
with the pelvis (0); the thigh rotates about the hip and carries the knee, so half of
it is lumped at the hip and half at the knee, and the knee's share moves with the
foot (0.5); the shank, foot and toe move with the foot (1). With LOLA's numbers this
gives m_f = 0.5 * 6 + 3 + 1.6 + 0.4 = 8.0 kg per leg and m_b = 60 - 2 * 8 = 44 kg.
Everything not lumped at the feet (trunk, pelvis, arms, head, the rest of the legs)
is the upper-body mass.

ZMP of the model on the horizontal plane at height ``z_p`` (W, metres), with
``g = 9.81 m/s^2``:

    zmp_x = sum_i m_i (x_i (z_i'' + g) - (z_i - z_p) x_i'') / sum_i m_i (z_i'' + g)

and the same for y. With the foot trajectories known, this is linear in the
upper-body state ``(x_b, x_b', x_b'')``: ``zmp = c0 x_b + c2 x_b'' + d`` where ``d``
is the feet's contribution. :func:`track_zmp_lq` solves for the upper-body
trajectory whose model ZMP follows a reference over a whole horizon (preview
control with the whole horizon as preview, Kajita 2003, as a finite-horizon LQ
problem on the jerk).
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np
from numba import njit

from lola.robot import parameters as lp

GRAVITY_M_PER_S2 = 9.81

#: Share of each leg segment's mass that is lumped at the foot point mass (the rest
#: goes to the upper-body mass); see the module docstring.
LEG_LUMP_FRACTIONS: dict[str, float] = {
    "hip_links": 0.0,
    "thigh": 0.5,
    "shank": 1.0,
    "foot": 1.0,
    "toe": 1.0,
}

#: Segments of SEGMENT_MASSES_KG that exist once per leg or per arm (so twice).
_PER_SIDE_SEGMENTS = ("hip_links", "thigh", "shank", "foot", "toe", "upper_arm", "forearm")


def total_mass_kg(segment_masses_kg: dict[str, float] | None = None) -> float:
    """Whole-robot mass (kg) from the segment table (per-leg/arm segments counted twice)."""
    masses = lp.SEGMENT_MASSES_KG if segment_masses_kg is None else segment_masses_kg
    return float(sum(m * (2.0 if k in _PER_SIDE_SEGMENTS else 1.0) for k, m in masses.items()))


@dataclass(frozen=True)
class ThreeMassModel:
    """Masses and geometry of the three-mass model.

    upper_body_mass_kg: m_b. foot_mass_kg: m_f, one per foot. foot_mass_height_m: height of
    each foot point mass above its sole origin (along W z; feet are flat).
    """

    upper_body_mass_kg: float
    foot_mass_kg: float
    foot_mass_height_m: float = lp.ANKLE_HEIGHT_M

    def __post_init__(self) -> None:
        vals = (self.upper_body_mass_kg, self.foot_mass_kg, self.foot_mass_height_m)
        if not all(math.isfinite(v) for v in vals):
            raise ValueError(f"ThreeMassModel: non-finite value in {vals}")
        if self.upper_body_mass_kg <= 0.0 or self.foot_mass_kg < 0.0:
            raise ValueError(
                "ThreeMassModel: need upper_body_mass_kg > 0 and foot_mass_kg >= 0, got "
                f"{self.upper_body_mass_kg}, {self.foot_mass_kg}"
            )

    @property
    def total_mass_kg(self) -> float:
        """m_b + 2 m_f (kg)."""
        return self.upper_body_mass_kg + 2.0 * self.foot_mass_kg

    @classmethod
    def from_robot_parameters(
        cls,
        lump_fractions: dict[str, float] | None = None,
        foot_mass_height_m: float = lp.ANKLE_HEIGHT_M,
        segment_masses_kg: dict[str, float] | None = None,
    ) -> "ThreeMassModel":
        """Lump LOLA's segment masses (lola.robot.parameters) into three point masses.

        lump_fractions: per leg segment, the share lumped at the foot (default
        :data:`LEG_LUMP_FRACTIONS`); segments not named are fully upper body.
        """
        masses = lp.SEGMENT_MASSES_KG if segment_masses_kg is None else segment_masses_kg
        fractions = LEG_LUMP_FRACTIONS if lump_fractions is None else lump_fractions
        for name, frac in fractions.items():
            if name not in masses:
                raise ValueError(f"ThreeMassModel: unknown leg segment {name!r}")
            if not 0.0 <= frac <= 1.0:
                raise ValueError(f"ThreeMassModel: lump fraction of {name!r} must be in [0, 1]")
        m_foot = float(sum(masses[name] * frac for name, frac in fractions.items()))
        m_total = total_mass_kg(masses)
        return cls(m_total - 2.0 * m_foot, m_foot, foot_mass_height_m)

    def upper_body_height_offset_m(self, com_height_m: float) -> float:
        """Height (m) of the upper-body mass above the ground for which the whole-robot CoM
        is at ``com_height_m`` when both feet stand on that ground."""
        m = self.total_mass_kg
        return (m * com_height_m - 2.0 * self.foot_mass_kg * self.foot_mass_height_m) / (
            self.upper_body_mass_kg
        )


def three_mass_zmp(
    model: ThreeMassModel,
    p_b: np.ndarray,
    a_b: np.ndarray,
    p_f: tuple[np.ndarray, np.ndarray],
    a_f: tuple[np.ndarray, np.ndarray],
    z_plane_m: np.ndarray | float = 0.0,
) -> np.ndarray:
    """ZMP (n, 2) in W of the three-mass model on the plane z = z_plane_m.

    p_b, a_b: (n, 3) upper-body mass position and acceleration. p_f, a_f: per foot
    point mass, (n, 3) position and acceleration (point masses, not sole frames).
    """
    g = GRAVITY_M_PER_S2
    zp = np.asarray(z_plane_m, dtype=float)
    bodies = [(model.upper_body_mass_kg, p_b, a_b)] + [
        (model.foot_mass_kg, p, a) for p, a in zip(p_f, a_f)
    ]
    num = np.zeros((len(p_b), 2))
    den = np.zeros(len(p_b))
    for m, p, a in bodies:
        fz = m * (a[:, 2] + g)
        num += p[:, :2] * fz[:, None] - (m * (p[:, 2] - zp))[:, None] * a[:, :2]
        den += fz
    return num / den[:, None]


@njit(cache=True, nogil=True)
def _track_zmp_lq_kernel(c0, c2, ref, dt, q_zmp, r_jerk, w_final, s_final, s_init, free_a0):
    """Finite-horizon LQ tracking of y_i = c0_i x_i + c2_i a_i to ref_i (two axes).

    State s = (x, v, a) per axis, input: jerk held over dt (exact discretisation).
    Cost: sum_i q (y_i - ref_i)^2 + r u_i^2 + (s_N - s_final)' W (s_N - s_final).
    Value function V_i(s) = s'P_i s - 2 p_i's + const. Returns states (N+1, 3, 2) and
    jerks (N, 2). Written with explicit loops (numba's matmul needs scipy's BLAS).
    """
    n = c0.shape[0] - 1
    A = np.array([[1.0, dt, 0.5 * dt * dt], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])
    B = np.array([dt * dt * dt / 6.0, 0.5 * dt * dt, dt])
    K = np.zeros((n, 3))
    g = np.zeros(n)
    pv = np.zeros((n + 1, 3, 2))
    P = np.zeros((3, 3))
    C = np.zeros(3)
    PB = np.zeros(3)
    PA = np.zeros((3, 3))
    M = np.zeros((3, 3))  # A - B K
    AtP = np.zeros((3, 3))
    Pn = np.zeros((3, 3))
    C[0] = c0[n]
    C[2] = c2[n]
    for a in range(3):
        for b in range(3):
            P[a, b] = q_zmp * C[a] * C[b]
        P[a, a] += w_final[a]
        for ax in range(2):
            pv[n, a, ax] = q_zmp * C[a] * ref[n, ax] + w_final[a] * s_final[a, ax]
    for i in range(n - 1, -1, -1):
        denom = r_jerk
        for a in range(3):
            acc = 0.0
            for b in range(3):
                acc += P[a, b] * B[b]
            PB[a] = acc
            denom += B[a] * acc
        for a in range(3):
            for b in range(3):
                acc = 0.0
                for c in range(3):
                    acc += P[a, c] * A[c, b]
                PA[a, b] = acc
        for b in range(3):
            acc = 0.0
            for a in range(3):
                acc += PB[a] * A[a, b]  # (B'PA)_b
            K[i, b] = acc / denom
        g[i] = 1.0 / denom
        for a in range(3):
            for b in range(3):
                M[a, b] = A[a, b] - B[a] * K[i, b]
        for a in range(3):
            for b in range(3):
                acc = 0.0
                for c in range(3):
                    acc += A[c, a] * P[c, b]
                AtP[a, b] = acc
        C[0] = c0[i]
        C[2] = c2[i]
        for a in range(3):
            for b in range(3):
                acc = 0.0
                for c in range(3):
                    acc += AtP[a, c] * M[c, b]
                Pn[a, b] = acc + q_zmp * C[a] * C[b]
        for a in range(3):
            for b in range(3):
                P[a, b] = 0.5 * (Pn[a, b] + Pn[b, a])
        for ax in range(2):
            for a in range(3):
                acc = 0.0
                for c in range(3):
                    acc += M[c, a] * pv[i + 1, c, ax]
                pv[i, a, ax] = acc + q_zmp * C[a] * ref[i, ax]
    states = np.zeros((n + 1, 3, 2))
    jerks = np.zeros((n, 2))
    s = np.zeros(3)
    s_next = np.zeros(3)
    for ax in range(2):
        for a in range(3):
            s[a] = s_init[a, ax]
        if free_a0:
            # minimise V_0(s) = s'P_0 s - 2 p_0's over the initial acceleration
            s[2] = (pv[0, 2, ax] - P[2, 0] * s[0] - P[2, 1] * s[1]) / P[2, 2]
        for a in range(3):
            states[0, a, ax] = s[a]
        for i in range(n):
            u = 0.0
            bp = 0.0
            for a in range(3):
                u -= K[i, a] * s[a]
                bp += B[a] * pv[i + 1, a, ax]
            u += g[i] * bp
            jerks[i, ax] = u
            for a in range(3):
                acc = B[a] * u
                for b in range(3):
                    acc += A[a, b] * s[b]
                s_next[a] = acc
            for a in range(3):
                s[a] = s_next[a]
                states[i + 1, a, ax] = s[a]
    return states, jerks


def track_zmp_lq(
    c0: np.ndarray,
    c2: np.ndarray,
    ref: np.ndarray,
    dt_s: float,
    s_init: np.ndarray,
    s_final: np.ndarray,
    *,
    free_initial_acceleration: bool = False,
    zmp_weight: float = 1.0,
    jerk_weight: float = 1e-8,
    final_weights: tuple[float, float, float] = (1e6, 1e6, 1e4),
) -> tuple[np.ndarray, np.ndarray]:
    """Upper-body horizontal trajectory whose model ZMP ``c0 x + c2 x''`` follows ``ref``.

    c0, c2: (N+1,) coefficients of the ZMP in the upper-body position (1) and
    acceleration (s^2) at each grid point. ref: (N+1, 2) ZMP target (m) minus the
    feet's contribution. s_init, s_final: (3, 2) initial and desired final state
    (position m, velocity m/s, acceleration m/s^2; columns x, y). With
    free_initial_acceleration the initial acceleration is chosen optimally instead.
    Returns states (N+1, 3, 2) and piecewise-constant jerks (N, 2) in m/s^3.
    """
    c0 = np.ascontiguousarray(c0, dtype=float)
    c2 = np.ascontiguousarray(c2, dtype=float)
    ref = np.ascontiguousarray(ref, dtype=float)
    if c0.ndim != 1 or c0.shape != c2.shape or ref.shape != (c0.shape[0], 2) or len(c0) < 2:
        raise ValueError("track_zmp_lq: need c0, c2 of shape (N+1,) and ref (N+1, 2), N >= 1")
    if not (dt_s > 0.0 and zmp_weight > 0.0 and jerk_weight > 0.0):
        raise ValueError("track_zmp_lq: dt_s, zmp_weight and jerk_weight must be positive")
    s_init = np.ascontiguousarray(s_init, dtype=float).reshape(3, 2)
    s_final = np.ascontiguousarray(s_final, dtype=float).reshape(3, 2)
    for name, arr in (("c0", c0), ("c2", c2), ("ref", ref), ("s_init", s_init),
                      ("s_final", s_final)):
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"track_zmp_lq: {name} contains NaN or inf")
    w = np.asarray(final_weights, dtype=float)
    return _track_zmp_lq_kernel(
        c0, c2, ref, float(dt_s), float(zmp_weight), float(jerk_weight), w, s_final, s_init,
        bool(free_initial_acceleration),
    )
