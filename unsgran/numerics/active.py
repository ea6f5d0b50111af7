"""The active set of a step: the cells whose update is not the identity.

A cell that is empty (h = 0 exactly) and whose neighbours are all empty gets zero fluxes
on every edge (both sides at most ``H_EPS``: :func:`~unsgran.numerics.frame.zero_edge`),
and its update then writes back the state and primitives it has: it is *quiet*. The
prepare, interior edge, rest, release and cell passes and Heun's average skip the cells
that have been quiet for the last ``QUIET_STEPS`` steps and the edges between two of them
(the reconstruction skips empty cells anyway). Results are bit-identical to the full passes;
what is skipped is the dry part of the domain, most of it in a typical run (the paper's
problem IV-bump: 62 % of its faces at 1.5 s, 98 % at the release). It costs two bytes per
cell and one parallel scan per step.

Why three steps: the solver's state and primitives are double-buffered (swapped every
step), and the primitives of a cell that has just drained empty still carry the last
step's velocity divergence. After three quiet steps both buffers hold the quiet state
and the quiet primitives, so a skipped update leaves them as a computed one would.
At order 2 the set reaches two rings of neighbours out from the material (one per Heun
stage: the first stage can wet a neighbour, whose edges then carry fluxes in the second).
Boundary edges (walls, open ends) are always computed: they are few.
"""

from __future__ import annotations

from numba import njit, prange

from unsgran.jit import per_item
from unsgran.layout import H

#: A cell is skipped after this many quiet steps in a row (see the module docstring).
QUIET_STEPS = 3


@per_item
def is_quiet(quiet, c):
    """True if cell c has been quiet long enough for the passes to skip it. An empty
    ``quiet`` array: no cell is skipped (a loop-invariant test the compiler takes out of
    the loop, so a step with material everywhere pays nothing for the checks)."""
    return quiet.shape[0] != 0 and quiet[c] >= QUIET_STEPS


@per_item
def quiet_edge(quiet, edge_cells, e):
    """True if both cells of interior edge e are skipped (its fluxes are zero)."""
    if quiet.shape[0] == 0:
        return False
    return quiet[edge_cells[e, 0]] >= QUIET_STEPS and quiet[edge_cells[e, 1]] >= QUIET_STEPS


@njit(cache=True, parallel=True)
def active_sets(q, geo, rings, quiet, mark, scratch):
    """Update the quiet-step counters for the step about to start from the state ``q``.

    q : (n_cell, N_STATE) the state the step starts from.
    geo : the mesh geometry (:class:`unsgran.numerics.args.Geometry`).
    rings : how far the set reaches out from the material (1 at order 1, 2 at order 2).
    quiet : (n_cell,) uint8, steps each cell has been quiet in a row, capped at
        QUIET_STEPS (set to 0 to force a cell's update, e.g. after its state was set).
    mark, scratch : (n_cell,) uint8 scratch (each ring reads one and writes the other).
    Returns the number of active (not skipped) cells.
    """
    edge_cells, cell_edges, cell_edge_side = geo.edge_cells, geo.cell_edges, geo.cell_edge_side
    n_interior = geo.n_interior
    n_cell = q.shape[0]
    n_marked = 0
    for c in prange(n_cell):
        m = 1 if q[c, H] != 0.0 else 0
        mark[c] = m
        n_marked += m
    if n_marked == n_cell:  # material everywhere (a lake, a sheet): nothing to skip
        for c in prange(n_cell):
            quiet[c] = 0
        return n_cell
    src, dst = mark, scratch
    for r in range(1, rings + 1):  # dst: r + 1 where ring r reaches (a neighbour marked <= r)
        for c in prange(n_cell):
            dst[c] = src[c]
            if src[c] != 0:
                continue
            for k in range(3):
                e = cell_edges[c, k]
                if e < n_interior:
                    o = edge_cells[e, 1 - cell_edge_side[c, k]]
                    if src[o] != 0:
                        dst[c] = r + 1
                        break
        src, dst = dst, src
    n_active = 0
    for c in prange(n_cell):
        if src[c] != 0:
            quiet[c] = 0
        elif quiet[c] < QUIET_STEPS:
            quiet[c] += 1
        n_active += 1 if quiet[c] < QUIET_STEPS else 0
    return n_active
