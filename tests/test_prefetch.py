"""The prefetch hints of the passes: they compile, fault on no index, change no value."""

from __future__ import annotations

import numpy as np
from numba import njit

from unsgran.numerics.prefetch import prefetch


@njit(cache=False)
def _gather_with_hints(a, idx, out):
    total = 0.0
    for j in range(idx.shape[0]):
        prefetch(a, idx[j], 0)
        prefetch(a, -1, 0)  # before the array: a hint only, no fault
        prefetch(a, a.shape[0] + 1000, a.shape[1] - 1)  # past its end
        out[j, 0] = a[idx[j], 1]
        total += a[idx[j], 0]
    return total


def test_prefetch_changes_nothing():
    rng = np.random.default_rng(1)
    a = rng.random((500, 8))
    idx = rng.integers(0, 500, 300).astype(np.int32)
    out = np.zeros((300, 2))
    expected = 0.0
    for i in idx:
        expected += a[i, 0]
    assert _gather_with_hints(a, idx, out) == expected
    assert np.array_equal(out[:, 0], a[idx, 1])
