"""The QGIS provider's command helpers (qgis_plugin/unsgran_qgis/command.py), without QGIS."""

from __future__ import annotations

import sys
import time
import tomllib
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "qgis_plugin"))

from unsgran_qgis.command import (  # noqa: E402
    Completed,
    UnsgranNotFound,
    case_toml,
    executable_command,
    failure_message,
    progress_percent,
    run_case_sections,
    run_command,
)

from unsgran.case import Case  # noqa: E402


def test_executable_from_parameter_setting_environment_or_path(monkeypatch, tmp_path):
    monkeypatch.setenv("UNSGRAN_EXECUTABLE", "/opt/venv/bin/python -m unsgran.cli")
    assert executable_command("/a/unsgran", "/b/unsgran") == ["/a/unsgran"]
    assert executable_command("", "/b/unsgran") == ["/b/unsgran"]
    assert executable_command(None, "") == ["/opt/venv/bin/python", "-m", "unsgran.cli"]
    monkeypatch.delenv("UNSGRAN_EXECUTABLE")
    monkeypatch.setenv("PATH", str(tmp_path))
    with pytest.raises(UnsgranNotFound, match=r"pip install 'unsgran\[terrain\]'"):
        executable_command(None)
    (tmp_path / "unsgran").write_text("#!/bin/sh\n")
    (tmp_path / "unsgran").chmod(0o755)
    assert executable_command(None) == [str(tmp_path / "unsgran")]


def test_progress_percent_of_run_log_lines():
    line = "unsgran: t = 12.5 s of 50 s (25 %), 1840 steps, wall 0:01:02, about 0:03:06 left"
    assert progress_percent(line) == 25.0
    assert progress_percent("unsgran: warning: something") is None


def test_run_case_sections_make_a_valid_case(tmp_path):
    sections = run_case_sections(
        dem="dem.tif",
        release="release.geojson",
        release_thickness=3.0,
        mesh_file="mesh.msh",
        mesh_size=12.0,
        refine_release=8.0,
        phi_bed=24.0,
        reference="2024-03-01T14:30:00Z",
        voellmy_xi=500.0,
        reproject=True,
    )
    text = case_toml(sections)
    case = Case.from_dict(tomllib.loads(text), base_dir=tmp_path, source="qgis.toml")
    assert case["mesh"]["build"] == {
        "kind": "dem",
        "outline": "valid-data",
        "size": 12.0,
        "refine_release": 8.0,
    }
    assert case["material"]["rheology"] == "voellmy" and case["material"]["voellmy_xi"] == 500.0
    assert case["material"]["voellmy_mu"] == pytest.approx(0.4452286853085362)  # tan 24 deg
    assert case["time"]["reference"] == "2024-03-01T14:30:00Z" and case["terrain"]["reproject"] is True
    assert case["boundaries"] == {"outline": "open"} and case["release"]["polygon_thickness"] == 3.0
    plain = tomllib.loads(
        case_toml(
            run_case_sections(dem="d", release="r", release_thickness="depth", mesh_file="m", mesh_size=5.0)
        )
    )
    assert "reference" not in plain["time"] and "reproject" not in plain["terrain"]
    assert plain["release"]["polygon_thickness"] == "depth" and "rheology" not in plain["material"]


def test_failure_message_names_a_missing_command():
    command = ["/venv/bin/unsgran", "analyse", "r.nc", "--out", "d"]
    stderr = (
        "usage: unsgran [-h] ...\n"
        "unsgran: error: argument command: invalid choice: 'analyse' (choose from 'run')"
    )
    message = failure_message("analysepath", command, Completed(2, "", stderr))
    assert message == (
        "this unsgran (/venv/bin/unsgran) has no 'analyse' command: "
        "update unsgran to a version with 'unsgran analyse'"
    )
    other = failure_message(
        "runcase", ["u", "run", "c.toml"], Completed(2, "", "unsgran run: error: [material] phi_bed")
    )
    assert other == "unsgran run failed (exit code 2):\nunsgran run: error: [material] phi_bed"


def test_run_command_streams_stderr_and_cancels(tmp_path):
    script = (
        "import sys\nfor k in range(3):\n"
        "    print(f'line {k} (%d %%)' % (50 * k), file=sys.stderr, flush=True)\nprint('out')\n"
    )
    seen: list[str] = []
    done = run_command([sys.executable, "-c", script], seen.append)
    assert (
        done.returncode == 0
        and done.stdout == "out\n"
        and seen == ["line 0 (0 %)", "line 1 (50 %)", "line 2 (100 %)"]
    )
    start = time.perf_counter()
    slow = run_command(
        [sys.executable, "-c", "import time; time.sleep(60)"], is_canceled=lambda: True, poll=0.05
    )
    assert slow.canceled and slow.returncode != 0 and time.perf_counter() - start < 20
