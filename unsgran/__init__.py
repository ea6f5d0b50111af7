"""unsgran: shallow granular flows (Savage-Hutter, Iverson-Denlinger) on triangle meshes.

``unsgran.run(case_or_path)`` runs a case file and returns the result dataset.
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("unsgran")
except PackageNotFoundError:  # running from a source tree without installing
    __version__ = "0.1.0"


def run(case, out_dir=None, progress=None, write=True, resume=False):
    """Run a case (a :class:`unsgran.case.Case` or a TOML path); see :func:`unsgran.runner.run`."""
    from unsgran.runner import run as _run

    return _run(case, out_dir=out_dir, progress=progress, write=write, resume=resume)


__all__ = ["__version__", "run"]
