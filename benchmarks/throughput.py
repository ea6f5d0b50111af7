"""Throughput of the solver in triangle-updates per second, at first and second order.

One triangle-update is one cell advanced by one time step, so a mesh of n triangles
stepped N times in t seconds does n * N / t updates per second. At second order a step
has two Heun stages (two edge and cell passes, plus the averaging); it still counts as
one update per cell, so the two orders are compared at equal steps. Every cell counts,
wet or dry, so the cases are set up with (nearly) every cell wet and moving:

- ``sh``: dry Savage-Hutter material with Coulomb friction (phi_bed = 20 deg,
  phi_int = 30 deg, hydrostatic earth pressure) on a 30 deg slope, released as a
  0.1 m thick layer over all but a 2 cm margin of the 1 m x 1 m plane; since
  tan 30 > tan 20 it accelerates down the slope everywhere.
- ``water``: a frictionless dam break on a flat plane, 1 m deep for x < 0.5 m and
  0.1 m beyond (wet everywhere), with 2 % ripples (5 cm wavelength) on the depths so
  that every cell moves from the first step: water exactly at rest takes a shortcut in
  the wave-propagation edge pass.
- ``pile`` (for the 1 -> 2 thread scaling only, not the targets): the ``sh`` material
  released in a 0.15 m circle centred at (0.25, 0.75), about 7 % of the plane, so most
  cells and edges are dry and cheap and the wet ones sit together in the numbering.

Both run on gmsh-meshed unstructured 1 m x 1 m rectangles with walls all round. Per
case the simulation is built (kernels compiled or loaded from the cache), stepped a few
times to warm up, then timed in blocks of N steps with ``time.perf_counter``; the table
gives the median, min and max over the blocks, and how much CPU other processes took
meanwhile (the numbers are only meaningful on an otherwise idle machine). Meshes are
cached as .msh files (gmsh takes ~15 s for 200k triangles).

    python benchmarks/throughput.py                         # both cases, 50k and 200k
    python benchmarks/throughput.py --threads 1,2 --sizes 50000 --profile
    python benchmarks/throughput.py --scheme fractional-step --json out.json
    python benchmarks/throughput.py --order 1,2 --threads 1,2 --renumber hilbert
    python benchmarks/throughput.py --sizes 50000,200000,800000 --renumber hilbert  # size sweep
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import os
import platform
import statistics
import sys
import tempfile
import time
from collections import defaultdict
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numba
import numpy as np

from unsgran import layout as L
from unsgran.geometry import rectangle
from unsgran.io.meshfile import read_mesh, write_mesh
from unsgran.mesh import Mesh, RawMesh, build_mesh
from unsgran.physics.model import Model, SavageHutter
from unsgran.solver import SCHEMES, Numerics, Simulation

TARGET = 10e6  # triangle-updates/s for dry SH with friction on a 2-core machine
TARGET_ORDER2 = 5e6  # triangle-updates/s at second order (issue 5), two Heun stages = one update
TARGET_SH_VS_WATER = 1.5  # issue 7: dry granular flow within 1.5x of the water case's cost

# gmsh's Frontal-Delaunay gives about MESH_K / size**2 triangles on a unit square
# (calibrated: size 0.0068 -> 50,202 triangles, 0.0034 -> 200,314).
MESH_K = 2.3213

CASES = {
    "sh": "dry Savage-Hutter, Coulomb phi_bed=20, 30 deg slope",
    "water": "frictionless dam break 1 m / 0.1 m with 2 % ripples, flat",
    "pile": "the sh material released in a 0.15 m circle in one quadrant: mostly dry (scaling only)",
}
CASE_SLOPE = {"sh": 30.0, "water": 0.0, "pile": 30.0}
RENUMBER = ("none", "hilbert")
QUIET = 0.2  # a block counts as quiet when other processes used less than this many CPUs


@dataclass
class Result:
    case: str
    scheme: str
    order: int  # 1: forward Euler; 2: limited reconstruction + Heun (two stages = one update)
    threads: int
    renumber: str
    n_cell: int
    n_edge: int
    steps_per_block: int
    blocks: int
    median: float  # triangle-updates / s
    min: float
    max: float
    ms_per_step: float  # at the median
    ns_per_update: float  # wall time per triangle-step at the median [ns]
    setup_s: float  # Simulation() incl. kernel compile / cache load
    warmup_s: float
    sim_time: float  # simulated time at the end [s]
    wet_fraction: float  # of cells at the end (h > h_dry)
    moving_fraction: float  # of cells at the end (speed > 0)
    other_cpus: float | None  # CPUs' worth of time other processes used while timing
    steal: float | None  # fraction of CPU time the hypervisor took while timing
    quiet_median: float | None  # median over the blocks with other_cpus < QUIET (>= 3 of them)
    per_cpu_second: float  # median of n * steps / (CPU time of this process, all threads)
    block_rates: list[float] = field(default_factory=list)
    block_other_cpus: list[float | None] = field(default_factory=list)
    profile: dict[str, float] | None = None


# -- meshes -----------------------------------------------------------------------------


def cached_rectangle(n_target: int, slope_deg: float, cache: Path) -> RawMesh:
    """The unstructured gmsh 1 m x 1 m rectangle of about n_target triangles on a plane of
    the given slope, read from the .msh cache or meshed once and cached."""
    size = round(math.sqrt(MESH_K / n_target), 6)
    cache.mkdir(parents=True, exist_ok=True)
    path = cache / f"rectangle_size{size:.6f}_slope{slope_deg:g}.msh"
    if path.is_file():
        return read_mesh(path)
    t0 = time.perf_counter()
    raw = rectangle(1.0, 1.0, size, slope_deg=slope_deg)
    print(
        f"  meshed {len(raw.triangles)} triangles (size {size} m, slope {slope_deg:g} deg) "
        f"in {time.perf_counter() - t0:.1f} s -> {path}",
        flush=True,
    )
    write_mesh(raw, path)
    return raw


def mesh_for(n_target: int, slope_deg: float, cache: Path, renumber: str) -> Mesh:
    """An unstructured 1 m x 1 m rectangle of about n_target triangles (cached as .msh),
    in gmsh's numbering (``none``) or renumbered along a Hilbert curve as case runs load
    their meshes (``hilbert``: ``build_mesh(reorder=True)``, ``[mesh] reorder``)."""
    return build_mesh(cached_rectangle(n_target, slope_deg, cache), reorder=renumber == "hilbert")


def initial_thickness(case: str, mesh: Mesh) -> np.ndarray:
    x = mesh.cell_centroid[:, 0]
    y = mesh.cell_centroid[:, 1]
    if case == "sh":
        inside = (x > 0.02) & (x < 0.98) & (y > 0.02) & (y < 0.98)
        return np.where(inside, 0.1, 0.0)
    if case == "pile":  # 7 % of the plane, all of it in one half of the Hilbert numbering
        return np.where((x - 0.25) ** 2 + (y - 0.75) ** 2 < 0.15**2, 0.1, 0.0)
    # 2 % ripples: water exactly at rest (equal depths, zero velocity) takes a shortcut in
    # the wave-propagation edge pass, so without them most cells far from the dam would
    # cost almost nothing until the waves reach them.
    ripple = 1.0 + 0.02 * np.cos(2 * np.pi * x / 0.05) * np.cos(2 * np.pi * y / 0.05)
    return np.where(x < 0.5, 1.0, 0.1) * ripple


def model_for(case: str) -> Model:
    if case in ("sh", "pile"):
        return Model(SavageHutter(phi_bed_deg=20.0, phi_int_deg=30.0, earth_pressure="hydrostatic"))
    return Model(SavageHutter(phi_bed_deg=0.0, phi_int_deg=0.0, earth_pressure="hydrostatic"))


# -- machine load -----------------------------------------------------------------------


class LoadMeter:
    """CPU time other processes (and the hypervisor) took between start() and stop()."""

    def _sample(self) -> tuple[float, float, float, float] | None:
        try:
            with open("/proc/stat") as fh:
                v = [int(t) for t in fh.readline().split()[1:9]]
        except (OSError, ValueError):
            return None
        busy = v[0] + v[1] + v[2] + v[5] + v[6]  # user nice system irq softirq (not idle/iowait)
        own = os.times()
        return busy, v[7], sum(v), own.user + own.system

    def start(self) -> None:
        self._t0 = time.perf_counter()
        self._s0 = self._sample()

    def stop(self) -> tuple[float | None, float | None]:
        wall = time.perf_counter() - self._t0
        s1 = self._sample()
        if self._s0 is None or s1 is None or wall <= 0:
            return None, None
        hz = os.sysconf("SC_CLK_TCK")
        busy, steal, total, own = (b - a for a, b in zip(self._s0, s1, strict=True))
        others = max(0.0, busy / hz - own) / wall
        return others, (steal / total if total else 0.0)


def wait_quiet(max_wait: float, window: float = 0.3) -> None:
    """Sleep until other processes use less than QUIET CPUs over ``window`` s (at most max_wait s)."""
    deadline = time.perf_counter() + max_wait
    meter = LoadMeter()
    while time.perf_counter() < deadline:
        meter.start()
        time.sleep(window)
        others, _ = meter.stop()
        if others is None or others < QUIET:
            return


# -- timing -----------------------------------------------------------------------------


def run_steps(sim: Simulation, n: int) -> None:
    for _ in range(n):
        if sim.step(np.inf) == 0.0:
            raise RuntimeError("the flow came to rest during the benchmark: nothing to time")


class Bench:
    """One configuration (case, mesh, scheme, order, threads): built and warmed up once,
    then timed block by block, so that several configurations can be timed alternately
    (their ratios then see the same machine load)."""

    def __init__(
        self,
        case: str,
        mesh: Mesh,
        scheme: str,
        order: int,
        threads: int,
        renumber: str,
        steps: int | None,
        warmup: int,
        block_seconds: float,
    ):
        self.case, self.mesh, self.scheme, self.order = case, mesh, scheme, order
        self.threads, self.renumber = threads, renumber
        numba.set_num_threads(threads)
        t0 = time.perf_counter()
        numerics = Numerics(scheme=scheme, riemann="hllc", order=order)
        self.sim = Simulation(mesh, model_for(case), numerics, boundaries={})
        self.sim.set_state(initial_thickness(case, mesh))
        self.setup = time.perf_counter() - t0
        t0 = time.perf_counter()
        run_steps(self.sim, 2)  # anything left lazy happens here
        t1 = time.perf_counter()
        run_steps(self.sim, max(warmup - 2, 1))
        t2 = time.perf_counter()
        self.warmup = t2 - t0
        per_step = (t2 - t1) / max(warmup - 2, 1)
        # blocks of about block_seconds each
        self.steps = steps if steps is not None else max(5, math.ceil(block_seconds / per_step))
        self.rates: list[float] = []
        self.others: list[float | None] = []
        self.cpu_rates: list[float] = []
        self._busy = self._steal = self._wall = 0.0

    def time_block(self, quiet_wait: float = 0.0) -> None:
        numba.set_num_threads(self.threads)
        if quiet_wait > 0:
            wait_quiet(quiet_wait)
        n = self.mesh.n_cell
        meter = LoadMeter()
        meter.start()
        b0, c0 = time.perf_counter(), time.process_time()
        run_steps(self.sim, self.steps)
        dt = time.perf_counter() - b0
        self.cpu_rates.append(n * self.steps / max(time.process_time() - c0, 1e-9))
        others, steal = meter.stop()
        self.rates.append(n * self.steps / dt)
        self.others.append(others)
        if others is not None:
            self._busy += others * dt
            self._steal += steal * dt
            self._wall += dt

    def result(self, profile: bool) -> Result:
        sim, n, rates = self.sim, self.mesh.n_cell, self.rates
        quiet = [r for r, o in zip(rates, self.others, strict=True) if o is not None and o < QUIET]
        h = sim.q[:, L.H]
        speed = np.hypot(sim.prim[:, L.P_U1], sim.prim[:, L.P_U2])
        median = statistics.median(rates)
        numba.set_num_threads(self.threads)
        return Result(
            case=self.case,
            scheme=self.scheme,
            order=self.order,
            threads=self.threads,
            renumber=self.renumber,
            n_cell=n,
            n_edge=self.mesh.topology.n_edge,
            steps_per_block=self.steps,
            blocks=len(rates),
            median=median,
            min=min(rates),
            max=max(rates),
            ms_per_step=1e3 * n / median,
            ns_per_update=1e9 / median,
            setup_s=self.setup,
            warmup_s=self.warmup,
            sim_time=sim.time,
            wet_fraction=float(np.mean(h > sim.numerics.h_dry)),
            moving_fraction=float(np.mean(speed > 0.0)),
            other_cpus=self._busy / self._wall if self._wall else None,
            steal=self._steal / self._wall if self._wall else None,
            quiet_median=statistics.median(quiet) if len(quiet) >= 3 else None,
            per_cpu_second=statistics.median(self.cpu_rates),
            block_rates=rates,
            block_other_cpus=self.others,
            profile=phase_profile(sim, max(self.steps, 10)) if profile else None,
        )


class _TimedKernels:
    """Stands in for a Simulation's kernel module and times every kernel call by name."""

    def __init__(self, module, times: dict[str, float]):
        self._module = module
        self._times = times

    def __getattr__(self, name):
        return _timed(getattr(self._module, name), name, self._times)


def _timed(fn, name: str, times: dict[str, float]):
    if not callable(fn):
        return fn

    def call(*args, **kwargs):
        t0 = time.perf_counter()
        try:
            return fn(*args, **kwargs)
        finally:
            times[name] += time.perf_counter() - t0

    return call


def phase_profile(sim: Simulation, steps: int) -> dict[str, float]:
    """Mean wall time [ms] per step of each kernel Simulation.step calls, of the whole
    step, and of the rest (Python and numpy: rate.max(), the outflow sum, bookkeeping);
    plus the size of the arrays a step works on."""
    stepper = sim.stepper
    kernels, edge_kernel = stepper.kernels, stepper.edge_kernel
    per_kernel: dict[str, list[float]] = defaultdict(list)
    totals = []
    try:
        for _ in range(steps):
            times: dict[str, float] = defaultdict(float)
            stepper.kernels = _TimedKernels(kernels, times)
            stepper.edge_kernel = _timed(edge_kernel, "edge_interior", times)
            t0 = time.perf_counter()
            run_steps(sim, 1)
            totals.append(time.perf_counter() - t0)
            for name, t in times.items():
                per_kernel[name].append(t)
    finally:
        stepper.kernels, stepper.edge_kernel = kernels, edge_kernel
    out = {name: 1e3 * sum(v) / steps for name, v in per_kernel.items()}
    out["step"] = 1e3 * sum(totals) / steps
    out["python_rest"] = out["step"] - sum(v for k, v in out.items() if k != "step")
    out["working_set_bytes"] = float(sum(v.nbytes for v in sim.arrays().values()))
    return out


@numba.njit(parallel=True, cache=False)
def _triad(a, b, c, s):
    for i in numba.prange(a.shape[0]):
        a[i] = b[i] + s * c[i]


def stream_bandwidth(n: int = 20_000_000) -> float:
    """STREAM-triad bandwidth [GB/s] with the current thread count (3 arrays of n doubles,
    counting 24 bytes per element, i.e. without the write-allocate)."""
    a = np.zeros(n)
    b = np.ones(n)
    c = np.ones(n)
    _triad(a, b, c, 3.0)
    best = math.inf
    for _ in range(5):
        t0 = time.perf_counter()
        _triad(a, b, c, 3.0)
        best = min(best, time.perf_counter() - t0)
    return 24 * n / best / 1e9


# -- reporting --------------------------------------------------------------------------


def fmt_rate(r: float) -> str:
    return f"{r / 1e6:7.2f} M"


def print_table(results: list[Result]) -> None:
    head = (
        f"{'case':6} {'scheme':17} {'ord':>3} {'numbering':9} {'thr':>3} {'cells':>7} {'steps':>5}x{'blk':<3}"
        f" {'median':>9} {'min':>9} {'max':>9} {'ms/step':>7} {'ns/upd':>6} {'wet':>4} {'moving':>6}"
        f" {'others':>6} {'steal':>5} {'quiet':>9} {'per-CPU-s':>9}"
    )
    print()
    print(
        "triangle-updates per second (M = 10^6); others = CPUs' worth of time other processes took"
        f" meanwhile; quiet = median of the blocks with others < {QUIET};\nper-CPU-s = updates per"
        " second of this process's CPU time (all threads; spin-waits count, descheduled time not)"
    )
    print(head)
    print("-" * len(head))
    for r in results:
        others = "?" if r.other_cpus is None else f"{r.other_cpus:.2f}"
        steal = "?" if r.steal is None else f"{r.steal:.0%}"
        quiet = "-" if r.quiet_median is None else fmt_rate(r.quiet_median)
        print(
            f"{r.case:6} {r.scheme:17} {r.order:3d} {r.renumber:9} {r.threads:3d} {r.n_cell:7d}"
            f" {r.steps_per_block:5d}x{r.blocks:<3d} {fmt_rate(r.median)} {fmt_rate(r.min)}"
            f" {fmt_rate(r.max)} {r.ms_per_step:7.2f} {r.ns_per_update:6.0f} {r.wet_fraction:4.0%}"
            f" {r.moving_fraction:6.0%}"
            f" {others:>6} {steal:>5} {quiet:>9} {fmt_rate(r.per_cpu_second)}"
        )
    sh = [r for r in results if r.case == "sh" and r.order == 1]
    if sh:
        best = max(r.median for r in sh)
        verdict = "meets" if best >= TARGET else f"is {best / TARGET:.0%} of"
        print(f"\nbest dry-SH order-1 median {best / 1e6:.2f} M/s {verdict} the target {TARGET / 1e6:g} M/s")
    second = [r for r in results if r.order == 2 and r.case != "pile"]  # pile: mostly dry cells
    if second:
        best = max(r.median for r in second)
        verdict = "meets" if best >= TARGET_ORDER2 else f"is {best / TARGET_ORDER2:.0%} of"
        print(f"best order-2 median {best / 1e6:.2f} M/s {verdict} the target {TARGET_ORDER2 / 1e6:g} M/s")
    print_ratios(results)
    if any(r.other_cpus is not None and r.other_cpus > 0.25 for r in results):
        print("warning: other processes were busy while timing; these numbers understate the code")
    for r in results:
        if not r.profile:
            continue
        p = dict(r.profile)
        ws = p.pop("working_set_bytes")
        step = p.pop("step")
        rest = p.pop("python_rest")
        print(
            f"\nprofile {r.case} {r.scheme} {r.renumber} {r.threads} thr, {r.n_cell} cells"
            f" (working set {ws / 1e6:.1f} MB = {ws / r.n_cell:.0f} B/cell): ms per step"
        )
        for name, t in sorted(p.items(), key=lambda kv: -kv[1]):
            print(f"  {name:16} {t:8.3f}  {t / step:4.0%}")
        print(f"  {'python/numpy':16} {rest:8.3f}  {rest / step:4.0%}")
        print(
            f"  {'step':16} {step:8.3f}  -> {ws / (step / 1e3) / 1e9:.1f} GB/s if each array is touched once"
        )
        if "edge_interior" in p:
            print(f"  interior edges: {r.n_edge / p['edge_interior'] / 1e3:.2f} M edges/s", end="")
        if "cell_pass" in p:
            print(f"; cell pass: {r.n_cell / p['cell_pass'] / 1e3:.2f} M cells/s", end="")
        print()


def ratio_rows(results: list[Result]) -> list[dict[str, object]]:
    """Ratios between configurations timed alternately: cost of sh vs water, of order 2 vs
    order 1 (same everything else), the speed-up from 1 thread, and cost per triangle-step
    vs the smallest mesh."""
    key = {(r.case, r.scheme, r.order, r.renumber, r.threads, r.n_cell): r for r in results}
    rows = []
    for (case, scheme, order, num, thr, n), r in key.items():
        w = key.get(("water", scheme, order, num, thr, n))
        if case == "sh" and w is not None:
            rows.append(
                {
                    "what": "sh/water cost",
                    "scheme": scheme,
                    "order": order,
                    "numbering": num,
                    "threads": thr,
                    "cells": n,
                    "ratio": w.median / r.median,
                    "target": TARGET_SH_VS_WATER,
                }
            )
        o1 = key.get((case, scheme, 1, num, thr, n))
        if order == 2 and o1 is not None:
            rows.append(
                {
                    "what": "order2/order1 cost",
                    "case": case,
                    "scheme": scheme,
                    "numbering": num,
                    "threads": thr,
                    "cells": n,
                    "ratio": o1.median / r.median,
                }
            )
        t1 = key.get((case, scheme, order, num, 1, n))
        if thr > 1 and t1 is not None:
            rows.append(
                {
                    "what": f"speed-up 1 -> {thr} threads",
                    "case": case,
                    "scheme": scheme,
                    "order": order,
                    "numbering": num,
                    "cells": n,
                    "ratio": r.median / t1.median,
                }
            )
    sizes = sorted({r.n_cell for r in results})
    for r in results:
        if len(sizes) > 1 and r.n_cell != sizes[0]:
            base = key.get((r.case, r.scheme, r.order, r.renumber, r.threads, sizes[0]))
            if base is not None:
                rows.append(
                    {
                        "what": "cost/triangle-step vs smallest",
                        "case": r.case,
                        "scheme": r.scheme,
                        "order": r.order,
                        "numbering": r.renumber,
                        "threads": r.threads,
                        "cells": r.n_cell,
                        "ratio": base.median / r.median,
                    }
                )
    return rows


def print_ratios(results: list[Result]) -> None:
    rows = ratio_rows(results)
    if not rows:
        return
    print("\nratios of medians (timed alternately; cost = 1 / throughput):")
    for row in rows:
        extra = ", ".join(f"{k}={v}" for k, v in row.items() if k not in ("what", "ratio", "target"))
        target = f"  (target <= {row['target']:g})" if "target" in row else ""
        print(f"  {row['what']:32} {row['ratio']:5.2f}  {extra}{target}")


def machine() -> dict[str, object]:
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {
        "cpu": cpu,
        "nproc": os.cpu_count(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "numba": numba.__version__,
        "numba_max_threads": numba.config.NUMBA_NUM_THREADS,
    }


def int_list(text: str) -> list[int]:
    return [int(float(t)) for t in text.split(",") if t.strip()]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0], formatter_class=argparse.ArgumentDefaultsHelpFormatter
    )
    ap.add_argument("--sizes", type=int_list, default=[50_000, 200_000], help="target triangle counts")
    ap.add_argument("--threads", type=int_list, default=None, help="Numba thread counts (default: Numba's)")
    ap.add_argument("--scheme", default="wave-propagation", help=f"comma-separated, from {sorted(SCHEMES)}")
    ap.add_argument("--cases", default="sh,water", help=f"comma-separated, from {list(CASES)}")
    ap.add_argument(
        "--renumber",
        default="none",
        help=f"comma-separated, from {list(RENUMBER)}: the mesh in gmsh's numbering (none) or "
        "renumbered for cache locality as case runs load it (hilbert, [mesh] reorder)",
    )
    ap.add_argument("--order", default="1", help="comma-separated scheme orders, from 1, 2")
    ap.add_argument("--steps", type=int, default=None, help="steps per timed block (default: auto)")
    ap.add_argument("--block-seconds", type=float, default=0.5, help="target length of a block (auto)")
    ap.add_argument("--repeats", type=int, default=7, help="timed blocks per case (>= 5)")
    ap.add_argument("--warmup", type=int, default=10, help="untimed steps first")
    ap.add_argument(
        "--quiet-wait",
        type=float,
        default=0.0,
        help="before each block wait up to this many s for other processes to go quiet",
    )
    ap.add_argument("--profile", action="store_true", help="time each kernel, and the memory bandwidth")
    ap.add_argument("--mesh-cache", type=Path, default=Path(tempfile.gettempdir()) / "unsgran-bench-meshes")
    ap.add_argument("--json", type=Path, default=None, help="write all results here")
    args = ap.parse_args(argv)

    def names(text: str, allowed) -> list[str]:
        chosen = [t.strip() for t in text.split(",") if t.strip()]
        if bad := [t for t in chosen if t not in allowed]:
            ap.error(f"unknown {bad}; choose from {sorted(allowed)}")
        return chosen

    cases = names(args.cases, CASES)
    schemes = names(args.scheme, SCHEMES)
    numberings = names(args.renumber, RENUMBER)
    order_list = int_list(args.order)
    if bad := [o for o in order_list if o not in (1, 2)]:
        ap.error(f"--order {bad}: choose from 1, 2")
    if args.repeats < 5:
        ap.error("--repeats must be at least 5")
    max_threads = numba.config.NUMBA_NUM_THREADS
    threads = args.threads or [numba.get_num_threads()]
    if bad := [t for t in threads if not 1 <= t <= max_threads]:
        ap.error(f"--threads {bad}: Numba allows 1..{max_threads} here (NUMBA_NUM_THREADS)")

    info = machine()
    print(
        f"{info['cpu']}, {info['nproc']} CPUs; Python {info['python']}, numpy {info['numpy']}, "
        f"numba {info['numba']} (up to {max_threads} threads)",
        flush=True,
    )
    results: list[Result] = []
    for n_target in args.sizes:
        # every configuration of one mesh size is built first, then timed block by block in
        # turn, so that ratios between them (sh / water, order 2 / order 1, 1 / 2 threads)
        # come from the same stretch of machine load
        benches: list[Bench] = []
        timing = (args.steps, args.warmup, args.block_seconds)
        for case, numbering in itertools.product(cases, numberings):
            mesh = mesh_for(n_target, CASE_SLOPE[case], args.mesh_cache, numbering)
            for scheme, order, t in itertools.product(schemes, order_list, threads):
                benches.append(Bench(case, mesh, scheme, order, t, numbering, *timing))
        for _ in range(args.repeats):
            for b in benches:
                b.time_block(args.quiet_wait)
        for b in benches:
            r = b.result(args.profile)
            print(
                f"  {r.case:5} {r.scheme:17} order {r.order} {r.renumber:7} {r.threads} thr"
                f" {r.n_cell:7d} cells:"
                f" median {r.median / 1e6:.2f} M/s (min {r.min / 1e6:.2f},"
                f" max {r.max / 1e6:.2f}; setup {r.setup_s:.1f} s)",
                flush=True,
            )
            results.append(r)
        del benches
    bandwidth = {}
    if args.profile:
        for t in threads:
            numba.set_num_threads(t)
            bandwidth[t] = stream_bandwidth()
    layer = numba.threading_layer()
    print_table(results)
    if bandwidth:
        print("\nSTREAM triad: " + ", ".join(f"{bw:.1f} GB/s with {t} thr" for t, bw in bandwidth.items()))
    print(f"numba threading layer: {layer}; load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    if args.json:
        payload = {
            "machine": info | {"threading_layer": layer},
            "target_sh": TARGET,
            "target_order2": TARGET_ORDER2,
            "load_average": os.getloadavg(),
            "ratios": ratio_rows(results),
            "stream_triad_gb_s": bandwidth,
            "results": [asdict(r) for r in results],
        }
        args.json.write_text(json.dumps(payload, indent=2) + "\n")
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
