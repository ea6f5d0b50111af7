"""Keep a long run safe: the time loop of ``unsgran run`` with its guards.

What it adds to :meth:`unsgran.solver.Simulation.run` (whose loop it follows exactly, so
both give bit-identical results):

- *Retry*: a step that raises :class:`NumericalError` (a cell went negative or non-finite
  even after the positivity safeguard) is taken again from the unchanged pre-step state
  with 1/2, 1/4, 1/8 and 1/16 of the failed step; the run goes on if one succeeds (and
  says so), and stops with the solver's diagnosis if none does.
- *Watchdogs* after every step: a non-finite state that slipped through the step's own
  checks, and a time step collapsing towards zero (a blow-up that has not produced an
  Inf yet), stop the run with a diagnosis naming the cells.
- *Energy bound* at every output: a speed no release on this terrain can reach (see
  :class:`SpeedBound`) stops the run with a fault naming the cells; in a thin film at the
  flow's edge it is reported once as a warning.
- *Signals*: SIGINT / SIGTERM only set a flag; the loop finishes the step in progress and
  then raises :class:`Interrupted`, so the caller saves a consistent state. A second
  signal stops at once (:class:`SecondSignal`, a ``KeyboardInterrupt``).
- An ``on_output(next_index)`` callback after every recorded output (checkpoints).
- *Cell ids*: every message names cells by the mesh file's ids (``Mesh.file_cell``), also
  when the solver works in a renumbered order (``[mesh] reorder``); the solver's own fault
  messages are translated on the way through (:func:`in_file_ids`).

Restarting from a checkpoint needs only the state arrays, the counters, the record and
the index of the next output: the loop keeps no other state.
"""

from __future__ import annotations

import contextlib
import logging
import math
import re
import signal
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass

import numpy as np

from unsgran import layout as L
from unsgran.errors import NumericalError
from unsgran.progress import progress_bar
from unsgran.solver import Record, Simulation

log = logging.getLogger("unsgran")

#: Fractions of the failed step tried, in turn, before giving up.
RETRY_FACTORS = (0.5, 0.25, 0.125, 0.0625)
#: A CFL step below this fraction of max(end time, 1 s) means the solution is blowing up.
DT_COLLAPSE = 1e-12
#: Retries reported one by one; later ones are only counted (result attribute retried_steps).
RETRIES_LOGGED = 5


class Interrupted(Exception):
    """The loop stopped on a signal after a whole step; ``next_output`` is not recorded yet."""

    def __init__(self, signum: int, next_output: int):
        super().__init__(f"signal {signum}")
        self.signum = signum
        self.next_output = next_output


class SecondSignal(KeyboardInterrupt):
    """A second SIGINT / SIGTERM: stop at once; ``signum`` is that signal's number."""

    def __init__(self, signum: int):
        super().__init__(f"signal {signum}")
        self.signum = signum


@dataclass
class StopFlag:
    """Set by the signal handler: the number of the first signal received, or None."""

    signum: int | None = None


@contextlib.contextmanager
def graceful_signals(signums: tuple[int, ...] = (signal.SIGINT, signal.SIGTERM)) -> Iterator[StopFlag]:
    """Turn the first SIGINT / SIGTERM into a flag the loop checks between steps.

    A second signal raises :class:`SecondSignal` (a ``KeyboardInterrupt``) at once (atomic
    writes in progress then leave no partial file). Outside the main thread signals cannot be caught: the flag
    stays unset and the default behaviour applies. The previous handlers come back on exit.
    """
    flag = StopFlag()
    if threading.current_thread() is not threading.main_thread():
        yield flag
        return

    def handler(signum, frame):
        if flag.signum is not None:
            raise SecondSignal(signum)
        flag.signum = signum

    previous = {s: signal.signal(s, handler) for s in signums}
    try:
        yield flag
    finally:
        for s, h in previous.items():
            signal.signal(s, h if h is not None else signal.SIG_DFL)


#: The energy bound is exceeded when a speed is above this many times the bound.
SPEED_MARGIN = 1.5
#: Cells thinner than this fraction of the largest initial thickness are left out of the
#: speed check (a thin film at a spreading front may move fast without carrying energy).
SPEED_CHECK_FRACTION = 0.01


@dataclass(frozen=True)
class SpeedBound:
    """The fastest speed a run can physically reach, and the cells it is checked on.

    Energy conservation with friction only removing energy: material that drops by at
    most ``drop`` [m] (bed relief plus erodible depth) cannot exceed sqrt(2 g drop), plus
    the speed it started with, plus the shallow-water front speed 2 sqrt(k g h0) of its own
    thickness h0 [m] (a dam break on a flat bed; k the largest earth-pressure coefficient,
    the passive one with ``earth_pressure = "savage-hutter"``, else 1). The check flags
    speeds above :data:`SPEED_MARGIN` times that sum [m/s], in cells at least
    ``min_thickness`` [m] thick.
    """

    speed: float  # [m/s], the margin included
    min_thickness: float  # [m]
    parts: str  # how the bound was made, for the message

    @classmethod
    def of(cls, sim: Simulation, gravity: float) -> SpeedBound:
        """The bound for ``sim`` in its initial state."""
        mesh = sim.mesh
        bed = mesh.nodes[:, 2] + mesh.node_bed_offset
        drop = float(np.ptp(bed)) if len(bed) else 0.0
        if sim.entraining:
            drop += float(np.max(sim.erodible, initial=0.0))
        h = sim.prim[:, L.P_H]
        h0 = float(np.max(h, initial=0.0))
        v0 = float(np.max(np.hypot(sim.prim[:, L.P_U1], sim.prim[:, L.P_U2]), initial=0.0))
        material = sim.model.material
        k = 1.0
        if getattr(material, "earth_pressure", "hydrostatic") == "savage-hutter":
            from unsgran.physics.earth_pressure import savage_hutter_coefficients

            k = max(1.0, *savage_hutter_coefficients(material.phi_int_deg, material.phi_bed_deg))
        free_fall = math.sqrt(2.0 * gravity * drop)
        front = 2.0 * math.sqrt(k * gravity * h0)
        bound = SPEED_MARGIN * (free_fall + v0 + front)
        parts = (
            f"{SPEED_MARGIN:g} x (sqrt(2 g dz) = {free_fall:.3g} m/s for a drop dz = {drop:.4g} m, + initial "
            f"speed {v0:.3g} m/s, + front speed 2 sqrt(k g h0) = {front:.3g} m/s with k = {k:.3g})"
        )
        return cls(bound, max(SPEED_CHECK_FRACTION * h0, 10.0 * sim.numerics.h_dry), parts)

    def check(self, sim: Simulation) -> str | None:
        """:class:`NumericalError` naming the cells at least ``min_thickness`` thick that are
        faster than the bound; for thinner wet cells (a film at the flow's edge, thicker
        than 10 h_dry) that are, a warning naming them (returned, not raised), else None."""
        h = sim.prim[:, L.P_H]
        speed = np.hypot(sim.prim[:, L.P_U1], sim.prim[:, L.P_U2])
        fast = ~(speed <= self.speed)
        bad = np.flatnonzero((h >= self.min_thickness) & fast)
        if bad.size == 0:
            film = np.flatnonzero((h >= 10.0 * sim.numerics.h_dry) & fast)
            if film.size == 0:
                return None
            worst = int(film[np.argmax(speed[film])])
            xyz = sim.mesh.cell_centroid[worst].round(3).tolist()
            return (
                f"unsgran: at t = {sim.time:.6g} s, {film.size} cells thinner than "
                f"{self.min_thickness:.3g} m ({_file_ids(sim, film)[:10].tolist()}) move faster than the "
                f"energy bound {self.speed:.4g} m/s, fastest {speed[worst]:.4g} m/s in cell "
                f"{_file_ids(sim, worst)} at {xyz} "
                f"with h = {h[worst]:.3g} m: a film at the flow's edge, whose speed is a numerical artefact "
                "(it shows in speed and speed_max of result.nc; hazard rasters count h >= threshold only). "
                "Later outputs are not reported."
            )
        worst = int(bad[np.argmax(speed[bad])])
        named = _file_ids(sim, bad)
        raise NumericalError(
            f"physically impossible result at t = {sim.time:.6g} s, step {sim.steps}: {bad.size} cells "
            f"({named[:10].tolist()}) move faster than the energy bound {self.speed:.4g} m/s = {self.parts}; "
            f"fastest: {speed[worst]:.4g} m/s, {_describe_cell(sim, worst)}. Check the mesh and the "
            "release there (near-vertical slopes, DEM spikes) or try a smaller [numerics] cfl.",
            cells=tuple(int(c) for c in named[:100]),
        )


@dataclass
class StepGuard:
    """``sim.step`` with retries and watchdogs.

    sim : the simulation (its ``step`` leaves the state untouched when it raises).
    dt_floor : smallest acceptable CFL step [s] (see :data:`DT_COLLAPSE`).
    retried_steps : steps that needed a retry so far (restored from checkpoints).
    speed_bound : checked at every output (before it is recorded), if given.
    """

    sim: Simulation
    dt_floor: float
    retried_steps: int = 0
    speed_bound: SpeedBound | None = None
    film_reported: bool = False

    def check_output(self) -> None:
        """The energy bound at an output: a fault for thick cells, one warning for films."""
        if self.speed_bound is None:
            return
        warning = self.speed_bound.check(self.sim)
        if warning is not None and not self.film_reported:
            self.film_reported = True
            log.warning("%s", warning)

    def step(self, dt_limit: float) -> float:
        """One step no longer than ``dt_limit`` [s]; returns its dt [s]."""
        sim = self.sim
        saved = (sim.time, sim.steps, sim.outflow_volume, sim.drain_events)
        try:
            dt = sim.step(dt_limit)
        except NumericalError as err:
            dt = self._retry(in_file_ids(err, sim.mesh), dt_limit, saved)
        if not math.isfinite(float(sim.q.sum())):
            raise NumericalError(diagnose_state(sim, "non-finite values after the step", dt))
        if dt < dt_limit and dt < self.dt_floor:
            raise NumericalError(diagnose_collapse(sim, dt))
        return dt

    def _retry(self, err: NumericalError, dt_limit: float, saved: tuple) -> float:
        sim = self.sim
        if not _state_is_valid(sim):  # nothing good to start again from
            raise err
        dt_failed = getattr(err, "dt", None) or _cfl_step(sim, dt_limit)
        for factor in RETRY_FACTORS:
            _restore_counters(sim, saved)
            try:
                dt = sim.step(factor * dt_failed)
            except NumericalError:
                continue
            self.retried_steps += 1
            if self.retried_steps <= RETRIES_LOGGED:
                more = " (further retries are only counted)" if self.retried_steps == RETRIES_LOGGED else ""
                log.warning(
                    "unsgran: step %d at t = %.6g s failed with dt = %.3g s (%s); retried with dt = %.3g s "
                    "(%g of it): recovered%s",
                    saved[1] + 1, saved[0], dt_failed, _first_clause(err), dt, factor, more,
                )  # fmt: skip
            return dt
        _restore_counters(sim, saved)
        raise NumericalError(
            f"{err} Retrying the step with dt down to {RETRY_FACTORS[-1] * dt_failed:.3g} s "
            f"({RETRY_FACTORS[-1]:g} of the failed {dt_failed:.3g} s) did not help either: a smaller time "
            "step does not avoid this fault.",
            cells=err.cells,
        ) from None


def advance(
    sim: Simulation,
    outputs: np.ndarray,
    rec: Record,
    start: int,
    guard: StepGuard,
    flag: StopFlag,
    stop_at_rest: bool = False,
    on_output: Callable[[int], None] | None = None,
    progress: bool | None = None,
) -> int:
    """Advance from output ``start`` on, recording at every output time (hit exactly).

    The same loop as :meth:`Simulation.run`, continued from any point: ``rec`` holds the
    outputs before ``start`` and ``sim.wall_time`` the time already spent. Calls
    ``on_output(i + 1)`` after recording output ``i`` unless the run ends there. Returns
    the number of outputs recorded in all; raises :class:`Interrupted` (after a whole
    step) when ``flag`` is set.
    """
    outputs = np.asarray(outputs, dtype=float)
    bar = progress_bar(float(outputs[-1]) if len(outputs) else 0.0, sim.time, progress, lambda: sim.steps)
    spent = sim.wall_time
    started = time.perf_counter()
    try:
        for i in range(start, len(outputs)):
            t_out = outputs[i]
            while sim.time < t_out:
                if flag.signum is not None:
                    raise Interrupted(flag.signum, i)
                guard.step(t_out - sim.time)
                if t_out - sim.time <= 1e-12 * max(1.0, t_out):
                    sim.time = float(t_out)
                if bar is not None:
                    bar.update(sim.time - bar.n)
            sim.wall_time = spent + time.perf_counter() - started
            guard.check_output()
            # Simulation's own recording, so both loops record exactly the same things.
            sim.record(rec)
            if stop_at_rest and sim.steps > 0 and sim.at_rest():
                return i + 1
            if on_output is not None and i + 1 < len(outputs):
                on_output(i + 1)
        return len(outputs)
    finally:
        sim.wall_time = spent + time.perf_counter() - started
        if bar is not None:
            bar.close()


# -- diagnoses ------------------------------------------------------------------------------


def diagnose_state(sim: Simulation, what: str, dt: float) -> str:
    """Message naming the cells whose current state is non-finite or negative."""
    q = sim.q
    bad = np.flatnonzero(~np.isfinite(q).all(axis=1) | ~(q[:, L.H] >= 0))
    if bad.size == 0:  # finite values whose sum overflows: name the largest
        bad = np.array([int(np.argmax(np.abs(q).max(axis=1)))])
        what = "values so large that their sum overflows"
    first = int(bad[np.argmin(sim.mesh.file_cell[bad])])  # the lowest file id
    return (
        f"numerical fault at t = {sim.time:.6g} s, step {sim.steps}, dt = {dt:.3g} s: {what} in "
        f"{bad.size} cells ({_file_ids(sim, bad)[:10].tolist()}); {_describe_cell(sim, first)}. "
        "Try a smaller [numerics] cfl, a larger h_dry, or check the mesh around that cell."
    )


def diagnose_collapse(sim: Simulation, dt: float) -> str:
    """Message for a CFL step collapsing towards zero: the edge with the fastest wave."""
    e = int(np.argmax(sim.rate))
    cells = [int(c) for c in sim.edge_cells[e] if c >= 0]
    where = "; ".join(_describe_cell(sim, c) for c in cells)
    named = [_file_ids(sim, c) for c in cells]
    return (
        f"numerical fault at t = {sim.time:.6g} s, step {sim.steps}: the CFL time step collapsed to "
        f"dt = {dt:.3g} s — the solution is blowing up. Fastest wave at the edge between cells "
        f"{named}: {where}. Try a smaller [numerics] cfl or check the mesh there (slivers, spikes "
        "in the DEM)."
    )


def _describe_cell(sim: Simulation, c: int) -> str:
    """Solver cell ``c``, its state and its neighbours', named by the mesh file's ids."""
    topo, file_cell = sim.mesh.topology, sim.mesh.file_cell
    nbrs = {int(x) for x in topo.edge_cells[topo.cell_edges[c]].ravel() if x >= 0 and x != c}
    nbrs = sorted(nbrs, key=lambda n: file_cell[n])
    xyz = sim.mesh.cell_centroid[c].round(5).tolist()
    return (
        f"cell {int(file_cell[c])} at {xyz} has state (h, hu, hv, hp) = {sim.q[c].tolist()}, "
        f"neighbours {[int(file_cell[n]) for n in nbrs]}: {[sim.q[n].tolist() for n in nbrs]}"
    )


def _file_ids(sim: Simulation, cells):
    """The mesh file's ids of solver cells: an int for one cell, else a sorted array."""
    file_cell = sim.mesh.file_cell
    if np.ndim(cells) == 0:
        return int(file_cell[int(cells)])
    return np.sort(file_cell[np.asarray(cells, dtype=np.int64)])


#: Cell ids in the solver's fault message (:meth:`Simulation._diagnose`): "first cell C"
#: and "neighbours [A, B, C]".
_SOLVER_IDS = re.compile(r"(?<=first cell )(\d+)|(?<=neighbours \[)([\d, ]*)(?=\])")


def in_file_ids(err: NumericalError, mesh) -> NumericalError:
    """The solver's fault ``err`` naming cells by the mesh file's ids (``err`` itself when
    the mesh is in the file's numbering): its ``cells`` and the ids its message names."""
    if not mesh.renumbered:
        return err

    def file_ids(match: re.Match) -> str:
        ids = [int(t) for t in match.group(0).replace(",", " ").split()]
        if not all(0 <= c < mesh.n_cell for c in ids):
            return match.group(0)
        return ", ".join(str(int(mesh.file_cell[c])) for c in ids)

    cells = tuple(int(mesh.file_cell[c]) for c in err.cells if 0 <= c < mesh.n_cell)
    return NumericalError(_SOLVER_IDS.sub(file_ids, str(err)), dt=err.dt, cells=cells)


def _first_clause(err: Exception) -> str:
    text = str(err)
    return text.split(":", 2)[1].strip() if text.count(":") >= 2 else text[:120]


# -- helpers --------------------------------------------------------------------------------


def _state_is_valid(sim: Simulation) -> bool:
    return bool(np.isfinite(sim.q).all() and (sim.q[:, L.H] >= 0).all())


def _cfl_step(sim: Simulation, dt_limit: float) -> float:
    """The step the solver took (from its last edge rates) when the error does not say."""
    rmax = float(sim.rate.max()) if len(sim.rate) else 0.0
    return min(sim.numerics.cfl / rmax, dt_limit) if rmax > 0.0 else dt_limit


def _restore_counters(sim: Simulation, saved: tuple) -> None:
    sim.time, sim.steps, sim.outflow_volume, sim.drain_events = saved
