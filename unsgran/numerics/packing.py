"""The static arrays the kernels read, packed once per run from the mesh: the edges
renumbered by kind (interior, wall, open) with their geometry ``egeo``, the cell
geometry ``cgeo``, and the boundary kind of every mesh group."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from unsgran import layout as L
from unsgran.errors import CaseError
from unsgran.mesh import Mesh
from unsgran.mesh.geometry import cell_perimeters, inradii
from unsgran.mesh.mesh import EdgeGeometry

BOUNDARY_KINDS = ("wall", "open")


class PackedEdges(NamedTuple):
    """The solver's edge numbering: interior edges first, then wall, then open edges, so
    each edge pass is one range. ``edge_cells``, ``cell_edges`` and ``cell_edge_side`` as
    in :class:`unsgran.mesh.topology.Topology`, in that numbering; ``egeo`` (n_edge,
    N_EGEO) the edge geometry (``E_*`` in :mod:`unsgran.layout`)."""

    n_interior: int
    n_wall_end: int
    edge_cells: np.ndarray
    cell_edges: np.ndarray
    cell_edge_side: np.ndarray
    egeo: np.ndarray


def boundary_kinds(mesh: Mesh, boundaries: dict[str, str]) -> dict[str, str]:
    """Kind ("wall" or "open") of every boundary group of ``mesh``; groups that
    ``boundaries`` does not name are walls. Raises :class:`CaseError` on unknown names."""
    unknown = sorted(set(boundaries) - set(mesh.group_names))
    if unknown:
        raise CaseError(
            f"[boundaries] names groups {unknown} that the mesh {mesh.source} does not have; "
            f"its boundary groups are {list(mesh.group_names)}"
        )
    kinds = {}
    for name in mesh.group_names:
        kind = boundaries.get(name, "wall")
        if kind not in BOUNDARY_KINDS:
            raise CaseError(f"[boundaries] {name} = {kind!r}; choose from {list(BOUNDARY_KINDS)}")
        kinds[name] = kind
    return kinds


def edge_kinds(mesh: Mesh, kinds: dict[str, str]) -> np.ndarray:
    """(n_edge,) kind of each mesh edge: 0 interior, 1 wall, 2 open."""
    out = np.full(mesh.topology.n_edge, 0)
    for gi, name in enumerate(mesh.group_names):
        out[mesh.edge_group == gi] = 1 if kinds[name] == "wall" else 2
    return out


def edge_order(mesh: Mesh, kinds: dict[str, str]) -> np.ndarray:
    """(n_edge,) the mesh's index of each of the solver's edges (see :class:`PackedEdges`)."""
    return _by_kind(edge_kinds(mesh, kinds))


def _by_kind(kind: np.ndarray) -> np.ndarray:
    """The solver's edge numbering from the kind of each mesh edge: interior, wall, open,
    each in mesh order (the one definition :func:`pack_edges` and :func:`edge_order` share)."""
    return np.argsort(kind, kind="stable")


def pack_edges(mesh: Mesh, kinds: dict[str, str], edges: EdgeGeometry, g: float) -> PackedEdges:
    """The edges of ``mesh`` in the solver's numbering, with their geometry ``edges`` (the
    mesh's :meth:`Mesh.edge_geometry`) packed in that order; gravity g [m/s^2]."""
    kind = edge_kinds(mesh, kinds)
    perm = _by_kind(kind)
    inverse = np.empty_like(perm)
    inverse[perm] = np.arange(len(perm))
    n_interior = int(np.count_nonzero(kind == 0))
    topo = mesh.topology
    egeo = np.empty((len(perm), L.N_EGEO))
    egeo[:, L.E_LEN] = edges.length
    egeo[:, L.E_NL1 : L.E_NL2 + 1] = edges.nu_left
    egeo[:, L.E_NR1 : L.E_NR2 + 1] = edges.nu_right
    egeo[:, L.E_DIST] = edges.dist_left + edges.dist_right
    egeo[:, L.E_PHI] = g * edges.midpoint[:, 2]
    egeo[:, L.E_B] = mesh.node_bed_offset[topo.edge_nodes].mean(axis=1)
    return PackedEdges(
        n_interior=n_interior,
        n_wall_end=n_interior + int(np.count_nonzero(kind == 1)),
        edge_cells=np.ascontiguousarray(topo.edge_cells[perm]),
        cell_edges=inverse.astype(topo.cell_edges.dtype)[topo.cell_edges],
        cell_edge_side=np.ascontiguousarray(topo.cell_edge_side),
        egeo=np.ascontiguousarray(egeo[perm]),
    )


def cell_geometry(
    mesh: Mesh, normal: np.ndarray, edge_length: np.ndarray, g: float, curvature: bool = True
) -> np.ndarray:
    """(n_cell, N_CGEO) packed cell geometry for the kernels (``C_*`` in
    :mod:`unsgran.layout`), from the mesh and its cell normals and edge lengths
    [m] (computed once by the caller); gravity g [m/s^2]."""
    cg = np.zeros((mesh.n_cell, L.N_CGEO))
    gvec = np.array([0.0, 0.0, -g])
    perimeter = cell_perimeters(edge_length, mesh.topology.cell_edges)
    cg[:, L.C_AREA] = mesh.cell_area
    cg[:, L.C_INRAD] = inradii(mesh.cell_area, perimeter)
    cg[:, L.C_GN] = g * normal[:, 2]
    cg[:, L.C_GT1] = mesh.cell_t1 @ gvec
    cg[:, L.C_GT2] = mesh.cell_t2 @ gvec
    cg[:, L.C_PHI] = g * mesh.cell_centroid[:, 2]
    cg[:, L.C_B] = mesh.cell_bed_offset
    cg[:, L.C_DB1 : L.C_DB2 + 1] = mesh.cell_bed_offset_grad
    if curvature:
        cg[:, L.C_K11 : L.C_K22 + 1] = mesh.curvature(normal)
    cg[:, L.C_AOP] = mesh.cell_area / perimeter
    return np.ascontiguousarray(cg)
