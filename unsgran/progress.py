"""The progress bar of a run's simulated time (tqdm, only on a terminal by default)."""

from __future__ import annotations

import math
import sys


def progress_bar(total: float, initial: float = 0.0, progress: bool | None = None):
    """A tqdm bar over the simulated time [s] from ``initial`` to ``total``, or None: when
    ``progress`` is False, when it is None and stderr is not a terminal, or when there is
    no time to show."""
    if progress is None:
        progress = sys.stderr.isatty()
    if not progress or total <= 0 or not math.isfinite(total):
        return None
    from tqdm import tqdm  # lazily: not on the import path of every run

    return tqdm(
        total=total,
        initial=initial,
        unit="s",
        bar_format="{l_bar}{bar}| {n:.3f}/{total:.3f} s [{elapsed}<{remaining}]",
    )
