"""One time step: the seams chosen once, the static geometry packed once, and the passes
of a step in order.

A :class:`Stepper` is thin Python around the Numba passes of
:mod:`unsgran.numerics.kernels`: it chooses the seam kinds once
(:class:`unsgran.numerics.options.Seams`: integers the passes branch on), packs the edges
and cells once (:mod:`unsgran.numerics.packing`), holds the scratch arrays
(:class:`unsgran.workspace.Workspace`) and advances a :class:`unsgran.state.State` in place:
the step only calls kernels and swaps buffers. The passes take the geometry, parameters and
scratch buffers grouped (:mod:`unsgran.numerics.args`), built here once.
"""

from __future__ import annotations

import numpy as np

from unsgran import diagnose
from unsgran import layout as L
from unsgran.boundary_kinds import BOUNDARY_KINDS, INFLOW
from unsgran.inflow import InflowEdges, hydrographs
from unsgran.mesh import Mesh
from unsgran.mesh.reconstruction import neighbour_potential, reconstruction_geometry
from unsgran.mesh.topology import cell_neighbours
from unsgran.numerics import kernels
from unsgran.numerics.active import (
    block_map,
    compute_all,
    no_skip,
    reach_arrays,
    resting_rings,
    skip_arrays,
)
from unsgran.numerics.args import Buffers, Geometry, Params, Skip
from unsgran.numerics.lanes import allocate as allocate_lanes
from unsgran.numerics.options import Numerics
from unsgran.numerics.packing import boundary_kinds, cell_geometry, edge_order, pack_edges
from unsgran.physics.earth_pressure import active_passive
from unsgran.physics.model import Model
from unsgran.state import State
from unsgran.workspace import TOUCHED_START, Workspace, touched_cap


class Stepper:
    """The kernels, geometry and scratch arrays of one run, and the step they make.

    mesh : the validated mesh; model : the physics; numerics : numerical options;
    boundaries : boundary group name -> a kind of
    :data:`unsgran.boundary_kinds.BOUNDARY_KINDS` ("wall", "open") or a table
    ``{"kind": "inflow", "hydrograph": Hydrograph or CSV path}`` (groups not named are walls);
    touched_start : first length of the draining work list (see :meth:`drain`).
    """

    def __init__(
        self,
        mesh: Mesh,
        model: Model,
        numerics: Numerics,
        boundaries: dict[str, object],
        touched_start: int = TOUCHED_START,
    ):
        self.mesh, self.model, self.numerics = mesh, model, numerics
        self.boundary_kinds = boundary_kinds(mesh, boundaries)
        edge_kernel, source_weight, self.seams = numerics.edge_kernel_and_seams(model)
        self.phys = model.phys.copy()
        self.phys[L.PH_SOURCE] = source_weight
        self.kernels = kernels
        self.edge_kernel = getattr(self.kernels, edge_kernel)
        normal = mesh.cell_normal  # derived geometry, computed on access: once here
        edges = mesh.edge_geometry(normal)
        packed = pack_edges(mesh, self.boundary_kinds, edges, model.gravity)
        self.n_interior, self.n_wall_end = packed.n_interior, packed.n_wall_end
        self.ranges = packed.ranges  # boundary kind -> its edges [start, stop)
        self.edge_cells, self.cell_edges = packed.edge_cells, packed.cell_edges
        self.cell_edge_side, self.egeo = packed.cell_edge_side, packed.egeo
        self.cgeo = cell_geometry(mesh, normal, edges.length, model.gravity, model.switches.curvature)
        n = mesh.n_cell
        self.second = numerics.order == 2
        self.folds = numerics.scheme == "wave-propagation"  # gravity folded into the edges
        if self.second:
            self.rgeo = reconstruction_geometry(mesh, model.gravity, edges)
        elif self.folds:  # the hydrostatic fraction's neighbour potentials only
            self.rgeo = neighbour_potential(mesh, model.gravity)
        else:
            self.rgeo = np.zeros((1, 3, 1))
        self.entraining = model.entrainment is not None
        # erodible depth of the bed [m] (Simulation.set_erodible): with an entrainment law only
        self.erodible = np.zeros(n) if self.entraining else np.broadcast_to(np.zeros(1), (n,))
        # static friction is weighed at rest (rest_pass) where the material has any
        rheology = model.material.basal_rheology() if model.switches.basal_friction else None
        self.hold = self.folds and rheology is not None and rheology.static_friction() > 0.0
        self.work = Workspace.allocate(n, mesh.topology.n_edge, self.second, self.hold, touched_start)
        # cells the passes do not skip (see unsgran.numerics.active), and what they get:
        # the quiet counts and busy blocks (skip_sets), or no_skip when nothing is skipped;
        # resting cells are skipped where the rest pass weighs them and no pore variable
        # changes with time
        self.resting = self.hold and not model.has_pore_variable
        self.rings = (numerics.order, resting_rings(numerics.order) if self.resting else 0)
        self.n_active = n
        n_edge = mesh.topology.n_edge
        self.skip_sets = skip_arrays(n, n_edge, int(self.n_interior), self.resting)
        self.no_skip = no_skip(self.skip_sets)
        self.skip = self.skip_sets
        # which blocks of cells and edges reach which (the active set's static part)
        neighbours = cell_neighbours(self.cell_edges, self.cell_edge_side, self.edge_cells)
        self.reach = reach_arrays(neighbours, self.resting)  # the active set's scratch
        self.blocks = block_map(neighbours, self.edge_cells, int(self.n_interior), numerics.order)
        self.held_arg = self.work.no_held  # what the cell pass holds: held, or none
        # the boundary kinds this mesh has, with their edges: one pass each
        kinds = [(k, *self.ranges[k.name]) for k in BOUNDARY_KINDS.values()]
        self.boundary_passes = [(k, start, stop) for k, start, stop in kinds if stop > start]
        # the State counters their volume fluxes feed, with their edges and sign
        self.budget = [
            (k.budget[0], start, stop, k.budget[1]) for k, start, stop in self.boundary_passes if k.budget
        ]
        # the state whose values the prepare pass's buffers (balance, recon) hold
        self.prepared: np.ndarray | None = None
        self.inflow = None  # the inflow edges (unsgran.inflow), if the mesh has any
        start, stop = self.ranges[INFLOW.name]
        if stop > start:
            k_rest = float(active_passive(0.0, model.earth_pressure_params))
            curves = hydrographs(boundaries, self.boundary_kinds)
            self.inflow = InflowEdges(
                mesh,
                packed.perm,
                start,
                stop,
                self.edge_cells,
                self.cell_edges,
                self.cgeo,
                model,
                k_rest,
                curves,
            )
        self.inflow_state = self.inflow.state if self.inflow is not None else np.zeros((0, L.N_INFLOW))
        # material enters these cells from outside, which the active set does not see: never quiet
        self.wake = self.inflow.wake.astype(np.int64) if self.inflow is not None else np.zeros(0, np.int64)
        # the first inflow edge: they run to the end of the edge list (unsgran.boundary_kinds)
        assert stop == start or stop == mesh.topology.n_edge
        self.inflow_start = start if stop > start else mesh.topology.n_edge
        # the passes' grouped arguments (unsgran.numerics.args): the arrays above, not copies
        self.geo = Geometry(
            cgeo=self.cgeo,
            egeo=self.egeo,
            edge_cells=self.edge_cells,
            cell_edges=self.cell_edges,
            cell_edge_side=self.cell_edge_side,
            rgeo=self.rgeo,
            n_interior=int(self.n_interior),
            n_wall_end=int(self.n_wall_end),
        )
        self.par = Params(
            h_dry=float(numerics.h_dry),
            phys=self.phys,
            rheo_kind=int(self.seams.rheology),
            rheo=model.rheology_params,
            epress=model.earth_pressure_params,
            pore_kind=int(self.seams.pore),
            pore=model.pore_params,
            solver=int(self.seams.riemann),
            second=self.second,
            fold=float(1.0 - self.phys[L.PH_SOURCE]),  # wave propagation folds gravity into the edges
            pore_var=bool(model.has_pore_variable),
        )
        w = self.work
        self.buf = Buffers(w.eflux, w.rate, w.balance, w.recon, *allocate_lanes())

    @property
    def edge_perm(self) -> np.ndarray:
        """(n_edge,) the mesh's index of each of the solver's edges (computed on access)."""
        return edge_order(self.mesh, self.boundary_kinds)

    # -- set-up ---------------------------------------------------------------------------
    def init_primitives(self, state: State) -> None:
        """Compute ``state.prim`` from ``state.q``."""
        self.kernels.init_primitives(state.q, self.geo, self.par, state.prim)
        self.prepare(state.prim, state.time, self.no_skip)

    def warm_up(self, state: State) -> None:
        """Compile (or load from cache) every kernel by calling each once on ``state`` (an
        empty one: the calls change nothing in it but the scratch arrays)."""
        w = self.work
        self.find_active(state.q)
        self.state_changed()
        self.prepare(state.prim, state.time, self.skip)
        self.edges(state.prim, state.time)
        if self.hold:
            self.release(state.prim)
        self.cell(0.0, state.q, state.prim, w.q_new, w.prim_new, w.no_peaks, w.no_peaks)
        self.drain(1.0, state.q, state.prim, w.q_new, w.prim_new)
        if self.second:
            self.average(state.q, state.q)
        if self.entraining:
            self.entrain(state, 0.0)
        self.finite(state.q)
        self.state_changed()  # the calls counted a step that no step took

    def finite(self, q: np.ndarray) -> bool:
        """True if the state ``q`` a step has just computed is finite: the cells the step
        computed are checked, the ones it skipped did not change."""
        return bool(self.kernels.finite_cells(q, self.skip))

    def find_active(self, q: np.ndarray) -> None:
        """Count each cell's quiet steps for the coming step: the passes skip the cells quiet
        long enough (see :mod:`unsgran.numerics.active`)."""
        sets, k = self.skip_sets, self.kernels
        self.n_active = k.active_sets(q, self.geo, self.blocks, self.rings, sets, self.reach, self.wake)
        self.skip = sets if self.n_active < self.mesh.n_cell else self.no_skip

    def state_changed(self) -> None:
        """Compute every cell in the next steps: after the state was set from outside, since
        the passes skip the cells that have been quiet for the last steps or were fixed in
        the last one (the fixed flags are cleared too), and the buffers of the prepare
        pass may hold another state's values."""
        compute_all(self.skip_sets)
        self.prepared = None

    # -- one step -------------------------------------------------------------------------
    def step(self, state: State, dt_limit: float) -> float:
        """Advance ``state`` by one CFL-limited step no longer than ``dt_limit`` [s]; returns dt [s].

        If it raises (:class:`NumericalError`), q, prim, time, steps and the boundary
        volumes (outflow, inflow) are left as they were (stage 1 of order 2 may have
        counted a drain event, and the peaks may hold the pre-step state). Order 1: one
        forward-Euler stage. Order 2: Heun's SSP-RK2, the average of the state and two
        stages (a convex combination, so it keeps h >= 0 and a state at rest exactly); the
        inflow edges' outside state is that of the stage's time, t and t + dt (so the
        step's inflow is the trapezoidal rule of the two). Where no edge carries a wave
        (everything dry or held at rest) the step takes the whole ``dt_limit``.
        """
        self.find_active(state.q)
        try:
            return self._advance(state, dt_limit)
        except BaseException:  # a NumericalError, or an interrupt: the state is as it was
            self.state_changed()  # and a retry must not count this step's quiet cells twice
            raise

    def cfl_step(self, dt_limit: float) -> float:
        """The step [s] the CFL condition allows on the edge rates just computed, at most
        ``dt_limit`` (all of it where no edge carries a wave)."""
        rate = self.work.rate
        rmax = float(rate.max()) if len(rate) else 0.0
        return min(self.numerics.cfl / rmax, dt_limit) if rmax > 0.0 else dt_limit

    def _advance(self, state: State, dt_limit: float) -> float:
        """:meth:`step` on the active set just found."""
        w = self.work
        if self.inflow is not None:  # a step does not step over the start of a hydrograph
            dt_limit = self.inflow.limit(state.time, dt_limit)
        self.edges(state.prim, state.time)
        dt = self.cfl_step(dt_limit)
        self.stage(state, dt, state.q, state.prim, w.q_new, w.prim_new, state.h_max, state.speed_max)
        volumes = self.boundary_fluxes()  # after any draining
        if self.second:
            self.prepare(w.prim_new, state.time + dt, self.skip)
            self.edges(w.prim_new, state.time + dt)
            second = self.boundary_fluxes()
            # the start of stage 2 is an intermediate state: not a peak
            self.stage(state, dt, w.q_new, w.prim_new, w.q2, w.no_prim, w.no_peaks, w.no_peaks)
            self.average(state.q, w.q2)
            volumes = [0.5 * (a + b) for a, b in zip(volumes, second, strict=True)]
        state.q, w.q_new = w.q_new, state.q
        state.prim, w.prim_new = w.prim_new, state.prim
        if self.entraining:  # cell-local, on the accepted state of the whole step
            self.entrain(state, dt)
        self.prepare(state.prim, state.time + dt, self.skip)
        for (counter, *_), flux in zip(self.budget, volumes, strict=True):
            setattr(state, counter, getattr(state, counter) + dt * flux)
        state.time += dt
        state.steps += 1
        return dt

    def stage(
        self,
        state: State,
        dt: float,
        q: np.ndarray,
        prim: np.ndarray,
        q_new: np.ndarray,
        prim_new: np.ndarray,
        h_max: np.ndarray,
        speed_max: np.ndarray,
    ) -> None:
        """One forward-Euler stage of ``dt`` [s] from (q, prim) whose edge passes have run:
        the cell pass, and the positivity safeguard where a cell would go negative."""
        bad = self.cell(dt, q, prim, q_new, prim_new, h_max, speed_max)
        if bad:
            if not np.isfinite(q_new).all() or self.drain(dt, q, prim, q_new, prim_new):
                raise diagnose.step_fault(self.mesh, state.time, state.steps + 1, dt, q, q_new)
            state.drain_events += 1

    def boundary_fluxes(self) -> list[float]:
        """Per entry of ``self.budget``: sign x the volume flux out of the domain through the
        kind's edges in the last edge passes [m^3/s] (the cell pass adds exactly these)."""
        mass = self.work.eflux[:, L.F_MASS]
        return [sign * float(mass[start:stop].sum()) for _, start, stop, sign in self.budget]

    def prepare(self, prim: np.ndarray, time: float, skip: Skip) -> None:
        """The prepare pass on ``prim`` (all cells but those ``skip`` marks quiet; the
        inflow edges' outside state at ``time`` [s]): its cells' divergence and pressure
        coefficient, with wave propagation their hydrostatic fraction, at order 2 their
        reconstruction (:mod:`unsgran.numerics.prepare`), what the edge passes of the
        state read. Every state gets it once its velocities are complete: the start
        state, the intermediate stage of order 2 and the state a step ends with."""
        if self.inflow is not None:
            self.inflow.set(time)
        self.kernels.prepare_pass(
            prim, self.geo, self.par, self.buf, skip, self.inflow_start, self.inflow_state
        )
        self.prepared = prim

    def edges(self, prim: np.ndarray, time: float = 0.0) -> None:
        """All edge passes on the state ``prim`` (at order 2 from its limited reconstruction)
        at time ``time`` [s] (that of the inflow edges' outside state)."""
        if self.prepared is not prim:  # the buffers hold another state's (a retry, a restore)
            self.prepare(prim, time, self.skip)
        k, w, args = self.kernels, self.work, (prim, self.geo, self.par, self.buf)
        resting_edges = self.edge_kernel(*args, self.skip)
        if self.inflow is not None:
            self.inflow.set(time)
        needs = {"inflow_state": self.inflow_state}
        for kind, start, stop in self.boundary_passes:  # each kind's pass on its edges
            edge_pass = getattr(k, kind.edge_pass)
            edge_pass(*args, start, stop, *[needs[n] for n in kind.needs])
        self.held_arg = w.no_held
        if resting_edges and self.hold:
            self.release(prim)
        elif self.hold:  # nothing is weighed: what a skipped cell's weighing would be
            w.held[:] = 0
            w.weighed[:] = 0
            w.mark[:] = 0

    def release(self, prim: np.ndarray) -> None:
        """Weigh the resting cells' forces against their static friction and apply the
        outcome (see :mod:`unsgran.numerics.rest`); the cell pass then holds the held ones."""
        k, w = self.kernels, self.work
        k.rest_pass(prim, self.geo, self.par, self.buf, w.held, w.weighed, w.mark, w.lean, self.skip)
        k.release_pass(prim, self.geo, self.buf, w.held, self.skip)
        self.held_arg = w.held

    def cell(
        self,
        dt: float,
        q: np.ndarray,
        prim: np.ndarray,
        q_new: np.ndarray,
        prim_new: np.ndarray,
        h_max: np.ndarray,
        speed_max: np.ndarray,
    ) -> int:
        """The cell pass over ``dt`` [s] from (q, prim) into (q_new, prim_new), folding the
        start state into the peaks ``h_max`` [m] and ``speed_max`` [m/s] (empty arrays: no
        peaks); returns the number of cells that would go negative."""
        geo, par, buf, held, skip = self.geo, self.par, self.buf, self.held_arg, self.skip
        return self.kernels.cell_pass(
            q, prim, geo, par, buf, held, skip, dt, q_new, prim_new, h_max, speed_max
        )

    def drain(
        self, dt: float, q: np.ndarray, prim: np.ndarray, q_new: np.ndarray, prim_new: np.ndarray
    ) -> int:
        """Drain overdrawn cells and advance the cells whose fluxes changed again.

        The drain records those cells in the work list ``work.touched``, which starts short
        (``touched_start`` entries). When a drain fills it, cells may be missing from it,
        so every cell is advanced again instead (the cells whose fluxes did not change get
        the values they have), and the list is made four times as long, up to 8 n_cell +
        16 entries. So the list costs memory only in runs whose drains need it.
        """
        k, w = self.kernels, self.work
        n = k.drain_outflows(q, prim, self.geo, w.eflux, dt, q_new, w.touched)
        cells = w.touched[:n]
        if n == len(w.touched):
            cells = np.arange(self.mesh.n_cell, dtype=w.touched.dtype)
            w.touched = np.zeros(min(4 * n, touched_cap(self.mesh.n_cell)), dtype=w.touched.dtype)
        geo, par, buf = self.geo, self.par, self.buf
        held, fixed = self.held_arg, self.skip.fixed
        return k.recompute_cells(cells, q, prim, geo, par, buf, held, dt, q_new, prim_new, fixed)

    def average(self, q: np.ndarray, q2: np.ndarray) -> None:
        """Heun's average of ``q`` and the second stage ``q2`` into the new buffers, which
        hold the first stage (a cell both stages end at rest ends the step at rest)."""
        w = self.work
        self.kernels.average_states(q, w.q_new, q2, self.geo, self.par, self.skip, w.q_new, w.prim_new)

    def entrain(self, state: State, dt: float) -> None:
        """Erode the bed over ``dt`` [s] (cell-local; entrainment law only)."""
        ero = self.model.entrainment_params
        self.kernels.entrain_pass(
            state.q, state.prim, self.geo, self.par, ero, dt, self.erodible, state.eroded
        )
