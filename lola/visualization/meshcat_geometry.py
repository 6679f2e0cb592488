"""Meshcat overlays of the foothold geometry (paper Fig. 16): SSVs of E, ground polygons
(invalid area, safe regions) and footholds.

Pure functions on a :class:`pydrake.geometry.Meshcat`; each one first deletes ``path`` and
then draws below it, so calling it again replaces the previous drawing. All coordinates
are world frame W (z up), metres; ground polygons are drawn flat slightly above z = 0 so
they do not flicker against the ground.

Paths written (``i`` is the 0-based index, zero-padded to 3 digits):

- :func:`draw_ssvs`: ``path/ssv_i`` with ``/sphere`` (point-SSV), ``/cylinder``,
  ``/end0``, ``/end1`` (line-SSV), ``/faces`` and, if the radius is positive,
  ``/edge_k/...`` capsules (triangle-SSV);
- :func:`draw_ground_polygons`: ``path/poly_i/fill`` and ``path/poly_i/outline``;
- :func:`draw_foothold`: ``path/fill``, ``path/outline`` and ``path/point``.
"""

from __future__ import annotations

import math
from typing import Any, Iterable, Sequence

import numpy as np
from pydrake.geometry import Cylinder, Meshcat, Rgba, Sphere
from pydrake.math import RigidTransform, RotationMatrix

from lola.geometry.polygon import ConvexPolygon
from lola.robot.parameters import FOOT_OUTLINE_M

__all__ = ["draw_foothold", "draw_ground_polygons", "draw_ssvs", "as_rgba"]

#: Radius [m] used to draw zero-radius SSV parts (a point or a bare segment) visibly.
MIN_DRAW_RADIUS_M = 0.002
#: Height [m] of outlines above their filled polygon.
OUTLINE_LIFT_M = 0.0005


def as_rgba(rgba: Any) -> Rgba:
    """``rgba`` as a pydrake Rgba: an Rgba, or 3 or 4 floats in [0, 1]."""
    if isinstance(rgba, Rgba):
        return rgba
    c = np.asarray(rgba, dtype=float).reshape(-1)
    if c.shape[0] not in (3, 4) or not np.all(np.isfinite(c)) or np.any((c < 0) | (c > 1)):
        raise ValueError(f"rgba must be an Rgba or 3-4 floats in [0, 1], got {rgba!r}")
    return Rgba(*c) if c.shape[0] == 4 else Rgba(c[0], c[1], c[2], 1.0)


def _darker(c: Rgba, factor: float = 0.6) -> Rgba:
    return Rgba(c.r() * factor, c.g() * factor, c.b() * factor, 1.0)


def _check_path(path: str) -> str:
    if not isinstance(path, str) or not path:
        raise ValueError(f"path must be a non-empty string, got {path!r}")
    return path.rstrip("/") or "/"


def _ssv_fields(ssv: Any, i: int) -> tuple[str, np.ndarray, float]:
    kind = getattr(ssv, "kind", None)
    n = {"point": 1, "line": 2, "triangle": 3}.get(kind)
    if n is None:
        raise ValueError(f"ssvs[{i}]: kind must be 'point', 'line' or 'triangle', got {kind!r}")
    pts = np.asarray(getattr(ssv, "points_m", None), dtype=float)
    r = float(getattr(ssv, "radius_m", float("nan")))
    if pts.shape != (n, 3) or not np.all(np.isfinite(pts)) or not math.isfinite(r) or r < 0:
        raise ValueError(f"ssvs[{i}]: a {kind} SSV needs finite points_m ({n}, 3) and "
                         f"radius_m >= 0, got shape {pts.shape}, radius {r}")
    return kind, pts, r


def _draw_capsule(meshcat: Meshcat, path: str, a: np.ndarray, b: np.ndarray, r: float,
                  rgba: Rgba) -> None:
    """Capsule around segment [a, b] (W, m): cylinder ``path/cylinder`` plus end spheres
    ``path/end0``, ``path/end1``."""
    d = b - a
    L = float(np.linalg.norm(d))
    if L > 1e-12:
        R = RotationMatrix.MakeFromOneVector(d / L, 2)  # cylinder axis z along the segment
        meshcat.SetObject(f"{path}/cylinder", Cylinder(r, L), rgba)
        meshcat.SetTransform(f"{path}/cylinder", RigidTransform(R, 0.5 * (a + b)))
    for k, p in enumerate((a, b)):
        meshcat.SetObject(f"{path}/end{k}", Sphere(r), rgba)
        meshcat.SetTransform(f"{path}/end{k}", RigidTransform(p))


def draw_ssvs(meshcat: Meshcat, path: str, ssvs: Iterable[Any], rgba) -> int:
    """Draw SSVs (objects with ``kind``, ``points_m`` (k, 3) in W [m], ``radius_m``) under
    ``path``: spheres; capsules as a cylinder plus two spheres; triangle-SSVs as a triangle
    mesh (the core triangle offset by +-radius along its normal, i.e. the two flat faces of
    the swept volume) plus the three edge capsules when the radius is positive. Zero radii
    are drawn with MIN_DRAW_RADIUS_M. Returns the number of SSVs drawn."""
    path = _check_path(path)
    c = as_rgba(rgba)
    ssvs = list(ssvs)
    fields = [_ssv_fields(s, i) for i, s in enumerate(ssvs)]  # validate before drawing
    meshcat.Delete(path)
    for i, (kind, pts, r) in enumerate(fields):
        p = f"{path}/ssv_{i:03d}"
        rd = max(r, MIN_DRAW_RADIUS_M)
        if kind == "point":
            meshcat.SetObject(f"{p}/sphere", Sphere(rd), c)
            meshcat.SetTransform(f"{p}/sphere", RigidTransform(pts[0]))
        elif kind == "line":
            _draw_capsule(meshcat, p, pts[0], pts[1], rd, c)
        else:
            n = np.cross(pts[1] - pts[0], pts[2] - pts[0])
            nn = float(np.linalg.norm(n))
            n = n / nn if nn > 0 else np.array([0.0, 0.0, 1.0])
            if r > 0.0:
                verts = np.vstack((pts + r * n, pts - r * n))
                faces = np.array([[0, 1, 2], [3, 5, 4]])
            else:
                verts = pts
                faces = np.array([[0, 1, 2]])
            meshcat.SetTriangleMesh(f"{p}/faces", np.asfortranarray(verts.T),
                                    np.asfortranarray(faces.T.astype(np.int32)), c)
            if r > 0.0:
                for k in range(3):
                    _draw_capsule(meshcat, f"{p}/edge_{k}", pts[k], pts[(k + 1) % 3], r, c)
    return len(fields)


def _polygon_vertices(poly: Any, i: int) -> np.ndarray:
    if isinstance(poly, ConvexPolygon):
        return np.asarray(poly.vertices)
    v = np.asarray(poly, dtype=float)
    if v.ndim != 2 or v.shape[1] != 2 or len(v) < 3 or not np.all(np.isfinite(v)):
        raise ValueError(f"polygons[{i}] must be a ConvexPolygon or a finite (n>=3, 2) "
                         f"array, got shape {v.shape}")
    return v


def _flat_polygon(meshcat: Meshcat, path: str, v: np.ndarray, z: float, fill: Rgba,
                  edge: Rgba, line_width: float) -> None:
    """Convex polygon ``v`` (n, 2) flat at height z: fan-triangulated ``path/fill`` and the
    closed outline ``path/outline``."""
    n = len(v)
    verts = np.column_stack((v, np.full(n, z)))
    faces = np.array([[0, k, k + 1] for k in range(1, n - 1)], dtype=np.int32)
    meshcat.SetTriangleMesh(f"{path}/fill", np.asfortranarray(verts.T),
                            np.asfortranarray(faces.T), fill)
    loop = np.vstack((verts, verts[:1]))
    loop[:, 2] += OUTLINE_LIFT_M
    meshcat.SetLine(f"{path}/outline", np.asfortranarray(loop.T), line_width, edge)


def draw_ground_polygons(meshcat: Meshcat, path: str, polygons: Sequence[Any], rgba,
                         z: float = 0.002, *, outline_rgba=None,
                         line_width: float = 2.0) -> int:
    """Draw convex ground polygons (ConvexPolygon or (n, 2) counter-clockwise vertices in
    the W ground plane [m]) as filled flat triangle meshes at height ``z`` [m] plus their
    outlines (``outline_rgba``, default a darker opaque ``rgba``). Returns the count."""
    path = _check_path(path)
    z = float(z)
    if not math.isfinite(z):
        raise ValueError(f"z must be finite, got {z}")
    fill = as_rgba(rgba)
    edge = _darker(fill) if outline_rgba is None else as_rgba(outline_rgba)
    verts = [_polygon_vertices(p, i) for i, p in enumerate(polygons)]
    meshcat.Delete(path)
    for i, v in enumerate(verts):
        _flat_polygon(meshcat, f"{path}/poly_{i:03d}", v, z, fill, edge, line_width)
    return len(verts)


def draw_foothold(meshcat: Meshcat, path: str, xy, yaw: float, rgba, *, z: float = 0.003,
                  foot_outline=FOOT_OUTLINE_M, point_radius_m: float = 0.008,
                  line_width: float = 3.0) -> None:
    """Draw a foothold: the foot outline (foot frame ``foot_outline``, origin below the
    ankle) at the world point ``xy`` [m] with world yaw ``yaw`` [rad], filled at height
    ``z`` [m] with its outline, plus a sphere at the foothold point."""
    path = _check_path(path)
    p = np.asarray(xy, dtype=float).reshape(-1)
    if p.shape[0] not in (2, 3) or not np.all(np.isfinite(p)):
        raise ValueError(f"xy must be a finite (2,) point, got {xy!r}")
    yaw = float(yaw)
    if not math.isfinite(yaw) or not math.isfinite(float(z)):
        raise ValueError(f"yaw and z must be finite, got {yaw}, {z}")
    c = as_rgba(rgba)
    cy, sy = math.cos(yaw), math.sin(yaw)
    R = np.array([[cy, -sy], [sy, cy]])
    outline = np.asarray(foot_outline, dtype=float) @ R.T + p[:2]
    meshcat.Delete(path)
    _flat_polygon(meshcat, path, outline, float(z), c, _darker(c), line_width)
    meshcat.SetObject(f"{path}/point", Sphere(point_radius_m), _darker(c, 0.8))
    meshcat.SetTransform(f"{path}/point", RigidTransform([p[0], p[1], float(z)]))
