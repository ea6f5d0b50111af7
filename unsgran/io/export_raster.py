"""Raster writers: GeoTIFF (rasterio) and ESRI ASCII grids, written atomically."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from unsgran.errors import CaseError
from unsgran.io.atomic import atomic_path, write_text_atomic
from unsgran.terrain.raster import Raster

NODATA = -9999.0  # GIS-friendly no-data value of the hazard rasters

#: Largest export grid [cells]: each raster is held as float64 a few times over while written.
MAX_GRID_CELLS = 200_000_000
#: Bytes of memory per grid cell while the five rasters are made (values, face index, copies).
BYTES_PER_GRID_CELL = 40


def check_grid_size(nx: float, ny: float, cell_size: float) -> None:
    """:class:`CaseError` before allocating an export grid of more than :data:`MAX_GRID_CELLS`
    (``nx``, ``ny``: its columns and rows, possibly not yet rounded, or infinite)."""
    cells = float(nx) * float(ny)
    if not cells <= MAX_GRID_CELLS:
        raise CaseError(
            f"--cell-size / [output] raster_cell_size = {cell_size:g} m gives a {ny:.3g} x {nx:.3g} grid "
            f"({cells:.3g} cells, ~{cells * BYTES_PER_GRID_CELL / 1e9:.3g} GB of memory), more than "
            f"{MAX_GRID_CELLS:.3g} cells; use a larger cell size"
        )


def write_geotiff(
    path: str | Path,
    raster: Raster,
    nodata: float | None = NODATA,
    tags: dict[str, str] | None = None,
    dtype: str = "float32",
) -> Path:
    """Write ``raster`` (NaN = no data) as a deflate-compressed, tiled GeoTIFF; return the path.

    ``tags`` go into the file's GDAL metadata (e.g. units, long_name), shown by QGIS and
    ``gdalinfo``.
    """
    import rasterio

    final = Path(path)
    values = np.asarray(raster.values, dtype=np.float64)
    if nodata is not None:
        values = np.where(np.isfinite(values), values, nodata)
    ny, nx = values.shape
    profile = dict(
        driver="GTiff",
        width=nx,
        height=ny,
        count=1,
        dtype=dtype,
        crs=raster.crs_wkt,
        transform=raster.transform(),
        nodata=nodata,
        compress="deflate",
    )
    if nx >= 256 and ny >= 256:
        profile.update(tiled=True, blockxsize=256, blockysize=256)
    with atomic_path(final) as temporary:
        with rasterio.open(temporary, "w", **profile) as dst:
            dst.write(values.astype(dtype), 1)
            if tags:
                dst.update_tags(**tags)
                if "units" in tags:
                    dst.set_band_unit(1, tags["units"])
                if "long_name" in tags:
                    dst.set_band_description(1, tags["long_name"])
    return final


def write_ascii_grid(path: str | Path, raster: Raster, nodata: float = NODATA, fmt: str = "%.3f") -> Path:
    """Write ``raster`` as an ESRI ASCII grid (square cells) and its CRS as a .prj next to it."""
    if abs(raster.dx - raster.dy) > 1e-9 * raster.dx:
        raise ValueError("ESRI ASCII grids need square cells")
    ny, nx = raster.shape
    values = np.where(np.isfinite(raster.values), raster.values, nodata)
    header = (
        f"ncols {nx}\nnrows {ny}\nxllcorner {raster.x0!r}\nyllcorner {raster.y0 - ny * raster.dy!r}\n"
        f"cellsize {raster.dx!r}\nNODATA_value {nodata!r}\n"
    )
    body = "\n".join(" ".join(fmt % v for v in row) for row in values)
    final = write_text_atomic(path, header + body + "\n")
    if raster.crs_wkt is not None:
        from pyproj import CRS

        write_text_atomic(final.with_suffix(".prj"), CRS.from_user_input(raster.crs_wkt).to_wkt("WKT1_ESRI"))
    return final
