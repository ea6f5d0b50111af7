"""What the report's sections share: the runs' metrics looked up by folder, table rows."""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

from unsgran.paper.fields import ChuteResult
from unsgran.paper.metrics import RunMetrics
from unsgran.paper.runner import RunOutcome

try:
    UNSGRAN_VERSION = version("unsgran")
except PackageNotFoundError:  # a source tree that is not installed
    UNSGRAN_VERSION = "(not installed)"

RUN_COLUMNS = (
    "run",
    "faces",
    "runout s [m]",
    "front stops [s]",
    "time to rest [s]",
    "moving [%]",
    "moving speed [m/s]",
    "creep [m/s]",
    "max deposit [mm]",
    "V0 [cm³]",
    "volume error",
    "compile [s]",
    "solve [s]",
    "run [s]",
    "CPU [s]",
    "steps",
)


def fmt(value: float | None, spec: str = ".3f") -> str:
    """A number for a table; '—' for None/NaN."""
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "—"
    return format(value, spec)


def run_row(label: str, m: RunMetrics, outcome: RunOutcome) -> list[str]:
    rest = fmt(m.time_to_rest_s, ".2f") if m.at_rest else f"not by {m.end_time_s:.2f}"
    return [
        label,
        f"{m.n_faces:,}",
        fmt(m.runout_m),
        fmt(m.front_stop_time_s, ".2f"),
        rest,
        fmt(100 * m.moving_fraction, ".2f"),
        fmt(m.moving_speed_max_m_s, ".3f"),
        fmt(m.creep_speed_m_s, ".3f"),
        fmt(m.max_deposit_mm, ".1f"),
        fmt(m.initial_volume_cm3, ".1f"),
        fmt(m.relative_volume_error, ".1e"),
        fmt(m.compile_wall_time_s, ".1f"),
        fmt(m.solver_wall_time_s, ".1f"),
        fmt(outcome.wall_time_s, ".1f"),
        fmt(outcome.cpu_time_s or None, ".0f"),
        f"{m.steps:,}",
    ]


def table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


class Results:
    """The outcomes of a ``unsgran paper`` run with their metrics, looked up by run."""

    def __init__(self, out: Path, outcomes: Sequence[RunOutcome]):
        self.out = out
        self.outcomes = list(outcomes)
        self.metrics: dict[str, RunMetrics] = {}
        for o in self.outcomes:
            if o.metrics:
                data = json.loads((out / o.metrics).read_text())
                data.pop("case_toml", None)
                data.pop("run_wall_time_s", None)
                data.pop("run_cpu_time_s", None)
                self.metrics[o.folder] = RunMetrics.from_dict(data)

    def get(self, folder: str) -> RunMetrics | None:
        return self.metrics.get(folder)

    def outcome(self, folder: str) -> RunOutcome | None:
        return next((o for o in self.outcomes if o.folder == folder), None)

    def result(self, folder: str, problem: str) -> ChuteResult:
        return ChuteResult(self.out / folder / "result.nc", problem)


def figure_link(path: Path, out: Path, caption: str) -> str:
    return f"![{caption}]({path.relative_to(out).as_posix()})\n\n*{caption}*\n"
