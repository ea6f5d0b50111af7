"""A run owns its output folder: ``DIR/.unsgran.lock``, held for the run's whole life.

The lock is an OS lock (``fcntl.flock``) on the file, so it is released by the kernel
when the process ends in any way (normal exit, exception, SIGKILL, a crash): it survives
no crash and needs no clean-up. The file also holds ``pid host start-time`` of the holder,
so that a refused run can say who holds the folder, and a run that finds the file filled
in but unlocked knows that the previous holder died without finishing (a stale lock) and
says that it takes it over. A finished run empties the file (it is not removed: removing
a lock file races with a process that has just opened it).

Where ``fcntl`` does not exist (Windows) the PID file alone is used: a file naming a
process that still runs on this host means the folder is in use.
"""

from __future__ import annotations

import contextlib
import logging
import os
import socket
import time
from collections.abc import Iterator
from pathlib import Path

from unsgran.errors import OutputError

try:
    import fcntl
except ImportError:  # pragma: no cover - Windows
    fcntl = None  # type: ignore[assignment]

LOCK_NAME = ".unsgran.lock"
log = logging.getLogger("unsgran")


def _holder(text: str) -> tuple[int | None, str, str]:
    """(pid, host, start time) from the lock file's text; pid None when unreadable."""
    parts = text.split()
    try:
        pid = int(parts[0])
    except (IndexError, ValueError):
        return None, "", ""
    return pid, parts[1] if len(parts) > 1 else "?", " ".join(parts[2:])


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # exists, another user's
        return True
    return True


def _refuse(folder: Path, text: str) -> OutputError:
    pid, host, since = _holder(text)
    who = f"PID {pid} on {host}" + (f" (since {since})" if since else "") if pid else "another process"
    return OutputError(
        f"--out {folder} is in use by another unsgran run ({who}); wait for it to finish, stop it, "
        "or give another --out"
    )


@contextlib.contextmanager
def run_lock(folder: str | os.PathLike[str]) -> Iterator[Path]:
    """Hold ``folder/.unsgran.lock`` for the body; :class:`OutputError` if another process
    holds it. ``folder`` must exist. Yields the lock file's path."""
    folder = Path(folder)
    path = folder / LOCK_NAME
    try:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    except OSError as err:
        raise OutputError(
            f"--out {folder}: cannot create the lock file {path} ({err.strerror}); give a folder you "
            "can write to"
        ) from None
    try:
        previous = os.pread(fd, 4096, 0).decode("utf-8", "replace")
        if fcntl is not None:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                raise _refuse(folder, previous) from None
            # Read again under the lock: the holder may have finished in between.
            previous = os.pread(fd, 4096, 0).decode("utf-8", "replace")
        pid, host, _ = _holder(previous)
        if pid is not None and pid != os.getpid():
            if fcntl is None and host == socket.gethostname() and _alive(pid):
                raise _refuse(folder, previous)
            log.warning(
                "unsgran: %s was held by PID %d on %s, which ended without finishing its run; "
                "taking it over (--resume continues that run, if it left a checkpoint)",
                folder,
                pid,
                host,
            )
        stamp = time.strftime("%Y-%m-%dT%H:%M:%S%z")
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()} {socket.gethostname()} {stamp}\n".encode(), 0)
        try:
            yield path
        finally:
            with contextlib.suppress(OSError):
                os.ftruncate(fd, 0)
    finally:
        os.close(fd)  # releases the flock
