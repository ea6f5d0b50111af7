"""Materials as frozen dataclasses with units, and the Model the solver binds.

A material knows which Numba functions fill the physics seams and the float parameters
they take; the kernels only ever see plain arrays.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from unsgran.errors import CaseError
from unsgran.physics.earth_pressure import savage_hutter_coefficients

EARTH_PRESSURES = ("hydrostatic", "savage-hutter")


@dataclass(frozen=True)
class SavageHutter:
    """Dry granular material (Savage-Hutter).

    phi_bed_deg : basal friction angle [deg], 0 <= phi_bed < 90 (0: frictionless).
    phi_int_deg : internal friction angle [deg]; must be >= phi_bed for "savage-hutter".
    earth_pressure : "hydrostatic" (k = 1) or "savage-hutter" (active/passive k).
    density : bulk density [kg/m^3] (used for pressures in outputs).
    """

    phi_bed_deg: float = 30.0
    phi_int_deg: float = 35.0
    earth_pressure: str = "hydrostatic"
    density: float = 1600.0

    def __post_init__(self):
        for name in ("phi_bed_deg", "phi_int_deg"):
            v = getattr(self, name)
            if not (0.0 <= v < 90.0):
                raise CaseError(f"[material] {name[:-4]} = {v}: an angle in degrees in [0, 90)")
        if self.earth_pressure not in EARTH_PRESSURES:
            raise CaseError(
                f"[material] earth_pressure = {self.earth_pressure!r}; choose from {list(EARTH_PRESSURES)}"
            )
        if self.earth_pressure == "savage-hutter" and self.phi_int_deg < self.phi_bed_deg:
            raise CaseError(
                f"[material] phi_int = {self.phi_int_deg} < phi_bed = {self.phi_bed_deg}: the "
                "Savage-Hutter earth pressure needs phi_int >= phi_bed (or use earth_pressure = "
                '"hydrostatic")'
            )
        if not self.density > 0:
            raise CaseError(f"[material] density = {self.density}: must be > 0 kg/m^3")

    def earth_pressure_coefficients(self) -> tuple[float, float]:
        if self.earth_pressure == "hydrostatic":
            return 1.0, 1.0
        return savage_hutter_coefficients(self.phi_int_deg, self.phi_bed_deg)


@dataclass(frozen=True)
class Model:
    """What the solver binds: seam names and their parameter arrays, and gravity [m/s^2]."""

    material: SavageHutter
    gravity: float = 9.81
    rheology_seam: str = field(init=False)
    rheology_params: np.ndarray = field(init=False, repr=False)
    earth_pressure_seam: str = field(init=False)
    earth_pressure_params: np.ndarray = field(init=False, repr=False)
    pore_seam: str = field(init=False)
    pore_params: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        mat = self.material
        if not self.gravity > 0:
            raise CaseError(f"gravity = {self.gravity}: must be > 0 m/s^2")
        set_ = object.__setattr__
        if mat.phi_bed_deg == 0.0:
            set_(self, "rheology_seam", "unsgran.physics.rheology:frictionless")
        else:
            set_(self, "rheology_seam", "unsgran.physics.rheology:coulomb")
        set_(self, "rheology_params", np.array([math.tan(math.radians(mat.phi_bed_deg))]))
        k_act, k_pass = mat.earth_pressure_coefficients()
        if mat.earth_pressure == "hydrostatic":
            set_(self, "earth_pressure_seam", "unsgran.physics.earth_pressure:hydrostatic")
        else:
            set_(self, "earth_pressure_seam", "unsgran.physics.earth_pressure:active_passive")
        set_(self, "earth_pressure_params", np.array([k_act, k_pass]))
        set_(self, "pore_seam", "unsgran.physics.pore:dry")
        set_(self, "pore_params", np.zeros(1))
