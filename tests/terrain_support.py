"""Helpers of the real-terrain tests: write DEMs and polygons, run small flows on DEM meshes."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyogrio
import shapely
from pyproj import CRS

from unsgran.geometry.terrain import SizeSpec, dem_mesh
from unsgran.io.export_raster import write_geotiff
from unsgran.mesh import Mesh, build_mesh
from unsgran.physics.model import Model, SavageHutter, Switches
from unsgran.solver import Numerics, Simulation
from unsgran.terrain.raster import Raster
from unsgran.terrain.release import cover_fraction

UTM32 = CRS.from_epsg(32632).to_wkt()  # an arbitrary projected CRS in metres
G = 9.81


def write_polygons(path: Path, geometries, crs: str | None = UTM32, fields: dict | None = None) -> Path:
    """Write shapely geometries with a driver chosen from the suffix (.gpkg, .geojson, .shp)."""
    drivers = {".gpkg": "GPKG", ".geojson": "GeoJSON", ".json": "GeoJSON", ".shp": "ESRI Shapefile"}
    driver = drivers[path.suffix]
    fields = fields or {}
    kind = geometries[0].geom_type
    pyogrio.raw.write(
        path,
        geometry=np.array(shapely.to_wkb(geometries), dtype=object),
        field_data=[np.asarray(v) for v in fields.values()],
        fields=list(fields),
        crs=crs,
        driver=driver,
        geometry_type=kind,
    )
    return path


def write_dem(path: Path, raster: Raster) -> Path:
    """GeoTIFF in float64 (a plane is then sampled exactly)."""
    return write_geotiff(path, raster, nodata=None, dtype="float64")


def simulation(mesh: Mesh, phi_bed: float, curvature: bool = True, **numerics) -> Simulation:
    """Coulomb friction + hydrostatic earth pressure (k = 1): the common compiled kernels."""
    model = Model(
        SavageHutter(phi_bed_deg=phi_bed, phi_int_deg=max(phi_bed, 30.0)),
        gravity=G,
        switches=Switches(curvature=curvature),
    )
    return Simulation(mesh, model, Numerics(**numerics), boundaries={})


def vertical_release(mesh: Mesh, area, thickness: float) -> np.ndarray:
    """Bed-normal h of a polygon release with a vertical thickness [m]."""
    return thickness * cover_fraction(mesh.nodes, mesh.triangles, area) * mesh.cell_normal[:, 2]


def mesh_on(dem: Raster, outline, size: float, release=None, refine=None) -> Mesh:
    spec = SizeSpec(size=size, refine_release=refine)
    return build_mesh(dem_mesh(dem, outline, spec, release=release).raw)


def centre_of_mass(mesh: Mesh, h: np.ndarray) -> np.ndarray:
    w = h * mesh.cell_area
    return (w @ mesh.cell_centroid) / w.sum()
