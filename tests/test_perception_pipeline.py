"""The vision pipeline's first steps (lola.perception): depth image to cloud against
Drake's own depth rendering of a known box, ground removal on a tilted, noisy floor,
clustering of separated and touching objects."""

import math

import numpy as np
import pytest
from pydrake.geometry import (
    Box, ClippingRange, DepthRange, DepthRenderCamera, MakeRenderEngineVtk, RenderCameraCore,
    RenderEngineVtkParams)
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.sensors import CameraInfo

from lola.perception.clustering import cluster_points
from lola.perception.depth_cloud import CameraIntrinsics, depth_to_points_W
from lola.perception.ground_removal import remove_ground


def box_distance(p, center, size):
    """Distance of points (n, 3) to the surface of an axis-aligned box."""
    q = np.abs(p - center) - 0.5 * np.asarray(size)
    outside = np.linalg.norm(np.maximum(q, 0.0), axis=1)
    inside = np.minimum(np.max(q, axis=1), 0.0)
    return np.abs(outside + inside)


def test_the_cloud_of_drakes_depth_image_lies_on_the_box_it_shows():
    """Drake's VTK renderer draws a depth image of a box; every back-projected point is on
    the box's surface (the camera conventions agree), none off it."""
    center, size = np.array([2.0, 0.1, 0.3]), [0.4, 0.5, 0.6]
    builder = DiagramBuilder()
    plant, sg = AddMultibodyPlantSceneGraph(builder, 0.0)
    sg.AddRenderer("vtk", MakeRenderEngineVtk(RenderEngineVtkParams()))
    plant.RegisterVisualGeometry(plant.world_body(), RigidTransform(center), Box(*size),
                                 "box", [0.8, 0.4, 0.2, 1.0])
    plant.Finalize()
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    intr = CameraIntrinsics.from_fov(320, 240, math.radians(45.0))
    core = RenderCameraCore("vtk", CameraInfo(intr.width, intr.height, intr.fov_y_rad),
                            ClippingRange(0.1, 10.0), RigidTransform())
    camera = DepthRenderCamera(core, DepthRange(0.3, 4.0))
    # the camera 1.2 m above the floor looking down at the box, C's z forward
    X_WC = RigidTransform(RollPitchYaw(-math.pi / 2 - 0.5, 0.0, -math.pi / 2), [0.5, 0.0, 1.2])
    query = sg.get_query_output_port().Eval(sg.GetMyContextFromRoot(context))
    depth = np.array(query.RenderDepthImage(camera, sg.world_frame_id(), X_WC).data)
    pts = depth_to_points_W(depth, intr, X_WC.GetAsMatrix4(), (0.3, 4.0))
    assert len(pts) > 2000  # the box fills a good part of the image
    assert np.max(box_distance(pts, center, size)) < 2e-4


def test_bad_pixels_and_sizes():
    intr = CameraIntrinsics.from_fov(4, 3, math.radians(60.0))
    d = np.full((3, 4), 2.0)
    d[0, 0], d[1, 1], d[2, 2], d[2, 3] = np.nan, np.inf, 0.1, 9.0  # dropouts, out of range
    pts = depth_to_points_W(d, intr, np.eye(4), (0.3, 4.0))
    assert pts.shape == (8, 3) and np.all(np.isfinite(pts))
    assert depth_to_points_W(np.full((3, 4), np.nan), intr, np.eye(4), (0.3, 4.0)).shape == (0, 3)
    with pytest.raises(ValueError, match="shape"):
        depth_to_points_W(np.ones((4, 3)), intr, np.eye(4), (0.3, 4.0))
    with pytest.raises(ValueError, match="pose"):
        depth_to_points_W(d, intr, np.full((4, 4), np.nan), (0.3, 4.0))


def test_ground_removal_finds_a_tilted_offset_floor_and_keeps_the_objects():
    rng = np.random.default_rng(3)
    xy = rng.uniform([0.5, -1.0], [3.0, 1.0], (4000, 2))
    tilt_a, tilt_b, offset = 0.01, -0.008, 0.015  # an odometry error's floor in W
    floor = np.column_stack([xy, tilt_a * xy[:, 0] + tilt_b * xy[:, 1] + offset
                             + rng.normal(0.0, 0.003, len(xy))])
    box = rng.uniform([1.5, -0.2, 0.08], [1.8, 0.2, 0.4], (500, 3))  # above the floor
    low = np.column_stack([rng.uniform(2.2, 2.4, (200, 2)), np.full(200, 0.08)])  # an 8 cm top
    pts, ground, fit = remove_ground(np.vstack([floor, box, low]))
    assert fit.fitted
    assert fit.a == pytest.approx(tilt_a, abs=2e-3) and fit.b == pytest.approx(tilt_b, abs=2e-3)
    assert fit.c == pytest.approx(offset, abs=3e-3)
    assert ground[:len(floor)].mean() > 0.99
    assert not ground[len(floor):].any()
    assert len(pts) == len(box) + len(low)
    # no floor in view: the known floor is used
    _, g2, fit2 = remove_ground(box)
    assert not fit2.fitted and not g2.any()


def test_clusters_split_at_gaps_and_join_touching_parts():
    rng = np.random.default_rng(5)
    a = rng.uniform([0.0, 0.0, 0.0], [0.3, 0.3, 0.5], (800, 3))
    b = rng.uniform([0.4, 0.0, 0.0], [0.6, 0.2, 0.3], (400, 3))  # 10 cm from a
    c = rng.uniform([0.6, 0.0, 0.0], [0.8, 0.2, 0.2], (300, 3))  # touches b
    stray = rng.uniform([3.0, 3.0, 0.0], [3.01, 3.01, 0.01], (3, 3))
    pts = np.vstack([a, b, c, stray])
    clusters = cluster_points(pts, voxel_m=0.03, min_points=10)
    assert len(clusters) == 2
    got = sorted(map(len, clusters))
    assert got == [700, 800]
    labels = {i: k for k, idx in enumerate(clusters) for i in idx}
    assert len({labels[i] for i in range(800)}) == 1
    assert len({labels[i] for i in range(800, 1500)}) == 1
    assert cluster_points(np.zeros((0, 3))) == []
