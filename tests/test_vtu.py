"""The VTU frame writer (unsgran.io.vtu): what VTK and meshio read back is what was written."""

from __future__ import annotations

import base64
import re

import meshio
import numpy as np
import pytest

import unsgran.io.vtu as vtu
from unsgran.geometry import structured_rectangle
from unsgran.io.vtu import VtuFrames, encode


def small_mesh(nx: int = 40, ny: int = 30):
    """A structured triangulation of a bent 4 m x 3 m rectangle: (nodes, triangles)."""
    raw = structured_rectangle(nx, ny, 4.0, 3.0, z=lambda x, y: 0.3 * x + 0.01 * y**2)
    return raw.nodes, raw.triangles


def frames_and_fields(seed: int = 3):
    nodes, tri = small_mesh()  # 2400 cells: the (n, 3) velocities span two 32 KiB blocks
    rng = np.random.default_rng(seed)
    n = len(tri)
    static_cell = {"h_max": rng.random(n), "speed_max": rng.random(n)}
    frames = VtuFrames(
        nodes,
        tri,
        {"bed_elevation": nodes[:, 2].copy()},
        static_cell,
        ["h", "h_max", "speed_max", "velocity"],
    )
    per_frame = [
        {"h": rng.random(n) * (rng.random(n) < 0.3), "velocity": rng.normal(size=(n, 3))} for _ in range(2)
    ]
    return nodes, tri, frames, static_cell, per_frame


def test_vtk_reads_every_array_back_bit_for_bit(tmp_path):
    vtk = pytest.importorskip("vtk")
    from vtk.util.numpy_support import vtk_to_numpy

    nodes, tri, frames, static_cell, per_frame = frames_and_fields()
    for k, fields in enumerate(per_frame):
        path = frames.write(tmp_path / f"f{k}.vtu", fields)
        reader = vtk.vtkXMLUnstructuredGridReader()
        reader.SetFileName(str(path))
        reader.Update()
        grid = reader.GetOutput()
        assert grid.GetNumberOfPoints() == len(nodes) and grid.GetNumberOfCells() == len(tri)
        assert np.array_equal(vtk_to_numpy(grid.GetPoints().GetData()), nodes)
        assert np.array_equal(vtk_to_numpy(grid.GetCells().GetConnectivityArray()).reshape(-1, 3), tri)
        assert set(vtk_to_numpy(grid.GetCellTypesArray())) == {5}  # VTK_TRIANGLE
        cells = grid.GetCellData()
        names = [cells.GetArrayName(i) for i in range(cells.GetNumberOfArrays())]
        assert names == ["h", "h_max", "speed_max", "velocity"]
        for name, want in {**static_cell, **fields}.items():
            assert np.array_equal(vtk_to_numpy(cells.GetArray(name)), want), name
        assert np.array_equal(vtk_to_numpy(grid.GetPointData().GetArray("bed_elevation")), nodes[:, 2])


def test_meshio_reads_what_its_own_writer_would_have_written(tmp_path):
    nodes, tri, frames, static_cell, per_frame = frames_and_fields()
    ours = meshio.read(frames.write(tmp_path / "ours.vtu", per_frame[0]))
    cell_data = {
        k: [v]
        for k, v in {"h": per_frame[0]["h"], **static_cell, "velocity": per_frame[0]["velocity"]}.items()
    }
    mesh = meshio.Mesh(
        nodes, [("triangle", tri)], point_data={"bed_elevation": nodes[:, 2]}, cell_data=cell_data
    )
    meshio.write(tmp_path / "theirs.vtu", mesh)
    theirs = meshio.read(tmp_path / "theirs.vtu")
    assert np.array_equal(ours.points, theirs.points)
    assert np.array_equal(ours.cells[0].data, theirs.cells[0].data) and ours.cells[0].type == "triangle"
    assert ours.cell_data.keys() == theirs.cell_data.keys()
    for name in theirs.cell_data:
        assert np.array_equal(ours.cell_data[name][0], theirs.cell_data[name][0]), name
    assert np.array_equal(ours.point_data["bed_elevation"], theirs.point_data["bed_elevation"])


def test_a_frame_encodes_only_its_own_arrays(tmp_path, monkeypatch):
    """The mesh and the static fields are compressed once, not once per frame."""

    *_, frames, _, per_frame = frames_and_fields()
    calls = []
    real = vtu.encode
    monkeypatch.setattr(vtu, "encode", lambda data, level: calls.append(level) or real(data, level))
    texts = [frames.write(tmp_path / f"f{k}.vtu", fields).read_text() for k, fields in enumerate(per_frame)]
    assert calls == [vtu.FRAME_LEVEL] * 4  # h and velocity, twice

    def array(text, name):
        return re.search(rf'<DataArray[^>]*Name="{name}"[^>]*>([^<]*)<', text).group(1)

    for name in ("Points", "connectivity", "h_max", "bed_elevation"):
        assert array(texts[0], name) == array(texts[1], name)
    assert array(texts[0], "h") != array(texts[1], "h")


def test_a_field_of_the_wrong_size_or_name_is_refused(tmp_path):
    nodes, tri, frames, _, per_frame = frames_and_fields()
    with pytest.raises(ValueError, match="cell field h has 5 rows for 2400 cells"):
        frames.write(tmp_path / "bad.vtu", {"h": np.zeros(5)})
    with pytest.raises(ValueError, match=r"\['speed'\] are not per-frame fields"):
        frames.write(tmp_path / "bad.vtu", {"speed": np.zeros(len(tri))})
    with pytest.raises(ValueError, match=r"\['h_max'\] are not per-frame fields"):
        frames.write(tmp_path / "bad.vtu", {"h_max": np.zeros(len(tri))})
    assert not (tmp_path / "bad.vtu").exists() and not list(tmp_path.iterdir())


def test_empty_array_encodes_to_a_header_without_blocks():
    header = np.frombuffer(base64.b64decode(encode(np.zeros(0), 1)), dtype="<u4")
    assert list(header) == [0, 32768, 0]
