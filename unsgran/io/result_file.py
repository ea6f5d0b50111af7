"""Opening a result.nc that a user names: ``unsgran export``, ``render``, ``analyse`` and the
mesh footprint (``unsgran mesh --footprint``) read it through here.

One check for all of them: the file exists, is a readable NetCDF file, and holds the
variables every unsgran result has (:data:`RESULT_VARIABLES`, plus what the reader needs
besides). Anything else is a one-line :class:`~unsgran.errors.CaseError` that names the
file, what is missing or wrong, and what to do, never a traceback from netCDF4 or xarray.
The file layout itself is :mod:`unsgran.io.ugrid`'s.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING

from unsgran.errors import CaseError

if TYPE_CHECKING:
    import xarray as xr

#: Variables every result file has (:func:`unsgran.io.ugrid.build_dataset`; ``[output]
#: variables`` always keeps ``h``).
RESULT_VARIABLES = ("mesh2d_node_x", "mesh2d_node_y", "mesh2d_face_nodes", "h", "h_max", "time")


@contextmanager
def open_result_file(
    path: str | Path, need: Sequence[str] = RESULT_VARIABLES, role: str = "result file"
) -> Iterator[xr.Dataset]:
    """The result.nc at ``path``, opened lazily and checked; closed when the block ends.

    need : the variables the caller reads (default :data:`RESULT_VARIABLES`).
    role : what the file is to the caller, for the messages (``"footprint result"``).

    ``time`` stays float64 seconds from the release (``decode_times=False``), as in
    :func:`unsgran.io.ugrid.read_result`.

    Raises
    ------
    CaseError : the file is missing or a folder, is no readable NetCDF file, or lacks one
        of ``need``; the message names the file, the missing variables and the fix.
    """
    import xarray as xr

    path = Path(path)
    if path.is_dir():
        raise CaseError(
            f"{role} {path} is a folder, not a file; give the result.nc of a run "
            f"(unsgran run writes it into its --out folder: {path / 'result.nc'})"
        )
    if not path.is_file():
        raise CaseError(
            f"{role} {path} does not exist; give the result.nc of a run (unsgran run CASE --out DIR writes "
            "DIR/result.nc)"
        )
    try:
        ds = xr.open_dataset(path, engine="netcdf4", decode_times=False, decode_timedelta=False)
    except (OSError, ValueError, RuntimeError, KeyError, TypeError) as err:
        raise CaseError(
            f"{role} {path}: not a readable NetCDF result ({type(err).__name__}: {str(err)[:200]}); it is "
            "truncated or no result.nc of unsgran — run the case again (an interrupted run keeps a valid "
            "result.nc)"
        ) from None
    with ds:
        if missing := [v for v in need if v not in ds.variables]:
            raise CaseError(missing_message(path, role, missing, ds))
        yield ds


def read_result_file(
    path: str | Path, need: Sequence[str] = RESULT_VARIABLES, role: str = "result file"
) -> xr.Dataset:
    """:func:`open_result_file`, read fully into memory and closed (the file can then be
    replaced or deleted)."""
    with open_result_file(path, need, role) as ds:
        return ds.load()


def missing_message(path: Path, role: str, missing: list[str], ds: xr.Dataset) -> str:
    """What a result lacking ``missing`` says: an unsgran result whose ``[output] variables``
    left a field out is told to add it; any other file to give a run's result.nc."""
    from unsgran.case import OUTPUT_VARIABLES

    optional = {f"{v}_{c}" if v == "velocity" else v for v in OUTPUT_VARIABLES if v != "h" for c in "xyz"}
    if "mesh2d" in ds.variables and all(v in optional for v in missing):
        return (
            f"{role} {path} lacks {missing}: its case's [output] variables left them out; run it again "
            "with them in [output] variables"
        )
    return (
        f"{role} {path}: a NetCDF file but no unsgran result: it lacks {missing}; give the result.nc "
        "of an unsgran run"
    )
