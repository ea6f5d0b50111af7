"""Argument types shared by the sub-commands' parsers."""

from __future__ import annotations

import argparse
from collections.abc import Callable


def number_list(what: str, example: str) -> Callable[[str], list[float]]:
    """An argparse type for comma-separated numbers; a bad entry is a usage error that says
    what was expected (``what``, e.g. "seconds") with an ``example``."""

    def parse(text: str) -> list[float]:
        try:
            return [float(t) for t in text.split(",") if t.strip()]
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"{text!r}: expected comma-separated {what}, e.g. {example}"
            ) from None

    return parse
