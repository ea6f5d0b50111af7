"""Where unsgran reads and writes.

The rule (docs/case-file.md, "Paths"):

- every path in a case file is relative to the case file's folder (absolute paths are
  taken as they are);
- reading may use any path the case names;
- unsgran writes only inside the case file's folder tree, the run's ``--out`` folder, the
  folder it is run from (the current working directory, e.g. a project holding
  ``examples/`` and ``meshes/``) and the Numba cache, unless ``--allow-outside`` is given
  (``unsgran run``, ``unsgran check``, ``unsgran ensemble``). The one write a case file
  asks for is ``[mesh] file`` when ``[mesh] build`` builds it. The command line enforces
  the rule; from Python, :func:`unsgran.runner.run` and :func:`~unsgran.preparation.prepare`
  enforce it with ``allow_outside=False`` (their default is True: a script's cases are
  the script's own);
- paths stored in a checkpoint are not trusted: a resumed run builds no mesh and writes
  only into the folder it resumes.
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from pathlib import Path
from typing import TYPE_CHECKING

from unsgran.errors import CaseError

if TYPE_CHECKING:
    from unsgran.case import Case


def inside(path: Path, root: Path) -> bool:
    """``path`` is ``root`` or lies below it, after resolving ``..`` and symbolic links."""
    try:
        Path(os.path.realpath(path)).relative_to(os.path.realpath(root))
    except ValueError:
        return False
    return True


def check_write_path(
    path: Path, what: str, roots: Iterable[str | os.PathLike[str] | None], allow_outside: bool = False
) -> None:
    """:class:`CaseError` unless ``path`` lies inside one of ``roots`` (None entries are skipped).

    ``what`` names the key, e.g. ``"case.toml: [mesh] file = '../x.msh'"``.
    """
    if allow_outside:
        return
    allowed = [Path(r) for r in roots if r is not None]
    if any(inside(path, root) for root in allowed):
        return
    places = " or ".join(str(Path(os.path.realpath(r))) for r in allowed)
    raise CaseError(
        f"{what}: building it would write {Path(os.path.realpath(path))}, outside {places}; unsgran "
        "writes only inside the case's folder, --out and the current folder — put the mesh there, or "
        "pass --allow-outside"
    )


def check_mesh_target(
    case: Case, out_dir: str | os.PathLike[str] | None = None, allow_outside: bool = False
) -> None:
    """The ``[mesh] file`` that ``[mesh] build`` would build lies inside the case's folder,
    ``out_dir`` or the current folder (:func:`check_write_path`); nothing to check when the
    file exists or there is no build."""
    spec = case["mesh"]
    path = case.path(spec["file"])
    if path.exists() or "build" not in spec:
        return
    check_write_path(
        path,
        f"{case.source}: [mesh] file = {spec['file']!r}",
        [case.base_dir, out_dir, Path.cwd()],
        allow_outside,
    )
