"""Shared small cases and comparisons of the reliability tests (tests/test_reliability_*.py).

The cases run on a structured 500-cell mesh written with numpy alone (no gmsh), in the
common physics configuration (Coulomb friction, hydrostatic earth pressure, wave
propagation, HLLC) whose kernels are compiled once and cached.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Callable, Iterator
from pathlib import Path

import numba
import numpy as np
import xarray as xr

from unsgran.geometry import structured_rectangle
from unsgran.io.meshfile import write_mesh
from unsgran.solver import Simulation

CASE = """
[mesh]
file = "slope.msh"

[release]
expression = "where((x - 0.25)**2 + (y - 0.2)**2 < 0.1**2, 0.03, 0.0)"
thickness = "vertical"

[material]
phi_bed = 25.0
phi_int = 30.0

[time]
end = {end}
output_interval = {interval}

[output]
checkpoint_interval = {checkpoint}

[boundaries]
east = "open"
"""

#: Attributes that legitimately differ between two runs of the same case.
RUN_SPECIFIC_ATTRS = frozenset({"history", "solver_wall_time_s", "compile_wall_time_s", "total_wall_time_s"})


def write_slope_mesh(path: Path, nx: int = 25, ny: int = 10) -> Path:
    """A 1 m x 0.4 m rectangle on a 35-degree slope descending towards +x, 2 nx ny triangles."""
    tan = math.tan(math.radians(35.0))
    return write_mesh(
        structured_rectangle(nx, ny, 1.0, 0.4, pattern="alternating", z=lambda x, y: -tan * x), path
    )


def write_case(
    folder: Path, end: float = 0.6, interval: float = 0.1, checkpoint: float = 0.0, text: str = CASE
) -> Path:
    """``folder/case.toml`` and its mesh ``folder/slope.msh``; returns the case path."""
    folder.mkdir(parents=True, exist_ok=True)
    if not (folder / "slope.msh").exists():
        write_slope_mesh(folder / "slope.msh")
    path = folder / "case.toml"
    path.write_text(text.format(end=end, interval=interval, checkpoint=checkpoint))
    return path


def assert_same_result(a: xr.Dataset, b: xr.Dataset, ignore_attrs: frozenset = RUN_SPECIFIC_ATTRS) -> None:
    """Every variable bit for bit, and every attribute but the run-specific ones."""
    assert set(a.variables) == set(b.variables)
    for name in b.variables:
        assert a[name].dtype == b[name].dtype, name
        assert np.array_equal(a[name].values, b[name].values), f"{name} differs"
    differ = {k for k in set(a.attrs) | set(b.attrs) if a.attrs.get(k) != b.attrs.get(k)}
    assert differ <= ignore_attrs, {k: (a.attrs.get(k), b.attrs.get(k)) for k in differ - ignore_attrs}


@contextlib.contextmanager
def single_thread() -> Iterator[None]:
    """Run the kernels on one thread (results do not depend on it; see
    test_verification_determinism) so that the tests stay fast on a busy machine."""
    before = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        yield
    finally:
        numba.set_num_threads(before)


def patch_step(monkeypatch, before: Callable[[Simulation, float], None]) -> list[float]:
    """Wrap ``Simulation.step``: ``before(sim, dt_limit)`` runs before every step (fault
    injection). Returns the list that collects the dt of every successful step."""
    original = Simulation.step
    taken: list[float] = []

    def step(self, dt_limit):
        before(self, dt_limit)
        dt = original(self, dt_limit)
        taken.append(dt)
        return dt

    monkeypatch.setattr(Simulation, "step", step)
    return taken
