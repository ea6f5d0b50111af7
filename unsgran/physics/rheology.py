"""Basal rheologies: shear resistance per unit density tau [m^2/s^2] as Numba functions.

Signature ``basal_stress(h, speed, sigma, params) -> tau`` with h the thickness [m],
speed [m/s], sigma the effective basal normal stress per unit density
(1 - lambda) h (g_n + u.K.u) [m^2/s^2] and params a float64 array. The cell pass applies
tau against the motion without ever reversing it; at rest (speed 0) tau is the yield
capacity the wave-propagation scheme uses to hold deposits exactly still.
"""

from __future__ import annotations

from numba import njit


@njit(cache=True, inline="always")
def coulomb(h, speed, sigma, params):
    """Coulomb friction: tau = tan(phi_bed) sigma; params = [tan(phi_bed)] (0: frictionless)."""
    return params[0] * sigma
