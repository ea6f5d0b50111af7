"""Terrain input: DEMs with their CRS, polygons in any orientation and CRS, and the bad inputs
(geographic CRS without the option, no CRS, no-data under the outline, release outside the
outline, self-intersecting outline): each a clear error, nothing half-written."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import shapely
from pyproj import CRS
from terrain_support import UTM32, write_dem, write_polygons

from unsgran.cli import main
from unsgran.errors import CaseError
from unsgran.io.export_raster import write_ascii_grid, write_geotiff
from unsgran.terrain.crs import resolve_raster_crs, utm_crs_for
from unsgran.terrain.dem import check_coverage, load_dem
from unsgran.terrain.polygons import read_features, read_outline
from unsgran.terrain.raster import Raster, read_raster
from unsgran.terrain.release import cover_fraction

WGS84 = CRS.from_epsg(4326).to_wkt()


def plane(x0=0.0, y0=100.0, nx=40, ny=20, cell=5.0, crs=UTM32, slope_deg=20.0) -> Raster:
    """A plane falling towards +x over a 200 m x 100 m grid."""
    xc = x0 + (np.arange(nx) + 0.5) * cell
    z = np.tile(100.0 - xc * math.tan(math.radians(slope_deg)), (ny, 1))
    return Raster(z, x0, y0, cell, cell, None, crs, "plane")


def geographic_dem(path: Path) -> Path:
    """A small DEM in longitude/latitude (Tennessee), 0.001 deg cells."""
    z = np.add.outer(np.linspace(500, 400, 30), np.linspace(0, 50, 40))
    return write_geotiff(path, Raster(z, -84.2, 36.7, 0.001, 0.001, None, WGS84, "geo"), nodata=None)


# -- rasters and CRS --------------------------------------------------------------------


def test_geotiff_and_ascii_grid_read_back_with_crs(tmp_path):
    dem = plane()
    tif = write_dem(tmp_path / "p.tif", dem)
    asc = write_ascii_grid(tmp_path / "p.asc", dem, fmt="%.10f")
    for path in (tif, asc):
        back = read_raster(path)
        assert CRS.from_user_input(back.crs_wkt) == CRS.from_epsg(32632), path
        assert (back.x0, back.y0, back.dx, back.dy) == pytest.approx((dem.x0, dem.y0, dem.dx, dem.dy))
        np.testing.assert_allclose(back.values, dem.values, atol=1e-9)
        # bilinear sampling reproduces a plane exactly
        x, y = np.array([3.0, 101.7, 196.9]), np.array([97.0, 50.0, 2.5])
        np.testing.assert_allclose(
            back.sample(x, y, "test"), 100.0 - x * math.tan(math.radians(20.0)), atol=1e-9
        )


def test_geographic_dem_needs_the_reproject_option(tmp_path):
    path = geographic_dem(tmp_path / "geo.tif")
    with pytest.raises(CaseError) as err:
        load_dem(path)
    message = str(err.value)
    assert "EPSG:4326" in message and "geographic" in message and "[terrain] reproject = true" in message
    dem = load_dem(path, reproject=True)
    assert CRS.from_user_input(dem.crs_wkt) == utm_crs_for(-84.18, 36.69) == CRS.from_epsg(32616)
    assert dem.dx == dem.dy and 80 < dem.dx < 100  # 0.001 deg ~ 89 m (lon) x 111 m (lat)
    chosen = load_dem(path, reproject="EPSG:32617")
    assert CRS.from_user_input(chosen.crs_wkt) == CRS.from_epsg(32617)
    with pytest.raises(CaseError, match="projected CRS in metres"):
        load_dem(path, reproject="EPSG:4269")


def test_dem_without_crs_is_refused_unless_declared(tmp_path):
    path = write_dem(tmp_path / "nocrs.tif", plane(crs=None))
    with pytest.raises(CaseError) as err:
        load_dem(path)
    assert "no coordinate reference system" in str(err.value) and "[terrain] crs" in str(err.value)
    dem = load_dem(path, crs="EPSG:32632")
    assert CRS.from_user_input(dem.crs_wkt) == CRS.from_epsg(32632)
    with pytest.raises(CaseError, match="declared"):
        load_dem(write_dem(tmp_path / "crs.tif", plane()), crs="EPSG:32633")
    with pytest.raises(CaseError, match="not a coordinate reference system"):
        resolve_raster_crs(plane(crs=None), "EPSG:nonsense", False, "[terrain] reproject")


def test_nodata_under_the_outline_names_where(tmp_path):
    dem = plane()
    values = dem.values.copy()
    values[8:10, 20:22] = np.nan  # x 100..110, y 50..60
    holey = Raster(values, dem.x0, dem.y0, dem.dx, dem.dy, None, dem.crs_wkt, "holey")
    check_coverage(holey, shapely.box(10, 10, 60, 90))  # the hole is outside: fine
    with pytest.raises(CaseError) as err:
        check_coverage(holey, shapely.box(10, 10, 190, 90))
    message = str(err.value)
    assert "no-data" in message and "x 102.5, y 57.5" in message and "4 no-data cells" in message
    with pytest.raises(CaseError, match="reaches beyond the DEM"):
        check_coverage(holey, shapely.box(10, 10, 250, 90))


# -- polygons -------------------------------------------------------------------------


@pytest.mark.parametrize("suffix", [".geojson", ".shp", ".gpkg"])
def test_polygons_in_any_format_and_orientation(tmp_path, suffix):
    square = shapely.Polygon([(10, 10), (10, 90), (190, 90), (190, 10)])  # clockwise
    assert not square.exterior.is_ccw
    path = write_polygons(tmp_path / f"o{suffix}", [square], fields={"t": np.array([2.5])})
    outline = read_outline(path, UTM32)
    assert outline.exterior.is_ccw and outline.area == pytest.approx(180 * 80)
    assert read_features(path, UTM32, "release").attributes["t"].tolist() == [2.5]


def test_polygons_are_reprojected_to_the_run_crs(tmp_path):
    utm = CRS.from_epsg(32616)
    lon_lat = shapely.box(-84.15, 36.65, -84.14, 36.66)
    path = write_polygons(tmp_path / "ll.geojson", [lon_lat], crs=WGS84)
    poly = read_outline(path, utm.to_wkt())
    x_min, y_min, x_max, y_max = poly.bounds
    assert 754_000 < x_min < x_max < 757_000 and 4_058_000 < y_min < y_max < 4_062_000
    assert poly.area == pytest.approx(893 * 1112, rel=0.02)  # 0.01 deg x 0.01 deg at 36.65 N


def test_self_intersecting_outline_is_refused_with_the_place(tmp_path):
    bowtie = shapely.Polygon([(10, 10), (190, 90), (190, 10), (10, 90)])
    path = write_polygons(tmp_path / "bowtie.gpkg", [bowtie])
    with pytest.raises(CaseError) as err:
        read_outline(path, UTM32)
    message = str(err.value)
    assert "self-intersection" in message and "(100.000, 50.000)" in message and "Fix Geometries" in message


def test_cover_fraction_gives_the_polygon_volume_exactly(tmp_path):
    from terrain_support import mesh_on, vertical_release

    dem = plane()
    mesh = mesh_on(dem, shapely.box(10, 10, 190, 90), 12.0)
    circle = shapely.Point(60, 50).buffer(17.0, quad_segs=32)
    h = vertical_release(mesh, circle, 3.0)
    assert float(h @ mesh.cell_area) == pytest.approx(3.0 * circle.area, rel=1e-12)  # h_v cos x A / cos
    frac = cover_fraction(mesh.nodes, mesh.triangles, circle)
    assert ((frac > 0) & (frac < 1)).any() and frac.max() == pytest.approx(1.0) and frac.min() == 0.0


# -- the mesh command's bad inputs: an error, exit 1 and no file --------------------------


def mesh_cli(tmp_path, dem: Path, outline_geometry, release_geometry=None, extra=()) -> tuple[int, Path]:
    out = tmp_path / "m.msh"
    args = [
        "mesh",
        "--dem",
        str(dem),
        "--outline",
        str(write_polygons(tmp_path / "o.gpkg", [outline_geometry])),
    ]
    if release_geometry is not None:
        args += ["--release", str(write_polygons(tmp_path / "r.gpkg", [release_geometry]))]
    return main([*args, "--size", "10", *extra, "-o", str(out)]), out


@pytest.mark.parametrize(
    ("case", "words"),
    [
        ("geographic", ["geographic", "EPSG:4326", "--reproject"]),
        ("no crs", ["no coordinate reference system", "--crs"]),
        ("nodata", ["no-data cells of the DEM lie under the outline", "x 102.5, y 57.5"]),
        ("release outside", ["release polygon", "lies outside the outline"]),
        ("release partly outside", ["of the release polygon", "lies outside the outline"]),
        ("bowtie", ["not a valid polygon", "self-intersection"]),
    ],
)
def test_mesh_command_refuses_bad_inputs_and_writes_nothing(tmp_path, capsys, case, words):
    dem = plane()
    outline, release = shapely.box(10, 10, 190, 90), None
    if case == "geographic":
        path = geographic_dem(tmp_path / "dem.tif")
        outline = shapely.box(-84.19, 36.68, -84.17, 36.69)
    elif case == "no crs":
        path = write_dem(tmp_path / "dem.tif", plane(crs=None))
    elif case == "nodata":
        values = dem.values.copy()
        values[8:10, 20:22] = np.nan
        path = write_dem(tmp_path / "dem.tif", Raster(values, 0, 100, 5, 5, None, UTM32, "holey"))
    else:
        path = write_dem(tmp_path / "dem.tif", dem)
    if case == "release outside":
        release = shapely.box(150, 95, 170, 99)
    elif case == "release partly outside":
        release = shapely.box(150, 80, 170, 99)
    elif case == "bowtie":
        outline = shapely.Polygon([(10, 10), (190, 90), (190, 10), (10, 90)])
    code, out = mesh_cli(tmp_path, path, outline, release)
    err = capsys.readouterr().err
    assert code == 1
    for word in words:
        assert word in err, (word, err)
    assert not out.exists() and not Path(f"{out}.prj").exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temporary left over
