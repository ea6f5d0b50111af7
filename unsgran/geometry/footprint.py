"""The footprint of an earlier run: where its peak thickness ``h_max`` reached a threshold.

Used to refine a new mesh where a coarse run says the flow goes (``unsgran mesh --dem ...
--footprint result.nc --refine-footprint 5``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import shapely
from shapely.geometry.base import BaseGeometry

from unsgran.errors import CaseError


def footprint_of(
    x: np.ndarray, y: np.ndarray, faces: np.ndarray, h_max: np.ndarray, threshold: float
) -> BaseGeometry:
    """Plan-view union of the triangles whose peak thickness reaches ``threshold`` [m].

    x, y : node coordinates [m]; faces : (n_face, 3) node indices; h_max : per face [m].
    An empty geometry when no face reaches it.
    """
    faces = np.asarray(faces, dtype=np.int64)[np.asarray(h_max) >= threshold]
    if not len(faces):
        return shapely.MultiPolygon()
    triangles = shapely.polygons(np.stack([np.asarray(x)[faces], np.asarray(y)[faces]], axis=-1))
    return shapely.coverage_union_all(triangles)


def read_footprint(path: str | Path, crs_wkt: str | None, threshold: float | None = None):
    """The footprint of ``result.nc`` at ``path`` in the mesh's CRS, and the threshold used.

    ``threshold`` [m] defaults to the run's hazard threshold (its ``[output] threshold``,
    else 1 % of the largest initial thickness).

    Raises
    ------
    CaseError : the file is not a result, is in another CRS than the DEM, or nothing
        reached the threshold.
    """
    from unsgran.io.export import crs_of, default_threshold
    from unsgran.io.result_file import open_result_file
    from unsgran.terrain.crs import describe, same_crs

    path = Path(path)
    with open_result_file(path, role="footprint result") as ds:
        result_crs = crs_of(ds)
        if result_crs is not None and crs_wkt is not None and not same_crs(result_crs, crs_wkt):
            raise CaseError(
                f"{path}: the footprint run is in {describe(result_crs)}, the DEM in {describe(crs_wkt)}; "
                "mesh with the DEM (and CRS options) of the earlier run"
            )
        used = float(threshold) if threshold is not None else default_threshold(ds)
        if not used > 0:
            raise CaseError(f"{path}: the footprint threshold must be > 0 m, got {used}")
        area = footprint_of(
            ds["mesh2d_node_x"].values,
            ds["mesh2d_node_y"].values,
            ds["mesh2d_face_nodes"].values,
            ds["h_max"].values,
            used,
        )
        peak = float(ds["h_max"].max())
    if area.is_empty:
        raise CaseError(
            f"{path}: no face of the earlier run reached h_max >= {used:g} m (largest {peak:.3g} m); "
            "lower the footprint threshold"
        )
    return area, used
