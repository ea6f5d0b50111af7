"""`unsgran mesh --dem`: the valid-data outline, size zones (path line, earlier run's
footprint), the triangle estimate and its limit, and the CRS fallbacks (release CRS, local)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import shapely
from pyproj import CRS
from terrain_support import UTM32, write_dem, write_polygons

from unsgran.cli import main
from unsgran.errors import CaseError, MeshError
from unsgran.geometry.sizing import Zone, zone_sizes
from unsgran.geometry.terrain import SizeSpec, dem_mesh
from unsgran.geometry.terrain_files import Refinements, terrain_mesh_from_files
from unsgran.io.meshfile import read_mesh
from unsgran.io.ugrid import build_dataset, write_result
from unsgran.mesh import build_mesh
from unsgran.terrain.dem import load_dem
from unsgran.terrain.outline import valid_data_outline
from unsgran.terrain.synthetic import SlopeToPlain, slope_dem

PROFILE = SlopeToPlain(35.0, 120.0, 160.0, z_top=500.0)
# 85 x 35 cells of 4 m over x -20..320, y -70..70; valid: columns 3..76, rows 5..34
VALID_BOX = (-8.0, -70.0, 288.0, 50.0)


def collared_dem():
    dem = slope_dem(PROFILE, (-20, -70, 320, 70), 4.0, crs_wkt=UTM32)
    values = dem.values.copy()
    values[:5, :] = np.nan
    values[:, -8:] = np.nan
    values[:, :3] = np.nan
    return dataclasses.replace(dem, values=values)


def plan_area(raw) -> float:
    a, b, c = (raw.nodes[raw.triangles[:, k], :2] for k in range(3))
    u, v = b - a, c - a
    return float(0.5 * np.abs(u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]).sum())


def edge_lengths(mesh) -> np.ndarray:
    return np.sqrt(4 * mesh.cell_area / math.sqrt(3))  # equilateral edge of each cell's area


def test_valid_data_outline_is_the_data_area_shrunk_by_the_stencil_and_margin():
    dem = collared_dem()
    outline, note = valid_data_outline(dem, size=10.0)
    inset = 1.5 * 4.0 + 4.0  # 1.5 cells + tolerance max(cell, size / 4)
    x0, y0, x1, y1 = VALID_BOX
    assert outline.area == pytest.approx((x1 - x0 - 2 * inset) * (y1 - y0 - 2 * inset), rel=1e-9)
    assert len(outline.exterior.coords) == 5 and "75% of the DEM's cells" in note
    shrunk, _ = valid_data_outline(dem, size=10.0, margin=5.0)
    assert shrunk.area == pytest.approx((x1 - x0 - 2 * (inset + 5)) * (y1 - y0 - 2 * (inset + 5)), rel=1e-9)
    mesh = dem_mesh(dem, outline, SizeSpec(size=10.0))  # no no-data cell under it
    assert plan_area(mesh.raw) == pytest.approx(outline.area, rel=1e-9)
    with pytest.raises(CaseError, match="is gone once shrunk"):
        valid_data_outline(dem, size=10.0, margin=60.0)


def test_valid_data_outline_keeps_no_data_holes_as_obstacles():
    dem = collared_dem()
    values = dem.values.copy()
    values[15:18, 40:43] = np.nan  # a 12 m x 12 m hole at x 140..152, y -2..10
    outline, note = valid_data_outline(dataclasses.replace(dem, values=values), size=10.0)
    assert len(outline.interiors) == 1 and "1 no-data hole(s)" in note
    hole = shapely.Polygon(outline.interiors[0])
    assert hole.contains(shapely.box(140, -2, 152, 10))
    voids = dem.values.copy()
    voids[13:28:7, 12:69:8] = np.nan  # 3 x 8 single-cell voids 28 m x 32 m apart: 24 separate holes
    with pytest.raises(CaseError, match="24 no-data holes inside the valid-data area"):
        valid_data_outline(dataclasses.replace(dem, values=voids), size=10.0)


def test_case_builds_a_valid_data_mesh_and_names_bad_keys(tmp_path):
    from unsgran.case import Case
    from unsgran.geometry.terrain_files import build_case_terrain_mesh

    write_dem(tmp_path / "dem.tif", collared_dem())
    write_polygons(tmp_path / "release.gpkg", [shapely.Point(50, 0).buffer(15)])

    def case(**build):
        data = {
            "mesh": {"file": "m.msh", "build": {"kind": "dem", **build}},
            "terrain": {"dem": "dem.tif"},
            "release": {"polygon": "release.gpkg", "polygon_thickness": 2.0},
            "material": {"phi_bed": 20.0},
            "time": {"end": 1.0, "output_interval": 1.0},
        }
        return Case.from_dict(data, base_dir=tmp_path, source="c.toml")

    good = {"outline": "valid-data", "outline_margin": 5.0, "size": 10.0, "refine_release": 5.0}
    path = build_case_terrain_mesh(case(**good), {k: v for k, v in good.items()}, tmp_path / "m.msh")
    x0, y0, x1, y1 = VALID_BOX
    d = 1.5 * 4.0 + 4.0 + 5.0
    assert plan_area(read_mesh(path)) == pytest.approx((x1 - x0 - 2 * d) * (y1 - y0 - 2 * d), rel=1e-9)
    for build, words in (
        ({"outline": "release.gpkg", "outline_margin": 5.0, "size": 10.0}, "outline_margin applies to"),
        ({"outline": "valid-data", "size": 10.0, "refine_path": 3.0}, "refine_path needs path"),
        ({"outline": "valid-data", "size": 10.0, "path_margin": "wide"}, "path_margin = 'wide'; expected"),
        ({"outline": "valid-data", "size": 10.0, "max_elements": 0}, "max_elements = 0; expected a whole"),
    ):
        with pytest.raises(CaseError, match=words) as err:
            build_case_terrain_mesh(case(**build), build, tmp_path / "bad.msh")
        assert "c.toml: [mesh] build" in str(err.value) and not (tmp_path / "bad.msh").exists()
    near_edge = {"outline": "valid-data", "outline_margin": 40.0, "size": 10.0}  # outline from x = 42 m
    with pytest.raises(MeshError, match="of the release polygons lie outside the valid-data outline"):
        build_case_terrain_mesh(case(**near_edge), near_edge, tmp_path / "bad.msh")


def test_estimate_matches_gmsh_and_the_limit_refuses(tmp_path, capsys):
    dem = collared_dem()
    outline, _ = valid_data_outline(dem, size=8.0)
    lines = []
    for spec in (SizeSpec(size=8.0), SizeSpec(size=12.0, steep_angle_deg=30, steep_size=5.0)):
        mesh = dem_mesh(dem, outline, spec, log=lines.append)
        estimate = int(lines[-1].split()[1].replace(",", ""))
        assert estimate == pytest.approx(len(mesh.raw.triangles), rel=0.1), spec
    with pytest.raises(MeshError, match="more than the limit of 100"):
        dem_mesh(dem, outline, SizeSpec(size=8.0), max_elements=100)
    from unsgran.io.export_raster import write_geotiff

    write_geotiff(tmp_path / "dem.tif", dem, nodata=-9999.0, dtype="float64")  # a collar of -9999
    out = tmp_path / "m.msh"
    args = [
        "mesh",
        "--dem",
        str(tmp_path / "dem.tif"),
        "--outline",
        "valid-data",
        "--size",
        "8",
        "-o",
        str(out),
    ]
    assert main([*args, "--max-elements", "100"]) == 1
    assert "--max-elements N" in capsys.readouterr().err and not out.exists()
    assert main(args) == 0
    printed = capsys.readouterr().out
    assert "estimated" in printed and "outline = valid-data" in printed and out.is_file()
    assert plan_area(read_mesh(out)) == pytest.approx(outline.area, rel=1e-9)  # the same outline


def test_zone_sizes_are_fine_within_the_margin_and_graded_beyond():
    line = shapely.LineString([(0, 0), (100, 0)])
    zone = Zone(line, size=2.0, margin=10.0, ramp=40.0)
    step = 1.0
    sizes = zone_sizes(zone, background=20.0, x0=0.0, y0=-60.0, step=step, shape=(121, 101))
    at = lambda y: sizes[int(round((y + 60) / step)), 50]  # noqa: E731  (x = 50)
    assert at(0) == 2.0 and at(9.0) == 2.0
    assert at(30.0) == pytest.approx(2.0 + 18.0 * (30.0 - 10.0 - 0.5) / 40.0, abs=0.5)  # half a cell
    assert np.isinf(at(-55.0))  # beyond margin + ramp: the background decides


def test_path_and_footprint_refine_the_mesh(tmp_path, capsys):
    dem = slope_dem(PROFILE, (-20, -70, 320, 70), 4.0, crs_wkt=UTM32)
    write_dem(tmp_path / "dem.tif", dem)
    write_polygons(tmp_path / "outline.geojson", [shapely.box(0, -50, 300, 50)])
    write_polygons(tmp_path / "path.geojson", [shapely.LineString([(20, 20), (280, 20)])])
    spec = SizeSpec(size=16.0, refine_distance=20.0)
    along = terrain_mesh_from_files(
        tmp_path / "dem.tif",
        tmp_path / "outline.geojson",
        spec,
        refinements=Refinements(path=tmp_path / "path.geojson", path_size=4.0, path_margin=8.0),
    )
    mesh = build_mesh(along.raw)
    y = mesh.cell_centroid[:, 1]
    edge = edge_lengths(mesh)
    assert edge[np.abs(y - 20) < 5].mean() < 5.0 and edge[y < -30].mean() > 12.0
    # An earlier run that covered x 100..200, y -20..0: its footprint is refined
    raw = along.raw
    c = raw.nodes[raw.triangles].mean(axis=1)
    h_max = np.where((c[:, 0] > 100) & (c[:, 0] < 200) & (c[:, 1] > -20) & (c[:, 1] < 0), 1.0, 0.0)
    write_result(fake_result(raw, h_max, UTM32), tmp_path / "coarse.nc")
    args = ["mesh", "--dem", str(tmp_path / "dem.tif"), "--outline", str(tmp_path / "outline.geojson")]
    args += ["--size", "16", "--refine-distance", "20", "--footprint", str(tmp_path / "coarse.nc")]
    args += ["--refine-footprint", "4", "--footprint-margin", "6", "--footprint-threshold", "0.5"]
    args += ["-o", str(tmp_path / "fine.msh")]
    assert main(args) == 0
    assert "where h_max >= 0.5 m" in capsys.readouterr().out
    fine = build_mesh(read_mesh(tmp_path / "fine.msh"))
    x, y, edge = fine.cell_centroid[:, 0], fine.cell_centroid[:, 1], edge_lengths(fine)
    in_footprint = (x > 105) & (x < 195) & (y > -15) & (y < -5)
    assert edge[in_footprint].mean() < 5.0 and edge[x < 40].mean() > 12.0
    assert main([*args[:-2], "--footprint-threshold", "2", "-o", str(tmp_path / "x.msh")]) == 1
    assert "no face of the earlier run reached h_max >= 2 m" in capsys.readouterr().err
    assert main([*args[:9], "--refine-footprint", "4", "-o", str(tmp_path / "x.msh")]) == 1
    assert "--refine-footprint needs --footprint" in capsys.readouterr().err


def fake_result(raw, h_max: np.ndarray, crs_wkt):
    """A result.nc of one output on ``raw`` with the given peak thickness."""
    n = len(raw.triangles)
    c = raw.nodes[raw.triangles].mean(axis=1)
    return build_dataset(
        nodes=raw.nodes,
        triangles=raw.triangles,
        face_centroids=c,
        bed_elevation=raw.nodes[:, 2],
        times=np.array([0.0]),
        h=h_max[None, :],
        velocity=np.zeros((1, n, 3)),
        h_max=h_max,
        speed_max=np.zeros(n),
        volume=np.array([0.0]),
        crs_wkt=crs_wkt,
    )


def test_dem_without_crs_takes_the_release_polygons_crs(tmp_path, caplog):
    dem = dataclasses.replace(slope_dem(PROFILE, (-20, -70, 320, 70), 4.0), crs_wkt=None)
    write_dem(tmp_path / "dem.tif", dem)
    write_polygons(tmp_path / "outline.gpkg", [shapely.box(0, -50, 300, 50)], crs=None)
    write_polygons(tmp_path / "release.gpkg", [shapely.Point(50, 0).buffer(15)], crs=UTM32)
    with caplog.at_level("WARNING", logger="unsgran"):
        mesh = terrain_mesh_from_files(
            tmp_path / "dem.tif",
            tmp_path / "outline.gpkg",
            SizeSpec(size=20.0),
            release=tmp_path / "release.gpkg",
        )
    assert CRS.from_user_input(mesh.crs_wkt) == CRS.from_epsg(32632)
    assert "has no coordinate reference system; taking EPSG:32632" in caplog.text
    with pytest.raises(CaseError, match="has no coordinate reference system"):  # no release: no fallback
        terrain_mesh_from_files(tmp_path / "dem.tif", tmp_path / "outline.gpkg", SizeSpec(size=20.0))


def test_local_crs_meshes_without_a_crs(tmp_path, capsys):
    dem = dataclasses.replace(slope_dem(PROFILE, (-20, -70, 320, 70), 4.0), crs_wkt=None)
    write_dem(tmp_path / "dem.tif", dem)
    write_polygons(tmp_path / "outline.gpkg", [shapely.box(0, -50, 300, 50)], crs=None)
    out = tmp_path / "lab.msh"
    args = ["mesh", "--dem", str(tmp_path / "dem.tif"), "--outline", str(tmp_path / "outline.gpkg")]
    assert main([*args, "--size", "20", "--crs", "local", "-o", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "no CRS (local coordinates)" in printed and "carry no CRS" in printed
    assert out.is_file() and not (tmp_path / "lab.msh.prj").exists()
    assert load_dem(tmp_path / "dem.tif", "local").crs_wkt is None
    write_dem(tmp_path / "utm.tif", slope_dem(PROFILE, (-20, -70, 320, 70), 4.0, crs_wkt=UTM32))
    with pytest.raises(CaseError, match="'local' was declared"):
        load_dem(tmp_path / "utm.tif", "local")


def test_exports_of_a_local_run_carry_no_crs_and_say_so(tmp_path, caplog):
    import rasterio

    from unsgran.io.export import export_result

    dem = dataclasses.replace(slope_dem(PROFILE, (-20, -70, 320, 70), 4.0), crs_wkt=None)
    raw = dem_mesh(dem, shapely.box(0, -50, 300, 50), SizeSpec(size=25.0)).raw
    c = raw.nodes[raw.triangles].mean(axis=1)
    write_result(fake_result(raw, np.where(c[:, 0] < 100, 1.0, 0.0), None), tmp_path / "result.nc")
    with caplog.at_level("WARNING", logger="unsgran"):
        export_result(tmp_path / "result.nc", tmp_path, vtu=False, cell_size=10.0, threshold=0.5)
    assert "carry no geographic CRS" in caplog.text
    with rasterio.open(tmp_path / "rasters" / "peak_thickness.tif") as src:
        assert src.crs is None and src.read(1, masked=True).max() == 1.0


def test_a_case_takes_the_release_crs_or_none_when_local(tmp_path, caplog):
    from unsgran.case import Case
    from unsgran.terrain.dem import case_crs_wkt

    dem = dataclasses.replace(slope_dem(PROFILE, (-20, -70, 320, 70), 4.0), crs_wkt=None)
    write_dem(tmp_path / "bare.tif", dem)
    write_polygons(tmp_path / "release.gpkg", [shapely.Point(50, 0).buffer(15)], crs=UTM32)
    write_polygons(tmp_path / "lab.gpkg", [shapely.Point(50, 0).buffer(15)], crs=None)

    def case(release: str, **terrain) -> Case:
        data = {
            "mesh": {"file": "m.msh"},
            "terrain": {"dem": "bare.tif", **terrain},
            "release": {"polygon": release, "polygon_thickness": 2.0},
            "material": {"phi_bed": 20.0},
            "time": {"end": 1.0, "output_interval": 1.0},
        }
        return Case.from_dict(data, base_dir=tmp_path, source="c.toml")

    with caplog.at_level("WARNING", logger="unsgran"):
        assert CRS.from_user_input(case_crs_wkt(case("release.gpkg"))) == CRS.from_epsg(32632)
    assert "taking EPSG:32632 (WGS 84 / UTM zone 32N) from the release polygons" in caplog.text
    assert case_crs_wkt(case("lab.gpkg", crs="local")) is None
    with pytest.raises(CaseError, match="has no coordinate reference system"):
        case_crs_wkt(case("lab.gpkg"))
