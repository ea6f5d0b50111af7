"""The state of a run: everything the time loop carries from one step to the next.

:class:`State` holds the conserved and derived per-cell arrays, the peaks, the eroded
depth, the counters and the :class:`Record` of the outputs so far. It is all a checkpoint
holds (:mod:`unsgran.io.checkpoint` writes and reads it whole, field by field), and all a
run needs to go on bit for bit: the scratch arrays (:class:`unsgran.workspace.Workspace`)
and the bound kernels (:class:`unsgran.stepper.Stepper`) carry nothing from step to step
that a fresh copy would not recompute.

Every array field holds one row per cell, in the solver's numbering of the cells.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from unsgran import layout as L


@dataclass
class Record:
    """Outputs collected during a run, one entry per output (face fields in the cells'
    frames as global vectors)."""

    times: list[float] = field(default_factory=list)  # [s]
    h: list[np.ndarray] = field(default_factory=list)  # (n_cell,) thickness [m]
    velocity: list[np.ndarray] = field(default_factory=list)  # (n_cell, 3) global x, y, z [m/s]
    hp: list[np.ndarray] = field(default_factory=list)  # (n_cell,) pore variable
    lam: list[np.ndarray] = field(default_factory=list)  # (n_cell,) pore-pressure ratio [1]
    volume: list[float] = field(default_factory=list)  # [m^3]
    outflow: list[float] = field(default_factory=list)  # cumulative, open boundaries [m^3]
    inflow: list[float] = field(default_factory=list)  # cumulative, inflow boundaries [m^3]
    eroded: list[np.ndarray] = field(default_factory=list)  # entrainment only: eroded depth [m]
    entrained: list[float] = field(default_factory=list)  # entrainment only: volume [m^3]


#: Record fields with one per-cell array per output (the others hold one number per output).
PER_CELL_RECORD = ("h", "velocity", "hp", "lam", "eroded")


@dataclass
class State:
    """Everything a run carries from step to step (see the module docstring).

    q : (n_cell, N_STATE) conserved state h, hu, hv, hp in the cell frames [m, m^2/s, ...].
    prim : (n_cell, N_PRIM) derived values of ``q`` (velocity [m/s], lambda, ...), kept
        rather than recomputed so that the next step sees the same bits.
    h_max : (n_cell,) peak thickness [m]; speed_max : (n_cell,) peak speed [m/s].
    eroded : (n_cell,) depth eroded so far [m]; without an entrainment law read-only
        zeros held by no array.
    time [s], steps, outflow_volume [m^3] (left through open boundaries), inflow_volume
    [m^3] (entered through inflow boundaries, net of any that left through them), drain_events
    (steps the positivity safeguard drained), wall_time [s] (spent stepping),
    retried_steps (steps the guard took again with a smaller dt), next_output (index of
    the first output time not recorded yet), record (the outputs so far).
    """

    q: np.ndarray = field(metadata={"ndim": 2})
    prim: np.ndarray = field(metadata={"ndim": 2})
    h_max: np.ndarray = field(metadata={"ndim": 1})
    speed_max: np.ndarray = field(metadata={"ndim": 1})
    eroded: np.ndarray = field(metadata={"ndim": 1})
    time: float = 0.0
    steps: int = 0
    outflow_volume: float = 0.0
    inflow_volume: float = 0.0
    drain_events: int = 0
    wall_time: float = 0.0
    retried_steps: int = 0
    next_output: int = 0
    record: Record = field(default_factory=Record)

    @classmethod
    def zeros(cls, n_cell: int, entraining: bool) -> State:
        """An empty state of ``n_cell`` cells at t = 0 (eroded writable with ``entraining``)."""
        eroded = np.zeros(n_cell) if entraining else np.broadcast_to(np.zeros(1), (n_cell,))
        return cls(
            q=np.zeros((n_cell, L.N_STATE)),
            prim=np.zeros((n_cell, L.N_PRIM)),
            h_max=np.zeros(n_cell),
            speed_max=np.zeros(n_cell),
            eroded=eroded,
        )

    @property
    def n_cell(self) -> int:
        return len(self.q)

    def counters(self) -> dict[str, float | int]:
        """The scalar fields by name (:data:`COUNTERS`)."""
        return {name: getattr(self, name) for name in COUNTERS}

    def set_counters(self, values: dict[str, float | int]) -> None:
        """Set the scalar fields named in ``values`` (each cast to its field's type)."""
        for name, value in values.items():
            setattr(self, name, COUNTERS[name](value))

    def map_cells(self, convert: Callable[[np.ndarray], np.ndarray]) -> State:
        """A copy with every per-cell array (state and record) converted by ``convert``
        (e.g. into the mesh file's numbering; ``convert`` must return new arrays)."""
        record = Record(
            **{
                f.name: [convert(a) for a in getattr(self.record, f.name)]
                if f.name in PER_CELL_RECORD
                else list(getattr(self.record, f.name))
                for f in dataclasses.fields(Record)
            }
        )
        arrays = {name: convert(getattr(self, name)) for name in ARRAYS}
        return State(**arrays, **self.counters(), record=record)


_SCALARS = {"float": float, "int": int}
#: Per-cell array fields of :class:`State`: name -> number of dimensions.
ARRAYS: dict[str, int] = {
    f.name: f.metadata["ndim"] for f in dataclasses.fields(State) if "ndim" in f.metadata
}
#: Scalar fields of :class:`State`: name -> type.
COUNTERS: dict[str, type] = {
    f.name: _SCALARS[f.type] for f in dataclasses.fields(State) if f.type in _SCALARS
}
