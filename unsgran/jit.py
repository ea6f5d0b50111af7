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
"""

from __future__ import annotations

from numba import njit

_OPTIONS = {"cache": True, "error_model": "numpy", "forceinline": True, "_nrt": False}


def per_item(fn):
    """Compile ``fn`` as a per-item function of the passes (see the module docstring);
    callable from compiled code only."""
    return njit(**_OPTIONS, no_cpython_wrapper=True, no_cfunc_wrapper=True)(fn)


def per_item_callable(fn):
    """As :func:`per_item`, and callable from Python as well."""
    return njit(**_OPTIONS)(fn)
