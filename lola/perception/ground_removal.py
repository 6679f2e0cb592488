"""Ground removal (paper 4.2): the points of the floor are taken out of the cloud.

The floor is known to be near z = ``floor_z_m`` in W; the camera's pose comes from the
robot's own estimate (odometry), so in W the floor can be a little tilted or offset. The
points within ``search_m`` of the known floor are fitted with a plane z = a x + b y + c by
least squares, twice (the second fit on the first fit's inliers within ``tolerance_m``),
and every point within ``tolerance_m`` of that plane is ground. With too few candidates
(the camera sees no floor) the known floor itself is used.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Fewer floor candidates than this: no fit, the known floor is used.
MIN_FIT_POINTS = 30


@dataclass(frozen=True)
class GroundFit:
    """The floor plane z = a x + b y + c in W [m] and how it was found: ``fitted`` (False:
    the known floor) from ``n_inliers`` points."""

    a: float
    b: float
    c: float
    fitted: bool
    n_inliers: int

    def height_above(self, points_W: np.ndarray) -> np.ndarray:
        """Signed height [m] of each point (n, 3) above the plane, along W's z."""
        p = np.asarray(points_W, dtype=float).reshape(-1, 3)
        return p[:, 2] - (self.a * p[:, 0] + self.b * p[:, 1] + self.c)


def _fit(p: np.ndarray) -> tuple[float, float, float]:
    A = np.column_stack([p[:, 0], p[:, 1], np.ones(len(p))])
    (a, b, c), *_ = np.linalg.lstsq(A, p[:, 2], rcond=None)
    return float(a), float(b), float(c)


def remove_ground(points_W: np.ndarray, floor_z_m: float = 0.0, tolerance_m: float = 0.02,
                  search_m: float = 0.06) -> tuple[np.ndarray, np.ndarray, GroundFit]:
    """(the points (m, 3) that are not ground, the ground mask (n,), the GroundFit) of
    ``points_W`` (n, 3); see the module docstring. ValueError for bad tolerances."""
    if not (0.0 < tolerance_m <= search_m):
        raise ValueError(f"need 0 < tolerance_m <= search_m, got {tolerance_m}, {search_m}")
    p = np.asarray(points_W, dtype=float).reshape(-1, 3)
    fit = GroundFit(0.0, 0.0, float(floor_z_m), False, 0)
    candidates = p[np.abs(p[:, 2] - floor_z_m) <= search_m]
    if len(candidates) >= MIN_FIT_POINTS:
        a, b, c = _fit(candidates)
        first = GroundFit(a, b, c, True, len(candidates))
        inliers = candidates[np.abs(first.height_above(candidates)) <= tolerance_m]
        if len(inliers) >= MIN_FIT_POINTS:
            a, b, c = _fit(inliers)
            fit = GroundFit(a, b, c, True, len(inliers))
    ground = np.abs(fit.height_above(p)) <= tolerance_m
    return p[~ground], ground, fit
