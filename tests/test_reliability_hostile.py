"""Hostile input and concurrent use, through the command line: no traceback, no hang,
nothing lost.

A battery of bad inputs and faults, one table per class (docs/errors.md lists every
message). Each trial runs ``unsgran`` in a subprocess (unless it injects a fault that
only a patched process can make) and checks: the exit code, exactly one line on stderr
naming the culprit, no traceback, nothing written outside the run's ``--out`` folder, and
earlier outputs left intact. tests/hostile_trials.py tries more variants of classes 3, 4,
5 and 7 and prints how many each class handles.
"""

from __future__ import annotations

import errno
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from reliability_helpers import CASE, single_thread, write_case, write_slope_mesh

from unsgran.case import Case
from unsgran.errors import CaseError, CheckpointError, NumericalError
from unsgran.geometry.limits import DEFAULT_MAX_ELEMENTS, check_build, estimate_cells
from unsgran.io import checkpoint
from unsgran.io.checkpoint import CHECKPOINT_NAME
from unsgran.io.checkpoint_checks import check_against_run
from unsgran.io.lock import LOCK_NAME
from unsgran.terrain.raster import read_raster

RELEASE = 'expression = "where((x - 0.25)**2 + (y - 0.2)**2 < 0.1**2, 0.03, 0.0)"'
ENV = {**os.environ, "NUMBA_NUM_THREADS": "1"}


def unsgran(*args, cwd: Path | None = None, timeout: float = 120.0) -> subprocess.CompletedProcess:
    """``unsgran ARGS`` in a subprocess, as a user runs it; fails the test if it hangs."""
    command = [sys.executable, "-c", "import sys; from unsgran.cli import main; sys.exit(main())"]
    return subprocess.run(
        [*command, *map(str, args)], env=ENV, cwd=cwd, capture_output=True, text=True, timeout=timeout
    )


def one_line_error(proc: subprocess.CompletedProcess, words=(), code: int = 2) -> str:
    """The exit code is ``code`` and stderr is one line without a traceback naming ``words``."""
    err = proc.stderr
    lines = [line for line in err.splitlines() if line.strip()]
    assert proc.returncode == code, (proc.returncode, err)
    assert "Traceback" not in err and len(lines) == 1, err
    for word in words:
        assert word in err, (word, err)
    return err


def snapshot(root: Path, skip: Path | None = None) -> dict[str, tuple[int, int]]:
    """Every file below ``root`` (except below ``skip``) with its size and mtime."""
    out = {}
    for path in root.rglob("*"):
        if skip is not None and (path == skip or skip in path.parents):
            continue
        st_ = path.stat()
        out[str(path)] = (st_.st_size, st_.st_mtime_ns) if path.is_file() else (-1, 0)
    return out


def edited(old: str, new: str, text: str = CASE) -> str:
    assert old in text, old
    return text.replace(old, new)


def braces(text: str) -> str:
    """Escape the braces of an inline table for write_case, which formats the text."""
    return text.replace("{", "{{").replace("}", "}}")


@pytest.fixture(autouse=True, scope="module")
def _one_thread():
    with single_thread():
        yield


# -- 1. two runs into one --out ---------------------------------------------------------------


def wait_for(condition, timeout: float = 120.0, proc: subprocess.Popen | None = None) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < deadline, "timed out"
        assert proc is None or proc.poll() is None, "the process ended too early"
        time.sleep(0.02)


def start_run(case: Path, out: Path) -> subprocess.Popen:
    command = [sys.executable, "-c", "import sys; from unsgran.cli import main; sys.exit(main())"]
    return subprocess.Popen(
        [*command, "run", str(case), "--out", str(out), "-q"], env=ENV, stderr=subprocess.PIPE, text=True
    )


def lock_held(out: Path) -> bool:
    path = out / LOCK_NAME
    return path.exists() and path.stat().st_size > 0


def test_a_second_run_into_the_same_out_is_refused(tmp_path):
    """Run A holds --out; run B, started while A runs, is refused naming the folder and A's
    PID, and A finishes undisturbed with a complete result."""
    case = write_case(tmp_path / "case", end=3.0, interval=0.1, checkpoint=0.0)
    out = tmp_path / "out"
    a = start_run(case, out)
    try:
        wait_for(lambda: lock_held(out), proc=a)
        b = unsgran("run", case, "--out", out, "-q")
        one_line_error(b, [f"--out {out}", "in use by another unsgran run", f"PID {a.pid}"])
        assert a.poll() is None, "B was refused after A ended: the test proves nothing; make A longer"
        _, err_a = a.communicate(timeout=300)
    finally:
        if a.poll() is None:
            a.kill()
    assert a.returncode == 0, err_a
    with xr.open_dataset(out / "result.nc") as ds:
        assert ds.attrs["run_status"] == "complete" and ds.sizes["time"] == 31
    assert (out / LOCK_NAME).stat().st_size == 0  # released


def test_a_crashed_run_leaves_a_stale_lock_that_is_taken_over(tmp_path):
    """kill -9 while holding --out: the next run takes the folder over, saying so."""
    case = write_case(tmp_path / "case", end=3.0, interval=0.1, checkpoint=0.0)
    out = tmp_path / "out"
    a = start_run(case, out)
    try:
        wait_for(lambda: lock_held(out), proc=a)
    finally:
        a.kill()
        a.wait()
    assert lock_held(out)  # the crash left its PID behind
    write_case(tmp_path / "case", end=0.2, interval=0.1)
    b = unsgran("run", case, "--out", out, "-q")
    assert b.returncode == 0, b.stderr
    assert f"held by PID {a.pid}" in b.stderr and "taking it over" in b.stderr, b.stderr


# -- 8. signals ----------------------------------------------------------------------------------


def test_a_second_sigterm_exits_143_and_says_how_to_resume(tmp_path):
    folder = tmp_path / "case"
    folder.mkdir()
    write_slope_mesh(folder / "slope.msh", nx=80, ny=30)
    case = folder / "case.toml"
    case.write_text(CASE.format(end=3.0, interval=0.1, checkpoint=0))
    out = tmp_path / "out"
    a = start_run(case, out)
    try:
        wait_for(lambda: (out / CHECKPOINT_NAME).exists(), proc=a)
        a.send_signal(signal.SIGTERM)
        a.send_signal(signal.SIGTERM)
        _, err = a.communicate(timeout=120)
    finally:
        if a.poll() is None:
            a.kill()
    assert a.returncode == 143, err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    assert "SIGTERM" in err and f"unsgran run --resume {out}" in err, err
    done = unsgran("run", "--resume", out, "-q", timeout=300)
    assert done.returncode == 0, done.stderr


def test_a_second_signal_mid_step_stops_at_once_with_the_resume_hint(tmp_path, monkeypatch, capsys):
    """In-process, so that the second SIGTERM surely lands inside a step (after the first
    outputs and their checkpoints): exit 143, one line, the resume command."""
    from unsgran.cli import main
    from unsgran.solver import Simulation

    case = write_case(tmp_path / "case", checkpoint=0.0)
    out = tmp_path / "out"
    original = Simulation.step

    def step(self, dt_limit):
        if self.steps + 1 == 30:
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(0.01)
            os.kill(os.getpid(), signal.SIGTERM)
        return original(self, dt_limit)

    monkeypatch.setattr(Simulation, "step", step)
    assert main(["run", str(case), "--out", str(out), "-q"]) == 143
    err = capsys.readouterr().err
    assert "Traceback" not in err and err.count("\n") == 1, err
    assert "stopped at once by a second SIGTERM" in err and f"unsgran run --resume {out}" in err, err
    monkeypatch.undo()
    assert main(["run", "--resume", str(out), "-q"]) == 0


# -- 2. checkpoints are validated --------------------------------------------------------------


@pytest.fixture(scope="module")
def interrupted(tmp_path_factory) -> Path:
    """An --out folder with the checkpoint and result.nc of a run stopped by SIGTERM."""
    from unsgran.errors import RunInterrupted
    from unsgran.runner import run
    from unsgran.solver import Simulation

    root = tmp_path_factory.mktemp("interrupted")
    case = write_case(root / "case", checkpoint=0.0)
    original = Simulation.step

    def step(self, dt_limit):
        if self.steps + 1 == 30:
            os.kill(os.getpid(), signal.SIGTERM)
        return original(self, dt_limit)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(Simulation, "step", step)
        with pytest.raises(RunInterrupted):
            run(case, out_dir=root / "out", progress=False)
    return root / "out"


def tampered(source: Path, target: Path, **changes) -> Path:
    """A copy of the --out folder ``source`` whose checkpoint has ``changes`` (npz member ->
    new value; None removes the member)."""
    target.mkdir(parents=True)
    for name in ("result.nc", CHECKPOINT_NAME):
        (target / name).write_bytes((source / name).read_bytes())
    with np.load(target / CHECKPOINT_NAME, allow_pickle=False) as data:
        members = {k: data[k] for k in data}
    for key, value in changes.items():
        if value is None:
            members.pop(key)
        else:
            members[key] = value if not callable(value) else value(members[key])
    with open(target / CHECKPOINT_NAME, "wb") as stream:
        np.savez(stream, **members)
    return target


ELSEWHERE_CASE = 'file = "WHERE/evil.msh"\nbuild = { kind = "rectangle", lx = 1.0, ly = 0.4, size = 0.1 }'

CHECKPOINT_TRIALS = {
    "next_output-negative": ({"counter.next_output": np.array(-5)}, ["counter.next_output", ">= 0"]),
    "next_output-huge": ({"counter.next_output": np.array(10**9)}, ["counter.next_output"]),
    "time-nan": ({"counter.time": np.array(np.nan)}, ["counter.time", "finite"]),
    "time-after-end": ({"counter.time": np.array(1e6)}, ["counter.time"]),
    "steps-float": ({"counter.steps": np.array(2.5)}, ["counter.steps", "integer"]),
    "q-as-integers": ({"array.q": lambda q: q.astype(np.int64)}, ["array.q", "float64"]),
    "q-nan": ({"array.q": lambda q: np.where(q == q.max(), np.nan, q)}, ["array.q", "NaN"]),
    "q-negative-h": ({"array.q": lambda q: q - np.eye(len(q), 4)[:, [0, 1, 2, 3]]}, ["array.q", "negative"]),
    "q-wrong-shape": ({"array.q": lambda q: q[:-7]}, ["array.q", "rows"]),
    "speed_max-missing": ({"array.speed_max": None}, ["array.speed_max", "missing"]),
    "record-times-shuffled": ({"record.times": lambda t: t[::-1].copy()}, ["record.times"]),
    "record-h-short": ({"record.h": lambda h: h[:-1]}, ["record.h"]),
    "base_dir-relative": ({"base_dir": np.array("../../elsewhere")}, ["base_dir", "absolute"]),
    "digest-garbage": ({"mesh_digest": np.array("0" * 10)}, ["mesh_digest"]),
}


@pytest.mark.parametrize("name", sorted(CHECKPOINT_TRIALS))
def test_a_tampered_checkpoint_is_refused_naming_the_field(interrupted, tmp_path, name):
    changes, words = CHECKPOINT_TRIALS[name]
    out = tampered(interrupted, tmp_path / "out", **changes)
    before = snapshot(tmp_path)
    proc = unsgran("run", "--resume", out, "-q")
    one_line_error(proc, ["checkpoint", *words])
    after = snapshot(tmp_path)
    assert {k: v for k, v in after.items() if not k.endswith(LOCK_NAME)} == before  # nothing changed


def test_a_checkpoint_whose_case_builds_a_mesh_elsewhere_writes_nothing(interrupted, tmp_path):
    elsewhere = tmp_path / "elsewhere"
    with np.load(interrupted / CHECKPOINT_NAME) as data:
        toml = str(data["case_toml"])
    toml = edited('file = "slope.msh"', ELSEWHERE_CASE.replace("WHERE", str(elsewhere)), toml)
    out = tampered(interrupted, tmp_path / "out", case_toml=np.array(toml))
    proc = unsgran("run", "--resume", out, "-q")
    one_line_error(proc, ["evil.msh", "a resumed run builds no mesh"])
    assert not elsewhere.exists()


def test_a_checkpoint_whose_case_asks_for_a_huge_raster_is_refused_before_running(interrupted, tmp_path):
    with np.load(interrupted / CHECKPOINT_NAME) as data:
        toml = str(data["case_toml"])
    toml = edited("rasters = false", "rasters = true\nraster_cell_size = 1e-07", toml)
    out = tampered(interrupted, tmp_path / "out", case_toml=np.array(toml))
    before = (out / "result.nc").read_bytes()
    one_line_error(unsgran("run", "--resume", out, "-q"), ["raster_cell_size = 1e-07", "larger cell size"])
    assert (out / "result.nc").read_bytes() == before and (out / CHECKPOINT_NAME).is_file()


# Hypothesis: any value in any checkpoint field is either accepted (and then in range)
# or refused with a CheckpointError naming that field -- never another exception.
FIELD_VALUES = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True).map(np.array),
    st.integers(-(2**62), 2**62).map(np.array),
    st.text(max_size=20).map(np.array),
    st.lists(st.floats(-1e3, 1e3), max_size=5).map(np.array),
)
FIELDS = st.sampled_from(
    [
        "counter.time",
        "counter.steps",
        "counter.next_output",
        "counter.outflow_volume",
        "counter.wall_time",
        "counter.retried_steps",
        "counter.drain_events",
        "array.h_max",
        "array.speed_max",
        "record.times",
        "record.volume",
        "base_dir",
        "mesh_digest",
    ]
)


@pytest.fixture(scope="module")
def prepared(interrupted):
    from unsgran.runner import prepare

    return prepare(Case.load(interrupted.parent / "case" / "case.toml"))


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(field=FIELDS, value=FIELD_VALUES)
def test_checkpoint_fields_property(interrupted, prepared, tmp_path_factory, field, value):
    path = tmp_path_factory.mktemp("ckpt") / CHECKPOINT_NAME
    with np.load(interrupted / CHECKPOINT_NAME, allow_pickle=False) as data:
        members = {k: data[k] for k in data}
    members[field] = value
    with open(path, "wb") as stream:
        np.savez(stream, **members)
    try:
        saved = checkpoint.load(path)
        check_against_run(saved, prepared.sim, prepared.output_times, str(path))
    except CheckpointError as err:
        assert field in str(err) or "another mesh" in str(err), (field, value, str(err))
        return
    # accepted: the value is one the writer could have written
    counters = {k: v for k, v in saved.counters.items()}
    assert all(math.isfinite(v) for v in counters.values())
    assert 0 <= counters["time"] <= prepared.output_times[-1]
    assert 0 <= saved.next_output < len(prepared.output_times)


# -- 3. [mesh] build parameters --------------------------------------------------------------

BUILD_TRIALS = {
    "size-tiny": (
        '{ kind = "rectangle", lx = 1.0, ly = 0.4, size = 1e-5 }',
        ["would have about", "GB", "max_elements in [mesh] build"],
    ),
    "lx-nan": ('{ kind = "rectangle", lx = nan, ly = 0.4, size = 0.1 }', ["lx = nan", "finite"]),
    "size-inf": ('{ kind = "rectangle", lx = 1.0, ly = 0.4, size = inf }', ["size = inf", "finite"]),
    "size-zero": ('{ kind = "rectangle", lx = 1.0, ly = 0.4, size = 0.0 }', ["size = 0.0"]),
    "lx-1e300": ('{ kind = "rectangle", lx = 1e300, ly = 0.4, size = 0.1 }', ["lx = 1e+300"]),
    "slope-90": (
        '{ kind = "rectangle", lx = 1.0, ly = 0.4, size = 0.1, slope_deg = 90 }',
        ["slope_deg = 90", "[0, 90)"],
    ),
    "slope-nan": (
        '{ kind = "rectangle", lx = 1.0, ly = 0.4, size = 0.1, slope_deg = nan }',
        ["slope_deg = nan"],
    ),
    "x0-inf": ('{ kind = "rectangle", lx = 1.0, ly = 0.4, size = 0.1, x0 = -inf }', ["x0 = -inf"]),
    "flume-size-nan": ('{ kind = "flume", size = nan }', ["size = nan"]),
    "flume-size-tiny": ('{ kind = "flume", size = 1e-6 }', ["would have about"]),
    "plane-size-inf": ('{ kind = "plane", size = inf }', ["size = inf"]),
    "over-own-limit": (
        '{ kind = "rectangle", lx = 1.0, ly = 0.4, size = 0.05, max_elements = 100 }',
        ["max_elements = 100"],
    ),
}


@pytest.mark.parametrize("command", ["check", "run"])
@pytest.mark.parametrize("name", sorted(BUILD_TRIALS))
def test_bad_mesh_build_is_refused_before_gmsh(tmp_path, name, command):
    build, words = BUILD_TRIALS[name]
    case = write_case(
        tmp_path / "case", text=edited('file = "slope.msh"', braces(f'file = "built.msh"\nbuild = {build}'))
    )
    before = snapshot(tmp_path)
    args = ("check", case) if command == "check" else ("run", case, "--out", tmp_path / "out", "-q")
    started = time.monotonic()
    one_line_error(unsgran(*args, timeout=60), [str(case), "[mesh] build", *words])
    assert time.monotonic() - started < 30  # no meshing happened
    assert not (tmp_path / "case" / "built.msh").exists()
    assert {k: v for k, v in snapshot(tmp_path, skip=tmp_path / "out").items()} == before


def test_raising_max_elements_lets_the_mesh_be_built(tmp_path):
    build = '{ kind = "rectangle", lx = 1.0, ly = 0.4, size = 0.05, max_elements = 1000 }'
    case = write_case(
        tmp_path, text=edited('file = "slope.msh"', braces(f'file = "built.msh"\nbuild = {build}'))
    )
    proc = unsgran("check", case)
    assert proc.returncode == 0 and (tmp_path / "built.msh").is_file(), proc.stderr


def test_one_default_limit_for_every_mesh_kind():
    from unsgran.geometry import limits, sizing

    assert limits.DEFAULT_MAX_ELEMENTS == sizing.DEFAULT_MAX_ELEMENTS


def test_unsgran_mesh_checks_its_numbers(tmp_path):
    proc = unsgran("mesh", "rectangle", "--lx", "1", "--ly", "nan", "--size", "0.1", "-o", tmp_path / "m.msh")
    one_line_error(proc, ["ly = nan"], code=1)
    proc = unsgran("mesh", "rectangle", "--lx", "1", "--ly", "1", "--size", "1e-5", "-o", tmp_path / "m.msh")
    one_line_error(proc, ["would have about", "--max-elements"], code=1)
    assert not (tmp_path / "m.msh").exists()


BUILD_NUMBERS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True), st.floats(1e-9, 1e9), st.integers(-10, 10**12)
)


@settings(max_examples=300, deadline=None)
@given(
    kind=st.sampled_from(["rectangle", "flume", "plane"]),
    build=st.dictionaries(
        st.sampled_from(["lx", "ly", "size", "x0", "y0", "slope_deg", "max_elements"]), BUILD_NUMBERS
    ),
)
def test_build_parameters_property(kind, build):
    """Whatever numbers a build gets, what passes the check is finite and in range, and
    small enough to mesh."""
    try:
        check_build(kind, build, "case.toml: [mesh] build")
    except CaseError as err:
        assert str(err).startswith("case.toml: [mesh] build: ")
        return
    for key, value in build.items():
        assert math.isfinite(value), (key, value)
        if key in ("lx", "ly", "size"):
            assert value > 0
    cells = estimate_cells(kind, build)
    assert cells is None or cells <= build.get("max_elements", DEFAULT_MAX_ELEMENTS)


# -- 4. readers and exporters ------------------------------------------------------------------

GOOD_HEADER = {"ncols": "4", "nrows": "3", "xllcorner": "-1.0", "yllcorner": "-1.0", "cellsize": "1.0"}
HEADER_TRIALS = {
    "ncols-abc": ({"ncols": "abc"}, ["ncols = 'abc'", "not a number"]),
    "nrows-nan": ({"nrows": "nan"}, ["nrows = nan", "whole number"]),
    "nrows-fraction": ({"nrows": "2.5"}, ["nrows = 2.5"]),
    "nrows-huge": ({"nrows": "1e12"}, ["cells, more than"]),
    "cellsize-0": ({"cellsize": "0"}, ["cellsize = 0", "> 0"]),
    "cellsize-nan": ({"cellsize": "nan"}, ["cellsize = nan"]),
    "cellsize-negative": ({"cellsize": "-2"}, ["cellsize = -2"]),
    "no-yllcorner": ({"yllcorner": None}, ["missing yllcorner/yllcenter"]),
    "xllcorner-inf": ({"xllcorner": "inf"}, ["xllcorner = inf"]),
}


def write_header_grid(path: Path, header: dict[str, str | None]) -> Path:
    lines = [f"{k} {v}" for k, v in header.items() if v is not None]
    rows = "\n".join(" ".join("0.5" for _ in range(4)) for _ in range(3))
    path.write_text("\n".join(lines) + "\n" + rows + "\n")
    return path


@pytest.mark.parametrize("name", sorted(HEADER_TRIALS))
def test_broken_raster_headers_are_blamed_on_the_raster(tmp_path, name):
    change, words = HEADER_TRIALS[name]
    write_header_grid(tmp_path / "dem.asc", {**GOOD_HEADER, **change})
    case = write_case(tmp_path, text=edited("[release]", '[terrain]\ndem = "dem.asc"\n\n[release]'))
    one_line_error(unsgran("check", case), [str(tmp_path / "dem.asc"), "ESRI ASCII header", *words])


def test_a_binary_raster_and_a_binary_case_file(tmp_path):
    (tmp_path / "dem.asc").write_bytes(b"ncols 4\n\xff\xfe\x00garbage\x89PNG")
    case = write_case(tmp_path, text=edited("[release]", '[terrain]\ndem = "dem.asc"\n\n[release]'))
    one_line_error(unsgran("check", case), ["dem.asc", "not an ESRI ASCII grid"])
    (tmp_path / "latin1.toml").write_bytes(
        CASE.format(end=1, interval=0.5, checkpoint=0).encode() + b"# caf\xe9\n"
    )
    one_line_error(unsgran("check", tmp_path / "latin1.toml"), ["latin1.toml", "not UTF-8", "UTF-8"])
    one_line_error(unsgran("check", tmp_path), ["is a folder"])


HEADER_TEXT = st.one_of(
    st.sampled_from(["nan", "inf", "-inf", "0", "-1", "1e308", "abc", "", "1e-300", "3", "2.5"]),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.integers(-5, 10**13).map(str),
)


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(header=st.fixed_dictionaries({k: st.one_of(st.none(), HEADER_TEXT) for k in GOOD_HEADER}))
def test_raster_header_property(tmp_path_factory, header):
    """Any header: a Raster with a sane geometry, or a CaseError naming the file."""
    path = write_header_grid(
        tmp_path_factory.mktemp("grid") / "g.asc", {k: v if v != "" else None for k, v in header.items()}
    )
    try:
        raster = read_raster(path)
    except CaseError as err:
        assert str(path) in str(err)
        return
    assert raster.shape == (3, 4) and raster.dx > 0 and math.isfinite(raster.dx)
    assert all(math.isfinite(v) for v in raster.bounds)


@pytest.fixture(scope="module")
def result_file(interrupted) -> Path:
    """A small finished run's result.nc (read only)."""
    from unsgran.runner import run

    case = interrupted.parent / "case" / "case.toml"
    out = interrupted.parent / "done"
    run(case, out_dir=out, progress=False)
    return out / "result.nc"


@pytest.mark.parametrize(
    ("option", "value", "words"),
    [
        ("--cell-size", "0", ["--cell-size", "finite size > 0"]),
        ("--cell-size", "nan", ["--cell-size", "finite size > 0"]),
        ("--cell-size", "-1", ["--cell-size"]),
        ("--cell-size", "1e-7", ["--cell-size", "GB of memory", "larger cell size"]),
        ("--cell-size", "1e-300", ["--cell-size", "larger cell size"]),
        ("--threshold", "nan", ["--threshold", "> 0"]),
        ("--threshold", "-1", ["--threshold", "> 0"]),
    ],
)
def test_export_options_are_checked_before_allocating(result_file, tmp_path, option, value, words):
    proc = unsgran("export", result_file, "--out", tmp_path / "exp", option, value, "--no-vtu", timeout=60)
    one_line_error(proc, words)
    assert not (tmp_path / "exp").exists() or not any((tmp_path / "exp").rglob("*.tif"))


@pytest.mark.parametrize("command", ["export", "render"])
@pytest.mark.parametrize("content", ["truncated", "text", "other-netcdf", "folder"])
def test_export_of_a_broken_result_file(result_file, tmp_path, content, command):
    path = tmp_path / "result.nc"
    if content == "truncated":
        data = result_file.read_bytes()
        path.write_bytes(data[: len(data) // 3])
    elif content == "text":
        path.write_text("this is not NetCDF\n")
    elif content == "other-netcdf":
        xr.Dataset({"a": ("x", np.arange(3.0))}).to_netcdf(path)
    else:
        path.mkdir()
    proc = unsgran(command, path, "--out", tmp_path / "exp", timeout=60)
    one_line_error(proc, [str(path)])
    assert not (tmp_path / "exp").exists()


def test_run_out_is_a_file_or_holds_a_folder_named_result_nc(tmp_path):
    case = write_case(tmp_path / "case")
    (tmp_path / "file").write_text("keep me\n")
    one_line_error(
        unsgran("run", case, "--out", tmp_path / "file", "-q"), ["--out", "is a file, not a folder"]
    )
    assert (tmp_path / "file").read_text() == "keep me\n"
    out = tmp_path / "out"
    (out / "result.nc").mkdir(parents=True)
    started = time.monotonic()
    proc = unsgran("run", case, "--out", out, "-q")
    one_line_error(proc, ["result.nc is a folder", "checked before the run"])
    assert "steps" not in proc.stdout and time.monotonic() - started < 30
    (out / "result.nc").rmdir()
    (out / "checkpoint.npz").mkdir()
    one_line_error(unsgran("run", case, "--out", out, "-q"), ["checkpoint.npz is a folder"])


def test_a_full_disk_says_so_and_keeps_the_checkpoint(tmp_path, monkeypatch, capsys):
    """ENOSPC while writing result.nc (no way to fill a real disk in a test: the write is
    made to fail as a full disk does): one line saying the disk is full and what is kept."""
    from unsgran.cli import main

    case = write_case(tmp_path / "case", checkpoint=0.0)
    out = tmp_path / "out"
    original = xr.Dataset.to_netcdf
    calls = []

    def to_netcdf(self, *args, **kwargs):
        calls.append(1)
        if len(calls) >= 3:  # the first two partial results go through
            raise OSError(errno.ENOSPC, "No space left on device")
        return original(self, *args, **kwargs)

    monkeypatch.setattr(xr.Dataset, "to_netcdf", to_netcdf)
    monkeypatch.setattr("unsgran.runner.CHECKPOINT_SPACING", 0.0)  # a checkpoint at every output
    assert main(["run", str(case), "--out", str(out), "-q"]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and err.count("\n") == 1, err
    said = ["cannot write", "result.nc", "the disk is full", "kept as last written", "checkpoint.npz"]
    for word in [*said, f"unsgran run --resume {out}"]:
        assert word in err, (word, err)
    with xr.open_dataset(out / "result.nc") as ds:  # the previous partial result, intact
        assert ds.sizes["time"] == 2
    assert sorted(p.name for p in out.iterdir()) == [LOCK_NAME, CHECKPOINT_NAME, "result.nc"]


@pytest.mark.parametrize("address", ["ucx://10.0.0.5:8786", "tls://10.0.0.5:8786", "tcp://"])
def test_unsupported_scheduler_addresses(tmp_path, address):
    case = write_case(tmp_path)
    proc = unsgran("ensemble", case, "--vary", "material.phi_bed=20:30:2", "--scheduler", address, timeout=60)
    one_line_error(proc, [f"--scheduler {address}", "tcp://HOST:PORT"])


# -- 5. wrong culprit, silent acceptance -------------------------------------------------------

CULPRIT_TRIALS = {
    "release-outside": (
        RELEASE,
        'expression = "where(x > 100, 1.0, 0.0)"',
        ["[release] expression", "no material", "outside the mesh"],
    ),
    "release-negative": (
        RELEASE,
        'expression = "-0.1"',
        ["[release] expression", "no material", "<= 0 everywhere"],
    ),
    "release-1e300": (RELEASE, 'expression = "1e300"', ["[release] expression", "at most 10000 m"]),
    "h_dry-1e300": ("[time]", "[numerics]\nh_dry = 1e300\n\n[time]", ["[numerics] h_dry", "(0, 1]"]),
    "render_times-1e308": (
        "[output]",
        "[output]\nrender_times = [1e308]",
        ["[output] render_times", "[time] end"],
    ),
    "raster_cell_size-tiny": (
        "[output]",
        "[output]\nrasters = true\nraster_cell_size = 1e-7",
        ["raster_cell_size", "larger cell size"],
    ),
    "erodible-raster-missing": (
        "[time]",
        '[entrainment]\nlaw = "constant"\nrate = 0.01\nerodible_depth = "erode.asc"\n\n[time]',
        ["[entrainment] erodible_depth", "erode.asc", "does not exist"],
    ),
    "dem-cellsize-nan": (
        "[release]",
        '[terrain]\ndem = "dem.asc"\n\n[release]',
        ["dem.asc", "cellsize = nan"],
    ),
}


@pytest.mark.parametrize("name", sorted(CULPRIT_TRIALS))
def test_the_right_culprit_is_named(tmp_path, name):
    old, new, words = CULPRIT_TRIALS[name]
    case = write_case(tmp_path, text=edited(old, new))
    write_header_grid(tmp_path / "dem.asc", {**GOOD_HEADER, "cellsize": "nan"})
    started = time.monotonic()
    one_line_error(unsgran("check", case), [str(case) if name != "dem-cellsize-nan" else "", *words])
    assert time.monotonic() - started < 30  # before compiling the kernels


def mesh_with(tmp_path: Path, change) -> Path:
    from unsgran.geometry import structured_rectangle
    from unsgran.io.meshfile import write_mesh

    raw = structured_rectangle(25, 10, 1.0, 0.4, pattern="alternating", z=lambda x, y: -0.7 * x)
    change(raw)
    return write_mesh(raw, tmp_path / "slope.msh")


def test_a_node_far_away_is_reported_as_such(tmp_path):
    mesh_with(tmp_path, lambda raw: raw.nodes.__setitem__((7, 0), 1e300))
    case = write_case(tmp_path)
    one_line_error(unsgran("check", case), ["slope.msh", "more than 1e+09 m from the origin", "node 7"])


def test_a_node_field_named_like_a_function_does_not_shadow_it(tmp_path):
    mesh_with(tmp_path, lambda raw: raw.node_data.__setitem__("where", np.ones(len(raw.nodes))))
    case = write_case(tmp_path)
    proc = unsgran("check", case)
    assert proc.returncode == 0, proc.stderr
    assert "initial volume 0.000939" in proc.stdout, proc.stdout  # the same as without the field


# -- 6. physically impossible results -----------------------------------------------------------


def test_a_speed_above_the_energy_bound_is_a_fault_naming_the_cell(tmp_path, monkeypatch):
    from unsgran import layout as L
    from unsgran.runner import run
    from unsgran.solver import Simulation

    case = write_case(tmp_path, checkpoint=1e9)
    original = Simulation.step

    def step(self, dt_limit):
        dt = original(self, dt_limit)
        if dt >= dt_limit and self.time > 0.25:  # the step that reaches an output time
            c = int(np.argmax(self.prim[:, L.P_H]))
            self.prim[c, L.P_U1] = 1462.0  # the impossible speed of the 89.9-degree slope
        return dt

    monkeypatch.setattr(Simulation, "step", step)
    with pytest.raises(NumericalError) as err:
        run(case, out_dir=tmp_path / "out", progress=False)
    message = str(err.value)
    assert "physically impossible" in message and "energy bound" in message and "1462" in message, message
    assert len(err.value.cells) == 1 and f"({list(err.value.cells)})" in message
    with xr.open_dataset(tmp_path / "out" / "result.nc") as ds:
        assert ds.attrs["run_status"] == "failed" and ds.sizes["time"] == 3
        assert (ds["speed"].values < 10).all()


def test_a_fast_thin_film_is_reported_once_not_a_fault(tmp_path, monkeypatch, caplog):
    """A wet cell thinner than 1 % of the release moving faster than the bound (the film
    at a front, whose desingularised speed means nothing): one warning naming it."""
    from unsgran import layout as L
    from unsgran.runner import run
    from unsgran.solver import Simulation

    case = write_case(tmp_path, checkpoint=1e9)
    original = Simulation.step
    film = []

    def step(self, dt_limit):
        dt = original(self, dt_limit)
        if dt >= dt_limit and self.time > 0.15:  # at every output from 0.2 s on
            h = self.prim[:, L.P_H]
            thin = np.flatnonzero((h > 2e-5) & (h < 0.005 * h.max()))  # above 10 h_dry, below 1 % h0
            if thin.size:
                self.prim[thin[0], L.P_U1] = 500.0
                film.append(int(self.mesh.file_cell[thin[0]]))  # the mesh file's id
        return dt

    monkeypatch.setattr(Simulation, "step", step)
    ds = run(case, out_dir=tmp_path / "out", progress=False)
    assert ds.attrs["run_status"] == "complete"
    said = [r.getMessage() for r in caplog.records if "energy bound" in r.getMessage()]
    assert film, "no thin cell to inject into: the test proves nothing"
    assert len(said) == 1 and f"cell {film[0]} " in said[0] and "numerical artefact" in said[0], said


def test_the_energy_bound_of_a_case(tmp_path):
    """The bound is 1.5 x (free fall over the relief + the front speed of the thickest
    release), and an ordinary run stays well below it at every output."""
    from unsgran import layout as L
    from unsgran.runner import prepare, run
    from unsgran.supervise import SpeedBound

    case = write_case(tmp_path)
    p = prepare(case)
    bound = SpeedBound.of(p.sim, 9.81)
    drop = math.tan(math.radians(35.0)) * 1.0
    h0 = float(p.sim.prim[:, L.P_H].max())
    assert bound.speed == pytest.approx(1.5 * (math.sqrt(2 * 9.81 * drop) + 2 * math.sqrt(9.81 * h0)))
    ds = run(case, out_dir=tmp_path / "out", progress=False)
    assert float(ds["speed"].max()) < bound.speed / 3
    # Savage-Hutter earth pressure: the front speed grows with sqrt(k_passive)
    from unsgran.physics.earth_pressure import savage_hutter_coefficients

    text = edited("phi_int = 30.0", 'phi_int = 30.0\nearth_pressure = "savage-hutter"')
    sh = SpeedBound.of(prepare(write_case(tmp_path / "sh", text=text)).sim, 9.81)
    k = savage_hutter_coefficients(30.0, 25.0)[1]
    assert sh.speed == pytest.approx(1.5 * (math.sqrt(2 * 9.81 * drop) + 2 * math.sqrt(k * 9.81 * h0)))


# -- 7. paths ------------------------------------------------------------------------------------


@pytest.mark.parametrize("where", ["../outside/built.msh", "{abs}/abs/built.msh", "sub/../../up.msh"])
def test_a_mesh_build_may_not_write_outside_the_case_folder(tmp_path, where):
    where = where.format(abs=tmp_path / "elsewhere")
    build = '{ kind = "rectangle", lx = 1.0, ly = 0.4, size = 0.1 }'
    case = write_case(
        tmp_path / "case", text=edited('file = "slope.msh"', braces(f'file = "{where}"\nbuild = {build}'))
    )
    before = snapshot(tmp_path)
    one_line_error(unsgran("check", case, cwd=case.parent), ["[mesh] file", "outside", "--allow-outside"])
    vary = ("--vary", "material.phi_bed=20:30:2", "--dry-run", "--out", tmp_path / "case" / "ens")
    one_line_error(unsgran("ensemble", case, *vary, cwd=case.parent), ["[mesh] file", "outside"])
    assert snapshot(tmp_path) == before
    proc = unsgran("check", case, "--allow-outside", cwd=case.parent)
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "case" / where).resolve().is_file()


def test_a_project_folder_may_keep_its_meshes_next_to_its_cases(tmp_path):
    """``examples/case.toml`` building ``../meshes/x.msh``: allowed when run from the project
    folder (the current folder), refused from elsewhere."""
    build = '{ kind = "rectangle", lx = 1.0, ly = 0.4, size = 0.1 }'
    text = edited('file = "slope.msh"', braces(f'file = "../meshes/built.msh"\nbuild = {build}'))
    case = write_case(tmp_path / "project" / "examples", text=text)
    (tmp_path / "elsewhere").mkdir()
    one_line_error(unsgran("check", case, cwd=tmp_path / "elsewhere"), ["[mesh] file", "outside"])
    assert not (tmp_path / "project" / "meshes").exists()
    proc = unsgran("check", case, cwd=tmp_path / "project")
    assert proc.returncode == 0 and (tmp_path / "project" / "meshes" / "built.msh").is_file(), proc.stderr


def test_a_mesh_build_may_write_inside_the_case_folder(tmp_path):
    build = '{ kind = "rectangle", lx = 1.0, ly = 0.4, size = 0.1 }'
    case = write_case(
        tmp_path, text=edited('file = "slope.msh"', braces(f'file = "meshes/built.msh"\nbuild = {build}'))
    )
    proc = unsgran("check", case)
    assert proc.returncode == 0 and (tmp_path / "meshes" / "built.msh").is_file(), proc.stderr
