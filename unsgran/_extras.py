"""Optional dependencies: which extra installs which package, and the error a user meets
when a feature runs without its extra.

The core install (``pip install unsgran``) runs cases on mesh files and writes result.nc.
The features below need an extra (pyproject.toml, ``[project.optional-dependencies]``)::

    terrain   rasterio, pyproj, shapely, pyogrio, matplotlib   DEMs, unsgran export rasters, analyse
    render    vtk, pyvista, imageio, imageio-ffmpeg, pillow,   unsgran render, [output] render
              matplotlib
    paper     matplotlib                                       unsgran paper's report
    ensemble  dask[distributed]                                unsgran ensemble
    cluster   dask-jobqueue                                    ensembles on SLURM/PBS/SGE/LSF

Modules that use an optional package import it inside the functions that need it; the
edges (CLI commands, public functions) call :func:`require` first, so a missing package
stops with the pip command instead of an ``ImportError`` from deep inside.
"""

from __future__ import annotations

import importlib

from unsgran.errors import MissingExtra

#: Top-level module -> the extras that install it (the first is named when the feature
#: does not say which).
EXTRAS: dict[str, tuple[str, ...]] = {
    "rasterio": ("terrain",),
    "affine": ("terrain",),
    "pyproj": ("terrain",),
    "shapely": ("terrain",),
    "pyogrio": ("terrain",),
    "matplotlib": ("paper", "terrain", "render"),
    "mpl_toolkits": ("paper", "terrain", "render"),
    "vtk": ("render",),
    "pyvista": ("render",),
    "imageio": ("render",),
    "imageio_ffmpeg": ("render",),
    "PIL": ("render",),
    "dask": ("ensemble",),
    "distributed": ("ensemble",),
    "dask_jobqueue": ("cluster",),
}


#: What :func:`require_extra` imports to check an extra: the packages its features use.
MODULES: dict[str, tuple[str, ...]] = {
    "terrain": ("rasterio", "pyproj", "shapely", "pyogrio", "matplotlib"),
    "render": ("pyvista", "vtk", "imageio", "matplotlib"),
    "paper": ("matplotlib",),
    "ensemble": ("dask", "distributed"),
    "cluster": ("dask_jobqueue",),
}


def message(module: str, extra: str, feature: str, reason: str = "") -> str:
    """The text of :class:`~unsgran.errors.MissingExtra`."""
    why = f"{module} cannot be imported: {reason}" if reason else f"{module} is not installed"
    return (
        f"{feature} needs the '{extra}' extra ({why}): pip install 'unsgran[{extra}]' "
        f"(from a clone: pip install -e '.[{extra}]')"
    )


def require(*modules: str, extra: str, feature: str) -> None:
    """Import ``modules``; raise :class:`~unsgran.errors.MissingExtra` naming ``extra``
    and ``feature`` (e.g. ``"unsgran export"``) for the first one that cannot be imported.

    A module that is installed but fails to import (a broken binary wheel) is reported
    the same way, with the reason.
    """
    for module in modules:
        try:
            importlib.import_module(module)
        except ModuleNotFoundError as err:
            raise MissingExtra(message(module, extra, feature), module, extra, feature) from err
        except ImportError as err:
            raise MissingExtra(message(module, extra, feature, str(err)), module, extra, feature) from err


def require_extra(extra: str, feature: str) -> None:
    """:func:`require` the packages of ``extra`` (:data:`MODULES`) for ``feature``."""
    require(*MODULES[extra], extra=extra, feature=feature)


def missing_extra(err: ImportError, feature: str, extra: str | None = None) -> MissingExtra | None:
    """``err`` as a :class:`~unsgran.errors.MissingExtra` when it is about an optional
    package (``extra``, when given and among the package's extras, is the one named);
    None for any other import error, which is a bug to report as it is."""
    if isinstance(err, MissingExtra):
        return err
    module = (getattr(err, "name", None) or "").split(".")[0]
    if module not in EXTRAS:
        return None
    choices = EXTRAS[module]
    chosen = extra if extra in choices else choices[0]
    return MissingExtra(message(module, chosen, feature), module, chosen, feature)


__all__ = ["EXTRAS", "MODULES", "message", "missing_extra", "require", "require_extra"]
