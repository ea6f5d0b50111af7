"""The inputs of examples/terrain_jacksboro.toml: a DEM cut out of matplotlib's sample data and
two GeoJSON polygons (domain outline and a hypothetical release area).

DEM: ``dem.tif`` is cut out of matplotlib's sample DEM ``jacksboro_fault_dem.npz``.

matplotlib ships a 403 x 344 grid of elevations [m] at 3 arc-seconds (1/1200 degree),
longitude -84.41375..-84.07792, latitude 36.44625..36.73292 (north-east Tennessee: the
Jacksboro fault, Pine Mountain and the Cumberland Mountains by Caryville and Jacksboro),
row 0 at the north (its ``ymin`` key holds the northern edge). matplotlib does not say
where the grid comes from or on which datum; the 3-arc-second spacing is that of the
USGS National Elevation Dataset. The cut-out is stored in WGS 84 longitude/latitude
(EPSG:4326), so the example also exercises ``[terrain] reproject``.

Polygons: ``outline.geojson`` and ``release.geojson`` in longitude/latitude (RFC 7946),
drawn in UTM zone 16N around a point on the crest of Pine Mountain's south-east face: the
outline a 2.6 km x 2.5 km square turned along the ridge (45°), the release an ellipse
(250 m along the ridge, 90 m down the slope, attribute ``thickness_m`` = 12 m) on the
steep upper face. The outline runs clockwise and the release counter-clockwise: any
orientation is fine. The slide is hypothetical; nothing here describes a real event.

Run from the repository root: ``python terrain/jacksboro/make_inputs.py``.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from matplotlib import cbook

from unsgran.io.export_raster import write_geotiff
from unsgran.terrain.crs import transformer
from unsgran.terrain.raster import Raster

WINDOW = (-84.19, 36.62, -84.10, 36.69)  # lon_min, lat_min, lon_max, lat_max of the cut-out [deg]
UTM = "EPSG:32616"
CREST = np.array([754650.0, 4060830.0])  # a point near the ridge crest, UTM 16N [m]
ALONG = np.array([1.0, 1.0]) / np.sqrt(2.0)  # the ridge runs north-east
DOWN = np.array([1.0, -1.0]) / np.sqrt(2.0)  # its face falls to the south-east


def write_dem() -> Path:
    data = cbook.get_sample_data("jacksboro_fault_dem.npz")
    z = np.asarray(data["elevation"], dtype=float)
    step = float(data["dx"])
    west, north = float(data["xmin"]), float(data["ymin"])  # "ymin" is the northern edge
    lon_min, lat_min, lon_max, lat_max = WINDOW
    c0, c1 = round((lon_min - west) / step), round((lon_max - west) / step)
    r0, r1 = round((north - lat_max) / step), round((north - lat_min) / step)
    cut = Raster(
        z[r0:r1, c0:c1], west + c0 * step, north - r0 * step, step, step, None, "EPSG:4326", "jacksboro"
    )
    out = Path(__file__).with_name("dem.tif")
    tags = {
        "units": "m",
        "long_name": "elevation",
        "source": "matplotlib sample data jacksboro_fault_dem.npz",
    }
    return write_geotiff(out, cut, nodata=None, tags=tags, dtype="int16")


def _lon_lat(points: list[np.ndarray]) -> list[list[float]]:
    t = transformer(UTM, "EPSG:4326")
    lon, lat = t.transform(np.array([p[0] for p in points]), np.array([p[1] for p in points]))
    ring = [[round(float(a), 6), round(float(b), 6)] for a, b in zip(lon, lat, strict=True)]
    return ring + [ring[0]]


def _write(name: str, ring: list[list[float]], properties: dict) -> Path:
    feature = {
        "type": "Feature",
        "properties": properties,
        "geometry": {"type": "Polygon", "coordinates": [ring]},
    }
    out = Path(__file__).with_name(f"{name}.geojson")
    out.write_text(
        json.dumps({"type": "FeatureCollection", "name": name, "features": [feature]}, indent=1) + "\n"
    )
    return out


def write_polygons() -> list[Path]:
    corners = [
        CREST + a * ALONG + b * DOWN for a, b in [(-1300, -250), (1300, -250), (1300, 2250), (-1300, 2250)]
    ]
    centre = CREST + 40.0 * DOWN
    angles = np.linspace(0.0, 2.0 * np.pi, 41)[:-1]
    ellipse = [centre + 250.0 * np.cos(s) * ALONG + 90.0 * np.sin(s) * DOWN for s in angles]
    return [
        _write("outline", _lon_lat(corners), {"name": "domain"}),
        _write("release", _lon_lat(ellipse[::-1]), {"name": "hypothetical rock slide", "thickness_m": 12.0}),
    ]


if __name__ == "__main__":
    print(write_dem(), *write_polygons())
