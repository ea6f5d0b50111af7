"""The ``unsgran mesh`` sub-command: build a mesh, write it as .msh, print its size and quality."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np

from unsgran.errors import UnsgranError
from unsgran.geometry import paper
from unsgran.geometry._common import min_angles_deg
from unsgran.io.meshfile import write_mesh
from unsgran.mesh.raw import RawMesh

PROBLEMS = ("I", "II", "III", "IV", "V")


def _build_flume(args: argparse.Namespace) -> RawMesh:
    _reject_options(args, "flume", "obelisk", "lx", "ly", "slope")
    return paper.flume(args.problem or "I", args.size, verbose=args.verbose)


def _build_plane(args: argparse.Namespace) -> RawMesh:
    _reject_options(args, "plane", "lx", "ly", "slope")
    return paper.plane(args.problem or "I", args.size, args.obelisk, verbose=args.verbose)


def _build_rectangle(args: argparse.Namespace) -> RawMesh:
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
        help="build a mesh of the paper's chutes or a test rectangle",
        description=(
            "Build a triangle mesh and write it as gmsh .msh. Examples: "
            "'unsgran mesh flume --problem I -o flume.msh', "
            "'unsgran mesh plane --problem II --obelisk bump -o plane.msh', "
            "'unsgran mesh rectangle --lx 1 --ly 0.5 --size 0.02 --slope 30 -o rect.msh'."
        ),
    )
    parser.add_argument("kind", choices=tuple(BUILDERS), help="what to mesh")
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
    parser.set_defaults(func=run_mesh)
    return parser


def run_mesh(args: argparse.Namespace) -> int:
    """Build, write and summarise the mesh; 0 on success, 1 with a message on bad input."""
    try:
        raw = BUILDERS[args.kind](args)
        path = write_mesh(raw, args.output)
    except (UnsgranError, ValueError) as exc:
        print(f"unsgran mesh: error: {exc}", file=sys.stderr)
        return 1
    print(_summary(raw, path))
    return 0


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
        raise ValueError(f"{', '.join(given)} does not apply to 'mesh {kind}'")
