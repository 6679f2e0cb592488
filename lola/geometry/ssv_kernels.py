"""Numba kernels of the swept-sphere volumes (:mod:`lola.geometry.ssv`): closest points
between point, segment and triangle cores on 3-tuples (no heap allocation), distances of
packed SSV sets, bounding spheres and the checks of packed arrays and rigid transforms."""

from __future__ import annotations

import math

from numba import njit
import numpy as np

__all__ = [
    "KIND_LINE",
    "KIND_POINT",
    "KIND_TRIANGLE",
    "core_closest_points",
    "ssv_distance_kernel",
]


#: Kind codes used in packed arrays.
KIND_POINT = 0
KIND_LINE = 1
KIND_TRIANGLE = 2


@njit(cache=True, inline="always")
def _sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


@njit(cache=True, inline="always")
def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit(cache=True, inline="always")
def _cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@njit(cache=True, inline="always")
def _axpy(a, s, d):
    """a + s * d"""
    return (a[0] + s * d[0], a[1] + s * d[1], a[2] + s * d[2])


@njit(cache=True, inline="always")
def _dist2(a, b):
    dx = a[0] - b[0]
    dy = a[1] - b[1]
    dz = a[2] - b[2]
    return dx * dx + dy * dy + dz * dz


@njit(cache=True, inline="always")
def _clamp01(x):
    if x < 0.0:
        return 0.0
    if x > 1.0:
        return 1.0
    return x


@njit(cache=True, inline="always")
def _row(P, i):
    return (P[i, 0], P[i, 1], P[i, 2])


@njit(cache=True, nogil=True)
def _closest_on_segment(p, a, b):
    """Closest point to p on segment [a, b] (a degenerate segment gives a)."""
    ab = _sub(b, a)
    den = _dot(ab, ab)
    if den <= 0.0:
        return a
    t = _clamp01(_dot(_sub(p, a), ab) / den)
    return _axpy(a, t, ab)


@njit(cache=True, nogil=True)
def _segment_segment(p1, q1, p2, q2):
    """Closest points (x on [p1,q1], y on [p2,q2]) and their squared distance.

    Minimises |p1 + s d1 - p2 - t d2|^2 over s, t in [0, 1]. Parallel segments
    fix s = 0 and clamp; the resulting distance is exact (the distance between
    parallel lines is constant on the overlap).
    """
    d1 = _sub(q1, p1)
    d2 = _sub(q2, p2)
    r = _sub(p1, p2)
    a = _dot(d1, d1)
    e = _dot(d2, d2)
    f = _dot(d2, r)
    s = 0.0
    t = 0.0
    if a <= 0.0 and e <= 0.0:
        s = 0.0
        t = 0.0
    elif a <= 0.0:
        s = 0.0
        t = _clamp01(f / e)
    else:
        c = _dot(d1, r)
        if e <= 0.0:
            t = 0.0
            s = _clamp01(-c / a)
        else:
            b = _dot(d1, d2)
            den = a * e - b * b
            if den > 1e-13 * a * e:
                s = _clamp01((b * f - c * e) / den)
            else:
                s = 0.0
            t = (b * s + f) / e
            if t < 0.0:
                t = 0.0
                s = _clamp01(-c / a)
            elif t > 1.0:
                t = 1.0
                s = _clamp01((b - c) / a)
    x = _axpy(p1, s, d1)
    y = _axpy(p2, t, d2)
    return _dist2(x, y), x, y


@njit(cache=True, nogil=True)
def _closest_on_triangle(p, a, b, c):
    """Closest point to p on triangle (a, b, c), by Voronoi regions.

    A degenerate (collinear) triangle falls back to the closest of its edges.
    """
    ab = _sub(b, a)
    ac = _sub(c, a)
    ap = _sub(p, a)
    d1 = _dot(ab, ap)
    d2 = _dot(ac, ap)
    if d1 <= 0.0 and d2 <= 0.0:
        return a
    bp = _sub(p, b)
    d3 = _dot(ab, bp)
    d4 = _dot(ac, bp)
    if d3 >= 0.0 and d4 <= d3:
        return b
    vc = d1 * d4 - d3 * d2
    if vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0 and d1 - d3 > 0.0:
        return _axpy(a, d1 / (d1 - d3), ab)
    cp = _sub(p, c)
    d5 = _dot(ab, cp)
    d6 = _dot(ac, cp)
    if d6 >= 0.0 and d5 <= d6:
        return c
    vb = d5 * d2 - d1 * d6
    if vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0 and d2 - d6 > 0.0:
        return _axpy(a, d2 / (d2 - d6), ac)
    va = d3 * d6 - d5 * d4
    e1 = d4 - d3
    e2 = d5 - d6
    if va <= 0.0 and e1 >= 0.0 and e2 >= 0.0 and e1 + e2 > 0.0:
        return _axpy(b, e1 / (e1 + e2), _sub(c, b))
    den = va + vb + vc  # = |ab x ac|^2 (Lagrange identity)
    scale = _dot(ab, ab) + _dot(ac, ac)
    if den <= 1e-20 * scale * scale:
        # Degenerate triangle: closest of the three edges.
        x0 = _closest_on_segment(p, a, b)
        x1 = _closest_on_segment(p, b, c)
        x2 = _closest_on_segment(p, c, a)
        best = x0
        bd = _dist2(p, x0)
        d = _dist2(p, x1)
        if d < bd:
            best = x1
            bd = d
        d = _dist2(p, x2)
        if d < bd:
            best = x2
        return best
    v = vb / den
    w = vc / den
    return (
        a[0] + ab[0] * v + ac[0] * w,
        a[1] + ab[1] * v + ac[1] * w,
        a[2] + ab[2] * v + ac[2] * w,
    )


@njit(cache=True, nogil=True)
def _pierce(p0, p1, s0, s1, a, b, c, n):
    """Whether segment [p0,p1] crosses the plane of triangle (a,b,c) inside it.

    n: (b - a) x (c - a); s0, s1: n . (p0 - a), n . (p1 - a). Returns
    (hit, point). A segment lying in the plane returns hit = False; that
    coplanar case is covered by the edge/vertex distances of the callers.
    """
    if (s0 > 0.0 and s1 > 0.0) or (s0 < 0.0 and s1 < 0.0) or s0 == s1:
        return False, p0
    t = s0 / (s0 - s1)
    x = _axpy(p0, t, _sub(p1, p0))
    if _dot(n, _cross(_sub(b, a), _sub(x, a))) < 0.0:
        return False, x
    if _dot(n, _cross(_sub(c, b), _sub(x, b))) < 0.0:
        return False, x
    if _dot(n, _cross(_sub(a, c), _sub(x, c))) < 0.0:
        return False, x
    return True, x


@njit(cache=True, nogil=True)
def _segment_triangle(p0, p1, a, b, c):
    """Closest points (x on segment, y on triangle) and squared distance."""
    n = _cross(_sub(b, a), _sub(c, a))
    hit, x = _pierce(p0, p1, _dot(n, _sub(p0, a)), _dot(n, _sub(p1, a)), a, b, c, n)
    if hit:
        return 0.0, x, x
    bd, bx, by = _segment_segment(p0, p1, a, b)
    d, x, y = _segment_segment(p0, p1, b, c)
    if d < bd:
        bd, bx, by = d, x, y
    d, x, y = _segment_segment(p0, p1, c, a)
    if d < bd:
        bd, bx, by = d, x, y
    y = _closest_on_triangle(p0, a, b, c)
    d = _dist2(p0, y)
    if d < bd:
        bd, bx, by = d, p0, y
    y = _closest_on_triangle(p1, a, b, c)
    d = _dist2(p1, y)
    if d < bd:
        bd, bx, by = d, p1, y
    return bd, bx, by


@njit(cache=True, nogil=True)
def _triangle_triangle(a0, a1, a2, b0, b1, b2):
    """Closest points (x on A, y on B) and squared distance of two triangles.

    Intersection: some edge of one triangle pierces the other (non-coplanar),
    or, for coplanar overlap, an edge-edge or vertex-face distance is zero.
    Otherwise the minimum is attained by an edge-edge or vertex-face pair.
    """
    na = _cross(_sub(a1, a0), _sub(a2, a0))
    nb = _cross(_sub(b1, b0), _sub(b2, b0))
    # Signed plane offsets (scaled by |n|) of each vertex w.r.t. the other plane.
    sa0 = _dot(nb, _sub(a0, b0))
    sa1 = _dot(nb, _sub(a1, b0))
    sa2 = _dot(nb, _sub(a2, b0))
    sb0 = _dot(na, _sub(b0, a0))
    sb1 = _dot(na, _sub(b1, a0))
    sb2 = _dot(na, _sub(b2, a0))
    a_one_side = (sa0 > 0.0 and sa1 > 0.0 and sa2 > 0.0) or (sa0 < 0.0 and sa1 < 0.0 and sa2 < 0.0)
    b_one_side = (sb0 > 0.0 and sb1 > 0.0 and sb2 > 0.0) or (sb0 < 0.0 and sb1 < 0.0 and sb2 < 0.0)
    if not (a_one_side or b_one_side):
        hit, x = _pierce(a0, a1, sa0, sa1, b0, b1, b2, nb)
        if hit:
            return 0.0, x, x
        hit, x = _pierce(a1, a2, sa1, sa2, b0, b1, b2, nb)
        if hit:
            return 0.0, x, x
        hit, x = _pierce(a2, a0, sa2, sa0, b0, b1, b2, nb)
        if hit:
            return 0.0, x, x
        hit, x = _pierce(b0, b1, sb0, sb1, a0, a1, a2, na)
        if hit:
            return 0.0, x, x
        hit, x = _pierce(b1, b2, sb1, sb2, a0, a1, a2, na)
        if hit:
            return 0.0, x, x
        hit, x = _pierce(b2, b0, sb2, sb0, a0, a1, a2, na)
        if hit:
            return 0.0, x, x
    bd = np.inf
    bx = a0
    by = b0
    for i in range(3):
        if i == 0:
            pa, qa = a0, a1
        elif i == 1:
            pa, qa = a1, a2
        else:
            pa, qa = a2, a0
        for j in range(3):
            if j == 0:
                pb, qb = b0, b1
            elif j == 1:
                pb, qb = b1, b2
            else:
                pb, qb = b2, b0
            d, x, y = _segment_segment(pa, qa, pb, qb)
            if d < bd:
                bd, bx, by = d, x, y
    for i in range(3):
        if i == 0:
            v = a0
        elif i == 1:
            v = a1
        else:
            v = a2
        y = _closest_on_triangle(v, b0, b1, b2)
        d = _dist2(v, y)
        if d < bd:
            bd, bx, by = d, v, y
    for i in range(3):
        if i == 0:
            v = b0
        elif i == 1:
            v = b1
        else:
            v = b2
        x = _closest_on_triangle(v, a0, a1, a2)
        d = _dist2(v, x)
        if d < bd:
            bd, bx, by = d, x, v
    return bd, bx, by


@njit(cache=True, nogil=True)
def _core_closest_ordered(a0, a1, a2, ka, b0, b1, b2, kb):
    """Core closest points for ka <= kb. Returns (dist2, x_a, x_b)."""
    if ka == KIND_POINT:
        if kb == KIND_POINT:
            return _dist2(a0, b0), a0, b0
        if kb == KIND_LINE:
            y = _closest_on_segment(a0, b0, b1)
            return _dist2(a0, y), a0, y
        y = _closest_on_triangle(a0, b0, b1, b2)
        return _dist2(a0, y), a0, y
    if ka == KIND_LINE:
        if kb == KIND_LINE:
            return _segment_segment(a0, a1, b0, b1)
        return _segment_triangle(a0, a1, b0, b1, b2)
    return _triangle_triangle(a0, a1, a2, b0, b1, b2)


@njit(cache=True, nogil=True)
def _core_closest_tuples(a0, a1, a2, ka, b0, b1, b2, kb):
    """Core distance and closest points from core points given as 3-tuples."""
    if ka <= kb:
        d2, xa, xb = _core_closest_ordered(a0, a1, a2, ka, b0, b1, b2, kb)
    else:
        d2, xb, xa = _core_closest_ordered(b0, b1, b2, kb, a0, a1, a2, ka)
    return math.sqrt(d2), xa, xb


@njit(cache=True, inline="always")
def _packed_pair(Pa, i, ka, Pb, j, kb):
    return _core_closest_tuples(
        (Pa[i, 0, 0], Pa[i, 0, 1], Pa[i, 0, 2]),
        (Pa[i, 1, 0], Pa[i, 1, 1], Pa[i, 1, 2]),
        (Pa[i, 2, 0], Pa[i, 2, 1], Pa[i, 2, 2]),
        ka,
        (Pb[j, 0, 0], Pb[j, 0, 1], Pb[j, 0, 2]),
        (Pb[j, 1, 0], Pb[j, 1, 1], Pb[j, 1, 2]),
        (Pb[j, 2, 0], Pb[j, 2, 1], Pb[j, 2, 2]),
        kb,
    )


@njit(cache=True, nogil=True)
def core_closest_points(Pa, ka, Pb, kb):
    """Closest points of two SSV cores (numba; callable from other kernels).

    Pa, Pb: (3, 3) arrays of core points, rows beyond the kind's count
    repeating the last point (as in :class:`PackedSSVs`); ka, kb: kind codes.
    Returns (core_distance_m, x_a, x_b) with x_a, x_b as 3-tuples on the cores.
    """
    return _core_closest_tuples(
        _row(Pa, 0), _row(Pa, 1), _row(Pa, 2), ka, _row(Pb, 0), _row(Pb, 1), _row(Pb, 2), kb
    )


@njit(cache=True, nogil=True)
def ssv_distance_kernel(Pa, ka, ra, Pb, kb, rb):
    """Signed SSV distance and witness points (numba; see module docstring).

    Returns (d_m, w_a, w_b) with w_a, w_b as 3-tuples: on the volume surfaces
    when d_m >= 0, on the cores when d_m < 0.
    """
    dc, xa, xb = core_closest_points(Pa, ka, Pb, kb)
    d = dc - ra - rb
    if d >= 0.0 and dc > 0.0:
        u = _sub(xb, xa)
        sa = ra / dc
        sb = -rb / dc
        return d, _axpy(xa, sa, u), _axpy(xb, sb, u)
    return d, xa, xb


@njit(cache=True, nogil=True)
def pairwise_distance_kernel(Pa, ka, ra, Pb, kb, rb, out):
    for i in range(Pa.shape[0]):
        for j in range(Pb.shape[0]):
            dc, xa, xb = _packed_pair(Pa, i, ka[i], Pb, j, kb[j])
            out[i, j] = dc - ra[i] - rb[j]


@njit(cache=True, nogil=True)
def min_distance_kernel(Pa, ka, ra, ca, Ba, Pb, kb, rb, cb, Bb, wa, wb):
    """Minimum signed distance over all pairs, with bounding-sphere culling.

    ca, cb: bounding-sphere centres; Ba, Bb: bounding radii (incl. SSV radius).
    Writes witness points into wa, wb; returns (d, i, j).
    """
    best = np.inf
    bi = -1
    bj = -1
    bxa = (0.0, 0.0, 0.0)
    bxb = (0.0, 0.0, 0.0)
    bdc = 0.0
    for i in range(Pa.shape[0]):
        ci = _row(ca, i)
        for j in range(Pb.shape[0]):
            lb = math.sqrt(_dist2(ci, _row(cb, j))) - Ba[i] - Bb[j]
            if lb >= best:
                continue
            dc, xa, xb = _packed_pair(Pa, i, ka[i], Pb, j, kb[j])
            d = dc - ra[i] - rb[j]
            if d < best:
                best = d
                bi = i
                bj = j
                bxa = xa
                bxb = xb
                bdc = dc
    if bi >= 0:
        if best >= 0.0 and bdc > 0.0:
            u = _sub(bxb, bxa)
            bxa = _axpy(bxa, ra[bi] / bdc, u)
            bxb = _axpy(bxb, -rb[bj] / bdc, u)
        for k in range(3):
            wa[k] = bxa[k]
            wb[k] = bxb[k]
    return best, bi, bj


@njit(cache=True, nogil=True)
def bounding_spheres(P, kind, radius, centers, bounds):
    for i in range(P.shape[0]):
        n = kind[i] + 1
        cx = 0.0
        cy = 0.0
        cz = 0.0
        for k in range(n):
            cx += P[i, k, 0]
            cy += P[i, k, 1]
            cz += P[i, k, 2]
        c = (cx / n, cy / n, cz / n)
        rmax = 0.0
        for k in range(n):
            d = _dist2(c, _row(P[i], k))
            if d > rmax:
                rmax = d
        centers[i, 0] = c[0]
        centers[i, 1] = c[1]
        centers[i, 2] = c[2]
        # Small relative pad keeps the culling bound conservative under rounding.
        bounds[i] = math.sqrt(rmax) * (1.0 + 1e-12) + radius[i] + 1e-12


@njit(cache=True, nogil=True)
def rotation_matrix_error(R):
    """max |R^T R - I| + |det R - 1| (0 for a rotation); inf if not finite."""
    err = 0.0
    for i in range(3):
        for j in range(3):
            if not math.isfinite(R[i, j]):
                return np.inf
            m = R[0, i] * R[0, j] + R[1, i] * R[1, j] + R[2, i] * R[2, j]
            e = abs(m - (1.0 if i == j else 0.0))
            if e > err:
                err = e
    det = (
        R[0, 0] * (R[1, 1] * R[2, 2] - R[1, 2] * R[2, 1])
        - R[0, 1] * (R[1, 0] * R[2, 2] - R[1, 2] * R[2, 0])
        + R[0, 2] * (R[1, 0] * R[2, 1] - R[1, 1] * R[2, 0])
    )
    return err + abs(det - 1.0)


@njit(cache=True, nogil=True)
def transform_rows(X, R, p, out):
    """out[..., :] = R @ X[..., :] + p for X of shape (n, m, 3) (rows of points)."""
    for i in range(X.shape[0]):
        for k in range(X.shape[1]):
            x0 = X[i, k, 0]
            x1 = X[i, k, 1]
            x2 = X[i, k, 2]
            for r in range(3):
                out[i, k, r] = R[r, 0] * x0 + R[r, 1] * x1 + R[r, 2] * x2 + p[r]


@njit(cache=True, nogil=True)
def check_and_pad_packed(P, k, r):
    """Validate packed arrays in place (pads unused rows). Returns an error code:
    0 ok, 1 bad kind code, 2 non-finite point, 3 bad radius."""
    for i in range(P.shape[0]):
        if k[i] < 0 or k[i] > 2:
            return 1
        if not (math.isfinite(r[i]) and r[i] >= 0.0):
            return 3
        n = k[i] + 1
        for m in range(n):
            for c in range(3):
                if not math.isfinite(P[i, m, c]):
                    return 2
        for m in range(n, 3):
            for c in range(3):
                P[i, m, c] = P[i, n - 1, c]
    return 0
