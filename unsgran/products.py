"""The ``[output]`` products of a run, written next to its result.nc: hazard rasters and
the runout polygon, the ParaView series (:mod:`unsgran.io.export`) and the pictures
(:mod:`unsgran.viz.render`)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import xarray as xr

    from unsgran.case import Case


def write_outputs(case: Case, ds: xr.Dataset, folder: str | Path) -> list[Path]:
    """Write what ``case["output"]`` asks for from the run's dataset ``ds`` into ``folder``;
    return the files written. The exporters are imported only when asked for."""
    out = case["output"]
    threshold = out.get("threshold")
    written: list[Path] = []
    if out["rasters"] or out["vtu"]:
        from unsgran.io.export import export_result

        written += export_result(
            ds,
            folder,
            rasters=out["rasters"],
            vtu=out["vtu"],
            cell_size=out.get("raster_cell_size"),
            threshold=threshold,
            grid=out["raster_grid"],
        )
    if out["render"]:
        from unsgran.viz.render import render_result

        written += render_result(
            ds,
            Path(folder) / "render",
            times=out.get("render_times"),
            animation=out["animation"],
            threshold=threshold,
            exaggeration=out["exaggeration"],
        )
    return written
