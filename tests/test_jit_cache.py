"""The on-disk kernel cache: a pass compiled afresh next to cached callees runs.

A run compiles a pass for the first time while the callees it inlines come from the
cache whenever its own file changed since the cache was written, or it is a pass no run
with this cache needed before (a boundary kind, entrainment). The thread-count intrinsic
in :func:`unsgran.numerics.blocks.block` is then linked before any parallel loop has
started Numba's threading layer, which LLVM used to answer by aborting the process.
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

# A parallel loop of its own (never cached) over cached ``block``/``n_blocks``: the second
# process loads them from the cache and compiles the loop afresh.
SCRIPT = textwrap.dedent(
    """
    import numpy as np
    from numba import njit, prange
    from unsgran.numerics.blocks import block, n_blocks

    @njit(parallel=True)
    def total(x):
        s = 0.0
        for b in prange(n_blocks(len(x))):
            start, stop = block(b, len(x))
            for i in range(start, stop):
                s += x[i]
        return s

    print(total(np.ones(10_000)))
    """
)


def test_fresh_pass_over_cached_callees(tmp_path):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"))
    for run in ("fills the cache", "loads from it"):
        done = subprocess.run(
            [sys.executable, "-c", SCRIPT], env=env, capture_output=True, text=True, timeout=300
        )
        assert done.returncode == 0, f"the run that {run}: {done.stderr[-2000:]}"
        assert done.stdout.split() == ["10000.0"]
