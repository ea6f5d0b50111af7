"""The template mechanism, the seam placeholders and the small helpers every pass uses
(edge-frame rotations, load-balanced parallel blocks).

Kernel templates and helpers; see :mod:`unsgran.numerics.kernels` for how they are bound
and compiled.
"""

from __future__ import annotations

import numpy as np
from numba import njit

# Placeholders for the seams; bind.py replaces them by real Numba functions.
riemann = basal_stress = earth_pressure = pore_ratio = pore_relax = None
#: template name -> (the plain function, parallel, inline), filled by :func:`template`
TEMPLATES: dict[str, tuple[object, bool, bool]] = {}

# Load-balanced parallel loops: items (edges or cells) per block, and blocks per group.
BLOCK = 256
SPREAD = 16


def template(parallel: bool, inline: bool = False):
    """Mark a function as a kernel template to be compiled by :mod:`unsgran.numerics.bind`."""

    def mark(fn):
        TEMPLATES[fn.__name__] = (fn, parallel, inline)
        return fn

    return mark


@njit(cache=True, inline="always")
def to_edge(u1, u2, n1, n2):
    """Cell-frame velocity -> (normal, tangential) components for edge normal (n1, n2)."""
    return u1 * n1 + u2 * n2, -u1 * n2 + u2 * n1


@njit(cache=True, inline="always")
def from_edge(vn, vt, n1, n2):
    """(normal, tangential) components -> cell-frame components."""
    return vn * n1 - vt * n2, vn * n2 + vt * n1


@njit(cache=True, inline="always")
def n_blocks(n):
    """Iterations of a load-balanced parallel loop over n items: ``for b in prange(n_blocks(n))``,
    each iteration covering the items :func:`block` gives it.

    Numba's ``prange`` hands each thread one contiguous run of iterations. Where the work
    per item varies along the numbering (dry cells and edges take shortcuts, and the
    space-filling-curve numbering keeps a wet region together), a contiguous split gives
    one thread most of the work. Here the items form groups of SPREAD blocks of BLOCK
    items, and consecutive iterations run through one block of every group: with a thread
    count that divides SPREAD, each thread gets an equal share of every group of
    SPREAD * BLOCK items, wherever the work is.
    """
    return SPREAD * ((n + SPREAD * BLOCK - 1) // (SPREAD * BLOCK))


@njit(cache=True, inline="always")
def block(b, n):
    """Items [start, stop) of iteration b of a loop over ``n_blocks(n)`` blocks of n items.

    Unsigned, so that the item index of ``range(start, stop)`` is known to be >= 0: with a
    signed index Numba handles negative indices at every array access in the loop body
    (3-11 % of a pass on one thread; a ``prange`` index needs none).
    """
    groups = (n + SPREAD * BLOCK - 1) // (SPREAD * BLOCK)
    j = (b % groups) * SPREAD + b // groups  # a permutation of the blocks
    start = min(j * BLOCK, n)
    return np.uint64(start), np.uint64(min(start + BLOCK, n))


@njit(cache=True, inline="always")
def zero_edge(eflux, rate, e):
    for j in range(eflux.shape[1]):
        eflux[e, j] = 0.0
    rate[e] = 0.0
