"""One run held together: a :class:`Simulation` is a state, a stepper and a recorder.

:class:`Simulation` is the public face of the solver that tests, benchmarks and scripts
use: build it from a mesh, a model, numerics and boundary kinds, set an initial state,
then :meth:`Simulation.step` or :meth:`Simulation.run`. What it holds lives in three parts:

- ``state`` (:class:`unsgran.state.State`): the arrays, counters and record a run carries
  from step to step, all a checkpoint holds;
- ``stepper`` (:class:`unsgran.stepper.Stepper`): the kernels bound once, the packed
  geometry and the scratch arrays (``stepper.work``), and the step;
- ``recorder`` (:class:`unsgran.recorder.Recorder`): the measures of a state and its
  recording at an output.

:meth:`Simulation.run` is :func:`unsgran.loop.advance`, the loop ``unsgran run`` runs too.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from unsgran import layout as L
from unsgran import loop
from unsgran.errors import CaseError
from unsgran.mesh import Mesh
from unsgran.numerics.options import RIEMANN_SOLVERS, SCHEMES, Numerics
from unsgran.numerics.packing import BOUNDARY_KINDS
from unsgran.physics.model import Model
from unsgran.recorder import Recorder
from unsgran.state import Record, State
from unsgran.stepper import Stepper
from unsgran.workspace import TOUCHED_START

# Numerics, the tables and the Record: defined in unsgran.numerics.options / .packing and
# unsgran.state, importable here too
__all__ = ["BOUNDARY_KINDS", "RIEMANN_SOLVERS", "SCHEMES", "Numerics", "Record", "Simulation", "State"]


def _of(part: str, name: str, doc: str, settable: bool = False) -> Any:
    """A property that reads (and, if ``settable``, sets) ``self.<part>.<name>``."""

    def get(self):
        return getattr(getattr(self, part), name)

    def put(self, value):
        setattr(getattr(self, part), name, value)

    return property(get, put if settable else None, doc=doc)


class Simulation:
    """One run: a mesh, a model, numerics and boundary kinds, and the evolving state.

    Parameters
    ----------
    mesh : the validated mesh.
    model : physics (material, gravity) — see :class:`unsgran.physics.model.Model`.
    numerics : numerical options.
    boundaries : boundary group name -> "wall" | "open", or
        ``{"kind": "inflow", "hydrograph": Hydrograph or CSV path}``
        (:mod:`unsgran.hydrograph`); groups not named are walls.

    Building it compiles (or loads from the cache) every kernel and calls each once.
    """

    #: First length of the draining work list (entries); it grows when a drain fills it
    #: (see :meth:`unsgran.stepper.Stepper.drain`).
    touched_start = TOUCHED_START

    # the state (unsgran.state.State): settable, as a restore or a benchmark's reset does
    q = _of("state", "q", "(n_cell, N_STATE) conserved state h, hu, hv, hp in the cell frames.", True)
    prim = _of("state", "prim", "(n_cell, N_PRIM) derived values (velocity [m/s], lambda, ...).", True)
    h_max = _of("state", "h_max", "(n_cell,) peak thickness [m].", True)
    speed_max = _of("state", "speed_max", "(n_cell,) peak speed [m/s].", True)
    time = _of("state", "time", "Simulated time [s].", True)
    steps = _of("state", "steps", "Steps taken.", True)
    outflow_volume = _of("state", "outflow_volume", "Volume left through open boundaries [m^3].", True)
    inflow_volume = _of("state", "inflow_volume", "Volume entered through inflow boundaries [m^3].", True)
    drain_events = _of("state", "drain_events", "Steps whose positivity safeguard drained cells.", True)
    wall_time = _of("state", "wall_time", "Wall time spent in the time loop [s].", True)
    # the stepper's geometry and scratch arrays (read-only names for tests and benchmarks)
    kernels = _of("stepper", "kernels", "The passes of a step by name (unsgran.numerics.kernels).")
    seams = _of("stepper", "seams", "The seam kinds the passes branch on (unsgran.numerics.options.Seams).")
    phys = _of("stepper", "phys", "(N_PHYS,) the physics parameters the passes take (unsgran.layout).")
    entraining = _of("stepper", "entraining", "Whether the model has an entrainment law.")
    boundary_kinds = _of("stepper", "boundary_kinds", "Boundary kind of every boundary edge.")
    cgeo = _of("stepper", "cgeo", "(n_cell, N_CGEO) packed cell geometry (unsgran.layout).")
    egeo = _of("stepper", "egeo", "(n_edge, N_EGEO) packed edge geometry, edges in solver order.")
    edge_cells = _of("stepper", "edge_cells", "(n_edge, 2) the cells of each solver edge (-1: none).")
    cell_edges = _of("stepper", "cell_edges", "(n_cell, 3) the solver edges of each cell.")
    cell_edge_side = _of("stepper", "cell_edge_side", "(n_cell, 3) the side (0, 1) of each cell's edges.")
    n_interior = _of("stepper", "n_interior", "Interior edges: the solver's edges [0, n_interior).")
    n_wall_end = _of("stepper", "n_wall_end", "End of the wall edges; the open ones follow.")
    rgeo = _of(
        "stepper", "rgeo", "(n_cell, 3, N_RGEO) the order-2 reconstruction geometry (order 1: R_PHI_NBR)."
    )
    edge_perm = _of("stepper", "edge_perm", "(n_edge,) the mesh's index of each solver edge.")
    n_active = _of("stepper", "n_active", "Cells the passes of the last step did not skip.")
    eflux = _of("work", "eflux", "(n_edge, N_EFLUX) the last edge passes' results.")
    rate = _of("work", "rate", "(n_edge,) the last edge passes' stability rates [1/s].")
    recon = _of("work", "recon", "(n_edge, 2, N_RECON) the order-2 edge reconstruction.")
    balance = _of("work", "balance", "(n_cell,) hydrostatic fraction of each cell (wave propagation).")

    def __init__(self, mesh: Mesh, model: Model, numerics: Numerics, boundaries: dict[str, object]):
        self.mesh, self.model, self.numerics = mesh, model, numerics
        self.stepper = Stepper(mesh, model, numerics, boundaries, self.touched_start)
        self.recorder = Recorder(mesh, self.stepper.cgeo, numerics, self.stepper.entraining)
        self.state = State.zeros(mesh.n_cell, self.stepper.entraining)
        self.set_state(np.zeros(mesh.n_cell))
        self.stepper.warm_up(self.state)

    @property
    def work(self):
        """The scratch arrays (:class:`unsgran.workspace.Workspace`)."""
        return self.stepper.work

    # -- the state ----------------------------------------------------------------------------
    def state_changed(self) -> None:
        """Compute every cell in the next steps: call after setting ``q`` or ``prim`` from
        outside (:meth:`set_state` and checkpoint restores do), since the passes skip the
        cells that have been quiet (empty among empty neighbours) for the last steps."""
        self.stepper.state_changed()

    def set_state(
        self,
        h: np.ndarray,
        velocity: np.ndarray | None = None,
        hp: np.ndarray | None = None,
        pore_pressure_ratio: np.ndarray | float | None = None,
    ) -> None:
        """Set thickness h [m] (n_cell,), optional velocity (n_cell, 2) in the cell frames
        [m/s], and either the pore variable hp (n_cell,) or the pore-pressure ratio lambda
        (default: the material's initial ratio)."""
        h = np.asarray(h, dtype=float)
        if h.shape != (self.mesh.n_cell,) or not np.isfinite(h).all() or (h < 0).any():
            raise CaseError("initial thickness must be one finite, non-negative value per cell")
        q = self.state.q
        q[:] = 0.0
        q[:, L.H] = h
        if velocity is not None:
            q[:, L.HU] = h * velocity[:, 0]
            q[:, L.HV] = h * velocity[:, 1]
        if hp is None:
            ratio = getattr(self.model.material, "pore_pressure_ratio", 0.0)
            ratio = ratio if pore_pressure_ratio is None else pore_pressure_ratio
            hp = self.model.initial_pore_variable(h, self.cgeo[:, L.C_GN], ratio)
        q[:, L.HP] = hp
        q[h <= self.numerics.h_dry, L.HU : L.HV + 1] = 0.0
        self.stepper.init_primitives(self.state)
        self.initial_pore_total = self.pore_total()
        np.maximum(self.state.h_max, h, out=self.state.h_max)
        self.state_changed()

    def restore(self, state: State) -> None:
        """Continue from ``state`` (a checkpoint's, in the solver's numbering), whole."""
        self.state = state
        self.state_changed()

    def set_erodible(self, depth: np.ndarray | float) -> None:
        """Erodible bed depth per cell [m] (a number or one finite value >= 0 per cell);
        resets the eroded depth. Needs a model with an entrainment law."""
        if not self.entraining:
            raise CaseError("an erodible depth needs an entrainment law ([entrainment] law)")
        d = np.broadcast_to(np.asarray(depth, dtype=float), (self.mesh.n_cell,))
        if not np.isfinite(d).all() or (d < 0).any():
            raise CaseError("the erodible depth must be finite and >= 0 m in every cell")
        self.stepper.erodible[:] = d
        self.state.eroded[:] = 0.0

    @property
    def erodible(self) -> np.ndarray:
        """(n_cell,) erodible depth of the bed [m] (:meth:`set_erodible`); without an
        entrainment law read-only zeros, held by no array."""
        return self.stepper.erodible

    @property
    def eroded(self) -> np.ndarray:
        """(n_cell,) depth eroded so far [m], at most :attr:`erodible`; without an
        entrainment law read-only zeros, held by no array."""
        return self.state.eroded

    # -- stepping -----------------------------------------------------------------------------
    def step(self, dt_limit: float) -> float:
        """Advance by one CFL-limited step no longer than ``dt_limit`` [s]; returns dt [s]
        (see :meth:`unsgran.stepper.Stepper.step`: a step that raises leaves the state as
        it was)."""
        return self.stepper.step(self.state, dt_limit)

    def run(
        self,
        output_times: np.ndarray,
        stop_at_rest: bool = False,
        progress: bool | None = None,
        on_output: Callable[[Simulation], None] | None = None,
    ) -> Record:
        """Advance to the last output time [s], recording at every output time (hit
        exactly), and return the record of these outputs (:func:`unsgran.loop.advance`).

        With ``stop_at_rest`` the run ends at the first output time at which every cell is
        at rest (see :meth:`at_rest`); the record then ends there. ``on_output(sim)`` is
        called after every recorded output.
        """
        self.state.record, self.state.next_output = Record(), 0
        loop.advance(self, output_times, stop_at_rest=stop_at_rest, on_output=on_output, progress=progress)
        return self.state.record

    def record(self, rec: Record | None = None) -> None:
        """Append the current state to ``rec`` (default: the state's record), peaks folded in."""
        self.recorder.record(self.state, rec)

    def update_peaks(self) -> None:
        """Fold the current state into h_max and speed_max."""
        self.recorder.update_peaks(self.state)

    # -- measures -----------------------------------------------------------------------------
    def volume(self) -> float:
        """Volume of material in the domain [m^3] (thickness times true area)."""
        return self.recorder.volume(self.state)

    def entrained_volume(self) -> float:
        """Volume of bed material entrained so far [m^3] (eroded depth times true area)."""
        return self.recorder.entrained_volume(self.state)

    def pore_total(self) -> float:
        """Integral of the pore variable h p over the domain (h p_b [Pa m^3] or h lambda [m^3])."""
        return self.recorder.pore_total(self.state)

    def at_rest(self) -> bool:
        """Whether the material is at rest (:meth:`unsgran.recorder.Recorder.at_rest`); never
        while a hydrograph of an inflow boundary has rows to come."""
        inflow = self.stepper.inflow
        if inflow is not None and inflow.running(self.time):
            return False
        return self.recorder.at_rest(self.state)

    def moving_volume(self) -> float:
        """Volume of the material that moves faster than ``rest_speed`` [m^3], thin or not."""
        return self.recorder.moving_volume(self.state)

    def moving_speed_max(self) -> float:
        """The largest speed of the material that moves faster than ``rest_speed`` [m/s]."""
        return self.recorder.moving_speed_max(self.state)

    def global_velocity(self) -> np.ndarray:
        """(n_cell, 3) velocity in global x, y, z [m/s]."""
        return self.recorder.global_velocity(self.state)

    def arrays(self) -> dict[str, np.ndarray]:
        """Every array the simulation holds, once each, by dotted name (state, stepper,
        workspace; the mesh's not included): what a step works on."""
        s, named, seen = self.stepper, {}, set()
        for part, held in (("state", vars(self.state)), ("stepper", vars(s)), ("work", vars(s.work))):
            for name, value in held.items():
                for label, array in _members(name, value):
                    if isinstance(array, np.ndarray) and id(array) not in seen:
                        seen.add(id(array))
                        named[f"{part}.{label}"] = array
        return named


def _members(name: str, value: object) -> list[tuple[str, object]]:
    """``value`` by ``name``, or the members of a tuple (a NamedTuple's by field: the
    active set's arrays, the passes' grouped arguments) as ``name.field``."""
    if not isinstance(value, tuple):
        return [(name, value)]
    fields = getattr(value, "_fields", None) or [str(i) for i in range(len(value))]
    return [(f"{name}.{field}", member) for field, member in zip(fields, value, strict=True)]
