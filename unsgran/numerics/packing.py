"""The static arrays the kernels read, packed once per run from the mesh: the edges
renumbered by kind (interior, then the boundary kinds in the order of
:data:`unsgran.boundary_kinds.BOUNDARY_KINDS`) with their geometry ``egeo``, the
cell geometry ``cgeo``, and the boundary kind of every mesh group."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from unsgran import layout as L
from unsgran.boundary_kinds import BOUNDARY_KINDS, DEFAULT_KIND, kind_code
from unsgran.errors import CaseError
from unsgran.mesh import Mesh
from unsgran.mesh.geometry import cell_perimeters, inradii
from unsgran.mesh.mesh import EdgeGeometry

__all__ = ["BOUNDARY_KINDS", "PackedEdges", "boundary_kinds", "cell_geometry", "edge_order", "pack_edges"]


class PackedEdges(NamedTuple):
    """The solver's edge numbering: interior edges first, in the order of their lower
    cell, then the boundary edges kind by kind (wall, open, inflow: the order of
    ``BOUNDARY_KINDS``), each kind's in mesh order, so each edge pass is one range:
    ``ranges`` kind name -> (start, stop). ``n_interior`` and ``n_wall_end`` are the
    start and end of the wall edges. ``edge_cells``,
    ``cell_edges`` and ``cell_edge_side`` as in :class:`unsgran.mesh.topology.Topology`, in
    that numbering; ``egeo`` (n_edge, N_EGEO) the edge geometry (``E_*`` in
    :mod:`unsgran.layout`); ``perm`` (n_edge,) the mesh's index of each solver edge."""

    n_interior: int
    n_wall_end: int
    ranges: dict[str, tuple[int, int]]
    perm: np.ndarray
    edge_cells: np.ndarray
    cell_edges: np.ndarray
    cell_edge_side: np.ndarray
    egeo: np.ndarray


def boundary_kinds(mesh: Mesh, boundaries: dict[str, object]) -> dict[str, str]:
    """Kind (a name of ``BOUNDARY_KINDS``) of every boundary group of ``mesh``; groups that
    ``boundaries`` does not name are walls. A value of ``boundaries`` is a kind name or a
    table ``{"kind": name, ...}`` (the kind's keys). Raises :class:`CaseError` on unknown
    groups or kinds."""
    unknown = sorted(set(boundaries) - set(mesh.group_names))
    if unknown:
        raise CaseError(
            f"[boundaries] names groups {unknown} that the mesh {mesh.source} does not have; "
            f"its boundary groups are {list(mesh.group_names)}"
        )
    kinds = {}
    for name in mesh.group_names:
        given = boundaries.get(name, DEFAULT_KIND)
        kind = given.get("kind") if isinstance(given, dict) else given
        if kind not in BOUNDARY_KINDS:
            raise CaseError(f"[boundaries] {name} = {kind!r}; choose from {list(BOUNDARY_KINDS)}")
        kinds[name] = kind
    return kinds


def edge_kinds(mesh: Mesh, kinds: dict[str, str]) -> np.ndarray:
    """(n_edge,) kind of each mesh edge: 0 interior, else the kind's
    :func:`~unsgran.boundary_kinds.kind_code` (1 wall, 2 open, 3 inflow)."""
    out = np.full(mesh.topology.n_edge, 0)
    for gi, name in enumerate(mesh.group_names):
        out[mesh.edge_group == gi] = kind_code(kinds[name])
    return out


def edge_order(mesh: Mesh, kinds: dict[str, str]) -> np.ndarray:
    """(n_edge,) the mesh's index of each of the solver's edges (see :class:`PackedEdges`)."""
    return _by_kind(edge_kinds(mesh, kinds), mesh.topology.edge_cells)


def _by_kind(kind: np.ndarray, edge_cells: np.ndarray) -> np.ndarray:
    """The solver's edge numbering from the kind of each mesh edge: interior, then each
    boundary kind (the one definition :func:`pack_edges` and :func:`edge_order` share).
    The interior edges in the order of their lower cell (then the higher one), so that the
    edges of a block of cells lie together and an edge pass meets the cells in their
    order; the boundary edges of each kind in mesh order."""
    low = np.where(kind == 0, edge_cells.min(axis=1), 0)
    high = np.where(kind == 0, edge_cells.max(axis=1), 0)
    return np.lexsort((high, low, kind))


def pack_edges(mesh: Mesh, kinds: dict[str, str], edges: EdgeGeometry, g: float) -> PackedEdges:
    """The edges of ``mesh`` in the solver's numbering, with their geometry ``edges`` (the
    mesh's :meth:`Mesh.edge_geometry`) packed in that order; gravity g [m/s^2]."""
    kind = edge_kinds(mesh, kinds)
    perm = _by_kind(kind, mesh.topology.edge_cells)
    inverse = np.empty_like(perm)
    inverse[perm] = np.arange(len(perm))
    n_interior = int(np.count_nonzero(kind == 0))
    ends = np.cumsum([np.count_nonzero(kind == kind_code(name)) for name in BOUNDARY_KINDS]) + n_interior
    starts = np.concatenate([[n_interior], ends[:-1]])
    ranges = {name: (int(a), int(b)) for name, a, b in zip(BOUNDARY_KINDS, starts, ends, strict=True)}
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
        n_wall_end=ranges["wall"][1],
        ranges=ranges,
        perm=perm,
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
