"""Determinism: the same case gives bit-identical results, run after run and whatever
the number of threads (DESIGN.md 3: the edge pass computes each edge's fluctuations
once, the cell pass gathers them — race-free, no reductions whose order could change).

The case: a paraboloid pile sliding on a 30-degree slope with Coulomb friction 20 deg,
on the gmsh rectangle, parallel kernels, 1 s (~250 steps), with an open downslope edge
(the outflow counter is a sum over edges too), in gmsh's numbering and in the Hilbert
numbering case runs use (``[mesh] reorder``). Comparison with ``np.array_equal``: no
tolerance at all.
"""

from __future__ import annotations

import numba
import numpy as np
import pytest
from conftest import SCHEMES, simulation

TIMES = np.array([0.5, 1.0])


def pile(mesh) -> np.ndarray:
    c = mesh.cell_centroid
    r2 = (c[:, 0] - 0.8) ** 2 + (c[:, 1] - 0.5) ** 2
    return np.maximum(0.1 * (1.0 - r2 / 0.3**2), 0.0)


def run(mesh, scheme: str, threads: int | None = None):
    previous = numba.get_num_threads()
    if threads is not None:
        numba.set_num_threads(threads)
    try:
        sim = simulation(mesh, phi_bed_deg=20.0, scheme=scheme, boundaries={"east": "open"})
        sim.set_state(pile(mesh))
        rec = sim.run(TIMES)
    finally:
        numba.set_num_threads(previous)
    return sim, rec


def assert_identical(a, b) -> None:
    (sim_a, rec_a), (sim_b, rec_b) = a, b
    assert sim_a.steps == sim_b.steps
    for k in range(len(TIMES)):
        assert np.array_equal(rec_a.h[k], rec_b.h[k])
        assert np.array_equal(rec_a.velocity[k], rec_b.velocity[k])
    assert np.array_equal(sim_a.q, sim_b.q)
    assert rec_a.outflow == rec_b.outflow


NUMBERINGS = ("gmsh_slope", "gmsh_slope_hilbert")


@pytest.mark.parametrize("numbering", NUMBERINGS)
@pytest.mark.parametrize("scheme", SCHEMES)
def test_two_runs_are_bit_identical(request, numbering, scheme):
    mesh = request.getfixturevalue(numbering)
    first, second = run(mesh, scheme), run(mesh, scheme)
    assert np.abs(first[1].velocity[-1]).max() > 0.5  # a real flow
    assert_identical(first, second)


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs two threads")
@pytest.mark.parametrize("numbering", NUMBERINGS)
@pytest.mark.parametrize("scheme", SCHEMES)
def test_result_does_not_depend_on_the_thread_count(request, numbering, scheme):
    mesh = request.getfixturevalue(numbering)
    assert_identical(run(mesh, scheme, threads=1), run(mesh, scheme, threads=2))
