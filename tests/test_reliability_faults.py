"""Numerical faults, injected: detected in the step they happen, diagnosed, retried with a
smaller step where that can help, and never allowed to spoil the outputs already made.

Faults are injected by wrapping ``Simulation.step`` (see reliability_helpers.patch_step):
a NaN or an Inf put into one cell's state, a huge momentum (a blow-up that is still
finite), a corrupted cell area (a fault inside the step from a valid state), and a step
that fails unless its dt is small enough (what the retry is for).
"""

from __future__ import annotations

import logging

import numpy as np
import pytest
import xarray as xr
from reliability_helpers import patch_step, single_thread, write_case

from unsgran import layout as L
from unsgran.cli import main
from unsgran.errors import NumericalError
from unsgran.geometry import strip
from unsgran.mesh import build_mesh
from unsgran.physics.model import Model, SavageHutter
from unsgran.runner import run
from unsgran.solver import Numerics, Simulation
from unsgran.supervise import RETRY_FACTORS

FAULT_STEP = 40  # after the outputs at t = 0, 0.1, ... have been recorded


@pytest.fixture(autouse=True, scope="module")
def _one_thread():
    with single_thread():
        yield


def wet_cell(sim: Simulation) -> int:
    return int(np.argmax(sim.q[:, L.H]))


def at_step(n: int, corrupt):
    """A ``before`` hook for patch_step that calls ``corrupt(sim)`` once, before step n."""

    def before(sim, dt_limit):
        if sim.steps + 1 == n and not getattr(sim, "_corrupted", False):
            sim._corrupted = True
            corrupt(sim)

    return before


def assert_outputs_kept(out, n_outputs_min: int = 1) -> xr.Dataset:
    """result.nc opens, says the run failed, and holds only finite, good outputs."""
    ds = xr.open_dataset(out / "result.nc", decode_times=False)
    assert ds.attrs["run_status"] == "failed"
    assert "numerical fault" in ds.attrs["failure"]
    assert ds.sizes["time"] >= n_outputs_min
    np.testing.assert_allclose(ds["time"].values, 0.1 * np.arange(ds.sizes["time"]), atol=1e-12)
    assert np.isfinite(ds["h"].values).all() and (ds["h"].values >= 0).all()
    assert np.isfinite(ds["h_max"].values).all()
    return ds


def test_nan_in_a_cell_is_diagnosed_and_the_outputs_so_far_are_kept(tmp_path, monkeypatch):
    """NaN velocity in the wettest cell before step 40: the step's own check catches it;
    there is nothing valid to retry from, so the run stops with the diagnosis."""
    case = write_case(tmp_path)
    cells = []

    def corrupt(sim):
        c = wet_cell(sim)
        cells.append(int(sim.mesh.file_cell[c]))  # messages name the mesh file's ids
        sim.q[c, L.HU] = np.nan
        sim.prim[c, L.P_U1] = np.nan

    patch_step(monkeypatch, at_step(FAULT_STEP, corrupt))
    with pytest.raises(NumericalError) as err:
        run(case, out_dir=tmp_path / "out", progress=False)
    message = str(err.value)
    for word in [
        "numerical fault at t = ",
        f"step {FAULT_STEP}",
        "cells with negative or non-finite state",
        str(cells[0]),
        "before [",
        "neighbours",
        "smaller [numerics] cfl",
        " Wrote ",
        "result.nc with the 5 outputs up to t = 0.4 s.",
    ]:
        assert word in message, (word, message)
    assert "Retrying" not in message  # the pre-step state itself was bad
    assert_outputs_kept(tmp_path / "out", n_outputs_min=2)


def test_inf_thickness_is_caught_right_after_the_step(tmp_path, monkeypatch):
    """h = Inf in one cell. The step may let it through (h >= 0 holds for Inf): the guard's
    check after every step catches it and names the cell."""
    case = write_case(tmp_path)
    cells = []

    def corrupt(sim):
        c = wet_cell(sim)
        cells.append(int(sim.mesh.file_cell[c]))  # messages name the mesh file's ids
        sim.q[c, L.H] = np.inf
        sim.prim[c, L.P_H] = np.inf

    patch_step(monkeypatch, at_step(FAULT_STEP, corrupt))
    with pytest.raises(NumericalError) as err:
        run(case, out_dir=tmp_path / "out", progress=False)
    message = str(err.value)
    assert "non-finite" in message and str(cells[0]) in message and "at t = " in message, message
    assert_outputs_kept(tmp_path / "out", n_outputs_min=2)


def test_blow_up_is_stopped_when_the_time_step_collapses(tmp_path, monkeypatch):
    """A finite but absurd momentum (10^12 m/s): no NaN yet, but the CFL step collapses to
    ~1e-14 s — the run would creep on forever. It stops, naming the fastest edge's cells."""
    case = write_case(tmp_path)
    cells = []

    def corrupt(sim):
        c = wet_cell(sim)
        cells.append(int(sim.mesh.file_cell[c]))  # messages name the mesh file's ids
        sim.q[c, L.HU] = 1e12 * sim.q[c, L.H]
        sim.prim[c, L.P_U1] = 1e12

    patch_step(monkeypatch, at_step(FAULT_STEP, corrupt))
    with pytest.raises(NumericalError) as err:
        run(case, out_dir=tmp_path / "out", progress=False)
    message = str(err.value)
    assert "time step collapsed" in message and "blowing up" in message, message
    assert str(cells[0]) in message
    assert_outputs_kept(tmp_path / "out", n_outputs_min=2)


def test_a_step_that_needs_a_smaller_dt_is_retried(tmp_path, monkeypatch, caplog):
    """Steps 40-42 fail unless dt is below 0.3 of step 39's: each is retried with
    1/2 (fails) then 1/4 of the failed step (succeeds); the run completes, says so, and
    still conserves volume."""
    case = write_case(tmp_path)
    attempts = []

    def before(sim, dt_limit):
        if FAULT_STEP <= sim.steps + 1 < FAULT_STEP + 3 and dt_limit > 0.3 * taken[FAULT_STEP - 2]:
            attempts.append(sim.steps + 1)
            raise NumericalError(f"numerical fault at t = {sim.time:.6g} s, step {sim.steps + 1}: injected")

    taken = patch_step(monkeypatch, before)  # the dt of every step taken
    with caplog.at_level(logging.WARNING, logger="unsgran"):
        ds = run(case, out_dir=tmp_path / "out", progress=False)
    assert ds.attrs["run_status"] == "complete" and ds.attrs["retried_steps"] == 3
    assert attempts.count(FAULT_STEP) == 2  # the full step and the 1/2 retry failed
    retries = [r.getMessage() for r in caplog.records if "retried with dt" in r.getMessage()]
    assert len(retries) == 3 and "(0.25 of it): recovered" in retries[0], retries
    assert f"step {FAULT_STEP} at t = " in retries[0]
    assert 0.2 * taken[FAULT_STEP - 2] <= taken[FAULT_STEP - 1] <= 0.3 * taken[FAULT_STEP - 2]
    assert abs(ds.attrs["relative_volume_error"]) < 1e-12
    on_disk = xr.open_dataset(tmp_path / "out" / "result.nc", decode_times=False)
    assert on_disk.attrs["retried_steps"] == 3 and not (tmp_path / "out" / "checkpoint.npz").exists()


def test_a_fault_no_smaller_step_avoids_gives_up_after_the_retries(tmp_path, monkeypatch):
    case = write_case(tmp_path)
    attempts = []

    def before(sim, dt_limit):
        if sim.steps + 1 == FAULT_STEP:
            attempts.append(dt_limit)
            raise NumericalError(f"numerical fault at t = {sim.time:.6g} s, step {FAULT_STEP}: injected.")

    patch_step(monkeypatch, before)
    with pytest.raises(NumericalError) as err:
        run(case, out_dir=tmp_path / "out", progress=False)
    assert len(attempts) == 1 + len(RETRY_FACTORS)
    assert np.all(np.diff(attempts[1:]) < 0)  # ever smaller
    assert "did not help either" in str(err.value) and "a smaller time step does not avoid" in str(err.value)
    assert_outputs_kept(tmp_path / "out", n_outputs_min=2)


def test_cli_reports_a_fault_in_one_line_with_exit_2(tmp_path, monkeypatch, capsys):
    case = write_case(tmp_path)

    def corrupt(sim):
        sim.q[wet_cell(sim), L.HU] = np.nan

    patch_step(monkeypatch, at_step(FAULT_STEP, corrupt))
    assert main(["run", str(case), "--out", str(tmp_path / "out"), "-q"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("unsgran run: error: numerical fault at t = ") and err.count("\n") == 1, err
    assert "Traceback" not in err and "result.nc" in err


def test_a_failed_step_leaves_the_state_untouched():
    """The solver contract the retry relies on: when ``step`` raises, the state and every
    counter are as before the step; the peaks may have the (valid) pre-step state folded
    in, as the next step would do anyway. Here the fault is inside the step: a NaN cell
    area, from a valid state. With the area repaired, the step goes through."""
    mesh = build_mesh(strip(2.0, 0.1, 40, n_across=2, jitter=0.2, seed=1))
    sim = Simulation(mesh, Model(SavageHutter(20.0, 30.0)), Numerics(), boundaries={})
    sim.set_state(np.where(mesh.cell_centroid[:, 0] < 1.0, 0.2, 0.0))
    for _ in range(5):
        sim.step(1.0)
    before = {name: getattr(sim, name).copy() for name in ("q", "prim", "h_max", "speed_max")}
    counters = (sim.time, sim.steps, sim.outflow_volume, sim.drain_events)
    c = int(np.argmax(np.abs(sim.q[:, L.HU])))
    area = sim.cgeo[c, L.C_AREA]
    sim.cgeo[c, L.C_AREA] = np.nan
    with pytest.raises(NumericalError, match=rf"first cell {c} "):
        sim.step(1.0)
    for name in ("q", "prim"):
        assert np.array_equal(getattr(sim, name), before[name]), name
    assert np.array_equal(sim.h_max, np.maximum(before["h_max"], before["q"][:, L.H]))
    assert np.all(sim.speed_max >= before["speed_max"]) and np.isfinite(sim.speed_max).all()
    assert (sim.time, sim.steps, sim.outflow_volume, sim.drain_events) == counters
    sim.cgeo[c, L.C_AREA] = area
    assert sim.step(1.0) > 0 and sim.steps == counters[1] + 1


@pytest.mark.parametrize("scheme", ["wave-propagation", "fractional-step"])
def test_a_step_retried_after_a_fault_in_heuns_second_stage_is_the_step_that_never_failed(scheme):
    """Order 2: a step that fails after its first stage has prepared that stage's state
    (its kg, hydrostatic fractions and reconstruction in the shared buffers) and is then
    retried computes what a twin run that never failed computes, to the bit: the retry
    prepares its start state again."""
    mesh = build_mesh(strip(2.0, 0.1, 40, n_across=2, jitter=0.2, seed=1))
    model = Model(SavageHutter(20.0, 30.0, earth_pressure="savage-hutter"))
    sims = [Simulation(mesh, model, Numerics(scheme=scheme, order=2), boundaries={}) for _ in range(2)]
    for sim in sims:
        sim.set_state(np.where(mesh.cell_centroid[:, 0] < 1.0, 0.2, 0.0))
        for _ in range(5):
            sim.step(1.0)
    twin, failing = sims
    average = failing.stepper.average

    def fault(*args):
        raise NumericalError("injected in Heun's second stage")

    failing.stepper.average = fault
    with pytest.raises(NumericalError, match="injected"):
        failing.step(1.0)
    failing.stepper.average = average
    for _ in range(3):
        assert twin.step(1.0) == failing.step(1.0)
    assert np.array_equal(twin.q, failing.q) and np.array_equal(twin.prim, failing.prim)
