"""Basal rheologies: shear resistance per unit density tau [m^2/s^2] as Numba functions.

Each law is ``law(h, speed, sigma, params) -> tau`` with h the thickness [m],
speed [m/s], sigma the effective basal normal stress per unit density
(1 - lambda) h (g_n + u.K.u) [m^2/s^2] and params a float64 array. The cell pass applies
tau against the motion without ever reversing it; at rest (speed 0) tau is the yield
capacity the wave-propagation scheme uses to hold deposits exactly still.

Each law comes with a frozen dataclass holding its parameters with units, which gives its
kind (an integer, the ``kind`` argument of :func:`basal_stress`, which the cell passes
call) and builds its parameter array; :data:`RHEOLOGIES` maps the case-file name
(``[material] rheology``) to it. docs/rheology.md gives the equations and typical values.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from unsgran.errors import CaseError
from unsgran.jit import per_item, per_item_callable

# Kinds of law, the ``kind`` argument of :func:`basal_stress`.
COULOMB = 0
VOELLMY = 1
MU_I = 2


@per_item
def coulomb(h, speed, sigma, params):
    """Coulomb friction: tau = tan(phi_bed) sigma; params = [tan(phi_bed)] (0: frictionless)."""
    return params[0] * sigma


@per_item_callable
def voellmy(h, speed, sigma, params):
    """Voellmy: tau = mu sigma + g |u|^2 / xi; params = [mu, g / xi [1/m]] (g = |gravity|).

    The turbulent term is a drag on the moving mass; at rest tau = mu sigma, the yield
    capacity.
    """
    return params[0] * sigma + params[1] * speed * speed


@per_item_callable
def mu_i(h, speed, sigma, params):
    """mu(I) (Jop, Forterre & Pouliquen 2006, depth-averaged): tau = mu(I) sigma with
    mu(I) = mu_s + (mu_2 - mu_s) I / (I_0 + I) and I = 5 |u| d / (2 h sqrt(sigma)).

    params = [mu_s, mu_2, I_0, 5 d / 2 [m]]. sqrt(sigma) = sqrt((1 - lambda) g_n h) is the
    basal pressure scale; the factor 5/2 is the Bagnold profile's ratio of the basal shear
    rate to |u| / h. At rest I = 0 and tau = mu_s sigma (the yield capacity); where the mass
    takes off (sigma = 0) there is no friction.
    """
    if sigma <= 0.0 or h <= 0.0:
        return 0.0
    inertial = params[3] * speed / (h * math.sqrt(sigma))
    return (params[0] + (params[1] - params[0]) * inertial / (params[2] + inertial)) * sigma


@per_item
def basal_stress(kind, h, speed, sigma, params):
    """tau [m^2/s^2] of the law of ``kind`` (:data:`COULOMB`, :data:`VOELLMY`, :data:`MU_I`)."""
    if kind == VOELLMY:
        return voellmy(h, speed, sigma, params)
    if kind == MU_I:
        return mu_i(h, speed, sigma, params)
    return coulomb(h, speed, sigma, params)


def _require(ok: bool, key: str, value, expected: str) -> None:
    if not ok:
        raise CaseError(f"[material] {key} = {value}: expected {expected}")


@dataclass(frozen=True)
class Coulomb:
    """Coulomb basal friction. phi_bed_deg : basal friction angle [deg]."""

    phi_bed_deg: float

    kind = COULOMB

    def params(self, gravity: float) -> np.ndarray:
        return np.array([math.tan(math.radians(self.phi_bed_deg))])

    def static_friction(self) -> float:
        """The friction coefficient at rest [-]."""
        return math.tan(math.radians(self.phi_bed_deg))


@dataclass(frozen=True)
class Voellmy:
    """Voellmy friction (Voellmy 1955; Salm 1993): dry-Coulomb plus turbulent drag.

    mu : Coulomb coefficient [-], >= 0.
    xi : turbulence coefficient [m/s^2], > 0.
    """

    mu: float
    xi: float

    kind = VOELLMY

    def __post_init__(self):
        _require(self.mu >= 0 and math.isfinite(self.mu), "voellmy_mu", self.mu, "a coefficient >= 0")
        _require(self.xi > 0 and math.isfinite(self.xi), "voellmy_xi", self.xi, "> 0 m/s^2")

    def params(self, gravity: float) -> np.ndarray:
        return np.array([self.mu, gravity / self.xi])

    def static_friction(self) -> float:
        return self.mu


@dataclass(frozen=True)
class MuI:
    """mu(I) rheology (GDR MiDi 2004; Jop, Forterre & Pouliquen 2006), depth-averaged.

    mu_s : friction coefficient at rest (I -> 0) [-].
    mu_2 : limiting friction coefficient (I -> infinity) [-], > mu_s.
    i_0 : inertial number at which mu is half way from mu_s to mu_2 [-], > 0.
    grain_diameter : d [m], > 0.
    """

    mu_s: float
    mu_2: float
    i_0: float
    grain_diameter: float

    kind = MU_I

    def __post_init__(self):
        _require(self.mu_s >= 0 and math.isfinite(self.mu_s), "mu_s", self.mu_s, "a coefficient >= 0")
        _require(
            self.mu_2 > self.mu_s and math.isfinite(self.mu_2),
            "mu_2",
            self.mu_2,
            f"a coefficient > mu_s = {self.mu_s}",
        )
        _require(self.i_0 > 0 and math.isfinite(self.i_0), "i_0", self.i_0, "an inertial number > 0")
        _require(
            self.grain_diameter > 0 and math.isfinite(self.grain_diameter),
            "grain_diameter",
            self.grain_diameter,
            "a diameter > 0 m",
        )

    def params(self, gravity: float) -> np.ndarray:
        return np.array([self.mu_s, self.mu_2, self.i_0, 2.5 * self.grain_diameter])

    def static_friction(self) -> float:
        return self.mu_s

    def steady_speed(self, h: float, theta_rad: float, gravity: float) -> float:
        """Depth-averaged speed [m/s] of steady uniform flow of thickness h [m] on a slope
        theta (mu_s < tan(theta) < mu_2): tan(theta) = mu(I) solved for I, then |u|."""
        t = math.tan(theta_rad)
        inertial = self.i_0 * (t - self.mu_s) / (self.mu_2 - t)
        return inertial * 2.0 * h * math.sqrt(gravity * math.cos(theta_rad) * h) / (5.0 * self.grain_diameter)


Rheology = Coulomb | Voellmy | MuI

#: case-file name -> (rheology class, its [material] keys -> field names). Coulomb takes
#: phi_bed, which every material has.
RHEOLOGIES: dict[str, tuple[type, dict[str, str]]] = {
    "coulomb": (Coulomb, {}),
    "voellmy": (Voellmy, {"voellmy_mu": "mu", "voellmy_xi": "xi"}),
    "mu-i": (MuI, {"mu_s": "mu_s", "mu_2": "mu_2", "i_0": "i_0", "grain_diameter": "grain_diameter"}),
}
#: the rheology of a material that names none (a material's ``rheology`` None: Coulomb
#: with phi_bed)
DEFAULT_RHEOLOGY = "coulomb"


def rheology_keys() -> set[str]:
    """Every [material] key that belongs to a non-Coulomb rheology."""
    return {k for _, keys in RHEOLOGIES.values() for k in keys}


def rheology_from_keys(name: str, values: dict, phi_bed_deg: float) -> Rheology:
    """The rheology called ``name`` from [material] values (missing keys are named)."""
    try:
        cls, keys = RHEOLOGIES[name]
    except KeyError:
        raise CaseError(
            f"[material] rheology = {name!r}: unknown; choose from {sorted(RHEOLOGIES)}"
        ) from None
    if cls is Coulomb:
        return Coulomb(phi_bed_deg)
    missing = [k for k in keys if k not in values]
    if missing:
        raise CaseError(f"[material] rheology = {name!r} needs {missing}")
    return cls(**{field: float(values[k]) for k, field in keys.items()})
