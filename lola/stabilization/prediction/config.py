"""Parameters of the prediction models (:class:`PredictionModelConfig`) and the sole
contact's identified stiffness and damping."""

from __future__ import annotations

from dataclasses import dataclass
import functools
import logging
import math

from lola.planning.three_mass import GRAVITY_M_PER_S2
from lola.robot import parameters as lp

logger = logging.getLogger(__name__)

__all__ = [
    "PredictionModelConfig",
    "default_sole_contact",
]


INTEGRATORS = {"rk4": 0, "semi_implicit_euler": 1}


@functools.lru_cache(maxsize=1)
def default_sole_contact() -> tuple[float, float]:
    """(k_c [N/m], d_c [N s/m]) per foot: identified values from
    ``lola.robot.model.sole_contact_parameters`` when available, else the estimate in ``lola.robot.parameters``.
    Read once per process (``default_sole_contact.cache_clear()`` to re-read)."""
    try:
        from lola.robot.model import sole_contact_parameters

        sc = sole_contact_parameters()
        return float(sc.stiffness_N_per_m), float(sc.damping_Ns_per_m)
    except Exception as err:  # pydrake missing or the model module broken: log and fall back
        logger.warning("sole contact parameters unavailable (%s); using the estimate", err)
        return lp.SOLE_STIFFNESS_N_PER_M_ESTIMATE, lp.SOLE_DAMPING_NS_PER_M_ESTIMATE


@dataclass(frozen=True)
class PredictionModelConfig:
    """Parameters of the prediction models (planar x, planar y, spatial).

    sole_stiffness_N_per_m, sole_damping_Ns_per_m: k_c, d_c per foot (None: from
    :func:`default_sole_contact`). stabilizer_kp_Nm_per_rad, stabilizer_kd_Nms_per_rad,
    stabilizer_max_torque_Nm: the saturated PD T_s modelling contact force control, per
    direction (x, y). dt_s: integration step [s] (RK4 at 5 ms gives the same optimal ΔL as
    at 1 ms within about 1 mm on the synthetic walking cases, at a fifth of the cost; the
    contact mode, about 90-130 rad/s with k_c = 5e5 N/m, stays well inside RK4's
    stability limit 2.8 / dt). integrator: "rk4" or
    "semi_implicit_euler". gravity_m_per_s2: g. bilateral_contacts: contacts pull as well
    as push and act without penetration (tests only).
    landing_compensation: weights (x, y) of the contact force control's landing
    compensation (:class:`lola.control.contact_force_control.ContactForceControlConfig`;
    0 = off): a swinging foot's target is rotated about the stance foot by the negative
    inclination so that it lands flat and where planned on the tilted robot; the model
    rotates the swing foot's points likewise (see :func:`landing_compensation_angles`).
    landing_leak_time_constant_s: after touch-down that rotation decays with this time
    constant (the controller's leak). landing_max_rotation_rad: the controller's
    saturation of that rotation (the rotation follows the inclination extrapolated with
    its rate over the horizon, as the controller tracks the current inclination until
    touch-down).
    """

    sole_stiffness_N_per_m: float | None = None
    sole_damping_Ns_per_m: float | None = None
    stabilizer_kp_Nm_per_rad: tuple[float, float] = (2000.0, 2000.0)
    stabilizer_kd_Nms_per_rad: tuple[float, float] = (200.0, 200.0)
    stabilizer_max_torque_Nm: tuple[float, float] = (60.0, 40.0)
    dt_s: float = 0.005
    integrator: str = "rk4"
    gravity_m_per_s2: float = GRAVITY_M_PER_S2
    bilateral_contacts: bool = False
    landing_compensation: tuple[float, float] = (0.0, 0.0)
    landing_leak_time_constant_s: float = 0.5
    landing_max_rotation_rad: float = 0.35

    def __post_init__(self) -> None:
        if self.integrator not in INTEGRATORS:
            raise ValueError(f"integrator must be one of {list(INTEGRATORS)}, got "
                             f"{self.integrator!r}")
        if not (self.dt_s > 0.0 and math.isfinite(self.dt_s)):
            raise ValueError(f"dt_s must be positive, got {self.dt_s}")
        for name in ("stabilizer_kp_Nm_per_rad", "stabilizer_kd_Nms_per_rad",
                     "stabilizer_max_torque_Nm"):
            v = getattr(self, name)
            if len(v) != 2 or not all(math.isfinite(x) and x >= 0.0 for x in v):
                raise ValueError(f"{name} must be two finite non-negative numbers, got {v}")
        if len(self.landing_compensation) != 2 or not all(
                math.isfinite(w) and w >= 0.0 for w in self.landing_compensation):
            raise ValueError("landing_compensation must be two finite non-negative weights, "
                             f"got {self.landing_compensation}")
        if not (self.landing_leak_time_constant_s > 0.0):
            raise ValueError("landing_leak_time_constant_s must be positive")
        if not (self.landing_max_rotation_rad > 0.0):
            raise ValueError("landing_max_rotation_rad must be positive")
        for name in ("sole_stiffness_N_per_m", "sole_damping_Ns_per_m"):
            v = getattr(self, name)
            if v is not None and not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f"{name} must be finite and >= 0, got {v}")

    def contact(self) -> tuple[float, float]:
        """(k_c, d_c) per foot."""
        k, d = self.sole_stiffness_N_per_m, self.sole_damping_Ns_per_m
        if k is None or d is None:
            k0, d0 = default_sole_contact()
            k = k0 if k is None else k
            d = d0 if d is None else d
        return float(k), float(d)
