"""Geometry: 2D convex polygons, safe regions (paper Algorithm 1) and safe footholds."""

from lola.geometry.polygon import ConvexPolygon

__all__ = ["ConvexPolygon"]
