"""The time loop: binds the kernels once, advances the state, records outputs.

Everything here is thin Python around the Numba passes of :mod:`unsgran.numerics.kernels`:
arrays are allocated once in :class:`Simulation`, the loop only calls kernels and swaps
buffers.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from unsgran import layout as L
from unsgran.errors import CaseError, NumericalError
from unsgran.mesh import Mesh
from unsgran.mesh.reconstruction import reconstruction_geometry
from unsgran.numerics.active import active_sets
from unsgran.numerics.balance import balance_pass
from unsgran.numerics.bind import kernels_for
from unsgran.numerics.options import RIEMANN_SOLVERS, SCHEMES, Numerics
from unsgran.numerics.packing import BOUNDARY_KINDS, boundary_kinds, cell_geometry, edge_order, pack_edges
from unsgran.numerics.rest import release_pass, rest_pass
from unsgran.physics.model import Model
from unsgran.progress import progress_bar

# Numerics and the tables: defined in unsgran.numerics.options / .packing, importable here as before
__all__ = ["BOUNDARY_KINDS", "RIEMANN_SOLVERS", "SCHEMES", "Numerics", "Record", "Simulation"]


@dataclass
class Record:
    """Outputs collected during a run (face fields in the cells' frames as global vectors)."""

    times: list[float] = field(default_factory=list)
    h: list[np.ndarray] = field(default_factory=list)
    velocity: list[np.ndarray] = field(default_factory=list)
    hp: list[np.ndarray] = field(default_factory=list)
    lam: list[np.ndarray] = field(default_factory=list)
    volume: list[float] = field(default_factory=list)
    outflow: list[float] = field(default_factory=list)
    eroded: list[np.ndarray] = field(default_factory=list)  # entrainment only: eroded depth [m]
    entrained: list[float] = field(default_factory=list)  # entrainment only: volume [m^3]


class Simulation:
    """One run: a mesh, a model, numerics and boundary kinds, and the evolving state.

    Parameters
    ----------
    mesh : the validated mesh.
    model : physics (material, gravity) — see :class:`unsgran.physics.model.Model`.
    numerics : numerical options.
    boundaries : boundary group name -> "wall" | "open"; groups not named are walls.
    """

    #: First length of the draining work list (entries); it grows when a drain fills it
    #: (see :meth:`_drain`).
    touched_start = 4096

    def __init__(self, mesh: Mesh, model: Model, numerics: Numerics, boundaries: dict[str, str]):
        self.mesh = mesh
        self.model = model
        self.numerics = numerics
        self.boundary_kinds = boundary_kinds(mesh, boundaries)
        edge_kernel, source_weight, self.binding = numerics.edge_kernel_and_binding(model)
        self.phys = model.phys.copy()
        self.phys[L.PH_SOURCE] = source_weight
        self.kernels = kernels_for(self.binding)
        self._edge_kernel = getattr(self.kernels, edge_kernel)
        normal = mesh.cell_normal  # derived geometry, computed on access: once here
        edges = mesh.edge_geometry(normal)
        packed = pack_edges(mesh, self.boundary_kinds, edges, model.gravity)
        self.n_interior, self.n_wall_end = packed.n_interior, packed.n_wall_end
        self.edge_cells, self.cell_edges = packed.edge_cells, packed.cell_edges
        self.cell_edge_side, self.egeo = packed.cell_edge_side, packed.egeo
        self.cgeo = cell_geometry(mesh, normal, edges.length, model.gravity, model.switches.curvature)
        n = mesh.n_cell
        self.q = np.zeros((n, L.N_STATE))
        self._q_new = np.zeros_like(self.q)
        self.prim = np.zeros((n, L.N_PRIM))
        self._prim_new = np.zeros_like(self.prim)
        self.eflux = np.zeros((mesh.topology.n_edge, L.N_EFLUX))
        self.rate = np.zeros(mesh.topology.n_edge)
        self.h_max = np.zeros(n)
        self.speed_max = np.zeros(n)
        self.entraining = model.entrainment is not None
        # erodible depth of the bed [m] (set_erodible) and depth eroded so far [m], at most
        # erodible: with an entrainment law only (see the properties)
        self._erodible = np.zeros(n) if self.entraining else None
        self._eroded = np.zeros(n) if self.entraining else None
        self._touched = np.zeros(min(self.touched_start, _touched_cap(n)), dtype=np.int64)
        second = numerics.order == 2
        # Heun's second stage (order 2 only: at order 1 a placeholder row saves 40 B per
        # cell): its state, and of its primitives only the velocity divergence [1/s] that
        # the average takes its earth pressure from (a one-column array: see update_cell)
        self._q2 = np.zeros((n if second else 1, L.N_STATE))
        self._div2 = np.zeros((n if second else 1, 1))
        self._no_peaks = np.zeros(0)  # the cell pass records no peaks of a stage given these
        self._held = np.zeros(n, dtype=np.uint8)  # resting cells their friction holds (rest_pass)
        self._no_held = np.zeros(0, dtype=np.uint8)  # what the cell pass gets when none is weighed
        self._held_arg = self._no_held
        # the hydrostatic fraction alpha of each cell (wave propagation; see numerics.balance)
        self.balance = np.ones(n)
        self._folds = numerics.scheme == "wave-propagation"
        # static friction is weighed at rest (rest_pass) where the material has any
        rheology = model.material.basal_rheology() if model.switches.basal_friction else None
        self._hold = self._folds and rheology is not None and rheology.static_friction() > 0.0
        # steps each cell has been quiet (empty among empty neighbours): the passes skip the
        # cells quiet long enough (see unsgran.numerics.active); n_active: those they do not
        self._quiet = np.zeros(n, dtype=np.uint8)
        self._mark = np.zeros(n, dtype=np.uint8)  # its scratch, with _held (free until the rest pass)
        self.n_active = n
        self._skip = self._quiet  # what the passes get: _quiet, or no_skip when nothing is quiet
        self._no_skip = np.zeros(0, dtype=np.uint8)
        self.recon = np.zeros((mesh.topology.n_edge if second else 1, 2, L.N_RECON))
        self.rgeo = (
            reconstruction_geometry(mesh, model.gravity, edges) if second else np.zeros((1, 3, L.N_RGEO))
        )
        self.time = 0.0
        self.steps = 0
        self.outflow_volume = 0.0
        self.wall_time = 0.0
        self.drain_events = 0
        self.set_state(np.zeros(n))
        self._compile()

    # -- set-up -----------------------------------------------------------------------
    @property
    def edge_perm(self) -> np.ndarray:
        """(n_edge,) the mesh's index of each of the solver's edges (computed on access)."""
        return edge_order(self.mesh, self.boundary_kinds)

    def _compile(self) -> None:
        """Compile (or load from cache) every kernel before the clock starts."""
        self._find_active()
        self.state_changed()  # the warm-up counted a quiet step that no step took
        self._edges(self.prim)
        if self._hold:
            self._release(self.prim)
        self._cell(0.0, self.q, self.prim, self._q_new, self._prim_new, self._no_peaks, self._no_peaks)
        self._drain(1.0, self.q, self.prim, self._q_new, self._prim_new)
        m = self.model
        if self.numerics.order == 2:
            self.kernels.average_states(
                self.q, self.q, self._div2, self.cgeo, self.numerics.h_dry, m.rheology_params,
                m.earth_pressure_params, m.pore_params, self._q_new, self._prim_new, self._skip,
            )  # fmt: skip
        if self.entraining:
            self._entrain(0.0)

    def _find_active(self) -> None:
        """Count each cell's quiet steps for the coming step: the passes skip the cells quiet
        long enough (see :mod:`unsgran.numerics.active`)."""
        self.n_active = active_sets(
            self.q, self.edge_cells, self.cell_edges, self.cell_edge_side, self.n_interior,
            self.numerics.order, self._quiet, self._held, self._mark,
        )  # fmt: skip
        self._skip = self._quiet if self.n_active < self.mesh.n_cell else self._no_skip

    def state_changed(self) -> None:
        """Compute every cell in the next steps: call after setting ``q`` or ``prim`` from
        outside (:meth:`set_state` and checkpoint restores do), since the passes skip the
        cells that have been quiet (empty among empty neighbours) for the last steps."""
        self._quiet[:] = 0

    def set_state(
        self,
        h: np.ndarray,
        velocity: np.ndarray | None = None,
        hp: np.ndarray | None = None,
        pore_pressure_ratio: np.ndarray | float | None = None,
    ):
        """Set thickness h [m] (n_cell,), optional velocity (n_cell, 2) in the cell frames
        [m/s], and either the pore variable hp (n_cell,) or the pore-pressure ratio lambda
        (default: the material's initial ratio)."""
        h = np.asarray(h, dtype=float)
        if h.shape != (self.mesh.n_cell,) or not np.isfinite(h).all() or (h < 0).any():
            raise CaseError("initial thickness must be one finite, non-negative value per cell")
        self.q[:] = 0.0
        self.q[:, L.H] = h
        if velocity is not None:
            self.q[:, L.HU] = h * velocity[:, 0]
            self.q[:, L.HV] = h * velocity[:, 1]
        if hp is None:
            ratio = getattr(self.model.material, "pore_pressure_ratio", 0.0)
            ratio = ratio if pore_pressure_ratio is None else pore_pressure_ratio
            hp = self.model.initial_pore_variable(h, self.cgeo[:, L.C_GN], ratio)
        self.q[:, L.HP] = hp
        self.q[h <= self.numerics.h_dry, L.HU : L.HV + 1] = 0.0
        self.kernels.init_primitives(
            self.q, self.cgeo, self.numerics.h_dry, self.model.rheology_params,
            self.model.earth_pressure_params, self.model.pore_params, self.prim,
        )  # fmt: skip
        self.initial_pore_total = self.pore_total()
        np.maximum(self.h_max, h, out=self.h_max)
        self.state_changed()

    def set_erodible(self, depth: np.ndarray | float) -> None:
        """Erodible bed depth per cell [m] (a number or one finite value >= 0 per cell);
        resets the eroded depth. Needs a model with an entrainment law."""
        if not self.entraining:
            raise CaseError("an erodible depth needs an entrainment law ([entrainment] law)")
        d = np.broadcast_to(np.asarray(depth, dtype=float), (self.mesh.n_cell,))
        if not np.isfinite(d).all() or (d < 0).any():
            raise CaseError("the erodible depth must be finite and >= 0 m in every cell")
        self._erodible[:] = d
        self._eroded[:] = 0.0

    @property
    def erodible(self) -> np.ndarray:
        """(n_cell,) erodible depth of the bed [m] (:meth:`set_erodible`); without an
        entrainment law read-only zeros, held by no array."""
        return self._erodible if self._erodible is not None else self._no_bed()

    @property
    def eroded(self) -> np.ndarray:
        """(n_cell,) depth eroded so far [m], at most :attr:`erodible`; without an
        entrainment law read-only zeros, held by no array."""
        return self._eroded if self._eroded is not None else self._no_bed()

    def _no_bed(self) -> np.ndarray:
        return np.broadcast_to(np.zeros(1), (self.mesh.n_cell,))

    # -- one step -------------------------------------------------------------------------
    def _entrain(self, dt: float) -> None:
        m = self.model
        self.kernels.entrain_pass(
            self.q, self.prim, self.cgeo, dt, self.numerics.h_dry, m.rheology_params,
            m.earth_pressure_params, m.pore_params, m.entrainment_params, self.erodible, self.eroded,
        )  # fmt: skip

    def _edges(self, prim: np.ndarray) -> None:
        """All edge passes on the state ``prim`` (at order 2 from its limited reconstruction)."""
        k = self.kernels
        second = self.numerics.order == 2
        fold = 1.0 - self.phys[L.PH_SOURCE]  # wave propagation folds gravity into the edges
        if second:
            k.gradient_pass(
                prim, self.cgeo, self.cell_edges, self.cell_edge_side, self.edge_cells, self.egeo, self.rgeo,
                self.numerics.h_dry, fold, self.model.has_pore_variable, self.recon,
            )  # fmt: skip
        if self._folds:
            balance_pass(prim, self.cgeo, self.cell_edges, self.cell_edge_side, self.edge_cells,
                         self.numerics.h_dry, self._skip, self.balance)  # fmt: skip
        args = (prim, self.cgeo, self.egeo, self.edge_cells)
        resting_edges = self._edge_kernel(
            *args, self.n_interior, self._skip, self.numerics.h_dry, self.phys, self.balance, self.recon,
            second, self.eflux, self.rate,
        )  # fmt: skip
        k.wall_pass(
            *args, self.n_interior, self.n_wall_end, self.numerics.h_dry, self.balance, self.recon, second,
            fold, self.eflux, self.rate,
        )  # fmt: skip
        k.open_pass(*args, self.n_wall_end, len(self.rate), fold, self.eflux, self.rate)
        self._held_arg = self._no_held
        if resting_edges and self._hold:
            self._release(prim)

    def _release(self, prim: np.ndarray) -> None:
        """Weigh the resting cells' forces against their static friction and apply the
        outcome (see :mod:`unsgran.numerics.rest`); the cell pass then holds the held ones."""
        rest_pass(
            prim, self.cgeo, self.egeo, self.edge_cells, self.cell_edges, self.cell_edge_side,
            self.n_interior, self.n_wall_end, self.numerics.h_dry, self.numerics.order == 2, self.recon,
            self.eflux, self._held, self._skip,
        )  # fmt: skip
        release_pass(prim, self.edge_cells, self.n_interior, self._held, self.eflux, self.rate, self._skip)
        self._held_arg = self._held

    def _cell(self, dt, q, prim, q_new, prim_new, h_max, speed_max) -> int:
        m = self.model
        return self.kernels.cell_pass(
            q, prim, self.cgeo, self.egeo, self.cell_edges, self.cell_edge_side, self.eflux, self.balance,
            self._held_arg, dt, self.numerics.h_dry, m.rheology_params, m.earth_pressure_params,
            m.pore_params, self.phys, q_new, prim_new, h_max, speed_max, self._skip,
        )  # fmt: skip

    def _drain(self, dt, q, prim, q_new, prim_new) -> int:
        """Drain overdrawn cells and advance the cells whose fluxes changed again.

        The drain records those cells in the work list ``_touched``, which starts short
        (:attr:`touched_start` entries). When a drain fills it, cells may be missing from
        it, so every cell is advanced again instead (the cells whose fluxes did not
        change get the values they have), and the list is made four times as long, up to
        8 n_cell + 16 entries. So the list costs memory only in runs whose drains need it.
        """
        k, m = self.kernels, self.model
        n = k.drain_outflows(
            q, self.cgeo, self.cell_edges, self.cell_edge_side, self.edge_cells, self.eflux, dt, q_new,
            self._touched,
        )  # fmt: skip
        cells = self._touched[:n]
        if n == len(self._touched):
            cells = np.arange(self.mesh.n_cell, dtype=self._touched.dtype)
            self._touched = np.zeros(min(4 * n, _touched_cap(self.mesh.n_cell)), dtype=self._touched.dtype)
        return k.recompute_cells(
            cells, q, prim, self.cgeo, self.egeo, self.cell_edges, self.cell_edge_side, self.eflux,
            self.balance, self._held_arg, dt, self.numerics.h_dry, m.rheology_params, m.earth_pressure_params,
            m.pore_params, self.phys, q_new, prim_new,
        )  # fmt: skip

    def _stage(self, dt: float, q, prim, q_new, prim_new, h_max, speed_max) -> None:
        """One forward-Euler stage from (q, prim) whose edge passes have run: cell pass,
        and the positivity safeguard where a cell would go negative."""
        bad = self._cell(dt, q, prim, q_new, prim_new, h_max, speed_max)
        if bad:
            if not np.isfinite(q_new).all() or self._drain(dt, q, prim, q_new, prim_new):
                bad_cells = np.flatnonzero(~np.isfinite(q_new).all(axis=1) | (q_new[:, L.H] < 0))
                raise NumericalError(
                    self._diagnose(dt, q, q_new), dt=dt, cells=tuple(bad_cells[:10].tolist())
                )
            self.drain_events += 1

    def step(self, dt_limit: float) -> float:
        """Advance by one CFL-limited step no longer than ``dt_limit`` [s]; returns dt.

        If it raises (:class:`NumericalError`), q, prim, time, steps and the outflow are
        left as they were (stage 1 of order 2 may have counted a drain event).
        Order 1: one forward-Euler stage. Order 2: Heun's SSP-RK2, the average of the state
        and two stages (a convex combination, so it keeps h >= 0 and a state at rest
        exactly). Where no edge carries a wave (everything dry or held at rest) the step
        takes the whole ``dt_limit``: only cell-local processes (pore drainage) go on.
        """
        self._find_active()
        try:
            return self._advance(dt_limit)
        except BaseException:  # a NumericalError, or an interrupt: the state is as it was
            self.state_changed()  # and a retry must not count this step's quiet cells twice
            raise

    def _advance(self, dt_limit: float) -> float:
        """:meth:`step` on the active set just found."""
        self._edges(self.prim)
        rmax = float(self.rate.max()) if len(self.rate) else 0.0
        dt = min(self.numerics.cfl / rmax, dt_limit) if rmax > 0.0 else dt_limit
        self._stage(dt, self.q, self.prim, self._q_new, self._prim_new, self.h_max, self.speed_max)
        outflow = float(self.eflux[self.n_wall_end :, L.F_MASS].sum())  # after any draining
        if self.numerics.order == 2:
            self._edges(self._prim_new)
            outflow = 0.5 * (outflow + float(self.eflux[self.n_wall_end :, L.F_MASS].sum()))
            self._stage(
                dt, self._q_new, self._prim_new, self._q2, self._div2, self._no_peaks, self._no_peaks
            )  # the start of stage 2 is an intermediate state: not a peak
            m = self.model
            self.kernels.average_states(
                self.q, self._q2, self._div2, self.cgeo, self.numerics.h_dry, m.rheology_params,
                m.earth_pressure_params, m.pore_params, self._q_new, self._prim_new, self._skip,
            )  # fmt: skip
        self.q, self._q_new = self._q_new, self.q
        self.prim, self._prim_new = self._prim_new, self.prim
        if self.entraining:  # cell-local, on the accepted state of the whole step
            self._entrain(dt)
        self.outflow_volume += dt * outflow
        self.time += dt
        self.steps += 1
        return dt

    def update_peaks(self) -> None:
        """Fold the current state into h_max and speed_max (the cell pass folds in the state
        at the start of each step, so the latest state is folded in here)."""
        np.maximum(self.h_max, self.q[:, L.H], out=self.h_max)
        speed = np.hypot(self.prim[:, L.P_U1], self.prim[:, L.P_U2])
        np.maximum(self.speed_max, speed, out=self.speed_max)

    # -- diagnostics --------------------------------------------------------------------
    def volume(self) -> float:
        """Volume of material in the domain [m^3] (thickness times true area)."""
        return _dot(self.q[:, L.H], self.cgeo[:, L.C_AREA])

    def entrained_volume(self) -> float:
        """Volume of bed material entrained so far [m^3] (eroded depth times true area)."""
        return _dot(self.eroded, self.cgeo[:, L.C_AREA])

    def pore_total(self) -> float:
        """Integral of the pore variable h p over the domain (h p_b [Pa m^3] or h lambda [m^3])."""
        return _dot(self.q[:, L.HP], self.cgeo[:, L.C_AREA])

    def at_rest(self) -> bool:
        """At rest: the volume that moves faster than ``rest_speed``, over the cells at least
        ``rest_thickness`` thick, is at most ``rest_fraction`` of the volume in the domain
        (with the defaults 0: nothing moves at all)."""
        n = self.numerics
        moving = self._moving() & (self.prim[:, L.P_H] >= n.rest_thickness)
        counted = _dot(self.q[moving, L.H], self.cgeo[moving, L.C_AREA]) if moving.any() else 0.0
        return counted <= n.rest_fraction * self.volume()

    def _moving(self) -> np.ndarray:
        """(n_cell,) the cells that move faster than ``rest_speed``."""
        return np.hypot(self.prim[:, L.P_U1], self.prim[:, L.P_U2]) > self.numerics.rest_speed

    def moving_volume(self) -> float:
        """Volume of the material that moves faster than ``rest_speed`` [m^3], thin or not."""
        moving = self._moving()
        return _dot(self.q[moving, L.H], self.cgeo[moving, L.C_AREA])

    def moving_speed_max(self) -> float:
        """The largest speed of the material that moves faster than ``rest_speed`` [m/s]
        (0 where nothing does)."""
        moving = self._moving() & (self.q[:, L.H] > 0.0)
        return float(np.hypot(self.prim[moving, L.P_U1], self.prim[moving, L.P_U2]).max(initial=0.0))

    def global_velocity(self) -> np.ndarray:
        """(n_cell, 3) velocity in global x, y, z [m/s]."""
        m = self.mesh
        return self.prim[:, L.P_U1, None] * m.cell_t1 + self.prim[:, L.P_U2, None] * m.cell_t2

    def _diagnose(self, dt: float, q: np.ndarray, qn: np.ndarray) -> str:
        bad = np.flatnonzero(~np.isfinite(qn).all(axis=1) | (qn[:, L.H] < 0))
        c = int(bad[0])
        nbrs = self.edge_cells[self.cell_edges[c]].ravel()
        nbrs = sorted({int(x) for x in nbrs if x >= 0 and x != c})
        return (
            f"numerical fault at t = {self.time:.6g} s, step {self.steps + 1}, dt = {dt:.3g} s: "
            f"{bad.size} cells with negative or non-finite state, first cell {c} at "
            f"{self.mesh.cell_centroid[c].round(5).tolist()}: before {q[c].tolist()}, "
            f"after {qn[c].tolist()}; neighbours {nbrs}: {[q[n].tolist() for n in nbrs]}. "
            "Try a smaller [numerics] cfl, a larger h_dry, or check the mesh around that cell."
        )

    # -- the loop -----------------------------------------------------------------------
    def run(
        self,
        output_times: np.ndarray,
        stop_at_rest: bool = False,
        progress: bool | None = None,
        on_output: Callable[[Simulation], None] | None = None,
    ) -> Record:
        """Advance to the last output time, recording at every output time (hit exactly).

        With ``stop_at_rest`` the run ends at the first output time at which every cell is
        at rest (see :meth:`at_rest`); the record then ends there.
        """
        rec = Record()
        outputs = np.asarray(output_times, dtype=float)
        bar = progress_bar(float(outputs[-1]) if len(outputs) else 0.0, progress=progress)
        start = time.perf_counter()
        try:
            for t_out in outputs:
                while self.time < t_out:
                    self.step(t_out - self.time)
                    if t_out - self.time <= 1e-12 * max(1.0, t_out):
                        self.time = float(t_out)
                    if bar is not None:
                        bar.update(self.time - bar.n)
                self.wall_time = time.perf_counter() - start
                self.record(rec)
                if on_output is not None:
                    on_output(self)
                if stop_at_rest and self.steps > 0 and self.at_rest():
                    break
        finally:
            self.wall_time = time.perf_counter() - start
            if bar is not None:
                bar.close()
        return rec

    def record(self, rec: Record) -> None:
        """Append the current state to ``rec`` (peaks folded in first)."""
        self.update_peaks()
        rec.times.append(self.time)
        rec.h.append(self.q[:, L.H].copy())
        rec.velocity.append(self.global_velocity())
        rec.hp.append(self.q[:, L.HP].copy())
        rec.lam.append(self.prim[:, L.P_LAM].copy())
        rec.volume.append(self.volume())
        rec.outflow.append(self.outflow_volume)
        if self.entraining:
            rec.eroded.append(self.eroded.copy())
            rec.entrained.append(self.entrained_volume())


def _touched_cap(n_cell: int) -> int:
    """Longest the draining work list grows (its fixed length before it grew on demand)."""
    return 8 * n_cell + 16


def _dot(a: np.ndarray, b: np.ndarray) -> float:
    """sum(a * b) without BLAS: a BLAS dot of a mesh-sized vector (``a @ b``) wakes numpy's
    OpenBLAS threads, which then spin for ~0.1 s and take a core from the solver's own
    threads (on 2 cores, the whole first 0.1 s of the steps after every output)."""
    return float(np.einsum("i,i->", a, b))
