"""The grouped arguments of the passes: the static geometry, the parameters and the
scratch buffers of a run, each one NamedTuple of arrays and numbers.

A pass takes the state it works on (``q``, ``prim``, the new buffers), these three groups
and the few arguments that change from call to call (the step ``dt``, the quiet counts,
the held cells, a range of edges). The :class:`unsgran.stepper.Stepper` builds the groups
once, of its own arrays (no copies). Numba types a NamedTuple by its class and its
fields' types, so a pass compiles once per run configuration, as with separate
arguments, and loads from Numba's on-disk cache in a new process.

A pass takes the fields it needs out of the tuples before its parallel loop and hands
plain arrays to most of the per-cell and per-edge functions it inlines; the cell update
(:func:`unsgran.numerics.cells.update_cell`) takes the groups themselves and reads their
fields inside the loop, at no measured cost (the per-item functions are inlined by LLVM,
:mod:`unsgran.jit`; benchmarks/results/2026-12-24-numerics-format.md). Writes go to
plain arrays: a write through a field inside a ``prange`` loop (``buf.rate[e] = ...``)
was lost on Numba 0.68 (the edge rates stayed 0). Small groups of numbers (edge states,
normals, the edge ranges) travel as plain tuples.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class Geometry(NamedTuple):
    """The static geometry the passes read, in the solver's edge order
    (:mod:`unsgran.numerics.packing`, :mod:`unsgran.layout`).

    cgeo : (n_cell, N_CGEO) cell geometry; egeo : (n_edge, N_EGEO) edge geometry;
    edge_cells : (n_edge, 2) left and right cell of each edge (-1: none);
    cell_edges, cell_edge_side : (n_cell, 3) each cell's edges and its side of them
    (0 left, 1 right); rgeo : (n_cell, 3, N_RGEO) the order-2 reconstruction geometry
    (at order 1 with wave propagation its column R_PHI_NBR only, (n_cell, 3, 1); a
    placeholder row with the fractional-step scheme); n_interior : edges [0, n_interior) are interior;
    n_wall_end : edges [n_interior, n_wall_end) are walls.
    """

    cgeo: np.ndarray
    egeo: np.ndarray
    edge_cells: np.ndarray
    cell_edges: np.ndarray
    cell_edge_side: np.ndarray
    rgeo: np.ndarray
    n_interior: int
    n_wall_end: int


class Params(NamedTuple):
    """The parameters of a run the passes read.

    h_dry : thickness [m] below which a cell carries no momentum; phys : (N_PHYS,) the
    physical parameters (:mod:`unsgran.layout`, ``PH_*``); rheo_kind, rheo : the basal
    rheology's kind and parameters (:mod:`unsgran.physics.rheology`); epress : the
    earth-pressure parameters (:func:`unsgran.physics.earth_pressure.active_passive`);
    pore_kind, pore : the pore-pressure closure's kind and parameters
    (:mod:`unsgran.physics.pore`); solver : the Riemann solver's kind
    (:data:`unsgran.numerics.riemann.SOLVERS`); second : order 2 (the edges read the
    reconstruction); fold : 1 - phys[PH_SOURCE], the share of gravity the edges carry
    (1 wave propagation, 0 fractional step); pore_var : the model carries a pore variable.
    """

    h_dry: float
    phys: np.ndarray
    rheo_kind: int
    rheo: np.ndarray
    epress: np.ndarray
    pore_kind: int
    pore: np.ndarray
    solver: int
    second: bool
    fold: float
    pore_var: bool


class Buffers(NamedTuple):
    """The scratch arrays the passes write and read back within a step
    (:class:`unsgran.workspace.Workspace`).

    eflux : (n_edge, N_EFLUX), with the rest test's columns (n_edge, N_EFLUX_REST), the
    edge passes' fluxes; rate : (n_edge,) [1/s] their wave
    speeds over the cell inradius; balance : (n_cell,) the hydrostatic fraction of each
    cell; recon : (n_edge, 2, N_RECON) the order-2 edge reconstruction (a placeholder at
    order 1); x, y, lanes : the SIMD lanes per thread of the interior edge passes and of
    the reconstruction, their inputs, their results and their edges or cells
    (:mod:`unsgran.numerics.lanes`).
    """

    eflux: np.ndarray
    rate: np.ndarray
    balance: np.ndarray
    recon: np.ndarray
    x: np.ndarray
    y: np.ndarray
    lanes: np.ndarray


class Skip(NamedTuple):
    """What the passes of a step skip (:mod:`unsgran.numerics.active`), and what they record
    for the active set of the next step.

    quiet : (n_cell,) uint8, the steps each cell has been skippable in a row (a cell is
    skipped once they reach ``QUIET_STEPS``); cells : (n_cell // BLOCK + 1,) uint8, per
    block of ``BLOCK`` cells (:mod:`unsgran.numerics.blocks`) 1 if any of its cells is
    computed, 0 if the pass may skip the whole block; edges : (n_edge // BLOCK + 1,) uint8,
    the same per block of edges (1 for a block with a boundary edge, which is always
    computed). Empty: nothing is skipped.

    fixed : (n_cell,) uint8, written by the cell pass: 1 if the cell's last update was the
    identity for any time step (a resting cell held or dry, with no mass crossing its
    edges); resting : (n_interior // BLOCK + 1,) int64, written by the wave-propagation edge
    pass: the resting edges of each block of interior edges. Both empty where the run does
    not skip resting cells (:func:`unsgran.numerics.active.resting_rings`); the
    :class:`Skip` that skips nothing records them too.
    """

    quiet: np.ndarray
    cells: np.ndarray
    edges: np.ndarray
    fixed: np.ndarray
    resting: np.ndarray


class BlockMap(NamedTuple):
    """Which blocks of cells and edges reach which (the static part of the active set,
    :func:`unsgran.numerics.active.block_map`), as compressed rows (``indptr``,
    ``indices``): ``reach_*`` lists for each block of cells the blocks of cells within the
    active set's rings of its cells (itself included), ``edge_*`` for each block of edges
    the blocks of cells of its interior edges.
    """

    reach_ptr: np.ndarray
    reach_idx: np.ndarray
    edge_ptr: np.ndarray
    edge_idx: np.ndarray


class Reach(NamedTuple):
    """The scratch of the active set's scan (:func:`unsgran.numerics.active.active_sets`).

    mark, scratch : (n_cell,) uint8, the rings of material (each ring reads one and writes
    the other); near : (n_cell // BLOCK + 1,) uint8, the blocks of cells the scan looks
    at; where resting cells are skipped (else empty): nbr : (n_cell, 3) int32, the cell
    across each local edge (-1 across a boundary edge); dist : (n_cell,) uint8, a fixed
    cell's distance in rings from a cell that was not fixed in the last step, up to the
    resting rings (255 further out; 0 for a cell not fixed next to a fixed one), queue :
    (n_cell,) int32, the cells of the breadth-first search that finds it, seen : (1,)
    int64, how many of them the last scan visited.
    """

    mark: np.ndarray
    scratch: np.ndarray
    near: np.ndarray
    nbr: np.ndarray
    dist: np.ndarray
    queue: np.ndarray
    seen: np.ndarray
