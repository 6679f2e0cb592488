import os

os.environ.setdefault("MPLBACKEND", "Agg")

import pytest  # noqa: E402


@pytest.fixture(scope="module")
def plant():
    """LOLA alone in a finalized continuous MultibodyPlant (kinematics for the IK tests)."""
    from pydrake.multibody.plant import MultibodyPlant

    from lola.robot.model import add_lola

    p = MultibodyPlant(0.0)
    add_lola(p)
    p.Finalize()
    return p


def _render_depth(X_WC, intrinsics, range_m, boxes=(), cylinders=()):
    """The depth image (height, width) [m] of a floor, boxes [(center, size, yaw_rad)] and
    vertical cylinders [((x, y), radius, height)] seen by a camera at X_WC (a
    RigidTransform), rendered by Drake's VTK renderer."""
    import numpy as np
    from pydrake.geometry import (
        Box, ClippingRange, Cylinder, DepthRange, DepthRenderCamera, MakeRenderEngineVtk,
        RenderCameraCore, RenderEngineVtkParams)
    from pydrake.math import RigidTransform, RotationMatrix
    from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.sensors import CameraInfo

    builder = DiagramBuilder()
    plant, sg = AddMultibodyPlantSceneGraph(builder, 0.0)
    sg.AddRenderer("vtk", MakeRenderEngineVtk(RenderEngineVtkParams()))
    world = plant.world_body()
    plant.RegisterVisualGeometry(world, RigidTransform([0.0, 0.0, -0.05]), Box(20, 20, 0.1),
                                 "floor", [0.5, 0.5, 0.5, 1.0])
    for k, (c, s, yaw) in enumerate(boxes):
        plant.RegisterVisualGeometry(world, RigidTransform(RotationMatrix.MakeZRotation(yaw), c),
                                     Box(*s), f"box{k}", [0.8, 0.4, 0.2, 1.0])
    for k, ((cx, cy), r, h) in enumerate(cylinders):
        plant.RegisterVisualGeometry(world, RigidTransform([cx, cy, h / 2]), Cylinder(r, h),
                                     f"cylinder{k}", [0.8, 0.4, 0.2, 1.0])
    plant.Finalize()
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    camera = DepthRenderCamera(RenderCameraCore(
        "vtk", CameraInfo(intrinsics.width, intrinsics.height, intrinsics.fov_y_rad),
        ClippingRange(0.1, 10.0), RigidTransform()), DepthRange(*range_m))
    query = sg.get_query_output_port().Eval(sg.GetMyContextFromRoot(context))
    return np.array(query.RenderDepthImage(camera, sg.world_frame_id(), X_WC).data)[:, :, 0]


@pytest.fixture(scope="session")
def render_depth():
    """A function rendering a depth image of a scene of boxes and cylinders (see
    _render_depth)."""
    return _render_depth
