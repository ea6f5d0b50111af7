"""Mesh validation: every class of broken mesh is refused by ``build_mesh`` with a
MeshError that names the problem and the offending cells or nodes (DESIGN.md 1: "clear
errors for bad input").

Each test starts from a small valid structured mesh (checked to build cleanly in
``test_base_mesh_is_valid``), breaks exactly one thing, and checks the message.
"""

from __future__ import annotations

import dataclasses
import re

import numpy as np
import pytest

from unsgran.errors import MeshError
from unsgran.geometry import structured_rectangle
from unsgran.mesh import UNTAGGED_GROUP, RawMesh, build_mesh
from unsgran.physics.model import Model, SavageHutter
from unsgran.solver import Numerics, Simulation


def base() -> RawMesh:
    """4 x 3 quads on [0, 4] x [0, 3], 24 CCW triangles, groups west/east/south/north."""
    return structured_rectangle(4, 3, 4.0, 3.0)


def copy(raw: RawMesh, **changes) -> RawMesh:
    fields = {
        "nodes": raw.nodes.copy(),
        "triangles": raw.triangles.copy(),
        "boundary_edges": raw.boundary_edges.copy(),
        "boundary_tags": raw.boundary_tags.copy(),
    }
    fields.update(changes)
    return dataclasses.replace(raw, **fields)


def ids_in(message: str) -> set[int]:
    """All integers listed inside square brackets of a message, e.g. 'cells [3, 7]'."""
    found = set()
    for group in re.findall(r"\[([^\]]*)\]", message):
        found.update(int(tok) for tok in re.findall(r"-?\d+(?![.\d])", group))
    return found


def south_edge(raw: RawMesh) -> tuple[int, int]:
    """One south boundary edge (a, b) as it runs in its triangle (domain on the left)."""
    south = raw.boundary_names.index("south")
    a, b = raw.boundary_edges[raw.boundary_tags == south][1]
    return int(a), int(b)


def test_base_mesh_is_valid():
    mesh = build_mesh(base())
    assert mesh.n_cell == 24
    assert mesh.group_names == ("west", "east", "south", "north")


def test_centroids_are_the_node_means_of_each_cell():
    """The centroids computed on access, of all cells and of one, are the means of each
    triangle's three nodes, bit for bit the same either way."""
    mesh = build_mesh(base(), reorder=True)
    centroids = mesh.cell_centroid
    np.testing.assert_allclose(centroids, mesh.nodes[mesh.triangles].mean(axis=1), rtol=0, atol=1e-15)
    for c in range(mesh.n_cell):
        assert np.array_equal(mesh.centroid_of(c), centroids[c])


def test_repeated_node_in_a_triangle():
    raw = base()
    tri = raw.triangles.copy()
    tri[5, 2] = tri[5, 0]
    with pytest.raises(MeshError, match="degenerate") as err:
        build_mesh(copy(raw, triangles=tri))
    assert "repeat a node" in str(err.value)
    assert 5 in ids_in(str(err.value))


def test_zero_area_triangle_with_collinear_nodes():
    """Triangle 1 has three distinct but collinear nodes; it touches triangle 0 in node 1."""
    nodes = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [2, 0, 0], [3, 0, 0]], float)
    raw = RawMesh(
        nodes=nodes,
        triangles=np.array([[0, 1, 2], [1, 3, 4]]),
        boundary_edges=np.empty((0, 2), np.int64),
        boundary_tags=np.empty(0, np.int64),
        boundary_names=(),
    )
    with pytest.raises(MeshError, match="zero-area") as err:
        build_mesh(raw)
    assert ids_in(str(err.value)) == {1}


def test_inconsistently_oriented_triangle():
    raw = base()
    tri = raw.triangles.copy()
    tri[7] = tri[7, ::-1]
    with pytest.raises(MeshError, match="oriented inconsistently") as err:
        build_mesh(copy(raw, triangles=tri))
    assert 7 in ids_in(str(err.value))


def test_non_manifold_edge():
    """A third triangle on an interior edge (a fin sticking up out of the surface)."""
    raw = base()
    a, b = (int(n) for n in raw.triangles[5, :2])  # edge of cells 5 and a neighbour
    apex = raw.nodes[[a, b]].mean(axis=0) + [0.0, 0.1, 0.5]
    nodes = np.vstack([raw.nodes, apex])
    tri = np.vstack([raw.triangles, [a, b, len(raw.nodes)]])
    with pytest.raises(MeshError, match="non-manifold") as err:
        build_mesh(copy(raw, nodes=nodes, triangles=tri))
    message = str(err.value)
    assert f"({min(a, b)}, {max(a, b)})" in message
    assert {5, 24} <= ids_in(message)


def test_duplicate_nodes():
    """Two triangles that should share an edge but each have their own copy of its nodes."""
    nodes = np.array(
        [[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float
    )  # node 3 == node 1, node 5 == node 2
    raw = RawMesh(
        nodes=nodes,
        triangles=np.array([[0, 1, 2], [3, 4, 5]]),
        boundary_edges=np.empty((0, 2), np.int64),
        boundary_tags=np.empty(0, np.int64),
        boundary_names=(),
    )
    with pytest.raises(MeshError, match="more than one node") as err:
        build_mesh(raw)
    message = str(err.value)
    assert "merge duplicate nodes" in message
    assert ids_in(message) & {1, 2, 3, 5}


def test_unused_node():
    raw = base()
    nodes = np.vstack([raw.nodes, [10.0, 10.0, 0.0]])
    with pytest.raises(MeshError, match="belong to no triangle") as err:
        build_mesh(copy(raw, nodes=nodes))
    assert ids_in(str(err.value)) == {len(raw.nodes)}


def test_nan_coordinate():
    raw = base()
    nodes = raw.nodes.copy()
    nodes[6, 2] = np.nan
    with pytest.raises(MeshError, match="NaN") as err:
        build_mesh(copy(raw, nodes=nodes))
    assert ids_in(str(err.value)) == {6}


def test_node_index_out_of_range():
    raw = base()
    tri = raw.triangles.copy()
    tri[3, 1] = len(raw.nodes) + 5
    with pytest.raises(MeshError, match="outside") as err:
        build_mesh(copy(raw, triangles=tri))
    assert 3 in ids_in(str(err.value))


@pytest.mark.parametrize(
    "apex_offset",
    [
        pytest.param((0.0, 0.0, 1.0), id="vertical"),
        pytest.param((0.0, 0.4, 0.6), id="folded-downwards"),
    ],
)
def test_vertical_or_downward_cell(apex_offset):
    """A triangle stood up on (or folded back over) a south boundary edge: consistently
    oriented (it runs b -> a), but its normal is horizontal or points down."""
    raw = base()
    a, b = south_edge(raw)
    apex = raw.nodes[[a, b]].mean(axis=0) + apex_offset
    nodes = np.vstack([raw.nodes, apex])
    tri = np.vstack([raw.triangles, [b, a, len(raw.nodes)]])
    with pytest.raises(MeshError, match="vertical or face downwards") as err:
        build_mesh(copy(raw, nodes=nodes, triangles=tri))
    assert ids_in(str(err.value)) >= {len(raw.triangles)}


def test_boundary_edges_without_group():
    """The north side's segments are dropped from the tagged boundary, its name kept."""
    raw = base()
    north = raw.boundary_names.index("north")
    keep = raw.boundary_tags != north
    with pytest.raises(MeshError, match="belong to no boundary group") as err:
        build_mesh(copy(raw, boundary_edges=raw.boundary_edges[keep], boundary_tags=raw.boundary_tags[keep]))
    message = str(err.value)
    assert f"{np.count_nonzero(~keep)} boundary edges" in message
    first_pair = [int(n) for n in re.search(r"nodes \[(\d+), (\d+)\]", message).groups()]
    assert np.allclose(raw.nodes[first_pair, 1], 3.0)  # the named edge is on the north side


def test_mesh_without_groups_gets_one_boundary_group_and_runs():
    """No groups at all: every boundary edge is in the single wall group UNTAGGED_GROUP,
    and a dam break in the closed box conserves volume to round-off."""
    raw = base()
    raw = copy(raw, boundary_edges=np.empty((0, 2), np.int64), boundary_tags=np.empty(0, np.int64))
    raw = dataclasses.replace(raw, boundary_names=())
    mesh = build_mesh(raw)
    assert mesh.group_names == (UNTAGGED_GROUP,)
    assert np.count_nonzero(mesh.edge_group == 0) == 2 * (4 + 3)
    assert np.all(mesh.edge_group[mesh.topology.boundary_edges] == 0)
    sim = Simulation(mesh, Model(SavageHutter(0.0, 0.0)), Numerics(), boundaries={})
    sim.set_state(np.where(mesh.cell_centroid[:, 0] < 2.0, 0.1, 0.0))
    v0 = sim.volume()
    rec = sim.run(np.array([0.5, 1.0]))
    assert sim.steps >= 3
    assert abs(rec.volume[-1] - v0) <= 1e-12 * v0
    assert np.ptp(rec.h[-1]) < 0.1  # it did move
