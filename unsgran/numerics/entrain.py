"""The entrainment pass: erodible bed taken into the flow after a step (the law:
:mod:`unsgran.physics.entrainment`)."""

from __future__ import annotations

import math

from numba import njit, prange

from unsgran.layout import C_GN, C_K11, C_K12, C_K22, HP, HU, HV, P_LAM, P_U1, P_U2, H
from unsgran.numerics.blocks import block, n_blocks
from unsgran.numerics.cells import set_primitives
from unsgran.physics.entrainment import erosion_rate
from unsgran.physics.rheology import basal_stress


@njit(cache=True, parallel=True, error_model="numpy")
def entrain_pass(q, prim, geo, par, ero, dt, erodible, eroded):
    """Entrain erodible bed into every wet, moving cell over a step dt [s], in place.

    The depth dt * rate (:func:`unsgran.physics.entrainment.erosion_rate`, from the basal
    shear stress of the rheology at the cell's speed) is capped by what is left of the
    cell's erodible depth ``erodible`` [m]; ``eroded`` [m] accumulates it. The entrained
    material joins the flow at rest: h grows, the momentum stays (so the flow slows), the
    pore variable keeps its specific value. The bed itself does not move
    (docs/entrainment.md). Runs after a whole step, on an accepted state; ``ero`` holds
    the entrainment law's parameters (:mod:`unsgran.physics.entrainment`).
    """
    cgeo = geo.cgeo
    h_dry, rheo_kind, rheo = par.h_dry, par.rheo_kind, par.rheo
    pore_kind, pore = par.pore_kind, par.pore
    n_cell = q.shape[0]
    for b in prange(n_blocks(n_cell)):
        start, stop = block(b, n_cell)
        for c in range(start, stop):
            h = q[c, H]
            left = erodible[c] - eroded[c]
            if h <= h_dry or left <= 0.0:
                continue
            u1 = prim[c, P_U1]
            u2 = prim[c, P_U2]
            speed = math.sqrt(u1 * u1 + u2 * u2)
            if speed == 0.0:
                continue
            gn = cgeo[c, C_GN]
            centripetal = cgeo[c, C_K11] * u1 * u1 + 2.0 * cgeo[c, C_K12] * u1 * u2 + cgeo[c, C_K22] * u2 * u2
            sigma = (1.0 - prim[c, P_LAM]) * h * max(gn + centripetal, 0.0)
            depth = dt * erosion_rate(basal_stress(rheo_kind, h, speed, sigma, rheo), speed, ero)
            if depth <= 0.0:
                continue
            if depth >= left:
                depth = left
                eroded[c] = erodible[c]
            else:
                eroded[c] = min(eroded[c] + depth, erodible[c])
            h_new = h + depth
            hp = q[c, HP] * (h_new / h)
            q[c, H] = h_new
            q[c, HP] = hp
            m1 = q[c, HU]
            m2 = q[c, HV]
            set_primitives(prim, c, h_new, m1, m2, hp, h_dry, gn, rheo_kind, rheo, pore_kind, pore)
