"""The safe regions of the next foothold, computed once before each physical step
(paper 6.1, 6.2, 6.4): invalid area around the stance foot, then Algorithm 1 seeded at the
ideal foothold."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
import logging
import math
import time

from numba import njit
import numpy as np

from lola.geometry.ground import (
    InvalidArea,
    invalid_area_from_kernel,
    invalid_area_kernel_args,
    log_unshadowed,
)
from lola.geometry.ground_kernels import (
    edges_Ab,
    invalid_area_kernel,
    margin_box,
    not_contained,
    obstacles_kernel,
    transform_vertices,
)
from lola.geometry.polygon import ConvexPolygon, hull_ccw
from lola.geometry.region_search import regions_all
from lola.geometry.safe_regions import (
    FIRST_SEED_TOL_M,
    MAX_GRID_SEEDS,
    MIN_REGION_AREA_M2,
    REFINE_OFFSET_M,
    PackedRegions,
    checked_point,
    regions_checked,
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
    kinematic pieces, obstacles, enlarged; recomputed from the same inputs) are built on
    first access (for plots, the overlay and the exact mode), not in the timed
    computation.
    """

    step_index: int
    foot: str
    x_id: np.ndarray
    stance_xy: np.ndarray
    stance_yaw_rad: float
    foot_yaw_rad: float
    packed: PackedRegions | None
    #: the invalid-area kernel's arguments and (cx, cy, foot yaw), for :attr:`invalid`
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
        args, cx, cy, fyaw = self._invalid_source
        return invalid_area_from_kernel(invalid_area_kernel(*args), cx, cy, fyaw, log=False)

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
    first = None if x_id is None else checked_point(x_id, "first_seed")
    rA, rb = ia.reachable_Ab
    data, counts, props = regions_checked(ia.reachable_vertices, rA, rb,
                                           ia.packed_obstacles(), first,
                                           float(seed_spacing_m), bool(refine))
    if len(counts) == 0:
        return None
    return PackedRegions._from_data(data, counts, props)


@njit(cache=True, nogil=True)
def _next_foothold_kernel(local, cx, cy, yaw, mirror, search_in, margin, P, radii, group, h,
                          n_circle, foot, foot_yaw, first, has_first, spacing, refine):
    """``safe_regions_packed(invalid_area(...), first)`` in one kernel, without the parts
    of the invalid area that Algorithm 1 on the reachable polygon does not need (the
    kinematic pieces, the raw polygons, the packing): the reachable polygon, the kept
    foot-enlarged obstacles (as in ``invalid_area_kernel``) without those contained in
    another (as ``InvalidArea.packed_obstacles``), then ``regions_all``. Returns those
    outputs (data, counts, props, status, n_grid) and the number of kept large obstacles
    whose shadow was left out."""
    c = math.cos(yaw)
    s = math.sin(yaw)
    reach = transform_vertices(local, c, s, mirror, cx, cy)
    search = margin_box(reach, margin) if search_in.shape[0] == 0 else search_in
    fc = math.cos(foot_yaw)
    fs = math.sin(foot_yaw)
    neg = np.empty_like(foot)
    for i in range(foot.shape[0]):
        neg[i, 0] = -(fc * foot[i, 0] - fs * foot[i, 1])
        neg[i, 1] = -(fs * foot[i, 0] + fc * foot[i, 1])
    neg_foot = np.empty((foot.shape[0] + 1, 2))
    nf = hull_ccw(neg, foot.shape[0], neg_foot)
    neg_foot = neg_foot[:nf]
    _, _, enl, enl_n, keep, status, _, _, _ = obstacles_kernel(
        P, radii, group, h, n_circle, cx, cy, search, neg_foot, reach)
    K = 0
    N = 3
    n_unshadowed = 0
    for o in range(keep.shape[0]):
        if keep[o]:
            K += 1
            N = max(N, enl_n[o])
            if status[o] != 0:
                n_unshadowed += 1
    V = np.zeros((K, N, 2))
    A = np.zeros((K, N, 2))
    b = np.zeros((K, N))
    n = np.zeros(K, dtype=np.int64)
    q = 0
    for o in range(keep.shape[0]):
        if keep[o]:
            m = enl_n[o]
            V[q, :m] = enl[o, :m]
            n[q] = m
            for i in range(m):
                j = i + 1 if i + 1 < m else 0
                ax = V[q, j, 1] - V[q, i, 1]
                ay = V[q, i, 0] - V[q, j, 0]
                L = math.sqrt(ax * ax + ay * ay)
                A[q, i, 0] = ax / L
                A[q, i, 1] = ay / L
                b[q, i] = A[q, i, 0] * V[q, i, 0] + A[q, i, 1] * V[q, i, 1]
            q += 1
    if K > 1:
        inner = not_contained(V, A, b, n)
        m = 0
        for i in range(K):
            if inner[i]:
                V[m] = V[i]
                A[m] = A[i]
                b[m] = b[i]
                n[m] = n[i]
                m += 1
        V = V[:m]
        A = A[:m]
        b = b[:m]
        n = n[:m]
    rA, rb = edges_Ab(reach, reach.shape[0])
    data, counts, props, st, n_grid = regions_all(
        first, has_first, reach, rA, rb, V, A, b, n, spacing, refine, REFINE_OFFSET_M,
        MIN_REGION_AREA_M2, FIRST_SEED_TOL_M, MAX_GRID_SEEDS)
    return data, counts, props, st, n_grid, n_unshadowed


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
    x_id = np.array(x_id, dtype=float)
    args, (cx, cy, fyaw) = invalid_area_kernel_args(stance_xy, stance_yaw_rad, foot, foot_yaw_rad,
                                              obstacle_ssvs, **invalid_options)
    if not (isinstance(seed_spacing_m, (int, float)) and math.isfinite(seed_spacing_m)
            and seed_spacing_m > 0.0):
        raise ValueError(f"seed_spacing must be a positive finite number, got {seed_spacing_m}")
    try:
        first = checked_point(x_id, "first_seed")
        bad_first = None
    except ValueError as err:
        first, bad_first = _NO_SEED, str(err)
    data, counts, props, status, n_grid, n_unshadowed = _next_foothold_kernel(
        *args, first, bad_first is None, float(seed_spacing_m), True)
    if n_unshadowed:
        log_unshadowed(invalid_area_kernel(*args), cx, cy)
    if status == 2:
        raise ValueError(f"seed_spacing {seed_spacing_m} m gives {n_grid} grid seeds over the "
                         f"search area (limit {MAX_GRID_SEEDS})")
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
    return SafeRegions(step_index, foot, x_id, np.array(stance_xy, dtype=float),
                       float(stance_yaw_rad), float(foot_yaw_rad), packed,
                       (args, cx, cy, fyaw), dt_us, cpu_us)


_NO_SEED = np.zeros(2)
