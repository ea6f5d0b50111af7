"""Output size: checkpoints compressed and spaced by a quarter of the wall time so far."""

from __future__ import annotations

import dataclasses
import io

import numpy as np
import pytest

from unsgran.runner import CHECKPOINT_GROWTH, checkpoint_due


def checkpoint_times(wall: float, output_every: float, interval: float, write_cost: float) -> list[float]:
    """Wall times [s] of the periodic checkpoints of a run that records an output every
    ``output_every`` wall seconds for ``wall`` seconds."""
    times, last = [], 0.0
    for now in np.arange(output_every, wall, output_every):
        if checkpoint_due(now - last, now, interval, write_cost):
            times.append(float(now))
            last = now
    return times


def test_a_ten_hour_run_writes_a_few_dozen_checkpoints():
    times = checkpoint_times(wall=36_000.0, output_every=10.0, interval=60.0, write_cost=1.0)
    assert times[:4] == [60.0, 120.0, 180.0, 240.0]  # the interval rules early on
    assert 20 <= len(times) <= 30  # not 600 (every 60 s)
    gaps = np.diff([0.0, *times])
    for t, gap in zip(times, gaps, strict=True):
        assert gap >= max(60.0, CHECKPOINT_GROWTH * t) - 1e-9
        assert gap <= max(60.0, CHECKPOINT_GROWTH * t) + 10.0  # due at the first output after
    # a crash just before a checkpoint loses the work since the one before: at most a quarter
    lost = max((b - a) / b for a, b in zip([0.0, *times], [*times, 36_000.0], strict=True) if b > 240.0)
    assert 0.2 <= lost <= CHECKPOINT_GROWTH + 10.0 / 240.0


def test_write_cost_and_zero_interval():
    assert checkpoint_due(10.0, 1000.0, 0.0, 0.0)  # 0: at every output, whatever the wall time
    assert not checkpoint_due(10.0, 1000.0, 0.0, 2.0)  # ... but at most ~10 % writing
    assert checkpoint_due(18.0, 1000.0, 0.0, 2.0)
    assert not checkpoint_due(100.0, 1000.0, 60.0, 0.0)  # a quarter of 1000 s
    assert checkpoint_due(250.0, 1000.0, 60.0, 0.0)


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    from test_run import write_case

    from unsgran import loop, runner, supervise

    folder = tmp_path_factory.mktemp("size")
    p = runner.prepare(write_case(folder))
    guard = supervise.StepGuard(dt_floor=1e-12, flag=supervise.StopFlag())
    n = loop.advance(p.sim, p.output_times, guard, progress=False)
    return folder, p, p.sim.state.record, n


def test_checkpoint_is_compressed_and_reads_back(finished):
    from unsgran.io import checkpoint

    folder, p, rec, n = finished
    state = checkpoint.capture(p.sim, p.case)
    assert state.next_output == n
    path = checkpoint.save(state, folder / "checkpoint.npz")
    raw = io.BytesIO()  # the same payload without compression
    np.savez(
        raw,
        **{f"array.{k}": v for k, v in state.arrays.items()},
        **{
            f"record.{f.name}": np.asarray(getattr(rec, f.name), dtype=np.float64)
            for f in dataclasses.fields(rec)
        },
    )
    assert path.stat().st_size < 0.5 * raw.getbuffer().nbytes
    again = checkpoint.load(path)
    for name, values in state.arrays.items():
        np.testing.assert_array_equal(again.arrays[name], values)
    in_file_order = p.mesh.cells_in_file_order(np.array(rec.h), axis=1)  # as checkpoints hold it
    np.testing.assert_array_equal(np.array(again.record.h), in_file_order)  # float64 kept


def test_result_file_is_smaller_in_single_precision(finished):
    from unsgran.io.ugrid import write_result

    folder, p, rec, _ = finished
    fields = ["h", "velocity_x", "velocity_y", "velocity_z", "speed"]
    single = runner_dataset(p, rec)
    double = runner_dataset(p, rec, precision="double")
    a = write_result(single[fields].reset_coords(drop=True), folder / "single.nc").stat().st_size
    b = write_result(double[fields].reset_coords(drop=True), folder / "double.nc").stat().st_size
    assert single["h"].dtype == np.float32 and double["h"].dtype == np.float64
    assert a < 0.7 * b  # the (time, face) fields: about half
    np.testing.assert_allclose(single["h"].values, double["h"].values, rtol=6e-8, atol=0)


def runner_dataset(p, rec, precision: str | None = None):
    from unsgran.case import Case
    from unsgran.runner import result_dataset

    if precision is not None:
        sections = {k: dict(v) for k, v in p.case.sections.items()}
        sections["output"]["precision"] = precision
        p = dataclasses.replace(p, case=Case(p.case.source, p.case.base_dir, sections))
    return result_dataset(p, rec)
