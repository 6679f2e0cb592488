"""Geometry: 2D convex polygons, safe regions (paper Algorithm 1) and safe footholds."""

from lola.geometry.polygon import ConvexPolygon
from lola.geometry.safe_foothold import find_safe_foothold
from lola.geometry.safe_regions import (
    PackedRegions,
    closest_point_in_regions,
    find_convex_regions,
    find_convex_regions_packed,
)

__all__ = [
    "ConvexPolygon",
    "PackedRegions",
    "closest_point_in_regions",
    "find_convex_regions",
    "find_convex_regions_packed",
    "find_safe_foothold",
]
