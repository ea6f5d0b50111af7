"""A battery of hostile inputs through the ``unsgran`` command line, counted per class.

Run it by hand (it is no pytest module: ``python tests/hostile_trials.py [-k WORD]``); each
trial sets up files in a fresh folder, runs one command in a subprocess and counts it as
handled when the exit code is the expected one, stderr is one line without a traceback
(on failure) and the command ends within its timeout. tests/test_reliability_hostile.py
holds the same classes as assertions; this script tries more variants and prints a table.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from collections import Counter
from collections.abc import Callable
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from reliability_helpers import CASE, write_case  # noqa: E402

RELEASE = 'expression = "where((x - 0.25)**2 + (y - 0.2)**2 < 0.1**2, 0.03, 0.0)"'
GRID = "ncols 4\nnrows 3\nxllcorner -1\nyllcorner -1\ncellsize 1\n" + "0.5 0.5 0.5 0.5\n" * 3


def case_text(old: str, new: str) -> str:
    """The standard case with ``old`` replaced, braces escaped for write_case's format."""
    text = CASE.format(end=0.6, interval=0.1, checkpoint=0.0)
    assert old in text, old
    return text.replace(old, new).replace("{", "{{").replace("}", "}}")


def with_case(old: str, new: str, files: dict[str, bytes | str] | None = None, command: str = "check"):
    """A trial: the standard case edited, extra files, ``unsgran check`` (or run)."""

    def setup(d: Path) -> list[str]:
        case = write_case(d / "case", text=case_text(old, new))
        for name, content in (files or {}).items():
            path = d / "case" / name
            path.write_bytes(content) if isinstance(content, bytes) else path.write_text(content)
        if command == "run":
            return ["run", str(case), "--out", str(d / "out"), "-q"]
        return ["check", str(case)]

    return setup


def dem(header_line: str, replace: str) -> Callable[[Path], list[str]]:
    return with_case(
        "[release]",
        '[terrain]\ndem = "dem.asc"\n\n[release]',
        {"dem.asc": GRID.replace(replace, header_line)},
    )


def build(table: str, command: str = "check"):
    return with_case('file = "slope.msh"', f'file = "built.msh"\nbuild = {table}', command=command)


def raw(argv: Callable[[Path], list[str]]):
    return argv


def result_file(d: Path) -> Path:
    case = write_case(d / "case", end=0.2, interval=0.1)
    subprocess.run(
        unsgran_cmd("run", str(case), "--out", str(d / "done"), "-q"), check=True, capture_output=True
    )
    return d / "done" / "result.nc"


def export(*options: str):
    def setup(d: Path) -> list[str]:
        return ["export", str(result_file(d)), "--out", str(d / "exp"), "--no-vtu", *options]

    return setup


def on_result(command: str, *options: str):
    """``unsgran COMMAND RESULT OPTIONS`` on a finished run; BAD / FILE in the options become
    a binary raster and an existing file."""

    def setup(d: Path) -> list[str]:
        (d / "bad.asc").write_bytes(b"\xff\x00")
        (d / "file").write_text("x")
        opts = [str(d / "bad.asc") if o == "BAD" else str(d / "file") if o == "FILE" else o for o in options]
        out = [] if "--out" in options else ["--out", str(d / "exp")]
        return [command, str(result_file(d)), *out, *opts]

    return setup


def broken_result(content: bytes, command: str = "export"):
    def setup(d: Path) -> list[str]:
        (d / "result.nc").write_bytes(content)
        return [command, str(d / "result.nc"), "--out", str(d / "exp")]

    return setup


def out_is(kind: str):
    def setup(d: Path) -> list[str]:
        case = write_case(d / "case")
        out = d / "out"
        if kind == "file":
            out.write_text("x")
        else:
            (out / kind).mkdir(parents=True)
        return ["run", str(case), "--out", str(out), "-q"]

    return setup


def mesh_file(content: bytes):
    def setup(d: Path) -> list[str]:
        case = write_case(d / "case")
        (d / "case" / "slope.msh").write_bytes(content)
        return ["check", str(case)]

    return setup


def case_bytes(content: bytes):
    def setup(d: Path) -> list[str]:
        (d / "case.toml").write_bytes(content)
        return ["check", str(d / "case.toml")]

    return setup


BUILD = '{ kind = "rectangle", lx = 1.0, ly = 0.4, size = %s }'
TRIALS: dict[str, dict[str, tuple[Callable[[Path], list[str]], int]]] = {
    "3 mesh build": {
        **{
            f"size={v}": (build(BUILD % v), 2)
            for v in ["1e-5", "nan", "inf", "-inf", "0", "-1", "1e300", "1e-300"]
        },
        **{
            f"lx={v}": (build(f'{{ kind = "rectangle", lx = {v}, ly = 0.4, size = 0.1 }}'), 2)
            for v in ["nan", "inf", "0", "-1", "1e300"]
        },
        **{
            f"slope={v}": (
                build(f'{{ kind = "rectangle", lx = 1, ly = 0.4, size = 0.1, slope_deg = {v} }}'),
                2,
            )
            for v in ["90", "nan", "-1", "1e9"]
        },
        "flume size 1e-6": (build('{ kind = "flume", size = 1e-6 }'), 2),
        "plane size nan": (build('{ kind = "plane", size = nan }'), 2),
        "max_elements nan": (
            build('{ kind = "rectangle", lx = 1, ly = 0.4, size = 0.1, max_elements = nan }'),
            2,
        ),
        "run size 1e-5": (build(BUILD % "1e-5", command="run"), 2),
        "mesh cli ly nan": (
            raw(
                lambda d: [
                    "mesh",
                    "rectangle",
                    "--lx",
                    "1",
                    "--ly",
                    "nan",
                    "--size",
                    "0.1",
                    "-o",
                    str(d / "m.msh"),
                ]
            ),
            1,
        ),
        "mesh cli size 1e-6": (raw(lambda d: ["mesh", "flume", "--size", "1e-6", "-o", str(d / "m.msh")]), 1),
        "mesh cli slope 90": (
            raw(
                lambda d: [
                    "mesh",
                    "rectangle",
                    "--lx",
                    "1",
                    "--ly",
                    "1",
                    "--size",
                    "0.1",
                    "--slope",
                    "90",
                    "-o",
                    str(d / "m.msh"),
                ]
            ),
            1,
        ),
    },
    "4 readers and exporters": {
        **{
            f"dem {line}": (dem(line, old), 2)
            for line, old in [
                ("ncols abc", "ncols 4"),
                ("nrows nan", "nrows 3"),
                ("nrows 2.5", "nrows 3"),
                ("nrows 1e12", "nrows 3"),
                ("cellsize 0", "cellsize 1"),
                ("cellsize nan", "cellsize 1"),
                ("cellsize -1", "cellsize 1"),
                ("cellsize 1e308", "cellsize 1"),
                ("", "yllcorner -1"),
                ("xllcorner inf", "xllcorner -1"),
                ("ncols 5", "ncols 4"),
                ("ncols 0", "ncols 4"),
                ("nrows -3", "nrows 3"),
            ]
        },
        "dem binary": (
            with_case(
                "[release]",
                '[terrain]\ndem = "dem.asc"\n\n[release]',
                {"dem.asc": b"\x89PNG\r\n\x1a\n\xff\xfe"},
            ),
            2,
        ),
        "dem tif garbage": (
            with_case("[release]", '[terrain]\ndem = "dem.tif"\n\n[release]', {"dem.tif": b"II*\x00garbage"}),
            2,
        ),
        "release raster latin1": (
            with_case(RELEASE, 'raster = "h.asc"', {"h.asc": GRID.encode() + b"\xe9\n"}),
            2,
        ),
        "case latin1": (
            case_bytes(CASE.format(end=1, interval=0.5, checkpoint=0).encode() + b"# caf\xe9\n"),
            2,
        ),
        "case utf16": (case_bytes(CASE.format(end=1, interval=0.5, checkpoint=0).encode("utf-16")), 2),
        "case binary": (case_bytes(b"\x00\x01\x02\xff"), 2),
        "mesh binary": (mesh_file(b"\x00\xff" * 100), 2),
        "mesh truncated": (mesh_file(b"$MeshFormat\n4.1 0 8\n$EndMeshFormat\n$Nodes\n1 4 1 4\n"), 2),
        "mesh empty": (mesh_file(b""), 2),
        **{
            f"export {o} {v}": (export(o, v), 2)
            for o, v in [
                ("--cell-size", "0"),
                ("--cell-size", "nan"),
                ("--cell-size", "1e-7"),
                ("--cell-size", "-1"),
                ("--cell-size", "inf"),
                ("--threshold", "nan"),
                ("--threshold", "-1"),
                ("--threshold", "inf"),
            ]
        },
        "export truncated": (broken_result(b"\x89HDF\r\n\x1a\n" + b"\x00" * 50), 2),
        "export text": (broken_result(b"hello\n"), 2),
        "export empty": (broken_result(b""), 2),
        "render truncated": (broken_result(b"\x89HDF\r\n\x1a\n", "render"), 2),
        "run --out is a file": (out_is("file"), 2),
        "run --out/result.nc folder": (out_is("result.nc"), 2),
        "run --out/checkpoint.npz folder": (out_is("checkpoint.npz"), 2),
        "polygon garbage": (
            with_case(RELEASE, 'polygon = "r.geojson"\npolygon_thickness = 1.0', {"r.geojson": "{ not json"}),
            2,
        ),
        "polygon latin1": (
            with_case(
                RELEASE, 'polygon = "r.geojson"\npolygon_thickness = 1.0', {"r.geojson": b'{"a": "\xe9"}'}
            ),
            2,
        ),
        "pore raster binary": (
            with_case(
                "phi_bed = 25.0\nphi_int = 30.0",
                'model = "iverson-denlinger"\npreset = "paper-saturated"\npore_pressure_ratio = "lam.asc"',
                {"lam.asc": b"\x00\xff\x00"},
            ),
            2,
        ),
        "export --dem binary": (on_result("export", "--dem", "BAD"), 2),
        "export --out is a file": (on_result("export", "--out", "FILE"), 2),
        "render --times nan": (on_result("render", "--times", "nan"), 2),
        "render --threshold nan": (on_result("render", "--threshold", "nan"), 2),
        "mesh cli --max-elements 0": (
            raw(
                lambda d: [
                    "mesh",
                    "rectangle",
                    "--lx",
                    "1",
                    "--ly",
                    "1",
                    "--size",
                    "0.1",
                    "--max-elements",
                    "0",
                    "-o",
                    str(d / "m.msh"),
                ]
            ),
            1,
        ),
        **{
            f"scheduler {a}": (
                raw(
                    lambda d, a=a: [
                        "ensemble",
                        str(write_case(d)),
                        "--vary",
                        "material.phi_bed=20:30:2",
                        "--scheduler",
                        a,
                    ]
                ),
                2,
            )
            for a in ["ucx://1.2.3.4:8786", "tls://1.2.3.4:8786", "tcp://", "ws://x:1"]
        },
    },
    "5 wrong culprit": {
        "release outside": (with_case(RELEASE, 'expression = "where(x > 100, 1.0, 0.0)"'), 2),
        "release negative": (with_case(RELEASE, 'expression = "-1"'), 2),
        "release 1e300": (with_case(RELEASE, 'expression = "1e300"'), 2),
        "release 0": (with_case(RELEASE, 'expression = "0"'), 2),
        "release raster outside": (
            with_case(RELEASE, 'raster = "h.asc"', {"h.asc": GRID.replace("xllcorner -1", "xllcorner 1000")}),
            2,
        ),
        "h_dry 1e300": (with_case("[time]", "[numerics]\nh_dry = 1e300\n\n[time]"), 2),
        "h_dry nan": (with_case("[time]", "[numerics]\nh_dry = nan\n\n[time]"), 2),
        "render_times 1e308": (with_case("[output]", "[output]\nrender_times = [1e308]"), 2),
        "render_times -1": (with_case("[output]", "[output]\nrender_times = [-1]"), 2),
        "raster_cell_size 1e-7": (
            with_case("[output]", "[output]\nrasters = true\nraster_cell_size = 1e-7"),
            2,
        ),
        "erodible raster missing": (
            with_case(
                "[time]", '[entrainment]\nlaw = "constant"\nrate = 0.01\nerodible_depth = "e.asc"\n\n[time]'
            ),
            2,
        ),
        "threshold nan": (with_case("[output]", "[output]\nthreshold = nan"), 2),
        # check accepts it (gravity has no sharp upper limit), the run fails at its first step
        "run gravity 1e300": (with_case("[time]", "[physics]\ngravity = 1e300\n\n[time]", command="run"), 2),
    },
}


def build_at(where: str):
    def setup(d: Path) -> list[str]:
        table = '{ kind = "rectangle", lx = 1.0, ly = 0.4, size = 0.1 }'
        case = write_case(
            d / "case",
            text=case_text(
                'file = "slope.msh"',
                f'file = "{where.replace("ABS", str(d / "elsewhere"))}"\nbuild = {table}',
            ),
        )
        return ["check", str(case)]

    return setup


TRIALS["7 paths"] = {
    "build ../../x": (build_at("../../outside/x.msh"), 2),
    "build /abs": (build_at("ABS/abs/x.msh"), 2),
    "build sub/x (inside)": (build_at("sub/x.msh"), 0),
}


def unsgran_cmd(*args: str) -> list[str]:
    return [sys.executable, "-c", "import sys; from unsgran.cli import main; sys.exit(main())", *args]


def trial(setup: Callable[[Path], list[str]], code: int, timeout: float) -> tuple[bool, str]:
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        argv = setup(d)
        before = {str(p) for p in d.rglob("*")}
        try:
            proc = subprocess.run(
                unsgran_cmd(*argv),
                capture_output=True,
                text=True,
                timeout=timeout,
                cwd=d / "case" if (d / "case").is_dir() else d,
            )
        except subprocess.TimeoutExpired:
            return False, "hang"
        err = proc.stderr.strip()
        lines = [line for line in err.splitlines() if line.strip()]
        if proc.returncode != code:
            return False, f"exit {proc.returncode}: {err[-300:]}"
        if "Traceback" in err:
            return False, f"traceback: {err[-300:]}"
        if lines and lines[0].startswith("usage:"):  # argparse's usage error: usage, then one line
            lines = lines[-1:]
        if code != 0 and len(lines) != 1:
            return False, f"{len(lines)} lines: {err[-300:]}"
        outside = {
            p
            for p in (str(p) for p in d.rglob("*"))
            if p not in before and "/out" not in p and "/exp" not in p
        }
        if code != 0 and outside:
            return False, f"wrote {sorted(outside)[:3]}"
        return True, lines[0] if lines else "ok"


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("-k", default="", help="only trials whose class or name contains this")
    ap.add_argument("--timeout", type=float, default=90.0)
    args = ap.parse_args()
    counts: Counter = Counter()
    for klass, trials in TRIALS.items():
        for name, (setup, code) in trials.items():
            if args.k and args.k not in klass and args.k not in name:
                continue
            started = time.monotonic()
            ok, what = trial(setup, code, args.timeout)
            counts[(klass, ok)] += 1
            took = time.monotonic() - started
            print(f"{'ok  ' if ok else 'FAIL'} {klass:26s} {name:32s} {took:5.1f}s  {what[:160]}")
    print()
    for klass in TRIALS:
        good, bad = counts[(klass, True)], counts[(klass, False)]
        if good or bad:
            print(f"{klass:26s} {good:3d} handled, {bad:3d} not")
    return 0 if not any(ok is False for (_, ok), n in counts.items() if n) else 1


if __name__ == "__main__":
    os.environ.setdefault("NUMBA_NUM_THREADS", "1")
    sys.exit(main())
