"""The path of an analysis: a polyline in plan view [m], from a line file or the
centre-of-mass track of a run, and the projection of points onto it.

A point's *station* s [m] is the plan-view length along the path from its start to the
path point nearest to it; points beyond the ends project onto the ends.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import shapely
from shapely.geometry import LineString

from unsgran.errors import CaseError


def centre_of_mass_track(h: np.ndarray, area: np.ndarray, centroids: np.ndarray) -> np.ndarray:
    """(n_time, 3) centre of mass [m] at each output: sum(h A c) / sum(h A).

    h : (n_time, n_face) thickness [m]; area : (n_face,) true areas [m^2]; centroids :
    (n_face, 3) [m]. Rows with no material are NaN.
    """
    w = h * area[None, :]
    total = w.sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return (w @ centroids) / total[:, None]


def path_from_track(track_xy: np.ndarray, extend: float, tolerance: float) -> LineString:
    """A path along a centre-of-mass track, extended straight by ``extend`` [m] at both ends.

    track_xy : (n, 2) positions [m] in time order (NaN rows skipped); tolerance [m]:
    positions closer than this to the previous kept one are dropped, and the line is
    simplified by it. The ends are extended along the first and last segments so that the
    release above the initial centre of mass and the front beyond the final one project
    inside the path.

    Raises :class:`CaseError` when the centre of mass moved less than ``tolerance``.
    """
    xy = np.asarray(track_xy, dtype=float)
    xy = xy[np.isfinite(xy).all(axis=1)]
    kept = [xy[0]] if len(xy) else []
    for p in xy[1:]:
        if np.hypot(*(p - kept[-1])) >= tolerance:
            kept.append(p)
    if len(kept) < 2:
        raise CaseError(
            "the centre of mass did not move (less than "
            f"{tolerance:.3g} m); give the path as a line file (--path LINE)"
        )
    line = LineString(kept).simplify(tolerance, preserve_topology=False)
    pts = np.asarray(line.coords)
    start_dir = _unit(pts[0] - pts[1])
    end_dir = _unit(pts[-1] - pts[-2])
    return LineString(np.vstack([pts[0] + extend * start_dir, pts, pts[-1] + extend * end_dir]))


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.hypot(*v)


def read_path(path: str | Path, crs_wkt: str | None) -> LineString:
    """The path from a line file (GeoJSON, shapefile, GeoPackage) in the run's CRS.

    The file must hold one line (a multi-line whose parts join end to end is merged).
    Its direction is kept: draw it from the top downhill.
    """
    from unsgran.terrain.polygons import read_features

    geometries = read_features(path, crs_wkt, "path line", lines=True).geometries
    if any("Polygon" in g.geom_type for g in geometries):
        raise CaseError(f"{path}: the path is a polygon; give a line drawn from the top downhill")
    merged = shapely.line_merge(shapely.union_all(geometries)) if len(geometries) > 1 else geometries[0]
    if merged.geom_type == "MultiLineString":
        merged = shapely.line_merge(merged)
    if merged.geom_type != "LineString":
        raise CaseError(f"{path}: the path has {len(merged.geoms)} separate lines; give one line")
    if merged.length <= 0:
        raise CaseError(f"{path}: the path line has zero length")
    return merged


def stations(line: LineString, xy: np.ndarray) -> np.ndarray:
    """Station s [m] of each point (n, 2) along ``line`` (clamped to [0, length])."""
    return shapely.line_locate_point(line, shapely.points(np.asarray(xy)[:, :2]))


def offsets(line: LineString, xy: np.ndarray) -> np.ndarray:
    """Plan-view distance [m] of each point (n, 2) from ``line``."""
    return shapely.distance(line, shapely.points(np.asarray(xy)[:, :2]))


def points_at(line: LineString, s: np.ndarray) -> np.ndarray:
    """(n, 2) plan-view points [m] of ``line`` at stations ``s`` [m]."""
    return shapely.get_coordinates(shapely.line_interpolate_point(line, np.asarray(s, dtype=float)))
