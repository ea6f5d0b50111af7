"""Regular rasters (GeoTIFF through rasterio, ESRI ASCII grids natively) and bilinear sampling."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from unsgran.errors import CaseError


@dataclass(frozen=True)
class Raster:
    """A north-up raster: ``values[row, col]`` with row 0 at the top (north).

    x0, y0 : coordinates of the upper-left corner of the upper-left cell [m];
    dx, dy : cell sizes [m] (both positive); nodata : the no-data value or None;
    crs_wkt : the coordinate reference system as WKT, or None if the file has none.
    """

    values: np.ndarray
    x0: float
    y0: float
    dx: float
    dy: float
    nodata: float | None
    crs_wkt: str | None
    source: str

    @property
    def shape(self) -> tuple[int, int]:
        """(rows, columns)."""
        return self.values.shape  # type: ignore[return-value]

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """(x_min, y_min, x_max, y_max) of the raster's outer cell edges [m]."""
        ny, nx = self.values.shape
        return self.x0, self.y0 - ny * self.dy, self.x0 + nx * self.dx, self.y0

    def transform(self):
        """The rasterio ``Affine`` of the grid (pixel corner -> map coordinates)."""
        from affine import Affine

        return Affine(self.dx, 0.0, self.x0, 0.0, -self.dy, self.y0)

    def valid(self) -> np.ndarray:
        """Boolean mask of the cells that hold data (finite and not the no-data value)."""
        ok = np.isfinite(self.values)
        if self.nodata is not None and np.isfinite(self.nodata):
            ok &= ~np.isclose(self.values, self.nodata)
        return ok

    def cell_centres(self) -> tuple[np.ndarray, np.ndarray]:
        ny, nx = self.values.shape
        return self.x0 + (np.arange(nx) + 0.5) * self.dx, self.y0 - (np.arange(ny) + 0.5) * self.dy

    def sample(self, x: np.ndarray, y: np.ndarray, what: str) -> np.ndarray:
        """Bilinear interpolation between cell centres at points (x, y) [m].

        Raises :class:`CaseError` naming the first offending point when a point lies outside
        the raster or next to a no-data cell.
        """
        ny, nx = self.values.shape
        fx = (np.asarray(x) - self.x0) / self.dx - 0.5
        fy = (self.y0 - np.asarray(y)) / self.dy - 0.5
        outside = (fx < -0.5) | (fx > nx - 0.5) | (fy < -0.5) | (fy > ny - 0.5)
        if outside.any():
            i = int(np.flatnonzero(outside)[0])
            raise CaseError(
                f"{self.source}: {what} point ({float(np.ravel(x)[i]):.3f}, {float(np.ravel(y)[i]):.3f}) "
                f"lies outside the raster (x {self.x0}..{self.x0 + nx * self.dx}, "
                f"y {self.y0 - ny * self.dy}..{self.y0}); {outside.sum()} points outside — "
                "use a raster that covers the whole mesh, in the mesh's coordinates"
            )
        c0 = np.clip(np.floor(fx).astype(int), 0, max(nx - 2, 0))
        r0 = np.clip(np.floor(fy).astype(int), 0, max(ny - 2, 0))
        c1 = np.minimum(c0 + 1, nx - 1)
        r1 = np.minimum(r0 + 1, ny - 1)
        tx = np.clip(fx - c0, 0.0, 1.0)
        ty = np.clip(fy - r0, 0.0, 1.0)
        v = self.values
        corners = (v[r0, c0], v[r0, c1], v[r1, c0], v[r1, c1])
        bad = np.zeros(np.shape(tx), dtype=bool)
        for corner in corners:
            bad |= ~np.isfinite(corner)
            if self.nodata is not None and np.isfinite(self.nodata):
                bad |= np.isclose(corner, self.nodata)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise CaseError(
                f"{self.source}: no-data cells under the {what} at {bad.sum()} points, first "
                f"near ({float(np.ravel(x)[i]):.3f}, {float(np.ravel(y)[i]):.3f}); fill the gaps "
                "(e.g. gdal_fillnodata) or shrink the domain"
            )
        top = corners[0] * (1 - tx) + corners[1] * tx
        bottom = corners[2] * (1 - tx) + corners[3] * tx
        return top * (1 - ty) + bottom * ty


def read_raster(path: str | Path) -> Raster:
    """Read a GeoTIFF (needs rasterio) or an ESRI ASCII grid (.asc)."""
    path = Path(path)
    if not path.exists():
        raise CaseError(f"raster {path} does not exist")
    if path.suffix.lower() in (".asc", ".txt", ".grd"):
        return _read_ascii_grid(path)
    try:
        import rasterio
    except ImportError:
        raise CaseError(f"{path}: reading GeoTIFF needs rasterio (pip install rasterio)") from None
    try:
        src = rasterio.open(path)
    except rasterio.errors.RasterioIOError as err:
        raise CaseError(
            f"{path}: not a raster GDAL can read ({err}); use a GeoTIFF or an ESRI ASCII grid"
        ) from None
    with src:
        t = src.transform
        if t.b != 0 or t.d != 0 or t.e >= 0:
            raise CaseError(f"{path}: only north-up rasters without rotation are supported")
        values = src.read(1).astype(float)
        return Raster(
            values=values,
            x0=t.c,
            y0=t.f,
            dx=t.a,
            dy=-t.e,
            nodata=src.nodata,
            crs_wkt=src.crs.to_wkt() if src.crs else None,
            source=str(path),
        )


#: Largest ESRI ASCII grid read [cells] (8 bytes each in memory, plus the text).
MAX_ASCII_CELLS = 400_000_000


def _header_number(path: Path, key: str, text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise CaseError(
            f"{path}: ESRI ASCII header {key} = {text!r} is not a number; fix the header"
        ) from None


def _read_ascii_grid(path: Path) -> Raster:
    """An ESRI ASCII grid; every header entry checked before any value is read."""
    header = {}
    try:
        with path.open(encoding="ascii") as fh:
            for _ in range(6):
                pos = fh.tell()
                parts = fh.readline().split()
                if len(parts) != 2 or parts[0][0].isdigit() or parts[0][0] in "-+.":
                    fh.seek(pos)
                    break
                header[parts[0].lower()] = _header_number(path, parts[0], parts[1])
            ny, nx, d, x0, yll = _ascii_geometry(path, header)
            try:
                values = np.loadtxt(fh, ndmin=2)
            except ValueError as err:
                raise CaseError(f"{path}: cannot read the grid values: {err}") from None
    except UnicodeDecodeError as err:
        raise CaseError(
            f"{path}: not an ESRI ASCII grid (byte {err.start} is not ASCII text); give a text .asc grid "
            "or a GeoTIFF"
        ) from None
    if values.shape != (ny, nx):
        raise CaseError(f"{path}: header says {ny} x {nx} values, file has {values.shape}")
    prj = path.with_suffix(".prj")
    crs = prj.read_text(errors="replace") if prj.exists() else None
    return Raster(values, x0, yll + ny * d, d, d, header.get("nodata_value"), crs, str(path))


def _ascii_geometry(path: Path, header: dict) -> tuple[int, int, float, float, float]:
    """(nrows, ncols, cellsize [m], x of the left edge [m], y of the bottom edge [m])."""
    missing = [k for k in ("ncols", "nrows", "cellsize") if k not in header]
    missing += [
        f"{a}/{b}"
        for a, b in (("xllcorner", "xllcenter"), ("yllcorner", "yllcenter"))
        if not {a, b} & set(header)
    ]
    if missing:
        raise CaseError(
            f"{path}: ESRI ASCII header needs ncols, nrows, xllcorner/yllcorner, cellsize; missing "
            f"{', '.join(missing)}"
        )
    for key in ("ncols", "nrows"):
        v = header[key]
        if not (np.isfinite(v) and v >= 1 and v == int(v)):
            raise CaseError(f"{path}: ESRI ASCII header {key} = {v:g}; expected a whole number >= 1")
    cells = header["nrows"] * header["ncols"]  # floats: no huge integers to format
    if cells > MAX_ASCII_CELLS:
        raise CaseError(
            f"{path}: ESRI ASCII header says {header['nrows']:g} x {header['ncols']:g} = {cells:.3g} cells, "
            f"more than {MAX_ASCII_CELLS:.3g} (~{8 * cells / 1e9:.3g} GB); fix the header, or use a GeoTIFF"
        )
    ny, nx = int(header["nrows"]), int(header["ncols"])
    d = header["cellsize"]
    if not (np.isfinite(d) and d > 0):
        raise CaseError(f"{path}: ESRI ASCII header cellsize = {d:g}; expected a finite cell size > 0 [m]")
    for key in ("xllcorner", "xllcenter", "yllcorner", "yllcenter", "nodata_value"):
        if key in header and not np.isfinite(header[key]) and key != "nodata_value":
            raise CaseError(
                f"{path}: ESRI ASCII header {key} = {header[key]:g}; expected a finite coordinate [m]"
            )
    x0 = header.get("xllcorner", header.get("xllcenter", 0) - d / 2)
    yll = header.get("yllcorner", header.get("yllcenter", 0) - d / 2)
    if not np.isfinite([x0, yll, x0 + nx * d, yll + ny * d]).all():
        raise CaseError(
            f"{path}: ESRI ASCII header puts the grid beyond the largest number (corner {x0:g}, {yll:g}, "
            f"{ny} x {nx} cells of {d:g}); fix the header"
        )
    return ny, nx, d, x0, yll
