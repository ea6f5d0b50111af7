"""The cell passes: gather the edges into each cell, apply the sources and basal
friction, update the primitives; Heun's average. (After a step: the positivity drain,
:mod:`unsgran.numerics.drain`, and the entrainment pass, :mod:`unsgran.numerics.entrain`.)
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from unsgran.jit import per_item
from unsgran.layout import (
    C_AREA,
    C_GN,
    C_INRAD,
    C_K11,
    C_K12,
    C_K22,
    E_NL1,
    E_NL2,
    E_NR1,
    E_NR2,
    F_DIV,
    F_MASS,
    F_ML1,
    F_ML2,
    F_MR1,
    F_MR2,
    F_PORE,
    F_SIG,
    F_UT,
    HP,
    HU,
    HV,
    P_DIV,
    P_H,
    P_LAM,
    P_P,
    P_TAUS,
    P_U1,
    P_U2,
    PH_DRAG,
    PH_INT,
    PH_SOURCE,
    H,
)
from unsgran.numerics.active import idle, is_quiet
from unsgran.numerics.blocks import block, n_blocks
from unsgran.numerics.frame import from_edge
from unsgran.numerics.prefetch import prefetch_cell_edges
from unsgran.physics.earth_pressure import active_passive
from unsgran.physics.pore import pore_ratio, pore_relax
from unsgran.physics.rheology import basal_stress
from unsgran.physics.sources import gravity_source


@njit(cache=True, parallel=True, error_model="numpy")
def cell_pass(q, prim, geo, par, buf, held, skip, dt, q_new, prim_new, h_max, speed_max):
    """Advance every cell but the quiet ones (see :func:`update_cell`,
    :mod:`unsgran.numerics.active`); returns the number of bad cells.

    Also folds the state at the start of the step (an accepted state) into the running
    peak thickness and speed ``h_max``, ``speed_max`` (n_cell,); pass empty arrays for a
    stage whose start state is not recorded (the intermediate stage of order 2).
    """
    n_cell = q.shape[0]
    record = h_max.shape[0] == n_cell and speed_max.shape[0] == n_cell
    cell_edges, egeo, eflux = geo.cell_edges, geo.egeo, buf.eflux
    quiet, busy = skip.quiet, skip.cells
    bad = 0
    for b in prange(n_blocks(n_cell)):
        start, stop = block(b, n_cell)
        if idle(busy, start):
            continue
        for c in range(start, stop):
            if is_quiet(quiet, c):
                continue
            prefetch_cell_edges(c, n_cell, cell_edges, eflux, egeo)
            if record:
                if q[c, H] > h_max[c]:
                    h_max[c] = q[c, H]
                speed = math.sqrt(prim[c, P_U1] ** 2 + prim[c, P_U2] ** 2)
                if speed > speed_max[c]:
                    speed_max[c] = speed
            bad += update_cell(c, q, prim, geo, buf, held, dt, par, q_new, prim_new, skip.fixed)
    return bad


@njit(cache=True, parallel=True)
def finite_cells(q, skip):
    """True if the state ``q`` of every cell a step computed is finite (the cells ``skip``
    skipped, :class:`~unsgran.numerics.args.Skip`, did not change)."""
    quiet, busy = skip.quiet, skip.cells
    n_cell = q.shape[0]
    bad = 0
    for b in prange(n_blocks(n_cell)):
        start, stop = block(b, n_cell)
        count = 0
        if not idle(busy, start):
            for c in range(start, stop):
                if not is_quiet(quiet, c):
                    for j in range(q.shape[1]):
                        count += 0 if math.isfinite(q[c, j]) else 1
        bad += count
    return bad == 0


@njit(cache=True, error_model="numpy")
def recompute_cells(cells, q, prim, geo, par, buf, held, dt, q_new, prim_new, fixed):
    """Advance the listed cells again (after their edge fluxes changed); returns bad cells."""
    bad = 0
    for i in range(len(cells)):
        c = np.uint64(cells[i])  # unsigned, as in cell_pass: the same compiled update_cell
        bad += update_cell(c, q, prim, geo, buf, held, dt, par, q_new, prim_new, fixed)
    return bad


@per_item
def update_cell(c, q, prim, geo, buf, held, dt, par, q_new, prim_new, fixed):
    """Gather the edges into cell c, apply the cell sources and basal friction (``geo``,
    ``buf``, ``par``: the run's geometry, buffers and parameters, :mod:`unsgran.numerics.args`).

    Order: transport (edge fluxes), explicit sources (fractional step: the cell's gravity
    and bed force at the new thickness; wave propagation: the edges carry them at the
    thickness of the step's start, and the non-hydrostatic part 1 - alpha of them
    (``balance``, :mod:`unsgran.numerics.balance`) is brought to the new thickness here,
    as the fractional-step scheme has it, so that material entering a cell within the
    step is driven as the cell's own), cross-slope
    internal friction (on moving cells only: at rest the sign of the shear comes from the
    neighbours alone; bounded so that it never reverses the shear it resists, see
    :func:`internal_friction`), pore-pressure relaxation, basal friction, basal drag. Basal
    friction (Coulomb or any rheology) may only reduce the momentum, never reverse it: a
    cell whose driving force is below the yield stress stops within the step and has
    velocity exactly 0; a cell the rest pass holds (``held[c]`` = 1; an empty ``held``:
    none) keeps zero momentum. The internal friction takes the earth-pressure coefficient
    of the start state's divergence (``prim``, :mod:`unsgran.numerics.deformation`).
    Writes q_new and the primitives prim_new (n_cell, N_PRIM) but their divergence and
    pressure coefficient, which the prepare pass adds; with an empty prim_new (Heun's
    second stage, whose primitives :func:`average_states` computes from the average) only
    q_new. Returns 1 if the new state is negative or non-finite, else 0.

    ``fixed`` (n_cell,) uint8, where not empty: set to 1 if the update is the identity
    for any dt (no mass or pore flux crosses any edge, and the momentum was 0 and stays
    0: held, dry, or a push its static friction exceeds; :mod:`unsgran.numerics.active`),
    else 0; in Heun's second stage (an empty prim_new) cleared only, so that it says so
    of both stages.
    """
    cgeo, egeo, cell_edges, cell_edge_side = geo.cgeo, geo.egeo, geo.cell_edges, geo.cell_edge_side
    eflux, balance = buf.eflux, buf.balance
    h_dry, phys, rheo_kind, rheo, epress = par.h_dry, par.phys, par.rheo_kind, par.rheo, par.epress
    pore_kind, pore = par.pore_kind, par.pore
    dh = 0.0
    dp = 0.0
    dm1 = 0.0
    dm2 = 0.0
    crossed = False  # mass or pore flux on an edge
    for k in range(3):
        e = cell_edges[c, k]
        crossed |= (eflux[e, F_MASS] != 0.0) | (eflux[e, F_PORE] != 0.0)
        if cell_edge_side[c, k] == 0:
            dh -= eflux[e, F_MASS]
            dp -= eflux[e, F_PORE]
            dm1 -= eflux[e, F_ML1]
            dm2 -= eflux[e, F_ML2]
        else:
            dh += eflux[e, F_MASS]
            dp += eflux[e, F_PORE]
            dm1 -= eflux[e, F_MR1]
            dm2 -= eflux[e, F_MR2]
    area = cgeo[c, C_AREA]
    k_dt = dt / area
    h = q[c, H] + k_dt * dh
    hp = q[c, HP] + k_dt * dp
    m1 = q[c, HU] + k_dt * dm1
    m2 = q[c, HV] + k_dt * dm2
    if h < 0.0 and h > -1e-12 * (q[c, H] + abs(k_dt * dh)) - 1e-290:
        h = 0.0  # round-off of a cell drained exactly empty (or of a denormal residue)
    if phys[PH_SOURCE] != 0.0:
        s1, s2 = gravity_source(h, c, cgeo)
        m1 += dt * phys[PH_SOURCE] * s1
        m2 += dt * phys[PH_SOURCE] * s2
    elif balance[c] < 1.0:
        s1, s2 = gravity_source(h - q[c, H], c, cgeo)
        m1 += dt * (1.0 - balance[c]) * s1
        m2 += dt * (1.0 - balance[c]) * s2
    gn = cgeo[c, C_GN]
    k_earth = active_passive(prim[c, P_DIV], epress)
    u1 = prim[c, P_U1]
    u2 = prim[c, P_U2]
    if phys[PH_INT] > 0.0 and h > h_dry and (u1 != 0.0 or u2 != 0.0):
        f1, f2, du1, du2 = internal_friction(
            c, cgeo, egeo, cell_edges, cell_edge_side, eflux, h, k_earth, phys[PH_INT]
        )
        m1 += max(-h * du1, min(dt * f1, h * du1))
        m2 += max(-h * du2, min(dt * f2, h * du2))
    hp = pore_relax(pore_kind, h, hp, gn, dt, pore)

    lam = pore_ratio(pore_kind, h, hp, gn, pore)
    centripetal = cgeo[c, C_K11] * u1 * u1 + 2.0 * cgeo[c, C_K12] * u1 * u2 + cgeo[c, C_K22] * u2 * u2
    sigma = (1.0 - lam) * h * max(gn + centripetal, 0.0)  # take-off: no negative stress
    tau = basal_stress(rheo_kind, h, math.sqrt(u1 * u1 + u2 * u2), sigma, rheo)
    m_abs = math.sqrt(m1 * m1 + m2 * m2)
    if m_abs > 0.0:
        keep = max(0.0, 1.0 - dt * tau / m_abs)
        m1 *= keep
        m2 *= keep
    stopped = h <= h_dry or (held.shape[0] != 0 and held[c] == 1)
    if stopped:
        m1 = 0.0
        m2 = 0.0
    if h > h_dry and phys[PH_DRAG] > 0.0:  # -3 v_f mu u / (rho h), integrated exactly over the step
        decay = math.exp(-dt * phys[PH_DRAG] / (h * h))
        m1 *= decay
        m2 *= decay
    if fixed.shape[0] != 0:
        # the momentum stays 0 for any dt: held, dry, or the friction stops any step's push
        # (tau A above it by far more than the round-off of the stop, 1e-15)
        same = not crossed and unchanged(m1, q[c, HU]) and unchanged(m2, q[c, HV])
        if same:
            held_still = stopped or tau * area >= (1.0 + 1e-12) * math.sqrt(dm1 * dm1 + dm2 * dm2)
            same = held_still and unchanged(h, q[c, H]) and unchanged(hp, q[c, HP])
        if prim_new.shape[0] != 0:
            fixed[c] = 1 if same else 0
        elif not same:
            fixed[c] = 0
    q_new[c, H] = h
    q_new[c, HU] = m1
    q_new[c, HV] = m2
    q_new[c, HP] = hp
    if prim_new.shape[0] != 0:  # Heun's second stage takes its primitives from the average
        set_primitives(prim_new, c, h, m1, m2, hp, h_dry, gn, rheo_kind, rheo, pore_kind, pore)
    if h >= 0.0 and math.isfinite(h) and math.isfinite(m1) and math.isfinite(m2) and math.isfinite(hp):
        return 0
    return 1


@per_item
def unchanged(new, old):
    """True if the value ``new`` has the bits of ``old`` (equal, and zeros of one sign)."""
    return new == old and math.copysign(1.0, new) == math.copysign(1.0, old)


@per_item
def internal_friction(c, cgeo, egeo, cell_edges, cell_edge_side, eflux, h, k_earth, sin_phi_int):
    """Cross-slope internal friction of eqs. (3)-(4) in the cell frame [m^2/s^2].

    -sgn(du1/dx2) h k d2[g_n h (1-lambda)] sin(phi_int) along t1 and
    -sgn(du2/dx1) h k d1[g_n h (1-lambda)] sin(phi_int) along t2 (Iverson & Denlinger 2001;
    the paper's eq. (4) prints d/dy twice, read as the cross derivatives), with
    Green-Gauss gradients from the edge means; returns those two and the velocity
    differences [m/s] of the two shears across the cell, |du1/dx2| 2 r and |du2/dx1| 2 r
    (r the inradius, 2 r the centroid spacing of an equilateral triangle): over a step the
    term changes the cell's velocity by no more than that, so that, as basal friction,
    it reduces the shear it resists but never reverses it (docs/physics.md).
    """
    g12 = 0.0
    g21 = 0.0
    s1 = 0.0
    s2 = 0.0
    for k in range(3):
        e = cell_edges[c, k]
        if cell_edge_side[c, k] == 0:  # nu (left -> right) in this cell's frame, and outward sign
            nu1 = egeo[e, E_NL1]
            nu2 = egeo[e, E_NL2]
            out = 1.0
        else:
            nu1 = egeo[e, E_NR1]
            nu2 = egeo[e, E_NR2]
            out = -1.0
        a1, a2 = from_edge(eflux[e, F_DIV], eflux[e, F_UT], nu1, nu2)  # mean velocity x length
        g12 += a1 * out * nu2
        g21 += a2 * out * nu1
        s1 += eflux[e, F_SIG] * out * nu1
        s2 += eflux[e, F_SIG] * out * nu2
    area = cgeo[c, C_AREA]
    f1 = -math.copysign(1.0, g12) * h * k_earth * (s2 / area) * sin_phi_int if g12 != 0.0 else 0.0
    f2 = -math.copysign(1.0, g21) * h * k_earth * (s1 / area) * sin_phi_int if g21 != 0.0 else 0.0
    spacing = 2.0 * cgeo[c, C_INRAD]
    return f1, f2, abs(g12) / area * spacing, abs(g21) / area * spacing


@per_item
def set_primitives(prim, c, h, m1, m2, hp, h_dry, gn, rheo_kind, rheo, pore_kind, pore):
    """Velocity, pore variable, pore-pressure ratio and static friction capacity of a cell
    (``rheo_kind``, ``pore_kind``: the kinds of the rheology and of the pore closure). The
    velocity divergence and the pressure coefficient come from the velocities, before the
    edges use them (:mod:`unsgran.numerics.deformation`)."""
    wet = h > h_dry
    prim[c, P_H] = h
    prim[c, P_U1] = m1 / h if wet else 0.0
    prim[c, P_U2] = m2 / h if wet else 0.0
    prim[c, P_P] = hp / h if h > 0.0 else 0.0
    lam = pore_ratio(pore_kind, h, hp, gn, pore)
    prim[c, P_LAM] = lam
    prim[c, P_TAUS] = basal_stress(rheo_kind, h, 0.0, (1.0 - lam) * h * gn, rheo)


@njit(cache=True, parallel=True, error_model="numpy")
def average_states(q, q1, q2, geo, par, skip, q_new, prim_new):
    """Heun's final stage of every cell but the quiet ones: q_new = (q + q2) / 2, with
    primitives. ``q1`` is stage 1's state (it may be the same array as q_new).

    A cell that both stages end at rest (momentum exactly 0: stopped by friction, held,
    or dry) ends the step at rest: stage 1 found that friction stops the start state's
    momentum within the step, so the exact Coulomb solution has stopped by its end. The
    plain average would keep half of the start momentum, a velocity that halves every
    step and never reaches 0, so the cell would never be weighed at rest and its edges
    would carry the moving scheme's mass fluxes: a deposit crept on at millimetres of
    thickness per step with velocities of 1e-36 m/s.
    """
    cgeo = geo.cgeo
    h_dry, rheo_kind, rheo = par.h_dry, par.rheo_kind, par.rheo
    pore_kind, pore = par.pore_kind, par.pore
    quiet, busy = skip.quiet, skip.cells
    n_cell = q.shape[0]
    for b in prange(n_blocks(n_cell)):
        start, stop = block(b, n_cell)
        if idle(busy, start):
            continue
        for c in range(start, stop):
            if is_quiet(quiet, c):
                continue
            stopped = q1[c, HU] == 0.0 and q1[c, HV] == 0.0 and q2[c, HU] == 0.0 and q2[c, HV] == 0.0
            h = 0.5 * (q[c, H] + q2[c, H])
            m1 = 0.5 * (q[c, HU] + q2[c, HU])
            m2 = 0.5 * (q[c, HV] + q2[c, HV])
            hp = 0.5 * (q[c, HP] + q2[c, HP])
            if h <= h_dry or stopped:
                m1 = 0.0
                m2 = 0.0
            q_new[c, H] = h
            q_new[c, HU] = m1
            q_new[c, HV] = m2
            q_new[c, HP] = hp
            gn = cgeo[c, C_GN]
            set_primitives(prim_new, c, h, m1, m2, hp, h_dry, gn, rheo_kind, rheo, pore_kind, pore)


@njit(cache=True, error_model="numpy")
def init_primitives(q, geo, par, prim):
    """Primitives of a state (at the start of a run). Serial: it runs once per state set
    from outside, and a parallel loop would add its compile time to every cold start; the
    cell index is unsigned, as in the passes, so that it shares their compiled
    :func:`set_primitives`."""
    cgeo = geo.cgeo
    h_dry, rheo_kind, rheo = par.h_dry, par.rheo_kind, par.rheo
    pore_kind, pore = par.pore_kind, par.pore
    for c in range(np.uint64(q.shape[0])):
        h, m1, m2, hp = q[c, H], q[c, HU], q[c, HV], q[c, HP]
        set_primitives(prim, c, h, m1, m2, hp, h_dry, cgeo[c, C_GN], rheo_kind, rheo, pore_kind, pore)
