"""Hazard analysis of a run along a path: runout, travel angles, profiles, volumes.

``unsgran analyse result.nc [--path LINE] [--threshold T] [--compare other.nc ...]``:

- :mod:`unsgran.analysis.run` reads what the analysis needs from result.nc;
- :mod:`unsgran.analysis.path` makes the path (a line file, or the centre-of-mass track)
  and projects points onto it;
- :mod:`unsgran.analysis.metrics` computes the numbers (plain functions on arrays);
- :mod:`unsgran.analysis.report` writes the table (CSV, Markdown), profiles and figures;
- :mod:`unsgran.analysis.cli` is the command.
"""

__all__ = ["Analysis", "analyse"]


def __getattr__(name: str):
    # The analysis needs the terrain extra (shapely, pyogrio, matplotlib): imported on first
    # use, so that registering `unsgran analyse` works on the core install.
    if name in __all__:
        from unsgran._extras import require_extra

        require_extra("terrain", f"unsgran.analysis.{name}")
        from unsgran.analysis import metrics

        return getattr(metrics, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
