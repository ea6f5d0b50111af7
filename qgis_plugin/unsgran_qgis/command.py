"""Calling the unsgran command line from QGIS, without QGIS: testable with any Python.

The algorithms never import unsgran: QGIS's Python rarely has its dependencies (Numba,
gmsh, xarray). They run ``unsgran`` in a subprocess instead, found from (in this order)
the algorithm's "unsgran executable" parameter, the Processing setting
``UNSGRAN_EXECUTABLE`` (Settings > Options > Processing > Providers > unsgran), the
``UNSGRAN_EXECUTABLE`` environment variable, or ``unsgran`` on the PATH. The value is a
command line, so ``/path/to/venv/bin/python -m unsgran.cli`` works too.
"""

from __future__ import annotations

import os
import queue
import re
import shlex
import shutil
import subprocess
import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass

ENV_VARIABLE = "UNSGRAN_EXECUTABLE"
#: Name of the Processing setting (stored by QGIS as Processing/Configuration/<name>).
SETTING_KEY = "UNSGRAN_EXECUTABLE"
#: ``unsgran run``'s progress lines end their simulated time with "(NN %)".
PERCENT = re.compile(r"\((\d+(?:\.\d+)?) %\)")


class UnsgranNotFound(RuntimeError):
    """No unsgran executable was given or found on the PATH."""


def executable_command(*candidates: str | None) -> list[str]:
    """The unsgran command line: the first non-empty candidate, else $UNSGRAN_EXECUTABLE,
    else ``unsgran`` on the PATH; :class:`UnsgranNotFound` if there is none."""
    for value in (*candidates, os.environ.get(ENV_VARIABLE)):
        if value and value.strip():
            return shlex.split(value)
    found = shutil.which("unsgran")
    if found:
        return [found]
    raise UnsgranNotFound(
        "unsgran was not found: install it with its terrain extra (pip install 'unsgran[terrain]') "
        "and give its path in the "
        "algorithm's 'unsgran executable' parameter, the Processing setting (Settings > Options > "
        f"Processing > Providers > unsgran), or the environment variable {ENV_VARIABLE} (a command "
        "line such as '/path/to/venv/bin/python -m unsgran.cli' works too)"
    )


def progress_percent(line: str) -> float | None:
    """The percentage of a ``unsgran run`` progress line, or None."""
    match = PERCENT.search(line)
    return float(match.group(1)) if match else None


@dataclass
class Completed:
    """A finished command: its exit code, standard output and the last lines of stderr."""

    returncode: int
    stdout: str
    stderr: str
    canceled: bool = False


def run_command(
    command: Sequence[str],
    on_line: Callable[[str], None] | None = None,
    is_canceled: Callable[[], bool] | None = None,
    poll: float = 0.2,
) -> Completed:
    """Run ``command``; pass each stderr line to ``on_line`` as it comes.

    When ``is_canceled()`` turns true the process gets SIGTERM (``unsgran run`` then saves
    its outputs so far and a checkpoint) and, 30 s later, SIGKILL.
    """
    process = subprocess.Popen(
        list(command), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, bufsize=1
    )
    lines: queue.Queue[str | None] = queue.Queue()
    out: list[str] = []

    def pump_stderr() -> None:
        for line in process.stderr:
            lines.put(line.rstrip("\n"))
        lines.put(None)

    def pump_stdout() -> None:
        out.append(process.stdout.read())

    readers = [
        threading.Thread(target=pump_stderr, daemon=True),
        threading.Thread(target=pump_stdout, daemon=True),
    ]
    for reader in readers:
        reader.start()
    err: list[str] = []
    canceled = False
    while True:
        try:
            line = lines.get(timeout=poll)
        except queue.Empty:
            line = ""
        if line is None:
            break
        if line:
            err.append(line)
            if on_line is not None:
                on_line(line)
        if not canceled and is_canceled is not None and is_canceled():
            canceled = True
            process.terminate()
            threading.Timer(30.0, lambda: process.poll() is None and process.kill()).start()
    returncode = process.wait()
    for reader in readers:
        reader.join(timeout=5.0)
    process.stdout.close()
    process.stderr.close()
    return Completed(returncode, "".join(out), "\n".join(err[-40:]), canceled)


def failure_message(what: str, command: Sequence[str], done: Completed) -> str:
    """A clear message for a failed command (e.g. an unsgran without ``analyse``)."""
    sub = next((word for word in command if word in ("mesh", "run", "export", "analyse")), what)
    if "invalid choice" in done.stderr and f"'{sub}'" in done.stderr:
        return (
            f"this unsgran ({shlex.join(command[: command.index(sub)])}) has no '{sub}' command: "
            f"update unsgran to a version with 'unsgran {sub}'"
        )
    tail = done.stderr.strip().splitlines()[-8:] or ["(no message)"]
    return f"unsgran {sub} failed (exit code {done.returncode}):\n" + "\n".join(tail)


# -- case files -------------------------------------------------------------------------


def toml_value(value: object) -> str:
    """A TOML value: bool, int, float, str, list, or dict (inline table)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{k} = {toml_value(v)}" for k, v in value.items()) + " }"
    raise TypeError(f"cannot write {type(value).__name__} to TOML")


def case_toml(sections: dict[str, dict[str, object]]) -> str:
    """A case file from sections of keys (None values are left out)."""
    lines = ["# written by the unsgran QGIS provider"]
    for name, keys in sections.items():
        given = {k: v for k, v in keys.items() if v is not None}
        if not given:
            continue
        lines += ["", f"[{name}]"] + [f"{k} = {toml_value(v)}" for k, v in given.items()]
    return "\n".join(lines) + "\n"


def run_case_sections(
    *,
    dem: str,
    release: str,
    release_thickness: float,
    mesh_file: str,
    mesh_size: float,
    refine_release: float | None = None,
    outline: str | None = None,
    phi_bed: float = 20.0,
    phi_int: float | None = None,
    density: float = 2000.0,
    voellmy_xi: float | None = None,
    order: int = 1,
    cfl: float = 0.9,
    h_dry: float = 0.01,
    rest_speed: float = 0.01,
    end: float = 300.0,
    output_interval: float = 2.0,
    stop_at_rest: bool = True,
    reference: str | None = None,
    rasters: bool = True,
    reproject: bool = False,
) -> dict[str, dict[str, object]]:
    """The sections of the case "run a case" writes (see the algorithm's parameters).

    The mesh is built from the DEM on the first run: the outline polygon given, else the
    DEM's data area ("valid-data"), open all round so that material may leave. With
    ``voellmy_xi`` the rheology is Voellmy with mu = tan(phi_bed). ``reproject`` warps a
    geographic DEM to its UTM zone.
    """
    import math

    build: dict[str, object] = {"kind": "dem", "outline": outline or "valid-data", "size": mesh_size}
    if refine_release:
        build["refine_release"] = refine_release
    material: dict[str, object] = {"phi_bed": phi_bed, "phi_int": phi_int, "density": density}
    if voellmy_xi:
        material.update(rheology="voellmy", voellmy_mu=math.tan(math.radians(phi_bed)), voellmy_xi=voellmy_xi)
    return {
        "mesh": {"file": mesh_file, "build": build},
        "terrain": {"dem": dem, "reproject": True if reproject else None},
        "release": {"polygon": release, "polygon_thickness": release_thickness, "thickness": "vertical"},
        "material": material,
        "numerics": {"order": order, "cfl": cfl, "h_dry": h_dry, "rest_speed": rest_speed},
        "time": {
            "end": end,
            "output_interval": output_interval,
            "stop_at_rest": stop_at_rest,
            "reference": reference or None,
        },
        "boundaries": {"outline": "open"},
        "output": {"rasters": rasters},
    }
