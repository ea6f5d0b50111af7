"""The second-order reconstruction: limited linear reconstruction of every wet cell at
the midpoints of its edges (:func:`reconstruct_lane`). The prepare pass of
:mod:`unsgran.numerics.prepare` gathers the wet cells of a block into SIMD lanes
(:func:`load_cell`, :mod:`unsgran.numerics.lanes`) and reconstructs them in one loop
(:func:`reconstruct_lanes`), which LLVM compiles to vector instructions: the same IEEE
operations in the same order as one cell at a time, so the results do not depend on
which cells share a vector.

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

# Rows of a cell's lane (:mod:`unsgran.numerics.lanes`; the prepare pass gathers every wet
# cell it reconstructs into one): its own thickness [m], potential Phi_c [m^2/s^2],
# velocities [m/s], pore variable and pressure coefficient kg [m/s^2], then per local
# edge k (LANE_EDGE rows from Q_EDGE + k LANE_EDGE): whether a neighbour is across it (1,
# else 0 and the neighbour's rows are the cell's own values), the neighbour's thickness,
# potential and pore variable, its velocities in the cell's frame, the least-squares
# weights, the offset of the edge midpoint, the midpoint's potential Phi_e [m^2/s^2] and
# the edge normal in the cell's frame.
Q_H, Q_PHI, Q_U1, Q_U2, Q_P, Q_KG, Q_EDGE = 0, 1, 2, 3, 4, 5, 6
K_HAS, K_H, K_PHI, K_V1, K_V2, K_P, K_W1, K_W2, K_D1, K_D2, K_PE, K_N1, K_N2 = range(13)
LANE_EDGE = 13
N_CELL_IN = Q_EDGE + 3 * LANE_EDGE
# Rows of its results: per local edge k (from 4 k) the midpoint state (RE_* order), then alpha
Y_ALPHA = 12
N_CELL_OUT = 13


@per_item
def load_cell(lanes, j, c, prim, cgeo, cell_edges, cell_edge_side, edge_cells, egeo, rgeo, kg):
    """Gather wet cell c, of pressure coefficient kg [m/s^2], into lane j of ``lanes`` =
    (x, y, cells, t), the buffers of thread t: its own values and, per local edge, its
    neighbour's values (the velocities carried into the cell's frame through the shared
    edge frame) and the edge's reconstruction geometry."""
    x, _, cells, t = lanes
    xt = x[t]
    xt[Q_H, j] = prim[c, P_H]
    xt[Q_PHI, j] = cell_potential(cgeo, c)
    xt[Q_U1, j] = prim[c, P_U1]
    xt[Q_U2, j] = prim[c, P_U2]
    xt[Q_P, j] = prim[c, P_P]
    xt[Q_KG, j] = kg
    for k in range(3):
        r = Q_EDGE + k * LANE_EDGE
        e = cell_edges[c, k]
        side = cell_edge_side[c, k]
        o = edge_cells[e, 1 - side]
        if side == 0:
            n1, n2, m1, m2 = egeo[e, E_NL1], egeo[e, E_NL2], egeo[e, E_NR1], egeo[e, E_NR2]
        else:
            n1, n2, m1, m2 = egeo[e, E_NR1], egeo[e, E_NR2], egeo[e, E_NL1], egeo[e, E_NL2]
        if o < 0:  # a mirror ghost with the cell's own values: no difference
            xt[r + K_HAS, j] = 0.0
            xt[r + K_H, j] = prim[c, P_H]
            xt[r + K_V1, j] = prim[c, P_U1]
            xt[r + K_V2, j] = prim[c, P_U2]
            xt[r + K_P, j] = prim[c, P_P]
        else:
            un, ut = to_edge(prim[o, P_U1], prim[o, P_U2], m1, m2)
            v1, v2 = from_edge(un, ut, n1, n2)
            xt[r + K_HAS, j] = 1.0
            xt[r + K_H, j] = prim[o, P_H]
            xt[r + K_V1, j] = v1
            xt[r + K_V2, j] = v2
            xt[r + K_P, j] = prim[o, P_P]
        xt[r + K_PHI, j] = rgeo[c, k, R_PHI_NBR]
        xt[r + K_W1, j] = rgeo[c, k, R_C1]
        xt[r + K_W2, j] = rgeo[c, k, R_C2]
        xt[r + K_D1, j] = rgeo[c, k, R_D1]
        xt[r + K_D2, j] = rgeo[c, k, R_D2]
        xt[r + K_PE, j] = edge_potential(cgeo, egeo, c, e)
        xt[r + K_N1, j] = n1
        xt[r + K_N2, j] = n2
    cells[t, j] = c


@per_item
def reconstruct_lane(xt, yt, j, how):
    """The limited reconstruction of the wet cell in lane j (see the module docstring):
    its midpoint states at its three edges and its hydrostatic fraction alpha
    (:func:`unsgran.numerics.balance.hydrostatic_fraction`, the same number, whose sums
    it accumulates over the neighbours with wave propagation; 1 without), into the
    lane's result rows. ``how`` = (h_dry, fold, pore): the dry thickness [m], 1 to
    reconstruct the head (wave propagation) or 0 for h, and whether the material has a
    pore variable.

    One kg, the cell's own, serves for its neighbours' heads too: with each cell's own kg
    the potential term Phi/kg (metres, against millimetres of h) would differ between
    cells whose earth-pressure coefficients differ, and the limited gradient would carry
    that difference into h at the edges. Every row is read whether a neighbour exists or
    not, and its terms are selected, so that the loop over the lanes has no branches.
    """
    h_dry, fold, pore = how
    kg = xt[Q_KG, j]
    inv_kg = fold / kg  # 1/kg [s^2/m] for the head; 0: h itself
    own_h = xt[Q_H, j]
    phi_c = xt[Q_PHI, j]
    own0 = own_h + phi_c * inv_kg  # the head eta_c = h_c + Phi_c / kg
    fits = fold != 0.0 and kg > 0.0  # alpha's fit (unsgran.numerics.balance), in this loop
    a_num = a_den = 0.0
    own1 = xt[Q_U1, j]
    own2 = xt[Q_U2, j]
    own3 = xt[Q_P, j]
    lo0 = hi0 = own0
    lo_h = hi_h = own_h
    lo_phi = hi_phi = own0 - own_h  # Phi_c / kg, then the range of Phi / kg [m]
    dry = 0  # bit k set: the neighbour across local edge k is dry
    lo1 = hi1 = own1
    lo2 = hi2 = own2
    lo3 = hi3 = own3
    g00 = g01 = gh0 = gh1 = g10 = g11 = g20 = g21 = g30 = g31 = 0.0
    for k in range(3):
        r = Q_EDGE + k * LANE_EDGE
        has = xt[r + K_HAS, j] != 0.0
        h_o = xt[r + K_H, j]
        phi_nbr = xt[r + K_PHI, j]
        v1 = xt[r + K_V1, j]
        v2 = xt[r + K_V2, j]
        v3 = xt[r + K_P, j]
        w1 = xt[r + K_W1, j]
        w2 = xt[r + K_W2, j]
        if has:
            if h_o <= h_dry:
                dry |= 1 << k
            if fits:
                a_num, a_den = fraction_sums(a_num, a_den, h_o, phi_nbr, own_h, phi_c, kg, h_dry)
            phi_o = phi_nbr * inv_kg
            v0 = h_o + phi_o  # the head of the neighbour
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
            if pore:  # a dry material has p = 0 everywhere
                g30 += w1 * (v3 - own3)
                g31 += w2 * (v3 - own3)
                lo3 = min(lo3, v3)
                hi3 = max(hi3, v3)
    r0 = Q_EDGE
    r1 = Q_EDGE + LANE_EDGE
    r2 = Q_EDGE + 2 * LANE_EDGE
    d0 = (xt[r0 + K_D1, j], xt[r0 + K_D2, j])
    d1 = (xt[r1 + K_D1, j], xt[r1 + K_D2, j])
    d2 = (xt[r2 + K_D1, j], xt[r2 + K_D2, j])
    offsets = d0 + d1 + d2
    # Phi_e / kg at the three edge midpoints [m]
    pe0 = xt[r0 + K_PE, j] * inv_kg
    pe1 = xt[r1 + K_PE, j] * inv_kg
    pe2 = xt[r2 + K_PE, j] * inv_kg
    a0 = barth_jespersen(offsets, g00, g01, own0, lo0, hi0)
    if fold != 0.0 and not hydrostatic_fits(
        offsets, own0, a0 * g00, a0 * g01, (pe0, pe1, pe2), (lo_h, hi_h, lo_phi, hi_phi), dry
    ):
        # The limited head would put h outside the range of the cell and its neighbours
        # by more than a lake at rest does: reconstruct h itself.
        a0 = barth_jespersen(offsets, gh0, gh1, own_h, lo_h, hi_h)
        g00 = gh0
        g01 = gh1
        own0 = own_h
        pe0 = pe1 = pe2 = 0.0
    a1 = barth_jespersen(offsets, g10, g11, own1, lo1, hi1)
    a2 = barth_jespersen(offsets, g20, g21, own2, lo2, hi2)
    a3 = barth_jespersen(offsets, g30, g31, own3, lo3, hi3)
    g00 *= a0
    g01 *= a0
    g10 *= a1
    g11 *= a1
    g20 *= a2
    g21 *= a2
    g30 *= a3
    g31 *= a3
    for k in range(3):
        r = Q_EDGE + k * LANE_EDGE
        d1 = xt[r + K_D1, j]
        d2 = xt[r + K_D2, j]
        pe = pe0 if k == 0 else (pe1 if k == 1 else pe2)
        yt[4 * k + RE_H, j] = own0 + g00 * d1 + g01 * d2 - pe
        u1 = own1 + g10 * d1 + g11 * d2
        u2 = own2 + g20 * d1 + g21 * d2
        un, ut = to_edge(u1, u2, xt[r + K_N1, j], xt[r + K_N2, j])
        yt[4 * k + RE_UN, j] = un
        yt[4 * k + RE_UT, j] = ut
        yt[4 * k + RE_P, j] = own3 + g30 * d1 + g31 * d2
    yt[Y_ALPHA, j] = fraction(a_num, a_den)


@per_item
def reconstruct_lanes(lanes, n, how, cell_edges, cell_edge_side, fold, recon, balance):
    """Reconstruct the cells in lanes [0, n) of ``lanes`` = (x, y, cells, t)
    (:func:`reconstruct_lane`, one loop that LLVM compiles to SIMD instructions) and store
    their midpoint states in ``recon`` and, with wave propagation (``fold`` != 0), their
    alpha in ``balance``."""
    if n == 0:
        return
    x, y, cells, t = lanes
    xt = x[t]
    yt = y[t]
    for j in range(n):
        reconstruct_lane(xt, yt, j, how)
    for j in range(n):
        c = cells[t, j]
        for k in range(3):
            e = cell_edges[c, k]
            side = cell_edge_side[c, k]
            for m in range(4):
                recon[e, side, m] = yt[4 * k + m, j]
        if fold != 0.0:
            balance[c] = yt[Y_ALPHA, j]


@per_item
def hydrostatic_fits(offsets, own0, ge1, ge2, pe, ranges, dry):
    """True if the head reconstruction (own0 [m] at the centroid, limited gradient (ge1,
    ge2), ``pe``: Phi_e/kg [m] at the three midpoints, ``offsets``: (d1, d2) of each
    midpoint from the centroid [m], flat) keeps the thickness at every edge midpoint
    within [lo_h, hi_h], the range of h over the cell and its neighbours, widened by as
    much as a lake at rest needs (``ranges`` = (lo_h, hi_h, lo_phi, hi_phi)).

    A lake at rest has h = eta - Phi/kg, so its exact midpoint thickness leaves the
    centroid range exactly where Phi_e/kg at the midpoint leaves [lo_phi, hi_phi], the
    range of Phi/kg [m] over the centroids, and by as much: that is the widening, so
    lakes stay exact. Edges to dry neighbours (bit k of ``dry``) are not checked: they
    stay first order (a lake's shoreline crosses such a cell, and its midpoint thickness
    there is negative).

    It fails where a thin layer on a steep slope meets a thicker one (the back of a
    deposit): the head h + Phi/kg (metres of potential against millimetres of h,
    amplified by 1/k) has an extremum there, the limiter flattens it, and h would jump
    by Delta Phi/kg inside the cell, below the thinnest neighbour upslope and beyond the
    cell's own downslope, where the fast thin layer then drains into a ridge. Unlimited,
    a head dominated by the bed's slope puts h a tenth beyond its range near the crest
    of a thin layer, too.
    """
    lo_h, hi_h, lo_phi, hi_phi = ranges
    ok = True
    for k in range(3):
        p = pe[k]
        h_e = own0 + ge1 * offsets[2 * k] + ge2 * offsets[2 * k + 1] - p
        if dry & (1 << k):
            # An edge to a dry cell stays first order, but its midpoint thickness may be
            # negative only where the bed there lies above the cell's own head (a
            # shoreline, emerged bed): below it, the head falls faster than the bed
            # towards the dry side, and the other edges then carry more than the cell holds.
            if h_e < -ROUND_OFF * (abs(own0) + abs(p)) and p <= own0:
                ok = False
        else:
            slack = max(p - hi_phi, lo_phi - p, 0.0) + ROUND_OFF * (abs(own0) + abs(p))
            if h_e < lo_h - slack or h_e > hi_h + slack:
                ok = False
    return ok


@per_item
def barth_jespersen(offsets, g1, g2, own, lo, hi):
    """Largest factor in [0, 1] keeping own + factor * g.d_k within [lo, hi] at every edge k
    (``offsets``: (d1, d2) of each edge midpoint from the centroid [m], flat).

    That is min(1, min_k b_k / |delta_k|) over the edges with |delta_k| > 1e-300, where
    delta_k = g.d_k and b_k = hi - own if delta_k > 0, own - lo if not (both >= 0). The
    running minimum is kept as a fraction num/den and compared by cross-multiplication:
    one division per call instead of three, and selects rather than jumps on the sign of
    delta (which is random from edge to edge). A uniform field (the pore variable of a
    dry material, a lake at rest) gives 1.
    """
    num = 1.0
    den = 1.0
    up = hi - own
    down = own - lo
    for k in range(3):
        delta = g1 * offsets[2 * k] + g2 * offsets[2 * k + 1]
        b = up if delta > 0.0 else down
        d = abs(delta)
        if d > 1e-300 and b * den < num * d:  # b / d < num / den
            num = b
            den = d
    factor = max(num / den, 0.0)
    return 1.0 if g1 == 0.0 and g2 == 0.0 else factor
