"""Static friction of resting material: the per-edge strip test of the wave-propagation
edge pass and the cell-level rest and release passes.

Kernel templates and helpers; see :mod:`unsgran.numerics.kernels` for how they are bound
and compiled.
"""

from __future__ import annotations

from numba import njit, prange

from unsgran.numerics.active import is_quiet, quiet_edge
from unsgran.numerics.edge_flux import half_cell_source, potential_drop
from unsgran.numerics.layout import (
    C_AREA,
    C_GN,
    E_LEN,
    E_NL1,
    E_NL2,
    E_NR1,
    E_NR2,
    F_ML1,
    F_ML2,
    F_MR1,
    F_MR2,
    P_H,
    P_KG,
    P_LAM,
    P_TAUS,
    P_U1,
    P_U2,
    RE_H,
)
from unsgran.numerics.templates import block, earth_pressure_range, n_blocks, template

# Resting layers up to this many times h_dry are held by the edge test alone (rest_pass).
FILM = 100.0


@njit(cache=True, inline="always")
def both_at_rest(prim, left, right):
    return (
        prim[left, P_U1] == 0.0
        and prim[left, P_U2] == 0.0
        and prim[right, P_U1] == 0.0
        and prim[right, P_U2] == 0.0
    )


@template(parallel=False, inline=True)
def rest_force_range(prim, cgeo, left, right, dphi, epress):
    """(z_min, z_max) [m^3/s^2]: the net normal force per unit edge length on the strip
    between two resting centroids, f(q_R) - f(q_L) - dx S, over the earth-pressure
    coefficients admitted at rest (the stress of a Coulomb material at rest is
    indeterminate between the active and the passive value)."""
    hl = prim[left, P_H]
    hr = prim[right, P_H]
    k_min, k_max = earth_pressure_range(epress)
    lo_l, hi_l = rest_pressure_range(prim, cgeo, left, k_min, k_max)
    lo_r, hi_r = rest_pressure_range(prim, cgeo, right, k_min, k_max)
    gravity = 0.5 * (hl + hr) * dphi
    z_min = 0.5 * (lo_r * hr * hr - hi_l * hl * hl) + gravity
    z_max = 0.5 * (hi_r * hr * hr - lo_l * hl * hl) + gravity
    return z_min, z_max


@njit(cache=True, inline="always")
def rest_pressure_range(prim, cgeo, c, k_min, k_max):
    """The pressure coefficient KG = ((1-lambda) k + lambda) g_n [m/s^2] of cell c for the
    smallest and the largest earth-pressure coefficient admitted at rest."""
    lam = prim[c, P_LAM]
    gn = cgeo[c, C_GN]
    return ((1.0 - lam) * k_min + lam) * gn, ((1.0 - lam) * k_max + lam) * gn


@template(parallel=True)
def rest_pass(prim, cgeo, egeo, edge_cells, cell_edges, cell_edge_side, n_interior, n_wall_end, h_dry,
              epress, second, recon, eflux, rate, held, quiet):  # fmt: skip
    """Which resting cells the static friction holds as a whole (``held``: 1 held, 0 not,
    2 not held with its forces weighed flat at order 2; see :func:`rest_held`; quiet
    cells are skipped, :mod:`unsgran.numerics.active`).

    The edge test of :func:`wp_edge` weighs each edge's strip on its own, along the line
    between the centroids, against the full friction of that strip: an edge oblique to
    the slope sees only part of the downslope force, so every edge of a cell can pass
    while the cell, whose friction bounds the force in all directions together, cannot
    hold (a layer on a slope just steeper than the friction angle would never start).
    So per resting wet cell the force of all its edges is summed as a vector: what the
    passes stored, and for each held edge the force it would put on the cell
    (:func:`rest_force`), less what the walls take (their normal reaction, where the
    force pushes into them); the cell is held if that force is within its static
    friction times its area. Moving cells: 0. Films up to FILM times the dry thickness
    (0.1 mm by default, below a grain): 1, as the edge test alone decides (a micron
    residue left on a slope steeper than the friction angle would otherwise stop and
    start without end instead of freezing; its volume is negligible).
    """
    n_cell = prim.shape[0]
    for b in prange(n_blocks(n_cell)):
        start, stop = block(b, n_cell)
        for c in range(start, stop):
            if is_quiet(quiet, c):
                continue
            held[c] = rest_held(prim, cgeo, egeo, edge_cells, cell_edges, cell_edge_side, n_interior,
                                n_wall_end, h_dry, epress, second, recon, eflux, rate, c)  # fmt: skip


@template(parallel=False, inline=True)
def rest_held(prim, cgeo, egeo, edge_cells, cell_edges, cell_edge_side, n_interior, n_wall_end, h_dry,
              epress, second, recon, eflux, rate, c):  # fmt: skip
    """1 if the static friction holds cell c as a whole, else 0, or 2 where its forces were
    weighed flat (see :func:`rest_pass`).

    At order 2 the held edges' forces are those of the reconstructed midpoint states
    (:func:`rest_force`); they balance only summed over all three edges, since each
    carries the cell's own pressure. Where the reconstruction falls back to first order
    at some edge (a negative h_e: a thin cell at a front), every edge is weighed with
    h_e = h (``flat``: only the half cells' gravity), as a mix would leave the pressure
    of the reconstructed edges unbalanced (a 0.13 mm margin cell next to a 2.3 mm cell
    felt 0.91 mm of interface pressure against none at its fronts, more than its
    friction holds, and the margin of a pile at rest spread at 1 m/s).
    """
    if prim[c, P_H] <= FILM * h_dry:
        return 1
    if prim[c, P_U1] != 0.0 or prim[c, P_U2] != 0.0:
        return 0
    flat = False  # order 2: a reconstruction that falls back at some edge is used at none
    if second:
        for k in range(3):
            if recon[cell_edges[c, k], cell_edge_side[c, k], RE_H] < 0.0:
                flat = True
    f1 = 0.0
    f2 = 0.0
    for k in range(3):
        e = cell_edges[c, k]
        side = cell_edge_side[c, k]
        if is_held_edge(prim, edge_cells, n_interior, h_dry, rate, e):
            g1, g2 = rest_force(prim, cgeo, egeo, edge_cells, epress, second, recon, flat, e, side)
            f1 += g1
            f2 += g2
        elif side == 0:  # what the passes stored (the cell pass subtracts fluctuations)
            f1 -= eflux[e, F_ML1]
            f2 -= eflux[e, F_ML2]
        else:
            f1 -= eflux[e, F_MR1]
            f2 -= eflux[e, F_MR2]
    for k in range(3):  # walls take the part of the force that pushes into them
        e = cell_edges[c, k]
        if n_interior <= e < n_wall_end:
            into = f1 * egeo[e, E_NL1] + f2 * egeo[e, E_NL2]
            if into > 0.0:
                f1 -= into * egeo[e, E_NL1]
                f2 -= into * egeo[e, E_NL2]
    if f1 * f1 + f2 * f2 <= (prim[c, P_TAUS] * cgeo[c, C_AREA]) ** 2:
        return 1
    return 2 if flat else 0


@template(parallel=True)
def release_pass(prim, cgeo, egeo, edge_cells, n_interior, h_dry, epress, second, recon, held, eflux,
                 rate, quiet):  # fmt: skip
    """Give the resting cells :func:`rest_pass` does not hold the force of their held edges,
    as momentum only: the edges stay without waves and mass flux, the cell pass weighs
    the force against the friction, and the material moves from the next step on (were
    the edges recomputed instead, a cell the friction still stops would pass mass on
    while at rest, and a deposit would creep)."""
    for b in prange(n_blocks(n_interior)):
        start, stop = block(b, n_interior)
        for e in range(start, stop):
            if quiet_edge(quiet, edge_cells, e):
                continue
            if not is_held_edge(prim, edge_cells, n_interior, h_dry, rate, e):
                continue
            for side in range(2):
                c = edge_cells[e, side]
                if held[c] == 1:
                    continue
                flat = held[c] == 2
                f1, f2 = rest_force(prim, cgeo, egeo, edge_cells, epress, second, recon, flat, e, side)
                if side == 0:
                    eflux[e, F_ML1] = -f1  # the cell pass subtracts fluctuations
                    eflux[e, F_ML2] = -f2
                else:
                    eflux[e, F_MR1] = -f1
                    eflux[e, F_MR2] = -f2


@njit(cache=True, inline="always")
def is_held_edge(prim, edge_cells, n_interior, h_dry, rate, e):
    """True for an interior edge between two wet cells that the rest test of
    :func:`wp_edge` held (no wave). Held edges to a dry cell (a front at rest) are left
    out of the cell-level test: once the cell moves, the dry-bed waves of the edge take
    over; a front pressure given as momentum without the mass the waves would let go
    threw the front cell forward."""
    if e >= n_interior or rate[e] != 0.0:
        return False
    left = edge_cells[e, 0]
    right = edge_cells[e, 1]
    return both_at_rest(prim, left, right) and prim[left, P_H] > h_dry and prim[right, P_H] > h_dry


@template(parallel=False, inline=True)
def rest_force(prim, cgeo, egeo, edge_cells, epress, second, recon, flat, e, side):
    """Force per density [m^4/s^2] of held edge e on the resting cell on ``side``, in its
    frame, as the scheme would apply it (at order 2 with ``flat``: with h_e = h, the half
    cell's gravity only; see :func:`rest_held`).

    Order 2 (:func:`reconstructed_edge`): the pressure of the cell's reconstructed
    midpoint state against its own plus the source of its half cell, (kg/2)(h_e^2 - h_c^2)
    + (h_c + h_e)/2 (Phi_e - Phi_c), along the outward normal (zero for a lake at rest,
    the half cell's own gravity for a uniform layer). Order 1: the edge's strip force
    f(q_R) - f(q_L) - dx S, at the earth-pressure coefficient closest to balance, shared
    between the two cells in proportion to their static friction (half each in a uniform
    layer, as the waves of a resting pair split it; a thin residue next to a thick
    deposit takes little)."""
    c = edge_cells[e, side]
    if side == 0:
        n1 = egeo[e, E_NL1]
        n2 = egeo[e, E_NL2]
    else:
        n1 = egeo[e, E_NR1]
        n2 = egeo[e, E_NR2]
    if second:
        h = prim[c, P_H]
        h_e = recon[e, side, RE_H]
        if h_e < 0.0 or flat:  # as the edge would: first order, the half cell's drop at h
            h_e = h
        source = half_cell_source(c, e, h, h_e, cgeo, egeo, 1.0)
        z = egeo[e, E_LEN] * (0.5 * prim[c, P_KG] * (h_e * h_e - h * h) + source)
        if side == 0:  # outward normal: n for the left cell, -n for the right
            return -z * n1, -z * n2
        return z * n1, z * n2
    left = edge_cells[e, 0]
    right = edge_cells[e, 1]
    dphi, gn_mean = potential_drop(cgeo, left, right)
    z_min, z_max = rest_force_range(prim, cgeo, left, right, dphi, epress)
    capacity = prim[left, P_TAUS] + prim[right, P_TAUS]
    share = prim[c, P_TAUS] / capacity if capacity > 0.0 else 0.5
    z = share * egeo[e, E_LEN] * min(max(0.0, z_min), z_max)
    return -z * n1, -z * n2
