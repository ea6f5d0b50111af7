"""The wall and open boundary edge passes.

Kernel templates and helpers; see :mod:`unsgran.numerics.kernels` for how they are bound
and compiled.
"""

from __future__ import annotations

import math

from numba import prange

from unsgran.numerics.edge_flux import driving_stress, half_cell_source
from unsgran.numerics.layout import (
    C_B,
    C_GN,
    C_INRAD,
    C_PHI,
    E_B,
    E_LEN,
    E_NL1,
    E_NL2,
    E_PHI,
    F_DIV,
    F_MASS,
    F_ML1,
    F_ML2,
    F_MR1,
    F_MR2,
    F_PORE,
    F_SIG,
    F_UT,
    P_H,
    P_KG,
    P_P,
    P_U1,
    P_U2,
    RE_H,
    RE_P,
    RE_UN,
    RE_UT,
)
from unsgran.numerics.riemann import H_EPS, physical_flux
from unsgran.numerics.templates import from_edge, riemann, template, to_edge, zero_edge


@template(parallel=False)
def wall_edge(eflux, rate, e, h, un, ut, p, kg, sig, length, n1, n2, rate_scale, side):
    """Reflect one side off the edge (mirror ghost state); no mass or pore flux crosses.

    ``side`` 0 writes the fluctuation into the left cell, 1 into the right cell (whose
    normal components were passed negated, so the result is negated back).
    """
    am_h, am_n, am_t, am_p, ap_h, ap_n, ap_t, ap_p, smax = riemann(
        h, un, ut, p, kg, h, -un, ut, p, kg, 0.0, 0.0
    )
    m1, m2 = from_edge(am_n, am_t, n1, n2)
    for j in range(eflux.shape[1]):
        eflux[e, j] = 0.0
    if side == 0:
        eflux[e, F_ML1] = length * m1
        eflux[e, F_ML2] = length * m2
        eflux[e, F_UT] = length * ut
    else:
        eflux[e, F_MR1] = -length * m1
        eflux[e, F_MR2] = -length * m2
        eflux[e, F_UT] = -length * ut
    eflux[e, F_SIG] = length * sig  # the wall sees the cell's own values (no normal flow)
    rate[e] = smax * rate_scale


@template(parallel=False)  # few edges: a parallel section would cost more than it saves
def wall_pass(prim, cgeo, egeo, edge_cells, start, stop, h_dry, recon, second, fold, eflux, rate):
    """Reflective (wall) boundary edges.

    At second order the wall reflects the cell's reconstructed midpoint state, and the
    cell's fluctuation is that of the reflection plus f(q_e) - f(q_c) and, with ``fold``
    = 1 (wave propagation), the source of the half cell between the centroid and the
    wall, as at an interior edge (:func:`reconstructed_edge`): a lake at rest against the
    wall stays balanced, and a uniform layer flowing along a wall feels its whole
    gravity (without the half cell's share the cells along the wall are pushed sideways
    and the layer takes a thickness pattern).
    """
    for e in range(start, stop):
        c = edge_cells[e, 0]
        h = prim[c, P_H]
        if h <= H_EPS:
            zero_edge(eflux, rate, e)
            continue
        n1 = egeo[e, E_NL1]
        n2 = egeo[e, E_NL2]
        un, ut = to_edge(prim[c, P_U1], prim[c, P_U2], n1, n2)
        kg = prim[c, P_KG]
        length = egeo[e, E_LEN]
        sig = driving_stress(prim, cgeo, c)
        scale = 1.0 / cgeo[c, C_INRAD]
        h_e = recon[e, 0, RE_H] if second and h > h_dry else -1.0  # the gradient pass wrote it
        if h_e >= 0.0:
            un_e = recon[e, 0, RE_UN]
            ut_e = recon[e, 0, RE_UT]
            p_e = recon[e, 0, RE_P]
            wall_edge(eflux, rate, e, h_e, un_e, ut_e, p_e, kg, sig, length, n1, n2, scale, 0)
            fe0, fe1, fe2, fe3 = physical_flux(h_e, un_e, ut_e, p_e, kg)
            fc0, fc1, fc2, fc3 = physical_flux(h, un, ut, prim[c, P_P], kg)
            source = half_cell_source(c, e, h, h_e, cgeo, egeo, fold)
            d1, d2 = from_edge(fe1 - fc1 + source, fe2 - fc2, n1, n2)
            eflux[e, F_ML1] += length * d1
            eflux[e, F_ML2] += length * d2
        else:
            wall_edge(eflux, rate, e, h, un, ut, prim[c, P_P], kg, sig, length, n1, n2, scale, 0)


@template(parallel=False)  # few edges: a parallel section would cost more than it saves
def open_pass(prim, cgeo, egeo, edge_cells, start, stop, fold, eflux, rate):
    """Open (free outflow) boundary edges: the outside repeats the inside state, so the
    cell's own flux leaves; where the flow points inwards nothing may enter (a wall).

    With ``fold`` = 1 (wave propagation, whose gravity comes from the edges) the edge
    also carries the source of the half cell between the centroid and the edge,
    h (Phi_e - Phi_c) along the normal, as an interior edge does at second order:
    without it the outlet cells feel only part of their downslope gravity and the
    flow piles up at the outlet.
    """
    for e in prange(start, stop):
        c = edge_cells[e, 0]
        h = prim[c, P_H]
        if h <= H_EPS:
            zero_edge(eflux, rate, e)
            continue
        n1 = egeo[e, E_NL1]
        n2 = egeo[e, E_NL2]
        length = egeo[e, E_LEN]
        un, ut = to_edge(prim[c, P_U1], prim[c, P_U2], n1, n2)
        scale = 1.0 / cgeo[c, C_INRAD]
        if un < 0.0:
            sig = driving_stress(prim, cgeo, c)
            wall_edge(eflux, rate, e, h, un, ut, prim[c, P_P], prim[c, P_KG], sig, length, n1, n2, scale, 0)
            continue
        for j in range(eflux.shape[1]):
            eflux[e, j] = 0.0
        gn = cgeo[c, C_GN]
        drop = egeo[e, E_PHI] + gn * egeo[e, E_B] - cgeo[c, C_PHI] - gn * cgeo[c, C_B]
        source = fold * length * h * drop  # momentum fluctuation into the cell, normal part
        eflux[e, F_ML1] = source * n1
        eflux[e, F_ML2] = source * n2
        eflux[e, F_MASS] = length * h * un
        eflux[e, F_PORE] = length * h * un * prim[c, P_P]
        eflux[e, F_DIV] = length * un
        eflux[e, F_UT] = length * ut
        eflux[e, F_SIG] = length * driving_stress(prim, cgeo, c)
        rate[e] = (un + math.sqrt(prim[c, P_KG] * h)) * scale
