"""An ensemble end to end: case file -> members -> runs on dask -> ``ensemble.nc`` and friends.

Writes into ``out``::

    members/member-<hash>/result.nc   one ordinary run per member (plus its [output] files)
    ensemble.nc                       UGRID: exceedance probabilities, percentiles, member table
    members.csv                       the member table
    rasters/p_exceed_<t>m.tif         probability maps, when the run has a DEM or CRS (or cell_size)
"""

from __future__ import annotations

import tomllib
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import xarray as xr

from unsgran._extras import require_extra
from unsgran.case import Case
from unsgran.ensemble import aggregate, execute
from unsgran.ensemble.members import Member, plan_members
from unsgran.ensemble.spec import EnsembleError, EnsembleSpec, ensemble_spec
from unsgran.errors import CaseError


@dataclass
class Ensemble:
    """A planned ensemble: its spec, its members and the file it came from."""

    source: str
    spec: EnsembleSpec
    members: list[Member]
    base_case: Case  # the file's case without variations


@dataclass
class EnsembleResult:
    """What :func:`run_ensemble` did: outcomes per member and the files written."""

    ensemble: Ensemble
    outcomes: list[execute.Outcome]
    dataset: xr.Dataset | None
    written: list[Path] = field(default_factory=list)

    @property
    def failed(self) -> list[execute.Outcome]:
        return [o for o in self.outcomes if o.status == "failed"]


def load_ensemble(path: str | Path, **options) -> Ensemble:
    """Read a case file with an optional ``[ensemble]`` section; ``options`` as for
    :func:`unsgran.ensemble.spec.ensemble_spec` (``vary``, ``sample``, ``members``, ...)."""
    path = Path(path)
    source = str(path)
    try:
        data = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise CaseError(f"case file {path} does not exist") from None
    except OSError as err:
        raise CaseError(f"cannot read case file {path}: {err}") from None
    except tomllib.TOMLDecodeError as err:
        raise CaseError(f"{path}: not valid TOML: {err}") from None
    section = data.pop("ensemble", None)
    if section is not None and not isinstance(section, dict):
        raise EnsembleError(f"{source}: [ensemble] must be a table")
    spec = ensemble_spec(section, source, **options)
    base_dir = path.resolve().parent
    base = Case.from_dict(data, base_dir=base_dir, source=source)
    return Ensemble(source, spec, plan_members(data, base_dir, source, spec), base)


def run_ensemble(
    ensemble: Ensemble,
    out: str | Path,
    scheduler: str | None = None,
    workers: int | None = None,
    progress: bool | None = None,
    rasters: bool = True,
    cell_size: float | None = None,
    log: Callable[[str], None] | None = None,
) -> EnsembleResult:
    """Run the members not yet done, then aggregate every complete member.

    ``scheduler``: address of an existing dask cluster; otherwise a LocalCluster of
    ``workers`` processes (default: cores). ``rasters``: write the probability GeoTIFFs
    when the members have a DEM grid or a CRS, or when ``cell_size`` [m] is given.
    """
    require_extra("ensemble", "run_ensemble")
    if rasters and cell_size is not None:
        require_extra("terrain", "run_ensemble(rasters=True, cell_size=...), the probability GeoTIFFs")
    out = Path(out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    _prepare_mesh(ensemble.base_case)  # once, here: members running at once must not all build it

    def client():
        return execute.dask_client(scheduler, workers)

    # A LocalCluster's workers share this machine's kernel cache: fill it once, here.
    warm = execute.compile_kernels if scheduler is None else None
    outcomes = execute.execute(
        ensemble.members, out, client, retries=ensemble.spec.retries, progress=progress, log=log, warm=warm
    )
    if not any(o.status == "complete" for o in outcomes):
        return EnsembleResult(ensemble, outcomes, None)
    ds = aggregate.aggregate(
        outcomes,
        ensemble.spec,
        attrs={"ensemble_file": ensemble.source, "case": ensemble.base_case.to_toml()},
    )
    written = aggregate.write_ensemble(ds, ensemble.spec, out)
    if rasters and ("dem_grid" in ds.attrs or aggregate.CRS_VAR in ds or cell_size is not None):
        written += aggregate.write_probability_rasters(ds, out / "rasters", cell_size)
    return EnsembleResult(ensemble, outcomes, ds, written)


def _prepare_mesh(case: Case) -> None:
    """Build ``[mesh] file`` from ``[mesh] build`` if it is missing."""
    if case.path(case["mesh"]["file"]).exists():
        return
    from unsgran.runner import load_raw_mesh

    load_raw_mesh(case)
