"""The cell source applied explicitly by the fractional-step scheme (its eq. 28 step).

The wave-propagation scheme folds the same forces into the edge flux differences instead.
"""

from __future__ import annotations

from unsgran.jit import per_item_callable
from unsgran.layout import C_DB1, C_DB2, C_GN, C_GT1, C_GT2


@per_item_callable
def gravity_source(h, c, cgeo):
    """Tangential gravity and the bed-bump slope force h (g_t - g_n grad b) [m^2/s^2]."""
    gn = cgeo[c, C_GN]
    return h * (cgeo[c, C_GT1] - gn * cgeo[c, C_DB1]), h * (cgeo[c, C_GT2] - gn * cgeo[c, C_DB2])
