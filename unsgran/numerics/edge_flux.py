"""The flux of one interior edge and what it stores per edge.

Fractional step: the homogeneous Riemann flux between the two centroid states
(:func:`plain_edge`). Wave propagation, both orders: the fluctuation into each side is
``F(q_eL, q_eR) - f(q_c) + s_c`` (:func:`midpoint_edge`), with F the Riemann flux between
the two sides' states at the edge and s_c the gravity and bed source of the half cell
between the centroid and the edge; first order takes the balanced edge states of
:func:`balanced_state`, second order the reconstructed midpoint states.
"""

from __future__ import annotations

from unsgran.jit import per_item
from unsgran.layout import (
    C_B,
    C_GN,
    C_INRAD,
    C_PHI,
    E_B,
    E_DIST,
    E_LEN,
    E_NL1,
    E_NL2,
    E_NR1,
    E_NR2,
    E_PHI,
    F_DIV,
    F_DL,
    F_DR,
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
    P_LAM,
    P_P,
    P_U1,
    P_U2,
    PH_VISC,
    RE_H,
    RE_P,
    RE_UN,
    RE_UT,
)
from unsgran.numerics.frame import from_edge, to_edge
from unsgran.numerics.riemann import physical_flux, riemann


@per_item
def plain_edge(e, prim, cgeo, egeo, edge_cells, h_dry, phys, solver, eflux, rate):
    """First-order edge of the fractional-step scheme: the homogeneous Riemann problem
    between the two centroid states (``solver``: the Riemann solver's kind,
    :data:`unsgran.numerics.riemann.SOLVERS`)."""
    left = edge_cells[e, 0]
    right = edge_cells[e, 1]
    length = egeo[e, E_LEN]
    nl1 = egeo[e, E_NL1]
    nl2 = egeo[e, E_NL2]
    nr1 = egeo[e, E_NR1]
    nr2 = egeo[e, E_NR2]
    hl = prim[left, P_H]
    hr = prim[right, P_H]
    unl, utl = to_edge(prim[left, P_U1], prim[left, P_U2], nl1, nl2)
    unr, utr = to_edge(prim[right, P_U1], prim[right, P_U2], nr1, nr2)
    pl = prim[left, P_P]
    am_h, am_n, am_t, am_p, ap_h, ap_n, ap_t, ap_p, smax = riemann(
        solver, hl, unl, utl, pl, prim[left, P_KG], hr, unr, utr, prim[right, P_P], prim[right, P_KG]
    )
    normals = (nl1, nl2, nr1, nr2)
    fluctuations = (am_n, am_t, ap_n, ap_t)
    store_edge(eflux, e, length, hl * unl + am_h, hl * unl * pl + am_p, fluctuations, normals)
    velocities = (unl, utl, unr, utr)
    sides = (left, right)
    finish_edge(eflux, rate, e, prim, cgeo, egeo, sides, h_dry, phys, velocities, normals, smax)


@per_item
def cell_potential(cgeo, c):
    """Potential Phi_c = g z_c + g_n b_c [m^2/s^2] of the centroid of cell c."""
    return cgeo[c, C_PHI] + cgeo[c, C_GN] * cgeo[c, C_B]


@per_item
def edge_potential(cgeo, egeo, c, e):
    """Potential Phi_e = g z_e + g_n b_e [m^2/s^2] of the midpoint of edge e, with the
    normal gravity of cell c."""
    return egeo[e, E_PHI] + cgeo[c, C_GN] * egeo[e, E_B]


@per_item
def half_cell_source(c, e, h, h_e, cgeo, egeo, fold):
    """Source of the half cell from the centroid of c to the midpoint of edge e, along the
    edge normal: (h_c + h_e)/2 (Phi_e - Phi_c) [m^3/s^2], Phi = g z + g_n b (0 if fold = 0)."""
    return 0.5 * (h + h_e) * fold * (edge_potential(cgeo, egeo, c, e) - cell_potential(cgeo, c))


@per_item
def balanced_state(prim, cgeo, egeo, balance, c, e, phi_star):
    """(h_e, s_c): cell c's first-order thickness at edge e [m] and the source of its half
    cell [m^3/s^2] along the outward normal, for the wave-propagation scheme.

    With alpha = ``balance[c]`` (:func:`unsgran.numerics.balance.hydrostatic_fraction`), the
    hydrostatic part alpha of the potential is balanced against the pressure, the rest is
    applied as the half cell's gravity:

        h_e = max(h - alpha (Phi* - Phi_c) / kg, 0),
        s_c = kg (h^2 - h_e^2) / 2 + (1 - alpha) h (Phi_e - Phi_c),

    with Phi* [m^2/s^2] the higher potential of the two sides (``phi_star``), Phi_c that
    of the centroid and Phi_e that of the edge midpoint. alpha = 1 (a lake at rest, its
    free surface flat) is the hydrostatic reconstruction: both sides see the same state,
    and the pressure difference it leaves is exactly the source, so no wave arises.
    alpha = 0 (a layer of uniform thickness) gives h_e = h and s_c = h (Phi_e - Phi_c),
    whose sum over a triangle's edges is exactly h A grad Phi, the cell's own weight
    along the bed, whatever the mesh.
    """
    h = prim[c, P_H]
    kg = prim[c, P_KG]
    phi_c = cell_potential(cgeo, c)
    alpha = balance[c] if kg > 0.0 else 0.0
    h_e = h
    if alpha > 0.0:
        h_e = max(h - alpha * (phi_star - phi_c) / kg, 0.0)
    source = 0.5 * kg * (h * h - h_e * h_e) + (1.0 - alpha) * h * (edge_potential(cgeo, egeo, c, e) - phi_c)
    return h_e, source


@per_item
def balanced_states(e, prim, cgeo, egeo, edge_cells, balance):
    """First-order wave-propagation edge states: the balanced edge thickness and half-cell
    source of each side (:func:`balanced_state`) with the centroid velocities and pore
    variables, as ``(h_e, u_n, u_t, p, s)`` of the left side then of the right side, the
    arguments :func:`midpoint_edge` takes."""
    left = edge_cells[e, 0]
    right = edge_cells[e, 1]
    phi_star = max(cell_potential(cgeo, left), cell_potential(cgeo, right))
    hle, sl = balanced_state(prim, cgeo, egeo, balance, left, e, phi_star)
    hre, sr = balanced_state(prim, cgeo, egeo, balance, right, e, phi_star)
    unl, utl = to_edge(prim[left, P_U1], prim[left, P_U2], egeo[e, E_NL1], egeo[e, E_NL2])
    unr, utr = to_edge(prim[right, P_U1], prim[right, P_U2], egeo[e, E_NR1], egeo[e, E_NR2])
    return hle, unl, utl, prim[left, P_P], sl, hre, unr, utr, prim[right, P_P], sr


@per_item
def admissible(e, recon):
    """True if both sides' reconstructed thickness at edge e is admissible (not negative);
    otherwise the edge falls back to first order."""
    return not (recon[e, 0, RE_H] < 0.0 or recon[e, 1, RE_H] < 0.0)


@per_item
def reconstructed_states(e, prim, cgeo, egeo, edge_cells, recon, fold):
    """Second-order edge states: the reconstructed midpoint states of both sides (from the
    prepare pass, ``recon``, see :mod:`unsgran.numerics.gradient`) with the sources of the half cells
    between centroid and edge midpoint, (h_c + h_e)/2 (Phi_e - Phi_c) (times ``fold``: 0
    for the fractional-step scheme), as :func:`balanced_states` returns them. A lake at
    rest gives zero on every edge (see :func:`midpoint_edge`)."""
    left = edge_cells[e, 0]
    right = edge_cells[e, 1]
    hle = recon[e, 0, RE_H]
    hre = recon[e, 1, RE_H]
    sl = half_cell_source(left, e, prim[left, P_H], hle, cgeo, egeo, fold)
    sr = half_cell_source(right, e, prim[right, P_H], hre, cgeo, egeo, fold)
    unl, utl, pl = recon[e, 0, RE_UN], recon[e, 0, RE_UT], recon[e, 0, RE_P]
    unr, utr, pr = recon[e, 1, RE_UN], recon[e, 1, RE_UT], recon[e, 1, RE_P]
    return hle, unl, utl, pl, sl, hre, unr, utr, pr, sr


@per_item
def midpoint_edge(e, prim, cgeo, egeo, edge_cells, h_dry, phys, states, solver, eflux, rate):
    """The edge between the two sides' states at the edge, ``states`` = (h_e, u_n, u_t,
    p, s) of the left side then of the right side (thickness [m], velocities in the edge
    frame [m/s], pore variable, and the source [m^3/s^2] of the side's half cell along
    the normal left -> right, as :func:`half_cell_source`), as :func:`balanced_states`
    and :func:`reconstructed_states` return them.

    Per side the fluctuation is F - f(q_c) + s_c along the cell's outward normal, with F
    the Riemann flux between the two edge states at the same point (no potential between
    them) and f(q_c) the flux of the cell's own centroid state.
    """
    hle, unle, utle, ple, sl, hre, unre, utre, pre, sr = states
    left = edge_cells[e, 0]
    right = edge_cells[e, 1]
    nl1 = egeo[e, E_NL1]
    nl2 = egeo[e, E_NL2]
    nr1 = egeo[e, E_NR1]
    nr2 = egeo[e, E_NR2]
    hl = prim[left, P_H]
    hr = prim[right, P_H]
    kgl = prim[left, P_KG]
    kgr = prim[right, P_KG]
    am_h, am_n, am_t, am_p, ap_h, ap_n, ap_t, ap_p, smax = riemann(
        solver, hle, unle, utle, ple, kgl, hre, unre, utre, pre, kgr
    )
    fe0, fe1, fe2, fe3 = physical_flux(hle, unle, utle, ple, kgl)
    flux_n = fe1 + am_n
    flux_t = fe2 + am_t
    unl, utl = to_edge(prim[left, P_U1], prim[left, P_U2], nl1, nl2)
    unr, utr = to_edge(prim[right, P_U1], prim[right, P_U2], nr1, nr2)
    fl0, fl1, fl2, fl3 = physical_flux(hl, unl, utl, prim[left, P_P], kgl)
    fr0, fr1, fr2, fr3 = physical_flux(hr, unr, utr, prim[right, P_P], kgr)
    length = egeo[e, E_LEN]
    normals = (nl1, nl2, nr1, nr2)
    fluctuations = (flux_n - fl1 + sl, flux_t - fl2, fr1 - flux_n - sr, fr2 - flux_t)
    store_edge(eflux, e, length, fe0 + am_h, fe3 + am_p, fluctuations, normals)
    eflux[e, F_DL] = length * am_n
    eflux[e, F_DR] = length * ap_n
    velocities = (unl, utl, unr, utr)
    sides = (left, right)
    finish_edge(eflux, rate, e, prim, cgeo, egeo, sides, h_dry, phys, velocities, normals, smax)


@per_item
def store_edge(eflux, e, length, mass_flux, pore_flux, fluctuations, normals):
    """Store edge e's fluxes per unit length [m^2/s] times its length: the mass and pore
    fluxes left -> right and the momentum ``fluctuations`` (normal and tangential into the
    left side, then into the right side, edge frame), rotated into each side's frame with
    ``normals`` (nl1, nl2, nr1, nr2)."""
    am_n, am_t, ap_n, ap_t = fluctuations
    nl1, nl2, nr1, nr2 = normals
    ml1, ml2 = from_edge(am_n, am_t, nl1, nl2)
    mr1, mr2 = from_edge(ap_n, ap_t, nr1, nr2)
    eflux[e, F_MASS] = length * mass_flux
    eflux[e, F_PORE] = length * pore_flux
    eflux[e, F_ML1] = length * ml1
    eflux[e, F_ML2] = length * ml2
    eflux[e, F_MR1] = length * mr1
    eflux[e, F_MR2] = length * mr2


@per_item
def driving_stress(prim, cgeo, c):
    """g_n h (1 - lambda) [m^2/s^2]: the effective normal stress per density without curvature."""
    return cgeo[c, C_GN] * prim[c, P_H] * (1.0 - prim[c, P_LAM])


@per_item
def finish_edge(eflux, rate, e, prim, cgeo, egeo, sides, h_dry, phys, velocities, normals, smax):
    """Edge means for the cell gradients, viscous momentum exchange, and the edge's rate.

    ``sides``: the left and right cell; ``velocities``: (unl, utl, unr, utr) [m/s], both
    sides' velocities in the edge frame; ``normals``: (nl1, nl2, nr1, nr2); ``smax``: the
    fastest wave speed [m/s]. The edge's rate [1/s] is smax over the smaller inradius.

    Viscous diffusion v_f mu h lap(u) / rho is explicit: two-point differences of the
    velocity across the edge (in the edge frame, shared by both sides) times each side's
    own thickness; it adds 2 nu / r^2 to the edge's stability rate.
    """
    left, right = sides
    unl, utl, unr, utr = velocities
    nl1, nl2, nr1, nr2 = normals
    length = egeo[e, E_LEN]
    rate_scale = 1.0 / min(cgeo[left, C_INRAD], cgeo[right, C_INRAD])
    wave_rate = smax * rate_scale
    eflux[e, F_DIV] = 0.5 * length * (unl + unr)
    eflux[e, F_UT] = 0.5 * length * (utl + utr)
    eflux[e, F_SIG] = 0.5 * length * (driving_stress(prim, cgeo, left) + driving_stress(prim, cgeo, right))
    nu = phys[PH_VISC]
    hl = prim[left, P_H]
    hr = prim[right, P_H]
    if nu > 0.0 and hl > h_dry and hr > h_dry:
        k = nu * length / egeo[e, E_DIST]
        dun = unr - unl
        dut = utr - utl
        a1, a2 = from_edge(dun, dut, nl1, nl2)
        b1, b2 = from_edge(dun, dut, nr1, nr2)
        eflux[e, F_ML1] -= k * hl * a1  # the cell pass subtracts fluctuations
        eflux[e, F_ML2] -= k * hl * a2
        eflux[e, F_MR1] += k * hr * b1
        eflux[e, F_MR2] += k * hr * b2
        wave_rate += 2.0 * nu * rate_scale * rate_scale
    rate[e] = wave_rate


@per_item
def blocked(h, un, wet, dry, cgeo):
    """True if the wet cell's free-surface head (plus its velocity head towards the dry
    cell) stays below the dry cell's bed, so its material cannot enter it."""
    gn = cgeo[wet, C_GN]
    head = cgeo[wet, C_PHI] + gn * (h + cgeo[wet, C_B]) + 0.5 * max(un, 0.0) ** 2
    return head < cgeo[dry, C_PHI] + cgeo[dry, C_GN] * cgeo[dry, C_B]
