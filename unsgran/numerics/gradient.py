"""The second-order reconstruction: limited linear reconstruction of every wet cell at
the midpoints of its edges (:func:`reconstruct_cell`, which the prepare pass of
:mod:`unsgran.numerics.prepare` calls for every wet cell).

Barth-Jespersen-limited least-squares gradients of eta (or h), u1, u2 and p per cell;
neighbour velocities are carried into the cell's frame through the shared edge frame.
The limiter keeps every edge-midpoint value within the range of the cell and its
neighbours (no new extrema). Writes, per edge and side (0: the edge's left cell, 1:
its right cell), the midpoint state in the edge frame (``recon``, see ``RE_*`` in
:mod:`unsgran.layout`): the thickness h_e = eta_e - Phi_e / kg [m] (negative
where the reconstruction is not admissible; the edge then stays first order), the
normal (left -> right) and tangential velocity [m/s] and the pore variable. The free-
surface head eta = h + Phi/kg is reconstructed (``fold`` = 1, wave propagation; a lake
at rest, eta constant, gives equal states on both sides) where the thickness it gives
stays within the local range (:func:`hydrostatic_fits`), else h itself, as always at
fold = 0 (fractional step). ``pore`` False: the material has no pore variable (it is 0
everywhere), which is then not reconstructed. Dry cells write nothing (their edges stay
first order).
"""

from __future__ import annotations

from unsgran.jit import per_item
from unsgran.layout import (
    E_NL1,
    E_NL2,
    E_NR1,
    E_NR2,
    P_H,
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
from unsgran.numerics.balance import ROUND_OFF, fraction, fraction_sums
from unsgran.numerics.edge_flux import cell_potential, edge_potential
from unsgran.numerics.frame import from_edge, to_edge


@per_item
def reconstruct_cell(c, prim, cgeo, cell_edges, cell_edge_side, edge_cells, egeo, rgeo, how, kg, recon):
    """The limited reconstruction of one wet cell c, of pressure coefficient kg [m/s^2], at
    its three edges (see the module docstring). ``how`` = (h_dry, fold, pore): the dry
    thickness [m], 1 to reconstruct the head (wave propagation) or 0 for h, and whether
    the material has a pore variable. Returns the cell's hydrostatic fraction alpha
    (:func:`unsgran.numerics.balance.hydrostatic_fraction`, the same number), whose sums
    it accumulates in its loop over the neighbours with wave propagation (1 without).

    One kg, the cell's own, serves for its neighbours' heads too: with each cell's own kg
    the potential term Phi/kg (metres, against millimetres of h) would differ between
    cells whose earth-pressure coefficients differ, and the limited gradient would carry
    that difference into h at the edges.
    """
    h_dry, fold, pore = how
    inv_kg = fold / kg  # 1/kg [s^2/m] for the head; 0: h itself
    own_h = prim[c, P_H]
    phi_c = cell_potential(cgeo, c)
    own0 = own_h + phi_c * inv_kg  # the head eta_c = h_c + Phi_c / kg
    fits = fold != 0.0 and kg > 0.0  # alpha's fit (unsgran.numerics.balance), in this loop
    a_num = a_den = 0.0
    own1 = prim[c, P_U1]
    own2 = prim[c, P_U2]
    own3 = prim[c, P_P]
    lo0 = hi0 = own0
    lo_h = hi_h = own_h
    lo_phi = hi_phi = own0 - own_h  # Phi_c / kg, then the range of Phi / kg [m]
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
        if fits:
            a_num, a_den = fraction_sums(a_num, a_den, h_o, rgeo[c, k, R_PHI_NBR], own_h, phi_c, kg, h_dry)
        phi_o = rgeo[c, k, R_PHI_NBR] * inv_kg
        v0 = h_o + phi_o  # the head of o
        if side == 0:
            un, ut = to_edge(prim[o, P_U1], prim[o, P_U2], egeo[e, E_NR1], egeo[e, E_NR2])
            v1, v2 = from_edge(un, ut, egeo[e, E_NL1], egeo[e, E_NL2])
        else:
            un, ut = to_edge(prim[o, P_U1], prim[o, P_U2], egeo[e, E_NL1], egeo[e, E_NL2])
            v1, v2 = from_edge(un, ut, egeo[e, E_NR1], egeo[e, E_NR2])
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
        if pore:  # 8 % of the pass where there is none (a dry material: p = 0)
            v3 = prim[o, P_P]
            g30 += w1 * (v3 - own3)
            g31 += w2 * (v3 - own3)
            lo3 = min(lo3, v3)
            hi3 = max(hi3, v3)
    # Phi_e / kg at the three edge midpoints [m]
    pe0 = edge_potential(cgeo, egeo, c, cell_edges[c, 0]) * inv_kg
    pe1 = edge_potential(cgeo, egeo, c, cell_edges[c, 1]) * inv_kg
    pe2 = edge_potential(cgeo, egeo, c, cell_edges[c, 2]) * inv_kg
    a0 = barth_jespersen(c, rgeo, g00, g01, own0, lo0, hi0)
    if fold != 0.0 and not hydrostatic_fits(
        c, rgeo, own0, a0 * g00, a0 * g01, pe0, pe1, pe2, lo_h, hi_h, lo_phi, hi_phi, dry
    ):
        # The limited head would put h outside the range of the cell and its neighbours
        # by more than a lake at rest does: reconstruct h itself.
        a0 = barth_jespersen(c, rgeo, gh0, gh1, own_h, lo_h, hi_h)
        g00 = gh0
        g01 = gh1
        own0 = own_h
        pe0 = pe1 = pe2 = 0.0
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
        pe = pe0 if k == 0 else (pe1 if k == 1 else pe2)
        recon[e, side, RE_H] = own0 + g00 * d1 + g01 * d2 - pe
        u1 = own1 + g10 * d1 + g11 * d2
        u2 = own2 + g20 * d1 + g21 * d2
        if side == 0:
            un, ut = to_edge(u1, u2, egeo[e, E_NL1], egeo[e, E_NL2])
        else:
            un, ut = to_edge(u1, u2, egeo[e, E_NR1], egeo[e, E_NR2])
        recon[e, side, RE_UN] = un
        recon[e, side, RE_UT] = ut
        recon[e, side, RE_P] = own3 + g30 * d1 + g31 * d2
    return fraction(a_num, a_den)


@per_item
def hydrostatic_fits(c, rgeo, own0, ge1, ge2, pe0, pe1, pe2, lo_h, hi_h, lo_phi, hi_phi, dry):
    """True if the head reconstruction (own0 [m] at the centroid, limited gradient (ge1,
    ge2), Phi_e/kg [m] pe0..pe2 at the midpoints) keeps the thickness at every edge
    midpoint within [lo_h, hi_h], the range of h over the cell and its neighbours,
    widened by as much as a lake at rest needs.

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
        pe = pe0 if k == 0 else (pe1 if k == 1 else pe2)
        h_e = own0 + ge1 * rgeo[c, k, R_D1] + ge2 * rgeo[c, k, R_D2] - pe
        if dry & (1 << k):
            # An edge to a dry cell stays first order, but its midpoint thickness may be
            # negative only where the bed there lies above the cell's own head (a
            # shoreline, emerged bed): below it, the head falls faster than the bed
            # towards the dry side, and the other edges then carry more than the cell holds.
            if h_e < -ROUND_OFF * (abs(own0) + abs(pe)) and pe <= own0:
                return False
            continue
        slack = max(pe - hi_phi, lo_phi - pe, 0.0) + ROUND_OFF * (abs(own0) + abs(pe))
        if h_e < lo_h - slack or h_e > hi_h + slack:
            return False
    return True


@per_item
def barth_jespersen(c, rgeo, g1, g2, own, lo, hi):
    """Largest factor in [0, 1] keeping own + factor * g.d_k within [lo, hi] at every edge k.

    That is min(1, min_k b_k / |delta_k|) over the edges with |delta_k| > 1e-300, where
    delta_k = g.d_k and b_k = hi - own if delta_k > 0, own - lo if not (both >= 0). The
    running minimum is kept as a fraction num/den and compared by cross-multiplication:
    one division per call instead of three, and selects rather than jumps on the sign of
    delta (which is random from edge to edge).
    """
    if g1 == 0.0 and g2 == 0.0:
        return 1.0  # a uniform field (the pore variable of a dry material, a lake at rest)
    num = 1.0
    den = 1.0
    up = hi - own
    down = own - lo
    for k in range(3):
        delta = g1 * rgeo[c, k, R_D1] + g2 * rgeo[c, k, R_D2]
        b = up if delta > 0.0 else down
        d = abs(delta)
        if d > 1e-300 and b * den < num * d:  # b / d < num / den
            num = b
            den = d
    return max(num / den, 0.0)
