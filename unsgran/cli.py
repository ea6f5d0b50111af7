"""Command line: ``unsgran run | check | mesh | export | render | paper | ensemble | analyse``."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from unsgran._extras import missing_extra
from unsgran.argtypes import add_progress_options, progress_choice
from unsgran.errors import MissingExtra, RunInterrupted, UnsgranError

#: The extra each sub-command's optional packages come from, named when a package is
#: missing (unsgran/_extras.py); run and check need one only for what a case asks for.
COMMAND_EXTRAS = {
    "export": "terrain",
    "analyse": "terrain",
    "mesh": "terrain",
    "render": "render",
    "paper": "paper",
    "ensemble": "ensemble",
}


def _run(args: argparse.Namespace) -> int:
    from unsgran.runner import run

    if args.case is None and args.resume is None:
        raise UnsgranError("give a case file, or --resume DIR to continue an unfinished run")
    if args.resume is not None and args.out is not None and args.out != args.resume:
        raise UnsgranError(f"--resume {args.resume} writes into {args.resume}; leave out --out {args.out}")
    out = args.resume or (args.out if args.out is not None else Path("out") / Path(args.case).stem)
    ds = run(
        args.case,
        out_dir=out,
        progress=progress_choice(args),
        resume=args.resume is not None,
        allow_outside=args.allow_outside,
    )
    a = ds.attrs
    print(
        f"{args.case or a['case_file']}: {a['steps']} steps to t = {a['end_time_s']:.4g} s "
        f"in {a['solver_wall_time_s']:.2f} s "
        f"(time loop), relative volume error {a['relative_volume_error']:.2e}, "
        f"{'at rest' if a['at_rest'] else 'still moving'}; wrote {out / 'result.nc'}"
    )
    return 0


def _check(args: argparse.Namespace) -> int:
    from unsgran.runner import prepare

    p = prepare(args.case, allow_outside=args.allow_outside)
    print(f"{args.case}: OK — {p.mesh.summary()}; initial volume {p.initial_volume:.6g} m^3")
    return 0


ALLOW_OUTSIDE_HELP = (
    "let [mesh] build write the mesh file outside the case's folder and --out (docs/case-file.md, Paths)"
)


def parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="unsgran", description="Shallow granular flows on triangle meshes")
    sub = ap.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="run a case file and write DIR/result.nc")
    r.add_argument("case", type=Path, nargs="?", help="case TOML file (optional with --resume)")
    r.add_argument("--out", type=Path, help="output folder (default out/<case name>)")
    r.add_argument(
        "--resume",
        type=Path,
        metavar="DIR",
        help="continue the unfinished run in DIR from DIR/checkpoint.npz (bit-identical result)",
    )
    add_progress_options(r)
    r.add_argument("--allow-outside", action="store_true", help=ALLOW_OUTSIDE_HELP)
    r.set_defaults(func=_run)
    c = sub.add_parser("check", help="validate a case (files, keys, mesh) without running it")
    c.add_argument("case", type=Path)
    c.add_argument("--allow-outside", action="store_true", help=ALLOW_OUTSIDE_HELP)
    c.set_defaults(func=_check)
    from unsgran.geometry.cli import register_cli

    register_cli(sub)
    from unsgran.io.export_cli import register_cli as register_export
    from unsgran.viz.cli import register_cli as register_render

    register_export(sub)
    register_render(sub)
    try:
        from unsgran.paper.cli import register_cli as register_paper
    except ImportError:  # pragma: no cover - an install without unsgran.paper keeps the other commands
        pass
    else:
        register_paper(sub)
    from unsgran.ensemble.cli import register_cli as register_ensemble

    register_ensemble(sub)
    from unsgran.analysis.cli import register_cli as register_analyse

    register_analyse(sub)
    return ap


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except RunInterrupted as err:  # SIGINT / SIGTERM: outputs so far and a checkpoint were saved
        print(f"unsgran {args.command}: {err}", file=sys.stderr)
        return err.exit_code
    except MissingExtra as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    except UnsgranError as err:
        print(f"unsgran {args.command}: error: {err}", file=sys.stderr)
        return 2
    except ImportError as err:  # an optional package no require() asked for first
        missing = missing_extra(err, f"unsgran {args.command}", COMMAND_EXTRAS.get(args.command))
        if missing is None:
            raise
        print(f"error: {missing}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as err:  # a second signal, or Ctrl-C before a run's loop started
        print(f"unsgran {args.command}: interrupted", file=sys.stderr)
        return 128 + int(getattr(err, "signum", 2))


if __name__ == "__main__":
    sys.exit(main())
