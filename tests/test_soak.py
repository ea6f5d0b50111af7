"""Soak: a deposit at rest stays at rest for 100,000 steps, and memory does not creep.

- A Coulomb pile below its friction angle on a 15-degree slope (the pile of
  test_verification_balance, phi_bed = 30 deg): 100,000 steps of 1 ms (slow) keep the
  velocity exactly 0, the thickness bit for bit and the volume to round-off.
- The resident set size (``/proc/self/statm``) does not grow with the number of steps:
  after a warm-up, 10,000 more steps (100,000 in the slow test) add less than 1 MiB.
- Outputs: the Record keeps every output in memory by design (h, 3 velocity components,
  the pore variable and lambda: 48 bytes per cell and output). Memory grows by that and
  by nothing more, and writing result.nc and checkpoint.npz again and again leaks nothing.

Linux only (``/proc``).
"""

from __future__ import annotations

import math
import os
import sys
from pathlib import Path

import numpy as np
import pytest
from reliability_helpers import single_thread, write_case

from unsgran.geometry import structured_rectangle
from unsgran.io import checkpoint
from unsgran.io.ugrid import write_result
from unsgran.layout import P_U1, P_U2, H
from unsgran.mesh import build_mesh
from unsgran.physics.model import Model, SavageHutter
from unsgran.runner import _dataset, prepare
from unsgran.solver import Numerics, Simulation

pytestmark = pytest.mark.skipif(not Path("/proc/self/statm").exists(), reason="needs /proc (Linux)")
MIB = 1 << 20
PAGE = os.sysconf("SC_PAGE_SIZE") if hasattr(os, "sysconf") else 4096


@pytest.fixture(autouse=True, scope="module")
def _one_thread():
    with single_thread():
        yield


def rss() -> int:
    """Resident set size of this process [bytes]."""
    return int(Path("/proc/self/statm").read_text().split()[1]) * PAGE


def deposit() -> Simulation:
    """The frustum pile of test_verification_balance on a 15-degree slope, phi_bed = 30."""
    tan = math.tan(math.radians(15.0))
    mesh = build_mesh(structured_rectangle(24, 20, 1.2, 1.0, pattern="crossed", z=lambda x, y: -tan * x))
    sim = Simulation(mesh, Model(SavageHutter(30.0, 30.0)), Numerics(), boundaries={})
    c = mesh.cell_centroid
    r = np.hypot(c[:, 0] - 0.6, c[:, 1] - 0.5)
    sim.set_state(np.clip(0.04 - 0.1 * (r - 0.15), 0.0, 0.04))
    return sim


def soak(sim: Simulation, n_steps: int, warm_up: int = 2000) -> dict:
    """Step ``n_steps`` times (dt 1 ms) after a warm-up; the numbers the tests check."""
    h0, v0 = sim.q[:, H].copy(), sim.volume()
    speed = 0.0
    for _ in range(warm_up):
        sim.step(1e-3)
    before = rss()
    for i in range(n_steps):
        sim.step(1e-3)
        if i % 1000 == 0:
            speed = max(speed, float(np.hypot(sim.prim[:, P_U1], sim.prim[:, P_U2]).max()))
    grown = rss() - before
    result = {
        "steps": sim.steps,
        "time": sim.time,
        "max_speed": max(speed, float(np.hypot(sim.prim[:, P_U1], sim.prim[:, P_U2]).max())),
        "h_identical": bool(np.array_equal(sim.q[:, H], h0)),
        "volume_drift": abs(sim.volume() - v0) / v0,
        "rss_growth_bytes": grown,
    }
    print(f"\nsoak: {result}", file=sys.stderr)
    return result


def test_stepping_does_not_grow_memory():
    r = soak(deposit(), 10_000)
    assert r["max_speed"] == 0.0 and r["h_identical"], r
    assert r["rss_growth_bytes"] < MIB, r


@pytest.mark.slow
def test_deposit_stays_at_rest_for_100000_steps():
    r = soak(deposit(), 100_000)
    assert r["steps"] == 102_000
    assert r["max_speed"] == 0.0 and r["h_identical"], r
    assert r["volume_drift"] <= 1e-14, r
    assert r["rss_growth_bytes"] < MIB, r


def test_memory_per_output_is_the_record_and_nothing_more():
    """400 outputs of a 1,920-cell run: the record holds 48 bytes per cell and output
    (37 MB); the process grows by that, within 25 % + 4 MiB (allocator slack)."""
    sim = deposit()
    n_out = 400
    outputs = np.arange(n_out + 1) * 1e-3
    sim.run(outputs[:2], progress=False)  # warm-up (first record, first allocations)
    before = rss()
    rec = sim.run(outputs[1:], progress=False)
    grown = rss() - before
    per_output = sum(a.nbytes for a in (rec.h[0], rec.velocity[0], rec.hp[0], rec.lam[0]))
    assert per_output == 48 * sim.mesh.n_cell
    expected = per_output * len(rec.times)
    print(
        f"\noutputs: {len(rec.times)} x {sim.mesh.n_cell} cells: RSS +{grown / MIB:.1f} MiB, "
        f"record {expected / MIB:.1f} MiB ({grown / len(rec.times) / 1024:.1f} KiB per output)",
        file=sys.stderr,
    )
    # no leak beyond the record (RSS can grow by less: the allocator reuses freed pages)
    assert grown <= 1.25 * expected + 4 * MIB


def test_writing_results_and_checkpoints_again_and_again_leaks_nothing(tmp_path):
    """60 rounds of the partial result.nc and checkpoint.npz of a 7-output run."""
    p = prepare(write_case(tmp_path / "case"))
    rec = p.sim.run(p.output_times, progress=False)
    assert len(rec.times) == 7
    out = tmp_path / "out"
    out.mkdir()

    def write_both():
        write_result(_dataset(p, 0.0, "incomplete"), out / "result.nc")
        checkpoint.save(checkpoint.capture(p.sim, p.case), out / checkpoint.CHECKPOINT_NAME)

    for _ in range(10):
        write_both()
    before = rss()
    for _ in range(50):
        write_both()
    grown = rss() - before
    print(f"\n50 result + checkpoint writes: RSS +{grown / 1024:.0f} KiB", file=sys.stderr)
    assert grown < 2 * MIB
    assert sorted(p.name for p in out.iterdir()) == ["checkpoint.npz", "result.nc"]
