"""The hydrostatic fraction alpha of each wet cell: how much of its potential the
first-order wave-propagation edges balance against the pressure (see
:func:`unsgran.numerics.edge_flux.balanced_state` and docs/numerics.md).

alpha is the least-squares slope of the thickness against the potential over the
cell's wet neighbours (thicker than h_dry), measured in metres of head (phi = Phi / kg, Phi = g z + g_n b):

    alpha = clip(-sum(dh dphi) / sum(dphi^2), 0, 1),

with dh and dphi the differences from the cell to each neighbour. A lake at rest (h +
phi constant) gives alpha = 1, the hydrostatic reconstruction, under which it stays at
rest exactly; a layer of uniform thickness on a plane gives alpha = 0, under which every
cell feels exactly its own weight along the bed. Where no wet neighbour differs in
potential (a horizontal bed, an isolated cell), alpha = 1: the two forms then agree or
only the hydrostatic one keeps the cell's thickness non-negative at its edges.
"""

from __future__ import annotations

from unsgran.jit import per_item
from unsgran.layout import P_H, R_PHI_NBR
from unsgran.numerics.edge_flux import cell_potential
from unsgran.numerics.gradient import ROUND_OFF


@per_item
def hydrostatic_fraction(prim, cgeo, rgeo, cell_edges, cell_edge_side, edge_cells, h_dry, c, kg):
    """alpha of cell c (see the module docstring) with its pressure coefficient kg
    [m/s^2], over its neighbours thicker than h_dry [m]; 1 for a cell not thicker than
    h_dry itself. The neighbours' potentials come from ``rgeo`` (``R_PHI_NBR``, at either
    order: :func:`unsgran.mesh.reconstruction.neighbour_potential`), not from their
    ``cgeo`` rows: without that gather the first-order prepare pass took half the time.

    The dry threshold is h_dry, as for the momentum, not 0: a neighbour's weight in the
    fit does not fade with its thickness, so a round-off residue (1e-17 m in one run, 0 in
    its mirror image) would otherwise switch alpha between 0 and 1. For the same reason a
    potential difference within the round-off of the potentials (``ROUND_OFF`` of their
    size: two centroids at the same height) counts as none: its sign is noise, and with
    it the sign of that neighbour's term."""
    h = prim[c, P_H]
    if h <= h_dry or kg <= 0.0:
        return 1.0
    phi_c = cell_potential(cgeo, c)
    num = 0.0
    den = 0.0
    for k in range(3):
        o = edge_cells[cell_edges[c, k], 1 - cell_edge_side[c, k]]
        if o < 0 or prim[o, P_H] <= h_dry:
            continue
        phi_o = rgeo[c, k, R_PHI_NBR]
        if abs(phi_o - phi_c) <= ROUND_OFF * (abs(phi_o) + abs(phi_c)):
            continue
        dphi = (phi_o - phi_c) / kg
        num -= (prim[o, P_H] - h) * dphi
        den += dphi * dphi
    if den <= 0.0:
        return 1.0
    return min(max(num / den, 0.0), 1.0)
