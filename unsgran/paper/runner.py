"""Run the paper's problems with both schemes (plus the grid and orientation studies).

Every run writes ``OUT/<group path>/result.nc`` and ``metrics.json`` next to it;
``OUT/runs.json`` lists every run with its status: ``ok``, ``reused`` (``--reuse`` and
an identical case already ran), ``skipped`` (the case cannot be built, e.g. a material
model that does not exist yet) or ``failed`` (the run raised). Nothing is dropped
silently: skipped and failed runs are printed and appear in the report.

Runs are independent, so they go to ``jobs`` worker processes, each with ``threads``
Numba threads: on a small machine one thread per run and one run per core is faster
than Numba's threads inside one run (no barrier per kernel, nothing to oversubscribe).
The workers take the runs longest first (:func:`estimated_cost`), so that no long run is
left to finish alone at the end; progress lines come in the order the runs finish,
runs.json and the report keep the order of :func:`plan`.
"""

from __future__ import annotations

import json
import math
import os
import time
import traceback
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass, field
from multiprocessing import get_context
from pathlib import Path
from typing import Any

import xarray as xr

from unsgran.case import Case
from unsgran.errors import CaseError, UnsgranError
from unsgran.geometry.limits import CHUTE_AREAS, TRIANGLES_PER_SIZE2, estimate_cells
from unsgran.io.atomic import write_text_atomic
from unsgran.paper import cases
from unsgran.paper.metrics import compute_metrics


@dataclass
class RunSpec:
    """One run to do.

    group : "main", "order2" (second order), "grid" or "orientation".
    problem : problem key ("I", ..., "IV-bump", "V").
    scheme : numerical scheme.
    folder : output folder, relative to OUT.
    case : the case dictionary.
    label : short name for progress lines and tables.
    structured : (nx, ny) when the mesh is the structured flume the runner builds.
    """

    group: str
    problem: str
    scheme: str
    folder: str
    case: dict[str, Any]
    label: str
    structured: tuple[int, int] | None = None


@dataclass
class RunOutcome:
    """What happened to a run; ``metrics`` is the metrics.json path relative to OUT."""

    group: str
    problem: str
    scheme: str
    folder: str
    label: str
    status: str
    message: str = ""
    wall_time_s: float = 0.0
    cpu_time_s: float = 0.0
    metrics: str | None = None
    extra: dict[str, Any] = field(default_factory=dict)

    @classmethod
    def of(cls, spec: RunSpec, status: str, message: str = "") -> RunOutcome:
        """The outcome of ``spec`` with ``status`` and ``message`` (no times, no metrics)."""
        return cls(spec.group, spec.problem, spec.scheme, spec.folder, spec.label, status, message)


def plan(
    out: Path,
    problems: Sequence[str],
    schemes: Sequence[str],
    quick: bool,
    studies: bool = True,
) -> list[RunSpec]:
    """The runs of ``unsgran paper``: every problem × scheme, then (if ``studies``)
    problems I and II at second order, and for problem I the grid study and the
    mesh-orientation check."""
    mesh_dir = out / "meshes"
    specs = []
    for key in problems:
        for scheme in schemes:
            case = cases.case_dict(key, scheme, mesh_dir, quick)
            specs.append(RunSpec("main", key, scheme, f"{key}/{scheme}", case, f"{key} {scheme}"))
    for key in (k for k in cases.ORDER_PROBLEMS if studies and k in problems):
        for scheme in schemes:
            case = cases.case_dict(key, scheme, mesh_dir, quick, order=2)
            label = f"{key} {scheme} order 2"
            specs.append(RunSpec("order2", key, scheme, f"order2/{key}/{scheme}", case, label))
    if studies and "I" in problems:
        base = cases.mesh_size(cases.PROBLEMS["I"], quick)
        for factor in cases.GRID_FACTORS[:-1]:  # factor 1 is the main run
            size = round(base * factor, 5)
            for scheme in schemes:
                case = cases.case_dict("I", scheme, mesh_dir, size=size)
                label = f"I {scheme} dx={1e3 * size:.3g} mm"
                specs.append(RunSpec("grid", "I", scheme, f"grid/I-{size:g}/{scheme}", case, label))
        nx, ny = cases.STRUCTURED_QUADS[quick]
        mesh_file = mesh_dir / f"flume_I_structured_{nx}x{ny}.msh"
        scheme = schemes[0]
        case = cases.structured_flume_case(scheme, mesh_file)
        label = f"I {scheme} structured {nx}x{ny}"
        specs.append(
            RunSpec("orientation", "I", scheme, f"orientation/{scheme}", case, label, structured=(nx, ny))
        )
    return specs


#: Cost of a time step at each order relative to first order: a second-order step is two
#: Heun stages, each with a gradient pass, 4-6 times a first-order step
#: (docs/performance.md, "Where the time goes").
STEP_COST = {1: 1.0, 2: 5.0}


def estimated_cost(spec: RunSpec) -> float:
    """A run's estimated cost in first-order triangle-updates, to order the runs only.

    Triangles × time steps to the end time × :data:`STEP_COST` of its order. The
    triangles are estimated from the mesh build (area / edge length², as
    :func:`unsgran.geometry.limits.estimate_cells`) or counted on the structured flume
    (2 nx ny); the time steps are the end time [s] over the equivalent edge length
    sqrt(area / triangles · 4/√3) [m], since the CFL time step is proportional to the
    edge length at comparable wave speeds. Runs that come to rest before their end time
    cost less. A run whose mesh cannot be estimated costs ``inf`` (it goes first).
    """
    mesh = spec.case["mesh"]
    build = mesh.get("build") or {}
    kind = build.get("kind")
    if spec.structured is not None:
        nx, ny = spec.structured
        kind, cells = "flume", 2.0 * nx * ny
    else:
        cells = estimate_cells(kind, build) if kind in CHUTE_AREAS else None
    if not cells:
        return math.inf
    edge = math.sqrt(TRIANGLES_PER_SIZE2 * CHUTE_AREAS[kind] / cells)
    order = spec.case["numerics"].get("order", 1)
    return cells * spec.case["time"]["end"] / edge * STEP_COST[order]


def longest_first(specs: Sequence[RunSpec]) -> list[RunSpec]:
    """``specs`` by decreasing :func:`estimated_cost`; equal costs keep their order."""
    return sorted(specs, key=estimated_cost, reverse=True)


def prepare_mesh(spec: RunSpec) -> None:
    """Build the run's mesh file if it is missing (raises CaseError for a bad case)."""
    from unsgran.geometry import map_to_chute, profile_for, structured_rectangle
    from unsgran.io.meshfile import write_mesh
    from unsgran.runner import load_raw_mesh

    case = Case.from_dict(spec.case, source=spec.label)
    path = case.path(case["mesh"]["file"])
    path.parent.mkdir(parents=True, exist_ok=True)
    if spec.structured is not None:
        if not path.exists():
            nx, ny = spec.structured
            flat = structured_rectangle(nx, ny, 2.2, 0.2, 0.0, -0.1, pattern="diagonal")
            write_mesh(map_to_chute(flat, profile_for("I")), path)
        return
    load_raw_mesh(case)


def execute(spec: RunSpec, out: Path, progress: bool | None, reuse: bool, threads: int | None) -> RunOutcome:
    """Do one run (in this process): case, mesh, solver, result.nc, metrics.json."""
    from unsgran.runner import run

    if threads:
        import numba

        numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
    folder = out / spec.folder
    outcome = RunOutcome.of(spec, "ok")
    start, cpu_start = time.perf_counter(), time.process_time()
    try:
        case = Case.from_dict(spec.case, source=f"paper {spec.label}")
    except CaseError as err:
        outcome.status, outcome.message = "skipped", f"case not available: {err}"
        return outcome
    metrics_path = folder / "metrics.json"
    toml = case.to_toml()
    if reuse and metrics_path.exists() and (folder / "result.nc").exists():
        stored = json.loads(metrics_path.read_text())
        if stored.get("case_toml") == toml:
            outcome.status, outcome.metrics = "reused", str(metrics_path.relative_to(out))
            outcome.wall_time_s = stored.get("run_wall_time_s", 0.0)
            outcome.cpu_time_s = stored.get("run_cpu_time_s", 0.0)
            return outcome
    try:
        prepare_mesh(spec)
        ds = run(case, out_dir=folder, progress=progress)
        metrics = compute_metrics(ds, spec.problem, spec.scheme, shock=spec.problem == "II")
    except (CaseError, NotImplementedError) as err:
        outcome.status, outcome.message = "skipped", f"case not available: {err}"
        return outcome
    except Exception as err:  # report any failure of one run, carry on with the others
        outcome.status = "failed"
        outcome.message = f"{type(err).__name__}: {err}"
        outcome.extra["traceback"] = traceback.format_exc(limit=6)
        return outcome
    outcome.wall_time_s = time.perf_counter() - start
    outcome.cpu_time_s = time.process_time() - cpu_start
    data = metrics.to_dict() | {
        "case_toml": toml,
        "run_wall_time_s": outcome.wall_time_s,
        "run_cpu_time_s": outcome.cpu_time_s,
    }
    metrics_path.write_text(json.dumps(data, indent=1))
    outcome.metrics = str(metrics_path.relative_to(out))
    return outcome


def remeasure(outcome: RunOutcome, out: Path) -> None:
    """Recompute an earlier run's metrics.json from its result.nc (after a metrics change)."""
    if outcome.status not in ("ok", "reused") or not outcome.metrics:
        return
    path = out / outcome.metrics
    stored = json.loads(path.read_text())
    with xr.open_dataset(
        out / outcome.folder / "result.nc", engine="netcdf4", decode_times=False, decode_timedelta=False
    ) as ds:
        metrics = compute_metrics(ds, outcome.problem, outcome.scheme, shock=outcome.problem == "II")
    keep = {k: stored[k] for k in ("case_toml", "run_wall_time_s", "run_cpu_time_s") if k in stored}
    path.write_text(json.dumps(metrics.to_dict() | keep, indent=1))


def _init_worker(threads: int) -> None:
    import numba

    numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))


def _execute_in_worker(spec: RunSpec, out: str, reuse: bool) -> RunOutcome:
    return execute(spec, Path(out), progress=False, reuse=reuse, threads=None)


def describe(outcome: RunOutcome, out: Path) -> str:
    """One line about a finished run."""
    if outcome.status in ("skipped", "failed"):
        return f"{outcome.status.upper()}: {outcome.message}"
    m = json.loads((out / outcome.metrics).read_text()) if outcome.metrics else {}
    state = (
        f"at rest at {m['end_time_s']:.2f} s"
        if m.get("at_rest")
        else f"still moving at {m['end_time_s']:.2f} s"
    )
    what = (
        "reused"
        if outcome.status == "reused"
        else (f"done in {outcome.wall_time_s:.1f} s ({outcome.cpu_time_s:.0f} s CPU)")
    )
    return (
        f"{what}: {m['n_faces']:,} faces, {m['steps']:,} steps, {state}, runout s = {m['runout_m']:.3f} m, "
        f"volume error {m['relative_volume_error']:.1e}"
    )


def run_all(
    specs: Sequence[RunSpec],
    out: Path,
    jobs: int = 1,
    threads: int | None = None,
    reuse: bool = False,
    progress: bool | None = None,
    echo: Callable[[str], None] = print,
) -> list[RunOutcome]:
    """Do every run, ``jobs`` at a time (the pool takes them longest first:
    :func:`longest_first`); print one line per run; write OUT/runs.json, in the order of
    ``specs``.

    runs.json is rewritten (atomically) after every finished run, so an interrupted
    ``unsgran paper`` leaves a list of what is done: ``--report-only`` reports it and
    ``--reuse`` continues with the rest.
    """
    order = {s.label: i for i, s in enumerate(specs)}

    def record(done: list[RunOutcome]) -> list[RunOutcome]:
        done = sorted(done, key=lambda o: order[o.label])
        write_text_atomic(out / "runs.json", json.dumps([asdict(o) for o in done], indent=1))
        return done

    out.mkdir(parents=True, exist_ok=True)
    jobs = max(1, min(jobs, len(specs)))
    threads = threads or max(1, (os.cpu_count() or 1) // jobs)
    ready, skipped = [], []
    for spec in specs:  # meshes first, one at a time (gmsh is not for concurrent use)
        try:
            prepare_mesh(spec)
            ready.append(spec)
        except (CaseError, UnsgranError) as err:
            status = "skipped" if isinstance(err, CaseError) else "failed"
            message = f"case not available: {err}" if status == "skipped" else f"mesh: {err}"
            echo(f"[paper] {spec.label}: {status.upper()}: {message}")
            skipped.append(RunOutcome.of(spec, status, message))
    echo(f"[paper] {len(ready)} runs in {out} ({jobs} at a time, {threads} Numba thread(s) each)")
    outcomes: list[RunOutcome] = []
    n = len(ready)
    if jobs == 1:
        for k, spec in enumerate(ready, 1):
            echo(f"[{k:2d}/{n}] {spec.label} ...")
            outcome = execute(spec, out, progress, reuse, threads)
            echo(f"[{k:2d}/{n}] {spec.label}: {describe(outcome, out)}")
            outcomes.append(outcome)
            record(outcomes + skipped)
    else:
        context = get_context("spawn")
        with ProcessPoolExecutor(
            jobs, mp_context=context, initializer=_init_worker, initargs=(threads,)
        ) as pool:
            futures = {
                pool.submit(_execute_in_worker, spec, str(out), reuse): spec for spec in longest_first(ready)
            }
            for k, future in enumerate(as_completed(futures), 1):
                spec = futures[future]
                try:
                    outcome = future.result()
                except Exception as err:  # a crashed worker: report, never drop
                    outcome = RunOutcome.of(spec, "failed", f"worker died: {type(err).__name__}: {err}")
                echo(f"[{k:2d}/{n}] {spec.label}: {describe(outcome, out)}")
                outcomes.append(outcome)
                record(outcomes + skipped)
    return record(outcomes + skipped)


def load_outcomes(out: Path) -> list[RunOutcome]:
    """The runs.json of an earlier ``unsgran paper`` into RunOutcome objects."""
    return [RunOutcome(**d) for d in json.loads((out / "runs.json").read_text())]
