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

# Relative round-off allowance of the potentials (and of the hydrostatic test of the
# reconstruction, :func:`unsgran.numerics.gradient.hydrostatic_fits`: head and potential
# are metres against millimetres of h, so their sum carries round-off of that size).
ROUND_OFF = 8 * 2.2e-16


@per_item
def hydrostatic_fraction(prim, cgeo, rgeo, cell_edges, cell_edge_side, edge_cells, h_dry, c, kg):
    """alpha of cell c (see the module docstring) with its pressure coefficient kg
    [m/s^2], over its neighbours thicker than h_dry [m]; 1 for a cell not thicker than
    h_dry itself. The neighbours' potentials come from ``rgeo`` (``R_PHI_NBR``, at either
    order: :func:`unsgran.mesh.reconstruction.neighbour_potential`), not from their
    ``cgeo`` rows, whose gather would double the first-order prepare pass.
    At order 2 the reconstruction accumulates the same sums in its own loop over the
    neighbours (:func:`unsgran.numerics.gradient.reconstruct_lane`)."""
    h = prim[c, P_H]
    if h <= h_dry or kg <= 0.0:
        return 1.0
    phi_c = cell_potential(cgeo, c)
    num = 0.0
    den = 0.0
    for k in range(3):
        o = edge_cells[cell_edges[c, k], 1 - cell_edge_side[c, k]]
        if o < 0:
            continue
        num, den = fraction_sums(num, den, prim[o, P_H], rgeo[c, k, R_PHI_NBR], h, phi_c, kg, h_dry)
    return fraction(num, den)


@per_item
def fraction_sums(num, den, h_o, phi_o, h, phi_c, kg, h_dry):
    """The sums (num, den) of alpha's fit with one more neighbour, of thickness h_o [m] and
    potential phi_o [m^2/s^2], against the cell's h and phi_c, pressure coefficient kg.

    The dry threshold is h_dry, as for the momentum, not 0: a neighbour's weight in the
    fit does not fade with its thickness, so a round-off residue (1e-17 m in one run, 0 in
    its mirror image) would otherwise switch alpha between 0 and 1. For the same reason a
    potential difference within the round-off of the potentials (``ROUND_OFF`` of their
    size: two centroids at the same height) counts as none: its sign is noise, and with
    it the sign of that neighbour's term."""
    if h_o <= h_dry or abs(phi_o - phi_c) <= ROUND_OFF * (abs(phi_o) + abs(phi_c)):
        return num, den
    dphi = (phi_o - phi_c) / kg
    return num - (h_o - h) * dphi, den + dphi * dphi


@per_item
def fraction(num, den):
    """alpha from the sums of its fit (:func:`fraction_sums`): 1 where no neighbour counts."""
    if den <= 0.0:
        return 1.0
    return min(max(num / den, 0.0), 1.0)
