"""2D convex polygons (paper 6.1: obstacles, kinematic limits and safe regions are convex
polygons in the ground plane).

A :class:`ConvexPolygon` is immutable and always non-degenerate (positive area, at least
three non-collinear vertices). It carries both representations:

- ``vertices``: (n, 2) counter-clockwise, no duplicate or collinear vertices, in metres;
- ``A``, ``b``: one normalised row per edge (``A[i]`` is the unit outward normal of the
  edge from ``vertices[i]`` to ``vertices[i + 1]``); the interior is ``A @ x <= b``.

The numba kernels at the bottom of this module (``_closest_point_convex``,
``clip_halfplane``, ...) work on raw arrays and are reused by the safe-region code.
Frames are whatever frame the caller's coordinates are in (usually the world ground plane).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["ConvexPolygon", "halfplane_vertices"]

#: Relative tolerance (times the squared extent of the point set) under which three points
#: are treated as collinear, and under which an area counts as zero.
_REL_COLLINEAR_TOL = 1e-12


def _as_points(vertices) -> np.ndarray:
    try:
        pts = np.asarray(vertices, dtype=float)
    except (TypeError, ValueError) as err:
        raise ValueError(f"ConvexPolygon: vertices are not a numeric array: {err}") from None
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise ValueError(f"ConvexPolygon: vertices must have shape (n, 2), got {pts.shape}")
    if not np.all(np.isfinite(pts)):
        raise ValueError("ConvexPolygon: vertices contain NaN or inf")
    return pts


def _convex_hull_ccw(pts: np.ndarray) -> np.ndarray:
    """Convex hull (Andrew's monotone chain, :func:`hull_ccw`), counter-clockwise,
    collinear/duplicate points removed (with a tolerance relative to the squared extent of
    ``pts``)."""
    pts = np.ascontiguousarray(pts, dtype=float)
    if pts.shape[0] > 32:  # hull_ccw's insertion sort is linear on sorted points
        pts = np.ascontiguousarray(pts[np.lexsort((pts[:, 1], pts[:, 0]))])
    out = np.empty((pts.shape[0] + 1, 2))
    m = hull_ccw(pts, pts.shape[0], out)
    if m < 3:
        n_distinct = len(np.unique(pts, axis=0))
        if n_distinct < 3:
            raise ValueError(
                f"ConvexPolygon: need at least 3 distinct points, got {n_distinct} distinct"
            )
        raise ValueError("ConvexPolygon: all points are collinear (zero area)")
    return out[:m].copy()


@njit(cache=True, nogil=True)
def hull_ccw(pts, n, out):
    """Convex hull (Andrew's monotone chain) of ``pts[:n]`` into ``out``, counter-clockwise,
    collinear and duplicate points dropped (tolerance relative to the squared extent).
    Returns the vertex count (< 3 for a degenerate set). ``out`` needs n + 1 rows."""
    if n == 0:
        return 0
    # lexicographic (x, y) insertion sort on a copy: n is small (<= a few hundred)
    p = pts[:n].copy()
    for i in range(1, n):
        x = p[i, 0]
        y = p[i, 1]
        j = i - 1
        while j >= 0 and (p[j, 0] > x or (p[j, 0] == x and p[j, 1] > y)):
            p[j + 1, 0] = p[j, 0]
            p[j + 1, 1] = p[j, 1]
            j -= 1
        p[j + 1, 0] = x
        p[j + 1, 1] = y
    ext = max(p[n - 1, 0] - p[0, 0], np.max(p[:, 1]) - np.min(p[:, 1]))
    eps = _REL_COLLINEAR_TOL * ext * ext
    m = 0
    lower = 2  # the lower chain keeps at least two points; the upper one starts after it
    for chain in range(2):
        for kk in range(n if chain == 0 else n - 1):
            i = kk if chain == 0 else n - 2 - kk
            while m >= lower:
                cr = (out[m - 1, 0] - out[m - 2, 0]) * (p[i, 1] - out[m - 2, 1]) - (
                    out[m - 1, 1] - out[m - 2, 1]
                ) * (p[i, 0] - out[m - 2, 0])
                if cr <= eps:
                    m -= 1
                else:
                    break
            out[m, 0] = p[i, 0]
            out[m, 1] = p[i, 1]
            m += 1
        lower = m + 1
    return m - 1 if m > 1 else m  # the last point repeats the first




def _signed_area(v: np.ndarray) -> float:
    x, y = v[:, 0], v[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


class ConvexPolygon:
    """A bounded convex polygon with positive area in the plane (metres).

    ``ConvexPolygon(vertices)`` takes points in any order and keeps their convex hull.
    Raises ``ValueError`` on NaN/inf, fewer than 3 non-collinear points or zero area.
    """

    __slots__ = ("_vertices", "_A", "_b", "_area", "_centroid")

    def __init__(self, vertices) -> None:
        pts = _as_points(vertices)
        hull = _convex_hull_ccw(pts)
        self._set(hull)

    # ----------------------------------------------------------------- construction
    def _set(self, hull: np.ndarray) -> None:
        area = _signed_area(hull)
        extent = float(np.max(np.ptp(hull, axis=0)))
        if not area > _REL_COLLINEAR_TOL * extent * extent:
            raise ValueError(f"ConvexPolygon: zero area (area {area:.3g} m^2)")
        edges = np.roll(hull, -1, axis=0) - hull
        lengths = np.hypot(edges[:, 0], edges[:, 1])
        A = np.column_stack((edges[:, 1], -edges[:, 0])) / lengths[:, None]
        b = np.einsum("ij,ij->i", A, hull)
        _, cx, cy = area_centroid(hull)
        for arr in (hull, A, b):
            arr.setflags(write=False)
        self._vertices = hull
        self._A = A
        self._b = b
        self._area = area
        self._centroid = np.array([cx, cy])
        self._centroid.setflags(write=False)

    @classmethod
    def _from_ccw(cls, hull: np.ndarray) -> "ConvexPolygon":
        """Internal: build from vertices already convex, CCW, without duplicates (still
        re-hulled for safety when it is cheap)."""
        obj = cls.__new__(cls)
        obj._set(_convex_hull_ccw(np.asarray(hull, dtype=float)))
        return obj

    @classmethod
    def _from_clean(cls, vertices, A, b, props=None) -> "ConvexPolygon":
        """Internal fast path: trusted strictly convex CCW ``vertices`` (n, 2) with their
        matching unit normals ``A`` and offsets ``b`` (row i: edge i -> i+1) and optionally
        ``props = (area, cx, cy)``. No checks; the float64 arrays are taken over (made
        read-only)."""
        obj = cls.__new__(cls)
        vertices = np.asarray(vertices, dtype=float)  # no copy for float64 arrays
        A = np.asarray(A, dtype=float)
        b = np.asarray(b, dtype=float)
        if props is None:
            props = area_centroid(vertices)
        c = np.array((props[1], props[2]))
        c.flags.writeable = False
        vertices.flags.writeable = False
        A.flags.writeable = False
        b.flags.writeable = False
        obj._vertices = vertices
        obj._A = A
        obj._b = b
        obj._area = float(props[0])
        obj._centroid = c
        return obj

    @classmethod
    def _from_readonly(cls, vertices, A, b, props) -> "ConvexPolygon":
        """Internal fastest path: like :meth:`_from_clean` for float64 arrays that are read-only
        already (e.g. row views of a read-only array) and ``props = (area, cx, cy)``."""
        obj = cls.__new__(cls)
        obj._vertices = vertices
        obj._A = A
        obj._b = b
        obj._area = float(props[0])
        obj._centroid = (props[1], props[2])  # made an array on first access
        return obj

    @classmethod
    def from_halfplanes(cls, A, b) -> "ConvexPolygon":
        """Polygon ``{x : A @ x <= b}``. Rows are normalised; redundant rows are allowed
        (they are dropped: the result has one row per edge). Raises ``ValueError`` if a row
        has a zero normal, the inputs contain NaN/inf, or the set is unbounded, empty or
        of zero area."""
        A = np.asarray(A, dtype=float)
        b = np.asarray(b, dtype=float).reshape(-1)
        if A.ndim != 2 or A.shape[1] != 2:
            raise ValueError(f"from_halfplanes: A must have shape (m, 2), got {A.shape}")
        if b.shape[0] != A.shape[0]:
            raise ValueError(
                f"from_halfplanes: A has {A.shape[0]} rows but b has {b.shape[0]} entries"
            )
        if not (np.all(np.isfinite(A)) and np.all(np.isfinite(b))):
            raise ValueError("from_halfplanes: A or b contains NaN or inf")
        norms = np.hypot(A[:, 0], A[:, 1])
        bad = np.flatnonzero(norms < 1e-12)
        if bad.size:
            raise ValueError(f"from_halfplanes: rows {bad.tolist()} of A have a zero normal")
        An = A / norms[:, None]
        bn = b / norms
        m = An.shape[0]
        if m < 3:
            raise ValueError(f"from_halfplanes: {m} half-planes define an unbounded set")
        ang = np.sort(np.arctan2(An[:, 1], An[:, 0]))
        gaps = np.diff(np.concatenate((ang, [ang[0] + 2.0 * math.pi])))
        if np.max(gaps) >= math.pi - 1e-12:
            raise ValueError(
                "from_halfplanes: the half-planes define an unbounded set (their normals "
                "do not positively span the plane)"
            )
        pts = _feasible_corners(An, bn, 1e-9 * max(1.0, float(np.max(np.abs(bn)))))
        if len(pts) < 3:
            raise ValueError("from_halfplanes: the half-planes define an empty set")
        try:
            hull = _convex_hull_ccw(pts)
            obj = cls.__new__(cls)
            obj._set(hull)
        except ValueError as err:
            raise ValueError(
                f"from_halfplanes: the half-planes define a zero-area set ({err})"
            ) from None
        return obj

    # ----------------------------------------------------------------- attributes
    @property
    def vertices(self) -> np.ndarray:
        """(n, 2) vertices, counter-clockwise [m] (read-only)."""
        return self._vertices

    @property
    def A(self) -> np.ndarray:
        """(n, 2) unit outward edge normals; row i belongs to edge vertices[i]->vertices[i+1]."""
        return self._A

    @property
    def b(self) -> np.ndarray:
        """(n,) offsets [m]; the interior is ``A @ x <= b``."""
        return self._b

    @property
    def area(self) -> float:
        """Area [m^2] (> 0)."""
        return self._area

    @property
    def centroid(self) -> np.ndarray:
        """Area centroid [m]."""
        c = self._centroid
        if type(c) is tuple:
            c = np.array(c)
            c.setflags(write=False)
            self._centroid = c
        return c

    @property
    def n_edges(self) -> int:
        return self._vertices.shape[0]

    def __repr__(self) -> str:
        return f"ConvexPolygon({np.array2string(self._vertices, precision=4, separator=', ')})"

    # ----------------------------------------------------------------- queries
    def contains(self, x, tol: float = 1e-9):
        """True where ``A @ x <= b + tol``. ``x``: one point (2,) -> bool, or (m, 2) ->
        (m,) bool array. Boundary points count as inside."""
        x = np.asarray(x, dtype=float)
        if x.shape == (2,):
            return bool(np.all(self._A @ x - self._b <= tol))
        if x.ndim != 2 or x.shape[1] != 2:
            raise ValueError(f"contains: x must have shape (2,) or (m, 2), got {x.shape}")
        return np.all(x @ self._A.T - self._b <= tol, axis=1)

    def signed_distance(self, x) -> float:
        """Euclidean distance [m] from ``x`` to the boundary, negative inside."""
        x = _as_point(x, "signed_distance")
        q, d2 = _closest_point_boundary(self._vertices, self._vertices.shape[0], x[0], x[1])
        d = math.sqrt(d2)
        return -d if np.all(self._A @ x - self._b <= 0.0) else d

    def closest_point(self, x) -> np.ndarray:
        """Euclidean projection of ``x`` (2,) onto the polygon [m]: ``x`` itself if inside."""
        x = _as_point(x, "closest_point")
        qx, qy = _closest_point_convex(
            self._vertices, self._A, self._b, self._vertices.shape[0], x[0], x[1]
        )
        return np.array([qx, qy])

    # ----------------------------------------------------------------- transforms
    def translated(self, offset) -> "ConvexPolygon":
        """Polygon shifted by ``offset`` (2,) [m]."""
        off = _as_point(offset, "translated")
        return ConvexPolygon._from_ccw(self._vertices + off)

    def rotated(self, yaw: float, about=(0.0, 0.0)) -> "ConvexPolygon":
        """Polygon rotated by ``yaw`` [rad] (counter-clockwise) about the point ``about``."""
        if not math.isfinite(yaw):
            raise ValueError("rotated: yaw is NaN or inf")
        c = _as_point(about, "rotated")
        cy, sy = math.cos(yaw), math.sin(yaw)
        R = np.array([[cy, -sy], [sy, cy]])
        return ConvexPolygon._from_ccw((self._vertices - c) @ R.T + c)

    def minkowski_sum(self, other: "ConvexPolygon") -> "ConvexPolygon":
        """Minkowski sum (convex hull of all pairwise vertex sums, exact)."""
        s = (self._vertices[:, None, :] + other.vertices[None, :, :]).reshape(-1, 2)
        return ConvexPolygon(s)

    def intersection(self, other: "ConvexPolygon") -> "ConvexPolygon | None":
        """Intersection with another convex polygon (clipping ``self`` by every edge of
        ``other``). Returns ``None`` when the intersection is empty or of zero area (only
        touching)."""
        n_max = self._vertices.shape[0] + other.n_edges
        verts, n = clip_polygon(
            np.ascontiguousarray(self._vertices), other.A, other.b, n_max
        )
        if n < 3:
            return None
        try:
            return ConvexPolygon._from_ccw(verts[:n])
        except ValueError:
            return None


def halfplane_vertices(A, b) -> np.ndarray:
    """Vertices (n, 2), counter-clockwise, of ``{x : A @ x <= b}``: those of
    :meth:`ConvexPolygon.from_halfplanes` without building the polygon and without its
    checks (the set must be bounded with positive area; else fewer than 3 vertices)."""
    return _halfplane_vertices(np.ascontiguousarray(A, dtype=float),
                               np.ascontiguousarray(b, dtype=float).reshape(-1))


def _as_point(x, where: str) -> np.ndarray:
    x = np.asarray(x, dtype=float)
    if x.shape != (2,):
        raise ValueError(f"{where}: expected a point of shape (2,), got {x.shape}")
    if not np.all(np.isfinite(x)):
        raise ValueError(f"{where}: point contains NaN or inf")
    return x


# ===================================================================== numba kernels
@njit(cache=True, nogil=True)
def _halfplane_vertices(A, b):
    """Kernel of :func:`halfplane_vertices`: the rows normalised as in
    :meth:`ConvexPolygon.from_halfplanes`, :func:`_feasible_corners`, :func:`hull_ccw`."""
    m = A.shape[0]
    An = np.empty((m, 2))
    bn = np.empty(m)
    for i in range(m):
        norm = math.hypot(A[i, 0], A[i, 1])
        An[i, 0] = A[i, 0] / norm
        An[i, 1] = A[i, 1] / norm
        bn[i] = b[i] / norm
    pts = _feasible_corners(An, bn, 1e-9 * max(1.0, np.max(np.abs(bn))))
    out = np.empty((pts.shape[0] + 1, 2))
    return out[:hull_ccw(pts, pts.shape[0], out)].copy()


@njit(cache=True, nogil=True)
def _feasible_corners(An, bn, tol):
    """The pairwise intersections (k, 2) of the lines ``An[i] x = bn[i]`` (unit normals;
    pairs in the order (0, 1), (0, 2), ..., parallel ones skipped) that satisfy every
    ``An x <= bn`` within ``tol``: the candidate vertices of the polygon (-0.0 as 0.0)."""
    m = An.shape[0]
    out = np.empty((m * (m - 1) // 2, 2))
    k = 0
    for i in range(m):
        for j in range(i + 1, m):
            det = An[i, 0] * An[j, 1] - An[i, 1] * An[j, 0]
            if not abs(det) > 1e-12:
                continue
            px = (bn[i] * An[j, 1] - An[i, 1] * bn[j]) / det
            py = (An[i, 0] * bn[j] - bn[i] * An[j, 0]) / det
            feasible = True
            for q in range(m):
                if not px * An[q, 0] + py * An[q, 1] - bn[q] <= tol:
                    feasible = False
                    break
            if feasible:
                out[k, 0] = px + 0.0  # + 0.0 turns -0.0 into 0.0
                out[k, 1] = py + 0.0
                k += 1
    return out[:k]


@njit(cache=True, nogil=True)
def bounding_box_extent(pts, n):
    """Largest side of the axis-aligned bounding box of pts[:n] (m)."""
    xmin = np.inf
    xmax = -np.inf
    ymin = np.inf
    ymax = -np.inf
    for i in range(n):
        xmin = min(xmin, pts[i, 0])
        xmax = max(xmax, pts[i, 0])
        ymin = min(ymin, pts[i, 1])
        ymax = max(ymax, pts[i, 1])
    return max(xmax - xmin, ymax - ymin)


@njit(cache=True, nogil=True)
def area_centroid(v):
    """Area [m^2] and centroid of the CCW polygon ``v`` (shoelace)."""
    n = v.shape[0]
    s = 0.0
    cx = 0.0
    cy = 0.0
    for i in range(n):
        j = i + 1 if i + 1 < n else 0
        cr = v[i, 0] * v[j, 1] - v[j, 0] * v[i, 1]
        s += cr
        cx += (v[i, 0] + v[j, 0]) * cr
        cy += (v[i, 1] + v[j, 1]) * cr
    area = 0.5 * s
    return area, cx / (6.0 * area), cy / (6.0 * area)


@njit(cache=True, inline="always")
def closest_on_segment_2d(px, py, ax, ay, bx, by):
    """Closest point on segment [a, b] to p; returns (qx, qy, squared distance, t)."""
    dx = bx - ax
    dy = by - ay
    L2 = dx * dx + dy * dy
    t = 0.0
    if L2 > 0.0:
        t = ((px - ax) * dx + (py - ay) * dy) / L2
        if t < 0.0:
            t = 0.0
        elif t > 1.0:
            t = 1.0
    qx = ax + t * dx
    qy = ay + t * dy
    ex = px - qx
    ey = py - qy
    return qx, qy, ex * ex + ey * ey, t


@njit(cache=True, nogil=True)
def _closest_point_boundary(verts, n, px, py):
    """Closest point on the boundary of the polygon ``verts[:n]`` (closed chain) to p.
    Returns ((qx, qy), squared distance)."""
    best = np.inf
    bqx = 0.0
    bqy = 0.0
    for i in range(n):
        j = i + 1 if i + 1 < n else 0
        qx, qy, d2, _ = closest_on_segment_2d(
            px, py, verts[i, 0], verts[i, 1], verts[j, 0], verts[j, 1]
        )
        if d2 < best:
            best = d2
            bqx = qx
            bqy = qy
    return (bqx, bqy), best


@njit(cache=True, nogil=True)
def _closest_point_convex(verts, A, b, n, px, py):
    """Euclidean projection of p onto the convex polygon (verts, A, b)[:n]."""
    inside = True
    for i in range(n):
        if A[i, 0] * px + A[i, 1] * py > b[i]:
            inside = False
            break
    if inside:
        return px, py
    q, _ = _closest_point_boundary(verts, n, px, py)
    return q[0], q[1]


@njit(cache=True, nogil=True)
def clip_halfplane(src, n, ax, ay, bb, dst):
    """Sutherland-Hodgman: clip the convex polygon ``src[:n]`` by ``ax*x + ay*y <= bb``
    into ``dst``; returns the number of output vertices."""
    m = 0
    if n == 0:
        return 0
    for i in range(n):
        j = i + 1 if i + 1 < n else 0
        sx, sy = src[i, 0], src[i, 1]
        ex, ey = src[j, 0], src[j, 1]
        ds = ax * sx + ay * sy - bb
        de = ax * ex + ay * ey - bb
        if ds <= 0.0:
            dst[m, 0] = sx
            dst[m, 1] = sy
            m += 1
            if de > 0.0 and ds < 0.0:
                t = ds / (ds - de)
                dst[m, 0] = sx + t * (ex - sx)
                dst[m, 1] = sy + t * (ey - sy)
                m += 1
        elif de < 0.0:
            t = ds / (ds - de)
            dst[m, 0] = sx + t * (ex - sx)
            dst[m, 1] = sy + t * (ey - sy)
            m += 1
    return m


@njit(cache=True, nogil=True)
def clip_polygon(verts, A, b, n_max):
    """Clip polygon ``verts`` by all half-planes ``A @ x <= b``; returns (buffer, count)."""
    cap = verts.shape[0] + A.shape[0] + 2
    if cap < n_max:
        cap = n_max
    buf0 = np.empty((cap, 2))
    buf1 = np.empty((cap, 2))
    n = verts.shape[0]
    buf0[:n] = verts
    for k in range(A.shape[0]):
        n = clip_halfplane(buf0, n, A[k, 0], A[k, 1], b[k], buf1)
        buf0, buf1 = buf1, buf0
        if n == 0:
            break
    return buf0, n
