"""Edge topology of a triangle mesh and the checks that make it safe to solve on.

Everything here is plain numpy on index arrays; geometry (areas, frames) lives in
:mod:`unsgran.mesh.geometry`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from unsgran.errors import MeshError

# Local edge k of a triangle joins local nodes EDGE_LOCAL_NODES[k].
EDGE_LOCAL_NODES = np.array([[0, 1], [1, 2], [2, 0]])

#: dtype of every node, cell and edge index the mesh and the solver hold: 4 bytes instead
#: of 8 per index (about 70 B per triangle over the mesh's and the solver's connectivity).
#: Arithmetic on indices (keys such as lo * n_node + hi) must be done in int64.
INDEX = np.int32
INDEX_MAX = np.iinfo(INDEX).max


def as_index(a: np.ndarray, what: str, source: str) -> np.ndarray:
    """``a`` as a C-contiguous :data:`INDEX` array; raises if an entry does not fit."""
    a = np.asarray(a)
    if a.size and max(int(a.max()), -int(a.min())) > INDEX_MAX:
        raise MeshError(
            f"{source}: {what} exceed {INDEX_MAX:,}, the largest index unsgran holds; "
            "split the domain into smaller meshes"
        )
    return np.ascontiguousarray(a, dtype=INDEX)


@dataclass(frozen=True)
class Topology:
    """Edges of a triangle mesh.

    edge_nodes : (n_edge, 2) node pair of each edge, in the direction it runs in
        ``edge_cells[:, 0]`` (counter-clockwise around the left cell).
    edge_cells : (n_edge, 2) left and right cell; right is -1 on the boundary.
    cell_edges : (n_cell, 3) edge of each local edge k (nodes k, k+1).
    cell_edge_side : (n_cell, 3) 0 if the cell is the edge's left cell, 1 if right (int8).

    The index arrays are :data:`INDEX` (int32).
    """

    edge_nodes: np.ndarray
    edge_cells: np.ndarray
    cell_edges: np.ndarray
    cell_edge_side: np.ndarray

    @property
    def n_edge(self) -> int:
        return len(self.edge_nodes)

    @property
    def boundary_edges(self) -> np.ndarray:
        """Indices of the edges with a single cell."""
        return np.flatnonzero(self.edge_cells[:, 1] < 0)


def cell_neighbours(cell_edges: np.ndarray, cell_edge_side: np.ndarray, edge_cells: np.ndarray) -> np.ndarray:
    """(n_cell, 3) the cell across each local edge of each cell, -1 across a boundary edge
    (whose cell is its left one), in the numbering of the arrays given (the mesh's or the
    solver's)."""
    return edge_cells[cell_edges, 1 - cell_edge_side]


def build_topology(triangles: np.ndarray, n_node: int, source: str = "<memory>") -> Topology:
    """Edges, edge-to-cell and cell-to-edge maps; raises on non-manifold or mis-oriented meshes.

    Computed in int64, returned as :data:`INDEX` arrays."""
    tri = np.ascontiguousarray(triangles, dtype=np.int64)
    n_cell = len(tri)
    half = tri[:, EDGE_LOCAL_NODES].reshape(-1, 2)  # half-edge k of cell c at row 3c+k
    lo = np.minimum(half[:, 0], half[:, 1])
    hi = np.maximum(half[:, 0], half[:, 1])
    key = lo * np.int64(n_node) + hi
    order = np.argsort(key, kind="stable")
    sorted_key = key[order]
    starts = np.flatnonzero(np.r_[True, sorted_key[1:] != sorted_key[:-1]])
    counts = np.diff(np.r_[starts, len(key)])

    if (bad := np.flatnonzero(counts > 2)).size:
        pairs = [(int(lo[order[starts[i]]]), int(hi[order[starts[i]]])) for i in bad[:5]]
        cells = sorted({int(order[j] // 3) for i in bad[:5] for j in range(starts[i], starts[i] + counts[i])})
        raise MeshError(
            f"{source}: {bad.size} non-manifold edges (shared by more than two triangles), "
            f"first node pairs {pairs}, cells {cells[:10]}; every edge may border at most two "
            "triangles — remove overlapping or T-junction triangles in the mesher"
        )

    first = order[starts]  # half-edge that defines each edge (its cell is the left cell)
    second = np.where(counts == 2, order[np.minimum(starts + 1, len(order) - 1)], -1)
    interior = second >= 0
    # In a consistently oriented mesh the two half-edges of an interior edge run opposite ways.
    same_way = interior & (half[first, 0] == half[np.where(interior, second, 0), 0])
    if (bad := np.flatnonzero(same_way)).size:
        cells = sorted({int(first[i] // 3) for i in bad[:5]} | {int(second[i] // 3) for i in bad[:5]})
        raise MeshError(
            f"{source}: {bad.size} edges whose two triangles are oriented inconsistently "
            f"(one clockwise, one counter-clockwise), cells {cells[:10]}; reorient the "
            "triangles so that all run counter-clockwise seen from above"
        )

    n_edge = len(starts)
    edge_nodes = half[first]
    edge_cells = np.full((n_edge, 2), -1, dtype=np.int64)
    edge_cells[:, 0] = first // 3
    edge_cells[interior, 1] = second[interior] // 3

    cell_edges = np.empty(3 * n_cell, dtype=np.int64)
    cell_edge_side = np.empty(3 * n_cell, dtype=np.int8)
    edge_ids = np.arange(n_edge)
    cell_edges[first] = edge_ids
    cell_edge_side[first] = 0
    cell_edges[second[interior]] = edge_ids[interior]
    cell_edge_side[second[interior]] = 1
    return Topology(
        edge_nodes=as_index(edge_nodes, "node indices", source),
        edge_cells=as_index(edge_cells, "cell indices", source),
        cell_edges=as_index(cell_edges.reshape(n_cell, 3), "edge indices", source),
        cell_edge_side=cell_edge_side.reshape(n_cell, 3),
    )


def check_indices(triangles: np.ndarray, n_node: int, source: str) -> None:
    """Raise if triangles index outside the node array or repeat a node."""
    if triangles.ndim != 2 or triangles.shape[1] != 3 or len(triangles) == 0:
        raise MeshError(f"{source}: expected an (n, 3) array of triangles, got shape {triangles.shape}")
    if triangles.min() < 0 or triangles.max() >= n_node:
        bad = np.flatnonzero((triangles < 0).any(1) | (triangles >= n_node).any(1))
        raise MeshError(f"{source}: triangles {bad[:10].tolist()} reference nodes outside 0..{n_node - 1}")
    rep = (
        (triangles[:, 0] == triangles[:, 1])
        | (triangles[:, 1] == triangles[:, 2])
        | (triangles[:, 2] == triangles[:, 0])
    )
    if (bad := np.flatnonzero(rep)).size:
        raise MeshError(
            f"{source}: {bad.size} degenerate triangles that repeat a node, "
            f"cells {bad[:10].tolist()}; "
            "remove them in the mesher"
        )


def check_nodes(nodes: np.ndarray, triangles: np.ndarray, source: str) -> None:
    """Raise on unused nodes and on distinct nodes at the same position."""
    used = np.zeros(len(nodes), dtype=bool)
    used[triangles.ravel()] = True
    if (bad := np.flatnonzero(~used)).size:
        raise MeshError(
            f"{source}: {bad.size} nodes belong to no triangle, first ids {bad[:10].tolist()}; "
            "remove unused nodes (meshio: mesh.remove_orphaned_nodes())"
        )
    scale = float(np.ptp(nodes, axis=0).max()) or 1.0
    rounded = np.round(nodes / (1e-9 * scale)).astype(np.int64)
    _, first, counts = np.unique(rounded, axis=0, return_index=True, return_counts=True)
    if (dup := np.flatnonzero(counts > 1)).size:
        ids = first[dup[:5]].tolist()
        raise MeshError(
            f"{source}: {dup.size} positions carry more than one node (first at node ids {ids}, "
            f"e.g. {nodes[ids[0]].tolist()}); merge duplicate nodes (gmsh: Coherence / "
            "Geometry.Tolerance) so that neighbouring triangles share them"
        )
