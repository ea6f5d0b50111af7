"""The inputs of examples/terrain_synthetic.toml: a synthetic slope that bends into a runout plain.

- ``slope.asc`` + ``slope.prj``: ESRI ASCII grid, 10 m cells, UTM zone 32N (EPSG:32632);
  downhill towards the east: 30° down to x = 300 m, bending to flat by x = 400 m
  (:class:`unsgran.terrain.synthetic.SlopeToPlain`), flat on to x = 900 m.
- ``outline.geojson``: the domain, 900 m x 300 m; ``open.geojson``: its eastern side, open.
- ``inlet.geojson``: 60 m of its western side (y = 120..180 m), where the channel of
  examples/terrain_inflow.toml enters; ``hydrograph.csv``: what it feeds (a 90 s surge).
- ``release.geojson``: an ellipse 80 m x 50 m centred at x = 100 m on the slope, thickness
  attribute ``thickness_m`` = 5 m (vertical).
- ``obstacle.geojson``: a 30 m x 20 m block on the plain (a building, say), cut out as a hole.

Coordinates are UTM 32N (EPSG:32632) from the corner (600000, 5150000); the GeoJSON files
name their CRS (GDAL's ``crs`` member), which GDAL and QGIS read. Run from the repository root:
``python terrain/synthetic/make_inputs.py``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyogrio
import shapely
from pyproj import CRS

from unsgran.io.export_raster import write_ascii_grid
from unsgran.terrain.synthetic import SlopeToPlain, slope_dem

CRS_WKT = CRS.from_epsg(32632).to_wkt()
X0, Y0 = 600_000.0, 5_150_000.0
PROFILE = SlopeToPlain(theta0_deg=30.0, bend_start=300.0, bend_end=400.0, z_top=1500.0)
HERE = Path(__file__).parent


def _write(name: str, geometry, fields: dict | None = None) -> Path:
    fields = fields or {}
    path = HERE / f"{name}.geojson"
    path.unlink(missing_ok=True)
    pyogrio.raw.write(
        path,
        geometry=np.array([shapely.to_wkb(geometry)], dtype=object),
        driver="GeoJSON",
        crs=CRS_WKT,
        geometry_type=geometry.geom_type,
        fields=list(fields),
        field_data=[np.array([v]) for v in fields.values()],
    )
    return path


def main() -> list[Path]:
    dem = slope_dem(PROFILE, (X0 - 30, Y0 - 30, X0 + 930, Y0 + 330), 10.0, origin=(X0, Y0), crs_wkt=CRS_WKT)
    ellipse = shapely.affinity.scale(shapely.Point(X0 + 100, Y0 + 150).buffer(1.0, quad_segs=16), 40.0, 25.0)
    return [
        write_ascii_grid(HERE / "slope.asc", dem, fmt="%.2f"),
        _write("outline", shapely.box(X0, Y0, X0 + 900, Y0 + 300)),
        _write("open", shapely.LineString([(X0 + 900, Y0 - 10), (X0 + 900, Y0 + 310)])),
        _write("release", ellipse, {"thickness_m": 5.0}),
        _write("obstacle", shapely.box(X0 + 600, Y0 + 130, X0 + 630, Y0 + 150)),
        _write("inlet", shapely.LineString([(X0, Y0 + 120), (X0, Y0 + 180)])),
        _hydrograph(HERE / "hydrograph.csv"),
    ]


def _hydrograph(path: Path) -> Path:
    """A debris-flow surge down the channel: 0.8 m at 5 m/s after 5 s, a 1.5 m peak at
    7 m/s after 20 s, receding to nothing by 90 s (Froude about 1.9 on the 30° slope)."""
    rows = [(0, 0.0, 0.0), (5, 0.8, 5.0), (20, 1.5, 7.0), (50, 0.8, 5.0), (90, 0.0, 0.0)]
    lines = ["# time [s], thickness [m, bed-normal], speed [m/s, into the domain]", "time,thickness,speed"]
    path.write_text("\n".join([*lines, *(f"{t},{h},{u}" for t, h, u in rows)]) + "\n")
    return path


if __name__ == "__main__":
    print(*main(), sep="\n")
