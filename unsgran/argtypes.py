"""Argument types shared by the sub-commands' parsers."""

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
