"""Atomic writes for writers that pick the file format from the name's extension.

:func:`unsgran.io.atomic.atomic_path` writes to ``.NAME.tmp-PID``; GDAL's GeoPackage
driver, ffmpeg and matplotlib want the real extension, so these keep it:
``.NAME.tmp-PID.gpkg``.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from pathlib import Path


@contextlib.contextmanager
def atomic_with_suffix(final_path: str | Path) -> Iterator[Path]:
    """Like :func:`unsgran.io.atomic.atomic_path`, but the temporary file keeps the suffix
    (``.flow.tmp-42.mp4``), for writers that pick the format from it (ffmpeg, matplotlib)."""
    final = Path(final_path)
    if not final.parent.is_dir():
        raise FileNotFoundError(f"cannot write {final}: directory {final.parent} does not exist")
    temporary = final.with_name(f".{final.stem}.tmp-{os.getpid()}{final.suffix}")
    try:
        yield temporary
        os.replace(temporary, final)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            temporary.unlink()
        raise
