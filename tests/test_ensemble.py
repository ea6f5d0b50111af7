"""Ensembles (unsgran ensemble): sampling, --vary errors, and sweeps on a 2-worker LocalCluster.

The runs use a 180-triangle structured slope (no gmsh) and the common physics
configuration of the reliability tests (Savage-Hutter, hydrostatic, wave propagation,
HLLC), whose kernels are compiled once and cached.
"""

from __future__ import annotations

import csv
import os
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from reliability_helpers import CASE as SLOPE_CASE
from reliability_helpers import write_slope_mesh

from unsgran.case import Case, schema_markdown
from unsgran.cli import main
from unsgran.ensemble import load_ensemble, run_ensemble
from unsgran.ensemble.execute import is_done
from unsgran.ensemble.members import grid_points, lhs_points
from unsgran.ensemble.spec import ENSEMBLE_SCHEMA, ensemble_spec
from unsgran.errors import CaseError

# The reliability tests' slope case; checkpoint_interval at its default (60 s of wall clock).
CASE = SLOPE_CASE.format(end=0.6, interval=0.2, checkpoint=60.0)
THRESHOLDS = [0.001, 0.01, 0.02]  # [m]: the release is 0.03 m thick
PERCENTILES = [10.0, 50.0, 90.0]


def write_case(folder: Path, extra: str = "") -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    write_slope_mesh(folder / "slope.msh", nx=15, ny=6)
    path = folder / "case.toml"
    path.write_text(CASE + extra)
    return path


# -- sampling ---------------------------------------------------------------------------


def test_a_grid_is_the_full_factorial_product_of_the_values():
    spec = ensemble_spec(None, "c.toml", vary=["material.phi_bed=24:32:9", "material.density=1500,1600"])
    points = grid_points(spec)
    assert len(points) == 18
    assert spec.keys == ("material.phi_bed", "material.density")
    np.testing.assert_allclose(sorted({p[0] for p in points}), np.linspace(24, 32, 9), rtol=0, atol=1e-12)
    assert {p[1] for p in points} == {1500.0, 1600.0}
    assert len(set(points)) == 18  # every combination once
    assert points[0] == (24.0, 1500.0) and points[1] == (24.0, 1600.0)  # the first key varies slowest


def test_latin_hypercube_puts_one_member_in_each_stratum_and_follows_the_seed():
    vary = ["material.phi_bed=20:30", "physics.gravity=9:10"]
    spec = ensemble_spec(None, "c.toml", vary=vary, sample="lhs", members=12, seed=7)
    points = np.array(lhs_points(spec))
    assert points.shape == (12, 2)
    for column, (lo, hi) in zip(points.T, [(20, 30), (9, 10)], strict=True):
        assert ((column >= lo) & (column <= hi)).all()
        strata = np.floor((column - lo) / (hi - lo) * 12).astype(int)
        assert sorted(strata) == list(range(12))  # exactly one member per stratum
    again = np.array(lhs_points(ensemble_spec(None, "c.toml", vary=vary, sample="lhs", members=12, seed=7)))
    np.testing.assert_array_equal(points, again)
    other = np.array(lhs_points(ensemble_spec(None, "c.toml", vary=vary, sample="lhs", members=12, seed=8)))
    assert not np.array_equal(points, other)


def test_the_ensemble_section_is_read_and_options_override_it(tmp_path):
    case = write_case(
        tmp_path,
        '\n[ensemble]\nthresholds = [0.2]\n[ensemble.vary]\n"material.phi_bed" = "20:30:3"\n'
        "physics.gravity = [9.81, 9.0]\n",
    )
    ens = load_ensemble(case)
    assert len(ens.members) == 6 and ens.spec.thresholds == (0.2,)
    assert ens.spec.keys == ("material.phi_bed", "physics.gravity")
    # a member's case is resolved with its values: phi_int stays as given, gravity is set
    m = ens.members[1]
    assert m.case["material"]["phi_bed"] == 20.0 and m.case["physics"]["gravity"] == 9.0
    assert len({m.digest for m in ens.members}) == 6
    ens = load_ensemble(case, vary=["material.phi_bed=22,24"], thresholds=[0.1, 0.3])
    assert len(ens.members) == 4 and ens.spec.thresholds == (0.1, 0.3)
    # unsgran run on an ensemble file says what to do instead
    with pytest.raises(CaseError, match="unsgran ensemble"):
        Case.load(case)


def test_derived_defaults_follow_the_member_values(tmp_path):
    case = write_case(tmp_path)
    case.write_text(case.read_text().replace("phi_int = 30.0\n", ""))
    ens = load_ensemble(case, vary=["material.phi_bed=20,28"])
    assert [m.case["material"]["phi_int"] for m in ens.members] == [20.0, 28.0]


@pytest.mark.parametrize(
    "vary, options, expected",
    [
        (["material.phi_bd=1:2:3"], {}, "[material] has no key 'phi_bd'; its numeric keys are ['phi_bed'"),
        (["phi_bed=1:2:3"], {}, "write SECTION.KEY, e.g. material.phi_bed"),
        (["materials.phi_bed=1:2:3"], {}, "no section [materials]"),
        (["numerics.scheme=1,2"], {}, "'numerics.scheme' is not numeric"),
        (["mesh.file=1,2"], {}, "every member shares one mesh"),
        (["boundaries.east=1,2"], {}, "no section [boundaries]"),
        (["material.phi_bed"], {}, "expected KEY=SPEC, e.g. --vary material.phi_bed=24:32:9"),
        (["material.phi_bed=24:x:3"], {}, "'x' is not a number"),
        (["material.phi_bed=30:24:3"], {}, "LO:HI needs LO < HI"),
        (["material.phi_bed=24:32:1"], {}, "N (the number of values from LO to HI) must be an integer >= 2"),
        (["material.phi_bed=24:32:a"], {}, "must be an integer >= 2"),
        (["material.phi_bed=24,24"], {}, "repeat; give each once"),
        (["material.phi_bed=24:32"], {}, "a grid needs values; give LO:HI:N"),
        (
            ["material.phi_bed=24:32:5"],
            {"sample": "lhs", "members": 4},
            "--sample lhs samples ranges; give LO:HI",
        ),
        (["material.phi_bed=24:32"], {"sample": "lhs"}, "--sample lhs needs the number of members"),
        (["material.phi_bed=24:32:5"], {"members": 4}, "--members applies to --sample lhs"),
        (["numerics.order=1:2"], {"sample": "lhs", "members": 2}, "numerics.order takes integers"),
        (["numerics.order=1,1.5"], {}, "takes integers"),
        ([], {}, "nothing to vary"),
        (["material.phi_bed=24,26"], {"sample": "sobol"}, "[ensemble] sample = 'sobol'; expected one of"),
    ],
)
def test_bad_vary_specs_name_the_key_and_the_fix(vary, options, expected):
    with pytest.raises(CaseError) as err:  # EnsembleError, or the CaseError of a bad [ensemble] key
        ensemble_spec(None, "c.toml", vary=vary, **options)
    assert expected in str(err.value)


def test_bad_input_is_one_line_on_the_command_line(tmp_path, capsys):
    case = write_case(tmp_path)
    assert main(["ensemble", str(case), "--vary", "material.phi_bed=20:95:3", "--dry-run"]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    assert "member 2 (material.phi_bed = 95)" in err and "phi_bed = 95.0" in err and "[0, 90)" in err
    assert str(case) in err  # the file
    case.write_text(case.read_text() + '\n[ensemble]\nvary = { "material.phi_bed" = "20:30" }\n')
    assert main(["ensemble", str(case), "--dry-run"]) == 2
    err = capsys.readouterr().err
    assert f"{case}: [ensemble] vary: material.phi_bed: a grid needs values" in err


def test_the_ensemble_keys_are_documented():
    doc = (Path(__file__).parents[1] / "docs" / "ensembles.md").read_text()
    assert schema_markdown(ENSEMBLE_SCHEMA) in doc, "regenerate the [ensemble] table in docs/ensembles.md"


# -- runs on dask -------------------------------------------------------------------------


def _members_table(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as stream:
        return list(csv.DictReader(stream))


def test_a_sweep_aggregates_what_its_members_wrote_and_a_rerun_does_no_work(tmp_path, capsys):
    case = write_case(tmp_path)
    out = tmp_path / "ens"
    args = ["ensemble", str(case), "--vary", "material.phi_bed=20:30:3", "--vary", "physics.gravity=9.81,7"]
    args += ["--out", str(out), "--workers", "2", "-q", "--thresholds", ",".join(map(str, THRESHOLDS))]
    args += ["--percentiles", ",".join(map(str, PERCENTILES)), "--cell-size", "0.05"]
    assert main(args) == 0
    said = capsys.readouterr().out
    assert "6 members, 6 complete, 0 failed (6 run now, 0 already done)" in said

    ds = xr.open_dataset(out / "ensemble.nc")
    rows = _members_table(out / "members.csv")
    assert [r["status"] for r in rows] == ["complete"] * 6
    members = [xr.open_dataset(out / "members" / r["folder"] / "result.nc") for r in rows]
    # each member is an ordinary, complete run of its own case
    for r, m in zip(rows, members, strict=True):
        assert m.attrs["run_status"] == "complete"
        assert f"phi_bed = {float(r['material.phi_bed'])!r}" in m.attrs["case"]
        assert f"gravity = {float(r['physics.gravity'])!r}" in m.attrs["case"]
        assert float(r["deposit_volume_m3"]) == float(m["volume"].values[-1])
    h_max = np.array([m["h_max"].values for m in members])
    speed_max = np.array([m["speed_max"].values for m in members])
    for i, t in enumerate(THRESHOLDS):
        by_hand = np.array([sum(h[f] > t for h in h_max) / 6 for f in range(h_max.shape[1])])
        np.testing.assert_array_equal(ds["exceedance_probability"].values[i], by_hand)
    assert 0 < ds["exceedance_probability"].values[1].mean() < 1  # some faces reached by some members only
    np.testing.assert_array_equal(ds["h_max_percentile"].values, np.percentile(h_max, PERCENTILES, axis=0))
    np.testing.assert_array_equal(
        ds["speed_max_percentile"].values, np.percentile(speed_max, PERCENTILES, axis=0)
    )
    np.testing.assert_array_equal(ds["material_phi_bed"].values, [20, 20, 25, 25, 30, 30])
    np.testing.assert_array_equal(ds["physics_gravity"].values, [9.81, 7, 9.81, 7, 9.81, 7])
    runout = ds["runout_length"].values
    assert runout[0] > runout[4] > 0  # lower basal friction runs out farther (same gravity)
    np.testing.assert_array_equal(runout, [float(r["runout_length_m"]) for r in rows])
    for name in ("mesh2d_face_nodes", "mesh2d_node_x", "mesh2d_node_y", "mesh2d_face_z"):
        np.testing.assert_array_equal(ds[name].values, members[0][name].values)  # the members' mesh
    assert ds["exceedance_probability"].attrs["mesh"] == "mesh2d"
    rasters = sorted(p.name for p in (out / "rasters").iterdir())
    assert rasters == ["p_exceed_0.001m.tif", "p_exceed_0.01m.tif", "p_exceed_0.02m.tif"]
    # a member is done only with a complete result of exactly its case
    assert is_done(out / "members" / rows[0]["folder"], members[0].attrs["case"])
    assert not is_done(out / "members" / rows[0]["folder"], members[1].attrs["case"])
    for m in members:
        m.close()
    ds.close()

    stamps = {p: p.stat().st_mtime_ns for p in out.glob("members/*/result.nc")}
    assert len(stamps) == 6
    assert main(args) == 0
    assert "6 members, 6 complete, 0 failed (0 run now, 6 already done)" in capsys.readouterr().out
    assert {p: p.stat().st_mtime_ns for p in out.glob("members/*/result.nc")} == stamps
    again = xr.open_dataset(out / "ensemble.nc")
    np.testing.assert_array_equal(again["exceedance_probability"].values[1], h_max_exceeds(h_max, 0.01))
    assert (again["member_attempts"].values == 0).all()
    again.close()


def h_max_exceeds(h_max: np.ndarray, threshold: float) -> np.ndarray:
    return (h_max > threshold).mean(axis=0)


@pytest.fixture
def two_worker_client(monkeypatch):
    """The LocalCluster ``unsgran ensemble`` starts by default, with 2 workers."""
    from unsgran.ensemble.execute import dask_client

    monkeypatch.setenv("NUMBA_NUM_THREADS", "2")  # the workers get 1 all the same
    with dask_client(workers=2) as client:
        yield client


def test_a_failing_member_is_retried_once_and_reported_while_the_others_complete(tmp_path, two_worker_client):
    client = two_worker_client  # one thread and NUMBA_NUM_THREADS=1 per worker
    assert list(client.nthreads().values()) == [1, 1]
    assert set(client.run(os.getenv, "NUMBA_NUM_THREADS").values()) == {"1"}
    case = write_case(tmp_path)
    # g = 1e200 m/s^2 blows the run up at its first step (a NumericalError inside the run)
    ens = load_ensemble(case, vary=["physics.gravity=9.81,1e200,9"], thresholds=THRESHOLDS)
    said: list[str] = []
    result = run_ensemble(
        ens, tmp_path / "ens", scheduler=client.scheduler.address, progress=False, log=said.append
    )
    good, bad, other = result.outcomes
    assert good.status == "complete" and good.attempts == 1 and good.error == ""
    assert other.status == "complete" and other.attempts == 1
    assert bad.status == "failed" and bad.attempts == 2
    assert bad.error.startswith("NumericalError: numerical fault")
    assert [s.split(":")[0] for s in said] == [
        "member 1 (physics.gravity = 1e+200) failed, retrying",
        "member 1 (physics.gravity = 1e+200) failed 2 times",
    ]
    ds = result.dataset
    assert list(ds["member_status"].values) == ["complete", "failed", "complete"]
    assert ds["member_error"].values[1] == bad.error and ds.attrs["members_failed"] == 1
    assert np.isnan(ds["runout_length"].values[1]) and ds["runout_length"].values[0] > 0
    h = [xr.open_dataset(o.folder / "result.nc")["h_max"].values for o in (good, other)]
    np.testing.assert_array_equal(
        ds["exceedance_probability"].values[0], (np.array(h) > THRESHOLDS[0]).mean(0)
    )
    rows = _members_table(tmp_path / "ens" / "members.csv")
    assert rows[1]["status"] == "failed" and rows[1]["error"].startswith("NumericalError")
    assert not (tmp_path / "ens" / "rasters").exists()  # no DEM, no CRS, no cell size: no rasters


def test_an_unreachable_scheduler_is_a_clear_error():
    from unsgran.ensemble.execute import dask_client
    from unsgran.errors import UnsgranError

    with pytest.raises(UnsgranError, match=r"--scheduler tcp://127.0.0.1:1: cannot reach a dask scheduler"):
        with dask_client("tcp://127.0.0.1:1", timeout=1.0):
            pass


@pytest.mark.slow
def test_the_synthetic_terrain_ensemble_example_runs_with_one_command(tmp_path, capsys):
    examples = Path(__file__).parents[1] / "examples"
    text = (examples / "ensemble_synthetic.toml").read_text()
    text = text.replace('"../meshes/terrain_synthetic.msh"', f'"{tmp_path / "mesh.msh"}"')  # built here
    text = text.replace('"../terrain/', f'"{examples.parent / "terrain"}/')
    case = tmp_path / "ensemble_synthetic.toml"
    case.write_text(text)
    out = tmp_path / "out"
    assert main(["ensemble", str(case), "--out", str(out), "--workers", "2", "-q"]) == 0
    assert "10 members, 10 complete, 0 failed" in capsys.readouterr().out
    ds = xr.open_dataset(out / "ensemble.nc")
    p = ds["exceedance_probability"].values
    assert ((p >= 0) & (p <= 1)).all() and (p[0] >= p[1]).all() and (p[1] >= p[2]).all()
    assert (p[0] == 1).any() and ((p[0] > 0) & (p[0] < 1)).any()  # certain near the release, not everywhere
    runout = ds["runout_length"].values.reshape(5, 2)  # phi_bed 18..26 x thickness 3, 5
    assert (np.diff(runout, axis=0) < 0).all()  # more basal friction, shorter runout
    import rasterio

    with rasterio.open(out / "rasters" / "p_exceed_0.5m.tif") as src:
        assert src.crs.to_epsg() == 32632 and src.read(1, masked=True).max() == 1.0
