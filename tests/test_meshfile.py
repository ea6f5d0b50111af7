"""read_mesh / write_mesh: round trips, other formats, and the errors users meet."""

from __future__ import annotations

import dataclasses

import gmsh
import meshio
import numpy as np
import pytest

from unsgran.errors import MeshError
from unsgran.geometry import plane, structured_rectangle
from unsgran.io import meshfile
from unsgran.io.meshfile import read_mesh, write_mesh
from unsgran.mesh.raw import RawMesh

TRIANGLE = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
TWO_TRIANGLES = np.array([[0, 1, 2], [1, 3, 2]])


def assert_same_mesh(got: RawMesh, want: RawMesh) -> None:
    np.testing.assert_array_equal(got.nodes, want.nodes)
    np.testing.assert_array_equal(got.triangles, want.triangles)
    np.testing.assert_array_equal(got.boundary_edges, want.boundary_edges)
    np.testing.assert_array_equal(got.boundary_tags, want.boundary_tags)
    assert got.boundary_names == want.boundary_names
    assert got.node_data.keys() == want.node_data.keys()
    for name, values in want.node_data.items():
        np.testing.assert_array_equal(got.node_data[name], values)


def write_gmsh_square(path, version: float, binary: bool = False, recombine: bool = False):
    """A unit square meshed and saved by gmsh itself, with a named and an unnamed group."""
    gmsh.initialize(readConfigFiles=False, interruptible=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.occ.addRectangle(0, 0, 0, 1, 1)
        gmsh.model.occ.synchronize()
        gmsh.model.addPhysicalGroup(1, [1, 2], name="wall")
        gmsh.model.addPhysicalGroup(1, [3], tag=7)
        gmsh.model.addPhysicalGroup(2, [1], name="domain")
        gmsh.option.setNumber("Mesh.MeshSizeMax", 0.25)
        gmsh.option.setNumber("Mesh.RecombineAll", int(recombine))
        gmsh.model.mesh.generate(2)
        gmsh.option.setNumber("Mesh.MshFileVersion", version)
        gmsh.option.setNumber("Mesh.Binary", int(binary))
        gmsh.write(str(path))
    finally:
        gmsh.finalize()
    return path


# --- round trips -----------------------------------------------------------------------


def test_round_trip_of_a_gmsh_bump_plane(tmp_path) -> None:
    raw = plane("II", size=0.05, obelisk="bump")
    path = write_mesh(raw, tmp_path / "plane.msh")
    assert path == tmp_path / "plane.msh"
    assert path.read_bytes().startswith(b"$MeshFormat\n4.1 1 8\n")
    assert_same_mesh(read_mesh(path), raw)
    assert read_mesh(path).source == str(path)


def test_round_trip_keeps_empty_groups_and_several_fields(tmp_path) -> None:
    raw = structured_rectangle(5, 3, 1.0, 0.6, pattern="crossed", z=lambda x, y: x * y)
    raw.boundary_names = (*raw.boundary_names, "unused")
    raw.node_data = {"bed_offset": raw.nodes[:, 0] ** 2, "erodible depth": np.ones(len(raw.nodes))}
    assert_same_mesh(read_mesh(write_mesh(raw, tmp_path / "rect.msh")), raw)


def test_written_file_opens_in_gmsh(tmp_path) -> None:
    raw = plane("I", size=0.1, obelisk="hole")
    raw.node_data["bed_offset"] = np.linspace(0.0, 1.0, len(raw.nodes))
    path = write_mesh(raw, tmp_path / "hole.msh")
    gmsh.initialize(readConfigFiles=False, interruptible=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.open(str(path))
        groups = gmsh.model.getPhysicalGroups()
        names = {gmsh.model.getPhysicalName(dim, tag) for dim, tag in groups}
        assert names == {"upslope", "downslope", "side", "obelisk", "domain"}
        assert len(gmsh.model.mesh.getNodes()[0]) == len(raw.nodes)
        assert len(gmsh.view.getTags()) == len(raw.node_data)  # bed_offset, s as $NodeData
    finally:
        gmsh.finalize()


def test_write_is_atomic(tmp_path, monkeypatch) -> None:
    raw = structured_rectangle(2, 2, 1.0, 1.0)
    path = write_mesh(raw, tmp_path / "mesh.msh")
    before = path.read_bytes()

    def crash_half_way(filename, mesh, **kwargs):
        with open(filename, "wb") as f:
            f.write(b"$MeshFormat\n")
        raise OSError("disk full")

    monkeypatch.setattr(meshfile.meshio, "write", crash_half_way)
    with pytest.raises(MeshError, match="disk full"):
        write_mesh(structured_rectangle(3, 3, 1.0, 1.0), path)
    assert path.read_bytes() == before  # the old file is intact ...
    assert [p.name for p in tmp_path.iterdir()] == ["mesh.msh"]  # ... and no temp file left


def test_write_rejects_what_it_cannot_write(tmp_path) -> None:
    raw = structured_rectangle(2, 2, 1.0, 1.0)
    with pytest.raises(MeshError, match=r"\.msh"):
        write_mesh(raw, tmp_path / "mesh.vtu")
    with pytest.raises(MeshError, match="does not exist"):
        write_mesh(raw, tmp_path / "no" / "mesh.msh")
    with pytest.raises(MeshError, match="bed_offset"):
        write_mesh(dataclasses.replace(raw, node_data={"bed_offset": np.zeros(3)}), tmp_path / "a.msh")
    with pytest.raises(MeshError, match="domain"):
        write_mesh(dataclasses.replace(raw, boundary_names=("domain", "b", "c", "d")), tmp_path / "a.msh")


# --- reading other files ---------------------------------------------------------------


@pytest.mark.parametrize("version, binary", [(2.2, False), (4.1, False), (4.1, True)])
def test_reads_files_gmsh_wrote(tmp_path, version, binary) -> None:
    raw = read_mesh(write_gmsh_square(tmp_path / "square.msh", version, binary))
    assert raw.boundary_names == ("wall", "7")  # unnamed group: its tag number
    wall, seven = np.bincount(raw.boundary_tags)
    assert wall == 2 * seven > 0  # two sides and one side of the square
    np.testing.assert_array_equal(raw.nodes[:, 2], 0.0)
    assert raw.nodes.dtype == np.float64 and raw.triangles.dtype == np.int64
    assert raw.triangles.shape[1] == 3 and raw.triangles.max() < len(raw.nodes)


def test_two_dimensional_nodes_get_z_zero(tmp_path) -> None:
    path = tmp_path / "flat.mesh"  # medit keeps 2-D points 2-D
    meshio.write(path, meshio.Mesh(TRIANGLE, [("triangle", TWO_TRIANGLES)]))
    assert meshio.read(path).points.shape == (4, 2)
    raw = read_mesh(path)
    np.testing.assert_array_equal(raw.nodes, np.column_stack([TRIANGLE, np.zeros(4)]))


def test_formats_without_groups_give_empty_boundaries_and_keep_node_data(tmp_path) -> None:
    # An unused and a duplicated node: read as they are, validation happens elsewhere.
    points = np.vstack([np.column_stack([TRIANGLE, np.zeros(4)]), [[5.0, 5.0, 0.0], [1.0, 0.0, 0.0]]])
    point_data = {"bed_offset": np.arange(6.0), "velocity": np.zeros((6, 3))}
    path = tmp_path / "mesh.vtu"
    mesh = meshio.Mesh(points, [("line", [[0, 1]]), ("triangle", TWO_TRIANGLES)], point_data=point_data)
    meshio.write(path, mesh)
    raw = read_mesh(path)
    assert raw.nodes.shape == (6, 3)
    assert raw.boundary_edges.shape == (0, 2) and raw.boundary_tags.shape == (0,)
    assert raw.boundary_names == ()
    assert list(raw.node_data) == ["bed_offset"]
    np.testing.assert_array_equal(raw.node_data["bed_offset"], np.arange(6.0))
    assert raw.node_data["bed_offset"].dtype == np.float64


def test_quads_are_an_error_that_says_triangulate(tmp_path) -> None:
    path = write_gmsh_square(tmp_path / "quads.msh", 4.1, recombine=True)
    with pytest.raises(MeshError, match="(?i)triangulate") as err:
        read_mesh(path)
    assert str(path) in str(err.value) and "quad" in str(err.value)


def test_no_triangles_is_an_error(tmp_path) -> None:
    path = tmp_path / "lines.vtu"
    meshio.write(path, meshio.Mesh(np.zeros((2, 3)), [("line", [[0, 1]])]))
    with pytest.raises(MeshError, match="no triangle"):
        read_mesh(path)


def test_missing_file_names_the_path(tmp_path) -> None:
    path = tmp_path / "nowhere.msh"
    with pytest.raises(MeshError, match="not found") as err:
        read_mesh(path)
    assert str(path) in str(err.value)


def test_unreadable_file_is_a_mesh_error_not_an_exit(tmp_path) -> None:
    # meshio.read calls sys.exit(1) for a .msh it cannot parse.
    path = tmp_path / "garbage.msh"
    path.write_text("this is not a mesh\n")
    with pytest.raises(MeshError, match="Couldn't read") as err:
        read_mesh(path)
    assert str(path) in str(err.value)
    path = tmp_path / "mesh.unknown"
    path.write_text("?")
    with pytest.raises(MeshError, match="deduce file format"):
        read_mesh(path)
