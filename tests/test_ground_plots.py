"""Ground plots (matplotlib) and Meshcat overlays of the foothold geometry."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.figure import Figure
from matplotlib.patches import Polygon

from lola.geometry.ground import foot_outline_world, invalid_area
from lola.geometry.polygon import ConvexPolygon
from lola.geometry.ssv import LineSSV, PointSSV, TriangleSSV
from lola.visualization.ground_plots import (
    plot_ground_polygons,
    save_ground_plot,
)
from lola.visualization.meshcat_geometry import (
    draw_foothold,
    draw_ground_polygons,
    draw_ssvs,
)

SSVS = [
    PointSSV([0.30, 0.35, 0.02], 0.02),
    LineSSV([0.10, 0.50, 0.02], [0.20, 0.50, 0.30], 0.03),
    TriangleSSV([-0.30, 0.20, 0.0], [-0.25, 0.30, 0.0], [-0.35, 0.30, 0.05], 0.01),
]


@pytest.fixture(scope="module")
def area():
    return invalid_area([0.0, 0.0], 0.0, "left", 0.1, SSVS)


def test_foot_outline_world_is_rigid_motion():
    out = foot_outline_world([1.0, 2.0], np.pi / 2)
    from lola.robot.parameters import FOOT_OUTLINE_M

    # rotating by 90 deg maps (x, y) -> (-y, x)
    expect = np.column_stack((-FOOT_OUTLINE_M[:, 1], FOOT_OUTLINE_M[:, 0])) + [1.0, 2.0]
    np.testing.assert_allclose(out, expect, atol=1e-12)
    with pytest.raises(ValueError):
        foot_outline_world([np.nan, 0.0], 0.0)


def test_plot_draws_every_polygon(area):
    regions = [ConvexPolygon([[0.0, 0.17], [0.1, 0.17], [0.1, 0.24], [0.0, 0.24]])]
    fig = Figure()
    ax = fig.add_subplot(1, 1, 1)
    plot_ground_polygons(ax, area, regions, x_ideal=[0.05, 0.2], x_modified=[0.08, 0.2],
                         stance_foot=(0.0, 0.0, 0.0), x_requested=[0.25, 0.33],
                         answers={"geometric": [0.08, 0.2]})
    patches = [p for p in ax.patches if isinstance(p, Polygon)]
    # search area + kinematic + regions + enlarged + raw + reachable + stance + swing foot
    n_expect = (1 + len(area.kinematic_vertices) + len(regions) + len(area.enlarged_vertices)
                + len(area.obstacle_vertices) + 1 + 1 + 1)
    assert len(patches) == n_expect
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    for key in ("kinematic limits", "stance foot", "geometric"):
        assert any(key in lab for lab in labels), (key, labels)
    # the view holds the search area and the stance foot
    x0, x1 = ax.get_xlim()
    y0, y1 = ax.get_ylim()
    allv = np.vstack((area.search_area_vertices, foot_outline_world([0, 0], 0.0)))
    assert x0 <= allv[:, 0].min() and x1 >= allv[:, 0].max()
    assert y0 <= allv[:, 1].min() and y1 >= allv[:, 1].max()


def test_save_ground_plot_writes_png(area, tmp_path):
    out = save_ground_plot(tmp_path / "sub" / "scene.png", area, None, [0.05, 0.2], None,
                           (0.0, 0.0, 0.0))
    data = out.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000


def test_plot_rejects_bad_input(area):
    fig = Figure()
    ax = fig.add_subplot(1, 1, 1)
    with pytest.raises(ValueError):
        plot_ground_polygons(ax, "not an area")
    with pytest.raises(ValueError):
        plot_ground_polygons(ax, area, x_ideal=[np.inf, 0.0])


@pytest.fixture(scope="module")
def meshcat():
    from pydrake.geometry import Meshcat, MeshcatParams

    params = MeshcatParams()
    params.host = "localhost"
    return Meshcat(params)


def test_draw_ssvs_paths(meshcat):
    ssvs = SSVS + [TriangleSSV([0, 0, 0], [0.1, 0, 0], [0, 0.1, 0], 0.0)]
    assert draw_ssvs(meshcat, "/test/ssvs", ssvs, (0.8, 0.4, 0.1, 0.7)) == 4
    for p in ("ssv_000/sphere", "ssv_001/cylinder", "ssv_001/end0", "ssv_001/end1",
              "ssv_002/faces", "ssv_002/edge_0/cylinder", "ssv_002/edge_2/end1",
              "ssv_003/faces"):
        assert meshcat.HasPath(f"/test/ssvs/{p}"), p
    assert not meshcat.HasPath("/test/ssvs/ssv_003/edge_0")  # zero radius: no capsules
    # redrawing replaces the old drawing
    draw_ssvs(meshcat, "/test/ssvs", ssvs[:1], (0.8, 0.4, 0.1))
    assert meshcat.HasPath("/test/ssvs/ssv_000/sphere")
    assert not meshcat.HasPath("/test/ssvs/ssv_001")
    with pytest.raises(ValueError):
        draw_ssvs(meshcat, "/test/bad", [object()], (1, 0, 0))


def test_draw_ground_polygons_and_foothold_paths(meshcat, area):
    polys = list(area.all)
    assert draw_ground_polygons(meshcat, "/test/ground", polys, (0.6, 0.6, 0.6, 0.5)) == len(polys)
    for i in range(len(polys)):
        assert meshcat.HasPath(f"/test/ground/poly_{i:03d}/fill")
        assert meshcat.HasPath(f"/test/ground/poly_{i:03d}/outline")
    draw_foothold(meshcat, "/test/foothold", [0.1, 0.2], 0.3, (0.9, 0.1, 0.1, 0.8))
    for p in ("fill", "outline", "point"):
        assert meshcat.HasPath(f"/test/foothold/{p}")
    with pytest.raises(ValueError):
        draw_ground_polygons(meshcat, "/test/bad", [np.zeros((2, 2))], (1, 0, 0))
    with pytest.raises(ValueError):
        draw_foothold(meshcat, "/test/bad", [0.0, 0.0], 0.0, (2.0, 0.0, 0.0))
