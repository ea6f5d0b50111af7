"""How the per-item functions of the passes are compiled: the one decorator they share.

A pass (``@njit(cache=True, parallel=True)`` in :mod:`unsgran.numerics`) calls small
functions per edge or per cell (:func:`unsgran.numerics.riemann.riemann`,
:func:`unsgran.numerics.cells.update_cell`, the rheologies, ...). Each of them is
compiled once per signature, on its own, and LLVM inlines it into every caller
(``forceinline``: the LLVM attribute ``alwaysinline``), so the compiled loops are the same
code as with Numba's own inlining, at a fraction of the compile time. Numba's inlining
(``inline="always"``) copies the callee's IR into every call site before typing, each
copy is typed again, and the parallel-loop passes then work through all of it: most of
the first compile of a pass went there (benchmarks/results/2026-12-24-cold-start.md).

What the decorator sets, and why:

- ``error_model="numpy"``: a division by zero gives inf or nan instead of raising, as in
  the edge, gradient and cell passes; set here, not inherited from whichever pass
  compiles the function first (Numba keeps one compiled version per signature).
- ``_nrt=False``: no reference counting of the array arguments; with it every call kept
  atomic increments and decrements of the arrays it passes in the inner loop, and a
  first-order step ran at 0.6 of its speed. The functions allocate nothing.
- no Python or C entry points (``no_cpython_wrapper``, ``no_cfunc_wrapper``): they are
  only called from compiled code, and the wrappers are a good part of their compile
  time. :func:`per_item_callable` keeps them, for the few that Python calls too (tests,
  the set-up of a run).
- ``cache=True``: they are compiled at most once per signature and process; the passes
  that call them keep their own on-disk cache entries, with the callees' code in them.

The on-disk cache of every compiled function of unsgran is keyed to all the sources
compiled code can depend on (:data:`KERNEL_SOURCES`), not to the function's own file
alone, as Numba keys it: compiled code holds the values of the constants it reads
(the ``layout`` columns, ...) and the code of the callees it inlines, so an entry whose
own file did not change may still be stale after any other kernel source did (an
upgrade, a pull). Numba's own key would load such an entry, which then reads the arrays
with another version's columns. Any change to those sources recompiles every kernel
once (about 20 s).
"""

from __future__ import annotations

import functools
import hashlib
from pathlib import Path

from numba import njit
from numba.core import caching

_PACKAGE = Path(__file__).resolve().parent
#: What compiled code can depend on, relative to the package: the packages of the kernels
#: and the top-level modules they import (tests/test_jit_cache.py checks that list).
KERNEL_SOURCES = ("numerics", "physics", "layout.py", "jit.py", "errors.py", "boundary_kinds.py")


def kernel_files() -> list[Path]:
    """The source files of :data:`KERNEL_SOURCES`, sorted."""
    files = []
    for name in KERNEL_SOURCES:
        path = _PACKAGE / name
        files.extend(path.rglob("*.py") if path.is_dir() else [path])
    return sorted(files)


@functools.cache
def kernel_digest() -> bytes:
    """SHA-256 of the names and contents of :func:`kernel_files`: the source stamp of every
    on-disk cache entry of unsgran's compiled functions."""
    digest = hashlib.sha256()
    for path in kernel_files():
        digest.update(path.relative_to(_PACKAGE).as_posix().encode() + b"\0")
        digest.update(path.read_bytes() + b"\0")
    return digest.digest()


def _is_kernel_file(py_file: str) -> bool:
    try:
        Path(py_file).resolve().relative_to(_PACKAGE)
    except ValueError:
        return False
    return True


class _KernelStamp:
    """Mixin for Numba's file-backed cache locators: for a function of unsgran the stamp
    is :func:`kernel_digest`; other functions are left to Numba's own locators."""

    def get_source_stamp(self):
        return kernel_digest()

    @classmethod
    def from_function(cls, py_func, py_file):
        if not _is_kernel_file(py_file):
            return None
        return super().from_function(py_func, py_file)


def _numba_class(name: str):
    # public in Numba 0.68, with a leading underscore in 0.59
    return getattr(caching, name, None) or getattr(caching, "_" + name)


#: Numba's locators, in its order (its cache directory, __pycache__, the user's cache),
#: each with the kernel stamp, tried before Numba's own
KERNEL_LOCATORS = [
    type(f"Kernel{base.__name__.lstrip('_')}", (_KernelStamp, base), {"__module__": __name__})
    for base in map(_numba_class, ("UserProvidedCacheLocator", "InTreeCacheLocator", "UserWideCacheLocator"))
]
_locators = _numba_class("CacheImpl")._locator_classes
if not any(c.__module__ == __name__ for c in _locators):  # once, also if reloaded
    _locators[:0] = KERNEL_LOCATORS

_OPTIONS = {"cache": True, "error_model": "numpy", "forceinline": True, "_nrt": False}


def per_item(fn):
    """Compile ``fn`` as a per-item function of the passes (see the module docstring);
    callable from compiled code only."""
    return njit(**_OPTIONS, no_cpython_wrapper=True, no_cfunc_wrapper=True)(fn)


def per_item_callable(fn):
    """As :func:`per_item`, and callable from Python as well."""
    return njit(**_OPTIONS)(fn)
