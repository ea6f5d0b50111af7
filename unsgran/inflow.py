"""The inflow edges of a run: the state outside each, set from the hydrographs per stage.

The inflow edge pass (:func:`unsgran.numerics.boundaries.inflow_pass`) reads the state
outside every inflow edge from ``InflowEdges.state`` (``IN_*`` in :mod:`unsgran.layout`).
:meth:`InflowEdges.set` fills it for a time t from each group's hydrograph
(:class:`unsgran.hydrograph.Hydrograph`): thickness h, velocity -speed along the edge's
outward normal, the pore variable of the hydrograph's (or the material's) pore ratio
lambda, and the pressure coefficient ((1 - lambda) k + lambda) g_n with k the earth
pressure of no deformation and g_n that of the edge's cell. The stepper sets it at the
time of each stage: t at the first, t + dt at Heun's second (order 2), so that the
step's inflow is the trapezoidal rule of the two stages' fluxes, as every other flux of
the step.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from unsgran import layout as L
from unsgran.boundary_kinds import INFLOW
from unsgran.errors import CaseError
from unsgran.hydrograph import Hydrograph, read_hydrograph
from unsgran.mesh import Mesh
from unsgran.physics.model import IversonDenlinger, Model


def hydrographs(boundaries: dict[str, object], kinds: dict[str, str]) -> dict[str, Hydrograph]:
    """The hydrograph of every inflow group: ``boundaries[group]["hydrograph"]``, a
    :class:`Hydrograph` or the path of its CSV file (read here, relative to the current
    folder; a case's are resolved against its folder by the runner)."""
    out = {}
    for group, kind in kinds.items():
        if kind != INFLOW.name:
            continue
        given = boundaries.get(group)
        hydro = given.get("hydrograph") if isinstance(given, dict) else None
        if isinstance(hydro, str | Path):
            hydro = read_hydrograph(hydro, f"[boundaries] {group}")
        if not isinstance(hydro, Hydrograph):
            raise CaseError(
                f'[boundaries] {group}: an inflow needs a hydrograph: {group} = {{ kind = "inflow", '
                'hydrograph = "file.csv" }'
            )
        out[group] = hydro
    return out


class InflowEdges:
    """The inflow edges [start, stop) of the solver's numbering and the state outside them.

    mesh : the mesh; perm : (n_edge,) the mesh's index of each solver edge; start, stop :
    the inflow edges' range; edge_cells : (n_edge, 2) solver edge -> cells; cell_edges :
    (n_cell, 3); cgeo : the packed cell geometry; model : the physics; k_rest : the earth
    pressure coefficient of no deformation; groups : group name -> hydrograph.
    """

    def __init__(
        self,
        mesh: Mesh,
        perm: np.ndarray,
        start: int,
        stop: int,
        edge_cells: np.ndarray,
        cell_edges: np.ndarray,
        cgeo: np.ndarray,
        model: Model,
        k_rest: float,
        groups: dict[str, Hydrograph],
    ):
        self.model, self.k_rest = model, k_rest
        self.state = np.zeros((stop - start, L.N_INFLOW))
        group_of = mesh.edge_group[perm[start:stop]]
        names = list(mesh.group_names)
        self.groups = [(h, np.flatnonzero(group_of == names.index(g))) for g, h in groups.items()]
        cells = edge_cells[start:stop, 0]
        self.gn = cgeo[cells, L.C_GN]
        saturated = isinstance(model.material, IversonDenlinger)
        self.default_ratio = float(getattr(model.material, "pore_pressure_ratio", 0.0)) if saturated else 0.0
        self.wave = np.zeros(stop - start)  # the fastest wave of each edge's hydrograph [m/s]
        for hydro, rows in self.groups:
            lam = np.broadcast_to(
                self.default_ratio if hydro.pore_ratio is None else hydro.pore_ratio, hydro.time.shape
            )
            kg = ((1.0 - lam) * k_rest + lam)[:, None] * self.gn[rows][None, :]  # (row, edge)
            waves = hydro.speed[:, None] + np.sqrt(np.maximum(kg, 0.0) * hydro.thickness[:, None])
            self.wave[rows] = waves.max(axis=0)
            if hydro.pore_ratio is not None and not saturated and hydro.pore_ratio.any():
                raise CaseError(
                    f"hydrograph {hydro.source}: a pore_ratio column, but the material has no pore "
                    "pressure; remove the column or use [material] model = 'iverson-denlinger'"
                )
        # the cells next to an inflow edge and their neighbours: never skipped as quiet
        # (material enters them from outside, which the active set does not see)
        around = cell_edges[cells].ravel()
        near = edge_cells[around[around < start]].ravel()
        self.wake = np.unique(np.concatenate([cells, near[near >= 0]]))

    def running(self, t: float) -> bool:
        """True while some hydrograph has rows still to come at time t [s]."""
        return any(t < hydro.time[-1] for hydro, _ in self.groups)

    def limit(self, t: float, dt_limit: float) -> float:
        """``dt_limit`` [s], cut so that a step from time t [s] ends at the first time of a
        hydrograph that has not started yet (rather than stepping over its start)."""
        for hydro, _ in self.groups:
            start = float(hydro.time[0])
            if t < start and start - t > 1e-12 * max(1.0, start):
                dt_limit = min(dt_limit, start - t)
        return dt_limit

    def set(self, t: float) -> None:
        """The state outside every inflow edge at time t [s] (thickness 0: a wall)."""
        s = self.state
        for hydro, rows in self.groups:
            running = hydro.time[0] - 1e-12 * max(1.0, hydro.time[0]) <= t < hydro.time[-1]
            s[rows, L.IN_WAVE] = self.wave[rows] if running else 0.0
            h, speed, lam = hydro.at(max(t, float(hydro.time[0])) if running else t)
            lam = self.default_ratio if lam is None else lam
            gn = self.gn[rows]
            s[rows, L.IN_H] = h
            s[rows, L.IN_UN] = -speed
            if h > 0.0:
                s[rows, L.IN_P] = self.model.initial_pore_variable(np.full(len(rows), h), gn, lam) / h
            else:
                s[rows, L.IN_P] = 0.0
            s[rows, L.IN_KG] = ((1.0 - lam) * self.k_rest + lam) * gn
            s[rows, L.IN_SIG] = gn * h * (1.0 - lam)

    @property
    def max_thickness(self) -> float:
        """The largest thickness of any hydrograph [m]."""
        return max((h.max_thickness for h, _ in self.groups), default=0.0)

    @property
    def max_speed(self) -> float:
        """The largest speed of any hydrograph [m/s]."""
        return max((h.max_speed for h, _ in self.groups), default=0.0)
