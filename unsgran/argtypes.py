"""Argument types and options shared by the sub-commands' parsers."""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable


def number_list(what: str, example: str) -> Callable[[str], list[float]]:
    """An argparse type for comma-separated finite numbers; a bad entry (also NaN or an
    infinity) is a usage error that says what was expected (``what``, e.g. "seconds") with
    an ``example``."""

    def parse(text: str) -> list[float]:
        try:
            values = [float(t) for t in text.split(",") if t.strip()]
        except ValueError:
            values = None
        # NaN and infinities are no times, thresholds or percentiles anyone means
        if values is None or not all(math.isfinite(v) for v in values):
            raise argparse.ArgumentTypeError(
                f"{text!r}: expected comma-separated finite {what}, e.g. {example}"
            ) from None
        return values

    return parse


def add_progress_options(p: argparse.ArgumentParser, default: bool | None = True) -> None:
    """``--progress/--no-progress`` (and ``-q``, the same as ``--no-progress``) on ``p``."""
    p.add_argument(
        "--progress",
        action=argparse.BooleanOptionalAction,
        default=default,
        help="show progress: a bar on a terminal, else a log line per percent of the simulated "
        "time (at most one a minute) with time, steps and wall time (default: on)",
    )
    p.add_argument("-q", "--quiet", action="store_true", help="no progress (same as --no-progress)")


def progress_choice(args: argparse.Namespace) -> bool | None:
    """The ``progress`` argument of the run functions from the parsed options."""
    return False if args.quiet else args.progress
