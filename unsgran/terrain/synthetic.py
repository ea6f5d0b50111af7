"""Synthetic DEMs for tests and examples: a uniform slope that bends into a flat runout plain.

Profile along the downhill coordinate ξ [m] (ξ = 0 at the top): a straight slope of angle
θ0 down to ``bend_start``, a circular arc (constant curvature) over which the angle falls
to 0 until ``bend_end``, then flat. The slope runs downhill along the direction at angle
``azimuth_deg`` counter-clockwise from +x, so the same terrain can be rotated in the DEM
plane.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from unsgran.terrain.raster import Raster


@dataclass(frozen=True)
class SlopeToPlain:
    """A slope of ``theta0_deg`` bending to flat between ``bend_start`` and ``bend_end`` [m of ξ]."""

    theta0_deg: float
    bend_start: float
    bend_end: float
    z_top: float = 0.0

    def elevation(self, xi: np.ndarray) -> np.ndarray:
        """z(ξ) [m]: plan-view ξ, the arc has dθ/dξ constant (a gentle bend)."""
        t0 = math.radians(self.theta0_deg)
        a, b = self.bend_start, self.bend_end
        xi = np.asarray(xi, dtype=float)
        k = t0 / (b - a)  # dθ/dξ on the bend
        # tan θ(ξ) integrated over the bend, θ = t0 - k (ξ - a): ∫ tan θ dξ = [ln cos θ] / k
        s = np.clip(xi, a, b)
        bend_drop = np.log(np.cos(t0 - k * (s - a)) / math.cos(t0)) / k
        drop = math.tan(t0) * np.minimum(xi, a) + bend_drop
        return self.z_top - drop

    def theta_deg(self, xi: np.ndarray) -> np.ndarray:
        t0 = math.radians(self.theta0_deg)
        k = t0 / (self.bend_end - self.bend_start)
        return np.degrees(np.clip(t0 - k * (np.asarray(xi, float) - self.bend_start), 0.0, t0))


def along(
    x: np.ndarray, y: np.ndarray, azimuth_deg: float, origin=(0.0, 0.0)
) -> tuple[np.ndarray, np.ndarray]:
    """(ξ, η): downhill and cross-slope coordinates of (x, y) for a slope facing ``azimuth_deg``."""
    c, s = math.cos(math.radians(azimuth_deg)), math.sin(math.radians(azimuth_deg))
    dx, dy = np.asarray(x) - origin[0], np.asarray(y) - origin[1]
    return c * dx + s * dy, -s * dx + c * dy


def to_map(
    xi: np.ndarray, eta: np.ndarray, azimuth_deg: float, origin=(0.0, 0.0)
) -> tuple[np.ndarray, np.ndarray]:
    """Inverse of :func:`along`."""
    c, s = math.cos(math.radians(azimuth_deg)), math.sin(math.radians(azimuth_deg))
    xi, eta = np.asarray(xi), np.asarray(eta)
    return origin[0] + c * xi - s * eta, origin[1] + s * xi + c * eta


def slope_dem(
    profile: SlopeToPlain,
    bounds: tuple[float, float, float, float],
    cell: float,
    azimuth_deg: float = 0.0,
    origin=(0.0, 0.0),
    crs_wkt: str | None = None,
    source: str = "synthetic slope",
) -> Raster:
    """A north-up raster of ``profile`` over ``bounds`` = (x_min, y_min, x_max, y_max) [m]."""
    x_min, y_min, x_max, y_max = bounds
    nx = int(round((x_max - x_min) / cell))
    ny = int(round((y_max - y_min) / cell))
    xc = x_min + (np.arange(nx) + 0.5) * cell
    yc = y_max - (np.arange(ny) + 0.5) * cell
    xx, yy = np.meshgrid(xc, yc)
    xi, _ = along(xx, yy, azimuth_deg, origin)
    return Raster(profile.elevation(xi), x_min, y_max, cell, cell, None, crs_wkt, source)
