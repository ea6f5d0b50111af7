"""Outputs of a real-terrain run: result.nc for QGIS/ParaView (VTK's UGRID reader, xugrid),
hazard GeoTIFFs on the DEM's grid and CRS, the runout GeoPackage, the ParaView series, and
the pictures. The run: a geographic DEM (reprojected on request) of a slope into a plain,
polygons in longitude/latitude, built and run from one case file with ``unsgran run``."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
import rasterio
import shapely
import xarray as xr
from pyproj import CRS
from terrain_support import write_polygons

from unsgran.cli import main
from unsgran.io.export import face_index, runout_area
from unsgran.io.export_raster import write_geotiff
from unsgran.io.ugrid import CRS_VAR, read_result
from unsgran.terrain.crs import reproject_raster, transformer
from unsgran.terrain.synthetic import SlopeToPlain, slope_dem, to_map

UTM16 = CRS.from_epsg(32616)
ORIGIN = (755_000.0, 4_060_000.0)  # UTM 16N, Tennessee
AZIMUTH = -30.0  # downhill towards east-south-east
PROFILE = SlopeToPlain(30.0, 150.0, 200.0, z_top=800.0)

CASE = """
[mesh]
file = "mesh/slope.msh"
build = {{ kind = "dem", outline = "outline.geojson", size = 10.0, refine_release = 6.0, open = "open.json" }}

[terrain]
dem = "dem.tif"
reproject = true

[release]
polygon = "release.geojson"
polygon_thickness = "depth"
thickness = "vertical"

[material]
phi_bed = 24.0
phi_int = 30.0
density = 1800.0

[numerics]
h_dry = 0.01

[time]
end = {end}
output_interval = 1.0
stop_at_rest = true

[boundaries]
open = "open"

[output]
rasters = true
vtu = true
threshold = 0.05
"""


def lon_lat(points_xy: np.ndarray) -> np.ndarray:
    lon, lat = transformer(UTM16, "EPSG:4326").transform(points_xy[:, 0], points_xy[:, 1])
    return np.column_stack([lon, lat])


def local(xi: np.ndarray, eta: np.ndarray) -> np.ndarray:
    x, y = to_map(np.asarray(xi, float), np.asarray(eta, float), AZIMUTH, ORIGIN)
    return np.column_stack([x, y])


def write_inputs(folder: Path, end: float = 40.0) -> Path:
    """Geographic DEM + GeoJSON polygons (lon/lat) + the case file; returns the case path."""
    outline = local([0, 420, 420, 0], [-70, -70, 70, 70])
    box = shapely.Polygon(outline).buffer(60).bounds
    utm = slope_dem(PROFILE, box, 5.0, AZIMUTH, ORIGIN, UTM16.to_wkt())
    write_geotiff(
        folder / "dem.tif", reproject_raster(utm, CRS.from_epsg(4326)), nodata=None, dtype="float32"
    )
    centre = local([60.0], [0.0])[0]
    ring = np.array(
        [centre + 22 * np.array([math.cos(t), math.sin(t)]) for t in np.linspace(0, 2 * math.pi, 48)]
    )
    wgs = CRS.from_epsg(4326).to_wkt()
    write_polygons(folder / "outline.geojson", [shapely.Polygon(lon_lat(outline))], crs=wgs)
    write_polygons(
        folder / "release.geojson",
        [shapely.Polygon(lon_lat(ring))],
        crs=wgs,
        fields={"depth": np.array([4.0])},
    )
    write_polygons(folder / "open.json", [shapely.LineString(lon_lat(local([420, 420], [-90, 90])))], crs=wgs)
    case = folder / "case.toml"
    case.write_text(CASE.format(end=end))
    return case


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    folder = tmp_path_factory.mktemp("terrain_run")
    case = write_inputs(folder)
    out = folder / "out"
    assert main(["run", str(case), "--out", str(out), "-q"]) == 0
    return folder, out


def test_mesh_was_built_with_groups_and_crs(run):
    folder, _ = run
    from unsgran.io.meshfile import read_mesh

    raw = read_mesh(folder / "mesh" / "slope.msh")
    assert set(raw.boundary_names) == {"open", "wall"}
    assert CRS.from_user_input((folder / "mesh" / "slope.msh.prj").read_text()) == UTM16


def test_result_has_the_crs_and_the_ugrid_layout(run):
    _, out = run
    ds = xr.open_dataset(out / "result.nc", decode_times=False)
    assert CRS.from_user_input(ds[CRS_VAR].attrs["crs_wkt"]) == UTM16
    assert CRS.from_user_input(ds[CRS_VAR].attrs["wkt"]) == UTM16 and ds[CRS_VAR].attrs["wkt"].isascii()
    assert ds[CRS_VAR].attrs["epsg"] == 32616 and ds[CRS_VAR].attrs["EPSG_code"] == "EPSG:32616"
    assert ds["mesh2d_face_nodes"].dtype == np.int32 and ds["mesh2d_face_nodes"].attrs["start_index"] == 0
    assert ds["time"].dtype == np.float64
    assert list(ds.indexes) == ["time"]  # no index variables for the mesh dimensions
    for name, variable in ds.data_vars.items():
        assert "long_name" in variable.attrs, name
        if name in ("mesh2d", "mesh2d_face_nodes", CRS_VAR):  # topology and grid mapping: no units
            continue
        assert "units" in variable.attrs, name
        if name in ("volume", "outflow_volume"):  # time series: deliberately not on the mesh
            assert "mesh" not in variable.attrs, name
        else:
            assert variable.attrs["mesh"] == "mesh2d" and variable.attrs["location"] in ("face", "node"), name
            assert variable.attrs["grid_mapping"] == CRS_VAR, name
    assert ds.attrs["dem_grid"] and Path(ds.attrs["dem_file"]).name == "dem.tif"
    assert abs(ds.attrs["relative_volume_error"]) < 1e-12


def test_vtk_ugrid_reader_and_xugrid_read_the_result(run):
    vtk = pytest.importorskip("vtk")
    from vtk.util.numpy_support import vtk_to_numpy

    _, out = run
    ds = read_result(out / "result.nc")
    reader = vtk.vtkNetCDFUGRIDReader()
    reader.SetFileName(str(out / "result.nc"))
    reader.UpdateInformation()
    times = reader.GetOutputInformation(0).Get(vtk.vtkStreamingDemandDrivenPipeline.TIME_STEPS())
    np.testing.assert_allclose(times, ds["time"].values)
    reader.UpdateTimeStep(times[-1])
    grid = reader.GetOutput()
    assert grid.GetNumberOfCells() == ds.sizes["mesh2d_nFaces"]
    assert grid.GetNumberOfPoints() == ds.sizes["mesh2d_nNodes"]
    np.testing.assert_allclose(vtk_to_numpy(grid.GetCellData().GetArray("h")), ds["h"].values[-1])
    np.testing.assert_allclose(vtk_to_numpy(grid.GetCellData().GetArray("h_max")), ds["h_max"].values)
    import xugrid as xu

    uds = xu.open_dataset(out / "result.nc")
    assert uds["h"].ugrid.grid.n_face == ds.sizes["mesh2d_nFaces"]
    assert uds.ugrid.grid.crs == UTM16


def test_hazard_rasters_are_at_the_mesh_resolution_on_the_dem_corners(run):
    folder, out = run
    from unsgran.io.export import mesh_cell_size
    from unsgran.terrain.dem import load_dem

    dem = load_dem(folder / "dem.tif", reproject=True)  # the grid the run used (UTM 16N)
    ds = read_result(out / "result.nc")
    x, y, faces = (ds[n].values for n in ("mesh2d_node_x", "mesh2d_node_y", "mesh2d_face_nodes"))
    edges = np.hypot(x[faces] - x[np.roll(faces, 1, axis=1)], y[faces] - y[np.roll(faces, 1, axis=1)])
    cell = mesh_cell_size(ds)
    assert 0.75 * 0.5 * np.median(edges) <= cell <= 0.5 * np.median(edges)  # half the median edge, rounded
    assert cell != pytest.approx(dem.dx)  # not the DEM's cell
    h_max_grid = None
    for name in ("peak_thickness", "peak_speed", "peak_pressure", "deposit_thickness", "arrival_time"):
        with rasterio.open(out / "rasters" / f"{name}.tif") as src:
            assert CRS.from_user_input(src.crs.to_wkt()) == UTM16, name
            t = src.transform
            assert (t.a, t.e) == pytest.approx((cell, -cell)), name
            for offset, side in (((t.c - dem.x0) / cell, "column"), ((dem.y0 - t.f) / cell, "row")):
                assert offset == pytest.approx(round(offset), abs=1e-6), (name, side)  # on the DEM's corner
            assert t.c <= x.min() and t.f >= y.max()  # covers the mesh
            assert t.c + src.width * cell >= x.max() and t.f - src.height * cell <= y.min()
            values = src.read(1, masked=True)
            assert src.nodata == -9999.0 and values.mask.any() and (~values.mask).sum() > 100
            if name == "peak_thickness":
                h_max_grid = values
            if name == "arrival_time":
                assert float(values.min()) == 0.0 and float(values.max()) <= ds["time"].values[-1]
            if name == "peak_pressure":
                speed = rasterio.open(out / "rasters" / "peak_speed.tif").read(1, masked=True)
                np.testing.assert_allclose(values, 1e-3 * 1800 * speed**2, rtol=1e-5)
    # each cell holds the value of the face under its centre
    from unsgran.terrain.raster import Raster

    with rasterio.open(out / "rasters" / "peak_thickness.tif") as src:
        t = src.transform
        grid = Raster(np.zeros(src.shape), t.c, t.f, t.a, -t.e, None, None, "g")
    index = face_index(ds, grid)
    inside = index >= 0
    np.testing.assert_allclose(h_max_grid[inside], ds["h_max"].values[index[inside]], rtol=1e-6)
    assert h_max_grid.mask[~inside].all()


def test_runout_polygon(run):
    import pyogrio

    _, out = run
    ds = read_result(out / "result.nc")
    meta, _, wkb, fields = pyogrio.raw.read(out / "rasters" / "runout.gpkg", layer="runout")
    assert CRS.from_user_input(meta["crs"]) == UTM16
    area = shapely.from_wkb(wkb[0])
    assert area.geom_type == "MultiPolygon" and area.is_valid
    faces = ds["mesh2d_face_nodes"].values[ds["h_max"].values >= 0.05]
    x, y = ds["mesh2d_node_x"].values, ds["mesh2d_node_y"].values
    plan = 0.5 * np.abs(
        (x[faces[:, 1]] - x[faces[:, 0]]) * (y[faces[:, 2]] - y[faces[:, 0]])
        - (x[faces[:, 2]] - x[faces[:, 0]]) * (y[faces[:, 1]] - y[faces[:, 0]])
    )
    assert area.area == pytest.approx(plan.sum(), rel=1e-9)
    assert dict(zip(meta["fields"], fields, strict=True))["threshold_m"][0] == 0.05
    assert runout_area(ds, 1e9).is_empty


def test_paraview_series_reads_back(run):
    vtk = pytest.importorskip("vtk")
    from vtk.util.numpy_support import vtk_to_numpy

    _, out = run
    ds = read_result(out / "result.nc")
    root = ET.parse(out / "paraview" / "result.pvd").getroot()
    entries = root.findall("./Collection/DataSet")
    np.testing.assert_allclose([float(e.get("timestep")) for e in entries], ds["time"].values)
    reader = vtk.vtkXMLUnstructuredGridReader()
    reader.SetFileName(str(out / "paraview" / entries[-1].get("file")))
    reader.Update()
    grid = reader.GetOutput()
    assert grid.GetNumberOfCells() == ds.sizes["mesh2d_nFaces"]
    np.testing.assert_allclose(vtk_to_numpy(grid.GetCellData().GetArray("h")), ds["h"].values[-1])
    velocity = vtk_to_numpy(grid.GetCellData().GetArray("velocity"))
    assert velocity.shape == (ds.sizes["mesh2d_nFaces"], 3)
    np.testing.assert_allclose(
        vtk_to_numpy(grid.GetPointData().GetArray("bed_elevation")), ds["bed_elevation"]
    )
    np.testing.assert_allclose(vtk_to_numpy(grid.GetPoints().GetData())[:, 2], ds["mesh2d_node_z"].values)


def test_export_command_redoes_the_outputs(run, tmp_path, capsys):
    _, out = run
    assert (
        main(["export", str(out / "result.nc"), "--out", str(tmp_path), "--no-vtu", "--cell-size", "4"]) == 0
    )
    printed = capsys.readouterr().out
    assert "peak_speed.tif" in printed and "runout.gpkg" in printed and "paraview" not in printed
    with rasterio.open(tmp_path / "rasters" / "peak_thickness.tif") as src:  # the cell asked for
        assert src.transform.a == 4.0
    dem_dx = float(read_result(out / "result.nc").attrs["dem_grid"].split()[2])
    assert (
        main(
            [
                "export",
                str(out / "result.nc"),
                "--out",
                str(tmp_path / "d"),
                "--no-vtu",
                "--raster-grid",
                "dem",
            ]
        )
        == 0
    )
    with rasterio.open(tmp_path / "d" / "rasters" / "peak_thickness.tif") as src:  # the run's DEM cells
        assert src.transform.a == dem_dx


def test_bad_run_input_writes_nothing(tmp_path, capsys):
    case = write_inputs(tmp_path)
    case.write_text(case.read_text().replace("reproject = true", "reproject = false"))
    out = tmp_path / "out"
    assert main(["run", str(case), "--out", str(out), "-q"]) == 2
    err = capsys.readouterr().err
    assert "geographic" in err and "[terrain] reproject = true" in err
    assert not out.exists() and not (tmp_path / "mesh" / "slope.msh").exists()


def test_render_writes_pictures_animation_and_maps(run, tmp_path):
    pytest.importorskip("pyvista")
    _, out = run
    assert (
        main(
            ["render", str(out / "result.nc"), "--out", str(tmp_path), "--times", "0,5", "--animation", "gif"]
        )
        == 0
    )
    from PIL import Image

    pictures = sorted(tmp_path.glob("flow_t*.png"))
    assert [p.name for p in pictures] == ["flow_t0000.00s.png", "flow_t0005.00s.png"]
    for path in pictures:
        image = np.asarray(Image.open(path).convert("RGB"), dtype=float)
        assert image.shape == (720, 1280, 3) and image.std() > 10  # not blank
    a, b = (np.asarray(Image.open(p).convert("RGB"), dtype=float) for p in pictures)
    assert np.abs(a - b).mean() > 0.1  # the flow moved
    with Image.open(tmp_path / "flow.gif") as gif:
        assert gif.n_frames >= 5
    maps = {p.stem for p in (tmp_path / "maps").glob("*.png")}
    assert maps == {"peak_thickness", "peak_speed", "peak_pressure", "deposit_thickness", "arrival_time"}


def test_boundary_segments_are_the_edges_of_one_face():
    pytest.importorskip("matplotlib")
    from unsgran.geometry import structured_rectangle
    from unsgran.viz.maps import boundary_segments

    nx, ny = 7, 5  # a structured grid of 2 nx ny triangles: 2 (nx + ny) boundary edges
    faces = np.random.default_rng(1).permutation(structured_rectangle(nx, ny, 7.0, 5.0).triangles)
    segments = boundary_segments(faces)
    assert len(segments) == 2 * (nx + ny)
    assert np.all(segments[:, 0] < segments[:, 1])
    node_row, node_col = np.divmod(segments, nx + 1)
    on_side = (node_row == 0) | (node_row == ny) | (node_col == 0) | (node_col == nx)
    assert on_side.all()
    edges = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
    unique, count = np.unique(edges, axis=0, return_counts=True)
    assert np.array_equal(segments, unique[count == 1])


@pytest.mark.parametrize(
    ("value", "expected"),
    [(4.5, 4.0), (9.99, 8.0), (10.0, 10.0), (0.37, 0.3), (2.6, 2.5), (1.49, 1.2), (1.19, 1.0)],
)
def test_nice_floor_rounds_down_to_a_round_cell(value, expected):
    from unsgran.io.export import nice_floor

    assert nice_floor(value) == pytest.approx(expected, rel=1e-12)
    assert 0.75 * value <= nice_floor(value) <= value


def test_grid_without_a_dem_is_at_the_mesh_resolution_on_round_corners():
    from test_ugrid import tiny_inputs

    from unsgran.io.export import export_grid
    from unsgran.io.ugrid import build_dataset

    nodes, triangles = tiny_inputs()["nodes"], tiny_inputs()["triangles"]
    shifted = nodes + np.array([1000.3, 2000.7, 0.0])  # 2 m squares cut by diagonals
    ds = build_dataset(**tiny_inputs(nodes=shifted, face_centroids=shifted[triangles].mean(axis=1)))
    grid = export_grid(ds)
    assert grid.dx == grid.dy == 0.5  # half the median edge (1 m), a round number
    assert grid.x0 == 1000.0 and grid.y0 == 2003.0  # corners on multiples of the cell
    assert grid.shape == (5, 5)  # rows 2003 -> 2000.5 (covers 2000.7), columns 1000 -> 1002.5 (1002.3)
    assert export_grid(ds, cell_size=0.25).dx == 0.25
    with pytest.raises(Exception, match="raster grid"):
        export_grid(ds, grid="cells")


def test_hazard_fields_without_a_speed_series_use_the_velocity():
    from test_ugrid import tiny_inputs

    from unsgran.io.export import hazard_fields
    from unsgran.io.ugrid import build_dataset

    inputs = tiny_inputs()
    ds = build_dataset(**inputs)
    full = {f.name: f.values for f in hazard_fields(ds, 0.1)}
    no_speed = {f.name: f.values for f in hazard_fields(ds.drop_vars("speed"), 0.1)}
    np.testing.assert_allclose(no_speed["peak_speed"], full["peak_speed"], rtol=1e-6)
    bare = ds.drop_vars(["speed", "velocity_x", "velocity_y", "velocity_z"])
    np.testing.assert_array_equal(
        {f.name: f.values for f in hazard_fields(bare, 0.1)}["peak_speed"], ds["speed_max"]
    )
