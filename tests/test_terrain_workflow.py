"""The hazard workflow of docs/terrain.md end to end on the bundled Jacksboro DEM (slow: CI):
a coarse run on the valid-data area, a mesh refined on its footprint, the fine run with
hazard rasters, and `unsgran analyse` comparing the two."""

from __future__ import annotations

import csv
import tomllib
from pathlib import Path

import numpy as np
import pytest

from unsgran.case import Case
from unsgran.cli import main
from unsgran.io.meshfile import read_mesh
from unsgran.mesh import build_mesh
from unsgran.runner import run

EXAMPLES = Path(__file__).parents[1] / "examples"


def _case(name: str, tmp: Path, **build) -> Case:
    path = EXAMPLES / f"{name}.toml"
    data = tomllib.loads(path.read_text())
    data["mesh"]["file"] = str(tmp / f"{name}.msh")  # build the meshes here, not in meshes/
    data["mesh"]["build"].update(build)
    return Case.from_dict(data, base_dir=EXAMPLES, source=str(path))


@pytest.mark.slow
def test_workflow_example_from_a_collared_dem_to_the_analysis_table(tmp_path, capfd):
    coarse = run(_case("terrain_workflow_coarse", tmp_path), out_dir=tmp_path / "coarse", progress=False)
    footprint = str(tmp_path / "coarse" / "result.nc")
    fine = run(
        _case("terrain_workflow", tmp_path, footprint=footprint), out_dir=tmp_path / "fine", progress=False
    )
    for ds in (coarse, fine):
        assert abs(ds.attrs["relative_volume_error"]) < 1e-12
    notes = capfd.readouterr().err
    assert "outline = valid-data" in notes and "where h_max >= 0.1 m, refined to 40 m" in notes
    estimates = [
        int(line.split("estimated ")[1].split()[0].replace(",", ""))
        for line in notes.splitlines()
        if "estimated" in line
    ]
    meshes = [read_mesh(tmp_path / f"{n}.msh") for n in ("terrain_workflow_coarse", "terrain_workflow")]
    for estimate, raw in zip(estimates, meshes, strict=True):
        assert estimate == pytest.approx(len(raw.triangles), rel=0.1)
    # the fine mesh: 40 m triangles where the coarse run went
    fine_mesh = build_mesh(meshes[1])
    wet = fine.h_max.values >= 0.1
    edge = np.sqrt(4 * fine_mesh.cell_area / np.sqrt(3))
    assert np.median(edge[wet]) < 50.0 and np.median(edge) > 100.0
    assert (tmp_path / "fine" / "rasters" / "peak_thickness.tif").is_file()
    out = tmp_path / "analysis"
    args = ["analyse", str(tmp_path / "fine" / "result.nc"), "--compare", footprint, "--out", str(out)]
    assert main(args) == 0
    rows = list(csv.DictReader((out / "analysis.csv").open()))
    assert [r["run"] for r in rows] == ["fine", "coarse"]
    for row in rows:
        # released and kept: no open boundary reached (the CSV has 6 significant digits)
        assert float(row["outflow_volume_m3"]) == 0.0
        assert float(row["deposit_volume_m3"]) == pytest.approx(float(row["release_volume_m3"]), rel=2e-6)
        # the energy line: the centre of mass stops near tan(angle) = tan(phi_bed = 15°)
        assert abs(float(row["com_angle_deg"]) - 15.0) < 1.5
        assert 5.0 < float(row["alpha_deg"]) < float(row["com_angle_deg"])  # the front goes farther
    assert (out / "profile.png").stat().st_size > 10_000
