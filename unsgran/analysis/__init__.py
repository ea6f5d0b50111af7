"""Hazard analysis of a run along a path: runout, travel angles, profiles, volumes.

``unsgran analyse result.nc [--path LINE] [--threshold T] [--compare other.nc ...]``:

- :mod:`unsgran.analysis.run` reads what the analysis needs from result.nc;
- :mod:`unsgran.analysis.path` makes the path (a line file, or the centre-of-mass track)
  and projects points onto it;
- :mod:`unsgran.analysis.metrics` computes the numbers (plain functions on arrays);
- :mod:`unsgran.analysis.report` writes the table (CSV, Markdown), profiles and figures;
- :mod:`unsgran.analysis.cli` is the command.
"""

from unsgran.analysis.metrics import Analysis, analyse

__all__ = ["Analysis", "analyse"]
