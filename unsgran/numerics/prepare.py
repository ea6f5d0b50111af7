"""The prepare pass: what the edge passes of a state read of its cells, in one pass over
the cells that gathers each cell's neighbours once.

Per cell (but the quiet ones, :mod:`unsgran.numerics.active`), from its own values and
its neighbours':

- the velocity divergence [1/s] and the pressure coefficient kg [m/s^2]
  (:mod:`unsgran.numerics.deformation`), written into ``prim`` (``P_DIV``, ``P_KG``);
  under an earth-pressure law whose k does not depend on the divergence (the
  hydrostatic one, :func:`~unsgran.physics.earth_pressure.depends_on_divergence`) the
  divergence is not computed and ``P_DIV`` is 0: k, kg and everything after them are
  the same, and a first-order step costs about a fifth less;
- with wave propagation (``par.fold`` != 0), the hydrostatic fraction alpha
  (:mod:`unsgran.numerics.balance`), into ``buf.balance`` (at order 2 the reconstruction
  of a wet cell computes it in its own loop over the neighbours);
- at order 2, for a wet cell, the limited reconstruction at its edge midpoints
  (:mod:`unsgran.numerics.gradient`), into ``buf.recon``: the pass gathers the wet cells
  of a block into SIMD lanes (:mod:`unsgran.numerics.lanes`) and reconstructs them in
  one vector loop after the block.

Alpha and the reconstruction take the cell's own kg only (never a neighbour's), which
this pass has just computed, and read of the neighbours only thickness, velocities and
the pore variable, which it does not write: so each cell is independent of the others
and the pass is race-free. The stepper runs it on every state once its velocities are
complete (the start of a run, order 2's intermediate stage, the end of every step), and
again before the edge passes of a state whose buffers hold another state's values (a
step retried from the state it started from, a restored checkpoint).
"""

from __future__ import annotations

from numba import njit, prange

from unsgran.layout import P_DIV, P_H, P_KG
from unsgran.numerics.active import idle, is_quiet
from unsgran.numerics.balance import hydrostatic_fraction
from unsgran.numerics.blocks import block, n_blocks
from unsgran.numerics.deformation import divergence, pressure_coefficient
from unsgran.numerics.gradient import load_cell, reconstruct_lanes
from unsgran.numerics.lanes import thread
from unsgran.numerics.prefetch import prefetch_neighbours
from unsgran.physics.earth_pressure import depends_on_divergence


@njit(cache=True, parallel=True, error_model="numpy")
def prepare_pass(prim, geo, par, buf, skip, inflow_start, inflow_state):
    """Write the divergence and kg of every cell but the quiet ones into ``prim``, with
    wave propagation its alpha into ``buf.balance``, at order 2 its reconstruction into
    ``buf.recon`` (see the module docstring); ``skip``: what it skips
    (:class:`~unsgran.numerics.args.Skip`). ``inflow_start``: the first inflow edge (the
    inflow edges run to the end of the edge list), ``inflow_state``: their outside states
    (:mod:`unsgran.inflow`). ``geo``, ``par``, ``buf``: :mod:`unsgran.numerics.args`."""
    cgeo, egeo, rgeo = geo.cgeo, geo.egeo, geo.rgeo
    cell_edges, cell_edge_side, edge_cells = geo.cell_edges, geo.cell_edge_side, geo.edge_cells
    bounds = (geo.n_interior, geo.n_wall_end, inflow_start)  # the edge ranges (divergence)
    h_dry, epress, fold, second = par.h_dry, par.epress, par.fold, par.second
    how = (h_dry, fold, par.pore_var)  # what the reconstruction takes (reconstruct_lane)
    balance, recon = buf.balance, buf.recon
    quiet, busy = skip.quiet, skip.cells
    deforms = depends_on_divergence(epress)
    n_cell = prim.shape[0]
    for b in prange(n_blocks(n_cell)):
        start, stop = block(b, n_cell)
        if idle(busy, start):
            continue
        lanes = (buf.x, buf.y, buf.lanes, thread())
        n = 0
        for c in range(start, stop):
            if is_quiet(quiet, c):
                continue
            prefetch_neighbours(c, n_cell, cell_edges, edge_cells, egeo, prim)
            div = 0.0
            if deforms:
                div = divergence(
                    prim, cgeo, egeo, cell_edges, cell_edge_side, edge_cells, bounds, inflow_state, c
                )
            kg = pressure_coefficient(prim, cgeo, epress, c, div)
            if second and prim[c, P_H] > h_dry:  # alpha from the reconstruction's loop
                load_cell(lanes, n, c, prim, cgeo, cell_edges, cell_edge_side, edge_cells, egeo, rgeo, kg)
                n += 1
            elif fold != 0.0:
                balance[c] = hydrostatic_fraction(
                    prim, cgeo, rgeo, cell_edges, cell_edge_side, edge_cells, h_dry, c, kg
                )
            prim[c, P_DIV] = div
            prim[c, P_KG] = kg
        reconstruct_lanes(lanes, n, how, cell_edges, cell_edge_side, fold, recon, balance)
