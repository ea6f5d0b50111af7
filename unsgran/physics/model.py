"""Materials as frozen dataclasses with units, and the Model the solver binds.

A material knows which laws fill the physics seams (their kinds: integers the kernels
branch on, :mod:`unsgran.physics.rheology`, :mod:`unsgran.physics.pore`) and the float
parameters they take; the kernels only ever see plain arrays and integers. The dry
Savage-Hutter material is the Iverson-Denlinger model with lambda = 0 and no pore fluid:
the same kernels, with the pore closure of kind ``DRY`` and the fluid coefficients zero.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from unsgran.errors import CaseError
from unsgran.layout import N_PHYS, PH_DRAG, PH_INT, PH_VISC
from unsgran.physics.earth_pressure import savage_hutter_coefficients
from unsgran.physics.entrainment import Entrainment
from unsgran.physics.pore import DRY, TRANSPORTS
from unsgran.physics.rheology import Coulomb, Rheology

EARTH_PRESSURES = ("hydrostatic", "savage-hutter")
PORE_TRANSPORTS = tuple(TRANSPORTS)


def _check(ok: bool, key: str, value, expected: str) -> None:
    if not ok:
        raise CaseError(f"[material] {key} = {value}: expected {expected}")


@dataclass(frozen=True)
class SavageHutter:
    """Dry granular material (Savage-Hutter).

    phi_bed_deg : basal friction angle [deg], 0 <= phi_bed < 90 (0: frictionless).
    phi_int_deg : internal friction angle [deg]; must be >= phi_bed for "savage-hutter".
    earth_pressure : "hydrostatic" (k = 1) or "savage-hutter" (active/passive k).
    earth_pressure_rate : velocity divergence [1/s] at which the Savage-Hutter k reaches
        its active or passive limit (blending from 1 at no deformation); 0: sharp switch.
    density : bulk density [kg/m^3] (pressures in outputs; basal stress of the entrainment law).
    rheology : the basal rheology (:mod:`unsgran.physics.rheology`); None: Coulomb with
        phi_bed.
    """

    phi_bed_deg: float = 30.0
    phi_int_deg: float = 35.0
    earth_pressure: str = "hydrostatic"
    density: float = 1600.0
    earth_pressure_rate: float = 0.0
    rheology: Rheology | None = None

    def __post_init__(self):
        for name in ("phi_bed_deg", "phi_int_deg"):
            v = getattr(self, name)
            _check(0.0 <= v < 90.0, name[:-4], v, "an angle in degrees in [0, 90)")
        _check(
            self.earth_pressure in EARTH_PRESSURES,
            "earth_pressure",
            repr(self.earth_pressure),
            f"one of {list(EARTH_PRESSURES)}",
        )
        if self.earth_pressure == "savage-hutter" and self.phi_int_deg < self.phi_bed_deg:
            raise CaseError(
                f"[material] phi_int = {self.phi_int_deg} < phi_bed = {self.phi_bed_deg}: the "
                "Savage-Hutter earth pressure needs phi_int >= phi_bed (or use earth_pressure = "
                '"hydrostatic")'
            )
        _check(self.density > 0, "density", self.density, "> 0 kg/m^3")
        _check(self.earth_pressure_rate >= 0, "earth_pressure_rate", self.earth_pressure_rate, ">= 0 1/s")

    def basal_rheology(self) -> Rheology:
        """The basal rheology (Coulomb with phi_bed unless another one is given)."""
        return self.rheology if self.rheology is not None else Coulomb(self.phi_bed_deg)

    def earth_pressure_coefficients(self) -> tuple[float, float]:
        if self.earth_pressure == "hydrostatic":
            return 1.0, 1.0
        return savage_hutter_coefficients(self.phi_int_deg, self.phi_bed_deg)


@dataclass(frozen=True)
class IversonDenlinger(SavageHutter):
    """Fluid-saturated granular material (Iverson & Denlinger 2001, paper eqs. 1-5).

    fluid_fraction : v_f, volume fraction of pore fluid [-], in [0, 1).
    fluid_viscosity : mu, pore-fluid dynamic viscosity [Pa s].
    solid_density, fluid_density : rho_s, rho_f [kg/m^3] (rho_f < density).
    diffusivity : D, hydraulic (pore-pressure) diffusivity [m^2/s].
    pore_pressure_ratio : initial lambda = p_b / (rho g_n h), in [0, 1).
    pore_pressure_transport : "pressure" (h p_b is carried, eq. 5) or "ratio" (h lambda).
    max_pore_pressure_ratio : upper clip of lambda, < 1 (thin fronts under "pressure").
    """

    fluid_fraction: float = 0.4
    fluid_viscosity: float = 0.1
    solid_density: float = 2700.0
    fluid_density: float = 1200.0
    diffusivity: float = 1e-4
    pore_pressure_ratio: float = 0.9
    pore_pressure_transport: str = "pressure"
    max_pore_pressure_ratio: float = 0.99

    def __post_init__(self):
        super().__post_init__()
        _check(0 <= self.fluid_fraction < 1, "fluid_fraction", self.fluid_fraction, "a fraction in [0, 1)")
        _check(self.fluid_viscosity >= 0, "fluid_viscosity", self.fluid_viscosity, ">= 0 Pa s")
        _check(self.solid_density > 0, "solid_density", self.solid_density, "> 0 kg/m^3")
        _check(
            0 < self.fluid_density < self.density,
            "fluid_density",
            self.fluid_density,
            f"> 0 and below the bulk density {self.density} kg/m^3",
        )
        _check(self.diffusivity >= 0, "diffusivity", self.diffusivity, ">= 0 m^2/s")
        _check(
            0 < self.max_pore_pressure_ratio < 1,
            "max_pore_pressure_ratio",
            self.max_pore_pressure_ratio,
            "a ratio in (0, 1)",
        )
        lam_max = self.max_pore_pressure_ratio
        _check(
            0 <= self.pore_pressure_ratio <= lam_max,
            "pore_pressure_ratio",
            self.pore_pressure_ratio,
            f"a ratio in [0, max_pore_pressure_ratio = {lam_max}]",
        )
        _check(
            self.pore_pressure_transport in PORE_TRANSPORTS,
            "pore_pressure_transport",
            repr(self.pore_pressure_transport),
            f"one of {list(PORE_TRANSPORTS)}",
        )


# Table 1 of the paper.
#: case-file name of each material model -> its dataclass
MODELS: dict[str, type[SavageHutter]] = {"savage-hutter": SavageHutter, "iverson-denlinger": IversonDenlinger}

PRESETS: dict[str, dict[str, float]] = {
    "paper-dry": dict(
        phi_bed_deg=29.0,
        phi_int_deg=40.0,
        fluid_fraction=0.4,
        fluid_viscosity=2e-5,
        solid_density=2650.0,
        fluid_density=1.0,
        density=1600.0,
        diffusivity=0.05,
        pore_pressure_ratio=0.0,
    ),
    "paper-saturated": dict(
        phi_bed_deg=28.0,
        phi_int_deg=42.0,
        fluid_fraction=0.4,
        fluid_viscosity=0.1,
        solid_density=2700.0,
        fluid_density=1200.0,
        density=2000.0,
        diffusivity=1e-4,
        pore_pressure_ratio=0.9,
    ),
}


@dataclass(frozen=True)
class Switches:
    """Which source terms are on ([physics] table); all on by default, but
    ``internal_friction``, whose default (None) is the material's: on for
    Iverson-Denlinger, off for Savage-Hutter (whose theory neglects the cross-slope
    stress gradients; true gives the paper's eqs. (3)-(4) with lambda = 0)."""

    basal_friction: bool = True
    basal_drag: bool = True
    viscous_diffusion: bool = True
    internal_friction: bool | None = None
    pore_pressure_diffusion: bool = True
    curvature: bool = True


@dataclass(frozen=True)
class Model:
    """What the kernels take: the kinds of the rheology and of the pore closure (integers
    of :mod:`unsgran.physics.rheology` and :mod:`unsgran.physics.pore`), the parameter arrays
    of those and of the earth pressure, and gravity [m/s^2].

        ``entrainment`` is the law of an erodible bed (None: the bed does not erode), with its
        parameter array ``entrainment_params`` (see :mod:`unsgran.physics.entrainment`).
    """

    material: SavageHutter
    gravity: float = 9.81
    switches: Switches = Switches()
    entrainment: Entrainment | None = None
    rheology_kind: int = field(init=False)
    rheology_params: np.ndarray = field(init=False, repr=False)
    earth_pressure_params: np.ndarray = field(init=False, repr=False)
    pore_kind: int = field(init=False)
    pore_params: np.ndarray = field(init=False, repr=False)
    phys: np.ndarray = field(init=False, repr=False)
    entrainment_params: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        mat, sw = self.material, self.switches
        if not self.gravity > 0:
            raise CaseError(f"gravity = {self.gravity}: must be > 0 m/s^2")
        set_ = object.__setattr__
        # Without basal friction every rheology is frictionless Coulomb (tau = 0).
        rheology = mat.basal_rheology() if sw.basal_friction else Coulomb(0.0)
        set_(self, "rheology_kind", rheology.kind)
        set_(self, "rheology_params", rheology.params(self.gravity))
        law = self.entrainment
        set_(self, "entrainment_params", law.params(mat.density) if law is not None else np.zeros(4))
        k_act, k_pass = mat.earth_pressure_coefficients()
        set_(self, "earth_pressure_params", np.array([k_act, k_pass, mat.earth_pressure_rate]))
        phys = np.zeros(N_PHYS)
        if isinstance(mat, IversonDenlinger):
            diff = math.pi**2 * mat.diffusivity / 4.0 if sw.pore_pressure_diffusion else 0.0
            if mat.pore_pressure_transport == "pressure":
                params = [mat.density, mat.fluid_density, mat.max_pore_pressure_ratio, diff]
            else:
                params = [mat.fluid_density / mat.density, mat.max_pore_pressure_ratio, diff]
            set_(self, "pore_kind", TRANSPORTS[mat.pore_pressure_transport])
            set_(self, "pore_params", np.array(params))
            fluid = mat.fluid_fraction * mat.fluid_viscosity / mat.density  # v_f mu / rho [m^2/s]
            phys[PH_DRAG] = 3.0 * fluid if sw.basal_drag else 0.0
            phys[PH_VISC] = fluid if sw.viscous_diffusion else 0.0
        else:
            set_(self, "pore_kind", DRY)
            set_(self, "pore_params", np.zeros(1))
        internal = sw.internal_friction if sw.internal_friction is not None else self.has_pore_variable
        phys[PH_INT] = math.sin(math.radians(mat.phi_int_deg)) if internal else 0.0
        set_(self, "phys", phys)

    @property
    def has_pore_variable(self) -> bool:
        """True for a saturated (Iverson-Denlinger) material; a dry one carries p = 0."""
        return isinstance(self.material, IversonDenlinger)

    def initial_pore_variable(self, h: np.ndarray, gn: np.ndarray, ratio: np.ndarray | float) -> np.ndarray:
        """The conserved pore variable hp for thickness h [m], normal gravity gn and lambda."""
        mat = self.material
        if not isinstance(mat, IversonDenlinger):
            return np.zeros_like(h)
        if mat.pore_pressure_transport == "pressure":
            return h * (ratio * mat.density * gn * h)  # h p_b with p_b = lambda rho g_n h
        return h * ratio

    def pore_pressure(self, h: np.ndarray, hp: np.ndarray, gn: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(lambda, p_b [Pa]) per cell from the state (as the kernels compute them)."""
        mat = self.material
        if not isinstance(mat, IversonDenlinger):
            return np.zeros_like(h), np.zeros_like(h)
        lam_max = mat.max_pore_pressure_ratio
        with np.errstate(divide="ignore", invalid="ignore"):
            if mat.pore_pressure_transport == "pressure":
                lam = np.where(h > 0, hp / (mat.density * gn * h * h), 0.0)
            else:
                lam = np.where(h > 0, hp / h, 0.0)
        lam = np.clip(np.nan_to_num(lam), 0.0, lam_max)
        return lam, lam * mat.density * gn * h
