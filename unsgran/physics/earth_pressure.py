"""Earth-pressure coefficient k as a function of the velocity divergence.

Signature ``earth_pressure(div, params) -> k``; div [1/s] is the cell's velocity
divergence from the previous step's edge velocities (lagged by one step).
"""

from __future__ import annotations

import math

from numba import njit


@njit(cache=True, inline="always")
def active_passive(div, params):
    """k_act where the flow extends (div >= 0, also at rest), k_pass where it is compressed;
    params = [k_act, k_pass]. The hydrostatic law (Mangeney, D-Claw, most codes) is
    k_act = k_pass = 1."""
    return params[0] if div >= 0.0 else params[1]


def savage_hutter_coefficients(phi_int_deg: float, phi_bed_deg: float) -> tuple[float, float]:
    """Savage & Hutter (1989) active and passive coefficients (k_act <= 1 <= k_pass).

    k_act/pass = (2 / cos^2 phi_int) (1 -/+ sqrt(1 - cos^2 phi_int / cos^2 phi_bed)) - 1;
    requires phi_int >= phi_bed.
    """
    ci = math.cos(math.radians(phi_int_deg)) ** 2
    cb = math.cos(math.radians(phi_bed_deg)) ** 2
    root = math.sqrt(max(0.0, 1.0 - ci / cb))
    return 2.0 / ci * (1.0 - root) - 1.0, 2.0 / ci * (1.0 + root) - 1.0
