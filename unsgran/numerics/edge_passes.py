"""The interior edge passes of the two schemes (parallel over edges).

The edges between two edge states are computed a block at a time in SIMD lanes
(:mod:`unsgran.numerics.lanes`); the others (two empty sides, a wall to the wet side, the
fractional step's first order) one by one as the pass meets them.
"""

from __future__ import annotations

from numba import njit, prange

from unsgran.jit import per_item
from unsgran.layout import C_INRAD, E_NL1, E_NL2, E_NR1, E_NR2, P_H, P_P, P_U1, P_U2
from unsgran.numerics.active import idle, quiet_edge
from unsgran.numerics.blocks import BLOCK, block, n_blocks
from unsgran.numerics.boundaries import wall_side
from unsgran.numerics.edge_flux import (
    admissible,
    balanced_state,
    balanced_states,
    blocked,
    cell_potential,
    plain_edge,
    reconstructed_states,
)
from unsgran.numerics.frame import to_edge, zero_edge
from unsgran.numerics.lanes import flush_lanes, load_lane, thread
from unsgran.numerics.prefetch import prefetch_edge
from unsgran.numerics.rest import both_at_rest, is_resting_edge
from unsgran.numerics.riemann import H_EPS


@njit(cache=True, parallel=True, error_model="numpy")
def edge_pass_wp(prim, geo, par, buf, skip):
    """Wave-propagation edge pass over the interior edges but those between two quiet cells
    (see :func:`wp_edge`, :mod:`unsgran.numerics.active`); returns the number of resting
    edges (:func:`unsgran.numerics.rest.is_resting_edge`; 0: the rest and release passes
    have nothing to do), of the skipped edges too where ``skip`` records the resting edges
    per block (``skip.resting``). ``geo``, ``par``, ``buf``: :mod:`unsgran.numerics.args`."""
    cgeo, egeo, edge_cells, n_interior = geo.cgeo, geo.egeo, geo.edge_cells, geo.n_interior
    h_dry, phys, second, solver = par.h_dry, par.phys, par.second, par.solver
    balance, recon, eflux, rate = buf.balance, buf.recon, buf.eflux, buf.rate
    how = (balance, recon, second, solver)  # what the edge states are made of (wp_edge)
    quiet, busy, counts = skip.quiet, skip.edges, skip.resting
    every = counts.shape[0] != 0  # count the resting edges of the skipped edges too
    resting = 0
    for b in prange(n_blocks(n_interior)):
        start, stop = block(b, n_interior)
        count = 0  # a reduction of Numba's parfors is summed at the loop body's own level
        if idle(busy, start):
            if every:  # as the block's last pass counted them: none of its cells changed
                count = counts[start // BLOCK]
        else:
            lanes = (buf.x, buf.y, buf.lanes, thread())
            n = 0
            for e in range(start, stop):
                if quiet_edge(quiet, edge_cells, e):
                    if every and is_resting_edge(prim, edge_cells, n_interior, e):
                        count += 1
                    continue
                prefetch_edge(e, n_interior, edge_cells, prim, cgeo)
                r = wp_edge(e, prim, cgeo, egeo, edge_cells, h_dry, how, eflux, rate, lanes, n)
                count += r[0]  # a resting edge
                n += r[1]  # queued into lane n
            flush_lanes(solver, lanes, n, egeo, h_dry, phys, buf)
            if every:
                counts[start // BLOCK] = count
        resting += count
    return resting


@njit(cache=True, parallel=True, error_model="numpy")
def edge_pass_fs(prim, geo, par, buf, skip):
    """Fractional-step edge pass over the interior edges but those between two quiet cells:
    the homogeneous HLLC/HLL flux (``balance`` is not used). Returns 0 (no edge is weighed
    at rest: the explicit friction of the cell pass holds)."""
    cgeo, egeo, edge_cells, n_interior = geo.cgeo, geo.egeo, geo.edge_cells, geo.n_interior
    h_dry, phys, second, solver = par.h_dry, par.phys, par.second, par.solver
    recon, eflux, rate = buf.recon, buf.eflux, buf.rate
    quiet, busy = skip.quiet, skip.edges
    for b in prange(n_blocks(n_interior)):
        start, stop = block(b, n_interior)
        if idle(busy, start):
            continue
        lanes = (buf.x, buf.y, buf.lanes, thread())
        n = 0
        for e in range(start, stop):
            if quiet_edge(quiet, edge_cells, e):
                continue
            prefetch_edge(e, n_interior, edge_cells, prim, cgeo)
            left = edge_cells[e, 0]
            right = edge_cells[e, 1]
            if prim[left, P_H] <= H_EPS and prim[right, P_H] <= H_EPS:
                zero_edge(eflux, rate, e)
                continue
            if second and prim[left, P_H] > h_dry and prim[right, P_H] > h_dry and admissible(e, recon):
                states = reconstructed_states(e, prim, cgeo, egeo, edge_cells, recon, 0.0)
                load_lane(lanes, n, e, prim, cgeo, egeo, edge_cells, states)
                n += 1
                continue
            plain_edge(e, prim, cgeo, egeo, edge_cells, h_dry, phys, solver, eflux, rate)
        flush_lanes(solver, lanes, n, egeo, h_dry, phys, buf)
    return 0


@per_item
def wp_edge(e, prim, cgeo, egeo, edge_cells, h_dry, how, eflux, rate, lanes, n):
    """One interior edge of the wave-propagation scheme; returns (resting, queued): 1 for
    a resting edge (:func:`unsgran.numerics.rest.is_resting_edge`), else 0, and 1 if the
    edge went into lane n of ``lanes`` = (x, y, edges, t), the lane buffers of thread t
    (:mod:`unsgran.numerics.lanes`), which the pass computes and stores after its block.
    ``how`` = (balance, recon, second, solver): each cell's hydrostatic fraction, the
    order-2 reconstruction, whether to use it, the Riemann solver's kind.

    Every edge is computed as in motion: per side F - f(q_c) + s_c
    (:func:`unsgran.numerics.lanes.lane_fluxes`), at first order between the
    balanced edge states (:func:`balanced_states`), at second order between the
    reconstructed midpoint states where both sides are wet and admissible. Static
    friction acts afterwards, cell by cell (:func:`unsgran.numerics.rest.rest_pass`). A dry
    neighbour whose bed the wet side cannot reach (:func:`blocked`) is a wall to it
    (:func:`unsgran.numerics.boundaries.wall_side`): at first order as a wall edge (its
    own state and the non-hydrostatic part of its half cell's gravity); at second order
    with its own state and no source.
    """
    balance, recon, second, solver = how
    left = edge_cells[e, 0]
    right = edge_cells[e, 1]
    hl = prim[left, P_H]
    hr = prim[right, P_H]
    if hl <= H_EPS and hr <= H_EPS:
        zero_edge(eflux, rate, e)
        return 0, 0
    resting = 1 if both_at_rest(prim, left, right) else 0
    if hr <= h_dry or hl <= h_dry:
        # only a side with material can be blocked (for an empty side against a neighbour at
        # the same height the test would be decided by the round-off of the potentials)
        side = -1  # the side that meets a wall, if either does
        c = left
        un = ut = 0.0
        if hr <= h_dry and hl > H_EPS:
            unl, utl = to_edge(prim[left, P_U1], prim[left, P_U2], egeo[e, E_NL1], egeo[e, E_NL2])
            if blocked(hl, unl, left, right, cgeo):
                side, un, ut = 0, unl, utl
        if side < 0 and hl <= h_dry and hr > H_EPS:
            unr, utr = to_edge(prim[right, P_U1], prim[right, P_U2], egeo[e, E_NR1], egeo[e, E_NR2])
            if blocked(hr, -unr, right, left, cgeo):
                side, c, un, ut = 1, right, -unr, -utr
        if side >= 0:
            rate_scale = 1.0 / min(cgeo[left, C_INRAD], cgeo[right, C_INRAD])
            emerged_wall(
                e, c, side, un, ut, prim, cgeo, egeo, balance, second, rate_scale, solver, eflux, rate
            )
            return resting, 0
    # one call of the edge flux for both orders: each Riemann call site compiles every solver
    if second and hl > h_dry and hr > h_dry and admissible(e, recon):
        states = reconstructed_states(e, prim, cgeo, egeo, edge_cells, recon, 1.0)
    else:
        states = balanced_states(e, prim, cgeo, egeo, edge_cells, balance)
    load_lane(lanes, n, e, prim, cgeo, egeo, edge_cells, states)
    return resting, 1


@per_item
def emerged_wall(e, c, side, un, ut, prim, cgeo, egeo, balance, second, rate_scale, solver, eflux, rate):
    """Interior edge e as a wall to the wet cell c on ``side`` (un, ut [m/s]: its velocity
    along its outward normal and the tangent), its dry neighbour's bed out of reach."""
    h_e = prim[c, P_H]
    source = 0.0
    if not second:  # as a wall edge (unsgran.numerics.boundaries.wall_pass)
        h_e, source = balanced_state(prim, cgeo, egeo, balance, c, e, cell_potential(cgeo, c))
    p_e = prim[c, P_P]
    wall_side(eflux, rate, e, c, side, prim, cgeo, egeo, h_e, un, ut, p_e, source, rate_scale, solver)
