"""The output folder of a run: checked before anything runs, and writes that fail explained.

:func:`check_output_folder` runs before the case is prepared, so that a folder that
cannot take the run's files (``--out`` names a file, ``DIR/result.nc`` is a folder, ...)
is reported at once instead of after hours of computing. :func:`written` turns an
``OSError`` (or netCDF's ``RuntimeError``) while writing into one :class:`OutputError`
line that says whether the disk is full and what the folder still holds.
"""

from __future__ import annotations

import contextlib
import errno
import shutil
from collections.abc import Iterator
from pathlib import Path

from unsgran.errors import CheckpointError, OutputError

#: Files a run writes into its folder, and the sub-folders of its [output] products.
RUN_FILES = ("result.nc", "checkpoint.npz")
PRODUCT_FOLDERS = {"rasters": "rasters", "vtu": "paraview", "render": "render"}
#: Below this much free space [bytes] a write that fails without a reason (netCDF's
#: "HDF error") is reported as a full disk.
LOW_SPACE = 64 * 2**20


def check_output_folder(folder: Path, case=None, resume: bool = False) -> None:
    """:class:`OutputError` if ``folder`` cannot hold the run's files; creates it."""
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise OutputError(f"--out {folder} is a file, not a folder; give a folder (it is created if missing)")
    if resume and not folder.is_dir():
        raise CheckpointError(
            f"no checkpoint {folder / 'checkpoint.npz'}: the folder {folder} does not exist; give the "
            "--out folder of the unfinished run, or start it afresh without --resume"
        )
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise OutputError(
            f"--out {folder}: cannot create the folder ({err.strerror}); give a folder you can write to"
        ) from None
    for name in RUN_FILES:
        path = folder / name
        if path.exists() and not path.is_file():
            raise OutputError(
                f"--out {folder}: {path} is a folder, where the run writes its {name}; remove or rename "
                "it, or give another --out (checked before the run, so nothing was computed)"
            )
    if case is not None:
        for key, sub in PRODUCT_FOLDERS.items():
            path = folder / sub
            if case["output"].get(key) and path.exists() and not path.is_dir():
                raise OutputError(
                    f"--out {folder}: {path} is a file, where [output] {key} = true writes its folder "
                    f"{sub}/; remove or rename it, or give another --out"
                )


def remove_if_unused(folder: Path) -> None:
    """Remove ``folder`` if it holds nothing but a released lock file (a run created it and
    failed on its input before writing anything)."""
    from unsgran.io.lock import LOCK_NAME

    lock = folder / LOCK_NAME
    with contextlib.suppress(OSError):
        if [p.name for p in folder.iterdir()] == [LOCK_NAME] and lock.stat().st_size == 0:
            lock.unlink()
            folder.rmdir()


def _kept(folder: Path) -> str:
    """What the folder holds of a run, for the message of a failed write."""
    held = [f"{folder / name}" for name in RUN_FILES if (folder / name).is_file()]
    if not held:
        return "nothing of this run is kept"
    return f"kept as last written: {', '.join(held)}"


@contextlib.contextmanager
def written(path: Path, folder: Path) -> Iterator[None]:
    """Writes to ``path`` (inside the run's ``folder``) that fail raise :class:`OutputError`.

    Atomic writers leave the previous file intact, so the message can say what is kept.
    """
    try:
        yield
    except (OSError, RuntimeError) as err:
        code = getattr(err, "errno", None)
        try:
            free = shutil.disk_usage(folder).free
        except OSError:
            free = None
        full = code in (errno.ENOSPC, errno.EDQUOT) or (
            not isinstance(err, OSError) and free is not None and free < LOW_SPACE
        )
        space = f" ({free / 2**20:.1f} MiB free)" if free is not None else ""
        reason = f"the disk is full{space}" if full else f"{type(err).__name__}: {err}"
        fix = "free some space" if full else "check the folder's permissions and the disk"
        resume = (
            f", then continue with: unsgran run --resume {folder}"
            if (folder / "checkpoint.npz").is_file()
            else ", then run again"
        )
        raise OutputError(f"cannot write {path}: {reason}; {_kept(folder)}; {fix}{resume}") from None
