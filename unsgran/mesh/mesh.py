"""The validated solver mesh: topology + geometry as flat, C-contiguous arrays."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from unsgran.errors import MeshError
from unsgran.mesh import geometry as geo
from unsgran.mesh.ordering import hilbert_renumbered
from unsgran.mesh.raw import RawMesh
from unsgran.mesh.topology import Topology, build_topology, check_indices, check_nodes

UNTAGGED_GROUP = "boundary"  # name of the single group of a mesh that has no boundary groups


@dataclass(frozen=True)
class Mesh:
    """A triangulated surface ready for the solver. Lengths [m], areas [m^2].

    Cell arrays have one row per triangle, edge arrays one row per edge (see
    :mod:`unsgran.mesh.geometry` for the frame conventions). ``edge_group`` is -1 on
    interior edges and otherwise an index into ``group_names``.
    """

    source: str
    nodes: np.ndarray
    triangles: np.ndarray
    topology: Topology
    cell_area: np.ndarray
    cell_centroid: np.ndarray
    cell_normal: np.ndarray
    cell_t1: np.ndarray
    cell_t2: np.ndarray
    cell_perimeter: np.ndarray
    cell_inradius: np.ndarray
    cell_curvature: np.ndarray
    node_bed_offset: np.ndarray
    cell_bed_offset: np.ndarray
    cell_bed_offset_grad: np.ndarray
    edge_length: np.ndarray
    edge_midpoint: np.ndarray
    edge_nu_left: np.ndarray
    edge_nu_right: np.ndarray
    edge_dist_left: np.ndarray
    edge_dist_right: np.ndarray
    edge_group: np.ndarray
    group_names: tuple[str, ...]
    node_data: dict[str, np.ndarray]

    @property
    def n_cell(self) -> int:
        return len(self.triangles)

    @property
    def n_node(self) -> int:
        return len(self.nodes)

    @property
    def edge_cells(self) -> np.ndarray:
        return self.topology.edge_cells

    def edges_in_group(self, name: str) -> np.ndarray:
        """Edge indices of boundary group ``name``."""
        return np.flatnonzero(self.edge_group == self.group_names.index(name))

    def summary(self) -> str:
        angles = geo.min_angles_deg(self.nodes, self.triangles)
        return (
            f"{self.n_cell} triangles, {self.n_node} nodes, {self.topology.n_edge} edges; "
            f"area {self.cell_area.sum():.6g} m^2; min angle {angles.min():.1f} deg; "
            f"inradius {self.cell_inradius.min():.3g}..{self.cell_inradius.max():.3g} m; "
            f"boundary groups {list(self.group_names)}"
        )


def build_mesh(raw: RawMesh, reorder: bool = False) -> Mesh:
    """Validate a :class:`RawMesh` and compute everything the solver needs.

    With ``reorder`` nodes and cells are renumbered along a space-filling curve for memory
    locality (:mod:`unsgran.mesh.ordering`, about twice the throughput on large gmsh
    meshes); results then follow that order. Off by default for now: the positivity
    safeguard drains cells in index order, so results are valid but not identical
    between numberings, and the reference runs were made in file order.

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
    if reorder:  # after validation, so that errors name the file's own cell and node ids
        raw = hilbert_renumbered(raw, nodes, tri)
        nodes, tri = raw.nodes, raw.triangles
        topo = build_topology(tri, len(nodes), src)
        area, centroid, normal, t1, t2 = geo.cell_frames(nodes, tri, src)

    length, midpoint, nu_l, nu_r, d_l, d_r = geo.edge_geometry(
        nodes, topo.edge_nodes, topo.edge_cells, centroid, normal, t1, t2
    )
    perimeter = np.zeros(len(tri))
    for k in range(3):
        perimeter += length[topo.cell_edges[:, k]]
    offset = np.ascontiguousarray(raw.node_data.get("bed_offset", np.zeros(len(nodes))), dtype=float)
    if offset.shape != (len(nodes),) or not np.isfinite(offset).all():
        raise MeshError(f"{src}: node data 'bed_offset' must be one finite value per node")
    edge_group, names = _boundary_groups(raw, topo, len(nodes))
    return Mesh(
        source=src,
        nodes=nodes,
        triangles=tri,
        topology=topo,
        cell_area=area,
        cell_centroid=centroid,
        cell_normal=normal,
        cell_t1=t1,
        cell_t2=t2,
        cell_perimeter=perimeter,
        cell_inradius=2.0 * area / perimeter,
        cell_curvature=geo.curvature_tensor(nodes, tri, centroid, normal, t1, t2, area),
        node_bed_offset=offset,
        cell_bed_offset=offset[tri].mean(axis=1),
        cell_bed_offset_grad=geo.p1_gradients(nodes, tri, centroid, t1, t2, area, offset),
        edge_length=length,
        edge_midpoint=midpoint,
        edge_nu_left=np.ascontiguousarray(nu_l),
        edge_nu_right=np.ascontiguousarray(nu_r),
        edge_dist_left=d_l,
        edge_dist_right=d_r,
        edge_group=edge_group,
        group_names=names,
        node_data={k: np.asarray(v, dtype=float) for k, v in raw.node_data.items()},
    )


def _boundary_groups(raw: RawMesh, topo: Topology, n_node: int):
    """Group index of every edge (-1 interior) from the raw mesh's tagged segments."""
    edge_group = np.full(topo.n_edge, -1, dtype=np.int64)
    boundary = topo.boundary_edges
    if len(raw.boundary_names) == 0 or len(raw.boundary_edges) == 0:
        edge_group[boundary] = 0
        return edge_group, (UNTAGGED_GROUP,)
    en = topo.edge_nodes[boundary]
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
            f"(first between nodes {topo.edge_nodes[missing[0]].tolist()} at {where}); "
            f"tag every boundary curve with a physical group (have {list(raw.boundary_names)})"
        )
    return edge_group, tuple(raw.boundary_names)
