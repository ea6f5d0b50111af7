"""Run a case end to end: case -> mesh -> simulation -> result.nc, with the run folder's
lock, checkpoints and resume, and what is written when a run fails or is stopped.

The case is made ready in :mod:`unsgran.preparation`, the result dataset built in
:mod:`unsgran.results`."""

from __future__ import annotations

import logging
import time
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from unsgran import loop, supervise
from unsgran.case import Case
from unsgran.errors import CheckpointError, NumericalError, RunInterrupted
from unsgran.io import checkpoint
from unsgran.io.checkpoint import CHECKPOINT_NAME
from unsgran.io.checkpoint_checks import check_against_run
from unsgran.io.lock import run_lock
from unsgran.io.outdir import check_output_folder, remove_if_unused, written

# The case preparation and the result dataset live in their own modules; their names are
# re-exported here, where scripts have always imported them from.
from unsgran.preparation import (  # noqa: F401
    MESH_BUILDERS,
    Prepared,
    apply_dem,
    boundaries_of,
    erodible_depth,
    initial_thickness,
    load_raw_mesh,
    model_of,
    numerics_of,
    output_times,
    prepare,
)
from unsgran.results import result_dataset  # noqa: F401
from unsgran.solver import Record, Simulation

if TYPE_CHECKING:
    import xarray as xr

# xarray, gmsh, shapely and the exporters are imported where they are used, so that a run
# reaches its first time step without paying for them (benchmarks/startup.py).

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
    interval = float(p.case["output"]["checkpoint_interval"])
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
