"""Safe regions: paper Algorithm 1 (6.2.3) and the closest point in a set of convex regions.

``find_convex_regions`` divides the valid area ``A_S = search_area - union(invalid)`` into
convex valid regions ``C_V`` (possibly overlapping). The invalid polygons exclude their
*interiors*: a region may touch an invalid polygon's boundary. All coordinates are in the
caller's ground-plane frame, in metres.

Algorithm (per seed ``p``, paper Fig. 12): start with the search area; repeat: take the
active invalid polygon whose boundary is closest to ``p``, add the supporting line of its
closest edge (oriented to keep ``p``) as an inequality, clip the region, and deactivate
every invalid polygon whose interior no longer meets the region; stop when none is active.
The closest edge of a convex polygon that does not contain ``p`` separates ``p`` from it
(at a vertex, of the two adjacent edges the one ``p`` violates most), so each added line
removes its polygon, and a region needs at most one line per invalid polygon.

Seeds: ``first_seed`` (the ideal foothold), then a grid of spacing ``seed_spacing`` over the
search area; a seed is skipped if invalid or already inside a found region ("remove C_Vk
from A_S"). Refinement (not in the paper, on by default): a region grown from ``p``
contains the whole cell of ``p`` in the arrangement of all edge lines (invalid polygons and
search area), so Algorithm 1 covers ``A_S`` exactly if every valid cell holds a seed.
Every bounded cell has a corner at the intersection of two lines, inside one of the four
quadrants the two lines form; after the grid, extra seeds are therefore tried at distance
``REFINE_OFFSET_M`` along the four quadrant bisectors of every line intersection inside the
search area (skipped when the intersection is invalid or deep inside a found region).
Valid area missed this way lies in cells thinner than ``REFINE_OFFSET_M`` (negligible).
Only intersections that can be corners of the uncovered valid area are tried: on a line
that bounds no region so far (an edge line, not a search-area or cut line) only those within
the extent of its edges. The
grid seeds make the regions big; the refinement closes slivers that the grid misses
(measured on 1000 random scenes of ``safe_foothold.random_scene``, raster 4 mm: plain
Algorithm 1 covers at worst 97.8 % of the valid area, 11 scenes below 99 %; with the
refinement no valid raster point was left uncovered).

Bad input and empty results (choices): NaN/inf or degenerate polygons, a non-positive or
too fine ``seed_spacing`` and NaN in ``first_seed`` raise ``ValueError``. A ``first_seed``
outside the search area or inside an invalid polygon (tolerance 1e-9 m) raises
``ValueError`` only if the valid area is not empty; if it is empty (or of zero area: only
seams and touching boundaries are left) the result is ``[]``. Regions thinner than
``MIN_REGION_AREA_M2`` (e.g. grown from a seed on a seam) are dropped.
``closest_point_in_regions([], x)`` raises ``ValueError`` (there is no valid point);
``lola.geometry.safe_foothold.find_safe_foothold`` returns ``None`` instead.

Speed: all loops are numba kernels over packed arrays (polygons as padded vertex / normal /
offset arrays). ``find_convex_regions_packed`` returns the precomputed
:class:`PackedRegions` directly (also accepts packed invalid polygons, e.g.
``InvalidArea.packed()``); lists returned by ``find_convex_regions`` are pre-registered in
the packing cache of ``closest_point_in_regions``. Inside the kernel the region store has a
fixed capacity (the kernel reruns with a larger one if it overflows), seeds of a grid row
are tested against per-row intervals of the regions, the line pairs of the refinement are
filtered branch-free, and the four refinement candidates of an intersection are tested
on the few edges through it: all with the same decisions as the plain point tests.
"""

from __future__ import annotations

import math
from typing import Sequence

import numba
import numpy as np

from lola.geometry.polygon import (
    ConvexPolygon,
)
from lola.geometry.region_search import closest_into, first_nonfinite, regions_all

__all__ = [
    "find_convex_regions",
    "find_convex_regions_packed",
    "closest_point_in_regions",
    "PackedRegions",
    "pack_polygons",
    "DEFAULT_SEED_SPACING_M",
    "REFINE_OFFSET_M",
]


#: Default seed grid spacing [m] (brief: 0.02 m).
DEFAULT_SEED_SPACING_M = 0.02
#: Distance of the refinement seeds from their line intersection [m].
REFINE_OFFSET_M = 1e-6
#: Regions with a smaller area are dropped [m^2].
MIN_REGION_AREA_M2 = 1e-12
#: Tolerance [m] for accepting the user's first seed as valid.
FIRST_SEED_TOL_M = 1e-9
#: Seed grids larger than this are refused (spacing too fine for the search area).
MAX_GRID_SEEDS = 4_000_000


# ===================================================================== packing
def pack_polygons(polygons: Sequence[ConvexPolygon]):
    """Pack polygons into padded arrays ``(V, A, b, n)``: ``V`` (P, N, 2) vertices, ``A``
    (P, N, 2) unit outward normals, ``b`` (P, N) offsets, ``n`` (P,) int64 vertex counts."""
    P = len(polygons)
    N = max((p.n_edges for p in polygons), default=3)
    V = np.zeros((P, N, 2))
    A = np.zeros((P, N, 2))
    b = np.zeros((P, N))
    n = np.zeros(P, dtype=np.int64)
    for k, p in enumerate(polygons):
        m = p.n_edges
        V[k, :m] = p.vertices
        A[k, :m] = p.A
        b[k, :m] = p.b
        n[k] = m
    return V, A, b, n


def checked_polygon(p, name: str) -> ConvexPolygon:
    if isinstance(p, ConvexPolygon):
        return p
    try:
        return ConvexPolygon(p)
    except ValueError as err:
        raise ValueError(f"{name}: {err}") from None


def checked_point(x, name: str) -> np.ndarray:
    try:
        x = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} is not a numeric point") from None
    if x.shape != (2,):
        raise ValueError(f"{name} must have shape (2,), got {x.shape}")
    a, b = x.tolist()
    if not (math.isfinite(a) and math.isfinite(b)):
        raise ValueError(f"{name} contains NaN or inf: {x}")
    return x


# ===================================================================== public API
class PackedRegions:
    """Convex regions packed for fast closest-point queries (immutable).

    ``data`` (R, N, 5): per region and edge i: vertex i (x, y) [m], unit outward normal of
    edge i -> i+1, offset b [m]; ``counts`` (R,) vertex counts; ``regions`` the polygons
    (built on first access when made by :func:`find_convex_regions_packed`).
    """

    __slots__ = ("data", "counts", "_regions", "_props")

    def __init__(self, regions: Sequence[ConvexPolygon]) -> None:
        regions = tuple(checked_polygon(r, f"regions[{i}]") for i, r in enumerate(regions))
        if not regions:
            raise ValueError("PackedRegions: no regions (the valid area is empty)")
        V, A, b, n = pack_polygons(regions)
        self._set(np.concatenate((V, A, b[:, :, None]), axis=2), n, regions, None)

    def _set(self, data, counts, regions, props) -> None:
        self.data = np.ascontiguousarray(data)
        self.counts = np.ascontiguousarray(counts, dtype=np.int64)
        self.data.setflags(write=False)
        self.counts.setflags(write=False)
        self._regions = regions
        self._props = props

    @classmethod
    def _from_data(cls, data, counts, props) -> "PackedRegions":
        """From kernel output (taken over, made read-only): data (R, N, 5), counts (R,),
        props (R, 3)."""
        obj = cls.__new__(cls)
        obj._set(data, counts, None, props)
        return obj

    @property
    def regions(self) -> tuple[ConvexPolygon, ...]:
        """The regions as ConvexPolygon (same order as the packed rows)."""
        if self._regions is None:
            d = self.data
            RV = np.ascontiguousarray(d[:, :, 0:2])
            RA = np.ascontiguousarray(d[:, :, 2:4])
            Rb = np.ascontiguousarray(d[:, :, 4])
            for arr in (RV, RA, Rb):
                arr.setflags(write=False)
            S = self._props.tolist()
            # row slices RV[r, :n] are read-only C-contiguous views of the three copies
            self._regions = tuple([
                ConvexPolygon._from_readonly(RV[r, :n], RA[r, :n], Rb[r, :n], S[r])
                for r, n in enumerate(self.counts.tolist())
            ])
        return self._regions

    def __len__(self) -> int:
        return int(self.counts.shape[0])

    def closest_point(self, x) -> tuple[np.ndarray, int]:
        """Closest point [m] to ``x`` (2,) in the union of the regions and its region index
        (``x`` itself and the first region containing it if ``x`` is inside one)."""
        return closest_point_in_regions(self, x)


_CLOSEST_ENTRY = None


def _closest_entry():
    """``closest_into`` for PackedRegions' array types, called without numba's per-call
    type dispatch (half of the call's overhead; the arrays of a PackedRegions always have
    these types: C-contiguous read-only float64 (R, N, 5) and int64 (R,), and ``out`` is a
    fresh float64 (2,)). The entry point converts px, py with ``float()`` and raises
    TypeError for anything that is not a number."""
    global _CLOSEST_ENTRY
    if _CLOSEST_ENTRY is None:
        data = np.zeros((1, 3, 5))
        data[0, :, :2] = ((0.0, 0.0), (1.0, 0.0), (0.0, 1.0))
        counts = np.full(1, 3, dtype=np.int64)
        data.setflags(write=False)
        counts.setflags(write=False)
        out = np.empty(2)
        closest_into(data, counts, 0.0, 0.0, out)  # compiles or loads this signature
        sig = (numba.typeof(data), numba.typeof(counts), numba.float64, numba.float64,
               numba.typeof(out))
        cres = closest_into.overloads.get(sig)
        _CLOSEST_ENTRY = closest_into if cres is None else cres.entry_point
    return _CLOSEST_ENTRY


_PACK_CACHE: dict[tuple, PackedRegions] = {}
_PACK_CACHE_SIZE = 16


def _cache_put(key: tuple, pk: PackedRegions) -> None:
    if len(_PACK_CACHE) >= _PACK_CACHE_SIZE:
        _PACK_CACHE.pop(next(iter(_PACK_CACHE)))
    # the cached PackedRegions holds the polygons, so their ids cannot be reused meanwhile
    _PACK_CACHE[key] = pk


def _packed(regions) -> PackedRegions:
    if isinstance(regions, PackedRegions):
        return regions
    key = tuple(map(id, regions))
    pk = _PACK_CACHE.get(key)
    if pk is not None:
        return pk
    pk = PackedRegions(regions)  # raises ValueError on an empty list
    _cache_put(key, pk)
    return pk


def closest_point_in_regions(
    regions: "Sequence[ConvexPolygon] | PackedRegions", x
) -> tuple[np.ndarray, int]:
    """Closest point [m] to ``x`` (2,) in the union of convex ``regions`` (exact Euclidean
    projection onto each region, best of all) and the index of its region.

    ``regions``: a list of ConvexPolygon (packed on first use and cached by the identity of
    its polygons; lists returned by :func:`find_convex_regions` are cached already) or a
    :class:`PackedRegions`. Raises ``ValueError`` if ``regions`` is empty (no valid point
    exists) or ``x`` contains NaN/inf.
    """
    pk = regions if type(regions) is PackedRegions else _packed(regions)
    out = np.empty(2)
    try:
        px, py = x.tolist() if type(x) is np.ndarray else x
        r = (_CLOSEST_ENTRY or _closest_entry())(pk.data, pk.counts, px, py, out)
    except (TypeError, ValueError):
        raise ValueError(f"closest_point_in_regions: x must have 2 entries, both numbers, "
                         f"got {x!r}") from None
    if r == -2:
        raise ValueError(f"closest_point_in_regions: x contains NaN or inf: {x}")
    return out, r


def _check_packed(invalid, name="invalid"):
    try:
        V, A, b, n = invalid
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected packed arrays (V, A, b, n)") from None
    V = np.ascontiguousarray(V, dtype=float)
    A = np.ascontiguousarray(A, dtype=float)
    b = np.ascontiguousarray(b, dtype=float)
    n = np.ascontiguousarray(n, dtype=np.int64)
    P = n.shape[0] if n.ndim == 1 else -1
    if (P < 0 or V.ndim != 3 or V.shape[0] != P or V.shape[2] != 2 or A.shape != V.shape
            or b.shape != V.shape[:2]):
        raise ValueError(f"{name}: packed arrays have inconsistent shapes "
                         f"V {V.shape}, A {A.shape}, b {b.shape}, n {n.shape}")
    k = first_nonfinite(V, A, b, n)
    if k == -2:
        raise ValueError(f"{name}: vertex counts must be in [3, {V.shape[1]}], got {n.tolist()}")
    if k >= 0:
        raise ValueError(f"{name}: polygon {k} contains NaN or inf")
    return V, A, b, n


def _regions_arrays(search_area, invalid, first_seed, seed_spacing, refine):
    """Validated inputs -> kernel output (data (R, N, 5), counts (R,), props (R, 3))."""
    search_area = checked_polygon(search_area, "search_area")
    if (isinstance(invalid, tuple) and len(invalid) == 4 and isinstance(invalid[0], np.ndarray)
            and invalid[0].ndim == 3):
        oV, oA, ob, on = _check_packed(invalid)
    else:
        oV, oA, ob, on = pack_polygons(
            [checked_polygon(p, f"invalid[{i}]") for i, p in enumerate(invalid)])
    if not (isinstance(seed_spacing, (int, float)) and math.isfinite(seed_spacing)
            and seed_spacing > 0.0):
        raise ValueError(f"seed_spacing must be a positive finite number, got {seed_spacing}")
    first = checked_point(first_seed, "first_seed") if first_seed is not None else None
    return regions_checked(search_area.vertices, search_area.A, search_area.b,
                            (oV, oA, ob, on), first, float(seed_spacing), bool(refine),
                            search_area)


def regions_checked(sV, sA, sb, invalid, first, seed_spacing, refine, search_area=None):
    """Algorithm 1 on checked inputs: the domain's ccw vertices, unit outward normals and
    offsets, packed invalid polygons, the first seed ((2,) finite or None). Returns
    (data, counts, props); raises the ValueErrors of :func:`find_convex_regions` for too
    fine a spacing and an invalid first seed."""
    oV, oA, ob, on = invalid
    has_first = first is not None
    data, counts, props, status, n_grid = regions_all(
        first if has_first else _NO_POINT, has_first, sV, sA, sb, oV, oA, ob, on,
        seed_spacing, refine, REFINE_OFFSET_M, MIN_REGION_AREA_M2, FIRST_SEED_TOL_M,
        MAX_GRID_SEEDS)
    if status == 2:
        raise ValueError(
            f"seed_spacing {seed_spacing} m gives {n_grid} grid seeds over the search area "
            f"(limit {MAX_GRID_SEEDS})"
        )
    if status == 1 and len(counts) > 0:
        if search_area is None:
            search_area = ConvexPolygon._from_clean(sV, sA, sb)
        where = ("outside the search area"
                 if not search_area.contains(first, tol=FIRST_SEED_TOL_M)
                 else "inside an invalid polygon")
        raise ValueError(f"first_seed {first.tolist()} is not valid: it is {where}")
    return data, counts, props


_NO_POINT = np.zeros(2)


def find_convex_regions(
    search_area: ConvexPolygon,
    invalid: Sequence[ConvexPolygon],
    first_seed,
    seed_spacing: float = DEFAULT_SEED_SPACING_M,
    refine: bool = True,
) -> list[ConvexPolygon]:
    """Paper Algorithm 1: convex valid regions covering ``search_area`` minus the interiors
    of the ``invalid`` polygons (frame of the inputs, metres).

    invalid: ConvexPolygons (or anything ConvexPolygon accepts), or packed arrays
        ``(V, A, b, n)`` as from :func:`pack_polygons` / ``InvalidArea.packed()``.
    first_seed: the ideal foothold (2,) [m], grown first; ``None`` for grid seeds only.
    seed_spacing: seed grid spacing [m].
    refine: add the line-intersection seeds that close slivers the grid misses (module doc).

    Returns the regions (possibly overlapping; ``[]`` if the valid area is empty or has
    zero area); the first one contains ``first_seed`` unless its region is degenerate.
    Raises ``ValueError`` for NaN/degenerate input, a non-positive spacing, or a
    ``first_seed`` that is outside the search area or inside an invalid polygon while the
    valid area is not empty.
    """
    data, counts, props = _regions_arrays(search_area, invalid, first_seed, seed_spacing,
                                          refine)
    if len(counts) == 0:
        return []
    pk = PackedRegions._from_data(data, counts, props)
    RV = np.ascontiguousarray(data[:, :, 0:2])
    RA = np.ascontiguousarray(data[:, :, 2:4])
    Rb = np.ascontiguousarray(data[:, :, 4])
    for arr in (RV, RA, Rb):
        arr.setflags(write=False)
    # row slices RV[r, :n] are read-only C-contiguous views: no copies
    S = props.tolist()
    regions = [ConvexPolygon._from_readonly(RV[r, :n], RA[r, :n], Rb[r, :n], S[r])
               for r, n in enumerate(counts.tolist())]
    pk._regions = tuple(regions)
    _cache_put(tuple(map(id, regions)), pk)
    return regions


def find_convex_regions_packed(
    search_area: ConvexPolygon,
    invalid,
    first_seed,
    seed_spacing: float = DEFAULT_SEED_SPACING_M,
    refine: bool = True,
) -> "PackedRegions | None":
    """:func:`find_convex_regions` returning a :class:`PackedRegions` (no per-region Python
    objects until ``.regions`` is read), or ``None`` if there is no region. Same inputs and
    errors; the fast form for the real-time path."""
    data, counts, props = _regions_arrays(search_area, invalid, first_seed, seed_spacing,
                                          refine)
    if len(counts) == 0:
        return None
    return PackedRegions._from_data(data, counts, props)
