"""unsgran side by side with ANUGA on the same mesh: throughput and error at equal cost.

The case is the dry-bed water dam break of issue 7: a flat, frictionless 1 m x 1 m box
with walls all round, water 1 m deep for x < X_DAM and dry beyond, hydrostatic pressure
(unsgran: Savage-Hutter with phi_bed = phi_int = 0 and hydrostatic earth pressure, the
``water`` material of throughput.py; ANUGA: its shallow-water domain, bed 0, no
friction, reflective walls). One gmsh mesh is built (cached as .msh) and the same nodes
and triangles are handed to both codes (``--renumber hilbert`` renumbers them once
along a Hilbert curve, for both).

Pairs compared (issue 7):

- ``order 1``: unsgran order 1 (HLLC, forward Euler) vs ANUGA ``DE0`` with every
  limiter beta set to 0 (its first-order setting);
- ``order 2``: unsgran order 2 (limited reconstruction, Heun SSP-RK2) vs ANUGA's default
  ``DE0`` (limited reconstruction, forward Euler);
- ``order 2 RK2`` (no target, for context): the same unsgran order 2 vs ANUGA ``DE1``
  (limited reconstruction, RK2 time stepping at CFL 1: two stages a step, as Heun's).

One triangle-update is one cell advanced by one time step; unsgran's two Heun stages
count as one update (as ANUGA's single DE0 stage does, and DE1's two), every triangle counts, wet or
dry. A *run* starts from the dam at rest and goes to the simulated time ``--t-throughput``;
its wall time covers the time loop only (ANUGA: ``domain.evolve``; the domain is built
afresh before each run, untimed; unsgran: ``Simulation.step`` from a reset state). The
configurations are run in turn, ``--repeats`` rounds, so every ratio comes from the
same stretch of machine load; the table gives medians.

Error at equal cost: runs to ``--t-error`` on the ``--error-sizes`` meshes (1 thread),
relative L1 error of h against Ritter's exact solution at the cell centroids,
sum |h - h_exact| A / sum h_exact A, against the wall time of the run.

Memory per triangle: with ``--memory`` each code is built in a fresh subprocess on the
largest mesh and stepped a few times; reported are the bytes of the numpy arrays the
solver object holds (unsgran: Simulation + Mesh; ANUGA: Domain, its quantities and
mesh) and the growth of the resident set, per triangle, with the bytes of each array;
and the growth once glibc's ``malloc_trim`` has handed back the freed temporaries the
allocator keeps (the same trim is done before the first sample).

    pip install -e '.[bench]'                      # ANUGA, in a separate venv
    python benchmarks/vs_anuga.py                  # 50k and 200k, 1 and 2 threads
    python benchmarks/vs_anuga.py --sizes 50000 --threads 1 --repeats 3 --json out.json
"""

from __future__ import annotations

import argparse
import ctypes
import gc
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numba
import numpy as np

# The sibling script (benchmarks/ is the script's folder, first on sys.path): its cached
# gmsh rectangle (the same .msh cache) and the comma-separated integer option type.
from throughput import cached_rectangle, int_list

from unsgran import exact
from unsgran import layout as L
from unsgran.mesh import RawMesh, build_mesh, ordering
from unsgran.physics.model import Model, SavageHutter
from unsgran.solver import Numerics, Simulation

H_LEFT = 1.0  # reservoir depth [m]
X_DAM = 0.75  # dam position [m]: the rarefaction reaches x = 0 after 0.24 s, the front x = 1 after 0.04 s
G = 9.8  # ANUGA's g (anuga.config.g); unsgran is given the same
CONFIGS = {
    # name -> (code, setting)
    "unsgran-o1": ("unsgran", 1),
    "anuga-DE0-beta0": ("anuga", "beta0"),
    "unsgran-o2": ("unsgran", 2),
    "anuga-DE0": ("anuga", "DE0"),
    "anuga-DE1": ("anuga", "DE1"),
}
PAIRS = (
    ("order 1", "unsgran-o1", "anuga-DE0-beta0"),
    ("order 2", "unsgran-o2", "anuga-DE0"),
    ("order 2 RK2", "unsgran-o2", "anuga-DE1"),
)
TARGETS = {"order 1": 4.0, "order 2": 1.5}  # issue 23: unsgran / ANUGA throughput, same mesh and threads


# -- the shared mesh ------------------------------------------------------------------------


def shared_mesh(n_target: int, cache: Path, renumber: str) -> RawMesh:
    """The unit-square gmsh mesh of about n_target triangles, counter-clockwise, optionally
    renumbered along a Hilbert curve: the one mesh both codes get."""
    raw = cached_rectangle(n_target, 0.0, cache)
    nodes = np.ascontiguousarray(np.asarray(raw.nodes, float))
    tri = np.ascontiguousarray(np.asarray(raw.triangles, np.int64))
    a, b, c = nodes[tri[:, 0], :2], nodes[tri[:, 1], :2], nodes[tri[:, 2], :2]
    cross = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
    if (cross < 0).any():  # ANUGA wants counter-clockwise triangles; unsgran takes either
        tri = np.where((cross < 0)[:, None], tri[:, ::-1], tri)
    if renumber == "hilbert":
        return ordering.hilbert_renumbered(raw, nodes, tri)
    import dataclasses

    return dataclasses.replace(raw, nodes=nodes, triangles=np.ascontiguousarray(tri))


def initial_depth(x: np.ndarray) -> np.ndarray:
    return np.where(x < X_DAM, H_LEFT, 0.0)


def ritter_l1(x: np.ndarray, area: np.ndarray, h: np.ndarray, t: float) -> float:
    """Relative L1 error of h against Ritter at the centroids x, area weighted."""
    h_exact, _ = exact.ritter(x, t, H_LEFT, X_DAM, g=G)
    return float(np.sum(np.abs(h - h_exact) * area) / np.sum(h_exact * area))


# -- the two codes -----------------------------------------------------------------------------


class UnsgranCase:
    """unsgran on the shared mesh (built once); each run starts from the dam at rest."""

    def __init__(self, raw: RawMesh, order: int):
        self.mesh = build_mesh(raw)
        model = Model(SavageHutter(phi_bed_deg=0.0, phi_int_deg=0.0, earth_pressure="hydrostatic"), gravity=G)
        self.sim = Simulation(self.mesh, model, Numerics(order=order), boundaries={})
        self.x = self.mesh.cell_centroid[:, 0]
        self.area = self.mesh.cell_area
        self.n = self.mesh.n_cell

    def run(self, t_end: float, threads: int) -> tuple[int, float, np.ndarray]:
        numba.set_num_threads(threads)
        sim = self.sim
        sim.set_state(initial_depth(self.x))
        sim.time, sim.steps = 0.0, 0
        t0 = time.perf_counter()
        while sim.time < t_end:
            sim.step(t_end - sim.time)
            if t_end - sim.time <= 1e-12 * max(1.0, t_end):
                sim.time = t_end
        wall = time.perf_counter() - t0
        return sim.steps, wall, sim.q[:, L.H].copy()

    def arrays(self) -> dict[str, np.ndarray]:
        """The numpy arrays the solver holds: the Simulation's and the Mesh's (with its topology)."""
        return {f"sim.{k}": v for k, v in self.sim.arrays().items()} | named_arrays(self.mesh, "mesh")


def buffer_breakdown(arrays: dict[str, np.ndarray]) -> dict[str, int]:
    """Bytes of each distinct buffer behind ``arrays`` (name -> array), largest first; a view
    counts once, under the first name that reaches its base."""
    roots: dict[int, tuple[str, np.ndarray]] = {}
    for name, a in arrays.items():
        while isinstance(a.base, np.ndarray):
            a = a.base
        roots.setdefault(id(a), (name, a))
    sizes = {name: a.nbytes for name, a in roots.values()}
    return dict(sorted(sizes.items(), key=lambda kv: -kv[1]))


def named_arrays(obj, prefix: str, depth: int = 2) -> dict[str, np.ndarray]:
    """The numpy arrays in ``obj.__dict__`` (and, to ``depth`` levels, in its attributes'),
    by dotted name."""
    out = {}
    for k, v in getattr(obj, "__dict__", {}).items():
        if isinstance(v, np.ndarray):
            out[f"{prefix}.{k}"] = v
        elif depth > 0 and hasattr(v, "__dict__") and not isinstance(v, type):
            out |= named_arrays(v, f"{prefix}.{k}", depth - 1)
    return out


class AnugaCase:
    """ANUGA on the shared mesh; the domain is built afresh (untimed) for every run."""

    def __init__(self, raw: RawMesh, setting: str):
        import anuga  # the optional bench extra

        self.anuga = anuga
        self.points = np.ascontiguousarray(np.asarray(raw.nodes, float)[:, :2])
        self.triangles = np.ascontiguousarray(np.asarray(raw.triangles, np.int64))
        self.setting = setting
        self.n = len(self.triangles)
        d = self.domain()
        self.x = d.centroid_coordinates[:, 0].copy()
        self.area = d.areas.copy()

    def domain(self):
        anuga = self.anuga
        d = anuga.Domain(self.points, self.triangles)  # boundary edges tagged "exterior"
        d.set_flow_algorithm("DE1" if self.setting == "DE1" else "DE0")
        if self.setting == "beta0":
            d.set_betas(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        d.set_store(False)
        d.set_quantity("elevation", 0.0)
        d.set_quantity("friction", 0.0)
        d.set_quantity("stage", initial_depth(d.centroid_coordinates[:, 0]), location="centroids")
        d.set_quantity("xmomentum", 0.0)
        d.set_quantity("ymomentum", 0.0)
        d.set_boundary({"exterior": anuga.Reflective_boundary(d)})
        return d

    def run(self, t_end: float, threads: int) -> tuple[int, float, np.ndarray]:
        self.anuga.set_omp_num_threads(threads, verbose=False)
        d = self.domain()
        t0 = time.perf_counter()
        for _ in d.evolve(yieldstep=t_end, finaltime=t_end):
            pass
        wall = time.perf_counter() - t0
        h = d.quantities["stage"].centroid_values - d.quantities["elevation"].centroid_values
        return d.number_of_steps, wall, h.copy()


def make_case(name: str, raw: RawMesh):
    code, setting = CONFIGS[name]
    return UnsgranCase(raw, setting) if code == "unsgran" else AnugaCase(raw, setting)


# -- load --------------------------------------------------------------------------------------


def _cpu_sample() -> tuple[float, float] | None:
    try:
        with open("/proc/stat") as fh:
            v = [int(t) for t in fh.readline().split()[1:9]]
    except (OSError, ValueError):
        return None
    own = os.times()
    return (v[0] + v[1] + v[2] + v[5] + v[6]) / os.sysconf("SC_CLK_TCK"), own.user + own.system


def others_during(t0: float, s0, s1) -> float | None:
    """CPUs' worth of time other processes used since (t0, s0)."""
    wall = time.perf_counter() - t0
    if s0 is None or s1 is None or wall <= 0:
        return None
    return max(0.0, (s1[0] - s0[0]) - (s1[1] - s0[1])) / wall


# -- measurements ------------------------------------------------------------------------------


@dataclass
class Throughput:
    config: str
    threads: int
    n_cell: int
    renumber: str
    t_end: float
    steps: int
    median: float  # triangle-updates / s
    min: float
    max: float
    median_wall_s: float
    others: float | None  # CPUs' worth of other processes' time during the runs (mean)
    rates: list[float] = field(default_factory=list)
    walls: list[float] = field(default_factory=list)


def throughput(
    sizes, threads, configs, repeats, t_end, cache, renumber, log=print
) -> tuple[list[Throughput], list[dict]]:
    results, ratios = [], []
    for n_target in sizes:
        raw = shared_mesh(n_target, cache, renumber)
        cases = {name: make_case(name, raw) for name in configs}
        for case in cases.values():  # compile / warm up, untimed
            case.run(min(t_end, 1e-3), 1)
        runs: dict[tuple[str, int], list[tuple[int, float, float | None]]] = {}
        for rep in range(repeats):
            for t in threads:
                for name, case in cases.items():
                    gc.collect()
                    s0, t0 = _cpu_sample(), time.perf_counter()
                    steps, wall, _ = case.run(t_end, t)
                    other = others_during(t0, s0, _cpu_sample())
                    runs.setdefault((name, t), []).append((steps, wall, other))
                    log(
                        f"  round {rep + 1}/{repeats} {len(raw.triangles)} tri {t} thr {name:16}"
                        f" {steps:4d} steps {wall:7.2f} s  {case.n * steps / wall / 1e6:6.2f} M/s"
                        f"  others {other if other is None else round(other, 2)}"
                    )
        n = len(raw.triangles)
        by = {}
        for (name, t), rs in runs.items():
            rates = [n * s / w for s, w, _ in rs]
            others = [o for _, _, o in rs if o is not None]
            by[(name, t)] = r = Throughput(
                config=name,
                threads=t,
                n_cell=n,
                renumber=renumber,
                t_end=t_end,
                steps=rs[0][0],
                median=statistics.median(rates),
                min=min(rates),
                max=max(rates),
                median_wall_s=statistics.median(w for _, w, _ in rs),
                others=statistics.fmean(others) if others else None,
                rates=rates,
                walls=[w for _, w, _ in rs],
            )
            results.append(r)
        for label, ours, theirs in PAIRS:
            for t in threads:
                if (ours, t) in by and (theirs, t) in by:
                    # ratio per round (same load), then the median of those, and of medians
                    per_round = [
                        a / b for a, b in zip(by[(ours, t)].rates, by[(theirs, t)].rates, strict=True)
                    ]
                    ratios.append(
                        {
                            "pair": label,
                            "unsgran": ours,
                            "anuga": theirs,
                            "threads": t,
                            "n_cell": n,
                            "ratio_of_medians": by[(ours, t)].median / by[(theirs, t)].median,
                            "median_of_round_ratios": statistics.median(per_round),
                            "target": TARGETS.get(label),
                        }
                    )
        del cases
        gc.collect()
    return results, ratios


@dataclass
class ErrorPoint:
    config: str
    n_cell: int
    steps: int
    wall_s: float  # median over the repeats
    l1: float


def error_at_cost(sizes, configs, repeats, t_end, cache, renumber, log=print) -> list[ErrorPoint]:
    points = []
    for n_target in sizes:
        raw = shared_mesh(n_target, cache, renumber)
        cases = {name: make_case(name, raw) for name in configs}
        for case in cases.values():
            case.run(min(t_end, 1e-3), 1)
        walls: dict[str, list[float]] = {name: [] for name in cases}
        last = {}
        for _ in range(repeats):
            for name, case in cases.items():
                steps, wall, h = case.run(t_end, 1)
                walls[name].append(wall)
                last[name] = (steps, h)
        for name, case in cases.items():
            steps, h = last[name]
            p = ErrorPoint(
                name, case.n, steps, statistics.median(walls[name]), ritter_l1(case.x, case.area, h, t_end)
            )
            log(f"  error {p.n_cell:7d} tri {name:16} {p.steps:5d} steps {p.wall_s:7.2f} s  L1 {p.l1:.4f}")
            points.append(p)
    return points


def error_ratio_at_equal_cost(points: list[ErrorPoint], ours: str, theirs: str) -> list[dict]:
    """For each of ANUGA's points, unsgran's error at the same wall time (log-log
    interpolation between unsgran's points; only inside their range) over ANUGA's."""
    a = sorted((p.wall_s, p.l1) for p in points if p.config == ours)
    out = []
    if len(a) < 2:
        return out
    lw = np.log([w for w, _ in a])
    le = np.log([e for _, e in a])
    for p in sorted((p for p in points if p.config == theirs), key=lambda p: p.wall_s):
        x = math.log(p.wall_s)
        if lw[0] <= x <= lw[-1]:
            e = float(np.exp(np.interp(x, lw, le)))
            out.append(
                {
                    "unsgran": ours,
                    "anuga": theirs,
                    "wall_s": p.wall_s,
                    "anuga_l1": p.l1,
                    "unsgran_l1": e,
                    "error_ratio": e / p.l1,
                }
            )
    return out


# -- memory (each in a fresh process) -----------------------------------------------------------


def _rss() -> int:
    with open("/proc/self/statm") as fh:
        return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def _trimmed_rss() -> int:
    """Resident set after glibc's malloc_trim has returned the free heap to the system
    (freed temporaries the allocator keeps); the plain RSS where that is not available."""
    try:
        ctypes.CDLL("libc.so.6").malloc_trim(0)
    except OSError:
        pass
    return _rss()


def memory_child(name: str, n_target: int, cache: Path, renumber: str) -> dict:
    raw = shared_mesh(n_target, cache, renumber)
    code, setting = CONFIGS[name]
    small = make_case(name, shared_mesh(1000, cache, renumber))  # imports, kernels: before the sample
    small.run(2e-4, 1)
    del small
    gc.collect()
    before = _trimmed_rss()
    if code == "unsgran":
        case = UnsgranCase(raw, setting)
        case.run(2e-4, 1)
        breakdown = buffer_breakdown(case.arrays())
    else:
        case = AnugaCase(raw, setting)
        d = case.domain()
        for _ in d.evolve(yieldstep=2e-4, finaltime=2e-4):
            pass
        arrays = named_arrays(d, "domain", depth=1)
        for quantity, q in d.quantities.items():
            arrays |= named_arrays(q, f"quantity.{quantity}", depth=0)
        arrays |= named_arrays(d.mesh, "mesh", depth=0) if hasattr(d, "mesh") else {}
        breakdown = buffer_breakdown(arrays)
    gc.collect()
    after = _rss()
    after_trim = _trimmed_rss()
    n = len(raw.triangles)
    return {
        "config": name,
        "n_cell": n,
        "array_bytes_per_triangle": sum(breakdown.values()) / n,
        "rss_bytes_per_triangle": (after - before) / n,
        "trimmed_rss_bytes_per_triangle": (after_trim - before) / n,
        "array_bytes_per_triangle_by_array": {k: b / n for k, b in breakdown.items()},
    }


SHOWN = 24  # largest arrays printed per configuration (the JSON has them all)


def memory(n_target: int, configs, cache: Path, renumber: str) -> list[dict]:
    out = []
    for name in configs:
        cmd = [sys.executable, __file__, "--_memory-child", name]
        cmd += ["--sizes", str(n_target), "--mesh-cache", str(cache), "--renumber", renumber]
        res = subprocess.run(cmd, capture_output=True, text=True, check=False)
        line = [ln for ln in res.stdout.splitlines() if ln.startswith("{")]
        if res.returncode != 0 or not line:
            print(f"  memory {name}: failed\n{res.stderr[-2000:]}")
            continue
        out.append(json.loads(line[-1]))
        m = out[-1]
        print(
            f"  memory {name:16} {m['n_cell']} tri: arrays {m['array_bytes_per_triangle']:.0f} B/tri,"
            f" RSS growth {m['rss_bytes_per_triangle']:.0f} B/tri"
            f" ({m['trimmed_rss_bytes_per_triangle']:.0f} after malloc_trim)"
        )
        parts = [f"{k} {b:.0f}" for k, b in m["array_bytes_per_triangle_by_array"].items()]
        rest = sum(list(m["array_bytes_per_triangle_by_array"].values())[SHOWN:])
        parts = parts[:SHOWN] + ([f"{len(parts) - SHOWN} more {rest:.0f}"] if len(parts) > SHOWN else [])
        for row in range(0, len(parts), 4):
            print("    " + ", ".join(parts[row : row + 4]))
    return out


# -- main ---------------------------------------------------------------------------------------


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0], formatter_class=argparse.ArgumentDefaultsHelpFormatter
    )
    ap.add_argument("--sizes", type=int_list, default=[50_000, 200_000], help="target triangle counts")
    ap.add_argument("--threads", type=int_list, default=[1, 2], help="thread counts (both codes)")
    ap.add_argument("--configs", default=",".join(CONFIGS), help=f"comma-separated, from {list(CONFIGS)}")
    ap.add_argument("--repeats", type=int, default=5, help="rounds of alternating runs")
    ap.add_argument("--t-throughput", type=float, default=0.02, help="simulated time of a throughput run [s]")
    ap.add_argument(
        "--renumber", choices=["none", "hilbert"], default="none", help="numbering of the shared mesh"
    )
    ap.add_argument(
        "--error-sizes", type=int_list, default=[5_000, 20_000, 50_000], help="meshes for L1 vs cost"
    )
    ap.add_argument("--t-error", type=float, default=0.035, help="simulated time of an error run [s]")
    ap.add_argument("--error-repeats", type=int, default=3)
    ap.add_argument("--no-throughput", action="store_true")
    ap.add_argument("--no-error", action="store_true")
    ap.add_argument("--memory", action="store_true", help="memory per triangle on the largest mesh")
    ap.add_argument("--mesh-cache", type=Path, default=Path(tempfile.gettempdir()) / "unsgran-bench-meshes")
    ap.add_argument("--json", type=Path, default=None, help="write all results here")
    ap.add_argument("--_memory-child", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    configs = [c.strip() for c in args.configs.split(",") if c.strip()]
    if bad := [c for c in configs if c not in CONFIGS]:
        ap.error(f"unknown configs {bad}; choose from {list(CONFIGS)}")
    if args._memory_child:
        print(json.dumps(memory_child(args._memory_child, args.sizes[-1], args.mesh_cache, args.renumber)))
        return 0
    try:
        import anuga
    except ImportError:
        ap.error("ANUGA is not installed: pip install -e '.[bench]' (see benchmarks/README.md)")

    load0 = os.getloadavg()
    print(
        f"{os.cpu_count()} CPUs; numpy {np.__version__}, numba {numba.__version__},"
        f" anuga {anuga.__version__}; load average {' '.join(f'{x:.2f}' for x in load0)}",
        flush=True,
    )
    payload: dict = {"args": {k: str(v) for k, v in vars(args).items()}, "load_average_start": load0}
    if not args.no_throughput:
        res, ratios = throughput(
            args.sizes,
            args.threads,
            configs,
            args.repeats,
            args.t_throughput,
            args.mesh_cache,
            args.renumber,
            log=lambda s: print(s, flush=True),
        )
        payload["throughput"] = [asdict(r) for r in res]
        payload["ratios"] = ratios
        print(
            f"\nthroughput (median of {args.repeats} alternating runs to t = {args.t_throughput} s;"
            " M triangle-updates/s)"
        )
        print(
            f"{'config':18} {'thr':>3} {'cells':>7} {'steps':>5} {'median':>7} {'min':>7} {'max':>7}"
            f" {'wall s':>7} {'others':>6}"
        )
        for r in res:
            o = "?" if r.others is None else f"{r.others:.2f}"
            print(
                f"{r.config:18} {r.threads:3d} {r.n_cell:7d} {r.steps:5d} {r.median / 1e6:7.2f}"
                f" {r.min / 1e6:7.2f} {r.max / 1e6:7.2f} {r.median_wall_s:7.2f} {o:>6}"
            )
        print("\nunsgran / ANUGA throughput")
        for q in ratios:
            if q["target"] is None:
                verdict = "no target"
            else:
                ok = "meets" if q["ratio_of_medians"] >= q["target"] else "below"
                verdict = f"{ok} target >= {q['target']}"
            print(
                f"  {q['pair']:11} {q['unsgran']} / {q['anuga']:16} {q['threads']} thr"
                f" {q['n_cell']:7d} cells:"
                f" {q['ratio_of_medians']:.2f}"
                f" (median of per-round ratios {q['median_of_round_ratios']:.2f}); {verdict}"
            )
    if not args.no_error:
        pts = error_at_cost(
            args.error_sizes,
            configs,
            args.error_repeats,
            args.t_error,
            args.mesh_cache,
            args.renumber,
            log=lambda s: print(s, flush=True),
        )
        payload["error"] = [asdict(p) for p in pts]
        eq = []
        for _, ours, theirs in PAIRS:
            eq += error_ratio_at_equal_cost(pts, ours, theirs)
        payload["error_at_equal_cost"] = eq
        print(f"\nRitter relative L1 at t = {args.t_error} s vs wall time (1 thread)")
        for p in pts:
            print(f"  {p.config:18} {p.n_cell:7d} tri {p.steps:5d} steps {p.wall_s:8.3f} s  L1 {p.l1:.4f}")
        for q in eq:
            print(
                f"  at {q['wall_s']:.3f} s: {q['anuga']} L1 {q['anuga_l1']:.4f},"
                f" {q['unsgran']} (interpolated) {q['unsgran_l1']:.4f}: ratio {q['error_ratio']:.2f}"
            )
    if args.memory:
        payload["memory"] = memory(max(args.sizes), configs, args.mesh_cache, args.renumber)
    payload["load_average_end"] = os.getloadavg()
    print(f"\nload average at the end {' '.join(f'{x:.2f}' for x in payload['load_average_end'])}")
    if args.json:
        args.json.write_text(json.dumps(payload, indent=2) + "\n")
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
