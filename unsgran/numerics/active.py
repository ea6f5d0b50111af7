"""The active set of a step: the cells whose update is not the identity.

Two kinds of cell are skipped, bit-identically to computing them:

- *Quiet* cells. A cell that is empty (h = 0 exactly) and whose neighbours are all empty
  gets zero fluxes on every edge (both sides at most ``H_EPS``:
  :func:`~unsgran.numerics.frame.zero_edge`), and its update then writes back the state
  and primitives it has. A cell quiet for the last ``QUIET_STEPS`` steps is skipped:
  the solver's state and primitives are double-buffered (swapped every step), and the
  primitives of a cell that has just drained empty still carry the last step's velocity
  divergence; after three quiet steps both buffers hold the quiet state and the quiet
  primitives, so a skipped update leaves them as a computed one would. At order 2 the
  set reaches two rings of neighbours out from the material (one per Heun stage: the
  first stage can wet a neighbour, whose edges then carry fluxes in the second).
- *Resting* cells, where the material has static friction (the wave-propagation scheme's
  rest pass) and no pore variable. The cell pass marks a cell *fixed* when its update was
  the identity for any time step: no mass or pore flux crosses any of its edges, and its
  momentum was 0 and stays 0 (held by the rest pass, dry, or stopped by a friction that
  exceeds its push by far more than the round-off of the stop). A cell's whole step
  (the prepare pass of its state, its edges, the three sweeps of the rest pass, the
  release pass and its update) reads the state within ``STAGE_RINGS`` rings of it, twice
  that at order 2 (Heun's second stage reads the first stage's states), and the prepare
  pass that ends the step one ring more (:func:`resting_rings`). So where every cell
  within that many rings was fixed in the last step, a cell's step reads the same values
  as that step did, its update is the identity again, and everything the passes would
  write for it (its edges' fluxes and rates, its hydrostatic fraction, reconstruction,
  weighing and primitives) is what they wrote then: it is skipped. A deposit at rest
  is so computed only within a few rings of where something still changes.

The prepare, interior edge, rest, release and cell passes and Heun's average skip these
cells and the edges between two of them (the reconstruction skips empty cells anyway).
Boundary edges (walls, open ends) are always computed: they are few. The interior edge
pass counts the resting edges of the skipped ones too (``Skip.resting``, per block of
edges), so that the rest pass runs, and sees the same edges, as in a step that computes
every cell; the rest pass keeps each cell's own weighing apart from its outcome
(``weighed``, ``held``), which a neighbour's sweep reads, and in a step without a rest
pass every cell's weighing is cleared to what a dry cell's would be (only dry cells can
be skipped as resting then: a wet resting cell has resting edges).

The passes go through the cells and edges in blocks of ``BLOCK``
(:mod:`unsgran.numerics.blocks`), and a block none of whose items is computed is skipped
as a whole (:func:`idle`): in the space-filling-curve numbering a wet region is a few
blocks, and the rest of a terrain mesh costs one test per block rather than one per cell
or edge. The active set itself is found over the blocks of cells within its rings of a
block that had a computed cell (:class:`~unsgran.numerics.args.BlockMap`), where the
material can change, and the distance from the cells that were not fixed by a
breadth-first search from them, which visits only the cells it keeps awake. On
terrain_jacksboro at 10 m (150,528 triangles, a tenth of them wet) the step's passes
then cost what its computed cells cost (docs/performance.md). It costs four bytes per
cell (the quiet count, the scan's two rings of scratch, a byte per block), 18 more
where resting cells are skipped (the fixed flag, the distance, the search's queue and
its neighbour table), and one scan per step over the blocks near the material.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange
from scipy import sparse

from unsgran.jit import per_item
from unsgran.layout import H
from unsgran.numerics.args import BlockMap, Reach, Skip
from unsgran.numerics.blocks import BLOCK, block, n_blocks

#: A cell is skipped after this many quiet steps in a row (see the module docstring).
QUIET_STEPS = 3
#: Added to a cell's quiet count (``Skip.quiet``) where it is skipped as resting.
RESTING = 4
#: Rings of the state one stage of a cell's step reads, at most: the prepare pass of its
#: neighbours (1), its edges (2), the three rest sweeps (2, 3, 4), the release of its edges
#: by their other cells' weighing (5), its update (5).
STAGE_RINGS = 5
#: The distance (``Reach.dist``) of a cell beyond the resting rings of every change.
FAR = 255


def resting_rings(order: int) -> int:
    """Rings within which every cell must have been fixed in the last step for a cell to be
    skipped as resting, at ``order`` 1 or 2: the rings one step reads (one stage at order
    1, two at order 2) plus the ring of the prepare pass that ends the step."""
    return order * STAGE_RINGS + 1


@per_item
def is_quiet(quiet, c):
    """True if the passes skip cell c (quiet long enough, or resting). An empty ``quiet``
    array: no cell is skipped (a loop-invariant test the compiler takes out of the loop,
    so a step with material everywhere pays nothing for the checks)."""
    return quiet.shape[0] != 0 and quiet[c] >= QUIET_STEPS


@per_item
def quiet_edge(quiet, edge_cells, e):
    """True if both cells of interior edge e are skipped (its results do not change)."""
    if quiet.shape[0] == 0:
        return False
    return quiet[edge_cells[e, 0]] >= QUIET_STEPS and quiet[edge_cells[e, 1]] >= QUIET_STEPS


@per_item
def idle(busy, start):
    """True if no item of the block that starts at item ``start`` is computed (``busy``:
    :class:`~unsgran.numerics.args.Skip`'s ``cells`` or ``edges``; empty: none is idle)."""
    return busy.shape[0] != 0 and busy[start // BLOCK] == 0


def skip_arrays(n_cell: int, n_edge: int, n_interior: int, resting: bool) -> Skip:
    """The arrays of :class:`~unsgran.numerics.args.Skip` with every item computed; with
    the fixed flags and resting-edge counts where ``resting`` cells are skipped."""
    skip = Skip(
        quiet=np.empty(n_cell, dtype=np.uint8),
        cells=np.empty(n_cell // BLOCK + 1, dtype=np.uint8),
        edges=np.empty(n_edge // BLOCK + 1, dtype=np.uint8),
        fixed=np.empty(n_cell if resting else 0, dtype=np.uint8),
        resting=np.zeros(n_interior // BLOCK + 1 if resting else 0, dtype=np.int64),
    )
    compute_all(skip)
    return skip


def compute_all(skip: Skip) -> None:
    """Set ``skip`` so that the next steps compute every cell and edge (no quiet steps
    counted, every block busy, no cell fixed)."""
    skip.quiet[:] = 0
    skip.cells[:] = 1
    skip.edges[:] = 1
    skip.fixed[:] = 0


def reach_arrays(neighbours: np.ndarray, resting: bool) -> Reach:
    """The scratch of :func:`active_sets` (:class:`~unsgran.numerics.args.Reach`), with
    the breadth-first search's arrays where ``resting`` cells are skipped (``neighbours``
    (n_cell, 3): the cell across each local edge, -1 across a boundary edge)."""
    n_cell = len(neighbours)
    n = n_cell if resting else 0
    return Reach(
        nbr=neighbours.astype(np.int32) if resting else np.zeros((0, 3), dtype=np.int32),
        mark=np.zeros(n_cell, dtype=np.uint8),
        scratch=np.zeros(n_cell, dtype=np.uint8),
        near=np.zeros(n_cell // BLOCK + 1, dtype=np.uint8),
        dist=np.full(n, FAR, dtype=np.uint8),
        queue=np.zeros(n, dtype=np.int32),
        seen=np.zeros(1, dtype=np.int64),
    )


def no_skip(skip: Skip) -> Skip:
    """A :class:`~unsgran.numerics.args.Skip` that skips nothing and records the fixed
    flags and resting-edge counts into ``skip``'s arrays."""
    empty = np.zeros(0, dtype=np.uint8)
    return Skip(quiet=empty, cells=empty, edges=empty, fixed=skip.fixed, resting=skip.resting)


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
    """Update the quiet counts and the busy blocks for the step about to start from the
    state ``q``.

    q : (n_cell, N_STATE) the state the step starts from.
    geo : the mesh geometry (:class:`unsgran.numerics.args.Geometry`).
    blocks : its :class:`~unsgran.numerics.args.BlockMap` for the quiet rings.
    rings : (quiet, resting): how far the set reaches out from the material (1 at order 1,
        2 at order 2) and from a cell that was not fixed in the last step
        (:func:`resting_rings`; 0: resting cells are not skipped).
    skip : the :class:`~unsgran.numerics.args.Skip` arrays, updated: ``quiet`` counts the
        steps each cell has been quiet in a row, capped at QUIET_STEPS (set to 0, with its
        block busy, to force a cell's update, e.g. after its state was set), plus RESTING
        where the cell is skipped as resting; ``fixed`` is read (and cleared for ``wake``).
    reach : the scan's scratch (:class:`~unsgran.numerics.args.Reach`).
    wake : cells never skipped (those an inflow edge feeds, int64): their inflow changes
        with time, so they are never fixed either.
    Returns the number of active (not skipped) cells.

    The distance from the cells not fixed is found by a breadth-first search from them,
    out to the resting rings: it visits the cells that stay awake, not the deposit. The
    material is found over the blocks of cells within the quiet rings of a block that
    had a computed cell, and the blocks with a cell awake (near): a skipped cell does
    not change, so no material appears elsewhere, and a cell of a block that is not near
    keeps its count (quiet, or resting: no cell not fixed within the rings). The scratch
    entries of a block that is not near are those the last scan that looked at it wrote,
    of the same material: no cell within the rings was computed since. They are those of
    the last ring of their array's parity, at least those of the ring a neighbour reads,
    so that a neighbour is at worst computed when it could have been skipped.
    """
    edge_cells, cell_edges, cell_edge_side = geo.edge_cells, geo.cell_edges, geo.cell_edge_side
    n_interior = geo.n_interior
    quiet, busy, busy_edges, fixed = skip.quiet, skip.cells, skip.edges, skip.fixed
    r_quiet, r_rest = rings
    resting = r_rest > 0
    mark, scratch, near, dist = reach.mark, reach.scratch, reach.near, reach.dist
    n_cell = q.shape[0]
    n_cb = busy.shape[0]
    for j in prange(n_cb):
        m = 0
        for i in range(blocks.reach_ptr[j], blocks.reach_ptr[j + 1]):
            if busy[blocks.reach_idx[i]] != 0:
                m = 1
                break
        near[j] = m
    nbr = reach.nbr
    if resting:
        for i in range(len(wake)):
            fixed[wake[i]] = 0
        for i in range(reach.seen[0]):  # the cells the last search reached
            dist[reach.queue[i]] = FAR
    n_marked = 0
    n_changed = 0
    for b in prange(n_blocks(n_cell)):
        start, stop = block(b, n_cell)
        count = 0  # a reduction of Numba's parfors is summed at the loop body's own level
        changed = 0
        if start < stop and near[start // BLOCK] != 0:
            for c in range(start, stop):
                m = 1 if q[c, H] != 0.0 else 0
                mark[c] = m
                count += m
                if resting:
                    changed += 1 if fixed[c] == 0 else 0
        n_marked += count
        n_changed += changed
    if n_marked == n_cell and (not resting or n_changed == n_cell):
        for c in prange(n_cell):  # material everywhere, all of it changing: nothing to skip
            quiet[c] = 0
        busy[:] = 1
        busy_edges[:] = 1
        return n_cell
    if resting:
        for b in prange(n_blocks(n_cell)):  # the search starts where a fixed cell is next
            start, stop = block(b, n_cell)  # to one not fixed, a computed one
            if start < stop and busy[start // BLOCK] != 0:
                for c in range(start, stop):
                    if fixed[c] == 0:
                        for k in range(3):
                            o = nbr[c, k]
                            if o >= 0 and fixed[o] != 0:
                                dist[c] = 0
        # the blocks it reaches that are not near yet become near (2): mark them
        awake_rings(busy, fixed, r_rest, reach)
        for b in prange(n_blocks(n_cell)):
            start, stop = block(b, n_cell)
            if start < stop and near[start // BLOCK] == 2:
                for c in range(start, stop):
                    mark[c] = 1 if q[c, H] != 0.0 else 0
    src, dst = mark, scratch
    for r in range(1, r_quiet + 1):  # dst: r + 1 where ring r reaches (a neighbour marked <= r)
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
            n = quiet[c] & 3  # the quiet steps counted
            if src[c] != 0:
                n = 0
            elif n < QUIET_STEPS:
                n += 1
            if resting and fixed[c] != 0 and dist[c] == FAR:
                n += RESTING
            quiet[c] = n
            computed += 1 if n < QUIET_STEPS else 0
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
    # serial: a few entries for each of n_edge / BLOCK blocks; as a prange loop after the
    # loops above, Numba 0.68 ran it zero times (every edge block kept its last value)
    for j in range(n_eb):
        used = 1 if (j + 1) * BLOCK > n_interior else 0  # a block with boundary edges
        for i in range(blocks.edge_ptr[j], blocks.edge_ptr[j + 1]):
            if used == 0 and busy[blocks.edge_idx[i]] != 0:
                used = 1
        busy_edges[j] = used
    return n_active


@per_item
def awake_rings(busy, fixed, rings, reach):
    """Each fixed cell's distance in rings from a cell not fixed in the last step
    (``reach.dist``: 1 to ``rings``, FAR beyond), by a breadth-first search (serial) over
    the fixed cells from the cells not fixed next to one (``dist`` 0, in the blocks
    ``busy`` marks: they were computed); the blocks of the cells it reaches that are not
    near are marked 2 in ``reach.near``. A shortest path from a cell not fixed leaves the
    last such cell on it through fixed cells only, so the distances are exact."""
    dist, queue, seen, near, nbr = reach.dist, reach.queue, reach.seen, reach.near, reach.nbr
    n_cell = dist.shape[0]
    n = 0
    for j in range(busy.shape[0]):
        if busy[j] == 0:
            continue
        for c in range(j * BLOCK, min((j + 1) * BLOCK, n_cell)):
            if dist[c] == 0:
                queue[n] = c
                n += 1
    head = 0
    while head < n:
        c = queue[head]
        head += 1
        d = dist[c] + 1
        if d > rings:
            continue
        for k in range(3):
            o = nbr[c, k]
            if o >= 0 and fixed[o] != 0 and dist[o] > d:
                dist[o] = d
                queue[n] = o
                n += 1
    seen[0] = n
    for i in range(n):
        j = queue[i] // BLOCK
        if near[j] == 0:
            near[j] = 2
