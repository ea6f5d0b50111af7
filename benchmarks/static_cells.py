"""How much of the material a run still updates does not change: the wet cells whose state
is bit-for-bit the same over a number of steps, at given times of a case.

    .venv/bin/python benchmarks/static_cells.py examples/terrain_jacksboro.toml --at 60 120 200

For each time: the run is stepped to it, then ``--steps`` steps further, and a wet cell
counts as unchanged if its whole state (h, the momentum, the pore variable) is the same
after every one of them. Printed with the moving fraction of the volume and, for the
cells that did change, their thickness and how much of it changed.
"""

from __future__ import annotations

import argparse

import numpy as np

from unsgran.preparation import prepare


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("case", help="case TOML file")
    ap.add_argument("--at", type=float, nargs="+", required=True, help="times [s], increasing")
    ap.add_argument("--steps", type=int, default=20, help="steps compared from each time")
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
        print(line, flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
