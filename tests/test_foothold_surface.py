"""The safe regions of a foothold stay on the level it was planned on (floor or platform):
lola.world.foothold_surface against a raster of foot placements checked rectangle by
rectangle."""

import numpy as np

from lola.geometry.next_foothold import compute_safe_regions
from lola.robot.parameters import FOOT_OUTLINE_M
from lola.world.environment import PlatformConfig, environment_from_scenery
from lola.world.foothold_surface import foothold_ssvs

#: The platform's top: x in [0.30, 0.65], y in [-0.50, 0.30], 0.10 m high (short enough
#: that a foot on it reaches the floor beyond it).
TOP_LO, TOP_HI, H = np.array([0.30, -0.50]), np.array([0.65, 0.30]), 0.10
ENV = environment_from_scenery(platforms=[PlatformConfig(
    name="step", center_m=[0.475, -0.1, H / 2], size_m=[0.35, 0.8, H])])
FOOT_LO, FOOT_HI = FOOT_OUTLINE_M.min(axis=0), FOOT_OUTLINE_M.max(axis=0)


def placements_in(regions, step_m=0.01):
    """Raster points (sole origins) inside any region."""
    pts = []
    for r in regions:
        lo, hi = r.vertices.min(axis=0), r.vertices.max(axis=0)
        xs, ys = np.meshgrid(np.arange(lo[0], hi[0], step_m), np.arange(lo[1], hi[1], step_m))
        cand = np.c_[xs.ravel(), ys.ravel()]
        pts.extend(p for p in cand if r.contains(p))
    return np.array(pts)


def regions_for(xy, z, stance_xy, limits=True):
    ssvs = foothold_ssvs(ENV, xy[0], xy[1], z) if limits else ENV.packed()
    return compute_safe_regions(0, "right", xy, 0.0, stance_xy, 0.0, ssvs).regions


def overlap_top(p):
    """The foot (yaw 0) at sole origin p overlaps the platform's top (area > 0)."""
    lo, hi = p + FOOT_LO, p + FOOT_HI
    return bool(np.all(np.minimum(hi, TOP_HI) - np.maximum(lo, TOP_LO) > 1e-9))


def inside_top(p):
    return bool(np.all(p + FOOT_LO >= TOP_LO - 1e-9) and np.all(p + FOOT_HI <= TOP_HI + 1e-9))


def test_a_floor_foothold_never_moves_onto_the_platform():
    # the stance foot on the floor just before the platform, the foothold beside it
    got = placements_in(regions_for([0.05, -0.15], 0.0, [0.1, 0.05]))
    assert len(got) > 100
    assert not any(overlap_top(p) for p in got)
    # E alone leaves the platform's inside valid for it
    plain = placements_in(regions_for([0.05, -0.15], 0.0, [0.1, 0.05], limits=False))
    assert any(overlap_top(p) for p in plain)


def test_a_platform_foothold_never_moves_off_it():
    # both feet on the platform; the floor beyond its front edge is in reach
    got = placements_in(regions_for([0.44, -0.1], H, [0.4, 0.1]))
    assert len(got) > 100
    assert all(inside_top(p) for p in got)
    plain = placements_in(regions_for([0.44, -0.1], H, [0.4, 0.1], limits=False))
    assert not all(inside_top(p) for p in plain)


def test_without_surfaces_e_is_unchanged():
    env = environment_from_scenery()
    assert foothold_ssvs(env, 0.0, 0.0, 0.0) is env.packed()
