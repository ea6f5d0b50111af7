"""One opener for every reader of a user's result.nc (export, render, analyse, the mesh
footprint): each bad file is one CaseError naming the file, what is wrong and the fix."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from unsgran.analysis.run import read_run
from unsgran.errors import CaseError
from unsgran.geometry.footprint import read_footprint
from unsgran.io.export import read_result_checked
from unsgran.io.result_file import RESULT_VARIABLES, read_result_file

READERS = {
    "export": read_result_checked,
    "analyse": read_run,
    "footprint": lambda path: read_footprint(path, None),
}


def tiny_result(**drop) -> xr.Dataset:
    """The variables of a one-triangle result (``drop``: names to leave out)."""
    ds = xr.Dataset(
        {
            "mesh2d": ((), np.int32(0)),
            "mesh2d_node_x": ("n", [0.0, 1.0, 0.0]),
            "mesh2d_node_y": ("n", [0.0, 0.0, 1.0]),
            "mesh2d_node_z": ("n", [0.0, 0.0, 0.0]),
            "mesh2d_face_nodes": (("f", "k"), [[0, 1, 2]]),
            "h": (("time", "f"), [[1.0], [0.5]]),
            "speed": (("time", "f"), [[0.0], [1.0]]),
            "h_max": ("f", [1.0]),
        },
        coords={"time": [0.0, 1.0]},
    )
    return ds.drop_vars(list(drop))


@pytest.mark.parametrize("reader", READERS)
@pytest.mark.parametrize(
    ("content", "words"),
    [
        ("missing", ["does not exist", "give the result.nc of a run"]),
        ("folder", ["is a folder", "result.nc"]),
        ("text", ["not a readable NetCDF result", "run the case again"]),
        ("other-netcdf", ["no unsgran result", "it lacks", "'h_max'", "give the result.nc"]),
    ],
)
def test_a_bad_result_file_is_one_error_naming_file_field_and_fix(tmp_path, reader, content, words):
    path = tmp_path / "result.nc"
    if content == "folder":
        path.mkdir()
    elif content == "text":
        path.write_text("this is not NetCDF\n")
    elif content == "other-netcdf":
        xr.Dataset({"a": ("x", np.arange(3.0))}).to_netcdf(path)
    with pytest.raises(CaseError) as err:
        READERS[reader](path)
    message = str(err.value)
    assert str(path) in message and "\n" not in message
    assert all(w in message for w in words), message


def test_a_field_the_output_variables_left_out_says_how_to_get_it(tmp_path):
    path = tmp_path / "result.nc"
    tiny_result(speed=True).to_netcdf(path)
    with pytest.raises(CaseError, match=r"\[output\] variables"):
        read_run(path)
    with pytest.raises(CaseError, match=r"lacks \['speed'\].*\[output\] variables"):
        read_result_file(path, need=(*RESULT_VARIABLES, "speed"))


def test_a_good_result_reads_in_every_reader(tmp_path):
    path = tmp_path / "result.nc"
    tiny_result().to_netcdf(path)
    assert float(read_result_checked(path)["h_max"][0]) == 1.0
    assert read_run(path).h.shape == (2, 1)
    area, threshold = read_footprint(path, None, threshold=0.5)
    assert threshold == 0.5 and area.area == pytest.approx(0.5)
