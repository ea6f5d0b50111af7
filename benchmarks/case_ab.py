"""A/B of two source trees on a case file: the wall time of the time loop to a given time,
each tree in its own fresh process, alternately, and whether both end in the same state.

    python benchmarks/case_ab.py /tmp/main-clone . examples/terrain_jacksboro.toml --until 150 \
        --threads 1,2 --rounds 5

Each round runs both trees (the order swapped every round, so both see the same stretch of
machine load) with ``PYTHONPATH`` = the tree and its own ``NUMBA_CACHE_DIR`` (one untimed
run first fills it). A run prepares the case (mesh, release), then times
``Simulation.step`` until the simulated time reaches ``--until`` (no outputs written).
Printed per thread count: each tree's median wall time [s], steps, the median of the
per-round ratios A / B (above 1: B is faster) and whether the final states (q, prim,
h_max, speed_max) are bit for bit the same.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

CHILD = r"""
import hashlib, json, sys, time
from unsgran.preparation import prepare
sim = prepare(sys.argv[1]).sim
until = float(sys.argv[2])
t0 = time.perf_counter()
while sim.state.time < until:
    sim.step(until - sim.state.time)
wall = time.perf_counter() - t0
s = sim.state
digest = hashlib.sha256(b"".join(a.tobytes() for a in (s.q, s.prim, s.h_max, s.speed_max))).hexdigest()
print(json.dumps({"wall": wall, "steps": s.steps, "digest": digest}))
"""


def run(tree: Path, cache: Path, case: Path, until: float, threads: int) -> dict:
    """One timed run of ``case`` with the code of ``tree`` (in a scratch folder, so that the
    current folder does not shadow the tree on the module path)."""
    env = dict(os.environ, PYTHONPATH=str(tree), NUMBA_CACHE_DIR=str(cache), NUMBA_NUM_THREADS=str(threads))
    with tempfile.TemporaryDirectory() as cwd:
        out = subprocess.run(
            [sys.executable, "-c", CHILD, str(case), str(until)],
            env=env,
            cwd=cwd,
            capture_output=True,
            text=True,
            check=False,
        )
    if out.returncode != 0:
        raise SystemExit(f"{tree}: the run failed:\n{out.stderr[-3000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("tree_a", type=Path, help="source tree A (holds unsgran/)")
    ap.add_argument("tree_b", type=Path, help="source tree B")
    ap.add_argument("case", type=Path, help="case TOML file (its mesh is built once if missing)")
    ap.add_argument("--until", type=float, required=True, help="simulated time to run to [s]")
    ap.add_argument("--threads", default="1", help="comma-separated thread counts")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--cache", type=Path, default=None, help="folder for the two Numba caches")
    args = ap.parse_args(argv)
    trees = [args.tree_a.resolve(), args.tree_b.resolve()]
    case = args.case.resolve()
    root = args.cache or Path(tempfile.mkdtemp(prefix="unsgran-case-ab-"))
    caches = []
    for tree in trees:
        key = hashlib.sha256(str(tree).encode()).hexdigest()[:12]
        caches.append(root / key)
        run(tree, caches[-1], case, 0.0, 1)  # fills the cache (and builds the mesh once)
    for threads in (int(t) for t in args.threads.split(",")):
        walls: list[list[float]] = [[], []]
        ends: list[dict] = [{}, {}]
        for r in range(args.rounds):
            for i in (0, 1) if r % 2 == 0 else (1, 0):
                ends[i] = run(trees[i], caches[i], case, args.until, threads)
                walls[i].append(ends[i]["wall"])
        ratios = [a / b for a, b in zip(*walls, strict=True)]
        same = ends[0]["digest"] == ends[1]["digest"]
        wall_a, wall_b = (statistics.median(w) for w in walls)
        print(
            f"threads {threads}: A {wall_a:.3f} s, B {wall_b:.3f} s "
            f"({ends[0]['steps']} / {ends[1]['steps']} steps), per-round A/B median "
            f"{statistics.median(ratios):.3f} (min {min(ratios):.3f}, max {max(ratios):.3f}), "
            f"final states {'bit-identical' if same else 'DIFFERENT'}",
            flush=True,
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
