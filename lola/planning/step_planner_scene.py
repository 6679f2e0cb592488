"""E in the arrays of the A* step planner's kernel
(:func:`lola.planning.step_planner_kernels.evaluate_footholds`): E's packed SSVs with
their tops, the ground polygons and tops of what a swing passes over (obstacles, and the
steppable surfaces' edges in pieces), and the surfaces' polygons and planes; made once per
version of E."""

from __future__ import annotations

import math
import weakref

import numpy as np

from lola.geometry.ground import ssv_ground_polygon, ssv_top_m
from lola.geometry.polygon import ConvexPolygon
from lola.geometry.ssv import LineSSV
from lola.world.environment import EnvironmentModel

__all__ = ["EDGE_PIECE_M", "KernelScene", "kernel_scene"]

#: Surface edges are split into pieces this long [m] for the swing's clearance.
EDGE_PIECE_M = 0.10


def _ccw(v: np.ndarray) -> np.ndarray:
    return ConvexPolygon(v).vertices


class KernelScene:
    """E in the arrays of the kernel (see :func:`evaluate_footholds`)."""

    def __init__(self, environment: EnvironmentModel) -> None:
        if not isinstance(environment, EnvironmentModel):
            raise ValueError(f"environment must be an EnvironmentModel, got {environment!r}")
        packed = environment.packed()
        # read-only views: E's packed arrays are read-only or not depending on how E was
        # made, and numba compiles the kernels once per flag (once more mid-walk)
        self.P, self.kind, self.rad = (_read_only(packed.points_m), _read_only(packed.kind),
                                       _read_only(packed.radius_m))
        self.cen, self.bnd = _read_only(packed.center_m), _read_only(packed.bound_radius_m)
        self.ssv_top = np.array([ssv_top_m(s) for s in environment.all_ssvs()], dtype=float)
        polys, tops = [], []
        for o in environment.obstacles:
            ps = [ssv_ground_polygon(s).vertices for s in o.ssvs]
            top = max(ssv_top_m(s) for s in o.ssvs)
            if o.convex:
                ps = [_ccw(np.vstack(ps))]
            polys += ps
            tops += [top] * len(ps)
        for s in environment.surfaces:
            for e in s.edge_ssvs:  # in pieces: a sloped edge is as high as where it is crossed
                a, b = e.points_m[0], e.points_m[1]
                n = max(1, int(math.ceil(np.linalg.norm(b - a) / EDGE_PIECE_M)))
                for k in range(n):
                    piece = LineSSV(a + (b - a) * k / n, a + (b - a) * (k + 1) / n, e.radius_m)
                    polys.append(ssv_ground_polygon(piece).vertices)
                    tops.append(ssv_top_m(piece))
        self.obs_v, self.obs_off = _concat(polys)
        self.obs_top = np.array(tops, dtype=float)
        surfs = environment.surfaces
        self.surf_v, self.surf_off = _concat([s.corners_xy_m for s in surfs])
        self.surf_plane = np.array([[*s.normal, float(s.normal @ s.corners_m[0])] for s in surfs],
                                   dtype=float).reshape(-1, 4)
        self.surfaces = surfs

    def height_at(self, x: float, y: float) -> float | None:
        """The highest surface's height under (x, y), 0 on the ground."""
        hs = [s.height_at(x, y) for s in self.surfaces if s.contains_xy(x, y)]
        return max(hs) if hs else 0.0


_SCENES: "weakref.WeakKeyDictionary[EnvironmentModel, tuple[int, KernelScene]]" = \
    weakref.WeakKeyDictionary()


def kernel_scene(environment: EnvironmentModel) -> KernelScene:
    """E's kernel arrays, made again only when E has changed (its version)."""
    if not isinstance(environment, EnvironmentModel):
        raise ValueError(f"environment must be an EnvironmentModel, got {environment!r}")
    cached = _SCENES.get(environment)
    if cached is None or cached[0] != environment.version:
        cached = (environment.version, KernelScene(environment))
        _SCENES[environment] = cached
    return cached[1]


def _read_only(a: np.ndarray) -> np.ndarray:
    """A read-only, C-contiguous view of ``a`` (no copy when it is contiguous)."""
    v = np.ascontiguousarray(a).view()
    v.setflags(write=False)
    return v


def _concat(polys: list) -> tuple[np.ndarray, np.ndarray]:
    off = np.zeros(len(polys) + 1, dtype=np.int64)
    for i, p in enumerate(polys):
        off[i + 1] = off[i] + len(p)
    v = np.vstack(polys).astype(float) if polys else np.zeros((0, 2))
    return np.ascontiguousarray(v), off
