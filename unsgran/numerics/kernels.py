"""Kernel templates: the edge and cell passes of one time step.

These are plain Python functions written against a few free names — the plug-in seams:

- ``riemann``: an edge solver of :mod:`unsgran.numerics.riemann`;
- ``basal_stress``: a rheology of :mod:`unsgran.physics.rheology`;
- ``earth_pressure``: an earth-pressure law of :mod:`unsgran.physics.earth_pressure`
  (with ``earth_pressure_range``, the coefficients it admits at rest);
- ``pore_ratio`` and ``pore_relax``: a pore-pressure closure of :mod:`unsgran.physics.pore`.

The two schemes share one binding: they differ in the interior edge pass and in the
weight ``phys[PH_SOURCE]`` of the explicit cell source (0 for wave propagation, which
folds gravity into the edge flux differences).

:mod:`unsgran.numerics.bind` binds the names once per run configuration by writing a
small module that imports the chosen functions under these names and compiles these
templates with Numba there (``cache=True``, so a second run starts from the cache).
Nothing is chosen by branching inside the loops.

Passes of a step (all race-free; the parallel ones split their items into blocks that
are spread over the threads, see :func:`n_blocks`):
0. at order 2, the gradient pass (parallel over cells): the limited linear reconstruction
   of every wet cell, written as midpoint states per edge and side (``recon``);
1. edge passes (interior, wall, open; parallel over edges): per edge the mass and pore
   fluxes left -> right and the momentum fluctuations into each side, from the states
   rotated into the edge frame;
2. the CFL time step from the edge wave speeds;
3. the cell pass (parallel over cells): gather the three edges, apply the explicit
   sources and basal friction (which never reverses the velocity), update primitives.
If the cell pass finds a negative thickness, ``drain_outflows`` scales down the outflows
of the cells that would empty (mass stays conserved) and the cell pass is redone.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from unsgran.numerics.layout import (
    C_AREA,
    C_B,
    C_GN,
    C_INRAD,
    C_K11,
    C_K12,
    C_K22,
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
    HP,
    HU,
    HV,
    P_DIV,
    P_H,
    P_KG,
    P_LAM,
    P_P,
    P_TAUS,
    P_U1,
    P_U2,
    PH_DRAG,
    PH_INT,
    PH_SOURCE,
    PH_VISC,
    R_C1,
    R_C2,
    R_D1,
    R_D2,
    R_PHI_NBR,
    RE_H,
    RE_P,
    RE_UN,
    RE_UT,
    H,
)
from unsgran.numerics.riemann import H_EPS, physical_flux
from unsgran.physics.entrainment import erosion_rate
from unsgran.physics.sources import gravity_source

# Placeholders for the seams; bind.py replaces them by real Numba functions.
riemann = basal_stress = earth_pressure = earth_pressure_range = pore_ratio = pore_relax = None

TEMPLATES: dict[str, tuple[bool, bool]] = {}  # template name -> (parallel, inline)


def template(parallel: bool, inline: bool = False):
    """Mark a function as a kernel template to be compiled by :mod:`unsgran.numerics.bind`."""

    def mark(fn):
        TEMPLATES[fn.__name__] = (parallel, inline)
        return fn

    return mark


@njit(cache=True, inline="always")
def to_edge(u1, u2, n1, n2):
    """Cell-frame velocity -> (normal, tangential) components for edge normal (n1, n2)."""
    return u1 * n1 + u2 * n2, -u1 * n2 + u2 * n1


@njit(cache=True, inline="always")
def from_edge(vn, vt, n1, n2):
    """(normal, tangential) components -> cell-frame components."""
    return vn * n1 - vt * n2, vn * n2 + vt * n1


# Load-balanced parallel loops: items (edges or cells) per block, and blocks per group.
BLOCK = 256
SPREAD = 16


@njit(cache=True, inline="always")
def n_blocks(n):
    """Iterations of a load-balanced parallel loop over n items: ``for b in prange(n_blocks(n))``,
    each iteration covering the items :func:`block` gives it.

    Numba's ``prange`` hands each thread one contiguous run of iterations. Where the work
    per item varies along the numbering (dry cells and edges take shortcuts, and the
    space-filling-curve numbering keeps a wet region together), a contiguous split gives
    one thread most of the work. Here the items form groups of SPREAD blocks of BLOCK
    items, and consecutive iterations run through one block of every group: with a thread
    count that divides SPREAD, each thread gets an equal share of every group of
    SPREAD * BLOCK items, wherever the work is.
    """
    return SPREAD * ((n + SPREAD * BLOCK - 1) // (SPREAD * BLOCK))


@njit(cache=True, inline="always")
def block(b, n):
    """Items [start, stop) of iteration b of a loop over ``n_blocks(n)`` blocks of n items.

    Unsigned, so that the item index of ``range(start, stop)`` is known to be >= 0: with a
    signed index Numba handles negative indices at every array access in the loop body
    (3-11 % of a pass on one thread; a ``prange`` index needs none).
    """
    groups = (n + SPREAD * BLOCK - 1) // (SPREAD * BLOCK)
    j = (b % groups) * SPREAD + b // groups  # a permutation of the blocks
    start = min(j * BLOCK, n)
    return np.uint64(start), np.uint64(min(start + BLOCK, n))


@njit(cache=True, inline="always")
def zero_edge(eflux, rate, e):
    for j in range(eflux.shape[1]):
        eflux[e, j] = 0.0
    rate[e] = 0.0


@template(parallel=True)
def edge_pass_wp(prim, cgeo, egeo, edge_cells, n_interior, h_dry, phys, epress, recon, second, eflux, rate):
    """Wave-propagation edge pass over interior edges (see :func:`wp_edge`); returns the
    number of edges held at rest (for :func:`rest_pass`)."""
    held = 0
    for b in prange(n_blocks(n_interior)):
        start, stop = block(b, n_interior)
        count = 0
        for e in range(start, stop):
            count += wp_edge(e, prim, cgeo, egeo, edge_cells, h_dry, phys, epress, recon, second, True, eflux,
                             rate)  # fmt: skip
        held += count
    return held


@template(parallel=True)
def edge_pass_fs(prim, cgeo, egeo, edge_cells, n_interior, h_dry, phys, epress, recon, second, eflux, rate):
    """Fractional-step edge pass over interior edges: the homogeneous HLLC/HLL flux.
    Returns 0 (no edge is held at rest: the explicit friction of the cell pass holds)."""
    for b in prange(n_blocks(n_interior)):
        start, stop = block(b, n_interior)
        for e in range(start, stop):
            left = edge_cells[e, 0]
            right = edge_cells[e, 1]
            if prim[left, P_H] <= H_EPS and prim[right, P_H] <= H_EPS:
                zero_edge(eflux, rate, e)
                continue
            if second and prim[left, P_H] > h_dry and prim[right, P_H] > h_dry:
                if reconstructed_edge(e, prim, cgeo, egeo, edge_cells, h_dry, phys, recon, 0.0, eflux, rate):
                    continue
            plain_edge(e, prim, cgeo, egeo, edge_cells, h_dry, phys, 0.0, 0.0, eflux, rate)
    return 0


@template(parallel=False, inline=True)
def wp_edge(e, prim, cgeo, egeo, edge_cells, h_dry, phys, epress, recon, second, hold, eflux, rate):
    """One interior edge of the wave-propagation scheme: f(q_R) - f(q_L) - dx S split in waves.

    The source dx S folded in is the gravity and bed-bump potential drop between the two
    centroids times the mean thickness (see :mod:`unsgran.numerics.riemann`), so a lake at
    rest (g_n h + g z + g_n b constant) produces no wave. Where both cells are at rest and
    the remaining normal force is within the static basal friction of the strip between
    the centroids, the friction takes the value that balances it and the edge produces no
    wave (DESIGN.md 2.3); with ``hold`` False that test is skipped (:func:`release_pass`).
    Returns 1 if the edge was held, else 0. At second order, edges between two wet cells use
    the reconstructed states (:func:`reconstructed_edge`); dry or drying edges stay first
    order.
    """
    left = edge_cells[e, 0]
    right = edge_cells[e, 1]
    hl = prim[left, P_H]
    hr = prim[right, P_H]
    if hl <= H_EPS and hr <= H_EPS:
        zero_edge(eflux, rate, e)
        return 0
    # A dry neighbour whose bed the wet side cannot reach acts as a wall (emerged bed).
    if hr <= h_dry or hl <= h_dry:
        rate_scale = 1.0 / min(cgeo[left, C_INRAD], cgeo[right, C_INRAD])
        length = egeo[e, E_LEN]
        if hr <= h_dry:
            unl, utl = to_edge(prim[left, P_U1], prim[left, P_U2], egeo[e, E_NL1], egeo[e, E_NL2])
            if blocked(hl, unl, left, right, cgeo):
                sig = driving_stress(prim, cgeo, left)
                wall_edge(eflux, rate, e, hl, unl, utl, prim[left, P_P], prim[left, P_KG], sig, length,
                          egeo[e, E_NL1], egeo[e, E_NL2], rate_scale, 0)  # fmt: skip
                return 0
        if hl <= h_dry:
            unr, utr = to_edge(prim[right, P_U1], prim[right, P_U2], egeo[e, E_NR1], egeo[e, E_NR2])
            if blocked(hr, -unr, right, left, cgeo):
                sig = driving_stress(prim, cgeo, right)
                wall_edge(eflux, rate, e, hr, -unr, -utr, prim[right, P_P], prim[right, P_KG], sig, length,
                          egeo[e, E_NR1], egeo[e, E_NR2], rate_scale, 1)  # fmt: skip
                return 0
    dphi, gn_mean = potential_drop(cgeo, left, right)
    if hold and both_at_rest(prim, left, right):
        z_min, z_max = rest_force_range(prim, cgeo, left, right, dphi, epress)
        friction = 0.5 * (prim[left, P_TAUS] + prim[right, P_TAUS]) * egeo[e, E_DIST]
        if z_min <= friction and z_max >= -friction:
            zero_edge(eflux, rate, e)
            return 1
    if second and hl > h_dry and hr > h_dry:
        if reconstructed_edge(e, prim, cgeo, egeo, edge_cells, h_dry, phys, recon, 1.0, eflux, rate):
            return 0
    plain_edge(e, prim, cgeo, egeo, edge_cells, h_dry, phys, dphi, gn_mean, eflux, rate)
    return 0


@njit(cache=True, inline="always")
def potential_drop(cgeo, left, right):
    """(dphi, gn_mean): the drop of g z + g_n b [m^2/s^2] from the left to the right
    centroid, and the mean normal gravity [m/s^2]."""
    gn_mean = 0.5 * (cgeo[left, C_GN] + cgeo[right, C_GN])
    return cgeo[right, C_PHI] - cgeo[left, C_PHI] + gn_mean * (cgeo[right, C_B] - cgeo[left, C_B]), gn_mean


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


# Resting layers up to this many times h_dry are held by the edge test alone (rest_pass).
FILM = 100.0


@template(parallel=True)
def rest_pass(prim, cgeo, egeo, edge_cells, cell_edges, cell_edge_side, n_interior, n_wall_end, h_dry,
              epress, second, recon, eflux, rate, held):  # fmt: skip
    """Which resting cells the static friction holds as a whole (``held``, 1 or 0).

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
            held[c] = rest_held(prim, cgeo, egeo, edge_cells, cell_edges, cell_edge_side, n_interior,
                                n_wall_end, h_dry, epress, second, recon, eflux, rate, c)  # fmt: skip


@template(parallel=False, inline=True)
def rest_held(prim, cgeo, egeo, edge_cells, cell_edges, cell_edge_side, n_interior, n_wall_end, h_dry,
              epress, second, recon, eflux, rate, c):  # fmt: skip
    """1 if the static friction holds cell c as a whole, else 0 (see :func:`rest_pass`)."""
    if prim[c, P_H] <= FILM * h_dry:
        return 1
    if prim[c, P_U1] != 0.0 or prim[c, P_U2] != 0.0:
        return 0
    f1 = 0.0
    f2 = 0.0
    for k in range(3):
        e = cell_edges[c, k]
        side = cell_edge_side[c, k]
        if is_held_edge(prim, edge_cells, n_interior, h_dry, rate, e):
            g1, g2 = rest_force(prim, cgeo, egeo, edge_cells, epress, second, recon, e, side)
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
    return 1 if f1 * f1 + f2 * f2 <= (prim[c, P_TAUS] * cgeo[c, C_AREA]) ** 2 else 0


@template(parallel=True)
def release_pass(prim, cgeo, egeo, edge_cells, n_interior, h_dry, epress, second, recon, held, eflux,
                 rate):  # fmt: skip
    """Give the resting cells :func:`rest_pass` does not hold the force of their held edges,
    as momentum only: the edges stay without waves and mass flux, the cell pass weighs
    the force against the friction, and the material moves from the next step on (were
    the edges recomputed instead, a cell the friction still stops would pass mass on
    while at rest, and a deposit would creep)."""
    for b in prange(n_blocks(n_interior)):
        start, stop = block(b, n_interior)
        for e in range(start, stop):
            if not is_held_edge(prim, edge_cells, n_interior, h_dry, rate, e):
                continue
            for side in range(2):
                c = edge_cells[e, side]
                if held[c] == 1:
                    continue
                f1, f2 = rest_force(prim, cgeo, egeo, edge_cells, epress, second, recon, e, side)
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
def rest_force(prim, cgeo, egeo, edge_cells, epress, second, recon, e, side):
    """Force per density [m^4/s^2] of held edge e on the resting cell on ``side``, in its
    frame, as the scheme would apply it.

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
        if h_e < 0.0:  # as the edge would: first order, the half cell's drop at h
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


@template(parallel=False, inline=True)
def plain_edge(e, prim, cgeo, egeo, edge_cells, h_dry, phys, dphi, gn_mean, eflux, rate):
    """First-order edge between the two centroid states, with the source dphi folded in."""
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
        hl, unl, utl, pl, prim[left, P_KG], hr, unr, utr, prim[right, P_P], prim[right, P_KG], dphi, gn_mean
    )
    store_edge(
        eflux, e, length, hl * unl + am_h, hl * unl * pl + am_p, am_n, am_t, ap_n, ap_t,
        nl1, nl2, nr1, nr2,
    )  # fmt: skip
    rate_scale = 1.0 / min(cgeo[left, C_INRAD], cgeo[right, C_INRAD])
    finish_edge(
        eflux, rate, e, prim, cgeo, left, right, h_dry, phys, length, egeo[e, E_DIST],
        unl, utl, unr, utr, nl1, nl2, nr1, nr2, smax * rate_scale, rate_scale,
    )  # fmt: skip


@njit(cache=True, inline="always")
def half_cell_source(c, e, h, h_e, cgeo, egeo, fold):
    """Source of the half cell from the centroid of c to the midpoint of edge e, along the
    edge normal: (h_c + h_e)/2 (Phi_e - Phi_c) [m^3/s^2], Phi = g z + g_n b (0 if fold = 0)."""
    gn = cgeo[c, C_GN]
    phi_c = fold * (cgeo[c, C_PHI] + gn * cgeo[c, C_B])
    phi_e = fold * (egeo[e, E_PHI] + gn * egeo[e, E_B])
    return 0.5 * (h + h_e) * (phi_e - phi_c)


@template(parallel=False, inline=True)
def reconstructed_edge(e, prim, cgeo, egeo, edge_cells, h_dry, phys, recon, fold, eflux, rate):
    """Second-order edge between the reconstructed midpoint states; False if either side's
    reconstruction is not admissible (negative thickness), for a first-order fallback.

    The midpoint states come from the gradient pass (``recon``, see :func:`gradient_pass`).
    Per edge the fluctuations are F - f(q_c) + s_c on each side (outward normals), with F
    the Riemann flux between the two midpoint states at the same point (no potential drop
    between them) and s_c the source of the half cell between centroid and edge midpoint:
    a lake at rest gives zero on every edge.
    """
    hle = recon[e, 0, RE_H]
    hre = recon[e, 1, RE_H]
    if hle < 0.0 or hre < 0.0:
        return False
    left = edge_cells[e, 0]
    right = edge_cells[e, 1]
    nl1 = egeo[e, E_NL1]
    nl2 = egeo[e, E_NL2]
    nr1 = egeo[e, E_NR1]
    nr2 = egeo[e, E_NR2]
    unle = recon[e, 0, RE_UN]
    utle = recon[e, 0, RE_UT]
    ple = recon[e, 0, RE_P]
    unre = recon[e, 1, RE_UN]
    utre = recon[e, 1, RE_UT]
    pre = recon[e, 1, RE_P]
    hl = prim[left, P_H]
    hr = prim[right, P_H]
    sl = half_cell_source(left, e, hl, hle, cgeo, egeo, fold)
    sr = half_cell_source(right, e, hr, hre, cgeo, egeo, fold)
    kgl = prim[left, P_KG]
    kgr = prim[right, P_KG]
    am_h, am_n, am_t, am_p, ap_h, ap_n, ap_t, ap_p, smax = riemann(
        hle, unle, utle, ple, kgl, hre, unre, utre, pre, kgr, 0.0, 0.0
    )
    fe0, fe1, fe2, fe3 = physical_flux(hle, unle, utle, ple, kgl)
    flux_n = fe1 + am_n
    flux_t = fe2 + am_t
    unl, utl = to_edge(prim[left, P_U1], prim[left, P_U2], nl1, nl2)
    unr, utr = to_edge(prim[right, P_U1], prim[right, P_U2], nr1, nr2)
    fl0, fl1, fl2, fl3 = physical_flux(hl, unl, utl, prim[left, P_P], kgl)
    fr0, fr1, fr2, fr3 = physical_flux(hr, unr, utr, prim[right, P_P], kgr)
    length = egeo[e, E_LEN]
    store_edge(
        eflux, e, length, fe0 + am_h, fe3 + am_p, flux_n - fl1 + sl, flux_t - fl2,
        fr1 - flux_n - sr, fr2 - flux_t, nl1, nl2, nr1, nr2,
    )  # fmt: skip
    rate_scale = 1.0 / min(cgeo[left, C_INRAD], cgeo[right, C_INRAD])
    finish_edge(
        eflux, rate, e, prim, cgeo, left, right, h_dry, phys, length, egeo[e, E_DIST],
        unl, utl, unr, utr, nl1, nl2, nr1, nr2, smax * rate_scale, rate_scale,
    )  # fmt: skip
    return True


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
    at rest, eta constant, gives equal states on both sides), or h itself (fold = 0,
    fractional step). Dry cells write nothing (their edges stay first order).
    """
    n_cell = prim.shape[0]
    for b in prange(n_blocks(n_cell)):
        start, stop = block(b, n_cell)
        for c in range(start, stop):
            if prim[c, P_H] > h_dry:
                reconstruct_cell(
                    c, prim, cgeo, cell_edges, cell_edge_side, edge_cells, egeo, rgeo, fold, recon
                )


@njit(cache=True, inline="always")
def reconstruct_cell(c, prim, cgeo, cell_edges, cell_edge_side, edge_cells, egeo, rgeo, fold, recon):
    """The limited reconstruction of one wet cell c at its three edges (see :func:`gradient_pass`)."""
    kg = prim[c, P_KG]  # one kg for the cell and its neighbours: theirs may differ (k_act/k_pass)
    own0 = head(prim, cgeo, c, fold, kg)
    own1 = prim[c, P_U1]
    own2 = prim[c, P_U2]
    own3 = prim[c, P_P]
    lo0 = hi0 = own0
    lo1 = hi1 = own1
    lo2 = hi2 = own2
    lo3 = hi3 = own3
    g00 = g01 = g10 = g11 = g20 = g21 = g30 = g31 = 0.0
    for k in range(3):
        e = cell_edges[c, k]
        side = cell_edge_side[c, k]
        o = edge_cells[e, 1 - side]
        if o < 0:
            continue  # mirror ghost with the cell's own values: no difference
        v0 = prim[o, P_H] + fold * rgeo[c, k, R_PHI_NBR] / kg  # the head of o (see head)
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
        g10 += w1 * (v1 - own1)
        g11 += w2 * (v1 - own1)
        g20 += w1 * (v2 - own2)
        g21 += w2 * (v2 - own2)
        g30 += w1 * (v3 - own3)
        g31 += w2 * (v3 - own3)
        lo0 = min(lo0, v0)
        hi0 = max(hi0, v0)
        lo1 = min(lo1, v1)
        hi1 = max(hi1, v1)
        lo2 = min(lo2, v2)
        hi2 = max(hi2, v2)
        lo3 = min(lo3, v3)
        hi3 = max(hi3, v3)
    a0 = barth_jespersen(c, rgeo, g00, g01, own0, lo0, hi0)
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
        phi_e = fold * (egeo[e, E_PHI] + cgeo[c, C_GN] * egeo[e, E_B])  # with the cell's own g_n
        recon[e, side, RE_H] = own0 + g00 * d1 + g01 * d2 - phi_e / kg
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
def head(prim, cgeo, c, fold, kg):
    """The reconstructed thickness variable: eta = h + Phi / kg (fold = 1) or h (fold = 0).

    kg is that of the cell being reconstructed, also for its neighbours' values: with each
    cell's own kg the potential term Phi / kg (metres, against millimetres of h) would
    differ between cells whose earth-pressure coefficients differ, and the limited
    gradient would carry that difference into h at the edges.
    """
    return prim[c, P_H] + fold * (cgeo[c, C_PHI] + cgeo[c, C_GN] * cgeo[c, C_B]) / kg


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


@njit(cache=True, inline="always")
def store_edge(eflux, e, length, mass_flux, pore_flux, am_n, am_t, ap_n, ap_t, nl1, nl2, nr1, nr2):
    ml1, ml2 = from_edge(am_n, am_t, nl1, nl2)
    mr1, mr2 = from_edge(ap_n, ap_t, nr1, nr2)
    eflux[e, F_MASS] = length * mass_flux
    eflux[e, F_PORE] = length * pore_flux
    eflux[e, F_ML1] = length * ml1
    eflux[e, F_ML2] = length * ml2
    eflux[e, F_MR1] = length * mr1
    eflux[e, F_MR2] = length * mr2


@njit(cache=True, inline="always")
def rest_pressure_range(prim, cgeo, c, k_min, k_max):
    """The pressure coefficient KG = ((1-lambda) k + lambda) g_n [m/s^2] of cell c for the
    smallest and the largest earth-pressure coefficient admitted at rest."""
    lam = prim[c, P_LAM]
    gn = cgeo[c, C_GN]
    return ((1.0 - lam) * k_min + lam) * gn, ((1.0 - lam) * k_max + lam) * gn


@njit(cache=True, inline="always")
def driving_stress(prim, cgeo, c):
    """g_n h (1 - lambda) [m^2/s^2]: the effective normal stress per density without curvature."""
    return cgeo[c, C_GN] * prim[c, P_H] * (1.0 - prim[c, P_LAM])


@njit(cache=True, inline="always")
def finish_edge(
    eflux, rate, e, prim, cgeo, left, right, h_dry, phys, length, dist,
    unl, utl, unr, utr, nl1, nl2, nr1, nr2, wave_rate, rate_scale,
):  # fmt: skip
    """Edge means for the cell gradients, viscous momentum exchange, and the edge's rate.

    Viscous diffusion v_f mu h lap(u) / rho is explicit: two-point differences of the
    velocity across the edge (in the edge frame, shared by both sides) times each side's
    own thickness; it adds 2 nu / r^2 to the edge's stability rate.
    """
    eflux[e, F_DIV] = 0.5 * length * (unl + unr)
    eflux[e, F_UT] = 0.5 * length * (utl + utr)
    eflux[e, F_SIG] = 0.5 * length * (driving_stress(prim, cgeo, left) + driving_stress(prim, cgeo, right))
    nu = phys[PH_VISC]
    hl = prim[left, P_H]
    hr = prim[right, P_H]
    if nu > 0.0 and hl > h_dry and hr > h_dry:
        k = nu * length / dist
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


@njit(cache=True, inline="always")
def blocked(h, un, wet, dry, cgeo):
    """True if the wet cell's free-surface head (plus its velocity head towards the dry
    cell) stays below the dry cell's bed, so its material cannot enter it."""
    gn = cgeo[wet, C_GN]
    head = cgeo[wet, C_PHI] + gn * (h + cgeo[wet, C_B]) + 0.5 * max(un, 0.0) ** 2
    return head < cgeo[dry, C_PHI] + cgeo[dry, C_GN] * cgeo[dry, C_B]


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


@template(parallel=True)
def cell_pass(
    q, prim, cgeo, egeo, cell_edges, cell_edge_side, eflux, rate, dt, h_dry, rheo, epress, pore, phys,
    q_new, prim_new, h_max, speed_max,
):  # fmt: skip
    """Advance every cell (see :func:`update_cell`); returns the number of bad cells.

    Also folds the state at the start of the step (an accepted state) into the running
    peak thickness and speed ``h_max``, ``speed_max`` (n_cell,); pass empty arrays for a
    stage whose start state is not recorded (the intermediate stage of order 2).
    """
    n_cell = q.shape[0]
    record = h_max.shape[0] == n_cell and speed_max.shape[0] == n_cell
    bad = 0
    for b in prange(n_blocks(n_cell)):
        start, stop = block(b, n_cell)
        for c in range(start, stop):
            if record:
                if q[c, H] > h_max[c]:
                    h_max[c] = q[c, H]
                speed = math.sqrt(prim[c, P_U1] ** 2 + prim[c, P_U2] ** 2)
                if speed > speed_max[c]:
                    speed_max[c] = speed
            bad += update_cell(
                c, q, prim, cgeo, egeo, cell_edges, cell_edge_side, eflux, rate, dt, h_dry, rheo, epress,
                pore, phys, q_new, prim_new,
            )  # fmt: skip
    return bad


@template(parallel=False)
def recompute_cells(
    cells, q, prim, cgeo, egeo, cell_edges, cell_edge_side, eflux, rate, dt, h_dry, rheo, epress, pore,
    phys, q_new, prim_new,
):  # fmt: skip
    """Advance the listed cells again (after their edge fluxes changed); returns bad cells."""
    bad = 0
    for i in range(len(cells)):
        bad += update_cell(
            cells[i], q, prim, cgeo, egeo, cell_edges, cell_edge_side, eflux, rate, dt, h_dry, rheo, epress,
            pore, phys, q_new, prim_new,
        )  # fmt: skip
    return bad


@template(parallel=False, inline=True)
def update_cell(
    c, q, prim, cgeo, egeo, cell_edges, cell_edge_side, eflux, rate, dt, h_dry, rheo, epress, pore, phys,
    q_new, prim_new,
):  # fmt: skip
    """Gather the edges into cell c, apply the cell sources and basal friction.

    Order: transport (edge fluxes), explicit sources (fractional step only), cross-slope
    internal friction, pore-pressure relaxation, basal friction, basal drag. Basal
    friction (Coulomb or any rheology) may only reduce the momentum, never reverse it: a
    cell whose driving force is below the yield stress stops within the step and has
    velocity exactly 0. Writes q_new and the primitives prim_new (n_cell, N_PRIM), or,
    where prim_new has one column, only the velocity divergence (Heun's second stage,
    whose primitives :func:`average_states` computes from the average). Returns 1 if the
    new state is negative or non-finite, else 0.
    """
    dh = 0.0
    dp = 0.0
    dm1 = 0.0
    dm2 = 0.0
    div = 0.0
    for k in range(3):
        e = cell_edges[c, k]
        if cell_edge_side[c, k] == 0:
            dh -= eflux[e, F_MASS]
            dp -= eflux[e, F_PORE]
            dm1 -= eflux[e, F_ML1]
            dm2 -= eflux[e, F_ML2]
            div += eflux[e, F_DIV]
        else:
            dh += eflux[e, F_MASS]
            dp += eflux[e, F_PORE]
            dm1 -= eflux[e, F_MR1]
            dm2 -= eflux[e, F_MR2]
            div -= eflux[e, F_DIV]
    area = cgeo[c, C_AREA]
    k_dt = dt / area
    h = q[c, H] + k_dt * dh
    hp = q[c, HP] + k_dt * dp
    m1 = q[c, HU] + k_dt * dm1
    m2 = q[c, HV] + k_dt * dm2
    if h < 0.0 and h > -1e-12 * (q[c, H] + abs(k_dt * dh)) - 1e-290:
        h = 0.0  # round-off of a cell drained exactly empty (or of a denormal residue)
    if phys[PH_SOURCE] != 0.0:
        s1, s2 = gravity_source(h, c, cgeo)
        m1 += dt * phys[PH_SOURCE] * s1
        m2 += dt * phys[PH_SOURCE] * s2
    gn = cgeo[c, C_GN]
    k_earth = earth_pressure(div, epress)
    if phys[PH_INT] > 0.0 and h > h_dry:
        f1, f2 = internal_friction(c, cgeo, egeo, cell_edges, cell_edge_side, eflux, h, k_earth, phys[PH_INT])
        m1 += dt * f1
        m2 += dt * f2
    hp = pore_relax(h, hp, gn, dt, pore)

    u1 = prim[c, P_U1]
    u2 = prim[c, P_U2]
    lam = pore_ratio(h, hp, gn, pore)
    centripetal = cgeo[c, C_K11] * u1 * u1 + 2.0 * cgeo[c, C_K12] * u1 * u2 + cgeo[c, C_K22] * u2 * u2
    sigma = (1.0 - lam) * h * max(gn + centripetal, 0.0)  # take-off: no negative stress
    tau = basal_stress(h, math.sqrt(u1 * u1 + u2 * u2), sigma, rheo)
    m_abs = math.sqrt(m1 * m1 + m2 * m2)
    if m_abs > 0.0:
        keep = max(0.0, 1.0 - dt * tau / m_abs)
        m1 *= keep
        m2 *= keep
    if h <= h_dry:
        m1 = 0.0
        m2 = 0.0
    else:
        # No material outruns the fastest wave at its edges by much: a bound (1.5 times
        # that speed) that resolved flow never reaches, but that keeps the residues of
        # nearly dry cells in check.
        cap = (
            1.5
            * cgeo[c, C_INRAD]
            * max(rate[cell_edges[c, 0]], rate[cell_edges[c, 1]], rate[cell_edges[c, 2]])
        )
        m_abs = math.sqrt(m1 * m1 + m2 * m2)
        if cap > 0.0 and m_abs > cap * h:
            m1 *= cap * h / m_abs
            m2 *= cap * h / m_abs
    if h > h_dry and phys[PH_DRAG] > 0.0:  # -3 v_f mu u / (rho h), integrated exactly over the step
        decay = math.exp(-dt * phys[PH_DRAG] / (h * h))
        m1 *= decay
        m2 *= decay
    q_new[c, H] = h
    q_new[c, HU] = m1
    q_new[c, HV] = m2
    q_new[c, HP] = hp
    if prim_new.shape[1] == 1:  # Heun's second stage: only the divergence its average needs
        prim_new[c, 0] = div
    else:
        set_primitives(prim_new, c, h, m1, m2, hp, h_dry, div, gn, rheo, epress, pore)
    if h >= 0.0 and math.isfinite(h) and math.isfinite(m1) and math.isfinite(m2) and math.isfinite(hp):
        return 0
    return 1


@njit(cache=True, inline="always")
def internal_friction(c, cgeo, egeo, cell_edges, cell_edge_side, eflux, h, k_earth, sin_phi_int):
    """Cross-slope internal friction of eqs. (3)-(4) in the cell frame [m^2/s^2].

    -sgn(du1/dx2) h k d2[g_n h (1-lambda)] sin(phi_int) along t1 and
    -sgn(du2/dx1) h k d1[g_n h (1-lambda)] sin(phi_int) along t2 (Iverson & Denlinger 2001;
    the paper's eq. (4) prints d/dy twice, read as the cross derivatives), with
    Green-Gauss gradients from the edge means.
    """
    g12 = 0.0
    g21 = 0.0
    s1 = 0.0
    s2 = 0.0
    for k in range(3):
        e = cell_edges[c, k]
        if cell_edge_side[c, k] == 0:  # nu (left -> right) in this cell's frame, and outward sign
            nu1 = egeo[e, E_NL1]
            nu2 = egeo[e, E_NL2]
            out = 1.0
        else:
            nu1 = egeo[e, E_NR1]
            nu2 = egeo[e, E_NR2]
            out = -1.0
        a1, a2 = from_edge(eflux[e, F_DIV], eflux[e, F_UT], nu1, nu2)  # mean velocity x length
        g12 += a1 * out * nu2
        g21 += a2 * out * nu1
        s1 += eflux[e, F_SIG] * out * nu1
        s2 += eflux[e, F_SIG] * out * nu2
    area = cgeo[c, C_AREA]
    f1 = -math.copysign(1.0, g12) * h * k_earth * (s2 / area) * sin_phi_int if g12 != 0.0 else 0.0
    f2 = -math.copysign(1.0, g21) * h * k_earth * (s1 / area) * sin_phi_int if g21 != 0.0 else 0.0
    return f1, f2


@template(parallel=False)
def set_primitives(prim, c, h, m1, m2, hp, h_dry, div, gn, rheo, epress, pore):
    """Velocity, pore variable, pressure coefficient and static friction capacity of a cell."""
    wet = h > h_dry
    prim[c, P_H] = h
    prim[c, P_U1] = m1 / h if wet else 0.0
    prim[c, P_U2] = m2 / h if wet else 0.0
    prim[c, P_P] = hp / h if h > 0.0 else 0.0
    lam = pore_ratio(h, hp, gn, pore)
    k = earth_pressure(div, epress)
    prim[c, P_LAM] = lam
    prim[c, P_DIV] = div
    prim[c, P_KG] = ((1.0 - lam) * k + lam) * gn
    prim[c, P_TAUS] = basal_stress(h, 0.0, (1.0 - lam) * h * gn, rheo)


@template(parallel=True)
def average_states(q, q2, div2, cgeo, h_dry, rheo, epress, pore, q_new, prim_new):
    """Heun's final stage: q_new = (q + q2) / 2, with primitives; the earth-pressure
    coefficient from stage 2's velocity divergence ``div2`` (n_cell, 1) [1/s]."""
    n_cell = q.shape[0]
    for b in prange(n_blocks(n_cell)):
        start, stop = block(b, n_cell)
        for c in range(start, stop):
            h = 0.5 * (q[c, H] + q2[c, H])
            m1 = 0.5 * (q[c, HU] + q2[c, HU])
            m2 = 0.5 * (q[c, HV] + q2[c, HV])
            hp = 0.5 * (q[c, HP] + q2[c, HP])
            if h <= h_dry:
                m1 = 0.0
                m2 = 0.0
            q_new[c, H] = h
            q_new[c, HU] = m1
            q_new[c, HV] = m2
            q_new[c, HP] = hp
            div = div2[c, 0]
            set_primitives(prim_new, c, h, m1, m2, hp, h_dry, div, cgeo[c, C_GN], rheo, epress, pore)


@template(parallel=True)
def init_primitives(q, cgeo, h_dry, rheo, epress, pore, prim):
    """Primitives of a state (at the start of a run; divergence taken as 0)."""
    for c in prange(q.shape[0]):
        set_primitives(
            prim,
            c,
            q[c, H],
            q[c, HU],
            q[c, HV],
            q[c, HP],
            h_dry,
            0.0,
            cgeo[c, C_GN],
            rheo,
            epress,
            pore,
        )


@template(parallel=True)
def entrain_pass(q, prim, cgeo, dt, h_dry, rheo, epress, pore, ero, erodible, eroded):
    """Entrain erodible bed into every wet, moving cell over a step dt [s], in place.

    The depth dt * rate (:func:`unsgran.physics.entrainment.erosion_rate`, from the basal
    shear stress of the rheology at the cell's speed) is capped by what is left of the
    cell's erodible depth ``erodible`` [m]; ``eroded`` [m] accumulates it. The entrained
    material joins the flow at rest: h grows, the momentum stays (so the flow slows), the
    pore variable keeps its specific value. The bed itself does not move
    (docs/entrainment.md). Runs after a whole step, on an accepted state.
    """
    n_cell = q.shape[0]
    for b in prange(n_blocks(n_cell)):
        start, stop = block(b, n_cell)
        for c in range(start, stop):
            h = q[c, H]
            left = erodible[c] - eroded[c]
            if h <= h_dry or left <= 0.0:
                continue
            u1 = prim[c, P_U1]
            u2 = prim[c, P_U2]
            speed = math.sqrt(u1 * u1 + u2 * u2)
            if speed == 0.0:
                continue
            gn = cgeo[c, C_GN]
            centripetal = cgeo[c, C_K11] * u1 * u1 + 2.0 * cgeo[c, C_K12] * u1 * u2 + cgeo[c, C_K22] * u2 * u2
            sigma = (1.0 - prim[c, P_LAM]) * h * max(gn + centripetal, 0.0)
            depth = dt * erosion_rate(basal_stress(h, speed, sigma, rheo), speed, ero)
            if depth <= 0.0:
                continue
            if depth >= left:
                depth = left
                eroded[c] = erodible[c]
            else:
                eroded[c] = min(eroded[c] + depth, erodible[c])
            h_new = h + depth
            hp = q[c, HP] * (h_new / h)
            q[c, H] = h_new
            q[c, HP] = hp
            div = prim[c, P_DIV]
            set_primitives(prim, c, h_new, q[c, HU], q[c, HV], hp, h_dry, div, gn, rheo, epress, pore)


@template(parallel=False)
def drain_outflows(q, cgeo, cell_edges, cell_edge_side, edge_cells, eflux, dt, q_new, touched):
    """Scale down the outflows of every cell that would empty below zero in this step.

    Each such cell keeps exactly what it has plus its inflow; the flux it no longer sends
    is not received either, so volume stays conserved. Starts from the cells the cell
    pass left negative (``q_new[:, H] < 0``) and follows the neighbours that lose inflow
    (they may then need draining too). Writes the cells whose fluxes changed into
    ``touched`` (with repeats) and returns how many entries it wrote.
    """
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
                eflux[e, F_MASS] *= theta
                eflux[e, F_PORE] *= theta
                other = edge_cells[e, 1 - side]
                if other >= 0:
                    stack.append(other)
                    if n_touched < len(touched):
                        touched[n_touched] = other
                        n_touched += 1
    return n_touched
