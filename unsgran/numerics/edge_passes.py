"""The interior edge passes of the two schemes (parallel over edges).

Kernel templates and helpers; see :mod:`unsgran.numerics.kernels` for how they are bound
and compiled.
"""

from __future__ import annotations

from numba import njit, prange

from unsgran.numerics.active import quiet_edge
from unsgran.numerics.boundaries import wall_edge
from unsgran.numerics.edge_flux import blocked, driving_stress, plain_edge, potential_drop, reconstructed_edge
from unsgran.numerics.layout import (
    C_INRAD,
    E_DIST,
    E_LEN,
    E_NL1,
    E_NL2,
    E_NR1,
    E_NR2,
    P_H,
    P_KG,
    P_P,
    P_TAUS,
    P_U1,
    P_U2,
)
from unsgran.numerics.rest import both_at_rest, rest_force_range
from unsgran.numerics.riemann import H_EPS
from unsgran.numerics.templates import block, n_blocks, template, to_edge, zero_edge


@template(parallel=True)
def edge_pass_wp(prim, cgeo, egeo, edge_cells, n_interior, quiet, h_dry, phys, epress, recon, second, eflux,
                 rate):  # fmt: skip
    """Wave-propagation edge pass over the interior edges but those between two quiet cells
    (see :func:`wp_edge`, :mod:`unsgran.numerics.active`); returns the number of edges
    held at rest with a force for :func:`rest_pass` to weigh (0: the rest and release
    passes have nothing to do)."""
    held = 0
    for b in prange(n_blocks(n_interior)):
        start, stop = block(b, n_interior)
        count = 0
        for e in range(start, stop):
            if quiet_edge(quiet, edge_cells, e):
                continue
            count += wp_edge(e, prim, cgeo, egeo, edge_cells, h_dry, phys, epress, recon, second, True, eflux,
                             rate)  # fmt: skip
        held += count
    return held


@template(parallel=True)
def edge_pass_fs(prim, cgeo, egeo, edge_cells, n_interior, quiet, h_dry, phys, epress, recon, second, eflux,
                 rate):  # fmt: skip
    """Fractional-step edge pass over the interior edges but those between two quiet cells:
    the homogeneous HLLC/HLL flux. Returns 0 (no edge is held at rest: the explicit
    friction of the cell pass holds)."""
    for b in prange(n_blocks(n_interior)):
        start, stop = block(b, n_interior)
        for e in range(start, stop):
            if quiet_edge(quiet, edge_cells, e):
                continue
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
    Returns 1 if the edge was held with a force that the cell-level rest test must weigh
    (:func:`carries_force`), else 0. At second order, edges between two wet cells use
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
            return carries_force(z_min, z_max, friction, second)
    if second and hl > h_dry and hr > h_dry:
        if reconstructed_edge(e, prim, cgeo, egeo, edge_cells, h_dry, phys, recon, 1.0, eflux, rate):
            return 0
    plain_edge(e, prim, cgeo, egeo, edge_cells, h_dry, phys, dphi, gn_mean, eflux, rate)
    return 0


@njit(cache=True, inline="always")
def carries_force(z_min, z_max, friction, second):
    """1 if a held edge (strip force range [z_min, z_max] within +-friction) passes a force
    to its cells that :func:`rest_pass` must weigh, 0 if it balances by itself.

    Order 1: the force is the strip force at the earth-pressure coefficient closest to
    balance (:func:`rest_force`), exactly 0 when 0 is in [z_min, z_max]. Order 2: the force
    is that of the reconstructed midpoint states, which is 0 to round-off only where the
    edge balances without friction at a single coefficient (a lake at rest: the free
    surface is reconstructed exactly), so only that case counts as self-balanced. Where
    no held edge carries a force, the rest and release passes would add nothing (order 1)
    or only round-off (order 2), and are skipped: a resting lake, or any frictionless
    material at rest, costs no more than the edge pass.
    """
    if second:
        return 0 if friction == 0.0 and z_min == z_max else 1
    return 0 if z_min <= 0.0 <= z_max else 1
