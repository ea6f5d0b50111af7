"""Optional dependencies (unsgran/_extras.py, pyproject.toml extras): a feature called
without its extra stops with one message that names the extra and the pip command, and
the core install (no extra) imports, registers every command and runs a case.

A missing package is simulated by ``sys.modules[name] = None``: ``import name`` then raises
``ModuleNotFoundError`` as if the package were not installed."""

from __future__ import annotations

import os
import pickle
import subprocess
import sys
import textwrap

import pytest

from unsgran import _extras
from unsgran.cli import main
from unsgran.errors import MissingExtra, UnsgranError


def block(monkeypatch, *modules: str) -> None:
    for module in modules:
        monkeypatch.setitem(sys.modules, module, None)


def test_require_names_the_extra_and_the_pip_command(monkeypatch):
    block(monkeypatch, "rasterio")
    with pytest.raises(MissingExtra) as info:
        _extras.require("numpy", "rasterio", extra="terrain", feature="unsgran export")
    err = info.value
    assert str(err) == (
        "unsgran export needs the 'terrain' extra (rasterio is not installed): "
        "pip install 'unsgran[terrain]' (from a clone: pip install -e '.[terrain]')"
    )
    assert (err.name, err.extra, err.feature) == ("rasterio", "terrain", "unsgran export")
    assert isinstance(err, UnsgranError) and isinstance(err, ImportError)
    again = pickle.loads(pickle.dumps(err))  # as it comes back from a worker process
    assert (str(again), again.name, again.extra) == (str(err), "rasterio", "terrain")
    assert again.feature == err.feature


def test_require_reports_a_package_that_fails_to_import(monkeypatch):
    real = _extras.importlib.import_module

    def broken(name):
        if name == "pyproj":
            raise ImportError("libproj.so.25: cannot open shared object file")
        return real(name)

    monkeypatch.setattr(_extras.importlib, "import_module", broken)
    with pytest.raises(MissingExtra, match=r"pyproj cannot be imported: libproj\.so\.25.*unsgran\[terrain\]"):
        _extras.require_extra("terrain", "unsgran export")


def test_the_extras_table_matches_pyproject():
    import tomllib
    from pathlib import Path

    pyproject = tomllib.loads((Path(__file__).resolve().parents[1] / "pyproject.toml").read_text())
    extras = pyproject["project"]["optional-dependencies"]
    for extra in {e for extras_of in _extras.EXTRAS.values() for e in extras_of} | set(_extras.MODULES):
        assert extra in extras, f"{extra} named in unsgran/_extras.py but not in pyproject.toml"
    core = " ".join(pyproject["project"]["dependencies"]).lower()
    for module in _extras.EXTRAS:
        assert module.lower() not in core, f"{module} is a core dependency but listed as optional"


COMMANDS = [
    (
        ["export", "result.nc"],
        "rasterio",
        "unsgran export needs the 'terrain' extra (rasterio is not installed): "
        "pip install 'unsgran[terrain]'",
    ),
    (
        ["render", "result.nc"],
        "pyvista",
        "unsgran render needs the 'render' extra (pyvista is not installed)",
    ),
    (
        ["paper", "--out", "{tmp}/paper"],
        "matplotlib",
        "unsgran paper (the report's figures) needs the 'paper' extra (matplotlib is not installed): "
        "pip install 'unsgran[paper]'",
    ),
    (["ensemble", "case.toml"], "distributed", "unsgran ensemble needs the 'ensemble' extra"),
    (["analyse", "result.nc"], "shapely", "unsgran analyse needs the 'terrain' extra (shapely"),
]


@pytest.mark.parametrize("argv, missing, expected", COMMANDS)
def test_a_command_without_its_extra_says_what_to_install(
    monkeypatch, capsys, tmp_path, argv, missing, expected
):
    block(monkeypatch, missing)
    assert main([a.format(tmp=tmp_path) for a in argv]) == 2
    captured = capsys.readouterr()
    assert captured.err.strip().startswith("error: " + expected), captured.err
    assert "Traceback" not in captured.err
    assert not (tmp_path / "paper").exists()  # stopped before any run


def test_mesh_dem_without_the_terrain_extra(monkeypatch, capsys, tmp_path):
    block(monkeypatch, "rasterio")
    assert main(["mesh", "--dem", "dem.tif", "-o", str(tmp_path / "site.msh")]) == 1
    err = capsys.readouterr().err
    assert "--dem (meshing real terrain) needs the 'terrain' extra (rasterio is not installed)" in err


def test_export_of_paraview_files_needs_no_extra(monkeypatch, capsys, tmp_path):
    block(monkeypatch, "rasterio", "shapely")
    assert main(["export", str(tmp_path / "missing.nc"), "--no-rasters"]) == 2
    err = capsys.readouterr().err
    assert "extra" not in err and "missing.nc" in err  # past the extras, at the missing file


CASE = """
[mesh]
file = "m.msh"
[terrain]
dem = "dem.tif"
[release]
expression = "0.1"
[material]
phi_bed = 25.0
[time]
end = 1.0
output_interval = 0.5
[output]
render = true
"""


def test_a_case_needing_an_extra_stops_before_any_work(monkeypatch, capsys, tmp_path):
    import unsgran

    case = tmp_path / "case.toml"
    case.write_text(CASE)
    block(monkeypatch, "rasterio")
    assert main(["check", str(case)]) == 2
    err = capsys.readouterr().err
    assert f"error: {case}: [terrain] dem needs the 'terrain' extra (rasterio is not installed)" in err
    with pytest.raises(MissingExtra, match=r"\[terrain\] dem needs the 'terrain' extra"):
        unsgran.run(case, out_dir=tmp_path / "out")
    assert not (tmp_path / "out").exists()
    monkeypatch.delitem(sys.modules, "rasterio")
    block(monkeypatch, "pyvista")
    with pytest.raises(MissingExtra, match=r"\[output\] render needs the 'render' extra \(pyvista"):
        unsgran.run(case, out_dir=tmp_path / "out")


def test_the_cli_turns_any_missing_optional_package_into_the_message(monkeypatch, capsys):
    import unsgran.cli as cli

    def needs_shapely(args):
        raise ModuleNotFoundError("No module named 'shapely'", name="shapely")

    monkeypatch.setattr(cli, "_check", needs_shapely)
    assert main(["check", "case.toml"]) == 2
    assert capsys.readouterr().err.startswith("error: unsgran check needs the 'terrain' extra (shapely")

    def needs_a_bug(args):
        raise ModuleNotFoundError("No module named 'unsgran.nothing'", name="unsgran.nothing")

    monkeypatch.setattr(cli, "_check", needs_a_bug)
    with pytest.raises(ModuleNotFoundError, match="unsgran.nothing"):  # a bug, not an extra
        main(["check", "case.toml"])


# -- the core install ---------------------------------------------------------------------

#: Run in a fresh interpreter where every optional package of unsgran/_extras.py (and
#: xugrid, a test-only package) fails to import, as in a core install.
CORE = """
import sys
for name in {blocked!r}:
    sys.modules[name] = None
"""


def run_core(code: str, tmp_path) -> subprocess.CompletedProcess:
    blocked = sorted(set(_extras.EXTRAS) | {"xugrid"})
    script = CORE.format(blocked=blocked) + textwrap.dedent(code)
    env = {**os.environ, "MPLBACKEND": "Agg"}
    proc = subprocess.run(
        [sys.executable, "-c", script], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=1200
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return proc


def test_the_core_install_registers_every_command(tmp_path):
    proc = run_core(
        """
        import unsgran, unsgran.runner, unsgran.paper.runner, unsgran.io.ugrid, unsgran.io.export_vtu
        from unsgran.cli import main, parser
        parser()
        assert main(["paper", "--out", "p"]) == 2  # the report needs the paper extra
        assert main(["export", "r.nc"]) == 2
        print("commands ok")
        """,
        tmp_path,
    )
    assert "commands ok" in proc.stdout
    assert "pip install 'unsgran[paper]'" in proc.stderr and "pip install 'unsgran[terrain]'" in proc.stderr


@pytest.mark.slow
def test_the_core_install_runs_a_case(tmp_path):
    (tmp_path / "case.toml").write_text(
        textwrap.dedent(
            """
            [mesh]
            file = "slope.msh"
            build = { kind = "rectangle", lx = 1.0, ly = 0.4, size = 0.05, slope_deg = 35.0 }
            [release]
            expression = "where((x - 0.25)**2 + (y - 0.2)**2 < 0.1**2, 0.03, 0.0)"
            [material]
            phi_bed = 25.0
            [time]
            end = 0.2
            output_interval = 0.1
            [output]
            vtu = true
            """
        )
    )
    proc = run_core(
        """
        from unsgran.cli import main
        assert main(["run", "case.toml", "--out", "out", "-q"]) == 0
        import xarray as xr
        with xr.open_dataset("out/result.nc", decode_times=False) as ds:
            print("outputs", ds.sizes["time"])
        """,
        tmp_path,
    )
    assert "outputs 3" in proc.stdout
    assert (tmp_path / "out" / "paraview" / "result.pvd").is_file()
