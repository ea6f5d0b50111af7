"""Earth-pressure coefficient k as a function of the velocity divergence.

One law, :func:`active_passive` ``(div, params) -> k``, which the cell passes call
directly (its coefficients give the hydrostatic and the Savage-Hutter pressure); div is
the Green-Gauss divergence [1/s] of the cell's current velocities, exactly 0 in a cell at
rest or in uniform flow (:mod:`unsgran.numerics.deformation`). A cell has one k on all
its edges; at rest that of div = 0.
"""

from __future__ import annotations

import math

from unsgran.jit import per_item_callable


@per_item_callable
def active_passive(div, params):
    """k_act where the flow extends (div > 0), k_pass where it is compressed (div < 0);
    params = [k_act, k_pass, rate]. The hydrostatic law (Mangeney, D-Claw, most codes) is
    k_act = k_pass = 1.

    With rate > 0 [1/s], k reaches its limit only once |div| >= rate and blends linearly
    from k = 1 at div = 0 (no deformation) towards it. The sharp switch (rate = 0, Savage
    & Hutter 1989) flips k by a factor k_pass / k_act (5.3 for the paper's angles) on the
    sign of the divergence, however small: nearly resting deposits then oscillate cell by
    cell between the two limits and never stop.
    """
    limit = params[0] if div >= 0.0 else params[1]
    rate = params[2]
    # One assignment under the branch (not an early return with the division after it):
    # the same values, but the cell pass, which calls this twice per cell, ran 1.6x slower
    # with the early-return form even at rate = 0.
    if rate > 0.0:
        limit = 1.0 + (limit - 1.0) * min(1.0, abs(div) / rate)
    return limit


@per_item_callable
def depends_on_divergence(params):
    """True if :func:`active_passive` with ``params`` = [k_act, k_pass, rate] gives
    different k for different divergences: not for the hydrostatic law (k_act = k_pass =
    1), nor for k_act = k_pass with the sharp switch (rate = 0)."""
    return params[0] != params[1] or (params[2] > 0.0 and params[0] != 1.0)


def savage_hutter_coefficients(phi_int_deg: float, phi_bed_deg: float) -> tuple[float, float]:
    """Savage & Hutter (1989) active and passive coefficients (k_act <= 1 <= k_pass).

    k_act/pass = (2 / cos^2 phi_int) (1 -/+ sqrt(1 - cos^2 phi_int / cos^2 phi_bed)) - 1;
    requires phi_int >= phi_bed.
    """
    ci = math.cos(math.radians(phi_int_deg)) ** 2
    cb = math.cos(math.radians(phi_bed_deg)) ** 2
    root = math.sqrt(max(0.0, 1.0 - ci / cb))
    return 2.0 / ci * (1.0 - root) - 1.0, 2.0 / ci * (1.0 + root) - 1.0
