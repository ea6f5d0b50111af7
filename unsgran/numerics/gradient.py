"""The second-order gradient pass: limited linear reconstruction of every wet cell at
the midpoints of its edges.

Kernel templates and helpers; see :mod:`unsgran.numerics.kernels` for how they are bound
and compiled.
"""

from __future__ import annotations

from numba import njit, prange

from unsgran.numerics.edge_flux import head
from unsgran.numerics.layout import (
    C_GN,
    E_B,
    E_NL1,
    E_NL2,
    E_NR1,
    E_NR2,
    E_PHI,
    P_H,
    P_KG,
    P_P,
    P_U1,
    P_U2,
    R_C1,
    R_C2,
    R_D1,
    R_D2,
    R_PHI_NBR,
    RE_H,
    RE_P,
    RE_UN,
    RE_UT,
)
from unsgran.numerics.templates import block, from_edge, n_blocks, template, to_edge

# Relative round-off allowance of the hydrostatic test (head and potential are metres
# against millimetres of h, so their sum carries round-off of that size).
ROUND_OFF = 8 * 2.2e-16


@template(parallel=True)
def gradient_pass(prim, cgeo, cell_edges, cell_edge_side, edge_cells, egeo, rgeo, h_dry, fold, recon):
    """Limited linear reconstruction of every wet cell at the midpoints of its edges.

    Barth-Jespersen-limited least-squares gradients of eta (or h), u1, u2 and p per cell;
    neighbour velocities are carried into the cell's frame through the shared edge frame.
    The limiter keeps every edge-midpoint value within the range of the cell and its
    neighbours (no new extrema). Writes, per edge and side (0: the edge's left cell, 1:
    its right cell), the midpoint state in the edge frame (``recon``, see ``RE_*`` in
    :mod:`unsgran.numerics.layout`): the thickness h_e = eta_e - Phi_e / kg [m] (negative
    where the reconstruction is not admissible; the edge then stays first order), the
    normal (left -> right) and tangential velocity [m/s] and the pore variable. The free-
    surface head eta = h + Phi/kg is reconstructed (``fold`` = 1, wave propagation; a lake
    at rest, eta constant, gives equal states on both sides) where the thickness it gives
    stays within the local range (:func:`hydrostatic_fits`), else h itself, as always at
    fold = 0 (fractional step). Dry cells write nothing (their edges stay first order).
    """
    n_cell = prim.shape[0]
    for b in prange(n_blocks(n_cell)):
        start, stop = block(b, n_cell)
        for c in range(start, stop):
            if prim[c, P_H] > h_dry:
                reconstruct_cell(
                    c, prim, cgeo, cell_edges, cell_edge_side, edge_cells, egeo, rgeo, h_dry, fold, recon
                )


@njit(cache=True, inline="always")
def reconstruct_cell(c, prim, cgeo, cell_edges, cell_edge_side, edge_cells, egeo, rgeo, h_dry, fold, recon):
    """The limited reconstruction of one wet cell c at its three edges (see :func:`gradient_pass`)."""
    kg = prim[c, P_KG]  # one kg for the cell and its neighbours: theirs may differ (k_act/k_pass)
    own0 = head(prim, cgeo, c, fold, kg)
    own_h = prim[c, P_H]
    own1 = prim[c, P_U1]
    own2 = prim[c, P_U2]
    own3 = prim[c, P_P]
    lo0 = hi0 = own0
    lo_h = hi_h = own_h
    lo_phi = hi_phi = own0 - own_h  # Phi_c / kg, then the range of Phi / kg
    dry = 0  # bit k set: the neighbour across local edge k is dry
    lo1 = hi1 = own1
    lo2 = hi2 = own2
    lo3 = hi3 = own3
    g00 = g01 = gh0 = gh1 = g10 = g11 = g20 = g21 = g30 = g31 = 0.0
    for k in range(3):
        e = cell_edges[c, k]
        side = cell_edge_side[c, k]
        o = edge_cells[e, 1 - side]
        if o < 0:
            continue  # mirror ghost with the cell's own values: no difference
        h_o = prim[o, P_H]
        if h_o <= h_dry:
            dry |= 1 << k
        phi_o = fold * rgeo[c, k, R_PHI_NBR] / kg
        v0 = h_o + phi_o  # the head of o (see head)
        if side == 0:
            un, ut = to_edge(prim[o, P_U1], prim[o, P_U2], egeo[e, E_NR1], egeo[e, E_NR2])
            v1, v2 = from_edge(un, ut, egeo[e, E_NL1], egeo[e, E_NL2])
        else:
            un, ut = to_edge(prim[o, P_U1], prim[o, P_U2], egeo[e, E_NL1], egeo[e, E_NL2])
            v1, v2 = from_edge(un, ut, egeo[e, E_NR1], egeo[e, E_NR2])
        v3 = prim[o, P_P]
        w1 = rgeo[c, k, R_C1]
        w2 = rgeo[c, k, R_C2]
        g00 += w1 * (v0 - own0)
        g01 += w2 * (v0 - own0)
        gh0 += w1 * (h_o - own_h)
        gh1 += w2 * (h_o - own_h)
        g10 += w1 * (v1 - own1)
        g11 += w2 * (v1 - own1)
        g20 += w1 * (v2 - own2)
        g21 += w2 * (v2 - own2)
        g30 += w1 * (v3 - own3)
        g31 += w2 * (v3 - own3)
        lo0 = min(lo0, v0)
        hi0 = max(hi0, v0)
        lo_h = min(lo_h, h_o)
        hi_h = max(hi_h, h_o)
        lo_phi = min(lo_phi, phi_o)
        hi_phi = max(hi_phi, phi_o)
        lo1 = min(lo1, v1)
        hi1 = max(hi1, v1)
        lo2 = min(lo2, v2)
        hi2 = max(hi2, v2)
        lo3 = min(lo3, v3)
        hi3 = max(hi3, v3)
    a0 = barth_jespersen(c, rgeo, g00, g01, own0, lo0, hi0)
    if fold != 0.0 and not hydrostatic_fits(
        c, cell_edges, egeo, rgeo, cgeo, kg, own0, a0 * g00, a0 * g01, lo_h, hi_h, lo_phi, hi_phi, dry
    ):
        # The limited head would put h outside the range of the cell and its neighbours
        # by more than the bed's curvature explains: reconstruct h itself.
        a0 = barth_jespersen(c, rgeo, gh0, gh1, own_h, lo_h, hi_h)
        g00 = gh0
        g01 = gh1
        own0 = own_h
        fold = 0.0
    a1 = barth_jespersen(c, rgeo, g10, g11, own1, lo1, hi1)
    a2 = barth_jespersen(c, rgeo, g20, g21, own2, lo2, hi2)
    a3 = barth_jespersen(c, rgeo, g30, g31, own3, lo3, hi3)
    g00 *= a0
    g01 *= a0
    g10 *= a1
    g11 *= a1
    g20 *= a2
    g21 *= a2
    g30 *= a3
    g31 *= a3
    for k in range(3):
        e = cell_edges[c, k]
        side = cell_edge_side[c, k]
        d1 = rgeo[c, k, R_D1]
        d2 = rgeo[c, k, R_D2]
        recon[e, side, RE_H] = own0 + g00 * d1 + g01 * d2 - edge_potential(c, e, cgeo, egeo, fold) / kg
        u1 = own1 + g10 * d1 + g11 * d2
        u2 = own2 + g20 * d1 + g21 * d2
        if side == 0:
            un, ut = to_edge(u1, u2, egeo[e, E_NL1], egeo[e, E_NL2])
        else:
            un, ut = to_edge(u1, u2, egeo[e, E_NR1], egeo[e, E_NR2])
        recon[e, side, RE_UN] = un
        recon[e, side, RE_UT] = ut
        recon[e, side, RE_P] = own3 + g30 * d1 + g31 * d2


@njit(cache=True, inline="always")
def edge_potential(c, e, cgeo, egeo, fold):
    """Potential Phi_e = g z_e + g_n b_e [m^2/s^2] of the midpoint of edge e, with the
    normal gravity of cell c (0 if fold = 0)."""
    return fold * (egeo[e, E_PHI] + cgeo[c, C_GN] * egeo[e, E_B])


@njit(cache=True, inline="always")
def hydrostatic_fits(c, cell_edges, egeo, rgeo, cgeo, kg, own0, ge1, ge2, lo_h, hi_h, lo_phi, hi_phi, dry):
    """True if the head reconstruction (own0 [m] at the centroid, limited gradient (ge1,
    ge2)) keeps the thickness at every edge midpoint within [lo_h, hi_h], the range of h
    over the cell and its neighbours, widened by as much as a lake at rest needs.

    A lake at rest has h = eta - Phi/kg, so its exact midpoint thickness leaves the
    centroid range exactly where Phi_e/kg at the midpoint leaves [lo_phi, hi_phi], the
    range of Phi/kg [m] over the centroids, and by as much: that is the widening, so
    lakes stay exact. Edges to dry neighbours are not checked: they stay first order (a
    lake's shoreline crosses such a cell, and its midpoint thickness there is negative).

    It fails where a thin layer on a steep slope meets a thicker one (the back of a
    deposit): the head h + Phi/kg (metres of potential against millimetres of h,
    amplified by 1/k) has an extremum there, the limiter flattens it, and h would jump
    by Delta Phi/kg inside the cell, below the thinnest neighbour upslope and beyond the
    cell's own downslope, where the fast thin layer then drains into a ridge. Unlimited,
    a head dominated by the bed's slope puts h a tenth beyond its range near the crest
    of a thin layer, too.
    """
    for k in range(3):
        if dry & (1 << k):
            continue  # an edge to a dry cell stays first order: its midpoint state is not used
        e = cell_edges[c, k]
        pe = edge_potential(c, e, cgeo, egeo, 1.0) / kg
        h_e = own0 + ge1 * rgeo[c, k, R_D1] + ge2 * rgeo[c, k, R_D2] - pe
        slack = max(pe - hi_phi, lo_phi - pe, 0.0) + ROUND_OFF * (abs(own0) + abs(pe))
        if h_e < lo_h - slack or h_e > hi_h + slack:
            return False
    return True


@njit(cache=True, inline="always")
def barth_jespersen(c, rgeo, g1, g2, own, lo, hi):
    """Largest factor in [0, 1] keeping own + factor * g.d_k within [lo, hi] at every edge k."""
    if g1 == 0.0 and g2 == 0.0:
        return 1.0  # a uniform field (the pore variable of a dry material, a lake at rest)
    alpha = 1.0
    up = hi - own
    down = lo - own
    for k in range(3):
        delta = g1 * rgeo[c, k, R_D1] + g2 * rgeo[c, k, R_D2]
        # (hi - own) / delta where delta > 1e-300, (lo - own) / delta where delta < -1e-300,
        # written so that it compiles to selects rather than jumps on the sign of delta
        # (which is random from edge to edge): the same result, 1.3x faster gradient pass.
        ratio = (up if delta > 0.0 else down) / delta
        if abs(delta) > 1e-300 and ratio < alpha:  # = min(alpha, ratio)
            alpha = ratio
    return max(alpha, 0.0)
