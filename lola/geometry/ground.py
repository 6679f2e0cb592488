"""Invalid area of the next foothold in the ground plane (paper 6.1, Fig. 8-11).

Everything here lives in the world ground plane (x, y in metres, z up is dropped). The
invalid area of the next foothold is a union of convex polygons (paper eq. 8):

1. **Kinematic limits** (6.1.1, Fig. 8): the reachable polygon, LOLA's seven inequalities
   (``REACHABLE_A``, ``REACHABLE_B`` in :mod:`lola.robot.parameters`) placed at the stance
   foot, and its complement inside the search area as one convex piece per reachable edge
   (:func:`kinematic_invalid_polygons`).
2. **Obstacles** (6.1.2, Fig. 9): every SSV of the environment projected to the ground as a
   convex polygon that contains the projection (:func:`ssv_ground_polygon`). An obstacle
   known to be convex (``Obstacle.convex`` of E, e.g. a box: 12 triangle SSVs) gives one
   polygon instead, the hull of its SSVs' polygons (the projection of a convex body is the
   hull of the projections of its parts), see :func:`invalid_area`.
3. **Large obstacles** (6.1.3, Fig. 10): an SSV taller than the step-over height also blocks
   the region behind it as seen from the stance foot; its polygon is enlarged to the convex
   "shadow" (:func:`enlarge_large_obstacle`), cut at the search area's bounding box grown
   by the foot's extent (so the next step changes nothing inside the search area).
4. **Foot geometry** (6.1.4, Fig. 11): every obstacle polygon is grown by the reflected foot
   outline at the planned foot yaw, so the foothold can be tested as one point
   (:func:`enlarge_by_foot`).

:func:`invalid_area` does all of it in one call (the safe-regions system calls it once per
step). The heavy lifting is in numba kernels (:mod:`lola.geometry.ground_kernels`) working
on vertex arrays (Minkowski sums by merging the edge sequences, O(n + k));
:class:`ConvexPolygon` objects are only built on demand (see :class:`InvalidArea`), because
building one costs far more than computing it.

Conventions: the foothold point is the origin of the foot frame (below the ankle, on the
sole, ``FOOT_OUTLINE_M``). Polygons are counter-clockwise. A swing side of ``"left"`` means
the left foot swings, so the stance foot is the right one and the reachable area lies on
the stance foot's +y side; ``"right"`` mirrors it to the stance foot's -y side.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
import logging
import math
from typing import Any, Iterable, Sequence

import numpy as np

from lola.geometry.ground_kernels import (
    KIND_CODES,
    bad_ssv,
    core_polygon,
    edges_Ab,
    invalid_area_kernel,
    kinematic_kernel,
    margin_box,
    minkowski_sum,
    obstacles_kernel,
    obstacles_only,
    shadow_polygon,
    transform_vertices,
)
from lola.geometry.polygon import (
    ConvexPolygon,
    clip_polygon,
    hull_ccw,
)
from lola.geometry.ssv import PackedSSVs
from lola.robot.parameters import FOOT_OUTLINE_M, REACHABLE_A, REACHABLE_B

logger = logging.getLogger(__name__)

__all__ = [
    "MAX_STEP_OVER_HEIGHT_M",
    "DEFAULT_N_CIRCLE",
    "GroundObstacle",
    "InvalidArea",
    "circumscribed_area_factor",
    "default_search_area",
    "enlarge_by_foot",
    "enlarge_large_obstacle",
    "foot_outline_world",
    "invalid_area",
    "kinematic_invalid_polygons",
    "obstacle_polygons",
    "reachable_polygon",
    "ssv_ground_polygon",
    "ssv_top_m",
]


#: Height [m] above the ground up to which an obstacle can be stepped over. An SSV whose
#: top (highest core point + radius) is higher is a *large obstacle* (paper 6.1.3).
#: Estimate (no published value, docs/robot.md); a parameter of every function that uses it.
MAX_STEP_OVER_HEIGHT_M = 0.15
#: Sides of the regular polygon circumscribed around each projected SSV disc.
DEFAULT_N_CIRCLE = 8
#: Default margin [m] of the search area around the reachable polygon's bounding box.
DEFAULT_SEARCH_MARGIN_M = 0.05


def _local_reachable_vertices() -> np.ndarray:
    """Vertices (ccw) of the reachable polygon in the stance-foot frame (x forward, y toward
    the swing side) from REACHABLE_A x <= REACHABLE_B."""
    box = np.array([[-10.0, -10.0], [10.0, -10.0], [10.0, 10.0], [-10.0, 10.0]])
    buf, n = clip_polygon(box, np.asarray(REACHABLE_A, float), np.asarray(REACHABLE_B, float), 16)
    hull = np.empty((n + 1, 2))
    m = hull_ccw(buf[:n].copy(), n, hull)
    if m < 3:
        raise ValueError("REACHABLE_A, REACHABLE_B define an empty or degenerate polygon")
    return hull[:m].copy()


_REACH_LOCAL = _local_reachable_vertices()
_REACH_LOCAL.setflags(write=False)


# ============================================================================ helpers
def _point2(x: Any, name: str) -> np.ndarray:
    p = np.asarray(x, dtype=float).reshape(-1)
    if p.shape[0] < 2 or p.shape[0] > 3 or not np.all(np.isfinite(p)):
        raise ValueError(f"{name} must be a finite (2,) point (or (3,), z dropped), got {x!r}")
    return p[:2]


def foot_outline_world(xy, yaw_rad: float, foot_outline=FOOT_OUTLINE_M) -> np.ndarray:
    """Foot outline (n, 2) in the world ground plane [m] for the foothold ``xy`` (foot frame
    origin, below the ankle) and the world foot yaw ``yaw_rad`` [rad]."""
    p = _point2(xy, "xy")
    yaw = float(yaw_rad)
    if not math.isfinite(yaw):
        raise ValueError(f"yaw_rad must be finite, got {yaw_rad}")
    c, s = math.cos(yaw), math.sin(yaw)
    R = np.array([[c, -s], [s, c]])
    return np.asarray(foot_outline, dtype=float) @ R.T + p


def _xy(x: Any, name: str) -> tuple[float, float]:
    """(x, y) of a point given as (2,) or (3,) (z dropped), checked finite."""
    try:
        n = len(x)
        px, py = float(x[0]), float(x[1])
    except (TypeError, ValueError, IndexError):
        raise ValueError(f"{name} must be a (2,) point, got {x!r}") from None
    if n not in (2, 3) or not (math.isfinite(px) and math.isfinite(py)):
        raise ValueError(f"{name} must be a finite (2,) point (or (3,), z dropped), got {x!r}")
    return px, py


def _foot_array(foot_outline: Any) -> np.ndarray:
    f = np.ascontiguousarray(foot_outline, dtype=float)
    if f.ndim != 2 or f.shape[1] != 2 or f.shape[0] < 1 or not np.all(np.isfinite(f)):
        raise ValueError(f"foot_outline must be a finite (m, 2) array, got shape {f.shape}")
    return f


_FOOT_DEFAULT = _foot_array(FOOT_OUTLINE_M)
_EMPTY_SEARCH = np.empty((0, 2))


def _finite_angle(a: float, name: str) -> float:
    a = float(a)
    if not math.isfinite(a):
        raise ValueError(f"{name} must be finite, got {a}")
    return a


def _rot(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s], [s, c]])


def _check_n_circle(n_circle: int) -> int:
    n = int(n_circle)
    if n != n_circle or n < 3:
        raise ValueError(f"n_circle must be an integer >= 3, got {n_circle!r}")
    return n


def _ssv_arrays(ssv: Any) -> tuple[np.ndarray, float, float]:
    """(core points (k, 3) [m], radius [m] (>= 0), top z [m])."""
    kind = getattr(ssv, "kind", None)
    if kind not in KIND_CODES:
        raise ValueError(f"SSV kind must be one of {sorted(KIND_CODES)}, got {kind!r}")
    pts = np.asarray(ssv.points_m, dtype=float)
    k = KIND_CODES[kind]
    if pts.shape != (k, 3):
        raise ValueError(f"a {kind} SSV needs points_m of shape ({k}, 3), got {pts.shape}")
    r = float(ssv.radius_m)
    if not (np.all(np.isfinite(pts)) and math.isfinite(r)) or r < 0.0:
        raise ValueError(f"SSV points_m/radius_m must be finite and radius >= 0, got r={r}")
    top = float(np.max(pts[:, 2])) + r
    return pts, r, top


def _neg_foot(foot_yaw_rad: float, foot_outline: Any) -> np.ndarray:
    """Reflected foot outline at the given yaw: the ccw hull of {-R(yaw) f} for f in the
    outline [m] (any vertex order in)."""
    f = _foot_array(foot_outline)
    neg = np.ascontiguousarray(-(f @ _rot(foot_yaw_rad).T))
    out = np.empty((len(neg) + 1, 2))
    m = hull_ccw(neg, len(neg), out)
    return np.ascontiguousarray(out[:m])


def _as_vertices(poly: Any, name: str) -> np.ndarray:
    if isinstance(poly, ConvexPolygon):
        return np.array(poly.vertices, dtype=float)  # writeable copy (one numba type)
    raise ValueError(f"{name} must be a ConvexPolygon, got {type(poly).__name__}")


def _polygon(v: np.ndarray) -> ConvexPolygon:
    """ConvexPolygon of vertices that the kernels made ccw, strictly convex, positive area."""
    v = np.ascontiguousarray(v)
    if _FROM_CLEAN is not None:
        A, b = edges_Ab(v, v.shape[0])
        return _FROM_CLEAN(v, A, b)
    return ConvexPolygon._from_ccw(v)


def _polygon_Ab(v: np.ndarray, A: np.ndarray, b: np.ndarray) -> ConvexPolygon:
    """ConvexPolygon of kernel output with its normals and offsets already computed."""
    if _FROM_CLEAN is not None:
        return _FROM_CLEAN(v, A, b)
    return ConvexPolygon._from_ccw(v)


# Fast trusted constructor of lola.geometry.polygon when present (skips the re-hull).
_FROM_CLEAN = getattr(ConvexPolygon, "_from_clean", None)


def circumscribed_area_factor(n_circle: int = DEFAULT_N_CIRCLE) -> float:
    """Bound on area(ground polygon) / area(exact ground projection) of an SSV:
    ``1 / cos(pi / n_circle)`` (1.0824 for 8 sides).

    Why: the projection of an SSV is K ⊕ D_r (K the projected core: point, segment or
    triangle; D_r the disc of the radius), our polygon is K ⊕ P with P the regular n-gon
    circumscribed around D_r. By Steiner's formula area(K ⊕ B) = area(K) + 2 V(K, B) +
    area(B) with the mixed area V monotone in B. P ⊂ D_r / cos(pi/n) gives
    V(K, P) <= V(K, D_r) / cos(pi/n), and area(P) = n r^2 tan(pi/n) <= pi r^2 / cos(pi/n).
    Hence area(K ⊕ P) <= area(K ⊕ D_r) / cos(pi/n). (For a sphere the factor is the smaller
    n tan(pi/n) / pi = 1.0548 for 8 sides.)"""
    n = _check_n_circle(n_circle)
    return 1.0 / math.cos(math.pi / n)


# ============================================================================ 6.1.1
def _reachable_vertices(stance_xy, stance_yaw_rad, swing_side) -> np.ndarray:
    c = _point2(stance_xy, "stance_xy")
    yaw = _finite_angle(stance_yaw_rad, "stance_yaw_rad")
    local = _REACH_LOCAL
    if swing_side not in ("left", "right"):
        raise ValueError(f"swing_side must be 'left' or 'right', got {swing_side!r}")
    return transform_vertices(local, math.cos(yaw), math.sin(yaw), swing_side == "right",
                              c[0], c[1])


def reachable_polygon(stance_xy, stance_yaw_rad: float, swing_side: str) -> ConvexPolygon:
    """Kinematically reachable area of the next foothold in the world ground plane [m]
    (paper Fig. 8): ``REACHABLE_A p <= REACHABLE_B`` with p the foothold in the stance-foot
    frame (origin ``stance_xy``, rotated by ``stance_yaw_rad``), x forward and y toward the
    swing side. ``swing_side`` "left": p_y along the stance foot's +y; "right": along -y."""
    return _polygon(_reachable_vertices(stance_xy, stance_yaw_rad, swing_side))


def default_search_area(reachable: ConvexPolygon,
                        margin_m: float = DEFAULT_SEARCH_MARGIN_M) -> ConvexPolygon:
    """Search area A (paper eq. 9): the axis-aligned bounding box of ``reachable`` grown by
    ``margin_m`` [m] on every side, in the world ground plane."""
    return _polygon(_search_box(_as_vertices(reachable, "reachable"), margin_m))


def _search_box(reach_v: np.ndarray, margin_m: float) -> np.ndarray:
    margin_m = float(margin_m)
    if not math.isfinite(margin_m) or margin_m < 0.0:
        raise ValueError(f"margin_m must be finite and >= 0, got {margin_m}")
    return margin_box(reach_v, margin_m)


def _kinematic_vertex_list(search_v: np.ndarray, reach_v: np.ndarray) -> list[np.ndarray]:
    out, cnt = kinematic_kernel(reach_v, search_v)
    return [out[i, : cnt[i]].copy() for i in range(len(cnt)) if cnt[i] >= 3]


def kinematic_invalid_polygons(search_area: ConvexPolygon,
                               reachable: ConvexPolygon) -> list[ConvexPolygon]:
    """The part of ``search_area`` outside ``reachable`` as convex polygons (paper eq. 10),
    at most one per reachable edge: piece i is the search area outside edge i and inside the
    cone from the reachable polygon's vertex mean through the edge's two vertices. The
    pieces and the reachable polygon tile the search area (shared boundaries only); empty
    pieces are left out."""
    return [_polygon(v) for v in _kinematic_vertex_list(
        _as_vertices(search_area, "search_area"), _as_vertices(reachable, "reachable"))]


# ============================================================================ 6.1.2
def ssv_top_m(ssv: Any) -> float:
    """Highest point of the SSV above the ground [m]: max core z + radius."""
    return _ssv_arrays(ssv)[2]


def ssv_ground_polygon(ssv: Any, n_circle: int = DEFAULT_N_CIRCLE) -> ConvexPolygon:
    """Convex polygon containing the ground projection of an SSV (paper Fig. 9) [m].

    ``ssv`` is any object with ``kind`` ("point", "line" or "triangle"), ``points_m``
    (k, 3) world-frame core points and ``radius_m``. The polygon is the convex hull of the
    regular ``n_circle``-gons (inradius = radius, so each contains its disc) around every
    projected core point: a circumscribed polygon for a sphere, a capsule-shaped hull for a
    line, a rounded triangle for a triangle. It equals K ⊕ P (projected core ⊕ n-gon) and
    its area exceeds the exact projection's by at most the factor
    :func:`circumscribed_area_factor` (1.082 for 8 sides). For a radius below
    MIN_SSV_RADIUS_M the polygon is the exact projection (the hull of the projected core
    points) if that has positive area, else the circumscribed polygon with the radius
    raised to MIN_SSV_RADIUS_M (a vertical segment or triangle, a point)."""
    n = _check_n_circle(n_circle)
    pts, r, _ = _ssv_arrays(ssv)
    core = np.ascontiguousarray(pts[:, :2])
    out = np.empty((len(core) + n + 1, 2))
    m = core_polygon(core, len(core), r, n, out)
    return _polygon(out[:m])


@dataclass(frozen=True, eq=False)
class GroundObstacle:
    """One SSV, or one convex obstacle (a group of SSVs), reduced to the ground (world
    ground plane, metres).

    index: position of the SSV (of a group: its first SSV) in the input sequence.
    polygon: ground polygon of the SSV (:func:`ssv_ground_polygon`); of a group the hull of
        its SSVs' ground polygons.
    top_m: highest point of the SSV (of the group's SSVs) [m].
    is_large: top_m > max_step_over_height_m (it blocks the region behind it).
    enlarged: polygon grown by the shadow (if large) and by the reflected foot: the
        footholds at the given foot yaw that are invalid because of this SSV.
    n_ssvs: number of SSVs merged into this polygon (1 unless a convex group).
    """

    index: int
    polygon: ConvexPolygon
    top_m: float
    is_large: bool
    enlarged: ConvexPolygon
    n_ssvs: int = 1


def _pack_ssvs(ssvs: Any, convex_groups: Any = None
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Core points padded to (N, 3, 3) (unused rows repeat the last used point), radii
    (N,) (checked finite, >= 0) and convex-group ids (N,) int64, from

    - a sequence of SSV-like objects (``kind``, ``points_m``, ``radius_m``): groups -1;
    - a :class:`lola.geometry.ssv.PackedSSVs` (anything with 3-D ``points_m`` and
      ``radius_m`` arrays, already padded that way): groups from its ``group`` array if it
      has one, else -1;
    - an environment model (anything with a ``packed()`` method returning such packed
      SSVs, e.g. :class:`lola.world.environment.EnvironmentModel`): its packed SSVs.

    ``convex_groups`` (N,) ints, if given, replaces the groups: SSVs that share an id >= 0
    are one convex obstacle (see :func:`invalid_area`)."""
    if not isinstance(ssvs, (list, tuple)) and callable(getattr(ssvs, "packed", None)):
        ssvs = ssvs.packed()
    if isinstance(ssvs, PackedSSVs) and (convex_groups is None or ssvs.group is None):
        # checked on construction (finite, radii >= 0, int64 groups): no copies, no checks
        n = len(ssvs)
        g = ssvs.group if convex_groups is None else None
        if g is None:
            g = (np.full(n, -1, dtype=np.int64) if convex_groups is None
                 else _groups(convex_groups, n))
        return ssvs.points_m, ssvs.radius_m, g
    pts = getattr(ssvs, "points_m", None)
    group = None
    if isinstance(pts, np.ndarray) and pts.ndim == 3:
        P = np.ascontiguousarray(pts, dtype=float)
        r = np.asarray(ssvs.radius_m, dtype=float).reshape(-1)
        if P.shape[1:] != (3, 3) or r.shape != (P.shape[0],):
            raise ValueError(f"packed SSVs need points (N, 3, 3) and radii (N,), got "
                             f"{P.shape} and {r.shape}")
        group = getattr(ssvs, "group", None)
    else:
        if not isinstance(ssvs, (list, tuple)):
            ssvs = list(ssvs)
        N = len(ssvs)
        P = np.empty((N, 3, 3))
        r = np.empty(N)
        for i, ssv in enumerate(ssvs):
            k = KIND_CODES.get(getattr(ssv, "kind", None))
            if k is None:
                raise ValueError(f"SSV {i}: kind must be one of {sorted(KIND_CODES)}, "
                                 f"got {getattr(ssv, 'kind', None)!r}")
            q = ssv.points_m
            if not isinstance(q, np.ndarray):
                q = np.asarray(q, dtype=float)
            if q.shape != (k, 3):
                raise ValueError(f"SSV {i}: a {ssv.kind} SSV needs points_m of shape ({k}, 3), "
                                 f"got {q.shape}")
            P[i, :k] = q
            P[i, k:] = q[k - 1]
            r[i] = ssv.radius_m
    bad = bad_ssv(P, r)
    if bad >= 0:
        raise ValueError(f"SSV {bad}: points_m/radius_m must be finite and radius >= 0")
    if convex_groups is not None:
        group = convex_groups
    if group is None:
        return P, r, np.full(P.shape[0], -1, dtype=np.int64)
    return P, r, _groups(group, P.shape[0])


def _groups(group: Any, n: int) -> np.ndarray:
    g = np.asarray(group)
    if g.shape != (n,) or not (np.issubdtype(g.dtype, np.integer) or g.size == 0):
        raise ValueError(f"convex_groups must be {n} integers (one per SSV), got "
                         f"shape {g.shape} dtype {g.dtype}")
    return np.ascontiguousarray(g, dtype=np.int64)


def _run_obstacles(ssvs, reach_v, search_v, stance_xy, foot_yaw_rad, n_circle,
                   max_step_over_height_m, foot_outline, convex_groups=None):
    """The kernel outputs per obstacle item (an SSV, or a convex group) + large flags."""
    n = _check_n_circle(n_circle)
    h = float(max_step_over_height_m)
    if not math.isfinite(h):
        raise ValueError(f"max_step_over_height_m must be finite, got {h}")
    s = _point2(stance_xy, "stance_xy")
    neg_foot = _neg_foot(_finite_angle(foot_yaw_rad, "foot_yaw_rad"), foot_outline)
    P, radii, group = _pack_ssvs(ssvs, convex_groups)
    raw, raw_n, enl, enl_n, keep, status, tops, first, count = obstacles_kernel(
        P, radii, group, h, n, s[0], s[1], search_v, neg_foot, reach_v)
    if status.any():
        for i in np.flatnonzero(status):
            logger.warning(
                "stance foot %s is inside the ground polygon of large obstacle SSV %d; "
                "its shadow is left out (only the obstacle itself is invalid)", s, first[i])
    return raw, raw_n, enl, enl_n, keep, tops, tops > h, first, count


def obstacle_polygons(ssvs: Iterable[Any], reachable: ConvexPolygon, stance_xy,
                      foot_yaw_rad: float, *, n_circle: int = DEFAULT_N_CIRCLE,
                      max_step_over_height_m: float = MAX_STEP_OVER_HEIGHT_M,
                      foot_outline=FOOT_OUTLINE_M,
                      search_area: ConvexPolygon | None = None,
                      convex_groups=None) -> list[GroundObstacle]:
    """Ground polygons of the SSVs that matter for the next foothold (paper 6.1.2-6.1.4);
    ``ssvs`` and ``convex_groups`` as in :func:`invalid_area` (a convex group is one
    polygon).

    An SSV is kept iff its final invalid polygon (the ground polygon, enlarged by the
    shadow if it is large, then by the reflected foot at ``foot_yaw_rad``) intersects
    ``reachable``: an obstacle just outside the reachable area still matters if the foot
    would overlap it, and a tall one between the stance foot and the reachable area still
    casts its shadow into it. Shadows are cut at the bounding box of ``search_area``
    (default: :func:`default_search_area` of ``reachable``) grown by the foot's extent
    and of the obstacle: inside the search area the foot-enlarged polygon is then the
    same as with the unbounded shadow."""
    reach_v = _as_vertices(reachable, "reachable")
    search_v = (_search_box(reach_v, DEFAULT_SEARCH_MARGIN_M) if search_area is None
                else _as_vertices(search_area, "search_area"))
    raw, raw_n, enl, enl_n, keep, tops, large, first, count = _run_obstacles(
        ssvs, reach_v, search_v, stance_xy, foot_yaw_rad, n_circle,
        max_step_over_height_m, foot_outline, convex_groups)
    return [
        GroundObstacle(int(first[i]), _polygon(raw[i, : raw_n[i]]), float(tops[i]),
                       bool(large[i]), _polygon(enl[i, : enl_n[i]]), int(count[i]))
        for i in np.flatnonzero(keep)
    ]


# ============================================================================ 6.1.3
def enlarge_large_obstacle(polygon: ConvexPolygon, stance_xy,
                           bound: ConvexPolygon) -> ConvexPolygon:
    """Large obstacle grown by the region it makes inaccessible (paper Fig. 10) [m].

    The inaccessible region behind the obstacle O seen from the stance foot s is
    S = {x : the segment [s, x] meets O}. S is convex and unbounded: the cone from s spanned
    by O (bounded by the rays from s through O's two tangent vertices) intersected with the
    inner half-planes of O's edges that face s. The result is S cut at the axis-aligned
    bounding box of ``bound`` (normally the search area) and O, computed exactly by
    clipping that box. It contains O and stays convex. If s is inside O, a warning is
    logged and O is returned unchanged."""
    v = _as_vertices(polygon, "polygon")
    s = _point2(stance_xy, "stance_xy")
    bv = _as_vertices(bound, "bound")
    lo = np.minimum(bv.min(axis=0), v.min(axis=0))
    hi = np.maximum(bv.max(axis=0), v.max(axis=0))
    out = np.empty((len(v) + 8, 2))
    m, status = shadow_polygon(v, len(v), s[0], s[1], lo[0], lo[1], hi[0], hi[1], out)
    if status:
        logger.warning("stance foot %s is inside the large obstacle; shadow left out", s)
        return polygon
    return _polygon(out[:m])


# ============================================================================ 6.1.4
def enlarge_by_foot(polygon: ConvexPolygon, foot_yaw_rad: float,
                    foot_outline=FOOT_OUTLINE_M) -> ConvexPolygon:
    """Obstacle grown by the foot (paper Fig. 11) [m]: O ⊕ (-R(yaw) F), F the foot outline
    in the foot frame (``FOOT_OUTLINE_M``), yaw the planned world foot yaw. This is exactly
    the set of foothold points (foot frame origins) at which the foot at that yaw overlaps
    O, so the foothold can be checked as one point."""
    v = _as_vertices(polygon, "polygon")
    w = _neg_foot(_finite_angle(foot_yaw_rad, "foot_yaw_rad"), foot_outline)
    out = np.empty((len(v) + len(w) + 1, 2))
    m = minkowski_sum(v, len(v), w, len(w), out)
    return _polygon(out[:m])


# ============================================================================ all of 6.1
@dataclass(frozen=True, eq=False)
class InvalidArea:
    """Invalid area of the next foothold (paper eq. 8), world ground plane, metres.

    Stored as arrays (cheap to make; treat them as read-only). The invalid polygons
    (kinematic pieces first, then the enlarged SSVs) are padded arrays in the layout of
    ``lola.geometry.safe_regions.pack_polygons``; :meth:`packed` returns them. The
    ConvexPolygon views (``search_area``, ``reachable``, ``kinematic``, ``obstacles``,
    ``enlarged``, ``all``) are built on first access and cached.

    search_area_vertices: (S, 2) search area A (ccw).
    reachable_vertices: (7, 2) reachable polygon (ccw).
    invalid_V, invalid_A, invalid_b, invalid_n: (P, N, 2) vertices, (P, N, 2) unit outward
        normals, (P, N) offsets, (P,) vertex counts of all invalid polygons.
    n_kinematic: the first n_kinematic of them are the kinematic pieces.
    obstacle_vertices: raw ground polygon (n, 2) of every kept obstacle item (an SSV, or a
        convex group of SSVs: the hull of their ground polygons).
    obstacle_indices: index of each kept SSV (of a group: its first SSV) in the input.
    obstacle_is_large: whether each kept item is a large obstacle.
    foot_yaw_rad: foot yaw the enlargement was made for.
    obstacle_n_ssvs: number of SSVs of each kept item (1 unless a convex group).
    """

    search_area_vertices: np.ndarray
    reachable_vertices: np.ndarray
    invalid_V: np.ndarray
    invalid_A: np.ndarray
    invalid_b: np.ndarray
    invalid_n: np.ndarray
    n_kinematic: int
    obstacle_vertices: tuple[np.ndarray, ...]
    obstacle_indices: tuple[int, ...]
    obstacle_is_large: tuple[bool, ...]
    foot_yaw_rad: float
    obstacle_n_ssvs: tuple[int, ...] = ()
    _reachable_Ab: tuple[np.ndarray, np.ndarray] | None = None

    def packed(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """All invalid polygons as padded arrays ``(V, A, b, n)``: V (P, N, 2) vertices,
        A (P, N, 2) unit outward normals, b (P, N) offsets [m], n (P,) int64 counts."""
        return self.invalid_V, self.invalid_A, self.invalid_b, self.invalid_n

    def packed_obstacles(self, drop_contained: bool = True
                         ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The enlarged obstacle polygons only, packed like :meth:`packed`, without those
        contained in another one (they change nothing in the invalid area). With the
        reachable polygon as the domain this is the same valid area as the search area
        minus :meth:`packed`, described by fewer, shorter boundaries."""
        V, A, b, n = self.packed()
        return obstacles_only(V, A, b, n, self.n_kinematic, drop_contained)

    @cached_property
    def reachable_Ab(self) -> tuple[np.ndarray, np.ndarray]:
        """Unit outward normals (7, 2) and offsets (7,) of the reachable polygon."""
        if self._reachable_Ab is not None:
            return self._reachable_Ab
        return edges_Ab(self.reachable_vertices, self.reachable_vertices.shape[0])

    @property
    def all_vertices(self) -> tuple[np.ndarray, ...]:
        """(n, 2) vertices of every invalid polygon: kinematic pieces, then enlarged SSVs."""
        return tuple(self.invalid_V[k, :m] for k, m in enumerate(self.invalid_n.tolist()))

    @property
    def kinematic_vertices(self) -> tuple[np.ndarray, ...]:
        """Vertices of the kinematic pieces."""
        return self.all_vertices[: self.n_kinematic]

    @property
    def enlarged_vertices(self) -> tuple[np.ndarray, ...]:
        """Vertices of the enlarged SSVs."""
        return self.all_vertices[self.n_kinematic:]

    def _views(self, lo: int, hi: int) -> tuple[ConvexPolygon, ...]:
        V, A, b, n = self.packed()
        return tuple(_polygon_Ab(V[k, : n[k]], A[k, : n[k]], b[k, : n[k]])
                     for k in range(lo, hi))

    @cached_property
    def search_area(self) -> ConvexPolygon:
        """Search area A."""
        return _polygon(self.search_area_vertices)

    @cached_property
    def reachable(self) -> ConvexPolygon:
        """Kinematically reachable polygon."""
        return _polygon(self.reachable_vertices)

    @cached_property
    def kinematic(self) -> tuple[ConvexPolygon, ...]:
        """Kinematic invalid pieces (search area minus reachable polygon)."""
        return self._views(0, self.n_kinematic)

    @cached_property
    def obstacles(self) -> tuple[ConvexPolygon, ...]:
        """Raw ground polygons of the kept SSVs."""
        return tuple(_polygon(v) for v in self.obstacle_vertices)

    @cached_property
    def enlarged(self) -> tuple[ConvexPolygon, ...]:
        """Kept SSVs enlarged by shadow (large ones) and foot: invalid for the foothold."""
        return self._views(self.n_kinematic, len(self.invalid_n))

    @cached_property
    def all(self) -> tuple[ConvexPolygon, ...]:
        """All invalid polygons: kinematic pieces, then enlarged obstacles."""
        return self.kinematic + self.enlarged

    def is_invalid(self, points) -> np.ndarray:
        """(m,) bool: points (m, 2) [m] outside the search area or inside any invalid
        polygon (boundaries count as invalid)."""
        p = np.atleast_2d(np.asarray(points, dtype=float))
        bad = ~_inside(self.search_area_vertices, p, 0.0)
        for v in self.all_vertices:
            bad |= _inside(v, p, 0.0)
        return bad


def _inside(v: np.ndarray, p: np.ndarray, tol: float) -> np.ndarray:
    e = np.roll(v, -1, axis=0) - v
    cr = e[None, :, 0] * (p[:, None, 1] - v[None, :, 1]) - e[None, :, 1] * (
        p[:, None, 0] - v[None, :, 0])
    return np.all(cr >= -tol, axis=1)


def invalid_area(stance_xy, stance_yaw_rad: float, swing_side: str, foot_yaw_rad: float,
                 obstacle_ssvs: Sequence[Any] | Any = (),
                 search_area: ConvexPolygon | None = None, *,
                 max_step_over_height_m: float = MAX_STEP_OVER_HEIGHT_M,
                 n_circle: int = DEFAULT_N_CIRCLE,
                 foot_outline=FOOT_OUTLINE_M,
                 convex_groups=None) -> InvalidArea:
    """The invalid area of the next foothold (paper 6.1): kinematic pieces around the
    stance foot (``stance_xy`` [m], ``stance_yaw_rad``, ``swing_side`` "left"/"right")
    plus the obstacle SSVs that matter (see :func:`obstacle_polygons`) enlarged by their
    shadow if taller than ``max_step_over_height_m`` and by the foot at ``foot_yaw_rad``.
    ``search_area`` defaults to :func:`default_search_area` of the reachable polygon.

    ``obstacle_ssvs``: SSV-like objects (``kind``, ``points_m``, ``radius_m``), a
    :class:`lola.geometry.ssv.PackedSSVs` (faster: no per-SSV Python work) or the
    environment model E itself (:class:`lola.world.environment.EnvironmentModel`: its
    cached ``packed()`` SSVs, with the convex obstacles grouped).

    Convex obstacles: SSVs sharing a group id >= 0 (``convex_groups``, one int per SSV,
    or the ``group`` array of packed SSVs; -1 = on its own) are one convex obstacle and
    give one polygon: the hull of their ground polygons (exact for a convex body: the
    union of the projections of its parts is the projection of the body, which is convex),
    large if its highest SSV is, then shadowed and foot-enlarged once. For a box (12
    triangle SSVs, whose top face covers the footprint) this is the same invalid area as
    the paper's per-SSV polygons with 1 polygon instead of 12; for a convex obstacle only
    partly taller than the step-over height the shadow of the whole hull is a superset of
    the per-SSV shadows (conservative). SSVs with group -1 get the paper's per-SSV
    polygons (paper 6.1.2, footnote 2)."""
    args, (cx, cy, fyaw) = invalid_area_kernel_args(
        stance_xy, stance_yaw_rad, swing_side, foot_yaw_rad, obstacle_ssvs, search_area,
        max_step_over_height_m, n_circle, foot_outline, convex_groups)
    return invalid_area_from_kernel(invalid_area_kernel(*args), cx, cy, fyaw)


def invalid_area_kernel_args(stance_xy, stance_yaw_rad, swing_side, foot_yaw_rad, obstacle_ssvs,
                       search_area=None, max_step_over_height_m=MAX_STEP_OVER_HEIGHT_M,
                       n_circle=DEFAULT_N_CIRCLE, foot_outline=FOOT_OUTLINE_M,
                       convex_groups=None):
    """Checked arguments of :func:`invalid_area_kernel` and (cx, cy, foot yaw)."""
    cx, cy = _xy(stance_xy, "stance_xy")
    yaw = _finite_angle(stance_yaw_rad, "stance_yaw_rad")
    fyaw = _finite_angle(foot_yaw_rad, "foot_yaw_rad")
    if swing_side not in ("left", "right"):
        raise ValueError(f"swing_side must be 'left' or 'right', got {swing_side!r}")
    n = _check_n_circle(n_circle)
    h = float(max_step_over_height_m)
    if not math.isfinite(h):
        raise ValueError(f"max_step_over_height_m must be finite, got {h}")
    foot = (_FOOT_DEFAULT if foot_outline is FOOT_OUTLINE_M
            else _foot_array(foot_outline))
    search_in = (_EMPTY_SEARCH if search_area is None
                 else _as_vertices(search_area, "search_area"))
    P, radii, group = _pack_ssvs(obstacle_ssvs, convex_groups)
    return ((_REACH_LOCAL, cx, cy, yaw, swing_side == "right", search_in,
             DEFAULT_SEARCH_MARGIN_M, P, radii, group, h, n, foot, fyaw), (cx, cy, fyaw))


def log_unshadowed(out, cx, cy) -> None:
    """Log every large obstacle whose shadow was left out (the stance foot is inside its
    ground polygon), from the outputs of :func:`invalid_area_kernel`."""
    V, raw, ints = out[2], out[5], out[6]
    Pn = V.shape[0]
    K = raw.shape[0]
    status = ints[Pn + 2 * K: Pn + 3 * K]
    if K and status.any():
        for k in np.flatnonzero(status).tolist():
            logger.warning(
                "stance foot (%.3f, %.3f) is inside the ground polygon of large obstacle "
                "SSV %d; its shadow is left out (only the obstacle itself is invalid)",
                cx, cy, int(ints[Pn + K + k]))


def invalid_area_from_kernel(out, cx, cy, fyaw, reachable_Ab=None, log=True) -> InvalidArea:
    """The InvalidArea of the outputs of :func:`invalid_area_kernel` (``log``: log the
    large obstacles whose shadow was left out, see :func:`log_unshadowed`)."""
    if log:
        log_unshadowed(out, cx, cy)
    reach_v, search_v, V, A, b, raw, ints, n_kin = out
    Pn = V.shape[0]
    K = raw.shape[0]
    il = ints.tolist()
    raw_n = il[Pn: Pn + K]
    idx = tuple(il[Pn + K: Pn + 2 * K])
    return InvalidArea(
        search_area_vertices=search_v,
        reachable_vertices=reach_v,
        invalid_V=V,
        invalid_A=A,
        invalid_b=b,
        invalid_n=ints[:Pn],
        n_kinematic=int(n_kin),
        obstacle_vertices=tuple([raw[k, : raw_n[k]] for k in range(K)]),
        obstacle_indices=idx,
        obstacle_is_large=tuple([x == 1 for x in il[Pn + 3 * K: Pn + 4 * K]]),
        foot_yaw_rad=fyaw,
        obstacle_n_ssvs=tuple(il[Pn + 4 * K:]),
        _reachable_Ab=reachable_Ab,
    )
