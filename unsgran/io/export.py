"""Hazard outputs of a run: GeoTIFF rasters on the DEM grid and the runout polygon.

From a ``result.nc`` (or its dataset), on a grid over the mesh in the run's CRS whose cell
is the mesh's resolution (:func:`mesh_cell_size`; aligned to the DEM's cell corners when
the run had a DEM), or on the run's DEM grid itself (``grid="dem"``: cropped to the mesh,
same cells), or on the grid of another DEM given:

=======================  =====  ===========================================================
file                     units  value in each raster cell (the triangle under its centre)
=======================  =====  ===========================================================
peak_thickness.tif       m      ``h_max``: peak flow thickness over the run (every step)
peak_speed.tif           m/s    peak speed over the output times, where h >= threshold
peak_pressure.tif        kPa    ρ · peak_speed², the peak dynamic pressure (ρ: the case's density)
deposit_thickness.tif    m      ``h`` at the last output time
arrival_time.tif         s      first output time at which h >= threshold (no data: never)
runout.gpkg              —      the area where h_max >= threshold (layer ``runout``)
=======================  =====  ===========================================================

Thicknesses are measured along the bed normal, like ``h``. Cells outside the mesh are no
data (-9999). Peak speed, pressure and arrival time have the resolution of the output
interval: the peak speed is taken where the flow is at least ``threshold`` thick, not from
``speed_max`` (every step), which also sees the thin, fast film at a spreading front.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import xarray as xr

from unsgran._extras import require_extra
from unsgran.case import RASTER_GRIDS, default_of
from unsgran.errors import CaseError
from unsgran.io.export_files import atomic_with_suffix
from unsgran.io.export_raster import NODATA, check_grid_size, write_geotiff
from unsgran.io.result_file import RESULT_VARIABLES as RESULT_VARIABLES  # re-exported: scripts import it here
from unsgran.io.result_file import read_result_file
from unsgran.terrain.raster import Raster

THRESHOLD_FRACTION = 0.01  # default threshold: this fraction of the largest initial thickness
RASTERS = ("peak_thickness", "peak_speed", "peak_pressure", "deposit_thickness", "arrival_time")


@dataclass(frozen=True)
class HazardField:
    name: str
    values: np.ndarray  # one per face; NaN = no value
    units: str
    long_name: str


def density_of(ds: xr.Dataset) -> float:
    """Bulk density [kg/m^3] from the resolved case stored in the result (else the case default)."""
    try:
        return float(tomllib.loads(ds.attrs["case"])["material"]["density"])
    except (KeyError, tomllib.TOMLDecodeError, TypeError, ValueError):
        return default_of("material", "density")


def gravity_of(ds: xr.Dataset) -> float:
    """|g| [m/s^2] from the resolved case stored in the result (else the case default)."""
    try:
        return float(tomllib.loads(ds.attrs["case"])["physics"]["gravity"])
    except (KeyError, tomllib.TOMLDecodeError, TypeError, ValueError):
        return default_of("physics", "gravity")


def default_threshold(ds: xr.Dataset) -> float:
    """1 % of the largest initial thickness [m] (the case's ``[output] threshold`` if set)."""
    try:
        given = tomllib.loads(ds.attrs["case"]).get("output", {}).get("threshold")
    except (KeyError, tomllib.TOMLDecodeError, TypeError):
        given = None
    if given is not None:
        return float(given)
    h0 = float(np.max(ds["h"].isel(time=0).values, initial=0.0))
    return THRESHOLD_FRACTION * h0 if h0 > 0 else 1e-3


def hazard_fields(ds: xr.Dataset, threshold: float) -> list[HazardField]:
    """The five per-face hazard fields of a result (see the module docstring)."""
    h = ds["h"].values
    times = ds["time"].values
    reached = h >= threshold
    # Not ``speed_max``: that is over every step but also over the thin film at the front,
    # whose (desingularised) speed can be far above anything the flow itself reaches.
    speed = speed_series(ds)
    speed_max = np.where(reached, speed, 0.0).max(axis=0) if speed is not None else ds["speed_max"].values
    first = np.argmax(reached, axis=0)
    arrival = np.where(reached.any(axis=0), times[first], np.nan)
    rho = density_of(ds)
    return [
        HazardField("peak_thickness", ds["h_max"].values, "m", "peak flow thickness (bed-normal)"),
        HazardField("peak_speed", speed_max, "m s-1", f"peak flow speed where h >= {threshold:g} m"),
        HazardField(
            "peak_pressure", 1e-3 * rho * speed_max**2, "kPa", f"peak dynamic pressure rho*v^2, rho={rho:g}"
        ),
        HazardField("deposit_thickness", h[-1], "m", f"flow thickness at t = {times[-1]:g} s (bed-normal)"),
        HazardField("arrival_time", arrival, "s", f"first output time with h >= {threshold:g} m"),
    ]


def speed_series(ds: xr.Dataset) -> np.ndarray | None:
    """Speed [m/s] on (time, face): ``speed``, else the norm of ``velocity_x/_y/_z``, else
    None (a result written with ``[output] variables`` leaving both out)."""
    if "speed" in ds:
        return ds["speed"].values
    if all(f"velocity_{c}" in ds for c in "xyz"):
        return np.sqrt(sum(ds[f"velocity_{c}"].values.astype(np.float64) ** 2 for c in "xyz"))
    return None


# -- the grid -------------------------------------------------------------------------


#: Mantissas of the round raster cell sizes (times a power of ten): at most 25 % below.
ROUND_CELLS = (8.0, 6.0, 5.0, 4.0, 3.0, 2.5, 2.0, 1.5, 1.2, 1.0)


def nice_floor(value: float) -> float:
    """The largest m x 10^k not above ``value`` (> 0), m one of :data:`ROUND_CELLS`."""
    exponent = math.floor(math.log10(value))
    for mantissa in ROUND_CELLS:
        candidate = mantissa * 10.0**exponent
        if candidate <= value * (1 + 1e-12):
            return candidate
    return ROUND_CELLS[0] * 10.0 ** (exponent - 1)


def mesh_cell_size(ds: xr.Dataset) -> float:
    """Raster cell [m] at the mesh's resolution: half the median plan edge length, rounded
    down by :func:`nice_floor` (a triangle then spans about two cells each way)."""
    x = ds["mesh2d_node_x"].values
    y = ds["mesh2d_node_y"].values
    faces = ds["mesh2d_face_nodes"].values
    edges = np.hypot(x[faces] - x[np.roll(faces, 1, axis=1)], y[faces] - y[np.roll(faces, 1, axis=1)])
    return nice_floor(0.5 * float(np.median(edges)))


def export_grid(
    ds: xr.Dataset,
    dem: str | Path | None = None,
    cell_size: float | None = None,
    grid: str = default_of("output", "raster_grid"),
) -> Raster:
    """An empty raster (NaN) with the CRS of ``ds`` covering its mesh.

    In this order: the grid of the DEM given here (reprojected to the result's CRS if it is
    geographic); with ``grid="dem"``, the DEM grid the run recorded (``dem_grid``
    attribute), cropped to the mesh's bounding box plus one cell, keeping its cells
    exactly; otherwise a grid of square cells of ``cell_size`` [m] (default
    :func:`mesh_cell_size`) whose corners lie on the run's DEM cell corners (or on
    multiples of the cell size without a DEM).
    """
    if grid not in RASTER_GRIDS:
        raise CaseError(f"raster grid {grid!r}: choose from {list(RASTER_GRIDS)}")
    crs = crs_of(ds)
    x = ds["mesh2d_node_x"].values
    y = ds["mesh2d_node_y"].values
    if dem is not None:
        from unsgran.terrain.dem import load_dem

        raster = load_dem(dem, None, crs if crs is not None else False, "export --dem")
        return _crop(raster.x0, raster.y0, raster.dx, raster.dy, raster.shape[1], raster.shape[0], x, y, crs)
    recorded = None
    if "dem_grid" in ds.attrs:
        from unsgran.terrain.dem import parse_grid_attribute

        recorded = parse_grid_attribute(ds.attrs["dem_grid"])
        if grid == "dem" and cell_size is None:
            x0, y0, dx, dy, nx, ny = recorded
            return _crop(x0, y0, dx, dy, nx, ny, x, y, crs)
    if cell_size is not None and not (math.isfinite(cell_size) and cell_size > 0):
        raise CaseError(
            f"--cell-size / [output] raster_cell_size = {cell_size!r}; expected a finite size > 0 [m]"
        )
    cell = mesh_cell_size(ds) if cell_size is None else float(cell_size)
    # before allocating it: a tiny cell would ask for terabytes
    check_grid_size(max(1.0, (x.max() - x.min()) / cell), max(1.0, (y.max() - y.min()) / cell), cell)
    ox, oy = (recorded[0], recorded[1]) if recorded is not None else (0.0, 0.0)
    left = ox + math.floor((x.min() - ox) / cell) * cell
    top = oy + math.ceil((y.max() - oy) / cell) * cell
    nx = max(1, math.ceil((x.max() - left) / cell - 1e-9))
    ny = max(1, math.ceil((top - y.min()) / cell - 1e-9))
    return Raster(np.full((ny, nx), np.nan), float(left), float(top), cell, cell, None, crs, "grid")


def _crop(x0, y0, dx, dy, nx, ny, x, y, crs) -> Raster:
    c0 = max(0, math.floor((x.min() - x0) / dx) - 1)
    c1 = min(nx, math.ceil((x.max() - x0) / dx) + 1)
    r0 = max(0, math.floor((y0 - y.max()) / dy) - 1)
    r1 = min(ny, math.ceil((y0 - y.min()) / dy) + 1)
    if c1 <= c0 or r1 <= r0:
        raise CaseError("the DEM grid does not overlap the mesh; is the DEM in the result's CRS?")
    return Raster(
        np.full((r1 - r0, c1 - c0), np.nan), x0 + c0 * dx, y0 - r0 * dy, dx, dy, None, crs, "DEM grid"
    )


def crs_of(ds: xr.Dataset) -> str | None:
    from unsgran.io.ugrid import CRS_VAR

    return ds[CRS_VAR].attrs.get("crs_wkt") if CRS_VAR in ds else None


def face_index(ds: xr.Dataset, grid: Raster) -> np.ndarray:
    """(rows, cols) index of the face under each grid cell centre, -1 outside the mesh."""
    return face_index_xy(
        ds["mesh2d_node_x"].values, ds["mesh2d_node_y"].values, ds["mesh2d_face_nodes"].values, grid
    )


def face_index_xy(x: np.ndarray, y: np.ndarray, faces: np.ndarray, grid: Raster) -> np.ndarray:
    """:func:`face_index` from node coordinates [m] and (n_face, 3) node indices (a centre
    on an edge shared by two faces: the lower-numbered one, :mod:`unsgran.mesh.locate`)."""
    from unsgran.mesh.locate import faces_on_grid

    n_row, n_col = grid.values.shape
    return faces_on_grid(
        np.ascontiguousarray(x, dtype=np.float64),
        np.ascontiguousarray(y, dtype=np.float64),
        np.ascontiguousarray(faces, dtype=np.int64),
        float(grid.x0),
        float(grid.y0),
        float(grid.dx),
        float(grid.dy),
        n_row,
        n_col,
    )


def on_grid(values: np.ndarray, index: np.ndarray) -> np.ndarray:
    """Face values painted onto the grid (NaN outside the mesh)."""
    out = np.full(index.shape, np.nan)
    inside = index >= 0
    out[inside] = values[index[inside]]
    return out


# -- writers --------------------------------------------------------------------------


def write_hazard_rasters(
    ds: xr.Dataset, out_dir: str | Path, grid: Raster, threshold: float, source: str = ""
) -> list[Path]:
    """Write the five hazard GeoTIFFs into ``out_dir``; return their paths."""
    folder = Path(out_dir)
    folder.mkdir(parents=True, exist_ok=True)
    index = face_index(ds, grid)
    paths = []
    for field in hazard_fields(ds, threshold):
        values = on_grid(field.values, index)
        raster = Raster(values, grid.x0, grid.y0, grid.dx, grid.dy, NODATA, grid.crs_wkt, field.name)
        tags = {"units": field.units, "long_name": field.long_name, "source": source or "unsgran"}
        paths.append(write_geotiff(folder / f"{field.name}.tif", raster, tags=tags))
    return paths


def runout_area(ds: xr.Dataset, threshold: float):
    """The plan-view union of the faces whose peak thickness reaches ``threshold`` (shapely)."""
    import shapely

    x = ds["mesh2d_node_x"].values
    y = ds["mesh2d_node_y"].values
    faces = ds["mesh2d_face_nodes"].values[ds["h_max"].values >= threshold]
    if not len(faces):
        return shapely.MultiPolygon()
    triangles = shapely.polygons(np.stack([x[faces], y[faces]], axis=-1))
    merged = shapely.coverage_union_all(triangles)
    return merged if merged.geom_type == "MultiPolygon" else shapely.MultiPolygon([merged])


def _peak_speed(ds: xr.Dataset, threshold: float) -> float:
    """Largest speed [m/s] at an output where h >= threshold (``speed_max`` without a series)."""
    speed = speed_series(ds)
    if speed is None:
        return float(ds["speed_max"].max())
    return float(np.where(ds["h"].values >= threshold, speed, 0.0).max())


def write_runout(ds: xr.Dataset, path: str | Path, threshold: float, source: str = "") -> Path:
    """Write the runout area (h_max >= threshold) as a GeoPackage, layer ``runout``."""
    import pyogrio
    import shapely

    area = runout_area(ds, threshold)
    final = Path(path)
    fields = ["threshold_m", "area_m2", "max_thickness_m", "max_speed_ms", "source"]
    data = [
        np.array([threshold]),
        np.array([area.area]),
        np.array([float(ds["h_max"].max())]),
        np.array([_peak_speed(ds, threshold)]),
        np.array([source or "unsgran"], dtype=object),
    ]
    with atomic_with_suffix(final) as temporary:
        pyogrio.raw.write(
            temporary,
            geometry=np.array([shapely.to_wkb(area)], dtype=object),
            field_data=data,
            fields=fields,
            crs=crs_of(ds),
            driver="GPKG",
            layer="runout",
            geometry_type="MultiPolygon",
        )
    return final


#: The name scripts import from here: :func:`unsgran.io.result_file.read_result_file`.
read_result_checked = read_result_file


def export_result(
    result: str | Path | xr.Dataset,
    out_dir: str | Path,
    rasters: bool = True,
    vtu: bool = True,
    dem: str | Path | None = None,
    cell_size: float | None = None,
    threshold: float | None = None,
    grid: str = default_of("output", "raster_grid"),
) -> list[Path]:
    """``unsgran export``: hazard rasters + runout polygon and/or the ParaView series
    (``dem``, ``cell_size``, ``grid``: see :func:`export_grid`).

    ``cell_size`` [m] and ``threshold`` [m] must be finite and > 0; the grid's memory is
    estimated before it is allocated (:func:`check_grid_size`).
    """
    if rasters:
        require_extra("terrain", "export_result(rasters=True)")
    if isinstance(result, xr.Dataset):
        ds, source = result, ""
    else:
        ds, source = read_result_file(result), str(result)
    if threshold is not None and not (math.isfinite(threshold) and threshold > 0):
        raise CaseError(
            f"--threshold / [output] threshold = {threshold!r}; expected a finite thickness > 0 [m]"
        )
    folder = Path(out_dir)
    if folder.exists() and not folder.is_dir():
        raise CaseError(f"--out {folder} is a file, not a folder; give a folder (it is created if missing)")
    folder.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    if rasters:
        thr = default_threshold(ds) if threshold is None else threshold
        raster_grid = export_grid(ds, dem, cell_size, grid)
        if raster_grid.crs_wkt is None:
            import logging

            logging.getLogger("unsgran").warning(
                "unsgran: %s has no CRS (local coordinates, e.g. [terrain] crs = 'local'): the rasters and "
                "runout.gpkg carry no geographic CRS",
                source or "the result",
            )
        written += write_hazard_rasters(ds, folder / "rasters", raster_grid, thr, source)
        written.append(write_runout(ds, folder / "rasters" / "runout.gpkg", thr, source))
    if vtu:
        from unsgran.io.export_vtu import write_vtu_series

        written.append(write_vtu_series(ds, folder / "paraview"))
    return written
