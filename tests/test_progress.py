"""Progress of a run when stderr is not a terminal: a line per percent, at most one a minute."""

from __future__ import annotations

import io
import re

import pytest

from unsgran.cli import main, parser, progress_choice
from unsgran.progress import ProgressLog, progress_bar


class FakeClock:
    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def simulate(total: float, wall: float, n_steps: int, percent=1.0, interval=60.0) -> tuple[ProgressLog, str]:
    """A run of ``n_steps`` equal steps over ``total`` simulated s taking ``wall`` wall s."""
    clock, stream, taken = FakeClock(), io.StringIO(), [0]
    log = ProgressLog(
        total, steps=lambda: taken[0], percent=percent, interval=interval, stream=stream, clock=clock
    )
    for _ in range(n_steps):
        clock.now += wall / n_steps
        taken[0] += 1
        log.update(total / n_steps)
    log.close()
    return log, stream.getvalue()


def fields(line: str) -> tuple[float, float]:
    """(simulated time [s], wall time [s]) of a log line."""
    t = float(re.search(r"t = ([0-9.e+-]+) s", line).group(1))
    h, m, sec = map(int, re.search(r"wall (\d+):(\d\d):(\d\d)", line).groups())
    return t, 3600 * h + 60 * m + sec


def test_long_run_logs_once_per_percent():
    # 10 000 s of wall time: a percent (0.5 s simulated, 100 s wall) is rarer than a minute
    log, text = simulate(total=50.0, wall=10_000.0, n_steps=10_000)
    lines = text.splitlines()
    assert log.lines == len(lines) and 99 <= len(lines) - 2 <= 100  # first + a line per percent + last
    assert lines[0] == "unsgran: t = 0 s of 50 s (0 %), 0 steps, wall 0:00:00, started"
    assert lines[-1] == "unsgran: t = 50 s of 50 s (100 %), 10000 steps, wall 2:46:40, done"
    points = [fields(line) for line in lines[:-1]]
    for (t0, w0), (t1, w1) in zip(points, points[1:], strict=False):
        assert t1 - t0 >= 0.5 - 1e-9 and w1 - w0 >= 60, (t0, t1, w0, w1)
        assert t1 - t0 < 0.52  # not rarer than needed
    middle = lines[50]
    assert re.fullmatch(
        r"unsgran: t = 25\.\d+ s of 50 s \(50 %\), \d+ steps, wall 1:2\d:\d\d, about 1:2\d:\d\d left", middle
    )


def test_short_run_logs_at_most_once_a_minute():
    # 300 s of wall time: a minute is rarer than a percent (3 s) -> one line a minute
    log, text = simulate(total=10.0, wall=300.0, n_steps=3000)
    periodic = text.splitlines()[1:-1]
    assert len(periodic) == 4  # at 60, 120, 180, 240 s (300 s is the last line)
    walls = [re.search(r"wall (\d+:\d\d:\d\d)", line).group(1) for line in periodic]
    assert walls == ["0:01:00", "0:02:00", "0:03:00", "0:04:00"]


def test_stopped_run_says_so():
    clock, stream = FakeClock(), io.StringIO()
    log = ProgressLog(10.0, initial=4.0, stream=stream, clock=clock)
    clock.now = 5.0
    log.update(1.0)
    log.close()
    assert stream.getvalue().splitlines()[-1] == "unsgran: t = 5 s of 10 s (50 %), wall 0:00:05, stopped"


def test_progress_choice_without_a_terminal(monkeypatch):
    monkeypatch.setattr("sys.stderr", io.StringIO())  # not a terminal
    assert isinstance(progress_bar(10.0, progress=True), ProgressLog)
    assert progress_bar(10.0, progress=None) is None  # the Python API stays quiet
    assert progress_bar(10.0, progress=False) is None
    assert progress_bar(0.0, progress=True) is None


@pytest.mark.parametrize(
    ("argv", "expected"),
    [([], True), (["--progress"], True), (["--no-progress"], False), (["-q"], False), (["--quiet"], False)],
)
def test_run_progress_flags(argv, expected):
    assert progress_choice(parser().parse_args(["run", "case.toml", *argv])) is expected


def test_paper_and_ensemble_take_the_flags():
    assert progress_choice(parser().parse_args(["paper", "--no-progress"])) is False
    assert progress_choice(parser().parse_args(["paper"])) is None
    assert progress_choice(parser().parse_args(["ensemble", "case.toml", "--progress"])) is True


def test_cli_run_logs_progress_lines_when_stderr_is_not_a_terminal(tmp_path, capsys):
    case = tmp_path / "case.toml"
    case.write_text(
        """
[mesh]
file = "plane.msh"
build = { kind = "rectangle", lx = 0.4, ly = 0.2, size = 0.05, slope_deg = 30.0 }
[release]
expression = "where(x < 0.1, 0.02, 0.0)"
[material]
phi_bed = 20.0
[time]
end = 0.1
output_interval = 0.05
"""
    )
    assert main(["run", str(case), "--out", str(tmp_path / "out")]) == 0
    err = capsys.readouterr().err.splitlines()
    lines = [line for line in err if line.startswith("unsgran: t = ")]
    assert lines[0].startswith("unsgran: t = 0 s of 0.1 s (0 %)") and lines[0].endswith("started")
    assert re.fullmatch(
        r"unsgran: t = 0\.1 s of 0\.1 s \(100 %\), \d+ steps, wall 0:00:\d\d, done", lines[-1]
    )
    assert main(["run", str(case), "--out", str(tmp_path / "out2"), "--no-progress"]) == 0
    assert not [line for line in capsys.readouterr().err.splitlines() if line.startswith("unsgran: t = ")]
