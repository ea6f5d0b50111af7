"""Progress of a run's simulated time: a tqdm bar on a terminal, log lines otherwise.

``progress`` (as taken by :func:`progress_bar`, ``unsgran.run`` and the time loops):

- ``None`` (the Python API's default): a bar when stderr is a terminal, else nothing;
- ``True`` (``unsgran run``'s default, ``--progress``): a bar on a terminal, else
  :class:`ProgressLog` lines (nohup, a log file, a batch job);
- ``False`` (``--no-progress``, ``-q``): nothing.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable
from typing import TextIO

#: A log line when the simulated time has advanced this many percent of the run ...
LOG_PERCENT = 1.0
#: ... and at least this many wall-clock seconds have passed since the previous line
#: (whichever is rarer), plus a first and a last line.
LOG_INTERVAL = 60.0


def _clock(seconds: float) -> str:
    """Wall time as h:mm:ss."""
    seconds = max(0, round(seconds))
    return f"{seconds // 3600}:{seconds % 3600 // 60:02d}:{seconds % 60:02d}"


class ProgressLog:
    """Plain progress lines for a stderr that is not a terminal (tqdm's ``update``/``close``/``n``).

    total : simulated end time [s]; initial : simulated time at the start [s] (a resumed
    run); steps : returns the steps taken so far; percent, interval : see
    :data:`LOG_PERCENT` and :data:`LOG_INTERVAL`; stream : where lines go (stderr);
    clock : wall clock [s] (``time.perf_counter``).

    A line reads ``unsgran: t = 12.5 s of 50 s (25 %), 1840 steps, wall 0:01:02, about
    0:03:06 left``.
    """

    def __init__(
        self,
        total: float,
        initial: float = 0.0,
        steps: Callable[[], int] | None = None,
        percent: float = LOG_PERCENT,
        interval: float = LOG_INTERVAL,
        stream: TextIO | None = None,
        clock: Callable[[], float] = time.perf_counter,
    ):
        self.total = float(total)
        self.n = float(initial)
        self._initial = float(initial)
        self._steps = steps
        self._step = percent / 100.0 * self.total
        self._interval = interval
        self._stream = stream
        self._clock = clock
        self._start = clock()
        self._last_time, self._last_wall = self.n, self._start
        self.lines = 0
        self._write("started")

    def update(self, delta: float) -> None:
        """Advance the simulated time by ``delta`` [s]; write a line when one is due."""
        self.n += delta
        now = self._clock()
        if self.n - self._last_time >= self._step and now - self._last_wall >= self._interval:
            self._write()

    def close(self) -> None:
        """The last line (where the run stopped)."""
        self._write("stopped" if self.n < self.total * (1 - 1e-9) else "done")

    def _write(self, state: str = "") -> None:
        now = self._clock()
        wall = now - self._start
        fraction = self.n / self.total if self.total > 0 else 1.0
        parts = [f"t = {self.n:.6g} s of {self.total:.6g} s ({100 * fraction:.0f} %)"]
        if self._steps is not None:
            parts.append(f"{self._steps()} steps")
        parts.append(f"wall {_clock(wall)}")
        done = self.n - self._initial
        if not state and done > 0:
            parts.append(f"about {_clock(wall * (self.total - self.n) / done)} left")
        if state:
            parts.append(state)
        stream = self._stream if self._stream is not None else sys.stderr
        print("unsgran: " + ", ".join(parts), file=stream, flush=True)
        self._last_time, self._last_wall = self.n, now
        self.lines += 1


def progress_bar(
    total: float,
    initial: float = 0.0,
    progress: bool | None = None,
    steps: Callable[[], int] | None = None,
):
    """A progress display over the simulated time [s] from ``initial`` to ``total``, or None.

    A tqdm bar when stderr is a terminal and ``progress`` is not False; a
    :class:`ProgressLog` when stderr is not a terminal and ``progress`` is True; None
    otherwise, and when there is no time to show. ``steps`` returns the steps taken so far
    (shown in the log lines).
    """
    if progress is False or total <= 0 or not math.isfinite(total):
        return None
    if not sys.stderr.isatty():
        return ProgressLog(total, initial, steps) if progress else None
    from tqdm import tqdm  # lazily: not on the import path of every run

    return tqdm(
        total=total,
        initial=initial,
        unit="s",
        bar_format="{l_bar}{bar}| {n:.3f}/{total:.3f} s [{elapsed}<{remaining}]",
    )
