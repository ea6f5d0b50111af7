"""Load-balanced parallel loops over edges or cells: blocks spread over the threads."""

from __future__ import annotations

import numpy as np

# The thread count in compiled code as Numba's own parallel loops read it: an intrinsic
# that calls the threading layer by symbol name. ``numba.get_num_threads`` there holds a
# ctypes pointer, which turns off the on-disk cache of every pass that inlines it.
from numba.np.ufunc.parallel import _iget_num_threads, _launch_threads

from unsgran.jit import per_item

# The threading layer registers that symbol with the JIT linker when it starts. Numba starts
# it when it compiles a parallel loop, which is after the loop's callees are compiled or
# loaded; a ``block`` loaded from the on-disk cache is linked at once, and if no parallel
# loop has started the layer yet, LLVM aborts the process ("Symbol not found:
# get_num_threads"): a pass compiled afresh next to a cached ``block`` (a pass whose file
# changed, a pass a run needs for the first time). So the layer starts here, before any
# pass or callee that reads the thread count is compiled or loaded.
_launch_threads()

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
    items, and each thread's iterations take its share of every group (:func:`block`):
    with a thread count that divides SPREAD, an equal share of every group of
    SPREAD * BLOCK items, wherever the work is.
    """
    return SPREAD * ((n + SPREAD * BLOCK - 1) // (SPREAD * BLOCK))


@per_item
def block(b, n):
    """Items [start, stop) of iteration b of a loop over ``n_blocks(n)`` blocks of n items.

    ``prange`` gives each of the T threads one contiguous run of the iterations. Where T
    divides SPREAD, thread t's run takes blocks t SPREAD/T to (t + 1) SPREAD/T - 1 of every
    group, group after group, in item order: one thread walks the items in order, two
    take the halves of every group. Each thread so reads the neighbours of a block just
    after those of the block before, not SPREAD/T blocks further on, where they were
    long since out of the cache. Any other T: iteration b takes block b // groups of
    group b % groups. Either order is a permutation of the blocks: the passes' results
    do not depend on it.

    Unsigned, so that the item index of ``range(start, stop)`` is known to be >= 0: with a
    signed index Numba handles negative indices at every array access in the loop body
    (3-11 % of a pass on one thread; a ``prange`` index needs none).
    """
    groups = (n + SPREAD * BLOCK - 1) // (SPREAD * BLOCK)
    threads = _iget_num_threads()
    if SPREAD % threads == 0:
        per = SPREAD // threads  # blocks of each group that one thread takes, in a row
        run = groups * per  # iterations of one thread
        r = b % run
        j = (r // per) * SPREAD + (b // run) * per + r % per
    else:
        j = (b % groups) * SPREAD + b // groups  # a permutation of the blocks
    start = min(j * BLOCK, n)
    return np.uint64(start), np.uint64(min(start + BLOCK, n))
