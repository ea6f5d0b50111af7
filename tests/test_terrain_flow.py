"""Flows on DEM-derived meshes: the DEM pipeline reproduces a plane built directly, the runout
does not depend on how the slope is turned in the DEM plane, and a mass on a slope into a
flat stops where the energy line says.

Set-up (lab scale; the numerics are scale-free): Coulomb friction, k = 1, releases from
polygons with a vertical thickness, gmsh meshes of 0.08 m (plan) from ``dem_mesh``.
Measured (size 0.08 m): plane L1 difference 0.48 % (independent gmsh meshes), < 1e-12
(same triangles); runout at 0 / 30 / 45 degrees 3.141 / 3.151 / 3.151 m (within 1.25
cells), centres of mass within 0.014 m; energy line: -0.20 m (2.5 cells) without the
centripetal term, -0.24 to -0.33 m with it (short of the line, as the centripetal stress
predicts). The offset does not shrink with the cell size (-0.26 m at
0.12 m and at 0.05 m): it is the finite thickness and spreading of the mass.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from pyproj import CRS
from terrain_support import UTM32, simulation, vertical_release, write_dem, write_polygons

import unsgran.exact as ex
from unsgran.geometry import rectangle
from unsgran.geometry.terrain import SizeSpec, dem_mesh, terrain_mesh_from_files, write_terrain_mesh
from unsgran.io.export import face_index_xy, on_grid
from unsgran.io.meshfile import read_mesh
from unsgran.mesh import RawMesh, build_mesh
from unsgran.terrain.raster import Raster
from unsgran.terrain.synthetic import SlopeToPlain, along, slope_dem, to_map

SIZE = 0.08  # plan-view edge length [m]


# -- an inclined plane: DEM raster vs a surface mesh built directly ---------------------

THETA, PHI_PLANE, LX, LY = 30.0, 22.0, 6.0, 1.5
PLANE_RELEASE = shapely.Point(1.2, 0.75).buffer(0.3, quad_segs=32)


def slide(mesh, t_end=1.0):
    sim = simulation(mesh, PHI_PLANE)
    sim.set_state(vertical_release(mesh, PLANE_RELEASE, 0.05))
    sim.run(np.array([0.0, 0.5 * t_end, t_end]))
    return sim.q[:, 0].copy()


@pytest.fixture(scope="module")
def plane_meshes(tmp_path_factory):
    """The plane through the whole file pipeline (GeoTIFF + GeoPackage -> .msh -> read)."""
    tmp = tmp_path_factory.mktemp("plane")
    xc = -0.2 + (np.arange(170) + 0.5) * 0.04
    dem = Raster(
        np.tile(-xc * math.tan(math.radians(THETA)), (50, 1)), -0.2, 1.8, 0.04, 0.04, None, UTM32, "plane"
    )
    write_dem(tmp / "plane.tif", dem)
    write_polygons(tmp / "outline.gpkg", [shapely.box(0, 0, LX, LY)])
    terrain = terrain_mesh_from_files(tmp / "plane.tif", tmp / "outline.gpkg", SizeSpec(SIZE))
    path = write_terrain_mesh(terrain, tmp / "plane.msh")
    assert CRS.from_user_input((tmp / "plane.msh.prj").read_text()) == CRS.from_user_input(UTM32)
    return read_mesh(path), rectangle(LX, LY, SIZE, slope_deg=THETA)


def test_plane_from_a_dem_flows_like_the_plane_built_directly(plane_meshes):
    from_dem, direct = plane_meshes
    # Same triangles, z from the DEM or from the formula: the DEM's bilinear sampling is exact.
    exact_z = RawMesh(
        np.column_stack([from_dem.nodes[:, :2], -from_dem.nodes[:, 0] * math.tan(math.radians(THETA))]),
        from_dem.triangles,
        from_dem.boundary_edges,
        from_dem.boundary_tags,
        from_dem.boundary_names,
    )
    a, b = build_mesh(from_dem), build_mesh(exact_z)
    ha, hb = slide(a), slide(b)
    assert np.abs(ha - hb).sum() / hb.sum() < 1e-9
    # An independent gmsh mesh of the same plane (geometry.rectangle): compared on a grid.
    c = build_mesh(direct)
    hc = slide(c)
    grid = Raster(np.zeros((75, 300)), 0.0, LY, 0.02, 0.02, None, None, "grid")
    ga = on_grid(ha, face_index_xy(a.nodes[:, 0], a.nodes[:, 1], a.triangles, grid))
    gc = on_grid(hc, face_index_xy(c.nodes[:, 0], c.nodes[:, 1], c.triangles, grid))
    l1 = np.nansum(np.abs(ga - gc)) / np.nansum(gc)
    assert l1 < 0.01, l1  # measured 0.48 %
    assert float(hc @ c.cell_area) == pytest.approx(float(ha @ a.cell_area), rel=1e-12)


# -- a slope into a runout plain, turned in the DEM plane -------------------------------

PROFILE = SlopeToPlain(theta0_deg=35.0, bend_start=2.0, bend_end=3.0)
PHI = 25.0
H_RELEASE, XI_RELEASE, R_RELEASE = 0.06, 1.0, 0.3


def slope_run(azimuth_deg: float, curvature: bool = True) -> dict:
    """Release on the slope, run to rest; deposit measures along the downhill direction."""
    corners = np.array([[0.0, -0.8], [6.5, -0.8], [6.5, 0.8], [0.0, 0.8]])
    x, y = to_map(corners[:, 0], corners[:, 1], azimuth_deg)
    outline = shapely.Polygon(np.column_stack([x, y]))
    dem = slope_dem(PROFILE, outline.buffer(0.3).bounds, 0.04, azimuth_deg=azimuth_deg, crs_wkt=UTM32)
    cx, cy = to_map(np.array([XI_RELEASE]), np.array([0.0]), azimuth_deg)
    release = shapely.Point(cx[0], cy[0]).buffer(R_RELEASE, quad_segs=32)
    mesh = build_mesh(dem_mesh(dem, outline, SizeSpec(SIZE), release=release).raw)
    # h_dry = 1e-4 m (0.2 % of the release): the thinnest film would otherwise keep a speed
    # and the run would not come to rest.
    sim = simulation(mesh, PHI, curvature=curvature, h_dry=1e-4)
    h0 = vertical_release(mesh, release, H_RELEASE)
    sim.set_state(h0)
    sim.run(np.arange(0.0, 12.0 + 1e-9, 0.25), stop_at_rest=True)
    h = sim.q[:, 0].copy()
    xi, _ = along(mesh.cell_centroid[:, 0], mesh.cell_centroid[:, 1], azimuth_deg)
    wet = h >= 0.05 * h0.max()
    w0, w1 = h0 * mesh.cell_area, h * mesh.cell_area
    return {
        "at_rest": sim.at_rest(),
        "runout": float(xi[wet].max()),
        "volume": float(w1.sum()),
        "volume0": float(w0.sum()),
        "com0": float(w0 @ xi / w0.sum()),
        "com": float(w1 @ xi / w1.sum()),
    }


@pytest.fixture(scope="module")
def turned():
    return {angle: slope_run(angle) for angle in (0.0, 30.0, 45.0)}


def test_runout_does_not_depend_on_the_orientation(turned):
    base = turned[0.0]
    for angle, r in turned.items():
        assert r["at_rest"], angle
        assert abs(r["runout"] - base["runout"]) <= 2 * SIZE, (angle, r["runout"], base["runout"])
        assert r["volume"] == pytest.approx(base["volume"], rel=0.01)
        assert r["volume"] == pytest.approx(r["volume0"], rel=1e-12)  # closed domain: nothing lost
        assert abs(r["com"] - base["com"]) <= SIZE, (angle, r["com"], base["com"])
    # the release is the polygon's: h_v x plan area
    assert base["volume0"] == pytest.approx(
        H_RELEASE * shapely.Point(0, 0).buffer(R_RELEASE, quad_segs=32).area, rel=1e-12
    )


def energy_line_stop(com0: float) -> float:
    xs = np.linspace(0.0, 6.5, 6501)
    return ex.energy_line_stop(xs, PROFILE.elevation(xs), com0, PHI)


def test_mass_stops_on_the_energy_line():
    """Without the centripetal term the energy line tan(alpha) = tan(phi_bed) is the exact
    stop of a point mass; the spread mass's centre of mass stops within 3 cells of it."""
    r = slope_run(0.0, curvature=False)
    stop = energy_line_stop(r["com0"])
    assert r["at_rest"]
    assert abs(r["com"] - stop) <= 3 * SIZE, (r["com"], stop)  # measured -0.05 to -0.20 m


def test_centripetal_stress_stops_the_mass_short_of_the_energy_line(turned):
    """With curvature the bend raises the normal stress, so friction takes more energy: the
    mass stops short of the plain energy line, by a few cells (u^2 dTheta / g, about 3 cells)."""
    r = turned[0.0]
    stop = energy_line_stop(r["com0"])
    assert -5 * SIZE < r["com"] - stop < 0.0, (r["com"], stop)  # measured -0.24 to -0.33 m
