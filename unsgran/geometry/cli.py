"""The ``unsgran mesh`` sub-command: build a mesh, write it as .msh, print its size and quality."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np

from unsgran.errors import UnsgranError
from unsgran.geometry._common import min_angles_deg
from unsgran.geometry.limits import DEFAULT_MAX_ELEMENTS, check_build
from unsgran.io.meshfile import write_mesh
from unsgran.mesh.raw import RawMesh

PROBLEMS = ("I", "II", "III", "IV", "V")


def _build_flume(args: argparse.Namespace) -> RawMesh:
    from unsgran.geometry import paper  # gmsh: imported when a mesh is built

    _reject_options(args, "flume", "obelisk", "lx", "ly", "slope")
    return paper.flume(args.problem or "I", args.size, verbose=args.verbose)


def _build_plane(args: argparse.Namespace) -> RawMesh:
    from unsgran.geometry import paper  # gmsh: imported when a mesh is built

    _reject_options(args, "plane", "lx", "ly", "slope")
    return paper.plane(args.problem or "I", args.size, args.obelisk, verbose=args.verbose)


def _build_rectangle(args: argparse.Namespace) -> RawMesh:
    from unsgran.geometry import paper  # gmsh: imported when a mesh is built

    _reject_options(args, "rectangle", "problem", "obelisk")
    missing = [f"--{name}" for name in ("lx", "ly", "size") if getattr(args, name) is None]
    if missing:
        raise ValueError(f"mesh rectangle needs {', '.join(missing)}")
    slope = args.slope or 0.0
    return paper.rectangle(args.lx, args.ly, args.size, slope_deg=slope, verbose=args.verbose)


# One builder per positional ``kind``; a new kind (e.g. a DEM terrain) is one more entry
# here plus its options in ``register_cli``.
BUILDERS: dict[str, Callable[[argparse.Namespace], RawMesh]] = {
    "flume": _build_flume,
    "plane": _build_plane,
    "rectangle": _build_rectangle,
}


def register_cli(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add the ``mesh`` sub-command to ``subparsers``; its handler is ``args.func``."""
    parser = subparsers.add_parser(
        "mesh",
        help="build a mesh of the paper's chutes, a test rectangle, or real terrain (--dem)",
        description=(
            "Build a triangle mesh and write it as gmsh .msh. Examples: "
            "'unsgran mesh flume --problem I -o flume.msh', "
            "'unsgran mesh plane --problem II --obelisk bump -o plane.msh', "
            "'unsgran mesh rectangle --lx 1 --ly 0.5 --size 0.02 --slope 30 -o rect.msh', "
            "'unsgran mesh --dem dem.tif --outline outline.geojson --release release.geojson --size 40 "
            "--refine-release 20 -o site.msh' (docs/terrain.md)."
        ),
    )
    parser.add_argument("kind", nargs="?", choices=tuple(BUILDERS), help="what to mesh (omit it with --dem)")
    parser.add_argument("--problem", choices=PROBLEMS, help="paper problem (default I)")
    parser.add_argument("--obelisk", choices=("hole", "bump"), help="plane: problem IV obstacle")
    parser.add_argument(
        "--size", type=float, help="target triangle edge length [m] (chutes: paper resolution)"
    )
    parser.add_argument("--lx", type=float, help="rectangle: length along x [m]")
    parser.add_argument("--ly", type=float, help="rectangle: width along y [m]")
    parser.add_argument("--slope", type=float, help="rectangle: inclination [degrees]")
    parser.add_argument("-o", "--output", type=Path, required=True, help="output .msh file")
    parser.add_argument("-v", "--verbose", action="store_true", help="show gmsh's log")
    _add_terrain_options(parser)
    parser.set_defaults(func=run_mesh)
    return parser


# Options of the DEM mode: (flag, argparse keywords). ``dest`` names are the flag's.
TERRAIN_OPTIONS = {
    "--dem": dict(type=Path, help="DEM raster (GeoTIFF, ESRI ASCII): mesh real terrain"),
    "--outline": dict(
        type=Path,
        help="domain outline polygon (GeoJSON, shapefile, GeoPackage), or 'valid-data': the DEM's data area",
    ),
    "--outline-margin": dict(
        type=float, help="with --outline valid-data: keep this far [m] inside the data edge (default 0)"
    ),
    "--release": dict(type=Path, help="release area polygon(s): mesh finer in and around it"),
    "--obstacle": dict(type=Path, action="append", help="obstacle polygons, cut out as holes (repeatable)"),
    "--open": dict(type=Path, help="lines/polygons marking the open stretches of the outline"),
    "--inflow": dict(type=Path, help="lines/polygons marking the inflow stretches of the outline"),
    "--refine-release": dict(type=float, help="edge length inside the release area [m]"),
    "--refine-distance": dict(type=float, help="distance over which sizes grow back [m] (default 4 x size)"),
    "--steep-angle": dict(type=float, help="with --steep-size: refine where steeper than this [deg]"),
    "--steep-size": dict(type=float, help="edge length on terrain steeper than --steep-angle [m]"),
    "--max-turn": dict(type=float, help="refine curved terrain: max change of bed normal per edge [deg]"),
    "--path": dict(type=Path, help="a path line (GeoJSON, shapefile, GeoPackage): mesh finer along it"),
    "--refine-path": dict(type=float, help="edge length along --path [m]"),
    "--path-margin": dict(type=float, help="distance from --path refined [m] (default 5 x --refine-path)"),
    "--footprint": dict(
        type=Path, help="result.nc of an earlier run: mesh finer where its h_max reached the threshold"
    ),
    "--refine-footprint": dict(type=float, help="edge length in the --footprint [m]"),
    "--footprint-margin": dict(
        type=float, help="distance beyond the footprint refined [m] (default 5 x --refine-footprint)"
    ),
    "--footprint-threshold": dict(
        type=float, help="h_max [m] that counts as reached (default: the earlier run's hazard threshold)"
    ),
    "--max-elements": dict(
        type=int,
        help=f"refuse meshes (any kind) estimated above this many triangles ({DEFAULT_MAX_ELEMENTS:,})",
    ),
    "--crs": dict(help="CRS of a DEM whose file has none, e.g. EPSG:32632, or 'local' (metres, no CRS)"),
    "--reproject": dict(
        nargs="?",
        const=True,
        default=False,
        help="warp a geographic DEM to its UTM zone (or to the CRS given, e.g. EPSG:32616)",
    ),
}


def _add_terrain_options(parser: argparse.ArgumentParser) -> None:
    group = parser.add_argument_group(
        "real terrain",
        "unsgran mesh --dem DEM --outline POLY|valid-data [--release POLY] [--obstacle POLY ...] --size S "
        "[--refine-release S2] [--path LINE --refine-path S3] [--footprint RESULT.nc --refine-footprint S4] "
        "-o MESH.msh: sizes are plan-view edge lengths [m]; the triangle count is estimated first; writes "
        "MESH.msh and its CRS as MESH.msh.prj. Boundary groups: 'outline' (or 'open'/'inflow'/'wall' "
        "with --open/--inflow), 'obstacle'.",
    )
    for flag, kwargs in TERRAIN_OPTIONS.items():
        group.add_argument(flag, **kwargs)


def _terrain_given(args: argparse.Namespace) -> list[str]:
    given = []
    for flag in TERRAIN_OPTIONS:
        value = getattr(args, flag[2:].replace("-", "_"), None)
        if value not in (None, False):
            given.append(flag)
    return given


def _build_terrain(args: argparse.Namespace):
    from unsgran.geometry.terrain import SizeSpec
    from unsgran.geometry.terrain_files import Refinements, terrain_mesh_from_files

    _reject_options(args, "--dem", "problem", "obelisk", "lx", "ly", "slope")
    missing = [flag for flag, value in (("--outline", args.outline), ("--size", args.size)) if value is None]
    if missing:
        raise ValueError(f"mesh --dem needs {', '.join(missing)}")
    if args.refine_release is not None and args.release is None:
        raise ValueError("--refine-release needs --release")
    spec = SizeSpec(
        size=args.size,
        refine_release=args.refine_release,
        refine_distance=args.refine_distance,
        steep_angle_deg=args.steep_angle,
        steep_size=args.steep_size,
        max_turn_deg=args.max_turn,
    )
    refinements = Refinements(
        path=args.path,
        path_size=args.refine_path,
        path_margin=args.path_margin,
        footprint=args.footprint,
        footprint_size=args.refine_footprint,
        footprint_margin=args.footprint_margin,
        footprint_threshold=args.footprint_threshold,
    )
    refinements.check({field: "--" + field for field in ("path", "footprint")} | CLI_NAMES)
    if args.max_elements is not None and args.max_elements < 1:
        raise ValueError(f"--max-elements must be >= 1, got {args.max_elements}")
    return terrain_mesh_from_files(
        args.dem,
        args.outline,
        spec,
        release=args.release,
        obstacles=args.obstacle or (),
        open_boundary=args.open,
        inflow_boundary=args.inflow,
        crs=args.crs,
        reproject=args.reproject,
        verbose=args.verbose,
        outline_margin=args.outline_margin,
        refinements=refinements,
        max_elements=args.max_elements or DEFAULT_MAX_ELEMENTS,
        log=lambda text: print(f"unsgran mesh: {text}", flush=True),
    )


#: Refinements fields -> command-line options, for messages.
CLI_NAMES = {
    "path_size": "--refine-path",
    "path_margin": "--path-margin",
    "footprint_size": "--refine-footprint",
    "footprint_margin": "--footprint-margin",
    "footprint_threshold": "--footprint-threshold",
}


def run_mesh(args: argparse.Namespace) -> int:
    """Build, write and summarise the mesh; 0 on success, 1 with a message on bad input."""
    try:
        if args.dem is not None:
            if args.kind is not None:
                raise ValueError(f"give either a kind ({args.kind}) or --dem, not both")
            from unsgran._extras import require_extra

            require_extra("terrain", "--dem (meshing real terrain)")
            from unsgran.geometry.terrain_files import write_terrain_mesh

            terrain = _build_terrain(args)
            path = write_terrain_mesh(terrain, args.output)
            print(_summary(terrain.raw, path))
            where = f"CRS written to {path}.prj" if terrain.crs_wkt else "no CRS (local coordinates)"
            print(f"  quality: {terrain.summary()}; {where}")
            return 0
        if args.kind is None:
            raise ValueError("give what to mesh (flume, plane, rectangle) or --dem DEM --outline POLY")
        if given := [flag for flag in _terrain_given(args) if flag not in ("--dem", "--max-elements")]:
            raise ValueError(f"{', '.join(given)} need --dem")
        _check_arguments(args)
        raw = BUILDERS[args.kind](args)
        path = write_mesh(raw, args.output)
    except (UnsgranError, ValueError) as exc:
        print(f"unsgran mesh: error: {exc}", file=sys.stderr)
        return 1
    print(_summary(raw, path))
    return 0


def _check_arguments(args: argparse.Namespace) -> None:
    """The numbers given, before gmsh sees them (:mod:`unsgran.geometry.limits`)."""
    build = {
        name: value
        for name, value in (("size", args.size), ("lx", args.lx), ("ly", args.ly), ("slope_deg", args.slope))
        if value is not None
    }
    if args.obelisk is not None:
        build["obelisk"] = args.obelisk
    if args.max_elements is not None:
        build["max_elements"] = args.max_elements
    try:
        check_build(args.kind, build, f"mesh {args.kind}", option="--max-elements")
    except UnsgranError as err:
        raise ValueError(str(err)) from None


def _summary(raw: RawMesh, path: Path) -> str:
    counts = np.bincount(raw.boundary_tags, minlength=len(raw.boundary_names))
    groups = ", ".join(f"{name} ({n})" for name, n in zip(raw.boundary_names, counts, strict=True))
    min_angle = float(min_angles_deg(raw.nodes, raw.triangles).min())
    return (
        f"{path}: {len(raw.nodes)} nodes, {len(raw.triangles)} triangles, "
        f"min angle {min_angle:.1f}°; boundary edges: {groups}"
    )


def _reject_options(args: argparse.Namespace, kind: str, *names: str) -> None:
    """Options that do not apply to ``kind`` are errors, not silently ignored."""
    given = [f"--{name}" for name in names if getattr(args, name) is not None]
    if given:
        what = kind if kind.startswith("--") else f"'mesh {kind}'"
        raise ValueError(f"{', '.join(given)} does not apply to {what}")
