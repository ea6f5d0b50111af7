"""Pore-pressure closures: lambda = p_b / sigma_n from the transported variable.

Signature ``pore_ratio(h, hp, gn, params) -> lambda`` with hp the conserved pore variable.
"""

from __future__ import annotations

from numba import njit


@njit(cache=True, inline="always")
def dry(h, hp, gn, params):
    """No pore fluid: lambda = 0 (Savage-Hutter)."""
    return 0.0
