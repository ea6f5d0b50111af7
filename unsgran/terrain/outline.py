"""A domain outline from a DEM's valid-data area (``outline = "valid-data"``).

Many DEMs come as a rectangle with a no-data collar around the surveyed area. The outline
is then the largest connected patch of valid cells, traced along cell edges, shrunk so
that every point of the domain samples valid cells only (bilinear sampling reaches one
cell beyond the cell a point lies in) plus an optional ``margin`` [m], and simplified so
that its segments are about a mesh size long rather than one DEM cell (a staircase).
No-data cells inside the patch stay holes of the outline: they become ``obstacle``
boundaries (walls) of the mesh; more than :data:`MAX_HOLES` of them (scattered voids)
are an error that asks to fill them.
"""

from __future__ import annotations

import numpy as np
import shapely
from shapely.geometry import MultiPolygon, Polygon
from shapely.geometry.polygon import orient

from unsgran.errors import CaseError
from unsgran.terrain.raster import Raster

VALID_DATA = "valid-data"
#: More no-data holes than this inside the valid-data area are an error (fill them).
MAX_HOLES = 20


def simplify_tolerance(dem: Raster, size: float) -> float:
    """Largest distance [m] the simplified outline may move from the traced one: a quarter
    of the mesh size, at least one DEM cell."""
    return max(max(dem.dx, dem.dy), 0.25 * size)


def valid_data_outline(dem: Raster, size: float, margin: float = 0.0) -> tuple[Polygon, str]:
    """The DEM's valid-data area as one polygon, and a one-line description of it.

    Parameters
    ----------
    dem : the DEM in the run's CRS (metres).
    size : the mesh's target edge length [m]; sets the simplification tolerance.
    margin : how far [m] inside the valid-data edge the outline runs, beyond the 1.5 cells
        plus the simplification tolerance that bilinear sampling needs.

    Raises
    ------
    CaseError : the DEM has no valid cell, or nothing is left after the shrinking.
    """
    from rasterio.features import shapes

    if not margin >= 0.0:
        raise CaseError(f"{dem.source}: the outline margin must be >= 0 m, got {margin}")
    valid = dem.valid()
    if not valid.any():
        raise CaseError(f"{dem.source}: the DEM has no valid cell to mesh")
    parts = [
        shapely.geometry.shape(geometry)
        for geometry, value in shapes(valid.astype(np.uint8), mask=valid, transform=dem.transform())
        if value == 1
    ]
    largest = max(parts, key=lambda p: p.area)
    cell = max(dem.dx, dem.dy)
    tolerance = simplify_tolerance(dem, size)
    inset = 1.5 * cell + tolerance + margin
    shrunk = largest.buffer(-inset)  # round joins: every point at least ``inset`` inside
    if isinstance(shrunk, MultiPolygon):
        shrunk = max(shrunk.geoms, key=lambda p: p.area)
    if shrunk.is_empty or shrunk.area <= 0.0:
        raise CaseError(
            f"{dem.source}: the valid-data area ({largest.area:.4g} m^2) is gone once shrunk by "
            f"{inset:.4g} m (1.5 cells + {tolerance:.4g} m tolerance + {margin:g} m margin); use a "
            "smaller margin or size, or draw the outline yourself (--outline POLYGON)"
        )
    outline = shrunk.simplify(tolerance, preserve_topology=True)
    if not isinstance(outline, Polygon) or not outline.is_valid:
        outline = shrunk
    outline = orient(outline, 1.0)
    if len(outline.interiors) > MAX_HOLES:
        x, y = shapely.Polygon(outline.interiors[0]).centroid.coords[0]
        raise CaseError(
            f"{dem.source}: {len(outline.interiors)} no-data holes inside the valid-data area (the first "
            f"near x {x:.1f}, y {y:.1f}); each would become an obstacle of the mesh. Fill them "
            f"(gdal_fillnodata, QGIS Fill NoData) — at most {MAX_HOLES} are kept as obstacles"
        )
    valid_area = float(valid.sum()) * dem.dx * dem.dy
    others = len(parts) - 1
    note = (
        f"outline = valid-data: {outline.area / 1e6:.4g} km^2 of {valid_area / 1e6:.4g} km^2 valid "
        f"({valid.mean():.0%} of the DEM's cells), {len(outline.exterior.coords) - 1} vertices, "
        f"{inset:.3g} m inside the data edge"
        + (f", {len(outline.interiors)} no-data hole(s) kept as obstacles" if outline.interiors else "")
        + (f"; {others} smaller valid patch(es) left out" if others else "")
    )
    return outline, note
