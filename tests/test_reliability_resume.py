"""Nothing lost: checkpoints, SIGINT / SIGTERM, ``--resume``, and atomic writes.

- A run stopped by SIGTERM (in-process) or SIGINT (``unsgran run`` in a subprocess) after
  a whole step leaves a valid result.nc with every output so far and a checkpoint, exits
  130 / 143, and ``--resume`` then gives a result bit-identical to the uninterrupted run
  (every variable, every attribute but the wall times and the history line).
- A crash without any handler (power cut, kill -9, a bug) leaves the last periodic
  checkpoint and the matching result.nc, from which the run resumes bit for bit.
- Checkpoints of another case or mesh, damaged or missing ones are clear errors.
- The runner's guard changes nothing in a healthy run: the same record, bit for bit.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from reliability_helpers import (
    CASE,
    assert_same_result,
    patch_step,
    single_thread,
    write_case,
    write_slope_mesh,
)

from unsgran.errors import CheckpointError, RunInterrupted
from unsgran.io import checkpoint
from unsgran.io.checkpoint import CHECKPOINT_NAME
from unsgran.io.lock import LOCK_NAME
from unsgran.loop import advance
from unsgran.runner import prepare, run
from unsgran.solver import Record
from unsgran.supervise import SpeedBound, StepGuard, StopFlag, graceful_signals

OUTPUTS = np.arange(7) * 0.1  # the case: end 0.6 s, an output every 0.1 s


@pytest.fixture(autouse=True, scope="module")
def _one_thread():
    with single_thread():
        yield


@pytest.fixture(scope="module")
def case(tmp_path_factory) -> Path:
    """One case file for every run (its path is in the result's attributes)."""
    return write_case(tmp_path_factory.mktemp("case"), checkpoint=0.0)


@pytest.fixture(scope="module")
def reference(case) -> xr.Dataset:
    """The uninterrupted run."""
    return run(case, out_dir=case.parent / "reference", progress=False)


def signal_at_step(monkeypatch, n: int, signum: int = signal.SIGTERM) -> None:
    """Send ``signum`` to this process just before step n starts (it still completes)."""

    def before(sim, dt_limit):
        if sim.steps + 1 == n:
            os.kill(os.getpid(), signum)

    patch_step(monkeypatch, before)


@pytest.mark.parametrize("stop_step", [1, 23, 52], ids=["first-step", "mid-interval", "late"])  # of 58 steps
def test_sigterm_then_resume_is_bit_identical(case, reference, tmp_path, monkeypatch, stop_step):
    out = tmp_path / "out"
    signal_at_step(monkeypatch, stop_step)
    with pytest.raises(RunInterrupted) as err:
        run(case, out_dir=out, progress=False)
    assert err.value.exit_code == 143
    message = str(err.value)
    assert "stopped by SIGTERM at t = " in message and f"after step {stop_step};" in message, message
    assert f"unsgran run --resume {out}" in message
    partial = xr.open_dataset(out / "result.nc", decode_times=False)
    n = partial.sizes["time"]
    assert partial.attrs["run_status"] == "interrupted" and partial.attrs["steps"] == stop_step
    np.testing.assert_array_equal(partial["time"].values, OUTPUTS[:n])
    np.testing.assert_array_equal(partial["h"].values, reference["h"].values[:n])
    saved = checkpoint.load(out / CHECKPOINT_NAME)
    assert saved.next_output == n and saved.counters["steps"] == stop_step
    partial.close()

    monkeypatch.undo()  # no more signals
    resumed = run(None, out_dir=out, progress=False, resume=True)
    assert resumed.attrs["run_status"] == "complete"
    assert_same_result(resumed, reference)
    assert_same_result(xr.open_dataset(out / "result.nc", decode_times=False), reference)
    assert not (out / CHECKPOINT_NAME).exists()  # a finished run leaves no checkpoint


def test_crash_without_warning_resumes_from_the_last_periodic_checkpoint(
    case, reference, tmp_path, monkeypatch
):
    """No handler runs (think kill -9): result.nc and checkpoint.npz of the last output
    before the crash survive; resuming from them gives the uninterrupted result."""
    out = tmp_path / "out"

    def before(sim, dt_limit):
        if sim.steps + 1 == 50:
            raise SystemExit("power cut")

    patch_step(monkeypatch, before)
    with pytest.raises(SystemExit):
        run(case, out_dir=out, progress=False)
    partial = xr.open_dataset(out / "result.nc", decode_times=False)
    assert partial.attrs["run_status"] == "incomplete"
    n = partial.sizes["time"]
    assert 1 <= n < len(OUTPUTS)
    np.testing.assert_array_equal(partial["h"].values, reference["h"].values[:n])
    partial.close()
    monkeypatch.undo()
    resumed = run(case, out_dir=out, progress=False, resume=True)  # the case may be given too
    assert_same_result(resumed, reference)


def test_the_guard_changes_nothing_in_a_healthy_run(case, reference):
    """The one time loop with the runner's guard (retries, watchdogs, energy bound, signals)
    records exactly what it records without one (Simulation.run), and that is what
    unsgran.run() writes."""
    a, b = prepare(case), prepare(case)
    rec_a = a.sim.run(a.output_times, progress=False)
    guard = StepGuard(dt_floor=0.0, speed_bound=SpeedBound.of(b.sim, 9.81), flag=StopFlag())
    assert advance(b.sim, b.output_times, guard, progress=False) == len(b.output_times)
    rec_b = b.sim.state.record
    for name in Record.__dataclass_fields__:
        assert np.array_equal(np.array(getattr(rec_a, name)), np.array(getattr(rec_b, name))), name
    for name in ("q", "prim", "h_max", "speed_max"):
        assert np.array_equal(getattr(a.sim, name), getattr(b.sim, name)), name
    assert (a.sim.time, a.sim.steps, a.sim.outflow_volume) == (b.sim.time, b.sim.steps, b.sim.outflow_volume)
    h = a.mesh.cells_in_file_order(np.array(rec_a.h), axis=1)
    assert np.array_equal(reference["h"].values, h.astype(reference["h"].dtype))
    assert reference.attrs["steps"] == a.sim.steps


# -- checkpoint files ---------------------------------------------------------------------


@pytest.fixture
def interrupted(case, tmp_path, monkeypatch) -> Path:
    """An output folder holding the checkpoint of a run stopped after step 23."""
    out = tmp_path / "out"
    signal_at_step(monkeypatch, 23)
    with pytest.raises(RunInterrupted):
        run(case, out_dir=out, progress=False)
    monkeypatch.undo()
    return out


def test_checkpoint_round_trip(case, interrupted):
    p = prepare(case)
    saved = checkpoint.load(interrupted / CHECKPOINT_NAME)
    checkpoint.restore(saved, p.sim)
    again = checkpoint.capture(p.sim, p.case)
    for name, value in saved.arrays.items():
        assert np.array_equal(again.arrays[name], value) and getattr(p.sim, name).dtype == np.float64
    assert again.counters == saved.counters
    assert isinstance(p.sim.time, float) and isinstance(p.sim.steps, int)


def test_resume_with_another_case_is_refused(case, interrupted):
    other = case.parent / "other.toml"
    other.write_text(case.read_text().replace("phi_bed = 25.0", "phi_bed = 26.0"))
    with pytest.raises(
        CheckpointError, match=r"different case than .*other.toml: \[material\] phi_bed differ"
    ):
        run(other, out_dir=interrupted, progress=False, resume=True)
    # What is written may change, what is computed may not:
    other.write_text(case.read_text().replace("checkpoint_interval = 0.0", "checkpoint_interval = 5.0"))
    ds = run(other, out_dir=interrupted, progress=False, resume=True)
    assert ds.attrs["run_status"] == "complete"


def test_resume_on_another_mesh_is_refused(case, tmp_path, monkeypatch):
    folder = tmp_path / "case"
    copy = write_case(folder, checkpoint=0.0)
    signal_at_step(monkeypatch, 5)
    with pytest.raises(RunInterrupted):
        run(copy, out_dir=folder / "out", progress=False)
    monkeypatch.undo()
    write_slope_mesh(folder / "slope.msh", nx=24, ny=10)
    with pytest.raises(CheckpointError, match="written for another mesh"):
        run(None, out_dir=folder / "out", progress=False, resume=True)


def test_missing_and_damaged_checkpoints(tmp_path, interrupted):
    with pytest.raises(CheckpointError, match="no checkpoint .* start it afresh without --resume"):
        run(None, out_dir=tmp_path / "nothing-here", progress=False, resume=True)
    path = interrupted / CHECKPOINT_NAME
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    with pytest.raises(CheckpointError, match="damaged"):
        run(None, out_dir=interrupted, progress=False, resume=True)
    np.savez(path, hello=np.zeros(3))
    with pytest.raises(CheckpointError, match="not an unsgran checkpoint"):
        checkpoint.load(path)


def test_a_checkpoint_without_the_entrainment_fields_resumes_bit_for_bit(case, reference, interrupted):
    """A checkpoint of the layout before entrainment (no array.eroded, no record.eroded or
    record.entrained) still loads, and the run resumes bit for bit."""
    path = interrupted / CHECKPOINT_NAME
    with np.load(path, allow_pickle=False) as data:
        members = {k: data[k] for k in data if k not in ("array.eroded", "record.eroded", "record.entrained")}
    np.savez(path, **members)
    saved = checkpoint.load(path)
    assert not saved.state.eroded.any() and saved.state.record.eroded == []
    assert_same_result(run(case, out_dir=interrupted, progress=False, resume=True), reference)


def test_a_checkpoint_of_another_format_names_the_file_and_the_fix(interrupted):
    path = interrupted / CHECKPOINT_NAME
    with np.load(path, allow_pickle=False) as data:
        members = {k: data[k] for k in data}
    np.savez(path, **(members | {"format": np.array("unsgran-checkpoint-0")}))
    with pytest.raises(CheckpointError) as err:
        run(None, out_dir=interrupted, progress=False, resume=True)
    for words in (
        str(path),
        "'unsgran-checkpoint-0'",
        "the unsgran version that wrote it",
        "without --resume",
    ):
        assert words in str(err.value), (words, str(err.value))


def test_checkpoint_write_is_atomic(interrupted, monkeypatch):
    """A write that dies half-way leaves the previous checkpoint as it was, and no debris."""
    path = interrupted / CHECKPOINT_NAME
    before = path.read_bytes()
    saved = checkpoint.load(path)

    def savez_then_die(stream, arrays):
        stream.write(b"PK\x03\x04 half a zip")
        raise OSError("disk full")

    monkeypatch.setattr(checkpoint, "write_npz", savez_then_die)
    with pytest.raises(OSError, match="disk full"):
        checkpoint.save(saved, path)
    assert path.read_bytes() == before
    names = sorted(p.name for p in interrupted.iterdir() if p.name != LOCK_NAME)
    assert names == [CHECKPOINT_NAME, "result.nc"]


def test_a_fresh_run_over_an_unfinished_one_warns_and_cleans_up(case, interrupted, caplog):
    ds = run(case, out_dir=interrupted, progress=False)
    assert ds.attrs["run_status"] == "complete" and not (interrupted / CHECKPOINT_NAME).exists()
    assert any("holds an unfinished run" in r.getMessage() for r in caplog.records)


def test_second_signal_stops_at_once():
    before = signal.getsignal(signal.SIGINT)
    with graceful_signals() as flag:
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(0.01)
        assert flag.signum == signal.SIGINT
        with pytest.raises(KeyboardInterrupt):
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.01)
    assert signal.getsignal(signal.SIGINT) is before


# -- the command line, for real -------------------------------------------------------------

LONG_CASE = CASE.format(end=3.0, interval=0.1, checkpoint=0)


def unsgran(*args: str) -> list[str]:
    return [sys.executable, "-c", "import sys; from unsgran.cli import main; sys.exit(main())", *args]


def test_sigint_to_unsgran_run_then_resume(tmp_path):
    """``unsgran run`` in a subprocess, SIGINT as soon as its first checkpoint appears:
    exit 130 with a message, a valid partial result.nc, a checkpoint; ``unsgran run
    --resume DIR`` completes it, bit-identical to an uninterrupted run."""
    folder = tmp_path / "case"
    folder.mkdir()
    write_slope_mesh(folder / "slope.msh", nx=80, ny=30)  # 4,800 cells: seconds of stepping
    case = folder / "case.toml"
    case.write_text(LONG_CASE)
    out = tmp_path / "out"
    env = {**os.environ, "NUMBA_NUM_THREADS": "1"}
    proc = subprocess.Popen(
        unsgran("run", str(case), "--out", str(out), "-q"), env=env, stderr=subprocess.PIPE
    )
    try:
        deadline = time.monotonic() + 120
        while not (out / CHECKPOINT_NAME).exists() and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.02)
        assert proc.poll() is None, "the run ended before it could be interrupted: make the case longer"
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    err = err.decode()
    assert proc.returncode == 130, err
    assert "stopped by SIGINT" in err and f"unsgran run --resume {out}" in err and "Traceback" not in err, err
    with xr.open_dataset(out / "result.nc", decode_times=False) as partial:
        n = partial.sizes["time"]
        assert partial.attrs["run_status"] == "interrupted"
        np.testing.assert_allclose(partial["time"].values, 0.1 * np.arange(n), atol=1e-12)
        assert n < 31
    assert (out / CHECKPOINT_NAME).exists()

    done = subprocess.run(
        unsgran("run", "--resume", str(out), "-q"), env=env, capture_output=True, timeout=300
    )
    assert done.returncode == 0, done.stderr.decode()
    with single_thread():
        reference = run(case, out_dir=tmp_path / "reference", progress=False)
    assert_same_result(xr.open_dataset(out / "result.nc", decode_times=False), reference)
    assert not (out / CHECKPOINT_NAME).exists()
