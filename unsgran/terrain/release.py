"""Release areas from polygons: exact plan-view cover fractions of the triangles.

A release polygon with thickness T fills each cell with T times the fraction of the
cell's plan-view area that lies inside the polygon, so the released volume does not
depend on how the mesh cuts the polygon's edge. With a *vertical* thickness the volume
is T x (plan area of the polygon inside the domain) exactly; the conversion to the
solver's bed-normal thickness (h_n = h_v cos(slope), :func:`unsgran.initial.to_bed_normal`)
keeps that volume, because a cell's true area is its plan area / cos(slope).
"""

from __future__ import annotations

import numpy as np
import shapely
from shapely.geometry.base import BaseGeometry

from unsgran.errors import CaseError
from unsgran.terrain.polygons import Features, read_features


def cover_fraction(nodes: np.ndarray, triangles: np.ndarray, area: BaseGeometry) -> np.ndarray:
    """Fraction of each triangle's plan-view (x, y) area that lies inside ``area``.

    Only the triangles whose bounding box meets the area's become shapely polygons: on a
    terrain mesh a release covers a few of them (0.04 s instead of 0.5 s on 150k triangles).
    """
    corners = np.asarray(nodes)[np.asarray(triangles)][:, :, :2]
    fraction = np.zeros(len(corners))
    x0, y0, x1, y1 = area.bounds  # NaN for an empty area: no triangle is near
    lo, hi = corners.min(axis=1), corners.max(axis=1)
    near = np.flatnonzero((hi[:, 0] >= x0) & (lo[:, 0] <= x1) & (hi[:, 1] >= y0) & (lo[:, 1] <= y1))
    if near.size == 0:
        return fraction
    cells = shapely.polygons(corners[near])
    candidates = shapely.STRtree(cells).query(area, predicate="intersects")
    if candidates.size:
        cut = shapely.intersection(cells[candidates], area)
        fraction[near[candidates]] = shapely.area(cut) / shapely.area(cells[candidates])
    return np.clip(fraction, 0.0, 1.0)


def polygon_release(
    features: Features, thickness: float | str, nodes: np.ndarray, triangles: np.ndarray, where: str
) -> np.ndarray:
    """Cell thickness [m] of a release given as polygons (as measured: vertical or normal).

    ``thickness`` is a number [m] for all polygons, or the name of a numeric attribute of
    the file holding each feature's thickness [m]. Overlapping features add up.

    Raises
    ------
    CaseError : the polygons lie outside the mesh, the attribute is missing or not a
        non-negative number.
    """
    path = features.source
    if isinstance(thickness, str):
        if thickness not in features.attributes:
            raise CaseError(
                f"{where}: polygon_thickness = {thickness!r} names no attribute of {path}; "
                f"it has {sorted(features.attributes)} (or give a number in metres)"
            )
        values = np.asarray(features.attributes[thickness], dtype=float)
    else:
        values = np.full(len(features.geometries), float(thickness))
    if not np.isfinite(values).all() or (values < 0).any():
        raise CaseError(f"{where}: release thicknesses must be finite and >= 0, got {values.tolist()}")
    h = np.zeros(len(triangles))
    for geometry, value in zip(features.geometries, values, strict=True):
        h += value * cover_fraction(nodes, triangles, geometry)
    if not h.any():
        x_min, y_min, x_max, y_max = shapely.total_bounds(features.geometries)
        raise CaseError(
            f"{where}: the release polygons of {path} (x {x_min:.1f}..{x_max:.1f}, "
            f"y {y_min:.1f}..{y_max:.1f}) cover no cell of the mesh; are they in the mesh's CRS and "
            "inside its outline?"
        )
    return h


def case_polygon_release(case, mesh) -> np.ndarray:
    """``[release] polygon`` / ``polygon_thickness`` of a case on its mesh (thickness as measured).

    Raises :class:`CaseError` when more than 0.1 % of the polygons' area lies outside the
    mesh (beyond its outline or inside an obstacle hole): that material would be lost.
    """
    from unsgran.terrain.dem import case_crs_wkt

    rel = case["release"]
    where = f"{case.source}: [release] polygon"
    path = case.path(rel["polygon"])
    crs = case_crs_wkt(case, mesh.source)
    features = read_features(path, crs, "release polygon")
    h = polygon_release(features, rel["polygon_thickness"], mesh.nodes, mesh.triangles, where)
    wanted = float(shapely.union_all(features.polygons()).area)
    covered = float(_plan_area_inside(mesh.nodes, mesh.triangles, features.union()))
    if wanted > 0 and covered < (1 - 1e-3) * wanted:
        raise CaseError(
            f"{where}: {1 - covered / wanted:.1%} of the release polygons of {path} lie outside the mesh "
            f"{mesh.source} (beyond its outline or in an obstacle); clip them to the domain or enlarge it"
        )
    return h


def _plan_area_inside(nodes: np.ndarray, triangles: np.ndarray, area: BaseGeometry) -> float:
    corners = np.asarray(nodes)[np.asarray(triangles)][:, :, :2]
    plan = 0.5 * np.abs(
        (corners[:, 1, 0] - corners[:, 0, 0]) * (corners[:, 2, 1] - corners[:, 0, 1])
        - (corners[:, 2, 0] - corners[:, 0, 0]) * (corners[:, 1, 1] - corners[:, 0, 1])
    )
    return float(cover_fraction(nodes, triangles, area) @ plan)
