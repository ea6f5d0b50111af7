"""How much of the material a run still updates does not change: the wet cells whose state
is bit-for-bit the same over a number of steps, at given times of a case.

    .venv/bin/python benchmarks/static_cells.py examples/terrain_jacksboro.toml --at 60 120 200

For each time: the run is stepped to it, then ``--steps`` steps further, and a wet cell
counts as unchanged if its whole state (h, the momentum, the pore variable) is the same
after every one of them. Printed with the moving fraction of the volume and, for the
cells that did change, their thickness and how much of it changed. With ``--rings``: the
wet cells that stay unchanged and lie more than that many rings of neighbours away from
every cell that changed (or every open edge), the part a step could skip if it skipped the
cells whose neighbourhood of that radius did not change.
"""

from __future__ import annotations

import argparse

import numpy as np

from unsgran.mesh.topology import cell_neighbours
from unsgran.preparation import prepare


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("case", help="case TOML file")
    ap.add_argument("--at", type=float, nargs="+", required=True, help="times [s], increasing")
    ap.add_argument("--steps", type=int, default=20, help="steps compared from each time")
    ap.add_argument("--rings", type=int, nargs="*", default=[], help="dilation radii to report")
    args = ap.parse_args(argv)
    prepared = prepare(args.case)
    sim = prepared.sim
    print("   t [s]  steps    wet  unchanged        moving  changed cells: h p10/p50/p90 [m], |dh|/h p50")
    for t in args.at:
        while sim.state.time < t:
            sim.step(t - sim.state.time)
        start = sim.state.q.copy()
        previous = start.copy()
        same = np.ones(len(start), bool)
        for _ in range(args.steps):
            sim.step(np.inf)
            same &= (sim.state.q == previous).all(axis=1)
            previous = sim.state.q.copy()
        wet = start[:, 0] > 0.0
        changed = wet & ~same
        moving = 100.0 * sim.moving_volume() / prepared.initial_volume
        line = (
            f"{sim.state.time:8.1f} {sim.state.steps:6d} {wet.sum():6d} {(wet & same).sum():6d} "
            f"({100.0 * (wet & same).sum() / max(wet.sum(), 1):5.1f} %) {moving:7.3f} %"
        )
        if changed.any():
            h = start[changed, 0]
            rel = np.abs(sim.state.q[changed, 0] - h) / np.maximum(h, 1e-30)
            p10, p50, p90 = np.percentile(h, [10, 50, 90])
            line += f"  {p10:.3f}/{p50:.3f}/{p90:.3f}, {np.median(rel):.2f}"
        for r in args.rings:
            near = dilate(sim.stepper.geo, ~same, r)
            far = wet & same & ~near
            share = 100.0 * far.sum() / max(wet.sum(), 1)
            line += f"\n{'':15s}beyond {r:2d} rings of a change: {far.sum():6d} ({share:5.1f} %)"
        print(line, flush=True)
    return 0


def dilate(geo, seed: np.ndarray, rings: int) -> np.ndarray:
    """The cells within ``rings`` rings of neighbours of a ``seed`` cell (boolean (n_cell,),
    in the solver's cell order); a cell with an open or inflow edge counts as a seed."""
    nbr = cell_neighbours(geo.cell_edges, geo.cell_edge_side, geo.edge_cells)
    near = seed | (geo.cell_edges >= geo.n_wall_end).any(axis=1)
    for _ in range(rings):
        grown = near.copy()
        for k in range(3):
            ok = nbr[:, k] >= 0
            grown[ok] |= near[nbr[ok, k]]
        near = grown
    return near


if __name__ == "__main__":
    raise SystemExit(main())
