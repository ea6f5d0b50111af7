"""Cell sources applied explicitly in the cell pass (the fractional-step scheme's eq. 28).

Signature ``explicit_source(h, c, cgeo) -> (s1, s2)``, the momentum source per unit area
[m^2/s^2] in cell c's frame. The wave-propagation scheme folds gravity and the bed bump
into the edge flux differences instead and binds ``none``.
"""

from __future__ import annotations

from numba import njit

from unsgran.numerics.layout import C_DB1, C_DB2, C_GN, C_GT1, C_GT2


@njit(cache=True, inline="always")
def none(h, c, cgeo):
    return 0.0, 0.0


@njit(cache=True, inline="always")
def gravity(h, c, cgeo):
    """Tangential gravity and the bed-bump slope force, h (g_t - g_n grad b)."""
    gn = cgeo[c, C_GN]
    return h * (cgeo[c, C_GT1] - gn * cgeo[c, C_DB1]), h * (cgeo[c, C_GT2] - gn * cgeo[c, C_DB2])
