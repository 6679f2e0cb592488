"""The support: the CoP the foot force/torque sensors measure, and a point's margin in
the support polygon."""

import math

from numba import njit
import numpy as np


def measured_cop_W(X_WS: dict, wrench_S: dict, min_force_N: float = 20.0):
    """The CoP measured by the foot sensors (W ground plane, m) and the feet in contact.

    X_WS: {side: RigidTransform of the sole frame}. wrench_S: {side: (6,) sensor wrench in
    the sole frame}. Returns (cop (2,) or None if the total normal force is below
    min_force_N, [sides carrying more than min_force_N])."""
    num = np.zeros(2)
    fz_total = 0.0
    loaded = []
    for side, X in X_WS.items():
        R = X.rotation().matrix()
        w = np.asarray(wrench_S[side], dtype=float)
        tau, f = R @ w[:3], R @ w[3:]
        if f[2] > min_force_N:
            p = X.translation()
            num += f[2] * np.array([p[0] - tau[1] / f[2], p[1] + tau[0] / f[2]])
            fz_total += f[2]
            loaded.append(side)
    if fz_total <= min_force_N:
        return None, loaded
    return num / fz_total, loaded


@njit(cache=True, nogil=True)
def support_margin(points: np.ndarray, p: np.ndarray) -> float:
    """Signed distance margin of point p (2,) in the convex hull of points (n, 2) [m]: the
    smallest ``b_i - A_i p`` over the hull's edges (unit outward normals A_i), positive
    inside (as ``ConvexPolygon(points)``'s H-representation; monotone chain hull)."""
    n = points.shape[0]
    order = np.argsort(points[:, 0] + 1e-9 * points[:, 1])
    srt = points[order]
    hull = np.empty((2 * n + 1, 2))
    h = 0
    for half in range(2):
        start = h
        for kk in range(n):
            k = kk if half == 0 else n - 1 - kk
            px, py = srt[k, 0], srt[k, 1]
            while h - start >= 2:
                ox, oy = hull[h - 2, 0], hull[h - 2, 1]
                ax, ay = hull[h - 1, 0], hull[h - 1, 1]
                if (ax - ox) * (py - oy) - (ay - oy) * (px - ox) <= 1e-15:
                    h -= 1
                else:
                    break
            hull[h, 0], hull[h, 1] = px, py
            h += 1
        h -= 1
    margin = np.inf
    for i in range(h):
        j = (i + 1) % h
        ex, ey = hull[j, 0] - hull[i, 0], hull[j, 1] - hull[i, 1]
        ln = math.sqrt(ex * ex + ey * ey)
        if ln < 1e-15:
            continue
        # outward normal of a counter-clockwise hull: (ey, -ex) / ln
        margin = min(margin, ((hull[i, 0] - p[0]) * ey - (hull[i, 1] - p[1]) * ex) / ln)
    return margin
