"""The flux of one interior edge and what it stores per edge.

Fractional step: the homogeneous Riemann flux between the two centroid states
(:func:`plain_edge`). Wave propagation, both orders: the fluctuation into each side is
``F(q_eL, q_eR) - f(q_c) + s_c`` (:func:`unsgran.numerics.lanes.lane_fluxes`), with F the
Riemann flux between the two sides' states at the edge and s_c the gravity and bed source
of the half cell between the centroid and the edge; first order takes the balanced edge
states of :func:`balanced_states`, second order the reconstructed midpoint states
(:func:`reconstructed_states`, also the fractional step's second order, without the
source).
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
from unsgran.numerics.riemann import riemann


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
    arguments :func:`unsgran.numerics.lanes.load_lane` takes."""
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
    rest gives zero on every edge (see :func:`unsgran.numerics.lanes.lane_fluxes`)."""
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
def side_fluxes(length, mass_flux, pore_flux, fluctuations, normals):
    """Edge fluxes per unit length [m^2/s] times the edge's length: the mass and pore
    fluxes left -> right and the momentum ``fluctuations`` (normal and tangential into the
    left side, then into the right side, edge frame), rotated into each side's frame with
    ``normals`` (nl1, nl2, nr1, nr2); as (mass, pore, ml1, ml2, mr1, mr2), the columns
    F_MASS to F_MR2 of ``eflux``."""
    am_n, am_t, ap_n, ap_t = fluctuations
    nl1, nl2, nr1, nr2 = normals
    ml1, ml2 = from_edge(am_n, am_t, nl1, nl2)
    mr1, mr2 = from_edge(ap_n, ap_t, nr1, nr2)
    return length * mass_flux, length * pore_flux, length * ml1, length * ml2, length * mr1, length * mr2


@per_item
def store_edge(eflux, e, length, mass_flux, pore_flux, fluctuations, normals):
    """Store edge e's :func:`side_fluxes` in its row of ``eflux``."""
    mass, pore, ml1, ml2, mr1, mr2 = side_fluxes(length, mass_flux, pore_flux, fluctuations, normals)
    eflux[e, F_MASS] = mass
    eflux[e, F_PORE] = pore
    eflux[e, F_ML1] = ml1
    eflux[e, F_ML2] = ml2
    eflux[e, F_MR1] = mr1
    eflux[e, F_MR2] = mr2


@per_item
def driving_stress(prim, cgeo, c):
    """g_n h (1 - lambda) [m^2/s^2]: the effective normal stress per density without curvature."""
    return cgeo[c, C_GN] * prim[c, P_H] * (1.0 - prim[c, P_LAM])


@per_item
def edge_means(length, velocities, sig_l, sig_r):
    """(F_DIV, F_UT, F_SIG): the edge means of the normal and tangential velocity and of
    the driving stress (``velocities`` (unl, utl, unr, utr) [m/s] in the edge frame;
    ``sig_l``, ``sig_r``: :func:`driving_stress` of each side) times the edge's length,
    which the cell gradients sum."""
    unl, utl, unr, utr = velocities
    return 0.5 * length * (unl + unr), 0.5 * length * (utl + utr), 0.5 * length * (sig_l + sig_r)


@per_item
def viscous_exchange(eflux, rate, e, k, nu, sides, velocities, normals, rate_scale):
    """Add the viscous momentum exchange to edge e's fluctuations and its stability rate
    2 nu / r^2 to its rate: two-point differences of the velocity across the edge (in
    the edge frame, shared by both sides, ``velocities`` (unl, utl, unr, utr) [m/s]) times
    each side's own thickness (``sides``: (h_l, h_r) [m]), with k = nu L / d [m^3/s] (nu
    [m^2/s] the viscosity, L the edge length, d the distance of the centroids) and
    ``rate_scale`` 1 / the smaller inradius [1/m]."""
    unl, utl, unr, utr = velocities
    nl1, nl2, nr1, nr2 = normals
    hl, hr = sides
    dun = unr - unl
    dut = utr - utl
    a1, a2 = from_edge(dun, dut, nl1, nl2)
    b1, b2 = from_edge(dun, dut, nr1, nr2)
    eflux[e, F_ML1] -= k * hl * a1  # the cell pass subtracts fluctuations
    eflux[e, F_ML2] -= k * hl * a2
    eflux[e, F_MR1] += k * hr * b1
    eflux[e, F_MR2] += k * hr * b2
    rate[e] += 2.0 * nu * rate_scale * rate_scale


@per_item
def finish_edge(eflux, rate, e, prim, cgeo, egeo, sides, h_dry, phys, velocities, normals, smax):
    """Edge means for the cell gradients (:func:`edge_means`), viscous momentum exchange
    (:func:`viscous_exchange`), and the edge's rate.

    ``sides``: the left and right cell; ``velocities``: (unl, utl, unr, utr) [m/s], both
    sides' velocities in the edge frame; ``normals``: (nl1, nl2, nr1, nr2); ``smax``: the
    fastest wave speed [m/s]. The edge's rate [1/s] is smax over the smaller inradius.

    Viscous diffusion v_f mu h lap(u) / rho is explicit: two-point differences of the
    velocity across the edge times each side's own thickness, between two sides thicker
    than ``h_dry``.
    """
    left, right = sides
    length = egeo[e, E_LEN]
    rate_scale = 1.0 / min(cgeo[left, C_INRAD], cgeo[right, C_INRAD])
    sig_l = driving_stress(prim, cgeo, left)
    div, ut, sig = edge_means(length, velocities, sig_l, driving_stress(prim, cgeo, right))
    eflux[e, F_DIV] = div
    eflux[e, F_UT] = ut
    eflux[e, F_SIG] = sig
    rate[e] = smax * rate_scale
    nu = phys[PH_VISC]
    hl = prim[left, P_H]
    hr = prim[right, P_H]
    if nu > 0.0 and hl > h_dry and hr > h_dry:
        k = nu * length / egeo[e, E_DIST]
        viscous_exchange(eflux, rate, e, k, nu, (hl, hr), velocities, normals, rate_scale)


@per_item
def blocked(h, un, wet, dry, cgeo):
    """True if the wet cell's free-surface head (plus its velocity head towards the dry
    cell) stays below the dry cell's bed, so its material cannot enter it."""
    gn = cgeo[wet, C_GN]
    head = cgeo[wet, C_PHI] + gn * (h + cgeo[wet, C_B]) + 0.5 * max(un, 0.0) ** 2
    return head < cgeo[dry, C_PHI] + cgeo[dry, C_GN] * cgeo[dry, C_B]
