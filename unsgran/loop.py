"""The time loop: step to every output time, record there, optionally guarded.

:func:`advance` is the one loop of unsgran: :meth:`unsgran.solver.Simulation.run` (the
tests, scripts) and :func:`unsgran.runner.run` (``unsgran run``, ``unsgran.run()``) both
call it. What a production run adds (retries of failed steps, watchdogs, the energy
bound, signals) is a :class:`Policy` passed to it, :class:`unsgran.supervise.StepGuard`;
without one, each step is the simulation's own ``step``.

The loop continues from ``state.next_output`` and appends to ``state.record``, so a run
restored from a checkpoint goes on exactly as the uninterrupted one would: the loop keeps
no state of its own.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Protocol

import numpy as np

from unsgran.progress import progress_bar
from unsgran.recorder import Recorder
from unsgran.state import State


class Simulation(Protocol):
    """What the loop advances (an :class:`unsgran.solver.Simulation`)."""

    state: State
    recorder: Recorder

    def step(self, dt_limit: float) -> float: ...

    def at_rest(self) -> bool: ...


class Policy:
    """How the loop takes a step and checks an output; this one adds nothing."""

    def before_step(self, sim: Simulation) -> None:
        """Called before every step (a guard may stop the run here)."""

    def step(self, sim: Simulation, dt_limit: float) -> float:
        """One step no longer than ``dt_limit`` [s]; returns its dt [s]."""
        return sim.step(dt_limit)

    def check_output(self, sim: Simulation) -> None:
        """Called at every output time, before the output is recorded."""


#: The loop's policy when none is given.
PLAIN = Policy()


def run_ends(sim: Simulation, n_outputs: int, stop_at_rest: bool) -> bool:
    """Whether the run ends at the output just recorded: it was the last of ``n_outputs``,
    or with ``stop_at_rest`` the material is at rest (after at least one step)."""
    state = sim.state
    if state.next_output >= n_outputs:
        return True
    return stop_at_rest and state.steps > 0 and sim.at_rest()


def advance(
    sim: Simulation,
    outputs: np.ndarray,
    policy: Policy = PLAIN,
    stop_at_rest: bool = False,
    on_output: Callable[[Simulation], None] | None = None,
    progress: bool | None = None,
) -> int:
    """Advance ``sim`` from output ``sim.state.next_output`` on, recording at every output
    time [s] of ``outputs`` (hit exactly) into ``sim.state.record``.

    Calls ``on_output(sim)`` after recording each output. With ``stop_at_rest`` the run ends
    at the first output at which the material is at rest (:meth:`Simulation.at_rest`).
    ``sim.state.wall_time`` [s] grows by the time spent here. Returns the number of outputs
    recorded in all.
    """
    state = sim.state
    outputs = np.asarray(outputs, dtype=float)
    total = float(outputs[-1]) if len(outputs) else 0.0
    bar = progress_bar(total, state.time, progress, lambda: sim.state.steps)
    spent = state.wall_time
    started = time.perf_counter()
    try:
        for i in range(state.next_output, len(outputs)):
            t_out = outputs[i]
            while state.time < t_out:
                policy.before_step(sim)
                policy.step(sim, t_out - state.time)
                if t_out - state.time <= 1e-12 * max(1.0, t_out):
                    state.time = float(t_out)
                if bar is not None:
                    bar.update(state.time - bar.n)
            state.wall_time = spent + time.perf_counter() - started
            policy.check_output(sim)
            sim.recorder.record(state)
            state.next_output = i + 1
            if on_output is not None:
                on_output(sim)
            if run_ends(sim, len(outputs), stop_at_rest):
                break
        return state.next_output
    finally:
        state.wall_time = spent + time.perf_counter() - started
        if bar is not None:
            bar.close()
