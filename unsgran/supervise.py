"""Keep a long run safe: the guard of ``unsgran run``, a policy of the one time loop.

:class:`StepGuard` is the :class:`unsgran.loop.Policy` that :func:`unsgran.runner.run`
passes to :func:`unsgran.loop.advance`. What it adds to a plain step:

- *Retry*: a step that raises :class:`NumericalError` (a cell went negative or non-finite
  even after the positivity safeguard) is taken again from the unchanged pre-step state
  with 1/2, 1/4, 1/8 and 1/16 of the failed step; the run goes on if one succeeds (and
  says so; ``state.retried_steps`` counts them), and stops with the stepper's diagnosis
  if none does.
- *Watchdogs* after every step: a non-finite state that slipped through the step's own
  checks, and a time step collapsing towards zero (a blow-up that has not produced an
  Inf yet), stop the run with a diagnosis naming the cells (:mod:`unsgran.diagnose`).
- *Energy bound* at every output: a speed no release on this terrain can reach (see
  :class:`SpeedBound`) stops the run with a fault naming the cells; in a thin film at the
  flow's edge it is reported once as a warning.
- *Signals*: SIGINT / SIGTERM only set a flag (:func:`graceful_signals`); the loop
  finishes the step in progress and then raises :class:`Interrupted`, so the caller saves
  a consistent state. A second signal stops at once (:class:`SecondSignal`, a
  ``KeyboardInterrupt``).

Every message names cells by the mesh file's ids (``Mesh.file_cell``), also when the
solver works in a renumbered order (``[mesh] reorder``).
"""

from __future__ import annotations

import contextlib
import logging
import math
import signal
import threading
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from unsgran import diagnose
from unsgran import layout as L
from unsgran.diagnose import describe_cell, file_ids
from unsgran.errors import NumericalError
from unsgran.loop import Policy
from unsgran.solver import Simulation
from unsgran.state import State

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
    thickness h0 [m] (with inflow boundaries, the largest speed and thickness of their
    hydrographs where those are larger) (a dam break on a flat bed; k the largest earth-pressure coefficient,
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
        if (inflow := sim.stepper.inflow) is not None:  # what enters may be thicker and faster
            h0, v0 = max(h0, inflow.max_thickness), max(v0, inflow.max_speed)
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
            xyz = sim.mesh.centroid_of(worst).round(3).tolist()
            return (
                f"unsgran: at t = {sim.time:.6g} s, {film.size} cells thinner than "
                f"{self.min_thickness:.3g} m ({file_ids(sim.mesh, film)[:10].tolist()}) move faster than the "
                f"energy bound {self.speed:.4g} m/s, fastest {speed[worst]:.4g} m/s in cell "
                f"{file_ids(sim.mesh, worst)} at {xyz} "
                f"with h = {h[worst]:.3g} m: a film at the flow's edge, whose speed is a numerical artefact "
                "(it shows in speed and speed_max of result.nc; hazard rasters count h >= threshold only). "
                "Later outputs are not reported."
            )
        worst = int(bad[np.argmax(speed[bad])])
        named = file_ids(sim.mesh, bad)
        where = describe_cell(sim.mesh, sim.q, worst)
        raise NumericalError(
            f"physically impossible result at t = {sim.time:.6g} s, step {sim.steps}: {bad.size} cells "
            f"({named[:10].tolist()}) move faster than the energy bound {self.speed:.4g} m/s = {self.parts}; "
            f"fastest: {speed[worst]:.4g} m/s, {where}. Check the mesh and the "
            "release there (near-vertical slopes, DEM spikes) or try a smaller [numerics] cfl.",
            cells=tuple(int(c) for c in named[:100]),
        )


@dataclass
class StepGuard(Policy):
    """The guard of a production run: a policy of the time loop (:func:`unsgran.loop.advance`).

    dt_floor : smallest acceptable CFL step [s] (see :data:`DT_COLLAPSE`).
    speed_bound : checked at every output (before it is recorded), if given.
    flag : set by :func:`graceful_signals`; when it is, the loop stops before the next
        step with :class:`Interrupted`.
    Steps that needed a retry are counted in ``sim.state.retried_steps`` (checkpointed).
    """

    dt_floor: float
    speed_bound: SpeedBound | None = None
    flag: StopFlag | None = None
    film_reported: bool = False

    def before_step(self, sim: Simulation) -> None:
        """Stop with :class:`Interrupted` if a signal came (the state is a whole step's)."""
        if self.flag is not None and self.flag.signum is not None:
            raise Interrupted(self.flag.signum, sim.state.next_output)

    def check_output(self, sim: Simulation) -> None:
        """The energy bound at an output: a fault for thick cells, one warning for films."""
        if self.speed_bound is None:
            return
        warning = self.speed_bound.check(sim)
        if warning is not None and not self.film_reported:
            self.film_reported = True
            log.warning("%s", warning)

    def step(self, sim: Simulation, dt_limit: float) -> float:
        """One step no longer than ``dt_limit`` [s], retried if it fails; returns its dt [s]."""
        state = sim.state
        saved = _counters(state)
        try:
            dt = sim.step(dt_limit)
        except NumericalError as err:
            dt = self._retry(sim, err, dt_limit, saved)
        if not sim.stepper.finite(state.q):
            what = "non-finite values after the step"
            raise NumericalError(diagnose.state_fault(sim.mesh, state.q, state.time, state.steps, what, dt))
        if dt < dt_limit and dt < self.dt_floor:
            s = sim.stepper
            raise NumericalError(
                diagnose.collapse(sim.mesh, state.q, s.work.rate, s.edge_cells, state.time, state.steps, dt)
            )
        return dt

    def _retry(self, sim: Simulation, err: NumericalError, dt_limit: float, saved: tuple) -> float:
        state = sim.state
        if not _state_is_valid(state.q):  # nothing good to start again from
            raise err
        dt_failed = getattr(err, "dt", None) or sim.stepper.cfl_step(dt_limit)
        for factor in RETRY_FACTORS:
            _restore_counters(state, saved)
            try:
                dt = sim.step(factor * dt_failed)
            except NumericalError:
                continue
            state.retried_steps += 1
            if state.retried_steps <= RETRIES_LOGGED:
                more = " (further retries are only counted)" if state.retried_steps == RETRIES_LOGGED else ""
                log.warning(
                    "unsgran: step %d at t = %.6g s failed with dt = %.3g s (%s); retried with dt = %.3g s "
                    "(%g of it): recovered%s",
                    saved[1] + 1,
                    saved[0],
                    dt_failed,
                    _first_clause(err),
                    dt,
                    factor,
                    more,
                )
            return dt
        _restore_counters(state, saved)
        raise NumericalError(
            f"{err} Retrying the step with dt down to {RETRY_FACTORS[-1] * dt_failed:.3g} s "
            f"({RETRY_FACTORS[-1]:g} of the failed {dt_failed:.3g} s) did not help either: a smaller time "
            "step does not avoid this fault.",
            cells=err.cells,
        ) from None


def _first_clause(err: Exception) -> str:
    text = str(err)
    return text.split(":", 2)[1].strip() if text.count(":") >= 2 else text[:120]


def _state_is_valid(q: np.ndarray) -> bool:
    return bool(np.isfinite(q).all() and (q[:, L.H] >= 0).all())


def _counters(state: State) -> tuple[float, int, float, float, int]:
    """What a failed step may have changed and a retry puts back."""
    return state.time, state.steps, state.outflow_volume, state.inflow_volume, state.drain_events


def _restore_counters(state: State, saved: tuple[float, int, float, float, int]) -> None:
    state.time, state.steps, state.outflow_volume, state.inflow_volume, state.drain_events = saved
