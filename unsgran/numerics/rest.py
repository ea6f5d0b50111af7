"""Static friction of resting material, cell by cell: the rest and release passes of the
wave-propagation scheme.

The edge pass computes every edge as in motion (its fluctuations carry the pressure,
gravity and bed forces, :mod:`unsgran.numerics.edge_flux`). Static friction then acts on
the cells at rest (velocity exactly 0) as a whole: the force of all its edges, summed as
a vector, is weighed against its static friction capacity tau_s A (:func:`rest_held`).

- A held cell keeps zero momentum (the cell pass sets it), and no mass crosses its
  resting edges: the friction balances the force, so a deposit below its angle of
  repose produces no motion because the balance says so.
- A cell that is not held is released: it keeps the fluctuations the edge pass gave it,
  the very forces of the moving scheme, so a layer above its angle of repose starts at
  once with the acceleration of the moving scheme.

Each cell has one stress state: its own pressure coefficient kg, from its own earth-
pressure coefficient at zero divergence, on all its edges. On an edge between two
resting wet cells (a *resting edge*) the force the edge carries, the sum J of its two
fluctuations, is internal to the resting body; how it divides between the two cells is
statically indeterminate: the Riemann solver divides the jump of the interface
pressure by wave speeds, a split made for moving states. The rest test divides that
jump in proportion to the cells' static friction capacities instead (a thin residue
next to a thick deposit takes little of it), while each cell keeps its own gravity and
its own edge pressure (:func:`rest_fluctuation`): a uniform layer, with no pressure
jump, is weighed with exactly each cell's own weight, and a resting body holds where its
friction as a whole can hold it. Where the other side is dry, the cell takes the edge's
own fluctuation (the front's pressure against nothing).
"""

from __future__ import annotations

import math

from numba import njit, prange

from unsgran.jit import per_item
from unsgran.layout import (
    C_AREA,
    E_LEN,
    E_NL1,
    E_NL2,
    E_NR1,
    E_NR2,
    F_DL,
    F_DR,
    F_MASS,
    F_ML1,
    F_ML2,
    F_MR1,
    F_MR2,
    F_PORE,
    P_H,
    P_KG,
    P_TAUS,
    P_U1,
    P_U2,
    RE_H,
)
from unsgran.numerics.active import is_quiet, quiet_edge
from unsgran.numerics.blocks import block, n_blocks
from unsgran.numerics.edge_flux import cell_potential, edge_potential
from unsgran.numerics.frame import from_edge, zero_edge
from unsgran.numerics.riemann import H_EPS


@per_item
def both_at_rest(prim, left, right):
    return (
        prim[left, P_U1] == 0.0
        and prim[left, P_U2] == 0.0
        and prim[right, P_U1] == 0.0
        and prim[right, P_U2] == 0.0
    )


@per_item
def is_resting_edge(prim, edge_cells, n_interior, e):
    """True for an interior edge whose two cells are at rest, at least one of them wet."""
    if e >= n_interior:
        return False
    left = edge_cells[e, 0]
    right = edge_cells[e, 1]
    return both_at_rest(prim, left, right) and max(prim[left, P_H], prim[right, P_H]) > H_EPS


@njit(cache=True, parallel=True)
def rest_pass(prim, geo, par, buf, held, quiet):
    """Which cells their static friction holds (``held`` (n_cell,) uint8: 1 held, 0 not;
    see :func:`rest_held`); quiet cells are skipped (:mod:`unsgran.numerics.active`).
    ``geo``, ``par``, ``buf``: :mod:`unsgran.numerics.args`."""
    cgeo, egeo = geo.cgeo, geo.egeo
    cell_edges, cell_edge_side = geo.cell_edges, geo.cell_edge_side
    edge_cells, bounds = geo.edge_cells, (geo.n_interior, geo.n_wall_end)
    order2 = (par.second, par.h_dry, buf.recon)  # what the margin test takes (reconstructed_all)
    eflux = buf.eflux
    n_cell = prim.shape[0]
    for b in prange(n_blocks(n_cell)):
        start, stop = block(b, n_cell)
        for c in range(start, stop):
            if is_quiet(quiet, c):
                continue
            held[c] = rest_held(
                prim, cgeo, egeo, edge_cells, cell_edges, cell_edge_side, bounds, order2, eflux, c
            )


@per_item
def rest_held(prim, cgeo, egeo, edge_cells, cell_edges, cell_edge_side, bounds, order2, eflux, c):
    """1 if cell c is wet, at rest, and its static friction holds the force of its edges.
    ``bounds``: (n_interior, n_wall_end), the ends of the interior and the wall edges;
    ``order2``: (second, h_dry, recon), whether the run is of order 2, the dry thickness
    [m] and the reconstruction.

    The force is the sum over its edges of what the edge pass gave it, except on resting
    edges to a wet cell, where it is the cell's share of the edge's force
    (:func:`rest_fluctuation`); walls take the part of it that pushes into them (their
    reaction is whatever holds the material back). Held if the force is at most tau_s A,
    the static friction capacity of the cell.

    At order 2 a cell whose edges are not all reconstructed (a margin cell: its edges to
    dry cells, or an inadmissible reconstruction, stay first order) has edge pressures of
    two kinds that do not cancel: it is weighed *flat* (:func:`flat_fluctuation`), with
    the edge state h_e = h on every edge that is not moving, so that only the gravity of
    its half cells and the shared pressure jumps between the centroids act.
    """
    if prim[c, P_H] <= H_EPS or prim[c, P_U1] != 0.0 or prim[c, P_U2] != 0.0:
        return 0
    n_interior, n_wall_end = bounds
    second, h_dry, recon = order2
    flat = second and not reconstructed_all(
        prim, edge_cells, cell_edges, cell_edge_side, n_wall_end, h_dry, recon, c
    )
    f1 = 0.0
    f2 = 0.0
    for k in range(3):
        e = cell_edges[c, k]
        side = cell_edge_side[c, k]
        resting = is_resting_edge(prim, edge_cells, n_interior, e)
        if flat and (e >= n_interior or resting):
            g1, g2 = flat_fluctuation(prim, cgeo, egeo, edge_cells, n_interior, e, side)
        elif resting and prim[edge_cells[e, 1 - side], P_H] > H_EPS:
            g1, g2 = rest_fluctuation(prim, egeo, edge_cells, eflux, e, side)
        elif side == 0:
            g1 = eflux[e, F_ML1]
            g2 = eflux[e, F_ML2]
        else:
            g1 = eflux[e, F_MR1]
            g2 = eflux[e, F_MR2]
        f1 -= g1  # the cell pass subtracts fluctuations
        f2 -= g2
    for k in range(3):  # walls take the part of the force that pushes into them
        e = cell_edges[c, k]
        if n_interior <= e < n_wall_end:
            into = f1 * egeo[e, E_NL1] + f2 * egeo[e, E_NL2]
            if into > 0.0:
                f1 -= into * egeo[e, E_NL1]
                f2 -= into * egeo[e, E_NL2]
    if math.hypot(f1, f2) <= prim[c, P_TAUS] * cgeo[c, C_AREA]:  # hypot: no overflow of the squares
        return 1
    return 0


@per_item
def reconstructed_all(prim, edge_cells, cell_edges, cell_edge_side, n_wall_end, h_dry, recon, c):
    """True if every interior and wall edge of cell c used its reconstructed midpoint
    state at order 2 (both sides thicker than h_dry, both reconstructions admissible)."""
    if prim[c, P_H] <= h_dry:
        return False
    for k in range(3):
        e = cell_edges[c, k]
        side = cell_edge_side[c, k]
        if e >= n_wall_end:
            continue  # open edges are never reconstructed: their flux is the cell's own
        if recon[e, side, RE_H] < 0.0:
            return False
        o = edge_cells[e, 1 - side]
        if o >= 0 and (prim[o, P_H] <= h_dry or recon[e, 1 - side, RE_H] < 0.0):
            return False
    return True


@per_item
def flat_fluctuation(prim, cgeo, egeo, edge_cells, n_interior, e, side):
    """The fluctuation of edge e into the resting cell on ``side`` (its frame) with the
    edge states h_e = h: the gravity of its half cell, h (Phi_e - Phi_c), plus, towards a
    wet neighbour, its share (:func:`rest_fluctuation`'s) of the jump of the centroid
    pressures kg h^2 / 2; against a wall or a dry neighbour the pressure reflects itself."""
    c = edge_cells[e, side]
    h = prim[c, P_H]
    z = h * (edge_potential(cgeo, egeo, c, e) - cell_potential(cgeo, c))  # along the outward normal
    if side == 1:
        z = -z  # along the edge's normal, left -> right
    if e < n_interior:
        left = edge_cells[e, 0]
        right = edge_cells[e, 1]
        if prim[left, P_H] > H_EPS and prim[right, P_H] > H_EPS:
            share = friction_share(prim, edge_cells, e, side)
            hl = prim[left, P_H]
            hr = prim[right, P_H]
            z += share * 0.5 * (prim[right, P_KG] * hr * hr - prim[left, P_KG] * hl * hl)
    z *= egeo[e, E_LEN]  # per unit length -> the edge's, as eflux stores it
    if side == 0:
        return from_edge(z, 0.0, egeo[e, E_NL1], egeo[e, E_NL2])
    return from_edge(z, 0.0, egeo[e, E_NR1], egeo[e, E_NR2])


@per_item
def friction_share(prim, edge_cells, e, side):
    """The share of the cell on ``side`` of edge e in the pair's static friction capacity
    (half if both are 0): how a resting edge's interface pressure jump is divided."""
    capacity = prim[edge_cells[e, 0], P_TAUS] + prim[edge_cells[e, 1], P_TAUS]
    return prim[edge_cells[e, side], P_TAUS] / capacity if capacity > 0.0 else 0.5


@per_item
def rest_fluctuation(prim, egeo, edge_cells, eflux, e, side):
    """The fluctuation of resting edge e into the cell on ``side`` (in its frame) as the
    rest test weighs it: the edge pass's own, with the jump of the interface pressure
    (``F_DL + F_DR``, the Riemann solver's fluctuations between the two edge states) divided
    between the two cells in proportion to their static friction capacities (half each if
    both are 0) instead of by wave speeds. The rest of the fluctuation, the cell's own
    edge pressure against its centroid's and the gravity of its half cell, stays its own."""
    d_l = eflux[e, F_DL]
    d_r = eflux[e, F_DR]
    share = friction_share(prim, edge_cells, e, side)
    if side == 0:
        d1, d2 = from_edge(share * (d_l + d_r) - d_l, 0.0, egeo[e, E_NL1], egeo[e, E_NL2])
        return eflux[e, F_ML1] + d1, eflux[e, F_ML2] + d2
    d1, d2 = from_edge(share * (d_l + d_r) - d_r, 0.0, egeo[e, E_NR1], egeo[e, E_NR2])
    return eflux[e, F_MR1] + d1, eflux[e, F_MR2] + d2


@njit(cache=True, parallel=True)
def release_pass(prim, geo, buf, held, quiet):
    """Apply the rest test's outcome to the edges (the cell pass zeroes the momentum of
    the held cells).

    On a resting edge with a held side no mass or pore flux crosses (a held deposit does
    not creep); where each side is held or dry, the edge carries nothing at all, not even
    a wave speed, so a body at rest does not limit the time step. Boundary edges of held
    cells carry nothing either."""
    edge_cells, n_interior, eflux, rate = geo.edge_cells, geo.n_interior, buf.eflux, buf.rate
    n_edge = edge_cells.shape[0]
    for b in prange(n_blocks(n_edge)):
        start, stop = block(b, n_edge)
        for e in range(start, stop):
            left = edge_cells[e, 0]
            if e >= n_interior:
                if held[left] == 1:
                    zero_edge(eflux, rate, e)
                continue
            if quiet_edge(quiet, edge_cells, e) or not is_resting_edge(prim, edge_cells, n_interior, e):
                continue
            right = edge_cells[e, 1]
            if held[left] != 1 and held[right] != 1:
                continue
            if (held[left] == 1 or prim[left, P_H] <= H_EPS) and (
                held[right] == 1 or prim[right, P_H] <= H_EPS
            ):
                zero_edge(eflux, rate, e)
            else:
                eflux[e, F_MASS] = 0.0
                eflux[e, F_PORE] = 0.0
