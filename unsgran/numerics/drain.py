"""The positivity drain: the outflows of cells that a step would empty below zero, scaled
down so that they keep what they have (the cell pass is then redone for the cells whose
fluxes changed, :func:`unsgran.numerics.cells.recompute_cells`)."""

from __future__ import annotations

from numba import njit

from unsgran.layout import (
    C_AREA,
    E_NL1,
    E_NL2,
    E_NR1,
    E_NR2,
    F_MASS,
    F_ML1,
    F_ML2,
    F_MR1,
    F_MR2,
    F_PORE,
    P_U1,
    P_U2,
    H,
)
from unsgran.numerics.frame import from_edge, to_edge


@njit(cache=True, error_model="numpy")
def drain_outflows(q, prim, geo, eflux, dt, q_new, touched):
    """Scale down the outflows of every cell that would empty below zero in this step.

    Each such cell keeps exactly what it has plus its inflow; the flux it no longer sends
    is not received either, so volume stays conserved. The mass it keeps keeps its
    momentum (the cell's velocity at the edge, ``prim``): the withheld mass flux times
    that velocity comes off the momentum that leaves it and off the momentum the
    neighbour receives, so a neighbour does not get the momentum of mass it does not get
    (which accelerated thin cells behind a drained one to twice the flow's speed).
    Starts from the cells the cell pass left negative (``q_new[:, H] < 0``) and follows
    the neighbours that lose inflow (they may then need draining too). Writes the cells
    whose fluxes changed into ``touched`` (with repeats) and returns how many entries it
    wrote.
    """
    cgeo, egeo = geo.cgeo, geo.egeo
    cell_edges, cell_edge_side = geo.cell_edges, geo.cell_edge_side
    edge_cells = geo.edge_cells
    n_cell = q.shape[0]
    stack = [c for c in range(n_cell) if not q_new[c, H] >= 0.0]
    n_touched = 0
    while len(stack) > 0:
        c = stack.pop()
        inflow = 0.0
        outflow = 0.0
        for k in range(3):
            e = cell_edges[c, k]
            out = eflux[e, F_MASS] if cell_edge_side[c, k] == 0 else -eflux[e, F_MASS]
            if out > 0.0:
                outflow += out
            else:
                inflow -= out
        available = q[c, H] * cgeo[c, C_AREA] / dt + inflow
        if n_touched < len(touched) and not q_new[c, H] >= 0.0:
            touched[n_touched] = c  # re-checked even if nothing needs scaling
            n_touched += 1
        if outflow <= available:
            continue
        theta = max(available, 0.0) / outflow * (1.0 - 1e-12)  # stay just inside
        for k in range(3):
            e = cell_edges[c, k]
            side = cell_edge_side[c, k]
            if (eflux[e, F_MASS] > 0.0) == (side == 0) and eflux[e, F_MASS] != 0.0:
                withheld = (1.0 - theta) * eflux[e, F_MASS]  # left -> right [m^3/s]
                if side == 0:
                    un, ut = to_edge(prim[c, P_U1], prim[c, P_U2], egeo[e, E_NL1], egeo[e, E_NL2])
                else:
                    un, ut = to_edge(prim[c, P_U1], prim[c, P_U2], egeo[e, E_NR1], egeo[e, E_NR2])
                m1, m2 = from_edge(withheld * un, withheld * ut, egeo[e, E_NL1], egeo[e, E_NL2])
                eflux[e, F_ML1] -= m1  # the cell pass subtracts fluctuations
                eflux[e, F_ML2] -= m2
                eflux[e, F_MASS] *= theta
                eflux[e, F_PORE] *= theta
                other = edge_cells[e, 1 - side]
                if other >= 0:
                    m1, m2 = from_edge(withheld * un, withheld * ut, egeo[e, E_NR1], egeo[e, E_NR2])
                    eflux[e, F_MR1] += m1
                    eflux[e, F_MR2] += m2
                    stack.append(other)
                    if n_touched < len(touched):
                        touched[n_touched] = other
                        n_touched += 1
    return n_touched
