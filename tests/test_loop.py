"""The one time loop (unsgran.loop) and the parts a Simulation is made of.

- ``Simulation.run`` and ``unsgran run`` share :func:`unsgran.loop.advance`; a policy
  sees every step and every output, and the plain policy is ``Simulation.step`` itself;
- the loop continues from ``state.next_output``: a run continued from a copy of its
  State records exactly what the uninterrupted run records;
- ``on_output`` is called at every output, the last one too, and ``stop_at_rest`` ends
  the record at the first output at rest;
- the :class:`unsgran.state.State` names every field a checkpoint holds, and nothing a
  step needs lives outside it and the workspace.
"""

from __future__ import annotations

import copy
import dataclasses

import numpy as np
import pytest
from reliability_helpers import single_thread

from unsgran import layout as L
from unsgran import loop
from unsgran.errors import NumericalError
from unsgran.geometry import strip
from unsgran.mesh import build_mesh
from unsgran.physics.model import Model, SavageHutter
from unsgran.solver import Numerics, Record, Simulation
from unsgran.state import ARRAYS, COUNTERS, State

OUTPUTS = np.array([0.0, 0.05, 0.1, 0.15, 0.2])


@pytest.fixture(autouse=True, scope="module")
def _one_thread():
    with single_thread():
        yield


def dam_break(**numerics) -> Simulation:
    """A 2 m strip, its left half 0.2 m deep, on a flat bed closed by walls."""
    mesh = build_mesh(strip(2.0, 0.1, 40, n_across=2, jitter=0.2, seed=1))
    sim = Simulation(mesh, Model(SavageHutter(20.0, 30.0)), Numerics(**numerics), boundaries={})
    sim.set_state(np.where(mesh.cell_centroid[:, 0] < 1.0, 0.2, 0.0))
    return sim


def same_record(a: Record, b: Record) -> None:
    for f in dataclasses.fields(Record):
        assert np.array_equal(np.array(getattr(a, f.name)), np.array(getattr(b, f.name))), f.name


class Counting(loop.Policy):
    """A policy that counts what the loop asks of it."""

    def __init__(self):
        self.before, self.steps, self.outputs = 0, 0, []

    def before_step(self, sim):
        self.before += 1

    def step(self, sim, dt_limit):
        self.steps += 1
        return super().step(sim, dt_limit)

    def check_output(self, sim):
        self.outputs.append(sim.time)


def test_run_is_the_loop_and_a_policy_sees_every_step_and_output():
    plain, counted = dam_break(), dam_break()
    rec = plain.run(OUTPUTS)
    policy = Counting()
    assert loop.advance(counted, OUTPUTS, policy) == len(OUTPUTS)
    same_record(rec, counted.state.record)
    assert policy.before == policy.steps == counted.steps == plain.steps > len(OUTPUTS)
    assert policy.outputs == list(OUTPUTS)  # each output checked before it is recorded
    assert np.array_equal(plain.q, counted.q) and plain.time == counted.time == OUTPUTS[-1]


def test_the_loop_continues_from_a_copy_of_the_state_bit_for_bit():
    """Stop after output 2, copy the State (what a checkpoint holds), continue in a new
    simulation: the record and the state are the uninterrupted run's."""
    whole = dam_break()
    whole.run(OUTPUTS)
    first = dam_break()
    first.state.record, first.state.next_output = Record(), 0
    assert loop.advance(first, OUTPUTS[:3]) == 3
    saved = copy.deepcopy(first.state)
    second = dam_break()
    second.restore(saved)
    assert loop.advance(second, OUTPUTS) == len(OUTPUTS)
    same_record(whole.state.record, second.state.record)
    for name in ARRAYS:
        assert np.array_equal(getattr(whole.state, name), getattr(second.state, name)), name
    assert whole.state.counters() | {"wall_time": 0} == second.state.counters() | {"wall_time": 0}


def test_on_output_at_every_output_and_stop_at_rest():
    sim = dam_break()
    seen = []
    rec = sim.run(OUTPUTS, on_output=lambda s: seen.append((s.time, s.state.next_output)))
    assert seen == [(t, i + 1) for i, t in enumerate(OUTPUTS)] and rec.times == list(OUTPUTS)
    pile = dam_break()
    pile.set_state(np.full(pile.mesh.n_cell, 0.01))  # a uniform layer on a flat bed: at rest
    rec = pile.run(OUTPUTS, stop_at_rest=True)
    assert rec.times == list(OUTPUTS[:2])  # not at t = 0: no step taken yet
    assert pile.steps > 0 and pile.at_rest()


def test_run_starts_a_new_record_each_call():
    sim = dam_break()
    sim.run(OUTPUTS[:2])
    rec = sim.run(OUTPUTS[2:])
    assert rec is sim.state.record and rec.times == list(OUTPUTS[2:])


def test_the_state_holds_what_a_checkpoint_holds():
    """State's fields are the checkpoint's members: its arrays, its counters, the record."""
    names = {f.name for f in dataclasses.fields(State)}
    assert names == set(ARRAYS) | set(COUNTERS) | {"record"}
    sim = dam_break()
    for name, ndim in ARRAYS.items():
        a = getattr(sim.state, name)
        assert a.ndim == ndim and len(a) == sim.mesh.n_cell and a.dtype == np.float64, name
    assert sim.state.eroded.flags.writeable is False  # no entrainment law: read-only zeros
    moved = sim.state.map_cells(lambda a: np.take(a, np.arange(len(a))[::-1], axis=0))
    assert np.array_equal(moved.q, sim.q[::-1]) and moved.counters() == sim.state.counters()


def test_a_failed_step_is_the_stepper_s_one_diagnosis():
    """A fault inside a step: the stepper raises the one diagnosis (unsgran.diagnose),
    in the mesh file's ids, and the CFL step formula is the stepper's."""
    sim = dam_break()
    for _ in range(3):
        sim.step(1.0)
    sim.stepper.edges(sim.prim)
    rmax = float(sim.rate.max())
    assert sim.stepper.cfl_step(1.0) == min(sim.numerics.cfl / rmax, 1.0)
    assert sim.stepper.cfl_step(1e-9) == 1e-9
    c = int(np.argmax(np.abs(sim.q[:, L.HU])))
    sim.cgeo[c, L.C_AREA] = np.nan
    with pytest.raises(NumericalError, match=rf"numerical fault at t = .* step 4, .*first cell {c} at"):
        sim.step(1.0)
