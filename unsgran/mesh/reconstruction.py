"""Geometry of the reconstruction: least-squares weights, edge offsets and the neighbours'
potentials."""

from __future__ import annotations

import numpy as np

from unsgran.layout import N_RGEO, R_C1, R_C2, R_D1, R_D2, R_PHI_NBR
from unsgran.mesh.geometry import frame_components
from unsgran.mesh.mesh import EdgeGeometry, Mesh
from unsgran.mesh.topology import cell_neighbours


def neighbour_potential(mesh: Mesh, g: float) -> np.ndarray:
    """(n_cell, 3, 1): the potential Phi = g z + g_n b [m^2/s^2] of the neighbour across
    each local edge of each cell (0 across a boundary edge, where it is not used), column
    ``R_PHI_NBR`` of :func:`reconstruction_geometry`: what the hydrostatic fraction of a
    first-order run reads (:func:`unsgran.numerics.balance.hydrostatic_fraction`), so that
    it need not gather the neighbours' cell geometry. The same expression as from the
    solver's cell geometry (C_PHI + C_GN * C_B), to the last bit; g [m/s^2] gravity."""
    topo = mesh.topology
    gn = g * mesh.cell_normal[:, 2]
    phi_cell = g * mesh.cell_centroid[:, 2] + gn * mesh.cell_bed_offset
    other = cell_neighbours(topo.cell_edges, topo.cell_edge_side, topo.edge_cells)
    out = np.zeros((mesh.n_cell, 3, 1))
    inside = other >= 0
    out[inside, R_PHI_NBR] = phi_cell[other[inside]]
    return out


def reconstruction_geometry(mesh: Mesh, g: float, edges: EdgeGeometry | None = None) -> np.ndarray:
    """(n_cell, 3, N_RGEO): least-squares gradient weights, centroid -> edge-midpoint offsets, and
    the potentials the reconstruction of the free-surface head needs (g [m/s^2] gravity).

    For local edge k of cell c the "neighbour point" is the centroid across the edge,
    projected on the cell's tangent plane; across a boundary edge it is the centroid's
    mirror image (and the neighbour value the cell's own), which makes the gradient normal
    to a boundary zero. The weights W_k solve the 2 x 2 normal equations once, so that the
    gradient of any field is ``sum_k W_k (f_k - f_c)`` — exact for linear fields on flat
    patches. The potential Phi = g z + g_n b [m^2/s^2] of the neighbour across edge k (0
    across a boundary edge, where it is not used) is stored so that the reconstruction need
    not gather the neighbour's cell geometry (the same expression as from the solver's
    cell geometry, to the last bit). ``edges``: the mesh's :meth:`Mesh.edge_geometry`, if
    the caller has it. Columns: ``R_*`` in :mod:`unsgran.layout`.
    """
    topo = mesh.topology
    n = mesh.n_cell
    c = mesh.cell_centroid
    edges = mesh.edge_geometry() if edges is None else edges
    out = np.zeros((n, 3, N_RGEO))
    out[:, :, R_PHI_NBR] = neighbour_potential(mesh, g)[:, :, 0]
    offsets = np.zeros((n, 3, 2))
    neighbours = cell_neighbours(topo.cell_edges, topo.cell_edge_side, topo.edge_cells)
    for k in range(3):
        e = topo.cell_edges[:, k]
        side = topo.cell_edge_side[:, k]
        other = neighbours[:, k]
        mid = edges.midpoint[e]
        to_mid = frame_components(mid - c, mesh.cell_t1, mesh.cell_t2)
        out[:, k, R_D1 : R_D2 + 1] = to_mid
        inside = other >= 0
        d = np.empty((n, 2))
        d[inside] = frame_components(c[other[inside]] - c[inside], mesh.cell_t1[inside], mesh.cell_t2[inside])
        # mirror of the centroid across the boundary edge: twice its offset along the normal
        nu = np.where(side[:, None] == 0, edges.nu_left[e], -edges.nu_right[e])
        along = np.einsum("ij,ij->i", to_mid, nu)
        d[~inside] = 2.0 * along[~inside, None] * nu[~inside]
        offsets[:, k] = d
    m = np.einsum("cki,ckj->cij", offsets, offsets)
    det = m[:, 0, 0] * m[:, 1, 1] - m[:, 0, 1] ** 2
    inv = np.stack([np.stack([m[:, 1, 1], -m[:, 0, 1]], -1), np.stack([-m[:, 0, 1], m[:, 0, 0]], -1)], -2)
    inv /= det[:, None, None]
    out[:, :, R_C1 : R_C2 + 1] = np.einsum("cij,ckj->cki", inv, offsets)
    return np.ascontiguousarray(out)
