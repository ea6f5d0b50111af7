"""The ``unsgran ensemble`` sub-command."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from unsgran.argtypes import add_progress_options, number_list, progress_choice
from unsgran.errors import UnsgranError
from unsgran.paths import check_mesh_target

_numbers = number_list("numbers", "0.1,0.5,1")


def register_cli(subparsers) -> argparse.ArgumentParser:
    """Add the ``ensemble`` sub-command to the main CLI's sub-parsers."""
    p = subparsers.add_parser(
        "ensemble",
        help="run a parameter sweep / Latin-hypercube ensemble of a case on dask -> OUT/ensemble.nc",
        description=(
            "Run one ordinary run per member (a full-factorial grid or a Latin-hypercube sample over "
            "numeric case keys) on a dask.distributed cluster, into OUT/members/member-<hash>/; members "
            "already done are skipped. Then write OUT/ensemble.nc (exceedance probabilities of the peak "
            "thickness, percentiles of peak thickness and speed, a member table), OUT/members.csv and, "
            "with a DEM or CRS, OUT/rasters/p_exceed_<threshold>m.tif. Options override [ensemble]."
        ),
    )
    p.add_argument("case", type=Path, help="case TOML file (with or without an [ensemble] section)")
    p.add_argument(
        "--vary",
        action="append",
        default=[],
        metavar="KEY=SPEC",
        help="vary a numeric case key: LO:HI:N (N values), A,B,C, or LO:HI (a range, with --sample lhs); "
        "repeat for more keys, e.g. --vary material.phi_bed=24:32:9",
    )
    p.add_argument(
        "--sample", choices=["grid", "lhs"], help="full-factorial grid (default) or Latin hypercube"
    )
    p.add_argument("--members", type=int, help="number of members of an lhs sample")
    p.add_argument("--seed", type=int, help="seed of the lhs sample (default 0)")
    p.add_argument("--out", type=Path, help="output folder (default out/<case name>-ensemble)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="use this dask scheduler, e.g. tcp://10.0.0.5:8786")
    p.add_argument("--workers", type=int, help="LocalCluster worker processes (default: the number of cores)")
    p.add_argument(
        "--allow-outside",
        action="store_true",
        help="let [mesh] build write the mesh outside the case's folder, --out and the current folder",
    )
    p.add_argument(
        "--thresholds", type=_numbers, help="peak thicknesses [m] for the probabilities (0.1,0.5,1)"
    )
    p.add_argument(
        "--percentiles", type=_numbers, help="percentiles [%%] of peak thickness and speed (5,50,95)"
    )
    p.add_argument("--retries", type=int, help="times a failed member is run again (default 1)")
    p.add_argument("--cell-size", type=float, help="raster cell [m] for the probability maps without a DEM")
    p.add_argument("--no-rasters", action="store_true", help="skip the probability GeoTIFFs")
    p.add_argument("--dry-run", action="store_true", help="list the members and their folders; run nothing")
    add_progress_options(p, default=None)  # default: a bar on a terminal only
    p.set_defaults(func=_ensemble)
    return p


def _ensemble(args: argparse.Namespace) -> int:
    from unsgran._extras import require_extra

    require_extra("ensemble", "unsgran ensemble")
    from unsgran.ensemble.workflow import load_ensemble, run_ensemble

    if args.workers is not None and args.scheduler is not None:
        raise UnsgranError(
            "--workers sizes the LocalCluster; with --scheduler the cluster has its own workers"
        )
    if args.workers is not None and args.workers < 1:
        raise UnsgranError(f"--workers {args.workers}: give at least 1")
    if args.scheduler is not None:
        check_scheduler_address(args.scheduler)
    ensemble = load_ensemble(
        args.case,
        vary=args.vary,
        sample=args.sample,
        members=args.members,
        seed=args.seed,
        thresholds=args.thresholds,
        percentiles=args.percentiles,
        retries=args.retries,
    )
    out = args.out if args.out is not None else Path("out") / f"{args.case.stem}-ensemble"
    check_mesh_target(ensemble.base_case, out, args.allow_outside)  # before anything is built
    if args.dry_run:
        for m in ensemble.members:
            values = ", ".join(f"{k} = {v:g}" for k, v in m.values.items())
            print(f"{m.index:5d}  {out / 'members' / m.folder_name}  {values}")
        return 0
    start = time.perf_counter()
    result = run_ensemble(
        ensemble,
        out,
        scheduler=args.scheduler,
        workers=args.workers,
        progress=progress_choice(args),
        rasters=not args.no_rasters,
        cell_size=args.cell_size,
        log=lambda text: print(f"unsgran ensemble: {text}", file=sys.stderr),
    )
    wall = time.perf_counter() - start
    ran = sum(not o.reused for o in result.outcomes)
    complete = sum(o.status == "complete" for o in result.outcomes)
    print(
        f"{args.case}: {len(result.outcomes)} members, {complete} complete, {len(result.failed)} failed "
        f"({ran} run now, {len(result.outcomes) - ran} already done) in {wall:.1f} s"
    )
    for path in result.written:
        print(f"wrote {path}")
    if result.failed:
        print(
            f"unsgran ensemble: {len(result.failed)} member(s) failed (see above and member_error in "
            f"{out / 'ensemble.nc'}); run again to retry them",
            file=sys.stderr,
        )
        return 1
    return 0


#: Scheduler protocols unsgran ensemble connects with: tcp (the default of dask) and inproc.
#: tls:// needs certificates and ucx:// the ucx-py package, neither of which it configures.
SCHEDULER_PROTOCOLS = ("tcp", "inproc")


def check_scheduler_address(address: str) -> None:
    """``--scheduler`` is ``tcp://HOST:PORT`` (or ``HOST:PORT``), checked before anything runs."""
    scheme, sep, rest = address.partition("://")
    if not sep:
        scheme, rest = "tcp", address
    if scheme not in SCHEDULER_PROTOCOLS:
        raise UnsgranError(
            f"--scheduler {address}: the {scheme}:// protocol is not supported (it needs security or "
            "transport settings unsgran ensemble does not make); give the scheduler's tcp://HOST:PORT address"
        )
    if scheme == "tcp" and not rest.strip():
        raise UnsgranError(f"--scheduler {address}: no host; give tcp://HOST:PORT, e.g. tcp://10.0.0.5:8786")
