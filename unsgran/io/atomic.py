"""Write files atomically: readers see the old file or the complete new one, never a torn one.

A long run writes its result once at the end; if it crashes or is interrupted half-way
through a multi-megabyte NetCDF write, the previous good result must survive and no
half-written file may be left for a post-processing tool to trip over. The recipe is the
usual one: write to a temporary file in the *same directory* (so that the final rename
stays on one file system and is atomic), flush it to disk, ``os.replace`` it onto the
final name, then flush the directory entry.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from pathlib import Path


def temporary_path_for(final_path: str | os.PathLike[str]) -> Path:
    """The temporary sibling that :func:`atomic_path` writes before renaming.

    Hidden (leading dot) and tagged with the process id, e.g. ``.result.nc.tmp-4242``,
    so that concurrent runs from different processes never share a temporary file.
    """
    final = Path(final_path)
    return final.with_name(f".{final.name}.tmp-{os.getpid()}")


def _fsync_file(path: Path) -> None:
    with open(path, "rb") as stream:
        os.fsync(stream.fileno())


def _fsync_directory(directory: Path) -> None:
    # Makes the rename itself durable; not possible on every platform (e.g. Windows).
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


@contextlib.contextmanager
def atomic_path(final_path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path to write to; on success it replaces ``final_path``.

    Parameters
    ----------
    final_path : where the file should end up. Its directory must exist.

    Yields
    ------
    Path of the temporary file (see :func:`temporary_path_for`). The caller creates and
    closes it inside the ``with`` block.

    Notes
    -----
    On normal exit the temporary file is fsync'ed and renamed onto ``final_path`` with
    ``os.replace`` (atomic on POSIX and Windows). On any exception, including
    ``KeyboardInterrupt``, the temporary file is removed, ``final_path`` is left exactly as
    it was, and the exception propagates. If the block exits normally without creating
    the temporary file, ``FileNotFoundError`` is raised and ``final_path`` is untouched.
    """
    final = Path(final_path)
    if not final.parent.is_dir():
        raise FileNotFoundError(f"cannot write {final}: directory {final.parent} does not exist")
    temporary = temporary_path_for(final)
    try:
        yield temporary
        if not temporary.exists():
            raise FileNotFoundError(f"nothing was written to the temporary file {temporary}")
        _fsync_file(temporary)
        os.replace(temporary, final)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            temporary.unlink()
        raise
    _fsync_directory(final.parent)


def write_text_atomic(path: str | os.PathLike[str], text: str, encoding: str = "utf-8") -> Path:
    """Write ``text`` to ``path`` atomically (see :func:`atomic_path`); return the path."""
    final = Path(path)
    with atomic_path(final) as temporary:
        temporary.write_text(text, encoding=encoding)
    return final
