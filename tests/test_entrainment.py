"""Entrainment of an erodible bed (docs/entrainment.md).

A layer slides down a closed chute strip (wall everywhere) over a bed whose erodible depth
varies from cell to cell (zero in some, small enough to be used up in others). Checked:
flow volume minus entrained volume stays the initial volume to 1e-12; the eroded depth
never exceeds the erodible depth; the shear-threshold law erodes what its formula says;
with no erodible depth the run is bit-identical to one without entrainment; and the
result file carries erosion_depth, entrained_volume and the budget.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from conftest import G, chute_strip, uniform_slope

from unsgran.case import Case
from unsgran.errors import CaseError
from unsgran.layout import HU, HV, H
from unsgran.physics.entrainment import ConstantRate, ShearThreshold
from unsgran.physics.model import Model, SavageHutter
from unsgran.solver import Numerics, Simulation

THETA, PHI = 35.0, 25.0
DENSITY = 1600.0


@pytest.fixture(scope="module")
def chute():
    return chute_strip(4.0, 80, uniform_slope(THETA, 4.0))


def simulation(chute, law) -> Simulation:
    material = SavageHutter(phi_bed_deg=PHI, phi_int_deg=30.0, density=DENSITY)
    sim = Simulation(chute.mesh, Model(material, gravity=G, entrainment=law), Numerics(), {})
    sim.set_state(np.where(chute.s < 1.0, 0.05, 0.0))
    return sim


def erodible(chute) -> np.ndarray:
    """0 on the first metre and in every fifth cell, 2 mm elsewhere beyond 1 m."""
    depth = np.where(chute.s > 1.0, 2e-3, 0.0)
    depth[::5] = 0.0
    return depth


def test_volume_is_conserved_and_erosion_is_bounded(chute):
    sim = simulation(chute, ConstantRate(0.01))
    depth = erodible(chute)
    sim.set_erodible(depth)
    v0 = sim.volume()
    for t in np.arange(0.1, 1.01, 0.1):
        sim.run(np.array([t]))
        entrained = sim.entrained_volume()
        assert abs(sim.volume() - entrained - v0) <= 1e-12 * v0, t
        assert (sim.eroded <= depth).all() and (sim.eroded >= 0.0).all()
    assert entrained > 0.02 * v0  # it did entrain (measured: 4.2 % of the flow volume)
    exhausted = np.count_nonzero((sim.eroded == depth) & (depth > 0))
    assert exhausted > 10, "no cell used up its erodible depth: the cap was not tested"
    assert (sim.eroded[depth == 0.0] == 0.0).all()


def test_shear_threshold_rate_follows_its_formula(chute):
    e_b, tau_c = 50.0, 100.0  # J/kg, Pa
    sim = simulation(chute, ShearThreshold(erosion_energy=e_b, critical_stress=tau_c))
    sim.set_erodible(1.0)  # deep: never used up here
    sim.run(np.array([0.3]))
    eroded0 = sim.eroded.copy()
    dt = sim.step(1.0)
    depth = sim.eroded - eroded0
    # The state the entrainment pass started from: the entrained mass joins at rest, so the
    # momentum is the pass's input (a pass that kept the velocity instead would fail below).
    h_pre = sim.q[:, H] - depth
    m = np.hypot(sim.q[:, HU], sim.q[:, HV])
    moving = (h_pre > 1e-3) & (m > 0)
    u = m[moving] / h_pre[moving]
    gn = G * math.cos(math.radians(THETA))
    tau_b = DENSITY * math.tan(math.radians(PHI)) * h_pre[moving] * gn  # Coulomb [Pa]
    expected = dt * np.maximum(tau_b - tau_c, 0.0) * u / (DENSITY * e_b)
    assert (expected > 0).any() and (expected == 0).any()  # both sides of the threshold
    np.testing.assert_allclose(depth[moving], expected, rtol=1e-12, atol=1e-18)
    assert (depth[h_pre <= 1e-6] == 0.0).all()  # dry cells do not erode


def test_zero_erodible_depth_is_bit_identical_to_no_entrainment(chute):
    times = np.array([0.25, 0.5])
    plain = simulation(chute, None)
    plain.run(times)
    eroding = simulation(chute, ConstantRate(0.01))
    eroding.set_erodible(0.0)
    eroding.run(times)
    assert plain.steps == eroding.steps
    np.testing.assert_array_equal(plain.q, eroding.q)
    np.testing.assert_array_equal(plain.prim, eroding.prim)
    assert eroding.entrained_volume() == 0.0


CASE = """
[mesh]
file = "{mesh}"
build = {{ kind = "rectangle", lx = 1.0, ly = 0.4, size = 0.05, slope_deg = 35.0 }}

[release]
expression = "where((x - 0.25)**2 + (y - 0.2)**2 < 0.1**2, 0.03, 0.0)"

[material]
phi_bed = 25.0
phi_int = 25.0  # given: a resumed run's case lists it in the given order

[time]
end = 0.4
output_interval = 0.2

[boundaries]
east = "open"
{entrainment}
"""


ERODING = '[entrainment]\nerodible_depth = {depth}\nlaw = "constant"\nrate = 0.005'


def write_case(folder: Path, entrainment: str) -> Path:
    """The case in ``folder``; every folder of a test shares the mesh of its parent."""
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "case.toml"
    path.write_text(CASE.format(entrainment=entrainment, mesh=folder.parent / "slope.msh"))
    return path


def run_case(folder: Path, entrainment: str) -> xr.Dataset:
    from unsgran.runner import run

    path = write_case(folder, entrainment)
    return run(path, out_dir=folder / "out", progress=False)


def test_result_file_carries_erosion_and_the_budget(tmp_path):
    ds = run_case(tmp_path / "eroding", ERODING.format(depth=0.002))
    on_disk = xr.open_dataset(tmp_path / "eroding" / "out" / "result.nc", decode_times=False)
    for d in (ds, on_disk):
        assert d["erosion_depth"].dims == ("time", "mesh2d_nFaces")
        assert d["erosion_depth"].attrs["units"] == "m"
        assert float(d["erosion_depth"].max()) <= np.float32(0.002)  # float32 in result.nc
        assert d["entrained_volume"].dims == ("time",)
    entrained = float(ds["entrained_volume"][-1])
    assert entrained > 0 and ds.attrs["entrained_volume_m3"] == entrained
    assert abs(ds.attrs["relative_volume_error"]) < 1e-12
    plain = run_case(tmp_path / "plain", "")
    assert "erosion_depth" not in plain and "entrained_volume_m3" not in plain.attrs
    zero = run_case(tmp_path / "zero", ERODING.format(depth=0.0))
    np.testing.assert_array_equal(zero["h"].values, plain["h"].values)
    np.testing.assert_array_equal(zero["speed"].values, plain["speed"].values)


BASE = {
    "mesh": {"file": "m.msh"},
    "release": {"expression": "0.01"},
    "material": {"phi_bed": 20.0},
    "time": {"end": 1.0, "output_interval": 1.0},
}


def case(**entrainment) -> Case:
    return Case.from_dict({**BASE, "entrainment": entrainment}, source="c.toml")


def test_entrainment_errors_name_the_keys():
    with pytest.raises(CaseError, match=r"c.toml.*law = 'magic'.*constant.*shear-threshold"):
        case(erodible_depth=1.0, law="magic")
    with pytest.raises(CaseError, match=r"c.toml.*'constant' needs \['rate'\]"):
        case(erodible_depth=1.0, law="constant")
    with pytest.raises(CaseError, match=r"c.toml.*'shear-threshold' needs \['erosion_energy'\]"):
        case(erodible_depth=1.0, law="shear-threshold", critical_stress=10.0)
    with pytest.raises(CaseError, match=r"c.toml.*\['rate'\] do not apply to law = 'shear-threshold'"):
        case(erodible_depth=1.0, law="shear-threshold", erosion_energy=10.0, rate=0.1)
    with pytest.raises(CaseError, match=r"c.toml.*'law' and 'erodible_depth' go together"):
        case(erodible_depth=1.0)
    with pytest.raises(CaseError, match=r"c.toml.*erodible_depth = -1.0"):
        case(erodible_depth=-1.0, law="constant", rate=0.1)


def test_erodible_depth_from_a_raster(tmp_path):
    from unsgran.io.export_raster import write_ascii_grid
    from unsgran.terrain.raster import Raster

    x = -0.1 + 0.05 * (np.arange(26) + 0.5)  # cell centres over the 1 m x 0.4 m rectangle
    values = np.tile(np.where(x > 0.4, 0.002, 0.0), (14, 1))
    raster = Raster(values, x0=-0.1, y0=0.6, dx=0.05, dy=0.05, nodata=None, crs_wkt=None, source="e")
    write_ascii_grid(tmp_path / "erodible.asc", raster, fmt="%.6f")
    ds = run_case(tmp_path / "raster", ERODING.format(depth=f'"{tmp_path / "erodible.asc"}"'))
    eroded = ds["erosion_depth"].isel(time=-1).values
    face_x = ds["mesh2d_face_x"].values
    assert eroded.max() > 0 and eroded.max() <= np.float32(0.002)  # float32 in result.nc
    assert (eroded[face_x < 0.35] == 0.0).all()  # not erodible there, though the flow passed
    assert ds["h_max"].values[face_x < 0.35].max() > 0.01


def test_interrupted_run_resumes_bit_identically(tmp_path, monkeypatch):
    """The eroded depth is in the checkpoint: a resumed eroding run is the same run."""
    import os
    import signal

    from reliability_helpers import RUN_SPECIFIC_ATTRS, assert_same_result, patch_step

    from unsgran.errors import RunInterrupted
    from unsgran.runner import run

    reference = run_case(tmp_path / "reference", ERODING.format(depth=0.002))
    case = write_case(tmp_path / "stopped", ERODING.format(depth=0.002))
    out = case.parent / "out"

    def before(sim, dt_limit):
        if sim.steps + 1 == 15:
            os.kill(os.getpid(), signal.SIGTERM)

    patch_step(monkeypatch, before)
    with pytest.raises(RunInterrupted):
        run(case, out_dir=out, progress=False)
    monkeypatch.undo()
    resumed = run(None, out_dir=out, progress=False, resume=True)
    assert float(resumed["entrained_volume"][-1]) > 0
    assert_same_result(resumed, reference, ignore_attrs=RUN_SPECIFIC_ATTRS | {"case_file"})
