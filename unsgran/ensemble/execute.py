"""Run the members on ``dask.distributed``: skip those done, retry failures, show progress.

Each member is an ordinary run (:func:`unsgran.runner.run`, what ``unsgran run`` does) in
``OUT/members/member-<hash>/``. A member is *done* iff its ``result.nc`` exists with
``run_status = "complete"`` and its stored ``case`` equals the member's resolved case; done
members are not submitted again, so re-running an ensemble does only the missing work.
A failing member is reported with its error and submitted again ``retries`` times; it
never stops the others.

By default the members run on a :class:`distributed.LocalCluster` started here: one worker
process per core, one thread each, with ``NUMBA_NUM_THREADS=1`` in the workers (the
members, not Numba, use the cores). ``scheduler`` is the address of an existing cluster
(e.g. a dask-jobqueue SLURMCluster's ``scheduler_address``); its workers must import
``unsgran`` and see the output folder (a shared file system).
"""

from __future__ import annotations

import contextlib
import os
import time
import traceback
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

from unsgran.case import Case
from unsgran.ensemble.members import Member
from unsgran.errors import UnsgranError

MEMBERS_DIR = "members"


@dataclass
class Outcome:
    """How a member ended: ``status`` is ``complete`` or ``failed`` (``pending`` while it runs)."""

    member: Member
    folder: Path
    status: str
    attempts: int = 0  # runs done now (0: it was done before and reused)
    error: str = ""  # the last failure, if any (also kept when a retry succeeded)
    wall_time_s: float = 0.0  # of the last attempt, on the worker

    @property
    def reused(self) -> bool:
        return self.attempts == 0


def member_folder(out: Path, member: Member) -> Path:
    return Path(out) / MEMBERS_DIR / member.folder_name


def is_done(folder: Path, case_toml: str) -> bool:
    """``folder/result.nc`` exists, says ``run_status = complete`` and stores this case."""
    import netCDF4

    path = Path(folder) / "result.nc"
    if not path.is_file():
        return False
    try:
        with netCDF4.Dataset(path) as nc:
            return nc.getncattr("run_status") == "complete" and nc.getncattr("case") == case_toml
    except (OSError, AttributeError, RuntimeError):  # unreadable or foreign: run it again
        return False


def run_member(case: Case, folder: str) -> dict:
    """Run one member (on a worker); never raises for a failing run: returns its error."""
    start = time.perf_counter()
    try:
        from unsgran.runner import run

        run(case, out_dir=folder, progress=False)
    except Exception as err:  # one member's fault is reported, not fatal to the ensemble
        message = f"{type(err).__name__}: {err}"
        if not isinstance(err, _expected_errors()):
            message += "\n" + traceback.format_exc(limit=-3)
        return {"ok": False, "error": message, "wall_time_s": time.perf_counter() - start}
    return {"ok": True, "error": "", "wall_time_s": time.perf_counter() - start}


def compile_kernels(member: Member) -> None:
    """Compile the Numba kernels of a member's model here, into the on-disk cache.

    Workers on this machine then load them instead of each compiling the same kernels at
    the same time (about 30 s of a core each on first use). A member whose case cannot be
    prepared is left to fail, with its error, in its own run.
    """
    from unsgran.runner import prepare

    try:
        prepare(member.case)
    except UnsgranError:
        pass


def _expected_errors() -> tuple[type[BaseException], ...]:
    return (UnsgranError,)


@contextlib.contextmanager
def dask_client(scheduler: str | None = None, workers: int | None = None, timeout: float = 30.0) -> Iterator:
    """A :class:`distributed.Client` on ``scheduler``, or on a LocalCluster of ``workers``
    single-threaded worker processes (default: the number of cores).

    ``timeout`` [s]: how long to try to reach ``scheduler`` before an :class:`UnsgranError`.
    """
    from distributed import Client, LocalCluster

    if scheduler is not None:
        try:
            client = Client(scheduler, timeout=timeout)
        except (OSError, TimeoutError, ValueError) as err:
            raise UnsgranError(
                f"--scheduler {scheduler}: cannot reach a dask scheduler there ({err}); "
                "is it running, and is the address (e.g. tcp://HOST:8786) right?"
            ) from None
        with client:
            yield client
        return
    n = workers or os.cpu_count() or 1
    cluster = LocalCluster(
        n_workers=n,
        threads_per_worker=1,
        processes=True,
        dashboard_address=None,
        env={"NUMBA_NUM_THREADS": "1"},
    )
    with cluster, Client(cluster) as client:
        yield client


def execute(
    members: list[Member],
    out: Path,
    client_factory: Callable[[], contextlib.AbstractContextManager] | None = None,
    retries: int = 1,
    progress: bool | None = None,
    log: Callable[[str], None] | None = None,
    warm: Callable[[Member], None] | None = None,
) -> list[Outcome]:
    """Run the members that are not done (see module docstring); one :class:`Outcome` each.

    ``client_factory`` opens the dask client (default :func:`dask_client`); it is called
    only if some member has work left, and so is ``warm`` (with the first such member,
    before the client opens; see :func:`compile_kernels`).
    """
    outcomes = {m.index: Outcome(m, member_folder(out, m), "pending") for m in members}
    pending = []
    for m in members:
        if is_done(outcomes[m.index].folder, m.case.to_toml()):
            outcomes[m.index].status = "complete"
        else:
            pending.append(m)
    if not pending:
        return [outcomes[m.index] for m in members]
    if warm is not None:
        warm(pending[0])
    from distributed import as_completed
    from tqdm import tqdm

    show = progress if progress is not None else _is_terminal()
    say = log or (lambda text: tqdm.write(text))
    with (
        tqdm(total=len(pending), desc="members", unit="member", disable=not show) as bar,
        (client_factory or dask_client)() as client,
    ):
        futures = {}

        def submit(m: Member):
            attempt = outcomes[m.index].attempts + 1
            outcomes[m.index].attempts = attempt
            future = client.submit(
                run_member,
                m.case,
                str(outcomes[m.index].folder),
                key=f"member-{m.digest}-{attempt}",
                pure=False,
            )
            futures[future.key] = m
            return future

        queue = as_completed([submit(m) for m in pending])
        for future in queue:
            m = futures.pop(future.key)
            outcome = outcomes[m.index]
            try:
                answer = future.result()
            except Exception as err:  # the worker died, or the task could not be run at all
                answer = {"ok": False, "error": f"{type(err).__name__}: {err}", "wall_time_s": 0.0}
            future.release()
            outcome.wall_time_s = answer["wall_time_s"]
            if answer["ok"]:
                outcome.status = "complete"
                bar.update()
                continue
            outcome.error = answer["error"]
            label = _label(m)
            if outcome.attempts <= retries:
                say(f"member {m.index} ({label}) failed, retrying: {_short(outcome.error)}")
                queue.add(submit(m))
                continue
            outcome.status = "failed"
            say(f"member {m.index} ({label}) failed {outcome.attempts} times: {_short(outcome.error)}")
            bar.update()
    return [outcomes[m.index] for m in members]


def _short(error: str, limit: int = 300) -> str:
    """The first line of an error, cut to ``limit`` characters (the table keeps it all)."""
    line = error.splitlines()[0] if error else ""
    return line if len(line) <= limit else line[: limit - 1] + "…"


def _label(m: Member) -> str:
    return ", ".join(f"{k} = {v:g}" for k, v in m.values.items())


def _is_terminal() -> bool:
    import sys

    return sys.stderr.isatty()
