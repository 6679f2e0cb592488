"""The environment for one foothold's safe regions: E plus the limits of the surface the
foothold was planned on.

E's SSVs make the ground under an obstacle invalid, and a steppable surface's edges a
strip along each edge; the inside of a platform's top and the floor around it are both
valid ground for any foothold. A foothold planned on the floor that the adaptation moves
into a platform's outline would be placed at the floor's height inside the platform (it
did, and the robot fell); one planned on a platform and moved off it would step into the
air. So for a foothold at height ``z_m``:

- every surface whose height at the foothold differs from ``z_m`` by more than
  SAME_HEIGHT_TOL_M is made invalid: its top polygon as a fan of triangle SSVs (radius 0,
  one convex group);
- if the foothold stands on a surface at ``z_m``, everything off it is made invalid: for
  each edge, the rectangle outside it (OUTSIDE_EXTENT_M along and away from the edge) as
  two triangle SSVs on the ground (z = 0, so that they never cast a shadow), one convex
  group each; for a convex surface their union is all the ground off it within that extent.
"""

from __future__ import annotations

import numpy as np

from lola.geometry.ssv import KIND_TRIANGLE, PackedSSVs
from lola.world.environment import EnvironmentModel, SteppableSurface

#: Surfaces within this height of the foothold's [m] count as the foothold's own level.
SAME_HEIGHT_TOL_M = 0.02
#: Extent [m] of the invalid rectangles off the foothold's surface.
OUTSIDE_EXTENT_M = 2.0


def _fan(corners: np.ndarray) -> list[np.ndarray]:
    return [np.array([corners[0], corners[i], corners[i + 1]])
            for i in range(1, len(corners) - 1)]


def _outside(surface: SteppableSurface) -> list[list[np.ndarray]]:
    """Per edge of ``surface`` (counter-clockwise), the two triangles of the rectangle
    outside it, on z = 0."""
    xy = surface.corners_xy_m
    out = []
    for a, b in zip(xy, np.roll(xy, -1, axis=0)):
        t = (b - a) / np.linalg.norm(b - a)
        n = np.array([t[1], -t[0]])  # outward for a counter-clockwise polygon
        L = OUTSIDE_EXTENT_M
        quad = np.array([a - L * t, b + L * t, b + L * t + L * n, a - L * t + L * n])
        quad3 = np.c_[quad, np.zeros(4)]
        out.append(_fan(quad3))
    return out


def foothold_ssvs(environment: EnvironmentModel, x_m: float, y_m: float, z_m: float
                  ) -> PackedSSVs:
    """E's packed SSVs plus the limits of the level of the foothold at (x_m, y_m, z_m)
    (see the module docstring); E's own packed SSVs, unchanged, when E has no surface."""
    packed = environment.packed()
    if not environment.surfaces:
        return packed
    own = None
    groups: list[list[np.ndarray]] = []
    for s in environment.surfaces:
        same = abs(float(s.height_at(x_m, y_m)) - z_m) <= SAME_HEIGHT_TOL_M
        if same and s.contains_xy(x_m, y_m) and own is None:
            own = s
        elif not same:
            groups.append(_fan(s.corners_m))
    if own is not None:
        groups.extend(_outside(own))
    if not groups:
        return packed
    tri = np.array([t for g in groups for t in g])
    base = 0 if packed.group is None or len(packed) == 0 else int(packed.group.max()) + 1
    new_group = np.concatenate([np.full(len(g), base + k, dtype=np.int64)
                                for k, g in enumerate(groups)])
    old_group = (np.full(len(packed), -1, dtype=np.int64) if packed.group is None
                 else packed.group)
    return PackedSSVs.from_arrays(
        np.concatenate([packed.points_m, tri]),
        np.concatenate([packed.kind, np.full(len(tri), KIND_TRIANGLE, dtype=np.int64)]),
        np.concatenate([packed.radius_m, np.zeros(len(tri))]),
        np.concatenate([old_group, new_group]))
