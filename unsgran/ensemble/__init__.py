"""Ensembles of runs on dask: parameter sweeps and probabilistic hazard maps.

``unsgran ensemble CASE.toml --vary material.phi_bed=24:32:9`` (or an ``[ensemble]``
section) runs one ordinary run per member on a ``dask.distributed`` cluster and aggregates
the members into ``ensemble.nc``. Modules: :mod:`~unsgran.ensemble.spec` (what to vary),
:mod:`~unsgran.ensemble.members` (sampling, member cases), :mod:`~unsgran.ensemble.execute`
(dask), :mod:`~unsgran.ensemble.aggregate` (probabilities, percentiles, table, rasters),
:mod:`~unsgran.ensemble.workflow` (all of it) and :mod:`~unsgran.ensemble.cli`.
See docs/ensembles.md.
"""

from unsgran.ensemble.workflow import Ensemble, EnsembleResult, load_ensemble, run_ensemble

__all__ = ["Ensemble", "EnsembleResult", "load_ensemble", "run_ensemble"]
