"""Inflow boundaries: material fed through edges from a hydrograph (unsgran.hydrograph).

- The volume budget initial + inflow = inside + outflow closes to 1e-12 relative at every
  output, on a flat and a sloped channel, at order 1 and 2, with both schemes (measured
  1.9e-16 to 9.7e-16: only summation round-off; the inflow is counted exactly as the cell
  pass adds it), and the volume that entered is the hydrograph's.
- A constant supercritical inflow into a frictionless flat channel that is open at its far
  end reaches the steady state h u = 0.1 m x 2 m/s = 0.2 m^2/s: exactly (to round-off) at
  the inflow edges, where the Riemann flux is the imposed state's own, and within 1e-9
  at the outlet and in the thickness along the channel after 8 s (measured 4e-15 at
  order 1 and 2; at 4 s the outlet flux is still 2 % and 0.8 % short).
- After the hydrograph's last time the edge is a wall: nothing enters or leaves.
- Bad hydrographs and [boundaries] entries are errors naming the file, line, column or key
  and the fix; a relative hydrograph path is the case folder's.
- A run stopped by SIGTERM and resumed from its checkpoint gives the same result bit for
  bit: the hydrograph is read at the state's time, which the checkpoint holds.
"""

from __future__ import annotations

import math
import os
import signal
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from conftest import SCHEMES, G
from reliability_helpers import assert_same_result, patch_step, single_thread, write_case

from unsgran import layout as L
from unsgran.case import Case
from unsgran.errors import CaseError, RunInterrupted
from unsgran.geometry import strip
from unsgran.hydrograph import Hydrograph, read_hydrograph
from unsgran.io import checkpoint
from unsgran.io.checkpoint import CHECKPOINT_NAME
from unsgran.mesh import Mesh, build_mesh
from unsgran.physics.model import Model, SavageHutter
from unsgran.runner import prepare, run
from unsgran.solver import Numerics, Simulation

LENGTH, WIDTH = 4.0, 0.5  # the channel [m]: x in [0, 4], y in [-0.25, 0.25]; west is the inlet


@pytest.fixture(autouse=True, scope="module")
def _one_thread():
    with single_thread():
        yield


def channel(slope_deg: float) -> Mesh:
    """A 4 m x 0.5 m channel of 160 triangles descending towards +x at ``slope_deg``."""
    tan = math.tan(math.radians(slope_deg))
    return build_mesh(strip(LENGTH, WIDTH, 40, 2, z=lambda x, y: -tan * x))


def simulation(
    mesh: Mesh, hydro: Hydrograph, scheme: str, order: int, phi_bed: float, east: str
) -> Simulation:
    material = SavageHutter(phi_bed_deg=phi_bed, phi_int_deg=30.0)
    boundaries = {"west": {"kind": "inflow", "hydrograph": hydro}, "east": east}
    return Simulation(mesh, Model(material, gravity=G), Numerics(scheme=scheme, order=order), boundaries)


#: A pulse: 0.08 m at 2.5 m/s rising to 0.12 m at 3 m/s and back to nothing at 1.5 s.
PULSE = Hydrograph("pulse", np.array([0.0, 0.5, 1.5]), np.array([0.08, 0.12, 0.0]), np.array([2.5, 3.0, 0.0]))


@pytest.mark.parametrize("order", [1, 2])
@pytest.mark.parametrize("scheme", SCHEMES)
@pytest.mark.parametrize("slope", [0.0, 30.0], ids=["flat", "sloped"])
def test_budget_closes_with_inflow(slope, scheme, order):
    """Released + inflow - outflow - inside = 0 to 1e-12 of what entered, at every output;
    on the sloped channel with a release too, friction and the downslope end open."""
    mesh = channel(slope)
    east = "open" if slope > 0 else "wall"
    sim = simulation(mesh, PULSE, scheme, order, phi_bed=20.0 if slope > 0 else 0.0, east=east)
    x = mesh.cell_centroid[:, 0]
    sim.set_state(np.where((x > 1.0) & (x < 1.5), 0.05, 0.0) if slope > 0 else np.zeros(mesh.n_cell))
    v0 = sim.volume()
    rec = sim.run(np.array([0.25, 0.5, 1.0, 1.5, 2.0]))
    volume, inflow, outflow = (np.array(a) for a in (rec.volume, rec.inflow, rec.outflow))
    residual = np.abs(v0 + inflow - outflow - volume).max() / (v0 + inflow[-1])
    assert residual <= 1e-12, f"relative budget residual {residual:.2e}"
    # the pulse entered: supercritical, so the rows' volume to the time discretisation's
    # error (measured +0.34 % at order 1, whose stages sample each step's start; +0.008 %
    # at order 2, the trapezoidal rule of its two stage times)
    prescribed = PULSE.volume_per_width() * WIDTH
    assert inflow[-1] == pytest.approx(prescribed, rel=1e-2 if order == 1 else 1e-3)
    assert inflow[-1] == inflow[-2]  # after the last time (1.5 s) the inlet is a wall
    if slope > 0:
        assert outflow[-1] > 0.0  # and the downslope end was used
    else:
        assert outflow[-1] == 0.0 and volume[-1] == pytest.approx(inflow[-1], rel=1e-12)


@pytest.mark.parametrize("order", [1, 2])
def test_constant_inflow_reaches_the_steady_flux(order):
    """h = 0.1 m at 2 m/s (Froude 2.0) into a frictionless flat channel, open at its end:
    after 8 s the flux is h u = 0.2 m^2/s per metre of edge at the inlet (exactly) and
    the outlet, and the thickness 0.1 m along the channel."""
    hydro = Hydrograph("constant", np.array([0.0, 10.0]), np.array([0.1, 0.1]), np.array([2.0, 2.0]))
    sim = simulation(channel(0.0), hydro, "wave-propagation", order, phi_bed=0.0, east="open")
    sim.run(np.array([8.0]))
    mass = sim.eflux[:, L.F_MASS] / sim.egeo[:, L.E_LEN]
    inlet, outlet = sim.stepper.ranges["inflow"], sim.stepper.ranges["open"]
    np.testing.assert_allclose(-mass[slice(*inlet)], 0.2, rtol=1e-12)
    np.testing.assert_allclose(mass[slice(*outlet)], 0.2, rtol=1e-9)
    np.testing.assert_allclose(sim.q[:, L.H], 0.1, rtol=1e-9)
    assert sim.inflow_volume == pytest.approx(0.2 * WIDTH * 8.0, rel=1e-12)


def test_a_hydrograph_that_starts_later_is_neither_stepped_over_nor_at_rest():
    """Rows from 1 s on, the channel empty until then: the steps do not jump over the start
    (nor over the rising limb: the inlet's rate is that of the fastest row's wave from the
    start), and the run does not stop at rest while the hydrograph has rows to come."""
    hydro = Hydrograph(
        "later",
        np.array([1.0, 1.5, 2.5, 3.0]),
        np.array([0.0, 0.1, 0.1, 0.0]),
        np.array([0.0, 2.0, 2.0, 0.0]),
    )
    sim = simulation(channel(0.0), hydro, "wave-propagation", 2, phi_bed=0.0, east="wall")
    rec = sim.run(np.array([0.5, 1.0, 4.0]), stop_at_rest=True)
    assert rec.times == [0.5, 1.0, 4.0] and rec.inflow[1] == 0.0
    prescribed = hydro.volume_per_width() * WIDTH
    assert rec.inflow[-1] == pytest.approx(prescribed, rel=0.01)
    assert rec.volume[-1] == pytest.approx(rec.inflow[-1], rel=1e-12)


# -- the hydrograph file ----------------------------------------------------------------


def write(tmp_path: Path, text: str, name: str = "hydro.csv") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def test_a_hydrograph_is_read_and_interpolated(tmp_path):
    path = write(tmp_path, "# a test\ntime, thickness, speed, pore_ratio\n0,0.5,4,0.6\n\n10,1.5,6,0.4\n")
    hydro = read_hydrograph(path)
    assert hydro.at(5.0) == pytest.approx((1.0, 5.0, 0.5))
    assert hydro.at(-1.0) == (0.0, 0.0, None) and hydro.at(10.5) == (0.0, 0.0, None)  # a wall outside
    assert read_hydrograph(write(tmp_path, "time,thickness,speed\n0,1,1\n2,1,1\n")).pore_ratio is None


@pytest.mark.parametrize(
    "text, words",
    [
        ("time,thickness\n0,1\n1,1\n", ["no column ['speed']", "line 1"]),
        ("time,thickness,speed,colour\n0,1,1,1\n1,1,1,1\n", ["unknown column(s) ['colour']"]),
        ("time,thickness,speed\n0,1,1\n2,1,1\n1,1,1\n", ["line 4, column time", "increase strictly"]),
        ("time,thickness,speed\n0,1,1\n1,-0.5,1\n", ["line 3, column thickness", "-0.5 is negative"]),
        ("time,thickness,speed\n0,1,-2\n1,1,1\n", ["line 2, column speed", "into the domain"]),
        ("time,thickness,speed\n0,1,1\n1,abc,1\n", ["line 3, column thickness", "'abc' is not"]),
        ("time,thickness,speed\n0,1\n1,1,1\n", ["line 2 has 2 values"]),
        ("time,thickness,speed\n0,1,1\n", ["at least two"]),
        ("time,thickness,speed,pore_ratio\n0,1,1,1.2\n1,1,1,0\n", ["column pore_ratio", "outside [0, 1)"]),
        ("", ["is empty"]),
    ],
    ids=[
        "missing-column",
        "unknown-column",
        "time-backwards",
        "negative-h",
        "negative-speed",
        "text",
        "short-row",
        "one-row",
        "pore-ratio",
        "empty",
    ],
)
def test_bad_hydrographs_name_the_file_line_and_fix(tmp_path, text, words):
    path = write(tmp_path, text)
    with pytest.raises(CaseError) as err:
        read_hydrograph(path, "case.toml: [boundaries] west")
    message = str(err.value)
    assert message.startswith("case.toml: [boundaries] west: hydrograph") and str(path) in message
    for w in words:
        assert w in message, message


def test_a_missing_hydrograph_names_the_path(tmp_path):
    with pytest.raises(CaseError, match="does not exist; fix the path"):
        read_hydrograph(tmp_path / "nowhere.csv")


# -- the case file ----------------------------------------------------------------------


BASE = {
    "mesh": {"file": "m.msh"},
    "release": {"expression": "0"},
    "material": {"phi_bed": 20.0},
    "time": {"end": 1.0, "output_interval": 0.5},
}


def case_with(boundaries: dict) -> Case:
    return Case.from_dict({**BASE, "boundaries": boundaries}, source="c.toml")


def test_an_inflow_boundary_in_a_case():
    case = case_with({"west": {"kind": "inflow", "hydrograph": "h.csv"}, "east": "open"})
    assert case["boundaries"] == {"west": {"kind": "inflow", "hydrograph": "h.csv"}, "east": "open"}
    again = Case.from_dict(__import__("tomllib").loads(case.to_toml()), source="again.toml")
    assert again["boundaries"] == case["boundaries"]


@pytest.mark.parametrize(
    "boundaries, words",
    [
        ({"west": "inflow"}, ["needs ['hydrograph']", 'west = { kind = "inflow", hydrograph = "..." }']),
        ({"west": {"kind": "inflow"}}, ["needs ['hydrograph']"]),
        ({"west": {"kind": "inflow", "hydrograph": "h.csv", "rate": 2}}, ["unknown key(s) ['rate']"]),
        ({"west": {"kind": "inflow", "hydrograph": 3}}, ["hydrograph = 3; expected a file name"]),
        ({"west": {"kind": "sluice"}}, ["kind = 'sluice'", "'wall' or 'open' or 'inflow'"]),
        ({"west": "closed"}, ["west = 'closed'", "'wall' or 'open' or 'inflow'"]),
        ({"west": {"kind": "open", "hydrograph": "h.csv"}}, ["unknown key(s) ['hydrograph']"]),
    ],
    ids=[
        "no-table",
        "no-hydrograph",
        "unknown-key",
        "not-a-path",
        "unknown-kind",
        "unknown-name",
        "open-keys",
    ],
)
def test_bad_boundary_entries_name_the_key_and_fix(boundaries, words):
    with pytest.raises(CaseError) as err:
        case_with(boundaries)
    message = str(err.value)
    assert message.startswith("c.toml: [boundaries] west"), message
    for w in words:
        assert w in message, message


# -- runs from a case file: relative paths, checkpoints ------------------------------------

CASE = """
[mesh]
file = "slope.msh"

[release]
expression = "0"

[material]
phi_bed = 25.0
phi_int = 30.0

[time]
end = {end}
output_interval = {interval}

[output]
checkpoint_interval = {checkpoint}

[boundaries]
west = {{ kind = "inflow", hydrograph = "feed/hydrograph.csv" }}
east = "open"
"""
#: rising for 0.3 s, then falling: a restart that took the wrong time would feed another flux
HYDROGRAPH = "time,thickness,speed\n0,0.01,1.0\n0.3,0.03,2.0\n0.6,0.0,0.5\n"


@pytest.fixture(scope="module")
def fed_case(tmp_path_factory) -> Path:
    """A case fed from the west, nothing released (the mesh of reliability_helpers)."""
    folder = tmp_path_factory.mktemp("fed")
    (folder / "feed").mkdir()
    (folder / "feed" / "hydrograph.csv").write_text(HYDROGRAPH)
    return write_case(folder, checkpoint=0.0, text=CASE)


@pytest.fixture(scope="module")
def fed_reference(fed_case) -> xr.Dataset:
    return run(fed_case, out_dir=fed_case.parent / "reference", progress=False)


def test_a_case_fed_from_a_hydrograph(fed_case, fed_reference, tmp_path, monkeypatch):
    """The path is the case folder's whatever the current folder; result.nc has the budget."""
    ds = fed_reference
    inflow = ds["inflow_volume"].values
    assert inflow[-1] > 0.0 and ds.attrs["inflow_volume_m3"] == inflow[-1]
    budget = ds["volume"].values + ds["outflow_volume"].values - inflow
    assert np.abs(budget).max() <= 1e-12 * inflow[-1]
    assert abs(ds.attrs["relative_volume_error"]) <= 1e-12
    monkeypatch.chdir(tmp_path)  # elsewhere: the hydrograph is still found
    assert prepare(fed_case).sim.stepper.inflow is not None


def test_a_missing_hydrograph_file_is_named_before_the_run(fed_case, tmp_path):
    text = fed_case.read_text().replace("feed/hydrograph.csv", "feed/missing.csv")
    path = tmp_path / "case.toml"
    path.write_text(text.replace('"slope.msh"', f'"{fed_case.parent / "slope.msh"}"'))
    with pytest.raises(CaseError) as err:
        prepare(path)
    message = str(err.value)
    assert (
        "[boundaries] west.hydrograph = 'feed/missing.csv'" in message and "relative to the case" in message
    )


def test_sigterm_then_resume_keeps_the_hydrograph_time(fed_case, fed_reference, tmp_path, monkeypatch):
    """Stopped mid-run and resumed: the same result bit for bit, inflow volume included."""
    out = tmp_path / "out"

    def before(sim, dt_limit):
        if sim.steps + 1 == 20:
            os.kill(os.getpid(), signal.SIGTERM)

    patch_step(monkeypatch, before)
    with pytest.raises(RunInterrupted):
        run(fed_case, out_dir=out, progress=False)
    saved = checkpoint.load(out / CHECKPOINT_NAME)
    assert saved.counters["inflow_volume"] > 0.0 and 0.0 < saved.time < 0.6
    monkeypatch.undo()
    resumed = run(None, out_dir=out, progress=False, resume=True)
    assert_same_result(resumed, fed_reference)
