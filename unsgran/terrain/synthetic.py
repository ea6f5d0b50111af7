"""Synthetic DEMs for tests and examples: a uniform slope that bends into a flat runout plain
(:class:`SlopeToPlain`), and an avalanche path with a rollover, a gully and roughness
(:class:`AvalanchePath`).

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


@dataclass(frozen=True)
class AvalanchePath:
    """An avalanche-path-like surface along the downhill coordinate ξ [m] (ξ = 0 at the top).

    The bed angle rises linearly from ``top_deg`` to ``steep_deg`` over ``rollover`` (a
    convex rollover), stays at ``steep_deg`` down to ``track_end``, falls linearly to 0
    over ``bend`` (a concave transition) and is flat beyond. Along the track a gully of
    Gaussian cross-section (depth ``gully_depth``, half-width ``gully_width`` [m] in the
    cross-slope coordinate η) collects the flow; it deepens over the first 100 m and fades
    out over the 100 m after the bend. ``roughness`` [m] adds a seeded, Gaussian-
    correlated random surface (standard deviation ``roughness``, correlation length
    ``correlation`` [m]) in :func:`path_dem`, as a DEM of real terrain has.
    """

    top_deg: float = 15.0
    steep_deg: float = 40.0
    rollover: float = 60.0
    track_end: float = 400.0
    bend: float = 150.0
    gully_depth: float = 8.0
    gully_width: float = 35.0
    roughness: float = 0.0
    correlation: float = 8.0
    seed: int = 1

    def theta_deg(self, xi: np.ndarray) -> np.ndarray:
        xi = np.asarray(xi, dtype=float)
        rise = self.top_deg + (self.steep_deg - self.top_deg) * np.clip(xi / self.rollover, 0.0, 1.0)
        fall = self.steep_deg * (1.0 - np.clip((xi - self.track_end) / self.bend, 0.0, 1.0))
        return np.where(xi > self.track_end, fall, rise)

    def elevation(self, xi: np.ndarray, eta: np.ndarray) -> np.ndarray:
        """z(ξ, η) [m] without the roughness: the profile's drop (tan θ integrated on a
        0.05 m grid) and the gully."""
        xi = np.asarray(xi, dtype=float)
        grid = np.arange(min(float(xi.min()), 0.0) - 1.0, float(xi.max()) + 1.0, 0.05)
        slope = np.tan(np.radians(self.theta_deg(grid)))
        drop = np.concatenate([[0.0], np.cumsum(0.5 * (slope[1:] + slope[:-1]) * np.diff(grid))])
        drop -= np.interp(0.0, grid, drop)
        depth = (
            self.gully_depth
            * np.clip(xi / 100.0, 0.0, 1.0)
            * np.clip((self.track_end + self.bend + 50.0 - xi) / 100.0, 0.0, 1.0)
        )
        return -np.interp(xi, grid, drop) - depth * np.exp(-((np.asarray(eta) / self.gully_width) ** 2))


def path_dem(
    path: AvalanchePath,
    bounds: tuple[float, float, float, float],
    cell: float,
    crs_wkt: str | None = None,
    source: str = "synthetic avalanche path",
) -> Raster:
    """A north-up raster of ``path`` over ``bounds`` = (x_min, y_min, x_max, y_max) [m],
    ξ = x and η = y, with its roughness."""
    x_min, y_min, x_max, y_max = bounds
    nx = int(round((x_max - x_min) / cell))
    ny = int(round((y_max - y_min) / cell))
    xc = x_min + (np.arange(nx) + 0.5) * cell
    yc = y_max - (np.arange(ny) + 0.5) * cell
    xx, yy = np.meshgrid(xc, yc)
    z = path.elevation(xx, yy)
    if path.roughness > 0.0:
        noise = np.random.default_rng(path.seed).standard_normal(z.shape)
        ky = np.fft.fftfreq(ny, d=cell)
        kx = np.fft.fftfreq(nx, d=cell)
        k2 = kx[None, :] ** 2 + ky[:, None] ** 2
        kernel = np.exp(-0.5 * k2 * (2 * math.pi * path.correlation) ** 2)
        field = np.real(np.fft.ifft2(np.fft.fft2(noise) * kernel))
        z = z + path.roughness * field / field.std()
    return Raster(z, x_min, y_max, cell, cell, None, crs_wkt, source)
