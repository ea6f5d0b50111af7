"""The ``unsgran export`` sub-command: hazard rasters, runout polygon and ParaView files."""

from __future__ import annotations

import argparse
from pathlib import Path

from unsgran.case import RASTER_GRIDS, default_of


def register_cli(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "export",
        help="hazard GeoTIFFs, runout GeoPackage and a ParaView series from a result.nc",
        description=(
            "Write DIR/rasters/{peak_thickness,peak_speed,peak_pressure,deposit_thickness,arrival_time}.tif "
            "and DIR/rasters/runout.gpkg on a grid at the mesh's resolution aligned to the run's DEM "
            "(or --cell-size, --raster-grid dem for the DEM's own cells, or --dem), and "
            "DIR/paraview/result.pvd + .vtu files. DIR defaults to the result's folder."
        ),
    )
    p.add_argument("result", type=Path, help="result.nc of a run")
    p.add_argument("--out", type=Path, help="output folder (default: the result's folder)")
    p.add_argument("--dem", type=Path, help="put the rasters on this DEM's grid (default: the run's DEM)")
    p.add_argument(
        "--cell-size",
        type=float,
        help="raster cell [m] (default: the mesh's resolution, half its median edge)",
    )
    p.add_argument(
        "--raster-grid",
        choices=RASTER_GRIDS,
        default=default_of("output", "raster_grid"),
        help="mesh: cells at the mesh's resolution (default); dem: the run's DEM cells",
    )
    p.add_argument("--threshold", type=float, help="thickness [m] that counts as reached (runout, arrival)")
    p.add_argument("--no-rasters", action="store_true", help="skip the GeoTIFFs and the runout polygon")
    p.add_argument("--no-vtu", action="store_true", help="skip the ParaView series")
    p.set_defaults(func=_export)
    return p


def _export(args: argparse.Namespace) -> int:
    from unsgran._extras import require_extra

    if not args.no_rasters:
        require_extra("terrain", "unsgran export")
    from unsgran.io.export import export_result

    out = args.out if args.out is not None else args.result.parent
    written = export_result(
        args.result,
        out,
        rasters=not args.no_rasters,
        vtu=not args.no_vtu,
        dem=args.dem,
        cell_size=args.cell_size,
        threshold=args.threshold,
        grid=args.raster_grid,
    )
    for path in written:
        print(path)
    return 0
