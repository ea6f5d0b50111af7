"""The velocity divergence of a cell and its pressure coefficient, from the cell's own
velocities and its neighbours' (:func:`divergence`, :func:`pressure_coefficient`, which
the prepare pass of :mod:`unsgran.numerics.prepare` calls for every cell).

The earth-pressure coefficient k of the Savage-Hutter law depends on the sign (and, with
a blend rate, the size) of the velocity divergence (:mod:`unsgran.physics.earth_pressure`).
Each cell gets the Green-Gauss divergence of the state's velocities,

    div u = sum_e |e| (u_n,c + u_n,o) / 2 / A,

with the edge means of the normal velocities of the cell and its neighbour, as the edge
passes take them for the gradients (a wall, or an open edge whose flow points inwards: 0;
an open edge: the cell's own; an inflow edge: the mean with the hydrograph's while it
delivers, else 0), and from it k and the pressure coefficient
kg = ((1 - lambda) k + lambda) g_n. The prepare pass computes them for every state once
its velocities are complete (the start of a run, the end of every step, order 2's
intermediate stage), so the edges of a state take k from that state. A cell at rest
(velocity exactly 0: stopped by its friction, held, or dry) does not deform: div = 0,
whatever its neighbours do. The sum is exactly 0 where it is round-off of a field
without divergence (a uniform flow), so that k is that of no deformation.

The divergence is that of the state whose edges take k, not of the step before: a
pressure that lags the deformation by a step is passive (high) in a cell that already
extends, and nearly resting deposits then churn (docs/physics.md, "Earth-pressure coefficient k").
"""

from __future__ import annotations

from unsgran.jit import per_item
from unsgran.layout import (
    C_AREA,
    C_GN,
    E_LEN,
    E_NL1,
    E_NL2,
    E_NR1,
    E_NR2,
    IN_H,
    IN_UN,
    P_H,
    P_LAM,
    P_U1,
    P_U2,
)
from unsgran.numerics.frame import to_edge
from unsgran.numerics.riemann import H_EPS
from unsgran.physics.earth_pressure import active_passive

# Relative size below which a cell's velocity divergence is taken as round-off (of the
# sum of |u_n| |e| over its edges).
DIV_ROUND_OFF = 1e-12


@per_item
def pressure_coefficient(prim, cgeo, epress, c, div):
    """kg = ((1 - lambda) k + lambda) g_n [m/s^2] of cell c with the earth-pressure
    coefficient k of its velocity divergence div [1/s]."""
    lam = prim[c, P_LAM]
    return ((1.0 - lam) * active_passive(div, epress) + lam) * cgeo[c, C_GN]


@per_item
def divergence(prim, cgeo, egeo, cell_edges, cell_edge_side, edge_cells, bounds, inflow_state, c):
    """The Green-Gauss velocity divergence [1/s] of cell c (see the module docstring).
    ``bounds``: the edge ranges (n_interior, n_wall_end, inflow_start): edges below
    n_interior are interior, below n_wall_end walls, from inflow_start on inflow edges,
    the rest open."""
    n_interior, n_wall_end, inflow_start = bounds
    u1 = prim[c, P_U1]
    u2 = prim[c, P_U2]
    if u1 == 0.0 and u2 == 0.0:
        return 0.0
    div = 0.0
    scale = 0.0  # sum of |u_n| |e| [m^2/s]: the size of the divergence's round-off
    for k in range(3):
        e = cell_edges[c, k]
        length = egeo[e, E_LEN]
        if e < n_interior:
            left = edge_cells[e, 0]
            right = edge_cells[e, 1]
            unl, _ = to_edge(prim[left, P_U1], prim[left, P_U2], egeo[e, E_NL1], egeo[e, E_NL2])
            unr, _ = to_edge(prim[right, P_U1], prim[right, P_U2], egeo[e, E_NR1], egeo[e, E_NR2])
            flux = 0.5 * length * (unl + unr)
            if cell_edge_side[c, k] == 1:
                flux = -flux
        elif e < n_wall_end:
            flux = 0.0  # a wall reflects the normal velocity: its mean is 0
        else:
            un, _ = to_edge(u1, u2, egeo[e, E_NL1], egeo[e, E_NL2])
            if e >= inflow_start:
                i = e - inflow_start
                flux = 0.5 * length * (un + inflow_state[i, IN_UN]) if inflow_state[i, IN_H] > H_EPS else 0.0
            else:
                flux = length * un if un >= 0.0 and prim[c, P_H] > H_EPS else 0.0
        div += flux
        scale += abs(flux)
    return div / cgeo[c, C_AREA] if abs(div) > DIV_ROUND_OFF * scale else 0.0
