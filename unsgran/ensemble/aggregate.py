"""Aggregate the members' ``result.nc`` into one UGRID NetCDF, a CSV table and hazard rasters.

Over the ``n`` *complete* members (failed ones are listed but not counted), per face:

- ``exceedance_probability`` (threshold, face) [1]: the fraction of members whose peak
  thickness ``h_max`` exceeds (>) each threshold [m];
- ``h_max_percentile`` (percentile, face) [m] and ``speed_max_percentile`` (percentile,
  face) [m/s]: percentiles of the members' ``h_max`` and ``speed_max`` (linear
  interpolation, ``numpy.percentile``).

Per member (dimension ``member``): each varied value, ``runout_length`` [m] (plan distance
from the highest point of the release to the farthest face whose ``h_max`` reaches the
member's ``[output] threshold``, default 1 % of the largest initial thickness, as for
``runout.gpkg``), ``deposit_volume`` [m^3] (volume in the domain at the last output),
``member_status``, ``member_attempts``, ``member_error`` and ``member_folder``.

The mesh topology variables (``mesh2d``, ``mesh2d_face_nodes``, node/face coordinates,
elevations and the CRS) are those of the members' result files, unchanged, and the file is
written with :func:`unsgran.io.ugrid.write_result` (atomically).
"""

from __future__ import annotations

import csv
import io
from pathlib import Path

import numpy as np
import xarray as xr

from unsgran.ensemble.execute import Outcome
from unsgran.ensemble.spec import EnsembleError, EnsembleSpec
from unsgran.io.atomic import write_text_atomic
from unsgran.io.ugrid import CRS_VAR, FACE_DIM, MESH, TOPOLOGY, read_result, write_result

ENSEMBLE_FILE = "ensemble.nc"
TABLE_FILE = "members.csv"


def variable_name(key: str) -> str:
    """NetCDF name of a varied case key: ``material.phi_bed`` -> ``material_phi_bed``."""
    return key.replace(".", "_")


def runout_length(ds: xr.Dataset, threshold: float) -> float:
    """Plan distance [m] from the release's highest face to the farthest face reached."""
    x, y, z = (ds[f"mesh2d_face_{c}"].values for c in "xyz")
    release = ds["h"].isel(time=0).values >= threshold
    reached = ds["h_max"].values >= threshold
    if not release.any() or not reached.any():
        return 0.0
    top = np.flatnonzero(release)[np.argmax(z[release])]
    return float(np.hypot(x[reached] - x[top], y[reached] - y[top]).max())


def member_metrics(ds: xr.Dataset) -> tuple[float, float]:
    """(runout length [m], deposit volume [m^3]) of one member's result."""
    from unsgran.io.export import default_threshold

    return runout_length(ds, default_threshold(ds)), float(ds["volume"].values[-1])


def _face_attrs(units: str, long_name: str, crs: bool) -> dict[str, str]:
    attrs = {"mesh": MESH, "location": "face", "units": units, "long_name": long_name}
    return attrs | ({"grid_mapping": CRS_VAR} if crs else {})


def aggregate(outcomes: list[Outcome], spec: EnsembleSpec, attrs: dict | None = None) -> xr.Dataset:
    """The ensemble dataset (see the module docstring) from the members' result files."""
    complete = [o for o in outcomes if o.status == "complete"]
    if not complete:
        raise EnsembleError("no member completed; nothing to aggregate (see the members' errors above)")
    h_max, speed_max, metrics = [], [], {}
    reference = None
    for o in complete:
        ds = read_result(o.folder / "result.nc")
        if reference is None:
            reference = ds
        elif ds.sizes[FACE_DIM] != reference.sizes[FACE_DIM] or not np.array_equal(
            ds["mesh2d_face_nodes"].values, reference["mesh2d_face_nodes"].values
        ):
            raise EnsembleError(f"{o.folder / 'result.nc'} is on another mesh than the other members")
        h_max.append(ds["h_max"].values)
        speed_max.append(ds["speed_max"].values)
        metrics[o.member.index] = member_metrics(ds)
    h_stack, s_stack = np.array(h_max), np.array(speed_max)
    thresholds = np.array(spec.thresholds)
    percentiles = np.array(spec.percentiles)
    probability = (h_stack[None, :, :] > thresholds[:, None, None]).mean(axis=1)
    crs = CRS_VAR in reference
    out = reference[[name for name in (*TOPOLOGY, CRS_VAR) if name in reference]].drop_vars(
        "time", errors="ignore"
    )
    out = out.assign_coords(
        threshold=("threshold", thresholds, {"units": "m", "long_name": "peak thickness threshold"}),
        percentile=("percentile", percentiles, {"units": "percent", "long_name": "percentile over members"}),
        member=("member", np.array([o.member.index for o in outcomes]), {"long_name": "member number"}),
    )
    n = len(complete)
    out["exceedance_probability"] = (
        ("threshold", FACE_DIM),
        probability,
        _face_attrs(
            "1", f"fraction of the {n} complete members whose peak thickness h_max exceeds threshold", crs
        ),
    )
    out["h_max_percentile"] = (
        ("percentile", FACE_DIM),
        np.percentile(h_stack, percentiles, axis=0),
        _face_attrs("m", "percentile of the members' peak flow thickness h_max", crs),
    )
    out["speed_max_percentile"] = (
        ("percentile", FACE_DIM),
        np.percentile(s_stack, percentiles, axis=0),
        _face_attrs("m s-1", "percentile of the members' peak speed speed_max", crs),
    )
    for v in spec.variations:
        out[variable_name(v.key)] = (
            "member",
            np.array([o.member.values[v.key] for o in outcomes], dtype=np.float64),
            {"case_key": v.key, "long_name": f"[{v.section}] {v.name} of the member"},
        )
    nan = (np.nan, np.nan)
    out["runout_length"] = (
        "member",
        np.array([metrics.get(o.member.index, nan)[0] for o in outcomes]),
        {"units": "m", "long_name": "plan distance from the release top to the farthest face reached"},
    )
    out["deposit_volume"] = (
        "member",
        np.array([metrics.get(o.member.index, nan)[1] for o in outcomes]),
        {"units": "m3", "long_name": "volume in the domain at the last output"},
    )
    out["member_status"] = ("member", np.array([o.status for o in outcomes], dtype=object), {})
    out["member_attempts"] = (
        "member",
        np.array([o.attempts for o in outcomes], dtype=np.int32),
        {"long_name": "runs done in this invocation (0: done before, reused)"},
    )
    out["member_error"] = ("member", np.array([o.error for o in outcomes], dtype=object), {})
    out["member_folder"] = ("member", np.array([o.folder.name for o in outcomes], dtype=object), {})
    keep = {k: reference.attrs[k] for k in ("dem_file", "dem_grid") if k in reference.attrs}
    out.attrs = {
        "Conventions": reference.attrs.get("Conventions", "CF-1.11 UGRID-1.0"),
        "title": "unsgran ensemble: exceedance probabilities and percentiles of peak thickness and speed",
        "source": reference.attrs.get("source", "unsgran"),
        "sample": spec.sample,
        "seed": spec.seed,
        "varied_keys": " ".join(spec.keys),
        "members": len(outcomes),
        "members_complete": n,
        "members_failed": sum(o.status == "failed" for o in outcomes),
        **keep,
        **(attrs or {}),
    }
    return out


def write_table(ds: xr.Dataset, spec: EnsembleSpec, path: Path) -> Path:
    """The per-member CSV (same values as the ``member`` variables of ``ds``)."""
    names = [variable_name(k) for k in spec.keys]
    columns = ["member", "folder", "status", "attempts", *spec.keys, "runout_length_m", "deposit_volume_m3"]
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow([*columns, "error"])
    for i in range(ds.sizes["member"]):
        row = [
            int(ds["member"].values[i]),
            ds["member_folder"].values[i],
            ds["member_status"].values[i],
            int(ds["member_attempts"].values[i]),
            *(repr(float(ds[n].values[i])) for n in names),
            repr(float(ds["runout_length"].values[i])),
            repr(float(ds["deposit_volume"].values[i])),
            ds["member_error"].values[i].splitlines()[0] if ds["member_error"].values[i] else "",
        ]
        writer.writerow(row)
    return write_text_atomic(path, buffer.getvalue())


def write_probability_rasters(ds: xr.Dataset, folder: Path, cell_size: float | None = None) -> list[Path]:
    """GeoTIFFs ``p_exceed_<threshold>m.tif`` of the exceedance probabilities.

    On a ``cell_size`` grid [m] over the mesh (default the mesh's resolution, aligned to the
    run's DEM cells), with the run's CRS (see :func:`unsgran.io.export.export_grid`).
    """
    from unsgran.io.export import export_grid, face_index, on_grid
    from unsgran.io.export_raster import NODATA, write_geotiff
    from unsgran.terrain.raster import Raster

    folder.mkdir(parents=True, exist_ok=True)
    grid = export_grid(ds, cell_size=cell_size)
    index = face_index(ds, grid)
    paths = []
    for i, threshold in enumerate(ds["threshold"].values):
        values = on_grid(ds["exceedance_probability"].values[i], index)
        raster = Raster(values, grid.x0, grid.y0, grid.dx, grid.dy, NODATA, grid.crs_wkt, "probability")
        tags = {
            "units": "1",
            "long_name": f"probability that the peak thickness exceeds {threshold:g} m",
            "members": str(ds.attrs["members_complete"]),
            "source": "unsgran ensemble",
        }
        paths.append(write_geotiff(folder / f"p_exceed_{threshold:g}m.tif", raster, tags=tags))
    return paths


def write_ensemble(ds: xr.Dataset, spec: EnsembleSpec, out: Path) -> list[Path]:
    """Write ``ensemble.nc`` and ``members.csv`` into ``out``; return their paths."""
    return [write_result(ds, out / ENSEMBLE_FILE), write_table(ds, spec, out / TABLE_FILE)]
