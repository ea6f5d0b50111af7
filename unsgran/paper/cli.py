"""``unsgran paper``: run the paper's five problems with both schemes, write figures and report."""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

from unsgran.argtypes import add_progress_options
from unsgran.paper import cases

STUDIES = ("grid", "orientation")


def _list(text: str) -> list[str]:
    return [t.strip() for t in text.split(",") if t.strip()]


def _scheme(name: str) -> str:
    aliases = {"wp": "wave-propagation", "fs": "fractional-step"}
    return aliases.get(name.lower(), name)


def register_cli(subparsers) -> None:
    """Add the ``paper`` sub-command to the main CLI's sub-parsers."""
    p = subparsers.add_parser(
        "paper",
        help="reproduce Vollmöller (2004): five problems x two schemes -> OUT/report.md",
        description="Run the paper's test problems I-V (IV with the obelisk as a hole and as a bump) "
        "with the wave-propagation and the fractional-step scheme, plus a grid study and a mesh-orientation "
        "check of problem I; write OUT/<problem>/<scheme>/result.nc, figures and OUT/report.md.",
    )
    p.add_argument("--out", type=Path, default=Path("paper-out"), help="output folder (default paper-out)")
    p.add_argument("--quick", action="store_true", help="coarse meshes: everything in a minute or two")
    p.add_argument(
        "--problems",
        type=_list,
        default=list(cases.PROBLEMS),
        help=f"comma-separated subset of {','.join(cases.PROBLEMS)} (default: all)",
    )
    p.add_argument(
        "--schemes",
        type=lambda t: [_scheme(s) for s in _list(t)],
        default=list(cases.SCHEMES),
        help="comma-separated: wave-propagation (wp), fractional-step (fs); default both",
    )
    p.add_argument("--no-studies", action="store_true", help="skip the grid study and the orientation check")
    p.add_argument(
        "--jobs",
        type=int,
        default=os.cpu_count() or 1,
        help="runs at the same time, each in its own process (default: the number of cores)",
    )
    p.add_argument("--threads", type=int, default=None, help="Numba threads per run (default cores / jobs)")
    p.add_argument("--reuse", action="store_true", help="keep results whose case has not changed")
    p.add_argument(
        "--report-only",
        action="store_true",
        help="no runs: remeasure the results in OUT/runs.json, redo figures and report",
    )
    add_progress_options(p, default=None)  # default: bars on a terminal only
    p.set_defaults(func=handler)


def handler(args: argparse.Namespace) -> int:
    """Run (or reuse) everything, then write the report; 0 if no run failed."""
    from unsgran._extras import require_extra

    require_extra("paper", "unsgran paper (the report's figures)")  # before hours of runs
    from unsgran.paper.report import write_report
    from unsgran.paper.runner import load_outcomes, plan, remeasure, run_all

    unknown = sorted(set(args.problems) - set(cases.PROBLEMS))
    bad_schemes = sorted(set(args.schemes) - set(cases.SCHEMES))
    if unknown or bad_schemes or not args.problems or not args.schemes:
        print(
            f"unsgran paper: error: problems must be among {list(cases.PROBLEMS)} (got {args.problems}), "
            f"schemes among {list(cases.SCHEMES)} (got {args.schemes})",
            file=sys.stderr,
        )
        return 2
    out: Path = args.out
    start = time.perf_counter()
    if args.report_only:
        outcomes = load_outcomes(out)
        for outcome in outcomes:
            remeasure(outcome, out)
    else:
        specs = plan(out, args.problems, args.schemes, args.quick, studies=not args.no_studies)
        progress = False if args.quiet else args.progress
        outcomes = run_all(specs, out, args.jobs, args.threads, args.reuse, progress)
    run_wall = time.perf_counter() - start
    path = write_report(out, outcomes, args.quick, args.schemes, None if args.report_only else run_wall)
    failed = [o for o in outcomes if o.status == "failed"]
    skipped = [o for o in outcomes if o.status == "skipped"]
    print(
        f"[paper] wrote {path} ({len(outcomes) - len(failed) - len(skipped)} runs, {len(skipped)} skipped, "
        f"{len(failed)} failed) in {time.perf_counter() - start:.0f} s"
    )
    return 1 if failed else 0
