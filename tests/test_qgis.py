"""QGIS reads result.nc fully, and the Processing provider in qgis_plugin/ works headless.

The QGIS part runs in a subprocess with the system Python (Debian's python3-qgis is built
for /usr/bin/python3, not for the venv): tests/qgis_check.py registers the provider, runs
its four algorithms (which call unsgran through a wrapper of this venv's Python), opens
result.nc as a mesh layer and reports what QGIS sees. Skipped where QGIS is not installed
(``make test`` and ``make test-qgis`` install it with apt where they can), unless
``UNSGRAN_REQUIRE_QGIS=1`` (CI sets it): then a missing QGIS fails the run.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import shapely
from pyproj import CRS
from terrain_support import write_polygons

from unsgran.io.export_raster import write_geotiff
from unsgran.terrain.synthetic import SlopeToPlain, slope_dem, to_map

ROOT = Path(__file__).resolve().parents[1]
SYSTEM_PYTHON = os.environ.get("UNSGRAN_QGIS_PYTHON", "/usr/bin/python3")
UTM16 = CRS.from_epsg(32616)
ORIGIN = (755_000.0, 4_060_000.0)
AZIMUTH = -30.0
REFERENCE = "2024-03-01T14:30:00Z"
INTERVAL, END = 2.0, 8.0


def qgis_missing() -> str | None:
    """Why the QGIS test cannot run here, or None."""
    if not Path(SYSTEM_PYTHON).exists():
        return f"{SYSTEM_PYTHON} does not exist (QGIS's Python; UNSGRAN_QGIS_PYTHON overrides it)"
    probe = subprocess.run([SYSTEM_PYTHON, "-c", "import qgis.core"], capture_output=True, text=True)
    if probe.returncode != 0:
        return (
            f"QGIS's Python bindings are not installed for {SYSTEM_PYTHON} (Debian: apt-get install "
            "python3-qgis qgis; `make test-qgis` does it and runs this test)"
        )
    return None


MISSING = qgis_missing()
REQUIRED = os.environ.get("UNSGRAN_REQUIRE_QGIS", "") not in ("", "0")

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(MISSING is not None and not REQUIRED, reason=str(MISSING)),
]


def test_qgis_is_there():
    """Where QGIS is required (CI), its absence is a failure, not a skip."""
    assert MISSING is None, f"UNSGRAN_REQUIRE_QGIS is set, but {MISSING}"


def local(xi, eta) -> np.ndarray:
    x, y = to_map(np.asarray(xi, float), np.asarray(eta, float), AZIMUTH, ORIGIN)
    return np.column_stack([x, y])


@pytest.fixture(scope="module")
def report(tmp_path_factory) -> dict:
    folder = tmp_path_factory.mktemp("qgis")
    box = shapely.Polygon(local([0, 300, 300, 0], [-60, -60, 60, 60])).bounds
    dem = slope_dem(SlopeToPlain(30.0, 120.0, 160.0, z_top=600.0), box, 5.0, AZIMUTH, ORIGIN, UTM16.to_wkt())
    write_geotiff(folder / "dem.tif", dem, nodata=None, dtype="float32")
    centre = local([50.0], [0.0])[0]
    write_polygons(folder / "release.geojson", [shapely.Point(centre).buffer(18.0)], crs=UTM16.to_wkt())
    write_polygons(
        folder / "path.geojson", [shapely.LineString(local([30, 280], [0, 0]))], crs=UTM16.to_wkt()
    )
    wrapper = folder / "unsgran"
    wrapper.write_text(f'#!/bin/sh\nexec "{sys.executable}" -m unsgran.cli "$@"\n')
    wrapper.chmod(0o755)
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    env.setdefault("XDG_RUNTIME_DIR", str(folder))
    config = {
        "plugin": str(ROOT / "qgis_plugin"),
        "dem": str(folder / "dem.tif"),
        "release": str(folder / "release.geojson"),
        "path": str(folder / "path.geojson"),
        "executable": str(wrapper),
        "out": str(folder / "out"),
        "end": END,
        "interval": INTERVAL,
        "reference": REFERENCE,
    }
    done = subprocess.run(
        [SYSTEM_PYTHON, str(ROOT / "tests" / "qgis_check.py"), json.dumps(config)],
        capture_output=True,
        text=True,
        env=env,
        timeout=1800,
    )
    lines = [line for line in done.stdout.splitlines() if line.startswith("QGIS-REPORT ")]
    # HDF5's diagnostics (MDAL probing the file's drivers) are noise; the rest is QGIS's
    said = "\n".join(line for line in done.stderr.splitlines() if "HDF5" not in line and line[:1] not in " #")
    assert done.returncode == 0 and lines, said[-4000:]
    result = json.loads(lines[-1][len("QGIS-REPORT ") :])
    print(json.dumps(result, indent=1))  # the QGIS test's output (pytest -s shows it)
    return result


def test_provider_has_the_four_algorithms(report):
    assert report["algorithms"] == [
        f"unsgran:{a}" for a in ("analysepath", "exporthazardmaps", "meshdem", "runcase")
    ]


def test_result_mesh_layer_has_the_dem_crs(report):
    assert report["mesh_valid"] and report["mesh_crs_valid"]
    assert report["mesh_crs"] == report["dem_crs"] == "EPSG:32616" and report["crs_equal"]


def test_dataset_times_are_the_output_times_in_seconds(report):
    h = report["groups"]["flow thickness normal to the bed"]
    assert h["seconds"] == pytest.approx(np.arange(0.0, END + INTERVAL / 2, INTERVAL).tolist(), abs=1e-6)
    assert h["reference"] == REFERENCE  # the case's [time] reference
    assert report["time_extent"] == [REFERENCE, "2024-03-01T14:30:08Z"]  # the temporal controller's range
    assert report["groups"]["peak flow thickness"]["seconds"] == [0.0]


def test_run_case_loads_the_mesh_and_the_rasters(report):
    run = report["run"]
    assert "error" not in run, run
    loaded = run["loaded"]
    assert loaded["unsgran result"] == {"type": "QgsMeshLayer", "valid": True}
    for name in ("peak_thickness", "peak_speed", "peak_pressure", "deposit_thickness", "arrival_time"):
        assert loaded[name] == {"type": "QgsRasterLayer", "valid": True}, name
    assert loaded["runout"]["valid"]
    assert Path(run["results"]["RESULT"]).is_file() and Path(run["results"]["CASE"]).is_file()
    assert report["faces"] > 200


def test_mesh_a_dem_writes_the_mesh_and_its_crs(report):
    mesh = report["mesh"]
    assert "error" not in mesh, mesh
    path = Path(mesh["results"]["MESH"])
    assert path.is_file() and CRS.from_user_input(Path(f"{path}.prj").read_text()) == UTM16


def test_export_hazard_maps_at_the_cell_asked_for(report):
    import rasterio

    export = report["export"]
    assert "error" not in export, export
    assert export["loaded"]["peak_thickness"]["valid"]
    with rasterio.open(Path(export["results"]["RASTERS"]) / "peak_thickness.tif") as src:
        assert src.transform.a == 5.0 and CRS.from_user_input(src.crs.to_wkt()) == UTM16


def test_analyse_along_a_path_runs_or_says_why(report):
    analyse = report["analyse"]
    if "error" in analyse:  # an unsgran without the analyse command: a clear message
        assert "has no 'analyse' command" in analyse["error"], analyse
    else:
        assert Path(analyse["results"]["TABLE"]).is_file()
        assert analyse["loaded"]["unsgran analysis"]["valid"]


def test_executable_from_the_processing_setting(report):
    via = report["via_setting"]
    assert "error" not in via, via
    assert via["loaded"]["peak_thickness"]["valid"]


def test_missing_executable_is_a_clear_error(report):
    assert "cannot start /nonexistent/unsgran" in report["missing_executable"]["error"]


def test_plugin_package_is_complete():
    package = ROOT / "qgis_plugin" / "unsgran_qgis"
    metadata = (package / "metadata.txt").read_text()
    assert "qgisMinimumVersion=3.22" in metadata and "hasProcessingProvider=yes" in metadata
    assert "def classFactory(iface)" in (package / "__init__.py").read_text()
