"""The environment model E (paper 4.1, Fig. 4): SSV obstacles and steppable surfaces.

E holds

* obstacles: each a tuple of world-frame SSVs (several SSVs approximate one
  non-convex object); added, moved, updated and removed at run time (the
  vision system does this every ~30 ms);
* steppable surfaces: convex planar polygons (corner points, counter-clockwise
  seen from above, and the upward unit normal). The robot may step onto them;
  their edges are part of E as line-SSVs, since the robot can collide with them
  (Fig. 4). The body below a surface (e.g. a platform's sides) is *not* added
  automatically: only the edges are, as in the paper. :func:`environment_from_scenery`
  adds a scenario platform's side walls as an obstacle of their own.

Obstacle and surface ids share one namespace. Every change increments
:attr:`EnvironmentModel.version`; :meth:`EnvironmentModel.packed` caches the
packed SSV arrays until the next change. Frames: world W, z up, metres.
"""


from dataclasses import dataclass, field
import math
from typing import Iterable, Sequence, Union

import numpy as np

from lola.geometry.ssv import (
    SSV,
    LineSSV,
    PackedSSVs,
    TriangleSSV,
    min_distance_packed,
    pack_ssvs,
)
from lola.world.obstacle_motion import ObstacleMove, check_moves

ObjectId = Union[int, str]

#: Corners may deviate from the surface plane by at most this [m].
PLANARITY_TOLERANCE_M = 1e-6
#: Smallest z component of a surface's unit normal (steeper than ~87 deg is no surface).
MIN_SURFACE_NORMAL_Z = 0.05
#: Solid boxes use at most this many interior fill slices (see :func:`box_obstacle`).
MAX_BOX_FILL_SLICES = 32


def _check_id(obj_id: ObjectId, what: str) -> ObjectId:
    if isinstance(obj_id, bool) or not isinstance(obj_id, (int, str, np.integer)):
        raise ValueError(f"{what}: id must be an int or a str, got {obj_id!r}")
    return int(obj_id) if isinstance(obj_id, np.integer) else obj_id


def _rotation_z(yaw_rad: float) -> np.ndarray:
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@dataclass(frozen=True, eq=False)
class Obstacle:
    """One obstacle of E: a union of world-frame SSVs.

    id: unique key in the model (int or str); ssvs: non-empty tuple of SSVs,
    world frame W [m]; name: free text for logs and visualisation.
    convex: the union of the SSVs is convex (e.g. a box, :func:`box_obstacle`); then the
    ground projection of the obstacle is the convex hull of its SSVs' projections, and
    the invalid area of the next foothold uses one polygon for the whole obstacle
    instead of one per SSV (:func:`lola.geometry.ground.invalid_area`). Default False:
    the paper's per-SSV polygons (right for any shape).
    """

    id: ObjectId
    ssvs: tuple[SSV, ...]
    name: str = ""
    convex: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "id", _check_id(self.id, "Obstacle"))
        ssvs = tuple(self.ssvs)
        if not ssvs:
            raise ValueError(f"Obstacle {self.id!r}: needs at least one SSV")
        for s in ssvs:
            if not isinstance(s, SSV):
                raise ValueError(f"Obstacle {self.id!r}: not an SSV: {s!r}")
        object.__setattr__(self, "ssvs", ssvs)
        if not isinstance(self.convex, (bool, np.bool_)):
            raise ValueError(f"Obstacle {self.id!r}: convex must be a bool, got {self.convex!r}")
        object.__setattr__(self, "convex", bool(self.convex))

    def transformed(self, R: np.ndarray, p: np.ndarray) -> "Obstacle":
        """The obstacle with every SSV point x replaced by ``R @ x + p`` (world frame)."""
        return Obstacle(self.id, tuple(s.transformed(R, p) for s in self.ssvs), self.name,
                        self.convex)


@dataclass(frozen=True, eq=False)
class SteppableSurface:
    """A convex planar polygon the robot can step on (paper 4.1, Fig. 4).

    id: unique key in the model (int or str).
    corners_m: (n, 3) corner points in W [m], n >= 3, counter-clockwise seen
        from above (+z), convex, coplanar within PLANARITY_TOLERANCE_M.
    normal: unit normal pointing up (z > MIN_SURFACE_NORMAL_Z); None computes
        it from the corners (Newell's method). A given normal is normalised and
        must be normal to the corners' plane.
    name: free text.
    edge_radius_m: radius [m] of the line-SSVs that model the edges in E
        (default 0.0: the edges are exact segments; the robot's SSVs carry the
        safety margin).
    """

    id: ObjectId
    corners_m: np.ndarray
    normal: np.ndarray | None = None
    name: str = ""
    edge_radius_m: float = 0.0
    _edges: tuple[SSV, ...] = field(init=False, repr=False)
    _edge_xy: np.ndarray = field(init=False, repr=False)
    _edge_len: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        sid = _check_id(self.id, "SteppableSurface")
        object.__setattr__(self, "id", sid)
        what = f"SteppableSurface {sid!r}"
        C = np.array(self.corners_m, dtype=np.float64)
        if C.ndim != 2 or C.shape[1] != 3 or C.shape[0] < 3:
            raise ValueError(f"{what}: corners_m must have shape (n >= 3, 3), got {C.shape}")
        if not np.all(np.isfinite(C)):
            raise ValueError(f"{what}: corners must be finite")
        n_c = C.shape[0]
        E = np.roll(C, -1, axis=0) - C  # edge i: corner i -> corner i+1
        lengths = np.linalg.norm(E, axis=1)
        if np.any(lengths < 1e-9):
            raise ValueError(f"{what}: repeated consecutive corners")
        # Newell normal: positive z iff counter-clockwise seen from above.
        nxt = np.roll(C, -1, axis=0)
        newell = np.array(
            [
                np.sum((C[:, 1] - nxt[:, 1]) * (C[:, 2] + nxt[:, 2])),
                np.sum((C[:, 2] - nxt[:, 2]) * (C[:, 0] + nxt[:, 0])),
                np.sum((C[:, 0] - nxt[:, 0]) * (C[:, 1] + nxt[:, 1])),
            ]
        )
        if newell[2] <= 0.0:
            raise ValueError(
                f"{what}: corners must be counter-clockwise seen from above with positive "
                f"projected area (got signed projected area {0.5 * newell[2]:.3g} m^2)"
            )
        if self.normal is None:
            n = newell / np.linalg.norm(newell)
        else:
            n = np.array(self.normal, dtype=np.float64).reshape(-1)
            if n.shape != (3,) or not np.all(np.isfinite(n)) or np.linalg.norm(n) < 1e-12:
                raise ValueError(
                    f"{what}: normal must be a finite non-zero 3-vector, got {self.normal!r}"
                )
            n = n / np.linalg.norm(n)
        if n[2] <= MIN_SURFACE_NORMAL_Z:
            raise ValueError(
                f"{what}: normal must point up (z > {MIN_SURFACE_NORMAL_Z}), got {n.tolist()}"
            )
        off = (C - C.mean(axis=0)) @ n
        if np.max(np.abs(off)) > PLANARITY_TOLERANCE_M:
            raise ValueError(
                f"{what}: corners are not in one plane normal to {n.tolist()} "
                f"(max deviation {np.max(np.abs(off)):.3g} m)"
            )
        # Convexity of the xy projection: only left turns, winding once.
        exy = E[:, :2]
        enext = np.roll(exy, -1, axis=0)
        turn = exy[:, 0] * enext[:, 1] - exy[:, 1] * enext[:, 0]
        lxy = np.linalg.norm(exy, axis=1)
        scale = lxy * np.roll(lxy, -1)
        if np.any(turn < -1e-12 * scale) or np.any(lxy < 1e-12):
            raise ValueError(f"{what}: polygon is not convex (seen from above)")
        winding = np.sum(np.arctan2(turn, np.sum(exy * enext, axis=1))) / (2.0 * math.pi)
        if abs(winding - 1.0) > 1e-6:
            raise ValueError(f"{what}: polygon is self-intersecting (winds {winding:.2f} times)")
        C.setflags(write=False)
        n.setflags(write=False)
        object.__setattr__(self, "corners_m", C)
        object.__setattr__(self, "normal", n)
        r = float(self.edge_radius_m)
        if not math.isfinite(r) or r < 0.0:
            raise ValueError(
                f"{what}: edge_radius_m must be finite and >= 0, got {self.edge_radius_m!r}"
            )
        object.__setattr__(self, "edge_radius_m", r)
        object.__setattr__(
            self, "_edges", tuple(LineSSV(C[i], C[(i + 1) % n_c], r) for i in range(n_c))
        )
        exy = exy.copy()
        exy.setflags(write=False)
        object.__setattr__(self, "_edge_xy", exy)
        object.__setattr__(self, "_edge_len", lxy)

    @property
    def edge_ssvs(self) -> tuple[SSV, ...]:
        """The polygon's edges as line-SSVs (radius edge_radius_m), world frame."""
        return self._edges

    @property
    def corners_xy_m(self) -> np.ndarray:
        """(n, 2) corners projected to the ground [m], counter-clockwise."""
        return self.corners_m[:, :2]

    def contains_xy(self, x: float | np.ndarray, y: float | np.ndarray, tol_m: float = 0.0):
        """Whether (x, y) [m] lies in the polygon seen from above (boundary included).

        ``tol_m`` > 0 also accepts points up to that distance outside an edge
        (< 0 requires that margin inside). Works element-wise on arrays.
        """
        x = np.asarray(x, dtype=np.float64)
        y = np.asarray(y, dtype=np.float64)
        C = self.corners_m
        inside = np.ones(np.broadcast(x, y).shape, dtype=bool)
        for i in range(C.shape[0]):
            ex, ey = self._edge_xy[i]
            cross = ex * (y - C[i, 1]) - ey * (x - C[i, 0])
            inside &= cross >= -tol_m * self._edge_len[i]
        return bool(inside) if inside.ndim == 0 else inside

    def height_at(self, x: float | np.ndarray, y: float | np.ndarray):
        """Height z [m] of the surface's plane above (x, y) [m] (also outside the polygon)."""
        n, c = self.normal, self.corners_m[0]
        z = c[2] - (n[0] * (np.asarray(x) - c[0]) + n[1] * (np.asarray(y) - c[1])) / n[2]
        return float(z) if np.ndim(z) == 0 else z

    def foothold_pose(self, x: float, y: float, yaw_rad: float) -> tuple[np.ndarray, np.ndarray]:
        """Pose of a foothold at (x, y) [m] with heading ``yaw_rad`` on this surface.

        Returns (p_W (3,) [m], R_WF (3, 3)): the point on the plane above (x, y),
        and the foot orientation with z axis along the normal and x axis the
        in-plane direction whose ground projection has heading yaw (the yaw
        direction projected vertically onto the plane); y = z cross x.
        Does not check containment (see :meth:`contains_xy`).
        """
        n = self.normal
        c, s = math.cos(yaw_rad), math.sin(yaw_rad)
        xf = np.array([c, s, -(n[0] * c + n[1] * s) / n[2]])
        xf /= np.linalg.norm(xf)
        yf = np.cross(n, xf)
        return np.array([x, y, self.height_at(x, y)]), np.column_stack([xf, yf, n])


class EnvironmentModel:
    """The environment model E: obstacles and steppable surfaces in W.

    Mutable; every change increments :attr:`version`. Systems that publish E
    should publish :meth:`copy` (cheap: obstacles and surfaces are immutable)
    so that later changes do not reach consumers.
    """

    def __init__(
        self,
        obstacles: Iterable[Obstacle] = (),
        surfaces: Iterable[SteppableSurface] = (),
    ) -> None:
        self._obstacles: dict[ObjectId, Obstacle] = {}
        self._surfaces: dict[ObjectId, SteppableSurface] = {}
        self._version = 0
        self._cache_version = -1
        self._cache: tuple[tuple[SSV, ...], tuple[ObjectId, ...], PackedSSVs] | None = None
        for o in obstacles:
            self.add_obstacle(o)
        for s in surfaces:
            self.add_surface(s)

    # -- bookkeeping ---------------------------------------------------------

    @property
    def version(self) -> int:
        """Change counter: incremented by every add, move, update and remove."""
        return self._version

    def _changed(self) -> None:
        self._version += 1

    def _check_new_id(self, obj_id: ObjectId) -> None:
        if obj_id in self._obstacles or obj_id in self._surfaces:
            raise ValueError(f"EnvironmentModel: id {obj_id!r} is already used")

    def copy(self) -> "EnvironmentModel":
        """An independent model with the same contents, version and cache."""
        other = EnvironmentModel.__new__(EnvironmentModel)
        other._obstacles = dict(self._obstacles)
        other._surfaces = dict(self._surfaces)
        other._version = self._version
        other._cache_version = self._cache_version
        other._cache = self._cache
        return other

    # -- obstacles -----------------------------------------------------------

    def add_obstacle(self, obstacle: Obstacle) -> None:
        """Add an obstacle; ValueError if its id is already used."""
        if not isinstance(obstacle, Obstacle):
            raise ValueError(f"add_obstacle: not an Obstacle: {obstacle!r}")
        self._check_new_id(obstacle.id)
        self._obstacles[obstacle.id] = obstacle
        self._changed()

    def obstacle(self, obj_id: ObjectId) -> Obstacle:
        """The obstacle with this id; ValueError if there is none."""
        try:
            return self._obstacles[obj_id]
        except KeyError:
            raise ValueError(f"EnvironmentModel: no obstacle with id {obj_id!r}") from None

    def update_obstacle(self, obj_id: ObjectId, ssvs: Sequence[SSV],
                        convex: bool | None = None) -> None:
        """Replace the SSVs (world frame) of an existing obstacle; ``convex`` None keeps
        its flag (see :class:`Obstacle`)."""
        old = self.obstacle(obj_id)
        self._obstacles[obj_id] = Obstacle(obj_id, tuple(ssvs), old.name,
                                           old.convex if convex is None else convex)
        self._changed()

    def move_obstacle(self, obj_id: ObjectId, R: np.ndarray, p: np.ndarray) -> None:
        """Apply the rigid motion x -> R @ x + p (world frame, R a rotation) to an
        obstacle's current SSVs. The motion is relative to where it is now."""
        self._obstacles[obj_id] = self.obstacle(obj_id).transformed(R, p)
        self._changed()

    def remove_obstacle(self, obj_id: ObjectId) -> None:
        """Remove an obstacle; ValueError if there is none with this id."""
        self.obstacle(obj_id)
        del self._obstacles[obj_id]
        self._changed()

    @property
    def obstacles(self) -> tuple[Obstacle, ...]:
        """All obstacles, in insertion order."""
        return tuple(self._obstacles.values())

    # -- surfaces ------------------------------------------------------------

    def add_surface(self, surface: SteppableSurface) -> None:
        """Add a steppable surface (its edges join E as line-SSVs)."""
        if not isinstance(surface, SteppableSurface):
            raise ValueError(f"add_surface: not a SteppableSurface: {surface!r}")
        self._check_new_id(surface.id)
        self._surfaces[surface.id] = surface
        self._changed()

    def surface(self, obj_id: ObjectId) -> SteppableSurface:
        """The surface with this id; ValueError if there is none."""
        try:
            return self._surfaces[obj_id]
        except KeyError:
            raise ValueError(f"EnvironmentModel: no surface with id {obj_id!r}") from None

    def remove_surface(self, obj_id: ObjectId) -> None:
        """Remove a surface; ValueError if there is none with this id."""
        self.surface(obj_id)
        del self._surfaces[obj_id]
        self._changed()

    @property
    def surfaces(self) -> tuple[SteppableSurface, ...]:
        """All steppable surfaces, in insertion order."""
        return tuple(self._surfaces.values())

    def surface_at(self, x: float, y: float, tol_m: float = 0.0) -> SteppableSurface | None:
        """The highest surface (plane height at (x, y)) whose polygon contains
        (x, y) [m] seen from above, or None: flat ground z = 0."""
        best, best_z = None, -math.inf
        for s in self._surfaces.values():
            if s.contains_xy(x, y, tol_m):
                z = s.height_at(x, y)
                if z > best_z:
                    best, best_z = s, z
        return best

    def ground_height_at(self, x: float, y: float) -> float:
        """Height [m] of the highest surface at (x, y), 0.0 on flat ground."""
        s = self.surface_at(x, y)
        return 0.0 if s is None else s.height_at(x, y)

    # -- SSV views -----------------------------------------------------------

    def _refresh(self) -> tuple[tuple[SSV, ...], tuple[ObjectId, ...], PackedSSVs]:
        if self._cache is None or self._cache_version != self._version:
            ssvs: list[SSV] = []
            owners: list[ObjectId] = []
            group: list[int] = []  # convex obstacles: their index; otherwise -1
            for k, o in enumerate(self._obstacles.values()):
                ssvs.extend(o.ssvs)
                owners.extend([o.id] * len(o.ssvs))
                group.extend([k if o.convex else -1] * len(o.ssvs))
            for s in self._surfaces.values():
                # the edges of a surface one can step onto: never one convex obstacle
                ssvs.extend(s.edge_ssvs)
                owners.extend([s.id] * len(s.edge_ssvs))
                group.extend([-1] * len(s.edge_ssvs))
            self._cache = (tuple(ssvs), tuple(owners),
                           pack_ssvs(ssvs, np.array(group, dtype=np.int64)))
            self._cache_version = self._version
        return self._cache

    def all_ssvs(self) -> tuple[SSV, ...]:
        """Every SSV of E (world frame): obstacles' SSVs, then surface edges."""
        return self._refresh()[0]

    def ssv_owner_ids(self) -> tuple[ObjectId, ...]:
        """For each SSV of :meth:`all_ssvs`, the id of its obstacle or surface."""
        return self._refresh()[1]

    def packed(self) -> PackedSSVs:
        """:meth:`all_ssvs` packed for numba queries; cached until the next change. Its
        ``group`` marks the SSVs of each convex obstacle (:class:`Obstacle` ``convex``)."""
        return self._refresh()[2]

    def min_distance(
        self, robot: PackedSSVs
    ) -> tuple[float, int, ObjectId | None, np.ndarray, np.ndarray]:
        """Smallest signed distance [m] between the robot's SSVs and E.

        Returns (d, robot_index, owner_id, p_robot, p_env) with witness points in
        W as in :func:`lola.geometry.ssv.ssv_distance`; (inf, -1, None, 0, 0) if
        either side is empty.
        """
        _, owners, packed = self._refresh()
        d, i, j, pa, pb = min_distance_packed(robot, packed)
        return d, i, (owners[j] if j >= 0 else None), pa, pb


def box_obstacle(
    obj_id: ObjectId,
    center: Sequence[float] | np.ndarray,
    size: Sequence[float] | np.ndarray,
    yaw: float = 0.0,
    radius_m: float = 0.0,
    *,
    name: str = "",
    solid: bool | None = None,
    sides_only: bool = False,
) -> Obstacle:
    """A box obstacle made of triangle-SSVs.

    center: (3,) box centre in W [m]; size: (3,) edge lengths along the box's
    own x, y, z axes [m]; yaw: rotation about W's z axis [rad]; radius_m: SSV
    radius [m] (inflation of the box).

    The obstacle is flagged ``convex`` (its ground projection is one rectangle: see
    :class:`Obstacle`). The 6 faces are 12 triangles of radius ``radius_m``. With ``radius_m > 0``
    (and ``solid`` None or True) interior slices (2 triangles each, spanning the
    box, normal to its shortest side) fill the part of the box farther than
    ``radius_m`` from the faces, so the SSV union is exactly the box grown by
    ``radius_m`` (a rounded box) and every interior point has distance <= 0.
    The slice count is ceil((h - r) / r) for the half shortest side h, at most
    MAX_BOX_FILL_SLICES (else ValueError: increase radius_m or pass
    solid=False). With ``radius_m == 0`` (or solid=False) the union is the
    box's surface only: distances of shapes outside the box are exact, but a
    shape wholly inside it is not seen; solid=True with radius 0 is an error.

    ``sides_only``: only the 4 side faces (8 triangles, no top, bottom or fill), flagged
    not convex: the side walls of a platform whose top is a steppable surface. Each wall
    triangle then has its own ground polygon, a strip along the footprint's edge, so the
    top stays a valid foothold area (:func:`lola.geometry.ground.invalid_area`).
    """
    c = np.array(center, dtype=np.float64).reshape(-1)
    sz = np.array(size, dtype=np.float64).reshape(-1)
    if c.shape != (3,) or sz.shape != (3,) or not np.all(np.isfinite(np.r_[c, sz])):
        raise ValueError(
            f"box_obstacle: center and size must be finite 3-vectors, got {center!r}, {size!r}"
        )
    if np.any(sz <= 0.0):
        raise ValueError(f"box_obstacle: size must be positive, got {sz.tolist()}")
    if not math.isfinite(yaw):
        raise ValueError(f"box_obstacle: yaw must be finite, got {yaw!r}")
    r = float(radius_m)
    if not math.isfinite(r) or r < 0.0:
        raise ValueError(f"box_obstacle: radius_m must be finite and >= 0, got {radius_m!r}")
    if solid is None:
        solid = r > 0.0 and not sides_only
    if solid and sides_only:
        raise ValueError("box_obstacle: sides_only has no interior fill (solid must be False)")
    if solid and r == 0.0:
        raise ValueError(
            "box_obstacle: a solid box needs radius_m > 0 (zero-radius triangles have no volume)"
        )
    h = 0.5 * sz
    R = _rotation_z(yaw)

    def W(pb: np.ndarray) -> np.ndarray:
        return R @ pb + c

    tris: list[SSV] = []

    def rect(p0, p1, p2, p3) -> None:
        q = [W(np.asarray(p, dtype=np.float64)) for p in (p0, p1, p2, p3)]
        tris.append(TriangleSSV(q[0], q[1], q[2], r))
        tris.append(TriangleSSV(q[0], q[2], q[3], r))

    for k in range(2 if sides_only else 3):  # k = 2: the top and bottom faces
        i, j = (k + 1) % 3, (k + 2) % 3  # (i, j, k) cyclic: e_i x e_j = e_k
        for sgn in (-1.0, 1.0):
            corners = []
            for a, b in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
                p = np.zeros(3)
                p[i], p[j], p[k] = a * h[i], b * h[j], sgn * h[k]
                corners.append(p)
            if sgn < 0:
                corners.reverse()  # outward normal (orientation is cosmetic for SSVs)
            rect(*corners)
    if solid:
        k = int(np.argmin(h))
        i, j = (k + 1) % 3, (k + 2) % 3
        band = h[k] - r  # |coordinate k| < band is farther than r from the two big faces
        n_fill = int(math.ceil(band / r)) if band > 0.0 else 0
        if n_fill > MAX_BOX_FILL_SLICES:
            raise ValueError(
                f"box_obstacle: radius_m {r} m needs {n_fill} fill slices for a solid box of "
                f"size {sz.tolist()} (max {MAX_BOX_FILL_SLICES}); "
                "increase radius_m or pass solid=False"
            )
        for m in range(n_fill):
            zk = -band + (m + 0.5) * 2.0 * band / n_fill
            corners = []
            for a, b in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
                p = np.zeros(3)
                p[i], p[j], p[k] = a * h[i], b * h[j], zk
                corners.append(p)
            rect(*corners)
    return Obstacle(obj_id, tuple(tris), name, convex=not sides_only)


@dataclass
class BoxObstacle:
    """A box obstacle on the ground (scenario field ``obstacles``)."""

    #: Name of its geometry in the plant (and of the obstacle in E).
    name: str = "obstacle"
    #: Box centre in W [m].
    center_m: list[float] = field(default_factory=lambda: [0.5, 0.0, 0.1])
    #: Edge lengths along the box's own x, y, z axes [m].
    size_m: list[float] = field(default_factory=lambda: [0.1, 0.4, 0.2])
    #: Rotation about W's z axis [deg].
    yaw_deg: float = 0.0
    #: Horizontal moves during the run (lola.world.obstacle_motion); empty: it stands.
    moves: list[ObstacleMove] = field(default_factory=list)


@dataclass
class PlatformConfig:
    """A box standing on the ground whose top is a steppable surface (scenario field
    ``platforms``). Top height: ``center_m[2] + size_m[2] / 2``."""

    #: Name of its geometry in the plant (and of its surface and side walls in E).
    name: str = "platform"
    #: Box centre in W [m] (as :class:`BoxObstacle`); its bottom must be on the ground.
    center_m: list[float] = field(default_factory=lambda: [0.6, 0.0, 0.05])
    #: Edge lengths along the box's own x, y, z axes [m].
    size_m: list[float] = field(default_factory=lambda: [0.4, 0.6, 0.1])
    #: Rotation about W's z axis [deg].
    yaw_deg: float = 0.0


@dataclass
class CylinderObstacle:
    """A cylinder with a vertical axis standing on the ground (scenario field
    ``cylinders``)."""

    #: Name of its geometry in the plant (and of the obstacle in E).
    name: str = "cylinder"
    #: Centre of the cylinder (the middle of its axis) in W [m]; its bottom must be on the
    #: ground.
    center_m: list[float] = field(default_factory=lambda: [0.5, 0.3, 0.25])
    #: Radius [m].
    radius_m: float = 0.05
    #: Height [m] (length of the axis).
    height_m: float = 0.5


#: A platform's or cylinder's bottom may be at most this far from the ground z = 0 [m].
ON_GROUND_TOLERANCE_M = 1e-3


def platform_surface(obj_id: ObjectId, p: PlatformConfig) -> SteppableSurface:
    """The top rectangle of platform ``p`` as a steppable surface: corners
    counter-clockwise seen from above, normal +z."""
    c = np.asarray(p.center_m, dtype=np.float64)
    hx, hy, hz = 0.5 * np.asarray(p.size_m, dtype=np.float64)
    R = _rotation_z(math.radians(p.yaw_deg))
    local = np.array([[-hx, -hy, hz], [hx, -hy, hz], [hx, hy, hz], [-hx, hy, hz]])
    return SteppableSurface(obj_id, local @ R.T + c, np.array([0.0, 0.0, 1.0]), name=p.name)


def cylinder_obstacle(obj_id: ObjectId, c: CylinderObstacle) -> Obstacle:
    """One line-SSV (a capsule) that contains cylinder ``c``: its axis from the bottom
    centre to the top centre, radius ``c.radius_m``. The side is exact; the union exceeds
    the cylinder only by the half-spheres beyond its ends: above the top by at most the
    radius (a volume overhead of 2/3 pi r^3, the fraction 2 r / (3 h) of the cylinder),
    and below the bottom, inside the ground."""
    p = np.asarray(c.center_m, dtype=np.float64)
    half = np.array([0.0, 0.0, 0.5 * c.height_m])
    return Obstacle(obj_id, (LineSSV(p - half, p + half, float(c.radius_m)),), c.name,
                    convex=True)


def environment_from_scenery(boxes: Iterable[BoxObstacle] = (),
                             platforms: Iterable[PlatformConfig] = (),
                             cylinders: Iterable[CylinderObstacle] = ()) -> EnvironmentModel:
    """E from the scenario's ``obstacles`` (boxes), ``platforms`` and ``cylinders``.

    Ids: box i is ``i`` (int), cylinder i ``"cylinders[i]"``; platform i gives the
    steppable surface ``"platforms[i]"`` (its top) and the obstacle
    ``"platforms[i].sides"``: its 4 side walls (:func:`box_obstacle` ``sides_only``), so
    that a leg cannot pass through its sides below the top edges, while a foothold on
    the top is not made invalid by the platform's own body. Insertion order: boxes,
    cylinders, platforms' side walls (the surfaces' edges follow all obstacles in
    :meth:`EnvironmentModel.all_ssvs`)."""
    env = EnvironmentModel()
    for i, b in enumerate(boxes):
        env.add_obstacle(box_obstacle(i, b.center_m, b.size_m, math.radians(b.yaw_deg),
                                      name=b.name))
    for i, c in enumerate(cylinders):
        env.add_obstacle(cylinder_obstacle(f"cylinders[{i}]", c))
    platforms = list(platforms)
    for i, p in enumerate(platforms):
        env.add_obstacle(box_obstacle(f"platforms[{i}].sides", p.center_m, p.size_m,
                                      math.radians(p.yaw_deg), name=p.name,
                                      sides_only=True))
    for i, p in enumerate(platforms):
        env.add_surface(platform_surface(f"platforms[{i}]", p))
    return env


def _check_vector3(name: str, value: list[float], positive: bool = False) -> None:
    ok = len(value) == 3 and all(math.isfinite(v) and (v > 0 or not positive) for v in value)
    if not ok:
        raise ValueError(f"{name} needs 3 {'positive' if positive else 'finite'} values, "
                         f"got {value}")


def _check_on_ground(what: str, bottom_z_m: float) -> None:
    if abs(bottom_z_m) > ON_GROUND_TOLERANCE_M:
        raise ValueError(
            f"center_m must put the {what}'s bottom on the ground (z = 0 within "
            f"{ON_GROUND_TOLERANCE_M * 1e3:g} mm), got bottom z = {bottom_z_m:.4g} m")


def check_box_obstacle(o: BoxObstacle | PlatformConfig) -> None:
    """Raise ValueError, naming the field, for a box (or a platform's box) that cannot be
    built."""
    _check_vector3("center_m", o.center_m)
    _check_vector3("size_m", o.size_m, positive=True)
    if not math.isfinite(o.yaw_deg):
        raise ValueError(f"yaw_deg must be finite, got {o.yaw_deg}")
    check_moves(o.center_m, getattr(o, "moves", []))


def check_platform(p: PlatformConfig) -> None:
    """Raise ValueError, naming the field, for a platform that cannot be built or does
    not stand on the ground."""
    check_box_obstacle(p)
    _check_on_ground("platform", p.center_m[2] - 0.5 * p.size_m[2])


def check_cylinder_obstacle(c: CylinderObstacle) -> None:
    """Raise ValueError, naming the field, for a cylinder that cannot be built or does
    not stand on the ground."""
    _check_vector3("center_m", c.center_m)
    for name in ("radius_m", "height_m"):
        value = getattr(c, name)
        if not (math.isfinite(value) and value > 0):
            raise ValueError(f"{name} must be positive and finite, got {value}")
    _check_on_ground("cylinder", c.center_m[2] - 0.5 * c.height_m)
