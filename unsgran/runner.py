"""Run a case end to end: case -> mesh -> simulation -> result.nc (I/O lives here)."""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, fields
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from unsgran import geometry, loop, supervise
from unsgran.case import Case
from unsgran.errors import CaseError, CheckpointError, NumericalError, RunInterrupted
from unsgran.geometry.limits import check_build
from unsgran.hydrograph import read_hydrograph
from unsgran.initial import thickness_from_expression, to_bed_normal
from unsgran.io import checkpoint
from unsgran.io.checkpoint import CHECKPOINT_NAME
from unsgran.io.checkpoint_checks import check_against_run
from unsgran.io.lock import run_lock
from unsgran.io.meshfile import read_mesh, write_mesh
from unsgran.io.outdir import check_output_folder, remove_if_unused, written
from unsgran.layout import C_GN
from unsgran.mesh import Mesh, RawMesh, build_mesh
from unsgran.paths import check_mesh_target
from unsgran.physics.entrainment import law_from_keys
from unsgran.physics.model import IversonDenlinger, Model, SavageHutter, Switches
from unsgran.physics.rheology import rheology_from_keys
from unsgran.solver import Numerics, Record, Simulation
from unsgran.terrain import read_raster
from unsgran.terrain.dem import case_crs_wkt, case_dem, terrain_attrs
from unsgran.validate import check_boundaries, check_input_files, check_outputs, check_release

if TYPE_CHECKING:
    import xarray as xr

# xarray, gmsh, shapely and the exporters are imported where they are used, so that a run
# reaches its first time step without paying for them (benchmarks/startup.py).

MESH_BUILDERS = ("flume", "plane", "rectangle")  # gmsh builders of unsgran.geometry (imported on use)


@dataclass
class Prepared:
    """A case turned into a ready simulation with its initial state."""

    case: Case
    mesh: Mesh
    sim: Simulation
    output_times: np.ndarray
    initial_volume: float
    #: Wall time [s] of setting up the solver: Numba compilation of the kernels (or loading
    #: them from the cache) and one warm-up call of each (:class:`Simulation` does it).
    compile_time: float = 0.0


def load_raw_mesh(case: Case, allow_outside: bool = True, out_dir: str | Path | None = None) -> RawMesh:
    """Read ``[mesh] file``, building it first from ``[mesh] build`` if it is missing.

    The build parameters are checked (and the mesh's cost estimated) before gmsh sees
    them; without ``allow_outside`` the file may be written only inside the case's folder,
    ``out_dir`` or the current folder (:mod:`unsgran.paths`).
    """
    spec = case["mesh"]
    path = case.path(spec["file"])
    if not path.exists() and "build" in spec:
        build = dict(spec["build"])
        kind = build.pop("kind", None)
        where = f"{case.source}: [mesh] build"
        if kind not in (*MESH_BUILDERS, "dem"):
            raise CaseError(
                f"{case.source}: [mesh] build.kind = {kind!r}; choose from {sorted([*MESH_BUILDERS, 'dem'])}"
            )
        check_build(kind, build, where)
        check_mesh_target(case, out_dir, allow_outside)
        if kind == "dem":  # real terrain from [terrain] dem and polygons (also writes MESH.msh.prj)
            from unsgran.geometry.terrain import build_case_terrain_mesh

            build_case_terrain_mesh(case, build, path)
            return read_mesh(path)
        build.pop("max_elements", None)  # the limit, checked above: no argument of the builder
        try:
            raw = getattr(geometry, kind)(**build)
        except (TypeError, ValueError) as err:
            raise CaseError(f"{where}: {err}") from None
        path.parent.mkdir(parents=True, exist_ok=True)
        write_mesh(raw, path)
    return read_mesh(path)


def apply_dem(case: Case, raw: RawMesh) -> RawMesh:
    """Replace node z by the DEM sampled (bilinearly) at the nodes, if a DEM is given."""
    case_crs_wkt(case, raw.source)  # check the CRS options before anything runs
    raster = case_dem(case)  # in a projected CRS (reprojected on request)
    if raster is None:
        return raw
    z = raster.sample(raw.nodes[:, 0], raw.nodes[:, 1], "mesh node")
    nodes = np.column_stack([raw.nodes[:, 0], raw.nodes[:, 1], z])
    return RawMesh(
        nodes,
        raw.triangles,
        raw.boundary_edges,
        raw.boundary_tags,
        raw.boundary_names,
        raw.node_data,
        raw.source,
    )


def initial_thickness(case: Case, mesh: Mesh) -> np.ndarray:
    """Bed-normal initial thickness per cell [m] from ``[release]``."""
    rel = case["release"]
    if "expression" in rel:
        h = thickness_from_expression(mesh, rel["expression"], f"{case.source}: [release] expression")
    elif "polygon" in rel:
        from unsgran.terrain.release import case_polygon_release

        h = case_polygon_release(case, mesh)
    else:
        raster = read_raster(case.path(rel["raster"]))
        c = mesh.cell_centroid
        h = np.maximum(raster.sample(c[:, 0], c[:, 1], "cell centroid"), 0.0)
    return to_bed_normal(mesh, h, rel["thickness"])


def model_of(case: Case) -> Model:
    """The physics of a case: material (with its preset resolved), switches and gravity."""
    mat = case["material"]
    rheology = rheology_from_keys(mat.get("rheology", "coulomb"), mat, mat["phi_bed"])
    common = dict(
        phi_bed_deg=mat["phi_bed"], phi_int_deg=mat["phi_int"], earth_pressure=mat["earth_pressure"],
        density=mat["density"], earth_pressure_rate=mat["earth_pressure_rate"], rheology=rheology,
    )  # fmt: skip
    if mat["model"] == "iverson-denlinger":
        ratio = mat["pore_pressure_ratio"]
        material = IversonDenlinger(
            **common, fluid_fraction=mat["fluid_fraction"], fluid_viscosity=mat["fluid_viscosity"],
            solid_density=mat["solid_density"], fluid_density=mat["fluid_density"],
            diffusivity=mat["diffusivity"], pore_pressure_ratio=0.0 if isinstance(ratio, str) else ratio,
            pore_pressure_transport=mat["pore_pressure_transport"],
            max_pore_pressure_ratio=mat["max_pore_pressure_ratio"],
        )  # fmt: skip
    else:
        material = SavageHutter(**common)
    phys = case["physics"]
    switches = Switches(**{f.name: phys.get(f.name, f.default) for f in fields(Switches)})
    ent = case["entrainment"]
    law = law_from_keys(ent["law"], ent, str(case.source)) if "law" in ent else None
    return Model(material, gravity=phys["gravity"], switches=switches, entrainment=law)


def boundaries_of(case: Case) -> dict[str, object]:
    """``[boundaries]`` for the Simulation: kinds by group, each hydrograph read (its path
    relative to the case file's folder)."""
    out: dict[str, object] = {}
    for group, value in case["boundaries"].items():
        if isinstance(value, dict) and "hydrograph" in value:
            where = f"{case.source}: [boundaries] {group}"
            value = {**value, "hydrograph": read_hydrograph(case.path(value["hydrograph"]), where)}
        out[group] = value
    return out


def numerics_of(case: Case) -> Numerics:
    n = case["numerics"]
    return Numerics(
        scheme=n["scheme"], riemann=n["riemann"], order=n["order"], cfl=n["cfl"],
        h_dry=n["h_dry"], rest_speed=n["rest_speed"], rest_fraction=n["rest_fraction"],
        rest_thickness=n["rest_thickness"],
    )  # fmt: skip


def output_times(case: Case) -> np.ndarray:
    """Output times [s]: ``[time] output_times`` (with 0 and end), else every output_interval."""
    t = case["time"]
    if "output_times" in t:
        return np.unique(np.array([0.0, *t["output_times"], t["end"]], dtype=float))
    n = int(np.floor(t["end"] / t["output_interval"] + 1e-9))
    times = np.arange(n + 1) * t["output_interval"]
    if t["end"] - times[-1] > 1e-9 * t["end"]:
        times = np.append(times, t["end"])
    return times


def prepare(
    case: Case | str | Path,
    allow_outside: bool = True,
    out_dir: str | Path | None = None,
    build_missing: bool = True,
) -> Prepared:
    """Load everything a case names and set up its simulation (kernels compiled).

    Every input check (files, mesh, boundary groups, release, rasters) runs before the
    kernels are compiled, so that ``unsgran check`` reports a bad input at once.
    ``allow_outside`` (False from ``unsgran check``) lets a ``[mesh] build`` write outside
    the case's folder, ``out_dir`` and the current folder (see :mod:`unsgran.paths`);
    without ``build_missing`` (a resumed run, whose case comes from a checkpoint) a
    missing mesh file is an error, not built.
    """
    if not isinstance(case, Case):
        case = Case.load(case)
    check_input_files(case)
    if not build_missing and not case.path(case["mesh"]["file"]).is_file():
        raise CheckpointError(
            f"{case.source}: [mesh] file {case.path(case['mesh']['file'])} of the run to resume is gone; "
            "restore it (a resumed run builds no mesh), or start afresh without --resume"
        )
    raw = load_raw_mesh(case, allow_outside=allow_outside, out_dir=out_dir)
    # Renumbered for memory locality ([mesh] reorder): the solver works in that numbering,
    # every output converts back to the file's (result_dataset, io.checkpoint, diagnose).
    mesh = build_mesh(apply_dem(case, raw), reorder=case["mesh"]["reorder"])
    check_boundaries(case, mesh)
    check_outputs(case, mesh)
    h0 = initial_thickness(case, mesh)
    check_release(case, mesh, h0)
    ratio = case["material"].get("pore_pressure_ratio")
    if isinstance(ratio, str):  # a raster of the initial pore-pressure ratio
        c = mesh.cell_centroid
        ratio = np.clip(read_raster(case.path(ratio)).sample(c[:, 0], c[:, 1], "cell centroid"), 0.0, None)
    depth = erodible_depth(case, mesh) if "law" in case["entrainment"] else None
    boundaries = boundaries_of(case)
    started = time.perf_counter()  # every input is checked: now compile the kernels
    sim = Simulation(mesh, model_of(case), numerics_of(case), boundaries)
    compile_time = time.perf_counter() - started
    sim.set_state(h0, pore_pressure_ratio=ratio)
    if sim.entraining:
        sim.set_erodible(depth)
    return Prepared(case, mesh, sim, output_times(case), sim.volume(), compile_time)


def erodible_depth(case: Case, mesh: Mesh) -> np.ndarray | float:
    """``[entrainment] erodible_depth`` [m]: a number, or a raster sampled at cell centroids
    (negative or no-data values are not erodible)."""
    depth = case["entrainment"]["erodible_depth"]
    if not isinstance(depth, str):
        return depth
    c = mesh.cell_centroid
    values = read_raster(case.path(depth)).sample(c[:, 0], c[:, 1], "cell centroid")
    return np.clip(np.nan_to_num(values, nan=0.0), 0.0, None)


def result_dataset(p: Prepared, rec: Record) -> xr.Dataset:
    """The result file's dataset for a finished (or interrupted) run, in the mesh file's
    numbering of nodes and cells whatever the solver's (``rec`` is in the solver's)."""
    mesh, sim = p.mesh, p.sim
    volume = np.array(rec.volume)
    outflow = np.array(rec.outflow)
    entrained = np.array(rec.entrained) if sim.entraining else np.zeros_like(volume)
    fed = sim.stepper.inflow is not None
    inflow = np.array(rec.inflow) if fed else np.zeros_like(volume)
    budget = volume[-1] + outflow[-1] - p.initial_volume - entrained[-1] - inflow[-1]
    supplied = p.initial_volume + entrained[-1] + max(inflow[-1], 0.0)  # the volume that ever flowed
    attrs = {
        "case": p.case.to_toml(),
        "case_file": str(p.case.source),
        "mesh_file": mesh.source,
        "scheme": sim.numerics.scheme,
        "riemann_solver": sim.numerics.riemann,
        "steps": sim.steps,
        "solver_wall_time_s": sim.wall_time,
        "compile_wall_time_s": p.compile_time,
        "end_time_s": sim.time,
        "initial_volume_m3": p.initial_volume,
        "relative_volume_error": budget / supplied if supplied > 0 else 0.0,
        "drain_events": sim.drain_events,
        "at_rest": int(sim.at_rest()),
        "moving_volume_m3": sim.moving_volume(),
        "moving_speed_max_m_s": sim.moving_speed_max(),
        "rest_speed_m_s": sim.numerics.rest_speed,
        "rest_fraction": sim.numerics.rest_fraction,
        **terrain_attrs(p.case),
    }
    if sim.entraining:
        attrs["entrained_volume_m3"] = float(entrained[-1])
    if fed:
        attrs["inflow_volume_m3"] = float(inflow[-1])
    from unsgran.io.ugrid import build_dataset

    bed = mesh.nodes[:, 2] + mesh.node_bed_offset * _node_normal_z(mesh)
    cells, nodes = mesh.cells_in_file_order, mesh.nodes_in_file_order
    ds = build_dataset(
        nodes=nodes(mesh.nodes),
        triangles=mesh.file_triangles,
        face_centroids=cells(mesh.cell_centroid),
        bed_elevation=nodes(bed),
        times=np.array(rec.times),
        h=_per_output(mesh, rec.h),
        velocity=_per_output(mesh, rec.velocity),
        h_max=cells(sim.h_max),
        speed_max=cells(sim.speed_max),
        volume=volume,
        attrs=attrs,
        extra_time_vars={
            "outflow_volume": (outflow, "m3", "cumulative volume left through open boundaries"),
            **_entrainment_series(p, rec),
            **_inflow_series(p, rec),
        },
        extra_face_vars={**_pore_fields(p, rec), **_entrainment_fields(p, rec)},
        crs_wkt=case_crs_wkt(p.case, mesh.source),
        time_reference=p.case["time"]["reference"],
        precision=p.case["output"]["precision"],
    )
    return _chosen_variables(ds, p.case["output"].get("variables"))


def _per_output(mesh: Mesh, fields: list[np.ndarray]) -> np.ndarray:
    """(n_output, n_cell, ...) the recorded per-cell ``fields`` in the mesh file's cell order."""
    stacked = np.array(fields)
    return mesh.cells_in_file_order(stacked, axis=1) if stacked.size else stacked


def _chosen_variables(ds: xr.Dataset, chosen: list[str] | None) -> xr.Dataset:
    """``ds`` without the (time, face) fields that ``[output] variables`` leaves out."""
    if chosen is None:
        return ds
    from unsgran.case import OUTPUT_VARIABLES

    names = {"velocity": ["velocity_x", "velocity_y", "velocity_z"]}
    dropped = [v for name in OUTPUT_VARIABLES if name not in chosen for v in names.get(name, [name])]
    return ds.drop_vars(dropped, errors="ignore")


def _entrainment_series(p: Prepared, rec: Record) -> dict:
    """entrained_volume time series (runs with entrainment only)."""
    if not p.sim.entraining:
        return {}
    return {"entrained_volume": (np.array(rec.entrained), "m3", "cumulative volume entrained from the bed")}


def _inflow_series(p: Prepared, rec: Record) -> dict:
    """inflow_volume time series (runs with an inflow boundary only)."""
    if p.sim.stepper.inflow is None:
        return {}
    return {
        "inflow_volume": (np.array(rec.inflow), "m3", "cumulative volume entered through inflow boundaries")
    }


def _entrainment_fields(p: Prepared, rec: Record) -> dict:
    """erosion_depth face variable (runs with entrainment only)."""
    if not p.sim.entraining:
        return {}
    eroded = _per_output(p.mesh, rec.eroded)
    return {"erosion_depth": (eroded, "m", "depth of bed material entrained so far")}


def _pore_fields(p: Prepared, rec: Record) -> dict:
    """pore_pressure_ratio and pore_pressure face variables (saturated models only)."""
    model = p.sim.model
    if not isinstance(model.material, IversonDenlinger):
        return {}
    gn = p.sim.cgeo[:, C_GN]
    pairs = [model.pore_pressure(h, hp, gn) for h, hp in zip(rec.h, rec.hp, strict=True)]
    return {
        "pore_pressure_ratio": (
            _per_output(p.mesh, [a for a, _ in pairs]),
            "1",
            "basal pore pressure / basal normal stress",
        ),
        "pore_pressure": (_per_output(p.mesh, [b for _, b in pairs]), "Pa", "basal pore-fluid pressure p_b"),
    }


def _node_normal_z(mesh: Mesh) -> np.ndarray:
    from unsgran.mesh.geometry import node_normals

    return node_normals(mesh.n_node, mesh.triangles, mesh.cell_normal, mesh.cell_area)[:, 2]


log = logging.getLogger("unsgran")
#: Periodic checkpoints are at least this many times their own write time apart.
CHECKPOINT_SPACING = 9.0
#: ... and at least this fraction of the wall time the run has taken so far apart, so that
#: a run of any length writes a few dozen checkpoints and a crash loses at most a quarter.
CHECKPOINT_GROWTH = 0.25


def checkpoint_due(since_last: float, elapsed: float, interval: float, write_cost: float) -> bool:
    """Whether a periodic checkpoint is due: all times are wall-clock seconds.

    since_last : since the previous checkpoint (or the start); elapsed : since the start;
    interval : ``[output] checkpoint_interval``; write_cost : what the previous one took.
    Due when ``since_last >= max(interval, CHECKPOINT_GROWTH * elapsed,
    CHECKPOINT_SPACING * write_cost)``; ``interval = 0`` (a checkpoint at every output)
    drops the growth term and keeps only the write-cost bound.
    """
    growth = CHECKPOINT_GROWTH * elapsed if interval > 0 else 0.0
    return since_last >= max(interval, growth, CHECKPOINT_SPACING * write_cost)


def run(
    case: Case | str | Path | None,
    out_dir: str | Path | None = None,
    progress: bool | None = None,
    write: bool = True,
    resume: bool = False,
    allow_outside: bool = True,
) -> xr.Dataset:
    """Run a case and return its result dataset (the content of ``result.nc``).

    Parameters
    ----------
    case : a :class:`Case` or the path of a case TOML file. With ``resume`` it may be None
        (the checkpoint holds the case); if given, it must be the case the run started with.
    out_dir : folder for ``result.nc`` (created); default ``out/<case name>``.
    progress : show a progress bar (default: when stderr is a terminal).
    write : write ``result.nc`` (atomically: it appears complete or not at all) and, every
        ``[output] checkpoint_interval`` seconds, a partial ``result.nc`` plus ``checkpoint.npz``.
    resume : continue the unfinished run in ``out_dir`` from its ``checkpoint.npz``; the
        result is bit-identical to that of the run had it not been interrupted. The
        checkpoint is validated field by field first, and a resumed run builds no mesh.
    allow_outside : let ``[mesh] build`` write its file outside the case's folder,
        ``out_dir`` and the current folder (:mod:`unsgran.paths`); ``unsgran run`` passes
        False unless ``--allow-outside``.

    With ``write``, the run holds ``out_dir`` for its whole life (:mod:`unsgran.io.lock`):
    a second run into the same folder is refused with :class:`OutputError`.

    Raises
    ------
    RunInterrupted : SIGINT or SIGTERM stopped the run after a whole step; ``result.nc``
        (the outputs so far) and ``checkpoint.npz`` were written first.
    NumericalError : a fault that no smaller time step avoided, or a speed above the
        energy bound (:class:`unsgran.supervise.SpeedBound`); ``result.nc`` then holds the
        outputs up to the last good one.
    OutputError : the output folder is in use, unusable, or a write failed (full disk).
    """
    t0 = time.perf_counter()
    if resume and out_dir is None:
        raise CheckpointError("resume needs the output folder of the unfinished run (--resume DIR)")
    if not resume and not isinstance(case, Case):
        case = Case.load(case)  # its name is the default folder's
    folder = Path(out_dir) if out_dir is not None else Path("out") / case.name
    if not write:
        return _run(case, folder, progress, False, resume, allow_outside, t0)
    created = not folder.exists()
    check_output_folder(folder, case if isinstance(case, Case) else None, resume)
    try:
        with run_lock(folder):
            return _run(case, folder, progress, True, resume, allow_outside, t0)
    except BaseException:
        if created:  # a bad input leaves no folder behind
            remove_if_unused(folder)
        raise


def _run(case, folder: Path, progress, write: bool, resume: bool, allow_outside: bool, t0: float):
    """:func:`run` once the output folder is checked and held."""
    saved = None
    if resume:
        where = folder / CHECKPOINT_NAME
        saved = checkpoint.load(where)
        case = saved.case(case, str(where))
    p = prepare(case, allow_outside=allow_outside, out_dir=folder, build_missing=not resume)
    sim = p.sim
    bound = supervise.SpeedBound.of(sim, p.case["physics"]["gravity"])
    if saved is not None:
        where = str(folder / CHECKPOINT_NAME)
        check_against_run(saved, sim, p.output_times, where)
        checkpoint.restore(saved, sim, where)
    guard = supervise.StepGuard(
        dt_floor=supervise.DT_COLLAPSE * max(float(p.output_times[-1]), 1.0), speed_bound=bound
    )
    if write and saved is None and (folder / CHECKPOINT_NAME).exists():
        log.warning("unsgran: %s holds an unfinished run; starting afresh (--resume continues it)", folder)
    interval = float(p.case["output"].get("checkpoint_interval", 60.0))
    stop_at_rest = p.case["time"]["stop_at_rest"]
    last_checkpoint, write_cost = time.perf_counter(), 0.0
    # Peaks as of the last output: a failing step may have folded a bad state into them.
    good_peaks = (sim.h_max.copy(), sim.speed_max.copy())

    def save_partial(status: str, **attrs) -> None:
        """Checkpoint (when the state is valid) and result.nc with the outputs so far."""
        if not write:
            return
        if status == "failed":
            np.copyto(sim.h_max, good_peaks[0])
            np.copyto(sim.speed_max, good_peaks[1])
        else:
            with written(folder / CHECKPOINT_NAME, folder):
                checkpoint.save(checkpoint.capture(sim, p.case), folder / CHECKPOINT_NAME)
        if sim.state.record.times:
            from unsgran.io.ugrid import write_result

            ds = _dataset(p, t0, status, **attrs)
            with written(folder / "result.nc", folder):
                write_result(ds, folder / "result.nc")

    def on_output(sim: Simulation) -> None:
        nonlocal last_checkpoint, write_cost
        if loop.run_ends(sim, len(p.output_times), stop_at_rest):
            return
        np.copyto(good_peaks[0], sim.h_max)
        np.copyto(good_peaks[1], sim.speed_max)
        now = time.perf_counter()
        if write and checkpoint_due(now - last_checkpoint, now - t0, interval, write_cost):
            started = time.perf_counter()
            save_partial("incomplete")
            last_checkpoint = time.perf_counter()
            write_cost = last_checkpoint - started

    rec = sim.state.record
    with supervise.graceful_signals() as flag:
        guard.flag = flag
        try:
            loop.advance(
                sim, p.output_times, guard, stop_at_rest=stop_at_rest, on_output=on_output, progress=progress
            )
        except supervise.Interrupted as stop:
            try:
                save_partial("interrupted")
            except KeyboardInterrupt as again:  # a second signal while saving
                raise RunInterrupted(_stopped_at_once(again, sim, folder, write), _signum(again)) from None
            raise RunInterrupted(
                _interrupted_message(stop.signum, sim, rec, folder, write), stop.signum
            ) from None
        except NumericalError as err:
            save_partial("failed", failure=str(err))
            kept = f" Wrote {folder / 'result.nc'} with the {len(rec.times)} outputs up to t = "
            raise NumericalError(
                f"{err}{kept}{rec.times[-1]:.6g} s." if write and rec.times else str(err),
                dt=err.dt,
                cells=err.cells,
            ) from None
        except RunInterrupted:
            raise
        except KeyboardInterrupt as again:  # the second signal: stopped at once, mid-step
            raise RunInterrupted(_stopped_at_once(again, sim, folder, write), _signum(again)) from None
        ds = _dataset(p, t0, "complete")
        if write:
            from unsgran.io.ugrid import write_result

            with written(folder / "result.nc", folder):
                write_result(ds, folder / "result.nc")
            (folder / CHECKPOINT_NAME).unlink(missing_ok=True)
    if write:  # after the signal handlers are gone: Ctrl-C stops an export at once
        from unsgran.products import write_outputs

        with written(folder, folder):
            write_outputs(p.case, ds, folder)  # [output] rasters / vtu / render
    return ds


def _signum(err: BaseException) -> int:
    import signal

    return int(getattr(err, "signum", signal.SIGINT))


def _stopped_at_once(err: BaseException, sim: Simulation, folder: Path, write: bool) -> str:
    """Message for a run stopped by a second signal: what is kept and how to go on."""
    import signal

    name = signal.Signals(_signum(err)).name
    head = f"stopped at once by a second {name} at t = {sim.time:.6g} s"
    ckpt = folder / CHECKPOINT_NAME
    if write and ckpt.is_file():
        return (
            f"{head}; {ckpt} (the last checkpoint) and {folder / 'result.nc'} are kept as last written; "
            f"continue with: unsgran run --resume {folder}"
        )
    return f"{head}; no checkpoint was written yet, so nothing can be resumed: run the case afresh"


def _dataset(p: Prepared, t0: float, status: str, **attrs) -> xr.Dataset:
    """The result dataset with the run's status: complete, incomplete, interrupted or failed."""
    ds = result_dataset(p, p.sim.state.record)
    ds.attrs["total_wall_time_s"] = time.perf_counter() - t0
    ds.attrs["run_status"] = status
    ds.attrs["retried_steps"] = p.sim.state.retried_steps
    ds.attrs.update(attrs)
    return ds


def _interrupted_message(signum: int, sim: Simulation, rec: Record, folder: Path, write: bool) -> str:
    import signal

    name = signal.Signals(signum).name
    head = f"stopped by {name} at t = {sim.time:.6g} s after step {sim.steps}"
    if not write or not rec.times:
        return f"{head}; nothing written"
    return (
        f"{head}; wrote {folder / 'result.nc'} with the {len(rec.times)} outputs up to "
        f"t = {rec.times[-1]:.6g} s and {folder / CHECKPOINT_NAME}; "
        f"continue with: unsgran run --resume {folder}"
    )
