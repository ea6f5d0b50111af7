"""Numerical options of a run and the tables that turn them into kernels and seam kinds."""

from __future__ import annotations

from dataclasses import dataclass

from unsgran.errors import CaseError
from unsgran.numerics import riemann
from unsgran.physics.model import Model

#: case-file name -> Riemann solver kind (:data:`unsgran.numerics.riemann.SOLVERS`)
RIEMANN_SOLVERS = riemann.SOLVERS
SCHEMES = {
    # scheme name -> (interior edge pass, weight of the explicit cell source)
    "wave-propagation": ("edge_pass_wp", 0.0),
    "fractional-step": ("edge_pass_fs", 1.0),
}


@dataclass(frozen=True)
class Seams:
    """The kinds (integers) the passes branch on: the Riemann solver
    (:data:`unsgran.numerics.riemann.SOLVERS`), the basal rheology
    (:mod:`unsgran.physics.rheology`) and the pore-pressure closure
    (:mod:`unsgran.physics.pore`)."""

    riemann: int
    rheology: int
    pore: int


@dataclass(frozen=True)
class Numerics:
    """Numerical options.

    scheme : "wave-propagation" (the paper's method) or "fractional-step" (reference).
    riemann : "hllc" or "hll".
    order : 1, or 2 (limited linear reconstruction with SSP-RK2 time stepping).
    cfl : Courant number on the cell inradius, in (0, 1].
    h_dry : thickness [m] below which a cell carries no momentum.
    rest_speed : speed [m/s] at or below which material counts as at rest.
    rest_fraction : the run is at rest (stop_at_rest, the ``at_rest`` attribute) when the
        volume moving faster than rest_speed is at most this fraction of the volume in
        the domain; 0: nothing may move.
    rest_thickness : thickness [m] below which a cell is left out of the at-rest test
        (its moving volume is still reported).
    """

    scheme: str = "wave-propagation"
    riemann: str = "hllc"
    order: int = 1
    cfl: float = 0.9
    h_dry: float = 1e-6
    rest_speed: float = 0.0
    rest_fraction: float = 0.0
    rest_thickness: float = 0.0

    def edge_kernel_and_seams(self, model: Model) -> tuple[str, float, Seams]:
        """(interior edge pass, explicit source weight, seam kinds) for this scheme."""
        try:
            edge_kernel, source_weight = SCHEMES[self.scheme]
        except KeyError:
            raise CaseError(f"unknown scheme {self.scheme!r}; choose from {sorted(SCHEMES)}") from None
        try:
            solver = RIEMANN_SOLVERS[self.riemann]
        except KeyError:
            raise CaseError(
                f"unknown riemann solver {self.riemann!r}; choose from {sorted(RIEMANN_SOLVERS)}"
            ) from None
        seams = Seams(riemann=solver, rheology=model.rheology_kind, pore=model.pore_kind)
        return edge_kernel, source_weight, seams
