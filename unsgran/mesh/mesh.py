"""The validated solver mesh: topology + geometry as flat, C-contiguous arrays."""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from unsgran.errors import MeshError
from unsgran.mesh import geometry as geo
from unsgran.mesh import ordering
from unsgran.mesh.raw import RawMesh
from unsgran.mesh.topology import INDEX, Topology, as_index, build_topology, check_indices, check_nodes

UNTAGGED_GROUP = "boundary"  # name of the single group of a mesh that has no boundary groups


class EdgeGeometry(NamedTuple):
    """Geometry of every edge (see :func:`unsgran.mesh.geometry.edge_geometry`).

    length (n_edge,) [m]; midpoint (n_edge, 3) [m]; nu_left, nu_right (n_edge, 2) frame
    components of the left -> right in-plane normal in each side's cell; dist_left,
    dist_right (n_edge,) [m] normal distances from the centroids to the edge.
    """

    length: np.ndarray
    midpoint: np.ndarray
    nu_left: np.ndarray
    nu_right: np.ndarray
    dist_left: np.ndarray
    dist_right: np.ndarray


@dataclass(frozen=True)
class Mesh:
    """A triangulated surface ready for the solver. Lengths [m], areas [m^2].

    Cell arrays have one row per triangle, edge arrays one row per edge (see
    :mod:`unsgran.mesh.geometry` for the frame conventions). ``edge_group`` is -1 on
    interior edges and otherwise an index into ``group_names``.

    The mesh keeps its nodes, topology and the cell arrays that outputs use at every
    output (area, tangent frame); the rest of the geometry (centroids, normals,
    perimeters, inradii, curvature, bed-offset fields, edge geometry) is computed from
    the nodes on each access by the same functions as always, so it is bit for bit what
    the solver uses but held only by the :class:`unsgran.solver.Simulation`'s packed
    copies. Keep the result when you need it repeatedly; use :meth:`edge_geometry` for
    several edge arrays at once.

    Numbering: the solver's cells and nodes may be renumbered for memory locality
    (``build_mesh(reorder=True)``). ``file_cell[c]`` is the mesh file's id of solver cell
    ``c`` and ``file_node[n]`` that of solver node ``n`` (both ``arange`` in file order).
    Everything a user sees (result.nc, checkpoints, messages naming cells) is in the
    file's numbering: :meth:`cells_in_file_order`, :meth:`nodes_in_file_order` and
    :meth:`cells_in_solver_order` convert at those edges, never in the time loop.
    """

    source: str
    nodes: np.ndarray
    triangles: np.ndarray
    topology: Topology
    cell_area: np.ndarray
    cell_t1: np.ndarray
    cell_t2: np.ndarray
    node_bed_offset: np.ndarray
    edge_group: np.ndarray
    group_names: tuple[str, ...]
    node_data: dict[str, np.ndarray]
    file_cell: np.ndarray
    file_node: np.ndarray

    @property
    def n_cell(self) -> int:
        return len(self.triangles)

    @property
    def n_node(self) -> int:
        return len(self.nodes)

    @property
    def edge_cells(self) -> np.ndarray:
        return self.topology.edge_cells

    # -- the mesh file's numbering ------------------------------------------------------
    @property
    def renumbered(self) -> bool:
        """Whether the solver's numbering differs from the mesh file's."""
        n_cell, n_node = np.arange(self.n_cell), np.arange(self.n_node)
        return not (np.array_equal(self.file_cell, n_cell) and np.array_equal(self.file_node, n_node))

    def cells_in_file_order(self, values: np.ndarray, axis: int = 0) -> np.ndarray:
        """``values`` (one entry per solver cell along ``axis``) in the mesh file's cell order."""
        return np.take(np.asarray(values), _inverse(self.file_cell), axis=axis)

    def cells_in_solver_order(self, values: np.ndarray, axis: int = 0) -> np.ndarray:
        """``values`` (one entry per cell of the mesh file along ``axis``) in the solver's order."""
        return np.take(np.asarray(values), self.file_cell, axis=axis)

    def nodes_in_file_order(self, values: np.ndarray, axis: int = 0) -> np.ndarray:
        """``values`` (one entry per solver node along ``axis``) in the mesh file's node order."""
        return np.take(np.asarray(values), _inverse(self.file_node), axis=axis)

    @property
    def file_triangles(self) -> np.ndarray:
        """(n_cell, 3) the triangles as the mesh file numbers them: file node ids, in file
        cell order (counter-clockwise seen from above, as the solver holds them)."""
        return self.cells_in_file_order(self.file_node[self.triangles])

    # -- geometry computed on access ----------------------------------------------------
    @property
    def cell_centroid(self) -> np.ndarray:
        """(n_cell, 3) centroid of each cell [m] (as :func:`unsgran.mesh.geometry.cell_frames`)."""
        return geo.cell_centroids(self.nodes, self.triangles)

    def centroid_of(self, c: int) -> np.ndarray:
        """(3,) centroid of solver cell ``c`` [m], that of :attr:`cell_centroid` without
        computing every cell's (messages name a few cells)."""
        return geo.cell_centroids(self.nodes, self.triangles[c : c + 1])[0]

    @property
    def cell_normal(self) -> np.ndarray:
        """(n_cell, 3) unit normal of each cell, pointing away from the ground."""
        return geo.cell_frames(self.nodes, self.triangles, self.source)[2]

    def edge_geometry(self, normal: np.ndarray | None = None) -> EdgeGeometry:
        """Length, midpoint, side normals and centroid distances of every edge (``normal``:
        :attr:`cell_normal`, if the caller has it)."""
        normal = self.cell_normal if normal is None else normal
        topo, centroid, t1, t2 = self.topology, self.cell_centroid, self.cell_t1, self.cell_t2
        return EdgeGeometry(
            *geo.edge_geometry(self.nodes, topo.edge_nodes, topo.edge_cells, centroid, normal, t1, t2)
        )

    @property
    def edge_length(self) -> np.ndarray:
        """(n_edge,) length of each edge [m]."""
        return self.edge_geometry().length

    @property
    def edge_midpoint(self) -> np.ndarray:
        """(n_edge, 3) midpoint of each edge [m]."""
        return self.edge_geometry().midpoint

    @property
    def edge_nu_left(self) -> np.ndarray:
        """(n_edge, 2) left -> right normal in the left cell's frame."""
        return self.edge_geometry().nu_left

    @property
    def edge_nu_right(self) -> np.ndarray:
        """(n_edge, 2) left -> right normal in the right cell's frame (0 on the boundary)."""
        return self.edge_geometry().nu_right

    @property
    def edge_dist_left(self) -> np.ndarray:
        """(n_edge,) normal distance [m] from the left centroid to the edge."""
        return self.edge_geometry().dist_left

    @property
    def edge_dist_right(self) -> np.ndarray:
        """(n_edge,) normal distance [m] from the edge to the right centroid (mirrored on the boundary)."""
        return self.edge_geometry().dist_right

    @property
    def cell_perimeter(self) -> np.ndarray:
        """(n_cell,) perimeter of each cell [m]."""
        return geo.cell_perimeters(self.edge_length, self.topology.cell_edges)

    @property
    def cell_inradius(self) -> np.ndarray:
        """(n_cell,) inradius of each cell [m]."""
        return geo.inradii(self.cell_area, self.cell_perimeter)

    def curvature(self, normal: np.ndarray | None = None) -> np.ndarray:
        """(n_cell, 3) curvature tensor (K11, K12, K22) of each cell in its frame [1/m]
        (``normal``: :attr:`cell_normal`, if the caller has it)."""
        normal = self.cell_normal if normal is None else normal
        return geo.curvature_tensor(
            self.nodes, self.triangles, self.cell_centroid, normal, self.cell_t1, self.cell_t2, self.cell_area
        )

    @property
    def cell_curvature(self) -> np.ndarray:
        """(n_cell, 3) curvature tensor (K11, K12, K22) of each cell in its frame [1/m]."""
        return self.curvature()

    @property
    def cell_bed_offset(self) -> np.ndarray:
        """(n_cell,) bed offset at each centroid [m] (mean of its nodes')."""
        return self.node_bed_offset[self.triangles].mean(axis=1)

    @property
    def cell_bed_offset_grad(self) -> np.ndarray:
        """(n_cell, 2) gradient of the bed offset in each cell's frame [m/m]."""
        return geo.p1_gradients(
            self.nodes,
            self.triangles,
            self.cell_centroid,
            self.cell_t1,
            self.cell_t2,
            self.cell_area,
            self.node_bed_offset,
        )

    def edges_in_group(self, name: str) -> np.ndarray:
        """Edge indices of boundary group ``name``."""
        return np.flatnonzero(self.edge_group == self.group_names.index(name))

    def summary(self) -> str:
        angles = geo.min_angles_deg(self.nodes, self.triangles)
        inradius = self.cell_inradius
        return (
            f"{self.n_cell} triangles, {self.n_node} nodes, {self.topology.n_edge} edges; "
            f"area {self.cell_area.sum():.6g} m^2; min angle {angles.min():.1f} deg; "
            f"inradius {inradius.min():.3g}..{inradius.max():.3g} m; "
            f"boundary groups {list(self.group_names)}"
        )


#: Node coordinates beyond this magnitude [m] are refused (Earth's projected coordinates
#: stay below 1e8 m; larger values are a broken file, and they defeat the duplicate test).
MAX_COORDINATE = 1e9


def build_mesh(raw: RawMesh, reorder: bool = False) -> Mesh:
    """Validate a :class:`RawMesh` and compute everything the solver needs.

    With ``reorder`` nodes and cells are renumbered along a space-filling curve for memory
    locality (:mod:`unsgran.mesh.ordering`, about twice the throughput on large gmsh
    meshes); the mesh's arrays then follow that order and ``file_cell`` / ``file_node``
    map back to the file's ids. Case runs reorder by default (``[mesh] reorder``,
    :func:`unsgran.preparation.prepare`) and write every output in the file's numbering; this
    function leaves the numbering alone unless asked, so that a caller indexing the
    solver's arrays by the raw mesh's ids gets what it indexes. The positivity safeguard
    drains cells in index order, so results agree between numberings to round-off, not
    bit for bit.

    Raises :class:`MeshError` naming the offending cells, nodes or edges for:
    out-of-range or repeated node indices, unused or duplicate nodes, degenerate
    triangles, non-manifold edges, inconsistent orientation, cells facing downwards,
    and boundary edges that belong to no boundary group.
    """
    src = raw.source
    nodes = np.ascontiguousarray(raw.nodes, dtype=np.float64)
    if nodes.ndim != 2 or nodes.shape[1] not in (2, 3):
        raise MeshError(f"{src}: nodes must be an (n, 3) array of x, y, z, got shape {nodes.shape}")
    if nodes.shape[1] == 2:
        nodes = np.column_stack([nodes, np.zeros(len(nodes))])
    if not np.isfinite(nodes).all():
        bad = np.flatnonzero(~np.isfinite(nodes).all(1))
        raise MeshError(f"{src}: nodes {bad[:10].tolist()} have NaN or infinite coordinates")
    if (far := np.flatnonzero(np.abs(nodes).max(axis=1) > MAX_COORDINATE)).size:
        raise MeshError(
            f"{src}: {far.size} nodes lie more than {MAX_COORDINATE:g} m from the origin (first node "
            f"{int(far[0])} at {nodes[far[0]].tolist()}); no terrain is that large — fix the coordinates, "
            "or reproject the mesh to a projected CRS in metres"
        )
    tri = np.ascontiguousarray(raw.triangles, dtype=np.int64)
    check_indices(tri, len(nodes), src)
    check_nodes(nodes, tri, src)
    topo = build_topology(tri, len(nodes), src)

    area, centroid, normal, t1, t2 = geo.cell_frames(nodes, tri, src)
    if np.count_nonzero(normal[:, 2] < 0) > len(tri) // 2:
        # Consistently oriented but clockwise seen from above: flip every triangle once.
        tri = np.ascontiguousarray(tri[:, ::-1])
        topo = build_topology(tri, len(nodes), src)
        area, centroid, normal, t1, t2 = geo.cell_frames(nodes, tri, src)
    if (bad := np.flatnonzero(normal[:, 2] <= 1e-6)).size:
        raise MeshError(
            f"{src}: {bad.size} triangles are vertical or face downwards "
            f"(cells {bad[:10].tolist()}, first at {centroid[bad[0]].round(4).tolist()}); "
            "unsgran models flow over terrain seen "
            "from above — model cliffs and obstacles as holes (wall boundaries) or bed bumps"
        )
    file_node, file_cell = np.arange(len(nodes)), np.arange(len(tri))
    if reorder:  # after validation, so that errors name the file's own cell and node ids
        file_node, file_cell = ordering.hilbert_orders(nodes, tri)
        raw = ordering.renumbered(raw, nodes, tri, file_node, file_cell)
        nodes, tri = raw.nodes, raw.triangles
        topo = build_topology(tri, len(nodes), src)
        area, centroid, normal, t1, t2 = geo.cell_frames(nodes, tri, src)

    offset = np.ascontiguousarray(raw.node_data.get("bed_offset", np.zeros(len(nodes))), dtype=float)
    if offset.shape != (len(nodes),) or not np.isfinite(offset).all():
        raise MeshError(f"{src}: node data 'bed_offset' must be one finite value per node")
    edge_group, names = _boundary_groups(raw, topo, len(nodes), file_node)
    return Mesh(
        source=src,
        nodes=nodes,
        triangles=as_index(tri, "node indices", src),
        topology=topo,
        cell_area=area,
        cell_t1=t1,
        cell_t2=t2,
        node_bed_offset=offset,
        edge_group=edge_group,
        group_names=names,
        node_data={k: np.asarray(v, dtype=float) for k, v in raw.node_data.items()},
        file_cell=as_index(file_cell, "cell ids", src),
        file_node=as_index(file_node, "node ids", src),
    )


def _inverse(order: np.ndarray) -> np.ndarray:
    """The inverse of a permutation: ``_inverse(p)[p[i]] == i``."""
    inverse = np.empty_like(order)
    inverse[order] = np.arange(len(order), dtype=order.dtype)
    return inverse


def _boundary_groups(raw: RawMesh, topo: Topology, n_node: int, file_node: np.ndarray):
    """Group index of every edge (-1 interior) from the raw mesh's tagged segments
    (``file_node``: the file's id of each node, for the message)."""
    edge_group = np.full(topo.n_edge, -1, dtype=INDEX)
    boundary = topo.boundary_edges
    if len(raw.boundary_names) == 0 or len(raw.boundary_edges) == 0:
        edge_group[boundary] = 0
        return edge_group, (UNTAGGED_GROUP,)
    en = topo.edge_nodes[boundary].astype(np.int64)  # keys in int64: n_node^2 overflows int32
    bkey = np.minimum(en[:, 0], en[:, 1]) * n_node + np.maximum(en[:, 0], en[:, 1])
    seg = np.asarray(raw.boundary_edges, dtype=np.int64)
    skey = np.minimum(seg[:, 0], seg[:, 1]) * n_node + np.maximum(seg[:, 0], seg[:, 1])
    order = np.argsort(skey)
    pos = np.clip(np.searchsorted(skey[order], bkey), 0, len(skey) - 1)
    found = skey[order][pos] == bkey
    edge_group[boundary[found]] = np.asarray(raw.boundary_tags, dtype=np.int64)[order][pos[found]]
    if (missing := boundary[~found]).size:
        where = raw.nodes[topo.edge_nodes[missing[0]]].round(4).tolist()
        raise MeshError(
            f"{raw.source}: {missing.size} boundary edges belong to no boundary group "
            f"(first between nodes {file_node[topo.edge_nodes[missing[0]]].tolist()} at {where}); "
            f"tag every boundary curve with a physical group (have {list(raw.boundary_names)})"
        )
    return edge_group, tuple(raw.boundary_names)
