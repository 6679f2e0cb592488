"""Swept-sphere volumes (SSVs) and their exact distances (paper 4.1).

An SSV is the set of points within ``radius_m`` of a convex *core*: a point
(sphere), a segment (capsule, "line-SSV") or a triangle ("triangle-SSV").
Robot segments (R) and obstacles (E) are unions of SSVs.

Distances are exact (closed-form closest points of the cores, no iteration):

* signed distance ``d = core_distance - r_a - r_b`` [m]; ``d < 0`` means the
  volumes overlap (by ``-d`` along the core normal when the cores are apart;
  intersecting cores give ``d = -r_a - r_b``);
* witness points: when ``d >= 0`` they lie on the two volume *surfaces* and
  ``|p_a - p_b| == d``; when ``d < 0`` (penetration) they are the closest points
  of the two *cores* (``|p_a - p_b| == core_distance``; equal points when the
  cores intersect).

All points are in one common frame (usually world W). The kernels are numba
(``@njit(cache=True)``) and allocation-free; :class:`PackedSSVs` holds many SSVs
as flat arrays for batched queries (robot segments against the environment).
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math
from typing import Iterable, Sequence

import numpy as np

from lola.geometry.ssv_kernels import (
    KIND_LINE,
    KIND_POINT,
    KIND_TRIANGLE,
    bounding_spheres,
    check_and_pad_packed,
    min_distance_kernel,
    pairwise_distance_kernel,
    rotation_matrix_error,
    ssv_distance_kernel,
    transform_rows,
)

__all__ = [
    "LineSSV",
    "PackedSSVs",
    "PointSSV",
    "SSV",
    "TriangleSSV",
    "min_distance_packed",
    "pack_ssvs",
    "pairwise_distances_packed",
    "ssv_distance",
]


_KIND_CODE = {"point": KIND_POINT, "line": KIND_LINE, "triangle": KIND_TRIANGLE}
_KIND_NAME = ("point", "line", "triangle")
_KIND_NPOINTS = (1, 2, 3)
#: Segments shorter than this [m] are rejected by :func:`LineSSV`.
MIN_SEGMENT_LENGTH_M = 1e-9
#: Relative tolerance of the rotation check in ``transformed`` (|R^T R - I|).
ROTATION_TOLERANCE = 1e-6


def _as_points(points: np.ndarray | Sequence, n: int, what: str) -> np.ndarray:
    arr = np.array(points, dtype=np.float64)
    if arr.shape != (n, 3):
        raise ValueError(f"{what}: expected points of shape ({n}, 3), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{what}: points must be finite, got {arr.tolist()}")
    return arr


def _check_radius(radius_m: float, what: str) -> float:
    r = float(radius_m)
    if not math.isfinite(r) or r < 0.0:
        raise ValueError(f"{what}: radius_m must be finite and >= 0, got {radius_m!r}")
    return r


def _check_rigid(R: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    R = np.ascontiguousarray(R, dtype=np.float64)
    p = np.ascontiguousarray(p, dtype=np.float64).reshape(-1)
    if R.shape != (3, 3) or p.shape != (3,):
        raise ValueError(f"rigid transform: need R (3, 3) and p (3,), got {R.shape}, {p.shape}")
    if not (math.isfinite(p[0]) and math.isfinite(p[1]) and math.isfinite(p[2])):
        raise ValueError(f"rigid transform: p must be finite, got {p.tolist()}")
    if not rotation_matrix_error(R) <= ROTATION_TOLERANCE:
        raise ValueError(f"rigid transform: R is not a rotation matrix: {R.tolist()}")
    return R, p


@dataclass(frozen=True, eq=False)
class SSV:
    """A swept-sphere volume: points within ``radius_m`` of a convex core.

    kind: "point", "line" (segment) or "triangle".
    points_m: (1, 3), (2, 3) or (3, 3) core points [m], in the frame the SSV is
        expressed in (world W for the environment, body frame for robot
        segments before posing). Stored read-only.
    radius_m: sphere radius [m], >= 0.

    Build with :func:`PointSSV`, :func:`LineSSV`, :func:`TriangleSSV`, which
    also reject degenerate cores.
    """

    kind: str
    points_m: np.ndarray
    radius_m: float
    _padded: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.kind not in _KIND_CODE:
            raise ValueError(f"SSV kind must be 'point', 'line' or 'triangle', got {self.kind!r}")
        n = _KIND_NPOINTS[_KIND_CODE[self.kind]]
        pts = _as_points(self.points_m, n, f"{self.kind} SSV")
        pts.setflags(write=False)
        object.__setattr__(self, "points_m", pts)
        object.__setattr__(self, "radius_m", _check_radius(self.radius_m, f"{self.kind} SSV"))
        padded = np.empty((3, 3))
        padded[:n] = pts
        padded[n:] = pts[n - 1]
        padded.setflags(write=False)
        object.__setattr__(self, "_padded", padded)

    @property
    def kind_code(self) -> int:
        """Kind as an integer code (KIND_POINT, KIND_LINE, KIND_TRIANGLE)."""
        return _KIND_CODE[self.kind]

    def transformed(self, R: np.ndarray, p: np.ndarray) -> "SSV":
        """This SSV with every core point x replaced by ``R @ x + p``.

        R: (3, 3) rotation matrix (checked), p: (3,) translation [m]. Used to
        express a body-frame SSV in the world: ``ssv_B.transformed(R_WB, p_WB)``.
        """
        R, p = _check_rigid(R, p)
        return SSV(self.kind, self.points_m @ R.T + p, self.radius_m)

    def __repr__(self) -> str:
        return f"SSV({self.kind!r}, points_m={self.points_m.tolist()}, radius_m={self.radius_m})"


def PointSSV(center: Sequence[float] | np.ndarray, radius_m: float) -> SSV:
    """Sphere of ``radius_m`` [m] around ``center`` (3,) [m]."""
    return SSV("point", np.asarray(center, dtype=np.float64).reshape(1, -1), radius_m)


def LineSSV(
    a: Sequence[float] | np.ndarray, b: Sequence[float] | np.ndarray, radius_m: float
) -> SSV:
    """Capsule of ``radius_m`` [m] around segment [a, b] (3,) [m].

    Raises ValueError when |b - a| < MIN_SEGMENT_LENGTH_M (use PointSSV).
    """
    pts = np.array([np.asarray(x, dtype=np.float64).reshape(-1) for x in (a, b)])
    ssv = SSV("line", pts, radius_m)
    if np.linalg.norm(ssv.points_m[1] - ssv.points_m[0]) < MIN_SEGMENT_LENGTH_M:
        raise ValueError(f"LineSSV: degenerate segment, a == b == {ssv.points_m[0].tolist()}")
    return ssv


def TriangleSSV(
    a: Sequence[float] | np.ndarray,
    b: Sequence[float] | np.ndarray,
    c: Sequence[float] | np.ndarray,
    radius_m: float,
) -> SSV:
    """Triangle (a, b, c) (each (3,) [m]) swept by a sphere of ``radius_m`` [m].

    Raises ValueError when the corners are (nearly) collinear: twice the area
    must exceed 1e-9 times the longest squared edge (use LineSSV/PointSSV).
    """
    pts = np.array([np.asarray(x, dtype=np.float64).reshape(-1) for x in (a, b, c)])
    ssv = SSV("triangle", pts, radius_m)
    (ax, ay, az), (bx, by, bz), (cx, cy, cz) = ssv.points_m.tolist()
    ux, uy, uz, vx, vy, vz = bx - ax, by - ay, bz - az, cx - ax, cy - ay, cz - az
    area2 = math.sqrt((uy * vz - uz * vy) ** 2 + (uz * vx - ux * vz) ** 2
                      + (ux * vy - uy * vx) ** 2)
    longest2 = max(ux * ux + uy * uy + uz * uz, vx * vx + vy * vy + vz * vz,
                   (cx - bx) ** 2 + (cy - by) ** 2 + (cz - bz) ** 2)
    q = ssv.points_m
    if longest2 < MIN_SEGMENT_LENGTH_M**2 or area2 <= 1e-9 * longest2:
        raise ValueError(f"TriangleSSV: degenerate (collinear) corners {q.tolist()}")
    return ssv


def ssv_distance(a: SSV, b: SSV) -> tuple[float, np.ndarray, np.ndarray]:
    """Signed distance [m] between two SSVs and witness points (3,) [m].

    Returns (d, p_a, p_b): d = core distance - a.radius_m - b.radius_m. For
    d >= 0, p_a and p_b lie on the volume surfaces and |p_a - p_b| = d; for
    d < 0 (overlap) they are the closest points of the cores. Both SSVs must
    be expressed in the same frame.
    """
    d, wa, wb = ssv_distance_kernel(
        a._padded, a.kind_code, a.radius_m, b._padded, b.kind_code, b.radius_m
    )
    return float(d), np.array(wa), np.array(wb)


@dataclass(frozen=True, eq=False)
class PackedSSVs:
    """Many SSVs as flat arrays, for batched numba queries.

    points_m: (n, 3, 3) core points [m]; a point uses row 0, a line rows 0-1
        (unused rows repeat the last point).
    kind: (n,) int64 kind codes (KIND_POINT, KIND_LINE, KIND_TRIANGLE).
    radius_m: (n,) radii [m].
    center_m, bound_radius_m: (n, 3), (n,) bounding sphere of each SSV
        (centroid of the core points, max core-point distance + radius), used to
        skip pairs in :func:`min_distance_packed`.
    group: (n,) int64 convex-obstacle ids or None: SSVs that share an id >= 0 belong to
        one convex obstacle (their union is convex), -1 = not known to be part of one.
        Used by :func:`lola.geometry.ground.invalid_area` (one ground polygon per convex
        obstacle); distances ignore it.
    All arrays are read-only.
    """

    points_m: np.ndarray
    kind: np.ndarray
    radius_m: np.ndarray
    center_m: np.ndarray
    bound_radius_m: np.ndarray
    group: np.ndarray | None = None

    def __len__(self) -> int:
        return int(self.kind.shape[0])

    @staticmethod
    def from_arrays(points_m: np.ndarray, kind: np.ndarray, radius_m: np.ndarray,
                    group=None) -> "PackedSSVs":
        """Pack raw arrays (checked: shapes, finite, kind codes, radii >= 0; ``group`` (n,)
        ints or None, see the class doc).

        Rows of ``points_m`` beyond each kind's point count are overwritten
        with the last used point. Degenerate cores are allowed here (the
        kernels handle them as the lower-dimensional shape).
        """
        P = np.array(points_m, dtype=np.float64)
        k = np.array(kind, dtype=np.int64).reshape(-1)
        r = np.array(radius_m, dtype=np.float64).reshape(-1)
        n = k.shape[0]
        if P.shape != (n, 3, 3) or r.shape != (n,):
            raise ValueError(
                "PackedSSVs: need points (n, 3, 3), kind (n,), radius (n,); "
                f"got {P.shape}, {k.shape}, {r.shape}"
            )
        err = check_and_pad_packed(P, k, r)
        if err == 1:
            raise ValueError(
                f"PackedSSVs: kind codes must be 0, 1 or 2, got {np.unique(k).tolist()}"
            )
        if err:
            raise ValueError("PackedSSVs: points must be finite and radii finite and >= 0")
        return PackedSSVs._build(P, k, r, group)

    @staticmethod
    def _build(P: np.ndarray, k: np.ndarray, r: np.ndarray, group=None) -> "PackedSSVs":
        centers = np.empty((k.shape[0], 3))
        bounds = np.empty(k.shape[0])
        bounding_spheres(P, k, r, centers, bounds)
        g = _check_group(group, k.shape[0])
        for arr in (P, k, r, centers, bounds) + ((g,) if g is not None else ()):
            arr.setflags(write=False)
        return PackedSSVs(P, k, r, centers, bounds, g)

    def transformed(self, R: np.ndarray, p: np.ndarray) -> "PackedSSVs":
        """All SSVs with core points x replaced by ``R @ x + p`` (R rotation)."""
        R, p = _check_rigid(R, p)
        P = np.empty_like(self.points_m)
        transform_rows(self.points_m, R, p, P)
        c = np.empty_like(self.center_m)
        transform_rows(self.center_m.reshape(-1, 1, 3), R, p, c.reshape(-1, 1, 3))
        for arr in (P, c):
            arr.setflags(write=False)
        return PackedSSVs(P, self.kind, self.radius_m, c, self.bound_radius_m, self.group)

    def unpack(self) -> list[SSV]:
        """The packed SSVs as a list of :class:`SSV`."""
        return [
            SSV(_KIND_NAME[k], self.points_m[i, : _KIND_NPOINTS[k]], float(self.radius_m[i]))
            for i, k in enumerate(self.kind.tolist())
        ]


def _check_group(group, n: int) -> np.ndarray | None:
    if group is None:
        return None
    g = np.array(group).reshape(-1) if np.ndim(group) else np.array([group])
    if g.shape != (n,) or not (np.issubdtype(g.dtype, np.integer) or g.size == 0):
        raise ValueError(f"PackedSSVs: group must be {n} integers, got {np.shape(group)} "
                         f"of {g.dtype}")
    if g.size and g.min() < -1:
        raise ValueError("PackedSSVs: group ids must be >= 0 (or -1: no group)")
    return g.astype(np.int64)


def pack_ssvs(ssvs: Iterable[SSV], group=None) -> PackedSSVs:
    """Pack SSVs (all in one frame) into a :class:`PackedSSVs` (order kept); ``group``: (n,)
    convex-obstacle ids or None (see :class:`PackedSSVs`)."""
    ssvs = list(ssvs)
    n = len(ssvs)
    P = np.empty((n, 3, 3))
    k = np.empty(n, dtype=np.int64)
    r = np.empty(n)
    for i, s in enumerate(ssvs):
        if not isinstance(s, SSV):
            raise ValueError(f"pack_ssvs: element {i} is not an SSV: {s!r}")
        P[i] = s._padded
        k[i] = s.kind_code
        r[i] = s.radius_m
    return PackedSSVs._build(P, k, r, group)


def pairwise_distances_packed(a: PackedSSVs, b: PackedSSVs) -> np.ndarray:
    """(len(a), len(b)) signed distances [m] between every pair a[i], b[j]."""
    out = np.empty((len(a), len(b)))
    if out.size:
        pairwise_distance_kernel(a.points_m, a.kind, a.radius_m, b.points_m, b.kind,
                                 b.radius_m, out)
    return out


def min_distance_packed(
    a: PackedSSVs, b: PackedSSVs
) -> tuple[float, int, int, np.ndarray, np.ndarray]:
    """Smallest signed distance [m] between any a[i] and any b[j].

    Returns (d, i, j, p_a, p_b) with witness points (3,) [m] as in
    :func:`ssv_distance`. Pairs whose bounding spheres are farther apart than
    the best distance so far are skipped (exact, the bound is conservative).
    If either set is empty: (inf, -1, -1, zeros(3), zeros(3)).
    """
    wa = np.zeros(3)
    wb = np.zeros(3)
    if len(a) == 0 or len(b) == 0:
        return math.inf, -1, -1, wa, wb
    d, i, j = min_distance_kernel(
        a.points_m, a.kind, a.radius_m, a.center_m, a.bound_radius_m,
        b.points_m, b.kind, b.radius_m, b.center_m, b.bound_radius_m,
        wa, wb,
    )
    return float(d), int(i), int(j), wa, wb
