"""The ``unsgran render`` sub-command: 3-D pictures, an animation and peak-field maps."""

from __future__ import annotations

import argparse
from pathlib import Path

from unsgran.argtypes import number_list
from unsgran.case import ANIMATIONS, default_of

_times = number_list("seconds", "0,10,30")


def register_cli(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "render",
        help="3-D images and an animation of the flow over the terrain, and maps of the peak fields",
        description=(
            "Render RESULT.nc off screen with pyvista: DIR/flow_t<time>s.png at --times, DIR/flow.mp4 "
            "(or .gif), and matplotlib maps DIR/maps/<field>.png with a scale bar. DIR defaults to "
            "render/ next to the result."
        ),
    )
    p.add_argument("result", type=Path, help="result.nc of a run")
    p.add_argument("--out", type=Path, help="output folder (default: RESULT's folder/render)")
    p.add_argument("--times", type=_times, help="output times of the images [s], e.g. 0,20,60")
    p.add_argument("--animation", choices=ANIMATIONS, default=default_of("output", "animation"))
    p.add_argument("--threshold", type=float, help="thickness [m] drawn as flow")
    p.add_argument(
        "--exaggeration",
        type=float,
        default=default_of("output", "exaggeration"),
        help="vertical exaggeration of terrain and flow",
    )
    p.add_argument(
        "--azimuth", type=float, help="camera direction seen from, degrees from east (default: auto)"
    )
    p.add_argument("--elevation", type=float, default=35.0, help="camera elevation angle [deg]")
    p.add_argument("--no-maps", action="store_true", help="skip the matplotlib maps")
    p.set_defaults(func=_render)
    return p


def _render(args: argparse.Namespace) -> int:
    from unsgran._extras import require_extra
    from unsgran.errors import CaseError

    require_extra("render", "unsgran render")
    from unsgran.viz.render import render_result

    if not args.result.is_file():
        raise CaseError(f"result file {args.result} does not exist")
    out = args.out if args.out is not None else args.result.parent / "render"
    written = render_result(
        args.result,
        out,
        times=args.times,
        animation=args.animation,
        threshold=args.threshold,
        exaggeration=args.exaggeration,
        azimuth_deg=args.azimuth,
        elevation_deg=args.elevation,
        maps=not args.no_maps,
    )
    for path in written:
        print(path)
    return 0
