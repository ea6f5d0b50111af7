"""Polygons (domain outline, release areas, obstacles) from GeoJSON, shapefiles or GeoPackages.

Read with pyogrio (GDAL's vector drivers) into shapely geometries, checked for validity,
oriented (exterior counter-clockwise, holes clockwise: any input orientation is fine) and
brought into the run's CRS with pyproj. A file without a CRS is taken to be in the run's
CRS. GeoJSON without a ``crs`` member is WGS 84 longitude/latitude by its standard; if
its coordinates cannot be degrees, it is taken to be in the run's CRS, with a warning.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import shapely
from pyproj import CRS
from shapely.geometry import MultiPolygon, Polygon
from shapely.geometry.base import BaseGeometry
from shapely.geometry.polygon import orient

from unsgran.errors import CaseError
from unsgran.terrain.crs import describe, same_crs, transformer


@dataclass(frozen=True)
class Features:
    """The features of a vector file: geometries in the run's CRS and their attributes."""

    geometries: list[BaseGeometry]
    attributes: dict[str, np.ndarray]
    source: str

    def polygons(self) -> list[Polygon]:
        """Every polygon of every feature (multi-polygons split), oriented."""
        out: list[Polygon] = []
        for g in self.geometries:
            out += [orient(p, 1.0) for p in getattr(g, "geoms", [g]) if isinstance(p, Polygon)]
        return out

    def union(self) -> Polygon | MultiPolygon:
        """All features as one (multi)polygon."""
        merged = shapely.union_all(self.polygons())
        return orient(merged, 1.0) if isinstance(merged, Polygon) else merged


def read_features(
    path: str | Path, crs: str | None, what: str, *, lines: bool = False, layer: str | int | None = None
) -> Features:
    """Read polygons (and with ``lines`` also line strings) from a vector file.

    Parameters
    ----------
    path : GeoJSON, shapefile, GeoPackage or any vector format GDAL reads.
    crs : WKT of the run's CRS (the DEM's), or None to keep the file's coordinates.
    what : what the polygons are for, for error messages ("outline", "release", ...).
    lines : also accept (multi)line strings (e.g. open boundary stretches).
    layer : layer of a multi-layer file (default: the first).

    Raises
    ------
    CaseError : missing or unreadable file, no features, a geometry of the wrong kind, an
        invalid polygon (self-intersection, ...) with the place and the fix.
    """
    import pyogrio
    from pyogrio.errors import DataSourceError

    path = Path(path)
    if not path.exists():
        raise CaseError(f"{what} file {path} does not exist")
    try:
        meta, _, wkb, field_data = pyogrio.raw.read(path, layer=layer)
    except (DataSourceError, ValueError, OSError) as err:
        raise CaseError(
            f"{path}: cannot read the {what} ({err}); use GeoJSON, a shapefile or a GeoPackage"
        ) from None
    geometries = [shapely.force_2d(g) for g in shapely.from_wkb(wkb) if g is not None]
    if not geometries:
        raise CaseError(f"{path}: the {what} file has no geometries")
    kinds = ("Polygon", "MultiPolygon") + (("LineString", "MultiLineString") if lines else ())
    for i, g in enumerate(geometries):
        if g.geom_type not in kinds:
            raise CaseError(
                f"{path}: feature {i} of the {what} is a {g.geom_type}; expected {' or '.join(kinds)}"
            )
        if not g.is_valid:
            raise CaseError(f"{path}: feature {i} of the {what} is not a valid polygon: {_reason(g)}")
    geometries = _to_run_crs(geometries, meta.get("crs"), crs, path, what)
    attributes = {name: np.asarray(values) for name, values in zip(meta["fields"], field_data, strict=True)}
    return Features(geometries, attributes, str(path))


def _reason(geometry: BaseGeometry) -> str:
    """shapely's validity reason with the place spelled out, and how to fix it."""
    reason = shapely.is_valid_reason(geometry)
    name, _, rest = reason.partition("[")
    place = f" at ({', '.join(f'{float(v):.3f}' for v in rest.rstrip(']').split())})" if rest else ""
    return (
        f"{name.strip().lower()}{place}. Fix the ring (QGIS: Vector > Geometry Tools > Fix Geometries; "
        "shapely.make_valid) so that its edges do not cross"
    )


def _to_run_crs(
    geometries: list[BaseGeometry], file_crs: str | None, run_crs: str | None, path: Path, what: str
) -> list[BaseGeometry]:
    if file_crs is None or run_crs is None or same_crs(file_crs, run_crs):
        return geometries
    if CRS.from_user_input(file_crs).is_geographic and not _could_be_degrees(geometries):
        warnings.warn(
            f"{path}: the {what} says {describe(file_crs)} (GeoJSON's default) but its coordinates are "
            f"not degrees; taking them as {describe(run_crs)}. Add the CRS to the file to silence this.",
            stacklevel=3,
        )
        return geometries
    t = transformer(file_crs, run_crs)
    return [
        shapely.transform(g, lambda xy: np.column_stack(t.transform(xy[:, 0], xy[:, 1]))) for g in geometries
    ]


def _could_be_degrees(geometries: list[BaseGeometry]) -> bool:
    x_min, y_min, x_max, y_max = shapely.total_bounds(geometries)
    return -360 <= x_min and x_max <= 360 and -90 <= y_min and y_max <= 90


def read_polygon(path: str | Path, crs: str | None, what: str) -> Polygon | MultiPolygon:
    """All polygons of a file as one (multi)polygon, oriented, in the run's CRS."""
    return read_features(path, crs, what).union()


def read_outline(path: str | Path, crs: str | None) -> Polygon:
    """The domain outline: exactly one polygon (holes in it are obstacles)."""
    merged = read_polygon(path, crs, "outline")
    if not isinstance(merged, Polygon):
        raise CaseError(
            f"{path}: the outline has {len(merged.geoms)} separate parts; give one polygon "
            "(mesh each part separately, or join them)"
        )
    return merged
