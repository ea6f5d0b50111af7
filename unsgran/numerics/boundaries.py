"""The boundary edge passes: wall, open and inflow (one per kind of
:mod:`unsgran.boundary_kinds`).
"""

from __future__ import annotations

import math

from numba import njit, prange

from unsgran.jit import per_item
from unsgran.layout import (
    C_INRAD,
    E_LEN,
    E_NL1,
    E_NL2,
    E_NR1,
    E_NR2,
    F_DIV,
    F_MASS,
    F_ML1,
    F_ML2,
    F_MR1,
    F_MR2,
    F_PORE,
    F_SIG,
    F_UT,
    IN_H,
    IN_KG,
    IN_P,
    IN_SIG,
    IN_UN,
    IN_WAVE,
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
from unsgran.numerics.edge_flux import (
    balanced_state,
    cell_potential,
    driving_stress,
    edge_potential,
    half_cell_source,
)
from unsgran.numerics.frame import from_edge, to_edge, zero_edge
from unsgran.numerics.riemann import H_EPS, physical_flux, riemann


@per_item
def wall_side(eflux, rate, e, c, side, prim, cgeo, egeo, h_e, un_e, ut_e, p_e, source, rate_scale, solver):
    """Cell c, on ``side`` of edge e, against a wall there (mirror ghost state): its
    fluctuation F(q_e, q_e mirrored) - f(q_c) + s_c, with q_e = (h_e, un_e, ut_e, p_e)
    its state at the edge (velocity along its outward normal and the tangent, [m/s]) and
    ``source`` [m^3/s^2] the source of its half cell (as :func:`half_cell_source`, along
    the outward normal); ``solver`` is the Riemann solver's kind. No mass or pore flux
    crosses.
    """
    if side == 0:  # the outward normal of c, in its frame
        n1 = egeo[e, E_NL1]
        n2 = egeo[e, E_NL2]
    else:
        n1 = -egeo[e, E_NR1]
        n2 = -egeo[e, E_NR2]
    kg = prim[c, P_KG]
    am_h, am_n, am_t, am_p, ap_h, ap_n, ap_t, ap_p, smax = riemann(
        solver, h_e, un_e, ut_e, p_e, kg, h_e, -un_e, ut_e, p_e, kg
    )
    un, ut = to_edge(prim[c, P_U1], prim[c, P_U2], n1, n2)
    fe0, fe1, fe2, fe3 = physical_flux(h_e, un_e, ut_e, p_e, kg)
    fc0, fc1, fc2, fc3 = physical_flux(prim[c, P_H], un, ut, prim[c, P_P], kg)
    length = egeo[e, E_LEN]
    m1, m2 = from_edge(am_n + fe1 - fc1 + source, am_t + fe2 - fc2, n1, n2)
    for j in range(eflux.shape[1]):
        eflux[e, j] = 0.0
    if side == 0:
        eflux[e, F_ML1] = length * m1
        eflux[e, F_ML2] = length * m2
        eflux[e, F_UT] = length * ut
    else:
        eflux[e, F_MR1] = length * m1
        eflux[e, F_MR2] = length * m2
        eflux[e, F_UT] = -length * ut  # F_UT is along the edge's own normal (left -> right)
    eflux[e, F_SIG] = length * driving_stress(prim, cgeo, c)  # the wall sees the cell's own values
    rate[e] = smax * rate_scale


@njit(cache=True, error_model="numpy")  # few edges: a parallel section would cost more than it saves
def wall_pass(prim, geo, par, buf, start, stop):
    """Reflective (wall) boundary edges [start, stop) (:func:`wall_side`).

    The cell's state at the wall: at second order its reconstructed midpoint state with
    the source of the half cell between the centroid and the wall (``fold`` = 1, wave
    propagation; 0 for the fractional-step scheme); where that is not admissible, and at
    first order, with wave propagation the balanced state of
    :func:`unsgran.numerics.edge_flux.balanced_state` with no other side (Phi* = Phi_c):
    the cell's own state, reflected whole, and the non-hydrostatic part (1 - alpha) of its
    half cell's gravity; with the fractional-step scheme the cell's own state and no
    source. (A wall is no Riemann problem between two potentials: reflecting a state
    lowered to the wall's potential would drop the cell's own momentum flux from the
    reflection, a force towards the wall, which threw thin films up a slope at 8 m/s.)
    So a lake at rest against a wall stays balanced, and a uniform layer along a wall
    feels its whole weight along the bed (without the half cell's share the
    cells along the wall are pushed sideways and the layer takes a thickness pattern).
    """
    cgeo, egeo, edge_cells = geo.cgeo, geo.egeo, geo.edge_cells
    h_dry, second, fold, solver = par.h_dry, par.second, par.fold, par.solver
    balance, recon, eflux, rate = buf.balance, buf.recon, buf.eflux, buf.rate
    for e in range(start, stop):
        c = edge_cells[e, 0]
        h = prim[c, P_H]
        if h <= H_EPS:
            zero_edge(eflux, rate, e)
            continue
        un, ut = to_edge(prim[c, P_U1], prim[c, P_U2], egeo[e, E_NL1], egeo[e, E_NL2])
        scale = 1.0 / cgeo[c, C_INRAD]
        h_e = recon[e, 0, RE_H] if second and h > h_dry else -1.0  # the prepare pass wrote it
        p_e = prim[c, P_P]
        if h_e >= 0.0:
            source = half_cell_source(c, e, h, h_e, cgeo, egeo, fold)
            un, ut, p_e = recon[e, 0, RE_UN], recon[e, 0, RE_UT], recon[e, 0, RE_P]
        elif fold != 0.0:
            h_e, source = balanced_state(prim, cgeo, egeo, balance, c, e, cell_potential(cgeo, c))
        else:
            h_e, source = h, 0.0
        # one call for all three: each Riemann call site compiles every solver
        wall_side(eflux, rate, e, c, 0, prim, cgeo, egeo, h_e, un, ut, p_e, source, scale, solver)


@njit(cache=True, error_model="numpy")  # few edges: a parallel section would cost more than it saves
def open_pass(prim, geo, par, buf, start, stop):
    """Open (free outflow) boundary edges [start, stop): the outside repeats the inside state, so the
    cell's own flux leaves; where the flow points inwards nothing may enter (a wall, with
    the same source).

    With ``fold`` = 1 (wave propagation, whose gravity comes from the edges) the edge
    also carries the source of the half cell between the centroid and the edge,
    h (Phi_e - Phi_c) along the normal, as an interior edge does at second order:
    without it the outlet cells feel only part of their downslope gravity and the
    flow piles up at the outlet.
    """
    cgeo, egeo, edge_cells = geo.cgeo, geo.egeo, geo.edge_cells
    fold, solver, eflux, rate = par.fold, par.solver, buf.eflux, buf.rate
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
        drop = edge_potential(cgeo, egeo, c, e) - cell_potential(cgeo, c)
        if un < 0.0:
            source = fold * h * drop
            wall_side(eflux, rate, e, c, 0, prim, cgeo, egeo, h, un, ut, prim[c, P_P], source, scale, solver)
            continue
        for j in range(eflux.shape[1]):
            eflux[e, j] = 0.0
        source = fold * length * h * drop  # momentum fluctuation into the cell, normal part
        eflux[e, F_ML1] = source * n1
        eflux[e, F_ML2] = source * n2
        eflux[e, F_MASS] = length * h * un
        eflux[e, F_PORE] = length * h * un * prim[c, P_P]
        eflux[e, F_DIV] = length * un
        eflux[e, F_UT] = length * ut
        eflux[e, F_SIG] = length * driving_stress(prim, cgeo, c)
        rate[e] = (un + math.sqrt(prim[c, P_KG] * h)) * scale


@njit(cache=True, error_model="numpy")  # few edges: a parallel section would cost more than it saves
def inflow_pass(prim, geo, par, buf, start, stop, inflow_state):
    """Inflow boundary edges [start, stop): the Riemann problem between the cell's state and the state
    outside, ``inflow_state[e - start]`` (thickness, velocity along the outward normal,
    pore variable, pressure coefficient: ``IN_*`` in :mod:`unsgran.layout`; no velocity
    along the edge), which the stepper sets from the hydrograph at the stage's time.

    The cell's side is its own state at the edge at both orders, with (``fold`` = 1, wave
    propagation) the source of its half cell h (Phi_e - Phi_c), as an open edge has it;
    its fluctuation is F(q_c, q_out) - f(q_c) + s_c as on an interior edge
    (:func:`unsgran.numerics.lanes.lane_fluxes`), and the mass and pore fluxes are
    F's, left (the cell) -> right (outside): negative where material enters. Where the
    flow outside is supercritical into the domain F is the flux of the outside state,
    exactly what the hydrograph prescribes; where it is not, the cell's state takes part
    (a deeper, faster cell can push material back out, which the budget counts). Where
    the outside thickness is 0 the edge is a wall (:func:`wall_side`, as an open edge
    whose flow points inwards). The edge means for the gradients are those of the two
    states; there is no viscous exchange with the outside. The edge's rate is at least
    the hydrograph's fastest wave over the cell's inradius (``IN_WAVE``) while the
    hydrograph runs, also where nothing enters yet: a step from a dry domain is then as
    short as the inflow to come allows, not the whole time to the next output.
    """
    cgeo, egeo, edge_cells = geo.cgeo, geo.egeo, geo.edge_cells
    fold, solver, eflux, rate = par.fold, par.solver, buf.eflux, buf.rate
    for e in range(start, stop):
        c = edge_cells[e, 0]
        i = e - start
        h = prim[c, P_H]
        h_out = inflow_state[i, IN_H]
        scale = 1.0 / cgeo[c, C_INRAD]
        floor = inflow_state[i, IN_WAVE] * scale
        if h <= H_EPS and h_out <= H_EPS:
            zero_edge(eflux, rate, e)
            rate[e] = floor
            continue
        n1 = egeo[e, E_NL1]
        n2 = egeo[e, E_NL2]
        un, ut = to_edge(prim[c, P_U1], prim[c, P_U2], n1, n2)
        source = fold * h * (edge_potential(cgeo, egeo, c, e) - cell_potential(cgeo, c))
        if h_out <= H_EPS:
            wall_side(eflux, rate, e, c, 0, prim, cgeo, egeo, h, un, ut, prim[c, P_P], source, scale, solver)
            rate[e] = max(rate[e], floor)
            continue
        p = prim[c, P_P]
        kg = prim[c, P_KG]
        un_out = inflow_state[i, IN_UN]
        p_out = inflow_state[i, IN_P]
        kg_out = inflow_state[i, IN_KG]
        am_h, am_n, am_t, am_p, ap_h, ap_n, ap_t, ap_p, smax = riemann(
            solver, h, un, ut, p, kg, h_out, un_out, 0.0, p_out, kg_out
        )
        f0, f1, f2, f3 = physical_flux(h, un, ut, p, kg)
        length = egeo[e, E_LEN]
        # the cell's own flux f(q_c) is f here: its fluctuation is the Riemann part am + s_c
        m1, m2 = from_edge(am_n + source, am_t, n1, n2)
        for j in range(eflux.shape[1]):
            eflux[e, j] = 0.0
        eflux[e, F_MASS] = length * (f0 + am_h)
        eflux[e, F_PORE] = length * (f3 + am_p)
        eflux[e, F_ML1] = length * m1
        eflux[e, F_ML2] = length * m2
        eflux[e, F_DIV] = 0.5 * length * (un + un_out)
        eflux[e, F_UT] = 0.5 * length * ut
        eflux[e, F_SIG] = 0.5 * length * (driving_stress(prim, cgeo, c) + inflow_state[i, IN_SIG])
        rate[e] = max(smax * scale, floor)
