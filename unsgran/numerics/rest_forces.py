"""The forces the edges exert on a resting cell, as the rest test weighs them.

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

from unsgran.jit import per_item
from unsgran.layout import (
    E_LEN,
    E_NL1,
    E_NL2,
    E_NR1,
    E_NR2,
    F_DL,
    F_DR,
    F_ML1,
    F_ML2,
    F_MR1,
    F_MR2,
    P_H,
    P_KG,
    P_TAUS,
)
from unsgran.numerics.edge_flux import (
    admissible,
    balanced_states,
    cell_potential,
    edge_potential,
    reconstructed_states,
)
from unsgran.numerics.frame import from_edge
from unsgran.numerics.riemann import H_EPS


@per_item
def flat_fluctuation(prim, cgeo, egeo, edge_cells, n_interior, e, side, kg):
    """The fluctuation of edge e into the resting cell on ``side`` (its frame) with the
    edge states h_e = h: the gravity of its half cell, h (Phi_e - Phi_c), plus, towards a
    wet neighbour, its share of the jump of the centroid pressures kg h^2 / 2
    (:func:`resting_fluctuation`), with ``kg`` [m/s^2] the cell's own pressure
    coefficient; against a wall or a dry neighbour the pressure reflects itself."""
    c = edge_cells[e, side]
    source = prim[c, P_H] * (edge_potential(cgeo, egeo, c, e) - cell_potential(cgeo, c))
    if e < n_interior:
        hl = prim[edge_cells[e, 0], P_H]
        hr = prim[edge_cells[e, 1], P_H]
        if hl > H_EPS and hr > H_EPS:
            return resting_fluctuation(prim, egeo, edge_cells, e, side, kg, hl, hr, source)
    return edge_force(egeo, e, side, source if side == 0 else -source)


@per_item
def static_fluctuation(prim, geo, par, buf, e, side, kg):
    """The fluctuation of interior edge e between two wet cells into the cell on ``side``
    (its frame) as the rest test would weigh it with both cells at rest: from the edge
    states the edge pass takes (order 1 the balanced ones, order 2 the reconstructed ones
    where it uses them, else h_e = h: :func:`flat_fluctuation`), by
    :func:`resting_fluctuation`; ``kg`` [m/s^2] is the cell's own pressure coefficient."""
    cgeo, egeo, edge_cells, recon = geo.cgeo, geo.egeo, geo.edge_cells, buf.recon
    left = edge_cells[e, 0]
    right = edge_cells[e, 1]
    if not par.second:
        hle, _, _, _, sl, hre, _, _, _, sr = balanced_states(e, prim, cgeo, egeo, edge_cells, buf.balance)
    elif prim[left, P_H] > par.h_dry and prim[right, P_H] > par.h_dry and admissible(e, recon):
        hle, _, _, _, sl, hre, _, _, _, sr = reconstructed_states(e, prim, cgeo, egeo, edge_cells, recon, 1.0)
    else:  # the edge is first order
        return flat_fluctuation(prim, cgeo, egeo, edge_cells, geo.n_interior, e, side, kg)
    return resting_fluctuation(prim, egeo, edge_cells, e, side, kg, hle, hre, sl if side == 0 else sr)


@per_item
def resting_fluctuation(prim, egeo, edge_cells, e, side, kg, hle, hre, source):
    """The fluctuation of interior edge e between two wet resting cells into the cell on
    ``side`` (its frame), from the edge states hle, hre [m] of the two sides: the cell's
    own edge pressure against its centroid's and the gravity of its half cell,
    kg (h_e^2 - h^2) / 2 + s_c along its outward normal (``source`` = s_c [m^3/s^2]), plus
    its share (:func:`friction_share`) of the jump of the edge pressures kg h_e^2 / 2;
    ``kg`` [m/s^2] is the cell's own pressure coefficient, the other side's its own."""
    left = edge_cells[e, 0]
    right = edge_cells[e, 1]
    kgl = kg if side == 0 else prim[left, P_KG]
    kgr = kg if side == 1 else prim[right, P_KG]
    jump = 0.5 * (kgr * hre * hre - kgl * hle * hle)
    share = friction_share(prim, edge_cells, e, side)
    if side == 0:
        h = prim[left, P_H]
        z = 0.5 * kgl * (hle * hle - h * h) + source + share * jump
    else:
        h = prim[right, P_H]
        z = 0.5 * kgr * (h * h - hre * hre) - source + share * jump
    return edge_force(egeo, e, side, z)


@per_item
def edge_force(egeo, e, side, z):
    """A normal fluctuation z [m^3/s^2 per m] along edge e's normal (left -> right) times
    the edge's length, as eflux stores it, in the frame of the cell on ``side``."""
    z *= egeo[e, E_LEN]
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
