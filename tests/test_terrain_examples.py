"""The real-terrain examples run end to end from their case files and render (slow: CI)."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest
import rasterio
from pyproj import CRS

from unsgran.case import Case
from unsgran.runner import run

EXAMPLES = Path(__file__).parents[1] / "examples"


@pytest.mark.slow
def test_the_inflow_example_is_fed_through_its_inlet(tmp_path):
    """examples/terrain_inflow.toml: nothing released, the hydrograph's volume enters
    through the 60 m inlet (within 1 %: measured 22,518 of 22,545 m^3), the budget closes."""
    path = EXAMPLES / "terrain_inflow.toml"
    data = tomllib.loads(path.read_text())
    data["mesh"]["file"] = str(tmp_path / "mesh.msh")
    ds = run(
        Case.from_dict(data, base_dir=EXAMPLES, source=str(path)), out_dir=tmp_path / "out", progress=False
    )
    assert ds.attrs["initial_volume_m3"] == 0.0 and abs(ds.attrs["relative_volume_error"]) < 1e-12
    assert ds.attrs["inflow_volume_m3"] == pytest.approx(375.75 * 60.0, rel=0.01)  # the rows' h u dt x 60 m
    assert ds.attrs["at_rest"] == 1 and float(ds["h_max"].max()) > 1.0


@pytest.mark.slow
@pytest.mark.parametrize(("name", "epsg"), [("terrain_jacksboro", 32616), ("terrain_synthetic", 32632)])
def test_example_runs_and_renders(tmp_path, name, epsg):
    path = EXAMPLES / f"{name}.toml"
    data = tomllib.loads(path.read_text())
    data["mesh"]["file"] = str(tmp_path / "mesh.msh")  # build the mesh here, not in meshes/
    data["output"]["animation"] = "gif"
    case = Case.from_dict(data, base_dir=EXAMPLES, source=str(path))
    ds = run(case, out_dir=tmp_path / "out", progress=False)
    assert abs(ds.attrs["relative_volume_error"]) < 1e-12
    assert CRS.from_user_input((tmp_path / "mesh.msh.prj").read_text()) == CRS.from_epsg(epsg)
    out = tmp_path / "out"
    with rasterio.open(out / "rasters" / "peak_thickness.tif") as src:
        assert src.crs.to_epsg() == epsg and src.read(1, masked=True).max() > 1.0
    assert (out / "rasters" / "runout.gpkg").is_file() and (out / "paraview" / "result.pvd").is_file()
    assert len(list((out / "render").glob("flow_t*.png"))) >= 3 and (out / "render" / "flow.gif").is_file()
    assert len(list((out / "render" / "maps").glob("*.png"))) == 5


def _run_at_order(name: str, order: int, tmp_path: Path, end: float):
    path = EXAMPLES / f"{name}.toml"
    data = tomllib.loads(path.read_text())
    data["mesh"]["file"] = str(tmp_path / "mesh.msh")  # both orders on the same mesh
    data["numerics"]["order"] = order
    data["time"]["end"] = end
    data["output"] = {"rasters": False, "vtu": False, "render": False}
    out = tmp_path / f"order{order}"
    return run(Case.from_dict(data, base_dir=EXAMPLES, source=str(path)), out_dir=out, progress=False)


@pytest.mark.slow
@pytest.mark.parametrize(
    ("name", "at_rest"),
    [("terrain_synthetic", (True, True)), ("terrain_workflow_coarse", (True, False))],
)
def test_second_order_example_speed_is_that_of_first_order(tmp_path, name, at_rest):
    """speed_max (any cell, any step) at order 2 within 10 % of order 1's on the same mesh
    (measured: terrain_synthetic 27.7 against 29.2 m/s, terrain_workflow_coarse 32.0 against
    31.6 m/s, where a thin front cell below the release left the first step at 50.9 m/s
    while its head reconstruction put 21 times its thickness at one edge), and whether
    each order comes to rest by 120 s (terrain_synthetic: at 30 and 64 s;
    terrain_workflow_coarse: order 1 at 116 s, order 2 still 0.50 % moving at 120 s, films
    of 1-2 h_dry on slopes steeper than phi_bed)."""
    first, second = (_run_at_order(name, order, tmp_path, 120.0) for order in (1, 2))
    v1, v2 = float(first["speed_max"].max()), float(second["speed_max"].max())
    assert 20.0 < v1 < 40.0, v1
    assert v2 <= 1.1 * v1, (v2, v1)
    assert (first.attrs["at_rest"], second.attrs["at_rest"]) == at_rest


@pytest.mark.slow
@pytest.mark.xfail(
    strict=True,
    reason="a band of 24 cells in the bend (bed 14-17 deg, mu = 0.2) moves at a steady 0.15-0.55 m/s "
    "against the deposit: each has moving neighbours, and the support reaches one ring "
    "(docs/rheology.md, Coulomb vs Voellmy)",
)
def test_the_voellmy_example_comes_to_rest(tmp_path):
    """examples/terrain_synthetic_voellmy.toml at order 1 comes to rest by 300 s (measured:
    at 300 s 430 m^3, 2.7 % of the release, still moves, the same volume as at 200 s)."""
    ds = _run_at_order("terrain_synthetic_voellmy", 1, tmp_path, 300.0)
    assert ds.attrs["at_rest"] == 1, ds.attrs["moving_volume_m3"]
