"""Size fields from distances to geometries, and the triangle count a size field gives.

A :class:`Zone` asks for edge length ``size`` within ``margin`` of a geometry (a path
line, the footprint of an earlier run, ...), growing linearly to the background size over
``ramp``. Distances are computed on the plan-view size grid of
:class:`unsgran.geometry.terrain.SizeGrid` (the geometry rasterised onto it, then a
Euclidean distance transform), so any number of zones costs two grid passes each.

The triangle count is estimated from the same grid before gmsh runs: an equilateral
triangle of edge s covers sqrt(3)/4 s^2, and gmsh's Frontal-Delaunay triangles average
slightly less (:data:`GMSH_FACTOR`, measured on the test meshes).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from shapely.geometry.base import BaseGeometry

#: Ratio of gmsh's triangle count to the equilateral estimate, measured on uniform and
#: graded terrain meshes (1.01 to 1.07; see tests/test_terrain_sizing.py).
GMSH_FACTOR = 1.05
#: Default largest number of triangles ``unsgran mesh --dem`` makes (``--max-elements``).
DEFAULT_MAX_ELEMENTS = 500_000


@dataclass(frozen=True)
class Zone:
    """Edge length ``size`` [m] within ``margin`` [m] of ``geometry`` (plan view, the mesh's
    CRS), growing linearly to the background size over ``ramp`` [m] (None: 4 x the
    background size). ``what`` names it in messages."""

    geometry: BaseGeometry
    size: float
    margin: float = 0.0
    ramp: float | None = None
    what: str = "zone"

    def __post_init__(self) -> None:
        for name in ("size", "ramp"):
            value = getattr(self, name)
            if value is not None and not (value > 0 and math.isfinite(value)):
                raise ValueError(f"{self.what}: {name} must be a finite number > 0, got {value}")
        if not (self.margin >= 0 and math.isfinite(self.margin)):
            raise ValueError(f"{self.what}: margin must be a finite number >= 0, got {self.margin}")
        if self.geometry.is_empty:
            raise ValueError(f"{self.what}: the geometry is empty")


def grid_mask(
    geometry: BaseGeometry, x0: float, y0: float, step: float, shape: tuple[int, int], touched: bool = True
) -> np.ndarray:
    """True at the grid points (x0 + c step, y0 + r step) whose cell of side ``step`` the
    geometry touches (``touched``) or that lie inside it; row 0 at y0 (south)."""
    from affine import Affine
    from rasterio.features import rasterize

    ny, nx = shape
    top = y0 + (ny - 0.5) * step
    transform = Affine(step, 0.0, x0 - 0.5 * step, 0.0, -step, top)
    burnt = rasterize(
        [(geometry, 1)], out_shape=shape, transform=transform, all_touched=touched, dtype="uint8"
    )
    return np.flipud(burnt.astype(bool))


def zone_sizes(zone: Zone, background: float, x0: float, y0: float, step: float, shape) -> np.ndarray:
    """Target edge length [m] of ``zone`` at the grid points (np.inf where it asks nothing).

    ``zone.size`` up to ``zone.margin`` from the geometry, then linear to ``background``
    over ``zone.ramp`` (default 4 x background); ``background`` beyond.
    """
    from scipy.ndimage import distance_transform_edt

    near = grid_mask(zone.geometry, x0, y0, step, shape)
    if not near.any():
        return np.full(shape, np.inf)
    distance = distance_transform_edt(~near) * step
    ramp = zone.ramp if zone.ramp is not None else 4.0 * background
    t = np.clip((distance - zone.margin) / ramp, 0.0, 1.0)
    return np.where(t < 1.0, zone.size + (background - zone.size) * t, np.inf)


def estimate_triangles(sizes: np.ndarray, inside: np.ndarray, step: float) -> int:
    """Triangles a mesh of target edge ``sizes`` [m] on the grid points ``inside`` the
    domain will have: sum of step^2 / (sqrt(3)/4 s^2), times :data:`GMSH_FACTOR`."""
    s = sizes[inside]
    return int(round(GMSH_FACTOR * float(np.sum(step**2 / (math.sqrt(3.0) / 4.0 * s**2)))))
