"""How much a fused first-order sweep could gain: the locality of the access pattern alone.

A first-order step runs three passes over the mesh: the cell pass (each cell gathers its
edges' fluxes), then, on the new state, the prepare pass (each cell's hydrostatic
fraction from its neighbours) and the interior edge pass (each edge from its two cells),
whose largest rate gives the next step's dt. The cell pass cannot join the edge pass
that feeds it: it needs dt, the maximum over all of that pass's edges. It can join the
passes after it: a sweep over chunks of cells could update chunk k, prepare chunk k - 1
(whose neighbours are then mostly updated) and compute the edges of chunk k - 2, so that
each chunk's rows are still in the caches for the next pass.

This script times that interleaving against the three whole passes on one thread, with
the solver's own per-item functions (``update_cell``, ``hydrostatic_fraction``,
``wp_edge`` and the SIMD lanes, each pass's prefetches) in one compiled function. It is a
probe, not a scheme: the interleaved order ignores the neighbours that lie more than a
chunk or two away in the numbering, and an edge of chunk k - 2 overwrites a flux that a
cell of chunk k has not read yet, so its values are not a valid step (it reports how
many differ). Every timed call starts from the same valid state (restored, then the
caches evicted by a 64 MB sweep), so both orders work on the same numbers. The `water`
case of ``throughput.py`` (frictionless dam break with ripples, hydrostatic k: no rest
pass, no divergence).

    NUMBA_NUM_THREADS=1 .venv/bin/python benchmarks/fused_sweep.py --sizes 50000,200000
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numba
import numpy as np
from numba import njit, prange

sys.path.insert(0, str(Path(__file__).resolve().parent))
from throughput import initial_thickness, mesh_for, model_for  # noqa: E402

from unsgran.layout import P_DIV, P_KG  # noqa: E402
from unsgran.numerics.balance import hydrostatic_fraction  # noqa: E402
from unsgran.numerics.blocks import BLOCK  # noqa: E402
from unsgran.numerics.cells import update_cell  # noqa: E402
from unsgran.numerics.deformation import pressure_coefficient  # noqa: E402
from unsgran.numerics.edge_passes import wp_edge  # noqa: E402
from unsgran.numerics.lanes import flush_lanes  # noqa: E402
from unsgran.numerics.prefetch import prefetch_cell_edges, prefetch_edge, prefetch_neighbours  # noqa: E402
from unsgran.solver import Numerics, Simulation  # noqa: E402


@njit(error_model="numpy", parallel=True)
def sweep(q, prim, q_new, prim_new, geo, par, buf, held, fixed, dt, cell_bounds, edge_bounds, lag):
    """Cells of chunk k, prepare of chunk k - lag, edges of chunk k - 2 lag, for k = 0, 1, ...
    (lag = the number of chunks: the three whole passes one after the other). The loop
    sits in a one-iteration ``prange`` as the solver's passes do: Numba's outlined
    parallel body compiles the same loops 1.6x faster than a plain compiled function."""
    cgeo, egeo, rgeo = geo.cgeo, geo.egeo, geo.rgeo
    cell_edges, cell_edge_side, edge_cells = geo.cell_edges, geo.cell_edge_side, geo.edge_cells
    h_dry, epress = par.h_dry, par.epress
    balance, eflux, rate = buf.balance, buf.eflux, buf.rate
    how = (balance, buf.recon, par.second, par.solver)
    lanes = (buf.x, buf.y, buf.lanes, 0)
    n_chunk = len(cell_bounds) - 1
    n_cell = q.shape[0]
    n_interior = geo.n_interior
    bad = 0
    for _ in prange(1):
        for k in range(n_chunk + 2 * lag):
            if k < n_chunk:
                for c in range(np.uint64(cell_bounds[k]), np.uint64(cell_bounds[k + 1])):
                    prefetch_cell_edges(c, n_cell, cell_edges, eflux, egeo)
                    bad += update_cell(c, q, prim, geo, buf, held, dt, par, q_new, prim_new, fixed)
            j = k - lag
            if 0 <= j < n_chunk:
                for c in range(np.uint64(cell_bounds[j]), np.uint64(cell_bounds[j + 1])):
                    prefetch_neighbours(c, n_cell, cell_edges, edge_cells, egeo, prim_new)
                    kg = pressure_coefficient(prim_new, cgeo, epress, c, 0.0)
                    balance[c] = hydrostatic_fraction(
                        prim_new, cgeo, rgeo, cell_edges, cell_edge_side, edge_cells, h_dry, c, kg
                    )
                    prim_new[c, P_DIV] = 0.0
                    prim_new[c, P_KG] = kg
            i = k - 2 * lag
            if 0 <= i < n_chunk:
                e0 = edge_bounds[i]
                while e0 < edge_bounds[i + 1]:
                    e1 = min(e0 + BLOCK, edge_bounds[i + 1])
                    n = 0
                    for e in range(np.uint64(e0), np.uint64(e1)):
                        prefetch_edge(e, n_interior, edge_cells, prim_new, cgeo)
                        r = wp_edge(e, prim_new, cgeo, egeo, edge_cells, h_dry, how, eflux, rate, lanes, n)
                        n += r[1]
                    flush_lanes(par.solver, lanes, n, egeo, h_dry, par.phys, buf)
                    e0 = e1
    return bad


def probe(n_target: int, chunk: int, rounds: int, calls: int, mesh_cache: Path) -> None:
    mesh = mesh_for(n_target, 0.0, mesh_cache, "hilbert")
    numerics = Numerics(scheme="wave-propagation", riemann="hllc", order=1)
    sim = Simulation(mesh, model_for("water"), numerics, boundaries={})
    sim.set_state(initial_thickness("water", mesh))
    for _ in range(3):
        sim.step(np.inf)
    st, w = sim.stepper, sim.stepper.work
    q, prim = sim.state.q, sim.state.prim
    n = q.shape[0]
    cell_bounds = np.unique(np.append(np.arange(0, n, chunk), n)).astype(np.int64)
    lower = st.edge_cells[: st.n_interior, 0]  # interior edges are in the order of their lower cell
    assert np.all(np.diff(lower) >= 0)
    edge_bounds = np.searchsorted(lower, cell_bounds).astype(np.int64)
    n_chunk = len(cell_bounds) - 1
    empty = np.zeros(0, np.uint8)
    dt = st.cfl_step(np.inf)
    arrays = [q, prim, w.q_new, w.prim_new, w.eflux, w.rate, w.balance]
    saved = [a.copy() for a in arrays]
    evict = np.zeros(8_000_000)
    state = (q, prim, w.q_new, w.prim_new, st.geo, st.par, st.buf)

    def run(lag: int) -> float:
        for a, b in zip(arrays, saved, strict=True):
            np.copyto(a, b)
        evict[:] += 1.0
        t0 = time.perf_counter()
        sweep(*state, empty, empty, dt, cell_bounds, edge_bounds, lag)
        return time.perf_counter() - t0

    run(n_chunk), run(1)  # compile
    run(n_chunk)
    reference = (w.q_new.copy(), w.eflux.copy())
    run(1)
    cells = int((w.q_new != reference[0]).any(axis=1).sum())
    edges = int((w.eflux != reference[1]).any(axis=1).sum())
    times: dict[int, list[float]] = {n_chunk: [], 1: []}
    for r in range(rounds):
        for lag in (n_chunk, 1) if r % 2 == 0 else (1, n_chunk):
            times[lag].append(statistics.median(run(lag) for _ in range(calls)))
    sep, fused = np.array(times[n_chunk]), np.array(times[1])
    ratio = sep / fused
    print(
        f"{n} cells, chunks of {chunk} ({n_chunk}): three passes {1e3 * np.median(sep):.2f} ms, "
        f"interleaved {1e3 * np.median(fused):.2f} ms; per-round ratio median {np.median(ratio):.3f} "
        f"(min {ratio.min():.3f}, max {ratio.max():.3f}, {rounds} rounds of {calls} calls); "
        f"the interleaved order changed {cells} cells and {edges} edges"
    )


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--sizes", default="50000", help="triangles, comma-separated (default 50000)")
    p.add_argument("--chunks", default="2048", help="cells per chunk, comma-separated (default 2048)")
    p.add_argument("--rounds", type=int, default=5)
    p.add_argument("--calls", type=int, default=10, help="timed calls per round and order (median)")
    p.add_argument("--mesh-cache", type=Path, default=Path("/tmp/unsgran-bench-meshes"))
    args = p.parse_args(argv)
    numba.set_num_threads(1)
    for size in (int(s) for s in args.sizes.split(",")):
        for chunk in (int(c) for c in args.chunks.split(",")):
            probe(size, chunk, args.rounds, args.calls, args.mesh_cache)
    return 0


if __name__ == "__main__":
    sys.exit(main())
