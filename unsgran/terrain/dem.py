"""A run's terrain: the DEM in a projected CRS, its coverage of the domain, and the CRS sidecar.

A mesh built from a DEM (``unsgran mesh --dem``) carries its CRS in a sidecar file next
to it, ``MESH.msh.prj`` (the WKT, as a shapefile's .prj), because gmsh files have no
place for one. The run's CRS is, in this order: the DEM's (after any reprojection), the
mesh's sidecar, ``[terrain] crs``, or none.
"""

from __future__ import annotations

import functools
import logging
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from unsgran.errors import CaseError
from unsgran.terrain.crs import describe, is_local, parse_crs, resolve_raster_crs, same_crs
from unsgran.terrain.raster import Raster, read_raster

if TYPE_CHECKING:
    from shapely.geometry.base import BaseGeometry

CASE_OPTION = "[terrain] reproject"


def load_dem(
    path: str | Path,
    crs: str | None = None,
    reproject: bool | str = False,
    option: str = CASE_OPTION,
    crs_from: str | Path | None = None,
) -> Raster:
    """Read a DEM and give it a projected CRS in metres (see :func:`resolve_raster_crs`).

    ``crs_from`` is a vector file (the release polygons) whose CRS the DEM takes when its
    file has none and ``crs`` declares none; that is said in a warning on the ``unsgran``
    logger. Results are cached by file (path and modification time) and options, so a run
    that samples the DEM for the mesh and again for its outputs reads and warps it once.
    """
    path = Path(path).resolve()
    mtime = path.stat().st_mtime_ns if path.exists() else 0
    source = str(Path(crs_from).resolve()) if crs_from is not None else None
    return _load_dem(str(path), mtime, crs, reproject, option, source)


@functools.lru_cache(maxsize=4)
def _load_dem(
    path: str, mtime: int, crs: str | None, reproject: bool | str, option: str, crs_from: str | None
) -> Raster:
    del mtime  # part of the cache key only
    raster = read_raster(path)
    if raster.crs_wkt is None and crs is None and crs_from is not None:
        crs = _borrowed_crs(raster, crs_from)
    raster = resolve_raster_crs(raster, crs, reproject, option)
    raster.values.setflags(write=False)  # shared by the cache: nobody may change it
    return raster


def _borrowed_crs(raster: Raster, vector: str) -> str | None:
    """The CRS of ``vector`` for a DEM without one (None if the file has none, or only
    GeoJSON's default WGS 84 while the DEM's coordinates cannot be degrees)."""
    import pyogrio
    from pyproj import CRS

    if not Path(vector).is_file():
        return None
    try:
        wkt = pyogrio.read_info(vector).get("crs")
    except Exception:  # an unreadable file is reported where it is read
        return None
    if not wkt:
        return None
    x_min, y_min, x_max, y_max = raster.bounds
    degrees = -360 <= x_min and x_max <= 360 and -90 <= y_min and y_max <= 90
    if CRS.from_user_input(wkt).is_geographic and not degrees:
        return None
    logging.getLogger("unsgran").warning(
        "unsgran: %s has no coordinate reference system; taking %s from the release polygons %s "
        "(declare [terrain] crs / --crs to choose another)",
        raster.source,
        describe(wkt),
        vector,
    )
    return CRS.from_user_input(wkt).to_wkt()


def check_coverage(dem: Raster, domain: BaseGeometry, what: str = "outline") -> None:
    """Raise if ``domain`` is not inside the DEM or any no-data cell lies under it.

    Every cell the bilinear stencil of a point in the domain can touch is checked (the
    cells the domain touches, grown by one), and the message names how many there are
    and where the first one is, in map coordinates.
    """
    from rasterio.features import geometry_mask
    from scipy.ndimage import binary_dilation

    x_min, y_min, x_max, y_max = dem.bounds
    bx0, by0, bx1, by1 = domain.bounds
    if bx0 < x_min or by0 < y_min or bx1 > x_max or by1 > y_max:
        raise CaseError(
            f"{dem.source}: the {what} (x {bx0:.1f}..{bx1:.1f}, y {by0:.1f}..{by1:.1f}) reaches beyond the "
            f"DEM (x {x_min:.1f}..{x_max:.1f}, y {y_min:.1f}..{y_max:.1f}); are both in the same CRS "
            f"({describe(dem.crs_wkt) if dem.crs_wkt else 'the DEM has none'})? Shrink the {what} or use a "
            "larger DEM"
        )
    under = geometry_mask(
        [domain], out_shape=dem.shape, transform=dem.transform(), all_touched=True, invert=True
    )
    under = binary_dilation(under, iterations=1)
    bad = under & ~dem.valid()
    if bad.any():
        rows, cols = np.nonzero(bad)
        xc, yc = dem.cell_centres()
        raise CaseError(
            f"{dem.source}: {bad.sum()} no-data cells of the DEM lie under the {what}, the first at "
            f"(x {xc[cols[0]]:.1f}, y {yc[rows[0]]:.1f}) (row {rows[0]}, column {cols[0]}); all in "
            f"x {xc[cols.min()]:.1f}..{xc[cols.max()]:.1f}, y {yc[rows.max()]:.1f}..{yc[rows.min()]:.1f}. "
            f"Fill the gaps (gdal_fillnodata, QGIS Fill NoData) or draw the {what} around them"
        )


def case_dem(case) -> Raster | None:
    """The DEM of a case (``[terrain] dem``) in its run CRS, or None."""
    terrain = case["terrain"]
    if "dem" not in terrain:
        return None
    polygon = case["release"].get("polygon")
    return load_dem(
        case.path(terrain["dem"]),
        terrain.get("crs"),
        terrain.get("reproject", False),
        crs_from=case.path(polygon) if polygon else None,
    )


def case_crs_wkt(case, mesh_file: str | Path | None = None) -> str | None:
    """The CRS of a run as WKT: the DEM's, else the mesh's sidecar, else ``[terrain] crs``."""
    dem = case_dem(case)
    if dem is not None:
        return dem.crs_wkt
    declared = case["terrain"].get("crs")
    sidecar = read_crs_sidecar(mesh_file) if mesh_file is not None else None
    if is_local(declared):
        if sidecar is not None:
            raise CaseError(
                f"{case.source}: [terrain] crs = 'local' but the mesh's {crs_sidecar(mesh_file)} says "
                f"{describe(sidecar)}; remove one"
            )
        return None
    if sidecar is not None and declared is not None and not same_crs(sidecar, declared):
        raise CaseError(
            f"{case.source}: [terrain] crs = {declared!r} but the mesh's {crs_sidecar(mesh_file)} says "
            f"{describe(sidecar)}; remove one"
        )
    if sidecar is not None:
        return sidecar
    return parse_crs(declared, f"{case.source}: [terrain] crs").to_wkt() if declared else None


def crs_sidecar(mesh_file: str | Path) -> Path:
    """``MESH.msh`` -> ``MESH.msh.prj``."""
    path = Path(mesh_file)
    return path.with_name(path.name + ".prj")


def read_crs_sidecar(mesh_file: str | Path) -> str | None:
    path = crs_sidecar(mesh_file)
    if not path.is_file():
        return None
    text = path.read_text().strip()
    return parse_crs(text, str(path)).to_wkt() if text else None


def grid_attribute(raster: Raster) -> str:
    """The grid of a raster as one string: 'x0 y0 dx dy ncols nrows' (upper-left corner) [m]."""
    ny, nx = raster.shape
    return f"{raster.x0!r} {raster.y0!r} {raster.dx!r} {raster.dy!r} {nx} {ny}"


def parse_grid_attribute(text: str) -> tuple[float, float, float, float, int, int]:
    x0, y0, dx, dy, nx, ny = text.split()
    return float(x0), float(y0), float(dx), float(dy), int(nx), int(ny)


def terrain_attrs(case) -> dict[str, str]:
    """Global attributes of result.nc that let exports use the DEM's grid: ``dem_file``
    (as given in the case, relative to ``case_file``) and ``dem_grid`` (the grid of the DEM in
    the run's CRS, after any reprojection, as 'x0 y0 dx dy ncols nrows')."""
    dem = case_dem(case)
    if dem is None:
        return {}
    return {"dem_file": str(case.path(case["terrain"]["dem"])), "dem_grid": grid_attribute(dem)}
