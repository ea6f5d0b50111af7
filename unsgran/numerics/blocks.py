"""Load-balanced parallel loops over edges or cells: blocks spread over the threads."""

from __future__ import annotations

import numpy as np

from unsgran.jit import per_item

# Items (edges or cells) per block, and blocks per group.
BLOCK = 256
SPREAD = 16


@per_item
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


@per_item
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
