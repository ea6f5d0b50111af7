"""Ensembles of runs on dask: parameter sweeps and probabilistic hazard maps.

``unsgran ensemble CASE.toml --vary material.phi_bed=24:32:9`` (or an ``[ensemble]``
section) runs one ordinary run per member on a ``dask.distributed`` cluster and aggregates
the members into ``ensemble.nc``. Modules: :mod:`~unsgran.ensemble.spec` (what to vary),
:mod:`~unsgran.ensemble.members` (sampling, member cases), :mod:`~unsgran.ensemble.execute`
(dask), :mod:`~unsgran.ensemble.aggregate` (probabilities, percentiles, table, rasters),
:mod:`~unsgran.ensemble.workflow` (all of it) and :mod:`~unsgran.ensemble.cli`.
See docs/ensembles.md.
"""

__all__ = ["Ensemble", "EnsembleResult", "load_ensemble", "run_ensemble"]


def __getattr__(name: str):
    # The workflow (xarray, dask) is imported on first use, so that registering the
    # `unsgran ensemble` sub-command does not slow down `unsgran run` (benchmarks/startup.py).
    if name in __all__:
        from unsgran.ensemble import workflow

        return getattr(workflow, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
