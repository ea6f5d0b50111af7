"""Static friction of resting material, cell by cell: the rest and release passes of the
wave-propagation scheme.

The edge pass computes every edge as in motion (its fluctuations carry the pressure,
gravity and bed forces, :mod:`unsgran.numerics.edge_flux`). Static friction then acts on
the cells at rest (velocity exactly 0) as a whole: the force of all its edges, summed as
a vector, is weighed against its static friction capacity tau_s A (:func:`rest_state`).

- A held cell keeps zero momentum (the cell pass sets it), and no mass crosses its
  resting edges: the friction balances the force, so a deposit below its angle of
  repose produces no motion because the balance says so.
- A cell that is not held is released: it keeps the fluctuations the edge pass gave it,
  the very forces of the moving scheme, so a layer above its angle of repose starts at
  once with the acceleration of the moving scheme.
- A cell its own friction cannot hold may lean on the held cells it pushes against, if
  they can take its excess (:mod:`unsgran.numerics.support`).
- A cell that moves while every neighbour is wet and at rest (*hemmed in*) is weighed as
  if it were at rest, and held (stopped) if it is supported and its neighbours hold
  against its push: its velocity could carry material only into resting material that
  holds. Without the stop such a cell can keep its speed with mass fluxes of about 0, its
  fluctuations balancing its friction (docs/numerics.md, "Support by held neighbours").

The forces its edges exert on a resting cell, each cell with one stress state and a
resting edge's pressure jump divided by the cells' static friction capacities, are in
:mod:`unsgran.numerics.rest_forces`.
"""

from __future__ import annotations

import math

from numba import njit, prange

from unsgran.jit import per_item
from unsgran.layout import (
    C_AREA,
    E_NL1,
    E_NL2,
    F_MASS,
    F_ML1,
    F_ML2,
    F_MR1,
    F_MR2,
    F_PORE,
    P_H,
    P_KG,
    P_TAUS,
    P_U1,
    P_U2,
    RE_H,
)
from unsgran.numerics.active import idle, is_quiet, quiet_edge
from unsgran.numerics.blocks import block, n_blocks
from unsgran.numerics.deformation import pressure_coefficient
from unsgran.numerics.frame import zero_edge
from unsgran.numerics.rest_forces import flat_fluctuation, rest_fluctuation, static_fluctuation
from unsgran.numerics.riemann import H_EPS
from unsgran.numerics.support import excess, load_into, push


@per_item
def at_rest(prim, c):
    """True if cell c's velocity is exactly 0."""
    return prim[c, P_U1] == 0.0 and prim[c, P_U2] == 0.0


@per_item
def both_at_rest(prim, left, right):
    return at_rest(prim, left) and at_rest(prim, right)


@per_item
def is_resting_edge(prim, edge_cells, n_interior, e):
    """True for an interior edge whose two cells are at rest, at least one of them wet."""
    if e >= n_interior:
        return False
    left = edge_cells[e, 0]
    right = edge_cells[e, 1]
    return both_at_rest(prim, left, right) and max(prim[left, P_H], prim[right, P_H]) > H_EPS


#: What the first sweep of the rest pass finds for a cell: not weighed (moving or dry),
#: held by its own static friction, or leaning on its neighbours (at rest, or moving
#: against resting wet cells only, with a force its own friction may not hold: the
#: support sweeps decide, :mod:`unsgran.numerics.support`).
FREE, HELD, LEANS = 0, 1, 2


@njit(cache=True, parallel=True)
def rest_pass(prim, geo, par, buf, held, weighed, support, lean, skip):
    """Which cells their static friction holds (``held`` (n_cell,) uint8: 1 held, 0 not);
    the cells ``skip`` marks are skipped (:mod:`unsgran.numerics.active`). ``weighed``,
    ``support`` (n_cell,) uint8 and ``lean`` (n_cell, 3) are scratch. ``geo``, ``par``,
    ``buf``: :mod:`unsgran.numerics.args`.

    Three sweeps over the cells, each reading only what the sweep before wrote: each
    cell's own weighing (:func:`rest_state`, into ``weighed``), which stores a leaning
    cell's excess load and its push through its edges in ``lean`` (:func:`leaning_load`);
    which held cells also hold the loads of the cells leaning on them
    (:func:`holds_with_loads`, into ``support``); and which leaning cells are supported
    (:func:`supported`). Where no cell leans, the weighing is all there is; where the
    passes skip resting cells (``skip.fixed`` not empty), the second sweep runs anyway, so
    that every computed cell's ``support`` is that of its state, which a skipped
    neighbour's sweep would read."""
    n_cell = prim.shape[0]
    quiet, busy = skip.quiet, skip.cells
    n_leaning = 0
    for b in prange(n_blocks(n_cell)):
        start, stop = block(b, n_cell)
        count = 0  # a reduction of Numba's parfors is summed at the loop body's own level
        if not idle(busy, start):
            for c in range(start, stop):
                if not is_quiet(quiet, c):
                    state, f1, f2 = rest_state(prim, geo, par, buf, c)
                    weighed[c] = state
                    held[c] = HELD if state == HELD else FREE
                    if state == LEANS:
                        lean[c, 0], lean[c, 1], lean[c, 2] = leaning_load(prim, geo, f1, f2, c)
                        count += 1
        n_leaning += count
    if n_leaning == 0 and skip.fixed.shape[0] == 0:
        return
    for b in prange(n_blocks(n_cell)):
        start, stop = block(b, n_cell)
        if idle(busy, start):
            continue
        for c in range(start, stop):
            if not is_quiet(quiet, c):
                holds = weighed[c] == HELD and holds_with_loads(prim, geo, par, buf, weighed, lean, c)
                support[c] = 1 if holds else 0
    if n_leaning == 0:
        return
    for b in prange(n_blocks(n_cell)):
        start, stop = block(b, n_cell)
        if idle(busy, start):
            continue
        for c in range(start, stop):
            if not is_quiet(quiet, c) and weighed[c] == LEANS:
                held[c] = HELD if supported(prim, geo, support, lean, c) else FREE


@per_item
def rest_state(prim, geo, par, buf, c):
    """(state, f1, f2): HELD if cell c is wet, at rest (velocity exactly 0) and its static
    friction holds the force (f1, f2) of its edges (:func:`weighed_force`) by itself: at
    most tau_s A, its static friction capacity. LEANS if it is wet and at rest but not
    held by itself, or moving but hemmed in (:func:`hemmed_in`). FREE otherwise (with no
    force weighed: 0, 0)."""
    if prim[c, P_H] <= H_EPS:
        return FREE, 0.0, 0.0
    resting = at_rest(prim, c)
    if not resting and not hemmed_in(prim, geo, c):
        return FREE, 0.0, 0.0
    f1, f2 = weighed_force(prim, geo, par, buf, c)
    if resting and math.hypot(f1, f2) <= capacity(prim, geo, c):  # hypot: no overflow of the squares
        return HELD, f1, f2
    return LEANS, f1, f2


@per_item
def capacity(prim, geo, c):
    """tau_s A [m^3/s^2]: the static friction capacity of cell c."""
    return prim[c, P_TAUS] * geo.cgeo[c, C_AREA]


@per_item
def hemmed_in(prim, geo, c):
    """True if cell c moves but every one of its edges is a wall or leads to a wet cell at
    rest: its velocity carries material only against resting material."""
    for k in range(3):
        e = geo.cell_edges[c, k]
        if e >= geo.n_wall_end:
            return False  # an open or inflow edge: the material can leave
        if e < geo.n_interior:
            o = geo.edge_cells[e, 1 - geo.cell_edge_side[c, k]]
            if prim[o, P_H] <= H_EPS or not at_rest(prim, o):
                return False
    return True


@per_item
def weighed_force(prim, geo, par, buf, c):
    """The force [m^3/s^2] (cell frame) the rest test weighs for the wet cell c, at rest
    or hemmed in.

    At rest, the sum over its edges of what the edge pass gave it, except on resting
    edges to a wet cell, where it is the cell's share of the edge's force
    (:func:`rest_fluctuation`). At order 2 a cell whose edges are not all reconstructed
    (a margin cell: its edges to dry cells, or an inadmissible reconstruction, stay first
    order) has edge pressures of two kinds that do not cancel: it is weighed *flat*
    (:func:`flat_fluctuation`), with the edge state h_e = h on every edge that is not
    moving, so that only the gravity of its half cells and the shared pressure jumps
    between the centroids act. A hemmed-in cell is weighed as if it were at rest
    (:func:`static_fluctuation`), with the pressure coefficient of no deformation. Walls
    take the part of the force that pushes into them (their reaction is whatever holds
    the material back)."""
    cgeo, egeo, edge_cells = geo.cgeo, geo.egeo, geo.edge_cells
    cell_edges, cell_edge_side = geo.cell_edges, geo.cell_edge_side
    n_interior = geo.n_interior
    eflux = buf.eflux
    f1 = 0.0
    f2 = 0.0
    flat = par.second and not reconstructed_all(
        prim, edge_cells, cell_edges, cell_edge_side, geo.n_wall_end, par.h_dry, buf.recon, c
    )
    if not at_rest(prim, c):
        kg = pressure_coefficient(prim, cgeo, par.epress, c, 0.0)
        for k in range(3):
            e = cell_edges[c, k]
            side = cell_edge_side[c, k]
            if flat or e >= n_interior:
                g1, g2 = flat_fluctuation(prim, cgeo, egeo, edge_cells, n_interior, e, side, kg)
            else:
                g1, g2 = static_fluctuation(prim, geo, par, buf, e, side, kg)
            f1 -= g1
            f2 -= g2
        return against_walls(f1, f2, geo, c)
    for k in range(3):
        e = cell_edges[c, k]
        side = cell_edge_side[c, k]
        resting = is_resting_edge(prim, edge_cells, n_interior, e)
        if flat and (e >= n_interior or resting):
            g1, g2 = flat_fluctuation(prim, cgeo, egeo, edge_cells, n_interior, e, side, prim[c, P_KG])
        elif resting and prim[edge_cells[e, 1 - side], P_H] > H_EPS:
            g1, g2 = rest_fluctuation(prim, egeo, edge_cells, eflux, e, side)
        elif side == 0:
            g1 = eflux[e, F_ML1]
            g2 = eflux[e, F_ML2]
        else:
            g1 = eflux[e, F_MR1]
            g2 = eflux[e, F_MR2]
        f1 -= g1  # the cell pass subtracts fluctuations
        f2 -= g2
    return against_walls(f1, f2, geo, c)


@per_item
def against_walls(f1, f2, geo, c):
    """The force (f1, f2) on cell c without the part that pushes into its walls."""
    for k in range(3):
        e = geo.cell_edges[c, k]
        if geo.n_interior <= e < geo.n_wall_end:
            n1 = geo.egeo[e, E_NL1]
            n2 = geo.egeo[e, E_NL2]
            into = f1 * n1 + f2 * n2
            if into > 0.0:
                f1 -= into * n1
                f2 -= into * n2
    return f1, f2


@per_item
def leaning_load(prim, geo, f1, f2, c):
    """The excess load (r1, r2) [m^3/s^2] of the leaning cell c under its weighed force
    (f1, f2), and the sum over its edges of how much it pushes through them
    (:func:`unsgran.numerics.support.push`)."""
    r1, r2 = excess(f1, f2, capacity(prim, geo, c))
    total = 0.0
    for k in range(3):
        total += push(r1, r2, geo.egeo, geo.cell_edges[c, k], geo.cell_edge_side[c, k])
    return r1, r2, total


@per_item
def holds_with_loads(prim, geo, par, buf, weighed, lean, c):
    """True if the held cell c still holds with the loads of its leaning neighbours
    (``weighed``: what :func:`rest_state` found for each cell) added, each the share of its
    excess that pushes through their shared edge (``lean``: what :func:`leaning_load` gave
    each leaning cell)."""
    f1 = 0.0
    f2 = 0.0
    loaded = False
    for k in range(3):
        e = geo.cell_edges[c, k]
        if e >= geo.n_interior:
            continue
        side = 1 - geo.cell_edge_side[c, k]  # the neighbour's side of the edge
        o = geo.edge_cells[e, side]
        if weighed[o] != LEANS or lean[o, 2] <= 0.0:
            continue
        r1 = lean[o, 0]
        r2 = lean[o, 1]
        if not loaded:
            f1, f2 = weighed_force(prim, geo, par, buf, c)
            loaded = True
        l1, l2 = load_into(r1, r2, push(r1, r2, geo.egeo, e, side) / lean[o, 2], geo.egeo, e, side)
        f1 += l1
        f2 += l2
    return not loaded or math.hypot(f1, f2) <= capacity(prim, geo, c)


@per_item
def supported(prim, geo, support, lean, c):
    """True if the leaning cell c is supported: every edge its excess load (``lean``)
    pushes through is a wall or leads to a held neighbour that holds with its loads
    (``support``); a hemmed-in cell also needs every neighbour held so."""
    r1 = lean[c, 0]
    r2 = lean[c, 1]
    moving = not at_rest(prim, c)
    if not moving and lean[c, 2] <= 0.0:
        return False  # round-off above the capacity with no direction to push: not held
    for k in range(3):
        e = geo.cell_edges[c, k]
        side = geo.cell_edge_side[c, k]
        if not moving and push(r1, r2, geo.egeo, e, side) <= 0.0:
            continue
        if e >= geo.n_wall_end:
            return False  # an open or inflow edge takes no load
        if e >= geo.n_interior:
            continue  # a wall takes what pushes into it
        if support[geo.edge_cells[e, 1 - side]] != 1:
            return False
    return True


@per_item
def reconstructed_all(prim, edge_cells, cell_edges, cell_edge_side, n_wall_end, h_dry, recon, c):
    """True if every interior and wall edge of cell c used its reconstructed midpoint
    state at order 2 (both sides thicker than h_dry, both reconstructions admissible)."""
    if prim[c, P_H] <= h_dry:
        return False
    for k in range(3):
        e = cell_edges[c, k]
        side = cell_edge_side[c, k]
        if e >= n_wall_end:
            continue  # open edges are never reconstructed: their flux is the cell's own
        if recon[e, side, RE_H] < 0.0:
            return False
        o = edge_cells[e, 1 - side]
        if o >= 0 and (prim[o, P_H] <= h_dry or recon[e, 1 - side, RE_H] < 0.0):
            return False
    return True


@njit(cache=True, parallel=True)
def release_pass(prim, geo, buf, held, skip):
    """Apply the rest test's outcome to the edges (the cell pass zeroes the momentum of
    the held cells).

    On an interior edge with a held side whose other side is held or at rest, no mass or
    pore flux crosses (a held deposit does not creep); where each side is held or dry,
    the edge carries nothing at all, not even a wave speed, so a body at rest does not
    limit the time step. Boundary edges of held cells carry nothing either."""
    edge_cells, n_interior, eflux, rate = geo.edge_cells, geo.n_interior, buf.eflux, buf.rate
    quiet, busy = skip.quiet, skip.edges
    n_edge = edge_cells.shape[0]
    for b in prange(n_blocks(n_edge)):
        start, stop = block(b, n_edge)
        if idle(busy, start):
            continue
        for e in range(start, stop):
            left = edge_cells[e, 0]
            if e >= n_interior:
                if held[left] == HELD:
                    zero_edge(eflux, rate, e)
                continue
            if quiet_edge(quiet, edge_cells, e):
                continue
            right = edge_cells[e, 1]
            if held[left] != HELD and held[right] != HELD:
                continue
            if not (still(prim, held, left) and still(prim, held, right)):
                continue
            if (held[left] == HELD or prim[left, P_H] <= H_EPS) and (
                held[right] == HELD or prim[right, P_H] <= H_EPS
            ):
                zero_edge(eflux, rate, e)
            else:
                eflux[e, F_MASS] = 0.0
                eflux[e, F_PORE] = 0.0


@per_item
def still(prim, held, c):
    """True if cell c is held or at rest (velocity exactly 0)."""
    return held[c] == HELD or at_rest(prim, c)
