"""Load balance of the parallel passes: CPU time of each solver thread over whole steps.

Wall-clock speed-ups from 1 to 2 threads mean little on a shared 2-core machine (any
other process stalls one of the two threads at every barrier). What the code decides is
how the work is split: run with ``OMP_WAIT_POLICY=passive`` (a thread with nothing to do
sleeps instead of spinning, so its CPU time is the work it did; the script re-executes
itself with it) and read each thread's CPU time from ``/proc/self/task``. ``balance`` =
mean / max over the solver's threads (1 = even), and ``ideal speed-up`` = sum / max: what
the split allows on an idle machine, before barriers and memory bandwidth.

Cases (the throughput benchmark's meshes, Hilbert numbering): ``dam`` the dry-bed dam
break of ``vs_anuga.py`` (water 1 m deep for x < 0.75 m, dry beyond), ``pile``, ``sh``
and ``water`` as in ``throughput.py``. Each round resets the state, steps three times
untimed, then times ``--steps`` steps.

    python benchmarks/balance.py                        # dam and pile, order 1 and 2, 50k
    python benchmarks/balance.py --cases pile --sizes 200000 --threads 2
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

if os.environ.get("OMP_WAIT_POLICY", "").lower() != "passive":  # before numba starts its threads
    os.environ["OMP_WAIT_POLICY"] = "passive"
    os.execv(sys.executable, [sys.executable, *sys.argv])

import numba  # noqa: E402
import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
import throughput as T  # noqa: E402

from unsgran.solver import Numerics, Simulation  # noqa: E402

CASES = ("dam", "pile", "sh", "water")


def thread_ticks() -> dict[int, int]:
    """CPU clock ticks (user + system) of every thread of this process."""
    out = {}
    for task in Path("/proc/self/task").iterdir():
        fields = (task / "stat").read_text().rsplit(")", 1)[1].split()
        out[int(task.name)] = int(fields[11]) + int(fields[12])
    return out


def initial_thickness(case: str, mesh) -> np.ndarray:
    if case == "dam":
        return np.where(mesh.cell_centroid[:, 0] < 0.75, 1.0, 0.0)
    return T.initial_thickness(case, mesh)


def measure(case: str, order: int, threads: int, n_target: int, steps: int, rounds: int, cache: Path):
    numba.set_num_threads(threads)
    mesh = T.mesh_for(n_target, T.CASE_SLOPE.get(case, 0.0), cache, "hilbert")
    model = T.model_for("water" if case == "dam" else case)
    sim = Simulation(mesh, model, Numerics(order=order), boundaries={})
    h0 = initial_thickness(case, mesh)
    total: dict[int, int] = {}
    wall = 0.0
    for _ in range(rounds):
        sim.set_state(h0)
        sim.time = 0.0
        for _ in range(3):
            sim.step(np.inf)
        before = thread_ticks()
        t0 = time.perf_counter()
        for _ in range(steps):
            sim.step(np.inf)
        wall += time.perf_counter() - t0
        for tid, t in thread_ticks().items():
            total[tid] = total.get(tid, 0) + t - before.get(tid, 0)
    hz = os.sysconf("SC_CLK_TCK")
    busy = sorted((t / hz for t in total.values()), reverse=True)[:threads]  # the solver's threads
    wet = float(np.mean(sim.q[:, 0] > sim.numerics.h_dry))
    return mesh.n_cell, busy, wall, wet


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cases", default="dam,pile", help=f"comma-separated, from {list(CASES)}")
    ap.add_argument("--order", type=T.int_list, default=[1, 2])
    ap.add_argument("--sizes", type=T.int_list, default=[50_000])
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--steps", type=int, default=30, help="timed steps per round (order 2: half)")
    ap.add_argument("--rounds", type=int, default=4)
    ap.add_argument(
        "--mesh-cache", type=Path, default=Path(os.environ.get("TMPDIR", "/tmp")) / "unsgran-bench-meshes"
    )
    args = ap.parse_args(argv)
    cases = [c.strip() for c in args.cases.split(",") if c.strip()]
    if bad := [c for c in cases if c not in CASES]:
        ap.error(f"unknown cases {bad}; choose from {list(CASES)}")
    print(f"threads {args.threads}, OMP_WAIT_POLICY={os.environ['OMP_WAIT_POLICY']}; CPU s per thread")
    print(f"{'case':5} {'ord':>3} {'cells':>7} {'wet':>5}  {'CPU s per thread':24} balance  ideal speed-up")
    for n_target in args.sizes:
        for case in cases:
            for order in args.order:
                steps = max(args.steps // order, 1)
                n, busy, wall, wet = measure(
                    case, order, args.threads, n_target, steps, args.rounds, args.mesh_cache
                )
                per = " ".join(f"{b:.2f}" for b in busy)
                mean = sum(busy) / len(busy)
                print(
                    f"{case:5} {order:3d} {n:7d} {wet:5.0%}  {per:24} {mean / busy[0]:7.2f}"
                    f"  {sum(busy) / busy[0]:14.2f}   (wall {wall:.2f} s)",
                    flush=True,
                )
    return 0


if __name__ == "__main__":
    sys.exit(main())
