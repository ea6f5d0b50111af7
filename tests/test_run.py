"""End to end: a case file through `unsgran run` to a result.nc that xugrid reads."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import xarray as xr
import xugrid as xu

import unsgran
from unsgran.cli import main

CASE = """
[mesh]
file = "slope.msh"
build = {{ kind = "rectangle", lx = 1.0, ly = 0.4, size = 0.04, slope_deg = 35.0 }}

[release]
expression = "where((x - 0.25)**2 + (y - 0.2)**2 < 0.1**2, 0.03, 0.0)"
thickness = "vertical"

[material]
phi_bed = 25.0
phi_int = 30.0
earth_pressure = "{earth}"

[numerics]
scheme = "{scheme}"

[time]
end = 0.6
output_interval = 0.2

[boundaries]
east = "open"
"""


def write_case(folder: Path, scheme="wave-propagation", earth="hydrostatic") -> Path:
    path = folder / "case.toml"
    path.write_text(CASE.format(scheme=scheme, earth=earth))
    return path


@pytest.mark.parametrize("scheme", ["wave-propagation", "fractional-step"])
def test_cli_run_writes_a_result_xugrid_reads(tmp_path, capsys, scheme):
    case = write_case(tmp_path, scheme=scheme, earth="savage-hutter")
    out = tmp_path / "out"
    assert main(["run", str(case), "--out", str(out), "-q"]) == 0
    summary = capsys.readouterr().out
    assert "steps" in summary and "relative volume error" in summary and "result.nc" in summary
    ds = xr.open_dataset(out / "result.nc", decode_times=False)
    assert ds["time"].dtype == np.float64
    assert ds["time"].attrs["units"] == "seconds since 1970-01-01 00:00:00"  # the default reference
    np.testing.assert_allclose(ds["time"].values, [0.0, 0.2, 0.4, 0.6])  # output times hit exactly
    for name in (
        "h",
        "velocity_x",
        "velocity_y",
        "velocity_z",
        "speed",
        "h_max",
        "speed_max",
        "bed_elevation",
    ):
        assert "units" in ds[name].attrs and ds[name].attrs["mesh"] == "mesh2d", name
    assert ds.attrs["steps"] > 0 and ds.attrs["solver_wall_time_s"] > 0
    assert abs(ds.attrs["relative_volume_error"]) < 1e-12
    assert "[material]" in ds.attrs["case"] and "phi_bed = 25.0" in ds.attrs["case"]
    moved = ds["h"].isel(time=-1).values
    assert not np.allclose(moved, ds["h"].isel(time=0).values)  # the mass did slide
    assert (ds["h_max"].values >= ds["h"].max("time").values * (1 - 1e-7)).all()  # h is float32
    grid = xu.open_dataset(out / "result.nc")
    assert grid["h"].ugrid.grid.n_face == ds.sizes["mesh2d_nFaces"]


def test_python_api_returns_the_file_content(tmp_path):
    case = write_case(tmp_path)
    ds = unsgran.run(case, out_dir=tmp_path / "o", progress=False)
    on_disk = xr.open_dataset(tmp_path / "o" / "result.nc")
    np.testing.assert_array_equal(ds["h"].values, on_disk["h"].values)
    # vertical thickness 0.03 m converted to bed-normal: h = 0.03 cos(35 deg) inside the release
    assert ds["h"].dtype == np.float32  # [output] precision = "single" by default
    assert np.isclose(ds["h"].isel(time=0).values.max(), 0.03 * np.cos(np.radians(35.0)), rtol=1e-7)


def test_output_options_choose_times_variables_precision_and_reference(tmp_path):
    case = write_case(tmp_path)
    case.write_text(
        case.read_text().replace(
            "output_interval = 0.2\n",
            'output_interval = 0.2\noutput_times = [0.1, 0.35]\nreference = "2024-03-01T14:30:00Z"\n',
        )
        + '\n[output]\nvariables = ["h", "speed"]\nprecision = "double"\n'
    )
    ds = unsgran.run(case, out_dir=tmp_path / "o", progress=False)
    on_disk = xr.open_dataset(tmp_path / "o" / "result.nc", decode_times=False)
    for data in (ds, on_disk):
        np.testing.assert_allclose(data["time"].values, [0.0, 0.1, 0.35, 0.6])
        assert data["time"].attrs["units"] == "seconds since 2024-03-01 14:30:00"
        assert "velocity_x" not in data and "speed" in data and "h" in data and "h_max" in data
        assert data["h"].dtype == np.float64
    with xr.open_dataset(tmp_path / "o" / "result.nc") as decoded:
        assert decoded["time"].values[2] == np.datetime64("2024-03-01T14:30:00.350")


def test_check_validates_without_running(tmp_path, capsys):
    case = write_case(tmp_path)
    assert main(["check", str(case)]) == 0
    assert "OK" in capsys.readouterr().out
    assert not (tmp_path / "out").exists()


def test_bad_case_is_a_clear_error_and_writes_nothing(tmp_path, capsys):
    case = tmp_path / "case.toml"
    case.write_text(
        CASE.format(scheme="wave-propagation", earth="hydrostatic").replace(
            "phi_bed = 25.0", "phi_bed = 95.0"
        )
    )
    assert main(["run", str(case), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "phi_bed" in err and "[0, 90)" in err and "Traceback" not in err
    assert not (tmp_path / "out" / "result.nc").exists()
