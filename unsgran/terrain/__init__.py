"""Terrain input: DEM and other rasters, sampled onto meshes."""

from unsgran.terrain.raster import Raster, read_raster

__all__ = ["Raster", "read_raster"]
