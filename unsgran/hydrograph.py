"""The hydrograph of an inflow boundary: what enters through its edges, as a function of time.

A hydrograph is a CSV file with a header row and one row per time::

    time,thickness,speed,pore_ratio
    0,0.5,4.0,0.6
    30,1.5,6.0,0.6
    60,0,0,0.6

- ``time`` [s], strictly increasing, >= 0;
- ``thickness`` [m] >= 0, bed-normal, of the material entering;
- ``speed`` [m/s] >= 0, its velocity normal to the edge, into the domain (along the
  edge it has none);
- ``pore_ratio`` [1] in [0, 1), optional: its pore-pressure ratio lambda (Iverson-Denlinger
  materials only; without the column, the material's ``pore_pressure_ratio``).

Between rows the values are interpolated linearly in time. Before the first and after the
last time, and wherever the thickness is 0, the boundary is a wall: nothing enters and
nothing leaves (a hydrograph that ends with a row of thickness 0 closes smoothly).
Blank lines and lines starting with ``#`` are skipped.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from unsgran.errors import CaseError

#: Columns a hydrograph must have, and the optional one.
REQUIRED_COLUMNS = ("time", "thickness", "speed")
OPTIONAL_COLUMNS = ("pore_ratio",)


@dataclass(frozen=True)
class Hydrograph:
    """Rows of a hydrograph (see the module docstring): time [s], thickness [m], speed
    [m/s] into the domain, pore_ratio [1] (None: the material's); ``source`` names the file."""

    source: str
    time: np.ndarray
    thickness: np.ndarray
    speed: np.ndarray
    pore_ratio: np.ndarray | None = None

    def at(self, t: float) -> tuple[float, float, float | None]:
        """(thickness [m], speed [m/s], pore ratio or None) at time t [s]: linear between
        rows; thickness 0 (a wall) before the first and after the last time."""
        if not self.time[0] <= t <= self.time[-1]:
            return 0.0, 0.0, None
        h = float(np.interp(t, self.time, self.thickness))
        speed = float(np.interp(t, self.time, self.speed))
        lam = None if self.pore_ratio is None else float(np.interp(t, self.time, self.pore_ratio))
        return h, speed, lam

    @property
    def max_thickness(self) -> float:
        return float(self.thickness.max())

    @property
    def max_speed(self) -> float:
        return float(self.speed.max())

    def volume_per_width(self) -> float:
        """The volume per metre of edge that the rows prescribe, the time integral of
        thickness x speed with both linear between rows [m^3/m] (the flux through an edge
        is exactly this only where the inflow is supercritical)."""
        t, h, u = self.time, self.thickness, self.speed
        dt = np.diff(t)
        # the integral of the product of two linear functions over each interval
        both = h[:-1] * u[:-1] + h[1:] * u[1:]
        cross = h[:-1] * u[1:] + h[1:] * u[:-1]
        return float(np.sum(dt * (2.0 * both + cross) / 6.0))


def read_hydrograph(path: str | Path, where: str = "") -> Hydrograph:
    """Read and check the hydrograph CSV at ``path``; ``where`` (e.g. "case.toml: [boundaries]
    inlet") starts every error message. Raises :class:`CaseError` naming the file, the row
    (its line number) and column, and the fix."""
    path = Path(path)
    head = f"{where}: " if where else ""
    try:
        text = path.read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        raise CaseError(
            f"{head}hydrograph {path} does not exist; fix the path (relative to the case file's folder)"
        ) from None
    except IsADirectoryError:
        raise CaseError(f"{head}hydrograph {path} is a folder, not a CSV file") from None
    except UnicodeDecodeError:
        raise CaseError(f"{head}hydrograph {path} is not UTF-8 text; save it as a UTF-8 CSV file") from None
    except OSError as err:
        raise CaseError(f"{head}cannot read hydrograph {path}: {err}") from None
    lines = [
        (i, ln)
        for i, ln in enumerate(text.splitlines(), start=1)
        if ln.strip() and not ln.lstrip().startswith("#")
    ]
    if not lines:
        raise CaseError(
            f"{head}hydrograph {path} is empty; expected a header row {','.join(REQUIRED_COLUMNS)}"
        )
    rows = list(csv.reader(ln for _, ln in lines))
    header = [name.strip().lower() for name in rows[0]]
    known = REQUIRED_COLUMNS + OPTIONAL_COLUMNS
    if missing := [c for c in REQUIRED_COLUMNS if c not in header]:
        raise CaseError(
            f"{head}hydrograph {path} (line {lines[0][0]}) has no column {missing}; its header is "
            f"{header}, expected {','.join(REQUIRED_COLUMNS)} and optionally {','.join(OPTIONAL_COLUMNS)}"
        )
    if unknown := [c for c in header if c not in known]:
        raise CaseError(
            f"{head}hydrograph {path} (line {lines[0][0]}) has unknown column(s) {unknown}; "
            f"the columns are {list(known)}"
        )
    if len(set(header)) != len(header):
        raise CaseError(f"{head}hydrograph {path} (line {lines[0][0]}) names a column twice: {header}")
    values = np.empty((len(rows) - 1, len(header)))
    for r, (row, (line, _)) in enumerate(zip(rows[1:], lines[1:], strict=True)):
        if len(row) != len(header):
            raise CaseError(
                f"{head}hydrograph {path} line {line} has {len(row)} values, the header {len(header)} columns"
            )
        for j, cell in enumerate(row):
            try:
                x = float(cell)
            except ValueError:
                x = math.nan
            if not math.isfinite(x):
                raise CaseError(
                    f"{head}hydrograph {path} line {line}, column {header[j]}: {cell.strip()!r} is not "
                    "a finite number"
                )
            values[r, j] = x
    if len(values) < 2:
        raise CaseError(
            f"{head}hydrograph {path} has {len(values)} row(s) of values; it needs at least two "
            "times (a constant inflow: its first and last time)"
        )
    column = {name: values[:, j] for j, name in enumerate(header)}
    data_lines = [line for line, _ in lines[1:]]
    _check(
        column,
        "time",
        column["time"] >= 0.0,
        path,
        head,
        data_lines,
        "is negative; times are seconds >= 0 since the start of the run",
    )
    steps = np.diff(column["time"]) > 0.0
    if not steps.all():
        r = int(np.argmin(steps)) + 1
        raise CaseError(
            f"{head}hydrograph {path} line {data_lines[r]}, column time: {column['time'][r]:g} s does not "
            f"follow {column['time'][r - 1]:g} s; times must increase strictly from row to row"
        )
    _check(
        column,
        "thickness",
        column["thickness"] >= 0.0,
        path,
        head,
        data_lines,
        "is negative; expected a thickness [m] >= 0",
    )
    _check(
        column,
        "speed",
        column["speed"] >= 0.0,
        path,
        head,
        data_lines,
        "is negative; the speed [m/s] is into the domain, >= 0",
    )
    lam = column.get("pore_ratio")
    if lam is not None:
        _check(column, "pore_ratio", (lam >= 0.0) & (lam < 1.0), path, head, data_lines, "is outside [0, 1)")
    return Hydrograph(str(path), column["time"], column["thickness"], column["speed"], lam)


def _check(
    column: dict[str, np.ndarray],
    name: str,
    ok: np.ndarray,
    path: Path,
    head: str,
    lines: list[int],
    problem: str,
) -> None:
    """Raise naming the first row where ``ok`` is False (``lines``: the file's line of each row)."""
    if not ok.all():
        r = int(np.argmin(ok))
        raise CaseError(
            f"{head}hydrograph {path} line {lines[r]}, column {name}: {column[name][r]:g} {problem}"
        )
