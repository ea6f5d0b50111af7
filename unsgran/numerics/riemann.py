"""HLLC and HLL approximate Riemann solvers for the homogeneous edge problem, as Numba functions.

Both solve the 1-D problem normal to an edge, each side given by its thickness h [m],
normal and tangential velocity un, ut [m/s], specific pore variable p and pressure
coefficient kg [m/s^2] (wave speed c = sqrt(kg h)).

They return the fluctuations of the homogeneous problem, ``A- = F - f(q_L)`` and
``A+ = f(q_R) - F`` with F the HLLC / HLL flux, carried by the waves ``W1 = q* - q_L``,
``W3 = q_R - q*`` of the HLL intermediate state (paper eq. 22). The source is not folded
in here: the wave-propagation scheme balances it against the pressure of the edge
states it gives the solver (see :mod:`unsgran.numerics.edge_flux` and docs/numerics.md),
so the solver itself is the classical one, shared with the fractional-step scheme.

HLLC's contact (speed s2, eq. 24) carries the tangential velocity and the pore variable;
it is upwinded by s2, whose sign is that of the HLL mass flux (s2 = mass flux / h*), so
the upwinding does not depend on the edge's orientation. HLL splits those by the HLL
flux. Wave speeds (paper 3.2-3.4, sqrt(g h) read as the model's c): the exact dry-bed
front speeds u -/+ 2c where one side is dry, and between two wet states the Einfeldt
bounds (which contain the paper's u_L - c_L and u_R + c_R).

Every solver returns ``(am_h, am_n, am_t, am_p, ap_h, ap_n, ap_t, ap_p, s_max)``: the
fluctuations into the left and the right cell per unit edge length and the largest
wave speed [m/s]. The edge passes call :func:`riemann` with the solver's kind
(:data:`SOLVERS`, the case file's ``[numerics] riemann``), an integer the stepper chooses
once per run.
"""

from __future__ import annotations

import math

from unsgran.jit import per_item, per_item_callable

# Thickness [m] below which a side counts as dry in the solvers: far below any physical
# layer, it only keeps round-off residues of drained cells out of the wave speeds.
H_EPS = 1e-15

# Kinds of solver, the ``kind`` argument of :func:`riemann`.
HLLC = 0
HLL = 1
#: case-file name -> kind
SOLVERS = {"hllc": HLLC, "hll": HLL}


@per_item_callable
def wave_speeds(hl, unl, kgl, hr, unr, kgr):
    """(s1, s2, s3): slowest, contact and fastest wave speed [m/s]; all 0 if both sides are dry."""
    if hl <= H_EPS and hr <= H_EPS:
        return 0.0, 0.0, 0.0
    cl = math.sqrt(kgl * hl) if hl > H_EPS else 0.0
    cr = math.sqrt(kgr * hr) if hr > H_EPS else 0.0
    if hl <= H_EPS:  # dry bed on the left: a single right rarefaction, front at u_R - 2 c_R
        s1 = unr - 2.0 * cr
        s3 = unr + cr
    elif hr <= H_EPS:  # dry bed on the right: front at u_L + 2 c_L
        s1 = unl - cl
        s3 = unl + 2.0 * cl
    else:
        sl = math.sqrt(hl)
        sr = math.sqrt(hr)
        u_roe = (sl * unl + sr * unr) / (sl + sr)
        c_roe = math.sqrt(0.5 * (kgl * hl + kgr * hr))
        s1 = min(unl - cl, u_roe - c_roe)
        s3 = max(unr + cr, u_roe + c_roe)
    if s3 - s1 < 1e-12:  # no pressure (kg = 0): pure advection; keep the waves apart
        s1 -= 5e-13
        s3 += 5e-13
    den = hr * (unr - s3) - hl * (unl - s1)  # < 0 whenever a side is wet
    if den > -1e-200:
        return s1, 0.5 * (s1 + s3), s3
    s2 = (s1 * hr * (unr - s3) - s3 * hl * (unl - s1)) / den
    return s1, s2, s3


@per_item_callable
def physical_flux(h, un, ut, p, kg):
    """Normal flux (mass, normal momentum, tangential momentum, pore) of one state."""
    q = h * un
    return q, q * un + 0.5 * kg * h * h, q * ut, q * p


@per_item
def hll_normal(hl, unl, hr, unr, fl0, fl1, fr0, fr1, s1, s3):
    """Mass and normal-momentum fluctuations (am_h, am_n, ap_h, ap_n) of the HLL waves."""
    z0 = fr0 - fl0
    z1 = fr1 - fl1
    if s1 >= 0.0:
        return 0.0, 0.0, z0, z1
    if s3 <= 0.0:
        return z0, z1, 0.0, 0.0
    dh = hr - hl
    dm = hr * unr - hl * unl
    w = s1 / (s3 - s1)
    am_h = w * (s3 * dh - z0)
    am_n = w * (s3 * dm - z1)
    return am_h, am_n, z0 - am_h, z1 - am_n


@per_item
def hll_scalar(s1, s3, ql, qr, fl, fr):
    """HLL flux of one transported component."""
    if s1 >= 0.0:
        return fl
    if s3 <= 0.0:
        return fr
    return (s3 * fl - s1 * fr + s1 * s3 * (qr - ql)) / (s3 - s1)


@per_item_callable
def hllc(hl, unl, utl, pl, kgl, hr, unr, utr, pr, kgr):
    """HLLC (paper sec. 3.3, eq. 27)."""
    s1, s2, s3 = wave_speeds(hl, unl, kgl, hr, unr, kgr)
    fl0, fl1, fl2, fl3 = physical_flux(hl, unl, utl, pl, kgl)
    fr0, fr1, fr2, fr3 = physical_flux(hr, unr, utr, pr, kgr)
    am_h, am_n, ap_h, ap_n = hll_normal(hl, unl, hr, unr, fl0, fl1, fr0, fr1, s1, s3)
    mass = fl0 + am_h
    # Upwinded by the contact speed s2 (the paper's HLLC), of the sign of the mass flux.
    if s2 >= 0.0:
        f_t = mass * (utl if hl > H_EPS else utr)
        f_p = mass * (pl if hl > H_EPS else pr)
    else:
        f_t = mass * (utr if hr > H_EPS else utl)
        f_p = mass * (pr if hr > H_EPS else pl)
    return am_h, am_n, f_t - fl2, f_p - fl3, ap_h, ap_n, fr2 - f_t, fr3 - f_p, max(abs(s1), abs(s3))


@per_item_callable
def hll(hl, unl, utl, pl, kgl, hr, unr, utr, pr, kgr):
    """HLL (two waves, paper sec. 3.2, eq. 23)."""
    s1, s2, s3 = wave_speeds(hl, unl, kgl, hr, unr, kgr)
    fl0, fl1, fl2, fl3 = physical_flux(hl, unl, utl, pl, kgl)
    fr0, fr1, fr2, fr3 = physical_flux(hr, unr, utr, pr, kgr)
    am_h, am_n, ap_h, ap_n = hll_normal(hl, unl, hr, unr, fl0, fl1, fr0, fr1, s1, s3)
    f_t = hll_scalar(s1, s3, hl * utl, hr * utr, fl2, fr2)
    f_p = hll_scalar(s1, s3, hl * pl, hr * pr, fl3, fr3)
    return am_h, am_n, f_t - fl2, f_p - fl3, ap_h, ap_n, fr2 - f_t, fr3 - f_p, max(abs(s1), abs(s3))


@per_item
def riemann(kind, hl, unl, utl, pl, kgl, hr, unr, utr, pr, kgr):
    """The solver of ``kind`` (:data:`SOLVERS`) on the edge problem (see :func:`hllc`)."""
    if kind == HLL:
        return hll(hl, unl, utl, pl, kgl, hr, unr, utr, pr, kgr)
    return hllc(hl, unl, utl, pl, kgl, hr, unr, utr, pr, kgr)
