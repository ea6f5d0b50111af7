"""`unsgran mesh --dem`: gmsh meshes of a DEM domain with size fields, holes, boundary groups,
node z from the DEM and a CRS sidecar, usable by `unsgran run` unchanged."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from pyproj import CRS
from terrain_support import UTM32, write_dem, write_polygons

from unsgran.cli import main
from unsgran.geometry.terrain import SizeSpec, dem_mesh
from unsgran.io.meshfile import read_mesh
from unsgran.mesh import build_mesh
from unsgran.terrain.raster import read_raster
from unsgran.terrain.synthetic import SlopeToPlain, slope_dem

PROFILE = SlopeToPlain(35.0, 120.0, 160.0, z_top=500.0)


@pytest.fixture(scope="module")
def inputs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("mesh_inputs")
    write_dem(tmp / "dem.tif", slope_dem(PROFILE, (-20, -70, 320, 70), 4.0, crs_wkt=UTM32))
    write_polygons(tmp / "outline.geojson", [shapely.box(0, -50, 300, 50)])
    write_polygons(tmp / "release.gpkg", [shapely.Point(50, 0).buffer(15)])
    write_polygons(tmp / "obstacle.shp", [shapely.box(220, -10, 240, 10)])
    write_polygons(tmp / "open.gpkg", [shapely.LineString([(300, -60), (300, 60)])])
    return tmp


def test_mesh_command_builds_a_terrain_mesh(inputs, tmp_path, capsys):
    out = tmp_path / "terrain.msh"
    args = ["mesh", "--dem", str(inputs / "dem.tif"), "--outline", str(inputs / "outline.geojson")]
    args += ["--release", str(inputs / "release.gpkg"), "--obstacle", str(inputs / "obstacle.shp")]
    args += ["--open", str(inputs / "open.gpkg"), "--size", "10", "--refine-release", "4", "-o", str(out)]
    assert main(args) == 0
    printed = capsys.readouterr().out
    assert "min angle" in printed and "below 20°" in printed and "triangles" in printed
    raw = read_mesh(out)
    assert CRS.from_user_input((tmp_path / "terrain.msh.prj").read_text()) == CRS.from_epsg(32632)
    assert raw.boundary_names == ("wall", "open", "obstacle")
    mesh = build_mesh(raw)  # valid for the solver
    # groups: the open side is x = 300, the obstacle ring bounds the hole
    for name, check in (("open", lambda m: np.allclose(m[:, 0], 300)), ("obstacle", None)):
        edges = raw.boundary_edges[raw.boundary_tags == raw.boundary_names.index(name)]
        mids = raw.nodes[edges].mean(axis=1)
        if check is not None:
            assert check(mids), name
        else:
            ring = shapely.box(220, -10, 240, 10).exterior
            assert (shapely.distance(ring, shapely.points(mids[:, :2])) < 1e-6).all()
    corners = [raw.nodes[raw.triangles[:, k], :2] for k in range(3)]
    plan_area = 0.5 * np.abs(np.cross(corners[1] - corners[0], corners[2] - corners[0]))
    assert plan_area.sum() == pytest.approx(300 * 100 - 20 * 20, rel=1e-9)  # the hole is cut out
    assert mesh.cell_area.sum() > plan_area.sum()  # true areas: larger on the slope
    # z is the DEM's (bilinear), finer cells in the release area
    dem = read_raster(inputs / "dem.tif")
    np.testing.assert_allclose(raw.nodes[:, 2], dem.sample(raw.nodes[:, 0], raw.nodes[:, 1], "n"), atol=1e-9)
    c = mesh.cell_centroid
    inside = np.hypot(c[:, 0] - 50, c[:, 1]) < 12
    far = c[:, 0] > 150
    edge = np.sqrt(4 * mesh.cell_area / math.sqrt(3))
    assert edge[inside].mean() < 5.5 and edge[far].mean() > 8.0


def test_steep_and_curved_terrain_refinement(inputs):
    dem = read_raster(inputs / "dem.tif")
    outline = shapely.box(0, -50, 300, 50)
    plain = build_mesh(dem_mesh(dem, outline, SizeSpec(size=12.0)).raw)
    steep = build_mesh(dem_mesh(dem, outline, SizeSpec(size=12.0, steep_angle_deg=30, steep_size=6.0)).raw)
    curved = build_mesh(dem_mesh(dem, outline, SizeSpec(size=12.0, max_turn_deg=3.0)).raw)
    x = lambda m: m.cell_centroid[:, 0]  # noqa: E731
    on_slope = lambda m: x(m) < 110  # noqa: E731
    on_bend = lambda m: (x(m) > 125) & (x(m) < 155)  # noqa: E731
    assert steep.cell_area[on_slope(steep)].mean() < 0.4 * plain.cell_area[on_slope(plain)].mean()
    assert curved.cell_area[on_bend(curved)].mean() < 0.6 * plain.cell_area[on_bend(plain)].mean()
    assert curved.cell_area[x(curved) > 200].mean() == pytest.approx(
        plain.cell_area[x(plain) > 200].mean(), rel=0.25
    )


def test_mesh_command_option_errors(inputs, tmp_path, capsys):
    out = str(tmp_path / "x.msh")
    assert main(["mesh", "-o", out]) == 1
    assert (
        main(["mesh", "rectangle", "--lx", "1", "--ly", "1", "--size", "0.1", "--outline", "o", "-o", out])
        == 1
    )
    assert main(["mesh", "--dem", str(inputs / "dem.tif"), "--size", "5", "-o", out]) == 1
    dem, outline = str(inputs / "dem.tif"), str(inputs / "outline.geojson")
    assert (
        main(["mesh", "--dem", dem, "--outline", outline, "--size", "5", "--refine-release", "2", "-o", out])
        == 1
    )
    err = capsys.readouterr().err
    assert "give what to mesh" in err and "--outline need --dem" in err
    assert "needs --outline" in err and "--refine-release needs --release" in err


def test_an_inflow_stretch_is_its_own_group(inputs):
    """``inflow_boundary`` (``--inflow``, ``[mesh] build`` ``inflow``) marks the outline
    segments along it as the group ``inflow``, beside ``open`` and ``wall``."""
    dem = read_raster(inputs / "dem.tif")
    raw = dem_mesh(
        dem,
        shapely.box(0, -50, 300, 50),
        SizeSpec(size=12.0),
        open_boundary=shapely.LineString([(300, -60), (300, 60)]),
        inflow_boundary=shapely.LineString([(0, -20), (0, 20)]),
    ).raw
    assert set(raw.boundary_names) == {"wall", "open", "inflow"}
    edges = raw.boundary_edges[raw.boundary_tags == raw.boundary_names.index("inflow")]
    ends = raw.nodes[edges][:, :, :2]
    assert np.allclose(ends[:, :, 0], 0.0) and (np.abs(ends[:, :, 1]) <= 20.0 + 1e-9).all()
    assert np.linalg.norm(ends[:, 1] - ends[:, 0], axis=1).sum() == pytest.approx(40.0, rel=1e-9)
