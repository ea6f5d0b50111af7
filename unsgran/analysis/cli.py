"""The ``unsgran analyse`` sub-command: runout, travel angles and profiles along a path."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def register_cli(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "analyse",
        help="runout, travel angles, affected area, volumes and profiles along a path (table + figures)",
        description=(
            "Analyse a run along a path: the runout point (farthest point along the path where the peak "
            "thickness reached the threshold), the travel angle alpha from the release top to it, the "
            "centre-of-mass angle, the affected area, release and deposit volumes, and the peak thickness, "
            "speed and pressure along the path. Writes DIR/analysis.csv, analysis.md, profile_<run>.csv, "
            "path.geojson, profile.png and map_<run>.png. Example: 'unsgran analyse out/site/result.nc "
            "--path thalweg.geojson --threshold 0.1 --compare out/site_fine/result.nc' (docs/terrain.md)."
        ),
    )
    p.add_argument("result", type=Path, help="result.nc of a run")
    p.add_argument(
        "--path",
        type=Path,
        help="path line drawn downhill (GeoJSON, shapefile, GeoPackage); default: the centre-of-mass track",
    )
    p.add_argument(
        "--threshold",
        type=float,
        help="peak thickness [m] that counts as reached (default: the run's hazard threshold)",
    )
    p.add_argument(
        "--compare",
        type=Path,
        nargs="+",
        default=[],
        metavar="RESULT",
        help="more result.nc files, analysed along the same path, side by side",
    )
    p.add_argument("--out", type=Path, help="output folder (default: RESULT's folder/analysis)")
    p.set_defaults(func=_analyse)
    return p


def _analyse(args: argparse.Namespace) -> int:
    from unsgran._extras import require_extra

    require_extra("terrain", "unsgran analyse")
    from unsgran.analysis.metrics import analyse, com_path
    from unsgran.analysis.path import read_path
    from unsgran.analysis.report import table_markdown, write_report
    from unsgran.analysis.run import read_run
    from unsgran.errors import CaseError

    if args.threshold is not None and not args.threshold > 0:
        raise CaseError(f"--threshold must be > 0 m, got {args.threshold}")
    runs = [read_run(args.result)]
    runs += [read_run(path) for path in args.compare]
    _check_same_crs(runs, [args.result, *args.compare])
    if args.path is not None:
        line, source = read_path(args.path, runs[0].crs_wkt), f"line {args.path.name}"
    else:
        line, source = com_path(runs[0]), f"centre-of-mass track of {runs[0].name}"
    analyses = [analyse(run, line, args.threshold, source) for run in runs]
    for analysis in analyses:
        for note in analysis.notes:
            print(f"unsgran analyse: warning: {note}", file=sys.stderr)
    out = args.out if args.out is not None else args.result.parent / "analysis"
    written = write_report(analyses, runs, out)
    print(table_markdown(analyses), end="")
    for path in written:
        print(path)
    return 0


def _check_same_crs(runs, paths) -> None:
    from unsgran.errors import CaseError
    from unsgran.terrain.crs import describe, same_crs

    first = runs[0].crs_wkt
    for run, path in zip(runs[1:], paths[1:], strict=True):
        other = run.crs_wkt
        if (first is None) != (other is None) or (first is not None and not same_crs(first, other)):
            raise CaseError(
                f"{path}: in {describe(other) if other else 'no CRS'}, but {paths[0]} in "
                f"{describe(first) if first else 'no CRS'}; compare runs on the same terrain and CRS"
            )
