"""The safe regions of the next foothold, computed once before each physical step
(paper 6.1, 6.2, 6.4): invalid area around the stance foot, then Algorithm 1 seeded at the
ideal foothold."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
import logging
import math
import time

import numpy as np
from numba import njit

from lola.geometry.ground import (
    InvalidArea,
    _edges_Ab,
    _invalid_area_args,
    _invalid_area_kernel,
    _invalid_area_result,
    _log_unshadowed,
    _obstacles_only,
)
from lola.geometry.polygon import ConvexPolygon
from lola.geometry.safe_regions import (
    _FIRST_SEED_TOL_M,
    _MAX_GRID_SEEDS,
    MIN_REGION_AREA_M2,
    REFINE_OFFSET_M,
    PackedRegions,
    _check_point,
    _regions_all,
    _regions_checked,
)

_log = logging.getLogger(__name__)


@dataclass(frozen=True)
class SafeRegions:
    """The safe regions C_V of one step's foothold (world ground plane, m).

    step_index: global step index. foot: the foot placed. x_id: ideal foothold (2,).
    stance_xy, stance_yaw_rad: the stance foot they were computed around.
    packed: the regions packed for closest-point queries (None: no valid foothold; keep
    the ideal one); what the real-time adaptation uses.
    compute_time_us, compute_cpu_time_us: wall and CPU time of invalid area plus Algorithm 1.
    ``regions`` (ConvexPolygon tuple) and ``invalid`` (the InvalidArea: search area,
    kinematic pieces, obstacles, enlarged) are built from the kernel's arrays on first
    access (for plots, the overlay and the exact mode), not in the timed computation.
    """

    step_index: int
    foot: str
    x_id: np.ndarray
    stance_xy: np.ndarray
    stance_yaw_rad: float
    foot_yaw_rad: float
    packed: PackedRegions | None
    #: the kernel's invalid-area outputs and (cx, cy, foot yaw, reachable (A, b)), for
    #: :attr:`invalid`
    _invalid_source: tuple = field(repr=False, compare=False)
    compute_time_us: float
    compute_cpu_time_us: float = 0.0

    @property
    def regions(self) -> tuple[ConvexPolygon, ...]:
        """The convex valid regions (empty: no valid foothold)."""
        return () if self.packed is None else self.packed.regions

    @cached_property
    def invalid(self) -> InvalidArea:
        """The invalid area the regions avoid."""
        out, cx, cy, fyaw, reachable_Ab = self._invalid_source
        return _invalid_area_result(out, cx, cy, fyaw, reachable_Ab=reachable_Ab, log=False)

    def __copy__(self):
        return self

    def __deepcopy__(self, memo):
        return self  # immutable; shared as a Drake abstract value


def safe_regions_packed(ia: InvalidArea, x_id, seed_spacing_m: float = 0.02,
                        refine: bool = True) -> PackedRegions | None:
    """Algorithm 1 on an invalid area, the fast way: the reachable polygon is the domain
    and only the (not contained) enlarged obstacles are invalid polygons. The valid area
    is the same as the search area minus all of ``ia`` (kinematic pieces included), with
    fewer boundaries to test. None if there is no valid region. Same result and errors as
    ``find_convex_regions_packed(ia.reachable, ia.packed_obstacles(), x_id, ...)``, without
    re-checking the kernel-made arrays of ``ia``."""
    if not (isinstance(seed_spacing_m, (int, float)) and math.isfinite(seed_spacing_m)
            and seed_spacing_m > 0.0):
        raise ValueError(f"seed_spacing must be a positive finite number, got {seed_spacing_m}")
    first = None if x_id is None else _check_point(x_id, "first_seed")
    rA, rb = ia.reachable_Ab
    data, counts, props = _regions_checked(ia.reachable_vertices, rA, rb,
                                           ia.packed_obstacles(), first,
                                           float(seed_spacing_m), bool(refine))
    if len(counts) == 0:
        return None
    return PackedRegions._from_data(data, counts, props)


@njit(cache=True)
def _next_foothold_kernel(local, cx, cy, yaw, mirror, search_in, margin, P, radii, group, h,
                          n_circle, foot, foot_yaw, first, has_first, spacing, refine):
    """invalid_area and safe_regions_packed in one kernel (one call from Python): the
    outputs of ``_invalid_area_kernel``, the reachable polygon's normals and offsets, and
    those of ``_regions_all`` on the reachable polygon and the enlarged obstacles."""
    reach, search, V, A, b, raw, ints, n_kin = _invalid_area_kernel(
        local, cx, cy, yaw, mirror, search_in, margin, P, radii, group, h, n_circle, foot,
        foot_yaw)
    rA, rb = _edges_Ab(reach, reach.shape[0])
    oV, oA, ob, on = _obstacles_only(V, A, b, ints[: V.shape[0]], n_kin, True)
    data, counts, props, status, n_grid = _regions_all(
        first, has_first, reach, rA, rb, oV, oA, ob, on, spacing, refine, REFINE_OFFSET_M,
        MIN_REGION_AREA_M2, _FIRST_SEED_TOL_M, _MAX_GRID_SEEDS)
    return (reach, search, V, A, b, raw, ints, n_kin, rA, rb, data, counts, props, status,
            n_grid)


def compute_safe_regions(step_index: int, foot: str, x_id, foot_yaw_rad: float, stance_xy,
                         stance_yaw_rad: float, obstacle_ssvs,
                         seed_spacing_m: float = 0.02, **invalid_options) -> SafeRegions:
    """Invalid area and safe regions for placing ``foot`` near ``x_id`` from the stance
    foot at ``stance_xy``/``stance_yaw_rad``: ``invalid_area`` then ``safe_regions_packed``
    (the same results, computed in one kernel). ``obstacle_ssvs``: the environment model
    E, its ``packed()`` SSVs (convex obstacles such as boxes then give one polygon each) or
    a plain SSV list (one polygon per SSV); see ``lola.geometry.ground.invalid_area``. A
    first seed that is not valid (the ideal foothold inside an obstacle or out of reach)
    falls back to grid seeds, logged."""
    t0 = time.perf_counter()
    c0 = time.thread_time()
    x_id = np.asarray(x_id, dtype=float)
    args, (cx, cy, fyaw) = _invalid_area_args(stance_xy, stance_yaw_rad, foot, foot_yaw_rad,
                                              obstacle_ssvs, **invalid_options)
    if not (isinstance(seed_spacing_m, (int, float)) and math.isfinite(seed_spacing_m)
            and seed_spacing_m > 0.0):
        raise ValueError(f"seed_spacing must be a positive finite number, got {seed_spacing_m}")
    try:
        first = _check_point(x_id, "first_seed")
        bad_first = None
    except ValueError as err:
        first, bad_first = _NO_SEED, str(err)
    out = _next_foothold_kernel(*args, first, bad_first is None, float(seed_spacing_m), True)
    _log_unshadowed(out[:8], cx, cy)
    data, counts, props, status, n_grid = out[10:]
    if status == 2:
        raise ValueError(f"seed_spacing {seed_spacing_m} m gives {n_grid} grid seeds over the "
                         f"search area (limit {_MAX_GRID_SEEDS})")
    if status == 1 and len(counts) > 0:
        bad_first = "it is outside the reachable area or inside an invalid polygon"
    if bad_first is not None:
        _log.warning("step %d: ideal foothold %s is not valid (%s); seeding on the grid "
                     "only", step_index, x_id.tolist(), bad_first)
    packed = PackedRegions._from_data(data, counts, props) if len(counts) else None
    if packed is None:
        _log.warning("step %d: no valid foothold in reach; the ideal foothold is kept",
                     step_index)
    dt_us = (time.perf_counter() - t0) * 1e6
    cpu_us = (time.thread_time() - c0) * 1e6
    return SafeRegions(step_index, foot, x_id.copy(), np.asarray(stance_xy, float).copy(),
                       float(stance_yaw_rad), float(foot_yaw_rad), packed,
                       (out[:8], cx, cy, fyaw, (out[8], out[9])), dt_us, cpu_us)


_NO_SEED = np.zeros(2)
