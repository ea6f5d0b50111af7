"""The active set of a step: the cells whose update is not the identity.

A cell that is empty (h = 0 exactly) and whose neighbours are all empty gets zero fluxes
on every edge (both sides at most ``H_EPS``: :func:`~unsgran.numerics.frame.zero_edge`),
and its update then writes back the state and primitives it has: it is *quiet*. The
prepare, interior edge, rest, release and cell passes and Heun's average skip the cells
that have been quiet for the last ``QUIET_STEPS`` steps and the edges between two of them
(the reconstruction skips empty cells anyway). Results are bit-identical to the full passes;
what is skipped is the dry part of the domain, most of it in a typical run (the paper's
problem IV-bump: 62 % of its faces at 1.5 s, 98 % at the release). It costs four bytes
per cell (the quiet count, the scan's two rings of scratch, a byte per block) and one
parallel scan per step over the blocks near the material.

Why three steps: the solver's state and primitives are double-buffered (swapped every
step), and the primitives of a cell that has just drained empty still carry the last
step's velocity divergence. After three quiet steps both buffers hold the quiet state
and the quiet primitives, so a skipped update leaves them as a computed one would.
At order 2 the set reaches two rings of neighbours out from the material (one per Heun
stage: the first stage can wet a neighbour, whose edges then carry fluxes in the second).
Boundary edges (walls, open ends) are always computed: they are few.

The passes go through the cells and edges in blocks of ``BLOCK``
(:mod:`unsgran.numerics.blocks`), and a block none of whose items is computed is skipped
as a whole (:func:`idle`): in the space-filling-curve numbering a wet region is a few
blocks, and the rest of a terrain mesh costs one test per block rather than one per cell
or edge. The active set itself is found over the blocks of cells within its rings of a
block that had a computed cell (:class:`~unsgran.numerics.args.BlockMap`): material
reaches no further in a step. On terrain_jacksboro at 10 m (150,528 triangles, a tenth of
them active) the step's passes then cost what its active cells cost (docs/performance.md).
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange
from scipy import sparse

from unsgran.jit import per_item
from unsgran.layout import H
from unsgran.numerics.args import BlockMap, Skip
from unsgran.numerics.blocks import BLOCK, block, n_blocks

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


@per_item
def idle(busy, start):
    """True if no item of the block that starts at item ``start`` is computed (``busy``:
    :class:`~unsgran.numerics.args.Skip`'s ``cells`` or ``edges``; empty: none is idle)."""
    return busy.shape[0] != 0 and busy[start // BLOCK] == 0


def skip_arrays(n_cell: int, n_edge: int) -> Skip:
    """The arrays of :class:`~unsgran.numerics.args.Skip` with every item computed."""
    skip = Skip(
        quiet=np.empty(n_cell, dtype=np.uint8),
        cells=np.empty(n_cell // BLOCK + 1, dtype=np.uint8),
        edges=np.empty(n_edge // BLOCK + 1, dtype=np.uint8),
    )
    compute_all(skip)
    return skip


def compute_all(skip: Skip) -> None:
    """Set ``skip`` so that the next steps compute every cell and edge (no quiet steps
    counted, every block busy)."""
    skip.quiet[:] = 0
    skip.cells[:] = 1
    skip.edges[:] = 1


def reach_arrays(n_cell: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The scratch of :func:`active_sets` (``reach``), zero."""
    return (
        np.zeros(n_cell, dtype=np.uint8),
        np.zeros(n_cell, dtype=np.uint8),
        np.zeros(n_cell // BLOCK + 1, dtype=np.uint8),
    )


def no_skip() -> Skip:
    """A :class:`~unsgran.numerics.args.Skip` that skips nothing."""
    empty = np.zeros(0, dtype=np.uint8)
    return Skip(quiet=empty, cells=empty, edges=empty)


def block_map(neighbours, edge_cells, n_interior: int, rings: int) -> BlockMap:
    """The :class:`~unsgran.numerics.args.BlockMap` of a mesh (solver order: ``neighbours``
    (n_cell, 3) the cell across each local edge, -1 across a boundary edge,
    :func:`unsgran.mesh.topology.cell_neighbours`) for an active set of ``rings`` rings: per
    block of cells, the blocks of cells within ``rings`` neighbours of its cells; per block
    of edges, the blocks of its interior edges' cells."""
    n_cell = len(neighbours)
    n_cb = n_cell // BLOCK + 1
    rows = np.repeat(np.arange(n_cell), 3)
    other = neighbours.ravel()
    inner = other >= 0
    pairs = (np.ones(int(inner.sum())), (rows[inner] // BLOCK, other[inner] // BLOCK))
    step = sparse.coo_matrix(pairs, shape=(n_cb, n_cb)).tocsr() + sparse.identity(n_cb, format="csr")
    reach = step
    for _ in range(rings - 1):
        reach = reach @ step
    reach = reach.tocsr()
    reach.sort_indices()
    n_eb = len(edge_cells) // BLOCK + 1
    inner_edges = np.arange(n_interior)
    eb = np.concatenate([inner_edges, inner_edges]) // BLOCK
    cb = np.concatenate([edge_cells[:n_interior, 0], edge_cells[:n_interior, 1]]) // BLOCK
    touch = sparse.coo_matrix((np.ones(len(eb)), (eb, cb)), shape=(n_eb, n_cb)).tocsr()
    touch.sort_indices()
    return BlockMap(
        reach_ptr=reach.indptr.astype(np.int64),
        reach_idx=reach.indices.astype(np.int64),
        edge_ptr=touch.indptr.astype(np.int64),
        edge_idx=touch.indices.astype(np.int64),
    )


@njit(cache=True, parallel=True)
def active_sets(q, geo, blocks, rings, skip, reach, wake):
    """Update the quiet-step counters and the busy blocks for the step about to start from
    the state ``q``.

    q : (n_cell, N_STATE) the state the step starts from.
    geo : the mesh geometry (:class:`unsgran.numerics.args.Geometry`).
    blocks : its :class:`~unsgran.numerics.args.BlockMap` for ``rings``.
    rings : how far the set reaches out from the material (1 at order 1, 2 at order 2).
    skip : the :class:`~unsgran.numerics.args.Skip` arrays, updated: ``quiet`` counts the
        steps each cell has been quiet in a row, capped at QUIET_STEPS (set to 0, with its
        block busy, to force a cell's update, e.g. after its state was set).
    reach : (mark, scratch, near): (n_cell,) uint8 scratch of the rings (each ring reads
        one and writes the other; 0 outside the blocks found near material, where no pass
        writes them) and (n_cell // BLOCK + 1,) uint8, the blocks found near material.
    wake : cells never quiet (those an inflow edge feeds, int64).
    Returns the number of active (not skipped) cells.

    Only the blocks of cells within ``rings`` of a block that had a computed cell (near)
    are looked at: a skipped cell does not change, so no material appears elsewhere, and
    a cell of a block that is not near is quiet and unmarked at every ring. Its scratch
    entries are 0 too, the values the last scan that looked at the block wrote: that scan
    found the whole block quiet (a block with a computed cell is near the next time), so
    it marked none of its cells.
    """
    edge_cells, cell_edges, cell_edge_side = geo.edge_cells, geo.cell_edges, geo.cell_edge_side
    n_interior = geo.n_interior
    quiet, busy, busy_edges = skip.quiet, skip.cells, skip.edges
    mark, scratch, near = reach
    n_cell = q.shape[0]
    n_cb = busy.shape[0]
    for j in prange(n_cb):
        m = 0
        for i in range(blocks.reach_ptr[j], blocks.reach_ptr[j + 1]):
            if busy[blocks.reach_idx[i]] != 0:
                m = 1
                break
        near[j] = m
    n_marked = 0
    for b in prange(n_blocks(n_cell)):
        start, stop = block(b, n_cell)
        count = 0  # a reduction of Numba's parfors is summed at the loop body's own level
        if start < stop and near[start // BLOCK] != 0:
            for c in range(start, stop):
                m = 1 if q[c, H] != 0.0 else 0
                mark[c] = m
                count += m
        n_marked += count
    if n_marked == n_cell:  # material everywhere (a lake, a sheet): nothing to skip
        for c in prange(n_cell):
            quiet[c] = 0
        busy[:] = 1
        busy_edges[:] = 1
        return n_cell
    src, dst = mark, scratch
    for r in range(1, rings + 1):  # dst: r + 1 where ring r reaches (a neighbour marked <= r)
        for b in prange(n_blocks(n_cell)):
            start, stop = block(b, n_cell)
            if start >= stop or near[start // BLOCK] == 0:
                continue
            for c in range(start, stop):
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
    for b in prange(n_blocks(n_cell)):
        start, stop = block(b, n_cell)
        if start >= stop or near[start // BLOCK] == 0:
            continue
        computed = 0
        for c in range(start, stop):
            if src[c] != 0:
                quiet[c] = 0
            elif quiet[c] < QUIET_STEPS:
                quiet[c] += 1
            computed += 1 if quiet[c] < QUIET_STEPS else 0
        busy[start // BLOCK] = 1 if computed else 0
    for i in range(len(wake)):
        quiet[wake[i]] = 0
        busy[wake[i] // BLOCK] = 1
    n_active = 0
    for b in prange(n_blocks(n_cell)):
        start, stop = block(b, n_cell)
        count = 0
        if start < stop and busy[start // BLOCK] != 0:
            for c in range(start, stop):
                count += 1 if quiet[c] < QUIET_STEPS else 0
        n_active += count
    n_eb = busy_edges.shape[0]
    for j in prange(n_eb):
        m = 1 if (j + 1) * BLOCK > n_interior else 0  # a block with boundary edges
        for i in range(blocks.edge_ptr[j], blocks.edge_ptr[j + 1]):
            if m == 0 and busy[blocks.edge_idx[i]] != 0:
                m = 1
        busy_edges[j] = m
    return n_active
