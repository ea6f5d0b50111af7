"""Pore-pressure closures: the ratio lambda = p_b / (rho g_n h) and the basal drainage.

Two functions per closure, chosen together by the material's pore-pressure transport
(the closure's kind: :data:`DRY`, :data:`PRESSURE`, :data:`RATIO`, the ``kind`` argument
of the dispatchers the cell passes call): :func:`pore_ratio`
``(kind, h, hp, gn, params) -> lambda`` from the conserved pore variable hp, and
:func:`pore_relax` ``(kind, h, hp, gn, dt, params) -> hp``, which integrates the
diffusion source over a step exactly. The diffusion source of eq. (5), D d2p_b/dz2 at
the bed, is closed by the slowest vertical mode of a layer drained at its free surface (docs/physics.md):
d p_b/dt = -(pi^2 D / (4 h^2)) (p_b - rho_f g_n h), so p_b relaxes exponentially towards the
hydrostatic fluid pressure.

Parameter arrays (built by :class:`unsgran.physics.model.Model`):
- ``pressure`` (hp = h p_b [Pa m], the paper's eq. 5): [rho, rho_f, lambda_max, pi^2 D/4]
- ``ratio``    (hp = h lambda [m], undrained, Skempton B = 1): [rho_f / rho, lambda_max, pi^2 D/4]
lambda is clipped to [0, lambda_max] with lambda_max < 1, so the friction factor (1-lambda)
and the pressure coefficient (1-lambda) k + lambda stay positive however thin the layer.
"""

from __future__ import annotations

import math

from unsgran.jit import per_item

# Kinds of closure, the ``kind`` argument of :func:`pore_ratio` and :func:`pore_relax`.
DRY = 0
PRESSURE = 1
RATIO = 2
#: ``pore_pressure_transport`` -> kind (a dry material is :data:`DRY`)
TRANSPORTS = {"pressure": PRESSURE, "ratio": RATIO}


@per_item
def dry(h, hp, gn, params):
    """No pore fluid: lambda = 0 (Savage-Hutter)."""
    return 0.0


@per_item
def dry_relax(h, hp, gn, dt, params):
    return hp


@per_item
def pressure_ratio(h, hp, gn, params):
    """lambda = p_b / (rho g_n h) with p_b = hp / h."""
    if h <= 0.0 or gn <= 0.0:
        return 0.0
    lam = hp / (params[0] * gn * h * h)
    return min(max(lam, 0.0), params[2])


@per_item
def pressure_relax(h, hp, gn, dt, params):
    """p_b -> rho_f g_n h + (p_b - rho_f g_n h) exp(-pi^2 D dt / (4 h^2))."""
    if params[3] == 0.0 or h <= 0.0:
        return hp
    p_eq = params[1] * gn * h
    return h * (p_eq + (hp / h - p_eq) * math.exp(-params[3] * dt / (h * h)))


@per_item
def ratio_ratio(h, hp, gn, params):
    """lambda = hp / h."""
    if h <= 0.0:
        return 0.0
    return min(max(hp / h, 0.0), params[1])


@per_item
def ratio_relax(h, hp, gn, dt, params):
    """lambda -> rho_f / rho + (lambda - rho_f / rho) exp(-pi^2 D dt / (4 h^2))."""
    if params[2] == 0.0 or h <= 0.0:
        return hp
    return h * (params[0] + (hp / h - params[0]) * math.exp(-params[2] * dt / (h * h)))


@per_item
def pore_ratio(kind, h, hp, gn, params):
    """lambda of the closure of ``kind``."""
    if kind == PRESSURE:
        return pressure_ratio(h, hp, gn, params)
    if kind == RATIO:
        return ratio_ratio(h, hp, gn, params)
    return dry(h, hp, gn, params)


@per_item
def pore_relax(kind, h, hp, gn, dt, params):
    """hp after the drainage of a step dt [s] under the closure of ``kind``."""
    if kind == PRESSURE:
        return pressure_relax(h, hp, gn, dt, params)
    if kind == RATIO:
        return ratio_relax(h, hp, gn, dt, params)
    return dry_relax(h, hp, gn, dt, params)
