"""Outputs of a run: the measures of a state (volumes, speeds, rest) and its recording.

A :class:`Recorder` appends one output of a :class:`unsgran.state.State` to a
:class:`unsgran.state.Record`: thickness, velocity as global vectors, pore variable and
ratio, volume, outflow, inflow and, with entrainment, the eroded depth and volume. The time loop
(:mod:`unsgran.loop`) records at every output time through it.
"""

from __future__ import annotations

import numpy as np

from unsgran import layout as L
from unsgran.mesh import Mesh
from unsgran.numerics.options import Numerics
from unsgran.state import Record, State


class Recorder:
    """Measures and records states on one mesh.

    mesh : the mesh (its cell frames turn velocities into global vectors);
    cgeo : (n_cell, N_CGEO) the packed cell geometry (true areas [m^2]);
    numerics : the rest criteria (``rest_speed`` [m/s], ``rest_thickness`` [m],
    ``rest_fraction``); entraining : record the eroded depth and volume too.
    """

    def __init__(self, mesh: Mesh, cgeo: np.ndarray, numerics: Numerics, entraining: bool):
        self.mesh, self.cgeo, self.numerics, self.entraining = mesh, cgeo, numerics, entraining

    def record(self, state: State, rec: Record | None = None) -> None:
        """Append ``state`` to ``rec`` (default ``state.record``), peaks folded in first."""
        rec = state.record if rec is None else rec
        self.update_peaks(state)
        rec.times.append(state.time)
        rec.h.append(state.q[:, L.H].copy())
        rec.velocity.append(self.global_velocity(state))
        rec.hp.append(state.q[:, L.HP].copy())
        rec.lam.append(state.prim[:, L.P_LAM].copy())
        rec.volume.append(self.volume(state))
        rec.outflow.append(state.outflow_volume)
        rec.inflow.append(state.inflow_volume)
        if self.entraining:
            rec.eroded.append(state.eroded.copy())
            rec.entrained.append(self.entrained_volume(state))

    @staticmethod
    def update_peaks(state: State) -> None:
        """Fold the current state into h_max [m] and speed_max [m/s] (the cell pass folds in
        the state at the start of each step, so the latest state is folded in here)."""
        np.maximum(state.h_max, state.q[:, L.H], out=state.h_max)
        speed = np.hypot(state.prim[:, L.P_U1], state.prim[:, L.P_U2])
        np.maximum(state.speed_max, speed, out=state.speed_max)

    # -- measures ---------------------------------------------------------------------------
    def volume(self, state: State) -> float:
        """Volume of material in the domain [m^3] (thickness times true area)."""
        return _dot(state.q[:, L.H], self.cgeo[:, L.C_AREA])

    def entrained_volume(self, state: State) -> float:
        """Volume of bed material entrained so far [m^3] (eroded depth times true area)."""
        return _dot(state.eroded, self.cgeo[:, L.C_AREA])

    def pore_total(self, state: State) -> float:
        """Integral of the pore variable h p over the domain (h p_b [Pa m^3] or h lambda [m^3])."""
        return _dot(state.q[:, L.HP], self.cgeo[:, L.C_AREA])

    def global_velocity(self, state: State) -> np.ndarray:
        """(n_cell, 3) velocity in global x, y, z [m/s]."""
        m, prim = self.mesh, state.prim
        return prim[:, L.P_U1, None] * m.cell_t1 + prim[:, L.P_U2, None] * m.cell_t2

    def at_rest(self, state: State) -> bool:
        """At rest: the volume that moves faster than ``rest_speed``, over the cells at least
        ``rest_thickness`` thick, is at most ``rest_fraction`` of the volume in the domain
        (with the defaults 0: nothing moves at all)."""
        n = self.numerics
        moving = self._moving(state) & (state.prim[:, L.P_H] >= n.rest_thickness)
        q, area = state.q, self.cgeo[:, L.C_AREA]
        counted = _dot(q[moving, L.H], area[moving]) if moving.any() else 0.0
        return counted <= n.rest_fraction * self.volume(state)

    def _moving(self, state: State) -> np.ndarray:
        """(n_cell,) the cells that move faster than ``rest_speed``."""
        return np.hypot(state.prim[:, L.P_U1], state.prim[:, L.P_U2]) > self.numerics.rest_speed

    def moving_volume(self, state: State) -> float:
        """Volume of the material that moves faster than ``rest_speed`` [m^3], thin or not."""
        moving = self._moving(state)
        return _dot(state.q[moving, L.H], self.cgeo[moving, L.C_AREA])

    def moving_speed_max(self, state: State) -> float:
        """The largest speed of the material that moves faster than ``rest_speed`` [m/s]
        (0 where nothing does)."""
        moving = self._moving(state) & (state.q[:, L.H] > 0.0)
        prim = state.prim
        return float(np.hypot(prim[moving, L.P_U1], prim[moving, L.P_U2]).max(initial=0.0))


def _dot(a: np.ndarray, b: np.ndarray) -> float:
    """sum(a * b) without BLAS: a BLAS dot of a mesh-sized vector (``a @ b``) wakes numpy's
    OpenBLAS threads, which then spin for ~0.1 s and take a core from the solver's own
    threads (on 2 cores, the whole first 0.1 s of the steps after every output)."""
    return float(np.einsum("i,i->", a, b))
