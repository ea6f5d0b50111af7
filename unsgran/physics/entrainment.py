"""Entrainment of an erodible bed layer: the erosion rate [m/s] of the laws on offer.

Both laws are ends of one rate, so the kernel evaluates a single expression and never
branches on the law (the law only sets the coefficients):

    rate = E_0 + max(0, tau_b - tau_c) |u| / (rho e_b)     [m/s]

with tau_b = rho tau the basal shear stress of the flow's rheology [Pa], |u| the speed.

- ``constant``: rate = E_0 [m/s] wherever the flow is wet and moving.
- ``shear-threshold``: erosion-energy law with a threshold — the power the basal shear
  stress in excess of the bed's strength tau_c [Pa] does on the bed, (tau_b - tau_c)|u|
  [W/m^2], spent at e_b [J/kg] per unit eroded mass (the erosion-energy idea of Sovilla et
  al. 2006; here with the excess over tau_c, so that the rate rises from 0 at the
  threshold).

The eroded bed material joins the flow at the flow's bulk density (one volume for one
volume) and at rest (zero momentum). The laws' ``params(rho)`` give the kernel's array
[E_0 [m/s], 1 / (rho e_b) [1/Pa], tau_c [Pa], rho [kg/m^3]]; docs/entrainment.md explains
where the rate is applied.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from unsgran.errors import CaseError
from unsgran.jit import per_item


@per_item
def erosion_rate(tau, speed, params):
    """Erosion rate [m/s] for the rheology's tau [m^2/s^2] (per unit density) and speed
    [m/s]; params = [E_0, 1 / (rho e_b), tau_c, rho] (see the module docstring)."""
    excess = params[3] * tau - params[2]
    return params[0] + (params[1] * excess * speed if excess > 0.0 else 0.0)


@dataclass(frozen=True)
class ConstantRate:
    """Constant erosion rate ``rate`` [m/s] (> 0) wherever the flow is wet and moving."""

    rate: float

    def __post_init__(self):
        if not (self.rate > 0 and math.isfinite(self.rate)):
            raise CaseError(f"[entrainment] rate = {self.rate}: expected a rate > 0 m/s")

    def params(self, density: float) -> np.ndarray:
        return np.array([self.rate, 0.0, 0.0, density])


@dataclass(frozen=True)
class ShearThreshold:
    """Erosion-energy law above a threshold stress.

    critical_stress : tau_c [Pa], >= 0: the bed does not erode below it.
    erosion_energy : e_b [J/kg], > 0: energy spent per unit of eroded mass.
    """

    erosion_energy: float
    critical_stress: float = 0.0

    def __post_init__(self):
        if not (self.erosion_energy > 0 and math.isfinite(self.erosion_energy)):
            raise CaseError(f"[entrainment] erosion_energy = {self.erosion_energy}: expected > 0 J/kg")
        if not (self.critical_stress >= 0 and math.isfinite(self.critical_stress)):
            raise CaseError(f"[entrainment] critical_stress = {self.critical_stress}: expected >= 0 Pa")

    def params(self, density: float) -> np.ndarray:
        return np.array([0.0, 1.0 / (density * self.erosion_energy), self.critical_stress, density])


Entrainment = ConstantRate | ShearThreshold

#: case-file name -> (law, its [entrainment] keys -> field names, the optional ones)
LAWS: dict[str, tuple[type, dict[str, str], tuple[str, ...]]] = {
    "constant": (ConstantRate, {"rate": "rate"}, ()),
    "shear-threshold": (
        ShearThreshold,
        {"erosion_energy": "erosion_energy", "critical_stress": "critical_stress"},
        ("critical_stress",),
    ),
}


def law_from_keys(name: str, values: dict, source: str = "") -> Entrainment:
    """The entrainment law called ``name`` from [entrainment] values (missing keys named)."""
    where = f"{source}: " if source else ""
    try:
        cls, keys, optional = LAWS[name]
    except KeyError:
        raise CaseError(f"{where}[entrainment] law = {name!r}: unknown; choose from {sorted(LAWS)}") from None
    missing = [k for k in keys if k not in values and k not in optional]
    if missing:
        raise CaseError(f"{where}[entrainment] law = {name!r} needs {missing}")
    foreign = sorted(k for _, other, _ in LAWS.values() for k in other if k not in keys and k in values)
    if foreign:
        raise CaseError(f"{where}[entrainment] {foreign} do not apply to law = {name!r}; remove them")
    return cls(**{field: float(values[k]) for k, field in keys.items() if k in values})
