"""unsgran: shallow granular flows (Savage-Hutter, Iverson-Denlinger) on triangle meshes.

``unsgran.run(case_or_path)`` runs a case file and returns the result dataset.
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("unsgran")
except PackageNotFoundError:  # running from a source tree without installing
    __version__ = "0.1.0"


def run(case, out_dir=None, progress=None, write=True, resume=False):
    """Run a case (a :class:`unsgran.case.Case` or a TOML path); see :func:`unsgran.runner.run`.

    An optional package the case needs and that is not installed raises
    :class:`unsgran.errors.MissingExtra`, which names the extra to install."""
    from unsgran._extras import missing_extra
    from unsgran.runner import run as _run

    try:
        return _run(case, out_dir=out_dir, progress=progress, write=write, resume=resume)
    except ImportError as err:
        missing = missing_extra(err, "unsgran.run")
        if missing is None or missing is err:
            raise
        raise missing from err


__all__ = ["__version__", "run"]
